//! The seam between the processes of a run and the transports that carry their frames: what
//! every process and every transport shares, and nothing of the numerics.
//!
//! - [`ids`]: run ids, roles, members (a process of a role, with its instance) and peers;
//! - [`secret`]: the run's secret, which keys every frame's MAC;
//! - [`transport`]: the [`transport::Transport`] trait and the endpoint sets of each role
//!   ([`transport::AgentLink`], [`transport::CoordinatorLink`]), with the delivery contract;
//! - [`wait`]: how a waiting process waits (strategies, deadlines, signals);
//! - [`protocol`]: the messages of a run, one module per direction, and [`protocol::wire`], the
//!   only place where frames are encoded and decoded;
//! - [`fault`]: what a process says of a peer that failed it;
//! - [`comm`]: what a clocked run measured of its loops and links (sent in the agents' final
//!   reports, written into summary.json);
//! - [`memory`]: an in-process transport (threads of one process), for tests;
//! - [`host`]: the host's limits a transport checks (open files, free space).
//!
//! `formation-runtime` (the agent, the coordinator, the launcher) and every transport
//! (`formation-ipc` over shared memory, `formation-zenoh` over the network) depend on this crate; it depends on none
//! of them, nor on the core, the scenario or a solver.

pub mod comm;
pub mod fault;
pub mod host;
pub mod ids;
pub mod memory;
pub mod protocol;
pub mod secret;
pub mod transport;
pub mod wait;

pub use ids::{Member, Peer, Role, RunId, RunIdError};
pub use secret::RunSecret;
pub use wait::{Termination, WaitStrategy};
