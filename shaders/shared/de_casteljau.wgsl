// De Casteljau's algorithm: repeated convex combinations
// b_i <- (1 - t) b_i + t b_{i+1} (backward stable), on homogeneous points
// (w_i P_i, w_i) for rational curves. The derivative comes from the
// second-to-last level: C'(t) = n (b_1^{n-1} - b_0^{n-1}).

// The last step from level n - 1 (b0, b1): the point and n (b1 - b0).
fn jet_from_last_level(b0: Homogeneous, b1: Homogeneous, t: real, u: real, degree: real) -> HomogeneousJet {
    let p = blend(b0, b1, t, u);
    return HomogeneousJet(p.point, p.weight, degree * (b1.point - b0.point), degree * (b1.weight - b0.weight));
}

// Degrees 0 to 3 with the control points in registers, written out.
fn de_casteljau_low_degree(n: u32, c: LowDegreeControl, t: real) -> HomogeneousJet {
    let u = 1.0 - t;
    switch n {
        case 0u: {
            return HomogeneousJet(c.p0.point, c.p0.weight, vec4<real>(0.0), 0.0);
        }
        case 1u: {
            return jet_from_last_level(c.p0, c.p1, t, u, 1.0);
        }
        case 2u: {
            return jet_from_last_level(blend(c.p0, c.p1, t, u), blend(c.p1, c.p2, t, u), t, u, 2.0);
        }
        default: {
            let a0 = blend(c.p0, c.p1, t, u);
            let a1 = blend(c.p1, c.p2, t, u);
            let a2 = blend(c.p2, c.p3, t, u);
            return jet_from_last_level(blend(a0, a1, t, u), blend(a1, a2, t, u), t, u, 3.0);
        }
    }
}

// Degrees 4 to 7 in eight registers: n - 1 levels that blend neighbours in
// place, b_i <- (1 - t) b_i + t b_{i+1}, in ascending order so that b_i still
// reads the previous level's b_{i+1}. Blends past a level's last point only
// touch unused registers; the arithmetic on the used ones is the triangle's.
fn de_casteljau_medium_degree(n: u32, c: MediumDegreeControl, t: real) -> HomogeneousJet {
    let u = 1.0 - t;
    var b0 = c.p0;
    var b1 = c.p1;
    var b2 = c.p2;
    var b3 = c.p3;
    var b4 = c.p4;
    var b5 = c.p5;
    var b6 = c.p6;
    for (var level = 1u; level < n; level++) {
        b0 = blend(b0, b1, t, u);
        b1 = blend(b1, b2, t, u);
        b2 = blend(b2, b3, t, u);
        b3 = blend(b3, b4, t, u);
        b4 = blend(b4, b5, t, u);
        b5 = blend(b5, b6, t, u);
        b6 = blend(b6, c.p7, t, u);
    }
    return jet_from_last_level(b0, b1, t, u, real(n));
}
