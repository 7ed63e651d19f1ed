//! The kernel table and the one function that composes WGSL sources.
//!
//! Kernels are plain WGSL files in `shaders/`; the helpers they share live
//! in `shaders/shared/`. [`compose`] concatenates a kernel's parts in order.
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

/// The bindings of group 0 shared by the evaluation kernels
/// (`shared/batch.wgsl`): chunk info, headers, coords, params, tiles,
/// binomials, positions, derivatives.
pub const EVAL_BINDINGS: [BindingKind; 8] = [
    BindingKind::Uniform,
    BindingKind::StorageRead,
    BindingKind::StorageRead,
    BindingKind::StorageRead,
    BindingKind::StorageRead,
    BindingKind::StorageRead,
    BindingKind::StorageReadWrite,
    BindingKind::StorageReadWrite,
];

/// The bindings of `store_floor.wgsl`: info, output.
pub const FLOOR_BINDINGS: [BindingKind; 2] = [BindingKind::Uniform, BindingKind::StorageReadWrite];

/// The bindings of `tessellate.wgsl`: info, patch headers, net, vertices,
/// indices.
pub const TESSELLATION_BINDINGS: [BindingKind; 5] = [
    BindingKind::Uniform,
    BindingKind::StorageRead,
    BindingKind::StorageRead,
    BindingKind::StorageReadWrite,
    BindingKind::StorageReadWrite,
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
    pub fn bindings(self) -> &'static [BindingKind] {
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

/// The complete WGSL source of `kernel`: its shared parts, then its own
/// file, each headed by a comment naming the file so that errors can be
/// traced back.
#[must_use]
pub fn compose(kernel: Kernel) -> String {
    let mut source = String::new();
    for (path, text) in kernel.parts() {
        source.push_str("// ---- shaders/");
        source.push_str(path);
        source.push_str(" ----\n");
        source.push_str(text);
        source.push('\n');
    }
    source
}
