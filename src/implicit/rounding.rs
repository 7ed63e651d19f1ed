//! A running error bound for evaluating an [`Expr`] in f32, as the GPU
//! kernels do: how far the f32 value can be from the exact one, to first
//! order, so that GPU-vs-CPU comparisons can tell a real disagreement from
//! rounding.
//!
//! Each operation's result carries a bound e propagated from its operands'
//! bounds plus its own rounding: u |v| for `+ - *` (correctly rounded in
//! Vulkan), 3 u |v| for `/` (2.5 ulp allowed), 2 u per multiplication of a
//! power by squaring, and [`super::LIBRARY_ULPS`] u |v| plus 2^-21 absolute
//! for the transcendental functions (whose accuracy Vulkan leaves to the
//! driver; these numbers hold for LLVM's, which lavapipe uses).

use super::expr::{binary_value, integer_exponent, real_pow, unary_value, Binary, Expr, Unary};

/// Half an f32 ulp of 1.
const U: f64 = f32::EPSILON as f64 * 0.5;

impl Expr {
    /// A bound on |f32 value - exact value| at `p`, when each coordinate
    /// reaches the kernel with an error of at most `coordinate_error`;
    /// infinite where the bound breaks down (near a pole, a floor step).
    pub fn f32_error_bound(&self, p: [f64; 3], coordinate_error: [f64; 3]) -> f64 {
        self.bound(p, coordinate_error).1
    }

    fn bound(&self, p: [f64; 3], ce: [f64; 3]) -> (f64, f64) {
        let library = f64::from(super::LIBRARY_ULPS) * U;
        match self {
            Expr::Number(v) => (*v, U * v.abs()),
            Expr::Var(var) => (p[var.index()], ce[var.index()]),
            Expr::Unary(op, a) => {
                let (x, ex) = a.bound(p, ce);
                let v = unary_value(*op, x);
                let slope = match op {
                    Unary::Neg => return (v, ex),
                    Unary::Abs => return (v, ex),
                    Unary::Floor => {
                        let step = (x - x.round()).abs();
                        return (v, if step <= ex { f64::INFINITY } else { 0.0 });
                    }
                    Unary::Sin | Unary::Cos => 1.0,
                    Unary::Tan => 1.0 + v * v,
                    Unary::Asin | Unary::Acos => {
                        1.0 / (1.0 - (x.abs() + ex).powi(2)).max(0.0).sqrt()
                    }
                    Unary::Atan => 1.0,
                    Unary::Exp => v.abs() * (1.0 + ex),
                    Unary::Ln | Unary::Log => 1.0 / (x.abs() - ex).max(0.0),
                    Unary::Sqrt => 0.5 / (x.abs() - ex).max(0.0).sqrt(),
                };
                let own = match op {
                    Unary::Sqrt => U * v.abs(),
                    _ => library * v.abs() + 2f64.powi(-21),
                };
                (v, slope * ex + own)
            }
            Expr::Binary(Binary::Pow, a, b) if integer_exponent(b).is_some() => {
                let n = integer_exponent(b).unwrap_or(0);
                let (x, ex) = a.bound(p, ce);
                let m = n.unsigned_abs();
                let v = x.powi(n);
                let squarings = f64::from(2 * (32 - m.leading_zeros()));
                let first_order = f64::from(m) * (x.abs() + ex).powi(m as i32 - 1) * ex;
                let e = if n >= 0 {
                    first_order + squarings * U * v.abs()
                } else {
                    let denominator = x.abs().powi(m as i32) - first_order;
                    if denominator <= 0.0 {
                        f64::INFINITY
                    } else {
                        v.abs() * first_order / denominator + (squarings + 3.0) * U * v.abs()
                    }
                };
                (v, e)
            }
            Expr::Binary(op, a, b) => {
                let (x, ex) = a.bound(p, ce);
                let (y, ey) = b.bound(p, ce);
                let v = binary_value(*op, x, y);
                let e = match op {
                    Binary::Add | Binary::Sub => ex + ey + U * v.abs(),
                    Binary::Mul => x.abs() * ey + y.abs() * ex + ex * ey + U * v.abs(),
                    Binary::Div => {
                        if y.abs() <= ey {
                            f64::INFINITY
                        } else {
                            (ex + v.abs() * ey) / (y.abs() - ey) + 3.0 * U * v.abs()
                        }
                    }
                    Binary::Pow => {
                        let v = real_pow(x, y);
                        // d(x^y) = y x^(y-1) dx + ln(x) x^y dy.
                        let slope_x = (y * real_pow(x, y - 1.0)).abs();
                        let slope_y = (x.ln() * v).abs();
                        slope_x * ex + slope_y * ey + (library + 2.0 * U) * v.abs()
                    }
                    Binary::Atan2 => {
                        let r = x.hypot(y);
                        if r <= ex + ey {
                            f64::INFINITY
                        } else {
                            (ex + ey) / (r - ex - ey) + library * v.abs() + 2f64.powi(-21)
                        }
                    }
                    Binary::Min | Binary::Max => ex.max(ey),
                };
                (v, e)
            }
        }
    }
}
