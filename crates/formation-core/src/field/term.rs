//! One term of the total potential (3.1): an attractive or a repulsive potential, or a
//! navigation function that is both.

use super::{CompositeAttraction, Firas, GeCui, NavigationFunction, Potential, PowerAttraction};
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
}

impl Term {
    /// Signed distance from q to the nearest obstacle surface this term knows of (the shape of
    /// (3.6)/(3.14); the discs of (4.14) and, measured inward, the workspace circle of (4.13));
    /// `None` for the attractive terms (3.2)/(3.4), which have no obstacles.
    pub fn clearance(&self, q: Vec2) -> Option<f64> {
        match self {
            Term::Attraction(_) | Term::Composite(_) => None,
            Term::Firas(t) => Some(t.shape().distance(q)),
            Term::GeCui(t) => Some(t.shape().distance(q)),
            Term::Navigation(t) => Some(t.clearance(q)),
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

impl From<NavigationFunction> for Term {
    fn from(t: NavigationFunction) -> Self {
        Term::Navigation(t)
    }
}
