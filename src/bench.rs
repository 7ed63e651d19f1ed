//! Side-by-side measurements of the backends on one batch, shared by
//! `gputess bench` and `cargo bench`: the GPU's store-only floor, each
//! kernel alone, the GPU end to end, the CPU's write floor, the fast CPU
//! backend (f32 and f64, fresh or reused output, derivatives, rational),
//! a plain f64 de Casteljau as a peer, the CPU reference, and the peak host
//! memory of the GPU end-to-end call. Each row has a stable id
//! ([`Row::id`]) and [`Measurements::to_json`] prints them for scripts.
//!
//! Every variant runs once per round, interleaved, and the medians are
//! compared, so that a noisy machine slows all of them alike.

use std::fmt;
use std::time::Instant;

use crate::batch::{CurveBatch, Sampling};
use crate::cpu;
use crate::error::Error;
use crate::eval::{EvalOptions, Method};
use crate::gpu::{DeviceMesh, Engine};
use crate::surface::{self, BezierPatch, Grid, Mesh, PatchRates};

/// `curves` 2D Bézier curves of `degree` with control points in
/// `[-1, 1]^2`, each at `samples` uniform parameters, from a fixed-seed
/// generator (the same batch on every machine).
///
/// ```
/// let batch = gputess::bench::random_curves(10, 3, 64)?;
/// assert_eq!((batch.len(), batch.total_points()), (10, 640));
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::InvalidCurve`] if `samples` is 0 or `degree` is over
/// [`crate::curve::MAX_DEGREE`]; [`Error::InvalidOption`] for no curves or
/// more than memory holds.
pub fn random_curves(curves: usize, degree: usize, samples: u32) -> Result<CurveBatch, Error> {
    // A 64-bit LCG (Knuth's MMIX constants); the top 24 bits are uniform.
    let mut state: u64 = 0x853c_49e6_748f_ea9b;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        f64::from((state >> 40) as u32) / f64::from(1u32 << 24) * 2.0 - 1.0
    };
    let coords_per_curve = (degree + 1) * 2;
    let coord_bytes = curves
        .checked_mul(coords_per_curve * 8)
        .filter(|&b| b as u64 <= crate::eval::default_max_output_bytes());
    if curves == 0 || coord_bytes.is_none() {
        return Err(Error::InvalidOption {
            option: "--curves",
            reason: format!(
                "{curves} curves: must be at least 1, and their control points must fit in memory"
            ),
        });
    }
    let mut batch = CurveBatch::new();
    batch.try_reserve(curves, curves * coords_per_curve)?;
    let mut coords = Vec::with_capacity(coords_per_curve);
    for _ in 0..curves {
        coords.clear();
        coords.extend((0..coords_per_curve).map(|_| next()));
        batch.push_flat(2, &coords, None, Sampling::Uniform(samples))?;
    }
    Ok(batch)
}

/// One variant of [`measure`]: what ran and its median.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// A stable identifier for scripts: `floor`, `gpu-kernel-de-casteljau`,
    /// `gpu-copy` (the device's copy bandwidth), `gpu-kernel-bernstein`,
    /// `gpu-end-to-end`, `gpu-end-to-end-into`, `gpu-f64-into` and
    /// `gpu-f64-bernstein-into` (where the device has `SHADER_F64`),
    /// `cpu-write-floor`, `cpu-blend-floor` (the least time the CPU's
    /// arithmetic needs for the batch's de Casteljau blends: what no
    /// de Casteljau kernel of a software adapter on these cores can beat),
    /// `gpu-kernel-compensated` and `gpu-kernel-compensated-generic`
    /// (where the self-test passes), `cpu-f32`,
    /// `cpu-f32-from-array`, `cpu-f32-into`, `cpu-f32-compensated`, `cpu-f64`, `cpu-f64-into`,
    /// `cpu-f32-derivatives`, `cpu-f32-derivatives-into`, `cpu-f32-rational`,
    /// `cpu-f32-rational-into`, `cpu-plain-de-casteljau`, `cpu-reference`.
    pub id: &'static str,
    /// What the row measures, for people.
    pub label: &'static str,
    /// Median wall time of one run, in seconds.
    pub median: f64,
    /// Median device time of one run, in seconds, from timestamp queries
    /// (the GPU kernel and floor rows, where the device has them).
    pub device_median: Option<f64>,
    /// Output bytes one run writes.
    pub bytes: u64,
}

/// The result of [`measure`]: medians in seconds, one [`Row`] per variant.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurements {
    /// The adapter, as [`Engine::describe`] puts it; `None` without one.
    pub adapter: Option<String>,
    /// CPU threads the fast backend ran on.
    pub threads: usize,
    /// Curves in the batch.
    pub curves: usize,
    /// Degree of the curves.
    pub degree: usize,
    /// Output points.
    pub points: usize,
    /// Bytes of f32 positions written.
    pub output_bytes: u64,
    /// Rounds the medians are taken over.
    pub rounds: usize,
    /// Every variant measured, in the order of [`Row::id`]'s list.
    pub rows: Vec<Row>,
    /// Host memory the GPU end-to-end call added at its peak (Linux only).
    pub peak_host_bytes: Option<u64>,
}

impl Measurements {
    /// The row with this id.
    #[must_use]
    pub fn row(&self, id: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.id == id)
    }

    /// The median of the row with this id, in seconds.
    #[must_use]
    pub fn median(&self, id: &str) -> Option<f64> {
        self.row(id).map(|r| r.median)
    }

    /// The floor rows are divided by: the GPU's store-only kernel, or
    /// without a GPU the CPU's own write floor.
    fn floor(&self) -> Option<f64> {
        self.median("floor")
            .or_else(|| self.median("cpu-write-floor"))
    }

    /// The rows as JSON: the batch, then one object per row with `id`,
    /// `label`, `median_ms`, `points_per_s`, `bytes_per_s` and
    /// `ratio_to_floor` (to `floor`, the GPU store-only kernel, or to
    /// `cpu-write-floor` without a GPU).
    #[must_use]
    pub fn to_json(&self) -> serde_json::Value {
        let floor = self.floor();
        let rows: Vec<_> = self
            .rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "id": r.id,
                    "label": r.label,
                    "median_ms": r.median * 1e3,
                    "device_median_ms": r.device_median.map(|d| d * 1e3),
                    "points_per_s": self.points as f64 / r.median,
                    "bytes_per_s": r.bytes as f64 / r.median,
                    "ratio_to_floor": floor.map(|f| r.median / f),
                })
            })
            .collect();
        serde_json::json!({
            "adapter": self.adapter,
            "threads": self.threads,
            "cpu_instruction_set": crate::cpu::fast::InstructionSet::detected().name(),
            "curves": self.curves,
            "degree": self.degree,
            "dimension": 2,
            "samples_per_curve": self.points / self.curves.max(1),
            "points": self.points,
            "rounds": self.rounds,
            "huge_pages": huge_pages_requested(),
            "peak_host_bytes_gpu_end_to_end": self.peak_host_bytes,
            "rows": rows,
        })
    }
}

/// Whether glibc's allocator was asked for transparent huge pages (the
/// `gputess` command line asks where the kernel offers them on request;
/// a library user sets `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`): fresh
/// outputs then fault a 2 MiB page at a time instead of 4 KiB.
#[must_use]
pub fn huge_pages_requested() -> bool {
    std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.contains("glibc.malloc.hugetlb=1"))
}

/// The same batch with random weights in `[0.5, 2]` on every curve (fixed
/// seed), for the rational rows.
/// Every row id [`measure`] knows, in the order it measures them (see
/// [`Row::id`]).
pub const ROW_IDS: [&str; 26] = [
    "floor",
    "gpu-copy",
    "gpu-kernel-de-casteljau",
    "gpu-kernel-bernstein",
    "gpu-kernel-de-casteljau-generic",
    "gpu-kernel-bernstein-generic",
    "gpu-kernel-compensated",
    "gpu-kernel-compensated-generic",
    "gpu-end-to-end",
    "gpu-end-to-end-into",
    "gpu-f64-into",
    "gpu-f64-bernstein-into",
    "cpu-write-floor",
    "cpu-blend-floor",
    "cpu-f32",
    "cpu-f32-from-array",
    "cpu-f32-into",
    "cpu-f32-compensated",
    "cpu-f64",
    "cpu-f64-into",
    "cpu-f32-derivatives",
    "cpu-f32-derivatives-into",
    "cpu-f32-rational",
    "cpu-f32-rational-into",
    "cpu-plain-de-casteljau",
    "cpu-reference",
];

/// Which rows [`measure`] times. The two floors (`floor`, on a GPU, and
/// `cpu-write-floor`) always run, since every ratio is taken to them.
///
/// ```
/// use gputess::bench::RowSelection;
/// let only = RowSelection::only(["gpu-kernel-de-casteljau", "cpu-f32*"])?;
/// assert!(only.wants("cpu-f32-into") && only.wants("floor"));
/// assert!(!only.wants("gpu-kernel-bernstein"));
/// assert!(RowSelection::only(["gpu-kernel-typo"]).is_err());
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RowSelection {
    /// Ids, or prefixes ending in `*`; `None` for every row.
    patterns: Option<Vec<String>>,
}

impl RowSelection {
    /// Every row.
    #[must_use]
    pub fn all() -> Self {
        Self::default()
    }

    /// The rows whose id is one of `patterns`, or starts with one that
    /// ends in `*` (`gpu-kernel*`), plus the floors; `all` selects every
    /// row.
    ///
    /// # Errors
    /// [`Error::InvalidOption`] naming a pattern that selects no row.
    pub fn only<I, S>(patterns: I) -> Result<Self, Error>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let patterns: Vec<String> = patterns.into_iter().map(Into::into).collect();
        for pattern in &patterns {
            Self::check_pattern(pattern).map_err(|reason| Error::InvalidOption {
                option: "--rows",
                reason,
            })?;
        }
        if patterns.iter().any(|p| p == "all") {
            return Ok(Self::all());
        }
        Ok(Self {
            patterns: Some(patterns),
        })
    }

    /// Whether `pattern` names a row (or is `all`); the reason if not.
    ///
    /// # Errors
    /// What is wrong with `pattern`, with the list of ids.
    pub fn check_pattern(pattern: &str) -> Result<(), String> {
        if pattern == "all" || ROW_IDS.iter().any(|id| matches_pattern(pattern, id)) {
            return Ok(());
        }
        let what = if pattern.is_empty() {
            "an empty id names no row".to_owned()
        } else {
            format!("`{pattern}` names no row")
        };
        Err(format!("{what}; the rows are {}", ROW_IDS.join(", ")))
    }

    /// The selection's patterns that no row of `measured` matches (rows
    /// that could not run: the GPU's without an adapter, the reference
    /// with no CPU rounds).
    #[must_use]
    pub fn unmatched<'a>(&'a self, measured: &Measurements) -> Vec<&'a str> {
        let Some(patterns) = &self.patterns else {
            return Vec::new();
        };
        patterns
            .iter()
            .filter(|p| !measured.rows.iter().any(|r| matches_pattern(p, r.id)))
            .map(String::as_str)
            .collect()
    }

    /// Whether the row `id` is timed.
    #[must_use]
    pub fn wants(&self, id: &str) -> bool {
        match &self.patterns {
            None => true,
            Some(patterns) => {
                id == "floor"
                    || id == "cpu-write-floor"
                    || patterns.iter().any(|p| matches_pattern(p, id))
            }
        }
    }
}

fn matches_pattern(pattern: &str, id: &str) -> bool {
    match pattern.strip_suffix('*') {
        Some(prefix) => id.starts_with(prefix),
        None => pattern == id,
    }
}

fn rational_copy(batch: &CurveBatch) -> Result<CurveBatch, Error> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut weight = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        0.5 + 1.5 * f64::from((state >> 40) as u32) / f64::from(1u32 << 24)
    };
    let mut rational = CurveBatch::new();
    rational.try_reserve(batch.len(), batch.raw_coords().len())?;
    let mut weights = Vec::new();
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        weights.clear();
        weights.extend((0..=curve.degree()).map(|_| weight()));
        rational.push_flat(
            curve.dimension(),
            curve.coords(),
            Some(&weights),
            Sampling::Uniform(batch.samples(i) as u32),
        )?;
    }
    Ok(rational)
}

/// Times every variant `rounds` times, interleaved (the CPU reference only
/// in the first `cpu_rounds` rounds, as it is much slower), and returns the
/// medians of the rows `rows` selects: the GPU rows when `engine` is
/// given, the fast CPU backend's rows always.
///
/// # Errors
/// Whatever the evaluations return.
pub fn measure(
    engine: Option<&Engine>,
    batch: &CurveBatch,
    rounds: usize,
    cpu_rounds: usize,
    rows: &RowSelection,
) -> Result<Measurements, Error> {
    use crate::cpu::fast;
    let rounds = rounds.max(1);
    let options = EvalOptions::new();
    let with_derivatives = options.with_derivatives(true);
    let scalars = batch.total_scalars();
    let f32_bytes = scalars as u64 * 4;
    // The reused buffers (f32 and f64 positions, f32 derivatives) are
    // filled before anything runs: refuse what memory cannot hold first.
    let buffer_bytes = f32_bytes.saturating_mul(4);
    let cap = crate::eval::default_max_output_bytes();
    if buffer_bytes > cap {
        return Err(Error::InvalidOption {
            option: "--samples",
            reason: format!(
                "{} points need {:.1} GB of output buffers, over the {:.1} GB this machine has for them (half the memory available)",
                batch.total_points(),
                buffer_bytes as f64 / 1e9,
                cap as f64 / 1e9
            ),
        });
    }
    // De Casteljau's triangle: n (n + 1) / 2 blends a coordinate a point.
    let blends: u64 = batch
        .entries()
        .iter()
        .map(|e| {
            let n = u64::from(e.degree);
            u64::from(e.samples) * n * (n + 1) / 2 * u64::from(e.dimension)
        })
        .sum();
    let rational = if rows.wants("cpu-f32-rational") || rows.wants("cpu-f32-rational-into") {
        rational_copy(batch)?
    } else {
        CurveBatch::new()
    };
    // Memory first, while the allocator holds nothing freed by earlier
    // rounds that the call could reuse unseen; a tiny batch (one low-degree
    // and one general curve) compiles the generic pipelines beforehand, and
    // one call on the batch whatever specialised ones it uses, so that
    // their memory is not counted.
    let mut gpu = None;
    let mut peak_host_bytes = None;
    if let Some(engine) = engine {
        if rows.wants("gpu-end-to-end") {
            let mut warm_up = random_curves(1, 1, 2)?;
            warm_up.push_flat(1, &[0.0; 6], None, Sampling::Uniform(2))?;
            engine.evaluate(&warm_up, &options)?;
            engine.evaluate(batch, &options)?;
            peak_host_bytes = peak_memory_of(|| engine.evaluate(batch, &options))?;
        }
        let floor = engine.store_floor(batch.total_points(), 2)?;
        let copy = engine.copy_probe(f32_bytes)?;
        // The specialised kernels (whatever the batch's size), those that
        // take any curve shape, and the compensated kernel only where the
        // adapter's arithmetic is exact (the engine refuses it elsewhere).
        let generic = options.with_specialised_kernels(false);
        let specialised = options.with_specialise_from_work(0);
        let mut variants = vec![
            (
                "gpu-kernel-de-casteljau",
                "GPU kernel, de Casteljau",
                specialised,
            ),
            (
                "gpu-kernel-bernstein",
                "GPU kernel, Bernstein",
                specialised.with_method(Method::Bernstein),
            ),
            (
                "gpu-kernel-de-casteljau-generic",
                "GPU kernel, de Casteljau, any shape (not specialised)",
                generic,
            ),
            (
                "gpu-kernel-bernstein-generic",
                "GPU kernel, Bernstein, any shape (not specialised)",
                generic.with_method(Method::Bernstein),
            ),
        ];
        if engine.compensated_arithmetic().is_ok() {
            variants.push((
                "gpu-kernel-compensated",
                "GPU kernel, compensated de Casteljau",
                specialised.with_method(Method::CompensatedDeCasteljau),
            ));
            variants.push((
                "gpu-kernel-compensated-generic",
                "GPU kernel, compensated de Casteljau, any shape (not specialised)",
                generic.with_method(Method::CompensatedDeCasteljau),
            ));
        }
        let kernels = variants
            .into_iter()
            .filter(|(id, _, _)| rows.wants(id))
            .map(|(id, label, o)| Ok((id, label, engine.upload(batch, &o)?)))
            .collect::<Result<Vec<_>, Error>>()?;
        // Warm-up: the first dispatch of a pipeline compiles lazily.
        floor.compute()?;
        copy.compute()?;
        for (_, _, kernel) in &kernels {
            kernel.compute()?;
        }
        gpu = Some((engine, floor, copy, kernels));
    }
    let mut buffer_f32 = crate::cpu::allocate_output::<f32>(scalars)?;
    buffer_f32.resize(scalars, 0.0);
    let mut buffer_f64 = crate::cpu::allocate_output::<f64>(scalars)?;
    buffer_f64.resize(scalars, 0.0);
    let mut buffer_derivatives_f32 = crate::cpu::allocate_output::<f32>(scalars)?;
    buffer_derivatives_f32.resize(scalars, 0.0);
    // The batch's coordinates as one flat array, for the row that builds
    // the batch too (as a caller holding an array, such as the Python
    // binding, must).
    let uniform = (!batch.is_empty() && rows.wants("cpu-f32-from-array")).then(|| {
        let points = batch.curve(0).degree() + 1;
        let dimension = batch.curve(0).dimension();
        (
            batch.raw_coords().to_vec(),
            points,
            dimension,
            batch.samples(0) as u32,
        )
    });
    // Per row: wall times, and device times where measured.
    let mut table = Timings::new(rows);
    for round in 0..rounds {
        if let Some((engine, floor, copy, kernels)) = &gpu {
            let floor_label = "GPU store-only floor (same bytes)";
            table.time_device("floor", floor_label, f32_bytes, || floor.compute_timed())?;
            table.time(
                "gpu-copy",
                "GPU buffer-to-buffer copy (same bytes)",
                f32_bytes,
                || copy.compute(),
            )?;
            for (id, label, kernel) in kernels {
                table.time_device(id, label, f32_bytes, || kernel.compute_timed())?;
            }
            table.time(
                "gpu-end-to-end",
                "GPU end to end (de Casteljau)",
                f32_bytes,
                || engine.evaluate(batch, &options).map(drop),
            )?;
            table.time(
                "gpu-end-to-end-into",
                "GPU end to end (de Casteljau), into a reused buffer",
                f32_bytes,
                || engine.evaluate_into(batch, &options, &mut buffer_f32, None),
            )?;
            if engine.has_f64() {
                for (id, label, method) in [
                    (
                        "gpu-f64-into",
                        "GPU f64 kernels end to end (de Casteljau), into a reused buffer",
                        Method::DeCasteljau,
                    ),
                    (
                        "gpu-f64-bernstein-into",
                        "GPU f64 kernels end to end (Bernstein), into a reused buffer",
                        Method::Bernstein,
                    ),
                ] {
                    let f64_options = options.with_method(method);
                    table.time(id, label, 2 * f32_bytes, || {
                        engine.evaluate_into_f64(batch, &f64_options, &mut buffer_f64, None)
                    })?;
                }
            }
        }
        table.time(
            "cpu-write-floor",
            "CPU write floor (all threads fill f32)",
            f32_bytes,
            || {
                write_floor(&mut buffer_f32);
                Ok(())
            },
        )?;
        table.time(
            "cpu-blend-floor",
            "CPU arithmetic floor: de Casteljau blends",
            0,
            || {
                std::hint::black_box(blend_floor(blends));
                Ok(())
            },
        )?;
        table.time("cpu-f32", "fast CPU, f32, new output", f32_bytes, || {
            fast::evaluate::<f32>(batch, &options).map(drop)
        })?;
        if let Some((coords, points, dimension, samples)) = &uniform {
            table.time(
                "cpu-f32-from-array",
                "fast CPU, f32, batch built from a flat array, new output",
                f32_bytes,
                || {
                    let built = CurveBatch::from_uniform(
                        batch.len(),
                        *points,
                        *dimension,
                        coords,
                        None,
                        Sampling::Uniform(*samples),
                    )?;
                    fast::evaluate::<f32>(&built, &options).map(drop)
                },
            )?;
        }
        table.time(
            "cpu-f32-into",
            "fast CPU, f32, into a reused buffer",
            f32_bytes,
            || fast::evaluate_into(batch, Method::DeCasteljau, &mut buffer_f32, None),
        )?;
        table.time(
            "cpu-f32-compensated",
            "fast CPU, f32 compensated, into a reused buffer",
            f32_bytes,
            || fast::evaluate_into(batch, Method::CompensatedDeCasteljau, &mut buffer_f32, None),
        )?;
        table.time(
            "cpu-f64",
            "fast CPU, f64, new output",
            f32_bytes * 2,
            || fast::evaluate::<f64>(batch, &options).map(drop),
        )?;
        table.time(
            "cpu-f64-into",
            "fast CPU, f64, into a reused buffer",
            f32_bytes * 2,
            || fast::evaluate_into(batch, Method::DeCasteljau, &mut buffer_f64, None),
        )?;
        table.time(
            "cpu-f32-derivatives",
            "fast CPU, f32, positions + derivatives",
            f32_bytes * 2,
            || fast::evaluate::<f32>(batch, &with_derivatives).map(drop),
        )?;
        table.time(
            "cpu-f32-derivatives-into",
            "fast CPU, f32, positions + derivatives, into reused buffers",
            f32_bytes * 2,
            || {
                fast::evaluate_into(
                    batch,
                    Method::DeCasteljau,
                    &mut buffer_f32,
                    Some(&mut buffer_derivatives_f32),
                )
            },
        )?;
        table.time(
            "cpu-f32-rational",
            "fast CPU, f32, rational (random weights)",
            f32_bytes,
            || fast::evaluate::<f32>(&rational, &options).map(drop),
        )?;
        table.time(
            "cpu-f32-rational-into",
            "fast CPU, f32, rational (random weights), into a reused buffer",
            f32_bytes,
            || fast::evaluate_into(&rational, Method::DeCasteljau, &mut buffer_f32, None),
        )?;
        table.time(
            "cpu-plain-de-casteljau",
            "plain f64 de Casteljau, any degree, 1 thread",
            f32_bytes * 2,
            || {
                plain_de_casteljau(batch, &mut buffer_f64);
                Ok(())
            },
        )?;
        if round < cpu_rounds {
            table.time(
                "cpu-reference",
                "CPU reference (f64, 1 thread)",
                f32_bytes * 2,
                || cpu::evaluate(batch, &options).map(drop),
            )?;
        }
    }
    Ok(Measurements {
        adapter: engine.map(Engine::describe),
        threads: rayon::current_num_threads(),
        curves: batch.len(),
        degree: batch
            .entries()
            .iter()
            .map(|e| e.degree as usize)
            .max()
            .unwrap_or(0),
        points: batch.total_points(),
        output_bytes: f32_bytes,
        rounds,
        rows: table.rows(),
        peak_host_bytes,
    })
}

/// The wall times (and device times, where measured) of each selected
/// row, in the order first timed.
struct Timings<'a> {
    selection: &'a RowSelection,
    rows: Vec<Timing>,
}

/// One row's times so far.
struct Timing {
    id: &'static str,
    label: &'static str,
    bytes: u64,
    wall: Vec<f64>,
    device: Vec<f64>,
}

impl<'a> Timings<'a> {
    fn new(selection: &'a RowSelection) -> Self {
        Self {
            selection,
            rows: Vec::new(),
        }
    }

    /// Times `f`, if the row is selected.
    fn time(
        &mut self,
        id: &'static str,
        label: &'static str,
        bytes: u64,
        f: impl FnOnce() -> Result<(), Error>,
    ) -> Result<(), Error> {
        self.time_device(id, label, bytes, || f().map(|()| None))
    }

    /// Times `f`, which returns the device time it measured, if any.
    fn time_device(
        &mut self,
        id: &'static str,
        label: &'static str,
        bytes: u64,
        f: impl FnOnce() -> Result<Option<f64>, Error>,
    ) -> Result<(), Error> {
        if !self.selection.wants(id) {
            return Ok(());
        }
        let (wall, device) = timed(f)?;
        let index = match self.rows.iter().position(|r| r.id == id) {
            Some(index) => index,
            None => {
                self.rows.push(Timing {
                    id,
                    label,
                    bytes,
                    wall: Vec::new(),
                    device: Vec::new(),
                });
                self.rows.len() - 1
            }
        };
        self.rows[index].wall.push(wall);
        self.rows[index].device.extend(device);
        Ok(())
    }

    fn rows(self) -> Vec<Row> {
        self.rows
            .into_iter()
            .map(|r| Row {
                id: r.id,
                label: r.label,
                median: median(r.wall),
                device_median: (!r.device.is_empty()).then(|| median(r.device)),
                bytes: r.bytes,
            })
            .collect()
    }
}

/// The textbook evaluation a user writes in a few lines, as a peer: de
/// Casteljau's triangle in f64 for a degree known only at run time, one
/// thread, into a reused buffer.
fn plain_de_casteljau(batch: &CurveBatch, out: &mut [f64]) {
    let mut work = Vec::new();
    let mut k = 0;
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let (n, d) = (curve.degree(), curve.dimension());
        for j in 0..batch.samples(i) {
            let t = batch.parameter(i, j);
            work.clear();
            work.extend_from_slice(curve.coords());
            for level in (1..=n).rev() {
                for p in 0..level * d {
                    work[p] = (1.0 - t) * work[p] + t * work[p + d];
                }
            }
            out[k..k + d].copy_from_slice(&work[..d]);
            k += d;
        }
    }
}

/// Fills `buffer` from every thread, as fast as the memory takes writes:
/// what no evaluation writing the same bytes can beat.
fn write_floor(buffer: &mut [f32]) {
    use rayon::prelude::*;
    buffer
        .par_chunks_mut(1 << 18)
        .enumerate()
        .for_each(|(k, chunk)| chunk.fill(k as f32));
}

/// Lanes of one blend sweep: eight f32, one AVX2 register, the width
/// lavapipe compiles its invocations to on this kind of machine.
const BLEND_LANES: usize = 8;
/// Independent blends a sweep: enough to hide the multiply and add
/// latencies, few enough to stay in sixteen registers with `t` and `u`.
const BLEND_CHAINS: usize = 12;

/// Runs `blends` de Casteljau blends `u a + t b` (two multiplies and an
/// add, rounded as the kernels round them) on every thread, the operands
/// in registers and nothing stored: the arithmetic alone of evaluating
/// the batch by de Casteljau, which no such kernel run on these cores (a
/// software adapter such as lavapipe, in lanes of [`BLEND_LANES`]) can
/// beat; Bernstein's sum does O(n) work a point, not O(n^2). Returns a
/// sum of the values, so that nothing is optimised away.
fn blend_floor(blends: u64) -> f32 {
    use rayon::prelude::*;
    if blends == 0 {
        return 0.0;
    }
    let sweeps = blends.div_ceil((BLEND_LANES * BLEND_CHAINS) as u64);
    let threads = rayon::current_num_threads().max(1) as u64;
    (0..threads)
        .into_par_iter()
        .map(|k| blend_sweeps(sweeps / threads + u64::from(k < sweeps % threads)))
        .sum()
}

/// `sweeps` sweeps of [`blend_floor`], in AVX2 where the processor has it.
fn blend_sweeps(sweeps: u64) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::fast::InstructionSet::detected() == crate::cpu::fast::InstructionSet::Avx2Fma {
        // SAFETY: the processor reports AVX2 (and FMA, which this code
        // does not use: Rust never contracts `a * u + b * t`).
        #[allow(unsafe_code)]
        return unsafe { blend_sweeps_avx2(sweeps) };
    }
    blend_sweeps_portable(sweeps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blend_sweeps_avx2(sweeps: u64) -> f32 {
    blend_sweeps_portable(sweeps)
}

/// A ring of [`BLEND_CHAINS`] vectors, each blended with its neighbour's
/// value from the sweep before: every blend of a sweep is independent,
/// and the values stay in the hull of the first ones.
#[inline(always)]
fn blend_sweeps_portable(sweeps: u64) -> f32 {
    let t = std::hint::black_box(0.375_f32);
    let u = 1.0 - t;
    let mut x = [[0.0_f32; BLEND_LANES]; BLEND_CHAINS];
    for (i, chain) in x.iter_mut().enumerate() {
        for (lane, value) in chain.iter_mut().enumerate() {
            *value = std::hint::black_box((i * BLEND_LANES + lane) as f32);
        }
    }
    for _ in 0..sweeps {
        let first = x[0];
        for i in 0..BLEND_CHAINS {
            let right = if i + 1 < BLEND_CHAINS {
                x[i + 1]
            } else {
                first
            };
            for lane in 0..BLEND_LANES {
                x[i][lane] = x[i][lane] * u + right[lane] * t;
            }
        }
    }
    x.iter().flatten().sum()
}

fn seconds(f: impl FnOnce() -> Result<(), Error>) -> Result<f64, Error> {
    let start = Instant::now();
    f()?;
    Ok(start.elapsed().as_secs_f64())
}

/// Wall seconds of `f`, and the device seconds it reports.
fn timed(f: impl FnOnce() -> Result<Option<f64>, Error>) -> Result<(f64, Option<f64>), Error> {
    let start = Instant::now();
    let device = f()?;
    Ok((start.elapsed().as_secs_f64(), device))
}

fn median(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Runs `f` and returns how far the resident set rose above its level
/// before the call, at its peak, while `f`'s result was still alive.
/// `None` where `/proc/self` cannot reset and report the peak (non-Linux).
fn peak_memory_of<T>(f: impl FnOnce() -> Result<T, Error>) -> Result<Option<u64>, Error> {
    // Writing 5 to clear_refs resets VmHWM to the current RSS (Linux >= 4.0).
    if std::fs::write("/proc/self/clear_refs", "5").is_err() {
        return f().map(|_| None);
    }
    let Some((_, before)) = memory() else {
        return f().map(|_| None);
    };
    let result = f()?;
    let peak = memory().map(|(peak, _)| peak.saturating_sub(before));
    drop(result);
    Ok(peak)
}

/// (VmHWM, VmRSS) in bytes.
fn memory() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    };
    Some((field("VmHWM:")?, field("VmRSS:")?))
}

impl fmt::Display for Measurements {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} curves of degree {}, {} points, {:.1} MB of f32 positions, on {} and {} CPU threads ({} loops, huge pages {}); medians of {} interleaved rounds",
            self.curves,
            self.degree,
            self.points,
            self.output_bytes as f64 / 1e6,
            self.adapter.as_deref().unwrap_or("no GPU adapter"),
            self.threads,
            crate::cpu::fast::InstructionSet::detected().name(),
            if huge_pages_requested() { "requested" } else { "not requested" },
            self.rounds
        )?;
        let points = self.points as f64;
        let floor = self.floor();
        for row in &self.rows {
            write!(
                f,
                "  {:<31} {:<42} {:9.1} ms {:9.1} M points/s {:6.2} GB/s",
                row.id,
                row.label,
                row.median * 1e3,
                points / row.median / 1e6,
                row.bytes as f64 / row.median / 1e9,
            )?;
            if let Some(floor) = floor {
                write!(f, " {:6.2}x floor", row.median / floor)?;
            }
            match row.device_median {
                Some(device) => writeln!(f, "  (device {:.1} ms)", device * 1e3)?,
                None => writeln!(f)?,
            }
        }
        match self.peak_host_bytes {
            // A batch whose output fits pages the process already holds
            // raises no peak that /proc can see.
            Some(0) => write!(
                f,
                "  peak host memory of the GPU end-to-end call: no rise above the memory held before it"
            ),
            // /proc counts in kB: a small rise reads in kB, not as 0.0 MB.
            Some(peak) if peak < 100_000 => write!(
                f,
                "  peak host memory of the GPU end-to-end call: {} kB = {:.2}x the output",
                peak / 1000,
                peak as f64 / self.output_bytes as f64
            ),
            Some(peak) => write!(
                f,
                "  peak host memory of the GPU end-to-end call: {:.1} MB = {:.2}x the output",
                peak as f64 / 1e6,
                peak as f64 / self.output_bytes as f64
            ),
            None => write!(f, "  peak host memory: not measured (no GPU, the end-to-end row not selected, or not Linux)"),
        }
    }
}

/// How a benchmark tessellates: a uniform grid or adaptive counts.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshSpec {
    /// Every patch on this grid.
    Uniform(Grid),
    /// Adaptive counts, one per patch (from [`surface::adaptive_rates`]).
    Adaptive(Vec<PatchRates>),
}

impl MeshSpec {
    fn on_device(&self, engine: &Engine, patches: &[BezierPatch]) -> Result<DeviceMesh, Error> {
        match self {
            MeshSpec::Uniform(grid) => engine.tessellate_on_device(patches, *grid, u64::MAX),
            MeshSpec::Adaptive(rates) => {
                engine.tessellate_adaptive_on_device(patches, rates, u64::MAX)
            }
        }
    }

    fn cpu(&self, patches: &[BezierPatch]) -> Result<Mesh, Error> {
        match self {
            MeshSpec::Uniform(grid) => surface::tessellate_uniform(patches, *grid, u64::MAX),
            MeshSpec::Adaptive(rates) => surface::tessellate_adaptive(patches, rates, u64::MAX),
        }
    }
}

impl fmt::Display for MeshSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshSpec::Uniform(grid) => write!(f, "{}x{}", grid.u, grid.v),
            MeshSpec::Adaptive(_) => write!(f, "adaptive counts"),
        }
    }
}

/// The result of [`measure_tessellation`]: medians in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct TessellationMeasurements {
    /// The adapter, as [`Engine::describe`] puts it.
    pub adapter: String,
    /// Patches tessellated.
    pub patches: usize,
    /// What each patch was tessellated with.
    pub spec: String,
    /// Vertices of the mesh.
    pub vertices: usize,
    /// Triangles of the mesh.
    pub triangles: usize,
    /// Bytes the kernels write (32 per vertex, 4 per index).
    pub output_bytes: u64,
    /// Rounds the medians are taken over.
    pub rounds: usize,
    /// The store-only kernel writing the same bytes.
    pub floor: f64,
    /// The two tessellation kernels alone (patches uploaded beforehand).
    pub kernels: f64,
    /// `Engine::tessellate`: packing, upload, kernels, readback into a `Mesh`.
    pub end_to_end: f64,
    /// The CPU reference (f64, one thread), if measured.
    pub cpu_reference: Option<f64>,
}

/// Times the GPU tessellation of `patches` as `spec` says (kernels alone,
/// and end to end), the store-only kernel writing the same bytes and, in
/// the first `cpu_rounds` rounds, the CPU reference, interleaved; returns
/// the medians.
///
/// # Errors
/// Whatever the tessellations return.
pub fn measure_tessellation(
    engine: &Engine,
    patches: &[BezierPatch],
    spec: &MeshSpec,
    rounds: usize,
    cpu_rounds: usize,
) -> Result<TessellationMeasurements, Error> {
    let rounds = rounds.max(1);
    let resident = spec.on_device(engine, patches)?;
    let output_bytes = resident.output_bytes();
    let floor = engine.store_floor((output_bytes / 16) as usize, 4)?;
    // Warm-up: the first dispatch of a pipeline compiles lazily.
    floor.compute()?;
    resident.compute()?;
    let (mut floor_times, mut kernel_times, mut end_to_end, mut cpu_times) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut vertices, mut triangles) = (0, 0);
    for round in 0..rounds {
        floor_times.push(seconds(|| floor.compute())?);
        kernel_times.push(seconds(|| resident.compute())?);
        end_to_end.push(seconds(|| {
            let mesh = spec.on_device(engine, patches)?.read_back()?;
            (vertices, triangles) = (mesh.positions.len(), mesh.triangle_count());
            Ok(())
        })?);
        if round < cpu_rounds {
            cpu_times.push(seconds(|| spec.cpu(patches).map(drop))?);
        }
    }
    Ok(TessellationMeasurements {
        adapter: engine.describe(),
        patches: patches.len(),
        spec: spec.to_string(),
        vertices,
        triangles,
        output_bytes,
        rounds,
        floor: median(floor_times),
        kernels: median(kernel_times),
        end_to_end: median(end_to_end),
        cpu_reference: (!cpu_times.is_empty()).then(|| median(cpu_times)),
    })
}

/// One tolerance of [`compare_adaptive`].
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveComparison {
    /// The tolerance asked for.
    pub tolerance: f64,
    /// The adaptive mesh, timed.
    pub adaptive: TessellationMeasurements,
    /// Its deviation from the surface, measured (see
    /// [`surface::measured_deviation`]).
    pub adaptive_deviation: f64,
    /// The uniform grid the same bound guarantees, timed.
    pub uniform_bound: TessellationMeasurements,
    /// The smallest uniform `N x N` whose measured deviation is within the
    /// tolerance (what a user tuning by eye would end with).
    pub uniform_measured: Grid,
}

/// Tessellates `patches` adaptively at each tolerance and on the uniform
/// grid that the same bound guarantees, timing both as
/// [`measure_tessellation`] does, and finds the smallest uniform grid that
/// measures within the tolerance.
///
/// # Errors
/// Whatever the tessellations return.
pub fn compare_adaptive(
    engine: &Engine,
    patches: &[BezierPatch],
    tolerances: &[f64],
    rounds: usize,
    cpu_rounds: usize,
) -> Result<Vec<AdaptiveComparison>, Error> {
    tolerances
        .iter()
        .map(|&tolerance| {
            let rates = surface::adaptive_rates(patches, tolerance)?;
            let adaptive_deviation = surface::measured_deviation(
                patches,
                &surface::tessellate_adaptive(patches, &rates, u64::MAX)?,
            );
            let adaptive = measure_tessellation(
                engine,
                patches,
                &MeshSpec::Adaptive(rates),
                rounds,
                cpu_rounds,
            )?;
            let grid = surface::uniform_grid_for_tolerance(patches, tolerance)?;
            let uniform_bound = measure_tessellation(
                engine,
                patches,
                &MeshSpec::Uniform(grid),
                rounds,
                cpu_rounds,
            )?;
            // Measured deviation falls as N grows: bisect on [1, bound].
            let within = |n: u32| -> Result<bool, Error> {
                let mesh = surface::tessellate_uniform(patches, Grid::square(n), u64::MAX)?;
                Ok(surface::measured_deviation(patches, &mesh) <= tolerance)
            };
            let (mut lo, mut hi) = (0, grid.u.max(1));
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if within(mid)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            Ok(AdaptiveComparison {
                tolerance,
                adaptive,
                adaptive_deviation,
                uniform_bound,
                uniform_measured: Grid::square(hi),
            })
        })
        .collect()
}

impl fmt::Display for AdaptiveComparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let u = &self.uniform_bound;
        let measured = self.uniform_measured;
        writeln!(
            f,
            "tolerance {}: adaptive {} triangles (measured deviation {:.3e}), GPU end to end {:.1} ms; \
             uniform {} by the bound: {} triangles ({:.2}x), {:.1} ms; smallest uniform that measures within it: {}x{}, {} triangles ({:.2}x)",
            self.tolerance,
            self.adaptive.triangles,
            self.adaptive_deviation,
            self.adaptive.end_to_end * 1e3,
            u.spec,
            u.triangles,
            u.triangles as f64 / self.adaptive.triangles as f64,
            u.end_to_end * 1e3,
            measured.u,
            measured.v,
            2 * measured.u as usize * measured.v as usize * self.adaptive.patches,
            (2 * measured.u as usize * measured.v as usize * self.adaptive.patches) as f64
                / self.adaptive.triangles as f64
        )?;
        write!(f, "{}", self.adaptive)
    }
}

impl fmt::Display for TessellationMeasurements {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} patches at {}: {} vertices, {} triangles, {:.1} MB of vertices and indices, on {}; medians of {} interleaved rounds",
            self.patches,
            self.spec,
            self.vertices,
            self.triangles,
            self.output_bytes as f64 / 1e6,
            self.adapter,
            self.rounds
        )?;
        let vertices = self.vertices as f64;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, t: f64| {
            writeln!(
                f,
                "  {name:<32} {:9.1} ms {:9.1} M vertices/s {:6.2} GB/s {:6.2}x floor",
                t * 1e3,
                vertices / t / 1e6,
                self.output_bytes as f64 / t / 1e9,
                t / self.floor
            )
        };
        row(f, "store-only floor (same bytes)", self.floor)?;
        row(f, "tessellation kernels", self.kernels)?;
        row(f, "GPU end to end (to a Mesh)", self.end_to_end)?;
        if let Some(t) = self.cpu_reference {
            row(f, "CPU reference (f64, 1 thread)", t)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blend floor's values stay in the hull of its first ones (0 to
    /// 95, a ring of convex combinations), whatever the thread split.
    #[test]
    fn blend_floor_values_stay_in_their_hull() {
        for blends in [0, 1, 95, 96, 97, 10_000, 1_000_003] {
            let sum = blend_floor(blends);
            let threads = rayon::current_num_threads().max(1) as f32;
            let most = threads * 95.0 * (BLEND_CHAINS * BLEND_LANES) as f32;
            assert!((0.0..=most).contains(&sum), "{blends}: {sum}");
        }
    }

    /// Seeded random `--rows` items built from pieces of real ids, stray
    /// characters and `*`: each is accepted exactly when it names a row
    /// (or is `all`), and an accepted item selects just the rows it names.
    #[test]
    fn random_row_patterns_are_accepted_exactly_when_they_name_rows() {
        let pieces = [
            "gpu",
            "cpu",
            "-",
            "kernel",
            "f32",
            "f64",
            "into",
            "*",
            "all",
            "floor",
            "rational",
            "de-casteljau",
            "x",
            " ",
            "",
            "reference",
            "-generic",
        ];
        let mut state = 0x9e37_79b9_u32;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as usize % n
        };
        let mut accepted = 0;
        for _ in 0..20_000 {
            let pattern: String = (0..1 + next(5))
                .map(|_| pieces[next(pieces.len())])
                .collect();
            let names_a_row = pattern == "all"
                || ROW_IDS.iter().any(|id| match pattern.strip_suffix('*') {
                    Some(prefix) => id.starts_with(prefix),
                    None => *id == pattern,
                });
            let checked = RowSelection::check_pattern(&pattern);
            assert_eq!(checked.is_ok(), names_a_row, "{pattern:?}");
            let selection = RowSelection::only([pattern.as_str()]);
            assert_eq!(selection.is_ok(), names_a_row, "{pattern:?}");
            if let Ok(selection) = selection {
                accepted += 1;
                for id in ROW_IDS {
                    let floor = id == "floor" || id == "cpu-write-floor";
                    let named = pattern == "all" || matches_pattern(&pattern, id);
                    assert_eq!(selection.wants(id), floor || named, "{pattern:?} {id}");
                }
            } else if let Err(e) = checked {
                assert!(e.contains("names no row"), "{e}");
            }
        }
        assert!(accepted > 100, "only {accepted} accepted");
    }
}
