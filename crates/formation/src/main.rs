//! `formation`: plan the motion of a robot formation through a potential field. This file is
//! the command table (every command's help) and the dispatch; each command is a module of
//! `cli/`, and what it does lives in the library and the runtime.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use formation_runtime::{EXIT_ERROR, EXIT_OK};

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
    Run(cli::run::RunArgs),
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
    Launch(cli::launch::LaunchArgs),
    /// One robot of a multi-process run (started by `launch` or scripts/launch.sh).
    Agent(cli::role::AgentArgs),
    /// The coordinator of a multi-process run (started by `launch` or scripts/launch.sh).
    Coordinator(cli::role::CoordinatorArgs),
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
    Steer(cli::steer::SteerArgs),
    /// Remove the shared-memory files iceoryx2 keeps of finished or crashed runs.
    ///
    /// `formation launch` does this itself; use it after scripts/launch.sh or a crash. Runs with
    /// a live process are never touched.
    Purge(cli::transport::PurgeArgs),
    /// Draw a run: the workspace to scale with potential contours, obstacles, the target and the
    /// robots' paths (A green, B red, C blue), and the formation error against time (log axis).
    ///
    /// Writes workspace.{svg,png} and formation_error.{svg,png} into the run's folder.
    Plot(cli::files::PlotArgs),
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
    View(cli::files::ViewArgs),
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
    Export(cli::files::ExportArgs),
    /// Print the summary of a run folder again: what `formation run` prints at the end.
    ///
    /// Reads <RUN_DIR>/summary.json (written by `formation run` and `formation launch`, failed
    /// runs included) and prints status, formation error, residual, distance to the target,
    /// clearance and conditioning.
    ///
    /// Examples:
    ///   formation summary runs/ch7-case2-lagrange-20250101T120000Z
    ///   formation summary /tmp/case4        # a failed run: the cause, step and time
    Summary(cli::files::SummaryArgs),
    /// Print the number of robots of a scenario (for scripts).
    Robots(cli::files::RobotsArgs),
    /// Check scenario files and report every problem found, without running them.
    Validate(cli::files::ValidateArgs),
    /// Reproduce the thesis's results: every case study, table and sweep, beside the thesis's.
    ///
    /// Runs chapter 5 and 7 case studies under every method, the K_s and σ sweeps of Figs. 7-3 …
    /// 7-14, the experiments behind each explanation, times every method and reruns each chapter 7
    /// case with one process per robot; writes <out>/report.md (Tables 7-5, 7-6, 7-7 beside ours,
    /// with one sentence per difference) and <out>/figures/*.svg|png. Run it from the repository
    /// (it reads configs/); it takes about a minute and prints progress on stderr. The same build
    /// reproduces every table and figure exactly, except the measured times.
    Report(cli::files::ReportArgs),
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

fn main() -> ExitCode {
    // A usage error is an error in the options (1), like a bad --dt; help and version are 0.
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_ERROR } else { EXIT_OK });
        }
    };
    // The roles log into their run folder; every other command to stderr.
    let command = match cli.command {
        Command::Agent(a) => return cli::role::agent(&a),
        Command::Coordinator(a) => return cli::role::coordinator(&a),
        other => other,
    };
    cli::log_to_stderr();
    match command {
        Command::Run(a) => cli::run::run(a),
        Command::Launch(a) => cli::launch::launch(a),
        Command::Steer(a) => cli::steer::steer(&a),
        Command::Purge(a) => cli::transport::purge(&a),
        Command::Plot(a) => cli::files::plot(&a),
        Command::View(a) => cli::files::view(&a),
        Command::Export(a) => cli::files::export(&a),
        Command::Summary(a) => cli::files::summary(&a),
        Command::Robots(a) => cli::files::robots(&a),
        Command::Validate(a) => cli::files::validate(&a),
        Command::Report(a) => cli::files::report_cmd(a),
        Command::Study(a) => cli::done(formation::study::study(&a)),
        Command::Field(a) => cli::done(formation::field_cmd::field(&a)),
        Command::Rigidity(a) => cli::done(formation::rigidity_cmd::rigidity(&a).map(|text| print!("{text}"))),
        Command::Kappa(a) => cli::done(formation::field_cmd::kappa(&a).map(|_| ())),
        Command::Agent(_) | Command::Coordinator(_) => unreachable!("the roles returned above"),
    }
}
