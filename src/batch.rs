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

    /// The bytes this batch holds allocated (its arrays' capacities), for
    /// callers that keep batches for reuse and want to bound what they keep.
    #[must_use]
    pub fn allocated_bytes(&self) -> usize {
        self.entries.capacity() * std::mem::size_of::<CurveEntry>()
            + (self.coords.capacity() + self.weights.capacity() + self.params.capacity())
                * std::mem::size_of::<f64>()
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

    /// A batch of `curves` curves of `points` control points each, given
    /// as one flat array (`dimension` scalars per point, curve after
    /// curve), all sampled by `sampling`: the same batch as pushing every
    /// curve with [`CurveBatch::push_flat`], validated on every core, and
    /// with explicit parameters stored once for all curves rather than once
    /// per curve.
    ///
    /// ```
    /// use gputess::{CurveBatch, Sampling};
    /// // Two quadratics in 2D.
    /// let coords = [0.0, 0.0, 1.0, 2.0, 2.0, 0.0, 0.0, 0.0, 1.0, -2.0, 2.0, 0.0];
    /// let batch = CurveBatch::from_uniform(2, 3, 2, &coords, None, Sampling::Uniform(5))?;
    /// assert_eq!((batch.len(), batch.total_scalars()), (2, 2 * 5 * 2));
    /// let bad = [0.0, 0.0, 1.0, 2.0, 2.0, 0.0, 0.0, 0.0, f64::NAN, -2.0, 2.0, 0.0];
    /// let err = CurveBatch::from_uniform(2, 3, 2, &bad, None, Sampling::Uniform(5)).unwrap_err();
    /// assert!(err.to_string().starts_with("curve 1: "));
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidOption`] when `coords` or `weights` do not hold
    /// `curves * points * dimension` and `curves * points` values;
    /// [`Error::InvalidCurve`] naming the first invalid curve, as
    /// [`CurveBatch::push_flat`] would; [`Error::TooLarge`] when the output
    /// size overflows or the memory is not there.
    pub fn from_uniform(
        curves: usize,
        points: usize,
        dimension: usize,
        coords: &[f64],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<CurveBatch, Error> {
        let mut batch = CurveBatch::new();
        batch.set_uniform(curves, points, dimension, coords, weights, sampling)?;
        Ok(batch)
    }

    /// [`CurveBatch::from_uniform`] into this batch, replacing its curves
    /// and reusing its allocations: a caller that builds batch after batch
    /// writes into memory it already has instead of faulting in new pages.
    /// On error the batch is left empty.
    ///
    /// # Errors
    /// As [`CurveBatch::from_uniform`].
    pub fn set_uniform(
        &mut self,
        curves: usize,
        points: usize,
        dimension: usize,
        coords: &[f64],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<(), Error> {
        self.clear();
        let result = self.fill_uniform(curves, points, dimension, coords, weights, sampling);
        if result.is_err() {
            self.clear();
        }
        result
    }

    fn fill_uniform(
        &mut self,
        curves: usize,
        points: usize,
        dimension: usize,
        coords: &[f64],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<(), Error> {
        use rayon::prelude::*;
        let per_curve = points.saturating_mul(dimension);
        let sizes =
            |what: &'static str, found: usize, per: usize, unit: &str| Error::InvalidOption {
                option: what,
                reason: format!(
                    "{found} values for {curves} curves of {points} points: {per} {unit} per curve"
                ),
            };
        if curves.checked_mul(per_curve) != Some(coords.len()) {
            return Err(sizes("points", coords.len(), per_curve, "coordinates"));
        }
        if let Some(w) = weights {
            if curves.checked_mul(points) != Some(w.len()) {
                return Err(sizes("weights", w.len(), points, "weights"));
            }
        }
        if curves == 0 {
            return Ok(());
        }
        if let Sampling::ArcLength(_) = sampling {
            // Each curve gets its own parameters: the general path.
            self.try_reserve(curves, coords.len())?;
            for k in 0..curves {
                self.push_flat(
                    dimension,
                    &coords[k * per_curve..(k + 1) * per_curve],
                    weights.map(|w| &w[k * points..(k + 1) * points]),
                    sampling,
                )?;
            }
            return Ok(());
        }
        let curve_of = |k: usize| {
            (
                &coords[k * per_curve..(k + 1) * per_curve],
                weights.map(|w| &w[k * points..(k + 1) * points]),
            )
        };
        let checked = |k: usize| {
            let (c, w) = curve_of(k);
            validate(dimension, c, w)
        };
        // Curve 0 first: a problem of shape or sampling is every curve's,
        // and is reported for the first.
        let degree = checked(0).map_err(|problem| Error::curve(0, problem))?;
        let samples = check_sampling(sampling).map_err(|problem| Error::curve(0, problem))?;
        if let Some(k) = (1..curves)
            .into_par_iter()
            .position_first(|k| checked(k).is_err())
        {
            let k = k + 1;
            if let Err(problem) = checked(k) {
                return Err(Error::curve(k, problem));
            }
        }
        let per_output = (samples as usize).checked_mul(dimension);
        let total_points = curves.checked_mul(samples as usize);
        let (Some(per_output), Some(total_points)) = (per_output, total_points) else {
            return Err(Error::TooLarge(format!(
                "{curves} curves of {samples} samples overflow this host's address space"
            )));
        };
        let Some(total_scalars) = total_points.checked_mul(dimension) else {
            return Err(Error::TooLarge(format!(
                "{curves} curves of {samples} samples in {dimension}D overflow this host's address space"
            )));
        };
        let memory = |e: std::collections::TryReserveError| {
            Error::TooLarge(format!(
                "{curves} curves do not fit in this host's memory: {e}"
            ))
        };
        let batch = self;
        batch
            .coords
            .try_reserve_exact(coords.len())
            .map_err(memory)?;
        batch.coords.extend_from_slice(coords);
        if let Some(w) = weights {
            batch.weights.try_reserve_exact(w.len()).map_err(memory)?;
            batch.weights.extend_from_slice(w);
        }
        let param_offset = match sampling {
            Sampling::Params(p) => {
                batch.params.extend_from_slice(p);
                Some(0)
            }
            _ => None,
        };
        batch.entries.try_reserve_exact(curves).map_err(memory)?;
        batch
            .entries
            .par_extend((0..curves).into_par_iter().map(|k| CurveEntry {
                coord_offset: k * per_curve,
                weight_offset: weights.map(|_| k * points),
                degree: degree as u32,
                dimension: dimension as u8,
                samples,
                param_offset,
                output_point: k * samples as usize,
                output_scalar: k * per_output,
            }));
        batch.total_points = total_points;
        batch.total_scalars = total_scalars;
        Ok(())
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
                    // The default accuracy is always valid: what fails is
                    // the curve (a speed peak too narrow to integrate).
                    Err(e) => {
                        self.coords.truncate(start);
                        if let Some(offset) = weight_offset {
                            self.weights.truncate(offset);
                        }
                        return Err(e.at_curve(index));
                    }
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
    #[inline]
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
        Sampling::Params([]) => Err(CurveError::EmptyParams),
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
                CurveError::EmptyParams,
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

    /// The batch of pushing every curve of a flat uniform array one by one.
    fn pushed(
        points: usize,
        dimension: usize,
        coords: &[f64],
        weights: Option<&[f64]>,
        sampling: Sampling<'_>,
    ) -> Result<CurveBatch, Error> {
        let mut batch = CurveBatch::new();
        let per_curve = points * dimension;
        for k in 0..coords.len() / per_curve.max(1) {
            batch.push_flat(
                dimension,
                &coords[k * per_curve..(k + 1) * per_curve],
                weights.map(|w| &w[k * points..(k + 1) * points]),
                sampling,
            )?;
        }
        Ok(batch)
    }

    #[test]
    fn from_uniform_is_the_batch_of_pushing_every_curve() {
        let (curves, points, dimension) = (1000, 4, 3);
        let coords: Vec<f64> = (0..curves * points * dimension)
            .map(|k| (k as f64 * 0.37).sin())
            .collect();
        let weights: Vec<f64> = (0..curves * points).map(|k| 1.0 + (k % 5) as f64).collect();
        for w in [None, Some(&weights[..])] {
            for sampling in [Sampling::Uniform(7), Sampling::ArcLength(5)] {
                let fast =
                    CurveBatch::from_uniform(curves, points, dimension, &coords, w, sampling)
                        .unwrap();
                assert_eq!(
                    fast,
                    pushed(points, dimension, &coords, w, sampling).unwrap()
                );
            }
            // Shared parameters are stored once; every curve reads them.
            let params = [0.0, 0.25, 1.0];
            let fast = CurveBatch::from_uniform(
                curves,
                points,
                dimension,
                &coords,
                w,
                Sampling::Params(&params),
            )
            .unwrap();
            let slow = pushed(points, dimension, &coords, w, Sampling::Params(&params)).unwrap();
            assert_eq!(fast.params.len(), 3);
            assert_eq!(
                (fast.len(), fast.total_scalars()),
                (slow.len(), slow.total_scalars())
            );
            for i in 0..curves {
                assert_eq!(fast.explicit_params(i), slow.explicit_params(i));
                assert_eq!(fast.curve(i).coords(), slow.curve(i).coords());
                assert_eq!(fast.curve(i).weights(), slow.curve(i).weights());
            }
        }
    }

    #[test]
    fn from_uniform_names_the_first_bad_curve_as_pushing_would() {
        let (curves, points, dimension) = (5000, 3, 2);
        let coords = vec![0.5; curves * points * dimension];
        let weights = vec![1.0; curves * points];
        let mut cases: Vec<(Vec<f64>, Vec<f64>, Sampling<'static>)> = Vec::new();
        let mut nan = coords.clone();
        nan[4321 * points * dimension + 3] = f64::NAN;
        nan[4400 * points * dimension] = f64::INFINITY;
        cases.push((nan, weights.clone(), Sampling::Uniform(4)));
        let mut negative = weights.clone();
        negative[2999 * points + 1] = -1.0;
        cases.push((coords.clone(), negative, Sampling::Uniform(4)));
        cases.push((coords.clone(), weights.clone(), Sampling::Uniform(0)));
        cases.push((
            coords.clone(),
            weights.clone(),
            Sampling::Params(&[0.5, 2.0]),
        ));
        for (c, w, sampling) in cases {
            let fast = CurveBatch::from_uniform(curves, points, dimension, &c, Some(&w), sampling);
            let slow = pushed(points, dimension, &c, Some(&w), sampling);
            assert_eq!(fast.unwrap_err().to_string(), slow.unwrap_err().to_string());
        }
        // Shapes: no points, a dimension out of range, sizes that disagree.
        let none = CurveBatch::from_uniform(3, 0, 2, &[], None, Sampling::Uniform(2));
        assert!(matches!(
            none,
            Err(Error::InvalidCurve {
                curve: 0,
                problem: CurveError::NoPoints
            })
        ));
        let wide = CurveBatch::from_uniform(1, 1, 5, &[0.0; 5], None, Sampling::Uniform(2));
        assert!(matches!(wide, Err(Error::InvalidCurve { curve: 0, .. })));
        let short = CurveBatch::from_uniform(2, 2, 2, &[0.0; 7], None, Sampling::Uniform(2));
        assert!(matches!(
            short,
            Err(Error::InvalidOption {
                option: "points",
                ..
            })
        ));
        let light =
            CurveBatch::from_uniform(2, 2, 2, &[0.0; 8], Some(&[1.0; 3]), Sampling::Uniform(2));
        assert!(matches!(
            light,
            Err(Error::InvalidOption {
                option: "weights",
                ..
            })
        ));
        assert!(
            CurveBatch::from_uniform(0, 4, 2, &[], None, Sampling::Uniform(2))
                .unwrap()
                .is_empty()
        );
    }
}
