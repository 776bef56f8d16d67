//! How the processes of a run reach each other: `--transport`, the runtime's options every process
//! shares (`--clock`, `--wait`, `--timeout`), Zenoh's endpoints and keys, and the one place
//! that turns a transport's name and options into a transport for a role (the only module of
//! the command line that names the transports' types).

use std::path::PathBuf;

use clap::ValueEnum;
use formation_ipc::Iceoryx2;
use formation_runtime::launch::{launch, LaunchOptions, Launched};
use formation_runtime::{RunSpec, SharedOptions};
use formation_zenoh::{Zenoh, ZenohOptions};

use super::{MethodArg, TimeArgs};

/// The log filter of a role when `RUST_LOG` is unset: the transports' own libraries only say
/// what went wrong.
pub const ROLE_LOG_FILTER: &str = "info,iceoryx2=error,zenoh=warn";

/// The log filter of every other command when `RUST_LOG` is unset.
pub const TOOL_LOG_FILTER: &str = "warn,iceoryx2=error";

/// The transports a run can use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TransportArg {
    /// iceoryx2 shared memory: every process on this host (the default).
    Iceoryx2,
    /// Zenoh over TLS (or TCP): processes on any hosts; the coordinator is the router.
    Zenoh,
}

impl TransportArg {
    /// The name `--transport` and a launcher's spec give it.
    pub fn name(self) -> &'static str {
        match self {
            TransportArg::Iceoryx2 => "iceoryx2",
            TransportArg::Zenoh => "zenoh",
        }
    }
}

/// The clocks of a multi-process run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LaunchClock {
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

/// Options of every process of a multi-process run.
#[derive(clap::Args, Debug, Clone)]
pub struct RuntimeArgs {
    /// lockstep: every process at every integration stage, the same bytes as `formation run`.
    /// realtime: every robot on the host's monotonic clock at its own controller period
    /// ([control] period, per-robot override and phase), integrating its own plant, computing
    /// its command from the newest data it holds (stale data older than [network] max_age:
    /// brake), never waiting for a peer; the coordinator resamples the states on the output
    /// grid and adds deadline misses, loop jitter, data age and losses to summary.json
    /// (`comm`). A real-time run can be steered: `formation steer RUN --target x,y`.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: LaunchClock,
    /// How the processes of the run reach each other.
    #[arg(long, value_enum, default_value = "iceoryx2")]
    pub transport: TransportArg,
    /// How a waiting process waits: `ptb:POLLS:BLOCK` (poll POLLS times with sched_yield, then
    /// block at most BLOCK on the event), `yield:POLLS`, `spin:N`, or `block`.
    #[arg(long, default_value = "ptb:20:5ms")]
    pub wait: formation_link::WaitStrategy,
    /// Seconds a process waits for a peer's awaited message before it declares the peer stuck
    /// (a dead peer is noticed within tens of milliseconds whatever this is). Default 10: long
    /// enough for a loaded machine to deschedule a process for seconds; at most one day.
    #[arg(long, default_value = "10", value_parser = parse_timeout, allow_hyphen_values = true)]
    pub timeout: std::time::Duration,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

impl RuntimeArgs {
    /// What every process of the run shares, from these flags and the run's.
    pub fn shared(&self, scenario: PathBuf, method: Option<MethodArg>, time: &TimeArgs) -> SharedOptions {
        SharedOptions {
            scenario,
            overrides: time.overrides(),
            method: method.map(Into::into),
            wait: self.wait,
            timeout: self.timeout,
            clock: self.clock.into(),
        }
    }

    /// This process's transport options, in the format a launcher's spec carries them.
    pub fn transport_options(&self) -> serde_json::Value {
        match self.transport {
            TransportArg::Iceoryx2 => serde_json::Value::Null,
            TransportArg::Zenoh => serde_json::to_value(self.zenoh.options()).unwrap_or_default(),
        }
    }
}

/// `--timeout`: a positive, finite number of seconds, at most a day.
pub fn parse_timeout(s: &str) -> Result<std::time::Duration, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number of seconds"))?;
    if !(v.is_finite() && v > 0.0 && v <= 86_400.0) {
        return Err(format!("{s} s: give a number of seconds in (0, 86400]"));
    }
    Ok(std::time::Duration::from_secs_f64(v))
}

/// Which role runs over the transport.
pub enum RoleRun<'a> {
    /// Agent of this robot.
    Agent(usize),
    /// The coordinator, writing into this folder.
    Coordinator(&'a std::path::Path),
}

/// Runs a role over the transport named `name` with `options` (a launcher's spec, or this
/// process's flags made into the same form).
pub fn run_role(
    name: &str,
    options: &serde_json::Value,
    spec: &RunSpec,
    role: RoleRun,
) -> anyhow::Result<u8> {
    match name {
        "iceoryx2" => run_over(&Iceoryx2, spec, role),
        "zenoh" => {
            let o: ZenohOptions = serde_json::from_value(options.clone())
                .map_err(|e| anyhow::anyhow!("the spec's Zenoh options are not valid: {e}"))?;
            run_over(&Zenoh::new(o), spec, role)
        }
        other => anyhow::bail!("unknown transport {other:?} in the launcher's spec (iceoryx2 or zenoh)"),
    }
}

fn run_over<T: formation_link::transport::Transport>(
    t: &T,
    spec: &RunSpec,
    role: RoleRun,
) -> anyhow::Result<u8> {
    match role {
        RoleRun::Agent(robot) => formation_runtime::agent::run(t, spec, robot),
        RoleRun::Coordinator(dir) => formation_runtime::coordinator::run(t, spec, dir),
    }
}

/// Launches a run over the transport `rt` names (Zenoh: placed per `hosts`, endpoints and keys
/// handed to each role).
pub fn launch_over(
    rt: &RuntimeArgs,
    hosts: Option<&formation::hosts::Hosts>,
    mut opts: LaunchOptions,
    termination: &formation_link::Termination,
) -> anyhow::Result<Launched> {
    match rt.transport {
        TransportArg::Iceoryx2 => launch(&Iceoryx2, &opts, termination),
        TransportArg::Zenoh => {
            let (placement, zenoh) = rt.zenoh.placement(hosts)?;
            opts.placement = placement;
            launch(&zenoh, &opts, termination)
        }
    }
}

/// The network of a Zenoh run (ignored by iceoryx2).
#[derive(clap::Args, Debug, Clone, Default)]
#[command(next_help_heading = "Zenoh (--transport zenoh)")]
pub struct ZenohArgs {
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
    pub fn options(&self) -> ZenohOptions {
        ZenohOptions {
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

    /// The options of a launched role: these, files made absolute (a process started elsewhere
    /// on a shared file system finds them), listening on `listen` and connecting to `connect`.
    fn role_options(&self, listen: &[String], connect: &[String]) -> serde_json::Value {
        let abs = |p: &PathBuf| std::path::absolute(p).unwrap_or_else(|_| p.clone());
        let mut o = self.options();
        o.config_file = o.config_file.as_ref().map(abs);
        if let Some(t) = o.tls.as_mut() {
            t.ca = abs(&t.ca);
            t.cert = abs(&t.cert);
            t.key = abs(&t.key);
        }
        o.listen = listen.to_vec();
        o.connect = connect.to_vec();
        serde_json::to_value(o).unwrap_or_default()
    }

    /// Where a launched coordinator listens and its agents connect, and how each role is
    /// started; the transport the launcher checks the configuration with.
    pub fn placement(
        &self,
        hosts: Option<&formation::hosts::Hosts>,
    ) -> anyhow::Result<(formation_runtime::launch::Placement, Zenoh)> {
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
            coordinator_options: self.role_options(&listen, &[]),
            agent_options: self.role_options(&[], &connect),
            ..Default::default()
        };
        if let Some(h) = hosts {
            pl.coordinator_prefix = h.coordinator.prefix_words();
            pl.agent_prefixes = h.agents.iter().map(formation::hosts::Host::prefix_words).collect();
        }
        let options = ZenohOptions { listen, ..self.options() };
        Ok((pl, Zenoh::new(options)))
    }
}

/// The arguments of `formation purge` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct PurgeArgs {
    /// The run to clean up (default: every run whose processes are all dead).
    #[arg(long)]
    pub run: Option<String>,
}

/// `formation purge`: the shared-memory files of finished or crashed runs.
pub fn purge(a: &PurgeArgs) -> std::process::ExitCode {
    match &a.run {
        Some(r) => match formation_link::RunId::new(r)
            .map_err(anyhow::Error::from)
            .and_then(|id| formation_ipc::purge_run_files(&id).map_err(anyhow::Error::from))
        {
            Ok(files) => {
                println!("run {r}: removed {} file(s)", files.len());
                std::process::ExitCode::SUCCESS
            }
            Err(e) => super::report(e.context(format!("--run {r}"))),
        },
        None => {
            let runs = formation_ipc::purge_stale_runs();
            let names = runs.iter().map(|r| r.as_str()).collect::<Vec<_>>().join(", ");
            println!(
                "cleaned {} stale run(s){}",
                runs.len(),
                if runs.is_empty() { String::new() } else { format!(": {names}") }
            );
            std::process::ExitCode::SUCCESS
        }
    }
}
