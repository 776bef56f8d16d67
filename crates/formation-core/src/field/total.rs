//! The total potential field (3.1): the sum of its terms.

use super::{Potential, Term};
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
