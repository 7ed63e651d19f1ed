//! The Bernstein basis and the matrix forms of Bézier curves.
//!
//! `B_{i,n}(t) = C(n, i) t^i (1 - t)^(n - i)` for `0 <= i <= n`, and 0 for
//! any other `i`. A Bézier curve is `C(t) = sum_i P_i B_{i,n}(t)`.

/// `C(n, k)`, the binomial coefficient, as an `f64`.
///
/// Exact while the result is below 2^53 (every `n <= 56`), correctly
/// rounded up to `n = 120`, and within a relative `k 2^-53` beyond (no
/// overflow for any `n`: values past f64, from about `n = 1030`, come out
/// as infinity); 0 when `k > n`.
///
/// ```
/// assert_eq!(gputess::curve::binomial(5, 2), 10.0);
/// assert_eq!(gputess::curve::binomial(3, 4), 0.0);
/// let c = gputess::curve::binomial(200, 100); // 9.054851465610328e58
/// assert!((c / 9.054851465610328e58 - 1.0).abs() < 1e-13);
/// ```
#[must_use]
pub fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    // Multiplicative formula in u128: every partial product C(n-k+i, i) is
    // an integer, so the division is exact while the product fits (for
    // every n <= 120); past that, the same formula continues in f64, within
    // a relative k u.
    let mut c: u128 = 1;
    for i in 1..=k {
        match c.checked_mul((n - k + i) as u128) {
            Some(product) => c = product / i as u128,
            None => {
                let mut f = c as f64;
                for j in i..=k {
                    f = f * (n - k + j) as f64 / j as f64;
                }
                return f;
            }
        }
    }
    c as f64
}

/// `B_{i,n}(t) = C(n, i) t^i (1 - t)^(n - i)`; 0 when `i > n`.
///
/// ```
/// use gputess::curve::bernstein;
/// // B_{1,2}(t) = 2 t (1 - t)
/// assert_eq!(bernstein(1, 2, 0.25), 2.0 * 0.25 * 0.75);
/// ```
#[must_use]
pub fn bernstein(i: usize, n: usize, t: f64) -> f64 {
    if i > n {
        return 0.0;
    }
    binomial(n, i) * t.powi(i as i32) * (1.0 - t).powi((n - i) as i32)
}

/// All `n + 1` basis values `B_{0,n}(t) .. B_{n,n}(t)` by the recursion
/// `B_{i,n} = (1 - t) B_{i,n-1} + t B_{i-1,n-1}`, which uses only convex
/// combinations and so stays non-negative and sums to 1 up to rounding.
///
/// ```
/// let b = gputess::curve::bernstein_all(3, 0.5);
/// assert_eq!(b, vec![0.125, 0.375, 0.375, 0.125]);
/// ```
#[must_use]
pub fn bernstein_all(n: usize, t: f64) -> Vec<f64> {
    let mut basis = vec![0.0; n + 1];
    basis[0] = 1.0;
    let s = 1.0 - t;
    for degree in 1..=n {
        // Walk down so each entry still holds degree - 1 values when read.
        for i in (1..=degree).rev() {
            basis[i] = s * basis[i] + t * basis[i - 1];
        }
        basis[0] *= s;
    }
    basis
}

/// `d/dt B_{i,n}(t) = n (B_{i-1,n-1}(t) - B_{i,n-1}(t))`.
///
/// ```
/// use gputess::curve::bernstein_derivative;
/// // B_{0,1}(t) = 1 - t has derivative -1.
/// assert_eq!(bernstein_derivative(0, 1, 0.3), -1.0);
/// ```
#[must_use]
pub fn bernstein_derivative(i: usize, n: usize, t: f64) -> f64 {
    if n == 0 || i > n {
        return 0.0;
    }
    let left = if i == 0 {
        0.0
    } else {
        bernstein(i - 1, n - 1, t)
    };
    n as f64 * (left - bernstein(i, n - 1, t))
}

/// The `(n + 1) x (n + 1)` matrix `M` of the matrix form
/// `C(t) = [1 t t^2 .. t^n] M [P_0 .. P_n]^T`, row-major:
/// `M[k][i] = (-1)^(k - i) C(n, k) C(k, i)` for `i <= k`, else 0.
///
/// Row `k` of `M P` is the power-basis coefficient of `t^k`.
///
/// ```
/// let m = gputess::curve::bezier_matrix(3);
/// assert_eq!(m[1], vec![-3.0, 3.0, 0.0, 0.0]);
/// ```
#[must_use]
pub fn bezier_matrix(n: usize) -> Vec<Vec<f64>> {
    (0..=n)
        .map(|k| {
            (0..=n)
                .map(|i| {
                    if i > k {
                        0.0
                    } else {
                        let sign = if (k - i) % 2 == 0 { 1.0 } else { -1.0 };
                        sign * binomial(n, k) * binomial(k, i)
                    }
                })
                .collect()
        })
        .collect()
}

/// The inverse of [`bezier_matrix`]: `P = M^-1 A` maps power-basis
/// coefficients `A` to control points, `M^-1[i][k] = C(i, k) / C(n, k)`
/// for `k <= i` (from `t^k = sum_{i>=k} C(i,k)/C(n,k) B_{i,n}(t)`).
///
/// ```
/// let inv = gputess::curve::bezier_matrix_inverse(2);
/// assert_eq!(inv[1], vec![1.0, 0.5, 0.0]);
/// ```
#[must_use]
pub fn bezier_matrix_inverse(n: usize) -> Vec<Vec<f64>> {
    (0..=n)
        .map(|i| {
            (0..=n)
                .map(|k| {
                    if k > i {
                        0.0
                    } else {
                        binomial(i, k) / binomial(n, k)
                    }
                })
                .collect()
        })
        .collect()
}

/// `M` for a line: `C(t) = P0 + t (P1 - P0)`.
pub const LINEAR_MATRIX: [[f64; 2]; 2] = [[1.0, 0.0], [-1.0, 1.0]];

/// `M` for a quadratic: `C(t) = P0 + 2t (P1 - P0) + t^2 (P0 - 2 P1 + P2)`.
pub const QUADRATIC_MATRIX: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [-2.0, 2.0, 0.0], [1.0, -2.0, 1.0]];

/// `M` for a cubic, the classic Bézier basis matrix.
pub const CUBIC_MATRIX: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [-3.0, 3.0, 0.0, 0.0],
    [3.0, -6.0, 3.0, 0.0],
    [-1.0, 3.0, -3.0, 1.0],
];

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> impl Iterator<Item = f64> {
        (0..=64).map(|j| j as f64 / 64.0)
    }

    #[test]
    fn binomial_rows_follow_pascal() {
        // Exact while C(n, k) < 2^53, i.e. for every n <= 56.
        for n in 1..=56 {
            for k in 1..n {
                assert_eq!(
                    binomial(n, k),
                    binomial(n - 1, k - 1) + binomial(n - 1, k),
                    "C({n},{k})"
                );
            }
        }
        assert_eq!(binomial(32, 16), 601_080_390.0);
    }

    #[test]
    fn basis_is_non_negative_and_a_partition_of_unity() {
        for n in 0..=32 {
            for t in grid() {
                let direct: Vec<f64> = (0..=n).map(|i| bernstein(i, n, t)).collect();
                let recursive = bernstein_all(n, t);
                let sum: f64 = direct.iter().sum();
                assert!((sum - 1.0).abs() < 1e-13, "n={n} t={t} sum={sum}");
                for (i, (&d, &r)) in direct.iter().zip(&recursive).enumerate() {
                    assert!(d >= 0.0 && r >= 0.0, "negative B_{i},{n}({t})");
                    assert!((d - r).abs() < 1e-14, "B_{i},{n}({t}): {d} vs {r}");
                }
            }
        }
    }

    #[test]
    fn basis_is_symmetric() {
        for n in 0..=20 {
            for i in 0..=n {
                for t in grid() {
                    let a = bernstein(i, n, t);
                    let b = bernstein(n - i, n, 1.0 - t);
                    assert!((a - b).abs() < 1e-15, "B_{i},{n}({t}) = {a}, mirror {b}");
                }
            }
        }
    }

    #[test]
    fn recursion_identity_holds() {
        for n in 1..=20 {
            for i in 0..=n {
                for t in grid() {
                    let lower_left = if i == 0 {
                        0.0
                    } else {
                        bernstein(i - 1, n - 1, t)
                    };
                    let rhs = (1.0 - t) * bernstein(i, n - 1, t) + t * lower_left;
                    assert!((bernstein(i, n, t) - rhs).abs() < 1e-15);
                }
            }
        }
    }

    #[test]
    fn derivative_identity_matches_finite_differences() {
        let h = 1e-6;
        for n in 1..=12 {
            for i in 0..=n {
                for t in (1..64).map(|j| j as f64 / 64.0) {
                    let fd = (bernstein(i, n, t + h) - bernstein(i, n, t - h)) / (2.0 * h);
                    let exact = bernstein_derivative(i, n, t);
                    assert!(
                        (fd - exact).abs() < 1e-6 * (1.0 + exact.abs()),
                        "n={n} i={i}"
                    );
                }
            }
        }
    }

    #[test]
    fn named_matrices_match_the_general_form() {
        let check = |n: usize, named: &[&[f64]]| {
            let general = bezier_matrix(n);
            for (row, named_row) in general.iter().zip(named) {
                assert_eq!(row.as_slice(), *named_row);
            }
        };
        check(
            1,
            &LINEAR_MATRIX
                .map(|r| r.to_vec())
                .iter()
                .map(|r| r.as_slice())
                .collect::<Vec<_>>(),
        );
        check(
            2,
            &QUADRATIC_MATRIX
                .map(|r| r.to_vec())
                .iter()
                .map(|r| r.as_slice())
                .collect::<Vec<_>>(),
        );
        check(
            3,
            &CUBIC_MATRIX
                .map(|r| r.to_vec())
                .iter()
                .map(|r| r.as_slice())
                .collect::<Vec<_>>(),
        );
    }

    #[test]
    fn matrix_inverse_is_the_inverse() {
        for n in 0..=16 {
            let m = bezier_matrix(n);
            let inv = bezier_matrix_inverse(n);
            for (r, row) in m.iter().enumerate() {
                for c in 0..=n {
                    let dot: f64 = row
                        .iter()
                        .zip(&inv)
                        .map(|(a, inv_row)| a * inv_row[c])
                        .sum();
                    let expected = if r == c { 1.0 } else { 0.0 };
                    assert!((dot - expected).abs() < 1e-9, "n={n} ({r},{c}) = {dot}");
                }
            }
        }
    }
}
