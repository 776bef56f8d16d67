//! The agent under `--clock realtime`: its robot's controller on CLOCK_MONOTONIC at absolute
//! instants `epoch + φ + k h` (no drift whatever an instant costs), never blocking on a peer.
//!
//! At each instant it takes whatever has arrived (its neighbours' timestamped states under
//! Method II, the coordinator's force commands under I and III) into its network [`Slot`]s,
//! integrates its plant to the instant and runs the same [`RobotLoop`] as the sampled model:
//! the command from its own state and the newest data it holds, held until its next instant.
//! It publishes its state (stamped with the instant) to whoever reads it and to the
//! coordinator's record, and at the end reports what its loop and links measured.
//!
//! [`Slot`]: formation_sampled::network::Slot

use std::time::{Duration, Instant as Clock};

use formation_core::method::Uplink;
use formation_core::sim::check_slice;
use formation_core::Vec2;
use formation_scenario::comm::NS;
use formation_scenario::Scenario;
use tracing::{info, warn};

use super::{accept_seq, Agent, Stop};
use crate::realtime::clock::{now_ns, sleep_until, Schedule};
use crate::realtime::steer::retarget;
use formation_link::fault::PeerFault;
use formation_link::ids::Role;
use formation_link::protocol::agent_to_agent::UpMsg;
use formation_link::protocol::agent_to_coordinator::{LoopReport, RecMsg, Status};
use formation_link::protocol::coordinator_to_agent::Control;
use formation_link::protocol::wire::Sequence;
use formation_link::transport::AgentLink;
use formation_runfiles::CommEvent;
use formation_sampled::control::{Event, ForceMsg, Start};
use formation_sampled::network::Held;
use formation_sampled::resample::state_of;
use formation_sampled::robot::{RobotLoop, Tick};

/// How often a real-time process checks that the coordinator is still there.
pub(crate) const PEER_CHECK_EVERY: Duration = Duration::from_millis(100);

/// Accepts `seq` from `instance` on a real-time channel, where a receive buffer may be
/// overwritten (a fast sender, a slow reader): a forward gap is the count of frames the
/// transport lost (`Ok(gap)`); going back is a replay (`Err(expected)`).
pub(crate) fn accept_gap(slot: &mut Option<(u64, Sequence)>, instance: u64, seq: u64) -> Result<u64, u64> {
    match accept_seq(slot, instance, seq) {
        Ok(()) => Ok(0),
        Err(want) if seq > want => {
            *slot = Some((instance, Sequence::starting_at(seq + 1)));
            Ok(seq - want)
        }
        Err(want) => Err(want),
    }
}

impl Agent<'_> {
    /// This robot's plant and controller at the start (built before the handshake, so that
    /// nothing heavy runs between the coordinator's start and its epoch).
    pub(super) fn prepare_realtime(&self, sc: &Scenario) -> Result<RobotLoop, String> {
        let kind = self.spec.options.method.unwrap_or(sc.default_method);
        let start = Start::new(sc, kind).map_err(|e| e.to_string())?;
        Ok(RobotLoop::new(sc, kind, &sc.comm, self.robot, &start))
    }

    /// The real-time run of this robot, from the coordinator's epoch to the end; reports what
    /// it measured.
    pub(super) fn realtime(
        &mut self,
        link: &mut dyn AgentLink,
        sc: &Scenario,
        mut robot: RobotLoop,
    ) -> Result<(), Stop> {
        let comm = &sc.comm;
        let r = self.robot;
        let mut p = sc.problem.clone();
        let epoch = self.await_epoch(link)?;
        // Whatever the first liveness check costs (a listing of the run's nodes if the
        // coordinator's pid is not known), before the epoch rather than at its first instant.
        link.check_peers(&[self.coordinator])
            .map_err(|g| PeerFault::Gone { role: Role::Coordinator, evidence: g.evidence })?;
        let timing = comm.robots[r];
        let t0 = sc.sim.t0;
        let run_time = |now: u64| t0 + now.saturating_sub(epoch) as f64 / NS;
        let mut sched = Schedule::new(epoch, timing.phase_ns, timing.period_ns);
        info!(period_s = timing.period(), phase_s = timing.phase(), "real-time loop starting");
        let mut end_t = sc.sim.t_final;
        let mut steer: Option<([f64; 2], f64)> = None;
        let mut events: Vec<Event> = Vec::new();
        let mut kept: Vec<CommEvent> = Vec::new();
        let mut events_total = 0usize;
        let mut last_check = Clock::now();
        let mut t;
        let start_wall = Clock::now();
        loop {
            loop {
                if self.spec.termination.requested() {
                    return Err(Stop::Terminated);
                }
                let due = sched.deadline();
                if now_ns() >= due {
                    break;
                }
                sleep_until(due);
            }
            let now = now_ns();
            sched.start(now, &mut robot.ctrl.stats);
            t = run_time(now);
            self.take_inputs(link, &mut robot)?;
            while let Some(c) = self.next_control(link)? {
                match c {
                    Control::Stop { ok, reason } => return Err(Stop::Told { ok, reason }),
                    Control::Halt { robot: dead, t: when } => {
                        robot.ctrl.halt();
                        warn!(
                            t = when,
                            "robot {} taken for dead by the coordinator; braking to rest",
                            sc.names.get(dead as usize).map_or("?", String::as_str)
                        );
                    }
                    Control::End { t: e } => end_t = end_t.min(e),
                    Control::Steer { target, from_t } => steer = Some((target, from_t)),
                    _ => {}
                }
            }
            if let Some((q, from)) = steer.filter(|&(_, from)| t >= from) {
                match retarget(&mut p, Vec2::new(q[0], q[1])) {
                    Ok(()) => info!(t, from, x = q[0], y = q[1], "target moved"),
                    Err(e) => warn!("cannot move the target: {e}"),
                }
                steer = None;
            }
            robot.plant.advance(t);
            check_slice(r, robot.plant.state(), sc.sim.divergence_limit).map_err(|c| Stop::Numerical {
                step: robot.ctrl.stats.ticks,
                t,
                cause: c.to_string(),
            })?;
            let tick = robot.ctrl.stats.ticks;
            let numerical = |e: formation_core::method::MethodError| Stop::Numerical {
                step: tick,
                t,
                cause: e.to_string(),
            };
            match robot.instant(&p, &*self.method, t, &mut events).map_err(numerical)? {
                Tick::Ran(up) => {
                    if let Some(up) = up {
                        let msg = UpMsg { step: tick, stage: 0, t, q: up.q, a: up.a, b: up.b };
                        let seq = self.out_up.take();
                        self.codec.up(seq, &msg, &mut self.frame);
                        link.send_up(&self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
                        self.report.sent += 1;
                    }
                    let (state, len) = state_of(&robot.plant.kinematics());
                    let msg = RecMsg { step: tick, t, len: len as u32, state };
                    let seq = self.out_rec.take();
                    self.codec.record(seq, &msg, &mut self.frame);
                    link.send_record(&self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
                    self.report.sent += 1;
                    self.report.steps += 1;
                }
                Tick::Died | Tick::Dead => {}
            }
            for e in events.drain(..) {
                warn!(t = e.t, "{}", e.what);
                events_total += 1;
                if kept.len() < 8 {
                    kept.push(CommEvent { t: e.t, who: sc.names[r].clone(), what: e.what });
                }
            }
            sched.finish(now_ns(), &mut robot.ctrl.stats);
            if last_check.elapsed() >= PEER_CHECK_EVERY {
                last_check = Clock::now();
                link.check_peers(&[self.coordinator])
                    .map_err(|g| PeerFault::Gone { role: Role::Coordinator, evidence: g.evidence })?;
            }
            // The last instant is the first at or after the end, so that the coordinator holds
            // every robot's state up to the end.
            if t >= end_t {
                break;
            }
        }
        robot.ctrl.finish(t);
        self.report.wall_s = start_wall.elapsed().as_secs_f64();
        let s = &robot.ctrl.stats;
        info!(
            ticks = s.ticks,
            misses = s.misses,
            jitter_p50_s = s.jitter.quantile(0.5),
            jitter_p99_s = s.jitter.quantile(0.99),
            jitter_max_s = s.jitter.percentiles().max,
            stale_s = s.stale_s,
            "real-time loop done"
        );
        let (loop_entry, links) = formation_sampled::robot_entries(&robot.ctrl, comm, &sc.names);
        for l in &links {
            info!(from = %l.from, lost = l.lost, overwritten = l.overwritten, late = l.late,
                age_p50_s = l.age_s.p50, age_p99_s = l.age_s.p99, age_max_s = l.age_s.max, "link");
        }
        let mut rep =
            LoopReport { report: self.report.clone(), robot: loop_entry, links, events: kept, events_total };
        // The report must fit in one frame: drop events, then links, until it does.
        loop {
            match self.codec.status(0, &Status::Measured(rep.clone()), &mut self.frame) {
                Ok(()) => break,
                Err(_) if !rep.events.is_empty() => {
                    rep.events.pop();
                }
                Err(_) if !rep.links.is_empty() => {
                    rep.links.pop();
                }
                Err(e) => return Err(Stop::Peer(PeerFault::Transport(e.to_string()))),
            }
        }
        self.send_status(link, &Status::Measured(rep))?;
        Ok(())
    }

    /// Waits for the coordinator's epoch (sent right after the start).
    fn await_epoch(&mut self, link: &mut dyn AgentLink) -> Result<u64, Stop> {
        let deadline = self.coordinator_deadline();
        loop {
            while let Some(c) = self.next_control(link)? {
                match c {
                    Control::Epoch { epoch_ns } => return Ok(epoch_ns),
                    Control::Stop { ok, reason } => return Err(Stop::Told { ok, reason }),
                    _ => {}
                }
            }
            if self.spec.termination.requested() {
                return Err(Stop::Terminated);
            }
            if Clock::now() >= deadline {
                return Err(Stop::Peer(PeerFault::Stuck {
                    role: Role::Coordinator,
                    silent: self.spec.options.timeout + crate::COORDINATOR_GRACE,
                }));
            }
            link.wait(deadline.min(Clock::now() + Duration::from_millis(20)))
                .map_err(|e| PeerFault::Transport(e.to_string()))?;
        }
    }

    /// Takes every frame that has arrived into the controller's slots (non-blocking).
    fn take_inputs(&mut self, link: &mut dyn AgentLink, robot: &mut RobotLoop) -> Result<(), Stop> {
        let tr =
            |e: formation_link::transport::TransportError| Stop::Peer(PeerFault::Transport(e.to_string()));
        for i in 0..self.neighbours.len() {
            let j = self.neighbours[i];
            while link.recv_up(i, &mut self.inbox).map_err(tr)? {
                let (h, m) = match self.codec.open_up(&self.inbox) {
                    Ok(v) => v,
                    Err(e) => {
                        formation_link::protocol::note_ignored(
                            &mut self.report.skipped,
                            &format!("up/{j}"),
                            &self.inbox,
                            &e,
                        );
                        continue;
                    }
                };
                let fault = |what: String| Stop::Peer(PeerFault::Protocol { role: Role::Agent(j), what });
                if h.sender != j {
                    return Err(fault(format!("an uplink of sender {} on robot {j}'s channel", h.sender)));
                }
                if self.neighbour_peers[i].instance.is_some_and(|inst| inst != h.instance) {
                    self.report.skipped += 1;
                    continue;
                }
                let gap = accept_gap(&mut self.seq_up[i], h.instance, h.seq)
                    .map_err(|want| fault(format!("uplink {} where {want} was next (replayed)", h.seq)))?;
                let slot = &mut robot.ctrl.up_slots[i];
                slot.overwritten(gap);
                slot.receive(Held { t: m.t, msg: Uplink { q: m.q, a: m.a, b: m.b } });
                self.report.received += 1;
            }
        }
        if robot.ctrl.down_slot.is_some() {
            while link.recv_down(&mut self.inbox).map_err(tr)? {
                let (h, m) = match self.codec.open_force(&self.inbox) {
                    Ok(v) => v,
                    Err(e) => {
                        formation_link::protocol::note_ignored(
                            &mut self.report.skipped,
                            "down",
                            &self.inbox,
                            &e,
                        );
                        continue;
                    }
                };
                let fault = |what: String| Stop::Peer(PeerFault::Protocol { role: Role::Coordinator, what });
                if h.sender != formation_link::ids::COORDINATOR_ID || m.robot as usize != self.robot {
                    return Err(fault(format!(
                        "a force command for robot {} from sender {}",
                        m.robot, h.sender
                    )));
                }
                if self.coordinator.instance.is_some_and(|inst| inst != h.instance) {
                    self.report.skipped += 1;
                    continue;
                }
                let gap = accept_gap(&mut self.seq_down, h.instance, h.seq).map_err(|want| {
                    fault(format!("force command {} where {want} was next (replayed)", h.seq))
                })?;
                if let Some(slot) = robot.ctrl.down_slot.as_mut() {
                    slot.overwritten(gap);
                    slot.receive(Held { t: m.t, msg: ForceMsg { t_data: m.t_data, g: m.g } });
                }
                self.report.received += 1;
            }
        }
        Ok(())
    }
}
