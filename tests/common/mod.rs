//! Shared by the integration tests: one GPU engine per test binary, seeded
//! random batches, and the f32 error bounds of NUMERICS (derived below).
#![allow(dead_code)]

pub mod surface;

use std::sync::OnceLock;

use gputess::gpu::{kernel_parameter, Engine};
use gputess::{CurveBatch, Sampling};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The engine shared by every test of this binary (lavapipe slows down
/// when several devices compete). `None` means no adapter: the test then
/// says loudly that it skipped, unless `GPUTESS_REQUIRE_GPU=1`, which turns
/// a missing adapter into a failure.
pub fn engine() -> Option<&'static Engine> {
    static ENGINE: OnceLock<Option<Engine>> = OnceLock::new();
    ENGINE
        .get_or_init(|| match Engine::new() {
            Ok(engine) => {
                eprintln!("GPU tests run on {}", engine.describe());
                Some(engine)
            }
            Err(e) => {
                assert!(
                    !gpu_required(std::env::var("GPUTESS_REQUIRE_GPU").ok().as_deref()),
                    "GPUTESS_REQUIRE_GPU is set but there is no GPU adapter: {e}"
                );
                eprintln!("SKIPPED: no GPU adapter ({e})");
                None
            }
        })
        .as_ref()
}

/// An engine on the shared device with other options.
pub fn engine_with(engine: &Engine, options: &gputess::gpu::EngineOptions) -> Engine {
    Engine::from_device(
        engine.adapter_info().clone(),
        engine.device().clone(),
        engine.queue().clone(),
        options,
    )
    .unwrap()
}

/// Whether `GPUTESS_REQUIRE_GPU` asks for a GPU: `1`, `true` or `yes`
/// (any case).
pub fn gpu_required(value: Option<&str>) -> bool {
    value.is_some_and(|v| ["1", "true", "yes"].contains(&v.trim().to_ascii_lowercase().as_str()))
}

#[test]
fn require_gpu_accepts_the_usual_spellings() {
    for yes in ["1", "true", "TRUE", "yes", " Yes "] {
        assert!(gpu_required(Some(yes)), "{yes:?}");
    }
    for no in [None, Some(""), Some("0"), Some("false"), Some("no")] {
        assert!(!gpu_required(no), "{no:?}");
    }
}

/// A value that is exactly representable in f32, so the reference and the
/// kernels see the same input.
pub fn f32_exact(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    f64::from(rng.random_range(lo..hi) as f32)
}

/// A random batch: `curves` curves with degree `0..=max_degree`, dimension
/// 1..=4, half of them rational, half sampled uniformly (1 to `max_samples`
/// samples) and half at explicit parameters (endpoints included).
pub fn random_batch(seed: u64, curves: usize, max_degree: usize, max_samples: u32) -> CurveBatch {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut batch = CurveBatch::new();
    for _ in 0..curves {
        let degree = rng.random_range(0..=max_degree);
        let dimension = rng.random_range(1..=4);
        // Magnitudes from 1e-3 to 1e3, so the bounds are tested in scale.
        let scale = 10f64.powf(rng.random_range(-3.0..3.0));
        let coords: Vec<f64> = (0..(degree + 1) * dimension)
            .map(|_| f32_exact(&mut rng, -scale, scale))
            .collect();
        let weights: Vec<f64> = (0..=degree)
            .map(|_| f32_exact(&mut rng, 0.1, 10.0))
            .collect();
        let rational = rng.random_bool(0.5);
        let samples = rng.random_range(1..=max_samples);
        let params: Vec<f64> = (0..samples)
            .map(|k| match k {
                0 => 0.0,
                1 => 1.0,
                _ => f32_exact(&mut rng, 0.0, 1.0),
            })
            .collect();
        push_sampled(
            &mut rng,
            &mut batch,
            dimension,
            &coords,
            rational.then_some(&weights[..]),
            &params,
        );
    }
    batch
}

/// Adds a generated curve, sampled uniformly (as many samples as
/// `params` holds) or at `params`, either way with even odds.
fn push_sampled(
    rng: &mut StdRng,
    batch: &mut CurveBatch,
    dimension: usize,
    coords: &[f64],
    weights: Option<&[f64]>,
    params: &[f64],
) {
    let sampling = if rng.random_bool(0.5) {
        Sampling::Uniform(params.len() as u32)
    } else {
        Sampling::Params(params)
    };
    batch
        .push_flat(dimension, coords, weights, sampling)
        .expect("generated curves are valid");
}

/// The parameter the kernels evaluate sample `j` of curve `i` at: the
/// explicit value, or the f32 uniform parameter (exactly reproducible on
/// the host, since f32 multiplication is correctly rounded).
pub fn kernel_t(batch: &CurveBatch, i: usize, j: usize) -> f64 {
    match batch.explicit_params(i) {
        Some(p) => p[j],
        None => f64::from(kernel_parameter(j as u32, batch.samples(i) as u32)),
    }
}

/// `batch` with every curve sampled explicitly at the parameters the
/// kernels use (uniform ones are rounded to f32 there), so that
/// `cpu::evaluate` gives the reference at exactly those parameters.
pub fn at_kernel_parameters(batch: &CurveBatch) -> CurveBatch {
    with_parameters(batch, |i, j| kernel_t(batch, i, j))
}

/// The parameter the f64 kernels evaluate sample `j` of curve `i` at:
/// the explicit value, or `gputess::gpu::kernel_parameter_f64`.
pub fn kernel_t_f64(batch: &CurveBatch, i: usize, j: usize) -> f64 {
    match batch.explicit_params(i) {
        Some(p) => p[j],
        None => gputess::gpu::kernel_parameter_f64(j as u32, batch.samples(i) as u32),
    }
}

/// [`at_kernel_parameters`] for the f64 kernels.
pub fn at_f64_kernel_parameters(batch: &CurveBatch) -> CurveBatch {
    with_parameters(batch, |i, j| kernel_t_f64(batch, i, j))
}

/// `batch`'s curves at the explicit parameters `t(i, j)`, one per sample.
fn with_parameters(batch: &CurveBatch, t: impl Fn(usize, usize) -> f64) -> CurveBatch {
    let mut out = CurveBatch::new();
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        let params: Vec<f64> = (0..batch.samples(i)).map(|j| t(i, j)).collect();
        out.push_flat(
            curve.dimension(),
            curve.coords(),
            curve.weights(),
            Sampling::Params(&params),
        )
        .expect("a valid batch stays valid");
    }
    out
}

/// The bounds of `gputess::gpu::accuracy` (derived in its docs) for
/// curve `i` of `batch` at `t`: (positions, derivatives).
pub fn error_bounds(batch: &CurveBatch, i: usize, t: f64) -> (Vec<f64>, Vec<f64>) {
    let bounds = gputess::gpu::accuracy::error_bounds(&batch.curve(i), t);
    (bounds.position, bounds.derivative)
}

/// `m 2^k` for an f32 mantissa `m` in `[1, 2)` with a random sign: exact in
/// f64 (and in f32 when `-149 <= k <= 127`), so the reference and the
/// kernels see the same value.
fn signed_power(rng: &mut StdRng, k: i32) -> f64 {
    let m = f32_exact(rng, 1.0, 2.0);
    let sign = if rng.random_bool(0.5) { -1.0 } else { 1.0 };
    sign * m * 2f64.powi(k / 2) * 2f64.powi(k - k / 2)
}

/// A batch at the limits of the GPU path: every curve has its own
/// magnitude, from `2^-149` (f32 subnormals) to `2^120` (1.3e36), and its
/// coordinates spread over 30 orders of magnitude below its largest (some
/// exactly 0); weights anywhere from `2^-1000` to `2^1000` with a ratio up
/// to `2^40` within a curve; explicit parameters include values next to 0
/// and 1. Rational curves stay below `2^40` so that their derivatives
/// (up to `n (max w / min w)^2` times the coordinates) fit in f32.
pub fn extreme_batch(seed: u64, curves: usize, max_degree: usize, max_samples: u32) -> CurveBatch {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut batch = CurveBatch::new();
    for _ in 0..curves {
        let degree = rng.random_range(0..=max_degree);
        let dimension = rng.random_range(1..=4);
        let rational = rng.random_bool(0.5);
        let top = if rational {
            rng.random_range(-149..=40)
        } else {
            rng.random_range(-149..=120)
        };
        let coords: Vec<f64> = (0..(degree + 1) * dimension)
            .map(|_| match rng.random_range(0..10) {
                0 => 0.0,
                1..=4 => signed_power(&mut rng, top - 1),
                _ => {
                    let k = (top - rng.random_range(0..100)).max(-149);
                    signed_power(&mut rng, k)
                }
            })
            .collect();
        let weight_top = rng.random_range(-1000..=1000);
        let weights: Vec<f64> = (0..=degree)
            .map(|_| {
                let k = weight_top - rng.random_range(0..40);
                signed_power(&mut rng, k).abs()
            })
            .collect();
        let samples = rng.random_range(1..=max_samples);
        let params: Vec<f64> = (0..samples)
            .map(|k| match k {
                0 => 0.0,
                1 => 1.0,
                2 => f64::from(f32::MIN_POSITIVE) * 4.0,
                3 => 1.0 - f64::from(f32::EPSILON) / 2.0,
                4 => 1e-30f32.into(),
                _ => f32_exact(&mut rng, 0.0, 1.0),
            })
            .collect();
        push_sampled(
            &mut rng,
            &mut batch,
            dimension,
            &coords,
            rational.then_some(&weights[..]),
            &params,
        );
    }
    batch
}

/// Curves near multiple roots: the Bernstein coefficients of
/// `scale (t - r)^n` rounded to f32 (in 2D the second coordinate is a
/// well-conditioned line), at `samples` f32 parameters within 0.01 of `r`.
/// Plain evaluation there loses almost every digit; compensated keeps
/// about twice f32's.
pub fn ill_conditioned_batch(
    seed: u64,
    curves: usize,
    max_degree: usize,
    samples: usize,
) -> CurveBatch {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut batch = CurveBatch::new();
    for _ in 0..curves {
        let n = rng.random_range(2..=max_degree);
        let r = f32_exact(&mut rng, 0.3, 0.7);
        let scale = 2f64.powi(rng.random_range(-10..10));
        let dimension = rng.random_range(1..=2);
        let mut coords = Vec::new();
        for i in 0..=n {
            let c = scale * (-r).powi((n - i) as i32) * (1.0 - r).powi(i as i32);
            coords.push(f64::from(c as f32));
            if dimension == 2 {
                coords.push(f64::from((i as f64 / n as f64) as f32));
            }
        }
        let params: Vec<f64> = (0..samples)
            .map(|_| f64::from((r + rng.random_range(-0.01..0.01)) as f32))
            .collect();
        batch
            .push_flat(dimension, &coords, None, Sampling::Params(&params))
            .expect("valid curve");
    }
    batch
}

/// `batch` with every parameter rounded to f32 (what the fast CPU
/// backend's f32 paths evaluate at), sampled explicitly.
pub fn at_f32_parameters(batch: &CurveBatch) -> CurveBatch {
    with_parameters(batch, |i, j| f64::from(batch.parameter(i, j) as f32))
}
