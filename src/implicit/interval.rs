//! Interval arithmetic with outward rounding: an enclosure of every value
//! an [`Expr`] takes over a box, for proving that a cell holds no zero.
//!
//! Rust (like WGSL) has no directed rounding, so every endpoint computed
//! in round-to-nearest is moved outward: by one ulp after `+ - * /` and
//! `sqrt` (correctly rounded, so the exact result lies within half an ulp),
//! and by [`LIBRARY_ULPS`] after the library's transcendental functions
//! (within a few ulps of the exact value in every libm we know of).
//!
//! An interval also says whether the whole box lies in the function's
//! domain ([`Interval::total`]); the enclosure covers the values where the
//! function is defined, and is empty where it is defined nowhere.
//!
//! ```
//! use gputess::implicit::{Expr, Interval};
//! let f = Expr::parse("x^2 + y^2 - 36")?;
//! let far = f.interval(&[Interval::new(7.0, 8.0), Interval::new(0.0, 1.0), Interval::point(0.0)]);
//! assert!(far.lo > 0.0); // proved: no zero in [7, 8] x [0, 1]
//! let near = f.interval(&[Interval::new(5.0, 7.0), Interval::new(-1.0, 1.0), Interval::point(0.0)]);
//! assert!(near.contains(0.0));
//! # Ok::<(), gputess::implicit::ExprError>(())
//! ```

use super::expr::{integer_exponent, Binary, Expr, Unary};
use std::f64::consts::{FRAC_PI_2, PI};

/// Ulps added outward after a library function (sin, exp, ...).
pub const LIBRARY_ULPS: u32 = 4;

/// A closed interval [lo, hi] of f64 (empty when lo > hi), with whether
/// the function was defined on the whole box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end (may be -inf).
    pub lo: f64,
    /// Upper end (may be +inf).
    pub hi: f64,
    /// True when every point of the box is in the function's domain.
    pub total: bool,
}

impl Interval {
    /// [lo, hi], total.
    pub const fn new(lo: f64, hi: f64) -> Self {
        Interval {
            lo,
            hi,
            total: true,
        }
    }

    /// [v, v].
    pub const fn point(v: f64) -> Self {
        Interval::new(v, v)
    }

    /// The whole line.
    pub const ENTIRE: Interval = Interval::new(f64::NEG_INFINITY, f64::INFINITY);

    /// No value (the function is defined nowhere on the box).
    pub const EMPTY: Interval = Interval {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        total: false,
    };

    /// Whether no value lies inside.
    pub fn is_empty(&self) -> bool {
        !(self.lo <= self.hi)
    }

    /// Whether `v` lies inside.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    fn with_total(mut self, total: bool) -> Self {
        self.total = self.total && total;
        self
    }

    /// Moves both ends outward by `ulps`.
    fn widen(self, ulps: u32) -> Self {
        if self.is_empty() {
            return Interval::EMPTY;
        }
        let (mut lo, mut hi) = (self.lo, self.hi);
        // An infinite end stays where it is: +inf as a lower end means the
        // value overflowed, which `Expr::interval` turns into "undefined".
        for _ in 0..ulps {
            if lo.is_finite() {
                lo = lo.next_down();
            }
            if hi.is_finite() {
                hi = hi.next_up();
            }
        }
        Interval { lo, hi, ..self }
    }

    /// [`Interval::widen`] for results of `+ - *` and integer powers,
    /// where an end that is exactly zero is exact (a rounded sum is zero
    /// only when the exact one is; products are made zero only by a zero
    /// factor, see [`end_product`]) and stays, so that a derivative such
    /// as 2y on y in [0, 1] keeps its sign.
    fn widen_arithmetic(self, ulps: u32) -> Self {
        let widened = self.widen(ulps);
        Interval {
            lo: if self.lo == 0.0 { 0.0 } else { widened.lo },
            hi: if self.hi == 0.0 { 0.0 } else { widened.hi },
            ..widened
        }
    }

    /// A monotone increasing `f` applied to both ends, widened.
    fn increasing(self, f: impl Fn(f64) -> f64, ulps: u32) -> Self {
        Interval {
            lo: f(self.lo),
            hi: f(self.hi),
            total: self.total,
        }
        .widen(ulps)
    }

    /// Restricts to the domain [lo, hi]: the part outside is dropped and
    /// makes the result partial.
    fn restrict(self, lo: f64, hi: f64) -> Self {
        if self.is_empty() {
            return Interval::EMPTY;
        }
        let total = self.total && self.lo >= lo && self.hi <= hi;
        let clipped = Interval {
            lo: self.lo.max(lo),
            hi: self.hi.min(hi),
            total,
        };
        if clipped.is_empty() {
            Interval::EMPTY
        } else {
            clipped
        }
    }
}

/// The product of two ends, with 0 * inf = 0 (the limit of an end that is
/// exactly zero times any bounded value).
///
/// A product of non-zero ends that underflows to zero becomes the smallest
/// subnormal of its sign instead, so that zero ends are always exact.
fn end_product(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        0.0
    } else {
        let p = a * b;
        if p == 0.0 {
            f64::from_bits(1).copysign(a.signum() * b.signum())
        } else {
            p
        }
    }
}

fn add(a: Interval, b: Interval) -> Interval {
    Interval {
        lo: a.lo + b.lo,
        hi: a.hi + b.hi,
        total: a.total && b.total,
    }
    .widen_arithmetic(1)
}

fn neg(a: Interval) -> Interval {
    Interval {
        lo: -a.hi,
        hi: -a.lo,
        total: a.total,
    }
}

fn mul(a: Interval, b: Interval) -> Interval {
    let products = [
        end_product(a.lo, b.lo),
        end_product(a.lo, b.hi),
        end_product(a.hi, b.lo),
        end_product(a.hi, b.hi),
    ];
    Interval {
        lo: products.iter().copied().fold(f64::INFINITY, f64::min),
        hi: products.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        total: a.total && b.total,
    }
    .widen_arithmetic(1)
}

fn recip(b: Interval) -> Interval {
    if b.lo > 0.0 || b.hi < 0.0 {
        Interval {
            lo: 1.0 / b.hi,
            hi: 1.0 / b.lo,
            total: b.total,
        }
        .widen(1)
    } else if b.lo == 0.0 && b.hi == 0.0 {
        Interval::EMPTY
    } else if b.lo == 0.0 {
        Interval {
            lo: 1.0 / b.hi,
            hi: f64::INFINITY,
            total: false,
        }
        .widen(1)
    } else if b.hi == 0.0 {
        Interval {
            lo: f64::NEG_INFINITY,
            hi: 1.0 / b.lo,
            total: false,
        }
        .widen(1)
    } else {
        Interval {
            total: false,
            ..Interval::ENTIRE
        }
    }
}

fn powi(a: Interval, n: i32) -> Interval {
    if n == 0 {
        return Interval::point(1.0).with_total(a.total);
    }
    if n < 0 {
        return recip(powi(a, -n));
    }
    let m = n as u32;
    // x^n is zero only at x = 0; an underflow to zero becomes the smallest
    // subnormal of its sign, so that zero ends stay exact.
    let power = |x: f64| {
        let p = x.powi(n);
        if p == 0.0 && x != 0.0 {
            f64::from_bits(1).copysign(if n % 2 == 0 { 1.0 } else { x })
        } else {
            p
        }
    };
    // Rounding: repeated multiplication in powi makes up to m - 1
    // roundings; widen by m ulps.
    if n % 2 == 1 || a.lo >= 0.0 {
        Interval {
            lo: power(a.lo),
            hi: power(a.hi),
            total: a.total,
        }
        .widen_arithmetic(m)
    } else if a.hi <= 0.0 {
        Interval {
            lo: power(a.hi),
            hi: power(a.lo),
            total: a.total,
        }
        .widen_arithmetic(m)
    } else {
        Interval {
            lo: 0.0,
            hi: power(a.lo).max(power(a.hi)),
            total: a.total,
        }
        .widen_arithmetic(m)
        .restrict(0.0, f64::INFINITY)
        .with_total(a.total)
    }
}

/// Whether `lo <= offset + k * period <= hi` for some integer k, decided
/// conservatively (a near miss counts as a hit).
fn hits(lo: f64, hi: f64, offset: f64, period: f64) -> bool {
    let k = ((lo - offset) / period).ceil();
    let at = offset + k * period;
    let slack = 1e-12 * (1.0 + lo.abs().max(hi.abs()));
    at <= hi + slack || offset + (k - 1.0) * period >= lo - slack
}

/// sin or cos over `a`: the ends' values, widened to 1 (or -1) where the
/// interval holds a maximum at `peak + 2k pi` (or a minimum half a turn
/// later).
fn periodic(a: Interval, f: fn(f64) -> f64, peak: f64) -> Interval {
    if a.is_empty() {
        return Interval::EMPTY;
    }
    if !(a.hi - a.lo < 2.0 * PI) {
        return Interval::new(-1.0, 1.0).with_total(a.total);
    }
    let (v0, v1) = (f(a.lo), f(a.hi));
    let mut lo = v0.min(v1);
    let mut hi = v0.max(v1);
    if hits(a.lo, a.hi, peak, 2.0 * PI) {
        hi = 1.0;
    }
    if hits(a.lo, a.hi, peak - PI, 2.0 * PI) {
        lo = -1.0;
    }
    Interval {
        lo,
        hi,
        total: a.total,
    }
    .widen(LIBRARY_ULPS)
    .restrict(-1.0, 1.0)
    .with_total(a.total)
}

fn sin(a: Interval) -> Interval {
    periodic(a, f64::sin, FRAC_PI_2)
}

fn cos(a: Interval) -> Interval {
    periodic(a, f64::cos, 0.0)
}

fn tan(a: Interval) -> Interval {
    if a.is_empty() {
        return Interval::EMPTY;
    }
    if !(a.hi - a.lo < PI) || hits(a.lo, a.hi, FRAC_PI_2, PI) {
        // A pole inside: tan is undefined there and unbounded around it.
        return Interval {
            total: false,
            ..Interval::ENTIRE
        };
    }
    a.increasing(f64::tan, LIBRARY_ULPS)
}

fn atan2(y: Interval, x: Interval) -> Interval {
    if y.is_empty() || x.is_empty() {
        return Interval::EMPTY;
    }
    let total = y.total && x.total && !(y.contains(0.0) && x.contains(0.0));
    // The branch cut (the negative x axis) or the origin inside: the whole
    // range. Otherwise the box is a convex set off the cut and away from
    // the origin, whose angles are spanned by its corners.
    if x.lo <= 0.0 && y.contains(0.0) {
        return Interval::new(-PI, PI).widen(LIBRARY_ULPS).with_total(total);
    }
    let corners = [
        y.lo.atan2(x.lo),
        y.lo.atan2(x.hi),
        y.hi.atan2(x.lo),
        y.hi.atan2(x.hi),
    ];
    Interval {
        lo: corners.iter().copied().fold(f64::INFINITY, f64::min),
        hi: corners.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        total,
    }
    .widen(LIBRARY_ULPS)
}

fn unary(op: Unary, a: Interval) -> Interval {
    if a.is_empty() {
        return Interval::EMPTY;
    }
    // Values every libm gives exactly: kept exact, so that sin(pi y) on
    // an edge at y = 0 is 0 and its derivatives keep their signs.
    if a.lo == a.hi {
        let exact = match (op, a.lo) {
            (Unary::Sin | Unary::Tan | Unary::Asin | Unary::Atan, 0.0) => Some(0.0),
            (Unary::Cos | Unary::Exp, 0.0) => Some(1.0),
            (Unary::Ln | Unary::Log, 1.0) => Some(0.0),
            _ => None,
        };
        if let Some(v) = exact {
            return Interval::point(v).with_total(a.total);
        }
    }
    let log_of = |a: Interval, f: fn(f64) -> f64| {
        let r = a.restrict(0.0, f64::INFINITY);
        if r.is_empty() || r.hi == 0.0 {
            return Interval::EMPTY;
        }
        // ln 0 is not a value: the domain is x > 0.
        r.with_total(r.lo > 0.0).increasing(f, LIBRARY_ULPS)
    };
    match op {
        Unary::Neg => neg(a),
        Unary::Sin => sin(a),
        Unary::Cos => cos(a),
        Unary::Tan => tan(a),
        Unary::Asin => a.restrict(-1.0, 1.0).increasing(f64::asin, LIBRARY_ULPS),
        Unary::Acos => {
            let r = a.restrict(-1.0, 1.0);
            if r.is_empty() {
                return Interval::EMPTY;
            }
            Interval {
                lo: r.hi.acos(),
                hi: r.lo.acos(),
                total: r.total,
            }
            .widen(LIBRARY_ULPS)
        }
        Unary::Atan => a.increasing(f64::atan, LIBRARY_ULPS),
        Unary::Exp => a
            .increasing(f64::exp, LIBRARY_ULPS)
            .restrict(0.0, f64::INFINITY)
            .with_total(a.total),
        Unary::Ln => log_of(a, f64::ln),
        Unary::Log => log_of(a, f64::log10),
        Unary::Sqrt => {
            let r = a.restrict(0.0, f64::INFINITY);
            if r.is_empty() {
                return Interval::EMPTY;
            }
            r.increasing(f64::sqrt, 1)
                .restrict(0.0, f64::INFINITY)
                .with_total(r.total)
        }
        Unary::Abs => {
            if a.lo >= 0.0 {
                a
            } else if a.hi <= 0.0 {
                neg(a)
            } else {
                Interval {
                    lo: 0.0,
                    hi: (-a.lo).max(a.hi),
                    total: a.total,
                }
            }
        }
        Unary::Floor => Interval {
            lo: a.lo.floor(),
            hi: a.hi.floor(),
            total: a.total,
        },
    }
}

/// `a^b` for a real exponent: exp(b ln a) on a > 0, 0 at a = 0 when b > 0.
fn real_pow(a: Interval, b: Interval) -> Interval {
    if a.is_empty() || b.is_empty() {
        return Interval::EMPTY;
    }
    let base = a.restrict(0.0, f64::INFINITY);
    if base.is_empty() {
        return Interval::EMPTY;
    }
    let zero_ok = b.lo > 0.0;
    let total = base.total && (base.lo > 0.0 || zero_ok) && b.total;
    if base.hi == 0.0 {
        return if b.hi > 0.0 {
            Interval::point(0.0).with_total(total)
        } else {
            Interval::EMPTY
        };
    }
    let ln_base = Interval {
        lo: if base.lo > 0.0 {
            base.lo.ln()
        } else {
            f64::NEG_INFINITY
        },
        hi: base.hi.ln(),
        total: true,
    }
    .widen(LIBRARY_ULPS);
    let mut r = unary(Unary::Exp, mul(ln_base, b));
    if base.lo == 0.0 && b.hi > 0.0 {
        r.lo = r.lo.min(0.0);
    }
    r.with_total(total)
}

fn binary(op: Binary, a: Interval, b: Interval) -> Interval {
    if a.is_empty() || b.is_empty() {
        return Interval::EMPTY;
    }
    match op {
        Binary::Add => add(a, b),
        Binary::Sub => add(a, neg(b)),
        Binary::Mul => mul(a, b),
        Binary::Div => {
            let r = recip(b);
            if r.is_empty() {
                return Interval::EMPTY;
            }
            mul(a, r).with_total(r.total)
        }
        Binary::Pow => real_pow(a, b),
        Binary::Atan2 => atan2(a, b),
        Binary::Min => Interval {
            lo: a.lo.min(b.lo),
            hi: a.hi.min(b.hi),
            total: a.total && b.total,
        },
        Binary::Max => Interval {
            lo: a.lo.max(b.lo),
            hi: a.hi.max(b.hi),
            total: a.total && b.total,
        },
    }
}

impl Expr {
    /// An enclosure of the values over the box `b` = (x, y, z) ranges.
    /// Proof of no zero: `!r.contains(0.0)`; empty when the function is
    /// defined nowhere on the box.
    pub fn interval(&self, b: &[Interval; 3]) -> Interval {
        let r = match self {
            Expr::Number(v) => Interval::point(*v),
            Expr::Var(v) => b[v.index()],
            Expr::Unary(op, a) => unary(*op, a.interval(b)),
            Expr::Binary(Binary::Pow, a, e) => match integer_exponent(e) {
                Some(n) => powi(a.interval(b), n),
                None => real_pow(a.interval(b), e.interval(b)),
            },
            Expr::Binary(op, a, c) => binary(*op, a.interval(b), c.interval(b)),
        };
        settle(r)
    }
}

/// Overflow: an infinite end is an enclosure still, but the value itself
/// (NaN in `Expr::value`) is outside the domain there.
fn settle(r: Interval) -> Interval {
    if r.lo == f64::INFINITY || r.hi == f64::NEG_INFINITY {
        return Interval::EMPTY;
    }
    r.with_total(r.lo.is_finite() && r.hi.is_finite())
}

/// An enclosure of a value and of its partial derivatives over a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalJet {
    /// The value's enclosure.
    pub value: Interval,
    /// Enclosures of d/dx, d/dy, d/dz; [`Interval::ENTIRE`] where the
    /// function may not be differentiable (a kink of `abs`, `min`, `max`)
    /// or may jump (`floor`).
    pub gradient: [Interval; 3],
}

fn scale_gradient(g: [Interval; 3], s: Interval) -> [Interval; 3] {
    g.map(|d| mul(d, s))
}

fn sum_gradients(a: [Interval; 3], b: [Interval; 3]) -> [Interval; 3] {
    [add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2])]
}

fn hull(a: Interval, b: Interval) -> Interval {
    Interval {
        lo: a.lo.min(b.lo),
        hi: a.hi.max(b.hi),
        total: a.total && b.total,
    }
}

/// Where a derivative may not exist: every derivative unknown.
const UNKNOWN: [Interval; 3] = [Interval::ENTIRE; 3];

impl Expr {
    /// Enclosures of the value and the gradient over the box `b`, by
    /// forward differentiation in interval arithmetic. A derivative that
    /// excludes 0 proves f monotone along that axis on the box (where f is
    /// defined on all of it, [`Interval::total`]).
    pub fn interval_jet(&self, b: &[Interval; 3]) -> IntervalJet {
        let zero = [Interval::point(0.0); 3];
        let (value, gradient) = match self {
            Expr::Number(v) => (Interval::point(*v), zero),
            Expr::Var(v) => {
                let mut g = zero;
                g[v.index()] = Interval::point(1.0);
                (b[v.index()], g)
            }
            Expr::Unary(op, a) => {
                let IntervalJet {
                    value: u,
                    gradient: du,
                } = a.interval_jet(b);
                let v = unary(*op, u);
                let one = Interval::point(1.0);
                let slope = match op {
                    Unary::Neg => Interval::point(-1.0),
                    Unary::Sin => cos(u),
                    Unary::Cos => neg(sin(u)),
                    Unary::Tan => add(one, mul(v, v)),
                    Unary::Asin | Unary::Acos => {
                        let s = recip(unary(Unary::Sqrt, add(one, neg(mul(u, u)))));
                        if *op == Unary::Asin {
                            s
                        } else {
                            neg(s)
                        }
                    }
                    Unary::Atan => recip(add(one, mul(u, u))),
                    Unary::Exp => v,
                    Unary::Ln => recip(u),
                    Unary::Log => recip(mul(u, Interval::point(std::f64::consts::LN_10).widen(1))),
                    Unary::Sqrt => recip(mul(Interval::point(2.0), v)),
                    Unary::Abs => {
                        if u.lo > 0.0 {
                            one
                        } else if u.hi < 0.0 {
                            Interval::point(-1.0)
                        } else {
                            return IntervalJet {
                                value: v,
                                gradient: UNKNOWN,
                            };
                        }
                    }
                    Unary::Floor => {
                        if u.lo.floor() == u.hi.floor() {
                            Interval::point(0.0)
                        } else {
                            return IntervalJet {
                                value: v,
                                gradient: UNKNOWN,
                            };
                        }
                    }
                };
                (v, scale_gradient(du, slope))
            }
            Expr::Binary(Binary::Pow, a, e) if integer_exponent(e).is_some() => {
                let n = integer_exponent(e).unwrap_or(0);
                let IntervalJet {
                    value: u,
                    gradient: du,
                } = a.interval_jet(b);
                let slope = mul(Interval::point(f64::from(n)), powi(u, n - 1));
                (powi(u, n), scale_gradient(du, slope))
            }
            Expr::Binary(op, a, c) => {
                let IntervalJet {
                    value: u,
                    gradient: du,
                } = a.interval_jet(b);
                let IntervalJet {
                    value: w,
                    gradient: dw,
                } = c.interval_jet(b);
                let v = binary(*op, u, w);
                let gradient = match op {
                    Binary::Add => sum_gradients(du, dw),
                    Binary::Sub => sum_gradients(du, dw.map(neg)),
                    Binary::Mul => sum_gradients(scale_gradient(du, w), scale_gradient(dw, u)),
                    Binary::Div => {
                        let r = recip(w);
                        scale_gradient(sum_gradients(du, scale_gradient(dw, neg(v))), r)
                    }
                    Binary::Pow => {
                        // d(u^w) = u^w (w / u du + ln(u) dw), on u > 0.
                        let ln_u = unary(Unary::Ln, u);
                        let part = sum_gradients(
                            scale_gradient(du, mul(w, recip(u))),
                            scale_gradient(dw, ln_u),
                        );
                        scale_gradient(part, v)
                    }
                    Binary::Atan2 => {
                        // d atan2(u, w) = (w du - u dw) / (u^2 + w^2).
                        let r2 = recip(add(powi(u, 2), powi(w, 2)));
                        scale_gradient(
                            sum_gradients(scale_gradient(du, w), scale_gradient(dw, neg(u))),
                            r2,
                        )
                    }
                    Binary::Min | Binary::Max => {
                        let first = if *op == Binary::Min {
                            u.hi < w.lo
                        } else {
                            u.lo > w.hi
                        };
                        let second = if *op == Binary::Min {
                            w.hi < u.lo
                        } else {
                            w.lo > u.hi
                        };
                        if first {
                            du
                        } else if second {
                            dw
                        } else {
                            // Either may be chosen; min and max are
                            // continuous, and a one-sided derivative lies
                            // between the two.
                            [hull(du[0], dw[0]), hull(du[1], dw[1]), hull(du[2], dw[2])]
                        }
                    }
                };
                (v, gradient)
            }
        };
        let value = settle(value);
        let gradient = gradient.map(|d| {
            if d.is_empty() || d.lo.is_nan() || d.hi.is_nan() {
                Interval::ENTIRE
            } else {
                d
            }
        });
        IntervalJet { value, gradient }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value at random points of random boxes lies in the box's
    /// enclosure, for expressions that use every operation.
    #[test]
    fn enclosures_hold_on_random_boxes() {
        let expressions = [
            "x^2 + y^2 - 36",
            "sin(3 * x) * cos(2 * y) - tan(x / 4)",
            "asin(x / 3) + acos(y / 3) + atan(x * y)",
            "exp(x) - ln(y) + log(x * y) + sqrt(x - y)",
            "abs(x - y) + floor(x * 2) + min(x, y) * max(y, -x)",
            "atan2(y, x) + pow(x, y) + x^-3 + (x - 1) / (y + 0.5)",
            "(x^2 + y^2)^2 - 2 * (x^2 - y^2) + 1 - 1.1^4",
            "x^4 - y^3 + 1e-3 / (x^2 + 1e-9)",
        ];
        let mut state = 777u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for text in expressions {
            let f = Expr::parse(text).unwrap();
            for _ in 0..3000 {
                let (cx, cy) = (next() * 12.0 - 6.0, next() * 12.0 - 6.0);
                let (wx, wy) = (next().powi(3) * 4.0, next().powi(3) * 4.0);
                let bx = Interval::new(cx - wx, cx + wx);
                let by = Interval::new(cy - wy, cy + wy);
                let enclosure = f.interval(&[bx, by, Interval::point(0.0)]);
                let mut defined_everywhere = true;
                for _ in 0..16 {
                    let p = [
                        bx.lo + next() * (bx.hi - bx.lo),
                        by.lo + next() * (by.hi - by.lo),
                        0.0,
                    ];
                    let v = f.value(p);
                    if v.is_nan() {
                        defined_everywhere = false;
                        continue;
                    }
                    assert!(
                        enclosure.contains(v),
                        "{text} at {p:?}: {v} outside {enclosure:?} of {bx:?} x {by:?}"
                    );
                }
                if enclosure.total {
                    assert!(
                        defined_everywhere,
                        "{text}: total on {bx:?} x {by:?} but undefined at a sample"
                    );
                }
            }
        }
    }

    #[test]
    fn domains_and_poles() {
        let at = |text: &str, x: (f64, f64)| {
            Expr::parse(text).unwrap().interval(&[
                Interval::new(x.0, x.1),
                Interval::point(0.0),
                Interval::point(0.0),
            ])
        };
        assert!(at("sqrt(x)", (-2.0, -1.0)).is_empty());
        let half = at("sqrt(x)", (-1.0, 4.0));
        assert!(!half.total && half.lo == 0.0 && half.hi >= 2.0);
        assert!(at("sqrt(x)", (1.0, 4.0)).total);
        assert!(!at("1 / x", (-1.0, 1.0)).total);
        assert!(at("1 / x", (0.0, 0.0)).is_empty());
        assert!(!at("tan(x)", (1.0, 2.0)).total);
        assert!(at("tan(x)", (-1.0, 1.0)).total);
        assert!(at("ln(x)", (-1.0, 0.0)).is_empty());
        let s = at("sin(x)", (1.0, 2.0));
        assert!(s.hi >= 1.0 && s.lo <= 1f64.sin());
        assert!(at("x^2", (-1.0, 2.0)).lo == 0.0);
        assert!(at("exp(x)", (800.0, 900.0)).is_empty());
    }
}
