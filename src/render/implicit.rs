//! Scenes of implicit curves: polylines from chain coding or subdivision
//! in a plot of their bounds, unresolved cells shaded; space curves in 3D.

use glam::DVec3;

use super::scene::{Color, LineStyle, Scene, SceneFill, ScenePolyline, View};
use crate::implicit::{Bounds, Bounds3, Polyline2, SpaceCurve, UnresolvedCell};

/// The curve's colour in these scenes.
pub const CURVE_COLOR: Color = Color([0.0, 0.447, 0.698, 1.0]);
/// Cells subdivision could not resolve.
pub const UNRESOLVED_COLOR: Color = Color([0.835, 0.369, 0.0, 0.55]);

/// A plot of `bounds` (equal aspect) with the polylines and, shaded, the
/// unresolved cells.
#[must_use]
pub fn contour_scene(
    polylines: &[Polyline2],
    unresolved: &[UnresolvedCell],
    bounds: &Bounds,
    width: f32,
) -> Scene {
    let mut scene = Scene::new(View::Plot {
        x: Some([bounds.min[0], bounds.max[0]]),
        y: Some([bounds.min[1], bounds.max[1]]),
        equal_aspect: true,
        grid: true,
        axes: true,
    });
    for cell in unresolved {
        let [x0, y0, x1, y1] = cell.bounds;
        scene.fills.push(SceneFill {
            points: vec![
                DVec3::new(x0, y0, 0.0),
                DVec3::new(x1, y0, 0.0),
                DVec3::new(x1, y1, 0.0),
                DVec3::new(x0, y1, 0.0),
            ],
            color: UNRESOLVED_COLOR,
        });
    }
    for line in polylines.iter().filter(|l| l.points.len() > 1) {
        let mut p = ScenePolyline::new(
            line.points
                .iter()
                .map(|q| DVec3::new(q[0], q[1], 0.0))
                .collect(),
            LineStyle::new(CURVE_COLOR, width),
        );
        p.closed = line.closed;
        scene.polylines.push(p);
    }
    scene
}

/// The space curves in the default 3D view, with the box's edges for
/// reference.
#[must_use]
pub fn space_scene(curves: &[SpaceCurve], bounds: &Bounds3, width: f32) -> Scene {
    let mut scene = Scene::new(View::DEFAULT_ORBIT);
    let (lo, hi) = (DVec3::from(bounds.min), DVec3::from(bounds.max));
    let corner = |k: u32| {
        DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let frame = LineStyle::new(Color([0.6, 0.6, 0.65, 1.0]), 1.0);
    for a in 0..8u32 {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                scene
                    .polylines
                    .push(ScenePolyline::new(vec![corner(a), corner(a | bit)], frame));
            }
        }
    }
    for curve in curves.iter().filter(|c| c.points.len() > 1) {
        let mut p = ScenePolyline::new(
            curve.points.iter().map(|&q| DVec3::from(q)).collect(),
            LineStyle::new(CURVE_COLOR, width),
        );
        p.closed = curve.closed;
        scene.polylines.push(p);
    }
    scene
}
