//! The BPT text format of Bézier patch collections (the Utah teapot's
//! usual form):
//!
//! ```text
//! <number of patches>
//! <degree u> <degree v>        for each patch
//! x y z                        (degree u + 1) (degree v + 1) lines: rows
//! ...                          in v, each of degree u + 1 points in u
//! ```
//!
//! Blank lines are ignored. Every problem is reported with its line.

use std::io::{BufRead, Read};
use std::path::Path;

use crate::error::{Error, PatchError};
use crate::surface::{BezierPatch, MAX_PATCH_DEGREE};

/// Parses a BPT document.
///
/// ```
/// let text = "1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 1\n";
/// let patches = gputess::io::parse_bpt(text)?;
/// assert_eq!(patches[0].eval(0.5, 0.5).z, 0.25);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Parse`] naming the line for a missing or malformed count,
/// degree or point, or a file that ends early; [`Error::InvalidPatch`]
/// naming the patch for a degree over [`MAX_PATCH_DEGREE`] or a
/// non-finite coordinate.
pub fn parse_bpt(text: &str) -> Result<Vec<BezierPatch>, Error> {
    read_bpt_from(text.as_bytes())
}

/// Reads a BPT file, or standard input for `-`, line by line.
///
/// # Errors
/// [`Error::Io`] naming the path, else as [`parse_bpt`].
pub fn read_bpt(path: &Path) -> Result<Vec<BezierPatch>, Error> {
    let stdin = path == Path::new("-");
    let name = if stdin {
        "standard input".to_string()
    } else {
        path.display().to_string()
    };
    let result = if stdin {
        read_bpt_from(std::io::stdin().lock())
    } else {
        let file = std::fs::File::open(path).map_err(|e| Error::io(&name, e))?;
        read_bpt_from(std::io::BufReader::new(file))
    };
    result.map_err(|e| match e {
        Error::Io { message, .. } => Error::Io {
            path: name,
            message,
        },
        other => other,
    })
}

/// The longest line the reader takes, in bytes.
const MAX_LINE: usize = 4096;

/// Non-blank lines with their 1-based numbers.
struct Lines<R> {
    reader: R,
    number: usize,
    buffer: String,
}

impl<R: BufRead> Lines<R> {
    /// The next non-blank line's fields, or `None` at the end.
    fn next(&mut self) -> Result<Option<Vec<String>>, Error> {
        loop {
            self.buffer.clear();
            // At most one line of MAX_LINE bytes is held: a file without
            // newlines (/dev/zero) is refused, not read whole.
            let read = (&mut self.reader)
                .take(MAX_LINE as u64 + 1)
                .read_line(&mut self.buffer);
            self.number += 1;
            let read = match read {
                Ok(read) => read,
                Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
                    return Err(self.fail("the line is not valid UTF-8 text"))
                }
                Err(e) => return Err(Error::io("the BPT input", e)),
            };
            if read == 0 {
                self.number -= 1;
                return Ok(None);
            }
            if read > MAX_LINE {
                return Err(self.fail(format!("the line is longer than {MAX_LINE} bytes")));
            }
            let fields: Vec<String> = self.buffer.split_whitespace().map(str::to_owned).collect();
            if !fields.is_empty() {
                return Ok(Some(fields));
            }
        }
    }

    fn fail(&self, message: impl Into<String>) -> Error {
        Error::Parse {
            format: "BPT",
            line: self.number.max(1),
            message: message.into(),
        }
    }

    /// The next line, which must hold exactly `count` numbers of type `T`.
    fn numbers<T: std::str::FromStr>(&mut self, count: usize, what: &str) -> Result<Vec<T>, Error> {
        let Some(fields) = self.next()? else {
            self.number += 1;
            return Err(self.fail(format!("the file ends where {what} should be")));
        };
        if fields.len() != count {
            return Err(self.fail(format!(
                "expected {what} ({count} numbers), found {} fields",
                fields.len()
            )));
        }
        fields
            .iter()
            .map(|f| {
                f.parse::<T>().map_err(|_| {
                    let shown: String = f.chars().take(32).collect();
                    self.fail(format!("{shown:?} is not a valid number in {what}"))
                })
            })
            .collect()
    }
}

fn read_bpt_from(reader: impl BufRead) -> Result<Vec<BezierPatch>, Error> {
    let mut lines = Lines {
        reader,
        number: 0,
        buffer: String::new(),
    };
    let count = lines.numbers::<usize>(1, "the number of patches")?[0];
    // Patches are pushed as read: a claimed count costs no memory.
    let mut patches = Vec::new();
    for patch in 0..count {
        let degrees = lines.numbers::<usize>(2, &format!("the degrees of patch {patch}"))?;
        let (n, m) = (degrees[0], degrees[1]);
        if let Some(&degree) = degrees.iter().find(|&&d| d > MAX_PATCH_DEGREE) {
            return Err(Error::InvalidPatch {
                patch,
                problem: PatchError::DegreeTooHigh {
                    degree,
                    max: MAX_PATCH_DEGREE,
                },
            });
        }
        let mut points = Vec::with_capacity((n + 1) * (m + 1));
        for k in 0..(n + 1) * (m + 1) {
            let what = format!("point {k} of patch {patch} (x y z)");
            let p = lines.numbers::<f64>(3, &what)?;
            points.push([p[0], p[1], p[2]]);
        }
        patches.push(
            BezierPatch::new(n, m, points)
                .map_err(|problem| Error::InvalidPatch { patch, problem })?,
        );
    }
    if lines.next()?.is_some() {
        return Err(lines.fail(format!(
            "text after the {count} patches the first line announces"
        )));
    }
    Ok(patches)
}
