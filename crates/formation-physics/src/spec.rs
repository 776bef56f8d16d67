//! What a world is made of, in plain types: robots, the payload, obstacles, solver settings;
//! and [`WorldSpec::from_scenario`], which reads them off a validated scenario.

use formation_core::field::{Shape, Term};
use formation_core::motion::Motion;
use formation_core::robot::RobotModel;
use formation_core::Vec2;
use formation_scenario::payload::{Payload, SolverSettings};
use formation_scenario::Scenario;

use crate::PhysicsError;

/// Radius of a robot's ball collider when the spec gives none, m: small against the formations'
/// sides (1–2 m) and the obstacles, so contacts are those of the planner's point robots.
pub const DEFAULT_ROBOT_RADIUS: f64 = 0.05;

/// Segments of the polyline that stands for a navigation function's workspace circle: the
/// chords lie inside the circle by at most r (1 − cos(π/N)), 1.8 mm for r = 6 m.
pub const BOUNDARY_SEGMENTS: usize = 128;

/// A point-mass robot's body.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Its name (contacts name it).
    pub name: String,
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Viscous damping k, N s/m (≥ 0), applied as the force −k v each step.
    pub damping: f64,
    /// Radius of its ball collider, m (> 0).
    pub radius: f64,
    /// Position at the start, m.
    pub position: Vec2,
    /// Velocity at the start, m/s.
    pub velocity: Vec2,
}

/// An obstacle's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObstacleShape {
    /// A disc of this radius about the motion's point.
    Disc {
        /// Radius, m.
        radius: f64,
    },
    /// An axis-aligned rectangle about the motion's point.
    Rect {
        /// Half width and half height, m.
        half_extents: Vec2,
    },
    /// The boundary of a disc whose inside is free (a navigation function's workspace), as a
    /// closed polyline of [`BOUNDARY_SEGMENTS`] chords.
    Boundary {
        /// Radius, m.
        radius: f64,
    },
}

/// An obstacle: a static collider, or a kinematic one following its motion.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleSpec {
    /// Its name in contact reports, e.g. `field.terms[0].obstacles[1]`.
    pub name: String,
    /// The shape.
    pub shape: ObstacleShape,
    /// Where its centre is when.
    pub motion: Motion,
}

/// How the grips are jointed.
///
/// The default is the multibody, by measurement (`--example convergence`, chapter 7 cases 1
/// and 2): with a payload light against the robots (1 g against 1 kg, the check against
/// Method I), rapier's impulse joints are solved iteratively and diverge at dt ≤ 2 ms with 4
/// substeps (forces of 10⁵ N, metres of drift); more iterations or substeps make it worse. A
/// multibody is solved in reduced coordinates: no drift at all (the grips are its
/// coordinates), stable at every step tried, and converging to Method I at about O(dt) (with
/// rapier's default damping of a multibody's angular degrees of freedom zeroed, see
/// world/build.rs). Impulse joints are kept for heavier payloads (a 100 g plate holds within
/// 2 × 10⁻⁵ m), they carry compliant
/// grips equally; and for large teams, whose multibody is a dense system of 3 + n degrees of
/// freedom (`--example bench`: 100 robots, 25 ms a step against 0.22 ms with impulse joints).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointModel {
    /// Impulse joints between the payload and each robot.
    Impulse,
    /// One multibody: the payload its free root, each robot a link (reduced coordinates).
    Multibody,
}

/// Whether contacts push.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactResponse {
    /// Contacts are detected, reported and resolved (bodies do not interpenetrate).
    Solid,
    /// Contacts are detected and reported, but exert no force (for comparing with a planner
    /// that has no contacts).
    DetectOnly,
}

/// The solver's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSpec {
    /// Substeps and iterations.
    pub counts: SolverSettings,
    /// Impulse or multibody joints (default multibody, see [`JointModel`]).
    pub joints: JointModel,
    /// Solid contacts (default) or detection only.
    pub contacts: ContactResponse,
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            counts: SolverSettings::default(),
            joints: JointModel::Multibody,
            contacts: ContactResponse::Solid,
        }
    }
}

/// Everything a world is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSpec {
    /// Start time, s.
    pub t0: f64,
    /// Step, s (> 0): forces are held over a step.
    pub dt: f64,
    /// The robots, in index order.
    pub robots: Vec<RobotSpec>,
    /// The payload, if any.
    pub payload: Option<Payload>,
    /// The obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// Solver settings.
    pub solver: SolverSpec,
}

impl WorldSpec {
    /// The world of a scenario: its point-mass robots at their starts, its payload (with the
    /// solver counts of `[payload.solver]`), every obstacle of its field (FIRAS and Ge–Cui
    /// shapes; a navigation function's workspace boundary and discs), `dt` of `[time]`.
    ///
    /// # Errors
    /// [`PhysicsError::Scenario`] if a robot is not a point mass.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, PhysicsError> {
        let mut robots = Vec::with_capacity(sc.problem.n());
        for (k, r) in sc.problem.robots.iter().enumerate() {
            if r.model != RobotModel::PointDynamic {
                return Err(PhysicsError::Scenario(format!(
                    "robot {} is {:?}: only point masses (point_dynamic) have a physical body here",
                    r.name, r.model
                )));
            }
            let init = sc.init.get(k).copied().unwrap_or_default();
            robots.push(RobotSpec {
                name: sc.names.get(k).cloned().unwrap_or_else(|| r.name.clone()),
                mass: r.mass,
                damping: r.damping,
                radius: DEFAULT_ROBOT_RADIUS,
                position: init.position,
                velocity: init.velocity,
            });
        }
        let mut solver = SolverSpec::default();
        if let Some(p) = &sc.payload {
            solver.counts = p.solver;
        }
        Ok(Self {
            t0: sc.sim.t0,
            dt: sc.sim.dt,
            robots,
            payload: sc.payload.clone(),
            obstacles: obstacles(&sc.problem.field.terms),
            solver,
        })
    }
}

/// Every obstacle of a field's terms.
pub fn obstacles(terms: &[Term]) -> Vec<ObstacleSpec> {
    let mut out = Vec::new();
    let shaped = |name: String, shape: &Shape, motion: &Motion| {
        let s = match *shape {
            Shape::Disc { radius, .. } => ObstacleShape::Disc { radius },
            Shape::Rect { half_extents, .. } => ObstacleShape::Rect { half_extents },
        };
        ObstacleSpec { name, shape: s, motion: motion.clone() }
    };
    for (k, t) in terms.iter().enumerate() {
        match t {
            Term::Firas(f) => out.push(shaped(format!("field.terms[{k}]"), f.shape(), f.motion())),
            Term::GeCui(g) => out.push(shaped(format!("field.terms[{k}]"), g.shape(), g.motion())),
            Term::Navigation(n) => {
                out.push(ObstacleSpec {
                    name: format!("field.terms[{k}].workspace"),
                    shape: ObstacleShape::Boundary { radius: n.workspace_radius() },
                    motion: Motion::Fixed(n.workspace_center()),
                });
                for (j, (&(_, radius), motion)) in n.obstacles().iter().zip(n.obstacle_motions()).enumerate()
                {
                    out.push(ObstacleSpec {
                        name: format!("field.terms[{k}].obstacles[{j}]"),
                        shape: ObstacleShape::Disc { radius },
                        motion: motion.clone(),
                    });
                }
            }
            Term::Attraction(_) | Term::Composite(_) | Term::Velocity(_) => {}
        }
    }
    out
}
