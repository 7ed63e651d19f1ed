//! Wavefront OBJ output of meshes.

use std::io::Write;

use super::Scalar;
use crate::surface::Mesh;

/// Writes `mesh` as Wavefront OBJ: one `o patch_K` group per patch, with
/// its `v` (position), `vt` (the patch's own `(u, v)`) and `vn` (unit
/// normal) lines and its faces `f a/a/a b/b/b c/c/c` (1-based, shared
/// index for all three), numbers in the shortest form that reads back to
/// the same value (f64 from the CPU, f32 from the GPU).
///
/// ```
/// use gputess::surface::{tessellate_uniform, BezierPatch, Grid};
/// let square = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])?;
/// let mesh = tessellate_uniform(&[square], Grid::square(1), u64::MAX)?;
/// let mut obj = Vec::new();
/// gputess::io::write_obj(&mesh, &mut obj).unwrap();
/// let text = String::from_utf8(obj).unwrap();
/// assert!(text.contains("o patch_0\nv 0.0 0.0 0.0\n") && text.contains("f 1/1/1 2/2/2 4/4/4\n"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The writer's error.
pub fn write_obj<S: Scalar>(mesh: &Mesh<S>, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(
        out,
        "# gputess: {} patches, {} vertices, {} triangles",
        mesh.patches.len(),
        mesh.positions.len(),
        mesh.triangle_count()
    )?;
    for (k, range) in mesh.patches.iter().enumerate() {
        writeln!(out, "o patch_{k}")?;
        let vertices =
            range.first_vertex as usize..(range.first_vertex + range.vertex_count) as usize;
        let mut line = |tag: &str, values: &[S]| -> std::io::Result<()> {
            out.write_all(tag.as_bytes())?;
            for &x in values {
                out.write_all(b" ")?;
                x.write_shortest(&mut *out)?;
            }
            out.write_all(b"\n")
        };
        for i in vertices.clone() {
            line("v", &mesh.positions[i])?;
        }
        for i in vertices.clone() {
            line("vt", &mesh.uvs[i])?;
        }
        for i in vertices {
            line("vn", &mesh.normals[i])?;
        }
        let indices = &mesh.indices
            [range.first_index as usize..(range.first_index + range.index_count) as usize];
        for triangle in indices.chunks(3) {
            let [a, b, c] = [triangle[0] + 1, triangle[1] + 1, triangle[2] + 1];
            writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
        }
    }
    Ok(())
}

/// Writes `mesh` as JSON: `{"positions": [[x, y, z], ...], "normals":
/// [...], "uvs": [[u, v], ...], "indices": [...], "patches":
/// [{"first_vertex", "vertex_count", "first_index", "index_count"}, ...]}`,
/// numbers in their shortest exact form, indices global.
///
/// ```
/// use gputess::surface::{tessellate_uniform, BezierPatch, Grid};
/// let square = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])?;
/// let mesh = tessellate_uniform(&[square], Grid::square(1), u64::MAX)?;
/// let mut text = Vec::new();
/// gputess::io::write_mesh_json(&mesh, &mut text)?;
/// let value: serde_json::Value = serde_json::from_slice(&text)?;
/// assert_eq!(value["indices"], serde_json::json!([0, 1, 3, 0, 3, 2]));
/// assert_eq!(value["uvs"][3], serde_json::json!([1.0, 1.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The writer's error.
pub fn write_mesh_json<S: Scalar>(mesh: &Mesh<S>, out: &mut impl Write) -> std::io::Result<()> {
    fn arrays<S: Scalar, const N: usize>(
        out: &mut impl Write,
        name: &str,
        rows: &[[S; N]],
    ) -> std::io::Result<()> {
        write!(out, "\"{name}\": [")?;
        for (k, row) in rows.iter().enumerate() {
            out.write_all(if k == 0 { b"[" } else { b", [" })?;
            for (c, &x) in row.iter().enumerate() {
                if c > 0 {
                    out.write_all(b", ")?;
                }
                x.write_shortest(&mut *out)?;
            }
            out.write_all(b"]")?;
        }
        out.write_all(b"]")
    }
    let mut out = std::io::BufWriter::new(out);
    out.write_all(b"{")?;
    arrays(&mut out, "positions", &mesh.positions)?;
    out.write_all(b",\n ")?;
    arrays(&mut out, "normals", &mesh.normals)?;
    out.write_all(b",\n ")?;
    arrays(&mut out, "uvs", &mesh.uvs)?;
    out.write_all(b",\n \"indices\": [")?;
    for (k, i) in mesh.indices.iter().enumerate() {
        if k > 0 {
            out.write_all(b", ")?;
        }
        write!(out, "{i}")?;
    }
    out.write_all(b"],\n \"patches\": [")?;
    for (k, p) in mesh.patches.iter().enumerate() {
        if k > 0 {
            out.write_all(b", ")?;
        }
        write!(
            out,
            "{{\"first_vertex\": {}, \"vertex_count\": {}, \"first_index\": {}, \"index_count\": {}}}",
            p.first_vertex, p.vertex_count, p.first_index, p.index_count
        )?;
    }
    out.write_all(b"]}\n")?;
    out.flush()
}
