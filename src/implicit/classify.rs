//! The sign test: which side of f = 0 a point lies on.

use super::{ImplicitError, ImplicitFn};

/// Where a point lies relative to the curve f = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Class {
    /// f < 0 (and not [`Class::On`]).
    Inside = 0,
    /// f > 0 (and not [`Class::On`]).
    Outside = 1,
    /// |f| <= eps |grad f|: within about eps of the curve, to first order.
    On = 2,
    /// f (or its gradient) is undefined at the point.
    Undefined = 3,
}

impl Class {
    /// The class of a value and gradient norm, with the distance band
    /// `eps` (the rule the GPU kernel applies too).
    pub fn of(value: f64, gradient_norm: f64, eps: f64) -> Class {
        if value.is_nan() || gradient_norm.is_nan() {
            Class::Undefined
        } else if value.abs() <= eps * gradient_norm {
            Class::On
        } else if value < 0.0 {
            Class::Inside
        } else {
            Class::Outside
        }
    }

    /// The class from its code (0 to 3), as kernels write it.
    pub fn from_code(code: u32) -> Option<Class> {
        match code {
            0 => Some(Class::Inside),
            1 => Some(Class::Outside),
            2 => Some(Class::On),
            3 => Some(Class::Undefined),
            _ => None,
        }
    }

    /// `"inside"`, `"outside"`, `"on"` or `"undefined"`.
    pub fn name(self) -> &'static str {
        match self {
            Class::Inside => "inside",
            Class::Outside => "outside",
            Class::On => "on",
            Class::Undefined => "undefined",
        }
    }
}

/// Checks a band width of [`classify`]: positive or zero, finite.
///
/// ```
/// assert!(gputess::implicit::check_eps(0.5).is_ok());
/// assert!(gputess::implicit::check_eps(-1.0).is_err());
/// ```
///
/// # Errors
/// [`ImplicitError::InvalidParameter`] for a negative or non-finite `eps`.
pub fn check_eps(eps: f64) -> Result<(), ImplicitError> {
    if eps.is_finite() && eps >= 0.0 {
        Ok(())
    } else {
        Err(ImplicitError::InvalidParameter {
            name: "eps",
            value: eps,
            expected: "a finite number >= 0",
            limits: None,
        })
    }
}

/// Checks points: every coordinate finite.
pub(crate) fn check_points<const D: usize>(points: &[[f64; D]]) -> Result<(), ImplicitError> {
    for (point, p) in points.iter().enumerate() {
        if let Some(axis) = p.iter().position(|v| !v.is_finite()) {
            return Err(ImplicitError::NonFinitePoint {
                point,
                axis,
                value: p[axis],
            });
        }
    }
    Ok(())
}

/// The class of every point of the plane in `points` by the f64
/// reference ([`Class::of`] of f and |grad f| at the point).
pub fn classify(
    f: &dyn ImplicitFn,
    points: &[[f64; 2]],
    eps: f64,
) -> Result<Vec<Class>, ImplicitError> {
    check_eps(eps)?;
    check_points(points)?;
    Ok(points
        .iter()
        .map(|p| {
            let (v, g) = f.jet([p[0], p[1], 0.0]);
            Class::of(v, g[0].hypot(g[1]), eps)
        })
        .collect())
}
