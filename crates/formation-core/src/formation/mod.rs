//! Formation constraints: which robots keep which distances, and when.

mod constraints;
pub mod rigidity;
mod schedule;

pub use constraints::{Edge, EdgeEval, Formation, FormationError};
pub use schedule::{LengthState, Schedule, ScheduleError};
