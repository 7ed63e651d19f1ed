//! The fast CPU backend: the same batches and the same contract as the
//! GPU kernels, in f32 or f64, on every core, written so that the compiler
//! vectorises it.
//!
//! # How it evaluates
//! Every curve is evaluated in its Bernstein form from a **basis table**:
//! the values `B_{i,n}(t_j)` (and `B'_{i,n}(t_j)` for derivatives) of the
//! curve's parameters, computed in f64 and rounded once to the output type.
//! A uniform sampling shares one table between all curves of the same
//! degree and sample count, so the work per output scalar is `n + 1`
//! multiply-adds over [`LANES`] samples at a time: a small matrix product
//! `table (samples x (n+1)) x points ((n+1) x dimension)` that stays in
//! the first-level cache and is bound by the stores to the output. Loops
//! are specialised for degrees 1 to 7 and dimensions 1 to 4; a general
//! loop takes any degree up to [`crate::curve::MAX_DEGREE`].
//!
//! Rational curves run in homogeneous coordinates (`w_i P_i` and `w_i`),
//! then divide: `R = N / W` and `R' = (N' - R W') / W`.
//!
//! # What it guarantees
//! Every curve is first scaled by powers of two as the GPU kernels scale
//! it ([`crate::gpu::KernelScaling`]), so no intermediate overflows. In
//! f32, the work is the kernels' model of [`crate::gpu::accuracy`] with
//! fewer roundings on every path (the table entry 1 and a little of f64,
//! the product 1, the sum `n`: at most `n + 3 <= 3n + 6`), so
//! [`crate::gpu::accuracy::error_bounds`] holds for it unchanged. In f64,
//! the same count gives [`error_bounds_f64`], which is the reference's own
//! order (`gamma_{3n+6}` in f64 units); both backends of the f64 contract
//! are then within a few units in the last place of `sum |P_i| B_i(t)`.

use rayon::prelude::*;

use crate::batch::CurveBatch;
use crate::curve::{binomial, BezierView, Method, MAX_DEGREE};
use crate::error::{CurveError, Error};
use crate::eval::{EvalOptions, Evaluated, OutputScalar};
use crate::gpu::accuracy::ErrorBounds;
use crate::scale::{binary_exponent, largest_exponent, power_of_two, scale_by_power_of_two};

/// Samples evaluated together: the width of the accumulators the compiler
/// keeps in vector registers.
pub const LANES: usize = 8;

/// Output scalars of one parallel task at least (a megabyte of f32): big
/// enough that scheduling costs nothing, small enough to balance.
const TASK_SCALARS: usize = 1 << 18;

/// A scalar the fast backend computes and writes in: `f32` or `f64`.
pub trait FastScalar:
    OutputScalar
    + Default
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    /// The unit roundoff `u`: `2^-24` or `2^-53`.
    const UNIT_ROUNDOFF: f64;
    /// The smallest normal number.
    const SMALLEST_NORMAL: f64;
    /// The largest ratio of a curve's weights this precision resolves (see
    /// the module docs of [`crate::gpu::accuracy`]): `2^40` in f32 (as on
    /// the GPU), [`crate::cpu::MAX_WEIGHT_RATIO`] in f64.
    const MAX_WEIGHT_RATIO: f64;
    /// The range of the coordinate scaling exponent `a`.
    const EXPONENT_RANGE: (i32, i32);
    /// The largest finite value, as f64.
    const MAX: f64;
    /// The magnitudes of a polynomial curve's largest coordinate for which
    /// it is evaluated unscaled: from `2^-24` (f32; `2^-53` in f64) above
    /// which a product's underflow loses less than the bounds' absolute
    /// term, to `2^100` (`2^1000`) below which no sum can overflow.
    const UNSCALED: (f64, f64);
    /// Dekker's splitting factor `2^ceil(p / 2) + 1` for a `p`-bit
    /// significand: 4097 in f32, 134217729 in f64.
    const SPLIT: f64;
    /// The value, exactly, as f64.
    fn to_f64(self) -> f64;
}

impl FastScalar for f32 {
    const UNIT_ROUNDOFF: f64 = crate::gpu::accuracy::UNIT_ROUNDOFF;
    const SMALLEST_NORMAL: f64 = f32::MIN_POSITIVE as f64;
    const MAX_WEIGHT_RATIO: f64 = crate::gpu::GPU_MAX_WEIGHT_RATIO;
    const EXPONENT_RANGE: (i32, i32) = (-126, 127);
    const MAX: f64 = f32::MAX as f64;
    const UNSCALED: (f64, f64) = (5.960_464_477_539_063e-8, 1.267_650_600_228_229_4e30);
    const SPLIT: f64 = 4097.0;
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl FastScalar for f64 {
    const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;
    const SMALLEST_NORMAL: f64 = f64::MIN_POSITIVE;
    const MAX_WEIGHT_RATIO: f64 = super::MAX_WEIGHT_RATIO;
    const EXPONENT_RANGE: (i32, i32) = (-1021, 1021);
    const MAX: f64 = f64::MAX;
    const UNSCALED: (f64, f64) = (1.110_223_024_625_156_5e-16, 1.071_508_607_186_267_3e301);
    const SPLIT: f64 = 134_217_729.0;
    fn to_f64(self) -> f64 {
        self
    }
}

/// Evaluates every curve of `batch` at its parameters, on every core, in
/// `S = f32` or `S = f64`, into a new [`Evaluated`] with the layout of
/// [`crate::cpu::evaluate`]. The method of `options` does not matter: the
/// basis table serves both, within one bound (module docs).
///
/// ```
/// use gputess::{cpu::fast, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]], None, Sampling::Uniform(3))?;
/// let out = fast::evaluate::<f32>(&batch, &EvalOptions::new().with_derivatives(true))?;
/// assert_eq!(out.positions(), &[0.0, 0.0, 1.0, 1.0, 2.0, 0.0]);
/// // C'(t) = 2 (P1 - P0) (1 - t) + 2 (P2 - P1) t
/// assert_eq!(out.curve_derivatives(0).unwrap(), &[2.0, 4.0, 2.0, 0.0, 2.0, -4.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidCurve`] naming the curve for a coordinate beyond `S`
/// ([`CurveError::OutOfF32Range`]), weights spanning more than
/// [`FastScalar::MAX_WEIGHT_RATIO`], or a result that overflows `S`;
/// [`Error::OutputTooLarge`] and [`Error::TooLarge`] as
/// [`crate::cpu::evaluate`].
pub fn evaluate<S: FastScalar>(
    batch: &CurveBatch,
    options: &EvalOptions,
) -> Result<Evaluated<S>, Error> {
    options.check_output_size::<S>(batch)?;
    let mut positions = zeroed::<S>(batch.total_scalars())?;
    let mut derivatives = options
        .derivatives
        .then(|| zeroed::<S>(batch.total_scalars()))
        .transpose()?;
    let may_overflow = fill(
        batch,
        options.method,
        &mut positions,
        derivatives.as_deref_mut(),
    )?;
    let out = Evaluated::new(batch, positions, derivatives);
    if may_overflow {
        out.check_finite(batch)
    } else {
        Ok(out)
    }
}

/// [`evaluate`] into caller-owned arrays (reused from call to call, the
/// fastest way to run many batches) with `method`: `positions` (and
/// `derivatives` when given) must hold exactly
/// [`CurveBatch::total_scalars`] values, laid out as
/// [`crate::Evaluated::positions`].
///
/// ```
/// use gputess::{cpu::fast, CurveBatch, Method, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0], [4.0]], None, Sampling::Uniform(5))?;
/// let mut out = vec![0.0f64; batch.total_scalars()];
/// fast::evaluate_into(&batch, Method::DeCasteljau, &mut out, None)?;
/// assert_eq!(out, [0.0, 1.0, 2.0, 3.0, 4.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidOption`] for arrays of the wrong length; otherwise as
/// [`evaluate`] (an overflowing result is reported, and the arrays then
/// hold partial results).
pub fn evaluate_into<S: FastScalar>(
    batch: &CurveBatch,
    method: Method,
    positions: &mut [S],
    mut derivatives: Option<&mut [S]>,
) -> Result<(), Error> {
    super::check_output_lengths(batch, positions, derivatives.as_deref())?;
    let may_overflow = fill(batch, method, positions, derivatives.as_deref_mut())?;
    if may_overflow {
        crate::eval::refuse_non_finite(
            &crate::eval::spans_of(batch),
            positions,
            derivatives.as_deref(),
            |i, j| batch.parameter(i, j),
        )?;
    }
    Ok(())
}

/// A zero-filled output array, or [`Error::TooLarge`] where the process
/// cannot get the memory.
///
/// Zeroed memory comes straight from the operating system, untouched, so
/// the evaluation's parallel writes are the first to touch it; an
/// allocation that filled it here would fault every page on one thread.
/// Rust's zeroed allocation aborts on failure instead of returning an
/// error, so an ordinary fallible allocation of the same size probes the
/// address space first (it maps and unmaps without touching a page).
fn zeroed<S: FastScalar>(scalars: usize) -> Result<Vec<S>, Error> {
    drop(super::allocate_output::<S>(scalars)?);
    Ok(vec![S::default(); scalars])
}

/// Checks what the precision `S` limits for curve `i` (a coordinate `S`
/// cannot hold, weights it cannot resolve, the degree), given its largest
/// coordinate magnitude, and says whether a result could overflow `S` and
/// so needs the finiteness scan (the GPU's rule: `8 n r max |P_i|` below
/// half of `S::MAX`).
fn check_limits<S: FastScalar>(
    i: usize,
    curve: &BezierView<'_>,
    largest: f64,
) -> Result<bool, Error> {
    let fail = |problem| Err(Error::curve(i, problem));
    if curve.degree() > MAX_DEGREE {
        return fail(CurveError::DegreeTooHigh {
            degree: curve.degree(),
            max: MAX_DEGREE,
            evaluator: "the fast CPU backend",
        });
    }
    if !S::from_f64(largest).is_finite() {
        let index = curve
            .coords()
            .iter()
            .position(|x| x.abs() == largest)
            .unwrap_or(0);
        return fail(CurveError::OutOfF32Range {
            point: index / curve.dimension(),
            value: curve.coords()[index],
        });
    }
    let mut ratio = 1.0;
    if let Some(weights) = curve.weights() {
        let min = weights.iter().fold(f64::INFINITY, |m, &w| m.min(w));
        let max = weights.iter().fold(0.0f64, |m, &w| m.max(w));
        if max > min * S::MAX_WEIGHT_RATIO {
            let f32_output = S::NAME == "f32";
            return fail(CurveError::WeightRatioTooLarge {
                min,
                max,
                limit: if f32_output {
                    "2^40 (about 1.1e12)"
                } else {
                    "2^960 (about 9.7e288)"
                },
                evaluator: if f32_output {
                    "f32 evaluation (f64 takes up to 2^960)"
                } else {
                    "f64 evaluation"
                },
            });
        }
        ratio = max / min;
    }
    let growth = (8 * curve.degree().max(1)) as f64 * ratio;
    Ok(largest * growth >= S::MAX / 2.0)
}

/// Splits the outputs into tasks of whole curves and evaluates them in
/// parallel; returns whether any result may have overflowed, or the
/// error of the first curve (in batch order) that `S` cannot take.
fn fill<S: FastScalar>(
    batch: &CurveBatch,
    method: Method,
    positions: &mut [S],
    derivatives: Option<&mut [S]>,
) -> Result<bool, Error> {
    let entries = batch.entries();
    // Task boundaries: curve indices where a task starts.
    let mut starts = vec![0];
    let mut since = 0;
    for (i, e) in entries.iter().enumerate() {
        if since >= TASK_SCALARS {
            starts.push(i);
            since = 0;
        }
        since += e.samples as usize * e.dimension as usize;
    }
    starts.push(entries.len());
    let offset = |curve: usize| {
        entries
            .get(curve)
            .map_or(batch.total_scalars(), |e| e.output_scalar)
    };
    let mut tasks = Vec::with_capacity(starts.len());
    let (mut rest_p, mut rest_d) = (positions, derivatives);
    for w in starts.windows(2) {
        let len = offset(w[1]) - offset(w[0]);
        let (p, tail) = rest_p.split_at_mut(len);
        rest_p = tail;
        let d = match rest_d.take() {
            Some(all) => {
                let (d, tail) = all.split_at_mut(len);
                rest_d = Some(tail);
                Some(d)
            }
            None => None,
        };
        tasks.push((w[0]..w[1], p, d));
    }
    let outcomes: Vec<Result<bool, Error>> = tasks
        .into_par_iter()
        .map(|(curves, p, mut d)| {
            let mut worker = Worker::<S>::default();
            let base = offset(curves.start);
            let mut may_overflow = false;
            let mut i = curves.start;
            while i < curves.end {
                let e = &entries[i];
                let start = e.output_scalar - base;
                if method == Method::CompensatedDeCasteljau {
                    let end = offset(i + 1) - base;
                    let d_curve = d.as_deref_mut().map(|d| &mut d[start..end]);
                    may_overflow |=
                        worker.compensated_curve(batch, i, &mut p[start..end], d_curve)?;
                    i += 1;
                } else if e.weight_offset.is_none() && e.param_offset.is_none() {
                    // A run of polynomial curves of one shape, uniformly
                    // sampled: one table, one dispatch, a tight loop.
                    let same = |f: &crate::batch::CurveEntry| {
                        f.weight_offset.is_none()
                            && f.param_offset.is_none()
                            && (f.degree, f.dimension, f.samples)
                                == (e.degree, e.dimension, e.samples)
                    };
                    let run_end = i + entries[i..curves.end]
                        .iter()
                        .take_while(|f| same(f))
                        .count();
                    let end = offset(run_end) - base;
                    let d_run = d.as_deref_mut().map(|d| &mut d[start..end]);
                    may_overflow |=
                        worker.polynomial_run(batch, i..run_end, &mut p[start..end], d_run)?;
                    i = run_end;
                } else {
                    let end = offset(i + 1) - base;
                    let d_curve = d.as_deref_mut().map(|d| &mut d[start..end]);
                    may_overflow |= worker.curve(batch, i, &mut p[start..end], d_curve)?;
                    i += 1;
                }
            }
            Ok(may_overflow)
        })
        .collect();
    let mut may_overflow = false;
    for outcome in outcomes {
        may_overflow |= outcome?;
    }
    Ok(may_overflow)
}

/// One task's reusable state: the current basis table and the curve's
/// scaled control points.
#[derive(Default)]
struct Worker<S> {
    table: BasisTable<S>,
    /// The (weighted) scaled control points, `D` values each.
    coefficients: Vec<S>,
    /// The scaled weights (rational curves only).
    weights: Vec<S>,
}

impl<S: FastScalar> Worker<S> {
    fn curve(
        &mut self,
        batch: &CurveBatch,
        i: usize,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<bool, Error> {
        let curve = batch.curve(i);
        let largest = curve.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let may_overflow = check_limits::<S>(i, &curve, largest)?;
        let (degree, dimension) = (curve.degree(), curve.dimension());
        let with_derivatives = derivatives.is_some();
        match batch.explicit_params(i) {
            Some(params) => self
                .table
                .build(degree, dimension, params, with_derivatives)?,
            None => {
                self.table
                    .build_uniform(degree, dimension, batch.samples(i), with_derivatives)?
            }
        }
        let scale = self.scale(&curve, largest);
        let rational = curve.is_rational();
        macro_rules! by_degree {
            ($d:literal, $w:literal) => {{
                let work = Work {
                    table: &self.table,
                    coefficients: &self.coefficients,
                    weights: rational.then_some(&self.weights[..]),
                    scale: Some(scale),
                };
                match degree + 1 {
                    2 => work.run::<$d, $w, 2>(positions, derivatives),
                    3 => work.run::<$d, $w, 3>(positions, derivatives),
                    4 => work.run::<$d, $w, 4>(positions, derivatives),
                    5 => work.run::<$d, $w, 5>(positions, derivatives),
                    6 => work.run::<$d, $w, 6>(positions, derivatives),
                    7 => work.run::<$d, $w, 7>(positions, derivatives),
                    8 => work.run::<$d, $w, 8>(positions, derivatives),
                    _ => work.run::<$d, $w, 0>(positions, derivatives),
                }
            }};
        }
        match dimension {
            1 => by_degree!(1, 8),
            2 => by_degree!(2, 16),
            3 => by_degree!(3, 24),
            _ => by_degree!(4, 32),
        }
        Ok(may_overflow)
    }

    /// Evaluates `curves`, consecutive polynomial curves of one degree,
    /// dimension and uniform sample count, whose outputs fill `positions`
    /// (and `derivatives`) in order.
    fn polynomial_run(
        &mut self,
        batch: &CurveBatch,
        curves: std::ops::Range<usize>,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<bool, Error> {
        let first = &batch.entries()[curves.start];
        let (degree, dimension) = (first.degree as usize, first.dimension as usize);
        self.table.build_uniform(
            degree,
            dimension,
            first.samples as usize,
            derivatives.is_some(),
        )?;
        macro_rules! by_degree {
            ($d:literal, $w:literal) => {
                match degree + 1 {
                    2 => self.polynomial_curves::<$d, $w, 2>(batch, curves, positions, derivatives),
                    3 => self.polynomial_curves::<$d, $w, 3>(batch, curves, positions, derivatives),
                    4 => self.polynomial_curves::<$d, $w, 4>(batch, curves, positions, derivatives),
                    5 => self.polynomial_curves::<$d, $w, 5>(batch, curves, positions, derivatives),
                    6 => self.polynomial_curves::<$d, $w, 6>(batch, curves, positions, derivatives),
                    7 => self.polynomial_curves::<$d, $w, 7>(batch, curves, positions, derivatives),
                    8 => self.polynomial_curves::<$d, $w, 8>(batch, curves, positions, derivatives),
                    _ => self.polynomial_curves::<$d, $w, 0>(batch, curves, positions, derivatives),
                }
            };
        }
        match dimension {
            1 => by_degree!(1, 8),
            2 => by_degree!(2, 16),
            3 => by_degree!(3, 24),
            _ => by_degree!(4, 32),
        }
    }

    /// The loop of [`Worker::polynomial_run`] for one shape. A curve whose
    /// largest coordinate lies in [`FastScalar::UNSCALED`] is evaluated as
    /// it is: scaling by powers of two changes no rounding where nothing
    /// overflows or leaves the normal range, and in that window the
    /// products cannot overflow and what underflows stays below the
    /// absolute terms of the bounds; any other curve is scaled first.
    fn polynomial_curves<const D: usize, const W: usize, const POINTS: usize>(
        &mut self,
        batch: &CurveBatch,
        curves: std::ops::Range<usize>,
        positions: &mut [S],
        mut derivatives: Option<&mut [S]>,
    ) -> Result<bool, Error> {
        let entries = batch.entries();
        let coords = batch.raw_coords();
        let first = &entries[curves.start];
        let (points, per_curve) = (first.degree as usize + 1, first.samples as usize * D);
        let growth = (8 * first.degree.max(1)) as f64;
        let (low, high) = S::UNSCALED;
        let mut may_overflow = false;
        for (k, i) in curves.enumerate() {
            let offset = entries[i].coord_offset;
            let control = &coords[offset..offset + points * D];
            let largest = control.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let scale = if (low..=high).contains(&largest) {
                self.coefficients.clear();
                self.coefficients
                    .extend(control.iter().map(|&x| S::from_f64(x)));
                None
            } else {
                let curve = batch.curve(i);
                check_limits::<S>(i, &curve, largest)?;
                Some(self.scale(&curve, largest))
            };
            may_overflow |= largest * growth >= S::MAX / 2.0;
            let work = Work {
                table: &self.table,
                coefficients: &self.coefficients,
                weights: None,
                scale,
            };
            let out = &mut positions[k * per_curve..(k + 1) * per_curve];
            let out_d = derivatives
                .as_deref_mut()
                .map(|d| &mut d[k * per_curve..(k + 1) * per_curve]);
            work.run::<D, W, POINTS>(out, out_d);
        }
        Ok(may_overflow)
    }

    /// Evaluates curve `i` by compensated de Casteljau, [`LANES`] samples
    /// at a time, in the operation order of `shaders/eval_compensated.wgsl`
    /// (so that both backends compute the same error terms). The two agree
    /// within the compensated bound, not bit for bit: a shader compiler
    /// may, for one, fuse the error triangle's own sums.
    fn compensated_curve(
        &mut self,
        batch: &CurveBatch,
        i: usize,
        positions: &mut [S],
        mut derivatives: Option<&mut [S]>,
    ) -> Result<bool, Error> {
        let curve = batch.curve(i);
        let largest = curve.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let may_overflow = check_limits::<S>(i, &curve, largest)?;
        let (n, d) = (curve.degree(), curve.dimension());
        let rational = curve.is_rational();
        let h = d + usize::from(rational);
        // Homogeneous control points: w_i P_i (as TwoProduct's value, its
        // error starting the error triangle, so that the products are
        // exact) then w_i; or P_i.
        let (lo, hi) = S::EXPONENT_RANGE;
        let a = if largest > 0.0 {
            binary_exponent(largest).clamp(lo, hi)
        } else {
            0
        };
        let factor = power_of_two(-a);
        let scale = S::from_f64(power_of_two(a));
        let weight_exponent = curve.weights().map_or(0, largest_exponent);
        let mut control = Vec::with_capacity((n + 1) * h);
        let mut control_error = Vec::with_capacity((n + 1) * h);
        for k in 0..=n {
            let weight = curve
                .weights()
                .map(|w| S::from_f64(scale_by_power_of_two(w[k], -weight_exponent)));
            for &x in curve.point(k) {
                let x = S::from_f64(x * factor);
                let (value, error) = match weight {
                    Some(w) => two_product(x, w),
                    None => (x, S::default()),
                };
                control.push(value);
                control_error.push(error);
            }
            if let Some(w) = weight {
                control.push(w);
                control_error.push(S::default());
            }
        }
        let zero = [S::default(); LANES];
        let mut b = vec![zero; (n + 1) * h];
        let mut e = vec![zero; (n + 1) * h];
        let mut slope = vec![zero; h];
        let one = S::from_f64(1.0);
        let degree = S::from_f64(n as f64);
        let samples = batch.samples(i);
        for first in (0..samples).step_by(LANES) {
            let count = LANES.min(samples - first);
            let mut t = zero;
            for (lane, t) in t.iter_mut().enumerate().take(count) {
                *t = S::from_f64(batch.parameter(i, first + lane));
            }
            let (mut s, mut rho) = (zero, zero);
            for lane in 0..LANES {
                (s[lane], rho[lane]) = two_sum(one, S::default() - t[lane]);
            }
            for (slot, &c) in b.iter_mut().zip(&control) {
                *slot = [c; LANES];
            }
            for (slot, &c) in e.iter_mut().zip(&control_error) {
                *slot = [c; LANES];
            }
            slope.fill(zero);
            for level in 1..=n {
                for k in 0..=n - level {
                    if k == 0 && level == n {
                        for c in 0..h {
                            for lane in 0..LANES {
                                slope[c][lane] = degree
                                    * ((b[h + c][lane] + e[h + c][lane])
                                        - (b[c][lane] + e[c][lane]));
                            }
                        }
                    }
                    for c in 0..h {
                        let (here, next) = (k * h + c, (k + 1) * h + c);
                        // Local copies: stores through the arrays would
                        // keep the compiler from vectorising over lanes.
                        let (b_here, b_next) = (b[here], b[next]);
                        let (e_here, e_next) = (e[here], e[next]);
                        let mut b_new = zero;
                        let mut e_new = zero;
                        for lane in 0..LANES {
                            let (p1, e1) = two_product(s[lane], b_here[lane]);
                            let (p2, e2) = two_product(t[lane], b_next[lane]);
                            let (sum, sigma) = two_sum(p1, p2);
                            e_new[lane] = (((e1 + e2) + sigma) + rho[lane] * b_here[lane])
                                + (s[lane] * e_here[lane] + t[lane] * e_next[lane]);
                            b_new[lane] = sum;
                        }
                        b[here] = b_new;
                        e[here] = e_new;
                    }
                }
            }
            for lane in 0..count {
                let at = (first + lane) * d;
                let value = |c: usize| b[c][lane] + e[c][lane];
                if rational {
                    let w = value(d);
                    let w_d = slope[d][lane];
                    for c in 0..d {
                        let r = value(c) / w;
                        positions[at + c] = r * scale;
                        if let Some(out) = derivatives.as_deref_mut() {
                            out[at + c] = (slope[c][lane] - r * w_d) / w * scale;
                        }
                    }
                } else {
                    for c in 0..d {
                        positions[at + c] = value(c) * scale;
                        if let Some(out) = derivatives.as_deref_mut() {
                            out[at + c] = slope[c][lane] * scale;
                        }
                    }
                }
            }
        }
        Ok(may_overflow)
    }

    /// Fills `coefficients` with the curve's control points scaled by
    /// `2^-a` (and `weights` with its weights scaled by `2^-b`, the
    /// coefficients then holding `w_i P_i` formed in `S` from the scaled
    /// values, as the kernels do); returns `2^a`.
    fn scale(&mut self, curve: &BezierView<'_>, largest: f64) -> S {
        let (lo, hi) = S::EXPONENT_RANGE;
        let a = if largest > 0.0 {
            binary_exponent(largest).clamp(lo, hi)
        } else {
            0
        };
        let coordinate_factor = power_of_two(-a);
        let d = curve.dimension();
        self.coefficients.clear();
        self.coefficients.extend(
            curve
                .coords()
                .iter()
                .map(|&x| S::from_f64(x * coordinate_factor)),
        );
        self.weights.clear();
        if let Some(w) = curve.weights() {
            let b = largest_exponent(w);
            self.weights
                .extend(w.iter().map(|&x| S::from_f64(scale_by_power_of_two(x, -b))));
            for (point, &weight) in self.coefficients.chunks_exact_mut(d).zip(&self.weights) {
                for x in point {
                    *x = weight * *x;
                }
            }
        }
        S::from_f64(power_of_two(a))
    }
}

/// The basis values of one degree at one list of parameters, interleaved
/// for dimension `D`: entry `(block, i, k)`, `k < LANES D`, is
/// `B_{i,n}(t_{block LANES + k / D})`, 0 past the last sample; the same
/// for `B'_{i,n}` when derivatives are wanted.
#[derive(Default)]
struct BasisTable<S> {
    /// (degree, dimension, uniform sample count, derivatives) of the table
    /// held; `None` after an explicit list, which is rebuilt every time.
    uniform_key: Option<(usize, usize, usize, bool)>,
    degree: usize,
    samples: usize,
    values: Vec<S>,
    derivatives: Vec<S>,
    /// f64 scratch: rows of basis values and powers.
    row: Vec<f64>,
    row_lower: Vec<f64>,
    powers_t: Vec<f64>,
    powers_s: Vec<f64>,
}

impl<S: FastScalar> BasisTable<S> {
    fn build_uniform(
        &mut self,
        degree: usize,
        dimension: usize,
        samples: usize,
        derivatives: bool,
    ) -> Result<(), Error> {
        let key = (degree, dimension, samples, derivatives);
        if self.uniform_key == Some(key) {
            return Ok(());
        }
        // Forgotten first: a failed fill leaves no valid table.
        self.uniform_key = None;
        self.fill_with(degree, dimension, samples, derivatives, |j| {
            crate::batch::uniform_parameter(j, samples)
        })?;
        self.uniform_key = Some(key);
        Ok(())
    }

    fn build(
        &mut self,
        degree: usize,
        dimension: usize,
        params: &[f64],
        derivatives: bool,
    ) -> Result<(), Error> {
        self.uniform_key = None;
        self.fill_with(degree, dimension, params.len(), derivatives, |j| params[j])
    }

    fn fill_with(
        &mut self,
        degree: usize,
        dimension: usize,
        samples: usize,
        derivatives: bool,
        parameter: impl Fn(usize) -> f64,
    ) -> Result<(), Error> {
        let points = degree + 1;
        let slots = LANES * dimension;
        let len = samples.div_ceil(LANES) * points * slots;
        self.degree = degree;
        self.samples = samples;
        self.values.clear();
        self.derivatives.clear();
        // A curve with millions of samples needs a table as large as its
        // output: an error, not an abort, where the memory is not there.
        let reserve = |table: &mut Vec<S>| {
            table.try_reserve_exact(len).map_err(|_| {
                Error::TooLarge(format!(
                    "a basis table of {samples} samples of degree {degree} ({} bytes) does not fit in memory",
                    len as u128 * std::mem::size_of::<S>() as u128
                ))
            })
        };
        reserve(&mut self.values)?;
        self.values.resize(len, S::default());
        if derivatives {
            reserve(&mut self.derivatives)?;
            self.derivatives.resize(len, S::default());
        }
        for j in 0..samples {
            let t = parameter(j);
            let (block, lane) = (j / LANES, j % LANES);
            let first = |i: usize| (block * points + i) * slots + lane * dimension;
            basis_row(
                degree,
                t,
                &mut self.row,
                &mut self.powers_t,
                &mut self.powers_s,
            );
            for i in 0..points {
                let at = first(i);
                self.values[at..at + dimension].fill(S::from_f64(self.row[i]));
            }
            if derivatives && degree > 0 {
                basis_row(
                    degree - 1,
                    t,
                    &mut self.row_lower,
                    &mut self.powers_t,
                    &mut self.powers_s,
                );
                let n = degree as f64;
                for i in 0..points {
                    let left = if i == 0 { 0.0 } else { self.row_lower[i - 1] };
                    let right = self.row_lower.get(i).copied().unwrap_or(0.0);
                    let at = first(i);
                    self.derivatives[at..at + dimension].fill(S::from_f64(n * (left - right)));
                }
            }
        }
        Ok(())
    }
}

/// `row[i] = C(n, i) t^i (1 - t)^(n - i)` for `i = 0..=n`, in f64 with at
/// most `n + 3` roundings each (powers by repeated products, the binomial
/// rounded once).
fn basis_row(
    n: usize,
    t: f64,
    row: &mut Vec<f64>,
    powers_t: &mut Vec<f64>,
    powers_s: &mut Vec<f64>,
) {
    let s = 1.0 - t;
    powers_t.clear();
    powers_s.clear();
    let (mut pt, mut ps) = (1.0, 1.0);
    for _ in 0..=n {
        powers_t.push(pt);
        powers_s.push(ps);
        pt *= t;
        ps *= s;
    }
    row.clear();
    row.extend((0..=n).map(|i| binomial(n, i) * powers_t[i] * powers_s[n - i]));
}

/// One curve ready to run: its table, replicated coefficients and scale.
struct Work<'a, S> {
    table: &'a BasisTable<S>,
    coefficients: &'a [S],
    weights: Option<&'a [S]>,
    /// `2^a`, or `None` for an unscaled curve.
    scale: Option<S>,
}

/// `acc[k] = sum_i block[i][k] * points[i][k % D]` over one block's `W`
/// interleaved slots (`D` coordinates per point, `W = LANES D`); `POINTS`
/// is the number of control points, 0 for "any" (the general loop).
#[inline(always)]
fn accumulate<S: FastScalar, const D: usize, const W: usize, const POINTS: usize>(
    block: &[S],
    coordinates: &[S],
    points: usize,
) -> [S; W] {
    let points = if POINTS == 0 { points } else { POINTS };
    let mut acc = [S::default(); W];
    for i in 0..points {
        // Plain slices: LLVM vectorises this shape reliably (fixed-size
        // chunk views measured 4x slower here).
        let basis = &block[i * W..i * W + W];
        let point = &coordinates[i * D..i * D + D];
        for k in 0..W {
            acc[k] = acc[k] + basis[k] * point[k % D];
        }
    }
    acc
}

/// The same sum for a rational curve's weights: one value per point,
/// repeated over the `D` slots of every sample.
#[inline(always)]
fn accumulate_weights<S: FastScalar, const D: usize, const W: usize, const POINTS: usize>(
    block: &[S],
    weights: &[S],
    points: usize,
) -> [S; W] {
    let points = if POINTS == 0 { points } else { POINTS };
    let mut acc = [S::default(); W];
    for i in 0..points {
        // Plain slices: LLVM vectorises this shape reliably (fixed-size
        // chunk views measured 4x slower here).
        let basis = &block[i * W..i * W + W];
        let weight = weights[i];
        for k in 0..W {
            acc[k] = acc[k] + basis[k] * weight;
        }
    }
    acc
}

impl<S: FastScalar> Work<'_, S> {
    /// The common case on its own, so that nothing but the sums sits in
    /// the loop: a polynomial curve's positions, full blocks first.
    fn positions<const D: usize, const W: usize, const POINTS: usize>(&self, positions: &mut [S]) {
        let table = self.table;
        let points = table.degree + 1;
        let block_len = points * W;
        let scalars = table.samples * D;
        let full = scalars / W;
        let (head, tail) = positions[..scalars].split_at_mut(full * W);
        for (out, block) in head
            .chunks_exact_mut(W)
            .zip(table.values.chunks_exact(block_len))
        {
            let mut value = accumulate::<S, D, W, POINTS>(block, self.coefficients, points);
            if let Some(scale) = self.scale {
                for x in &mut value {
                    *x = *x * scale;
                }
            }
            out.copy_from_slice(&value);
        }
        if !tail.is_empty() {
            let block = &table.values[full * block_len..(full + 1) * block_len];
            let mut value = accumulate::<S, D, W, POINTS>(block, self.coefficients, points);
            if let Some(scale) = self.scale {
                for x in &mut value {
                    *x = *x * scale;
                }
            }
            tail.copy_from_slice(&value[..tail.len()]);
        }
    }

    /// Evaluates the curve: `D` coordinates per sample, `W = LANES D`
    /// slots per block, `POINTS` control points (0: any).
    fn run<const D: usize, const W: usize, const POINTS: usize>(
        &self,
        positions: &mut [S],
        mut derivatives: Option<&mut [S]>,
    ) {
        let table = self.table;
        let points = table.degree + 1;
        let block_len = points * W;
        if derivatives.is_none() && self.weights.is_none() {
            return self.positions::<D, W, POINTS>(positions);
        }
        for b in 0..table.samples.div_ceil(LANES) {
            let first = b * W;
            let count = W.min(table.samples * D - first);
            let block = &table.values[b * block_len..(b + 1) * block_len];
            let mut value = accumulate::<S, D, W, POINTS>(block, self.coefficients, points);
            let mut slope = derivatives.as_ref().map(|_| {
                let block = &table.derivatives[b * block_len..(b + 1) * block_len];
                accumulate::<S, D, W, POINTS>(block, self.coefficients, points)
            });
            if let Some(weights) = self.weights {
                // R = N / W and R' = (N' - R W') / W, slot by slot (every
                // slot of a sample holds the same W).
                let w = accumulate_weights::<S, D, W, POINTS>(block, weights, points);
                for k in 0..W {
                    value[k] = value[k] / w[k];
                }
                if let Some(slope) = slope.as_mut() {
                    let block = &table.derivatives[b * block_len..(b + 1) * block_len];
                    let w_d = accumulate_weights::<S, D, W, POINTS>(block, weights, points);
                    for k in 0..W {
                        slope[k] = (slope[k] - value[k] * w_d[k]) / w[k];
                    }
                }
            }
            let scale = self.scale;
            let write = |out: &mut [S], mut lanes: [S; W]| {
                if let Some(scale) = scale {
                    for x in &mut lanes {
                        *x = *x * scale;
                    }
                }
                if count == W {
                    out[first..first + W].copy_from_slice(&lanes);
                } else {
                    out[first..first + count].copy_from_slice(&lanes[..count]);
                }
            };
            write(positions, value);
            if let (Some(all), Some(slope)) = (derivatives.as_deref_mut(), slope) {
                write(all, slope);
            }
        }
    }
}

/// The bounds the f64 fast path meets for `curve` at `t`: the formulas of
/// [`crate::gpu::accuracy`] in f64 units (`u = 2^-53`, `lambda = 2^-1022`),
/// for the same scaling.
#[must_use]
pub fn error_bounds_f64(curve: &BezierView<'_>, t: f64) -> ErrorBounds {
    crate::gpu::accuracy::error_bounds_in::<f64>(curve, t)
}

/// TwoSum (Knuth): `a + b = s + e` exactly, in any rounding-to-nearest
/// arithmetic without contraction or reassociation (Rust's).
#[inline(always)]
fn two_sum<S: FastScalar>(a: S, b: S) -> (S, S) {
    let s = a + b;
    let z = s - a;
    (s, (a - (s - z)) + (b - z))
}

/// Dekker's split: `a = high + low`, each with half the significand.
#[inline(always)]
fn split<S: FastScalar>(a: S) -> (S, S) {
    let c = S::from_f64(S::SPLIT) * a;
    let high = c - (c - a);
    (high, a - high)
}

/// TwoProduct without fma (Dekker): `a b = p + e` exactly, barring
/// underflow and overflow.
#[inline(always)]
fn two_product<S: FastScalar>(a: S, b: S) -> (S, S) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, al * bl - (((p - ah * bh) - al * bh) - ah * bl))
}
