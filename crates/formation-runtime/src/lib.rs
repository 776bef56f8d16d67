//! The multi-process runtime of formation: every robot is an `agent` process, a `coordinator`
//! process does Method I's λ solve and Method III's projection and gathers the trajectory, and
//! `launch` starts them all, waits on every child and forwards Ctrl-C / SIGTERM.
//!
//! Lock-step per integration stage: each agent integrates its own state slice with the same
//! Butcher-tableau stepper as `formation run`, computing each stage's derivative from its uplink,
//! its neighbours' uplinks (Method II) or the coordinator's downlink (Methods I and III), so the
//! run computes exactly what `formation run` computes.
//!
//! The runtime is generic over a `formation_link::transport::Transport`: the agent and the
//! coordinator speak `formation_link::protocol` frames through the transport's endpoint sets,
//! and every deadline, liveness decision, membership and authentication rule is here, the same
//! over every transport (`formation-ipc`: shared memory on one host; `formation-zenoh`: across
//! hosts; `formation_link::memory`: threads of one process, for tests). Its files are
//! `formation-runfiles`'s; the real-time model it runs is `formation-sampled`'s.

pub mod agent;
pub mod coordinator;
pub mod launch;
pub mod logging;
pub mod realtime;
pub mod role;

pub use role::RoleSpec;

use std::path::PathBuf;
use std::time::Duration;

use formation_core::method::MethodKind;
use formation_scenario::Overrides;

use formation_link::{RunId, RunSecret, Termination, WaitStrategy};

/// Exit status: the run completed.
pub const EXIT_OK: u8 = 0;
/// Exit status: an error (I/O, bad options).
pub const EXIT_ERROR: u8 = 1;
/// Exit status: the scenario or the handshake was refused.
pub const EXIT_REFUSED: u8 = 2;
/// Exit status: a numerical failure stopped the run.
pub const EXIT_NUMERICAL: u8 = 3;
/// Exit status: a process of the run died, stalled or broke the protocol.
pub const EXIT_PEER: u8 = 4;
/// Exit status: stopped by SIGINT/SIGTERM.
pub const EXIT_TERMINATED: u8 = 130;

/// The default of `--timeout`: how long a process waits for a peer's awaited message before it
/// declares that peer stuck. 10 s: a loaded two-core machine deschedules a process for seconds
/// (a paused process resumes within it — the reliability tests pause one for 5 s), while a dead
/// process is detected by liveness within tens of milliseconds whatever this value.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(10);

/// Extra time the coordinator gets beyond the timeout when others wait for it: it is the one
/// that judges who is stuck, so agents give it the time to say so before they blame it.
pub const COORDINATOR_GRACE: Duration = Duration::from_secs(1);

/// The options every process of a run shares: set once by `formation launch` (or by a
/// hand-started process's flags) and handed to each child in its [`RoleSpec`], so that an option
/// of a run is one field here rather than a flag the launcher writes and the child parses back.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SharedOptions {
    /// The scenario file (every process loads it; the handshake compares hashes).
    pub scenario: PathBuf,
    /// Command-line values replacing the file's (`--dt`, `--t-final`, `--integrator`).
    pub overrides: Overrides,
    /// Method (else the scenario's).
    pub method: Option<MethodKind>,
    /// How waiting processes wait.
    pub wait: WaitStrategy,
    /// Longest wait for one peer's message before it is declared stuck.
    pub timeout: Duration,
    /// Lock-step (every stage a rendezvous) or real time (every robot on CLOCK_MONOTONIC).
    pub clock: realtime::ClockMode,
}

/// What every process of a run is told: the shared options, the run's id and secret, and its own
/// signal flag.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The run's id (channel names and files carry it).
    pub run: RunId,
    /// What every process of the run shares.
    pub options: SharedOptions,
    /// The run's secret (authenticates every frame).
    pub secret: RunSecret,
    /// SIGINT / SIGTERM.
    pub termination: Termination,
}
