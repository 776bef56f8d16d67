//! Ge and Cui's attractive potential with the relative velocity (3.5), for a moving target.

use super::error::{non_negative_gain, positive, valid_motion, FieldError};
use super::{radial, Potential, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// Attractive potential (3.5): U(q, v) = α_p ‖q_t − q‖^m + α_v ‖v_t − v‖^n, q_t and v_t the
/// target's position and velocity at the instant, α_p, m, n > 0 and α_v ≥ 0: α_v = 0 is the pure
/// position well α_p ‖q_t − q‖^m (a sweep of the velocity term may start there).
///
/// ∇_q U = α_p m r^(m−2) (q − q_t) and ∇_v U = α_v n s^(n−2) (v − v_t), r = ‖q − q_t‖,
/// s = ‖v − v_t‖ (0 at r = 0, resp. s = 0, as [`PowerAttraction`](super::PowerAttraction)). Ge and
/// Cui's force is u = −k_f (∇_q U + ∇_v U): [`Drive`](super::Drive) adds the velocity gradient
/// to the position gradient. The second term vanishes once the robot moves with the target.
///
/// The [`Potential`] implementation is the position part at t = 0 (the field seen by a robot that
/// moves with the target).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct VelocityAttraction {
    target: Motion,
    alpha_p: f64,
    m: f64,
    alpha_v: f64,
    n: f64,
}

impl VelocityAttraction {
    /// Validating constructor for (3.5): `alpha_p`, `m`, `n` finite and > 0, `alpha_v` finite and
    /// ≥ 0 (0: the position well alone), a valid target motion.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`], [`FieldError::NonPositive`] or [`FieldError::Motion`].
    pub fn new(target: Motion, alpha_p: f64, m: f64, alpha_v: f64, n: f64) -> Result<Self, FieldError> {
        valid_motion("target", &target)?;
        positive("alpha_p", alpha_p)?;
        positive("m", m)?;
        non_negative_gain("alpha_v", alpha_v, "the pure position well (no velocity term)")?;
        positive("n", n)?;
        Ok(Self { target, alpha_p, m, alpha_v, n })
    }

    /// The target's motion.
    pub fn target_motion(&self) -> &Motion {
        &self.target
    }

    /// (α_p, m, α_v, n).
    pub fn gains(&self) -> (f64, f64, f64, f64) {
        (self.alpha_p, self.m, self.alpha_v, self.n)
    }

    /// U(q, v) at `at`.
    pub fn value_at(&self, q: Vec2, v: Vec2, at: Instant) -> f64 {
        let t = self.target.at(at);
        self.alpha_p * radial::value(q - t.position, self.m)
            + self.alpha_v * radial::value(v - t.velocity, self.n)
    }

    /// ∇_q U at `at`.
    #[inline]
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        radial::gradient(q - self.target.position(at), self.m) * self.alpha_p
    }

    /// ∇_v U at `at`.
    #[inline]
    pub fn velocity_gradient_at(&self, v: Vec2, at: Instant) -> Vec2 {
        radial::gradient(v - self.target.at(at).velocity, self.n) * self.alpha_v
    }
}

impl Potential for VelocityAttraction {
    /// α_p ‖q − q_t‖^m at t = 0 (v = v_t).
    fn value(&self, q: Vec2) -> f64 {
        self.alpha_p * radial::value(q - self.target.start(), self.m)
    }

    /// ∇_q U at t = 0.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²_q U at t = 0.
    fn hessian(&self, q: Vec2) -> Mat2 {
        radial::hessian(q - self.target.start(), self.m) * self.alpha_p
    }
}

/// Serialized form of [`VelocityAttraction`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    target: Motion,
    alpha_p: f64,
    m: f64,
    alpha_v: f64,
    n: f64,
}

impl TryFrom<Spec> for VelocityAttraction {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        Self::new(s.target, s.alpha_p, s.m, s.alpha_v, s.n)
    }
}

impl From<VelocityAttraction> for Spec {
    fn from(p: VelocityAttraction) -> Self {
        Spec { target: p.target, alpha_p: p.alpha_p, m: p.m, alpha_v: p.alpha_v, n: p.n }
    }
}

#[cfg(test)]
mod zero_velocity_gain {
    use super::*;
    use crate::field::PowerAttraction;

    /// α_v = 0 is the position well α_p ‖q_t − q‖^m: its value, position gradient and Hessian are
    /// the power attraction's with ξ = α_p, whatever the velocity; α_v < 0 is refused.
    #[test]
    fn a_zero_velocity_gain_is_the_pure_position_well() {
        let t = Vec2::new(1.5, -2.0);
        let v0 = VelocityAttraction::new(Motion::Fixed(t), 0.7, 2.0, 0.0, 2.0).unwrap();
        // (3.2) is ½ ξ ‖q − q_t‖^m: ξ = 2 α_p.
        let well = PowerAttraction::new(t, 1.4, 2.0).unwrap();
        let at = Instant::at(0.3);
        for (q, v) in [((0.2, 0.4), (3.0, -1.0)), ((-4.0, 2.5), (0.0, 0.0)), ((1.5, -2.0), (1e3, 1e3))] {
            let (q, v) = (Vec2::new(q.0, q.1), Vec2::new(v.0, v.1));
            assert_eq!(v0.value_at(q, v, at), well.value(q));
            assert_eq!(v0.gradient_at(q, at), well.gradient(q));
            assert_eq!(v0.velocity_gradient_at(v, at), Vec2::zeros());
            assert_eq!(v0.hessian(q), well.hessian(q));
        }
        let e = VelocityAttraction::new(Motion::Fixed(t), 0.7, 2.0, -0.25, 2.0).unwrap_err().to_string();
        assert_eq!(e, "alpha_v = -0.25 must be > 0, or 0 for the pure position well (no velocity term)");
    }
}
