//! The obstacle functions of the sphere world: β_0 (4.13), β_j (4.14) and their product β
//! (4.4) with its gradient and Hessian.
//!
//! Sign convention (THESIS_NOTES item 1): β_0 = r_0² − ‖q − q_0‖² > 0 inside the workspace,
//! β_j = ‖q − q_j‖² − r_j² > 0 outside obstacle j, so β > 0 exactly on the free space.

use super::NavigationFunction;
use crate::field::T0;
use crate::time::Instant;
use crate::{Mat2, Vec2};

impl NavigationFunction {
    /// β_j(q) of (4.13)/(4.14) in the sign convention of the type's documentation: j = 0 is the
    /// workspace, r_0² − ‖q − q_0‖²; j = 1…M is obstacle j, ‖q − q_j‖² − r_j². NaN for j > M.
    /// At t = 0; see [`NavigationFunction::beta_j_at`].
    pub fn beta_j(&self, j: usize, q: Vec2) -> f64 {
        self.beta_j_at(j, q, T0)
    }

    /// β_j(q) with the obstacles where they are at `at`.
    pub fn beta_j_at(&self, j: usize, q: Vec2, at: Instant) -> f64 {
        self.factor(j, q, at).map_or(f64::NAN, |(b, _, _)| b)
    }

    /// β(q) = ∏_{j=0}^{M} β_j(q) of (4.4): > 0 exactly on the free space (at t = 0).
    pub fn beta(&self, q: Vec2) -> f64 {
        self.beta_at(q, T0)
    }

    /// β(q) with the obstacles where they are at `at`.
    pub fn beta_at(&self, q: Vec2, at: Instant) -> f64 {
        (0..=self.obstacles.len()).fold(1.0, |p, j| p * self.beta_j_at(j, q, at))
    }

    /// (β, ∇β, ∇²β) of (4.4) at any q, by the product rule (no allocation), at t = 0.
    pub fn beta_derivatives(&self, q: Vec2) -> (f64, Vec2, Mat2) {
        let s = self.quotient_sums(q, T0);
        if s.has_zero {
            self.beta_derivatives_direct(q, T0)
        } else {
            s.derivatives()
        }
    }

    /// Σ_j ∇β_j/β_j and Σ_j (∇²β_j/β_j − ∇β_j∇β_jᵀ/β_j²) over the factors, so that
    /// ∇β = β Σ ∇β_j/β_j and ∇²β = β [(Σ ∇β_j/β_j)(Σ ∇β_j/β_j)ᵀ + Σ (∇²β_j/β_j − …)], valid
    /// wherever no factor is exactly 0.
    #[inline]
    fn quotient_sums(&self, q: Vec2, at: Instant) -> QuotientSums {
        let mut s = QuotientSums {
            beta: 1.0,
            first: Vec2::zeros(),
            second: Mat2::zeros(),
            all_positive: true,
            has_zero: false,
        };
        for j in 0..=self.obstacles.len() {
            let Some((b, g, h)) = self.factor(j, q, at) else {
                continue;
            };
            s.beta *= b;
            s.all_positive &= b > 0.0;
            if b == 0.0 {
                s.has_zero = true;
            } else {
                let gb = g / b;
                s.first += gb;
                s.second += h / b - gb * gb.transpose();
            }
        }
        s
    }

    /// The product rule written out without divisions, for points where some β_j = 0.
    fn beta_derivatives_direct(&self, q: Vec2, at: Instant) -> (f64, Vec2, Mat2) {
        let n = self.obstacles.len();
        let b = |i: usize| self.beta_j_at(i, q, at);
        let prod_except =
            |x: usize, y: usize| (0..=n).filter(|&i| i != x && i != y).fold(1.0, |p, i| p * b(i));
        let mut grad = Vec2::zeros();
        let mut hess = Mat2::zeros();
        for j in 0..=n {
            let Some((_, gj, hj)) = self.factor(j, q, at) else {
                continue;
            };
            grad += gj * prod_except(j, j);
            hess += hj * prod_except(j, j);
            for l in (0..=n).filter(|&l| l != j) {
                if let Some((_, gl, _)) = self.factor(l, q, at) {
                    hess += gj * gl.transpose() * prod_except(j, l);
                }
            }
        }
        (self.beta_at(q, at), grad, hess)
    }

    /// β_j with its gradient and (constant) Hessian, obstacle j where it is at `at`; None for
    /// j > M.
    #[inline]
    pub(super) fn factor(&self, j: usize, q: Vec2, at: Instant) -> Option<(f64, Vec2, Mat2)> {
        if j == 0 {
            let p = q - self.workspace_center;
            let r0 = self.workspace_radius;
            Some((r0 * r0 - p.norm_squared(), p * -2.0, Mat2::identity() * -2.0))
        } else {
            let r = self.obstacles.get(j - 1)?.1;
            let p = q - self.motions[j - 1].position(at);
            Some((p.norm_squared() - r * r, p * 2.0, Mat2::identity() * 2.0))
        }
    }

    /// (β, ∇β, ∇²β) if q is in the free space (every β_j > 0), else None.
    #[inline]
    pub(super) fn free_beta(&self, q: Vec2, at: Instant) -> Option<(f64, Vec2, Mat2)> {
        let s = self.quotient_sums(q, at);
        s.all_positive.then(|| s.derivatives())
    }
}

/// Accumulated quotients of the product rule for β = ∏ β_j (see `quotient_sums`).
struct QuotientSums {
    beta: f64,
    first: Vec2,
    second: Mat2,
    all_positive: bool,
    has_zero: bool,
}

impl QuotientSums {
    /// (β, ∇β, ∇²β).
    #[inline]
    fn derivatives(&self) -> (f64, Vec2, Mat2) {
        let grad = self.first * self.beta;
        let hess = (self.second + self.first * self.first.transpose()) * self.beta;
        (self.beta, grad, hess)
    }
}
