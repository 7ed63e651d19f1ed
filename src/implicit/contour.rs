//! Chain coding: marching squares on a grid, crossings refined on their
//! edges, pieces linked into ordered polylines.
//!
//! **Signs.** A node is negative when f < 0 and non-negative otherwise
//! (f = 0 counts with the outside), so every crossing lies on an edge
//! whose ends have different signs, and no cell is degenerate.
//!
//! **Saddles.** A cell whose negative corners are diagonal (0 and 2, or 1
//! and 3) is ambiguous; f at the cell's centre decides: negative joins
//! the negative corners through the cell, otherwise they are cut off
//! separately.
//!
//! **Orientation.** Segments run with the negative side (inside, f < 0)
//! on their left, so closed loops around a negative region turn
//! counter-clockwise and linking is a walk from each segment's end to the
//! segment that starts there.

use super::{Grid, ImplicitError, ImplicitFn};
use std::collections::HashMap;

/// Default cap on crossing cells of one contouring job (each costs one
/// record of 24 bytes on the device and a few vertices on the host).
pub const DEFAULT_MAX_CROSSINGS: u64 = 1 << 24;

/// Options of [`contour`] (and of the GPU's [`crate::gpu::Engine::contour`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourOptions {
    /// Most crossing cells before the job stops with
    /// [`ImplicitError::TooManyCrossings`].
    pub max_crossings: u64,
}

impl Default for ContourOptions {
    fn default() -> Self {
        ContourOptions {
            max_crossings: DEFAULT_MAX_CROSSINGS,
        }
    }
}

/// A polyline in the plane: `points` in order; when `closed`, the last
/// point joins the first (which is not repeated).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline2 {
    /// The vertices.
    pub points: Vec<[f64; 2]>,
    /// Whether the last point joins the first.
    pub closed: bool,
}

impl Polyline2 {
    /// The sum of its segments' lengths (with the closing one).
    pub fn length(&self) -> f64 {
        let mut total: f64 = self
            .points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        if self.closed && self.points.len() > 1 {
            let (a, b) = (self.points[self.points.len() - 1], self.points[0]);
            total += (b[0] - a[0]).hypot(b[1] - a[1]);
        }
        total
    }

    /// Twice the signed area (closed polylines; positive when the
    /// polyline turns counter-clockwise).
    pub fn signed_area(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|k| {
                let (a, b) = (self.points[k], self.points[(k + 1) % n]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            * 0.5
    }
}

/// The curves found on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Contours {
    /// Closed loops and open chains, in a deterministic order (open chains
    /// first, each group by its first edge).
    pub polylines: Vec<Polyline2>,
    /// Cells skipped: a corner where f is undefined (NaN, infinite), or a
    /// sign change across a pole or jump (see [`DISCONTINUITY_RATIO`]).
    pub skipped_cells: u64,
    /// Cells the curve crosses.
    pub crossing_cells: u64,
    /// Cells of the grid: `skipped_cells` and `crossing_cells` are among
    /// them.
    pub cells: u64,
}

/// One cell that the curve crosses, as the kernels report it: enough to
/// make its segments (see [`link_segments`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellCrossing {
    /// Column of the cell.
    pub i: u32,
    /// Row of the cell.
    pub j: u32,
    /// Bit k set when corner k is negative; corners counter-clockwise from
    /// the lower left: (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1).
    pub negative_corners: u8,
    /// For saddle cells: whether f is negative at the centre.
    pub centre_negative: bool,
    /// Where each crossed edge is cut, as a fraction along it from its
    /// lower (left or bottom) node: edges 0 bottom, 1 right, 2 top, 3 left.
    pub t: [f64; 4],
}

/// Edge k of a cell walked counter-clockwise: (start corner, end corner).
const WALK: [(u8, u8); 4] = [(0, 1), (1, 2), (2, 3), (3, 0)];

impl CellCrossing {
    /// Whether edge k is crossed.
    pub fn crosses(&self, edge: usize) -> bool {
        let (a, b) = WALK[edge];
        self.negative(a) != self.negative(b)
    }

    fn negative(&self, corner: u8) -> bool {
        self.negative_corners & (1 << corner) != 0
    }

    /// The directed segments (from edge, to edge), negative side on the
    /// left.
    pub fn segments(&self) -> Vec<(usize, usize)> {
        let leaving: Vec<usize> = (0..4)
            .filter(|&k| self.negative(WALK[k].0) && !self.negative(WALK[k].1))
            .collect();
        let entering: Vec<usize> = (0..4)
            .filter(|&k| !self.negative(WALK[k].0) && self.negative(WALK[k].1))
            .collect();
        match (leaving.as_slice(), entering.as_slice()) {
            ([l], [e]) => vec![(*l, *e)],
            ([_, _], [_, _]) => leaving
                .iter()
                .map(|&k| {
                    let partner = if self.centre_negative {
                        (k + 1) % 4
                    } else {
                        (k + 3) % 4
                    };
                    (k, partner)
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The key of edge k: (node index << 1) | vertical, unique in the grid.
    fn edge_key(&self, grid: &Grid, edge: usize) -> u64 {
        let (i, j) = (u64::from(self.i), u64::from(self.j));
        let row = u64::from(grid.nx) + 1;
        let (ni, nj, vertical) = match edge {
            0 => (i, j, 0),
            1 => (i + 1, j, 1),
            2 => (i, j + 1, 0),
            _ => (i, j, 1),
        };
        ((nj * row + ni) << 1) | vertical
    }

    /// The point where edge k is cut.
    fn edge_point(&self, grid: &Grid, edge: usize) -> [f64; 2] {
        let (i, j) = (self.i, self.j);
        let (a, b) = match edge {
            0 => (grid.node(i, j), grid.node(i + 1, j)),
            1 => (grid.node(i + 1, j), grid.node(i + 1, j + 1)),
            2 => (grid.node(i, j + 1), grid.node(i + 1, j + 1)),
            _ => (grid.node(i, j), grid.node(i, j + 1)),
        };
        let t = self.t[edge].clamp(0.0, 1.0);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }
}

/// Links the segments of `crossings` into polylines: open chains (from a
/// segment nothing leads into) first, then closed loops, each group in
/// the order of its first edge. Consecutive points within 1e-6 of a cell
/// of each other (crossings on a node) are merged.
pub fn link_segments(grid: &Grid, crossings: &[CellCrossing]) -> Vec<Polyline2> {
    let mut next: HashMap<u64, u64> = HashMap::new();
    let mut points: HashMap<u64, [f64; 2]> = HashMap::new();
    let mut has_incoming: std::collections::HashSet<u64> = Default::default();
    for cell in crossings {
        for (from, to) in cell.segments() {
            let (a, b) = (cell.edge_key(grid, from), cell.edge_key(grid, to));
            points
                .entry(a)
                .or_insert_with(|| cell.edge_point(grid, from));
            points.entry(b).or_insert_with(|| cell.edge_point(grid, to));
            // An edge leaves at most one cell (its two cells walk it in
            // opposite directions); keep the first should inconsistent
            // records ever say otherwise.
            if let std::collections::hash_map::Entry::Vacant(slot) = next.entry(a) {
                slot.insert(b);
                has_incoming.insert(b);
            }
        }
    }
    let mut starts: Vec<u64> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut polylines = Vec::new();
    let walk = |start: u64, next: &mut HashMap<u64, u64>| {
        let mut keys = vec![start];
        let mut at = start;
        while let Some(to) = next.remove(&at) {
            if to == start {
                return (keys, true);
            }
            keys.push(to);
            at = to;
        }
        (keys, false)
    };
    // Crossings on two edges at one node (f = 0 there, or a cut within
    // rounding of the node) are one vertex.
    let merge = 1e-6 * grid.cell_size();
    let same =
        |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).abs() <= merge && (a[1] - b[1]).abs() <= merge;
    let mut make = |keys: Vec<u64>, closed: bool| {
        let mut line: Vec<[f64; 2]> = Vec::with_capacity(keys.len());
        for key in keys {
            let p = points[&key];
            if !line.last().is_some_and(|q| same(q, &p)) {
                line.push(p);
            }
        }
        if closed && line.len() > 1 && same(&line[0], &line[line.len() - 1]) {
            line.pop();
        }
        polylines.push(Polyline2 {
            points: line,
            closed,
        });
    };
    for &start in &starts {
        if !has_incoming.contains(&start) && next.contains_key(&start) {
            let (keys, closed) = walk(start, &mut next);
            make(keys, closed);
        }
    }
    for &start in &starts {
        if next.contains_key(&start) {
            let (keys, closed) = walk(start, &mut next);
            make(keys, closed);
        }
    }
    polylines
}

/// Where f crosses zero on the segment from `a` (value `fa`) to `b`
/// (value `fb`), as a fraction from `a`: regula falsi with the Illinois
/// modification, with a bisection after every step that did not halve the
/// bracket, until the bracket stops shrinking, so the point is on the curve
/// to f64 rounding. A point inside where f is
/// undefined counts as non-negative, like a node.
pub(crate) fn refine_edge(f: &dyn ImplicitFn, a: [f64; 2], b: [f64; 2], fa: f64, fb: f64) -> f64 {
    let at = |t: f64| {
        let v = f.value([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.0]);
        if v.is_nan() {
            f64::MIN_POSITIVE
        } else {
            v
        }
    };
    let negative = |v: f64| v < 0.0;
    let (mut lo, mut hi, mut flo, mut fhi) = (0.0f64, 1.0f64, fa, fb);
    let mut side = 0i8;
    // Regula falsi stalls on steep functions (exp(700 x)); a step that did
    // not halve the bracket is followed by a bisection, so the bracket
    // shrinks to f64 resolution within about 2 x 53 steps.
    let mut slow = false;
    for _ in 0..200 {
        let width = hi - lo;
        let denominator = fhi - flo;
        let mut t = if denominator != 0.0 && !slow {
            lo - flo * (hi - lo) / denominator
        } else {
            0.5 * (lo + hi)
        };
        if !(t > lo && t < hi) {
            t = 0.5 * (lo + hi);
        }
        if t <= lo || t >= hi {
            break;
        }
        let v = at(t);
        if v == 0.0 {
            return t;
        }
        let shrunk = if negative(v) == negative(flo) {
            hi - t
        } else {
            t - lo
        };
        slow = shrunk > 0.5 * width;
        if negative(v) == negative(flo) {
            lo = t;
            flo = v;
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        } else {
            hi = t;
            fhi = v;
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        }
    }
    // The end of the bracket with the smaller |f|.
    if flo.abs() <= fhi.abs() {
        lo
    } else {
        hi
    }
}

/// A crossing must bring |f| down to this fraction of its larger end
/// value; a sign change where |f| stays large is a pole (`1/x`, `tan`) or a
/// jump (`floor`), not a curve. Both backends apply it (the GPU's f32
/// bisection leaves residuals near 1e-6 of the ends, far below it).
pub const DISCONTINUITY_RATIO: f64 = 1e-2;

/// What one cell holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum CellCase {
    /// The corners do not change sign.
    Empty,
    /// The curve crosses the cell.
    Crossing(CellCrossing),
    /// The sign changes across a pole or a jump of f: skipped.
    Discontinuous,
}

/// What cell (i, j) holds, from its corner values.
pub(crate) fn cell_crossing(
    f: &dyn ImplicitFn,
    grid: &Grid,
    i: u32,
    j: u32,
    corners: [f64; 4],
) -> CellCase {
    let mut negative_corners = 0u8;
    for (k, v) in corners.iter().enumerate() {
        if *v < 0.0 {
            negative_corners |= 1 << k;
        }
    }
    if negative_corners == 0 || negative_corners == 15 {
        return CellCase::Empty;
    }
    let centre_negative = if negative_corners == 0b0101 || negative_corners == 0b1010 {
        let [hx, hy] = grid.spacing();
        let c = grid.node(i, j);
        let v = f.value([c[0] + 0.5 * hx, c[1] + 0.5 * hy, 0.0]);
        let v = if v.is_nan() {
            corners.iter().sum::<f64>() * 0.25
        } else {
            v
        };
        v < 0.0
    } else {
        false
    };
    let nodes = [
        grid.node(i, j),
        grid.node(i + 1, j),
        grid.node(i + 1, j + 1),
        grid.node(i, j + 1),
    ];
    let mut cell = CellCrossing {
        i,
        j,
        negative_corners,
        centre_negative,
        t: [0.0; 4],
    };
    // Edges in their canonical direction (from the lower node).
    let canonical = [(0usize, 1usize), (1, 2), (3, 2), (0, 3)];
    for (edge, &(a, b)) in canonical.iter().enumerate() {
        if cell.crosses(edge) {
            let t = refine_edge(f, nodes[a], nodes[b], corners[a], corners[b]);
            let (pa, pb) = (nodes[a], nodes[b]);
            let at = f.value([
                pa[0] + t * (pb[0] - pa[0]),
                pa[1] + t * (pb[1] - pa[1]),
                0.0,
            ]);
            let ends = corners[a].abs().max(corners[b].abs());
            if !(at.abs() <= DISCONTINUITY_RATIO * ends) {
                return CellCase::Discontinuous;
            }
            cell.t[edge] = t;
        }
    }
    CellCase::Crossing(cell)
}

/// Contours f = 0 on `grid` with the f64 reference: every node evaluated,
/// every crossing refined to f64 rounding, pieces linked.
pub fn contour(
    f: &dyn ImplicitFn,
    grid: &Grid,
    options: &ContourOptions,
) -> Result<Contours, ImplicitError> {
    let (nx, ny) = (grid.nx, grid.ny);
    let row = nx as usize + 1;
    let xs: Vec<f64> = (0..=nx).map(|i| grid.node(i, 0)[0]).collect();
    let mut below: Vec<f64> = xs
        .iter()
        .map(|&x| f.value([x, grid.node(0, 0)[1], 0.0]))
        .collect();
    let mut crossings = Vec::new();
    let mut skipped = 0u64;
    for j in 0..ny {
        let y = grid.node(0, j + 1)[1];
        let above: Vec<f64> = xs.iter().map(|&x| f.value([x, y, 0.0])).collect();
        for i in 0..nx {
            let k = i as usize;
            let corners = [below[k], below[k + 1], above[k + 1], above[k]];
            if corners.iter().any(|v| v.is_nan()) {
                skipped += 1;
                continue;
            }
            match cell_crossing(f, grid, i, j, corners) {
                CellCase::Crossing(cell) => {
                    crossings.push(cell);
                    if crossings.len() as u64 > options.max_crossings {
                        return Err(ImplicitError::TooManyCrossings {
                            cells: crossings.len() as u64,
                            cap: options.max_crossings,
                        });
                    }
                }
                CellCase::Discontinuous => skipped += 1,
                CellCase::Empty => {}
            }
        }
        debug_assert_eq!(above.len(), row);
        below = above;
    }
    Ok(Contours {
        polylines: link_segments(grid, &crossings),
        skipped_cells: skipped,
        crossing_cells: crossings.len() as u64,
        cells: u64::from(nx) * u64::from(ny),
    })
}
