//! The resolved `[payload]`: a rigid plate, its mass properties, where it starts, and how each
//! robot holds it. Every default is filled in and every value checked (validate/payload.rs);
//! the physics plant reads only this.

use formation_core::Vec2;

/// Solver substeps per step when `[payload.solver]` gives none. From the convergence study of
/// formation-physics (`--example convergence`, multibody grips, chapter 7 case 1 at the
/// planner's dt = 1 ms): the joint-force error is 0.62 N with 1 substep, 0.125 N with 4 (1 % of
/// the 11.5 N the grips carry) and 0.013 N with 16, at about 2 and 9 times the cost of 1.
pub const DEFAULT_SUBSTEPS: u32 = 4;
/// Solver iterations per substep when `[payload.solver]` gives none: 4 changed no digit of the
/// study's errors (the multibody grips are solved directly, not iterated).
pub const DEFAULT_ITERATIONS: u32 = 1;
/// Most substeps or iterations accepted (a typo such as 10⁶ would stall a run).
pub const MAX_SOLVER_COUNT: u32 = 1000;

/// How a robot holds the payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Joint {
    /// A revolute joint: the grip point follows the robot, the payload turns freely about it.
    Pin,
    /// A fixed joint: the robot's body turns with the payload.
    Weld,
}

impl Joint {
    /// The name in the scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Joint::Pin => "pin",
            Joint::Weld => "weld",
        }
    }
}

/// A compliant grip: a spring and damper between the robot and its grip point instead of a
/// rigid joint (the translation only; a weld still locks the rotation rigidly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grip {
    /// Stiffness, N/m (> 0).
    pub stiffness: f64,
    /// Damping, N s/m (≥ 0).
    pub damping: f64,
}

/// One robot's attachment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// The robot's index.
    pub robot: usize,
    /// The grip point in the payload's frame, m.
    pub point: Vec2,
    /// Pin or weld.
    pub joint: Joint,
    /// `Some` for a compliant grip.
    pub grip: Option<Grip>,
}

/// The physics solver's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolverSettings {
    /// Substeps per step (≥ 1; default [`DEFAULT_SUBSTEPS`]).
    pub substeps: u32,
    /// Iterations per substep (≥ 1; default [`DEFAULT_ITERATIONS`]).
    pub iterations: u32,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self { substeps: DEFAULT_SUBSTEPS, iterations: DEFAULT_ITERATIONS }
    }
}

/// A validated payload.
#[derive(Debug, Clone, PartialEq)]
pub struct Payload {
    /// The outline in the payload's frame, counter-clockwise, convex, m.
    pub outline: Vec<Vec2>,
    /// The payload frame's origin in the world at t = 0, m.
    pub position: Vec2,
    /// The payload frame's angle at t = 0, rad.
    pub heading: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Moment of inertia about the centre of mass, kg m².
    pub inertia: f64,
    /// The centre of mass in the payload's frame: the outline's centroid (a uniform plate), m.
    pub center_of_mass: Vec2,
    /// One attachment per robot, in robot order.
    pub attachments: Vec<Attachment>,
    /// Substeps and iterations.
    pub solver: SolverSettings,
}

impl Payload {
    /// A point of the payload's frame in the world, with the frame at `position`, turned by
    /// `heading`.
    pub fn to_world(position: Vec2, heading: f64, local: Vec2) -> Vec2 {
        let (s, c) = heading.sin_cos();
        position + Vec2::new(c * local.x - s * local.y, s * local.x + c * local.y)
    }

    /// A world point in the payload's frame at `position`, turned by `heading`.
    pub fn to_local(position: Vec2, heading: f64, world: Vec2) -> Vec2 {
        let (s, c) = heading.sin_cos();
        let d = world - position;
        Vec2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Where robot `k`'s grip point is in the world at t = 0.
    pub fn grip_at_start(&self, k: usize) -> Option<Vec2> {
        let a = self.attachments.iter().find(|a| a.robot == k)?;
        Some(Self::to_world(self.position, self.heading, a.point))
    }

    /// The outline's area, m².
    pub fn area(&self) -> f64 {
        crate::polygon::signed_area(&self.outline)
    }
}
