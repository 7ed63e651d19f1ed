//! The JSON batch format of `gputess eval` and its JSON output.
//!
//! Input:
//! ```json
//! {"samples": 16,
//!  "curves": [{"points": [[0, 0], [1, 2], [3, 3], [4, 0]]},
//!             {"points": [[1, 0], [1, 1], [0, 1]], "weights": [1, 0.7071067811865476, 1]},
//!             {"points": [[0, 0, 0], [1, 1, 1]], "params": [0, 0.25, 0.5]}]}
//! ```
//!
//! A curve without `type` (or with `"type": "bezier"`) is a Bézier curve.
//! Typed curves ([`TypedCurve`]; angles in radians) are expanded into
//! Bézier pieces as they are read:
//! ```json
//! {"type": "hermite", "points": [[0, 0], [1, 0]], "tangents": [[0, 1], [0, -1]]}
//! {"type": "catmull_rom", "points": [[0, 0], [1, 1], [2, 0]], "alpha": 0.5, "ends": "reflect"}
//! {"type": "circle", "center": [0, 0], "radius": 6}
//! {"type": "arc", "center": [0, 0], "radius": 1, "start": 0, "sweep": 1.5707963267948966}
//! {"type": "ellipse", "center": [0, 0], "radii": [2, 1], "rotation": 0}
//! {"type": "conic", "points": [[0, 0], [1, 1], [2, 0]], "weight": 0.5}
//! ```
//! `alpha` defaults to 0.5, `ends` to `"reflect"` (or `"duplicate"`,
//! `"closed"`), `start` and `rotation` to 0. A field the type does not take
//! is refused by name. For a curve of several pieces `samples` counts per
//! piece (at least 2) and `params` is refused; a curve of one piece (a
//! conic, an arc of at most 90 degrees, a 2-point spline) takes either.
//! [`JsonBatch::groups`] says which pieces belong to which curve of the
//! file, and [`JsonBatch::merge`] joins their results.
//!
//! Output: `{"curves": [{"points": [[x, y], ...], "derivatives": [...]}, ...]}`.

use std::io::{Read, Write};
use std::ops::Range;
use std::path::Path;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;

use super::Scalar;
use crate::batch::CurveBatch;
use crate::curve::catmull_rom::CatmullRomEnds;
use crate::curve::{validate, TypedCurve, MAX_DEGREE, MAX_DIMENSION};
use crate::error::{CurveError, Error};
use crate::eval::{CurveSpan, Evaluated};

/// A parsed batch file: the Bézier pieces of its curves, and which
/// pieces make up which curve of the file.
///
/// ```
/// use gputess::{cpu, io, EvalOptions};
/// let doc = r#"{"samples": 9, "curves": [
///     {"type": "circle", "center": [0, 0], "radius": 6},
///     {"type": "catmull_rom", "points": [[0, 0], [1, 1], [2, 0], [3, 1]]}
/// ]}"#;
/// let parsed = io::parse_batch(doc, None)?;
/// assert_eq!(parsed.batch.len(), 4 + 3); // four quarter arcs, three segments
/// let result = parsed.regroup(cpu::evaluate(&parsed.batch, &EvalOptions::new()))?;
/// assert_eq!(result.span(0).samples, 4 * 8 + 1); // joints counted once
/// assert_eq!(result.span(1).samples, 3 * 8 + 1);
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct JsonBatch {
    /// The validated curves with their sampling: every Bézier piece of
    /// every curve of the file, in order.
    pub batch: CurveBatch,
    /// One entry per curve of the file, in order: which curves of
    /// [`JsonBatch::batch`] are its pieces.
    pub groups: Vec<CurveGroup>,
}

/// One curve of a batch file and the Bézier pieces it became (a plain
/// Bézier curve is a group of one piece).
#[derive(Debug, Clone, PartialEq)]
pub struct CurveGroup {
    /// Its pieces' indices in [`JsonBatch::batch`], never empty.
    pub pieces: Range<usize>,
    /// Its type, one of [`TypedCurve::TYPE_NAMES`].
    pub kind: &'static str,
    /// Its length in closed form, where there is one
    /// ([`TypedCurve::exact_length`]).
    pub exact_length: Option<f64>,
    /// Whether it ends where it starts ([`TypedCurve::is_closed`]).
    pub closed: bool,
}

impl JsonBatch {
    /// The file's curve that batch curve `piece` belongs to; `groups.len()`
    /// for a `piece` past the batch.
    ///
    /// ```
    /// let doc = r#"{"samples": 3, "curves": [{"points": [[0], [1]]},
    ///              {"type": "circle", "center": [0, 0], "radius": 1}]}"#;
    /// let parsed = gputess::io::parse_batch(doc, None)?;
    /// assert_eq!(parsed.batch.len(), 5);
    /// assert_eq!((parsed.group_of_piece(0), parsed.group_of_piece(4)), (0, 1));
    /// # Ok::<(), gputess::Error>(())
    /// ```
    #[must_use]
    pub fn group_of_piece(&self, piece: usize) -> usize {
        self.groups.partition_point(|g| g.pieces.end <= piece)
    }

    /// An error about the batch (whose curves are pieces) restated about
    /// the file's curves: [`Error::InvalidCurve`], [`Error::OutputTooLarge`]
    /// and [`Error::TooManySegments`] get the file's curve index, and a
    /// problem in a curve of several pieces is wrapped in
    /// [`CurveError::InPiece`] naming the piece. Other errors pass through.
    #[must_use]
    pub fn group_error(&self, error: Error) -> Error {
        let group = |piece: usize| {
            self.group_of_piece(piece)
                .min(self.groups.len().saturating_sub(1))
        };
        match error {
            Error::InvalidCurve { curve, problem } if curve < self.batch.len() => {
                let g = group(curve);
                let pieces = &self.groups[g].pieces;
                let problem = if pieces.len() > 1 {
                    CurveError::InPiece {
                        piece: curve - pieces.start,
                        problem: Box::new(problem),
                    }
                } else {
                    problem
                };
                Error::curve(g, problem)
            }
            Error::OutputTooLarge { curve, bytes, cap } if curve < self.batch.len() => {
                Error::OutputTooLarge {
                    curve: group(curve),
                    bytes,
                    cap,
                }
            }
            Error::TooManySegments {
                curve,
                segments,
                cap,
            } if curve < self.batch.len() => Error::TooManySegments {
                curve: group(curve),
                segments,
                cap,
            },
            other => other,
        }
    }

    /// The result of evaluating [`JsonBatch::batch`] with one curve per
    /// group, as [`merge_groups`] makes it.
    #[must_use]
    pub fn merge<S: Copy>(&self, result: Evaluated<S>) -> Evaluated<S> {
        merge_groups(result, &self.groups)
    }

    /// An evaluation's outcome in terms of the file's curves: the result
    /// merged by [`JsonBatch::merge`], an error restated by
    /// [`JsonBatch::group_error`].
    ///
    /// ```
    /// use gputess::{cpu, EvalOptions};
    /// let doc = r#"{"samples": 5, "curves": [{"type": "circle", "center": [0, 0], "radius": 6}]}"#;
    /// let parsed = gputess::io::parse_batch(doc, None)?;
    /// let result = parsed.regroup(cpu::evaluate(&parsed.batch, &EvalOptions::new()))?;
    /// // Four quarters of 5 samples, the three inner joints counted once.
    /// assert_eq!(result.len(), 1);
    /// assert_eq!(result.span(0).samples, 4 * 5 - 3);
    /// # Ok::<(), gputess::Error>(())
    /// ```
    ///
    /// # Errors
    /// The evaluation's error, restated.
    pub fn regroup<S: Copy>(
        &self,
        result: Result<Evaluated<S>, Error>,
    ) -> Result<Evaluated<S>, Error> {
        result
            .map(|r| self.merge(r))
            .map_err(|e| self.group_error(e))
    }

    /// [`crate::io::check_npy_batch`] for the merged result: refuses,
    /// before evaluation, a file whose curves (after merging their pieces)
    /// differ in sample count or dimension.
    ///
    /// # Errors
    /// [`Error::Format`] naming the first file curve that differs from
    /// curve 0.
    pub fn check_npy(&self) -> Result<(), Error> {
        let shape = |g: &CurveGroup| {
            let samples: usize = g.pieces.clone().map(|p| self.batch.samples(p)).sum();
            let joints = g.pieces.len() - 1;
            (
                samples - joints,
                self.batch.curve(g.pieces.start).dimension(),
            )
        };
        let Some(first) = self.groups.first().map(shape) else {
            return Ok(());
        };
        match self.groups.iter().map(shape).position(|s| s != first) {
            None => Ok(()),
            Some(k) => Err(Error::Format {
                format: "NPY",
                reason: format!(
                    "curve {k} differs from curve 0 ({} samples of dimension {}); \
                     an NPY array of shape (curves, samples, dimension) needs every curve to agree (write JSON instead)",
                    first.0, first.1
                ),
            }),
        }
    }
}

/// Merges an evaluation of pieces into one curve per group: each group's
/// pieces' samples one after another, the first sample of every piece
/// after the first dropped (it repeats the joint, the previous piece's
/// last sample), derivatives likewise. An open spline of `s` pieces at
/// `n` samples each gives `s (n - 1) + 1` samples; a closed curve's last
/// sample repeats its first.
///
/// Derivatives stay with respect to each piece's own parameter `t` in
/// `[0, 1]` (at a joint, the earlier piece's); pieces of unequal
/// parameter speed (non-uniform Catmull-Rom) therefore change scale there.
/// The arrays are compacted in place, so nothing is copied beyond the
/// kept values; a result whose groups all have one piece is returned as is.
///
/// # Panics
/// If a group names a curve past `result.len()` (the groups do not belong
/// to this result).
#[must_use]
pub fn merge_groups<S: Copy>(result: Evaluated<S>, groups: &[CurveGroup]) -> Evaluated<S> {
    if groups.iter().all(|g| g.pieces.len() == 1) && groups.len() == result.len() {
        return result;
    }
    let old_spans = result.spans().to_vec();
    let (mut positions, mut derivatives) = result.into_parts();
    let mut spans = Vec::with_capacity(groups.len());
    let mut write = 0;
    for group in groups {
        let offset = write;
        let mut samples = 0;
        let dimension = old_spans[group.pieces.start].dimension;
        for (k, piece) in group.pieces.clone().enumerate() {
            let span = old_spans[piece];
            let skip = usize::from(k > 0).min(span.samples);
            let range = span.offset + skip * span.dimension..span.range().end;
            let len = range.len();
            // The write position never passes the read position (samples
            // are only dropped), so moving forward in place is safe.
            positions.copy_within(range.clone(), write);
            if let Some(d) = derivatives.as_mut() {
                d.copy_within(range, write);
            }
            write += len;
            samples += span.samples - skip;
        }
        spans.push(CurveSpan {
            offset,
            samples,
            dimension,
        });
    }
    positions.truncate(write);
    if let Some(d) = derivatives.as_mut() {
        d.truncate(write);
    }
    Evaluated::from_spans(spans, positions, derivatives)
}

/// Parses a batch document. `default_samples` (the CLI's `--samples`)
/// replaces the document's top-level `samples`; a curve's own `samples` or
/// `params` take precedence over both.
///
/// The document is parsed straight into the batch's flat arrays, and each
/// curve is validated as soon as its object has been read, so memory stays
/// near the size of the numbers themselves (a typed curve's few values are
/// collected first, then replaced by its pieces). Errors name the file's
/// curve (see [`JsonBatch::group_error`] for errors about pieces).
///
/// ```
/// let doc = r#"{"samples": 4, "curves": [{"points": [[0, 0], [1, 1]]}]}"#;
/// let parsed = gputess::io::parse_batch(doc, None)?;
/// assert_eq!(parsed.batch.total_points(), 4);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Json`] with line and column for malformed JSON or wrong types;
/// [`Error::InvalidCurve`] naming the curve for invalid data.
pub fn parse_batch(text: &str, default_samples: Option<u32>) -> Result<JsonBatch, Error> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    parse_from(&mut deserializer, default_samples)
}

/// Reads and parses a batch file, or standard input for `-`, streaming:
/// the text is never held in memory whole.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, else as [`parse_batch`].
pub fn read_batch(path: &Path, default_samples: Option<u32>) -> Result<JsonBatch, Error> {
    let name = if path == Path::new("-") {
        "standard input".to_string()
    } else {
        path.display().to_string()
    };
    let reader: Box<dyn Read> = if path == Path::new("-") {
        Box::new(std::io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(path).map_err(|e| Error::io(&name, e))?)
    };
    parse_batch_reader(reader, default_samples).map_err(|e| match e {
        Error::Io {
            path: unnamed,
            message,
        } if unnamed == READER => Error::Io {
            path: name,
            message,
        },
        other => other,
    })
}

/// What [`parse_batch_reader`]'s read errors name as their path.
const READER: &str = "the input";

/// Parses a batch document from a stream (buffered here), as
/// [`parse_batch`] does from text: the same result for the same bytes.
///
/// # Errors
/// As [`parse_batch`], and [`Error::Io`] when reading fails.
pub fn parse_batch_reader(
    reader: impl Read,
    default_samples: Option<u32>,
) -> Result<JsonBatch, Error> {
    let mut deserializer =
        serde_json::Deserializer::from_reader(std::io::BufReader::with_capacity(1 << 16, reader));
    parse_from(&mut deserializer, default_samples)
}

fn parse_from<'de, R: serde_json::de::Read<'de>>(
    deserializer: &mut serde_json::Deserializer<R>,
    default_samples: Option<u32>,
) -> Result<JsonBatch, Error> {
    let mut builder = Builder::default();
    let parsed = DocumentSeed(&mut builder)
        .deserialize(&mut *deserializer)
        .and_then(|()| deserializer.end());
    if let Err(e) = parsed {
        // A typed error found while reading comes first; the parser's own
        // error only carries its text. Read errors name the stream
        // generically here; `read_batch` names the file.
        if e.is_io() {
            return Err(Error::io(READER, e));
        }
        if let Some(typed) = builder.error.take() {
            return Err(typed);
        }
        let mut error = json_error(&e);
        if let (Error::Json { message, .. }, Some(context)) = (&mut error, &builder.parse_context) {
            *message = format!("{context}: {message}");
        }
        return Err(error);
    }
    builder.finish(default_samples)
}

/// The parser's error with its position; the message drops serde's own
/// "at line L column C" (the position is given already) and is cut short
/// when it quotes a long piece of the input.
pub fn json_error(e: &serde_json::Error) -> Error {
    const LONGEST: usize = 160;
    let mut message = e.to_string();
    if let Some(at) = message.rfind(" at line ") {
        message.truncate(at);
    }
    // Control characters quoted from the input (escape sequences among
    // them) are shown escaped, not sent to the terminal.
    if message.chars().any(char::is_control) {
        message = message
            .chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_default().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect();
    }
    if message.len() > LONGEST {
        let mut cut = LONGEST;
        while !message.is_char_boundary(cut) {
            cut -= 1;
        }
        message.truncate(cut);
        message.push_str("...");
    }
    Error::Json {
        line: e.line(),
        column: e.column(),
        message,
    }
}

/// Parses `text` as a `T`, and on failure names where in the document
/// it went wrong (`curves[0].color: invalid type: ...`) as well as the
/// line and column: a wrong type deep in a scene is found by its path.
///
/// # Errors
/// [`Error::Json`], as [`json_error`], its message led by the path.
pub(crate) fn from_str_at_path<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, Error> {
    read_at_path(serde_json::Deserializer::from_str(text), |e| json_error(&e))
}

/// [`from_str_at_path`] for any source of JSON text: the whole text is
/// one `T` (trailing characters are refused, as by `serde_json::from_str`),
/// and a read error becomes `on_io(e)`.
///
/// # Errors
/// [`Error::Json`] led by the path; `on_io`'s error for a failed read.
pub(crate) fn read_at_path<'de, R, T>(
    mut deserializer: serde_json::Deserializer<R>,
    on_io: impl Fn(serde_json::Error) -> Error,
) -> Result<T, Error>
where
    R: serde_json::de::Read<'de>,
    T: serde::de::DeserializeOwned,
{
    let value = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        if e.inner().is_io() {
            on_io(e.into_inner())
        } else {
            json_error_at_path(&e)
        }
    })?;
    deserializer
        .end()
        .map_err(|e| if e.is_io() { on_io(e) } else { json_error(&e) })?;
    Ok(value)
}

/// Deserialises the JSON value `value` as a `T`. A value of the wrong type
/// is an [`Error::InvalidScene`] whose item is `root` followed by the
/// path within `value` (`view.fov`, `surfaces[1].patches[0].points`): a
/// parsed value has no line or column to give.
///
/// # Errors
/// [`Error::InvalidScene`], as above.
pub(crate) fn from_value_at_path<'de, D, T>(value: D, root: &str) -> Result<T, Error>
where
    D: serde::Deserializer<'de, Error = serde_json::Error>,
    T: serde::de::Deserialize<'de>,
{
    serde_path_to_error::deserialize(value).map_err(|e| {
        let reason = e.inner().to_string();
        let path = path_text(e.path(), &reason);
        let item = if path.is_empty() || path.starts_with('[') {
            format!("{root}{path}")
        } else {
            format!("{root}.{path}")
        };
        Error::InvalidScene { item, reason }
    })
}

/// [`json_error`] for an error found at a path of the document.
pub(crate) fn json_error_at_path(e: &serde_path_to_error::Error<serde_json::Error>) -> Error {
    let mut error = json_error(e.inner());
    if let Error::Json { message, .. } = &mut error {
        let path = path_text(e.path(), message);
        if !path.is_empty() {
            *message = format!("{path}: {message}");
        }
    }
    error
}

/// The path of an error as `curves[0].color` (empty for the document
/// itself), for a `message` about it: up to the first step that has no
/// name (an error between values, such as a trailing comma), and without
/// the last key where the message names that key already (an unknown
/// field).
fn path_text(path: &serde_path_to_error::Path, message: &str) -> String {
    use serde_path_to_error::Segment;
    let segments: Vec<&Segment> = path.iter().collect();
    let mut segments = segments.as_slice();
    if message.starts_with("unknown field") {
        if let Some((Segment::Map { .. }, rest)) = segments.split_last() {
            segments = rest;
        }
    }
    let mut text = String::new();
    for segment in segments {
        match segment {
            Segment::Seq { index } => text.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !text.is_empty() {
                    text.push('.');
                }
                text.push_str(key);
            }
            Segment::Unknown => break,
        }
    }
    text
}

/// How a curve read from the document is sampled.
#[derive(Debug, Clone, Copy)]
enum PendingSampling {
    /// Its own `samples` (not yet checked).
    Own(i64),
    /// Its `params`, at `offset..offset + len` of the parameter array.
    Params { offset: usize, len: usize },
    /// Neither: the top-level `samples` or the caller's default applies.
    Default,
}

/// One Bézier curve (a piece) of the batch being built.
#[derive(Debug, Clone, Copy)]
struct PendingCurve {
    coord_offset: usize,
    dimension: usize,
    weight_offset: Option<usize>,
}

/// One curve of the document: its pieces and how they are sampled.
#[derive(Debug, Clone)]
struct PendingGroup {
    group: CurveGroup,
    sampling: PendingSampling,
}

/// The batch's flat arrays as the document is read.
#[derive(Default)]
struct Builder {
    coords: Vec<f64>,
    weights: Vec<f64>,
    params: Vec<f64>,
    curves: Vec<PendingCurve>,
    groups: Vec<PendingGroup>,
    top_samples: Option<i64>,
    /// A typed error found inside a visitor (serde's errors carry only text).
    error: Option<Error>,
    /// Whether the parser has reached the current curve's own text.
    curve_started: bool,
    /// Where in the curves the parser failed (`curve 3`, `after curve 2`).
    parse_context: Option<String>,
}

impl Builder {
    /// Records a typed error for curve `curve` and returns the serde error
    /// that stops the parser.
    fn fail<E: de::Error>(&mut self, curve: usize, problem: CurveError) -> E {
        let message = problem.to_string();
        self.error = Some(Error::curve(curve, problem));
        E::custom(message)
    }

    fn finish(self, default_samples: Option<u32>) -> Result<JsonBatch, Error> {
        let fallback = default_samples.map(i64::from).or(self.top_samples);
        let mut entries = Vec::new();
        entries
            .try_reserve_exact(self.curves.len())
            .map_err(|_| Error::TooLarge(format!("{} curves", self.curves.len())))?;
        let mut groups = Vec::with_capacity(self.groups.len());
        for (index, pending) in self.groups.into_iter().enumerate() {
            let fail = |problem| Error::curve(index, problem);
            let pieces = pending.group.pieces.len();
            let (samples, params) = match pending.sampling {
                PendingSampling::Params { offset, len } => (len, Some(offset)),
                PendingSampling::Own(n) => (sample_count(n, pieces).map_err(fail)?, None),
                PendingSampling::Default => {
                    let n = fallback.ok_or(fail(CurveError::NoSampling))?;
                    (sample_count(n, pieces).map_err(fail)?, None)
                }
            };
            let samples = u32::try_from(samples).map_err(|_| {
                fail(CurveError::InvalidSampleCount {
                    samples: samples as i64,
                })
            })?;
            for curve in &self.curves[pending.group.pieces.clone()] {
                entries.push(crate::batch::FlatCurve {
                    coord_offset: curve.coord_offset,
                    dimension: curve.dimension,
                    weight_offset: curve.weight_offset,
                    samples,
                    param_offset: params,
                });
            }
            groups.push(pending.group);
        }
        Ok(JsonBatch {
            batch: CurveBatch::from_validated_parts(
                self.coords,
                self.weights,
                self.params,
                &entries,
            ),
            groups,
        })
    }
}

/// A sample count in `1..=u32::MAX`, at least 2 for a curve of several
/// pieces (each piece needs both of its ends).
fn sample_count(n: i64, pieces: usize) -> Result<usize, CurveError> {
    let n = u32::try_from(n)
        .ok()
        .filter(|&n| n >= 1)
        .map(|n| n as usize)
        .ok_or(CurveError::InvalidSampleCount { samples: n })?;
    if pieces > 1 && n < 2 {
        return Err(CurveError::TooFewSamplesPerPiece {
            samples: n as i64,
            pieces,
        });
    }
    Ok(n)
}

/// The top-level object: `samples` and `curves`, in any order.
struct DocumentSeed<'a>(&'a mut Builder);

impl<'de> DeserializeSeed<'de> for DocumentSeed<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for DocumentSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an object with `curves` and optionally `samples`")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut seen_curves = false;
        let mut seen_samples = false;
        while let Some(key) = map.next_key::<Key>()? {
            match key.0.as_str() {
                "samples" if !seen_samples => {
                    seen_samples = true;
                    let top = map.next_value::<Option<SampleCount>>()?.map(|c| c.0);
                    // The document's own count, not any curve's: refused
                    // here, where the parser can say where it is.
                    if let Some(n) = top.filter(|&n| u32::try_from(n).map_or(true, |n| n == 0)) {
                        return Err(de::Error::custom(format!(
                            "the top-level `samples` is {n}; it must be from 1 to 4294967295 (1 sample means t = 0)"
                        )));
                    }
                    self.0.top_samples = top;
                }
                "curves" if !seen_curves => {
                    seen_curves = true;
                    map.next_value_seed(CurvesSeed(&mut *self.0))?;
                }
                "samples" | "curves" => {
                    return Err(de::Error::custom(format!("duplicate field `{}`", key.0)))
                }
                other => return Err(de::Error::unknown_field(other, &["samples", "curves"])),
            }
        }
        if !seen_curves {
            return Err(de::Error::missing_field("curves"));
        }
        Ok(())
    }
}

/// A `samples` value: a whole number, written as an integer or as a
/// float with no fraction (`16`, `16.0`); its range is checked later, with
/// the curve it belongs to.
struct SampleCount(i64);

impl<'de> Deserialize<'de> for SampleCount {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Count;
        impl Visitor<'_> for Count {
            type Value = SampleCount;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number of samples")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<SampleCount, E> {
                Ok(SampleCount(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<SampleCount, E> {
                Ok(SampleCount(i64::try_from(v).unwrap_or(i64::MAX)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<SampleCount, E> {
                if v.fract() == 0.0 && v.abs() < 9.0e18 {
                    Ok(SampleCount(v as i64))
                } else {
                    Err(E::custom(format!(
                        "`samples` must be a whole number from 1 to 4294967295, not {v:?}"
                    )))
                }
            }
        }
        deserializer.deserialize_any(Count)
    }
}

/// A key of an object, owned (the reader may not lend its text).
struct Key(String);

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        String::deserialize(deserializer).map(Key)
    }
}

/// The `curves` array.
struct CurvesSeed<'a>(&'a mut Builder);

impl<'de> DeserializeSeed<'de> for CurvesSeed<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for CurvesSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array of curves")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        loop {
            let index = self.0.groups.len();
            self.0.curve_started = false;
            let element = seq.next_element_seed(CurveSeed {
                builder: &mut *self.0,
                index,
            });
            match element {
                Ok(Some(())) => {}
                Ok(None) => return Ok(()),
                Err(e) => {
                    // The parser's own errors (a wrong type, a bad token)
                    // are named by this curve too (see `parse_from`), or,
                    // before the next one starts (a missing comma, the end
                    // of the text), by the curve they follow.
                    self.0.parse_context = if self.0.curve_started {
                        Some(format!("curve {index}"))
                    } else {
                        index
                            .checked_sub(1)
                            .map(|last| format!("after curve {last}"))
                    };
                    return Err(e);
                }
            }
        }
    }
}

/// The fields a curve object may have, over all types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Field {
    Type,
    Points,
    Weights,
    Params,
    Samples,
    Tangents,
    Alpha,
    Ends,
    Center,
    Radius,
    Start,
    Sweep,
    Radii,
    Rotation,
    Weight,
}

impl Field {
    const ALL: [Field; 15] = [
        Field::Type,
        Field::Points,
        Field::Weights,
        Field::Params,
        Field::Samples,
        Field::Tangents,
        Field::Alpha,
        Field::Ends,
        Field::Center,
        Field::Radius,
        Field::Start,
        Field::Sweep,
        Field::Radii,
        Field::Rotation,
        Field::Weight,
    ];

    fn name(self) -> &'static str {
        match self {
            Field::Type => "type",
            Field::Points => "points",
            Field::Weights => "weights",
            Field::Params => "params",
            Field::Samples => "samples",
            Field::Tangents => "tangents",
            Field::Alpha => "alpha",
            Field::Ends => "ends",
            Field::Center => "center",
            Field::Radius => "radius",
            Field::Start => "start",
            Field::Sweep => "sweep",
            Field::Radii => "radii",
            Field::Rotation => "rotation",
            Field::Weight => "weight",
        }
    }

    fn from_name(name: &str) -> Option<Field> {
        Field::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// A curve type of the format (the `type` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Bezier,
    Hermite,
    CatmullRom,
    Circle,
    Arc,
    Ellipse,
    Conic,
}

impl Kind {
    const ALL: [Kind; 7] = [
        Kind::Bezier,
        Kind::Hermite,
        Kind::CatmullRom,
        Kind::Circle,
        Kind::Arc,
        Kind::Ellipse,
        Kind::Conic,
    ];

    /// The name, as [`TypedCurve::type_name`] spells it.
    fn name(self) -> &'static str {
        TypedCurve::TYPE_NAMES[self as usize]
    }

    fn from_name(name: &str) -> Result<Kind, CurveError> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| CurveError::UnknownType {
                found: printable(name),
            })
    }

    /// The fields of this type besides `type`, `params` and `samples`.
    fn own_fields(self) -> &'static [Field] {
        match self {
            Kind::Bezier => &[Field::Points, Field::Weights],
            Kind::Hermite => &[Field::Points, Field::Tangents],
            Kind::CatmullRom => &[Field::Points, Field::Alpha, Field::Ends],
            Kind::Circle => &[Field::Center, Field::Radius],
            Kind::Arc => &[Field::Center, Field::Radius, Field::Start, Field::Sweep],
            Kind::Ellipse => &[Field::Center, Field::Radii, Field::Rotation],
            Kind::Conic => &[Field::Points, Field::Weight],
        }
    }

    /// Every field of this type, in words (for messages).
    fn allowed(self) -> &'static str {
        match self {
            Kind::Bezier => "type, points, weights, params, samples",
            Kind::Hermite => "type, points, tangents, params, samples",
            Kind::CatmullRom => "type, points, alpha, ends, params, samples",
            Kind::Circle => "type, center, radius, params, samples",
            Kind::Arc => "type, center, radius, start, sweep, params, samples",
            Kind::Ellipse => "type, center, radii, rotation, params, samples",
            Kind::Conic => "type, points, weight, params, samples",
        }
    }

    fn takes(self, field: Field) -> bool {
        matches!(field, Field::Type | Field::Params | Field::Samples)
            || self.own_fields().contains(&field)
    }

    fn refuse(self, field: &str) -> CurveError {
        CurveError::UnexpectedField {
            field: printable(field),
            kind: self.name(),
            allowed: self.allowed(),
        }
    }
}

/// A name from the input as a message may quote it: control characters
/// escaped, cut short past 40 characters.
fn printable(name: &str) -> String {
    const LONGEST: usize = 40;
    let mut out: String = name
        .chars()
        .take(LONGEST)
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    if name.chars().count() > LONGEST {
        out.push_str("...");
    }
    out
}

/// What one curve object has given so far.
#[derive(Default)]
struct CurveFields {
    /// The known fields in document order (each at most once), without
    /// allocating: `order[..seen]`.
    order: [Option<Field>; Field::ALL.len()],
    seen: usize,
    /// The first key that no type takes, and how many known fields came
    /// before it (later unknown keys cannot be the first offender).
    unknown: Option<(usize, String)>,
    kind: Option<Kind>,
    /// The points' dimension (0 for an empty array); the coordinates are
    /// in the builder from the curve's `coord_offset` on.
    dimension: Option<usize>,
    weights: Option<(usize, usize)>,
    params: Option<(usize, usize)>,
    samples: Option<i64>,
    tangents: Option<Vec<Vec<f64>>>,
    alpha: Option<f64>,
    ends: Option<String>,
    center: Option<Vec<f64>>,
    radius: Option<f64>,
    start: Option<f64>,
    sweep: Option<f64>,
    radii: Option<Vec<f64>>,
    rotation: Option<f64>,
    weight: Option<f64>,
}

impl CurveFields {
    fn has(&self, field: Field) -> bool {
        self.order[..self.seen].contains(&Some(field))
    }

    /// The first key in document order that `kind` does not take.
    fn first_refused(&self, kind: Kind) -> Option<CurveError> {
        for i in 0..=self.seen {
            if let Some((at, name)) = &self.unknown {
                if *at == i {
                    return Some(kind.refuse(name));
                }
            }
            if let Some(Some(field)) = self.order.get(i).filter(|_| i < self.seen) {
                if !kind.takes(*field) {
                    return Some(kind.refuse(field.name()));
                }
            }
        }
        None
    }
}

/// One curve object: a Bézier curve (`points`, optional `weights`), or a
/// typed curve (`type` and its fields), with `params` or `samples`.
struct CurveSeed<'a> {
    builder: &'a mut Builder,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for CurveSeed<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        self.builder.curve_started = true;
        deserializer.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for CurveSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a curve object with `points`, or a `type` and its fields")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let builder = self.builder;
        let index = self.index;
        let coord_offset = builder.coords.len();
        let mut f = CurveFields::default();
        while let Some(key) = map.next_key::<Key>()? {
            let field = Field::from_name(&key.0);
            // Once the type is known, a key it does not take is refused
            // before its value is read (which might not even parse as
            // that field); before, the check waits for the type.
            if let Some(kind) = f.kind {
                if !field.is_some_and(|field| kind.takes(field)) {
                    return Err(builder.fail(index, kind.refuse(&key.0)));
                }
            }
            let Some(field) = field else {
                if f.unknown.is_none() {
                    f.unknown = Some((f.seen, key.0));
                }
                map.next_value::<de::IgnoredAny>()?;
                continue;
            };
            if f.has(field) {
                return Err(de::Error::custom(format!("duplicate field `{}`", key.0)));
            }
            f.order[f.seen] = Some(field);
            f.seen += 1;
            match field {
                Field::Type => {
                    let name = map.next_value::<String>()?;
                    let kind = Kind::from_name(&name).map_err(|e| builder.fail(index, e))?;
                    if let Some(problem) = f.first_refused(kind) {
                        return Err(builder.fail(index, problem));
                    }
                    f.kind = Some(kind);
                }
                Field::Points => {
                    f.dimension = Some(map.next_value_seed(PointsSeed {
                        builder: &mut *builder,
                        curve: index,
                    })?);
                }
                Field::Weights => {
                    let offset = builder.weights.len();
                    let len = map.next_value_seed(NumbersSeed {
                        target: &mut builder.weights,
                        limit: MAX_DEGREE + 1,
                    })?;
                    f.weights = Some((offset, len));
                }
                Field::Params => {
                    let offset = builder.params.len();
                    let len = map.next_value_seed(NumbersSeed {
                        target: &mut builder.params,
                        limit: usize::MAX,
                    })?;
                    f.params = Some((offset, len));
                }
                Field::Samples => f.samples = Some(map.next_value::<SampleCount>()?.0),
                Field::Tangents => f.tangents = Some(map.next_value()?),
                Field::Alpha => f.alpha = Some(map.next_value()?),
                Field::Ends => f.ends = Some(map.next_value()?),
                Field::Center => f.center = Some(map.next_value()?),
                Field::Radius => f.radius = Some(map.next_value()?),
                Field::Start => f.start = Some(map.next_value()?),
                Field::Sweep => f.sweep = Some(map.next_value()?),
                Field::Radii => f.radii = Some(map.next_value()?),
                Field::Rotation => f.rotation = Some(map.next_value()?),
                Field::Weight => f.weight = Some(map.next_value()?),
            }
        }
        let kind = match f.kind {
            Some(kind) => kind,
            None => {
                // No `type`: a Bézier curve, whose fields are checked now.
                if let Some(problem) = f.first_refused(Kind::Bezier) {
                    return Err(builder.fail(index, problem));
                }
                Kind::Bezier
            }
        };
        let (pieces, group) = if kind == Kind::Bezier {
            let piece = bezier_piece(builder, index, coord_offset, &f)?;
            let closed = {
                let (d, coords) = (piece.dimension, &builder.coords[coord_offset..]);
                coords[..d] == coords[coords.len() - d..]
            };
            builder.curves.push(piece);
            (1, (kind.name(), None, closed))
        } else {
            let curve = typed_curve(kind, &builder.coords[coord_offset..], &f)
                .map_err(|e| builder.fail(index, e))?;
            let pieces = curve.pieces().map_err(|e| builder.fail(index, e))?;
            // The points were only the description: the pieces replace them.
            builder.coords.truncate(coord_offset);
            for piece in &pieces {
                let offset = builder.coords.len();
                builder.coords.extend_from_slice(piece.coords());
                let weight_offset = piece.weights().map(|w| {
                    let offset = builder.weights.len();
                    builder.weights.extend_from_slice(w);
                    offset
                });
                builder.curves.push(PendingCurve {
                    coord_offset: offset,
                    dimension: piece.dimension(),
                    weight_offset,
                });
            }
            let group = (curve.type_name(), curve.exact_length(), curve.is_closed());
            (pieces.len(), group)
        };
        let sampling = match (f.params, f.samples) {
            (Some(_), Some(_)) => return Err(builder.fail(index, CurveError::ParamsAndSamples)),
            (Some(_), None) if pieces > 1 => {
                return Err(builder.fail(index, CurveError::ParamsOnPieces { pieces }))
            }
            (Some((offset, len)), None) => {
                if let Err(problem) = check_params(&builder.params[offset..offset + len]) {
                    return Err(builder.fail(index, problem));
                }
                PendingSampling::Params { offset, len }
            }
            (None, Some(n)) => PendingSampling::Own(n),
            (None, None) => PendingSampling::Default,
        };
        let first = builder.curves.len() - pieces;
        let (kind, exact_length, closed) = group;
        builder.groups.push(PendingGroup {
            group: CurveGroup {
                pieces: first..first + pieces,
                kind,
                exact_length,
                closed,
            },
            sampling,
        });
        Ok(())
    }
}

/// Checks a Bézier curve object read in place into the builder.
fn bezier_piece<E: de::Error>(
    builder: &mut Builder,
    index: usize,
    coord_offset: usize,
    f: &CurveFields,
) -> Result<PendingCurve, E> {
    let Some(dimension) = f.dimension else {
        return Err(de::Error::missing_field("points"));
    };
    let coords = &builder.coords[coord_offset..];
    let points = coords.len().checked_div(dimension).unwrap_or(0);
    let problem = if points == 0 {
        Some(CurveError::NoPoints)
    } else if points > MAX_DEGREE + 1 {
        Some(CurveError::DegreeTooHigh {
            degree: points - 1,
            max: MAX_DEGREE,
            evaluator: "any backend (the CPU reference; the GPU kernels stop at 32)",
        })
    } else {
        let weights = f
            .weights
            .map(|(offset, len)| &builder.weights[offset..offset + len]);
        validate(dimension, coords, weights).err()
    };
    if let Some(problem) = problem {
        return Err(builder.fail(index, problem));
    }
    Ok(PendingCurve {
        coord_offset,
        dimension,
        weight_offset: f.weights.map(|(offset, _)| offset),
    })
}

/// The typed curve an object describes (its values not yet checked: the
/// constructors do that); `coords` are its points, `f.dimension` each.
fn typed_curve(kind: Kind, coords: &[f64], f: &CurveFields) -> Result<TypedCurve, CurveError> {
    let name = kind.name();
    let missing = |field: &'static str| CurveError::MissingField { field, kind: name };
    let points = || -> Result<Vec<Vec<f64>>, CurveError> {
        match f.dimension {
            None => Err(missing("points")),
            Some(0) => Ok(Vec::new()),
            Some(d) => Ok(coords.chunks(d).map(<[f64]>::to_vec).collect()),
        }
    };
    let pair = |field: &'static str, value: &Option<Vec<f64>>| -> Result<[f64; 2], CurveError> {
        match value.as_deref() {
            None => Err(missing(field)),
            Some(&[x, y]) => Ok([x, y]),
            Some(other) => Err(CurveError::WrongLength {
                field,
                expected: 2,
                found: other.len(),
            }),
        }
    };
    let radius = || f.radius.ok_or(missing("radius"));
    Ok(match kind {
        Kind::Hermite => TypedCurve::Hermite {
            points: points()?,
            tangents: f.tangents.clone().ok_or(missing("tangents"))?,
        },
        Kind::CatmullRom => TypedCurve::CatmullRom {
            points: points()?,
            alpha: f.alpha.unwrap_or(crate::curve::catmull_rom::CENTRIPETAL),
            ends: match &f.ends {
                Some(name) => {
                    CatmullRomEnds::from_name(name).map_err(|_| CurveError::UnknownEnds {
                        found: printable(name),
                    })?
                }
                None => CatmullRomEnds::default(),
            },
        },
        Kind::Circle => TypedCurve::Circle {
            center: pair("center", &f.center)?,
            radius: radius()?,
        },
        Kind::Arc => TypedCurve::Arc {
            center: pair("center", &f.center)?,
            radius: radius()?,
            start: f.start.unwrap_or(0.0),
            sweep: f.sweep.ok_or(missing("sweep"))?,
        },
        Kind::Ellipse => TypedCurve::Ellipse {
            center: pair("center", &f.center)?,
            semi_axes: pair("radii", &f.radii)?,
            rotation: f.rotation.unwrap_or(0.0),
        },
        Kind::Conic => TypedCurve::Conic {
            points: points()?,
            weight: f.weight.ok_or(missing("weight"))?,
        },
        // Bézier objects are read in place, never through here.
        Kind::Bezier => return Err(missing("points")),
    })
}

fn check_params(params: &[f64]) -> Result<(), CurveError> {
    if params.is_empty() {
        return Err(CurveError::EmptyParams);
    }
    match params
        .iter()
        .enumerate()
        .find(|(_, t)| !(0.0..=1.0).contains(*t))
    {
        Some((index, &value)) => Err(CurveError::ParameterOutOfRange { index, value }),
        None => Ok(()),
    }
}

/// The `points` array: appends every coordinate to the batch and checks
/// the dimension point by point; returns the dimension (0 when empty).
/// The count is checked by the curve's type once the object is read.
struct PointsSeed<'a> {
    builder: &'a mut Builder,
    curve: usize,
}

impl<'de> DeserializeSeed<'de> for PointsSeed<'_> {
    type Value = usize;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<usize, D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for PointsSeed<'_> {
    type Value = usize;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array of points, each an array of 1 to 4 numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<usize, A::Error> {
        let builder = self.builder;
        let start = builder.coords.len();
        let mut dimension = 0;
        let mut point = 0;
        loop {
            let before = builder.coords.len();
            let seed = NumbersSeed {
                target: &mut builder.coords,
                limit: MAX_DIMENSION + 1,
            };
            let Some(found) = seq.next_element_seed(seed)? else {
                break;
            };
            let problem = if point == 0 && !(1..=MAX_DIMENSION).contains(&found) {
                Some(CurveError::UnsupportedDimension { dimension: found })
            } else if point > 0 && found != dimension {
                Some(CurveError::MixedDimension {
                    point,
                    expected: dimension,
                    found,
                })
            } else {
                None
            };
            if let Some(problem) = problem {
                builder.coords.truncate(start);
                return Err(builder.fail(self.curve, problem));
            }
            dimension = found;
            point += 1;
            debug_assert_eq!(builder.coords.len(), before + found);
        }
        Ok(dimension)
    }
}

/// An array of numbers appended to `target`; returns how many. More than
/// `limit` is refused at once (the array would be refused anyway).
struct NumbersSeed<'a> {
    target: &'a mut Vec<f64>,
    limit: usize,
}

impl<'de> DeserializeSeed<'de> for NumbersSeed<'_> {
    type Value = usize;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<usize, D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for NumbersSeed<'_> {
    type Value = usize;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array of numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<usize, A::Error> {
        let mut count = 0;
        while let Some(x) = seq.next_element::<f64>()? {
            if count == self.limit {
                return Err(de::Error::invalid_length(count + 1, &self));
            }
            self.target
                .try_reserve(1)
                .map_err(|_| de::Error::custom("out of memory reading numbers"))?;
            self.target.push(x);
            count += 1;
        }
        Ok(count)
    }
}

/// Writes results as `{"curves": [{"points": [[..], ..], "derivatives": ..}, ..]}`,
/// every number in the shortest form that reads back to the same value,
/// streaming (nothing beyond the writer's buffer is held in memory).
///
/// ```
/// use gputess::{cpu, io, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 0.5]], None, Sampling::Uniform(2))?;
/// let mut json = Vec::new();
/// io::write_json(&cpu::evaluate(&batch, &EvalOptions::new())?, &mut json).unwrap();
/// assert_eq!(String::from_utf8(json).unwrap(), "{\"curves\": [\n{\"points\": [[0.0, 0.0], [1.0, 0.5]]}\n]}\n");
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// The writer's error; [`std::io::ErrorKind::InvalidData`] for a non-finite
/// value (which [`crate::cpu::evaluate`] and the GPU never return).
pub fn write_json<S: Scalar>(result: &Evaluated<S>, out: &mut impl Write) -> std::io::Result<()> {
    out.write_all(b"{\"curves\": [\n")?;
    for i in 0..result.len() {
        if i > 0 {
            out.write_all(b",\n")?;
        }
        let dimension = result.span(i).dimension;
        out.write_all(b"{\"points\": ")?;
        write_points(out, result.curve_positions(i), dimension)?;
        if let Some(derivatives) = result.curve_derivatives(i) {
            out.write_all(b", \"derivatives\": ")?;
            write_points(out, derivatives, dimension)?;
        }
        out.write_all(b"}")?;
    }
    if !result.is_empty() {
        out.write_all(b"\n")?;
    }
    out.write_all(b"]}\n")
}

fn write_points<S: Scalar>(
    out: &mut impl Write,
    scalars: &[S],
    dimension: usize,
) -> std::io::Result<()> {
    out.write_all(b"[")?;
    for (k, point) in scalars.chunks(dimension).enumerate() {
        if k > 0 {
            out.write_all(b", ")?;
        }
        out.write_all(b"[")?;
        for (c, &x) in point.iter().enumerate() {
            if c > 0 {
                out.write_all(b", ")?;
            }
            x.write_shortest(out)?;
        }
        out.write_all(b"]")?;
    }
    out.write_all(b"]")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Sampling;

    fn json_of<S: Scalar>(result: &Evaluated<S>) -> Vec<u8> {
        let mut out = Vec::new();
        write_json(result, &mut out).unwrap();
        out
    }

    #[test]
    fn non_finite_values_are_refused_not_printed() {
        let spans = vec![crate::CurveSpan {
            offset: 0,
            samples: 2,
            dimension: 1,
        }];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let result = Evaluated::from_spans(spans.clone(), vec![0.5, bad], None);
            let err = write_json(&result, &mut Vec::new()).unwrap_err();
            assert_eq!(err.kind(), std::io::ErrorKind::InvalidData);
        }
    }

    fn curve_error(text: &str) -> (usize, CurveError) {
        match parse_batch(text, None) {
            Err(Error::InvalidCurve { curve, problem }) => (curve, problem),
            other => panic!("expected a curve error, got {other:?}"),
        }
    }

    #[test]
    fn the_documented_example_parses() {
        let text = r#"{
          "samples": 16,
          "curves": [
            {"points": [[0, 0], [1, 2], [3, 3], [4, 0]]},
            {"points": [[1, 0], [1, 1], [0, 1]], "weights": [1, 0.7071067811865476, 1]},
            {"points": [[0, 0, 0], [1, 1, 1]], "params": [0, 0.25, 0.5]}
          ]
        }"#;
        let batch = parse_batch(text, None).unwrap().batch;
        assert_eq!(batch.len(), 3);
        assert_eq!(
            (batch.samples(0), batch.samples(1), batch.samples(2)),
            (16, 16, 3)
        );
        assert!(batch.curve(1).is_rational());
        assert_eq!(batch.explicit_params(2), Some(&[0.0, 0.25, 0.5][..]));
        // --samples replaces the top-level count but not a curve's own.
        let overridden = parse_batch(text, Some(5)).unwrap().batch;
        assert_eq!((overridden.samples(0), overridden.samples(2)), (5, 3));
        let own = r#"{"samples": 3, "curves": [{"points": [[0], [1]], "samples": 7}]}"#;
        assert_eq!(parse_batch(own, Some(5)).unwrap().batch.samples(0), 7);
    }

    #[test]
    fn malformed_json_says_where() {
        match parse_batch(
            "{\"curves\": [\n  {\"points\": [[0, 0],, [1, 1]]}\n]}",
            None,
        ) {
            Err(Error::Json {
                line: 2, column, ..
            }) => assert!(column > 10),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            parse_batch(r#"{"curves": [{"points": "no"}]}"#, None),
            Err(Error::Json { line: 1, .. })
        ));
        assert!(matches!(
            parse_batch(r#"{"curves": [], "extra": 1}"#, None),
            Err(Error::Json { .. })
        ));
        // The parser's errors inside a curve name the curve, at the
        // parser's own position (just past the offending value).
        let text = r#"{"curves": [{"points": [[0, 0]]}, {"points": [[0, "a"]]}]}"#;
        match parse_batch(text, None) {
            Err(Error::Json {
                line: 1,
                column,
                message,
            }) => {
                assert_eq!(column, text.find("\"a\"").unwrap() + 3, "{message}");
                assert!(
                    message.starts_with("curve 1: invalid type: string"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        // Past a curve's end, the curve before is named.
        for (text, context) in [
            (
                r#"{"curves": [{"points": [[0, 0]]},]}"#,
                "after curve 0: trailing comma",
            ),
            (r#"{"curves": [{"points": [[0, 0]]}"#, "after curve 0: EOF"),
            (
                r#"{"curves": [{"points": [[0, 0]]} {"points": [[1, 1]]}]}"#,
                "after curve 0: expected",
            ),
            (
                r#"{"curves": [{"points": [[0, 0]]}, {"points": [[1, 1]]"#,
                "curve 1: EOF",
            ),
        ] {
            match parse_batch(text, None) {
                Err(Error::Json { message, .. }) => {
                    assert!(message.starts_with(context), "{text}: {message}")
                }
                other => panic!("{other:?}"),
            }
        }
        // Outside the curves, no curve is named.
        match parse_batch(
            r#"{"samples": "x", "curves": [{"points": [[0, 0]]}]}"#,
            None,
        ) {
            Err(Error::Json { message, .. }) => assert!(!message.contains("curve"), "{message}"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            parse_batch(r#"{"samples": 2.5, "curves": []}"#, None),
            Err(Error::Json { .. })
        ));
    }

    #[test]
    fn bad_curves_are_named_by_index() {
        let good = r#"{"points": [[0, 0], [1, 1]], "samples": 2}"#;
        let case = |bad: &str| curve_error(&format!(r#"{{"curves": [{good}, {bad}]}}"#));
        assert_eq!(
            case(r#"{"points": [], "samples": 2}"#),
            (1, CurveError::NoPoints)
        );
        assert_eq!(
            case(r#"{"points": [[0, 0], [1]], "samples": 2}"#),
            (
                1,
                CurveError::MixedDimension {
                    point: 1,
                    expected: 2,
                    found: 1
                }
            )
        );
        assert_eq!(
            case(r#"{"points": [[]], "samples": 2}"#),
            (1, CurveError::UnsupportedDimension { dimension: 0 })
        );
        assert_eq!(
            case(r#"{"points": [[1, 2, 3, 4, 5]], "samples": 2}"#),
            (1, CurveError::UnsupportedDimension { dimension: 5 })
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "weights": [1], "samples": 2}"#),
            (
                1,
                CurveError::WeightCountMismatch {
                    points: 2,
                    weights: 1
                }
            )
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "weights": [1, -2], "samples": 2}"#),
            (
                1,
                CurveError::NonPositiveWeight {
                    point: 1,
                    value: -2.0
                }
            )
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "params": [0.5, 2]}"#),
            (
                1,
                CurveError::ParameterOutOfRange {
                    index: 1,
                    value: 2.0
                }
            )
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "params": []}"#),
            (1, CurveError::EmptyParams)
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "samples": 0}"#),
            (1, CurveError::InvalidSampleCount { samples: 0 })
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "samples": -3}"#),
            (1, CurveError::InvalidSampleCount { samples: -3 })
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]]}"#),
            (1, CurveError::NoSampling)
        );
        assert_eq!(
            case(r#"{"points": [[0], [1]], "samples": 2, "params": [0]}"#),
            (1, CurveError::ParamsAndSamples)
        );
    }

    #[test]
    fn an_empty_batch_is_fine() {
        let batch = parse_batch(r#"{"curves": []}"#, None).unwrap().batch;
        assert!(batch.is_empty());
        let out = crate::cpu::evaluate(&batch, &crate::EvalOptions::new()).unwrap();
        assert_eq!(json_of(&out), b"{\"curves\": [\n]}\n");
    }

    #[test]
    fn json_numbers_read_back_to_the_same_value() {
        let mut batch = CurveBatch::new();
        batch
            .push_points(
                &[[0.1, -1e-30], [1.0 / 3.0, 12345.678]],
                None,
                Sampling::Uniform(7),
            )
            .unwrap();
        let reference =
            crate::cpu::evaluate(&batch, &crate::EvalOptions::new().with_derivatives(true))
                .unwrap();
        let text = String::from_utf8(json_of(&reference)).unwrap();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let curve = &value["curves"][0];
        let read: Vec<f64> = curve["points"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect();
        assert_eq!(read, reference.curve_positions(0));
        assert_eq!(curve["derivatives"].as_array().unwrap().len(), 7);
        // f32 results print as the shortest decimal of the f32 value.
        let f32_values: Vec<f32> = reference.positions().iter().map(|&x| x as f32).collect();
        let single = Evaluated::from_spans(reference.spans().to_vec(), f32_values.clone(), None);
        let text = String::from_utf8(json_of(&single)).unwrap();
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let read: Vec<f32> = value["curves"][0]["points"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| {
                p.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap() as f32)
            })
            .collect();
        assert_eq!(read, f32_values);
    }

    const EXAMPLES: [&str; 6] = [
        r#"{"type": "hermite", "points": [[0, 0], [1, 0]], "tangents": [[0, 1], [0, -1]]}"#,
        r#"{"type": "catmull_rom", "points": [[0, 0], [1, 1], [2, 0], [3, 1]], "alpha": 0.5, "ends": "reflect"}"#,
        r#"{"type": "circle", "center": [0, 0], "radius": 6}"#,
        r#"{"type": "arc", "center": [0, 0], "radius": 1, "start": 0, "sweep": 1.5707963267948966}"#,
        r#"{"type": "ellipse", "center": [0, 0], "radii": [2, 1], "rotation": 0}"#,
        r#"{"type": "conic", "points": [[0,0],[1,1],[2,0]], "weight": 0.5}"#,
    ];

    fn document(curves: &[&str], samples: u32) -> String {
        format!(
            r#"{{"samples": {samples}, "curves": [{}]}}"#,
            curves.join(", ")
        )
    }

    #[test]
    fn typed_examples_parse_to_their_pieces_and_points() {
        let samples = 9;
        let parsed = parse_batch(&document(&EXAMPLES, samples), None).unwrap();
        // Pieces per curve: hermite 1, catmull_rom 3 (4 points, open),
        // circle 4 quarters, arc of exactly 90 degrees 1, ellipse 4, conic 1.
        let pieces = [1, 3, 4, 1, 4, 1];
        let kinds = [
            "hermite",
            "catmull_rom",
            "circle",
            "arc",
            "ellipse",
            "conic",
        ];
        assert_eq!(parsed.groups.len(), EXAMPLES.len());
        assert_eq!(parsed.batch.len(), pieces.iter().sum::<usize>());
        let mut next = 0;
        for (g, group) in parsed.groups.iter().enumerate() {
            assert_eq!(group.pieces, next..next + pieces[g]);
            assert_eq!(group.kind, kinds[g]);
            for p in group.pieces.clone() {
                assert_eq!(parsed.group_of_piece(p), g);
                assert_eq!(parsed.batch.samples(p), samples as usize);
            }
            next = group.pieces.end;
        }
        assert_eq!(parsed.group_of_piece(next), parsed.groups.len());
        assert_eq!(
            parsed.groups[2].exact_length,
            Some(12.0 * std::f64::consts::PI)
        );
        assert_eq!(
            parsed.groups[3].exact_length,
            Some(std::f64::consts::FRAC_PI_2)
        );
        let closed: Vec<bool> = parsed.groups.iter().map(|g| g.closed).collect();
        assert_eq!(closed, [false, false, true, false, true, false]);
        // The text and the streaming reader agree.
        let text = document(&EXAMPLES, samples);
        assert_eq!(parse_batch_reader(text.as_bytes(), None).unwrap(), parsed);

        let options = crate::EvalOptions::new().with_derivatives(true);
        let pieces_result = crate::cpu::evaluate(&parsed.batch, &options).unwrap();
        let merged = parsed.merge(pieces_result.clone());
        assert_eq!(merged.len(), EXAMPLES.len());
        for (g, group) in parsed.groups.iter().enumerate() {
            let s = group.pieces.len();
            assert_eq!(merged.span(g).samples, s * (samples as usize - 1) + 1);
            // Sample k (n - 1) + j of the merged curve is sample j of piece k.
            let d = merged.span(g).dimension;
            for (k, piece) in group.pieces.clone().enumerate() {
                let own = pieces_result.curve_positions(piece);
                let start = k * (samples as usize - 1) * d;
                assert_eq!(&merged.curve_positions(g)[start..start + own.len()], own);
                let own = pieces_result.curve_derivatives(piece).unwrap();
                let at = &merged.curve_derivatives(g).unwrap()[start + d..start + own.len()];
                assert_eq!(at, &own[d..]);
            }
        }
        // The circle's points lie at radius 6: rounding of a few ulps of
        // coordinates up to 6 sqrt(2).
        let circle = merged.curve_positions(2);
        for p in circle.chunks(2) {
            assert!((p[0].hypot(p[1]) - 6.0).abs() <= 32.0 * f64::EPSILON * 6.0);
        }
        assert_eq!(&circle[..2], &circle[circle.len() - 2..]);
        for p in merged.curve_positions(4).chunks(2) {
            assert!(((p[0] / 2.0).hypot(p[1]) - 1.0).abs() <= 32.0 * f64::EPSILON * 2.0);
        }
        // The merged result writes as JSON with one entry per file curve.
        let value: serde_json::Value = serde_json::from_slice(&json_of(&merged)).unwrap();
        assert_eq!(value["curves"].as_array().unwrap().len(), EXAMPLES.len());
    }

    #[test]
    fn single_piece_typed_curves_take_params_and_plain_curves_stay_as_they_were() {
        let conic =
            r#"{"type": "conic", "points": [[0,0],[1,1],[2,0]], "weight": 2, "params": [0, 0.5]}"#;
        let plain = r#"{"points": [[0, 0], [1, 1]], "samples": 3}"#;
        let spline = r#"{"type": "catmull_rom", "points": [[0, 0], [1, 1]], "params": [0.25]}"#;
        let parsed = parse_batch(
            &format!(r#"{{"curves": [{conic}, {plain}, {spline}]}}"#),
            None,
        )
        .unwrap();
        assert_eq!(parsed.batch.explicit_params(0), Some(&[0.0, 0.5][..]));
        assert_eq!(parsed.batch.explicit_params(2), Some(&[0.25][..]));
        assert_eq!(parsed.groups[1].kind, "bezier");
        let result = crate::cpu::evaluate(&parsed.batch, &crate::EvalOptions::new()).unwrap();
        // Every group has one piece: the merged result is the result.
        assert_eq!(parsed.merge(result.clone()), result);
        // The Bézier form of a conic: weights [1, 2, 1].
        assert_eq!(parsed.batch.curve(0).weights(), Some(&[1.0, 2.0, 1.0][..]));
        // `type` after the points: more points than a Bézier curve may
        // have are fine for a spline, not for a Bézier curve.
        let points: Vec<String> = (0..70).map(|i| format!("[{i}, {}]", i % 3)).collect();
        let points = points.join(", ");
        let spline = format!(
            r#"{{"curves": [{{"points": [{points}], "type": "catmull_rom", "samples": 2}}]}}"#
        );
        assert_eq!(parse_batch(&spline, None).unwrap().batch.len(), 69);
        let bezier = format!(r#"{{"curves": [{{"points": [{points}], "samples": 2}}]}}"#);
        assert!(matches!(
            curve_error(&bezier),
            (
                0,
                CurveError::DegreeTooHigh {
                    degree: 69,
                    max: MAX_DEGREE,
                    ..
                }
            )
        ));
    }

    #[test]
    fn bad_typed_curves_are_named_by_their_index_in_the_file() {
        // Curve 0 has four pieces, so the bad curve's first piece would be
        // batch curve 4: errors must say 1.
        let good = EXAMPLES[2];
        let case = |bad: &str| {
            let text = document(&[good, bad], 5);
            let message = parse_batch(&text, None).unwrap_err().to_string();
            assert!(message.starts_with("curve 1: "), "{message}");
            let (curve, problem) = curve_error(&text);
            assert_eq!(curve, 1);
            (problem, message)
        };
        let expect = |bad: &str, problem: CurveError, words: &[&str]| {
            let (found, message) = case(bad);
            assert_eq!(found, problem, "{bad}");
            for w in words {
                assert!(message.contains(w), "{bad}: '{w}' not in '{message}'");
            }
        };
        let hermite =
            |rest: &str| format!(r#"{{"type": "hermite", "points": [[0, 0], [1, 0]]{rest}}}"#);
        expect(
            &hermite(""),
            CurveError::MissingField {
                field: "tangents",
                kind: "hermite",
            },
            &["`tangents`"],
        );
        expect(
            &hermite(r#", "tangents": [[0, 1]]"#),
            CurveError::TangentCount {
                points: 2,
                tangents: 1,
            },
            &["2 points but 1 tangents"],
        );
        expect(
            &hermite(r#", "tangents": [[0, 1], [0, 1, 2]]"#),
            CurveError::TangentDimension {
                tangent: 1,
                expected: 2,
                found: 3,
            },
            &["tangent 1"],
        );
        expect(
            r#"{"type": "catmull_rom", "points": [[0, 0]]}"#,
            CurveError::TooFewPoints {
                kind: "Catmull-Rom spline",
                found: 1,
                needed: 2,
            },
            &["at least 2"],
        );
        expect(
            r#"{"type": "hermite", "points": [], "tangents": []}"#,
            CurveError::TooFewPoints {
                kind: "Hermite spline",
                found: 0,
                needed: 2,
            },
            &["has 0 points"],
        );
        expect(
            r#"{"type": "catmull_rom", "points": [[0], [1]], "alpha": 1.5}"#,
            CurveError::InvalidAlpha { value: 1.5 },
            &["alpha 1.5"],
        );
        expect(
            r#"{"type": "catmull_rom", "points": [[0], [1], [1], [2]], "alpha": 1}"#,
            CurveError::CoincidentPoints { point: 1, next: 2 },
            &["points 1 and 2"],
        );
        expect(
            r#"{"type": "catmull_rom", "points": [[0], [1]], "ends": "loop"}"#,
            CurveError::UnknownEnds {
                found: "loop".into(),
            },
            &["\"loop\"", "reflect, duplicate, closed"],
        );
        expect(
            r#"{"type": "spline", "points": [[0], [1]]}"#,
            CurveError::UnknownType {
                found: "spline".into(),
            },
            &[
                "\"spline\"",
                "bezier, hermite, catmull_rom, circle, arc, ellipse, conic",
            ],
        );
        for radius in ["0", "-1"] {
            expect(
                &format!(r#"{{"type": "circle", "center": [0, 0], "radius": {radius}}}"#),
                CurveError::InvalidRadius {
                    value: radius.parse().unwrap(),
                },
                &["radius"],
            );
        }
        expect(
            r#"{"type": "circle", "center": [0, 0, 1], "radius": 1}"#,
            CurveError::WrongLength {
                field: "center",
                expected: 2,
                found: 3,
            },
            &["`center` has 3 numbers"],
        );
        expect(
            r#"{"type": "circle", "center": [0, 0]}"#,
            CurveError::MissingField {
                field: "radius",
                kind: "circle",
            },
            &["`radius`"],
        );
        for sweep in ["0", "7", "-6.3"] {
            expect(
                &format!(r#"{{"type": "arc", "center": [0, 0], "radius": 1, "sweep": {sweep}}}"#),
                CurveError::InvalidSweep {
                    value: sweep.parse().unwrap(),
                },
                &["sweep"],
            );
        }
        expect(
            r#"{"type": "ellipse", "center": [0, 0], "radii": [2, 0]}"#,
            CurveError::InvalidSemiAxis {
                axis: 1,
                value: 0.0,
            },
            &["semi-axis 1"],
        );
        expect(
            r#"{"type": "conic", "points": [[0, 0], [1, 1]], "weight": 1}"#,
            CurveError::ConicPointCount { found: 2 },
            &["exactly 3"],
        );
        for weight in ["0", "-2"] {
            expect(
                &format!(r#"{{"type": "conic", "points": [[0], [1], [2]], "weight": {weight}}}"#),
                CurveError::InvalidConicWeight {
                    value: weight.parse().unwrap(),
                },
                &["weight"],
            );
        }
        let unexpected =
            |field: &str, kind: &'static str, allowed: &'static str| CurveError::UnexpectedField {
                field: field.into(),
                kind,
                allowed,
            };
        let circle_fields = "type, center, radius, params, samples";
        // Refused by name wherever the field sits, before or after `type`.
        for bad in [
            r#"{"type": "circle", "center": [0, 0], "radius": 1, "tangents": [[0, 1]]}"#,
            r#"{"tangents": [[0, 1]], "type": "circle", "center": [0, 0], "radius": 1}"#,
        ] {
            expect(
                bad,
                unexpected("tangents", "circle", circle_fields),
                &["`tangents`", "`circle`"],
            );
        }
        expect(
            r#"{"type": "circle", "center": [0, 0], "radius": 1, "colour": "red"}"#,
            unexpected("colour", "circle", circle_fields),
            &["`colour`"],
        );
        expect(
            r#"{"points": [[0], [1]], "weights": [1, 1], "type": "catmull_rom"}"#,
            unexpected(
                "weights",
                "catmull_rom",
                "type, points, alpha, ends, params, samples",
            ),
            &["`weights`"],
        );
        expect(
            r#"{"points": [[0], [1]], "tangents": [[1], [1]], "samples": 2}"#,
            unexpected(
                "tangents",
                "bezier",
                "type, points, weights, params, samples",
            ),
            &["`tangents`", "`bezier`"],
        );
        expect(
            r#"{"type": "circle", "center": [0, 0], "radius": 1, "params": [0, 1]}"#,
            CurveError::ParamsOnPieces { pieces: 4 },
            &["4 pieces", "`params`"],
        );
        expect(
            r#"{"type": "circle", "center": [0, 0], "radius": 1, "samples": 1}"#,
            CurveError::TooFewSamplesPerPiece {
                samples: 1,
                pieces: 4,
            },
            &["at least 2 per piece"],
        );
        // The top-level count is checked the same way.
        let text = r#"{"samples": 1, "curves": [{"points": [[0], [1]]}, {"type": "circle", "center": [0, 0], "radius": 1}]}"#;
        assert_eq!(
            curve_error(text),
            (
                1,
                CurveError::TooFewSamplesPerPiece {
                    samples: 1,
                    pieces: 4
                }
            )
        );
        // A long key with control characters is quoted short and escaped.
        let (_, message) = case(&format!(
            r#"{{"type": "circle", "{}\u001b": 1}}"#,
            "k".repeat(100)
        ));
        assert!(
            message.len() < 200 && !message.contains('\u{1b}'),
            "{message}"
        );
    }

    #[test]
    fn errors_about_pieces_are_restated_about_the_file() {
        let text = document(
            &[r#"{"points": [[0, 0], [1, 1]]}"#, EXAMPLES[2], EXAMPLES[5]],
            4,
        );
        let parsed = parse_batch(&text, None).unwrap();
        let problem = CurveError::ResultOverflow {
            sample: 2,
            t: 0.5,
            quantity: "position",
            output: "f32",
        };
        // Batch curve 3 is the circle's third quarter.
        assert_eq!(
            parsed.group_error(Error::curve(3, problem.clone())),
            Error::curve(
                1,
                CurveError::InPiece {
                    piece: 2,
                    problem: Box::new(problem.clone())
                }
            )
        );
        assert!(parsed
            .group_error(Error::curve(3, problem.clone()))
            .to_string()
            .starts_with("curve 1: piece 2: sample 2"));
        // A curve of one piece keeps the problem as it is.
        assert_eq!(
            parsed.group_error(Error::curve(5, problem.clone())),
            Error::curve(2, problem.clone())
        );
        let capped = Error::OutputTooLarge {
            curve: 4,
            bytes: 10,
            cap: 5,
        };
        assert_eq!(
            parsed.group_error(capped),
            Error::OutputTooLarge {
                curve: 1,
                bytes: 10,
                cap: 5
            }
        );
        let other = Error::Device("lost".into());
        assert_eq!(parsed.group_error(other.clone()), other);
        assert!(parsed
            .regroup::<f64>(Err(Error::curve(0, problem)))
            .is_err());
    }

    #[test]
    fn npy_shapes_are_checked_after_merging() {
        // A circle at 5 samples per quarter merges to 17, as many as the
        // Bézier curve's 17: rectangular, although the pieces are not.
        let circle = r#"{"type": "circle", "center": [0, 0], "radius": 1, "samples": 5}"#;
        let same = r#"{"points": [[0, 0], [1, 1]], "samples": 17}"#;
        let other = r#"{"points": [[0, 0], [1, 1]], "samples": 16}"#;
        let parsed = parse_batch(&document(&[circle, same], 2), None).unwrap();
        assert!(crate::io::check_npy_batch(&parsed.batch).is_err());
        parsed.check_npy().unwrap();
        let merged =
            parsed.merge(crate::cpu::evaluate(&parsed.batch, &crate::EvalOptions::new()).unwrap());
        crate::io::check_npy(&merged, false).unwrap();
        let parsed = parse_batch(&document(&[circle, other], 2), None).unwrap();
        match parsed.check_npy() {
            Err(Error::Format { reason, .. }) => {
                assert!(
                    reason.starts_with("curve 1 differs from curve 0 (17 samples"),
                    "{reason}"
                )
            }
            other => panic!("{other:?}"),
        }
    }
}
