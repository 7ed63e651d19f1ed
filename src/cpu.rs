//! The CPU backend: the f64 reference applied to a whole batch.

use crate::batch::CurveBatch;
use crate::curve::Method;
use crate::error::Error;
use crate::eval::{EvalOptions, Evaluated};

/// Evaluates every curve of `batch` at its parameters in f64.
///
/// This is the specification the GPU kernels are tested against: plain
/// loops over the reference maths of [`crate::curve::BezierView`].
///
/// ```
/// use gputess::{cpu, CurveBatch, EvalOptions, Sampling};
/// let mut batch = CurveBatch::new();
/// batch.push_points(&[[0.0, 0.0], [2.0, 2.0]], None, Sampling::Uniform(3))?;
/// let out = cpu::evaluate(&batch, &EvalOptions::new().with_derivatives(true))?;
/// assert_eq!(out.positions(), &[0.0, 0.0, 1.0, 1.0, 2.0, 2.0]);
/// assert_eq!(out.curve_derivatives(0).unwrap(), &[2.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
/// # Ok::<(), gputess::Error>(())
/// ```
///
/// # Errors
/// [`Error::TooLarge`] when the output cannot be allocated.
pub fn evaluate(batch: &CurveBatch, options: &EvalOptions) -> Result<Evaluated<f64>, Error> {
    let mut positions = allocate_output(batch.total_scalars())?;
    let mut derivatives = options
        .derivatives
        .then(|| allocate_output(batch.total_scalars()))
        .transpose()?;
    let order = u8::from(options.derivatives);
    let mut work = Vec::new();
    for i in 0..batch.len() {
        let curve = batch.curve(i);
        for j in 0..batch.samples(i) {
            let t = batch.parameter(i, j);
            let jet = match options.method {
                Method::DeCasteljau => curve.jet_de_casteljau(t, order, &mut work),
                Method::Bernstein => curve.jet_bernstein(t, order),
            };
            positions.extend_from_slice(&jet.position);
            if let Some(d) = derivatives.as_mut() {
                d.extend_from_slice(&jet.first);
            }
        }
    }
    Ok(Evaluated::new(batch, positions, derivatives))
}

/// An empty vector with room for `scalars` values, or an error naming the
/// size when the host cannot provide it.
pub(crate) fn allocate_output<S>(scalars: usize) -> Result<Vec<S>, Error> {
    let mut v = Vec::new();
    v.try_reserve_exact(scalars).map_err(|_| {
        Error::TooLarge(format!(
            "the output needs {scalars} scalars ({} bytes), more than this host can allocate",
            scalars.saturating_mul(std::mem::size_of::<S>())
        ))
    })?;
    Ok(v)
}
