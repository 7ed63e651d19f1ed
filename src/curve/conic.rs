//! Conic sections as exact rational Bézier curves: circles, arcs, ellipses
//! and the general rational quadratic.
//!
//! A rational quadratic with weights `[1, w, 1]` is an ellipse arc for
//! `w < 1`, a parabola for `w = 1` and a hyperbola for `w > 1`: in
//! barycentric coordinates of its control triangle it satisfies
//! `tau_1^2 = 4 w^2 tau_0 tau_2`, which meets the line at infinity in 0, 1
//! or 2 points as `w^2 - 1` is negative, zero or positive. A circular arc
//! of angle `theta <= pi/2` is the case `w = cos(theta / 2)` with the middle
//! control point where the end tangents meet.

use std::f64::consts::{FRAC_PI_2, TAU};

use super::bezier::BezierCurve;
use crate::error::CurveError;

fn check_center(center: [f64; 2]) -> Result<(), CurveError> {
    match center.into_iter().find(|x| !x.is_finite()) {
        Some(value) => Err(CurveError::NonFiniteValue {
            field: "center",
            value,
        }),
        None => Ok(()),
    }
}

fn check_radius(radius: f64) -> Result<(), CurveError> {
    if radius.is_finite() && radius > 0.0 {
        Ok(())
    } else {
        Err(CurveError::InvalidRadius { value: radius })
    }
}

fn check_finite(field: &'static str, value: f64) -> Result<(), CurveError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CurveError::NonFiniteValue { field, value })
    }
}

/// The arc of the circle about `center` of `radius` from `start_angle`
/// through `sweep` (radians; positive counterclockwise), as
/// `ceil(|sweep| / (pi/2))` equal rational quadratics. Piece `k` spans
/// `theta = sweep / pieces` from angle `a_k = start + sweep k / pieces`,
/// with control points `c + r (cos a_k, sin a_k)`,
/// `c + r / cos(theta/2) (cos m, sin m)` (`m` the mid angle, where the end
/// tangents meet) and `c + r (cos a_{k+1}, sin a_{k+1})`, and weights
/// `[1, cos(theta/2), 1]`.
///
/// ```
/// use gputess::curve::conic::circle_arc;
/// use std::f64::consts::PI;
/// let arc = circle_arc([1.0, 2.0], 3.0, 0.0, PI)?;
/// assert_eq!(arc.len(), 2);
/// let p = arc[1].eval(0.37);
/// assert!((((p[0] - 1.0).powi(2) + (p[1] - 2.0).powi(2)).sqrt() - 3.0).abs() < 1e-14);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::NonFiniteValue`] for a non-finite centre or start,
/// [`CurveError::InvalidRadius`] unless the radius is finite and positive,
/// [`CurveError::InvalidSweep`] for a sweep that is zero, not finite, or
/// over `2 pi` in magnitude.
pub fn circle_arc(
    center: [f64; 2],
    radius: f64,
    start_angle: f64,
    sweep: f64,
) -> Result<Vec<BezierCurve>, CurveError> {
    check_center(center)?;
    check_radius(radius)?;
    check_finite("start", start_angle)?;
    // Angles repeat every turn; far from 0 (here past 32 turns) the sines
    // lose their digits, so such a start is reduced first.
    let start_angle = if start_angle.abs() > 64.0 * std::f64::consts::PI {
        start_angle.rem_euclid(std::f64::consts::TAU)
    } else {
        start_angle
    };
    if !(sweep.is_finite() && sweep != 0.0 && sweep.abs() <= TAU) {
        return Err(CurveError::InvalidSweep { value: sweep });
    }
    let pieces = (sweep.abs() / FRAC_PI_2).ceil().max(1.0) as usize;
    let theta = sweep / pieces as f64;
    let half = (theta / 2.0).abs();
    let weight = half.cos();
    // Joints by one formula so neighbours share them exactly, and the
    // last is exactly at start + sweep, or at start for a full turn (whose
    // cos and sin would round differently): closed curves close exactly.
    let full_turn = sweep.abs() == TAU;
    let angle = |k: usize| {
        if k == pieces && full_turn {
            start_angle
        } else if k == pieces {
            start_angle + sweep
        } else {
            start_angle + sweep * (k as f64 / pieces as f64)
        }
    };
    let on_circle = |a: f64, r: f64| [center[0] + r * a.cos(), center[1] + r * a.sin()];
    (0..pieces)
        .map(|k| {
            let (a0, a1) = (angle(k), angle(k + 1));
            let mid = start_angle + sweep * ((k as f64 + 0.5) / pieces as f64);
            let [x0, y0] = on_circle(a0, radius);
            let [x1, y1] = on_circle(mid, radius / weight);
            let [x2, y2] = on_circle(a1, radius);
            BezierCurve::new(2, vec![x0, y0, x1, y1, x2, y2])?.with_weights(vec![1.0, weight, 1.0])
        })
        .collect()
}

/// The full circle as four quarter arcs, counterclockwise from angle 0
/// (the point `center + (radius, 0)`); see [`circle_arc`].
///
/// ```
/// let quarters = gputess::curve::conic::circle([0.0, 0.0], 2.0)?;
/// assert_eq!(quarters.len(), 4);
/// assert_eq!(&quarters[0].eval(0.0)[..], &[2.0, 0.0]);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// As [`circle_arc`].
pub fn circle(center: [f64; 2], radius: f64) -> Result<Vec<BezierCurve>, CurveError> {
    circle_arc(center, radius, 0.0, TAU)
}

/// `(re, im)` of a complex number.
type Complex = [f64; 2];

fn mul(a: Complex, b: Complex) -> Complex {
    [a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]]
}

/// The Bernstein coefficients of the product of two polynomials given by
/// theirs: `(fg)_k = sum_{i+j=k} C(m,i) C(n,j) / C(m+n,k) f_i g_j`.
fn bernstein_product(f: &[Complex], g: &[Complex]) -> Vec<Complex> {
    use super::bernstein::binomial;
    let (m, n) = (f.len() - 1, g.len() - 1);
    (0..=m + n)
        .map(|k| {
            let mut sum = [0.0, 0.0];
            for i in k.saturating_sub(n)..=k.min(m) {
                let c = binomial(m, i) * binomial(n, k - i) / binomial(m + n, k);
                let p = mul(f[i], g[k - i]);
                sum = [sum[0] + c * p[0], sum[1] + c * p[1]];
            }
            sum
        })
        .collect()
}

/// Degree elevation of Bernstein coefficients:
/// `q_i = (i/(n+1)) p_{i-1} + (1 - i/(n+1)) p_i`.
fn elevate(p: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let n = p.len() - 1;
    (0..=n + 1)
        .map(|i| {
            let a = i as f64 / (n + 1) as f64;
            std::array::from_fn(|c| {
                let prev = if i == 0 { 0.0 } else { p[i - 1][c] };
                let here = if i > n { 0.0 } else { p[i][c] };
                a * prev + (1.0 - a) * here
            })
        })
        .collect()
}

/// The homogeneous degree-4 Bernstein coefficients `(X_i, Y_i, W_i)` of
/// the unit circle `z^4 / |z|^4`, `z(t) = t - 1/2 + i/2`, before it is
/// turned to start at angle 0: `W_i = [1/4, 0, 1/12, 0, 1/4]`.
fn quartic_circle() -> Vec<[f64; 3]> {
    // z(t) is linear: Bernstein coefficients z(0), z(1); conj(z) likewise.
    let z = [[-0.5, 0.5], [0.5, 0.5]];
    let zbar = [[-0.5, -0.5], [0.5, -0.5]];
    let z2 = bernstein_product(&z, &z);
    let z4 = bernstein_product(&z2, &z2);
    let modulus2 = bernstein_product(&z, &zbar); // |z|^2, real
    let w = bernstein_product(&modulus2, &modulus2);
    z4.iter().zip(&w).map(|(p, w)| [p[0], p[1], w[0]]).collect()
}

/// The full circle as ONE rational Bézier curve of degree 5 with positive
/// weights `[1, 1/5, 1/5, 1/5, 1/5, 1]`, counterclockwise from angle 0 at
/// `t = 0` back to it at `t = 1` (not at constant speed).
///
/// Derivation: with `z(t) = t - 1/2 + i/2`, `arg z` falls by `pi/2` as `t`
/// runs over `[0, 1]`, so `z^4 / |z|^4` runs once around the unit circle
/// (clockwise, from angle `pi`). Its numerator `X + iY = z^4` and
/// denominator `W = |z|^4 = (t^2 - t + 1/2)^2` are quartics; `W`'s
/// Bernstein coefficients `[1/4, 0, 1/12, 0, 1/4]` contain zeros, but after
/// one (homogeneous) degree elevation they are `[1/4, 1/20, ..., 1/4]`,
/// all positive. Mirroring `x` (an affine map, applied to the control
/// points) makes the circle counterclockwise from angle 0; then it is
/// scaled by `radius` and moved to `center`.
///
/// ```
/// let c = gputess::curve::conic::circle_quintic([0.0, 0.0], 1.0)?;
/// assert_eq!((c.degree(), c.weights().unwrap()[1]), (5, 0.2));
/// assert!((c.eval(0.3).length() - 1.0).abs() < 1e-15);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::NonFiniteValue`] for a non-finite centre,
/// [`CurveError::InvalidRadius`] unless the radius is finite and positive.
pub fn circle_quintic(center: [f64; 2], radius: f64) -> Result<BezierCurve, CurveError> {
    check_center(center)?;
    check_radius(radius)?;
    let h = elevate(&quartic_circle());
    // Normalised so that the end weights are 1 (W_0 = W_5 = 1/4).
    let scale = 1.0 / h[0][2];
    let weights: Vec<f64> = h.iter().map(|p| p[2] * scale).collect();
    let coords = h
        .iter()
        .flat_map(|p| {
            let (x, y) = (p[0] / p[2], p[1] / p[2]);
            [center[0] - radius * x, center[1] + radius * y]
        })
        .collect();
    BezierCurve::new(2, coords)?.with_weights(weights)
}

/// The ellipse about `center` with semi-axes `[a, b]` along its own axes,
/// turned counterclockwise by `rotation` (radians): the affine image
/// `center + R(rotation) diag(a, b) p` of the unit circle's four quarter
/// arcs (rational Bézier curves are affinely invariant, so this is exact),
/// starting at `center + R (a, 0)`.
///
/// ```
/// let e = gputess::curve::conic::ellipse([0.0, 0.0], [2.0, 1.0], 0.0)?;
/// let p = e[0].eval(0.6);
/// assert!(((p[0] / 2.0).powi(2) + p[1].powi(2) - 1.0).abs() < 1e-14);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::NonFiniteValue`] for a non-finite centre or rotation,
/// [`CurveError::InvalidSemiAxis`] unless both semi-axes are finite and
/// positive.
pub fn ellipse(
    center: [f64; 2],
    semi_axes: [f64; 2],
    rotation: f64,
) -> Result<Vec<BezierCurve>, CurveError> {
    check_center(center)?;
    for (axis, value) in semi_axes.into_iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(CurveError::InvalidSemiAxis { axis, value });
        }
    }
    check_finite("rotation", rotation)?;
    let (sin, cos) = rotation.sin_cos();
    let [a, b] = semi_axes;
    circle([0.0, 0.0], 1.0)?
        .iter()
        .map(|quarter| {
            quarter.map_points(|p| {
                let (x, y) = (a * p[0], b * p[1]);
                [
                    center[0] + cos * x - sin * y,
                    center[1] + sin * x + cos * y,
                    0.0,
                    0.0,
                ]
            })
        })
        .collect()
}

/// The rational quadratic `[p0, p1, p2]` with weights `[1, weight, 1]`:
/// an ellipse arc for `weight < 1`, a parabola for `weight = 1` (then it
/// is stored as a polynomial quadratic), a hyperbola for `weight > 1`.
/// Points may have any dimension 1 to 4 (the conic lies in their plane).
///
/// ```
/// use gputess::curve::conic::conic;
/// let parabola = conic(&[0.0, 0.0], &[1.0, 2.0], &[2.0, 0.0], 1.0)?;
/// assert!(!parabola.is_rational());
/// assert_eq!(&parabola.eval(0.5)[..], &[1.0, 1.0]);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::InvalidConicWeight`] unless the weight is finite and
/// positive; the point errors of [`BezierCurve::from_slices`].
pub fn conic(p0: &[f64], p1: &[f64], p2: &[f64], weight: f64) -> Result<BezierCurve, CurveError> {
    if !(weight.is_finite() && weight > 0.0) {
        return Err(CurveError::InvalidConicWeight { value: weight });
    }
    let curve = BezierCurve::from_slices(&[p0, p1, p2])?;
    // Weight 1 is the polynomial curve; keeping it polynomial spares the
    // evaluators a division.
    if weight == 1.0 {
        Ok(curve)
    } else {
        curve.with_weights(vec![1.0, weight, 1.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    const EPS: f64 = f64::EPSILON;

    fn radius_error(p: &[f64], center: [f64; 2], radius: f64) -> f64 {
        ((p[0] - center[0]).hypot(p[1] - center[1]) - radius).abs()
    }

    #[test]
    fn arcs_lie_on_their_circle_and_end_at_their_angles() {
        let mut rng = StdRng::seed_from_u64(17);
        for _ in 0..300 {
            let center = [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)];
            let radius = rng.random_range(0.1..10.0);
            let start = rng.random_range(-10.0..10.0);
            let sweep = rng.random_range(-TAU..TAU);
            let arc = circle_arc(center, radius, start, sweep).unwrap();
            let pieces = (sweep.abs() / FRAC_PI_2).ceil() as usize;
            assert_eq!(arc.len(), pieces);
            // De Casteljau on homogeneous points: a few roundings of
            // values up to |c| + r / cos(pi/4), then a division.
            let tol = 32.0 * EPS * (center[0].abs() + center[1].abs() + 2.0 * radius);
            for piece in &arc {
                for _ in 0..20 {
                    let t: f64 = rng.random();
                    let p = piece.eval(t);
                    assert!(radius_error(&p, center, radius) <= tol, "{sweep} {t}");
                }
            }
            for pair in arc.windows(2) {
                assert_eq!(pair[0].eval(1.0), pair[1].eval(0.0));
            }
            let expected = |a: f64| [center[0] + radius * a.cos(), center[1] + radius * a.sin()];
            assert_eq!(arc[0].point(0), expected(start));
            assert_eq!(arc[pieces - 1].point(2), expected(start + sweep));
            // The sweep goes the right way round: the mid point of the
            // first piece is at start + theta / 2.
            let theta = sweep / pieces as f64;
            let mid = arc[0].eval(0.5);
            let m = expected(start + theta / 2.0);
            assert!((mid[0] - m[0]).abs().max((mid[1] - m[1]).abs()) <= tol);
        }
    }

    #[test]
    fn the_quintic_derivation_holds() {
        let h = quartic_circle();
        let w: Vec<f64> = h.iter().map(|p| p[2]).collect();
        let expected = [0.25, 0.0, 1.0 / 12.0, 0.0, 0.25];
        assert!(w.iter().zip(expected).all(|(a, b)| (a - b).abs() <= EPS));
        let elevated: Vec<f64> = elevate(&h).iter().map(|p| p[2]).collect();
        let expected = [0.25, 0.05, 0.05, 0.05, 0.05, 0.25];
        assert!(elevated
            .iter()
            .zip(expected)
            .all(|(a, b)| (a - b).abs() <= EPS));
        // The homogeneous quartic is (z^4, |z|^4) at every t.
        let curve = BezierCurve::new(
            3,
            h.iter().flat_map(|p| p.iter().copied()).collect::<Vec<_>>(),
        )
        .unwrap();
        for j in 0..=50 {
            let t = j as f64 / 50.0;
            let z = [t - 0.5, 0.5];
            let z4 = mul(mul(z, z), mul(z, z));
            let w = (t * t - t + 0.5).powi(2);
            let p = curve.eval(t);
            assert!((p[0] - z4[0]).abs().max((p[1] - z4[1]).abs()) <= 16.0 * EPS);
            assert!((p[2] - w).abs() <= 16.0 * EPS);
        }
    }

    #[test]
    fn the_quintic_is_the_whole_circle_once_counterclockwise() {
        let mut rng = StdRng::seed_from_u64(19);
        for _ in 0..50 {
            let center = [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)];
            let radius = rng.random_range(0.1..10.0);
            let c = circle_quintic(center, radius).unwrap();
            assert!(c.weights().unwrap().iter().all(|&w| w > 0.0));
            let tol = 64.0 * EPS * (center[0].abs() + center[1].abs() + 5.0 * radius);
            let start = [center[0] + radius, center[1]];
            for end in [c.eval(0.0), c.eval(1.0)] {
                assert!((end[0] - start[0]).abs().max((end[1] - start[1]).abs()) <= tol);
            }
            // The angle increases all the way and adds up to one turn.
            let n = 1000;
            let mut total = 0.0;
            let mut previous = 0.0;
            for j in 0..=n {
                let p = c.eval(j as f64 / n as f64);
                assert!(radius_error(&p, center, radius) <= tol);
                let angle = (p[1] - center[1]).atan2(p[0] - center[0]);
                if j > 0 {
                    let mut step = angle - previous;
                    if step < -PI {
                        step += TAU;
                    }
                    assert!(step > 0.0, "counterclockwise at {j}");
                    total += step;
                }
                previous = angle;
            }
            assert!((total - TAU).abs() < 1e-9, "{total}");
        }
    }

    #[test]
    fn ellipses_satisfy_their_implicit_equation() {
        let mut rng = StdRng::seed_from_u64(23);
        for _ in 0..200 {
            let center = [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)];
            let axes = [rng.random_range(0.1..10.0), rng.random_range(0.1..10.0)];
            let rotation = rng.random_range(-PI..PI);
            let e = ellipse(center, axes, rotation).unwrap();
            assert_eq!(e.len(), 4);
            let (sin, cos) = rotation.sin_cos();
            // Coordinates up to |c| + 2 max(a, b) carry a few ulps each;
            // the equation divides by the axes.
            let size = center[0].abs() + center[1].abs() + 2.0 * axes[0].max(axes[1]);
            let tol = 64.0 * EPS * size / axes[0].min(axes[1]);
            for piece in &e {
                for _ in 0..20 {
                    let p = piece.eval(rng.random());
                    let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                    let (u, v) = (cos * dx + sin * dy, -sin * dx + cos * dy);
                    let value = (u / axes[0]).hypot(v / axes[1]);
                    assert!((value - 1.0).abs() <= tol, "{value}");
                }
            }
            let start = e[0].eval(0.0);
            assert!((start[0] - (center[0] + cos * axes[0])).abs() <= tol * axes[0]);
        }
    }

    /// `det` of a square matrix by elimination with partial pivoting.
    fn det(mut m: Vec<Vec<f64>>) -> f64 {
        let n = m.len();
        let mut d = 1.0;
        for k in 0..n {
            let p = (k..n)
                .max_by(|&a, &b| m[a][k].abs().total_cmp(&m[b][k].abs()))
                .unwrap();
            if m[p][k] == 0.0 {
                return 0.0;
            }
            if p != k {
                m.swap(p, k);
                d = -d;
            }
            d *= m[k][k];
            let (upper, lower) = m.split_at_mut(k + 1);
            let pivot = &upper[k];
            for row in lower {
                let f = row[k] / pivot[k];
                for (x, p) in row[k..].iter_mut().zip(&pivot[k..]) {
                    *x -= f * p;
                }
            }
        }
        d
    }

    /// `B^2 - 4AC` of the conic `A x^2 + B xy + C y^2 + D x + E y + F = 0`
    /// through five points of the curve, relative to `B^2 + 4|AC|`: the
    /// coefficients are the null vector of the 5x6 system, component `j`
    /// the signed minor without column `j`.
    fn relative_discriminant(curve: &BezierCurve) -> f64 {
        let rows: Vec<Vec<f64>> = [0.1, 0.3, 0.5, 0.7, 0.9]
            .iter()
            .map(|&t| {
                let p = curve.eval(t);
                let (x, y) = (p[0], p[1]);
                vec![x * x, x * y, y * y, x, y, 1.0]
            })
            .collect();
        let coefficient = |j: usize| {
            let minor = rows
                .iter()
                .map(|r| {
                    r.iter()
                        .enumerate()
                        .filter(|(c, _)| *c != j)
                        .map(|(_, v)| *v)
                        .collect()
                })
                .collect();
            if j.is_multiple_of(2) {
                det(minor)
            } else {
                -det(minor)
            }
        };
        let (a, b, c) = (coefficient(0), coefficient(1), coefficient(2));
        (b * b - 4.0 * a * c) / (b * b + 4.0 * (a * c).abs())
    }

    #[test]
    fn the_weight_sets_the_kind_of_conic() {
        let (p0, p1, p2) = ([0.0, 0.0], [1.0, 1.0], [3.0, -0.5]);
        // Ellipse: B^2 - 4AC < 0; hyperbola > 0; parabola 0 up to the
        // rounding of a 5x5 determinant of values near 10 (about 1e-12).
        for (w, sign) in [(0.3, -1.0), (0.9, -1.0), (1.0, 0.0), (1.2, 1.0), (4.0, 1.0)] {
            let d = relative_discriminant(&conic(&p0, &p1, &p2, w).unwrap());
            if sign == 0.0 {
                assert!(d.abs() < 1e-9, "w = {w}: {d}");
            } else {
                assert!(d * sign > 1e-6, "w = {w}: {d}");
            }
        }
        // A quarter circle's conic is a circle: A = C, B = 0.
        let quarter = &circle([0.0, 0.0], 1.0).unwrap()[0];
        assert!(relative_discriminant(quarter) < -0.99);
    }

    #[test]
    fn bad_parameters_are_typed_errors() {
        assert_eq!(
            circle_arc([0.0, 0.0], 0.0, 0.0, 1.0),
            Err(CurveError::InvalidRadius { value: 0.0 })
        );
        assert!(matches!(
            circle([f64::NAN, 0.0], 1.0),
            Err(CurveError::NonFiniteValue {
                field: "center",
                ..
            })
        ));
        for sweep in [0.0, 7.0, -7.0, f64::INFINITY] {
            assert_eq!(
                circle_arc([0.0, 0.0], 1.0, 0.0, sweep),
                Err(CurveError::InvalidSweep { value: sweep })
            );
        }
        let clockwise = circle_arc([0.0, 0.0], 1.0, 0.3, -TAU).unwrap();
        assert_eq!(clockwise.len(), 4);
        // A full turn closes exactly.
        assert_eq!(clockwise[0].point(0), clockwise[3].point(2));
        // Clockwise: the first quarter's middle is at 0.3 - pi/4.
        let mid = clockwise[0].eval(0.5);
        let expected = [(0.3 - PI / 4.0).cos(), (0.3 - PI / 4.0).sin()];
        assert!(
            (mid[0] - expected[0])
                .abs()
                .max((mid[1] - expected[1]).abs())
                <= 8.0 * EPS
        );
        assert!(matches!(
            circle_arc([0.0, 0.0], 1.0, f64::NAN, 1.0),
            Err(CurveError::NonFiniteValue { field: "start", .. })
        ));
        assert_eq!(
            ellipse([0.0, 0.0], [1.0, -1.0], 0.0),
            Err(CurveError::InvalidSemiAxis {
                axis: 1,
                value: -1.0
            })
        );
        assert!(matches!(
            ellipse([0.0, 0.0], [1.0, 1.0], f64::INFINITY),
            Err(CurveError::NonFiniteValue {
                field: "rotation",
                ..
            })
        ));
        for w in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                conic(&[0.0], &[1.0], &[2.0], w),
                Err(CurveError::InvalidConicWeight { .. })
            ));
        }
        assert_eq!(
            circle_quintic([0.0, 0.0], f64::INFINITY),
            Err(CurveError::InvalidRadius {
                value: f64::INFINITY
            })
        );
    }
}
