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
//! The loops are compiled twice, for the target's baseline and for AVX2
//! with FMA, and the processor picks at run time ([`InstructionSet`]).
//! Plain evaluation runs the same operations in the same order in both,
//! in vectors twice as wide, so the bits are the same; compensated de
//! Casteljau's TwoProduct becomes one fma instead of Dekker's splitting,
//! which gives the same exact error term unless that term underflows.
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
    /// `self a + b` rounded once (an instruction only where fma is
    /// enabled; a library call elsewhere).
    fn mul_add(self, a: Self, b: Self) -> Self;
}

impl FastScalar for f32 {
    const UNIT_ROUNDOFF: f64 = crate::gpu::accuracy::UNIT_ROUNDOFF;
    const SMALLEST_NORMAL: f64 = f32::MIN_POSITIVE as f64;
    const MAX_WEIGHT_RATIO: f64 = crate::gpu::GPU_MAX_WEIGHT_RATIO;
    const EXPONENT_RANGE: (i32, i32) = (-126, 127);
    const MAX: f64 = f32::MAX as f64;
    const UNSCALED: (f64, f64) = (5.960_464_477_539_063e-8, 1.267_650_600_228_229_4e30);
    const SPLIT: f64 = 4097.0;
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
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
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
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
/// A large zeroed allocation (past glibc's mmap threshold, 32 MiB at
/// most) comes straight from the operating system, untouched, so the
/// advice for huge pages comes before any fault and the evaluation's
/// parallel writes are the first to touch it; an allocation that filled
/// it here would fault every page on one thread. (A smaller one may be
/// cleared by the allocator first; it is small.) Rust's zeroed allocation
/// aborts on failure instead of returning an error, so an ordinary
/// fallible allocation of the same size probes the address space first
/// (it maps and unmaps without touching a page).
fn zeroed<S: FastScalar>(scalars: usize) -> Result<Vec<S>, Error> {
    drop(super::reserve_output::<S>(scalars)?);
    let values = vec![S::default(); scalars];
    super::advise_huge_pages(&values);
    Ok(values)
}

/// Checks what the precision `S` limits for curve `i` (a coordinate `S`
/// cannot hold, weights it cannot resolve, the degree), given its largest
/// coordinate magnitude, and says whether a result could overflow `S` and
/// so needs the finiteness scan (the GPU's rule: `8 n r max |P_i|` below
/// half of `S::MAX`).
#[inline(always)]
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

/// Where curve `curve`'s output starts (the total past the last curve).
fn output_offset(batch: &CurveBatch, curve: usize) -> usize {
    batch
        .entries()
        .get(curve)
        .map_or(batch.total_scalars(), |e| e.output_scalar)
}

/// One task: a range of curves, or a range of the samples of one curve.
type TaskPlan = (std::ops::Range<usize>, Option<std::ops::Range<usize>>);

/// The tasks of [`fill_in`], in output order: runs of whole curves of at
/// least [`TASK_SCALARS`] output scalars, and the ranges of samples a
/// curve longer than two such tasks is cut into.
fn plan_tasks(batch: &CurveBatch) -> Vec<TaskPlan> {
    let entries = batch.entries();
    // Task boundaries: curve indices where a task starts, each the first
    // curve at least `TASK_SCALARS` output scalars past the last start
    // (found by bisection: a serial pass over a million curves' entries
    // cost more than the parallel evaluation of some of them).
    let mut starts = vec![0];
    if let Some(first) = entries.first() {
        let mut target = first.output_scalar + TASK_SCALARS;
        loop {
            let last = starts[starts.len() - 1];
            let next = last + 1 + entries[last + 1..].partition_point(|e| e.output_scalar < target);
            if next >= entries.len() {
                break;
            }
            starts.push(next);
            target = entries[next].output_scalar + TASK_SCALARS;
        }
    }
    starts.push(entries.len());
    let offset = |curve: usize| output_offset(batch, curve);
    // A curve with more than two tasks' output gets tasks of its own, each
    // a range of its samples, so that it runs on every core and its basis
    // table stays the size of one task's. Only the last curve of a task
    // can be that long (a curve that long ends past the next target).
    let long = |curve: usize| offset(curve + 1) - offset(curve) > 2 * TASK_SCALARS;
    let mut pieces: Vec<TaskPlan> = Vec::new();
    for w in starts.windows(2) {
        let (first, end) = (w[0], w[1]);
        if end == first {
            continue;
        }
        if !long(end - 1) {
            pieces.push((first..end, None));
            continue;
        }
        if end - 1 > first {
            pieces.push((first..end - 1, None));
        }
        let curve = end - 1;
        let samples = batch.samples(curve);
        let per_piece = piece_samples(&entries[curve]);
        for start in (0..samples).step_by(per_piece) {
            pieces.push((curve..end, Some(start..samples.min(start + per_piece))));
        }
    }
    pieces
}

/// Samples of a piece of a curve cut into ranges: as many as make a basis
/// table (`n + 1` values per output scalar) of about one task's output
/// scalars, in whole blocks.
fn piece_samples(e: &crate::batch::CurveEntry) -> usize {
    let per_sample = e.dimension as usize * (e.degree as usize + 1);
    (TASK_SCALARS / per_sample)
        .next_multiple_of(LANES)
        .max(LANES)
}

/// Where a curve's basis table (`n + 1` values per output scalar, and as
/// many again for derivatives) would exceed two tasks' output scalars:
/// the samples of a piece ([`piece_samples`]) to evaluate it in.
fn large_table_piece(e: &crate::batch::CurveEntry) -> Option<usize> {
    let table = e.samples as usize * e.dimension as usize * (e.degree as usize + 1);
    (table > 2 * TASK_SCALARS).then(|| piece_samples(e))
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
    fill_in(
        InstructionSet::detected(),
        batch,
        method,
        positions,
        derivatives,
    )
}

/// [`fill`] with the loops compiled for `isa` (where the processor has
/// it; the baseline elsewhere).
fn fill_in<S: FastScalar>(
    isa: InstructionSet,
    batch: &CurveBatch,
    method: Method,
    positions: &mut [S],
    derivatives: Option<&mut [S]>,
) -> Result<bool, Error> {
    let entries = batch.entries();
    let offset = |curve: usize| output_offset(batch, curve);
    let pieces = plan_tasks(batch);
    let mut tasks = Vec::with_capacity(pieces.len());
    let (mut rest_p, mut rest_d) = (positions, derivatives);
    for (curves, samples) in pieces {
        let len = match &samples {
            Some(range) => range.len() * entries[curves.start].dimension as usize,
            None => offset(curves.end) - offset(curves.start),
        };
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
        tasks.push((curves, samples, p, d));
    }
    let outcomes: Vec<Result<bool, Error>> = tasks
        .into_par_iter()
        .map(|(curves, samples, p, d)| match samples {
            Some(samples) => evaluate_piece_in(isa, batch, method, curves.start, samples, p, d),
            None => evaluate_task_in(isa, batch, method, curves, p, d),
        })
        .collect();
    let mut may_overflow = false;
    for outcome in outcomes {
        may_overflow |= outcome?;
    }
    Ok(may_overflow)
}

/// The instruction set the evaluation loops run in.
///
/// The loops are compiled twice: once for the target's baseline and once
/// for AVX2 with fused multiply-add, chosen at run time from what the
/// processor reports. The wider set runs 8 f32 lanes per instruction
/// instead of 4, with the same operations in the same order (Rust never
/// fuses `a * b + c` on its own), so plain evaluation gives identical
/// bits. Compensated de Casteljau forms its TwoProduct error
/// `a b - fl(a b)` with one exact fma instead of Dekker's splitting: the
/// same value, so the same bits, except where that error underflows
/// (a curve with coordinates below about `2^-100` of its largest, in f32),
/// where both stay within the compensated bound.
///
/// ```
/// use gputess::cpu::fast::InstructionSet;
/// let isa = InstructionSet::detected();
/// assert!(matches!(isa, InstructionSet::Baseline | InstructionSet::Avx2Fma));
/// println!("fast CPU loops: {}", isa.name());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InstructionSet {
    /// The compilation target's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2 and FMA (x86-64 processors since about 2013).
    Avx2Fma,
}

impl InstructionSet {
    /// The widest set this processor runs.
    #[must_use]
    pub fn detected() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Self::Avx2Fma;
        }
        Self::Baseline
    }

    /// A short name for reports: `baseline` or `avx2+fma`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Baseline => "baseline",
            Self::Avx2Fma => "avx2+fma",
        }
    }
}

/// `$body` with the constants `$d` (the dimension, 1 to 4, 4 for more),
/// `$w` (`LANES $d`) and `$points` (the number of control points, 2 to 8,
/// or 0 for the general loop) of the loop specialised for a curve of
/// `$dimension` coordinates and `$count` control points.
macro_rules! with_shape {
    ($dimension:expr, $count:expr, $d:ident, $w:ident, $points:ident => $body:expr) => {
        match $dimension {
            1 => with_shape!(@points $count, 1, 8, $d, $w, $points => $body),
            2 => with_shape!(@points $count, 2, 16, $d, $w, $points => $body),
            3 => with_shape!(@points $count, 3, 24, $d, $w, $points => $body),
            _ => with_shape!(@points $count, 4, 32, $d, $w, $points => $body),
        }
    };
    (@points $count:expr, $dv:literal, $wv:literal, $d:ident, $w:ident, $points:ident => $body:expr) => {{
        const $d: usize = $dv;
        const $w: usize = $wv;
        match $count {
            2 => with_shape!(@run 2, $points => $body),
            3 => with_shape!(@run 3, $points => $body),
            4 => with_shape!(@run 4, $points => $body),
            5 => with_shape!(@run 5, $points => $body),
            6 => with_shape!(@run 6, $points => $body),
            7 => with_shape!(@run 7, $points => $body),
            8 => with_shape!(@run 8, $points => $body),
            _ => with_shape!(@run 0, $points => $body),
        }
    }};
    (@run $pv:literal, $points:ident => $body:expr) => {{
        const $points: usize = $pv;
        $body
    }};
}

/// A unit of the loops compiled for each [`InstructionSet`]: a run of
/// curves of one shape, or one curve. `FUSED`: fma is an instruction.
/// Implementations are `#[inline(always)]` down to the innermost loop, so
/// that [`run_avx2_fma`] compiles all of it for its features. The units
/// are small on purpose: one function holding every shape would take
/// minutes to compile.
trait Kernel {
    type Output;
    fn run<const FUSED: bool>(self) -> Self::Output;
}

/// Runs `kernel` with the loops of `isa` where the processor has it, else
/// with the baseline loops.
#[inline(always)]
fn run_in<K: Kernel>(isa: InstructionSet, kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    if isa == InstructionSet::Avx2Fma && InstructionSet::detected() == InstructionSet::Avx2Fma {
        // SAFETY: the processor reports AVX2 and FMA (a cached check,
        // repeated here so that no caller's `isa` can make this unsound).
        #[allow(unsafe_code)]
        return unsafe { run_avx2_fma(kernel) };
    }
    let _ = isa;
    kernel.run::<false>()
}

/// [`Kernel::run`] compiled for AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2_fma<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<true>()
}

/// [`Worker::uniform_curves`] as a [`Kernel`].
struct UniformCurves<'a, 'b, S, const D: usize, const W: usize, const POINTS: usize> {
    worker: &'a mut Worker<S>,
    batch: &'a CurveBatch,
    curves: std::ops::Range<usize>,
    positions: &'b mut [S],
    derivatives: Option<&'b mut [S]>,
}

impl<S: FastScalar, const D: usize, const W: usize, const POINTS: usize> Kernel
    for UniformCurves<'_, '_, S, D, W, POINTS>
{
    type Output = Result<(bool, usize), Error>;
    #[inline(always)]
    fn run<const FUSED: bool>(self) -> Self::Output {
        self.worker.uniform_curves::<D, W, POINTS>(
            self.batch,
            self.curves,
            self.positions,
            self.derivatives,
        )
    }
}

/// [`Worker::compensated_curve`] as a [`Kernel`].
struct CompensatedCurve<'a, 'b, S> {
    worker: &'a mut Worker<S>,
    batch: &'a CurveBatch,
    curve: usize,
    /// The samples of the curve to evaluate.
    samples: std::ops::Range<usize>,
    positions: &'b mut [S],
    derivatives: Option<&'b mut [S]>,
}

impl<S: FastScalar> Kernel for CompensatedCurve<'_, '_, S> {
    type Output = Result<bool, Error>;
    #[inline(always)]
    fn run<const FUSED: bool>(self) -> Self::Output {
        self.worker.compensated_curve::<FUSED>(
            self.batch,
            self.curve,
            self.samples,
            self.positions,
            self.derivatives,
        )
    }
}

/// One task of [`fill_in`]: `curves`, whose outputs fill `p` (and `d`)
/// in order; runs of uniformly sampled curves of one shape (polynomial
/// or rational) together, compensated and explicit-parameter curves one
/// by one.
fn evaluate_task_in<S: FastScalar>(
    isa: InstructionSet,
    batch: &CurveBatch,
    method: Method,
    curves: std::ops::Range<usize>,
    p: &mut [S],
    mut d: Option<&mut [S]>,
) -> Result<bool, Error> {
    let entries = batch.entries();
    let offset = |curve: usize| output_offset(batch, curve);
    let mut worker = Worker::<S>::new(isa);
    let base = offset(curves.start);
    let mut may_overflow = false;
    let mut i = curves.start;
    while i < curves.end {
        let e = &entries[i];
        let start = e.output_scalar - base;
        if method == Method::CompensatedDeCasteljau {
            let end = offset(i + 1) - base;
            let d_curve = d.as_deref_mut().map(|d| &mut d[start..end]);
            may_overflow |= run_in(
                isa,
                CompensatedCurve {
                    worker: &mut worker,
                    batch,
                    curve: i,
                    samples: 0..batch.samples(i),
                    positions: &mut p[start..end],
                    derivatives: d_curve,
                },
            )?;
            i += 1;
        } else if let Some(per_piece) = large_table_piece(e) {
            // A curve whose basis table would be much larger than its
            // output: evaluated a range of samples at a time, each with a
            // table of just those.
            let (samples, d_count) = (batch.samples(i), e.dimension as usize);
            for first in (0..samples).step_by(per_piece) {
                let range = first..samples.min(first + per_piece);
                let at = start + first * d_count..start + range.end * d_count;
                let d_piece = d.as_deref_mut().map(|d| &mut d[at.clone()]);
                may_overflow |= worker.curve_range(batch, i, range, &mut p[at], d_piece)?;
            }
            i += 1;
        } else if e.param_offset.is_none() {
            // A run of curves of one shape, uniformly sampled: one table,
            // one dispatch, a tight loop, which ends the run where the shape
            // changes (or at the task's end).
            let d_rest = d.as_deref_mut().map(|d| &mut d[start..]);
            let (overflow, run_end) =
                worker.uniform_run(batch, i..curves.end, &mut p[start..], d_rest)?;
            may_overflow |= overflow;
            i = run_end;
        } else {
            let end = offset(i + 1) - base;
            let d_curve = d.as_deref_mut().map(|d| &mut d[start..end]);
            let samples = 0..batch.samples(i);
            may_overflow |= worker.curve_range(batch, i, samples, &mut p[start..end], d_curve)?;
            i += 1;
        }
    }
    Ok(may_overflow)
}

/// One task of [`fill_in`] that is a range of one long curve's samples,
/// whose outputs fill `p` (and `d`).
fn evaluate_piece_in<S: FastScalar>(
    isa: InstructionSet,
    batch: &CurveBatch,
    method: Method,
    curve: usize,
    samples: std::ops::Range<usize>,
    p: &mut [S],
    d: Option<&mut [S]>,
) -> Result<bool, Error> {
    let mut worker = Worker::<S>::new(isa);
    if method == Method::CompensatedDeCasteljau {
        let kernel = CompensatedCurve {
            worker: &mut worker,
            batch,
            curve,
            samples,
            positions: p,
            derivatives: d,
        };
        run_in(isa, kernel)
    } else {
        worker.curve_range(batch, curve, samples, p, d)
    }
}

/// One task's reusable state: the current basis table and the curve's
/// scaled control points.
struct Worker<S> {
    /// The instruction set of the loops.
    isa: InstructionSet,
    table: BasisTable<S>,
    /// The (weighted) scaled control points, `D` values each.
    coefficients: Vec<S>,
    /// The scaled weights (rational curves only).
    weights: Vec<S>,
}

impl<S: FastScalar> Worker<S> {
    fn new(isa: InstructionSet) -> Self {
        Self {
            isa,
            table: BasisTable::default(),
            coefficients: Vec::new(),
            weights: Vec::new(),
        }
    }

    /// Evaluates samples `samples` of curve `i` (the whole curve, or a
    /// range of a long one) into `positions` (and `derivatives`), with a
    /// table of just those parameters: its explicit ones, or uniform ones.
    fn curve_range(
        &mut self,
        batch: &CurveBatch,
        i: usize,
        samples: std::ops::Range<usize>,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<bool, Error> {
        let e = &batch.entries()[i];
        let (degree, dimension) = (e.degree as usize, e.dimension as usize);
        let with_derivatives = derivatives.is_some();
        match batch.explicit_params(i) {
            Some(params) => {
                // The curve's own limits first, so that a curve the
                // precision cannot take is named as such before its table
                // is built.
                let curve = batch.curve(i);
                let largest = curve.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
                check_limits::<S>(i, &curve, largest)?;
                let params = params.get(samples).unwrap_or(&[]);
                self.table
                    .build(degree, dimension, params, with_derivatives)?;
            }
            None => self.table.build_uniform_range(
                degree,
                dimension,
                e.samples as usize,
                samples,
                with_derivatives,
            )?,
        }
        Ok(self
            .curves_with_table(batch, i..i + 1, positions, derivatives)?
            .0)
    }

    /// Evaluates the run of curves that starts `curves` and shares the
    /// first one's degree, dimension and uniform sample count (polynomial
    /// or rational), whose outputs fill `positions` (and `derivatives`)
    /// in order; returns whether a result may have overflowed, and where
    /// the run ended.
    fn uniform_run(
        &mut self,
        batch: &CurveBatch,
        curves: std::ops::Range<usize>,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<(bool, usize), Error> {
        let first = &batch.entries()[curves.start];
        self.table.build_uniform(
            first.degree as usize,
            first.dimension as usize,
            first.samples as usize,
            derivatives.is_some(),
        )?;
        self.curves_with_table(batch, curves, positions, derivatives)
    }

    /// [`Worker::uniform_run`] with the table held (which is the first
    /// curve's), in the loop specialised for the first curve's shape.
    fn curves_with_table(
        &mut self,
        batch: &CurveBatch,
        curves: std::ops::Range<usize>,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<(bool, usize), Error> {
        let first = &batch.entries()[curves.start];
        let (degree, dimension) = (first.degree as usize, first.dimension as usize);
        with_shape!(dimension, degree + 1, D, W, POINTS => run_in(
            self.isa,
            UniformCurves::<S, D, W, POINTS> {
                worker: self,
                batch,
                curves,
                positions,
                derivatives,
            },
        ))
    }

    /// The loop of [`Worker::curves_with_table`] for one shape. A polynomial
    /// curve whose largest coordinate lies in [`FastScalar::UNSCALED`] is
    /// evaluated as it is: scaling by powers of two changes no rounding
    /// where nothing overflows or leaves the normal range, and in that
    /// window the products cannot overflow and what underflows stays below
    /// the absolute terms of the bounds; any other curve (a rational one
    /// always) is scaled first.
    #[inline(always)]
    fn uniform_curves<const D: usize, const W: usize, const POINTS: usize>(
        &mut self,
        batch: &CurveBatch,
        curves: std::ops::Range<usize>,
        positions: &mut [S],
        mut derivatives: Option<&mut [S]>,
    ) -> Result<(bool, usize), Error> {
        let entries = batch.entries();
        let coords = batch.raw_coords();
        let first = &entries[curves.start];
        let shape = (first.degree, first.dimension, first.samples);
        // The table's samples: the curve's, or the range of them a task
        // of one long curve evaluates.
        let (points, per_curve) = (first.degree as usize + 1, self.table.samples * D);
        let growth = (8 * first.degree.max(1)) as f64;
        let (low, high) = S::UNSCALED;
        let mut may_overflow = false;
        for (k, i) in curves.clone().enumerate() {
            let entry = &entries[i];
            if k > 0
                && (entry.param_offset.is_some()
                    || (entry.degree, entry.dimension, entry.samples) != shape)
            {
                return Ok((may_overflow, i));
            }
            let offset = entry.coord_offset;
            let control = &coords[offset..offset + points * D];
            // The batch holds finite coordinates only, so a plain
            // comparison (no NaN handling) finds the largest.
            let largest = control
                .iter()
                .fold(0.0f64, |m, x| if x.abs() > m { x.abs() } else { m });
            let rational = entry.weight_offset.is_some();
            let scale = if !rational && (low..=high).contains(&largest) {
                self.coefficients.clear();
                self.coefficients
                    .extend(control.iter().map(|&x| S::from_f64(x)));
                may_overflow |= largest * growth >= S::MAX / 2.0;
                None
            } else if let (Some(w), true) = (entry.weight_offset, POINTS > 0) {
                let weights = &batch.raw_weights()[w..w + POINTS];
                match self.scale_fixed::<D, POINTS>(control, weights, largest) {
                    Some((scale, overflow)) => {
                        may_overflow |= overflow;
                        scale
                    }
                    // Outside what S takes: the general path names the
                    // problem.
                    None => {
                        let curve = batch.curve(i);
                        may_overflow |= check_limits::<S>(i, &curve, largest)?;
                        Some(self.scale(&curve, largest))
                    }
                }
            } else {
                let curve = batch.curve(i);
                may_overflow |= check_limits::<S>(i, &curve, largest)?;
                Some(self.scale(&curve, largest))
            };
            let work = Work {
                table: &self.table,
                coefficients: &self.coefficients,
                weights: rational.then_some(&self.weights[..]),
                scale,
            };
            let out = &mut positions[k * per_curve..(k + 1) * per_curve];
            let out_d = derivatives
                .as_deref_mut()
                .map(|d| &mut d[k * per_curve..(k + 1) * per_curve]);
            work.run::<D, W, POINTS>(out, out_d);
        }
        Ok((may_overflow, curves.end))
    }

    /// Evaluates curve `i` by compensated de Casteljau, [`LANES`] samples
    /// at a time, in the operation order of `shaders/eval_compensated.wgsl`
    /// (so that both backends compute the same error terms). The two agree
    /// within the compensated bound, not bit for bit: a shader compiler
    /// may, for one, fuse the error triangle's own sums.
    #[inline(always)]
    fn compensated_curve<const FUSED: bool>(
        &mut self,
        batch: &CurveBatch,
        i: usize,
        samples: std::ops::Range<usize>,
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
                    Some(w) => two_product::<S, FUSED>(x, w),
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
        for first in samples.clone().step_by(LANES) {
            let count = LANES.min(samples.end - first);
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
                            let (p1, e1) = two_product::<S, FUSED>(s[lane], b_here[lane]);
                            let (p2, e2) = two_product::<S, FUSED>(t[lane], b_next[lane]);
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
                let at = (first - samples.start + lane) * d;
                // b + e, with b's sign where the error is zero (adding
                // +0 would turn a -0 point into +0), as the kernel does.
                let value = |c: usize| {
                    let (b, e) = (b[c][lane], e[c][lane]);
                    if e.to_f64() == 0.0 {
                        b
                    } else {
                        b + e
                    }
                };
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

    /// [`check_limits`] and [`Worker::scale`] for a rational curve of
    /// `POINTS` control points in `D` dimensions, its lengths known to the
    /// compiler: the same checks, values and roundings with the loops
    /// unrolled (the general set-up took 40% of the rational loop's time),
    /// and no final scaling where it is by 1. Returns the scale and
    /// whether a result may overflow, or `None` where a limit is broken,
    /// for the general path to report.
    #[inline(always)]
    fn scale_fixed<const D: usize, const POINTS: usize>(
        &mut self,
        control: &[f64],
        weights: &[f64],
        largest: f64,
    ) -> Option<(Option<S>, bool)> {
        let (control, weights) = (&control[..POINTS * D], &weights[..POINTS]);
        // Weights are positive (the batch refuses others), so the largest
        // is also the largest magnitude.
        let (min, max) = weights
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &w| {
                (lo.min(w), hi.max(w))
            });
        if !S::from_f64(largest).is_finite() || max > min * S::MAX_WEIGHT_RATIO {
            return None;
        }
        let growth = (8 * (POINTS - 1).max(1)) as f64 * (max / min);
        let (lo, hi) = S::EXPONENT_RANGE;
        let a = if largest > 0.0 {
            binary_exponent(largest).clamp(lo, hi)
        } else {
            0
        };
        let coordinate_factor = power_of_two(-a);
        let b = binary_exponent(max);
        self.coefficients.resize(POINTS * D, S::default());
        self.weights.resize(POINTS, S::default());
        let coefficients = &mut self.coefficients[..POINTS * D];
        let scaled_weights = &mut self.weights[..POINTS];
        for p in 0..POINTS {
            let weight = S::from_f64(scale_by_power_of_two(weights[p], -b));
            scaled_weights[p] = weight;
            for d in 0..D {
                coefficients[p * D + d] =
                    weight * S::from_f64(control[p * D + d] * coordinate_factor);
            }
        }
        // Multiplying by 2^0 changes nothing.
        let scale = (a != 0).then(|| S::from_f64(power_of_two(a)));
        Some((scale, largest * growth >= S::MAX / 2.0))
    }

    /// Fills `coefficients` with the curve's control points scaled by
    /// `2^-a` (and `weights` with its weights scaled by `2^-b`, the
    /// coefficients then holding `w_i P_i` formed in `S` from the scaled
    /// values, as the kernels do); returns `2^a`.
    #[inline(always)]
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
    /// (degree, dimension, uniform sample count, first and end sample,
    /// derivatives) of the table held, if it is of uniform parameters.
    uniform_key: Option<(usize, usize, usize, usize, usize, bool)>,
    /// (degree, dimension, derivatives) of the table held, if it is of
    /// the explicit parameters `explicit_params`.
    explicit_key: Option<(usize, usize, bool)>,
    explicit_params: Vec<f64>,
    degree: usize,
    samples: usize,
    values: Vec<S>,
    derivatives: Vec<S>,
    /// `C(n, i)` and `C(n - 1, i)` of the table's degree, formed once per
    /// table: each costs O(i) exact integer steps, which per sample took
    /// more than the evaluation of a long curve of high degree.
    binomials: Vec<f64>,
    binomials_lower: Vec<f64>,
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
        self.build_uniform_range(degree, dimension, samples, 0..samples, derivatives)
    }

    /// The table of samples `range` of `samples` uniform ones.
    fn build_uniform_range(
        &mut self,
        degree: usize,
        dimension: usize,
        samples: usize,
        range: std::ops::Range<usize>,
        derivatives: bool,
    ) -> Result<(), Error> {
        let key = (
            degree,
            dimension,
            samples,
            range.start,
            range.end,
            derivatives,
        );
        if self.uniform_key == Some(key) {
            return Ok(());
        }
        // Forgotten first: a failed fill leaves no valid table.
        self.uniform_key = None;
        self.explicit_key = None;
        self.fill_with(degree, dimension, range.len(), derivatives, |j| {
            crate::batch::uniform_parameter(range.start + j, samples)
        })?;
        self.uniform_key = Some(key);
        Ok(())
    }

    /// The table at explicit parameters, kept while consecutive curves
    /// give the same ones (as a batch sampled at one shared list does):
    /// comparing the list costs a fraction of rebuilding the table.
    fn build(
        &mut self,
        degree: usize,
        dimension: usize,
        params: &[f64],
        derivatives: bool,
    ) -> Result<(), Error> {
        let key = (degree, dimension, derivatives);
        let same = |held: &[f64]| {
            held.len() == params.len()
                && held
                    .iter()
                    .zip(params)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        };
        if self.explicit_key == Some(key) && same(&self.explicit_params) {
            return Ok(());
        }
        self.uniform_key = None;
        self.explicit_key = None;
        self.fill_with(degree, dimension, params.len(), derivatives, |j| params[j])?;
        self.explicit_params.clear();
        self.explicit_params.extend_from_slice(params);
        self.explicit_key = Some(key);
        Ok(())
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
        self.binomials.clear();
        self.binomials
            .extend((0..=degree).map(|i| binomial(degree, i)));
        self.binomials_lower.clear();
        if degree > 0 {
            self.binomials_lower
                .extend((0..degree).map(|i| binomial(degree - 1, i)));
        }
        for j in 0..samples {
            let t = parameter(j);
            let (block, lane) = (j / LANES, j % LANES);
            let first = |i: usize| (block * points + i) * slots + lane * dimension;
            basis_row(
                &self.binomials,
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
                    &self.binomials_lower,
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

/// `row[i] = C(n, i) t^i (1 - t)^(n - i)` for `i = 0..=n`, given
/// `binomials[i] = C(n, i)`, in f64 with at most `n + 3` roundings each
/// (powers by repeated products, the binomial rounded once).
fn basis_row(
    binomials: &[f64],
    t: f64,
    row: &mut Vec<f64>,
    powers_t: &mut Vec<f64>,
    powers_s: &mut Vec<f64>,
) {
    let n = binomials.len().saturating_sub(1);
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
    row.extend((0..=n).map(|i| binomials[i] * powers_t[i] * powers_s[n - i]));
}

/// One curve ready to run: its table, replicated coefficients and scale.
struct Work<'a, S> {
    table: &'a BasisTable<S>,
    coefficients: &'a [S],
    weights: Option<&'a [S]>,
    /// `2^a`, or `None` for an unscaled curve.
    scale: Option<S>,
}

/// Where position sums start: -0, which adds to nothing, so that a sum of
/// -0 terms stays -0 as the reference's triangle keeps it (from +0 it
/// would turn to +0). Derivative sums start from +0, as the reference's
/// `n (b_1 - b_0)` of equal points is +0.
const POSITION_START: f64 = -0.0;

/// `acc[k] = start + sum_i block[i][k] * points[i][k % D]` over one
/// block's `W` interleaved slots (`D` coordinates per point, `W = LANES
/// D`); `POINTS` is the number of control points, 0 for "any" (the general
/// loop). `start` is a zero: [`POSITION_START`] or `+0` for derivatives.
#[inline(always)]
fn accumulate<S: FastScalar, const D: usize, const W: usize, const POINTS: usize>(
    block: &[S],
    coordinates: &[S],
    points: usize,
    start: S,
) -> [S; W] {
    let points = if POINTS == 0 { points } else { POINTS };
    // Sliced once, so that no index in the loop needs a check.
    let (block, coordinates) = (&block[..points * W], &coordinates[..points * D]);
    let mut acc = [start; W];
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
    /// The common cases on their own, so that nothing but the sums sits in
    /// the loop: a curve's positions without derivatives, full blocks
    /// first; `RATIONAL`: divide by the weights' sum, `R = N / W`.
    #[inline(always)]
    fn positions<const D: usize, const W: usize, const POINTS: usize, const RATIONAL: bool>(
        &self,
        positions: &mut [S],
    ) {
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
            out.copy_from_slice(&self.block_positions::<D, W, POINTS, RATIONAL>(block));
        }
        if !tail.is_empty() {
            let block = &table.values[full * block_len..(full + 1) * block_len];
            tail.copy_from_slice(
                &self.block_positions::<D, W, POINTS, RATIONAL>(block)[..tail.len()],
            );
        }
    }

    /// One block's positions for [`Work::positions`].
    #[inline(always)]
    fn block_positions<
        const D: usize,
        const W: usize,
        const POINTS: usize,
        const RATIONAL: bool,
    >(
        &self,
        block: &[S],
    ) -> [S; W] {
        let points = self.table.degree + 1;
        let mut value = accumulate::<S, D, W, POINTS>(
            block,
            self.coefficients,
            points,
            S::from_f64(POSITION_START),
        );
        if RATIONAL {
            let weights = self.weights.unwrap_or(&[]);
            let w = accumulate_weights::<S, D, W, POINTS>(block, weights, points);
            for k in 0..W {
                value[k] = value[k] / w[k];
            }
        }
        if let Some(scale) = self.scale {
            for x in &mut value {
                *x = *x * scale;
            }
        }
        value
    }

    /// Evaluates the curve: `D` coordinates per sample, `W = LANES D`
    /// slots per block, `POINTS` control points (0: any).
    #[inline(always)]
    fn run<const D: usize, const W: usize, const POINTS: usize>(
        &self,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) {
        match (derivatives, self.weights.is_some()) {
            (None, false) => self.positions::<D, W, POINTS, false>(positions),
            (None, true) => self.positions::<D, W, POINTS, true>(positions),
            (Some(d), false) => self.with_derivatives::<D, W, POINTS, false>(positions, d),
            (Some(d), true) => self.with_derivatives::<D, W, POINTS, true>(positions, d),
        }
    }

    /// Positions and derivatives, full blocks first (as
    /// [`Work::positions`]).
    #[inline(always)]
    fn with_derivatives<
        const D: usize,
        const W: usize,
        const POINTS: usize,
        const RATIONAL: bool,
    >(
        &self,
        positions: &mut [S],
        derivatives: &mut [S],
    ) {
        let scalars = self.table.samples * D;
        let full = scalars / W;
        let (head, tail) = positions[..scalars].split_at_mut(full * W);
        let (head_d, tail_d) = derivatives[..scalars].split_at_mut(full * W);
        for (b, (out, out_d)) in head
            .chunks_exact_mut(W)
            .zip(head_d.chunks_exact_mut(W))
            .enumerate()
        {
            let (value, slope) = self.block_with_derivatives::<D, W, POINTS, RATIONAL>(b);
            out.copy_from_slice(&value);
            out_d.copy_from_slice(&slope);
        }
        if !tail.is_empty() {
            let (value, slope) = self.block_with_derivatives::<D, W, POINTS, RATIONAL>(full);
            tail.copy_from_slice(&value[..tail.len()]);
            tail_d.copy_from_slice(&slope[..tail.len()]);
        }
    }

    /// Block `b`'s positions and derivatives for [`Work::with_derivatives`].
    #[inline(always)]
    fn block_with_derivatives<
        const D: usize,
        const W: usize,
        const POINTS: usize,
        const RATIONAL: bool,
    >(
        &self,
        b: usize,
    ) -> ([S; W], [S; W]) {
        let table = self.table;
        let points = table.degree + 1;
        let block_len = points * W;
        let block = &table.values[b * block_len..(b + 1) * block_len];
        let block_d = &table.derivatives[b * block_len..(b + 1) * block_len];
        let mut value = accumulate::<S, D, W, POINTS>(
            block,
            self.coefficients,
            points,
            S::from_f64(POSITION_START),
        );
        let mut slope =
            accumulate::<S, D, W, POINTS>(block_d, self.coefficients, points, S::default());
        if RATIONAL {
            // R = N / W and R' = (N' - R W') / W, slot by slot (every slot
            // of a sample holds the same W).
            let weights = self.weights.unwrap_or(&[]);
            let w = accumulate_weights::<S, D, W, POINTS>(block, weights, points);
            let w_d = accumulate_weights::<S, D, W, POINTS>(block_d, weights, points);
            for k in 0..W {
                value[k] = value[k] / w[k];
                slope[k] = (slope[k] - value[k] * w_d[k]) / w[k];
            }
        }
        if let Some(scale) = self.scale {
            for k in 0..W {
                value[k] = value[k] * scale;
                slope[k] = slope[k] * scale;
            }
        }
        (value, slope)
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

/// TwoProduct: `a b = p + e` exactly, barring underflow and overflow;
/// `e` by one fma where `FUSED` (fma is an instruction), else by
/// Dekker's splitting. Both give the same exact `e` (a zero as +0) where
/// `e` does not underflow; where it does, each rounds it its own way.
#[inline(always)]
fn two_product<S: FastScalar, const FUSED: bool>(a: S, b: S) -> (S, S) {
    let p = a * b;
    if FUSED {
        return (p, a.mul_add(b, S::default() - p));
    }
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    // `+ 0` turns a -0 error into +0, as the fma gives it (x + 0 is not
    // an identity for -0, so no compiler removes it).
    (
        p,
        (al * bl - (((p - ah * bh) - al * bh) - ah * bl)) + S::default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::Sampling;

    /// A fixed-seed mix of every loop's shapes: dimensions 1 to 4, degrees
    /// 0 to 12 (the specialised loops and the general one), sample counts
    /// with and without a partial last block, polynomial and rational
    /// curves, explicit parameters, and magnitudes that are scaled.
    fn mixed_batch() -> CurveBatch {
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            f64::from((state >> 33) as u32) / f64::from(u32::MAX >> 1)
        };
        let mut batch = CurveBatch::new();
        for i in 0..600 {
            let dimension = 1 + i % 4;
            let degree = (i / 4) % 13;
            let points = degree + 1;
            let magnitude = [1.0, 1e-30, 3e33, 1e-3][(i / 52) % 4];
            let mut coords: Vec<f64> = (0..points * dimension)
                .map(|_| (2.0 * next() - 1.0) * magnitude)
                .collect();
            if i % 11 == 5 {
                // Signed zeros, whose products' errors are zeros too.
                coords[0] = -0.0;
                coords[points * dimension - 1] = -0.0;
            }
            let weights: Vec<f64> = (0..points).map(|_| 0.25 + 3.0 * next()).collect();
            let params: Vec<f64> = (0..1 + i % 23).map(|_| next()).collect();
            let samples = [1, 7, 8, 64, 65][i % 5];
            let sampling = if i % 7 == 3 {
                Sampling::Params(&params)
            } else {
                Sampling::Uniform(samples)
            };
            let weights = (i % 3 == 1).then_some(&weights[..]);
            batch
                .push_flat(dimension, &coords, weights, sampling)
                .expect("a valid curve");
        }
        batch
    }

    fn same_bits_in_both_sets<S: FastScalar + std::fmt::Debug>() {
        let batch = mixed_batch();
        let n = batch.total_scalars();
        for method in [Method::DeCasteljau, Method::CompensatedDeCasteljau] {
            for derivatives in [false, true] {
                let run = |isa| {
                    let mut p = vec![S::default(); n];
                    let mut d = vec![S::default(); n];
                    let overflow = fill_in(
                        isa,
                        &batch,
                        method,
                        &mut p,
                        derivatives.then_some(&mut d[..]),
                    )
                    .expect("the batch evaluates");
                    (overflow, p, d)
                };
                let (wide, base) = (
                    run(InstructionSet::detected()),
                    run(InstructionSet::Baseline),
                );
                assert_eq!(wide.0, base.0, "{method:?} {}", S::NAME);
                for (what, a, b) in [
                    ("positions", &wide.1, &base.1),
                    ("derivatives", &wide.2, &base.2),
                ] {
                    let differs = |k: &usize| a[*k].to_f64().to_bits() != b[*k].to_f64().to_bits();
                    if let Some(k) = (0..n).find(differs) {
                        panic!(
                            "{} {method:?} {what} differ at scalar {k}: {:?} ({}) against {:?} (baseline)",
                            S::NAME,
                            a[k],
                            InstructionSet::detected().name(),
                            b[k]
                        );
                    }
                }
            }
        }
    }

    /// The loops compiled for AVX2 and FMA compute what the baseline loops
    /// compute, bit for bit, on every path (on a processor without them,
    /// both runs take the baseline and the test shows nothing new).
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        same_bits_in_both_sets::<f32>();
        same_bits_in_both_sets::<f64>();
    }

    #[test]
    fn task_boundaries_cover_every_curve_once() {
        // Curves of very different output sizes, some larger than a task.
        let mut batch = CurveBatch::new();
        for i in 0..300u32 {
            let samples = [1, 64, 140_000, 5][(i % 4) as usize];
            batch
                .push_flat(
                    2,
                    &[0.0, 1.0, f64::from(i), 2.0],
                    None,
                    Sampling::Uniform(samples),
                )
                .expect("a valid curve");
        }
        let mut positions = vec![0.0f32; batch.total_scalars()];
        fill(&batch, Method::DeCasteljau, &mut positions, None).expect("evaluates");
        for i in 0..batch.len() {
            let e = &batch.entries()[i];
            let last = e.output_scalar + 2 * (e.samples as usize - 1);
            // The end point of curve i is (i, 2) at t = 1 (or its start
            // (0, 1) for a single sample).
            let expected = if e.samples == 1 {
                [0.0, 1.0]
            } else {
                [i as f32, 2.0]
            };
            assert_eq!(positions[last..last + 2], expected, "curve {i}");
        }
    }

    /// Tasks cover the output once, in order; a curve over two tasks'
    /// output is cut into ranges of its samples whose tables are about a
    /// task's, and no task of whole curves holds such a curve.
    #[test]
    fn long_curves_are_cut_into_ranges_of_samples() {
        let mut batch = CurveBatch::new();
        for (samples, dimension) in [(10, 2), (700_000, 3), (5, 2), (300_000, 2), (3, 1)] {
            let coords = vec![0.5; 4 * dimension];
            batch
                .push_flat(dimension, &coords, None, Sampling::Uniform(samples))
                .expect("a valid curve");
        }
        let plan = plan_tasks(&batch);
        // Output scalars covered so far, and ranges per cut curve.
        let mut covered = 0;
        let mut ranges = vec![0; batch.len()];
        for (curves, samples) in &plan {
            let e = &batch.entries()[curves.start];
            let d = e.dimension as usize;
            let (start, len) = match samples {
                None => {
                    for i in curves.clone() {
                        let entry = &batch.entries()[i];
                        assert!(
                            entry.samples as usize * entry.dimension as usize <= 2 * TASK_SCALARS
                        );
                    }
                    let start = output_offset(&batch, curves.start);
                    (start, output_offset(&batch, curves.end) - start)
                }
                Some(range) => {
                    assert_eq!(curves.len(), 1);
                    assert!(range.len() * d <= TASK_SCALARS + LANES * d);
                    ranges[curves.start] += 1;
                    (e.output_scalar + range.start * d, range.len() * d)
                }
            };
            assert_eq!(start, covered, "{curves:?} {samples:?}");
            covered += len;
        }
        assert_eq!(covered, batch.total_scalars());
        // Pieces of tables of about a task: 262,144 / 12 and / 8 samples.
        assert_eq!(ranges, [0, 33, 0, 10, 0]);
        assert!(plan_tasks(&CurveBatch::new()).is_empty());
    }

    /// Long runs of one shape mixing polynomial, rational and
    /// explicit-parameter curves (13 samples: a partial last block), over
    /// several tasks, give the bits of each curve evaluated on its own.
    fn runs_match_one_curve_at_a_time<S: FastScalar + std::fmt::Debug>() {
        let params: Vec<f64> = (0..13).map(|j| f64::from(j * j) / 144.0).collect();
        let other_params: Vec<f64> = params.iter().map(|t| t.sqrt()).collect();
        let mut batch = CurveBatch::new();
        let mut singles = Vec::new();
        for i in 0..24_000u32 {
            let x = f64::from(i % 97) / 7.0 - 5.0;
            let coords = [x, 1.0, 2.0, -x, 0.5, x * x, 3.0, 0.25];
            let weights = [1.0, 0.5 + f64::from(i % 5), 2.0, 0.75];
            // Consecutive curves at explicit parameters, the same list or
            // another of the same length (the table kept, then rebuilt).
            let (weights, sampling) = match i % 13 {
                0..=6 => (None, Sampling::Uniform(13)),
                7..=8 => (Some(&weights[..]), Sampling::Uniform(13)),
                9 | 10 => (None, Sampling::Params(&params)),
                11 => (Some(&weights[..]), Sampling::Params(&other_params)),
                _ => (None, Sampling::Params(&params)),
            };
            batch
                .push_flat(2, &coords, weights, sampling)
                .expect("a valid curve");
            let mut one = CurveBatch::new();
            one.push_flat(2, &coords, weights, sampling)
                .expect("a valid curve");
            singles.push(one);
        }
        assert!(batch.total_scalars() > 2 * TASK_SCALARS);
        let n = batch.total_scalars();
        let (mut p, mut d) = (vec![S::default(); n], vec![S::default(); n]);
        fill(&batch, Method::DeCasteljau, &mut p, Some(&mut d)).expect("evaluates");
        for (i, one) in singles.iter().enumerate() {
            let m = one.total_scalars();
            let (mut p1, mut d1) = (vec![S::default(); m], vec![S::default(); m]);
            fill(one, Method::DeCasteljau, &mut p1, Some(&mut d1)).expect("evaluates");
            let at = batch.entries()[i].output_scalar;
            for k in 0..m {
                for (what, run, alone) in [("position", &p, &p1), ("derivative", &d, &d1)] {
                    assert_eq!(
                        run[at + k].to_f64().to_bits(),
                        alone[k].to_f64().to_bits(),
                        "{} curve {i} {what} scalar {k}",
                        S::NAME
                    );
                }
            }
        }
    }

    #[test]
    fn runs_of_one_shape_give_each_curves_own_bits() {
        runs_match_one_curve_at_a_time::<f32>();
        runs_match_one_curve_at_a_time::<f64>();
    }

    /// TwoProduct by fma (here a library fma where the processor lacks
    /// the instruction) and by Dekker's splitting agree bit for bit,
    /// zeros' signs included, wherever the error does not underflow.
    #[test]
    fn fused_and_split_two_products_agree() {
        let mut state: u64 = 7;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            f64::from((state >> 33) as u32) / f64::from(u32::MAX >> 1) * 2.0 - 1.0
        };
        for k in 0..20_000 {
            let scale = [1.0, 1e-20, 1e20, 0.0][k % 4];
            let (a, b) = (next() * scale, -next());
            let (a, b) = if k % 7 == 0 { (-0.0, b) } else { (a, b) };
            {
                let (x, y) = (a as f32, b as f32);
                let fused = two_product::<f32, true>(x, y);
                let split = two_product::<f32, false>(x, y);
                assert_eq!(
                    (fused.0.to_bits(), fused.1.to_bits()),
                    (split.0.to_bits(), split.1.to_bits()),
                    "f32 {x:e} x {y:e}"
                );
            }
            let fused = two_product::<f64, true>(a, b);
            let split = two_product::<f64, false>(a, b);
            assert_eq!(
                (fused.0.to_bits(), fused.1.to_bits()),
                (split.0.to_bits(), split.1.to_bits()),
                "f64 {a:e} x {b:e}"
            );
        }
    }
}
