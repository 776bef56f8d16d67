//! Tools → coordinator: requests from outside the team to a running run, carried as
//! [`crate::protocol::agent_to_coordinator::Status::Request`] on `status` with the sender id
//! [`crate::ids::TOOL_ID`] and authenticated with the run's secret like every frame (for the
//! real-time runtime's `formation steer`).

use serde::{Deserialize, Serialize};

/// A request of a tool.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Move the target of a running real-time run.
    Steer {
        /// The new target position.
        target: [f64; 2],
    },
}
