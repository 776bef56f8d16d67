//! Obstacle shapes and their signed distance ρ_RO used by (3.6) and (3.14).

use super::error::{finite_point, positive, FieldError};
use crate::{Mat2, Vec2};

/// An obstacle shape for the local repulsive potentials (3.6) and (3.14).
///
/// [`distance`](Shape::distance) is the signed distance ρ_RO of (3.6): > 0 outside (the
/// Euclidean distance to the surface), ≤ 0 inside (minus the distance to the nearest edge).
/// Construct through [`Shape::disc`] / [`Shape::rect`] (which validate), or check a literal with
/// [`Shape::validate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub enum Shape {
    /// A disc, ρ_RO = ‖q − c‖ − R in (3.6).
    Disc {
        /// Centre c.
        center: Vec2,
        /// Radius R > 0.
        radius: f64,
    },
    /// An axis-aligned rectangle |x − c_x| ≤ h_x, |y − c_y| ≤ h_y (the obstacles of Fig. 3-5).
    Rect {
        /// Centre c.
        center: Vec2,
        /// Half extents (h_x, h_y), both > 0.
        half_extents: Vec2,
    },
}

impl Shape {
    /// A validated disc (radius finite and > 0, centre finite).
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] naming the parameter.
    pub fn disc(center: Vec2, radius: f64) -> Result<Self, FieldError> {
        let s = Shape::Disc { center, radius };
        s.validate()?;
        Ok(s)
    }

    /// A validated axis-aligned rectangle (half extents finite and > 0, centre finite).
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] naming the parameter.
    pub fn rect(center: Vec2, half_extents: Vec2) -> Result<Self, FieldError> {
        let s = Shape::Rect { center, half_extents };
        s.validate()?;
        Ok(s)
    }

    /// Checks the parameters: finite centre, finite positive radius / half extents.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] naming the parameter.
    pub fn validate(&self) -> Result<(), FieldError> {
        match *self {
            Shape::Disc { center, radius } => {
                finite_point(["center.x", "center.y"], center)?;
                positive("radius", radius)
            }
            Shape::Rect { center, half_extents } => {
                finite_point(["center.x", "center.y"], center)?;
                positive("half_extents.x", half_extents.x)?;
                positive("half_extents.y", half_extents.y)
            }
        }
    }

    /// The centre.
    pub fn center(&self) -> Vec2 {
        match *self {
            Shape::Disc { center, .. } | Shape::Rect { center, .. } => center,
        }
    }

    /// The same shape about another centre.
    #[inline]
    pub fn with_center(&self, c: Vec2) -> Shape {
        match *self {
            Shape::Disc { radius, .. } => Shape::Disc { center: c, radius },
            Shape::Rect { half_extents, .. } => Shape::Rect { center: c, half_extents },
        }
    }

    /// Signed distance ρ_RO of (3.6) from q to the surface: > 0 outside, ≤ 0 inside.
    pub fn distance(&self, q: Vec2) -> f64 {
        match *self {
            Shape::Disc { center, radius } => (q - center).norm() - radius,
            Shape::Rect { center, half_extents } => {
                let (dx, dy) = rect_excess(q - center, half_extents);
                if dx > 0.0 && dy > 0.0 {
                    dx.hypot(dy)
                } else {
                    dx.max(dy)
                }
            }
        }
    }

    /// ∇ρ: the unit outward normal of the nearest surface point (0 at a disc's centre). For a
    /// rectangle inside, the normal of the nearest edge (ties resolved towards the x edges).
    pub fn distance_gradient(&self, q: Vec2) -> Vec2 {
        match *self {
            Shape::Disc { center, .. } => {
                let p = q - center;
                let r = p.norm();
                if r == 0.0 {
                    Vec2::zeros()
                } else {
                    p / r
                }
            }
            Shape::Rect { center, half_extents } => {
                let p = q - center;
                let (dx, dy) = rect_excess(p, half_extents);
                let (sx, sy) = (p.x.signum(), p.y.signum());
                if dx > 0.0 && dy > 0.0 {
                    let rho = dx.hypot(dy);
                    Vec2::new(sx * dx / rho, sy * dy / rho)
                } else if dx >= dy {
                    Vec2::new(sx, 0.0)
                } else {
                    Vec2::new(0.0, sy)
                }
            }
        }
    }

    /// ∇²ρ: (I − e eᵀ)/‖q − c‖ for a disc (0 at the centre); for a rectangle 0 in the face
    /// regions and inside, and (I − g gᵀ)/ρ in the corner regions (radial about the corner).
    pub fn distance_hessian(&self, q: Vec2) -> Mat2 {
        match *self {
            Shape::Disc { center, .. } => {
                let p = q - center;
                let r = p.norm();
                if r == 0.0 {
                    Mat2::zeros()
                } else {
                    let e = p / r;
                    (Mat2::identity() - e * e.transpose()) / r
                }
            }
            Shape::Rect { center, half_extents } => {
                let p = q - center;
                let (dx, dy) = rect_excess(p, half_extents);
                if dx > 0.0 && dy > 0.0 {
                    let rho = dx.hypot(dy);
                    let g = Vec2::new(p.x.signum() * dx, p.y.signum() * dy) / rho;
                    (Mat2::identity() - g * g.transpose()) / rho
                } else {
                    Mat2::zeros()
                }
            }
        }
    }
}

/// (|p_x| − h_x, |p_y| − h_y) for a rectangle centred at the origin.
#[inline]
fn rect_excess(p: Vec2, h: Vec2) -> (f64, f64) {
    (p.x.abs() - h.x, p.y.abs() - h.y)
}

/// Serialized form of [`Shape`]; deserialization validates.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
enum Spec {
    Disc { center: [f64; 2], radius: f64 },
    Rect { center: [f64; 2], half_extents: [f64; 2] },
}

impl TryFrom<Spec> for Shape {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        match s {
            Spec::Disc { center, radius } => Shape::disc(center.into(), radius),
            Spec::Rect { center, half_extents } => Shape::rect(center.into(), half_extents.into()),
        }
    }
}

impl From<Shape> for Spec {
    fn from(s: Shape) -> Self {
        match s {
            Shape::Disc { center, radius } => Spec::Disc { center: center.into(), radius },
            Shape::Rect { center, half_extents } => {
                Spec::Rect { center: center.into(), half_extents: half_extents.into() }
            }
        }
    }
}
