//! NPY (NumPy's array file, format 1.0) output.

use std::io::Write;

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
    let dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        S::NPY_DESCR,
        result.len(),
        samples,
        dimension
    );
    // Magic (6) + version (2) + header length (2) + dict + padding + '\n'
    // is a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let header_len = unpadded.next_multiple_of(64) - 10;
    let mut header = Vec::with_capacity(10 + header_len);
    header.extend_from_slice(b"\x93NUMPY\x01\x00");
    header.extend_from_slice(&(header_len as u16).to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    header.resize(10 + header_len - 1, b' ');
    header.push(b'\n');
    out.write_all(&header)?;
    let mut block = Vec::with_capacity(BLOCK_VALUES * std::mem::size_of::<S>());
    for values in data.chunks(BLOCK_VALUES) {
        block.clear();
        for &x in values {
            block.extend_from_slice(x.to_le().as_ref());
        }
        out.write_all(&block)?;
    }
    Ok(())
}

/// Values converted per write.
const BLOCK_VALUES: usize = 8192;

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
}
