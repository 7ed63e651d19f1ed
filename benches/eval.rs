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

use std::time::Duration;

use criterion::{Criterion, Throughput};
use gputess::gpu::Engine;
use gputess::{cpu, CurveBatch, EvalOptions, Method};

const SAMPLES: u32 = 64;

fn curves() -> usize {
    std::env::var("GPUTESS_BENCH_CURVES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000)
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
    let batch = gputess::bench::random_curves(curves(), 3, SAMPLES).expect("valid batch");
    let points = batch.total_points();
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
    summary(&batch);
}

fn summary(batch: &CurveBatch) {
    let engine = engine();
    match gputess::bench::measure(engine.as_ref(), batch, 7, 3) {
        Ok(m) => println!("\n== side by side ==\n{m}"),
        Err(e) => eprintln!("side-by-side measurement failed: {e}"),
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
