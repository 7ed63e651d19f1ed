//! GPU kernels against the f64 reference, on whatever adapter the engine
//! finds (lavapipe in CI: `GPUTESS_REQUIRE_GPU=1 WGPU_BACKEND=vulkan`).

mod common;

use common::{at_kernel_parameters, engine, error_bounds, extreme_batch, kernel_t, random_batch};
use gputess::gpu::{Engine, EngineOptions, GPU_MAX_DEGREE};
use gputess::{cpu, CurveBatch, CurveError, Error, EvalOptions, Evaluated, Method, Sampling};

/// Another engine on `shared`'s device, with `options`.
fn engine_sharing(shared: &Engine, options: &EngineOptions, what: &str) -> Engine {
    Engine::from_device(
        shared.adapter_info().clone(),
        shared.device().clone(),
        shared.queue().clone(),
        options,
    )
    .expect(what)
}

/// Largest |gpu - reference| / bound over every component of every sample,
/// positions and derivatives separately; fails on the first sample whose
/// error exceeds its bound. The reference is `cpu::evaluate` (f64, scaled
/// by powers of two like the kernels, so extreme curves neither overflow
/// nor underflow there) at the kernels' own f32 parameters.
fn check_against_reference(batch: &CurveBatch, gpu: &Evaluated<f32>, method: Method) -> (f64, f64) {
    check_within(batch, gpu, method, error_bounds)
}

/// Componentwise bounds of curve `i` of a batch at `t`: (positions,
/// derivatives).
type Bounds = fn(&CurveBatch, usize, f64) -> (Vec<f64>, Vec<f64>);

/// [`check_against_reference`] with the bounds `bounds(batch, i, t)`.
fn check_within(
    batch: &CurveBatch,
    gpu: &Evaluated<f32>,
    method: Method,
    bounds: Bounds,
) -> (f64, f64) {
    let options = EvalOptions::new()
        .with_method(method)
        .with_derivatives(true);
    let reference = cpu::evaluate(&at_kernel_parameters(batch), &options).expect("reference");
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let d = curve.dimension();
        let describe = || {
            format!(
                "{method:?}: curve {i} (degree {}, dim {d}, rational {})",
                curve.degree(),
                curve.is_rational()
            )
        };
        let derivatives = gpu.curve_derivatives(i);
        for j in 0..batch.samples(i) {
            let t = kernel_t(batch, i, j);
            let (bound, bound_d) = bounds(batch, i, t);
            for c in 0..d {
                let k = j * d + c;
                let got = gpu.curve_positions(i)[k];
                let expected = reference.curve_positions(i)[k];
                let err = (f64::from(got) - expected).abs();
                assert!(
                    err <= bound[c],
                    "{} t={t} axis {c}: gpu {got:e} vs {expected:e} (error {err:e} > bound {:e})",
                    describe(),
                    bound[c]
                );
                worst.0 = worst.0.max(ratio(err, bound[c]));
                if let Some(derivatives) = derivatives {
                    let got = derivatives[k];
                    let expected = reference.curve_derivatives(i).expect("derivatives")[k];
                    let err = (f64::from(got) - expected).abs();
                    assert!(
                        err <= bound_d[c],
                        "{} derivative t={t} axis {c}: gpu {got:e} vs {expected:e} (error {err:e} > bound {:e})",
                        describe(),
                        bound_d[c]
                    );
                    worst.1 = worst.1.max(ratio(err, bound_d[c]));
                }
            }
        }
    }
    worst
}

/// Evaluates `batch` with derivatives by `method`, checks it against the
/// reference and prints the worst error/bound ratios.
fn check_and_report(engine: &Engine, batch: &CurveBatch, method: Method, label: &str) {
    let options = EvalOptions::new()
        .with_method(method)
        .with_derivatives(true);
    let gpu = engine.evaluate(batch, &options).expect("GPU evaluation");
    let (worst, worst_d) = check_against_reference(batch, &gpu, method);
    eprintln!(
        "{label}, {method:?} on {}: {} curves, {} points; worst error/bound: positions {worst:.3}, derivatives {worst_d:.3}",
        engine.describe(),
        batch.len(),
        batch.total_points()
    );
}

fn ratio(err: f64, bound: f64) -> f64 {
    if bound > 0.0 {
        err / bound
    } else {
        0.0
    }
}

#[test]
fn random_ragged_batches_match_the_reference_within_f32_bounds() {
    let Some(engine) = engine() else { return };
    // 30,000 curves: degrees 0..=32, dimensions 1..=4, half rational, half
    // at explicit parameters.
    let batch = random_batch(0x5eed, 30_000, GPU_MAX_DEGREE, 9);
    for method in [Method::DeCasteljau, Method::Bernstein] {
        check_and_report(engine, &batch, method, "random");
        // Positions alone come from a pipeline without the derivative code.
        let positions_only = engine
            .evaluate(&batch, &EvalOptions::new().with_method(method))
            .expect("GPU evaluation");
        assert!(positions_only.derivatives().is_none());
        check_against_reference(&batch, &positions_only, method);
    }
}

/// Curves of every magnitude the GPU path takes (2^-149 to 2^120), with
/// coordinates spread over 30 orders of magnitude within a curve and
/// weights from 2^-1000 to 2^1000: the power-of-two scaling keeps them all
/// within the bounds of `gputess::gpu::accuracy`.
#[test]
fn curves_at_the_limits_of_f32_match_the_reference_within_their_bounds() {
    let Some(engine) = engine() else { return };
    let batch = extreme_batch(0x11_3175, 25_000, GPU_MAX_DEGREE, 7);
    for method in [Method::DeCasteljau, Method::Bernstein] {
        check_and_report(engine, &batch, method, "extremes");
    }
}

/// Both methods with derivatives on `batch`, each against the reference.
fn check_both_methods(engine: &Engine, batch: &CurveBatch) {
    for method in [Method::DeCasteljau, Method::Bernstein] {
        let options = EvalOptions::new()
            .with_method(method)
            .with_derivatives(true);
        let gpu = engine.evaluate(batch, &options).expect("GPU evaluation");
        check_against_reference(batch, &gpu, method);
    }
}

#[test]
fn many_samples_of_low_degree_curves_match_the_reference() {
    let Some(engine) = engine() else { return };
    check_both_methods(engine, &random_batch(0xc0ffee, 2_000, 5, 200));
}

/// Every tier with curves long enough to span several tiles.
#[test]
fn many_samples_of_high_degree_curves_match_the_reference() {
    let Some(engine) = engine() else { return };
    check_both_methods(engine, &random_batch(0xbead, 400, GPU_MAX_DEGREE, 120));
}

/// Small chunks force curves to be split across chunks and many dispatches,
/// and a cap on workgroups per dimension forces 2D dispatches; the results
/// must equal the unchunked ones bit for bit.
#[test]
fn tiny_chunks_and_2d_dispatches_give_identical_results() {
    let Some(engine) = engine() else { return };
    let small = engine_sharing(
        engine,
        &EngineOptions::new()
            .with_max_chunk_bytes(Some(4096))
            .with_max_workgroups_per_dimension(Some(3)),
        "engine with small chunks",
    );
    let narrow = engine_sharing(
        engine,
        &EngineOptions::new().with_max_workgroups_per_dimension(Some(2)),
        "engine with narrow dispatches",
    );
    let batch = random_batch(7, 600, 12, 300);
    let options = EvalOptions::new().with_derivatives(true);
    let whole = engine.evaluate(&batch, &options).unwrap();
    let chunked = small.evaluate(&batch, &options).unwrap();
    assert_eq!(whole, chunked);
    // 600 curves x up to 300 samples: thousands of tiles, so dozens of
    // workgroups stacked along y.
    assert_eq!(narrow.evaluate(&batch, &options).unwrap(), whole);
    // Readback through staging copies gives the same as mapping the outputs.
    let staged = engine_sharing(
        engine,
        &EngineOptions::new().with_zero_copy_readback(false),
        "engine with staging readback",
    );
    assert!(!staged.zero_copy_readback());
    assert_eq!(staged.evaluate(&batch, &options).unwrap(), whole);
    let resident = small.evaluate_on_device(&batch, &options).unwrap();
    assert!(
        resident.chunks().len() > 10,
        "{} chunks",
        resident.chunks().len()
    );
    assert_eq!(resident.read_back().unwrap(), whole);
}

/// `evaluate_into` writes every chunk at its place in the caller's arrays
/// (which may hold anything before): the same bits as `evaluate`, with
/// and without derivatives, through many small chunks and through staging
/// copies, and on curves near f32's range (whose finiteness check clamps).
#[test]
fn results_written_into_caller_arrays_equal_new_ones() {
    let Some(engine) = engine() else { return };
    let batch = random_batch(11, 700, 12, 200);
    let with_derivatives = EvalOptions::new().with_derivatives(true);
    let whole = engine.evaluate(&batch, &with_derivatives).unwrap();
    let total = batch.total_scalars();
    for options in [
        EngineOptions::new().with_max_chunk_bytes(Some(4096)),
        EngineOptions::new().with_zero_copy_readback(false),
    ] {
        let other = engine_sharing(engine, &options, "engine");
        let mut positions = vec![f32::NAN; total];
        let mut derivatives = vec![f32::NAN; total];
        other
            .evaluate_into(
                &batch,
                &EvalOptions::new(),
                &mut positions,
                Some(&mut derivatives),
            )
            .unwrap();
        assert_eq!(positions, whole.positions());
        assert_eq!(Some(&derivatives[..]), whole.derivatives());
        // Without derivatives, whatever the options say.
        positions.fill(-7.0);
        other
            .evaluate_into(&batch, &with_derivatives, &mut positions, None)
            .unwrap();
        assert_eq!(positions, whole.positions());
    }
    // With a curve within a factor 8n of f32's range, which takes the path
    // that checks (and clamps) results for overflow.
    let mut extreme = extreme_batch(5, 300, 12, 40);
    extreme
        .push_flat(2, &[3e37, -1.0, -3e37, 2.0], None, Sampling::Uniform(9))
        .unwrap();
    let expected = engine.evaluate(&extreme, &with_derivatives).unwrap();
    let mut positions = vec![0.0; extreme.total_scalars()];
    let mut derivatives = vec![0.0; extreme.total_scalars()];
    engine
        .evaluate_into(
            &extreme,
            &EvalOptions::new(),
            &mut positions,
            Some(&mut derivatives),
        )
        .unwrap();
    assert_eq!(positions, expected.positions());
    assert_eq!(Some(&derivatives[..]), expected.derivatives());
    // The output cap limits what a call allocates; this one allocates no
    // output, near-overflow curves included.
    let capped = EvalOptions::new().with_max_output_bytes(1000);
    assert!(matches!(
        engine.evaluate(&extreme, &capped),
        Err(Error::OutputTooLarge { .. })
    ));
    positions.fill(0.0);
    engine
        .evaluate_into(&extreme, &capped, &mut positions, None)
        .unwrap();
    assert_eq!(positions, expected.positions());
    // A derivative past f32 is refused as `evaluate` refuses it.
    let mut overflowing = CurveBatch::new();
    overflowing
        .push_flat(1, &[3e38, -3e38], None, Sampling::Uniform(3))
        .unwrap();
    let refused = engine
        .evaluate(&overflowing, &with_derivatives)
        .unwrap_err();
    assert!(
        matches!(refused, Error::InvalidCurve { curve: 0, .. }),
        "{refused:?}"
    );
    let mut two = [0.0; 3];
    let mut three = [0.0; 3];
    assert_eq!(
        engine.evaluate_into(
            &overflowing,
            &EvalOptions::new(),
            &mut two,
            Some(&mut three)
        ),
        Err(refused)
    );
    // Arrays of the wrong length are refused, naming the array.
    let mut short = vec![0.0; total - 1];
    let mut right = vec![0.0; total];
    for (p, d, named) in [
        (&mut short[..], None, "positions"),
        (
            &mut right[..],
            Some(&mut vec![0.0; total + 1][..]),
            "derivatives",
        ),
    ] {
        match engine.evaluate_into(&batch, &EvalOptions::new(), p, d) {
            Err(Error::InvalidOption { option, .. }) => assert_eq!(option, named),
            other => panic!("{other:?}"),
        }
    }
}

/// Device time comes from timestamp queries where the device has them:
/// positive, and within the wall time around the call; the bench reports
/// it for the GPU kernel rows only, beside the copy probe's row.
#[test]
fn device_time_comes_from_timestamp_queries() {
    let Some(engine) = engine() else { return };
    let batch = random_batch(13, 2000, 9, 64);
    let uploaded = engine.upload(&batch, &EvalOptions::new()).unwrap();
    let floor = engine.store_floor(batch.total_points(), 2).unwrap();
    let empty = engine
        .upload(&CurveBatch::new(), &EvalOptions::new())
        .unwrap();
    for _ in 0..3 {
        let start = std::time::Instant::now();
        let device = uploaded.compute_timed().unwrap();
        let wall = start.elapsed().as_secs_f64();
        let floor_device = floor.compute_timed().unwrap();
        if engine.has_timestamp_queries() {
            for d in [device, floor_device] {
                let d = d.expect("device time with timestamp queries");
                assert!(d > 0.0 && d.is_finite(), "{d}");
            }
            let d = device.unwrap_or_default();
            assert!(d <= wall, "device {d} s, wall {wall} s");
            assert_eq!(empty.compute_timed().unwrap(), Some(0.0));
        } else {
            assert_eq!((device, floor_device), (None, None));
        }
    }
    // The copy probe copies in pieces of at most one chunk, any size.
    let small_chunks = engine_sharing(
        engine,
        &EngineOptions::new().with_max_chunk_bytes(Some(4096)),
        "engine with small chunks",
    );
    for bytes in [0, 1, 4096, 3 * 4096 + 5] {
        small_chunks.copy_probe(bytes).unwrap().compute().unwrap();
    }
    let small = gputess::bench::random_curves(500, 3, 16).unwrap();
    let all = gputess::bench::RowSelection::all();
    let measured = gputess::bench::measure(Some(engine), &small, 1, 0, &all).unwrap();
    for row in &measured.rows {
        let timed = row.id == "floor" || row.id.starts_with("gpu-kernel");
        assert!(row.median > 0.0, "{}", row.id);
        assert_eq!(
            row.device_median.is_some(),
            timed && engine.has_timestamp_queries(),
            "{}",
            row.id
        );
    }
    assert!(measured.row("gpu-copy").is_some());
    // Every known id but the reference (cpu_rounds 0) is a row, in order
    // (the compensated rows where the self-test passes, the f64 ones where
    // the device has SHADER_F64).
    let ids: Vec<&str> = measured.rows.iter().map(|r| r.id).collect();
    let expected: Vec<&str> = gputess::bench::ROW_IDS
        .into_iter()
        .filter(|id| *id != "cpu-reference")
        .filter(|id| {
            engine.compensated_arithmetic().is_ok() || !id.starts_with("gpu-kernel-compensated")
        })
        .filter(|id| engine.has_f64() || !id.starts_with("gpu-f64"))
        .collect();
    assert_eq!(ids, expected);
    // A selection times its rows and the floors, nothing else.
    let some = gputess::bench::RowSelection::only(["gpu-kernel-bern*", "cpu-f64"]).unwrap();
    let selected = gputess::bench::measure(Some(engine), &small, 1, 0, &some).unwrap();
    let ids: Vec<&str> = selected.rows.iter().map(|r| r.id).collect();
    assert_eq!(
        ids,
        [
            "floor",
            "gpu-kernel-bernstein",
            "gpu-kernel-bernstein-generic",
            "cpu-write-floor",
            "cpu-f64"
        ]
    );
    assert_eq!(selected.peak_host_bytes, None);
    let json = measured.to_json();
    let floor_row = &json["rows"][0];
    assert_eq!(floor_row["id"], "floor");
    assert_eq!(
        floor_row["device_median_ms"].is_number(),
        engine.has_timestamp_queries()
    );
}

/// 18.2 million 2D points (146 MB of positions) exceed one 128 MiB storage
/// binding (lavapipe's limit and wgpu's default; the engine is capped there
/// so that devices with larger bindings chunk too); one curve alone has 9
/// million samples, so it spans chunks.
#[test]
fn outputs_larger_than_one_binding_are_chunked() {
    let Some(shared) = engine() else { return };
    let engine = engine_sharing(
        shared,
        &EngineOptions::new().with_max_chunk_bytes(Some(128 << 20)),
        "engine capped at 128 MiB",
    );
    let mut batch = CurveBatch::new();
    let big = [[0.0, 0.0], [1.0, 3.0], [2.0, -1.0], [3.0, 0.5]];
    batch
        .push_points(&big, None, Sampling::Uniform(9_000_000))
        .unwrap();
    for k in 0..153_000u32 {
        let s = f64::from(k % 1000) / 1000.0;
        let points = [[s, 1.0], [2.0, s], [s, -s], [3.0, 2.0 * s]];
        batch
            .push_points(&points, None, Sampling::Uniform(60))
            .unwrap();
    }
    let bytes = batch.total_scalars() * 4;
    assert!(bytes as u64 > engine.max_chunk_bytes());
    let gpu = engine.evaluate(&batch, &EvalOptions::new()).unwrap();
    assert_eq!(gpu.positions().len(), batch.total_scalars());
    check_against_reference(&batch, &gpu, Method::DeCasteljau);
    // Kept on the device, the output needs two 128 MiB buffers.
    let resident = engine.upload(&batch, &EvalOptions::new()).unwrap();
    assert_eq!(resident.chunks().len(), 2);
    assert!(resident
        .chunks()
        .iter()
        .all(|c| c.scalar_count as u64 * 4 <= 128 << 20));
}

#[test]
fn device_resident_results_are_vertex_buffers() {
    let Some(engine) = engine() else { return };
    let batch = random_batch(3, 500, 8, 20);
    let options = EvalOptions::new().with_derivatives(true);
    let resident = engine.evaluate_on_device(&batch, &options).unwrap();
    assert_eq!(resident.chunks().len(), 1);
    let chunk = &resident.chunks()[0];
    let usage = chunk.positions.usage();
    assert!(usage.contains(
        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC
    ));
    assert!(chunk.derivatives.is_some());
    assert_eq!(
        resident.read_back().unwrap(),
        engine.evaluate(&batch, &options).unwrap()
    );
}

#[test]
fn endpoints_are_exact_on_the_gpu() {
    let Some(engine) = engine() else { return };
    let batch = random_batch(11, 2_000, GPU_MAX_DEGREE, 2);
    for method in [Method::DeCasteljau, Method::Bernstein] {
        let gpu = engine
            .evaluate(&batch, &EvalOptions::new().with_method(method))
            .unwrap();
        for i in (0..batch.len()).filter(|&i| !batch.curve(i).is_rational()) {
            let curve = batch.curve(i);
            let d = curve.dimension();
            for j in 0..batch.samples(i) {
                let t = common::kernel_t(&batch, i, j);
                let expected = match t {
                    0.0 => curve.point(0),
                    1.0 => curve.point(curve.degree()),
                    _ => continue,
                };
                let got: Vec<f64> = gpu.curve_positions(i)[j * d..(j + 1) * d]
                    .iter()
                    .map(|&x| f64::from(x))
                    .collect();
                assert_eq!(got, expected, "{method:?} curve {i} at t={t}");
            }
        }
    }
}

/// Points of -0 stay -0 on the GPU, as in the reference, for every method
/// (the compensated kernel adds its error term only where it is not 0).
#[test]
fn signed_zeros_are_kept_on_the_gpu() {
    let Some(engine) = engine() else { return };
    let mut batch = CurveBatch::new();
    for degree in [0, 1, 3, 6, 12] {
        let coords = vec![-0.0; 2 * (degree + 1)];
        batch
            .push_flat(2, &coords, None, Sampling::Uniform(5))
            .unwrap();
        let weights = vec![2.0; degree + 1];
        batch
            .push_flat(2, &coords, Some(&weights), Sampling::Uniform(5))
            .unwrap();
    }
    for method in [
        Method::DeCasteljau,
        Method::Bernstein,
        Method::CompensatedDeCasteljau,
    ] {
        if method == Method::CompensatedDeCasteljau && engine.compensated_arithmetic().is_err() {
            continue;
        }
        let gpu = engine
            .evaluate(&batch, &EvalOptions::new().with_method(method))
            .unwrap();
        for (k, x) in gpu.positions().iter().enumerate() {
            assert!(
                *x == 0.0 && x.is_sign_negative(),
                "{method:?}: scalar {k} is {x}"
            );
        }
    }
}

#[test]
fn rational_quarter_circle_on_the_gpu() {
    let Some(engine) = engine() else { return };
    let mut batch = CurveBatch::new();
    let w = f64::from(std::f32::consts::FRAC_1_SQRT_2);
    batch
        .push_points(
            &[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            Some(&[1.0, w, 1.0]),
            Sampling::Uniform(1001),
        )
        .unwrap();
    for method in [Method::DeCasteljau, Method::Bernstein] {
        let gpu = engine
            .evaluate(&batch, &EvalOptions::new().with_method(method))
            .unwrap();
        check_against_reference(&batch, &gpu, method);
        for p in gpu.positions().chunks(2) {
            let r = (f64::from(p[0]).powi(2) + f64::from(p[1]).powi(2)).sqrt();
            // The f32 weight 1/sqrt(2) is off by 1.2e-8; the radius moves by less.
            assert!((r - 1.0).abs() < 1e-6, "{method:?}: radius {r}");
        }
    }
}

#[test]
fn empty_batches_give_empty_results() {
    let batch = CurveBatch::new();
    let reference = cpu::evaluate(&batch, &EvalOptions::new()).unwrap();
    assert!(reference.is_empty() && reference.positions().is_empty());
    let Some(engine) = engine() else { return };
    let gpu = engine
        .evaluate(&batch, &EvalOptions::new().with_derivatives(true))
        .unwrap();
    assert!(gpu.is_empty() && gpu.positions().is_empty());
    assert_eq!(gpu.derivatives(), Some(&[][..]));
    assert!(engine
        .evaluate_on_device(&batch, &EvalOptions::new())
        .unwrap()
        .chunks()
        .is_empty());
}

#[test]
fn curves_over_the_kernel_limits_are_refused_by_index() {
    let Some(engine) = engine() else { return };
    let mut batch = random_batch(5, 3, 4, 3);
    batch
        .push_flat(
            1,
            &vec![1.0; GPU_MAX_DEGREE + 2],
            None,
            Sampling::Uniform(4),
        )
        .unwrap();
    match engine.evaluate(&batch, &EvalOptions::new()) {
        Err(Error::InvalidCurve {
            curve: 3,
            problem:
                CurveError::DegreeTooHigh {
                    degree: 33,
                    max: 32,
                    ..
                },
        }) => {}
        other => panic!("expected a degree error for curve 3, got {other:?}"),
    }
}

#[test]
fn one_engine_serves_several_threads() {
    fn shareable<T: Send + Sync + Clone>() {}
    shareable::<Engine>();
    let Some(engine) = engine() else { return };
    let batches: Vec<CurveBatch> = (0..4)
        .map(|seed| random_batch(100 + seed, 400, 12, 20))
        .collect();
    std::thread::scope(|scope| {
        for (k, batch) in batches.iter().enumerate() {
            let engine = engine.clone();
            let method = if k % 2 == 0 {
                Method::DeCasteljau
            } else {
                Method::Bernstein
            };
            scope.spawn(move || {
                let options = EvalOptions::new()
                    .with_method(method)
                    .with_derivatives(true);
                let gpu = engine.evaluate(batch, &options).expect("GPU evaluation");
                check_against_reference(batch, &gpu, method);
            });
        }
    });
}

/// A device error inside an operation comes back as a typed error, not a
/// message on stderr and an `Ok` with whatever the buffer held; the engine
/// keeps working for other batches.
#[test]
fn device_errors_are_returned_not_lost() {
    let Some(engine) = engine() else { return };
    let batch = random_batch(9, 50, 5, 10);
    let options = EvalOptions::new().with_derivatives(true);
    let resident = engine.evaluate_on_device(&batch, &options).unwrap();
    resident.chunks()[0].positions.destroy();
    match resident.compute() {
        Err(Error::Device(message)) => {
            assert!(message.contains("running the kernels"), "{message}")
        }
        other => panic!("compute on a destroyed buffer gave {other:?}"),
    }
    match resident.read_back() {
        Err(Error::Device(message)) => {
            assert!(message.contains("reading results back"), "{message}")
        }
        other => panic!("read_back of a destroyed buffer gave {other:?}"),
    }
    let gpu = engine.evaluate(&batch, &options).unwrap();
    check_against_reference(&batch, &gpu, Method::DeCasteljau);
}

fn compensated_bounds(batch: &CurveBatch, i: usize, t: f64) -> (Vec<f64>, Vec<f64>) {
    let b = gputess::gpu::accuracy::compensated_bounds(&batch.curve(i), t);
    (b.position, b.derivative)
}

/// On lavapipe and llvmpipe (CI) the self-test passes: TwoSum and
/// TwoProduct stay exact behind the kernels' opaque operands. Where it
/// fails, compensated evaluation is refused with the self-test's finding.
#[test]
fn compensated_kernels_meet_their_bound_where_the_self_test_passes() {
    let Some(engine) = engine() else { return };
    let options = EvalOptions::new()
        .with_method(Method::CompensatedDeCasteljau)
        .with_derivatives(true);
    let batch = random_batch(0xc0c0, 5_000, GPU_MAX_DEGREE, 9);
    if let Err(e) = engine.compensated_arithmetic() {
        assert!(
            !engine.adapter_info().name.contains("llvmpipe"),
            "the self-test fails on llvmpipe, where it passed: {e}"
        );
        assert_eq!(engine.evaluate(&batch, &options), Err(e));
        return;
    }
    let gpu = engine.evaluate(&batch, &options).expect("compensated");
    let (worst, worst_d) = check_within(
        &batch,
        &gpu,
        Method::CompensatedDeCasteljau,
        compensated_bounds,
    );
    let extremes = extreme_batch(0xc0c1, 5_000, GPU_MAX_DEGREE, 7);
    let gpu = engine
        .evaluate(&extremes, &options)
        .expect("compensated extremes");
    check_within(
        &extremes,
        &gpu,
        Method::CompensatedDeCasteljau,
        compensated_bounds,
    );
    // Near multiple roots: plain de Casteljau against compensated.
    let hard = common::ill_conditioned_batch(78, 400, GPU_MAX_DEGREE, 32);
    let gpu = engine.evaluate(&hard, &options).expect("compensated");
    check_within(
        &hard,
        &gpu,
        Method::CompensatedDeCasteljau,
        compensated_bounds,
    );
    let plain = engine.evaluate(&hard, &EvalOptions::new()).expect("plain");
    let reference = cpu::evaluate(&hard, &EvalOptions::new()).expect("reference");
    let median_error = |e: &Evaluated<f32>| {
        let mut errors: Vec<f64> = e
            .positions()
            .iter()
            .zip(reference.positions())
            .map(|(&g, &r)| (f64::from(g) - r).abs())
            .collect();
        errors.sort_by(f64::total_cmp);
        errors[errors.len() / 2]
    };
    let (plain_error, compensated_error) = (median_error(&plain), median_error(&gpu));
    eprintln!(
        "compensated on {}: worst error/bound {worst:.3} (derivatives {worst_d:.3}); near roots median error plain {plain_error:e}, compensated {compensated_error:e}",
        engine.describe()
    );
    assert!(plain_error > 1e3 * compensated_error);
}

/// Tiers of one curve shape run pipelines specialised to it (the shape's
/// degree, dimension and flags as constants; the general tier's wide
/// kernels in registers): every tier, both methods, derivatives, weights
/// and explicit parameters, against the reference within the same bounds,
/// and against the kernels that take any shape.
#[test]
fn pipelines_specialised_to_one_shape_match_the_reference() {
    let Some(shared) = engine() else { return };
    // An engine of its own, so that its pipeline count is this test's.
    let engine = &engine_sharing(shared, &EngineOptions::new(), "engine");
    // (degree, dimension, rational, explicit parameters): each tier, the
    // ends of every tier, and every flag; the low tier stores vec4s, and
    // with 70 samples every other 1D, 2D and 3D curve starts inside one
    // (its first points written alone, as its tiles' last).
    let shapes = [
        (0, 1, true, false),
        (0, 4, false, true),
        (1, 2, true, true),
        (2, 3, false, false),
        (3, 2, false, false),
        (3, 4, true, true),
        (5, 1, true, false),
        (2, 2, true, false),
        (2, 4, false, true),
        (7, 3, false, true),
        (8, 2, true, false),
        (11, 2, true, false),
        (15, 4, false, true),
        (16, 1, false, false),
        (23, 3, true, true),
        (GPU_MAX_DEGREE, 2, false, false),
        (GPU_MAX_DEGREE, 4, true, false),
    ];
    // Every tier of one shape, however small.
    let always = EvalOptions::new().with_specialise_from_work(0);
    for (k, &shape) in shapes.iter().enumerate() {
        let batch = one_shape_batch(0x5a9e + k as u64, 48, 70, shape);
        for method in [Method::DeCasteljau, Method::Bernstein] {
            let options = always.with_method(method).with_derivatives(true);
            let generic = engine
                .evaluate(&batch, &options.with_specialised_kernels(false))
                .expect("generic");
            let built = engine.pipelines_built().expect("pipeline count");
            let specialised = engine.evaluate(&batch, &options).expect("specialised");
            // One tier of one shape: one pipeline more.
            assert_eq!(engine.pipelines_built().expect("pipeline count"), built + 1);
            let (worst, worst_d) = check_against_reference(&batch, &specialised, method);
            check_against_reference(&batch, &generic, method);
            let (a, b) = (jet_bits(&specialised), jet_bits(&generic));
            let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
            println!(
                "{shape:?}, {method:?}: worst error/bound {worst:.3} (derivatives {worst_d:.3}); {same} of {} values bit-identical to the generic kernels",
                a.len()
            );
            // Specialising only folds branches and drops unused values, so
            // a compiler that does no more than that (Mesa's software
            // rasterisers) gives the generic kernels' bits, signs of zero
            // included; others may contract the arithmetic differently,
            // within the bounds.
            if engine.adapter_info().device_type == wgpu::DeviceType::Cpu {
                assert_eq!(
                    same,
                    a.len(),
                    "{shape:?} {method:?}: specialised vs generic bits"
                );
            }
        }
    }
    // The default threshold: a small batch runs the generic kernels (built
    // above).
    let batch = one_shape_batch(1, 48, 70, (3, 2, false, false));
    let built = engine.pipelines_built().expect("pipeline count");
    let options = EvalOptions::new().with_derivatives(true);
    engine.evaluate(&batch, &options).expect("evaluation");
    assert_eq!(engine.pipelines_built().expect("pipeline count"), built);
}

/// The tiers of a chunk are specialised separately, so a low tier of one
/// shape may follow, in output order, curves of other tiers, dimensions
/// and odd lengths: its curves' outputs then start at any scalar. The
/// low tier's vec4 stores must still write exactly its own scalars:
/// against the kernels for any shape (bit for bit on lavapipe) and the
/// reference, for every dimension, with odd curves before and between the
/// low-tier curves (2D ones at odd scalars, 4D ones off multiples of 4).
#[test]
fn vec4_stores_write_only_their_own_scalars_after_curves_of_odd_lengths() {
    use rand::{Rng, SeedableRng};
    let Some(shared) = engine() else { return };
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x0dd5);
    let mut push = |batch: &mut CurveBatch, degree: usize, dimension: usize, samples: u32| {
        let coords: Vec<f64> = (0..(degree + 1) * dimension)
            .map(|_| f64::from(rng.random_range(-1.0f32..1.0)))
            .collect();
        batch
            .push_flat(dimension, &coords, None, Sampling::Uniform(samples))
            .expect("generated curves are valid");
    };
    let options = EvalOptions::new()
        .with_specialise_from_work(0)
        .with_derivatives(true);
    for low_dimension in 1..=4 {
        // Degree-4 curves (the medium tier) of 3, 6 or 9 scalars.
        for (odd_dimension, odd_samples) in [(1, 3), (3, 1), (2, 3), (3, 3)] {
            // An engine of its own, whose pipeline count shows that the
            // low tier was specialised.
            let engine = &engine_sharing(shared, &EngineOptions::new(), "engine");
            let mut batch = CurveBatch::new();
            for k in 0..24u32 {
                if k % 5 == 0 {
                    push(&mut batch, 4, odd_dimension, odd_samples);
                }
                push(
                    &mut batch,
                    3,
                    low_dimension,
                    [8, 71, 5, 64, 2, 130][k as usize % 6],
                );
            }
            for method in [Method::DeCasteljau, Method::Bernstein] {
                let options = options.with_method(method);
                let generic = engine
                    .evaluate(&batch, &options.with_specialised_kernels(false))
                    .expect("generic");
                let built = engine.pipelines_built().expect("pipeline count");
                let specialised = engine.evaluate(&batch, &options).expect("specialised");
                let label = format!(
                    "{low_dimension}D low tier after {odd_dimension}D x {odd_samples}, {method:?}"
                );
                assert!(
                    engine.pipelines_built().expect("pipeline count") > built,
                    "{label}: nothing was specialised"
                );
                check_against_reference(&batch, &specialised, method);
                if engine.adapter_info().device_type == wgpu::DeviceType::Cpu {
                    assert_eq!(
                        jet_bits(&specialised),
                        jet_bits(&generic),
                        "{label}: specialised vs generic"
                    );
                }
            }
        }
    }
}

/// Compensated kernels specialised to one curve shape, of the low tier and of the general one (in registers): each shape's check
/// (curves of that shape near a root of multiplicity n, against the
/// compensated bound) passes on llvmpipe, so the shape runs one pipeline
/// more, which meets the compensated bound and, on CPU adapters, gives the
/// generic kernels' bits.
#[test]
fn compensated_kernels_specialised_to_one_shape_meet_their_bound() {
    let Some(shared) = engine() else { return };
    if shared.compensated_arithmetic().is_err() {
        return;
    }
    let engine = &engine_sharing(shared, &EngineOptions::new(), "engine");
    // The low tier's shapes, then the general tier's (in registers,
    // specialised, against the generic kernel's local arrays).
    let shapes = [
        (0, 1, true, false),
        (1, 2, true, true),
        (2, 3, false, true),
        (3, 2, false, false),
        (3, 4, true, true),
        (4, 2, false, false),
        (7, 3, true, true),
        (10, 2, true, false),
        (16, 4, false, true),
        (32, 1, true, true),
    ];
    let options = EvalOptions::new()
        .with_method(Method::CompensatedDeCasteljau)
        .with_derivatives(true)
        .with_specialise_from_work(0);
    for (k, &shape) in shapes.iter().enumerate() {
        let batch = one_shape_batch(0xc5a9 + k as u64, 40, 50, shape);
        let generic = engine
            .evaluate(&batch, &options.with_specialised_kernels(false))
            .expect("generic");
        let built = engine.pipelines_built().expect("pipeline count");
        let specialised = engine.evaluate(&batch, &options).expect("specialised");
        assert_eq!(
            engine.pipelines_built().expect("pipeline count"),
            built + 1,
            "{shape:?}: the shape's check failed, or it was not specialised"
        );
        let (worst, worst_d) = check_within(
            &batch,
            &specialised,
            Method::CompensatedDeCasteljau,
            compensated_bounds,
        );
        println!("{shape:?}: worst error/bound {worst:.3} (derivatives {worst_d:.3})");
        if engine.adapter_info().device_type == wgpu::DeviceType::Cpu {
            assert_eq!(specialised, generic, "{shape:?}: specialised vs generic");
        }
        // Checked once per shape: a second call builds and checks nothing.
        engine.evaluate(&batch, &options).expect("again");
        assert_eq!(engine.pipelines_built().expect("pipeline count"), built + 1);
    }
    // Threads that meet a new shape together check it once: the extra
    // readbacks of their first calls are one check's (positions and
    // derivatives of one chunk).
    let fresh = engine_sharing(shared, &EngineOptions::new(), "engine");
    let batch = one_shape_batch(0xc5af, 40, 50, (2, 2, false, false));
    fresh
        .evaluate(&batch, &options.with_specialised_kernels(false))
        .expect("generic");
    let calls = |threads: usize| {
        let before = fresh.readbacks();
        let start = std::sync::Barrier::new(threads);
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| {
                    start.wait();
                    fresh.evaluate(&batch, &options).expect("concurrent");
                });
            }
        });
        fresh.readbacks() - before
    };
    let first = calls(4);
    let again = calls(4);
    assert_eq!(
        first - again,
        2,
        "first calls {first} readbacks, later {again}"
    );
}

/// An evaluation builds the pipelines of the tiers its chunks have tiles
/// in, no others: cubics wait for no kernel of a higher tier.
#[test]
fn pipelines_are_built_only_for_tiers_with_tiles() {
    let Some(shared) = engine() else { return };
    let fresh = engine_sharing(shared, &EngineOptions::new(), "engine");
    let count = || fresh.pipelines_built().expect("pipeline count");
    let generic = EvalOptions::new().with_specialised_kernels(false);
    let built = |degrees: &[usize]| {
        let before = count();
        let mut batch = CurveBatch::new();
        for (k, &degree) in degrees.iter().enumerate() {
            let coords: Vec<f64> = (0..(degree + 1) * 2)
                .map(|i| ((k * 31 + i) as f64 * 0.37).sin())
                .collect();
            batch
                .push_flat(2, &coords, None, Sampling::Uniform(40))
                .expect("a valid curve");
        }
        let out = fresh.evaluate(&batch, &generic).expect("evaluate");
        check_against_reference(&batch, &out, Method::DeCasteljau);
        count() - before
    };
    assert_eq!(built(&[3, 1]), 1, "low tier only");
    assert_eq!(built(&[2]), 0, "built already");
    assert_eq!(built(&[20]), 1, "general tier");
    assert_eq!(built(&[5, 10, 0]), 2, "medium and high tiers");
    assert_eq!(built(&[7, 12, 31, 3]), 0, "every tier built");
}

/// An engine keeps at most `max_pipelines` pipelines: evaluating more
/// shapes than that drops the least recently used, a dropped shape is
/// built again when it returns, and every result keeps its bits.
#[test]
fn pipelines_past_the_cap_are_dropped_least_recent_first() {
    let Some(shared) = engine() else { return };
    let cap = 3;
    let count = |e: &Engine| {
        (
            e.pipelines_built().expect("pipeline count"),
            e.pipelines_kept().expect("pipeline count"),
        )
    };
    let shapes = [
        (2, 2, false, false),
        (3, 3, true, false),
        (5, 1, false, true),
        (6, 2, true, true),
        (1, 4, false, false),
    ];
    let batches: Vec<CurveBatch> = shapes
        .iter()
        .enumerate()
        .map(|(k, &shape)| one_shape_batch(0xcafe + k as u64, 20, 33, shape))
        .collect();
    let (capped, expected) = capped_engine_and_expected_bits(shared, cap, &batches);
    let options = EvalOptions::new().with_specialise_from_work(0);
    for (k, batch) in batches.iter().enumerate() {
        let out = capped.evaluate(batch, &options).expect("capped");
        assert_eq!(position_bits(&out), expected[k], "shape {k}");
        assert_eq!(count(&capped), (k + 1, (k + 1).min(cap)), "after shape {k}");
    }
    // The last three are kept: the newest evaluates without a build, the
    // first was dropped and is built again (dropping the least recent).
    let last = batches.len() - 1;
    capped.evaluate(&batches[last], &options).expect("kept");
    assert_eq!(count(&capped), (batches.len(), cap));
    let again = capped.evaluate(&batches[0], &options).expect("rebuilt");
    assert_eq!(position_bits(&again), expected[0]);
    assert_eq!(count(&capped), (batches.len() + 1, cap));
    capped
        .evaluate(&batches[last], &options)
        .expect("still kept");
    assert_eq!(count(&capped), (batches.len() + 1, cap));
}

/// Threads sharing an engine whose cap is below the shapes they evaluate:
/// pipelines are built with the cache unlocked, so threads that miss one
/// key at once may both build it; each call must still get its own bits
/// and the cache must stay within its cap.
#[test]
fn threads_sharing_a_capped_engine_get_their_own_bits() {
    let Some(shared) = engine() else { return };
    let cap = 4;
    let batches: Vec<CurveBatch> = (0..9)
        .map(|k| {
            let shape = (k % 7, 1 + k % 4, k % 2 == 0, k % 3 == 0);
            one_shape_batch(0xbeef + k as u64, 12, 21, shape)
        })
        .collect();
    let (capped, expected) = capped_engine_and_expected_bits(shared, cap, &batches);
    let options = EvalOptions::new().with_specialise_from_work(0);
    std::thread::scope(|scope| {
        for thread in 0..3 {
            let (capped, batches, expected) = (&capped, &batches, &expected);
            scope.spawn(move || {
                for round in 0..2 {
                    for k in (0..batches.len()).map(|i| (i + 3 * thread) % batches.len()) {
                        let out = capped.evaluate(&batches[k], &options).expect("capped");
                        assert_eq!(
                            position_bits(&out),
                            expected[k],
                            "thread {thread}, round {round}, batch {k}"
                        );
                    }
                }
            });
        }
    });
    let kept = capped.pipelines_kept().expect("pipeline count");
    assert!(kept <= cap, "{kept} kept");
    assert!(capped.pipelines_built().expect("pipeline count") >= batches.len());
}

/// An engine on `shared`'s device that keeps at most `cap` pipelines, and
/// the position bits of each of `batches` from `shared` (uncapped), every
/// tier specialised to the batch's shape.
fn capped_engine_and_expected_bits(
    shared: &Engine,
    cap: usize,
    batches: &[CurveBatch],
) -> (Engine, Vec<Vec<u32>>) {
    let capped = engine_sharing(
        shared,
        &EngineOptions::new().with_max_pipelines(cap),
        "capped engine",
    );
    let options = EvalOptions::new().with_specialise_from_work(0);
    let expected = batches
        .iter()
        .map(|b| position_bits(&shared.evaluate(b, &options).expect("uncapped")))
        .collect();
    (capped, expected)
}

/// The bits of every position, then of every derivative.
fn jet_bits(e: &Evaluated<f32>) -> Vec<u32> {
    let derivatives = e.derivatives().unwrap_or_default();
    e.positions()
        .iter()
        .chain(derivatives)
        .map(|x| x.to_bits())
        .collect()
}

fn position_bits(e: &Evaluated<f32>) -> Vec<u32> {
    e.positions().iter().map(|x| x.to_bits()).collect()
}

/// `curves` random curves of one shape `(degree, dimension, rational,
/// explicit parameters)` with `samples` uniform samples, or as many random
/// explicit parameters.
fn one_shape_batch(
    seed: u64,
    curves: usize,
    samples: usize,
    (degree, dimension, rational, explicit): (usize, usize, bool, bool),
) -> CurveBatch {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut batch = CurveBatch::new();
    for _ in 0..curves {
        let coords: Vec<f64> = (0..(degree + 1) * dimension)
            .map(|_| f64::from(rng.random_range(-1.0f32..1.0)))
            .collect();
        let weights: Vec<f64> = (0..=degree)
            .map(|_| f64::from(rng.random_range(0.25f32..4.0)))
            .collect();
        let params: Vec<f64> = (0..samples)
            .map(|_| f64::from(rng.random_range(0.0f32..=1.0)))
            .collect();
        let sampling = if explicit {
            Sampling::Params(&params)
        } else {
            Sampling::Uniform(samples as u32)
        };
        batch
            .push_flat(
                dimension,
                &coords,
                rational.then_some(&weights[..]),
                sampling,
            )
            .expect("generated curves are valid");
    }
    batch
}
