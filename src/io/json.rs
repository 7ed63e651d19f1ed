//! The JSON batch format of `gputess eval` and its JSON output.
//!
//! Input:
//! ```json
//! {"samples": 16,
//!  "curves": [{"points": [[0, 0], [1, 2], [3, 3], [4, 0]]},
//!             {"points": [[1, 0], [1, 1], [0, 1]], "weights": [1, 0.7071067811865476, 1]},
//!             {"points": [[0, 0, 0], [1, 1, 1]], "params": [0, 0.25, 0.5]}]}
//! ```
//! Output: `{"curves": [{"points": [[x, y], ...], "derivatives": [...]}, ...]}`.

use std::io::{Read, Write};
use std::path::Path;

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;

use super::Scalar;
use crate::batch::CurveBatch;
use crate::curve::{validate, MAX_DEGREE, MAX_DIMENSION};
use crate::error::{CurveError, Error};
use crate::eval::Evaluated;

/// A parsed batch file.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonBatch {
    /// The validated curves with their sampling.
    pub batch: CurveBatch,
}

/// Parses a batch document. `default_samples` (the CLI's `--samples`)
/// replaces the document's top-level `samples`; a curve's own `samples` or
/// `params` take precedence over both.
///
/// The document is parsed straight into the batch's flat arrays, and each
/// curve is validated as soon as it has been read (a curve with too many
/// points is refused at the first point over the limit), so memory stays
/// near the size of the numbers themselves.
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
        return Err(builder.error.take().unwrap_or_else(|| json_error(&e)));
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

#[derive(Debug, Clone, Copy)]
struct PendingCurve {
    coord_offset: usize,
    dimension: usize,
    weight_offset: Option<usize>,
    sampling: PendingSampling,
}

/// The batch's flat arrays as the document is read.
#[derive(Default)]
struct Builder {
    coords: Vec<f64>,
    weights: Vec<f64>,
    params: Vec<f64>,
    curves: Vec<PendingCurve>,
    top_samples: Option<i64>,
    /// A typed error found inside a visitor (serde's errors carry only text).
    error: Option<Error>,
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
        for (index, curve) in self.curves.iter().enumerate() {
            let fail = |problem| Error::curve(index, problem);
            let (samples, params) = match curve.sampling {
                PendingSampling::Params { offset, len } => (len, Some(offset)),
                PendingSampling::Own(n) => (sample_count(n).map_err(fail)?, None),
                PendingSampling::Default => {
                    let n = fallback.ok_or(fail(CurveError::NoSampling))?;
                    (sample_count(n).map_err(fail)?, None)
                }
            };
            let samples = u32::try_from(samples).map_err(|_| {
                fail(CurveError::InvalidSampleCount {
                    samples: samples as i64,
                })
            })?;
            entries.push(crate::batch::FlatCurve {
                coord_offset: curve.coord_offset,
                dimension: curve.dimension,
                weight_offset: curve.weight_offset,
                samples,
                param_offset: params,
            });
        }
        Ok(JsonBatch {
            batch: CurveBatch::from_validated_parts(
                self.coords,
                self.weights,
                self.params,
                &entries,
            ),
        })
    }
}

fn sample_count(n: i64) -> Result<usize, CurveError> {
    u32::try_from(n)
        .ok()
        .filter(|&n| n >= 1)
        .map(|n| n as usize)
        .ok_or(CurveError::InvalidSampleCount { samples: n })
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
                    self.0.top_samples = map.next_value::<Option<SampleCount>>()?.map(|c| c.0);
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
            let index = self.0.curves.len();
            match seq.next_element_seed(CurveSeed {
                builder: &mut *self.0,
                index,
            })? {
                Some(curve) => self.0.curves.push(curve),
                None => return Ok(()),
            }
        }
    }
}

/// One curve object: `points`, optional `weights`, `params` or `samples`.
struct CurveSeed<'a> {
    builder: &'a mut Builder,
    index: usize,
}

impl<'de> DeserializeSeed<'de> for CurveSeed<'_> {
    type Value = PendingCurve;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<PendingCurve, D::Error> {
        deserializer.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for CurveSeed<'_> {
    type Value = PendingCurve;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a curve object with `points`")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<PendingCurve, A::Error> {
        const FIELDS: &[&str] = &["points", "weights", "params", "samples"];
        let builder = self.builder;
        let index = self.index;
        let coord_offset = builder.coords.len();
        let mut dimension = None;
        let mut weights: Option<(usize, usize)> = None;
        let mut params: Option<(usize, usize)> = None;
        let mut samples: Option<i64> = None;
        while let Some(key) = map.next_key::<Key>()? {
            let duplicate = match key.0.as_str() {
                "points" => dimension.is_some(),
                "weights" => weights.is_some(),
                "params" => params.is_some(),
                "samples" => samples.is_some(),
                other => return Err(de::Error::unknown_field(other, FIELDS)),
            };
            if duplicate {
                return Err(de::Error::custom(format!("duplicate field `{}`", key.0)));
            }
            match key.0.as_str() {
                "points" => {
                    dimension = Some(map.next_value_seed(PointsSeed {
                        builder: &mut *builder,
                        curve: index,
                    })?);
                }
                "weights" => {
                    let offset = builder.weights.len();
                    let len = map.next_value_seed(NumbersSeed {
                        target: &mut builder.weights,
                        limit: MAX_DEGREE + 1,
                    })?;
                    weights = Some((offset, len));
                }
                "params" => {
                    let offset = builder.params.len();
                    let len = map.next_value_seed(NumbersSeed {
                        target: &mut builder.params,
                        limit: usize::MAX,
                    })?;
                    params = Some((offset, len));
                }
                _ => samples = Some(map.next_value::<SampleCount>()?.0),
            }
        }
        let Some(dimension) = dimension else {
            return Err(de::Error::missing_field("points"));
        };
        let curve_weights = weights.map(|(offset, len)| &builder.weights[offset..offset + len]);
        if let Err(problem) = validate(dimension, &builder.coords[coord_offset..], curve_weights) {
            return Err(builder.fail(index, problem));
        }
        let sampling = match (params, samples) {
            (Some(_), Some(_)) => return Err(builder.fail(index, CurveError::ParamsAndSamples)),
            (Some((offset, len)), None) => {
                if let Err(problem) = check_params(&builder.params[offset..offset + len]) {
                    return Err(builder.fail(index, problem));
                }
                PendingSampling::Params { offset, len }
            }
            (None, Some(n)) => PendingSampling::Own(n),
            (None, None) => PendingSampling::Default,
        };
        Ok(PendingCurve {
            coord_offset,
            dimension,
            weight_offset: weights.map(|(offset, _)| offset),
            sampling,
        })
    }
}

fn check_params(params: &[f64]) -> Result<(), CurveError> {
    if params.is_empty() {
        return Err(CurveError::InvalidSampleCount { samples: 0 });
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

/// The `points` array: appends every coordinate to the batch, checks the
/// dimension point by point and the count as it grows; returns the
/// dimension.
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
            } else if point > MAX_DEGREE {
                Some(CurveError::DegreeTooHigh {
                    degree: point,
                    max: MAX_DEGREE,
                    evaluator: "any backend (the CPU reference; the GPU kernels stop at 32)",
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
        if point == 0 {
            return Err(builder.fail(self.curve, CurveError::NoPoints));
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
            (1, CurveError::InvalidSampleCount { samples: 0 })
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
}
