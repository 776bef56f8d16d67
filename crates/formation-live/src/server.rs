//! [`LiveServer`]: the handle the run holds.

use std::net::{SocketAddr, TcpListener};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::options::{ChannelId, ChannelSpec, LiveError, LiveOptions, LiveStats};
use crate::registry::Shared;

/// A running Foxglove WebSocket server. Publishing never blocks; dropping it shuts it down as
/// [`LiveServer::shutdown`] does.
pub struct LiveServer {
    shared: Arc<Shared>,
    addr: SocketAddr,
    acceptor: Option<JoinHandle<Vec<String>>>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer").field("addr", &self.addr).finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Binds `opts.addr` and starts accepting clients on a thread of its own.
    pub fn start(opts: LiveOptions) -> Result<Self, LiveError> {
        if opts.max_clients == 0 {
            return Err(LiveError::Option { field: "max_clients", reason: "must be at least 1" });
        }
        if opts.queue_len == 0 {
            return Err(LiveError::Option { field: "queue_len", reason: "must be at least 1" });
        }
        if opts.interval.is_zero() {
            return Err(LiveError::Option { field: "interval", reason: "must be longer than zero" });
        }
        let listener =
            TcpListener::bind(opts.addr).map_err(|source| LiveError::Bind { addr: opts.addr, source })?;
        let asked = opts.addr;
        let start = move |source| LiveError::Start { addr: asked, source };
        let addr = listener.local_addr().map_err(start)?;
        listener.set_nonblocking(true).map_err(start)?;
        // A new id per start, so a viewer knows a reconnection reaches a new run.
        let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
        let session = format!("{}-{}", now.as_nanos(), std::process::id());
        let shared = Arc::new(Shared::new(opts, session));
        let s = shared.clone();
        let acceptor = std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || crate::accept::run(listener, s))
            .map_err(start)?;
        tracing::info!(%addr, "live server listening (foxglove.websocket.v1)");
        Ok(Self { shared, addr, acceptor: Some(acceptor) })
    }

    /// The address listened on (the port chosen when `addr` had port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Adds a channel and advertises it to every connected client (and to every later one).
    /// Fails if the topic is taken or a text schema is not UTF-8.
    pub fn advertise(&self, spec: ChannelSpec) -> Result<ChannelId, LiveError> {
        // Encoded (and checked) before it is added, so a bad schema never reaches a client.
        let mut json = crate::protocol::channel_json(0, &spec)?;
        let id = self.shared.add_channel(&spec, |id| {
            json["id"] = id.into();
            json
        });
        match id {
            Some(id) => Ok(ChannelId(id)),
            None => Err(LiveError::DuplicateTopic(spec.topic)),
        }
    }

    /// Queues one message of channel `id` with log time `log_time_ns` (nanoseconds, the clock of
    /// `broadcast_time`) for every client subscribed to it, and returns how many are. A client
    /// whose queue is full loses its oldest queued message instead (counted in
    /// [`LiveStats::dropped`]). Never blocks on a client; without subscribers it costs an atomic
    /// load.
    pub fn publish(&self, id: ChannelId, log_time_ns: u64, payload: &[u8]) -> usize {
        self.shared.publish(id.0, log_time_ns, payload)
    }

    /// Queues a time message (nanoseconds) for every client, so a viewer follows the run's
    /// clock. Nothing when the `time` option is off.
    pub fn broadcast_time(&self, ns: u64) {
        if self.shared.opts.time {
            self.shared.broadcast_time(ns);
        }
    }

    /// The counters now.
    pub fn stats(&self) -> LiveStats {
        let s = &self.shared;
        let per_client = s.peer_stats();
        LiveStats {
            clients: per_client.len(),
            accepted: s.accepted.load(Relaxed),
            refused: s.refused.load(Relaxed),
            published: s.published.load(Relaxed),
            sent: s.sent.load(Relaxed),
            dropped: s.dropped.load(Relaxed),
            per_client,
        }
    }

    /// Closes every connection (close code 1001), joins every thread and releases the port.
    /// Fails only if one of the server's threads panicked.
    pub fn shutdown(mut self) -> Result<(), LiveError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<(), LiveError> {
        let Some(acceptor) = self.acceptor.take() else { return Ok(()) };
        self.shared.stop.store(true, Relaxed);
        let panics = acceptor.join().map_err(|p| LiveError::Panicked(crate::accept::panic_message(&*p)))?;
        tracing::info!(addr = %self.addr, "live server stopped");
        match panics.into_iter().next() {
            Some(p) => Err(LiveError::Panicked(p)),
            None => Ok(()),
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            tracing::warn!(error = %e, "live server shutdown");
        }
    }
}
