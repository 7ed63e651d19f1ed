//! What a picture shows: curves, surfaces, polylines, points and fills,
//! with colours, widths, a view and a background; and its JSON form.
//!
//! ```json
//! {
//!   "background": "#ffffff",
//!   "view": {"mode": "plot", "equal_aspect": true, "grid": true},
//!   "curves": [{"points": [[0, 0], [1, 2], [3, 2], [4, 0]], "color": "#1f77b4",
//!               "width": 3, "control_polygon": true}],
//!   "surfaces": [{"file": "teapot.bpt", "color": "#c8a064", "control_net": true}]
//! }
//! ```
//!
//! Every field is documented on [`parse_scene`]; unknown fields are
//! refused by name.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Deserialize;

use super::camera::Bounds;
use crate::error::Error;
use crate::io::json::json_error;
use crate::surface::{BezierPatch, Grid};

/// An sRGB colour with straight alpha, each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color(pub [f32; 4]);

impl Color {
    /// Opaque white.
    pub const WHITE: Color = Color([1.0, 1.0, 1.0, 1.0]);
    /// Opaque black.
    pub const BLACK: Color = Color([0.0, 0.0, 0.0, 1.0]);
    /// Fully transparent.
    pub const TRANSPARENT: Color = Color([0.0, 0.0, 0.0, 0.0]);

    /// `#rrggbb` or `#rrggbbaa`.
    ///
    /// ```
    /// use gputess::render::Color;
    /// assert_eq!(Color::hex("#ff000080"), Some(Color([1.0, 0.0, 0.0, 128.0 / 255.0])));
    /// assert_eq!(Color::hex("red"), None);
    /// ```
    #[must_use]
    pub fn hex(text: &str) -> Option<Color> {
        let digits = text.strip_prefix('#')?;
        if !(digits.len() == 6 || digits.len() == 8) || !digits.is_ascii() {
            return None;
        }
        let mut channels = [1.0f32; 4];
        for (k, channel) in channels.iter_mut().enumerate().take(digits.len() / 2) {
            let byte = u8::from_str_radix(&digits[2 * k..2 * k + 2], 16).ok()?;
            *channel = f32::from(byte) / 255.0;
        }
        Some(Color(channels))
    }

    /// The same colour with alpha `alpha`.
    #[must_use]
    pub fn with_alpha(self, alpha: f32) -> Color {
        let [r, g, b, _] = self.0;
        Color([r, g, b, alpha])
    }

    /// The colour as RGBA8.
    #[must_use]
    pub fn to_rgba8(self) -> [u8; 4] {
        self.0.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
    }
}

/// A line's look: colour and width in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineStyle {
    /// Colour (alpha multiplies the anti-aliased coverage).
    pub color: Color,
    /// Width in pixels, positive.
    pub width: f32,
}

impl LineStyle {
    /// A style of `color` and `width` pixels.
    #[must_use]
    pub const fn new(color: Color, width: f32) -> LineStyle {
        LineStyle { color, width }
    }
}

/// How a polyline ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cap {
    /// A half disc past each end point.
    #[default]
    Round,
    /// Cut square at the end points.
    Butt,
}

/// How consecutive pieces of a polyline meet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Join {
    /// Sharp corners: the pieces are cut along the join's bisector and
    /// meet without overlap (translucent strokes stay uniform). Turns
    /// sharper than about 151° (a miter over 4 half widths) are rounded.
    #[default]
    Miter,
    /// A disc at every joint.
    Round,
}

/// A Bézier curve (polynomial or rational) evaluated on the GPU and drawn
/// as a thick polyline through its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneCurve {
    /// Control points; 2D points have z = 0.
    pub points: Vec<DVec3>,
    /// Positive weights, one per point, for a rational curve.
    pub weights: Option<Vec<f64>>,
    /// The stroke.
    pub style: LineStyle,
    /// Samples along the curve; `None` picks enough for the chords to stay
    /// within a quarter pixel (Wang's bound on the projected control points).
    pub samples: Option<u32>,
    /// How the stroke ends.
    pub cap: Cap,
    /// How the chords between samples meet.
    pub join: Join,
    /// Draw the control polygon in this style.
    pub control_polygon: Option<LineStyle>,
    /// Draw the control points as discs of this colour and diameter.
    pub control_points: Option<LineStyle>,
}

impl SceneCurve {
    /// A curve through `points` in `style`, sampled automatically, with no
    /// control polygon.
    #[must_use]
    pub fn new(points: Vec<DVec3>, style: LineStyle) -> SceneCurve {
        SceneCurve {
            points,
            weights: None,
            style,
            samples: None,
            cap: Cap::Round,
            join: Join::Miter,
            control_polygon: None,
            control_points: None,
        }
    }
}

/// How a surface is tessellated before it is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tessellation {
    /// The same grid on every patch.
    Uniform(Grid),
    /// Adaptive, to this distance in model units.
    Tolerance(f64),
    /// Adaptive, to a distance of this many pixels at the scene's scale
    /// (the image height spans about the scene's diameter).
    Pixels(f64),
}

/// Bézier patches tessellated on the GPU and drawn shaded.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSurface {
    /// The patches.
    pub patches: Vec<BezierPatch>,
    /// Base colour (alpha is ignored: surfaces are opaque).
    pub color: Color,
    /// How the patches are tessellated.
    pub tessellation: Tessellation,
    /// Draw the triangle edges in this style.
    pub wireframe: Option<LineStyle>,
    /// Draw the control nets in this style.
    pub control_net: Option<LineStyle>,
}

/// Straight segments through given points.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePolyline {
    /// The vertices.
    pub points: Vec<DVec3>,
    /// The stroke.
    pub style: LineStyle,
    /// Join the last point back to the first.
    pub closed: bool,
    /// How an open polyline ends.
    pub cap: Cap,
    /// How its pieces meet.
    pub join: Join,
}

impl ScenePolyline {
    /// An open polyline through `points` with round caps and miter joins.
    #[must_use]
    pub fn new(points: Vec<DVec3>, style: LineStyle) -> ScenePolyline {
        ScenePolyline {
            points,
            style,
            closed: false,
            cap: Cap::Round,
            join: Join::Miter,
        }
    }
}

/// Discs at given points.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePoints {
    /// The centres.
    pub points: Vec<DVec3>,
    /// Colour and diameter in pixels.
    pub style: LineStyle,
}

/// A filled convex polygon (e.g. a convex hull), usually translucent.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFill {
    /// The corners, in order around a convex polygon.
    pub points: Vec<DVec3>,
    /// The colour; alpha blends it over what lies below.
    pub color: Color,
}

/// How the scene is looked at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// A 3D camera. Without `eye`, it frames the scene's bounds from the
    /// orbit angles; with one, it looks from there at `target`.
    Orbit {
        /// Degrees about `up`; 0 looks along -y... from the front.
        azimuth: f64,
        /// Degrees above the horizon.
        elevation: f64,
        /// Vertical field of view in degrees, or `None` for orthographic.
        fov_y: Option<f64>,
        /// The world's up direction.
        up: DVec3,
        /// An explicit eye position instead of the orbit angles.
        eye: Option<DVec3>,
        /// What an explicit eye looks at; `None` is the scene's centre.
        target: Option<DVec3>,
    },
    /// The plane z = 0 seen flat, as a plot with optional grid and axes.
    Plot {
        /// The visible x range; `None` fits the scene.
        x: Option<[f64; 2]>,
        /// The visible y range; `None` fits the scene.
        y: Option<[f64; 2]>,
        /// One unit as long along x as along y.
        equal_aspect: bool,
        /// Grid lines at the ticks.
        grid: bool,
        /// The axes through the origin (or along the edges when the origin
        /// is out of view) with tick marks.
        axes: bool,
    },
}

impl View {
    /// The default 3D view: perspective, 35° field of view, z up, seen
    /// from the front-right and a little above.
    pub const DEFAULT_ORBIT: View = View::Orbit {
        azimuth: 35.0,
        elevation: 25.0,
        fov_y: Some(35.0),
        up: DVec3::Z,
        eye: None,
        target: None,
    };

    /// A plot fitted to the scene, with grid and axes.
    pub const DEFAULT_PLOT: View = View::Plot {
        x: None,
        y: None,
        equal_aspect: false,
        grid: true,
        axes: true,
    };
}

/// Everything a picture shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The background (alpha 0 gives a transparent PNG).
    pub background: Color,
    /// The camera or plot.
    pub view: View,
    /// Bézier curves.
    pub curves: Vec<SceneCurve>,
    /// Bézier surfaces.
    pub surfaces: Vec<SceneSurface>,
    /// Polylines.
    pub polylines: Vec<ScenePolyline>,
    /// Discs.
    pub points: Vec<ScenePoints>,
    /// Filled convex polygons.
    pub fills: Vec<SceneFill>,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            background: Color::WHITE,
            view: View::DEFAULT_ORBIT,
            curves: Vec::new(),
            surfaces: Vec::new(),
            polylines: Vec::new(),
            points: Vec::new(),
            fills: Vec::new(),
        }
    }
}

impl Scene {
    /// An empty scene in `view` on a white background.
    #[must_use]
    pub fn new(view: View) -> Scene {
        Scene {
            view,
            ..Scene::default()
        }
    }

    /// The box of [`Scene::control_points`]: it contains everything drawn.
    #[must_use]
    pub fn bounds(&self) -> Bounds {
        Bounds::of(self.control_points())
    }

    /// Every control point, polyline vertex, disc and fill corner: what is
    /// drawn lies in their convex hull (the convex hull property of Bézier
    /// curves and patches, rational ones with positive weights included).
    #[must_use]
    pub fn control_points(&self) -> Vec<DVec3> {
        let curves = self.curves.iter().flat_map(|c| c.points.iter().copied());
        let surfaces = self.surfaces.iter().flat_map(|s| {
            s.patches
                .iter()
                .flat_map(|p| p.points().iter().map(|&q| DVec3::from(q)))
        });
        let polylines = self.polylines.iter().flat_map(|p| p.points.iter().copied());
        let points = self.points.iter().flat_map(|p| p.points.iter().copied());
        let fills = self.fills.iter().flat_map(|f| f.points.iter().copied());
        curves
            .chain(surfaces)
            .chain(polylines)
            .chain(points)
            .chain(fills)
            .collect()
    }

    /// Checks what the renderer relies on, naming the first offending item
    /// (`curves[2]`, `fills[0]`, ...): finite coordinates, colours in
    /// `[0, 1]`, positive finite widths, convex fills, no surfaces in a
    /// plot, a usable view. Curves and patches are checked again, in full,
    /// when they are uploaded.
    ///
    /// # Errors
    /// [`Error::InvalidScene`].
    pub fn validate(&self) -> Result<(), Error> {
        check_color("background", self.background)?;
        check_view(&self.view)?;
        for (i, curve) in self.curves.iter().enumerate() {
            let item = format!("curves[{i}]");
            check_points(&item, &curve.points, 1)?;
            let degree = curve.points.len() - 1;
            if degree > crate::gpu::GPU_MAX_DEGREE {
                return Err(scene_error(
                    &item,
                    format!(
                        "has degree {degree}, over the GPU kernels' limit of {}",
                        crate::gpu::GPU_MAX_DEGREE
                    ),
                ));
            }
            check_style(&item, "width", curve.style)?;
            if let Some(style) = curve.control_polygon {
                check_style(&format!("{item}.control_polygon"), "width", style)?;
            }
            if let Some(style) = curve.control_points {
                check_style(&format!("{item}.control_points"), "size", style)?;
            }
            if let Some(w) = &curve.weights {
                if w.len() != curve.points.len() {
                    return Err(scene_error(
                        &item,
                        format!("{} weights for {} points", w.len(), curve.points.len()),
                    ));
                }
                if let Some(k) = w.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
                    return Err(scene_error(
                        &item,
                        format!(
                            "weight {k} is {}; weights must be finite and positive",
                            w[k]
                        ),
                    ));
                }
            }
            if curve
                .samples
                .is_some_and(|s| !(2..=MAX_CURVE_SAMPLES).contains(&s))
            {
                return Err(scene_error(
                    &item,
                    format!("samples must be 2 to {MAX_CURVE_SAMPLES}"),
                ));
            }
        }
        for (i, surface) in self.surfaces.iter().enumerate() {
            let item = format!("surfaces[{i}]");
            if matches!(self.view, View::Plot { .. }) {
                return Err(scene_error(
                    &item,
                    "surfaces need a 3D view, not a plot".into(),
                ));
            }
            check_color(&item, surface.color)?;
            if let Some(style) = surface.wireframe {
                check_style(&format!("{item}.wireframe"), "width", style)?;
            }
            if let Some(style) = surface.control_net {
                check_style(&format!("{item}.control_net"), "width", style)?;
            }
            match surface.tessellation {
                Tessellation::Uniform(grid) if grid.u == 0 || grid.v == 0 => {
                    return Err(scene_error(&item, "grid counts must be positive".into()));
                }
                Tessellation::Tolerance(t) | Tessellation::Pixels(t)
                    if !(t.is_finite() && t > 0.0) =>
                {
                    return Err(scene_error(
                        &item,
                        format!("tolerance {t} must be finite and positive"),
                    ));
                }
                _ => {}
            }
        }
        for (i, line) in self.polylines.iter().enumerate() {
            let item = format!("polylines[{i}]");
            check_points(&item, &line.points, 1)?;
            check_style(&item, "width", line.style)?;
        }
        for (i, points) in self.points.iter().enumerate() {
            let item = format!("points[{i}]");
            check_points(&item, &points.points, 0)?;
            check_style(&item, "size", points.style)?;
        }
        for (i, fill) in self.fills.iter().enumerate() {
            let item = format!("fills[{i}]");
            check_points(&item, &fill.points, 3)?;
            check_color(&item, fill.color)?;
            match convexity(&fill.points) {
                Convexity::Convex => {}
                Convexity::NoArea => {
                    return Err(scene_error(
                        &item,
                        "the polygon has no area (its corners are on one line)".into(),
                    ));
                }
                Convexity::NotConvex => {
                    return Err(scene_error(
                        &item,
                        "the polygon is not convex, or its corners are not in order around it, or they are not in one plane".into(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The narrowest perspective field of view, in degrees (narrower ones put
/// the eye so far away that f32 depth cannot separate the scene).
pub const MIN_FOV: f64 = 0.01;
/// The widest perspective field of view, in degrees.
pub const MAX_FOV: f64 = 179.0;

/// The most samples one scene curve may ask for.
pub const MAX_CURVE_SAMPLES: u32 = 1 << 20;

fn scene_error(item: &str, reason: String) -> Error {
    Error::InvalidScene {
        item: item.to_string(),
        reason,
    }
}

fn check_color(item: &str, color: Color) -> Result<(), Error> {
    if color.0.iter().all(|c| (0.0..=1.0).contains(c)) {
        Ok(())
    } else {
        Err(scene_error(
            item,
            format!("colour {:?}: channels must be in [0, 1]", color.0),
        ))
    }
}

/// Checks a style's colour and its `field` (`width` of a line, `size` of
/// a disc).
fn check_style(item: &str, field: &str, style: LineStyle) -> Result<(), Error> {
    check_color(item, style.color)?;
    if style.width.is_finite() && style.width > 0.0 && style.width <= MAX_LINE_WIDTH {
        Ok(())
    } else {
        Err(scene_error(
            item,
            format!(
                "{field} {} must be positive and at most {MAX_LINE_WIDTH} pixels",
                style.width
            ),
        ))
    }
}

/// The widest stroke, in pixels.
pub const MAX_LINE_WIDTH: f32 = 1024.0;

fn check_points(item: &str, points: &[DVec3], at_least: usize) -> Result<(), Error> {
    if points.len() < at_least.max(1) {
        return Err(scene_error(
            item,
            format!(
                "needs at least {} point(s), has {}",
                at_least.max(1),
                points.len()
            ),
        ));
    }
    if let Some(k) = points.iter().position(|p| !p.is_finite()) {
        return Err(scene_error(
            item,
            format!("point {k} {:?} is not finite", points[k].to_array()),
        ));
    }
    Ok(())
}

fn check_view(view: &View) -> Result<(), Error> {
    match *view {
        View::Orbit {
            azimuth,
            elevation,
            fov_y,
            up,
            eye,
            target,
        } => {
            if elevation.is_nan() || elevation.abs() > 90.0 {
                return Err(scene_error(
                    "view",
                    format!("elevation {elevation} must be -90 to 90 degrees"),
                ));
            }
            if !(azimuth.is_finite() && up.is_finite()) || up.length() == 0.0 {
                return Err(scene_error(
                    "view",
                    "azimuth, elevation and a non-zero up must be finite".into(),
                ));
            }
            if let Some(fov) = fov_y {
                if !(MIN_FOV..=MAX_FOV).contains(&fov) {
                    return Err(scene_error(
                        "view",
                        format!(
                            "fov {fov:?} must be 0 (orthographic) or {MIN_FOV} to {MAX_FOV} degrees"
                        ),
                    ));
                }
            }
            if let Some(eye) = eye {
                let target = target.unwrap_or(DVec3::ZERO);
                // A distance past f64's range (eye and target near
                // opposite ends of it) cannot place the camera.
                let distance = super::camera::scaled_length(eye - target);
                let usable = eye.is_finite() && target.is_finite() && distance > 0.0;
                if !usable || !distance.is_finite() {
                    return Err(scene_error(
                        "view",
                        "eye and target must be finite and apart, their distance within f64's range".into(),
                    ));
                }
            }
        }
        View::Plot { x, y, .. } => {
            for (name, range) in [("view.x", x), ("view.y", y)] {
                if let Some([lo, hi]) = range {
                    if !(lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite()) {
                        return Err(scene_error(
                            name,
                            format!(
                                "[{lo:?}, {hi:?}] must be finite and increasing, with a finite width"
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// What [`convexity`] found.
enum Convexity {
    Convex,
    NoArea,
    NotConvex,
}

/// Whether `points` are the corners of a convex polygon in order, in one
/// plane (collinear corners are allowed), with some area.
fn convexity(points: &[DVec3]) -> Convexity {
    // At unit size, so that products of tiny or huge coordinates neither
    // underflow nor overflow.
    let bounds = Bounds::of(points.iter().copied());
    let (center, radius) = (bounds.center(), bounds.radius());
    let points: Vec<DVec3> = points
        .iter()
        .map(|&p| p / radius - center / radius)
        .collect();
    let points = points.as_slice();
    if is_convex(points) {
        let area = (1..points.len().saturating_sub(1))
            .map(|k| {
                (points[k] - points[0])
                    .cross(points[k + 1] - points[0])
                    .length()
            })
            .sum::<f64>();
        if area > 0.0 {
            Convexity::Convex
        } else {
            Convexity::NoArea
        }
    } else {
        Convexity::NotConvex
    }
}

fn is_convex(points: &[DVec3]) -> bool {
    let n = points.len();
    let mut normal = DVec3::ZERO;
    for i in 0..n {
        let a = points[i];
        let b = points[(i + 1) % n];
        let c = points[(i + 2) % n];
        let turn = (b - a).cross(c - b);
        if turn.length_squared() == 0.0 {
            continue;
        }
        if normal == DVec3::ZERO {
            normal = turn;
        } else if turn.dot(normal) < 0.0 {
            return false;
        }
    }
    let scale = Bounds::of(points.iter().copied()).radius();
    let unit = normal.normalize_or_zero();
    // One plane: every corner at the same height along the normal.
    points
        .iter()
        .all(|p| ((*p - points[0]).dot(unit)).abs() <= 1e-9 * scale)
}

// ---------------------------------------------------------------- JSON

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneDoc {
    #[serde(default)]
    background: Option<ColorDoc>,
    // Read as a value first: serde buffers an internally tagged enum, and
    // its errors would lose their path (`view.fov`); see `view_doc`.
    #[serde(default)]
    view: Option<serde_json::Value>,
    #[serde(default)]
    curves: Vec<CurveDoc>,
    #[serde(default)]
    surfaces: Vec<SurfaceDoc>,
    #[serde(default)]
    polylines: Vec<PolylineDoc>,
    #[serde(default)]
    points: Vec<PointsDoc>,
    #[serde(default)]
    fills: Vec<FillDoc>,
}

#[derive(Deserialize, Clone)]
#[serde(
    untagged,
    expecting = "a colour: \"#rrggbb\", \"#rrggbbaa\" or [r, g, b] / [r, g, b, a] in 0..1"
)]
enum ColorDoc {
    Hex(String),
    Channels(Vec<f32>),
}

/// A scene's `view`, by its `mode` (see [`view_doc`]).
enum ViewDoc {
    Orbit(OrbitDoc),
    Plot(PlotDoc),
}

/// `"mode": "3d"`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OrbitDoc {
    #[serde(default)]
    azimuth: Option<f64>,
    #[serde(default)]
    elevation: Option<f64>,
    #[serde(default)]
    projection: Option<ProjectionDoc>,
    #[serde(default)]
    fov: Option<f64>,
    #[serde(default)]
    up: Option<[f64; 3]>,
    #[serde(default)]
    eye: Option<[f64; 3]>,
    #[serde(default)]
    target: Option<[f64; 3]>,
}

/// `"mode": "plot"`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlotDoc {
    #[serde(default)]
    x: Option<[f64; 2]>,
    #[serde(default)]
    y: Option<[f64; 2]>,
    #[serde(default)]
    equal_aspect: bool,
    #[serde(default = "yes")]
    grid: bool,
    #[serde(default = "yes")]
    axes: bool,
}

fn yes() -> bool {
    true
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "snake_case")]
enum ProjectionDoc {
    Perspective,
    Orthographic,
}

#[derive(Deserialize)]
#[serde(
    untagged,
    expecting = "true, false or a style {\"color\": ..., \"width\": ...}"
)]
enum LineDoc {
    On(bool),
    Style(StyleDoc),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StyleDoc {
    #[serde(default)]
    color: Option<ColorDoc>,
    #[serde(default)]
    width: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CurveDoc {
    points: Vec<Vec<f64>>,
    #[serde(default)]
    weights: Option<Vec<f64>>,
    #[serde(default)]
    color: Option<ColorDoc>,
    #[serde(default)]
    width: Option<f32>,
    #[serde(default)]
    samples: Option<u32>,
    #[serde(default)]
    cap: Option<CapDoc>,
    #[serde(default)]
    join: Option<JoinDoc>,
    #[serde(default)]
    control_polygon: Option<LineDoc>,
    #[serde(default)]
    control_points: Option<LineDoc>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum JoinDoc {
    Miter,
    Round,
}

fn join(doc: Option<JoinDoc>) -> Join {
    match doc {
        Some(JoinDoc::Round) => Join::Round,
        _ => Join::Miter,
    }
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum CapDoc {
    Round,
    Butt,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SurfaceDoc {
    #[serde(default)]
    file: Option<PathBuf>,
    #[serde(default)]
    builtin: Option<String>,
    #[serde(default)]
    patches: Option<serde_json::Value>,
    #[serde(default)]
    color: Option<ColorDoc>,
    #[serde(default)]
    grid: Option<u32>,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default)]
    wireframe: Option<LineDoc>,
    #[serde(default)]
    control_net: Option<LineDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PolylineDoc {
    points: Vec<Vec<f64>>,
    #[serde(default)]
    color: Option<ColorDoc>,
    #[serde(default)]
    width: Option<f32>,
    #[serde(default)]
    closed: bool,
    #[serde(default)]
    cap: Option<CapDoc>,
    #[serde(default)]
    join: Option<JoinDoc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PointsDoc {
    points: Vec<Vec<f64>>,
    #[serde(default)]
    color: Option<ColorDoc>,
    #[serde(default)]
    size: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FillDoc {
    points: Vec<Vec<f64>>,
    #[serde(default)]
    color: Option<ColorDoc>,
}

/// The default colour of curves and polylines.
pub const DEFAULT_LINE_COLOR: Color = Color([0.12, 0.47, 0.71, 1.0]);
/// The default colour of control polygons, nets and points.
pub const DEFAULT_CONTROL_COLOR: Color = Color([0.35, 0.35, 0.38, 1.0]);
/// The default colour of surfaces.
pub const DEFAULT_SURFACE_COLOR: Color = Color([0.78, 0.63, 0.42, 1.0]);
/// The default colour of wireframes.
pub const DEFAULT_WIREFRAME_COLOR: Color = Color([0.1, 0.1, 0.1, 0.6]);
/// The default colour of fills.
pub const DEFAULT_FILL_COLOR: Color = Color([0.12, 0.47, 0.71, 0.2]);
/// The default adaptive tolerance of surfaces, in pixels.
pub const DEFAULT_SURFACE_PIXELS: f64 = 0.5;

fn color(item: &str, doc: Option<&ColorDoc>, default: Color) -> Result<Color, Error> {
    let Some(doc) = doc else {
        return Ok(default);
    };
    let parsed = match doc {
        ColorDoc::Hex(text) => Color::hex(text),
        ColorDoc::Channels(c) if c.len() == 3 || c.len() == 4 => {
            Some(Color([c[0], c[1], c[2], c.get(3).copied().unwrap_or(1.0)]))
        }
        ColorDoc::Channels(_) => None,
    };
    let parsed = parsed.ok_or_else(|| {
        let given = match doc {
            ColorDoc::Hex(text) => format!("{text:?}"),
            ColorDoc::Channels(c) => format!("{c:?}"),
        };
        scene_error(
            item,
            format!("colour {given}: colours are \"#rrggbb\", \"#rrggbbaa\" or [r, g, b] / [r, g, b, a] in 0..1"),
        )
    })?;
    check_color(item, parsed)?;
    Ok(parsed)
}

/// The style of `item`'s line `field` (e.g. `surfaces[0]`, `wireframe`);
/// errors name both.
fn line(
    item: &str,
    field: &str,
    doc: Option<&LineDoc>,
    default: LineStyle,
) -> Result<Option<LineStyle>, Error> {
    match doc {
        None | Some(LineDoc::On(false)) => Ok(None),
        Some(LineDoc::On(true)) => Ok(Some(default)),
        Some(LineDoc::Style(style)) => Ok(Some(LineStyle {
            color: color(
                &format!("{item}.{field}"),
                style.color.as_ref(),
                default.color,
            )?,
            width: style.width.unwrap_or(default.width),
        })),
    }
}

fn points3(item: &str, points: &[Vec<f64>]) -> Result<Vec<DVec3>, Error> {
    points
        .iter()
        .enumerate()
        .map(|(k, p)| match p.as_slice() {
            [x, y] => Ok(DVec3::new(*x, *y, 0.0)),
            [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
            _ => Err(scene_error(
                item,
                format!(
                    "point {k} has {} coordinates; points are [x, y] or [x, y, z]",
                    p.len()
                ),
            )),
        })
        .collect()
}

fn cap(doc: Option<CapDoc>) -> Cap {
    match doc {
        Some(CapDoc::Butt) => Cap::Butt,
        _ => Cap::Round,
    }
}

/// Parses a scene from JSON. Files named by surfaces are read relative to
/// `base` (the scene file's folder).
///
/// Top level (every field optional): `background` (colour), `view`,
/// `curves`, `surfaces`, `polylines`, `points`, `fills`.
/// - Colours: `"#rrggbb"`, `"#rrggbbaa"` or `[r, g, b]` / `[r, g, b, a]`
///   in 0..1. Points: `[x, y]` or `[x, y, z]`.
/// - `view`: `{"mode": "3d", "azimuth": 35, "elevation": 25,
///   "projection": "perspective" | "orthographic", "fov": 35, "up": [0, 0, 1],
///   "eye": [..], "target": [..]}` (with `eye`, the camera looks from there;
///   `target` defaults to the scene's centre) or
///   `{"mode": "plot", "x": [x0, x1], "y": [y0, y1], "equal_aspect": false,
///   "grid": true, "axes": true}`.
/// - `curves[]`: `points`, `weights`, `color`, `width` (pixels, default 2.5),
///   `samples`, `cap` (`"round"`/`"butt"`), `join` (`"miter"`/`"round"`),
///   `control_polygon` and
///   `control_points` (`true` or `{"color": .., "width": ..}`).
/// - `surfaces[]`: one of `file` (`*.json` patches or BPT), `builtin`
///   (`"teapot"`) or `patches` (as in a patches JSON file); `color`;
///   `grid` (segments per patch side) or `tolerance` (model units; default:
///   half a pixel at the scene's scale); `wireframe`, `control_net`.
/// - `polylines[]`: `points`, `color`, `width`, `closed`, `cap`, `join`;
///   `points[]`: `points`, `color`, `size` (diameter in pixels);
///   `fills[]`: `points` (a convex polygon), `color`.
///
/// # Errors
/// [`Error::Json`] with line and column for malformed JSON or an unknown
/// field (named); [`Error::InvalidScene`] naming the item for bad values;
/// [`Error::Io`] for a surface file that cannot be read; patch errors as
/// [`crate::io::read_bpt`].
pub fn parse_scene(text: &str, base: &Path) -> Result<Scene, Error> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| json_error(&e))?;
    check_objects(&value)?;
    let doc: SceneDoc = crate::io::json::from_str_at_path(text)?;
    let mut scene = Scene {
        background: color("background", doc.background.as_ref(), Color::WHITE)?,
        view: view(doc.view.as_ref().map(view_doc).transpose()?)?,
        ..Scene::default()
    };
    for (i, c) in doc.curves.iter().enumerate() {
        let item = format!("curves[{i}]");
        let style = LineStyle::new(
            color(&item, c.color.as_ref(), DEFAULT_LINE_COLOR)?,
            c.width.unwrap_or(2.5),
        );
        scene.curves.push(SceneCurve {
            points: points3(&item, &c.points)?,
            weights: c.weights.clone(),
            style,
            samples: c.samples,
            cap: cap(c.cap),
            join: join(c.join),
            control_polygon: line(
                &item,
                "control_polygon",
                c.control_polygon.as_ref(),
                LineStyle::new(DEFAULT_CONTROL_COLOR, 1.5),
            )?,
            control_points: line(
                &item,
                "control_points",
                c.control_points.as_ref(),
                LineStyle::new(DEFAULT_CONTROL_COLOR, 7.0),
            )?,
        });
    }
    for (i, s) in doc.surfaces.iter().enumerate() {
        let item = format!("surfaces[{i}]");
        let patches = surface_patches(&item, s, base)?;
        let tessellation = match (s.grid, s.tolerance) {
            (Some(_), Some(_)) => {
                return Err(scene_error(
                    &item,
                    "give grid or tolerance, not both".into(),
                ))
            }
            (Some(n), None) => Tessellation::Uniform(Grid::square(n)),
            (None, Some(t)) => Tessellation::Tolerance(t),
            (None, None) => Tessellation::Pixels(DEFAULT_SURFACE_PIXELS),
        };
        scene.surfaces.push(SceneSurface {
            patches,
            color: color(&item, s.color.as_ref(), DEFAULT_SURFACE_COLOR)?,
            tessellation,
            wireframe: line(
                &item,
                "wireframe",
                s.wireframe.as_ref(),
                LineStyle::new(DEFAULT_WIREFRAME_COLOR, 1.0),
            )?,
            control_net: line(
                &item,
                "control_net",
                s.control_net.as_ref(),
                LineStyle::new(DEFAULT_CONTROL_COLOR, 1.5),
            )?,
        });
    }
    for (i, p) in doc.polylines.iter().enumerate() {
        let item = format!("polylines[{i}]");
        scene.polylines.push(ScenePolyline {
            points: points3(&item, &p.points)?,
            style: LineStyle::new(
                color(&item, p.color.as_ref(), DEFAULT_LINE_COLOR)?,
                p.width.unwrap_or(2.0),
            ),
            closed: p.closed,
            cap: cap(p.cap),
            join: join(p.join),
        });
    }
    for (i, p) in doc.points.iter().enumerate() {
        let item = format!("points[{i}]");
        scene.points.push(ScenePoints {
            points: points3(&item, &p.points)?,
            style: LineStyle::new(
                color(&item, p.color.as_ref(), DEFAULT_CONTROL_COLOR)?,
                p.size.unwrap_or(7.0),
            ),
        });
    }
    for (i, f) in doc.fills.iter().enumerate() {
        let item = format!("fills[{i}]");
        scene.fills.push(SceneFill {
            points: points3(&item, &f.points)?,
            color: color(&item, f.color.as_ref(), DEFAULT_FILL_COLOR)?,
        });
    }
    scene.validate()?;
    Ok(scene)
}

/// Reads a scene file (JSON), resolving surface files beside it.
///
/// # Errors
/// [`Error::Io`] naming the path, else as [`parse_scene`].
pub fn read_scene(path: &Path) -> Result<Scene, Error> {
    let text = read_text(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse_scene(&text, base)
}

fn surface_patches(item: &str, s: &SurfaceDoc, base: &Path) -> Result<Vec<BezierPatch>, Error> {
    match (&s.file, &s.builtin, &s.patches) {
        (Some(file), None, None) => {
            let path = base.join(file);
            read_model(&path).map_err(|e| {
                scene_error(
                    item,
                    match e {
                        // The message of an unreadable file already names it.
                        Error::Io { .. } => e.to_string(),
                        other => format!("{}: {other}", path.display()),
                    },
                )
            })
        }
        (None, Some(name), None) => match name.as_str() {
            "teapot" => crate::io::parse_bpt(crate::io::TEAPOT_BPT),
            other => Err(scene_error(
                item,
                format!("unknown builtin {other:?}; the builtin models are: \"teapot\""),
            )),
        },
        (None, None, Some(value)) => {
            crate::io::patches_json::patches_from_value(value, &format!("{item}.patches")).map_err(
                |e| match e {
                    Error::InvalidScene { .. } => e,
                    other => scene_error(item, format!("patches: {other}")),
                },
            )
        }
        _ => Err(scene_error(
            item,
            "give exactly one of file, builtin or patches".into(),
        )),
    }
}

/// Reads Bézier patches from a file (or standard input for `-`): JSON
/// (`{"patches": [...]}`) when the text starts with `{`, BPT otherwise.
///
/// # Errors
/// [`Error::Io`] naming the path; the parse errors of
/// [`crate::io::parse_patches_json`] and [`crate::io::parse_bpt`].
pub fn read_model(path: &Path) -> Result<Vec<BezierPatch>, Error> {
    let text = read_text(path)?;
    // BPT starts with a count, so `[` is JSON too (and refused there, as
    // a patches document is an object).
    if text.trim_start().starts_with(['{', '[']) {
        crate::io::parse_patches_json(&text)
    } else {
        crate::io::parse_bpt(&text)
    }
}

/// A file given to `render`: a scene, or Bézier patches drawn like the
/// teapot (the default scene with these patches as its surface).
///
/// ```no_run
/// use gputess::render::scene::RenderInput;
/// let input = RenderInput::read(std::path::Path::new("data/teapot.bpt"))?;
/// assert!(input.is_model);
/// # Ok::<(), gputess::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct RenderInput {
    /// What to draw.
    pub scene: Scene,
    /// Whether the file held patches (BPT, or JSON with only `patches`).
    pub is_model: bool,
    path: std::path::PathBuf,
}

impl RenderInput {
    /// Reads `path` (`-`: standard input). JSON (by its first character,
    /// `{` or `[`, or a `.json` name) with a `patches` field is a patches
    /// file, other JSON a scene, anything else BPT.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file, for an unreadable file or for what
    /// is wrong in it (the line of BPT, the position of malformed JSON, the
    /// scene's item).
    pub fn read(path: &Path) -> Result<RenderInput, Error> {
        let text = read_text(path)?;
        let in_file = |e: Error| e.in_file(path.display());
        let is_json = text.trim_start().starts_with(['{', '['])
            || path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let patches = if is_json {
            let value: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| in_file(crate::io::json_error(&e)))?;
            if value.get("patches").is_some() && value.as_object().is_some_and(|o| o.len() > 1) {
                return Err(in_file(Error::InvalidScene {
                    item: "(the document)".into(),
                    reason: "a patches file holds only `patches`; a scene lists its patches in `surfaces[].patches`".into(),
                }));
            }
            if value.get("patches").is_none() {
                let base = path.parent().unwrap_or(Path::new("."));
                return Ok(RenderInput {
                    scene: parse_scene(&text, base).map_err(in_file)?,
                    is_model: false,
                    path: path.to_path_buf(),
                });
            }
            crate::io::parse_patches_json(&text).map_err(in_file)?
        } else {
            crate::io::parse_bpt(&text).map_err(in_file)?
        };
        let mut scene = super::default_scene();
        scene.surfaces[0].patches = patches;
        Ok(RenderInput {
            scene,
            is_model: true,
            path: path.to_path_buf(),
        })
    }

    /// An error of rendering this input, named after its file: a scene's
    /// item becomes [`Error::Io`] on the file, and so does a patch of a
    /// model (without the `surfaces[0]` it only has in the default scene).
    #[must_use]
    pub fn name_error(&self, e: Error) -> Error {
        let path = self.path.display().to_string();
        match e {
            Error::InvalidScene { item, reason } if self.is_model && item == "surfaces[0]" => {
                Error::Io {
                    path,
                    message: reason,
                }
            }
            e @ Error::InvalidScene { .. } => Error::Io {
                path,
                message: e.to_string(),
            },
            other => other,
        }
    }
}

pub use crate::io::read_text;

/// Refuses JSON arrays where the format has objects (serde would read an
/// array positionally, skipping the check of field names).
fn check_objects(value: &serde_json::Value) -> Result<(), Error> {
    let object = |what: &str, v: &serde_json::Value| {
        if v.is_object() {
            Ok(())
        } else {
            Err(scene_error(what, "must be a JSON object {...}".into()))
        }
    };
    object("(the document)", value)?;
    if let Some(view) = value.get("view") {
        object("view", view)?;
    }
    for list in ["curves", "surfaces", "polylines", "points", "fills"] {
        if let Some(items) = value.get(list).and_then(serde_json::Value::as_array) {
            for (i, item) in items.iter().enumerate() {
                object(&format!("{list}[{i}]"), item)?;
                for field in [
                    "control_polygon",
                    "control_points",
                    "wireframe",
                    "control_net",
                ] {
                    if item
                        .get(field)
                        .is_some_and(|v| !v.is_boolean() && !v.is_object())
                    {
                        return Err(scene_error(
                            &format!("{list}[{i}].{field}"),
                            "must be true, false or a style {\"color\": ..., \"width\": ...}"
                                .into(),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// The scene's `view` from its JSON value: the fields of its `mode`
/// (`"3d"` or `"plot"`), a wrong type named by its path (`view.fov:
/// invalid type: ...`). Read in two steps because serde buffers an
/// internally tagged enum, whose errors then lose their path.
fn view_doc(value: &serde_json::Value) -> Result<ViewDoc, Error> {
    fn fields<T: serde::de::DeserializeOwned>(
        mut object: serde_json::Map<String, serde_json::Value>,
    ) -> Result<T, Error> {
        object.remove("mode");
        crate::io::json::from_value_at_path(serde_json::Value::Object(object), "view")
    }
    let Some(object) = value.as_object() else {
        return Err(scene_error("view", "must be a JSON object".into()));
    };
    match object.get("mode") {
        Some(serde_json::Value::String(mode)) if mode == "3d" => {
            fields(object.clone()).map(ViewDoc::Orbit)
        }
        Some(serde_json::Value::String(mode)) if mode == "plot" => {
            fields(object.clone()).map(ViewDoc::Plot)
        }
        Some(other) => Err(scene_error(
            "view.mode",
            format!("{other} is not a mode; the modes are \"3d\" and \"plot\""),
        )),
        None => Err(scene_error(
            "view",
            "missing field `mode` (\"3d\" or \"plot\")".into(),
        )),
    }
}

fn view(doc: Option<ViewDoc>) -> Result<View, Error> {
    let Some(doc) = doc else {
        return Ok(View::DEFAULT_ORBIT);
    };
    Ok(match doc {
        ViewDoc::Plot(PlotDoc {
            x,
            y,
            equal_aspect,
            grid,
            axes,
        }) => View::Plot {
            x,
            y,
            equal_aspect,
            grid,
            axes,
        },
        ViewDoc::Orbit(OrbitDoc {
            azimuth,
            elevation,
            projection,
            fov,
            up,
            eye,
            target,
        }) => {
            let View::Orbit {
                azimuth: default_azimuth,
                elevation: default_elevation,
                fov_y: default_fov,
                ..
            } = View::DEFAULT_ORBIT
            else {
                unreachable!("the default view is an orbit")
            };
            // A field of view of 0 is orthographic, as on the command line.
            let orthographic = projection == Some(ProjectionDoc::Orthographic) || fov == Some(0.0);
            let fov_y = if orthographic {
                None
            } else {
                Some(fov.or(default_fov).unwrap_or(35.0))
            };
            if eye.is_none() && target.is_some() {
                return Err(scene_error("view", "target needs an eye".into()));
            }
            View::Orbit {
                azimuth: azimuth.unwrap_or(default_azimuth),
                elevation: elevation.unwrap_or(default_elevation),
                fov_y,
                up: up.map_or(DVec3::Z, DVec3::from),
                eye: eye.map(DVec3::from),
                target: target.map(DVec3::from),
            }
        }
    })
}
