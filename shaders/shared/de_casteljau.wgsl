// De Casteljau's algorithm on one curve of the batch: repeated convex
// combinations b_i <- (1 - t) b_i + t b_{i+1} (backward stable), on
// homogeneous points (w_i P_i, w_i) for rational curves. The derivative
// comes from the second-to-last level: C'(t) = n (b_1^{n-1} - b_0^{n-1}).
//
// The working arrays are local to this function: passing them by pointer
// to helpers miscompiled on the GL backend.

fn de_casteljau_jet(s: Sample) -> HomogeneousJet {
    let n = s.degree;
    let stride = point_stride(s);
    var b: array<vec4<f32>, MAX_POINTS>;
    var w: array<f32, MAX_POINTS>;
    for (var k = 0u; k <= n; k++) {
        let base = s.coord_offset + k * stride;
        let p = load_coords(base, s.dimension);
        var weight = 1.0;
        if (s.rational) {
            weight = coords[base + s.dimension];
        }
        b[k] = select(p, p * weight, s.rational);
        w[k] = weight;
    }

    let t = s.t;
    let u = 1.0 - t;
    // Reduce n + 1 points to the two of level n - 1: level by level, each
    // replacing b_0 .. b_{count-1}. One flat loop over the triangle rather
    // than two nested ones: llvmpipe's GL compiler got the nested form wrong.
    var count = n;
    var i = 0u;
    while (count > 1u) {
        b[i] = b[i] * u + b[i + 1u] * t;
        w[i] = w[i] * u + w[i + 1u] * t;
        i++;
        if (i == count) {
            i = 0u;
            count--;
        }
    }

    var jet = HomogeneousJet(b[0], 1.0, vec4<f32>(0.0), 0.0);
    if (s.rational) {
        jet.weight = w[0];
    }
    if (n > 0u) {
        let degree = f32(n);
        jet.position = b[0] * u + b[1] * t;
        jet.derivative = degree * (b[1] - b[0]);
        if (s.rational) {
            jet.weight = w[0] * u + w[1] * t;
            jet.weight_derivative = degree * (w[1] - w[0]);
        }
    }
    return jet;
}
