//! Space curves as the intersection of two implicit surfaces,
//! f(x, y, z) = 0 and g(x, y, z) = 0, traced as 3D polylines.
//!
//! Seeds come from a coarse grid search: in every cell where both f and g
//! change sign between corners, a Newton projection from the cell's centre
//! onto both surfaces. From a seed the tracer steps along the tangent
//! grad f x grad g (predictor) and projects back onto both surfaces by
//! Newton's method with the minimum-norm step (corrector), shortening the
//! step where the tangent turns fast. A curve closes when it comes back to
//! its seed heading the same way; otherwise it is traced both ways from
//! the seed until it leaves the bounds. Seeds near a curve already traced
//! are skipped. The tangent keeps its previous orientation, so the tracer
//! goes straight through a double point (where the surfaces touch and the
//! cross product vanishes), as on Viviani's curve.

use super::{ImplicitError, ImplicitFn};

/// An axis-aligned box in space, finite with min < max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds3 {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Bounds3 {
    /// Checks the box like [`super::Bounds::new`].
    pub fn new(min: [f64; 3], max: [f64; 3]) -> Result<Self, ImplicitError> {
        let text = format!("{min:?} to {max:?}");
        let invalid = |reason: String| ImplicitError::InvalidBounds {
            bounds: text.clone(),
            reason,
        };
        if !min.iter().chain(&max).all(|v| v.is_finite()) {
            return Err(invalid("every corner coordinate must be finite".into()));
        }
        for axis in 0..3 {
            if !(min[axis] < max[axis]) || !(max[axis] - min[axis]).is_finite() {
                return Err(invalid(format!(
                    "the box is empty or too wide along {}: min must be below max",
                    ["x", "y", "z"][axis]
                )));
            }
        }
        Ok(Bounds3 { min, max })
    }

    fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }

    /// The length of the box's diagonal, scaled so that it neither
    /// overflows nor underflows for any box of finite corners (squaring
    /// sides of 1e160 or 1e-160 would).
    fn diagonal(&self) -> f64 {
        let side = sub(self.max, self.min);
        let largest = side.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
        if largest == 0.0 || !largest.is_finite() {
            return largest;
        }
        largest * norm(side.map(|s| s / largest))
    }
}

/// Options of [`trace_space_curve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpaceOptions {
    /// Cells of the seed search along the longest side of the bounds.
    pub resolution: u32,
    /// Longest step along the curve, from `1e-6` to `0.25` times the
    /// bounds' diagonal; `None`: 1/8 of the smallest seed cell, kept in
    /// that range.
    pub step: Option<f64>,
    /// Largest turn of the tangent over one step, in radians.
    pub max_turn: f64,
    /// Most points of all curves together (the curve being traced when
    /// the budget runs out is reported as truncated, and tracing stops).
    pub max_points: usize,
}

impl Default for SpaceOptions {
    fn default() -> Self {
        SpaceOptions {
            resolution: 16,
            step: None,
            max_turn: 0.05,
            max_points: 1_000_000,
        }
    }
}

/// One traced curve.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceCurve {
    /// The vertices, on both surfaces to Newton's convergence.
    pub points: Vec<[f64; 3]>,
    /// Whether the last point joins the first (not repeated).
    pub closed: bool,
    /// Whether tracing stopped at [`SpaceOptions::max_points`] or at a
    /// point where the corrector failed, rather than closing or leaving
    /// the bounds.
    pub truncated: bool,
}

impl SpaceCurve {
    /// The polyline's length (with the closing segment).
    pub fn length(&self) -> f64 {
        let mut total: f64 = self.points.windows(2).map(|w| norm(sub(w[1], w[0]))).sum();
        if self.closed && self.points.len() > 1 {
            total += norm(sub(self.points[0], self.points[self.points.len() - 1]));
        }
        total
    }
}

/// What the tracer found.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceCurves {
    /// The curves.
    pub curves: Vec<SpaceCurve>,
    /// Seed cells of the grid search (both f and g change sign).
    pub seed_cells: usize,
    /// Points where f or g (or a gradient) was undefined during the search.
    pub undefined_points: usize,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

struct Tracer<'a> {
    f: &'a dyn ImplicitFn,
    g: &'a dyn ImplicitFn,
    bounds: Bounds3,
    /// Distance at which a point counts as on both surfaces.
    tolerance: f64,
}

impl Tracer<'_> {
    /// Newton's method with the minimum-norm step onto f = g = 0 (damped
    /// where the gradients are nearly parallel); `None` when it does not
    /// converge within 30 steps or leaves `reach` of `start`.
    fn project(&self, start: [f64; 3], reach: f64) -> Option<[f64; 3]> {
        let mut p = start;
        for _ in 0..30 {
            let (fv, gf) = self.f.jet(p);
            let (gv, gg) = self.g.jet(p);
            if fv.is_nan() || gv.is_nan() {
                return None;
            }
            let (nf, ng) = (norm(gf), norm(gg));
            if nf == 0.0 || ng == 0.0 {
                return None;
            }
            if fv.abs() <= self.tolerance * nf && gv.abs() <= self.tolerance * ng {
                return Some(p);
            }
            // Each equation divided by its gradient's norm, so that the
            // step does not depend on how f and g are scaled; then solve
            // (J J^T + mu I) c = -F, step = J^T c.
            let (fv, gf) = (fv / nf, gf.map(|c| c / nf));
            let (gv, gg) = (gv / ng, gg.map(|c| c / ng));
            let (a, b, d) = (dot(gf, gf), dot(gf, gg), dot(gg, gg));
            let mu = 1e-12 * (a + d);
            let (a, d) = (a + mu, d + mu);
            let det = a * d - b * b;
            if !(det > 0.0) {
                return None;
            }
            let c0 = (-fv * d + gv * b) / det;
            let c1 = (-gv * a + fv * b) / det;
            let step = add_scaled([c0 * gf[0], c0 * gf[1], c0 * gf[2]], gg, c1);
            p = add_scaled(p, step, 1.0);
            if !(norm(sub(p, start)) <= reach) {
                return None;
            }
        }
        None
    }

    /// The unit tangent at p, oriented along `previous` when given.
    fn tangent(&self, p: [f64; 3], previous: Option<[f64; 3]>) -> Option<[f64; 3]> {
        let (_, gf) = self.f.jet(p);
        let (_, gg) = self.g.jet(p);
        let t = cross(gf, gg);
        let n = norm(t);
        let scale = norm(gf) * norm(gg);
        if !(n > 1e-9 * scale) || !n.is_finite() {
            // At (or next to) a double point: keep going straight.
            return previous;
        }
        let mut t = [t[0] / n, t[1] / n, t[2] / n];
        if let Some(prev) = previous {
            if dot(t, prev) < 0.0 {
                t = [-t[0], -t[1], -t[2]];
            }
        }
        Some(t)
    }

    /// Traces from `seed` along `direction`: (points after the seed,
    /// closed, truncated).
    fn march(
        &self,
        seed: [f64; 3],
        direction: [f64; 3],
        options: &SpaceOptions,
        max_step: f64,
        budget: usize,
    ) -> (Vec<[f64; 3]>, bool, bool) {
        let mut points = Vec::new();
        let (mut p, mut t) = (seed, direction);
        let mut h = max_step;
        let mut travelled = 0.0;
        let min_step = max_step / 1024.0;
        while points.len() < budget {
            let predicted = add_scaled(p, t, h);
            let next = self
                .project(predicted, 2.0 * h)
                .and_then(|q| self.tangent(q, Some(t)).map(|tq| (q, tq)));
            let Some((q, tq)) = next else {
                if h > min_step {
                    h *= 0.5;
                    continue;
                }
                return (points, false, true);
            };
            let turn = dot(t, tq).clamp(-1.0, 1.0).acos();
            let chord = norm(sub(q, p));
            if (turn > options.max_turn || chord > 1.5 * h) && h > min_step {
                h *= 0.5;
                continue;
            }
            if !self.bounds.contains(q) {
                return (points, false, false);
            }
            travelled += chord;
            // Back at the seed, heading the same way: closed.
            let to_seed = norm(sub(seed, q));
            if travelled > 4.0 * max_step && to_seed < 1.01 * h && dot(tq, direction) > 0.5 {
                return (points, true, false);
            }
            points.push(q);
            p = q;
            t = tq;
            if turn < options.max_turn / 3.0 {
                h = (h * 1.5).min(max_step);
            }
        }
        (points, false, true)
    }
}

/// Checks `options` against `bounds` as [`trace_space_curve`] does, before
/// any work: for callers that tell bad options apart from failures.
///
/// ```
/// use gputess::implicit::{check_space_options, Bounds3, SpaceOptions};
/// let bounds = Bounds3::new([-1.0; 3], [1.0; 3])?;
/// assert!(check_space_options(&bounds, &SpaceOptions::default()).is_ok());
/// let long_step = SpaceOptions { step: Some(10.0), ..Default::default() };
/// assert!(check_space_options(&bounds, &long_step).is_err());
/// # Ok::<(), gputess::implicit::ImplicitError>(())
/// ```
///
/// # Errors
/// As [`trace_space_curve`]'s: a resolution outside 1..=256, a turn outside
/// (0, 1], a step outside a millionth to a quarter of the diagonal.
pub fn check_space_options(bounds: &Bounds3, options: &SpaceOptions) -> Result<(), ImplicitError> {
    seed_grid(bounds, options).map(drop)
}

/// The seed grid's cells along each axis, their size, and the longest step.
struct SeedGrid {
    counts: [u32; 3],
    cell: [f64; 3],
    max_step: f64,
}

fn seed_grid(bounds: &Bounds3, options: &SpaceOptions) -> Result<SeedGrid, ImplicitError> {
    if options.resolution == 0 || options.resolution > 256 {
        return Err(ImplicitError::InvalidResolution {
            what: "seed cells along the longer side of a space curve's bounds",
            resolution: u64::from(options.resolution),
            max: 256,
        });
    }
    if !(options.max_turn > 0.0 && options.max_turn <= 1.0) {
        return Err(ImplicitError::InvalidParameter {
            name: "max turn",
            value: options.max_turn,
            expected: "in (0, 1] radians",
            limits: None,
        });
    }
    let size = sub(bounds.max, bounds.min);
    let longest = size.iter().copied().fold(0.0, f64::max);
    let counts: [u32; 3] = std::array::from_fn(|axis| {
        ((f64::from(options.resolution) * size[axis] / longest).round() as u32).max(1)
    });
    let cell = [
        size[0] / f64::from(counts[0]),
        size[1] / f64::from(counts[1]),
        size[2] / f64::from(counts[2]),
    ];
    // A step below 1e-6 of the box would need millions of points per
    // curve; one over a quarter of it would jump between curves. The
    // default, an eighth of the smallest seed cell, is kept inside (a thin
    // slab's cells are thin).
    let diagonal = bounds.diagonal();
    let (shortest, longest) = (1e-6 * diagonal, 0.25 * diagonal);
    let max_step = options
        .step
        .unwrap_or_else(|| (cell[0].min(cell[1]).min(cell[2]) / 8.0).clamp(shortest, longest));
    if !(max_step >= shortest && max_step <= longest) {
        return Err(ImplicitError::InvalidParameter {
            name: "step",
            value: max_step,
            expected: "from a millionth to a quarter of the bounds' diagonal",
            limits: Some([shortest, longest]),
        });
    }
    Ok(SeedGrid {
        counts,
        cell,
        max_step,
    })
}

/// Traces the curves f = g = 0 inside `bounds`.
///
/// ```
/// use gputess::implicit::{trace_space_curve, Bounds3, Expr};
/// // A unit circle: the sphere of radius 1 cut by the plane z = 0.
/// let sphere = Expr::parse("x^2 + y^2 + z^2 - 1")?;
/// let plane = Expr::parse("z")?;
/// let bounds = Bounds3::new([-2.0; 3], [2.0; 3])?;
/// let found = trace_space_curve(&sphere, &plane, &bounds, &Default::default())?;
/// assert_eq!(found.curves.len(), 1);
/// assert!(found.curves[0].closed);
/// assert!((found.curves[0].length() - 2.0 * std::f64::consts::PI).abs() < 1e-3);
/// # Ok::<(), gputess::implicit::ImplicitError>(())
/// ```
///
/// # Errors
/// A resolution outside 1..=256, a step or turn that is not positive.
pub fn trace_space_curve(
    f: &dyn ImplicitFn,
    g: &dyn ImplicitFn,
    bounds: &Bounds3,
    options: &SpaceOptions,
) -> Result<SpaceCurves, ImplicitError> {
    let SeedGrid {
        counts,
        cell,
        max_step,
    } = seed_grid(bounds, options)?;
    let tracer = Tracer {
        f,
        g,
        bounds: *bounds,
        tolerance: 1e-12 * bounds.diagonal(),
    };
    let node = |i: u32, j: u32, k: u32| {
        [
            bounds.min[0] + f64::from(i) * cell[0],
            bounds.min[1] + f64::from(j) * cell[1],
            bounds.min[2] + f64::from(k) * cell[2],
        ]
    };
    // Signs at every node of the seed grid.
    let (nx, ny, nz) = (counts[0] + 1, counts[1] + 1, counts[2] + 1);
    let index = |i: u32, j: u32, k: u32| ((k * ny + j) * nx + i) as usize;
    let mut values = Vec::with_capacity((nx * ny * nz) as usize);
    let mut undefined_points = 0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = node(i, j, k);
                let (a, b) = (f.value(p), g.value(p));
                if a.is_nan() || b.is_nan() {
                    undefined_points += 1;
                }
                values.push((a, b));
            }
        }
    }
    let mut seeds = Vec::new();
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let corners: Vec<(f64, f64)> = (0..8)
                    .map(|c| values[index(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))])
                    .collect();
                let changes = |pick: fn(&(f64, f64)) -> f64| {
                    let v: Vec<f64> = corners.iter().map(pick).filter(|v| !v.is_nan()).collect();
                    v.iter().any(|x| *x < 0.0) && v.iter().any(|x| *x >= 0.0)
                };
                if changes(|c| c.0) && changes(|c| c.1) {
                    seeds.push(add_scaled(node(i, j, k), cell, 0.5));
                }
            }
        }
    }
    let seed_cells = seeds.len();
    let cell_diagonal = norm(cell);
    // Points of the curves traced so far, hashed by cells of the step.
    let mut traced: std::collections::HashMap<[i64; 3], Vec<[f64; 3]>> = Default::default();
    let key = |p: [f64; 3]| {
        [
            (p[0] / max_step).floor() as i64,
            (p[1] / max_step).floor() as i64,
            (p[2] / max_step).floor() as i64,
        ]
    };
    let near_traced = |p: [f64; 3], traced: &std::collections::HashMap<[i64; 3], Vec<[f64; 3]>>| {
        let c = key(p);
        (-2..=2).any(|dx| {
            (-2..=2).any(|dy| {
                (-2..=2).any(|dz| {
                    traced
                        .get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        .is_some_and(|pts| pts.iter().any(|q| norm(sub(*q, p)) < 2.0 * max_step))
                })
            })
        })
    };
    let mut curves = Vec::new();
    let mut budget = options.max_points;
    for centre in seeds {
        if budget == 0 {
            break;
        }
        let Some(seed) = tracer.project(centre, cell_diagonal) else {
            continue;
        };
        if !bounds.contains(seed) || near_traced(seed, &traced) {
            continue;
        }
        // Only where the surfaces cross at a clear angle: at a tangency
        // (the sphere on a tangent plane) the "curve" is a point that
        // Newton's tolerance smears into a blob.
        let (_, gf) = f.jet(seed);
        let (_, gg) = g.jet(seed);
        if !(norm(cross(gf, gg)) > 1e-4 * norm(gf) * norm(gg)) {
            continue;
        }
        let Some(direction) = tracer.tangent(seed, None) else {
            continue;
        };
        let (forward, closed, truncated) = tracer.march(seed, direction, options, max_step, budget);
        let mut points = Vec::new();
        let mut truncated = truncated;
        if closed {
            points.push(seed);
            points.extend(forward);
        } else {
            let back = [-direction[0], -direction[1], -direction[2]];
            let left = budget.saturating_sub(forward.len());
            let (backward, _, cut) = tracer.march(seed, back, options, max_step, left);
            truncated |= cut;
            points.extend(backward.into_iter().rev());
            points.push(seed);
            points.extend(forward);
        }
        budget = budget.saturating_sub(points.len());
        for p in &points {
            traced.entry(key(*p)).or_default().push(*p);
        }
        curves.push(SpaceCurve {
            points,
            closed,
            truncated,
        });
    }
    Ok(SpaceCurves {
        curves,
        seed_cells,
        undefined_points,
    })
}
