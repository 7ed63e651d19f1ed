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

// Any degree up to MAX_DEGREE: the control points sit in a local array and
// are copied into a working array for each point. The triangle runs as one
// flat loop: llvmpipe's GL compiler got the nested form wrong.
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
        for (var i = 0u; i <= n; i++) {
            b[i] = control[i];
            bw[i] = control_weights[i];
        }
        // Level by level down to the two points of level n - 1, each level
        // replacing b_0 .. b_{count-1}.
        var count = n;
        var i = 0u;
        while (count > 1u) {
            b[i] = b[i] * u + b[i + 1u] * t;
            bw[i] = bw[i] * u + bw[i + 1u] * t;
            i++;
            if (i == count) {
                i = 0u;
                count--;
            }
        }
        if (n == 0u) {
            write_jet(w, k, HomogeneousJet(b[0], bw[0], vec4<f32>(0.0), 0.0));
        } else {
            let jet = jet_from_last_level(Homogeneous(b[0], bw[0]), Homogeneous(b[1], bw[1]), t, u, f32(n));
            write_jet(w, k, jet);
        }
    }
}
