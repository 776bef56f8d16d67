//! The power-law attractive potential (3.2).

use super::error::{finite_point, positive, valid_motion, FieldError};
use super::{radial, Potential, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// Attractive potential (3.2): U(q) = ½ ξ ‖q − q_tar‖^m, with ξ > 0 and m > 0.
///
/// Gradient ½ ξ m r^(m−2) (q − q_tar); Hessian ½ ξ m r^(m−2) (I + (m−2) e eᵀ), r = ‖q − q_tar‖,
/// e = (q − q_tar)/r. At the target the gradient is 0 and the Hessian is ξ I for m = 2, 0 for
/// m > 2 (the limits), and 0 for m < 2 (where the Hessian is unbounded); never NaN. The target
/// may move ([`PowerAttraction::moving`]); the [`Potential`] implementation is the field at
/// t = 0, [`PowerAttraction::value_at`] and [`PowerAttraction::gradient_at`] the field at any
/// instant.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct PowerAttraction {
    target: Motion,
    xi: f64,
    m: f64,
}

impl PowerAttraction {
    /// Validating constructor for (3.2): `xi` > 0, `m` > 0, all finite.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] naming the parameter.
    pub fn new(target: Vec2, xi: f64, m: f64) -> Result<Self, FieldError> {
        finite_point(["target.x", "target.y"], target)?;
        positive("xi", xi)?;
        positive("m", m)?;
        Ok(Self { target: Motion::Fixed(target), xi, m })
    }

    /// The same potential about a moving target.
    ///
    /// # Errors
    /// [`FieldError::Motion`] if the motion is invalid.
    pub fn moving(self, target: Motion) -> Result<Self, FieldError> {
        valid_motion("target", &target)?;
        Ok(Self { target, ..self })
    }

    /// The target q_tar of (3.2) at t = 0.
    pub fn target(&self) -> Vec2 {
        self.target.start()
    }

    /// The target's motion.
    pub fn target_motion(&self) -> &Motion {
        &self.target
    }

    /// U at `at` (the target where it is then).
    #[inline]
    pub fn value_at(&self, q: Vec2, at: Instant) -> f64 {
        0.5 * self.xi * radial::value(q - self.target.position(at), self.m)
    }

    /// ∇U at `at`.
    #[inline]
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        radial::gradient(q - self.target.position(at), self.m) * (0.5 * self.xi)
    }

    /// The gain ξ of (3.2).
    pub fn xi(&self) -> f64 {
        self.xi
    }

    /// The exponent m of (3.2).
    pub fn m(&self) -> f64 {
        self.m
    }
}

impl Potential for PowerAttraction {
    /// U = ½ ξ ‖q − q_tar‖^m (3.2).
    fn value(&self, q: Vec2) -> f64 {
        self.value_at(q, T0)
    }

    /// ∇U = ½ ξ m ‖q − q_tar‖^(m−2) (q − q_tar) (3.3); 0 at the target.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²U of (3.2); see the type's documentation for the value at the target.
    fn hessian(&self, q: Vec2) -> Mat2 {
        radial::hessian(q - self.target(), self.m) * (0.5 * self.xi)
    }
}

/// Serialized form of [`PowerAttraction`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    target: Motion,
    xi: f64,
    m: f64,
}

impl TryFrom<Spec> for PowerAttraction {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        Self::new(s.target.start(), s.xi, s.m)?.moving(s.target)
    }
}

impl From<PowerAttraction> for Spec {
    fn from(p: PowerAttraction) -> Self {
        Spec { target: p.target, xi: p.xi, m: p.m }
    }
}
