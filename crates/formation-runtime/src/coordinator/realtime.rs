//! The coordinator under `--clock realtime`: it fixes the run's epoch on CLOCK_MONOTONIC, then
//! runs its own loop at its period (`[control] coordinator`) without ever waiting for a robot:
//! it takes the states that have arrived, under Methods I and III computes every robot's
//! constraint force from the newest states it holds (the sampled model's
//! [`CoordinatorModel`]) and sends it, records every robot's timestamped states, reads
//! `formation steer`'s mailbox, and takes a robot that sent nothing for 2 × max_age for dead
//! (every robot then brakes; the run ends failed, naming it, once the others are at rest or the
//! bound passes). At the end it resamples the states on the scenario's output grid and writes
//! the trajectory a lock-step run writes, and summary.json with the `comm` section.

use std::path::Path;
use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::method::{MethodKind, RobotKinematics, Split, Uplink};
use formation_core::metrics::MetricsAccumulator;
use formation_core::motion::Motion;
use formation_core::sim::{Outcome, Probe, SimCause, SimError};
use formation_core::{Instant, Vec2};
use formation_scenario::comm::NS;
use tracing::{error, info, warn};

use super::{Coordinator, End};
use crate::agent::realtime::accept_gap;
use crate::fault::PeerFault;
use crate::ids::Role;
use crate::output::{
    CoordinatorReport, HandshakeEntry, LinkComm, RobotComm, RunFailure, RunForm, RuntimeSummary, Summary,
    TrajectoryWriter,
};
use crate::protocol::agent_to_coordinator::{Hello, LoopReport, Status};
use crate::protocol::control::Request;
use crate::protocol::coordinator_to_agent::{Control, ForceFrame};
use crate::realtime::clock::{now_ns, sleep_until, Schedule};
use crate::realtime::control::{CoordinatorModel, Event, Plant, Start};
use crate::realtime::network::Held;
use crate::realtime::resample::{kinematics_of, Track};
use crate::realtime::sampled::{output_grid, rest_bound, Dead, REST_SPEED};
use crate::realtime::stats::LoopStats;
use crate::realtime::steer::{retarget, Mailbox, MAILBOX_EVERY};
use crate::realtime::{coordinator_entries, summary_of, Books};
use crate::transport::CoordinatorLink;
use crate::{EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_TERMINATED};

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

impl Coordinator<'_, '_> {
    /// Runs a real-time run from the start to its outputs; returns the exit status.
    pub(super) fn run_realtime(
        &mut self,
        link: &mut dyn CoordinatorLink,
        method: &mut dyn Split,
        kind: MethodKind,
        out: &Path,
        hellos: &[Hello],
    ) -> Result<u8> {
        let sc = self.sc;
        let p = &sc.problem;
        let n = p.n();
        let mut traj = TrajectoryWriter::steerable(out, &sc.names, p)?;
        // Everything the loop needs is built before the epoch is set.
        let g = match self.prepare_realtime(method, kind) {
            Ok(g) => g,
            Err(e) => {
                error!("cannot start the run: {e}");
                let _ = self.send_control(link, &Control::Stop { ok: false, reason: e });
                return Ok(EXIT_PEER);
            }
        };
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
        let gathered = self.realtime_loop(link, method, epoch, &mut mailbox, g);
        let (g, end) = match gathered {
            Ok(g) => (Some(g), None),
            Err(e) => (None, Some(e)),
        };
        let wall = wall.elapsed();
        mailbox.remove();
        let Some(g) = g else {
            let end = end.unwrap_or(End::Terminated);
            let reason = match &end {
                End::Peer { message, .. } => message.clone(),
                End::Numerical(e) => format!("numerical failure: {e}"),
                _ => "terminated".into(),
            };
            let _ = self.send_control(link, &Control::Stop { ok: false, reason: reason.clone() });
            let path = traj.finish()?;
            let outcome = Outcome { metrics: self.acc.metrics().clone(), steps: 0, error: None };
            let mut summary = Summary::new(sc, kind, RunForm::Realtime, &outcome, wall, &path);
            let code = match end {
                End::Terminated => {
                    summary.terminate();
                    EXIT_TERMINATED
                }
                End::Numerical(e) => {
                    summary.fail(RunFailure {
                        step: Some(e.step),
                        t: Some(e.t),
                        robot: e.cause.robot().and_then(|r| sc.names.get(r).cloned()),
                        cause: e.cause.to_string(),
                        message: reason,
                    });
                    EXIT_NUMERICAL
                }
                End::Peer { robot, .. } => {
                    summary.fail(RunFailure {
                        step: None,
                        t: None,
                        robot: robot.and_then(|r| sc.names.get(r).cloned()),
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
            return Ok(code);
        };
        // The trajectory on the output grid, as a lock-step run writes it.
        let (mut outcome, steers_applied) = self.resampled(&g, &mut traj)?;
        if outcome.error.is_none() {
            outcome.error = g.failure.clone();
        }
        let path = traj.finish()?;
        let mut summary = Summary::new(sc, kind, RunForm::Realtime, &outcome, wall, &path);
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
            timeout_s: self.spec.timeout.as_secs_f64(),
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
        mut g: Gathered,
    ) -> Result<Gathered, End> {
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
                    self.acc.add_rcond(rc);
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
        let deadline = Clock::now() + self.spec.timeout;
        let awaited =
            |g: &Gathered| (0..n).any(|r| g.loops[r].is_none() && g.dead.is_none_or(|d| d.robot != r));
        while awaited(&g) && Clock::now() < deadline {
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
        Ok(g)
    }

    /// Writes the resampled trajectory; returns the outcome and the steering changes applied.
    fn resampled(&mut self, g: &Gathered, traj: &mut TrajectoryWriter) -> Result<(Outcome, Vec<Steered>)> {
        let sc = self.sc;
        let n = sc.problem.n();
        let mut p = sc.problem.clone();
        let mut probe = Probe::new(&p);
        let mut acc = MetricsAccumulator::new(sc.sim.target_tolerance);
        // rcond is only known from the coordinator's ticks.
        for &(_, rc) in &g.rconds {
            acc.add_rcond(rc);
        }
        let mut tracks = g.tracks.clone();
        let last = (0..n)
            .filter(|&r| g.dead.is_none_or(|d| d.robot != r))
            .map(|r| tracks[r].last_time())
            .fold(g.end_t, f64::min);
        let mut kin = vec![RobotKinematics::default(); n];
        let mut rows = 0usize;
        let mut error = None;
        let (mut rc_i, mut st_i) = (0usize, 0usize);
        let mut rcond = None;
        let mut applied = Vec::new();
        for (t, _) in output_grid(sc) {
            if t > last + 1e-12 {
                break;
            }
            while st_i < g.steers.len() && g.steers[st_i].0 <= t {
                let q = g.steers[st_i].1;
                let _ = retarget(&mut p, Vec2::new(q[0], q[1]));
                traj.set_target(Motion::Fixed(Vec2::new(q[0], q[1])));
                applied.push(g.steers[st_i]);
                st_i += 1;
            }
            while rc_i < g.rconds.len() && g.rconds[rc_i].0 <= t {
                rcond = Some(g.rconds[rc_i].1);
                rc_i += 1;
            }
            for (k, tr) in kin.iter_mut().zip(tracks.iter_mut()) {
                *k = tr.at(t);
            }
            let rc = if rows == 0 { None } else { rcond };
            match probe.measure(&p, Instant::at(t), &kin, rc) {
                Ok(s) => {
                    acc.add(&s);
                    traj.write_row(t, &kin, s.formation_error, s.rcond)?;
                }
                Err(cause) => {
                    error = Some(SimError { step: rows.max(1), t, cause });
                    break;
                }
            }
            rows += 1;
        }
        Ok((Outcome { metrics: acc.metrics().clone(), steps: rows.saturating_sub(1), error }, applied))
    }

    /// Every record that has arrived, into the robots' tracks.
    fn take_records(&mut self, link: &mut dyn CoordinatorLink, tracks: &mut [Track]) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_record(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, m) = match self.codec.open_record(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    crate::protocol::note_ignored(&mut self.ignored, "rec", &self.inbox, &e);
                    continue;
                }
            };
            let r = h.sender as usize;
            if r >= n || self.members[r].instance != Some(h.instance) {
                continue;
            }
            let bad = |what: String| End::Peer {
                robot: Some(r),
                step: None,
                message: PeerFault::Protocol { role: Role::Agent(r as u32), what }.describe(&self.sc.names),
            };
            let gap = accept_gap(&mut self.seq_rec[r], h.instance, h.seq)
                .map_err(|want| bad(format!("record {} where {want} was next (replayed)", h.seq)))?;
            self.records_lost[r] += gap;
            tracks[r].push(m.t, kinematics_of(&m.state[..(m.len as usize).min(m.state.len())]));
        }
    }

    /// Every uplink that has arrived (Methods I and III), into the model's slots.
    fn take_uplinks(&mut self, link: &mut dyn CoordinatorLink) -> Result<(), End> {
        let n = self.n();
        let Some(model) = self.model.as_mut() else { return Ok(()) };
        for j in 0..n {
            loop {
                match link.recv_up(j as u32, &mut self.inbox) {
                    Ok(true) => {}
                    Ok(false) => break,
                    Err(e) => {
                        return Err(End::Peer {
                            robot: None,
                            step: None,
                            message: format!("the coordinator's transport failed: {e}"),
                        })
                    }
                }
                let (h, m) = match self.codec.open_up(&self.inbox) {
                    Ok(v) => v,
                    Err(e) => {
                        crate::protocol::note_ignored(&mut self.ignored, "up", &self.inbox, &e);
                        continue;
                    }
                };
                if h.sender as usize != j || self.members[j].instance != Some(h.instance) {
                    continue;
                }
                let names = &self.sc.names;
                let gap = accept_gap(&mut self.seq_up[j], h.instance, h.seq).map_err(|want| End::Peer {
                    robot: Some(j),
                    step: None,
                    message: PeerFault::Protocol {
                        role: Role::Agent(j as u32),
                        what: format!("uplink {} where {want} was next (replayed)", h.seq),
                    }
                    .describe(names),
                })?;
                let slot = &mut model.slots[j];
                slot.overwritten(gap);
                slot.receive(Held { t: m.t, msg: Uplink { q: m.q, a: m.a, b: m.b } });
            }
        }
        Ok(())
    }

    /// Status frames: the agents' final reports and failures; late hellos are refused.
    fn take_status(
        &mut self,
        link: &mut dyn CoordinatorLink,
        loops: &mut [Option<LoopReport>],
    ) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_status(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, st) = match self.codec.open_status(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    crate::protocol::note_ignored(&mut self.ignored, "status", &self.inbox, &e);
                    continue;
                }
            };
            let r = h.sender as usize;
            if r >= n || self.members[r].instance != Some(h.instance) {
                if let Status::Hello(hello) = &st {
                    let reason = "the run has started".to_string();
                    let c = Control::Refused { robot: hello.robot, instance: hello.instance, reason };
                    self.send_control(link, &c)?;
                }
                continue;
            }
            let _ = accept_gap(&mut self.seq_status[r], h.instance, h.seq);
            match st {
                Status::Measured(rep) => loops[r] = Some(rep),
                Status::Done(rep) => self.reports[r] = Some(rep),
                Status::Failed { step, t, cause, .. } => {
                    let name = &self.sc.names[r];
                    self.failures.push((
                        r,
                        step,
                        format!("robot {r} ({name}) failed at its instant {step}, t = {t:.6} s: {cause}"),
                    ));
                }
                Status::Peer { step, fault, .. } => self.faults.push((r, step, fault)),
                Status::Hello(_) | Status::Request(_) => {}
            }
        }
    }
}
