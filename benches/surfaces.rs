//! The Utah teapot (32 bicubic patches) tessellated: on a 64 x 64 grid per
//! patch (the CPU reference, the GPU kernels alone, the GPU end to end,
//! and the store-only kernel writing the same bytes), and adaptively at a
//! tolerance of 0.001 against the uniform grid the same bound guarantees.
//!
//! `cargo bench --bench surfaces`. After criterion's groups, a
//! side-by-side summary runs the variants interleaved and prints medians,
//! vertices/s and ratios to the floor. `GPUTESS_BENCH_GRID` changes the
//! grid (default 64; 512 is the 8.4 M-vertex case).

use std::time::Duration;

use criterion::{Criterion, Throughput};
use gputess::bench::MeshSpec;
use gputess::gpu::Engine;
use gputess::surface::{self, Grid};

const TEAPOT: &str = include_str!("../data/teapot.bpt");
const TOLERANCE: f64 = 0.001;

fn grid() -> Grid {
    Grid::square(
        std::env::var("GPUTESS_BENCH_GRID")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(64),
    )
}

fn bench(c: &mut Criterion) {
    let patches = gputess::io::parse_bpt(TEAPOT).expect("the teapot parses");
    let grid = grid();
    let engine = match Engine::new() {
        Ok(engine) => Some(engine),
        Err(e) => {
            eprintln!("no GPU adapter, GPU benchmarks skipped: {e}");
            None
        }
    };
    let mut group = c.benchmark_group(format!("teapot_{}x{}", grid.u, grid.v));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Elements(grid.vertices() * patches.len() as u64));
    group.bench_function("cpu_reference", |b| {
        b.iter(|| surface::tessellate_uniform(&patches, grid, u64::MAX).expect("tessellate"))
    });
    if let Some(engine) = &engine {
        let resident = engine
            .tessellate_on_device(&patches, grid, u64::MAX)
            .expect("tessellate");
        resident.compute().expect("warm-up");
        group.bench_function("gpu_kernels", |b| {
            b.iter(|| resident.compute().expect("dispatch"))
        });
        let floor = engine
            .store_floor((resident.output_bytes() / 16) as usize, 4)
            .expect("floor");
        floor.compute().expect("warm-up");
        group.bench_function("gpu_store_floor", |b| {
            b.iter(|| floor.compute().expect("dispatch"))
        });
        group.bench_function("gpu_end_to_end", |b| {
            b.iter(|| {
                engine
                    .tessellate(&patches, grid, u64::MAX)
                    .expect("tessellate")
            })
        });
    }
    group.finish();

    let rates = surface::adaptive_rates(&patches, TOLERANCE).expect("rates");
    let uniform = surface::uniform_grid_for_tolerance(&patches, TOLERANCE).expect("grid");
    let mut group = c.benchmark_group(format!("teapot_tolerance_{TOLERANCE}"));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    group.bench_function("rates", |b| {
        b.iter(|| surface::adaptive_rates(&patches, TOLERANCE).expect("rates"))
    });
    group.bench_function("cpu_adaptive", |b| {
        b.iter(|| surface::tessellate_adaptive(&patches, &rates, u64::MAX).expect("tessellate"))
    });
    if let Some(engine) = &engine {
        group.bench_function("gpu_adaptive_end_to_end", |b| {
            b.iter(|| {
                engine
                    .tessellate_adaptive(&patches, &rates, u64::MAX)
                    .expect("tessellate")
            })
        });
        group.bench_function(
            format!("gpu_uniform_{}x{}_end_to_end", uniform.u, uniform.v),
            |b| {
                b.iter(|| {
                    engine
                        .tessellate(&patches, uniform, u64::MAX)
                        .expect("tessellate")
                })
            },
        );
    }
    group.finish();

    if let Some(engine) = &engine {
        println!("\n== side by side ==");
        for spec in [MeshSpec::Uniform(grid), MeshSpec::Adaptive(rates)] {
            match gputess::bench::measure_tessellation(engine, &patches, &spec, 7, 3) {
                Ok(m) => println!("{m}"),
                Err(e) => eprintln!("side-by-side measurement failed: {e}"),
            }
        }
    }
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
