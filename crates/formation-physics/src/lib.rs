//! # formation-physics
//!
//! The physical payload: a rapier2d world ([`World`]) of point-mass robots (dynamic balls)
//! holding a rigid convex plate by pins (revolute joints) or welds (fixed joints), rigid or
//! compliant, among the scenario's obstacles as static or kinematic colliders. The caller
//! gives one force per robot per step and reads plain states, joint forces and contacts;
//! nothing of rapier appears in the API. [`WorldSpec::from_scenario`] builds the spec from a
//! validated scenario with a `[payload]` table. [`analysis`] holds the grasp map and the
//! internal-force decomposition.
//!
//! No I/O, no global state. The engine is rapier2d-f64 with `enhanced-determinism`: the same
//! forces give the same bits (tests/determinism.rs).

// Conversions between rapier's scalar and f64 are identities in the (default) f64 build and
// needed in the f32 one (feature `f32`).
#![allow(clippy::unnecessary_cast, clippy::useless_conversion)]

pub mod analysis;
pub mod compare;
mod engine;
mod error;
pub mod spec;
mod world;

pub use engine::PRECISION;
pub use error::PhysicsError;
pub use spec::{ContactResponse, JointModel, ObstacleShape, ObstacleSpec, RobotSpec, SolverSpec, WorldSpec};
pub use world::{BodyState, Contact, PayloadState, StepReport, World};
