//! Constrained-dynamics methods behind one trait, each with its split (per-robot / coordinator)
//! form.
//!
//! State layout. Every method stores the state as one contiguous slice per robot, so that a
//! robot's process can own exactly its slice:
//! - free groups ([`Unconstrained`]): each robot's model state (`[x, y]`, `[x, y, ẋ, ẏ]` or
//!   `[x, y, φ]`);
//! - Methods I, II and III: `[x, y, ẋ, ẏ]` per point mass, `[x, y, ẋ, ẏ, φ]` per offset
//!   unicycle (`(x, y)` its offset point, moved as a point mass; see
//!   [`crate::robot::OffsetUnicycle`]). Method III stores the full velocity as well: the
//!   independent velocities `w` of the thesis are the velocities of the independent coordinates,
//!   whichever they are, so the choice can change during a run without remapping the state.
//!
//! Split form. One stage of a run is one exchange:
//! 1. every robot computes its [`Uplink`] from its own slice (it evaluates its own potential
//!    gradient) and publishes it;
//! 2. the coordinator (Methods I and III) turns all uplinks into one [`Downlink`] per robot;
//! 3. every robot computes the derivative of its own slice from its slice, the uplinks it
//!    received (Method II: its constraint neighbours' only) and its downlink.
//!
//! Both messages have a fixed size per robot whatever the team size. [`Composed`] runs the three
//! steps in one process and is what `formation run` integrates; the centralized
//! [`Method::rhs`] of each method is the thesis's matrix form and is tested against it.

mod composed;
mod error;
mod lagrange;
mod penalty;
mod projection;
mod unconstrained;

pub use composed::{Composed, SplitBox};
pub use error::MethodError;
pub use lagrange::{Lagrange, LagrangeParams};
pub use penalty::{Penalty, PenaltyParams};
pub use projection::choice::{self, Repick, Repicks};
pub use projection::{Independent, Projection, ProjectionParams, DEFAULT_REPICK_BELOW};
pub use unconstrained::Unconstrained;

use serde::{Deserialize, Serialize};

use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Which method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodKind {
    /// No formation: every robot follows the field on its own (5.14)–(5.16).
    Free,
    /// Method I: Lagrange-multiplier elimination with second-order Baumgarte.
    Lagrange,
    /// Method II: penalty springs and dampers.
    Penalty,
    /// Method III: constraint-manifold projection with first-order Baumgarte.
    Projection,
}

impl MethodKind {
    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Free => "free",
            MethodKind::Lagrange => "lagrange",
            MethodKind::Penalty => "penalty",
            MethodKind::Projection => "projection",
        }
    }
}

/// Initial condition of one robot.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotInit {
    /// Position.
    pub position: Vec2,
    /// Velocity (ignored by kinematic models).
    pub velocity: Vec2,
    /// Heading φ (unicycles only).
    pub heading: f64,
}

/// Where a robot is and how it moves at some instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotKinematics {
    /// Position.
    pub position: Vec2,
    /// Velocity `q̇`.
    pub velocity: Vec2,
    /// Heading (unicycles), else `None`.
    pub heading: Option<f64>,
}

/// A robot's message of one stage: `q` and two method-defined pairs.
///
/// - Method I: `a = v`, `b = f = u − k v` (the applied force);
/// - Method II: `a = v` (`b` unused);
/// - Method III: `a = v` (its stored velocity), `b = u`;
/// - free groups: `q` only.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct Uplink {
    /// Position.
    pub q: [f64; 2],
    /// First method-defined pair.
    pub a: [f64; 2],
    /// Second method-defined pair.
    pub b: [f64; 2],
}

/// The coordinator's answer to one robot for one stage.
///
/// - Method I: `a = Jᵢᵀ λ`, the constraint force on the robot (`b` unused);
/// - Method III: `a = q̇ᵢ` (the projected velocity, the position rate), `b = q̈ᵢ = (S ẇ + γ)ᵢ`
///   (the velocity rate);
/// - Method II and free groups: unused.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct Downlink {
    /// First pair.
    pub a: [f64; 2],
    /// Second pair.
    pub b: [f64; 2],
}

/// A method: the right-hand side of the group's ODE.
pub trait Method {
    /// Which method this is.
    fn kind(&self) -> MethodKind;
    /// Length of the state vector.
    fn state_len(&self) -> usize;
    /// Range of robot `robot`'s slice in the state vector.
    fn slice(&self, robot: usize) -> std::ops::Range<usize>;
    /// Writes the initial state from per-robot initial conditions.
    fn init_state(
        &mut self,
        p: &Problem,
        at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError>;
    /// The centralized right-hand side `ẋ = F(t, x)`.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError>;
    /// Positions, velocities (and headings) of all robots at state `x`.
    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError>;
    /// Reciprocal 1-norm condition number of the matrix factored in the last evaluation
    /// (`J M⁻¹ Jᵀ` for Method I, `J_d` for Method III); `None` if the method factors nothing.
    fn last_rcond(&self) -> Option<f64>;
    /// Method III: the choices of independent coordinates made so far (the initial one and
    /// every re-pick); `None` for the other methods.
    fn repicks(&self) -> Option<&Repicks> {
        None
    }
}

/// The split form of a method: what each robot computes and what the coordinator computes.
pub trait Split: Method {
    /// Whether a coordinator takes part in every stage.
    fn has_coordinator(&self) -> bool;
    /// Robot `robot`'s message, from its own slice `local`.
    fn uplink(&self, p: &Problem, robot: usize, at: Instant, local: &[f64]) -> Result<Uplink, MethodError>;
    /// The coordinator: one downlink per robot from all uplinks. A no-op without coordinator.
    fn coordinate(
        &mut self,
        p: &Problem,
        at: Instant,
        up: &[Uplink],
        down: &mut [Downlink],
    ) -> Result<(), MethodError>;
    /// Derivative of robot `robot`'s slice. `up` is indexed by robot; only the entries a robot
    /// receives are read (Method II: its constraint neighbours').
    #[allow(clippy::too_many_arguments)]
    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        at: Instant,
        local: &[f64],
        up: &[Uplink],
        down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError>;
}

/// Where each robot's slice lies in the state of a formation method (I, II, III): `[x, y, ẋ, ẏ]`
/// for a point mass, `[x, y, ẋ, ẏ, φ]` for an offset unicycle, whose `(x, y)` is its offset
/// point — the point the constraints hold and the method moves like a point mass.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    offsets: Vec<usize>,
}

impl Layout {
    /// The layout of `p`'s robots, or why `method` cannot move them.
    pub fn new(p: &Problem, method: &'static str) -> Result<Self, MethodError> {
        let mut offsets = Vec::with_capacity(p.n() + 1);
        let mut o = 0;
        for (k, r) in p.robots.iter().enumerate() {
            if !r.model.is_dynamic() {
                return Err(MethodError::Unsupported {
                    method,
                    reason: format!(
                        "robot {k} ({}) uses {:?}; the constrained methods need point_dynamic or \
                         offset_unicycle robots",
                        r.name, r.model
                    ),
                });
            }
            offsets.push(o);
            o += r.model.state_len();
        }
        offsets.push(o);
        Ok(Self { offsets })
    }

    /// Length of the state.
    pub fn len(&self) -> usize {
        *self.offsets.last().unwrap_or(&0)
    }

    /// Robot `r`'s slice.
    #[inline]
    pub fn slice(&self, r: usize) -> std::ops::Range<usize> {
        self.offsets[r]..self.offsets[r + 1]
    }

    /// Robot `r`'s position and velocity.
    #[inline]
    pub fn pos_vel(&self, x: &[f64], r: usize) -> (Vec2, Vec2) {
        let o = self.offsets[r];
        (Vec2::new(x[o], x[o + 1]), Vec2::new(x[o + 2], x[o + 3]))
    }

    /// Writes the initial conditions: position, velocity (and heading).
    pub fn write_init(&self, init: &[RobotInit], x: &mut [f64]) {
        for (r, i) in init.iter().enumerate() {
            let s = &mut x[self.slice(r)];
            s[..4].copy_from_slice(&[i.position.x, i.position.y, i.velocity.x, i.velocity.y]);
            if let Some(phi) = s.get_mut(4) {
                *phi = i.heading;
            }
        }
    }

    /// Every robot's position, stored velocity and heading.
    pub fn kinematics(&self, p: &Problem, x: &[f64], out: &mut [RobotKinematics]) {
        for (r, o) in out.iter_mut().enumerate().take(self.offsets.len() - 1) {
            let (q, v) = self.pos_vel(x, r);
            let heading = p.robots[r].model.heading(&x[self.slice(r)]);
            *o = RobotKinematics { position: q, velocity: v, heading };
        }
    }
}

#[inline]
pub(crate) fn v2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

#[inline]
pub(crate) fn arr(v: Vec2) -> [f64; 2] {
    [v.x, v.y]
}

/// Fails with `NonFinite` if `v` is not finite.
#[inline]
pub(crate) fn finite(v: Vec2, what: &'static str, robot: usize) -> Result<Vec2, MethodError> {
    if v.x.is_finite() && v.y.is_finite() {
        Ok(v)
    } else {
        Err(MethodError::NonFinite { what, robot: Some(robot) })
    }
}
