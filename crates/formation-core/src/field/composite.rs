//! The composite quadratic/linear ("conic beyond s") attractive potential (3.4).

use super::error::{finite_point, positive, valid_motion, FieldError};
use super::{Potential, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// Relative tolerance within which ξ and k count as equal for the continuity test of (3.4).
const CONTINUITY_RTOL: f64 = 1e-12;

/// Composite attractive potential (3.4), d = ‖q − q_tar‖:
/// U = ξ d² for d < s, and U = 2 k s d − k s² for d ≥ s.
///
/// U (and ∇U) is continuous at d = s only if ξ = k (THESIS_NOTES item 8: the thesis's example
/// ξ = 3, k = 1.5 jumps); the constructor rejects ξ ≠ k unless the discontinuity is explicitly
/// allowed. Inside: ∇U = 2 ξ (q − q_tar), ∇²U = 2 ξ I. Outside: ∇U = 2 k s e,
/// ∇²U = 2 k s (I − e eᵀ)/d, e = (q − q_tar)/d.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct CompositeAttraction {
    target: Motion,
    xi: f64,
    k: f64,
    s: f64,
    allow_discontinuity: bool,
}

impl CompositeAttraction {
    /// Validating constructor for (3.4): `xi`, `k`, `s` finite and > 0; returns
    /// [`FieldError::Discontinuous`] unless ξ = k (relative 1e-12) or `allow_discontinuity`.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`], [`FieldError::NonPositive`] or [`FieldError::Discontinuous`].
    pub fn new(target: Vec2, xi: f64, k: f64, s: f64, allow_discontinuity: bool) -> Result<Self, FieldError> {
        finite_point(["target.x", "target.y"], target)?;
        positive("xi", xi)?;
        positive("k", k)?;
        positive("s", s)?;
        if !allow_discontinuity && (xi - k).abs() > CONTINUITY_RTOL * xi.max(k) {
            return Err(FieldError::Discontinuous { xi, k });
        }
        Ok(Self { target: Motion::Fixed(target), xi, k, s, allow_discontinuity })
    }

    /// The same potential about a moving target.
    ///
    /// # Errors
    /// [`FieldError::Motion`] if the motion is invalid.
    pub fn moving(self, target: Motion) -> Result<Self, FieldError> {
        valid_motion("target", &target)?;
        Ok(Self { target, ..self })
    }

    /// The target q_tar of (3.4) at t = 0.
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
        let d = (q - self.target.position(at)).norm();
        if d < self.s {
            self.xi * d * d
        } else {
            2.0 * self.k * self.s * d - self.k * self.s * self.s
        }
    }

    /// ∇U at `at`: 2 ξ (q − q_tar) inside, 2 k s e outside.
    #[inline]
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        let dv = q - self.target.position(at);
        let d = dv.norm();
        if d < self.s {
            dv * (2.0 * self.xi)
        } else {
            dv * (2.0 * self.k * self.s / d)
        }
    }

    /// The quadratic gain ξ of (3.4).
    pub fn xi(&self) -> f64 {
        self.xi
    }

    /// The linear gain k of (3.4).
    pub fn k(&self) -> f64 {
        self.k
    }

    /// The switching distance s of (3.4).
    pub fn s(&self) -> f64 {
        self.s
    }

    /// Whether the constructor was allowed to accept ξ ≠ k (a jump at d = s in (3.4)).
    pub fn allows_discontinuity(&self) -> bool {
        self.allow_discontinuity
    }
}

impl Potential for CompositeAttraction {
    /// U of (3.4).
    fn value(&self, q: Vec2) -> f64 {
        self.value_at(q, T0)
    }

    /// ∇U of (3.4): 2 ξ (q − q_tar) inside, 2 k s e outside.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²U of (3.4): 2 ξ I inside, 2 k s (I − e eᵀ)/d outside.
    fn hessian(&self, q: Vec2) -> Mat2 {
        let dv = q - self.target();
        let d = dv.norm();
        if d < self.s {
            Mat2::identity() * (2.0 * self.xi)
        } else {
            let e = dv / d;
            (Mat2::identity() - e * e.transpose()) * (2.0 * self.k * self.s / d)
        }
    }
}

/// Serialized form of [`CompositeAttraction`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    target: Motion,
    xi: f64,
    k: f64,
    s: f64,
    #[serde(default)]
    allow_discontinuity: bool,
}

impl TryFrom<Spec> for CompositeAttraction {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        Self::new(s.target.start(), s.xi, s.k, s.s, s.allow_discontinuity)?.moving(s.target)
    }
}

impl From<CompositeAttraction> for Spec {
    fn from(p: CompositeAttraction) -> Self {
        Spec { target: p.target, xi: p.xi, k: p.k, s: p.s, allow_discontinuity: p.allow_discontinuity }
    }
}
