//! Variable-size messages of a run: the handshake, control and reports. They travel in a
//! [`crate::messages::Blob`], encoded by [`crate::codec`].

use serde::{Deserialize, Serialize};

/// Agent → coordinator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Status {
    /// "I am robot `robot`": sent until the coordinator answers.
    Hello(Hello),
    /// The agent hit a numerical failure and stops.
    Failed {
        /// Robot.
        robot: u32,
        /// Step being taken.
        step: u64,
        /// Its start time.
        t: f64,
        /// What happened.
        cause: String,
    },
    /// The agent completed every step.
    Done(AgentReport),
}

/// The handshake of one agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Robot index it runs.
    pub robot: u32,
    /// Robot name in the scenario.
    pub name: String,
    /// Process id.
    pub pid: u32,
    /// [`crate::messages::PROTOCOL_VERSION`] it speaks.
    pub protocol: u32,
    /// Hash of the scenario file it loaded.
    pub scenario_hash: u64,
    /// Method it was started with.
    pub method: String,
}

/// What an agent measured about its exchanges.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentReport {
    /// Robot.
    pub robot: u32,
    /// Steps completed.
    pub steps: u64,
    /// Messages published (stage uplinks and step records).
    pub sent: u64,
    /// Messages received and used.
    pub received: u64,
    /// Messages received and skipped (addressed to other robots, own echoes).
    pub skipped: u64,
    /// Total time spent waiting for messages, seconds.
    pub wait_s: f64,
    /// Longest single wait, seconds.
    pub wait_max_s: f64,
    /// Wall time from start to the last step, seconds.
    pub wall_s: f64,
}

/// Coordinator → agents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Control {
    /// Everyone is here and consistent: integrate.
    Start,
    /// Stop now. `ok` when the run completed; else `reason` says why.
    Stop {
        /// The run completed normally.
        ok: bool,
        /// Why the run stops.
        reason: String,
    },
}
