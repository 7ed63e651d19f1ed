//! gputess: batched Bézier evaluation on the GPU (wgpu compute shaders),
//! checked against an exact f64 CPU reference.
//!
//! Every operation exists twice with one contract: the CPU reference
//! ([`cpu`], f64, written to be read) and the GPU kernels ([`gpu`], WGSL,
//! f32, written to be fast). Both take a [`CurveBatch`] and return an
//! [`Evaluated`] with the same layout, so switching backends is one line
//! and a test compares them directly.
//!
//! ```
//! use gputess::{cpu, gpu::Engine, CurveBatch, EvalOptions, Sampling};
//!
//! let mut batch = CurveBatch::new();
//! // A cubic in 2D at 64 uniform parameters t = j / 63 ...
//! batch.push_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]], None, Sampling::Uniform(64))?;
//! // ... and a rational quarter circle at three chosen parameters.
//! let w = std::f64::consts::FRAC_1_SQRT_2;
//! batch.push_points(&[glam::DVec2::X, glam::DVec2::ONE, glam::DVec2::Y], Some(&[1.0, w, 1.0]),
//!                   Sampling::Params(&[0.0, 0.5, 1.0]))?;
//!
//! let options = EvalOptions::new().with_derivatives(true);
//! let reference = cpu::evaluate(&batch, &options)?; // f64
//! assert_eq!(reference.curve_positions(0).len(), 64 * 2);
//!
//! // The same batch on the GPU (f32), when an adapter is present.
//! if let Ok(engine) = Engine::new() {
//!     let gpu = engine.evaluate(&batch, &options)?;
//!     for (g, r) in gpu.positions().iter().zip(reference.positions()) {
//!         assert!((f64::from(*g) - r).abs() < 1e-5);
//!     }
//! }
//! # Ok::<(), gputess::Error>(())
//! ```
//!
//! Modules: [`curve`] (the maths: Bernstein basis, de Casteljau,
//! derivatives, subdivision, elevation, matrix forms), [`batch`] (ragged
//! batches, validated once), [`cpu`] and [`gpu`] (the two backends),
//! [`eval`] (their shared output), [`io`] (JSON and NPY).

pub mod backend;
pub mod batch;
pub mod bench;
pub mod cpu;
pub mod curve;
mod error;
pub mod eval;
pub mod gpu;
pub mod implicit;
pub mod io;
pub mod render;
mod scale;
pub mod surface;

pub use backend::{evaluate, Backend, Precision};
pub use batch::{CurveBatch, Sampling};
pub use curve::TypedCurve;
pub use curve::{BezierCurve, Method};
pub use error::{CurveError, Error, PatchError, INSTALL_HINT, RENDER_INSTALL_HINT};
pub use eval::{CurveSpan, EvalOptions, Evaluated};

/// The README's Rust examples are compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
