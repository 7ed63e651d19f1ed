//! Tensor-product Bézier surfaces: the patch maths (f64 reference) and
//! their tessellation into triangle meshes.
//!
//! `S(u, v) = sum_i sum_j P_ij B_{i,n}(u) B_{j,m}(v)`, polynomial or
//! rational, of degrees up to [`MAX_PATCH_DEGREE`] per direction;
//! [`BezierPatch`] evaluates positions, partial derivatives and unit normals
//! (degenerate boundaries included) and splits, elevates and transposes its
//! net; [`tessellate_uniform`] (a grid) and [`tessellate_adaptive`] (segment
//! counts from a tolerance, [`adaptive_rates`]) turn patches into a
//! watertight [`Mesh`].

pub(crate) mod adaptive;
mod deviation;
pub(crate) mod mesh;
mod patch;

pub use crate::error::PatchError;
pub use adaptive::{
    adaptive_rates, tessellate_adaptive, uniform_grid_for_tolerance, CurvatureBounds, PatchRates,
    MAX_ADAPTIVE_SEGMENTS,
};
pub use deviation::measured_deviation;
pub use mesh::{tessellate_uniform, Grid, Mesh, PatchRange};
pub use patch::{BezierPatch, SurfaceJet, MAX_PATCH_DEGREE};
