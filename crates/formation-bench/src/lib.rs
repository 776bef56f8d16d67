//! Benchmarks of formation's transports, apart from the libraries: `ipc-barrier` (the
//! lock-step pattern of a formation over bare iceoryx2 topics, all-to-all or star), the yardstick
//! the runtime's per-stage round is measured against (scripts/bench-runtime.sh,
//! scripts/bench-scaling.sh).

pub mod barrier;
pub mod star;

pub use barrier::{Barrier, BarrierError, BarrierMsg, BarrierSetupError};
pub use star::{StarHub, StarLeaf};
