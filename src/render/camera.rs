//! Cameras: look-at views with perspective or orthographic projection,
//! orbit angles, auto-framing of a bounding box, and the 2D plot view.

use glam::{DMat4, DVec3, Mat4};

/// An axis-aligned box, in world units.
///
/// Bézier curves and patches (rational ones with positive weights too) lie
/// in the convex hull of their control points, so the box of the control
/// points bounds the geometry without evaluating it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The smallest corner.
    pub min: DVec3,
    /// The largest corner.
    pub max: DVec3,
}

impl Bounds {
    /// The box that contains nothing; [`Bounds::include`] grows it.
    pub const EMPTY: Bounds = Bounds {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// The box of `points`.
    pub fn of(points: impl IntoIterator<Item = DVec3>) -> Bounds {
        let mut bounds = Bounds::EMPTY;
        for p in points {
            bounds.include(p);
        }
        bounds
    }

    /// Grows the box to contain `p`.
    pub fn include(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Grows the box to contain `other`.
    pub fn union(&mut self, other: &Bounds) {
        if !other.is_empty() {
            self.include(other.min);
            self.include(other.max);
        }
    }

    /// The eight corners (none for an empty box: the corners of the unit
    /// cube about the origin).
    #[must_use]
    pub fn corners(&self) -> [DVec3; 8] {
        let (lo, hi) = if self.is_empty() {
            (DVec3::splat(-1.0), DVec3::ONE)
        } else {
            (self.min, self.max)
        };
        std::array::from_fn(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
    }

    /// Whether no point was included.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// The centre, or the origin for an empty box.
    #[must_use]
    pub fn center(&self) -> DVec3 {
        if self.is_empty() {
            DVec3::ZERO
        } else {
            // Halved first: the sum of two large coordinates may overflow.
            self.min * 0.5 + self.max * 0.5
        }
    }

    /// The radius of the sphere about [`Bounds::center`] that contains
    /// the box (at least a tiny positive value, so that a single point
    /// still gets a camera).
    #[must_use]
    pub fn radius(&self) -> f64 {
        if self.is_empty() {
            return 1.0;
        }
        // Halved first, and measured at unit size, so that no square
        // overflows even for extents near f64's largest value.
        let r = scaled_length(self.max * 0.5 - self.min * 0.5);
        if r > 0.0 {
            r
        } else {
            self.min.abs().max_element().max(1.0) * 1e-3
        }
    }
}

/// How a 3D view projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole camera with this vertical field of view, in degrees.
    Perspective {
        /// Vertical field of view, in degrees (0 to 180 exclusive).
        fov_y_degrees: f64,
    },
    /// Parallel projection; `half_height` is half the visible height in
    /// world units.
    Orthographic {
        /// Half the visible height, in world units.
        half_height: f64,
    },
}

/// A look-at camera: `eye` looks at `target` with `up` pointing up.
///
/// `view_proj(aspect)` is `P * V` with `V = look_at_rh(eye, target, up)` and
/// `P` a right-handed projection onto wgpu's depth range 0..1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: DVec3,
    /// The point at the image centre.
    pub target: DVec3,
    /// The world direction that is up in the image.
    pub up: DVec3,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Near and far clipping distances from the eye.
    pub near: f64,
    /// See `near`.
    pub far: f64,
}

impl Camera {
    /// A camera on a sphere about `target`: `azimuth` turns about `up`
    /// (0 looks along -y, i.e. from the front when z is up), `elevation`
    /// lifts the eye above the horizon; both in degrees.
    ///
    /// eye = target + distance * (sin a cos e, -cos a cos e, sin e) in the
    /// frame whose third axis is `up`.
    #[must_use]
    pub fn orbit(
        target: DVec3,
        up: DVec3,
        distance: f64,
        azimuth_degrees: f64,
        elevation_degrees: f64,
        projection: Projection,
    ) -> Camera {
        let up = up.normalize_or(DVec3::Z);
        let (az, el) = (
            azimuth_degrees.to_radians(),
            elevation_degrees.to_radians().clamp(-1.55, 1.55),
        );
        // A right-handed frame (side, front, up) with `up` as its third axis.
        let helper = if up.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let side = helper.cross(up).cross(up).normalize() * -1.0;
        let front = up.cross(side);
        let direction =
            side * (az.sin() * el.cos()) - front * (az.cos() * el.cos()) + up * el.sin();
        Camera {
            eye: target + direction * distance,
            target,
            up,
            projection,
            near: distance * 1e-3,
            far: distance * 1e3,
        }
    }

    /// An orbit camera that frames `points` in an image of `aspect`
    /// (width / height): it looks from the orbit angles at the centre of
    /// the points' extent across the view, from the nearest distance
    /// (perspective) or with the smallest height (orthographic) at which
    /// every point is in the central `fill[0]` of the width and `fill[1]` of
    /// the height (e.g. 0.9: a 5% margin on each side). Given
    /// the control points of Bézier curves and patches, everything drawn
    /// is in view too (it lies in their convex hull).
    ///
    /// For a corner at (x, y, z) in the camera's frame (z towards the eye,
    /// about the target), perspective needs d >= z + |x| / tan(fov_x / 2)
    /// and d >= z + |y| / tan(fov_y / 2).
    #[must_use]
    pub fn framing(
        points: &[DVec3],
        up: DVec3,
        azimuth_degrees: f64,
        elevation_degrees: f64,
        perspective_fov_y_degrees: Option<f64>,
        aspect: f64,
        fill: [f64; 2],
    ) -> Camera {
        let bounds = Bounds::of(points.iter().copied());
        let mut target = bounds.center();
        let radius = bounds.radius();
        let projection = match perspective_fov_y_degrees {
            Some(fov) => Projection::Perspective { fov_y_degrees: fov },
            None => Projection::Orthographic { half_height: 1.0 },
        };
        // The camera's frame, from a unit orbit.
        let unit = Camera::orbit(
            target,
            up,
            1.0,
            azimuth_degrees,
            elevation_degrees,
            projection,
        );
        let back = (unit.eye - target).normalize();
        let right = unit.up.cross(back).normalize_or(DVec3::X);
        let screen_up = back.cross(right);
        let in_view = |target: DVec3| -> Vec<DVec3> {
            points
                .iter()
                .map(|&p| {
                    let p = p - target;
                    DVec3::new(p.dot(right), p.dot(screen_up), p.dot(back))
                })
                .collect()
        };
        // Centre the extent across the view.
        let across = Bounds::of(in_view(target));
        if !across.is_empty() {
            let mid = across.center();
            target += right * mid.x + screen_up * mid.y;
        }
        let corners = in_view(target);
        // A flat or point-like box still gets a usable view.
        let floor = radius * 0.05;
        match perspective_fov_y_degrees {
            Some(fov) => {
                let tan = (fov.to_radians() * 0.5).tan();
                let tan_y = tan * fill[1];
                let tan_x = tan * aspect * fill[0];
                let distance = corners
                    .iter()
                    .map(|c| {
                        c.z + (c.x.abs() / tan_x)
                            .max(c.y.abs() / tan_y)
                            .max(floor / tan_y)
                    })
                    .fold(0.0f64, f64::max)
                    .max(radius * 1e-3);
                let mut camera = Camera::orbit(
                    target,
                    up,
                    distance,
                    azimuth_degrees,
                    elevation_degrees,
                    projection,
                );
                camera.near = (distance - radius * 1.01).max(distance * 1e-3);
                camera.far = distance + radius * 1.01;
                camera
            }
            None => {
                let half_height = corners
                    .iter()
                    .map(|c| (c.y.abs() / fill[1]).max(c.x.abs() / (aspect * fill[0])))
                    .fold(floor, f64::max);
                let distance = radius * 2.0;
                let mut camera = Camera::orbit(
                    target,
                    up,
                    distance,
                    azimuth_degrees,
                    elevation_degrees,
                    Projection::Orthographic { half_height },
                );
                camera.near = distance - radius * 1.01;
                camera.far = distance + radius * 1.01;
                camera
            }
        }
    }

    /// World to clip space for an image of `aspect` (width / height).
    #[must_use]
    pub fn view_proj(&self, aspect: f64) -> DMat4 {
        let view = DMat4::look_at_rh(self.eye, self.target, self.up);
        let projection = match self.projection {
            Projection::Perspective { fov_y_degrees } => {
                DMat4::perspective_rh(fov_y_degrees.to_radians(), aspect, self.near, self.far)
            }
            Projection::Orthographic { half_height } => {
                let half_width = half_height * aspect;
                DMat4::orthographic_rh(
                    -half_width,
                    half_width,
                    -half_height,
                    half_height,
                    self.near,
                    self.far,
                )
            }
        };
        projection * view
    }

    /// The `Frame::eye` of the shaders: the eye (w = 1) in perspective,
    /// the unit direction towards the viewer (w = 0) in orthographic views.
    pub(crate) fn eye_uniform(&self) -> [f32; 4] {
        match self.projection {
            Projection::Perspective { .. } => {
                let e = self.eye.as_vec3();
                [e.x, e.y, e.z, 1.0]
            }
            Projection::Orthographic { .. } => {
                let d = (self.eye - self.target).normalize_or(DVec3::Z).as_vec3();
                [d.x, d.y, d.z, 0.0]
            }
        }
    }

    /// Directions towards the key light (above, left, in front of the
    /// viewer) and the fill light (right, lower), fixed to the camera.
    pub(crate) fn lights(&self) -> ([f32; 4], [f32; 4]) {
        let back = (self.eye - self.target).normalize_or(DVec3::Z);
        let right = self.up.cross(back).normalize_or(DVec3::X);
        let up = back.cross(right);
        let key = (back * 0.8 + up * 0.6 - right * 0.45).normalize().as_vec3();
        let fill = (back * 0.7 - up * 0.2 + right * 0.7).normalize().as_vec3();
        ([key.x, key.y, key.z, 0.0], [fill.x, fill.y, fill.z, 0.0])
    }
}

/// The 2D plot view: the rectangle `x` by `y` of the plane z = 0 fills the
/// image (less a margin of `margin_pixels` on every side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotView {
    /// The visible range of x.
    pub x: [f64; 2],
    /// The visible range of y.
    pub y: [f64; 2],
}

impl PlotView {
    /// The range of `bounds` widened on every side by `pad` (fractions of
    /// the range along x and y);
    /// with `equal_aspect`, the shorter range grows so that one unit is as
    /// long along x as along y in an image of `aspect`.
    #[must_use]
    pub fn around(bounds: &Bounds, pad: [f64; 2], equal_aspect: bool, aspect: f64) -> PlotView {
        let (mut lo, mut hi) = if bounds.is_empty() {
            (DVec3::ZERO, DVec3::ONE)
        } else {
            (bounds.min, bounds.max)
        };
        for axis in 0..2 {
            if hi[axis] - lo[axis] <= 0.0 {
                let c = lo[axis];
                let half = (c.abs() * 0.05).max(0.5);
                lo[axis] = c - half;
                hi[axis] = c + half;
            }
        }
        let size = hi - lo;
        let mut view = PlotView {
            x: [lo.x - size.x * pad[0], hi.x + size.x * pad[0]],
            y: [lo.y - size.y * pad[1], hi.y + size.y * pad[1]],
        };
        if equal_aspect {
            view = view.with_equal_aspect(aspect);
        }
        view
    }

    /// Grows the shorter range about its centre so that a unit along x is
    /// as long in pixels as a unit along y.
    #[must_use]
    pub fn with_equal_aspect(self, aspect: f64) -> PlotView {
        let width = self.x[1] - self.x[0];
        let height = self.y[1] - self.y[0];
        let grow = |range: [f64; 2], size: f64| {
            let c = (range[0] + range[1]) * 0.5;
            [c - size * 0.5, c + size * 0.5]
        };
        if width / height < aspect {
            PlotView {
                x: grow(self.x, height * aspect),
                y: self.y,
            }
        } else {
            PlotView {
                x: self.x,
                y: grow(self.y, width / aspect),
            }
        }
    }

    /// World to clip space: an orthographic map of the rectangle onto the
    /// whole image, z = 0 at mid-depth.
    #[must_use]
    pub fn view_proj(&self) -> DMat4 {
        DMat4::orthographic_rh(self.x[0], self.x[1], self.y[0], self.y[1], -1.0, 1.0)
    }
}

/// `m` as the f32 column-major array of a WGSL `mat4x4<f32>`.
pub(crate) fn to_f32_columns(m: &DMat4) -> [[f32; 4]; 4] {
    Mat4::from_cols_array(&m.to_cols_array().map(|x| x as f32)).to_cols_array_2d()
}

/// `|v|` measured at unit size: `DVec3::length` squares the components,
/// and so overflows from about 1e154 and loses everything below 1e-154;
/// this holds for every finite `v` whose length is finite.
pub(crate) fn scaled_length(v: DVec3) -> f64 {
    let largest = v.abs().max_element();
    if largest > 0.0 && largest.is_finite() {
        largest * (v / largest).length()
    } else {
        largest
    }
}

/// `v / |v|` measured as [`scaled_length`] does, or `fallback` for a zero
/// or non-finite `v`.
pub(crate) fn scaled_direction(v: DVec3, fallback: DVec3) -> DVec3 {
    let largest = v.abs().max_element();
    if largest > 0.0 && largest.is_finite() {
        (v / largest).normalize()
    } else {
        fallback
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project(m: &DMat4, p: DVec3) -> DVec3 {
        let c = *m * p.extend(1.0);
        c.truncate() / c.w
    }

    #[test]
    fn framing_keeps_the_whole_box_in_view() {
        let bounds = Bounds::of([DVec3::new(-3.0, 0.0, 1.0), DVec3::new(2.0, 4.0, 2.5)]);
        for aspect in [0.5, 1.0, 2.0] {
            for (az, el) in [(0.0, 0.0), (35.0, 25.0), (-120.0, 80.0)] {
                for fov in [Some(30.0), None] {
                    let corners = bounds.corners();
                    let camera =
                        Camera::framing(&corners, DVec3::Z, az, el, fov, aspect, [1.0, 1.0]);
                    let m = camera.view_proj(aspect);
                    for corner in corners {
                        let ndc = project(&m, corner);
                        assert!(
                            ndc.x.abs() <= 1.0 + 1e-12 && ndc.y.abs() <= 1.0 + 1e-12,
                            "{corner} -> {ndc} (aspect {aspect}, {az}/{el}, {fov:?})"
                        );
                        assert!((0.0..=1.0).contains(&ndc.z), "{corner} depth {}", ndc.z);
                    }
                }
            }
        }
    }

    #[test]
    fn orbit_azimuth_zero_looks_from_the_front() {
        let persp = Projection::Perspective {
            fov_y_degrees: 40.0,
        };
        let camera = Camera::orbit(DVec3::ZERO, DVec3::Z, 10.0, 0.0, 0.0, persp);
        assert!((camera.eye - DVec3::new(0.0, -10.0, 0.0)).length() < 1e-12);
        let camera = Camera::orbit(DVec3::ZERO, DVec3::Z, 10.0, 90.0, 0.0, persp);
        assert!((camera.eye - DVec3::new(10.0, 0.0, 0.0)).length() < 1e-9);
        let camera = Camera::orbit(DVec3::ZERO, DVec3::Z, 10.0, 0.0, 90.0, persp);
        assert!(camera.eye.z > 9.99);
    }

    #[test]
    fn plot_view_maps_its_rectangle_onto_the_image() {
        let view = PlotView {
            x: [-1.0, 3.0],
            y: [2.0, 4.0],
        };
        let m = view.view_proj();
        assert!(
            (project(&m, DVec3::new(-1.0, 2.0, 0.0)) - DVec3::new(-1.0, -1.0, 0.5)).length()
                < 1e-12
        );
        assert!(
            (project(&m, DVec3::new(3.0, 4.0, 0.0)) - DVec3::new(1.0, 1.0, 0.5)).length() < 1e-12
        );
        let equal = view.with_equal_aspect(1.0);
        assert_eq!(equal.x, [-1.0, 3.0]);
        assert_eq!(equal.y, [1.0, 5.0]);
    }
}
