//! The GPU backend: a headless wgpu device, a pipeline cache, and batched
//! evaluation kernels over chunked ragged batches.
//!
//! [`Engine`] is cheap to clone (an `Arc`) and safe to share across
//! threads; build it once and reuse it for every call.
//!
//! A batch goes to the device in chunks that fit one storage binding; a
//! chunk's samples are cut into tiles of up to [`TILE_POINTS`] samples of
//! one curve, one tile per invocation, and the tiles of each degree tier
//! (0-3, 4-7, 8-15, 16-32) run their own kernel (see [`shaders::Kernel`]). Each
//! curve is scaled by powers of two on the way in ([`KernelScaling`]), so
//! any coordinate up to the largest f32 works. The f32 results obey the
//! bounds derived in [`accuracy`]: componentwise
//! `|gpu - exact| <= gamma_{3n+6} sum_i |P_i| B_{i,n}(t)` for positions,
//! plus terms of the order of `2^-126` for results that underflow.

pub mod accuracy;
mod cache;
mod curves;
mod eval;
mod implicit;
pub mod layout;
mod pack;
mod registers;
pub mod shaders;
mod surface;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::curve::Method;
use crate::error::{Error, INSTALL_HINT};
use shaders::{compose_specialised, Kernel, Stores};

pub use curves::{ARC_MAX_PIECES, ARC_MIN_SPEED_RATIO, ARC_PROBES, GL_PIECE_FACTOR};
pub use eval::{CopyProbe, DeviceChunk, DeviceEvaluation, StoreFloor};
pub use implicit::{implicit_kernel_source, IMPLICIT_WGSL};
pub use pack::{
    kernel_parameter, kernel_parameter_f64, specialisation_work, to_kernel_f32, uniform_step,
    KernelScaling, GPU_MAX_DEGREE, GPU_MAX_MAGNITUDE, GPU_MAX_WEIGHT_RATIO, HIGH_DEGREE_MAX,
    LOW_DEGREE_MAX, MEDIUM_DEGREE_MAX, SPECIALISED_MIN_WORK, TILE_POINTS, WORKGROUP_SIZE,
};
pub(crate) use surface::VERTEX_FLOATS;
pub use surface::{DeviceMesh, MeshChunk, PATCH_MAX_DEGREE, PATCH_MAX_WEIGHT_RATIO};

/// How an [`Engine`] is opened.
///
/// ```
/// let options = gputess::gpu::EngineOptions::new().with_max_chunk_bytes(Some(1 << 20));
/// assert_eq!(options.max_chunk_bytes, Some(1 << 20));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct EngineOptions {
    /// Caps the bytes of every per-chunk array below the device's binding
    /// limit (smaller chunks: less memory in flight, more dispatches).
    pub max_chunk_bytes: Option<u64>,
    /// Caps the workgroups per dispatch dimension below the device's limit
    /// (65,535), so that small batches exercise the 2D dispatch that large
    /// ones need.
    pub max_workgroups_per_dimension: Option<u32>,
    /// On adapters that share memory with the host (CPU and integrated
    /// ones, lavapipe among them) and support `MAPPABLE_PRIMARY_BUFFERS`,
    /// [`Engine::evaluate`] maps its output buffers directly instead of
    /// copying them into staging buffers first. On by default.
    pub zero_copy_readback: bool,
    /// How many compute pipelines the engine keeps in each of its caches
    /// (evaluation kernels, and implicit-curve kernels): past it, the least
    /// recently used one is dropped and rebuilt if needed again. Each
    /// specialised curve shape and each implicit expression builds its
    /// own, about 5 MB each on lavapipe. [`DEFAULT_MAX_PIPELINES`] by
    /// default; at least one is kept.
    pub max_pipelines: usize,
    /// Requests `SHADER_F64` where the adapter has it, for
    /// [`Engine::evaluate_f64`]. On by default; off, the engine runs as on
    /// an adapter without it.
    pub shader_f64: bool,
}

impl Default for EngineOptions {
    /// [`EngineOptions::new`].
    fn default() -> Self {
        Self::new()
    }
}

/// The default of [`EngineOptions::max_pipelines`], per cache: the
/// engine's 33 generic kernels with room for specialised ones. On lavapipe
/// a pipeline holds 1.4-5 MB, so a full cache holds a few hundred MB.
pub const DEFAULT_MAX_PIPELINES: usize = 128;

impl EngineOptions {
    /// The defaults: chunks as large as the device allows.
    #[must_use]
    pub const fn new() -> Self {
        EngineOptions {
            max_chunk_bytes: None,
            max_workgroups_per_dimension: None,
            zero_copy_readback: true,
            max_pipelines: DEFAULT_MAX_PIPELINES,
            shader_f64: true,
        }
    }

    /// Sets [`EngineOptions::max_chunk_bytes`].
    #[must_use]
    pub const fn with_max_chunk_bytes(mut self, bytes: Option<u64>) -> Self {
        self.max_chunk_bytes = bytes;
        self
    }

    /// Sets [`EngineOptions::max_workgroups_per_dimension`].
    #[must_use]
    pub const fn with_max_workgroups_per_dimension(mut self, workgroups: Option<u32>) -> Self {
        self.max_workgroups_per_dimension = workgroups;
        self
    }

    /// Sets [`EngineOptions::zero_copy_readback`].
    #[must_use]
    pub const fn with_zero_copy_readback(mut self, zero_copy: bool) -> Self {
        self.zero_copy_readback = zero_copy;
        self
    }

    /// Sets [`EngineOptions::max_pipelines`].
    #[must_use]
    pub const fn with_max_pipelines(mut self, pipelines: usize) -> Self {
        self.max_pipelines = pipelines;
        self
    }

    /// Sets [`EngineOptions::shader_f64`].
    #[must_use]
    pub const fn with_shader_f64(mut self, shader_f64: bool) -> Self {
        self.shader_f64 = shader_f64;
        self
    }
}

/// A headless GPU device with the evaluation pipelines.
///
/// Adapter choice: `WGPU_BACKEND` (`vulkan`, `gl`, ...) when set; otherwise
/// Vulkan, then OpenGL. With no adapter, [`Error::NoAdapter`] says how to
/// install Mesa's lavapipe.
#[derive(Clone)]
pub struct Engine {
    inner: Arc<Inner>,
}

struct Inner {
    adapter_info: wgpu::AdapterInfo,
    device: wgpu::Device,
    queue: wgpu::Queue,
    eval_layout: wgpu::BindGroupLayout,
    eval_pipeline_layout: wgpu::PipelineLayout,
    floor_layout: wgpu::BindGroupLayout,
    floor_pipeline_layout: wgpu::PipelineLayout,
    tessellation_layout: wgpu::BindGroupLayout,
    tessellation_pipeline_layout: wgpu::PipelineLayout,
    curves_layout: wgpu::BindGroupLayout,
    curves_pipeline_layout: wgpu::PipelineLayout,
    implicit_layout: wgpu::BindGroupLayout,
    implicit_pipeline_layout: wgpu::PipelineLayout,
    /// Implicit-curve kernels, built on first use per expression and kept
    /// up to `max_pipelines`: (the kernel's whole source, entry point).
    implicit_pipelines: Mutex<cache::PipelineCache<(String, implicit::ImplicitStage)>>,
    /// Built on first use, then reused while kept (at most
    /// `max_pipelines`): (kernel, writes derivatives, the curve shape it
    /// is specialised to).
    pipelines: Mutex<cache::PipelineCache<PipelineKey>>,
    /// Pascal's triangle rows 0..=GPU_MAX_DEGREE as f32.
    binomials: wgpu::Buffer,
    /// The same rows in f64 (exact), where the device has `SHADER_F64`.
    binomials_f64: Option<wgpu::Buffer>,
    max_chunk_bytes: u64,
    max_workgroups_per_dimension: u32,
    zero_copy_readback: bool,
    /// Device-to-host copies so far (see [`Engine::readbacks`]).
    readbacks: std::sync::atomic::AtomicU64,
    /// The first error that escaped every error scope, or the loss of the
    /// device, as reported by wgpu's callbacks; every operation checks it.
    escaped: Arc<Mutex<Option<Error>>>,
    /// The outcome of the compensated-arithmetic self-test, run on first
    /// use (see [`Engine::compensated_arithmetic`]).
    compensation: std::sync::OnceLock<Result<(), String>>,
    /// Per (curve shape, writes derivatives), whether the compensated
    /// kernel specialised to it met the compensated bound on a check batch
    /// of that shape (see `Engine::check_compensated_shapes`).
    compensated_shapes: Mutex<HashMap<(u32, bool), bool>>,
    /// Held while a shape's check runs, so that one runs at a time.
    compensated_checks: Mutex<()>,
}

/// What a cached pipeline is built for: the kernel, whether it writes
/// derivatives, and the curve shape (or floor dimension) it is specialised
/// to.
type PipelineKey = (Kernel, bool, Option<u32>);

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("adapter", &self.inner.adapter_info.name)
            .field("backend", &self.inner.adapter_info.backend)
            .field("max_chunk_bytes", &self.inner.max_chunk_bytes)
            .finish()
    }
}

impl Engine {
    /// Opens the default adapter with default options (blocking).
    ///
    /// # Errors
    /// [`Error::NoAdapter`] when no adapter matches, [`Error::Device`] when
    /// the device cannot be created.
    pub fn new() -> Result<Self, Error> {
        Self::with_options(&EngineOptions::new())
    }

    /// Opens the default adapter with `options` (blocking).
    ///
    /// # Errors
    /// As [`Engine::new`].
    pub fn with_options(options: &EngineOptions) -> Result<Self, Error> {
        pollster::block_on(Self::new_async(options))
    }

    /// Opens the default adapter with `options`.
    ///
    /// # Errors
    /// As [`Engine::new`].
    pub async fn new_async(options: &EngineOptions) -> Result<Self, Error> {
        let adapter = request_adapter().await?;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("gputess"),
                required_features: zero_copy_features(&adapter)
                    | (adapter.features() & wgpu::Features::TIMESTAMP_QUERY)
                    | f64_features(&adapter, options),
                required_limits: adapter.limits(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| Error::Device(format!("request_device failed: {e}")))?;
        // Every operation is wrapped in error scopes; anything that still
        // escapes, and the loss of the device, is kept and returned by the
        // next operation rather than printed or lost.
        let escaped: Arc<Mutex<Option<Error>>> = Arc::default();
        let slot = Arc::clone(&escaped);
        device.on_uncaptured_error(Arc::new(move |e| record(&slot, device_error(&e))));
        let slot = Arc::clone(&escaped);
        device.set_device_lost_callback(move |reason, message| {
            record(&slot, Error::DeviceLost(format!("{reason:?}: {message}")));
        });
        Self::build(adapter.get_info(), device, queue, options, escaped)
    }

    /// Builds an engine on a device the caller already has (it must allow
    /// 8 storage buffers per shader stage).
    ///
    /// # Errors
    /// [`Error::Device`] when a resource cannot be created.
    ///
    /// The caller keeps its own uncaptured-error and device-lost handlers;
    /// the engine's operations still catch their errors in error scopes.
    pub fn from_device(
        adapter_info: wgpu::AdapterInfo,
        device: wgpu::Device,
        queue: wgpu::Queue,
        options: &EngineOptions,
    ) -> Result<Self, Error> {
        Self::build(adapter_info, device, queue, options, Arc::default())
    }

    fn build(
        adapter_info: wgpu::AdapterInfo,
        device: wgpu::Device,
        queue: wgpu::Queue,
        options: &EngineOptions,
        escaped: Arc<Mutex<Option<Error>>>,
    ) -> Result<Self, Error> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let eval_layout = eval::bind_group_layout(
            &device,
            Kernel::Eval {
                method: Method::DeCasteljau,
                tier: shaders::Tier::General,
            },
        );
        let floor_layout = eval::bind_group_layout(&device, Kernel::StoreFloor);
        let tessellation_layout = eval::bind_group_layout(
            &device,
            Kernel::Tessellate {
                layout: shaders::MeshLayout::Uniform,
                stage: shaders::MeshStage::Vertices,
            },
        );
        let curves_layout =
            eval::bind_group_layout(&device, Kernel::Curves(shaders::CurveStage::ArcLength));
        let pipeline_layout = |layout: &wgpu::BindGroupLayout, label| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            })
        };
        let eval_pipeline_layout = pipeline_layout(&eval_layout, "gputess eval");
        let floor_pipeline_layout = pipeline_layout(&floor_layout, "gputess floor");
        let tessellation_pipeline_layout =
            pipeline_layout(&tessellation_layout, "gputess tessellation");
        let curves_pipeline_layout = pipeline_layout(&curves_layout, "gputess curves");
        let implicit_layout = implicit::implicit_bind_group_layout(&device);
        let implicit_pipeline_layout = pipeline_layout(&implicit_layout, "gputess implicit");
        let binomials = eval::binomial_buffer(&device);
        let binomials_f64 = (options.shader_f64
            && device.features().contains(wgpu::Features::SHADER_F64))
        .then(|| eval::binomial_buffer_f64(&device));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Device(format!(
                "creating the engine's resources: {e}"
            )));
        }
        let limits = device.limits();
        let device_bytes = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        // A multiple of 32, so that the buffers, rounded up to whole
        // vec4<f64>s (`eval::create_buffer`), stay within the limit (wgpu
        // reports limits near 2^31 as 2^31 - 4).
        let max_chunk_bytes = options
            .max_chunk_bytes
            .map_or(device_bytes, |cap| cap.clamp(1024, device_bytes))
            / 32
            * 32;
        let device_workgroups = limits.max_compute_workgroups_per_dimension.max(1);
        let device_features = device.features();
        let max_workgroups_per_dimension = options
            .max_workgroups_per_dimension
            .map_or(device_workgroups, |cap| cap.clamp(1, device_workgroups));
        Ok(Engine {
            inner: Arc::new(Inner {
                adapter_info,
                device,
                queue,
                eval_layout,
                eval_pipeline_layout,
                floor_layout,
                floor_pipeline_layout,
                tessellation_layout,
                tessellation_pipeline_layout,
                curves_layout,
                curves_pipeline_layout,
                implicit_layout,
                implicit_pipeline_layout,
                implicit_pipelines: Mutex::new(cache::PipelineCache::new(options.max_pipelines)),
                pipelines: Mutex::new(cache::PipelineCache::new(options.max_pipelines)),
                binomials,
                binomials_f64,
                max_chunk_bytes,
                max_workgroups_per_dimension,
                zero_copy_readback: options.zero_copy_readback
                    && device_features.contains(wgpu::Features::MAPPABLE_PRIMARY_BUFFERS),
                readbacks: std::sync::atomic::AtomicU64::new(0),
                escaped,
                compensation: std::sync::OnceLock::new(),
                compensated_shapes: Mutex::new(HashMap::new()),
                compensated_checks: Mutex::new(()),
            }),
        })
    }

    /// Checks, once per engine, that this adapter keeps the error-free
    /// transformations of [`Method::CompensatedDeCasteljau`] exact: WGSL
    /// lets compilers contract `a * b + c` into a fused operation and
    /// reassociate sums, either of which silently deletes the error terms
    /// that TwoSum and TwoProduct compute (the result would then be no
    /// better than plain f32). The test evaluates, with the compensated
    /// kernels of every tier, polynomial curves near multiple roots at
    /// f32 parameters, where every error term matters (plain f32 misses
    /// the bound there by orders of magnitude), and requires the results
    /// to meet the compensated bound against the f64 reference.
    /// [`Engine::evaluate`] refuses the method where this fails.
    ///
    /// # Errors
    /// [`Error::CompensationUnavailable`] saying what differed.
    pub fn compensated_arithmetic(&self) -> Result<(), Error> {
        self.inner
            .compensation
            .get_or_init(|| eval::compensation_self_test(self))
            .clone()
            .map_err(|detail| Error::CompensationUnavailable {
                adapter: self.describe(),
                detail,
            })
    }

    /// The adapter in use (name, backend, driver).
    #[must_use]
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.inner.adapter_info
    }

    /// A one-line description such as `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
    #[must_use]
    pub fn describe(&self) -> String {
        let info = &self.inner.adapter_info;
        format!("{} ({:?})", info.name, info.backend)
    }

    /// The wgpu device, e.g. to draw from a [`DeviceEvaluation`]'s buffers.
    #[must_use]
    pub fn device(&self) -> &wgpu::Device {
        &self.inner.device
    }

    /// The queue of [`Engine::device`].
    #[must_use]
    pub fn queue(&self) -> &wgpu::Queue {
        &self.inner.queue
    }

    /// Whether [`Engine::evaluate`] maps its output buffers directly (see
    /// [`EngineOptions::zero_copy_readback`]).
    #[must_use]
    pub fn zero_copy_readback(&self) -> bool {
        self.inner.zero_copy_readback
    }

    /// Whether the engine runs the f64 kernels ([`Engine::evaluate_f64`]):
    /// the device has `SHADER_F64` and [`EngineOptions::shader_f64`] is on.
    #[must_use]
    pub fn has_f64(&self) -> bool {
        self.inner.binomials_f64.is_some()
    }

    /// How many buffers this engine (and its clones) has copied from the
    /// device to the host so far: every readback of results, meshes and
    /// images counts one per buffer mapped. The renderer's tests use it to
    /// show that geometry goes from the kernels to the render pass without
    /// visiting the host.
    #[must_use]
    pub fn readbacks(&self) -> u64 {
        self.inner
            .readbacks
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The largest array one chunk uploads or writes, in bytes.
    #[must_use]
    pub fn max_chunk_bytes(&self) -> u64 {
        self.inner.max_chunk_bytes
    }

    /// Serialises operations on OpenGL; other backends run them
    /// concurrently. wgpu-hal gives up (with a panic) on a thread that waits
    /// more than a few seconds for the GL context while another thread holds
    /// it, e.g. compiling a large kernel, so no two operations may reach the
    /// context at once. One lock serves every engine of the process:
    /// engines made by [`Engine::from_device`] share a device, and with it
    /// its context. Public operations take it once, at their start, and
    /// never call each other, or another engine, while holding it.
    pub(crate) fn exclusive(&self) -> Option<std::sync::MutexGuard<'static, ()>> {
        static GL_OPERATIONS: Mutex<()> = Mutex::new(());
        (self.inner.adapter_info.backend == wgpu::Backend::Gl).then(|| {
            GL_OPERATIONS
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        })
    }

    /// How many compute pipelines for curves, surfaces and the store floor
    /// this engine has built so far: one per kernel, derivative setting and
    /// curve shape it was specialised to (see
    /// [`crate::EvalOptions::specialise_from_work`]), built on first use
    /// and kept, up to [`EngineOptions::max_pipelines`]; one built again
    /// after it was dropped counts again. Engines made by
    /// [`Engine::from_device`] keep their own.
    ///
    /// # Errors
    /// [`Error::Device`] if a panic poisoned the cache.
    pub fn pipelines_built(&self) -> Result<usize, Error> {
        self.cache_count(&self.inner.pipelines, cache::PipelineCache::built)
    }

    /// How many of the pipelines counted by [`Engine::pipelines_built`] the
    /// engine keeps now: at most [`EngineOptions::max_pipelines`].
    ///
    /// # Errors
    /// [`Error::Device`] if a panic poisoned the cache.
    pub fn pipelines_kept(&self) -> Result<usize, Error> {
        self.cache_count(&self.inner.pipelines, cache::PipelineCache::kept)
    }

    /// How many implicit-curve pipelines (one per expression and stage)
    /// the engine keeps now: at most [`EngineOptions::max_pipelines`].
    ///
    /// # Errors
    /// [`Error::Device`] if a panic poisoned the cache.
    pub fn implicit_pipelines_kept(&self) -> Result<usize, Error> {
        self.cache_count(&self.inner.implicit_pipelines, cache::PipelineCache::kept)
    }

    fn cache_count<K>(
        &self,
        cache: &Mutex<cache::PipelineCache<K>>,
        count: impl Fn(&cache::PipelineCache<K>) -> usize,
    ) -> Result<usize, Error> {
        lock_cache(cache).map(|cache| count(&cache))
    }

    /// The pipeline for `kernel`, built once per engine.
    fn pipeline(&self, kernel: Kernel, derivatives: bool) -> Result<wgpu::ComputePipeline, Error> {
        self.specialised_pipeline(kernel, derivatives, None)
    }

    /// The pipeline for `kernel`, specialised to curves of one `shape`
    /// (`CurveHeader::shape`) when given, or for the store floor to that
    /// dimension: built once per engine and shape.
    fn specialised_pipeline(
        &self,
        kernel: Kernel,
        derivatives: bool,
        shape: Option<u32>,
    ) -> Result<wgpu::ComputePipeline, Error> {
        let key = (kernel, derivatives, shape);
        if let Some(p) = lock_cache(&self.inner.pipelines)?.get(&key) {
            return Ok(p);
        }
        // Built with the cache unlocked: a build takes up to seconds on
        // lavapipe, and other threads' calls must not wait for it.
        let device = &self.inner.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let curve_shape = shape.filter(|_| kernel.has_derivatives_override());
        let degree = curve_shape.map(layout::CurveHeader::shape_degree);
        // The store floor's `shape` is its dimension.
        let dimension = match kernel {
            Kernel::StoreFloor => shape.map(|d| d as usize),
            _ => curve_shape.map(layout::CurveHeader::shape_dimension),
        };
        let stores = Stores::for_pipeline(kernel, dimension);
        let source = compose_specialised(kernel, degree, stores);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(kernel.entry_point()),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let layout = match kernel {
            Kernel::StoreFloor => &self.inner.floor_pipeline_layout,
            Kernel::Curves(_) => &self.inner.curves_pipeline_layout,
            k if k.is_tessellation() => &self.inner.tessellation_pipeline_layout,
            _ => &self.inner.eval_pipeline_layout,
        };
        let eval_constants = [
            ("WITH_DERIVATIVES", if derivatives { 1.0 } else { 0.0 }),
            (
                "FIXED_SHAPE",
                f64::from(shape.unwrap_or(layout::NO_FIXED_SHAPE)),
            ),
        ];
        let floor_constants = [("FLOOR_DIMENSION", f64::from(shape.unwrap_or(2)))];
        let constants: &[(&str, f64)] = if kernel.has_derivatives_override() {
            &eval_constants
        } else if kernel == Kernel::StoreFloor {
            &floor_constants
        } else {
            &[]
        };
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(kernel.entry_point()),
            layout: Some(layout),
            module: &module,
            entry_point: Some(kernel.entry_point()),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Device(format!(
                "building kernel {}: {e}",
                kernel.entry_point()
            )));
        }
        Ok(lock_cache(&self.inner.pipelines)?.keep(key, pipeline))
    }
}

/// `cache`, locked.
fn lock_cache<K>(
    cache: &Mutex<cache::PipelineCache<K>>,
) -> Result<std::sync::MutexGuard<'_, cache::PipelineCache<K>>, Error> {
    cache
        .lock()
        .map_err(|_| Error::Device("pipeline cache poisoned by a panic".into()))
}

/// Keeps the first error reported by a callback.
fn record(slot: &Mutex<Option<Error>>, error: Error) {
    if let Ok(mut slot) = slot.lock() {
        slot.get_or_insert(error);
    }
}

/// The typed form of a wgpu error.
fn device_error(e: &wgpu::Error) -> Error {
    match e {
        wgpu::Error::OutOfMemory { .. } => Error::DeviceOutOfMemory(one_line(e)),
        _ => Error::Device(one_line(e)),
    }
}

/// A wgpu error's report (the error and its causes) on one line.
fn one_line(e: &wgpu::Error) -> String {
    let text = e.to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    parts.join("; ")
}

/// `SHADER_F64` where the adapter has it and `options` ask for it.
fn f64_features(adapter: &wgpu::Adapter, options: &EngineOptions) -> wgpu::Features {
    if options.shader_f64 {
        adapter.features() & wgpu::Features::SHADER_F64
    } else {
        wgpu::Features::empty()
    }
}

/// `MAPPABLE_PRIMARY_BUFFERS` where the adapter has it and shares memory
/// with the host, so that mapping an output buffer costs no copy; elsewhere
/// the feature would slow every output buffer down.
fn zero_copy_features(adapter: &wgpu::Adapter) -> wgpu::Features {
    let shares_memory = matches!(
        adapter.get_info().device_type,
        wgpu::DeviceType::Cpu | wgpu::DeviceType::IntegratedGpu
    );
    if shares_memory {
        adapter.features() & wgpu::Features::MAPPABLE_PRIMARY_BUFFERS
    } else {
        wgpu::Features::empty()
    }
}

/// Vulkan first, then GL, unless `WGPU_BACKEND` names the backends.
pub(crate) async fn request_adapter() -> Result<wgpu::Adapter, Error> {
    let from_env = wgpu::Backends::from_env();
    let attempts: Vec<wgpu::Backends> = match from_env {
        Some(backends) => vec![backends],
        None => vec![wgpu::Backends::VULKAN, wgpu::Backends::GL],
    };
    for backends in &attempts {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        descriptor.backends = *backends;
        let instance = wgpu::Instance::new(descriptor);
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        };
        if let Ok(adapter) = instance.request_adapter(&options).await {
            return Ok(adapter);
        }
    }
    let requested = match from_env {
        Some(_) => format!(
            "WGPU_BACKEND={}",
            std::env::var("WGPU_BACKEND").unwrap_or_default()
        ),
        None => "tried Vulkan, then OpenGL".to_string(),
    };
    Err(Error::NoAdapter {
        requested,
        hint: INSTALL_HINT,
    })
}
