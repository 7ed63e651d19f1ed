// The evaluation kernels' outputs as arrays of scalars: a point of
// `dimension` coordinates takes one store a coordinate (`store_point` of
// shared/batch.wgsl). Every pipeline but those of shared/output_vec4.wgsl.

@group(0) @binding(6) var<storage, read_write> positions: array<real>;
@group(0) @binding(7) var<storage, read_write> derivatives: array<real>;

// Output scalar i of `positions`, or of `derivatives`.
fn store_scalar(to_derivatives: bool, i: u32, value: real) {
    if (to_derivatives) {
        derivatives[i] = value;
    } else {
        positions[i] = value;
    }
}
