//! The obstacle functions of the sphere world: β_0 (4.13), β_j (4.14) and their product β
//! (4.4) with its gradient and Hessian.
//!
//! Sign convention (THESIS_NOTES item 1): β_0 = r_0² − ‖q − q_0‖² > 0 inside the workspace,
//! β_j = ‖q − q_j‖² − r_j² > 0 outside obstacle j, so β > 0 exactly on the free space.

use super::NavigationFunction;
use crate::{Mat2, Vec2};

impl NavigationFunction {
    /// β_j(q) of (4.13)/(4.14) in the sign convention of the type's documentation: j = 0 is the
    /// workspace, r_0² − ‖q − q_0‖²; j = 1…M is obstacle j, ‖q − q_j‖² − r_j². NaN for j > M.
    pub fn beta_j(&self, j: usize, q: Vec2) -> f64 {
        self.factor(j, q).map_or(f64::NAN, |(b, _, _)| b)
    }

    /// β(q) = ∏_{j=0}^{M} β_j(q) of (4.4): > 0 exactly on the free space.
    pub fn beta(&self, q: Vec2) -> f64 {
        (0..=self.obstacles.len()).fold(1.0, |p, j| p * self.beta_j(j, q))
    }

    /// (β, ∇β, ∇²β) of (4.4) at any q, by the product rule (no allocation).
    pub fn beta_derivatives(&self, q: Vec2) -> (f64, Vec2, Mat2) {
        let s = self.quotient_sums(q);
        if s.has_zero {
            self.beta_derivatives_direct(q)
        } else {
            s.derivatives()
        }
    }

    /// Σ_j ∇β_j/β_j and Σ_j (∇²β_j/β_j − ∇β_j∇β_jᵀ/β_j²) over the factors, so that
    /// ∇β = β Σ ∇β_j/β_j and ∇²β = β [(Σ ∇β_j/β_j)(Σ ∇β_j/β_j)ᵀ + Σ (∇²β_j/β_j − …)], valid
    /// wherever no factor is exactly 0.
    #[inline]
    fn quotient_sums(&self, q: Vec2) -> QuotientSums {
        let mut s = QuotientSums {
            beta: 1.0,
            first: Vec2::zeros(),
            second: Mat2::zeros(),
            all_positive: true,
            has_zero: false,
        };
        for j in 0..=self.obstacles.len() {
            let Some((b, g, h)) = self.factor(j, q) else {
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
    fn beta_derivatives_direct(&self, q: Vec2) -> (f64, Vec2, Mat2) {
        let n = self.obstacles.len();
        let b = |i: usize| self.beta_j(i, q);
        let prod_except =
            |x: usize, y: usize| (0..=n).filter(|&i| i != x && i != y).fold(1.0, |p, i| p * b(i));
        let mut grad = Vec2::zeros();
        let mut hess = Mat2::zeros();
        for j in 0..=n {
            let Some((_, gj, hj)) = self.factor(j, q) else {
                continue;
            };
            grad += gj * prod_except(j, j);
            hess += hj * prod_except(j, j);
            for l in (0..=n).filter(|&l| l != j) {
                if let Some((_, gl, _)) = self.factor(l, q) {
                    hess += gj * gl.transpose() * prod_except(j, l);
                }
            }
        }
        (self.beta(q), grad, hess)
    }

    /// β_j with its gradient and (constant) Hessian; None for j > M.
    #[inline]
    pub(super) fn factor(&self, j: usize, q: Vec2) -> Option<(f64, Vec2, Mat2)> {
        if j == 0 {
            let p = q - self.workspace_center;
            let r0 = self.workspace_radius;
            Some((r0 * r0 - p.norm_squared(), p * -2.0, Mat2::identity() * -2.0))
        } else {
            let &(c, r) = self.obstacles.get(j - 1)?;
            let p = q - c;
            Some((p.norm_squared() - r * r, p * 2.0, Mat2::identity() * 2.0))
        }
    }

    /// (β, ∇β, ∇²β) if q is in the free space (every β_j > 0), else None.
    #[inline]
    pub(super) fn free_beta(&self, q: Vec2) -> Option<(f64, Vec2, Mat2)> {
        let s = self.quotient_sums(q);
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
