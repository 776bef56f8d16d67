//! The fixed-step driver: integrates a method over a time span, measures every step and stops
//! at the first numerical failure with an error that names the step, the time and the robot.
//!
//! No I/O: the caller observes each step through a callback and decides what to record.

use serde::{Deserialize, Serialize};

use crate::integrate::{Integrator, Stepper};
use crate::method::{Method, MethodError, RobotInit, RobotKinematics};
use crate::metrics::{Metrics, MetricsAccumulator, Sample};
use crate::problem::Problem;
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
    /// Number of whole steps of size `dt` (the last one may be shorter), not counting the
    /// extra boundaries inserted at schedule kinks.
    pub fn steps(&self) -> usize {
        (((self.t_final - self.t0) / self.dt) - 1e-9).ceil().max(0.0) as usize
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
    /// Index of the next whole step (its end is `t0 + (k + 1) dt`).
    k: usize,
    steps: usize,
    kin: Vec<RobotKinematics>,
    q: Vec<Vec2>,
    c: Vec<f64>,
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
        let m = problem.formation.len();
        Ok(Self {
            stepper: Stepper::new(cfg.integrator, x.len()),
            problem,
            method,
            cfg,
            x,
            t: cfg.t0,
            k: 0,
            steps: 0,
            kin: vec![RobotKinematics::default(); n],
            q: vec![Vec2::zeros(); n],
            c: vec![0.0; m],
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
        let extra = self
            .problem
            .formation
            .kinks()
            .iter()
            .filter(|&&k| k > self.cfg.t0 && k < self.cfg.t_final && !self.on_grid(k))
            .count();
        self.cfg.steps() + extra
    }

    fn tol(&self) -> f64 {
        1e-9 * self.cfg.dt
    }

    fn on_grid(&self, s: f64) -> bool {
        let r = (s - self.cfg.t0) / self.cfg.dt;
        (r - r.round()).abs() * self.cfg.dt <= self.tol()
    }

    /// End of the next (sub-)step: the next grid time, or an earlier kink, snapped to kinks.
    fn next_end(&self) -> (f64, bool) {
        let grid = (self.cfg.t0 + (self.k + 1) as f64 * self.cfg.dt).min(self.cfg.t_final);
        let tol = self.tol();
        let mut end = grid;
        let mut whole = true;
        for &kink in self.problem.formation.kinks() {
            if kink > self.t + tol && kink <= end + tol {
                if (kink - grid).abs() <= tol {
                    end = kink;
                } else if kink < end {
                    end = kink;
                    whole = false;
                }
            }
        }
        (end, whole)
    }

    /// Measures the current state.
    pub fn sample(&mut self) -> Result<Sample, SimError> {
        let at = Instant { t: self.t, step_start: self.t };
        let fail = |cause| SimError { step: self.steps, t: self.t, cause };
        self.method
            .kinematics(&self.problem, at, &self.x, &mut self.kin)
            .map_err(|e| fail(SimCause::Method(e)))?;
        let mut centroid = Vec2::zeros();
        let mut clearance: Option<f64> = None;
        for (r, k) in self.kin.iter().enumerate() {
            self.q[r] = k.position;
            centroid += k.position;
            if let Some(c) = self.problem.field.clearance(k.position) {
                if c <= 0.0 {
                    return Err(fail(SimCause::Collision { robot: r, clearance: c }));
                }
                clearance = Some(clearance.map_or(c, |x| x.min(c)));
            }
        }
        centroid /= self.kin.len() as f64;
        let f = &self.problem.formation;
        f.residuals(&self.q, at, &mut self.c);
        Ok(Sample {
            t: self.t,
            formation_error: f.formation_error(&self.q, at),
            residual: self.c.iter().map(|c| c * c).sum::<f64>().sqrt(),
            centroid_distance: (centroid - self.problem.target).norm(),
            clearance,
            rcond: self.method.last_rcond(),
        })
    }

    /// Takes one (sub-)step. Returns `false` once `t_final` is reached.
    pub fn advance(&mut self) -> Result<bool, SimError> {
        if self.t >= self.cfg.t_final - self.tol() {
            return Ok(false);
        }
        let (end, whole) = self.next_end();
        let h = end - self.t;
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
        self.check_state(step, t)?;
        self.t = end;
        self.steps = step;
        if whole {
            self.k += 1;
        }
        Ok(true)
    }

    fn check_state(&self, step: usize, t: f64) -> Result<(), SimError> {
        let limit = self.cfg.divergence_limit;
        for r in 0..self.problem.n() {
            for &v in &self.x[self.method.slice(r)] {
                let cause = if !v.is_finite() {
                    SimCause::NonFinite { robot: r }
                } else if v.abs() > limit {
                    SimCause::Divergence { robot: r, value: v.abs(), limit }
                } else {
                    continue;
                };
                return Err(SimError { step, t, cause });
            }
        }
        Ok(())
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
