// The store floor's output as vec4s, as shared/output_vec4.wgsl: 4D points
// whole, 2D points in pairs, 1D and 3D points in fours, one vec4 store a
// vec4.

@group(0) @binding(1) var<storage, read_write> output: array<vec4<f32>>;

// Points first .. first + count. A tile starts at a multiple of
// TILE_POINTS, so its groups fill whole vec4s; the last tile may end
// with a part of a group, written a scalar at a time.
fn store_floor_tile(first: u32, count: u32) {
    let group = select(4u, 2u, FLOOR_DIMENSION == 2u);
    var k = 0u;
    if (FLOOR_DIMENSION == 4u) {
        for (; k < count; k++) {
            output[first + k] = vec4<f32>(f32(first + k));
        }
        return;
    }
    for (; k + group - 1u < count; k += group) {
        let value = vec4<f32>(f32(first + k));
        let quad = (first + k) * FLOOR_DIMENSION / 4u;
        output[quad] = value;
        if (FLOOR_DIMENSION == 3u) {
            output[quad + 1u] = value;
            output[quad + 2u] = value;
        }
    }
    for (; k < count; k++) {
        let o = (first + k) * FLOOR_DIMENSION;
        let value = f32(first + k);
        for (var c = 0u; c < FLOOR_DIMENSION; c++) {
            let i = o + c;
            switch i & 3u {
                case 0u: { output[i >> 2u].x = value; }
                case 1u: { output[i >> 2u].y = value; }
                case 2u: { output[i >> 2u].z = value; }
                default: { output[i >> 2u].w = value; }
            }
        }
    }
}
