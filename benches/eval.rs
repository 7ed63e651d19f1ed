//! 1,000,000 random cubic 2D curves x 64 samples (64M points, 512 MB of f32
//! positions): the CPU reference, the GPU kernels alone, the GPU end to end
//! (upload, kernel, readback), and the store-only kernel writing the same
//! bytes (the floor for output-bound work).
//!
//! `cargo bench --bench eval`. After criterion's groups, a side-by-side
//! summary runs every variant interleaved and prints medians, points/s,
//! bytes/s, ratios to the floor, and the peak host memory of the
//! end-to-end call against the output size.
//!
//! `GPUTESS_BENCH_CURVES` changes the number of curves (default 1,000,000).

use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use gputess::gpu::Engine;
use gputess::{cpu, CurveBatch, EvalOptions, Method, Sampling};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const SAMPLES: u32 = 64;

fn curves() -> usize {
    std::env::var("GPUTESS_BENCH_CURVES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000)
}

fn random_cubics(count: usize) -> CurveBatch {
    let mut rng = StdRng::seed_from_u64(42);
    let mut batch = CurveBatch::with_capacity(count, count * 8);
    for _ in 0..count {
        let points: [[f64; 2]; 4] =
            std::array::from_fn(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]);
        batch
            .push_points(&points, None, Sampling::Uniform(SAMPLES))
            .expect("valid curve");
    }
    batch
}

fn engine() -> Option<Engine> {
    match Engine::new() {
        Ok(engine) => Some(engine),
        Err(e) => {
            eprintln!("no GPU adapter, GPU benchmarks skipped: {e}");
            None
        }
    }
}

fn bench(c: &mut Criterion) {
    let batch = random_cubics(curves());
    let points = batch.total_points();
    let output_bytes = (batch.total_scalars() * 4) as u64;
    let mut group = c.benchmark_group(format!("cubic2d_{}x{SAMPLES}", batch.len()));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(points as u64));
    let options = EvalOptions::new();
    group.bench_function("cpu_reference", |b| {
        b.iter(|| cpu::evaluate(&batch, &options).expect("evaluate"))
    });
    if let Some(engine) = engine() {
        for method in [Method::DeCasteljau, Method::Bernstein] {
            let options = options.with_method(method);
            let resident = engine.upload(&batch, &options).expect("upload");
            resident.compute().expect("warm-up");
            group.bench_function(format!("gpu_kernel_{method:?}"), |b| {
                b.iter(|| resident.compute().expect("dispatch"))
            });
        }
        let floor = engine.store_floor(points, 2).expect("floor");
        floor.compute().expect("warm-up");
        group.bench_function("gpu_store_floor", |b| {
            b.iter(|| floor.compute().expect("dispatch"))
        });
        group.bench_function("gpu_end_to_end", |b| {
            b.iter(|| engine.evaluate(&batch, &options).expect("evaluate"))
        });
    }
    group.finish();
    summary(&batch, output_bytes);
}

fn median(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Peak resident memory (VmHWM) and current (VmRSS) in bytes.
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

/// Resets VmHWM to the current RSS (Linux: write 5 to clear_refs).
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

fn summary(batch: &CurveBatch, output_bytes: u64) {
    let Some(engine) = engine() else { return };
    let points = batch.total_points() as f64;
    let options = EvalOptions::new();
    let kernels: Vec<_> = [Method::DeCasteljau, Method::Bernstein]
        .into_iter()
        .map(|m| {
            (
                m,
                engine
                    .upload(batch, &options.with_method(m))
                    .expect("upload"),
            )
        })
        .collect();
    let floor = engine.store_floor(batch.total_points(), 2).expect("floor");
    let time = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        f();
        start.elapsed().as_secs_f64()
    };
    let rounds = 7;
    let mut floor_times = Vec::new();
    let mut kernel_times = vec![Vec::new(); kernels.len()];
    let mut end_to_end = Vec::new();
    let mut cpu_times = Vec::new();
    floor.compute().expect("warm-up");
    for (_, k) in &kernels {
        k.compute().expect("warm-up");
    }
    for round in 0..rounds {
        floor_times.push(time(&mut || floor.compute().expect("floor")));
        for (times, (_, k)) in kernel_times.iter_mut().zip(&kernels) {
            times.push(time(&mut || k.compute().expect("kernel")));
        }
        end_to_end.push(time(&mut || {
            drop(engine.evaluate(batch, &options).expect("evaluate"))
        }));
        if round < 3 {
            cpu_times.push(time(&mut || {
                drop(cpu::evaluate(batch, &options).expect("evaluate"))
            }));
        }
    }
    drop(kernels);
    // Peak host memory of one end-to-end call, above what was resident before.
    let peak = (reset_peak())
        .then(|| {
            let (_, before) = memory()?;
            let result = engine.evaluate(batch, &options).expect("evaluate");
            let (peak, _) = memory()?;
            drop(result);
            Some(peak.saturating_sub(before))
        })
        .flatten();

    let floor = median(floor_times);
    println!(
        "\n== side-by-side medians ({rounds} rounds), {} on {} ==",
        batch.len(),
        engine.describe()
    );
    println!(
        "{} points, output {:.1} MB",
        points,
        output_bytes as f64 / 1e6
    );
    let row = |name: &str, t: f64| {
        println!(
            "{name:<28} {:9.1} ms  {:8.1} M points/s  {:6.2} GB/s  {:5.2}x floor",
            t * 1e3,
            points / t / 1e6,
            output_bytes as f64 / t / 1e9,
            t / floor
        );
    };
    row("store floor (same bytes)", floor);
    for (times, method) in kernel_times
        .into_iter()
        .zip([Method::DeCasteljau, Method::Bernstein])
    {
        row(&format!("kernel {method:?}"), median(times));
    }
    row("end to end DeCasteljau", median(end_to_end));
    row("CPU reference (f64, 1 thread)", median(cpu_times));
    match peak {
        Some(peak) => println!(
            "peak host memory of the end-to-end call: {:.1} MB = {:.2}x the output",
            peak as f64 / 1e6,
            peak as f64 / output_bytes as f64
        ),
        None => println!("peak host memory: /proc/self/clear_refs unavailable"),
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
