//! `formation`: plan the motion of a robot formation through a potential field.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use formation::run::{execute, human_summary, RunOptions};
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;
use formation_ipc::Iceoryx2;
use formation_link::{RunId, RunSecret, Termination};
use formation_runtime::{agent, coordinator, launch, logging, RunSpec};
use formation_runtime::{EXIT_ERROR, EXIT_NUMERICAL, EXIT_OK, EXIT_REFUSED};
use formation_scenario::{Form, Overrides, Scenario, ScenarioError};
use formation_zenoh::Zenoh;

/// Plan the motion of a team of robots keeping a rigid formation through a field of obstacles.
///
/// Each robot descends an artificial potential field (attraction to the target, FIRAS or Ge–Cui
/// obstacles, or a Rimon–Koditschek navigation function) while distance constraints between
/// robots are enforced by one of three methods: I Lagrange multipliers (`lagrange`), II penalty
/// springs (`penalty`), III constraint-manifold projection (`projection`).
///
/// Every robot can run as its own process (`launch`): agents exchange their state over iceoryx2
/// shared memory on one host, or over Zenoh across hosts (`--transport zenoh`), a coordinator
/// does Method I's λ solve and Method III's projection, and the result equals the
/// single-process `run` bit for bit.
///
/// Exit status: 0 success, 1 error (I/O, bad options), 2 invalid scenario, refused handshake, or
/// a host that cannot carry the run (file descriptors, /dev/shm), 3 the run stopped on a
/// numerical failure (its outputs up to the failure are written), 4 a process of a
/// multi-process run died, stalled or broke the protocol, 130 interrupted.
#[derive(Parser, Debug)]
#[command(name = "formation", version, about, long_about, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "Examples:
  formation launch configs/ch7-case2.toml                    # one process per robot
  formation launch configs/ch7-case2.toml --transport zenoh --plain-tcp   # over Zenoh, loopback
  formation launch configs/ch7-case2.toml --transport zenoh --hosts hosts.toml \
      --tls-ca ca.pem --tls-cert team.pem --tls-key team.key  # across hosts (see README)
  formation launch configs/ch7-case2.toml --clock realtime   # ... each on its own real clock
  formation steer runs/<run folder> --target 1,3             # move a real-time run's target
  formation run configs/ch7-case1.toml
  formation run configs/ch7-case2.toml --method projection --out /tmp/c2
  formation run configs/ch7-case2.toml --clock sampled       # every robot on its own clock
  formation study comm configs/ch7-case2.toml --out /tmp/s   # delay and loss per method
  formation run configs/ch7-case1.toml --method penalty --integrator rk4 --dt 0.0005
  formation plot runs/<run folder>                           # draw a run
  formation view runs/<run folder>                           # the replay page (HTML)
  formation export runs/<run folder> --mcap run.mcap         # for Foxglove / Rerun
  formation summary runs/<run folder>                        # the summary again
  formation validate configs/*.toml
  formation rigidity configs/strip10.toml                    # is the formation rigid?";

/// `--clock`.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum ClockArg {
    /// Every process at every integration stage.
    Lockstep,
    /// Every robot on its own virtual clock (one process).
    Sampled,
    /// Every robot on its own real clock (one process each).
    Realtime,
}

impl From<ClockArg> for formation_runtime::realtime::ClockMode {
    fn from(c: ClockArg) -> Self {
        match c {
            ClockArg::Lockstep => Self::Lockstep,
            ClockArg::Sampled => Self::Sampled,
            ClockArg::Realtime => Self::Realtime,
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Plan a scenario in one process; write trajectory.csv and summary.json.
    ///
    /// Outputs go to --out, or to runs/<scenario>-<method>-<timestamp>/. trajectory.csv has
    /// t, then x, y, vx, vy of every robot, then the formation error (7.4); summary.json has the
    /// metrics (formation error max/mean/final, constraint residual, centroid distance to the
    /// target, clearance, minimum reciprocal condition number), steps, wall time, and every
    /// resolved parameter. Runs longer than a second show their progress on stderr (simulated
    /// time, steps/s, time left): one line redrawn on a terminal, a plain line every 2 s
    /// otherwise.
    Run {
        /// Scenario file (TOML; see configs/ and docs/scenario-format.md).
        scenario: PathBuf,
        /// Constrained-dynamics method (default: the scenario's `[scenario].method`).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        #[command(flatten)]
        time: TimeArgs,
        /// Output folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress, no summary on stdout.
        #[arg(long, short)]
        quiet: bool,
        /// Also write the run as an MCAP recording (see `formation export`).
        #[arg(long, value_name = "FILE")]
        mcap: Option<PathBuf>,
        /// Evaluate the split form (what the multi-process runtime computes, default) or the
        /// thesis's centralized matrix form; they agree to round-off.
        #[arg(long, value_enum, default_value = "split")]
        form: FormArg,
        /// lockstep: every robot at every integration stage (the thesis's model); sampled: every
        /// robot's controller on its own virtual clock (`[control]`), messages through the
        /// network model (`[network]`), deterministic (same seed, same bytes).
        #[arg(long, value_enum, default_value = "lockstep")]
        clock: ClockArg,
        /// Seed of the network model (default `[network].seed`, else 1).
        #[arg(long)]
        seed: Option<u64>,
        /// --out may hold an earlier run's results: replace them (without it, such a folder is
        /// refused). A folder another run is writing into is refused either way.
        #[arg(long)]
        replace: bool,
    },
    /// Run a scenario with every robot as its own process (coordinator + one agent per robot).
    ///
    /// Starts `formation coordinator` and N × `formation agent` for the scenario's N robots,
    /// waits on every child and exits with the run's status. Ctrl-C or SIGTERM stops every child.
    /// Outputs and logs go to --out, or runs/<run id>/: trajectory.csv and summary.json as for
    /// `formation run` (plus per-agent message counts and wait times), coordinator.log and
    /// agent-<k>.log (filtered by RUST_LOG, default info).
    ///
    /// Over Zenoh (`--transport zenoh`) the coordinator is the router and listens on --listen
    /// (default: a free port on 127.0.0.1), every agent connects to it; with --hosts FILE each
    /// process is started on its own host through the command prefix the file gives (`ssh
    /// robot3`, `ip netns exec robot3`), and its log still comes back to the local run folder.
    /// Plain TCP needs --plain-tcp; otherwise give --tls-ca/--tls-cert/--tls-key (mutual TLS).
    Launch {
        /// Scenario file.
        scenario: PathBuf,
        /// Method (default: the scenario's).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        /// Output and log folder (default runs/<run id>/).
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        time: TimeArgs,
        #[command(flatten)]
        rt: RuntimeArgs,
        /// Run id (default: a fresh one from the scenario, method, pid and time).
        #[arg(long)]
        run: Option<String>,
        /// No progress lines.
        #[arg(long, short)]
        quiet: bool,
        /// Also write the run as an MCAP recording when it ends (see `formation export`).
        #[arg(long, value_name = "FILE")]
        mcap: Option<PathBuf>,
        /// Where each process runs (TOML: the coordinator's address and, per role, the command
        /// prefix that reaches its host; see `formation_runtime::launch::Placement`). Needs
        /// --transport zenoh.
        #[arg(long, value_name = "FILE")]
        hosts: Option<PathBuf>,
        /// --out may hold an earlier run's results: replace them (without it, such a folder is
        /// refused). A folder another run is writing into is refused either way.
        #[arg(long)]
        replace: bool,
    },
    /// One robot of a multi-process run (started by `launch` or scripts/launch.sh).
    Agent {
        /// Scenario file (the same one as every other process of the run).
        scenario: PathBuf,
        /// Run id shared by the processes of one run.
        #[arg(long)]
        run: String,
        /// Robot index (0-based, scenario order).
        #[arg(long)]
        robot: usize,
        /// Method (default: the scenario's).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        /// Folder of agent-<k>.log (default runs/<run id>/).
        #[arg(long = "log-dir")]
        log_dir: Option<PathBuf>,
        /// Log to standard error instead of a file (how `launch --hosts` keeps remote logs).
        #[arg(long)]
        log_stderr: bool,
        #[command(flatten)]
        time: TimeArgs,
        #[command(flatten)]
        rt: RuntimeArgs,
        #[command(flatten)]
        secret: SecretArgs,
    },
    /// The coordinator of a multi-process run (started by `launch` or scripts/launch.sh).
    Coordinator {
        /// Scenario file.
        scenario: PathBuf,
        /// Run id shared by the processes of one run.
        #[arg(long)]
        run: String,
        /// Method (default: the scenario's).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        /// Output folder (trajectory.csv, summary.json, coordinator.log; default runs/<run id>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Log to standard error instead of a file (how `launch --hosts` keeps remote logs).
        #[arg(long)]
        log_stderr: bool,
        #[command(flatten)]
        time: TimeArgs,
        #[command(flatten)]
        rt: RuntimeArgs,
        #[command(flatten)]
        secret: SecretArgs,
    },
    /// Move the target of a running real-time run (`launch --clock realtime`).
    ///
    /// Sends an authenticated request (sealed with the run's secret, which a real-time launch
    /// keeps in RUN/<run id>.secret, readable by its owner only, while the run lasts) through the
    /// run folder's mailbox; the coordinator checks it, tells every robot from when the new
    /// target holds, and the team follows. The trajectory's target.x, target.y and
    /// tracking_error columns show the change. Run it as the user who launched the run, on the
    /// coordinator's host. Exit 0 once the run took the request, 1 otherwise.
    ///
    /// Examples:
    ///   formation launch configs/ch7-case2.toml --clock realtime --out /tmp/rt &
    ///   formation steer /tmp/rt --target 1,3
    Steer {
        /// The run folder of the running real-time run (its --out, or runs/<run id>/).
        run_dir: PathBuf,
        /// The new target, x,y.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        target: [f64; 2],
    },
    /// Remove the shared-memory files iceoryx2 keeps of finished or crashed runs.
    ///
    /// `formation launch` does this itself; use it after scripts/launch.sh or a crash. Runs with
    /// a live process are never touched.
    Purge {
        /// The run to clean up (default: every run whose processes are all dead).
        #[arg(long)]
        run: Option<String>,
    },
    /// Draw a run: the workspace to scale with potential contours, obstacles, the target and the
    /// robots' paths (A green, B red, C blue), and the formation error against time (log axis).
    ///
    /// Writes workspace.{svg,png} and formation_error.{svg,png} into the run's folder.
    Plot {
        /// A run folder written by `formation run` or `formation launch`.
        run_dir: PathBuf,
        /// The scenario (default: the file named in the run's summary.json).
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Write a run's replay page: one self-contained HTML file to open in a browser.
    ///
    /// The workspace to scale over the potential's contour lines, the obstacles and the target
    /// (where they are at the cursor's time), every robot with its trail and heading, and the
    /// formation edges coloured by their length error; play/pause, speed, a time slider and
    /// single-row steps (← →, space); below, the formation error against time (log axis; click
    /// to jump). The readout lists every robot's position, velocity and heading from the CSV's
    /// row nearest the cursor, exactly. A failed run's failure time is marked. Works for `run`
    /// and `launch` folders; no network, no external script.
    ///
    /// Examples:
    ///   formation view runs/ch7-case2-lagrange-20250101T120000Z      # writes <run>/replay.html
    ///   formation view /tmp/c2 --html /tmp/c2.html
    ///   formation view /tmp/copied-run --scenario configs/ch7-case2.toml
    View {
        /// A run folder written by `formation run` or `formation launch`.
        run_dir: PathBuf,
        /// The page to write (default <RUN_DIR>/replay.html).
        #[arg(long)]
        html: Option<PathBuf>,
        /// The scenario (default: the file named in the run's summary.json).
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Write a run as an MCAP recording for Foxglove, Lichtblick or Rerun.
    ///
    /// One file with Foxglove's published schemas (protobuf): every robot's pose (`/robots`,
    /// foxglove.PosesInFrame) and frame transform (`/tf`, world → robot name) at every row, the
    /// formation edges coloured by length error and the obstacles, target and workspace as scene
    /// entities (`/formation`, `/world`), formation error, constraint residual and rcond as
    /// numeric series (`/metrics`), a failure as a log message (`/events`); the scenario file
    /// and summary.json attached, the run's facts as metadata. Log time is simulated time.
    ///
    /// Examples:
    ///   formation export runs/<run folder> --mcap /tmp/run.mcap
    ///   formation run configs/ch7-case2.toml --mcap /tmp/c2.mcap       # written when the run ends
    ///   formation launch configs/ch7-case2.toml --mcap /tmp/c2.mcap    # after the run ends
    Export {
        /// A run folder written by `formation run` or `formation launch`.
        run_dir: PathBuf,
        /// The MCAP file to write.
        #[arg(long, value_name = "FILE")]
        mcap: PathBuf,
        /// The scenario (default: the file named in the run's summary.json).
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Print the summary of a run folder again: what `formation run` prints at the end.
    ///
    /// Reads <RUN_DIR>/summary.json (written by `formation run` and `formation launch`, failed
    /// runs included) and prints status, formation error, residual, distance to the target,
    /// clearance and conditioning.
    ///
    /// Examples:
    ///   formation summary runs/ch7-case2-lagrange-20250101T120000Z
    ///   formation summary /tmp/case4        # a failed run: the cause, step and time
    Summary {
        /// A run folder.
        run_dir: PathBuf,
    },
    /// Print the number of robots of a scenario (for scripts).
    Robots {
        /// Scenario file.
        scenario: PathBuf,
    },
    /// Check scenario files and report every problem found, without running them.
    Validate {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
    /// Reproduce the thesis's results: every case study, table and sweep, beside the thesis's.
    ///
    /// Runs chapter 5 and 7 case studies under every method, the K_s and σ sweeps of Figs. 7-3 …
    /// 7-14, the experiments behind each explanation, times every method and reruns each chapter 7
    /// case with one process per robot; writes <out>/report.md (Tables 7-5, 7-6, 7-7 beside ours,
    /// with one sentence per difference) and <out>/figures/*.svg|png. Run it from the repository
    /// (it reads configs/); it takes about a minute and prints progress on stderr. The same build
    /// reproduces every table and figure exactly, except the measured times.
    Report {
        /// Output folder.
        #[arg(long, default_value = "docs/results")]
        out: PathBuf,
        /// Fewer sweep points, one timing run, no multi-process reruns (for a quick look).
        #[arg(long)]
        quick: bool,
    },
    /// Find every critical point of a scenario's navigation function and plot it (thesis §4.6).
    ///
    /// The critical points of φ (4.17) in the free space are found by Newton's method on ∇φ
    /// with the analytic Hessian, from seeds on a grid and on rings around every obstacle, and
    /// printed with φ, the Hessian's eigenvalues and their kind (minimum, saddle, maximum). φ is
    /// a navigation function when the target is its only minimum; saddles are unavoidable (at
    /// least one per obstacle), and #min − #saddle + #max = 1 − M checks that none was missed.
    /// Writes <out>/field.svg and field.png (contours, points marked) and surface.png (3D);
    /// --html FILE writes the interactive designer instead (drag obstacles and the target,
    /// move the κ slider, export the world as a scenario). Exit 2 without a navigation term.
    Field(formation::field_cmd::FieldArgs),
    /// Studies beyond the thesis. `study comm SCENARIO`: sweep controller period, network delay
    /// and loss under each method with every robot on its own sampled clock; writes
    /// <out>/comm.csv, margins.csv (each method's delay margin: the largest delay at which it
    /// completes within 3 × its zero-delay formation error) and error/target figures.
    Study(formation::study::StudyArgs),
    /// Scan κ and report the smallest one whose only minimum is the target.
    ///
    /// For κ = --from, --from + --step, …, --to: the critical points of φ (4.17), found as by
    /// `formation field`, then the smallest κ without a spurious minimum and whether every
    /// larger κ scanned stays without (Rimon–Koditschek: large enough κ always do; smaller ones
    /// need not, and need not in order). --brief prints one line per κ, --csv every point.
    Kappa(formation::field_cmd::KappaArgs),
    /// Say whether a scenario's constraints hold the formation rigidly, and what to add or remove.
    ///
    /// n robots in the plane have 2n degrees of freedom, 3 of them rigid motion, so a rigid
    /// formation needs at least 2n − 3 independent distance constraints. The (2,3) pebble game
    /// (Laman's theorem) tells which edges are independent and which are redundant (their ends are
    /// already held rigidly by earlier edges: they are named), how many degrees of freedom are
    /// missing, and which short edges would add them. The rank of the rigidity matrix at the
    /// positions (up to 200 robots) also catches special positions such as three robots on a line,
    /// which are Laman-rigid but not rigid. Redundant edges make Methods I and III impossible
    /// (J M⁻¹ Jᵀ and J_d become singular); flexible formations, such as chains, run under every
    /// method.
    ///
    /// With `shape = "initial"` (or a list of points) in [formation] and no edges, the program
    /// chooses 2n − 3 short, well-conditioned constraints by Henneberg steps; this command prints
    /// them as an `edges = [...]` block to paste into the file. Exit 2 for an invalid scenario.
    ///
    /// Examples:
    ///   formation rigidity configs/strip10.toml
    ///   formation rigidity my-team.toml > chosen.txt     # shape = "initial": the chosen edges
    Rigidity(formation::rigidity_cmd::RigidityArgs),
}

/// Command-line values that replace the scenario's `[time]` (validated with the file's rules).
#[derive(clap::Args, Debug, Clone, Default)]
struct TimeArgs {
    /// Fixed-step integrator (default: the scenario's; dp5 is the thesis's ode5).
    #[arg(long, value_enum)]
    integrator: Option<IntegratorArg>,
    /// Step size in seconds (default: the scenario's).
    #[arg(long)]
    dt: Option<f64>,
    /// End time in seconds (default: the scenario's).
    #[arg(long = "t-final")]
    t_final: Option<f64>,
}

impl TimeArgs {
    fn overrides(&self) -> Overrides {
        Overrides {
            dt: self.dt,
            t_final: self.t_final,
            integrator: self.integrator.map(|i| Integrator::from(i).name().to_string()),
        }
    }
}

/// The transports a run can use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum TransportArg {
    /// iceoryx2 shared memory: every process on this host (the default).
    Iceoryx2,
    /// Zenoh over TLS (or TCP): processes on any hosts; the coordinator is the router.
    Zenoh,
}

/// The clocks of a multi-process run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum LaunchClock {
    /// Every process meets at every integration stage: bit-identical to `formation run`.
    Lockstep,
    /// Every robot's controller on CLOCK_MONOTONIC at its own period ([control]), never
    /// waiting for a peer; the network model ([network]) applied where messages arrive.
    Realtime,
}

impl From<LaunchClock> for formation_runtime::realtime::ClockMode {
    fn from(c: LaunchClock) -> Self {
        match c {
            LaunchClock::Lockstep => Self::Lockstep,
            LaunchClock::Realtime => Self::Realtime,
        }
    }
}

/// `--target x,y`.
fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("{s:?}: give the target as x,y (two numbers, e.g. 1.5,-2)");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let (x, y): (f64, f64) = (x.trim().parse().map_err(|_| bad())?, y.trim().parse().map_err(|_| bad())?);
    if !(x.is_finite() && y.is_finite()) {
        return Err(bad());
    }
    Ok([x, y])
}

/// Options of every process of a multi-process run.
#[derive(clap::Args, Debug, Clone)]
struct RuntimeArgs {
    /// lockstep: every process at every integration stage, the same bytes as `formation run`.
    /// realtime: every robot on the host's monotonic clock at its own controller period
    /// ([control] period, per-robot override and phase), integrating its own plant, computing
    /// its command from the newest data it holds (stale data older than [network] max_age:
    /// brake), never waiting for a peer; the coordinator resamples the states on the output
    /// grid and adds deadline misses, loop jitter, data age and losses to summary.json
    /// (`comm`). A real-time run can be steered: `formation steer RUN --target x,y`.
    #[arg(long, value_enum, default_value = "lockstep")]
    clock: LaunchClock,
    /// How the processes of the run reach each other.
    #[arg(long, value_enum, default_value = "iceoryx2")]
    transport: TransportArg,
    /// How a waiting process waits: `ptb:POLLS:BLOCK` (poll POLLS times with sched_yield, then
    /// block at most BLOCK on the event), `yield:POLLS`, `spin:N`, or `block`.
    #[arg(long, default_value = "ptb:20:5ms")]
    wait: formation_link::WaitStrategy,
    /// Seconds a process waits for a peer's awaited message before it declares the peer stuck
    /// (a dead peer is noticed within tens of milliseconds whatever this is). Default 10: long
    /// enough for a loaded machine to deschedule a process for seconds; at most one day.
    #[arg(long, default_value = "10", value_parser = parse_timeout, allow_hyphen_values = true)]
    timeout: std::time::Duration,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// The network of a Zenoh run (ignored by iceoryx2).
#[derive(clap::Args, Debug, Clone, Default)]
#[command(next_help_heading = "Zenoh (--transport zenoh)")]
struct ZenohArgs {
    /// Endpoint to listen on, `tls/ADDR:PORT` (`tcp/…` with --plain-tcp); the coordinator's is
    /// where agents connect. Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Endpoint to connect to (an agent: the coordinator's). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// A Zenoh JSON5 configuration applied over formation's defaults (router coordinator, no
    /// scouting, 1 s lease); the flags above win over it.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// The certificate authority (PEM) every process's certificate is checked against.
    #[arg(long, value_name = "FILE", requires_all = ["tls_cert", "tls_key"])]
    tls_ca: Option<PathBuf>,
    /// This process's certificate (PEM), signed by --tls-ca.
    #[arg(long, value_name = "FILE", requires_all = ["tls_ca", "tls_key"])]
    tls_cert: Option<PathBuf>,
    /// Its private key (PEM).
    #[arg(long, value_name = "FILE", requires_all = ["tls_ca", "tls_cert"])]
    tls_key: Option<PathBuf>,
    /// Accept unencrypted `tcp/` endpoints (anyone who reaches the port can read the run and
    /// join the Zenoh network; frames stay authenticated by the run's secret).
    #[arg(long)]
    plain_tcp: bool,
}

impl ZenohArgs {
    /// The options of one process.
    fn options(&self) -> formation_zenoh::ZenohOptions {
        formation_zenoh::ZenohOptions {
            config_file: self.zenoh_config.clone(),
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            tls: match (&self.tls_ca, &self.tls_cert, &self.tls_key) {
                (Some(ca), Some(cert), Some(key)) => {
                    Some(formation_zenoh::TlsFiles { ca: ca.clone(), cert: cert.clone(), key: key.clone() })
                }
                _ => None,
            },
            plain_tcp: self.plain_tcp,
        }
    }

    /// The arguments every role of a launched run gets (files made absolute, so that a process
    /// started elsewhere on a shared file system finds them).
    fn shared_args(&self) -> Vec<String> {
        let abs = |p: &PathBuf| std::path::absolute(p).unwrap_or_else(|_| p.clone()).display().to_string();
        let mut v = Vec::new();
        for (flag, f) in [
            ("--zenoh-config", &self.zenoh_config),
            ("--tls-ca", &self.tls_ca),
            ("--tls-cert", &self.tls_cert),
            ("--tls-key", &self.tls_key),
        ] {
            if let Some(p) = f {
                v.extend([flag.to_string(), abs(p)]);
            }
        }
        if self.plain_tcp {
            v.push("--plain-tcp".into());
        }
        v
    }

    /// Where a launched coordinator listens and its agents connect, and how each role is
    /// started; the transport the launcher checks the configuration with.
    fn placement(
        &self,
        hosts: Option<&formation::hosts::Hosts>,
    ) -> anyhow::Result<(formation_runtime::launch::Placement, formation_zenoh::Zenoh)> {
        let protocol = if self.tls_ca.is_some() { "tls" } else { "tcp" };
        let (listen, connect) = match hosts {
            Some(h) => {
                let e = h.endpoint(protocol);
                (vec![e.clone()], vec![e])
            }
            None if !self.listen.is_empty() => {
                let connect =
                    if self.connect.is_empty() { self.listen.clone() } else { self.connect.clone() };
                (self.listen.clone(), connect)
            }
            None => {
                let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
                let e = format!("{protocol}/127.0.0.1:{port}");
                (vec![e.clone()], vec![e])
            }
        };
        let mut pl = formation_runtime::launch::Placement {
            coordinator_args: self.shared_args(),
            agent_args: self.shared_args(),
            ..Default::default()
        };
        for e in &listen {
            pl.coordinator_args.extend(["--listen".into(), e.clone()]);
        }
        for e in &connect {
            pl.agent_args.extend(["--connect".into(), e.clone()]);
        }
        if let Some(h) = hosts {
            pl.coordinator_prefix = h.coordinator.prefix_words();
            pl.agent_prefixes = h.agents.iter().map(formation::hosts::Host::prefix_words).collect();
        }
        let options = formation_zenoh::ZenohOptions { listen, ..self.options() };
        Ok((pl, formation_zenoh::Zenoh::new(options)))
    }
}

/// `--timeout`: a positive, finite number of seconds, at most a day.
fn parse_timeout(s: &str) -> Result<std::time::Duration, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number of seconds"))?;
    if !(v.is_finite() && v > 0.0 && v <= 86_400.0) {
        return Err(format!("{s} s: give a number of seconds in (0, 86400]"));
    }
    Ok(std::time::Duration::from_secs_f64(v))
}

/// Where a hand-started process gets the run's secret.
#[derive(clap::Args, Debug, Clone, Default)]
struct SecretArgs {
    /// Read the run's secret (64 hex digits) from this file, which only its owner may read.
    #[arg(long = "secret-file", conflicts_with = "secret_stdin")]
    secret_file: Option<PathBuf>,
    /// Read the run's secret from the first line of standard input (how `launch` hands it over).
    #[arg(long = "secret-stdin")]
    secret_stdin: bool,
}

impl SecretArgs {
    /// The secret: from the file, from stdin, or (neither given) the run folder's
    /// `<run>.secret`, which the coordinator creates and agents wait for.
    fn obtain(&self, run: &RunId, dir: &std::path::Path, create: bool) -> anyhow::Result<RunSecret> {
        if let Some(f) = &self.secret_file {
            return Ok(RunSecret::from_file(f)?);
        }
        if self.secret_stdin {
            return Ok(RunSecret::from_stdin()?);
        }
        Ok(formation_link::secret::in_run_dir(run, dir, create, std::time::Duration::from_secs(30))?)
    }
}

impl RuntimeArgs {
    fn spec(
        &self,
        run: &RunId,
        scenario: PathBuf,
        method: Option<MethodArg>,
        time: &TimeArgs,
        secret: RunSecret,
        termination: Termination,
    ) -> RunSpec {
        RunSpec {
            run: run.clone(),
            scenario,
            overrides: time.overrides(),
            method: method.map(Into::into),
            wait: self.wait,
            timeout: self.timeout,
            secret,
            termination,
            clock: self.clock.into(),
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum MethodArg {
    /// No formation constraints (free group).
    Free,
    /// Method I: Lagrange-multiplier elimination, Baumgarte (σ, β).
    Lagrange,
    /// Method II: penalty springs (K_s) and dampers (K_d) per constraint.
    Penalty,
    /// Method III: constraint-manifold projection, Baumgarte σ.
    Projection,
}

impl From<MethodArg> for MethodKind {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Free => MethodKind::Free,
            MethodArg::Lagrange => MethodKind::Lagrange,
            MethodArg::Penalty => MethodKind::Penalty,
            MethodArg::Projection => MethodKind::Projection,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FormArg {
    /// The split (per-robot + coordinator) form composed in one process: exactly what the
    /// multi-process runtime computes.
    Split,
    /// The thesis's matrix form.
    Centralized,
}

impl From<FormArg> for Form {
    fn from(f: FormArg) -> Self {
        match f {
            FormArg::Split => Form::Split,
            FormArg::Centralized => Form::Centralized,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum IntegratorArg {
    /// Forward Euler (order 1).
    Euler,
    /// Heun (order 2).
    Heun,
    /// Bogacki–Shampine (order 3).
    Rk3,
    /// Classical Runge–Kutta (order 4).
    Rk4,
    /// Dormand–Prince (order 5, 6 stages; MATLAB ode5).
    Dp5,
}

impl From<IntegratorArg> for Integrator {
    fn from(i: IntegratorArg) -> Self {
        match i {
            IntegratorArg::Euler => Integrator::Euler,
            IntegratorArg::Heun => Integrator::Heun,
            IntegratorArg::Rk3 => Integrator::Rk3,
            IntegratorArg::Rk4 => Integrator::Rk4,
            IntegratorArg::Dp5 => Integrator::Dp5,
        }
    }
}

/// The log filter of a role when `RUST_LOG` is unset: the transports' own libraries only say
/// what went wrong.
const LOG_FILTER: &str = "info,iceoryx2=error,zenoh=warn";

fn main() -> ExitCode {
    // A usage error is an error in the options (1), like a bad --dt; help and version are 0.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_ERROR } else { EXIT_OK });
        }
    };
    match &cli.command {
        Command::Agent { scenario, run, robot, method, log_dir, log_stderr, time, rt, secret } => {
            let log = (!log_stderr).then(|| format!("agent-{robot}.log"));
            return role(run, log_dir.as_deref(), log.as_deref(), false, |run, dir, termination| {
                let secret = secret.obtain(run, dir, false)?;
                let spec = rt.spec(run, scenario.clone(), *method, time, secret, termination);
                match rt.transport {
                    TransportArg::Iceoryx2 => agent::run(&Iceoryx2, &spec, *robot),
                    TransportArg::Zenoh => agent::run(&Zenoh::new(rt.zenoh.options()), &spec, *robot),
                }
            });
        }
        Command::Coordinator { scenario, run, method, out, log_stderr, time, rt, secret } => {
            let log = (!log_stderr).then_some("coordinator.log");
            return role(run, out.as_deref(), log, true, |run, dir, termination| {
                let secret = secret.obtain(run, dir, true)?;
                let spec = rt.spec(run, scenario.clone(), *method, time, secret, termination);
                match rt.transport {
                    TransportArg::Iceoryx2 => coordinator::run(&Iceoryx2, &spec, dir),
                    TransportArg::Zenoh => coordinator::run(&Zenoh::new(rt.zenoh.options()), &spec, dir),
                }
            });
        }
        _ => {}
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,iceoryx2=error")),
        )
        .with_writer(std::io::stderr)
        .init();
    match cli.command {
        Command::Run { scenario, method, time, out, quiet, form, mcap, clock, seed, replace } => {
            let opts = RunOptions {
                scenario,
                method: method.map(Into::into),
                overrides: time.overrides(),
                out,
                quiet,
                form: form.into(),
                clock: clock.into(),
                seed,
                existing: existing(replace),
            };
            match execute(&opts) {
                Ok(r) => {
                    if !quiet {
                        print!("{}", human_summary(&r));
                    }
                    if let Some(file) = &mcap {
                        if let Err(e) = export_mcap(&r.out_dir, file, quiet) {
                            return report(e);
                        }
                    }
                    if let Some(e) = &r.outcome.error {
                        eprintln!("error: the run stopped at {e}");
                        return ExitCode::from(EXIT_NUMERICAL);
                    }
                    if let Some(f) = &r.summary.error {
                        eprintln!("error: {}", f.message);
                        return ExitCode::from(formation_runtime::EXIT_PEER);
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::Launch { scenario, method, out, time, rt, run, quiet, mcap, hosts, replace } => {
            // The processes load the scenario themselves; its warnings are shown here once.
            if let Some(w) =
                Scenario::load_with(&scenario, &time.overrides()).ok().and_then(|sc| sc.warning_text())
            {
                eprintln!("{w}");
            }
            let run = match run.as_deref().map(RunId::new).transpose() {
                Ok(r) => r,
                Err(e) => return report(anyhow::anyhow!("--run: {e}")),
            };
            let termination = match Termination::install() {
                Ok(t) => t,
                Err(e) => return report(anyhow::anyhow!("cannot install the signal handler: {e}")),
            };
            let hosts = match &hosts {
                None => None,
                Some(_) if rt.transport != TransportArg::Zenoh => {
                    return report(anyhow::anyhow!(
                        "--hosts places processes on other hosts, which only --transport zenoh reaches"
                    ))
                }
                Some(file) => {
                    let robots = match Scenario::load_with(&scenario, &time.overrides()) {
                        Ok(sc) => sc.problem.n(),
                        Err(e) => return report(e.into()),
                    };
                    match formation::hosts::Hosts::load(file, robots) {
                        Ok(h) => Some(h),
                        Err(e) => return report(e.into()),
                    }
                }
            };
            let mut opts = launch::LaunchOptions {
                scenario,
                overrides: time.overrides(),
                method: method.map(Into::into),
                out,
                run,
                wait: rt.wait,
                timeout: rt.timeout,
                quiet,
                exe: hosts.as_ref().and_then(|h| h.exe.clone()),
                placement: launch::Placement::default(),
                clock: rt.clock.into(),
                existing: existing(replace),
            };
            let launched = match rt.transport {
                TransportArg::Iceoryx2 => launch::launch(&Iceoryx2, &opts, &termination),
                TransportArg::Zenoh => match rt.zenoh.placement(hosts.as_ref()) {
                    Ok((placement, zenoh)) => {
                        opts.placement = placement;
                        launch::launch(&zenoh, &opts, &termination)
                    }
                    Err(e) => Err(e),
                },
            };
            match launched {
                Ok(l) => {
                    let summary = formation_runfiles::Summary::read(&l.out);
                    if let Ok(s) = &summary {
                        if !quiet {
                            let processes = s.runtime.as_ref().map_or(0, |r| r.processes);
                            println!(
                                "run {} ({processes} processes): {} · {} steps in {:.3} s · formation error max {:.3e} · centroid {:.4} from the target",
                                l.run,
                                s.status,
                                s.steps,
                                s.wall_time_s,
                                s.metrics.formation_error_max,
                                s.metrics.centroid_distance_final,
                            );
                        }
                        if let (Some(c), false) = (&s.comm, quiet) {
                            let worst = c
                                .robots
                                .iter()
                                .chain(c.coordinator.as_ref())
                                .map(|r| r.jitter_s.p99)
                                .fold(0.0, f64::max);
                            println!(
                                "real time: {} of {} control instants missed · loop jitter p99 up to {:.3} ms",
                                c.misses(),
                                c.ticks(),
                                worst * 1e3
                            );
                        }
                        // A failure is always said, --quiet or not.
                        if let Some(e) = &s.error {
                            eprintln!("error: run {} stopped: {}", l.run, e.message);
                        }
                    } else if let Err(e) = &summary {
                        eprintln!("error: run {}: no summary ({e:#})", l.run);
                    }
                    if !quiet {
                        println!(
                            "results: {}/trajectory.csv, {}/summary.json",
                            l.out.display(),
                            l.out.display()
                        );
                        println!(
                            "logs:    {}/coordinator.log, {}/agent-<k>.log",
                            l.out.display(),
                            l.out.display()
                        );
                    }
                    // The recording is made from the run folder once the run has ended.
                    if let (Some(file), Ok(_)) = (&mcap, &summary) {
                        if let Err(e) = export_mcap(&l.out, file, quiet) {
                            let code = report(e);
                            return if l.status == 0 { code } else { ExitCode::from(l.status) };
                        }
                    }
                    ExitCode::from(l.status)
                }
                Err(e) => report(e),
            }
        }
        Command::Purge { run } => match run {
            Some(r) => match RunId::new(&r)
                .map_err(anyhow::Error::from)
                .and_then(|id| formation_ipc::purge_run_files(&id).map_err(anyhow::Error::from))
            {
                Ok(files) => {
                    println!("run {r}: removed {} file(s)", files.len());
                    ExitCode::SUCCESS
                }
                Err(e) => report(e.context(format!("--run {r}"))),
            },
            None => {
                let runs = formation_ipc::purge_stale_runs();
                println!(
                    "cleaned {} stale run(s){}",
                    runs.len(),
                    if runs.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", runs.iter().map(|r| r.as_str()).collect::<Vec<_>>().join(", "))
                    }
                );
                ExitCode::SUCCESS
            }
        },
        Command::Steer { run_dir, target } => {
            match formation_runtime::realtime::steer::send(
                &run_dir,
                target,
                std::time::Duration::from_secs(5),
            ) {
                Ok(run) => {
                    println!("run {run}: the target moves to ({}, {})", target[0], target[1]);
                    ExitCode::SUCCESS
                }
                Err(e) => report(e.into()),
            }
        }
        Command::Plot { run_dir, scenario } => {
            match formation::figures::plot_run(&run_dir, scenario.as_deref()) {
                Ok(files) => {
                    for f in files {
                        println!("{}", f.display());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::View { run_dir, html, scenario } => {
            let html = html.unwrap_or_else(|| run_dir.join("replay.html"));
            match formation::replay::view::view(&run_dir, scenario.as_deref(), &html) {
                Ok(()) => {
                    println!("{}", html.display());
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::Export { run_dir, mcap, scenario } => {
            match formation::replay::mcap::export(&run_dir, scenario.as_deref(), &mcap) {
                Ok(()) => {
                    println!("{}", mcap.display());
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::Summary { run_dir } => match formation_runfiles::Summary::read(&run_dir) {
            Ok(s) => {
                print!("{}", s.human(&run_dir));
                ExitCode::SUCCESS
            }
            Err(e) => report(e),
        },
        Command::Robots { scenario } => match Scenario::load(&scenario) {
            Ok(sc) => {
                println!("{}", sc.problem.n());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_REFUSED)
            }
        },
        Command::Agent { .. } | Command::Coordinator { .. } => unreachable!("handled above"),
        Command::Validate { scenarios } => {
            let mut bad = false;
            for s in scenarios {
                match Scenario::load(&s) {
                    Ok(sc) => {
                        println!(
                            "{}: ok ({} robots, {} constraints, method {})",
                            s.display(),
                            sc.problem.n(),
                            sc.problem.formation.len(),
                            sc.default_method.name()
                        );
                        if let Some(w) = sc.warning_text() {
                            eprintln!("{w}");
                        }
                    }
                    Err(e) => {
                        bad = true;
                        eprintln!("{e}");
                    }
                }
            }
            if bad {
                ExitCode::from(EXIT_REFUSED)
            } else {
                ExitCode::SUCCESS
            }
        }
        Command::Report { out, quick } => {
            let exe = std::env::current_exe().ok();
            let opts = formation::report::Options { out, configs: None, quick, exe };
            match formation::report::generate(&opts) {
                Ok(w) => {
                    let s = w.elapsed.as_secs_f64();
                    println!("{}: {} figures, {s:.0} s", w.report.display(), w.figures);
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::Study(args) => match formation::study::study(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => report(e),
        },
        Command::Field(args) => match formation::field_cmd::field(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => report(e),
        },
        Command::Rigidity(args) => match formation::rigidity_cmd::rigidity(&args) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => report(e),
        },
        Command::Kappa(args) => match formation::field_cmd::kappa(&args) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => report(e),
        },
    }
}

/// `--replace`.
fn existing(replace: bool) -> formation_runfiles::dir::Existing {
    use formation_runfiles::dir::Existing;
    if replace {
        Existing::Replace
    } else {
        Existing::Refuse
    }
}

/// `--mcap FILE` of `run` and `launch`: the recording of the finished run in `dir`.
fn export_mcap(dir: &std::path::Path, file: &std::path::Path, quiet: bool) -> anyhow::Result<()> {
    formation::replay::mcap::export(dir, None, file)?;
    if !quiet {
        println!("recording: {}", file.display());
    }
    Ok(())
}

fn report(e: anyhow::Error) -> ExitCode {
    if let Some(se) = e.downcast_ref::<ScenarioError>() {
        eprintln!("error: {se}");
        // A bad --dt/--t-final/--integrator is a bad option (1), anything else a bad file (2).
        return ExitCode::from(if se.is_options_only() { EXIT_ERROR } else { EXIT_REFUSED });
    }
    eprintln!("error: {e:#}");
    // The machine cannot carry the run (file descriptors, shared memory, step count): refused
    // before anything started, like an invalid scenario.
    let refused = e.chain().any(|c| {
        matches!(
            c.downcast_ref::<formation_link::transport::TransportError>(),
            Some(formation_link::transport::TransportError::Resources(_))
        )
    });
    ExitCode::from(if refused { EXIT_REFUSED } else { EXIT_ERROR })
}

/// Runs an agent or coordinator of run `run`: its log goes to `<dir>/<log>` (dir: the given
/// folder or runs/<run id>/), or to stderr without `log`; errors before the log exists go to
/// stderr (which the launcher appends to the same file). The coordinator (`writes`) joins its
/// launcher's claim of the folder, or claims it when started by hand; an agent only makes sure
/// the folder of its log exists.
fn role(
    run: &str,
    dir: Option<&std::path::Path>,
    log: Option<&str>,
    writes: bool,
    f: impl FnOnce(&RunId, &std::path::Path, Termination) -> anyhow::Result<u8>,
) -> ExitCode {
    let run = match RunId::new(run) {
        Ok(r) => r,
        Err(e) => return report(anyhow::anyhow!("--run {run}: {e}")),
    };
    let dir = dir.map(PathBuf::from).unwrap_or_else(|| PathBuf::from("runs").join(run.as_str()));
    // SIGINT/SIGTERM are the runtime's from here on: they end waits, never the process mid-write.
    let termination = match Termination::install() {
        Ok(t) => t,
        Err(e) => return report(anyhow::anyhow!("cannot install the signal handler: {e}")),
    };
    use formation_runfiles::dir;
    let claim = if writes { dir::join(&dir, run.as_str()) } else { dir::ensure(&dir).map(|()| None) };
    let r = claim
        .and_then(|claim| match log {
            Some(log) => logging::to_file(&dir.join(log), LOG_FILTER).map(|()| claim),
            None => logging::to_stderr(LOG_FILTER).map(|()| claim),
        })
        .and_then(|_claim| f(&run, &dir, termination));
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            tracing::error!("{e:#}");
            report(e)
        }
    }
}
