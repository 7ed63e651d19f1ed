//! Implicit curves f(x, y) = 0 and space curves f = g = 0.
//!
//! A point is easy to classify (the sign of f), but points on the curve
//! are hard to find. This module finds them three ways, each with an f64
//! CPU reference here and, for the first two, a GPU kernel generated from
//! the expression ([`crate::gpu::Engine::classify`],
//! [`crate::gpu::Engine::contour`]):
//!
//! - **sign test** ([`classify`]): inside (f < 0), outside (f > 0) or on
//!   the curve (|f| <= eps |grad f|, i.e. within about eps of it);
//! - **chain coding** ([`contour`]): f on a grid, marching squares with
//!   the cell-centre rule for saddle cells, crossings refined on the edge,
//!   and the pieces linked into ordered polylines, closed loops or open
//!   chains that end on the bounds (or at cells where f is undefined);
//! - **subdivision** ([`subdivide`]): an adaptive quadtree that drops a cell
//!   when interval arithmetic proves f has no zero in it, down to the grid's
//!   cell size, then contours the surviving cells; cells it can neither
//!   prove empty nor resolve are reported;
//! - **space curves** ([`trace_space_curve`]): f(x, y, z) = g(x, y, z) = 0 traced
//!   from seeds of a coarse grid search.
//!
//! ```
//! use gputess::implicit::{contour, Bounds, Expr, Grid};
//! let circle = Expr::parse_2d("x^2 + y^2 - 36")?;
//! let grid = Grid::new(Bounds::new([-8.0, -8.0], [8.0, 8.0])?, 256)?;
//! let curves = contour(&circle, &grid, &Default::default())?;
//! assert_eq!(curves.polylines.len(), 1);
//! assert!(curves.polylines[0].closed);
//! let length = curves.polylines[0].length();
//! assert!((length - 12.0 * std::f64::consts::PI).abs() < 1e-3 * length);
//! # Ok::<(), gputess::implicit::ImplicitError>(())
//! ```

// `!(a < b)` is true when either side is NaN, which is what the checks of
// user data here want; the lint's `partial_cmp` spelling hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod classify;
mod contour;
mod expr;
mod interval;
mod rounding;
mod space;
mod subdivide;
pub mod wgsl;

pub(crate) use classify::check_points;
pub use classify::{check_eps, classify, Class};
pub use contour::{
    contour, link_segments, CellCrossing, ContourOptions, Contours, Polyline2,
    DEFAULT_MAX_CROSSINGS, DISCONTINUITY_RATIO,
};
pub use expr::{Binary, Expr, ExprError, Unary, Var, MAX_NESTING, MAX_NODES};
pub use interval::{Interval, IntervalJet, LIBRARY_ULPS};
pub use space::{
    check_space_options, trace_space_curve, Bounds3, SpaceCurve, SpaceCurves, SpaceOptions,
};
pub use subdivide::{subdivide, Subdivision, SubdivisionOptions, UnresolvedCell};

/// Largest grid resolution (cells along the longer side of the bounds):
/// the GPU's crossing records index cells in 32 bits (32768^2 = 2^30
/// cells). Memory is bounded by rows (the reference holds two rows of
/// values, the GPU a band) and by the crossing cap, not by the grid.
pub const MAX_RESOLUTION: u32 = 32768;

/// What is wrong with an implicit-curve job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImplicitError {
    /// The expression's text is malformed.
    #[error("expression: {0}")]
    Expr(#[from] ExprError),
    /// A function of (x, y, z) given where one of (x, y) is needed.
    #[error("the expression uses z, so it needs {needed} variables; this job takes a function of {dimension}")]
    Dimension {
        /// Variables the expression uses.
        needed: usize,
        /// Variables the job has.
        dimension: usize,
    },
    /// A constant that the GPU's f32 cannot hold.
    #[error("the number {value:e} is outside f32's normal range, which the GPU kernel computes in; use the CPU backend")]
    NumberOutOfGpuRange {
        /// The constant.
        value: f64,
    },
    /// The generated kernel did not validate (a bug here, reported rather
    /// than passed to the driver).
    #[error("generated shader failed validation: {message}")]
    Shader {
        /// naga's report.
        message: String,
    },
    /// A bounds box that is empty, inverted or not finite.
    #[error("bounds {bounds}: {reason}")]
    InvalidBounds {
        /// The bounds as given.
        bounds: String,
        /// What is wrong.
        reason: String,
    },
    /// A grid resolution outside 1..=[`MAX_RESOLUTION`] (plane curves) or
    /// 1..=256 (the seed search of space curves).
    #[error("resolution {resolution}: must be 1 to {max} {what}")]
    InvalidResolution {
        /// What it counts, e.g. `cells along the longer side`.
        what: &'static str,
        /// The resolution given.
        resolution: u64,
        /// The largest accepted.
        max: u32,
    },
    /// More crossing cells than the output cap.
    #[error("the curve crosses {cells} or more cells, over the cap of {cap} (lower the resolution or raise the cap)")]
    TooManyCrossings {
        /// Crossing cells found (a lower bound when the search stopped).
        cells: u64,
        /// The cap.
        cap: u64,
    },
    /// A point to classify with a non-finite coordinate.
    #[error("point {point}: coordinate {axis} is {value}, not a finite number")]
    NonFinitePoint {
        /// Index of the point.
        point: usize,
        /// 0 for x, 1 for y, 2 for z.
        axis: usize,
        /// The value.
        value: f64,
    },
    /// A parameter (band, step, turn) outside its range.
    #[error("{name} is {value:?}; it must be {expected}{}", limits.map(|[a, b]| format!(" ({a:e} to {b:e} here)")).unwrap_or_default())]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Its range, e.g. `a finite number >= 0`.
        expected: &'static str,
        /// The range in numbers, where it depends on the job.
        limits: Option<[f64; 2]>,
    },
    /// Subdivision needs interval bounds, which a closure does not give.
    #[error("subdivision needs interval bounds of the function (an expression has them; a closure does not)")]
    NoIntervalBounds,
    /// A value outside what the GPU's f32 can represent (bounds, points).
    #[error(
        "{what} is {value:e}, outside the range the GPU's f32 computes in; use the CPU backend"
    )]
    OutOfGpuRange {
        /// What it is, e.g. `bounds` or `point 7`.
        what: String,
        /// The value.
        value: f64,
    },
}

/// A function f(x, y[, z]) the CPU reference can contour: a parsed
/// [`Expr`], or any closure through [`FromFn`].
pub trait ImplicitFn: Sync {
    /// f at p = (x, y, z) (z = 0 for curves in the plane); NaN where f is
    /// undefined.
    fn value(&self, p: [f64; 3]) -> f64;

    /// f and its gradient at p; by central differences unless overridden.
    fn jet(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let v = self.value(p);
        let mut g = [0.0; 3];
        for (axis, slot) in g.iter_mut().enumerate() {
            let h = 1e-6 * (1.0 + p[axis].abs());
            let (mut a, mut b) = (p, p);
            a[axis] += h;
            b[axis] -= h;
            *slot = (self.value(a) - self.value(b)) / (2.0 * h);
        }
        (v, g)
    }

    /// An enclosure of f over a box, if the function can give one.
    fn interval(&self, _box: &[Interval; 3]) -> Option<Interval> {
        None
    }

    /// Enclosures of f and its gradient over a box, if the function can
    /// give them.
    fn interval_jet(&self, _box: &[Interval; 3]) -> Option<IntervalJet> {
        None
    }
}

impl ImplicitFn for Expr {
    fn value(&self, p: [f64; 3]) -> f64 {
        Expr::value(self, p)
    }

    fn jet(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        Expr::jet(self, p)
    }

    fn interval(&self, b: &[Interval; 3]) -> Option<Interval> {
        Some(Expr::interval(self, b))
    }

    fn interval_jet(&self, b: &[Interval; 3]) -> Option<IntervalJet> {
        Some(Expr::interval_jet(self, b))
    }
}

/// A closure as an implicit function (CPU only; gradients by central
/// differences; no interval bounds, so no subdivision).
///
/// ```
/// use gputess::implicit::{classify, Class, FromFn};
/// let disc = FromFn(|p: [f64; 3]| p[0].hypot(p[1]) - 1.0);
/// let classes = classify(&disc, &[[0.0, 0.0], [2.0, 0.0], [1.0, 0.0]], 1e-9)?;
/// assert_eq!(classes, [Class::Inside, Class::Outside, Class::On]);
/// # Ok::<(), gputess::implicit::ImplicitError>(())
/// ```
pub struct FromFn<F>(pub F);

impl<F: Fn([f64; 3]) -> f64 + Sync> ImplicitFn for FromFn<F> {
    fn value(&self, p: [f64; 3]) -> f64 {
        let v = (self.0)(p);
        if v.is_finite() {
            v
        } else {
            f64::NAN
        }
    }
}

/// An axis-aligned box [min, max] in the plane, finite with min < max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower-left corner.
    pub min: [f64; 2],
    /// Upper-right corner.
    pub max: [f64; 2],
}

impl Bounds {
    /// Checks the box: finite corners, min < max on both axes, and a
    /// width that does not overflow.
    pub fn new(min: [f64; 2], max: [f64; 2]) -> Result<Self, ImplicitError> {
        let text = format!(
            "[{:?}, {:?}] to [{:?}, {:?}]",
            min[0], min[1], max[0], max[1]
        );
        let invalid = |reason: &str| ImplicitError::InvalidBounds {
            bounds: text.clone(),
            reason: reason.into(),
        };
        if !min.iter().chain(&max).all(|v| v.is_finite()) {
            return Err(invalid("every corner coordinate must be finite"));
        }
        for axis in 0..2 {
            if !(min[axis] < max[axis]) {
                return Err(invalid(&format!(
                    "the box is empty along {}: min must be below max",
                    ["x", "y"][axis]
                )));
            }
            if !(max[axis] - min[axis]).is_finite() {
                return Err(invalid("the box is wider than f64 can measure"));
            }
        }
        Ok(Bounds { min, max })
    }

    /// Width and height.
    pub fn size(&self) -> [f64; 2] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }
}

/// A grid of `nx` x `ny` cells over [`Bounds`]: `resolution` cells along
/// the longer side, the shorter side divided so that cells are as nearly
/// square as whole counts allow.
///
/// Node (i, j) sits at (min_x + i w / nx, min_y + j h / ny).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// The region.
    pub bounds: Bounds,
    /// Cells along x.
    pub nx: u32,
    /// Cells along y.
    pub ny: u32,
}

impl Grid {
    /// A grid of `resolution` cells along the longer side of `bounds`.
    pub fn new(bounds: Bounds, resolution: u32) -> Result<Self, ImplicitError> {
        if resolution == 0 || resolution > MAX_RESOLUTION {
            return Err(ImplicitError::InvalidResolution {
                what: "cells along the longer side of the bounds",
                resolution: u64::from(resolution),
                max: MAX_RESOLUTION,
            });
        }
        let [w, h] = bounds.size();
        let short = |long: f64, short: f64| {
            ((f64::from(resolution) * short / long).round() as u32).clamp(1, resolution)
        };
        let (nx, ny) = if w >= h {
            (resolution, short(w, h))
        } else {
            (short(h, w), resolution)
        };
        let grid = Grid { bounds, nx, ny };
        // Nodes must stay distinct in f64 with room to spare: cells at
        // least 8 f64 steps wide at their coordinates.
        for axis in 0..2 {
            let magnitude = bounds.min[axis].abs().max(bounds.max[axis].abs());
            let cell = grid.spacing()[axis];
            if cell < 8.0 * f64::EPSILON * magnitude {
                return Err(ImplicitError::InvalidBounds {
                    bounds: format!("{:?} to {:?}", bounds.min, bounds.max),
                    reason: format!(
                        "cells of {cell:e} along {} are too small for f64 at coordinates up to {magnitude:e}; lower the resolution",
                        ["x", "y"][axis]
                    ),
                });
            }
        }
        Ok(grid)
    }

    /// The spacing of nodes along x and y.
    pub fn spacing(&self) -> [f64; 2] {
        let [w, h] = self.bounds.size();
        [w / f64::from(self.nx), h / f64::from(self.ny)]
    }

    /// The position of node (i, j), exact at the box's edges.
    pub fn node(&self, i: u32, j: u32) -> [f64; 2] {
        [
            lerp(self.bounds.min[0], self.bounds.max[0], i, self.nx),
            lerp(self.bounds.min[1], self.bounds.max[1], j, self.ny),
        ]
    }

    /// The larger cell side: the distance scale of the grid's answers.
    pub fn cell_size(&self) -> f64 {
        let [hx, hy] = self.spacing();
        hx.max(hy)
    }
}

/// min + (max - min) i / n, exactly min at 0 and max at n.
pub(crate) fn lerp(min: f64, max: f64, i: u32, n: u32) -> f64 {
    if i == n {
        max
    } else {
        min + (max - min) * (f64::from(i) / f64::from(n))
    }
}
