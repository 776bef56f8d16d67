//! Multi-process runtime groundwork for formation.
//!
//! Each robot of a formation runs as its own OS process; processes exchange fixed-size
//! messages over [iceoryx2](https://docs.rs/iceoryx2/0.10.0) shared-memory publish-subscribe,
//! with a coordinator process. This crate wraps the parts of iceoryx2 that need care:
//!
//! * **Naming** ([`RunId`], [`Role`], [`service_name`], [`run_config`]): every service is
//!   `formation/<run>/<topic>`, every node `<run>/agent-<i>` or `<run>/coordinator`, and every
//!   file iceoryx2 creates is prefixed `iox2_fm_<run>.`, so a run is its own iceoryx2 domain.
//! * **Limits** ([`Limits::for_agents`]): iceoryx2's per-service defaults (2 publishers,
//!   8 subscribers, …) are raised from the number of agents.
//! * **Endpoints** ([`Participant`], [`Topic`]): a typed pub/sub endpoint for a fixed-layout
//!   payload ([`Payload`]) plus an event service used to wake blocked receivers.
//! * **Bounded waiting** ([`WaitStrategy`], [`Topic::recv_until`]): poll/yield/block as
//!   configured, but never forever — the wait returns [`RecvError::PeerDead`] when an awaited
//!   peer dies, [`RecvError::Timeout`] at the deadline, [`RecvError::Terminated`] on SIGTERM.
//! * **Liveness** ([`Liveness`]): list this run's nodes, detect dead ones, and remove their
//!   stale shared-memory resources ([`Liveness::cleanup_stale`]); after a run, sweep the one
//!   file iceoryx2 keeps per domain ([`purge_run_files`]).
//!
//! # Rules for processes
//!
//! * Define payload types once, in a crate shared by all processes, as
//!   `#[derive(Clone, Copy, Debug, ZeroCopySend)] #[repr(C)]` structs of numbers/arrays.
//! * Drop every [`Topic`] and the [`Participant`] before `std::process::exit` (which skips
//!   destructors and would leave resources behind); returning from `main` is fine.
//! * A launcher must `wait()` for its children (zombies accumulate otherwise; with iceoryx2
//!   0.10 a killed, unreaped child is nevertheless already listed as dead, because its node's
//!   monitor file lock is released when the process exits). After children died, call
//!   [`Liveness::cleanup_stale`], and once all are gone, [`purge_run_files`].
//! * Creating a [`Participant`] installs iceoryx2's SIGINT/SIGTERM handler: these signals no
//!   longer kill the process; waits return [`RecvError::Terminated`] (checked at least every
//!   liveness interval) and compute loops should poll [`Participant::termination_requested`].
//! * File descriptors: about 7·N per process for one all-to-all topic (70 at N = 10); raise
//!   `RLIMIT_NOFILE` for formations beyond ~140 agents.
//! * iceoryx2 logs go to `tracing` (iceoryx2's `tracing` logger feature is enabled, which
//!   excludes its default `console` logger: depend on iceoryx2 only through this crate, or
//!   with `default-features = false`, otherwise the two loggers clash at link time).
//!
//! # Example
//!
//! ```no_run
//! use std::time::{Duration, Instant};
//! use formation_ipc::{Barrier, Limits, Participant, Role, RunId, TopicOptions, WaitStrategy};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let run = RunId::new("demo")?;
//! let me = Participant::join(&run, Role::Agent(0))?;
//! let opts = TopicOptions::new(Limits::for_agents(3)).wait(WaitStrategy::default());
//! let mut barrier = Barrier::new(&me, 3, "barrier", opts)?;
//! barrier.wait_ready(Instant::now() + Duration::from_secs(10))?;
//! let all = barrier.step([0.0; 4], Instant::now() + Duration::from_secs(1))?;
//! assert_eq!(all.len(), 3);
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

pub mod barrier;
pub mod codec;
pub mod control;
pub mod fan_in;
pub mod limits;
pub mod liveness;
pub mod messages;
pub mod participant;
pub mod purge;
pub mod run_id;
pub mod topic;
pub mod wait;

pub use barrier::{Barrier, BarrierError, BarrierMsg, BarrierSetupError};
pub use fan_in::{FanIn, FanInError};
pub use limits::Limits;
pub use liveness::{
    CheckError, CleanupReport, DeathEvidence, Liveness, LivenessError, NodeInfo, NodeStatus, PeerSet,
};
pub use participant::{JoinError, Participant};
pub use purge::{purge_run_files, purge_stale_runs, run_files, PurgeError};
pub use run_id::{file_prefix, run_config, service_name, Role, RunId, RunIdError};
pub use topic::{Flow, OpenError, Payload, PublishError, RecvError, Topic, TopicOptions};
pub use wait::WaitStrategy;

/// The iceoryx2 crate this crate is built on (use it for `ZeroCopySend` and friends instead of
/// depending on iceoryx2 directly).
pub use iceoryx2;

/// Derive macro and trait required for payload types: `#[derive(ZeroCopySend)]`.
pub use iceoryx2::prelude::ZeroCopySend;
