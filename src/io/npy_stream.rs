//! NPY arrays read and written chunk by chunk, for batches larger than
//! memory: control points of shape `(curves, points, dimension)` with
//! optional weights `(curves, points)` in, samples out.

use std::io::{Read, Write};
use std::path::Path;

use super::output::{Finished, OutputFile};
use super::Scalar;
use crate::batch::{CurveBatch, Sampling};
use crate::error::Error;

/// The header of an NPY file (format 1.0, 2.0 or 3.0) holding a C-order
/// little-endian array of `f4` or `f8`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyHeader {
    /// Bytes per value: 4 (`<f4`) or 8 (`<f8`).
    pub width: usize,
    /// The array's shape.
    pub shape: Vec<usize>,
    /// Where the data starts: the header's length.
    pub data_offset: usize,
}

impl NpyHeader {
    /// Parses the header at the start of `bytes` (at least the whole
    /// header; the data may follow). `shown` names the file in errors.
    ///
    /// ```
    /// let npy = gputess::io::points_npy(&[[1.0, 2.0], [3.0, 4.0]]);
    /// let header = gputess::io::NpyHeader::parse(&npy, "p.npy")?;
    /// assert_eq!((header.width, header.shape.as_slice(), header.data_offset), (8, &[2, 2][..], 128));
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Io`] naming the file and what is wrong: no NPY magic, an
    /// unknown version, a truncated header, a dtype other than `<f4` or
    /// `<f8`, Fortran order, a malformed shape.
    pub fn parse(bytes: &[u8], shown: &str) -> Result<Self, Error> {
        let bad = |reason: String| not_usable(shown, reason);
        if bytes.len() < 10 || !bytes.starts_with(b"\x93NUMPY") {
            return Err(bad("not an NPY file (no \\x93NUMPY magic)".into()));
        }
        let (header_len, start) = match bytes[6] {
            1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
            2 | 3 if bytes.len() >= 12 => (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            ),
            v => return Err(bad(format!("NPY format version {v} is not supported"))),
        };
        let header = bytes
            .get(start..start + header_len)
            .and_then(|h| std::str::from_utf8(h).ok())
            .ok_or_else(|| bad("truncated or non-text header".into()))?;
        let fields = parse_header_dict(header).map_err(bad)?;
        let mut descr = None;
        let mut fortran_order = None;
        let mut shape = None;
        for (key, value) in fields {
            let slot = match (key.as_str(), value) {
                ("descr", HeaderValue::Text(text)) => descr.replace(text).is_some(),
                ("fortran_order", HeaderValue::Bool(order)) => {
                    fortran_order.replace(order).is_some()
                }
                ("shape", HeaderValue::Shape(dims)) => shape.replace(dims).is_some(),
                ("descr", HeaderValue::Other(text)) => {
                    return Err(bad(format!(
                        "dtype {text} is a structured dtype; control points need a plain float array of shape (curves, points, dimension), little-endian f8 or f4"
                    )))
                }
                ("descr" | "fortran_order" | "shape", _) => {
                    return Err(bad(format!("'{key}' has a value of the wrong type")))
                }
                (other, _) => return Err(bad(format!("unexpected key '{other}' in the header"))),
            };
            if slot {
                return Err(bad(format!("key '{key}' appears twice in the header")));
            }
        }
        let (Some(descr), Some(fortran_order), Some(shape)) = (descr, fortran_order, shape) else {
            return Err(bad(
                "the header needs the keys 'descr', 'fortran_order' and 'shape'".into(),
            ));
        };
        // '=' and no prefix mean the writer's native order, little-endian
        // on every machine this runs on when `cfg!(target_endian)` says so.
        let native = cfg!(target_endian = "little");
        let width = match descr.as_str() {
            "<f8" => 8,
            "<f4" => 4,
            "=f8" | "f8" if native => 8,
            "=f4" | "f4" if native => 4,
            other => {
                return Err(bad(format!(
                    "dtype '{other}' is not little-endian f8 or f4 ('<f8', '<f4'); convert with array.astype('<f8')"
                )))
            }
        };
        if fortran_order {
            return Err(bad(
                "Fortran-order arrays are not supported; save in C order (numpy.ascontiguousarray)"
                    .into(),
            ));
        }
        Ok(NpyHeader {
            width,
            shape,
            data_offset: start + header_len,
        })
    }

    /// The number of data bytes the shape needs, or `None` on overflow.
    #[must_use]
    pub fn data_bytes(&self) -> Option<u64> {
        self.shape.iter().try_fold(self.width as u64, |n, &d| {
            n.checked_mul(u64::try_from(d).ok()?)
        })
    }
}

/// A value of the header dictionary.
#[derive(Debug)]
enum HeaderValue {
    Text(String),
    Bool(bool),
    Shape(Vec<usize>),
    /// Anything else numpy's `descr` may hold (a list, for structured
    /// dtypes), kept as written for the message.
    Other(String),
}

/// Parses the Python literal dictionary of an NPY header: string keys in
/// either quote, string, boolean and tuple-of-integer values, spaces
/// anywhere between tokens, an optional trailing comma, and nothing but
/// spaces after the closing brace.
fn parse_header_dict(text: &str) -> Result<Vec<(String, HeaderValue)>, String> {
    let mut rest = text.trim_start();
    rest = rest
        .strip_prefix('{')
        .ok_or("the header is not a dictionary")?;
    let mut fields = Vec::new();
    loop {
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix('}') {
            if !after.trim().is_empty() {
                return Err("text after the header's closing brace".into());
            }
            return Ok(fields);
        }
        let (key, after) = quoted(rest).ok_or("malformed key in the header")?;
        rest = after
            .trim_start()
            .strip_prefix(':')
            .ok_or("malformed header: no ':' after a key")?
            .trim_start();
        let (value, after) = header_value(rest).map_err(|e| format!("{e} (of the key '{key}')"))?;
        fields.push((key, value));
        rest = after.trim_start();
        if let Some(after) = rest.strip_prefix(',') {
            rest = after;
        } else if !rest.starts_with('}') {
            return Err("malformed header: no ',' between entries".into());
        }
    }
}

/// A string in single or double quotes (no escapes: NPY headers use none)
/// and the text after it.
fn quoted(text: &str) -> Option<(String, &str)> {
    let quote = text.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let body = &text[1..];
    let end = body.find(quote)?;
    Some((body[..end].to_string(), &body[end + 1..]))
}

fn header_value(text: &str) -> Result<(HeaderValue, &str), String> {
    if let Some((string, rest)) = quoted(text) {
        return Ok((HeaderValue::Text(string), rest));
    }
    for (word, value) in [("True", true), ("False", false)] {
        if let Some(rest) = text.strip_prefix(word) {
            return Ok((HeaderValue::Bool(value), rest));
        }
    }
    if let Some(inner) = text.strip_prefix('(') {
        let end = inner.find(')').ok_or("malformed shape")?;
        let dims: Result<Vec<usize>, _> = inner[..end]
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::parse::<usize>)
            .collect();
        let dims = dims.map_err(|_| "malformed shape".to_string())?;
        return Ok((HeaderValue::Shape(dims), &inner[end + 1..]));
    }
    if text.starts_with('[') {
        // A structured dtype's field list: bracketed, possibly nested.
        let mut depth = 0usize;
        for (k, c) in text.char_indices() {
            match c {
                '[' => depth += 1,
                ']' => {
                    depth -= 1;
                    if depth == 0 {
                        return Ok((HeaderValue::Other(text[..=k].to_string()), &text[k + 1..]));
                    }
                }
                _ => {}
            }
        }
    }
    Err("malformed value in the header".into())
}

fn not_usable(shown: &str, reason: String) -> Error {
    Error::Io {
        path: shown.to_string(),
        message: format!("not a usable NPY array: {reason}"),
    }
}

/// The header bytes of an NPY 1.0 file of `descr` values of `shape`,
/// padded so that the data starts at a multiple of 64 bytes.
pub(crate) fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {dims}, }}");
    // Magic (6) + version (2) + length (2) + dict + '\n', padded to 64.
    let padded = (10 + dict.len() + 1).next_multiple_of(64);
    dict.extend(std::iter::repeat_n(' ', padded - 10 - dict.len() - 1));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// One NPY file's values, read in order.
#[derive(Debug)]
struct ValueStream {
    reader: std::io::BufReader<std::fs::File>,
    width: usize,
    shown: String,
    raw: Vec<u8>,
}

impl ValueStream {
    /// Opens `path` and checks that its data is exactly as long as its
    /// shape says.
    fn open(path: &Path) -> Result<(Self, Vec<usize>), Error> {
        let shown = path.display().to_string();
        let fail = |e: std::io::Error| Error::io(&shown, e);
        let mut file = std::fs::File::open(path).map_err(fail)?;
        let length = file.metadata().map_err(fail)?.len();
        // The header is at most 12 + 4 GiB long in format 2.0; real ones
        // are a few hundred bytes. Read the prefix, then the rest if needed.
        let mut prefix = vec![0u8; 12];
        let got = read_up_to(&mut file, &mut prefix).map_err(fail)?;
        prefix.truncate(got);
        let header_end = match prefix.get(6) {
            Some(1) if got >= 10 => 10 + usize::from(u16::from_le_bytes([prefix[8], prefix[9]])),
            Some(2 | 3) if got >= 12 => {
                12 + u32::from_le_bytes([prefix[8], prefix[9], prefix[10], prefix[11]]) as usize
            }
            _ => got,
        };
        if u64::try_from(header_end).is_ok_and(|end| end > length) {
            return Err(not_usable(&shown, "truncated or non-text header".into()));
        }
        if header_end > prefix.len() {
            let already = prefix.len();
            prefix.resize(header_end, 0);
            file.read_exact(&mut prefix[already..]).map_err(fail)?;
        }
        let header = NpyHeader::parse(&prefix, &shown)?;
        let data = length - header.data_offset as u64;
        match header.data_bytes() {
            Some(needed) if needed == data => {}
            Some(needed) => {
                return Err(not_usable(
                    &shown,
                    format!(
                        "shape {:?} needs {needed} bytes of data, the file has {data}",
                        header.shape
                    ),
                ))
            }
            None => return Err(not_usable(&shown, "shape too large".into())),
        }
        // The prefix read may have run past the header into the data.
        let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
        use std::io::Seek;
        reader
            .seek(std::io::SeekFrom::Start(header.data_offset as u64))
            .map_err(fail)?;
        let stream = ValueStream {
            reader,
            width: header.width,
            shown,
            raw: Vec::new(),
        };
        Ok((stream, header.shape))
    }

    /// Reads the next `count` values, as f64, into `out` (replaced).
    fn read(&mut self, count: usize, out: &mut Vec<f64>) -> Result<(), Error> {
        let too_large = || {
            Error::TooLarge(format!(
                "a chunk of {count} values of {} does not fit in memory; choose a smaller --chunk-curves",
                self.shown
            ))
        };
        let bytes = count.checked_mul(self.width).ok_or_else(too_large)?;
        self.raw.clear();
        self.raw.try_reserve_exact(bytes).map_err(|_| too_large())?;
        out.clear();
        out.try_reserve_exact(count).map_err(|_| too_large())?;
        self.raw.resize(bytes, 0);
        self.reader
            .read_exact(&mut self.raw)
            .map_err(|e| Error::io(&self.shown, e))?;
        if self.width == 8 {
            out.extend(
                self.raw
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
            );
        } else {
            out.extend(
                self.raw
                    .chunks_exact(4)
                    .map(|c| f64::from(f32::from_le_bytes(c.try_into().unwrap_or([0; 4])))),
            );
        }
        Ok(())
    }
}

/// Fills `buffer` as far as the reader goes; returns how much it read.
fn read_up_to(reader: &mut impl Read, buffer: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buffer.len() {
        match reader.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Bézier curves from NPY files, read a chunk of curves at a time so that
/// memory stays bounded however many the files hold: control points of
/// shape `(curves, points, dimension)` (`<f8` or `<f4`, C order) and,
/// for rational curves, weights of shape `(curves, points)`.
///
/// ```
/// use gputess::io::NpyCurves;
/// let dir = std::env::temp_dir().join(format!("gputess-npycurves-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("lines.npy");
/// // Two straight lines in 2D: shape (2, 2, 2).
/// let mut npy = gputess::io::NpyWriter::<f64>::create(&path, &[2, 2, 2])?;
/// npy.write(&[0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0])?;
/// gputess::io::persist(vec![npy.finish()?])?;
///
/// let mut curves = NpyCurves::open(&path, None)?;
/// assert_eq!(curves.shape(), (2, 2, 2));
/// let mut batch = gputess::CurveBatch::new();
/// let first = curves.read_chunk(2, gputess::Sampling::Uniform(3), &mut batch)?;
/// assert_eq!((first, batch.len()), (0, 2));
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug)]
pub struct NpyCurves {
    points: ValueStream,
    weights: Option<ValueStream>,
    curves: usize,
    points_per_curve: usize,
    dimension: usize,
    next: usize,
    coords: Vec<f64>,
    weight_values: Vec<f64>,
}

impl NpyCurves {
    /// Opens the control points and, if given, the weights, and checks
    /// their headers and lengths (not yet the values: each chunk is
    /// validated as it is read).
    ///
    /// # Errors
    /// [`Error::Io`] naming the file: unreadable, not a usable NPY array,
    /// points not of rank 3, weights not of shape `(curves, points)`, data
    /// shorter or longer than the shape.
    pub fn open(points: &Path, weights: Option<&Path>) -> Result<Self, Error> {
        let (points_stream, shape) = ValueStream::open(points)?;
        let [curves, points_per_curve, dimension] = shape[..] else {
            return Err(not_usable(
                &points_stream.shown,
                format!("shape {shape:?}: control points need shape (curves, points, dimension)"),
            ));
        };
        let shape_problem = if points_per_curve == 0 {
            Some("curves need at least one control point".to_string())
        } else if points_per_curve > crate::curve::MAX_DEGREE + 1 {
            Some(format!(
                "{points_per_curve} points per curve is degree {}, over the limit of {}",
                points_per_curve - 1,
                crate::curve::MAX_DEGREE
            ))
        } else if !(1..=crate::curve::MAX_DIMENSION).contains(&dimension) {
            Some(format!(
                "control points of dimension {dimension}; 1 to {} are supported",
                crate::curve::MAX_DIMENSION
            ))
        } else {
            None
        };
        if let Some(problem) = shape_problem {
            return Err(not_usable(
                &points_stream.shown,
                format!("shape {shape:?}: {problem}"),
            ));
        }
        let weights = match weights {
            None => None,
            Some(path) => {
                let (stream, shape) = ValueStream::open(path)?;
                if shape[..] != [curves, points_per_curve] {
                    return Err(not_usable(
                        &stream.shown,
                        format!(
                            "shape {shape:?}: weights need shape (curves, points) = ({curves}, {points_per_curve}), one per control point of {}",
                            points_stream.shown
                        ),
                    ));
                }
                Some(stream)
            }
        };
        Ok(NpyCurves {
            points: points_stream,
            weights,
            curves,
            points_per_curve,
            dimension,
            next: 0,
            coords: Vec::new(),
            weight_values: Vec::new(),
        })
    }

    /// `(curves, points per curve, dimension)`.
    #[must_use]
    pub fn shape(&self) -> (usize, usize, usize) {
        (self.curves, self.points_per_curve, self.dimension)
    }

    /// The curves not yet read.
    #[must_use]
    pub fn remaining(&self) -> usize {
        self.curves - self.next
    }

    /// Replaces `batch`'s contents with the next `count` curves (fewer at
    /// the end), each sampled by `sampling`; returns the file index of the
    /// first.
    ///
    /// # Errors
    /// [`Error::InvalidCurve`] naming the curve by its index in the file
    /// (NaN or infinite coordinates, weights that are not positive, a
    /// degree or dimension over the limits); [`Error::Io`] for a read
    /// that fails.
    pub fn read_chunk(
        &mut self,
        count: usize,
        sampling: Sampling<'_>,
        batch: &mut CurveBatch,
    ) -> Result<usize, Error> {
        let first = self.next;
        let count = count.min(self.remaining());
        let per_curve = self.points_per_curve * self.dimension;
        self.points.read(count * per_curve, &mut self.coords)?;
        if let Some(weights) = &mut self.weights {
            weights.read(count * self.points_per_curve, &mut self.weight_values)?;
        }
        batch.clear();
        batch.try_reserve(count, count * per_curve)?;
        for k in 0..count {
            let coords = &self.coords[k * per_curve..(k + 1) * per_curve];
            let weights = self.weights.as_ref().map(|_| {
                &self.weight_values[k * self.points_per_curve..(k + 1) * self.points_per_curve]
            });
            batch
                .push_flat(self.dimension, coords, weights, sampling)
                .map_err(|e| match e {
                    Error::InvalidCurve { curve, problem } => Error::curve(first + curve, problem),
                    other => other,
                })?;
        }
        self.next += count;
        Ok(first)
    }
}

/// An NPY file of `S` values written in order, in pieces, through an
/// [`OutputFile`] (whole or not at all): the shape is fixed up front and
/// [`NpyWriter::finish`] refuses a file with fewer or more values.
#[derive(Debug)]
pub struct NpyWriter<S> {
    out: OutputFile,
    expected: u64,
    written: u64,
    _values: std::marker::PhantomData<S>,
}

impl<S: Scalar> NpyWriter<S> {
    /// Opens `path` and writes the header of an array of `shape`.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path.
    pub fn create(path: &Path, shape: &[usize]) -> Result<Self, Error> {
        let mut out = OutputFile::create(path)?;
        out.write_all(&npy_header(S::NPY_DESCR, shape))
            .map_err(|e| Error::io(out.shown(), e))?;
        Ok(NpyWriter {
            out,
            expected: shape.iter().map(|&d| d as u64).product(),
            written: 0,
            _values: std::marker::PhantomData,
        })
    }

    /// Appends `values` (little-endian).
    ///
    /// # Errors
    /// [`Error::Io`] naming the path: the writer's error, or more values
    /// than the shape holds.
    pub fn write(&mut self, values: &[S]) -> Result<(), Error> {
        self.written += values.len() as u64;
        if self.written > self.expected {
            return Err(Error::io(
                self.out.shown(),
                format!("more values than the shape's {}", self.expected),
            ));
        }
        S::write_le(values, &mut self.out).map_err(|e| Error::io(self.out.shown(), e))
    }

    /// Checks the count and flushes, ready for [`super::persist`].
    ///
    /// # Errors
    /// [`Error::Io`] naming the path: fewer values than the shape holds, or
    /// the writer's error.
    pub fn finish(self) -> Result<Finished, Error> {
        if self.written != self.expected {
            return Err(Error::io(
                self.out.shown(),
                format!(
                    "{} values written of the shape's {}",
                    self.written, self.expected
                ),
            ));
        }
        self.out.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("gputess-npystream-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn headers_round_trip_for_every_rank() {
        for shape in [
            vec![0],
            vec![7],
            vec![3, 4],
            vec![2, 5, 3],
            vec![1, 1, 1, 1],
        ] {
            let header = npy_header("<f4", &shape);
            assert_eq!(header.len() % 64, 0, "{shape:?}");
            let parsed = NpyHeader::parse(&header, "h.npy").unwrap();
            assert_eq!(parsed.shape, shape);
            assert_eq!((parsed.width, parsed.data_offset), (4, header.len()));
        }
    }

    /// A value the reader cannot take is named by its key.
    #[test]
    fn a_malformed_header_value_names_its_key() {
        let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 4, 2), 'foo': 1, }";
        let mut header = b"\x93NUMPY\x01\x00".to_vec();
        let padded = format!("{dict:<117}\n");
        header.extend_from_slice(&(padded.len() as u16).to_le_bytes());
        header.extend_from_slice(padded.as_bytes());
        let message = NpyHeader::parse(&header, "h.npy").unwrap_err().to_string();
        assert!(
            message.contains("malformed value in the header (of the key 'foo')"),
            "{message}"
        );
    }

    /// Written in pieces, read back in other pieces: the same values, and
    /// a count that does not match the shape is refused.
    #[test]
    fn writer_and_reader_agree_in_any_chunking() {
        let dir = temp_dir("roundtrip");
        let path = dir.join("c.npy");
        let values: Vec<f64> = (0..7 * 3 * 2).map(|k| f64::from(k) * 0.25 - 3.0).collect();
        let mut out = NpyWriter::<f64>::create(&path, &[7, 3, 2]).unwrap();
        for piece in values.chunks(5) {
            out.write(piece).unwrap();
        }
        super::super::persist(vec![out.finish().unwrap()]).unwrap();
        let mut curves = NpyCurves::open(&path, None).unwrap();
        assert_eq!(curves.shape(), (7, 3, 2));
        let mut batch = CurveBatch::new();
        let mut read = Vec::new();
        while curves.remaining() > 0 {
            let first = curves
                .read_chunk(3, Sampling::Uniform(2), &mut batch)
                .unwrap();
            assert_eq!(first % 3, 0);
            for i in 0..batch.len() {
                read.extend_from_slice(batch.curve(i).coords());
            }
        }
        assert_eq!(read, values);

        let short = dir.join("short.npy");
        let mut out = NpyWriter::<f32>::create(&short, &[2, 2]).unwrap();
        out.write(&[1.0, 2.0, 3.0]).unwrap();
        assert!(out
            .finish()
            .unwrap_err()
            .to_string()
            .contains("3 values written of the shape's 4"));
        let mut out = NpyWriter::<f32>::create(&short, &[1]).unwrap();
        assert!(out.write(&[1.0, 2.0]).is_err());
        drop(out);
        assert!(!short.exists(), "an unfinished writer leaves nothing");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary files remain");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Mutated files (bytes flipped, inserted, cut) open and read as
    /// curves, or give a typed error naming the file: never a panic.
    #[test]
    fn mutated_files_are_read_or_refused() {
        let dir = temp_dir("mutated");
        let path = dir.join("m.npy");
        let values: Vec<u8> = (0..4 * 3 * 2)
            .flat_map(|k| (f64::from(k) / 7.0).to_le_bytes())
            .collect();
        let mut good = npy_header("<f8", &[4, 3, 2]);
        good.extend_from_slice(&values);
        let mut batch = CurveBatch::new();
        for bytes in crate::io::mutated_copies(&good, 5, 3000) {
            std::fs::write(&path, &bytes).unwrap();
            match NpyCurves::open(&path, None) {
                Ok(mut curves) => {
                    while curves.remaining() > 0 {
                        if let Err(e) = curves.read_chunk(2, Sampling::Uniform(3), &mut batch) {
                            assert!(e.to_string().starts_with("curve "), "{e}");
                            break;
                        }
                    }
                }
                Err(e) => assert!(e.to_string().contains("m.npy"), "{e}"),
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
