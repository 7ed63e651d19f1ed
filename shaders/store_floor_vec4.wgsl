// The store floor's output as vec4s, as shared/output_vec4.wgsl: 2D points
// in pairs, 4D points whole, one vec4 store each.

@group(0) @binding(1) var<storage, read_write> output: array<vec4<f32>>;

// Points first .. first + count. A tile starts at a multiple of
// TILE_POINTS, so its pairs fill whole vec4s.
fn store_floor_tile(first: u32, count: u32) {
    if (FLOOR_DIMENSION == 4u) {
        for (var k = 0u; k < count; k++) {
            output[first + k] = vec4<f32>(f32(first + k));
        }
        return;
    }
    var k = 0u;
    for (; k + 1u < count; k += 2u) {
        let value = f32(first + k);
        output[(first + k) >> 1u] = vec4<f32>(value, value, value + 1.0, value + 1.0);
    }
    if (k < count) {
        let value = f32(first + k);
        let quad = (first + k) >> 1u;
        output[quad].x = value;
        output[quad].y = value;
    }
}
