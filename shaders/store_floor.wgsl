// The floor for output-bound kernels: writes as many bytes as an
// evaluation of `point_count` points of `dimension` scalars, computing
// nothing. Evaluation kernels are measured against it.

// Mirrored by `gpu::layout::FloorInfo`.
struct FloorInfo {
    point_count: u32,
    workgroups_x: u32,
    dimension: u32,
    _padding: u32,
}

@group(0) @binding(0) var<uniform> info: FloorInfo;
@group(0) @binding(1) var<storage, read_write> output: array<f32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn store_floor(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let point = (workgroup_id.y * info.workgroups_x + workgroup_id.x) * WORKGROUP_SIZE + lane;
    if (point >= info.point_count) {
        return;
    }
    let base = point * info.dimension;
    let value = f32(point);
    output[base] = value;
    if (info.dimension > 1u) { output[base + 1u] = value; }
    if (info.dimension > 2u) { output[base + 2u] = value; }
    if (info.dimension > 3u) { output[base + 3u] = value; }
}
