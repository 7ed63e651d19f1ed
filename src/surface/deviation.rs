//! How far a mesh is from its patches, measured.

use glam::DVec3;

use super::{BezierPatch, Mesh};

/// The largest distance, over every triangle's centroid and edge
/// midpoints, from the mesh point to the surface point it stands for: for a
/// polynomial patch `S` at the same barycentric `(u, v)`; for a rational one
/// (`S = H / w`) the mesh point `sum mu_i V_i` stands for `S` at
/// `lambda_i ~ mu_i / w(uv_i)`, where the homogeneous interpolant meets it
/// (what the bound of [`super::adaptive_rates`] is about).
///
/// A measurement, not a bound: it samples four points a triangle.
///
/// ```
/// use gputess::surface::{measured_deviation, tessellate_uniform, BezierPatch, Grid};
/// // z = 4 u v on a 2 x 2 grid: the cell diagonals' midpoints are h^2 = 1/4 off.
/// let saddle = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 4.0]])?;
/// let mesh = tessellate_uniform(&[saddle.clone()], Grid::square(2), u64::MAX)?;
/// assert!((measured_deviation(&[saddle], &mesh) - 0.25).abs() < 1e-15);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Panics
/// If `mesh` has more patch ranges than `patches` has patches.
#[must_use]
pub fn measured_deviation<S: Copy + Into<f64>>(patches: &[BezierPatch], mesh: &Mesh<S>) -> f64 {
    const POINTS: [[f64; 3]; 4] = [
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        [0.5, 0.5, 0.0],
        [0.0, 0.5, 0.5],
        [0.5, 0.0, 0.5],
    ];
    let mut worst = 0.0f64;
    for (patch, range) in patches.iter().zip(&mesh.patches) {
        let weight = weight_function(patch);
        let indices = &mesh.indices[range.first_index as usize..][..range.index_count as usize];
        for t in indices.chunks_exact(3) {
            let vertex =
                |i: usize| DVec3::from_array(mesh.positions[t[i] as usize].map(Into::into));
            let uv = |i: usize| mesh.uvs[t[i] as usize].map(Into::into);
            for mu in POINTS {
                let point: DVec3 = (0..3).map(|i| mu[i] * vertex(i)).sum();
                let mut lambda = mu;
                if let Some(w) = &weight {
                    for (i, l) in lambda.iter_mut().enumerate() {
                        let [u, v] = uv(i);
                        *l /= w.eval(u, v).x;
                    }
                    let sum: f64 = lambda.iter().sum();
                    lambda = lambda.map(|l| l / sum);
                }
                let (u, v) = (0..3).fold((0.0, 0.0), |(u, v), i| {
                    (u + lambda[i] * uv(i)[0], v + lambda[i] * uv(i)[1])
                });
                worst = worst.max((patch.eval(u, v) - point).length());
            }
        }
    }
    worst
}

/// `w(u, v)` of a rational patch, as a polynomial patch in x.
fn weight_function(patch: &BezierPatch) -> Option<BezierPatch> {
    let (n, m) = patch.degrees();
    let weights = patch.weights()?;
    BezierPatch::new(n, m, weights.iter().map(|&w| [w, 0.0, 0.0]).collect()).ok()
}
