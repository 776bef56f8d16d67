//! Artificial potential fields with analytic gradients and Hessians (thesis chapters 3 and 4).
//!
//! | type | equation |
//! |---|---|
//! | [`PowerAttraction`] | (3.2) ½ ξ ‖q − q_tar‖^m |
//! | [`CompositeAttraction`] | (3.4) quadratic within s, linear beyond |
//! | [`Firas`] | (3.6) ½ η (1/ρ − 1/ρ₀)² |
//! | [`GeCui`] | (3.14) ½ η (1/ρ − 1/ρ₀)² ρ_RT^n |
//! | [`NavigationFunction`] | (4.17) γ / (γ^κ + β)^(1/κ) |
//! | [`VelocityAttraction`] | (3.5) α_p ‖q_t − q‖^m + α_v ‖v_t − v‖^n |
//! | [`critical_points`] | ∇φ = 0 of (4.17) by Newton, classified; [`kappa_scan`] over κ |
//! | [`Field`] | (3.1) the sum of [`Term`]s |
//! | [`Drive`] | the command u: (7.20) raw gradient, unit descent direction, App. A.2 search |
//!
//! Every term is built by a validating constructor returning [`FieldError`]; deserialization
//! goes through the same constructors. Evaluation never allocates and never panics. Inside an
//! obstacle of (3.6)/(3.14) the value is `+∞` and the derivatives are NaN; outside the free space
//! of (4.17) φ = 1 with zero derivatives. Collisions are detected with [`Field::clearance`].
//!
//! Targets and obstacles may move ([`crate::motion::Motion`]): the `*_at` methods of the terms
//! and of [`Field`] evaluate the field at an instant, and (3.5) also at the robot's velocity. The
//! [`Potential`] implementations are the field at t = 0 (the analysis of `formation field`).

mod attraction;
mod composite;
mod critical;
mod drive;
mod error;
mod firas;
mod ge_cui;
mod navigation;
mod radial;
mod shape;
mod term;
mod total;
mod velocity;

pub use attraction::PowerAttraction;
pub use composite::CompositeAttraction;
pub use critical::{
    critical_points, euler_characteristic, index_sum, kappa_scan, refine, CriticalKind, CriticalOptions,
    CriticalPoint, KappaScan, KappaStep,
};
pub use drive::{Drive, MIN_SEARCH_ANGLES};
pub use error::FieldError;
pub use firas::Firas;
pub use ge_cui::GeCui;
pub use navigation::NavigationFunction;
pub use shape::Shape;
pub use term::Term;
pub use total::Field;
pub use velocity::VelocityAttraction;

use crate::time::Instant;
use crate::{Mat2, Vec2};

/// t = 0, the instant the static [`Potential`] implementations of moving terms evaluate.
pub(crate) const T0: Instant = Instant { t: 0.0, step_start: 0.0 };

/// A scalar potential U(q) on the plane with its gradient ∇U and Hessian ∇²U, the building
/// block of the total potential (3.1). Implementations never allocate and never panic.
pub trait Potential {
    /// U(q).
    fn value(&self, q: Vec2) -> f64;
    /// ∇U(q).
    fn gradient(&self, q: Vec2) -> Vec2;
    /// ∇²U(q) (symmetric).
    fn hessian(&self, q: Vec2) -> Mat2;
}

impl<P: Potential + ?Sized> Potential for &P {
    /// U(q) of the referenced potential.
    fn value(&self, q: Vec2) -> f64 {
        (**self).value(q)
    }
    /// ∇U(q) of the referenced potential.
    fn gradient(&self, q: Vec2) -> Vec2 {
        (**self).gradient(q)
    }
    /// ∇²U(q) of the referenced potential.
    fn hessian(&self, q: Vec2) -> Mat2 {
        (**self).hessian(q)
    }
}
