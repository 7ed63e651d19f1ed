//! Readers and writers: the JSON batch format, JSON and NPY results; BPT
//! and JSON patches, OBJ, glTF and JSON meshes.

mod bpt;
mod glb;
pub(crate) mod json;
mod npy;
mod obj;
mod patches_json;

pub use bpt::{parse_bpt, read_bpt};

/// The Utah teapot's 32 bicubic patches in BPT (Newell's control points),
/// embedded: `parse_bpt(TEAPOT_BPT)` never fails.
pub const TEAPOT_BPT: &str = include_str!("../../data/teapot.bpt");
pub use glb::{check_glb, write_glb};
pub use json::{
    json_error, merge_groups, parse_batch, parse_batch_reader, read_batch, write_json, CurveGroup,
    JsonBatch,
};
pub use npy::{bytes_npy, check_npy, check_npy_batch, points_npy, read_points_npy, write_npy};
pub use obj::{write_mesh_json, write_obj};
pub use patches_json::{parse_patches_json, read_patches_json};

use crate::error::Error;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A scalar the writers know how to print and store.
pub trait Scalar: crate::eval::OutputScalar {
    /// The NPY `descr` of this type (`<f4`, `<f8`).
    const NPY_DESCR: &'static str;
    /// Writes the shortest decimal that reads back to exactly this value;
    /// refuses a non-finite value (JSON has no number for it).
    ///
    /// # Errors
    /// [`std::io::ErrorKind::InvalidData`] for NaN or infinity, else the
    /// writer's error.
    fn write_shortest(self, out: &mut impl Write) -> std::io::Result<()>;
    /// The little-endian bytes.
    fn to_le(self) -> impl AsRef<[u8]>;
}

fn non_finite() -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        "a non-finite value (NaN or infinity) cannot be written",
    )
}

/// Both float types print through ryu and store little-endian bytes.
macro_rules! impl_scalar {
    ($t:ty, $descr:literal) => {
        impl Scalar for $t {
            const NPY_DESCR: &'static str = $descr;
            fn write_shortest(self, out: &mut impl Write) -> std::io::Result<()> {
                if !self.is_finite() {
                    return Err(non_finite());
                }
                out.write_all(ryu::Buffer::new().format_finite(self).as_bytes())
            }
            fn to_le(self) -> impl AsRef<[u8]> {
                self.to_le_bytes()
            }
        }
    };
}

impl_scalar!(f32, "<f4");
impl_scalar!(f64, "<f8");

/// Writes each `(path, contents)` through a temporary file beside it,
/// renamed into place only when every file was written, so that a failure
/// leaves none of them (all files or none). `-` is standard output, and a
/// path that names something other than a regular file (a device such as
/// `/dev/null`, a pipe) is written directly; a symbolic link is followed,
/// so its target is replaced, not the link.
///
/// ```
/// use gputess::io::write_outputs;
/// use std::io::Write;
/// let dir = std::env::temp_dir().join(format!("gputess-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
/// write_outputs(&mut [
///     (a.as_path(), &mut |w: &mut dyn Write| w.write_all(b"one") as std::io::Result<()>),
///     (b.as_path(), &mut |w: &mut dyn Write| w.write_all(b"two")),
/// ])?;
/// assert_eq!(std::fs::read(&b).unwrap(), b"two");
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Io`] naming the path that failed.
pub fn write_outputs(outputs: &mut [(&Path, &mut WriteContents<'_>)]) -> Result<(), Error> {
    // (temporary file, final path) of every output written so far.
    let mut written: Vec<(PathBuf, PathBuf)> = Vec::with_capacity(outputs.len());
    let cleanup = |written: &[(PathBuf, PathBuf)]| {
        for (temporary, _) in written {
            let _ = std::fs::remove_file(temporary);
        }
    };
    for (path, contents) in outputs.iter_mut() {
        let path: &Path = path;
        let fail = |e: std::io::Error, written: &[(PathBuf, PathBuf)]| {
            cleanup(written);
            Error::io(path.display(), e)
        };
        if path == Path::new("-") {
            let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
            contents(&mut stdout)
                .and_then(|()| stdout.flush())
                .map_err(|e| fail(e, &written))?;
            continue;
        }
        let target = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        if std::fs::metadata(&target).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
            let result = std::fs::OpenOptions::new()
                .write(true)
                .open(&target)
                .and_then(|file| {
                    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
                    contents(&mut out)?;
                    out.flush()
                });
            result.map_err(|e| fail(e, &written))?;
            continue;
        }
        // An existing file keeps its permissions, and a read-only one is
        // not replaced (as writing to it in place would fail).
        let existing = std::fs::metadata(&target)
            .ok()
            .filter(std::fs::Metadata::is_file);
        if existing
            .as_ref()
            .is_some_and(|m| m.permissions().readonly())
        {
            let denied = std::io::Error::new(
                std::io::ErrorKind::PermissionDenied,
                "the file is read-only; not replaced",
            );
            return Err(fail(denied, &written));
        }
        let (temporary, file) = create_temporary(&target).map_err(|e| fail(e, &written))?;
        if let Some(m) = &existing {
            if let Err(e) = file.set_permissions(m.permissions()) {
                let _ = std::fs::remove_file(&temporary);
                return Err(fail(e, &written));
            }
        }
        written.push((temporary, target));
        let result = (|| {
            let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
            contents(&mut out)?;
            out.into_inner().map_err(|e| e.into_error())?.sync_data()
        })();
        result.map_err(|e| fail(e, &written))?;
    }
    for (k, (temporary, target)) in written.iter().enumerate() {
        if let Err(e) = std::fs::rename(temporary, target) {
            // Take back the files already in place: all or none.
            for (_, done) in &written[..k] {
                let _ = std::fs::remove_file(done);
            }
            cleanup(&written[k..]);
            return Err(Error::io(target.display(), e));
        }
    }
    Ok(())
}

/// A new file beside `target`, named `.NAME.PID-K.partial` with the first
/// `K` not taken, so that it never replaces a file of the user's nor
/// another run's.
fn create_temporary(target: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    for k in 0.. {
        let temporary =
            target.with_file_name(format!(".{name}.{}-{k}.partial", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temporary)
        {
            Ok(file) => return Ok((temporary, file)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && k < 1000 => continue,
            Err(e) => return Err(e),
        }
    }
    unreachable!("the loop returns")
}

/// Writes one output's contents to the stream it is given.
pub type WriteContents<'a> = dyn FnMut(&mut dyn Write) -> std::io::Result<()> + 'a;
