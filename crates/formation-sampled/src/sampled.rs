//! `formation run --clock sampled`: every robot's controller on its own virtual clock, in one
//! process, deterministic (same seed, same bytes). This is the model of the real-time runtime
//! (the same [`Controller`], [`CoordinatorModel`], [`Plant`] and network [`Slot`]s), with ideal
//! clocks: instants exactly at `phase + k · period`, no computation time, no transport latency.
//!
//! Time is scheduled in integer nanoseconds, so that instants of different processes and the
//! output grid (the scenario's step grid, as `formation run` writes it) compare exactly. At each
//! time, in this order: every plant is integrated up to it; every process with an instant then
//! computes from what it holds; then their messages are sent (a zero-delay message is seen at
//! the receiver's next instant); then the output row of that time, if it is one, is measured.

use std::time::{Duration, Instant as Clock};

use formation_core::method::{MethodKind, RobotKinematics, Uplink};
use formation_core::metrics::MetricsAccumulator;
use formation_core::sim::{check_slice, Outcome, Probe, Record, SimCause, SimError};
use formation_core::Instant;
use formation_scenario::comm::{Comm, NS};
use formation_scenario::{Scenario, ScenarioError};
use tracing::warn;

use super::control::{Controller, CoordinatorModel, Event, ForceMsg, Start};
use super::network::Held;
use super::robot::{RobotLoop, Tick};
use super::{comm_summary, Books};
use formation_link::comm::CommSummary;

/// What a sampled run produced.
#[derive(Debug, Clone)]
pub struct Sampled {
    /// Metrics, rows written and the failure, if any.
    pub outcome: Outcome,
    /// The loops' and links' counts.
    pub comm: CommSummary,
    /// Wall time of the simulation.
    pub wall: Duration,
    /// A robot died and the run ended failed.
    pub dead: Option<Dead>,
}

/// A robot that stopped sending, and how the others ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dead {
    /// The robot.
    pub robot: usize,
    /// When it was taken for dead (it had sent nothing for [`Comm::dead_after`]), s.
    pub detected: f64,
    /// When the run ended, s.
    pub ended: f64,
    /// Whether every survivor was at rest ([`REST_SPEED`]) then; else the bound ran out.
    pub at_rest: bool,
}

/// Below this speed (m/s) a robot is at rest.
pub const REST_SPEED: f64 = 1e-3;

/// How long the survivors of a death get to come to rest: `10 / b` (s) after it is detected.
pub fn rest_bound(comm: &Comm) -> f64 {
    10.0 / comm.brake
}

impl Dead {
    /// The failure in words.
    pub fn message(&self, names: &[String]) -> String {
        let name = &names[self.robot];
        if self.at_rest {
            format!(
                "robot {name} stopped sending (taken for dead at t = {:.3} s); every other robot came to rest by t = {:.3} s",
                self.detected, self.ended
            )
        } else {
            format!(
                "robot {name} stopped sending (taken for dead at t = {:.3} s); the others were still moving at t = {:.3} s, when the bound ran out",
                self.detected, self.ended
            )
        }
    }
}

/// The output grid: every step boundary of the scenario's grid, with its time in ns.
pub fn output_grid(sc: &Scenario) -> Vec<(f64, u64)> {
    let mut grid = sc.sim.grid(sc.problem.formation.kinks());
    let mut v = vec![(sc.sim.t0, (sc.sim.t0 * NS).round() as u64)];
    while let Some((_, end)) = grid.next_step() {
        v.push((end, (end * NS).round() as u64));
    }
    v
}

/// Runs `sc` under `kind` with the clocks and network of `comm`, calling `observer` at every
/// row of the output grid; `log` also logs every event (stale links, resumptions) as a warning.
pub fn simulate(
    sc: &Scenario,
    kind: MethodKind,
    comm: &Comm,
    log: bool,
    mut observer: impl FnMut(&Record),
) -> Result<Sampled, ScenarioError> {
    let p = &sc.problem;
    let n = p.n();
    let start = Start::new(sc, kind)?;
    let uplinks = sc.build_split(kind)?;
    let mut coord_method = sc.build_split(kind)?;
    let coordinated = coord_method.has_coordinator();
    let mut robots: Vec<RobotLoop> = (0..n).map(|r| RobotLoop::new(sc, kind, comm, r, &start)).collect();
    let mut coord = coordinated.then(|| CoordinatorModel::new(sc, kind, comm, &start));
    // Who listens to robot j's uplinks: (robot, slot) pairs.
    let mut listeners: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for c in robots.iter().map(|x| &x.ctrl) {
        for (slot, &j) in c.neighbours().iter().enumerate() {
            listeners[j].push((c.robot(), slot));
        }
    }
    let grid = output_grid(sc);
    let mut next: Vec<u64> = comm.robots.iter().map(|t| t.phase_ns).collect();
    let mut next_c = comm.coordinator.phase_ns;
    let mut probe = Probe::new(p);
    let mut acc = MetricsAccumulator::new(sc.sim.target_tolerance);
    let mut kin = vec![RobotKinematics::default(); n];
    let mut books = Books::new(n);
    let mut events: Vec<Event> = Vec::new();
    let mut ups: Vec<(usize, Held<Uplink>)> = Vec::with_capacity(n);
    let mut downs: Vec<(usize, Held<ForceMsg>)> = Vec::with_capacity(n);
    let mut rcond = None;
    let mut last_sent = vec![start.t0; n];
    let mut dead: Option<Dead> = None;
    let wall = Clock::now();
    let mut row = 0;
    let mut last_t = start.t0;
    let error = loop {
        let Some(&(grid_t, grid_ns)) = grid.get(row) else { break None };
        let mut t_ns = grid_ns.min(next.iter().copied().min().unwrap_or(u64::MAX));
        if coordinated {
            t_ns = t_ns.min(next_c);
        }
        let t = if t_ns == grid_ns { grid_t } else { t_ns as f64 / NS };
        let fail = |cause| SimError { step: row.max(1), t: last_t, cause };
        let mut failure = None;
        for (r, plant) in robots.iter_mut().map(|x| &mut x.plant).enumerate() {
            plant.advance(t);
            if let Err(c) = check_slice(r, plant.state(), sc.sim.divergence_limit) {
                failure = Some(fail(c));
                break;
            }
        }
        if failure.is_some() {
            break failure;
        }
        for r in 0..n {
            if next[r] != t_ns {
                continue;
            }
            next[r] += comm.robots[r].period_ns;
            let before = events.len();
            match robots[r].instant(p, &*uplinks, t, &mut events) {
                Ok(Tick::Ran(up)) => {
                    last_sent[r] = t;
                    if let Some(up) = up {
                        ups.push((r, Held { t, msg: up }));
                    }
                }
                Ok(Tick::Died | Tick::Dead) => {}
                Err(e) => {
                    failure = Some(fail(SimCause::Method(e)));
                    break;
                }
            }
            books.take(&mut events, before, &sc.names[r], log);
        }
        if failure.is_some() {
            break failure;
        }
        if dead.is_none() {
            if let Some(r) = (0..n).find(|&r| t - last_sent[r] > comm.dead_after()) {
                dead = Some(Dead { robot: r, detected: t, ended: t, at_rest: false });
                for x in &mut robots {
                    x.ctrl.halt();
                }
                let what = format!(
                    "robot {} sent nothing for more than {:.3} s (2 × max_age): taken for dead; every robot brakes to rest",
                    sc.names[r],
                    comm.dead_after()
                );
                if log {
                    warn!(t, "coordinator: {what}");
                }
                books.push(t, "coordinator", what);
            }
        }
        if let Some(c) = coord.as_mut().filter(|_| next_c == t_ns) {
            next_c += comm.coordinator.period_ns;
            let before = events.len();
            match c.tick(p, &mut *coord_method, t, &sc.names, &mut events) {
                Ok((t_data, forces)) => {
                    for (r, g) in forces.iter().enumerate() {
                        downs.push((r, Held { t, msg: ForceMsg { t_data, g: *g } }));
                    }
                }
                Err(e) => break Some(fail(SimCause::Method(e))),
            }
            rcond = coord_method.last_rcond();
            if let Some(rc) = rcond {
                acc.add_rcond(rc);
            }
            books.take(&mut events, before, "coordinator", log);
        }
        for (j, h) in ups.drain(..) {
            for &(i, slot) in &listeners[j] {
                robots[i].ctrl.up_slots[slot].receive(h);
            }
            if let Some(c) = coord.as_mut() {
                c.slots[j].receive(h);
            }
        }
        for (r, h) in downs.drain(..) {
            if let Some(s) = robots[r].ctrl.down_slot.as_mut() {
                s.receive(h);
            }
        }
        if t_ns == grid_ns {
            for (k, x) in kin.iter_mut().zip(&robots) {
                *k = x.plant.kinematics();
            }
            let rc = if row == 0 { None } else { rcond };
            match probe.measure(p, Instant::at(t), &kin, rc) {
                Ok(sample) => {
                    acc.add(&sample);
                    observer(&Record { step: row, sample, robots: &kin });
                }
                Err(cause) => break Some(fail(cause)),
            }
            last_t = t;
            row += 1;
            if let Some(d) = dead.as_mut() {
                d.ended = t;
                let still = (0..n).any(|r| !robots[r].died() && kin[r].velocity.norm() >= REST_SPEED);
                if !still || t - d.detected > rest_bound(comm) {
                    d.at_rest = !still;
                    break None;
                }
            }
        }
    };
    if let Some(d) = dead.as_mut() {
        d.ended = last_t;
    }
    let t_end = last_t;
    for x in &mut robots {
        x.ctrl.finish(t_end);
    }
    if let Some(c) = coord.as_mut() {
        c.finish(t_end);
    }
    let zero = |stats: &mut super::stats::LoopStats| {
        for _ in 0..stats.ticks {
            stats.jitter.record(0.0);
        }
    };
    for x in &mut robots {
        zero(&mut x.ctrl.stats);
    }
    if let Some(c) = coord.as_mut() {
        zero(&mut c.stats);
    }
    let ctrls: Vec<&Controller> = robots.iter().map(|x| &x.ctrl).collect();
    let comm_s = comm_summary(sc, comm, "sampled", &ctrls, coord.as_ref(), books.into_events());
    let outcome = Outcome { metrics: acc.metrics().clone(), steps: row.saturating_sub(1), error };
    Ok(Sampled { outcome, comm: comm_s, wall: wall.elapsed(), dead })
}

impl Books {
    /// Moves the events logged since `before` into the books, under `who`.
    fn take(&mut self, events: &mut Vec<Event>, before: usize, who: &str, log: bool) {
        for e in events.drain(before..) {
            if log {
                warn!(t = e.t, "{who}: {}", e.what);
            }
            self.push(e.t, who, e.what);
        }
    }
}

/// `comm` with the seed replaced (for `--seed`).
pub fn with_seed(comm: &Comm, seed: Option<u64>) -> Comm {
    let mut c = comm.clone();
    if let Some(s) = seed {
        c.seed = s;
    }
    c
}
