//! Adaptive tessellation: segment counts from a tolerance, crack-free
//! between patches.
//!
//! **The bound.** For a polynomial patch of degrees `(n, m)` and any
//! triangle whose `(u, v)` bounding box is at most `du x dv`, the linear
//! interpolant of the triangle's corners stays within
//!
//! `(du^2 M_uu + 2 du dv M_uv + dv^2 M_vv) / 8`
//!
//! of the patch at the same `(u, v)` (Filip, Magedson & Markot 1986), with
//! `M_uu = n (n - 1) max |P_{i+2,j} - 2 P_{i+1,j} + P_ij|`,
//! `M_uv = n m max |P_{i+1,j+1} - P_{i+1,j} - P_{i,j+1} + P_ij|` (the twist
//! term) and `M_vv` likewise in `v`. (The box form follows from the grid
//! form: a triangle inside a box has a smaller enclosing circle than the
//! box, in the metric the three terms define.)
//!
//! A rational patch `S = H / w` is handled in homogeneous space: centre the
//! net at `c` and let `R = max |P_ij - c|`. The point
//! `l_H / l_w` (linear interpolants of `H = sum w_ij (P_ij - c) B_i B_j`
//! and of `w`) lies in the triangle, and
//! `|S - l_H / l_w| <= (|H - l_H| + R |w - l_w|) / min w_ij`, so the same
//! formula holds with `M = (M[H] + R M[w]) / min w` per term. For a
//! polynomial patch this is the formula above.
//!
//! **The mesh.** Each patch gets interior counts `(K_u, K_v)` (at least 2)
//! that meet the bound with the fewest cells, and each boundary edge a
//! count `E` of its own: the largest interior count, along that edge, of
//! all patches that share the edge (same homogeneous control points, in
//! either direction). Two patches sharing an edge therefore place the same
//! vertices on it, computed from the boundary curve alone: the mesh is
//! **crack-free and watertight by construction**. The interior grid
//! `i / K_u, j / K_v` (`0 < i < K_u`, `0 < j < K_v`) is split into two
//! triangles a cell; a ring of transition triangles joins it to the edges,
//! each side a *zipper* that merges the edge's `E + 1` vertices with the
//! inner row's `K - 1` by parameter. As `E >= K`, every triangle lies in a
//! box of `1 / K_u x 1 / K_v`, so the whole mesh holds the tolerance.

use std::collections::HashMap;

use super::mesh::{check_mesh_sizes, grid_parameter, EdgeCurve, Mesh, PatchRange};
use super::patch::BezierPatch;
use super::Grid;
use crate::error::{Error, PatchError};
use crate::scale::{largest_exponent, scale_by_power_of_two};

/// The most segments one patch may have per direction in an adaptive
/// tessellation (and per edge).
pub const MAX_ADAPTIVE_SEGMENTS: u32 = 32768;

/// The segment counts of one patch in an adaptive tessellation: the
/// interior grid and each boundary edge (0: `v = 0`, 1: `u = 1`,
/// 2: `v = 1`, 3: `u = 0`).
///
/// A patch has `(K_u - 1)(K_v - 1) + E_0 + E_1 + E_2 + E_3` vertices and
/// `2 (K_u - 2)(K_v - 2) + sum_s (E_s + K_s - 2)` triangles, where `K_s`
/// is `K_u` for edges 0 and 2 and `K_v` for edges 1 and 3. With every
/// count equal to `N` this is the `N x N` grid: `(N + 1)^2` vertices and
/// `2 N^2` triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PatchRates {
    /// Interior segments `(K_u, K_v)`, each at least 2.
    pub inner: Grid,
    /// Segments of each boundary edge, each at least 1.
    pub edges: [u32; 4],
}

impl PatchRates {
    /// The interior count along edge `side`: `K_u` for 0 and 2, `K_v` for
    /// 1 and 3.
    #[must_use]
    pub fn along(&self, side: usize) -> u32 {
        if side.is_multiple_of(2) {
            self.inner.u
        } else {
            self.inner.v
        }
    }

    /// Vertices of the patch.
    #[must_use]
    pub fn vertices(&self) -> u64 {
        let inner = u64::from(self.inner.u - 1) * u64::from(self.inner.v - 1);
        inner + self.edges.iter().map(|&e| u64::from(e)).sum::<u64>()
    }

    /// Triangles of the patch.
    #[must_use]
    pub fn triangles(&self) -> u64 {
        let inner = 2 * u64::from(self.inner.u - 2) * u64::from(self.inner.v - 2);
        inner
            + (0..4)
                .map(|s| u64::from(self.edges[s]) + u64::from(self.along(s)) - 2)
                .sum::<u64>()
    }

    /// Refuses counts the triangulation cannot use.
    fn check(&self, patch: usize) -> Result<(), Error> {
        let max = MAX_ADAPTIVE_SEGMENTS;
        let inner_ok = (2..=max).contains(&self.inner.u) && (2..=max).contains(&self.inner.v);
        if !inner_ok || self.edges.iter().any(|e| !(1..=max).contains(e)) {
            return Err(Error::InvalidPatch {
                patch,
                problem: PatchError::InvalidGrid {
                    u: self.inner.u,
                    v: self.inner.v,
                },
            });
        }
        Ok(())
    }
}

/// Bounds on a patch's second partial derivatives over `[0, 1]^2`:
/// `|S_uu| <= uu`, `|S_uv| <= uv`, `|S_vv| <= vv` in the sense of the
/// module's bound (for a rational patch, the homogeneous form).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureBounds {
    /// `M_uu`.
    pub uu: f64,
    /// `M_uv`, the twist term.
    pub uv: f64,
    /// `M_vv`.
    pub vv: f64,
}

impl CurvatureBounds {
    /// The bounds of `patch` (see the module documentation).
    ///
    /// ```
    /// use gputess::surface::{BezierPatch, CurvatureBounds};
    /// // z = u v: no curvature along u or v, a twist of 1.
    /// let saddle = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]])?;
    /// let m = CurvatureBounds::of(&saddle);
    /// assert_eq!((m.uu, m.uv, m.vv), (0.0, 1.0, 0.0));
    /// # Ok::<(), gputess::surface::PatchError>(())
    /// ```
    #[must_use]
    pub fn of(patch: &BezierPatch) -> Self {
        let (n, m) = patch.degrees();
        let points = patch.points();
        let Some(weights) = patch.weights() else {
            return Self::of_net(n, m, 3, &points.concat());
        };
        // Centre the net so that R, and with it the weight term, is small.
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let centre: [f64; 3] = std::array::from_fn(|a| lo[a] / 2.0 + hi[a] / 2.0);
        let offset = |p: &[f64; 3]| -> [f64; 3] { std::array::from_fn(|a| p[a] - centre[a]) };
        let radius = points
            .iter()
            .map(|p| norm(&offset(p)))
            .fold(0.0, nan_is_infinite_max);
        let homogeneous: Vec<f64> = points
            .iter()
            .zip(weights)
            .flat_map(|(p, &w)| offset(p).map(|x| w * x))
            .collect();
        let h = Self::of_net(n, m, 3, &homogeneous);
        let w = Self::of_net(n, m, 1, weights);
        let min_weight = weights.iter().copied().fold(f64::INFINITY, f64::min);
        let combine = |h: f64, w: f64| (h + radius * w) / min_weight;
        CurvatureBounds {
            uu: combine(h.uu, w.uu),
            uv: combine(h.uv, w.uv),
            vv: combine(h.vv, w.vv),
        }
    }

    /// The bounds of a polynomial net of `lanes` scalars a point.
    fn of_net(n: usize, m: usize, lanes: usize, net: &[f64]) -> Self {
        let at = |i: usize, j: usize, a: usize| net[(j * (n + 1) + i) * lanes + a];
        let mut uu = 0.0;
        let mut uv = 0.0;
        let mut vv = 0.0;
        let mut difference = vec![0.0; lanes];
        for j in 0..=m {
            for i in 0..=n {
                if i + 2 <= n {
                    // (P_i + P_{i+2}) - 2 P_{i+1}: the same bits in either
                    // direction along the row.
                    for (a, d) in difference.iter_mut().enumerate() {
                        *d = (at(i, j, a) + at(i + 2, j, a)) - 2.0 * at(i + 1, j, a);
                    }
                    uu = nan_is_infinite_max(uu, norm(&difference));
                }
                if j + 2 <= m {
                    for (a, d) in difference.iter_mut().enumerate() {
                        *d = (at(i, j, a) + at(i, j + 2, a)) - 2.0 * at(i, j + 1, a);
                    }
                    vv = nan_is_infinite_max(vv, norm(&difference));
                }
                if i < n && j < m {
                    for (a, d) in difference.iter_mut().enumerate() {
                        *d = (at(i + 1, j + 1, a) - at(i + 1, j, a))
                            - (at(i, j + 1, a) - at(i, j, a));
                    }
                    uv = nan_is_infinite_max(uv, norm(&difference));
                }
            }
        }
        let (n, m) = (n as f64, m as f64);
        CurvatureBounds {
            uu: n * (n - 1.0) * uu,
            uv: n * m * uv,
            vv: m * (m - 1.0) * vv,
        }
    }

    /// The module's bound for triangles in boxes of `du x dv`.
    #[must_use]
    pub fn error_bound(&self, du: f64, dv: f64) -> f64 {
        (du * du * self.uu + 2.0 * du * dv * self.uv + dv * dv * self.vv) / 8.0
    }

    /// The fewest segments `(K_u, K_v)` (real, at least 1) whose cells
    /// `1 / K_u x 1 / K_v` meet `tolerance`: the cell of largest area under
    /// the bound, `du / dv = sqrt(M_vv / M_uu)`, shrunk to the unit square.
    /// Infinite where the bound cannot be met in f64.
    #[must_use]
    pub fn segments_for(&self, tolerance: f64) -> (f64, f64) {
        let (a, b, c) = (self.uu, self.uv, self.vv);
        if ![a, b, c].iter().all(|x| x.is_finite()) {
            return (f64::INFINITY, f64::INFINITY);
        }
        let budget = 8.0 * tolerance;
        // The unconstrained optimum (infinite steps where a direction is
        // straight).
        let (du, dv) = if a > 0.0 && c > 0.0 {
            (
                (budget / (2.0 * a + 2.0 * b * (a / c).sqrt())).sqrt(),
                (budget / (2.0 * c + 2.0 * b * (c / a).sqrt())).sqrt(),
            )
        } else if a > 0.0 {
            (0.0, f64::INFINITY)
        } else if c > 0.0 {
            (f64::INFINITY, 0.0)
        } else if b > 0.0 {
            let step = (budget / (2.0 * b)).sqrt();
            (step, step)
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        // Solves q t^2 + 2 b t + (p - budget) <= 0 for the other step when
        // one is held at 1 (p = its own term).
        let other = |p: f64, q: f64| -> f64 {
            let rest = (budget - p).max(0.0);
            if q > 0.0 {
                ((rest * q + b * b).sqrt() - b) / q
            } else if b > 0.0 {
                rest / (2.0 * b)
            } else {
                f64::INFINITY
            }
        };
        let (du, dv) = match (du >= 1.0, dv >= 1.0) {
            (true, true) => (1.0, 1.0),
            (true, false) => (1.0, other(a, c).min(1.0)),
            (false, true) => (other(c, a).min(1.0), 1.0),
            (false, false) => (du, dv),
        };
        (1.0 / du, 1.0 / dv)
    }
}

/// `max` that treats NaN (from overflowing differences) as infinity.
fn nan_is_infinite_max(a: f64, b: f64) -> f64 {
    if b.is_nan() {
        f64::INFINITY
    } else {
        a.max(b)
    }
}

fn norm(v: &[f64]) -> f64 {
    // Scaled so that huge and tiny coordinates neither overflow nor
    // underflow.
    let exponent = largest_exponent(v);
    let sum: f64 = v
        .iter()
        .map(|&x| scale_by_power_of_two(x, -exponent).powi(2))
        .sum();
    scale_by_power_of_two(sum.sqrt(), exponent)
}

/// Refuses a tolerance that is not finite and positive.
pub(crate) fn check_tolerance(tolerance: f64) -> Result<(), Error> {
    if tolerance.is_finite() && tolerance > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidOption {
            option: "tolerance",
            reason: format!("{tolerance:?}; it must be finite and positive"),
        })
    }
}

/// Segment counts for every patch that hold `tolerance` (a distance in the
/// patches' units) and agree on shared edges; see the module documentation
/// for the bound and the edge rule.
///
/// ```
/// use gputess::surface::{adaptive_rates, BezierPatch};
/// // z = u^2: curved along u only.
/// let p = BezierPatch::new(2, 1, vec![[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 1.0],
///                                     [0.0, 1.0, 0.0], [0.5, 1.0, 0.0], [1.0, 1.0, 1.0]])?;
/// let rates = adaptive_rates(&[p], 1e-3)?;
/// // M_uu = 2 |(0,0,0) - 2 (0.5,0,0) + (1,0,1)| = 2: K_u = ceil(sqrt(2 / (8e-3))) = 16.
/// assert_eq!((rates[0].inner.u, rates[0].inner.v), (16, 2));
/// assert_eq!(rates[0].edges, [16, 2, 16, 2]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`Error::InvalidOption`] for a tolerance that is not finite and
/// positive; [`Error::InvalidPatch`] with [`PatchError::RateTooHigh`] for a
/// patch that would need more than [`MAX_ADAPTIVE_SEGMENTS`] per
/// direction.
pub fn adaptive_rates(patches: &[BezierPatch], tolerance: f64) -> Result<Vec<PatchRates>, Error> {
    check_tolerance(tolerance)?;
    let mut rates = Vec::with_capacity(patches.len());
    for (k, patch) in patches.iter().enumerate() {
        let (nu, nv) = CurvatureBounds::of(patch).segments_for(tolerance);
        let count = |needed: f64, direction| {
            if needed <= f64::from(MAX_ADAPTIVE_SEGMENTS) {
                Ok((needed.ceil() as u32).max(2))
            } else {
                Err(Error::InvalidPatch {
                    patch: k,
                    problem: PatchError::RateTooHigh {
                        direction,
                        needed,
                        max: MAX_ADAPTIVE_SEGMENTS,
                    },
                })
            }
        };
        let inner = Grid {
            u: count(nu, "u")?,
            v: count(nv, "v")?,
        };
        rates.push(PatchRates {
            inner,
            edges: [inner.u, inner.v, inner.u, inner.v],
        });
    }
    // Shared edges take the largest count of the patches that share them.
    let mut shared: HashMap<Vec<u64>, u32> = HashMap::new();
    let keys: Vec<[Option<Vec<u64>>; 4]> = patches
        .iter()
        .map(|p| std::array::from_fn(|e| EdgeCurve::new(p.edge_curve(e)).shared_key()))
        .collect();
    for (key, rate) in keys.iter().zip(&rates) {
        for (e, key) in key.iter().enumerate() {
            if let Some(key) = key {
                let entry = shared.entry(key.clone()).or_insert(0);
                *entry = (*entry).max(rate.along(e));
            }
        }
    }
    for (key, rate) in keys.iter().zip(&mut rates) {
        for (e, key) in key.iter().enumerate() {
            if let Some(key) = key {
                rate.edges[e] = shared[key];
            }
        }
    }
    Ok(rates)
}

/// The smallest uniform `N x N` grid that the bound guarantees for every
/// patch at `tolerance`: what an adaptive tessellation is measured against.
///
/// # Errors
/// As [`adaptive_rates`].
pub fn uniform_grid_for_tolerance(patches: &[BezierPatch], tolerance: f64) -> Result<Grid, Error> {
    check_tolerance(tolerance)?;
    let mut n = 1u32;
    for (k, patch) in patches.iter().enumerate() {
        let m = CurvatureBounds::of(patch);
        let needed = ((m.uu + 2.0 * m.uv + m.vv) / (8.0 * tolerance)).sqrt();
        if needed.is_nan() || needed > f64::from(MAX_ADAPTIVE_SEGMENTS) {
            return Err(Error::InvalidPatch {
                patch: k,
                problem: PatchError::RateTooHigh {
                    direction: "u and v",
                    needed,
                    max: MAX_ADAPTIVE_SEGMENTS,
                },
            });
        }
        n = n.max(needed.ceil() as u32);
    }
    Ok(Grid::square(n))
}

/// Bytes one vertex takes in a [`Mesh`] (position, normal, uv in f64).
const VERTEX_BYTES: u64 = 8 * 8;

/// Tessellates every patch with its segment counts (from
/// [`adaptive_rates`], or any counts that agree on shared edges): the CPU
/// reference of the adaptive mesh. A patch's vertices are its interior
/// grid, row after row (`u = (i + 1) / K_u`, `v = (j + 1) / K_v`), then
/// its boundary counter-clockwise from `(0, 0)`: `E_0` vertices along
/// `v = 0`, `E_1` along `u = 1`, `E_2` along `v = 1` (from `u = 1`), `E_3`
/// along `u = 0` (from `v = 1`). Its triangles are the interior cells, then
/// the four transition strips in the same order.
///
/// ```
/// use gputess::surface::{adaptive_rates, tessellate_adaptive, BezierPatch};
/// let flat = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])?;
/// let rates = adaptive_rates(&[flat.clone()], 0.01)?;
/// let mesh = tessellate_adaptive(&[flat], &rates, u64::MAX)?;
/// // A flat patch needs no more than the smallest ring: 2 x 2 cells.
/// assert_eq!((mesh.positions.len(), mesh.triangle_count()), (9, 8));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`Error::InvalidOption`] if `rates` and `patches` differ in length;
/// [`Error::InvalidPatch`] for counts under 2 (interior) or 1 (edges) or
/// over [`MAX_ADAPTIVE_SEGMENTS`]; [`Error::MeshTooLarge`] over
/// `max_bytes` (checked before anything is allocated) or `u32` indices.
pub fn tessellate_adaptive(
    patches: &[BezierPatch],
    rates: &[PatchRates],
    max_bytes: u64,
) -> Result<Mesh, Error> {
    check_rates(patches.len(), rates)?;
    check_mesh_sizes(
        rates.iter().map(|r| (r.vertices(), 3 * r.triangles())),
        VERTEX_BYTES,
        max_bytes,
    )?;
    let vertices: u64 = rates.iter().map(PatchRates::vertices).sum();
    let entries: u64 = rates.iter().map(|r| 3 * r.triangles()).sum();
    let mut mesh = Mesh::default();
    let reserve = |e: std::collections::TryReserveError| {
        Error::TooLarge(format!("a mesh of {vertices} vertices: {e}"))
    };
    let count = vertices as usize;
    mesh.positions.try_reserve_exact(count).map_err(reserve)?;
    mesh.normals.try_reserve_exact(count).map_err(reserve)?;
    mesh.uvs.try_reserve_exact(count).map_err(reserve)?;
    mesh.indices
        .try_reserve_exact(entries as usize)
        .map_err(reserve)?;
    for (patch, rate) in patches.iter().zip(rates) {
        tessellate_patch(patch, rate, &mut mesh);
    }
    Ok(mesh)
}

/// Checks that there is one valid [`PatchRates`] per patch.
pub(crate) fn check_rates(patches: usize, rates: &[PatchRates]) -> Result<(), Error> {
    if rates.len() != patches {
        return Err(Error::InvalidOption {
            option: "rates",
            reason: format!("{} segment counts for {patches} patches", rates.len()),
        });
    }
    rates.iter().enumerate().try_for_each(|(k, r)| r.check(k))
}

/// The `(u, v)` of boundary vertex `i` of `side` (counter-clockwise
/// from the side's first corner), and the grid line of its edge curve
/// (counted in the curve's own direction) that it sits on.
pub(crate) fn ring_parameter(side: usize, i: u32, segments: u32) -> ([f64; 2], u32) {
    match side {
        0 => ([grid_parameter(i, segments), 0.0], i),
        1 => ([1.0, grid_parameter(i, segments)], i),
        2 => ([grid_parameter(segments - i, segments), 1.0], segments - i),
        _ => ([0.0, grid_parameter(segments - i, segments)], segments - i),
    }
}

fn tessellate_patch(patch: &BezierPatch, rates: &PatchRates, mesh: &mut Mesh) {
    let first_vertex = mesh.positions.len() as u32;
    let first_index = mesh.indices.len() as u32;
    let Grid { u: ku, v: kv } = rates.inner;
    let mut push = |position: [f64; 3], uv: [f64; 2]| {
        mesh.positions.push(position);
        mesh.normals.push(patch.normal(uv[0], uv[1]).to_array());
        mesh.uvs.push(uv);
    };
    for j in 1..kv {
        let v = grid_parameter(j, kv);
        for i in 1..ku {
            let u = grid_parameter(i, ku);
            push(patch.eval(u, v).to_array(), [u, v]);
        }
    }
    for side in 0..4 {
        let edge = EdgeCurve::new(patch.edge_curve(side));
        let segments = rates.edges[side];
        for i in 0..segments {
            let (uv, k) = ring_parameter(side, i, segments);
            push(edge.eval(k, segments).to_array(), uv);
        }
    }
    // Interior cells, split as the uniform grid splits them.
    let row = ku - 1;
    let inner = |i: u32, j: u32| first_vertex + j * row + i;
    for j in 0..kv - 2 {
        for i in 0..ku - 2 {
            let (a, b, c, d) = (
                inner(i, j),
                inner(i + 1, j),
                inner(i + 1, j + 1),
                inner(i, j + 1),
            );
            mesh.indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    // The transition strips: merge the edge's vertices (parameters
    // i / E along the side) with the inner row's ((p + 1) / K), edge
    // first on a tie.
    let ring_start = first_vertex + row * (kv - 1);
    let ring_len: u32 = rates.edges.iter().sum();
    let mut side_start = 0;
    for side in 0..4 {
        let e = rates.edges[side];
        let k = rates.along(side);
        let outer = |i: u32| ring_start + (side_start + i) % ring_len;
        let inner_side = |p: u32| match side {
            0 => inner(p, 0),
            1 => inner(ku - 2, p),
            2 => inner(ku - 2 - p, kv - 2),
            _ => inner(0, kv - 2 - p),
        };
        let (mut i, mut p) = (0, 0);
        while i < e || p < k - 2 {
            let edge_next = i < e
                && (p == k - 2
                    || u64::from(i + 1) * u64::from(k) <= u64::from(p + 2) * u64::from(e));
            if edge_next {
                mesh.indices
                    .extend_from_slice(&[outer(i), outer(i + 1), inner_side(p)]);
                i += 1;
            } else {
                mesh.indices
                    .extend_from_slice(&[outer(i), inner_side(p + 1), inner_side(p)]);
                p += 1;
            }
        }
        side_start += e;
    }
    mesh.patches.push(PatchRange {
        first_vertex,
        vertex_count: mesh.positions.len() as u32 - first_vertex,
        first_index,
        index_count: mesh.indices.len() as u32 - first_index,
    });
}
