//! Curves described by what they are (a spline through points, a circle)
//! rather than by Bézier control points, each expanded into the Bézier
//! pieces that the evaluators take.

use std::f64::consts::TAU;

use super::bezier::BezierCurve;
use super::catmull_rom::{catmull_rom, CatmullRomEnds};
use super::conic::{circle, circle_arc, conic, ellipse};
use super::hermite::hermite_spline;
use crate::error::CurveError;

/// A curve of one of the batch format's types (angles in radians).
///
/// ```
/// use gputess::TypedCurve;
/// let circle = TypedCurve::Circle { center: [0.0, 0.0], radius: 6.0 };
/// assert_eq!(circle.pieces()?.len(), 4);
/// assert_eq!(circle.exact_length(), Some(12.0 * std::f64::consts::PI));
/// assert!(circle.is_closed());
/// assert_eq!(circle.type_name(), "circle");
/// # Ok::<(), gputess::CurveError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum TypedCurve {
    /// A Bézier curve, one piece.
    Bezier(BezierCurve),
    /// A cubic Hermite spline: one tangent per point, `N - 1` pieces
    /// ([`crate::curve::hermite::hermite_spline`]).
    Hermite {
        /// The points the spline passes through.
        points: Vec<Vec<f64>>,
        /// The tangent at each point, with respect to each piece's `t`.
        tangents: Vec<Vec<f64>>,
    },
    /// A Catmull-Rom spline, `N - 1` pieces (`N` when closed)
    /// ([`crate::curve::catmull_rom::catmull_rom`]).
    CatmullRom {
        /// The points the spline passes through.
        points: Vec<Vec<f64>>,
        /// The parameterisation exponent in `[0, 1]`.
        alpha: f64,
        /// What lies beyond the ends.
        ends: CatmullRomEnds,
    },
    /// A full circle as four quarter arcs, counterclockwise from angle 0.
    Circle {
        /// The centre.
        center: [f64; 2],
        /// The radius, positive.
        radius: f64,
    },
    /// A circular arc from `start` through `sweep` (counterclockwise when
    /// positive, at most a full turn), as pieces of at most 90 degrees.
    Arc {
        /// The centre.
        center: [f64; 2],
        /// The radius, positive.
        radius: f64,
        /// The start angle.
        start: f64,
        /// The signed angle swept.
        sweep: f64,
    },
    /// An ellipse as four quarter arcs.
    Ellipse {
        /// The centre.
        center: [f64; 2],
        /// The semi-axes along the ellipse's own axes.
        semi_axes: [f64; 2],
        /// The counterclockwise turn of its first axis from x.
        rotation: f64,
    },
    /// A rational quadratic with weights `[1, weight, 1]`, one piece.
    Conic {
        /// Exactly three points: start, control point, end.
        points: Vec<Vec<f64>>,
        /// Positive; below 1 an ellipse arc, 1 a parabola, above a hyperbola.
        weight: f64,
    },
}

impl TypedCurve {
    /// Every type name, as the batch format's `type` field spells it.
    pub const TYPE_NAMES: [&'static str; 7] = [
        "bezier",
        "hermite",
        "catmull_rom",
        "circle",
        "arc",
        "ellipse",
        "conic",
    ];

    /// The type's name, one of [`TypedCurve::TYPE_NAMES`].
    #[must_use]
    pub fn type_name(&self) -> &'static str {
        match self {
            TypedCurve::Bezier(_) => "bezier",
            TypedCurve::Hermite { .. } => "hermite",
            TypedCurve::CatmullRom { .. } => "catmull_rom",
            TypedCurve::Circle { .. } => "circle",
            TypedCurve::Arc { .. } => "arc",
            TypedCurve::Ellipse { .. } => "ellipse",
            TypedCurve::Conic { .. } => "conic",
        }
    }

    /// The curve's Bézier pieces in order, each over its own `t` in
    /// `[0, 1]`, the end of one the start of the next.
    ///
    /// # Errors
    /// The [`CurveError`] of the constructor concerned (a spline's points,
    /// tangents or alpha, a radius, an angle, a weight), and
    /// [`CurveError::ConicPointCount`] for a conic without three points.
    pub fn pieces(&self) -> Result<Vec<BezierCurve>, CurveError> {
        match self {
            TypedCurve::Bezier(curve) => Ok(vec![curve.clone()]),
            TypedCurve::Hermite { points, tangents } => hermite_spline(points, tangents),
            TypedCurve::CatmullRom {
                points,
                alpha,
                ends,
            } => catmull_rom(points, *alpha, *ends),
            TypedCurve::Circle { center, radius } => circle(*center, *radius),
            TypedCurve::Arc {
                center,
                radius,
                start,
                sweep,
            } => circle_arc(*center, *radius, *start, *sweep),
            TypedCurve::Ellipse {
                center,
                semi_axes,
                rotation,
            } => ellipse(*center, *semi_axes, *rotation),
            TypedCurve::Conic { points, weight } => match &points[..] {
                [p0, p1, p2] => conic(p0, p1, p2, *weight).map(|c| vec![c]),
                _ => Err(CurveError::ConicPointCount {
                    found: points.len(),
                }),
            },
        }
    }

    /// The length in closed form where there is one: `2 pi r` for a
    /// circle, `r |sweep|` for an arc; `None` for the other types.
    #[must_use]
    pub fn exact_length(&self) -> Option<f64> {
        match self {
            TypedCurve::Circle { radius, .. } => Some(TAU * radius),
            TypedCurve::Arc { radius, sweep, .. } => Some(radius * sweep.abs()),
            _ => None,
        }
    }

    /// Whether the curve ends where it starts: circles, ellipses, closed
    /// Catmull-Rom splines and full-turn arcs always; a Bézier curve or a
    /// Hermite spline whose first and last points are equal.
    #[must_use]
    pub fn is_closed(&self) -> bool {
        match self {
            TypedCurve::Circle { .. } | TypedCurve::Ellipse { .. } => true,
            TypedCurve::Arc { sweep, .. } => sweep.abs() == TAU,
            TypedCurve::CatmullRom { ends, .. } => *ends == CatmullRomEnds::Closed,
            TypedCurve::Bezier(curve) => curve.point(0) == curve.point(curve.degree()),
            TypedCurve::Hermite { points, .. } => {
                points.len() > 1 && points.first() == points.last()
            }
            TypedCurve::Conic { .. } => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn examples() -> Vec<(TypedCurve, usize)> {
        let pts = |p: &[[f64; 2]]| p.iter().map(|q| q.to_vec()).collect::<Vec<_>>();
        vec![
            (
                TypedCurve::Bezier(BezierCurve::from_points(&[[0.0, 0.0], [1.0, 1.0]]).unwrap()),
                1,
            ),
            (
                TypedCurve::Hermite {
                    points: pts(&[[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]]),
                    tangents: pts(&[[0.0, 1.0], [0.0, -1.0], [1.0, 0.0]]),
                },
                2,
            ),
            (
                TypedCurve::CatmullRom {
                    points: pts(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]]),
                    alpha: 0.5,
                    ends: CatmullRomEnds::Closed,
                },
                4,
            ),
            (
                TypedCurve::Circle {
                    center: [1.0, 2.0],
                    radius: 3.0,
                },
                4,
            ),
            (
                TypedCurve::Arc {
                    center: [0.0, 0.0],
                    radius: 2.0,
                    start: 1.0,
                    sweep: -3.5,
                },
                3,
            ),
            (
                TypedCurve::Ellipse {
                    center: [0.0, 0.0],
                    semi_axes: [2.0, 1.0],
                    rotation: 0.3,
                },
                4,
            ),
            (
                TypedCurve::Conic {
                    points: pts(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]),
                    weight: 0.5,
                },
                1,
            ),
        ]
    }

    #[test]
    fn pieces_follow_one_another_and_closed_curves_close() {
        for (curve, count) in examples() {
            let pieces = curve.pieces().unwrap();
            assert_eq!(pieces.len(), count, "{}", curve.type_name());
            for pair in pieces.windows(2) {
                let (a, b) = (pair[0].eval(1.0), pair[1].eval(0.0));
                let gap = a
                    .iter()
                    .zip(b.iter())
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                assert!(gap <= 1e-14 * 10.0, "{}: gap {gap}", curve.type_name());
            }
            let (first, last) = (pieces[0].eval(0.0), pieces[count - 1].eval(1.0));
            let gap = first
                .iter()
                .zip(last.iter())
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert_eq!(
                curve.is_closed(),
                gap <= 1e-14 * 10.0,
                "{}",
                curve.type_name()
            );
        }
        let names: Vec<&str> = examples().iter().map(|(c, _)| c.type_name()).collect();
        assert_eq!(names, TypedCurve::TYPE_NAMES);
        // The error message lists every valid name.
        let message = CurveError::UnknownType { found: "x".into() }.to_string();
        assert!(TypedCurve::TYPE_NAMES.iter().all(|n| message.contains(n)));
    }

    #[test]
    fn exact_lengths_bound_the_inscribed_polylines() {
        // A chord over angle delta is 2 r sin(delta/2) >= r delta (1 - delta^2/24),
        // so the polyline's length L satisfies 0 <= exact - L <= exact max(delta)^2 / 24.
        let cases = [
            TypedCurve::Circle {
                center: [1.0, -2.0],
                radius: 6.0,
            },
            TypedCurve::Arc {
                center: [0.0, 0.0],
                radius: 2.5,
                start: 0.4,
                sweep: -4.0,
            },
        ];
        for curve in cases {
            let exact = curve.exact_length().unwrap();
            let (center, radius) = match curve {
                TypedCurve::Circle { center, radius } | TypedCurve::Arc { center, radius, .. } => {
                    (center, radius)
                }
                _ => unreachable!(),
            };
            let mut length = 0.0;
            let mut widest: f64 = 0.0;
            for piece in curve.pieces().unwrap() {
                let points: Vec<_> = (0..=256).map(|j| piece.eval(j as f64 / 256.0)).collect();
                for w in points.windows(2) {
                    let chord = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                    length += chord;
                    widest = widest.max(2.0 * (chord / (2.0 * radius)).asin());
                }
                assert!(points
                    .iter()
                    .all(|p| ((p[0] - center[0]).hypot(p[1] - center[1]) - radius).abs() < 1e-13));
            }
            let deficit = exact - length;
            assert!(
                deficit >= -1e-12 && deficit <= exact * widest * widest / 24.0 + 1e-12,
                "{deficit}"
            );
        }
        assert_eq!(
            TypedCurve::Ellipse {
                center: [0.0, 0.0],
                semi_axes: [1.0, 1.0],
                rotation: 0.0
            }
            .exact_length(),
            None
        );
        let full = TypedCurve::Arc {
            center: [0.0, 0.0],
            radius: 1.0,
            start: 0.0,
            sweep: -2.0 * PI,
        };
        assert!(full.is_closed());
    }

    #[test]
    fn a_conic_needs_three_points() {
        let curve = TypedCurve::Conic {
            points: vec![vec![0.0], vec![1.0]],
            weight: 1.0,
        };
        assert_eq!(
            curve.pieces(),
            Err(CurveError::ConicPointCount { found: 2 })
        );
    }
}
