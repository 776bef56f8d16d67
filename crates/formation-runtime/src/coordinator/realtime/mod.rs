//! The coordinator under `--clock realtime`: it fixes the run's epoch on CLOCK_MONOTONIC, then
//! runs its own loop at its period (`[control] coordinator`) without ever waiting for a robot:
//! it takes the states that have arrived, under Methods I and III computes every robot's
//! constraint force from the newest states it holds (the sampled model's
//! [`CoordinatorModel`]) and sends it, records every robot's timestamped states, reads
//! `formation steer`'s mailbox, and takes a robot that sent nothing for 2 × max_age for dead
//! (every robot then brakes; the run ends failed, naming it, once the others are at rest or the
//! bound passes). At the end it resamples the states on the scenario's output grid and writes
//! the trajectory a lock-step run writes, and summary.json with the `comm` section.

mod rows;
mod take;

use std::path::Path;
use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::method::{MethodKind, Split};
use formation_core::sim::{Outcome, SimCause, SimError};
use formation_core::Vec2;
use formation_scenario::comm::NS;
use tracing::{error, info, warn};

use self::rows::Rows;
use super::{Coordinator, End};
use crate::realtime::clock::{now_ns, sleep_until, Schedule};
use crate::realtime::steer::{retarget, Mailbox, MAILBOX_EVERY};
use crate::{EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_TERMINATED};
use formation_link::protocol::agent_to_coordinator::{Hello, LoopReport};
use formation_link::protocol::control::Request;
use formation_link::protocol::coordinator_to_agent::{Control, ForceFrame};
use formation_link::transport::CoordinatorLink;
use formation_runfiles::{
    CoordinatorReport, HandshakeEntry, LinkComm, RobotComm, RunFailure, RunForm, RuntimeSummary, Summary,
    TrajectoryWriter,
};
use formation_sampled::control::{CoordinatorModel, Event, Plant, Start};
use formation_sampled::resample::Track;
use formation_sampled::sampled::{rest_bound, Dead, REST_SPEED};
use formation_sampled::stats::LoopStats;
use formation_sampled::{coordinator_entries, summary_of, Books};

/// How far ahead of now the coordinator puts the epoch, so that every agent has read it
/// before: 300 ms and 10 ms per robot.
fn epoch_lead(n: usize) -> Duration {
    Duration::from_millis(300 + 10 * n as u64)
}

/// How long after a steering request its target holds: the agents have it by then.
const STEER_LEAD: f64 = 0.02;

/// A change of target: from when, and where.
type Steered = (f64, [f64; 2]);

/// What the real-time loop gathered.
struct Gathered {
    tracks: Vec<Track>,
    rconds: Vec<(f64, f64)>,
    steers: Vec<Steered>,
    loops: Vec<Option<LoopReport>>,
    stats: LoopStats,
    dead: Option<Dead>,
    /// The coordinator's numerical failure (a singular J M⁻¹ Jᵀ, …), which ended the run.
    failure: Option<SimError>,
    end_t: f64,
}

impl Gathered {
    /// The time up to which every live robot's track has arrived (a robot taken for dead holds
    /// its last state), at most `until`.
    fn settled(&self, until: f64) -> f64 {
        (0..self.tracks.len())
            .filter(|&r| self.dead.is_none_or(|d| d.robot != r))
            .map(|r| self.tracks[r].last_time())
            .fold(until, f64::min)
    }
}

impl Coordinator<'_, '_> {
    /// Runs a real-time run from the start to its outputs; returns the exit status. The rows are
    /// written while the run goes ([`rows`]), so an interrupted or failed run keeps those that
    /// arrived.
    pub(super) fn run_realtime(
        &mut self,
        link: &mut dyn CoordinatorLink,
        method: &mut dyn Split,
        kind: MethodKind,
        out: &Path,
        hellos: &[Hello],
    ) -> Result<u8> {
        let sc = self.sc;
        let n = sc.problem.n();
        let traj = TrajectoryWriter::steerable(out, &sc.names, &sc.problem)?;
        // Everything the loop needs is built before the epoch is set.
        let mut g = match self.prepare_realtime(method, kind) {
            Ok(g) => g,
            Err(e) => {
                error!("cannot start the run: {e}");
                let _ = self.send_control(link, &Control::Stop { ok: false, reason: e });
                return Ok(EXIT_PEER);
            }
        };
        let mut rows = Rows::new(sc, traj);
        let mut mailbox = Mailbox::create(out)?;
        let start = self.admit(link, hellos);
        let epoch = now_ns() + epoch_lead(n).as_nanos() as u64;
        let started = self
            .send_control(link, &start)
            .and_then(|()| self.send_control(link, &Control::Epoch { epoch_ns: epoch }));
        if let Err(e) = started {
            error!("cannot start the run: {e:?}");
            return Ok(EXIT_PEER);
        }
        info!(epoch_ns = epoch, "real-time run started");
        let wall = Clock::now();
        let ended = self.realtime_loop(link, method, epoch, &mut mailbox, &mut g, &mut rows);
        let wall = wall.elapsed();
        mailbox.remove();
        match ended {
            Ok(()) => {
                rows.advance(g.settled(g.end_t), &mut g.tracks, &g.steers, &g.rconds)?;
                let (mut outcome, steers, path) = rows.finish(&g.rconds)?;
                if outcome.error.is_none() {
                    outcome.error = g.failure.clone();
                }
                let summary = Summary::new(sc, kind, RunForm::Realtime, &outcome, wall, &path);
                self.realtime_ended(link, g, outcome, steers, summary, out, hellos)
            }
            Err(end) => {
                let reason = match &end {
                    End::Peer { message, .. } => message.clone(),
                    End::Numerical(e) => format!("numerical failure: {e}"),
                    _ => "terminated".into(),
                };
                let _ = self.send_control(link, &Control::Stop { ok: false, reason: reason.clone() });
                // What had arrived when the run stopped is kept.
                let _ = self.take_records(link, &mut g.tracks);
                rows.advance(g.settled(f64::INFINITY), &mut g.tracks, &g.steers, &g.rconds)?;
                let (outcome, _, path) = rows.finish(&g.rconds)?;
                let summary = Summary::new(sc, kind, RunForm::Realtime, &outcome, wall, &path);
                self.realtime_stopped(link, end, reason, summary, out)
            }
        }
    }

    /// The summary of a run that `end` stopped before its end.
    fn realtime_stopped(
        &mut self,
        link: &mut dyn CoordinatorLink,
        end: End,
        reason: String,
        mut summary: Summary,
        out: &Path,
    ) -> Result<u8> {
        let names = &self.sc.names;
        let code = match end {
            End::Terminated => {
                summary.terminate();
                EXIT_TERMINATED
            }
            End::Numerical(e) => {
                summary.fail(RunFailure {
                    step: Some(e.step),
                    t: Some(e.t),
                    robot: e.cause.robot().and_then(|r| names.get(r).cloned()),
                    cause: e.cause.to_string(),
                    message: reason,
                });
                EXIT_NUMERICAL
            }
            End::Peer { robot, .. } => {
                summary.fail(RunFailure {
                    step: None,
                    t: None,
                    robot: robot.and_then(|r| names.get(r).cloned()),
                    cause: reason.clone(),
                    message: reason.clone(),
                });
                error!("run stopped: {reason}");
                EXIT_PEER
            }
            End::Completed => EXIT_OK,
        };
        summary.write(out)?;
        self.linger(link, None);
        Ok(code)
    }

    /// The summary of a run that reached its end (or the end a failure or a death gave it):
    /// the `comm` section from every loop's report, the failures, the runtime.
    #[allow(clippy::too_many_arguments)]
    fn realtime_ended(
        &mut self,
        link: &mut dyn CoordinatorLink,
        g: Gathered,
        outcome: Outcome,
        steers_applied: Vec<Steered>,
        mut summary: Summary,
        out: &Path,
        hellos: &[Hello],
    ) -> Result<u8> {
        let sc = self.sc;
        let n = sc.problem.n();
        let comm = &sc.comm;
        let mut books = Books::new(n);
        let mut robots: Vec<RobotComm> = Vec::with_capacity(n);
        let mut links: Vec<LinkComm> = Vec::new();
        for r in 0..n {
            match &g.loops[r] {
                Some(rep) => {
                    robots.push(rep.robot.clone());
                    links.extend(rep.links.iter().cloned());
                    books.absorb(&rep.events, rep.events_total);
                }
                None => {
                    let t = comm.robots[r];
                    robots.push(LoopStats::default().summary(&sc.names[r], t.period(), t.phase()));
                }
            }
            robots[r].records_skipped += self.records_lost[r];
        }
        let coordinator = match &self.model {
            Some(m) => {
                let (mut entry, l) = coordinator_entries(m, comm, &sc.names);
                let own = g.stats.summary(formation_scenario::comm::COORDINATOR, 0.0, 0.0);
                (entry.ticks, entry.deadline_misses, entry.jitter_s) =
                    (own.ticks, own.deadline_misses, own.jitter_s);
                links.extend(l);
                entry
            }
            None => {
                let t = comm.coordinator;
                g.stats.summary(formation_scenario::comm::COORDINATOR, t.period(), t.phase())
            }
        };
        for e in std::mem::take(&mut self.rt_events) {
            books.push(e.t, formation_scenario::comm::COORDINATOR, e.what);
        }
        for (t, q) in &steers_applied {
            books.push(
                *t,
                formation_scenario::comm::COORDINATOR,
                format!("target moved to ({}, {})", q[0], q[1]),
            );
        }
        let (events, total) = books.into_events();
        summary.comm = Some(summary_of(comm, "realtime", robots, Some(coordinator), links, events, total));
        let mut code = EXIT_OK;
        if let Some(e) = &outcome.error {
            error!("run stopped: {e}");
            code = EXIT_NUMERICAL;
        }
        if let Some(d) = g.dead {
            let message = d.message(&sc.names);
            summary.fail(RunFailure {
                step: None,
                t: Some(d.ended),
                robot: Some(sc.names[d.robot].clone()),
                cause: message.clone(),
                message: message.clone(),
            });
            error!("run stopped: {message}");
            code = EXIT_PEER;
        }
        if let Some((r, _, message)) = self.failures.first().cloned() {
            summary.fail(RunFailure {
                step: None,
                t: None,
                robot: sc.names.get(r).cloned(),
                cause: message.clone(),
                message: message.clone(),
            });
            code = EXIT_NUMERICAL;
        }
        let missing: Vec<usize> =
            (0..n).filter(|&r| g.loops[r].is_none() && g.dead.is_none_or(|d| d.robot != r)).collect();
        if code == EXIT_OK && !missing.is_empty() {
            let message = format!(
                "robots {} did not report the end of their loop",
                missing.iter().map(|&r| sc.names[r].as_str()).collect::<Vec<_>>().join(", ")
            );
            summary.fail(RunFailure {
                step: None,
                t: None,
                robot: sc.names.get(missing[0]).cloned(),
                cause: message.clone(),
                message,
            });
            code = EXIT_PEER;
        }
        summary.runtime = Some(RuntimeSummary {
            run_id: self.spec.run.as_str().to_string(),
            processes: n + 1,
            wait: "realtime".into(),
            timeout_s: self.spec.options.timeout.as_secs_f64(),
            coordinator: CoordinatorReport { stages: g.stats.ticks, wait_s: 0.0, wait_max_s: 0.0 },
            agents: g.loops.iter().map(|l| l.as_ref().map(|l| l.report.clone())).collect(),
            handshake: hellos
                .iter()
                .map(|h| HandshakeEntry { robot: h.robot, name: h.name.clone(), pid: h.pid })
                .collect(),
        });
        if let Some(c) = &summary.comm {
            info!(
                misses = c.misses(),
                ticks = c.ticks(),
                end_t = g.end_t,
                "real-time run ended; deadline misses over every loop"
            );
        }
        summary.write(out)?;
        let ok = code == EXIT_OK;
        let reason = summary.error.as_ref().map_or_else(|| "completed".to_string(), |e| e.message.clone());
        let _ = self.send_control(link, &Control::Stop { ok, reason });
        self.linger(link, g.dead.map(|d| d.robot));
        Ok(code)
    }

    /// The coordinator's model (Methods I and III) and every robot's track at the start.
    fn prepare_realtime(&mut self, method: &dyn Split, kind: MethodKind) -> Result<Gathered, String> {
        let sc = self.sc;
        let n = sc.problem.n();
        let t0 = sc.sim.t0;
        let start = Start::new(sc, kind).map_err(|e| e.to_string())?;
        self.model = method.has_coordinator().then(|| CoordinatorModel::new(sc, kind, &sc.comm, &start));
        let tracks: Vec<Track> = (0..n)
            .map(|r| {
                let x0 = &start.x0[start.slices[r].clone()];
                let plant = Plant::new(sc.problem.robots[r].clone(), sc.sim.integrator, x0, t0, sc.sim.dt);
                Track::new(t0, plant.kinematics())
            })
            .collect();
        Ok(Gathered {
            tracks,
            rconds: Vec::new(),
            steers: Vec::new(),
            loops: vec![None; n],
            stats: LoopStats::default(),
            dead: None,
            failure: None,
            end_t: sc.sim.t_final,
        })
    }

    /// The loop from the epoch to the end, then the agents' reports.
    fn realtime_loop(
        &mut self,
        link: &mut dyn CoordinatorLink,
        method: &mut dyn Split,
        epoch: u64,
        mailbox: &mut Mailbox,
        g: &mut Gathered,
        rows: &mut Rows,
    ) -> Result<(), End> {
        let sc = self.sc;
        let n = sc.problem.n();
        let comm = &sc.comm;
        let t0 = sc.sim.t0;
        let mut p = sc.problem.clone();
        let timing = comm.coordinator;
        let mut sched = Schedule::new(epoch, timing.phase_ns, timing.period_ns);
        let run_time = |now: u64| t0 + now.saturating_sub(epoch) as f64 / NS;
        let mut last_mail = Clock::now();
        let mut events: Vec<Event> = Vec::new();
        let mut forces = vec![[0.0; 2]; n];
        loop {
            loop {
                if self.spec.termination.requested() {
                    return Err(End::Terminated);
                }
                let due = sched.deadline();
                if now_ns() >= due {
                    break;
                }
                sleep_until(due);
            }
            let now = now_ns();
            sched.start(now, &mut g.stats);
            g.stats.ticks += 1;
            let t = run_time(now);
            self.take_records(link, &mut g.tracks)?;
            self.take_uplinks(link)?;
            self.take_status(link, &mut g.loops)?;
            if !self.failures.is_empty() {
                // A robot's numerical failure ends the run (the summary names it).
                g.end_t = t;
                break;
            }
            if last_mail.elapsed() >= MAILBOX_EVERY {
                last_mail = Clock::now();
                // The rows that have become final (see `rows`).
                rows.advance(g.settled(t), &mut g.tracks, &g.steers, &g.rconds).map_err(|e| End::Peer {
                    robot: None,
                    step: None,
                    message: format!("cannot write the trajectory: {e:#}"),
                })?;
                for Request::Steer { target } in mailbox.take(&self.codec) {
                    let mut trial = p.clone();
                    match retarget(&mut trial, Vec2::new(target[0], target[1])) {
                        Ok(()) => {
                            let from_t = t + STEER_LEAD;
                            info!(t, from_t, x = target[0], y = target[1], "steering: the target moves");
                            self.send_control(link, &Control::Steer { target, from_t })?;
                            g.steers.push((from_t, target));
                            p = trial;
                        }
                        Err(e) => warn!("refused a steering request: {e}"),
                    }
                }
            }
            if let Some(model) = self.model.as_mut() {
                let before = events.len();
                let ticked = match model.tick(&p, method, t, &sc.names, &mut events) {
                    Ok((t_data, f)) => {
                        forces.copy_from_slice(f);
                        Some(t_data)
                    }
                    Err(e) => {
                        let step = g.stats.ticks as usize;
                        g.failure = Some(SimError { step, t, cause: SimCause::Method(e) });
                        None
                    }
                };
                for e in events.drain(before..) {
                    warn!(t = e.t, "{}", e.what);
                    self.rt_events.push(e);
                }
                let Some(t_data) = ticked else {
                    // The run ends here; its outputs go up to now.
                    g.end_t = t;
                    break;
                };
                for (r, f) in forces.iter().enumerate() {
                    let msg = ForceFrame { tick: g.stats.ticks, robot: r as u32, t, t_data, g: *f };
                    let seq = self.out_down[r].take();
                    self.codec.force(seq, &msg, &mut self.frame);
                    link.send_down(r as u32, &self.frame).map_err(|e| self.transport_end(e.to_string()))?;
                }
                if let Some(rc) = method.last_rcond() {
                    g.rconds.push((t, rc));
                }
            }
            if g.dead.is_none() {
                let heard = |r: usize| g.tracks[r].last_time();
                if let Some(r) = (0..n).find(|&r| t - heard(r) > comm.dead_after()) {
                    let what = format!(
                        "robot {} sent nothing for more than {:.3} s (2 × max_age): taken for dead; every robot brakes to rest",
                        sc.names[r],
                        comm.dead_after()
                    );
                    warn!(t, "{what}");
                    self.rt_events.push(Event { t, what });
                    g.dead = Some(Dead { robot: r, detected: t, ended: t, at_rest: false });
                    self.send_control(link, &Control::Halt { robot: r as u32, t })?;
                }
            }
            if let Some(d) = g.dead.as_mut() {
                d.ended = t;
                let still = (0..n).any(|r| {
                    r != d.robot && g.tracks[r].last().is_some_and(|k| k.velocity.norm() >= REST_SPEED)
                });
                if !still || t - d.detected > rest_bound(comm) {
                    d.at_rest = !still;
                    g.end_t = t;
                    break;
                }
            }
            sched.finish(now_ns(), &mut g.stats);
            if t >= sc.sim.t_final {
                break;
            }
        }
        if let Some(m) = self.model.as_mut() {
            m.finish(g.end_t);
        }
        let end_t = g.end_t;
        self.send_control(link, &Control::End { t: end_t })?;
        // Every living agent's report, within the timeout.
        let deadline = Clock::now() + self.spec.options.timeout;
        let awaited =
            |g: &Gathered| (0..n).any(|r| g.loops[r].is_none() && g.dead.is_none_or(|d| d.robot != r));
        while awaited(g) && Clock::now() < deadline {
            if self.spec.termination.requested() {
                return Err(End::Terminated);
            }
            self.take_records(link, &mut g.tracks)?;
            self.take_status(link, &mut g.loops)?;
            let waiting: Vec<usize> =
                (0..n).filter(|&r| g.loops[r].is_none() && g.dead.is_none_or(|d| d.robot != r)).collect();
            if let Some(&r) = waiting.iter().find(|&&r| link.check_peers(&[self.members[r]]).is_err()) {
                warn!(robot = r, "robot {} is gone before reporting", sc.names[r]);
                break;
            }
            let _ = link.wait(deadline.min(Clock::now() + Duration::from_millis(5)));
        }
        self.take_records(link, &mut g.tracks)?;
        Ok(())
    }
}
