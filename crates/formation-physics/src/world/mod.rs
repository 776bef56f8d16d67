//! The world: rapier's sets owned privately, stepped with one force per robot, read out as plain
//! states, joint forces and contacts.
//!
//! Each step of `dt`: every robot's body gets the caller's force plus its damping −k v (v at the
//! step's start) as an external force, held over the step; kinematic obstacles are moved to
//! where their motion puts them at the step's end; rapier solves the step in `substeps`
//! substeps of `iterations` solver iterations each.
//!
//! Damping is a force, not rapier's `linear_damping`: rapier scales each body's velocity by
//! 1/(1 + dt c) after the constraint solve, so the joints never carry the damping's share of the
//! load and the step ends with velocities the joints do not allow (a damped robot pulls on an
//! undamped plate only at the next step). The planner's model is f = u − k v in the constrained
//! dynamics, which is what the force does.
//!
//! Joints. Both of rapier's joint kinds are built here; which is the default, and why, is
//! measured and said at [`JointModel`]. Two behaviours of rapier 0.36's multibody, measured in
//! tests/world.rs: it takes no force in its very first substep (it builds its dynamics there),
//! and it applies each step's force one substep late (the plate's momentum balance is off by
//! ḟ times one substep); both vanish as dt → 0. Its cost grows with the team much faster than
//! the impulse joints' (`--example bench`: 25 ms a step for 100 robots against 0.2 ms).
//!
//! Joint forces, per robot, world frame: the force the payload exerted on the robot over the
//! last step, the impulse the grip delivered divided by dt, measured as the robot's momentum
//! balance m (v₁ − v₀) / dt − (f − k v₀). This is exact for the step's mean (symplectic Euler
//! per substep: v₁ = v₀ + dt (f − k v₀)/m + (grip impulses)/m) and the same for both joint
//! kinds. Rapier's own `ImpulseJoint::impulses` is not used: it holds the last substep's last
//! solver pass only, and in tests/world.rs's three-robot plate it was off from the momentum the
//! joint transferred by 26 % on one axis (0.361 N against 0.486 N with one substep); a
//! multibody's grips are coordinates and have no impulses at all. A robot that touches an
//! obstacle with solid contacts has the contact's force in its balance too
//! ([`World::contacts`] names it).

mod build;
mod read;

use formation_core::time::Instant;
use formation_core::Vec2;

use crate::engine::rapier::prelude::*;
use crate::engine::{from_rapier, to_rapier};
use crate::spec::{JointModel, ObstacleSpec, RobotSpec, WorldSpec};
use crate::PhysicsError;
pub use read::Contact;

/// A robot's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyState {
    /// Position, m.
    pub position: Vec2,
    /// Velocity, m/s.
    pub velocity: Vec2,
}

/// The payload's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PayloadState {
    /// Where the payload's frame origin is, m.
    pub position: Vec2,
    /// The frame's angle, rad (unwrapped by rapier's rotation: in (−π, π]).
    pub theta: f64,
    /// Where its centre of mass is, m.
    pub center_of_mass: Vec2,
    /// The centre of mass's velocity, m/s.
    pub velocity: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// The step's number (the first is 1).
    pub step: u64,
    /// The time at its end, s.
    pub time: f64,
    /// Contacts at its end.
    pub contacts: usize,
    /// The deepest penetration among them, m (0 without).
    pub max_depth: f64,
}

/// A payload in the world.
struct Carried {
    body: RigidBodyHandle,
    spec: formation_scenario::payload::Payload,
}

/// A rapier world of point-mass robots, a payload and obstacles. The caller owns nothing of
/// rapier: it gives forces and reads states.
pub struct World {
    sets: build::Sets,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    soft: SoftBodySet,
    params: IntegrationParameters,
    joint_model: JointModel,
    robot_specs: Vec<RobotSpec>,
    robots: Vec<RigidBodyHandle>,
    carried: Option<Carried>,
    obstacles: Vec<(RigidBodyHandle, ObstacleSpec)>,
    /// Body name by collider (robots, `payload`, obstacles).
    names: read::Names,
    t0: f64,
    dt: f64,
    steps: u64,
    states: Vec<BodyState>,
    applied: Vec<Vec2>,
    joint_forces: Vec<Vec2>,
    constraint_forces: Vec<Vec2>,
    contacts: Vec<Contact>,
}

impl World {
    /// Builds the world of `spec`.
    ///
    /// # Errors
    /// [`PhysicsError::Spec`] naming the first value out of range.
    pub fn new(spec: &WorldSpec) -> Result<Self, PhysicsError> {
        if !(spec.dt.is_finite() && spec.dt > 0.0 && spec.t0.is_finite()) {
            return Err(PhysicsError::Spec {
                field: "dt".into(),
                problem: "must be a positive finite step".into(),
            });
        }
        let c = spec.solver.counts;
        if c.substeps == 0 || c.iterations == 0 {
            return Err(PhysicsError::Spec {
                field: "solver".into(),
                problem: "substeps and iterations must be ≥ 1".into(),
            });
        }
        let mut sets = build::Sets::new();
        let mut names = read::Names::default();
        let mut robots = Vec::with_capacity(spec.robots.len());
        for (k, r) in spec.robots.iter().enumerate() {
            let h = build::robot(&mut sets, k, r)?;
            names.add_body(&sets, h, &r.name);
            robots.push(h);
        }
        let carried = match &spec.payload {
            Some(p) => {
                if p.attachments.len() != robots.len() {
                    return Err(PhysicsError::Spec {
                        field: "payload.attachments".into(),
                        problem: format!("{} attachments for {} robots", p.attachments.len(), robots.len()),
                    });
                }
                let body = build::payload(&mut sets, p)?;
                names.add_body(&sets, body, "payload");
                build::grips(&mut sets, spec.solver.joints, body, &robots, p)?;
                Some(Carried { body, spec: p.clone() })
            }
            None => None,
        };
        let mut obstacles = Vec::with_capacity(spec.obstacles.len());
        for (k, o) in spec.obstacles.iter().enumerate() {
            let h = build::obstacle(&mut sets, k, o, spec.solver.contacts)?;
            names.add_body(&sets, h, &o.name);
            obstacles.push((h, o.clone()));
        }
        let n = robots.len();
        let mut world = Self {
            sets,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            soft: SoftBodySet::new(),
            params: build::parameters(spec.dt, c.substeps, c.iterations),
            joint_model: spec.solver.joints,
            robot_specs: spec.robots.clone(),
            robots,
            carried,
            obstacles,
            names,
            t0: spec.t0,
            dt: spec.dt,
            steps: 0,
            states: vec![BodyState::default(); n],
            applied: vec![Vec2::zeros(); n],
            joint_forces: vec![Vec2::zeros(); n],
            constraint_forces: vec![Vec2::zeros(); n],
            contacts: Vec::new(),
        };
        world.read_states().map_err(|_| PhysicsError::Spec {
            field: "robots".into(),
            problem: "a start state is not finite".into(),
        })?;
        Ok(world)
    }

    /// Advances by `dt`: robot k's body gets `forces[k]` plus its damping −k v as an external
    /// force held over the step (the drive u, or whatever the caller's controller commands).
    ///
    /// # Errors
    /// [`PhysicsError::ForceCount`], [`PhysicsError::NonFiniteForce`], or
    /// [`PhysicsError::NonFinite`] naming the step, its start time and the first body whose
    /// state is NaN or infinite afterwards. The world is not to be stepped after an error.
    pub fn step(&mut self, forces: &[Vec2]) -> Result<StepReport, PhysicsError> {
        let step = self.steps + 1;
        let t = self.time();
        if forces.len() != self.robots.len() {
            return Err(PhysicsError::ForceCount { step, expected: self.robots.len(), got: forces.len() });
        }
        for (k, f) in forces.iter().enumerate() {
            if !(f.x.is_finite() && f.y.is_finite()) {
                return Err(PhysicsError::NonFiniteForce {
                    step,
                    time: t,
                    body: self.robot_specs[k].name.clone(),
                });
            }
            let applied = f - self.states[k].velocity * self.robot_specs[k].damping;
            self.applied[k] = applied;
            let rb = &mut self.sets.bodies[self.robots[k]];
            rb.reset_forces(false);
            rb.add_force(to_rapier(applied), true);
        }
        let t_next = self.t0 + step as f64 * self.dt;
        for (h, o) in &self.obstacles {
            if !o.motion.is_fixed() {
                let p = o.motion.position(Instant { t: t_next, step_start: t });
                self.sets.bodies[*h].set_next_kinematic_translation(to_rapier(p));
            }
        }
        let before: Vec<Vec2> = self.states.iter().map(|s| s.velocity).collect();
        self.pipeline.step(
            Vector::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.sets.bodies,
            &mut self.sets.colliders,
            &mut self.sets.impulse_joints,
            &mut self.sets.multibody_joints,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
        self.steps = step;
        if let Err(body) = self.read_states() {
            return Err(PhysicsError::NonFinite { step, time: t, body });
        }
        if let Some(body) = self.quarantined() {
            return Err(PhysicsError::NonFinite { step, time: t, body });
        }
        let dt = self.dt;
        for (k, c) in self.constraint_forces.iter_mut().enumerate() {
            *c = (self.states[k].velocity - before[k]) * (self.robot_specs[k].mass / dt) - self.applied[k];
        }
        if self.carried.is_some() {
            self.joint_forces.copy_from_slice(&self.constraint_forces);
        }
        self.read_contacts();
        let max_depth = self.contacts.iter().map(|c| c.depth).fold(0.0, f64::max);
        Ok(StepReport { step, time: self.time(), contacts: self.contacts.len(), max_depth })
    }

    /// The robots' states, in index order.
    pub fn robots(&self) -> &[BodyState] {
        &self.states
    }

    /// The payload's state (None without a payload).
    pub fn payload(&self) -> Option<PayloadState> {
        let c = self.carried.as_ref()?;
        let rb = &self.sets.bodies[c.body];
        Some(PayloadState {
            position: from_rapier(rb.translation()),
            theta: f64::from(rb.rotation().angle()),
            center_of_mass: from_rapier(rb.center_of_mass()),
            velocity: from_rapier(rb.linvel()),
            omega: f64::from(rb.angvel()),
        })
    }

    /// Where each robot's grip point is on the payload now, world frame, in robot order (empty
    /// without a payload): the points of the grasp map.
    pub fn grip_points(&self) -> Vec<Vec2> {
        let Some(c) = &self.carried else { return Vec::new() };
        let Some(p) = self.payload() else { return Vec::new() };
        let mut out = vec![Vec2::zeros(); self.robots.len()];
        for a in &c.spec.attachments {
            if let Some(slot) = out.get_mut(a.robot) {
                *slot = formation_scenario::payload::Payload::to_world(p.position, p.theta, a.point);
            }
        }
        out
    }

    /// The force the payload exerted on each robot over the last step, N, world frame (zero
    /// before the first step and without a payload). The force on the payload is its opposite.
    pub fn joint_forces(&self) -> &[Vec2] {
        &self.joint_forces
    }

    /// Each robot's momentum balance over the last step, m (v₁ − v₀) / dt − (f − k v₀), N: every
    /// force on it that the caller did not apply (the grip's, and any contact's).
    pub fn constraint_forces(&self) -> &[Vec2] {
        &self.constraint_forces
    }

    /// The force each robot's body was given over the last step (the caller's plus its
    /// damping), N.
    pub fn applied_forces(&self) -> &[Vec2] {
        &self.applied
    }

    /// The contacts at the end of the last step.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// The time, s.
    pub fn time(&self) -> f64 {
        self.t0 + self.steps as f64 * self.dt
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The robots' names, in index order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.robot_specs.iter().map(|r| r.name.as_str())
    }

    /// Impulse or multibody joints.
    pub fn joint_model(&self) -> JointModel {
        self.joint_model
    }
}
