//! Per-service resource limits derived from the size of a formation.
//!
//! iceoryx2's defaults (publish-subscribe: 2 publishers, 8 subscribers, 20 nodes, subscriber
//! buffer 2, history 0; event: 16 listeners, 16 notifiers, 36 nodes) are far too small for an
//! all-to-all topic, and they are fixed when a service is *created*. Every participant therefore
//! opens its services with the same [`Limits`], computed from the number of agents.

use serde::{Deserialize, Serialize};

/// Extra nodes a service admits beyond the participants (monitoring tools, a restarted process
/// whose dead predecessor has not been cleaned up yet).
pub const NODE_SLACK: usize = 2;

/// Per-publisher subscriber queue length used by [`Limits::for_agents`].
pub const SUBSCRIBER_BUFFER: usize = 8;

/// Capacities of one publish-subscribe service and of its companion event service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Number of processes expected to take part (agents + coordinator).
    pub participants: usize,
    /// Publish-subscribe: maximum number of publishers (one per participant).
    pub max_publishers: usize,
    /// Publish-subscribe: maximum number of subscribers (one per participant).
    pub max_subscribers: usize,
    /// Publish-subscribe: maximum number of nodes that may open the service.
    pub max_nodes: usize,
    /// Publish-subscribe: per-publisher queue length of each subscriber. With safe overflow the
    /// oldest sample is replaced once this many are unread, so it bounds how far a publisher may
    /// run ahead of a slow subscriber without losses.
    pub subscriber_buffer: usize,
    /// Publish-subscribe: samples a late subscriber can request on connection.
    pub history: usize,
    /// Publish-subscribe: samples a subscriber may hold at once (this crate copies samples out
    /// and releases them immediately, so small is enough).
    pub subscriber_max_borrowed: usize,
    /// Event: maximum number of listeners (one per participant).
    pub max_listeners: usize,
    /// Event: maximum number of notifiers (one per participant).
    pub max_notifiers: usize,
    /// Event: maximum number of nodes that may open the event service.
    pub event_max_nodes: usize,
}

impl Limits {
    /// Limits for a formation of `agents` agent processes plus one coordinator, where every
    /// participant has one publisher, one subscriber, one notifier and one listener per topic.
    ///
    /// The subscriber buffer is [`SUBSCRIBER_BUFFER`] regardless of `agents`: a lock-step
    /// protocol (every participant publishes once per step and waits for everyone) never has
    /// more than two unread samples per publisher, the rest is headroom for bursts (e.g. a
    /// coordinator sending several commands in a row). It is deliberately not scaled with the
    /// formation: each publisher preallocates about `max_subscribers * (buffer + borrowed)`
    /// samples, so shared memory already grows with N² over all publishers. History is 1 so
    /// that a late subscriber still gets the latest sample of each publisher.
    pub fn for_agents(agents: usize) -> Self {
        let participants = agents.max(1) + 1;
        Self {
            participants,
            max_publishers: participants,
            max_subscribers: participants,
            max_nodes: participants + NODE_SLACK,
            subscriber_buffer: SUBSCRIBER_BUFFER,
            history: 1,
            subscriber_max_borrowed: 2,
            max_listeners: participants,
            max_notifiers: participants,
            event_max_nodes: participants + NODE_SLACK,
        }
    }

    /// Limits for a service with `publishers` publishing and `subscribers` subscribing
    /// processes (each at least 1), e.g. one robot's uplink read by its neighbours, or the step
    /// records every robot sends to the coordinator. A process that both publishes and
    /// subscribes counts in both. Sized to the ports that really exist, since every publisher
    /// preallocates `max_subscribers · (buffer + borrowed)` samples: an all-to-all sizing
    /// ([`Limits::for_agents`]) of a many-to-one service wastes shared memory quadratically.
    pub fn for_ports(publishers: usize, subscribers: usize) -> Self {
        let (publishers, subscribers) = (publishers.max(1), subscribers.max(1));
        let participants = publishers + subscribers;
        Self {
            participants,
            max_publishers: publishers,
            max_subscribers: subscribers,
            max_nodes: participants + NODE_SLACK,
            subscriber_buffer: SUBSCRIBER_BUFFER,
            history: 1,
            subscriber_max_borrowed: 2,
            max_listeners: subscribers,
            max_notifiers: publishers,
            event_max_nodes: participants + NODE_SLACK,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_scale_with_agents() {
        let l = Limits::for_agents(10);
        assert_eq!(l.participants, 11);
        assert_eq!(l.max_publishers, 11);
        assert_eq!(l.max_subscribers, 11);
        assert_eq!(l.max_nodes, 13);
        assert_eq!(l.subscriber_buffer, SUBSCRIBER_BUFFER);
        assert_eq!(l.history, 1);
        assert_eq!(l.max_listeners, 11);
        assert_eq!(l.max_notifiers, 11);
        assert_eq!(l.event_max_nodes, 13);

        // Small formations keep a minimum buffer and exceed iceoryx2's tiny defaults.
        let s = Limits::for_agents(1);
        assert_eq!(s.participants, 2);
        assert_eq!(s.subscriber_buffer, 8);
        assert!(s.max_publishers >= 2 && s.max_subscribers >= 2);

        // Zero agents is treated as one (there is always someone to talk to).
        assert_eq!(Limits::for_agents(0), Limits::for_agents(1));

        // Everything grows monotonically and always covers every participant.
        for n in 1..200 {
            let a = Limits::for_agents(n);
            let b = Limits::for_agents(n + 1);
            assert_eq!(a.participants, n + 1);
            for (x, y) in [
                (a.max_publishers, b.max_publishers),
                (a.max_subscribers, b.max_subscribers),
                (a.max_nodes, b.max_nodes),
                (a.max_listeners, b.max_listeners),
                (a.max_notifiers, b.max_notifiers),
                (a.event_max_nodes, b.event_max_nodes),
            ] {
                assert!(x <= y);
                assert!(x >= a.participants);
            }
            assert!(a.subscriber_buffer >= 2);
        }
    }

    #[test]
    fn port_limits_cover_exactly_the_ports() {
        let l = Limits::for_ports(1, 7);
        assert_eq!((l.max_publishers, l.max_subscribers), (1, 7));
        assert_eq!((l.max_notifiers, l.max_listeners), (1, 7));
        assert_eq!(l.max_nodes, 8 + NODE_SLACK);
        assert_eq!(l.event_max_nodes, 8 + NODE_SLACK);
        assert_eq!(Limits::for_ports(0, 0), Limits::for_ports(1, 1));
    }
}
