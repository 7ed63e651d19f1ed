//! What the f32 kernels guarantee: componentwise error bounds for every
//! position and derivative they write, derived here once. The GPU-vs-CPU
//! tests assert exactly these bounds.
//!
//! # Model
//! Let `u = 2^-24` (f32's unit roundoff), `lambda = 2^-126` (its smallest
//! normal number) and `gamma_k = k u / (1 - k u)`. Every f32 operation of
//! the kernels obeys `fl(x op y) = (x op y)(1 + d) + e` with `|d| <= u` and
//! `|e| <= lambda` (the `e` covers results that software rasterisers flush
//! to zero; there is no fused multiply-add on them, so none is assumed).
//! Division is within 2.5 ulp, i.e. `|d| <= 5u`. The bounds are stated for
//! the inputs the kernels see: coordinates, weights and parameters rounded
//! to f32 (add `u S` for the rounding of f64 inputs).
//!
//! Every curve is scaled first ([`KernelScaling`](super::pack::KernelScaling)): the kernel evaluates
//! the curve with coordinates `x 2^-a` and weights `w 2^-b`, both at most 1
//! in magnitude, then multiplies by `2^a`. Scaling by powers of two is
//! exact, so the bounds below hold in the scaled units and are multiplied
//! by `2^a`; only the absolute terms (the `lambda`s) do not scale away.
//!
//! # Positions of a polynomial curve of degree `n`
//! `|fl(C(t)) - C(t)| <= gamma_k S + 2^a A + lambda`, with
//! `S = sum_i |P_i| B_{i,n}(t)` and `k = 3n + 6`:
//! - **de Casteljau** (all tiers): each of the `n` levels rounds `(1-t) b_i`,
//!   `t b_{i+1}` and their sum, and `1 - t` rounds once: at most `3n`
//!   relative errors on every path from `P_i` to the result (Mainar and
//!   Peña's backward-stability argument).
//! - **Bernstein, degrees 0 to 3** (basis written out): `t^i (1-t)^(n-i)`
//!   and the binomial take at most `n + 2` products, `1 - t` one more, then
//!   the product with the point and `n` additions: at most `2n + 4`.
//! - **Bernstein, degrees 4 to 32** (nested, `h_i = h_{i-1} (1-t) + q_i t^i`
//!   with `q_i = C(n, i) P_i`): term `i` takes 1 for `q_i`, `i - 1` for `t^i`,
//!   1 for the product and 1 for its addition, then `n - i` products with
//!   `1 - t` (whose own rounding counts once more each) and `n - i`
//!   additions: `3 + i + 3 (n - i) <= 3n + 3`.
//! - Rational curves add one for `w_i P_i`; binomials above row 26 add one
//!   for their rounding to f32. `3n + 6` covers every case.
//!
//! The absolute term `A` (scaled units) collects the flushes to zero:
//! inside the kernels at most `(n + 3) 2^(n+1) lambda` (every operand is at
//! most `C(n, i) <= 2^n` in magnitude, and the terms the nested Bernstein
//! sum carries add up to `2^(n-1) (n + 2)` lost `lambda`s; de Casteljau's
//! convex combinations lose at most `3n lambda`), plus `lambda` for the
//! coordinates flushed on upload, `lambda` for a flushed product `w_i P_i`
//! and `2n lambda` for an explicit parameter flushed to 0. The final
//! `lambda` is the output's own flush when `C(t)` is below f32's normal
//! range. For any curve whose values stay above `2^-126` of its largest
//! coordinate the `lambda` terms are below `2^-100` of that coordinate.
//!
//! # Derivatives
//! `C'(t) = n sum_i (P_{i+1} - P_i) B_{i,n-1}(t)`: both kernels form it from
//! the second-to-last de Casteljau level or the differences, so
//! `|fl(C') - C'| <= n gamma_k S_1 + 2u |C'| + 2^a A' + lambda`, with
//! `S_1 = sum_i (|P_i| + |P_{i+1}|) B_{i,n-1}(t)` (the difference and the
//! scaling by `n` round once each) and
//! `A' = n (n + 3) 2^(n+2) lambda + (4n^2 + 4n + 2) lambda`.
//!
//! # Rational curves
//! `R = N / W` with `N = sum w_i P_i B_i`, `W = sum w_i B_i`: `N`, `W`, `N'`
//! and `W'` are polynomial curves in homogeneous coordinates with errors
//! `e_N`, `e_W`, `e_N'`, `e_W'` as above. To first order in `u`:
//! - `fl(N / W)` (with `fl(W) = W + eps_W`) is off by
//!   `e_R = (e_N + |R| e_W) / W + 6u |R|` (5u for the division, u for the
//!   second-order remainder);
//! - `R' = (N' - R W') / W` is computed as `fl(fl(N' - fl(fl(R) W')) / fl(W))`:
//!   the numerator is off by `e_N' + |R| e_W' + |W'| e_R + u |R W'| + u |W R'|`
//!   (the errors of each operand, then the product's and the subtraction's
//!   roundings), and dividing by the computed `W` instead of `W` adds
//!   `|R'| e_W / W`, the division itself `5u |R'|`:
//!   `e_R' = (e_N' + |R| e_W' + |W'| e_R + u |R W'| + u |W R'|) / W
//!   + |R'| e_W / W + 6u |R'|`.
//!
//! Weights are scaled into `[2^-41, 1]` (their ratio is at most
//! [`GPU_MAX_WEIGHT_RATIO`]), so `W >= 2^-41` and dividing the `lambda` terms
//! by `W` keeps them below `2^-60` of the curve's size.

use super::pack::GPU_MAX_WEIGHT_RATIO;
use crate::cpu::fast::FastScalar;
use crate::curve::{bernstein, BezierView};
use crate::scale::scale_by_power_of_two;

/// Unit roundoff of f32, `2^-24`.
pub const UNIT_ROUNDOFF: f64 = 1.0 / 16_777_216.0;

/// The smallest normal f32, `2^-126`: the most a flush to zero can lose.
pub const SMALLEST_NORMAL: f64 = f32::MIN_POSITIVE as f64;

/// `gamma_k = k u / (1 - k u)`.
///
/// ```
/// use gputess::gpu::accuracy::{gamma, UNIT_ROUNDOFF};
/// assert!(gamma(3) > 3.0 * UNIT_ROUNDOFF && gamma(3) < 3.0001 * UNIT_ROUNDOFF);
/// ```
#[must_use]
pub fn gamma(k: usize) -> f64 {
    let ku = k as f64 * UNIT_ROUNDOFF;
    ku / (1.0 - ku)
}

/// The relative roundings every kernel stays under at degree `n`: `3n + 6`
/// (see the module docs for the count of each kernel).
#[must_use]
pub const fn rounding_count(n: usize) -> usize {
    3 * n + 6
}

/// The bound on the flushes to zero of a position, in scaled units (the
/// module docs' `A`).
fn flush_term(n: usize) -> f64 {
    let n_f = n as f64;
    ((n_f + 3.0) * 2f64.powi(n as i32 + 1) + 2.0 * n_f + 2.0) * SMALLEST_NORMAL
}

/// The bound on the flushes to zero of a derivative, in scaled units (`A'`).
fn flush_term_derivative(n: usize) -> f64 {
    let n_f = n as f64;
    (n_f * (n_f + 3.0) * 2f64.powi(n as i32 + 2) + 4.0 * n_f * n_f + 4.0 * n_f + 2.0)
        * SMALLEST_NORMAL
}

/// Componentwise bounds on `|gpu - exact|` at one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorBounds {
    /// One bound per coordinate of `C(t)`.
    pub position: Vec<f64>,
    /// One bound per coordinate of `C'(t)`.
    pub derivative: Vec<f64>,
}

/// One homogeneous lane (a coordinate of `w_i P_i`, or the weights) of a
/// scaled curve at `t`: its value, its derivative, and their bounds.
struct Lane {
    value: f64,
    derivative: f64,
    error: f64,
    derivative_error: f64,
}

/// The unit roundoff and smallest normal of one precision, and the
/// flush terms they give.
#[derive(Clone, Copy)]
struct Units {
    roundoff: f64,
    smallest_normal: f64,
}

impl Units {
    fn gamma(self, k: usize) -> f64 {
        let ku = k as f64 * self.roundoff;
        ku / (1.0 - ku)
    }
}

/// How the lanes were evaluated.
#[derive(Clone, Copy, PartialEq)]
enum Evaluation {
    /// Plain arithmetic, at most `3n + 6` roundings per path.
    Plain,
    /// Compensated de Casteljau.
    Compensated,
}

fn lane(
    n: usize,
    t: f64,
    units: Units,
    evaluation: Evaluation,
    value: &dyn Fn(usize) -> f64,
) -> Lane {
    let mut lane = plain_lane(n, t, units, value);
    if evaluation == Evaluation::Compensated {
        // Jiang et al. 2010: |C - result| <= u |C| + 2 gamma_{3n}^2 S; the
        // derivative n ((b_1 + e_1) - (b_0 + e_0)) from level n - 1 adds
        // (u + 2 gamma_{3n}^2) S_k for each compensated b_k + e_k, then a
        // rounding for the difference and one for the product with n.
        let g2 = 2.0 * units.gamma(3 * n).powi(2);
        let flush = units.smallest_normal / SMALLEST_NORMAL;
        let magnitude: f64 = (0..=n).map(|k| value(k).abs() * bernstein(k, n, t)).sum();
        let legs: f64 = (0..n)
            .map(|k| (value(k).abs() + value(k + 1).abs()) * bernstein(k, n - 1, t))
            .sum();
        lane.error = units.roundoff * lane.value.abs() + g2 * magnitude + flush_term(n) * flush;
        lane.derivative_error = n as f64 * (units.roundoff + g2) * legs
            + 2.0 * units.roundoff * lane.derivative.abs()
            + flush_term_derivative(n) * flush;
    }
    lane
}

fn plain_lane(n: usize, t: f64, units: Units, value: &dyn Fn(usize) -> f64) -> Lane {
    let g = units.gamma(rounding_count(n));
    let b = |k: usize| bernstein(k, n, t);
    let b1 = |k: usize| if n == 0 { 0.0 } else { bernstein(k, n - 1, t) };
    let magnitude: f64 = (0..=n).map(|k| value(k).abs() * b(k)).sum();
    let exact: f64 = (0..=n).map(|k| value(k) * b(k)).sum();
    let legs: f64 = (0..n)
        .map(|k| (value(k).abs() + value(k + 1).abs()) * b1(k))
        .sum();
    let derivative: f64 = (0..n)
        .map(|k| n as f64 * (value(k + 1) - value(k)) * b1(k))
        .sum();
    let flush = units.smallest_normal / SMALLEST_NORMAL;
    Lane {
        value: exact,
        derivative,
        error: g * magnitude + flush_term(n) * flush,
        derivative_error: n as f64 * g * legs
            + 2.0 * units.roundoff * derivative.abs()
            + flush_term_derivative(n) * flush,
    }
}

/// The bounds the GPU kernels (either method, any tier) meet for `curve`
/// at the f32 parameter `t`, derived in the module docs. The fast CPU
/// backend's f32 path meets them too, with fewer roundings
/// ([`crate::cpu::fast`]).
///
/// ```
/// use gputess::{gpu::accuracy::{error_bounds, UNIT_ROUNDOFF}, BezierCurve};
/// let cubic = BezierCurve::new(1, vec![0.0, 1.0, 3.0, 2.0]).unwrap();
/// let bounds = error_bounds(&cubic.view(), 0.5);
/// // gamma_15 times S = (0 + 3 + 9 + 2) / 8 at t = 1/2.
/// assert!((bounds.position[0] / (15.0 * UNIT_ROUNDOFF * 1.75) - 1.0).abs() < 1e-5);
/// ```
#[must_use]
pub fn error_bounds(curve: &BezierView<'_>, t: f64) -> ErrorBounds {
    error_bounds_in::<f32>(curve, t)
}

/// [`error_bounds`] for an evaluation in `S` with the same operations and
/// the same power-of-two scaling (the exponent clamped to `S`'s range):
/// `S = f32` gives the kernels' bounds, `S = f64` the fast CPU backend's
/// f64 bounds.
#[must_use]
pub fn error_bounds_in<S: FastScalar>(curve: &BezierView<'_>, t: f64) -> ErrorBounds {
    bounds_of::<S>(curve, t, Evaluation::Plain)
}

/// The bounds the GPU's f64 kernels ([`crate::gpu::Engine::evaluate_f64`])
/// meet for `curve` at the f64 parameter `t`: the operations and roundings
/// of the f32 kernels' general tier, in f64 (`u = 2^-53`, flushes below
/// `2^-1022`), with the scaling exponent clamped to `[-126, 127]` as the
/// kernels' headers hold it.
///
/// ```
/// use gputess::{gpu::accuracy::{error_bounds, error_bounds_f64_kernels}, BezierCurve};
/// let cubic = BezierCurve::new(1, vec![0.0, 1.0, 3.0, 2.0]).unwrap();
/// let ratio = error_bounds(&cubic.view(), 0.5).position[0]
///     / error_bounds_f64_kernels(&cubic.view(), 0.5).position[0];
/// assert!((ratio / 2f64.powi(29) - 1.0).abs() < 1e-5); // 2^-24 against 2^-53
/// ```
#[must_use]
pub fn error_bounds_f64_kernels(curve: &BezierView<'_>, t: f64) -> ErrorBounds {
    bounds_with::<f64>(
        curve,
        t,
        Evaluation::Plain,
        <f32 as FastScalar>::EXPONENT_RANGE,
    )
}

/// The bounds of [`crate::Method::CompensatedDeCasteljau`] in f32 (GPU
/// kernels and the fast CPU backend alike), on the inputs the kernels see,
/// at the f32 parameter `t`: per homogeneous lane
/// `u |C(t)| + 2 gamma_{3n}^2 sum |P_i| B_i(t)` (Jiang et al. 2010) plus
/// the absolute flush terms of [`error_bounds`]; derivatives
/// `n (u + 2 gamma_{3n}^2) S_1 + 2u |C'|`; rational curves compose these as
/// the module docs do for plain evaluation.
///
/// ```
/// use gputess::{gpu::accuracy::{compensated_bounds, error_bounds}, BezierCurve};
/// let cubic = BezierCurve::new(1, vec![1.0, -1.0, 1.0, -1.0]).unwrap();
/// // Near a root the compensated bound is far below the plain one.
/// let t = 0.5;
/// assert!(compensated_bounds(&cubic.view(), t).position[0] < 1e-6 * error_bounds(&cubic.view(), t).position[0]);
/// ```
#[must_use]
pub fn compensated_bounds(curve: &BezierView<'_>, t: f64) -> ErrorBounds {
    bounds_of::<f32>(curve, t, Evaluation::Compensated)
}

fn bounds_of<S: FastScalar>(curve: &BezierView<'_>, t: f64, evaluation: Evaluation) -> ErrorBounds {
    bounds_with::<S>(curve, t, evaluation, S::EXPONENT_RANGE)
}

/// [`bounds_of`] with the scaling exponent clamped to `(lo, hi)`.
fn bounds_with<S: FastScalar>(
    curve: &BezierView<'_>,
    t: f64,
    evaluation: Evaluation,
    (lo, hi): (i32, i32),
) -> ErrorBounds {
    let n = curve.degree();
    let d = curve.dimension();
    let a = crate::scale::largest_exponent(curve.coords()).clamp(lo, hi);
    let b = curve.weights().map_or(0, crate::scale::largest_exponent);
    let rounded = |x: f64| S::from_f64(x).to_f64();
    let coordinate = |k: usize, c: usize| rounded(scale_by_power_of_two(curve.point(k)[c], -a));
    let weight = |k: usize| rounded(scale_by_power_of_two(curve.weight(k), -b));
    let units = Units {
        roundoff: S::UNIT_ROUNDOFF,
        smallest_normal: S::SMALLEST_NORMAL,
    };
    let back = |x: f64| scale_by_power_of_two(x, a) + units.smallest_normal;
    let mut bounds = ErrorBounds {
        position: Vec::with_capacity(d),
        derivative: Vec::with_capacity(d),
    };
    let u = units.roundoff;
    let w = curve
        .is_rational()
        .then(|| lane(n, t, units, evaluation, &weight));
    for c in 0..d {
        let (e, e_d) = match &w {
            None => {
                let p = lane(n, t, units, evaluation, &|k| coordinate(k, c));
                (p.error, p.derivative_error)
            }
            Some(w) => {
                let h = lane(n, t, units, evaluation, &|k| weight(k) * coordinate(k, c));
                let r = h.value / w.value;
                let r_d = (h.derivative - r * w.derivative) / w.value;
                let e_r = (h.error + r.abs() * w.error) / w.value + 6.0 * u * r.abs();
                let numerator = h.derivative_error
                    + r.abs() * w.derivative_error
                    + w.derivative.abs() * e_r
                    + u * (r * w.derivative).abs()
                    + u * (w.value * r_d).abs();
                let e_r_d =
                    numerator / w.value + r_d.abs() * w.error / w.value + 6.0 * u * r_d.abs();
                (e_r, e_r_d)
            }
        };
        bounds.position.push(back(e));
        bounds.derivative.push(back(e_d));
    }
    bounds
}

/// Whether `GPU_MAX_WEIGHT_RATIO` keeps scaled weights in `[2^-41, 1]`, as
/// the module docs assume.
const _: () = assert!(GPU_MAX_WEIGHT_RATIO == (1u64 << 40) as f64);

/// Bounds for the GPU tessellation of a patch at `(u, v)` (f32
/// parameters as the kernel used them): componentwise for the position,
/// and one bound on `|n_gpu - n|` for the unit normal, `None` where the
/// normal is ill-conditioned (partials shorter than `1e-3` of the patch,
/// or within `asin(0.1)` of parallel; there the fallback of
/// [`crate::surface::BezierPatch::normal`] applies).
///
/// The kernel holds two nets: the patch as given, scaled by `2^-a`, for
/// boundary vertices, and the patch centred on the f32 point `O` (the
/// middle of its control net's bounding box) and scaled by `2^-c`, for
/// interior vertices and every normal. The centred points `x - O` are
/// exact to f64's rounding of the difference, so both nets carry one f32
/// rounding a coordinate, each on its own scale.
///
/// **Positions.** The kernel runs de Casteljau on every row at `u`
/// (`3n` roundings per path), then on the column of row values at `v`
/// (`3m` more, which also carry the rows' errors through a convex
/// combination), on homogeneous points `f32(w 2^-b x 2^-s)` (one rounding
/// each): `|fl(H) - H| <= gamma_{3n+3m+2} S_H`, `S_H = sum |h_ij| B_i(u)
/// B_j(v)` per lane. The division by the weight lane adds, as for
/// curves, `e_R = (e_N + |R| e_W) / W + 6u |R|` (first order), and flushes
/// to zero at most `(3(n + m) + 8) 2^-126 / W` in scaled units, then `2^-126`
/// for the output. Interior vertices are `fl(O_high + fl(O_low + 2^c
/// R_c))` (`O = O_high + O_low`, two f32): `2^c e_R` of the centred net
/// plus `u (|O_low| + |S - O|)` and `u |S|` for the two sums. Boundary
/// vertices use one curve of the net as given, `k = 3n + 2` along `u`
/// (`3m + 2` along `v`) in `e_R`, times `2^a`; but a boundary curve may run in its canonical direction,
/// against the patch's, and is then evaluated at `f32((E - k) / E)` while
/// the vertex's uv holds `f32(k / E)`: the two parameters differ by up to
/// `2u`, which adds `2u |S_t|` per lane (`S_t` the partial along the
/// edge, first order).
///
/// **Normals** (of the centred net). `S_u = (H_u - S H_u^w) / W` with
/// `|fl(H_u) - H_u| <= 2n gamma_{3n+3m+4} max |h_ij|` (the rows' `n (b_1 -
/// b_0)` and the column's convex combinations), likewise `S_v` with `2m`;
/// to first order `e(S_u) <= (e(H_u) (1 + |S|) + |H_u^w| e_R) / W + 6u
/// |S_u|`. The unit cross product then moves by at most
/// `2 (e(S_u) / |S_u| + e(S_v) / |S_v|) / sin(angle) + 8u`.
///
/// ```
/// use gputess::gpu::accuracy::patch_bounds;
/// use gputess::surface::BezierPatch;
/// // A unit square tilted about x, a million units from the origin.
/// let far = 1e6;
/// let square = BezierPatch::new(1, 1, vec![
///     [far, far, far], [far + 1.0, far, far],
///     [far, far + 1.0, far + 1.0], [far + 1.0, far + 1.0, far + 1.0],
/// ])?;
/// let (position, normal) = patch_bounds(&square, 0.5, 0.5);
/// assert!(position.iter().all(|&e| e < 0.2)); // f32 spacing at 1e6 is 1/16
/// assert!(normal.unwrap() < 1e-5); // the normal is on the square's scale
/// # Ok::<(), gputess::surface::PatchError>(())
/// ```
#[must_use]
pub fn patch_bounds(
    patch: &crate::surface::BezierPatch,
    u: f64,
    v: f64,
) -> ([f64; 3], Option<f64>) {
    let (n, m) = patch.degrees();
    let points = patch.points();
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    let a = crate::scale::largest_exponent(&flat).clamp(-126, 127);
    let super::surface::CentredNet {
        origin,
        coordinates: centred,
        exponent: c_shift,
        // Centred to zero: its `S - O`, the rounding of `O`, is then an
        // error of its own.
        is_point,
    } = super::surface::centred_net(patch);
    let low = origin.low.map(f64::from);
    let origin = origin.centre();
    let b = patch.weights().map_or(0, crate::scale::largest_exponent);
    let k = 3 * n + 3 * m + 2;
    let g = gamma(k);
    let u_r = UNIT_ROUNDOFF;
    let weight = |i: usize, j: usize| scale_by_power_of_two(patch.weight(i, j), -b);
    // Lane c of homogeneous point (i, j) of the centred net or of the one
    // as given, scaled by `2^-shift`.
    let h = |shift: i32, of_centred: bool, i: usize, j: usize, c: usize| {
        let x = if of_centred {
            centred[3 * (j * (n + 1) + i) + c]
        } else {
            patch.point(i, j)[c]
        };
        weight(i, j) * scale_by_power_of_two(x, -shift)
    };
    let basis = |i: usize, j: usize| bernstein(i, n, u) * bernstein(j, m, v);
    let sum = |f: &dyn Fn(usize, usize) -> f64| -> f64 {
        (0..=m)
            .flat_map(|j| (0..=n).map(move |i| (i, j)))
            .map(|(i, j)| f(i, j))
            .sum()
    };
    let w_exact = sum(&|i, j| weight(i, j) * basis(i, j));
    let flush = (3.0 * (n + m) as f64 + 8.0) * SMALLEST_NORMAL;
    let jet = patch.jet(u, v);
    // Lane c of the exact surface of the centred net or of the one as given.
    let value = |of_centred: bool, c: usize| match (of_centred, is_point) {
        (true, true) => 0.0,
        (true, false) => jet.position[c] - origin[c],
        (false, _) => jet.position[c],
    };
    // `e_R` per lane, in the net's scaled units, after `gamma_k` = `g`.
    let projected_error = |g: f64, shift: i32, of_centred: bool| -> [f64; 3] {
        let e_w = g * w_exact + flush;
        std::array::from_fn(|c| {
            let s_h = sum(&|i, j| h(shift, of_centred, i, j, c).abs() * basis(i, j));
            let r = scale_by_power_of_two(value(of_centred, c), -shift).abs();
            (g * s_h + flush + r * e_w) / w_exact + 6.0 * u_r * r
        })
    };
    let e_r = projected_error(g, c_shift, true);
    let on_edge = |t: f64| t == 0.0 || t == 1.0;
    let position: [f64; 3] = if on_edge(u) || on_edge(v) {
        // One curve: along u on a row (v = 0 or 1), along v on a column;
        // a corner may come from either.
        let along = match (on_edge(u), on_edge(v)) {
            (true, true) => n.max(m),
            (false, true) => n,
            _ => m,
        };
        let e_given = projected_error(gamma(3 * along + 2), a, false);
        std::array::from_fn(|c| {
            let along_edge = match (on_edge(u), on_edge(v)) {
                (true, true) => 0.0,
                (true, false) => jet.dv[c].abs(),
                (false, true) => jet.du[c].abs(),
                (false, false) => 0.0,
            };
            scale_by_power_of_two(e_given[c], a) + 2.0 * u_r * along_edge + SMALLEST_NORMAL
        })
    } else {
        std::array::from_fn(|c| {
            // Two sums: `O_low + D` rounds at `|O_low| + |S - O| + e`,
            // then `O_high + ...` at `|S| + e` (first order).
            let residue = (jet.position[c] - origin[c] - value(true, c)).abs();
            let e = scale_by_power_of_two(e_r[c], c_shift) + residue;
            let inner = low[c].abs() + (jet.position[c] - origin[c]).abs() + e;
            e + u_r * (inner + jet.position[c].abs() + e) + SMALLEST_NORMAL
        })
    };
    let scaled = |x: f64| scale_by_power_of_two(x, -c_shift);
    let extent = scaled(patch.extent());
    let (du, dv) = (
        jet.du / scale_by_power_of_two(1.0, c_shift),
        jet.dv / scale_by_power_of_two(1.0, c_shift),
    );
    let sin = du.cross(dv).length() / (du.length() * dv.length());
    if !(du.length() > 1e-3 * extent && dv.length() > 1e-3 * extent && sin > 0.1) {
        return (position, None);
    }
    let max_h = (0..=m)
        .flat_map(|j| (0..=n).map(move |i| (i, j)))
        .map(|(i, j)| {
            (0..3)
                .map(|c| h(c_shift, true, i, j, c).abs())
                .fold(weight(i, j), f64::max)
        })
        .fold(0.0, f64::max);
    let gk = gamma(k + 2);
    let e_r_max = e_r.iter().copied().fold(0.0, f64::max);
    let s = scaled((jet.position - glam::DVec3::from_array(origin)).length());
    // |H_u^w| <= n max w, |H_v^w| <= m max w (differences of weights).
    let partial_error = |degree: usize, partial: glam::DVec3| {
        let e_h = 2.0 * degree as f64 * gk * max_h + flush;
        (e_h * (1.0 + s) + degree as f64 * max_h * e_r_max) / w_exact + 6.0 * u_r * partial.length()
    };
    let normal = 2.0 * (partial_error(n, du) / du.length() + partial_error(m, dv) / dv.length())
        / sin
        + 8.0 * u_r;
    (position, Some(normal))
}

/// A bound on the distance from any vertex the GPU tessellation writes for
/// `patch` to the exact surface point at its uv, over the whole patch: the
/// per-lane bound of [`patch_bounds`] maximised over `(u, v)`, in the
/// Euclidean norm.
///
/// With coordinates scaled below 1 and `rho = max w / min w`, `S_H <=
/// max w`, `W >= min w` and `|S| <= 1` (convex hull) give, per lane and in
/// scaled units, `gamma_k (rho + 1) + 6u` plus the flush-to-zero terms.
/// Boundary vertices (one curve of the net as given, `k = 3 max(n, m) +
/// 2`, scale `2^a`) add the parameter term `2u |S_t|`, at most `2u * 2
/// max(n, m) rho` (`|S_t| <= n rho max |P_{i+1} - P_i|`, each difference
/// at most 2); interior vertices (`k = 3n + 3m + 2` on the centred net,
/// scale `2^c`) add `u (|O_low| + |S - O|) <= u 2^a u + u 2^c` and `u |S| <=
/// u 2^a` for adding the centre back (and a patch that is one point, whose
/// centred net is zero, `|P - O| <= u |O_low| + 2^-126`). The larger of
/// the two, times `sqrt(3)`.
///
/// ```
/// use gputess::gpu::accuracy::patch_position_bound;
/// use gputess::surface::BezierPatch;
/// let unit = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]])?;
/// let far = BezierPatch::new(1, 1, vec![[5e6, 0.0, 0.0], [5e6 + 1.0, 0.0, 0.0], [5e6, 1.0, 0.0], [5e6 + 1.0, 1.0, 1.0]])?;
/// assert!(patch_position_bound(&unit) < 1e-5);
/// assert!(patch_position_bound(&far) > 1.0); // f32 cannot resolve 1 unit at 5e6
/// # Ok::<(), gputess::surface::PatchError>(())
/// ```
#[must_use]
pub fn patch_position_bound(patch: &crate::surface::BezierPatch) -> f64 {
    let (n, m) = patch.degrees();
    let flat: Vec<f64> = patch.points().iter().flatten().copied().collect();
    let a = crate::scale::largest_exponent(&flat).clamp(-126, 127);
    let c = super::surface::centred_net(patch).exponent;
    let ratio = patch.weights().map_or(1.0, |w| {
        let min = w.iter().copied().fold(f64::INFINITY, f64::min);
        let max = w.iter().copied().fold(0.0, f64::max);
        max / min
    });
    let u = UNIT_ROUNDOFF;
    let flush =
        (3.0 * (n + m) as f64 + 8.0) * SMALLEST_NORMAL * 2.0 * super::PATCH_MAX_WEIGHT_RATIO;
    let lane = |k: usize| gamma(k) * (ratio + 1.0) + 6.0 * u + flush;
    let d = n.max(m);
    let boundary = scale_by_power_of_two(lane(3 * d + 2) + 4.0 * u * d as f64 * ratio, a);
    let interior = scale_by_power_of_two(lane(3 * n + 3 * m + 2) + u, c)
        + scale_by_power_of_two(u * (1.0 + 2.0 * u), a)
        + SMALLEST_NORMAL;
    3f64.sqrt() * (boundary.max(interior) + SMALLEST_NORMAL)
}
