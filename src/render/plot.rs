//! The 2D plot's grid, axes and tick marks, as segment lists in world
//! units.

use glam::DVec3;

use super::camera::PlotView;
use super::scene::{Color, LineStyle};
use super::RenderOptions;

const GRID: LineStyle = LineStyle::new(Color([0.0, 0.0, 0.0, 0.09]), 1.0);
const AXES: LineStyle = LineStyle::new(Color([0.0, 0.0, 0.0, 0.7]), 1.25);

/// Tick spacing of about `range / 6`, a 1, 2 or 5 times a power of ten.
///
/// ```text
/// tick_step(1.0) = 0.2, tick_step(10.0) = 2, tick_step(7.0) = 1
/// ```
pub(crate) fn tick_step(range: f64) -> f64 {
    let rough = range / 6.0;
    let power = 10f64.powf(rough.log10().floor());
    let mantissa = rough / power;
    let nice = if mantissa < 1.5 {
        1.0
    } else if mantissa < 3.5 {
        2.0
    } else if mantissa < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * power
}

/// Multiples of `step` inside `[lo, hi]` (at most a few hundred).
fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last.min(first + 400))
        .map(|k| k as f64 * step)
        .collect()
}

/// Segment lists (pairs of points) and their styles: grid lines at every
/// tick, then the axes (through the origin when it is in view, else along
/// the bottom and left edges) with tick marks 5 pixels long.
pub(crate) fn decorations(
    plot: &PlotView,
    options: &RenderOptions,
    grid: bool,
    axes: bool,
) -> Vec<(Vec<DVec3>, LineStyle)> {
    let [x0, x1] = plot.x;
    let [y0, y1] = plot.y;
    let (x_step, y_step) = (tick_step(x1 - x0), tick_step(y1 - y0));
    let (x_ticks, y_ticks) = (ticks(x0, x1, x_step), ticks(y0, y1, y_step));
    let mut out = Vec::new();
    if grid {
        let mut lines = Vec::new();
        for &x in &x_ticks {
            lines.push(DVec3::new(x, y0, 0.0));
            lines.push(DVec3::new(x, y1, 0.0));
        }
        for &y in &y_ticks {
            lines.push(DVec3::new(x0, y, 0.0));
            lines.push(DVec3::new(x1, y, 0.0));
        }
        out.push((lines, GRID));
    }
    if axes {
        let x_axis = if (y0..=y1).contains(&0.0) { 0.0 } else { y0 };
        let y_axis = if (x0..=x1).contains(&0.0) { 0.0 } else { x0 };
        let tick_x = 5.0 * (x1 - x0) / f64::from(options.width);
        let tick_y = 5.0 * (y1 - y0) / f64::from(options.height);
        let mut lines = vec![
            DVec3::new(x0, x_axis, 0.0),
            DVec3::new(x1, x_axis, 0.0),
            DVec3::new(y_axis, y0, 0.0),
            DVec3::new(y_axis, y1, 0.0),
        ];
        for &x in &x_ticks {
            lines.push(DVec3::new(x, x_axis - tick_y, 0.0));
            lines.push(DVec3::new(x, x_axis + tick_y, 0.0));
        }
        for &y in &y_ticks {
            lines.push(DVec3::new(y_axis - tick_x, y, 0.0));
            lines.push(DVec3::new(y_axis + tick_x, y, 0.0));
        }
        out.push((lines, AXES));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_steps_are_one_two_five() {
        assert_eq!(tick_step(1.0), 0.2);
        assert_eq!(tick_step(10.0), 2.0);
        assert_eq!(tick_step(7.0), 1.0);
        assert_eq!(tick_step(0.03), 0.005);
        assert_eq!(ticks(-0.1, 1.05, 0.2).len(), 6);
    }
}
