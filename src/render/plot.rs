//! The 2D plot's grid, axes and tick marks, as segment lists in world
//! units.

use glam::DVec3;

use super::camera::PlotView;
use super::scene::{Color, LineStyle};
use super::RenderOptions;

const GRID: LineStyle = LineStyle::new(Color([0.0, 0.0, 0.0, 0.09]), 1.0);
const AXES: LineStyle = LineStyle::new(Color([0.0, 0.0, 0.0, 0.7]), 1.25);
const LABELS: LineStyle = LineStyle::new(Color([0.0, 0.0, 0.0, 0.75]), 1.2);

/// Height of a tick label's digits, in pixels.
const LABEL_HEIGHT: f64 = 8.0;
/// Gap between an axis and its labels, in pixels.
const LABEL_GAP: f64 = 8.0;

/// The strokes of a seven-segment glyph, on a 4 x 6 cell (x right, y up),
/// as pairs of end points; a dot is a segment of length zero.
fn glyph(c: char) -> &'static [[(f64, f64); 2]] {
    const A: [(f64, f64); 2] = [(0.0, 6.0), (4.0, 6.0)];
    const B: [(f64, f64); 2] = [(4.0, 6.0), (4.0, 3.0)];
    const C: [(f64, f64); 2] = [(4.0, 3.0), (4.0, 0.0)];
    const D: [(f64, f64); 2] = [(0.0, 0.0), (4.0, 0.0)];
    const E: [(f64, f64); 2] = [(0.0, 3.0), (0.0, 0.0)];
    const F: [(f64, f64); 2] = [(0.0, 6.0), (0.0, 3.0)];
    const G: [(f64, f64); 2] = [(0.0, 3.0), (4.0, 3.0)];
    const DOT: [(f64, f64); 2] = [(0.5, 0.0), (0.5, 0.0)];
    // A narrow one with a flag, so that it reads as 1, not as I.
    const ONE: [[(f64, f64); 2]; 2] = [[(1.5, 6.0), (1.5, 0.0)], [(0.0, 4.5), (1.5, 6.0)]];
    match c {
        '0' => &[A, B, C, D, E, F],
        '1' => &ONE,
        'E' => &[A, F, G, E, D],
        '2' => &[A, B, G, E, D],
        '3' => &[A, B, G, C, D],
        '4' => &[F, G, B, C],
        '5' => &[A, F, G, C, D],
        '6' => &[A, F, G, E, D, C],
        '7' => &[A, B, C],
        '8' => &[A, B, C, D, E, F, G],
        '9' => &[A, B, C, D, F, G],
        '-' => &[G],
        '.' => &[DOT],
        _ => &[],
    }
}

/// How wide a glyph is, in glyph units.
fn advance(c: char) -> f64 {
    match c {
        '.' => 1.0,
        '1' => 1.5,
        _ => 4.0,
    }
}

/// How wide `text` is in glyph units (2 between characters).
fn text_width(text: &str) -> f64 {
    text.chars().map(advance).sum::<f64>() + 2.0 * (text.chars().count().saturating_sub(1)) as f64
}

/// The most decimals a label is formatted with: 17 significant digits
/// below the smallest subnormal's 324th decimal.
const MAX_DECIMALS: usize = 341;

/// Labels longer than this are not drawn (they would not be read).
const LONGEST_LABEL: usize = 9;

/// The label of tick value `value` on an axis of tick spacing `step`
/// whose ticks reach `largest` in magnitude: as many decimals as the step
/// needs, no "-0"; in powers of ten (`1.5E-12`) when plain digits would be
/// long.
fn tick_label(value: f64, step: f64, largest: f64) -> String {
    let zero = |text: &str| {
        text.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
    };
    // At most what any f64 needs (a step of 0 or a subnormal one, from a
    // view a few subnormals wide, would ask for more than `format!` takes).
    let decimals = ((-step.log10()).ceil().max(0.0) as usize).min(MAX_DECIMALS);
    let plain = format!("{value:.decimals$}");
    if plain.len() <= 7 || largest < 1e7 && decimals <= 4 {
        return if zero(&plain) {
            plain.trim_start_matches('-').to_string()
        } else {
            plain
        };
    }
    if value == 0.0 || zero(&plain) {
        return "0".into();
    }
    let exponent = largest.log10().floor();
    let mantissa_decimals = ((exponent - step.log10().floor()).max(0.0) as usize).min(MAX_DECIMALS);
    let mantissa = value / 10f64.powf(exponent);
    format!("{mantissa:.mantissa_decimals$}E{exponent}")
}

/// Segments drawing `text` with its lower-left corner at `origin` (world),
/// `unit` world units per glyph unit along x and y.
fn text_segments(text: &str, origin: DVec3, unit: (f64, f64), out: &mut Vec<DVec3>) {
    let mut x = 0.0;
    for c in text.chars() {
        for [(ax, ay), (bx, by)] in glyph(c) {
            out.push(origin + DVec3::new((x + ax) * unit.0, ay * unit.1, 0.0));
            out.push(origin + DVec3::new((x + bx) * unit.0, by * unit.1, 0.0));
        }
        x += advance(c) + 2.0;
    }
}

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
/// the bottom and left edges) with tick marks 5 pixels long and the ticks'
/// values (below the x axis and left of the y axis, or inside the plot
/// when an axis lies on the image's edge; none where they would leave the
/// image or cross the other axis).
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
        // World units per pixel, and per glyph unit.
        let (px, py) = (
            (x1 - x0) / f64::from(options.width),
            (y1 - y0) / f64::from(options.height),
        );
        let unit = (px * LABEL_HEIGHT / 6.0, py * LABEL_HEIGHT / 6.0);
        let mut text = Vec::new();
        let below = x_axis > y0 + (LABEL_GAP + LABEL_HEIGHT + 2.0) * py;
        let largest = |ticks: &[f64]| ticks.iter().fold(0.0f64, |a, t| a.max(t.abs()));
        let x_labels: Vec<String> = x_ticks
            .iter()
            .map(|&x| tick_label(x, x_step, largest(&x_ticks)))
            .collect();
        let y_labels: Vec<String> = y_ticks
            .iter()
            .map(|&y| tick_label(y, y_step, largest(&y_ticks)))
            .collect();
        // Every k-th label, so that neighbours keep 6 pixels apart; none
        // when they would be too long to read.
        let every = |labels: &[String], spacing_px: f64, width: &dyn Fn(&str) -> f64| {
            if labels.iter().any(|l| l.len() > LONGEST_LABEL) {
                return usize::MAX;
            }
            let widest = labels.iter().map(|l| width(l)).fold(0.0, f64::max);
            ((widest + 6.0) / spacing_px.max(1e-9)).ceil().max(1.0) as usize
        };
        let x_every = every(&x_labels, x_step / px, &|l| {
            text_width(l) * LABEL_HEIGHT / 6.0
        });
        let y_every = every(&y_labels, y_step / py, &|_| LABEL_HEIGHT);
        for (&x, label) in x_ticks.iter().zip(&x_labels) {
            let half = 0.5 * text_width(label) * unit.0;
            let crosses = (x - y_axis).abs() < 0.5 * x_step && y_axis > x0;
            let index = (x / x_step).round() as i64;
            if x_every == usize::MAX
                || index.rem_euclid(x_every as i64) != 0
                || crosses
                || x - half < x0 + px
                || x + half > x1 - px
            {
                continue;
            }

            let y = if below {
                x_axis - (LABEL_GAP + LABEL_HEIGHT) * py
            } else {
                x_axis + LABEL_GAP * py
            };
            text_segments(label, DVec3::new(x - half, y, 0.0), unit, &mut text);
        }
        for (&y, label) in y_ticks.iter().zip(&y_labels) {
            let width = text_width(label) * unit.0;
            let left = y_axis - LABEL_GAP * px - width;
            // Left of the axis, centred on the tick; or, when the axis lies
            // on the left edge, inside and just above the tick, which then
            // underlines the label rather than reading as a minus sign.
            let (x, bottom) = if left > x0 + px {
                (left, y - 0.5 * LABEL_HEIGHT * py)
            } else {
                (y_axis + 3.0 * px, y + 3.0 * py)
            };
            let crosses = (y - x_axis).abs() < 0.5 * y_step && x_axis > y0;
            let index = (y / y_step).round() as i64;
            if y_every == usize::MAX
                || index.rem_euclid(y_every as i64) != 0
                || crosses
                || bottom < y0 + py
                || bottom + LABEL_HEIGHT * py > y1 - py
                || x + width > x1 - px
            {
                continue;
            }
            text_segments(label, DVec3::new(x, bottom, 0.0), unit, &mut text);
        }
        out.push((text, LABELS));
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

    #[test]
    fn tick_labels_have_the_decimals_of_their_step() {
        assert_eq!(tick_label(0.4000000001, 0.2, 1.0), "0.4");
        assert_eq!(tick_label(-0.0, 0.5, 2.0), "0.0");
        assert_eq!(tick_label(-1e-17, 0.05, 1.0), "0.00");
        assert_eq!(tick_label(20.0, 5.0, 30.0), "20");
        assert_eq!(tick_label(-3.0, 1.0, 5.0), "-3");
        assert_eq!(tick_label(1.5e-12, 5e-13, 4e-12), "1.5E-12");
        assert_eq!(tick_label(3e9, 5e8, 3e9), "3.0E9");
        assert_eq!(text_width("-1.5"), 4.0 + 1.5 + 1.0 + 4.0 + 6.0);
    }
}
