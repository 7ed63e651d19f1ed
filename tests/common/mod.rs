//! Shared by the integration tests: one GPU engine per test binary, seeded
//! random batches, and the f32 error bounds of NUMERICS (derived below).
#![allow(dead_code)]

use std::sync::OnceLock;

use gputess::gpu::{kernel_parameter, Engine};
use gputess::{curve::bernstein, CurveBatch, Sampling};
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
                    std::env::var("GPUTESS_REQUIRE_GPU").as_deref() != Ok("1"),
                    "GPUTESS_REQUIRE_GPU=1 but no GPU adapter: {e}"
                );
                eprintln!("SKIPPED: no GPU adapter ({e})");
                None
            }
        })
        .as_ref()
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
        let sampling = if rng.random_bool(0.5) {
            Sampling::Uniform(samples)
        } else {
            Sampling::Params(&params)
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

/// The parameter the kernels evaluate sample `j` of curve `i` at: the
/// explicit value, or the f32 uniform parameter (exactly reproducible on
/// the host, since f32 multiplication is correctly rounded).
pub fn kernel_t(batch: &CurveBatch, i: usize, j: usize) -> f64 {
    match batch.explicit_params(i) {
        Some(p) => p[j],
        None => f64::from(kernel_parameter(j as u32, batch.samples(i) as u32)),
    }
}

/// Unit roundoff of f32.
pub const U: f64 = 1.0 / 16_777_216.0;

/// `gamma_k = k u / (1 - k u)`.
pub fn gamma(k: usize) -> f64 {
    let ku = k as f64 * U;
    ku / (1.0 - ku)
}

/// The rounding count every kernel stays under for degree `n`, per term
/// of `S` below.
///
/// de Casteljau (all tiers): each of the `n` levels rounds `b_i (1-t)`,
/// `b_{i+1} t` and their sum, and `1 - t` itself once: at most `3n` per path
/// from `P_i` to the result.
///
/// Bernstein, degrees 0..=3 (the basis written out): `t^i (1-t)^(n-i)` and
/// the binomial take at most `n + 2` products, `1 - t` one more, then the
/// product with the point and `n` additions: at most `2n + 4`.
///
/// Bernstein, degrees 4..=32 (nested: `h_i = h_{i-1} (1-t) + q_i t^i`,
/// `q_i = C(n,i) P_i`): term `i` takes 1 for `q_i`, `i - 1` for `t^i`, 1 for
/// the product, 1 for its addition, then `n - i` products with `1 - t`
/// (plus the rounding of `1 - t` in each) and `n - i` additions:
/// `3 + i + 3 (n - i) <= 3n + 3`.
///
/// Rational curves add one for `w_i P_i`, binomials above row 26 one for
/// their rounding to f32. `3n + 6` covers every case.
pub fn rounding_count(n: usize) -> usize {
    3 * n + 6
}

/// Componentwise bounds on |gpu - exact| for the position and the first
/// derivative of curve `i` at `t`, from the f32 analysis above:
///
/// - polynomial: `|dC| <= g S` with `S = sum |P_i| B_{i,n}(t)`, and
///   `|dC'| <= n g (S0 + S1) + 2u |C'|` with `S0`, `S1` the sums of the two
///   end points of each leg against `B_{i,n-1}(t)` (the difference and the
///   scaling by `n` round once each);
/// - rational: the same for the homogeneous `N`, `W`, `N'`, `W'`, carried
///   through `R = N / W` (division within 2.5 ulp <= 5u) and the quotient
///   rule `R' = (N' - R W') / W` to first order.
pub fn error_bounds(batch: &CurveBatch, i: usize, t: f64) -> (Vec<f64>, Vec<f64>) {
    let curve = batch.curve(i);
    let n = curve.degree();
    let d = curve.dimension();
    let g = gamma(rounding_count(n));
    let w = |k: usize| curve.weight(k);
    let b = |k: usize| bernstein(k, n, t);
    let b1 = |k: usize| if n == 0 { 0.0 } else { bernstein(k, n - 1, t) };
    // Sums over homogeneous components: `value(k)` is h_k for one lane.
    let sums = |value: &dyn Fn(usize) -> f64| {
        let s: f64 = (0..=n).map(|k| value(k).abs() * b(k)).sum();
        let exact: f64 = (0..=n).map(|k| value(k) * b(k)).sum();
        let s_legs: f64 = (0..n)
            .map(|k| (value(k).abs() + value(k + 1).abs()) * b1(k))
            .sum();
        let derivative: f64 = (0..n)
            .map(|k| n as f64 * (value(k + 1) - value(k)) * b1(k))
            .sum();
        let err = g * s;
        let err_d = n as f64 * g * s_legs + 2.0 * U * derivative.abs();
        (exact, err, derivative, err_d)
    };
    let mut position_bounds = Vec::with_capacity(d);
    let mut derivative_bounds = Vec::with_capacity(d);
    let (weight, e_weight, weight_d, e_weight_d) = sums(&|k| w(k));
    for c in 0..d {
        let h = |k: usize| {
            let p = curve.point(k)[c];
            if curve.is_rational() {
                w(k) * p
            } else {
                p
            }
        };
        let (num, e_num, num_d, e_num_d) = sums(&h);
        if curve.is_rational() {
            let r = num / weight;
            let r_d = (num_d - r * weight_d) / weight;
            let e_r = (e_num + r.abs() * e_weight) / weight + 6.0 * U * r.abs();
            let e_r_d = (e_num_d + e_r * weight_d.abs() + r.abs() * e_weight_d) / weight
                + (2.0 * U * r.abs() * weight_d.abs() + U * num_d.abs()) / weight
                + 6.0 * U * r_d.abs();
            position_bounds.push(e_r);
            derivative_bounds.push(e_r_d);
        } else {
            position_bounds.push(e_num);
            derivative_bounds.push(e_num_d);
        }
    }
    (position_bounds, derivative_bounds)
}
