//! The output of batch evaluation, shared by every backend.

use std::sync::OnceLock;

use crate::batch::CurveBatch;
pub use crate::curve::Method;
use crate::error::{CurveError, Error};

/// What to compute for every sample of a batch.
///
/// ```
/// use gputess::{EvalOptions, Method};
/// let options = EvalOptions::new().with_method(Method::Bernstein).with_derivatives(true);
/// assert!(options.derivatives);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub struct EvalOptions {
    /// The evaluation algorithm.
    pub method: Method,
    /// Whether to compute `C'(t)` as well as `C(t)`.
    pub derivatives: bool,
    /// The most bytes one evaluation may return (positions and
    /// derivatives together); `None` means [`default_max_output_bytes`].
    /// A batch over the cap is refused with [`Error::OutputTooLarge`]
    /// naming the curve that crosses it, before anything is allocated.
    pub max_output_bytes: Option<u64>,
    /// The work ([`crate::gpu::specialisation_work`]) from which the
    /// curves of one shape in a degree tier of a batch run a GPU pipeline
    /// specialised to that shape: [`crate::gpu::SPECIALISED_MIN_WORK`] by
    /// default, about where one call repays building the pipeline; 0
    /// specialises every tier of one shape (worth it for an engine that
    /// evaluates batches of that shape again and again), `u64::MAX` none.
    /// The results obey the same error bounds either way. The CPU backends
    /// ignore it.
    pub specialise_from_work: u64,
    /// Set by the GPU's compensated self-test so that its own evaluation
    /// does not wait for itself.
    pub(crate) self_test: bool,
}

impl Default for EvalOptions {
    /// [`EvalOptions::new`].
    fn default() -> Self {
        EvalOptions::new()
    }
}

impl EvalOptions {
    /// De Casteljau, positions only.
    #[must_use]
    pub const fn new() -> Self {
        EvalOptions {
            method: Method::DeCasteljau,
            derivatives: false,
            max_output_bytes: None,
            specialise_from_work: crate::gpu::SPECIALISED_MIN_WORK,
            self_test: false,
        }
    }

    /// Sets [`EvalOptions::max_output_bytes`] (`u64::MAX` for no cap).
    #[must_use]
    pub const fn with_max_output_bytes(mut self, bytes: u64) -> Self {
        self.max_output_bytes = Some(bytes);
        self
    }

    /// The cap in force: the one set, or [`default_max_output_bytes`].
    #[must_use]
    pub fn output_cap(&self) -> u64 {
        self.max_output_bytes
            .unwrap_or_else(default_max_output_bytes)
    }

    /// Refuses, before anything is allocated, a batch whose output in `S`
    /// would exceed [`EvalOptions::output_cap`], naming the first curve
    /// whose output crosses it.
    pub(crate) fn check_output_size<S>(&self, batch: &CurveBatch) -> Result<(), Error> {
        let per_scalar = (std::mem::size_of::<S>() * (1 + usize::from(self.derivatives))) as u64;
        let cap = self.output_cap();
        let bytes_through = |e: &crate::batch::CurveEntry| {
            ((e.output_scalar + e.samples as usize * e.dimension as usize) as u64)
                .saturating_mul(per_scalar)
        };
        let entries = batch.entries();
        if entries.last().is_none_or(|e| bytes_through(e) <= cap) {
            return Ok(());
        }
        let curve = entries.partition_point(|e| bytes_through(e) <= cap);
        Err(Error::OutputTooLarge {
            curve,
            bytes: bytes_through(&entries[curve]),
            cap,
        })
    }

    /// Sets the method.
    #[must_use]
    pub const fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// Sets whether first derivatives are computed.
    #[must_use]
    pub const fn with_derivatives(mut self, derivatives: bool) -> Self {
        self.derivatives = derivatives;
        self
    }

    /// Specialised GPU pipelines from the default work on (`true`), or
    /// never (`false`): see [`EvalOptions::specialise_from_work`].
    #[must_use]
    pub const fn with_specialised_kernels(mut self, specialised: bool) -> Self {
        self.specialise_from_work = if specialised {
            crate::gpu::SPECIALISED_MIN_WORK
        } else {
            u64::MAX
        };
        self
    }

    /// Sets [`EvalOptions::specialise_from_work`].
    #[must_use]
    pub const fn with_specialise_from_work(mut self, work: u64) -> Self {
        self.specialise_from_work = work;
        self
    }
}

/// The default cap on one evaluation's output: half the memory this
/// process can still get (the smaller of the system's available memory and
/// the address-space limit, read once from `/proc` on Linux), or 8 GiB
/// where neither can be read.
///
/// ```
/// assert!(gputess::eval::default_max_output_bytes() >= 64 << 20);
/// ```
#[must_use]
pub fn default_max_output_bytes() -> u64 {
    static CAP: OnceLock<u64> = OnceLock::new();
    *CAP.get_or_init(|| {
        let available = proc_value("/proc/meminfo", "MemAvailable:", 1024);
        let address_space = proc_value("/proc/self/limits", "Max address space", 1);
        match available.into_iter().chain(address_space).min() {
            Some(bytes) => (bytes / 2).max(64 << 20),
            None => 8 << 30,
        }
    })
}

/// The first number after `key` on its line of a `/proc` file, times
/// `unit`; `None` when absent or unlimited.
fn proc_value(path: &str, key: &str, unit: u64) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let value: u64 = line[key.len()..].split_whitespace().next()?.parse().ok()?;
    Some(value.saturating_mul(unit))
}

/// A scalar of an evaluation's output: f32 from the GPU, f64 from the CPU.
pub trait OutputScalar: Copy + Send + Sync + 'static {
    /// `"f32"` or `"f64"`, for messages.
    const NAME: &'static str;
    /// Whether the value is neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// The nearest value of this type.
    fn from_f64(x: f64) -> Self;
    /// Whether the value is above zero (infinity included).
    fn is_positive(self) -> bool;
    /// Whether the value is below zero (infinity included).
    fn is_negative(self) -> bool;
}

macro_rules! impl_output_scalar {
    ($t:ty) => {
        impl OutputScalar for $t {
            const NAME: &'static str = stringify!($t);
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            fn is_positive(self) -> bool {
                self > 0.0
            }
            fn is_negative(self) -> bool {
                self < 0.0
            }
        }
    };
}

impl_output_scalar!(f32);
impl_output_scalar!(f64);

/// The index of the first non-finite value, scanning in blocks so that the
/// common all-finite case runs without a branch per value.
fn first_non_finite<S: OutputScalar>(values: &[S]) -> Option<usize> {
    const BLOCK: usize = 1024;
    values
        .chunks(BLOCK)
        .position(|block| !block.iter().fold(true, |ok, &x| ok & x.is_finite()))
        .and_then(|b| {
            let start = b * BLOCK;
            values[start..]
                .iter()
                .position(|x| !x.is_finite())
                .map(|k| start + k)
        })
}

fn overflow<S: OutputScalar>(curve: usize, sample: usize, t: f64, quantity: &'static str) -> Error {
    Error::curve(
        curve,
        CurveError::ResultOverflow {
            sample,
            t,
            quantity,
            output: S::NAME,
        },
    )
}

/// [`Evaluated::check_finite`] on arrays laid out by `spans`: clamps an
/// infinite position that the convex hull bounds to the hull's edge, and
/// refuses any other non-finite value.
pub(crate) fn clamp_or_refuse_non_finite<S: OutputScalar>(
    spans: &[CurveSpan],
    positions: &mut [S],
    derivatives: Option<&[S]>,
    batch: &CurveBatch,
) -> Result<(), Error> {
    let mut from = 0;
    while let Some(k) = first_non_finite(&positions[from..]) {
        let index = from + k;
        let (curve, sample) = locate(spans, index);
        let span = spans[curve];
        let axis = (index - span.offset) % span.dimension;
        let value = positions[index];
        let coordinates = batch
            .curve(curve)
            .coords()
            .iter()
            .skip(axis)
            .step_by(span.dimension);
        // +inf or -inf (NaN is neither above nor below zero).
        let edge = if value.is_positive() {
            coordinates.copied().reduce(f64::max)
        } else if value.is_negative() {
            coordinates.copied().reduce(f64::min)
        } else {
            None
        };
        match edge.map(S::from_f64).filter(|x| x.is_finite()) {
            Some(clamped) => positions[index] = clamped,
            None => {
                return Err(overflow::<S>(
                    curve,
                    sample,
                    batch.parameter(curve, sample),
                    "position",
                ))
            }
        }
        from = index + 1;
    }
    refuse_non_finite(spans, positions, derivatives, |curve, sample| {
        batch.parameter(curve, sample)
    })
}

/// [`Evaluated::check_finite_with`] on arrays laid out by `spans`.
pub(crate) fn refuse_non_finite<S: OutputScalar>(
    spans: &[CurveSpan],
    positions: &[S],
    derivatives: Option<&[S]>,
    parameter: impl Fn(usize, usize) -> f64,
) -> Result<(), Error> {
    let arrays =
        std::iter::once(("position", positions)).chain(derivatives.map(|d| ("derivative", d)));
    for (quantity, values) in arrays {
        if let Some(index) = first_non_finite(values) {
            let (curve, sample) = locate(spans, index);
            return Err(overflow::<S>(
                curve,
                sample,
                parameter(curve, sample),
                quantity,
            ));
        }
    }
    Ok(())
}

/// The curve and sample of output scalar `index` in arrays laid out by `spans`.
fn locate(spans: &[CurveSpan], index: usize) -> (usize, usize) {
    let curve = spans.partition_point(|s| s.offset <= index) - 1;
    let span = spans[curve];
    (curve, (index - span.offset) / span.dimension)
}

/// Where one curve's results sit in [`Evaluated::positions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveSpan {
    /// Index of the first scalar.
    pub offset: usize,
    /// Number of samples.
    pub samples: usize,
    /// Scalars per sample.
    pub dimension: usize,
}

impl CurveSpan {
    /// The scalar range `offset..offset + samples * dimension`.
    #[must_use]
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.samples * self.dimension
    }
}

/// The output layout of every curve of `batch`.
pub(crate) fn spans_of(batch: &CurveBatch) -> Vec<CurveSpan> {
    batch
        .entries()
        .iter()
        .map(|e| CurveSpan {
            offset: e.output_scalar,
            samples: e.samples as usize,
            dimension: e.dimension as usize,
        })
        .collect()
}

/// Positions (and optionally first derivatives) of every sample of a batch,
/// in `S = f64` from the CPU reference or `S = f32` from the GPU: curve
/// after curve, sample after sample, `dimension` scalars per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated<S> {
    spans: Vec<CurveSpan>,
    positions: Vec<S>,
    derivatives: Option<Vec<S>>,
}

impl<S: Copy> Evaluated<S> {
    /// Assembles a result; the arrays must follow the batch's layout.
    pub(crate) fn new(batch: &CurveBatch, positions: Vec<S>, derivatives: Option<Vec<S>>) -> Self {
        debug_assert_eq!(positions.len(), batch.total_scalars());
        Evaluated {
            spans: spans_of(batch),
            positions,
            derivatives,
        }
    }

    /// Assembles a result from its parts; `positions` (and `derivatives`)
    /// must hold exactly the scalars the spans describe.
    pub(crate) fn from_spans(
        spans: Vec<CurveSpan>,
        positions: Vec<S>,
        derivatives: Option<Vec<S>>,
    ) -> Self {
        Evaluated {
            spans,
            positions,
            derivatives,
        }
    }

    /// Number of curves.
    #[must_use]
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// Whether there are no curves.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    /// Layout of curve `i`.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn span(&self, i: usize) -> CurveSpan {
        self.spans[i]
    }

    /// All layouts, curve by curve.
    #[must_use]
    pub fn spans(&self) -> &[CurveSpan] {
        &self.spans
    }

    /// Every position scalar of the batch.
    #[must_use]
    pub fn positions(&self) -> &[S] {
        &self.positions
    }

    /// Every derivative scalar, if requested.
    #[must_use]
    pub fn derivatives(&self) -> Option<&[S]> {
        self.derivatives.as_deref()
    }

    /// The positions of curve `i`: `samples * dimension` scalars.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn curve_positions(&self, i: usize) -> &[S] {
        &self.positions[self.spans[i].range()]
    }

    /// The derivatives of curve `i`, if requested.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn curve_derivatives(&self, i: usize) -> Option<&[S]> {
        let range = self.spans[i].range();
        self.derivatives.as_ref().map(|d| &d[range])
    }

    /// Refuses a result that holds a value the output type cannot
    /// represent (a position or derivative past the largest `S`), naming
    /// the curve and the sample.
    ///
    /// A position can come out infinite when the curve reaches to within
    /// rounding of the largest `S`, although the exact `C(t)` is finite: by
    /// the convex hull property (weights are positive) every coordinate of
    /// `C(t)` lies between the smallest and largest of that coordinate over
    /// the control points, so such a value is replaced by the nearer end of
    /// that range, which is closer to `C(t)` than the computed value was.
    /// Only a value that is NaN, or infinite beyond a range that `S` itself
    /// cannot hold, is refused.
    pub(crate) fn check_finite(mut self, batch: &CurveBatch) -> Result<Self, Error>
    where
        S: OutputScalar,
    {
        clamp_or_refuse_non_finite(
            &self.spans,
            &mut self.positions,
            self.derivatives.as_deref(),
            batch,
        )?;
        Ok(self)
    }

    /// Refuses a result holding a non-finite value, naming the curve and
    /// the sample, with the parameter of sample `j` of curve `i` given by
    /// `parameter(i, j)`.
    pub(crate) fn check_finite_with(
        self,
        parameter: impl Fn(usize, usize) -> f64,
    ) -> Result<Self, Error>
    where
        S: OutputScalar,
    {
        refuse_non_finite(
            &self.spans,
            &self.positions,
            self.derivatives.as_deref(),
            parameter,
        )?;
        Ok(self)
    }

    /// Takes the flat position and derivative arrays.
    #[must_use]
    pub fn into_parts(self) -> (Vec<S>, Option<Vec<S>>) {
        (self.positions, self.derivatives)
    }
}
