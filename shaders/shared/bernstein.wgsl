// The explicit Bernstein sum on one curve of the batch:
// C(t) = sum_i P_i C(n, i) t^i (1 - t)^(n - i), and
// C'(t) = n sum_i (P_{i+1} - P_i) C(n-1, i) t^i (1 - t)^(n-1-i),
// on homogeneous points (w_i P_i, w_i) for rational curves.
//
// `binomials` holds rows 0..=MAX_DEGREE of Pascal's triangle (row n starts
// at n (n + 1) / 2), rounded once to f32 on the host: exact for n <= 26.
// Only the powers of (1 - t) are kept in an array; the powers of t grow
// with the loop.

fn binomial(n: u32, i: u32) -> f32 {
    return binomials[n * (n + 1u) / 2u + i];
}

fn bernstein_jet(s: Sample) -> HomogeneousJet {
    let n = s.degree;
    let stride = point_stride(s);
    let t = s.t;
    let u = 1.0 - t;

    // complement[k] = (1 - t)^k
    var complement: array<f32, MAX_POINTS>;
    complement[0] = 1.0;
    for (var k = 1u; k <= n; k++) {
        complement[k] = complement[k - 1u] * u;
    }

    var jet = HomogeneousJet(vec4<f32>(0.0), 0.0, vec4<f32>(0.0), 0.0);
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
        jet.position += h * basis;
        jet.weight += h_weight * basis;
        if (WITH_DERIVATIVES && i > 0u) {
            // B_{i-1,n-1}(t) = C(n-1, i-1) t^(i-1) (1-t)^(n-i)
            let lower = binomial(n - 1u, i - 1u) * t_power_below * complement[n - i];
            jet.derivative += (h - previous) * lower;
            jet.weight_derivative += (h_weight - previous_weight) * lower;
        }
        previous = h;
        previous_weight = h_weight;
        t_power_below = t_power;
        t_power *= t;
    }
    let degree = f32(n);
    jet.derivative *= degree;
    jet.weight_derivative *= degree;
    return jet;
}
