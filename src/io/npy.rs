//! NPY (NumPy's array file, format 1.0) output.

use super::Scalar;
use crate::error::Error;
use crate::eval::Evaluated;

/// Serialises results as one C-order array of shape
/// `(curves, samples, dimension)`: positions, or derivatives when
/// `derivatives` is true.
///
/// ```
/// use gputess::{cpu, io, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [1.0, 1.0]], None, Sampling::Uniform(3))?;
/// let npy = io::write_npy(&cpu::evaluate(&batch, &EvalOptions::new())?, false)?;
/// assert!(npy.starts_with(b"\x93NUMPY"));
/// assert_eq!(npy.len(), 128 + 6 * 8);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::Format`] when curves differ in sample count or dimension (NPY
/// holds rectangular arrays only), or derivatives were not computed.
pub fn write_npy<S: Scalar>(result: &Evaluated<S>, derivatives: bool) -> Result<Vec<u8>, Error> {
    let (samples, dimension) = match result.spans().first() {
        Some(first) => (first.samples, first.dimension),
        None => (0, 0),
    };
    if let Some((i, span)) = result
        .spans()
        .iter()
        .enumerate()
        .find(|(_, s)| (s.samples, s.dimension) != (samples, dimension))
    {
        return Err(Error::Format {
            format: "NPY",
            reason: format!(
                "curve {i} has {} samples of dimension {} but curve 0 has {samples} of dimension {dimension}; \
                 an NPY array of shape (curves, samples, dimension) needs every curve to agree (write JSON instead)",
                span.samples, span.dimension
            ),
        });
    }
    let data = if derivatives {
        result.derivatives().ok_or_else(|| Error::Format {
            format: "NPY",
            reason: "derivatives were not computed".into(),
        })?
    } else {
        result.positions()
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
    let mut out = Vec::with_capacity(10 + header_len + std::mem::size_of_val(data));
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header_len as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.resize(10 + header_len - 1, b' ');
    out.push(b'\n');
    for &x in data {
        x.write_le(&mut out);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{cpu, CurveBatch, EvalOptions, Sampling};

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
        let npy = write_npy(&result, false).unwrap();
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
        let d = write_npy(&result, true).unwrap();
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
        match write_npy(&result, false) {
            Err(Error::Format { reason, .. }) => {
                assert!(reason.starts_with("curve 1 has 5 samples"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        assert!(write_npy(&result, true).is_err());
    }
}
