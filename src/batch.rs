//! Ragged batches of curves: many curves of mixed degree, dimension and
//! rationality, each with its own parameters, packed into flat arrays and
//! validated once on the way in.

use crate::curve::{validate, BezierCurve, BezierView, ControlPoint};
use crate::error::{CurveError, Error};

/// Where a curve is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling<'a> {
    /// `n` uniform samples `t_j = j / (n - 1)`, `j = 0..n`; `n = 1` means
    /// the single parameter `t = 0`.
    Uniform(u32),
    /// An explicit list of parameters, each finite and in `[0, 1]`.
    Params(&'a [f64]),
    /// `n` samples equally spaced along the curve: `t_j` with
    /// `s(t_j) = j / (n - 1) * s(1)` for the arc length `s`. The parameters
    /// are solved once, when the curve is pushed, by the f64 reference
    /// ([`crate::curve::arclength::ArcLengthTable`] at its default accuracy),
    /// and both backends then evaluate at them; the GPU solves the same
    /// problem in bulk with [`crate::gpu::Engine::arc_length_params`].
    ArcLength(u32),
}

/// One curve's place in the batch's flat arrays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CurveEntry {
    /// First coordinate in `CurveBatch::coords`.
    pub coord_offset: usize,
    /// First weight in `CurveBatch::weights`, for rational curves.
    pub weight_offset: Option<usize>,
    pub degree: u32,
    pub dimension: u8,
    /// Number of parameters the curve is evaluated at.
    pub samples: u32,
    /// First parameter in `CurveBatch::params`, for explicit sampling.
    pub param_offset: Option<usize>,
    /// First output point of this curve in the whole batch.
    pub output_point: usize,
    /// First output scalar (`output_point` weighted by the dimensions).
    pub output_scalar: usize,
}

/// A curve already validated in place in flat arrays (see
/// [`CurveBatch::from_validated_parts`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FlatCurve {
    pub coord_offset: usize,
    pub dimension: usize,
    pub weight_offset: Option<usize>,
    pub samples: u32,
    pub param_offset: Option<usize>,
}

impl CurveEntry {
    pub fn points(&self) -> usize {
        self.degree as usize + 1
    }
}

/// A validated batch of Bézier curves, each with its sampling.
///
/// The same batch is evaluated by [`crate::cpu::evaluate`] (f64 reference)
/// and by [`crate::gpu::Engine::evaluate`] (f32 kernels); both return an
/// [`crate::Evaluated`] with the same layout: curve after curve, sample
/// after sample, `dimension` scalars per sample.
///
/// ```
/// use gputess::{CurveBatch, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]], None, Sampling::Uniform(16))?;
/// batch.push_points(&[glam::Vec3::ZERO, glam::Vec3::ONE], None, Sampling::Params(&[0.0, 0.5]))?;
/// assert_eq!((batch.len(), batch.total_points(), batch.total_scalars()), (2, 18, 16 * 2 + 2 * 3));
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CurveBatch {
    entries: Vec<CurveEntry>,
    coords: Vec<f64>,
    weights: Vec<f64>,
    params: Vec<f64>,
    total_points: usize,
    total_scalars: usize,
}

impl CurveBatch {
    /// An empty batch.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty batch with room for `curves` curves and `coords` coordinates.
    #[must_use]
    pub fn with_capacity(curves: usize, coords: usize) -> Self {
        CurveBatch {
            entries: Vec::with_capacity(curves),
            coords: Vec::with_capacity(coords),
            ..Self::default()
        }
    }

    /// Reserves room for `curves` more curves and `coords` more coordinates,
    /// so that pushing them allocates nothing.
    ///
    /// # Errors
    /// [`Error::TooLarge`] when the host cannot provide the memory.
    pub fn try_reserve(&mut self, curves: usize, coords: usize) -> Result<(), Error> {
        self.entries
            .try_reserve(curves)
            .and_then(|()| self.coords.try_reserve(coords))
            .map_err(|_| {
                Error::TooLarge(format!(
                    "{curves} curves with {coords} coordinates do not fit in this host's memory"
                ))
            })
    }

    /// Removes every curve, keeping the allocations for the next batch.
    ///
    /// ```
    /// let mut batch = gputess::CurveBatch::new();
    /// batch.push_points(&[[0.0], [1.0]], None, gputess::Sampling::Uniform(4))?;
    /// batch.clear();
    /// assert_eq!((batch.len(), batch.total_scalars()), (0, 0));
    /// # Ok::<(), gputess::Error>(())
    /// ```
    pub fn clear(&mut self) {
        self.entries.clear();
        self.coords.clear();
        self.weights.clear();
        self.params.clear();
        self.total_points = 0;
        self.total_scalars = 0;
    }

    /// Adds a curve; returns its index.
    ///
    /// # Errors
    /// [`Error::InvalidCurve`] naming this curve's index if the sampling is
    /// invalid (the curve itself was validated when it was built).
    pub fn push(&mut self, curve: &BezierCurve, sampling: Sampling<'_>) -> Result<usize, Error> {
        self.push_flat(curve.dimension(), curve.coords(), curve.weights(), sampling)
    }

    /// Adds a curve given as typed points (arrays or glam vectors) and
    /// optional weights; returns its index.
    ///
    /// # Errors
    /// [`Error::InvalidCurve`] naming this curve's index and the problem.
    pub fn push_points<P: ControlPoint>(
        &mut self,
        points: &[P],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<usize, Error> {
        let start = self.coords.len();
        self.coords.extend(
            points
                .iter()
                .flat_map(|p| p.coords().into_iter().take(P::DIMENSION)),
        );
        self.commit(start, P::DIMENSION, weights, sampling)
    }

    /// Adds a curve from a flat coordinate array (`dimension` scalars per
    /// point) and optional weights; returns its index.
    ///
    /// # Errors
    /// [`Error::InvalidCurve`] naming this curve's index and the problem.
    pub fn push_flat(
        &mut self,
        dimension: usize,
        coords: &[f64],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<usize, Error> {
        let start = self.coords.len();
        self.coords.extend_from_slice(coords);
        self.commit(start, dimension, weights, sampling)
    }

    /// Validates the coordinates appended from `start` on and records the
    /// curve, or rolls the append back.
    fn commit(
        &mut self,
        start: usize,
        dimension: usize,
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<usize, Error> {
        let index = self.entries.len();
        let checked = validate(dimension, &self.coords[start..], weights)
            .and_then(|degree| Ok((degree, check_sampling(sampling)?)));
        let (degree, samples) = match checked {
            Ok(ok) => ok,
            Err(problem) => {
                self.coords.truncate(start);
                return Err(Error::curve(index, problem));
            }
        };
        let weight_offset = weights.map(|w| {
            let offset = self.weights.len();
            self.weights.extend_from_slice(w);
            offset
        });
        let param_offset = match sampling {
            Sampling::Uniform(_) => None,
            Sampling::Params(p) => {
                let offset = self.params.len();
                self.params.extend_from_slice(p);
                Some(offset)
            }
            Sampling::ArcLength(n) => {
                let curve = BezierView::new_unchecked(dimension, &self.coords[start..], weights);
                let table = crate::curve::arclength::ArcLengthTable::new(
                    curve,
                    crate::curve::arclength::DEFAULT_ACCURACY,
                );
                let params = match table {
                    Ok(table) => table.equal_length_params(n as usize),
                    // The default accuracy is always valid; uniform
                    // parameters keep this arm total.
                    Err(_) => (0..n as usize)
                        .map(|j| uniform_parameter(j, n as usize))
                        .collect(),
                };
                let offset = self.params.len();
                self.params.extend_from_slice(&params);
                Some(offset)
            }
        };
        self.entries.push(CurveEntry {
            coord_offset: start,
            weight_offset,
            degree: degree as u32,
            dimension: dimension as u8,
            samples,
            param_offset,
            output_point: self.total_points,
            output_scalar: self.total_scalars,
        });
        self.total_points += samples as usize;
        self.total_scalars += samples as usize * dimension;
        Ok(index)
    }

    /// A batch over flat arrays that a reader filled and validated curve by
    /// curve (coordinates, weights and parameters checked as
    /// [`CurveBatch::push_flat`] would), without copying them. Curve `k`'s
    /// coordinates run to the next curve's `coord_offset`.
    pub(crate) fn from_validated_parts(
        coords: Vec<f64>,
        weights: Vec<f64>,
        params: Vec<f64>,
        curves: &[FlatCurve],
    ) -> Self {
        let mut batch = CurveBatch {
            entries: Vec::with_capacity(curves.len()),
            ..Self::default()
        };
        for (k, c) in curves.iter().enumerate() {
            let end = curves.get(k + 1).map_or(coords.len(), |n| n.coord_offset);
            let points = (end - c.coord_offset) / c.dimension;
            batch.entries.push(CurveEntry {
                coord_offset: c.coord_offset,
                weight_offset: c.weight_offset,
                degree: (points - 1) as u32,
                dimension: c.dimension as u8,
                samples: c.samples,
                param_offset: c.param_offset,
                output_point: batch.total_points,
                output_scalar: batch.total_scalars,
            });
            batch.total_points += c.samples as usize;
            batch.total_scalars += c.samples as usize * c.dimension;
        }
        batch.coords = coords;
        batch.weights = weights;
        batch.params = params;
        batch
    }

    /// Number of curves.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the batch has no curves.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Number of output points (samples over all curves).
    #[must_use]
    pub fn total_points(&self) -> usize {
        self.total_points
    }

    /// Number of output scalars (samples times dimension, over all curves).
    #[must_use]
    pub fn total_scalars(&self) -> usize {
        self.total_scalars
    }

    /// Curve `i` as a view for the reference maths.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn curve(&self, i: usize) -> BezierView<'_> {
        let e = &self.entries[i];
        let coords =
            &self.coords[e.coord_offset..e.coord_offset + e.points() * e.dimension as usize];
        let weights = e.weight_offset.map(|w| &self.weights[w..w + e.points()]);
        BezierView::new_unchecked(e.dimension as usize, coords, weights)
    }

    /// Number of samples of curve `i`.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn samples(&self, i: usize) -> usize {
        self.entries[i].samples as usize
    }

    /// The explicit parameters of curve `i`, if it has them.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn explicit_params(&self, i: usize) -> Option<&[f64]> {
        let e = &self.entries[i];
        e.param_offset
            .map(|p| &self.params[p..p + e.samples as usize])
    }

    /// Parameter `j` of curve `i`: `j / (n - 1)` for uniform sampling (0
    /// when `n = 1`), else the given value.
    ///
    /// # Panics
    /// If `i` or `j` is out of range.
    #[must_use]
    pub fn parameter(&self, i: usize, j: usize) -> f64 {
        let e = &self.entries[i];
        assert!(
            j < e.samples as usize,
            "sample {j} of curve {i} out of range"
        );
        match e.param_offset {
            Some(p) => self.params[p + j],
            None => uniform_parameter(j, e.samples as usize),
        }
    }

    pub(crate) fn entries(&self) -> &[CurveEntry] {
        &self.entries
    }

    pub(crate) fn raw_coords(&self) -> &[f64] {
        &self.coords
    }

    pub(crate) fn raw_weights(&self) -> &[f64] {
        &self.weights
    }

    pub(crate) fn raw_params(&self) -> &[f64] {
        &self.params
    }
}

/// `t_j = j / (n - 1)`, exactly 1 at the last sample, 0 when `n = 1`: the
/// parameters of [`Sampling::Uniform`] on the CPU backends.
///
/// ```
/// use gputess::batch::uniform_parameter;
/// assert_eq!([0, 1, 2].map(|j| uniform_parameter(j, 3)), [0.0, 0.5, 1.0]);
/// ```
#[must_use]
pub fn uniform_parameter(j: usize, samples: usize) -> f64 {
    if samples <= 1 {
        0.0
    } else if j + 1 == samples {
        1.0
    } else {
        j as f64 / (samples - 1) as f64
    }
}

fn check_sampling(sampling: Sampling<'_>) -> Result<u32, CurveError> {
    match sampling {
        Sampling::Uniform(0) | Sampling::ArcLength(0) => {
            Err(CurveError::InvalidSampleCount { samples: 0 })
        }
        Sampling::Uniform(n) | Sampling::ArcLength(n) => Ok(n),
        Sampling::Params([]) => Err(CurveError::InvalidSampleCount { samples: 0 }),
        Sampling::Params(params) => {
            if let Some((index, &value)) = params
                .iter()
                .enumerate()
                .find(|(_, t)| !(t.is_finite() && (0.0..=1.0).contains(*t)))
            {
                return Err(CurveError::ParameterOutOfRange { index, value });
            }
            u32::try_from(params.len()).map_err(|_| CurveError::InvalidSampleCount {
                samples: params.len() as i64,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_curve_and_leave_the_batch_unchanged() {
        let mut batch = CurveBatch::new();
        batch
            .push_points(&[[0.0, 0.0], [1.0, 1.0]], None, Sampling::Uniform(4))
            .unwrap();
        let before = batch.clone();
        let bad = [
            (
                batch.push_points(&[[0.0, f64::NAN]], None, Sampling::Uniform(2)),
                CurveError::NonFiniteCoordinate {
                    point: 0,
                    axis: 1,
                    value: f64::NAN,
                },
            ),
            (
                batch.push_points(&[[0.0], [1.0]], Some(&[1.0, 0.0]), Sampling::Uniform(2)),
                CurveError::NonPositiveWeight {
                    point: 1,
                    value: 0.0,
                },
            ),
            (
                batch.push_points(&[[0.0], [1.0]], None, Sampling::Uniform(0)),
                CurveError::InvalidSampleCount { samples: 0 },
            ),
            (
                batch.push_points(&[[0.0], [1.0]], None, Sampling::Params(&[0.5, 1.5])),
                CurveError::ParameterOutOfRange {
                    index: 1,
                    value: 1.5,
                },
            ),
            (
                batch.push_points(&[[0.0], [1.0]], None, Sampling::Params(&[])),
                CurveError::InvalidSampleCount { samples: 0 },
            ),
            (
                batch.push_flat(2, &[], None, Sampling::Uniform(1)),
                CurveError::NoPoints,
            ),
        ];
        for (result, expected) in bad {
            match result {
                Err(Error::InvalidCurve { curve: 1, problem }) => {
                    // NaN != NaN, so compare the messages.
                    assert_eq!(problem.to_string(), expected.to_string());
                }
                other => panic!("expected curve 1 to fail with {expected:?}, got {other:?}"),
            }
        }
        assert_eq!(batch, before);
    }

    #[test]
    fn uniform_parameters_hit_both_ends() {
        assert_eq!(uniform_parameter(0, 1), 0.0);
        assert_eq!(uniform_parameter(0, 7), 0.0);
        assert_eq!(uniform_parameter(6, 7), 1.0);
        assert_eq!(uniform_parameter(3, 7), 0.5);
    }
}
