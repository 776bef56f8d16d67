//! The trajectory of a real-time run, written while the run goes.
//!
//! A row at time t of the output grid is final once every live robot's track reaches t: a
//! robot's records arrive in order (a gap is a record lost, never one still to come), so no
//! sample before t can change it; steering requests take effect 20 ms after they are read and
//! rcond values are stamped with the coordinator's ticks, so both are known for every row up to
//! now. Rows are written as they become final and flushed every [`FLUSH_EVERY`], so whatever
//! ends the run (its end, SIGTERM, a failure, SIGKILL of the coordinator) the file holds the rows
//! that had arrived, and the rows are those a resampling at the end would write.

use std::path::PathBuf;
use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::method::RobotKinematics;
use formation_core::metrics::MetricsAccumulator;
use formation_core::motion::Motion;
use formation_core::problem::Problem;
use formation_core::sim::{Outcome, Probe, SimError};
use formation_core::{Instant, Vec2};
use formation_scenario::Scenario;

use super::Steered;
use crate::realtime::steer::retarget;
use formation_runfiles::TrajectoryWriter;
use formation_sampled::resample::Track;
use formation_sampled::sampled::output_grid;

/// How often the rows written so far reach the file.
pub(super) const FLUSH_EVERY: Duration = Duration::from_millis(250);

/// The rows written so far and what they measured.
pub(super) struct Rows {
    traj: TrajectoryWriter,
    grid: Vec<f64>,
    next: usize,
    /// The problem with the steered target in force at the next row.
    p: Problem,
    probe: Probe,
    acc: MetricsAccumulator,
    kin: Vec<RobotKinematics>,
    steer_i: usize,
    rc_i: usize,
    rcond: Option<f64>,
    applied: Vec<Steered>,
    error: Option<SimError>,
    flushed: Clock,
}

impl Rows {
    /// Rows of `sc`'s output grid, written into `traj`.
    pub(super) fn new(sc: &Scenario, traj: TrajectoryWriter) -> Self {
        Self {
            traj,
            grid: output_grid(sc).into_iter().map(|(t, _)| t).collect(),
            next: 0,
            p: sc.problem.clone(),
            probe: Probe::new(&sc.problem),
            acc: MetricsAccumulator::new(sc.sim.target_tolerance),
            kin: vec![RobotKinematics::default(); sc.problem.n()],
            steer_i: 0,
            rc_i: 0,
            rcond: None,
            applied: Vec::new(),
            error: None,
            flushed: Clock::now(),
        }
    }

    /// Writes every row up to `upto` (s) from the tracks, with the steering changes and rcond
    /// values known so far; flushes when [`FLUSH_EVERY`] has passed. Stops for good at a row
    /// the probe refuses (a collision, a non-finite state).
    pub(super) fn advance(
        &mut self,
        upto: f64,
        tracks: &mut [Track],
        steers: &[Steered],
        rconds: &[(f64, f64)],
    ) -> Result<()> {
        while self.error.is_none() && self.next < self.grid.len() && self.grid[self.next] <= upto + 1e-12 {
            let t = self.grid[self.next];
            while self.steer_i < steers.len() && steers[self.steer_i].0 <= t {
                let q = steers[self.steer_i].1;
                let _ = retarget(&mut self.p, Vec2::new(q[0], q[1]));
                self.traj.set_target(Motion::Fixed(Vec2::new(q[0], q[1])));
                self.applied.push(steers[self.steer_i]);
                self.steer_i += 1;
            }
            while self.rc_i < rconds.len() && rconds[self.rc_i].0 <= t {
                self.rcond = Some(rconds[self.rc_i].1);
                self.acc.add_rcond(rconds[self.rc_i].1);
                self.rc_i += 1;
            }
            for (k, tr) in self.kin.iter_mut().zip(tracks.iter_mut()) {
                *k = tr.at(t);
            }
            let rc = if self.next == 0 { None } else { self.rcond };
            match self.probe.measure(&self.p, Instant::at(t), &self.kin, rc) {
                Ok(s) => {
                    self.acc.add(&s);
                    self.traj.write_row(t, &self.kin, s.formation_error, s.rcond)?;
                    self.next += 1;
                }
                Err(cause) => self.error = Some(SimError { step: self.next.max(1), t, cause }),
            }
        }
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.traj.flush()?;
            self.flushed = Clock::now();
        }
        Ok(())
    }

    /// Closes the file; the outcome of the rows written (the rcond values of every tick
    /// counted), the steering changes applied, and the file.
    pub(super) fn finish(mut self, rconds: &[(f64, f64)]) -> Result<(Outcome, Vec<Steered>, PathBuf)> {
        for &(_, rc) in &rconds[self.rc_i.min(rconds.len())..] {
            self.acc.add_rcond(rc);
        }
        let path = self.traj.finish()?;
        let outcome = Outcome {
            metrics: self.acc.metrics().clone(),
            steps: self.next.saturating_sub(1),
            error: self.error,
        };
        Ok((outcome, self.applied, path))
    }
}
