//! `formation agent` and `formation coordinator`: one process of a multi-process run, started by
//! `formation launch` (everything in the launcher's spec on standard input, `--spec-stdin`) or
//! by hand (scripts/launch.sh: the run's options as flags, the secret from a file or the run
//! folder).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use formation_link::{Role, RunId, RunSecret, Termination};
use formation_runtime::{logging, RoleSpec, RunSpec, SharedOptions};

use super::transport::{run_role, RoleRun, RuntimeArgs, ROLE_LOG_FILTER};
use super::{report, MethodArg, TimeArgs};

/// The arguments of `formation agent` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct AgentArgs {
    /// Scenario file (the same one as every other process of the run; not with --spec-stdin).
    #[arg(required_unless_present = "spec_stdin")]
    pub scenario: Option<PathBuf>,
    /// Run id shared by the processes of one run.
    #[arg(long)]
    pub run: String,
    /// Robot index (0-based, scenario order).
    #[arg(long)]
    pub robot: usize,
    /// Method (default: the scenario's).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Folder of agent-<k>.log (default runs/<run id>/).
    #[arg(long = "log-dir")]
    pub log_dir: Option<PathBuf>,
    /// Log to standard error instead of a file (how `launch --hosts` keeps remote logs).
    #[arg(long)]
    pub log_stderr: bool,
    #[command(flatten)]
    pub time: TimeArgs,
    #[command(flatten)]
    pub rt: RuntimeArgs,
    #[command(flatten)]
    pub secret: SecretArgs,
    /// Read the run's options, folder, secret and transport from the launcher's spec on
    /// standard input (how `formation launch` starts its children); the other flags are unused.
    #[arg(long, conflicts_with = "secret_stdin")]
    pub spec_stdin: bool,
}

/// The arguments of `formation coordinator` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct CoordinatorArgs {
    /// Scenario file (not with --spec-stdin).
    #[arg(required_unless_present = "spec_stdin")]
    pub scenario: Option<PathBuf>,
    /// Run id shared by the processes of one run.
    #[arg(long)]
    pub run: String,
    /// Method (default: the scenario's).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Output folder (trajectory.csv, summary.json, coordinator.log; default runs/<run id>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Log to standard error instead of a file (how `launch --hosts` keeps remote logs).
    #[arg(long)]
    pub log_stderr: bool,
    #[command(flatten)]
    pub time: TimeArgs,
    #[command(flatten)]
    pub rt: RuntimeArgs,
    #[command(flatten)]
    pub secret: SecretArgs,
    /// Read the run's options, folder, secret and transport from the launcher's spec on
    /// standard input (how `formation launch` starts its children); the other flags are unused.
    #[arg(long, conflicts_with = "secret_stdin")]
    pub spec_stdin: bool,
}

/// Where a hand-started process gets the run's secret.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SecretArgs {
    /// Read the run's secret (64 hex digits) from this file, which only its owner may read.
    #[arg(long = "secret-file", conflicts_with = "secret_stdin")]
    pub secret_file: Option<PathBuf>,
    /// Read the run's secret from the first line of standard input.
    #[arg(long = "secret-stdin")]
    pub secret_stdin: bool,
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

/// What a role was given: a launcher's spec, or its own flags.
enum Given<'a> {
    Spec(Box<RoleSpec>),
    Flags {
        dir: Option<PathBuf>,
        log_stderr: bool,
        shared: SharedOptions,
        secret: &'a SecretArgs,
        rt: &'a RuntimeArgs,
    },
}

/// `formation agent`.
pub fn agent(a: &AgentArgs) -> ExitCode {
    let me = Role::Agent(a.robot as u32);
    role(&a.run, me, a.spec_stdin, || Given::Flags {
        dir: a.log_dir.clone(),
        log_stderr: a.log_stderr,
        shared: a.rt.shared(a.scenario.clone().unwrap_or_default(), a.method, &a.time),
        secret: &a.secret,
        rt: &a.rt,
    })
}

/// `formation coordinator`.
pub fn coordinator(a: &CoordinatorArgs) -> ExitCode {
    role(&a.run, Role::Coordinator, a.spec_stdin, || Given::Flags {
        dir: a.out.clone(),
        log_stderr: a.log_stderr,
        shared: a.rt.shared(a.scenario.clone().unwrap_or_default(), a.method, &a.time),
        secret: &a.secret,
        rt: &a.rt,
    })
}

/// Runs role `me` of run `run`: its log goes to `<dir>/<role>.log` (dir: the spec's, the given
/// folder, or runs/<run id>/), or to stderr; errors before the log exists go to stderr (which
/// the launcher appends to the same file). The coordinator joins its launcher's claim of the
/// folder, or claims it when started by hand; an agent only makes sure the folder of its log
/// exists.
fn role<'a>(run: &str, me: Role, spec_stdin: bool, flags: impl FnOnce() -> Given<'a>) -> ExitCode {
    let run = match RunId::new(run) {
        Ok(r) => r,
        Err(e) => return report(anyhow::anyhow!("--run {run}: {e}")),
    };
    // SIGINT/SIGTERM are the runtime's from here on: they end waits, never the process mid-write.
    let termination = match Termination::install() {
        Ok(t) => t,
        Err(e) => return report(anyhow::anyhow!("cannot install the signal handler: {e}")),
    };
    let given = if spec_stdin {
        match RoleSpec::read(std::io::stdin().lock(), me, &run) {
            Ok(s) => Given::Spec(Box::new(s)),
            Err(e) => return report(e.into()),
        }
    } else {
        flags()
    };
    let (dir, log_stderr) = match &given {
        Given::Spec(s) => (s.dir.clone(), s.log_stderr),
        Given::Flags { dir, log_stderr, .. } => {
            (dir.clone().unwrap_or_else(|| PathBuf::from("runs").join(run.as_str())), *log_stderr)
        }
    };
    let coordinator = me == Role::Coordinator;
    let r = (|| -> anyhow::Result<u8> {
        use formation_runfiles::dir;
        let _claim =
            if coordinator { dir::join(&dir, run.as_str())? } else { dir::ensure(&dir).map(|()| None)? };
        if log_stderr {
            logging::to_stderr(ROLE_LOG_FILTER)?;
        } else {
            let log = match me {
                Role::Coordinator => "coordinator.log".to_string(),
                Role::Agent(k) => format!("agent-{k}.log"),
            };
            logging::to_file(&dir.join(log), ROLE_LOG_FILTER)?;
        }
        let (spec, transport, options) = match given {
            Given::Spec(s) => (s.run_spec(termination), s.transport.clone(), s.transport_options.clone()),
            Given::Flags { shared, secret, rt, .. } => {
                let secret = secret.obtain(&run, &dir, coordinator).context("the run's secret")?;
                let spec = RunSpec { run: run.clone(), options: shared, secret, termination };
                (spec, rt.transport.name().to_string(), rt.transport_options())
            }
        };
        let role = match me {
            Role::Agent(k) => RoleRun::Agent(k as usize),
            Role::Coordinator => RoleRun::Coordinator(&dir),
        };
        run_role(&transport, &options, &spec, role)
    })();
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            tracing::error!("{e:#}");
            report(e)
        }
    }
}
