//! # formation-core
//!
//! The numerical core of *formation*: artificial potential fields, robot models, formation
//! (distance) constraints, the three constrained-dynamics methods of the thesis (Lagrange
//! multipliers, penalty, constraint-manifold projection) with their split (per-robot /
//! coordinator) forms, and fixed-step explicit Runge–Kutta integrators.
//!
//! The crate does no I/O, spawns nothing and holds no global state. The caller owns the state
//! vector; methods and integrators only keep scratch space that is reused every step.

pub mod field;
pub mod formation;
pub mod grid;
pub mod integrate;
pub mod linalg;
pub mod method;
pub mod metrics;
pub mod motion;
pub mod problem;
pub mod robot;
pub mod sim;
pub mod time;

/// A point or vector in the plane.
pub type Vec2 = nalgebra::Vector2<f64>;
/// A 2 × 2 matrix (Hessians).
pub type Mat2 = nalgebra::Matrix2<f64>;

pub use time::Instant;
