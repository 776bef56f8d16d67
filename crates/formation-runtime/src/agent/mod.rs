//! `formation agent`: one robot's process. It integrates its own state slice with the core's
//! stepper, evaluates its own potential gradient, and exchanges one frame per stage: its uplink,
//! and its neighbours' uplinks (Method II) or its downlink (Methods I and III). It knows nothing
//! of the transport beyond [`AgentLink`].

pub(crate) mod realtime;

use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::integrate::Stepper;
use formation_core::method::{Downlink, MethodError, Split, Uplink};
use formation_core::sim::check_slice;
use formation_core::Instant;
use formation_scenario::Scenario;
use tracing::{debug, error, info, warn};

use crate::{RunSpec, EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_REFUSED, EXIT_TERMINATED};
use formation_link::fault::PeerFault;
use formation_link::ids::{Member, Peer, Role};
use formation_link::protocol::agent_to_agent::UpMsg;
use formation_link::protocol::agent_to_coordinator::{AgentReport, Hello, RecMsg, Status, RECORD_STATE_MAX};
use formation_link::protocol::coordinator_to_agent::{Control, RECORD_WINDOW};
use formation_link::protocol::wire::{Codec, Sequence};
use formation_link::protocol::{check_stage, note_ignored, StageKey, PROTOCOL_VERSION};
use formation_link::transport::{AgentLink, AgentPlan, Inputs, Transport};
use formation_link::wait::{Polled, WaitError, Waiter};

/// How often an agent repeats its hello until the coordinator answers.
const HELLO_EVERY: Duration = Duration::from_millis(200);

/// Why an agent stops early.
#[derive(Debug)]
enum Stop {
    /// A numerical failure of this robot (reported to the coordinator).
    Numerical { step: u64, t: f64, cause: String },
    /// The coordinator said stop.
    Told { ok: bool, reason: String },
    /// The coordinator did not admit this process.
    Refused(String),
    /// A peer died, stalled or broke the protocol.
    Peer(PeerFault),
    /// SIGINT/SIGTERM.
    Terminated,
}

impl Stop {
    fn from_wait<E: Into<Stop>>(e: WaitError<E>, awaited: &[Peer], timeout: Duration) -> Stop {
        match e {
            WaitError::Terminated => Stop::Terminated,
            WaitError::Timeout { waited } => Stop::Peer(PeerFault::Stuck {
                role: awaited.first().map_or(Role::Coordinator, |p| p.role),
                silent: waited.max(timeout),
            }),
            WaitError::Gone(g) => Stop::Peer(PeerFault::Gone { role: g.peer.role, evidence: g.evidence }),
            WaitError::Transport(e) => Stop::Peer(PeerFault::Transport(e.to_string())),
            WaitError::Poll(e) => e.into(),
        }
    }
}

impl From<PeerFault> for Stop {
    fn from(f: PeerFault) -> Self {
        Stop::Peer(f)
    }
}

/// Runs robot `robot` of the run over `transport`; returns the process exit status.
pub fn run<T: Transport>(transport: &T, spec: &RunSpec, robot: usize) -> Result<u8> {
    let sc = match Scenario::load_with(&spec.options.scenario, &spec.options.overrides) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let kind = spec.options.method.unwrap_or(sc.default_method);
    let n = sc.problem.n();
    if robot >= n {
        error!("robot {robot} does not exist: {} has {n} robots (0 … {})", sc.path.display(), n - 1);
        return Ok(EXIT_REFUSED);
    }
    let mut method = match sc.build_split(kind) {
        Ok(m) => m,
        Err(e) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let nb = sc.problem.formation.neighbours();
    let peers_needed = !method.has_coordinator() && !sc.problem.formation.is_empty();
    let plan = AgentPlan {
        robot: robot as u32,
        neighbours: if peers_needed { nb[robot].iter().map(|&j| j as u32).collect() } else { vec![] },
        downlink: method.has_coordinator(),
        degrees: nb.iter().map(|v| v.len() as u32).collect(),
    };
    let me = Member::new(Role::Agent(robot as u32))?;
    let name = sc.names[robot].clone();
    info!(robot, name = %name, method = kind.name(), pid = std::process::id(), run = %spec.run,
        instance = format!("{:016x}", me.instance), transport = transport.name(), "agent starting");
    let outcome = transport.agent(&spec.run, me, &plan, |link| {
        let mut agent = Agent::new(spec, &sc, &mut *method, robot, me, plan.neighbours.clone());
        agent.run(link, &sc, kind.name())
    });
    match outcome {
        Ok(code) => Ok(code),
        Err(e) => {
            error!("robot {robot} ({name}): {e}");
            Ok(EXIT_PEER)
        }
    }
}

struct Agent<'a> {
    spec: &'a RunSpec,
    method: &'a mut dyn Split,
    robot: usize,
    me: Member,
    codec: Codec,
    waiter: Waiter,
    local: Vec<f64>,
    up: Vec<Uplink>,
    /// Constraint neighbours whose uplinks it reads (Method II), in link order.
    neighbours: Vec<u32>,
    /// Which of them delivered the stage being evaluated.
    have: Vec<bool>,
    /// Incoming sequence per neighbour, and of the coordinator's downlink and control frames.
    seq_up: Vec<Option<(u64, Sequence)>>,
    seq_down: Option<(u64, Sequence)>,
    seq_ctl: Option<(u64, Sequence)>,
    /// Outgoing sequences.
    out_up: Sequence,
    out_rec: Sequence,
    out_status: Sequence,
    /// The admitted members of the run, once started.
    coordinator: Peer,
    neighbour_peers: Vec<Peer>,
    /// The neighbours and the coordinator, as admitted (`peers()`, set when stepping
    /// starts): the peers a Method II stage waits on.
    awaited: Vec<Peer>,
    acked: u64,
    report: AgentReport,
    frame: Vec<u8>,
    inbox: Vec<u8>,
    step: u64,
}

impl<'a> Agent<'a> {
    fn new(
        spec: &'a RunSpec,
        sc: &Scenario,
        method: &'a mut dyn Split,
        robot: usize,
        me: Member,
        neighbours: Vec<u32>,
    ) -> Self {
        let p = &sc.problem;
        let n = p.n();
        let mut full = vec![0.0; method.state_len()];
        // init_state of every method only lays out positions and velocities; it cannot fail
        // for a validated scenario, and a failure would show in the first stage anyway.
        let _ = method.init_state(p, Instant::at(sc.sim.t0), &sc.init, &mut full);
        let local = full[method.slice(robot)].to_vec();
        let k = neighbours.len();
        Self {
            spec,
            method,
            robot,
            me,
            codec: Codec::new(spec.run.tag(), &spec.secret, robot as u32, me.instance),
            waiter: Waiter::new(spec.options.wait, spec.termination.clone()),
            local,
            up: vec![Uplink::default(); n],
            neighbour_peers: neighbours.iter().map(|&j| Peer::any(Role::Agent(j))).collect(),
            awaited: Vec::new(),
            neighbours,
            have: vec![false; k],
            seq_up: vec![None; k],
            seq_down: None,
            seq_ctl: None,
            out_up: Sequence::default(),
            out_rec: Sequence::default(),
            out_status: Sequence::default(),
            coordinator: Peer::any(Role::Coordinator),
            acked: 0,
            report: AgentReport { robot: robot as u32, ..AgentReport::default() },
            frame: Vec::with_capacity(formation_link::protocol::wire::MAX_FRAME),
            inbox: Vec::with_capacity(formation_link::protocol::wire::MAX_FRAME),
            step: 0,
        }
    }

    /// The coordinator's deadline: it judges the others, so it gets a grace beyond the timeout
    /// (see [`crate::COORDINATOR_GRACE`]).
    fn coordinator_deadline(&self) -> Clock {
        Clock::now() + self.spec.options.timeout + crate::COORDINATOR_GRACE
    }

    fn send_status(&mut self, link: &mut dyn AgentLink, s: &Status) -> Result<(), Stop> {
        let seq = self.out_status.take();
        self.codec.status(seq, s, &mut self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
        link.send_status(&self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
        Ok(())
    }

    fn run(&mut self, link: &mut dyn AgentLink, sc: &Scenario, method: &str) -> u8 {
        let hello = Status::Hello(Hello {
            robot: self.robot as u32,
            name: sc.names[self.robot].clone(),
            pid: std::process::id(),
            instance: self.me.instance,
            protocol: PROTOCOL_VERSION,
            scenario_hash: sc.hash,
            method: method.to_string(),
        });
        let prepared = match self.spec.options.clock {
            crate::realtime::ClockMode::Realtime => match self.prepare_realtime(sc) {
                Ok(robot) => Some(robot),
                Err(e) => {
                    error!("cannot start: {e}");
                    return EXIT_REFUSED;
                }
            },
            _ => None,
        };
        match self.handshake(link, &hello) {
            Ok(()) => info!("admitted, starting"),
            Err(Stop::Refused(reason)) | Err(Stop::Told { reason, .. }) => {
                error!("the coordinator refused this agent: {reason}");
                return EXIT_REFUSED;
            }
            Err(Stop::Terminated) => {
                warn!("terminated by signal during the handshake");
                return EXIT_TERMINATED;
            }
            Err(e) => {
                error!("handshake failed: {}", describe(&e, sc));
                return EXIT_PEER;
            }
        }
        let outcome = match prepared {
            Some(robot) => self.realtime(link, sc, robot),
            None => self.integrate(link, sc),
        }
        .map_err(|e| self.root_cause(link, e));
        match outcome {
            Ok(()) => {
                info!(steps = self.report.steps, wait_s = self.report.wait_s, "all steps done");
                let done = Status::Done(self.report.clone());
                if let Err(e) = self.send_status(link, &done) {
                    error!("cannot report to the coordinator: {}", describe(&e, sc));
                    return EXIT_PEER;
                }
                match self.wait_for_stop(link) {
                    Ok((true, _)) => {
                        info!("the coordinator closed the run");
                        EXIT_OK
                    }
                    Ok((false, reason)) => {
                        warn!("the coordinator stopped the run: {reason}");
                        EXIT_PEER
                    }
                    Err(Stop::Terminated) => EXIT_TERMINATED,
                    Err(e) => {
                        error!("waiting for the coordinator: {}", describe(&e, sc));
                        self.tell_peer_fault(link, &e);
                        EXIT_PEER
                    }
                }
            }
            Err(Stop::Numerical { step, t, cause }) => {
                error!(step, t, "numerical failure: {cause}");
                let f = Status::Failed { robot: self.robot as u32, step, t, cause };
                let _ = self.send_status(link, &f);
                EXIT_NUMERICAL
            }
            Err(Stop::Told { ok, reason }) => {
                if ok {
                    EXIT_OK
                } else {
                    warn!("the coordinator stopped the run: {reason}");
                    EXIT_PEER
                }
            }
            Err(Stop::Terminated) => {
                warn!("terminated by signal");
                EXIT_TERMINATED
            }
            Err(e) => {
                error!("stopping: {}", describe(&e, sc));
                self.tell_peer_fault(link, &e);
                EXIT_PEER
            }
        }
    }

    /// A neighbour that is gone or silent may be a consequence: agents leave when the
    /// coordinator goes. When the coordinator is gone too, it is the cause.
    fn root_cause(&mut self, link: &mut dyn AgentLink, e: Stop) -> Stop {
        match e {
            Stop::Peer(
                PeerFault::Gone { role: Role::Agent(_), .. } | PeerFault::Stuck { role: Role::Agent(_), .. },
            ) => match link.check_peers(&[self.coordinator]) {
                Err(g) => Stop::Peer(PeerFault::Gone { role: Role::Coordinator, evidence: g.evidence }),
                Ok(()) => e,
            },
            other => other,
        }
    }

    /// Tells the coordinator which peer this agent stops for, so that it names that one.
    fn tell_peer_fault(&mut self, link: &mut dyn AgentLink, e: &Stop) {
        if let Stop::Peer(f) = e {
            let s = Status::Peer { robot: self.robot as u32, step: self.step, fault: f.clone() };
            let _ = self.send_status(link, &s);
        }
    }

    /// The control channel's reader, with the record window it advances.
    fn control_in(&mut self) -> (ControlIn<'_>, &mut u64) {
        let ctl = ControlIn {
            codec: &self.codec,
            inbox: &mut self.inbox,
            seq: &mut self.seq_ctl,
            coordinator: self.coordinator.instance,
            skipped: &mut self.report.skipped,
        };
        (ctl, &mut self.acked)
    }

    /// Reads one control frame if there is one; `Ok(None)` when nothing (valid) is waiting.
    fn next_control(&mut self, link: &mut dyn AgentLink) -> Result<Option<Control>, Stop> {
        self.control_in().0.next(link)
    }

    /// Sends the hello every [`HELLO_EVERY`] until the coordinator starts the run (admitting
    /// this process) or refuses it.
    fn handshake(&mut self, link: &mut dyn AgentLink, hello: &Status) -> Result<(), Stop> {
        let deadline = Clock::now() + self.spec.options.timeout.max(Duration::from_secs(30));
        let mut next_hello = Clock::now();
        loop {
            if self.spec.termination.requested() {
                return Err(Stop::Terminated);
            }
            if Clock::now() >= next_hello {
                self.send_status(link, hello)?;
                next_hello = Clock::now() + HELLO_EVERY;
            }
            while let Some(c) = self.next_control(link)? {
                match c {
                    Control::Start { members, coordinator, coordinator_pid } => {
                        let mine = members.get(self.robot).is_some_and(|a| {
                            a.robot as usize == self.robot && a.instance == self.me.instance
                        });
                        if !mine {
                            return Err(Stop::Refused(format!(
                                "the run started with another process for robot {}",
                                self.robot
                            )));
                        }
                        self.coordinator = Peer { role: Role::Coordinator, instance: Some(coordinator) };
                        link.learn_pid(
                            Member { role: Role::Coordinator, instance: coordinator },
                            coordinator_pid,
                        );
                        for (k, &j) in self.neighbours.iter().enumerate() {
                            if let Some(a) = members.get(j as usize) {
                                self.neighbour_peers[k] =
                                    Peer { role: Role::Agent(j), instance: Some(a.instance) };
                                link.learn_pid(Member { role: Role::Agent(j), instance: a.instance }, a.pid);
                            }
                        }
                        return Ok(());
                    }
                    Control::Refused { robot, instance, reason } => {
                        if robot as usize == self.robot && instance == self.me.instance {
                            return Err(Stop::Refused(reason));
                        }
                    }
                    Control::Stop { ok, reason } => return Err(Stop::Told { ok, reason }),
                    Control::Ack { .. }
                    | Control::Epoch { .. }
                    | Control::Halt { .. }
                    | Control::End { .. }
                    | Control::Steer { .. } => {}
                }
            }
            if Clock::now() >= deadline {
                return Err(Stop::Peer(PeerFault::Stuck {
                    role: Role::Coordinator,
                    silent: self.spec.options.timeout.max(Duration::from_secs(30)),
                }));
            }
            // Wait for the coordinator's answer (a control frame wakes this), at most until the
            // next hello.
            link.wait(next_hello.min(deadline)).map_err(|e| PeerFault::Transport(e.to_string()))?;
        }
    }

    /// Handles the control frames waiting between steps: acks advance the window, a stop ends
    /// the run.
    fn poll_control(&mut self, link: &mut dyn AgentLink) -> Result<(), Stop> {
        let (mut ctl, acked) = self.control_in();
        ctl.between_steps(link, acked)
    }

    fn record(&mut self, link: &mut dyn AgentLink, step: u64, t: f64) -> Result<(), Stop> {
        // Flow control: never more than RECORD_WINDOW steps ahead of what the coordinator wrote.
        if step > self.acked + RECORD_WINDOW {
            let since = Clock::now();
            let deadline = self.coordinator_deadline();
            let coordinator = [self.coordinator];
            loop {
                self.poll_control(link)?;
                if step <= self.acked + RECORD_WINDOW {
                    break;
                }
                if Clock::now() >= deadline {
                    return Err(Stop::Peer(PeerFault::Stuck {
                        role: Role::Coordinator,
                        silent: since.elapsed(),
                    }));
                }
                self.waiter.checkpoint(link, &coordinator).map_err(|e| {
                    Stop::from_wait::<Stop>(e.lift(), &coordinator, self.spec.options.timeout)
                })?;
                link.wait(deadline.min(Clock::now() + self.waiter.check_interval()))
                    .map_err(|e| PeerFault::Transport(e.to_string()))?;
            }
            self.report.flow_wait_s += since.elapsed().as_secs_f64();
        }
        let mut state = [0.0; RECORD_STATE_MAX];
        let len = self.local.len().min(RECORD_STATE_MAX);
        state[..len].copy_from_slice(&self.local[..len]);
        let msg = RecMsg { step, t, len: len as u32, state };
        let seq = self.out_rec.take();
        self.codec.record(seq, &msg, &mut self.frame);
        link.send_record(&self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
        self.report.sent += 1;
        Ok(())
    }

    fn peers(&self) -> Vec<Peer> {
        let mut v = self.neighbour_peers.clone();
        v.push(self.coordinator);
        v
    }

    fn integrate(&mut self, link: &mut dyn AgentLink, sc: &Scenario) -> Result<(), Stop> {
        let p = &sc.problem;
        // Every peer was admitted (the handshake is done): from now on one that is gone left.
        self.awaited = self.peers();
        link.check_peers(&self.awaited)
            .map_err(|g| PeerFault::Gone { role: g.peer.role, evidence: g.evidence })?;
        let start = Clock::now();
        let mut grid = sc.sim.grid(&p.kinks());
        let mut stepper = Stepper::new(sc.sim.integrator, self.local.len());
        self.record(link, 0, sc.sim.t0)?;
        let mut step: u64 = 0;
        let stages = sc.sim.integrator.tableau().stages;
        while let Some((t0, t1)) = grid.next_step() {
            step += 1;
            self.step = step;
            let mut stage: u32 = 0;
            let mut local = std::mem::take(&mut self.local);
            let r = stepper.step(t0, t1 - t0, &mut local, |at, y, k| {
                let r = self.stage(p, link, step, stage, at, y, k);
                stage += 1;
                r
            });
            self.local = local;
            r?;
            debug_assert_eq!(stage as usize, stages);
            check_slice(self.robot, &self.local, sc.sim.divergence_limit).map_err(|c| Stop::Numerical {
                step,
                t: t0,
                cause: c.to_string(),
            })?;
            self.poll_control(link)?;
            self.record(link, step, t1)?;
            self.report.steps = step;
            debug!(step, t = t1, "step done");
            self.waiter
                .checkpoint(link, &self.awaited)
                .map_err(|e| Stop::from_wait::<Stop>(e.lift(), &self.awaited, self.spec.options.timeout))?;
        }
        self.report.wall_s = start.elapsed().as_secs_f64();
        Ok(())
    }

    /// One stage: publish the uplink, take what the method needs (the coordinator's downlink, or
    /// the neighbours' uplinks), evaluate the rate.
    #[allow(clippy::too_many_arguments)]
    fn stage(
        &mut self,
        p: &formation_core::problem::Problem,
        link: &mut dyn AgentLink,
        step: u64,
        stage: u32,
        at: Instant,
        y: &[f64],
        k: &mut [f64],
    ) -> Result<(), Stop> {
        let me = self.robot;
        let numerical = |e: MethodError| Stop::Numerical { step, t: at.step_start, cause: e.to_string() };
        let own = self.method.uplink(p, me, at, y).map_err(numerical)?;
        self.publish_uplink(link, own, StageKey { step, stage, t: at.t })?;
        let want = StageKey { step, stage, t: at.t };
        let waited = Clock::now();
        let mut down = Downlink::default();
        if self.method.has_coordinator() {
            down = self.await_downlink(link, want)?;
        } else if !self.neighbours.is_empty() {
            self.await_neighbours(link, want)?;
        }
        let w = waited.elapsed().as_secs_f64();
        self.report.wait_s += w;
        self.report.wait_max_s = self.report.wait_max_s.max(w);
        self.method.local_rate(p, me, at, y, &self.up, &down, k).map_err(numerical)?;
        Ok(())
    }

    /// Publishes this robot's uplink of stage `key` on its own channel.
    fn publish_uplink(&mut self, link: &mut dyn AgentLink, own: Uplink, key: StageKey) -> Result<(), Stop> {
        self.up[self.robot] = own;
        let msg = UpMsg { step: key.step, stage: key.stage, t: key.t, q: own.q, a: own.a, b: own.b };
        let seq = self.out_up.take();
        self.codec.up(seq, &msg, &mut self.frame);
        link.send_up(&self.frame).map_err(|e| PeerFault::Transport(e.to_string()))?;
        self.report.sent += 1;
        Ok(())
    }

    /// The coordinator's downlink of this stage (Methods I and III), control frames read while
    /// waiting (a stop ends the wait at once).
    fn await_downlink(&mut self, link: &mut dyn AgentLink, want: StageKey) -> Result<Downlink, Stop> {
        let me = self.robot;
        let coordinator = [self.coordinator];
        let deadline = self.coordinator_deadline();
        let codec = &self.codec;
        let inbox = &mut self.inbox;
        let seq_down = &mut self.seq_down;
        let robot = me as u32;
        let admitted = self.coordinator.instance;
        let skipped = &mut self.report.skipped;
        let seq_ctl = &mut self.seq_ctl;
        let acked = &mut self.acked;
        let got = self.waiter.until(link, deadline, &coordinator, |link, fresh| loop {
            if !link.recv_down(inbox).map_err(|e| PeerFault::Transport(e.to_string()))? {
                // The coordinator stops the run (a robot died, say) while its agents wait
                // for a downlink that will not come: they leave at once. A control frame
                // wakes the agent, so it is read after wake-ups, not at every empty poll
                // (nor at the first: control frames are also read between steps). Acks read
                // here advance the record window as between steps.
                if fresh {
                    let mut ctl = ControlIn { codec, inbox, seq: seq_ctl, coordinator: admitted, skipped };
                    ctl.between_steps(link, acked)?;
                }
                return Ok(Polled::Pending(Inputs::All));
            }
            let fault = |what: String| Stop::Peer(PeerFault::Protocol { role: Role::Coordinator, what });
            let (h, m) = match codec.open_down(inbox) {
                Ok(v) => v,
                Err(e) if !e.verified() => {
                    note_ignored(skipped, &format!("down/{robot}"), inbox, &e);
                    continue;
                }
                Err(e) => return Err(fault(format!("a downlink that {e}"))),
            };
            if h.sender != formation_link::ids::COORDINATOR_ID || m.robot != robot {
                return Err(fault(format!(
                    "a downlink for robot {} from sender {} on robot {robot}'s channel",
                    m.robot, h.sender
                )));
            }
            if admitted.is_some_and(|inst| inst != h.instance) {
                warn!(instance = format!("{:016x}", h.instance), "ignored a downlink of another coordinator");
                *skipped += 1;
                continue;
            }
            accept_seq(seq_down, h.instance, h.seq).map_err(|want| {
                fault(format!("downlink {} where {want} was next (lost or replayed)", h.seq))
            })?;
            check_stage(StageKey { step: m.step, stage: m.stage, t: want.t }, want, false)
                .map_err(|e| fault(format!("a downlink that {e}")))?;
            return Ok(Polled::Ready(m));
        });
        let m = got.map_err(|e| Stop::from_wait(e, &coordinator, self.spec.options.timeout))?;
        self.report.received += 1;
        Ok(Downlink { a: m.a, b: m.b })
    }

    /// The uplinks of this stage from every constraint neighbour (Method II), into `self.up`;
    /// a neighbour that does not deliver is named.
    fn await_neighbours(&mut self, link: &mut dyn AgentLink, want: StageKey) -> Result<(), Stop> {
        self.have.iter_mut().for_each(|h| *h = false);
        let deadline = Clock::now() + self.spec.options.timeout;
        let Self {
            codec, inbox, seq_up, neighbours, have, up, report, neighbour_peers, waiter, awaited, ..
        } = &mut *self;
        let r = waiter.until(link, deadline, awaited, |link, _| {
            for (i, &j) in neighbours.iter().enumerate() {
                // Until this neighbour's uplink is in, or nothing more is waiting from it (a
                // frame dropped here may hide the neighbour's own behind it).
                while !have[i] {
                    if !link.recv_up(i, inbox).map_err(|e| PeerFault::Transport(e.to_string()))? {
                        break;
                    }
                    let fault = |what: String| PeerFault::Protocol { role: Role::Agent(j), what };
                    let (h, m) = match codec.open_up(inbox) {
                        Ok(v) => v,
                        Err(e) if !e.verified() => {
                            note_ignored(&mut report.skipped, &format!("up/{j}"), inbox, &e);
                            continue;
                        }
                        Err(e) => return Err(fault(format!("an uplink that {e}"))),
                    };
                    if h.sender != j {
                        return Err(fault(format!(
                            "an uplink of sender {} on robot {j}'s channel",
                            h.sender
                        )));
                    }
                    if neighbour_peers[i].instance.is_some_and(|inst| inst != h.instance) {
                        warn!(
                            robot = j,
                            instance = format!("{:016x}", h.instance),
                            "ignored an uplink of a process that was not admitted"
                        );
                        report.skipped += 1;
                        continue;
                    }
                    accept_seq(&mut seq_up[i], h.instance, h.seq).map_err(|want| {
                        fault(format!("uplink {} where {want} was next (lost or replayed)", h.seq))
                    })?;
                    check_stage(StageKey { step: m.step, stage: m.stage, t: m.t }, want, true)
                        .map_err(|e| fault(format!("robot {j} {e}")))?;
                    up[j as usize] = Uplink { q: m.q, a: m.a, b: m.b };
                    have[i] = true;
                    report.received += 1;
                }
            }
            Ok(Polled::first_missing(have))
        });
        if let Err(e) = r {
            // Name the neighbour that did not deliver.
            let missing: Vec<Peer> =
                neighbour_peers.iter().zip(have.iter()).filter(|(_, &h)| !h).map(|(p, _)| *p).collect();
            let timeout = self.spec.options.timeout;
            return Err(Stop::from_wait(e, &missing, timeout));
        }
        Ok(())
    }

    /// After the last step: waits for the coordinator's final word.
    fn wait_for_stop(&mut self, link: &mut dyn AgentLink) -> Result<(bool, String), Stop> {
        let deadline = self.coordinator_deadline();
        let coordinator = [self.coordinator];
        loop {
            while let Some(c) = self.next_control(link)? {
                if let Control::Stop { ok, reason } = c {
                    return Ok((ok, reason));
                }
            }
            if Clock::now() >= deadline {
                return Err(Stop::Peer(PeerFault::Stuck {
                    role: Role::Coordinator,
                    silent: self.spec.options.timeout + crate::COORDINATOR_GRACE,
                }));
            }
            self.waiter
                .checkpoint(link, &coordinator)
                .map_err(|e| Stop::from_wait::<Stop>(e.lift(), &coordinator, self.spec.options.timeout))?;
            link.wait(deadline.min(Clock::now() + self.waiter.check_interval()))
                .map_err(|e| PeerFault::Transport(e.to_string()))?;
        }
    }
}

/// What reading the control channel needs of an agent, borrowed apart from the rest of it so
/// that a wait for another channel can watch for a stop too.
struct ControlIn<'a> {
    codec: &'a Codec,
    inbox: &'a mut Vec<u8>,
    seq: &'a mut Option<(u64, Sequence)>,
    /// The admitted coordinator's instance (none before the start).
    coordinator: Option<u64>,
    skipped: &'a mut u64,
}

impl ControlIn<'_> {
    /// Handles the control frames waiting during a lock-step run: acks advance the record
    /// window (`acked`), a stop ends the run.
    fn between_steps(&mut self, link: &mut (impl AgentLink + ?Sized), acked: &mut u64) -> Result<(), Stop> {
        while let Some(c) = self.next(link)? {
            match c {
                Control::Ack { step } => *acked = (*acked).max(step),
                Control::Stop { ok, reason } => return Err(Stop::Told { ok, reason }),
                Control::Start { .. }
                | Control::Refused { .. }
                | Control::Epoch { .. }
                | Control::Halt { .. }
                | Control::End { .. }
                | Control::Steer { .. } => {}
            }
        }
        Ok(())
    }

    /// Reads one control frame if there is one; `Ok(None)` when nothing (valid) is waiting.
    /// Frames that do not verify are logged and dropped: an intruder cannot stop the run.
    fn next(&mut self, link: &mut (impl AgentLink + ?Sized)) -> Result<Option<Control>, Stop> {
        loop {
            if !link.recv_control(self.inbox).map_err(|e| PeerFault::Transport(e.to_string()))? {
                return Ok(None);
            }
            let (h, c) = match self.codec.open_control(self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    note_ignored(self.skipped, "ctl", self.inbox, &e);
                    continue;
                }
            };
            if h.sender != formation_link::ids::COORDINATOR_ID {
                warn!(sender = h.sender, "ignored a control frame not sent by the coordinator");
                *self.skipped += 1;
                continue;
            }
            if let Some(i) = self.coordinator {
                if h.instance != i {
                    warn!(
                        instance = format!("{:016x}", h.instance),
                        "ignored a control frame of another coordinator"
                    );
                    *self.skipped += 1;
                    continue;
                }
            }
            accept_seq(self.seq, h.instance, h.seq).map_err(|want| PeerFault::Protocol {
                role: Role::Coordinator,
                what: format!("control frame {} where {want} was next (lost or replayed)", h.seq),
            })?;
            return Ok(Some(c));
        }
    }
}

/// Accepts `seq` from `instance` on a channel: the first frame seen from an instance sets
/// where its sequence is (a receiver may join after the sender started); after that, every frame
/// must be the next one, or it was lost, reordered or replayed.
pub(crate) fn accept_seq(slot: &mut Option<(u64, Sequence)>, instance: u64, seq: u64) -> Result<(), u64> {
    match slot {
        Some((inst, s)) if *inst == instance => s.accept(seq),
        _ => {
            *slot = Some((instance, Sequence::starting_at(seq.saturating_add(1))));
            Ok(())
        }
    }
}

fn describe(s: &Stop, sc: &Scenario) -> String {
    match s {
        Stop::Numerical { cause, .. } => cause.clone(),
        Stop::Told { reason, .. } | Stop::Refused(reason) => reason.clone(),
        Stop::Peer(f) => f.describe(&sc.names),
        Stop::Terminated => "terminated".into(),
    }
}
