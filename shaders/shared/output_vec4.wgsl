// The evaluation kernels' outputs as arrays of vec4s, for pipelines
// specialised to curves of one dimension in the low tier
// (`gpu::shaders::Stores`), whose kernels are bound by their stores.
// Lavapipe writes a stored vector in one loop over the invocations of a
// SIMD group, whatever its width, so points go out in whole vec4s: a 4D
// point each (`write_jet_vec4`), 2D points in pairs (`write_jet_pair`),
// 1D and 3D points in fours (`write_jet_quad`), a quarter of the stores
// of shared/output_scalars.wgsl in 1D, 3D and 4D, half in 2D. The
// generated entry points (`gpu::registers::entry_point_source`) group the
// points of each tile where its output allows.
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

// A point of `dimension` coordinates from output scalar o, alone: the
// points before a tile's first whole vec4 and after its last, and every
// point of a tile whose output is not aligned for its dimension (2D at an
// odd scalar, 4D off a multiple of 4: a curve of another dimension and an
// odd length before it in the chunk). A store a coordinate; only the
// point's own scalars are written, so points never overlap.
fn store_point(to_derivatives: bool, o: u32, dimension: u32, value: vec4<real>) {
    store_scalar(to_derivatives, o, value.x);
    if (dimension > 1u) { store_scalar(to_derivatives, o + 1u, value.y); }
    if (dimension > 2u) { store_scalar(to_derivatives, o + 2u, value.z); }
    if (dimension > 3u) { store_scalar(to_derivatives, o + 3u, value.w); }
}

fn store_position(w: TileWork, k: u32, value: vec4<real>) {
    store_point(false, w.output + k * w.dimension, w.dimension, value);
}

fn store_derivative(w: TileWork, k: u32, value: vec4<real>) {
    store_point(true, w.output + k * w.dimension, w.dimension, value);
}

// Point k of a 4D tile whose output starts a vec4 (w.output a multiple
// of 4): `write_jet`'s values, in one vec4 store per output.
fn write_jet_vec4(w: TileWork, k: u32, h: HomogeneousJet) {
    let jet = project_jet(w.rational, h);
    let quad = (w.output >> 2u) + k;
    store_quad(false, quad, jet.position * w.output_scale);
    if (WITH_DERIVATIVES) {
        var derivative = jet.derivative * w.output_scale;
        if (w.degree == 0u) {
            derivative = vec4<real>(0.0);
        }
        store_quad(true, quad, derivative);
    }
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

// Output vec4s quad .. from four consecutive points, d = `dimension`
// (1 or 3) coordinates each: one vec4 in 1D, three in 3D.
fn store_four_points(to_derivatives: bool, quad: u32, dimension: u32, a: vec4<real>, b: vec4<real>, c: vec4<real>, d: vec4<real>) {
    if (dimension == 1u) {
        store_quad(to_derivatives, quad, vec4<real>(a.x, b.x, c.x, d.x));
        return;
    }
    store_quad(to_derivatives, quad, vec4<real>(a.xyz, b.x));
    store_quad(to_derivatives, quad + 1u, vec4<real>(b.yz, c.xy));
    store_quad(to_derivatives, quad + 2u, vec4<real>(c.z, d.xyz));
}

// Points k .. k + 3 of a 1D or 3D tile, point k at the start of an output
// vec4 (w.output + k d a multiple of 4): `write_jet`'s values for each.
fn write_jet_quad(w: TileWork, k: u32, h0: HomogeneousJet, h1: HomogeneousJet, h2: HomogeneousJet, h3: HomogeneousJet) {
    let a = project_jet(w.rational, h0);
    let b = project_jet(w.rational, h1);
    let c = project_jet(w.rational, h2);
    let d = project_jet(w.rational, h3);
    let quad = (w.output + k * w.dimension) >> 2u;
    let s = w.output_scale;
    store_four_points(false, quad, w.dimension, a.position * s, b.position * s, c.position * s, d.position * s);
    if (WITH_DERIVATIVES) {
        if (w.degree == 0u) {
            let zero = vec4<real>(0.0);
            store_four_points(true, quad, w.dimension, zero, zero, zero, zero);
        } else {
            store_four_points(true, quad, w.dimension, a.derivative * s, b.derivative * s, c.derivative * s, d.derivative * s);
        }
    }
}
