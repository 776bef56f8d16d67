//! The check against the planner: a scenario with a `[payload]` run in the physics world,
//! each robot driven by its drive alone (or by Method I's full force), against Method I's
//! single-process trajectory and constraint forces.
//!
//! With a payload of negligible mass pinned where the robots start, the grips hold the robots'
//! relative positions exactly as Method I's distance constraints do, so the robots' paths must
//! converge to Method I's as the payload's mass, the step and the solver's substeps shrink, and
//! the force the payload exerts on robot i to Method I's constraint force −Jᵢᵀλ (Method I moves
//! robot i by M q̈ᵢ = fᵢ − Jᵢᵀλ, and `Split::coordinate` returns Jᵢᵀλ).

use formation_core::method::{Downlink, MethodKind, Split, Uplink};
use formation_core::sim::Simulation;
use formation_core::time::Instant;
use formation_core::Vec2;
use formation_scenario::{Form, Scenario};

use crate::analysis::GraspStats;
use crate::spec::{ContactResponse, JointModel, WorldSpec};
use crate::{PhysicsError, World};

/// Why a comparison could not run.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The scenario has no payload, or Method I cannot run it.
    #[error("{0}")]
    Scenario(String),
    /// The physics world failed.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// Method I's run failed.
    #[error("Method I: {0}")]
    Planner(String),
}

/// What each robot's body is pushed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Push {
    /// The drive u(q, v, t) alone: the payload must supply the formation's forces.
    Drive,
    /// Method I's full force u − Jᵢᵀλ (evaluated at the physics state): the payload has
    /// nothing left to carry.
    Planned,
}

/// Method I's trajectory and constraint forces on a step grid.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Step, s.
    pub dt: f64,
    /// Positions per sample, per robot.
    pub q: Vec<Vec<Vec2>>,
    /// Jᵢᵀλ per sample, per robot (the force on robot i is its opposite).
    pub g: Vec<Vec<Vec2>>,
}

/// The start-up window excluded from [`Comparison::joint_force`], s.
pub const SETTLE: f64 = 0.05;

/// Method I's constraint forces Jᵢᵀλ at one state of the split form's layout.
struct Coordinator {
    split: Box<dyn Split>,
    up: Vec<Uplink>,
    down: Vec<Downlink>,
}

impl Coordinator {
    fn new(sc: &Scenario) -> Result<Self, CompareError> {
        let split =
            sc.build_split(MethodKind::Lagrange).map_err(|e| CompareError::Scenario(e.to_string()))?;
        let n = sc.problem.n();
        Ok(Self { split, up: vec![Uplink::default(); n], down: vec![Downlink::default(); n] })
    }

    /// Jᵢᵀλ at positions `q`, velocities `v`, time `t` into `g`.
    fn forces(
        &mut self,
        sc: &Scenario,
        t: f64,
        q: &[Vec2],
        v: &[Vec2],
        g: &mut [Vec2],
    ) -> Result<(), CompareError> {
        let at = Instant::at(t);
        for (r, up) in self.up.iter_mut().enumerate() {
            let local = [q[r].x, q[r].y, v[r].x, v[r].y];
            *up = self
                .split
                .uplink(&sc.problem, r, at, &local)
                .map_err(|e| CompareError::Planner(e.to_string()))?;
        }
        self.split
            .coordinate(&sc.problem, at, &self.up, &mut self.down)
            .map_err(|e| CompareError::Planner(e.to_string()))?;
        for (gr, d) in g.iter_mut().zip(&self.down) {
            *gr = Vec2::new(d.a[0], d.a[1]);
        }
        Ok(())
    }
}

/// Runs Method I (split form, composed in one process, the scenario's integrator) at step `dt`
/// over the scenario's span and records every step's positions and Jᵀλ.
///
/// # Errors
/// [`CompareError::Scenario`] if Method I cannot run the scenario, [`CompareError::Planner`]
/// if its run fails.
pub fn reference(sc: &Scenario, dt: f64) -> Result<Reference, CompareError> {
    let method = sc
        .build_method(MethodKind::Lagrange, Form::Split)
        .map_err(|e| CompareError::Scenario(e.to_string()))?;
    let mut cfg = sc.sim;
    cfg.dt = dt;
    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, cfg)
        .map_err(|e| CompareError::Planner(e.to_string()))?;
    let mut coord = Coordinator::new(sc)?;
    let n = sc.problem.n();
    let (mut q, mut gs) = (Vec::new(), Vec::new());
    let mut failed = None;
    let mut g = vec![Vec2::zeros(); n];
    let outcome = sim.run(|rec| {
        let qs: Vec<Vec2> = rec.robots.iter().map(|k| k.position).collect();
        let vs: Vec<Vec2> = rec.robots.iter().map(|k| k.velocity).collect();
        if failed.is_none() {
            if let Err(e) = coord.forces(sc, rec.sample.t, &qs, &vs, &mut g) {
                failed = Some(e);
            }
        }
        q.push(qs);
        gs.push(g.clone());
    });
    if let Some(e) = failed {
        return Err(e);
    }
    if let Some(e) = outcome.error {
        return Err(CompareError::Planner(e.to_string()));
    }
    Ok(Reference { dt, q, g: gs })
}

/// One physics run's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Step, s (a whole multiple of the reference's).
    pub dt: f64,
    /// Solver substeps per step.
    pub substeps: u32,
    /// Solver iterations per substep.
    pub iterations: u32,
    /// The payload's mass, kg (its inertia: a uniform plate of that mass over the outline).
    pub payload_mass: f64,
    /// Impulse or multibody joints.
    pub joints: JointModel,
    /// Drive or planned force.
    pub push: Push,
}

/// How a physics run compares with Method I.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Steps taken.
    pub steps: u64,
    /// max over steps and robots of ‖q − q_I‖, m.
    pub position: f64,
    /// max over steps after [`SETTLE`] and robots of ‖joint force − (−Jᵀλ)‖, N, with Jᵀλ
    /// averaged over the step.
    pub joint_force: f64,
    /// The same max over the first [`SETTLE`] s, N: the grips' start-up (rapier's soft joints
    /// build their force up over the first steps, a multibody skips its first substep).
    pub joint_force_start: f64,
    /// max over steps and robots of ‖−Jᵀλ‖, N: the scale of the forces compared.
    pub force_scale: f64,
    /// max over steps and robots of the distance between a robot and its grip point, m.
    pub drift: f64,
    /// Internal force, peak joint force and load shares over the run.
    pub grasp: GraspStats,
    /// Contacts reported over the run (steps × pairs).
    pub contacts: usize,
}

/// The world of `sc` with the payload's mass replaced, for `settings`.
pub fn world_spec(sc: &Scenario, settings: &Settings) -> Result<WorldSpec, CompareError> {
    let mut spec = WorldSpec::from_scenario(sc)?;
    let Some(p) = spec.payload.as_mut() else {
        return Err(CompareError::Scenario(format!("{} has no [payload]", sc.path.display())));
    };
    p.inertia *= settings.payload_mass / p.mass;
    p.mass = settings.payload_mass;
    spec.dt = settings.dt;
    spec.solver.counts.substeps = settings.substeps;
    spec.solver.counts.iterations = settings.iterations;
    spec.solver.joints = settings.joints;
    // The planner has no contacts: they are reported, never pushed.
    spec.solver.contacts = ContactResponse::DetectOnly;
    Ok(spec)
}

/// Runs `sc`'s payload world under `settings` over the span of `reference` and compares.
///
/// # Errors
/// [`CompareError::Scenario`] if the steps do not fall on the reference's grid or there is no
/// payload; physics and planner failures.
pub fn compare(
    sc: &Scenario,
    reference: &Reference,
    settings: &Settings,
) -> Result<Comparison, CompareError> {
    compare_world(sc, reference, settings, &world_spec(sc, settings)?)
}

/// [`compare`] on a world of the caller's (`settings` gives the step and the push): e.g. one
/// whose robots lack their damping, to see the check fail.
///
/// # Errors
/// As [`compare`].
pub fn compare_world(
    sc: &Scenario,
    reference: &Reference,
    settings: &Settings,
    spec: &WorldSpec,
) -> Result<Comparison, CompareError> {
    let ratio = spec.dt / reference.dt;
    let every = ratio.round() as usize;
    if every == 0 || (ratio - every as f64).abs() > 1e-9 {
        return Err(CompareError::Scenario(format!(
            "dt = {} is not a whole multiple of the reference's {}",
            spec.dt, reference.dt
        )));
    }
    let mut world = World::new(spec)?;
    let mut coord = Coordinator::new(sc)?;
    let n = sc.problem.n();
    let (mut forces, mut g) = (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let (mut q, mut v) = (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
    let mut out = Comparison {
        steps: 0,
        position: 0.0,
        joint_force: 0.0,
        joint_force_start: 0.0,
        force_scale: 0.0,
        drift: 0.0,
        grasp: GraspStats::default(),
        contacts: 0,
    };
    let mut k = 0;
    while (k + 1) * every < reference.q.len() {
        let t = world.time();
        for (r, s) in world.robots().iter().enumerate() {
            (q[r], v[r]) = (s.position, s.velocity);
            forces[r] = sc.problem.command(s.position, s.velocity, Instant::at(t));
        }
        if settings.push == Push::Planned {
            coord.forces(sc, t, &q, &v, &mut g)?;
            for (f, gr) in forces.iter_mut().zip(&g) {
                *f -= gr;
            }
        }
        let report = world.step(&forces)?;
        out.contacts += report.contacts;
        k += 1;
        let (q_ref, g0, g1) =
            (&reference.q[k * every], &reference.g[(k - 1) * every], &reference.g[k * every]);
        let grips = world.grip_points();
        for r in 0..n {
            let s = world.robots()[r];
            out.position = out.position.max((s.position - q_ref[r]).norm());
            let expected = match settings.push {
                Push::Drive => -(g0[r] + g1[r]) / 2.0,
                Push::Planned => Vec2::zeros(),
            };
            let e = (world.joint_forces()[r] - expected).norm();
            if world.time() > SETTLE + 1e-12 {
                out.joint_force = out.joint_force.max(e);
            } else {
                out.joint_force_start = out.joint_force_start.max(e);
            }
            out.force_scale = out.force_scale.max(((g0[r] + g1[r]) / 2.0).norm());
            if let Some(g) = grips.get(r) {
                out.drift = out.drift.max((s.position - g).norm());
            }
        }
        if let Some(p) = world.payload() {
            out.grasp.add(p.center_of_mass, &grips, world.joint_forces());
        }
    }
    out.steps = world.steps();
    Ok(out)
}
