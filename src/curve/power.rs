//! The power (monomial) basis form of a Bézier curve: `C(t) = sum_k A_k t^k`.

use super::bernstein::{bezier_matrix, bezier_matrix_inverse};
use super::bezier::BezierCurve;
use super::point::{Point, MAX_DIMENSION};
use crate::error::CurveError;

/// A polynomial (or rational) curve in the power basis,
/// `C(t) = sum_k A_k t^k`, or `sum_k A_k t^k / sum_k a_k t^k` when rational.
///
/// ```
/// use gputess::curve::BezierCurve;
/// let c = BezierCurve::from_points(&[[0.0], [1.0], [0.0]]).unwrap();
/// let power = c.to_power_basis(); // 2t - 2t^2
/// assert_eq!(power.coefficient(1), &[2.0]);
/// assert_eq!(power.coefficient(2), &[-2.0]);
/// assert_eq!(power.eval(0.5)[0], 0.5);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PowerCurve {
    dimension: usize,
    /// `A_k` for the numerator, `dimension` scalars each. For rational
    /// curves these are the coefficients of `sum w_i P_i B_i`.
    coefficients: Vec<f64>,
    /// `a_k` of the denominator `sum w_i B_i`, for rational curves.
    weight_coefficients: Option<Vec<f64>>,
}

impl PowerCurve {
    pub(crate) fn from_bezier(curve: &BezierCurve) -> Self {
        let n = curve.degree();
        let d = curve.dimension();
        let m = bezier_matrix(n);
        let view = curve.view();
        let rational = curve.is_rational();
        let mut coefficients = vec![0.0; (n + 1) * d];
        let mut weight_coefficients = vec![0.0; n + 1];
        for (k, row) in m.iter().enumerate() {
            for (i, &mki) in row.iter().enumerate().take(k + 1) {
                let h = view.homogeneous(i);
                for c in 0..d {
                    coefficients[k * d + c] += mki * h[c];
                }
                weight_coefficients[k] += mki * h[MAX_DIMENSION];
            }
        }
        PowerCurve {
            dimension: d,
            coefficients,
            weight_coefficients: rational.then_some(weight_coefficients),
        }
    }

    /// The degree.
    #[must_use]
    pub fn degree(&self) -> usize {
        self.coefficients.len() / self.dimension - 1
    }

    /// `A_k`, the coefficient of `t^k`.
    #[must_use]
    pub fn coefficient(&self, k: usize) -> &[f64] {
        &self.coefficients[k * self.dimension..(k + 1) * self.dimension]
    }

    /// The denominator's coefficients, for a rational curve.
    #[must_use]
    pub fn weight_coefficients(&self) -> Option<&[f64]> {
        self.weight_coefficients.as_deref()
    }

    /// `C(t)` by Horner's rule.
    #[must_use]
    pub fn eval(&self, t: f64) -> Point {
        let d = self.dimension;
        let mut p = [0.0; MAX_DIMENSION];
        for k in (0..=self.degree()).rev() {
            for (c, pc) in p.iter_mut().enumerate().take(d) {
                *pc = *pc * t + self.coefficients[k * d + c];
            }
        }
        if let Some(a) = &self.weight_coefficients {
            let w = a.iter().rev().fold(0.0, |acc, &ak| acc * t + ak);
            for pc in p.iter_mut().take(d) {
                *pc /= w;
            }
        }
        Point::new(d, p)
    }

    /// Back to control points, `P = M^-1 A`.
    ///
    /// # Errors
    /// A [`CurveError`] if the result is not a valid curve, e.g. a rational
    /// form whose Bézier weights come out non-positive.
    pub fn to_bezier(&self) -> Result<BezierCurve, CurveError> {
        let n = self.degree();
        let d = self.dimension;
        let inv = bezier_matrix_inverse(n);
        let mut homogeneous = vec![0.0; (n + 1) * d];
        let mut weights = vec![0.0; n + 1];
        for (i, row) in inv.iter().enumerate() {
            for (k, &ik) in row.iter().enumerate().take(i + 1) {
                for c in 0..d {
                    homogeneous[i * d + c] += ik * self.coefficients[k * d + c];
                }
                if let Some(a) = &self.weight_coefficients {
                    weights[i] += ik * a[k];
                }
            }
        }
        match &self.weight_coefficients {
            None => BezierCurve::new(d, homogeneous),
            Some(_) => {
                // Validate the weights before dividing by them.
                BezierCurve::new(d, homogeneous.clone())?.with_weights(weights.clone())?;
                let coords = homogeneous
                    .chunks(d)
                    .zip(&weights)
                    .flat_map(|(h, w)| h.iter().map(move |x| x / w))
                    .collect();
                BezierCurve::new(d, coords)?.with_weights(weights)
            }
        }
    }
}
