//! `formation`: plan the motion of a robot formation through a potential field.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use formation::run::{execute, human_summary, RunOptions};
use formation::scenario::{Form, Scenario, ScenarioError};
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;

/// Plan the motion of a team of robots keeping a rigid formation through a field of obstacles.
///
/// Each robot descends an artificial potential field (attraction to the target, FIRAS or Ge–Cui
/// obstacles, or a Rimon–Koditschek navigation function) while distance constraints between
/// robots are enforced by one of three methods: I Lagrange multipliers (`lagrange`), II penalty
/// springs (`penalty`), III constraint-manifold projection (`projection`).
///
/// Exit status: 0 success, 1 error (I/O, bad options), 2 invalid scenario, 3 the run stopped on
/// a numerical failure (its outputs up to the failure are written).
#[derive(Parser, Debug)]
#[command(name = "formation", version, about, long_about, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "Examples:
  formation run configs/ch7-case1.toml
  formation run configs/ch7-case2.toml --method projection --out /tmp/c2
  formation run configs/ch7-case1.toml --method penalty --integrator rk4 --dt 0.0005
  formation validate configs/*.toml";

#[derive(Subcommand, Debug)]
enum Command {
    /// Plan a scenario in one process; write trajectory.csv and summary.json.
    ///
    /// Outputs go to --out, or to runs/<scenario>-<method>-<timestamp>/. trajectory.csv has
    /// t, then x, y, vx, vy of every robot, then the formation error (7.4); summary.json has the
    /// metrics (formation error max/mean/final, constraint residual, centroid distance to the
    /// target, clearance, minimum reciprocal condition number), steps, wall time, and every
    /// resolved parameter. A progress bar appears on runs longer than a second.
    Run {
        /// Scenario file (TOML; see configs/ and docs/scenario-format.md).
        scenario: PathBuf,
        /// Constrained-dynamics method (default: the scenario's `[scenario].method`).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        /// Fixed-step integrator (default: the scenario's; dp5 is the thesis's ode5).
        #[arg(long, value_enum)]
        integrator: Option<IntegratorArg>,
        /// Step size in seconds (default: the scenario's).
        #[arg(long)]
        dt: Option<f64>,
        /// End time in seconds (default: the scenario's).
        #[arg(long = "t-final")]
        t_final: Option<f64>,
        /// Output folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// No progress bar, no summary on stdout.
        #[arg(long, short)]
        quiet: bool,
        /// Evaluate the split form (what the multi-process runtime computes, default) or the
        /// thesis's centralized matrix form; they agree to round-off.
        #[arg(long, value_enum, default_value = "split")]
        form: Form,
    },
    /// Check scenario files and report every problem found, without running them.
    Validate {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
    },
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    match cli.command {
        Command::Run { scenario, method, integrator, dt, t_final, out, quiet, form } => {
            let opts = RunOptions {
                scenario,
                method: method.map(Into::into),
                integrator: integrator.map(Into::into),
                dt,
                t_final,
                out,
                quiet,
                form,
            };
            match execute(&opts) {
                Ok(r) => {
                    if !quiet {
                        print!("{}", human_summary(&r));
                    }
                    if let Some(e) = &r.outcome.error {
                        eprintln!("error: the run stopped at {e}");
                        return ExitCode::from(3);
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => report(e),
            }
        }
        Command::Validate { scenarios } => {
            let mut bad = false;
            for s in scenarios {
                match Scenario::load(&s) {
                    Ok(sc) => println!(
                        "{}: ok ({} robots, {} constraints, method {})",
                        s.display(),
                        sc.problem.n(),
                        sc.problem.formation.len(),
                        sc.default_method.name()
                    ),
                    Err(e) => {
                        bad = true;
                        eprintln!("{e}");
                    }
                }
            }
            if bad {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
    }
}

fn report(e: anyhow::Error) -> ExitCode {
    if let Some(se) = e.downcast_ref::<ScenarioError>() {
        eprintln!("error: {se}");
        return ExitCode::from(2);
    }
    eprintln!("error: {e:#}");
    ExitCode::from(1)
}
