//! An all-to-all lock-step barrier over a [`Topic`]: every agent publishes one
//! [`BarrierMsg`] per round and waits until it has the same round from every other agent.
//!
//! This is the communication pattern of a lock-step formation tick; `ipc-barrier` benchmarks it.

use std::time::Instant;

use formation_ipc::ZeroCopySend;
use formation_ipc::{
    Flow, OpenError, Participant, PeerSet, PublishError, RecvError, Role, Topic, TopicOptions,
};

/// The message of one agent in one barrier round.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct BarrierMsg {
    /// Round number, starting at 0.
    pub round: u64,
    /// Index of the sending agent.
    pub sender: u32,
    /// Payload carried along (e.g. a robot state).
    pub data: [f64; 4],
}

/// Errors of [`Barrier::new`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BarrierSetupError {
    /// The participant is not an agent, or its index is not below the agent count.
    #[error("role {role} cannot take part in a barrier of {agents} agents")]
    BadRole {
        /// The participant's role.
        role: Role,
        /// Number of agents.
        agents: u32,
    },
    /// Opening the topic failed.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// The hub's receive loop over the leaves' uplinks could not be made.
    #[error("fan-in over the uplinks: {0}")]
    FanIn(String),
}

/// Errors of a barrier round.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BarrierError {
    /// Publishing our message failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Waiting for the others failed (a peer died, timeout, termination).
    #[error(transparent)]
    Recv(#[from] RecvError),
    /// A peer sent something the protocol does not allow (wrong round, duplicate, unknown
    /// sender).
    #[error("protocol violation in round {round}: {what} (message {msg:?})")]
    Protocol {
        /// Our current round.
        round: u64,
        /// What was wrong.
        what: &'static str,
        /// The offending message.
        msg: BarrierMsg,
    },
}

/// One agent's side of the barrier.
#[derive(Debug)]
pub struct Barrier {
    topic: Topic<BarrierMsg>,
    me: u32,
    agents: u32,
    round: u64,
    peers: PeerSet,
    /// Messages of the current round, by sender.
    current: Vec<Option<BarrierMsg>>,
    /// Messages of the next round that arrived early, by sender.
    early: Vec<Option<BarrierMsg>>,
    trace: Option<Vec<(u32, u64)>>,
}

impl Barrier {
    /// Opens the barrier topic `topic` for `agents` agents; the participant must be
    /// `Role::Agent(i)` with `i < agents`.
    pub fn new(
        participant: &Participant,
        agents: u32,
        topic: &str,
        options: TopicOptions,
    ) -> Result<Self, BarrierSetupError> {
        let me = match participant.role() {
            Role::Agent(i) if i < agents => i,
            role => return Err(BarrierSetupError::BadRole { role, agents }),
        };
        let topic = participant.topic::<BarrierMsg>(topic, options)?;
        let run = participant.run();
        let peers = PeerSet::new((0..agents).map(|i| formation_ipc::role_node_name(run, Role::Agent(i))));
        Ok(Self {
            topic,
            me,
            agents,
            round: 0,
            peers,
            current: vec![None; agents as usize],
            early: vec![None; agents as usize],
            trace: None,
        })
    }

    /// Records every received message's `(sender, round)` in arrival order (see
    /// [`Barrier::trace`]).
    pub fn enable_trace(&mut self) {
        self.trace = Some(Vec::new());
    }

    /// The `(sender, round)` of every message received, in arrival order, if tracing is on.
    pub fn trace(&self) -> Option<&[(u32, u64)]> {
        self.trace.as_deref()
    }

    /// The next round to be run.
    pub fn round(&self) -> u64 {
        self.round
    }

    /// The underlying topic.
    pub fn topic_mut(&mut self) -> &mut Topic<BarrierMsg> {
        &mut self.topic
    }

    /// Waits until all agents are alive and connected.
    pub fn wait_ready(&mut self, deadline: Instant) -> Result<(), RecvError> {
        self.topic.wait_ready(&self.peers, deadline)
    }

    /// Runs one round: publishes `data`, then waits (until `deadline`) for this round's message
    /// of every other agent. Returns all agents' messages of the round, indexed by sender.
    pub fn step(&mut self, data: [f64; 4], deadline: Instant) -> Result<Vec<BarrierMsg>, BarrierError> {
        let round = self.round;
        let me = self.me;
        let own = BarrierMsg { round, sender: me, data };
        self.topic.publish(&own)?;

        self.peers.await_all();
        self.current.iter_mut().for_each(|m| *m = None);
        self.current[me as usize] = Some(own);
        self.peers.mark_done(me as usize);
        for s in 0..self.agents as usize {
            if let Some(m) = self.early[s].take() {
                self.current[s] = Some(m);
                self.peers.mark_done(s);
            }
        }

        let mut violation: Option<(&'static str, BarrierMsg)> = None;
        if !self.peers.is_complete() {
            let (current, early, trace) = (&mut self.current, &mut self.early, &mut self.trace);
            let agents = self.agents;
            self.topic.recv_until(deadline, &mut self.peers, |msg, peers| {
                if msg.sender == me {
                    // Our own sample, looped back by our subscriber.
                    return Flow::Continue;
                }
                if let Some(t) = trace.as_mut() {
                    t.push((msg.sender, msg.round));
                }
                let s = msg.sender as usize;
                if msg.sender >= agents {
                    violation = Some(("unknown sender", msg));
                    return Flow::Done;
                }
                if msg.round == round {
                    if current[s].is_some() {
                        violation = Some(("duplicate message", msg));
                        return Flow::Done;
                    }
                    current[s] = Some(msg);
                    peers.mark_done(s);
                } else if msg.round == round + 1 {
                    if early[s].is_some() {
                        violation = Some(("two messages ahead of the round", msg));
                        return Flow::Done;
                    }
                    early[s] = Some(msg);
                } else {
                    violation = Some(("message from an old or far-future round", msg));
                    return Flow::Done;
                }
                Flow::done_when(peers.is_complete())
            })?;
        }
        if let Some((what, msg)) = violation {
            return Err(BarrierError::Protocol { round, what, msg });
        }
        self.round += 1;
        // Every slot is filled once the peer set is complete.
        Ok(self.current.iter().flatten().copied().collect())
    }
}
