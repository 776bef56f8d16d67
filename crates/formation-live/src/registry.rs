//! The state the publisher and the client threads share: channels, their subscribers, every
//! client's queue, and the counters.
//!
//! The publisher's path (`publish`) takes no lock when a channel has no subscriber, and
//! otherwise one uncontended mutex per channel and one per subscribed client, to push onto a
//! bounded queue: it never waits on a socket and never wakes a thread (each client's thread
//! takes its queue every `interval`). Waking a client's thread when its queue was half full was
//! tried: with 3 clients on two busy cores it raised the 99th percentile of `publish` from about
//! 1 µs to 6–38 µs (the woken threads take the publisher's core), for no fewer drops.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::sync::{Arc, Mutex, MutexGuard, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::thread::Thread;

use serde_json::Value;

use crate::options::{ChannelSpec, ClientStats, LiveOptions};

/// Most control messages (`advertise`, `status`) queued for one client: past that the client is
/// so far behind that it is disconnected (it would miss channels).
pub(crate) const MAX_CONTROL: usize = 1024;

/// Locks a mutex, taking the data of a poisoned one (a panicked client thread leaves nothing
/// half-written here: every critical section is a push, a pop or a retain).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn read<T>(m: &RwLock<T>) -> RwLockReadGuard<'_, T> {
    m.read().unwrap_or_else(|e| e.into_inner())
}

fn write<T>(m: &RwLock<T>) -> RwLockWriteGuard<'_, T> {
    m.write().unwrap_or_else(|e| e.into_inner())
}

/// What a client's thread writes.
pub(crate) enum Out {
    /// Message data of channel `ch` for subscription `sub`.
    Data { ch: u32, sub: u32, log_time: u64, payload: Arc<[u8]> },
    /// A time frame.
    Time(u64),
    /// A JSON message.
    Text(Arc<str>),
}

#[derive(Default)]
struct Queue {
    items: VecDeque<Out>,
    data: usize,
    control: usize,
}

/// One connected client, as the publisher sees it.
pub(crate) struct Peer {
    pub addr: SocketAddr,
    queue: Mutex<Queue>,
    queue_len: usize,
    /// Set when the client must go (its control queue overflowed).
    pub closing: AtomicBool,
    pub sent: AtomicU64,
    pub dropped: AtomicU64,
    pub subscriptions: AtomicUsize,
    thread: Thread,
}

impl Peer {
    /// Queues a data message. With the queue full, the oldest data message queued gives way
    /// (counted as dropped), so that a client that reads again gets the newest ones.
    fn push_data(&self, out: Out, shared: &Shared) {
        let mut q = lock(&self.queue);
        // Control messages stay; the oldest data message is at the front but for them.
        let old = if q.data >= self.queue_len {
            q.items.iter().position(|o| !matches!(o, Out::Text(_))).and_then(|i| q.items.remove(i))
        } else {
            None
        };
        if old.is_none() {
            q.data += 1;
        }
        q.items.push_back(out);
        drop(q);
        if let Some(old) = old {
            // Its payload is freed here, out of the lock.
            drop(old);
            self.dropped.fetch_add(1, Relaxed);
            shared.dropped.fetch_add(1, Relaxed);
        }
    }

    /// Queues a JSON message and wakes the client's thread; marks the client closing if too
    /// many are queued already.
    pub fn push_text(&self, text: Arc<str>) {
        let mut q = lock(&self.queue);
        if q.control >= MAX_CONTROL {
            self.closing.store(true, Relaxed);
        } else {
            q.control += 1;
            q.items.push_back(Out::Text(text));
        }
        drop(q);
        self.thread.unpark();
    }

    /// The oldest queued message.
    pub fn pop(&self) -> Option<Out> {
        let mut q = lock(&self.queue);
        let out = q.items.pop_front()?;
        match out {
            Out::Text(_) => q.control -= 1,
            _ => q.data -= 1,
        }
        Some(out)
    }

    /// Wakes the client's thread (shutdown).
    pub fn wake(&self) {
        self.thread.unpark();
    }

    fn stats(&self) -> ClientStats {
        ClientStats {
            addr: self.addr,
            subscriptions: self.subscriptions.load(Relaxed),
            queued: lock(&self.queue).data,
            sent: self.sent.load(Relaxed),
            dropped: self.dropped.load(Relaxed),
        }
    }
}

/// One subscription of one client to one channel.
struct Sub {
    peer: Arc<Peer>,
    id: u32,
}

/// An advertised channel.
pub(crate) struct Channel {
    pub json: Value,
    pub topic: String,
    subs: Mutex<Vec<Sub>>,
    count: AtomicUsize,
}

/// Everything the server's threads share.
pub(crate) struct Shared {
    pub opts: LiveOptions,
    pub session: String,
    pub stop: AtomicBool,
    /// Connections being served now, handshaking ones included.
    pub active: AtomicUsize,
    channels: RwLock<Vec<Arc<Channel>>>,
    peers: Mutex<Vec<Arc<Peer>>>,
    pub accepted: AtomicU64,
    pub refused: AtomicU64,
    pub published: AtomicU64,
    pub sent: AtomicU64,
    pub dropped: AtomicU64,
}

impl Shared {
    pub fn new(opts: LiveOptions, session: String) -> Self {
        Self {
            opts,
            session,
            stop: AtomicBool::new(false),
            active: AtomicUsize::new(0),
            channels: RwLock::new(Vec::new()),
            peers: Mutex::new(Vec::new()),
            accepted: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            published: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    /// Adds a channel (its id the next index) and advertises it to every connected client;
    /// `None` if the topic is taken.
    pub fn add_channel(&self, spec: &ChannelSpec, json: impl FnOnce(u32) -> Value) -> Option<u32> {
        let mut channels = write(&self.channels);
        if channels.iter().any(|c| c.topic == spec.topic) {
            return None;
        }
        let id = channels.len() as u32;
        let value = json(id);
        let text: Arc<str> = crate::protocol::advertise(std::slice::from_ref(&value)).into();
        channels.push(Arc::new(Channel {
            json: value,
            topic: spec.topic.clone(),
            subs: Mutex::new(Vec::new()),
            count: AtomicUsize::new(0),
        }));
        // Under the channels' write lock: a client registering now either is in this list or
        // sees the channel in its first advertise, never both, never neither.
        for peer in lock(&self.peers).iter() {
            peer.push_text(text.clone());
        }
        Some(id)
    }

    /// Registers a client that completed its handshake and queues its `serverInfo` and the
    /// `advertise` of every channel.
    pub fn register(&self, addr: SocketAddr, server_info: String) -> Arc<Peer> {
        let channels = read(&self.channels);
        let peer = Arc::new(Peer {
            addr,
            queue: Mutex::new(Queue::default()),
            queue_len: self.opts.queue_len,
            closing: AtomicBool::new(false),
            sent: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            subscriptions: AtomicUsize::new(0),
            thread: std::thread::current(),
        });
        peer.push_text(server_info.into());
        // "At least one Advertise message is always sent to new clients upon connection",
        // with no channels too.
        let all: Vec<Value> = channels.iter().map(|c| c.json.clone()).collect();
        peer.push_text(crate::protocol::advertise(&all).into());
        lock(&self.peers).push(peer.clone());
        peer
    }

    /// Removes a client and every subscription it holds.
    pub fn unregister(&self, peer: &Arc<Peer>, channels: impl IntoIterator<Item = u32>) {
        for ch in channels {
            self.unsubscribe(peer, ch);
        }
        lock(&self.peers).retain(|p| !Arc::ptr_eq(p, peer));
    }

    /// Subscribes `peer` to channel `ch` as `id`; false if there is no such channel.
    pub fn subscribe(&self, peer: &Arc<Peer>, ch: u32, id: u32) -> bool {
        let Some(channel) = read(&self.channels).get(ch as usize).cloned() else {
            return false;
        };
        let mut subs = lock(&channel.subs);
        subs.push(Sub { peer: peer.clone(), id });
        channel.count.store(subs.len(), Relaxed);
        peer.subscriptions.fetch_add(1, Relaxed);
        true
    }

    /// Ends `peer`'s subscription to channel `ch`.
    pub fn unsubscribe(&self, peer: &Arc<Peer>, ch: u32) {
        let Some(channel) = read(&self.channels).get(ch as usize).cloned() else {
            return;
        };
        let mut subs = lock(&channel.subs);
        let before = subs.len();
        subs.retain(|s| !Arc::ptr_eq(&s.peer, peer));
        channel.count.store(subs.len(), Relaxed);
        peer.subscriptions.fetch_sub(before - subs.len(), Relaxed);
    }

    /// Queues one message for every subscriber of channel `ch`; how many there are.
    pub fn publish(&self, ch: u32, log_time: u64, payload: &[u8]) -> usize {
        self.published.fetch_add(1, Relaxed);
        let channels = read(&self.channels);
        let Some(channel) = channels.get(ch as usize) else {
            return 0;
        };
        if channel.count.load(Relaxed) == 0 {
            return 0;
        }
        let subs = lock(&channel.subs);
        let payload: Arc<[u8]> = payload.into();
        for s in subs.iter() {
            s.peer.push_data(Out::Data { ch, sub: s.id, log_time, payload: payload.clone() }, self);
        }
        subs.len()
    }

    /// Queues a time frame for every client.
    pub fn broadcast_time(&self, ns: u64) {
        for peer in lock(&self.peers).iter() {
            peer.push_data(Out::Time(ns), self);
        }
    }

    /// Wakes every client's thread.
    pub fn wake_all(&self) {
        for peer in lock(&self.peers).iter() {
            peer.wake();
        }
    }

    /// Every connected client's counters.
    pub fn peer_stats(&self) -> Vec<ClientStats> {
        lock(&self.peers).iter().map(|p| p.stats()).collect()
    }
}
