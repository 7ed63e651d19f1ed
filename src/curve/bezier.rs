//! Bézier curves of any degree, polynomial and rational: the f64 reference.
//!
//! A polynomial curve of degree `n` is `C(t) = sum_{i=0}^n P_i B_{i,n}(t)`;
//! a rational one is `R(t) = sum w_i P_i B_{i,n}(t) / sum w_i B_{i,n}(t)`
//! with every `w_i > 0`. Rational curves are handled in homogeneous
//! coordinates `(w_i P_i, w_i)`: every polynomial algorithm (de Casteljau,
//! subdivision, elevation) runs on those and the result is divided by the
//! weight lane at the end.

use super::bernstein::bernstein;
use super::point::{ControlPoint, Point, MAX_DIMENSION};
use super::power::PowerCurve;
use crate::error::CurveError;

/// The largest degree the CPU reference accepts.
pub const MAX_DEGREE: usize = 64;

/// A homogeneous point: up to four coordinates and the weight in lane 4.
pub(crate) type Lanes = [f64; MAX_DIMENSION + 1];
const WEIGHT: usize = MAX_DIMENSION;

/// How a curve is evaluated: both give the same point up to rounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Method {
    /// Repeated linear interpolation of the control polygon (backward
    /// stable: every step is a convex combination).
    #[default]
    DeCasteljau,
    /// The explicit sum `sum P_i C(n,i) t^i (1-t)^(n-i)`.
    Bernstein,
    /// De Casteljau's algorithm with every rounding error tracked by
    /// error-free transformations (TwoSum, TwoProduct) and added back at
    /// the end (Graillat, Langlois and Louvet; Jiang et al. 2010): about
    /// as accurate as de Casteljau in twice the working precision,
    /// `|C(t) - result| <= u |C(t)| + 2 gamma_{3n}^2 sum |P_i| B_i(t)`.
    /// The f64 reference, already beyond that accuracy, evaluates it as
    /// [`Method::DeCasteljau`].
    CompensatedDeCasteljau,
}

/// Position and first two derivatives at one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// `C(t)`.
    pub position: Point,
    /// `C'(t)`.
    pub first: Point,
    /// `C''(t)`.
    pub second: Point,
}

/// Checks one curve's raw data and returns its degree.
pub(crate) fn validate(
    dimension: usize,
    coords: &[f64],
    weights: Option<&[f64]>,
) -> Result<usize, CurveError> {
    if !(1..=MAX_DIMENSION).contains(&dimension) {
        return Err(CurveError::UnsupportedDimension { dimension });
    }
    if coords.is_empty() {
        return Err(CurveError::NoPoints);
    }
    if !coords.len().is_multiple_of(dimension) {
        return Err(CurveError::RaggedCoordinates {
            len: coords.len(),
            dimension,
        });
    }
    let points = coords.len() / dimension;
    let degree = points - 1;
    if degree > MAX_DEGREE {
        return Err(CurveError::DegreeTooHigh {
            degree,
            max: MAX_DEGREE,
            evaluator: "the CPU backends",
        });
    }
    if let Some((index, &value)) = coords.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(CurveError::NonFiniteCoordinate {
            point: index / dimension,
            axis: index % dimension,
            value,
        });
    }
    if let Some(weights) = weights {
        if weights.len() != points {
            return Err(CurveError::WeightCountMismatch {
                points,
                weights: weights.len(),
            });
        }
        for (point, &value) in weights.iter().enumerate() {
            if !value.is_finite() {
                return Err(CurveError::NonFiniteWeight { point, value });
            }
            if value <= 0.0 {
                return Err(CurveError::NonPositiveWeight { point, value });
            }
        }
    }
    Ok(degree)
}

/// A borrowed, already validated Bézier curve: the control points of a
/// [`BezierCurve`] or of one curve inside a [`crate::CurveBatch`].
///
/// All evaluation maths lives here, so batches evaluate without copying
/// their curves into owned values.
#[derive(Debug, Clone, Copy)]
pub struct BezierView<'a> {
    dimension: usize,
    coords: &'a [f64],
    weights: Option<&'a [f64]>,
}

impl<'a> BezierView<'a> {
    /// Callers guarantee that `validate` accepted the data.
    #[inline]
    pub(crate) fn new_unchecked(
        dimension: usize,
        coords: &'a [f64],
        weights: Option<&'a [f64]>,
    ) -> Self {
        BezierView {
            dimension,
            coords,
            weights,
        }
    }

    /// The degree `n` (number of control points minus one).
    #[must_use]
    #[inline]
    pub fn degree(&self) -> usize {
        self.coords.len() / self.dimension - 1
    }

    /// The dimension of the control points, 1 to 4.
    #[must_use]
    #[inline]
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// Whether the curve carries weights.
    #[must_use]
    #[inline]
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }

    /// Control point `i` as a slice of `dimension` coordinates.
    ///
    /// # Panics
    /// If `i > self.degree()`.
    #[must_use]
    #[inline]
    pub fn point(&self, i: usize) -> &'a [f64] {
        &self.coords[i * self.dimension..(i + 1) * self.dimension]
    }

    /// The flat coordinate array, point after point.
    #[must_use]
    #[inline]
    pub fn coords(&self) -> &'a [f64] {
        self.coords
    }

    /// The weights of a rational curve.
    #[must_use]
    #[inline]
    pub fn weights(&self) -> Option<&'a [f64]> {
        self.weights
    }

    /// Weight `i` (1 for polynomial curves).
    ///
    /// # Panics
    /// If the curve is rational and `i > self.degree()`.
    #[must_use]
    pub fn weight(&self, i: usize) -> f64 {
        self.weights.map_or(1.0, |w| w[i])
    }

    /// Homogeneous control point `(w_i P_i, w_i)`; `(P_i, 1)` when polynomial.
    pub(crate) fn homogeneous(&self, i: usize) -> Lanes {
        let w = self.weight(i);
        let mut h = [0.0; MAX_DIMENSION + 1];
        for (dst, &src) in h.iter_mut().zip(self.point(i)) {
            *dst = if self.is_rational() { w * src } else { src };
        }
        h[WEIGHT] = w;
        h
    }

    fn load_homogeneous(&self, work: &mut Vec<Lanes>) {
        work.clear();
        work.extend((0..=self.degree()).map(|i| self.homogeneous(i)));
    }

    /// `C(t)` by de Casteljau's algorithm.
    ///
    /// ```
    /// use gputess::curve::BezierCurve;
    /// let c = BezierCurve::from_points(&[[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]]).unwrap();
    /// assert_eq!(&c.view().eval_de_casteljau(0.5)[..], &[1.0, 1.0]);
    /// ```
    #[must_use]
    pub fn eval_de_casteljau(&self, t: f64) -> Point {
        let mut work = Vec::with_capacity(self.degree() + 1);
        self.jet_de_casteljau(t, 0, &mut work).position
    }

    /// `C(t)` by summing the Bernstein basis.
    #[must_use]
    pub fn eval_bernstein(&self, t: f64) -> Point {
        self.jet_bernstein(t, 0).position
    }

    /// `C(t)` by the given method.
    #[must_use]
    pub fn eval_with(&self, method: Method, t: f64) -> Point {
        match method {
            Method::DeCasteljau | Method::CompensatedDeCasteljau => self.eval_de_casteljau(t),
            Method::Bernstein => self.eval_bernstein(t),
        }
    }

    /// `C'(t)`; for rational curves `R' = (N' - R W') / W`.
    #[must_use]
    pub fn derivative(&self, t: f64) -> Point {
        self.jet(t).first
    }

    /// `C''(t)`; for rational curves `R'' = (N'' - 2 R' W' - R W'') / W`.
    #[must_use]
    pub fn second_derivative(&self, t: f64) -> Point {
        self.jet(t).second
    }

    /// Position, first and second derivative by de Casteljau.
    #[must_use]
    pub fn jet(&self, t: f64) -> Jet {
        let mut work = Vec::with_capacity(self.degree() + 1);
        self.jet_de_casteljau(t, 2, &mut work)
    }

    /// De Casteljau with derivatives up to `order` (0, 1 or 2) read off the
    /// last levels of the triangle: `C' = n (b_1^{n-1} - b_0^{n-1})` and
    /// `C'' = n (n-1) (b_2 - 2 b_1 + b_0)` at level `n - 2`. `work` is scratch
    /// space reused across calls (no allocation once it has grown).
    pub(crate) fn jet_de_casteljau(&self, t: f64, order: u8, work: &mut Vec<Lanes>) -> Jet {
        let n = self.degree();
        self.load_homogeneous(work);
        let s = 1.0 - t;
        let mut second = [0.0; MAX_DIMENSION + 1];
        let mut first = [0.0; MAX_DIMENSION + 1];
        let mut level = n;
        while level > 0 {
            if order >= 2 && level == 2 {
                let nn = (n * (n - 1)) as f64;
                second = lanes(|c| nn * (work[2][c] - 2.0 * work[1][c] + work[0][c]));
            }
            if order >= 1 && level == 1 {
                first = lanes(|c| n as f64 * (work[1][c] - work[0][c]));
            }
            for i in 0..level {
                work[i] = lanes(|c| s * work[i][c] + t * work[i + 1][c]);
            }
            level -= 1;
        }
        self.project(work[0], first, second)
    }

    /// The Bernstein-sum counterpart of [`Self::jet_de_casteljau`]:
    /// `N = sum h_i B_{i,n}`, `N' = n sum (h_{i+1} - h_i) B_{i,n-1}`,
    /// `N'' = n (n-1) sum (h_{i+2} - 2 h_{i+1} + h_i) B_{i,n-2}`.
    pub(crate) fn jet_bernstein(&self, t: f64, order: u8) -> Jet {
        let n = self.degree();
        let h = |i: usize| self.homogeneous(i);
        // From -0, which adds to nothing: a sum of -0 terms stays -0, as
        // de Casteljau's triangle keeps it (from +0 it would turn to +0).
        let mut position = [-0.0; MAX_DIMENSION + 1];
        for i in 0..=n {
            let b = bernstein(i, n, t);
            position = lanes(|c| position[c] + b * h(i)[c]);
        }
        let mut first = [0.0; MAX_DIMENSION + 1];
        if order >= 1 && n >= 1 {
            for i in 0..n {
                let b = n as f64 * bernstein(i, n - 1, t);
                let (a, c1) = (h(i), h(i + 1));
                first = lanes(|c| first[c] + b * (c1[c] - a[c]));
            }
        }
        let mut second = [0.0; MAX_DIMENSION + 1];
        if order >= 2 && n >= 2 {
            for i in 0..n - 1 {
                let b = (n * (n - 1)) as f64 * bernstein(i, n - 2, t);
                let (a, m, z) = (h(i), h(i + 1), h(i + 2));
                second = lanes(|c| second[c] + b * (z[c] - 2.0 * m[c] + a[c]));
            }
        }
        self.project(position, first, second)
    }

    /// Homogeneous jet to Euclidean jet by the quotient rule.
    fn project(&self, n0: Lanes, n1: Lanes, n2: Lanes) -> Jet {
        let d = self.dimension;
        let mut p = [0.0; MAX_DIMENSION];
        let mut d1 = [0.0; MAX_DIMENSION];
        let mut d2 = [0.0; MAX_DIMENSION];
        if self.is_rational() {
            let (w, w1, w2) = (n0[WEIGHT], n1[WEIGHT], n2[WEIGHT]);
            for c in 0..d {
                p[c] = n0[c] / w;
                d1[c] = (n1[c] - p[c] * w1) / w;
                d2[c] = (n2[c] - 2.0 * d1[c] * w1 - p[c] * w2) / w;
            }
        } else {
            p[..d].copy_from_slice(&n0[..d]);
            d1[..d].copy_from_slice(&n1[..d]);
            d2[..d].copy_from_slice(&n2[..d]);
        }
        Jet {
            position: Point::new(d, p),
            first: Point::new(d, d1),
            second: Point::new(d, d2),
        }
    }

    /// Copies the view into an owned curve.
    #[must_use]
    pub fn to_curve(&self) -> BezierCurve {
        BezierCurve {
            dimension: self.dimension,
            coords: self.coords.to_vec(),
            weights: self.weights.map(<[f64]>::to_vec),
        }
    }
}

fn lanes(f: impl FnMut(usize) -> f64) -> Lanes {
    std::array::from_fn(f)
}

/// An owned Bézier curve of degree 0 to [`MAX_DEGREE`] in dimension 1 to 4,
/// polynomial or rational.
///
/// `C(t) = sum_{i=0}^n P_i B_{i,n}(t)`, or with weights
/// `R(t) = sum w_i P_i B_{i,n}(t) / sum w_i B_{i,n}(t)`.
///
/// ```
/// use gputess::curve::BezierCurve;
/// // A rational quadratic quarter circle: weights 1, 1/sqrt(2), 1.
/// let arc = BezierCurve::from_points(&[[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])?
///     .with_weights(vec![1.0, std::f64::consts::FRAC_1_SQRT_2, 1.0])?;
/// let p = arc.eval(0.3);
/// assert!((p.length() - 1.0).abs() < 1e-15);
/// # Ok::<(), gputess::CurveError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BezierCurve {
    dimension: usize,
    coords: Vec<f64>,
    weights: Option<Vec<f64>>,
}

impl BezierCurve {
    /// A polynomial curve from a flat coordinate array (`dimension` scalars
    /// per point).
    ///
    /// # Errors
    /// [`CurveError`] for a dimension outside 1..=4, no points, a length not
    /// a multiple of `dimension`, non-finite values or a degree over
    /// [`MAX_DEGREE`].
    pub fn new(dimension: usize, coords: Vec<f64>) -> Result<Self, CurveError> {
        validate(dimension, &coords, None)?;
        Ok(BezierCurve {
            dimension,
            coords,
            weights: None,
        })
    }

    /// A polynomial curve from typed points (arrays or glam vectors).
    ///
    /// # Errors
    /// As [`BezierCurve::new`].
    pub fn from_points<P: ControlPoint>(points: &[P]) -> Result<Self, CurveError> {
        let dimension = P::DIMENSION;
        let coords = points
            .iter()
            .flat_map(|p| p.coords().into_iter().take(dimension))
            .collect();
        Self::new(dimension, coords)
    }

    /// A polynomial curve from points given as slices of equal length, as
    /// they come from JSON.
    ///
    /// # Errors
    /// [`CurveError::MixedDimension`] when the points disagree, else as
    /// [`BezierCurve::new`].
    pub fn from_slices<S: AsRef<[f64]>>(points: &[S]) -> Result<Self, CurveError> {
        let first = points.first().ok_or(CurveError::NoPoints)?;
        let dimension = first.as_ref().len();
        if !(1..=MAX_DIMENSION).contains(&dimension) {
            return Err(CurveError::UnsupportedDimension { dimension });
        }
        let mut coords = Vec::with_capacity(points.len() * dimension);
        for (point, p) in points.iter().enumerate() {
            let p = p.as_ref();
            if p.len() != dimension {
                return Err(CurveError::MixedDimension {
                    point,
                    expected: dimension,
                    found: p.len(),
                });
            }
            coords.extend_from_slice(p);
        }
        Self::new(dimension, coords)
    }

    /// Makes the curve rational with one positive weight per point.
    ///
    /// # Errors
    /// [`CurveError::WeightCountMismatch`], [`CurveError::NonFiniteWeight`]
    /// or [`CurveError::NonPositiveWeight`].
    pub fn with_weights(mut self, weights: Vec<f64>) -> Result<Self, CurveError> {
        validate(self.dimension, &self.coords, Some(&weights))?;
        self.weights = Some(weights);
        Ok(self)
    }

    /// The borrowed form on which all evaluation methods are defined.
    #[must_use]
    pub fn view(&self) -> BezierView<'_> {
        BezierView::new_unchecked(self.dimension, &self.coords, self.weights.as_deref())
    }

    /// The degree `n`.
    #[must_use]
    pub fn degree(&self) -> usize {
        self.view().degree()
    }

    /// The dimension, 1 to 4.
    #[must_use]
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// Whether the curve is rational.
    #[must_use]
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }

    /// The flat coordinates.
    #[must_use]
    pub fn coords(&self) -> &[f64] {
        &self.coords
    }

    /// The weights, if rational.
    #[must_use]
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }

    /// Control point `i`.
    ///
    /// # Panics
    /// If `i > self.degree()`.
    #[must_use]
    pub fn point(&self, i: usize) -> &[f64] {
        self.view().point(i)
    }

    /// `C(t)` by de Casteljau.
    #[must_use]
    pub fn eval(&self, t: f64) -> Point {
        self.view().eval_de_casteljau(t)
    }

    /// `C'(t)`.
    #[must_use]
    pub fn derivative(&self, t: f64) -> Point {
        self.view().derivative(t)
    }

    /// The hodograph `C'(t) = sum_{i<n} n (P_{i+1} - P_i) B_{i,n-1}(t)`, a
    /// polynomial curve of degree `n - 1` (a single zero point for `n = 0`).
    /// `None` for rational curves, whose derivative is not a Bézier curve of
    /// that form.
    #[must_use]
    pub fn hodograph(&self) -> Option<BezierCurve> {
        if self.is_rational() {
            return None;
        }
        let n = self.degree();
        let d = self.dimension;
        let coords = if n == 0 {
            vec![0.0; d]
        } else {
            (0..n)
                .flat_map(|i| {
                    let (a, b) = (self.point(i), self.point(i + 1));
                    (0..d).map(move |c| n as f64 * (b[c] - a[c]))
                })
                .collect()
        };
        Some(BezierCurve {
            dimension: d,
            coords,
            weights: None,
        })
    }

    /// The same curve traversed backwards: `reversed(t) = C(1 - t)`.
    #[must_use]
    pub fn reversed(&self) -> BezierCurve {
        let n = self.degree();
        let coords = (0..=n).rev().flat_map(|i| self.point(i).to_vec()).collect();
        let weights = self
            .weights
            .as_ref()
            .map(|w| w.iter().rev().copied().collect());
        BezierCurve {
            dimension: self.dimension,
            coords,
            weights,
        }
    }

    /// Builds a curve from homogeneous points, dividing out the weights.
    fn with_homogeneous_points(&self, points: &[Lanes]) -> BezierCurve {
        let d = self.dimension;
        let rational = self.is_rational();
        let coords = points
            .iter()
            .flat_map(|h| (0..d).map(move |c| if rational { h[c] / h[WEIGHT] } else { h[c] }))
            .collect();
        let weights = rational.then(|| points.iter().map(|h| h[WEIGHT]).collect());
        BezierCurve {
            dimension: d,
            coords,
            weights,
        }
    }

    fn homogeneous_points(&self) -> Vec<Lanes> {
        let view = self.view();
        (0..=self.degree()).map(|i| view.homogeneous(i)).collect()
    }

    /// Splits at `t` into the pieces over `[0, t]` and `[t, 1]`, each a curve
    /// of the same degree (the two edges of the de Casteljau triangle).
    ///
    /// ```
    /// use gputess::curve::BezierCurve;
    /// let c = BezierCurve::from_points(&[[0.0], [1.0], [3.0]]).unwrap();
    /// let (left, right) = c.split(0.5);
    /// assert_eq!(left.eval(1.0), c.eval(0.5));
    /// assert_eq!(right.eval(0.0), c.eval(0.5));
    /// ```
    #[must_use]
    pub fn split(&self, t: f64) -> (BezierCurve, BezierCurve) {
        let n = self.degree();
        let mut work = self.homogeneous_points();
        let mut left = Vec::with_capacity(n + 1);
        let mut right = Vec::with_capacity(n + 1);
        left.push(work[0]);
        right.push(work[n]);
        let s = 1.0 - t;
        for level in (1..=n).rev() {
            for i in 0..level {
                work[i] = lanes(|c| s * work[i][c] + t * work[i + 1][c]);
            }
            left.push(work[0]);
            right.push(work[level - 1]);
        }
        right.reverse();
        (
            self.with_homogeneous_points(&left),
            self.with_homogeneous_points(&right),
        )
    }

    /// Raises the degree by one without changing the curve:
    /// `Q_i = (i / (n+1)) P_{i-1} + (1 - i / (n+1)) P_i` for `i = 0..=n+1`
    /// (on homogeneous points for rational curves).
    ///
    /// # Errors
    /// [`CurveError::DegreeTooHigh`] when the curve already has degree
    /// [`MAX_DEGREE`].
    pub fn elevate(&self) -> Result<BezierCurve, CurveError> {
        let n = self.degree();
        if n >= MAX_DEGREE {
            return Err(CurveError::DegreeTooHigh {
                degree: n + 1,
                max: MAX_DEGREE,
                evaluator: "the CPU reference",
            });
        }
        let h = self.homogeneous_points();
        let raised: Vec<Lanes> = (0..=n + 1)
            .map(|i| {
                let a = i as f64 / (n + 1) as f64;
                let prev = if i == 0 { [0.0; 5] } else { h[i - 1] };
                let here = if i == n + 1 { [0.0; 5] } else { h[i] };
                lanes(|c| a * prev[c] + (1.0 - a) * here[c])
            })
            .collect();
        Ok(self.with_homogeneous_points(&raised))
    }

    /// The monomial (power-basis) form `C(t) = sum_k A_k t^k`, `A = M P`
    /// with `M` from [`crate::curve::bezier_matrix`]. For a rational curve
    /// both the numerator `sum w_i P_i B_i` and the denominator are converted.
    #[must_use]
    pub fn to_power_basis(&self) -> PowerCurve {
        PowerCurve::from_bezier(self)
    }

    /// Applies `f` to every control point (weights unchanged). For an affine
    /// `f` the new curve is `f(C(t))`: Bézier curves are affinely invariant.
    ///
    /// # Errors
    /// As [`BezierCurve::new`] if `f` produces non-finite values.
    pub fn map_points(
        &self,
        mut f: impl FnMut(&[f64]) -> [f64; MAX_DIMENSION],
    ) -> Result<BezierCurve, CurveError> {
        let d = self.dimension;
        let coords: Vec<f64> = (0..=self.degree())
            .flat_map(|i| f(self.point(i)).into_iter().take(d))
            .collect();
        validate(d, &coords, self.weights())?;
        Ok(BezierCurve {
            dimension: d,
            coords,
            weights: self.weights.clone(),
        })
    }
}
