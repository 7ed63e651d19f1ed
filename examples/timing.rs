use gputess::{gpu::Engine, CurveBatch, EvalOptions, Method, Sampling};
use std::time::Instant;
fn main() {
    let engine = Engine::new().unwrap();
    let mut batch = CurveBatch::new();
    for k in 0..100_000 {
        let s = (k % 100) as f64 / 100.0;
        batch
            .push_points(
                &[[s, 0.0], [1.0, s], [0.5, 2.0], [s, s]],
                None,
                Sampling::Uniform(64),
            )
            .unwrap();
    }
    let pts = batch.total_points();
    for m in [Method::DeCasteljau, Method::Bernstein] {
        let o = EvalOptions::new().with_method(m);
        let t = Instant::now();
        let dev = engine.upload(&batch, &o).unwrap();
        println!("upload {:?}", t.elapsed());
        dev.compute().unwrap();
        for _ in 0..3 {
            let t = Instant::now();
            dev.compute().unwrap();
            println!("{m:?} compute {:?}", t.elapsed());
        }
        let t = Instant::now();
        dev.read_back().unwrap();
        println!("read_back {:?}", t.elapsed());
        let t = Instant::now();
        engine.evaluate(&batch, &o).unwrap();
        println!("evaluate {:?}", t.elapsed());
    }
    let f = engine.store_floor(pts, 2).unwrap();
    f.compute().unwrap();
    for _ in 0..3 {
        let t = Instant::now();
        f.compute().unwrap();
        println!("floor {:?}", t.elapsed());
    }
}
