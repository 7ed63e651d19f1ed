// Batched curve evaluation by de Casteljau's algorithm.
//
// Rational curves run the same triangle on homogeneous points (w_i P_i, w_i)
// and divide at the end. The derivative comes from the second-to-last level:
// C'(t) = n (b_1^{n-1} - b_0^{n-1}).

@compute @workgroup_size(WORKGROUP_SIZE)
fn eval_de_casteljau(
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

    var b: array<vec4<f32>, MAX_POINTS>;
    var w: array<f32, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        let base = s.coord_offset + i * stride;
        let p = load_coords(base, s.dimension);
        if (s.rational) {
            let weight = coords[base + s.dimension];
            b[i] = p * weight;
            w[i] = weight;
        } else {
            b[i] = p;
        }
    }

    let t = s.t;
    let u = 1.0 - t;
    // Reduce n + 1 points to the two of level n - 1.
    for (var count = n; count > 1u; count--) {
        de_casteljau_level(&b, count, t, u);
        if (s.rational) {
            de_casteljau_level_weights(&w, count, t, u);
        }
    }

    var position = b[0];
    var derivative = vec4<f32>(0.0);
    var weight = w[0];
    var weight_derivative = 0.0;
    if (n > 0u) {
        let degree = f32(n);
        position = b[0] * u + b[1] * t;
        derivative = degree * (b[1] - b[0]);
        if (s.rational) {
            weight = w[0] * u + w[1] * t;
            weight_derivative = degree * (w[1] - w[0]);
        }
    }

    if (s.rational) {
        write_jet(s, project_homogeneous(position, weight, derivative, weight_derivative));
    } else {
        write_jet(s, Jet(position, derivative));
    }
}
