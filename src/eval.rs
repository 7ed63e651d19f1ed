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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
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
}

impl EvalOptions {
    /// De Casteljau, positions only.
    #[must_use]
    pub const fn new() -> Self {
        EvalOptions {
            method: Method::DeCasteljau,
            derivatives: false,
            max_output_bytes: None,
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
}

impl OutputScalar for f32 {
    const NAME: &'static str = "f32";
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl OutputScalar for f64 {
    const NAME: &'static str = "f64";
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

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
    pub(crate) fn check_finite(self, batch: &CurveBatch) -> Result<Self, Error>
    where
        S: OutputScalar,
    {
        self.check_finite_with(|curve, sample| batch.parameter(curve, sample))
    }

    /// [`Evaluated::check_finite`] with the parameter of sample `j` of
    /// curve `i` given by `parameter(i, j)`.
    pub(crate) fn check_finite_with(
        self,
        parameter: impl Fn(usize, usize) -> f64,
    ) -> Result<Self, Error>
    where
        S: OutputScalar,
    {
        let arrays = std::iter::once(("position", &self.positions))
            .chain(self.derivatives.as_ref().map(|d| ("derivative", d)));
        for (quantity, values) in arrays {
            if let Some(index) = first_non_finite(values) {
                let curve = self.spans.partition_point(|s| s.offset <= index) - 1;
                let span = self.spans[curve];
                let sample = (index - span.offset) / span.dimension;
                return Err(Error::curve(
                    curve,
                    CurveError::ResultOverflow {
                        sample,
                        t: parameter(curve, sample),
                        quantity,
                        output: S::NAME,
                    },
                ));
            }
        }
        Ok(self)
    }

    /// Takes the flat position and derivative arrays.
    #[must_use]
    pub fn into_parts(self) -> (Vec<S>, Option<Vec<S>>) {
        (self.positions, self.derivatives)
    }
}
