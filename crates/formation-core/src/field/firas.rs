//! Khatib's FIRAS repulsive potential (3.6).

use super::error::{positive, valid_motion, FieldError};
use super::{Potential, Shape, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// FIRAS repulsive potential (3.6), ρ = ρ_RO the signed distance to the obstacle surface:
/// U = ½ η (1/ρ − 1/ρ₀)² for 0 < ρ ≤ ρ₀, and U = 0 for ρ > ρ₀.
///
/// U is C¹ at ρ = ρ₀ (U and ∇U vanish there) but not C² (∇²U jumps by η/ρ₀⁴ ∇ρ∇ρᵀ).
///
/// **Inside the obstacle** (ρ ≤ 0) the potential is undefined: [`value`](Potential::value)
/// returns `f64::INFINITY` and the gradient and Hessian are NaN. Integrators must not rely on
/// them: the simulator detects a collision through [`Field::clearance`](super::Field::clearance)
/// and stops.
///
/// The obstacle may move ([`Firas::moving`]: its centre follows a [`Motion`]); the
/// [`Potential`] implementation is the field at t = 0, the `*_at` methods at any instant.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct Firas {
    /// The shape at t = 0.
    shape: Shape,
    /// Its centre's motion.
    motion: Motion,
    eta: f64,
    rho0: f64,
}

impl Firas {
    /// Validating constructor for (3.6): a valid shape, `eta` > 0, `rho0` > 0, all finite.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] naming the parameter.
    pub fn new(shape: Shape, eta: f64, rho0: f64) -> Result<Self, FieldError> {
        shape.validate()?;
        positive("eta", eta)?;
        positive("rho0", rho0)?;
        Ok(Self { motion: Motion::Fixed(shape.center()), shape, eta, rho0 })
    }

    /// The same potential about an obstacle whose centre moves along `motion` (the shape's
    /// centre becomes the motion's start).
    ///
    /// # Errors
    /// [`FieldError::Motion`] if the motion is invalid.
    pub fn moving(self, motion: Motion) -> Result<Self, FieldError> {
        valid_motion("obstacle", &motion)?;
        Ok(Self { shape: self.shape.with_center(motion.start()), motion, ..self })
    }

    /// The obstacle shape of (3.6) at t = 0.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The obstacle's centre's motion.
    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    /// The obstacle where it is at `at`.
    #[inline]
    pub fn shape_at(&self, at: Instant) -> Shape {
        self.shape.with_center(self.motion.position(at))
    }

    /// U at `at`; `f64::INFINITY` inside the obstacle (ρ ≤ 0).
    pub fn value_at(&self, q: Vec2, at: Instant) -> f64 {
        let rho = self.shape_at(at).distance(q);
        if rho.is_nan() {
            return f64::NAN;
        }
        if rho <= 0.0 {
            return f64::INFINITY;
        }
        profile(rho, self.rho0).map_or(0.0, |(f, _, _)| self.eta * f)
    }

    /// ∇U at `at` = η f′(ρ) ∇ρ; NaN inside the obstacle.
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        let shape = self.shape_at(at);
        let rho = shape.distance(q);
        if rho.is_nan() || rho <= 0.0 {
            return Vec2::repeat(f64::NAN);
        }
        match profile(rho, self.rho0) {
            None => Vec2::zeros(),
            Some((_, f1, _)) => shape.distance_gradient(q) * (self.eta * f1),
        }
    }

    /// The gain η of (3.6).
    pub fn eta(&self) -> f64 {
        self.eta
    }

    /// The influence distance ρ₀ of (3.6).
    pub fn rho0(&self) -> f64 {
        self.rho0
    }
}

/// The profile f(ρ) = ½ (1/ρ − 1/ρ₀)² of (3.6) and its first two derivatives in ρ, for
/// 0 < ρ ≤ ρ₀: f′ = −(1/ρ − 1/ρ₀)/ρ², f″ = 1/ρ⁴ + 2 (1/ρ − 1/ρ₀)/ρ³.
/// Returns `None` for ρ > ρ₀ (the profile is identically 0) and ρ ≤ 0 is the caller's business.
#[inline]
pub(crate) fn profile(rho: f64, rho0: f64) -> Option<(f64, f64, f64)> {
    if rho > rho0 {
        return None;
    }
    let inv = 1.0 / rho;
    let w = inv - 1.0 / rho0;
    let inv2 = inv * inv;
    Some((0.5 * w * w, -w * inv2, inv2 * inv2 + 2.0 * w * inv2 * inv))
}

impl Potential for Firas {
    /// U of (3.6); `f64::INFINITY` inside the obstacle (ρ ≤ 0).
    fn value(&self, q: Vec2) -> f64 {
        self.value_at(q, T0)
    }

    /// ∇U = η f′(ρ) ∇ρ of (3.6); NaN inside the obstacle.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²U = η (f″ ∇ρ∇ρᵀ + f′ ∇²ρ) of (3.6); NaN inside the obstacle.
    fn hessian(&self, q: Vec2) -> Mat2 {
        let rho = self.shape.distance(q);
        if rho.is_nan() || rho <= 0.0 {
            return Mat2::repeat(f64::NAN);
        }
        match profile(rho, self.rho0) {
            None => Mat2::zeros(),
            Some((_, f1, f2)) => {
                let g = self.shape.distance_gradient(q);
                (g * g.transpose() * f2 + self.shape.distance_hessian(q) * f1) * self.eta
            }
        }
    }
}

/// Serialized form of [`Firas`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    shape: Shape,
    #[serde(default)]
    motion: Option<Motion>,
    eta: f64,
    rho0: f64,
}

impl TryFrom<Spec> for Firas {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        let f = Self::new(s.shape, s.eta, s.rho0)?;
        match s.motion {
            Some(m) => f.moving(m),
            None => Ok(f),
        }
    }
}

impl From<Firas> for Spec {
    fn from(p: Firas) -> Self {
        Spec { shape: p.shape, motion: Some(p.motion), eta: p.eta, rho0: p.rho0 }
    }
}
