//! Arc length `s(u) = ∫_0^u |C'(t)| dt` of polynomial and rational Bézier
//! curves of any degree, and its inverse (arc-length parameterisation).
//!
//! The reference integrates the speed `|C'(t)|` by adaptive Gauss-Kronrod
//! quadrature (7 Gauss nodes embedded in 15 Kronrod nodes): an interval is
//! accepted when the two rules agree to its share of the requested
//! accuracy, else it is halved. `|C'|` is not a polynomial (it is the
//! square root of one, with kinks at cusps), so no fixed rule is exact;
//! the Kronrod value is far more accurate than the Gauss-Kronrod
//! difference that accepts it, which makes the error estimate
//! conservative. Segments and polynomial quadratics have closed forms.
//!
//! ```
//! use gputess::curve::{arclength, BezierCurve};
//! // A straight cubic of length 3 with an uneven parameterisation.
//! let c = BezierCurve::from_points(&[[0.0, 0.0], [2.0, 0.0], [2.5, 0.0], [3.0, 0.0]]).unwrap();
//! let s = arclength::arc_length(c.view(), arclength::DEFAULT_ACCURACY)?;
//! assert!((s - 3.0).abs() < 1e-12);
//! # Ok::<(), gputess::Error>(())
//! ```

use super::bezier::{BezierView, Lanes};
use crate::error::Error;
use crate::scale::{largest_exponent, scale_by_power_of_two};

/// One interval of [`ArcLengthTable::new`]'s quadrature.
#[derive(Debug, Clone, Copy)]
struct Piece {
    a: f64,
    b: f64,
    depth: u32,
    /// The Kronrod value and its error estimate.
    k: f64,
    error: f64,
    /// The chord `|C(b) - C(a)|` (rational curves; 0 otherwise).
    chord: f64,
    /// Below the chord even with its error estimate and rounding added:
    /// a peak of the speed between the nodes.
    short: bool,
    /// What it adds to the errors' sum: its estimate, or what it surely
    /// misses of its chord, whichever is larger.
    priority: f64,
    /// Whether halving can improve it: not at [`MAX_DEPTH`], and short or
    /// above a few ulps of its own value (below, no split helps, and a
    /// budget under f64's resolution would otherwise split forever).
    splittable: bool,
}

impl Piece {
    fn measure(speed: &mut Speed, a: f64, b: f64, depth: u32, known: Option<(f64, f64)>) -> Piece {
        let (k, error) = known.unwrap_or_else(|| speed.kronrod(a, b));
        let chord = speed.rational_chord(a, b);
        // Both sides carry rounding: the chord's points (absolute,
        // `chord_rounding`), and the speed's values in the rule
        // (relative, a few ulps a level of de Casteljau's triangle).
        let rounding = speed.chord_rounding + speed.speed_rounding * (k.abs() + chord);
        let deficit = chord - (k + rounding);
        let short = deficit > error;
        let resolved = error <= 16.0 * f64::EPSILON * k.abs();
        Piece {
            a,
            b,
            depth,
            k,
            error,
            chord,
            short,
            priority: error.max(deficit),
            splittable: depth < MAX_DEPTH && (short || !resolved),
        }
    }
}

/// A splittable piece in the queue: its priority and its index.
struct Queued(f64, usize);

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Queued {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The pieces of [`ArcLengthTable::new`] so far, the splittable ones
/// queued by priority, and the sum of their priorities.
#[derive(Default)]
struct Pieces {
    all: Vec<Piece>,
    queue: std::collections::BinaryHeap<Queued>,
    total: f64,
}

impl Pieces {
    /// Puts `piece` at `index`, in place of the one taken there by
    /// [`Pieces::take_worst`], or at the end.
    fn put(&mut self, index: usize, piece: Piece) {
        self.total += piece.priority;
        if piece.splittable {
            self.queue.push(Queued(piece.priority, index));
        }
        match self.all.get_mut(index) {
            Some(slot) => *slot = piece,
            None => self.all.push(piece),
        }
    }

    fn push(&mut self, piece: Piece) {
        self.put(self.all.len(), piece);
    }

    /// The splittable piece of largest priority, taken out of the sum.
    fn take_worst(&mut self) -> Option<(usize, Piece)> {
        let Queued(_, index) = self.queue.pop()?;
        let piece = self.all[index];
        self.total -= piece.priority;
        Some((index, piece))
    }
}

/// The relative accuracy used when none is given: `1e-12`.
pub const DEFAULT_ACCURACY: f64 = 1e-12;

/// Halvings of `[0, 1]` after which an interval is accepted whatever its
/// estimate (an interval of `2^-60`: a cusp, where the speed has a kink,
/// or the peak of a rational curve whose weights span a ratio of about
/// 10^15, next to `t = 0`; next to `t = 1`, f64 parameters stop halving
/// at `2^-53`).
const MAX_DEPTH: u32 = 60;

/// Intervals after which every remaining one is accepted as it is (its
/// estimate still counts in [`ArcLengthTable::error_estimate`]): rounding
/// noise in the speed can keep an accuracy near f64's resolution out of
/// reach everywhere, and halving everything to `MAX_DEPTH` would not end.
const MAX_INTERVALS: u32 = 1 << 14;

/// The 8-point Gauss-Legendre rule on `[-1, 1]` as `(node, weight)` for
/// the non-negative nodes (the rule is symmetric); exact for polynomials
/// of degree 15. The GPU kernel's fixed-order rule.
pub const GAUSS_LEGENDRE_8: [(f64, f64); 4] = [
    (0.1834346424956498, 0.362683783378362),
    (0.525532409916329, 0.3137066458778873),
    (0.7966664774136267, 0.2223810344533745),
    (0.9602898564975363, 0.1012285362903763),
];

/// Kronrod nodes on `[0, 1)` of the 15-point rule (the odd ones,
/// `KRONROD_NODES[1]`, `[3]`, `[5]`, and 0 are the 7 Gauss nodes).
const KRONROD_NODES: [f64; 8] = [
    0.9914553711208126,
    0.9491079123427585,
    0.8648644233597691,
    0.7415311855993943,
    0.5860872354676911,
    0.4058451513773972,
    0.2077849550078985,
    0.0,
];
const KRONROD_WEIGHTS: [f64; 8] = [
    0.02293532201052922,
    0.06309209262997854,
    0.1047900103222502,
    0.1406532597155259,
    0.1690047266392679,
    0.1903505780647854,
    0.2044329400752989,
    0.2094821410847278,
];
/// Weights of the 7-point Gauss rule at `KRONROD_NODES[1, 3, 5, 7]`.
const GAUSS_7_WEIGHTS: [f64; 4] = [
    0.1294849661688697,
    0.2797053914892767,
    0.3818300505051189,
    0.4179591836734694,
];

/// Checks a relative accuracy: finite and in `(0, 1)`.
///
/// # Errors
/// [`Error::InvalidOption`] naming `accuracy` otherwise.
pub fn check_accuracy(accuracy: f64) -> Result<(), Error> {
    if accuracy.is_finite() && accuracy > 0.0 && accuracy < 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidOption {
            option: "accuracy",
            reason: format!("{accuracy:?}; a relative accuracy must be in (0, 1), e.g. 1e-12"),
        })
    }
}

/// The speed `|C'(t)|` of one curve, with the curve scaled by a power of
/// two when its coordinates or weights are far from 1 (lengths scale back
/// exactly).
pub(crate) struct Speed {
    dimension: usize,
    /// Polynomial curves: the hodograph `n (P_{i+1} - P_i)`, degree `n - 1`.
    hodograph: Vec<[f64; 4]>,
    /// Rational curves: homogeneous control points `(w_i P_i, w_i)`.
    homogeneous: Option<Vec<Lanes>>,
    work: Vec<Lanes>,
    /// Low-degree polynomial curves: the hodograph's power-basis
    /// coefficients (well conditioned up to degree 3 on `[0, 1]`).
    power: Option<Vec<[f64; 4]>>,
    scratch: Vec<[f64; 4]>,
    /// Lengths of the scaled curve are multiplied by `2^exponent`.
    exponent: i32,
    /// A bound on the rounding error of [`Speed::rational_chord`]: its two
    /// points are convex combinations (positive weights) of the control
    /// points, each within `(3n + 2) eps max_i |P_i - P_0|` of exact.
    chord_rounding: f64,
    /// A relative bound on the rounding of [`Speed::at`] and of a rule's
    /// sum of its values: `16 (n + 2) eps`.
    speed_rounding: f64,
}

impl Speed {
    pub(crate) fn new(curve: BezierView<'_>) -> Self {
        let d = curve.dimension();
        let n = curve.degree();
        // Lengths do not depend on position: moving P0 to the origin keeps
        // a small curve far from it (a circle of radius 1 at 1e5) from
        // losing its speed's digits to cancellation.
        let origin = curve.point(0);
        let offsets: Vec<f64> = (0..=n)
            .flat_map(|i| (0..d).map(move |c| (i, c)))
            .map(|(i, c)| curve.point(i)[c] - origin[c])
            .collect();
        let a = largest_exponent(&offsets);
        let b = curve.weights().map_or(0, largest_exponent);
        let exponent = if a.abs() > 256 { a } else { 0 };
        let weight_shift = if b.abs() > 256 { b } else { 0 };
        let scaled = |i: usize, c: usize| scale_by_power_of_two(offsets[i * d + c], -exponent);
        let mut speed = Speed {
            dimension: d,
            hodograph: Vec::new(),
            homogeneous: None,
            work: Vec::with_capacity(n + 1),
            power: None,
            scratch: Vec::with_capacity(n + 1),
            exponent,
            chord_rounding: 0.0,
            speed_rounding: 16.0 * (n + 2) as f64 * f64::EPSILON,
        };
        if curve.is_rational() {
            let points = (0..=n)
                .map(|i| {
                    let w = scale_by_power_of_two(curve.weight(i), -weight_shift);
                    let mut h = [0.0; 5];
                    for (c, slot) in h.iter_mut().enumerate().take(d) {
                        *slot = w * scaled(i, c);
                    }
                    h[4] = w;
                    h
                })
                .collect();
            let extent = (0..=n)
                .map(|i| (0..d).map(|c| scaled(i, c).powi(2)).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            speed.chord_rounding = 2.0 * (3 * n + 2) as f64 * f64::EPSILON * extent;
            speed.homogeneous = Some(points);
        } else {
            speed.hodograph = (0..n)
                .map(|i| {
                    let mut v = [0.0; 4];
                    for (c, slot) in v.iter_mut().enumerate().take(d) {
                        *slot = n as f64 * (scaled(i + 1, c) - scaled(i, c));
                    }
                    v
                })
                .collect();
            if (1..=4).contains(&n) {
                // Bernstein -> power basis for the hodograph (degree n - 1).
                let m = n - 1;
                let bezier = super::bezier_matrix(m);
                let power: Vec<[f64; 4]> = (0..=m)
                    .map(|k| {
                        let mut a = [0.0; 4];
                        for (i, point) in speed.hodograph.iter().enumerate() {
                            for (c, slot) in a.iter_mut().enumerate().take(d) {
                                *slot += bezier[k][i] * point[c];
                            }
                        }
                        a
                    })
                    .collect();
                speed.power = Some(power);
            }
        }
        speed
    }

    /// `|C'(t)|` of the scaled curve.
    pub(crate) fn at(&mut self, t: f64) -> f64 {
        self.at_pair(t, 1.0 - t)
    }

    /// `|C'(t)|` with `s = 1 - t` given: near `t = 1`, where f64 spaces
    /// `t` 1.1e-16 apart, a parameter known as `s` keeps its digits.
    fn at_pair(&mut self, t: f64, s: f64) -> f64 {
        let d = self.dimension;
        match &self.homogeneous {
            None => {
                if self.hodograph.is_empty() {
                    return 0.0;
                }
                if let Some(power) = &self.power {
                    // Horner in t: C'(t) = sum_k A_k t^k, degree <= 3.
                    let mut sum = 0.0;
                    for c in 0..d {
                        let v = power.iter().rev().fold(0.0, |acc, a| acc * t + a[c]);
                        sum += v * v;
                    }
                    return sum.sqrt();
                }
                let work = &mut self.scratch;
                work.clear();
                work.extend_from_slice(&self.hodograph);
                let m = work.len();
                for level in (1..m).rev() {
                    for i in 0..level {
                        let next = work[i + 1];
                        for (x, y) in work[i].iter_mut().zip(next).take(d) {
                            *x = s * *x + t * y;
                        }
                    }
                }
                work[0][..d].iter().map(|x| x * x).sum::<f64>().sqrt()
            }
            Some(points) => {
                let n = points.len() - 1;
                if n == 0 {
                    return 0.0;
                }
                self.work.clear();
                self.work.extend_from_slice(points);
                for level in (2..=n).rev() {
                    for i in 0..level {
                        for c in 0..5 {
                            self.work[i][c] = s * self.work[i][c] + t * self.work[i + 1][c];
                        }
                    }
                }
                // Level 1: b0 = (w0 Q0, w0), b1 = (w1 Q1, w1) and
                // C = ((1-t) w0 Q0 + t w1 Q1) / w, w = (1-t) w0 + t w1, so
                // C' = n w0 w1 (Q1 - Q0) / w^2. The textbook
                // (n (b1 - b0) - C N'_w) / w cancels where the weights are
                // far apart: at a ratio of 1e10 its speed was noisy in the
                // twelfth digit, and the noise used up the intervals.
                let (b0, b1) = (self.work[0], self.work[1]);
                let w = s * b0[4] + t * b1[4];
                let factor = n as f64 * (b0[4] / w) * (b1[4] / w);
                let mut sum = 0.0;
                for c in 0..d {
                    let dq = b1[c] / b1[4] - b0[c] / b0[4];
                    sum += dq * dq;
                }
                factor * sum.sqrt()
            }
        }
    }

    /// The point at `t` of the scaled rational curve (in the units of
    /// [`Speed::at`]), or `None` for a polynomial curve, whose speed has no
    /// narrow peaks that the quadrature could step over.
    fn rational_position(&mut self, t: f64) -> Option<[f64; 4]> {
        let points = self.homogeneous.as_ref()?;
        let s = 1.0 - t;
        self.work.clear();
        self.work.extend_from_slice(points);
        for level in (1..self.work.len()).rev() {
            for i in 0..level {
                for c in 0..5 {
                    self.work[i][c] = s * self.work[i][c] + t * self.work[i + 1][c];
                }
            }
        }
        let h = self.work[0];
        let mut p = [0.0; 4];
        for (c, slot) in p.iter_mut().enumerate().take(self.dimension) {
            *slot = h[c] / h[4];
        }
        Some(p)
    }

    /// The chord `|C(b) - C(a)|` of the scaled rational curve, a lower
    /// bound of its length on `[a, b]`; 0 for a polynomial curve.
    fn rational_chord(&mut self, a: f64, b: f64) -> f64 {
        match (self.rational_position(a), self.rational_position(b)) {
            (Some(p), Some(q)) => p
                .iter()
                .zip(q)
                .map(|(x, y)| (y - x) * (y - x))
                .sum::<f64>()
                .sqrt(),
            _ => 0.0,
        }
    }

    /// The parameters in `(0, 1)` where a one-dimensional curve turns
    /// back: sign changes of `C'`, where the speed `|C'|` has a kink.
    /// Roots are isolated on the Bernstein coefficients of `C'` (variation
    /// diminishing: no sign change in the coefficients of an interval, no
    /// root in it; one, exactly one), then bisected. (In two or more
    /// dimensions a kink needs every component of `C'` to vanish at once,
    /// a cusp, which the error estimate catches.)
    fn kinks(&mut self) -> Vec<f64> {
        if self.dimension != 1 {
            return Vec::new();
        }
        if let Some(points) = &self.homogeneous {
            return rational_kinks(points);
        }
        if self.hodograph.len() < 2 {
            return Vec::new();
        }
        let coefficients: Vec<f64> = self.hodograph.iter().map(|v| v[0]).collect();
        let mut roots = Vec::new();
        isolate_roots(&coefficients, 0.0, 1.0, 0, &mut roots);
        roots.retain(|&t| t > 0.0 && t < 1.0);
        roots.sort_by(f64::total_cmp);
        roots.dedup();
        roots
    }

    /// Turns a length of the scaled curve into one of the curve.
    pub(crate) fn unscale(&self, length: f64) -> f64 {
        scale_by_power_of_two(length, self.exponent)
    }

    /// The Kronrod-15 value of `∫_a^b |C'|` and its error estimate, the
    /// difference to the embedded Gauss-7 rule (conservative: the Kronrod
    /// value is far more accurate than that).
    fn kronrod(&mut self, a: f64, b: f64) -> (f64, f64) {
        let half = 0.5 * (b - a);
        let mut values = [0.0; 15];
        if a >= 0.5 {
            // The nodes placed in s = 1 - t (exact here, by Sterbenz's
            // lemma), where a peak of the speed next to t = 1 is resolved
            // as finely as one next to t = 0.
            let mid = 0.5 * ((1.0 - b) + (1.0 - a));
            values[14] = self.at_pair(1.0 - mid, mid);
            for j in 0..7 {
                let x = half * KRONROD_NODES[j];
                values[2 * j] = self.at_pair(1.0 - (mid + x), mid + x);
                values[2 * j + 1] = self.at_pair(1.0 - (mid - x), mid - x);
            }
        } else {
            let mid = 0.5 * (a + b);
            values[14] = self.at(mid);
            for j in 0..7 {
                let x = half * KRONROD_NODES[j];
                values[2 * j] = self.at(mid - x);
                values[2 * j + 1] = self.at(mid + x);
            }
        }
        let mut k = KRONROD_WEIGHTS[7] * values[14];
        let mut g = GAUSS_7_WEIGHTS[3] * values[14];
        for j in 0..7 {
            let f = values[2 * j] + values[2 * j + 1];
            k += KRONROD_WEIGHTS[j] * f;
            if j % 2 == 1 {
                g += GAUSS_7_WEIGHTS[j / 2] * f;
            }
        }
        // The raw difference, not QUADPACK's scaled estimate: that one
        // trusts smoothness and let near-cusps through at 3x the accuracy.
        let error = ((k - g) * half).abs();
        (k * half, error)
    }
}

/// The cumulative arc length of a curve at the ends of the intervals the
/// adaptive quadrature accepted: `s(knots[k]) = cumulative[k]`, with
/// `knots[0] = 0`, `cumulative[0] = 0` and `knots.last() = 1`.
///
/// ```
/// use gputess::curve::{arclength::ArcLengthTable, BezierCurve};
/// let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 2.0], [3.0, 3.0], [4.0, 0.0]]).unwrap();
/// let table = ArcLengthTable::new(c.view(), 1e-12)?;
/// let t = table.param_at(0.5 * table.length());
/// assert!((table.length_at(t) - 0.5 * table.length()).abs() < 1e-10);
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ArcLengthTable {
    knots: Vec<f64>,
    cumulative: Vec<f64>,
    /// The sum of the accepted intervals' error estimates (absolute).
    error_estimate: f64,
    accuracy: f64,
    exponent: i32,
    curve: crate::curve::BezierCurve,
}

impl ArcLengthTable {
    /// Integrates `curve`'s speed to the relative `accuracy`.
    ///
    /// A rational curve's length on each interval must also reach its
    /// chord `|C(b) - C(a)|` (a lower bound): weights far apart squeeze
    /// most of the curve into a short stretch of `t`, a peak of the speed
    /// that both quadrature rules can step over and agree on nothing, and
    /// such an interval is split until the peak is found.
    ///
    /// # Errors
    /// [`Error::InvalidOption`] for an accuracy outside `(0, 1)`;
    /// [`Error::InvalidCurve`] (as curve 0) with
    /// [`crate::CurveError::ArcLengthUnresolved`] where such a peak is
    /// narrower than the halvings can reach (weights spanning a ratio of
    /// about 10^12 or more, or a peak next to `t = 1`, where f64 parameters
    /// are 1.1e-16 apart).
    pub fn new(curve: BezierView<'_>, accuracy: f64) -> Result<Self, Error> {
        check_accuracy(accuracy)?;
        let mut speed = Speed::new(curve);
        let (whole, whole_error) = speed.kronrod(0.0, 1.0);
        let chord = chord_length(curve);
        // The tolerance is relative to the length; a first estimate (or
        // the chord, a lower bound) stands in for it.
        let scale = speed.unscale(1.0);
        let budget = accuracy * whole.max(chord / scale).max(f64::MIN_POSITIVE);
        // Globally adaptive: the interval whose error is largest is split
        // next, until the errors sum to within the budget, so that a peak
        // of the speed (a short stretch of t holding much of the length)
        // gets the intervals it needs and smooth stretches few. Intervals
        // start at the speed's kinks, where both rules can agree and
        // still be wrong.
        let breaks = speed.kinks();
        let mut ends = vec![0.0];
        ends.extend(breaks.iter());
        ends.push(1.0);
        let mut evaluations = 0u32;
        let mut pieces = Pieces::default();
        for w in ends.windows(2) {
            let known = (breaks.is_empty()).then_some((whole, whole_error));
            evaluations += 1;
            pieces.push(Piece::measure(&mut speed, w[0], w[1], 0, known));
        }
        while pieces.total > budget && evaluations < MAX_INTERVALS {
            let Some((index, Piece { a, b, depth, .. })) = pieces.take_worst() else {
                break;
            };
            let mid = 0.5 * (a + b);
            evaluations += 2;
            pieces.put(index, Piece::measure(&mut speed, a, mid, depth + 1, None));
            pieces.push(Piece::measure(&mut speed, mid, b, depth + 1, None));
        }
        let Pieces {
            all: mut pieces,
            total,
            ..
        } = pieces;
        // A length still short of its chord (a peak narrower than the
        // halvings reach, or next to t = 1 past f64's resolution) is not
        // an estimate at all: refused, never returned.
        // So is one whose estimated error stayed far above the budget (the
        // halvings stopped at MAX_DEPTH, or at MAX_INTERVALS): past a
        // relative 1e-6, the worst piece is named.
        let length: f64 = pieces.iter().map(|p| p.k).sum();
        let unresolved = pieces.iter().find(|p| p.short).or_else(|| {
            (total > budget.max(1e-6 * length))
                .then(|| {
                    pieces
                        .iter()
                        .max_by(|p, q| p.priority.total_cmp(&q.priority))
                })
                .flatten()
        });
        if let Some(piece) = unresolved {
            return Err(Error::curve(
                0,
                crate::CurveError::ArcLengthUnresolved {
                    from: piece.a,
                    to: piece.b,
                    integral: speed.unscale(piece.k),
                    chord: speed.unscale(piece.chord),
                },
            ));
        }
        pieces.sort_by(|p, q| p.a.total_cmp(&q.a));
        let mut knots = Vec::with_capacity(pieces.len() + 1);
        let mut cumulative = Vec::with_capacity(pieces.len() + 1);
        knots.push(0.0);
        cumulative.push(0.0);
        let mut error_estimate = 0.0;
        for piece in &pieces {
            let sum = cumulative.last().copied().unwrap_or(0.0) + piece.k;
            knots.push(piece.b);
            cumulative.push(sum);
            error_estimate += piece.error;
        }
        let exponent = speed.exponent;
        for c in &mut cumulative {
            *c = scale_by_power_of_two(*c, exponent);
        }
        Ok(ArcLengthTable {
            knots,
            cumulative,
            error_estimate: scale_by_power_of_two(error_estimate, exponent),
            accuracy,
            exponent,
            curve: curve.to_curve(),
        })
    }

    /// The whole length `s(1)`.
    #[must_use]
    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The sum of the accepted intervals' Gauss-Kronrod differences: a
    /// conservative estimate of the absolute error of [`Self::length`].
    #[must_use]
    pub fn error_estimate(&self) -> f64 {
        self.error_estimate
    }

    /// The parameters at which the cumulative length is tabulated.
    #[must_use]
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// `s(t)` for `t` in `[0, 1]` (clamped).
    #[must_use]
    pub fn length_at(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, 1.0);
        let k = self.interval_of_param(t);
        let mut speed = Speed::new(self.curve.view());
        let partial = speed.kronrod(self.knots[k], t).0;
        self.cumulative[k] + speed.unscale(partial)
    }

    fn interval_of_param(&self, t: f64) -> usize {
        let k = self.knots.partition_point(|&x| x <= t);
        k.saturating_sub(1).min(self.knots.len() - 2)
    }

    /// The parameter `t` with `s(t) = s` (clamped to `[0, length]`), by a
    /// Newton iteration on `s(t) - s` kept inside the bracketing table
    /// interval (bisection whenever Newton would leave it).
    #[must_use]
    pub fn param_at(&self, s: f64) -> f64 {
        let mut speed = Speed::new(self.curve.view());
        self.solve(&mut speed, s)
    }

    fn solve(&self, speed: &mut Speed, s: f64) -> f64 {
        let total = self.length();
        if s <= 0.0 || total <= 0.0 {
            return 0.0;
        }
        if s >= total {
            return 1.0;
        }
        let k = self
            .cumulative
            .partition_point(|&c| c <= s)
            .saturating_sub(1)
            .min(self.knots.len() - 2);
        let (mut lo, mut hi) = (self.knots[k], self.knots[k + 1]);
        let (s_lo, s_hi) = (self.cumulative[k], self.cumulative[k + 1]);
        let scale = scale_by_power_of_two(1.0, self.exponent);
        // Work in the scaled curve's units.
        let target = (s - s_lo) / scale;
        let width = (s_hi - s_lo) / scale;
        let start = self.knots[k];
        let mut t = if width > 0.0 {
            lo + (hi - lo) * (target / width)
        } else {
            lo
        };
        let goal = self.accuracy * total / scale;
        for _ in 0..64 {
            let f = speed.kronrod(start, t).0 - target;
            if f.abs() <= goal {
                break;
            }
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let v = speed.at(t);
            let newton = t - f / v;
            t = if v > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= f64::EPSILON * hi {
                break;
            }
        }
        t
    }

    /// `n` parameters `t_j` with `s(t_j) = j / (n - 1) * length` (`t_0 = 0`,
    /// `t_{n-1} = 1`; one sample means `t = 0`).
    #[must_use]
    pub fn equal_length_params(&self, n: usize) -> Vec<f64> {
        let mut speed = Speed::new(self.curve.view());
        let total = self.length();
        (0..n)
            .map(|j| match j {
                0 => 0.0,
                j if j + 1 == n => 1.0,
                j => self.solve(&mut speed, total * j as f64 / (n - 1) as f64),
            })
            .collect()
    }
}

/// The piece count of [`fixed_order_length`]'s rule (the GPU's), from
/// `probes + 1` speed samples.
#[must_use]
pub fn fixed_order_pieces(
    curve: BezierView<'_>,
    factor: f64,
    probes: u32,
    min_ratio: f64,
    max_pieces: u32,
) -> u32 {
    let mut speed = Speed::new(curve);
    fixed_order_pieces_of(&mut speed, factor, probes, min_ratio, max_pieces)
}

fn fixed_order_pieces_of(
    speed: &mut Speed,
    factor: f64,
    probes: u32,
    min_ratio: f64,
    max_pieces: u32,
) -> u32 {
    let mut previous = speed.at(0.0);
    let (mut low, mut high, mut jump) = (previous, previous, 0.0f64);
    for k in 1..=probes {
        let v = speed.at(f64::from(k) / f64::from(probes));
        jump = jump.max((v - previous).abs());
        low = low.min(v);
        high = high.max(v);
        previous = v;
    }
    let floor = low.max(min_ratio * high);
    if floor > 0.0 {
        (factor * jump * f64::from(probes) / floor)
            .ceil()
            .clamp(1.0, f64::from(max_pieces)) as u32
    } else {
        1
    }
}

/// The GPU kernel's rule in f64, for tests and tuning: the speed is
/// sampled at `probes + 1` parameters, the piece count is
/// `ceil(factor * max|Δs| * probes / max(s_min, min_ratio * s_max))` clamped
/// to `1..=max_pieces`, and each equal piece gets the 8-point
/// Gauss-Legendre rule. Returns `(length, pieces)`.
#[must_use]
pub fn fixed_order_length(
    curve: BezierView<'_>,
    factor: f64,
    probes: u32,
    min_ratio: f64,
    max_pieces: u32,
) -> (f64, u32) {
    let mut speed = Speed::new(curve);
    let pieces = fixed_order_pieces_of(&mut speed, factor, probes, min_ratio, max_pieces);
    let mut total = 0.0;
    for k in 0..pieces {
        let (a, b) = (
            f64::from(k) / f64::from(pieces),
            f64::from(k + 1) / f64::from(pieces),
        );
        let (half, mid) = (0.5 * (b - a), 0.5 * (a + b));
        for &(x, w) in &GAUSS_LEGENDRE_8 {
            total += w * half * (speed.at(mid - half * x) + speed.at(mid + half * x));
        }
    }
    (speed.unscale(total), pieces)
}

/// Sign changes of `R'` for a one-dimensional rational curve, found on
/// `16 n + 1` samples of the numerator `N' W - N W'` (the sign of `R'`)
/// and bisected. Two roots closer than a sample step are missed; the
/// quadrature's error estimate then sees a sharp minimum of the speed.
fn rational_kinks(points: &[Lanes]) -> Vec<f64> {
    let n = points.len() - 1;
    if n < 2 {
        return Vec::new();
    }
    let x: Vec<f64> = points.iter().map(|h| h[0]).collect();
    let w: Vec<f64> = points.iter().map(|h| h[4]).collect();
    let dx: Vec<f64> = x.windows(2).map(|p| p[1] - p[0]).collect();
    let dw: Vec<f64> = w.windows(2).map(|p| p[1] - p[0]).collect();
    let sign = |t: f64| {
        let (nx, nw) = (bernstein_value(&x, t), bernstein_value(&w, t));
        bernstein_value(&dx, t) * nw - nx * bernstein_value(&dw, t)
    };
    let samples = 16 * n;
    let mut roots = Vec::new();
    let mut previous = (0.0, sign(0.0));
    for j in 1..=samples {
        let t = j as f64 / samples as f64;
        let v = sign(t);
        if previous.1 != 0.0 && v != 0.0 && (previous.1 < 0.0) != (v < 0.0) {
            let (mut lo, mut hi) = (previous.0, t);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if (sign(m) < 0.0) == (previous.1 < 0.0) {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        previous = (t, v);
    }
    roots.retain(|&t| t > 0.0 && t < 1.0);
    roots
}

/// Sign changes of a Bernstein polynomial's coefficients on `[lo, hi]`
/// (exact zeros skipped).
fn sign_changes(c: &[f64]) -> usize {
    let mut changes = 0;
    let mut last = 0.0;
    for &x in c {
        if x != 0.0 {
            if last != 0.0 && (x < 0.0) != (last < 0.0) {
                changes += 1;
            }
            last = x;
        }
    }
    changes
}

/// The Bernstein polynomial with coefficients `c` (on `[lo, hi]`) at the
/// local parameter `s`.
fn bernstein_value(c: &[f64], s: f64) -> f64 {
    let mut work = c.to_vec();
    for level in (1..work.len()).rev() {
        for i in 0..level {
            work[i] = (1.0 - s) * work[i] + s * work[i + 1];
        }
    }
    work[0]
}

/// Appends the roots of the Bernstein polynomial `c` on `[lo, hi]` where
/// it changes sign: split at the midpoint until each piece's coefficients
/// change sign at most once, then bisect.
fn isolate_roots(c: &[f64], lo: f64, hi: f64, depth: u32, roots: &mut Vec<f64>) {
    match sign_changes(c) {
        0 => {}
        1 => {
            let (first, last) = (bernstein_value(c, 0.0), bernstein_value(c, 1.0));
            if first == 0.0 || last == 0.0 || (first < 0.0) == (last < 0.0) {
                // A touching root or one at an end: no kink inside.
                return;
            }
            let (mut a, mut b) = (0.0, 1.0);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (bernstein_value(c, m) < 0.0) == (first < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            roots.push(lo + (hi - lo) * 0.5 * (a + b));
        }
        _ if depth >= 40 => roots.push(0.5 * (lo + hi)),
        _ => {
            // De Casteljau at 1/2: left points are the first of each
            // level, right points the last.
            let n = c.len() - 1;
            let mut work = c.to_vec();
            let mut left = vec![work[0]];
            let mut right = vec![work[n]];
            for level in (1..=n).rev() {
                for i in 0..level {
                    work[i] = 0.5 * (work[i] + work[i + 1]);
                }
                left.push(work[0]);
                right.push(work[level - 1]);
            }
            right.reverse();
            let mid = 0.5 * (lo + hi);
            isolate_roots(&left, lo, mid, depth + 1, roots);
            isolate_roots(&right, mid, hi, depth + 1, roots);
        }
    }
}

/// `|P_n - P_0|`, a lower bound of the length.
fn chord_length(curve: BezierView<'_>) -> f64 {
    let n = curve.degree();
    let (a, b) = (curve.point(0), curve.point(n));
    // Scaled by the largest coordinate so that the squares cannot overflow.
    let m = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 {
        return 0.0;
    }
    m * a
        .iter()
        .zip(b)
        .map(|(x, y)| ((y - x) / m).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The arc length of `curve` to the relative `accuracy`: the closed form
/// for segments and well-conditioned polynomial quadratics
/// ([`quadratic_length`]), else adaptive Gauss-Kronrod ([`ArcLengthTable`]).
///
/// # Errors
/// [`Error::InvalidOption`] for an accuracy outside `(0, 1)`.
pub fn arc_length(curve: BezierView<'_>, accuracy: f64) -> Result<f64, Error> {
    check_accuracy(accuracy)?;
    if let Some(exact) = closed_form_length(curve) {
        return Ok(exact);
    }
    Ok(ArcLengthTable::new(curve, accuracy)?.length())
}

/// The closed-form length where one applies: a polynomial segment (or a
/// rational one, the same point set), a point, or a polynomial quadratic
/// whose closed form is well conditioned.
#[must_use]
pub fn closed_form_length(curve: BezierView<'_>) -> Option<f64> {
    match curve.degree() {
        0 => Some(0.0),
        1 => Some(chord_length(curve)),
        2 if !curve.is_rational() => {
            let p = |i: usize| curve.point(i);
            quadratic_length(p(0), p(1), p(2))
        }
        _ => None,
    }
}

/// The length of the polynomial quadratic with control points `p0, p1,
/// p2`, in closed form. With `a = p0 - 2 p1 + p2`, `b = p1 - p0`,
/// `C'(t) = 2 (a t + b)` and
/// `L = 2 sqrt(A) [F(u)]_{u0}^{u1}`, `F(u) = (u sqrt(u^2 + k^2) + k^2 asinh(u / k)) / 2`,
/// where `A = a.a`, `u0 = a.b / A`, `u1 = u0 + 1`, `k^2 = (A b.b - (a.b)^2) / A^2`.
/// `None` where the formula would cancel badly (`|u0|` over 8: the curve
/// is nearly a uniformly traced segment, and quadrature is exact enough).
///
/// ```
/// // The parabola y = x^2 on [0, 1]: (0,0), (0.5,0), (1,1).
/// let l = gputess::curve::arclength::quadratic_length(&[0.0, 0.0], &[0.5, 0.0], &[1.0, 1.0]).unwrap();
/// let exact = (5f64.sqrt() / 2.0) + 2f64.asinh() / 4.0;
/// assert!((l - exact).abs() < 1e-15);
/// ```
#[must_use]
pub fn quadratic_length(p0: &[f64], p1: &[f64], p2: &[f64]) -> Option<f64> {
    let m = p0
        .iter()
        .chain(p1)
        .chain(p2)
        .fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 || !m.is_finite() {
        return (m == 0.0).then_some(0.0);
    }
    // Work at unit scale so that the squares stay in range.
    let a: Vec<f64> = (0..p0.len())
        .map(|c| (p0[c] - 2.0 * p1[c] + p2[c]) / m)
        .collect();
    let b: Vec<f64> = (0..p0.len()).map(|c| (p1[c] - p0[c]) / m).collect();
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let big_a = dot(&a, &a);
    let ab = dot(&a, &b);
    let bb = dot(&b, &b);
    if big_a == 0.0 {
        return Some(2.0 * bb.sqrt() * m);
    }
    let u0 = ab / big_a;
    if u0.abs() > 8.0 {
        return None;
    }
    let u1 = u0 + 1.0;
    let k2 = ((big_a * bb - ab * ab) / (big_a * big_a)).max(0.0);
    let k = k2.sqrt();
    let f = |u: f64| {
        let r = (u * u + k2).sqrt();
        let log_term = if k > 0.0 { k2 * (u / k).asinh() } else { 0.0 };
        0.5 * (u * r + log_term)
    };
    let f_abs = |u: f64| if k > 0.0 { f(u) } else { 0.5 * u * u.abs() };
    Some(2.0 * big_a.sqrt() * (f_abs(u1) - f_abs(u0)) * m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::BezierCurve;
    use rand::{Rng, SeedableRng};

    fn gauss_kronrod(f: impl Fn(f64) -> f64) -> (f64, f64) {
        let mut k = KRONROD_WEIGHTS[7] * f(0.0);
        let mut g = GAUSS_7_WEIGHTS[3] * f(0.0);
        for j in 0..7 {
            let x = KRONROD_NODES[j];
            let v = f(x) + f(-x);
            k += KRONROD_WEIGHTS[j] * v;
            if j % 2 == 1 {
                g += GAUSS_7_WEIGHTS[j / 2] * v;
            }
        }
        (k, g)
    }

    #[test]
    fn quadrature_rules_are_exact_to_their_degree() {
        // Any wrong digit in a node or weight breaks exactness.
        for power in 0..=22 {
            let exact = if power % 2 == 1 {
                0.0
            } else {
                2.0 / (power as f64 + 1.0)
            };
            let (k, g) = gauss_kronrod(|x| x.powi(power));
            assert!(
                (k - exact).abs() < 1e-15,
                "Kronrod x^{power}: {k} vs {exact}"
            );
            if power <= 13 {
                assert!((g - exact).abs() < 1e-15, "Gauss-7 x^{power}: {g}");
            }
            if power <= 15 {
                let gl: f64 = GAUSS_LEGENDRE_8
                    .iter()
                    .map(|&(x, w)| w * (x.powi(power) + (-x).powi(power)))
                    .sum();
                assert!((gl - exact).abs() < 1e-15, "Gauss-8 x^{power}: {gl}");
            }
        }
        let (k, _) = gauss_kronrod(|x| x.powi(24));
        assert!((k - 2.0 / 25.0).abs() > 1e-12, "x^24 should not be exact");
    }

    #[test]
    fn segments_and_straight_curves() {
        let c = BezierCurve::from_points(&[[1.0, 1.0], [4.0, 5.0]]).unwrap();
        assert_eq!(arc_length(c.view(), 1e-12).unwrap(), 5.0);
        // A straight cubic traced unevenly: the speed has no kink.
        let c =
            BezierCurve::from_points(&[[0.0, 0.0], [3.0, 4.0], [3.3, 4.4], [6.0, 8.0]]).unwrap();
        let s = ArcLengthTable::new(c.view(), 1e-12).unwrap().length();
        assert!((s - 10.0).abs() < 1e-11, "{s}");
        // A straight cubic that turns back: length 1 + 1 + 1 from 0 to 1.5 and back.
        let c = BezierCurve::from_points(&[[0.0], [3.0], [-2.0], [1.0]]).unwrap();
        let exact = reference_by_roots_1d(&[0.0, 3.0, -2.0, 1.0]);
        let s = ArcLengthTable::new(c.view(), 1e-12).unwrap().length();
        assert!((s - exact).abs() < 1e-10 * exact, "{s} vs {exact}");
    }

    /// Length of a 1D cubic: the total variation, from the roots of C'.
    fn reference_by_roots_1d(p: &[f64; 4]) -> f64 {
        let c = BezierCurve::from_slices(&p.map(|x| [x])).unwrap();
        // C'(t) = 3[(p1-p0)(1-t)^2 + 2(p2-p1)t(1-t) + (p3-p2)t^2].
        let (a, b, d) = (p[1] - p[0], p[2] - p[1], p[3] - p[2]);
        let qa = a - 2.0 * b + d;
        let qb = 2.0 * (b - a);
        let qc = a;
        let disc = qb * qb - 4.0 * qa * qc;
        let mut ts = vec![0.0, 1.0];
        if disc > 0.0 {
            for r in [
                (-qb - disc.sqrt()) / (2.0 * qa),
                (-qb + disc.sqrt()) / (2.0 * qa),
            ] {
                if r > 0.0 && r < 1.0 {
                    ts.push(r);
                }
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.windows(2)
            .map(|w| (c.eval(w[1])[0] - c.eval(w[0])[0]).abs())
            .sum()
    }

    #[test]
    fn circle_arcs_match_r_theta() {
        for &(theta, r) in &[
            (0.3, 1.0),
            (std::f64::consts::FRAC_PI_2, 2.5),
            (2.5, 1e-3),
            (1.0, 1e200),
        ] {
            let h: f64 = theta / 2.0;
            let w = h.cos();
            let c = BezierCurve::from_points(&[
                [r, 0.0],
                [r, r * h.tan()],
                [r * theta.cos(), r * theta.sin()],
            ])
            .unwrap()
            .with_weights(vec![1.0, w, 1.0])
            .unwrap();
            let s = arc_length(c.view(), 1e-12).unwrap();
            let exact = r * theta;
            assert!(
                (s - exact).abs() <= 1e-12 * exact * 4.0,
                "theta {theta} r {r}: {s} vs {exact}"
            );
        }
    }

    /// The length of a rational quadratic by an independent route: split
    /// at t = 1/2 (homogeneous de Casteljau), and reparametrise each half
    /// so that its end weights are equal (w_i -> w_i r^i, the same point
    /// set), until every piece's weights are within a ratio of 4; then
    /// integrate those benign pieces.
    fn length_by_balanced_halves(p: [[f64; 2]; 3], w: [f64; 3]) -> f64 {
        let ratio =
            w.iter().fold(0.0f64, |m, &x| m.max(x)) / w.iter().fold(f64::MAX, |m, &x| m.min(x));
        if ratio <= 4.0 {
            let c = BezierCurve::from_points(&p)
                .unwrap()
                .with_weights(w.to_vec())
                .unwrap();
            return ArcLengthTable::new(c.view(), 1e-13).unwrap().length();
        }
        let h: Vec<[f64; 3]> = (0..3)
            .map(|i| [w[i] * p[i][0], w[i] * p[i][1], w[i]])
            .collect();
        let mix = |a: [f64; 3], b: [f64; 3]| {
            [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ]
        };
        let (h01, h12) = (mix(h[0], h[1]), mix(h[1], h[2]));
        let h012 = mix(h01, h12);
        let balanced = |q: [[f64; 3]; 3]| {
            // r = sqrt(w0 / w2) makes both ends w0.
            let r = (q[0][2] / q[2][2]).sqrt();
            let weights = [q[0][2], q[1][2] * r, q[2][2] * r * r];
            let points = [0, 1, 2].map(|i| [q[i][0] / q[i][2], q[i][1] / q[i][2]]);
            length_by_balanced_halves(points, weights)
        };
        balanced([h[0], h01, h012]) + balanced([h012, h12, h[2]])
    }

    #[test]
    fn rational_curves_with_weights_far_apart_find_their_peaks() {
        // Weights W in the middle squeeze the curve's run from P0 to P1
        // into t < ~1/W, and back to P2 into t > 1 - 1/W; W at an end
        // squeezes the run to P2 into t ~ 1/sqrt(W). Before, the rules
        // agreed on missing the run (W = 1e10 gave 1.41 for 2.83).
        let p = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]];
        for exponent in [2, 4, 6, 8, 10, 12, 14] {
            let big = 10f64.powi(exponent);
            for w in [[1.0, big, 1.0], [1.0, 1.0, big], [big, 1.0, 1.0]] {
                let c = BezierCurve::from_points(&p)
                    .unwrap()
                    .with_weights(w.to_vec())
                    .unwrap();
                let s = ArcLengthTable::new(c.view(), 1e-12).unwrap().length();
                let reference = length_by_balanced_halves(p, w);
                assert!(
                    (s - reference).abs() <= 1e-10 * reference,
                    "weights {w:?}: {s} against {reference}"
                );
            }
        }
        // Past what f64 parameters resolve next to t = 1: refused, not
        // a number.
        let c = BezierCurve::from_points(&p)
            .unwrap()
            .with_weights(vec![1.0, 1e20, 1.0])
            .unwrap();
        match ArcLengthTable::new(c.view(), 1e-12) {
            Err(Error::InvalidCurve {
                problem: crate::CurveError::ArcLengthUnresolved { to, .. },
                ..
            }) => assert_eq!(to, 1.0),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn quadratic_closed_form_matches_quadrature() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut checked = 0;
        for _ in 0..2000 {
            let p: Vec<[f64; 2]> = (0..3)
                .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
                .collect();
            let c = BezierCurve::from_points(&p).unwrap();
            let numeric = ArcLengthTable::new(c.view(), 1e-14).unwrap().length();
            if let Some(exact) = quadratic_length(&p[0], &p[1], &p[2]) {
                assert!(
                    (exact - numeric).abs() <= 1e-13 * numeric,
                    "{p:?}: {exact} vs {numeric}"
                );
                checked += 1;
            }
        }
        assert!(checked > 1900, "closed form used for {checked}");
        // A collinear quadratic that turns back (k = 0): length by hand.
        let l = quadratic_length(&[0.0, 0.0], &[2.0, 0.0], &[0.0, 0.0]).unwrap();
        assert!((l - 2.0).abs() < 1e-15, "{l}");
    }

    #[test]
    fn random_curves_meet_the_requested_accuracy() {
        // Reference: the same integral at 1e-15 with every interval split
        // in four more, so that its own error is far below the checks.
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut worst: f64 = 0.0;
        for case in 0..300 {
            let degree = 1 + case % 9;
            let dim = 1 + case % 4;
            let coords: Vec<f64> = (0..(degree + 1) * dim)
                .map(|_| rng.random::<f64>() * 100.0)
                .collect();
            let mut c = BezierCurve::new(dim, coords).unwrap();
            if case % 3 == 0 {
                let w = (0..=degree)
                    .map(|_| 0.2 + rng.random::<f64>() * 3.0)
                    .collect();
                c = c.with_weights(w).unwrap();
            }
            let table = ArcLengthTable::new(c.view(), 1e-10).unwrap();
            let fine = refined_length(&c);
            let rel = (table.length() - fine).abs() / fine;
            worst = worst.max(rel);
            assert!(
                rel <= 1e-10,
                "case {case}: {} vs {fine} ({rel:e})",
                table.length()
            );
            assert!(table.error_estimate() <= 1e-10 * fine * 1.01);
        }
        assert!(worst > 0.0);
    }

    fn refined_length(c: &BezierCurve) -> f64 {
        let table = ArcLengthTable::new(c.view(), 1e-14).unwrap();
        let mut speed = Speed::new(c.view());
        table
            .knots()
            .windows(2)
            .map(|w| {
                let h = (w[1] - w[0]) / 4.0;
                (0..4)
                    .map(|q| {
                        speed
                            .kronrod(w[0] + q as f64 * h, w[0] + (q + 1) as f64 * h)
                            .0
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
            * speed.unscale(1.0)
    }

    #[test]
    fn equal_length_params_split_the_length_evenly() {
        let c =
            BezierCurve::from_points(&[[0.0, 0.0], [1.0, 3.0], [4.0, -2.0], [5.0, 1.0]]).unwrap();
        let table = ArcLengthTable::new(c.view(), 1e-12).unwrap();
        let n = 33;
        let ts = table.equal_length_params(n);
        assert_eq!((ts[0], ts[n - 1]), (0.0, 1.0));
        for (j, &t) in ts.iter().enumerate() {
            let s = table.length_at(t);
            let want = table.length() * j as f64 / (n - 1) as f64;
            assert!(
                (s - want).abs() <= 1e-11 * table.length(),
                "sample {j}: {s} vs {want}"
            );
        }
        assert!(ts.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn small_curves_far_from_the_origin_finish() {
        // Radius 1 at 1e5 and 1e300: the speed's digits would cancel
        // without the move to P0, and rounding noise must not split forever.
        for centre in [1e5, 1e300] {
            let (theta, r): (f64, f64) = (1.5, 1.0);
            let h = theta / 2.0;
            let c = BezierCurve::from_points(&[
                [centre + r, 0.0],
                [centre + r, r * h.tan()],
                [centre + r * theta.cos(), r * theta.sin()],
            ])
            .unwrap()
            .with_weights(vec![1.0, h.cos(), 1.0])
            .unwrap();
            let s = ArcLengthTable::new(c.view(), 1e-12).unwrap().length();
            // The control points themselves round at 1e300 * 2^-53.
            let slack = if centre > 1e100 { 1.0 } else { 1e-9 };
            assert!((s - r * theta).abs() <= slack, "centre {centre}: {s}");
        }
    }

    #[test]
    fn bad_accuracy_is_refused() {
        let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]).unwrap();
        for a in [0.0, -1e-9, 1.0, 2.0, f64::NAN, f64::INFINITY] {
            let e = arc_length(c.view(), a).unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::InvalidOption {
                        option: "accuracy",
                        ..
                    }
                ),
                "{e}"
            );
        }
    }
}
