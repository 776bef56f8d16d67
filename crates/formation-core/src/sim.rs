//! The fixed-step driver: integrates a method over a time span, measures every step and stops
//! at the first numerical failure with an error that names the step, the time and the robot.
//!
//! No I/O: the caller observes each step through a callback and decides what to record.

use serde::{Deserialize, Serialize};

use crate::grid::TimeGrid;
use crate::integrate::{Integrator, Stepper};
use crate::method::{Method, MethodError, RobotInit, RobotKinematics};
use crate::metrics::{Metrics, MetricsAccumulator, Sample};
use crate::problem::Problem;
use crate::robot::RobotModel;
use crate::time::Instant;
use crate::Vec2;

/// Time span and integrator of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Start time.
    pub t0: f64,
    /// Step size (> 0).
    pub dt: f64,
    /// End time (> t0).
    pub t_final: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// A state component larger than this in magnitude counts as divergence.
    pub divergence_limit: f64,
    /// Centroid distance to the target that counts as reached.
    pub target_tolerance: f64,
}

impl SimConfig {
    /// The step grid of this span for a formation with the given kinks.
    pub fn grid(&self, kinks: &[f64]) -> TimeGrid {
        TimeGrid::new(self.t0, self.dt, self.t_final, kinks)
    }
}

/// What went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimCause {
    /// A method evaluation failed (ill-conditioning, NaN, …).
    #[error(transparent)]
    Method(#[from] MethodError),
    /// A robot entered an obstacle or left the workspace.
    #[error(
        "robot {robot} collided: clearance {clearance:.3e} (inside an obstacle or outside the workspace)"
    )]
    Collision {
        /// Robot index.
        robot: usize,
        /// Its clearance.
        clearance: f64,
    },
    /// A state component grew beyond the divergence limit.
    #[error("robot {robot} diverged: |state| = {value:.3e} exceeds {limit:.1e}")]
    Divergence {
        /// Robot index.
        robot: usize,
        /// Offending magnitude.
        value: f64,
        /// Limit.
        limit: f64,
    },
    /// A state component became NaN or infinite.
    #[error("robot {robot}: state became non-finite")]
    NonFinite {
        /// Robot index.
        robot: usize,
    },
    /// The configuration is invalid.
    #[error("invalid run configuration: {0}")]
    Config(String),
}

impl SimCause {
    /// The robot the failure is attributed to, if any.
    pub fn robot(&self) -> Option<usize> {
        match self {
            SimCause::Method(MethodError::NonFinite { robot, .. }) => *robot,
            SimCause::Collision { robot, .. }
            | SimCause::Divergence { robot, .. }
            | SimCause::NonFinite { robot } => Some(*robot),
            _ => None,
        }
    }
}

/// A failure at a step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("step {step}, t = {t:.6} s: {cause}")]
pub struct SimError {
    /// Step being taken when it failed (the first step is 1).
    pub step: usize,
    /// Start time of that step.
    pub t: f64,
    /// Why.
    pub cause: SimCause,
}

/// What the observer sees after each step (and once for the initial state, step 0).
#[derive(Debug)]
pub struct Record<'a> {
    /// Step count (sub-steps at kinks count as steps).
    pub step: usize,
    /// Measurements.
    pub sample: Sample,
    /// Every robot's position, velocity (and heading).
    pub robots: &'a [RobotKinematics],
}

/// The result of [`Simulation::run`]: metrics of what ran, and the failure if it stopped early.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Metrics over the samples taken.
    pub metrics: Metrics,
    /// Steps completed.
    pub steps: usize,
    /// The failure, if the run did not reach `t_final`.
    pub error: Option<SimError>,
}

/// A running simulation. Owns the state; the method and the stepper keep only scratch.
pub struct Simulation {
    problem: Problem,
    method: Box<dyn Method>,
    cfg: SimConfig,
    stepper: Stepper,
    x: Vec<f64>,
    t: f64,
    grid: TimeGrid,
    steps: usize,
    kin: Vec<RobotKinematics>,
    probe: Probe,
    acc: MetricsAccumulator,
}

impl Simulation {
    /// Sets up a run from per-robot initial conditions.
    pub fn new(
        problem: Problem,
        mut method: Box<dyn Method>,
        init: &[RobotInit],
        cfg: SimConfig,
    ) -> Result<Self, SimError> {
        let fail = |cause| SimError { step: 0, t: cfg.t0, cause };
        if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
            return Err(fail(SimCause::Config(format!("dt = {} must be > 0", cfg.dt))));
        }
        if !(cfg.t_final.is_finite() && cfg.t_final > cfg.t0) {
            return Err(fail(SimCause::Config(format!(
                "t_final = {} must be after t0 = {}",
                cfg.t_final, cfg.t0
            ))));
        }
        if init.len() != problem.n() {
            return Err(fail(SimCause::Config(format!(
                "{} initial conditions for {} robots",
                init.len(),
                problem.n()
            ))));
        }
        let n = problem.n();
        let mut x = vec![0.0; method.state_len()];
        method
            .init_state(&problem, Instant::at(cfg.t0), init, &mut x)
            .map_err(|e| fail(SimCause::Method(e)))?;
        Ok(Self {
            stepper: Stepper::new(cfg.integrator, x.len()),
            grid: cfg.grid(&problem.kinks()),
            probe: Probe::new(&problem),
            problem,
            method,
            cfg,
            x,
            t: cfg.t0,
            steps: 0,
            kin: vec![RobotKinematics::default(); n],
            acc: MetricsAccumulator::new(cfg.target_tolerance),
        })
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The method.
    pub fn method(&self) -> &dyn Method {
        self.method.as_ref()
    }

    /// The current state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps planned, including the extra boundaries at schedule kinks inside the span.
    pub fn planned_steps(&self) -> usize {
        self.cfg.grid(&self.problem.kinks()).planned_steps()
    }

    /// Measures the current state.
    pub fn sample(&mut self) -> Result<Sample, SimError> {
        let at = Instant { t: self.t, step_start: self.t };
        let fail = |cause| SimError { step: self.steps, t: self.t, cause };
        self.method
            .kinematics(&self.problem, at, &self.x, &mut self.kin)
            .map_err(|e| fail(SimCause::Method(e)))?;
        self.probe.measure(&self.problem, at, &self.kin, self.method.last_rcond()).map_err(fail)
    }

    /// Takes one (sub-)step. Returns `false` once `t_final` is reached.
    pub fn advance(&mut self) -> Result<bool, SimError> {
        let Some((start, end)) = self.grid.next_step() else {
            return Ok(false);
        };
        debug_assert_eq!(start, self.t);
        let h = end - start;
        let (problem, method, acc) = (&self.problem, &mut self.method, &mut self.acc);
        let step = self.steps + 1;
        let t = self.t;
        self.stepper
            .step(t, h, &mut self.x, |at, y, dy| {
                let r = method.rhs(problem, at, y, dy);
                if let Some(rc) = method.last_rcond() {
                    acc.add_rcond(rc);
                }
                r
            })
            .map_err(|e| SimError { step, t, cause: SimCause::Method(e) })?;
        for r in 0..self.problem.n() {
            check_slice(r, &self.x[self.method.slice(r)], self.cfg.divergence_limit)
                .map_err(|cause| SimError { step, t, cause })?;
        }
        self.t = end;
        self.steps = step;
        Ok(true)
    }

    /// Runs to `t_final` (or the first failure), calling `observer` for the initial state and
    /// after every step.
    pub fn run(&mut self, mut observer: impl FnMut(&Record)) -> Outcome {
        let error = loop {
            match self.sample() {
                Ok(s) => {
                    self.acc.add(&s);
                    observer(&Record { step: self.steps, sample: s, robots: &self.kin });
                }
                Err(e) => break Some(e),
            }
            match self.advance() {
                Ok(true) => {}
                Ok(false) => break None,
                Err(e) => break Some(e),
            }
        };
        Outcome { metrics: self.acc.metrics().clone(), steps: self.steps, error }
    }
}

/// Checks one robot's state slice for NaN and divergence.
pub fn check_slice(robot: usize, slice: &[f64], limit: f64) -> Result<(), SimCause> {
    for &v in slice {
        if !v.is_finite() {
            return Err(SimCause::NonFinite { robot });
        }
        if v.abs() > limit {
            return Err(SimCause::Divergence { robot, value: v.abs(), limit });
        }
    }
    Ok(())
}

/// Measures an instant from the robots' kinematics: formation error, residual, the centroid's
/// distance to the target where it is then, clearance to the obstacles where they are then (a
/// collision is an error), and how far wheel limits hold offset unicycles back. Keeps its own
/// scratch.
#[derive(Debug, Clone)]
pub struct Probe {
    q: Vec<Vec2>,
    c: Vec<f64>,
}

impl Probe {
    /// Scratch for `p`.
    pub fn new(p: &Problem) -> Self {
        Self { q: vec![Vec2::zeros(); p.n()], c: vec![0.0; p.formation.len()] }
    }

    /// The sample of instant `at` (its `t` is `at.t`), with `rcond` as given.
    pub fn measure(
        &mut self,
        p: &Problem,
        at: Instant,
        kin: &[RobotKinematics],
        rcond: Option<f64>,
    ) -> Result<Sample, SimCause> {
        let mut centroid = Vec2::zeros();
        let mut clearance: Option<f64> = None;
        let mut saturation: Option<f64> = None;
        for (r, k) in kin.iter().enumerate() {
            self.q[r] = k.position;
            centroid += k.position;
            if let Some(c) = p.field.clearance_at(k.position, at) {
                if c <= 0.0 {
                    return Err(SimCause::Collision { robot: r, clearance: c });
                }
                clearance = Some(clearance.map_or(c, |x| x.min(c)));
            }
            if let (RobotModel::OffsetUnicycle(u), Some(phi)) = (&p.robots[r].model, k.heading) {
                if u.is_limited() {
                    let w = u.command(phi, k.velocity);
                    let short = (k.velocity - u.achieved_velocity(phi, k.velocity, &w)).norm();
                    saturation = Some(saturation.map_or(short, |x| x.max(short)));
                }
            }
        }
        centroid /= kin.len() as f64;
        p.formation.residuals(&self.q, at, &mut self.c);
        Ok(Sample {
            t: at.t,
            formation_error: p.formation.formation_error(&self.q, at),
            residual: self.c.iter().fold(0.0, |acc, c| acc + c * c).sqrt(),
            centroid_distance: (centroid - p.target.position(at)).norm(),
            clearance,
            rcond,
            saturation,
        })
    }
}
