// Batched curve evaluation by de Casteljau's algorithm (shared/de_casteljau.wgsl).
// One invocation evaluates one tile: up to TILE_POINTS samples of a curve.

// Curves of degree <= LOW_DEGREE_MAX: control points in registers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau_low_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = low_degree_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let control = load_low_degree(w);
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, de_casteljau_low_degree(w.degree, control, tile_parameter(w, k)));
    }
}


// Curves of degree LOW_DEGREE_MAX + 1 to MEDIUM_DEGREE_MAX: eight registers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau_medium_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = medium_degree_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let control = load_medium_degree(w);
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, de_casteljau_medium_degree(w.degree, control, tile_parameter(w, k)));
    }
}

// Curves of degree MEDIUM_DEGREE_MAX + 1 to HIGH_DEGREE_MAX: sixteen
// registers, the triangle written out per degree (gpu::registers).
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau_high_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = high_degree_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let control = load_high_degree(w);
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, de_casteljau_high_degree(w.degree, control, tile_parameter(w, k)));
    }
}

// The general tier's tiles in thirty-three registers (gpu::registers),
// run only by pipelines specialised to one degree (FIXED_SHAPE), where the
// compiler keeps just that degree's triangle.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau_wide_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = general_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let control = load_wide_degree(w);
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, de_casteljau_wide_degree(w.degree, control, tile_parameter(w, k)));
    }
}

// Degrees above HIGH_DEGREE_MAX (up to MAX_DEGREE; the host routes
// nothing lower here): the control points sit in a local array.
// The first level reads them and writes the working array; the later levels
// run in place, carrying b_{i+1} in a register so each step loads one point.
// The triangle is one flat loop: llvmpipe's GL compiler got nested loops
// over it wrong.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = general_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let n = w.degree;
    var control: array<vec4<f32>, MAX_POINTS>;
    var control_weights: array<f32, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        let h = load_homogeneous(w, i);
        control[i] = h.point;
        control_weights[i] = h.weight;
    }
    var b: array<vec4<f32>, MAX_POINTS>;
    var bw: array<f32, MAX_POINTS>;
    for (var k = 0u; k < w.count; k++) {
        let t = tile_parameter(w, k);
        let u = 1.0 - t;
        // Level 1: b_i = (1 - t) P_i + t P_{i+1}, i < n.
        var left = Homogeneous(control[0], control_weights[0]);
        for (var i = 0u; i < n; i++) {
            let right = Homogeneous(control[i + 1u], control_weights[i + 1u]);
            let blended = blend(left, right, t, u);
            b[i] = blended.point;
            bw[i] = blended.weight;
            left = right;
        }
        // Levels 2 .. n - 1, each replacing b_0 .. b_{count-1}, down to the
        // two points of level n - 1.
        var count = n - 1u;
        var i = 0u;
        left = Homogeneous(b[0], bw[0]);
        while (count > 1u) {
            let right = Homogeneous(b[i + 1u], bw[i + 1u]);
            let blended = blend(left, right, t, u);
            b[i] = blended.point;
            bw[i] = blended.weight;
            left = right;
            i++;
            if (i == count) {
                i = 0u;
                count--;
                left = Homogeneous(b[0], bw[0]);
            }
        }
        let jet = jet_from_last_level(Homogeneous(b[0], bw[0]), Homogeneous(b[1], bw[1]), t, u, f32(n));
        write_jet(w, k, jet);
    }
}
