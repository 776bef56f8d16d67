//! One term of the total potential (3.1): an attractive or a repulsive potential, or a
//! navigation function that is both.

use super::{
    CompositeAttraction, Firas, GeCui, NavigationFunction, Potential, PowerAttraction, VelocityAttraction,
};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// One term of the total potential U_Total = U_Att + U_Rep (3.1).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Term {
    /// Power-law attraction (3.2).
    Attraction(PowerAttraction),
    /// Composite quadratic/linear attraction (3.4).
    Composite(CompositeAttraction),
    /// FIRAS repulsion (3.6).
    Firas(Firas),
    /// Ge–Cui repulsion (3.14).
    GeCui(GeCui),
    /// Navigation function of a sphere world (4.17).
    Navigation(NavigationFunction),
    /// Ge–Cui attraction with the relative velocity (3.5).
    Velocity(VelocityAttraction),
}

impl Term {
    /// Signed distance from q to the nearest obstacle surface this term knows of (the shape of
    /// (3.6)/(3.14); the discs of (4.14) and, measured inward, the workspace circle of (4.13));
    /// `None` for the attractive terms (3.2)/(3.4), which have no obstacles.
    pub fn clearance(&self, q: Vec2) -> Option<f64> {
        match self {
            Term::Attraction(_) | Term::Composite(_) | Term::Velocity(_) => None,
            Term::Firas(t) => Some(t.shape().distance(q)),
            Term::GeCui(t) => Some(t.shape().distance(q)),
            Term::Navigation(t) => Some(t.clearance(q)),
        }
    }

    /// [`Term::clearance`] with the obstacles where they are at `at`.
    pub fn clearance_at(&self, q: Vec2, at: Instant) -> Option<f64> {
        match self {
            Term::Attraction(_) | Term::Composite(_) | Term::Velocity(_) => None,
            Term::Firas(t) => Some(t.shape_at(at).distance(q)),
            Term::GeCui(t) => Some(t.shape_at(at).distance(q)),
            Term::Navigation(t) => Some(t.clearance_at(q, at)),
        }
    }

    /// U(q, v) at `at`: the target and the obstacles where they are then (only (3.5) reads v).
    pub fn value_at(&self, q: Vec2, v: Vec2, at: Instant) -> f64 {
        match self {
            Term::Attraction(t) => t.value_at(q, at),
            Term::Composite(t) => t.value_at(q, at),
            Term::Firas(t) => t.value_at(q, at),
            Term::GeCui(t) => t.value_at(q, at),
            Term::Navigation(t) => t.value_at(q, at),
            Term::Velocity(t) => t.value_at(q, v, at),
        }
    }

    /// ∇_q U at `at`.
    #[inline]
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        match self {
            Term::Attraction(t) => t.gradient_at(q, at),
            Term::Composite(t) => t.gradient_at(q, at),
            Term::Firas(t) => t.gradient_at(q, at),
            Term::GeCui(t) => t.gradient_at(q, at),
            Term::Navigation(t) => t.gradient_at(q, at),
            Term::Velocity(t) => t.gradient_at(q, at),
        }
    }

    /// ∇_v U at `at`: only (3.5) depends on the velocity (`None` for every other term).
    #[inline]
    pub fn velocity_gradient_at(&self, v: Vec2, at: Instant) -> Option<Vec2> {
        match self {
            Term::Velocity(t) => Some(t.velocity_gradient_at(v, at)),
            _ => None,
        }
    }

    /// Every motion of the term: its target's (if it has one) and its obstacles'.
    pub fn motions(&self) -> Vec<&Motion> {
        match self {
            Term::Attraction(t) => vec![t.target_motion()],
            Term::Composite(t) => vec![t.target_motion()],
            Term::Velocity(t) => vec![t.target_motion()],
            Term::Firas(t) => vec![t.motion()],
            Term::GeCui(t) => vec![t.motion(), t.target_motion()],
            Term::Navigation(t) => std::iter::once(t.target_motion()).chain(t.obstacle_motions()).collect(),
        }
    }

    /// The term as a trait object.
    fn inner(&self) -> &dyn Potential {
        match self {
            Term::Attraction(t) => t,
            Term::Composite(t) => t,
            Term::Firas(t) => t,
            Term::GeCui(t) => t,
            Term::Navigation(t) => t,
            Term::Velocity(t) => t,
        }
    }
}

impl Potential for Term {
    /// The value of the wrapped term ((3.2), (3.4), (3.6), (3.14) or (4.17)).
    fn value(&self, q: Vec2) -> f64 {
        self.inner().value(q)
    }

    /// The gradient of the wrapped term.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.inner().gradient(q)
    }

    /// The Hessian of the wrapped term.
    fn hessian(&self, q: Vec2) -> Mat2 {
        self.inner().hessian(q)
    }
}

impl From<PowerAttraction> for Term {
    fn from(t: PowerAttraction) -> Self {
        Term::Attraction(t)
    }
}

impl From<CompositeAttraction> for Term {
    fn from(t: CompositeAttraction) -> Self {
        Term::Composite(t)
    }
}

impl From<Firas> for Term {
    fn from(t: Firas) -> Self {
        Term::Firas(t)
    }
}

impl From<GeCui> for Term {
    fn from(t: GeCui) -> Self {
        Term::GeCui(t)
    }
}

impl From<VelocityAttraction> for Term {
    fn from(t: VelocityAttraction) -> Self {
        Term::Velocity(t)
    }
}

impl From<NavigationFunction> for Term {
    fn from(t: NavigationFunction) -> Self {
        Term::Navigation(t)
    }
}
