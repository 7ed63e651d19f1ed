//! The GPU's f64 kernels (`Engine::evaluate_f64`) against the f64
//! reference, on adapters with SHADER_F64 (lavapipe in CI).

mod common;

use common::{
    at_f64_kernel_parameters, engine, engine_with, extreme_batch, kernel_t_f64, random_batch,
};
use gputess::backend::{Backend, Evaluator, Output, OutputInto, Precision};
use gputess::gpu::accuracy::{error_bounds_f64_kernels, error_bounds_in};
use gputess::gpu::{Engine, EngineOptions, GPU_MAX_DEGREE};
use gputess::{cpu, CurveBatch, CurveError, Error, EvalOptions, Evaluated, Method, Sampling};

/// The engine, when its device runs the f64 kernels; `None` (and a note)
/// elsewhere, e.g. on GL's llvmpipe, which has no SHADER_F64.
fn f64_engine() -> Option<&'static Engine> {
    let engine = engine()?;
    let info = engine.adapter_info();
    // Lavapipe (CI's adapter) has SHADER_F64: there these tests must run.
    let lavapipe = info.backend == wgpu::Backend::Vulkan && info.name.contains("llvmpipe");
    assert!(
        engine.has_f64() || !lavapipe,
        "lavapipe offers SHADER_F64, but the engine did not take it"
    );
    if engine.has_f64() {
        Some(engine)
    } else {
        eprintln!(
            "{} has no SHADER_F64: f64 kernels not tested",
            engine.describe()
        );
        None
    }
}

fn with_derivatives(method: Method) -> EvalOptions {
    EvalOptions::new()
        .with_method(method)
        .with_derivatives(true)
}

/// Largest `|gpu - reference| / bound` over every component of every
/// sample, positions and derivatives; fails on the first over its bound.
/// The bound is the f64 kernels' (`error_bounds_f64_kernels`) plus the
/// reference's own (`cpu::evaluate` in f64, whose roundings follow the
/// same count: `error_bounds_in::<f64>`), at the kernels' parameters.
fn check_f64<S: Copy + Into<f64>>(
    batch: &CurveBatch,
    got: &Evaluated<S>,
    method: Method,
) -> (f64, f64) {
    let reference =
        cpu::evaluate(&at_f64_kernel_parameters(batch), &with_derivatives(method)).expect("ref");
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let d = curve.dimension();
        for j in 0..batch.samples(i) {
            let t = kernel_t_f64(batch, i, j);
            let kernel = error_bounds_f64_kernels(&curve, t);
            let own = error_bounds_in::<f64>(&curve, t);
            for c in 0..d {
                let k = j * d + c;
                let lanes = [
                    (
                        got.curve_positions(i)[k].into(),
                        reference.curve_positions(i)[k],
                        kernel.position[c] + own.position[c],
                        "position",
                    ),
                    (
                        got.curve_derivatives(i).expect("derivatives")[k].into(),
                        reference.curve_derivatives(i).expect("derivatives")[k],
                        kernel.derivative[c] + own.derivative[c],
                        "derivative",
                    ),
                ];
                for (which, (value, exact, bound, name)) in lanes.into_iter().enumerate() {
                    let err = (value - exact).abs();
                    assert!(
                        err <= bound,
                        "{method:?}: curve {i} (degree {}, dim {d}, rational {}) t={t} axis {c} \
                         {name}: {value:e} vs {exact:e}, error {err:e} > bound {bound:e}",
                        curve.degree(),
                        curve.is_rational(),
                    );
                    let ratio = if bound > 0.0 { err / bound } else { 0.0 };
                    if which == 0 {
                        worst.0 = worst.0.max(ratio);
                    } else {
                        worst.1 = worst.1.max(ratio);
                    }
                }
            }
        }
    }
    worst
}

#[test]
fn random_and_extreme_batches_meet_the_f64_bounds() {
    let Some(engine) = f64_engine() else { return };
    // Degrees 0..=32, dimensions 1..=4, half rational, half at explicit
    // parameters; then magnitudes from 2^-149 to 2^120 and weight ratios
    // up to 2^40.
    for (label, batch) in [
        ("random", random_batch(0xf64, 6_000, GPU_MAX_DEGREE, 9)),
        ("extremes", extreme_batch(0xf64e, 6_000, GPU_MAX_DEGREE, 7)),
        ("long", random_batch(0xf641, 200, GPU_MAX_DEGREE, 150)),
    ] {
        for method in [Method::DeCasteljau, Method::Bernstein] {
            let got = engine
                .evaluate_f64(&batch, &with_derivatives(method))
                .expect("f64 evaluation");
            let (worst, worst_d) = check_f64(&batch, &got, method);
            eprintln!(
                "{label}, {method:?} in f64 on {}: {} curves, {} points; worst error/bound: \
                 positions {worst:.3}, derivatives {worst_d:.3}",
                engine.describe(),
                batch.len(),
                batch.total_points()
            );
        }
    }
}

/// Batches of one shape run pipelines specialised to it (the wide tier's
/// registers above degree 15; vec4 stores up to degree 3, 37 samples
/// putting most curves' first point inside a vec4):
/// within the bounds, as the generic ones.
#[test]
fn kernels_specialised_to_one_shape_meet_the_f64_bounds() {
    use rand::{rngs::StdRng, Rng, SeedableRng};
    let Some(engine) = f64_engine() else { return };
    let mut rng = StdRng::seed_from_u64(0x5be);
    for (degree, dimension, rational) in [
        (3, 2, false),
        (2, 4, true),
        (10, 3, true),
        (20, 2, false),
        (32, 1, true),
    ] {
        let mut batch = CurveBatch::new();
        for _ in 0..200 {
            let coords: Vec<f64> = (0..(degree + 1) * dimension)
                .map(|_| rng.random_range(-10.0..10.0))
                .collect();
            let weights: Vec<f64> = (0..=degree).map(|_| rng.random_range(0.2..5.0)).collect();
            batch
                .push_flat(
                    dimension,
                    &coords,
                    rational.then_some(&weights[..]),
                    Sampling::Uniform(37),
                )
                .unwrap();
        }
        for method in [Method::DeCasteljau, Method::Bernstein] {
            let built = engine.pipelines_built().unwrap();
            let specialised = with_derivatives(method).with_specialise_from_work(0);
            let got = engine.evaluate_f64(&batch, &specialised).unwrap();
            assert!(
                engine.pipelines_built().unwrap() > built,
                "degree {degree}: no specialised pipeline was built"
            );
            let worst = check_f64(&batch, &got, method);
            let generic = with_derivatives(method).with_specialised_kernels(false);
            let worst_generic = check_f64(
                &batch,
                &engine.evaluate_f64(&batch, &generic).unwrap(),
                method,
            );
            eprintln!(
                "degree {degree}, {method:?}: specialised {worst:?}, generic {worst_generic:?}"
            );
        }
    }
}

/// Coordinates of any magnitude f64 holds (the f32 kernels refuse those
/// past f32): curves whose largest coordinate is anywhere from 2^-1070 to
/// 2^1000, other coordinates spread 40 orders of magnitude below it,
/// polynomial and rational, within the f64 bounds.
#[test]
fn any_finite_magnitude_meets_the_f64_bounds() {
    use rand::{rngs::StdRng, Rng, SeedableRng};
    let Some(engine) = f64_engine() else { return };
    let mut rng = StdRng::seed_from_u64(0xb16);
    let mut batch = CurveBatch::new();
    for _ in 0..3_000 {
        let degree = rng.random_range(0..=GPU_MAX_DEGREE);
        let dimension = rng.random_range(1..=4);
        let top = rng.random_range(-1070..=1000);
        let coords: Vec<f64> = (0..(degree + 1) * dimension)
            .map(|_| {
                let below = rng.random_range(0..=133);
                let sign = if rng.random_bool(0.5) { -1.0 } else { 1.0 };
                sign * rng.random_range(1.0..2.0) * 2f64.powi((top - below).max(-1074))
            })
            .collect();
        let weights: Vec<f64> = (0..=degree)
            .map(|_| 2f64.powi(rng.random_range(-5..=5)))
            .collect();
        let rational = rng.random_bool(0.5);
        batch
            .push_flat(
                dimension,
                &coords,
                rational.then_some(&weights[..]),
                Sampling::Uniform(rng.random_range(1..=9)),
            )
            .unwrap();
    }
    for method in [Method::DeCasteljau, Method::Bernstein] {
        let got = engine
            .evaluate_f64(&batch, &with_derivatives(method))
            .expect("f64 evaluation");
        let worst = check_f64(&batch, &got, method);
        eprintln!("any magnitude, {method:?}: worst error/bound {worst:?}");
    }
    // The same curves are past what the f32 kernels take.
    assert!(matches!(
        engine.evaluate(&batch, &EvalOptions::new()),
        Err(Error::InvalidCurve { .. })
    ));
}

/// A result past f64 is a typed error naming the curve and sample, as on
/// the CPU, not an infinity.
#[test]
fn results_past_f64_are_refused_by_curve_and_sample() {
    let Some(engine) = f64_engine() else { return };
    let mut batch = random_batch(0x0f, 3, 4, 3);
    batch
        .push_flat(1, &[1e308, -1e308], None, Sampling::Uniform(3))
        .unwrap();
    let options = EvalOptions::new().with_derivatives(true);
    for got in [
        engine.evaluate_f64(&batch, &options).map(drop),
        cpu::evaluate(&batch, &options).map(drop),
    ] {
        match got {
            Err(Error::InvalidCurve {
                curve: 3,
                problem: CurveError::ResultOverflow { sample: 0, .. },
            }) => {}
            other => panic!("a derivative of -4e308: {other:?}"),
        }
    }
    // Positions alone are in range and exact at the ends.
    let positions = engine.evaluate_f64(&batch, &EvalOptions::new()).unwrap();
    assert_eq!(positions.curve_positions(3), &[1e308, 0.0, -1e308]);
}

/// The f32 kernels' results miss the f64 bound: the check can tell an f64
/// evaluation from one that is only f32-accurate.
#[test]
fn the_f64_check_rejects_f32_kernel_results() {
    let Some(engine) = f64_engine() else { return };
    let batch = random_batch(0xf32, 200, 7, 64);
    let options = with_derivatives(Method::DeCasteljau);
    let f32_result = engine.evaluate(&batch, &options).expect("f32 evaluation");
    let failed = std::panic::catch_unwind(|| check_f64(&batch, &f32_result, Method::DeCasteljau));
    assert!(failed.is_err(), "f32 results passed the f64 bounds");
}

/// A polynomial curve's ends are its end points, exactly.
#[test]
fn endpoints_are_exact_in_f64() {
    let Some(engine) = f64_engine() else { return };
    let batch = random_batch(0xe4d, 500, GPU_MAX_DEGREE, 9);
    for method in [Method::DeCasteljau, Method::Bernstein] {
        let got = engine
            .evaluate_f64(&batch, &EvalOptions::new().with_method(method))
            .unwrap();
        for i in 0..batch.len() {
            let curve = batch.curve(i);
            if curve.is_rational() || batch.explicit_params(i).is_some() {
                continue;
            }
            let (d, n) = (curve.dimension(), batch.samples(i));
            let positions = got.curve_positions(i);
            assert_eq!(&positions[..d], curve.point(0), "{method:?} curve {i} at 0");
            if n > 1 {
                let last = curve.point(curve.degree());
                assert_eq!(&positions[(n - 1) * d..], last, "{method:?} curve {i} at 1");
            }
        }
    }
}

/// Small chunks split curves across chunks (each with its step), 2D
/// dispatches, staging copies and the caller's arrays all give the bits of
/// one plain call.
#[test]
fn chunking_and_caller_arrays_give_identical_f64_results() {
    let Some(engine) = f64_engine() else { return };
    let batch = random_batch(0xc4, 600, 12, 300);
    let options = with_derivatives(Method::DeCasteljau);
    let whole = engine.evaluate_f64(&batch, &options).unwrap();
    for other in [
        EngineOptions::new()
            .with_max_chunk_bytes(Some(4096))
            .with_max_workgroups_per_dimension(Some(3)),
        EngineOptions::new().with_zero_copy_readback(false),
    ] {
        let other = engine_with(engine, &other);
        assert_eq!(other.evaluate_f64(&batch, &options).unwrap(), whole);
        let total = batch.total_scalars();
        let (mut positions, mut derivatives) = (vec![f64::NAN; total], vec![f64::NAN; total]);
        other
            .evaluate_into_f64(
                &batch,
                &EvalOptions::new(),
                &mut positions,
                Some(&mut derivatives),
            )
            .unwrap();
        assert_eq!(positions, whole.positions());
        assert_eq!(Some(&derivatives[..]), whole.derivatives());
    }
}

#[test]
fn what_the_f64_kernels_cannot_do_is_refused() {
    let Some(engine) = f64_engine() else { return };
    let batch = random_batch(3, 4, 5, 3);
    match engine.evaluate_f64(
        &batch,
        &EvalOptions::new().with_method(Method::CompensatedDeCasteljau),
    ) {
        Err(Error::InvalidOption { option, reason }) => {
            assert_eq!(option, "--method");
            assert!(reason.contains("--backend cpu"), "{reason}");
        }
        other => panic!("compensated f64 on the GPU: {other:?}"),
    }
    let mut too_high = batch.clone();
    too_high
        .push_flat(1, &[1.0; GPU_MAX_DEGREE + 2], None, Sampling::Uniform(4))
        .unwrap();
    match engine.evaluate_f64(&too_high, &EvalOptions::new()) {
        Err(Error::InvalidCurve {
            curve: 4,
            problem: CurveError::DegreeTooHigh { degree: 33, .. },
        }) => {}
        other => panic!("degree 33 in f64: {other:?}"),
    }
    let mut positions = vec![0.0; batch.total_scalars() + 1];
    assert!(matches!(
        engine.evaluate_into_f64(&batch, &EvalOptions::new(), &mut positions, None),
        Err(Error::InvalidOption { .. })
    ));
    // Without SHADER_F64 (here: not requested), a typed refusal.
    let without = engine_with(engine, &EngineOptions::new().with_shader_f64(false));
    assert!(!without.has_f64());
    match without.evaluate_f64(&batch, &EvalOptions::new()) {
        Err(Error::F64Unavailable { adapter }) => assert_eq!(adapter, engine.describe()),
        other => panic!("f64 without SHADER_F64: {other:?}"),
    }
}

/// `Evaluator` on the GPU in f64: new results and caller's arrays alike
/// come from the f64 kernels; without SHADER_F64 it is refused up front.
#[test]
fn the_gpu_evaluator_computes_f64_where_the_device_can() {
    let Some(engine) = f64_engine() else { return };
    let batch = random_batch(0xe7a1, 300, 10, 20);
    let options = EvalOptions::new().with_derivatives(true);
    let expected = engine.evaluate_f64(&batch, &options).unwrap();
    let evaluator = Evaluator::new(Backend::Gpu, Some(Precision::F64)).expect("GPU f64");
    assert_eq!(evaluator.precision(), Precision::F64);
    match evaluator.evaluate(&batch, &options).unwrap() {
        Output::F64(out) => assert_eq!(out, expected),
        Output::F32(_) => panic!("f64 was asked for"),
    }
    let total = batch.total_scalars();
    let (mut positions, mut derivatives) = (vec![0.0; total], vec![0.0; total]);
    let out = OutputInto::F64 {
        positions: &mut positions,
        derivatives: Some(&mut derivatives),
    };
    evaluator.evaluate_into(&batch, &options, out).unwrap();
    assert_eq!(positions, expected.positions());
    let without = EngineOptions::new().with_shader_f64(false);
    match Evaluator::with_engine_options(Backend::Gpu, Some(Precision::F64), &without) {
        Err(Error::F64Unavailable { .. }) => {}
        other => panic!("GPU f64 without SHADER_F64: {other:?}"),
    }
}
