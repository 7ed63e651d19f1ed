//! WGSL generated from an [`Expr`]: straight-line f32 code for the value
//! and, by forward differentiation, the gradient, with a validity flag in
//! place of NaN (whose behaviour is undefined on some Vulkan drivers, so
//! no operation here is allowed to produce one).
//!
//! Every operation outside its domain (a division by zero, `sqrt` of a
//! negative number, `ln` of a non-positive one, `asin` past 1, ...) clears
//! the flag and continues on a safe argument; so does an underflow (a
//! product, quotient, power or exponential of non-zero values that f32
//! rounds or flushes to zero, which would fake a sign); a non-finite
//! result clears it at the end. The generated functions are
//!
//! ```text
//! fn implicit_value(p: vec2<f32>) -> ImplicitValue   // { value, ok }
//! fn implicit_jet(p: vec2<f32>) -> ImplicitJet       // { value, grad, ok }
//! ```
//!
//! (`vec3<f32>` for functions of x, y, z), validated by naga before any
//! pipeline is built from them.

use super::expr::{integer_exponent, Binary, Expr, Unary, Var};
use super::ImplicitError;
use std::fmt::Write;

/// The generated source of `expr` as a function of `dimension` (2 or 3)
/// variables, with helpers. Numbers outside f32's normal range are refused
/// (the kernel computes in f32).
pub fn function_source(expr: &Expr, dimension: usize) -> Result<String, ImplicitError> {
    let vector = if dimension == 3 {
        "vec3<f32>"
    } else {
        "vec2<f32>"
    };
    if dimension != 3 && expr.uses(Var::Z) {
        return Err(ImplicitError::Dimension {
            needed: 3,
            dimension,
        });
    }
    let finite_grad = if dimension == 3 {
        "implicit_finite(g.x) && implicit_finite(g.y) && implicit_finite(g.z)"
    } else {
        "implicit_finite(g.x) && implicit_finite(g.y)"
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// Generated from: {}\n\
         struct ImplicitValue {{ value: f32, ok: bool }}\n\
         struct ImplicitJet {{ value: f32, grad: {vector}, ok: bool }}\n\
         fn implicit_finite(v: f32) -> bool {{ return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u; }}\n\
         fn implicit_finite_grad(g: {vector}) -> bool {{ return {finite_grad}; }}\n\
         fn implicit_powi(x: f32, n: u32) -> f32 {{\n    var result = 1.0;\n    var base = x;\n    var e = n;\n    while (e > 0u) {{\n        if ((e & 1u) == 1u) {{ result = result * base; }}\n        base = base * base;\n        e = e >> 1u;\n    }}\n    return result;\n}}",
        comment_safe(&expr.to_string())
    );
    let mut value = Emitter::new(vector, false);
    let v = value.emit(expr)?;
    let _ = writeln!(
        out,
        "fn implicit_value(p: {vector}) -> ImplicitValue {{\n    var ok = true;\n{}    return ImplicitValue(v{v}, ok && implicit_finite(v{v}));\n}}",
        value.body
    );
    let mut jet = Emitter::new(vector, true);
    let v = jet.emit(expr)?;
    let _ = writeln!(
        out,
        "fn implicit_jet(p: {vector}) -> ImplicitJet {{\n    var ok = true;\n{}    return ImplicitJet(v{v}, g{v}, ok && implicit_finite(v{v}) && implicit_finite_grad(g{v}));\n}}",
        jet.body
    );
    Ok(out)
}

/// The expression's text inside a `//` comment (no line breaks).
fn comment_safe(text: &str) -> String {
    let mut t: String = text.chars().filter(|c| !c.is_control()).collect();
    if t.len() > 200 {
        let cut = (0..=200)
            .rev()
            .find(|&i| t.is_char_boundary(i))
            .unwrap_or(0);
        t.truncate(cut);
        t.push_str(" ...");
    }
    t
}

/// An f32 literal for `v`, or an error when f32 cannot hold it.
fn literal(v: f64) -> Result<String, ImplicitError> {
    let f = v as f32;
    if !f.is_finite() || (v != 0.0 && f.abs() < f32::MIN_POSITIVE) {
        return Err(ImplicitError::NumberOutOfGpuRange { value: v });
    }
    // `{:e}` keeps every digit f32 needs and always reads as a float.
    Ok(if f < 0.0 {
        format!("(-{:e})", -f)
    } else {
        format!("{f:e}")
    })
}

struct Emitter {
    vector: &'static str,
    gradient: bool,
    body: String,
    next: usize,
}

impl Emitter {
    fn new(vector: &'static str, gradient: bool) -> Self {
        Emitter {
            vector,
            gradient,
            body: String::new(),
            next: 0,
        }
    }

    /// Emits `let vK = <value>;` and, with gradients, `let gK = <grad>;`.
    fn push(&mut self, value: &str, grad: &str) -> usize {
        let k = self.next;
        self.next += 1;
        let _ = writeln!(self.body, "    let v{k} = {value};");
        if self.gradient {
            let _ = writeln!(self.body, "    let g{k} = {grad};");
        }
        k
    }

    fn check(&mut self, condition: &str) {
        let _ = writeln!(self.body, "    ok = ok && ({condition});");
    }

    fn zero(&self) -> String {
        format!("{}()", self.vector)
    }

    fn emit(&mut self, expr: &Expr) -> Result<usize, ImplicitError> {
        Ok(match expr {
            Expr::Number(v) => {
                let zero = self.zero();
                self.push(&literal(*v)?, &zero)
            }
            Expr::Var(var) => {
                let (component, unit) = match var {
                    Var::X => ("x", 0),
                    Var::Y => ("y", 1),
                    Var::Z => ("z", 2),
                };
                let mut basis = vec![
                    "0.0";
                    if self.vector.starts_with("vec3") {
                        3
                    } else {
                        2
                    }
                ];
                basis[unit] = "1.0";
                let grad = format!("{}({})", self.vector, basis.join(", "));
                self.push(&format!("p.{component}"), &grad)
            }
            Expr::Unary(op, a) => {
                let a = self.emit(a)?;
                self.unary(*op, a)
            }
            Expr::Binary(Binary::Pow, a, b) if integer_exponent(b).is_some() => {
                let n = integer_exponent(b).unwrap_or(0);
                let a = self.emit(a)?;
                self.integer_power(a, n)
            }
            Expr::Binary(op, a, b) => {
                let a = self.emit(a)?;
                let b = self.emit(b)?;
                self.binary(*op, a, b)
            }
        })
    }

    fn unary(&mut self, op: Unary, a: usize) -> usize {
        let (va, ga) = (format!("v{a}"), format!("g{a}"));
        match op {
            Unary::Neg => self.push(&format!("-{va}"), &format!("-{ga}")),
            Unary::Sin => self.push(&format!("sin({va})"), &format!("cos({va}) * {ga}")),
            Unary::Cos => self.push(&format!("cos({va})"), &format!("-sin({va}) * {ga}")),
            Unary::Tan => {
                self.check(&format!("cos({va}) != 0.0"));
                let k = self.next;
                self.push(
                    &format!("tan({va})"),
                    &format!("(1.0 + v{k} * v{k}) * {ga}"),
                )
            }
            Unary::Asin | Unary::Acos => {
                // With the gradient, the ends (where the slope is
                // infinite) are undefined, as in the reference's jet.
                let domain = if self.gradient { "<" } else { "<=" };
                self.check(&format!("abs({va}) {domain} 1.0"));
                let clamped = format!("clamp({va}, -1.0, 1.0)");
                let slope = format!("inverseSqrt(max(1.0 - {clamped} * {clamped}, 1.1754944e-38))");
                if op == Unary::Asin {
                    self.push(&format!("asin({clamped})"), &format!("{slope} * {ga}"))
                } else {
                    self.push(&format!("acos({clamped})"), &format!("-{slope} * {ga}"))
                }
            }
            Unary::Atan => self.push(
                &format!("atan({va})"),
                &format!("{ga} / (1.0 + {va} * {va})"),
            ),
            Unary::Exp => {
                // exp is never 0: a zero is an underflow of f32 (or a
                // flush to zero), which would fake a sign.
                let k = self.next;
                let r = self.push(&format!("exp({va})"), &format!("v{k} * {ga}"));
                self.check(&format!("v{r} > 0.0"));
                r
            }
            Unary::Ln | Unary::Log => {
                self.check(&format!("{va} > 0.0"));
                let safe = format!("select(1.0, {va}, {va} > 0.0)");
                let (value, factor) = if op == Unary::Ln {
                    (format!("log({safe})"), format!("1.0 / {safe}"))
                } else {
                    (
                        format!("log2({safe}) * 0.3010299956639812"),
                        format!("0.4342944819032518 / {safe}"),
                    )
                };
                self.push(&value, &format!("{factor} * {ga}"))
            }
            Unary::Sqrt => {
                let domain = if self.gradient { ">" } else { ">=" };
                self.check(&format!("{va} {domain} 0.0"));
                let k = self.next;
                self.push(
                    &format!("sqrt(max({va}, 0.0))"),
                    &format!("select({}, 0.5 / v{k} * {ga}, v{k} > 0.0)", self.zero()),
                )
            }
            Unary::Abs => self.push(&format!("abs({va})"), &format!("sign({va}) * {ga}")),
            Unary::Floor => {
                let zero = self.zero();
                self.push(&format!("floor({va})"), &zero)
            }
        }
    }

    fn integer_power(&mut self, a: usize, n: i32) -> usize {
        let (va, ga) = (format!("v{a}"), format!("g{a}"));
        let m = n.unsigned_abs();
        if n == 0 {
            let zero = self.zero();
            return self.push("1.0", &zero);
        }
        let power = format!("implicit_powi({va}, {m}u)");
        let slope = format!("{}.0 * implicit_powi({va}, {}u)", m, m - 1);
        if n > 0 {
            let r = self.push(&power, &format!("{slope} * {ga}"));
            self.check(&format!("v{r} != 0.0 || {va} == 0.0"));
            return r;
        }
        // a^-m = 1 / a^m, defined for a != 0.
        self.check(&format!("{va} != 0.0"));
        let safe = format!("select(1.0, {power}, {va} != 0.0)");
        let k = self.next;
        self.push(
            &format!("1.0 / {safe}"),
            &format!("-v{k} * v{k} * {slope} * {ga}"),
        )
    }

    fn binary(&mut self, op: Binary, a: usize, b: usize) -> usize {
        let (va, ga, vb, gb) = (
            format!("v{a}"),
            format!("g{a}"),
            format!("v{b}"),
            format!("g{b}"),
        );
        match op {
            Binary::Add => self.push(&format!("{va} + {vb}"), &format!("{ga} + {gb}")),
            Binary::Sub => self.push(&format!("{va} - {vb}"), &format!("{ga} - {gb}")),
            Binary::Mul => {
                let r = self.push(
                    &format!("{va} * {vb}"),
                    &format!("{ga} * {vb} + {gb} * {va}"),
                );
                self.check(&format!("v{r} != 0.0 || {va} == 0.0 || {vb} == 0.0"));
                r
            }
            Binary::Div => {
                self.check(&format!("{vb} != 0.0"));
                let safe = format!("select(1.0, {vb}, {vb} != 0.0)");
                let k = self.next;
                let r = self.push(
                    &format!("{va} / {safe}"),
                    &format!("({ga} - v{k} * {gb}) / {safe}"),
                );
                self.check(&format!("v{r} != 0.0 || {va} == 0.0"));
                r
            }
            Binary::Pow => {
                // At a = 0 the slope b a^(b-1) is finite only for b > 1.
                let least = if self.gradient { "1.0" } else { "0.0" };
                self.check(&format!("{va} > 0.0 || ({va} == 0.0 && {vb} > {least})"));
                let safe = format!("select(1.0, {va}, {va} > 0.0)");
                let k = self.next;
                self.push(
                    &format!("select(0.0, exp2({vb} * log2({safe})), {va} > 0.0)"),
                    &format!(
                        "select({}, v{k} * ({vb} / {safe} * {ga} + log({safe}) * {gb}), {va} > 0.0)",
                        self.zero()
                    ),
                )
            }
            Binary::Atan2 => {
                self.check(&format!("{va} != 0.0 || {vb} != 0.0"));
                let r2 = format!("max({va} * {va} + {vb} * {vb}, 1.1754944e-38)");
                self.push(
                    &format!("atan2({va}, {vb})"),
                    &format!("({ga} * {vb} - {gb} * {va}) / {r2}"),
                )
            }
            Binary::Min => self.push(
                &format!("min({va}, {vb})"),
                &format!("select({gb}, {ga}, {va} <= {vb})"),
            ),
            Binary::Max => self.push(
                &format!("max({va}, {vb})"),
                &format!("select({gb}, {ga}, {va} >= {vb})"),
            ),
        }
    }
}

/// Validates WGSL with naga (parse, then the full validator): the typed
/// form of any problem, so that no malformed module reaches the device.
pub fn validate(source: &str) -> Result<(), ImplicitError> {
    use wgpu::naga;
    let module = naga::front::wgsl::parse_str(source).map_err(|e| ImplicitError::Shader {
        message: e.emit_to_string(source),
    })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| ImplicitError::Shader {
        message: e.emit_to_string(source),
    })?;
    Ok(())
}
