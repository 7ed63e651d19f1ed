// De Casteljau's algorithm: repeated convex combinations
// b_i <- (1 - t) b_i + t b_{i+1} (backward stable), on homogeneous points
// (w_i P_i, w_i) for rational curves. The derivative comes from the
// second-to-last level: C'(t) = n (b_1^{n-1} - b_0^{n-1}).

// The last step from level n - 1 (b0, b1): the point and n (b1 - b0).
fn jet_from_last_level(b0: Homogeneous, b1: Homogeneous, t: f32, u: f32, degree: f32) -> HomogeneousJet {
    let p = blend(b0, b1, t, u);
    return HomogeneousJet(p.point, p.weight, degree * (b1.point - b0.point), degree * (b1.weight - b0.weight));
}

// Degrees 0 to 3 with the control points in registers.
fn de_casteljau_low_degree(degree: u32, c: LowDegreeControl, t: f32) -> HomogeneousJet {
    let u = 1.0 - t;
    let p0 = c.p0;
    let p1 = c.p1;
    let p2 = c.p2;
    let p3 = c.p3;
    switch degree {
        case 0u: {
            return HomogeneousJet(p0.point, p0.weight, vec4<f32>(0.0), 0.0);
        }
        case 1u: {
            return jet_from_last_level(p0, p1, t, u, 1.0);
        }
        case 2u: {
            return jet_from_last_level(blend(p0, p1, t, u), blend(p1, p2, t, u), t, u, 2.0);
        }
        default: {
            let a0 = blend(p0, p1, t, u);
            let a1 = blend(p1, p2, t, u);
            let a2 = blend(p2, p3, t, u);
            return jet_from_last_level(blend(a0, a1, t, u), blend(a1, a2, t, u), t, u, 3.0);
        }
    }
}
