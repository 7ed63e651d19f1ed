//! The course's figures, each drawn by the engine: curves are evaluated
//! and surfaces tessellated on the GPU, then rendered by [`Renderer`].
//! The implicit figures are contoured on the renderer's GPU.
//!
//! Constructions (the de Casteljau levels, hull corners, sample markers)
//! are computed on the host from the control points; every curve and
//! surface itself comes from the GPU kernels.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::scene::{
    Cap, Color, Join, LineStyle, Scene, SceneCurve, SceneFill, ScenePoints, ScenePolyline,
    SceneSurface, Tessellation, View,
};
use super::{RenderOptions, Renderer};
use crate::surface::BezierPatch;
use crate::Error;

/// One figure of the gallery.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem of the PNG, e.g. `bezier-degrees`.
    pub name: &'static str,
    /// Title shown in the index.
    pub title: &'static str,
    /// What the figure shows.
    pub caption: String,
    /// The scene, or why it could not be built (a device error of the
    /// implicit figures' contouring).
    pub content: Result<Scene, String>,
}

/// A palette that stays distinct on white (and for most colour-blind
/// readers), as sRGB.
const PALETTE: [Color; 6] = [
    Color([0.0, 0.447, 0.698, 1.0]),
    Color([0.835, 0.369, 0.0, 1.0]),
    Color([0.0, 0.62, 0.451, 1.0]),
    Color([0.8, 0.475, 0.655, 1.0]),
    Color([0.337, 0.706, 0.914, 1.0]),
    Color([0.902, 0.624, 0.0, 1.0]),
];
const CONTROL: LineStyle = LineStyle::new(Color([0.45, 0.45, 0.5, 1.0]), 1.5);
const CONTROL_POINTS: LineStyle = LineStyle::new(Color([0.25, 0.25, 0.3, 1.0]), 7.0);

fn xy(points: &[[f64; 2]]) -> Vec<DVec3> {
    points.iter().map(|p| DVec3::new(p[0], p[1], 0.0)).collect()
}

fn curve(points: Vec<DVec3>, color: Color, width: f32) -> SceneCurve {
    SceneCurve::new(points, LineStyle::new(color, width))
}

fn with_control(mut c: SceneCurve) -> SceneCurve {
    c.control_polygon = Some(CONTROL);
    c.control_points = Some(CONTROL_POINTS);
    c
}

/// A plot fitted to what it shows, with grid and axes.
fn plot(equal_aspect: bool) -> Scene {
    Scene::new(View::Plot {
        x: None,
        y: None,
        equal_aspect,
        grid: true,
        axes: true,
    })
}

/// A graph y = f(t) of a polynomial given by its Bernstein coefficients
/// `c` on [0, 1], as a Bézier curve: control points (j / n, c_j) (the
/// coordinate t has linear precision, t = sum (j / n) B_j,n(t)).
fn graph(coefficients: &[f64], color: Color) -> SceneCurve {
    let n = (coefficients.len() - 1).max(1) as f64;
    let points = coefficients
        .iter()
        .enumerate()
        .map(|(j, &c)| DVec3::new(j as f64 / n, c, 0.0))
        .collect();
    curve(points, color, 3.0)
}

fn circle_figure() -> Scene {
    let mut scene = plot(true);
    let (xc, yc, r) = (1.0, 0.5, 2.0);
    // Four exact quarter arcs, rational quadratics with weights 1, √2/2, 1.
    let w = std::f64::consts::FRAC_1_SQRT_2;
    for k in 0..4 {
        let a = f64::from(k) * std::f64::consts::FRAC_PI_2;
        let (c0, s0) = (a.cos(), a.sin());
        let (c1, s1) = (
            (a + std::f64::consts::FRAC_PI_2).cos(),
            (a + std::f64::consts::FRAC_PI_2).sin(),
        );
        let points = vec![
            DVec3::new(xc + r * c0, yc + r * s0, 0.0),
            DVec3::new(xc + r * (c0 + c1), yc + r * (s0 + s1), 0.0),
            DVec3::new(xc + r * c1, yc + r * s1, 0.0),
        ];
        let mut arc = curve(points, PALETTE[0], 3.5);
        arc.weights = Some(vec![1.0, w, 1.0]);
        scene.curves.push(arc);
    }
    // The parametric form's points at t = 2πk/12, from the formula.
    let marks: Vec<DVec3> = (0..12)
        .map(|k| {
            let t = f64::from(k) * std::f64::consts::TAU / 12.0;
            DVec3::new(xc + r * t.cos(), yc + r * t.sin(), 0.0)
        })
        .collect();
    scene.points.push(ScenePoints {
        points: marks,
        style: LineStyle::new(PALETTE[1], 9.0),
    });
    scene.points.push(ScenePoints {
        points: vec![DVec3::new(xc, yc, 0.0)],
        style: LineStyle::new(Color::BLACK, 6.0),
    });
    scene
}

fn interpolation_figure() -> Scene {
    let data = [
        [0.0, 1.0],
        [1.0, 2.2],
        [2.0, 1.4],
        [3.0, 3.0],
        [4.0, 2.1],
        [5.0, 2.6],
    ];
    let mut scene = plot(false);
    // Nearest neighbour: a step at each midpoint.
    let mut steps = Vec::new();
    for (k, p) in data.iter().enumerate() {
        let left = if k == 0 {
            p[0]
        } else {
            0.5 * (data[k - 1][0] + p[0])
        };
        let right = if k + 1 == data.len() {
            p[0]
        } else {
            0.5 * (p[0] + data[k + 1][0])
        };
        steps.push(DVec3::new(left, p[1], 0.0));
        steps.push(DVec3::new(right, p[1], 0.0));
    }
    scene.polylines.push(ScenePolyline {
        points: steps,
        style: LineStyle::new(PALETTE[5], 2.5),
        closed: false,
        cap: Cap::Butt,
        join: Join::Miter,
    });
    scene.polylines.push(ScenePolyline {
        points: xy(&data),
        style: LineStyle::new(PALETTE[2], 2.5),
        closed: false,
        cap: Cap::Round,
        join: Join::Miter,
    });
    // Cubic Hermite with finite-difference tangents (one-sided at the
    // ends); each piece is the cubic Bézier b0 = p0, b1 = p0 + h m0 / 3,
    // b2 = p1 - h m1 / 3, b3 = p1, the same polynomial.
    let slope = |k: usize| {
        let (a, b) = (data[k.saturating_sub(1)], data[(k + 1).min(data.len() - 1)]);
        (b[1] - a[1]) / (b[0] - a[0])
    };
    for k in 0..data.len() - 1 {
        let (p0, p1) = (data[k], data[k + 1]);
        let h = p1[0] - p0[0];
        let (m0, m1) = (slope(k), slope(k + 1));
        scene.curves.push(curve(
            xy(&[
                p0,
                [p0[0] + h / 3.0, p0[1] + h * m0 / 3.0],
                [p1[0] - h / 3.0, p1[1] - h * m1 / 3.0],
                p1,
            ]),
            PALETTE[0],
            3.0,
        ));
    }
    scene.points.push(ScenePoints {
        points: xy(&data),
        style: LineStyle::new(Color::BLACK, 8.0),
    });
    scene
}

fn hermite_basis_figure() -> Scene {
    let mut scene = plot(false);
    // Bernstein coefficients of H0 = 2t³ - 3t² + 1, H1 = -2t³ + 3t²,
    // H2 = t³ - 2t² + t, H3 = t³ - t² (values at 0 and 1, then tangents).
    let basis = [
        [1.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 1.0 / 3.0, 0.0, 0.0],
        [0.0, 0.0, -1.0 / 3.0, 0.0],
    ];
    for (k, c) in basis.iter().enumerate() {
        scene.curves.push(graph(c, PALETTE[k]));
    }
    scene
}

fn ease_figure() -> Scene {
    let mut scene = plot(true);
    // t²(3 - 2t) = B2,3 + B3,3: coefficients 0, 0, 1, 1.
    scene.curves.push(graph(&[0.0, 0.0, 1.0, 1.0], PALETTE[0]));
    scene.polylines.push(ScenePolyline {
        points: xy(&[[0.0, 0.0], [1.0, 1.0]]),
        style: LineStyle::new(Color([0.5, 0.5, 0.5, 0.8]), 1.5),
        closed: false,
        cap: Cap::Round,
        join: Join::Miter,
    });
    scene
}

fn bezier_degrees_figure() -> Scene {
    let mut scene = plot(true);
    let shapes: [&[[f64; 2]]; 4] = [
        &[[0.0, 0.0], [1.6, 2.0]],
        &[[0.0, 0.0], [0.8, 2.4], [1.6, 0.4]],
        &[[0.0, 0.0], [0.2, 2.2], [1.4, 2.2], [1.6, 0.2]],
        &[
            [0.0, 0.6],
            [0.1, 2.4],
            [0.5, -0.2],
            [0.8, 2.6],
            [1.1, -0.2],
            [1.5, 2.4],
            [1.6, 0.6],
        ],
    ];
    for (k, shape) in shapes.iter().enumerate() {
        let dx = 2.3 * k as f64;
        let points = shape
            .iter()
            .map(|p| DVec3::new(p[0] + dx, p[1], 0.0))
            .collect();
        scene
            .curves
            .push(with_control(curve(points, PALETTE[k], 3.0)));
    }
    scene
}

fn bernstein_figure(n: usize) -> Scene {
    let mut scene = plot(false);
    for i in 0..=n {
        let mut c = vec![0.0; n + 1];
        c[i] = 1.0;
        scene.curves.push(graph(&c, PALETTE[i % PALETTE.len()]));
    }
    scene
}

fn de_casteljau_figure() -> Scene {
    let mut scene = plot(true);
    let control = xy(&[[0.0, 0.0], [0.6, 2.0], [2.4, 2.4], [3.4, 0.6], [4.2, 1.8]]);
    scene
        .curves
        .push(with_control(curve(control.clone(), PALETTE[0], 3.5)));
    // Every intermediate polygon at t = 1/2.
    let t = 0.5;
    let mut level = control;
    let mut k = 1;
    while level.len() > 1 {
        level = level.windows(2).map(|w| w[0].lerp(w[1], t)).collect();
        let color = PALETTE[k % PALETTE.len()];
        if level.len() > 1 {
            scene.polylines.push(ScenePolyline {
                points: level.clone(),
                style: LineStyle::new(color, 1.75),
                closed: false,
                cap: Cap::Round,
                join: Join::Miter,
            });
        }
        scene.points.push(ScenePoints {
            points: level.clone(),
            style: LineStyle::new(
                if level.len() == 1 {
                    Color::BLACK
                } else {
                    color
                },
                if level.len() == 1 { 11.0 } else { 7.0 },
            ),
        });
        k += 1;
    }
    scene
}

fn reversed_figure() -> Scene {
    let mut scene = plot(true);
    let control = xy(&[[0.0, 0.0], [0.5, 2.2], [2.2, -0.6], [3.0, 1.6]]);
    let mut reversed = control.clone();
    reversed.reverse();
    scene.curves.push(with_control(curve(
        control,
        Color([0.0, 0.447, 0.698, 0.45]),
        10.0,
    )));
    scene.curves.push(curve(reversed, PALETTE[1], 2.5));
    scene
}

/// The convex hull of points in the plane z = 0 (Andrew's monotone chain),
/// counter-clockwise.
fn convex_hull(points: &[DVec3]) -> Vec<DVec3> {
    let mut p: Vec<DVec3> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross =
        |o: DVec3, a: DVec3, b: DVec3| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let mut hull: Vec<DVec3> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec3>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

fn convex_hull_figure() -> Scene {
    let mut scene = plot(true);
    let control = xy(&[
        [0.0, 0.0],
        [0.4, 2.4],
        [1.6, 0.4],
        [2.6, 2.8],
        [3.6, 0.2],
        [2.2, -0.6],
    ]);
    scene.fills.push(SceneFill {
        points: convex_hull(&control),
        color: Color([0.0, 0.447, 0.698, 0.16]),
    });
    scene
        .curves
        .push(with_control(curve(control, PALETTE[0], 3.5)));
    scene
}

fn rational_circle_figure() -> Scene {
    let mut scene = circle_figure();
    scene.points.clear();
    for c in &mut scene.curves {
        c.control_polygon = Some(CONTROL);
        c.control_points = Some(CONTROL_POINTS);
    }
    scene
}

fn weights_figure() -> Scene {
    let mut scene = plot(true);
    let control = xy(&[[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]]);
    for (k, w) in [0.0, 0.5, 1.0, 2.0, 5.0].into_iter().enumerate() {
        let mut c = curve(control.clone(), PALETTE[k], 3.0);
        // Weight 0 is the chord itself, drawn as a polyline (weights must
        // be positive): w -> 0 flattens the curve onto it.
        if w == 0.0 {
            scene.polylines.push(ScenePolyline {
                points: vec![control[0], control[2]],
                style: LineStyle::new(PALETTE[k], 3.0),
                closed: false,
                cap: Cap::Round,
                join: Join::Miter,
            });
            continue;
        }
        c.weights = Some(vec![1.0, w, 1.0]);
        if k == 1 {
            c.control_polygon = Some(CONTROL);
            c.control_points = Some(CONTROL_POINTS);
        }
        scene.curves.push(c);
    }
    scene
}

fn wave_patch() -> BezierPatch {
    let mut rows = Vec::new();
    for j in 0..4 {
        let mut row = Vec::new();
        for i in 0..4 {
            let (x, y) = (f64::from(i), f64::from(j));
            let z = match (i, j) {
                (1, 1) | (2, 2) => 1.6,
                (1, 2) | (2, 1) => -0.8,
                (0, 3) => 0.8,
                _ => 0.0,
            };
            row.push([x, y, z]);
        }
        rows.push(row);
    }
    BezierPatch::from_rows(&rows).unwrap_or_else(|_| unreachable!("a 4 x 4 net is valid"))
}

fn surface_figure() -> Scene {
    let mut scene = Scene::new(View::Orbit {
        azimuth: 30.0,
        elevation: 30.0,
        fov_y: Some(30.0),
        up: DVec3::Z,
        eye: None,
        target: None,
    });
    scene.background = Color::WHITE;
    scene.surfaces.push(SceneSurface {
        patches: vec![wave_patch()],
        color: Color([0.55, 0.7, 0.85, 1.0]),
        tessellation: Tessellation::Uniform(crate::surface::Grid::square(24)),
        wireframe: Some(LineStyle::new(Color([0.1, 0.15, 0.25, 0.25]), 1.0)),
        control_net: Some(LineStyle::new(Color([0.7, 0.2, 0.1, 0.9]), 1.75)),
    });
    let points: Vec<DVec3> = wave_patch()
        .points()
        .iter()
        .map(|&p| DVec3::from(p))
        .collect();
    scene.points.push(ScenePoints {
        points,
        style: LineStyle::new(Color([0.7, 0.2, 0.1, 1.0]), 7.0),
    });
    scene
}

/// Uniform (alpha 0) and centripetal (alpha 1/2) Catmull-Rom splines
/// through the same points, each segment its own colour; the curves are
/// the splines' exact Bézier pieces, evaluated on the GPU when drawn.
fn catmull_rom_figure() -> Scene {
    use crate::curve::catmull_rom::{catmull_rom, CatmullRomEnds, CENTRIPETAL, UNIFORM};
    let mut scene = plot(true);
    let points = [
        [0.0, 0.0],
        [1.0, 2.0],
        [1.3, 2.1],
        [3.0, 0.5],
        [4.0, 2.5],
        [6.0, 1.0],
    ];
    for (row, alpha) in [(0.0, UNIFORM), (-3.5, CENTRIPETAL)] {
        let shifted: Vec<[f64; 2]> = points.iter().map(|p| [p[0], p[1] + row]).collect();
        let Ok(pieces) = catmull_rom(&shifted, alpha, CatmullRomEnds::Reflect) else {
            continue;
        };
        for (k, piece) in pieces.iter().enumerate() {
            let view = piece.view();
            let control = (0..=view.degree())
                .map(|i| {
                    let p = view.point(i);
                    DVec3::new(p[0], p[1], 0.0)
                })
                .collect();
            scene
                .curves
                .push(curve(control, PALETTE[k % PALETTE.len()], 3.5));
        }
        scene.points.push(ScenePoints {
            points: xy(&shifted),
            style: CONTROL_POINTS,
        });
    }
    scene
}

/// The circle x^2 + y^2 - 36 = 0 of the implicit figures.
const IMPLICIT_CIRCLE: &str = "x^2 + y^2 - 36";

fn implicit_bounds() -> crate::implicit::Bounds {
    crate::implicit::Bounds {
        min: [-8.0, -8.0],
        max: [8.0, 8.0],
    }
}

/// The implicit figures' square [-8, 8]^2 without grid or axes (they draw
/// their own cells).
fn bare_implicit_view() -> View {
    View::Plot {
        x: Some([-8.0, 8.0]),
        y: Some([-8.0, 8.0]),
        equal_aspect: true,
        grid: false,
        axes: false,
    }
}

/// Contours on the GPU when there is an engine, else by the reference.
fn contour_on(
    engine: Option<&crate::gpu::Engine>,
    f: &crate::implicit::Expr,
    grid: &crate::implicit::Grid,
) -> Result<crate::implicit::Contours, Error> {
    let options = crate::implicit::ContourOptions::default();
    match engine {
        Some(e) => e.contour(f, grid, &options),
        None => Ok(crate::implicit::contour(f, grid, &options)?),
    }
}

/// The sign test on a lattice of points: inside (blue), outside (orange),
/// with the curve.
fn sign_test_figure(engine: Option<&crate::gpu::Engine>) -> Result<Scene, Error> {
    use crate::implicit::{Class, Expr, Grid};
    let f = Expr::parse_2d(IMPLICIT_CIRCLE)?;
    let points: Vec<[f64; 2]> = (0..33)
        .flat_map(|j| (0..33).map(move |i| [-8.0 + 0.5 * f64::from(i), -8.0 + 0.5 * f64::from(j)]))
        .collect();
    let classes = match engine {
        Some(e) => e.classify(&f, &points, 0.0)?,
        None => crate::implicit::classify(&f, &points, 0.0)?,
    };
    let grid = Grid::new(implicit_bounds(), 512)?;
    let curve = contour_on(engine, &f, &grid)?;
    let mut scene = super::implicit::contour_scene(&curve.polylines, &[], &implicit_bounds(), 3.0);
    for (class, color) in [
        (Class::Inside, PALETTE[0]),
        (Class::Outside, PALETTE[1]),
        (Class::On, Color::BLACK),
    ] {
        let chosen: Vec<[f64; 2]> = points
            .iter()
            .zip(&classes)
            .filter(|(_, c)| **c == class)
            .map(|(p, _)| *p)
            .collect();
        if !chosen.is_empty() {
            scene.points.push(ScenePoints {
                points: xy(&chosen),
                style: LineStyle::new(color, 7.0),
            });
        }
    }
    Ok(scene)
}

/// Chain coding on a coarse grid: the grid, its crossing vertices, and the
/// linked polyline.
fn chain_code_figure(engine: Option<&crate::gpu::Engine>) -> Result<Scene, Error> {
    use crate::implicit::{Expr, Grid};
    let f = Expr::parse_2d(IMPLICIT_CIRCLE)?;
    let grid = Grid::new(implicit_bounds(), 16)?;
    let curve = contour_on(engine, &f, &grid)?;
    let mut scene = super::implicit::contour_scene(&curve.polylines, &[], &implicit_bounds(), 3.0);
    scene.view = bare_implicit_view();
    let thin = LineStyle::new(Color([0.75, 0.75, 0.78, 1.0]), 1.0);
    for k in 0..=16 {
        let c = -8.0 + f64::from(k);
        scene
            .polylines
            .insert(0, ScenePolyline::new(xy(&[[c, -8.0], [c, 8.0]]), thin));
        scene
            .polylines
            .insert(0, ScenePolyline::new(xy(&[[-8.0, c], [8.0, c]]), thin));
    }
    for line in &curve.polylines {
        scene.points.push(ScenePoints {
            points: xy(&line.points),
            style: LineStyle::new(PALETTE[1], 8.0),
        });
    }
    Ok(scene)
}

/// Subdivision of the same circle with a speck of radius 0.05 that the
/// chain-coding grid misses: the boxes proved empty (outlined), the curve
/// found down to cells of 1/32.
fn subdivision_figure() -> Result<Scene, Error> {
    use crate::implicit::{subdivide, Expr, Grid, SubdivisionOptions};
    let f = Expr::parse_2d("min(x^2 + y^2 - 36, (x - 6.6)^2 + (y - 5.1)^2 - 0.0025)")?;
    let grid = Grid::new(implicit_bounds(), 512)?;
    let options = SubdivisionOptions {
        record_boxes: true,
        ..Default::default()
    };
    let found = subdivide(&f, &grid, &options)?;
    let mut scene = super::implicit::contour_scene(
        &found.contours.polylines,
        &found.unresolved,
        &implicit_bounds(),
        2.5,
    );
    scene.view = bare_implicit_view();
    let edge = LineStyle::new(Color([0.55, 0.55, 0.6, 1.0]), 1.0);
    // Boxes smaller than a pixel of the figure would only grey it out.
    for b in found.empty_boxes.iter().filter(|b| b[2] - b[0] >= 0.12) {
        let corners = [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]];
        let mut outline = ScenePolyline::new(xy(&corners), edge);
        outline.closed = true;
        scene.polylines.insert(0, outline);
    }
    Ok(scene)
}

/// The ovals of Cassini on both sides of the lemniscate (b = 0.95: two
/// ovals; b = 1: the lemniscate; b = 1.05 and 1.3: one loop).
fn cassini_figure(engine: Option<&crate::gpu::Engine>) -> Result<Scene, Error> {
    use crate::implicit::{Bounds, Expr, Grid};
    let bounds = Bounds::new([-1.8, -1.0], [1.8, 1.0])?;
    let grid = Grid::new(bounds, 720)?;
    let mut scene = super::implicit::contour_scene(&[], &[], &bounds, 3.0);
    for (k, b) in [0.95f64, 1.0, 1.05, 1.3].iter().enumerate() {
        let f = Expr::parse_2d(&format!("(x^2 + y^2)^2 - 2 * (x^2 - y^2) + 1 - {b}^4"))?;
        let curve = contour_on(engine, &f, &grid)?;
        for line in &curve.polylines {
            let mut p = ScenePolyline::new(xy(&line.points), LineStyle::new(PALETTE[k], 3.0));
            p.closed = line.closed;
            scene.polylines.push(p);
        }
    }
    Ok(scene)
}

/// Viviani's curve: the sphere of radius 2 and the cylinder of radius 1
/// through its centre, traced as f = g = 0, with rings of both surfaces and the box it was traced in.
fn viviani_figure() -> Result<Scene, Error> {
    use crate::implicit::{trace_space_curve, Bounds3, Expr, SpaceOptions};
    let sphere = Expr::parse("x^2 + y^2 + z^2 - 4")?;
    let cylinder = Expr::parse("(x - 1)^2 + y^2 - 1")?;
    let bounds = Bounds3::new([-2.2; 3], [2.2; 3])?;
    let found = trace_space_curve(&sphere, &cylinder, &bounds, &SpaceOptions::default())?;
    let mut scene = super::implicit::space_scene(&found.curves, &bounds, 4.0);
    let ring = |centre: DVec3, radius: f64, axis: usize| {
        let points = (0..96)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 96.0;
                let (c, s) = (radius * a.cos(), radius * a.sin());
                centre
                    + match axis {
                        0 => DVec3::new(0.0, c, s),
                        1 => DVec3::new(c, 0.0, s),
                        _ => DVec3::new(c, s, 0.0),
                    }
            })
            .collect();
        let mut p = ScenePolyline::new(points, LineStyle::new(Color([0.6, 0.6, 0.65, 1.0]), 1.0));
        p.closed = true;
        p
    };
    for k in -3..=3 {
        let z = 0.6 * f64::from(k);
        let r = (4.0 - z * z).sqrt();
        scene
            .polylines
            .insert(0, ring(DVec3::new(0.0, 0.0, z), r, 2));
        scene
            .polylines
            .insert(0, ring(DVec3::new(1.0, 0.0, z), 1.0, 2));
    }
    scene.polylines.insert(0, ring(DVec3::ZERO, 2.0, 0));
    scene.polylines.insert(0, ring(DVec3::ZERO, 2.0, 1));
    Ok(scene)
}

/// Every figure, in the course's order, with the implicit curves
/// contoured by the reference (see [`figures_on`]).
#[must_use]
pub fn figures() -> Vec<Figure> {
    figures_on(None)
}

/// Every figure; the implicit ones contoured (and sign-tested) on
/// `engine`'s GPU when given, by the f64 reference otherwise.
#[must_use]
pub fn figures_on(engine: Option<&crate::gpu::Engine>) -> Vec<Figure> {
    let or_failed = |scene: Result<Scene, Error>| scene.map_err(|e| e.to_string());
    vec![
        Figure {
            name: "parametric-circle",
            title: "Parametric circle",
            caption: "x = xc + r cos t, y = yc + r sin t with (xc, yc) = (1, 0.5), r = 2: the curve drawn is four exact rational quadratic Bézier arcs (weights 1, √2/2, 1) evaluated on the GPU; the orange discs are the parametric form's points at t = 2πk/12, computed on the host from the formula. They lie on the curve.".into(),
            content: Ok(circle_figure()),
        },
        Figure {
            name: "interpolation",
            title: "Nearest neighbour, linear and cubic Hermite interpolation",
            caption: "The same six values: nearest neighbour (yellow steps), linear (green) and cubic Hermite (blue; tangents by central differences, one-sided at the ends). Each Hermite piece is drawn as the cubic Bézier with b1 = p0 + h m0/3 and b2 = p1 − h m1/3, the same polynomial.".into(),
            content: Ok(interpolation_figure()),
        },
        Figure {
            name: "hermite-basis",
            title: "Cubic Hermite basis H0..H3",
            caption: "H0 = 2t³ − 3t² + 1 (blue), H1 = −2t³ + 3t² (orange), H2 = t³ − 2t² + t (green), H3 = t³ − t² (pink), on t in [0, 1]: each the graph of its Bernstein coefficients as a cubic Bézier curve.".into(),
            content: Ok(hermite_basis_figure()),
        },
        Figure {
            name: "ease-curve",
            title: "The ease curve t²(3 − 2t)",
            caption: "s(t) = t²(3 − 2t) = B2,3(t) + B3,3(t): zero slope at both ends, against the identity (grey).".into(),
            content: Ok(ease_figure()),
        },
        Figure {
            name: "catmull-rom",
            title: "Catmull-Rom spline, uniform and centripetal",
            caption: "Six points give five segments, each coloured: uniform (alpha = 0, top) against centripetal (alpha = 1/2, below) parametrisation of the same points, with reflected end tangents. The uniform spline overshoots into a sharp kink between the close pair; the centripetal one stays smooth and tight there.".into(),
            content: Ok(catmull_rom_figure()),
        },
        Figure {
            name: "bezier-degrees",
            title: "Bézier curves of degree 1, 2, 3 and 6",
            caption: "Each with its control polygon: the curve starts and ends at the end control points, tangent to the polygon's first and last legs.".into(),
            content: Ok(bezier_degrees_figure()),
        },
        Figure {
            name: "bernstein-basis",
            title: "Bernstein basis of degree 5",
            caption: "B_i,5(t) = C(5, i) t^i (1 − t)^(5 − i), i = 0..5: non-negative, summing to 1, symmetric (B_i,n(t) = B_n−i,n(1 − t)); each is drawn as the Bézier graph of the coefficients e_i.".into(),
            content: Ok(bernstein_figure(5)),
        },
        Figure {
            name: "de-casteljau",
            title: "De Casteljau's construction at t = 1/2",
            caption: "A quartic and every intermediate polygon of the recursion b_i^r = (1 − t) b_i^(r−1) + t b_(i+1)^(r−1); the last level is the curve point (black).".into(),
            content: Ok(de_casteljau_figure()),
        },
        Figure {
            name: "reversed",
            title: "A curve and its reversed-order twin",
            caption: "The control points in reverse order give the same curve traced backwards (symmetry of the Bernstein basis): the thin orange curve (reversed points) runs inside the wide blue one (original).".into(),
            content: Ok(reversed_figure()),
        },
        Figure {
            name: "convex-hull",
            title: "The convex-hull property",
            caption: "The curve lies in the convex hull (shaded) of its control points.".into(),
            content: Ok(convex_hull_figure()),
        },
        Figure {
            name: "rational-circle",
            title: "A rational circle",
            caption: "Four rational quadratic pieces with weights 1, √2/2, 1 give an exact circle; their control polygons form the circumscribed square.".into(),
            content: Ok(rational_circle_figure()),
        },
        Figure {
            name: "weights",
            title: "The influence of one weight",
            caption: "A rational quadratic with the middle weight w = 0 (the chord), 0.5 (ellipse), 1 (parabola), 2 and 5 (hyperbolas): a larger weight pulls the curve towards its control point.".into(),
            content: Ok(weights_figure()),
        },
        Figure {
            name: "surface",
            title: "A bicubic Bézier surface and its control net",
            caption: "S(u, v) = Σ P_ij B_i,3(u) B_j,3(v), tessellated on the GPU on a 24 × 24 grid (edges shown), with its 4 × 4 control net.".into(),
            content: Ok(surface_figure()),
        },
        Figure {
            name: "teapot",
            title: "The Utah teapot",
            caption: "Newell's 32 bicubic patches, tessellated adaptively on the GPU to half a pixel, with their control nets.".into(),
            content: Ok(super::default_scene()),
        },
        Figure {
            name: "implicit-sign-test",
            title: "The sign test of f(x, y) = x² + y² − 36",
            caption: "A lattice of points classified on the GPU: inside (f < 0, blue) and outside (f > 0, orange), with the curve f = 0 chain-coded at resolution 512.".into(),
            content: or_failed(sign_test_figure(engine)),
        },
        Figure {
            name: "implicit-chain-code",
            title: "Display by chain coding",
            caption: "f on a 16 × 16 grid (GPU); every cell whose corners change sign gets a segment between the crossings on its edges (refined by bisection on f), and the segments are linked into one closed polyline (orange vertices).".into(),
            content: or_failed(chain_code_figure(engine)),
        },
        Figure {
            name: "implicit-subdivision",
            title: "Display by subdivision",
            caption: "The same circle and a speck of radius 0.05 at (6.6, 5.1), which the 16 × 16 grid misses entirely: a quadtree drops every box where interval arithmetic proves f ≠ 0 (outlined; the smallest not drawn) and splits the rest down to cells of 1/32, where the speck appears as a closed loop. Computed by the f64 reference.".into(),
            content: or_failed(subdivision_figure()),
        },
        Figure {
            name: "ovals-of-cassini",
            title: "Ovals of Cassini",
            caption: "(x² + y²)² − 2(x² − y²) + 1 − b⁴ = 0 for b = 0.95 (two ovals, blue), 1 (the lemniscate, orange), 1.05 and 1.3 (one loop): the curve splits in two below the lemniscate. Chain-coded at 720 × 400 on the GPU.".into(),
            content: or_failed(cassini_figure(engine)),
        },
        Figure {
            name: "viviani",
            title: "Viviani's curve: a 3D curve as f = g = 0",
            caption: "The sphere x² + y² + z² = 4 (grey rings, in the box of the search) cut by the cylinder (x − 1)² + y² = 1: traced from seeds of a coarse grid search by stepping along ∇f × ∇g and projecting back onto both surfaces by Newton's method, through the double point (2, 0, 0), into one closed loop.".into(),
            content: or_failed(viviani_figure()),
        },
    ]
}

/// What [`write_gallery`] wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// Figures drawn.
    pub figures: usize,

    /// The index page.
    pub index: PathBuf,
}

/// Draws every figure into `dir` as `NAME.png` (`width` x `height`) and
/// writes `dir/index.html` with titles and captions: all of them or, on
/// any failure, none (files already there are kept as they were).
///
/// # Errors
/// [`Error::Io`] if the folder or a file cannot be written; the
/// renderer's errors (with the figure named) if a figure fails.
pub fn write_gallery(
    renderer: &Renderer,
    dir: &Path,
    width: u32,
    height: u32,
) -> Result<Written, Error> {
    let options = RenderOptions::new(width, height);
    let mut html = String::from(concat!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n",
        "<title>gputess gallery</title>\n<style>\n",
        "body { font-family: system-ui, sans-serif; max-width: 1400px; margin: 2em auto; padding: 0 1em; color: #222; }\n",
        ".grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(420px, 1fr)); gap: 1.5em; }\n",
        "figure { margin: 0; } img { width: 100%; border: 1px solid #ddd; }\n",
        "figcaption { font-size: 0.9em; line-height: 1.4; }\n</style>\n</head>\n<body>\n",
        "<h1>gputess gallery</h1>\n<p>Every figure is drawn by the engine: curves evaluated and surfaces tessellated on the GPU, rendered headlessly.</p>\n<div class=\"grid\">\n"
    ));
    // Every figure is drawn (and encoded) before any file is written.
    let mut pngs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for figure in figures_on(Some(renderer.engine())) {
        let title = escape(figure.title);
        let caption = escape(&figure.caption);
        match &figure.content {
            Ok(scene) => {
                let frame = renderer
                    .render(scene, &options)
                    .map_err(|e| Error::InvalidScene {
                        item: format!("gallery figure {}", figure.name),
                        reason: e.to_string(),
                    })?;
                let file = format!("{}.png", figure.name);
                pngs.push((dir.join(&file), frame.image.to_png()?));
                html.push_str(&format!(
                    "<figure><img src=\"{file}\" alt=\"{title}\" width=\"{width}\" height=\"{height}\"><figcaption><b>{title}.</b> {caption}</figcaption></figure>\n"
                ));
            }
            Err(reason) => {
                return Err(Error::InvalidScene {
                    item: format!("gallery figure {}", figure.name),
                    reason: reason.clone(),
                });
            }
        }
    }
    html.push_str("</div>\n</body>\n</html>\n");
    let index = dir.join("index.html");
    let created = !dir.exists();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
    let mut files: Vec<(&Path, &[u8])> = pngs
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    files.push((&index, html.as_bytes()));
    let mut writers: Vec<_> = files
        .iter()
        .map(|&(_, bytes)| move |w: &mut dyn std::io::Write| w.write_all(bytes))
        .collect();
    let mut outputs: Vec<(&Path, &mut crate::io::WriteContents<'_>)> = files
        .iter()
        .zip(writers.iter_mut())
        .map(|(&(path, _), write)| (path, write as &mut crate::io::WriteContents<'_>))
        .collect();
    if let Err(e) = crate::io::write_outputs(&mut outputs) {
        if created {
            // Empty again: every output was undone.
            let _ = std::fs::remove_dir(dir);
        }
        return Err(e);
    }
    Ok(Written {
        figures: pngs.len(),
        index,
    })
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_drawn_figure_is_a_valid_scene() {
        for figure in figures() {
            if let Ok(scene) = &figure.content {
                scene
                    .validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", figure.name));
            }
        }
    }

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let hull = convex_hull(&xy(&[
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.5],
            [1.0, 1.0],
            [0.0, 1.0],
        ]));
        assert_eq!(hull, xy(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]));
    }
}
