//! [`FanIn`]: one receive loop over several topics of the same payload, e.g. the per-robot
//! uplink services of a robot's constraint neighbours, or of every robot at the coordinator.
//!
//! Per-sender services keep the traffic of a stage linear in the team size: a receiver only
//! gets (and is only woken by) the senders it needs, instead of every message of one shared
//! service.

use std::time::Instant;

use crate::liveness::{Liveness, PeerSet};
use crate::topic::{wait_loop, Flow, Payload, RecvError, Topic, WaitContext};

/// Errors of [`FanIn::new`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FanInError {
    /// No topic was given.
    #[error("a fan-in needs at least one topic")]
    Empty,
    /// A topic was opened without a subscriber.
    #[error("topic {0:?} has no subscriber")]
    NotASubscriber(String),
}

/// Receives from several topics (each opened with a subscriber) in one loop.
///
/// Topic `i` belongs to peer `i` of the [`PeerSet`] given to [`FanIn::recv_until`] (further
/// peers, e.g. a coordinator, may follow). Waiting blocks on the event listener of the first
/// topic whose peer is still awaited — every awaited message is needed anyway, so waking on
/// any one of them costs nothing — and re-polls every topic after each wake-up.
/// Wait strategy and liveness interval are those of the first topic.
pub struct FanIn<T: Payload> {
    topics: Vec<Topic<T>>,
    liveness: Liveness,
    next_termination_check: Instant,
}

impl<T: Payload> core::fmt::Debug for FanIn<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FanIn").field("topics", &self.topics.len()).finish_non_exhaustive()
    }
}

impl<T: Payload> FanIn<T> {
    /// A fan-in over `topics`, in peer order.
    pub fn new(topics: Vec<Topic<T>>) -> Result<Self, FanInError> {
        let first = topics.first().ok_or(FanInError::Empty)?;
        if let Some(t) = topics.iter().find(|t| !t.subscribes()) {
            return Err(FanInError::NotASubscriber(t.topic().to_owned()));
        }
        let liveness = first.liveness().clone();
        Ok(Self { topics, liveness, next_termination_check: Instant::now() })
    }

    /// Number of topics.
    pub fn len(&self) -> usize {
        self.topics.len()
    }

    /// Always false (a fan-in has at least one topic).
    pub fn is_empty(&self) -> bool {
        self.topics.is_empty()
    }

    /// The topics, in peer order.
    pub fn topics(&self) -> &[Topic<T>] {
        &self.topics
    }

    /// See [`Topic::prime_liveness`].
    pub fn prime_liveness(&mut self, peers: &PeerSet) -> Result<(), RecvError> {
        self.liveness.check_names_full(peers.awaited())?;
        Ok(())
    }

    /// Receives messages from every topic, handing each to `on_msg` with the index of its
    /// topic, until `on_msg` returns [`Flow::Done`]. Waiting, liveness, deadline and
    /// termination behave as in [`Topic::recv_until`]; `on_msg` should
    /// [`PeerSet::mark_done`] the peers that delivered, so that the wait blocks on one that
    /// has not.
    pub fn recv_until<F>(
        &mut self,
        deadline: Instant,
        peers: &mut PeerSet,
        mut on_msg: F,
    ) -> Result<(), RecvError>
    where
        F: FnMut(usize, T, &mut PeerSet) -> Flow,
    {
        let Self { topics, liveness, next_termination_check } = self;
        let first = &topics[0];
        let ctx =
            WaitContext { node: first.node(), options: first.options(), liveness, next_termination_check };
        let topics: &[Topic<T>] = topics;
        wait_loop(
            ctx,
            deadline,
            peers,
            |peers| {
                for (i, t) in topics.iter().enumerate() {
                    while let Some(msg) = t.receive_next()? {
                        if on_msg(i, msg, peers) == Flow::Done {
                            return Ok(Flow::Done);
                        }
                    }
                }
                Ok(Flow::Continue)
            },
            |peers| {
                let i = (0..topics.len()).find(|&i| peers.is_awaited(i)).unwrap_or(0);
                topics[i].listener()
            },
        )
    }
}
