//! Every robot on its own clock: the sampled-data model of a team, and its deterministic
//! single-process driver (`formation run --clock sampled`). The real-time processes of the
//! runtime (`formation launch --clock realtime`) run the same model on CLOCK_MONOTONIC, which is
//! what makes their statistical agreement meaningful.
//!
//! - [`control`]: the robot's plant, its controller (the force it holds between its instants,
//!   derived per method) and the coordinator's periodic computation; the staleness policy;
//! - [`network`]: the network model applied where a message is received (delay and jitter,
//!   Bernoulli and Gilbert–Elliott loss, outages) and what a receiver holds of a sender;
//! - [`rng`]: one random stream per link, from the run's seed;
//! - [`stats`]: deadline misses, loop jitter, data age, losses;
//! - [`robot`]: one robot's plant, controller and injected fault at one of its instants (what
//!   the sampled driver and the real-time agent both call);
//! - [`resample`]: a robot's timestamped states, resampled on the scenario's output grid;
//! - [`sampled`]: the driver, in virtual time;
//! - the summary's `comm` section from the loops' and links' statistics ([`comm_summary`]).
//!
//! Nothing here does I/O or reads a clock: the driver and the real processes call the same code
//! with virtual or real times.

pub mod control;
pub mod network;
pub mod resample;
pub mod rng;
pub mod robot;
pub mod sampled;
pub mod stats;

use formation_link::comm::{CommEvent, CommSummary, LinkComm, RobotComm, EVENTS_KEPT};
use formation_scenario::comm::{Comm, Endpoint};
use formation_scenario::Scenario;

use self::control::{Controller, CoordinatorModel};
use self::network::Slot;

/// The events of a run: the first [`EVENTS_KEPT`] and the count of all.
#[derive(Debug, Clone, Default)]
pub struct Books {
    events: Vec<CommEvent>,
    total: usize,
}

impl Books {
    /// Empty books (for a team of `n`; reserved room only).
    pub fn new(_n: usize) -> Self {
        Self::default()
    }

    /// Records an event.
    pub fn push(&mut self, t: f64, who: &str, what: String) {
        self.total += 1;
        if self.events.len() < EVENTS_KEPT {
            self.events.push(CommEvent { t, who: who.to_string(), what });
        }
    }

    /// Adds events counted elsewhere (an agent's report keeps only its first few).
    pub fn absorb(&mut self, events: &[CommEvent], total: usize) {
        for e in events {
            if self.events.len() < EVENTS_KEPT {
                self.events.push(e.clone());
            }
        }
        self.total += total;
    }

    /// The events in time order and their count.
    pub fn into_events(mut self) -> (Vec<CommEvent>, usize) {
        self.events.sort_by(|a, b| a.t.total_cmp(&b.t));
        (self.events, self.total)
    }
}

/// A receiver's link entry for the summary.
pub fn link_entry<M: Copy>(slot: &Slot<M>, from: Endpoint, to: Endpoint, names: &[String]) -> LinkComm {
    let s = &slot.stats;
    LinkComm {
        from: from.name(names),
        to: to.name(names),
        received: s.received,
        lost: s.lost + s.outage,
        outage: s.outage,
        overwritten: s.overwritten,
        late: s.late,
        age_s: s.age.percentiles(),
    }
}

/// A controller's loop and its incoming links.
pub fn robot_entries(c: &Controller, comm: &Comm, names: &[String]) -> (RobotComm, Vec<LinkComm>) {
    let r = c.robot();
    let t = comm.robots[r];
    let me = Endpoint::Robot(r);
    let mut links: Vec<LinkComm> = c
        .up_slots
        .iter()
        .zip(c.neighbours())
        .map(|(s, &j)| link_entry(s, Endpoint::Robot(j), me, names))
        .collect();
    links.extend(c.down_slot.iter().map(|s| link_entry(s, Endpoint::Coordinator, me, names)));
    (c.stats.summary(&names[r], t.period(), t.phase()), links)
}

/// The coordinator's loop and its incoming links.
pub fn coordinator_entries(
    c: &CoordinatorModel,
    comm: &Comm,
    names: &[String],
) -> (RobotComm, Vec<LinkComm>) {
    let links = c
        .slots
        .iter()
        .enumerate()
        .map(|(r, s)| link_entry(s, Endpoint::Robot(r), Endpoint::Coordinator, names))
        .collect();
    let t = comm.coordinator;
    (c.stats.summary(formation_scenario::comm::COORDINATOR, t.period(), t.phase()), links)
}

/// The summary's `comm` section of a run whose loops are all in this process.
pub fn comm_summary(
    sc: &Scenario,
    comm: &Comm,
    clock: &str,
    ctrls: &[&Controller],
    coord: Option<&CoordinatorModel>,
    (events, events_total): (Vec<CommEvent>, usize),
) -> CommSummary {
    let mut robots = Vec::with_capacity(ctrls.len());
    let mut links = Vec::new();
    for c in ctrls {
        let (r, l) = robot_entries(c, comm, &sc.names);
        robots.push(r);
        links.extend(l);
    }
    let coordinator = coord.map(|c| {
        let (r, l) = coordinator_entries(c, comm, &sc.names);
        links.extend(l);
        r
    });
    summary_of(comm, clock, robots, coordinator, links, events, events_total)
}

/// The `comm` section from its parts.
pub fn summary_of(
    comm: &Comm,
    clock: &str,
    robots: Vec<RobotComm>,
    coordinator: Option<RobotComm>,
    links: Vec<LinkComm>,
    events: Vec<CommEvent>,
    events_total: usize,
) -> CommSummary {
    CommSummary {
        clock: clock.to_string(),
        seed: comm.seed,
        max_age_s: comm.max_age,
        extrapolate: match comm.extrapolate {
            formation_scenario::comm::Extrapolate::None => "none".into(),
            formation_scenario::comm::Extrapolate::Velocity => "velocity".into(),
        },
        brake: comm.brake,
        robots,
        coordinator,
        links: links.into_iter().filter(|l| l.received > 0 || l.age_s.max > 0.0).collect(),
        events,
        events_total,
    }
}
