//! `ipc-barrier`: lock-step barrier benchmark over iceoryx2, all-to-all or star.
//!
//! ```text
//! ipc-barrier --procs N --rounds R [--shape all|star] [--wait STRATEGY] [options]
//! ```
//!
//! The launcher spawns N child processes of itself (`--child I`), each a process of a fresh run,
//! that perform R rounds of a barrier. All-to-all (the default): every agent publishes
//! `BarrierMsg { round, sender, data }` on one shared topic and waits until it has the same round
//! from every other agent. Star (`--shape star`): child 0 is the hub, the others are N − 1
//! leaves; every leaf publishes on its own uplink and waits for the hub's answer on its own
//! downlink, the hub waits for every uplink of the round, then answers each leaf
//! (formation_bench::star). The launcher waits on all children (killing them if one fails and the rest do not
//! exit within the grace period), removes stale resources of dead children, and prints the
//! barrier rate in rounds per second (the slowest agent's).
//!
//! Output is line-oriented and machine-readable (`KEY k=v ...`):
//! `RUN`, `SPAWNED`, `READY`, `RESULT`, `EXIT`, `CLEANUP`, `SUMMARY`.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use formation_bench::{Barrier, BarrierError, BarrierSetupError, StarHub, StarLeaf};
use formation_ipc::wait::parse_duration;
use formation_ipc::{Limits, Liveness, Participant, RecvError, Role, RunId, TopicOptions, WaitStrategy};

const USAGE: &str = "\
usage: ipc-barrier --procs N --rounds R [--wait STRATEGY] [options]

  --procs N              number of agent processes (>= 2)
  --rounds R             barrier rounds
  --shape SHAPE          all (one shared topic, all-to-all) | star (child 0 the hub, N - 1 leaves,
                         per-leaf uplink and downlink)   (default: all)
  --wait STRATEGY        spin[:SPINS] | yield[:POLLS] | ptb[:POLLS[:BLOCK]] | block   (default: ptb)
  --run ID               run id (default: generated)
  --round-timeout D      per-round deadline, e.g. 5s (default 5s)
  --startup-timeout D    time for all agents to connect (default 20s)
  --liveness D           liveness-check interval while waiting (default 50ms)
  --grace D              after a child failed, time the others get to exit on their own (default 3s)
  --max-time D           kill everything after this long (default 600s)
  --trace-dir DIR        each agent writes DIR/agent-<i>.trace: `sender round` per received message
  --no-notify            do not notify listeners after publishing (only valid with spin/yield)
  --work-us W            CPU work per agent per round before publishing, in microseconds
                         (calibrated by the launcher into a fixed iteration count)
  --cleanup-only         with --run: remove stale resources and files of that (finished) run, then exit
  --child I              (internal) run as agent I
";

/// The barrier's communication pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// One shared topic, every agent reads every other.
    All,
    /// A hub and leaves over per-leaf topics.
    Star,
}

#[derive(Debug, Clone)]
struct Args {
    procs: u32,
    shape: Shape,
    rounds: u64,
    wait: WaitStrategy,
    run: Option<RunId>,
    round_timeout: Duration,
    startup_timeout: Duration,
    liveness: Duration,
    grace: Duration,
    max_time: Duration,
    trace_dir: Option<String>,
    notify: bool,
    work_us: f64,
    work_iters: u64,
    cleanup_only: bool,
    child: Option<u32>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        procs: 0,
        shape: Shape::All,
        rounds: 0,
        wait: WaitStrategy::default(),
        run: None,
        round_timeout: Duration::from_secs(5),
        startup_timeout: Duration::from_secs(20),
        liveness: Duration::from_millis(50),
        grace: Duration::from_secs(3),
        max_time: Duration::from_secs(600),
        trace_dir: None,
        notify: true,
        work_us: 0.0,
        work_iters: 0,
        cleanup_only: false,
        child: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut val = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        let dur = |v: String| parse_duration(&v).map_err(|e| e.to_string());
        match flag.as_str() {
            "--procs" => a.procs = val()?.parse().map_err(|e| format!("--procs: {e}"))?,
            "--shape" => {
                a.shape = match val()?.as_str() {
                    "all" => Shape::All,
                    "star" => Shape::Star,
                    other => return Err(format!("--shape: {other:?} is neither all nor star")),
                }
            }
            "--rounds" => a.rounds = val()?.parse().map_err(|e| format!("--rounds: {e}"))?,
            "--wait" => a.wait = val()?.parse().map_err(|e| format!("--wait: {e}"))?,
            "--run" => a.run = Some(val()?.parse().map_err(|e| format!("--run: {e}"))?),
            "--round-timeout" => a.round_timeout = dur(val()?)?,
            "--startup-timeout" => a.startup_timeout = dur(val()?)?,
            "--liveness" => a.liveness = dur(val()?)?,
            "--grace" => a.grace = dur(val()?)?,
            "--max-time" => a.max_time = dur(val()?)?,
            "--trace-dir" => a.trace_dir = Some(val()?),
            "--no-notify" => a.notify = false,
            "--cleanup-only" => a.cleanup_only = true,
            "--work-us" => a.work_us = val()?.parse().map_err(|e| format!("--work-us: {e}"))?,
            "--work-iters" => a.work_iters = val()?.parse().map_err(|e| format!("--work-iters: {e}"))?,
            "--child" => a.child = Some(val()?.parse().map_err(|e| format!("--child: {e}"))?),
            "-h" | "--help" => return Err(String::new()),
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if a.cleanup_only {
        return if a.run.is_some() { Ok(a) } else { Err("--cleanup-only needs --run".into()) };
    }
    if a.procs < 2 {
        return Err("--procs must be at least 2".into());
    }
    if a.rounds == 0 {
        return Err("--rounds must be at least 1".into());
    }
    if !a.notify && a.wait.blocks() {
        return Err("--no-notify requires a non-blocking wait strategy (spin or yield)".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    init_logging();
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("ipc-barrier: {e}");
            }
            eprint!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    if args.cleanup_only {
        if let Some(run) = &args.run {
            cleanup(run);
        }
        return ExitCode::SUCCESS;
    }
    match args.child {
        Some(i) => ExitCode::from(child_main(&args, i)),
        None => ExitCode::from(launcher_main(&args)),
    }
}

fn init_logging() {
    // iceoryx2 logs through `tracing`; show warnings and errors on stderr.
    use formation_ipc::iceoryx2;
    use iceoryx2::prelude::{set_log_level_from_env_or, LogLevel};
    // Error by default: at Warn every process reports that no iceoryx2 config file exists.
    set_log_level_from_env_or(LogLevel::Error);
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::WARN)
        .try_init();
}

// ---------------------------------------------------------------------------------------------
// Child (agent) side
// ---------------------------------------------------------------------------------------------

/// Exit codes of an agent.
mod code {
    pub const OK: u8 = 0;
    pub const SETUP: u8 = 10;
    pub const PEER_DEAD: u8 = 11;
    pub const TIMEOUT: u8 = 12;
    pub const PROTOCOL: u8 = 13;
    pub const TERMINATED: u8 = 14;
    pub const IPC: u8 = 15;
    pub const ORPHANED: u8 = 16;
}

/// Deterministic payload of `sender` in `round`, checked by the receivers.
fn expected_data(round: u64, sender: u32) -> [f64; 4] {
    let r = round as f64;
    let s = f64::from(sender);
    [r, s, r * 0.5 + s * 1000.0, -r - s / 7.0]
}

/// A fixed amount of CPU work: `iters` rounds of a xorshift/float kernel.
fn work(iters: u64, seed: u64) -> f64 {
    let mut x = seed | 1;
    let mut acc = 0.0f64;
    for _ in 0..iters {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        acc = acc * 0.999_999 + (x >> 11) as f64 * 1e-16;
    }
    std::hint::black_box(acc)
}

/// Iterations of [`work`] per microsecond on this machine (best of several short samples, so
/// that preemption by other processes does not distort it).
fn calibrate_work() -> f64 {
    let iters = 200_000;
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t = Instant::now();
        work(iters, 7);
        best = best.min(t.elapsed().as_secs_f64());
    }
    iters as f64 / (best * 1e6)
}

/// CPU time consumed by this process so far (from /proc/self/schedstat, in seconds).
fn cpu_secs() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn open_fds() -> Option<usize> {
    // read_dir holds one descriptor itself while iterating.
    std::fs::read_dir("/proc/self/fd").ok().map(|d| d.count().saturating_sub(1))
}

fn out(line: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(stdout, "{line}");
    let _ = stdout.flush();
}

/// Runs agent `me`; every iceoryx2 object is dropped before this returns.
fn child_main(args: &Args, me: u32) -> u8 {
    let Some(run) = args.run.clone() else {
        out(format_args!("RESULT agent={me} status=setup-error msg=\"--child needs --run\""));
        return code::SETUP;
    };
    if args.shape == Shape::Star {
        return star_child(args, &run, me);
    }
    let parent = std::os::unix::process::parent_id();
    let participant = match Participant::join(&run, Role::Agent(me)) {
        Ok(p) => p,
        Err(e) => {
            out(format_args!("RESULT agent={me} status=setup-error msg=\"{e}\""));
            return code::SETUP;
        }
    };
    let mut options = TopicOptions::new(Limits::for_agents(args.procs as usize)).wait(args.wait);
    options.liveness_interval = args.liveness;
    options.notify = args.notify;
    let mut barrier = match Barrier::new(&participant, args.procs, "barrier", options) {
        Ok(b) => b,
        Err(e) => {
            out(format_args!("RESULT agent={me} status=setup-error msg=\"{e}\""));
            return match e {
                BarrierSetupError::BadRole { .. } => code::SETUP,
                BarrierSetupError::Open(_) | BarrierSetupError::FanIn(_) => code::IPC,
            };
        }
    };
    if args.trace_dir.is_some() {
        barrier.enable_trace();
    }
    if let Err(e) = barrier.wait_ready(Instant::now() + args.startup_timeout) {
        return report_error(me, 0, &BarrierError::Recv(e));
    }
    out(format_args!("READY agent={me} pid={}", std::process::id()));

    let start = Instant::now();
    let cpu_start = cpu_secs().unwrap_or(0.0);
    for round in 0..args.rounds {
        if args.work_iters > 0 {
            work(args.work_iters, round ^ u64::from(me));
        }
        if round % 64 == 0 && std::os::unix::process::parent_id() != parent {
            out(format_args!("RESULT agent={me} status=orphaned round={round}"));
            return code::ORPHANED;
        }
        let msgs = match barrier.step(expected_data(round, me), Instant::now() + args.round_timeout) {
            Ok(m) => m,
            Err(e) => return report_error(me, round, &e),
        };
        if msgs.len() != args.procs as usize {
            out(format_args!(
                "RESULT agent={me} status=protocol round={round} msg=\"{} messages\"",
                msgs.len()
            ));
            return code::PROTOCOL;
        }
        for m in &msgs {
            if m.round != round || m.data != expected_data(round, m.sender) {
                out(format_args!(
                    "RESULT agent={me} status=protocol round={round} msg=\"bad message {m:?}\""
                ));
                return code::PROTOCOL;
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let cpu = cpu_secs().map_or(0.0, |c| c - cpu_start);
    let fds = open_fds().map_or_else(|| "?".to_owned(), |n| n.to_string());

    if let (Some(dir), Some(trace)) = (&args.trace_dir, barrier.trace()) {
        let path = std::path::Path::new(dir).join(format!("agent-{me}.trace"));
        let mut text = String::with_capacity(trace.len() * 12);
        for (sender, round) in trace {
            text.push_str(&format!("{sender} {round}\n"));
        }
        if let Err(e) = std::fs::write(&path, text) {
            out(format_args!("RESULT agent={me} status=io-error msg=\"{}: {e}\"", path.display()));
            return code::IPC;
        }
    }
    out(format_args!(
        "RESULT agent={me} status=ok rounds={} secs={secs:.6} rps={:.1} cpu={cpu:.6} fds={fds}",
        args.rounds,
        args.rounds as f64 / secs
    ));
    drop(barrier);
    drop(participant);
    code::OK
}

/// Runs child `me` of a star: 0 the hub, the others leaf `me - 1`.
fn star_child(args: &Args, run: &RunId, me: u32) -> u8 {
    let leaves = args.procs - 1;
    let role = if me == 0 { Role::Coordinator } else { Role::Agent(me - 1) };
    let parent = std::os::unix::process::parent_id();
    // The hub holds 2 (N - 1) services of about a dozen descriptors each.
    let _ = formation_link::host::raise_nofile();
    // Full liveness listings as seldom as the runtime's (each reads every node of the run).
    let full = formation_ipc::transport::full_liveness_interval(args.procs as usize);
    let participant = match Participant::join(run, role) {
        Ok(p) => p.with_full_liveness_interval(full),
        Err(e) => {
            out(format_args!("RESULT agent={me} status=setup-error msg=\"{e}\""));
            return code::SETUP;
        }
    };
    let mut options = TopicOptions::new(Limits::for_ports(1, 1)).wait(args.wait);
    options.liveness_interval = args.liveness;
    options.notify = args.notify;
    // One process is one of the two; boxed, since a leaf holds three times a hub's bytes.
    enum End {
        Hub(Box<StarHub>),
        Leaf(Box<StarLeaf>),
    }
    let end = if me == 0 {
        StarHub::new(&participant, leaves, options).map(|h| End::Hub(Box::new(h)))
    } else {
        StarLeaf::new(&participant, leaves, options).map(|l| End::Leaf(Box::new(l)))
    };
    let mut end = match end {
        Ok(e) => e,
        Err(e) => {
            out(format_args!("RESULT agent={me} status=setup-error msg=\"{e}\""));
            return code::IPC;
        }
    };
    let ready_by = Instant::now() + args.startup_timeout;
    let ready = match &mut end {
        End::Hub(h) => h.wait_ready(ready_by),
        End::Leaf(l) => l.wait_ready(ready_by),
    };
    if let Err(e) = ready {
        return report_error(me, 0, &e);
    }
    out(format_args!("READY agent={me} pid={}", std::process::id()));
    // The clock starts once round 0 is done: before it, a leaf waits for the slowest one to
    // open its topics, which is startup, not a round.
    let mut start = Instant::now();
    let mut cpu_start = cpu_secs().unwrap_or(0.0);
    for round in 0..args.rounds {
        if round == 1 {
            start = Instant::now();
            cpu_start = cpu_secs().unwrap_or(0.0);
        }
        if args.work_iters > 0 {
            work(args.work_iters, round ^ u64::from(me));
        }
        if round % 64 == 0 && std::os::unix::process::parent_id() != parent {
            out(format_args!("RESULT agent={me} status=orphaned round={round}"));
            return code::ORPHANED;
        }
        // A leaf is ready once the hub opened its topics; the hub is ready once every leaf
        // opened its own, which may take the whole startup: round 0 gets that time too.
        let slack = if round == 0 { args.startup_timeout } else { Duration::ZERO };
        let deadline = Instant::now() + args.round_timeout + slack;
        let r = match &mut end {
            End::Hub(h) => h.step(deadline).and_then(|ups| {
                match ups
                    .iter()
                    .enumerate()
                    .find(|(i, m)| m.is_none_or(|m| m.data != expected_data(round, *i as u32)))
                {
                    None => Ok(()),
                    Some((i, m)) => Err(BarrierError::Protocol {
                        round,
                        what: "a leaf's uplink with other data",
                        msg: m.unwrap_or(formation_bench::BarrierMsg {
                            round,
                            sender: i as u32,
                            data: [0.0; 4],
                        }),
                    }),
                }
            }),
            End::Leaf(l) => l.step(expected_data(round, me - 1), deadline).map(|_| ()),
        };
        if let Err(e) = r {
            return report_error(me, round, &e);
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let cpu = cpu_secs().map_or(0.0, |c| c - cpu_start);
    let fds = open_fds().map_or_else(|| "?".to_owned(), |n| n.to_string());
    let timed = args.rounds.saturating_sub(1).max(1);
    out(format_args!(
        "RESULT agent={me} status=ok rounds={timed} secs={secs:.6} rps={:.1} cpu={cpu:.6} fds={fds}",
        timed as f64 / secs
    ));
    drop(end);
    drop(participant);
    code::OK
}

fn report_error(me: u32, round: u64, e: &BarrierError) -> u8 {
    match e {
        BarrierError::Recv(RecvError::PeerDead { name, evidence }) => {
            out(format_args!(
                "RESULT agent={me} status=peer-dead peer={name} evidence={evidence:?} round={round}"
            ));
            code::PEER_DEAD
        }
        BarrierError::Recv(RecvError::Timeout { waited, awaited }) => {
            out(format_args!(
                "RESULT agent={me} status=timeout round={round} waited={waited:?} awaited={}",
                awaited.join(",")
            ));
            code::TIMEOUT
        }
        BarrierError::Recv(RecvError::Terminated) => {
            out(format_args!("RESULT agent={me} status=terminated round={round}"));
            code::TERMINATED
        }
        BarrierError::Protocol { .. } => {
            out(format_args!("RESULT agent={me} status=protocol round={round} msg=\"{e}\""));
            code::PROTOCOL
        }
        other => {
            out(format_args!("RESULT agent={me} status=ipc-error round={round} msg=\"{other}\""));
            code::IPC
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Launcher side
// ---------------------------------------------------------------------------------------------

struct Agent {
    index: u32,
    child: Child,
    pid: u32,
    exit: Option<std::process::ExitStatus>,
}

fn child_args(args: &Args, run: &RunId, i: u32) -> Vec<String> {
    let fmt = formation_ipc::wait::format_duration;
    let mut v = vec![
        "--child".to_owned(),
        i.to_string(),
        "--run".to_owned(),
        run.to_string(),
        "--procs".to_owned(),
        args.procs.to_string(),
        "--shape".to_owned(),
        match args.shape {
            Shape::All => "all",
            Shape::Star => "star",
        }
        .to_owned(),
        "--rounds".to_owned(),
        args.rounds.to_string(),
        "--wait".to_owned(),
        args.wait.to_string(),
        "--round-timeout".to_owned(),
        fmt(args.round_timeout),
        "--startup-timeout".to_owned(),
        fmt(args.startup_timeout),
        "--liveness".to_owned(),
        fmt(args.liveness),
    ];
    if let Some(d) = &args.trace_dir {
        v.push("--trace-dir".to_owned());
        v.push(d.clone());
    }
    if !args.notify {
        v.push("--no-notify".to_owned());
    }
    if args.work_iters > 0 {
        v.push("--work-iters".to_owned());
        v.push(args.work_iters.to_string());
    }
    v
}

fn kill_and_reap(agents: &mut [Agent]) {
    for a in agents.iter_mut().filter(|a| a.exit.is_none()) {
        let _ = a.child.kill();
    }
    for a in agents.iter_mut().filter(|a| a.exit.is_none()) {
        if let Ok(status) = a.child.wait() {
            a.exit = Some(status);
            print_exit(a);
        }
    }
}

fn print_exit(a: &Agent) {
    use std::os::unix::process::ExitStatusExt;
    match a.exit {
        Some(s) if s.code().is_some() => {
            out(format_args!("EXIT agent={} pid={} code={}", a.index, a.pid, s.code().unwrap_or(-1)))
        }
        Some(s) => {
            out(format_args!("EXIT agent={} pid={} signal={}", a.index, a.pid, s.signal().unwrap_or(0)))
        }
        None => {}
    }
}

fn launcher_main(args: &Args) -> u8 {
    let mut args = args.clone();
    if args.work_us > 0.0 && args.work_iters == 0 {
        let per_us = calibrate_work();
        args.work_iters = (args.work_us * per_us).round().max(1.0) as u64;
        out(format_args!("WORK us={} iters={} iters_per_us={per_us:.1}", args.work_us, args.work_iters));
    }
    let args = &args;
    let run = match args.run.clone().map_or_else(|| RunId::unique("bar"), Ok) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("ipc-barrier: {e}");
            return 2;
        }
    };
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("ipc-barrier: cannot locate own executable: {e}");
            return 2;
        }
    };
    out(format_args!("RUN id={run} procs={} rounds={} wait={}", args.procs, args.rounds, args.wait));

    let (tx, rx) = mpsc::channel::<(u32, String)>();
    let mut agents: Vec<Agent> = Vec::new();
    let mut readers = Vec::new();
    for i in 0..args.procs {
        match Command::new(&exe)
            .args(child_args(args, &run, i))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
        {
            Ok(mut child) => {
                let pid = child.id();
                out(format_args!("SPAWNED agent={i} pid={pid}"));
                if let Some(stdout) = child.stdout.take() {
                    let tx = tx.clone();
                    readers.push(std::thread::spawn(move || {
                        for line in BufReader::new(stdout).lines() {
                            let Ok(line) = line else { break };
                            out(format_args!("{line}"));
                            let _ = tx.send((i, line));
                        }
                    }));
                }
                agents.push(Agent { index: i, child, pid, exit: None });
            }
            Err(e) => {
                eprintln!("ipc-barrier: spawning agent {i} failed: {e}");
                kill_and_reap(&mut agents);
                cleanup(&run);
                return 1;
            }
        }
    }
    drop(tx);

    // Wait for all children; on the first failure give the others `grace` to notice and exit.
    let start = Instant::now();
    let mut first_failure: Option<Instant> = None;
    loop {
        let mut running = 0;
        for a in agents.iter_mut().filter(|a| a.exit.is_none()) {
            match a.child.try_wait() {
                Ok(Some(status)) => {
                    a.exit = Some(status);
                    print_exit(a);
                    if !status.success() && first_failure.is_none() {
                        first_failure = Some(Instant::now());
                    }
                }
                Ok(None) => running += 1,
                Err(e) => {
                    eprintln!("ipc-barrier: waiting for agent {} failed: {e}", a.index);
                    first_failure.get_or_insert_with(Instant::now);
                    running += 1;
                }
            }
        }
        if running == 0 {
            break;
        }
        let grace_over = first_failure.is_some_and(|t| t.elapsed() >= args.grace);
        if grace_over || start.elapsed() >= args.max_time {
            eprintln!("ipc-barrier: killing {running} remaining agent(s)");
            kill_and_reap(&mut agents);
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    for r in readers {
        let _ = r.join();
    }
    cleanup(&run);

    // Summary from the RESULT lines.
    let mut rps: Vec<f64> = Vec::new();
    let mut cpu_total = 0.0;
    let mut ok = 0;
    for (_, line) in rx.try_iter() {
        if line.starts_with("RESULT ") && line.contains(" status=ok ") {
            ok += 1;
            if let Some(v) = field(&line, "rps").and_then(|v| v.parse::<f64>().ok()) {
                rps.push(v);
            }
            cpu_total += field(&line, "cpu").and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
        }
    }
    let all_ok = ok == args.procs as usize && agents.iter().all(|a| a.exit.is_some_and(|s| s.success()));
    let min_rps = rps.iter().copied().fold(f64::INFINITY, f64::min);
    if all_ok {
        out(format_args!(
            "SUMMARY status=ok run={run} procs={} rounds={} wait={} rounds_per_sec={min_rps:.1} cpu_us_per_round={:.1}",
            args.procs,
            args.rounds,
            args.wait,
            cpu_total * 1e6 / args.rounds as f64
        ));
        0
    } else {
        out(format_args!(
            "SUMMARY status=failed run={run} procs={} rounds={} wait={} ok_agents={ok}",
            args.procs, args.rounds, args.wait
        ));
        1
    }
}

fn cleanup(run: &RunId) {
    match Liveness::new(run).cleanup_stale(Duration::from_secs(1)) {
        Ok(report) => {
            let failed: Vec<String> = report.failed.iter().map(|(n, e)| format!("{n}:{e:?}")).collect();
            out(format_args!("CLEANUP removed={} failed={}", report.removed.join(","), failed.join(",")));
        }
        Err(e) => out(format_args!("CLEANUP error=\"{e}\"")),
    }
    match formation_ipc::purge_run_files(run) {
        Ok(removed) => {
            let names: Vec<String> = removed
                .iter()
                .map(|p| p.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()))
                .collect();
            out(format_args!("PURGE removed={}", names.join(",")));
        }
        Err(e) => out(format_args!("PURGE error=\"{e}\"")),
    }
}

fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    line.split_whitespace().find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
}
