//! Catmull-Rom splines through a list of points, converted on the host to
//! cubic Bézier pieces (one per segment between neighbouring points).
//!
//! The parameterisation exponent `alpha` sets the knot intervals
//! `d_i = |P_{i+1} - P_i|^alpha`: 0 uniform, 0.5 centripetal (no cusps or
//! self-intersections within a segment), 1 chordal. For the segment
//! `P1 -> P2` with neighbours `P0`, `P3` and knots `t0 < t1 < t2 < t3`, the
//! tangent at `P1` in knot units is (Barry and Goldman)
//!
//! `m1 = (P1 - P0)/(t1 - t0) - (P2 - P0)/(t2 - t0) + (P2 - P1)/(t2 - t1)`,
//!
//! and at `P2` likewise with the points shifted by one. Scaled by
//! `t2 - t1` they become the tangents of the segment's own parameter in
//! `[0, 1]`, and the segment is the Hermite cubic
//! ([`HermiteSegment`]) with those end tangents. With `alpha = 0` this is
//! the classic `m_i = (P_{i+1} - P_{i-1}) / 2`.
//!
//! The tangent at a point is the same, in knot units, for the segment
//! ending there and the one starting there, so the spline is C1 in the knot
//! parameter: in the pieces' own parameters the end derivative of piece
//! `i - 1` times `d_i` equals the start derivative of piece `i` times
//! `d_{i-1}`.

use super::bezier::BezierCurve;
use super::hermite::{validate_points, HermiteSegment};
use super::point::MAX_DIMENSION;
use crate::error::CurveError;

/// Uniform parameterisation, `alpha = 0`.
pub const UNIFORM: f64 = 0.0;
/// Centripetal parameterisation, `alpha = 0.5`.
pub const CENTRIPETAL: f64 = 0.5;
/// Chordal parameterisation, `alpha = 1`.
pub const CHORDAL: f64 = 1.0;

/// What lies beyond the first and last points of a spline, which the
/// tangents there need.
///
/// ```
/// use gputess::curve::catmull_rom::CatmullRomEnds;
/// assert_eq!(CatmullRomEnds::from_name("closed")?, CatmullRomEnds::Closed);
/// assert_eq!(CatmullRomEnds::default().name(), "reflect");
/// # Ok::<(), gputess::CurveError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum CatmullRomEnds {
    /// Phantom points mirrored through the ends: `P_-1 = 2 P_0 - P_1`,
    /// `P_N = 2 P_{N-1} - P_{N-2}` (a 2-point spline is the straight
    /// segment at constant speed).
    #[default]
    Reflect,
    /// The ends repeated: `P_-1 = P_0`, `P_N = P_{N-1}`. The zero knot
    /// interval this makes takes its neighbour's length, so the end
    /// tangent is `(P_1 - P_0) / 2` in the segment's parameter for every
    /// `alpha`, as in the uniform case.
    Duplicate,
    /// A loop: the points wrap around, `P_-1 = P_{N-1}`, `P_N = P_0`, and
    /// `N` points give `N` segments (the last from `P_{N-1}` back to
    /// `P_0`; do not repeat the first point at the end). Needs 3 points.
    Closed,
}

impl CatmullRomEnds {
    /// The names [`CatmullRomEnds::from_name`] takes.
    pub const NAMES: [&'static str; 3] = ["reflect", "duplicate", "closed"];

    /// `"reflect"`, `"duplicate"` or `"closed"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            CatmullRomEnds::Reflect => "reflect",
            CatmullRomEnds::Duplicate => "duplicate",
            CatmullRomEnds::Closed => "closed",
        }
    }

    /// The ends of that name.
    ///
    /// # Errors
    /// [`CurveError::UnknownEnds`] naming the value.
    pub fn from_name(name: &str) -> Result<Self, CurveError> {
        match name {
            "reflect" => Ok(CatmullRomEnds::Reflect),
            "duplicate" => Ok(CatmullRomEnds::Duplicate),
            "closed" => Ok(CatmullRomEnds::Closed),
            other => Err(CurveError::UnknownEnds {
                found: other.to_string(),
            }),
        }
    }
}

impl std::str::FromStr for CatmullRomEnds {
    type Err = CurveError;
    fn from_str(s: &str) -> Result<Self, CurveError> {
        Self::from_name(s)
    }
}

/// The spline's segments as Hermite cubics, each over its own `t` in
/// `[0, 1]` (see the module docs for the tangents).
///
/// ```
/// use gputess::curve::catmull_rom::{catmull_rom_segments, CatmullRomEnds};
/// let points = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]];
/// let segments = catmull_rom_segments(&points, 0.0, CatmullRomEnds::Reflect)?;
/// // Uniform: the tangent at P1 is (P2 - P0) / 2.
/// assert_eq!(segments[0].m1(), &[1.0, 0.0]);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// [`CurveError::InvalidAlpha`] unless `alpha` is finite and in `[0, 1]`;
/// [`CurveError::TooFewPoints`] below 2 points (3 when closed);
/// [`CurveError::CoincidentPoints`] naming the pair when two consecutive
/// points are equal and `alpha > 0`; the point errors of
/// [`crate::curve::BezierCurve::from_slices`].
pub fn catmull_rom_segments<P: AsRef<[f64]>>(
    points: &[P],
    alpha: f64,
    ends: CatmullRomEnds,
) -> Result<Vec<HermiteSegment>, CurveError> {
    if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
        return Err(CurveError::InvalidAlpha { value: alpha });
    }
    let closed = ends == CatmullRomEnds::Closed;
    let needed = if closed { 3 } else { 2 };
    if points.len() < needed {
        return Err(CurveError::TooFewPoints {
            kind: if closed {
                "closed Catmull-Rom spline"
            } else {
                "Catmull-Rom spline"
            },
            found: points.len(),
            needed,
        });
    }
    let dimension = validate_points(points)?;
    let n = points.len();
    let point = |i: usize| -> [f64; MAX_DIMENSION] {
        let mut a = [0.0; MAX_DIMENSION];
        a[..dimension].copy_from_slice(points[i].as_ref());
        a
    };
    if alpha > 0.0 {
        let pairs = if closed { n } else { n - 1 };
        for i in 0..pairs {
            let next = (i + 1) % n;
            if point(i) == point(next) {
                return Err(CurveError::CoincidentPoints { point: i, next });
            }
        }
    }
    // The points with one neighbour added at each end: phantoms or, when
    // closed, the points from the other end.
    let mut ext: Vec<[f64; MAX_DIMENSION]> = Vec::with_capacity(n + 3);
    let affine = |a: [f64; MAX_DIMENSION], b: [f64; MAX_DIMENSION]| -> [f64; MAX_DIMENSION] {
        std::array::from_fn(|c| 2.0 * a[c] - b[c])
    };
    ext.push(match ends {
        CatmullRomEnds::Reflect => affine(point(0), point(1)),
        CatmullRomEnds::Duplicate => point(0),
        CatmullRomEnds::Closed => point(n - 1),
    });
    ext.extend((0..n).map(point));
    match ends {
        CatmullRomEnds::Reflect => ext.push(affine(point(n - 1), point(n - 2))),
        CatmullRomEnds::Duplicate => ext.push(point(n - 1)),
        CatmullRomEnds::Closed => ext.extend([point(0), point(1)]),
    }
    let mut intervals: Vec<f64> = ext
        .windows(2)
        .map(|w| knot_interval(&w[0], &w[1], alpha))
        .collect();
    // Only a duplicated phantom can give a zero interval here (the real
    // points were checked above); it takes its neighbour's length.
    let last = intervals.len() - 1;
    if intervals[0] == 0.0 {
        intervals[0] = intervals[1];
    }
    if intervals[last] == 0.0 {
        intervals[last] = intervals[last - 1];
    }
    // Tangent at ext[k] in knot units.
    let tangent = |k: usize| -> [f64; MAX_DIMENSION] {
        let (q0, q1, q2) = (&ext[k - 1], &ext[k], &ext[k + 1]);
        let (da, db) = (intervals[k - 1], intervals[k]);
        std::array::from_fn(|c| {
            (q1[c] - q0[c]) / da - (q2[c] - q0[c]) / (da + db) + (q2[c] - q1[c]) / db
        })
    };
    let segments = if closed { n } else { n - 1 };
    Ok((0..segments)
        .map(|j| {
            // Segment j runs from ext[j + 1] to ext[j + 2].
            let scale = intervals[j + 1];
            let (m0, m1) = (tangent(j + 1), tangent(j + 2));
            let m0: [f64; MAX_DIMENSION] = std::array::from_fn(|c| scale * m0[c]);
            let m1: [f64; MAX_DIMENSION] = std::array::from_fn(|c| scale * m1[c]);
            HermiteSegment::new_unchecked(dimension, &ext[j + 1], &ext[j + 2], &m0, &m1)
        })
        .collect())
}

/// The Catmull-Rom spline through `points` as cubic Bézier pieces, one
/// per segment: `N` points give `N - 1` pieces (`N` when closed), piece
/// `i` running from `P_i` (at `t = 0`) to `P_{i+1}` (at `t = 1`).
///
/// ```
/// use gputess::curve::catmull_rom::{catmull_rom, CatmullRomEnds, CENTRIPETAL};
/// let points = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]];
/// let pieces = catmull_rom(&points, CENTRIPETAL, CatmullRomEnds::Reflect)?;
/// assert_eq!(pieces.len(), 3);
/// assert_eq!(&pieces[1].eval(0.0)[..], &[1.0, 1.0]);
/// assert_eq!(catmull_rom(&points, CENTRIPETAL, CatmullRomEnds::Closed)?.len(), 4);
/// # Ok::<(), gputess::CurveError>(())
/// ```
///
/// # Errors
/// As [`catmull_rom_segments`], and [`CurveError::NonFiniteCoordinate`]
/// when a Bézier control point overflows f64.
pub fn catmull_rom<P: AsRef<[f64]>>(
    points: &[P],
    alpha: f64,
    ends: CatmullRomEnds,
) -> Result<Vec<BezierCurve>, CurveError> {
    catmull_rom_segments(points, alpha, ends)?
        .iter()
        .map(HermiteSegment::to_bezier)
        .collect()
}

/// `|b - a|^alpha`, 1 for `alpha = 0` (even when the points coincide).
fn knot_interval(a: &[f64; MAX_DIMENSION], b: &[f64; MAX_DIMENSION], alpha: f64) -> f64 {
    if alpha == 0.0 {
        return 1.0;
    }
    // Scaled so that the squares neither overflow nor underflow.
    let largest = (0..MAX_DIMENSION).fold(0.0f64, |m, c| m.max((b[c] - a[c]).abs()));
    if largest == 0.0 {
        return 0.0;
    }
    let sum: f64 = (0..MAX_DIMENSION)
        .map(|c| ((b[c] - a[c]) / largest).powi(2))
        .sum();
    (largest * sum.sqrt()).powf(alpha)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    const EPS: f64 = f64::EPSILON;
    const ALL_ENDS: [CatmullRomEnds; 3] = [
        CatmullRomEnds::Reflect,
        CatmullRomEnds::Duplicate,
        CatmullRomEnds::Closed,
    ];

    fn random_points(rng: &mut StdRng, n: usize, d: usize) -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| (0..d).map(|_| rng.random_range(-10.0..10.0)).collect())
            .collect()
    }

    fn distance(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn every_point_is_interpolated() {
        let mut rng = StdRng::seed_from_u64(3);
        for d in 1..=4 {
            for n in 2..8 {
                let points = random_points(&mut rng, n, d);
                for alpha in [UNIFORM, CENTRIPETAL, CHORDAL, 0.3] {
                    for ends in ALL_ENDS {
                        let Ok(pieces) = catmull_rom(&points, alpha, ends) else {
                            assert!(ends == CatmullRomEnds::Closed && n == 2);
                            continue;
                        };
                        let segments = if ends == CatmullRomEnds::Closed {
                            n
                        } else {
                            n - 1
                        };
                        assert_eq!(pieces.len(), segments);
                        for (i, piece) in pieces.iter().enumerate() {
                            // The Bézier end points are the data points
                            // themselves, and de Casteljau returns them exactly.
                            assert_eq!(&piece.eval(0.0)[..], &points[i][..]);
                            assert_eq!(&piece.eval(1.0)[..], &points[(i + 1) % n][..]);
                        }
                    }
                }
            }
        }
    }

    /// The knot interval of the points' pair `(i, i + 1)`.
    fn interval(points: &[Vec<f64>], i: usize, alpha: f64) -> f64 {
        let n = points.len();
        distance(&points[i], &points[(i + 1) % n]).powf(alpha)
    }

    #[test]
    fn joins_are_c1_in_the_knot_parameter() {
        let mut rng = StdRng::seed_from_u64(5);
        for d in [2, 3] {
            let n = 7;
            let points = random_points(&mut rng, n, d);
            for alpha in [UNIFORM, CENTRIPETAL, CHORDAL, 0.8] {
                for ends in ALL_ENDS {
                    let pieces = catmull_rom(&points, alpha, ends).unwrap();
                    let closed = ends == CatmullRomEnds::Closed;
                    let joins = if closed { n } else { n - 2 };
                    for j in 0..joins {
                        // Join at point j + 1 between pieces j and j + 1.
                        let (a, b) = (&pieces[j], &pieces[(j + 1) % pieces.len()]);
                        let (da, db) = (
                            interval(&points, j, alpha),
                            interval(&points, (j + 1) % n, alpha),
                        );
                        // C'_a(1) / d_a = C'_b(0) / d_b: both are the knot
                        // tangent at the point.
                        let left: Vec<f64> = a.derivative(1.0).iter().map(|x| x / da).collect();
                        let right: Vec<f64> = b.derivative(0.0).iter().map(|x| x / db).collect();
                        let scale = left.iter().fold(1.0f64, |m, x| m.max(x.abs()));
                        assert!(
                            max_diff(&left, &right) <= 1e-12 * scale,
                            "alpha {alpha} {ends:?} join {j}: {left:?} vs {right:?}"
                        );
                        // The geometric tangent direction is continuous too.
                        assert!(left
                            .iter()
                            .zip(&right)
                            .all(|(x, y)| x * y >= -1e-12 * scale));
                    }
                }
            }
        }
    }

    #[test]
    fn uniform_is_the_classic_formula() {
        let mut rng = StdRng::seed_from_u64(9);
        let n = 6;
        let points = random_points(&mut rng, n, 3);
        let segments = catmull_rom_segments(&points, UNIFORM, CatmullRomEnds::Closed).unwrap();
        for (i, s) in segments.iter().enumerate() {
            let classic = |k: usize| -> Vec<f64> {
                let (next, prev) = (&points[(k + 1) % n], &points[(k + n - 1) % n]);
                next.iter().zip(prev).map(|(a, b)| (a - b) / 2.0).collect()
            };
            assert!(max_diff(s.m0(), &classic(i)) <= 64.0 * EPS);
            assert!(max_diff(s.m1(), &classic((i + 1) % n)) <= 64.0 * EPS);
        }
        // Reflected ends: P_-1 = 2 P0 - P1, so m_0 = (P1 - P_-1)/2 = P1 - P0.
        let open = catmull_rom_segments(&points, UNIFORM, CatmullRomEnds::Reflect).unwrap();
        let expected: Vec<f64> = points[1]
            .iter()
            .zip(&points[0])
            .map(|(a, b)| a - b)
            .collect();
        assert!(max_diff(open[0].m0(), &expected) <= 64.0 * EPS);
    }

    #[test]
    fn duplicated_ends_give_the_uniform_end_tangent_for_every_alpha() {
        let points = [[0.0, 0.0], [3.0, 4.0], [4.0, 4.0], [9.0, 1.0]];
        for alpha in [UNIFORM, CENTRIPETAL, CHORDAL] {
            let s = catmull_rom_segments(&points, alpha, CatmullRomEnds::Duplicate).unwrap();
            assert!(max_diff(s[0].m0(), &[1.5, 2.0]) <= 16.0 * EPS, "{alpha}");
            assert!(max_diff(s[2].m1(), &[2.5, -1.5]) <= 16.0 * EPS, "{alpha}");
        }
    }

    #[test]
    fn two_reflected_points_make_the_straight_segment() {
        for alpha in [UNIFORM, CENTRIPETAL, CHORDAL] {
            let pieces =
                catmull_rom(&[[1.0, 2.0], [4.0, -1.0]], alpha, CatmullRomEnds::Reflect).unwrap();
            assert_eq!(pieces.len(), 1);
            // Evenly spaced collinear control points: the segment at
            // constant speed.
            assert!(max_diff(pieces[0].point(1), &[2.0, 1.0]) <= 8.0 * EPS);
            assert!(max_diff(pieces[0].point(2), &[3.0, 0.0]) <= 8.0 * EPS);
        }
    }

    fn samples(piece: &BezierCurve, n: usize) -> Vec<[f64; 2]> {
        (0..=n)
            .map(|j| {
                let p = piece.eval(j as f64 / n as f64);
                [p[0], p[1]]
            })
            .collect()
    }

    /// Whether segments `ab` and `cd` cross (strictly: opposite sides).
    fn cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
        let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
            (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        };
        orient(a, b, c) * orient(a, b, d) < 0.0 && orient(c, d, a) * orient(c, d, b) < 0.0
    }

    fn self_intersects(polyline: &[[f64; 2]]) -> bool {
        let n = polyline.len() - 1;
        (0..n).any(|i| {
            (i + 2..n).any(|j| cross(polyline[i], polyline[i + 1], polyline[j], polyline[j + 1]))
        })
    }

    /// A lower bound on `|C'|` over the piece: `|C'|` changes by at most
    /// `max |C''|` per unit `t`, and a cubic's `C''` is linear in `t`, so
    /// its largest length is at an end; between samples `h` apart the
    /// speed is at least the sampled minimum less `max |C''| h / 2`.
    fn speed_lower_bound(piece: &BezierCurve, n: usize) -> f64 {
        let view = piece.view();
        let second = view
            .second_derivative(0.0)
            .length()
            .max(view.second_derivative(1.0).length());
        let sampled = (0..=n)
            .map(|j| piece.derivative(j as f64 / n as f64).length())
            .fold(f64::INFINITY, f64::min);
        sampled - second / (2.0 * n as f64)
    }

    #[test]
    fn centripetal_avoids_the_cusp_that_uniform_makes() {
        // The classic example: uniform's middle segment has a cusp, its
        // Bézier points are (1, 3), (1.2, 3.5), (1, 3.5), (1.2, 3), whose
        // x' = 0.6 - 2.4 t + 2.4 t^2 and y' both vanish at t = 1/2.
        let points = [[0.0, 0.0], [1.0, 3.0], [1.2, 3.0], [2.2, 0.0]];
        // Moving the middle points closer turns the cusp into a loop.
        let looped = [[0.0, 0.0], [1.0, 3.0], [1.1, 3.0], [2.1, 0.0]];
        let middle = |points: &[[f64; 2]; 4], alpha| {
            catmull_rom(points, alpha, CatmullRomEnds::Reflect).unwrap()[1].clone()
        };
        let n = 2000;
        let cusp = middle(&points, UNIFORM);
        assert!(
            cusp.derivative(0.5).length() <= 16.0 * EPS * 3.5,
            "uniform has a cusp"
        );
        assert!(speed_lower_bound(&cusp, n) <= 0.0);
        assert!(
            self_intersects(&samples(&middle(&looped, UNIFORM), n)),
            "uniform loops"
        );
        for points in [&points, &looped] {
            for alpha in [CENTRIPETAL, CHORDAL] {
                let piece = middle(points, alpha);
                assert!(
                    !self_intersects(&samples(&piece, n)),
                    "alpha {alpha} has a loop"
                );
                let bound = speed_lower_bound(&piece, n);
                let chord = distance(&points[1], &points[2]);
                // Well above zero: at least a tenth of the chord's length.
                assert!(bound > 0.1 * chord, "alpha {alpha}: speed bound {bound}");
            }
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 1.0]];
        assert_eq!(
            catmull_rom(&p, CENTRIPETAL, CatmullRomEnds::Reflect),
            Err(CurveError::CoincidentPoints { point: 1, next: 2 })
        );
        // Uniform tolerates them (a zero-length segment).
        let pieces = catmull_rom(&p, UNIFORM, CatmullRomEnds::Reflect).unwrap();
        assert!(pieces[1].coords().iter().all(|x| x.is_finite()));
        let loop_back = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]];
        assert_eq!(
            catmull_rom(&loop_back, CHORDAL, CatmullRomEnds::Closed),
            Err(CurveError::CoincidentPoints { point: 3, next: 0 })
        );
        for alpha in [-0.1, 1.5, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                catmull_rom(&p, alpha, CatmullRomEnds::Reflect),
                Err(CurveError::InvalidAlpha { .. })
            ));
        }
        assert_eq!(
            catmull_rom(&p[..1], CENTRIPETAL, CatmullRomEnds::Reflect),
            Err(CurveError::TooFewPoints {
                kind: "Catmull-Rom spline",
                found: 1,
                needed: 2
            })
        );
        assert_eq!(
            catmull_rom(&p[..2], CENTRIPETAL, CatmullRomEnds::Closed),
            Err(CurveError::TooFewPoints {
                kind: "closed Catmull-Rom spline",
                found: 2,
                needed: 3
            })
        );
        let mixed: [&[f64]; 2] = [&[0.0, 0.0], &[1.0, 0.0, 0.0]];
        assert!(matches!(
            catmull_rom(&mixed, CENTRIPETAL, CatmullRomEnds::Reflect),
            Err(CurveError::MixedDimension { point: 1, .. })
        ));
        assert_eq!(
            CatmullRomEnds::from_name("loop"),
            Err(CurveError::UnknownEnds {
                found: "loop".into()
            })
        );
        for name in CatmullRomEnds::NAMES {
            assert_eq!(CatmullRomEnds::from_name(name).unwrap().name(), name);
            assert!(CatmullRomEnds::from_name("x")
                .unwrap_err()
                .to_string()
                .contains(name));
        }
    }

    #[test]
    fn huge_coordinates_do_not_overflow_the_knot_intervals() {
        // |P1 - P0|^2 overflows f64 here, the scaled norm does not.
        let points = [[0.0, 0.0], [1e200, 1e200], [2e200, 0.0]];
        let small = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]];
        let big = catmull_rom_segments(&points, CHORDAL, CatmullRomEnds::Reflect).unwrap();
        let unit = catmull_rom_segments(&small, CHORDAL, CatmullRomEnds::Reflect).unwrap();
        // Chordal is scale invariant: the tangents scale with the points.
        for (b, u) in big.iter().zip(&unit) {
            let scaled: Vec<f64> = u.m1().iter().map(|x| x * 1e200).collect();
            assert!(max_diff(b.m1(), &scaled) <= 1e-13 * 1e200);
        }
    }
}
