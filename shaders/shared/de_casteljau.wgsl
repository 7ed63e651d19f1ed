// One de Casteljau level in place: b_i <- (1 - t) b_i + t b_{i+1} for
// i < count. Every step is a convex combination, hence backward stable.

fn de_casteljau_level(b: ptr<function, array<vec4<f32>, MAX_POINTS>>, count: u32, t: f32, u: f32) {
    for (var i = 0u; i < count; i++) {
        (*b)[i] = (*b)[i] * u + (*b)[i + 1u] * t;
    }
}

fn de_casteljau_level_weights(w: ptr<function, array<f32, MAX_POINTS>>, count: u32, t: f32, u: f32) {
    for (var i = 0u; i < count; i++) {
        (*w)[i] = (*w)[i] * u + (*w)[i + 1u] * t;
    }
}
