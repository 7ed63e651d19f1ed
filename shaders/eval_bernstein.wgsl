// Batched curve evaluation by the explicit Bernstein sum
// C(t) = sum_i P_i C(n, i) t^i (1 - t)^(n - i), and on request
// C'(t) = n sum_i (P_{i+1} - P_i) C(n-1, i) t^i (1 - t)^(n-1-i).
//
// Rational curves sum homogeneous points (w_i P_i, w_i) and divide at the
// end. Only the powers of (1 - t) are kept in an array; the powers of t grow
// with the loop.

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_bernstein(
    @builtin(workgroup_id) workgroup_id: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let workgroup = linear_workgroup(workgroup_id);
    let point = workgroup * WORKGROUP_SIZE + lane;
    if (point >= chunk.point_count) {
        return;
    }
    let s = locate_sample(workgroup, point);
    let n = s.degree;
    let stride = point_stride(s);
    let t = s.t;

    var complement: array<f32, MAX_POINTS>;
    complement_powers(t, n, &complement);

    var position = vec4<f32>(0.0);
    var weight = 0.0;
    var derivative = vec4<f32>(0.0);
    var weight_derivative = 0.0;
    var previous = vec4<f32>(0.0);
    var previous_weight = 0.0;
    // t^i and t^(i-1).
    var t_power = 1.0;
    var t_power_below = 1.0;
    for (var i = 0u; i <= n; i++) {
        let base = s.coord_offset + i * stride;
        var h = load_coords(base, s.dimension);
        var h_weight = 1.0;
        if (s.rational) {
            h_weight = coords[base + s.dimension];
            h = h * h_weight;
        }
        let basis = binomial(n, i) * t_power * complement[n - i];
        position += h * basis;
        weight += h_weight * basis;
        if (WITH_DERIVATIVES && i > 0u) {
            // B_{i-1,n-1}(t) = C(n-1, i-1) t^(i-1) (1-t)^(n-i)
            let lower = binomial(n - 1u, i - 1u) * t_power_below * complement[n - i];
            derivative += (h - previous) * lower;
            weight_derivative += (h_weight - previous_weight) * lower;
        }
        previous = h;
        previous_weight = h_weight;
        t_power_below = t_power;
        t_power *= t;
    }
    let degree = f32(n);
    derivative *= degree;
    weight_derivative *= degree;

    if (s.rational) {
        write_jet(s, project_homogeneous(position, weight, derivative, weight_derivative));
    } else {
        write_jet(s, Jet(position, derivative));
    }
}
