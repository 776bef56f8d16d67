//! The Zenoh transport of formation: [`Zenoh`] implements the runtime's
//! [`Transport`](formation_link::transport::Transport) over Zenoh 1.10 sessions, so that the
//! coordinator and every agent of a run can each be on its own host. The frames, deadlines,
//! membership and failure reports are the runtime's, the same as over shared memory on one
//! host.
//!
//! * [`options`]: endpoints (`--listen`, `--connect`), a JSON5 configuration file
//!   (`--zenoh-config`), mutual TLS, and this crate's defaults (the coordinator is the router,
//!   scouting off, a 1 s lease); plain TCP only when asked for.
//! * [`transport`]: one key expression per channel (`formation/<run>/up/<k>`, `down/<k>`,
//!   `rec`, `status`, `ctl`), reliable publishers with blocking congestion control, subscriber
//!   callbacks into one inbox per process.
//! * Liveness: one liveliness token per process (`formation/<run>/member/<role>/<instance>`).
//!
//! Zenoh installs no signal handler; the runtime owns SIGINT/SIGTERM.

#![warn(missing_docs)]

mod inbox;
mod liveness;
pub mod options;
pub mod transport;

pub use options::{OptionsError, TlsFiles, ZenohOptions, DEFAULT_LEASE};
pub use transport::{run_prefix, Zenoh};

/// The Zenoh crate this transport is built on (for tools and benchmarks that speak to a run).
pub use zenoh;
