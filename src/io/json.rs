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

use serde::Deserialize;

use super::Scalar;
use crate::batch::{CurveBatch, Sampling};
use crate::curve::BezierCurve;
use crate::error::{CurveError, Error};
use crate::eval::Evaluated;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Document {
    samples: Option<i64>,
    curves: Vec<CurveRecord>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CurveRecord {
    points: Vec<Vec<f64>>,
    weights: Option<Vec<f64>>,
    params: Option<Vec<f64>>,
    samples: Option<i64>,
}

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
    let document: Document = serde_json::from_str(text).map_err(|e| Error::Json {
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let fallback = default_samples.map(i64::from).or(document.samples);
    let mut batch = CurveBatch::with_capacity(document.curves.len(), 0);
    for (index, record) in document.curves.iter().enumerate() {
        let fail = |problem| Error::curve(index, problem);
        let mut curve = BezierCurve::from_slices(&record.points).map_err(fail)?;
        if let Some(weights) = &record.weights {
            curve = curve.with_weights(weights.clone()).map_err(fail)?;
        }
        let sampling = match (&record.params, record.samples) {
            (Some(_), Some(_)) => return Err(fail(CurveError::ParamsAndSamples)),
            (Some(params), None) => Sampling::Params(params),
            (None, own) => {
                let samples = own.or(fallback).ok_or(fail(CurveError::NoSampling))?;
                let samples = u32::try_from(samples)
                    .ok()
                    .filter(|&n| n >= 1)
                    .ok_or(fail(CurveError::InvalidSampleCount { samples }))?;
                Sampling::Uniform(samples)
            }
        };
        batch.push(&curve, sampling)?;
    }
    Ok(JsonBatch { batch })
}

/// Reads and parses a batch file, or standard input for `-`.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, else as [`parse_batch`].
pub fn read_batch(path: &Path, default_samples: Option<u32>) -> Result<JsonBatch, Error> {
    let text = if path == Path::new("-") {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| Error::io("standard input", e))?;
        text
    } else {
        std::fs::read_to_string(path).map_err(|e| Error::io(path.display(), e))?
    };
    parse_batch(&text, default_samples)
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
