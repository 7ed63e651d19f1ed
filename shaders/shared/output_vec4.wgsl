// The evaluation kernels' outputs as arrays of vec4s, for pipelines
// specialised to 2D or 4D curves of the low tier (`gpu::shaders::Stores`),
// whose kernels are bound by their stores. Lavapipe writes a stored
// vector in one loop over the invocations of a SIMD group, whatever its
// width, so a 4D point takes one store and 2D points go out in pairs, one
// vec4 store each (`write_jet_pair`): a quarter and a half of the stores
// of shared/output_scalars.wgsl.
//
// Single scalars are written through components named by constants:
// lavapipe lost values written to dynamically indexed components of
// stored vectors (a neighbour's write to the same vector won).

@group(0) @binding(6) var<storage, read_write> positions: array<vec4<real>>;
@group(0) @binding(7) var<storage, read_write> derivatives: array<vec4<real>>;

// Output vec4 `quad` of `positions`, or of `derivatives`.
fn store_quad(to_derivatives: bool, quad: u32, value: vec4<real>) {
    if (to_derivatives) {
        derivatives[quad] = value;
    } else {
        positions[quad] = value;
    }
}

// Output scalars 4 quad + 2 half and the next (half 0 or 1).
fn store_half(to_derivatives: bool, quad: u32, half: u32, value: vec2<real>) {
    if (to_derivatives) {
        if (half == 0u) {
            derivatives[quad].x = value.x;
            derivatives[quad].y = value.y;
        } else {
            derivatives[quad].z = value.x;
            derivatives[quad].w = value.y;
        }
    } else {
        if (half == 0u) {
            positions[quad].x = value.x;
            positions[quad].y = value.y;
        } else {
            positions[quad].z = value.x;
            positions[quad].w = value.y;
        }
    }
}

// Output scalar i.
fn store_scalar(to_derivatives: bool, i: u32, value: real) {
    let quad = i >> 2u;
    let component = i & 3u;
    if (to_derivatives) {
        switch component {
            case 0u: { derivatives[quad].x = value; }
            case 1u: { derivatives[quad].y = value; }
            case 2u: { derivatives[quad].z = value; }
            default: { derivatives[quad].w = value; }
        }
    } else {
        switch component {
            case 0u: { positions[quad].x = value; }
            case 1u: { positions[quad].y = value; }
            case 2u: { positions[quad].z = value; }
            default: { positions[quad].w = value; }
        }
    }
}

// A point of `dimension` coordinates from output scalar o (a multiple of
// 4 in 4D, even in 2D). Only the point's own scalars are written, so
// points never overlap. 1D and 3D points (which these pipelines do not
// take) would be written a scalar at a time.
fn store_point(to_derivatives: bool, o: u32, dimension: u32, value: vec4<real>) {
    switch dimension {
        case 4u: {
            store_quad(to_derivatives, o >> 2u, value);
        }
        case 2u: {
            store_half(to_derivatives, o >> 2u, (o >> 1u) & 1u, value.xy);
        }
        default: {
            store_scalar(to_derivatives, o, value.x);
            if (dimension > 1u) { store_scalar(to_derivatives, o + 1u, value.y); }
            if (dimension > 2u) { store_scalar(to_derivatives, o + 2u, value.z); }
        }
    }
}

fn store_position(w: TileWork, k: u32, value: vec4<real>) {
    store_point(false, w.output + k * w.dimension, w.dimension, value);
}

fn store_derivative(w: TileWork, k: u32, value: vec4<real>) {
    store_point(true, w.output + k * w.dimension, w.dimension, value);
}

// Points k and k + 1 of a 2D tile, point k at the start of an output vec4
// (w.output + 2k a multiple of 4): `write_jet`'s values for each, in one
// vec4 store per output.
fn write_jet_pair(w: TileWork, k: u32, first: HomogeneousJet, second: HomogeneousJet) {
    let a = project_jet(w.rational, first);
    let b = project_jet(w.rational, second);
    let quad = (w.output + 2u * k) >> 2u;
    store_quad(false, quad, vec4<real>(a.position.xy, b.position.xy) * w.output_scale);
    if (WITH_DERIVATIVES) {
        var derivative = vec4<real>(a.derivative.xy, b.derivative.xy) * w.output_scale;
        if (w.degree == 0u) {
            derivative = vec4<real>(0.0);
        }
        store_quad(true, quad, derivative);
    }
}
