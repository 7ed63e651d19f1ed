//! Patches in JSON: `{"patches": [{"points": [[[x, y, z], ...], ...],
//! "weights": [[w, ...], ...]}]}`, the rows of each control net (row `j`
//! holds the points along `u` at the `j`-th `v`), weights optional.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, PatchError};
use crate::surface::BezierPatch;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Document {
    patches: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    points: Vec<Vec<Vec<f64>>>,
    #[serde(default)]
    weights: Option<Vec<Vec<f64>>>,
}

/// Parses a JSON document of patches.
///
/// ```
/// let text = r#"{"patches": [{"points": [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 1]]]}]}"#;
/// let patches = gputess::io::parse_patches_json(text)?;
/// assert_eq!(patches[0].degrees(), (1, 1));
/// assert_eq!(patches[0].eval(0.5, 0.5).z, 0.25);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Json`] with line and column for malformed JSON, unknown
/// fields or numbers past f64; [`Error::InvalidPatch`] naming the patch
/// for an empty or ragged net, a point that is not `[x, y, z]`, a degree
/// over the limit, or weights that do not match the net or are not
/// finite and positive.
pub fn parse_patches_json(text: &str) -> Result<Vec<BezierPatch>, Error> {
    // serde reads a JSON array as a struct's fields in order, with no
    // names to check: only an object is a patches document.
    let blank = |c: char| matches!(c, ' ' | '\t' | '\n' | '\r');
    if let Some(at) = text.find(|c: char| !blank(c)) {
        if !text[at..].starts_with('{') {
            let before = &text[..at];
            let line = before.matches('\n').count() + 1;
            let column = at - before.rfind('\n').map_or(0, |n| n + 1) + 1;
            return Err(not_an_object(line, column));
        }
    }
    let document: Document = super::json::from_str_at_path(text)?;
    to_patches(document)
}

/// Reads a JSON document of patches from a file, or standard input for
/// `-`.
///
/// # Errors
/// [`Error::Io`] naming the path, else as [`parse_patches_json`].
pub fn read_patches_json(path: &Path) -> Result<Vec<BezierPatch>, Error> {
    // Read whole (up to the text limit), as scenes are, so that errors give
    // the same lines and columns whichever way the file comes in.
    parse_patches_json(&super::read_text(path)?)
}

fn not_an_object(line: usize, column: usize) -> Error {
    Error::Json {
        line,
        column,
        message: r#"a patches document is a JSON object, {"patches": [{"points": [[[x, y, z], ...], ...]}]}"#.into(),
    }
}

/// The patches of a JSON value that holds the array of a patches
/// document (a scene's `surfaces[].patches`), named `root` in errors.
///
/// # Errors
/// A value of the wrong type as [`Error::InvalidScene`], its item `root`
/// and the path within the value (`surfaces[1].patches[0].points`),
/// else as [`parse_patches_json`].
pub(crate) fn patches_from_value(
    value: &serde_json::Value,
    root: &str,
) -> Result<Vec<BezierPatch>, Error> {
    let patches: Vec<Entry> = super::json::from_value_at_path(value, root)?;
    to_patches(Document { patches })
}

fn to_patches(document: Document) -> Result<Vec<BezierPatch>, Error> {
    document
        .patches
        .into_iter()
        .enumerate()
        .map(|(patch, entry)| {
            to_patch(entry).map_err(|problem| Error::InvalidPatch { patch, problem })
        })
        .collect()
}

fn to_patch(entry: Entry) -> Result<BezierPatch, PatchError> {
    let mut rows = Vec::with_capacity(entry.points.len());
    for (row, points) in entry.points.iter().enumerate() {
        let row_points = points
            .iter()
            .enumerate()
            .map(|(column, p)| {
                <[f64; 3]>::try_from(p.as_slice()).map_err(|_| PatchError::PointDimension {
                    row,
                    column,
                    found: p.len(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(row_points);
    }
    let patch = BezierPatch::from_rows(&rows)?;
    let Some(weights) = entry.weights else {
        return Ok(patch);
    };
    if weights.len() != rows.len() {
        return Err(PatchError::WeightRows {
            expected: rows.len(),
            found: weights.len(),
        });
    }
    for (row, (points, weights)) in rows.iter().zip(&weights).enumerate() {
        let (expected, found) = (points.len(), weights.len());
        if expected != found {
            return Err(PatchError::WeightRow {
                row,
                expected,
                found,
            });
        }
    }
    patch.with_weights(weights.concat())
}
