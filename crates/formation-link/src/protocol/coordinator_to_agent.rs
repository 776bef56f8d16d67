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

/// The coordinator's command to one robot in a real-time run (Methods I and III): the constraint
/// force `g` to hold, computed at the coordinator's instant `t` from robot states the oldest of
/// which was sampled at `t_data` (its age decides staleness), both on the run's clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceFrame {
    /// The coordinator's control tick.
    pub tick: u64,
    /// The robot it is for (must be the channel's robot).
    pub robot: u32,
    /// When it was computed, s (run time).
    pub t: f64,
    /// Sampling time of the oldest robot state it was computed from, s.
    pub t_data: f64,
    /// The constraint force.
    pub g: [f64; 2],
}

/// An agent admitted to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Admitted {
    /// Robot.
    pub robot: u32,
    /// The instance of the process that runs it.
    pub instance: u64,
    /// Its process id on its own host (from its hello).
    pub pid: u32,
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
        /// The coordinator's process id on its own host.
        coordinator_pid: u32,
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
    /// Real time: run time `t0` is CLOCK_MONOTONIC `epoch_ns` (sent right after `Start`; every
    /// process of the run shares the host's monotonic clock).
    Epoch {
        /// CLOCK_MONOTONIC at the run's start time, ns.
        epoch_ns: u64,
    },
    /// Real time: robot `robot` sent nothing for 2 × max_age and is taken for dead; every
    /// robot brakes to rest.
    Halt {
        /// The dead robot.
        robot: u32,
        /// When it was detected, s.
        t: f64,
    },
    /// Real time: the run ends at `t` (before t_final: a robot died and the others are at
    /// rest); every agent reports what it measured and waits for `Stop`.
    End {
        /// The end, s.
        t: f64,
    },
    /// Real time: the target is at `target` from run time `from_t` on (`formation steer`).
    Steer {
        /// The new target position.
        target: [f64; 2],
        /// From when, s.
        from_t: f64,
    },
}

/// How many steps an agent may run ahead of the coordinator's last [`Control::Ack`]. The
/// record channel holds more than this per robot (see the transports' sizing), so a record is
/// never overwritten unseen: a sender at the window waits for the coordinator instead.
pub const RECORD_WINDOW: u64 = 512;

/// How often (in steps) the coordinator acknowledges records: a quarter of the window, so a
/// healthy coordinator's acks arrive long before any agent reaches the window.
pub const ACK_EVERY: u64 = RECORD_WINDOW / 4;
