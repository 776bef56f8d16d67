//! Robot → coordinator: the stage uplink under Methods I and III (the frame of
//! [`crate::protocol::agent_to_agent::UpMsg`] on `up/<k>`), the step records the trajectory is
//! made of (`rec`), and the status blobs (`status`).

use serde::{Deserialize, Serialize};

pub use crate::protocol::agent_to_agent::UpMsg;

/// Most state entries a step record carries per robot.
pub const RECORD_STATE_MAX: usize = 6;

/// A robot's state slice after a completed step (step 0: the initial state).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RecMsg {
    /// Steps completed.
    pub step: u64,
    /// Time after the step.
    pub t: f64,
    /// Number of used entries of `state` (≤ [`RECORD_STATE_MAX`]).
    pub len: u32,
    /// The robot's state slice (its first `len` entries).
    pub state: [f64; RECORD_STATE_MAX],
}

/// "I am robot `robot`": sent until the coordinator answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Robot index it runs.
    pub robot: u32,
    /// Robot name in the scenario.
    pub name: String,
    /// Process id (for the logs; membership is by `instance`).
    pub pid: u32,
    /// The process's instance (see [`crate::ids::Member`]).
    pub instance: u64,
    /// [`crate::protocol::PROTOCOL_VERSION`] it speaks.
    pub protocol: u32,
    /// Hash of the scenario it loaded (file bytes and command-line overrides).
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
    /// Frames published (stage uplinks and step records).
    pub sent: u64,
    /// Frames received and used.
    pub received: u64,
    /// Frames received and dropped: failing verification (another run's, forged, corrupted) or
    /// sent by a process that was not admitted. 0 in a healthy run.
    pub skipped: u64,
    /// Total time spent waiting for messages, seconds.
    pub wait_s: f64,
    /// Longest single wait, seconds.
    pub wait_max_s: f64,
    /// Time spent waiting for the coordinator's acknowledgement of records (flow control),
    /// seconds.
    pub flow_wait_s: f64,
    /// Wall time from start to the last step, seconds.
    pub wall_s: f64,
}

/// Agent → coordinator (`status`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Status {
    /// Joining.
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
    /// The agent stops because of a peer, at `step` (the step it was taking); told so that the
    /// coordinator names the robot at fault, not the one that noticed.
    Peer {
        /// Robot.
        robot: u32,
        /// Step being taken.
        step: u64,
        /// What it saw.
        fault: crate::fault::PeerFault,
    },
    /// The agent completed every step.
    Done(AgentReport),
    /// A tool's request (sender [`crate::ids::TOOL_ID`]).
    Request(crate::protocol::control::Request),
    /// Real time: the agent ran its last instant; what its loop and its links measured.
    Measured(LoopReport),
}

/// What a real-time agent measured (its part of summary.json's `comm` section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopReport {
    /// Its exchanges.
    pub report: AgentReport,
    /// Its control loop.
    pub robot: crate::comm::RobotComm,
    /// Its incoming links.
    pub links: Vec<crate::comm::LinkComm>,
    /// Its first events (as many as fit in a frame).
    pub events: Vec<crate::comm::CommEvent>,
    /// How many events it had.
    pub events_total: usize,
}
