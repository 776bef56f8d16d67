//! The command line of `formation`, one module per command (the command table and its help are
//! in main.rs). What the commands do lives in the library (`formation::run`, `report`, `replay`,
//! ...) and in the runtime; these modules turn arguments into options and results into exit
//! statuses and lines.

pub mod files;
pub mod launch;
pub mod role;
pub mod run;
pub mod steer;
pub mod transport;

use std::process::ExitCode;

use clap::ValueEnum;
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;
use formation_runtime::{EXIT_ERROR, EXIT_REFUSED};
use formation_scenario::{Form, Overrides, ScenarioError};

/// Command-line values that replace the scenario's `[time]` (validated with the file's rules).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct TimeArgs {
    /// Fixed-step integrator (default: the scenario's; dp5 is the thesis's ode5).
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Step size in seconds (default: the scenario's).
    #[arg(long)]
    pub dt: Option<f64>,
    /// End time in seconds (default: the scenario's).
    #[arg(long = "t-final")]
    pub t_final: Option<f64>,
}

impl TimeArgs {
    /// The overrides these flags make.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            dt: self.dt,
            t_final: self.t_final,
            integrator: self.integrator.map(|i| Integrator::from(i).name().to_string()),
        }
    }
}

/// `--method`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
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

/// `--form`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FormArg {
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

/// `--integrator`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum IntegratorArg {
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

/// `--replace`.
pub fn existing(replace: bool) -> formation_runfiles::dir::Existing {
    use formation_runfiles::dir::Existing;
    if replace {
        Existing::Replace
    } else {
        Existing::Refuse
    }
}

/// `--mcap FILE` of `run` and `launch`: the recording of the finished run in `dir`.
pub fn export_mcap(dir: &std::path::Path, file: &std::path::Path, quiet: bool) -> anyhow::Result<()> {
    formation::replay::mcap::export(dir, None, file)?;
    if !quiet {
        println!("recording: {}", file.display());
    }
    Ok(())
}

/// Prints an error and picks its exit status: a bad option 1, a bad scenario or a host that
/// cannot carry the run 2.
pub fn report(e: anyhow::Error) -> ExitCode {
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

/// What a command's result makes of the exit status: success, or the error reported.
pub fn done(r: anyhow::Result<()>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => report(e),
    }
}

/// The logger of every command but the roles: warnings and errors on stderr (`RUST_LOG`
/// filters).
pub fn log_to_stderr() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(transport::TOOL_LOG_FILTER)),
        )
        .with_writer(std::io::stderr)
        .init();
}
