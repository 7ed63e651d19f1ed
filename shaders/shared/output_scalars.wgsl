// The evaluation kernels' outputs as arrays of scalars: a point of
// `dimension` coordinates takes one store a coordinate. Every pipeline
// but those of shared/output_vec4.wgsl.

@group(0) @binding(6) var<storage, read_write> positions: array<real>;
@group(0) @binding(7) var<storage, read_write> derivatives: array<real>;

fn store_position(w: TileWork, k: u32, value: vec4<real>) {
    let o = w.output + k * w.dimension;
    positions[o] = value.x;
    if (w.dimension > 1u) { positions[o + 1u] = value.y; }
    if (w.dimension > 2u) { positions[o + 2u] = value.z; }
    if (w.dimension > 3u) { positions[o + 3u] = value.w; }
}

fn store_derivative(w: TileWork, k: u32, value: vec4<real>) {
    let o = w.output + k * w.dimension;
    derivatives[o] = value.x;
    if (w.dimension > 1u) { derivatives[o + 1u] = value.y; }
    if (w.dimension > 2u) { derivatives[o + 2u] = value.z; }
    if (w.dimension > 3u) { derivatives[o + 3u] = value.w; }
}
