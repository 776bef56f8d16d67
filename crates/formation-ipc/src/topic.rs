//! [`Topic`]: a typed publish-subscribe endpoint plus the event service used to wake waiters.

use std::rc::Rc;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::limits::Limits;
use crate::liveness::{CheckError, DeathEvidence, Liveness, LivenessError, PeerSet};
use crate::naming::service_name;
use crate::participant::{termination_requested, Participant};
use formation_link::wait::{Idle, Idler, WaitStrategy};

/// Payload types that can travel over a [`Topic`]: fixed-layout, self-contained values.
///
/// Implement it by `#[derive(Clone, Copy, Debug, ZeroCopySend)] #[repr(C)]` on a struct of
/// plain numbers / arrays defined in one crate shared by all processes (iceoryx2 checks type
/// name, size and alignment when a service is opened). Prefer fields for which every bit
/// pattern is valid (integers, floats, arrays of those): the bytes come from another process.
pub trait Payload: ZeroCopySend + Copy + core::fmt::Debug + 'static {}
impl<T: ZeroCopySend + Copy + core::fmt::Debug + 'static> Payload for T {}

/// Event id used for "a sample was published".
const EVENT_SENT: usize = 0;
/// Event id iceoryx2 emits when it cleans up a dead notifier: wakes waiters so they check
/// liveness right away.
const EVENT_NOTIFIER_DEAD: usize = 1;

/// Longest topic accepted by [`Participant::topic`].
pub const TOPIC_MAX_LEN: usize = 64;

/// How a [`Topic`] is opened and how it waits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopicOptions {
    /// Service capacities; every participant must use the same values (see
    /// [`Limits::for_agents`]).
    pub limits: Limits,
    /// How [`Topic::recv_until`] waits.
    pub wait: WaitStrategy,
    /// How often a waiting receiver checks peer liveness, deadline and termination requests.
    pub liveness_interval: Duration,
    /// Create a publisher (and notifier).
    pub publish: bool,
    /// Create a subscriber (and listener).
    pub subscribe: bool,
    /// Notify the event service after each publish. Needed whenever some receiver may block
    /// ([`WaitStrategy::blocks`]); cheap otherwise, since iceoryx2 coalesces notifications to a
    /// listener that has not consumed the previous one.
    pub notify: bool,
    /// How long opening may retry while another process is creating or tearing down the same
    /// service.
    pub open_timeout: Duration,
}

impl TopicOptions {
    /// Default options for the given limits: publish and subscribe, default wait strategy,
    /// 50 ms liveness interval, notifications on.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            wait: WaitStrategy::default(),
            liveness_interval: Duration::from_millis(50),
            publish: true,
            subscribe: true,
            notify: true,
            open_timeout: Duration::from_secs(5),
        }
    }

    /// Sets the wait strategy.
    pub fn wait(mut self, wait: WaitStrategy) -> Self {
        self.wait = wait;
        self
    }
}

/// Errors of [`Participant::topic`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OpenError {
    /// The topic is not `[A-Za-z0-9_.-]` segments separated by `/`, or too long.
    #[error("invalid topic {topic:?}: {reason}")]
    InvalidTopic {
        /// The rejected topic.
        topic: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// iceoryx2 rejected the service name.
    #[error("invalid service name {name:?}: {reason}")]
    ServiceName {
        /// The rejected name.
        name: String,
        /// iceoryx2's complaint.
        reason: String,
    },
    /// Opening/creating the publish-subscribe service failed.
    #[error("opening publish-subscribe service {name:?} failed: {source}")]
    PubSub {
        /// Service name.
        name: String,
        /// iceoryx2 error.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// Opening/creating the event service failed.
    #[error("opening event service {name:?} failed: {source}")]
    Event {
        /// Service name.
        name: String,
        /// iceoryx2 error.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// Creating the publisher failed.
    #[error("creating publisher failed: {0}")]
    Publisher(#[source] PublisherCreateError),
    /// Creating the subscriber failed.
    #[error("creating subscriber failed: {0}")]
    Subscriber(#[source] SubscriberCreateError),
    /// Creating the notifier failed.
    #[error("creating notifier failed: {0}")]
    Notifier(#[source] NotifierCreateError),
    /// Creating the listener failed.
    #[error("creating listener failed: {0}")]
    Listener(#[source] ListenerCreateError),
}

/// Errors of [`Topic::publish`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PublishError {
    /// The topic was opened with `publish: false`.
    #[error("topic {0:?} has no publisher")]
    NotAPublisher(String),
    /// Delivering the sample failed.
    #[error("sending failed: {0}")]
    Send(#[source] SendError),
    /// The sample was delivered but waking the receivers failed.
    #[error("notifying receivers failed: {0}")]
    Notify(#[source] NotifierNotifyError),
}

/// Errors of receiving ([`Topic::try_recv`], [`Topic::recv_until`], [`Topic::wait_ready`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecvError {
    /// An awaited peer died (or vanished) while we were waiting for it.
    #[error("peer {name} is dead ({evidence:?})")]
    PeerDead {
        /// Node name of the dead peer (`<run>/agent-3`).
        name: String,
        /// How it was found dead.
        evidence: DeathEvidence,
    },
    /// The deadline passed.
    #[error("timed out after {waited:?}; still waiting for {awaited:?}")]
    Timeout {
        /// Time spent in this wait.
        waited: Duration,
        /// Peers that had not delivered yet.
        awaited: Vec<String>,
    },
    /// SIGINT/SIGTERM was received.
    #[error("termination requested")]
    Terminated,
    /// The topic was opened with `subscribe: false`.
    #[error("topic {0:?} has no subscriber")]
    NotASubscriber(String),
    /// iceoryx2 failed to receive.
    #[error("receiving failed: {0}")]
    Receive(#[source] ReceiveError),
    /// Waiting on the event listener failed.
    #[error("waiting on the event listener failed: {0}")]
    Wait(#[source] ListenerWaitError),
    /// Listing nodes for the liveness check failed.
    #[error(transparent)]
    Liveness(#[from] LivenessError),
}

impl From<CheckError> for RecvError {
    fn from(e: CheckError) -> Self {
        match e {
            CheckError::PeerDead { name, evidence } => RecvError::PeerDead { name, evidence },
            CheckError::Liveness(e) => RecvError::Liveness(e),
        }
    }
}

/// Returned by the message handler of [`Topic::recv_until`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep receiving.
    Continue,
    /// The awaited condition holds; return `Ok(())`.
    Done,
}

impl Flow {
    /// [`Flow::Done`] once `done` holds, else [`Flow::Continue`].
    pub fn done_when(done: bool) -> Self {
        if done {
            Flow::Done
        } else {
            Flow::Continue
        }
    }
}

/// A typed, all-to-all publish-subscribe endpoint of one run: the iceoryx2 service
/// `formation/<run>/<topic>` with this process's publisher and subscriber, plus the event
/// service of the same name with this process's notifier and listener (used to wake blocked
/// receivers).
///
/// A subscriber receives from every publisher of the service, including its own; filter by a
/// sender field in `T` if needed.
pub struct Topic<T: Payload> {
    topic: String,
    service: String,
    node: Rc<Node<ipc::Service>>,
    // Ports are declared before the factories so that they are dropped first.
    publisher: Option<Publisher<ipc::Service, T, ()>>,
    notifier: Option<Notifier<ipc::Service>>,
    subscriber: Option<Subscriber<ipc::Service, T, ()>>,
    listener: Option<Listener<ipc::Service>>,
    pubsub: PubSubFactory<ipc::Service, T, ()>,
    event: EventFactory<ipc::Service>,
    options: TopicOptions,
    liveness: Liveness,
    /// Next time a wait checks for SIGINT/SIGTERM even if messages keep arriving (a healthy
    /// fast loop never waits long enough for the stall-driven liveness check).
    next_termination_check: Instant,
}

impl<T: Payload> core::fmt::Debug for Topic<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Topic")
            .field("service", &self.service)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

fn validate_topic(topic: &str) -> Result<(), OpenError> {
    let bad = |reason| Err(OpenError::InvalidTopic { topic: topic.to_owned(), reason });
    if topic.is_empty() {
        return bad("empty");
    }
    if topic.len() > TOPIC_MAX_LEN {
        return bad("longer than 64 bytes");
    }
    for seg in topic.split('/') {
        if seg.is_empty() {
            return bad("empty path segment");
        }
        if seg.chars().any(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))) {
            return bad("characters outside [A-Za-z0-9_.-/]");
        }
    }
    Ok(())
}

fn pubsub_transient(e: &PublishSubscribeOpenOrCreateError) -> bool {
    use PublishSubscribeOpenOrCreateError as E;
    matches!(
        e,
        E::SystemInFlux
            | E::PublishSubscribeOpenError(
                PublishSubscribeOpenError::DoesNotExist
                    | PublishSubscribeOpenError::IsMarkedForDestruction
                    | PublishSubscribeOpenError::HangsInCreation
                    | PublishSubscribeOpenError::InternalFailure
                    | PublishSubscribeOpenError::ServiceInCorruptedState
            )
            | E::PublishSubscribeCreateError(
                PublishSubscribeCreateError::AlreadyExists
                    | PublishSubscribeCreateError::IsBeingCreatedByAnotherInstance
                    | PublishSubscribeCreateError::HangsInCreation
            )
    )
}

fn event_transient(e: &EventOpenOrCreateError) -> bool {
    use EventOpenOrCreateError as E;
    matches!(
        e,
        E::SystemInFlux
            | E::EventOpenError(
                EventOpenError::DoesNotExist
                    | EventOpenError::IsMarkedForDestruction
                    | EventOpenError::HangsInCreation
                    | EventOpenError::InternalFailure
                    | EventOpenError::ServiceInCorruptedState
            )
            | E::EventCreateError(
                EventCreateError::AlreadyExists | EventCreateError::IsBeingCreatedByAnotherInstance
            )
    )
}

/// Retries `op` while it fails with a transient error, until `timeout`.
fn retry<R, E>(
    timeout: Duration,
    transient: impl Fn(&E) -> bool,
    mut op: impl FnMut() -> Result<R, E>,
) -> Result<R, E> {
    let start = Instant::now();
    loop {
        match op() {
            Ok(v) => return Ok(v),
            Err(e) if transient(&e) && start.elapsed() < timeout => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e),
        }
    }
}

impl Participant {
    /// Opens (or creates) `topic` of this run with payload `T`.
    ///
    /// `topic` is one or more `[A-Za-z0-9_.-]+` segments separated by `/`, at most
    /// [`TOPIC_MAX_LEN`] bytes; the service name is [`service_name`]`(run, topic)`.
    pub fn topic<T: Payload>(&self, topic: &str, options: TopicOptions) -> Result<Topic<T>, OpenError> {
        validate_topic(topic)?;
        let name = service_name(self.run(), topic);
        let service_name = ServiceName::new(&name)
            .map_err(|e| OpenError::ServiceName { name: name.clone(), reason: format!("{e:?}") })?;
        let l = options.limits;

        let pubsub = retry(options.open_timeout, pubsub_transient, || {
            self.node
                .service_builder(&service_name)
                .publish_subscribe::<T>()
                .max_publishers(l.max_publishers)
                .max_subscribers(l.max_subscribers)
                .max_nodes(l.max_nodes)
                .subscriber_max_buffer_size(l.subscriber_buffer)
                .history_size(l.history)
                .subscriber_max_borrowed_samples(l.subscriber_max_borrowed)
                .enable_safe_overflow(true)
                .open_or_create()
        })
        .map_err(|source| OpenError::PubSub { name: name.clone(), source })?;

        let event = retry(options.open_timeout, event_transient, || {
            self.node
                .service_builder(&service_name)
                .event()
                .max_listeners(l.max_listeners)
                .max_notifiers(l.max_notifiers)
                .max_nodes(l.event_max_nodes)
                .notifier_dead_event(EventId::new(EVENT_NOTIFIER_DEAD))
                .open_or_create()
        })
        .map_err(|source| OpenError::Event { name: name.clone(), source })?;

        let (publisher, notifier) = if options.publish {
            let p = pubsub.publisher_builder().create().map_err(OpenError::Publisher)?;
            let n = event
                .notifier_builder()
                .default_event_id(EventId::new(EVENT_SENT))
                .create()
                .map_err(OpenError::Notifier)?;
            (Some(p), Some(n))
        } else {
            (None, None)
        };
        let (subscriber, listener) = if options.subscribe {
            let s = pubsub
                .subscriber_builder()
                .buffer_size(l.subscriber_buffer)
                .create()
                .map_err(OpenError::Subscriber)?;
            let li = event.listener_builder().create().map_err(OpenError::Listener)?;
            (Some(s), Some(li))
        } else {
            (None, None)
        };

        Ok(Topic {
            topic: topic.to_owned(),
            service: name,
            node: Rc::clone(&self.node),
            publisher,
            notifier,
            subscriber,
            listener,
            pubsub,
            event,
            options,
            liveness: self.liveness(),
            next_termination_check: Instant::now(),
        })
    }
}

impl<T: Payload> Topic<T> {
    /// The topic (`state`).
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The iceoryx2 service name (`formation/<run>/state`).
    pub fn service_name(&self) -> &str {
        &self.service
    }

    /// The options the topic was opened with.
    pub fn options(&self) -> &TopicOptions {
        &self.options
    }

    /// Changes the wait strategy for subsequent waits.
    pub fn set_wait(&mut self, wait: WaitStrategy) {
        self.options.wait = wait;
    }

    /// The liveness monitor used while waiting.
    pub fn liveness_mut(&mut self) -> &mut Liveness {
        &mut self.liveness
    }

    /// Numbers of (publishers, subscribers, listeners) currently registered with the services,
    /// including this process's own ports and ports of dead, not yet cleaned-up peers.
    pub fn port_counts(&self) -> (usize, usize, usize) {
        (
            self.pubsub.dynamic_config().number_of_publishers(),
            self.pubsub.dynamic_config().number_of_subscribers(),
            self.event.dynamic_config().number_of_listeners(),
        )
    }

    /// Publishes a copy of `msg` to every subscriber (including this process's own) and, if
    /// enabled, notifies the listeners. Returns the number of subscribers reached.
    pub fn publish(&self, msg: &T) -> Result<usize, PublishError> {
        let publisher =
            self.publisher.as_ref().ok_or_else(|| PublishError::NotAPublisher(self.topic.clone()))?;
        let delivered = publisher.send_copy(*msg).map_err(PublishError::Send)?;
        if self.options.notify {
            if let Some(n) = &self.notifier {
                n.notify().map_err(PublishError::Notify)?;
            }
        }
        Ok(delivered)
    }

    /// Takes the next message, if any, without waiting.
    pub fn try_recv(&self) -> Result<Option<T>, RecvError> {
        self.try_recv_with(|m| *m)
    }

    /// Takes the next message, if any, without waiting, and hands `read` the message where it
    /// lies in shared memory (no copy of the whole payload on the way: a frame channel reads
    /// only the bytes its header says are used).
    pub fn try_recv_with<R>(&self, read: impl FnOnce(&T) -> R) -> Result<Option<R>, RecvError> {
        let sub = self.subscriber.as_ref().ok_or_else(|| RecvError::NotASubscriber(self.topic.clone()))?;
        receive_with(sub, read)
    }

    /// Records every peer awaited in `peers` as seen alive now (after a handshake has shown
    /// that they started), so that a peer which later dies and is cleaned up before this
    /// endpoint ever listed it is still reported as [`RecvError::PeerDead`] (vanished) instead
    /// of looking like one that has not started yet. Fails if one is already dead.
    pub fn prime_liveness(&mut self, peers: &PeerSet) -> Result<(), RecvError> {
        self.liveness.check_names_full(peers.awaited())?;
        Ok(())
    }

    /// Receives messages, handing each to `on_msg`, until `on_msg` returns [`Flow::Done`].
    ///
    /// While no message is available it waits according to the topic's [`WaitStrategy`]; every
    /// `liveness_interval` of waiting (and before giving up) it checks for termination requests
    /// and whether any peer still awaited in `peers` died, returning [`RecvError::PeerDead`].
    /// Termination requests are also checked at most every `liveness_interval` across calls, so
    /// a fast, healthy loop still stops on SIGTERM with [`RecvError::Terminated`]. Fails
    /// with [`RecvError::Timeout`] once `deadline` has passed. `on_msg` may update `peers`
    /// (typically [`PeerSet::mark_done`] for the sender) to narrow the liveness check to peers
    /// that still have to deliver.
    pub fn recv_until<F>(
        &mut self,
        deadline: Instant,
        peers: &mut PeerSet,
        mut on_msg: F,
    ) -> Result<(), RecvError>
    where
        F: FnMut(T, &mut PeerSet) -> Flow,
    {
        if self.subscriber.is_none() {
            return Err(RecvError::NotASubscriber(self.topic.clone()));
        }
        let Self { subscriber, listener, node, options, liveness, next_termination_check, .. } = self;
        let ctx = WaitContext { node, options, liveness, next_termination_check };
        let sub = subscriber.as_ref();
        wait_loop(
            ctx,
            deadline,
            peers,
            |peers| {
                let Some(sub) = sub else { return Ok(Flow::Continue) };
                while let Some(msg) = receive_with(sub, |m| *m)? {
                    if on_msg(msg, peers) == Flow::Done {
                        return Ok(Flow::Done);
                    }
                }
                Ok(Flow::Continue)
            },
            |_| listener.as_ref(),
        )
    }

    /// Waits for the first message satisfying `pred`, dropping the others. `peers` are the
    /// peers whose liveness matters meanwhile.
    pub fn recv_matching<P>(
        &mut self,
        deadline: Instant,
        peers: &PeerSet,
        mut pred: P,
    ) -> Result<T, RecvError>
    where
        P: FnMut(&T) -> bool,
    {
        let mut found = None;
        let mut peers = peers.clone();
        self.recv_until(deadline, &mut peers, |msg, _| {
            if pred(&msg) {
                found = Some(msg);
                Flow::Done
            } else {
                Flow::Continue
            }
        })?;
        // recv_until only returns Ok after the handler stored a message.
        found.ok_or_else(|| RecvError::Timeout { waited: Duration::ZERO, awaited: Vec::new() })
    }

    /// Waits until every peer in `peers` is alive and at least `peers.names().len()`
    /// publishers, subscribers and listeners are registered (use a `PeerSet` that includes this
    /// process). After this, a publish reaches every peer's subscriber.
    ///
    /// Port counts (cheap shared-memory reads) are polled every 2 ms; nodes are listed only once
    /// the counts are reached and every `liveness_interval` to notice peers that died.
    pub fn wait_ready(&mut self, peers: &PeerSet, deadline: Instant) -> Result<(), RecvError> {
        let start = Instant::now();
        let want = peers.names().len();
        let interval = self.options.liveness_interval.max(Duration::from_millis(1));
        let mut next_check = start;
        loop {
            let (p, s, l) = self.port_counts();
            let ports_ok =
                (!self.options.publish || p >= want) && (!self.options.subscribe || (s >= want && l >= want));
            let now = Instant::now();
            if ports_ok || now >= next_check || now >= deadline {
                if termination_requested(&self.node) {
                    return Err(RecvError::Terminated);
                }
                let all_alive = self.liveness.all_alive(peers.names().iter().map(String::as_str))?;
                if all_alive && ports_ok {
                    return Ok(());
                }
                next_check = now + interval;
            }
            if now >= deadline {
                let nodes = self.liveness.nodes()?;
                let awaited = peers
                    .names()
                    .iter()
                    .filter(|n| !nodes.iter().any(|i| i.name.as_deref() == Some(n.as_str())))
                    .cloned()
                    .collect();
                return Err(RecvError::Timeout { waited: now - start, awaited });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// The next sample of `sub`, if any, read where it lies by `read`.
fn receive_with<T: Payload, R>(
    sub: &Subscriber<ipc::Service, T, ()>,
    read: impl FnOnce(&T) -> R,
) -> Result<Option<R>, RecvError> {
    match sub.receive() {
        Ok(Some(sample)) => Ok(Some(read(sample.payload()))),
        Ok(None) => Ok(None),
        Err(e) => Err(RecvError::Receive(e)),
    }
}

impl<T: Payload> Topic<T> {
    /// This topic's subscriber's next message (crate-internal, for [`crate::FanIn`]).
    pub(crate) fn receive_next(&self) -> Result<Option<T>, RecvError> {
        self.try_recv()
    }

    /// This topic's event listener, if it subscribes.
    pub(crate) fn listener(&self) -> Option<&Listener<ipc::Service>> {
        self.listener.as_ref()
    }

    /// Whether the topic has a subscriber.
    pub(crate) fn subscribes(&self) -> bool {
        self.subscriber.is_some()
    }

    /// The node the topic belongs to.
    pub(crate) fn node(&self) -> &Rc<Node<ipc::Service>> {
        &self.node
    }

    /// A copy of the topic's liveness monitor.
    pub(crate) fn liveness(&self) -> &Liveness {
        &self.liveness
    }
}

/// What a receive loop needs besides its messages: the process's node (termination requests),
/// the options (wait strategy, liveness interval), the liveness monitor and the next time
/// termination requests are checked on a busy loop.
pub(crate) struct WaitContext<'a> {
    pub(crate) node: &'a Node<ipc::Service>,
    pub(crate) options: &'a TopicOptions,
    pub(crate) liveness: &'a mut Liveness,
    pub(crate) next_termination_check: &'a mut Instant,
}

/// The receive loop of [`Topic::recv_until`] and [`crate::FanIn::recv_until`]: calls `drain`
/// (which hands every available message to the caller's handler) until it returns
/// [`Flow::Done`]; in between waits by the strategy, blocking on the listener `listener`
/// picks, and checks deadline, termination requests and the awaited peers' liveness.
pub(crate) fn wait_loop<'l, D, L>(
    ctx: WaitContext<'_>,
    deadline: Instant,
    peers: &mut PeerSet,
    mut drain: D,
    mut listener: L,
) -> Result<(), RecvError>
where
    D: FnMut(&mut PeerSet) -> Result<Flow, RecvError>,
    L: FnMut(&PeerSet) -> Option<&'l Listener<ipc::Service>>,
{
    let WaitContext { node, options, liveness, next_termination_check } = ctx;
    let start = Instant::now();
    let interval = options.liveness_interval.max(Duration::from_millis(1));
    if start >= *next_termination_check {
        if termination_requested(node) {
            return Err(RecvError::Terminated);
        }
        *next_termination_check = start + interval;
    }
    let mut next_check = start + interval;
    let mut idler = Idler::new(options.wait);
    loop {
        if drain(peers)? == Flow::Done {
            return Ok(());
        }
        let now = Instant::now();
        let expired = now >= deadline;
        if now >= next_check || expired {
            if termination_requested(node) {
                return Err(RecvError::Terminated);
            }
            liveness.check(peers)?;
            next_check = now + interval;
        }
        if expired {
            return Err(RecvError::Timeout {
                waited: now - start,
                awaited: peers.awaited().map(str::to_owned).collect(),
            });
        }
        match idler.on_empty() {
            Idle::Poll => {}
            Idle::Block(max) => {
                let Some(listener) = listener(peers) else { continue };
                let peer_died = core::cell::Cell::new(false);
                let on_event = |ev: iceoryx2::port::EventActivation| {
                    if ev.id.as_value() == EVENT_NOTIFIER_DEAD {
                        peer_died.set(true);
                    }
                };
                // Consume notifications for messages already taken by polling, then poll
                // once more before really blocking (the sample is always published before
                // the notification, so nothing can be missed).
                let stale = match listener.try_wait(on_event) {
                    Ok(n) => n,
                    Err(ListenerWaitError::InterruptSignal) => 0,
                    Err(e) => return Err(RecvError::Wait(e)),
                };
                if stale == 0 && !peer_died.get() {
                    let limit = max.min(deadline - now).min(next_check.saturating_duration_since(now));
                    match listener.timed_wait(on_event, limit.max(Duration::from_micros(1))) {
                        Ok(n) if n > 0 => idler.on_notified(),
                        Ok(_) => {}
                        // A signal: the next round checks for termination.
                        Err(ListenerWaitError::InterruptSignal) => next_check = Instant::now(),
                        Err(e) => return Err(RecvError::Wait(e)),
                    }
                }
                if peer_died.get() {
                    next_check = Instant::now();
                }
            }
        }
    }
}
