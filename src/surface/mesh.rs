//! Triangle meshes from patches: the CPU reference tessellation.

use glam::DVec3;

use super::patch::BezierPatch;
use crate::curve::BezierView;
use crate::error::{Error, PatchError};

/// Where one patch's vertices and indices sit in a [`Mesh`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatchRange {
    /// Index of the patch's first vertex.
    pub first_vertex: u32,
    /// Its number of vertices.
    pub vertex_count: u32,
    /// Index of its first entry in [`Mesh::indices`].
    pub first_index: u32,
    /// Its number of index entries (three per triangle).
    pub index_count: u32,
}

/// A triangle mesh of patches: per-vertex position, unit normal and the
/// patch's own `(u, v)`, and counter-clockwise triangles (seen from the
/// side the normal points to), one [`PatchRange`] per patch.
///
/// `S = f64` from the CPU reference ([`tessellate_uniform`]), `S = f32`
/// from the GPU (`gpu::Engine::tessellate`), with the same layout.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh<S = f64> {
    /// Vertex positions.
    pub positions: Vec<[S; 3]>,
    /// Unit normals, one per vertex.
    pub normals: Vec<[S; 3]>,
    /// Each vertex's `(u, v)` in its patch, in `[0, 1]^2`.
    pub uvs: Vec<[S; 2]>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
    /// One range per patch, in input order.
    pub patches: Vec<PatchRange>,
}

impl<S> Mesh<S> {
    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// Segments per patch of a uniform grid: `u` by `v`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// Segments along `u` (at least 1).
    pub u: u32,
    /// Segments along `v` (at least 1).
    pub v: u32,
}

impl Grid {
    /// `n` by `n` segments.
    #[must_use]
    pub const fn square(n: u32) -> Self {
        Grid { u: n, v: n }
    }

    /// Vertices of one patch: `(u + 1) (v + 1)` (saturating).
    #[must_use]
    pub fn vertices(&self) -> u64 {
        (u64::from(self.u) + 1).saturating_mul(u64::from(self.v) + 1)
    }

    /// Index entries of one patch: six per cell (saturating).
    #[must_use]
    pub fn index_entries(&self) -> u64 {
        (6 * u64::from(self.u)).saturating_mul(u64::from(self.v))
    }
}

/// The most vertices one mesh may index with `u32`.
pub(crate) const MAX_VERTICES: u64 = u32::MAX as u64;

/// Bytes one vertex takes in a [`Mesh`] (position, normal, uv in f64).
const VERTEX_BYTES: u64 = 8 * 8;

/// Tessellates every patch on a uniform `grid`: vertex `(k, l)` of a patch
/// is at `(u, v) = (k / grid.u, l / grid.v)`, each cell is split into two
/// triangles along its `(0, 0)-(1, 1)` diagonal.
///
/// **Watertight**: a vertex on a boundary is evaluated from that boundary
/// curve alone (the edge row or column of the net), in the orientation
/// shared by every patch that has this edge (the one whose first control
/// point is smaller, lexicographically), at the same parameters. Two
/// patches sharing an edge (same control points, either direction) thus
/// produce bit-identical vertices along it.
///
/// The output is capped at `max_bytes`, checked before anything is
/// allocated.
///
/// ```
/// use gputess::surface::{tessellate_uniform, BezierPatch, Grid};
/// let flat = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])?;
/// let mesh = tessellate_uniform(&[flat], Grid::square(4), u64::MAX)?;
/// assert_eq!((mesh.positions.len(), mesh.triangle_count()), (25, 32));
/// assert!(mesh.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`Error::InvalidPatch`] with [`PatchError::InvalidGrid`] for a grid
/// with a zero count; [`Error::MeshTooLarge`] (naming the patch that
/// crosses it) over `max_bytes` or past `u32` indices.
pub fn tessellate_uniform(
    patches: &[BezierPatch],
    grid: Grid,
    max_bytes: u64,
) -> Result<Mesh, Error> {
    check_mesh_size(patches.len(), grid, VERTEX_BYTES, max_bytes)?;
    let vertices = grid.vertices() as usize * patches.len();
    let mut mesh = Mesh::default();
    let reserve = |e: std::collections::TryReserveError| {
        Error::TooLarge(format!("a mesh of {vertices} vertices: {e}"))
    };
    mesh.positions
        .try_reserve_exact(vertices)
        .map_err(reserve)?;
    mesh.normals.try_reserve_exact(vertices).map_err(reserve)?;
    mesh.uvs.try_reserve_exact(vertices).map_err(reserve)?;
    mesh.indices
        .try_reserve_exact(grid.index_entries() as usize * patches.len())
        .map_err(reserve)?;
    for patch in patches {
        tessellate_patch(patch, grid, &mut mesh);
    }
    Ok(mesh)
}

/// Refuses a grid with a zero count and, naming the first patch that
/// crosses it, a mesh of `patches` patches on `grid` that `u32` indices
/// cannot address, or whose vertices
/// (`vertex_bytes` each) and indices (4 bytes each) exceed `max_bytes`.
pub(crate) fn check_mesh_size(
    patches: usize,
    grid: Grid,
    vertex_bytes: u64,
    max_bytes: u64,
) -> Result<(), Error> {
    if grid.u == 0 || grid.v == 0 {
        return Err(Error::InvalidPatch {
            patch: 0,
            problem: PatchError::InvalidGrid {
                u: grid.u,
                v: grid.v,
            },
        });
    }
    check_mesh_sizes(
        (0..patches).map(|_| (grid.vertices(), grid.index_entries())),
        vertex_bytes,
        max_bytes,
    )
}

/// Refuses, naming the first patch that crosses it, a mesh of patches of
/// `(vertices, index entries)` each that `u32` indices cannot address, or
/// whose vertices (`vertex_bytes` each) and indices (4 bytes each) exceed
/// `max_bytes`.
pub(crate) fn check_mesh_sizes(
    sizes: impl Iterator<Item = (u64, u64)>,
    vertex_bytes: u64,
    max_bytes: u64,
) -> Result<(), Error> {
    let (mut vertices, mut entries, mut bytes) = (0u64, 0u64, 0u64);
    for (k, (patch_vertices, patch_entries)) in sizes.enumerate() {
        vertices = vertices.saturating_add(patch_vertices);
        entries = entries.saturating_add(patch_entries);
        // `PatchRange` counts index entries in u32 too.
        for (count, what) in [(vertices, "vertices"), (entries, "index entries")] {
            if count > MAX_VERTICES {
                return Err(Error::MeshIndexOverflow {
                    patch: k,
                    count,
                    what,
                    max: MAX_VERTICES,
                });
            }
        }
        bytes = bytes
            .saturating_add(patch_vertices.saturating_mul(vertex_bytes))
            .saturating_add(patch_entries.saturating_mul(4));
        if bytes > max_bytes {
            return Err(Error::MeshTooLarge {
                patch: k,
                bytes,
                cap: max_bytes,
            });
        }
    }
    Ok(())
}

/// The parameter of grid line `k` of `segments`: exactly 0 and 1 at the
/// ends.
pub(crate) fn grid_parameter(k: u32, segments: u32) -> f64 {
    if k == segments {
        1.0
    } else {
        f64::from(k) / f64::from(segments)
    }
}

fn tessellate_patch(patch: &BezierPatch, grid: Grid, mesh: &mut Mesh) {
    let first_vertex = mesh.positions.len() as u32;
    let first_index = mesh.indices.len() as u32;
    let edges: Vec<EdgeCurve> = (0..4)
        .map(|e| EdgeCurve::new(patch.edge_curve(e)))
        .collect();
    for l in 0..=grid.v {
        let v = grid_parameter(l, grid.v);
        for k in 0..=grid.u {
            let u = grid_parameter(k, grid.u);
            // Boundary vertices come from their edge curve alone.
            let position = if l == 0 {
                edges[0].eval(k, grid.u)
            } else if l == grid.v {
                edges[2].eval(k, grid.u)
            } else if k == 0 {
                edges[3].eval(l, grid.v)
            } else if k == grid.u {
                edges[1].eval(l, grid.v)
            } else {
                patch.eval(u, v)
            };
            mesh.positions.push(position.to_array());
            mesh.normals.push(patch.normal(u, v).to_array());
            mesh.uvs.push([u, v]);
        }
    }
    let row = grid.u + 1;
    for l in 0..grid.v {
        for k in 0..grid.u {
            let a = first_vertex + l * row + k;
            let (b, c, d) = (a + 1, a + row + 1, a + row);
            mesh.indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    mesh.patches.push(PatchRange {
        first_vertex,
        vertex_count: mesh.positions.len() as u32 - first_vertex,
        first_index,
        index_count: mesh.indices.len() as u32 - first_index,
    });
}

/// Whether a boundary curve (homogeneous points, 4 lanes each) runs
/// against its canonical direction: the one whose sequence of points is
/// lexicographically smaller, first to last. Both patches sharing an edge
/// agree on it, whichever way each traverses the edge.
pub(crate) fn edge_is_reversed(forward: &[f64]) -> bool {
    let points: Vec<&[f64]> = forward.chunks(4).collect();
    points
        .iter()
        .rev()
        .zip(&points)
        .find_map(|(b, f)| b.partial_cmp(f).filter(|o| o.is_ne()))
        .is_some_and(|o| o.is_lt())
}

/// Whether every homogeneous point of a boundary curve is the same.
pub(crate) fn edge_is_collapsed(points: &[f64]) -> bool {
    points.chunks(4).all(|p| p == &points[..4])
}

/// A boundary curve in its canonical direction (see
/// [`tessellate_uniform`]): evaluating at grid line `k` of `n` gives the
/// same bits whichever patch, and whichever direction, it came from.
pub(crate) struct EdgeCurve {
    homogeneous: Vec<f64>,
    reversed: bool,
}

impl EdgeCurve {
    pub(crate) fn new(forward: Vec<f64>) -> Self {
        let reversed = edge_is_reversed(&forward);
        let homogeneous = if reversed {
            let points: Vec<&[f64]> = forward.chunks(4).rev().collect();
            points.concat()
        } else {
            forward
        };
        EdgeCurve {
            homogeneous,
            reversed,
        }
    }

    /// What identifies the edge among patches: the bits of its canonical
    /// homogeneous points; `None` for a collapsed edge, which no patch
    /// needs to agree on (all its vertices are its one point).
    pub(crate) fn shared_key(&self) -> Option<Vec<u64>> {
        if edge_is_collapsed(&self.homogeneous) {
            return None;
        }
        // +0 and -0 are the same point.
        Some(
            self.homogeneous
                .iter()
                .map(|x| (x + 0.0).to_bits())
                .collect(),
        )
    }

    pub(crate) fn eval(&self, k: u32, segments: u32) -> DVec3 {
        // A collapsed edge is its one point, exactly (de Casteljau's
        // convex combinations of equal points can round away from it).
        if edge_is_collapsed(&self.homogeneous) {
            let h = &self.homogeneous;
            return DVec3::new(h[0], h[1], h[2]) / h[3];
        }
        let k = if self.reversed { segments - k } else { k };
        let t = grid_parameter(k, segments);
        let h = BezierView::new_unchecked(4, &self.homogeneous, None).eval_de_casteljau(t);
        DVec3::new(h[0], h[1], h[2]) / h[3]
    }
}
