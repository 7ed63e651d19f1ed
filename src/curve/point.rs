//! Points in dimension 1 to 4, as inputs ([`ControlPoint`]) and results ([`Point`]).

use std::ops::Deref;

/// The largest dimension a curve may have.
pub const MAX_DIMENSION: usize = 4;

/// A value the library reads as one control point of fixed dimension:
/// scalars, `[f32; N]`/`[f64; N]` for `N` in 1..=4, and glam's
/// `Vec2`/`Vec3`/`Vec4` and `DVec2`/`DVec3`/`DVec4`.
///
/// ```
/// use gputess::curve::ControlPoint;
/// assert_eq!(glam::Vec2::new(1.0, 2.0).coords(), [1.0, 2.0, 0.0, 0.0]);
/// assert_eq!(<glam::Vec2 as ControlPoint>::DIMENSION, 2);
/// ```
pub trait ControlPoint {
    /// Number of coordinates, 1 to 4.
    const DIMENSION: usize;
    /// The coordinates, widened to f64 and padded with zeros to four.
    fn coords(&self) -> [f64; MAX_DIMENSION];
}

macro_rules! control_point_array {
    ($($n:literal),*) => {$(
        impl ControlPoint for [f64; $n] {
            const DIMENSION: usize = $n;
            fn coords(&self) -> [f64; MAX_DIMENSION] {
                let mut c = [0.0; MAX_DIMENSION];
                c[..$n].copy_from_slice(self);
                c
            }
        }
        impl ControlPoint for [f32; $n] {
            const DIMENSION: usize = $n;
            fn coords(&self) -> [f64; MAX_DIMENSION] {
                let mut c = [0.0; MAX_DIMENSION];
                for (dst, src) in c.iter_mut().zip(self) {
                    *dst = f64::from(*src);
                }
                c
            }
        }
    )*};
}
control_point_array!(1, 2, 3, 4);

macro_rules! control_point_glam {
    ($($ty:ty => $n:literal),*) => {$(
        impl ControlPoint for $ty {
            const DIMENSION: usize = $n;
            fn coords(&self) -> [f64; MAX_DIMENSION] {
                self.to_array().coords()
            }
        }
    )*};
}
control_point_glam!(glam::Vec2 => 2, glam::Vec3 => 3, glam::Vec4 => 4,
                    glam::DVec2 => 2, glam::DVec3 => 3, glam::DVec4 => 4);

impl ControlPoint for f64 {
    const DIMENSION: usize = 1;
    fn coords(&self) -> [f64; MAX_DIMENSION] {
        [*self, 0.0, 0.0, 0.0]
    }
}

impl ControlPoint for f32 {
    const DIMENSION: usize = 1;
    fn coords(&self) -> [f64; MAX_DIMENSION] {
        [f64::from(*self), 0.0, 0.0, 0.0]
    }
}

/// A point (or derivative vector) of dimension 1 to 4 computed by the CPU
/// reference. Derefs to a slice of its coordinates.
///
/// ```
/// use gputess::curve::BezierCurve;
/// let line = BezierCurve::from_points(&[[0.0, 0.0], [2.0, 4.0]]).unwrap();
/// let p = line.eval(0.5);
/// assert_eq!(&p[..], &[1.0, 2.0]);
/// assert_eq!(p.to_dvec2(), glam::DVec2::new(1.0, 2.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    dimension: u8,
    coords: [f64; MAX_DIMENSION],
}

impl Point {
    /// A point from the first `dimension` entries of `coords`.
    pub(crate) fn new(dimension: usize, coords: [f64; MAX_DIMENSION]) -> Self {
        debug_assert!((1..=MAX_DIMENSION).contains(&dimension));
        Point {
            dimension: dimension as u8,
            coords,
        }
    }

    /// The number of coordinates.
    #[must_use]
    pub fn dimension(&self) -> usize {
        usize::from(self.dimension)
    }

    /// The coordinates as a slice of length [`Point::dimension`].
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.coords[..self.dimension()]
    }

    /// Euclidean length `sqrt(sum x_i^2)`.
    #[must_use]
    pub fn length(&self) -> f64 {
        self.as_slice().iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// The first two coordinates (missing ones are 0).
    #[must_use]
    pub fn to_dvec2(&self) -> glam::DVec2 {
        glam::DVec2::new(self.coords[0], self.coords[1])
    }

    /// The first three coordinates (missing ones are 0).
    #[must_use]
    pub fn to_dvec3(&self) -> glam::DVec3 {
        glam::DVec3::new(self.coords[0], self.coords[1], self.coords[2])
    }

    /// All four coordinates (missing ones are 0).
    #[must_use]
    pub fn to_dvec4(&self) -> glam::DVec4 {
        glam::DVec4::from_array(self.coords)
    }
}

impl Deref for Point {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}
