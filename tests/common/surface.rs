//! Surface helpers shared by the tessellation tests: random patches, the
//! tolerance measured on a mesh, shared edges and their vertices.

use gputess::surface::{measured_deviation, BezierPatch, Mesh};
use rand::rngs::StdRng;
use rand::Rng;

/// A patch of degrees 0 to 6 with coordinates in [-10, 10], rational
/// (weights in [0.2, 5]) when asked.
pub fn random_patch(rng: &mut StdRng, rational: bool) -> BezierPatch {
    let (n, m) = (rng.random_range(0..=6), rng.random_range(0..=6));
    let points = (0..(n + 1) * (m + 1))
        .map(|_| [0; 3].map(|_| rng.random_range(-10.0..10.0)))
        .collect();
    let patch = BezierPatch::new(n, m, points).unwrap();
    if rational {
        let weights = (0..(n + 1) * (m + 1))
            .map(|_| rng.random_range(0.2..5.0))
            .collect();
        patch.with_weights(weights).unwrap()
    } else {
        patch
    }
}

/// The measured deviation of `mesh` and the number of points measured
/// (four a triangle).
pub fn mesh_error<S: Copy + Into<f64>>(patches: &[BezierPatch], mesh: &Mesh<S>) -> (f64, usize) {
    (measured_deviation(patches, mesh), 4 * mesh.triangle_count())
}

/// The control points and weights of edge `e` (0: v = 0, 1: u = 1,
/// 2: v = 1, 3: u = 0), in increasing parameter.
pub fn edge_points(p: &BezierPatch, e: usize) -> Vec<([f64; 3], f64)> {
    let (n, m) = p.degrees();
    let at = |i, j| (p.point(i, j), p.weight(i, j));
    match e {
        0 => (0..=n).map(|i| at(i, 0)).collect(),
        1 => (0..=m).map(|j| at(n, j)).collect(),
        2 => (0..=n).map(|i| at(i, m)).collect(),
        _ => (0..=m).map(|j| at(0, j)).collect(),
    }
}

/// Every pair of patch edges with the same control points (not collapsed
/// to a point): `(a, edge of a, b, edge of b, same direction)`.
pub fn shared_edges(patches: &[BezierPatch]) -> Vec<(usize, usize, usize, usize, bool)> {
    let mut found = Vec::new();
    for a in 0..patches.len() {
        for b in a + 1..patches.len() {
            for ea in 0..4 {
                for eb in 0..4 {
                    let (pa, pb) = (edge_points(&patches[a], ea), edge_points(&patches[b], eb));
                    let reversed: Vec<_> = pb.iter().rev().copied().collect();
                    let same = pa == pb;
                    if (same || pa == reversed) && !pa.windows(2).all(|w| w[0] == w[1]) {
                        found.push((a, ea, b, eb, same));
                    }
                }
            }
        }
    }
    found
}

/// The vertices of patch `k` on its edge `e`, in increasing parameter
/// (found by their uv, so any layout works).
pub fn edge_vertices<S: Copy + Into<f64>>(mesh: &Mesh<S>, k: usize, e: usize) -> Vec<[S; 3]> {
    let range = mesh.patches[k];
    let mut on_edge: Vec<(f64, [S; 3])> = (range.first_vertex
        ..range.first_vertex + range.vertex_count)
        .filter_map(|i| {
            let [u, v] = mesh.uvs[i as usize].map(Into::into);
            let (on, along) = match e {
                0 => (v == 0.0, u),
                1 => (u == 1.0, v),
                2 => (v == 1.0, u),
                _ => (u == 0.0, v),
            };
            on.then_some((along, mesh.positions[i as usize]))
        })
        .collect();
    on_edge.sort_by(|a, b| a.0.total_cmp(&b.0));
    on_edge.into_iter().map(|(_, p)| p).collect()
}

/// The sum of patch `k`'s triangle areas in uv (each must be positive:
/// counter-clockwise, not inverted) and the widest `(u, v)` extent of one
/// triangle.
pub fn uv_area_and_boxes<S: Copy + Into<f64>>(mesh: &Mesh<S>, k: usize) -> (f64, [f64; 2]) {
    let range = mesh.patches[k];
    let indices = &mesh.indices[range.first_index as usize..][..range.index_count as usize];
    let mut area = 0.0;
    let mut widest = [0.0f64; 2];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|i| mesh.uvs[t[i] as usize].map(Into::into));
        let doubled = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        assert!(
            doubled > 0.0,
            "patch {k}: triangle {t:?} at {a:?} {b:?} {c:?} has uv area {doubled}"
        );
        area += doubled / 2.0;
        for d in 0..2 {
            let lo = a[d].min(b[d]).min(c[d]);
            let hi = a[d].max(b[d]).max(c[d]);
            widest[d] = widest[d].max(hi - lo);
        }
    }
    (area, widest)
}
