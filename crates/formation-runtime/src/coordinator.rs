//! `formation coordinator`: checks the agents' handshake, takes part in every stage for
//! Methods I and III (the λ solve; S, η, γ and (SᵀMS)⁻¹), gathers every robot's state after
//! every step, and writes the same `trajectory.csv` and `summary.json` as `formation run`.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::method::{Downlink, MethodKind, RobotKinematics, Split, Uplink};
use formation_core::metrics::MetricsAccumulator;
use formation_core::robot::RobotModel;
use formation_core::sim::{Outcome, Probe, SimCause, SimError};
use formation_core::Instant;
use formation_ipc::control::{AgentReport, Control, Hello, Status};
use formation_ipc::messages::{run_tag, DownMsg, RecMsg, PROTOCOL_VERSION};
use formation_ipc::{codec, Flow, Liveness, Participant, PeerSet, RecvError, Role};
use tracing::{debug, error, info, warn};

use crate::output::{
    ChoiceSummary, CoordinatorReport, HandshakeEntry, RunFailure, RunForm, RuntimeSummary, Summary,
    TrajectoryWriter,
};
use crate::rlimit;
use crate::topics::{neighbours, send_control, Side, Topics};
use crate::{RunSpec, EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_REFUSED, EXIT_TERMINATED};
use formation_scenario::Scenario;

/// How the run ended, for the summary and the exit status.
enum End {
    Completed,
    Numerical(SimError),
    Peer { robot: Option<usize>, message: String },
    Terminated,
}

/// Runs the coordinator; writes outputs to `out`; returns the exit status.
pub fn run(spec: &RunSpec, out: &Path) -> Result<u8> {
    let sc = match Scenario::load(&spec.scenario) {
        Ok(s) => s,
        Err(e) => {
            error!("{e}");
            return Ok(EXIT_REFUSED);
        }
    };
    let kind = spec.method.unwrap_or(sc.default_method);
    let mut method = sc.build_split(kind)?;
    let mut kin_method = sc.build_split(kind)?;
    let n = sc.problem.n();
    let links = if method.has_coordinator() { 2 * n } else { 0 };
    if let Err(e) = rlimit::ensure_nofile("coordinator", rlimit::fds_needed(links, n)) {
        error!("{e}");
        return Ok(EXIT_REFUSED);
    }
    let participant = Participant::join(&spec.run, Role::Coordinator)
        .with_context(|| format!("coordinator: cannot join run {}", spec.run))?
        .with_full_liveness_interval(crate::full_liveness_interval(n));
    match participant.liveness().cleanup_stale(Duration::from_millis(200)) {
        Ok(r) => debug!(?r, "stale resources"),
        Err(e) => warn!("cleaning stale resources failed: {e}"),
    }
    let stages_needed = method.has_coordinator();
    let nb = neighbours(&sc.problem);
    let mut topics = Topics::open(&participant, &nb, Side::Coordinator { stages: stages_needed }, spec.wait)
        .context("coordinator: cannot open the run's services")?;
    let tag = run_tag(spec.run.as_str());
    info!(run = %spec.run, method = kind.name(), robots = n, pid = std::process::id(), "coordinator joined");

    // Handshake.
    let hellos = match collect_hellos(&mut topics, &sc, kind, tag, spec.timeout.max(Duration::from_secs(30)))
    {
        Ok(h) => h,
        Err(reason) => {
            error!("refusing the run: {reason}");
            let _ = send_control(&topics.ctl, tag, &Control::Stop { ok: false, reason });
            std::thread::sleep(Duration::from_millis(100));
            return Ok(EXIT_REFUSED);
        }
    };
    for h in &hellos {
        info!(robot = h.robot, name = %h.name, pid = h.pid, "agent accepted");
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let headings = sc.problem.robots.iter().any(|r| matches!(r.model, RobotModel::UnicycleKinematic { .. }));
    let mut traj = TrajectoryWriter::create(out, &sc.names, headings)?;
    send_control(&topics.ctl, tag, &Control::Start)?;
    info!("run started");

    let agents: Vec<String> = (0..n).map(|r| Role::Agent(r as u32).node_name(&spec.run)).collect();
    let mut c = Coordinator {
        sc: &sc,
        tag,
        timeout: spec.timeout,
        book: Book::new(&sc, &mut *kin_method),
        acc: MetricsAccumulator::new(sc.sim.target_tolerance),
        reports: vec![None; n],
        failed: None,
        peers: PeerSet::new(agents),
        up: vec![Uplink::default(); n],
        down: vec![Downlink::default(); n],
        wait_s: 0.0,
        wait_max_s: 0.0,
        stage_count: 0,
        liveness: participant.liveness(),
    };
    c.peers.await_all();
    // Every agent has started (the handshake is done): from now on one that disappears died.
    let primed = c
        .liveness
        .check_names_full(c.peers.awaited())
        .map_err(|e| e.to_string())
        .and_then(|()| match topics.up_in.as_mut() {
            Some(up) => up.prime_liveness(&c.peers).map_err(|e| e.to_string()),
            None => Ok(()),
        })
        .and_then(|()| topics.rec.prime_liveness(&c.peers).map_err(|e| e.to_string()));
    if let Err(e) = primed {
        warn!("an agent is already gone: {e}");
    }
    let start = Clock::now();
    let end = match c.drive(&mut *method, &mut topics, &mut traj) {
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
    let _ = send_control(
        &topics.ctl,
        tag,
        &Control::Stop { ok: matches!(end, End::Completed), reason: reason.clone() },
    );
    let traj_path = traj.finish()?;
    let outcome = Outcome {
        metrics: c.acc.metrics().clone(),
        steps: c.book.next.saturating_sub(1) as usize,
        error: match &end {
            End::Numerical(e) => Some(e.clone()),
            _ => None,
        },
    };
    let mut summary = Summary::new(&sc, kind, RunForm::MultiProcess, &outcome, wall, &traj_path);
    summary.choice = method.repicks().map(|r| ChoiceSummary::new(r, &sc.names));
    if let End::Peer { robot, message } = &end {
        summary.fail(RunFailure {
            step: None,
            t: None,
            robot: robot.and_then(|r| sc.names.get(r).cloned()),
            cause: message.clone(),
            message: message.clone(),
        });
    }
    if let End::Terminated = &end {
        summary.terminate();
    }
    summary.runtime = Some(RuntimeSummary {
        run_id: spec.run.as_str().to_string(),
        processes: n + 1,
        wait: format!("{:?}", spec.wait),
        timeout_s: spec.timeout.as_secs_f64(),
        coordinator: CoordinatorReport { stages: c.stage_count, wait_s: c.wait_s, wait_max_s: c.wait_max_s },
        agents: c.reports.clone(),
        handshake: hellos
            .iter()
            .map(|h| HandshakeEntry { robot: h.robot, name: h.name.clone(), pid: h.pid })
            .collect(),
    });
    summary.write(out)?;
    std::thread::sleep(Duration::from_millis(20));
    match end {
        End::Completed => {
            info!(steps = outcome.steps, wall_s = wall.as_secs_f64(), "run completed");
            Ok(EXIT_OK)
        }
        End::Numerical(e) => {
            error!("run stopped: {e}");
            Ok(EXIT_NUMERICAL)
        }
        End::Peer { message, .. } => {
            error!("run stopped: {message}");
            Ok(EXIT_PEER)
        }
        End::Terminated => {
            warn!("run terminated by signal");
            Ok(EXIT_TERMINATED)
        }
    }
}

fn collect_hellos(
    topics: &mut Topics,
    sc: &Scenario,
    kind: MethodKind,
    tag: u64,
    timeout: Duration,
) -> Result<Vec<Hello>, String> {
    let n = sc.problem.n();
    let mut got: Vec<Option<Hello>> = vec![None; n];
    let end = Clock::now() + timeout;
    while got.iter().any(Option::is_none) {
        if Clock::now() >= end {
            let missing: Vec<String> =
                (0..n).filter(|&r| got[r].is_none()).map(|r| format!("{r} ({})", sc.names[r])).collect();
            return Err(format!("no hello within {timeout:?} from robots {}", missing.join(", ")));
        }
        while let Some(blob) = topics.status.try_recv().map_err(|e| e.to_string())? {
            if blob.run_tag != tag {
                return Err(format!(
                    "a message of another run (tag {:x}) on this run's services",
                    blob.run_tag
                ));
            }
            let Ok(Status::Hello(h)) = codec::from_blob::<Status>(&blob) else { continue };
            let who = format!("agent for robot {} (pid {})", h.robot, h.pid);
            if h.protocol != PROTOCOL_VERSION {
                return Err(format!(
                    "{who} speaks protocol {}, the coordinator {PROTOCOL_VERSION}",
                    h.protocol
                ));
            }
            if h.scenario_hash != sc.hash {
                return Err(format!(
                    "{who} loaded another scenario (hash {:016x}, coordinator {:016x} from {})",
                    h.scenario_hash,
                    sc.hash,
                    sc.path.display()
                ));
            }
            if h.method != kind.name() {
                return Err(format!("{who} runs method {}, the coordinator {}", h.method, kind.name()));
            }
            let r = h.robot as usize;
            if r >= n {
                return Err(format!("{who}: unknown robot id; the scenario has robots 0 … {}", n - 1));
            }
            match &got[r] {
                Some(prev) if prev.pid != h.pid => {
                    return Err(format!("{who}: robot {r} is already run by pid {}", prev.pid));
                }
                Some(_) => {}
                None => got[r] = Some(h),
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(got.into_iter().flatten().collect())
}

/// The records received so far of one step: its time and each robot's state slice.
type PendingStep = (f64, Vec<Option<[f64; 6]>>);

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
        let last = sc.sim.grid(p.formation.kinks()).planned_steps() as u64;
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

    fn insert(&mut self, m: &RecMsg, n: usize) -> Result<(), String> {
        let r = m.robot as usize;
        if r >= n || m.step > self.last || m.step < self.next {
            return Err(format!("an unexpected record (robot {}, step {})", m.robot, m.step));
        }
        let entry = self.pending.entry(m.step).or_insert_with(|| (m.t, vec![None; n]));
        if entry.1[r].is_some() {
            return Err(format!("robot {r} sent step {} twice", m.step));
        }
        entry.1[r] = Some(m.state);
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
                let len = range.len();
                self.x[range].copy_from_slice(&row.expect("checked")[..len]);
            }
            let at = Instant { t, step_start: t };
            let fail = |cause| End::Numerical(SimError { step: self.next as usize, t, cause });
            self.method.kinematics(p, at, &self.x, &mut self.kin).map_err(|e| fail(SimCause::Method(e)))?;
            let rcond = if self.next == 0 { None } else { self.rcond.remove(&self.next) };
            let sample = self.probe.measure(p, at, &self.kin, rcond).map_err(fail)?;
            acc.add(&sample);
            traj.write_row(t, &self.kin, sample.formation_error, sample.rcond)
                .map_err(|e| End::Peer { robot: None, message: format!("{e:#}") })?;
            self.pending.remove(&self.next);
            self.next += 1;
        }
        Ok(())
    }
}

struct Coordinator<'s, 'b> {
    sc: &'s Scenario,
    tag: u64,
    timeout: Duration,
    book: Book<'b>,
    acc: MetricsAccumulator,
    reports: Vec<Option<AgentReport>>,
    failed: Option<End>,
    peers: PeerSet,
    up: Vec<Uplink>,
    down: Vec<Downlink>,
    wait_s: f64,
    wait_max_s: f64,
    stage_count: u64,
    liveness: Liveness,
}

impl Coordinator<'_, '_> {
    fn peer_error(&mut self, topics: &mut Topics, e: RecvError) -> End {
        if let RecvError::Terminated = e {
            return End::Terminated;
        }
        // A dead agent may have said why before it exited.
        let _ = self.drain_status(topics);
        if let Some(f) = self.failed.take() {
            return f;
        }
        let robot = match &e {
            RecvError::PeerDead { name, .. } => name.rsplit("agent-").next().and_then(|k| k.parse().ok()),
            _ => None,
        };
        self.lost_peer(robot, &e)
    }

    /// "robot k (name): <what> (last complete step s, t = …)": a peer lost mid-run.
    fn lost_peer(&self, robot: Option<usize>, what: &dyn std::fmt::Display) -> End {
        let at = format!(
            " (last complete step {}, t = {:.6} s)",
            self.book.next.saturating_sub(1),
            self.acc.metrics().t_final
        );
        let who = robot.map(|r: usize| format!("robot {r} ({}): ", self.sc.names[r])).unwrap_or_default();
        End::Peer { robot, message: format!("{who}{what}{at}") }
    }

    fn drain_status(&mut self, topics: &mut Topics) -> Result<(), End> {
        while let Some(blob) =
            topics.status.try_recv().map_err(|e| End::Peer { robot: None, message: e.to_string() })?
        {
            if blob.run_tag != self.tag {
                return Err(End::Peer { robot: None, message: "a status of another run".into() });
            }
            match codec::from_blob::<Status>(&blob) {
                Ok(Status::Done(r)) => {
                    let k = r.robot as usize;
                    if k < self.reports.len() {
                        self.reports[k] = Some(r);
                    }
                }
                Ok(Status::Failed { robot, step, t, cause }) => {
                    let name = self.sc.names.get(robot as usize).cloned().unwrap_or_default();
                    let e = End::Peer {
                        robot: Some(robot as usize),
                        message: format!(
                            "robot {robot} ({name}) failed at step {step}, t = {t:.6} s: {cause}"
                        ),
                    };
                    self.failed.get_or_insert(e);
                }
                Ok(Status::Hello(_)) => {}
                Err(e) => return Err(End::Peer { robot: None, message: e.to_string() }),
            }
        }
        if let Some(f) = self.failed.take() {
            return Err(f);
        }
        Ok(())
    }

    fn drain_records(&mut self, topics: &mut Topics, traj: &mut TrajectoryWriter) -> Result<(), End> {
        let n = self.sc.problem.n();
        while let Some(m) =
            topics.rec.try_recv().map_err(|e| End::Peer { robot: None, message: e.to_string() })?
        {
            self.take_record(&m, n)?;
        }
        self.book.flush(self.sc, &mut self.acc, traj)
    }

    fn take_record(&mut self, m: &RecMsg, n: usize) -> Result<(), End> {
        if m.run_tag != self.tag {
            return Err(End::Peer { robot: None, message: "a record of another run".into() });
        }
        self.book.insert(m, n).map_err(|message| End::Peer { robot: Some(m.robot as usize), message })
    }

    fn drive(
        &mut self,
        method: &mut dyn Split,
        topics: &mut Topics,
        traj: &mut TrajectoryWriter,
    ) -> Result<(), End> {
        let sc = self.sc;
        let p = &sc.problem;
        let n = p.n();
        if method.has_coordinator() {
            let tab = sc.sim.integrator.tableau();
            let mut grid = sc.sim.grid(p.formation.kinks());
            let mut step: u64 = 0;
            while let Some((t0, t1)) = grid.next_step() {
                step += 1;
                let h = t1 - t0;
                for stage in 0..tab.stages as u32 {
                    let at = Instant { t: t0 + tab.c[stage as usize] * h, step_start: t0 };
                    self.gather(topics, step, stage, at)?;
                    let r = method.coordinate(p, at, &self.up, &mut self.down);
                    if let Some(rc) = method.last_rcond() {
                        self.acc.add_rcond(rc);
                    }
                    if let Err(e) = r {
                        // The agents sent the last completed step's records before this
                        // step's uplinks: write them, so the trajectory ends where
                        // `formation run`'s does.
                        self.drain_records(topics, traj)?;
                        return Err(End::Numerical(SimError {
                            step: step as usize,
                            t: t0,
                            cause: SimCause::Method(e),
                        }));
                    }
                    for (r, (d, out)) in self.down.iter().zip(&topics.down_out).enumerate() {
                        let msg = DownMsg { run_tag: self.tag, step, stage, robot: r as u32, a: d.a, b: d.b };
                        out.publish(&msg)
                            .map_err(|e| End::Peer { robot: Some(r), message: e.to_string() })?;
                    }
                    self.stage_count += 1;
                }
                if let Some(rc) = method.last_rcond() {
                    self.book.rcond.insert(step, rc);
                }
                self.drain_records(topics, traj)?;
                self.drain_status(topics)?;
            }
        }
        // Remaining records and the agents' reports.
        while !(self.book.complete() && self.reports.iter().all(Option::is_some)) {
            let waited = Clock::now();
            let mut got: Vec<RecMsg> = Vec::new();
            let r =
                topics.rec.recv_until(Clock::now() + Duration::from_millis(50), &mut self.peers, |m, _| {
                    got.push(m);
                    if got.len() >= 64 * n {
                        Flow::Done
                    } else {
                        Flow::Continue
                    }
                });
            self.note_wait(waited);
            for m in &got {
                self.take_record(m, n)?;
            }
            self.book.flush(sc, &mut self.acc, traj)?;
            self.drain_status(topics)?;
            match r {
                Ok(()) | Err(RecvError::Timeout { .. }) => {}
                Err(e) => return Err(self.peer_error(topics, e)),
            }
            // A quick batch returns before the wait checks liveness: check it here.
            if let Err(e) = self.liveness.check(&self.peers) {
                let _ = self.drain_status(topics);
                if let Some(f) = self.failed.take() {
                    return Err(f);
                }
                let robot =
                    e.to_string().rsplit("agent-").next().and_then(|k| k.split(' ').next()?.parse().ok());
                return Err(self.lost_peer(robot, &e));
            }
            if got.is_empty() && waited.elapsed() >= self.timeout {
                return Err(End::Peer {
                    robot: None,
                    message: format!("no step record for {:?}", self.timeout),
                });
            }
        }
        Ok(())
    }

    fn note_wait(&mut self, since: Clock) {
        let w = since.elapsed().as_secs_f64();
        self.wait_s += w;
        self.wait_max_s = self.wait_max_s.max(w);
    }

    /// Waits for every robot's uplink of (step, stage).
    fn gather(&mut self, topics: &mut Topics, step: u64, stage: u32, at: Instant) -> Result<(), End> {
        let n = self.sc.problem.n();
        self.peers.await_all();
        let mut have = vec![false; n];
        let mut missing = n;
        let mut fault: Option<End> = None;
        let (tag, up) = (self.tag, &mut self.up);
        let waited = Clock::now();
        let Some(fan) = topics.up_in.as_mut() else {
            return Err(End::Peer { robot: None, message: "no uplink services".into() });
        };
        let r = fan.recv_until(Clock::now() + self.timeout, &mut self.peers, |i, m, peers| {
            if m.robot as usize != i {
                fault = Some(End::Peer {
                    robot: Some(i),
                    message: format!("an uplink of robot {} on robot {i}'s service", m.robot),
                });
                return Flow::Done;
            }
            let j = m.robot as usize;
            let bad = |message: String| Some(End::Peer { robot: Some(j), message });
            if m.run_tag != tag {
                fault = bad(format!("an uplink of another run (tag {:x})", m.run_tag));
                return Flow::Done;
            }
            if j >= n || m.step != step || m.stage != stage || have[j] {
                fault = bad(format!(
                    "robot {} sent step {} stage {} while the coordinator is at step {step} stage {stage}",
                    m.robot, m.step, m.stage
                ));
                return Flow::Done;
            }
            if m.t != at.t {
                fault = bad(format!(
                    "robot {j} evaluated stage {stage} of step {step} at t = {} instead of {}",
                    m.t, at.t
                ));
                return Flow::Done;
            }
            up[j] = Uplink { q: m.q, a: m.a, b: m.b };
            have[j] = true;
            peers.mark_done(j);
            missing -= 1;
            if missing == 0 {
                Flow::Done
            } else {
                Flow::Continue
            }
        });
        self.note_wait(waited);
        if let Err(e) = r {
            return Err(self.peer_error(topics, e));
        }
        if let Some(f) = fault {
            return Err(f);
        }
        Ok(())
    }
}
