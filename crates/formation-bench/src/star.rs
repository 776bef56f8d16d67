//! A star lock-step barrier: one hub and `leaves` leaves over per-leaf topics (`up/<i>` from
//! leaf i to the hub, `down/<i>` from the hub to leaf i). Each round every leaf publishes one
//! [`BarrierMsg`] on its uplink and waits for the hub's answer on its downlink; the hub waits for
//! every leaf's uplink of the round, then publishes one answer per leaf.
//!
//! This is the shape of a runtime stage under Methods I and III (every robot's uplink to the
//! coordinator, one downlink back to each), and the per-robot services are the runtime's, without
//! its frames, codec, numerics or records: the floor a coordinator-centred stage can reach over
//! bare iceoryx2 topics.

use std::time::{Duration, Instant};

use formation_ipc::{FanIn, FanInError, Flow, Limits, Participant, PeerSet, Role, Topic, TopicOptions};

use crate::barrier::{BarrierError, BarrierMsg, BarrierSetupError};

/// Sender id of the hub in its answers.
pub const HUB: u32 = u32::MAX;

fn options(base: TopicOptions, publish: bool) -> TopicOptions {
    let mut o = base;
    o.limits = Limits::for_ports(1, 1);
    o.limits.history = 0;
    o.publish = publish;
    o.subscribe = !publish;
    o
}

fn up_name(i: u32) -> String {
    format!("up/{i}")
}

fn down_name(i: u32) -> String {
    format!("down/{i}")
}

/// Waits until every topic has its publisher, subscriber and listener (the other end opened it).
fn wait_connected<T: formation_ipc::Payload>(
    topics: &[&Topic<T>],
    deadline: Instant,
) -> Result<(), BarrierError> {
    let start = Instant::now();
    for t in topics {
        loop {
            let (p, s, l) = t.port_counts();
            if p >= 1 && s >= 1 && l >= 1 {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(BarrierError::Recv(formation_ipc::RecvError::Timeout {
                    waited: now - start,
                    awaited: vec![t.topic().to_owned()],
                }));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    Ok(())
}

/// The hub's answer to leaf `leaf` in `round`, given the sum of the senders' indices it saw.
fn answer(round: u64, leaf: u32, sender_sum: f64) -> [f64; 4] {
    [round as f64, f64::from(leaf), sender_sum, 0.0]
}

/// Sum of the indices of leaves 0 … leaves − 1 (what the hub's answers carry).
pub fn sender_sum(leaves: u32) -> f64 {
    let n = f64::from(leaves);
    n * (n - 1.0) / 2.0
}

/// The hub of the star.
pub struct StarHub {
    ups: FanIn<BarrierMsg>,
    downs: Vec<Topic<BarrierMsg>>,
    leaves: u32,
    round: u64,
    peers: PeerSet,
    current: Vec<Option<BarrierMsg>>,
}

impl core::fmt::Debug for StarHub {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("StarHub").field("leaves", &self.leaves).field("round", &self.round).finish()
    }
}

impl StarHub {
    /// Opens the hub's end of every leaf's uplink and downlink; the participant must be the
    /// coordinator.
    pub fn new(
        participant: &Participant,
        leaves: u32,
        base: TopicOptions,
    ) -> Result<Self, BarrierSetupError> {
        if participant.role() != Role::Coordinator || leaves == 0 {
            return Err(BarrierSetupError::BadRole { role: participant.role(), agents: leaves });
        }
        let ups = (0..leaves)
            .map(|i| participant.topic::<BarrierMsg>(&up_name(i), options(base, false)))
            .collect::<Result<Vec<_>, _>>()?;
        let downs = (0..leaves)
            .map(|i| participant.topic::<BarrierMsg>(&down_name(i), options(base, true)))
            .collect::<Result<Vec<_>, _>>()?;
        let ups = FanIn::new(ups).map_err(|e: FanInError| BarrierSetupError::FanIn(e.to_string()))?;
        let run = participant.run();
        let peers = PeerSet::new((0..leaves).map(|i| formation_ipc::role_node_name(run, Role::Agent(i))));
        Ok(Self { ups, downs, leaves, round: 0, peers, current: vec![None; leaves as usize] })
    }

    /// Waits until every leaf has opened its ends.
    pub fn wait_ready(&mut self, deadline: Instant) -> Result<(), BarrierError> {
        let mut all: Vec<&Topic<BarrierMsg>> = self.ups.topics().iter().collect();
        all.extend(self.downs.iter());
        wait_connected(&all, deadline)
    }

    /// One round: every leaf's uplink of the round, then one answer per leaf. Returns the
    /// uplinks, by leaf.
    pub fn step(&mut self, deadline: Instant) -> Result<&[Option<BarrierMsg>], BarrierError> {
        let round = self.round;
        self.peers.await_all();
        self.current.iter_mut().for_each(|m| *m = None);
        let mut violation: Option<(&'static str, BarrierMsg)> = None;
        let current = &mut self.current;
        self.ups.recv_until(deadline, &mut self.peers, |i, msg, peers| {
            if msg.sender as usize != i {
                violation = Some(("a message of another sender on a leaf's uplink", msg));
                return Flow::Done;
            }
            if msg.round != round || current[i].is_some() {
                violation = Some(("a message of another round", msg));
                return Flow::Done;
            }
            current[i] = Some(msg);
            peers.mark_done(i);
            Flow::done_when(peers.is_complete())
        })?;
        if let Some((what, msg)) = violation {
            return Err(BarrierError::Protocol { round, what, msg });
        }
        let sum: f64 = self.current.iter().flatten().map(|m| m.data[1]).sum();
        for (i, t) in self.downs.iter().enumerate() {
            let i = i as u32;
            t.publish(&BarrierMsg { round, sender: HUB, data: answer(round, i, sum) })?;
        }
        self.round += 1;
        Ok(&self.current)
    }
}

/// A leaf of the star.
#[derive(Debug)]
pub struct StarLeaf {
    up: Topic<BarrierMsg>,
    down: Topic<BarrierMsg>,
    me: u32,
    leaves: u32,
    round: u64,
    hub: PeerSet,
}

impl StarLeaf {
    /// Opens leaf `i`'s uplink and downlink; the participant must be `Role::Agent(i)` with
    /// `i < leaves`.
    pub fn new(
        participant: &Participant,
        leaves: u32,
        base: TopicOptions,
    ) -> Result<Self, BarrierSetupError> {
        let me = match participant.role() {
            Role::Agent(i) if i < leaves => i,
            role => return Err(BarrierSetupError::BadRole { role, agents: leaves }),
        };
        let up = participant.topic::<BarrierMsg>(&up_name(me), options(base, true))?;
        let down = participant.topic::<BarrierMsg>(&down_name(me), options(base, false))?;
        let hub = PeerSet::new([formation_ipc::role_node_name(participant.run(), Role::Coordinator)]);
        Ok(Self { up, down, me, leaves, round: 0, hub })
    }

    /// Waits until the hub has opened its ends of this leaf's topics.
    pub fn wait_ready(&mut self, deadline: Instant) -> Result<(), BarrierError> {
        wait_connected(&[&self.up, &self.down], deadline)
    }

    /// One round: publishes `data`, waits for the hub's answer and checks it.
    pub fn step(&mut self, data: [f64; 4], deadline: Instant) -> Result<BarrierMsg, BarrierError> {
        let round = self.round;
        self.up.publish(&BarrierMsg { round, sender: self.me, data })?;
        self.hub.await_all();
        let mut got = None;
        self.down.recv_until(deadline, &mut self.hub, |msg, peers| {
            got = Some(msg);
            peers.mark_done(0);
            Flow::Done
        })?;
        let Some(msg) = got else {
            return Err(BarrierError::Recv(formation_ipc::RecvError::Timeout {
                waited: Duration::ZERO,
                awaited: vec![self.down.topic().to_owned()],
            }));
        };
        if msg.sender != HUB
            || msg.round != round
            || msg.data != answer(round, self.me, sender_sum(self.leaves))
        {
            return Err(BarrierError::Protocol { round, what: "a wrong answer of the hub", msg });
        }
        self.round += 1;
        Ok(msg)
    }
}
