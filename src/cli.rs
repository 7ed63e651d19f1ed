//! Subcommands of the `gputess` binary. No maths here: everything is a
//! library call.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use gputess::gpu::Engine;
use gputess::io::{self, Scalar};
use gputess::render;
use gputess::surface::{self, Grid};
use gputess::{cpu, Error, EvalOptions, Evaluated, Method};

/// `println!` whose failure (a full disk, a reader that stopped early) is
/// an [`Error::Io`] on `-` returned with `?`, where `println!` panics.
macro_rules! say {
    ($($arg:tt)*) => {
        print_line(format_args!($($arg)*))?
    };
}

/// The example batch the default job evaluates (also `examples/curves.json`).
const EMBEDDED_EXAMPLE: &str = include_str!("../examples/curves.json");

#[derive(Debug, Parser)]
#[command(
    name = "gputess",
    version,
    about = "GPU-accelerated Bézier evaluation and tessellation (wgpu), checked against an f64 CPU reference",
    after_help = "Exit status: 0 on success, 1 when the input, a file or the device fails (the message names the curve), 2 for unusable arguments."
)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a scene (JSON) or Bézier patches (BPT, patches JSON) to PNG on the GPU; with no input, the Utah teapot with its control net (the default job).
    Render(RenderArgs),
    /// Write one PNG per figure of the course, each drawn by the engine, and an index.html with captions.
    Gallery(GalleryArgs),
    /// Evaluate a JSON batch of Bézier curves (the default job runs the embedded example).
    Eval(EvalArgs),
    /// Arc length of every curve of a JSON batch (a spline's total length): {"lengths": [...]}.
    Arclength(ArclengthArgs),
    /// Flatten every curve of a JSON batch into a polyline that provably stays within a tolerance: {"curves": [{"points": [...]}]}.
    Flatten(FlattenArgs),
    /// Implicit curves f(x, y) = 0 (chain coding on a grid, or subdivision), space curves f = g = 0, and the bulk sign test (`implicit classify`): {"polylines": [{"closed": true, "points": [[x, y], ...]}]}.
    Implicit(crate::implicit_cli::ImplicitArgs),
    /// Evaluate the embedded example on the GPU and the CPU, compare them, and time a large batch.
    Demo,
    /// Tessellate Bézier patches (BPT or JSON; default: the Utah teapot) on a uniform grid or to a tolerance into a triangle mesh (OBJ, binary glTF or JSON).
    Tessellate(TessellateArgs),
    /// Print the GPU adapter and its limits.
    Info,
    /// Time the kernels, the store-only floor, the end-to-end call and the CPU reference side by side on random 2D curves.
    Bench(BenchArgs),
}

#[derive(Debug, clap::Args)]
struct RenderArgs {
    /// A scene (JSON with curves, surfaces, ...; see the README), patches (JSON with `patches`, or BPT), or `-` for standard input; default: the embedded Utah teapot scene.
    input: Option<PathBuf>,
    /// The PNG to write (`*.png`, or `-` for standard output).
    #[arg(short, long, default_value = "teapot.png", value_parser = parse_png_output)]
    output: PathBuf,
    /// Image width in pixels (1 to 16384; larger than the device's texture limit is drawn in tiles).
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=i64::from(render::MAX_IMAGE_SIDE)))]
    width: u32,
    /// Image height in pixels (1 to 16384).
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=i64::from(render::MAX_IMAGE_SIDE)))]
    height: u32,
    /// Draw the triangle edges of every surface.
    #[arg(long)]
    wireframe: bool,
    /// Draw the control nets of surfaces and the control polygons of curves.
    #[arg(long)]
    control_net: bool,
    /// Orbit camera: `AZIMUTH,ELEVATION` in degrees, optionally `,FOV` (vertical, degrees; 0 = orthographic); frames the scene's bounds.
    #[arg(long, value_name = "AZ,EL[,FOV]", allow_hyphen_values = true, value_parser = parse_camera)]
    camera: Option<[f64; 3]>,
    /// Largest tile side in pixels, 128 or more (default: the device's texture limit, at most 4096).
    #[arg(long, value_parser = clap::value_parser!(u32).range(i64::from(render::MIN_TILE)..))]
    tile: Option<u32>,
    /// Print where the time went (prepare, render, readback, PNG encoding).
    #[arg(long)]
    timings: bool,
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            input: None,
            output: PathBuf::from("teapot.png"),
            width: 1024,
            height: 1024,
            wireframe: false,
            control_net: false,
            camera: None,
            tile: None,
            timings: false,
        }
    }
}

#[derive(Debug, clap::Args)]
struct GalleryArgs {
    /// The folder to write the figures and index.html into (created if missing).
    #[arg(short, long, default_value = "gallery")]
    output: PathBuf,
    /// Width of each figure in pixels.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(16..=4096))]
    width: u32,
    /// Height of each figure in pixels.
    #[arg(long, default_value_t = 480, value_parser = clap::value_parser!(u32).range(16..=4096))]
    height: u32,
}

/// A `*.png` path, `-` (standard output), or a device such as /dev/null.
fn parse_png_output(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    let png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let device = std::fs::metadata(&path).is_ok_and(|m| !m.is_file() && !m.is_dir());
    if png || text == "-" || device {
        Ok(path)
    } else {
        Err(format!(
            "{text}: images are written as PNG (*.png), or to - (standard output)"
        ))
    }
}

/// `AZ,EL` or `AZ,EL,FOV`: finite degrees, FOV 0 (orthographic) or in (0, 180).
fn parse_camera(text: &str) -> Result<[f64; 3], String> {
    let parts: Result<Vec<f64>, _> = text.split(',').map(|p| p.trim().parse::<f64>()).collect();
    let parts = parts.map_err(|_| {
        format!("{text:?}: expected AZIMUTH,ELEVATION[,FOV] in degrees, e.g. 35,25 or 35,25,40")
    })?;
    let (az, el, fov) = match parts.as_slice() {
        [az, el] => (*az, *el, 35.0),
        [az, el, fov] => (*az, *el, *fov),
        _ => {
            return Err(format!(
                "{text:?}: expected two or three numbers, AZIMUTH,ELEVATION[,FOV]"
            ))
        }
    };
    if !(az.is_finite() && el.abs() <= 90.0) {
        return Err(format!(
            "{text:?}: the azimuth must be finite, the elevation -90 to 90 degrees"
        ));
    }
    if !(fov == 0.0 || (render::scene::MIN_FOV..=render::scene::MAX_FOV).contains(&fov)) {
        return Err(format!(
            "{text:?}: FOV must be 0 (orthographic) or {} to {} degrees",
            render::scene::MIN_FOV,
            render::scene::MAX_FOV
        ));
    }
    Ok([az, el, fov])
}

/// A GPU error of rendering, with the install hint that offers no CPU
/// backend.
fn without_cpu_fallback(e: Error) -> Error {
    match e {
        Error::NoAdapter { requested, .. } => Error::NoAdapter {
            requested,
            hint: gputess::RENDER_INSTALL_HINT,
        },
        other => other,
    }
}

fn run_render(args: &RenderArgs) -> Result<(), Error> {
    let started = Instant::now();
    if let Some(input) = &args.input {
        let same = |a: &Path, b: &Path| {
            std::fs::canonicalize(a)
                .ok()
                .is_some_and(|a| std::fs::canonicalize(b).ok() == Some(a))
        };
        if input != Path::new("-") && same(input, &args.output) {
            return Err(Error::InvalidOption {
                option: "--output",
                reason: format!("{} is the input; not overwritten", args.output.display()),
            });
        }
    }
    let mut input = args
        .input
        .as_deref()
        .map(render::scene::RenderInput::read)
        .transpose()?;
    // Moved out: the input is kept only to name its errors.
    let mut scene = input
        .as_mut()
        .map_or_else(render::default_scene, |i| std::mem::take(&mut i.scene));
    for surface in &mut scene.surfaces {
        if args.wireframe && surface.wireframe.is_none() {
            surface.wireframe = Some(render::LineStyle::new(
                render::scene::DEFAULT_WIREFRAME_COLOR,
                1.0,
            ));
        }
        if args.control_net && surface.control_net.is_none() {
            surface.control_net = Some(render::LineStyle::new(
                render::scene::DEFAULT_CONTROL_COLOR,
                1.5,
            ));
        }
    }
    if args.control_net {
        for curve in &mut scene.curves {
            curve.control_polygon.get_or_insert(render::LineStyle::new(
                render::scene::DEFAULT_CONTROL_COLOR,
                1.5,
            ));
        }
    }
    if let Some([azimuth, elevation, fov]) = args.camera {
        let up = match scene.view {
            render::View::Orbit { up, .. } => up,
            render::View::Plot { .. } => {
                return Err(Error::InvalidOption {
                    option: "--camera",
                    reason: "it moves 3D cameras, and this scene is a 2D plot".into(),
                })
            }
        };
        scene.view = render::View::Orbit {
            azimuth,
            elevation,
            fov_y: (fov > 0.0).then_some(fov),
            up,
            eye: None,
            target: None,
        };
    }
    let mut options = render::RenderOptions::new(args.width, args.height);
    options.max_tile = args.tile;
    let engine = Engine::new().map_err(without_cpu_fallback)?;
    let renderer = render::Renderer::new(&engine)?;
    let frame = renderer
        .render(&scene, &options)
        .map_err(|e| match &input {
            Some(input) => input.name_error(e),
            None => e,
        })?;
    let encode_start = Instant::now();
    frame.image.save_png(&args.output)?;
    let encode = encode_start.elapsed();
    if args.output != Path::new("-") {
        say!(
            "wrote {} ({}x{}, {})",
            args.output.display(),
            args.width,
            args.height,
            engine.describe()
        );
    }
    if args.timings {
        let t = frame.timings;
        eprintln!(
            "prepare (upload, evaluate, tessellate) {:.1} ms, render {:.1} ms, readback {:.1} ms, PNG {:.1} ms; {} tile(s); process total {:.1} ms",
            ms(t.prepare),
            ms(t.render),
            ms(t.readback),
            ms(encode),
            frame.tiles,
            ms(started.elapsed())
        );
    }
    Ok(())
}

/// Times the default scene: the engine and pipelines, the first frame
/// (shaders compile lazily on first use), then warm frames.
fn bench_render(width: u32, height: u32, rounds: usize) -> Result<(), Error> {
    let options = render::RenderOptions::new(width, height);
    let scene = render::default_scene();
    let start = Instant::now();
    let engine = Engine::new()?;
    let renderer = render::Renderer::new(&engine)?;
    let setup = start.elapsed();
    let first = renderer.render(&scene, &options)?;
    let encode_start = Instant::now();
    let png = first.image.to_png()?;
    let first_encode = encode_start.elapsed();
    say!(
        "render {width}x{height}, default scene, {}: engine and pipelines {:.1} ms; first frame: prepare {:.1} ms, render {:.1} ms, readback {:.1} ms, PNG {:.1} ms ({} bytes)",
        engine.describe(),
        ms(setup),
        ms(first.timings.prepare),
        ms(first.timings.render),
        ms(first.timings.readback),
        ms(first_encode),
        png.len()
    );
    let mut samples: Vec<[f64; 5]> = Vec::new();
    for _ in 0..rounds.max(1) {
        let frame = renderer.render(&scene, &options)?;
        let encode_start = Instant::now();
        let png = frame.image.to_png()?;
        let encode = encode_start.elapsed();
        std::hint::black_box(png);
        let t = frame.timings;
        let total = t.prepare + t.render + t.readback + encode;
        samples.push([
            ms(t.prepare),
            ms(t.render),
            ms(t.readback),
            ms(encode),
            ms(total),
        ]);
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = samples.iter().map(|s| s[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let prepared = renderer.prepare(&scene, &options)?;
    say!(
        "warm frame (median of {}): prepare {:.1} ms, render {:.1} ms, readback {:.1} ms, PNG {:.1} ms, total {:.1} ms; {} triangles",
        samples.len(),
        median(0),
        median(1),
        median(2),
        median(3),
        median(4),
        prepared.triangles()
    );
    Ok(())
}

/// `points` per `seconds`, e.g. `353.2 M points/s`, `12.4 k points/s`.
pub(crate) fn points_rate(points: f64, seconds: f64) -> String {
    let (figure, prefix) = si_prefixed(points / seconds.max(1e-9));
    let space = if prefix.is_empty() { "" } else { " " };
    format!("{figure} {prefix}{space}points/s")
}

/// `bytes` per `seconds`, e.g. `2.83 GB/s`, `512.0 kB/s`.
pub(crate) fn bytes_rate(bytes: f64, seconds: f64) -> String {
    let (figure, prefix) = si_prefixed(bytes / seconds.max(1e-9));
    format!("{figure} {prefix}B/s")
}

/// `value` with the SI prefix (none, k, M or G) that keeps any nonzero
/// figure at or above 1 as printed, so that a small job's rate does not
/// print as 0.0: two decimals below 10, one from there.
fn si_prefixed(value: f64) -> (String, &'static str) {
    const PREFIXES: [(f64, &str); 4] = [(1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, "")];
    // A value just below a power of 1000 that rounds up to it as printed
    // (999.96 k) takes the next prefix (1.00 M).
    let (scale, prefix) = PREFIXES
        .into_iter()
        .find(|(scale, _)| value >= scale * 0.99995)
        .unwrap_or((1.0, ""));
    let scaled = value / scale;
    let decimals = if scaled < 9.995 { 2 } else { 1 };
    (format!("{scaled:.decimals$}"), prefix)
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn run_gallery(args: &GalleryArgs) -> Result<(), Error> {
    let started = Instant::now();
    if args.output.exists() && !args.output.is_dir() {
        usage_error(
            "gallery",
            &format!(
                "--output {} exists and is not a folder",
                args.output.display()
            ),
        );
    }
    let engine = Engine::new().map_err(without_cpu_fallback)?;
    let renderer = render::Renderer::new(&engine)?;
    let written = render::gallery::write_gallery(&renderer, &args.output, args.width, args.height)?;
    say!(
        "wrote {} figures and {} in {:.1} s ({})",
        written.figures,
        written.index.display(),
        started.elapsed().as_secs_f64(),
        engine.describe()
    );
    Ok(())
}

#[derive(Debug, clap::Args)]
struct EvalArgs {
    /// Input: a JSON batch, `-` for JSON on standard input, or control points as an NPY array of shape (curves, points, dimension) (`*.npy`, `<f8` or `<f4`), streamed in chunks to an NPY output in bounded memory.
    input: PathBuf,
    /// Output file: `.npy` for an array of shape (curves, samples, dimension), anything else for JSON; `-` (default) is standard output. NPY input writes NPY only (to `*.npy`, `-` or a device such as /dev/null); a file appears only when complete, but a stream to `-` that fails part-way has already sent its first chunks.
    #[arg(short, long, default_value = "-")]
    output: PathBuf,
    /// Uniform sample count for curves without their own `samples` or `params` (replaces the file's top-level `samples`); required with NPY input.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    samples: Option<u32>,
    /// NPY input only: weights of shape (curves, points), one per control point, for rational curves.
    #[arg(long, value_name = "FILE.npy")]
    weights: Option<PathBuf>,
    /// NPY input only: curves per chunk (default: as many as make 16 MiB of output per array).
    #[arg(long, value_name = "CURVES", value_parser = clap::value_parser!(u64).range(1..))]
    chunk_curves: Option<u64>,
    /// Evaluation algorithm. The GPU and the CPU reference run the one named; the fast CPU backend computes de Casteljau and Bernstein alike from Bernstein tables (within both methods' error bounds), and the f64 reference evaluates the compensated method as plain de Casteljau (f64 already exceeds its accuracy).
    #[arg(long, value_enum, default_value_t = MethodArg::DeCasteljau)]
    method: MethodArg,
    /// Where to evaluate.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    /// Output precision: `f32` halves the bytes and is the GPU's own; `f64` is the CPU backends' default (on the GPU, the f64 kernels where the adapter has SHADER_F64; `auto` then picks the CPU).
    #[arg(long, value_enum)]
    precision: Option<PrecisionArg>,
    /// Also output first derivatives C'(t) (to `<name>.derivatives.npy` beside an NPY output).
    #[arg(long)]
    derivatives: bool,
    /// Also output the unit tangent, the normal (2D: the left normal; 3D, 4D: the principal normal) and the curvature (signed in 2D; `null` at a cusp) at every sample (JSON output only).
    #[arg(long)]
    curvature: bool,
    /// Refuse batches whose output (positions and derivatives in memory) would exceed this many bytes; accepts K, M, G, T suffixes (powers of 1024). Default: half the memory available to the process. With NPY input, whose output is streamed, the cap applies to the bytes written (default: none).
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes)]
    max_output: Option<u64>,
}

#[derive(Debug, clap::Args)]
struct ArclengthArgs {
    /// Input JSON file (the `eval` format, typed curves included), or `-` for standard input.
    input: PathBuf,
    /// Relative accuracy of the CPU reference, in (0, 1). The GPU uses its fixed-order rule (about 2e-6).
    #[arg(long, default_value_t = gputess::curve::arclength::DEFAULT_ACCURACY)]
    accuracy: f64,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
}

#[derive(Debug, clap::Args)]
struct FlattenArgs {
    /// Input JSON file (the `eval` format, typed curves included), or `-` for standard input.
    input: PathBuf,
    /// The largest distance allowed between a curve and its polyline, in the curve's units.
    #[arg(long)]
    tolerance: f64,
    /// Where to compute.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    /// Output: JSON, or an SVG drawing of the polylines when it ends in `.svg`; `-` (default) is standard output (JSON).
    #[arg(short, long, default_value = "-")]
    output: PathBuf,
    /// Refuse a flattening of more segments than this (all curves together).
    #[arg(long, default_value_t = gputess::curve::flatten::DEFAULT_MAX_SEGMENTS)]
    max_segments: u64,
}

/// `123`, `64K`, `512M`, `2G`, `1T` (powers of 1024; `KiB`, `MiB`, ...
/// and a trailing `B` are accepted too).
fn parse_bytes(text: &str) -> Result<u64, String> {
    let text = text.trim();
    let digits_end = text
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(text.len());
    let (digits, suffix) = text.split_at(digits_end);
    let shift = match suffix.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 0,
        "K" | "KB" | "KIB" => 10,
        "M" | "MB" | "MIB" => 20,
        "G" | "GB" | "GIB" => 30,
        "T" | "TB" | "TIB" => 40,
        _ => {
            return Err(format!(
                "{text:?}: unknown size suffix {suffix:?} (use K, M, G or T, powers of 1024)"
            ))
        }
    };
    let multiplier = 1u64 << shift;
    let value: u64 = digits
        .parse()
        .map_err(|_| format!("{text:?} is not a byte count such as 1048576, 512M or 4G"))?;
    value
        .checked_mul(multiplier)
        .ok_or_else(|| format!("{text:?} is more bytes than 2^64"))
}

#[derive(Debug, clap::Args)]
struct TessellateArgs {
    /// Input patches: `*.json` (`{"patches": [{"points": [[[x, y, z], ...], ...], "weights": [[...]]}]}`, rows of the net) or BPT (any other name); `-` reads standard input, JSON when it starts with `{`, else BPT; default: the embedded Utah teapot (data/teapot.bpt).
    input: Option<PathBuf>,
    /// Segments per patch: `N` (N x N) or `NxM` (N along u, M along v).
    #[arg(long, default_value = "16", value_parser = parse_grid)]
    grid: Grid,
    /// Tessellate adaptively instead: the largest distance from the mesh to the surface, in the model's units; segment counts come from a guaranteed bound, shared edges stay crack-free.
    #[arg(long, conflicts_with = "grid", value_parser = parse_tolerance)]
    tolerance: Option<f64>,
    /// Where to tessellate (the GPU kernels take degrees up to 16).
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    /// Output file: `.obj` (Wavefront OBJ, one object per patch), `.glb` (binary glTF, one mesh per patch) or `.json`; `-` (default) is OBJ on standard output.
    #[arg(short, long, default_value = "-", value_parser = parse_mesh_output)]
    output: PathBuf,
    /// Refuse meshes larger than this many bytes in memory (K, M, G, T suffixes). Default: half the memory available to the process.
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes)]
    max_output: Option<u64>,
}

/// An output path whose format `tessellate` knows (checked with the
/// arguments, so that a wrong name exits 2 before any work).
fn parse_mesh_output(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    MeshFormat::of(&path).map_err(|e| match e {
        Error::InvalidOption { reason, .. } => reason,
        other => other.to_string(),
    })?;
    Ok(path)
}

/// A finite, positive distance.
fn parse_tolerance(text: &str) -> Result<f64, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|t| t.is_finite() && *t > 0.0)
        .ok_or_else(|| {
            format!("{text:?}: the tolerance is a finite distance above 0, such as 0.01")
        })
}

/// `N` or `NxM`, each at least 1.
fn parse_grid(text: &str) -> Result<Grid, String> {
    let count = |s: &str| {
        s.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| format!("{text:?}: grid counts are whole numbers from 1 to 4294967295"))
    };
    match text.split_once(['x', 'X']) {
        Some((u, v)) => Ok(Grid {
            u: count(u)?,
            v: count(v)?,
        }),
        None => Ok(Grid::square(count(text)?)),
    }
}

/// An image size, `N` or `WxH`, each side 1 to [`render::MAX_IMAGE_SIDE`].
fn parse_image_size(text: &str) -> Result<Grid, String> {
    let side = |s: &str| {
        s.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (1..=render::MAX_IMAGE_SIDE).contains(n))
            .ok_or_else(|| {
                format!(
                    "{text:?}: image sides are whole numbers of pixels from 1 to {}",
                    render::MAX_IMAGE_SIDE
                )
            })
    };
    match text.split_once(['x', 'X']) {
        Some((w, h)) => Ok(Grid {
            u: side(w)?,
            v: side(h)?,
        }),
        None => Ok(Grid::square(side(text)?)),
    }
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// Number of curves.
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    curves: u64,
    /// Degree of every curve (0 to 32).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(0..=32))]
    degree: u8,
    /// Uniform samples per curve.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
    /// Interleaved rounds the medians are taken over.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
    /// Time the tessellation of the embedded teapot at this grid (`N` or `NxM`) instead of curve evaluation.
    #[arg(long, value_parser = parse_grid)]
    teapot: Option<Grid>,
    /// Compare adaptive tessellation of the embedded teapot at these tolerances (comma-separated) with the uniform grids that meet them.
    #[arg(long, value_delimiter = ',', value_parser = parse_tolerance, conflicts_with = "teapot")]
    teapot_tolerance: Vec<f64>,
    /// Print the curve-evaluation table as JSON (one object per row, with stable ids such as `floor`, `gpu-end-to-end`, `cpu-f32`).
    #[arg(long, conflicts_with_all = ["teapot", "teapot_tolerance", "render"])]
    json: bool,
    /// Rounds that also time the (slow) CPU reference; 0 skips it.
    #[arg(long, default_value_t = 1)]
    cpu_rounds: usize,
    /// Time only these rows (comma-separated ids, or prefixes ending in `*` such as `gpu-kernel*`), with the floors; `all` for every row.
    #[arg(long, value_delimiter = ',', value_parser = parse_row_pattern, conflicts_with_all = ["teapot", "teapot_tolerance", "render"])]
    rows: Vec<String>,
    /// Time rendering the default scene (the teapot with its control net) at this size (`N` or `WxH`): the first frame, then the medians of warm frames split into prepare (tessellation), render, readback and PNG encoding.
    #[arg(long, value_parser = parse_image_size, conflicts_with_all = ["teapot", "teapot_tolerance"])]
    render: Option<Grid>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum MethodArg {
    DeCasteljau,
    Bernstein,
    /// De Casteljau with error-free transformations: about twice f32's precision (refused on an adapter whose self-test fails).
    CompensatedDeCasteljau,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BackendArg {
    /// `eval`: the GPU on a hardware adapter, else the fast CPU backend (`gputess info` says which and why); other commands: the GPU if an adapter opens, software ones included, else the CPU reference.
    Auto,
    /// The WGSL kernels, on whatever adapter wgpu finds.
    Gpu,
    /// `eval`: the fast multi-threaded CPU backend (f64 unless `--precision f32`); other commands: the f64 reference.
    Cpu,
    /// The plain single-threaded f64 reference, the specification the others are tested against.
    CpuReference,
}

impl From<BackendArg> for gputess::Backend {
    fn from(b: BackendArg) -> Self {
        match b {
            BackendArg::Auto => gputess::Backend::Auto,
            BackendArg::Gpu => gputess::Backend::Gpu,
            BackendArg::Cpu => gputess::Backend::Cpu,
            BackendArg::CpuReference => gputess::Backend::CpuReference,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PrecisionArg {
    F32,
    F64,
}

impl From<PrecisionArg> for gputess::Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::F32 => gputess::Precision::F32,
            PrecisionArg::F64 => gputess::Precision::F64,
        }
    }
}

/// The engine a command other than `eval` runs on, `None` for the CPU
/// reference: `auto` takes any adapter that opens.
fn engine_for(backend: BackendArg) -> Result<Option<Engine>, Error> {
    match backend {
        BackendArg::Gpu => Engine::new().map(Some),
        BackendArg::Cpu | BackendArg::CpuReference => Ok(None),
        BackendArg::Auto => match Engine::new() {
            Ok(engine) => Ok(Some(engine)),
            Err(e) => {
                eprintln!(
                    "gputess: note: no GPU adapter, so this runs on the CPU reference (--backend gpu makes that an error): {e}"
                );
                Ok(None)
            }
        },
    }
}

impl MethodArg {
    /// The name on the command line.
    fn name(self) -> &'static str {
        match self {
            MethodArg::DeCasteljau => "de-casteljau",
            MethodArg::Bernstein => "bernstein",
            MethodArg::CompensatedDeCasteljau => "compensated-de-casteljau",
        }
    }
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::DeCasteljau => Method::DeCasteljau,
            MethodArg::Bernstein => Method::Bernstein,
            MethodArg::CompensatedDeCasteljau => Method::CompensatedDeCasteljau,
        }
    }
}

/// Runs the parsed command line.
pub fn run(args: Args) -> Result<(), Error> {
    match args.command {
        None => run_render(&RenderArgs::default()),
        Some(Command::Render(args)) => run_render(&args),
        Some(Command::Gallery(args)) => run_gallery(&args),
        Some(Command::Demo) => demo(),
        Some(Command::Eval(eval)) => run_eval(&eval),
        Some(Command::Arclength(args)) => run_arclength(&args),
        Some(Command::Flatten(args)) => run_flatten(&args),
        Some(Command::Implicit(args)) => crate::implicit_cli::run(&args),
        Some(Command::Tessellate(args)) => run_tessellate(&args),
        Some(Command::Info) => info(),
        Some(Command::Bench(bench)) => run_bench(&bench),
    }
}

/// Ends the process with clap's usage error for `subcommand` (exit
/// status 2, as the parser's own): for arguments that are unusable
/// together, or against what the input is, found after parsing.
pub(crate) fn usage_error(subcommand: &str, message: &str) -> ! {
    use clap::CommandFactory;
    let mut command = Args::command();
    command.build();
    match command.find_subcommand_mut(subcommand) {
        Some(sub) => sub
            .clone()
            .bin_name(format!("gputess {subcommand}"))
            .error(clap::error::ErrorKind::ArgumentConflict, message)
            .exit(),
        None => command
            .error(clap::error::ErrorKind::ArgumentConflict, message)
            .exit(),
    }
}

/// Writes `line` and a newline to standard output.
fn print_line(line: std::fmt::Arguments<'_>) -> Result<(), Error> {
    writeln!(std::io::stdout().lock(), "{line}").map_err(|e| io_error("-", &e))
}

fn io_error(path: &str, e: &std::io::Error) -> Error {
    Error::Io {
        path: path.to_string(),
        message: e.to_string(),
    }
}

fn run_arclength(args: &ArclengthArgs) -> Result<(), Error> {
    if let Err(Error::InvalidOption { reason, .. }) =
        gputess::curve::arclength::check_accuracy(args.accuracy)
    {
        usage_error("arclength", &format!("--accuracy {reason}"));
    }
    let parsed = io::read_batch(&args.input, Some(2))?;
    let engine = engine_for(args.backend)?;
    let pieces: Vec<f64> = match &engine {
        Some(engine) => engine
            .arc_lengths(&parsed.batch)
            .map_err(|e| parsed.group_error(e))?
            .into_iter()
            .map(f64::from)
            .collect(),
        None => {
            cpu::arc_lengths(&parsed.batch, args.accuracy).map_err(|e| parsed.group_error(e))?
        }
    };
    let lengths: Vec<f64> = parsed
        .groups
        .iter()
        .map(|g| match (&engine, g.exact_length) {
            (None, Some(exact)) => exact,
            _ => pieces[g.pieces.clone()].iter().sum(),
        })
        .collect();
    // A spline's pieces, or a closed form (a circle of radius 1e308), can
    // each be finite and still sum past the output type: an error, where
    // JSON would print `null`.
    let output = if engine.is_some() { "f32" } else { "f64" };
    let limit = if engine.is_some() {
        f64::from(f32::MAX)
    } else {
        f64::MAX
    };
    if let Some((curve, &value)) = lengths
        .iter()
        .enumerate()
        .find(|(_, l)| l.is_nan() || l.abs() > limit)
    {
        return Err(Error::curve(
            curve,
            gputess::CurveError::ResultOutOfRange {
                quantity: "arc length",
                value,
                output,
                hint: "",
            },
        ));
    }
    let mut out = std::io::stdout().lock();
    let text = serde_json::json!({ "lengths": lengths }).to_string();
    writeln!(out, "{text}").map_err(|e| io_error("-", &e))
}

fn run_flatten(args: &FlattenArgs) -> Result<(), Error> {
    if let Err(Error::InvalidOption { reason, .. }) =
        gputess::curve::flatten::check_tolerance(args.tolerance)
    {
        usage_error("flatten", &format!("--tolerance {reason}"));
    }
    // JSON or SVG: any other name would get JSON under a misleading one.
    let named = args.output.extension().map(|e| e.to_ascii_lowercase());
    if !matches!(
        named.as_deref().and_then(|e| e.to_str()),
        None | Some("json" | "svg")
    ) {
        usage_error(
            "flatten",
            &format!(
                "--output {}: flatten writes JSON (*.json, a name without an extension, or -) or SVG (*.svg)",
                args.output.display()
            ),
        );
    }
    let parsed = io::read_batch(&args.input, Some(2))?;
    // Widened to f64 so both backends share one writer.
    let (points, spans): (Vec<f64>, Vec<gputess::CurveSpan>) = match engine_for(args.backend)? {
        Some(engine) => {
            let f = engine
                .flatten(&parsed.batch, args.tolerance, args.max_segments)
                .map_err(|e| parsed.group_error(e))?;
            let spans = (0..f.len()).map(|i| f.span(i)).collect();
            (f.points().iter().map(|&x| f64::from(x)).collect(), spans)
        }
        None => {
            let f = cpu::flatten(&parsed.batch, args.tolerance, args.max_segments)
                .map_err(|e| parsed.group_error(e))?;
            let spans = (0..f.len()).map(|i| f.span(i)).collect();
            (f.points().to_vec(), spans)
        }
    };
    let curves: Vec<serde_json::Value> = parsed
        .groups
        .iter()
        .map(|g| {
            let mut vertices: Vec<Vec<f64>> = Vec::new();
            for (k, piece) in g.pieces.clone().enumerate() {
                let span = spans[piece];
                let skip = usize::from(k > 0);
                for v in points[span.range()].chunks(span.dimension).skip(skip) {
                    vertices.push(v.to_vec());
                }
            }
            serde_json::json!({ "points": vertices })
        })
        .collect();
    if args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
    {
        return write_text(&args.output, &svg_of(&curves)?);
    }
    let text = serde_json::json!({ "curves": curves }).to_string();
    write_text(&args.output, &text)
}

/// The polylines as SVG paths (the first two coordinates, y up), fitted
/// into a 1000-unit box with a 5% margin; a 1D curve is drawn on y = 0.
fn svg_of(curves: &[serde_json::Value]) -> Result<String, Error> {
    let mut paths = Vec::new();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for curve in curves {
        let mut points = Vec::new();
        for v in curve["points"].as_array().into_iter().flatten() {
            let x = v[0].as_f64().unwrap_or(0.0);
            let y = v.get(1).and_then(serde_json::Value::as_f64).unwrap_or(0.0);
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
            points.push((x, y));
        }
        paths.push(points);
    }
    if paths.iter().all(Vec::is_empty) {
        return Err(Error::Format {
            format: "SVG",
            reason: "the batch has no curve to draw".into(),
        });
    }
    // Drawn in a 1000-unit box (readable numbers at any scale), y up.
    // Offsets from the lower corner are taken in halves where a whole one
    // overflows (coordinates of 1e308 and -1e308), and divided by the
    // size before they are scaled to the box: 900 / size overflows for a
    // subnormal size.
    let halved = (hi[0] - lo[0]).is_infinite() || (hi[1] - lo[1]).is_infinite();
    let offset = |v: f64, from: f64| {
        if halved {
            v / 2.0 - from / 2.0
        } else {
            v - from
        }
    };
    let size = offset(hi[0], lo[0]).max(offset(hi[1], lo[1]));
    let fit = |v: f64, from: f64| {
        if size > 0.0 {
            offset(v, from) / size * 900.0
        } else {
            0.0
        }
    };
    let to_box = |(x, y): (f64, f64)| (50.0 + fit(x, lo[0]), 950.0 - fit(y, lo[1]));
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 1000 1000\" width=\"800\" height=\"800\">\n",
    );
    for points in paths {
        let mut d = String::new();
        for (k, &p) in points.iter().enumerate() {
            let (x, y) = to_box(p);
            d.push_str(&format!("{}{x:.3} {y:.3}", if k == 0 { "M" } else { " L" }));
        }
        svg.push_str(&format!(
            "<path d=\"{d}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>\n"
        ));
    }
    svg.push_str("</svg>\n");
    Ok(svg)
}

/// `eval --curvature`: positions (and derivatives) with the frame of every
/// sample, pieces of a typed curve merged without repeating their joints.
fn run_eval_with_curvature(
    args: &EvalArgs,
    parsed: &io::JsonBatch,
    options: &EvalOptions,
    evaluator: &gputess::backend::Evaluator,
) -> Result<(), Error> {
    let batch = &parsed.batch;
    let widen = |v: &[f32]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
    // Per piece: positions, derivatives, tangents, normals, curvatures.
    type Pieces = Vec<(Vec<f64>, Option<Vec<f64>>, Vec<f64>, Vec<f64>, Vec<f64>)>;
    let pieces: Pieces = match evaluator.engine() {
        Some(engine) => {
            let result = engine
                .evaluate(batch, options)
                .map_err(|e| parsed.group_error(e))?;
            let frames = engine
                .differential(batch)
                .map_err(|e| parsed.group_error(e))?;
            (0..batch.len())
                .map(|i| {
                    (
                        widen(result.curve_positions(i)),
                        result.curve_derivatives(i).map(widen),
                        widen(frames.curve_tangents(i)),
                        widen(frames.curve_normals(i)),
                        widen(frames.curve_curvatures(i)),
                    )
                })
                .collect()
        }
        None => {
            let result = cpu::evaluate(batch, options).map_err(|e| parsed.group_error(e))?;
            let frames = cpu::differential(batch).map_err(|e| parsed.group_error(e))?;
            (0..batch.len())
                .map(|i| {
                    (
                        result.curve_positions(i).to_vec(),
                        result.curve_derivatives(i).map(<[f64]>::to_vec),
                        frames.curve_tangents(i).to_vec(),
                        frames.curve_normals(i).to_vec(),
                        frames.curve_curvatures(i).to_vec(),
                    )
                })
                .collect()
        }
    };
    let number = |x: f64| {
        serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
    };
    let rows = |v: &[f64], d: usize, skip: usize| -> Vec<serde_json::Value> {
        v.chunks(d)
            .skip(skip)
            .map(|p| serde_json::Value::Array(p.iter().map(|&x| number(x)).collect()))
            .collect()
    };
    let mut curves = Vec::with_capacity(parsed.groups.len());
    for group in &parsed.groups {
        let d = batch.curve(group.pieces.start).dimension();
        let mut fields: [Vec<serde_json::Value>; 5] = Default::default();
        for (k, piece) in group.pieces.clone().enumerate() {
            let skip = usize::from(k > 0);
            let (p, dv, t, n, c) = &pieces[piece];
            fields[0].extend(rows(p, d, skip));
            if let Some(dv) = dv {
                fields[1].extend(rows(dv, d, skip));
            }
            fields[2].extend(rows(t, d, skip));
            fields[3].extend(rows(n, d, skip));
            fields[4].extend(c.iter().skip(skip).map(|&x| number(x)));
        }
        let [points, derivatives, tangents, normals, curvatures] = fields;
        let mut curve = serde_json::json!({
            "points": points,
            "tangents": tangents,
            "normals": normals,
            "curvatures": curvatures,
        });
        if args.derivatives {
            curve["derivatives"] = serde_json::Value::Array(derivatives);
        }
        curves.push(curve);
    }
    let text = serde_json::json!({ "curves": curves }).to_string();
    write_text(&args.output, &text)
}

/// Writes `text` and a newline to `output` (`-`: standard output).
fn write_text(output: &Path, text: &str) -> Result<(), Error> {
    if output == Path::new("-") {
        writeln!(std::io::stdout().lock(), "{text}").map_err(|e| io_error("-", &e))
    } else {
        std::fs::write(output, format!("{text}\n"))
            .map_err(|e| io_error(&output.display().to_string(), &e))
    }
}

fn run_eval(args: &EvalArgs) -> Result<(), Error> {
    if matches!(args.backend, BackendArg::CpuReference)
        && matches!(args.precision, Some(PrecisionArg::F32))
    {
        usage_error(
            "eval",
            "--precision f32: the reference computes in f64; use --backend cpu for f32",
        );
    }
    if is_npy(&args.input) || starts_with_npy_magic(&args.input) {
        return run_eval_npy(args);
    }
    if args.weights.is_some() {
        usage_error(
            "eval",
            "--weights applies to NPY input only; a JSON batch gives weights per curve",
        );
    }
    if args.chunk_curves.is_some() {
        usage_error(
            "eval",
            "--chunk-curves applies to NPY input only; a JSON batch is evaluated whole",
        );
    }
    if args.curvature && is_npy(&args.output) {
        usage_error(
            "eval",
            "--curvature is written as JSON; give an output that does not end in .npy",
        );
    }
    if args.curvature
        && matches!(args.backend, BackendArg::Gpu)
        && matches!(args.precision, Some(PrecisionArg::F64))
    {
        usage_error(
            "eval",
            "--curvature: the GPU computes frames and curvature in f32 only; drop --precision f64, or use --backend cpu for f64",
        );
    }
    let parsed = io::read_batch(&args.input, args.samples)?;
    let batch = &parsed.batch;
    if is_npy(&args.output) {
        // Refuse a ragged batch before evaluating it.
        parsed.check_npy()?;
    }
    let mut options = EvalOptions::new()
        .with_method(args.method.into())
        .with_derivatives(args.derivatives);
    let evaluator =
        gputess::backend::Evaluator::new(args.backend.into(), args.precision.map(Into::into))?;
    if args.curvature {
        if evaluator.engine().is_some() && evaluator.precision() == gputess::Precision::F64 {
            return Err(Error::InvalidOption {
                option: "--curvature",
                reason: "the GPU computes frames and curvature in f32 only; drop --precision \
                         f64, or use --backend cpu for f64"
                    .into(),
            });
        }
        return run_eval_with_curvature(args, &parsed, &options, &evaluator);
    }
    if let Some(cap) = args.max_output {
        options = options.with_max_output_bytes(cap);
    }
    match evaluator.evaluate(batch, &options) {
        Ok(gputess::backend::Output::F32(out)) => {
            write_result(&parsed.regroup(Ok(out))?, &args.output)
        }
        Ok(gputess::backend::Output::F64(out)) => {
            write_result(&parsed.regroup(Ok(out))?, &args.output)
        }
        Err(e) => Err(parsed.group_error(e)),
    }
}

/// Whether `path` names a regular file that starts like an NPY array
/// (whatever its name). Pipes and devices are not read here: the bytes
/// would be gone for the real reader.
fn starts_with_npy_magic(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 6];
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
        && std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut magic))
            .is_ok()
        && &magic == b"\x93NUMPY"
}

/// `eval` on NPY control points: streamed, chunk by chunk, to NPY.
fn run_eval_npy(args: &EvalArgs) -> Result<(), Error> {
    let refuse = |option: &str, reason: &str| -> Result<(), Error> {
        usage_error("eval", &format!("{option} {reason}"))
    };
    let Some(samples) = args.samples else {
        return refuse(
            "--samples",
            "is required with NPY input (the array holds control points only)",
        );
    };
    if args.curvature {
        return refuse(
            "--curvature",
            "is written as JSON; NPY input is streamed to NPY output",
        );
    }
    if args.derivatives && !is_npy(&args.output) {
        return refuse(
            "--derivatives",
            "go to NAME.derivatives.npy beside an output NAME.npy; name an output ending in .npy",
        );
    }
    // What is on disk is not a usage error (exit status 1).
    let on_disk = |reason: String| {
        Err(Error::InvalidOption {
            option: "--output",
            reason,
        })
    };
    if std::fs::metadata(&args.output).is_ok_and(|m| m.is_dir()) {
        return on_disk(format!(
            "{} is a directory; name a file ending in .npy",
            args.output.display()
        ));
    }
    let to_device = args.output == Path::new("-")
        || std::fs::metadata(&args.output).is_ok_and(|m| !m.is_file());
    if !is_npy(&args.output) && !to_device {
        return refuse(
            "--output",
            &format!(
                "{}: NPY input is written as NPY; name an output ending in .npy (or -, or a device)",
                args.output.display()
            ),
        );
    }
    // Writing over an input would destroy it: the files are read while
    // the output is written.
    let derivatives_path = crate::eval_stream::derivatives_path(&args.output);
    let outputs = std::iter::once(args.output.as_path())
        .chain(args.derivatives.then_some(derivatives_path.as_path()));
    for output in outputs {
        for input in std::iter::once(args.input.as_path()).chain(args.weights.as_deref()) {
            if same_file(output, input) {
                return on_disk(format!(
                    "{} is the input {}; write the result elsewhere",
                    output.display(),
                    input.display()
                ));
            }
        }
    }
    let evaluator =
        gputess::backend::Evaluator::new(args.backend.into(), args.precision.map(Into::into))?;
    let job = crate::eval_stream::StreamJob {
        input: &args.input,
        weights: args.weights.as_deref(),
        output: &args.output,
        samples,
        method: args.method.into(),
        derivatives: args.derivatives,
        chunk_curves: args
            .chunk_curves
            .map(|n| usize::try_from(n).unwrap_or(usize::MAX)),
        max_output: args.max_output,
    };
    let done = crate::eval_stream::run(&job, &evaluator)?;
    let points = done.curves as f64 * done.samples as f64;
    let peak = crate::eval_stream::peak_resident_bytes().map_or_else(String::new, |b| {
        format!("; peak memory {:.0} MiB", b as f64 / 1048576.0)
    });
    eprintln!(
        "{} curves x {} samples (dimension {}) in {} chunks, {:.3} s: {}, {} written{peak}; {} {} {}",
        done.curves,
        done.samples,
        done.dimension,
        done.chunks,
        done.seconds,
        points_rate(points, done.seconds),
        bytes_rate(done.bytes_written as f64, done.seconds),
        evaluator.backend(),
        evaluator.precision(),
        args.method.name(),
    );
    Ok(())
}

/// Whether two paths name one file (links followed).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(a), Ok(b)) => {
            use std::os::unix::fs::MetadataExt;
            a.is_file() && a.dev() == b.dev() && a.ino() == b.ino()
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => std::fs::canonicalize(a).ok() == std::fs::canonicalize(b).ok(),
        _ => false,
    }
}

/// Streams the result to `output` (JSON, or NPY by extension); with NPY
/// and derivatives, both files are written or neither.
fn write_result<S: Scalar>(result: &Evaluated<S>, output: &Path) -> Result<(), Error> {
    if !is_npy(output) {
        return io::write_outputs(&mut [(output, &mut |mut w: &mut dyn Write| {
            io::write_json(result, &mut w)
        })]);
    }
    io::check_npy(result, false)?;
    let derivatives_path = output.with_extension("derivatives.npy");
    let mut positions = |mut w: &mut dyn Write| io::write_npy(result, false, &mut w);
    let mut derivatives = |mut w: &mut dyn Write| io::write_npy(result, true, &mut w);
    match result.derivatives() {
        None => io::write_outputs(&mut [(output, &mut positions)]),
        Some(_) => io::write_outputs(&mut [
            (output, &mut positions),
            (&derivatives_path, &mut derivatives),
        ]),
    }
}

/// The embedded default model of `tessellate`.
const TEAPOT: &str = io::TEAPOT_BPT;

/// The mesh formats `tessellate` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MeshFormat {
    Obj,
    Glb,
    Json,
}

impl MeshFormat {
    /// From the output's name: `.glb` and `.json` by extension, OBJ for
    /// `.obj`, `-` and devices or pipes (`/dev/null`).
    fn of(output: &Path) -> Result<Self, Error> {
        let extension = output
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("obj") => return Ok(MeshFormat::Obj),
            Some("glb") => return Ok(MeshFormat::Glb),
            Some("json") => return Ok(MeshFormat::Json),
            _ => {}
        }
        if output == Path::new("-")
            || std::fs::metadata(output).is_ok_and(|m| !m.is_file() && !m.is_dir())
        {
            return Ok(MeshFormat::Obj);
        }
        Err(Error::InvalidOption {
            option: "--output",
            reason: format!(
                "{}: meshes are written as Wavefront OBJ (*.obj), binary glTF (*.glb) or JSON (*.json), or OBJ to - (standard output)",
                output.display()
            ),
        })
    }
}

/// The patches of `tessellate`'s input: `*.json`, standard input (JSON
/// when it starts with `{`, as it has no extension), or BPT.
fn read_patches(path: &Path) -> Result<Vec<gputess::surface::BezierPatch>, Error> {
    if path == Path::new("-") {
        gputess::render::scene::read_model(path)
    } else if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        io::read_patches_json(path)
    } else {
        io::read_bpt(path)
    }
}

fn run_tessellate(args: &TessellateArgs) -> Result<(), Error> {
    let format = MeshFormat::of(&args.output)?;
    let patches = match &args.input {
        None => io::parse_bpt(TEAPOT)?,
        Some(path) => read_patches(path).map_err(|e| e.in_file(path.display()))?,
    };
    let cap = args
        .max_output
        .unwrap_or_else(gputess::eval::default_max_output_bytes);
    let start = Instant::now();
    let (vertices, triangles, seconds, on) = match engine_for(args.backend)? {
        None => {
            let rates = args
                .tolerance
                .map(|t| surface::adaptive_rates(&patches, t))
                .transpose()?;
            let mesh = match &rates {
                Some(rates) => surface::tessellate_adaptive(&patches, rates, cap)?,
                None => surface::tessellate_uniform(&patches, args.grid, cap)?,
            };
            let seconds = start.elapsed().as_secs_f64();
            write_mesh(&mesh, &args.output, format)?;
            let counts = (mesh.positions.len(), mesh.triangle_count());
            (counts.0, counts.1, seconds, "the CPU reference".to_string())
        }
        Some(engine) => {
            let start = Instant::now();
            // The f32 error of the vertices counts against the tolerance.
            let rates = args
                .tolerance
                .map(|t| engine.adaptive_rates(&patches, t))
                .transpose()?;
            let mesh = match &rates {
                Some(rates) => engine.tessellate_adaptive(&patches, rates, cap)?,
                None => engine.tessellate(&patches, args.grid, cap)?,
            };
            let seconds = start.elapsed().as_secs_f64();
            write_mesh(&mesh, &args.output, format)?;
            let counts = (mesh.positions.len(), mesh.triangle_count());
            (counts.0, counts.1, seconds, engine.describe())
        }
    };
    let how = match args.tolerance {
        Some(t) => format!("to a tolerance of {t:?}"),
        None => format!("on a {}x{} grid", args.grid.u, args.grid.v),
    };
    eprintln!(
        "{} patches {how}: {vertices} vertices, {triangles} triangles, tessellated in {:.1} ms on {on}",
        patches.len(),
        seconds * 1e3
    );
    Ok(())
}

fn write_mesh<S: Scalar + Into<f64>>(
    mesh: &surface::Mesh<S>,
    output: &Path,
    format: MeshFormat,
) -> Result<(), Error> {
    if format == MeshFormat::Glb {
        io::check_glb(mesh)?;
    }
    io::write_outputs(&mut [(output, &mut |mut w: &mut dyn Write| match format {
        MeshFormat::Obj => io::write_obj(mesh, &mut w),
        MeshFormat::Glb => io::write_glb(mesh, &mut w),
        MeshFormat::Json => io::write_mesh_json(mesh, &mut w),
    })])
}

/// Whether the file name ends in `.npy` (any case), `.npy` itself included
/// (`Path::extension` sees no extension in a name that starts with its
/// only dot).
fn is_npy(path: &Path) -> bool {
    path.file_name().is_some_and(|name| {
        let name = name.as_encoded_bytes();
        name.len() >= 4 && name[name.len() - 4..].eq_ignore_ascii_case(b".npy")
    })
}

/// A `--rows` item, trimmed: an id or a prefix ending in `*` that names a
/// row, or `all`.
fn parse_row_pattern(item: &str) -> Result<String, String> {
    let pattern = item.trim();
    gputess::bench::RowSelection::check_pattern(pattern)?;
    Ok(pattern.to_owned())
}

fn run_bench(args: &BenchArgs) -> Result<(), Error> {
    if let Some(size) = args.render {
        let rounds = usize::try_from(args.rounds).unwrap_or(usize::MAX);
        return bench_render(size.u, size.v, rounds);
    }
    if let Some(grid) = args.teapot {
        let engine = Engine::new()?;
        let patches = io::parse_bpt(TEAPOT)?;
        let rounds = usize::try_from(args.rounds).unwrap_or(usize::MAX);
        let spec = gputess::bench::MeshSpec::Uniform(grid);
        say!(
            "{}",
            gputess::bench::measure_tessellation(
                &engine,
                &patches,
                &spec,
                rounds,
                args.cpu_rounds
            )?
        );
        return Ok(());
    }
    if !args.teapot_tolerance.is_empty() {
        let engine = Engine::new()?;
        let patches = io::parse_bpt(TEAPOT)?;
        let rounds = usize::try_from(args.rounds).unwrap_or(usize::MAX);
        let comparisons = gputess::bench::compare_adaptive(
            &engine,
            &patches,
            &args.teapot_tolerance,
            rounds,
            args.cpu_rounds,
        )?;
        for comparison in comparisons {
            say!("{comparison}");
        }
        return Ok(());
    }
    let curves = usize::try_from(args.curves).map_err(|_| Error::InvalidOption {
        option: "--curves",
        reason: "more curves than this host can index".into(),
    })?;
    let rows = if args.rows.is_empty() {
        gputess::bench::RowSelection::all()
    } else {
        gputess::bench::RowSelection::only(args.rows.iter().cloned())?
    };
    let batch = gputess::bench::random_curves(curves, args.degree.into(), args.samples)?;
    let engine = match Engine::new() {
        Ok(engine) => Some(engine),
        Err(e) => {
            eprintln!("no GPU adapter, so only the CPU rows are measured: {e}");
            None
        }
    };
    let rounds = usize::try_from(args.rounds).unwrap_or(usize::MAX);
    let measured =
        gputess::bench::measure(engine.as_ref(), &batch, rounds, args.cpu_rounds, &rows)?;
    for pattern in rows.unmatched(&measured) {
        eprintln!(
            "gputess: note: --rows {pattern} measured nothing (GPU rows need an adapter, the compensated kernels an exact self-test, the gpu-f64 rows SHADER_F64, and the CPU reference --cpu-rounds of at least 1)"
        );
    }
    if args.json {
        say!("{}", measured.to_json());
    } else {
        say!("{measured}");
    }
    Ok(())
}

fn info() -> Result<(), Error> {
    let choice = gputess::backend::auto_choice(gputess::backend::probe_adapter().as_ref(), None);
    say!("auto:     {} ({})", choice.backend, choice.reason);
    say!(
        "cpu:      {} threads for the fast CPU backend, its loops compiled for {}",
        rayon::current_num_threads(),
        gputess::cpu::fast::InstructionSet::detected().name()
    );
    let engine = Engine::new()?;
    let info = engine.adapter_info();
    let limits = engine.device().limits();
    say!("adapter:  {}", engine.describe());
    say!("driver:   {} {}", info.driver, info.driver_info);
    say!("type:     {:?}", info.device_type);
    say!(
        "max storage binding: {} bytes",
        limits.max_storage_buffer_binding_size
    );
    say!("max buffer size:     {} bytes", limits.max_buffer_size);
    say!(
        "max workgroups per dimension: {}",
        limits.max_compute_workgroups_per_dimension
    );
    say!("chunk size used:     {} bytes", engine.max_chunk_bytes());
    say!("zero-copy readback:  {}", engine.zero_copy_readback());
    say!(
        "timestamp queries:   {}",
        if engine.has_timestamp_queries() {
            "yes (gputess bench reports device time)"
        } else {
            "no"
        }
    );
    say!(
        "f64 kernels:         {}",
        if engine.has_f64() {
            "yes (SHADER_F64; --backend gpu --precision f64)"
        } else {
            "no (the adapter has no SHADER_F64)"
        }
    );
    match engine.compensated_arithmetic() {
        Ok(()) => say!(
            "compensated arithmetic: exact (TwoSum and TwoProduct self-test passed; --method compensated-de-casteljau available)"
        ),
        Err(e) => say!("compensated arithmetic: unavailable ({e})"),
    }
    Ok(())
}

/// The default job: the embedded example on both backends, then a timed
/// batch of 100,000 cubic curves.
fn demo() -> Result<(), Error> {
    let example = io::parse_batch(EMBEDDED_EXAMPLE, None)?.batch;
    let engine = match Engine::new() {
        Ok(engine) => {
            say!("GPU: {}", engine.describe());
            Some(engine)
        }
        Err(e) => {
            say!("no GPU ({e})\ncontinuing with the CPU reference only");
            None
        }
    };
    say!(
        "\nembedded example (examples/curves.json): {} curves, {} points",
        example.len(),
        example.total_points()
    );
    let options = EvalOptions::new().with_derivatives(true);
    let reference = cpu::evaluate(&example, &options)?;
    for i in 0..example.len() {
        let curve = example.curve(i);
        let d = curve.dimension();
        let points = reference.curve_positions(i);
        let first = &points[..d];
        let last = &points[points.len() - d..];
        say!(
            "  curve {i}: degree {} in {d}D{}, {} samples: C(t0) = {:?}, C(t_last) = {:?}",
            curve.degree(),
            if curve.is_rational() {
                ", rational"
            } else {
                ""
            },
            example.samples(i),
            first,
            last
        );
    }
    if let Some(engine) = &engine {
        for method in [Method::DeCasteljau, Method::Bernstein] {
            let options = options.with_method(method);
            let gpu = engine.evaluate(&example, &options)?;
            let reference = cpu::evaluate(&example, &options)?;
            say!(
                "  {method:?}: max |GPU - CPU| = {:.2e} (positions), {:.2e} (derivatives)",
                max_difference(gpu.positions(), reference.positions()),
                max_difference(
                    gpu.derivatives().unwrap_or(&[]),
                    reference.derivatives().unwrap_or(&[])
                )
            );
        }
    }

    let curves = 100_000;
    let samples = 64;
    let batch = gputess::bench::random_curves(curves, 3, samples)?;
    let points = batch.total_points() as f64;
    say!(
        "\nthroughput: {curves} cubic 2D curves x {samples} samples = {:.1} M points",
        points / 1e6
    );
    let options = EvalOptions::new();
    let start = Instant::now();
    let reference = cpu::evaluate(&batch, &options)?;
    let cpu_time = start.elapsed().as_secs_f64();
    say!(
        "  CPU reference (f64, one thread): {:7.1} ms, {:6.1} M points/s",
        cpu_time * 1e3,
        points / cpu_time / 1e6
    );
    if let Some(engine) = &engine {
        engine.evaluate(&batch, &options)?; // warm-up: first dispatch compiles lazily
        let start = Instant::now();
        let gpu = engine.evaluate(&batch, &options)?;
        let gpu_time = start.elapsed().as_secs_f64();
        say!(
            "  GPU end to end (upload, kernel, readback): {:7.1} ms, {:6.1} M points/s; max |GPU - CPU| = {:.2e}",
            gpu_time * 1e3,
            points / gpu_time / 1e6,
            max_difference(gpu.positions(), reference.positions())
        );
    }
    Ok(())
}

fn max_difference(a: &[f32], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - y).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::{bytes_rate, points_rate};

    #[test]
    fn rates_keep_a_figure_of_one_or_more_with_a_spaced_prefix() {
        assert_eq!(points_rate(353.2e6, 1.0), "353.2 M points/s");
        assert_eq!(points_rate(12_400.0, 1.0), "12.4 k points/s");
        assert_eq!(points_rate(3.0, 2.0), "1.50 points/s");
        assert_eq!(points_rate(999.96e3, 1.0), "1.00 M points/s");
        assert_eq!(points_rate(9.996e3, 1.0), "10.0 k points/s");
        assert_eq!(points_rate(0.0, 1.0), "0.00 points/s");
        assert_eq!(bytes_rate(2.834e9, 1.0), "2.83 GB/s");
        assert_eq!(bytes_rate(512e3, 1.0), "512.0 kB/s");
        assert_eq!(bytes_rate(5e12, 1.0), "5000.0 GB/s");
    }
}
