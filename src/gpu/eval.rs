//! Dispatching the evaluation kernels: streamed (read back chunk by chunk
//! through reused buffers) or device-resident (one output buffer per chunk,
//! usable as a vertex buffer).

use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::layout::FloorInfo;
use super::pack::{
    check_gpu_limits, check_gpu_limits_in, workgroup_grid, ChunkPlanner, KernelScalar, PackedChunk,
    GPU_MAX_DEGREE, TIERS,
};
use super::shaders::{BindingKind, Kernel, Tier};
use super::Engine;
use crate::batch::{uniform_parameter, CurveBatch};
use crate::cpu::allocate_output;
use crate::curve::{binomial, Method};
use crate::error::Error;
use crate::eval::{
    clamp_or_refuse_non_finite, spans_of, CurveSpan, EvalOptions, Evaluated, OutputScalar,
};

/// The bind group layout of `kernel`, from its binding table.
pub(super) fn bind_group_layout(device: &wgpu::Device, kernel: Kernel) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = kernel
        .bindings()
        .iter()
        .enumerate()
        .map(|(binding, entry)| {
            let ty = match entry.kind {
                BindingKind::Uniform => wgpu::BufferBindingType::Uniform,
                BindingKind::StorageRead => wgpu::BufferBindingType::Storage { read_only: true },
                BindingKind::StorageReadWrite => {
                    wgpu::BufferBindingType::Storage { read_only: false }
                }
            };
            layout_entry(binding as u32, ty)
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(kernel.entry_point()),
        entries: &entries,
    })
}

/// A bind group of `kernel`'s layout from `(WGSL name, buffer)` pairs,
/// which must be its binding table's names in order: a mismatch is a bug
/// here, never a property of user data.
pub(super) fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    kernel: Kernel,
    buffers: &[(&str, &wgpu::Buffer)],
) -> wgpu::BindGroup {
    let names: Vec<&str> = buffers.iter().map(|(name, _)| *name).collect();
    let table: Vec<&str> = kernel.bindings().iter().map(|b| b.name).collect();
    assert_eq!(names, table, "bind group of {kernel:?}");
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(binding, (_, buffer))| wgpu::BindGroupEntry {
            binding: binding as u32,
            resource: buffer.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(kernel.entry_point()),
        layout,
        entries: &entries,
    })
}

pub(super) fn layout_entry(
    binding: u32,
    ty: wgpu::BufferBindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Rows 0..=GPU_MAX_DEGREE of Pascal's triangle, each value rounded once to f32.
pub(super) fn binomial_buffer(device: &wgpu::Device) -> wgpu::Buffer {
    let table: Vec<f32> = (0..=GPU_MAX_DEGREE)
        .flat_map(|n| (0..=n).map(move |i| binomial(n, i) as f32))
        .collect();
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("gputess binomials"),
        contents: bytemuck::cast_slice(&table),
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// The same rows in f64, where every binomial up to row 32 is exact.
pub(super) fn binomial_buffer_f64(device: &wgpu::Device) -> wgpu::Buffer {
    let table: Vec<f64> = (0..=GPU_MAX_DEGREE)
        .flat_map(|n| (0..=n).map(move |i| binomial(n, i)))
        .collect();
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("gputess binomials f64"),
        contents: bytemuck::cast_slice(&table),
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// Usage of every output buffer: written by compute, drawable, readable.
pub(super) const OUTPUT_USAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::VERTEX)
    .union(wgpu::BufferUsages::COPY_SRC);

/// Chunk size of streamed evaluation: the device buffers of one chunk (its
/// output and the staging copy) are what host memory holds beyond the result
/// itself on unified-memory devices, so they are kept small against large
/// outputs; the submissions this adds cost well under a millisecond each.
const STREAM_CHUNK_BYTES: u64 = 32 << 20;

/// Smallest chunk of streamed evaluation (below it, per-submission costs
/// dominate); between the two, chunks are an eighth of the output so that
/// reading back overlaps with evaluating.
const MIN_STREAM_CHUNK_BYTES: u64 = 4 << 20;

const STAGING_USAGE: wgpu::BufferUsages =
    wgpu::BufferUsages::MAP_READ.union(wgpu::BufferUsages::COPY_DST);

/// Smallest buffer we create: bindings of runtime-sized arrays of the
/// 32-byte `CurveHeader` need at least one element.
const MIN_BUFFER_BYTES: u64 = 32;

pub(super) fn bytes_of_len<T>(len: usize) -> u64 {
    ((len * std::mem::size_of::<T>()) as u64).max(MIN_BUFFER_BYTES)
}

/// One chunk's results kept on the device.
#[derive(Debug)]
pub struct DeviceChunk {
    /// Index of this chunk's first output point in the whole batch.
    pub first_point: usize,
    /// Output points in this chunk.
    pub point_count: usize,
    /// Index of this chunk's first output scalar in the whole batch.
    pub first_scalar: usize,
    /// Output scalars in this chunk (the first `4 * scalar_count` bytes of
    /// the buffers are meaningful).
    pub scalar_count: usize,
    /// Positions, f32, `dimension` per point; usage `STORAGE | VERTEX | COPY_SRC`.
    pub positions: wgpu::Buffer,
    /// Derivatives in the same layout, when requested.
    pub derivatives: Option<wgpu::Buffer>,
    bind_group: wgpu::BindGroup,
    /// Each tier's kernel (specialised to the chunk's shapes), for the
    /// tiers with tiles.
    pipelines: [Option<wgpu::ComputePipeline>; TIERS],
    grids: [(u32, u32); TIERS],
}

/// Results of a batch that stay on the device: one [`DeviceChunk`] per
/// chunk (a single one whenever the output fits one storage binding).
///
/// A batch of 2D curves yields buffers a render pass can bind directly as
/// `Float32x2` vertex buffers.
#[derive(Debug)]
pub struct DeviceEvaluation {
    engine: Engine,
    spans: Vec<CurveSpan>,
    /// Where each curve's explicit parameters start in `params` (for the
    /// messages of [`DeviceEvaluation::read_back`]).
    param_offsets: Vec<Option<usize>>,
    params: Vec<f64>,
    chunks: Vec<DeviceChunk>,
    total_scalars: usize,
}

impl DeviceEvaluation {
    /// The chunks, in output order.
    #[must_use]
    pub fn chunks(&self) -> &[DeviceChunk] {
        &self.chunks
    }

    /// Layout of every curve in the whole output.
    #[must_use]
    pub fn spans(&self) -> &[CurveSpan] {
        &self.spans
    }

    /// Runs the kernels again over the uploaded inputs and waits; used to
    /// time the device alone.
    ///
    /// # Errors
    /// [`Error::Device`] if the device fails.
    pub fn compute(&self) -> Result<(), Error> {
        self.run(false).map(drop)
    }

    /// [`DeviceEvaluation::compute`], returning the device's own time
    /// for it in seconds, from timestamps at the start of the first
    /// compute pass and the end of the last, where the device has
    /// timestamp queries ([`Engine::has_timestamp_queries`]); `None`
    /// elsewhere.
    ///
    /// # Errors
    /// As [`DeviceEvaluation::compute`].
    pub fn compute_timed(&self) -> Result<Option<f64>, Error> {
        self.run(true)
    }

    fn run(&self, timed: bool) -> Result<Option<f64>, Error> {
        let passes: Vec<Pass<'_>> = self
            .chunks
            .iter()
            .flat_map(|chunk| {
                chunk
                    .pipelines
                    .iter()
                    .zip(chunk.grids)
                    .filter_map(|(pipeline, grid)| {
                        pipeline.as_ref().map(|p| (p, &chunk.bind_group, grid))
                    })
            })
            .collect();
        self.engine
            .run_passes("running the kernels", &passes, timed)
    }

    /// Copies the results to the host.
    ///
    /// # Errors
    /// [`Error::Device`] if a copy or mapping fails;
    /// [`crate::CurveError::ResultOverflow`] naming the curve and sample
    /// of the first value past the f32 range (the device buffers hold
    /// infinity there).
    pub fn read_back(&self) -> Result<Evaluated<f32>, Error> {
        let _exclusive = self.engine.exclusive();
        let mut positions = allocate_output(self.total_scalars)?;
        let has_derivatives = self.chunks.first().is_some_and(|c| c.derivatives.is_some());
        let mut derivatives = has_derivatives
            .then(|| allocate_output(self.total_scalars))
            .transpose()?;
        self.engine.scoped("reading results back", || {
            for chunk in &self.chunks {
                let bytes = chunk.scalar_count as u64 * 4;
                self.engine
                    .read_buffer(&chunk.positions, bytes, &mut positions)?;
                if let (Some(src), Some(dst)) = (&chunk.derivatives, derivatives.as_mut()) {
                    self.engine.read_buffer(src, bytes, dst)?;
                }
            }
            Ok(())
        })?;
        Evaluated::from_spans(self.spans.clone(), positions, derivatives).check_finite_with(
            |curve, sample| match self.param_offsets[curve] {
                Some(first) => self.params[first + sample],
                None => uniform_parameter(sample, self.spans[curve].samples),
            },
        )
    }
}

/// The store-only kernel sized like an evaluation: the floor that an
/// output-bound kernel cannot beat on this device.
#[derive(Debug)]
pub struct StoreFloor {
    engine: Engine,
    pipeline: wgpu::ComputePipeline,
    dispatches: Vec<(wgpu::BindGroup, (u32, u32))>,
    _buffers: Vec<wgpu::Buffer>,
}

impl StoreFloor {
    /// Writes the bytes once and waits.
    ///
    /// # Errors
    /// [`Error::Device`] if the device fails.
    pub fn compute(&self) -> Result<(), Error> {
        self.run(false).map(drop)
    }

    /// [`StoreFloor::compute`], returning the device's time for it as
    /// [`DeviceEvaluation::compute_timed`] does.
    ///
    /// # Errors
    /// As [`StoreFloor::compute`].
    pub fn compute_timed(&self) -> Result<Option<f64>, Error> {
        self.run(true)
    }

    fn run(&self, timed: bool) -> Result<Option<f64>, Error> {
        let passes: Vec<Pass<'_>> = self
            .dispatches
            .iter()
            .map(|(bind_group, grid)| (&self.pipeline, bind_group, *grid))
            .collect();
        self.engine
            .run_passes("running the store floor", &passes, timed)
    }
}

/// Copies between two device buffers, sized like an evaluation's output
/// ([`Engine::copy_probe`]).
#[derive(Debug)]
pub struct CopyProbe {
    engine: Engine,
    source: wgpu::Buffer,
    target: wgpu::Buffer,
    /// Bytes of each copy (the buffers' size).
    piece: u64,
    /// Bytes copied in all by one [`CopyProbe::compute`].
    bytes: u64,
}

impl CopyProbe {
    /// Copies the bytes once, in one submission of `ceil(bytes / piece)`
    /// copies, and waits.
    ///
    /// # Errors
    /// [`Error::Device`] if the device fails.
    pub fn compute(&self) -> Result<(), Error> {
        let engine = &self.engine;
        let _exclusive = engine.exclusive();
        engine.scoped("copying between device buffers", || {
            let mut encoder = engine.device().create_command_encoder(&Default::default());
            let mut left = self.bytes;
            while left > 0 {
                let size = left
                    .min(self.piece)
                    .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
                encoder.copy_buffer_to_buffer(&self.source, 0, &self.target, 0, size);
                left = left.saturating_sub(size);
            }
            engine.queue().submit([encoder.finish()]);
            engine.wait()
        })
    }
}

/// One compute pass: a pipeline over a grid of workgroups.
type Pass<'a> = (&'a wgpu::ComputePipeline, &'a wgpu::BindGroup, (u32, u32));

/// Ticks of one timestamp query, in the 8 bytes a query resolves to.
const TIMESTAMP_BYTES: u64 = 8;

/// Each tier's kernel over its range of the chunk's tiles.
fn encode_chunk(
    encoder: &mut wgpu::CommandEncoder,
    pipelines: &[Option<wgpu::ComputePipeline>; TIERS],
    bind_group: &wgpu::BindGroup,
    grids: [(u32, u32); TIERS],
) {
    for (pipeline, grid) in pipelines.iter().zip(grids) {
        if let Some(pipeline) = pipeline {
            encode_dispatch(encoder, pipeline, bind_group, grid);
        }
    }
}

pub(super) fn encode_dispatch(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind_group: &wgpu::BindGroup,
    grid: (u32, u32),
) {
    encode_timed_dispatch(encoder, pipeline, bind_group, grid, None);
}

/// [`encode_dispatch`], writing `timestamps` at the pass's start or end.
fn encode_timed_dispatch(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind_group: &wgpu::BindGroup,
    (x, y): (u32, u32),
    timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    if x == 0 || y == 0 {
        return;
    }
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("gputess"),
        timestamp_writes: timestamps,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    pass.dispatch_workgroups(x, y, 1);
}

/// The input buffers of one chunk.
struct ChunkInputs {
    info: wgpu::Buffer,
    headers: wgpu::Buffer,
    coords: wgpu::Buffer,
    params: wgpu::Buffer,
    tiles: wgpu::Buffer,
}

/// Buffers reused across the chunks of a streamed evaluation; each grows
/// when a chunk needs more than it holds.
#[derive(Default)]
struct StreamBuffers {
    inputs: Option<(ChunkInputs, [u64; 4])>,
    positions: Option<wgpu::Buffer>,
    derivatives: Option<wgpu::Buffer>,
    staging: Option<wgpu::Buffer>,
    staging_derivatives: Option<wgpu::Buffer>,
}

/// A chunk's results, written (to the output buffers themselves, with
/// zero-copy readback, else to staging copies) by `submission`, not yet read.
struct PendingReadback {
    staging: wgpu::Buffer,
    staging_derivatives: Option<wgpu::Buffer>,
    /// Where the chunk's results start in the whole output.
    first_scalar: usize,
    bytes: u64,
    submission: wgpu::SubmissionIndex,
}

/// Where streamed evaluation puts each chunk's results: appended to new
/// vectors, or copied into the caller's arrays at the chunk's place.
enum StreamOutput<'o, S> {
    Append(Vec<S>, Option<Vec<S>>),
    Into(&'o mut [S], Option<&'o mut [S]>),
}

impl<S: Pod> StreamOutput<'_, S> {
    /// Puts the values in `bytes`, output scalars from `first_scalar` on,
    /// of the positions (`array` 0) or the derivatives (1).
    fn put_bytes(&mut self, array: usize, first_scalar: usize, bytes: &[u8]) {
        match bytemuck::try_cast_slice(bytes) {
            Ok(values) => self.put(array, first_scalar, values),
            // A mapping aligned to less than an f64: copy it first.
            Err(_) => self.put(array, first_scalar, &bytemuck::pod_collect_to_vec(bytes)),
        }
    }

    /// Puts `values`, output scalars from `first_scalar` on, of the
    /// positions (`array` 0) or the derivatives (1).
    fn put(&mut self, array: usize, first_scalar: usize, values: &[S]) {
        match (self, array) {
            (StreamOutput::Append(positions, _), 0) => positions.extend_from_slice(values),
            (StreamOutput::Append(_, Some(derivatives)), _) => {
                derivatives.extend_from_slice(values);
            }
            (StreamOutput::Into(positions, _), 0) => {
                positions[first_scalar..first_scalar + values.len()].copy_from_slice(values);
            }
            (StreamOutput::Into(_, Some(derivatives)), _) => {
                derivatives[first_scalar..first_scalar + values.len()].copy_from_slice(values);
            }
            (_, _) => {}
        }
    }
}

impl Engine {
    /// Evaluates every curve of `batch` on the GPU and reads the results
    /// back; the output layout is that of [`crate::cpu::evaluate`].
    ///
    /// The batch is streamed in chunks of at most 32 MiB of output (an
    /// eighth of the output, 4 MiB at least), through two sets of buffers
    /// reused throughout: the host reads chunk `k` back while the device
    /// evaluates chunk `k + 1`. Host memory stays near the output size plus
    /// four chunk buffers.
    ///
    /// ```no_run
    /// use gputess::{gpu::Engine, CurveBatch, EvalOptions, Sampling};
    /// let engine = Engine::new()?;
    /// let mut batch = CurveBatch::new();
    /// batch.push_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]], None, Sampling::Uniform(64))?;
    /// let out = engine.evaluate(&batch, &EvalOptions::new())?;
    /// assert_eq!(out.curve_positions(0).len(), 64 * 2);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// Before any work is done: [`Error::InvalidCurve`] for curves the f32
    /// kernels cannot take (degree over [`super::GPU_MAX_DEGREE`],
    /// coordinates past [`super::GPU_MAX_MAGNITUDE`], weight ratios past
    /// [`super::GPU_MAX_WEIGHT_RATIO`]), [`Error::OutputTooLarge`] over
    /// [`EvalOptions::output_cap`]. After: [`crate::CurveError::ResultOverflow`]
    /// naming the curve and sample of a result past f32;
    /// [`Error::Device`], [`Error::DeviceOutOfMemory`] or
    /// [`Error::DeviceLost`] if the device fails.
    pub fn evaluate(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
    ) -> Result<Evaluated<f32>, Error> {
        let may_overflow = check_gpu_limits(batch)?;
        self.check_method(batch, options)?;
        self.evaluate_new(batch, options, may_overflow)
    }

    /// [`Engine::evaluate`] into the caller's arrays, laid out as
    /// [`Evaluated::positions`] and [`Evaluated::derivatives`]: arrays
    /// reused from call to call spare the host the fresh pages of a new
    /// result (on a software rasteriser, about a fifth of a large call).
    /// Pass `derivatives` to get them; `options.derivatives` is ignored.
    ///
    /// ```no_run
    /// use gputess::{gpu::Engine, CurveBatch, EvalOptions, Sampling};
    /// let engine = Engine::new()?;
    /// let mut batch = CurveBatch::new();
    /// batch.push_points(&[[0.0, 0.0], [1.0, 2.0], [4.0, 0.0]], None, Sampling::Uniform(16))?;
    /// let mut positions = vec![0.0f32; batch.total_scalars()];
    /// engine.evaluate_into(&batch, &EvalOptions::new(), &mut positions, None)?;
    /// assert_eq!(positions[30..32], [4.0, 0.0]);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// As [`Engine::evaluate`], and [`Error::InvalidOption`] when an
    /// array's length is not [`CurveBatch::total_scalars`]. After an error
    /// the arrays hold partial results. [`EvalOptions::max_output_bytes`]
    /// does not apply: it caps what a call allocates, and this one
    /// allocates nothing for its output.
    pub fn evaluate_into(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        positions: &mut [f32],
        derivatives: Option<&mut [f32]>,
    ) -> Result<(), Error> {
        crate::cpu::check_output_lengths(batch, positions, derivatives.as_deref())?;
        let options = options.with_derivatives(derivatives.is_some());
        let may_overflow = check_gpu_limits(batch)?;
        self.check_method(batch, &options)?;
        self.evaluate_into_arrays(batch, &options, may_overflow, positions, derivatives)
    }

    /// Streams `batch` into new arrays (within `options`' output cap),
    /// then, where `may_overflow`, refuses results past `S`'s range.
    fn evaluate_new<S: KernelScalar + OutputScalar>(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        may_overflow: bool,
    ) -> Result<Evaluated<S>, Error> {
        options.check_output_size::<S>(batch)?;
        let total = batch.total_scalars();
        let mut output = StreamOutput::Append(
            allocate_output(total)?,
            options
                .derivatives
                .then(|| allocate_output(total))
                .transpose()?,
        );
        self.stream(batch, options, &mut output)?;
        let StreamOutput::Append(positions, derivatives) = output else {
            unreachable!("the output was built as appended vectors")
        };
        let result = Evaluated::new(batch, positions, derivatives);
        if may_overflow {
            result.check_finite(batch)
        } else {
            Ok(result)
        }
    }

    /// Streams `batch` into the caller's arrays, then, where
    /// `may_overflow`, refuses results past `S`'s range.
    fn evaluate_into_arrays<S: KernelScalar + OutputScalar>(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        may_overflow: bool,
        positions: &mut [S],
        derivatives: Option<&mut [S]>,
    ) -> Result<(), Error> {
        let mut output = StreamOutput::Into(positions, derivatives);
        self.stream(batch, options, &mut output)?;
        if may_overflow {
            let StreamOutput::Into(positions, derivatives) = output else {
                unreachable!("the output was built as the caller's arrays")
            };
            clamp_or_refuse_non_finite(&spans_of(batch), positions, derivatives.as_deref(), batch)?;
        }
        Ok(())
    }

    /// [`Engine::evaluate`] in f64, on devices with `SHADER_F64`
    /// ([`Engine::has_f64`]): the same layout and sampling, every value
    /// computed in f64 by the kernels of `options.method` (de Casteljau or
    /// Bernstein) of the low, medium and high tiers (registers, degrees 0
    /// to 15) and the general one (local arrays, degrees 16 to 32; no
    /// specialised pipelines). Uniform parameters are [`super::kernel_parameter_f64`];
    /// curves are scaled by powers of two as for the f32 kernels, so the
    /// bounds of [`super::accuracy::error_bounds_f64_kernels`] hold.
    ///
    /// ```no_run
    /// use gputess::{gpu::Engine, CurveBatch, EvalOptions, Sampling};
    /// let engine = Engine::new()?;
    /// let mut batch = CurveBatch::new();
    /// batch.push_points(&[[0.0, 0.0], [1.0, 3.0], [3.0, 0.0]], None, Sampling::Uniform(3))?;
    /// if engine.has_f64() {
    ///     let out = engine.evaluate_f64(&batch, &EvalOptions::new())?;
    ///     assert_eq!(out.curve_positions(0), &[0.0, 0.0, 1.25, 1.5, 3.0, 0.0]);
    /// }
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::F64Unavailable`] without `SHADER_F64`;
    /// [`Error::InvalidOption`] for [`Method::CompensatedDeCasteljau`]
    /// (f64 kernels are not compensated); otherwise as
    /// [`Engine::evaluate`], with the f32 kernels' limits on the degree and
    /// the weight ratio but any finite coordinate, and
    /// [`crate::CurveError::ResultOverflow`] for a result past f64.
    pub fn evaluate_f64(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
    ) -> Result<Evaluated<f64>, Error> {
        let may_overflow = self.check_f64(batch, options)?;
        self.evaluate_new(batch, options, may_overflow)
    }

    /// [`Engine::evaluate_f64`] into the caller's arrays, as
    /// [`Engine::evaluate_into`] does for f32.
    ///
    /// # Errors
    /// As [`Engine::evaluate_f64`], and [`Error::InvalidOption`] when an
    /// array's length is not [`CurveBatch::total_scalars`].
    pub fn evaluate_into_f64(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        positions: &mut [f64],
        derivatives: Option<&mut [f64]>,
    ) -> Result<(), Error> {
        crate::cpu::check_output_lengths(batch, positions, derivatives.as_deref())?;
        let options = options.with_derivatives(derivatives.is_some());
        let may_overflow = self.check_f64(batch, &options)?;
        self.evaluate_into_arrays(batch, &options, may_overflow, positions, derivatives)
    }

    /// What the f64 kernels take: a device with `SHADER_F64`, a method
    /// they have, the f32 kernels' degree and weight-ratio limits (any
    /// finite coordinate); whether a result may pass f64's range.
    fn check_f64(&self, batch: &CurveBatch, options: &EvalOptions) -> Result<bool, Error> {
        if !self.has_f64() {
            return Err(Error::F64Unavailable {
                adapter: self.describe(),
            });
        }
        if options.method == Method::CompensatedDeCasteljau {
            return Err(Error::InvalidOption {
                option: "--method",
                reason: "compensated-de-casteljau: the GPU's f64 kernels are de-casteljau and \
                         bernstein (plain f64 is about as accurate as compensated f32); \
                         --backend cpu computes compensated f64"
                    .into(),
            });
        }
        check_gpu_limits_in::<f64>(batch)
    }

    /// Streams `batch` through the device chunk by chunk into `output`,
    /// computing in `S` (the f32 kernels, or the f64 ones).
    fn stream<S: KernelScalar>(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
        output: &mut StreamOutput<'_, S>,
    ) -> Result<(), Error> {
        let _exclusive = self.exclusive();
        let total = batch.total_scalars();
        let scalar_bytes = std::mem::size_of::<S>() as u64;
        // Two sets of buffers: the host reads chunk k back while the device
        // evaluates chunk k + 1.
        let chunk_bytes =
            (total as u64 * scalar_bytes / 8).clamp(MIN_STREAM_CHUNK_BYTES, STREAM_CHUNK_BYTES);
        let mut slots = [StreamBuffers::default(), StreamBuffers::default()];
        let mut pending: Option<PendingReadback> = None;
        let mut planner = self.planner::<S>(batch, chunk_bytes, options);
        // One packing scratch for every chunk: its arrays are copied to
        // the device as soon as they are packed.
        let mut chunk = PackedChunk::<S>::empty();
        let mut k = 0;
        while planner.pack_into(&mut chunk) {
            let slot = &mut slots[k % 2];
            k += 1;
            let out_bytes = chunk.scalar_count as u64 * scalar_bytes;
            // Built outside the error scopes, which must be popped in order.
            let pipelines = self.eval_pipelines(options, &chunk.shapes, &chunk.grids, S::F64)?;
            let scope = self.push_scopes();
            let device = &self.inner.device;
            let inputs = self.stream_inputs(slot, &chunk);
            // With zero-copy readback the output buffers are mapped directly;
            // otherwise they are copied into staging buffers first.
            let zero_copy = self.inner.zero_copy_readback;
            let output_usage = if zero_copy {
                OUTPUT_USAGE | wgpu::BufferUsages::MAP_READ
            } else {
                OUTPUT_USAGE
            };
            let pos = grow(
                device,
                &mut slot.positions,
                out_bytes,
                output_usage,
                "positions",
            );
            // Bound but never written when WITH_DERIVATIVES is false.
            let der_bytes = if options.derivatives {
                out_bytes
            } else {
                scalar_bytes
            };
            let der = grow(
                device,
                &mut slot.derivatives,
                der_bytes,
                output_usage,
                "derivatives",
            );
            let binomials = match (S::F64, &self.inner.binomials_f64) {
                (true, Some(table)) => table,
                _ => &self.inner.binomials,
            };
            let bind_group = self.eval_bind_group(&inputs, binomials, &pos, &der);
            let mut encoder = device.create_command_encoder(&Default::default());
            encode_chunk(&mut encoder, &pipelines, &bind_group, chunk.grids);
            let (staging, staging_derivatives) = if zero_copy {
                (pos.clone(), options.derivatives.then(|| der.clone()))
            } else {
                let staging = grow(
                    device,
                    &mut slot.staging,
                    out_bytes,
                    STAGING_USAGE,
                    "staging",
                );
                let staging_derivatives = options.derivatives.then(|| {
                    grow(
                        device,
                        &mut slot.staging_derivatives,
                        out_bytes,
                        STAGING_USAGE,
                        "staging",
                    )
                });
                if out_bytes > 0 {
                    encoder.copy_buffer_to_buffer(&pos, 0, &staging, 0, out_bytes);
                    if let Some(target) = &staging_derivatives {
                        encoder.copy_buffer_to_buffer(&der, 0, target, 0, out_bytes);
                    }
                }
                (staging, staging_derivatives)
            };
            let submission = self.inner.queue.submit([encoder.finish()]);
            self.pop_scopes(scope, "evaluating a chunk")?;
            let this = PendingReadback {
                staging,
                staging_derivatives,
                first_scalar: chunk.first_scalar,
                bytes: out_bytes,
                submission,
            };
            if let Some(previous) = pending.replace(this) {
                self.scoped("reading a chunk back", || {
                    self.finish_readback(previous, output)
                })?;
            }
        }
        if let Some(last) = pending {
            self.scoped("reading the last chunk back", || {
                self.finish_readback(last, output)
            })?;
        }
        Ok(())
    }

    /// Evaluates `batch` and keeps the results on the device, one output
    /// buffer per chunk (usage `STORAGE | VERTEX | COPY_SRC`).
    ///
    /// # Errors
    /// As [`Engine::evaluate`].
    pub fn evaluate_on_device(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
    ) -> Result<DeviceEvaluation, Error> {
        let evaluation = self.upload(batch, options)?;
        evaluation.compute()?;
        Ok(evaluation)
    }

    /// Uploads `batch` and allocates its outputs without running the
    /// kernels; [`DeviceEvaluation::compute`] runs them.
    ///
    /// # Errors
    /// As [`Engine::evaluate`].
    pub fn upload(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
    ) -> Result<DeviceEvaluation, Error> {
        check_gpu_limits(batch)?;
        options.check_output_size::<f32>(batch)?;
        self.check_method(batch, options)?;
        let _exclusive = self.exclusive();
        let scope = self.push_scopes();
        let device = &self.inner.device;
        let mut chunks = Vec::new();
        for chunk in self.planner::<f32>(batch, u64::MAX, options) {
            let pipelines = match self.eval_pipelines(options, &chunk.shapes, &chunk.grids, false) {
                Ok(pipelines) => pipelines,
                Err(e) => {
                    // The scopes must be popped, in order, before leaving.
                    self.pop_scopes(scope, "uploading a batch")?;
                    return Err(e);
                }
            };
            let inputs = self.create_inputs(&chunk);
            let out_bytes = bytes_of_len::<f32>(chunk.scalar_count);
            let output = |label| create_buffer(device, out_bytes, OUTPUT_USAGE, label);
            let positions = output("gputess positions");
            let derivatives = options.derivatives.then(|| output("gputess derivatives"));
            let unused;
            let der = match &derivatives {
                Some(d) => d,
                None => {
                    unused = create_buffer(device, 4, OUTPUT_USAGE, "unused derivatives");
                    &unused
                }
            };
            let bind_group = self.eval_bind_group(&inputs, &self.inner.binomials, &positions, der);
            chunks.push(DeviceChunk {
                first_point: chunk.first_point,
                point_count: chunk.point_count,
                first_scalar: chunk.first_scalar,
                scalar_count: chunk.scalar_count,
                positions,
                derivatives,
                bind_group,
                pipelines,
                grids: chunk.grids,
            });
        }
        self.pop_scopes(scope, "uploading a batch")?;
        Ok(DeviceEvaluation {
            engine: self.clone(),
            spans: spans_of(batch),
            param_offsets: batch.entries().iter().map(|e| e.param_offset).collect(),
            params: batch.raw_params().to_vec(),
            chunks,
            total_scalars: batch.total_scalars(),
        })
    }

    /// Prepares the store-only kernel for `points` points of `dimension`
    /// scalars, chunked like an evaluation.
    ///
    /// # Errors
    /// [`Error::Device`] if the buffers cannot be created.
    pub fn store_floor(&self, points: usize, dimension: usize) -> Result<StoreFloor, Error> {
        let _exclusive = self.exclusive();
        let dimension = dimension.clamp(1, 4);
        let pipeline =
            self.specialised_pipeline(Kernel::StoreFloor, false, Some(dimension as u32))?;
        let scope = self.push_scopes();
        let device = &self.inner.device;
        let per_chunk = (self.inner.max_chunk_bytes as usize / (4 * dimension)).max(1);
        let mut dispatches = Vec::new();
        let mut buffers = Vec::new();
        let mut done = 0;
        while done < points {
            let count = per_chunk.min(points - done);
            let output = create_buffer(
                device,
                bytes_of_len::<f32>(count * dimension),
                OUTPUT_USAGE,
                "floor",
            );
            let tiles = count.div_ceil(super::TILE_POINTS);
            let (x, y) = workgroup_grid(tiles, self.inner.max_workgroups_per_dimension);
            let info = FloorInfo {
                point_count: count as u32,
                workgroups_x: x,
                dimension: dimension as u32,
                _padding: 0,
            };
            let info = self.init_buffer(&[info], wgpu::BufferUsages::UNIFORM, "floor info");
            let bind_group = bind_group(
                device,
                &self.inner.floor_layout,
                Kernel::StoreFloor,
                &[("info", &info), ("output", &output)],
            );
            dispatches.push((bind_group, (x, y)));
            buffers.push(output);
            done += count;
        }
        self.pop_scopes(scope, "preparing the store floor")?;
        Ok(StoreFloor {
            engine: self.clone(),
            pipeline,
            dispatches,
            _buffers: buffers,
        })
    }

    /// Buffer-to-buffer copies of `bytes` in all, through two device
    /// buffers of at most one chunk ([`Engine::max_chunk_bytes`]): the
    /// device's copy bandwidth, against which a kernel that keeps its
    /// results on the device is measured (each byte copied is read once
    /// and written once).
    ///
    /// # Errors
    /// [`Error::Device`] or [`Error::DeviceOutOfMemory`] if the buffers
    /// cannot be made.
    pub fn copy_probe(&self, bytes: u64) -> Result<CopyProbe, Error> {
        let _exclusive = self.exclusive();
        let piece = bytes
            .min(self.inner.max_chunk_bytes)
            .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT)
            .max(wgpu::COPY_BUFFER_ALIGNMENT);
        let scope = self.push_scopes();
        let device = &self.inner.device;
        let source = create_buffer(device, piece, OUTPUT_USAGE, "copy source");
        let target = create_buffer(
            device,
            piece,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            "copy target",
        );
        self.pop_scopes(scope, "preparing the copy probe")?;
        Ok(CopyProbe {
            engine: self.clone(),
            source,
            target,
            piece,
            bytes,
        })
    }

    /// Runs the compensated self-test before the first compensated
    /// evaluation (outside any exclusive section: the test evaluates).
    fn check_method(&self, batch: &CurveBatch, options: &EvalOptions) -> Result<(), Error> {
        if options.method == Method::CompensatedDeCasteljau && !options.self_test {
            self.compensated_arithmetic()?;
            self.check_compensated_shapes(batch, options)?;
        }
        Ok(())
    }

    /// Runs [`compensated_shape_check`] once per engine for each curve
    /// shape (and derivative setting) that `batch` would run a
    /// specialised compensated kernel for; a shape that fails keeps the
    /// generic kernels, which the self-test checked. Checks run one at a
    /// time, so that callers arriving together check a new shape once.
    ///
    /// # Errors
    /// Whatever running a check returns (then nothing is recorded).
    fn check_compensated_shapes(
        &self,
        batch: &CurveBatch,
        options: &EvalOptions,
    ) -> Result<(), Error> {
        let shapes = self
            .planner::<f32>(batch, u64::MAX, options)
            .find_batch_shapes();
        let recorded = |key| {
            self.inner
                .compensated_shapes
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .contains_key(&key)
        };
        for shape in shapes.into_iter().flatten() {
            let key = (shape, options.derivatives);
            if recorded(key) {
                continue;
            }
            // The map itself is never held during a check: evaluations on
            // other threads read it while holding the GL lock, which the
            // check's own evaluation takes.
            let _one_at_a_time = self
                .inner
                .compensated_checks
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if !recorded(key) {
                let passed = compensated_shape_check(self, shape, options.derivatives)?;
                self.inner
                    .compensated_shapes
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .insert(key, passed);
            }
        }
        Ok(())
    }

    /// Whether the compensated kernel specialised to `shape` passed its check.
    fn compensated_shape_passed(&self, shape: u32, derivatives: bool) -> bool {
        self.inner
            .compensated_shapes
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .get(&(shape, derivatives))
            .copied()
            .unwrap_or(false)
    }

    /// Runs TwoSum and TwoProduct on the device over `pairs` and returns,
    /// per pair, TwoSum's value and error, then TwoProduct's.
    pub(crate) fn error_free_transformations(&self, pairs: &[[f32; 2]]) -> Result<Vec<f32>, Error> {
        let kernel = Kernel::CompensationSelfTest;
        let pipeline = self.pipeline(kernel, false)?;
        let _exclusive = self.exclusive();
        self.scoped("running the compensation self-test", || {
            let storage = wgpu::BufferUsages::STORAGE;
            let zeros = [0u32; 64];
            let chunk = self.init_buffer(
                &[super::layout::ChunkInfo::zeroed()],
                wgpu::BufferUsages::UNIFORM,
                "self-test chunk",
            );
            let unused = self.init_buffer(&zeros, storage, "self-test unused");
            let inputs = self.init_buffer(pairs, storage, "self-test pairs");
            let bytes = bytes_of_len::<f32>(4 * pairs.len());
            let output = create_buffer(&self.inner.device, bytes, OUTPUT_USAGE, "self-test output");
            let spare = create_buffer(&self.inner.device, 64, OUTPUT_USAGE, "self-test spare");
            let bind_group = bind_group(
                &self.inner.device,
                &self.inner.eval_layout,
                kernel,
                &[
                    ("chunk", &chunk),
                    ("headers", &unused),
                    ("coords", &inputs),
                    ("params", &unused),
                    ("tiles", &unused),
                    ("binomials", &self.inner.binomials),
                    ("positions", &output),
                    ("derivatives", &spare),
                ],
            );
            let mut encoder = self
                .inner
                .device
                .create_command_encoder(&Default::default());
            let groups = pairs.len().div_ceil(super::WORKGROUP_SIZE) as u32;
            encode_dispatch(&mut encoder, &pipeline, &bind_group, (groups, 1));
            self.inner.queue.submit([encoder.finish()]);
            let mut out = Vec::with_capacity(4 * pairs.len());
            self.read_buffer(&output, bytes, &mut out)?;
            Ok(out)
        })
    }

    /// The low, medium, high and general kernels of `options.method` for
    /// a chunk whose tiers have the workgroup `grids` and the curve
    /// `shapes` (see [`PackedChunk::grids`] and [`PackedChunk::shapes`]),
    /// built only for tiers with tiles (`None` for the others): a tier of
    /// one shape runs a pipeline specialised to it, unless `options` rule
    /// that out. A compensated
    /// kernel is specialised only to a shape whose check passed
    /// ([`Engine::check_compensated_shapes`]): its error terms rely on the
    /// compiler keeping every operation, whatever constants it sees. With
    /// `f64`, the f64 kernels of the same tiers.
    fn eval_pipelines(
        &self,
        options: &EvalOptions,
        shapes: &[Option<u32>; TIERS],
        grids: &[(u32, u32); TIERS],
        f64: bool,
    ) -> Result<[Option<wgpu::ComputePipeline>; TIERS], Error> {
        let compensated = options.method == Method::CompensatedDeCasteljau;
        let mut pipelines: [Option<wgpu::ComputePipeline>; TIERS] = Default::default();
        for tier in Tier::ALL {
            let (x, y) = grids[tier.index()];
            if x == 0 || y == 0 {
                // Nothing to dispatch, nothing to build: a batch of cubics
                // never waits for the general tier's kernel.
                continue;
            }
            let shape = shapes[tier.index()].filter(|&shape| {
                !compensated
                    || options.self_test
                    || self.compensated_shape_passed(shape, options.derivatives)
            });
            let kernel_tier = match tier {
                // Specialised, the general tier keeps its control points
                // in registers (the wide kernels; see `gpu::registers`).
                Tier::General if shape.is_some() => Tier::Wide,
                // The compensated method has no high kernel (see
                // `planner`): the general one takes those tiles.
                Tier::High if compensated => Tier::General,
                other => other,
            };
            let method = options.method;
            let kernel = if f64 {
                Kernel::EvalF64 {
                    method,
                    tier: kernel_tier,
                }
            } else {
                Kernel::Eval {
                    method,
                    tier: kernel_tier,
                }
            };
            pipelines[tier.index()] =
                Some(self.specialised_pipeline(kernel, options.derivatives, shape)?);
        }
        Ok(pipelines)
    }

    /// Chunks of at most `max_bytes` per array (and the engine's limit),
    /// laid out for the kernels in `S`.
    fn planner<'a, S: KernelScalar>(
        &self,
        batch: &'a CurveBatch,
        max_bytes: u64,
        options: &EvalOptions,
    ) -> ChunkPlanner<'a> {
        let method = options.method;
        // The planner counts 4-byte scalars.
        let widening = std::mem::size_of::<S>() as u64 / 4;
        let planner = ChunkPlanner::new(
            batch,
            self.inner.max_chunk_bytes.min(max_bytes) / widening,
            self.inner.max_workgroups_per_dimension,
        )
        .specialising(method, options.specialise_from_work);
        if S::F64 {
            return planner.for_f64_kernels();
        }
        // The compensated kernels have a low and a medium tier in
        // registers, then the general one: a high tier in registers with a
        // run-time degree would run the degree-15 triangles for a curve of
        // degree 8, and take seconds to build on lavapipe.
        if method == Method::CompensatedDeCasteljau {
            planner.without_high_tier()
        } else {
            planner
        }
    }

    pub(super) fn init_buffer<T: Pod>(
        &self,
        data: &[T],
        usage: wgpu::BufferUsages,
        label: &str,
    ) -> wgpu::Buffer {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        if bytes.len() as u64 >= MIN_BUFFER_BYTES {
            self.inner
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytes,
                    usage,
                })
        } else {
            let buffer = create_buffer(
                &self.inner.device,
                MIN_BUFFER_BYTES,
                usage | wgpu::BufferUsages::COPY_DST,
                label,
            );
            if !bytes.is_empty() {
                self.inner.queue.write_buffer(&buffer, 0, bytes);
            }
            buffer
        }
    }

    fn create_inputs(&self, chunk: &PackedChunk) -> ChunkInputs {
        let storage = wgpu::BufferUsages::STORAGE;
        ChunkInputs {
            info: self.init_buffer(&[chunk.info], wgpu::BufferUsages::UNIFORM, "chunk info"),
            headers: self.init_buffer(&chunk.headers, storage, "headers"),
            coords: self.init_buffer(&chunk.coords, storage, "coords"),
            params: self.init_buffer(&chunk.params, storage, "params"),
            tiles: self.init_buffer(&chunk.tiles, storage, "workgroup first curve"),
        }
    }

    /// Writes a chunk's inputs into the reused buffers, growing them as needed.
    fn stream_inputs<S: KernelScalar>(
        &self,
        buffers: &mut StreamBuffers,
        chunk: &PackedChunk<S>,
    ) -> ChunkInputs {
        let needed = [
            bytes_of_len::<super::layout::CurveHeader>(chunk.headers.len()),
            bytes_of_len::<S>(chunk.coords.len()),
            bytes_of_len::<S>(chunk.params.len()),
            bytes_of_len::<super::layout::Tile>(chunk.tiles.len()),
        ];
        let fits = buffers
            .inputs
            .as_ref()
            .is_some_and(|(_, have)| have.iter().zip(&needed).all(|(h, n)| h >= n));
        if !fits {
            let device = &self.inner.device;
            let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
            let inputs = ChunkInputs {
                info: create_buffer(
                    device,
                    std::mem::size_of::<super::layout::ChunkInfo>() as u64,
                    wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    "chunk info",
                ),
                headers: create_buffer(device, needed[0], usage, "headers"),
                coords: create_buffer(device, needed[1], usage, "coords"),
                params: create_buffer(device, needed[2], usage, "params"),
                tiles: create_buffer(device, needed[3], usage, "workgroup first curve"),
            };
            buffers.inputs = Some((inputs, needed));
        }
        let Some((inputs, _)) = buffers.inputs.as_ref() else {
            unreachable!("inputs were just created")
        };
        let queue = &self.inner.queue;
        queue.write_buffer(&inputs.info, 0, bytemuck::bytes_of(&chunk.info));
        queue.write_buffer(&inputs.headers, 0, bytemuck::cast_slice(&chunk.headers));
        queue.write_buffer(&inputs.coords, 0, bytemuck::cast_slice(&chunk.coords));
        queue.write_buffer(&inputs.params, 0, bytemuck::cast_slice(&chunk.params));
        queue.write_buffer(&inputs.tiles, 0, bytemuck::cast_slice(&chunk.tiles));
        ChunkInputs {
            info: inputs.info.clone(),
            headers: inputs.headers.clone(),
            coords: inputs.coords.clone(),
            params: inputs.params.clone(),
            tiles: inputs.tiles.clone(),
        }
    }

    fn eval_bind_group(
        &self,
        inputs: &ChunkInputs,
        binomials: &wgpu::Buffer,
        positions: &wgpu::Buffer,
        derivatives: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        bind_group(
            &self.inner.device,
            &self.inner.eval_layout,
            Kernel::Eval {
                method: Method::DeCasteljau,
                tier: Tier::General,
            },
            &[
                ("chunk", &inputs.info),
                ("headers", &inputs.headers),
                ("coords", &inputs.coords),
                ("params", &inputs.params),
                ("tiles", &inputs.tiles),
                ("binomials", binomials),
                ("positions", positions),
                ("derivatives", derivatives),
            ],
        )
    }

    /// Waits for `pending.submission` and puts its staging buffers into `output`.
    fn finish_readback<S: Pod>(
        &self,
        pending: PendingReadback,
        output: &mut StreamOutput<'_, S>,
    ) -> Result<(), Error> {
        let buffers: Vec<&wgpu::Buffer> = std::iter::once(&pending.staging)
            .chain(pending.staging_derivatives.as_ref())
            .collect();
        self.with_mapped(
            &buffers,
            pending.bytes,
            Some(pending.submission),
            |k, bytes| {
                output.put_bytes(k, pending.first_scalar, bytes);
            },
        )
    }

    /// Reads the first `bytes` of a `COPY_SRC` buffer onto the end of `out`.
    pub(super) fn read_buffer<T: Pod>(
        &self,
        src: &wgpu::Buffer,
        bytes: u64,
        out: &mut Vec<T>,
    ) -> Result<(), Error> {
        if bytes == 0 {
            return Ok(());
        }
        let staging = create_buffer(&self.inner.device, bytes, STAGING_USAGE, "staging");
        let mut encoder = self
            .inner
            .device
            .create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(src, 0, &staging, 0, bytes);
        let submission = self.inner.queue.submit([encoder.finish()]);
        self.map_and_append(vec![(&staging, out)], bytes, Some(submission))
    }

    /// Copies a `width` x `height` block of `texture` (4 bytes a texel,
    /// from its top-left corner) to the host, rows tightly packed. The copy
    /// pads rows to `COPY_BYTES_PER_ROW_ALIGNMENT` (256 bytes); the padding
    /// is dropped here.
    pub(crate) fn read_texture_rgba8(
        &self,
        texture: &wgpu::Texture,
        width: u32,
        height: u32,
    ) -> Result<Vec<u8>, Error> {
        let row = u64::from(width) * 4;
        let padded_row = row.next_multiple_of(u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT));
        let bytes = padded_row * u64::from(height);
        let staging = create_buffer(&self.inner.device, bytes, STAGING_USAGE, "image staging");
        let mut encoder = self
            .inner
            .device
            .create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row as u32),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        let submission = self.inner.queue.submit([encoder.finish()]);
        let mut padded: Vec<u8> = Vec::new();
        self.map_and_append(vec![(&staging, &mut padded)], bytes, Some(submission))?;
        let mut pixels = Vec::with_capacity((row * u64::from(height)) as usize);
        for line in padded.chunks_exact(padded_row as usize) {
            pixels.extend_from_slice(&line[..row as usize]);
        }
        Ok(pixels)
    }

    /// Maps the first `bytes` of each staging buffer once `after` has
    /// completed and appends them to their output.
    fn map_and_append<T: Pod>(
        &self,
        mut reads: Vec<(&wgpu::Buffer, &mut Vec<T>)>,
        bytes: u64,
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), Error> {
        let buffers: Vec<&wgpu::Buffer> = reads.iter().map(|(b, _)| *b).collect();
        self.with_mapped(&buffers, bytes, after, |k, view| {
            reads[k].1.extend_from_slice(bytemuck::cast_slice(view));
        })
    }

    /// Maps the first `bytes` of each of `buffers` once `after` has
    /// completed, hands buffer `k`'s bytes to `use_bytes(k, bytes)`, and
    /// unmaps it.
    fn with_mapped(
        &self,
        buffers: &[&wgpu::Buffer],
        bytes: u64,
        after: Option<wgpu::SubmissionIndex>,
        mut use_bytes: impl FnMut(usize, &[u8]),
    ) -> Result<(), Error> {
        if bytes == 0 {
            return Ok(());
        }
        self.inner
            .readbacks
            .fetch_add(buffers.len() as u64, std::sync::atomic::Ordering::Relaxed);
        let (sender, receiver) = mpsc::channel();
        for buffer in buffers {
            let sender = sender.clone();
            buffer
                .slice(..bytes)
                .map_async(wgpu::MapMode::Read, move |result| {
                    // The receiver waits below; a failed send only means it gave up.
                    let _ = sender.send(result);
                });
        }
        self.inner
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: after,
                timeout: None,
            })
            .map_err(|e| Error::Device(format!("waiting for the GPU: {e}")))?;
        for _ in buffers {
            receiver
                .recv()
                .map_err(|_| Error::Device("buffer mapping was cancelled".into()))?
                .map_err(|e| Error::Device(format!("mapping a readback buffer: {e}")))?;
        }
        for (k, buffer) in buffers.iter().enumerate() {
            {
                let view = buffer
                    .slice(..bytes)
                    .get_mapped_range()
                    .map_err(|e| Error::Device(format!("reading a mapped buffer: {e}")))?;
                use_bytes(k, &view);
            }
            buffer.unmap();
        }
        Ok(())
    }

    /// Runs `passes` (those with an empty grid skipped) in one submission
    /// and waits; when `timed`, returns the device seconds from the start
    /// of the first pass to the end of the last where the device has
    /// timestamp queries (reading them back is one readback).
    fn run_passes(
        &self,
        label: &str,
        passes: &[Pass<'_>],
        timed: bool,
    ) -> Result<Option<f64>, Error> {
        let timed = timed && self.has_timestamp_queries();
        let _exclusive = self.exclusive();
        self.scoped(label, || {
            let device = self.device();
            let passes: Vec<&Pass<'_>> = passes
                .iter()
                .filter(|(_, _, (x, y))| *x > 0 && *y > 0)
                .collect();
            if passes.is_empty() {
                return Ok(timed.then_some(0.0));
            }
            let queries = timed.then(|| {
                device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("pass timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                })
            });
            let mut encoder = device.create_command_encoder(&Default::default());
            let last = passes.len().saturating_sub(1);
            for (k, (pipeline, bind_group, grid)) in passes.iter().enumerate() {
                // Only the first and last passes write (wgpu refuses
                // timestamp writes that write nothing).
                let timestamps =
                    queries
                        .as_ref()
                        .filter(|_| k == 0 || k == last)
                        .map(|query_set| wgpu::ComputePassTimestampWrites {
                            query_set,
                            beginning_of_pass_write_index: (k == 0).then_some(0),
                            end_of_pass_write_index: (k == last).then_some(1),
                        });
                encode_timed_dispatch(&mut encoder, pipeline, bind_group, *grid, timestamps);
            }
            let resolved = queries.map(|query_set| {
                let buffer = create_buffer(
                    device,
                    2 * TIMESTAMP_BYTES,
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    "resolved timestamps",
                );
                encoder.resolve_query_set(&query_set, 0..2, &buffer, 0);
                buffer
            });
            self.queue().submit([encoder.finish()]);
            self.wait()?;
            let Some(buffer) = resolved else {
                return Ok(None);
            };
            // As u32 halves: a mapping need not be aligned for u64.
            let mut words: Vec<u32> = Vec::new();
            self.read_buffer(&buffer, 2 * TIMESTAMP_BYTES, &mut words)?;
            let tick = |k: usize| u64::from(words[2 * k]) | u64::from(words[2 * k + 1]) << 32;
            let nanoseconds_per_tick = f64::from(self.queue().get_timestamp_period());
            Ok(Some(
                tick(1).saturating_sub(tick(0)) as f64 * nanoseconds_per_tick * 1e-9,
            ))
        })
    }

    /// Whether the device writes timestamp queries, so that
    /// [`DeviceEvaluation::compute_timed`] can measure device time.
    #[must_use]
    pub fn has_timestamp_queries(&self) -> bool {
        self.device()
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Blocks until the queue is idle.
    pub(crate) fn wait(&self) -> Result<(), Error> {
        self.inner
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Device(format!("waiting for the GPU: {e}")))
    }

    /// Error scopes for every kind of device error, popped by
    /// [`Engine::pop_scopes`] on the same thread.
    pub(super) fn push_scopes(&self) -> [wgpu::ErrorScopeGuard; 3] {
        let device = &self.inner.device;
        [
            device.push_error_scope(wgpu::ErrorFilter::Internal),
            device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            device.push_error_scope(wgpu::ErrorFilter::Validation),
        ]
    }

    /// Pops the scopes of [`Engine::push_scopes`]; the first error caught
    /// (or one that escaped earlier, or the loss of the device) becomes a
    /// typed error saying what was being done.
    pub(super) fn pop_scopes(
        &self,
        [internal, memory, validation]: [wgpu::ErrorScopeGuard; 3],
        what: &str,
    ) -> Result<(), Error> {
        let validation = pollster::block_on(validation.pop());
        let memory = pollster::block_on(memory.pop());
        let internal = pollster::block_on(internal.pop());
        // Out of memory first: a buffer that could not be allocated makes
        // every later use of it a validation error too.
        if let Some(e) = memory.or(validation).or(internal) {
            let message = format!("{what}: {}", super::one_line(&e));
            return Err(match super::device_error(&e) {
                Error::DeviceOutOfMemory(_) => Error::DeviceOutOfMemory(message),
                _ => Error::Device(message),
            });
        }
        self.check_escaped()
    }

    /// The error a callback recorded since the engine was built, if any
    /// (device loss stays recorded: every later call fails the same way).
    pub(super) fn check_escaped(&self) -> Result<(), Error> {
        let slot = self
            .inner
            .escaped
            .lock()
            .map_err(|_| Error::Device("error slot poisoned by a panic".into()))?;
        match slot.as_ref() {
            Some(e) => Err(e.clone()),
            None => Ok(()),
        }
    }

    /// Runs `operation` inside error scopes: its device errors come back
    /// as typed errors instead of escaping, in preference to the
    /// operation's own.
    pub(crate) fn scoped<T>(
        &self,
        what: &str,
        operation: impl FnOnce() -> Result<T, Error>,
    ) -> Result<T, Error> {
        let scopes = self.push_scopes();
        let result = operation();
        // The error a scope caught is the cause; a failure of the operation
        // itself (a wait on a submission that never ran) is its consequence.
        self.pop_scopes(scopes, what)?;
        result
    }
}

/// A buffer of at least `size` bytes, rounded up to a multiple of 32: the
/// outputs of some evaluation kernels are arrays of `vec4<real>` (32 bytes
/// in f64; see [`super::shaders::Stores`]), and a binding holds whole
/// elements only.
pub(super) fn create_buffer(
    device: &wgpu::Device,
    size: u64,
    usage: wgpu::BufferUsages,
    label: &str,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(MIN_BUFFER_BYTES).next_multiple_of(32),
        usage,
        mapped_at_creation: false,
    })
}

/// The buffer in `slot`, replaced by a larger one if it holds fewer than `bytes`.
fn grow(
    device: &wgpu::Device,
    slot: &mut Option<wgpu::Buffer>,
    bytes: u64,
    usage: wgpu::BufferUsages,
    label: &str,
) -> wgpu::Buffer {
    match slot {
        Some(buffer) if buffer.size() >= bytes => buffer.clone(),
        _ => {
            let buffer = create_buffer(device, bytes, usage, label);
            *slot = Some(buffer.clone());
            buffer
        }
    }
}

/// Polynomial curves near multiple roots, `P_i` the Bernstein coefficients
/// of `(t - r)^n` rounded to f32, at f32 parameters around `r`: their
/// values cancel almost completely, so every error term of the
/// compensated evaluation shows in the result.
pub(crate) fn ill_conditioned_batch(degrees: &[usize], samples: usize) -> CurveBatch {
    let mut batch = CurveBatch::new();
    for (k, &n) in degrees.iter().enumerate() {
        let r: f64 = [0.75, 0.4, 0.618_033_988_7][k % 3];
        // Blossom of (t - r)^n at (0^(n-i), 1^i): (-r)^(n-i) (1 - r)^i.
        let coords: Vec<f64> = (0..=n)
            .map(|i| f64::from(((-r).powi((n - i) as i32) * (1.0 - r).powi(i as i32)) as f32))
            .collect();
        let params: Vec<f64> = (0..samples)
            .map(|j| {
                let offset = (j as f64 / samples as f64 - 0.5) * 0.02;
                f64::from((r + offset) as f32)
            })
            .collect();
        // Every degree is valid and every parameter lies in [0, 1].
        if batch
            .push_flat(1, &coords, None, crate::Sampling::Params(&params))
            .is_err()
        {
            continue;
        }
    }
    batch
}

/// Pairs on which TwoSum and TwoProduct have non-zero errors: magnitudes
/// from `2^-20` to `2^20`, both signs, near-cancelling sums, and the
/// `(1, -t)` pairs of `1 - t` (fixed seed).
fn self_test_pairs() -> Vec<[f32; 2]> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 40) as u32
    };
    let mut unit = move || f64::from(next()) / f64::from(1u32 << 24);
    (0..256)
        .map(|k| {
            let a = ((unit() * 2.0 - 1.0) * 2f64.powi((unit() * 40.0) as i32 - 20)) as f32;
            let b = match k % 4 {
                0 => 1.0 + unit() as f32,
                1 => -a * (1.0 + (unit() * 1e-3) as f32),
                2 => ((unit() * 2.0 - 1.0) * 2f64.powi((unit() * 40.0) as i32 - 20)) as f32,
                _ => return [1.0, -(unit() as f32)],
            };
            [a, b]
        })
        .collect()
}

/// [`Engine::compensated_arithmetic`]'s test: `Err` says what failed.
pub(crate) fn compensation_self_test(engine: &Engine) -> Result<(), String> {
    // 1. TwoSum and TwoProduct on known pairs: the value and the error must
    // add up to the exact sum and product (exact in f64, which holds the
    // sum of two f32 and the product of two f32 without rounding).
    let pairs = self_test_pairs();
    let out = engine
        .error_free_transformations(&pairs)
        .map_err(|e| format!("the test kernel failed: {e}"))?;
    for (pair, got) in pairs.iter().zip(out.chunks_exact(4)) {
        let (a, b) = (f64::from(pair[0]), f64::from(pair[1]));
        let sum = f64::from(got[0]) + f64::from(got[1]);
        if sum != a + b {
            return Err(format!(
                "TwoSum({a:e}, {b:e}) gave {:e} + {:e}, not the exact sum",
                got[0], got[1]
            ));
        }
        let product = f64::from(got[2]) + f64::from(got[3]);
        if product != a * b {
            return Err(format!(
                "TwoProduct({a:e}, {b:e}) gave {:e} + {:e}, not the exact product",
                got[2], got[3]
            ));
        }
    }
    // 2. The kernels themselves, every tier, near multiple roots, where
    // plain f32 is off by orders of magnitude more than the bound allows.
    let batch = ill_conditioned_batch(&[3, 6, 10, 16], 64);
    // With derivatives: the pipeline compensated evaluations most often
    // need next, built once.
    let mut options = EvalOptions::new()
        .with_method(Method::CompensatedDeCasteljau)
        .with_derivatives(true);
    options.self_test = true;
    match meets_compensated_bound(engine, &batch, &batch, &options) {
        Ok(None) => Ok(()),
        Ok(Some(miss)) => Err(miss),
        Err(e) => Err(format!("the test batch failed: {e}")),
    }
}

/// Evaluates `batch` with `options` on the device and checks every
/// coordinate against the compensated bound around the f64 reference,
/// which is evaluated on `reference_batch`: the same curves at the f32
/// parameters the kernels use.
fn meets_compensated_bound(
    engine: &Engine,
    batch: &CurveBatch,
    reference_batch: &CurveBatch,
    options: &EvalOptions,
) -> Result<Option<String>, Error> {
    let gpu = engine.evaluate(batch, options)?;
    let reference = crate::cpu::evaluate(reference_batch, options)?;
    for i in 0..batch.len() {
        let curve = reference_batch.curve(i);
        let d = curve.dimension();
        for j in 0..reference_batch.samples(i) {
            let t = reference_batch.parameter(i, j);
            let bounds = super::accuracy::compensated_bounds(&curve, t);
            let mut lanes = vec![(
                "position",
                &bounds.position,
                gpu.curve_positions(i),
                reference.curve_positions(i),
            )];
            if let (Some(got), Some(exact)) =
                (gpu.curve_derivatives(i), reference.curve_derivatives(i))
            {
                lanes.push(("derivative", &bounds.derivative, got, exact));
            }
            for (quantity, bound, got, exact) in lanes {
                for (axis, bound) in bound.iter().enumerate() {
                    let k = j * d + axis;
                    let error = (f64::from(got[k]) - exact[k]).abs();
                    if error > *bound {
                        return Ok(Some(format!(
                            "degree {} at t = {t}: {quantity} error {error:e} over the compensated bound {bound:e}",
                            curve.degree()
                        )));
                    }
                }
            }
        }
    }
    Ok(None)
}

/// Checks the compensated kernel specialised to curve `shape` (see
/// [`super::layout::CurveHeader::shape`]): on curves of that shape near a
/// root of multiplicity `n` (where plain f32 misses the compensated bound
/// by orders of magnitude), evaluated with the pipeline specialised to
/// it, every coordinate of the positions (and of the derivatives, when
/// `derivatives`) must meet the bound: `Ok(false)` where one misses. A
/// compiler that saw the shape's constants and folded an error term away
/// fails here.
pub(crate) fn compensated_shape_check(
    engine: &Engine,
    shape: u32,
    derivatives: bool,
) -> Result<bool, Error> {
    use super::layout::{FLAG_EXPLICIT_PARAMS, FLAG_RATIONAL};
    let degree = super::layout::CurveHeader::shape_degree(shape);
    let dimension = ((shape >> 8) & 0xff) as usize;
    let flags = shape >> 16;
    let r = 0.75f64;
    // The blossom of (t - r)^n at (0^(n-i), 1^i), times 2^axis per axis.
    let coords: Vec<f64> = (0..=degree)
        .flat_map(|i| {
            let c = f64::from(((-r).powi((degree - i) as i32) * (1.0 - r).powi(i as i32)) as f32);
            (0..dimension).map(move |axis| c * f64::from(1u32 << axis))
        })
        .collect();
    let weights = vec![1.0; degree + 1];
    let weights = (flags & FLAG_RATIONAL != 0).then_some(&weights[..]);
    // Parameters near r, exact in f32; uniform sampling lands within
    // 1/2000 of it.
    let samples = if flags & FLAG_EXPLICIT_PARAMS != 0 {
        64
    } else {
        1001
    };
    let params: Vec<f64> = (0..samples)
        .map(|j| match flags & FLAG_EXPLICIT_PARAMS {
            0 => f64::from(super::kernel_parameter(j, samples)),
            _ => f64::from((r + (f64::from(j) / f64::from(samples) - 0.5) * 0.02) as f32),
        })
        .collect();
    let mut batch = CurveBatch::new();
    let mut reference_batch = CurveBatch::new();
    let sampling = if flags & FLAG_EXPLICIT_PARAMS != 0 {
        crate::Sampling::Params(&params)
    } else {
        crate::Sampling::Uniform(samples)
    };
    batch
        .push_flat(dimension, &coords, weights, sampling)
        .and_then(|_| {
            reference_batch.push_flat(
                dimension,
                &coords,
                weights,
                crate::Sampling::Params(&params),
            )
        })?;
    let mut options = EvalOptions::new()
        .with_method(Method::CompensatedDeCasteljau)
        .with_derivatives(derivatives)
        .with_specialise_from_work(0);
    options.self_test = true;
    Ok(meets_compensated_bound(engine, &batch, &reference_batch, &options)?.is_none())
}
