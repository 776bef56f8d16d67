//! Coordinator → robot: the per-robot downlink of a stage (`down/<k>`) and the control blobs
//! every agent reads (`ctl`).

use serde::{Deserialize, Serialize};

/// The coordinator's answer to one robot for one stage (`formation_core::method::Downlink`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DownMsg {
    /// Step.
    pub step: u64,
    /// Stage.
    pub stage: u32,
    /// The robot it is for (must be the channel's robot).
    pub robot: u32,
    /// First pair.
    pub a: [f64; 2],
    /// Second pair.
    pub b: [f64; 2],
}

/// An agent admitted to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Admitted {
    /// Robot.
    pub robot: u32,
    /// The instance of the process that runs it.
    pub instance: u64,
}

/// Coordinator → agents (`ctl`, no history: a newcomer never sees an earlier message).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Control {
    /// Everyone is here and consistent: integrate. Names the admitted member of every robot and
    /// the coordinator's instance; an agent whose instance is not listed was not admitted.
    Start {
        /// One entry per robot, in robot order.
        members: Vec<Admitted>,
        /// The coordinator's instance.
        coordinator: u64,
    },
    /// The agent `instance` claiming `robot` is not admitted, and why (another process already
    /// runs the robot, the run has started, its hello does not match the run).
    Refused {
        /// The robot claimed.
        robot: u32,
        /// The refused instance.
        instance: u64,
        /// Why.
        reason: String,
    },
    /// Flow control: every step record up to `step` (of every robot) is written; agents may
    /// run at most [`RECORD_WINDOW`] steps ahead of it.
    Ack {
        /// Last step written.
        step: u64,
    },
    /// Stop now. `ok` when the run completed; else `reason` says why.
    Stop {
        /// The run completed normally.
        ok: bool,
        /// Why the run stops.
        reason: String,
    },
}

/// How many steps an agent may run ahead of the coordinator's last [`Control::Ack`]. The
/// record channel holds more than this per robot (see the transports' sizing), so a record is
/// never overwritten unseen: a sender at the window waits for the coordinator instead.
pub const RECORD_WINDOW: u64 = 512;

/// How often (in steps) the coordinator acknowledges records: a quarter of the window, so a
/// healthy coordinator's acks arrive long before any agent reaches the window.
pub const ACK_EVERY: u64 = RECORD_WINDOW / 4;
