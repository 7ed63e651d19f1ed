//! Curve models and their exact (f64) reference maths.
//!
//! - [`bernstein`]: the basis `B_{i,n}`, binomials, the matrix forms `M`.
//! - [`BezierCurve`] / [`BezierView`]: polynomial and rational Bézier curves
//!   of degree 0..=[`MAX_DEGREE`] in dimension 1..=4: evaluation (de
//!   Casteljau, Bernstein), derivatives, subdivision, degree elevation.
//! - [`PowerCurve`]: the power-basis form and back.

pub mod arclength;
mod bernstein;
mod bezier;
pub mod catmull_rom;
pub mod conic;
pub mod flatten;
pub mod frame;
pub mod hermite;
mod point;
mod power;
mod typed;

#[cfg(test)]
mod tests;

pub use bernstein::{
    bernstein, bernstein_all, bernstein_derivative, bezier_matrix, bezier_matrix_inverse, binomial,
    CUBIC_MATRIX, LINEAR_MATRIX, QUADRATIC_MATRIX,
};
pub(crate) use bezier::validate;
pub use bezier::{BezierCurve, BezierView, Jet, Method, MAX_DEGREE};
pub use point::{ControlPoint, Point, MAX_DIMENSION};
pub use power::PowerCurve;
pub use typed::TypedCurve;
