//! The runtime's clocks: lock-step or real time ([`ClockMode`]), CLOCK_MONOTONIC and
//! absolute-deadline sleeps ([`clock`]), and steering a running real-time run ([`steer`]). The
//! model the real-time processes run is `formation-sampled`'s.

pub(crate) mod clock;
pub mod steer;

/// The clock of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// Every process meets at every integration stage (bit-identical to `formation run`).
    Lockstep,
    /// Every robot on its own virtual clock, one process.
    Sampled,
    /// Every robot on its own real clock, one process each.
    Realtime,
}

impl ClockMode {
    /// Its name on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Sampled => "sampled",
            ClockMode::Realtime => "realtime",
        }
    }
}
