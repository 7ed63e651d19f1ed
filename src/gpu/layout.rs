//! Host twins of the WGSL structs the kernels read. Each is `#[repr(C)]`,
//! `Pod`, made of `u32`/`f32` only, and checked against naga's layout of
//! the composed shader by `tests/shaders.rs`.

use bytemuck::{Pod, Zeroable};

/// Where a [`Tile`]'s point count starts in `curve_and_count`: 6 bits of
/// count (up to 64 points) above 26 bits of header index.
pub const TILE_COUNT_SHIFT: u32 = 26;

/// Flag bit in [`CurveHeader::shape`]: the curve has weights.
pub const FLAG_RATIONAL: u32 = 1;
/// Flag bit in [`CurveHeader::shape`]: parameters come from the `params` array.
pub const FLAG_EXPLICIT_PARAMS: u32 = 2;

/// The `FIXED_SHAPE` of a pipeline that takes curves of any shape (one
/// specialised to a shape has that [`CurveHeader::shape`] instead).
pub const NO_FIXED_SHAPE: u32 = u32::MAX;

/// Bit of [`PatchHeader::shape`] where the reversed-edge flags start (bit
/// `SHAPE_REVERSED_SHIFT + e` for edge `e`).
pub const SHAPE_REVERSED_SHIFT: u32 = 16;
/// Bit of [`PatchHeader::shape`] where the collapsed-edge flags start
/// (the edge's homogeneous points all equal: its vertices are that point).
pub const SHAPE_COLLAPSED_SHIFT: u32 = 20;
/// Bit of [`PatchHeader::shape`] where the flags of edges whose points
/// (not their weights) are all equal start: there the normal is the limit
/// next to the collapsed edge.
pub const SHAPE_POINT_COLLAPSED_SHIFT: u32 = 24;

/// Mirrors `ChunkInfo` in `shaders/shared/batch.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct ChunkInfo {
    /// Tiles `0..low_end` hold curves of degree <= [`crate::gpu::LOW_DEGREE_MAX`].
    pub low_end: u32,
    /// Tiles `low_end..medium_end` hold curves of degree <= [`crate::gpu::MEDIUM_DEGREE_MAX`].
    pub medium_end: u32,
    /// Tiles `medium_end..high_end` hold curves of degree <= [`crate::gpu::HIGH_DEGREE_MAX`].
    pub high_end: u32,
    /// Tiles `high_end..tile_count` hold the others.
    pub tile_count: u32,
    /// Always 0, which the kernels cannot know: the compensated kernels
    /// select on it to hide values from the compiler's algebraic rewrites
    /// (`shaders/eval_compensated.wgsl`). Also pads to 16 bytes.
    pub always_zero: u32,
    /// Workgroups along x of the low-degree kernel's 2D dispatch.
    pub low_workgroups_x: u32,
    /// Workgroups along x of the medium-degree kernel's 2D dispatch.
    pub medium_workgroups_x: u32,
    /// Workgroups along x of the high-degree kernel's 2D dispatch.
    pub high_workgroups_x: u32,
    /// Workgroups along x of the general kernel's 2D dispatch.
    pub general_workgroups_x: u32,
    /// Pads to 48 bytes.
    pub _padding0: u32,
    /// Pads to 48 bytes.
    pub _padding1: u32,
    /// Pads to 48 bytes.
    pub _padding2: u32,
}

/// Mirrors `Tile` in `shaders/shared/batch.wgsl`: up to
/// [`crate::gpu::TILE_POINTS`] consecutive samples of one curve, evaluated
/// by one invocation.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct Tile {
    /// Chunk-local index of the first output point.
    pub first_point: u32,
    /// Header index `| (points - 1) << TILE_COUNT_SHIFT`.
    pub curve_and_count: u32,
}

impl Tile {
    /// Header index of the tile's curve.
    #[must_use]
    pub fn curve(&self) -> u32 {
        self.curve_and_count & ((1 << TILE_COUNT_SHIFT) - 1)
    }

    /// Points in the tile.
    #[must_use]
    pub fn count(&self) -> u32 {
        (self.curve_and_count >> TILE_COUNT_SHIFT) + 1
    }
}

/// Mirrors `CurveHeader` in `shaders/shared/batch.wgsl`: one curve, or the
/// part of one that falls in a chunk.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CurveHeader {
    /// First scalar of the control points in the chunk's `coords`.
    pub coord_offset: u32,
    /// `degree | dimension << 8 | flags << 16`.
    pub shape: u32,
    /// First output point, chunk-local.
    pub output_point: u32,
    /// First output scalar, chunk-local.
    pub output_scalar: u32,
    /// Sample index (within the whole curve) of the first output point.
    pub sample_base: u32,
    /// Samples of the whole curve.
    pub sample_count: u32,
    /// Explicit sampling: index in the chunk's `params` of the first point's t.
    pub param_offset: u32,
    /// Uniform sampling: `t_j = f32(j) * step`.
    pub step: f32,
    /// `2^a`, by which results are multiplied (see [`crate::gpu::KernelScaling`]).
    pub output_scale: f32,
}

impl CurveHeader {
    /// Packs degree, dimension and flags into [`CurveHeader::shape`].
    #[must_use]
    pub fn shape(degree: u32, dimension: u32, flags: u32) -> u32 {
        debug_assert!(degree < 256 && dimension < 256 && flags < 65536);
        degree | (dimension << 8) | (flags << 16)
    }

    /// The degree packed in a [`CurveHeader::shape`].
    ///
    /// ```
    /// use gputess::gpu::layout::CurveHeader;
    /// assert_eq!(CurveHeader::shape_degree(CurveHeader::shape(10, 3, 1)), 10);
    /// ```
    #[must_use]
    pub fn shape_degree(shape: u32) -> usize {
        (shape & 0xff) as usize
    }

    /// The dimension packed in a [`CurveHeader::shape`].
    ///
    /// ```
    /// use gputess::gpu::layout::CurveHeader;
    /// assert_eq!(CurveHeader::shape_dimension(CurveHeader::shape(10, 3, 1)), 3);
    /// ```
    #[must_use]
    pub fn shape_dimension(shape: u32) -> usize {
        ((shape >> 8) & 0xff) as usize
    }
}

/// Mirrors `FloorInfo` in `shaders/store_floor.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct FloorInfo {
    /// Points to write.
    pub point_count: u32,
    /// Workgroups along x of the 2D dispatch.
    pub workgroups_x: u32,
    /// Scalars per point.
    pub dimension: u32,
    /// Pads the uniform to 16 bytes.
    pub _padding: u32,
}

/// Mirrors `TessellationInfo` in `shaders/tessellate.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct TessellationInfo {
    /// Patches in the chunk.
    pub patch_count: u32,
    /// Vertices in the chunk.
    pub vertex_count: u32,
    /// Grid cells in the chunk (two triangles each).
    pub cell_count: u32,
    /// Workgroups along x of both 2D dispatches.
    pub workgroups_x: u32,
}

/// Mirrors `PatchHeader` in `shaders/tessellate.wgsl`: one patch of a
/// tessellation chunk.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PatchHeader {
    /// First scalar of the homogeneous net (4 per point).
    pub net_offset: u32,
    /// `degree_u | degree_v << 8 | reversed edges << SHAPE_REVERSED_SHIFT |
    /// collapsed edges << SHAPE_COLLAPSED_SHIFT | edges of equal points <<
    /// SHAPE_POINT_COLLAPSED_SHIFT` (bit `e` for edge `e`).
    pub shape: u32,
    /// Segments along `u`.
    pub grid_u: u32,
    /// Segments along `v`.
    pub grid_v: u32,
    /// First vertex, chunk-local.
    pub first_vertex: u32,
    /// First grid cell, chunk-local.
    pub first_cell: u32,
    /// `2^a`, by which positions are multiplied back.
    pub output_scale: f32,
    /// Keeps `edges` at a multiple of 16 bytes, as WGSL aligns it.
    pub _padding: u32,
    /// Adaptive layout: segments of edges 0 to 3 (`grid_u`, `grid_v` are
    /// then the interior counts and `first_cell` the first triangle).
    pub edges: [u32; 4],
    /// Per axis (`x`, `y`, `z`; scaled units): a partial derivative whose
    /// every component is at most this has vanished, as on boundaries
    /// flagged collapsed; it is also the components' rounding noise. `w`:
    /// by how much the twist `S_uv`'s noise is larger. Of the centred net.
    pub partial_noise: [f32; 4],
    /// `xyz`: the point `O` (output units: the middle of the control net's
    /// bounding box) on which the second net is centred, its f32 rounding;
    /// `w`: `2^c`, by which that net was divided. Interior vertices are
    /// `O_high + (O_low + 2^c S_c(u, v))`.
    pub origin: [f32; 4],
    /// `xyz`: what `O` has beyond `origin.xyz` (`O = O_high + O_low`
    /// exactly); `w`: unused.
    pub origin_low: [f32; 4],
}
