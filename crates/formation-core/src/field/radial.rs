//! The radial power r^m, r = ‖d‖, with its gradient and Hessian (shared by (3.2) and (3.14)).
//!
//! For r > 0: ∇ r^m = m r^(m−1) e and ∇² r^m = m r^(m−2) (I + (m−2) e eᵀ), e = d / r.
//! At r = 0 the gradient is returned as 0 and the Hessian as its limit when that is finite
//! (2 I for m = 2, 0 for m > 2) and 0 otherwise; nothing here ever returns NaN for finite d.

use crate::{Mat2, Vec2};

/// `c · x`, but exactly 0 when `x == 0` (so an infinite `c` does not produce NaN).
#[inline]
pub(crate) fn mul0(c: f64, x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        c * x
    }
}

/// r^m.
#[inline]
pub(crate) fn value(d: Vec2, m: f64) -> f64 {
    d.norm().powf(m)
}

/// ∇ r^m = m r^(m−1) e; 0 at r = 0.
#[inline]
pub(crate) fn gradient(d: Vec2, m: f64) -> Vec2 {
    if m == 2.0 {
        // The common quadratic case, without the root and the power.
        return d * 2.0;
    }
    let r = d.norm();
    if r == 0.0 || !r.is_finite() {
        return if r == 0.0 { Vec2::zeros() } else { Vec2::repeat(f64::NAN) };
    }
    let e = d / r;
    let c = m * r.powf(m - 1.0);
    Vec2::new(mul0(c, e.x), mul0(c, e.y))
}

/// ∇² r^m = m r^(m−2) (I + (m−2) e eᵀ); at r = 0 the finite limit (2 I for m = 2, 0 for m > 2)
/// or 0 where the limit is infinite (m < 2).
#[inline]
pub(crate) fn hessian(d: Vec2, m: f64) -> Mat2 {
    if m == 2.0 && d.x.is_finite() && d.y.is_finite() {
        return Mat2::identity() * 2.0;
    }
    let r = d.norm();
    if r == 0.0 {
        return if m == 2.0 { Mat2::identity() * 2.0 } else { Mat2::zeros() };
    }
    if !r.is_finite() {
        return Mat2::repeat(f64::NAN);
    }
    let e = d / r;
    let c = m * r.powf(m - 2.0);
    let a = m - 2.0;
    let xx = 1.0 + a * e.x * e.x;
    let yy = 1.0 + a * e.y * e.y;
    let xy = a * e.x * e.y;
    Mat2::new(mul0(c, xx), mul0(c, xy), mul0(c, xy), mul0(c, yy))
}
