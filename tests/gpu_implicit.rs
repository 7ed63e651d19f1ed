//! Implicit curves on the GPU against the f64 reference: the sign test on
//! random points, chain coding of random conics and ovals of Cassini, the
//! banded passes, and bad input. Disagreements are allowed only where the
//! f32 rounding bound of the expression ([`Expr::f32_error_bound`]) says
//! the sign of a value is not decided in f32.

mod common;

use common::{engine, engine_with};
use gputess::gpu::EngineOptions;
use gputess::implicit::{
    classify, contour, Bounds, Class, ContourOptions, Contours, Expr, Grid, ImplicitError,
    MAX_NESTING,
};
use gputess::Error;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

const U: f64 = f32::EPSILON as f64 * 0.5;

fn grid(min: [f64; 2], max: [f64; 2], resolution: u32) -> Grid {
    Grid::new(Bounds::new(min, max).unwrap(), resolution).unwrap()
}

/// Every vertex within 1e-3 of a cell of the curve, to first order
/// (|f| / |grad f| in f64).
fn assert_on_curve(f: &Expr, g: &Grid, c: &Contours, case: &str) {
    for p in c.polylines.iter().flat_map(|l| &l.points) {
        let (v, grad) = f.jet([p[0], p[1], 0.0]);
        assert!(
            v.abs() / grad[0].hypot(grad[1]) < 1e-3 * g.cell_size(),
            "{case}: {p:?}"
        );
    }
}

/// Random f32-exact points, so that both backends see the same inputs.
fn points(seed: u64, count: usize, half_width: f32) -> Vec<[f64; 2]> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            [
                f64::from(rng.random_range(-half_width..half_width)),
                f64::from(rng.random_range(-half_width..half_width)),
            ]
        })
        .collect()
}

#[test]
fn sign_test_matches_the_reference_wherever_f32_decides_the_sign() {
    let Some(engine) = engine() else { return };
    let expressions = [
        "x^2 + y^2 - 36",
        "(x^2 + y^2)^2 - 2 * (x^2 - y^2) + 1 - 0.9^4",
        "x^3 - 3 * x * y^2 - 2 / (1 + y^2)",
        "sqrt(x) - y",
        "ln(x^2 + y^2) - 1",
        "sin(x) * cos(y) - 0.2",
    ];
    for (k, text) in expressions.iter().enumerate() {
        let f = Expr::parse_2d(text).unwrap();
        let pts = points(k as u64, 100_000, 8.0);
        // eps = 0: the pure sign test (On only where f is exactly 0).
        let gpu = engine.classify(&f, &pts, 0.0).unwrap();
        let cpu = classify(&f, &pts, 0.0).unwrap();
        let mut undecided = 0;
        for ((p, g), c) in pts.iter().zip(&gpu).zip(&cpu) {
            if g == c {
                continue;
            }
            let q = [p[0], p[1], 0.0];
            let value = f.value(q);
            let bound = f.f32_error_bound(q, [0.0; 3]);
            // Only a value within rounding of zero may be classified
            // differently (a NaN fails the comparison).
            assert!(
                value.abs() <= bound,
                "{text} at {p:?}: GPU {g:?}, CPU {c:?}, f = {value:e}, f32 bound {bound:e}"
            );
            undecided += 1;
        }
        assert!(
            undecided < pts.len() / 1000,
            "{text}: {undecided} undecided"
        );
        // The undefined region is the same on both (sqrt of x < 0).
        if text.starts_with("sqrt") {
            let undefined = gpu.iter().filter(|c| **c == Class::Undefined).count();
            let expected = pts.iter().filter(|p| p[0] < 0.0).count();
            assert_eq!(undefined, expected);
        }
    }
}

/// Each expression builds its own kernels; an engine keeps at most
/// `max_pipelines` of them, dropping the least recently used, and a
/// dropped expression is built again with the same results.
#[test]
fn implicit_kernels_past_the_cap_are_dropped() {
    let Some(shared) = engine() else { return };
    let cap = 2;
    let capped = engine_with(shared, &EngineOptions::new().with_max_pipelines(cap));
    let pts = points(17, 2_000, 4.0);
    let circles: Vec<Expr> = (1..=5)
        .map(|r| Expr::parse_2d(&format!("x^2 + y^2 - {r}")).unwrap())
        .collect();
    let expected: Vec<Vec<Class>> = circles
        .iter()
        .map(|f| shared.classify(f, &pts, 1e-3).unwrap())
        .collect();
    for round in 0..2 {
        for (k, f) in circles.iter().enumerate() {
            assert_eq!(
                capped.classify(f, &pts, 1e-3).unwrap(),
                expected[k],
                "round {round}, circle {k}"
            );
            let kept = capped.implicit_pipelines_kept().unwrap();
            assert_eq!(
                kept,
                (round * circles.len() + k + 1).min(cap),
                "round {round}, circle {k}"
            );
        }
    }
}

#[test]
fn distance_band_of_the_sign_test_on_a_circle() {
    let Some(engine) = engine() else { return };
    let f = Expr::parse_2d("x^2 + y^2 - 36").unwrap();
    let pts = points(42, 200_000, 8.0);
    let eps = 0.01;
    let gpu = engine.classify(&f, &pts, eps).unwrap();
    let cpu = classify(&f, &pts, eps).unwrap();
    for ((p, g), c) in pts.iter().zip(&gpu).zip(&cpu) {
        if g != c {
            // |f| - eps |grad f| within the f32 errors of f (36 u-ish) and
            // of eps |grad f| (the norm of (2x, 2y): 4 u relative).
            let r2 = p[0] * p[0] + p[1] * p[1];
            let margin = (r2 - 36.0).abs() - eps * 2.0 * r2.sqrt();
            let bound = f.f32_error_bound([p[0], p[1], 0.0], [0.0; 3])
                + 4.0 * U * eps * 2.0 * r2.sqrt() * 2.0;
            assert!(
                margin.abs() <= bound,
                "{p:?}: GPU {g:?}, CPU {c:?}, margin {margin:e}"
            );
        }
    }
    assert!(gpu.iter().filter(|c| **c == Class::On).count() > 100);
}

/// Nodes (and saddle-cell centres) whose sign f32 may not decide: where
/// GPU and CPU may legitimately disagree on topology.
fn undecided_nodes(f: &Expr, g: &Grid) -> usize {
    let coordinate_error =
        |axis: usize| 3.0 * U * (g.bounds.min[axis].abs() + g.bounds.max[axis].abs());
    let ce = [coordinate_error(0), coordinate_error(1), 0.0];
    let mut count = 0;
    let [hx, hy] = g.spacing();
    for j in 0..=g.ny {
        for i in 0..=g.nx {
            let p = g.node(i, j);
            let q = [p[0], p[1], 0.0];
            if f.value(q).abs() <= f.f32_error_bound(q, ce) {
                count += 1;
            }
            if i < g.nx && j < g.ny {
                let c = [p[0] + 0.5 * hx, p[1] + 0.5 * hy, 0.0];
                if f.value(c).abs() <= f.f32_error_bound(c, ce) {
                    count += 1;
                }
            }
        }
    }
    count
}

/// Same polylines (count, closedness, vertex count) and vertices within
/// the f32 bound: the bisection bracket (2^-19 of a cell), f's rounding
/// over its slope along the edge, and the nodes' f32 rounding.
fn assert_same_curves(f: &Expr, g: &Grid, gpu: &Contours, cpu: &Contours, case: &str) {
    assert_eq!(gpu.polylines.len(), cpu.polylines.len(), "{case}");
    assert_eq!(gpu.crossing_cells, cpu.crossing_cells, "{case}");
    assert_eq!(gpu.skipped_cells, cpu.skipped_cells, "{case}");
    let ce = 3.0
        * U
        * (g.bounds.min[0].abs().max(g.bounds.min[1].abs())
            + g.bounds.max[0].abs().max(g.bounds.max[1].abs()));
    for (a, b) in gpu.polylines.iter().zip(&cpu.polylines) {
        assert_eq!(a.closed, b.closed, "{case}");
        assert_eq!(a.points.len(), b.points.len(), "{case}");
        for (p, q) in a.points.iter().zip(&b.points) {
            let at = [q[0], q[1], 0.0];
            let (_, grad) = f.jet(at);
            let slope = grad[0].abs().min(grad[1].abs()).max(1e-300);
            // The edge is horizontal or vertical: the slope along it is
            // one of the partials; take the smaller, which bounds both.
            let rounding = f.f32_error_bound(at, [ce, ce, 0.0]);
            let bound = g.cell_size() * 2f64.powi(-19) + 2.0 * rounding / slope + 2.0 * ce;
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            assert!(
                d <= bound.min(g.cell_size()),
                "{case}: {p:?} vs {q:?}: {d:e} > {bound:e}"
            );
        }
    }
}

#[test]
fn circle_at_resolution_512_on_the_gpu() {
    let Some(engine) = engine() else { return };
    let f = Expr::parse_2d("x^2 + y^2 - 36").unwrap();
    let g = grid([-8.0, -8.0], [8.0, 8.0], 512);
    let gpu = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
    assert_eq!(gpu.polylines.len(), 1);
    assert!(gpu.polylines[0].closed);
    let length = gpu.polylines[0].length();
    assert!((length / (12.0 * PI) - 1.0).abs() < 1e-3, "{length}");
    assert_on_curve(&f, &g, &gpu, "circle");
    let cpu = contour(&f, &g, &ContourOptions::default()).unwrap();
    // The only nodes whose sign f32 might not decide are the four where
    // f = 0 exactly ((+-6, 0), (0, +-6)), which f32 computes exactly.
    assert_eq!(undecided_nodes(&f, &g), 4);
    assert_same_curves(&f, &g, &gpu, &cpu, "circle");
}

#[test]
fn random_conics_and_ovals_give_the_reference_topology() {
    let Some(engine) = engine() else { return };
    let mut rng = StdRng::seed_from_u64(2026);
    let (mut compared, mut skipped) = (0, 0);
    for case in 0..40 {
        let text = if case % 2 == 0 {
            // A rotated ellipse with a random centre.
            let (a, b) = (rng.random_range(0.5..4.0), rng.random_range(0.5..4.0));
            let (cx, cy) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            let angle: f64 = rng.random_range(0.0..PI);
            let (c, s) = (angle.cos(), angle.sin());
            format!(
                "(({c} * (x - {cx}) + {s} * (y - {cy})) / {a})^2 + ((-{s} * (x - {cx}) + {c} * (y - {cy})) / {b})^2 - 1"
            )
        } else {
            let b: f64 = rng.random_range(0.7..1.3);
            let scale: f64 = rng.random_range(1.0..3.0);
            format!("((x / {scale})^2 + (y / {scale})^2)^2 - 2 * ((x / {scale})^2 - (y / {scale})^2) + 1 - {b}^4")
        };
        let f = Expr::parse_2d(&text).unwrap();
        let lo = [rng.random_range(-9.0..-5.0), rng.random_range(-9.0..-5.0)];
        let hi = [rng.random_range(5.0..9.0), rng.random_range(5.0..9.0)];
        let g = grid(lo, hi, rng.random_range(16..300));
        if undecided_nodes(&f, &g) > 0 {
            skipped += 1;
            continue;
        }
        let gpu = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
        let cpu = contour(&f, &g, &ContourOptions::default()).unwrap();
        assert_same_curves(&f, &g, &gpu, &cpu, &text);
        compared += 1;
    }
    assert!(compared >= 30, "compared {compared}, skipped {skipped}");
}

#[test]
fn bands_and_narrow_dispatches_give_identical_curves() {
    let Some(engine) = engine() else { return };
    let small = engine_with(
        engine,
        &EngineOptions::new()
            .with_max_chunk_bytes(Some(4096))
            .with_max_workgroups_per_dimension(Some(3)),
    );
    let f = Expr::parse_2d("sin(3 * x) * sin(3 * y) - 0.1 + sqrt(x + 6) * 0").unwrap();
    let g = grid([-7.0, -5.0], [7.0, 5.0], 300);
    let whole = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
    let banded = small.contour(&f, &g, &ContourOptions::default()).unwrap();
    assert_eq!(whole, banded);
    // Undefined for x < -6: skipped cells counted alike.
    assert!(whole.skipped_cells > 0);
    let pts = points(5, 10_001, 7.0);
    assert_eq!(
        engine.classify(&f, &pts, 0.01).unwrap(),
        small.classify(&f, &pts, 0.01).unwrap()
    );
}

#[test]
fn the_largest_accepted_expressions_compile_for_the_device() {
    let Some(engine) = engine() else { return };
    // Nested to the parser's limit, and as many nodes as it accepts.
    let deep = format!(
        "{}x{} - 0.5",
        "sin(".repeat(MAX_NESTING / 2 - 1),
        ")".repeat(MAX_NESTING / 2 - 1)
    );
    let wide = format!("{} - 3", vec!["x * y"; 1000].join(" + "));
    for text in [deep, wide] {
        let f = Expr::parse_2d(&text).unwrap();
        let pts = points(1, 1000, 2.0);
        let gpu = engine.classify(&f, &pts, 0.0).unwrap();
        let cpu = classify(&f, &pts, 0.0).unwrap();
        let agree = gpu.iter().zip(&cpu).filter(|(a, b)| a == b).count();
        assert!(agree > 990, "{agree}");
    }
}

#[test]
fn bad_input_gets_typed_errors_on_the_gpu() {
    let Some(engine) = engine() else { return };
    let f = Expr::parse_2d("x^2 + y^2 - 1").unwrap();
    let options = ContourOptions::default();
    // Bounds f32 cannot hold, and cells below f32's resolution there.
    let huge = grid([-1e39, -1.0], [1e39, 1.0], 16);
    assert!(matches!(
        engine.contour(&f, &huge, &options),
        Err(Error::Implicit(ImplicitError::OutOfGpuRange { .. }))
    ));
    let narrow = grid([1e6, 0.0], [1e6 + 1e-3, 1.0], 64);
    assert!(matches!(
        engine.contour(&f, &narrow, &options),
        Err(Error::Implicit(ImplicitError::OutOfGpuRange { .. }))
    ));
    // Constants f32 cannot hold.
    let big = Expr::parse_2d("x - 1e39").unwrap();
    let g = grid([-1.0, -1.0], [1.0, 1.0], 16);
    assert!(matches!(
        engine.contour(&big, &g, &options),
        Err(Error::Implicit(ImplicitError::NumberOutOfGpuRange { .. }))
    ));
    // A function of x, y, z.
    let space = Expr::parse("x + z").unwrap();
    assert!(matches!(
        engine.contour(&space, &g, &options),
        Err(Error::Implicit(ImplicitError::Dimension { .. }))
    ));
    // The crossing cap.
    let busy = Expr::parse_2d("sin(40 * x) * sin(40 * y)").unwrap();
    let capped = engine.contour(
        &busy,
        &grid([0.0, 0.0], [1.0, 1.0], 256),
        &ContourOptions { max_crossings: 100 },
    );
    assert!(
        matches!(
            capped,
            Err(Error::Implicit(ImplicitError::TooManyCrossings {
                cap: 100,
                ..
            }))
        ),
        "{capped:?}"
    );
    // Points: non-finite or outside f32.
    let e = engine
        .classify(&f, &[[0.0, 0.0], [0.0, f64::NAN]], 0.0)
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::Implicit(ImplicitError::NonFinitePoint {
                point: 1,
                axis: 1,
                ..
            })
        ),
        "{e}"
    );
    let e = engine.classify(&f, &[[1e300, 0.0]], 0.0).unwrap_err();
    assert!(e.to_string().contains("point 0"), "{e}");
    assert!(matches!(
        engine.classify(&f, &[[0.0, 0.0]], f64::NAN),
        Err(Error::Implicit(ImplicitError::InvalidParameter { .. }))
    ));
    // The engine is still usable.
    assert_eq!(
        engine.classify(&f, &[[0.0, 0.0]], 0.0).unwrap(),
        [Class::Inside]
    );
}

#[test]
fn poles_are_skipped_on_the_gpu_as_on_the_cpu() {
    let Some(engine) = engine() else { return };
    for (text, lo, hi) in [
        ("1 / (x^2 + y^2 - 1)", [-2.0, -2.0], [2.1, 2.0]),
        ("1 / x - y", [-1.0, -2.0], [1.1, 2.0]),
        ("tan(x) - y", [-5.0, -5.0], [5.0, 5.0]),
    ] {
        let f = Expr::parse_2d(text).unwrap();
        let g = grid(lo, hi, 63);
        let gpu = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
        let cpu = contour(&f, &g, &ContourOptions::default()).unwrap();
        assert_eq!(gpu.polylines.len(), cpu.polylines.len(), "{text}");
        assert!(gpu.skipped_cells > 0, "{text}");
        assert_on_curve(&f, &g, &gpu, text);
    }
    // Where the gradient is infinite (sqrt at 0), both call the point
    // undefined.
    let f = Expr::parse_2d("sqrt(x) + asin(y)").unwrap();
    let pts = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.5]];
    assert_eq!(
        engine.classify(&f, &pts, 0.1).unwrap(),
        classify(&f, &pts, 0.1).unwrap()
    );
}

/// A field with more crossing cells than the count pass lists (64 per
/// row and column of the band here): the write pass then visits every
/// cell, with the same result as the reference.
#[test]
fn busy_fields_overflow_the_crossing_list_and_still_match() {
    let Some(engine) = engine() else { return };
    let f = Expr::parse_2d("sin(20 * x) * sin(20 * y) - 0.3").unwrap();
    let g = grid([0.013, 0.017], [20.013, 20.017], 1024);
    let cpu = contour(&f, &g, &ContourOptions::default()).unwrap();
    assert!(cpu.crossing_cells > 64 * 2048, "{}", cpu.crossing_cells);
    let undecided = undecided_nodes(&f, &g);
    let gpu = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
    if undecided == 0 {
        assert_same_curves(&f, &g, &gpu, &cpu, "busy field");
    } else {
        // Only the cells at undecided nodes may differ.
        assert!(gpu.crossing_cells.abs_diff(cpu.crossing_cells) <= 4 * undecided as u64);
    }
}

/// Values that f32 cannot hold (an exponential that underflows) make
/// nodes undefined on the GPU, never a fake sign.
#[test]
fn f32_underflow_is_undefined_not_a_sign() {
    let Some(engine) = engine() else { return };
    let f = Expr::parse_2d("(x^2 + y^2 - 1) * exp(-200 * sin(4 * pi * x)^2)").unwrap();
    let g = grid([-2.0, -2.0], [2.0, 2.0], 64);
    let gpu = engine.contour(&f, &g, &ContourOptions::default()).unwrap();
    assert!(gpu.skipped_cells > 0);
    assert_on_curve(&f, &g, &gpu, "exp underflow");
    let tiny = Expr::parse_2d("1e-36 * x * y - 1e-37").unwrap();
    let gpu = engine
        .contour(&tiny, &g, &ContourOptions::default())
        .unwrap();
    assert_on_curve(&tiny, &g, &gpu, "product underflow");
}
