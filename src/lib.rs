//! gputess: batched Bézier evaluation on the GPU (wgpu compute shaders),
//! checked against an exact f64 CPU reference.
#![warn(missing_docs)]

pub mod batch;
pub mod cpu;
pub mod curve;
mod error;
pub mod eval;
pub mod gpu;
pub mod io;

pub use batch::{CurveBatch, Sampling};
pub use curve::{BezierCurve, Method};
pub use error::{CurveError, Error, INSTALL_HINT};
pub use eval::{CurveSpan, EvalOptions, Evaluated};
