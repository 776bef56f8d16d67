//! `formation coordinator`: admits the agents (handshake), takes part in every stage for
//! Methods I and III (the λ solve; S, η, γ and (SᵀMS)⁻¹), gathers every robot's state after
//! every step (acknowledging them, which paces the agents), and writes the same
//! `trajectory.csv` and `summary.json` as `formation run`. It knows nothing of the transport
//! beyond [`CoordinatorLink`].

mod realtime;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::method::{Downlink, MethodKind, RobotKinematics, Split, Uplink};
use formation_core::metrics::MetricsAccumulator;
use formation_core::sim::{Outcome, Probe, SimCause, SimError};
use formation_core::Instant;
use formation_scenario::Scenario;
use tracing::{debug, error, info, warn};

use crate::agent::accept_seq;
use crate::{RunSpec, EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_REFUSED, EXIT_TERMINATED};
use formation_link::fault::PeerFault;
use formation_link::ids::{Member, Peer, Role, TOOL_ID};
use formation_link::protocol::agent_to_coordinator::{AgentReport, Hello, RecMsg, Status, RECORD_STATE_MAX};
use formation_link::protocol::coordinator_to_agent::{Admitted, Control, DownMsg, ACK_EVERY};
use formation_link::protocol::wire::{Codec, Sequence};
use formation_link::protocol::{check_stage, note_ignored, StageKey, PROTOCOL_VERSION};
use formation_link::transport::{CoordinatorLink, CoordinatorPlan, Evidence, Transport};
use formation_link::wait::{Polled, WaitError, Waiter};
use formation_runfiles::{
    ChoiceSummary, CoordinatorReport, HandshakeEntry, RunFailure, RunForm, RuntimeSummary, Summary,
    TrajectoryWriter,
};

/// How often the coordinator drains the step records when nothing else wakes it (records do
/// not notify).
const DRAIN_EVERY: Duration = Duration::from_millis(5);

/// How long the coordinator waits, after a fault, for the agents' reports of what they saw.
const REPORT_GRACE: Duration = Duration::from_millis(100);

/// How long the coordinator stays after its last control frame, so that every agent reads it
/// before the coordinator's endpoints go away (it leaves as soon as every agent has).
const LINGER: Duration = Duration::from_secs(2);

/// The fault to blame among the agents' reports `(reporter, step, fault)`: a robot that stopped
/// because its neighbour did reports that neighbour, which may itself have stopped for a third,
/// so the root is a robot named that reported nothing; else the first that names a robot.
fn root_fault(faults: &[(usize, u64, PeerFault)]) -> Option<&PeerFault> {
    let named = |f: &PeerFault| f.role().and_then(Role::robot);
    let reported = |r: usize| faults.iter().any(|&(who, _, _)| who == r);
    let naming = || faults.iter().map(|(_, _, f)| f).filter(|f| named(f).is_some());
    naming().find(|f| named(f).is_some_and(|r| !reported(r))).or_else(|| naming().next())
}

/// How the run ended, for the summary and the exit status.
#[derive(Debug)]
enum End {
    Completed,
    Numerical(SimError),
    /// A robot's process failed, died, stalled or broke the protocol (or the transport did).
    Peer {
        robot: Option<usize>,
        step: Option<u64>,
        message: String,
    },
    Terminated,
}

/// Runs the coordinator over `transport`; writes outputs to `out`; returns the exit status.
pub fn run<T: Transport>(transport: &T, spec: &RunSpec, out: &Path) -> Result<u8> {
    let sc = match Scenario::load_with(&spec.options.scenario, &spec.options.overrides) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let kind = spec.options.method.unwrap_or(sc.default_method);
    let (mut method, mut kin_method) = match (sc.build_split(kind), sc.build_split(kind)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let nb = sc.problem.formation.neighbours();
    let stages = method.has_coordinator();
    let plan = CoordinatorPlan {
        uplinks: stages,
        downlinks: stages,
        degrees: nb.iter().map(|v| v.len() as u32).collect(),
    };
    let me = Member::new(Role::Coordinator)?;
    let n = sc.problem.n();
    info!(run = %spec.run, method = kind.name(), robots = n, pid = std::process::id(),
        instance = format!("{:016x}", me.instance), transport = transport.name(), "coordinator starting");
    let r = transport.coordinator(&spec.run, me, &plan, |link| {
        let mut c = Coordinator::new(spec, &sc, &mut *kin_method, me);
        c.run(link, &mut *method, kind, out)
    });
    match r {
        Ok(code) => code,
        Err(e) => {
            error!("coordinator: {e}");
            Ok(EXIT_PEER)
        }
    }
}

/// The records received so far of one step: its time and each robot's state slice.
type PendingStep = (f64, Vec<Option<RecMsg>>);

/// Step records per robot, turned into samples and trajectory rows in step order.
struct Book<'a> {
    method: &'a mut dyn Split,
    probe: Probe,
    kin: Vec<RobotKinematics>,
    x: Vec<f64>,
    /// Next step to write.
    next: u64,
    /// Last step of the run.
    last: u64,
    pending: BTreeMap<u64, PendingStep>,
    /// Reciprocal condition number after the last stage of each step (Methods I and III).
    rcond: BTreeMap<u64, f64>,
}

impl<'a> Book<'a> {
    fn new(sc: &Scenario, method: &'a mut dyn Split) -> Self {
        let p = &sc.problem;
        let last = sc.sim.grid(&p.kinks()).planned_steps() as u64;
        let x = vec![0.0; method.state_len()];
        Self {
            method,
            probe: Probe::new(p),
            kin: vec![RobotKinematics::default(); p.n()],
            x,
            next: 0,
            last,
            pending: BTreeMap::new(),
            rcond: BTreeMap::new(),
        }
    }

    fn complete(&self) -> bool {
        self.next > self.last
    }

    /// Steps written so far.
    fn written(&self) -> u64 {
        self.next.saturating_sub(1)
    }

    fn insert(&mut self, robot: usize, m: &RecMsg, n: usize) -> Result<(), String> {
        let want = self.method.slice(robot).len();
        if m.len as usize != want.min(RECORD_STATE_MAX) {
            return Err(format!("a record of {} state entries, the robot has {want}", m.len));
        }
        if m.step > self.last || m.step < self.next {
            return Err(format!(
                "a record of step {} (steps {} … {} expected)",
                m.step, self.next, self.last
            ));
        }
        let entry = self.pending.entry(m.step).or_insert_with(|| (m.t, vec![None; n]));
        if entry.1[robot].is_some() {
            return Err(format!("step {} recorded twice", m.step));
        }
        if entry.0.to_bits() != m.t.to_bits() {
            return Err(format!(
                "step {} recorded at t = {} where another robot says {}",
                m.step, m.t, entry.0
            ));
        }
        entry.1[robot] = Some(*m);
        Ok(())
    }

    /// Writes every complete step in order.
    fn flush(
        &mut self,
        sc: &Scenario,
        acc: &mut MetricsAccumulator,
        traj: &mut TrajectoryWriter,
    ) -> Result<(), End> {
        let p = &sc.problem;
        while let Some((t, rows)) = self.pending.get(&self.next) {
            if rows.iter().any(Option::is_none) {
                break;
            }
            let t = *t;
            for (r, row) in rows.iter().enumerate() {
                let range = self.method.slice(r);
                let len = range.len().min(RECORD_STATE_MAX);
                if let Some(m) = row {
                    self.x[range][..len].copy_from_slice(&m.state[..len]);
                }
            }
            let at = Instant { t, step_start: t };
            let fail = |cause| End::Numerical(SimError { step: self.next as usize, t, cause });
            self.method.kinematics(p, at, &self.x, &mut self.kin).map_err(|e| fail(SimCause::Method(e)))?;
            let rcond = if self.next == 0 { None } else { self.rcond.remove(&self.next) };
            let sample = self.probe.measure(p, at, &self.kin, rcond).map_err(fail)?;
            acc.add(&sample);
            traj.write_row(t, &self.kin, sample.formation_error, sample.rcond).map_err(|e| End::Peer {
                robot: None,
                step: None,
                message: format!("{e:#}"),
            })?;
            self.pending.remove(&self.next);
            self.next += 1;
        }
        Ok(())
    }
}

struct Coordinator<'s, 'b> {
    spec: &'s RunSpec,
    sc: &'s Scenario,
    me: Member,
    codec: Codec,
    waiter: Waiter,
    book: Book<'b>,
    acc: MetricsAccumulator,
    reports: Vec<Option<AgentReport>>,
    /// The admitted member of every robot (after the handshake).
    members: Vec<Peer>,
    up: Vec<Uplink>,
    down: Vec<Downlink>,
    seq_up: Vec<Option<(u64, Sequence)>>,
    seq_rec: Vec<Option<(u64, Sequence)>>,
    seq_status: Vec<Option<(u64, Sequence)>>,
    out_down: Vec<Sequence>,
    out_ctl: Sequence,
    /// Last time each robot's records advanced (the deadline of a robot whose next record is
    /// awaited runs from here, never reset by other robots' traffic).
    progress: Vec<Clock>,
    /// What agents reported before they stopped (numerical failures, faults of peers).
    failures: Vec<(usize, u64, String)>,
    faults: Vec<(usize, u64, PeerFault)>,
    acked: u64,
    wait_s: f64,
    wait_max_s: f64,
    stage_count: u64,
    /// Which robots' uplinks the stage being gathered has (scratch of `gather`).
    have: Vec<bool>,
    frame: Vec<u8>,
    inbox: Vec<u8>,
    /// Frames that did not open (forged, corrupted, another run's), dropped.
    ignored: u64,
    /// Real time: the periodic computation of Methods I and III.
    model: Option<formation_sampled::control::CoordinatorModel>,
    /// Real time: the coordinator's events (dead robots, stale uplinks).
    rt_events: Vec<formation_sampled::control::Event>,
    /// Real time: records of each robot the transport lost (sequence gaps).
    records_lost: Vec<u64>,
}

impl<'s, 'b> Coordinator<'s, 'b> {
    fn new(spec: &'s RunSpec, sc: &'s Scenario, kin: &'b mut dyn Split, me: Member) -> Self {
        let n = sc.problem.n();
        Self {
            spec,
            sc,
            me,
            codec: Codec::new(spec.run.tag(), &spec.secret, formation_link::ids::COORDINATOR_ID, me.instance),
            waiter: Waiter::new(spec.options.wait, spec.termination.clone()),
            book: Book::new(sc, kin),
            acc: MetricsAccumulator::new(sc.sim.target_tolerance),
            reports: vec![None; n],
            members: (0..n).map(|k| Peer::any(Role::Agent(k as u32))).collect(),
            up: vec![Uplink::default(); n],
            down: vec![Downlink::default(); n],
            seq_up: vec![None; n],
            seq_rec: vec![None; n],
            seq_status: vec![None; n],
            out_down: vec![Sequence::default(); n],
            out_ctl: Sequence::default(),
            progress: vec![Clock::now(); n],
            failures: Vec::new(),
            faults: Vec::new(),
            acked: 0,
            wait_s: 0.0,
            wait_max_s: 0.0,
            stage_count: 0,
            have: vec![false; n],
            frame: Vec::with_capacity(formation_link::protocol::wire::MAX_FRAME),
            inbox: Vec::with_capacity(formation_link::protocol::wire::MAX_FRAME),
            ignored: 0,
            model: None,
            rt_events: Vec::new(),
            records_lost: vec![0; n],
        }
    }

    fn n(&self) -> usize {
        self.sc.problem.n()
    }

    fn send_control(&mut self, link: &mut dyn CoordinatorLink, c: &Control) -> Result<(), End> {
        let seq = self.out_ctl.take();
        self.codec.control(seq, c, &mut self.frame).map_err(|e| self.transport_end(e.to_string()))?;
        link.send_control(&self.frame).map_err(|e| self.transport_end(e.to_string()))
    }

    fn transport_end(&self, e: String) -> End {
        End::Peer { robot: None, step: None, message: format!("the coordinator's transport failed: {e}") }
    }

    fn run(
        &mut self,
        link: &mut dyn CoordinatorLink,
        method: &mut dyn Split,
        kind: MethodKind,
        out: &Path,
    ) -> Result<u8> {
        let hellos = match self.handshake(link, kind) {
            Ok(h) => h,
            Err(Err(reason)) => {
                error!("refusing the run: {reason}");
                let _ = self.send_control(link, &Control::Stop { ok: false, reason });
                self.linger(link, None);
                return Ok(EXIT_REFUSED);
            }
            Err(Ok(())) => {
                warn!("terminated by signal during the handshake");
                let reason = "the coordinator was terminated".to_string();
                let _ = self.send_control(link, &Control::Stop { ok: false, reason });
                return Ok(EXIT_TERMINATED);
            }
        };
        for h in &hellos {
            info!(robot = h.robot, name = %h.name, pid = h.pid, instance = format!("{:016x}", h.instance), "agent admitted");
        }
        formation_runfiles::dir::ensure(out)?;
        if self.spec.options.clock == crate::realtime::ClockMode::Realtime {
            return self.run_realtime(link, method, kind, out, &hellos);
        }
        let mut traj = TrajectoryWriter::for_problem(out, &self.sc.names, &self.sc.problem)?;
        let start = self.admit(link, &hellos);
        if let Err(e) = self.send_control(link, &start) {
            error!("cannot start the run: {e:?}");
            return Ok(EXIT_PEER);
        }
        info!("run started");
        let now = Clock::now();
        self.progress.iter_mut().for_each(|p| *p = now);
        let start = Clock::now();
        let end = match self.drive(link, method, &mut traj) {
            Ok(()) => End::Completed,
            Err(e) => e,
        };
        let wall = start.elapsed();
        let reason = match &end {
            End::Completed => "completed".to_string(),
            End::Numerical(e) => format!("numerical failure: {e}"),
            End::Peer { message, .. } => message.clone(),
            End::Terminated => "terminated by signal".to_string(),
        };
        let _ = self.send_control(link, &Control::Stop { ok: matches!(end, End::Completed), reason });
        let traj_path = traj.finish()?;
        let outcome = Outcome {
            metrics: self.acc.metrics().clone(),
            steps: self.book.written() as usize,
            error: match &end {
                End::Numerical(e) => Some(e.clone()),
                _ => None,
            },
        };
        let sc = self.sc;
        let mut summary = Summary::new(sc, kind, RunForm::MultiProcess, &outcome, wall, &traj_path);
        summary.choice = method.repicks().map(|r| ChoiceSummary::new(r, &sc.names));
        match &end {
            End::Peer { robot, step, message } => summary.fail(RunFailure {
                step: step.map(|s| s as usize),
                t: None,
                robot: robot.and_then(|r| sc.names.get(r).cloned()),
                cause: message.clone(),
                message: message.clone(),
            }),
            End::Terminated => summary.terminate(),
            End::Completed | End::Numerical(_) => {}
        }
        summary.runtime = Some(RuntimeSummary {
            run_id: self.spec.run.as_str().to_string(),
            processes: self.n() + 1,
            wait: self.spec.options.wait.to_string(),
            timeout_s: self.spec.options.timeout.as_secs_f64(),
            coordinator: CoordinatorReport {
                stages: self.stage_count,
                wait_s: self.wait_s,
                wait_max_s: self.wait_max_s,
            },
            agents: self.reports.clone(),
            handshake: hellos
                .iter()
                .map(|h| HandshakeEntry { robot: h.robot, name: h.name.clone(), pid: h.pid })
                .collect(),
        });
        summary.write(out)?;
        let code = match &end {
            End::Completed => {
                info!(steps = outcome.steps, wall_s = wall.as_secs_f64(), "run completed");
                EXIT_OK
            }
            End::Numerical(e) => {
                error!("run stopped: {e}");
                EXIT_NUMERICAL
            }
            End::Peer { message, .. } => {
                error!("run stopped: {message}");
                EXIT_PEER
            }
            End::Terminated => {
                warn!("run terminated by signal");
                EXIT_TERMINATED
            }
        };
        // The robot at fault (stuck, or gone) will not answer: nobody waits for it.
        let at_fault = match &end {
            End::Peer { robot, .. } => *robot,
            _ => None,
        };
        self.linger(link, at_fault);
        Ok(code)
    }

    /// Stays until every agent that was seen (but `skip`) has left, or [`LINGER`] has passed.
    fn linger(&mut self, link: &mut dyn CoordinatorLink, skip: Option<usize>) {
        let until = Clock::now() + LINGER;
        while Clock::now() < until {
            let left =
                self.members.iter().enumerate().all(|(r, m)| {
                    Some(r) == skip || m.instance.is_none() || link.check_peers(&[*m]).is_err()
                });
            if left {
                return;
            }
            let _ = link.wait(until.min(Clock::now() + self.waiter.check_interval()));
        }
    }

    /// Collects one hello per robot. `Err(Err(reason))` refuses the run, `Err(Ok(()))` is a
    /// termination request. A second process claiming an admitted robot is refused on its own
    /// (the run goes on without it).
    fn handshake(
        &mut self,
        link: &mut dyn CoordinatorLink,
        kind: MethodKind,
    ) -> Result<Vec<Hello>, Result<(), String>> {
        let n = self.n();
        let timeout = self.spec.options.timeout.max(Duration::from_secs(30));
        let end = Clock::now() + timeout;
        let mut got: Vec<Option<Hello>> = vec![None; n];
        while got.iter().any(Option::is_none) {
            if self.spec.termination.requested() {
                return Err(Ok(()));
            }
            while link.recv_status(&mut self.inbox).map_err(|e| Err(e.to_string()))? {
                let (h, st) = match self.codec.open_status(&self.inbox) {
                    Ok(v) => v,
                    Err(e) => {
                        note_ignored(&mut self.ignored, "status", &self.inbox, &e);
                        continue;
                    }
                };
                let Status::Hello(hello) = st else {
                    debug!(sender = h.sender, "ignored a status frame before the start");
                    continue;
                };
                let who = format!(
                    "agent for robot {} (pid {}, instance {:016x})",
                    hello.robot, hello.pid, hello.instance
                );
                if hello.robot != h.sender || hello.instance != h.instance {
                    warn!("ignored a hello whose frame says another sender: {who}");
                    continue;
                }
                let r = hello.robot as usize;
                if r >= n {
                    let reason = format!("{who}: unknown robot; the scenario has robots 0 … {}", n - 1);
                    warn!("refused {reason}");
                    let _ = self.send_control(
                        link,
                        &Control::Refused { robot: hello.robot, instance: hello.instance, reason },
                    );
                    continue;
                }
                if let Some(prev) = &got[r] {
                    if prev.instance == hello.instance {
                        // A repeated hello of the admitted process.
                        let _ = accept_seq(&mut self.seq_status[r], h.instance, h.seq);
                    } else {
                        let reason = format!("robot {r} is already run by pid {}", prev.pid);
                        warn!("refused {who}: {reason}");
                        let _ = self.send_control(
                            link,
                            &Control::Refused { robot: hello.robot, instance: hello.instance, reason },
                        );
                    }
                    continue;
                }
                if hello.protocol != PROTOCOL_VERSION {
                    return Err(Err(format!(
                        "{who} speaks protocol {}, the coordinator {PROTOCOL_VERSION}",
                        hello.protocol
                    )));
                }
                if hello.scenario_hash != self.sc.hash {
                    return Err(Err(format!(
                        "{who} loaded another scenario (hash {:016x}, coordinator {:016x} from {})",
                        hello.scenario_hash,
                        self.sc.hash,
                        self.sc.path.display()
                    )));
                }
                if hello.method != kind.name() {
                    return Err(Err(format!(
                        "{who} runs method {}, the coordinator {}",
                        hello.method,
                        kind.name()
                    )));
                }
                accept_seq(&mut self.seq_status[r], h.instance, h.seq).ok();
                self.members[r] = Peer { role: Role::Agent(hello.robot), instance: Some(hello.instance) };
                got[r] = Some(hello);
            }
            if got.iter().all(Option::is_some) {
                break;
            }
            if Clock::now() >= end {
                let missing: Vec<String> = (0..n)
                    .filter(|&r| got[r].is_none())
                    .map(|r| format!("{r} ({})", self.sc.names[r]))
                    .collect();
                return Err(Err(format!("no hello within {timeout:?} from robots {}", missing.join(", "))));
            }
            link.wait(end.min(Clock::now() + self.waiter.check_interval()))
                .map_err(|e| Err(e.to_string()))?;
        }
        Ok(got.into_iter().flatten().collect())
    }

    /// Handles every status frame waiting: reports, failures, late or duplicate hellos.
    fn drain_status(&mut self, link: &mut dyn CoordinatorLink) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_status(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, st) = match self.codec.open_status(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    note_ignored(&mut self.ignored, "status", &self.inbox, &e);
                    continue;
                }
            };
            if h.sender == TOOL_ID {
                if let Status::Request(r) = &st {
                    warn!(?r, "a tool's request is not supported by a lock-step run; ignored");
                }
                continue;
            }
            let r = h.sender as usize;
            let admitted = r < n && self.members[r].instance.is_some_and(|i| i == h.instance);
            if !admitted {
                if let Status::Hello(hello) = &st {
                    let reason = "the run has started".to_string();
                    warn!(robot = hello.robot, pid = hello.pid, "refused a late agent: {reason}");
                    let c = Control::Refused { robot: hello.robot, instance: hello.instance, reason };
                    self.send_control(link, &c)?;
                } else {
                    warn!(
                        sender = h.sender,
                        instance = format!("{:016x}", h.instance),
                        "ignored a status of a process that was not admitted"
                    );
                }
                continue;
            }
            if let Err(want) = accept_seq(&mut self.seq_status[r], h.instance, h.seq) {
                return Err(self.lost(
                    Some(r),
                    &PeerFault::Protocol {
                        role: Role::Agent(r as u32),
                        what: format!("status frame {} where {want} was next (lost or replayed)", h.seq),
                    },
                ));
            }
            match st {
                Status::Done(rep) => self.reports[r] = Some(rep),
                Status::Failed { step, t, cause, .. } => {
                    let name = &self.sc.names[r];
                    self.failures.push((
                        r,
                        step,
                        format!("robot {r} ({name}) failed at step {step}, t = {t:.6} s: {cause}"),
                    ));
                }
                Status::Peer { step, fault, .. } => self.faults.push((r, step, fault)),
                Status::Hello(_) | Status::Request(_) | Status::Measured(_) => {}
            }
        }
        if let Some((robot, step, message)) = self.failures.first().cloned() {
            return Err(End::Peer { robot: Some(robot), step: Some(step), message });
        }
        Ok(())
    }

    /// The start that admits the agents of `hellos`, after telling the transport each one's
    /// pid ([`Link::learn_pid`]); lock-step and real-time runs start alike.
    ///
    /// [`Link::learn_pid`]: formation_link::transport::Link::learn_pid
    fn admit(&self, link: &mut dyn CoordinatorLink, hellos: &[Hello]) -> Control {
        for h in hellos {
            link.learn_pid(Member { role: Role::Agent(h.robot), instance: h.instance }, h.pid);
        }
        let members =
            hellos.iter().map(|h| Admitted { robot: h.robot, instance: h.instance, pid: h.pid }).collect();
        Control::Start { members, coordinator: self.me.instance, coordinator_pid: std::process::id() }
    }

    /// "robot k (name): <what> (last complete step s, t = …)": a peer lost mid-run.
    fn lost(&self, robot: Option<usize>, fault: &PeerFault) -> End {
        let at =
            format!(" (last complete step {}, t = {:.6} s)", self.book.written(), self.acc.metrics().t_final);
        End::Peer {
            robot,
            step: Some(self.book.written() + 1),
            message: format!("{}{at}", fault.describe(&self.sc.names)),
        }
    }

    /// Decides who is at fault after a wait failed: a robot's own numerical failure first, then
    /// a dead process, then the peer the agents name (an agent that stopped because its
    /// neighbour stalled is not at fault), then whom this coordinator waited for.
    fn blame(&mut self, link: &mut dyn CoordinatorLink, e: WaitError<End>, awaited: &[usize]) -> End {
        let own = match e {
            WaitError::Terminated => return End::Terminated,
            WaitError::Poll(end) => return end,
            WaitError::Transport(t) => return self.transport_end(t.to_string()),
            WaitError::Gone(g) => PeerFault::Gone { role: g.peer.role, evidence: g.evidence },
            WaitError::Timeout { waited } => PeerFault::Stuck {
                role: awaited.first().map_or(Role::Coordinator, |&r| Role::Agent(r as u32)),
                silent: waited,
            },
        };
        self.judge(link, own, false)
    }

    /// Who is at fault, `own` being what this coordinator saw: a dead process first, then the
    /// robot the agents' reports name, then `own`. Reports get REPORT_GRACE to arrive: all of
    /// it when `gather` (a report ended the run, and the others' tell whom it names), else
    /// until the first.
    fn judge(&mut self, link: &mut dyn CoordinatorLink, own: PeerFault, gather: bool) -> End {
        // A dead agent may have said why before it exited, and agents that stop for a peer say
        // so: give their reports REPORT_GRACE to arrive (a status frame wakes this wait).
        let until = Clock::now() + REPORT_GRACE;
        loop {
            if let Err(end) = self.drain_status(link) {
                return end;
            }
            if (!gather && !self.faults.is_empty()) || Clock::now() >= until {
                break;
            }
            let _ = link.wait(until);
        }
        let n = self.n();
        let mut dead = None;
        let mut vanished = None;
        for r in 0..n {
            if let Err(g) = link.check_peers(&[self.members[r]]) {
                match g.evidence {
                    Evidence::Dead => {
                        dead.get_or_insert(r);
                    }
                    Evidence::Vanished => {
                        vanished.get_or_insert(r);
                    }
                }
            }
        }
        if let Some(r) = dead {
            return self
                .lost(Some(r), &PeerFault::Gone { role: Role::Agent(r as u32), evidence: Evidence::Dead });
        }
        if let Some(f) = root_fault(&self.faults).cloned() {
            return self.lost(f.role().and_then(Role::robot), &f);
        }
        if let Some(r) = vanished {
            // Vanished while nobody reported anything: it left on its own.
            if self.faults.iter().all(|(who, _, _)| *who != r) {
                return self.lost(
                    Some(r),
                    &PeerFault::Gone { role: Role::Agent(r as u32), evidence: Evidence::Vanished },
                );
            }
        }
        self.lost(own.role().and_then(Role::robot), &own)
    }

    /// Takes every record waiting, writes the complete steps, acknowledges them.
    fn drain_records(
        &mut self,
        link: &mut dyn CoordinatorLink,
        traj: &mut TrajectoryWriter,
    ) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_record(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, m) = match self.codec.open_record(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    note_ignored(&mut self.ignored, "rec", &self.inbox, &e);
                    continue;
                }
            };
            let r = h.sender as usize;
            if r >= n || self.members[r].instance != Some(h.instance) {
                warn!(sender = h.sender, "ignored a record of a process that was not admitted");
                continue;
            }
            let fault = |what: String| PeerFault::Protocol { role: Role::Agent(r as u32), what };
            if let Err(want) = accept_seq(&mut self.seq_rec[r], h.instance, h.seq) {
                return Err(self.lost(
                    Some(r),
                    &fault(format!("record {} where {want} was next (lost or replayed)", h.seq)),
                ));
            }
            if let Err(what) = self.book.insert(r, &m, n) {
                return Err(self.lost(Some(r), &fault(what)));
            }
            self.progress[r] = Clock::now();
        }
        self.book.flush(self.sc, &mut self.acc, traj)?;
        let written = self.book.written();
        if written >= self.acked + ACK_EVERY || (self.book.complete() && written > self.acked) {
            self.acked = written;
            self.send_control(link, &Control::Ack { step: written })?;
        }
        Ok(())
    }

    fn note_wait(&mut self, since: Clock) {
        let w = since.elapsed().as_secs_f64();
        self.wait_s += w;
        self.wait_max_s = self.wait_max_s.max(w);
    }

    /// Waits for every robot's uplink of (step, stage).
    fn gather(
        &mut self,
        link: &mut dyn CoordinatorLink,
        step: u64,
        stage: u32,
        at: Instant,
    ) -> Result<(), End> {
        let n = self.n();
        let want = StageKey { step, stage, t: at.t };
        let waited = Clock::now();
        let deadline = waited + self.spec.options.timeout;
        let names = &self.sc.names;
        let Self { codec, inbox, seq_up, members, up, waiter, ignored, have, .. } = &mut *self;
        have.iter_mut().for_each(|h| *h = false);
        let members: &[Peer] = members;
        let r = waiter.until(link, deadline, members, |link, _| {
            for j in 0..n {
                // Until robot j's uplink is in or nothing more is waiting from it.
                while !have[j] {
                    let got = link.recv_up(j as u32, inbox).map_err(|e| End::Peer {
                        robot: None,
                        step: Some(step),
                        message: format!("the coordinator's transport failed: {e}"),
                    })?;
                    if !got {
                        break;
                    }
                    let bad = |what: String| End::Peer {
                        robot: Some(j),
                        step: Some(step),
                        message: PeerFault::Protocol { role: Role::Agent(j as u32), what }.describe(names),
                    };
                    let (h, m) = match codec.open_up(inbox) {
                        Ok(v) => v,
                        Err(e) if !e.verified() => {
                            note_ignored(ignored, &format!("up/{j}"), inbox, &e);
                            continue;
                        }
                        Err(e) => return Err(bad(format!("an uplink that {e}"))),
                    };
                    if h.sender as usize != j {
                        return Err(bad(format!("an uplink of sender {} on robot {j}'s channel", h.sender)));
                    }
                    if members[j].instance.is_some_and(|i| i != h.instance) {
                        warn!(robot = j, "ignored an uplink of a process that was not admitted");
                        continue;
                    }
                    accept_seq(&mut seq_up[j], h.instance, h.seq).map_err(|w| {
                        bad(format!("uplink {} where {w} was next (lost or replayed)", h.seq))
                    })?;
                    check_stage(StageKey { step: m.step, stage: m.stage, t: m.t }, want, true)
                        .map_err(|e| bad(format!("robot {j} {e}")))?;
                    up[j] = Uplink { q: m.q, a: m.a, b: m.b };
                    have[j] = true;
                }
            }
            Ok(Polled::first_missing(have))
        });
        self.note_wait(waited);
        if let Err(e) = r {
            let awaited: Vec<usize> = (0..n).filter(|&j| !self.have[j]).collect();
            return Err(self.blame(link, e, &awaited));
        }
        Ok(())
    }

    fn drive(
        &mut self,
        link: &mut dyn CoordinatorLink,
        method: &mut dyn Split,
        traj: &mut TrajectoryWriter,
    ) -> Result<(), End> {
        let sc = self.sc;
        let p = &sc.problem;
        let n = p.n();
        let all: Vec<Peer> = self.members.clone();
        if let Err(g) = link.check_peers(&all) {
            return Err(self.blame(link, WaitError::Gone(g), &[]));
        }
        if method.has_coordinator() {
            let tab = sc.sim.integrator.tableau();
            let mut grid = sc.sim.grid(&p.kinks());
            let mut step: u64 = 0;
            while let Some((t0, t1)) = grid.next_step() {
                step += 1;
                let h = t1 - t0;
                for stage in 0..tab.stages as u32 {
                    let at = Instant { t: t0 + tab.c[stage as usize] * h, step_start: t0 };
                    self.gather(link, step, stage, at)?;
                    let r = method.coordinate(p, at, &self.up, &mut self.down);
                    if let Some(rc) = method.last_rcond() {
                        self.acc.add_rcond(rc);
                    }
                    if let Err(e) = r {
                        // The agents sent the last completed step's records before this
                        // step's uplinks: write them, so the trajectory ends where
                        // `formation run`'s does.
                        self.drain_records(link, traj)?;
                        return Err(End::Numerical(SimError {
                            step: step as usize,
                            t: t0,
                            cause: SimCause::Method(e),
                        }));
                    }
                    for r in 0..n {
                        let d = self.down[r];
                        let msg = DownMsg { step, stage, robot: r as u32, a: d.a, b: d.b };
                        let seq = self.out_down[r].take();
                        self.codec.down(seq, &msg, &mut self.frame);
                        link.send_down(r as u32, &self.frame)
                            .map_err(|e| self.transport_end(e.to_string()))?;
                    }
                    self.stage_count += 1;
                }
                if let Some(rc) = method.last_rcond() {
                    self.book.rcond.insert(step, rc);
                }
                self.drain_records(link, traj)?;
                self.drain_status(link)?;
                self.waiter.checkpoint(link, &all).map_err(|e| self.blame(link, e.lift(), &[]))?;
            }
        }
        // Remaining records and the agents' reports.
        while !(self.book.complete() && self.reports.iter().all(Option::is_some)) {
            let waited = Clock::now();
            self.drain_records(link, traj)?;
            self.drain_status(link)?;
            if self.book.complete() && self.reports.iter().all(Option::is_some) {
                break;
            }
            // An agent stopped for a peer and said so: the run cannot go on. End now rather than
            // at this coordinator's own deadline (COORDINATOR_GRACE later, under Method II).
            if let Some((_, _, f)) = self.faults.first().cloned() {
                self.drain_records(link, traj)?;
                return Err(self.judge(link, f, true));
            }
            // Robots whose next record (or final report) is awaited, each with its own deadline.
            let next = self.book.next;
            let awaited: Vec<usize> = (0..n)
                .filter(|&r| {
                    let pending = self.book.pending.get(&next).is_none_or(|(_, rows)| rows[r].is_none());
                    (!self.book.complete() && pending) || (self.book.complete() && self.reports[r].is_none())
                })
                .collect();
            // Under Method II the agents wait for each other: a stuck robot's neighbours see it
            // first (after the timeout) and say so; the coordinator, which sees everyone fall
            // silent, waits COORDINATOR_GRACE longer so that their reports name the robot.
            // Otherwise (free, and the tail of I and III) only the coordinator can tell.
            let coupled = !method.has_coordinator() && !p.formation.is_empty();
            let limit = if coupled {
                self.spec.options.timeout + crate::COORDINATOR_GRACE
            } else {
                self.spec.options.timeout
            };
            let deadline = awaited.iter().map(|&r| self.progress[r] + limit).min().unwrap_or(waited + limit);
            let peers: Vec<Peer> = awaited.iter().map(|&r| self.members[r]).collect();
            if Clock::now() >= deadline {
                let stuck: Vec<usize> =
                    awaited.iter().copied().filter(|&r| self.progress[r] + limit <= Clock::now()).collect();
                let silent = stuck.first().map_or(limit, |&r| self.progress[r].elapsed());

                return Err(self.blame(link, WaitError::Timeout { waited: silent }, &stuck));
            }
            // Records do not wake the coordinator (one wake-up per record would cost n per
            // step): it drains them every DRAIN_EVERY, or sooner when a status arrives.
            if let Err(e) = self.waiter.checkpoint(link, &peers) {
                return Err(self.blame(link, e.lift(), &awaited));
            }
            if let Err(e) = link.wait(deadline.min(Clock::now() + DRAIN_EVERY)) {
                return Err(self.transport_end(e.to_string()));
            }
            self.note_wait(waited);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stuck(r: u32) -> PeerFault {
        PeerFault::Stuck { role: Role::Agent(r), silent: Duration::from_secs(2) }
    }

    #[test]
    fn the_root_of_a_chain_of_reports_is_the_robot_that_reported_nothing() {
        // A (0) stopped for C (2), C for B (1): B is the one stuck, in either order of arrival.
        let chain = [(0, 7, stuck(2)), (2, 7, stuck(1))];
        assert_eq!(root_fault(&chain), Some(&stuck(1)));
        let reversed = [(2, 7, stuck(1)), (0, 7, stuck(2))];
        assert_eq!(root_fault(&reversed), Some(&stuck(1)));
        // Two robots blaming each other (both reported): the first report that names one.
        let mutual = [(0, 7, stuck(1)), (1, 7, stuck(0))];
        assert_eq!(root_fault(&mutual), Some(&stuck(1)));
        // A report naming the coordinator names no robot.
        let coord = [(0, 7, PeerFault::Stuck { role: Role::Coordinator, silent: Duration::from_secs(2) })];
        assert_eq!(root_fault(&coord), None);
        assert_eq!(root_fault(&[]), None);
    }
}
