// The Bernstein basis B_{i,n}(t) = C(n, i) t^i (1 - t)^(n - i).
//
// `binomials` holds rows 0..=MAX_DEGREE of Pascal's triangle (row n starts
// at n (n + 1) / 2), rounded once to f32 on the host: exact for n <= 26.

fn binomial(n: u32, i: u32) -> f32 {
    return binomials[n * (n + 1u) / 2u + i];
}

// (1 - t)^k for k = 0..=n, by repeated multiplication.
fn complement_powers(t: f32, n: u32, powers: ptr<function, array<f32, MAX_POINTS>>) {
    let u = 1.0 - t;
    (*powers)[0] = 1.0;
    for (var k = 1u; k <= n; k++) {
        (*powers)[k] = (*powers)[k - 1u] * u;
    }
}
