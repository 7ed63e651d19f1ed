// The store floor's output as scalars, as shared/output_scalars.wgsl.

@group(0) @binding(1) var<storage, read_write> output: array<f32>;

// Points first .. first + count, one store a coordinate.
fn store_floor_tile(first: u32, count: u32) {
    for (var k = 0u; k < count; k++) {
        let point = first + k;
        let base = point * FLOOR_DIMENSION;
        let value = f32(point);
        output[base] = value;
        if (FLOOR_DIMENSION > 1u) { output[base + 1u] = value; }
        if (FLOOR_DIMENSION > 2u) { output[base + 2u] = value; }
        if (FLOOR_DIMENSION > 3u) { output[base + 3u] = value; }
    }
}
