//! Adaptive tessellation on the CPU: segment counts from a tolerance, the
//! transition triangulation, and the tolerance measured on the mesh.

mod common;

use common::surface::{edge_vertices, mesh_error, random_patch, shared_edges, uv_area_and_boxes};
use glam::DVec3;
use gputess::surface::{
    adaptive_rates, tessellate_adaptive, tessellate_uniform, uniform_grid_for_tolerance,
    BezierPatch, CurvatureBounds, Grid, PatchError, PatchRates,
};
use gputess::{io, Error};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TEAPOT: &str = include_str!("../data/teapot.bpt");

fn teapot() -> Vec<BezierPatch> {
    io::parse_bpt(TEAPOT).expect("the teapot parses")
}

/// Random patches, polynomial and rational, of degrees 0 to 6, each
/// tessellated alone and all together at a tolerance relative to its size:
/// the distance from triangle centroids and edge midpoints to the surface
/// never exceeds it.
#[test]
fn adaptive_meshes_hold_the_tolerance_on_random_patches() {
    let mut rng = StdRng::seed_from_u64(61);
    let mut worst = 0.0f64;
    let mut checked = 0;
    for case in 0..300 {
        let patch = random_patch(&mut rng, case % 2 == 1);
        // Tolerances that ask for about 2 to 60 segments per direction
        // (the bound scales as 1 / N^2), and some that a flat patch meets.
        let m = CurvatureBounds::of(&patch);
        let segments = f64::from(rng.random_range(2u32..60));
        let tolerance = ((m.uu + 2.0 * m.uv + m.vv) / (8.0 * segments * segments)).max(1e-3);
        let rates = adaptive_rates(std::slice::from_ref(&patch), tolerance).unwrap();
        let mesh = tessellate_adaptive(std::slice::from_ref(&patch), &rates, u64::MAX).unwrap();
        let (error, points) = mesh_error(std::slice::from_ref(&patch), &mesh);
        assert!(
            error <= tolerance * (1.0 + 1e-9),
            "case {case} {:?} rational {}: error {error:e} over tolerance {tolerance:e} with {rates:?}",
            patch.degrees(),
            patch.is_rational()
        );
        worst = worst.max(error / tolerance);
        checked += points;
    }
    eprintln!("worst error / tolerance {worst:.3} over {checked} points");
    // A bound that is never approached would waste triangles.
    assert!(worst > 0.2, "worst ratio {worst}");
}

/// The twist term matters: `z = 4 u v` has no curvature along either
/// direction, so per-direction counts would leave it as two triangles,
/// a quarter of its height away at the centre.
#[test]
fn the_twist_term_refines_saddles() {
    let saddle = BezierPatch::new(
        1,
        1,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 4.0],
        ],
    )
    .unwrap();
    let m = CurvatureBounds::of(&saddle);
    assert_eq!((m.uu, m.uv, m.vv), (0.0, 4.0, 0.0));
    for tolerance in [0.5, 0.05, 0.005] {
        let rates = adaptive_rates(std::slice::from_ref(&saddle), tolerance).unwrap();
        let mesh = tessellate_adaptive(std::slice::from_ref(&saddle), &rates, u64::MAX).unwrap();
        let (error, _) = mesh_error(std::slice::from_ref(&saddle), &mesh);
        assert!(error <= tolerance, "{error} > {tolerance}");
        // Without the twist term a 2 x 2 grid would do everywhere; its
        // error is h^2 = 0.25 at the middle of each cell's diagonal.
        let coarse =
            tessellate_uniform(std::slice::from_ref(&saddle), Grid::square(2), u64::MAX).unwrap();
        let (coarse_error, _) = mesh_error(std::slice::from_ref(&saddle), &coarse);
        assert!(
            coarse_error > tolerance || tolerance == 0.5,
            "{coarse_error}"
        );
    }
}

/// Every triangle lies in a `1 / K_u x 1 / K_v` box of `(u, v)` (what the
/// bound needs), the triangles' uv areas sum to 1 per patch and none is
/// inverted, whatever the edge counts.
#[test]
fn transition_strips_tile_the_square_in_cell_sized_boxes() {
    let mut rng = StdRng::seed_from_u64(62);
    for case in 0..400 {
        let patch = random_patch(&mut rng, false);
        let inner = Grid {
            u: rng.random_range(2..40),
            v: rng.random_range(2..40),
        };
        // Edges at least as fine as the interior (the adaptive rule), or
        // anything (the triangulation must still tile).
        let finer = case % 2 == 0;
        let edges = std::array::from_fn(|s| {
            let k = if s % 2 == 0 { inner.u } else { inner.v };
            if finer {
                rng.random_range(k..4 * k)
            } else {
                rng.random_range(1..4 * k)
            }
        });
        let rates = PatchRates { inner, edges };
        let mesh = tessellate_adaptive(std::slice::from_ref(&patch), &[rates], u64::MAX).unwrap();
        assert_eq!(mesh.positions.len() as u64, rates.vertices());
        assert_eq!(mesh.triangle_count() as u64, rates.triangles());
        let (area, widest) = uv_area_and_boxes(&mesh, 0);
        assert!(
            (area - 1.0).abs() < 1e-12,
            "case {case} {rates:?}: uv area {area}"
        );
        if finer {
            let (du, dv) = (1.0 / f64::from(inner.u), 1.0 / f64::from(inner.v));
            assert!(
                widest[0] <= du * (1.0 + 1e-12) && widest[1] <= dv * (1.0 + 1e-12),
                "case {case} {rates:?}: a triangle spans {widest:?}"
            );
        }
    }
}

/// Equal counts everywhere give the uniform grid's vertices and as many
/// triangles.
#[test]
fn equal_counts_are_the_uniform_grid() {
    let patches = teapot();
    for n in [2, 5, 16] {
        let rates = vec![
            PatchRates {
                inner: Grid::square(n),
                edges: [n; 4],
            };
            patches.len()
        ];
        let adaptive = tessellate_adaptive(&patches, &rates, u64::MAX).unwrap();
        let uniform = tessellate_uniform(&patches, Grid::square(n), u64::MAX).unwrap();
        assert_eq!(adaptive.triangle_count(), uniform.triangle_count());
        let sorted = |m: &gputess::surface::Mesh| {
            let mut bits: Vec<[u64; 5]> = m
                .positions
                .iter()
                .zip(&m.uvs)
                .map(|(p, uv)| [p[0], p[1], p[2], uv[0], uv[1]].map(f64::to_bits))
                .collect();
            bits.sort_unstable();
            bits
        };
        assert_eq!(sorted(&adaptive), sorted(&uniform));
    }
}

/// Shared edges of the teapot get one count from both sides and
/// bit-identical vertices; the mesh holds the tolerance and uses fewer
/// triangles than the uniform grid that the same bound guarantees.
#[test]
fn the_teapot_adaptive_mesh_is_watertight_and_smaller_than_uniform() {
    let patches = teapot();
    for tolerance in [0.1, 0.01, 0.001] {
        let rates = adaptive_rates(&patches, tolerance).unwrap();
        let mesh = tessellate_adaptive(&patches, &rates, u64::MAX).unwrap();
        let edges = shared_edges(&patches);
        assert!(edges.len() >= 40, "only {} shared edges", edges.len());
        for &(a, ea, b, eb, same) in &edges {
            assert_eq!(rates[a].edges[ea], rates[b].edges[eb]);
            let va = edge_vertices(&mesh, a, ea);
            let mut vb = edge_vertices(&mesh, b, eb);
            if !same {
                vb.reverse();
            }
            assert_eq!(
                va, vb,
                "tolerance {tolerance}: patches {a} edge {ea} and {b} edge {eb}"
            );
        }
        let (error, _) = mesh_error(&patches, &mesh);
        assert!(error <= tolerance, "error {error} over {tolerance}");
        for n in &mesh.normals {
            let n = DVec3::from_array(*n);
            assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-12, "{n:?}");
        }
        let grid = uniform_grid_for_tolerance(&patches, tolerance).unwrap();
        let uniform = 2 * grid.u as usize * grid.v as usize * patches.len();
        eprintln!(
            "tolerance {tolerance}: {} triangles adaptive (error {error:.2e}), {uniform} on the {}x{} grid",
            mesh.triangle_count(),
            grid.u,
            grid.v
        );
        assert!(mesh.triangle_count() < uniform);
    }
}

#[test]
fn bad_tolerances_and_counts_are_refused() {
    let patches = teapot();
    for tolerance in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = adaptive_rates(&patches, tolerance).unwrap_err();
        assert!(
            matches!(
                err,
                Error::InvalidOption {
                    option: "tolerance",
                    ..
                }
            ),
            "{err}"
        );
        assert!(uniform_grid_for_tolerance(&patches, tolerance).is_err());
    }
    // Too fine for the segment limit: the first patch that needs it.
    let err = adaptive_rates(&patches, 1e-12).unwrap_err();
    assert!(
        matches!(
            err,
            Error::InvalidPatch {
                patch: 0,
                problem: PatchError::RateTooHigh { .. }
            }
        ),
        "{err}"
    );
    // Huge coordinates whose differences overflow f64.
    let huge = BezierPatch::new(
        2,
        1,
        vec![
            [f64::MAX, 0.0, 0.0],
            [-f64::MAX, 0.0, 0.0],
            [f64::MAX, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
    )
    .unwrap();
    let err = adaptive_rates(&[patches[0].clone(), huge], 1.0).unwrap_err();
    assert!(matches!(err, Error::InvalidPatch { patch: 1, .. }), "{err}");
    // Counts the triangulation cannot use, or one per patch missing.
    let good = adaptive_rates(&patches, 0.01).unwrap();
    let err = tessellate_adaptive(&patches, &good[1..], u64::MAX).unwrap_err();
    assert!(
        matches!(
            err,
            Error::InvalidOption {
                option: "rates",
                ..
            }
        ),
        "{err}"
    );
    for bad in [
        PatchRates {
            inner: Grid { u: 1, v: 4 },
            edges: [4; 4],
        },
        PatchRates {
            inner: Grid::square(4),
            edges: [4, 0, 4, 4],
        },
        PatchRates {
            inner: Grid::square(40000),
            edges: [40000; 4],
        },
    ] {
        let mut rates = good.clone();
        rates[3] = bad;
        let err = tessellate_adaptive(&patches, &rates, u64::MAX).unwrap_err();
        assert!(matches!(err, Error::InvalidPatch { patch: 3, .. }), "{err}");
    }
    // The cap names the patch that crosses it, before allocating.
    let err = tessellate_adaptive(&patches, &good, 200_000).unwrap_err();
    assert!(
        matches!(err, Error::MeshTooLarge { patch, .. } if patch > 0),
        "{err}"
    );
}
