//! The output of batch evaluation, shared by every backend.

use crate::batch::CurveBatch;
pub use crate::curve::Method;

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
}

impl EvalOptions {
    /// De Casteljau, positions only.
    #[must_use]
    pub const fn new() -> Self {
        EvalOptions {
            method: Method::DeCasteljau,
            derivatives: false,
        }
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

    /// Takes the flat position and derivative arrays.
    #[must_use]
    pub fn into_parts(self) -> (Vec<S>, Option<Vec<S>>) {
        (self.positions, self.derivatives)
    }
}
