//! Cubic Hermite segments and splines: a cubic given by its end points
//! `P0`, `P1` and end tangents `m0`, `m1`,
//!
//! `C(t) = H0(t) P0 + H1(t) P1 + H2(t) m0 + H3(t) m1`, `t` in `[0, 1]`,
//!
//! with `C(0) = P0`, `C(1) = P1`, `C'(0) = m0`, `C'(1) = m1`. Every segment
//! is the cubic Bézier curve `[P0, P0 + m0/3, P1 - m1/3, P1]`, which is how
//! the evaluators see it.

use super::bezier::BezierCurve;
use super::point::{ControlPoint, Point, MAX_DIMENSION};
use crate::error::CurveError;

/// The cubic Hermite basis `[H0, H1, H2, H3]` at `t`, the weights of
/// `P0`, `P1`, `m0`, `m1`:
///
/// `H0 = 2t^3 - 3t^2 + 1`, `H1 = -2t^3 + 3t^2`, `H2 = t^3 - 2t^2 + t`,
/// `H3 = t^3 - t^2`.
///
/// ```
/// use gputess::curve::hermite::hermite_basis;
/// assert_eq!(hermite_basis(0.5), [0.5, 0.5, 0.125, -0.125]);
/// ```
#[must_use]
pub fn hermite_basis(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        -2.0 * t3 + 3.0 * t2,
        t3 - 2.0 * t2 + t,
        t3 - t2,
    ]
}

/// The derivatives `[H0', H1', H2', H3']` at `t`:
///
/// `H0' = 6t^2 - 6t`, `H1' = -6t^2 + 6t`, `H2' = 3t^2 - 4t + 1`,
/// `H3' = 3t^2 - 2t`.
///
/// ```
/// use gputess::curve::hermite::hermite_basis_derivative;
/// // C'(0) = m0 and C'(1) = m1.
/// assert_eq!(hermite_basis_derivative(0.0), [0.0, 0.0, 1.0, 0.0]);
/// assert_eq!(hermite_basis_derivative(1.0), [0.0, 0.0, 0.0, 1.0]);
/// ```
#[must_use]
pub fn hermite_basis_derivative(t: f64) -> [f64; 4] {
    let t2 = t * t;
    [
        6.0 * t2 - 6.0 * t,
        -6.0 * t2 + 6.0 * t,
        3.0 * t2 - 4.0 * t + 1.0,
        3.0 * t2 - 2.0 * t,
    ]
}

/// The smoothstep `ease(t) = t^2 (3 - 2t)`, which is `H1(t)`: 0 at 0, 1 at
/// 1, with zero slope at both ends.
///
/// ```
/// use gputess::curve::hermite::ease;
/// assert_eq!((ease(0.0), ease(0.5), ease(1.0)), (0.0, 0.5, 1.0));
/// ```
#[must_use]
pub fn ease(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// The Hermite basis matrix `M` in power form, with the convention of
/// [`crate::curve::CUBIC_MATRIX`]: row `k` holds the coefficients of
/// `t^k`, column `j` belongs to the `j`-th of `[P0, P1, m0, m1]`, so
///
/// `C(t) = [1 t t^2 t^3] M [P0 P1 m0 m1]^T`.
///
/// ```
/// use gputess::curve::hermite::{hermite_basis, HERMITE_MATRIX};
/// let t: f64 = 0.3;
/// let powers = [1.0, t, t * t, t * t * t];
/// let h = hermite_basis(t);
/// for j in 0..4 {
///     let from_matrix: f64 = (0..4).map(|k| powers[k] * HERMITE_MATRIX[k][j]).sum();
///     assert!((from_matrix - h[j]).abs() < 1e-15);
/// }
/// ```
pub const HERMITE_MATRIX: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [-3.0, 3.0, -2.0, -1.0],
    [2.0, -2.0, 1.0, 1.0],
];

/// `M^-1`, the change of basis back: from the power coefficients
/// `C(t) = a0 + a1 t + a2 t^2 + a3 t^3` to the Hermite data,
/// `[P0 P1 m0 m1]^T = M^-1 [a0 a1 a2 a3]^T`, that is `P0 = a0`,
/// `P1 = a0 + a1 + a2 + a3`, `m0 = a1`, `m1 = a1 + 2 a2 + 3 a3`.
///
/// ```
/// use gputess::curve::hermite::HERMITE_MATRIX_INVERSE;
/// // C(t) = t^2: P0 = 0, P1 = 1, m0 = 0, m1 = 2.
/// let a = [0.0, 0.0, 1.0, 0.0];
/// let data: Vec<f64> = HERMITE_MATRIX_INVERSE
///     .iter()
///     .map(|row| row.iter().zip(&a).map(|(m, x)| m * x).sum())
///     .collect();
/// assert_eq!(data, [0.0, 1.0, 0.0, 2.0]);
/// ```
pub const HERMITE_MATRIX_INVERSE: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [1.0, 1.0, 1.0, 1.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 1.0, 2.0, 3.0],
];

/// The Hermite-to-Bézier matrix `K`: `[B0 B1 B2 B3]^T = K [P0 P1 m0 m1]^T`,
/// so `B0 = P0`, `B1 = P0 + m0/3`, `B2 = P1 - m1/3`, `B3 = P1` (from
/// `C'(0) = 3 (B1 - B0)` and `C'(1) = 3 (B3 - B2)`); equal to
/// `CUBIC_MATRIX^-1 HERMITE_MATRIX`.
///
/// ```
/// use gputess::curve::hermite::hermite_to_bezier_matrix;
/// let k = hermite_to_bezier_matrix();
/// assert_eq!(k[1], [1.0, 0.0, 1.0 / 3.0, 0.0]);
/// ```
#[must_use]
pub fn hermite_to_bezier_matrix() -> [[f64; 4]; 4] {
    const THIRD: f64 = 1.0 / 3.0;
    [
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, THIRD, 0.0],
        [0.0, 1.0, 0.0, -THIRD],
        [0.0, 1.0, 0.0, 0.0],
    ]
}

/// One cubic Hermite segment in dimension 1 to 4: end points `p0`, `p1`,
/// end tangents `m0 = C'(0)`, `m1 = C'(1)` (with respect to `t` in
/// `[0, 1]`).
///
/// ```
/// use gputess::curve::hermite::HermiteSegment;
/// let s = HermiteSegment::new(&[0.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], &[0.0, -1.0])?;
/// assert_eq!(&s.eval(1.0)[..], &[1.0, 0.0]);
/// let bezier = s.to_bezier()?;
/// assert_eq!(bezier.point(1), &[0.0, 1.0 / 3.0]);
/// assert!((bezier.eval(0.3)[1] - s.eval(0.3)[1]).abs() < 1e-15);
/// # Ok::<(), gputess::CurveError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HermiteSegment {
    dimension: usize,
    p0: [f64; MAX_DIMENSION],
    p1: [f64; MAX_DIMENSION],
    m0: [f64; MAX_DIMENSION],
    m1: [f64; MAX_DIMENSION],
}

impl HermiteSegment {
    /// A segment from slices of one length, 1 to 4.
    ///
    /// # Errors
    /// [`CurveError::UnsupportedDimension`]; [`CurveError::MixedDimension`]
    /// (point 1) or [`CurveError::TangentDimension`] (tangent 0 or 1) when
    /// the lengths differ from `p0`'s; [`CurveError::NonFiniteCoordinate`]
    /// or [`CurveError::NonFiniteTangent`] for NaN or infinity.
    pub fn new(p0: &[f64], p1: &[f64], m0: &[f64], m1: &[f64]) -> Result<Self, CurveError> {
        let dimension = validate_points(&[p0, p1])?;
        validate_tangents(&[m0, m1], dimension)?;
        Ok(Self::new_unchecked(dimension, p0, p1, m0, m1))
    }

    /// A segment from typed points (arrays or glam vectors).
    ///
    /// # Errors
    /// As [`HermiteSegment::new`].
    pub fn from_points<P: ControlPoint>(p0: P, p1: P, m0: P, m1: P) -> Result<Self, CurveError> {
        let d = P::DIMENSION;
        let (p0, p1, m0, m1) = (p0.coords(), p1.coords(), m0.coords(), m1.coords());
        Self::new(&p0[..d], &p1[..d], &m0[..d], &m1[..d])
    }

    /// Callers have checked the dimension and finiteness.
    pub(crate) fn new_unchecked(
        dimension: usize,
        p0: &[f64],
        p1: &[f64],
        m0: &[f64],
        m1: &[f64],
    ) -> Self {
        let pad = |v: &[f64]| {
            let mut a = [0.0; MAX_DIMENSION];
            a[..dimension].copy_from_slice(&v[..dimension]);
            a
        };
        HermiteSegment {
            dimension,
            p0: pad(p0),
            p1: pad(p1),
            m0: pad(m0),
            m1: pad(m1),
        }
    }

    /// The dimension, 1 to 4.
    #[must_use]
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// The start point `C(0)`.
    #[must_use]
    pub fn p0(&self) -> &[f64] {
        &self.p0[..self.dimension]
    }

    /// The end point `C(1)`.
    #[must_use]
    pub fn p1(&self) -> &[f64] {
        &self.p1[..self.dimension]
    }

    /// The start tangent `C'(0)`.
    #[must_use]
    pub fn m0(&self) -> &[f64] {
        &self.m0[..self.dimension]
    }

    /// The end tangent `C'(1)`.
    #[must_use]
    pub fn m1(&self) -> &[f64] {
        &self.m1[..self.dimension]
    }

    fn combine(&self, h: [f64; 4]) -> Point {
        let coords = std::array::from_fn(|c| {
            h[0] * self.p0[c] + h[1] * self.p1[c] + h[2] * self.m0[c] + h[3] * self.m1[c]
        });
        Point::new(self.dimension, coords)
    }

    /// `C(t) = H0 P0 + H1 P1 + H2 m0 + H3 m1` (see [`hermite_basis`]).
    #[must_use]
    pub fn eval(&self, t: f64) -> Point {
        self.combine(hermite_basis(t))
    }

    /// `C'(t) = H0' P0 + H1' P1 + H2' m0 + H3' m1`.
    #[must_use]
    pub fn derivative(&self, t: f64) -> Point {
        self.combine(hermite_basis_derivative(t))
    }

    /// The same cubic as a Bézier curve `[P0, P0 + m0/3, P1 - m1/3, P1]`.
    ///
    /// # Errors
    /// [`CurveError::NonFiniteCoordinate`] when `P0 + m0/3` or `P1 - m1/3`
    /// overflows f64.
    pub fn to_bezier(&self) -> Result<BezierCurve, CurveError> {
        let d = self.dimension;
        let mut coords = Vec::with_capacity(4 * d);
        coords.extend_from_slice(self.p0());
        coords.extend((0..d).map(|c| self.p0[c] + self.m0[c] / 3.0));
        coords.extend((0..d).map(|c| self.p1[c] - self.m1[c] / 3.0));
        coords.extend_from_slice(self.p1());
        BezierCurve::new(d, coords)
    }
}

/// The cubic Hermite spline through `points` with the given tangents (one
/// per point, with respect to each segment's own `t` in `[0, 1]`): `N`
/// points give `N - 1` cubic Bézier pieces, piece `i` the segment
/// `(P_i, P_{i+1}, m_i, m_{i+1})`. Neighbouring pieces share the joint and
/// its tangent, so the spline is C1 in the pieces' parameters.
///
/// ```
/// use gputess::curve::hermite::hermite_spline;
/// let points = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]];
/// let tangents = [[1.0, 1.0], [1.0, 0.0], [1.0, -1.0]];
/// let pieces = hermite_spline(&points, &tangents)?;
/// assert_eq!(pieces.len(), 2);
/// assert_eq!(pieces[0].eval(1.0), pieces[1].eval(0.0));
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::TooFewPoints`] for fewer than 2 points,
/// [`CurveError::TangentCount`] unless there is one tangent per point, and
/// the errors of [`HermiteSegment::new`] naming the point or tangent.
pub fn hermite_spline<P: AsRef<[f64]>, T: AsRef<[f64]>>(
    points: &[P],
    tangents: &[T],
) -> Result<Vec<BezierCurve>, CurveError> {
    let points: Vec<&[f64]> = points.iter().map(AsRef::as_ref).collect();
    let tangents: Vec<&[f64]> = tangents.iter().map(AsRef::as_ref).collect();
    if points.len() < 2 {
        return Err(CurveError::TooFewPoints {
            kind: "Hermite spline",
            found: points.len(),
            needed: 2,
        });
    }
    let dimension = validate_points(&points)?;
    if tangents.len() != points.len() {
        return Err(CurveError::TangentCount {
            points: points.len(),
            tangents: tangents.len(),
        });
    }
    validate_tangents(&tangents, dimension)?;
    (0..points.len() - 1)
        .map(|i| {
            HermiteSegment::new_unchecked(
                dimension,
                points[i],
                points[i + 1],
                tangents[i],
                tangents[i + 1],
            )
            .to_bezier()
        })
        .collect()
}

/// Checks that the points share one dimension in 1..=4 and are finite;
/// returns the dimension.
pub(crate) fn validate_points<P: AsRef<[f64]>>(points: &[P]) -> Result<usize, CurveError> {
    let Some(first) = points.first() else {
        return Err(CurveError::NoPoints);
    };
    let dimension = first.as_ref().len();
    if !(1..=MAX_DIMENSION).contains(&dimension) {
        return Err(CurveError::UnsupportedDimension { dimension });
    }
    for (point, p) in points.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dimension {
            return Err(CurveError::MixedDimension {
                point,
                expected: dimension,
                found: p.len(),
            });
        }
        if let Some((axis, &value)) = p.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(CurveError::NonFiniteCoordinate { point, axis, value });
        }
    }
    Ok(dimension)
}

/// Checks that every tangent has `dimension` finite coordinates.
fn validate_tangents<T: AsRef<[f64]>>(tangents: &[T], dimension: usize) -> Result<(), CurveError> {
    for (tangent, m) in tangents.iter().enumerate() {
        let m = m.as_ref();
        if m.len() != dimension {
            return Err(CurveError::TangentDimension {
                tangent,
                expected: dimension,
                found: m.len(),
            });
        }
        if let Some((axis, &value)) = m.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(CurveError::NonFiniteTangent {
                tangent,
                axis,
                value,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::{bezier_matrix_inverse, CUBIC_MATRIX};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    const EPS: f64 = f64::EPSILON;

    fn grid() -> impl Iterator<Item = f64> {
        (0..=200).map(|j| j as f64 / 200.0)
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    fn mat_mul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| a[i][k] * b[k][j]).sum()))
    }

    fn identity() -> [[f64; 4]; 4] {
        std::array::from_fn(|i| std::array::from_fn(|j| f64::from(u8::from(i == j))))
    }

    #[test]
    fn the_two_point_weights_sum_to_one() {
        // H0 + H1 = 1 exactly in real arithmetic; in floats each is a sum
        // of terms of size <= 3 with a few roundings, so a few eps * 3.
        for t in grid() {
            let h = hermite_basis(t);
            assert!((h[0] + h[1] - 1.0).abs() <= 16.0 * EPS, "t = {t}");
            assert!((ease(t) - h[1]).abs() <= 8.0 * EPS, "ease = H1 at t = {t}");
        }
    }

    #[test]
    fn values_and_slopes_at_the_ends_are_the_identity_pattern() {
        // Rows: C(0), C(1), C'(0), C'(1); columns: P0, P1, m0, m1.
        let pattern = [
            hermite_basis(0.0),
            hermite_basis(1.0),
            hermite_basis_derivative(0.0),
            hermite_basis_derivative(1.0),
        ];
        assert_eq!(pattern, identity());
    }

    #[test]
    fn the_matrix_and_its_inverse_multiply_to_the_identity() {
        assert_eq!(
            mat_mul(&HERMITE_MATRIX, &HERMITE_MATRIX_INVERSE),
            identity()
        );
        assert_eq!(
            mat_mul(&HERMITE_MATRIX_INVERSE, &HERMITE_MATRIX),
            identity()
        );
    }

    #[test]
    fn the_matrix_form_is_the_basis() {
        for t in grid() {
            let powers = [1.0, t, t * t, t * t * t];
            let from_matrix: Vec<f64> = (0..4)
                .map(|j| (0..4).map(|k| powers[k] * HERMITE_MATRIX[k][j]).sum())
                .collect();
            assert!(max_diff(&from_matrix, &hermite_basis(t)) <= 16.0 * EPS);
            // And the derivative of the power form is the derivative basis.
            let slopes = [0.0, 1.0, 2.0 * t, 3.0 * t * t];
            let from_matrix: Vec<f64> = (0..4)
                .map(|j| (0..4).map(|k| slopes[k] * HERMITE_MATRIX[k][j]).sum())
                .collect();
            assert!(max_diff(&from_matrix, &hermite_basis_derivative(t)) <= 32.0 * EPS);
        }
    }

    #[test]
    fn hermite_to_bezier_is_the_bezier_inverse_times_the_hermite_matrix() {
        let inverse = bezier_matrix_inverse(3);
        let inverse: [[f64; 4]; 4] =
            std::array::from_fn(|i| std::array::from_fn(|j| inverse[i][j]));
        assert_eq!(mat_mul(&CUBIC_MATRIX, &inverse), identity());
        let k = mat_mul(&inverse, &HERMITE_MATRIX);
        for (row, expected) in k.iter().zip(hermite_to_bezier_matrix()) {
            assert!(max_diff(row, &expected) <= EPS);
        }
    }

    fn random_vec(rng: &mut StdRng, d: usize) -> Vec<f64> {
        (0..d).map(|_| rng.random_range(-10.0..10.0)).collect()
    }

    #[test]
    fn to_bezier_agrees_with_the_hermite_form() {
        let mut rng = StdRng::seed_from_u64(7);
        for case in 0..200 {
            let d = 1 + case % 4;
            let v: Vec<Vec<f64>> = (0..4).map(|_| random_vec(&mut rng, d)).collect();
            let s = HermiteSegment::new(&v[0], &v[1], &v[2], &v[3]).unwrap();
            let b = s.to_bezier().unwrap();
            // Both forms sum terms of magnitude <= |data| * 4 with a handful
            // of roundings each.
            let scale = v.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
            let tol = 64.0 * EPS * scale;
            for _ in 0..50 {
                let t: f64 = rng.random();
                assert!(max_diff(&s.eval(t), &b.eval(t)) <= tol, "C at t = {t}");
                assert!(
                    max_diff(&s.derivative(t), &b.derivative(t)) <= 4.0 * tol,
                    "C' at t = {t}"
                );
            }
            assert_eq!(&b.eval(0.0)[..], s.p0());
            assert_eq!(&b.eval(1.0)[..], s.p1());
        }
    }

    #[test]
    fn splines_join_with_continuous_position_and_derivative() {
        let mut rng = StdRng::seed_from_u64(11);
        for d in 1..=4 {
            let n = 6;
            let points: Vec<Vec<f64>> = (0..n).map(|_| random_vec(&mut rng, d)).collect();
            let tangents: Vec<Vec<f64>> = (0..n).map(|_| random_vec(&mut rng, d)).collect();
            let pieces = hermite_spline(&points, &tangents).unwrap();
            assert_eq!(pieces.len(), n - 1);
            for (i, piece) in pieces.iter().enumerate() {
                assert_eq!(&piece.eval(0.0)[..], &points[i][..]);
                assert_eq!(&piece.eval(1.0)[..], &points[i + 1][..]);
                // 3 (B1 - B0) = 3 (m/3) rounds at most twice.
                let tol = 8.0 * EPS * 10.0;
                assert!(max_diff(&piece.derivative(0.0), &tangents[i]) <= tol);
                assert!(max_diff(&piece.derivative(1.0), &tangents[i + 1]) <= tol);
            }
            for pair in pieces.windows(2) {
                assert_eq!(pair[0].eval(1.0), pair[1].eval(0.0));
                let tol = 16.0 * EPS * 10.0;
                assert!(max_diff(&pair[0].derivative(1.0), &pair[1].derivative(0.0)) <= tol);
            }
        }
    }

    #[test]
    fn bad_splines_are_typed_errors() {
        let p = [[0.0, 0.0], [1.0, 0.0]];
        assert_eq!(
            hermite_spline(&p[..1], &p[..1]),
            Err(CurveError::TooFewPoints {
                kind: "Hermite spline",
                found: 1,
                needed: 2
            })
        );
        assert_eq!(
            hermite_spline(&p, &p[..1]),
            Err(CurveError::TangentCount {
                points: 2,
                tangents: 1
            })
        );
        let tangents: [&[f64]; 2] = [&[0.0, 1.0], &[0.0, 1.0, 2.0]];
        assert_eq!(
            hermite_spline(&p, &tangents),
            Err(CurveError::TangentDimension {
                tangent: 1,
                expected: 2,
                found: 3
            })
        );
        let tangents: [&[f64]; 2] = [&[f64::INFINITY, 1.0], &[0.0, 1.0]];
        assert!(matches!(
            hermite_spline(&p, &tangents),
            Err(CurveError::NonFiniteTangent {
                tangent: 0,
                axis: 0,
                ..
            })
        ));
        let points: [&[f64]; 2] = [&[0.0, 0.0], &[1.0]];
        assert!(matches!(
            hermite_spline(&points, &p),
            Err(CurveError::MixedDimension { point: 1, .. })
        ));
        // Overflowing Bézier points are refused, not returned as infinity.
        let big = [[f64::MAX, 0.0], [f64::MAX, 0.0]];
        assert!(matches!(
            hermite_spline(&big, &big),
            Err(CurveError::NonFiniteCoordinate { point: 1, .. })
        ));
    }
}
