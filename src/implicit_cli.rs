//! `gputess implicit`: contours of f(x, y) = 0, space curves f = g = 0,
//! and the bulk sign test. Thin: every step is a library call.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gputess::gpu::Engine;
use gputess::implicit::{
    self, Bounds, Bounds3, Class, ContourOptions, Contours, Expr, Grid, SpaceOptions,
    SubdivisionOptions, UnresolvedCell,
};
use gputess::render::{self, implicit as scenes};
use gputess::{io, Error};

#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  gputess implicit \"x^2 + y^2 - 36\" --bounds -8,-8,8,8\n  gputess implicit \"x^2 + y^2 - 36\" --bounds -8,-8,8,8 --method subdivision -o circle.png\n  gputess implicit \"x^2+y^2+z^2-4\" \"(x-1)^2+y^2-1\" --bounds -3,-3,-3,3,3,3 -o viviani.png\n  gputess implicit classify \"x^2 + y^2 - 36\" --points points.npy -o classes.npy\n  gputess implicit classify \"x^2 + y^2 - 36\" --bounds -8,-8,8,8 --random 10000000"
)]
pub struct ImplicitArgs {
    /// f(x, y) for a curve in the plane; f and g (of x, y, z) for the space curve f = g = 0; or `classify` then f for the sign test. An expression starting with `-` goes after `--`, with every option before it.
    #[arg(required = true, num_args = 1..=3)]
    expressions: Vec<String>,
    /// The region: `XMIN,YMIN,XMAX,YMAX`, or `XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX` for a space curve.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_bounds)]
    bounds: Option<BoundsArg>,
    /// Cells along the longer side of the bounds (curves in the plane; default 512), or of the seed search (space curves; default 16).
    #[arg(long)]
    resolution: Option<u32>,
    /// Chain coding on the full grid, or subdivision (interval arithmetic; CPU) down to the grid's cells.
    #[arg(long, value_enum, default_value_t = MethodArg::Grid)]
    method: MethodArg,
    /// Where to compute: gpu (default; subdivision and space curves always run on the CPU) or cpu.
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Output: JSON (default, `-` is standard output), an SVG drawing (`*.svg`, plane curves), a PNG (`*.png`), or for `classify` an NPY array of class codes (`*.npy`).
    #[arg(short, long, default_value = "-")]
    output: PathBuf,
    /// Refuse more crossing (and unresolved) cells than this (curves in the plane; default 16777216).
    #[arg(long)]
    max_crossings: Option<u64>,
    /// Space curves: the longest step along the curve, from a millionth to a quarter of the bounds' diagonal (default: an eighth of the smallest seed cell, kept in that range).
    #[arg(long, allow_hyphen_values = true)]
    step: Option<f64>,
    /// `classify`: points as NPY (shape (n, 2), f8 or f4) or JSON ({"points": [[x, y], ...]}).
    #[arg(long)]
    points: Option<PathBuf>,
    /// `classify`: this many random points in the bounds instead of a file (uniform, seeded).
    #[arg(long)]
    random: Option<usize>,
    /// `classify`: the seed of `--random` (default 1).
    #[arg(long)]
    seed: Option<u64>,
    /// `classify`: a point within this distance of the curve (|f| <= eps |grad f|) is `on` it (default 0).
    #[arg(long, allow_hyphen_values = true)]
    eps: Option<f64>,
    /// `classify`: write only the counts of each class (JSON), not every point's.
    #[arg(long)]
    summary: bool,
    /// Print where the time went to standard error.
    #[arg(long)]
    timings: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum MethodArg {
    Grid,
    Subdivision,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BackendArg {
    Gpu,
    Cpu,
}

/// The numbers of `--bounds` (one value to clap, not a list).
#[derive(Debug, Clone)]
struct BoundsArg(Vec<f64>);

/// Four or six numbers separated by commas (finiteness and order are the
/// library's checks, with its messages).
fn parse_bounds(text: &str) -> Result<BoundsArg, String> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|p| p.trim().parse::<f64>()).collect();
    let values = values.map_err(|_| format!("{text}: bounds are numbers separated by commas"))?;
    if values.len() != 4 && values.len() != 6 {
        return Err(format!(
            "{text}: give 4 numbers (XMIN,YMIN,XMAX,YMAX) or 6 (XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX), not {}",
            values.len()
        ));
    }
    Ok(BoundsArg(values))
}

/// An argument problem: clap's usage error (exit status 2).
fn usage(message: &str) -> ! {
    crate::cli::usage_error("implicit", message)
}

/// `result`, or, where its error is an option's unusable value
/// (`--bounds`, `--resolution`, `--step`, `--eps`), that error as a usage error
/// (exit status 2, as the parser's own), which it is: the library checks
/// these, some against limits that depend on the bounds.
fn option_in_range<T>(result: Result<T, implicit::ImplicitError>) -> Result<T, Error> {
    match result {
        Err(
            e @ (implicit::ImplicitError::InvalidBounds { .. }
            | implicit::ImplicitError::InvalidResolution { .. }
            | implicit::ImplicitError::InvalidParameter { .. }),
        ) => usage(&e.to_string()),
        other => Ok(other?),
    }
}

/// Most points `--random` makes (16 bytes each in f64).
const MAX_RANDOM_POINTS: usize = 200_000_000;

/// Refuses options that the chosen mode would ignore.
fn refuse_unused(mode: &str, unused: &[(&str, bool)]) {
    for (name, given) in unused {
        if *given {
            usage(&format!("{name} does not apply to {mode}"));
        }
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

fn write_bytes(output: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let result = if output == Path::new("-") {
        std::io::stdout().lock().write_all(bytes)
    } else {
        std::fs::write(output, bytes)
    };
    result.map_err(|e| Error::Io {
        path: output.display().to_string(),
        message: e.to_string(),
    })
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Parses `text`; on a syntax error, shows the expression with a caret
/// under the column on standard error before the error itself.
fn parse(text: &str, two_d: bool) -> Result<Expr, Error> {
    let parsed = if two_d {
        Expr::parse_2d(text)
    } else {
        Expr::parse(text)
    };
    parsed.map_err(|e| {
        // A window of the text around the column, so that a huge
        // expression does not flood the terminal.
        if e.column() > 0 {
            let chars: Vec<char> = text.chars().collect();
            let at = e.column() - 1;
            let start = at.saturating_sub(40);
            let end = (at + 40).min(chars.len());
            let window: String = chars[start..end].iter().collect();
            let (open, close) = (
                if start > 0 { "..." } else { "" },
                if end < chars.len() { "..." } else { "" },
            );
            eprintln!(
                "  {open}{window}{close}\n  {}^",
                " ".repeat(open.len() + at - start)
            );
        }
        e.into()
    })
}

/// Runs `gputess implicit`.
pub fn run(args: &ImplicitArgs) -> Result<(), Error> {
    let out = extension(&args.output);
    if !["json", "svg", "png", "npy", ""].contains(&out.as_str()) && args.output != Path::new("-") {
        usage(&format!(
            "{}: the output is JSON (*.json or -), SVG (*.svg), PNG (*.png) or, for classify, NPY (*.npy)",
            args.output.display()
        ));
    }
    let plane_only = [
        ("--method", args.method != MethodArg::Grid),
        ("--max-crossings", args.max_crossings.is_some()),
    ];
    let classify_only = [
        ("--points", args.points.is_some()),
        ("--random", args.random.is_some()),
        ("--seed", args.seed.is_some()),
        ("--eps", args.eps.is_some()),
        ("--summary", args.summary),
    ];
    match args.expressions.as_slice() {
        [mode, f] if mode == "classify" => {
            refuse_unused("classify", &plane_only);
            refuse_unused(
                "classify",
                &[
                    ("--step", args.step.is_some()),
                    ("--resolution", args.resolution.is_some()),
                ],
            );
            if matches!(extension(&args.output).as_str(), "png" | "svg") {
                usage("classify writes JSON (*.json or -) or NPY (*.npy)");
            }
            classify(args, f)
        }
        [mode, ..] if mode == "classify" => usage("classify takes one expression f(x, y)"),
        [f] => {
            refuse_unused("a curve in the plane", &classify_only);
            refuse_unused("a curve in the plane", &[("--step", args.step.is_some())]);
            plane_curve(args, f)
        }
        [f, g] => {
            refuse_unused("a space curve", &classify_only);
            refuse_unused("a space curve", &plane_only);
            space_curve(args, f, g)
        }
        _ => usage("give f(x, y), or f and g of (x, y, z), or classify and f(x, y)"),
    }
}

fn plane_bounds(args: &ImplicitArgs) -> Result<Bounds, Error> {
    match args.bounds.as_ref().map(|b| b.0.as_slice()) {
        Some([x0, y0, x1, y1]) => option_in_range(Bounds::new([*x0, *y0], [*x1, *y1])),
        Some(_) => usage("a curve in the plane needs --bounds XMIN,YMIN,XMAX,YMAX (4 numbers)"),
        None => usage("--bounds XMIN,YMIN,XMAX,YMAX is required"),
    }
}

fn plane_curve(args: &ImplicitArgs, text: &str) -> Result<(), Error> {
    if extension(&args.output) == "npy" {
        usage("NPY output is for classify; write JSON, SVG or PNG");
    }
    let f = parse(text, true)?;
    let bounds = plane_bounds(args)?;
    let grid = option_in_range(Grid::new(bounds, args.resolution.unwrap_or(512)))?;
    let start = Instant::now();
    let max_crossings = args
        .max_crossings
        .unwrap_or(implicit::DEFAULT_MAX_CROSSINGS);
    // Subdivision's counts: boxes proved empty, and boxes evaluated.
    let (contours, unresolved, box_counts, backend) =
        match (args.method, args.backend.unwrap_or(BackendArg::Gpu)) {
            (MethodArg::Grid, BackendArg::Gpu) => {
                let engine = Engine::new()?;
                let options = ContourOptions { max_crossings };
                let c = engine.contour(&f, &grid, &options)?;
                (c, Vec::new(), None, engine.describe())
            }
            (MethodArg::Grid, BackendArg::Cpu) => {
                let options = ContourOptions { max_crossings };
                let c = implicit::contour(&f, &grid, &options)?;
                (c, Vec::new(), None, "CPU reference (f64)".to_string())
            }
            (MethodArg::Subdivision, _) => {
                if args.backend == Some(BackendArg::Gpu) {
                    // Subdivision is the CPU reference's; say so rather than
                    // pretend.
                    eprintln!(
                        "gputess: note: subdivision runs on the CPU (f64 interval arithmetic)"
                    );
                }
                let options = SubdivisionOptions {
                    max_crossings,
                    ..Default::default()
                };
                let s = implicit::subdivide(&f, &grid, &options)?;
                (
                    s.contours,
                    s.unresolved,
                    Some((s.proved_empty, s.boxes)),
                    "CPU reference (f64 intervals)".to_string(),
                )
            }
        };
    let compute_ms = ms(start);
    let on_gpu = !backend.contains("CPU");
    let gpu_range = if on_gpu {
        ", or a value on the way to it over- or underflows the GPU's f32 there (try --backend cpu)"
    } else {
        ""
    };
    if contours.cells > 0 && contours.skipped_cells == contours.cells {
        eprintln!("gputess: note: every cell was skipped: f is undefined at the nodes{gpu_range}");
    } else if contours.skipped_cells > 0 {
        eprintln!(
            "gputess: note: {} of {} cells were skipped{}: f is undefined at some of their corners or changes sign across a pole or jump{gpu_range}",
            contours.skipped_cells,
            contours.cells,
            if matches!(extension(&args.output).as_str(), "svg" | "png") {
                ""
            } else {
                " (see \"skipped_cells\")"
            }
        );
    }
    if args.method == MethodArg::Grid
        && contours.cells > 0
        && contours.crossing_cells == 0
        && contours.skipped_cells == 0
    {
        // f = 0 everywhere, or a curve where f touches 0 without changing
        // sign (x^2), has no sign change for the chain code to follow.
        eprintln!(
            "gputess: note: no curve found: f has one sign at every node; where f is 0 without changing sign (f = 0 everywhere, x^2) the sign test sees nothing, and --method subdivision reports such cells as unresolved"
        );
    }
    if args.timings {
        eprintln!(
            "{} x {} cells, {} crossing, {} polylines in {compute_ms:.1} ms on {backend}",
            grid.nx,
            grid.ny,
            contours.crossing_cells,
            contours.polylines.len()
        );
    }
    match extension(&args.output).as_str() {
        "svg" => write_bytes(
            &args.output,
            svg(&contours, &unresolved, &bounds).as_bytes(),
        ),
        "png" => {
            let width = 3.0;
            let scene = scenes::contour_scene(&contours.polylines, &unresolved, &bounds, width);
            png(&scene, &args.output)
        }
        _ => {
            let mut doc = serde_json::json!({
                "polylines": contours.polylines.iter().map(|l| serde_json::json!({
                    "closed": l.closed,
                    "points": l.points,
                })).collect::<Vec<_>>(),
                "cells": contours.cells,
                "crossing_cells": contours.crossing_cells,
                "skipped_cells": contours.skipped_cells,
            });
            if args.method == MethodArg::Subdivision {
                doc["unresolved"] = unresolved
                    .iter()
                    .map(|c| serde_json::json!({ "bounds": c.bounds, "zero_found": c.zero_found }))
                    .collect();
                let (proved_empty, boxes) = box_counts.unwrap_or_default();
                doc["proved_empty"] = proved_empty.into();
                doc["boxes"] = boxes.into();
            }
            let mut text = doc.to_string();
            text.push('\n');
            write_bytes(&args.output, text.as_bytes())
        }
    }
}

/// The polylines (and unresolved cells) in a 1000-unit box, y up.
fn svg(contours: &Contours, unresolved: &[UnresolvedCell], bounds: &Bounds) -> String {
    let [w, h] = bounds.size();
    let scale = 900.0 / w.max(h);
    let to_box = |x: f64, y: f64| {
        (
            50.0 + (x - bounds.min[0]) * scale,
            950.0 - (y - bounds.min[1]) * scale,
        )
    };
    let mut svg = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 1000 1000\" width=\"800\" height=\"800\">\n",
    );
    let (x0, y0) = to_box(bounds.min[0], bounds.max[1]);
    svg.push_str(&format!(
        "<rect x=\"{x0:.3}\" y=\"{y0:.3}\" width=\"{:.3}\" height=\"{:.3}\" fill=\"none\" stroke=\"#bbb\"/>\n",
        w * scale,
        h * scale
    ));
    for cell in unresolved {
        let (a, b) = to_box(cell.bounds[0], cell.bounds[3]);
        svg.push_str(&format!(
            "<rect x=\"{a:.3}\" y=\"{b:.3}\" width=\"{:.3}\" height=\"{:.3}\" fill=\"#d55e00\" fill-opacity=\"0.5\"/>\n",
            (cell.bounds[2] - cell.bounds[0]) * scale,
            (cell.bounds[3] - cell.bounds[1]) * scale
        ));
    }
    for line in &contours.polylines {
        let mut d = String::new();
        for (k, p) in line.points.iter().enumerate() {
            let (x, y) = to_box(p[0], p[1]);
            d.push_str(&format!("{}{x:.3} {y:.3}", if k == 0 { "M" } else { " L" }));
        }
        if line.closed {
            d.push_str(" Z");
        }
        svg.push_str(&format!(
            "<path d=\"{d}\" fill=\"none\" stroke=\"#0072b2\" stroke-width=\"1.5\"/>\n"
        ));
    }
    svg.push_str("</svg>\n");
    svg
}

fn png(scene: &render::scene::Scene, output: &Path) -> Result<(), Error> {
    let engine = Engine::new()?;
    let renderer = render::Renderer::new(&engine)?;
    let frame = renderer.render(scene, &render::RenderOptions::new(1024, 1024))?;
    frame.image.save_png(output)?;
    if output != Path::new("-") {
        eprintln!(
            "wrote {} (1024x1024, {})",
            output.display(),
            engine.describe()
        );
    }
    Ok(())
}

fn space_curve(args: &ImplicitArgs, f_text: &str, g_text: &str) -> Result<(), Error> {
    let f = parse(f_text, false)?;
    let g = parse(g_text, false)?;
    let bounds = match args.bounds.as_ref().map(|b| b.0.as_slice()) {
        Some([x0, y0, z0, x1, y1, z1]) => {
            option_in_range(Bounds3::new([*x0, *y0, *z0], [*x1, *y1, *z1]))?
        }
        Some(_) => usage("a space curve needs --bounds XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (6 numbers)"),
        None => usage("--bounds XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX is required"),
    };
    if matches!(extension(&args.output).as_str(), "svg" | "npy") {
        usage("a space curve is written as JSON or PNG");
    }
    if args.backend == Some(BackendArg::Gpu) {
        eprintln!("gputess: note: space curves are traced on the CPU (f64)");
    }
    let options = SpaceOptions {
        resolution: args.resolution.unwrap_or(16),
        step: args.step,
        ..Default::default()
    };
    option_in_range(implicit::check_space_options(&bounds, &options))?;
    let start = Instant::now();
    let found = implicit::trace_space_curve(&f, &g, &bounds, &options)?;
    if found.curves.is_empty() && found.seed_cells > 0 {
        eprintln!(
            "gputess: note: {} seed cells, but no curve where the surfaces cross at an angle (tangent or coincident surfaces?)",
            found.seed_cells
        );
    }
    if args.timings {
        eprintln!(
            "{} seed cells, {} curves in {:.1} ms",
            found.seed_cells,
            found.curves.len(),
            ms(start)
        );
    }
    match extension(&args.output).as_str() {
        "png" => png(
            &scenes::space_scene(&found.curves, &bounds, 3.0),
            &args.output,
        ),
        _ => {
            let doc = serde_json::json!({
                "polylines": found.curves.iter().map(|c| serde_json::json!({
                    "closed": c.closed,
                    "truncated": c.truncated,
                    "points": c.points,
                })).collect::<Vec<_>>(),
                "seed_cells": found.seed_cells,
                "undefined_points": found.undefined_points,
            });
            let mut text = doc.to_string();
            text.push('\n');
            write_bytes(&args.output, text.as_bytes())
        }
    }
}

/// Points from `--points` (NPY or JSON) or `--random`.
fn classify_points(args: &ImplicitArgs) -> Result<Vec<[f64; 2]>, Error> {
    match (&args.points, args.random) {
        (Some(_), Some(_)) => usage("give --points or --random, not both"),
        (None, None) => usage("classify needs --points FILE or --random N (with --bounds)"),
        (None, Some(n)) => {
            if n > MAX_RANDOM_POINTS {
                usage(&format!("--random {n}: at most {MAX_RANDOM_POINTS} points"));
            }
            let b = plane_bounds(args)?;
            // A small PCG-style generator: reproducible across platforms.
            let mut state = args.seed.unwrap_or(1).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let mut next = move || {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let [w, h] = b.size();
            Ok((0..n)
                .map(|_| [b.min[0] + w * next(), b.min[1] + h * next()])
                .collect())
        }
        (Some(path), None) => {
            if args.bounds.is_some() {
                usage("--bounds applies to --random points, not to a --points file");
            }
            let name = path.display().to_string();
            // 4 GiB: 268 M points of two f64, and a bound on what a
            // device or an endless pipe named by mistake can take.
            let bytes = io::read_input(path, 4 << 30)?;
            if bytes.starts_with(b"\x93NUMPY") {
                let (values, d) = io::read_points_npy(&bytes, &name)?;
                if d != 2 {
                    // The input is wrong, not an output: no "cannot write".
                    return Err(Error::Io {
                        path: name.clone(),
                        message: format!(
                            "classify takes points of 2 coordinates, the array has {d}"
                        ),
                    });
                }
                return Ok(values.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
            }
            #[derive(serde::Deserialize)]
            #[serde(deny_unknown_fields)]
            struct PointsFile {
                points: Vec<Vec<f64>>,
            }
            const EXPECTED: &str = r#"expected {"points": [[x, y], ...]} or an NPY file"#;
            // serde would read an array as the struct's fields in order.
            let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
            if first.is_some_and(|&b| b != b'{') {
                return Err(Error::Io {
                    path: name,
                    message: format!("not a JSON object; {EXPECTED}"),
                });
            }
            let parsed: PointsFile = serde_json::from_slice(&bytes).map_err(|e| {
                let error = io::json_error(&e);
                Error::Io {
                    path: name.clone(),
                    message: format!("{error} ({EXPECTED})"),
                }
            })?;
            parsed
                .points
                .iter()
                .enumerate()
                .map(|(k, p)| match p.as_slice() {
                    [x, y] => Ok([*x, *y]),
                    _ => Err(Error::Io {
                        path: name.clone(),
                        message: format!(
                            "point {k} has {} coordinates; classify takes points of 2",
                            p.len()
                        ),
                    }),
                })
                .collect()
        }
    }
}

fn classify(args: &ImplicitArgs, text: &str) -> Result<(), Error> {
    if args.summary && extension(&args.output) == "npy" {
        usage("--summary writes the counts as JSON; an NPY output holds one class a point");
    }
    let eps = args.eps.unwrap_or(0.0);
    option_in_range(implicit::check_eps(eps))?;
    let f = parse(text, true)?;
    let points = classify_points(args)?;
    let start = Instant::now();
    let (classes, backend) = match args.backend.unwrap_or(BackendArg::Gpu) {
        BackendArg::Gpu => {
            let engine = Engine::new()?;
            (engine.classify(&f, &points, eps)?, engine.describe())
        }
        BackendArg::Cpu => (
            implicit::classify(&f, &points, eps)?,
            "CPU reference (f64)".to_string(),
        ),
    };
    let elapsed = ms(start);
    let mut counts = [0u64; 4];
    for c in &classes {
        counts[*c as usize] += 1;
    }
    if args.timings {
        eprintln!(
            "{} points in {elapsed:.3} ms ({}) on {backend}",
            points.len(),
            crate::cli::points_rate(points.len() as f64, elapsed / 1e3)
        );
    }
    if extension(&args.output) == "npy" {
        let codes: Vec<u8> = classes.iter().map(|c| *c as u8).collect();
        return write_bytes(&args.output, &io::bytes_npy(&codes));
    }
    let mut doc = serde_json::json!({
        "counts": {
            "inside": counts[Class::Inside as usize],
            "outside": counts[Class::Outside as usize],
            "on": counts[Class::On as usize],
            "undefined": counts[Class::Undefined as usize],
        },
    });
    if !args.summary {
        doc["classes"] = classes.iter().map(|c| c.name()).collect();
    }
    let mut text = doc.to_string();
    text.push('\n');
    write_bytes(&args.output, text.as_bytes())
}
