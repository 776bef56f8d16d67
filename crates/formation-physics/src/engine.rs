//! The one place that names rapier's build: f64 by default, f32 with the `f32` feature (for
//! the measurement of what the planner's f64 needs), and the conversions at the boundary.
//! Nothing of rapier leaves the crate.

#[cfg(feature = "f32")]
pub(crate) use rapier2d as rapier;
#[cfg(not(feature = "f32"))]
pub(crate) use rapier2d_f64 as rapier;

use formation_core::Vec2;
pub(crate) use rapier::math::{Real, Vector};

/// Which build this is, for reports: `"f64"` or `"f32"`.
pub const PRECISION: &str = if cfg!(feature = "f32") { "f32" } else { "f64" };

/// A plane vector in rapier's scalar.
#[inline]
pub(crate) fn to_rapier(v: Vec2) -> Vector {
    Vector::new(v.x as Real, v.y as Real)
}

/// A scalar in rapier's type.
#[inline]
pub(crate) fn real(x: f64) -> Real {
    x as Real
}

/// A rapier vector as the planner's.
#[inline]
pub(crate) fn from_rapier(v: Vector) -> Vec2 {
    Vec2::new(f64::from(v.x), f64::from(v.y))
}
