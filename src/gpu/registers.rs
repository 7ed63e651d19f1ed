//! The register tiers' WGSL, generated: control points in registers, with
//! de Casteljau's triangle written out and the Bernstein sum nested over
//! the registers. Written by hand this is hundreds of lines of
//! repetition; generated, it is a loop per shape. Every index is a
//! constant, so that compilers keep the values in registers: software
//! rasterisers keep dynamically indexed arrays in memory, which is what
//! the general tier pays at high degree.
//!
//! Four tiers are generated: [`HIGH`] (degrees `MEDIUM_DEGREE_MAX + 1
//! ..= HIGH_DEGREE_MAX`) and [`COMPENSATED_MEDIUM`] (the compensated
//! method's two triangles, degrees `LOW_DEGREE_MAX + 1 ..=
//! MEDIUM_DEGREE_MAX`), which every chunk may use, and [`WIDE`] (degrees
//! above `HIGH_DEGREE_MAX` up to `GPU_MAX_DEGREE`) and
//! [`COMPENSATED_WIDE`] (degrees `LOW_DEGREE_MAX + 1 ..= GPU_MAX_DEGREE`).
//! The wide tiers run only in pipelines specialised to one curve shape,
//! and are written only up to its degree ([`RegisterTier::up_to`]): a
//! run-time degree would run the top degree's triangle for every curve.
//!
//! The entry points of every register tier (low, medium, high and wide;
//! for the compensated method low, medium and wide) are generated here too
//! ([`entry_point_source`]): the same skeleton for each, one invocation a
//! tile, naming the tier's functions.
//!
//! The plain tiers compute in `real` (f32, or f64 in the f64 kernels; see
//! `gpu::shaders::compose`); the compensated ones in f32.
//!
//! Each degree performs the operations of the general tier on the same
//! values in the same order, so the rounding counts, and the error bounds
//! of [`super::accuracy`], are those of every other tier.
//!
//! De Casteljau runs one straight-line triangle of the tier's top degree
//! for every degree of the tier (a curve takes its own level): for
//! [`HIGH`], a fifth of the code of one triangle per degree, which keeps
//! the kernel quick to build; for the wide tiers, cut to the pipeline's
//! degree, just the curve's own triangle.

use std::fmt::Write;

use super::pack::{GPU_MAX_DEGREE, HIGH_DEGREE_MAX, LOW_DEGREE_MAX, MEDIUM_DEGREE_MAX};
use crate::curve::Method;

/// A tier of control points in registers: the names its generated WGSL
/// uses and the degrees it takes.
#[derive(Debug, Clone, Copy)]
pub struct RegisterTier {
    /// `high` names `load_high_degree`, `de_casteljau_high_degree`, ...
    name: &'static str,
    /// `High` names `HighDegreeControl`, `HighDegreeBernstein`.
    type_name: &'static str,
    /// The lowest degree of the tier.
    first: usize,
    /// The highest: one register per control point of this degree.
    top: usize,
}

/// Degrees `MEDIUM_DEGREE_MAX + 1 ..= HIGH_DEGREE_MAX`: sixteen registers.
pub const HIGH: RegisterTier = RegisterTier {
    name: "high",
    type_name: "High",
    first: MEDIUM_DEGREE_MAX + 1,
    top: HIGH_DEGREE_MAX,
};

/// Degrees `HIGH_DEGREE_MAX + 1 ..= GPU_MAX_DEGREE`, for pipelines
/// specialised to one degree (see the module docs).
pub const WIDE: RegisterTier = RegisterTier {
    name: "wide",
    type_name: "Wide",
    first: HIGH_DEGREE_MAX + 1,
    top: GPU_MAX_DEGREE,
};

/// Degrees `LOW_DEGREE_MAX + 1 ..= MEDIUM_DEGREE_MAX` of the compensated
/// method, both triangles (values and errors) in registers: the medium
/// tier's kernel, for every chunk.
pub const COMPENSATED_MEDIUM: RegisterTier = RegisterTier {
    name: "medium",
    type_name: "Medium",
    first: LOW_DEGREE_MAX + 1,
    top: MEDIUM_DEGREE_MAX,
};

/// Degrees `LOW_DEGREE_MAX + 1 ..= GPU_MAX_DEGREE` of the compensated
/// method (both triangles, values and errors, in registers), for
/// pipelines specialised to one degree, as [`WIDE`] is for the plain
/// methods.
pub const COMPENSATED_WIDE: RegisterTier = RegisterTier {
    name: "wide",
    type_name: "Wide",
    first: LOW_DEGREE_MAX + 1,
    top: GPU_MAX_DEGREE,
};

impl RegisterTier {
    fn registers(&self) -> usize {
        self.top + 1
    }

    /// The tier cut to degree `degree` (kept within its own degrees), for
    /// a pipeline specialised to curves of that degree: the compiler then
    /// starts from that degree's triangle, not from the tier's top one,
    /// which it would prune to the same code at many times the cost
    /// (lavapipe built the compensated kernel for degree 4 in 0.13 s cut,
    /// 1.8 s whole).
    #[must_use]
    pub fn up_to(self, degree: usize) -> RegisterTier {
        RegisterTier {
            top: degree.clamp(self.first, self.top),
            ..self
        }
    }
}

/// How a de Casteljau triangle is written for a method: the type of its
/// points, how a control point loads, one step and the last one.
struct Triangle {
    /// `Homogeneous`, or `Compensated` (a value and its error triangle's).
    point_type: &'static str,
    /// The zero of `point_type`, for the unused registers.
    zero: &'static str,
    /// Loads control point `i` of a tile's curve: `load(w, i)`.
    load: &'static str,
    /// The registers' struct is `{Type}Degree{registers}`.
    registers: &'static str,
    /// The tier's loader is `{loader}_{tier}_degree`.
    loader: &'static str,
    /// The function's name, before `_{tier}_degree`.
    function: &'static str,
    /// Its parameter after the degree and the control points.
    parameter: &'static str,
    /// What the body computes first, from `parameter`.
    prelude: &'static str,
    /// One step between two points of a level, given the two names.
    step: fn(&str, &str) -> String,
    /// The jet from the last level's pair `last0`, `last1`.
    last: &'static str,
    /// Levels written as one sweep ([`STRIP_LEVELS`], or 1: level by
    /// level).
    strip_levels: usize,
}

const PLAIN: Triangle = Triangle {
    point_type: "Homogeneous",
    zero: "Homogeneous(vec4<real>(0.0), 0.0)",
    load: "load_homogeneous",
    registers: "Control",
    loader: "load",
    function: "de_casteljau",
    parameter: "t: real",
    prelude: "    let u = 1.0 - t;\n",
    step: |left, right| format!("blend({left}, {right}, t, u)"),
    last: "jet_from_last_level(last0, last1, t, u, real(n))",
    strip_levels: STRIP_LEVELS,
};

const COMPENSATED: Triangle = Triangle {
    point_type: "Compensated",
    zero: "Compensated(vec4<f32>(0.0), vec4<f32>(0.0), 0.0, 0.0)",
    load: "load_compensated",
    registers: "Compensated",
    loader: "load_compensated",
    function: "compensated",
    parameter: "f: StepFactors",
    prelude: "",
    step: |left, right| format!("compensated_step({left}, {right}, f)"),
    last: "compensated_last(last0, last1, f, f32(n))",
    // Twice the values per point (and the error terms' temporaries): in
    // sweeps of four the degree-32 kernel ran 5-20% slower than level by
    // level, side by side.
    strip_levels: 1,
};

/// The WGSL of `tier` for `method`, e.g. for [`HIGH`]: `HighDegreeControl`,
/// `load_high_degree`, then `de_casteljau_high_degree` (de Casteljau),
/// `bernstein_high_coefficients` and `bernstein_high_degree` (Bernstein),
/// or, of [`COMPENSATED_WIDE`], `compensated_wide_degree` (compensated:
/// the control points' type is `Compensated`).
#[must_use]
pub fn tier_source(tier: &RegisterTier, method: Method) -> String {
    let mut out = String::new();
    let triangle = match method {
        Method::CompensatedDeCasteljau => &COMPENSATED,
        Method::DeCasteljau | Method::Bernstein => &PLAIN,
    };
    // `write!` to a String cannot fail.
    let _ = write_source(&mut out, tier, method, triangle);
    out
}

fn write_source(
    out: &mut String,
    tier: &RegisterTier,
    method: Method,
    triangle: &Triangle,
) -> std::fmt::Result {
    let RegisterTier {
        name,
        type_name,
        first,
        top,
    } = *tier;
    let registers = tier.registers();
    let control = format!("{type_name}Degree{}", triangle.registers);
    writeln!(
        out,
        "// Degrees {first} to {top}: {registers} registers; the unused ones are zero."
    )?;
    writeln!(out, "struct {control} {{")?;
    for i in 0..registers {
        writeln!(out, "    p{i}: {},", triangle.point_type)?;
    }
    writeln!(out, "}}\n")?;
    writeln!(
        out,
        "fn {}_{name}_degree(w: TileWork) -> {control} {{",
        triangle.loader
    )?;
    writeln!(out, "    let z = {};", triangle.zero)?;
    let zeros = vec!["z"; registers].join(", ");
    writeln!(out, "    var c = {control}({zeros});")?;
    for i in 0..registers {
        let load = format!("c.p{i} = {}(w, {i}u);", triangle.load);
        if i <= first {
            writeln!(out, "    {load}")?;
        } else {
            writeln!(out, "    if (w.degree >= {i}u) {{ {load} }}")?;
        }
    }
    writeln!(out, "    return c;\n}}\n")?;
    if method == Method::Bernstein {
        write_bernstein(out, tier, &zeros)
    } else {
        write_de_casteljau(out, tier, triangle)
    }
}

/// Levels of de Casteljau's triangle written as one sweep (see
/// [`write_de_casteljau`]). Lavapipe runs eight invocations in each of
/// x86-64's sixteen AVX2 registers: with two coordinates, the values of
/// four levels fit, and at degree 32 the sweeps of four took
/// the specialised kernel from about 380 to 250 ms on 100,000 curves x 64
/// (one, two, three, five, six, eight and twelve were slower).
const STRIP_LEVELS: usize = 4;

/// The triangle of the tier's top degree, each value a constant-named
/// `let`, written in strips of `triangle.strip_levels` levels (four for
/// plain de Casteljau, [`STRIP_LEVELS`]): a strip sweeps
/// along the level below it, each point of which yields one value of each
/// level of the strip, so a value is used within a few lines of its
/// definition and only the rows between strips outlive the registers
/// (written level by level, a whole level is live at once and every blend
/// spills and reloads). The values and their operations are those of the
/// level-by-level triangle, so the bits are too. A curve of lower degree `n` (its
/// unused registers zero) takes its jet from level `n - 1`: b_0 and b_1
/// of level `L` depend only on P_0 .. P_{L+1}, through the very operations
/// of its own triangle, so the result is the degree-`n` evaluation bit for
/// bit. One straight-line body serves every degree, with no branch on it.
fn write_de_casteljau(
    out: &mut String,
    tier: &RegisterTier,
    triangle: &Triangle,
) -> std::fmt::Result {
    let RegisterTier {
        name,
        type_name,
        first,
        top,
    } = *tier;
    writeln!(
        out,
        "fn {}_{name}_degree(n: u32, c: {type_name}Degree{}, {}) -> HomogeneousJet {{",
        triangle.function, triangle.registers, triangle.parameter
    )?;
    write!(out, "{}", triangle.prelude)?;
    let name_of = |level: usize, i: usize| {
        if level == 0 {
            format!("c.p{i}")
        } else {
            format!("b{level}_{i}")
        }
    };
    // The pair (b_0, b_1) of level n - 1, chosen as the levels pass.
    writeln!(
        out,
        "    var last0 = {};\n    var last1 = {};",
        name_of(0, 0),
        name_of(0, 1)
    )?;
    let mut first_level = 1;
    while first_level < top {
        let last_level = (first_level + triangle.strip_levels - 1).min(top - 1);
        for j in 0..=top - first_level {
            for level in first_level..=last_level {
                let Some(i) = j.checked_sub(level - first_level) else {
                    continue;
                };
                if i > top - level {
                    continue;
                }
                writeln!(
                    out,
                    "    let {} = {};",
                    name_of(level, i),
                    (triangle.step)(&name_of(level - 1, i), &name_of(level - 1, i + 1))
                )?;
                if i == 1 && level + 1 >= first {
                    writeln!(
                        out,
                        "    if (n == {}u) {{ last0 = {}; last1 = {}; }}",
                        level + 1,
                        name_of(level, 0),
                        name_of(level, 1)
                    )?;
                }
            }
        }
        first_level = last_level + 1;
    }
    writeln!(out, "    return {};\n}}", triangle.last)
}

/// `q_i = C(n, i) P_i` and `e_j = C(n-1, j) (P_{j+1} - P_j)`, formed once
/// per tile, then nested per point, as the general tier does.
fn write_bernstein(out: &mut String, tier: &RegisterTier, zeros: &str) -> std::fmt::Result {
    let RegisterTier {
        name,
        type_name,
        first,
        top,
    } = *tier;
    let registers = tier.registers();
    writeln!(
        out,
        "struct {type_name}DegreeBernstein {{\n    q: {type_name}DegreeControl,\n    e: {type_name}DegreeControl,\n}}\n"
    )?;
    writeln!(
        out,
        "fn bernstein_{name}_coefficients(n: u32, c: {type_name}DegreeControl) -> {type_name}DegreeBernstein {{"
    )?;
    writeln!(out, "    let z = Homogeneous(vec4<real>(0.0), 0.0);")?;
    let rest = vec!["z"; registers - 1].join(", ");
    writeln!(out, "    var q = {type_name}DegreeControl(c.p0, {rest});")?;
    writeln!(out, "    var e = {type_name}DegreeControl({zeros});")?;
    writeln!(out, "    e.p0 = difference(c.p1, c.p0);")?;
    for i in 1..registers {
        let mut line = format!("q.p{i} = scale(c.p{i}, binomial(n, {i}u));");
        if i >= 2 {
            let j = i - 1;
            line.push_str(&format!(
                " e.p{j} = scale(difference(c.p{i}, c.p{j}), binomial(n - 1u, {j}u));"
            ));
        }
        if i <= first {
            writeln!(out, "    {line}")?;
        } else {
            writeln!(out, "    if (n >= {i}u) {{ {line} }}")?;
        }
    }
    writeln!(out, "    return {type_name}DegreeBernstein(q, e);\n}}\n")?;
    // m is n (positions) or n - 1 (derivatives): at least first - 1.
    writeln!(
        out,
        "// h_i = h_{{i-1}} (1 - t) + r_i t^i over registers r_0 .. r_m, {} <= m <= {top}.",
        first - 1
    )?;
    writeln!(
        out,
        "fn nest_{name}_degree(m: u32, r: {type_name}DegreeControl, t: real, u: real) -> Homogeneous {{"
    )?;
    writeln!(out, "    var h = r.p0;\n    var t_power: real = 1.0;")?;
    for i in 1..registers {
        let step = format!("t_power *= t; h = nest(h, u, r.p{i}, t_power);");
        if i < first {
            writeln!(out, "    {step}")?;
        } else {
            writeln!(out, "    if (m >= {i}u) {{ {step} }}")?;
        }
    }
    writeln!(out, "    return h;\n}}\n")?;
    writeln!(
        out,
        "fn bernstein_{name}_degree(n: u32, b: {type_name}DegreeBernstein, t: real) -> HomogeneousJet {{"
    )?;
    writeln!(out, "    let u = 1.0 - t;")?;
    writeln!(out, "    let position = nest_{name}_degree(n, b.q, t, u);")?;
    writeln!(
        out,
        "    var derivative = Homogeneous(vec4<real>(0.0), 0.0);"
    )?;
    writeln!(
        out,
        "    if (WITH_DERIVATIVES) {{\n        derivative = scale(nest_{name}_degree(n - 1u, b.e, t, u), real(n));\n    }}"
    )?;
    writeln!(out, "    return jet_of(position, derivative);\n}}")
}

/// The entry point `entry` of a register tier's kernel for `method`: one
/// invocation a tile of the tier (`tiles`, a lookup of `shared/batch.wgsl`
/// such as `low_degree_tile`), whose control points it loads once (for
/// Bernstein, also turned into the sum's coefficients), then evaluates
/// and writes every point. `tier` names the functions it calls, e.g. for
/// de Casteljau and `high`: `load_high_degree`, `de_casteljau_high_degree`.
///
/// `grouped_dimension` (for `shared/output_vec4.wgsl`, see
/// [`super::shaders::Stores`]): points of that dimension are evaluated in
/// groups that fill whole vec4s of the output, two 2D points or four 1D
/// or 3D ones, and written with one vec4 store a vec4 (`write_jet_pair`,
/// `write_jet_quad`; `write_jet_vec4` for a 4D point), the values and
/// bits of writing them one by one. A tile whose output cannot be
/// aligned for its dimension (2D from an odd scalar, 4D off a multiple of
/// 4) writes its points one by one.
#[must_use]
pub fn entry_point_source(
    method: Method,
    tier: &str,
    tiles: &str,
    entry: &str,
    grouped_dimension: Option<usize>,
) -> String {
    let (prepare, evaluate): (String, fn(&str, &str) -> String) = match method {
        Method::DeCasteljau => (format!("load_{tier}_degree(w)"), |tier, k| {
            format!("de_casteljau_{tier}_degree(w.degree, control, tile_parameter(w, {k}))")
        }),
        Method::Bernstein => (
            format!("bernstein_{tier}_coefficients(w.degree, load_{tier}_degree(w))"),
            |tier, k| format!("bernstein_{tier}_degree(w.degree, control, tile_parameter(w, {k}))"),
        ),
        Method::CompensatedDeCasteljau => {
            (format!("load_compensated_{tier}_degree(w)"), |tier, k| {
                format!(
                "compensated_{tier}_degree(w.degree, control, step_factors(tile_parameter(w, {k}), w.rational))"
            )
            })
        }
    };
    let (p0, p1, p2, p3) = (
        evaluate(tier, "k"),
        evaluate(tier, "k + 1u"),
        evaluate(tier, "k + 2u"),
        evaluate(tier, "k + 3u"),
    );
    let grouped = match grouped_dimension {
        Some(4) => format!(
            "    // Whole points, where the tile's output is aligned (a curve of
    // another dimension and an odd length may precede it in the chunk).
    if (w.dimension == 4u && (w.output & 3u) == 0u) {{
        for (; k < w.count; k++) {{
            write_jet_vec4(w, k, {p0});
        }}
    }}
"
        ),
        Some(2) => format!(
            "    // Pairs, where the output starts at an even scalar; a tile whose
    // output starts inside a vec4 writes its first point alone.
    if (w.dimension == 2u && (w.output & 1u) == 0u) {{
        if ((w.output & 2u) != 0u) {{
            write_jet(w, k, {p0});
            k = 1u;
        }}
        for (; k + 1u < w.count; k += 2u) {{
            write_jet_pair(w, k, {p0}, {p1});
        }}
    }}
"
        ),
        Some(dimension @ (1 | 3)) => format!(
            "    // Points one by one up to the first that starts a vec4 (the j-th
    // point starts at w.output + j d), then four at a time.
    if (w.dimension == {dimension}u) {{
        let lead = min(w.count, {lead});
        for (; k < lead; k++) {{
            write_jet(w, k, {p0});
        }}
        for (; k + 3u < w.count; k += 4u) {{
            write_jet_quad(w, k, {p0}, {p1}, {p2}, {p3});
        }}
    }}
",
            lead = if dimension == 3 {
                "w.output & 3u"
            } else {
                "(4u - (w.output & 3u)) & 3u"
            },
        ),
        _ => String::new(),
    };
    format!(
        "@compute @workgroup_size(WORKGROUP_SIZE)
fn {entry}(
    @builtin(workgroup_id) workgroup: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {{
    let index = {tiles}(workgroup, lane);
    if (index == NO_TILE) {{
        return;
    }}
    let w = tile_work(index);
    let control = {prepare};
    var k = 0u;
{grouped}    for (; k < w.count; k++) {{
        write_jet(w, k, {single});
    }}
}}
",
        single = p0,
    )
}
