//! Choosing where a batch is evaluated: the GPU kernels, the fast CPU
//! backend or the f64 reference, by hand or automatically.
//!
//! [`Backend::Auto`] takes the GPU when the adapter is real hardware, and
//! the fast CPU backend when there is no adapter or the only one is a
//! software rasteriser (wgpu reports [`wgpu::DeviceType::Cpu`], as for
//! Mesa's lavapipe and llvmpipe): such an adapter runs the kernels on the
//! same cores, behind a driver, and cannot beat code written for them
//! (1M cubics x 64 samples on a 2-core machine: about 1.2 s through
//! lavapipe, about 0.1 s on the fast CPU backend).

use std::fmt;
use std::sync::OnceLock;

use crate::batch::CurveBatch;
use crate::error::Error;
use crate::eval::{EvalOptions, Evaluated};
use crate::gpu::{Engine, EngineOptions};

/// Where an evaluation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Backend {
    /// The GPU on a hardware adapter, else the fast CPU backend (module
    /// docs).
    #[default]
    Auto,
    /// The f32 WGSL kernels ([`crate::gpu::Engine`]), on whatever adapter
    /// wgpu finds, software ones included.
    Gpu,
    /// The fast CPU backend ([`crate::cpu::fast`]): f64 by default, f32 on
    /// request, on every core.
    Cpu,
    /// The plain f64 reference ([`crate::cpu::evaluate`]), one thread: the
    /// specification the others are tested against.
    CpuReference,
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Auto => "auto",
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
            Backend::CpuReference => "cpu-reference",
        })
    }
}

/// The scalar type of an evaluation's output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Precision {
    /// `f32`: what the GPU computes; on the CPU, half the bytes to write.
    F32,
    /// `f64`: the CPU backends' default.
    F64,
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        })
    }
}

/// An evaluation's result in the precision it was computed in.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// From the GPU, or the fast CPU backend asked for f32.
    F32(Evaluated<f32>),
    /// From the CPU backends.
    F64(Evaluated<f64>),
}

impl Output {
    /// The precision of the values.
    #[must_use]
    pub fn precision(&self) -> Precision {
        match self {
            Output::F32(_) => Precision::F32,
            Output::F64(_) => Precision::F64,
        }
    }

    /// Every position, widened to f64 (a copy; match on the variants to
    /// read the values in place).
    #[must_use]
    pub fn positions_f64(&self) -> Vec<f64> {
        match self {
            Output::F32(e) => e.positions().iter().map(|&x| f64::from(x)).collect(),
            Output::F64(e) => e.positions().to_vec(),
        }
    }
}

/// Caller-owned arrays for [`Evaluator::evaluate_into`], in the
/// evaluator's precision, laid out as [`Evaluated::positions`] and
/// [`Evaluated::derivatives`]: each exactly
/// [`CurveBatch::total_scalars`] long.
#[derive(Debug)]
pub enum OutputInto<'a> {
    /// For an evaluator whose precision is f32.
    F32 {
        /// Receives the positions.
        positions: &'a mut [f32],
        /// Receives the derivatives, when given.
        derivatives: Option<&'a mut [f32]>,
    },
    /// For an evaluator whose precision is f64.
    F64 {
        /// Receives the positions.
        positions: &'a mut [f64],
        /// Receives the derivatives, when given.
        derivatives: Option<&'a mut [f64]>,
    },
}

impl OutputInto<'_> {
    /// The precision of the arrays.
    #[must_use]
    pub fn precision(&self) -> Precision {
        match self {
            OutputInto::F32 { .. } => Precision::F32,
            OutputInto::F64 { .. } => Precision::F64,
        }
    }
}

/// What [`Backend::Auto`] resolves to on this machine, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// [`Backend::Gpu`] or [`Backend::Cpu`].
    pub backend: Backend,
    /// One sentence for people, naming the adapter.
    pub reason: String,
}

/// The choice of [`Backend::Auto`] given the adapter wgpu offers (`None`:
/// none) and the precision asked for (`None`: the backend's own).
///
/// ```
/// use gputess::backend::{auto_choice, Backend, Precision};
/// assert_eq!(auto_choice(None, None).backend, Backend::Cpu);
/// let mut software = wgpu::AdapterInfo::new(wgpu::DeviceType::Cpu, wgpu::Backend::Vulkan);
/// software.name = "llvmpipe".into();
/// assert_eq!(auto_choice(Some(&software), None).backend, Backend::Cpu);
/// let mut card = wgpu::AdapterInfo::new(wgpu::DeviceType::DiscreteGpu, wgpu::Backend::Vulkan);
/// card.name = "NVIDIA H100".into();
/// assert_eq!(auto_choice(Some(&card), None).backend, Backend::Gpu);
/// assert_eq!(auto_choice(Some(&card), Some(Precision::F64)).backend, Backend::Cpu);
/// ```
#[must_use]
pub fn auto_choice(adapter: Option<&wgpu::AdapterInfo>, precision: Option<Precision>) -> Choice {
    let cpu = |reason: String| Choice {
        backend: Backend::Cpu,
        reason,
    };
    match adapter {
        None => cpu("no GPU adapter was found, so the fast CPU backend runs".into()),
        Some(_) if precision == Some(Precision::F64) => cpu(
            "f64 output was asked for: the fast CPU backend computes it on every machine \
                 (the GPU's f64 kernels run on adapters with SHADER_F64 when --backend gpu \
                 asks, at whatever f64 rate the card has)"
                .into(),
        ),
        Some(info) if info.device_type == wgpu::DeviceType::Cpu => cpu(format!(
            "the only adapter, {} ({:?}), is a software rasteriser on the CPU \
             (wgpu reports DeviceType::Cpu), and the fast CPU backend is faster on the same cores",
            info.name, info.backend
        )),
        Some(info) => Choice {
            backend: Backend::Gpu,
            reason: format!(
                "{} ({:?}) is a hardware adapter ({:?})",
                info.name, info.backend, info.device_type
            ),
        },
    }
}

/// The adapter [`crate::gpu::Engine::new`] would open, without opening a
/// device on it; `None` when there is none.
#[must_use]
pub fn probe_adapter() -> Option<wgpu::AdapterInfo> {
    pollster::block_on(crate::gpu::request_adapter())
        .ok()
        .map(|a| a.get_info())
}

/// A backend opened once for many evaluations: the GPU engine when the
/// backend needs one, the choice [`Backend::Auto`] made, and the precision.
///
/// ```
/// use gputess::backend::{Backend, Evaluator, Output, Precision};
/// use gputess::{CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [2.0, 4.0]], None, Sampling::Uniform(3))?;
/// let evaluator = Evaluator::new(Backend::Cpu, Some(Precision::F32))?;
/// match evaluator.evaluate(&batch, &EvalOptions::new())? {
///     Output::F32(out) => assert_eq!(out.positions(), &[0.0, 0.0, 1.0, 2.0, 2.0, 4.0]),
///     Output::F64(_) => unreachable!("f32 was asked for"),
/// }
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Clone)]
pub struct Evaluator {
    backend: Backend,
    precision: Precision,
    reason: String,
    engine: Option<Engine>,
}

impl fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Evaluator")
            .field("backend", &self.backend)
            .field("precision", &self.precision)
            .field("reason", &self.reason)
            .field("engine", &self.engine.as_ref().map(Engine::describe))
            .finish()
    }
}

impl Evaluator {
    /// Resolves `backend` ([`Backend::Auto`] probes the adapter) and opens
    /// the GPU engine if it is needed. `precision` `None` means the
    /// backend's own: f32 on the GPU, f64 on the CPU backends.
    ///
    /// # Errors
    /// [`Error::InvalidOption`] for f32 from the f64 reference;
    /// [`Error::F64Unavailable`] for f64 on a GPU without `SHADER_F64`;
    /// [`Error::NoAdapter`] and [`Error::Device`] when [`Backend::Gpu`] (or
    /// `Auto` on a hardware adapter) cannot open its device.
    pub fn new(backend: Backend, precision: Option<Precision>) -> Result<Self, Error> {
        Self::with_engine_options(backend, precision, &EngineOptions::new())
    }

    /// As [`Evaluator::new`], opening the GPU engine (when the backend
    /// needs one) with `options`, e.g. a smaller pipeline cache:
    ///
    /// ```
    /// use gputess::backend::{Backend, Evaluator};
    /// use gputess::gpu::EngineOptions;
    /// let options = EngineOptions::new().with_max_pipelines(16);
    /// let cpu = Evaluator::with_engine_options(Backend::Cpu, None, &options)?;
    /// assert!(cpu.engine().is_none());
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// As [`Evaluator::new`].
    pub fn with_engine_options(
        backend: Backend,
        precision: Option<Precision>,
        options: &EngineOptions,
    ) -> Result<Self, Error> {
        let (backend, reason) = match backend {
            Backend::Auto => {
                let choice = auto_choice(probe_adapter().as_ref(), precision);
                (choice.backend, choice.reason)
            }
            other => (other, format!("--backend {other} was asked for")),
        };
        let precision = match (backend, precision) {
            (Backend::CpuReference, Some(Precision::F32)) => {
                return Err(Error::InvalidOption {
                    option: "--precision",
                    reason: "f32: the reference computes in f64; use --backend cpu for f32".into(),
                })
            }
            (Backend::Gpu, p) => p.unwrap_or(Precision::F32),
            (_, Some(p)) => p,
            (_, None) => Precision::F64,
        };
        let engine = match backend {
            Backend::Gpu => Some(Engine::with_options(options)?),
            _ => None,
        };
        if let (Some(engine), Precision::F64) = (&engine, precision) {
            if !engine.has_f64() {
                return Err(Error::F64Unavailable {
                    adapter: engine.describe(),
                });
            }
        }
        Ok(Evaluator {
            backend,
            precision,
            reason,
            engine,
        })
    }

    /// Wraps an engine the caller already has: [`Backend::Gpu`], f32.
    #[must_use]
    pub fn from_engine(engine: Engine) -> Self {
        Evaluator {
            backend: Backend::Gpu,
            precision: Precision::F32,
            reason: format!("the engine on {} was given", engine.describe()),
            engine: Some(engine),
        }
    }

    /// The backend in use (never [`Backend::Auto`]).
    #[must_use]
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The precision of the outputs.
    #[must_use]
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Why this backend runs, for people.
    #[must_use]
    pub fn reason(&self) -> &str {
        &self.reason
    }

    /// The GPU engine, when the backend is [`Backend::Gpu`].
    #[must_use]
    pub fn engine(&self) -> Option<&Engine> {
        self.engine.as_ref()
    }

    /// Evaluates `batch` on this backend.
    ///
    /// # Errors
    /// Whatever the backend's own entry point returns for the batch.
    pub fn evaluate(&self, batch: &CurveBatch, options: &EvalOptions) -> Result<Output, Error> {
        match (&self.engine, self.backend, self.precision) {
            (Some(engine), _, Precision::F32) => engine.evaluate(batch, options).map(Output::F32),
            (Some(engine), _, Precision::F64) => {
                engine.evaluate_f64(batch, options).map(Output::F64)
            }
            (None, Backend::CpuReference, _) => {
                crate::cpu::evaluate(batch, options).map(Output::F64)
            }
            (None, _, Precision::F32) => {
                crate::cpu::fast::evaluate(batch, options).map(Output::F32)
            }
            (None, _, Precision::F64) => {
                crate::cpu::fast::evaluate(batch, options).map(Output::F64)
            }
        }
    }

    /// [`Evaluator::evaluate`] into the caller's arrays: arrays reused
    /// from call to call spare the host the fresh pages of a new result,
    /// the fastest way to run many batches. The derivatives are written
    /// when `out` has an array for them (`options.derivatives` is
    /// ignored). The reference backend evaluates into a new result and
    /// copies it.
    ///
    /// ```
    /// use gputess::backend::{Backend, Evaluator, OutputInto, Precision};
    /// use gputess::{CurveBatch, EvalOptions, Sampling};
    /// let mut batch = CurveBatch::new();
    /// batch.push_points(&[[0.0], [2.0]], None, Sampling::Uniform(3))?;
    /// let evaluator = Evaluator::new(Backend::Cpu, Some(Precision::F32))?;
    /// let (mut positions, mut slopes) = (vec![0.0f32; 3], vec![0.0f32; 3]);
    /// let out = OutputInto::F32 { positions: &mut positions, derivatives: Some(&mut slopes) };
    /// evaluator.evaluate_into(&batch, &EvalOptions::new(), out)?;
    /// assert_eq!((positions, slopes), (vec![0.0, 1.0, 2.0], vec![2.0; 3]));
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidOption`] when the arrays' precision is not the
    /// evaluator's, or an array's length is not
    /// [`CurveBatch::total_scalars`] (naming the array); otherwise what
    /// the backend's own entry point returns. After an error the arrays
    /// hold partial results.
    pub fn evaluate_into(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        out: OutputInto<'_>,
    ) -> Result<(), Error> {
        let wrong_precision = |out: &OutputInto<'_>| Error::InvalidOption {
            option: "positions",
            reason: format!(
                "the arrays hold {}; this evaluator computes {}",
                out.precision(),
                self.precision
            ),
        };
        if out.precision() != self.precision {
            return Err(wrong_precision(&out));
        }
        match (&self.engine, self.backend, out) {
            (
                Some(engine),
                _,
                OutputInto::F32 {
                    positions,
                    derivatives,
                },
            ) => engine.evaluate_into(batch, options, positions, derivatives),
            (
                None,
                Backend::CpuReference,
                OutputInto::F64 {
                    positions,
                    derivatives,
                },
            ) => {
                crate::cpu::check_output_lengths(batch, positions, derivatives.as_deref())?;
                let options = options.with_derivatives(derivatives.is_some());
                let result = crate::cpu::evaluate(batch, &options)?;
                positions.copy_from_slice(result.positions());
                if let (Some(out), Some(computed)) = (derivatives, result.derivatives()) {
                    out.copy_from_slice(computed);
                }
                Ok(())
            }
            (
                None,
                _,
                OutputInto::F32 {
                    positions,
                    derivatives,
                },
            ) => crate::cpu::fast::evaluate_into(batch, options.method, positions, derivatives),
            (
                None,
                _,
                OutputInto::F64 {
                    positions,
                    derivatives,
                },
            ) => crate::cpu::fast::evaluate_into(batch, options.method, positions, derivatives),
            (
                Some(engine),
                _,
                OutputInto::F64 {
                    positions,
                    derivatives,
                },
            ) => engine.evaluate_into_f64(batch, options, positions, derivatives),
        }
    }
}

/// Evaluates `batch` with [`Backend::Auto`] and the backend's own
/// precision, on an [`Evaluator`] opened at the first call and shared by
/// every later one in the process.
///
/// ```
/// let mut batch = gputess::CurveBatch::new();
/// batch.push_points(&[[0.0], [1.0], [2.0]], None, gputess::Sampling::Uniform(3))?;
/// let out = gputess::evaluate(&batch, &gputess::EvalOptions::new())?;
/// assert_eq!(out.positions_f64(), vec![0.0, 1.0, 2.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// As [`Evaluator::new`] (at the first call) and [`Evaluator::evaluate`].
pub fn evaluate(batch: &CurveBatch, options: &EvalOptions) -> Result<Output, Error> {
    static DEFAULT: OnceLock<Result<Evaluator, Error>> = OnceLock::new();
    match DEFAULT.get_or_init(|| Evaluator::new(Backend::Auto, None)) {
        Ok(evaluator) => evaluator.evaluate(batch, options),
        Err(e) => Err(e.clone()),
    }
}
