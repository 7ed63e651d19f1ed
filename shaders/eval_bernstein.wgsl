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

// Any degree up to MAX_DEGREE: the control points sit in a local array; the
// powers of (1 - t) are tabulated per point, the powers of t grow with the sum.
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
    var control: array<vec4<f32>, MAX_POINTS>;
    var control_weights: array<f32, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        let h = load_homogeneous(w, i);
        control[i] = h.point;
        control_weights[i] = h.weight;
    }
    // complement[k] = (1 - t)^k
    var complement: array<f32, MAX_POINTS>;
    for (var k = 0u; k < w.count; k++) {
        let t = tile_parameter(w, k);
        let u = 1.0 - t;
        complement[0] = 1.0;
        for (var e = 1u; e <= n; e++) {
            complement[e] = complement[e - 1u] * u;
        }
        var position = Homogeneous(vec4<f32>(0.0), 0.0);
        var derivative = Homogeneous(vec4<f32>(0.0), 0.0);
        // t^i and t^(i-1).
        var t_power = 1.0;
        var t_power_below = 1.0;
        for (var i = 0u; i <= n; i++) {
            let h = Homogeneous(control[i], control_weights[i]);
            position = add(position, scale(h, binomial(n, i) * t_power * complement[n - i]));
            if (WITH_DERIVATIVES && i > 0u) {
                // B_{i-1,n-1}(t) = C(n-1, i-1) t^(i-1) (1-t)^(n-i)
                let lower = binomial(n - 1u, i - 1u) * t_power_below * complement[n - i];
                let previous = Homogeneous(control[i - 1u], control_weights[i - 1u]);
                derivative = add(derivative, scale(difference(h, previous), lower));
            }
            t_power_below = t_power;
            t_power *= t;
        }
        write_jet(w, k, jet_of(position, scale(derivative, f32(n))));
    }
}
