// The Bernstein sum C(t) = sum_i P_i C(n, i) t^i (1 - t)^(n - i).
//
// Degrees 0 to 3 write the basis out. Higher degrees nest the sum
// like Horner's rule in u = 1 - t with ascending powers of t:
//   h_0 = q_0,  h_i = h_{i-1} u + q_i t^i,  C(t) = h_n,  q_i = C(n, i) P_i
// (for n = 2: (q_0 u + q_1 t) u + q_2 t^2). No division, no table of
// powers, one pass over the points in order. The derivative
// C'(t) = n sum_j C(n-1, j) (P_{j+1} - P_j) t^j u^(n-1-j) nests the same way
// over e_j = C(n-1, j) (P_{j+1} - P_j). Rational curves use homogeneous
// points (w_i P_i, w_i). q and e depend on the curve only and are formed
// once per tile.
//
// `binomials` holds rows 0..=MAX_DEGREE of Pascal's triangle (row n starts
// at n (n + 1) / 2) in the kernel's precision: exact in f64; rounded once to
// f32 on the host, exact for n <= 26.

fn binomial(n: u32, i: u32) -> real {
    return binomials[n * (n + 1u) / 2u + i];
}

fn add(a: Homogeneous, b: Homogeneous) -> Homogeneous {
    return Homogeneous(a.point + b.point, a.weight + b.weight);
}

fn jet_of(position: Homogeneous, derivative: Homogeneous) -> HomogeneousJet {
    return HomogeneousJet(position.point, position.weight, derivative.point, derivative.weight);
}

// q_i = C(n, i) P_i and e_j = C(n-1, j) (P_{j+1} - P_j), in registers.
struct MediumDegreeBernstein {
    q: MediumDegreeControl,
    e: MediumDegreeControl,
}

// For degrees 4 to 7.
fn bernstein_medium_coefficients(n: u32, c: MediumDegreeControl) -> MediumDegreeBernstein {
    let z = Homogeneous(vec4<real>(0.0), 0.0);
    var q = MediumDegreeControl(c.p0, z, z, z, z, z, z, z);
    var e = MediumDegreeControl(z, z, z, z, z, z, z, z);
    q.p1 = scale(c.p1, binomial(n, 1u));
    q.p2 = scale(c.p2, binomial(n, 2u));
    q.p3 = scale(c.p3, binomial(n, 3u));
    q.p4 = scale(c.p4, binomial(n, 4u));
    e.p0 = difference(c.p1, c.p0);
    e.p1 = scale(difference(c.p2, c.p1), binomial(n - 1u, 1u));
    e.p2 = scale(difference(c.p3, c.p2), binomial(n - 1u, 2u));
    e.p3 = scale(difference(c.p4, c.p3), binomial(n - 1u, 3u));
    if (n >= 5u) {
        q.p5 = scale(c.p5, binomial(n, 5u));
        e.p4 = scale(difference(c.p5, c.p4), binomial(n - 1u, 4u));
    }
    if (n >= 6u) {
        q.p6 = scale(c.p6, binomial(n, 6u));
        e.p5 = scale(difference(c.p6, c.p5), binomial(n - 1u, 5u));
    }
    if (n >= 7u) {
        q.p7 = scale(c.p7, binomial(n, 7u));
        e.p6 = scale(difference(c.p7, c.p6), binomial(n - 1u, 6u));
    }
    return MediumDegreeBernstein(q, e);
}

// The nesting over registers r0..r_m for 3 <= m <= 7.
fn nest_medium_degree(m: u32, r: MediumDegreeControl, t: real, u: real) -> Homogeneous {
    let t2 = t * t;
    let t3 = t2 * t;
    var h = nest(nest(nest(r.p0, u, r.p1, t), u, r.p2, t2), u, r.p3, t3);
    var t_power = t3;
    if (m >= 4u) { t_power *= t; h = nest(h, u, r.p4, t_power); }
    if (m >= 5u) { t_power *= t; h = nest(h, u, r.p5, t_power); }
    if (m >= 6u) { t_power *= t; h = nest(h, u, r.p6, t_power); }
    if (m >= 7u) { t_power *= t; h = nest(h, u, r.p7, t_power); }
    return h;
}

// Degrees 4 to 7 with q and e in registers.
fn bernstein_medium_degree(n: u32, b: MediumDegreeBernstein, t: real) -> HomogeneousJet {
    let u = 1.0 - t;
    let position = nest_medium_degree(n, b.q, t, u);
    var derivative = Homogeneous(vec4<real>(0.0), 0.0);
    if (WITH_DERIVATIVES) {
        derivative = scale(nest_medium_degree(n - 1u, b.e, t, u), real(n));
    }
    return jet_of(position, derivative);
}

// The low tier sums its basis from the control points themselves.
fn bernstein_low_coefficients(n: u32, c: LowDegreeControl) -> LowDegreeControl {
    return c;
}

// Degrees 0 to 3 with the control points in registers and the basis
// written out: B = (u^3, 3 t u^2, 3 t^2 u, t^3) for the cubic, and so on.
fn bernstein_low_degree(degree: u32, c: LowDegreeControl, t: real) -> HomogeneousJet {
    let u = 1.0 - t;
    let p0 = c.p0;
    let p1 = c.p1;
    let p2 = c.p2;
    let p3 = c.p3;
    switch degree {
        case 0u: {
            return HomogeneousJet(p0.point, p0.weight, vec4<real>(0.0), 0.0);
        }
        case 1u: {
            let position = add(scale(p0, u), scale(p1, t));
            return jet_of(position, difference(p1, p0));
        }
        case 2u: {
            let position = add(add(scale(p0, u * u), scale(p1, 2.0 * t * u)), scale(p2, t * t));
            let derivative = add(scale(difference(p1, p0), u), scale(difference(p2, p1), t));
            return jet_of(position, scale(derivative, 2.0));
        }
        default: {
            let position = add(
                add(scale(p0, u * u * u), scale(p1, 3.0 * t * u * u)),
                add(scale(p2, 3.0 * t * t * u), scale(p3, t * t * t)),
            );
            let derivative = add(
                add(scale(difference(p1, p0), u * u), scale(difference(p2, p1), 2.0 * t * u)),
                scale(difference(p3, p2), t * t),
            );
            return jet_of(position, scale(derivative, 3.0));
        }
    }
}
