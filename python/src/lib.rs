//! The native half of the `gputess` Python package (`gputess._native`).
//!
//! The Python half (`python/gputess/__init__.py`) checks ranks, shapes and
//! dtypes and hands this module flat, C-contiguous `float64` arrays plus
//! the layout; this module checks the layout again (it is public, so a
//! caller may skip the wrapper), builds the [`CurveBatch`], releases the
//! GIL while the engine works, and returns the engine's own output
//! vectors as numpy arrays that take ownership of them (no copy).
//!
//! Errors: bad input raises `ValueError` with the engine's message (which
//! names the curve or patch), a device failure raises
//! `gputess.DeviceError`, a host allocation failure `MemoryError`, an
//! unreadable file `OSError`. Nothing panics across the boundary: the
//! engine returns typed errors, and PyO3 turns any panic into a Python
//! exception rather than unwinding into the interpreter.

use std::path::Path;
use std::sync::{Mutex, OnceLock};

use gputess::backend::{Backend, Evaluator, Output, OutputInto, Precision};
use gputess::eval::default_max_output_bytes;
use gputess::gpu::Engine as GpuEngine;
use gputess::render::scene::RenderInput;
use gputess::surface::{BezierPatch, Grid, Mesh};
use gputess::{cpu, CurveBatch, Error, EvalOptions, Method, Sampling};
use numpy::{Element, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    _native,
    DeviceError,
    PyRuntimeError,
    "The GPU adapter could not be opened, or the device failed while it worked."
);

/// A numpy array handed to Python.
type Array = Py<PyAny>;
/// A mesh's arrays: positions, normals, uvs, indices, vertex and index
/// counts per patch.
type MeshArrays = (Array, Array, Array, Array, Array, Array);
/// Contour pieces: vertices and whether the piece closes.
type Pieces = Vec<(Array, bool)>;

/// How to reach a GPU from Python when none opens.
const PY_INSTALL_HINT: &str = "Install Mesa's software Vulkan driver (lavapipe): \
`apt-get install mesa-vulkan-drivers libvulkan1` on Debian/Ubuntu, and set \
WGPU_BACKEND=vulkan (or gl); or use Engine(backend=\"cpu\")";

/// The Python exception for an engine error. Messages that name a CLI
/// flag or a Rust method are reworded for Python callers.
fn py_error(e: Error) -> PyErr {
    match e {
        Error::NoAdapter { requested, .. } => DeviceError::new_err(format!(
            "no GPU adapter found ({requested}). {PY_INSTALL_HINT}"
        )),
        Error::CompensationUnavailable { adapter, detail } => DeviceError::new_err(format!(
            "compensated evaluation is not available on {adapter}: its compiler does not keep \
             TwoSum and TwoProduct exact ({detail}); Engine(backend=\"cpu\") computes it"
        )),
        Error::InvalidOption {
            option: "--method",
            reason,
        } if reason.contains("f64 kernels") => PyValueError::new_err(
            "method \"compensated-de-casteljau\": the GPU's f64 kernels are de-casteljau and \
             bernstein (plain f64 is about as accurate as compensated f32); Engine(backend=\"cpu\") \
             computes compensated f64",
        ),
        Error::F64Unavailable { adapter } => PyValueError::new_err(format!(
            "precision \"f64\" on the GPU needs SHADER_F64, which {adapter} does not offer; \
             Engine(backend=\"cpu\") computes in f64"
        )),
        Error::Device(_) | Error::DeviceOutOfMemory(_) | Error::DeviceLost(_) => {
            DeviceError::new_err(e.to_string())
        }
        Error::OutputTooLarge { curve, bytes, cap } => PyValueError::new_err(format!(
            "curve {curve}: the output reaches {bytes} bytes at this curve, over the cap of \
             {cap} bytes (raise it with max_output_bytes=)"
        )),
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        Error::TooLarge(_) => PyMemoryError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn invalid(option: &'static str, reason: String) -> Error {
    Error::InvalidOption { option, reason }
}

/// A one-dimensional numpy array argument, borrowed for reading. An array
/// that another call still running writes into (its `out=`) raises
/// `ValueError`, where rust-numpy's own extraction raises `TypeError`; a
/// wrong dtype or rank stays a `TypeError` (the Python package converts
/// every input before it gets here).
struct Input<'py, T: Element>(PyReadonlyArray1<'py, T>);

impl<'a, 'py, T: Element + 'a> FromPyObject<'a, 'py> for Input<'py, T> {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let array = obj.cast::<PyArray1<T>>()?;
        array.try_readonly().map(Input).map_err(|_| {
            PyValueError::new_err(
                "an array argument is in use: another call still running writes into it (out=); \
                 pass a copy, or wait for that call to return",
            )
        })
    }
}

/// A contiguous view of a numpy array, or `ValueError` naming it.
fn slice<'a, T: Element>(array: &'a Input<'_, T>, name: &str) -> PyResult<&'a [T]> {
    array.0.as_slice().map_err(|_| {
        PyValueError::new_err(format!(
            "{name} must be a C-contiguous one-dimensional array"
        ))
    })
}

fn optional_slice<'a, T: Element>(
    array: &'a Option<Input<'_, T>>,
    name: &str,
) -> PyResult<Option<&'a [T]>> {
    array.as_ref().map(|a| slice(a, name)).transpose()
}

/// A numpy array that owns `values` (the vector's buffer becomes the
/// array's: nothing is copied).
fn owned<T: Element>(py: Python<'_>, values: Vec<T>) -> Py<PyAny> {
    PyArray1::from_vec(py, values).into_any().unbind()
}

/// `array` borrowed for writing as a 1-D array of `T`, or `ValueError`
/// naming it: another dtype or rank, a read-only array, or one whose
/// memory another argument of the call already borrows.
fn writeable<'py, T: Element>(
    array: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadwriteArray1<'py, T>> {
    let dtype = if std::mem::size_of::<T>() == 4 {
        "float32"
    } else {
        "float64"
    };
    let array = array.cast::<PyArray1<T>>().map_err(|_| {
        PyValueError::new_err(format!(
            "{name} must be a one-dimensional numpy array of {dtype}, the engine's precision"
        ))
    })?;
    array.try_readwrite().map_err(|e| {
        PyValueError::new_err(match e {
            numpy::BorrowError::NotWriteable => format!("{name} must be writeable"),
            _ => format!(
                "{name} is in use: it shares memory with another argument of this call, \
                 or with an array that another call still running reads or writes"
            ),
        })
    })
}

/// The contiguous values of a writeable array, or `ValueError` naming it.
fn slice_mut<'a, T: Element>(
    array: &'a mut PyReadwriteArray1<'_, T>,
    name: &str,
) -> PyResult<&'a mut [T]> {
    array
        .as_slice_mut()
        .map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous and aligned")))
}

/// Runs `f` on the values of `out` and of `derivatives_out` (when given),
/// both borrowed for writing as arrays of `T` ([`writeable`]); errors name
/// them as `names` says (the caller's names for them).
fn with_writeable<T: Element>(
    out: &Bound<'_, PyAny>,
    derivatives_out: Option<&Bound<'_, PyAny>>,
    (out_name, derivatives_name): &(String, String),
    f: impl FnOnce(&mut [T], Option<&mut [T]>) -> PyResult<()>,
) -> PyResult<()> {
    let mut positions = writeable::<T>(out, out_name)?;
    let mut derivatives = derivatives_out
        .map(|d| writeable::<T>(d, derivatives_name))
        .transpose()?;
    let derivatives = derivatives
        .as_mut()
        .map(|d| slice_mut(d, derivatives_name))
        .transpose()?;
    f(slice_mut(&mut positions, out_name)?, derivatives)
}

/// The sampling of an `evaluate_flat*` call: `samples`, or `params` (with
/// `param_counts` for one list per curve).
fn sampling_spec<'a>(
    samples: Option<u32>,
    params: &'a Option<Input<'_, f64>>,
    param_counts: &'a Option<Input<'_, u64>>,
) -> PyResult<SamplingSpec<'a>> {
    let params = optional_slice(params, "params")?;
    let param_counts = optional_slice(param_counts, "param_counts")?;
    match (samples, params, param_counts) {
        (Some(n), None, None) => Ok(SamplingSpec::Uniform(n)),
        (None, Some(p), None) => Ok(SamplingSpec::Shared(p)),
        (None, Some(p), Some(c)) => Ok(SamplingSpec::PerCurve {
            params: p,
            counts: c,
        }),
        _ => Err(PyValueError::new_err(
            "give samples, or params (with param_counts for one list per curve), not both",
        )),
    }
}

fn parse_backend(name: &str) -> PyResult<Backend> {
    match name {
        "auto" => Ok(Backend::Auto),
        "gpu" => Ok(Backend::Gpu),
        "cpu" => Ok(Backend::Cpu),
        "cpu-reference" => Ok(Backend::CpuReference),
        other => Err(PyValueError::new_err(format!(
            "backend {other:?}: expected \"auto\", \"gpu\", \"cpu\" or \"cpu-reference\""
        ))),
    }
}

fn parse_method(name: &str) -> PyResult<Method> {
    match name {
        "de-casteljau" => Ok(Method::DeCasteljau),
        "bernstein" => Ok(Method::Bernstein),
        "compensated-de-casteljau" => Ok(Method::CompensatedDeCasteljau),
        other => Err(PyValueError::new_err(format!(
            "method {other:?}: expected \"de-casteljau\", \"bernstein\" or \"compensated-de-casteljau\""
        ))),
    }
}

/// The options of an `evaluate_flat*` call: its method, and the work from
/// which the GPU specialises a pipeline to a tier's one curve shape
/// (`None`: the default).
fn eval_options(method: &str, specialise_from_work: Option<u64>) -> PyResult<EvalOptions> {
    let options = EvalOptions::new().with_method(parse_method(method)?);
    Ok(match specialise_from_work {
        Some(work) => options.with_specialise_from_work(work),
        None => options,
    })
}

fn parse_precision(name: Option<&str>) -> PyResult<Option<Precision>> {
    match name {
        None => Ok(None),
        Some("f32" | "float32") => Ok(Some(Precision::F32)),
        Some("f64" | "float64") => Ok(Some(Precision::F64)),
        Some(other) => Err(PyValueError::new_err(format!(
            "precision {other:?}: expected \"f32\" or \"f64\""
        ))),
    }
}

/// How the curves sit in the flat coordinate array.
#[derive(Clone, Copy)]
enum Layout<'a> {
    /// `curves` curves of `points` control points each.
    Uniform { curves: usize, points: usize },
    /// Curve `k` has `counts[k]` control points.
    Ragged(&'a [u64]),
}

impl Layout<'_> {
    fn curves(&self) -> usize {
        match self {
            Layout::Uniform { curves, .. } => *curves,
            Layout::Ragged(counts) => counts.len(),
        }
    }

    /// Control points of curve `k`.
    fn points(&self, k: usize) -> usize {
        match self {
            Layout::Uniform { points, .. } => *points,
            Layout::Ragged(counts) => counts[k] as usize,
        }
    }

    /// Control points over all curves, or `None` past `usize`.
    fn total_points(&self) -> Option<usize> {
        match self {
            Layout::Uniform { curves, points } => curves.checked_mul(*points),
            Layout::Ragged(counts) => counts.iter().try_fold(0usize, |sum, &c| {
                usize::try_from(c).ok().and_then(|c| sum.checked_add(c))
            }),
        }
    }
}

/// The sampling of per-curve jobs (arc length, flattening), which ignore it.
const ONE_SAMPLE: SamplingSpec<'static> = SamplingSpec::Uniform(1);

/// Where each curve is evaluated.
#[derive(Clone, Copy)]
enum SamplingSpec<'a> {
    Uniform(u32),
    /// The same parameters for every curve.
    Shared(&'a [f64]),
    /// Curve `k` takes the next `counts[k]` parameters.
    PerCurve {
        params: &'a [f64],
        counts: &'a [u64],
    },
}

/// Curves as the Python side hands them over: flat coordinates, their
/// layout and optional weights.
#[derive(Clone, Copy)]
struct FlatCurves<'a> {
    coords: &'a [f64],
    dimension: usize,
    layout: Layout<'a>,
    weights: Option<&'a [f64]>,
}

impl<'a> FlatCurves<'a> {
    /// The views of the arrays, or `ValueError` for a non-contiguous one
    /// or a layout given both ways (or neither).
    fn new(
        coords: &'a Input<'_, f64>,
        dimension: usize,
        curves: Option<usize>,
        points_per_curve: Option<usize>,
        counts: &'a Option<Input<'_, u64>>,
        weights: &'a Option<Input<'_, f64>>,
    ) -> PyResult<Self> {
        let counts = optional_slice(counts, "counts")?;
        Ok(FlatCurves {
            coords: slice(coords, "coords")?,
            dimension,
            layout: layout_of(curves, points_per_curve, counts)?,
            weights: optional_slice(weights, "weights")?,
        })
    }
}

/// Builds a batch from flat arrays, checking that the arrays hold what the
/// layout says before any curve is read (each curve is then validated by
/// [`CurveBatch::push_flat`], whose errors name it).
fn build_batch(
    batch: &mut CurveBatch,
    curves: FlatCurves<'_>,
    sampling: SamplingSpec<'_>,
) -> Result<(), Error> {
    let FlatCurves {
        coords,
        dimension,
        layout,
        weights,
    } = curves;
    let points = layout
        .total_points()
        .ok_or_else(|| invalid("points", "the layout's point count overflows".into()))?;
    if points.checked_mul(dimension) != Some(coords.len()) {
        return Err(invalid(
            "points",
            format!(
                "{} coordinates for {points} control points of dimension {dimension}",
                coords.len()
            ),
        ));
    }
    if let Some(w) = weights {
        if w.len() != points {
            return Err(invalid(
                "weights",
                format!(
                    "{} weights for {points} control points: one weight per control point",
                    w.len()
                ),
            ));
        }
    }
    let curves = layout.curves();
    if let SamplingSpec::PerCurve { params, counts } = sampling {
        let total = counts.iter().try_fold(0usize, |sum, &c| {
            usize::try_from(c).ok().and_then(|c| sum.checked_add(c))
        });
        if counts.len() != curves || total != Some(params.len()) {
            return Err(invalid(
                "params",
                format!(
                    "{} parameter lists holding {} values for {curves} curves",
                    counts.len(),
                    params.len()
                ),
            ));
        }
    }
    // Equal curves with one sampling: validated on every core, parameters
    // stored once.
    match (layout, sampling) {
        (Layout::Uniform { curves, points }, SamplingSpec::Uniform(n)) => {
            return batch.set_uniform(
                curves,
                points,
                dimension,
                coords,
                weights,
                Sampling::Uniform(n),
            );
        }
        (Layout::Uniform { curves, points }, SamplingSpec::Shared(p)) => {
            return batch.set_uniform(
                curves,
                points,
                dimension,
                coords,
                weights,
                Sampling::Params(p),
            );
        }
        _ => {}
    }
    batch.clear();
    batch.try_reserve(curves, coords.len())?;
    let (mut coord_at, mut param_at) = (0usize, 0usize);
    for k in 0..curves {
        let n = layout.points(k);
        let curve_coords = &coords[coord_at * dimension..(coord_at + n) * dimension];
        let curve_weights = weights.map(|w| &w[coord_at..coord_at + n]);
        coord_at += n;
        let curve_sampling = match sampling {
            SamplingSpec::Uniform(samples) => Sampling::Uniform(samples),
            SamplingSpec::Shared(params) => Sampling::Params(params),
            SamplingSpec::PerCurve { params, counts } => {
                let m = counts[k] as usize;
                param_at += m;
                Sampling::Params(&params[param_at - m..param_at])
            }
        };
        batch.push_flat(dimension, curve_coords, curve_weights, curve_sampling)?;
    }
    Ok(())
}

/// A gputess engine opened once and shared: the backend chosen, the GPU
/// device when that backend needs one.
#[pyclass(frozen, module = "gputess._native")]
struct Engine {
    evaluator: Evaluator,
    /// The GPU for rendering when the evaluator runs on the CPU, opened at
    /// the first render.
    render_device: OnceLock<Result<GpuEngine, Error>>,
    /// Batches kept between calls, so that building the next one writes
    /// into memory already faulted in (one per thread working at once).
    spare_batches: Mutex<Vec<CurveBatch>>,
}

/// The most memory one spare batch may keep between calls.
const MAX_SPARE_BATCH_BYTES: usize = 512 << 20;

impl Engine {
    /// Runs `f` on the batch of `curves` sampled by `sampling`, built in
    /// a spare batch when there is one.
    fn with_batch<T>(
        &self,
        curves: FlatCurves<'_>,
        sampling: SamplingSpec<'_>,
        f: impl FnOnce(&CurveBatch) -> Result<T, Error>,
    ) -> Result<T, Error> {
        let spare = self.spare_batches.lock().ok().and_then(|mut s| s.pop());
        let mut batch = spare.unwrap_or_default();
        let result = build_batch(&mut batch, curves, sampling).and_then(|()| f(&batch));
        if batch.allocated_bytes() <= MAX_SPARE_BATCH_BYTES {
            batch.clear();
            if let Ok(mut spares) = self.spare_batches.lock() {
                spares.push(batch);
            }
        }
        result
    }

    fn gpu(&self) -> Option<&GpuEngine> {
        self.evaluator.engine()
    }

    fn render_engine(&self) -> Result<&GpuEngine, Error> {
        if let Some(engine) = self.gpu() {
            return Ok(engine);
        }
        self.render_device
            .get_or_init(GpuEngine::new)
            .as_ref()
            .map_err(Clone::clone)
    }
}

#[pymethods]
impl Engine {
    #[new]
    #[pyo3(signature = (backend = "auto", precision = None, max_pipelines = None))]
    fn new(
        py: Python<'_>,
        backend: &str,
        precision: Option<&str>,
        max_pipelines: Option<usize>,
    ) -> PyResult<Self> {
        let backend = parse_backend(backend)?;
        let precision = parse_precision(precision)?;
        if let (Backend::CpuReference, Some(Precision::F32)) = (backend, precision) {
            return Err(PyValueError::new_err(
                "precision \"f32\": the reference computes in f64; Engine(backend=\"cpu\", precision=\"f32\") computes in f32",
            ));
        }
        let options = gputess::gpu::EngineOptions::new()
            .with_max_pipelines(max_pipelines.unwrap_or(gputess::gpu::DEFAULT_MAX_PIPELINES));
        let evaluator = py
            .detach(|| Evaluator::with_engine_options(backend, precision, &options))
            .map_err(py_error)?;
        Ok(Engine {
            evaluator,
            render_device: OnceLock::new(),
            spare_batches: Mutex::new(Vec::new()),
        })
    }

    /// `backend`, `precision`, `reason`, `adapter` (a dict, or `None`
    /// when the backend opened no GPU), `pipelines_built` (the GPU
    /// engine's compute pipeline builds so far, or `None`) and
    /// `pipelines_kept` (those its cache holds now, or `None`).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let info = PyDict::new(py);
        info.set_item("backend", self.evaluator.backend().to_string())?;
        info.set_item("precision", self.evaluator.precision().to_string())?;
        info.set_item("reason", self.evaluator.reason())?;
        match self.gpu() {
            Some(engine) => {
                let a = engine.adapter_info();
                let adapter = PyDict::new(py);
                adapter.set_item("name", &a.name)?;
                adapter.set_item("backend", format!("{:?}", a.backend))?;
                adapter.set_item("device_type", format!("{:?}", a.device_type))?;
                adapter.set_item("driver", &a.driver)?;
                adapter.set_item("driver_info", &a.driver_info)?;
                info.set_item("adapter", adapter)?;
                info.set_item(
                    "pipelines_built",
                    engine.pipelines_built().map_err(py_error)?,
                )?;
                info.set_item("pipelines_kept", engine.pipelines_kept().map_err(py_error)?)?;
            }
            None => {
                info.set_item("adapter", py.None())?;
                info.set_item("pipelines_built", py.None())?;
                info.set_item("pipelines_kept", py.None())?;
            }
        }
        Ok(info)
    }

    /// Evaluates curves given as flat arrays; returns `(positions,
    /// derivatives or None)`, flat, in the engine's precision.
    #[pyo3(signature = (
        coords, dimension, curves = None, points_per_curve = None, counts = None,
        weights = None, samples = None, params = None, param_counts = None,
        method = "de-casteljau", derivatives = false, max_output_bytes = None,
        specialise_from_work = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate_flat(
        &self,
        py: Python<'_>,
        coords: Input<'_, f64>,
        dimension: usize,
        curves: Option<usize>,
        points_per_curve: Option<usize>,
        counts: Option<Input<'_, u64>>,
        weights: Option<Input<'_, f64>>,
        samples: Option<u32>,
        params: Option<Input<'_, f64>>,
        param_counts: Option<Input<'_, u64>>,
        method: &str,
        derivatives: bool,
        max_output_bytes: Option<u64>,
        specialise_from_work: Option<u64>,
    ) -> PyResult<(Py<PyAny>, Option<Py<PyAny>>)> {
        let flat = FlatCurves::new(
            &coords,
            dimension,
            curves,
            points_per_curve,
            &counts,
            &weights,
        )?;
        let sampling = sampling_spec(samples, &params, &param_counts)?;
        let mut options = eval_options(method, specialise_from_work)?.with_derivatives(derivatives);
        if let Some(cap) = max_output_bytes {
            options = options.with_max_output_bytes(cap);
        }
        let output = py
            .detach(|| {
                self.with_batch(flat, sampling, |batch| {
                    self.evaluator.evaluate(batch, &options)
                })
            })
            .map_err(py_error)?;
        Ok(match output {
            Output::F32(out) => {
                let (p, d) = out.into_parts();
                (owned(py, p), d.map(|d| owned(py, d)))
            }
            Output::F64(out) => {
                let (p, d) = out.into_parts();
                (owned(py, p), d.map(|d| owned(py, d)))
            }
        })
    }

    /// `evaluate_flat` into `out`, and the derivatives into
    /// `derivatives_out` when it is given: flat, contiguous, writeable
    /// arrays of the engine's precision, each as long as the batch's
    /// output scalars, sharing memory with no other argument. Nothing is
    /// allocated for the output (so no output cap applies). Errors call
    /// the two arrays by `names`.
    #[pyo3(signature = (
        out, derivatives_out, coords, dimension, curves = None, points_per_curve = None,
        counts = None, weights = None, samples = None, params = None, param_counts = None,
        method = "de-casteljau", specialise_from_work = None,
        names = (String::from("out"), String::from("derivatives_out"))
    ))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate_flat_into(
        &self,
        py: Python<'_>,
        out: &Bound<'_, PyAny>,
        derivatives_out: Option<&Bound<'_, PyAny>>,
        coords: Input<'_, f64>,
        dimension: usize,
        curves: Option<usize>,
        points_per_curve: Option<usize>,
        counts: Option<Input<'_, u64>>,
        weights: Option<Input<'_, f64>>,
        samples: Option<u32>,
        params: Option<Input<'_, f64>>,
        param_counts: Option<Input<'_, u64>>,
        method: &str,
        specialise_from_work: Option<u64>,
        names: (String, String),
    ) -> PyResult<()> {
        let flat = FlatCurves::new(
            &coords,
            dimension,
            curves,
            points_per_curve,
            &counts,
            &weights,
        )?;
        let sampling = sampling_spec(samples, &params, &param_counts)?;
        let options = eval_options(method, specialise_from_work)?;
        let run = |into: OutputInto<'_>| {
            py.detach(|| {
                self.with_batch(flat, sampling, |batch| {
                    self.evaluator.evaluate_into(batch, &options, into)
                })
            })
            .map_err(py_error)
        };
        match self.evaluator.precision() {
            Precision::F32 => {
                with_writeable::<f32>(out, derivatives_out, &names, |positions, derivatives| {
                    run(OutputInto::F32 {
                        positions,
                        derivatives,
                    })
                })
            }
            Precision::F64 => {
                with_writeable::<f64>(out, derivatives_out, &names, |positions, derivatives| {
                    run(OutputInto::F64 {
                        positions,
                        derivatives,
                    })
                })
            }
        }
    }

    /// Arc lengths of curves given as flat arrays (the f64 reference on
    /// the CPU backends, the f32 kernels on the GPU).
    #[pyo3(signature = (coords, dimension, curves = None, points_per_curve = None, counts = None, weights = None, accuracy = gputess::curve::arclength::DEFAULT_ACCURACY))]
    #[allow(clippy::too_many_arguments)]
    fn arclength(
        &self,
        py: Python<'_>,
        coords: Input<'_, f64>,
        dimension: usize,
        curves: Option<usize>,
        points_per_curve: Option<usize>,
        counts: Option<Input<'_, u64>>,
        weights: Option<Input<'_, f64>>,
        accuracy: f64,
    ) -> PyResult<Py<PyAny>> {
        let flat = FlatCurves::new(
            &coords,
            dimension,
            curves,
            points_per_curve,
            &counts,
            &weights,
        )?;
        enum Lengths {
            F32(Vec<f32>),
            F64(Vec<f64>),
        }
        let lengths = py
            .detach(|| {
                gputess::curve::arclength::check_accuracy(accuracy)?;
                self.with_batch(flat, ONE_SAMPLE, |batch| match self.gpu() {
                    Some(engine) => engine.arc_lengths(batch).map(Lengths::F32),
                    None => cpu::arc_lengths(batch, accuracy).map(Lengths::F64),
                })
            })
            .map_err(py_error)?;
        Ok(match lengths {
            Lengths::F32(v) => owned(py, v),
            Lengths::F64(v) => owned(py, v),
        })
    }

    /// Flattens curves given as flat arrays into polylines within
    /// `tolerance`; returns `(vertices, parameters, vertex counts)`.
    #[pyo3(signature = (coords, dimension, curves = None, points_per_curve = None, counts = None, weights = None, tolerance = 1e-3, max_segments = None))]
    #[allow(clippy::too_many_arguments)]
    fn flatten(
        &self,
        py: Python<'_>,
        coords: Input<'_, f64>,
        dimension: usize,
        curves: Option<usize>,
        points_per_curve: Option<usize>,
        counts: Option<Input<'_, u64>>,
        weights: Option<Input<'_, f64>>,
        tolerance: f64,
        max_segments: Option<u64>,
    ) -> PyResult<(Py<PyAny>, Py<PyAny>, Py<PyAny>)> {
        let flat = FlatCurves::new(
            &coords,
            dimension,
            curves,
            points_per_curve,
            &counts,
            &weights,
        )?;
        let cap = max_segments.unwrap_or(gputess::curve::flatten::DEFAULT_MAX_SEGMENTS);
        enum Flat {
            F32(gputess::curve::flatten::Flattened<f32>),
            F64(gputess::curve::flatten::Flattened<f64>),
        }
        let flat = py
            .detach(|| {
                gputess::curve::flatten::check_tolerance(tolerance)?;
                self.with_batch(flat, ONE_SAMPLE, |batch| match self.gpu() {
                    Some(engine) => engine.flatten(batch, tolerance, cap).map(Flat::F32),
                    None => cpu::flatten(batch, tolerance, cap).map(Flat::F64),
                })
            })
            .map_err(py_error)?;
        fn parts<S: Element + Copy>(
            py: Python<'_>,
            f: &gputess::curve::flatten::Flattened<S>,
        ) -> (Py<PyAny>, Py<PyAny>, Py<PyAny>) {
            let vertices: Vec<u64> = (0..f.len()).map(|i| f.span(i).samples as u64).collect();
            (
                owned(py, f.points().to_vec()),
                owned(
                    py,
                    (0..f.len())
                        .flat_map(|i| f.curve_params(i).to_vec())
                        .collect(),
                ),
                owned(py, vertices),
            )
        }
        Ok(match &flat {
            Flat::F32(f) => parts(py, f),
            Flat::F64(f) => parts(py, f),
        })
    }

    /// Tessellates tensor-product patches given as one flat array, `u`
    /// running fastest; returns `(positions, normals, uvs, indices,
    /// vertex counts per patch, index counts per patch)`, flat.
    #[pyo3(signature = (coords, patches, degree_u, degree_v, weights = None, grid = None, tolerance = None, max_output_bytes = None))]
    #[allow(clippy::too_many_arguments)]
    fn tessellate(
        &self,
        py: Python<'_>,
        coords: Input<'_, f64>,
        patches: usize,
        degree_u: usize,
        degree_v: usize,
        weights: Option<Input<'_, f64>>,
        grid: Option<(u32, u32)>,
        tolerance: Option<f64>,
        max_output_bytes: Option<u64>,
    ) -> PyResult<MeshArrays> {
        let coords = slice(&coords, "coords")?;
        let weights = optional_slice(&weights, "weights")?;
        let cap = max_output_bytes.unwrap_or_else(default_max_output_bytes);
        enum Tessellated {
            F32(Mesh<f32>),
            F64(Mesh<f64>),
        }
        let mesh = py
            .detach(|| {
                let patches = build_patches(coords, patches, degree_u, degree_v, weights)?;
                enum How {
                    Grid(Grid),
                    Tolerance(f64),
                }
                let how = match (grid, tolerance) {
                    (Some((u, v)), None) => How::Grid(Grid { u, v }),
                    (None, Some(t)) => How::Tolerance(t),
                    _ => {
                        return Err(invalid(
                            "grid",
                            "give grid or tolerance, not both and not neither".into(),
                        ))
                    }
                };
                match (self.gpu(), how) {
                    (Some(engine), How::Grid(grid)) => {
                        engine.tessellate(&patches, grid, cap).map(Tessellated::F32)
                    }
                    (Some(engine), How::Tolerance(t)) => {
                        let rates = engine.adaptive_rates(&patches, t)?;
                        engine
                            .tessellate_adaptive(&patches, &rates, cap)
                            .map(Tessellated::F32)
                    }
                    (None, How::Grid(grid)) => {
                        gputess::surface::tessellate_uniform(&patches, grid, cap)
                            .map(Tessellated::F64)
                    }
                    (None, How::Tolerance(t)) => {
                        let rates = gputess::surface::adaptive_rates(&patches, t)?;
                        gputess::surface::tessellate_adaptive(&patches, &rates, cap)
                            .map(Tessellated::F64)
                    }
                }
            })
            .map_err(py_error)?;
        Ok(match mesh {
            Tessellated::F32(m) => mesh_arrays(py, m),
            Tessellated::F64(m) => mesh_arrays(py, m),
        })
    }

    /// Contours `f(x, y) = 0` over `[xmin, xmax] x [ymin, ymax]` on a
    /// grid of `resolution` cells along the longer side; returns a list of
    /// `(vertices, closed)` and the number of cells skipped.
    #[pyo3(signature = (expression, bounds, resolution = 512, max_crossings = None))]
    fn implicit(
        &self,
        py: Python<'_>,
        expression: &str,
        bounds: (f64, f64, f64, f64),
        resolution: u32,
        max_crossings: Option<u64>,
    ) -> PyResult<(Pieces, u64)> {
        use gputess::implicit::{self, ContourOptions, Expr};
        let (xmin, ymin, xmax, ymax) = bounds;
        let contours = py
            .detach(|| {
                let f = Expr::parse_2d(expression).map_err(Error::from)?;
                let area = implicit::Bounds::new([xmin, ymin], [xmax, ymax])?;
                let grid = implicit::Grid::new(area, resolution)?;
                let options = ContourOptions {
                    max_crossings: max_crossings.unwrap_or(implicit::DEFAULT_MAX_CROSSINGS),
                };
                match self.gpu() {
                    Some(engine) => engine.contour(&f, &grid, &options),
                    None => Ok(implicit::contour(&f, &grid, &options)?),
                }
            })
            .map_err(py_error)?;
        let lines = contours
            .polylines
            .into_iter()
            .map(|line| {
                let flat: Vec<f64> = bytemuck::cast_slice(&line.points).to_vec();
                (owned(py, flat), line.closed)
            })
            .collect();
        Ok((lines, contours.skipped_cells))
    }

    /// Renders a scene (JSON text, a JSON file, or `None` for the teapot)
    /// to RGBA8 pixels, rows top to bottom; returns the flat bytes, or
    /// writes a PNG to `png_path` (whole or not at all) and returns `None`.
    #[pyo3(signature = (scene_json = None, scene_path = None, width = 800, height = 600, png_path = None))]
    fn render(
        &self,
        py: Python<'_>,
        scene_json: Option<&str>,
        scene_path: Option<&str>,
        width: u32,
        height: u32,
        png_path: Option<&str>,
    ) -> PyResult<Option<Py<PyAny>>> {
        let image = py
            .detach(|| {
                let mut input = match (scene_json, scene_path) {
                    (Some(_), Some(_)) => {
                        return Err(invalid(
                            "scene",
                            "give JSON text or a path, not both".into(),
                        ))
                    }
                    (_, Some(path)) => Some(RenderInput::read(Path::new(path))?),
                    _ => None,
                };
                // Moved out: the input is kept only to name its errors.
                let scene = match (&mut input, scene_json) {
                    (Some(input), _) => std::mem::take(&mut input.scene),
                    (None, Some(text)) => gputess::render::parse_scene(text, Path::new("."))?,
                    (None, None) => gputess::render::default_scene(),
                };
                let engine = self.render_engine().map_err(|e| match e {
                    // Rendering has no CPU fallback to suggest.
                    Error::NoAdapter { requested, .. } => Error::Device(format!(
                        "rendering needs a GPU adapter and none was found ({requested}); install \
                         Mesa's software Vulkan driver (lavapipe): `apt-get install \
                         mesa-vulkan-drivers libvulkan1`, and set WGPU_BACKEND=vulkan (or gl)"
                    )),
                    other => other,
                })?;
                let renderer = gputess::render::Renderer::new(engine)?;
                let frame = renderer
                    .render(&scene, &gputess::render::RenderOptions::new(width, height))
                    .map_err(|e| match &input {
                        Some(input) => input.name_error(e),
                        None => e,
                    })?;
                match png_path {
                    Some(path) => frame.image.save_png(Path::new(path)).map(|()| None),
                    None => Ok(Some(frame.image.pixels)),
                }
            })
            .map_err(py_error)?;
        Ok(image.map(|pixels| owned(py, pixels)))
    }
}

fn layout_of(
    curves: Option<usize>,
    points_per_curve: Option<usize>,
    counts: Option<&[u64]>,
) -> PyResult<Layout<'_>> {
    match (curves, points_per_curve, counts) {
        (Some(curves), Some(points), None) => Ok(Layout::Uniform { curves, points }),
        (None, None, Some(counts)) => Ok(Layout::Ragged(counts)),
        _ => Err(PyValueError::new_err(
            "give curves and points_per_curve (a uniform batch) or counts (a ragged one)",
        )),
    }
}

/// Patches from flat coordinates, `(degree_u + 1) (degree_v + 1)` points
/// each, `u` running fastest; errors name the patch.
fn build_patches(
    coords: &[f64],
    patches: usize,
    degree_u: usize,
    degree_v: usize,
    weights: Option<&[f64]>,
) -> Result<Vec<BezierPatch>, Error> {
    let per_patch = (degree_u + 1)
        .checked_mul(degree_v + 1)
        .ok_or_else(|| invalid("patches", "the degrees overflow".into()))?;
    let points = per_patch.checked_mul(patches);
    if points.and_then(|p| p.checked_mul(3)) != Some(coords.len()) {
        return Err(invalid(
            "patches",
            format!(
                "{} coordinates for {patches} patches of degree ({degree_u}, {degree_v}) in 3D",
                coords.len()
            ),
        ));
    }
    if weights.is_some_and(|w| Some(w.len()) != points) {
        return Err(invalid(
            "weights",
            "one weight per control point of every patch".into(),
        ));
    }
    let mut out = Vec::new();
    out.try_reserve_exact(patches)
        .map_err(|e| Error::TooLarge(format!("{patches} patches: {e}")))?;
    for p in 0..patches {
        let flat = &coords[p * per_patch * 3..(p + 1) * per_patch * 3];
        let pts: Vec<[f64; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let problem = |problem| Error::InvalidPatch { patch: p, problem };
        let mut patch = BezierPatch::new(degree_u, degree_v, pts).map_err(problem)?;
        if let Some(w) = weights {
            let w = w[p * per_patch..(p + 1) * per_patch].to_vec();
            patch = patch.with_weights(w).map_err(problem)?;
        }
        out.push(patch);
    }
    Ok(out)
}

/// A mesh's arrays, flat, as numpy arrays that own them.
fn mesh_arrays<S: Element + bytemuck::Pod>(py: Python<'_>, mesh: Mesh<S>) -> MeshArrays {
    // [S; 3] and S share their alignment, so the vectors are reinterpreted
    // in place; a copy is the fallback should that ever not hold.
    fn flat<S: bytemuck::Pod, const N: usize>(v: Vec<[S; N]>) -> Vec<S> {
        bytemuck::allocation::try_cast_vec(v)
            .unwrap_or_else(|(_, v)| bytemuck::cast_slice(&v).to_vec())
    }
    let vertex_counts: Vec<u64> = mesh
        .patches
        .iter()
        .map(|r| u64::from(r.vertex_count))
        .collect();
    let index_counts: Vec<u64> = mesh
        .patches
        .iter()
        .map(|r| u64::from(r.index_count))
        .collect();
    (
        owned(py, flat(mesh.positions)),
        owned(py, flat(mesh.normals)),
        owned(py, flat(mesh.uvs)),
        owned(py, mesh.indices),
        owned(py, vertex_counts),
        owned(py, index_counts),
    )
}

/// Componentwise error bounds of an evaluation at shared parameters
/// (`gputess::gpu::accuracy`): `kind` "f32" is the GPU kernels' and the
/// fast CPU backend's f32 bound, "f64" the fast CPU backend's f64 bound,
/// "compensated" that of the compensated method; returns `(positions,
/// derivatives)`, flat, laid out as the evaluation's output.
#[pyfunction]
#[pyo3(signature = (coords, dimension, curves, points_per_curve, params, weights = None, kind = "f32"))]
#[allow(clippy::too_many_arguments)]
fn error_bounds(
    py: Python<'_>,
    coords: Input<'_, f64>,
    dimension: usize,
    curves: usize,
    points_per_curve: usize,
    params: Input<'_, f64>,
    weights: Option<Input<'_, f64>>,
    kind: &str,
) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    use gputess::gpu::accuracy;
    let coords = slice(&coords, "coords")?;
    let params = slice(&params, "params")?;
    let weights = optional_slice(&weights, "weights")?;
    let bound: fn(&gputess::curve::BezierView<'_>, f64) -> accuracy::ErrorBounds = match kind {
        "f32" => accuracy::error_bounds,
        "f64" => accuracy::error_bounds_in::<f64>,
        "compensated" => accuracy::compensated_bounds,
        other => {
            return Err(PyValueError::new_err(format!(
                "kind {other:?}: expected \"f32\", \"f64\" or \"compensated\""
            )))
        }
    };
    let (positions, derivatives) = py
        .detach(|| {
            let batch = CurveBatch::from_uniform(
                curves,
                points_per_curve,
                dimension,
                coords,
                weights,
                Sampling::Params(params),
            )?;
            let values = curves
                .checked_mul(params.len())
                .and_then(|n| n.checked_mul(dimension))
                .unwrap_or(usize::MAX);
            let (mut p, mut d) = (Vec::new(), Vec::new());
            p.try_reserve_exact(values)
                .and_then(|()| d.try_reserve_exact(values))
                .map_err(|e| Error::TooLarge(format!("{values} bounds: {e}")))?;
            for i in 0..batch.len() {
                for &t in params {
                    let b = bound(&batch.curve(i), t);
                    p.extend_from_slice(&b.position);
                    d.extend_from_slice(&b.derivative);
                }
            }
            Ok::<_, Error>((p, d))
        })
        .map_err(py_error)?;
    Ok((owned(py, positions), owned(py, derivatives)))
}

/// The parameters at which the f32 kernels evaluate `samples` uniform
/// samples, `j * fl32(1 / (samples - 1))` rounded to f32, or with `f64`
/// those of the f64 kernels, `j * fl64(1 / (samples - 1))` rounded to
/// f64; the last one exactly 1 in both. An array over `max_output_bytes`
/// (by default the evaluations' cap, half the memory the process can get)
/// raises `ValueError` before anything is allocated.
#[pyfunction]
#[pyo3(signature = (samples, f64 = false, max_output_bytes = None))]
fn kernel_parameters(
    py: Python<'_>,
    samples: u32,
    f64: bool,
    max_output_bytes: Option<u64>,
) -> PyResult<Py<PyAny>> {
    fn parameters<T: Element>(
        py: Python<'_>,
        samples: u32,
        cap: u64,
        at: impl Fn(u32) -> T,
    ) -> PyResult<Py<PyAny>> {
        let bytes = u64::from(samples) * std::mem::size_of::<T>() as u64;
        if bytes > cap {
            return Err(PyValueError::new_err(format!(
                "kernel_parameters: {samples} parameters take {bytes} bytes, over the cap of \
                 {cap} bytes (raise it with max_output_bytes=)"
            )));
        }
        let mut t: Vec<T> = Vec::new();
        t.try_reserve_exact(samples as usize)
            .map_err(|e| PyMemoryError::new_err(format!("{samples} parameters: {e}")))?;
        t.extend((0..samples).map(at));
        Ok(owned(py, t))
    }
    let cap = max_output_bytes.unwrap_or_else(default_max_output_bytes);
    if f64 {
        parameters(py, samples, cap, |j| {
            gputess::gpu::kernel_parameter_f64(j, samples)
        })
    } else {
        parameters(py, samples, cap, |j| {
            gputess::gpu::kernel_parameter(j, samples)
        })
    }
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Engine>()?;
    m.add_function(wrap_pyfunction!(error_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(kernel_parameters, m)?)?;
    m.add("DeviceError", m.py().get_type::<DeviceError>())?;
    m.add("MAX_DEGREE", gputess::curve::MAX_DEGREE)?;
    m.add("MAX_DIMENSION", gputess::curve::MAX_DIMENSION)?;
    m.add("MAX_PATCH_DEGREE", gputess::surface::MAX_PATCH_DEGREE)?;
    m.add("GPU_MAX_DEGREE", gputess::gpu::GPU_MAX_DEGREE)?;
    Ok(())
}
