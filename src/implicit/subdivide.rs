//! Display by subdivision: an adaptive quadtree over the grid that drops a
//! box when interval arithmetic proves f has no zero in it and splits it
//! otherwise, down to the grid's cells.
//!
//! A surviving cell whose corners change sign is contoured exactly as on
//! the full grid, so the polylines are those of [`super::contour`] at the
//! same resolution, found while evaluating a small fraction of the cells.
//! A surviving cell whose corners do not change sign may still hold a
//! piece of the curve (a loop smaller than the cell, a tangency, a curve
//! that enters and leaves through one edge): it is searched further, in
//! `extra_depth` more levels of boxes below the cell, and reported as
//! unresolved unless that search proves it empty. Nothing that may hold a
//! zero is dropped silently.

use super::contour::{cell_crossing, link_segments, CellCase};
use super::{Contours, Grid, ImplicitError, ImplicitFn, Interval};

/// Options of [`subdivide`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubdivisionOptions {
    /// Levels of boxes below a grid cell searched before a cell without a
    /// sign change is reported as unresolved (each level halves the box).
    pub extra_depth: u32,
    /// Most crossing plus unresolved cells before the job stops with
    /// [`ImplicitError::TooManyCrossings`].
    pub max_crossings: u64,
    /// Keep every box proved empty in [`Subdivision::empty_boxes`] (to
    /// draw the quadtree).
    pub record_boxes: bool,
}

impl Default for SubdivisionOptions {
    fn default() -> Self {
        SubdivisionOptions {
            extra_depth: 4,
            max_crossings: super::DEFAULT_MAX_CROSSINGS,
            record_boxes: false,
        }
    }
}

/// A grid cell that subdivision could neither prove empty nor contour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnresolvedCell {
    /// Column of the cell.
    pub i: u32,
    /// Row of the cell.
    pub j: u32,
    /// The cell: [min x, min y, max x, max y].
    pub bounds: [f64; 4],
    /// Whether the search inside the cell found a zero: f changes sign
    /// between two of its points (f continuous there), or is exactly 0 at
    /// one of them (inside the cell, or at a corner no polyline passes).
    pub zero_found: bool,
}

/// What subdivision found.
#[derive(Debug, Clone, PartialEq)]
pub struct Subdivision {
    /// Polylines through the cells whose corners change sign, with the
    /// grid's counts (`cells`: every cell of the grid, each settled by a
    /// box proved empty or skipped, or examined itself).
    pub contours: Contours,
    /// Boxes evaluated (cells examined one by one among them): the work
    /// done, against the grid's `cells`.
    pub boxes: u64,
    /// Cells that may hold a zero the polylines miss.
    pub unresolved: Vec<UnresolvedCell>,
    /// Boxes proved to hold no zero (dropped).
    pub proved_empty: u64,
    /// Those boxes, [min x, min y, max x, max y], when
    /// [`SubdivisionOptions::record_boxes`] asks for them.
    pub empty_boxes: Vec<[f64; 4]>,
}

/// Runs subdivision over `grid` (its resolution is the finest cell size).
///
/// ```
/// use gputess::implicit::{subdivide, Bounds, Expr, Grid};
/// // A circle of radius 0.01, far smaller than the cells.
/// let speck = Expr::parse_2d("(x - 0.3)^2 + (y - 0.2)^2 - 0.0001")?;
/// let grid = Grid::new(Bounds::new([-1.0, -1.0], [1.0, 1.0])?, 16)?;
/// let found = subdivide(&speck, &grid, &Default::default())?;
/// assert!(found.contours.polylines.is_empty());
/// assert_eq!(found.unresolved.len(), 1); // reported, not dropped
/// assert!(found.unresolved[0].zero_found);
/// # Ok::<(), gputess::implicit::ImplicitError>(())
/// ```
///
/// # Errors
/// [`ImplicitError::NoIntervalBounds`] for a function without interval
/// bounds; [`ImplicitError::TooManyCrossings`] past the cap.
pub fn subdivide(
    f: &dyn ImplicitFn,
    grid: &Grid,
    options: &SubdivisionOptions,
) -> Result<Subdivision, ImplicitError> {
    let probe = [Interval::point(0.0); 3];
    if f.interval(&probe).is_none() {
        return Err(ImplicitError::NoIntervalBounds);
    }
    let side = grid.nx.max(grid.ny).next_power_of_two();
    let mut stack = vec![(0u32, 0u32, side)];
    let mut crossings = Vec::new();
    let mut unresolved = Vec::new();
    let mut empty_boxes = Vec::new();
    let (mut proved_empty, mut skipped, mut visited) = (0u64, 0u64, 0u64);
    while let Some((i0, j0, size)) = stack.pop() {
        if i0 >= grid.nx || j0 >= grid.ny {
            continue;
        }
        let (i1, j1) = ((i0 + size).min(grid.nx), (j0 + size).min(grid.ny));
        let (lo, hi) = (grid.node(i0, j0), grid.node(i1, j1));
        visited += 1;
        let range = enclosure(f, lo, hi);
        if range.is_empty() {
            // Defined nowhere on the box: its cells are skipped.
            skipped += u64::from(i1 - i0) * u64::from(j1 - j0);
            continue;
        }
        if !range.contains(0.0) {
            proved_empty += 1;
            if options.record_boxes {
                empty_boxes.push([lo[0], lo[1], hi[0], hi[1]]);
            }
            continue;
        }
        if size > 1 {
            let half = size / 2;
            // Pushed in reverse so that boxes are visited row by row.
            for (di, dj) in [(1, 1), (0, 1), (1, 0), (0, 0)] {
                stack.push((i0 + di * half, j0 + dj * half, half));
            }
            continue;
        }
        let corners = [
            f.value([lo[0], lo[1], 0.0]),
            f.value([hi[0], lo[1], 0.0]),
            f.value([hi[0], hi[1], 0.0]),
            f.value([lo[0], hi[1], 0.0]),
        ];
        if corners.iter().any(|v| v.is_nan()) {
            skipped += 1;
            continue;
        }
        let case = cell_crossing(f, grid, i0, j0, corners);
        if let CellCase::Crossing(cell) = case {
            crossings.push(cell);
        } else if case == CellCase::Discontinuous {
            skipped += 1;
        } else {
            let search = search_cell(
                f,
                lo,
                hi,
                options.extra_depth,
                Some((grid, i0, j0)),
                (lo, hi),
            );
            if !search.empty {
                // A corner where f = 0 exactly that no polyline passes
                // through is a zero found too.
                let nodes = [(i0, j0), (i0 + 1, j0), (i0 + 1, j0 + 1), (i0, j0 + 1)];
                let bare_zero = nodes.iter().zip(corners).any(|(&(ni, nj), v)| {
                    v == 0.0 && !node_has_negative_neighbour(f, grid, ni, nj)
                });
                unresolved.push(UnresolvedCell {
                    i: i0,
                    j: j0,
                    bounds: [lo[0], lo[1], hi[0], hi[1]],
                    zero_found: search.zero_found || bare_zero,
                });
            }
        }
        let found = (crossings.len() + unresolved.len()) as u64;
        if found > options.max_crossings {
            return Err(ImplicitError::TooManyCrossings {
                cells: found,
                cap: options.max_crossings,
            });
        }
    }
    unresolved.sort_by_key(|c| (c.j, c.i));
    Ok(Subdivision {
        contours: Contours {
            polylines: link_segments(grid, &crossings),
            skipped_cells: skipped,
            crossing_cells: crossings.len() as u64,
            cells: u64::from(grid.nx) * u64::from(grid.ny),
        },
        boxes: visited,
        unresolved,
        proved_empty,
        empty_boxes,
    })
}

/// f's enclosure over the box [lo, hi].
fn enclosure(f: &dyn ImplicitFn, lo: [f64; 2], hi: [f64; 2]) -> Interval {
    let b = [
        Interval::new(lo[0], hi[0]),
        Interval::new(lo[1], hi[1]),
        Interval::point(0.0),
    ];
    f.interval(&b).unwrap_or(Interval::ENTIRE)
}

/// What the monotonicity argument proves about a box whose corner values
/// share one sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Proof {
    /// No zero in the box.
    Empty,
    /// No zero except at corners where f = 0 exactly.
    CornerZeros,
    /// f vanishes on all of edge k (0 bottom, 1 right, 2 top, 3 left),
    /// whose corners are 0, and nowhere else.
    EdgeZero(usize),
    /// Nothing.
    Unproved,
}

/// The monotonicity argument on the box [lo, hi] with corner values
/// `corners` (counter-clockwise from the lower left), all of one sign:
/// f defined and continuous on the box and monotone along x (or y) lies
/// between its values on the two edges across that axis, and each edge is
/// cleared by its own enclosure, or by f being monotone along it between
/// two non-zero ends. With an end where f = 0 exactly, f may vanish there;
/// it may also vanish on a flat stretch next to it, which the argument
/// cannot see, so [`Proof::CornerZeros`] is trusted only where a polyline
/// passes through that corner (see `search_cell`), and never when two
/// adjacent corners are zero (f may vanish along their edge, as x^2 does
/// on x = 0).
fn monotone_proof(f: &dyn ImplicitFn, lo: [f64; 2], hi: [f64; 2], corners: [f64; 4]) -> Proof {
    let b = [
        Interval::new(lo[0], hi[0]),
        Interval::new(lo[1], hi[1]),
        Interval::point(0.0),
    ];
    let Some(jet) = f.interval_jet(&b) else {
        return Proof::Unproved;
    };
    if !jet.value.total {
        return Proof::Unproved;
    }
    let one_signed = |d: Interval| !d.is_empty() && (d.lo >= 0.0 || d.hi <= 0.0);
    // An edge: None when not cleared, Some(true) when it may vanish at an
    // end where f = 0, Some(false) when it has no zero.
    let edge_check = |edge: [Interval; 3], along: usize, ends: (f64, f64)| -> Option<bool> {
        let e = f.interval_jet(&edge)?;
        if !e.value.total {
            return None;
        }
        if !e.value.contains(0.0) {
            return Some(false);
        }
        let zero_end = ends.0 == 0.0 || ends.1 == 0.0;
        if !zero_end && one_signed(e.gradient[along]) {
            return Some(false);
        }
        (zero_end && one_signed(e.gradient[along])).then_some(true)
    };
    // Two adjacent zero corners: f may vanish along their whole edge. It
    // does, and only there, when f is monotone along the edge (between two
    // zeros: zero) and strictly monotone across it (away from it: not
    // zero), as f = x on a cell with an edge on x = 0.
    if let Some(k) = (0..4).find(|&k| corners[k] == 0.0 && corners[(k + 1) % 4] == 0.0) {
        let others_nonzero = corners[(k + 2) % 4] != 0.0 && corners[(k + 3) % 4] != 0.0;
        let along = if k % 2 == 0 { 0 } else { 1 };
        let across = 1 - along;
        let at = match k {
            0 => lo[1],
            1 => hi[0],
            2 => hi[1],
            _ => lo[0],
        };
        let mut edge = b;
        edge[across] = Interval::point(at);
        let strict = |d: Interval| !d.is_empty() && (d.lo > 0.0 || d.hi < 0.0);
        let flat = f
            .interval_jet(&edge)
            .is_some_and(|e| e.value.total && one_signed(e.gradient[along]));
        if others_nonzero && flat && strict(jet.gradient[across]) {
            return Proof::EdgeZero(k);
        }
        return Proof::Unproved;
    }
    for axis in 0..2 {
        let d = jet.gradient[axis];
        if !one_signed(d) {
            continue;
        }
        let other = 1 - axis;
        // The corners on the lower and the upper edge across `axis`.
        let ends = if axis == 0 {
            [(corners[0], corners[3]), (corners[1], corners[2])]
        } else {
            [(corners[0], corners[1]), (corners[3], corners[2])]
        };
        let mut results = [None; 2];
        for (k, at) in [lo[axis], hi[axis]].into_iter().enumerate() {
            let mut edge = b;
            edge[axis] = Interval::point(at);
            results[k] = edge_check(edge, other, ends[k]);
        }
        match results {
            [Some(false), Some(false)] => return Proof::Empty,
            [Some(_), Some(_)] => return Proof::CornerZeros,
            _ => {}
        }
    }
    Proof::Unproved
}

/// Whether a lattice neighbour of node (i, j) has f < 0.
fn node_has_negative_neighbour(f: &dyn ImplicitFn, grid: &Grid, i: u32, j: u32) -> bool {
    let candidates = [
        (i.checked_sub(1), Some(j)),
        (Some(i + 1).filter(|&n| n <= grid.nx), Some(j)),
        (Some(i), j.checked_sub(1)),
        (Some(i), Some(j + 1).filter(|&n| n <= grid.ny)),
    ];
    candidates.iter().any(|c| match *c {
        (Some(ni), Some(nj)) => {
            let p = grid.node(ni, nj);
            f.value([p[0], p[1], 0.0]) < 0.0
        }
        _ => false,
    })
}

struct Search {
    empty: bool,
    zero_found: bool,
}

/// Searches the box below grid level: proved empty when every box at
/// `depth` more levels is; a sign change between the corners of any box
/// visited is a zero found.
fn search_cell(
    f: &dyn ImplicitFn,
    lo: [f64; 2],
    hi: [f64; 2],
    depth: u32,
    cell: Option<(&Grid, u32, u32)>,
    outer: ([f64; 2], [f64; 2]),
) -> Search {
    let range = enclosure(f, lo, hi);
    if range.is_empty() || !range.contains(0.0) {
        return Search {
            empty: true,
            zero_found: false,
        };
    }
    let corners = [
        f.value([lo[0], lo[1], 0.0]),
        f.value([hi[0], lo[1], 0.0]),
        f.value([hi[0], hi[1], 0.0]),
        f.value([lo[0], hi[1], 0.0]),
    ];
    let defined: Vec<f64> = corners.into_iter().filter(|v| !v.is_nan()).collect();
    let sign_change = defined.iter().any(|v| *v < 0.0) && defined.iter().any(|v| *v >= 0.0);
    // f = 0 exactly at a corner of the search strictly inside the grid
    // cell is a zero found (zeros on the cell's edges are the neighbours'
    // and the proofs' business).
    let inside = |p: [f64; 2]| (0..2).all(|a| outer.0[a] < p[a] && p[a] < outer.1[a]);
    let points = [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ];
    let interior_zero = points
        .iter()
        .zip(corners)
        .any(|(p, v)| v == 0.0 && inside(*p));
    if interior_zero && range.total {
        return Search {
            empty: false,
            zero_found: true,
        };
    }
    if !sign_change && defined.len() == 4 {
        match monotone_proof(f, lo, hi, corners) {
            Proof::Empty => {
                return Search {
                    empty: true,
                    zero_found: false,
                }
            }
            // Zeros only at corners: inside a grid cell they are zeros the
            // polylines miss; at a grid node they are on a polyline when a
            // neighbouring node is negative (the crossing on that edge
            // lands on the node).
            Proof::CornerZeros => {
                let covered = cell.is_some_and(|(grid, i, j)| {
                    [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                        .iter()
                        .zip(corners)
                        .filter(|(_, v)| *v == 0.0)
                        .all(|(&(ni, nj), _)| node_has_negative_neighbour(f, grid, ni, nj))
                });
                return Search {
                    empty: covered,
                    zero_found: !covered,
                };
            }
            // A zero edge of a grid cell is drawn by the cell across it
            // when that cell's two far corners are negative (its segment
            // then runs along the edge).
            Proof::EdgeZero(k) => {
                let covered = cell.is_some_and(|(grid, i, j)| {
                    let (i, j) = (i64::from(i), i64::from(j));
                    let far = match k {
                        0 => [(i, j - 1), (i + 1, j - 1)],
                        1 => [(i + 2, j), (i + 2, j + 1)],
                        2 => [(i, j + 2), (i + 1, j + 2)],
                        _ => [(i - 1, j), (i - 1, j + 1)],
                    };
                    far.iter().all(|&(ni, nj)| {
                        let inside = ni >= 0
                            && nj >= 0
                            && ni <= i64::from(grid.nx)
                            && nj <= i64::from(grid.ny);
                        inside && {
                            let p = grid.node(ni as u32, nj as u32);
                            f.value([p[0], p[1], 0.0]) < 0.0
                        }
                    })
                });
                return Search {
                    empty: covered,
                    zero_found: !covered,
                };
            }
            Proof::Unproved => {}
        }
    }
    if depth == 0 || sign_change {
        return Search {
            empty: false,
            zero_found: sign_change && range.total,
        };
    }
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let mut result = Search {
        empty: true,
        zero_found: false,
    };
    for (a, b) in [
        ([lo[0], lo[1]], mid),
        ([mid[0], lo[1]], [hi[0], mid[1]]),
        ([lo[0], mid[1]], [mid[0], hi[1]]),
        (mid, hi),
    ] {
        let part = search_cell(f, a, b, depth - 1, None, outer);
        result.empty &= part.empty;
        result.zero_found |= part.zero_found;
        if result.zero_found {
            result.empty = false;
            break;
        }
    }
    result
}
