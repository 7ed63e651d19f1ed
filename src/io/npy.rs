//! NPY (NumPy's array file, format 1.0) output.

use std::io::Write;

use super::npy_stream::{npy_header, NpyHeader};
use super::Scalar;
use crate::batch::CurveBatch;
use crate::error::Error;
use crate::eval::Evaluated;

/// Checks that `result` fits NPY's array of shape
/// `(curves, samples, dimension)`, and has derivatives if `derivatives`.
///
/// # Errors
/// [`Error::Format`] when curves differ in sample count or dimension (NPY
/// holds rectangular arrays only; the message names the first curve that
/// differs), or derivatives were not computed.
pub fn check_npy<S: Scalar>(result: &Evaluated<S>, derivatives: bool) -> Result<(), Error> {
    check_rectangular(result.spans().iter().map(|s| (s.samples, s.dimension)))?;
    if derivatives && result.derivatives().is_none() {
        return Err(Error::Format {
            format: "NPY",
            reason: "derivatives were not computed".into(),
        });
    }
    Ok(())
}

/// [`check_npy`]'s shape test on a batch, before it is evaluated.
///
/// # Errors
/// [`Error::Format`] naming the first curve whose sample count or dimension
/// differs from curve 0's.
pub fn check_npy_batch(batch: &CurveBatch) -> Result<(), Error> {
    check_rectangular((0..batch.len()).map(|i| (batch.samples(i), batch.curve(i).dimension())))
}

/// Every `(samples, dimension)` equal to the first.
fn check_rectangular(mut shapes: impl Iterator<Item = (usize, usize)>) -> Result<(), Error> {
    let Some((samples, dimension)) = shapes.next() else {
        return Ok(());
    };
    match shapes.position(|shape| shape != (samples, dimension)) {
        None => Ok(()),
        Some(k) => Err(Error::Format {
            format: "NPY",
            reason: format!(
                "curve {} differs from curve 0 ({samples} samples of dimension {dimension}); \
                 an NPY array of shape (curves, samples, dimension) needs every curve to agree (write JSON instead)",
                k + 1
            ),
        }),
    }
}

fn shape<S: Scalar>(result: &Evaluated<S>) -> (usize, usize) {
    match result.spans().first() {
        Some(first) => (first.samples, first.dimension),
        None => (0, 0),
    }
}

/// Writes results as one C-order NPY array (format 1.0) of shape
/// `(curves, samples, dimension)`: positions, or derivatives when
/// `derivatives` is true, streaming in blocks.
///
/// ```
/// use gputess::{cpu, io, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 1.0]], None, Sampling::Uniform(3))?;
/// let result = cpu::evaluate(&batch, &EvalOptions::new())?;
/// io::check_npy(&result, false)?;
/// let mut npy = Vec::new();
/// io::write_npy(&result, false, &mut npy).unwrap();
/// assert!(npy.starts_with(b"\x93NUMPY"));
/// assert_eq!(npy.len(), 128 + 6 * 8);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// The writer's error; [`std::io::ErrorKind::InvalidData`] when
/// [`check_npy`] would refuse `result`.
pub fn write_npy<S: Scalar>(
    result: &Evaluated<S>,
    derivatives: bool,
    out: &mut impl Write,
) -> std::io::Result<()> {
    check_npy(result, derivatives)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
    let (samples, dimension) = shape(result);
    let data = match (derivatives, result.derivatives()) {
        (true, Some(d)) => d,
        _ => result.positions(),
    };
    out.write_all(&npy_header(
        S::NPY_DESCR,
        &[result.len(), samples, dimension],
    ))?;
    S::write_le(data, out)
}

/// Reads points from an NPY array of shape `(n, d)` (C order, little-endian
/// `f8` or `f4`), as rows of `d` coordinates, for the sign test. Anything
/// else is a typed error naming what was found.
///
/// ```
/// let npy = gputess::io::points_npy(&[[1.0, 2.0], [3.0, 4.0]]);
/// let (rows, d) = gputess::io::read_points_npy(&npy, "points.npy")?;
/// assert_eq!((rows, d), (vec![1.0, 2.0, 3.0, 4.0], 2));
/// # Ok::<(), gputess::Error>(())
/// ```
pub fn read_points_npy(bytes: &[u8], path: &str) -> Result<(Vec<f64>, usize), Error> {
    let bad = |reason: String| Error::Io {
        path: path.to_string(),
        message: format!("not a usable NPY array of points: {reason}"),
    };
    let header = NpyHeader::parse(bytes, path)?;
    let dims = &header.shape;
    let [rows, d] = dims[..] else {
        return Err(bad(format!(
            "shape {dims:?}: points need shape (n, 2) or (n, 3)"
        )));
    };
    if !(2..=3).contains(&d) {
        return Err(bad(format!("shape {dims:?}: points need 2 or 3 columns")));
    }
    let data = &bytes[header.data_offset..];
    let expected = rows
        .checked_mul(d)
        .and_then(|n| n.checked_mul(header.width))
        .ok_or_else(|| bad("shape too large".into()))?;
    if data.len() != expected {
        return Err(bad(format!(
            "shape {dims:?} needs {expected} bytes of data, the file has {}",
            data.len()
        )));
    }
    let values = if header.width == 8 {
        data.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect()
    } else {
        data.chunks_exact(4)
            .map(|c| f64::from(f32::from_le_bytes(c.try_into().unwrap_or([0; 4]))))
            .collect()
    };
    Ok((values, d))
}

/// An NPY array of shape `(n, 2)` of f8 (for tests and examples).
pub fn points_npy(points: &[[f64; 2]]) -> Vec<u8> {
    let mut out = npy_header("<f8", &[points.len(), 2]);
    for p in points {
        out.extend_from_slice(&p[0].to_le_bytes());
        out.extend_from_slice(&p[1].to_le_bytes());
    }
    out
}

/// An NPY array of shape `(n,)` of unsigned bytes.
pub fn bytes_npy(values: &[u8]) -> Vec<u8> {
    let mut out = npy_header("|u1", &[values.len()]);
    out.extend_from_slice(values);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{cpu, CurveBatch, EvalOptions, Sampling};

    fn npy_of<S: Scalar>(result: &Evaluated<S>, derivatives: bool) -> Vec<u8> {
        let mut out = Vec::new();
        write_npy(result, derivatives, &mut out).unwrap();
        out
    }

    #[test]
    fn header_and_data_follow_the_format() {
        let mut batch = CurveBatch::new();
        for k in 0..3 {
            batch
                .push_points(
                    &[[0.0, k as f64, 0.0], [1.0, 1.0, 1.0]],
                    None,
                    Sampling::Uniform(4),
                )
                .unwrap();
        }
        let result = cpu::evaluate(&batch, &EvalOptions::new().with_derivatives(true)).unwrap();
        let npy = npy_of(&result, false);
        let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&npy[10..10 + header_len]).unwrap();
        assert!(
            header.contains("'descr': '<f8'") && header.contains("'shape': (3, 4, 3)"),
            "{header}"
        );
        assert!(header.ends_with('\n'));
        let data: Vec<f64> = npy[10 + header_len..]
            .chunks(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(data, result.positions());
        let d = npy_of(&result, true);
        assert_eq!(d.len(), npy.len());
    }

    #[test]
    fn ragged_results_are_refused_by_curve() {
        let mut batch = CurveBatch::new();
        batch
            .push_points(&[[0.0], [1.0]], None, Sampling::Uniform(4))
            .unwrap();
        batch
            .push_points(&[[0.0], [1.0]], None, Sampling::Uniform(5))
            .unwrap();
        let result = cpu::evaluate(&batch, &EvalOptions::new()).unwrap();
        match check_npy(&result, false) {
            Err(Error::Format { reason, .. }) => {
                assert!(
                    reason.starts_with("curve 1 differs from curve 0 (4 samples"),
                    "{reason}"
                )
            }
            other => panic!("{other:?}"),
        }
        assert!(check_npy(&result, true).is_err());
        assert!(write_npy(&result, false, &mut Vec::new()).is_err());
    }

    /// Mutated NPY files (bytes flipped, inserted, cut) come back as
    /// points or a typed error naming the file, never a panic.
    #[test]
    fn mutated_point_files_are_read_or_refused() {
        let good = points_npy(&[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]);
        assert_eq!(read_points_npy(&good, "p.npy").unwrap().0.len(), 6);
        for bytes in crate::io::mutated_copies(&good, 99, 20_000) {
            match read_points_npy(&bytes, "p.npy") {
                Ok((values, d)) => assert!((2..=3).contains(&d) && values.len() % d == 0),
                Err(e) => assert!(e.to_string().starts_with("p.npy: "), "{e}"),
            }
        }
    }
}
