//! Flattening side by side with kurbo on the same random cubics (points
//! uniform in [0, 100]^2): segments, the true maximum deviation measured
//! by `flatten::max_deviation` (in units of the tolerance), and Wang's
//! uniform count. Run with `cargo run --release --example flatten_vs_kurbo`.

use gputess::curve::{flatten, BezierCurve};
use rand::{Rng, SeedableRng};

fn main() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    for tol in [0.1, 0.01] {
        let (mut ours, mut k, mut wang, mut worst) = (0usize, 0usize, 0u64, 0f64);
        for _ in 0..2000 {
            let p: Vec<[f64; 2]> = (0..4)
                .map(|_| [rng.random::<f64>() * 100.0, rng.random::<f64>() * 100.0])
                .collect();
            let c = BezierCurve::from_points(&p).unwrap();
            let line = flatten::flatten(c.view(), tol).unwrap();
            ours += line.len() - 1;
            worst = worst.max(flatten::max_deviation(c.view(), &line) / tol);
            wang += flatten::wang_segments(c.view(), tol);
            let cb = kurbo::CubicBez::new(
                (p[0][0], p[0][1]),
                (p[1][0], p[1][1]),
                (p[2][0], p[2][1]),
                (p[3][0], p[3][1]),
            );
            let mut path = kurbo::BezPath::new();
            path.move_to(cb.p0);
            path.curve_to(cb.p1, cb.p2, cb.p3);
            kurbo::flatten(path, tol, |el| {
                if let kurbo::PathEl::LineTo(_) = el {
                    k += 1
                }
            });
        }
        println!("tol {tol}: ours {ours} kurbo {k} wang {wang} ratio {:.3} wang/kurbo {:.3} worst {worst:.3}", ours as f64 / k as f64, wang as f64 / k as f64);
    }
}
