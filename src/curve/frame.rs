//! Differential geometry of a curve at a parameter: the unit tangent, the
//! normal and the curvature, from the first two derivatives.
//!
//! - `T = C' / |C'|`;
//! - in the plane, `N` is `T` turned a quarter left, `(-T_y, T_x)`, and the
//!   curvature is signed, `κ = (x' y'' - y' x'') / |C'|^3` (positive when
//!   the curve turns left);
//! - in 3D and 4D, `N` is the principal normal, the part of `C''`
//!   perpendicular to `T`, normalised (zero where the curve is straight),
//!   and `κ = sqrt(|C'|^2 |C''|^2 - (C'.C'')^2) / |C'|^3 >= 0`;
//! - in 1D, `T = ±1`, `N = 0` and `κ = 0`.
//!
//! Where the speed vanishes (a cusp) the tangent is the direction of
//! `C''` (the limit of `T` on one side) and the curvature is infinite.
//!
//! ```
//! use gputess::curve::{frame::Frame, BezierCurve};
//! // The unit circle's quarter as a rational quadratic: κ = 1 everywhere.
//! let w = std::f64::consts::FRAC_1_SQRT_2;
//! let c = BezierCurve::from_points(&[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])?.with_weights(vec![1.0, w, 1.0])?;
//! let f = Frame::of(&c.view().jet(0.3));
//! assert!((f.curvature - 1.0).abs() < 1e-12);
//! # Ok::<(), gputess::CurveError>(())
//! ```

use super::bezier::Jet;
use super::point::{Point, MAX_DIMENSION};

/// Unit tangent, normal and curvature at one parameter (see the module
/// docs for the conventions per dimension).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// `C' / |C'|`.
    pub tangent: Point,
    /// The left normal (2D) or the principal normal (3D, 4D).
    pub normal: Point,
    /// Signed in 2D, non-negative otherwise; infinite at a cusp.
    pub curvature: f64,
}

impl Frame {
    /// The frame from a jet (`position`, `first`, `second`).
    #[must_use]
    pub fn of(jet: &Jet) -> Frame {
        let d = jet.first.len();
        let a = &jet.first[..];
        let b = &jet.second[..];
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
        // Scaled by the larger derivative so that the squares cannot
        // overflow or underflow.
        let m = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
        let mut tangent = [0.0; MAX_DIMENSION];
        let mut normal = [0.0; MAX_DIMENSION];
        if m == 0.0 {
            return Frame {
                tangent: Point::new(d, tangent),
                normal: Point::new(d, normal),
                curvature: 0.0,
            };
        }
        let a: Vec<f64> = a.iter().map(|x| x / m).collect();
        let b: Vec<f64> = b.iter().map(|x| x / m).collect();
        // A speed within rounding of zero (relative to C'') is a cusp: its
        // direction is noise, C'''s is the limit tangent.
        let raw_speed = dot(&a, &a).sqrt();
        let speed = if raw_speed > 64.0 * f64::EPSILON * dot(&b, &b).sqrt() {
            raw_speed
        } else {
            0.0
        };
        let direction = if speed > 0.0 { &a } else { &b };
        let length = dot(direction, direction).sqrt();
        for c in 0..d {
            tangent[c] = direction[c] / length;
        }
        // Curvature in the unscaled units: κ = |a x b| / |a|^3 / m.
        let curvature = match d {
            1 => 0.0,
            2 => {
                normal[0] = -tangent[1];
                normal[1] = tangent[0];
                let cross = a[0] * b[1] - a[1] * b[0];
                if speed > 0.0 {
                    cross / speed.powi(3) / m
                } else {
                    f64::INFINITY
                }
            }
            _ => {
                let along = dot(&b, &tangent[..d]);
                let mut perpendicular: Vec<f64> =
                    (0..d).map(|c| b[c] - along * tangent[c]).collect();
                let size = dot(&perpendicular, &perpendicular).sqrt();
                // Within rounding of zero (relative to C'', as the cusp
                // test): C'' along C', a straight stretch, whose normal
                // would be the direction of rounding noise.
                let straight = size <= 64.0 * f64::EPSILON * dot(&b, &b).sqrt();
                if !straight {
                    // Once more against T: the first pass leaves a part
                    // along T of the size of its rounding, which is large
                    // beside a small perpendicular (a nearly straight curve).
                    let again = dot(&perpendicular, &tangent[..d]);
                    for c in 0..d {
                        perpendicular[c] -= again * tangent[c];
                    }
                    let size = dot(&perpendicular, &perpendicular).sqrt();
                    for c in 0..d {
                        normal[c] = perpendicular[c] / size;
                    }
                }
                let cross = if d == 3 {
                    let c = [
                        a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0],
                    ];
                    dot(&c, &c).sqrt()
                } else {
                    // Lagrange's identity (4D); it cancels where the curve
                    // is nearly straight.
                    (dot(&a, &a) * dot(&b, &b) - dot(&a, &b).powi(2))
                        .max(0.0)
                        .sqrt()
                };
                if straight && speed > 0.0 {
                    // Straight to rounding: κ = 0, as the normal says.
                    0.0
                } else if speed > 0.0 {
                    cross / speed.powi(3) / m
                } else {
                    f64::INFINITY
                }
            }
        };
        Frame {
            tangent: Point::new(d, tangent),
            normal: Point::new(d, normal),
            curvature,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::BezierCurve;

    #[test]
    fn circles_have_curvature_one_over_r() {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        for r in [1e-3, 1.0, 250.0] {
            let c = BezierCurve::from_points(&[[r, 0.0], [r, r], [0.0, r]])
                .unwrap()
                .with_weights(vec![1.0, w, 1.0])
                .unwrap();
            for k in 0..=10 {
                let t = f64::from(k) / 10.0;
                let f = Frame::of(&c.view().jet(t));
                assert!(
                    (f.curvature - 1.0 / r).abs() <= 1e-12 / r,
                    "r {r} t {t}: {}",
                    f.curvature
                );
                // The left normal of a counterclockwise circle points to its centre.
                let p = c.eval(t);
                let to_centre = [-p[0] / r, -p[1] / r];
                assert!(
                    (f.normal[0] - to_centre[0]).abs() < 1e-12
                        && (f.normal[1] - to_centre[1]).abs() < 1e-12
                );
            }
        }
        // Clockwise: negative in the plane.
        let c = BezierCurve::from_points(&[[0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])
            .unwrap()
            .with_weights(vec![1.0, w, 1.0])
            .unwrap();
        assert!((Frame::of(&c.view().jet(0.5)).curvature + 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_helix_and_degenerate_cases() {
        // The parabola (t, t^2) lifted into 3D along z = 2t: C' = (1, 2t, 2),
        // C'' = (0, 2, 0); at t = 0, κ = |C' x C''| / |C'|^3 = 2 sqrt(5) / 5^1.5.
        let c =
            BezierCurve::from_points(&[[0.0, 0.0, 0.0], [0.5, 0.0, 1.0], [1.0, 1.0, 2.0]]).unwrap();
        let f = Frame::of(&c.view().jet(0.0));
        let exact = 2.0 * 5f64.sqrt() / 5f64.powf(1.5);
        assert!((f.curvature - exact).abs() < 1e-14, "{}", f.curvature);
        assert!(f.normal[1] > 0.99 * f.normal.iter().map(|x| x * x).sum::<f64>().sqrt());
        // A straight line: κ = 0, no principal normal.
        let line = BezierCurve::from_points(&[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]).unwrap();
        let f = Frame::of(&line.view().jet(0.5));
        assert_eq!((f.curvature, &f.normal[..]), (0.0, &[0.0, 0.0, 0.0][..]));
        // Out and back along one line: C'' is parallel to C' everywhere,
        // so the normal is zero, not the direction of rounding noise.
        for middle in [[1.0, 1.0, 1.0], [1.0, 2.0, 3.0], [0.3, -7.0, 1e-3]] {
            let there_and_back = BezierCurve::from_points(&[[0.0; 3], middle, [0.0; 3]]).unwrap();
            for k in [0, 1, 3, 7, 9, 10] {
                let t = f64::from(k) / 10.0;
                let f = Frame::of(&there_and_back.view().jet(t));
                assert_eq!(&f.normal[..], &[0.0; 3][..], "{middle:?} t {t}");
                assert_eq!(f.curvature, 0.0, "{middle:?} t {t}");
            }
        }
        // Nearly straight: the normal is a unit vector perpendicular to T
        // to rounding, though the perpendicular part is 1e-12 of C''.
        for offset in [1e-3, 1e-6, 1e-9, 1e-12] {
            let c =
                BezierCurve::from_points(&[[0.0; 3], [1.0; 3], [1.0, 1.0, 1.0 + offset], [0.0; 3]])
                    .unwrap();
            for k in 0..=10 {
                let f = Frame::of(&c.view().jet(f64::from(k) / 10.0));
                let dot = f
                    .tangent
                    .iter()
                    .zip(f.normal.iter())
                    .map(|(a, b)| a * b)
                    .sum::<f64>();
                let unit = f.normal.iter().map(|x| x * x).sum::<f64>();
                assert!(dot.abs() < 1e-15, "offset {offset} k {k}: T.N = {dot}");
                assert!(
                    (unit - 1.0).abs() < 1e-14,
                    "offset {offset} k {k}: |N|^2 = {unit}"
                );
            }
        }
        // A cusp: the speed vanishes at t = 1/2.
        let cusp =
            BezierCurve::from_points(&[[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]]).unwrap();
        let f = Frame::of(&cusp.view().jet(0.5));
        assert!(f.curvature.is_infinite());
        assert!((f.tangent.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

/// Frames of a whole batch (from [`crate::cpu::differential`] in f64 or
/// [`crate::gpu::Engine::differential`] in f32): per sample, `dimension`
/// scalars of tangent and of normal, and one curvature.
#[derive(Debug, Clone, PartialEq)]
pub struct Differential<S> {
    pub(crate) spans: Vec<crate::eval::CurveSpan>,
    pub(crate) tangents: Vec<S>,
    pub(crate) normals: Vec<S>,
    pub(crate) curvatures: Vec<S>,
}

impl<S: Copy> Differential<S> {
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

    /// Where curve `i`'s tangents and normals are (as positions are in
    /// [`crate::Evaluated`]).
    #[must_use]
    pub fn span(&self, i: usize) -> crate::eval::CurveSpan {
        self.spans[i]
    }

    /// Curve `i`'s unit tangents, `dimension` scalars a sample.
    #[must_use]
    pub fn curve_tangents(&self, i: usize) -> &[S] {
        &self.tangents[self.spans[i].range()]
    }

    /// Curve `i`'s normals.
    #[must_use]
    pub fn curve_normals(&self, i: usize) -> &[S] {
        &self.normals[self.spans[i].range()]
    }

    /// Curve `i`'s curvatures, one a sample.
    #[must_use]
    pub fn curve_curvatures(&self, i: usize) -> &[S] {
        let start: usize = self.spans[..i].iter().map(|s| s.samples).sum();
        &self.curvatures[start..start + self.spans[i].samples]
    }
}
