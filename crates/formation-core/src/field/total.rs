//! The total potential field (3.1): the sum of its terms.

use super::{Potential, Term};
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// The total potential U_Total = U_Att + U_Rep (3.1): the sum of its terms. The
/// [`Potential`] implementation sums the terms' values, gradients and Hessians.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Field {
    /// The terms of (3.1); every term is valid by construction.
    pub terms: Vec<Term>,
}

impl Field {
    /// The field (3.1) with these terms.
    pub fn new(terms: Vec<Term>) -> Self {
        Self { terms }
    }

    /// Smallest signed distance from q to any obstacle surface: the shapes of the FIRAS (3.6)
    /// and Ge–Cui (3.14) terms, the obstacle discs of navigation functions (4.14) and their
    /// workspace circle (4.13) measured inward. `None` if the field has no obstacles. Negative
    /// when q is inside an obstacle or outside a workspace; NaN if q is NaN.
    pub fn clearance(&self, q: Vec2) -> Option<f64> {
        let mut best: Option<f64> = None;
        for c in self.terms.iter().filter_map(|t| t.clearance(q)) {
            best = Some(match best {
                Some(b) if b.is_nan() || b <= c => b,
                _ => c,
            });
        }
        best
    }

    /// True if q is in the free space of (4.9)/(3.6): q finite and clearance > 0, or q finite
    /// and the field has no obstacles.
    pub fn is_free(&self, q: Vec2) -> bool {
        q.x.is_finite()
            && q.y.is_finite()
            && match self.clearance(q) {
                None => true,
                Some(c) => c > 0.0,
            }
    }
}

/// The field at an instant: targets and obstacles where they are then, and (3.5)'s velocity.
impl Field {
    /// Σ U_i(q, v) at `at`.
    pub fn value_at(&self, q: Vec2, v: Vec2, at: Instant) -> f64 {
        self.terms.iter().map(|t| t.value_at(q, v, at)).sum()
    }

    /// Σ ∇_q U_i at `at`.
    #[inline]
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        self.terms.iter().fold(Vec2::zeros(), |acc, t| acc + t.gradient_at(q, at))
    }

    /// Σ ∇_v U_i at `at` over the velocity-dependent terms (3.5); `None` if there are none.
    #[inline]
    pub fn velocity_gradient_at(&self, v: Vec2, at: Instant) -> Option<Vec2> {
        self.terms.iter().filter_map(|t| t.velocity_gradient_at(v, at)).reduce(|a, b| a + b)
    }

    /// Whether a term depends on the robot's velocity ((3.5)).
    pub fn has_velocity_term(&self) -> bool {
        self.terms.iter().any(|t| matches!(t, Term::Velocity(_)))
    }

    /// [`Field::clearance`] with the obstacles where they are at `at`.
    pub fn clearance_at(&self, q: Vec2, at: Instant) -> Option<f64> {
        let mut best: Option<f64> = None;
        for c in self.terms.iter().filter_map(|t| t.clearance_at(q, at)) {
            best = Some(match best {
                Some(b) if b.is_nan() || b <= c => b,
                _ => c,
            });
        }
        best
    }

    /// Whether anything in the field moves.
    pub fn moves(&self) -> bool {
        self.terms.iter().any(|t| t.motions().iter().any(|m| !m.is_fixed()))
    }

    /// The kinks of every motion in the field (unsorted, possibly repeated).
    pub fn kinks(&self) -> Vec<f64> {
        self.terms.iter().flat_map(|t| t.motions().into_iter().flat_map(|m| m.kinks())).collect()
    }
}

impl Potential for Field {
    /// Σ U_i (3.1).
    fn value(&self, q: Vec2) -> f64 {
        self.terms.iter().map(|t| t.value(q)).sum()
    }

    /// Σ ∇U_i (3.1).
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.terms.iter().fold(Vec2::zeros(), |acc, t| acc + t.gradient(q))
    }

    /// Σ ∇²U_i (3.1).
    fn hessian(&self, q: Vec2) -> Mat2 {
        self.terms.iter().fold(Mat2::zeros(), |acc, t| acc + t.hessian(q))
    }
}

impl From<Vec<Term>> for Field {
    fn from(terms: Vec<Term>) -> Self {
        Self { terms }
    }
}
