//! The iceoryx2 transport of formation: [`Iceoryx2`] implements the runtime's
//! [`Transport`](formation_link::transport::Transport) over iceoryx2 0.10 shared-memory
//! publish-subscribe, for the processes of a run on one host. Nothing here knows what a frame
//! means; the runtime does.
//!
//! * **Naming** ([`naming`]): every service is `formation/<run>/<channel>`, every node
//!   `<run>/<role>/<instance>`, and every file iceoryx2 creates is prefixed `iox2_fm_<run>.`, so
//!   a run is its own iceoryx2 domain.
//! * **Limits** ([`Limits`]): iceoryx2's per-service defaults (2 publishers, 8 subscribers, …)
//!   are replaced by capacities sized to each channel's ports.
//! * **Endpoints** ([`Participant`], [`Topic`]): one process's node, and a typed pub/sub
//!   endpoint for a fixed-layout payload ([`Payload`]) plus an event service used to wake
//!   blocked receivers. The transport moves frames as fixed-size byte arrays over them; the
//!   benchmarks (crates/formation-bench) use them with their own payloads.
//! * **Liveness** ([`Liveness`]): this run's nodes from iceoryx2's registry (a killed process's
//!   node is listed dead at once), with a `/proc` fast path between full listings; removal of
//!   stale resources ([`Liveness::cleanup_stale`]) and of the one file iceoryx2 keeps per domain
//!   ([`purge_run_files`]).
//! * **Resources** ([`resources`]): file descriptors and `/dev/shm` space checked before a run
//!   starts, and the run's files made private.
//!
//! # Rules for processes
//!
//! * Drop every [`Topic`] and the [`Participant`] before `std::process::exit` (which skips
//!   destructors and would leave resources behind); returning from `main` is fine.
//! * A launcher must `wait()` for its children (zombies accumulate otherwise; with iceoryx2
//!   0.10 a killed, unreaped child is nevertheless already listed as dead, because its node's
//!   monitor file lock is released when the process exits). After children died, call
//!   [`Liveness::cleanup_stale`], and once all are gone, [`purge_run_files`]
//!   ([`Iceoryx2`]'s `cleanup` does both).
//! * [`Participant::join_member`] (the runtime's processes) installs no signal handler: the
//!   runtime owns SIGINT/SIGTERM. [`Participant::join`] (tools, benchmarks) installs
//!   iceoryx2's, after which those signals make waits return [`RecvError::Terminated`].
//! * iceoryx2 logs go to `tracing` (iceoryx2's `tracing` logger feature is enabled, which
//!   excludes its default `console` logger: depend on iceoryx2 only through this crate, or
//!   with `default-features = false`, otherwise the two loggers clash at link time).

#![warn(missing_docs)]

pub mod claim;
pub mod fan_in;
pub mod limits;
pub mod liveness;
pub mod naming;
pub mod participant;
pub mod purge;
pub mod resources;
pub mod topic;
pub mod transport;

pub use fan_in::{FanIn, FanInError};
pub use formation_link::ids::{Role, RunId, RunIdError};
pub use formation_link::wait::{self, WaitStrategy};
pub use limits::Limits;
pub use liveness::{
    CheckError, CleanupReport, DeathEvidence, Liveness, LivenessError, NodeInfo, NodeStatus, PeerSet,
};
pub use naming::{file_prefix, role_node_name, run_config, service_name};
pub use participant::{JoinError, Participant};
pub use purge::{purge_run_files, purge_stale_runs, run_files, PurgeError};
pub use topic::{Flow, OpenError, Payload, PublishError, RecvError, Topic, TopicOptions};
pub use transport::Iceoryx2;

/// The iceoryx2 crate this crate is built on (use it for `ZeroCopySend` and friends instead of
/// depending on iceoryx2 directly).
pub use iceoryx2;

/// Derive macro and trait required for payload types: `#[derive(ZeroCopySend)]`.
pub use iceoryx2::prelude::ZeroCopySend;
