//! The fast CPU backend against the f64 reference: the f32 path within the
//! kernels' bounds, the f64 path within its own f64 bounds (plus the
//! reference's, which is of the same form), on seeded random and extreme
//! batches of every degree up to 64, every dimension, rational or not,
//! uniform or explicit parameters.

mod common;

use common::{at_f32_parameters, extreme_batch, ill_conditioned_batch, random_batch};
use gputess::cpu::{self, fast};
use gputess::curve::MAX_DEGREE;
use gputess::gpu::accuracy::{compensated_bounds, error_bounds, error_bounds_in};
use gputess::{CurveBatch, CurveError, Error, EvalOptions, Evaluated, Method, Sampling};

/// Largest |fast - reference| / bound over every component, positions and
/// derivatives separately; fails on the first component over its bound.
/// `bound(i, t)` gives the componentwise bounds of curve `i` at `t`.
fn check<S: fast::FastScalar + Into<f64>>(
    batch: &CurveBatch,
    got: &Evaluated<S>,
    bound: impl Fn(usize, f64) -> (Vec<f64>, Vec<f64>),
) -> (f64, f64) {
    let options = EvalOptions::new().with_derivatives(true);
    let reference = cpu::evaluate(batch, &options).expect("reference");
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let d = curve.dimension();
        for j in 0..batch.samples(i) {
            let t = batch.parameter(i, j);
            let (b, b_d) = bound(i, t);
            let pairs = [
                (got.curve_positions(i), reference.curve_positions(i), &b, 0),
                (
                    got.curve_derivatives(i).expect("derivatives"),
                    reference.curve_derivatives(i).expect("derivatives"),
                    &b_d,
                    1,
                ),
            ];
            for (values, exact, bounds, which) in pairs {
                for (c, &bound) in bounds.iter().enumerate().take(d) {
                    let k = j * d + c;
                    let value: f64 = values[k].into();
                    let err = (value - exact[k]).abs();
                    assert!(
                        err <= bound,
                        "curve {i} (degree {}, dim {d}, rational {}) t={t} axis {c} {}: {value:e} vs {:e}, error {err:e} > bound {:e}",
                        curve.degree(),
                        curve.is_rational(),
                        ["position", "derivative"][which],
                        exact[k],
                        bound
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

fn f32_bounds(batch: &CurveBatch) -> impl Fn(usize, f64) -> (Vec<f64>, Vec<f64>) + '_ {
    |i, t| {
        let b = error_bounds(&batch.curve(i), t);
        (b.position, b.derivative)
    }
}

/// The fast f64 path's bound plus the reference's own error, which obeys a
/// bound of the same form (de Casteljau rounds at most `3n` times).
fn f64_bounds(batch: &CurveBatch) -> impl Fn(usize, f64) -> (Vec<f64>, Vec<f64>) + '_ {
    |i, t| {
        let b = error_bounds_in::<f64>(&batch.curve(i), t);
        let twice = |v: Vec<f64>| v.into_iter().map(|x| 2.0 * x).collect();
        (twice(b.position), twice(b.derivative))
    }
}

fn with_derivatives() -> EvalOptions {
    EvalOptions::new().with_derivatives(true)
}

#[test]
fn f32_meets_the_kernel_bounds_on_random_curves_of_every_degree() {
    for seed in 0..4 {
        let batch = random_batch(100 + seed, 300, MAX_DEGREE, 70);
        let got = fast::evaluate::<f32>(&batch, &with_derivatives()).expect("fast f32");
        let worst = check(&batch, &got, f32_bounds(&batch));
        eprintln!("seed {seed}: worst error / bound {worst:?}");
    }
}

#[test]
fn f32_meets_the_kernel_bounds_on_extreme_curves() {
    for seed in 0..4 {
        let batch = extreme_batch(200 + seed, 300, MAX_DEGREE, 40);
        let got = fast::evaluate::<f32>(&batch, &with_derivatives()).expect("fast f32");
        let worst = check(&batch, &got, f32_bounds(&batch));
        eprintln!("seed {seed}: worst error / bound {worst:?}");
    }
}

#[test]
fn f64_is_within_its_bounds_of_the_reference() {
    for seed in 0..4 {
        for batch in [
            random_batch(300 + seed, 300, MAX_DEGREE, 70),
            extreme_batch(400 + seed, 300, MAX_DEGREE, 40),
        ] {
            let got = fast::evaluate::<f64>(&batch, &with_derivatives()).expect("fast f64");
            let worst = check(&batch, &got, f64_bounds(&batch));
            eprintln!("seed {seed}: worst error / bound {worst:?}");
        }
    }
}

/// The f32 bound is about `gamma_{3n+6}` of the curve's size, so an
/// evaluation that is only f32-accurate fails the f64 check: the check can
/// tell the two precisions apart.
#[test]
fn the_f64_check_rejects_f32_accuracy() {
    let batch = random_batch(7, 50, 7, 64);
    let f32_result = fast::evaluate::<f32>(&batch, &with_derivatives()).expect("f32");
    let failed = std::panic::catch_unwind(|| check(&batch, &f32_result, f64_bounds(&batch)));
    assert!(failed.is_err(), "f32 results passed the f64 bounds");
}

#[test]
fn parallel_tasks_give_the_same_bits_as_one_curve_at_a_time() {
    // Enough output for many tasks, with curves of mixed shape between.
    let batch = random_batch(9, 6000, 12, 300);
    for derivatives in [false, true] {
        let options = EvalOptions::new().with_derivatives(derivatives);
        let whole = fast::evaluate::<f32>(&batch, &options).expect("whole");
        for i in (0..batch.len()).step_by(37) {
            let curve = batch.curve(i);
            let mut one = CurveBatch::new();
            let sampling = match batch.explicit_params(i) {
                Some(p) => Sampling::Params(p),
                None => Sampling::Uniform(batch.samples(i) as u32),
            };
            one.push_flat(curve.dimension(), curve.coords(), curve.weights(), sampling)
                .expect("curve");
            let alone = fast::evaluate::<f32>(&one, &options).expect("alone");
            assert_eq!(alone.positions(), whole.curve_positions(i), "curve {i}");
            assert_eq!(alone.derivatives(), whole.curve_derivatives(i), "curve {i}");
        }
    }
}

#[test]
fn evaluate_into_writes_the_same_values_and_checks_lengths() {
    let batch = random_batch(11, 500, 9, 50);
    let expected = fast::evaluate::<f64>(&batch, &with_derivatives()).expect("evaluate");
    let n = batch.total_scalars();
    let (mut p, mut d) = (vec![f64::NAN; n], vec![f64::NAN; n]);
    fast::evaluate_into(&batch, Method::DeCasteljau, &mut p, Some(&mut d)).expect("into");
    assert_eq!(p, expected.positions());
    assert_eq!(Some(&d[..]), expected.derivatives());
    let mut short = vec![0.0f32; n - 1];
    match fast::evaluate_into(&batch, Method::DeCasteljau, &mut short, None) {
        Err(Error::InvalidOption { option, reason }) => {
            assert_eq!(option, "positions");
            assert!(reason.contains(&n.to_string()), "{reason}");
        }
        other => panic!("expected a length error, got {other:?}"),
    }
    let mut right = vec![0.0f32; n];
    let mut long = vec![0.0f32; n + 1];
    assert!(matches!(
        fast::evaluate_into(&batch, Method::DeCasteljau, &mut right, Some(&mut long)),
        Err(Error::InvalidOption {
            option: "derivatives",
            ..
        })
    ));
}

#[test]
fn bad_input_gets_typed_errors_naming_the_curve() {
    let mut batch = CurveBatch::new();
    batch
        .push_points(&[[0.0, 1.0], [2.0, 3.0]], None, Sampling::Uniform(4))
        .expect("fine");
    batch
        .push_points(&[[0.0, 1.0], [4e38, 3.0]], None, Sampling::Uniform(4))
        .expect("f64 holds it");
    match fast::evaluate::<f32>(&batch, &EvalOptions::new()) {
        Err(Error::InvalidCurve {
            curve: 1,
            problem: CurveError::OutOfF32Range { point: 1, value },
        }) => assert_eq!(value, 4e38),
        other => panic!("expected OutOfF32Range, got {other:?}"),
    }
    assert!(fast::evaluate::<f64>(&batch, &EvalOptions::new()).is_ok());

    // Weights 2^41 apart: beyond f32's resolution, within f64's.
    let mut weighted = CurveBatch::new();
    weighted
        .push_points(
            &[[0.0], [1.0], [2.0]],
            Some(&[1.0, 2f64.powi(41), 1.0]),
            Sampling::Uniform(3),
        )
        .expect("valid weights");
    assert!(matches!(
        fast::evaluate::<f32>(&weighted, &EvalOptions::new()),
        Err(Error::InvalidCurve {
            curve: 0,
            problem: CurveError::WeightRatioTooLarge { .. }
        })
    ));
    assert!(fast::evaluate::<f64>(&weighted, &EvalOptions::new()).is_ok());

    // A derivative beyond f32: 2 (P1 - P0) = 2 * 3e38 * 2.
    let mut steep = CurveBatch::new();
    steep
        .push_points(&[[-3e38], [3e38]], None, Sampling::Uniform(2))
        .expect("valid");
    match fast::evaluate::<f32>(&steep, &with_derivatives()) {
        Err(Error::InvalidCurve {
            curve: 0,
            problem:
                CurveError::ResultOverflow {
                    quantity: "derivative",
                    output: "f32",
                    ..
                },
        }) => {}
        other => panic!("expected ResultOverflow, got {other:?}"),
    }
    let positions = fast::evaluate::<f32>(&steep, &EvalOptions::new()).expect("positions fit");
    assert_eq!(positions.positions(), &[-3e38, 3e38]);
}

/// A curve whose coordinates are all -0 evaluates to -0, as the reference
/// gives it, in both precisions, polynomial and rational, uniform and
/// explicit, plain and compensated; and +0 stays +0.
#[test]
fn signed_zeros_are_kept() {
    let mut batch = CurveBatch::new();
    for zero in [-0.0, 0.0] {
        let points = [[zero, zero]; 4];
        batch
            .push_points(&points, None, Sampling::Uniform(19))
            .unwrap();
        batch
            .push_points(&points, Some(&[1.0, 2.0, 0.5, 1.0]), Sampling::Uniform(19))
            .unwrap();
        batch
            .push_points(&points, None, Sampling::Params(&[0.0, 0.3, 1.0]))
            .unwrap();
    }
    for method in [Method::DeCasteljau, Method::CompensatedDeCasteljau] {
        let options = EvalOptions::new().with_method(method);
        let reference = cpu::evaluate(&batch, &options).unwrap();
        let f32s = fast::evaluate::<f32>(&batch, &options).unwrap();
        let f64s = fast::evaluate::<f64>(&batch, &options).unwrap();
        for i in 0..batch.len() {
            let negative = i < 3;
            for (k, &r) in reference.curve_positions(i).iter().enumerate() {
                assert_eq!(r.to_bits(), if negative { (-0.0f64).to_bits() } else { 0 });
                let (a, b) = (f32s.curve_positions(i)[k], f64s.curve_positions(i)[k]);
                let at = format!("{method:?}, curve {i}, scalar {k}");
                assert!(a == 0.0 && b == 0.0, "{at}: {a}, {b}");
                assert_eq!(a.is_sign_negative(), negative, "f32, {at}");
                assert_eq!(b.is_sign_negative(), negative, "f64, {at}");
            }
        }
    }
    // A degree-0 curve's derivative is +0, as the reference gives it,
    // whatever the signs of its coordinates; its point keeps them.
    let mut constant = CurveBatch::new();
    constant
        .push_flat(3, &[5.0, -0.0, -3.0], None, Sampling::Uniform(9))
        .unwrap();
    for method in [Method::DeCasteljau, Method::CompensatedDeCasteljau] {
        let options = EvalOptions::new()
            .with_derivatives(true)
            .with_method(method);
        let reference = cpu::evaluate(&constant, &options).unwrap();
        let got = fast::evaluate::<f32>(&constant, &options).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let widened = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<_>>();
        assert_eq!(
            bits(&widened(got.derivatives().unwrap())),
            bits(reference.derivatives().unwrap()),
            "{method:?}"
        );
        assert_eq!(
            bits(&widened(got.positions())),
            bits(reference.positions()),
            "{method:?}"
        );
    }
}

/// A curve with more samples than two tasks' output runs as tasks of
/// sample ranges, and one whose basis table would be that large runs in
/// ranges within its task: its bits are those of the same curve pushed as short
/// curves at explicit parameters covering the same ones in order, for
/// uniform and explicit sampling, polynomial and rational, plain and
/// compensated, positions and derivatives, in both precisions.
#[test]
fn long_curves_split_into_sample_ranges_keep_their_bits() {
    fn compare<S: fast::FastScalar + std::fmt::Debug + PartialEq>(
        long: &CurveBatch,
        pieces: &CurveBatch,
        options: &EvalOptions,
    ) {
        let whole = fast::evaluate::<S>(long, options).unwrap();
        let split = fast::evaluate::<S>(pieces, options).unwrap();
        assert_eq!(whole.positions(), split.positions());
        assert_eq!(whole.derivatives(), split.derivatives());
    }
    let mut long = CurveBatch::new();
    let quintic: Vec<f64> = (0..18).map(|k| f64::from(k * 7 % 11) - 5.0).collect();
    let weights = [1.0, 0.5, 2.0, 1.5, 0.75, 1.0];
    let cubic = [0.0, 0.0, 1.0, 3.0, 2.0, -1.0, 3.0, 0.5];
    let params: Vec<f64> = (0..300_001u32)
        .map(|j| f64::from(j) * f64::from(j) / 9e10)
        .collect();
    long.push_flat(2, &cubic, None, Sampling::Uniform(100))
        .unwrap();
    long.push_flat(3, &quintic, Some(&weights), Sampling::Uniform(400_000))
        .unwrap();
    long.push_flat(2, &cubic, None, Sampling::Uniform(7))
        .unwrap();
    long.push_flat(2, &cubic, None, Sampling::Params(&params))
        .unwrap();
    long.push_flat(3, &quintic, None, Sampling::Uniform(300_000))
        .unwrap();
    // Short outputs with tables (n + 1 values per scalar) over two tasks'
    // output: evaluated in ranges within their task.
    let high: Vec<f64> = (0..82).map(|k| f64::from(k * 5 % 13) / 13.0).collect();
    long.push_flat(2, &high, None, Sampling::Uniform(20_000))
        .unwrap();
    long.push_flat(2, &cubic, None, Sampling::Uniform(3))
        .unwrap();
    long.push_flat(1, &high[..21], None, Sampling::Params(&params[..30_000]))
        .unwrap();
    let mut pieces = CurveBatch::new();
    for i in 0..long.len() {
        let curve = long.curve(i);
        let t: Vec<f64> = (0..long.samples(i)).map(|j| long.parameter(i, j)).collect();
        for chunk in t.chunks(4_999) {
            pieces
                .push_flat(
                    curve.dimension(),
                    curve.coords(),
                    curve.weights(),
                    Sampling::Params(chunk),
                )
                .unwrap();
        }
    }
    for method in [Method::DeCasteljau, Method::CompensatedDeCasteljau] {
        let options = EvalOptions::new()
            .with_derivatives(true)
            .with_method(method);
        compare::<f32>(&long, &pieces, &options);
        compare::<f64>(&long, &pieces, &options);
    }
}

#[test]
fn empty_batches_and_single_samples() {
    let empty = CurveBatch::new();
    let out = fast::evaluate::<f32>(&empty, &with_derivatives()).expect("empty");
    assert!(out.positions().is_empty());
    let mut batch = CurveBatch::new();
    batch
        .push_points(&[[5.0, 6.0]], None, Sampling::Uniform(1))
        .expect("degree 0");
    batch
        .push_points(&[[1.0, 1.0], [3.0, 5.0]], None, Sampling::Uniform(1))
        .expect("one sample");
    let out = fast::evaluate::<f64>(&batch, &with_derivatives()).expect("evaluate");
    assert_eq!(out.positions(), &[5.0, 6.0, 1.0, 1.0]);
    assert_eq!(
        out.derivatives().expect("derivatives"),
        &[0.0, 0.0, 2.0, 4.0]
    );
}

#[test]
fn evaluators_run_the_backend_they_name() {
    use gputess::backend::{Backend, Evaluator, Output, Precision};
    let batch = random_batch(21, 200, 12, 40);
    let options = with_derivatives();
    let cpu = Evaluator::new(Backend::Cpu, None).expect("cpu");
    assert_eq!(cpu.precision(), Precision::F64);
    assert_eq!(
        cpu.evaluate(&batch, &options).expect("evaluate"),
        Output::F64(fast::evaluate::<f64>(&batch, &options).expect("fast"))
    );
    let cpu32 = Evaluator::new(Backend::Cpu, Some(Precision::F32)).expect("cpu f32");
    assert_eq!(
        cpu32.evaluate(&batch, &options).expect("evaluate"),
        Output::F32(fast::evaluate::<f32>(&batch, &options).expect("fast"))
    );
    let reference = Evaluator::new(Backend::CpuReference, None).expect("reference");
    assert_eq!(
        reference.evaluate(&batch, &options).expect("evaluate"),
        Output::F64(cpu::evaluate(&batch, &options).expect("reference"))
    );
    if let Some(engine) = common::engine() {
        let gpu = Evaluator::from_engine(engine.clone());
        assert_eq!(gpu.backend(), Backend::Gpu);
        assert_eq!(
            gpu.evaluate(&batch, &options).expect("evaluate"),
            Output::F32(engine.evaluate(&batch, &options).expect("gpu"))
        );
    }
}

/// `Evaluator::evaluate_into` gives each backend's `evaluate` bits in the
/// caller's arrays (positions alone, and with derivatives), and refuses
/// arrays of the other precision or of the wrong length, naming them.
#[test]
fn evaluators_write_into_caller_arrays() {
    use gputess::backend::{Backend, Evaluator, Output, OutputInto};
    let batch = random_batch(23, 150, 12, 30);
    let options = with_derivatives();
    let mut evaluators = vec![
        Evaluator::new(Backend::Cpu, None).expect("cpu"),
        Evaluator::new(Backend::Cpu, Some(gputess::Precision::F32)).expect("cpu f32"),
        Evaluator::new(Backend::CpuReference, None).expect("reference"),
    ];
    if let Some(engine) = common::engine() {
        evaluators.push(Evaluator::from_engine(engine.clone()));
    }
    for evaluator in &evaluators {
        let fresh = evaluator.evaluate(&batch, &options).expect("evaluate");
        let alone = evaluator
            .evaluate(&batch, &options.with_derivatives(false))
            .expect("positions");
        let mut f32s = vec![0.0f32; batch.total_scalars()];
        let mut f64s = vec![0.0f64; batch.total_scalars()];
        let (other, computes) = match (&fresh, &alone) {
            (Output::F32(fresh), Output::F32(alone)) => {
                check_into(evaluator, &batch, fresh, alone, f32::NAN, |p, d| {
                    OutputInto::F32 {
                        positions: p,
                        derivatives: d,
                    }
                });
                let other = OutputInto::F64 {
                    positions: &mut f64s,
                    derivatives: None,
                };
                (other, "hold f64; this evaluator computes f32")
            }
            (Output::F64(fresh), Output::F64(alone)) => {
                check_into(evaluator, &batch, fresh, alone, f64::NAN, |p, d| {
                    OutputInto::F64 {
                        positions: p,
                        derivatives: d,
                    }
                });
                let other = OutputInto::F32 {
                    positions: &mut f32s,
                    derivatives: None,
                };
                (other, "hold f32; this evaluator computes f64")
            }
            _ => panic!("{}: precision changed between calls", evaluator.backend()),
        };
        let e = evaluator
            .evaluate_into(&batch, &options, other)
            .unwrap_err();
        assert!(e.to_string().contains(computes), "{e}");
    }
}

/// [`Evaluator::evaluate_into`] through `wrap` (the arrays in the
/// evaluator's precision) against `fresh` (with derivatives) and `alone`
/// (positions only), then a derivatives array one value short.
fn check_into<S: Copy + PartialEq + std::fmt::Debug>(
    evaluator: &gputess::backend::Evaluator,
    batch: &CurveBatch,
    fresh: &Evaluated<S>,
    alone: &Evaluated<S>,
    unset: S,
    wrap: for<'a> fn(&'a mut [S], Option<&'a mut [S]>) -> gputess::backend::OutputInto<'a>,
) {
    let backend = evaluator.backend();
    let options = with_derivatives();
    let scalars = batch.total_scalars();
    let (mut p, mut d) = (vec![unset; scalars], vec![unset; scalars]);
    let out = wrap(&mut p, Some(&mut d));
    evaluator.evaluate_into(batch, &options, out).expect("into");
    assert_eq!(p, fresh.positions(), "{backend}");
    assert_eq!(Some(&d[..]), fresh.derivatives(), "{backend}");
    p.fill(unset);
    evaluator
        .evaluate_into(batch, &options, wrap(&mut p, None))
        .expect("positions into");
    assert_eq!(p, alone.positions(), "{backend}");
    let mut short = vec![unset; scalars - 1];
    match evaluator.evaluate_into(batch, &options, wrap(&mut p, Some(&mut short))) {
        Err(Error::InvalidOption { option, .. }) => assert_eq!(option, "derivatives"),
        other => panic!("{backend}: a short array was taken: {other:?}"),
    }
}

#[test]
fn evaluators_refuse_precisions_their_backend_does_not_compute() {
    use gputess::backend::{Backend, Evaluator, Precision};
    // (f64 on a GPU without SHADER_F64: tests/gpu_f64.rs.)
    for (backend, precision, says) in [(
        Backend::CpuReference,
        Precision::F32,
        "the reference computes in f64",
    )] {
        match Evaluator::new(backend, Some(precision)) {
            Err(Error::InvalidOption { option, reason }) => {
                assert_eq!(option, "--precision");
                assert!(reason.contains(says), "{reason}");
            }
            other => panic!("{backend} with {precision}: expected a refusal, got {other:?}"),
        }
    }
}

/// `auto` follows the adapter wgpu offers: on lavapipe (CI) the fast CPU
/// backend in f64, on a hardware GPU the kernels in f32; f64 asked for
/// always means the CPU.
#[test]
fn auto_follows_the_adapter() {
    use gputess::backend::{auto_choice, probe_adapter, Backend, Evaluator, Output, Precision};
    let adapter = probe_adapter();
    let expected = auto_choice(adapter.as_ref(), None);
    let auto = Evaluator::new(Backend::Auto, None).expect("auto");
    assert_eq!(auto.backend(), expected.backend);
    assert_eq!(auto.reason(), expected.reason);
    let software = adapter
        .as_ref()
        .is_none_or(|a| a.device_type == wgpu::DeviceType::Cpu);
    assert_eq!(
        auto.backend() == Backend::Cpu,
        software,
        "{}",
        auto.reason()
    );
    let f64_auto = Evaluator::new(Backend::Auto, Some(Precision::F64)).expect("auto f64");
    assert_eq!(f64_auto.backend(), Backend::Cpu);
    let mut batch = CurveBatch::new();
    batch
        .push_points(&[[1.0, 2.0], [3.0, 6.0]], None, Sampling::Uniform(3))
        .expect("line");
    let out = gputess::evaluate(&batch, &EvalOptions::new()).expect("default evaluate");
    assert_eq!(out.positions_f64(), vec![1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
    assert_eq!(
        matches!(out, Output::F64(_)),
        auto.backend() == Backend::Cpu
    );
}

fn compensated() -> EvalOptions {
    with_derivatives().with_method(Method::CompensatedDeCasteljau)
}

/// Errors of `got` against the reference, position by position.
fn position_errors(batch: &CurveBatch, got: &Evaluated<f32>) -> Vec<f64> {
    let reference = cpu::evaluate(batch, &EvalOptions::new()).expect("reference");
    got.positions()
        .iter()
        .zip(reference.positions())
        .map(|(&g, &r)| (f64::from(g) - r).abs())
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn compensated_f32_meets_its_bound_on_random_and_extreme_curves() {
    for seed in 0..3 {
        for batch in [
            at_f32_parameters(&random_batch(500 + seed, 300, 32, 40)),
            at_f32_parameters(&extreme_batch(600 + seed, 300, 32, 20)),
        ] {
            let got = fast::evaluate::<f32>(&batch, &compensated()).expect("compensated");
            let worst = check(&batch, &got, |i, t| {
                let b = compensated_bounds(&batch.curve(i), t);
                (b.position, b.derivative)
            });
            eprintln!("seed {seed}: worst error / compensated bound {worst:?}");
        }
    }
}

/// Near multiple roots plain f32 loses almost everything; the compensated
/// evaluation stays within its bound, orders of magnitude closer.
#[test]
fn compensated_f32_is_orders_of_magnitude_better_where_plain_f32_fails() {
    let batch = ill_conditioned_batch(77, 400, 20, 32);
    let got = fast::evaluate::<f32>(&batch, &compensated()).expect("compensated");
    check(&batch, &got, |i, t| {
        let b = compensated_bounds(&batch.curve(i), t);
        (b.position, b.derivative)
    });
    let plain = fast::evaluate::<f32>(&batch, &EvalOptions::new()).expect("plain");
    let (plain_error, compensated_error) = (
        median(position_errors(&batch, &plain)),
        median(position_errors(&batch, &got)),
    );
    eprintln!("median error: plain {plain_error:e}, compensated {compensated_error:e}");
    assert!(
        plain_error > 1e3 * compensated_error,
        "plain {plain_error:e} vs compensated {compensated_error:e}"
    );
}
