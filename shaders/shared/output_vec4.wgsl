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

// Point k of a 4D tile whose output starts a vec4 (w.output a multiple
// of 4): `write_jet`'s values, in one vec4 store per output.
fn write_jet_vec4(w: TileWork, k: u32, h: HomogeneousJet) {
    let jet = output_jet(w, h);
    let quad = (w.output >> 2u) + k;
    store_quad(false, quad, jet.position);
    if (WITH_DERIVATIVES) {
        store_quad(true, quad, jet.derivative);
    }
}

// Points k and k + 1 of a 2D tile, point k at the start of an output vec4
// (w.output + 2k a multiple of 4): `write_jet`'s values for each, in one
// vec4 store per output.
fn write_jet_pair(w: TileWork, k: u32, first: HomogeneousJet, second: HomogeneousJet) {
    let a = output_jet(w, first);
    let b = output_jet(w, second);
    let quad = (w.output + 2u * k) >> 2u;
    store_quad(false, quad, vec4<real>(a.position.xy, b.position.xy));
    if (WITH_DERIVATIVES) {
        store_quad(true, quad, vec4<real>(a.derivative.xy, b.derivative.xy));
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
    let a = output_jet(w, h0);
    let b = output_jet(w, h1);
    let c = output_jet(w, h2);
    let d = output_jet(w, h3);
    let quad = (w.output + k * w.dimension) >> 2u;
    store_four_points(false, quad, w.dimension, a.position, b.position, c.position, d.position);
    if (WITH_DERIVATIVES) {
        store_four_points(true, quad, w.dimension, a.derivative, b.derivative, c.derivative, d.derivative);
    }
}
