//! The high-degree tier's WGSL, generated: control points of degrees
//! `MEDIUM_DEGREE_MAX + 1 ..= HIGH_DEGREE_MAX` in registers, with de
//! Casteljau's triangle written out for each degree and the Bernstein sum
//! nested over the registers. Written by hand this is hundreds of lines of
//! repetition; generated, it is a loop per shape. Every index is a
//! constant, so that compilers keep the values in registers: software
//! rasterisers keep dynamically indexed arrays in memory, which is what
//! the general tier pays at high degree.
//!
//! Each degree performs the operations of the general tier on the same
//! values in the same order, so the rounding counts, and the error bounds
//! of [`super::accuracy`], are those of every other tier.
//!
//! De Casteljau runs one straight-line triangle of the top degree for
//! every degree of the tier (a curve takes its own level), a fifth of the
//! code of one triangle per degree, which keeps the kernel quick to build.

use std::fmt::Write;

use super::pack::{HIGH_DEGREE_MAX, MEDIUM_DEGREE_MAX};
use crate::curve::Method;

/// Registers of the high tier: one per control point of its top degree.
const REGISTERS: usize = HIGH_DEGREE_MAX + 1;
/// The lowest degree of the tier.
const FIRST: usize = MEDIUM_DEGREE_MAX + 1;

/// The WGSL of the high tier for `method`: `HighDegreeControl`,
/// `load_high_degree`, then `de_casteljau_high_degree` (de Casteljau) or
/// `bernstein_high_coefficients` and `bernstein_high_degree` (Bernstein).
#[must_use]
pub fn high_tier_source(method: Method) -> String {
    let mut out = String::new();
    // `write!` to a String cannot fail.
    let _ = write_source(&mut out, method);
    out
}

fn write_source(out: &mut String, method: Method) -> std::fmt::Result {
    writeln!(
        out,
        "// Degrees {FIRST} to {HIGH_DEGREE_MAX}: {REGISTERS} registers; the unused ones are zero."
    )?;
    writeln!(out, "struct HighDegreeControl {{")?;
    for i in 0..REGISTERS {
        writeln!(out, "    p{i}: Homogeneous,")?;
    }
    writeln!(out, "}}\n")?;
    writeln!(
        out,
        "fn load_high_degree(w: TileWork) -> HighDegreeControl {{"
    )?;
    writeln!(out, "    let z = Homogeneous(vec4<f32>(0.0), 0.0);")?;
    let zeros = vec!["z"; REGISTERS].join(", ");
    writeln!(out, "    var c = HighDegreeControl({zeros});")?;
    for i in 0..REGISTERS {
        if i <= FIRST {
            writeln!(out, "    c.p{i} = load_homogeneous(w, {i}u);")?;
        } else {
            writeln!(
                out,
                "    if (w.degree >= {i}u) {{ c.p{i} = load_homogeneous(w, {i}u); }}"
            )?;
        }
    }
    writeln!(out, "    return c;\n}}\n")?;
    if method == Method::Bernstein {
        write_bernstein(out, &zeros)
    } else {
        write_de_casteljau(out)
    }
}

/// The triangle of the tier's top degree, written out level by level,
/// each value a constant-named `let`. A curve of lower degree `n` (its
/// unused registers zero) takes its jet from level `n - 1`: b_0 and b_1
/// of level `L` depend only on P_0 .. P_{L+1}, through the very operations
/// of its own triangle, so the result is the degree-`n` evaluation bit for
/// bit. One straight-line body serves every degree, with no branch on it.
fn write_de_casteljau(out: &mut String) -> std::fmt::Result {
    let top = HIGH_DEGREE_MAX;
    writeln!(
        out,
        "fn de_casteljau_high_degree(n: u32, c: HighDegreeControl, t: f32) -> HomogeneousJet {{"
    )?;
    writeln!(out, "    let u = 1.0 - t;")?;
    let mut previous: Vec<String> = (0..=top).map(|i| format!("c.p{i}")).collect();
    // The pair (b_0, b_1) of level n - 1, chosen as the levels pass.
    writeln!(
        out,
        "    var last0 = {};
    var last1 = {};",
        previous[0], previous[1]
    )?;
    for level in 1..top {
        let mut current = Vec::with_capacity(top + 1 - level);
        for i in 0..=top - level {
            let name = format!("b{level}_{i}");
            writeln!(
                out,
                "    let {name} = blend({}, {}, t, u);",
                previous[i],
                previous[i + 1]
            )?;
            current.push(name);
        }
        if level + 1 >= FIRST {
            writeln!(
                out,
                "    if (n == {}u) {{ last0 = {}; last1 = {}; }}",
                level + 1,
                current[0],
                current[1]
            )?;
        }
        previous = current;
    }
    writeln!(
        out,
        "    return jet_from_last_level(last0, last1, t, u, f32(n));\n}}"
    )
}

/// `q_i = C(n, i) P_i` and `e_j = C(n-1, j) (P_{j+1} - P_j)`, formed once
/// per tile, then nested per point, as the general tier does.
fn write_bernstein(out: &mut String, zeros: &str) -> std::fmt::Result {
    writeln!(
        out,
        "struct HighDegreeBernstein {{\n    q: HighDegreeControl,\n    e: HighDegreeControl,\n}}\n"
    )?;
    writeln!(
        out,
        "fn bernstein_high_coefficients(n: u32, c: HighDegreeControl) -> HighDegreeBernstein {{"
    )?;
    writeln!(out, "    let z = Homogeneous(vec4<f32>(0.0), 0.0);")?;
    let rest = vec!["z"; REGISTERS - 1].join(", ");
    writeln!(out, "    var q = HighDegreeControl(c.p0, {rest});")?;
    writeln!(out, "    var e = HighDegreeControl({zeros});")?;
    writeln!(out, "    e.p0 = difference(c.p1, c.p0);")?;
    for i in 1..REGISTERS {
        let mut line = format!("q.p{i} = scale(c.p{i}, binomial(n, {i}u));");
        if i >= 2 {
            let j = i - 1;
            line.push_str(&format!(
                " e.p{j} = scale(difference(c.p{i}, c.p{j}), binomial(n - 1u, {j}u));"
            ));
        }
        if i <= FIRST {
            writeln!(out, "    {line}")?;
        } else {
            writeln!(out, "    if (n >= {i}u) {{ {line} }}")?;
        }
    }
    writeln!(out, "    return HighDegreeBernstein(q, e);\n}}\n")?;
    // m is n (positions) or n - 1 (derivatives): at least FIRST - 1.
    writeln!(
        out,
        "// h_i = h_{{i-1}} (1 - t) + r_i t^i over registers r_0 .. r_m, {} <= m <= {HIGH_DEGREE_MAX}.",
        FIRST - 1
    )?;
    writeln!(
        out,
        "fn nest_high_degree(m: u32, r: HighDegreeControl, t: f32, u: f32) -> Homogeneous {{"
    )?;
    writeln!(out, "    var h = r.p0;\n    var t_power = 1.0;")?;
    for i in 1..REGISTERS {
        let step = format!("t_power *= t; h = nest(h, u, r.p{i}, t_power);");
        if i < FIRST {
            writeln!(out, "    {step}")?;
        } else {
            writeln!(out, "    if (m >= {i}u) {{ {step} }}")?;
        }
    }
    writeln!(out, "    return h;\n}}\n")?;
    writeln!(
        out,
        "fn bernstein_high_degree(n: u32, b: HighDegreeBernstein, t: f32) -> HomogeneousJet {{"
    )?;
    writeln!(out, "    let u = 1.0 - t;")?;
    writeln!(out, "    let position = nest_high_degree(n, b.q, t, u);")?;
    writeln!(
        out,
        "    var derivative = Homogeneous(vec4<f32>(0.0), 0.0);"
    )?;
    writeln!(
        out,
        "    if (WITH_DERIVATIVES) {{\n        derivative = scale(nest_high_degree(n - 1u, b.e, t, u), f32(n));\n    }}"
    )?;
    writeln!(out, "    return jet_of(position, derivative);\n}}")
}
