//! Bézier patches (the f64 reference), their uniform tessellation, the BPT
//! reader and OBJ output.

mod common;

use common::surface::{edge_points, edge_vertices, random_patch, shared_edges};
use glam::DVec3;
use gputess::surface::{tessellate_uniform, BezierPatch, Grid, PatchError};
use gputess::{io, Error};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TEAPOT: &str = include_str!("../data/teapot.bpt");
const W: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// A surface of revolution about z: the profile `(r_j, z_j)` with weights
/// `w_j`, swept through a quarter turn (the rational quarter circle
/// `(1, 0), (1, 1), (0, 1)` with weights `1, 1/sqrt(2), 1`).
fn revolve(profile: &[(f64, f64, f64)]) -> BezierPatch {
    let arc = [(1.0, 0.0, 1.0), (1.0, 1.0, W), (0.0, 1.0, 1.0)];
    let mut points = Vec::new();
    let mut weights = Vec::new();
    for &(r, z, w_profile) in profile {
        for &(cx, cy, w_arc) in &arc {
            points.push([r * cx, r * cy, z]);
            weights.push(w_profile * w_arc);
        }
    }
    BezierPatch::new(2, profile.len() - 1, points)
        .unwrap()
        .with_weights(weights)
        .unwrap()
}

fn grid_points() -> Vec<(f64, f64)> {
    let ts = [0.0, 0.1, 0.25, 0.5, 0.7, 0.9, 1.0];
    ts.iter()
        .flat_map(|&u| ts.iter().map(move |&v| (u, v)))
        .collect()
}

#[test]
fn corners_interpolate_and_constant_nets_stay_constant() {
    let mut rng = StdRng::seed_from_u64(1);
    for rational in [false, true] {
        for _ in 0..50 {
            let p = random_patch(&mut rng, rational);
            let (n, m) = p.degrees();
            for (u, v, i, j) in [
                (0.0, 0.0, 0, 0),
                (1.0, 0.0, n, 0),
                (0.0, 1.0, 0, m),
                (1.0, 1.0, n, m),
            ] {
                let s = p.eval(u, v).to_array();
                let c = p.point(i, j);
                for k in 0..3 {
                    assert!(
                        (s[k] - c[k]).abs() <= 1e-12 * (1.0 + c[k].abs()),
                        "corner ({u},{v})"
                    );
                }
            }
        }
    }
    // Partition of unity: a net of one repeated point is that point.
    let constant = BezierPatch::new(3, 2, vec![[1.5, -2.0, 0.25]; 12]).unwrap();
    for (u, v) in grid_points() {
        let s = constant.eval(u, v);
        assert!((s - DVec3::new(1.5, -2.0, 0.25)).length() < 1e-14);
    }
}

#[test]
fn partial_derivatives_match_finite_differences() {
    let mut rng = StdRng::seed_from_u64(2);
    let h = 1e-6;
    for rational in [false, true] {
        for _ in 0..40 {
            let p = random_patch(&mut rng, rational);
            let (u, v) = (rng.random_range(0.1..0.9), rng.random_range(0.1..0.9));
            let jet = p.jet(u, v);
            let du = (p.eval(u + h, v) - p.eval(u - h, v)) / (2.0 * h);
            let dv = (p.eval(u, v + h) - p.eval(u, v - h)) / (2.0 * h);
            let duv = (p.jet(u, v + h).du - p.jet(u, v - h).du) / (2.0 * h);
            let scale = 1.0 + jet.du.length() + jet.dv.length() + jet.duv.length();
            assert!(
                (jet.du - du).length() < 1e-5 * scale,
                "S_u {:?} vs {du:?}",
                jet.du
            );
            assert!(
                (jet.dv - dv).length() < 1e-5 * scale,
                "S_v {:?} vs {dv:?}",
                jet.dv
            );
            assert!(
                (jet.duv - duv).length() < 1e-4 * scale,
                "S_uv {:?} vs {duv:?}",
                jet.duv
            );
            let n = p.normal(u, v);
            let cross = jet.du.cross(jet.dv);
            if cross.length() > 1e-6 {
                assert!((n - cross.normalize()).length() < 1e-12);
            }
        }
    }
}

#[test]
fn split_elevate_and_transpose_keep_the_surface() {
    let mut rng = StdRng::seed_from_u64(3);
    for rational in [false, true] {
        for _ in 0..30 {
            let p = random_patch(&mut rng, rational);
            let t = rng.random_range(0.1..0.9);
            let (left, right) = p.split_u(t);
            let (low, high) = p.split_v(t);
            let raised_u = p.elevate_u().unwrap();
            let raised_v = p.elevate_v().unwrap();
            let transposed = p.transpose();
            assert_eq!(raised_u.degrees(), (p.degrees().0 + 1, p.degrees().1));
            for (u, v) in grid_points() {
                let s = p.eval(u, v);
                let tol = 1e-11 * (1.0 + s.length());
                assert!((left.eval(u, v) - p.eval(u * t, v)).length() < tol);
                assert!((right.eval(u, v) - p.eval(t + u * (1.0 - t), v)).length() < tol);
                assert!((low.eval(u, v) - p.eval(u, v * t)).length() < tol);
                assert!((high.eval(u, v) - p.eval(u, t + v * (1.0 - t))).length() < tol);
                assert!((raised_u.eval(u, v) - s).length() < tol);
                assert!((raised_v.eval(u, v) - s).length() < tol);
                assert!((transposed.eval(v, u) - s).length() < tol);
            }
        }
    }
}

/// Exact rational surfaces: every point is on the quadric to 1e-14, and
/// the normal is the quadric's, at the degenerate pole too.
#[test]
fn rational_patches_are_exact_spheres_cylinders_and_tori() {
    let octant = revolve(&[(1.0, 0.0, 1.0), (1.0, 1.0, W), (0.0, 1.0, 1.0)]);
    let cylinder = revolve(&[(1.0, 0.0, 1.0), (1.0, 2.0, 1.0)]);
    let (big, small) = (3.0, 1.0);
    let torus = revolve(&[
        (big + small, 0.0, 1.0),
        (big + small, small, W),
        (big, small, 1.0),
    ]);
    for (u, v) in grid_points() {
        let s = octant.eval(u, v);
        assert!(
            (s.length() - 1.0).abs() < 1e-14,
            "sphere at ({u},{v}): {}",
            s.length()
        );
        let n = octant.normal(u, v);
        assert!(
            (n - s).length() < 1e-6,
            "sphere normal at ({u},{v}): {n:?} vs {s:?}"
        );
        let c = cylinder.eval(u, v);
        assert!((c.truncate().length() - 1.0).abs() < 1e-14 && (0.0..=2.0).contains(&c.z));
        let cn = cylinder.normal(u, v);
        assert!(
            (cn - DVec3::new(c.x, c.y, 0.0)).length() < 1e-12,
            "cylinder normal {cn:?}"
        );
        let t = torus.eval(u, v);
        let ring = (t.truncate().length() - big).powi(2) + t.z * t.z;
        assert!(
            (ring - small * small).abs() < 1e-13,
            "torus at ({u},{v}): {ring}"
        );
        let centre = t.truncate().normalize_or_zero().extend(0.0) * big;
        let tn = torus.normal(u, v);
        assert!(
            (tn - (t - centre) / small).length() < 1e-9,
            "torus normal {tn:?}"
        );
    }
    // The pole row collapses: S_u = 0 there, yet the normal is +z.
    let pole = octant.jet(0.3, 1.0);
    assert!(pole.du.length() < 1e-14);
    assert!((octant.normal(0.3, 1.0) - DVec3::Z).length() < 1e-9);
}

fn teapot() -> Vec<BezierPatch> {
    io::parse_bpt(TEAPOT).expect("the teapot parses")
}

#[test]
fn the_teapot_has_32_patches_from_z_0_to_3_15() {
    let patches = teapot();
    assert_eq!(patches.len(), 32);
    assert!(patches.iter().all(|p| p.degrees() == (3, 3)));
    let mesh = tessellate_uniform(&patches, Grid::square(12), u64::MAX).unwrap();
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[2]), hi.max(p[2]))
        });
    assert!(
        (lo - 0.0).abs() < 1e-12 && (hi - 3.15).abs() < 1e-12,
        "z in [{lo}, {hi}]"
    );
    for n in &mesh.normals {
        let length = DVec3::from_array(*n).length();
        assert!(
            n.iter().all(|x| x.is_finite()) && (length - 1.0).abs() < 1e-12,
            "{n:?}"
        );
    }
}

/// Every edge of the teapot shared by two patches (same boundary control
/// points, in either direction) has bit-identical vertices in both.
#[test]
fn the_teapot_mesh_is_watertight() {
    let patches = teapot();
    let shared = shared_edges(&patches);
    // The body, lid, handle and spout seams: 4 patches around each ring of
    // the body and lid, halves of the handle and spout.
    assert!(
        shared.len() >= 40,
        "only {} shared edges found",
        shared.len()
    );
    for grid in [Grid::square(1), Grid::square(7), Grid { u: 5, v: 9 }] {
        let mesh = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
        for &(a, ea, b, eb, same) in &shared {
            let va = edge_vertices(&mesh, a, ea);
            let mut vb = edge_vertices(&mesh, b, eb);
            if !same {
                vb.reverse();
            }
            assert_eq!(va, vb, "{grid:?}: patches {a} edge {ea} and {b} edge {eb}");
        }
    }
}

/// uv covers each patch's unit square: triangle areas in uv sum to 1 and
/// none is inverted.
#[test]
fn uvs_tile_each_unit_square() {
    let patches = teapot();
    let mesh = tessellate_uniform(&patches, Grid { u: 6, v: 4 }, u64::MAX).unwrap();
    for range in &mesh.patches {
        let indices = &mesh.indices[range.first_index as usize..][..range.index_count as usize];
        let mut area = 0.0;
        for t in indices.chunks(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| mesh.uvs[i as usize]);
            let signed = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
            assert!(signed > 0.0, "inverted or empty triangle {t:?}");
            area += signed;
        }
        assert!((area - 1.0).abs() < 1e-12, "uv area {area}");
    }
}

#[test]
fn bad_bpt_files_name_the_line() {
    let cases: &[(&str, &str)] = &[
        (
            "",
            "BPT line 1: the file ends where the number of patches should be",
        ),
        (
            "x\n",
            "BPT line 1: \"x\" is not a valid number in the number of patches",
        ),
        (
            "1\n3\n",
            "BPT line 2: expected the degrees of patch 0 (2 numbers), found 1 fields",
        ),
        (
            "1\n1 1\n0 0 0\n1 0\n",
            "BPT line 4: expected point 1 of patch 0 (x y z)",
        ),
        (
            "1\n1 1\n0 0 0\n1 0 0\n",
            "BPT line 5: the file ends where point 2 of patch 0",
        ),
        ("1\n0 0\n0 0 0\n9\n", "BPT line 4: text after the 1 patches"),
        (
            "2\n0 0\n0 0 0\n99 1\n",
            "patch 1: has degree 99, over the limit of 64",
        ),
        (
            "1\n0 0\nnan 0 0\n",
            "patch 0: point 0 of row 0: coordinate 0 is not finite (NaN)",
        ),
        (
            "1\n0 0\n1e999 0 0\n",
            "patch 0: point 0 of row 0: coordinate 0 is not finite (inf)",
        ),
        (
            "18446744073709551616\n",
            "is not a valid number in the number of patches",
        ),
    ];
    for (text, message) in cases {
        match io::parse_bpt(text) {
            Err(e) => assert!(e.to_string().contains(message), "{text:?}: {e}"),
            Ok(p) => panic!("{text:?} parsed as {} patches", p.len()),
        }
    }
    // A huge announced count costs nothing before the file runs out.
    assert!(matches!(
        io::parse_bpt("1000000000000\n0 0\n1 2 3\n"),
        Err(Error::Parse { line: 4, .. })
    ));
}

/// 100,000 mutated copies of the teapot's start: a patch list or a typed
/// error, never a panic.
#[test]
fn the_bpt_reader_survives_100k_mutated_files() {
    let mut rng = StdRng::seed_from_u64(0xb97);
    // The count line and two whole patches (1 + 2 x 17 lines).
    let seed_text: String = TEAPOT.lines().take(35).collect::<Vec<_>>().join("\n");
    let seed_text = seed_text.replacen("32", "2", 1);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..100_000 {
        let mut bytes = seed_text.as_bytes().to_vec();
        for _ in 0..rng.random_range(1..=3) {
            let at = rng.random_range(0..bytes.len().max(1));
            match rng.random_range(0..4) {
                0 if !bytes.is_empty() => {
                    bytes.remove(at.min(bytes.len() - 1));
                }
                1 => bytes.insert(
                    at.min(bytes.len()),
                    b"0123456789.-e \n\tx"[rng.random_range(0..17)],
                ),
                2 => bytes.truncate(at),
                _ => {
                    let end = (at + rng.random_range(1..20)).min(bytes.len());
                    let span = bytes[at.min(end)..end].to_vec();
                    bytes.splice(at.min(end)..at.min(end), span);
                }
            }
        }
        match io::parse_bpt(&String::from_utf8_lossy(&bytes)) {
            Ok(patches) => {
                accepted += 1;
                assert!(patches.len() <= 3);
            }
            Err(Error::Parse { .. } | Error::InvalidPatch { .. }) => refused += 1,
            Err(e) => panic!("untyped error {e:?}"),
        }
    }
    assert!(
        accepted > 1_000 && refused > 10_000,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn grids_and_caps_are_checked_before_work() {
    let patches = teapot();
    assert!(matches!(
        tessellate_uniform(&patches, Grid { u: 0, v: 3 }, u64::MAX),
        Err(Error::InvalidPatch {
            problem: PatchError::InvalidGrid { u: 0, v: 3 },
            ..
        })
    ));
    // 17 x 17 vertices of 64 bytes and 1536 indices of 4 bytes per patch:
    // 24,640 bytes each, so the fifth patch crosses 100,000.
    match tessellate_uniform(&patches, Grid::square(16), 100_000) {
        Err(Error::MeshTooLarge {
            patch: 4,
            bytes: 123_200,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // 2^64 vertices: past u32 indices, refused at once.
    match tessellate_uniform(&patches, Grid::square(u32::MAX), u64::MAX) {
        Err(Error::MeshIndexOverflow {
            patch: 0,
            what: "vertices",
            max: 4_294_967_295,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // 9e8 vertices fit u32 indices, but their 5.4e9 index entries do not
    // fit the u32 counts of a PatchRange.
    match tessellate_uniform(&patches[..1], Grid::square(30_000), u64::MAX) {
        Err(Error::MeshIndexOverflow {
            patch: 0,
            count: 5_400_000_000,
            what: "index entries",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

/// The OBJ output reads back (with a minimal reader written here) to the
/// same mesh, bit for bit.
#[test]
fn obj_output_reads_back_to_the_same_mesh() {
    let patches = teapot();
    let mesh = tessellate_uniform(&patches[..5], Grid { u: 3, v: 2 }, u64::MAX).unwrap();
    let mut obj = Vec::new();
    io::write_obj(&mesh, &mut obj).unwrap();
    let text = String::from_utf8(obj).unwrap();
    let numbers = |line: &str| -> Vec<f64> {
        line.split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let (mut v, mut vt, mut vn, mut faces, mut objects) = (vec![], vec![], vec![], vec![], 0);
    for line in text.lines() {
        match line.split_whitespace().next() {
            Some("v") => v.push(numbers(line)),
            Some("vt") => vt.push(numbers(line)),
            Some("vn") => vn.push(numbers(line)),
            Some("o") => objects += 1,
            Some("f") => {
                for corner in line.split_whitespace().skip(1) {
                    let ids: Vec<u32> = corner.split('/').map(|x| x.parse().unwrap()).collect();
                    assert!(ids.iter().all(|&i| i == ids[0]), "{corner}");
                    faces.push(ids[0] - 1);
                }
            }
            _ => {}
        }
    }
    assert_eq!(objects, 5);
    assert_eq!(
        v,
        mesh.positions
            .iter()
            .map(|p| p.to_vec())
            .collect::<Vec<_>>()
    );
    assert_eq!(vt, mesh.uvs.iter().map(|p| p.to_vec()).collect::<Vec<_>>());
    assert_eq!(
        vn,
        mesh.normals.iter().map(|p| p.to_vec()).collect::<Vec<_>>()
    );
    assert_eq!(faces, mesh.indices);
}

/// Normals are scale-free: the same patch at 1e-100, 1 and 1e100 (and
/// beyond the range where squared lengths overflow) has the same normals.
#[test]
fn normals_do_not_depend_on_the_scale() {
    let net = |s: f64| {
        BezierPatch::new(
            1,
            1,
            vec![[-s, -s, 0.0], [s, -s, 0.0], [-s, s, 0.0], [s, s, s]],
        )
        .unwrap()
    };
    let unit = net(1.0);
    for s in [1e-300, 1e-100, 1e77, 1e154, 1e300] {
        let scaled = net(s);
        for (u, v) in [(0.0, 0.0), (0.3, 0.6), (1.0, 1.0)] {
            let (a, b) = (unit.normal(u, v), scaled.normal(u, v));
            assert!(
                (a - b).length() < 1e-12,
                "scale {s:e} at ({u},{v}): {b:?} vs {a:?}"
            );
        }
    }
}

/// A collapsed boundary (the teapot lid's apex) is output as its one
/// point, exactly, by every patch that has it.
#[test]
fn collapsed_edges_are_their_point_exactly() {
    let patches = teapot();
    let grid = Grid::square(7);
    let mesh = tessellate_uniform(&patches, grid, u64::MAX).unwrap();
    let mut collapsed = 0;
    for (k, patch) in patches.iter().enumerate() {
        for e in 0..4 {
            let points = edge_points(patch, e);
            if points.windows(2).all(|w| w[0] == w[1]) {
                collapsed += 1;
                let vertices = edge_vertices(&mesh, k, e);
                assert_eq!(vertices.len(), grid.u as usize + 1);
                for p in vertices {
                    assert_eq!(p, points[0].0, "patch {k} edge {e}");
                }
            }
        }
    }
    assert!(collapsed >= 8, "{collapsed} collapsed edges");
}

#[test]
fn endless_lines_are_refused_not_read_whole() {
    let long = format!("1\n{}\n", "7 ".repeat(5000));
    match io::parse_bpt(&long) {
        Err(Error::Parse {
            line: 2, message, ..
        }) => {
            assert!(message.contains("longer than 4096 bytes"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    match io::read_bpt(std::path::Path::new("/dev/zero")) {
        Err(Error::Parse { line: 1, .. }) => {}
        other => panic!("/dev/zero gave {other:?}"),
    }
}

/// Weights far apart (1e-300 next to 1) make the partials huge; the normal
/// is still a finite unit vector, the one of the plane the net lies in.
#[test]
fn tiny_weights_keep_normals_finite() {
    for tiny in [1e-160, 1e-300] {
        let patch = BezierPatch::new(
            1,
            1,
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, 0.0],
            ],
        )
        .unwrap()
        .with_weights(vec![tiny, 1.0, 1.0, 1.0])
        .unwrap();
        let mesh =
            tessellate_uniform(std::slice::from_ref(&patch), Grid::square(8), u64::MAX).unwrap();
        for n in &mesh.normals {
            let n = DVec3::from_array(*n);
            assert!((n - DVec3::Z).length() < 1e-12, "weight {tiny:e}: {n:?}");
        }
        io::check_glb(&mesh).unwrap();
    }
}

/// `S(u, v) = (u, v, Z u v)` (a bilinear net with one corner raised by
/// `Z`), with its axes turned so that each one in turn is the long one:
/// the normal is `(-Z v, -Z u, 1) / |...|` however long the patch, also on
/// its boundaries, where one partial is `Z` times shorter than the other.
/// At the corner `(0, 0)` the partials are `(1, 0, 0)` and `(0, 1, 0)`,
/// and in general the long axis' rounding (`Z eps`) tilts them by as much:
/// the normal there, `+z`, is asserted while `Z eps` is far below 1, and
/// past it only to be a unit vector.
#[test]
fn stretched_patches_keep_their_normals() {
    for turn in 0..3 {
        let axes = |p: [f64; 3]| {
            let mut q = p;
            q.rotate_right(turn);
            q
        };
        for stretch in [1.0, 1e3, 1e8, 1e12, 1e20, 1e30, 1e100, 1e300] {
            let corners = [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 1.0, stretch],
            ];
            let patch = BezierPatch::new(1, 1, corners.map(axes).to_vec()).unwrap();
            for (u, v) in grid_points() {
                let n = patch.normal(u, v);
                assert!((n.length() - 1.0).abs() < 1e-15, "{n:?}");
                if (u, v) == (0.0, 0.0) && stretch * f64::EPSILON > 1e-3 {
                    continue;
                }
                // (-v, -u, 1/Z) / |...|: the same direction, nothing overflows.
                let expected = DVec3::from_array(axes([-v, -u, 1.0 / stretch]));
                let expected = (expected / expected.abs().max_element()).normalize();
                assert!(
                    (n - expected).length() < 1e-12,
                    "axes turned {turn}, stretch {stretch:e} at ({u}, {v}): {n:?} vs {expected:?}"
                );
            }
        }
    }
}

/// A square 1e-3 wide at 1e12 from the origin: its partials, formed on the
/// net centred on its bounding box, are exact, and so must be the normal.
#[test]
fn small_patches_far_from_the_origin_keep_their_normals() {
    let (far, side) = (1e12, 1.0 / 1024.0);
    let patch = BezierPatch::new(
        1,
        1,
        vec![
            [far, far, far],
            [far + side, far, far],
            [far, far, far + side],
            [far + side, far, far + side],
        ],
    )
    .unwrap();
    for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let n = patch.normal(u, v);
        assert!(
            (n - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-15,
            "({u}, {v}): {n:?}"
        );
    }
}

/// Normals are formed on the net centred on its bounding box. Random
/// patches with weights up to `2^20`, of dyadic coordinates moved by `2^30`
/// per axis (exactly: the sums fit f64), have the same centred net as at
/// the origin, and so the same normals. From the net as given, f64 lost
/// them: the quotient rule next to a heavy point multiplies the rounding
/// of coordinates near `2^30`.
#[test]
fn patches_moved_far_keep_the_normals_they_have_at_the_origin() {
    let mut rng = StdRng::seed_from_u64(0x5eed);
    let dyadic = |x: f64| (x * 1_048_576.0).round() / 1_048_576.0;
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let (n, m) = (rng.random_range(1..=5usize), rng.random_range(1..=5usize));
        let points: Vec<[f64; 3]> = (0..(n + 1) * (m + 1))
            .map(|q| {
                let (i, j) = (
                    (q % (n + 1)) as f64 / n as f64,
                    (q / (n + 1)) as f64 / m as f64,
                );
                [
                    dyadic(i + rng.random_range(-0.2..0.2)),
                    dyadic(j + rng.random_range(-0.2..0.2)),
                    dyadic(rng.random_range(-0.5..0.5)),
                ]
            })
            .collect();
        let weights: Vec<f64> = (0..points.len())
            .map(|_| f64::from(1u32 << rng.random_range(0..=20)))
            .collect();
        let shift: [f64; 3] =
            std::array::from_fn(|_| f64::from(rng.random_range(-1..=1)) * 2f64.powi(30));
        let moved: Vec<[f64; 3]> = points
            .iter()
            .map(|p| std::array::from_fn(|c| p[c] + shift[c]))
            .collect();
        let here = BezierPatch::new(n, m, points)
            .unwrap()
            .with_weights(weights.clone())
            .unwrap();
        let there = BezierPatch::new(n, m, moved)
            .unwrap()
            .with_weights(weights)
            .unwrap();
        for (u, v) in grid_points() {
            let (a, b) = (here.normal(u, v), there.normal(u, v));
            assert!(
                (a - b).length() <= 1e-12,
                "{n}x{m} patch at ({u}, {v}): {b:?} moved by {shift:?}, {a:?} at the origin"
            );
            worst = worst.max((a - b).length());
        }
    }
    eprintln!("moved by 2^30: worst normal difference {worst:e}");
}
