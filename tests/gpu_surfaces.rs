//! GPU tessellation of Bézier patches against the f64 reference.

mod common;

use common::engine;
use common::surface::{edge_vertices, mesh_error, shared_edges};
use glam::DVec3;
use gputess::gpu::accuracy::patch_bounds;
use gputess::gpu::{Engine, EngineOptions, PATCH_MAX_DEGREE, PATCH_MAX_WEIGHT_RATIO};
use gputess::surface::{
    adaptive_rates, tessellate_adaptive, tessellate_uniform, BezierPatch, CurvatureBounds, Grid,
    Mesh, PatchError, PatchRates,
};
use gputess::{io, Error};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TEAPOT: &str = include_str!("../data/teapot.bpt");

/// Random patches of mixed degree (0 to `max_degree` per direction),
/// magnitudes from 1e-3 to 1e3, half rational, some with a collapsed first
/// row (a degenerate boundary, as on the teapot's lid).
fn random_patches(seed: u64, count: usize, max_degree: usize) -> Vec<BezierPatch> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|k| {
            let (n, m) = (
                rng.random_range(1..=max_degree),
                rng.random_range(1..=max_degree),
            );
            let scale = 10f64.powf(rng.random_range(-3.0..3.0));
            let mut points: Vec<[f64; 3]> = (0..(n + 1) * (m + 1))
                .map(|_| [0; 3].map(|_| f64::from(rng.random_range(-scale..scale) as f32)))
                .collect();
            if k % 5 == 0 {
                let apex = points[0];
                points[..=n].fill(apex);
            }
            let patch = BezierPatch::new(n, m, points).unwrap();
            if rng.random_bool(0.5) {
                let weights = (0..(n + 1) * (m + 1))
                    .map(|_| f64::from(rng.random_range(0.2f32..5.0)))
                    .collect();
                patch.with_weights(weights).unwrap()
            } else {
                patch
            }
        })
        .collect()
}

/// Worst error/bound ratios of positions and (well-conditioned) normals;
/// every vertex must be within its bound, every normal a finite unit vector.
fn check_mesh(patches: &[BezierPatch], gpu: &Mesh<f32>, cpu: &Mesh) -> (f64, f64) {
    assert_eq!(gpu.indices, cpu.indices);
    assert_eq!(gpu.patches, cpu.patches);
    let mut worst = (0.0f64, 0.0f64);
    for (k, range) in gpu.patches.iter().enumerate() {
        let patch = &patches[k];
        for i in range.first_vertex as usize..(range.first_vertex + range.vertex_count) as usize {
            let [u, v] = gpu.uvs[i].map(f64::from);
            assert!((u - cpu.uvs[i][0]).abs() < 1e-6 && (v - cpu.uvs[i][1]).abs() < 1e-6);
            let (bound, normal_bound) = patch_bounds(patch, u, v);
            let exact = patch.eval(u, v).to_array();
            for c in 0..3 {
                let err = (f64::from(gpu.positions[i][c]) - exact[c]).abs();
                assert!(
                    err <= bound[c],
                    "patch {k} {:?} vertex {i} at ({u}, {v}) axis {c}: {} vs {} (error {err:e} > {:e})",
                    patch.degrees(),
                    gpu.positions[i][c],
                    exact[c],
                    bound[c]
                );
                worst.0 = worst.0.max(err / bound[c]);
            }
            let normal = DVec3::from_array(gpu.normals[i].map(f64::from));
            assert!(
                normal.is_finite() && (normal.length() - 1.0).abs() < 1e-5,
                "{normal:?}"
            );
            let expected = patch.normal(u, v);
            match normal_bound {
                Some(bound) => {
                    let err = (normal - expected).length();
                    assert!(err <= bound, "patch {k} normal at ({u}, {v}): {normal:?} vs {expected:?} ({err:e} > {bound:e})");
                    worst.1 = worst.1.max(err / bound);
                }
                // Ill-conditioned or degenerate: the fallback agrees with
                // the reference's in direction.
                None => assert!(
                    normal.dot(expected) > 0.9,
                    "patch {k} fallback normal at ({u}, {v}): {normal:?} vs {expected:?}"
                ),
            }
        }
    }
    worst
}

#[test]
fn random_patches_match_the_reference_within_f32_bounds() {
    let Some(engine) = engine() else { return };
    let patches = random_patches(0x9a7c, 300, 8);
    for grid in [Grid::square(6), Grid { u: 3, v: 11 }] {
        let gpu = engine
            .tessellate(&patches, grid, u64::MAX)
            .expect("GPU tessellation");
        let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
        let (positions, normals) = check_mesh(&patches, &gpu, &cpu);
        eprintln!(
            "{} patches, {} vertices on {}: worst error/bound positions {positions:.3}, normals {normals:.3}",
            patches.len(),
            gpu.positions.len(),
            engine.describe()
        );
    }
    // Degree 16 in both directions, the kernels' limit.
    let top = random_patches(5, 6, PATCH_MAX_DEGREE);
    let gpu = engine.tessellate(&top, Grid::square(5), u64::MAX).unwrap();
    check_mesh(
        &top,
        &gpu,
        &tessellate_uniform(&top, Grid::square(5), u64::MAX).unwrap(),
    );
}

#[test]
fn the_teapot_on_the_gpu_is_watertight_and_matches_the_reference() {
    let Some(engine) = engine() else { return };
    let patches = io::parse_bpt(TEAPOT).unwrap();
    let grid = Grid { u: 9, v: 7 };
    let gpu = engine.tessellate(&patches, grid, u64::MAX).unwrap();
    let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    check_mesh(&patches, &gpu, &cpu);
    // Shared edges: the GPU's vertices agree bit for bit, as the CPU's do.
    assert_watertight(&patches, &gpu);
}

/// Every edge shared by two patches has bit-identical vertices in both.
fn assert_watertight(patches: &[BezierPatch], mesh: &Mesh<f32>) {
    let shared = shared_edges(patches);
    assert!(shared.len() >= 40, "{} shared edges", shared.len());
    for (a, ea, b, eb, same) in shared {
        let mut other = edge_vertices(mesh, b, eb);
        if !same {
            other.reverse();
        }
        assert_eq!(
            edge_vertices(mesh, a, ea),
            other,
            "patches {a} edge {ea} and {b} edge {eb}"
        );
    }
}

/// Adaptive counts from tolerances and arbitrary counts (edges finer or
/// coarser than the interior): the GPU's indices equal the reference's and
/// its vertices are within the f32 bounds.
#[test]
fn adaptive_tessellation_matches_the_reference() {
    let Some(engine) = engine() else { return };
    let patches = random_patches(0xada, 200, 8);
    let mut rng = StdRng::seed_from_u64(0xada);
    let from_tolerance: Vec<PatchRates> = patches
        .iter()
        .map(|p| {
            // About 2 to 30 segments per direction.
            let m = CurvatureBounds::of(p);
            let segments = f64::from(rng.random_range(2u32..30));
            let tolerance = ((m.uu + 2.0 * m.uv + m.vv) / (8.0 * segments * segments)).max(1e-9);
            adaptive_rates(std::slice::from_ref(p), tolerance).unwrap()[0]
        })
        .collect();
    let arbitrary: Vec<PatchRates> = (0..patches.len())
        .map(|_| {
            let inner = Grid {
                u: rng.random_range(2..25),
                v: rng.random_range(2..25),
            };
            PatchRates {
                inner,
                edges: [0; 4].map(|_| rng.random_range(1..60)),
            }
        })
        .collect();
    for rates in [from_tolerance, arbitrary] {
        let gpu = engine
            .tessellate_adaptive(&patches, &rates, u64::MAX)
            .unwrap();
        let cpu = tessellate_adaptive(&patches, &rates, u64::MAX).unwrap();
        let (positions, normals) = check_mesh(&patches, &gpu, &cpu);
        eprintln!(
            "adaptive: {} vertices, {} triangles: worst error/bound positions {positions:.3}, normals {normals:.3}",
            gpu.positions.len(),
            gpu.triangle_count()
        );
    }
}

/// Rational patches whose weights span up to the GPU's limit keep their
/// normals: collapsed rows are known from the host's flags, so a partial
/// that is merely short (near a light corner) is not taken for a vanished
/// one.
#[test]
fn rational_patches_with_wide_weights_keep_their_normals() {
    let Some(engine) = engine() else { return };
    let mut rng = StdRng::seed_from_u64(0x3e1);
    let mut patches = Vec::new();
    // Up to the limit: the random nets' weights reach 0.5, so 2^19 is a
    // ratio of 2^20.
    for big in [1e2, 1e3, 1e4, 1e5, 2f64.powi(19)] {
        let square = BezierPatch::new(
            1,
            1,
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.0],
            ],
        )
        .unwrap();
        patches.push(
            square
                .with_weights(vec![1.0, big, big.sqrt(), 1.0])
                .unwrap(),
        );
        // A random bicubic with one heavy corner.
        let points = (0..16)
            .map(|_| [0; 3].map(|_| f64::from(rng.random_range(-1.0f32..1.0))))
            .collect();
        let mut weights: Vec<f64> = (0..16).map(|_| rng.random_range(0.5..2.0)).collect();
        weights[rng.random_range(0..16)] = big;
        patches.push(
            BezierPatch::new(3, 3, points)
                .unwrap()
                .with_weights(weights)
                .unwrap(),
        );
    }
    let grid = Grid::square(8);
    let gpu = engine.tessellate(&patches, grid, u64::MAX).unwrap();
    let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    let (positions, normals) = check_mesh(&patches, &gpu, &cpu);
    eprintln!("wide weights: worst error/bound positions {positions:.3}, normals {normals:.3}");
    // Past it, refused by index.
    let square = patches[0].clone();
    let over = square
        .with_weights(vec![1.0, 2f64.powi(21), 1.0, 1.0])
        .unwrap();
    assert!(matches!(
        engine.tessellate(&[patches[1].clone(), over], grid, u64::MAX),
        Err(Error::InvalidPatch {
            patch: 1,
            problem: PatchError::WeightRatioTooLarge { .. }
        })
    ));
}

/// The teapot at three tolerances on the GPU: watertight, the reference's
/// triangles, and within the tolerance with the f32 error of its vertices
/// counted in (`Engine::adaptive_rates`).
#[test]
fn the_adaptive_teapot_on_the_gpu_is_watertight_and_holds_the_tolerance() {
    let Some(engine) = engine() else { return };
    let patches = io::parse_bpt(TEAPOT).unwrap();
    for tolerance in [0.05, 0.005, 0.0005] {
        let rates = engine.adaptive_rates(&patches, tolerance).unwrap();
        let gpu = engine
            .tessellate_adaptive(&patches, &rates, u64::MAX)
            .unwrap();
        let cpu = tessellate_adaptive(&patches, &rates, u64::MAX).unwrap();
        check_mesh(&patches, &gpu, &cpu);
        assert_watertight(&patches, &gpu);
        let (error, _) = mesh_error(&patches, &gpu);
        assert!(error <= tolerance, "tolerance {tolerance}: error {error}");
    }
}

/// An engine on `shared`'s device whose chunks hold at most `bytes` per array.
fn with_chunks_of(shared: &Engine, bytes: u64) -> Engine {
    Engine::from_device(
        shared.adapter_info().clone(),
        shared.device().clone(),
        shared.queue().clone(),
        &EngineOptions::new().with_max_chunk_bytes(Some(bytes)),
    )
    .unwrap()
}

#[test]
fn meshes_stay_on_the_device_as_vertex_and_index_buffers_in_chunks() {
    let Some(shared) = engine() else { return };
    let patches = io::parse_bpt(TEAPOT).unwrap();
    let grid = Grid::square(10);
    let whole = shared.tessellate(&patches, grid, u64::MAX).unwrap();
    // 121 vertices of 32 bytes per patch: 8 KiB chunks hold two patches.
    let small = with_chunks_of(shared, 8192);
    let resident = small
        .tessellate_on_device(&patches, grid, u64::MAX)
        .unwrap();
    assert_eq!(resident.chunks().len(), 16);
    for chunk in resident.chunks() {
        assert!(chunk
            .vertices
            .usage()
            .contains(wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE));
        assert!(chunk
            .indices
            .usage()
            .contains(wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE));
    }
    assert_eq!(resident.read_back().unwrap(), whole);
    // One patch over a binding is refused by name.
    match small.tessellate(&patches, Grid::square(40), u64::MAX) {
        Err(Error::InvalidPatch {
            patch: 0,
            problem:
                PatchError::TooLargeForDevice {
                    what: "vertices", ..
                },
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn patches_past_the_gpu_limits_are_refused_by_index() {
    let Some(engine) = engine() else { return };
    let mut patches = io::parse_bpt(TEAPOT).unwrap();
    patches.push(BezierPatch::new(17, 1, vec![[0.0; 3]; 36]).unwrap());
    match engine.tessellate(&patches, Grid::square(2), u64::MAX) {
        Err(Error::InvalidPatch {
            patch: 32,
            problem:
                PatchError::DegreeTooHigh {
                    degree: 17,
                    max: 16,
                },
        }) => {}
        other => panic!("{other:?}"),
    }
    let huge = BezierPatch::new(1, 0, vec![[0.0; 3], [1e39, 0.0, 0.0]]).unwrap();
    assert!(matches!(
        engine.tessellate(&[huge], Grid::square(2), u64::MAX),
        Err(Error::InvalidPatch {
            problem: PatchError::OutOfGpuRange {
                row: 0,
                column: 1,
                ..
            },
            ..
        })
    ));
    // All coordinates below f32's normal range: zeros on the GPU.
    let tiny = BezierPatch::new(1, 0, vec![[0.0; 3], [1e-300, 1e-300, 0.0]]).unwrap();
    assert!(matches!(
        engine.tessellate(&[patches[0].clone(), tiny], Grid::square(2), u64::MAX),
        Err(Error::InvalidPatch {
            patch: 1,
            problem: PatchError::BelowGpuRange { .. }
        })
    ));
    // A tolerance finer than f32 resolves at the patch's coordinates.
    let far = BezierPatch::new(
        1,
        1,
        vec![
            [5e5, 4.5e6, 0.0],
            [5e5 + 100.0, 4.5e6, 0.0],
            [5e5, 4.5e6 + 100.0, 0.0],
            [5e5 + 100.0, 4.5e6 + 100.0, 10.0],
        ],
    )
    .unwrap();
    let err = engine
        .adaptive_rates(&[patches[0].clone(), far], 0.1)
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::InvalidPatch {
                patch: 1,
                problem: PatchError::ToleranceBelowGpuPrecision { .. }
            }
        ),
        "{err}"
    );
    assert!(matches!(
        engine.tessellate(&patches[..1], Grid { u: 4, v: 0 }, u64::MAX),
        Err(Error::InvalidPatch {
            problem: PatchError::InvalidGrid { .. },
            ..
        })
    ));
    assert!(matches!(
        engine.tessellate(&patches, Grid::square(64), 1 << 20),
        Err(Error::MeshTooLarge { patch: 4, .. })
    ));
}

/// A strip 5e-5 wide is thin, not degenerate: its normals are the
/// surface's, as on the CPU; and chunks respect the nets' size too.
#[test]
fn thin_patches_and_large_nets_are_handled() {
    let Some(shared) = engine() else { return };
    let width = 5e-5;
    let mut points = Vec::new();
    for j in 0..4 {
        for i in 0..4 {
            let (x, y) = (f64::from(i) / 3.0, width * f64::from(j) / 3.0);
            points.push([x, y, 0.5 * x + 0.1 * y * y]);
        }
    }
    let strip = [BezierPatch::new(3, 3, points).unwrap()];
    let gpu = shared
        .tessellate(&strip, Grid::square(4), u64::MAX)
        .unwrap();
    for (i, n) in gpu.normals.iter().enumerate() {
        let [u, v] = gpu.uvs[i].map(f64::from);
        let expected = strip[0].normal(u, v);
        let got = DVec3::from_array(n.map(f64::from));
        assert!(
            (got - expected).length() < 1e-3,
            "strip normal at ({u},{v}): {got:?} vs {expected:?}"
        );
    }
    // Nets of degree 16 take 9,248 bytes each (as given and centred): 16
    // KiB chunks hold one, 8 KiB chunks none.
    let mut rng = StdRng::seed_from_u64(77);
    let patches: Vec<BezierPatch> = (0..5)
        .map(|_| {
            let points = (0..17 * 17)
                .map(|_| [0; 3].map(|_| f64::from(rng.random_range(-1.0f32..1.0))))
                .collect();
            BezierPatch::new(PATCH_MAX_DEGREE, PATCH_MAX_DEGREE, points).unwrap()
        })
        .collect();
    let too_small = with_chunks_of(shared, 8192);
    assert!(matches!(
        too_small.tessellate(&patches, Grid::square(1), u64::MAX),
        Err(Error::InvalidPatch {
            patch: 0,
            problem: PatchError::TooLargeForDevice {
                what: "control net",
                bytes: 9248,
                limit: 8192
            }
        })
    ));
    let small = with_chunks_of(shared, 16384);
    let chunked = small
        .tessellate_on_device(&patches, Grid::square(1), u64::MAX)
        .unwrap();
    assert!(
        chunked.chunks().len() >= 5,
        "{} chunks",
        chunked.chunks().len()
    );
    assert_eq!(
        chunked.read_back().unwrap(),
        shared
            .tessellate(&patches, Grid::square(1), u64::MAX)
            .unwrap()
    );
    // Collapsed edges are their point exactly on the GPU too.
    let teapot = io::parse_bpt(TEAPOT).unwrap();
    let grid = Grid::square(7);
    let mesh = shared.tessellate(&teapot, grid, u64::MAX).unwrap();
    let row = grid.u as usize + 1;
    for (k, patch) in teapot.iter().enumerate() {
        let (n, m) = patch.degrees();
        let first = mesh.patches[k].first_vertex as usize;
        let rows = [
            (
                0usize,
                (0..=n).map(|i| patch.point(i, 0)).collect::<Vec<_>>(),
            ),
            (7, (0..=n).map(|i| patch.point(i, m)).collect()),
        ];
        for (l, points) in rows {
            if points.windows(2).all(|w| w[0] == w[1]) {
                for i in 0..row {
                    let p = mesh.positions[first + l * row + i].map(f64::from);
                    assert_eq!(
                        p,
                        points[0].map(|x| f64::from(x as f32)),
                        "patch {k} row {l}"
                    );
                }
            }
        }
    }
}

/// The patch `S(u, v) = (u, v, Z u v)` of `surfaces::stretched_patches_keep_their_normals`,
/// on the GPU, up to `Z = 1e30`: each axis is judged on its own scale, so
/// the short axes keep giving the normal `(-Z v, -Z u, 1) / |...|`.
///
/// The bound: the partials are exactly `(1, 0, Z v)` and `(0, 1, Z u)`,
/// each component computed to within `e = 2 gamma_{10} M` of its axis'
/// largest coordinate `M` (1, 1, `Z`; the rows' `n (b_1 - b_0)` and the
/// column's convex combination, as in `patch_bounds`) and `gamma_2` of
/// itself (the division by the weight). The cross product then moves by
/// at most `E = |a| x e + e x |b| + e x e + 2u |a| x |b|` (with `x` the
/// cross product of magnitudes, every sign made `+`), and the unit normal
/// by `2 |E| / |a x b| + 8u`. At the corner `(0, 0)` past `Z ~ 1e6` the
/// bound exceeds 2: there the normal is only asserted to be a unit vector.
#[test]
fn stretched_patches_keep_their_normals() {
    let Some(shared) = engine() else { return };
    let magnitudes = |p: DVec3, q: DVec3| {
        let (p, q) = (p.abs(), q.abs());
        DVec3::new(
            p.y * q.z + p.z * q.y,
            p.z * q.x + p.x * q.z,
            p.x * q.y + p.y * q.x,
        )
    };
    let u_r = gputess::gpu::accuracy::UNIT_ROUNDOFF;
    let g = gputess::gpu::accuracy::gamma(10);
    for turn in 0..3 {
        let axes = |p: [f64; 3]| {
            let mut q = p;
            q.rotate_right(turn);
            DVec3::from_array(q)
        };
        for stretch in [1.0, 1e3, 1e6, 1e10, 1e20, 1e30] {
            let corners = [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, stretch],
            ];
            let patch =
                [BezierPatch::new(1, 1, corners.map(|p| axes(p).to_array()).to_vec()).unwrap()];
            let mesh = shared
                .tessellate(&patch, Grid::square(4), u64::MAX)
                .unwrap();
            let mut asserted = 0;
            for (i, n) in mesh.normals.iter().enumerate() {
                let [u, v] = mesh.uvs[i].map(f64::from);
                let got = DVec3::from_array(n.map(f64::from));
                assert!((got.length() - 1.0).abs() < 1e-5, "{got:?}");
                let (du, dv) = (axes([1.0, 0.0, stretch * v]), axes([0.0, 1.0, stretch * u]));
                let e = |d: DVec3| 2.0 * g * axes([1.0, 1.0, stretch]) + gamma_2(u_r) * d.abs();
                let (e_u, e_v) = (e(du), e(dv));
                let error = magnitudes(du, e_v)
                    + magnitudes(e_u, dv)
                    + magnitudes(e_u, e_v)
                    + 2.0 * u_r * magnitudes(du, dv);
                let cross = du.cross(dv);
                let bound = 2.0 * error.length() / cross.length() + 8.0 * u_r;
                if bound >= 2.0 {
                    continue;
                }
                asserted += 1;
                let expected = cross.normalize();
                assert!(
                    (got - expected).length() <= bound,
                    "axes turned {turn}, stretch {stretch:e} at ({u}, {v}): {got:?} vs {expected:?} (bound {bound:e})"
                );
            }
            assert!(asserted >= 24, "{asserted} of 25 normals asserted");
        }
    }
}

fn gamma_2(u_r: f64) -> f64 {
    2.0 * u_r / (1.0 - 2.0 * u_r)
}

/// A unit square standing upright at `2^20` from the origin, where f32's
/// spacing is 1/8: centred on itself, the kernel's partials are exact and
/// every normal is the plane's `(-1, -1, 0) / sqrt(2)`.
#[test]
fn small_patches_far_from_the_origin_keep_their_normals() {
    let Some(shared) = engine() else { return };
    let far = 1_048_576.0;
    let wall = [BezierPatch::new(
        1,
        1,
        vec![
            [far, far, far],
            [far + 1.0, far - 1.0, far],
            [far, far, far + 1.0],
            [far + 1.0, far - 1.0, far + 1.0],
        ],
    )
    .unwrap()];
    let expected = DVec3::new(-1.0, -1.0, 0.0).normalize();
    let cpu = tessellate_uniform(&wall, Grid::square(1), u64::MAX).unwrap();
    let gpu = shared.tessellate(&wall, Grid::square(1), u64::MAX).unwrap();
    for n in &cpu.normals {
        assert!(
            (DVec3::from_array(*n) - expected).length() < 1e-15,
            "CPU {n:?}"
        );
    }
    for n in &gpu.normals {
        let n = DVec3::from_array(n.map(f64::from));
        assert!((n - expected).length() < 1e-6, "GPU {n:?}");
    }
}

/// Random patches (those of `random_patches`) moved 10 to 1e12 of their
/// sizes from the origin. The kernel centres each on its own bounding box
/// (an origin of two f32) before the partials are formed, so every normal
/// holds the bound of a patch at the origin (`patch_bounds`, derived for
/// the centred net); from f32 coordinates as given the normals were 1.7
/// degrees off at 1e4 sizes and 22 at 1e5, and with an origin of one f32
/// they drifted from 1e9 sizes on.
#[test]
fn patches_far_from_the_origin_keep_their_normals() {
    let Some(engine) = engine() else { return };
    let mut rng = StdRng::seed_from_u64(0xfa2);
    let patches: Vec<BezierPatch> = random_patches(0xfa1, 288, 5)
        .into_iter()
        .enumerate()
        .map(|(k, patch)| {
            let (low, high) = patch.points().iter().fold(
                (DVec3::INFINITY, DVec3::NEG_INFINITY),
                |(low, high), p| {
                    let p = DVec3::from_array(*p);
                    (low.min(p), high.max(p))
                },
            );
            let size = (high - low).length();
            let distance = size * 10f64.powi(1 + (k % 12) as i32);
            let direction = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let shift = (distance * direction).to_array();
            let (n, m) = patch.degrees();
            let points = patch
                .points()
                .iter()
                .map(|p| std::array::from_fn(|c| p[c] + shift[c]))
                .collect();
            let moved = BezierPatch::new(n, m, points).unwrap();
            match patch.weights() {
                Some(w) => moved.with_weights(w.to_vec()).unwrap(),
                None => moved,
            }
        })
        .collect();
    let grid = Grid::square(8);
    let gpu = engine.tessellate(&patches, grid, u64::MAX).unwrap();
    let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    let (positions, normals) = check_mesh(&patches, &gpu, &cpu);
    eprintln!(
        "far from the origin: worst error/bound positions {positions:.3}, normals {normals:.3}"
    );
}

/// A rational patch that is one point, at coordinates that two f32 do
/// not hold: centred on that point, its net is zero (not the rounding of
/// the centre, whose partials gave random normals), so its vertices are
/// the point within their bound and its normals the CPU's `+z`.
#[test]
fn patches_that_are_one_point_get_the_fallback_normal() {
    let Some(engine) = engine() else { return };
    let mut rng = StdRng::seed_from_u64(0x90e);
    let patches: Vec<BezierPatch> = (0..12)
        .map(|k| {
            let (n, m) = (1 + k % 3, 1 + k % 4);
            let point = [0.1, 1e7 + 0.3, -3.7e-5].map(|x| x * rng.random_range(0.5..2.0));
            let weights = (0..(n + 1) * (m + 1))
                .map(|_| rng.random_range(0.2..5.0))
                .collect();
            BezierPatch::new(n, m, vec![point; (n + 1) * (m + 1)])
                .unwrap()
                .with_weights(weights)
                .unwrap()
        })
        .collect();
    let grid = Grid::square(4);
    let gpu = engine.tessellate(&patches, grid, u64::MAX).unwrap();
    let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    check_mesh(&patches, &gpu, &cpu);
    for (g, c) in gpu.normals.iter().zip(&cpu.normals) {
        assert_eq!(g.map(f64::from), *c, "GPU {g:?}, CPU {c:?}");
    }
}

/// Next to a heavy corner the partials are short and the quotient rule
/// `(H_u - S H_u^w) / w` cancels about `log2(ratio)` bits: normals came
/// out up to 151 degrees off. The kernels take the partials from the
/// projected de Casteljau pair instead, `n w_lo w_hi (Q_hi - Q_lo) / w^2`.
/// A bicubic with each corner in turn at the weight limit, degree-1x4
/// patches with weights spread up to `2^17`, and 5x6 nets with one heavy
/// interior point: every normal within its bound
/// where `patch_bounds` gives one, and within `acos(0.9)` of the CPU's
/// elsewhere (see `check_mesh`).
#[test]
fn heavy_corners_keep_their_normals() {
    let Some(engine) = engine() else { return };
    let mut patches = Vec::new();
    let heights = [
        0.0, 0.4, 0.8, 0.2, 0.6, 0.0, 0.4, 0.8, 0.2, 0.6, 0.0, 0.4, 0.8, 0.2, 0.6, 0.0,
    ];
    let points: Vec<[f64; 3]> = (0..16)
        .map(|k| [(k % 4) as f64, (k / 4) as f64, heights[k]])
        .collect();
    for corner in [0, 3, 12, 15] {
        let mut weights = vec![1.0; 16];
        weights[corner] = PATCH_MAX_WEIGHT_RATIO;
        patches.push(
            BezierPatch::new(3, 3, points.clone())
                .unwrap()
                .with_weights(weights)
                .unwrap(),
        );
    }
    let mut rng = StdRng::seed_from_u64(0x4ea7);
    for _ in 0..40 {
        let points = (0..10)
            .map(|k| {
                let (i, j) = ((k % 2) as f64, (k / 2) as f64);
                [
                    i + rng.random_range(-0.1..0.1),
                    0.25 * j + rng.random_range(-0.1..0.1),
                    rng.random_range(-3.0..3.0),
                ]
            })
            .collect();
        let weights = (0..10)
            .map(|_| 2f64.powf(rng.random_range(0.0..17.0)))
            .collect();
        patches.push(
            BezierPatch::new(1, 4, points)
                .unwrap()
                .with_weights(weights)
                .unwrap(),
        );
    }
    // One heavy interior point of a 5x6 net: around it the partials are
    // short inside the patch, where no collapsed-edge limit applies.
    for _ in 0..20 {
        let points = (0..42)
            .map(|k| {
                let (i, j) = ((k % 6) as f64, (k / 6) as f64);
                [
                    i + rng.random_range(-0.3..0.3),
                    j + rng.random_range(-0.3..0.3),
                    rng.random_range(-2.0..2.0),
                ]
            })
            .collect();
        let mut weights = vec![1.0; 42];
        weights[6 * rng.random_range(1..6) + rng.random_range(1..5)] = PATCH_MAX_WEIGHT_RATIO;
        patches.push(
            BezierPatch::new(5, 6, points)
                .unwrap()
                .with_weights(weights)
                .unwrap(),
        );
    }
    let grid = Grid::square(16);
    let gpu = engine.tessellate(&patches, grid, u64::MAX).unwrap();
    let cpu = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    let (positions, normals) = check_mesh(&patches, &gpu, &cpu);
    eprintln!("heavy corners: worst error/bound positions {positions:.3}, normals {normals:.3}");
}
