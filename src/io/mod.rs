//! Readers and writers: the JSON batch format, JSON and NPY results; BPT
//! and JSON patches, OBJ, glTF and JSON meshes.

mod bpt;
mod glb;
pub(crate) mod json;
mod npy;
mod npy_stream;
mod obj;
mod output;
pub(crate) mod patches_json;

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
pub use npy_stream::{NpyCurves, NpyHeader, NpyWriter};
pub use obj::{write_mesh_json, write_obj};
pub use output::{persist, write_outputs, Finished, OutputFile, WriteContents};
pub use patches_json::{parse_patches_json, read_patches_json};

use std::io::Write;

/// The most bytes [`read_input`] takes from one text input (scene, patch
/// and BPT files, `-`): far past any model, and a bound on what a device
/// such as `/dev/zero` or an endless pipe named by mistake can take.
pub const MAX_TEXT_INPUT_BYTES: u64 = 1 << 30;

/// All the bytes of the file `path` (`-`: standard input), refused past
/// `limit` bytes rather than read until memory runs out.
///
/// ```
/// # use gputess::io::read_input;
/// let err = read_input(std::path::Path::new("/dev/zero"), 1 << 10).unwrap_err();
/// assert_eq!(err.to_string(), "/dev/zero: larger than 1 KiB, the most read from one input");
/// ```
///
/// # Errors
/// [`crate::Error::Io`] naming the path: unreadable, or over `limit`.
pub fn read_input(path: &std::path::Path, limit: u64) -> Result<Vec<u8>, crate::Error> {
    use std::io::Read;
    let shown = path.display();
    let too_large = || {
        crate::Error::io(
            &shown,
            format!(
                "larger than {}, the most read from one input",
                binary_size(limit)
            ),
        )
    };
    let mut bytes = Vec::new();
    let source: Box<dyn Read> = if path == std::path::Path::new("-") {
        Box::new(std::io::stdin().lock())
    } else {
        let file = std::fs::File::open(path).map_err(|e| crate::Error::io(&shown, e))?;
        // A regular file says its size: one past the limit is refused
        // unread, and the rest is read into one allocation (growing by
        // doubling would need half as much again).
        if let Ok(meta) = file.metadata() {
            if meta.is_file() {
                if meta.len() > limit {
                    return Err(too_large());
                }
                bytes.reserve_exact(usize::try_from(meta.len()).unwrap_or(0).saturating_add(1));
            }
        }
        Box::new(file)
    };
    // One byte past the limit tells a file of exactly `limit` bytes from a
    // longer one.
    source
        .take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| crate::Error::io(&shown, e))?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
}

/// The text of a file, or of standard input for `-`, of at most
/// [`MAX_TEXT_INPUT_BYTES`].
///
/// # Errors
/// [`crate::Error::Io`] naming the path: unreadable, too large or not UTF-8.
pub fn read_text(path: &std::path::Path) -> Result<String, crate::Error> {
    let bytes = read_input(path, MAX_TEXT_INPUT_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        crate::Error::io(
            path.display(),
            format!("not UTF-8 text (byte {at} is not valid UTF-8)"),
        )
    })
}

/// `n` bytes in the largest binary unit that holds it exactly (`1 GiB`,
/// `1536 KiB`, `100 bytes`).
fn binary_size(n: u64) -> String {
    let units = ["GiB", "MiB", "KiB"];
    for (shift, unit) in [30, 20, 10].into_iter().zip(units) {
        if n >= 1 << shift && n.is_multiple_of(1 << shift) {
            return format!("{} {unit}", n >> shift);
        }
    }
    format!("{n} bytes")
}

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
    /// Writes `values` as little-endian bytes (in place on little-endian
    /// machines, converted in blocks elsewhere).
    ///
    /// # Errors
    /// The writer's error.
    fn write_le(values: &[Self], out: &mut impl Write) -> std::io::Result<()>;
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
            fn write_le(values: &[Self], out: &mut impl Write) -> std::io::Result<()> {
                if cfg!(target_endian = "little") {
                    return out.write_all(bytemuck::cast_slice(values));
                }
                let mut block = Vec::with_capacity(8192 * std::mem::size_of::<Self>());
                for chunk in values.chunks(8192) {
                    block.clear();
                    block.extend(chunk.iter().flat_map(|x| x.to_le_bytes()));
                    out.write_all(&block)?;
                }
                Ok(())
            }
        }
    };
}

impl_scalar!(f32, "<f4");
impl_scalar!(f64, "<f8");

/// Copies of `good` with one to three random mutations each (a byte
/// flipped, a header character inserted, the file cut), from a fixed
/// seed: the fuzz-style inputs of the readers' tests.
#[cfg(test)]
pub(crate) fn mutated_copies(good: &[u8], seed: u64, count: usize) -> Vec<Vec<u8>> {
    let mut state = seed;
    let mut next = move |n: usize| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as usize % n.max(1)
    };
    (0..count)
        .map(|_| {
            let mut bytes = good.to_vec();
            for _ in 0..1 + next(3) {
                let at = next(bytes.len() + 1);
                match next(3) {
                    0 if at < bytes.len() => bytes[at] = next(256) as u8,
                    1 => bytes.insert(at, b"(,)'<4f2"[next(8)]),
                    _ => bytes.truncate(at),
                }
            }
            bytes
        })
        .collect()
}
