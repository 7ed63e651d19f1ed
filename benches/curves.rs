//! Arc length and flattening side by side with kurbo and lyon on the same
//! random cubics (points uniform in `[0, 100]^2`, seeded).
//!
//! `cargo bench --bench curves`. Before criterion's timings, a summary
//! prints accuracy (arc length: relative error against the reference at
//! 1e-13) and segment counts with the true maximum deviation (flattening:
//! measured on the first 1,000 curves by dense sampling against the whole
//! polyline). `GPUTESS_BENCH_ARC_CURVES` (default 1,000,000) and
//! `GPUTESS_BENCH_FLATTEN_CURVES` (default 100,000) change the sizes.

use std::time::Duration;

use criterion::{Criterion, Throughput};
use gputess::curve::{arclength, BezierCurve};
use gputess::gpu::Engine;
use gputess::{cpu, CurveBatch, Sampling};
use kurbo::ParamCurveArclen;
use rand::{Rng, SeedableRng};

const ARC_ACCURACY: f64 = 1e-9;

fn count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Control points exact in f32, so that every backend sees the same curve.
fn random_cubics(n: usize, seed: u64) -> Vec<[[f64; 2]; 4]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            std::array::from_fn(|_| {
                std::array::from_fn(|_| f64::from((rng.random::<f64>() * 100.0) as f32))
            })
        })
        .collect()
}

fn batch_of(cubics: &[[[f64; 2]; 4]]) -> CurveBatch {
    let mut batch = CurveBatch::with_capacity(cubics.len(), cubics.len() * 8);
    for c in cubics {
        batch
            .push_points(c, None, Sampling::Uniform(2))
            .expect("finite points");
    }
    batch
}

fn kurbo_cubic(c: &[[f64; 2]; 4]) -> kurbo::CubicBez {
    let p = |q: [f64; 2]| kurbo::Point::new(q[0], q[1]);
    kurbo::CubicBez::new(p(c[0]), p(c[1]), p(c[2]), p(c[3]))
}

fn lyon_cubic(c: &[[f64; 2]; 4]) -> lyon_geom::CubicBezierSegment<f64> {
    let p = |q: [f64; 2]| lyon_geom::point(q[0], q[1]);
    lyon_geom::CubicBezierSegment {
        from: p(c[0]),
        ctrl1: p(c[1]),
        ctrl2: p(c[2]),
        to: p(c[3]),
    }
}

fn kurbo_polyline(c: &[[f64; 2]; 4], tolerance: f64) -> Vec<[f64; 2]> {
    let cubic = kurbo_cubic(c);
    let mut path = kurbo::BezPath::new();
    path.move_to(cubic.p0);
    path.curve_to(cubic.p1, cubic.p2, cubic.p3);
    let mut points = vec![c[0]];
    kurbo::flatten(path, tolerance, |el| {
        if let kurbo::PathEl::LineTo(p) = el {
            points.push([p.x, p.y]);
        }
    });
    points
}

fn lyon_polyline(c: &[[f64; 2]; 4], tolerance: f64) -> Vec<[f64; 2]> {
    let mut points = vec![c[0]];
    lyon_cubic(c).for_each_flattened(tolerance, &mut |line| points.push([line.to.x, line.to.y]));
    points
}

/// The largest distance from the curve (2,049 samples, then a local
/// refinement around the worst) to the whole polyline.
fn deviation(c: &[[f64; 2]; 4], polyline: &[[f64; 2]]) -> f64 {
    let curve = BezierCurve::from_points(c).expect("finite points");
    let distance = |t: f64| {
        let p = curve.eval(t);
        polyline
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let ab = [b[0] - a[0], b[1] - a[1]];
                let ap = [p[0] - a[0], p[1] - a[1]];
                let len2 = ab[0] * ab[0] + ab[1] * ab[1];
                let s = if len2 > 0.0 {
                    ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                ((ap[0] - s * ab[0]).powi(2) + (ap[1] - s * ab[1]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let samples = 2048;
    let mut best = (0.0, 0.0);
    for j in 0..=samples {
        let t = j as f64 / samples as f64;
        let d = distance(t);
        if d > best.0 {
            best = (d, t);
        }
    }
    let h = 1.0 / samples as f64;
    let (mut lo, mut hi) = ((best.1 - h).max(0.0), (best.1 + h).min(1.0));
    for _ in 0..40 {
        let m1 = hi - 0.618 * (hi - lo);
        let m2 = lo + 0.618 * (hi - lo);
        if distance(m1) > distance(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
        best.0 = best.0.max(distance(m1)).max(distance(m2));
    }
    best.0
}

fn summary(engine: Option<&Engine>, arc: &[[[f64; 2]; 4]], flat: &[[[f64; 2]; 4]]) {
    println!(
        "== arc length of {} random cubics at accuracy {ARC_ACCURACY:e}",
        arc.len()
    );
    let checked = arc.len().min(100_000);
    let truth: Vec<f64> = arc[..checked]
        .iter()
        .map(|c| {
            arclength::arc_length(BezierCurve::from_points(c).expect("finite").view(), 1e-13)
                .expect("valid accuracy")
        })
        .collect();
    let report = |name: &str, lengths: &[f64]| {
        let mut errors: Vec<f64> = lengths
            .iter()
            .zip(&truth)
            .map(|(l, t)| (l - t).abs() / t)
            .collect();
        errors.sort_by(f64::total_cmp);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        println!(
            "{name:>18}: relative error mean {mean:.1e}, median {:.1e}, 99.9% {:.1e}, max {:.1e} (first {checked} curves)",
            errors[errors.len() / 2],
            errors[errors.len() * 999 / 1000],
            errors[errors.len() - 1]
        );
    };
    let batch = batch_of(&arc[..checked]);
    report(
        "gputess CPU",
        &cpu::arc_lengths(&batch, ARC_ACCURACY).expect("valid"),
    );
    report(
        "kurbo arclen",
        &arc[..checked]
            .iter()
            .map(|c| kurbo_cubic(c).arclen(ARC_ACCURACY))
            .collect::<Vec<_>>(),
    );
    if let Some(engine) = engine {
        let gpu: Vec<f64> = engine
            .arc_lengths(&batch)
            .expect("GPU arc lengths")
            .into_iter()
            .map(f64::from)
            .collect();
        report("gputess GPU (f32)", &gpu);
    }
    let measured = flat.len().min(1000);
    for tolerance in [0.1, 0.01] {
        println!(
            "== flattening {} random cubics at tolerance {tolerance}",
            flat.len()
        );
        let batch = batch_of(flat);
        let ours = cpu::flatten(&batch, tolerance, 1 << 30).expect("flattening");
        let polyline = |f: &gputess::curve::flatten::Flattened<f64>, i: usize| -> Vec<[f64; 2]> {
            f.curve_points(i).chunks(2).map(|p| [p[0], p[1]]).collect()
        };
        let mut rows: Vec<(&str, usize, f64)> = Vec::new();
        let worst = (0..measured)
            .map(|i| deviation(&flat[i], &polyline(&ours, i)))
            .fold(0.0, f64::max);
        rows.push(("gputess CPU", ours.segments(), worst));
        if let Some(engine) = engine {
            let gpu = engine
                .flatten(&batch, tolerance, 1 << 30)
                .expect("GPU flattening");
            let worst = (0..measured)
                .map(|i| {
                    let line: Vec<[f64; 2]> = gpu
                        .curve_points(i)
                        .chunks(2)
                        .map(|p| [f64::from(p[0]), f64::from(p[1])])
                        .collect();
                    deviation(&flat[i], &line)
                })
                .fold(0.0, f64::max);
            rows.push(("gputess GPU (f32)", gpu.segments(), worst));
        }
        let kurbo: Vec<Vec<[f64; 2]>> = flat.iter().map(|c| kurbo_polyline(c, tolerance)).collect();
        let worst = (0..measured)
            .map(|i| deviation(&flat[i], &kurbo[i]))
            .fold(0.0, f64::max);
        rows.push((
            "kurbo flatten",
            kurbo.iter().map(|p| p.len() - 1).sum(),
            worst,
        ));
        let lyon: Vec<Vec<[f64; 2]>> = flat.iter().map(|c| lyon_polyline(c, tolerance)).collect();
        let worst = (0..measured)
            .map(|i| deviation(&flat[i], &lyon[i]))
            .fold(0.0, f64::max);
        rows.push((
            "lyon flattened",
            lyon.iter().map(|p| p.len() - 1).sum(),
            worst,
        ));
        let wang: u64 = flat
            .iter()
            .map(|c| {
                gputess::curve::flatten::wang_segments(
                    BezierCurve::from_points(c).expect("finite").view(),
                    tolerance,
                )
            })
            .sum();
        let kurbo_segments = rows
            .iter()
            .find(|r| r.0 == "kurbo flatten")
            .map_or(1, |r| r.1) as f64;
        for (name, segments, worst) in rows {
            println!(
                "{name:>18}: {segments} segments ({:.3}x kurbo), worst deviation {:.3} x tolerance (first {measured} curves)",
                segments as f64 / kurbo_segments,
                worst / tolerance
            );
        }
        println!(
            "{:>18}: {wang} segments ({:.3}x kurbo)",
            "Wang uniform",
            wang as f64 / kurbo_segments
        );
    }
}

fn bench(c: &mut Criterion) {
    let arc = random_cubics(count("GPUTESS_BENCH_ARC_CURVES", 1_000_000), 1);
    let flat = random_cubics(count("GPUTESS_BENCH_FLATTEN_CURVES", 100_000), 2);
    let engine = match Engine::new() {
        Ok(engine) => Some(engine),
        Err(e) => {
            eprintln!("no GPU adapter, GPU benchmarks skipped: {e}");
            None
        }
    };
    summary(engine.as_ref(), &arc, &flat);

    let batch = batch_of(&arc);
    let mut group = c.benchmark_group(format!("arclength_{}_cubics", arc.len()));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Elements(arc.len() as u64));
    group.bench_function("gputess_cpu", |b| {
        b.iter(|| cpu::arc_lengths(&batch, ARC_ACCURACY).expect("valid"))
    });
    group.bench_function("kurbo", |b| {
        b.iter(|| {
            arc.iter()
                .map(|c| kurbo_cubic(c).arclen(ARC_ACCURACY))
                .sum::<f64>()
        })
    });
    if let Some(engine) = &engine {
        group.bench_function("gputess_gpu", |b| {
            b.iter(|| engine.arc_lengths(&batch).expect("GPU"))
        });
    }
    group.finish();

    let batch = batch_of(&flat);
    for tolerance in [0.1, 0.01] {
        let mut group = c.benchmark_group(format!("flatten_{}_cubics_tol_{tolerance}", flat.len()));
        group
            .sample_size(10)
            .measurement_time(Duration::from_secs(5));
        group.throughput(Throughput::Elements(flat.len() as u64));
        group.bench_function("gputess_cpu", |b| {
            b.iter(|| cpu::flatten(&batch, tolerance, 1 << 30).expect("flattening"))
        });
        if let Some(engine) = &engine {
            group.bench_function("gputess_gpu", |b| {
                b.iter(|| engine.flatten(&batch, tolerance, 1 << 30).expect("GPU"))
            });
        }
        group.bench_function("kurbo", |b| {
            b.iter(|| {
                flat.iter()
                    .map(|c| kurbo_polyline(c, tolerance).len())
                    .sum::<usize>()
            })
        });
        group.bench_function("lyon", |b| {
            b.iter(|| {
                flat.iter()
                    .map(|c| lyon_polyline(c, tolerance).len())
                    .sum::<usize>()
            })
        });
        group.finish();
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
