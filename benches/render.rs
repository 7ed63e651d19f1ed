//! The default scene (the Utah teapot with its control net) rendered
//! headlessly: a whole frame (tessellation on the GPU, render pass,
//! readback) and its parts, at 1024 x 1024, plus PNG encoding.
//!
//! `cargo bench --bench render`; `GPUTESS_BENCH_SIZE` changes the side
//! (default 1024). `gputess bench --render 1024` prints the same split as
//! medians of one run, with the cold first frame.

use std::time::Duration;

use criterion::Criterion;
use gputess::gpu::Engine;
use gputess::render::{default_scene, RenderOptions, Renderer};

fn side() -> u32 {
    std::env::var("GPUTESS_BENCH_SIZE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1024)
}

fn bench(c: &mut Criterion) {
    let engine = match Engine::new() {
        Ok(engine) => engine,
        Err(e) => {
            eprintln!("no GPU adapter, render benchmarks skipped: {e}");
            return;
        }
    };
    let renderer = Renderer::new(&engine).expect("render pipelines");
    let side = side();
    let options = RenderOptions::new(side, side);
    let scene = default_scene();
    // The first frame compiles the shaders; keep it out of the samples.
    let warm = renderer.render(&scene, &options).expect("render");
    let prepared = renderer.prepare(&scene, &options).expect("prepare");
    let mut group = c.benchmark_group(format!("teapot_{side}x{side}"));
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("frame", |b| {
        b.iter(|| renderer.render(&scene, &options).expect("render"))
    });
    group.bench_function("prepare", |b| {
        b.iter(|| renderer.prepare(&scene, &options).expect("prepare"))
    });
    group.bench_function("draw_and_readback", |b| {
        b.iter(|| renderer.draw(&prepared).expect("draw"))
    });
    group.bench_function("png_encoding", |b| {
        b.iter(|| warm.image.to_png().expect("encode"))
    });
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench(&mut criterion);
    criterion.final_summary();
}
