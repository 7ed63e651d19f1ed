//! The per-curve GPU jobs (arc length, arc-length parameters, flattening)
//! against the f64 reference, on whatever adapter the engine finds.

mod common;

use gputess::curve::{arclength, flatten, BezierCurve};
use gputess::gpu::{ARC_MAX_PIECES, ARC_MIN_SPEED_RATIO, ARC_PROBES, GL_PIECE_FACTOR};
use gputess::{cpu, CurveBatch, Error, Sampling};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const U: f64 = 1.0 / 16_777_216.0;

/// Random curves with f32-exact coordinates in [0, 100] (so both sides
/// see the same input): degrees 1 to 7, dimensions 2 and 3, a quarter
/// rational.
fn random_curves(seed: u64, count: usize) -> Vec<BezierCurve> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|k| {
            let degree = 1 + k % 7;
            let dim = 2 + (k / 7) % 2;
            let coords = (0..(degree + 1) * dim)
                .map(|_| f64::from((rng.random::<f64>() * 100.0) as f32))
                .collect();
            let c = BezierCurve::new(dim, coords).unwrap();
            if k % 4 == 3 {
                let w = (0..=degree)
                    .map(|_| f64::from((0.5 + rng.random::<f64>() * 1.5) as f32))
                    .collect();
                c.with_weights(w).unwrap()
            } else {
                c
            }
        })
        .collect()
}

/// The engine, unless it runs on OpenGL, where the curve jobs are refused
/// (`gpu_curve_jobs_are_refused_on_opengl`).
fn engine() -> Option<&'static gputess::gpu::Engine> {
    common::engine().filter(|e| e.adapter_info().backend != wgpu::Backend::Gl)
}

fn batch_of(curves: &[BezierCurve]) -> CurveBatch {
    let mut batch = CurveBatch::new();
    for c in curves {
        batch.push(c, Sampling::Uniform(2)).unwrap();
    }
    batch
}

fn polygon_length(c: &BezierCurve) -> f64 {
    (0..c.degree())
        .map(|i| {
            let (a, b) = (c.point(i), c.point(i + 1));
            a.iter()
                .zip(b)
                .map(|(x, y)| (y - x).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum()
}

#[test]
fn gpu_arc_lengths_follow_the_fixed_order_rule_to_f32_rounding() {
    let Some(engine) = engine() else { return };
    // Low degrees, and degrees 8 to 32 mixed in one batch (long loops in
    // one invocation once lost work on lavapipe at high degrees).
    let mut rng = StdRng::seed_from_u64(12);
    let mut curves = random_curves(1, 3000);
    for k in 0..150 {
        let degree = 8 + k % 25;
        let coords = (0..(degree + 1) * 2)
            .map(|_| f64::from((rng.random::<f64>() * 2.0 - 1.0) as f32))
            .collect();
        curves.push(BezierCurve::new(2, coords).unwrap());
    }
    let gpu = engine.arc_lengths(&batch_of(&curves)).unwrap();
    let mut worst: f64 = 0.0;
    for (k, c) in curves.iter().enumerate() {
        let (rule, pieces) = arclength::fixed_order_length(
            c.view(),
            GL_PIECE_FACTOR,
            ARC_PROBES,
            ARC_MIN_SPEED_RATIO,
            ARC_MAX_PIECES,
        );
        if pieces >= ARC_MAX_PIECES {
            // Saturated: the engine measures these by the reference (1e-9),
            // rounded once to f32.
            let reference = arclength::arc_length(c.view(), 1e-9).unwrap();
            let bound = 1e-9 * reference + U * reference;
            assert!(
                (f64::from(gpu[k]) - reference).abs() <= bound,
                "curve {k}: {} vs {reference}",
                gpu[k]
            );
            continue;
        }
        // Each speed is a de Casteljau sum of the hodograph: its error is
        // within gamma_{3n+4} of sum |D_i| B_i, whose integral is the
        // control polygon's length; the 8 m weighted terms add
        // gamma_{log2(8m)+2} of the total. Rational curves pay the
        // quotient rule: (1 + w_max / w_min) more (weights within 4x here).
        let n = c.degree() as f64;
        let sum_terms = (8.0 * f64::from(pieces)).log2() + 2.0;
        let rational = if c.is_rational() { 5.0 } else { 1.0 };
        let bound = ((3.0 * n + 4.0) * rational + sum_terms) * U * polygon_length(c) * 1.01;
        let error = (f64::from(gpu[k]) - rule).abs();
        worst = worst.max(error / bound);
        assert!(
            error <= bound,
            "curve {k}: gpu {} vs rule {rule} (bound {bound:e})",
            gpu[k]
        );
    }
    assert!(worst > 0.0, "f32 results cannot all be exact");
}

#[test]
fn the_fixed_order_rule_meets_its_goal_on_random_cubics() {
    // The goal: 2e-6 relative, here for 99.9% of 20,000 random cubics in
    // [0, 100]^2 (near-cusps, where the speed almost vanishes, make the
    // rest; the reference is adaptive at 1e-13).
    let mut rng = StdRng::seed_from_u64(3);
    let mut errors: Vec<f64> = (0..20_000)
        .map(|_| {
            let p: Vec<[f64; 2]> = (0..4)
                .map(|_| [rng.random::<f64>() * 100.0, rng.random::<f64>() * 100.0])
                .collect();
            let c = BezierCurve::from_points(&p).unwrap();
            let exact = arclength::arc_length(c.view(), 1e-13).unwrap();
            let (rule, _) = arclength::fixed_order_length(
                c.view(),
                GL_PIECE_FACTOR,
                ARC_PROBES,
                ARC_MIN_SPEED_RATIO,
                ARC_MAX_PIECES,
            );
            (rule - exact).abs() / exact
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    assert!(
        errors[19_980] <= 2e-6,
        "99.9th percentile {:e}",
        errors[19_980]
    );
}

#[test]
fn gpu_arc_lengths_of_closed_forms() {
    let Some(engine) = engine() else { return };
    let w = std::f64::consts::FRAC_1_SQRT_2;
    let mut batch = CurveBatch::new();
    batch
        .push_points(&[[1.0, 2.0], [4.0, 6.0]], None, Sampling::Uniform(2))
        .unwrap();
    batch
        .push_points(
            &[[8.0, 0.0], [8.0, 8.0], [0.0, 8.0]],
            Some(&[1.0, w, 1.0]),
            Sampling::Uniform(2),
        )
        .unwrap();
    batch
        .push_points(
            &[[0.0, 0.0], [0.5, 0.0], [1.0, 1.0]],
            None,
            Sampling::Uniform(2),
        )
        .unwrap();
    // A far-away copy: lengths do not depend on the position.
    batch
        .push_points(
            &[[1e6, 1e6], [1e6 + 0.5, 1e6], [1e6 + 1.0, 1e6 + 1.0]],
            None,
            Sampling::Uniform(2),
        )
        .unwrap();
    let parabola = 5f64.sqrt() / 2.0 + 2f64.asinh() / 4.0;
    let exact = [5.0, 4.0 * std::f64::consts::PI, parabola, parabola];
    let gpu = engine.arc_lengths(&batch).unwrap();
    for (k, (&g, &e)) in gpu.iter().zip(&exact).enumerate() {
        // f32 rounding of ~40 terms (see the test above) and the rule's
        // own error, which is below f32's floor for these smooth curves.
        assert!(
            (f64::from(g) - e).abs() <= 64.0 * U * e,
            "curve {k}: {g} vs {e}"
        );
    }
}

#[test]
fn gpu_arc_length_params_are_equally_spaced() {
    let Some(engine) = engine() else { return };
    let curves = random_curves(4, 200);
    let batch = batch_of(&curves);
    let samples = |i: usize| 2 + (i % 30) as u32;
    let params = engine.arc_length_params(&batch, samples).unwrap();
    for (i, c) in curves.iter().enumerate() {
        let table = arclength::ArcLengthTable::new(c.view(), 1e-12).unwrap();
        let total = table.length();
        let n = samples(i) as usize;
        assert_eq!(params[i].len(), n);
        assert_eq!((params[i][0], params[i][n - 1]), (0.0, 1.0), "curve {i}");
        for (j, &t) in params[i].iter().enumerate() {
            let want = total * j as f64 / (n - 1) as f64;
            let got = table.length_at(f64::from(t));
            // The goal for lengths (2e-6 relative, here 4x for the table's
            // f32 sum) plus t's own rounding: |C'| u per unit of t.
            let bound = 8e-6 * total + 4.0 * U * polygon_length(c);
            assert!(
                (got - want).abs() <= bound,
                "curve {i} sample {j}: s = {got} vs {want}"
            );
        }
    }
}

#[test]
fn gpu_flattening_stays_within_the_tolerance() {
    let Some(engine) = engine() else { return };
    let all = random_curves(2, 700);
    // At 0.005 (5e-5 of the extent) f32 cannot guarantee degree 7: the
    // engine refuses it (see the next test); degrees up to 3 are checked.
    for (tol, max_degree) in [(0.5, 7), (0.05, 7), (0.005, 3)] {
        let curves: Vec<BezierCurve> = all
            .iter()
            .filter(|c| c.degree() <= max_degree)
            .cloned()
            .collect();
        let batch = batch_of(&curves);
        let gpu = engine.flatten(&batch, tol, 1 << 24).unwrap();
        let reference = cpu::flatten(&batch, tol, 1 << 24).unwrap();
        for (i, c) in curves.iter().enumerate() {
            let points: Vec<f64> = gpu.curve_points(i).iter().map(|&x| f64::from(x)).collect();
            let params: Vec<f64> = gpu.curve_params(i).iter().map(|&x| f64::from(x)).collect();
            let d = c.dimension();
            let n = c.degree();
            assert_eq!(params[0], 0.0);
            assert_eq!(*params.last().unwrap(), 1.0);
            assert!(params.windows(2).all(|w| w[0] < w[1]), "curve {i}");
            for k in 0..d {
                assert_eq!(points[k], f64::from(c.point(0)[k] as f32));
                assert_eq!(
                    points[points.len() - d + k],
                    f64::from(c.point(n)[k] as f32)
                );
            }
            let deviation = flatten::max_deviation_of(c.view(), &points, &params);
            assert!(
                deviation <= tol,
                "curve {i} tol {tol}: deviation {deviation}"
            );
            // The same march in f32, against the tolerance less the f32
            // margin (up to half of it for degree 7 here): pieces are
            // shorter by up to sqrt(2), rarely longer.
            let (g, r) = (gpu.span(i).samples, reference.span(i).samples);
            assert!(
                g as f64 <= r as f64 * 1.45 + 4.0,
                "curve {i}: {g} vertices vs {r}"
            );
        }
        let (g, r) = (gpu.segments(), reference.segments());
        assert!(
            (g as f64) <= 1.2 * r as f64 && (g as f64) >= 0.98 * r as f64,
            "tol {tol}: {g} vs {r}"
        );
    }
}

#[test]
fn gpu_flattening_refuses_what_f32_cannot_hold() {
    let Some(engine) = engine() else { return };
    let mut batch = CurveBatch::new();
    batch
        .push_points(
            &[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]],
            None,
            Sampling::Uniform(2),
        )
        .unwrap();
    batch
        .push_points(
            &[[1e6, 0.0], [1e6 + 1.0, 1.0], [1e6 + 2.0, 0.0]],
            None,
            Sampling::Uniform(2),
        )
        .unwrap();
    // 1e-2 is below f32's spacing at 1e6 (0.0625).
    let e = engine.flatten(&batch, 1e-2, 1 << 20).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidOption { option: "tolerance", reason } if reason.starts_with("curve 1:")),
        "{e}"
    );
    let e = engine.flatten(&batch, 1e-9, 1 << 20).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidOption { option: "tolerance", reason } if reason.starts_with("curve 0:")),
        "{e}"
    );
    // A segment cap names the curve that crosses it, on both backends.
    let mut batch = CurveBatch::new();
    for _ in 0..3 {
        batch
            .push_points(
                &[[0.0, 0.0], [50.0, 100.0], [100.0, 0.0]],
                None,
                Sampling::Uniform(2),
            )
            .unwrap();
    }
    let one = cpu::flatten(&batch, 0.01, 1 << 20).unwrap().span(0).samples as u64 - 1;
    let one_gpu = engine
        .flatten(&batch, 0.01, 1 << 20)
        .unwrap()
        .span(0)
        .samples as u64
        - 1;
    for e in [
        engine.flatten(&batch, 0.01, 2 * one_gpu + 1).unwrap_err(),
        cpu::flatten(&batch, 0.01, 2 * one + 1).unwrap_err(),
    ] {
        assert!(matches!(e, Error::TooManySegments { curve: 2, .. }), "{e}");
    }
    for tol in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            engine.flatten(&batch, tol, 100),
            Err(Error::InvalidOption { .. })
        ));
    }
}

#[test]
fn gpu_frames_match_the_reference_within_derived_bounds() {
    let Some(engine) = engine() else { return };
    // Polynomial curves at f32-exact parameters (both sides see the same t).
    let mut rng = StdRng::seed_from_u64(8);
    let curves: Vec<BezierCurve> = random_curves(5, 600)
        .into_iter()
        .filter(|c| !c.is_rational() && c.degree() >= 2)
        .collect();
    let params: Vec<f64> = (0..33)
        .map(|_| f64::from(rng.random::<f32>()))
        .chain([0.0, 1.0])
        .collect();
    let mut batch = CurveBatch::new();
    for c in &curves {
        batch.push(c, Sampling::Params(&params)).unwrap();
    }
    let gpu = engine.differential(&batch).unwrap();
    let reference = cpu::differential(&batch).unwrap();
    let mut worst: f64 = 0.0;
    for (i, c) in curves.iter().enumerate() {
        let n = c.degree() as f64;
        let d = c.dimension();
        // Extent about the first point (the kernel's origin).
        let extent = (0..=c.degree())
            .map(|k| {
                (0..d)
                    .map(|a| (c.point(k)[a] - c.point(0)[a]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let gamma = |k: f64| k * U / (1.0 - k * U);
        // NUMERICS.md: |ΔC'| <= 2 n gamma_{3n+1} max|P|, and the second
        // differences n (n-1) (b2 - 2 b1 + b0) carry 4 such errors.
        let e1 = 2.0 * n * gamma(3.0 * n + 1.0) * extent;
        let e2 = 4.0 * n * (n - 1.0) * gamma(3.0 * n + 2.0) * extent;
        for (j, &t) in params.iter().enumerate() {
            let jet = c.view().jet(t);
            let speed = jet.first.iter().map(|x| x * x).sum::<f64>().sqrt();
            let accel = jet.second.iter().map(|x| x * x).sum::<f64>().sqrt();
            if speed < 1e3 * e1 {
                continue; // ill-conditioned: the tangent turns within rounding
            }
            let kappa = reference.curve_curvatures(i)[j];
            let tangent_bound = 2.0 * e1 / speed + 8.0 * U;
            let kappa_bound = 1.05
                * ((e1 * accel + speed * e2) / speed.powi(3) + 3.0 * kappa.abs() * e1 / speed)
                + 16.0 * U * kappa.abs()
                // The f32 cross product rounds to about 2u |C'| |C''| (times
                // two for the scaling and the norm).
                + 4.0 * U * accel / (speed * speed);
            let (gt, rt) = (
                &gpu.curve_tangents(i)[j * d..(j + 1) * d],
                &reference.curve_tangents(i)[j * d..(j + 1) * d],
            );
            let dt = gt
                .iter()
                .zip(rt)
                .map(|(g, r)| (f64::from(*g) - r).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                dt <= tangent_bound,
                "curve {i} sample {j}: tangent off by {dt:e} (bound {tangent_bound:e})"
            );
            let dk = (f64::from(gpu.curve_curvatures(i)[j]) - kappa).abs();
            worst = worst.max(dk / kappa_bound);
            assert!(
                dk <= kappa_bound,
                "curve {i} sample {j}: κ {} vs {kappa} (bound {kappa_bound:e})",
                gpu.curve_curvatures(i)[j]
            );
        }
    }
    assert!(worst > 0.0);
    // A rational circle: κ = 1/r everywhere, the left normal towards the centre.
    let w = std::f64::consts::FRAC_1_SQRT_2;
    let mut batch = CurveBatch::new();
    batch
        .push_points(
            &[[5.0, 0.0], [5.0, 5.0], [0.0, 5.0]],
            Some(&[1.0, w, 1.0]),
            Sampling::Uniform(9),
        )
        .unwrap();
    let gpu = engine.differential(&batch).unwrap();
    for &k in gpu.curve_curvatures(0) {
        assert!((f64::from(k) - 0.2).abs() < 64.0 * U * 0.2, "{k}");
    }
    // Out and back along one line in 3D: C'' is parallel to C', so the
    // principal normal is zero (as the reference's), not rounding noise.
    let mut batch = CurveBatch::new();
    for middle in [[1.0, 1.0, 1.0], [1.0, 2.0, 3.0], [0.3, -7.0, 1e-3]] {
        batch
            .push_points(&[[0.0; 3], middle, [0.0; 3]], None, Sampling::Uniform(11))
            .unwrap();
    }
    let gpu = engine.differential(&batch).unwrap();
    assert_eq!(gpu.len(), 3);
    for i in 0..3 {
        assert!(
            gpu.curve_normals(i).iter().all(|&c| c == 0.0),
            "curve {i}: {:?}",
            gpu.curve_normals(i)
        );
        // Zero but at t = 1/2, where the curve turns back: a cusp.
        let curvatures = gpu.curve_curvatures(i);
        assert!(
            curvatures.iter().enumerate().all(|(j, &k)| if j == 5 {
                k.is_infinite()
            } else {
                k == 0.0
            }),
            "curve {i}: {curvatures:?}"
        );
    }
}

#[test]
fn gpu_curve_jobs_are_refused_on_opengl() {
    let Some(engine) = common::engine() else {
        return;
    };
    if engine.adapter_info().backend != wgpu::Backend::Gl {
        return;
    }
    let batch = batch_of(&random_curves(1, 3));
    for e in [
        engine.arc_lengths(&batch).unwrap_err(),
        engine.flatten(&batch, 0.1, 100).unwrap_err(),
        engine.differential(&batch).unwrap_err(),
        engine.arc_length_params(&batch, |_| 3).unwrap_err(),
    ] {
        assert!(e.to_string().contains("OpenGL"), "{e}");
    }
}

#[test]
fn gpu_circles_stay_on_their_circle_within_the_rational_bound() {
    let Some(engine) = engine() else { return };
    use gputess::curve::conic;
    let mut rng = StdRng::seed_from_u64(21);
    let mut batch = CurveBatch::new();
    let mut circles = Vec::new();
    for k in 0..60 {
        let center = [
            rng.random::<f64>() * 20.0 - 10.0,
            rng.random::<f64>() * 20.0 - 10.0,
        ];
        let radius = 0.1 + rng.random::<f64>() * 10.0;
        let pieces = if k % 2 == 0 {
            conic::circle(center, radius).unwrap()
        } else {
            vec![conic::circle_quintic(center, radius).unwrap()]
        };
        for p in pieces {
            // The GPU sees f32 control points and weights: measure against
            // the circle those define, i.e. compare with the f64 reference
            // on the same rounded data.
            let coords: Vec<f64> = p.coords().iter().map(|&x| f64::from(x as f32)).collect();
            let weights: Vec<f64> = p
                .weights()
                .unwrap()
                .iter()
                .map(|&w| f64::from(w as f32))
                .collect();
            let q = BezierCurve::new(2, coords)
                .unwrap()
                .with_weights(weights)
                .unwrap();
            batch.push(&q, Sampling::Uniform(33)).unwrap();
            circles.push(q);
        }
    }
    let gpu = engine
        .evaluate(&batch, &gputess::EvalOptions::new())
        .unwrap();
    let reference = cpu::evaluate(&batch, &gputess::EvalOptions::new()).unwrap();
    for (i, q) in circles.iter().enumerate() {
        let n = q.degree() as f64;
        let w = q.weights().unwrap();
        let ratio =
            w.iter().copied().fold(0.0, f64::max) / w.iter().copied().fold(f64::INFINITY, f64::min);
        let magnitude = q.coords().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // NUMERICS.md: (gamma_{3n} + u)(1 + w_max / w_min) max|P| + u max|P|,
        // componentwise (t = j / 32 is exact in f32).
        let gamma = 3.0 * n * U / (1.0 - 3.0 * n * U);
        let bound = ((gamma + U) * (1.0 + ratio) + U) * magnitude * 1.01;
        for (g, r) in gpu
            .curve_positions(i)
            .iter()
            .zip(reference.curve_positions(i))
        {
            assert!(
                (f64::from(*g) - r).abs() <= bound,
                "piece {i}: {g} vs {r} (bound {bound:e})"
            );
        }
    }
}
