// The explicit Bernstein sum:
// C(t) = sum_i P_i C(n, i) t^i (1 - t)^(n - i), and
// C'(t) = n sum_i (P_{i+1} - P_i) C(n-1, i) t^i (1 - t)^(n-1-i),
// on homogeneous points (w_i P_i, w_i) for rational curves.
//
// `binomials` holds rows 0..=MAX_DEGREE of Pascal's triangle (row n starts
// at n (n + 1) / 2), rounded once to f32 on the host: exact for n <= 26.

fn binomial(n: u32, i: u32) -> f32 {
    return binomials[n * (n + 1u) / 2u + i];
}

fn scale(p: Homogeneous, s: f32) -> Homogeneous {
    return Homogeneous(p.point * s, p.weight * s);
}

fn add(a: Homogeneous, b: Homogeneous) -> Homogeneous {
    return Homogeneous(a.point + b.point, a.weight + b.weight);
}

fn difference(a: Homogeneous, b: Homogeneous) -> Homogeneous {
    return Homogeneous(a.point - b.point, a.weight - b.weight);
}

fn jet_of(position: Homogeneous, derivative: Homogeneous) -> HomogeneousJet {
    return HomogeneousJet(position.point, position.weight, derivative.point, derivative.weight);
}

// Degrees 0 to 3 with the control points in registers and the basis
// written out: B = (u^3, 3 t u^2, 3 t^2 u, t^3) for the cubic, and so on.
fn bernstein_low_degree(degree: u32, c: LowDegreeControl, t: f32) -> HomogeneousJet {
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
