//! 1,000,000 random cubic 2D curves x 64 samples (64M points, 512 MB of f32
//! positions): the CPU reference, the fast CPU backend (f32 and f64), kurbo
//! and lyon_geom evaluating the same curves (one thread, into a reused
//! buffer), the GPU kernels alone, the GPU end to end (upload, kernel,
//! readback), and the store-only kernel writing the same bytes (the floor
//! for output-bound work).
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
    let mut out32 = vec![0.0f32; batch.total_scalars()];
    let mut out64 = vec![0.0f64; batch.total_scalars()];
    group.bench_function("cpu_fast_f32_into", |b| {
        b.iter(|| {
            cpu::fast::evaluate_into(&batch, Method::DeCasteljau, &mut out32, None)
                .expect("evaluate")
        })
    });
    group.bench_function("cpu_fast_f64_into", |b| {
        b.iter(|| {
            cpu::fast::evaluate_into(&batch, Method::DeCasteljau, &mut out64, None)
                .expect("evaluate")
        })
    });
    group.bench_function("cpu_fast_f32", |b| {
        b.iter(|| cpu::fast::evaluate::<f32>(&batch, &options).expect("evaluate"))
    });
    let cubics: Vec<[[f64; 2]; 4]> = (0..batch.len())
        .map(|i| {
            let c = batch.curve(i).coords();
            std::array::from_fn(|k| [c[2 * k], c[2 * k + 1]])
        })
        .collect();
    let params: Vec<f64> = (0..SAMPLES as usize)
        .map(|j| j as f64 / f64::from(SAMPLES - 1))
        .collect();
    group.bench_function("kurbo_eval_f64_1_thread", |b| {
        use kurbo::ParamCurve;
        let p = |q: [f64; 2]| kurbo::Point::new(q[0], q[1]);
        let curves: Vec<kurbo::CubicBez> = cubics
            .iter()
            .map(|c| kurbo::CubicBez::new(p(c[0]), p(c[1]), p(c[2]), p(c[3])))
            .collect();
        b.iter(|| {
            for (curve, out) in curves
                .iter()
                .zip(out64.chunks_exact_mut(2 * SAMPLES as usize))
            {
                for (&t, o) in params.iter().zip(out.chunks_exact_mut(2)) {
                    let q = curve.eval(t);
                    o[0] = q.x;
                    o[1] = q.y;
                }
            }
        })
    });
    group.bench_function("lyon_sample_f32_1_thread", |b| {
        let p = |q: [f64; 2]| lyon_geom::point(q[0] as f32, q[1] as f32);
        let curves: Vec<lyon_geom::CubicBezierSegment<f32>> = cubics
            .iter()
            .map(|c| lyon_geom::CubicBezierSegment {
                from: p(c[0]),
                ctrl1: p(c[1]),
                ctrl2: p(c[2]),
                to: p(c[3]),
            })
            .collect();
        let params: Vec<f32> = params.iter().map(|&t| t as f32).collect();
        b.iter(|| {
            for (curve, out) in curves
                .iter()
                .zip(out32.chunks_exact_mut(2 * SAMPLES as usize))
            {
                for (&t, o) in params.iter().zip(out.chunks_exact_mut(2)) {
                    let q = curve.sample(t);
                    o[0] = q.x;
                    o[1] = q.y;
                }
            }
        })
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
    match gputess::bench::measure(
        engine.as_ref(),
        batch,
        7,
        3,
        &gputess::bench::RowSelection::all(),
    ) {
        Ok(m) => println!("\n== side by side ==\n{m}"),
        Err(e) => eprintln!("side-by-side measurement failed: {e}"),
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
