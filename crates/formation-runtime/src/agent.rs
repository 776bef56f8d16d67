//! `formation agent`: one robot's process. It integrates its own state slice, evaluates its own
//! potential gradient, and exchanges one message per stage.

use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::integrate::Stepper;
use formation_core::method::{Downlink, MethodError, Split, Uplink};
use formation_core::sim::{check_slice, SimCause};
use formation_core::Instant;
use formation_ipc::control::{AgentReport, Control, Hello, Status};
use formation_ipc::messages::{run_tag, DownMsg, RecMsg, UpMsg, PROTOCOL_VERSION};
use formation_ipc::{codec, Flow, Liveness, Participant, PeerSet, RecvError, Role};
use tracing::{debug, error, info, warn};

use crate::rlimit;
use crate::topics::{neighbours, send_status, Side, Topics};
use crate::{RunSpec, EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_REFUSED, EXIT_TERMINATED};
use formation_scenario::Scenario;

/// Why an agent stops early.
enum Stop {
    /// A numerical failure of this robot (reported to the coordinator).
    Numerical { step: u64, t: f64, cause: String },
    /// The coordinator said stop.
    Told { ok: bool, reason: String },
    /// A peer died, timed out or broke the protocol.
    Peer(String),
    /// SIGINT/SIGTERM.
    Terminated,
}

impl From<RecvError> for Stop {
    fn from(e: RecvError) -> Self {
        match e {
            RecvError::Terminated => Stop::Terminated,
            other => Stop::Peer(peer_gone(&other.to_string())),
        }
    }
}

/// How often the peers' liveness is checked between steps.
const LIVENESS_INTERVAL: Duration = Duration::from_millis(50);

/// Says which peer is gone in words: the coordinator, or a neighbour.
fn peer_gone(e: &str) -> String {
    if e.contains("/coordinator") {
        format!("the coordinator is gone ({e})")
    } else {
        e.to_string()
    }
}

/// Runs robot `robot` of the run; returns the process exit status.
pub fn run(spec: &RunSpec, robot: usize) -> Result<u8> {
    let sc = match Scenario::load(&spec.scenario) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let kind = spec.method.unwrap_or(sc.default_method);
    let n = sc.problem.n();
    if robot >= n {
        error!("robot {robot} does not exist: {} has {n} robots (0 … {})", sc.path.display(), n - 1);
        return Ok(EXIT_REFUSED);
    }
    let mut method = sc.build_split(kind)?;
    let name = sc.names[robot].clone();
    let nb = neighbours(&sc.problem);
    if let Err(e) =
        rlimit::ensure_nofile(&format!("agent {robot}"), rlimit::fds_needed(nb[robot].len() + 2, n))
    {
        error!("{e}");
        return Ok(EXIT_REFUSED);
    }
    let participant = Participant::join(&spec.run, Role::Agent(robot as u32))
        .with_context(|| format!("robot {robot} ({name}): cannot join run {}", spec.run))?
        .with_full_liveness_interval(crate::full_liveness_interval(n));
    let peers_needed = !method.has_coordinator() && !sc.problem.formation.is_empty();
    let side = Side::Agent { robot, peers: peers_needed, stages: method.has_coordinator() };
    let mut topics = Topics::open(&participant, &nb, side, spec.wait)
        .with_context(|| format!("robot {robot} ({name}): cannot open the run's services"))?;
    info!(robot, name = %name, method = kind.name(), pid = std::process::id(), run = %spec.run, "agent joined");

    let tag = run_tag(spec.run.as_str());
    let hello = Status::Hello(Hello {
        robot: robot as u32,
        name: name.clone(),
        pid: std::process::id(),
        protocol: PROTOCOL_VERSION,
        scenario_hash: sc.hash,
        method: kind.name().to_string(),
    });
    match handshake(&mut topics, tag, robot as u32, &hello, spec.timeout.max(Duration::from_secs(30))) {
        Ok(()) => info!("handshake accepted, starting"),
        Err(Stop::Told { reason, .. }) => {
            error!("the coordinator refused the run: {reason}");
            return Ok(EXIT_REFUSED);
        }
        Err(Stop::Terminated) => return Ok(EXIT_TERMINATED),
        Err(Stop::Peer(m)) | Err(Stop::Numerical { cause: m, .. }) => {
            error!("handshake failed: {m}");
            return Ok(EXIT_PEER);
        }
    }

    let mut agent = Agent::new(spec, &sc, &mut *method, robot, tag, participant.liveness());
    let outcome = agent.integrate(&sc, &mut topics).map_err(|e| agent.root_cause(e));
    let report = agent.report.clone();
    match outcome {
        Ok(()) => {
            info!(steps = report.steps, wait_s = report.wait_s, "all steps done");
            send_status(&topics.status, tag, robot as u32, &Status::Done(report))?;
            match wait_for_stop(&mut topics, &agent.coordinator, tag, spec.timeout) {
                Ok((true, _)) => {
                    info!("the coordinator closed the run");
                    Ok(EXIT_OK)
                }
                Ok((false, reason)) => {
                    warn!("the coordinator stopped the run: {reason}");
                    Ok(EXIT_PEER)
                }
                Err(Stop::Terminated) => Ok(EXIT_TERMINATED),
                Err(e) => {
                    error!("waiting for the coordinator: {}", describe(&e));
                    Ok(EXIT_PEER)
                }
            }
        }
        Err(Stop::Numerical { step, t, cause }) => {
            error!(step, t, "numerical failure: {cause}");
            let _ = send_status(
                &topics.status,
                tag,
                robot as u32,
                &Status::Failed { robot: robot as u32, step, t, cause },
            );
            Ok(EXIT_NUMERICAL)
        }
        Err(Stop::Told { ok, reason }) => {
            if ok {
                Ok(EXIT_OK)
            } else {
                warn!("the coordinator stopped the run: {reason}");
                Ok(EXIT_PEER)
            }
        }
        Err(Stop::Terminated) => {
            warn!("terminated by signal");
            Ok(EXIT_TERMINATED)
        }
        Err(Stop::Peer(m)) => {
            error!("stopping: {m}");
            Ok(EXIT_PEER)
        }
    }
}

fn describe(s: &Stop) -> String {
    match s {
        Stop::Numerical { cause, .. } => cause.clone(),
        Stop::Told { reason, .. } => reason.clone(),
        Stop::Peer(m) => m.clone(),
        Stop::Terminated => "terminated".into(),
    }
}

/// Sends the hello every 200 ms until the coordinator starts or refuses the run.
fn handshake(
    topics: &mut Topics,
    tag: u64,
    robot: u32,
    hello: &Status,
    timeout: Duration,
) -> Result<(), Stop> {
    let end = Clock::now() + timeout;
    let mut next_hello = Clock::now();
    loop {
        if Clock::now() >= next_hello {
            send_status(&topics.status, tag, robot, hello).map_err(|e| Stop::Peer(e.to_string()))?;
            next_hello = Clock::now() + Duration::from_millis(200);
        }
        if let Some(blob) = topics.ctl.try_recv().map_err(|e| Stop::Peer(e.to_string()))? {
            if blob.run_tag != tag {
                return Err(Stop::Peer(format!("control message of another run (tag {:x})", blob.run_tag)));
            }
            match codec::from_blob::<Control>(&blob).map_err(|e| Stop::Peer(e.to_string()))? {
                Control::Start => return Ok(()),
                Control::Stop { ok, reason } => return Err(Stop::Told { ok, reason }),
            }
        }
        if Clock::now() >= end {
            return Err(Stop::Peer(format!("no coordinator answered within {timeout:?}")));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// After the last step: waits for the coordinator's final word.
fn wait_for_stop(
    topics: &mut Topics,
    coordinator: &str,
    tag: u64,
    timeout: Duration,
) -> Result<(bool, String), Stop> {
    let mut peers = PeerSet::new([coordinator.to_string()]);
    peers.await_all();
    let mut answer: Option<Result<(bool, String), Stop>> = None;
    topics.ctl.recv_until(Clock::now() + timeout.max(Duration::from_secs(30)), &mut peers, |blob, _| {
        answer = Some(if blob.run_tag != tag {
            Err(Stop::Peer("control message of another run".into()))
        } else {
            match codec::from_blob::<Control>(&blob) {
                Ok(Control::Stop { ok, reason }) => Ok((ok, reason)),
                Ok(Control::Start) => return Flow::Continue,
                Err(e) => Err(Stop::Peer(e.to_string())),
            }
        });
        Flow::Done
    })?;
    answer.unwrap_or_else(|| Err(Stop::Peer("no answer".into())))
}

struct Agent<'a> {
    method: &'a mut dyn Split,
    robot: usize,
    tag: u64,
    timeout: Duration,
    local: Vec<f64>,
    up: Vec<Uplink>,
    /// Constraint neighbours (Method II).
    neighbours: Vec<usize>,
    /// Global stage index of the uplink held per robot.
    have: Vec<u64>,
    /// An uplink that arrived one stage early, per robot.
    early: Vec<Option<UpMsg>>,
    peers: PeerSet,
    coordinator: String,
    report: AgentReport,
    stages: usize,
    /// Liveness of the peers, checked between steps: when every exchange is quick, no wait
    /// lasts long enough to check it.
    liveness: Liveness,
    next_live: Clock,
}

impl<'a> Agent<'a> {
    fn new(
        spec: &RunSpec,
        sc: &Scenario,
        method: &'a mut dyn Split,
        robot: usize,
        tag: u64,
        liveness: Liveness,
    ) -> Self {
        let p = &sc.problem;
        let n = p.n();
        let mut full = vec![0.0; method.state_len()];
        // init_state of every method only lays out positions and velocities; it cannot fail
        // for a validated scenario, and a failure would show in the first stage anyway.
        let _ = method.init_state(p, Instant::at(sc.sim.t0), &sc.init, &mut full);
        let local = full[method.slice(robot)].to_vec();
        let neighbours = neighbours(p).swap_remove(robot);
        let coordinator = Role::Coordinator.node_name(&spec.run);
        let mut names: Vec<String> = Vec::new();
        if !method.has_coordinator() {
            names.extend(neighbours.iter().map(|&j| Role::Agent(j as u32).node_name(&spec.run)));
        }
        names.push(coordinator.clone());
        let mut peers = PeerSet::new(names);
        peers.await_all();
        Self {
            method,
            robot,
            tag,
            timeout: spec.timeout,
            local,
            up: vec![Uplink::default(); n],
            neighbours,
            have: vec![u64::MAX; n],
            early: vec![None; n],
            peers,
            coordinator,
            report: AgentReport { robot: robot as u32, ..AgentReport::default() },
            stages: sc.sim.integrator.tableau().stages,
            liveness,
            next_live: Clock::now(),
        }
    }

    fn record(&mut self, topics: &Topics, step: u64, t: f64) -> Result<(), Stop> {
        let mut state = [0.0; 6];
        let len = self.local.len().min(6);
        state[..len].copy_from_slice(&self.local[..len]);
        let msg = RecMsg { run_tag: self.tag, step, robot: self.robot as u32, len: len as u32, t, state };
        topics.rec.publish(&msg).map_err(|e| Stop::Peer(e.to_string()))?;
        self.report.sent += 1;
        Ok(())
    }

    fn integrate(&mut self, sc: &Scenario, topics: &mut Topics) -> Result<(), Stop> {
        let p = &sc.problem;
        // Every peer has started (the handshake is done): from now on one that disappears died.
        self.liveness
            .check_names_full(self.peers.awaited())
            .map_err(|e| Stop::Peer(peer_gone(&e.to_string())))?;
        if let Some(up) = topics.up_in.as_mut() {
            up.prime_liveness(&self.peers)?;
        }
        if let Some(down) = topics.down_own.as_mut() {
            down.prime_liveness(&self.peers)?;
        }
        topics.ctl.prime_liveness(&self.peers)?;
        let start = Clock::now();
        let mut grid = sc.sim.grid(p.formation.kinks());
        let mut stepper = Stepper::new(sc.sim.integrator, self.local.len());
        self.record(topics, 0, sc.sim.t0)?;
        let mut step: u64 = 0;
        while let Some((t0, t1)) = grid.next_step() {
            step += 1;
            let mut stage: u32 = 0;
            let mut local = std::mem::take(&mut self.local);
            let r = stepper.step(t0, t1 - t0, &mut local, |at, y, k| {
                let r = self.stage(p, topics, step, stage, at, y, k);
                stage += 1;
                r
            });
            self.local = local;
            r?;
            check_slice(self.robot, &self.local, sc.sim.divergence_limit).map_err(|c| Stop::Numerical {
                step,
                t: t0,
                cause: cause_text(&c),
            })?;
            self.record(topics, step, t1)?;
            self.report.steps = step;
            debug!(step, t = t1, "step done");
            if Clock::now() >= self.next_live {
                self.liveness.check(&self.peers).map_err(|e| Stop::Peer(peer_gone(&e.to_string())))?;
                self.next_live = Clock::now() + LIVENESS_INTERVAL;
            }
            // The coordinator may have stopped the run (another robot failed).
            while let Some(blob) = topics.ctl.try_recv().map_err(|e| Stop::Peer(e.to_string()))? {
                if let Ok(Control::Stop { ok, reason }) = codec::from_blob::<Control>(&blob) {
                    return Err(Stop::Told { ok, reason });
                }
            }
        }
        self.report.wall_s = start.elapsed().as_secs_f64();
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn stage(
        &mut self,
        p: &formation_core::problem::Problem,
        topics: &mut Topics,
        step: u64,
        stage: u32,
        at: Instant,
        y: &[f64],
        k: &mut [f64],
    ) -> Result<(), Stop> {
        let me = self.robot;
        let numerical = |e: MethodError| Stop::Numerical { step, t: at.step_start, cause: e.to_string() };
        let own = self.method.uplink(p, me, at, y).map_err(numerical)?;
        self.up[me] = own;
        let msg =
            UpMsg { run_tag: self.tag, step, stage, robot: me as u32, t: at.t, q: own.q, a: own.a, b: own.b };
        let up = topics.up_own.as_ref().ok_or_else(|| Stop::Peer("no uplink service".into()))?;
        up.publish(&msg).map_err(|e| Stop::Peer(e.to_string()))?;
        self.report.sent += 1;
        let gid = step * self.stages as u64 + u64::from(stage);
        let mut down = Downlink::default();
        let waited = Clock::now();
        if self.method.has_coordinator() {
            let mut got: Option<Result<DownMsg, String>> = None;
            let (tag, robot) = (self.tag, me as u32);
            let service = topics.down_own.as_mut().ok_or_else(|| Stop::Peer("no downlink service".into()))?;
            service.recv_until(Clock::now() + self.timeout, &mut self.peers, |m, _| {
                got = Some(if m.run_tag != tag {
                    Err(format!("a downlink of another run (tag {:x})", m.run_tag))
                } else if m.robot != robot {
                    Err(format!("a downlink for robot {} on robot {robot}'s service", m.robot))
                } else if m.step == step && m.stage == stage {
                    Ok(m)
                } else {
                    Err(format!(
                        "a downlink for step {} stage {} while at step {step} stage {stage}",
                        m.step, m.stage
                    ))
                });
                Flow::Done
            })?;
            let m = got.ok_or_else(|| Stop::Peer("no downlink".into()))?.map_err(Stop::Peer)?;
            down = Downlink { a: m.a, b: m.b };
            self.report.received += 1;
        } else if !self.neighbours.is_empty() {
            // Uplinks that arrived a stage early.
            for idx in 0..self.neighbours.len() {
                let j = self.neighbours[idx];
                if let Some(m) = self.early[j] {
                    if m.step * self.stages as u64 + u64::from(m.stage) == gid {
                        self.accept(m);
                        self.early[j] = None;
                    }
                }
            }
            // Peer i is neighbour i (the coordinator comes last): await the ones still missing.
            self.peers.await_all();
            let mut missing = 0;
            for (i, &j) in self.neighbours.iter().enumerate() {
                if self.have[j] == gid {
                    self.peers.mark_done(i);
                } else {
                    missing += 1;
                }
            }
            if missing > 0 {
                let mut fault: Option<String> = None;
                let stages = self.stages as u64;
                let (tag, at_t) = (self.tag, at.t);
                let deadline = Clock::now() + self.timeout;
                let Self { neighbours, have, early, report, up, peers, .. } = &mut *self;
                let fan = topics.up_in.as_mut().ok_or_else(|| Stop::Peer("no neighbour uplinks".into()))?;
                fan.recv_until(deadline, peers, |i, m, peers| {
                    let j = neighbours[i];
                    if m.run_tag != tag {
                        fault = Some(format!("an uplink of another run (tag {:x})", m.run_tag));
                        return Flow::Done;
                    }
                    if m.robot as usize != j {
                        fault = Some(format!("an uplink of robot {} on robot {j}'s service", m.robot));
                        return Flow::Done;
                    }
                    let g = m.step * stages + u64::from(m.stage);
                    if g == gid && have[j] != gid {
                        if m.t != at_t {
                            fault = Some(format!("robot {j} evaluated stage {stage} of step {step} at t = {} instead of {at_t}", m.t));
                            return Flow::Done;
                        }
                        have[j] = gid;
                        up[j] = Uplink { q: m.q, a: m.a, b: m.b };
                        report.received += 1;
                        peers.mark_done(i);
                        missing -= 1;
                        if missing == 0 {
                            return Flow::Done;
                        }
                    } else if g == gid + 1 && early[j].is_none() {
                        early[j] = Some(m);
                    } else {
                        fault = Some(format!(
                            "robot {j} sent step {} stage {} while this robot is at step {step} stage {stage}",
                            m.step, m.stage
                        ));
                        return Flow::Done;
                    }
                    Flow::Continue
                })?;
                if let Some(f) = fault {
                    return Err(Stop::Peer(f));
                }
            }
            self.peers.await_all();
        }
        let w = waited.elapsed().as_secs_f64();
        self.report.wait_s += w;
        self.report.wait_max_s = self.report.wait_max_s.max(w);
        self.method.local_rate(p, me, at, y, &self.up, &down, k).map_err(numerical)?;
        Ok(())
    }

    /// A neighbour may have gone because the coordinator died first: say so.
    fn root_cause(&mut self, e: Stop) -> Stop {
        match e {
            Stop::Peer(m) if !m.contains("coordinator") => {
                let coordinator = self.coordinator.clone();
                match self.liveness.check_names_full([coordinator.as_str()]) {
                    Err(c) => Stop::Peer(format!("the coordinator is gone ({c}); then: {m}")),
                    Ok(()) => Stop::Peer(m),
                }
            }
            other => other,
        }
    }

    fn accept(&mut self, m: UpMsg) {
        let j = m.robot as usize;
        self.up[j] = Uplink { q: m.q, a: m.a, b: m.b };
        self.have[j] = m.step * self.stages as u64 + u64::from(m.stage);
        self.report.received += 1;
    }
}

fn cause_text(c: &SimCause) -> String {
    c.to_string()
}
