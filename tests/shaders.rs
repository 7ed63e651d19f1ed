//! Every composed shader parses and validates with naga (no GPU needed),
//! and every Rust struct uploaded to the GPU has naga's layout.

use gputess::curve::Method;
use gputess::gpu::layout::{
    ChunkInfo, CurveHeader, FloorInfo, PatchHeader, TessellationInfo, Tile,
};
use gputess::gpu::shaders::{compose, BindingKind, Kernel, MeshLayout, MeshStage, Tier};
use naga::{AddressSpace, StorageAccess, TypeInner};
use std::mem::{offset_of, size_of};

const GENERAL_DE_CASTELJAU: Kernel = Kernel::Eval {
    method: Method::DeCasteljau,
    tier: Tier::General,
};
const UNIFORM_VERTICES: Kernel = Kernel::Tessellate {
    layout: MeshLayout::Uniform,
    stage: MeshStage::Vertices,
};

fn parse_and_validate(kernel: Kernel) -> (naga::Module, String) {
    let source = compose(kernel);
    let module = naga::front::wgsl::parse_str(&source)
        .unwrap_or_else(|e| panic!("{kernel:?} does not parse:\n{}", e.emit_to_string(&source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| {
        panic!(
            "{kernel:?} does not validate:\n{}",
            e.emit_to_string(&source)
        )
    });
    (module, source)
}

#[test]
fn every_kernel_validates_with_its_entry_point_and_workgroup_size() {
    for kernel in Kernel::ALL {
        let (module, _) = parse_and_validate(kernel);
        let entry = module
            .entry_points
            .iter()
            .find(|e| e.name == kernel.entry_point())
            .unwrap_or_else(|| panic!("{kernel:?}: no entry point {}", kernel.entry_point()));
        assert_eq!(entry.stage, naga::ShaderStage::Compute);
        assert_eq!(
            entry.workgroup_size,
            [kernel.workgroup_size(), 1, 1],
            "{kernel:?}"
        );
        assert_eq!(
            kernel.workgroup_size() as usize,
            gputess::gpu::WORKGROUP_SIZE
        );
    }
}

#[test]
fn bindings_match_the_kernel_table() {
    for kernel in Kernel::ALL {
        let (module, _) = parse_and_validate(kernel);
        let mut found: Vec<(u32, String, BindingKind)> = module
            .global_variables
            .iter()
            .filter_map(|(_, var)| {
                let binding = var.binding.as_ref()?;
                assert_eq!(binding.group, 0, "{kernel:?}: {:?}", var.name);
                let kind = match var.space {
                    AddressSpace::Uniform => BindingKind::Uniform,
                    AddressSpace::Storage { access } if access.contains(StorageAccess::STORE) => {
                        BindingKind::StorageReadWrite
                    }
                    AddressSpace::Storage { .. } => BindingKind::StorageRead,
                    other => panic!("{kernel:?}: unexpected space {other:?}"),
                };
                Some((binding.binding, var.name.clone().unwrap_or_default(), kind))
            })
            .collect();
        found.sort_by_key(|(b, _, _)| *b);
        let expected: Vec<(u32, String, BindingKind)> = kernel
            .bindings()
            .iter()
            .enumerate()
            .map(|(i, b)| (i as u32, b.name.to_string(), b.kind))
            .collect();
        assert_eq!(found, expected, "{kernel:?}");
    }
}

#[test]
fn composition_names_every_part() {
    let source = compose(Kernel::Eval {
        method: Method::Bernstein,
        tier: Tier::General,
    });
    for part in [
        "shared/batch.wgsl",
        "shared/rational.wgsl",
        "shared/bernstein.wgsl",
        "eval_bernstein.wgsl",
    ] {
        assert!(
            source.contains(&format!("// ---- shaders/{part} ----")),
            "{part}"
        );
    }
}

/// naga's (offset, name) of each member and the span of struct `name`.
fn wgsl_struct(module: &naga::Module, name: &str) -> (Vec<(u32, String)>, u32) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"))
        .1;
    match &ty.inner {
        TypeInner::Struct { members, span } => (
            members
                .iter()
                .map(|m| (m.offset, m.name.clone().unwrap_or_default()))
                .collect(),
            *span,
        ),
        other => panic!("{name} is {other:?}"),
    }
}

macro_rules! assert_layout {
    ($module:expr, $wgsl:literal, $rust:ty, [$($field:ident),* $(,)?]) => {{
        let (members, span) = wgsl_struct($module, $wgsl);
        let rust: Vec<(u32, String)> = vec![$((offset_of!($rust, $field) as u32, stringify!($field).to_string())),*];
        assert_eq!(members, rust, "{} vs {}", $wgsl, stringify!($rust));
        assert_eq!(span as usize, size_of::<$rust>(), "size of {}", $wgsl);
    }};
}

#[test]
fn host_structs_match_the_wgsl_layouts() {
    let (module, _) = parse_and_validate(GENERAL_DE_CASTELJAU);
    assert_layout!(
        &module,
        "ChunkInfo",
        ChunkInfo,
        [
            low_end,
            medium_end,
            high_end,
            tile_count,
            always_zero,
            low_workgroups_x,
            medium_workgroups_x,
            high_workgroups_x,
            general_workgroups_x,
            _padding0,
            _padding1,
            _padding2
        ]
    );
    assert_layout!(&module, "Tile", Tile, [first_point, curve_and_count]);
    assert_layout!(
        &module,
        "CurveHeader",
        CurveHeader,
        [
            coord_offset,
            shape,
            output_point,
            output_scalar,
            sample_base,
            sample_count,
            param_offset,
            step,
            output_scale
        ]
    );
    let (module, _) = parse_and_validate(UNIFORM_VERTICES);
    assert_layout!(
        &module,
        "TessellationInfo",
        TessellationInfo,
        [patch_count, vertex_count, cell_count, workgroups_x]
    );
    assert_layout!(
        &module,
        "PatchHeader",
        PatchHeader,
        [
            net_offset,
            shape,
            grid_u,
            grid_v,
            first_vertex,
            first_cell,
            output_scale,
            degenerate_length,
            edges
        ]
    );
    let (module, _) = parse_and_validate(Kernel::StoreFloor);
    assert_layout!(
        &module,
        "FloorInfo",
        FloorInfo,
        [point_count, workgroups_x, dimension, _padding]
    );
}

#[test]
fn kernel_degree_limit_matches_the_host() {
    let (module, _) = parse_and_validate(GENERAL_DE_CASTELJAU);
    let value = |name: &str| u32_constant(&module, name);
    assert_eq!(value("MAX_DEGREE"), gputess::gpu::GPU_MAX_DEGREE);
    assert_eq!(value("MAX_POINTS"), gputess::gpu::GPU_MAX_DEGREE + 1);
    assert_eq!(value("WORKGROUP_SIZE"), gputess::gpu::WORKGROUP_SIZE);
    assert_eq!(value("TILE_POINTS"), gputess::gpu::TILE_POINTS);
    assert_eq!(value("LOW_DEGREE_MAX"), gputess::gpu::LOW_DEGREE_MAX);
    assert_eq!(value("MEDIUM_DEGREE_MAX"), gputess::gpu::MEDIUM_DEGREE_MAX);
    assert_eq!(
        value("TILE_COUNT_SHIFT"),
        gputess::gpu::layout::TILE_COUNT_SHIFT as usize
    );
}

#[test]
fn tessellation_limits_match_the_host() {
    let (module, _) = parse_and_validate(UNIFORM_VERTICES);
    let value = |name: &str| u32_constant(&module, name);
    assert_eq!(
        value("PATCH_MAX_POINTS"),
        gputess::gpu::PATCH_MAX_DEGREE + 1
    );
    assert_eq!(value("PATCH_WORKGROUP_SIZE"), gputess::gpu::WORKGROUP_SIZE);
}

/// Every constant the host shares with a kernel is in the composed module
/// with the host's value, flags included; the WGSL files define none of
/// them themselves (a second definition would not validate either).
#[test]
fn shared_constants_come_from_the_host() {
    use gputess::gpu::shaders::shared_constants;
    for kernel in Kernel::ALL {
        let (module, source) = parse_and_validate(kernel);
        let files = &source[source.find("// ---- shaders/").unwrap()..];
        for (name, value) in shared_constants(kernel) {
            assert_eq!(
                u32_constant(&module, name),
                value as usize,
                "{kernel:?} {name}"
            );
            assert!(
                !files.contains(&format!("const {name}:")),
                "{kernel:?}: {name} is defined in a WGSL file"
            );
        }
    }
    let flags = shared_constants(GENERAL_DE_CASTELJAU);
    assert!(flags.contains(&("FLAG_RATIONAL", gputess::gpu::layout::FLAG_RATIONAL)));
    let tessellation = shared_constants(Kernel::Tessellate {
        layout: MeshLayout::Adaptive,
        stage: MeshStage::Vertices,
    });
    assert!(tessellation.contains(&(
        "SHAPE_REVERSED_SHIFT",
        gputess::gpu::layout::SHAPE_REVERSED_SHIFT
    )));
}

/// The value of the WGSL `const name: u32` in `module`.
fn u32_constant(module: &naga::Module, name: &str) -> usize {
    let (_, constant) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no const {name}"));
    match module.global_expressions[constant.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v as usize,
        ref other => panic!("{name} = {other:?}"),
    }
}
