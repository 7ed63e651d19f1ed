// The floor for output-bound kernels: writes as many bytes as an
// evaluation of `point_count` points of `dimension` scalars, in the
// evaluation kernels' pattern (each invocation a tile of TILE_POINTS
// consecutive points), computing nothing, in the fastest stores the
// kernels use (`gpu::shaders::Stores`): whole vec4s, as the low-degree
// kernels store them (store_floor_vec4.wgsl; store_floor_scalars.wgsl
// has the scalar stores of the others). Evaluation kernels are measured
// against it.

// Mirrored by `gpu::layout::FloorInfo`.
struct FloorInfo {
    point_count: u32,
    workgroups_x: u32,
    dimension: u32,
    _padding: u32,
}

// Set per pipeline, as the specialised evaluation kernels have theirs: the
// scalars per point (`info.dimension` is the same).
override FLOOR_DIMENSION: u32 = 2u;

@group(0) @binding(0) var<uniform> info: FloorInfo;
// Binding 1, `output`, comes with `store_floor_tile`.

@compute @workgroup_size(WORKGROUP_SIZE)
fn store_floor(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let tile = (workgroup_id.y * info.workgroups_x + workgroup_id.x) * WORKGROUP_SIZE + lane;
    let first = tile * TILE_POINTS;
    if (first >= info.point_count) {
        return;
    }
    let count = min(TILE_POINTS, info.point_count - first);
    store_floor_tile(first, count);
}
