//! Flattening: a polyline through points of the curve that provably stays
//! within a tolerance of it.
//!
//! Uniform subdivision by Wang's bound, `N = ceil(sqrt(n (n-1) max|Δ²P| /
//! (8 tol)))`, guarantees the tolerance but spends segments where the
//! curve is straight. Here the breakpoints follow the optimal density
//! instead: a piece of length `h` of a curve with curvature `κ` deviates
//! from its chord by about `κ h² / 8`, so the segment density along the
//! parameter is `ρ(t) = sqrt(|C' x C''| / |C'| / (8 tol))` (that is
//! `sqrt(κ / (8 tol)) |C'|`), and `∫ρ` is about the fewest segments
//! possible. Here the curve is marched greedily: each piece is made as long
//! as a *checked* bound allows (the first step is Wang's, each later one
//! grows or shrinks from the last; bounds shrink like the square of the piece, so
//! `h sqrt(tol / bound)` predicts the longest piece that holds). The bounds,
//! each of which holds:
//!
//! - **Convex hull.** The piece lies in the hull of its own control points
//!   `Q_0..Q_n` (positive weights keep this for rational curves), and the
//!   distance to the chord is convex, so `max_i dist(Q_i, chord)` bounds
//!   the distance of every point of the piece to its chord.
//! - **Perpendicular second difference** (polynomial pieces). If the
//!   piece's projection on the chord is monotone (`T . (Q_{i+1} - Q_i) >= 0`
//!   for the chord direction `T`), its distance to the chord *segment* is
//!   its distance to the chord *line*, `d(s)`, with `d = 0` at both ends and
//!   `|d''| <= n (n-1) max_i |Δ²Q_i ⊥ T|`: so `|d| <= n (n-1) / 8 max_i |Δ²Q_i ⊥ T|`.
//!   Unlike Wang's bound it ignores the tangential part of `C''` (uneven
//!   speed), which is what makes it tight.
//! - **Conic shoulder** (rational quadratics). In standard form `(1, w, 1)`
//!   the farthest point from the chord is the shoulder at `t = 1/2`, at
//!   `w / (1 + w)` times the middle control point's distance: exact.
//!
//! A polynomial piece that still fails after [`MAX_SHRINKS`] tries (the
//! neighbourhood of a cusp) is cut into the equal parts that its
//! parametric (Wang) bound asks for, which needs no check; rational pieces
//! shrink until the hull bound holds.
//! Every chord point is also within the tolerance of the curve (the
//! piece's projection covers the chord), so the tolerance bounds the
//! Hausdorff distance.
//!
//! ```
//! use gputess::curve::{flatten, BezierCurve};
//! let c = BezierCurve::from_points(&[[0.0, 0.0], [30.0, 90.0], [70.0, -40.0], [100.0, 20.0]]).unwrap();
//! let line = flatten::flatten(c.view(), 0.1)?;
//! assert!(line.len() < flatten::wang_segments(c.view(), 0.1) as usize);
//! assert!(flatten::max_deviation(c.view(), &line) <= 0.1);
//! # Ok::<(), gputess::Error>(())
//! ```

use super::bezier::{BezierView, Lanes};
use crate::error::Error;

/// The default cap on a flattening's segments (all curves together).
pub const DEFAULT_MAX_SEGMENTS: u64 = 1 << 27;

/// Checks a flattening tolerance: finite and positive.
///
/// # Errors
/// [`Error::InvalidOption`] naming `tolerance` otherwise.
pub fn check_tolerance(tolerance: f64) -> Result<(), Error> {
    if tolerance.is_finite() && tolerance > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidOption {
            option: "tolerance",
            reason: format!("{tolerance:?}; a flattening tolerance must be positive and finite"),
        })
    }
}

/// A curve's polyline: its vertices (on the curve) and their parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    /// Coordinates per vertex.
    pub dimension: usize,
    /// `dimension` scalars per vertex, `C(params[k])`; the first and last
    /// vertices are the curve's end points, exactly.
    pub points: Vec<f64>,
    /// Increasing, from 0 to 1.
    pub params: Vec<f64>,
}

impl Polyline {
    /// Number of vertices (segments + 1).
    #[must_use]
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// Whether the polyline has no vertex (never, for a flattened curve).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// Vertex `k`.
    #[must_use]
    pub fn point(&self, k: usize) -> &[f64] {
        &self.points[k * self.dimension..(k + 1) * self.dimension]
    }
}

/// The flattening of a whole batch (from [`crate::cpu::flatten`] in f64
/// or [`crate::gpu::Engine::flatten`] in f32): every curve's vertices one
/// curve after another, and their parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Flattened<S> {
    pub(crate) spans: Vec<crate::eval::CurveSpan>,
    pub(crate) points: Vec<S>,
    pub(crate) params: Vec<S>,
}

impl<S: Copy> Flattened<S> {
    /// Number of curves.
    #[must_use]
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// Whether the batch had no curve.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    /// Where curve `i`'s vertices are in [`Self::points`]; `samples` counts
    /// its vertices (segments + 1).
    #[must_use]
    pub fn span(&self, i: usize) -> crate::eval::CurveSpan {
        self.spans[i]
    }

    /// All vertices, `dimension` scalars each.
    #[must_use]
    pub fn points(&self) -> &[S] {
        &self.points
    }

    /// Curve `i`'s vertices.
    #[must_use]
    pub fn curve_points(&self, i: usize) -> &[S] {
        &self.points[self.spans[i].range()]
    }

    /// Curve `i`'s vertex parameters, increasing from 0 to 1.
    #[must_use]
    pub fn curve_params(&self, i: usize) -> &[S] {
        let start: usize = self.spans[..i].iter().map(|s| s.samples).sum();
        &self.params[start..start + self.spans[i].samples]
    }

    /// Total segments over all curves.
    #[must_use]
    pub fn segments(&self) -> usize {
        self.spans.iter().map(|s| s.samples.saturating_sub(1)).sum()
    }
}

/// The uniform segment count that Wang's bound gives for a polynomial
/// curve: `ceil(sqrt(n (n-1) / (8 tol) max_i |P_{i+2} - 2 P_{i+1} + P_i|))`,
/// at least 1. (For rational curves it is not a bound; it is returned for
/// the polynomial with the same control points, for comparison only.)
#[must_use]
pub fn wang_segments(curve: BezierView<'_>, tolerance: f64) -> u64 {
    let n = curve.degree();
    if n < 2 {
        return 1;
    }
    let d = curve.dimension();
    let mut m: f64 = 0.0;
    for i in 0..n - 1 {
        let (a, b, c) = (curve.point(i), curve.point(i + 1), curve.point(i + 2));
        let norm = (0..d)
            .map(|k| (a[k] - 2.0 * b[k] + c[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        m = m.max(norm);
    }
    let count = ((n * (n - 1)) as f64 / (8.0 * tolerance) * m).sqrt().ceil();
    (count as u64).max(1)
}

/// Wang's count `ceil(sqrt(n (n-1) / (8 tol) max|Δ²h|))` on homogeneous
/// points (their weights ignored), at least 1; saturates at `u64::MAX`.
fn wang_count(h: &[Lanes], d: usize, tolerance: f64) -> u64 {
    let n = h.len() - 1;
    let m = h
        .windows(3)
        .map(|w| {
            (0..d)
                .map(|c| (w[2][c] / w[2][4] - 2.0 * w[1][c] / w[1][4] + w[0][c] / w[0][4]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let count = ((n * (n - 1)) as f64 / (8.0 * tolerance) * m).sqrt().ceil();
    if count.is_finite() {
        (count as u64).max(1)
    } else {
        u64::MAX
    }
}

/// Flattens one curve to `tolerance` (in the curve's units).
///
/// # Errors
/// [`Error::InvalidOption`] for a tolerance that is not positive and
/// finite; [`Error::TooManySegments`] (curve 0) when the polyline would
/// need more than [`DEFAULT_MAX_SEGMENTS`] segments.
pub fn flatten(curve: BezierView<'_>, tolerance: f64) -> Result<Polyline, Error> {
    check_tolerance(tolerance)?;
    let params = flatten_params(curve, tolerance, DEFAULT_MAX_SEGMENTS).map_err(|segments| {
        Error::TooManySegments {
            curve: 0,
            segments,
            cap: DEFAULT_MAX_SEGMENTS,
        }
    })?;
    Ok(polyline_at(curve, params))
}

/// The polyline through `C(t)` at `params`, with the exact end points.
pub(crate) fn polyline_at(curve: BezierView<'_>, params: Vec<f64>) -> Polyline {
    let d = curve.dimension();
    let n = curve.degree();
    let mut points = Vec::with_capacity(params.len() * d);
    let last = params.len() - 1;
    for (k, &t) in params.iter().enumerate() {
        if k == 0 {
            points.extend_from_slice(curve.point(0));
        } else if k == last {
            points.extend_from_slice(curve.point(n));
        } else {
            points.extend_from_slice(&curve.eval_de_casteljau(t));
        }
    }
    Polyline {
        dimension: d,
        points,
        params,
    }
}

/// The breakpoints `0 = t_0 < ... < t_N = 1` of the flattening, or the
/// segment count reached when it passes `cap`.
pub(crate) fn flatten_params(
    curve: BezierView<'_>,
    tolerance: f64,
    cap: u64,
) -> Result<Vec<f64>, u64> {
    let n = curve.degree();
    if n <= 1 {
        // A point or a segment (a rational segment traces the same points).
        return Ok(vec![0.0, 1.0]);
    }
    // Work on a copy moved to P0 and scaled by powers of two to unit
    // extent (tolerance alike): exact, and the bounds' squares then cannot
    // overflow or underflow whatever the curve's scale.
    // The offsets are taken in halves where a whole one overflows (points
    // near opposite ends of f64's range), the exponent counting the half.
    let d = curve.dimension();
    let origin = curve.point(0);
    let offset_of = |halved: bool| -> Vec<f64> {
        (0..=n)
            .flat_map(|i| (0..d).map(move |c| (i, c)))
            .map(|(i, c)| {
                if halved {
                    curve.point(i)[c] * 0.5 - origin[c] * 0.5
                } else {
                    curve.point(i)[c] - origin[c]
                }
            })
            .collect()
    };
    let mut offsets = offset_of(false);
    let mut exponent = crate::scale::largest_exponent(&offsets);
    let halved = offsets.iter().any(|x| !x.is_finite());
    if halved {
        offsets = offset_of(true);
        exponent = crate::scale::largest_exponent(&offsets);
    }
    // The tolerance in the unit copy's units: halves of the offsets are
    // scaled by 2^-exponent, whole ones by 2^-(exponent + 1).
    let tolerance_exponent = exponent + i32::from(halved);
    let weight_exponent = curve.weights().map_or(0, crate::scale::largest_exponent);
    let unit = |x: f64, e: i32| crate::scale::scale_by_power_of_two(x, -e);
    let homogeneous: Vec<Lanes> = (0..=n)
        .map(|i| {
            let w = unit(curve.weight(i), weight_exponent);
            let mut h = [0.0; 5];
            for c in 0..d {
                h[c] = w * unit(offsets[i * d + c], exponent);
            }
            h[4] = w;
            h
        })
        .collect();
    // The unit copy spans at most 2 along each axis, so a tolerance of
    // 1e300 there allows any chord: larger ones (a tolerance far above the
    // curve's size, or infinite after scaling) are the same request.
    let tolerance = unit(tolerance, tolerance_exponent).min(1e300);
    if tolerance == 0.0 {
        return Err(cap.saturating_add(1));
    }
    let checker = PieceChecker {
        dimension: d,
        rational: curve.is_rational(),
        tolerance,
    };
    // Wang's uniform count (polynomial second differences, on the unit
    // copy): the march needs about half of it, so far more than the cap is
    // refused before marching.
    let wang = wang_count(&homogeneous, d, tolerance);
    let estimate = (wang / 2).max(1);
    if estimate > cap {
        return Err(estimate);
    }
    let mut march = March {
        homogeneous: &homogeneous,
        checker: &checker,
        piece: Vec::with_capacity(n + 1),
        euclidean: Vec::with_capacity(n + 1),
    };
    let mut params = vec![0.0];
    let mut a = 0.0;
    // Wang's uniform step is the first guess (it holds for polynomials);
    // each piece then carries its accepted step to the next.
    let mut step = 1.0 / wang.clamp(1, cap.max(1)) as f64;
    while a < 1.0 {
        let b = march.next_break(a, step, tolerance);
        for &t in &b {
            params.push(t);
        }
        if params.len() as u64 > cap + 1 {
            return Err((params.len() as u64 - 1).max(estimate));
        }
        let last = b.last().copied().unwrap_or(1.0);
        let previous = params[params.len().saturating_sub(2)];
        step = (last - previous).max(f64::EPSILON);
        a = last;
    }
    if let Some(last) = params.last_mut() {
        *last = 1.0;
    }
    Ok(params)
}

/// Shrink tries before a polynomial piece is cut by its parametric bound.
pub const MAX_SHRINKS: u32 = 24;

/// The greedy march along one curve: each piece as long as its checked
/// bound allows.
struct March<'a> {
    homogeneous: &'a [Lanes],
    checker: &'a PieceChecker,
    piece: Vec<Lanes>,
    euclidean: Vec<[f64; 4]>,
}

impl March<'_> {
    fn check(&mut self, a: f64, b: f64) -> (bool, f64) {
        subcurve(self.homogeneous, a, b, &mut self.piece);
        self.checker.check(&self.piece, &mut self.euclidean)
    }

    /// The next breakpoints after `a` (one, or several from the
    /// parametric fallback). Bounds shrink like the square of the piece,
    /// so `step * sqrt(tol / bound)` predicts the longest piece that holds.
    fn next_break(&mut self, a: f64, step: f64, tol: f64) -> Vec<f64> {
        let mut h = step.min(1.0 - a);
        // Rational pieces have no unchecked fallback: their hull bound
        // shrinks with the piece, so they shrink until it holds.
        let tries = if self.checker.rational {
            1100
        } else {
            MAX_SHRINKS
        };
        for _ in 0..tries {
            let b = if a + h >= 1.0 { 1.0 } else { a + h };
            let (holds, bound) = self.check(a, b);
            if holds {
                if b < 1.0 && bound < 0.8 * tol {
                    let grow = if bound > 0.0 {
                        0.97 * (tol / bound).sqrt()
                    } else {
                        4.0
                    };
                    let longer = a + h * grow.min(4.0);
                    let longer = if longer >= 1.0 { 1.0 } else { longer };
                    if self.check(a, longer).0 {
                        return vec![longer];
                    }
                }
                return vec![b];
            }
            let shrink = if bound.is_finite() && bound > 0.0 {
                (0.97 * (tol / bound).sqrt()).clamp(0.25, 0.9)
            } else {
                0.5
            };
            h *= shrink;
        }
        // A piece that still fails: a cusp's neighbourhood or a loop.
        let b = (a + h).min(1.0);
        subcurve(self.homogeneous, a, b, &mut self.piece);
        if self.checker.rational {
            return vec![b];
        }
        let count = parametric_parts(&self.piece, self.checker.dimension, tol);
        (1..=count)
            .map(|q| a + (b - a) * (q as f64 / count as f64))
            .collect()
    }
}

/// The control points of the piece `[a, b]` (homogeneous) by two de
/// Casteljau splits, in place: at `b` keeping the left part (whose point
/// `i` is the first of level `i`), then at `a / b` keeping the right part.
pub(crate) fn subcurve(h: &[Lanes], a: f64, b: f64, out: &mut Vec<Lanes>) {
    let n = h.len() - 1;
    out.clear();
    out.extend_from_slice(h);
    for level in 1..=n {
        for i in (level..=n).rev() {
            let previous = out[i - 1];
            for (x, y) in out[i].iter_mut().zip(previous) {
                *x = (1.0 - b) * y + b * *x;
            }
        }
    }
    let s = if b > 0.0 { a / b } else { 0.0 };
    for level in 1..=n {
        for i in 0..=n - level {
            let next = out[i + 1];
            for (x, y) in out[i].iter_mut().zip(next) {
                *x = (1.0 - s) * *x + s * y;
            }
        }
    }
}

struct PieceChecker {
    dimension: usize,
    rational: bool,
    tolerance: f64,
}

impl PieceChecker {
    /// Whether the piece provably stays within the tolerance of its chord,
    /// and the bound that decided (the one to shrink by when it fails).
    fn check(&self, piece: &[Lanes], q: &mut Vec<[f64; 4]>) -> (bool, f64) {
        let d = self.dimension;
        let n = piece.len() - 1;
        q.clear();
        q.extend(piece.iter().map(|h| {
            let w = if self.rational { h[4] } else { 1.0 };
            std::array::from_fn(|c| if c < d { h[c] / w } else { 0.0 })
        }));
        let q = &q[..];
        let tol = self.tolerance;
        let chord = sub(&q[n], &q[0]);
        let length = norm(&chord);
        let hull = q
            .iter()
            .map(|p| distance_to_segment(p, &q[0], &q[n]))
            .fold(0.0, f64::max);
        if hull <= tol || length == 0.0 {
            return (hull <= tol, hull);
        }
        let unit = chord.map(|x| x / length);
        let monotone = q.windows(2).all(|w| dot(&sub(&w[1], &w[0]), &unit) >= 0.0);
        let bound = if !self.rational {
            let scale = (n * (n - 1)) as f64 / 8.0;
            scale
                * q.windows(3)
                    .map(|w| perpendicular(&second_difference(w), &unit))
                    .fold(0.0, f64::max)
        } else if n == 2 {
            let w = piece[1][4] / (piece[0][4] * piece[2][4]).sqrt();
            w / (1.0 + w) * perpendicular(&sub(&q[1], &q[0]), &unit)
        } else {
            return (false, hull);
        };
        if monotone {
            (bound <= tol, bound)
        } else {
            (false, hull.max(bound))
        }
    }
}

/// Equal parts after which each part's chord is within `tol` by the
/// parametric bound `n (n-1) / 8 max|Δ²Q|` of a polynomial piece.
fn parametric_parts(piece: &[Lanes], d: usize, tol: f64) -> u32 {
    let n = piece.len() - 1;
    let q: Vec<[f64; 4]> = piece
        .iter()
        .map(|h| std::array::from_fn(|c| if c < d { h[c] } else { 0.0 }))
        .collect();
    let m = q
        .windows(3)
        .map(|w| norm(&second_difference(w)))
        .fold(0.0, f64::max);
    let k = ((n * (n - 1)) as f64 / 8.0 * m / tol).sqrt().ceil();
    (k as u32).max(1)
}

fn sub(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|c| a[c] - b[c])
}

fn dot(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64; 4]) -> f64 {
    dot(a, a).sqrt()
}

fn second_difference(w: &[[f64; 4]]) -> [f64; 4] {
    std::array::from_fn(|c| w[2][c] - 2.0 * w[1][c] + w[0][c])
}

/// `|v - (v.u) u|` for a unit `u`.
fn perpendicular(v: &[f64; 4], unit: &[f64; 4]) -> f64 {
    let along = dot(v, unit);
    let r: [f64; 4] = std::array::from_fn(|c| v[c] - along * unit[c]);
    norm(&r)
}

/// The distance from `p` to the segment `a b`.
pub(crate) fn distance_to_segment(p: &[f64; 4], a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let ab = sub(b, a);
    let ap = sub(p, a);
    let len2 = dot(&ab, &ab);
    let s = if len2 > 0.0 {
        (dot(&ap, &ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let r: [f64; 4] = std::array::from_fn(|c| ap[c] - s * ab[c]);
    norm(&r)
}

/// The largest distance from the curve to its polyline, measured: each
/// piece `[t_k, t_{k+1}]` is sampled at 64 parameters, the distance to its
/// own segment (an upper bound of the distance to the whole polyline) is
/// maximised locally around the largest sample by golden-section search.
/// Works on polylines from any backend (`points` and `params` widened to
/// f64).
#[must_use]
pub fn max_deviation(curve: BezierView<'_>, polyline: &Polyline) -> f64 {
    max_deviation_of(curve, &polyline.points, &polyline.params)
}

/// [`max_deviation`] on raw vertex and parameter arrays.
#[must_use]
pub fn max_deviation_of(curve: BezierView<'_>, points: &[f64], params: &[f64]) -> f64 {
    let d = curve.dimension();
    // Measured about P0 at unit extent (powers of two, exact), so that
    // squared distances neither overflow nor underflow at any scale.
    let origin = curve.point(0);
    let offsets: Vec<f64> = (0..=curve.degree())
        .flat_map(|i| (0..d).map(move |c| curve.point(i)[c] - origin[c]))
        .collect();
    let exponent = crate::scale::largest_exponent(&offsets);
    let unit = |x: f64, c: usize| crate::scale::scale_by_power_of_two(x - origin[c], -exponent);
    let vertex = |k: usize| -> [f64; 4] {
        std::array::from_fn(|c| {
            if c < d {
                unit(points[k * d + c], c)
            } else {
                0.0
            }
        })
    };
    let at = |t: f64| -> [f64; 4] {
        let p = curve.eval_de_casteljau(t);
        std::array::from_fn(|c| if c < d { unit(p[c], c) } else { 0.0 })
    };
    let mut worst: f64 = 0.0;
    for k in 0..params.len().saturating_sub(1) {
        let (a, b) = (vertex(k), vertex(k + 1));
        let (t0, t1) = (params[k], params[k + 1]);
        let f = |t: f64| distance_to_segment(&at(t), &a, &b);
        let samples = 64;
        let mut best = (0.0, t0);
        for j in 0..=samples {
            let t = t0 + (t1 - t0) * (j as f64 / samples as f64);
            let v = f(t);
            if v > best.0 {
                best = (v, t);
            }
        }
        let h = (t1 - t0) / samples as f64;
        let (mut lo, mut hi) = ((best.1 - h).max(t0), (best.1 + h).min(t1));
        let ratio = 0.618_033_988_749_894_8;
        for _ in 0..40 {
            let m1 = hi - ratio * (hi - lo);
            let m2 = lo + ratio * (hi - lo);
            if f(m1) > f(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
            best.0 = best.0.max(f(m1)).max(f(m2));
        }
        worst = worst.max(best.0);
    }
    crate::scale::scale_by_power_of_two(worst, exponent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::BezierCurve;
    use rand::{Rng, SeedableRng};

    fn random_curve(rng: &mut impl Rng, degree: usize, dim: usize, rational: bool) -> BezierCurve {
        let coords = (0..(degree + 1) * dim)
            .map(|_| rng.random::<f64>() * 100.0)
            .collect();
        let c = BezierCurve::new(dim, coords).unwrap();
        if rational {
            let w = (0..=degree)
                .map(|_| 0.3 + rng.random::<f64>() * 2.0)
                .collect();
            c.with_weights(w).unwrap()
        } else {
            c
        }
    }

    #[test]
    fn random_curves_stay_within_the_tolerance() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for case in 0..400 {
            let degree = 2 + case % 6;
            let dim = 2 + case % 2;
            let rational = case % 4 == 3;
            let c = random_curve(&mut rng, degree, dim, rational);
            for tol in [1.0, 0.1, 0.01] {
                let line = flatten(c.view(), tol).unwrap();
                assert_eq!(line.point(0), c.point(0));
                assert_eq!(line.point(line.len() - 1), c.point(degree));
                assert!(line.params.windows(2).all(|w| w[0] < w[1]), "case {case}");
                let dev = max_deviation(c.view(), &line);
                assert!(dev <= tol, "case {case} tol {tol}: deviation {dev}");
            }
        }
    }

    /// Flattening commutes with scaling by powers of two (exactly: the
    /// unit copy is the same), also where the offsets between control
    /// points overflow f64 (points at 1e308 and -1e308), and a tolerance
    /// far above a curve's size allows one chord, also for subnormal
    /// curves.
    #[test]
    fn curves_at_the_ends_of_f64_flatten_as_their_scaled_copies() {
        let scaled = |c: &BezierCurve, e: i32| {
            let coords = c
                .coords()
                .iter()
                .map(|&x| crate::scale::scale_by_power_of_two(x, e))
                .collect();
            BezierCurve::new(c.dimension(), coords).unwrap()
        };
        for (points, tol) in [
            (
                vec![[1e308, -1e308], [-1e308, 1e308], [1e308, 1e308]],
                1e300,
            ),
            (vec![[1e308, 0.0], [-1e308, 0.0], [1e308, 0.0]], 1e300),
            (
                vec![
                    [-1.7e308, 3.0],
                    [1.7e308, -1e300],
                    [0.0, 1.7e308],
                    [1.7e308, 1.7e308],
                ],
                1e306,
            ),
        ] {
            let huge = BezierCurve::from_points(&points).unwrap();
            let small = scaled(&huge, -600);
            let tol_small = crate::scale::scale_by_power_of_two(tol, -600);
            let a = flatten(huge.view(), tol).unwrap();
            let b = flatten(small.view(), tol_small).unwrap();
            assert_eq!(a.params, b.params, "{points:?}");
            assert!(a.len() > 2, "{points:?}: {} points", a.len());
            let dev = max_deviation(small.view(), &b);
            assert!(dev <= tol_small, "{points:?}: {dev} > {tol_small}");
        }
        let tiny =
            BezierCurve::from_points(&[[-1e-310, 0.0], [1e-310, 0.0], [0.0, 1e-310]]).unwrap();
        for tol in [1.0, 1e-300, f64::MAX] {
            assert_eq!(flatten(tiny.view(), tol).unwrap().len(), 2, "tol {tol}");
        }
        assert!(flatten(tiny.view(), 1e-313).unwrap().len() > 2);
    }

    #[test]
    fn cubics_need_fewer_segments_than_wang() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let (mut ours, mut wang) = (0u64, 0u64);
        for _ in 0..500 {
            let c = random_curve(&mut rng, 3, 2, false);
            ours += flatten(c.view(), 0.1).unwrap().len() as u64 - 1;
            wang += wang_segments(c.view(), 0.1);
        }
        // Near-optimal flattening needs about 1/1.9 of Wang's uniform count.
        assert!((ours as f64) < 0.6 * wang as f64, "{ours} vs Wang {wang}");
    }

    #[test]
    fn circles_and_lines() {
        // A quarter circle of radius 100: the optimal count is about
        // (pi/2) sqrt(r / (8 tol)) and the exact shoulder bound keeps
        // the flattening near it.
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let r = 100.0;
        let c = BezierCurve::from_points(&[[r, 0.0], [r, r], [0.0, r]])
            .unwrap()
            .with_weights(vec![1.0, w, 1.0])
            .unwrap();
        let tol = 0.01;
        let line = flatten(c.view(), tol).unwrap();
        let optimal = std::f64::consts::FRAC_PI_2 / (2.0 * (1.0 - tol / r).acos());
        let segments = line.len() as f64 - 1.0;
        assert!(
            segments >= optimal.ceil() && segments <= 1.15 * optimal + 1.0,
            "{segments} vs {optimal}"
        );
        assert!(max_deviation(c.view(), &line) <= tol);
        // Straight curves are one segment whatever the speed.
        let c =
            BezierCurve::from_points(&[[0.0, 0.0], [9.0, 9.0], [1.0, 1.0], [10.0, 10.0]]).unwrap();
        // Straight curves end in a few segments whatever the speed: the
        // march starts at Wang's step (thousands here) and grows it at
        // most fourfold a piece.
        let wang = wang_segments(c.view(), 1e-6) as f64;
        let line = flatten(c.view(), 1e-6).unwrap();
        assert!(
            wang > 1000.0 && (line.len() as f64) <= wang.log(4.0) + 3.0,
            "{}",
            line.len()
        );
        let point = BezierCurve::from_points(&[[1.0, 2.0]]).unwrap();
        assert_eq!(
            flatten(point.view(), 0.1).unwrap().points,
            vec![1.0, 2.0, 1.0, 2.0]
        );
    }

    #[test]
    fn cusps_and_loops_terminate_within_tolerance() {
        // A cusp at t = 1/2 and a closed loop (first point = last).
        for pts in [
            [[0.0, 0.0], [100.0, 100.0], [0.0, 100.0], [100.0, 0.0]],
            [[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [0.0, 0.0]],
            [[0.0, 0.0], [50.0, 50.0], [50.0, 50.0], [100.0, 100.0]],
        ] {
            let c = BezierCurve::from_points(&pts).unwrap();
            for tol in [0.5, 1e-3] {
                let line = flatten(c.view(), tol).unwrap();
                assert!(max_deviation(c.view(), &line) <= tol, "{pts:?}");
            }
        }
    }

    #[test]
    fn any_scale_keeps_the_tolerance() {
        // The bounds square coordinates: without the move to unit extent
        // they underflow at 1e-200 and overflow at 1e160.
        for scale in [1e-200, 1e-100, 1.0, 1e100, 1e160, 1e300] {
            let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]])
                .unwrap()
                .map_points(|p| [p[0] * scale, p[1] * scale, 0.0, 0.0])
                .unwrap();
            let tol = 0.01 * scale;
            let line = flatten(c.view(), tol).unwrap();
            assert!(line.len() > 5, "scale {scale}: {} vertices", line.len());
            let dev = max_deviation(c.view(), &line);
            assert!(dev <= tol, "scale {scale}: deviation {} x tol", dev / tol);
        }
    }

    #[test]
    fn bad_tolerances_and_caps() {
        let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]).unwrap();
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = flatten(c.view(), t).unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::InvalidOption {
                        option: "tolerance",
                        ..
                    }
                ),
                "{e}"
            );
        }
        let e = flatten_params(c.view(), 1e-12, 1000).unwrap_err();
        assert!(e > 1000);
        let e = flatten(c.view(), 1e-300).unwrap_err();
        assert!(matches!(e, Error::TooManySegments { curve: 0, .. }), "{e}");
    }
}
