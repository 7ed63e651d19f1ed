//! From a validated [`CurveBatch`] to device-sized chunks of f32 arrays.
//!
//! A chunk is a run of consecutive output points whose every array (output
//! positions, control points, parameters, headers) fits one storage
//! binding. A curve whose samples do not fit is split across chunks; its
//! control points are then uploaded with each part. Chunks follow the
//! batch's output order, so chunk `k`'s output is one contiguous range of
//! the whole result.
//!
//! Inside a chunk, every curve's samples are cut into [`Tile`]s of at most
//! [`TILE_POINTS`] consecutive samples; one kernel invocation evaluates one
//! tile, so it loads the curve's header and control points once for up to
//! 64 points. Tiles are grouped by degree into four tiers (degree <=
//! [`LOW_DEGREE_MAX`], <= [`MEDIUM_DEGREE_MAX`], <= [`HIGH_DEGREE_MAX`],
//! the rest), each dispatched to its own kernel. A tier whose curves in
//! the whole batch all have one shape (degree, dimension, weights or not,
//! sampling) and enough work ([`specialisation_work`]) records that shape
//! in every chunk, so that the tier runs a pipeline specialised to it.

use super::layout::{
    ChunkInfo, CurveHeader, Tile, FLAG_EXPLICIT_PARAMS, FLAG_RATIONAL, TILE_COUNT_SHIFT,
};
use crate::batch::{CurveBatch, CurveEntry};
use crate::curve::{BezierView, Method};
use crate::error::{CurveError, Error};
use crate::scale::{largest_exponent, power_of_two, scale_by_power_of_two};
use bytemuck::Zeroable;

/// The largest degree the GPU kernels evaluate (their per-invocation
/// arrays hold `GPU_MAX_DEGREE + 1` points).
pub const GPU_MAX_DEGREE: usize = 32;

/// The GPU path accepts coordinates of magnitude below this, `f32::MAX`
/// plus half its ulp (`2^103`): the values that round to a finite f32,
/// since the f32 output must hold the curve's end points. Inside that
/// range any magnitude works: every curve is scaled by powers of two (see
/// [`KernelScaling`]) so that the kernels' intermediates stay near 1.
pub const GPU_MAX_MAGNITUDE: f64 = f32::MAX as f64 + 10_141_204_801_825_835_211_973_625_643_008.0;

/// The largest ratio `max w_i / min w_i` of a rational curve's weights on
/// the GPU, `2^40`. After scaling, the weights lie in `[2^-41, 1]`, so that
/// every homogeneous product `w_i P_i` that could flush to zero in f32 is
/// below `2^-126` and its loss, divided by `W(t) >= 2^-41`, stays under
/// `2^-85` of the curve's size (see [`super::accuracy`]).
pub const GPU_MAX_WEIGHT_RATIO: f64 = 1_099_511_627_776.0;

/// Invocations per workgroup of every kernel.
pub const WORKGROUP_SIZE: usize = 64;

/// Samples one invocation evaluates: the header and control points are
/// loaded once per tile of up to this many consecutive samples. On
/// lavapipe those loads cost more than the arithmetic of a cubic: 64
/// samples of 300,000 cubics ran in 48 ms in tiles of 64 against 87 ms in
/// tiles of 32 (the store-only floor, 42 and 38 ms).
pub const TILE_POINTS: usize = 64;

// A tile's point count, less one, fits the bits above the header index.
const _: () = assert!(TILE_POINTS <= 1 << (32 - TILE_COUNT_SHIFT));

/// The default [`crate::EvalOptions::specialise_from_work`]: a tier runs
/// a pipeline specialised to its curves' shape when all the batch's curves
/// in it share one and their [`specialisation_work`] reaches this. That is
/// about where one call saves what building one more pipeline costs on a
/// software rasteriser with a cold shader cache (measured on lavapipe: 94
/// ms for a cubic de Casteljau kernel against 5.6 ns saved per point, 740
/// ms at degree 32 against 3.1 us). A specialised pipeline has the degree,
/// dimension and flags as constants, so the compiler keeps only the
/// arithmetic that shape uses: a 2D polynomial curve blends two
/// coordinates, not four and a weight, and a curve of degree 10 runs its
/// own triangle, not that of its tier's top degree.
pub const SPECIALISED_MIN_WORK: u64 = 1 << 28;

/// What specialising saves, in units of about 0.35 ns per point on
/// lavapipe: `points x (degree + 1)^2` for de Casteljau (its triangle),
/// `points x 4 (degree + 1)` for Bernstein (its sum), `points x 4
/// (degree + 1)^2` for the compensated method (its two triangles of error-
/// free transformations; measured at degree 3, specialising saves it
/// about 3.6 times what it saves plain de Casteljau) up to degree 7, and
/// `points x 256` above: there the specialised pipeline takes as much
/// longer to build as it saves per point (on lavapipe, cold: 0.22 s at
/// degree 7 against 270 ns saved per point, 7.9 s at degree 32 against
/// 4.1 us), so it pays from about a million points whatever the degree.
///
/// ```
/// use gputess::gpu::{specialisation_work, SPECIALISED_MIN_WORK};
/// use gputess::Method;
/// // 1M cubics x 64 samples: specialised by default.
/// assert!(specialisation_work(Method::DeCasteljau, 3, 64_000_000) >= SPECIALISED_MIN_WORK);
/// assert_eq!(specialisation_work(Method::Bernstein, 3, 100), 1_600);
/// assert_eq!(specialisation_work(Method::CompensatedDeCasteljau, 32, 100), 25_600);
/// ```
#[must_use]
pub fn specialisation_work(method: Method, degree: usize, points: u64) -> u64 {
    let degree = degree as u64;
    let per_point = match method {
        Method::DeCasteljau => (degree + 1) * (degree + 1),
        Method::Bernstein => 4 * (degree + 1),
        Method::CompensatedDeCasteljau => (4 * (degree + 1) * (degree + 1)).min(256),
    };
    points.saturating_mul(per_point)
}

/// Curves up to this degree run the kernels that keep their control points
/// in four registers, written out.
pub const LOW_DEGREE_MAX: usize = 3;

/// Curves above [`LOW_DEGREE_MAX`] and up to this degree run kernels with
/// eight registers; higher degrees run the high tier's (sixteen registers)
/// up to [`HIGH_DEGREE_MAX`], then the general kernels, whose local arrays
/// software rasterisers keep in memory.
pub const MEDIUM_DEGREE_MAX: usize = 7;

/// Curves above [`MEDIUM_DEGREE_MAX`] and up to this degree run kernels
/// with sixteen registers and the triangle written out per degree (code
/// generated by `gpu::registers`).
pub const HIGH_DEGREE_MAX: usize = 15;

/// The degree tiers, each with its own kernel: low, medium, high, general.
pub const TIERS: usize = 4;

/// The index (0 low, 1 medium, 2 high, 3 general) of the kernel tier of a curve
/// of `degree`: where its tiles sort in a chunk.
pub(crate) fn tier(degree: usize) -> usize {
    super::shaders::Tier::of_degree(degree).index()
}

/// The tier whose kernel evaluates curve `e`: by its degree, with the
/// high tier folded into the general one for kernels without it.
fn kernel_tier(e: &CurveEntry, routing: TierRouting) -> usize {
    match (routing, tier(e.degree as usize)) {
        (TierRouting::NoHighTier, 2) => 3,
        (_, other) => other,
    }
}

/// Which tiers a planner's kernels have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TierRouting {
    /// All four.
    All,
    /// No high tier: its tiles go to the general one (the compensated
    /// kernels).
    NoHighTier,
}

/// A scalar the evaluation kernels compute in: `f32`, or `f64` on
/// adapters with `SHADER_F64`.
pub(crate) trait KernelScalar: bytemuck::Pod + Send + Sync {
    /// The kernels in this precision read a uniform curve's step from
    /// `params` (see `gpu::shaders`).
    const F64: bool;

    /// `x` as the kernel sees it: rounded, and flushed to zero below the
    /// normal range.
    fn from_host(x: f64) -> Self;
}

impl KernelScalar for f32 {
    const F64: bool = false;

    fn from_host(x: f64) -> Self {
        to_kernel_f32(x)
    }
}

impl KernelScalar for f64 {
    const F64: bool = true;

    fn from_host(x: f64) -> Self {
        if x.abs() < f64::MIN_POSITIVE {
            0.0f64.copysign(x)
        } else {
            x
        }
    }
}

/// The f64 parameter the f64 kernels use for uniform sample `j` of `n`:
/// `f64(j) * f64(1 / (n - 1))`, except exactly 1 at the last sample. It
/// differs from `j / (n - 1)` by at most `2^-52 t` (two roundings).
///
/// ```
/// use gputess::gpu::kernel_parameter_f64;
/// assert_eq!(kernel_parameter_f64(0, 5), 0.0);
/// assert_eq!(kernel_parameter_f64(1, 4), 1.0 / 3.0);
/// assert_eq!(kernel_parameter_f64(3, 4), 1.0);
/// ```
#[must_use]
pub fn kernel_parameter_f64(j: u32, samples: u32) -> f64 {
    if samples > 1 && j + 1 == samples {
        1.0
    } else {
        f64::from(j) * uniform_step_f64(samples)
    }
}

/// `1 / (n - 1)` rounded to f64, the f64 kernels' step (0 for `n = 1`).
fn uniform_step_f64(samples: u32) -> f64 {
    if samples <= 1 {
        0.0
    } else {
        1.0 / f64::from(samples - 1)
    }
}

/// Headers per chunk must fit the bits a [`Tile`] gives them.
const MAX_HEADERS: usize = 1 << TILE_COUNT_SHIFT;

/// Rounds to the nearest f32, flushing values below f32's normal range to
/// zero (subnormals are undefined on software rasterisers). The flush moves
/// a value by less than `1.2e-38`.
#[must_use]
pub fn to_kernel_f32(x: f64) -> f32 {
    let r = x as f32;
    if r.abs() < f32::MIN_POSITIVE {
        0.0f32.copysign(r)
    } else {
        r
    }
}

/// `f32(1 / (n - 1))`, the step of uniform sampling with `n` samples (0 for `n = 1`).
#[must_use]
pub fn uniform_step(samples: u32) -> f32 {
    if samples <= 1 {
        0.0
    } else {
        (1.0 / f64::from(samples - 1)) as f32
    }
}

/// The exact f32 parameter the kernels use for uniform sample `j` of `n`:
/// `f32(j) * uniform_step(n)`, except exactly 1 at the last sample.
/// It differs from `j / (n - 1)` by at most `2^-23 t` (two roundings).
///
/// ```
/// use gputess::gpu::kernel_parameter;
/// assert_eq!(kernel_parameter(0, 5), 0.0);
/// assert_eq!(kernel_parameter(2, 5), 0.5);
/// assert_eq!(kernel_parameter(4, 5), 1.0);
/// ```
#[must_use]
pub fn kernel_parameter(j: u32, samples: u32) -> f32 {
    if samples > 1 && j + 1 == samples {
        1.0
    } else {
        j as f32 * uniform_step(samples)
    }
}

/// The powers of two that bring a curve into the f32 kernels' comfortable
/// range, whatever its magnitude.
///
/// On the host, coordinates are multiplied by `2^-a` and weights by `2^-b`
/// (exact in binary floating point), so that `max |x_i| 2^-a` and
/// `max w_i 2^-b` lie in `[0.5, 1)`; the kernel multiplies its results by
/// `2^a` (exact unless the result leaves the f32 range) and the weight
/// scaling cancels in `R = N / W`. Every intermediate of the kernels (sums
/// of at most 33 terms times binomials below `2^30`) then stays far from
/// f32 overflow, and underflow can only touch terms below `2^-126` of the
/// curve's size. `a` is clamped to `[-126, 127]` so that `2^a` is a normal
/// f32.
///
/// ```
/// use gputess::{gpu::KernelScaling, BezierCurve};
/// let curve = BezierCurve::new(1, vec![3.0e30, -1.0]).unwrap().with_weights(vec![1e-20, 4e-20]).unwrap();
/// let scaling = KernelScaling::of(&curve.view());
/// assert_eq!(scaling.coordinate_exponent, 102); // 3e30 = 0.59 * 2^102
/// assert_eq!(scaling.weight_exponent, -64); // 4e-20 = 0.74 * 2^-64
/// assert_eq!(scaling.output_scale(), 2f32.powi(102));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KernelScaling {
    /// `a`: coordinates are uploaded as `x 2^-a`, results multiplied by `2^a`.
    pub coordinate_exponent: i32,
    /// `b`: weights are uploaded as `w 2^-b` (0 for polynomial curves).
    pub weight_exponent: i32,
}

impl KernelScaling {
    /// The scaling of `curve`: from its largest coordinate magnitude and
    /// its largest weight (`a = 0` when every coordinate is zero).
    #[must_use]
    pub fn of(curve: &BezierView<'_>) -> Self {
        let coordinate_exponent = largest_exponent(curve.coords()).clamp(-126, 127);
        let weight_exponent = curve.weights().map_or(0, largest_exponent);
        KernelScaling {
            coordinate_exponent,
            weight_exponent,
        }
    }

    /// A coordinate as the kernel sees it: `f32(x 2^-a)`, flushed to zero
    /// below f32's normal range.
    #[must_use]
    pub fn kernel_coordinate(&self, x: f64) -> f32 {
        to_kernel_f32(x * self.coordinate_factor())
    }

    /// `2^-a`, a normal f64 (so multiplying by it is exact).
    pub(crate) fn coordinate_factor(&self) -> f64 {
        power_of_two(-self.coordinate_exponent)
    }

    /// A weight as the kernel sees it: `f32(w 2^-b)`.
    #[must_use]
    pub fn kernel_weight(&self, w: f64) -> f32 {
        to_kernel_f32(self.scaled_weight(w))
    }

    /// `w 2^-b`, exactly (before the rounding to the kernel's precision).
    pub(crate) fn scaled_weight(&self, w: f64) -> f64 {
        scale_by_power_of_two(w, -self.weight_exponent)
    }

    /// `2^a`, by which the kernel multiplies its results.
    #[must_use]
    pub fn output_scale(&self) -> f32 {
        power_of_two(self.coordinate_exponent) as f32
    }
}

/// Checks what only the GPU path limits (the degree, the f32 range, the
/// weight ratio) and says whether any result of the batch could exceed
/// f32 and so needs the scan of [`crate::Evaluated`]'s finiteness check.
///
/// Results stay far from overflow when `8 n r M < 2^127` for every curve,
/// with `M = max |P_i|` and `r = max w / min w` (1 when polynomial): by the
/// convex hull `|C(t)| <= M`, and `R' = (N' - R W') / W` with
/// `|N'| <= 2n w_max M`, `|W'| <= n w_max` and `W >= w_min` gives
/// `|R'| <= 3n r M` (polynomial: `|C'| <= 2n M`); the factor 8 covers the
/// rounding and the scaling.
pub(crate) fn check_gpu_limits(batch: &CurveBatch) -> Result<bool, Error> {
    check_gpu_limits_in::<f32>(batch)
}

/// [`check_gpu_limits`] for the kernels in `S`. The f64 kernels take any
/// finite coordinate: scaled by at most `2^-127` (the header's f32 holds
/// `2^a` for `a <= 127`), the largest is below `2^897`, far from f64's
/// overflow through every sum and product of the kernels, and only
/// results can pass `2^1024`: where `8 n r M` reaches `2^1023`, the
/// returned flag asks for the finiteness check.
pub(crate) fn check_gpu_limits_in<S: KernelScalar>(batch: &CurveBatch) -> Result<bool, Error> {
    use rayon::prelude::*;
    // In parallel blocks, whose results are combined in order so that the
    // error is the first curve's.
    const BLOCK: usize = 16_384;
    let blocks: Vec<Result<bool, Error>> = (0..batch.len().div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut may_overflow = false;
            for i in b * BLOCK..(b * BLOCK + BLOCK).min(batch.len()) {
                may_overflow |= check_curve_gpu_limits::<S>(batch, i)?;
            }
            Ok(may_overflow)
        })
        .collect();
    let mut may_overflow = false;
    for block in blocks {
        may_overflow |= block?;
    }
    Ok(may_overflow)
}

/// [`check_gpu_limits`] for curve `i`.
fn check_curve_gpu_limits<S: KernelScalar>(batch: &CurveBatch, i: usize) -> Result<bool, Error> {
    let curve = batch.curve(i);
    let fail = |problem| Err(Error::curve(i, problem));
    if curve.degree() > GPU_MAX_DEGREE {
        return fail(CurveError::DegreeTooHigh {
            degree: curve.degree(),
            max: GPU_MAX_DEGREE,
            evaluator: "the GPU kernels",
        });
    }
    if let Some((index, &value)) = curve
        .coords()
        .iter()
        .enumerate()
        .find(|(_, v)| !S::F64 && v.abs() >= GPU_MAX_MAGNITUDE)
    {
        return fail(CurveError::OutOfGpuRange {
            point: index / curve.dimension(),
            value,
        });
    }
    let mut ratio = 1.0;
    if let Some(weights) = curve.weights() {
        let min = weights.iter().fold(f64::INFINITY, |m, &w| m.min(w));
        let max = weights.iter().fold(0.0f64, |m, &w| m.max(w));
        if max > min * GPU_MAX_WEIGHT_RATIO {
            return fail(CurveError::WeightRatioTooLarge {
                min,
                max,
                limit: "2^40 (about 1.1e12)",
                evaluator: "the GPU kernels (the CPU backend takes up to 2^960)",
            });
        }
        ratio = max / min;
    }
    let largest = curve.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let growth = (8 * curve.degree().max(1)) as f64 * ratio;
    let safe = if S::F64 {
        SAFE_RESULT_MAGNITUDE_F64
    } else {
        SAFE_RESULT_MAGNITUDE
    };
    Ok(largest * growth >= safe)
}

/// `2^1023`: results below it cannot reach f64's infinity.
const SAFE_RESULT_MAGNITUDE_F64: f64 = 8.98846567431158e307;

/// `2^127`: results below it cannot reach f32's infinity (see
/// [`check_gpu_limits`]).
const SAFE_RESULT_MAGNITUDE: f64 = 1.7014118346046923e38;

/// One chunk, packed for upload.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PackedChunk<S = f32> {
    pub info: ChunkInfo,
    pub headers: Vec<CurveHeader>,
    pub coords: Vec<S>,
    /// Explicit parameters; in f64, also each uniform curve's step.
    pub params: Vec<S>,
    /// Low-degree tiles first, then medium, high and general ones.
    pub tiles: Vec<Tile>,
    /// Workgroup grids of the low, medium, high and general dispatch.
    pub grids: [(u32, u32); TIERS],
    /// Per tier with tiles here, the [`CurveHeader::shape`] shared by all
    /// the batch's curves in that tier when their [`specialisation_work`]
    /// reaches the planner's threshold.
    pub shapes: [Option<u32>; TIERS],
    pub point_count: usize,
    /// Where this chunk's output starts in the whole result.
    pub first_point: usize,
    pub first_scalar: usize,
    pub scalar_count: usize,
}

impl<S> PackedChunk<S> {
    /// A chunk of nothing, to pack into ([`ChunkPlanner::pack_into`]).
    pub fn empty() -> Self {
        PackedChunk {
            info: ChunkInfo::zeroed(),
            headers: Vec::new(),
            coords: Vec::new(),
            params: Vec::new(),
            tiles: Vec::new(),
            grids: [(0, 0); TIERS],
            shapes: [None; TIERS],
            point_count: 0,
            first_point: 0,
            first_scalar: 0,
            scalar_count: 0,
        }
    }
}

/// Splits a batch into [`PackedChunk`]s no array of which exceeds
/// `max_binding_bytes`.
pub(crate) struct ChunkPlanner<'a> {
    batch: &'a CurveBatch,
    /// Scalars one binding holds.
    max_scalars: usize,
    max_headers: usize,
    max_tiles: usize,
    max_workgroups_per_dimension: u32,
    curve: usize,
    /// Next sample of `curve` to emit.
    sample: u32,
    next_point: usize,
    next_scalar: usize,
    /// Which tiers the kernels have; the others' tiles go to the general tier.
    routing: TierRouting,
    /// Each uniform curve's step has a slot in `params` (the f64 kernels).
    steps_in_params: bool,
    /// Per tier, the shape of all the batch's curves in it, where they
    /// have enough points to run a specialised pipeline (found before the
    /// first chunk).
    batch_shapes: Option<[Option<u32>; TIERS]>,
    /// The method and work from which a tier is specialised (none by
    /// default; see [`ChunkPlanner::specialising`]).
    specialise: Option<(Method, u64)>,
    /// Where the current chunk's blocks start (see [`ChunkPlanner::pack_into`]).
    blocks: Vec<BlockStart>,
    /// Curves per block ([`PACK_BLOCK_CURVES`]; smaller in tests).
    block_curves: usize,
}

impl<'a> ChunkPlanner<'a> {
    /// Routes high-degree tiles to the general tier.
    pub fn without_high_tier(mut self) -> Self {
        self.routing = TierRouting::NoHighTier;
        self
    }

    /// Keeps a slot in `params` for each uniform curve's step: the layout
    /// of the f64 kernels.
    pub fn for_f64_kernels(mut self) -> Self {
        self.steps_in_params = true;
        self
    }

    /// Whether a curve of `e`'s sampling takes `take` slots of `params`.
    fn param_slots(&self, e: &CurveEntry, take: usize) -> usize {
        match e.param_offset {
            Some(_) => take,
            None => usize::from(self.steps_in_params),
        }
    }

    pub fn new(
        batch: &'a CurveBatch,
        max_binding_bytes: u64,
        max_workgroups_per_dimension: u32,
    ) -> Self {
        let max_binding_bytes = usize::try_from(max_binding_bytes).unwrap_or(usize::MAX);
        // Keep u32 indices valid inside a chunk, and leave room for the
        // largest single curve's control points (33 points x 5 scalars).
        let max_scalars = (max_binding_bytes / 4).clamp(256, u32::MAX as usize / 4);
        ChunkPlanner {
            batch,
            max_scalars,
            max_headers: (max_binding_bytes / std::mem::size_of::<CurveHeader>())
                .clamp(1, MAX_HEADERS),
            max_tiles: (max_binding_bytes / std::mem::size_of::<Tile>()).max(1),
            max_workgroups_per_dimension: max_workgroups_per_dimension.max(1),
            curve: 0,
            sample: 0,
            next_point: 0,
            next_scalar: 0,
            routing: TierRouting::All,
            steps_in_params: false,
            batch_shapes: None,
            specialise: None,
            blocks: Vec::new(),
            block_curves: PACK_BLOCK_CURVES,
        }
    }

    /// Records the shapes of tiers whose [`specialisation_work`] for
    /// `method` reaches `min_work`.
    pub fn specialising(mut self, method: Method, min_work: u64) -> Self {
        self.specialise = Some((method, min_work));
        self
    }

    /// The tier whose kernel evaluates curve `e`.
    fn tier_of(&self, e: &CurveEntry) -> usize {
        kernel_tier(e, self.routing)
    }

    /// Per tier, the shape shared by all the batch's curves in it, where
    /// their work reaches the threshold: every chunk's part of such a tier
    /// runs the pipeline specialised to it, however the batch is chunked.
    pub fn find_batch_shapes(&self) -> [Option<u32>; TIERS] {
        let Some((method, min_work)) = self.specialise else {
            return [None; TIERS];
        };
        if min_work == u64::MAX {
            return [None; TIERS];
        }
        let mut shapes = [TierShape::Empty; TIERS];
        let mut points = [0u64; TIERS];
        for e in self.batch.entries() {
            let tier = self.tier_of(e);
            shapes[tier] = shapes[tier].with(entry_shape(e));
            points[tier] += u64::from(e.samples);
        }
        std::array::from_fn(|t| match shapes[t] {
            TierShape::One(shape)
                if specialisation_work(method, CurveHeader::shape_degree(shape), points[t])
                    >= min_work =>
            {
                Some(shape)
            }
            _ => None,
        })
    }

    /// Packs the next chunk into `chunk`, reusing its arrays' memory;
    /// false (and `chunk` untouched) once the batch is done.
    ///
    /// Two passes: a sequential one decides where the chunk ends and
    /// where each block of [`PACK_BLOCK_CURVES`] curves starts in every
    /// array; then the blocks are filled in parallel, each into its own
    /// slices.
    pub fn pack_into<S: KernelScalar>(&mut self, chunk: &mut PackedChunk<S>) -> bool {
        debug_assert_eq!(S::F64, self.steps_in_params);
        if self.batch_shapes.is_none() {
            self.batch_shapes = Some(self.find_batch_shapes());
        }
        if self.curve >= self.batch.len() {
            return false;
        }
        let first_curve = self.curve;
        let first_sample = self.sample;
        let ends = self.plan_chunk();
        let tier_counts = ends.tiles;
        let tile_count: usize = tier_counts.iter().sum();
        chunk.headers.resize(
            ends.curve - first_curve + usize::from(self.sample > 0),
            CurveHeader::zeroed(),
        );
        chunk.coords.resize(ends.coords, S::zeroed());
        chunk.params.resize(ends.params, S::zeroed());
        chunk.tiles.resize(tile_count, Tile::zeroed());
        // Each tier's tiles follow the previous tiers'.
        let mut tier_starts = [0usize; TIERS];
        for t in 1..TIERS {
            tier_starts[t] = tier_starts[t - 1] + tier_counts[t - 1];
        }
        let blocks = &self.blocks;
        let headers = split_at_offsets(
            &mut chunk.headers,
            blocks.iter().map(|b| b.curve - first_curve),
        );
        let coords = split_at_offsets(&mut chunk.coords, blocks.iter().map(|b| b.coords));
        let params = split_at_offsets(&mut chunk.params, blocks.iter().map(|b| b.params));
        // The tiles array cut at every block start of every tier.
        let mut tiles = split_at_offsets(
            &mut chunk.tiles,
            (0..TIERS).flat_map(|t| blocks.iter().map(move |b| tier_starts[t] + b.tiles[t])),
        );
        let mut jobs = Vec::with_capacity(blocks.len());
        for (((start, headers), coords), params) in
            blocks.iter().zip(headers).zip(coords).zip(params)
        {
            jobs.push(BlockJob {
                start: *start,
                headers,
                coords,
                params,
                tiles: Default::default(),
            });
        }
        // `tiles` holds tier 0's pieces for every block, then tier 1's, ...
        for t in (0..TIERS).rev() {
            for job in jobs.iter_mut().rev() {
                job.tiles[t] = tiles.pop().unwrap_or_default();
            }
        }
        let fill = BlockFiller {
            batch: self.batch,
            first_curve,
            first_sample,
            chunk_points: ends.points,
            routing: self.routing,
            steps_in_params: self.steps_in_params,
        };
        if jobs.len() > 1 {
            use rayon::prelude::*;
            jobs.into_par_iter().for_each(|job| fill.fill(job));
        } else {
            jobs.into_iter().for_each(|job| fill.fill(job));
        }
        let grids = tier_counts.map(|n| workgroup_grid(n, self.max_workgroups_per_dimension));
        let batch_shapes = self.batch_shapes.unwrap_or([None; TIERS]);
        chunk.shapes = std::array::from_fn(|t| batch_shapes[t].filter(|_| tier_counts[t] > 0));
        chunk.info = ChunkInfo {
            low_end: tier_starts[1] as u32,
            medium_end: tier_starts[2] as u32,
            high_end: tier_starts[3] as u32,
            tile_count: tile_count as u32,
            always_zero: 0,
            low_workgroups_x: grids[0].0,
            medium_workgroups_x: grids[1].0,
            high_workgroups_x: grids[2].0,
            general_workgroups_x: grids[3].0,
            _padding0: 0,
            _padding1: 0,
            _padding2: 0,
        };
        chunk.grids = grids;
        chunk.point_count = ends.points;
        chunk.first_point = self.next_point;
        chunk.first_scalar = self.next_scalar;
        chunk.scalar_count = ends.scalars;
        self.next_point += ends.points;
        self.next_scalar += ends.scalars;
        true
    }

    /// The sequential pass of [`ChunkPlanner::pack_into`]: advances
    /// `curve` and `sample` past the chunk, records its blocks' starts in
    /// `blocks`, and returns where the chunk's arrays end.
    fn plan_chunk(&mut self) -> BlockStart {
        let entries = self.batch.entries();
        self.blocks.clear();
        let mut at = BlockStart {
            curve: self.curve,
            ..BlockStart::default()
        };
        let mut headers = 0usize;
        while self.curve < entries.len() && headers < self.max_headers {
            let e = &entries[self.curve];
            let dimension = e.dimension as usize;
            let stride = dimension + usize::from(e.weight_offset.is_some());
            let remaining = (e.samples - self.sample) as usize;
            let mut take = remaining.min((self.max_scalars - at.scalars) / dimension);
            if e.param_offset.is_some() {
                take = take.min(self.max_scalars - at.params);
            }
            if self.param_slots(e, take) > self.max_scalars - at.params {
                break;
            }
            let tiles_so_far: usize = at.tiles.iter().sum();
            take = take.min((self.max_tiles - tiles_so_far) * TILE_POINTS);
            if take == 0 || at.coords + e.points() * stride > self.max_scalars {
                break;
            }
            if headers.is_multiple_of(self.block_curves) {
                self.blocks.push(at);
            }
            headers += 1;
            at.coords += e.points() * stride;
            at.tiles[self.tier_of(e)] += take.div_ceil(TILE_POINTS);
            at.params += self.param_slots(e, take);
            at.points += take;
            at.scalars += take * dimension;
            if take == remaining {
                self.curve += 1;
                self.sample = 0;
            } else {
                self.sample += take as u32;
            }
            at.curve = self.curve;
        }
        at
    }
}

/// Curves per block of [`ChunkPlanner::pack_into`]'s parallel pass: enough
/// that a block's work (tens of microseconds) dwarfs handing it to a thread.
const PACK_BLOCK_CURVES: usize = 4096;

/// Where a block of a chunk's curves starts in each of the chunk's arrays
/// (tiles counted per tier, from the tier's start).
#[derive(Debug, Clone, Copy, Default)]
struct BlockStart {
    curve: usize,
    coords: usize,
    params: usize,
    points: usize,
    scalars: usize,
    tiles: [usize; TIERS],
}

/// One block's curves, and the parts of the chunk's arrays they fill.
struct BlockJob<'c, S> {
    start: BlockStart,
    /// One per curve, from `start.curve` on.
    headers: &'c mut [CurveHeader],
    coords: &'c mut [S],
    params: &'c mut [S],
    tiles: [&'c mut [Tile]; TIERS],
}

/// What filling any block needs to know of the chunk.
struct BlockFiller<'a> {
    batch: &'a CurveBatch,
    first_curve: usize,
    /// Where the chunk's first curve resumes.
    first_sample: u32,
    chunk_points: usize,
    routing: TierRouting,
    steps_in_params: bool,
}

impl BlockFiller<'_> {
    fn fill<S: KernelScalar>(&self, job: BlockJob<'_, S>) {
        let batch = self.batch;
        let entries = batch.entries();
        let (coords_in, weights_in, params_in) =
            (batch.raw_coords(), batch.raw_weights(), batch.raw_params());
        let BlockJob {
            start,
            headers,
            coords,
            params,
            mut tiles,
        } = job;
        let mut at = start;
        let (mut coord_in_block, mut param_in_block) = (0usize, 0usize);
        let mut tile_in_block = [0usize; TIERS];
        for (curve, header) in (start.curve..).zip(headers.iter_mut()) {
            let e = &entries[curve];
            let dimension = e.dimension as usize;
            let sample_base = if curve == self.first_curve {
                self.first_sample
            } else {
                0
            };
            let take = ((e.samples - sample_base) as usize).min(self.chunk_points - at.points);
            let scaling = KernelScaling::of(&batch.curve(curve));
            let coordinate_factor = scaling.coordinate_factor();
            *header = CurveHeader {
                coord_offset: (start.coords + coord_in_block) as u32,
                shape: entry_shape(e),
                output_point: at.points as u32,
                output_scalar: at.scalars as u32,
                sample_base,
                sample_count: e.samples,
                param_offset: (start.params + param_in_block) as u32,
                step: uniform_step(e.samples),
                output_scale: scaling.output_scale(),
            };
            let source = &coords_in[e.coord_offset..e.coord_offset + e.points() * dimension];
            match e.weight_offset {
                None => {
                    let target = &mut coords[coord_in_block..coord_in_block + source.len()];
                    for (t, &x) in target.iter_mut().zip(source) {
                        *t = S::from_host(x * coordinate_factor);
                    }
                    coord_in_block += source.len();
                }
                Some(w) => {
                    let weights = &weights_in[w..w + e.points()];
                    for (point, &weight) in source.chunks_exact(dimension).zip(weights) {
                        for &x in point {
                            coords[coord_in_block] = S::from_host(x * coordinate_factor);
                            coord_in_block += 1;
                        }
                        coords[coord_in_block] = S::from_host(scaling.scaled_weight(weight));
                        coord_in_block += 1;
                    }
                }
            }
            let header_index = (curve - self.first_curve) as u32;
            let tier = kernel_tier(e, self.routing);
            let tier_tiles = &mut tiles[tier];
            for first in (0..take).step_by(TILE_POINTS) {
                let count = TILE_POINTS.min(take - first) as u32;
                tier_tiles[tile_in_block[tier]] = Tile {
                    first_point: (at.points + first) as u32,
                    curve_and_count: header_index | ((count - 1) << TILE_COUNT_SHIFT),
                };
                tile_in_block[tier] += 1;
            }
            if let Some(p) = e.param_offset {
                let first = p + sample_base as usize;
                let target = &mut params[param_in_block..param_in_block + take];
                for (t, &x) in target.iter_mut().zip(&params_in[first..first + take]) {
                    *t = S::from_host(x);
                }
                param_in_block += take;
            } else if self.steps_in_params {
                params[param_in_block] = S::from_host(uniform_step_f64(e.samples));
                param_in_block += 1;
            }
            at.points += take;
            at.scalars += take * dimension;
        }
    }
}

/// Cuts `slice` at the increasing `offsets` (the first of which must be
/// 0): piece `k` runs from `offsets[k]` to `offsets[k + 1]` (the last to
/// the end).
fn split_at_offsets<T>(
    mut slice: &mut [T],
    offsets: impl IntoIterator<Item = usize>,
) -> Vec<&mut [T]> {
    let mut pieces = Vec::new();
    let mut offsets = offsets.into_iter();
    let mut from = offsets.next().unwrap_or(0);
    debug_assert_eq!(from, 0);
    for to in offsets {
        let (piece, rest) = std::mem::take(&mut slice).split_at_mut(to - from);
        pieces.push(piece);
        slice = rest;
        from = to;
    }
    pieces.push(slice);
    pieces
}

/// The [`CurveHeader::shape`] of curve `e`: degree, dimension and flags.
fn entry_shape(e: &CurveEntry) -> u32 {
    let mut flags = 0;
    if e.weight_offset.is_some() {
        flags |= FLAG_RATIONAL;
    }
    if e.param_offset.is_some() {
        flags |= FLAG_EXPLICIT_PARAMS;
    }
    CurveHeader::shape(e.degree, u32::from(e.dimension), flags)
}

/// The curve shapes a tier has seen so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TierShape {
    Empty,
    One(u32),
    Mixed,
}

impl TierShape {
    fn with(self, shape: u32) -> TierShape {
        match self {
            TierShape::Empty => TierShape::One(shape),
            TierShape::One(s) if s == shape => self,
            _ => TierShape::Mixed,
        }
    }
}

impl Iterator for ChunkPlanner<'_> {
    type Item = PackedChunk;

    fn next(&mut self) -> Option<PackedChunk> {
        let mut chunk = PackedChunk::empty();
        self.pack_into(&mut chunk).then_some(chunk)
    }
}

/// A 2D grid of workgroups with at least one invocation per item: x as
/// wide as the device allows, y as tall as needed. `(0, 0)` for no items.
pub(crate) fn workgroup_grid(items: usize, max_per_dimension: u32) -> (u32, u32) {
    let groups = items.div_ceil(WORKGROUP_SIZE);
    if groups == 0 {
        return (0, 0);
    }
    let x = groups.min(max_per_dimension as usize);
    (x as u32, groups.div_ceil(x) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::Sampling;

    fn mixed_batch() -> CurveBatch {
        let mut batch = CurveBatch::new();
        for i in 0..200u32 {
            let dimension = 1 + (i % 4) as usize;
            let degree = (i % 11) as usize;
            let coords: Vec<f64> = (0..(degree + 1) * dimension).map(|k| k as f64).collect();
            let weights: Vec<f64> = (0..=degree).map(|k| 1.0 + k as f64).collect();
            let params = [0.0, 0.25, 1.0];
            let sampling = if i % 3 == 0 {
                Sampling::Params(&params)
            } else {
                Sampling::Uniform(1 + i % 50)
            };
            batch
                .push_flat(
                    dimension,
                    &coords,
                    (i % 2 == 0).then_some(&weights[..]),
                    sampling,
                )
                .unwrap();
        }
        batch
    }

    /// A tier records its curves' shape only when all share one and their
    /// work reaches the threshold.
    #[test]
    fn tiers_of_one_shape_record_it_once_they_are_large() {
        let curve = |degree: usize, dimension: usize| -> Vec<f64> {
            (0..(degree + 1) * dimension).map(|k| k as f64).collect()
        };
        let samples = 64u32;
        let min_work: u64 = 1 << 22;
        let enough = |degree: usize| {
            let per_curve = specialisation_work(Method::DeCasteljau, degree, u64::from(samples));
            min_work.div_ceil(per_curve) as usize
        };
        let mut batch = CurveBatch::new();
        // Low tier: cubics in 2D, enough of them; medium: one shape, too
        // few points; general: two shapes.
        for _ in 0..enough(3) {
            let c = curve(3, 2);
            batch
                .push_flat(2, &c, None, Sampling::Uniform(samples))
                .unwrap();
        }
        for _ in 0..enough(5) - 1 {
            let c = curve(5, 3);
            batch
                .push_flat(3, &c, None, Sampling::Uniform(samples))
                .unwrap();
        }
        for dimension in [1, 2] {
            for _ in 0..enough(20) {
                let c = curve(20, dimension);
                batch
                    .push_flat(dimension, &c, None, Sampling::Uniform(samples))
                    .unwrap();
            }
        }
        let planner = |bytes| {
            ChunkPlanner::new(&batch, bytes, 1 << 16).specialising(Method::DeCasteljau, min_work)
        };
        let chunks: Vec<_> = planner(1 << 30).collect();
        assert_eq!(chunks.len(), 1);
        assert_eq!(
            chunks[0].shapes,
            [Some(CurveHeader::shape(3, 2, 0)), None, None, None]
        );
        // However small the chunks, the decision is the batch's: a chunk
        // with low-degree tiles runs them specialised.
        let chunks: Vec<_> = planner(1 << 18).collect();
        assert!(chunks.len() > 10, "{} chunks", chunks.len());
        for chunk in chunks {
            let low = (chunk.info.low_end > 0).then_some(CurveHeader::shape(3, 2, 0));
            assert_eq!(chunk.shapes, [low, None, None, None]);
        }
        // The compensated method (its high tier folded into the general
        // one), from any work: the cubics and the medium tier's one shape;
        // the general tier holds two.
        for chunk in ChunkPlanner::new(&batch, 1 << 30, 1 << 16)
            .without_high_tier()
            .specialising(Method::CompensatedDeCasteljau, 0)
        {
            assert_eq!(
                chunk.shapes,
                [
                    Some(CurveHeader::shape(3, 2, 0)),
                    Some(CurveHeader::shape(5, 3, 0)),
                    None,
                    None
                ]
            );
        }
        // Never with an unreachable threshold, nor without one.
        for planner in [
            ChunkPlanner::new(&batch, 1 << 30, 1 << 16).specialising(Method::Bernstein, u64::MAX),
            ChunkPlanner::new(&batch, 1 << 30, 1 << 16),
        ] {
            for chunk in planner {
                assert_eq!(chunk.shapes, [None; TIERS]);
            }
        }
    }

    /// Every sample appears exactly once, in order, in tiles of one curve,
    /// whatever the limit.
    #[test]
    fn chunks_cover_the_batch_in_order() {
        let batch = mixed_batch();
        for limit in [1024u64, 4096, 10_000, 1 << 20] {
            let chunks: Vec<_> = ChunkPlanner::new(&batch, limit, 3).collect();
            let mut next_scalar = 0;
            let mut next_point = 0;
            let mut samples_seen = vec![0u32; batch.len()];
            for chunk in &chunks {
                assert_eq!(chunk.first_scalar, next_scalar);
                assert_eq!(chunk.first_point, next_point);
                for bytes in [
                    chunk.scalar_count * 4,
                    chunk.coords.len() * 4,
                    chunk.params.len() * 4,
                    chunk.tiles.len() * 8,
                    chunk.headers.len() * std::mem::size_of::<CurveHeader>(),
                ] {
                    assert!(
                        bytes <= limit as usize,
                        "{bytes} bytes over the limit {limit}"
                    );
                }
                let info = chunk.info;
                let ends = [
                    info.low_end,
                    info.medium_end,
                    info.high_end,
                    info.tile_count,
                ]
                .map(|e| e as usize);
                assert_eq!(ends[3], chunk.tiles.len());
                let starts = [0, ends[0], ends[1], ends[2]];
                for (k, grid) in chunk.grids.iter().enumerate() {
                    assert!(grid.0 <= 3);
                    assert!(
                        grid.0 as usize * grid.1 as usize * WORKGROUP_SIZE >= ends[k] - starts[k]
                    );
                }
                // Tiles partition the chunk's points; each lies in one header.
                let mut covered = vec![false; chunk.point_count];
                for (k, tile) in chunk.tiles.iter().enumerate() {
                    let header = &chunk.headers[tile.curve() as usize];
                    let expected = tier(CurveHeader::shape_degree(header.shape));
                    assert!(
                        starts[expected] <= k && k < ends[expected],
                        "tile {k} in the wrong tier"
                    );
                    let end = chunk
                        .headers
                        .get(tile.curve() as usize + 1)
                        .map_or(chunk.point_count as u32, |h| h.output_point);
                    assert!(
                        header.output_point <= tile.first_point
                            && tile.first_point + tile.count() <= end
                    );
                    assert!(tile.count() as usize <= TILE_POINTS);
                    for p in tile.first_point..tile.first_point + tile.count() {
                        assert!(
                            !std::mem::replace(&mut covered[p as usize], true),
                            "point {p} twice"
                        );
                    }
                }
                assert!(covered.iter().all(|&c| c));
                for (k, h) in chunk.headers.iter().enumerate() {
                    let end = chunk
                        .headers
                        .get(k + 1)
                        .map_or(chunk.point_count as u32, |n| n.output_point);
                    // The header belongs to the first curve not yet complete.
                    let c = (0..batch.len())
                        .find(|&c| samples_seen[c] < batch.samples(c) as u32)
                        .unwrap();
                    assert_eq!(
                        h.sample_base, samples_seen[c],
                        "curve {c} resumes where it stopped"
                    );
                    samples_seen[c] += end - h.output_point;
                }
                next_scalar += chunk.scalar_count;
                next_point += chunk.point_count;
            }
            assert_eq!(next_point, batch.total_points());
            assert_eq!(next_scalar, batch.total_scalars());
            for (c, &seen) in samples_seen.iter().enumerate() {
                assert_eq!(seen, batch.samples(c) as u32);
            }
        }
    }

    /// Packing in parallel blocks gives the chunks a single block gives,
    /// whatever the block size: blocks that start inside a chunk, end at
    /// a chunk's partial last curve, or hold one curve.
    #[test]
    fn blocks_pack_what_one_block_packs() {
        let mut batch = mixed_batch();
        let more = mixed_batch();
        for k in 0..more.len() {
            let c = more.curve(k);
            let samples = Sampling::Uniform(1 + (k as u32 * 7) % 90);
            batch
                .push_flat(c.dimension(), c.coords(), c.weights(), samples)
                .unwrap();
        }
        for limit in [1024u64, 4096, 10_000, 1 << 20] {
            for specialise in [false, true] {
                let planner = |block_curves| {
                    let mut planner = ChunkPlanner::new(&batch, limit, 7);
                    planner.block_curves = block_curves;
                    if specialise {
                        planner = planner.specialising(Method::DeCasteljau, 0);
                    }
                    planner.collect::<Vec<_>>()
                };
                let whole = planner(usize::MAX);
                for block_curves in [1, 3, 64] {
                    assert_eq!(planner(block_curves), whole, "blocks of {block_curves}");
                }
            }
        }
    }

    #[test]
    fn kernel_parameters_are_within_two_roundings() {
        for n in [2u32, 3, 7, 64, 1000, 65_537] {
            for j in 0..n {
                let exact = f64::from(j) / f64::from(n - 1);
                let err = (f64::from(kernel_parameter(j, n)) - exact).abs();
                assert!(
                    err <= 1.000_001 * 2f64.powi(-23) * exact,
                    "t({j}, {n}) off by {err:e}"
                );
            }
        }
        assert_eq!(kernel_parameter(0, 1), 0.0);
    }

    #[test]
    fn gpu_limits_name_the_curve() {
        let mut batch = CurveBatch::new();
        batch
            .push_flat(1, &[0.0, 1.0], None, Sampling::Uniform(2))
            .unwrap();
        batch
            .push_flat(
                1,
                &vec![0.0; GPU_MAX_DEGREE + 2],
                None,
                Sampling::Uniform(2),
            )
            .unwrap();
        assert!(matches!(
            check_gpu_limits(&batch),
            Err(Error::InvalidCurve {
                curve: 1,
                problem: CurveError::DegreeTooHigh {
                    degree: 33,
                    max: 32,
                    ..
                }
            })
        ));
        let mut batch = CurveBatch::new();
        batch
            .push_flat(
                2,
                &[0.0, 1.0, 3.4028235677973366e38, 0.0],
                None,
                Sampling::Uniform(2),
            )
            .unwrap();
        assert!(matches!(
            check_gpu_limits(&batch),
            Err(Error::InvalidCurve {
                curve: 0,
                problem: CurveError::OutOfGpuRange { point: 1, .. }
            })
        ));
        let mut batch = CurveBatch::new();
        batch
            .push_flat(1, &[0.0, 1.0], Some(&[1.0, 1e-20]), Sampling::Uniform(2))
            .unwrap();
        assert!(matches!(
            check_gpu_limits(&batch),
            Err(Error::InvalidCurve {
                curve: 0,
                problem: CurveError::WeightRatioTooLarge { .. }
            })
        ));
        // Any magnitude is fine as long as the ratio is.
        let mut batch = CurveBatch::new();
        batch
            .push_flat(
                1,
                &[1e38, 1e-300],
                Some(&[1e300, 1e290]),
                Sampling::Uniform(2),
            )
            .unwrap();
        assert_eq!(check_gpu_limits(&batch), Ok(true));
        // The largest value that rounds to f32::MAX is accepted.
        let mut batch = CurveBatch::new();
        batch
            .push_flat(1, &[3.4028235677973362e38, 0.0], None, Sampling::Uniform(2))
            .unwrap();
        assert_eq!(check_gpu_limits(&batch), Ok(true));
        assert_eq!(3.4028235677973362e38f64 as f32, f32::MAX);
        let mut batch = CurveBatch::new();
        batch
            .push_flat(1, &[1e30, -1e30], Some(&[1.0, 1e6]), Sampling::Uniform(2))
            .unwrap();
        assert_eq!(check_gpu_limits(&batch), Ok(false));
    }

    #[test]
    fn kernel_scaling_keeps_2_to_the_a_a_normal_f32() {
        // Clamped so that 2^a stays a normal f32.
        let tiny = crate::BezierCurve::new(1, vec![1e-45, 0.0]).unwrap();
        let scaling = KernelScaling::of(&tiny.view());
        assert_eq!(scaling.coordinate_exponent, -126);
        assert!(scaling.output_scale().is_normal());
        let zero = crate::BezierCurve::new(2, vec![0.0; 4]).unwrap();
        assert_eq!(KernelScaling::of(&zero.view()).coordinate_exponent, 0);
    }
}
