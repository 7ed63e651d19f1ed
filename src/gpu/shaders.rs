//! The kernel table and the one function that composes WGSL sources.
//!
//! Kernels are plain WGSL files in `shaders/`; the helpers they share live
//! in `shaders/shared/`. [`compose`] writes the constants shared with the
//! host (from their Rust definitions), then concatenates the kernel's
//! parts in order.
//! The runtime builds pipelines from its output and the naga validation
//! test checks the very same strings, so what is tested is what runs.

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
const DE_CASTELJAU: Part = (
    "shared/de_casteljau.wgsl",
    include_str!("../../shaders/shared/de_casteljau.wgsl"),
);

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

/// Every compute kernel the engine can build: an entry point of a file in
/// `shaders/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// `eval_de_casteljau_low_degree` in `shaders/eval_de_casteljau.wgsl`:
    /// tiles of curves of degree <= 3, control points in registers.
    DeCasteljauLowDegree,
    /// `eval_de_casteljau_medium_degree`: degrees 4 to 7, eight registers.
    DeCasteljauMediumDegree,
    /// `eval_de_casteljau` in `shaders/eval_de_casteljau.wgsl`: any degree.
    DeCasteljau,
    /// `eval_bernstein_low_degree` in `shaders/eval_bernstein.wgsl`.
    BernsteinLowDegree,
    /// `eval_bernstein_medium_degree`: degrees 4 to 7, eight registers.
    BernsteinMediumDegree,
    /// `eval_bernstein` in `shaders/eval_bernstein.wgsl`: any degree.
    Bernstein,
    /// `store_floor` in `shaders/store_floor.wgsl`: writes the bytes of an
    /// evaluation, computing nothing.
    StoreFloor,
    /// `tessellate_vertices` in `shaders/tessellate.wgsl`: one vertex of a
    /// patch's uniform grid per invocation.
    TessellateVertices,
    /// `tessellate_indices` in `shaders/tessellate.wgsl`: the two
    /// triangles of one grid cell per invocation.
    TessellateIndices,
    /// `tessellate_adaptive_vertices`: one vertex of a patch's adaptive
    /// layout (interior grid, boundary ring) per invocation.
    TessellateAdaptiveVertices,
    /// `tessellate_adaptive_indices`: one triangle of the adaptive layout
    /// (interior cell half or transition strip) per invocation.
    TessellateAdaptiveIndices,
}

impl Kernel {
    /// All kernels, for tests and warm-up.
    pub const ALL: [Kernel; 11] = [
        Kernel::DeCasteljauLowDegree,
        Kernel::DeCasteljauMediumDegree,
        Kernel::DeCasteljau,
        Kernel::BernsteinLowDegree,
        Kernel::BernsteinMediumDegree,
        Kernel::Bernstein,
        Kernel::StoreFloor,
        Kernel::TessellateVertices,
        Kernel::TessellateIndices,
        Kernel::TessellateAdaptiveVertices,
        Kernel::TessellateAdaptiveIndices,
    ];

    /// The entry point's name in the composed module.
    #[must_use]
    pub fn entry_point(self) -> &'static str {
        match self {
            Kernel::DeCasteljauLowDegree => "eval_de_casteljau_low_degree",
            Kernel::DeCasteljauMediumDegree => "eval_de_casteljau_medium_degree",
            Kernel::DeCasteljau => "eval_de_casteljau",
            Kernel::BernsteinLowDegree => "eval_bernstein_low_degree",
            Kernel::BernsteinMediumDegree => "eval_bernstein_medium_degree",
            Kernel::Bernstein => "eval_bernstein",
            Kernel::StoreFloor => "store_floor",
            Kernel::TessellateVertices => "tessellate_vertices",
            Kernel::TessellateIndices => "tessellate_indices",
            Kernel::TessellateAdaptiveVertices => "tessellate_adaptive_vertices",
            Kernel::TessellateAdaptiveIndices => "tessellate_adaptive_indices",
        }
    }

    /// Whether the kernel is one of `shaders/tessellate.wgsl`.
    #[must_use]
    pub fn is_tessellation(self) -> bool {
        matches!(
            self,
            Kernel::TessellateVertices
                | Kernel::TessellateIndices
                | Kernel::TessellateAdaptiveVertices
                | Kernel::TessellateAdaptiveIndices
        )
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
            k if k.is_tessellation() => &TESSELLATION_BINDINGS,
            _ => &EVAL_BINDINGS,
        }
    }

    /// The shared parts and the kernel file, in composition order.
    fn parts(self) -> Vec<Part> {
        match self {
            Kernel::DeCasteljauLowDegree
            | Kernel::DeCasteljauMediumDegree
            | Kernel::DeCasteljau => vec![
                BATCH,
                RATIONAL,
                DE_CASTELJAU,
                (
                    "eval_de_casteljau.wgsl",
                    include_str!("../../shaders/eval_de_casteljau.wgsl"),
                ),
            ],
            Kernel::BernsteinLowDegree | Kernel::BernsteinMediumDegree | Kernel::Bernstein => vec![
                BATCH,
                RATIONAL,
                BERNSTEIN,
                (
                    "eval_bernstein.wgsl",
                    include_str!("../../shaders/eval_bernstein.wgsl"),
                ),
            ],
            Kernel::TessellateVertices
            | Kernel::TessellateIndices
            | Kernel::TessellateAdaptiveVertices
            | Kernel::TessellateAdaptiveIndices => vec![(
                "tessellate.wgsl",
                include_str!("../../shaders/tessellate.wgsl"),
            )],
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
        FLAG_EXPLICIT_PARAMS, FLAG_RATIONAL, SHAPE_COLLAPSED_SHIFT, SHAPE_REVERSED_SHIFT,
        TILE_COUNT_SHIFT,
    };
    use super::pack::{
        GPU_MAX_DEGREE, LOW_DEGREE_MAX, MEDIUM_DEGREE_MAX, TILE_POINTS, WORKGROUP_SIZE,
    };
    use super::surface::{PATCH_MAX_DEGREE, VERTEX_FLOATS};
    let workgroup = WORKGROUP_SIZE as u32;
    match kernel {
        Kernel::StoreFloor => vec![("WORKGROUP_SIZE", workgroup)],
        k if k.is_tessellation() => vec![
            ("PATCH_WORKGROUP_SIZE", workgroup),
            ("PATCH_MAX_POINTS", PATCH_MAX_DEGREE as u32 + 1),
            ("VERTEX_FLOATS", VERTEX_FLOATS as u32),
            ("SHAPE_REVERSED_SHIFT", SHAPE_REVERSED_SHIFT),
            ("SHAPE_COLLAPSED_SHIFT", SHAPE_COLLAPSED_SHIFT),
        ],
        _ => vec![
            ("WORKGROUP_SIZE", workgroup),
            ("TILE_POINTS", TILE_POINTS as u32),
            ("TILE_COUNT_SHIFT", TILE_COUNT_SHIFT),
            ("LOW_DEGREE_MAX", LOW_DEGREE_MAX as u32),
            ("MEDIUM_DEGREE_MAX", MEDIUM_DEGREE_MAX as u32),
            ("MAX_DEGREE", GPU_MAX_DEGREE as u32),
            ("MAX_POINTS", GPU_MAX_DEGREE as u32 + 1),
            ("FLAG_RATIONAL", FLAG_RATIONAL),
            ("FLAG_EXPLICIT_PARAMS", FLAG_EXPLICIT_PARAMS),
        ],
    }
}

/// The complete WGSL source of `kernel`: the constants it shares with the
/// host ([`shared_constants`], generated here so that Rust is their one
/// source), then its shared parts and its own file, each headed by a
/// comment naming the file so that errors can be traced back.
#[must_use]
pub fn compose(kernel: Kernel) -> String {
    let mut source = String::from("// ---- generated from gpu::shaders::shared_constants ----\n");
    for (name, value) in shared_constants(kernel) {
        source.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    for (path, text) in kernel.parts() {
        source.push_str("// ---- shaders/");
        source.push_str(path);
        source.push_str(" ----\n");
        source.push_str(text);
        source.push('\n');
    }
    source
}
