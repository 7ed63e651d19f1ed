// Batched curve evaluation by the explicit Bernstein sum (shared/bernstein.wgsl).
// One invocation evaluates one tile: up to TILE_POINTS samples of a curve.

// Curves of degree <= LOW_DEGREE_MAX: control points in registers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein_low_degree(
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
        write_jet(w, k, bernstein_low_degree(w.degree, control, tile_parameter(w, k)));
    }
}


// Curves of degree LOW_DEGREE_MAX + 1 to MEDIUM_DEGREE_MAX: eight registers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein_medium_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = medium_degree_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let coefficients = bernstein_coefficients(w.degree, load_medium_degree(w));
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, bernstein_medium_degree(w.degree, coefficients, tile_parameter(w, k)));
    }
}

// Curves of degree MEDIUM_DEGREE_MAX + 1 to HIGH_DEGREE_MAX: sixteen
// registers (gpu::registers).
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein_high_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = high_degree_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let coefficients = bernstein_high_coefficients(w.degree, load_high_degree(w));
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, bernstein_high_degree(w.degree, coefficients, tile_parameter(w, k)));
    }
}

// The general tier's tiles in thirty-three registers (gpu::registers),
// run only by pipelines specialised to one degree (FIXED_SHAPE).
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein_wide_degree(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = general_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let coefficients = bernstein_wide_coefficients(w.degree, load_wide_degree(w));
    for (var k = 0u; k < w.count; k++) {
        write_jet(w, k, bernstein_wide_degree(w.degree, coefficients, tile_parameter(w, k)));
    }
}

// Any degree above HIGH_DEGREE_MAX: q and e sit in local arrays, formed once per
// tile; each point nests over them in order.
@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let index = general_tile(workgroup, lane);
    if (index == NO_TILE) {
        return;
    }
    let w = tile_work(index);
    let n = w.degree;
    var q: array<vec4<f32>, MAX_POINTS>;
    var q_weights: array<f32, MAX_POINTS>;
    var e: array<vec4<f32>, MAX_POINTS>;
    var e_weights: array<f32, MAX_POINTS>;
    var previous = load_homogeneous(w, 0u);
    q[0] = previous.point;
    q_weights[0] = previous.weight;
    for (var i = 1u; i <= n; i++) {
        let h = load_homogeneous(w, i);
        let qi = scale(h, binomial(n, i));
        q[i] = qi.point;
        q_weights[i] = qi.weight;
        let ej = scale(difference(h, previous), binomial(n - 1u, i - 1u));
        e[i - 1u] = ej.point;
        e_weights[i - 1u] = ej.weight;
        previous = h;
    }
    for (var k = 0u; k < w.count; k++) {
        let t = tile_parameter(w, k);
        let u = 1.0 - t;
        var position = Homogeneous(q[0], q_weights[0]);
        var derivative = Homogeneous(e[0], e_weights[0]);
        var t_power = 1.0;
        for (var i = 1u; i <= n; i++) {
            // t^(i-1) weights e_{i-1}, t^i weights q_i.
            if (WITH_DERIVATIVES && i < n) {
                derivative = nest(derivative, u, Homogeneous(e[i], e_weights[i]), t_power * t);
            }
            t_power *= t;
            position = nest(position, u, Homogeneous(q[i], q_weights[i]), t_power);
        }
        write_jet(w, k, jet_of(position, scale(derivative, f32(n))));
    }
}
