//! Tensor-product Bézier patches: the f64 reference.
//!
//! `S(u, v) = sum_i sum_j P_ij B_{i,n}(u) B_{j,m}(v)` for a polynomial
//! patch of degrees `(n, m)`, and for a rational one
//! `S = sum w_ij P_ij B_i B_j / sum w_ij B_i B_j`. The net is evaluated with
//! the curve maths: each row `j` (the `n + 1` points `P_0j .. P_nj`) is a
//! curve in `u`; their values at `u` are the control points of a curve in
//! `v`. Rational patches run in homogeneous coordinates `(w P, w)`, so each
//! row is a polynomial curve in four lanes and the division comes last.

use glam::DVec3;

use crate::curve::{BezierView, MAX_DEGREE};
use crate::error::PatchError;

/// The largest degree per direction that the CPU reference accepts.
pub const MAX_PATCH_DEGREE: usize = MAX_DEGREE;

/// A tensor-product Bézier patch in 3D, polynomial or rational.
///
/// The net is stored as the BPT format writes it: row `j` (for `v`)
/// holds the `n + 1` points of `u`, so point `(i, j)` is at
/// `j * (n + 1) + i`.
///
/// ```
/// use gputess::surface::BezierPatch;
/// // A bilinear patch: the unit square lifted at one corner.
/// let patch = BezierPatch::new(1, 1, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]])?;
/// assert_eq!(patch.eval(0.5, 0.5).to_array(), [0.5, 0.5, 0.25]);
/// assert_eq!(patch.eval(1.0, 1.0).to_array(), [1.0, 1.0, 1.0]);
/// # Ok::<(), gputess::surface::PatchError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BezierPatch {
    degree_u: usize,
    degree_v: usize,
    points: Vec<[f64; 3]>,
    weights: Option<Vec<f64>>,
}

/// Position and partial derivatives of a patch at one `(u, v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceJet {
    /// `S(u, v)`.
    pub position: DVec3,
    /// `S_u = dS/du`.
    pub du: DVec3,
    /// `S_v = dS/dv`.
    pub dv: DVec3,
    /// `S_uv`, the twist.
    pub duv: DVec3,
}

/// A point of the homogeneous net: `(w x, w y, w z, w)`.
type Homogeneous = [f64; 4];

impl BezierPatch {
    /// A polynomial patch of degrees `(degree_u, degree_v)` from its
    /// `(degree_u + 1) (degree_v + 1)` points, row after row (rows run in
    /// `u`).
    ///
    /// # Errors
    /// [`PatchError`] for a wrong point count, a degree over
    /// [`MAX_PATCH_DEGREE`] or a non-finite coordinate.
    pub fn new(
        degree_u: usize,
        degree_v: usize,
        points: Vec<[f64; 3]>,
    ) -> Result<Self, PatchError> {
        for degree in [degree_u, degree_v] {
            if degree > MAX_PATCH_DEGREE {
                return Err(PatchError::DegreeTooHigh {
                    degree,
                    max: MAX_PATCH_DEGREE,
                });
            }
        }
        let expected = (degree_u + 1) * (degree_v + 1);
        if points.len() != expected {
            return Err(PatchError::PointCount {
                expected,
                found: points.len(),
            });
        }
        let row_length = degree_u + 1;
        for (k, p) in points.iter().enumerate() {
            if let Some(axis) = p.iter().position(|x| !x.is_finite()) {
                return Err(PatchError::NonFiniteCoordinate {
                    row: k / row_length,
                    column: k % row_length,
                    axis,
                    value: p[axis],
                });
            }
        }
        Ok(BezierPatch {
            degree_u,
            degree_v,
            points,
            weights: None,
        })
    }

    /// A polynomial patch from its rows (each a list of points in `u`).
    ///
    /// # Errors
    /// [`PatchError::NoPoints`], [`PatchError::RaggedRows`], else as
    /// [`BezierPatch::new`].
    pub fn from_rows(rows: &[Vec<[f64; 3]>]) -> Result<Self, PatchError> {
        let first = rows
            .first()
            .filter(|r| !r.is_empty())
            .ok_or(PatchError::NoPoints)?;
        if let Some((row, r)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != first.len())
        {
            return Err(PatchError::RaggedRows {
                row,
                expected: first.len(),
                found: r.len(),
            });
        }
        Self::new(first.len() - 1, rows.len() - 1, rows.concat())
    }

    /// Makes the patch rational with one positive weight per point (same
    /// order as the points).
    ///
    /// # Errors
    /// [`PatchError::WeightCount`] or [`PatchError::InvalidWeight`].
    pub fn with_weights(mut self, weights: Vec<f64>) -> Result<Self, PatchError> {
        if weights.len() != self.points.len() {
            return Err(PatchError::WeightCount {
                expected: self.points.len(),
                found: weights.len(),
            });
        }
        let row_length = self.degree_u + 1;
        if let Some((k, &value)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w > 0.0))
        {
            return Err(PatchError::InvalidWeight {
                row: k / row_length,
                column: k % row_length,
                value,
            });
        }
        self.weights = Some(weights);
        Ok(self)
    }

    /// The degrees `(n, m)` in `u` and `v`.
    #[must_use]
    pub fn degrees(&self) -> (usize, usize) {
        (self.degree_u, self.degree_v)
    }

    /// Whether the patch carries weights.
    #[must_use]
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }

    /// The net, row after row.
    #[must_use]
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// The weights, if rational.
    #[must_use]
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }

    /// Control point `P_ij` (`i` along `u`, `j` along `v`).
    ///
    /// # Panics
    /// If `i > n` or `j > m`.
    #[must_use]
    pub fn point(&self, i: usize, j: usize) -> [f64; 3] {
        assert!(
            i <= self.degree_u && j <= self.degree_v,
            "point ({i}, {j}) out of range"
        );
        self.points[j * (self.degree_u + 1) + i]
    }

    /// Weight `w_ij` (1 when polynomial).
    ///
    /// # Panics
    /// If `i > n` or `j > m`.
    #[must_use]
    pub fn weight(&self, i: usize, j: usize) -> f64 {
        assert!(
            i <= self.degree_u && j <= self.degree_v,
            "weight ({i}, {j}) out of range"
        );
        self.weights
            .as_ref()
            .map_or(1.0, |w| w[j * (self.degree_u + 1) + i])
    }

    fn homogeneous(&self, i: usize, j: usize) -> Homogeneous {
        let w = self.weight(i, j);
        let p = self.point(i, j);
        [w * p[0], w * p[1], w * p[2], w]
    }

    /// Row `j` as a four-lane polynomial curve in `u` (homogeneous points).
    fn row(&self, j: usize) -> Vec<f64> {
        (0..=self.degree_u)
            .flat_map(|i| self.homogeneous(i, j))
            .collect()
    }

    /// Row `j` of the net moved by `-centre`: `(w (P - c), w)`.
    fn row_about(&self, j: usize, centre: DVec3) -> Vec<f64> {
        (0..=self.degree_u)
            .flat_map(|i| {
                let w = self.weight(i, j);
                let p = DVec3::from_array(self.point(i, j)) - centre;
                [w * p.x, w * p.y, w * p.z, w]
            })
            .collect()
    }

    /// Column `i` as a four-lane polynomial curve in `v`.
    fn column(&self, i: usize) -> Vec<f64> {
        (0..=self.degree_v)
            .flat_map(|j| self.homogeneous(i, j))
            .collect()
    }

    /// `S(u, v)`.
    #[must_use]
    pub fn eval(&self, u: f64, v: f64) -> DVec3 {
        self.jet(u, v).position
    }

    /// `S`, `S_u`, `S_v` and `S_uv` at `(u, v)`: the rows' position and
    /// derivative at `u` are the control points of two curves in `v`,
    /// whose values and derivatives at `v` are the homogeneous
    /// `H, H_v` and `H_u, H_uv`; the quotient rule then divides out the weight.
    #[must_use]
    pub fn jet(&self, u: f64, v: f64) -> SurfaceJet {
        self.jet_of_rows(u, v, |j| self.row(j))
    }

    /// [`BezierPatch::jet`] of the patch moved by `-centre` (the same
    /// partials, rounded on the scale of the patch around `centre`).
    fn jet_about(&self, u: f64, v: f64, centre: DVec3) -> SurfaceJet {
        self.jet_of_rows(u, v, |j| self.row_about(j, centre))
    }

    fn jet_of_rows(&self, u: f64, v: f64, row_of: impl Fn(usize) -> Vec<f64>) -> SurfaceJet {
        let mut work = Vec::new();
        let mut values = Vec::with_capacity(4 * (self.degree_v + 1));
        let mut slopes = Vec::with_capacity(4 * (self.degree_v + 1));
        for j in 0..=self.degree_v {
            let row = row_of(j);
            let jet = BezierView::new_unchecked(4, &row, None).jet_de_casteljau(u, 1, &mut work);
            values.extend_from_slice(&jet.position);
            slopes.extend_from_slice(&jet.first);
        }
        let along_v = BezierView::new_unchecked(4, &values, None).jet_de_casteljau(v, 1, &mut work);
        let across = BezierView::new_unchecked(4, &slopes, None).jet_de_casteljau(v, 1, &mut work);
        project(
            lanes(&along_v.position),
            lanes(&across.position),
            lanes(&along_v.first),
            lanes(&across.first),
        )
    }

    /// The unit normal `S_u x S_v / |S_u x S_v|`, also where the patch is
    /// degenerate.
    ///
    /// Where a boundary row or column of the net collapses to a point (the
    /// teapot's lid, bottom and spout tip), one partial vanishes along that
    /// boundary and the cross product with it. Near a collapsed row at
    /// `v = v0`, `S_u(u, v) = (v - v0) S_uv(u, v0) + O((v - v0)^2)`, so the
    /// normal's direction is the limit `sign(v - v0) S_uv x S_v`; likewise
    /// `sign(u - u0) S_u x S_uv` for a collapsed column (on the boundary
    /// only: inside the patch a short partial gives its cross product).
    /// Where even that cannot be resolved (both partials zero, a pole of
    /// higher order, or partials parallel within their rounding), the
    /// normal is taken a step `1e-6` into the patch, towards its centre.
    /// It is never NaN and never zero unless the whole patch is a point or
    /// a line (then `+z`).
    ///
    /// Each axis is judged on its own scale: a partial vanishes when every
    /// component is below `1e-10` of the net's extent along that axis (or
    /// below its rounding, from the net's largest coordinate on that axis),
    /// and a cross product is used unless its rounding bound, carried from
    /// the partials' components with a margin of 16, exceeds 16 times its
    /// length (it could be pure noise). So a patch
    /// stretched `1e30` times along one axis keeps the normals that its
    /// short axes give it. The partials are formed on the net centred on
    /// its bounding box, so the rounding is on the patch's scale, not on
    /// its distance from the origin.
    ///
    /// ```
    /// use gputess::surface::BezierPatch;
    /// // A cone over a quarter circle: the apex row (v = 1) collapses.
    /// let w = std::f64::consts::FRAC_1_SQRT_2;
    /// let base = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    /// let apex = [[0.0, 0.0, 1.0]; 3];
    /// let cone = BezierPatch::from_rows(&[base.to_vec(), apex.to_vec()])?
    ///     .with_weights(vec![1.0, w, 1.0, 1.0, w, 1.0])?;
    /// let n = cone.normal(0.5, 1.0);
    /// assert!((n.length() - 1.0).abs() < 1e-12 && n.is_finite());
    /// assert!(n.x > 0.0 && n.y > 0.0 && n.z > 0.0); // outward and up, as nearby
    /// # Ok::<(), gputess::surface::PatchError>(())
    /// ```
    #[must_use]
    pub fn normal(&self, u: f64, v: f64) -> DVec3 {
        let noise = self.partial_noise();
        let here = self.normal_candidate(u, v, &noise);
        // The rounding bounds carry a margin of 16: only below 1/16 may the
        // candidate be noise, and only then is a point a step away (where
        // the normal may have turned) a better guess.
        if let Some(found) = here.filter(|c| c.confidence >= 1.0 / 16.0) {
            return found.normal;
        }
        let step = |t: f64| t + 1e-6 * (0.5 - t).signum();
        let inside = self.normal_candidate(step(u), step(v), &noise);
        // Neither resolved: the better of the two, as noisy as it may be.
        [here, inside]
            .into_iter()
            .flatten()
            .max_by(|a, b| a.confidence.total_cmp(&b.confidence))
            .map_or(DVec3::Z, |c| c.normal)
    }

    /// The normal at `(u, v)` from the partials, or from the limit next to
    /// a collapsed boundary; `None` where the cross product is zero.
    fn normal_candidate(&self, u: f64, v: f64, noise: &PartialNoise) -> Option<NormalCandidate> {
        // Centred: a patch far from the origin beside its size keeps the
        // partials it has at the origin.
        let jet = self.jet_about(u, v, noise.centre);
        // NaN or infinite (overflowed) components count as present: the
        // cross product refuses them.
        let vanishes = |d: DVec3| d.abs().cmple(noise.vanish).all();
        let (rounding, twist) = (noise.rounding, noise.twist);
        // The limits hold on a collapsed boundary only: a partial merely
        // short inside the patch still gives its cross product.
        let on_edge = |t: f64| t == 0.0 || t == 1.0;
        match (vanishes(jet.du), vanishes(jet.dv)) {
            (false, false) => resolved_cross(jet.du, rounding, jet.dv, rounding),
            (true, false) if on_edge(v) => {
                let side = if v < 0.5 { 1.0 } else { -1.0 };
                resolved_cross(jet.duv, twist, jet.dv, rounding).map(|c| c.turned(side))
            }
            (false, true) if on_edge(u) => {
                let side = if u < 0.5 { 1.0 } else { -1.0 };
                resolved_cross(jet.du, rounding, jet.duv, twist).map(|c| c.turned(side))
            }
            // Both within their noise, or one short inside the patch: as
            // noisy as it is, the cross product is still a better fallback
            // than +z (a patch small beside its distance from the origin).
            _ => resolved_cross(jet.du, rounding, jet.dv, rounding),
        }
    }

    /// Per axis: below what a partial derivative's component counts as
    /// zero, and its rounding error (see [`BezierPatch::normal`]).
    fn partial_noise(&self) -> PartialNoise {
        let (n, m) = self.degrees();
        let (lo, hi) = self.points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| {
                let p = DVec3::from_array(*p);
                (lo.min(p), hi.max(p))
            },
        );
        // Halves first: the difference of two huge values may overflow.
        let half_extent = hi * 0.5 - lo * 0.5;
        let centre = hi * 0.5 + lo * 0.5;
        // The partials come from the net centred on `centre` (each `P - c`
        // rounded on its own size, and finite: at most `hi / 2 - lo / 2`),
        // so their rounding is on the scale of the patch, not of its
        // distance from the origin.
        let largest = self.points.iter().fold(DVec3::ZERO, |l, p| {
            l.max((DVec3::from_array(*p) - centre).abs())
        });
        // De Casteljau's rounding on coordinates up to `largest`, with a
        // wide margin (`gamma_{n+m+2}` would do for the partials' sums), and
        // the absolute error of subnormal results as its floor.
        let steps = 16.0 * (n + m + 2) as f64;
        let smallest_subnormal = f64::MIN_POSITIVE * f64::EPSILON;
        let rounding =
            (largest * (steps * f64::EPSILON)).max(DVec3::splat(steps * smallest_subnormal));
        PartialNoise {
            centre,
            vanish: (half_extent * 2e-10).max(rounding),
            rounding,
            // `S_uv` carries one more difference quotient.
            twist: rounding * (n.max(m) + 1) as f64,
        }
    }

    /// The diagonal of the net's bounding box: the patch's size.
    pub(crate) fn extent(&self) -> f64 {
        let (lo, hi) = self.points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| {
                let p = DVec3::from_array(*p);
                (lo.min(p), hi.max(p))
            },
        );
        (hi - lo).length()
    }

    /// The same surface with `u` and `v` exchanged: `S'(u, v) = S(v, u)`.
    #[must_use]
    pub fn transpose(&self) -> BezierPatch {
        let (n, m) = (self.degree_u, self.degree_v);
        let order: Vec<(usize, usize)> =
            (0..=n).flat_map(|i| (0..=m).map(move |j| (i, j))).collect();
        BezierPatch {
            degree_u: m,
            degree_v: n,
            points: order.iter().map(|&(i, j)| self.point(i, j)).collect(),
            weights: self
                .weights
                .as_ref()
                .map(|_| order.iter().map(|&(i, j)| self.weight(i, j)).collect()),
        }
    }

    /// Splits at `u = t` into the patches over `[0, t]` and `[t, 1]` in
    /// `u`: every row is split as a curve.
    ///
    /// ```
    /// use gputess::surface::BezierPatch;
    /// let p = BezierPatch::new(2, 1, (0..6).map(|k| [k as f64, (k * k) as f64, 1.0]).collect())?;
    /// let (left, right) = p.split_u(0.25);
    /// assert!((left.eval(1.0, 0.3) - p.eval(0.25, 0.3)).length() < 1e-14);
    /// assert!((right.eval(0.5, 0.7) - p.eval(0.625, 0.7)).length() < 1e-14);
    /// # Ok::<(), gputess::surface::PatchError>(())
    /// ```
    #[must_use]
    pub fn split_u(&self, t: f64) -> (BezierPatch, BezierPatch) {
        let mut left = Vec::with_capacity(4 * (self.degree_u + 1) * (self.degree_v + 1));
        let mut right = Vec::with_capacity(left.capacity());
        for j in 0..=self.degree_v {
            let row = self.row(j);
            let (a, b) = BezierView::new_unchecked(4, &row, None).to_curve().split(t);
            left.extend_from_slice(a.coords());
            right.extend_from_slice(b.coords());
        }
        (
            self.with_homogeneous_net(self.degree_u, self.degree_v, &left),
            self.with_homogeneous_net(self.degree_u, self.degree_v, &right),
        )
    }

    /// Splits at `v = t` (see [`BezierPatch::split_u`]).
    #[must_use]
    pub fn split_v(&self, t: f64) -> (BezierPatch, BezierPatch) {
        let (a, b) = self.transpose().split_u(t);
        (a.transpose(), b.transpose())
    }

    /// Raises the degree in `u` by one without changing the surface (every
    /// row elevated as a curve).
    ///
    /// # Errors
    /// [`PatchError::DegreeTooHigh`] past [`MAX_PATCH_DEGREE`].
    pub fn elevate_u(&self) -> Result<BezierPatch, PatchError> {
        if self.degree_u >= MAX_PATCH_DEGREE {
            return Err(PatchError::DegreeTooHigh {
                degree: self.degree_u + 1,
                max: MAX_PATCH_DEGREE,
            });
        }
        let mut flat = Vec::with_capacity(4 * (self.degree_u + 2) * (self.degree_v + 1));
        for j in 0..=self.degree_v {
            let row = self.row(j);
            let raised = BezierView::new_unchecked(4, &row, None)
                .to_curve()
                .elevate()
                .map_err(|_| PatchError::DegreeTooHigh {
                    degree: self.degree_u + 1,
                    max: MAX_PATCH_DEGREE,
                })?;
            flat.extend_from_slice(raised.coords());
        }
        Ok(self.with_homogeneous_net(self.degree_u + 1, self.degree_v, &flat))
    }

    /// Raises the degree in `v` by one (see [`BezierPatch::elevate_u`]).
    ///
    /// # Errors
    /// [`PatchError::DegreeTooHigh`] past [`MAX_PATCH_DEGREE`].
    pub fn elevate_v(&self) -> Result<BezierPatch, PatchError> {
        Ok(self.transpose().elevate_u()?.transpose())
    }

    /// Boundary curve `edge` as a four-lane homogeneous polynomial curve,
    /// in the direction of increasing parameter: 0 is `v = 0`, 1 is
    /// `u = 1`, 2 is `v = 1`, 3 is `u = 0`.
    pub(crate) fn edge_curve(&self, edge: usize) -> Vec<f64> {
        match edge {
            0 => self.row(0),
            1 => self.column(self.degree_u),
            2 => self.row(self.degree_v),
            _ => self.column(0),
        }
    }

    /// A patch of these degrees from a flat homogeneous net, row after row,
    /// rational exactly when `self` is.
    fn with_homogeneous_net(&self, degree_u: usize, degree_v: usize, flat: &[f64]) -> BezierPatch {
        let lanes: Vec<&[f64]> = flat.chunks(4).collect();
        BezierPatch {
            degree_u,
            degree_v,
            points: lanes
                .iter()
                .map(|h| [h[0] / h[3], h[1] / h[3], h[2] / h[3]])
                .collect(),
            weights: self
                .weights
                .as_ref()
                .map(|_| lanes.iter().map(|h| h[3]).collect()),
        }
    }
}

/// `d` divided by the power of two of its largest component (the same
/// direction, components below 2 in magnitude); zero stays zero and
/// non-finite stays non-finite.
fn direction(d: DVec3) -> DVec3 {
    let exponent = crate::scale::largest_exponent(&d.to_array());
    d.map(|x| crate::scale::scale_by_power_of_two(x, -exponent))
}

/// Per axis, thresholds on the partial derivatives of one patch (see
/// [`BezierPatch::normal`]).
struct PartialNoise {
    /// The middle of the net's bounding box, on which the partials are
    /// formed.
    centre: DVec3,
    /// A partial whose every component is at most this has vanished.
    vanish: DVec3,
    /// The rounding error of `S_u` and `S_v`, per component.
    rounding: DVec3,
    /// The rounding error of `S_uv`, per component.
    twist: DVec3,
}

/// A unit normal and how well rounding determines it.
#[derive(Clone, Copy)]
struct NormalCandidate {
    normal: DVec3,
    /// The cross product's length over the bound on its rounding error
    /// (above 2, rounding moves it by less than half its length).
    confidence: f64,
}

impl NormalCandidate {
    fn turned(self, side: f64) -> Self {
        NormalCandidate {
            normal: side * self.normal,
            ..self
        }
    }
}

/// The unit vector along `a x b`, with its confidence from the errors
/// `e_a`, `e_b` of the components of `a` and `b` (and the cross product's
/// own rounding); `None` where the product is zero or not finite.
///
/// To first order `|fl(a x b) - a x b|_x <= |a_y| e_bz + e_ay |b_z| + |a_z|
/// e_by + e_az |b_y| + 2u (|a_y b_z| + |a_z b_y|)`, and likewise for `y`
/// and `z`. Each vector is first divided by the power of two of its
/// largest component, with its errors, so that nothing overflows.
fn resolved_cross(a: DVec3, e_a: DVec3, b: DVec3, e_b: DVec3) -> Option<NormalCandidate> {
    if !(a.is_finite() && b.is_finite()) {
        return None;
    }
    let scaled = |d: DVec3, e: DVec3| {
        let exponent = crate::scale::largest_exponent(&d.to_array());
        let by = |x: f64| crate::scale::scale_by_power_of_two(x, -exponent);
        (d.map(by), e.map(by))
    };
    let ((a, e_a), (b, e_b)) = (scaled(a, e_a), scaled(b, e_b));
    // |p_y q_z| + |p_z q_y|, and so on: the cross product with every
    // subtraction made an addition of magnitudes.
    let magnitudes = |p: DVec3, q: DVec3| {
        use glam::Vec3Swizzles;
        let (p, q) = (p.abs(), q.abs());
        p.yzx() * q.zxy() + p.zxy() * q.yzx()
    };
    let error = magnitudes(a, e_b)
        + magnitudes(e_a, b)
        + magnitudes(e_a, e_b)
        + magnitudes(a, b) * f64::EPSILON;
    let cross = a.cross(b);
    let largest = cross.abs().max_element();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    // Lengths are within sqrt(3) of the largest components: compared as
    // such, nothing is squared, so nothing underflows. An error that
    // overflowed (a partial far below another axis' noise) leaves the
    // direction unknown: confidence 0.
    let error = 3f64.sqrt() * error.max_element();
    let confidence = if error.is_finite() {
        largest / error
    } else {
        0.0
    };
    Some(NormalCandidate {
        normal: direction(cross).normalize(),
        confidence,
    })
}

fn lanes(p: &[f64]) -> Homogeneous {
    [p[0], p[1], p[2], p[3]]
}

/// The quotient rule on homogeneous `H = (h, w)` and its partials:
/// `S = h / w`, `S_u = (h_u - S w_u) / w`, and
/// `S_uv = (h_uv - S_u w_v - S_v w_u - S w_uv) / w`.
fn project(h: Homogeneous, h_u: Homogeneous, h_v: Homogeneous, h_uv: Homogeneous) -> SurfaceJet {
    let xyz = |a: Homogeneous| DVec3::new(a[0], a[1], a[2]);
    let w = h[3];
    let position = xyz(h) / w;
    let du = (xyz(h_u) - position * h_u[3]) / w;
    let dv = (xyz(h_v) - position * h_v[3]) / w;
    let duv = (xyz(h_uv) - du * h_v[3] - dv * h_u[3] - position * h_uv[3]) / w;
    SurfaceJet {
        position,
        du,
        dv,
        duv,
    }
}
