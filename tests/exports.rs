//! Mesh exports read back with independent readers (the `gltf` crate for
//! .glb, `tobj` for .obj, serde_json for .json), and patches read from JSON.

use gputess::surface::{
    adaptive_rates, tessellate_adaptive, tessellate_uniform, BezierPatch, Grid, Mesh, PatchError,
};
use gputess::{io, Error};

const TEAPOT: &str = include_str!("../data/teapot.bpt");

fn meshes() -> Vec<Mesh> {
    let patches = io::parse_bpt(TEAPOT).unwrap();
    let rates = adaptive_rates(&patches, 0.01).unwrap();
    // A rational quarter cylinder too.
    let w = std::f64::consts::FRAC_1_SQRT_2;
    let cylinder = BezierPatch::new(
        2,
        1,
        vec![
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ],
    )
    .unwrap()
    .with_weights(vec![1.0, w, 1.0, 1.0, w, 1.0])
    .unwrap();
    vec![
        tessellate_uniform(&patches, Grid { u: 5, v: 3 }, u64::MAX).unwrap(),
        tessellate_adaptive(&patches, &rates, u64::MAX).unwrap(),
        tessellate_uniform(&[cylinder], Grid::square(8), u64::MAX).unwrap(),
    ]
}

fn as_f32<const N: usize>(rows: &[[f64; N]]) -> Vec<[f32; N]> {
    rows.iter().map(|r| r.map(|x| x as f32)).collect()
}

/// The glTF crate validates the file on load; every patch is a named mesh
/// and node whose attributes, indices and bounds are the mesh's.
#[test]
fn glb_reads_back_with_the_gltf_crate() {
    for mesh in meshes() {
        io::check_glb(&mesh).unwrap();
        let mut glb = Vec::new();
        io::write_glb(&mesh, &mut glb).unwrap();
        let gltf = gltf::Gltf::from_slice(&glb).expect("a valid glTF");
        let blob = gltf.blob.as_deref().expect("a binary chunk");
        // Views shared by several accessors must declare their stride (the
        // Khronos validator's MESH_PRIMITIVE_ACCESSOR_WITHOUT_BYTESTRIDE).
        let strides: Vec<Option<usize>> = gltf.views().map(|v| v.stride()).collect();
        assert_eq!(strides, [Some(12), Some(12), Some(8), None]);
        assert_eq!(gltf.meshes().len(), mesh.patches.len());
        assert_eq!(
            gltf.default_scene().unwrap().nodes().len(),
            mesh.patches.len()
        );
        let (positions, normals, uvs) = (
            as_f32(&mesh.positions),
            as_f32(&mesh.normals),
            as_f32(&mesh.uvs),
        );
        for (k, (g, range)) in gltf.meshes().zip(&mesh.patches).enumerate() {
            assert_eq!(g.name(), Some(format!("patch_{k}").as_str()));
            let primitives: Vec<_> = g.primitives().collect();
            assert_eq!(primitives.len(), 1);
            let primitive = &primitives[0];
            assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
            let reader = primitive.reader(|_| Some(blob));
            let vertices =
                range.first_vertex as usize..(range.first_vertex + range.vertex_count) as usize;
            let read: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            assert_eq!(read, positions[vertices.clone()]);
            let read: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
            assert_eq!(read, normals[vertices.clone()]);
            let read: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
            assert_eq!(read, uvs[vertices.clone()]);
            let read: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            let expected: Vec<u32> = mesh.indices[range.first_index as usize..]
                [..range.index_count as usize]
                .iter()
                .map(|i| i - range.first_vertex)
                .collect();
            assert_eq!(read, expected);
            let bounds = primitive.bounding_box();
            for c in 0..3 {
                let lo = positions[vertices.clone()]
                    .iter()
                    .map(|p| p[c])
                    .fold(f32::INFINITY, f32::min);
                let hi = positions[vertices.clone()]
                    .iter()
                    .map(|p| p[c])
                    .fold(f32::NEG_INFINITY, f32::max);
                assert_eq!((bounds.min[c], bounds.max[c]), (lo, hi));
            }
        }
    }
}

#[test]
fn glb_refuses_coordinates_past_f32() {
    let huge = BezierPatch::new(1, 0, vec![[0.0, 0.0, 0.0], [1e300, 0.0, 0.0]]).unwrap();
    let other = BezierPatch::new(1, 0, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]).unwrap();
    let mesh = tessellate_uniform(&[other, huge], Grid::square(2), u64::MAX).unwrap();
    let err = io::check_glb(&mesh).unwrap_err();
    assert!(err.to_string().contains("patch 1 has coordinate"), "{err}");
    let mut glb = Vec::new();
    let err = io::write_glb(&mesh, &mut glb).unwrap_err();
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidData);
}

/// tobj reads one model per patch whose triangles are the mesh's.
#[test]
fn obj_reads_back_with_tobj() {
    for mesh in meshes() {
        let mut obj = Vec::new();
        io::write_obj(&mesh, &mut obj).unwrap();
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: false,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj_buf(&mut obj.as_slice(), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .expect("tobj reads the OBJ");
        assert_eq!(models.len(), mesh.patches.len());
        for (k, (model, range)) in models.iter().zip(&mesh.patches).enumerate() {
            assert_eq!(model.name, format!("patch_{k}"));
            let m = &model.mesh;
            let corner = |i: u32| {
                let i = i as usize;
                (
                    [
                        m.positions[3 * i],
                        m.positions[3 * i + 1],
                        m.positions[3 * i + 2],
                    ],
                    [m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]],
                    [m.texcoords[2 * i], m.texcoords[2 * i + 1]],
                )
            };
            let read: Vec<_> = m.indices.iter().map(|&i| corner(i)).collect();
            let expected: Vec<_> = mesh.indices[range.first_index as usize..]
                [..range.index_count as usize]
                .iter()
                .map(|&i| {
                    let i = i as usize;
                    (
                        mesh.positions[i].map(|x| x as f32),
                        mesh.normals[i].map(|x| x as f32),
                        mesh.uvs[i].map(|x| x as f32),
                    )
                })
                .collect();
            assert_eq!(read, expected, "patch {k}");
        }
    }
}

#[test]
fn json_meshes_read_back_exactly() {
    for mesh in meshes() {
        let mut text = Vec::new();
        io::write_mesh_json(&mesh, &mut text).unwrap();
        let value: serde_json::Value = serde_json::from_slice(&text).unwrap();
        let rows =
            |key: &str| -> Vec<Vec<f64>> { serde_json::from_value(value[key].clone()).unwrap() };
        let expect = |rows: &[[f64; 3]]| rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        assert_eq!(rows("positions"), expect(&mesh.positions));
        assert_eq!(rows("normals"), expect(&mesh.normals));
        assert_eq!(
            rows("uvs"),
            mesh.uvs.iter().map(|r| r.to_vec()).collect::<Vec<_>>()
        );
        let indices: Vec<u32> = serde_json::from_value(value["indices"].clone()).unwrap();
        assert_eq!(indices, mesh.indices);
        let patches = value["patches"].as_array().unwrap();
        assert_eq!(patches.len(), mesh.patches.len());
        for (p, range) in patches.iter().zip(&mesh.patches) {
            assert_eq!(p["first_vertex"], range.first_vertex);
            assert_eq!(p["index_count"], range.index_count);
        }
    }
}

/// JSON patches are the BPT teapot's patches when written from them, and
/// rational nets keep their weights.
#[test]
fn json_patches_match_bpt_and_keep_weights() {
    let patches = io::parse_bpt(TEAPOT).unwrap();
    let document = serde_json::json!({
        "patches": patches.iter().map(|p| {
            let (n, m) = p.degrees();
            let rows: Vec<Vec<[f64; 3]>> = (0..=m).map(|j| (0..=n).map(|i| p.point(i, j)).collect()).collect();
            serde_json::json!({"points": rows})
        }).collect::<Vec<_>>()
    });
    let read = io::parse_patches_json(&document.to_string()).unwrap();
    assert_eq!(read, patches);
    let text = r#"{"patches": [{"points": [[[1, 0, 0], [1, 1, 0], [0, 1, 0]]], "weights": [[1, 0.7071067811865476, 1]]}]}"#;
    let arc = io::parse_patches_json(text).unwrap();
    assert!(arc[0].is_rational());
    let p = arc[0].eval(0.3, 0.0);
    assert!((p.length() - 1.0).abs() < 1e-15, "{p:?}");
}

#[test]
fn bad_json_patches_name_the_patch_or_the_position() {
    let patch =
        |problem: &str| format!(r#"{{"patches": [{{"points": [[[0, 0, 0]]]}}, {problem}]}}"#);
    type Expected = fn(&Error) -> bool;
    let cases: [(String, Expected); 9] = [
        (patch(r#"{"points": [[[0, 0, 0], [1, 0]]]}"#), |e| {
            matches!(
                e,
                Error::InvalidPatch {
                    patch: 1,
                    problem: PatchError::PointDimension {
                        row: 0,
                        column: 1,
                        found: 2
                    }
                }
            )
        }),
        (
            patch(r#"{"points": [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0]]]}"#),
            |e| {
                matches!(
                    e,
                    Error::InvalidPatch {
                        patch: 1,
                        problem: PatchError::RaggedRows { row: 1, .. }
                    }
                )
            },
        ),
        (patch(r#"{"points": []}"#), |e| {
            matches!(
                e,
                Error::InvalidPatch {
                    patch: 1,
                    problem: PatchError::NoPoints
                }
            )
        }),
        (
            patch(r#"{"points": [[[0, 0, 0], [1, 0, 0]]], "weights": [[1]]}"#),
            |e| {
                matches!(
                    e,
                    Error::InvalidPatch {
                        patch: 1,
                        problem: PatchError::WeightRow {
                            row: 0,
                            expected: 2,
                            found: 1
                        }
                    }
                )
            },
        ),
        (
            patch(r#"{"points": [[[0, 0, 0], [1, 0, 0]]], "weights": [[1, 1], [1, 1]]}"#),
            |e| {
                matches!(
                    e,
                    Error::InvalidPatch {
                        patch: 1,
                        problem: PatchError::WeightRows {
                            expected: 1,
                            found: 2
                        }
                    }
                )
            },
        ),
        (
            patch(r#"{"points": [[[0, 0, 0], [1, 0, 0]]], "weights": [[1, -1]]}"#),
            |e| {
                matches!(
                    e,
                    Error::InvalidPatch {
                        patch: 1,
                        problem: PatchError::InvalidWeight { .. }
                    }
                )
            },
        ),
        (patch(r#"{"points": [[[0, 0, 1e999]]]}"#), |e| {
            matches!(e, Error::Json { line: 1, .. })
        }),
        (patch(r#"{"point": [[[0, 0, 0]]]}"#), |e| {
            matches!(e, Error::Json { .. })
        }),
        (
            r#"{"patches": [{"points": [[[0, 0, 0]]]}"#.to_string(),
            |e| matches!(e, Error::Json { .. }),
        ),
    ];
    for (text, expected) in &cases {
        let err = io::parse_patches_json(text).unwrap_err();
        assert!(expected(&err), "{text}: {err:?}");
    }
    // A wrong type is named by its path, from text and from a file.
    let wrong_type =
        r#"{"patches": [{"points": [[[0, 0, 0]]]}, {"points": [[[0, 0, 0], [1, "z", 0]]]}]}"#;
    let path = std::env::temp_dir().join(format!("gputess-wrong-type-{}.json", std::process::id()));
    std::fs::write(&path, wrong_type).unwrap();
    for err in [
        io::parse_patches_json(wrong_type).unwrap_err(),
        io::read_patches_json(&path).unwrap_err(),
    ] {
        assert!(
            err.to_string()
                .contains(r#"patches[1].points[0][1][1]: invalid type: string "z""#),
            "{err}"
        );
    }
    // Errors between values name the path up to them, with no placeholder;
    // an unknown field is named once.
    for (text, expected) in [
        (
            r#"{"patches": [{"points": [[[0, 0, 0]]],}]}"#,
            "patches[0]: trailing comma",
        ),
        (r#"{"patches": [{"points": [[[0, 0, 0]]]}"#, "patches: EOF"),
        (
            r#"{"patches": [{"points": [[[0, 0, 0]]], "x": 1}]}"#,
            "patches[0]: unknown field `x`",
        ),
        (r#"{"curves": []}"#, ": unknown field `curves`"),
        // An array would be read as the fields in order, unnamed.
        ("[]", "a patches document is a JSON object"),
        (
            "\n  [[[[[0, 0, 0]]]]]",
            "line 2, column 3: a patches document is a JSON object",
        ),
    ] {
        std::fs::write(&path, text).unwrap();
        for err in [
            io::parse_patches_json(text).unwrap_err(),
            io::read_patches_json(&path).unwrap_err(),
        ] {
            let message = err.to_string();
            assert!(message.contains(expected), "{text}: {message}");
            assert!(!message.contains('?'), "{text}: {message}");
        }
    }
    std::fs::remove_file(&path).unwrap();
    // A degree over the limit.
    let row: Vec<[f64; 3]> = (0..70).map(|i| [f64::from(i), 0.0, 0.0]).collect();
    let text = serde_json::json!({"patches": [{"points": [row]}]}).to_string();
    let err = io::parse_patches_json(&text).unwrap_err();
    assert!(
        matches!(
            err,
            Error::InvalidPatch {
                patch: 0,
                problem: PatchError::DegreeTooHigh { degree: 69, .. }
            }
        ),
        "{err:?}"
    );
    let err = io::read_patches_json(std::path::Path::new("/nonexistent/patches.json")).unwrap_err();
    assert!(matches!(err, Error::Io { .. }), "{err:?}");
}

/// An empty mesh is a valid glTF scene with no nodes (glTF buffers may not
/// be empty); a mesh with a non-finite normal is refused, not written.
#[test]
fn glb_of_nothing_is_valid_and_nan_is_refused() {
    let empty: Mesh = Mesh::default();
    let mut glb = Vec::new();
    io::write_glb(&empty, &mut glb).unwrap();
    let gltf = gltf::Gltf::from_slice(&glb).expect("a valid glTF");
    assert_eq!(gltf.meshes().len(), 0);
    assert_eq!(gltf.buffers().len(), 0);
    assert_eq!(
        u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
        glb.len()
    );
    let mut broken = meshes().swap_remove(2);
    broken.normals[5][1] = f64::NAN;
    let err = io::check_glb(&broken).unwrap_err();
    assert!(
        err.to_string().contains("patch 0 has a non-finite normal"),
        "{err}"
    );
    assert!(io::write_glb(&broken, &mut Vec::new()).is_err());
}
