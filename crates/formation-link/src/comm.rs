//! `summary.json`'s `comm` section: what a run under the sampled or the real-time clock
//! measured about its controllers and its links (absent from lock-step runs).

use serde::{Deserialize, Serialize};

/// The median, the 99th percentile and the maximum of a measured quantity, s.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// One process's control loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotComm {
    /// Robot name (or "coordinator").
    pub name: String,
    /// Controller period, s.
    pub period_s: f64,
    /// Phase offset, s.
    pub phase_s: f64,
    /// Control instants run.
    pub ticks: u64,
    /// Instants that ran after the next one was due, or not at all.
    pub deadline_misses: u64,
    /// Wake-up lateness of the instants.
    pub jitter_s: Percentiles,
    /// Time spent in the safe action (braking on stale data), s.
    pub stale_s: f64,
    /// Times it entered the safe action.
    pub stale_episodes: u32,
    /// Real time: its trajectory records the transport lost on the way to the coordinator.
    pub records_skipped: u64,
}

/// One directed link, as its receiver saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkComm {
    /// Sender (robot name or "coordinator").
    pub from: String,
    /// Receiver.
    pub to: String,
    /// Messages that reached the receiver's network model.
    pub received: u64,
    /// Lost by the model (random loss and outages).
    pub lost: u64,
    /// Of those, lost in scheduled outages.
    pub outage: u64,
    /// Lost by the transport (receive buffer overwritten).
    pub overwritten: u64,
    /// Reordered by jitter behind a newer message, and dropped.
    pub late: u64,
    /// Age of the data held at the receiver's instants.
    pub age_s: Percentiles,
}

/// Something that happened during the run: a link went stale or came back, a robot died, the
/// target moved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommEvent {
    /// Time, s.
    pub t: f64,
    /// Who (robot name or "coordinator").
    pub who: String,
    /// What, in words.
    pub what: String,
}

/// Most events kept in the summary (the count is always complete).
pub const EVENTS_KEPT: usize = 256;

/// The `comm` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommSummary {
    /// "sampled" or "realtime".
    pub clock: String,
    /// The network model's seed.
    pub seed: u64,
    /// Staleness threshold, s.
    pub max_age_s: f64,
    /// "none" or "velocity".
    pub extrapolate: String,
    /// Braking rate of the safe action, 1/s.
    pub brake: f64,
    /// Every robot's loop, in robot order.
    pub robots: Vec<RobotComm>,
    /// The coordinator's loop (Methods I and III; in real time under every method).
    pub coordinator: Option<RobotComm>,
    /// Every link with traffic.
    pub links: Vec<LinkComm>,
    /// Events in time order (the first [`EVENTS_KEPT`]).
    pub events: Vec<CommEvent>,
    /// Number of events.
    pub events_total: usize,
}

impl CommSummary {
    /// Deadline misses over every loop.
    pub fn misses(&self) -> u64 {
        self.robots.iter().chain(self.coordinator.as_ref()).map(|r| r.deadline_misses).sum()
    }

    /// Instants run over every loop.
    pub fn ticks(&self) -> u64 {
        self.robots.iter().chain(self.coordinator.as_ref()).map(|r| r.ticks).sum()
    }
}
