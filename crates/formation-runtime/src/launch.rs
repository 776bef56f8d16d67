//! `formation launch`: starts the coordinator and one agent per robot in a process group of
//! their own, hands each its [`RoleSpec`] (the run's options, folder, secret and transport, see
//! [`crate::role`]) on its standard input, waits on every child, forwards
//! SIGINT/SIGTERM, and exits with the run's status. Children get `PR_SET_PDEATHSIG`, so even a
//! launcher killed with SIGKILL leaves no orphan behind. Whatever process dies, the run folder
//! ends with a `summary.json` (written here when the coordinator could not) and a
//! `trajectory.csv` of whole rows.

use std::io::Write;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::method::{MethodKind, RobotKinematics};
use formation_core::metrics::MetricsAccumulator;
use formation_core::sim::{Outcome, Probe};
use formation_core::{Instant, Vec2};
use formation_link::ids::{Role, RunId};
use formation_link::secret::RunSecret;
use formation_link::transport::{CoordinatorPlan, Transport};
use formation_link::wait::Termination;
use formation_runfiles::{read_trajectory, RunFailure, RunForm, Summary};
use formation_scenario::Scenario;

use crate::{RoleSpec, SharedOptions};
use crate::{EXIT_ERROR, EXIT_NUMERICAL, EXIT_OK, EXIT_PEER, EXIT_REFUSED, EXIT_TERMINATED};

/// What `formation launch` was asked to do.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// What every process of the run is told (handed to each child in its [`RoleSpec`]).
    pub shared: SharedOptions,
    /// Output folder (else `runs/<run id>/`).
    pub out: Option<PathBuf>,
    /// Run id (else a fresh one).
    pub run: Option<RunId>,
    /// No progress lines.
    pub quiet: bool,
    /// The `formation` executable to start (default: this one).
    pub exe: Option<PathBuf>,
    /// Where each process runs and what its transport is told (default: all here, the
    /// transport's defaults).
    pub placement: Placement,
    /// What to do when the output folder holds an earlier run's results.
    pub existing: formation_runfiles::dir::Existing,
}

/// Where the processes of a run run (`formation launch --hosts`), and the options a transport
/// gives each role (its endpoints and keys, in the transport's own format).
///
/// A process with a prefix is started as `<prefix…> <exe> <role> …` (e.g. `ssh robot3` or
/// `ip netns exec robot3`): it logs to its standard error, which the launcher appends to its
/// log file in the local run folder, so every log is here whatever the host. The scenario path,
/// `--out` and the executable are passed as they are: on another host they must name the same
/// files there (the coordinator writes trajectory.csv and summary.json into `--out` on its own
/// host).
#[derive(Debug, Clone, Default)]
pub struct Placement {
    /// The transport's options for the coordinator.
    pub coordinator_options: serde_json::Value,
    /// The transport's options for every agent.
    pub agent_options: serde_json::Value,
    /// The command prefix that reaches the coordinator's host (empty: this host).
    pub coordinator_prefix: Vec<String>,
    /// Per robot, the prefix that reaches its host (missing or empty: this host).
    pub agent_prefixes: Vec<Vec<String>>,
}

/// What a launch produced.
#[derive(Debug)]
pub struct Launched {
    /// The run id.
    pub run: RunId,
    /// Where the outputs and logs are.
    pub out: PathBuf,
    /// The exit status of the launch (the coordinator's, or 130 when interrupted).
    pub status: u8,
}

struct Proc {
    label: String,
    /// How it was started (its host's prefix and the executable), for a report that it could not
    /// be.
    command: String,
    /// Its log (its standard error goes there).
    log: PathBuf,
    child: Child,
    status: Option<ExitStatus>,
}

impl Proc {
    fn new(label: String, prefix: &[String], exe: &Path, child: Child, log: PathBuf) -> Self {
        let mut words: Vec<String> = prefix.to_vec();
        words.push(exe.display().to_string());
        Self { label, command: words.join(" "), log, child, status: None }
    }

    /// How it ended, in words: a status or signal, or (exit 126/127 from the shell, ssh,
    /// nsenter or the loader) that it could not be started at all, with what its host said.
    fn how_it_ended(&self, s: &ExitStatus) -> String {
        match s.code() {
            Some(c @ (126 | 127)) => {
                let what = if c == 127 { "was not found" } else { "could not be executed" };
                let place = self
                    .command
                    .split_whitespace()
                    .find_map(|w| w.strip_prefix("--net=/run/netns/"))
                    .map_or(String::new(), |ns| format!(" inside network namespace {ns}"));
                let said = last_line(&self.log).map_or(String::new(), |l| format!(": {l}"));
                format!("could not be started: `{}` {what}{place} (exit {c}){said}", self.command)
            }
            _ => describe(s),
        }
    }

    /// Why it never ran, when it could not be started (exit 126 or 127).
    fn unstarted(&self) -> Option<String> {
        let s = self.status?;
        matches!(s.code(), Some(126 | 127)).then(|| self.how_it_ended(&s))
    }
}

/// The last non-empty line of a log file, if any (at most its last 64 KiB are read).
fn last_line(path: &Path) -> Option<String> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(64 * 1024))).ok()?;
    let mut text = String::new();
    f.take(64 * 1024).read_to_string(&mut text).ok()?;
    text.lines().rev().map(str::trim).find(|l| !l.is_empty()).map(|l| l.chars().take(300).collect())
}

fn describe(s: &ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit {c}"),
        (None, Some(sig)) => format!("killed by signal {sig}"),
        _ => "unknown".into(),
    }
}

/// Starts one child in process group `pgid` (0: a new group led by the child), with its spec on
/// its standard input and its standard error into `log`; behind `prefix` when not empty.
#[allow(unsafe_code)] // setpgid and prctl between fork and exec
fn spawn(
    prefix: &[String],
    exe: &Path,
    label: &str,
    spec: &RoleSpec,
    log: &Path,
    pgid: i32,
) -> Result<Child> {
    let stderr = formation_runfiles::dir::append_private(log)?;
    // The run and the robot stay on the command line so that `ps` tells the processes apart;
    // everything else is in the spec.
    let mut args = vec![
        match spec.role {
            Role::Coordinator => "coordinator".to_string(),
            Role::Agent(_) => "agent".to_string(),
        },
        "--run".into(),
        spec.run.as_str().to_string(),
    ];
    if let Role::Agent(k) = spec.role {
        args.extend(["--robot".into(), k.to_string()]);
    }
    args.push("--spec-stdin".into());
    let mut cmd = match prefix.split_first() {
        Some((first, rest)) => {
            let mut c = Command::new(first);
            c.args(rest).arg(exe).args(&args);
            c
        }
        None => {
            let mut c = Command::new(exe);
            c.args(&args);
            c
        }
    };
    cmd.stdin(Stdio::piped()).stdout(Stdio::null()).stderr(stderr);
    // SAFETY: setpgid, prctl, getppid and _exit are async-signal-safe; nothing is allocated.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setpgid(0, pgid) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died between fork and prctl.
            if libc::getppid() == 1 {
                libc::_exit(EXIT_TERMINATED as i32);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().with_context(|| format!("cannot start the {label} ({})", exe.display()))?;
    if let Some(mut stdin) = child.stdin.take() {
        // A child that died at once closes the pipe: it is reaped and reported like any other.
        let _ = stdin.write_all(spec.to_line().as_bytes());
    }
    Ok(child)
}

/// Sends `sig` to the process group `pgid`.
#[allow(unsafe_code)] // killpg
fn signal_group(pgid: i32, sig: i32) {
    if pgid > 0 {
        // SAFETY: plain syscall on the group of our own children.
        unsafe {
            libc::killpg(pgid, sig);
        }
    }
}

/// The coordinator's plan of a scenario under `kind` (to check resources before starting).
pub(crate) fn coordinator_plan(sc: &Scenario, kind: MethodKind) -> Result<CoordinatorPlan> {
    let method = sc.build_split(kind)?;
    let nb = sc.problem.formation.neighbours();
    Ok(CoordinatorPlan {
        uplinks: method.has_coordinator(),
        downlinks: method.has_coordinator(),
        degrees: nb.iter().map(|v| v.len() as u32).collect(),
    })
}

/// Launches a run over `transport` and waits for it: checks what the run needs and claims it,
/// starts the team, supervises it to its end, then makes sure the run folder says what happened.
pub fn launch<T: Transport>(
    transport: &T,
    opts: &LaunchOptions,
    termination: &Termination,
) -> Result<Launched> {
    let shared = &opts.shared;
    let sc = Scenario::load_with(&shared.scenario, &shared.overrides)?;
    let kind = shared.method.unwrap_or(sc.default_method);
    sc.check_method(kind)?;
    let n = sc.problem.n();
    let plan = coordinator_plan(&sc, kind)?;
    transport.check_resources(&plan)?;
    // The children inherit the raised limit; the launcher itself holds a pipe or two per child.
    formation_link::host::ensure_nofile("launch", (4 * n + 64) as u64).map_err(anyhow::Error::msg)?;
    let run = match &opts.run {
        Some(r) => r.clone(),
        None => RunId::unique(&format!(
            "{}-{}",
            sc.name().chars().take(10).collect::<String>(),
            &kind.name()[..4]
        ))?,
    };
    let out = opts.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(run.as_str()));
    // Both claims hold until every child is reaped: the run id on this host (a second launch
    // under a live id is refused here), then the output folder (one run writes into it).
    let _id_claim = transport.claim(&run)?;
    let _dir_claim = formation_runfiles::prepare_run_dir(&out, run.as_str(), &sc, opts.existing)?;
    let secret = RunSecret::generate()?;
    let realtime = shared.clock == crate::realtime::ClockMode::Realtime;
    // A real-time run can be steered from outside (`formation steer`): the secret stays in the
    // private run folder, readable by its owner only, while the run lasts.
    let secret_file = out.join(format!("{run}.secret"));
    if realtime {
        let _ = std::fs::remove_file(&secret_file);
        secret.write_file(&secret_file).with_context(|| format!("cannot write {}", secret_file.display()))?;
    }
    let exe = match &opts.exe {
        Some(e) => e.clone(),
        None => std::env::current_exe().context("cannot find the formation executable")?,
    };
    // Every child's spec: the shared options with the method resolved, its role and folder.
    let spec = |role: Role, transport_options: &serde_json::Value, remote: bool| RoleSpec {
        version: crate::role::ROLE_SPEC_VERSION,
        run: run.clone(),
        role,
        options: SharedOptions { method: Some(kind), ..shared.clone() },
        secret: secret.clone(),
        dir: out.clone(),
        log_stderr: remote,
        transport: transport.name().to_string(),
        transport_options: transport_options.clone(),
    };
    let mut team = match Team::start(&opts.placement, &exe, &sc.names, &out, spec) {
        Ok(t) => t,
        Err(e) => {
            let _ = transport.cleanup(&run);
            if realtime {
                let _ = std::fs::remove_file(&secret_file);
            }
            return Err(e);
        }
    };
    if !opts.quiet {
        eprintln!(
            "run {run}: coordinator and {n} agents started ({}, {}), logs in {}/",
            kind.name(),
            transport.name(),
            out.display()
        );
    }
    // In real time a dead robot is the run's business: the coordinator takes it for dead after
    // 2 × max_age, lets the others come to rest (at most 10 / b) and collects their reports; the
    // others get that long to follow.
    let agent_follow = if realtime {
        Duration::from_secs_f64(sc.comm.dead_after() + formation_sampled::sampled::rest_bound(&sc.comm) + 5.0)
    } else {
        Duration::from_secs(3)
    };
    let (interrupted, first_failed) = team.supervise(termination, agent_follow, opts.quiet);
    // Everyone is reaped; remove what the transport keeps of the run.
    let _ = transport.cleanup(&run);
    if realtime {
        let _ = std::fs::remove_file(&secret_file);
    }
    let procs = &team.procs;
    let coordinator = procs[0].status;
    let culprit = first_failed.filter(|&i| i > 0).and_then(|i| Some((i - 1, procs[i].status?)));
    let ended = Ended { coordinator, culprit, interrupted, unstarted: procs[0].unstarted() };
    let status = settle(&sc, kind, &run, &out, &ended, shared.timeout)?;
    let status = if status == EXIT_OK && procs.iter().any(|p| p.status.is_some_and(|s| !s.success())) {
        EXIT_PEER
    } else {
        status
    };
    Ok(Launched { run, out, status })
}

/// The processes of a run, in one process group led by the coordinator.
struct Team {
    procs: Vec<Proc>,
    pgid: i32,
}

impl Team {
    /// Starts the coordinator, then one agent per robot, each with its spec (`spec(role,
    /// transport options, remote)`). On a failure every child already started is killed and
    /// reaped.
    fn start(
        pl: &Placement,
        exe: &Path,
        names: &[String],
        out: &Path,
        spec: impl Fn(Role, &serde_json::Value, bool) -> RoleSpec,
    ) -> Result<Team> {
        let mut team = Team { procs: Vec::new(), pgid: 0 };
        let started = (|| -> Result<()> {
            let remote = !pl.coordinator_prefix.is_empty();
            let s = spec(Role::Coordinator, &pl.coordinator_options, remote);
            let log = out.join("coordinator.log");
            let child = spawn(&pl.coordinator_prefix, exe, "coordinator", &s, &log, 0)?;
            team.pgid = child.id() as i32;
            team.procs.push(Proc::new("coordinator".into(), &pl.coordinator_prefix, exe, child, log));
            for (k, name) in names.iter().enumerate() {
                let label = format!("agent {k} ({name})");
                let log = out.join(format!("agent-{k}.log"));
                let prefix = pl.agent_prefixes.get(k).map_or(&[][..], Vec::as_slice);
                let s = spec(Role::Agent(k as u32), &pl.agent_options, !prefix.is_empty());
                let child = spawn(prefix, exe, &label, &s, &log, team.pgid)?;
                team.procs.push(Proc::new(label, prefix, exe, child, log));
            }
            Ok(())
        })();
        if let Err(e) = started {
            // Every child already started is in the group: kill the group, reap each one.
            signal_group(team.pgid, libc::SIGKILL);
            for p in &mut team.procs {
                let _ = p.child.kill();
                let _ = p.child.wait();
            }
            return Err(e);
        }
        Ok(team)
    }

    /// Waits on every child, forwarding SIGINT/SIGTERM, and ends the stragglers once one has
    /// ended: the rest get `agent_follow` to follow (they see it gone and stop on their own), 1 s
    /// once the coordinator has ended (the run's outcome is written), then SIGCONT and SIGTERM
    /// (a stopped process handles SIGTERM only once continued), then SIGKILL 2 s later. Returns
    /// whether the launcher was interrupted, and the first child that failed before anyone else
    /// ended (the likely cause when the coordinator could not say: an agent killed before the
    /// run started, say).
    fn supervise(
        &mut self,
        termination: &Termination,
        agent_follow: Duration,
        quiet: bool,
    ) -> (bool, Option<usize>) {
        let mut interrupted = false;
        let mut grace: Option<(Clock, bool)> = None; // (since, SIGTERM already sent)
        let mut first_failed: Option<usize> = None;
        loop {
            let anyone_ended = self.procs.iter().any(|p| p.status.is_some());
            for (i, p) in self.procs.iter_mut().enumerate() {
                if p.status.is_some() {
                    continue;
                }
                if let Ok(Some(s)) = p.child.try_wait() {
                    p.status = Some(s);
                    if !anyone_ended && !s.success() && first_failed.is_none() {
                        first_failed = Some(i);
                    }
                    if !s.success() && !quiet {
                        eprintln!("  {} ended: {}", p.label, p.how_it_ended(&s));
                    }
                }
            }
            if self.procs.iter().all(|p| p.status.is_some()) {
                return (interrupted, first_failed);
            }
            if termination.requested() && !interrupted {
                interrupted = true;
                signal_group(self.pgid, libc::SIGTERM);
                grace = Some((Clock::now(), true));
            }
            let someone_ended = self.procs.iter().any(|p| p.status.is_some());
            let follow = if self.procs[0].status.is_some() { Duration::from_secs(1) } else { agent_follow };
            match grace {
                None if someone_ended => grace = Some((Clock::now(), false)),
                Some((since, false)) if since.elapsed() > follow => {
                    signal_group(self.pgid, libc::SIGCONT);
                    signal_group(self.pgid, libc::SIGTERM);
                    grace = Some((Clock::now(), true));
                }
                Some((since, true)) if since.elapsed() > Duration::from_secs(2) => {
                    signal_group(self.pgid, libc::SIGKILL)
                }
                _ => {}
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// How the processes of a run ended, as the launcher saw it.
struct Ended {
    /// The coordinator's status (`None`: never reaped).
    coordinator: Option<ExitStatus>,
    /// The agent (robot index) that failed first, before anyone else ended, and how.
    culprit: Option<(usize, ExitStatus)>,
    /// Whether the launcher was asked to stop (SIGINT/SIGTERM).
    interrupted: bool,
    /// Why the coordinator never ran, when it could not be started.
    unstarted: Option<String>,
}

/// After every process is gone: make sure the run folder says what happened, and pick the
/// launch's exit status (always one of the documented ones).
fn settle(
    sc: &Scenario,
    kind: MethodKind,
    run: &RunId,
    out: &Path,
    ended: &Ended,
    timeout: Duration,
) -> Result<u8> {
    let Ended { coordinator, culprit, interrupted, ref unstarted } = *ended;
    let code = coordinator.and_then(|s| s.code()).map(|c| c.clamp(0, 255) as u8);
    let documented = matches!(
        code,
        Some(EXIT_OK | EXIT_ERROR | EXIT_REFUSED | EXIT_NUMERICAL | EXIT_PEER | EXIT_TERMINATED)
    );
    let summary_ok = Summary::read(out).is_ok();
    if documented && summary_ok {
        return Ok(if interrupted { EXIT_TERMINATED } else { code.unwrap_or(EXIT_PEER) });
    }
    if code == Some(EXIT_REFUSED) {
        // Refused before the run began: nothing ran, nothing to summarize.
        return Ok(EXIT_REFUSED);
    }
    // The coordinator died (or ended without a summary): the trajectory it wrote keeps its
    // whole rows, and the launcher writes the summary from them.
    let how = coordinator.map_or("was never reaped".to_string(), |s| describe(&s));
    let path = out.join("trajectory.csv");
    if !path.exists() {
        // It ended before the run began: an empty trajectory (the header), so that every run
        // folder reads back.
        formation_runfiles::TrajectoryWriter::for_problem(out, &sc.names, &sc.problem)?.finish()?;
    }
    let rows = formation_runfiles::truncate_to_whole_rows(&path).unwrap_or(0);
    let first = culprit.map(|(k, s)| {
        format!(
            "{} ended first ({}), then ",
            formation_link::fault::who(Role::Agent(k as u32), &sc.names),
            describe(&s)
        )
    });
    let message = match unstarted {
        Some(why) => format!("the coordinator {why}; the trajectory keeps {rows} whole rows"),
        None => format!(
            "{}the coordinator ended without a summary ({how}); the trajectory keeps {rows} whole rows",
            first.unwrap_or_default()
        ),
    };
    let outcome = outcome_of(sc, &path);
    let mut summary = Summary::new(sc, kind, RunForm::MultiProcess, &outcome, Duration::ZERO, &path);
    if interrupted {
        summary.terminate();
    } else {
        summary.fail(RunFailure {
            step: None,
            t: outcome.metrics.samples.checked_sub(1).map(|_| outcome.metrics.t_final),
            robot: culprit.and_then(|(k, _)| sc.names.get(k).cloned()),
            cause: message.clone(),
            message: message.clone(),
        });
    }
    summary.runtime = Some(formation_runfiles::RuntimeSummary {
        run_id: run.as_str().to_string(),
        processes: sc.problem.n() + 1,
        wait: String::new(),
        timeout_s: timeout.as_secs_f64(),
        coordinator: formation_runfiles::CoordinatorReport { stages: 0, wait_s: 0.0, wait_max_s: 0.0 },
        agents: vec![None; sc.problem.n()],
        handshake: vec![],
    });
    summary.write(out)?;
    Ok(if interrupted { EXIT_TERMINATED } else { EXIT_PEER })
}

/// Metrics of the rows of a trajectory file, measured as the coordinator would have.
fn outcome_of(sc: &Scenario, path: &Path) -> Outcome {
    let p = &sc.problem;
    let mut acc = MetricsAccumulator::new(sc.sim.target_tolerance);
    let mut probe = Probe::new(p);
    let mut steps = 0;
    if let Ok(tr) = read_trajectory(path) {
        let mut kin = vec![RobotKinematics::default(); p.n()];
        for (i, &t) in tr.t.iter().enumerate() {
            for (r, k) in kin.iter_mut().enumerate() {
                let (q, v) = (tr.pos[r][i], tr.vel[r][i]);
                *k = RobotKinematics {
                    position: Vec2::new(q[0], q[1]),
                    velocity: Vec2::new(v[0], v[1]),
                    heading: tr.heading.get(r).map(|h| h[i]).filter(|h| h.is_finite()),
                };
            }
            match probe.measure(p, Instant { t, step_start: t }, &kin, tr.rcond[i]) {
                Ok(s) => acc.add(&s),
                Err(_) => break,
            }
            if let Some(rc) = tr.rcond[i] {
                acc.add_rcond(rc);
            }
            steps = i;
        }
    }
    Outcome { metrics: acc.metrics().clone(), steps, error: None }
}
