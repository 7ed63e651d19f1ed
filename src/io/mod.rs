//! Readers and writers: the JSON batch format, JSON and NPY results.

mod json;
mod npy;

pub use json::{parse_batch, read_batch, write_json, JsonBatch};
pub use npy::write_npy;

use crate::error::Error;
use std::io::Write;
use std::path::Path;

/// A scalar the writers know how to print and store.
pub trait Scalar: Copy {
    /// The NPY `descr` of this type (`<f4`, `<f8`).
    const NPY_DESCR: &'static str;
    /// Appends the shortest decimal that reads back to exactly this value.
    fn write_shortest(self, out: &mut Vec<u8>);
    /// Appends the little-endian bytes.
    fn write_le(self, out: &mut Vec<u8>);
}

impl Scalar for f32 {
    const NPY_DESCR: &'static str = "<f4";
    fn write_shortest(self, out: &mut Vec<u8>) {
        out.extend_from_slice(ryu::Buffer::new().format_finite(self).as_bytes());
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Scalar for f64 {
    const NPY_DESCR: &'static str = "<f8";
    fn write_shortest(self, out: &mut Vec<u8>) {
        out.extend_from_slice(ryu::Buffer::new().format_finite(self).as_bytes());
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Writes `bytes` to `path` (or standard output for `-`) all at once,
/// through a temporary file renamed into place, so a failure leaves no
/// partial output.
///
/// # Errors
/// [`Error::Io`] naming the path.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    if path == Path::new("-") {
        let mut stdout = std::io::stdout().lock();
        return stdout
            .write_all(bytes)
            .and_then(|()| stdout.flush())
            .map_err(|e| Error::io("standard output", e));
    }
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".partial");
    let temporary = std::path::PathBuf::from(temporary);
    std::fs::write(&temporary, bytes)
        .and_then(|()| std::fs::rename(&temporary, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&temporary);
            Error::io(path.display(), e)
        })
}
