//! Robot → robot: the stage uplink a robot publishes on its own channel (`up/<k>`), read by its
//! constraint neighbours under Method II and by the coordinator under Methods I and III (the
//! same frame: see [`crate::protocol::agent_to_coordinator`]).

/// A robot's message of one stage: its position and two method-defined pairs
/// (`formation_core::method::Uplink`), with the stage it belongs to. The sending robot is the
/// frame's sender.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpMsg {
    /// Step (1-based: the step being taken; in a real-time run, the sender's control tick).
    pub step: u64,
    /// Stage within the step (0-based; 0 in a real-time run).
    pub stage: u32,
    /// Stage time (in a real-time run: the sender's clock when it sampled its state).
    pub t: f64,
    /// Position.
    pub q: [f64; 2],
    /// First pair.
    pub a: [f64; 2],
    /// Second pair.
    pub b: [f64; 2],
}
