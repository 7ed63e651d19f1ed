//! The kernel table and the one function that composes WGSL sources.
//!
//! Kernels are plain WGSL files in `shaders/`; the helpers they share live
//! in `shaders/shared/`. [`compose`] writes the constants shared with the
//! host (from their Rust definitions), then concatenates the kernel's
//! parts in order, then, for curve evaluation, the register tiers' code
//! that `gpu::registers` generates (their functions, and the kernel's entry
//! point when it is a register tier's).
//! The runtime builds pipelines from its output and the naga validation
//! test checks the very same strings, so what is tested is what runs.

use crate::curve::Method;

/// A shared WGSL part: its path under `shaders/` and its text.
type Part = (&'static str, &'static str);

const BATCH: Part = (
    "shared/batch.wgsl",
    include_str!("../../shaders/shared/batch.wgsl"),
);
const RATIONAL: Part = (
    "shared/rational.wgsl",
    include_str!("../../shaders/shared/rational.wgsl"),
);
const BERNSTEIN: Part = (
    "shared/bernstein.wgsl",
    include_str!("../../shaders/shared/bernstein.wgsl"),
);
const OUTPUT_SCALARS: Part = (
    "shared/output_scalars.wgsl",
    include_str!("../../shaders/shared/output_scalars.wgsl"),
);
const OUTPUT_VEC4: Part = (
    "shared/output_vec4.wgsl",
    include_str!("../../shaders/shared/output_vec4.wgsl"),
);
const FLOOR_SCALARS: Part = (
    "store_floor_scalars.wgsl",
    include_str!("../../shaders/store_floor_scalars.wgsl"),
);
const FLOOR_VEC4: Part = (
    "store_floor_vec4.wgsl",
    include_str!("../../shaders/store_floor_vec4.wgsl"),
);

const DE_CASTELJAU: Part = (
    "shared/de_casteljau.wgsl",
    include_str!("../../shaders/shared/de_casteljau.wgsl"),
);

/// How a kernel stores its output points: the evaluation kernels and the
/// store floor have both forms, every other kernel scalars.
///
/// Lavapipe runs one loop over a SIMD group's invocations for each store
/// instruction, whatever its width, and those loops bound the kernels of
/// low degree: storing whole vec4s (two 2D points, four 1D or 3D ones, or
/// one 4D point each) ran the store-only floor for 1M 2D curves x 64 in
/// about 111 ms against 161, and the cubic kernels in 172 and 156 ms
/// against 209 and 204 (de Casteljau, Bernstein; lavapipe on a 2-core AMD
/// EPYC, side by side, the mean of two medians; the README has the
/// other dimensions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stores {
    /// One store a coordinate (`shared/output_scalars.wgsl`).
    Scalars,
    /// vec4 stores (`shared/output_vec4.wgsl`): for pipelines specialised
    /// to curves of one dimension in the low tier (degrees up to
    /// [`super::LOW_DEGREE_MAX`]), whose arithmetic is lightest. At degree
    /// 7 (the medium tier) 2D pairs ran about 12% slower than scalars,
    /// side by side, the doubled arithmetic code outweighing the stores
    /// saved; pipelines for any dimension would need scalars within vec4s.
    /// The entry point groups the points of this `dimension` only, so
    /// that the compiler does not first build, then drop, the groups of
    /// the others (the first call on 1M cubics, which builds the
    /// pipeline, measured within the noise either way).
    Vec4 {
        /// Coordinates a point (1 to 4).
        dimension: usize,
    },
}

impl Stores {
    /// The stores of `kernel` in a pipeline specialised to points of
    /// `dimension` coordinates (`None`: not specialised).
    #[must_use]
    pub fn for_pipeline(kernel: Kernel, dimension: Option<usize>) -> Stores {
        let light = match kernel {
            Kernel::Eval { method, tier } | Kernel::EvalF64 { method, tier } => {
                method != Method::CompensatedDeCasteljau && tier == Tier::Low
            }
            Kernel::StoreFloor => true,
            _ => false,
        };
        match dimension {
            Some(dimension @ 1..=4) if light => Stores::Vec4 { dimension },
            _ => Stores::Scalars,
        }
    }
}

/// How a kernel reads one binding of its bind group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BindingKind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    StorageRead,
    /// `var<storage, read_write>`.
    StorageReadWrite,
}

/// One binding of a kernel's group 0: the WGSL variable's name and how
/// the kernel uses it. A kernel's table builds its bind group layout and,
/// by name, its bind groups ([`super::Engine`] checks every bind group
/// against it); a test checks it against naga's reflection of the WGSL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binding {
    /// The `var` name in WGSL.
    pub name: &'static str,
    /// Uniform, read-only or read-write storage.
    pub kind: BindingKind,
}

const fn binding(name: &'static str, kind: BindingKind) -> Binding {
    Binding { name, kind }
}

/// The bindings of group 0 shared by the evaluation kernels
/// (`shared/batch.wgsl`), in binding order.
pub const EVAL_BINDINGS: [Binding; 8] = [
    binding("chunk", BindingKind::Uniform),
    binding("headers", BindingKind::StorageRead),
    binding("coords", BindingKind::StorageRead),
    binding("params", BindingKind::StorageRead),
    binding("tiles", BindingKind::StorageRead),
    binding("binomials", BindingKind::StorageRead),
    binding("positions", BindingKind::StorageReadWrite),
    binding("derivatives", BindingKind::StorageReadWrite),
];

/// The bindings of `store_floor.wgsl`.
pub const FLOOR_BINDINGS: [Binding; 2] = [
    binding("info", BindingKind::Uniform),
    binding("output", BindingKind::StorageReadWrite),
];

/// The bindings of `tessellate.wgsl`.
pub const TESSELLATION_BINDINGS: [Binding; 5] = [
    binding("info", BindingKind::Uniform),
    binding("patches", BindingKind::StorageRead),
    binding("net", BindingKind::StorageRead),
    binding("vertices", BindingKind::StorageReadWrite),
    binding("indices", BindingKind::StorageReadWrite),
];

/// The bindings of `curves.wgsl`.
pub const CURVES_BINDINGS: [Binding; 6] = [
    binding("info", BindingKind::Uniform),
    binding("headers", BindingKind::StorageRead),
    binding("points", BindingKind::StorageRead),
    binding("counts", BindingKind::StorageReadWrite),
    binding("output", BindingKind::StorageReadWrite),
    binding("vertex_params", BindingKind::StorageReadWrite),
];

/// A stage of the per-curve jobs (`shaders/curves.wgsl`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CurveStage {
    /// One arc length per curve.
    ArcLength,
    /// Parameters at equal arc-length steps.
    ArcLengthParams,
    /// Flattening, first pass: segments per curve.
    FlattenCount,
    /// Flattening, second pass: the vertices.
    FlattenWrite,
    /// Unit tangent, normal and curvature per sample.
    Differential,
}

/// The degree tier of a curve-evaluation kernel: each tier has its own
/// entry point, so that low degrees keep their control points in
/// registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Tier {
    /// Degrees up to [`super::LOW_DEGREE_MAX`]: points in four registers.
    Low,
    /// Degrees up to [`super::MEDIUM_DEGREE_MAX`]: eight registers.
    Medium,
    /// Degrees up to [`super::HIGH_DEGREE_MAX`]: sixteen registers, the
    /// triangle written out per degree (generated).
    High,
    /// Any degree up to [`super::GPU_MAX_DEGREE`]: local arrays.
    General,
    /// The general tier's tiles in thirty-three registers, the triangle
    /// written out (generated): run only by pipelines specialised to one
    /// curve shape, whose constant degree leaves the compiler just that
    /// degree's arithmetic (the compensated method's from degree
    /// `LOW_DEGREE_MAX + 1`, the general tier's tiles there).
    Wide,
}

impl Tier {
    /// The tiers in the order a chunk's tiles are sorted.
    pub const ALL: [Tier; 4] = [Tier::Low, Tier::Medium, Tier::High, Tier::General];

    /// The tier of a curve of `degree`.
    #[must_use]
    pub fn of_degree(degree: usize) -> Tier {
        if degree <= super::LOW_DEGREE_MAX {
            Tier::Low
        } else if degree <= super::MEDIUM_DEGREE_MAX {
            Tier::Medium
        } else if degree <= super::HIGH_DEGREE_MAX {
            Tier::High
        } else {
            Tier::General
        }
    }

    /// For a tier whose kernel keeps the control points in registers, the
    /// name its functions use (`load_high_degree`, ...) and the lookup of
    /// its tiles in `shared/batch.wgsl`; `None` for the general tier (local
    /// arrays, its kernels written in the WGSL files).
    #[must_use]
    pub fn registers(self) -> Option<(&'static str, &'static str)> {
        match self {
            Tier::Low => Some(("low", "low_degree_tile")),
            Tier::Medium => Some(("medium", "medium_degree_tile")),
            Tier::High => Some(("high", "high_degree_tile")),
            Tier::Wide => Some(("wide", "general_tile")),
            Tier::General => None,
        }
    }

    /// Position in [`Tier::ALL`] of the tiles the tier's kernel takes
    /// ([`Tier::Wide`] takes the general tier's).
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Tier::Low => 0,
            Tier::Medium => 1,
            Tier::High => 2,
            Tier::General | Tier::Wide => 3,
        }
    }
}

/// Which layout a tessellation kernel writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshLayout {
    /// The `(N + 1) x (M + 1)` grid of every patch.
    Uniform,
    /// Interior grid, boundary ring and transition strips
    /// (`surface::tessellate_adaptive`).
    Adaptive,
}

/// What a tessellation kernel writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshStage {
    /// One vertex per invocation.
    Vertices,
    /// One grid cell (uniform) or one triangle (adaptive) per invocation.
    Indices,
}

/// Every compute kernel the engine can build: an entry point of a file in
/// `shaders/`, or, for the register tiers of curve evaluation, one that
/// [`compose`] generates (`gpu::registers::entry_point_source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// Curve evaluation by `method` for the tiles of one degree tier
    /// (`shaders/eval_de_casteljau.wgsl`, `shaders/eval_bernstein.wgsl`).
    Eval {
        /// de Casteljau or Bernstein.
        method: Method,
        /// The degree tier.
        tier: Tier,
    },
    /// `store_floor` in `shaders/store_floor.wgsl`: writes the bytes of an
    /// evaluation, computing nothing.
    StoreFloor,
    /// Patch tessellation (`shaders/tessellate.wgsl`).
    Tessellate {
        /// The mesh layout.
        layout: MeshLayout,
        /// Vertices or indices.
        stage: MeshStage,
    },
    /// A per-curve job (`shaders/curves.wgsl`).
    Curves(CurveStage),
    /// TwoSum and TwoProduct on known pairs (`shaders/eval_compensated.wgsl`),
    /// the check of [`crate::gpu::Engine::compensated_arithmetic`].
    CompensationSelfTest,
    /// Curve evaluation in f64 by `method` (de Casteljau or Bernstein) for
    /// the tiles of one tier, on adapters with `SHADER_F64`
    /// ([`crate::gpu::Engine::evaluate_f64`]): the kernels of
    /// [`Kernel::Eval`] with `real = f64`, every tier alike.
    EvalF64 {
        /// de Casteljau or Bernstein.
        method: Method,
        /// The degree tier.
        tier: Tier,
    },
}

impl Kernel {
    /// All kernels, for tests and warm-up.
    pub const ALL: [Kernel; 35] = [
        Kernel::Eval {
            method: Method::DeCasteljau,
            tier: Tier::Low,
        },
        Kernel::Eval {
            method: Method::DeCasteljau,
            tier: Tier::Medium,
        },
        Kernel::Eval {
            method: Method::DeCasteljau,
            tier: Tier::High,
        },
        Kernel::Eval {
            method: Method::DeCasteljau,
            tier: Tier::General,
        },
        Kernel::Eval {
            method: Method::DeCasteljau,
            tier: Tier::Wide,
        },
        Kernel::Eval {
            method: Method::Bernstein,
            tier: Tier::Low,
        },
        Kernel::Eval {
            method: Method::Bernstein,
            tier: Tier::Medium,
        },
        Kernel::Eval {
            method: Method::Bernstein,
            tier: Tier::High,
        },
        Kernel::Eval {
            method: Method::Bernstein,
            tier: Tier::General,
        },
        Kernel::Eval {
            method: Method::Bernstein,
            tier: Tier::Wide,
        },
        // No high tier: the host routes those tiles to the general one.
        Kernel::Eval {
            method: Method::CompensatedDeCasteljau,
            tier: Tier::Low,
        },
        Kernel::Eval {
            method: Method::CompensatedDeCasteljau,
            tier: Tier::Medium,
        },
        Kernel::Eval {
            method: Method::CompensatedDeCasteljau,
            tier: Tier::General,
        },
        Kernel::Eval {
            method: Method::CompensatedDeCasteljau,
            tier: Tier::Wide,
        },
        Kernel::StoreFloor,
        Kernel::Tessellate {
            layout: MeshLayout::Uniform,
            stage: MeshStage::Vertices,
        },
        Kernel::Tessellate {
            layout: MeshLayout::Uniform,
            stage: MeshStage::Indices,
        },
        Kernel::Tessellate {
            layout: MeshLayout::Adaptive,
            stage: MeshStage::Vertices,
        },
        Kernel::Tessellate {
            layout: MeshLayout::Adaptive,
            stage: MeshStage::Indices,
        },
        Kernel::Curves(CurveStage::ArcLength),
        Kernel::Curves(CurveStage::ArcLengthParams),
        Kernel::Curves(CurveStage::FlattenCount),
        Kernel::Curves(CurveStage::FlattenWrite),
        Kernel::Curves(CurveStage::Differential),
        Kernel::CompensationSelfTest,
        Kernel::EvalF64 {
            method: Method::DeCasteljau,
            tier: Tier::Low,
        },
        Kernel::EvalF64 {
            method: Method::DeCasteljau,
            tier: Tier::Medium,
        },
        Kernel::EvalF64 {
            method: Method::DeCasteljau,
            tier: Tier::High,
        },
        Kernel::EvalF64 {
            method: Method::DeCasteljau,
            tier: Tier::General,
        },
        Kernel::EvalF64 {
            method: Method::DeCasteljau,
            tier: Tier::Wide,
        },
        Kernel::EvalF64 {
            method: Method::Bernstein,
            tier: Tier::Low,
        },
        Kernel::EvalF64 {
            method: Method::Bernstein,
            tier: Tier::Medium,
        },
        Kernel::EvalF64 {
            method: Method::Bernstein,
            tier: Tier::High,
        },
        Kernel::EvalF64 {
            method: Method::Bernstein,
            tier: Tier::General,
        },
        Kernel::EvalF64 {
            method: Method::Bernstein,
            tier: Tier::Wide,
        },
    ];

    /// The entry point's name in the composed module.
    #[must_use]
    pub fn entry_point(self) -> &'static str {
        use MeshLayout::{Adaptive, Uniform};
        use MeshStage::{Indices, Vertices};
        match self {
            Kernel::Eval { method, tier } => match (method, tier) {
                (Method::DeCasteljau, Tier::Low) => "eval_de_casteljau_low_degree",
                (Method::DeCasteljau, Tier::Medium) => "eval_de_casteljau_medium_degree",
                (Method::DeCasteljau, Tier::High) => "eval_de_casteljau_high_degree",
                (Method::DeCasteljau, Tier::General) => "eval_de_casteljau",
                (Method::DeCasteljau, Tier::Wide) => "eval_de_casteljau_wide_degree",
                (Method::Bernstein, Tier::Low) => "eval_bernstein_low_degree",
                (Method::Bernstein, Tier::Medium) => "eval_bernstein_medium_degree",
                (Method::Bernstein, Tier::High) => "eval_bernstein_high_degree",
                (Method::Bernstein, Tier::General) => "eval_bernstein",
                (Method::Bernstein, Tier::Wide) => "eval_bernstein_wide_degree",
                (Method::CompensatedDeCasteljau, Tier::Low) => "eval_compensated_low_degree",
                (Method::CompensatedDeCasteljau, Tier::Medium) => "eval_compensated_medium_degree",
                (Method::CompensatedDeCasteljau, Tier::Wide) => "eval_compensated_wide_degree",
                (Method::CompensatedDeCasteljau, _) => "eval_compensated",
            },
            // The names of the f32 kernels (the host refuses the
            // compensated method in f64).
            Kernel::EvalF64 { method, tier } => {
                let method = match method {
                    Method::Bernstein => Method::Bernstein,
                    _ => Method::DeCasteljau,
                };
                Kernel::Eval { method, tier }.entry_point()
            }
            Kernel::StoreFloor => "store_floor",
            Kernel::CompensationSelfTest => "compensation_self_test",
            Kernel::Tessellate { layout, stage } => match (layout, stage) {
                (Uniform, Vertices) => "tessellate_vertices",
                (Uniform, Indices) => "tessellate_indices",
                (Adaptive, Vertices) => "tessellate_adaptive_vertices",
                (Adaptive, Indices) => "tessellate_adaptive_indices",
            },
            Kernel::Curves(stage) => match stage {
                CurveStage::ArcLength => "arc_length",
                CurveStage::ArcLengthParams => "arc_length_params",
                CurveStage::FlattenCount => "flatten_count",
                CurveStage::FlattenWrite => "flatten_write",
                CurveStage::Differential => "differential",
            },
        }
    }

    /// Whether the kernel is one of `shaders/tessellate.wgsl`.
    #[must_use]
    pub fn is_tessellation(self) -> bool {
        matches!(self, Kernel::Tessellate { .. })
    }

    /// Whether the kernel reads the `WITH_DERIVATIVES` and `FIXED_SHAPE`
    /// overrides (the pipeline cache keys on both).
    #[must_use]
    pub fn has_derivatives_override(self) -> bool {
        matches!(self, Kernel::Eval { .. } | Kernel::EvalF64 { .. })
    }

    /// Whether the kernel computes in f64 (its module needs the adapter's
    /// `SHADER_F64`, and naga's `FLOAT64` capability).
    #[must_use]
    pub fn is_f64(self) -> bool {
        matches!(self, Kernel::EvalF64 { .. })
    }

    /// Invocations per workgroup (the `@workgroup_size` of the entry point).
    #[must_use]
    pub fn workgroup_size(self) -> u32 {
        super::WORKGROUP_SIZE as u32
    }

    /// The bindings of group 0, in binding order.
    #[must_use]
    pub fn bindings(self) -> &'static [Binding] {
        match self {
            Kernel::StoreFloor => &FLOOR_BINDINGS,
            Kernel::Curves(_) => &CURVES_BINDINGS,
            k if k.is_tessellation() => &TESSELLATION_BINDINGS,
            _ => &EVAL_BINDINGS,
        }
    }

    /// The shared parts and the kernel file, in composition order.
    fn parts(self) -> Vec<Part> {
        match self {
            Kernel::Eval {
                method: Method::DeCasteljau,
                ..
            }
            | Kernel::EvalF64 {
                method: Method::DeCasteljau | Method::CompensatedDeCasteljau,
                ..
            } => vec![
                BATCH,
                RATIONAL,
                DE_CASTELJAU,
                (
                    "eval_de_casteljau.wgsl",
                    include_str!("../../shaders/eval_de_casteljau.wgsl"),
                ),
            ],
            Kernel::Eval {
                method: Method::Bernstein,
                ..
            }
            | Kernel::EvalF64 {
                method: Method::Bernstein,
                ..
            } => vec![
                BATCH,
                RATIONAL,
                BERNSTEIN,
                (
                    "eval_bernstein.wgsl",
                    include_str!("../../shaders/eval_bernstein.wgsl"),
                ),
            ],
            Kernel::Eval {
                method: Method::CompensatedDeCasteljau,
                ..
            }
            | Kernel::CompensationSelfTest => vec![
                BATCH,
                RATIONAL,
                (
                    "eval_compensated.wgsl",
                    include_str!("../../shaders/eval_compensated.wgsl"),
                ),
            ],
            Kernel::Tessellate { .. } => vec![(
                "tessellate.wgsl",
                include_str!("../../shaders/tessellate.wgsl"),
            )],
            Kernel::Curves(_) => vec![("curves.wgsl", include_str!("../../shaders/curves.wgsl"))],
            Kernel::StoreFloor => vec![(
                "store_floor.wgsl",
                include_str!("../../shaders/store_floor.wgsl"),
            )],
        }
    }
}

/// The constants a kernel shares with the host, as `(name, value)`: the
/// one definition of each, which [`compose`] writes into the WGSL.
#[must_use]
pub fn shared_constants(kernel: Kernel) -> Vec<(&'static str, u32)> {
    use super::layout::{
        FLAG_EXPLICIT_PARAMS, FLAG_RATIONAL, NO_FIXED_SHAPE, SHAPE_COLLAPSED_SHIFT,
        SHAPE_POINT_COLLAPSED_SHIFT, SHAPE_REVERSED_SHIFT, TILE_COUNT_SHIFT,
    };
    use super::pack::{
        GPU_MAX_DEGREE, HIGH_DEGREE_MAX, LOW_DEGREE_MAX, MEDIUM_DEGREE_MAX, TILE_POINTS,
        WORKGROUP_SIZE,
    };
    use super::surface::{PATCH_MAX_DEGREE, VERTEX_FLOATS};
    let workgroup = WORKGROUP_SIZE as u32;
    match kernel {
        Kernel::StoreFloor => vec![
            ("WORKGROUP_SIZE", workgroup),
            ("TILE_POINTS", TILE_POINTS as u32),
        ],
        Kernel::Curves(_) => vec![
            ("CURVES_WORKGROUP_SIZE", workgroup),
            ("CURVE_MAX_POINTS", GPU_MAX_DEGREE as u32 + 1),
            ("ARC_MAX_PIECES", super::curves::ARC_MAX_PIECES),
            ("ARC_MAX_PIECES_PLUS_ONE", super::curves::ARC_MAX_PIECES + 1),
            ("ARC_PROBES", super::curves::ARC_PROBES),
            ("DIFFERENTIAL_FLOATS", super::curves::DIFFERENTIAL_FLOATS),
            ("FLATTEN_MAX_SHRINKS", crate::curve::flatten::MAX_SHRINKS),
            (
                "FLATTEN_MAX_RATIONAL_SHRINKS",
                super::curves::FLATTEN_MAX_RATIONAL_SHRINKS,
            ),
        ],
        k if k.is_tessellation() => vec![
            ("PATCH_WORKGROUP_SIZE", workgroup),
            ("PATCH_MAX_POINTS", PATCH_MAX_DEGREE as u32 + 1),
            ("VERTEX_FLOATS", VERTEX_FLOATS as u32),
            ("SHAPE_REVERSED_SHIFT", SHAPE_REVERSED_SHIFT),
            ("SHAPE_COLLAPSED_SHIFT", SHAPE_COLLAPSED_SHIFT),
            ("SHAPE_POINT_COLLAPSED_SHIFT", SHAPE_POINT_COLLAPSED_SHIFT),
        ],
        _ => vec![
            ("WORKGROUP_SIZE", workgroup),
            ("TILE_POINTS", TILE_POINTS as u32),
            ("TILE_COUNT_SHIFT", TILE_COUNT_SHIFT),
            ("LOW_DEGREE_MAX", LOW_DEGREE_MAX as u32),
            ("MEDIUM_DEGREE_MAX", MEDIUM_DEGREE_MAX as u32),
            ("HIGH_DEGREE_MAX", HIGH_DEGREE_MAX as u32),
            ("MAX_DEGREE", GPU_MAX_DEGREE as u32),
            ("MAX_POINTS", GPU_MAX_DEGREE as u32 + 1),
            ("FLAG_RATIONAL", FLAG_RATIONAL),
            ("FLAG_EXPLICIT_PARAMS", FLAG_EXPLICIT_PARAMS),
            ("NO_FIXED_SHAPE", NO_FIXED_SHAPE),
        ],
    }
}

/// The arithmetic type of the curve-evaluation kernels (`shared/batch.wgsl`)
/// and their uniform step, in f32: `t_j = f32(j) * f32(1 / (n - 1))`, as
/// [`super::kernel_parameter`] computes it.
const F32_PRELUDE: &str = "// ---- the kernel's precision (gpu::shaders) ----
alias real = f32;
fn uniform_step(header: CurveHeader) -> real {
    return header.step;
}
";

/// The same in f64: the step `1 / (n - 1)`, rounded once to f64 on the
/// host, is the first of the curve's `params` (the header's `step` is an
/// f32), so that `t_j = f64(j) * step` is exactly
/// [`super::kernel_parameter_f64`].
const F64_PRELUDE: &str = "// ---- the kernel's precision (gpu::shaders) ----
alias real = f64;
fn uniform_step(header: CurveHeader) -> real {
    return params[header.param_offset];
}
";

/// The complete WGSL source of `kernel`: the constants it shares with the
/// host ([`shared_constants`], generated here so that Rust is their one
/// source), then its shared parts and its own file, each headed by a
/// comment naming the file so that errors can be traced back.
#[must_use]
pub fn compose(kernel: Kernel) -> String {
    compose_specialised(kernel, None, Stores::Scalars)
}

/// [`compose`] for a pipeline whose curves all have degree `degree`: the
/// same source, except that a [`Tier::Wide`] kernel's generated
/// registers and triangle stop at that degree (see
/// `gpu::registers::RegisterTier::up_to`).
#[must_use]
pub fn compose_for_degree(kernel: Kernel, degree: Option<usize>) -> String {
    compose_specialised(kernel, degree, Stores::Scalars)
}

/// [`compose_for_degree`] with the output stores `stores` (see
/// [`Stores::for_pipeline`]): the output part, and for [`Stores::Vec4`]
/// register-tier entry points that write points in groups of whole vec4s.
#[must_use]
pub fn compose_specialised(kernel: Kernel, degree: Option<usize>, stores: Stores) -> String {
    let mut source = String::from("// ---- generated from gpu::shaders::shared_constants ----\n");
    for (name, value) in shared_constants(kernel) {
        source.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    if let Kernel::Curves(_) = kernel {
        for (name, value) in super::curves::float_constants() {
            source.push_str(&format!("const {name}: f32 = {value:?};\n"));
        }
    }
    match kernel {
        Kernel::Eval { .. } | Kernel::CompensationSelfTest => source.push_str(F32_PRELUDE),
        Kernel::EvalF64 { .. } => source.push_str(F64_PRELUDE),
        _ => {}
    }
    let output = match (kernel, stores) {
        (Kernel::StoreFloor, Stores::Scalars) => Some(FLOOR_SCALARS),
        (Kernel::StoreFloor, Stores::Vec4 { .. }) => Some(FLOOR_VEC4),
        (
            Kernel::Eval { .. } | Kernel::EvalF64 { .. } | Kernel::CompensationSelfTest,
            Stores::Scalars,
        ) => Some(OUTPUT_SCALARS),
        (Kernel::Eval { .. } | Kernel::EvalF64 { .. }, Stores::Vec4 { .. }) => Some(OUTPUT_VEC4),
        _ => None,
    };
    for (path, text) in kernel.parts().into_iter().chain(output) {
        source.push_str("// ---- shaders/");
        source.push_str(path);
        source.push_str(" ----\n");
        source.push_str(text);
        source.push('\n');
    }
    // The register tiers' functions, and the kernel's entry point when it
    // is one of theirs (the general tiers' are in the WGSL files). The
    // plain tiers are generated in `real`, so the f64 kernels share them.
    let plain_f64 = match kernel {
        Kernel::EvalF64 { method, tier } => Some(Kernel::Eval { method, tier }),
        _ => None,
    };
    if let Some(Kernel::Eval { method, tier }) = plain_f64.or(Some(kernel)) {
        let wide = |registers: super::registers::RegisterTier| match (tier, degree) {
            (Tier::Wide, Some(degree)) => registers.up_to(degree),
            _ => registers,
        };
        let tiers = match method {
            Method::DeCasteljau | Method::Bernstein => {
                vec![super::registers::HIGH, wide(super::registers::WIDE)]
            }
            Method::CompensatedDeCasteljau => vec![
                super::registers::COMPENSATED_MEDIUM,
                wide(super::registers::COMPENSATED_WIDE),
            ],
        };
        source.push_str("// ---- generated by gpu::registers ----\n");
        for registers in tiers {
            source.push_str(&super::registers::tier_source(&registers, method));
        }
        if let Some((name, tiles)) = tier.registers() {
            source.push_str(&super::registers::entry_point_source(
                method,
                name,
                tiles,
                kernel.entry_point(),
                match stores {
                    Stores::Vec4 { dimension } => Some(dimension),
                    Stores::Scalars => None,
                },
            ));
        }
    }
    source
}
