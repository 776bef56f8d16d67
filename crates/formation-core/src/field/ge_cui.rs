//! Ge and Cui's repulsive potential with the distance-to-target factor (3.14).

use super::error::{finite_point, positive, valid_motion, FieldError};
use super::{firas, radial, Potential, Shape, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// Ge–Cui repulsive potential (3.14), ρ = ρ_RO the signed distance to the obstacle surface and
/// ρ_RT = ‖q − q_tar‖: U = ½ η (1/ρ − 1/ρ₀)² ρ_RT^n for 0 < ρ ≤ ρ₀, and U = 0 for ρ > ρ₀.
///
/// With F(ρ) = ½ η (1/ρ − 1/ρ₀)² and G = ρ_RT^n: ∇U = F′ G ∇ρ + F ∇G and
/// ∇²U = F″ G ∇ρ∇ρᵀ + F′ G ∇²ρ + F′ (∇ρ ∇Gᵀ + ∇G ∇ρᵀ) + F ∇²G. At the target ∇G and ∇²G take
/// the conventions of [`PowerAttraction`](super::PowerAttraction) (0, or the finite limit).
///
/// Same convention as [`Firas`](super::Firas) inside the obstacle (ρ ≤ 0): value
/// `f64::INFINITY`, gradient and Hessian NaN; collisions are detected through the clearance.
///
/// The obstacle and the target may move ([`GeCui::moving`]); the [`Potential`] implementation is
/// the field at t = 0, the `*_at` methods at any instant.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct GeCui {
    /// The shape at t = 0.
    shape: Shape,
    /// Its centre's motion.
    motion: Motion,
    eta: f64,
    rho0: f64,
    target: Motion,
    n: f64,
}

impl GeCui {
    /// Validating constructor for (3.14): a valid shape, `eta`, `rho0`, `n` finite and > 0, a
    /// finite target outside the obstacle.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`], [`FieldError::NonPositive`], or
    /// [`FieldError::TargetInObstacle`] (index 0) if the target's clearance is ≤ 0.
    pub fn new(shape: Shape, eta: f64, rho0: f64, target: Vec2, n: f64) -> Result<Self, FieldError> {
        shape.validate()?;
        positive("eta", eta)?;
        positive("rho0", rho0)?;
        finite_point(["target.x", "target.y"], target)?;
        positive("n", n)?;
        let clearance = shape.distance(target);
        if clearance <= 0.0 {
            return Err(FieldError::TargetInObstacle { index: 0, target: target.into(), clearance });
        }
        Ok(Self { motion: Motion::Fixed(shape.center()), shape, eta, rho0, target: Motion::Fixed(target), n })
    }

    /// The same potential with the obstacle's centre moving along `obstacle` (the shape's
    /// centre becomes its start) and the target along `target`. The target must be outside the
    /// obstacle at t = 0; along the motion the caller checks it.
    ///
    /// # Errors
    /// [`FieldError::Motion`] if a motion is invalid; [`FieldError::TargetInObstacle`] (index 0)
    /// if the target starts inside the obstacle.
    pub fn moving(self, obstacle: Motion, target: Motion) -> Result<Self, FieldError> {
        valid_motion("obstacle", &obstacle)?;
        valid_motion("target", &target)?;
        let shape = self.shape.with_center(obstacle.start());
        let start = target.start();
        let clearance = shape.distance(start);
        if clearance <= 0.0 {
            return Err(FieldError::TargetInObstacle { index: 0, target: start.into(), clearance });
        }
        Ok(Self { shape, motion: obstacle, target, ..self })
    }

    /// The obstacle shape of (3.14) at t = 0.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The obstacle's centre's motion.
    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    /// The target's motion.
    pub fn target_motion(&self) -> &Motion {
        &self.target
    }

    /// The obstacle where it is at `at`.
    #[inline]
    pub fn shape_at(&self, at: Instant) -> Shape {
        self.shape.with_center(self.motion.position(at))
    }

    /// U at `at`; `f64::INFINITY` inside the obstacle.
    pub fn value_at(&self, q: Vec2, at: Instant) -> f64 {
        let rho = self.shape_at(at).distance(q);
        if rho.is_nan() {
            return f64::NAN;
        }
        if rho <= 0.0 {
            return f64::INFINITY;
        }
        match firas::profile(rho, self.rho0) {
            None => 0.0,
            Some((f, _, _)) => self.eta * f * radial::value(q - self.target.position(at), self.n),
        }
    }

    /// ∇U at `at`; NaN inside the obstacle.
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        let shape = self.shape_at(at);
        let rho = shape.distance(q);
        if rho.is_nan() || rho <= 0.0 {
            return Vec2::repeat(f64::NAN);
        }
        match firas::profile(rho, self.rho0) {
            None => Vec2::zeros(),
            Some((f, f1, _)) => {
                let d = q - self.target.position(at);
                let g = radial::value(d, self.n);
                let gg = radial::gradient(d, self.n);
                (shape.distance_gradient(q) * (f1 * g) + gg * f) * self.eta
            }
        }
    }

    /// The gain η of (3.14).
    pub fn eta(&self) -> f64 {
        self.eta
    }

    /// The influence distance ρ₀ of (3.14).
    pub fn rho0(&self) -> f64 {
        self.rho0
    }

    /// The target q_tar of (3.14) at t = 0.
    pub fn target(&self) -> Vec2 {
        self.target.start()
    }

    /// The exponent n of ρ_RT in (3.14).
    pub fn n(&self) -> f64 {
        self.n
    }
}

impl Potential for GeCui {
    /// U of (3.14); `f64::INFINITY` inside the obstacle.
    fn value(&self, q: Vec2) -> f64 {
        self.value_at(q, T0)
    }

    /// ∇U of (3.14); NaN inside the obstacle.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²U of (3.14); NaN inside the obstacle.
    fn hessian(&self, q: Vec2) -> Mat2 {
        let rho = self.shape.distance(q);
        if rho.is_nan() || rho <= 0.0 {
            return Mat2::repeat(f64::NAN);
        }
        match firas::profile(rho, self.rho0) {
            None => Mat2::zeros(),
            Some((f, f1, f2)) => {
                let d = q - self.target();
                let g = radial::value(d, self.n);
                let gg = radial::gradient(d, self.n);
                let hg = radial::hessian(d, self.n);
                let dr = self.shape.distance_gradient(q);
                let hr = self.shape.distance_hessian(q);
                let cross = dr * gg.transpose() + gg * dr.transpose();
                (dr * dr.transpose() * (f2 * g) + hr * (f1 * g) + cross * f1 + hg * f) * self.eta
            }
        }
    }
}

/// Serialized form of [`GeCui`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    shape: Shape,
    #[serde(default)]
    motion: Option<Motion>,
    eta: f64,
    rho0: f64,
    target: Motion,
    n: f64,
}

impl TryFrom<Spec> for GeCui {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        let g = Self::new(s.shape, s.eta, s.rho0, s.target.start(), s.n)?;
        let obstacle = s.motion.unwrap_or(Motion::Fixed(s.shape.center()));
        g.moving(obstacle, s.target)
    }
}

impl From<GeCui> for Spec {
    fn from(p: GeCui) -> Self {
        Spec { shape: p.shape, motion: Some(p.motion), eta: p.eta, rho0: p.rho0, target: p.target, n: p.n }
    }
}
