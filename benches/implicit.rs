//! Implicit curves: chain coding of a 4096 x 4096 grid on the GPU against
//! the f64 reference (and, when `GPUTESS_BENCH_PYTHON` names a Python with
//! numpy, scikit-image and contourpy, against `skimage.measure.find_contours`
//! and contourpy on the same grid, in the same run), subdivision of the
//! same curve, and the sign test of 10,000,000 points.
//!
//! `cargo bench --bench implicit`. A summary of medians over interleaved
//! rounds prints first (`GPUTESS_BENCH_ROUNDS`, default 5), then
//! criterion's timings of the smaller jobs.

use std::time::{Duration, Instant};

use criterion::Criterion;
use gputess::gpu::Engine;
use gputess::implicit::{self, Bounds, ContourOptions, Expr, Grid};
use rand::{Rng, SeedableRng};

/// Two test functions: one circle (few crossings), and a field of loops
/// (about 40 times as many crossing cells).
const CURVES: [(&str, &str); 2] = [
    ("circle", "x^2 + y^2 - 36"),
    ("loops", "sin(2 * x) * cos(2 * y) - 0.2"),
];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The Python reference's medians (ms) for `text` on the grid, if a Python
/// is configured: (numpy evaluation, find_contours, contourpy).
fn python_medians(python: &str, text: &str, resolution: u32, rounds: usize) -> Option<String> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/contour_reference.py");
    let out = std::process::Command::new(python)
        .args([script, text, &resolution.to_string(), &rounds.to_string()])
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!(
            "python reference failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn summary(engine: Option<&Engine>) {
    let rounds = count("GPUTESS_BENCH_ROUNDS", 5);
    let resolution = 4096;
    let grid = Grid::new(
        Bounds::new([-8.0, -8.0], [8.0, 8.0]).expect("bounds"),
        resolution,
    )
    .expect("grid");
    let options = ContourOptions::default();
    println!("chain coding on a {resolution} x {resolution} grid over [-8, 8]^2, medians of {rounds} interleaved rounds:");
    for (name, text) in CURVES {
        let f = Expr::parse_2d(text).expect("expression");
        // Warm-up: the kernel is built once per expression.
        if let Some(e) = engine {
            let _ = e.contour(&f, &grid, &options);
        }
        let (mut gpu, mut cpu, mut sub) = (Vec::new(), Vec::new(), Vec::new());
        let mut shape = String::new();
        for _ in 0..rounds {
            if let Some(e) = engine {
                let start = Instant::now();
                let c = e.contour(&f, &grid, &options).expect("gpu contour");
                gpu.push(ms(start));
                shape = format!(
                    "{} polylines, {} crossing cells",
                    c.polylines.len(),
                    c.crossing_cells
                );
            }
            let start = Instant::now();
            let c = implicit::contour(&f, &grid, &options).expect("cpu contour");
            cpu.push(ms(start));
            if shape.is_empty() {
                shape = format!(
                    "{} polylines, {} crossing cells",
                    c.polylines.len(),
                    c.crossing_cells
                );
            }
            let start = Instant::now();
            let s = implicit::subdivide(&f, &grid, &Default::default()).expect("subdivision");
            sub.push(ms(start));
            assert_eq!(s.contours.polylines, c.polylines);
        }
        println!("  {name} ({text}): {shape}");
        if engine.is_some() {
            println!(
                "    GPU evaluation + contouring + linking: {:9.1} ms",
                median(gpu.clone())
            );
        }
        println!(
            "    CPU reference (f64):                   {:9.1} ms",
            median(cpu.clone())
        );
        println!(
            "    CPU subdivision (f64 intervals):       {:9.1} ms",
            median(sub)
        );
        if let Ok(python) = std::env::var("GPUTESS_BENCH_PYTHON") {
            if let Some(line) = python_medians(&python, text, resolution, rounds) {
                println!("    {line}");
            }
        }
    }
    let n = count("GPUTESS_BENCH_POINTS", 10_000_000);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let points: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0)])
        .collect();
    let narrow: Vec<[f32; 2]> = points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
    println!("sign test of {n} points, medians of {rounds} rounds:");
    for (name, text) in CURVES {
        let f = Expr::parse_2d(text).expect("expression");
        let (mut gpu, mut gpu32, mut cpu) = (Vec::new(), Vec::new(), Vec::new());
        if let Some(e) = engine {
            let _ = e.classify(&f, &points[..1000], 0.0);
        }
        for _ in 0..rounds {
            if let Some(e) = engine {
                let start = Instant::now();
                e.classify(&f, &points, 0.01).expect("gpu classify");
                gpu.push(ms(start));
                let start = Instant::now();
                e.classify_f32(&f, &narrow, 0.01).expect("gpu classify f32");
                gpu32.push(ms(start));
            }
            let start = Instant::now();
            implicit::classify(&f, &points, 0.01).expect("cpu classify");
            cpu.push(ms(start));
        }
        let rate = |t: f64| n as f64 / t / 1e3;
        println!("  {name}:");
        if engine.is_some() {
            let (g, g32) = (median(gpu), median(gpu32));
            println!(
                "    GPU, f64 points in:   {g:9.1} ms ({:6.1} M points/s)",
                rate(g)
            );
            println!(
                "    GPU, f32 points in:   {g32:9.1} ms ({:6.1} M points/s)",
                rate(g32)
            );
        }
        let c = median(cpu);
        println!(
            "    CPU reference (f64):  {c:9.1} ms ({:6.1} M points/s)",
            rate(c)
        );
    }
}

fn main() {
    let engine = Engine::new().ok();
    match &engine {
        Some(e) => println!("GPU: {}", e.describe()),
        None => println!("no GPU adapter: CPU only"),
    }
    summary(engine.as_ref());

    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    let grid =
        Grid::new(Bounds::new([-8.0, -8.0], [8.0, 8.0]).expect("bounds"), 1024).expect("grid");
    let f = Expr::parse_2d(CURVES[1].1).expect("expression");
    let options = ContourOptions::default();
    let mut group = c.benchmark_group("contour 1024^2 loops");
    if let Some(e) = &engine {
        group.bench_function("gpu", |b| {
            b.iter(|| e.contour(&f, &grid, &options).expect("gpu"))
        });
    }
    group.bench_function("cpu reference", |b| {
        b.iter(|| implicit::contour(&f, &grid, &options).expect("cpu"))
    });
    group.bench_function("cpu subdivision", |b| {
        b.iter(|| implicit::subdivide(&f, &grid, &Default::default()).expect("subdivision"))
    });
    group.finish();
    c.final_summary();
}
