//! Binary glTF 2.0 (`.glb`) output of meshes: one node and mesh per patch,
//! positions, normals, uvs (`TEXCOORD_0`) and `u32` indices, position
//! bounds set, all in one buffer.

use std::io::Write;

use gltf_json as json;
use json::validation::{Checked, USize64};

use super::Scalar;
use crate::error::Error;
use crate::surface::Mesh;

/// `glTF` in ASCII, the file's magic number.
const MAGIC: u32 = 0x4654_6c67;
/// Chunk types: `JSON` and `BIN\0`.
const JSON_CHUNK: u32 = 0x4e4f_534a;
const BIN_CHUNK: u32 = 0x004e_4942;

/// Writes `mesh` as binary glTF: node and mesh `patch_K` per patch, each one
/// triangle primitive whose indices are local to the patch's vertices.
/// glTF stores f32, so an f64 mesh is rounded to it.
///
/// The binary chunk holds every position, then every normal, every uv and
/// every patch's indices; the accessors of a patch point into those four
/// views. The JSON is made with `gltf-json`, whose types follow the
/// specification, and is written before the binary chunk, which streams.
///
/// ```
/// use gputess::surface::{tessellate_uniform, BezierPatch, Grid};
/// let square = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])?;
/// let mesh = tessellate_uniform(&[square], Grid::square(2), u64::MAX)?;
/// let mut glb = Vec::new();
/// gputess::io::write_glb(&mesh, &mut glb)?;
/// assert_eq!(&glb[..4], b"glTF");
/// assert_eq!(glb.len() % 4, 0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The writer's error; [`std::io::ErrorKind::InvalidData`] for a mesh that
/// [`check_glb`] refuses (call it first for a typed error).
pub fn write_glb<S: Scalar + Into<f64>>(
    mesh: &Mesh<S>,
    out: &mut impl Write,
) -> std::io::Result<()> {
    let invalid = |e: Error| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string());
    let sections = sections(mesh);
    let bin_length: u64 = sections.iter().sum();
    let json_text = json_chunk(mesh, sections).map_err(invalid)?;
    let total = u32::try_from(glb_length(mesh, json_text.len() as u64))
        .map_err(|_| invalid(too_large(mesh)))?;
    let mut put = |words: &[u32]| -> std::io::Result<()> {
        for w in words {
            out.write_all(&w.to_le_bytes())?;
        }
        Ok(())
    };
    put(&[MAGIC, 2, total])?;
    put(&[json_text.len() as u32, JSON_CHUNK])?;
    out.write_all(&json_text)?;
    if bin_length == 0 {
        return out.flush();
    }
    out.write_all(&(bin_length as u32).to_le_bytes())?;
    out.write_all(&BIN_CHUNK.to_le_bytes())?;
    let mut out = std::io::BufWriter::new(out);
    let f32_bytes = |x: S| (x.into() as f32).to_le_bytes();
    for p in &mesh.positions {
        for &x in p {
            out.write_all(&f32_bytes(x))?;
        }
    }
    for n in &mesh.normals {
        for &x in n {
            out.write_all(&f32_bytes(x))?;
        }
    }
    for uv in &mesh.uvs {
        for &x in uv {
            out.write_all(&f32_bytes(x))?;
        }
    }
    for range in &mesh.patches {
        let indices = &mesh.indices[range.first_index as usize..][..range.index_count as usize];
        for &i in indices {
            out.write_all(&(i - range.first_vertex).to_le_bytes())?;
        }
    }
    out.flush()
}

/// Refuses a mesh that binary glTF cannot hold: coordinates past f32 (its
/// only float type) or a file over 4 GiB.
///
/// # Errors
/// [`Error::Format`] naming the patch or the size.
pub fn check_glb<S: Scalar + Into<f64>>(mesh: &Mesh<S>) -> Result<(), Error> {
    let json_text = json_chunk(mesh, sections(mesh))?;
    if glb_length(mesh, json_text.len() as u64) > u64::from(u32::MAX) {
        return Err(too_large(mesh));
    }
    Ok(())
}

fn too_large<S>(mesh: &Mesh<S>) -> Error {
    Error::Format {
        format: "glTF",
        reason: format!(
            "{} vertices and {} triangles pass binary glTF's 4 GiB; use OBJ or a coarser mesh",
            mesh.positions.len(),
            mesh.triangle_count()
        ),
    }
}

/// Bytes of the binary chunk's four parts: positions, normals, uvs,
/// indices.
fn sections<S>(mesh: &Mesh<S>) -> [u64; 4] {
    let vertices = mesh.positions.len() as u64;
    [
        12 * vertices,
        12 * vertices,
        8 * vertices,
        4 * mesh.indices.len() as u64,
    ]
}

/// The whole file's length with a JSON chunk of `json` bytes (and no
/// binary chunk for an empty mesh).
fn glb_length<S>(mesh: &Mesh<S>, json: u64) -> u64 {
    let bin: u64 = sections(mesh).iter().sum();
    12 + 8 + json + if bin > 0 { 8 + bin } else { 0 }
}

/// The JSON chunk, padded with spaces to four bytes.
fn json_chunk<S: Scalar + Into<f64>>(mesh: &Mesh<S>, sections: [u64; 4]) -> Result<Vec<u8>, Error> {
    // Positions are checked with their bounds, in `document`.
    for (k, range) in mesh.patches.iter().enumerate() {
        let vertices =
            range.first_vertex as usize..(range.first_vertex + range.vertex_count) as usize;
        let finite = |values: &[S]| values.iter().all(|&x| (x.into() as f32).is_finite());
        if !mesh.normals[vertices.clone()].iter().all(|n| finite(n))
            || !mesh.uvs[vertices].iter().all(|uv| finite(uv))
        {
            return Err(Error::Format {
                format: "glTF",
                reason: format!("patch {k} has a non-finite normal or uv"),
            });
        }
    }
    let document = document(mesh, sections)?;
    let mut text = json::serialize::to_vec(&document).map_err(|e| Error::Format {
        format: "glTF",
        reason: e.to_string(),
    })?;
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    Ok(text)
}

/// The glTF document of `mesh`, whose binary chunk has `sections`
/// (positions, normals, uvs, indices) bytes.
fn document<S: Scalar + Into<f64>>(
    mesh: &Mesh<S>,
    sections: [u64; 4],
) -> Result<json::Root, Error> {
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("gputess {}", env!("CARGO_PKG_VERSION"))),
            ..Default::default()
        },
        ..Default::default()
    };
    if sections.iter().sum::<u64>() == 0 {
        // glTF buffers, views and scene node lists may not be empty: an
        // empty mesh is an asset with nothing in it.
        return Ok(root);
    }
    let buffer = root.push(json::Buffer {
        byte_length: USize64(sections.iter().sum()),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let mut offset = 0;
    let views: Vec<json::Index<json::buffer::View>> = sections
        .iter()
        .enumerate()
        .map(|(k, &length)| {
            let target = if k == 3 {
                json::buffer::Target::ElementArrayBuffer
            } else {
                json::buffer::Target::ArrayBuffer
            };
            let view = root.push(json::buffer::View {
                buffer,
                byte_length: USize64(length),
                byte_offset: Some(USize64(offset)),
                // Required where several accessors share a vertex view
                // (one per patch here).
                byte_stride: [12, 12, 8].get(k).map(|&s| json::buffer::Stride(s)),
                name: None,
                target: Some(Checked::Valid(target)),
                extensions: None,
                extras: Default::default(),
            });
            offset += length;
            view
        })
        .collect();
    let mut nodes = Vec::with_capacity(mesh.patches.len());
    for (k, range) in mesh.patches.iter().enumerate() {
        let first = u64::from(range.first_vertex);
        let count = u64::from(range.vertex_count);
        let (min, max) = position_bounds(k, mesh, range.first_vertex, range.vertex_count)?;
        let mut accessor = |view: usize,
                            offset: u64,
                            count: u64,
                            component: json::accessor::ComponentType,
                            kind: json::accessor::Type,
                            bounds: Option<([f32; 3], [f32; 3])>| {
            root.push(json::Accessor {
                buffer_view: Some(views[view]),
                byte_offset: Some(USize64(offset)),
                count: USize64(count),
                component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
                extensions: None,
                extras: Default::default(),
                type_: Checked::Valid(kind),
                min: bounds.map(|b| json::Value::from(b.0.to_vec())),
                max: bounds.map(|b| json::Value::from(b.1.to_vec())),
                name: None,
                normalized: false,
                sparse: None,
            })
        };
        use json::accessor::{ComponentType as C, Type as T};
        let positions = accessor(0, 12 * first, count, C::F32, T::Vec3, Some((min, max)));
        let normals = accessor(1, 12 * first, count, C::F32, T::Vec3, None);
        let uvs = accessor(2, 8 * first, count, C::F32, T::Vec2, None);
        let indices = accessor(
            3,
            4 * u64::from(range.first_index),
            u64::from(range.index_count),
            C::U32,
            T::Scalar,
            None,
        );
        let attributes = [
            (json::mesh::Semantic::Positions, positions),
            (json::mesh::Semantic::Normals, normals),
            (json::mesh::Semantic::TexCoords(0), uvs),
        ]
        .into_iter()
        .map(|(s, a)| (Checked::Valid(s), a))
        .collect();
        let name = format!("patch_{k}");
        let gltf_mesh = root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some(name.clone()),
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: Default::default(),
                indices: Some(indices),
                material: None,
                mode: Checked::Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
        });
        nodes.push(root.push(json::Node {
            mesh: Some(gltf_mesh),
            name: Some(name),
            ..Default::default()
        }));
    }
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("gputess".into()),
        nodes,
    });
    root.scene = Some(scene);
    Ok(root)
}

/// The f32 bounding box of one patch's positions (what `POSITION` must
/// declare); refuses coordinates that round to infinity.
fn position_bounds<S: Scalar + Into<f64>>(
    patch: usize,
    mesh: &Mesh<S>,
    first: u32,
    count: u32,
) -> Result<([f32; 3], [f32; 3]), Error> {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in &mesh.positions[first as usize..(first + count) as usize] {
        for c in 0..3 {
            let x = p[c].into() as f32;
            if !x.is_finite() {
                return Err(Error::Format {
                    format: "glTF",
                    reason: format!(
                        "patch {patch} has coordinate {:?}, past f32, glTF's only float type",
                        p[c].into()
                    ),
                });
            }
            min[c] = min[c].min(x);
            max[c] = max[c].max(x);
        }
    }
    Ok((min, max))
}
