//! One client's thread: the WebSocket handshake, then every `interval` read what the client
//! sent and write what was queued for it, on a non-blocking socket.
//!
//! When the socket takes no more (the client does not read), the thread stops taking from the
//! queue and stops reading the client: the queue fills, and from then on each message published
//! pushes that client's oldest queued one out (counted), the publisher never waiting. A client is disconnected only for what it sent
//! (a frame over [`MAX_CLIENT_MESSAGE`], a protocol violation), when its control messages back
//! up past [`crate::registry::MAX_CONTROL`], or at shutdown.

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::handshake::HandshakeError;
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, WebSocketConfig};
use tungstenite::{Error as WsError, Message, WebSocket};

use crate::protocol::{self, Level, Request as Op, SUBPROTOCOLS};
use crate::registry::{Out, Peer, Shared};

/// Largest message or frame a client may send (subscribe lists are far smaller): 1 MiB.
pub const MAX_CLIENT_MESSAGE: usize = 1 << 20;

/// Most messages read from one client per round, so a flood does not hold up its writes.
const READS_PER_ROUND: usize = 64;

/// How long a closing connection may take to write its last frames.
const CLOSE_GRACE: Duration = Duration::from_millis(200);

/// Why a connection ended.
enum End {
    Shutdown,
    Closed,
    Lagging,
    TooBig(String),
    Violation(String),
    Io(std::io::Error),
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            End::Shutdown => f.write_str("server shutdown"),
            End::Closed => f.write_str("closed by the client"),
            End::Lagging => f.write_str("too slow: control messages backed up"),
            End::TooBig(why) | End::Violation(why) => f.write_str(why),
            End::Io(e) => write!(f, "socket error: {e}"),
        }
    }
}

/// Serves one accepted connection until it ends.
pub(crate) fn serve(stream: TcpStream, addr: SocketAddr, shared: &Arc<Shared>) {
    let Some(ws) = handshake(stream, addr, shared) else { return };
    let o = &shared.opts;
    let peer = shared.register(addr, protocol::server_info(&o.name, o.time, &o.metadata, &shared.session));
    tracing::info!(client = %addr, "live client connected");
    let mut conn = Conn { ws, peer, subs: BTreeMap::new(), pending: false };
    let end = conn.run(shared);
    shared.unregister(&conn.peer, conn.subs.values().copied());
    let (sent, dropped) = (conn.peer.sent.load(Relaxed), conn.peer.dropped.load(Relaxed));
    tracing::info!(client = %addr, sent, dropped, reason = %end, "live client left");
    conn.close(end);
}

/// The handshake on a non-blocking socket, bounded by `handshake_timeout` and shutdown.
fn handshake(stream: TcpStream, addr: SocketAddr, shared: &Shared) -> Option<WebSocket<TcpStream>> {
    if let Err(e) = stream.set_nonblocking(true).and_then(|()| stream.set_nodelay(true)) {
        tracing::debug!(client = %addr, error = %e, "live client socket setup failed");
        return None;
    }
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE));
    let deadline = Instant::now() + shared.opts.handshake_timeout;
    let mut state = tungstenite::accept_hdr_with_config(stream, select_subprotocol, Some(config));
    loop {
        match state {
            Ok(ws) => return Some(ws),
            Err(HandshakeError::Failure(e)) => {
                tracing::debug!(client = %addr, error = %e, "live client handshake failed");
                return None;
            }
            Err(HandshakeError::Interrupted(mid)) => {
                if shared.stop.load(Relaxed) || Instant::now() >= deadline {
                    tracing::debug!(client = %addr, "live client handshake timed out");
                    return None;
                }
                std::thread::sleep(shared.opts.interval.min(Duration::from_millis(10)));
                state = mid.handshake();
            }
        }
    }
}

/// Accepts only clients that offer one of [`SUBPROTOCOLS`], and selects the first of those.
fn select_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered: Vec<&str> = req
        .headers()
        .get_all("sec-websocket-protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .collect();
    match SUBPROTOCOLS.into_iter().find(|p| offered.contains(p)) {
        Some(p) => {
            resp.headers_mut().insert("sec-websocket-protocol", HeaderValue::from_static(p));
            Ok(resp)
        }
        None => {
            let mut err = ErrorResponse::new(Some(format!(
                "this server speaks the {} subprotocol ({} accepted too)\n",
                SUBPROTOCOLS[0], SUBPROTOCOLS[1]
            )));
            *err.status_mut() = StatusCode::BAD_REQUEST;
            Err(err)
        }
    }
}

fn would_block(e: &WsError) -> bool {
    matches!(e, WsError::Io(io) if io.kind() == ErrorKind::WouldBlock)
}

struct Conn {
    ws: WebSocket<TcpStream>,
    peer: Arc<Peer>,
    /// Subscription id → channel.
    subs: BTreeMap<u32, u32>,
    /// The socket took less than was written: wait before writing or reading more.
    pending: bool,
}

impl Conn {
    fn run(&mut self, shared: &Shared) -> End {
        loop {
            if shared.stop.load(Relaxed) {
                return End::Shutdown;
            }
            if self.peer.closing.load(Relaxed) {
                return End::Lagging;
            }
            let round = (|| {
                if !self.pending {
                    self.read_some(shared)?;
                }
                if !self.pending {
                    self.write_queued(shared)?;
                }
                self.flush()
            })();
            if let Err(end) = round {
                return end;
            }
            std::thread::park_timeout(shared.opts.interval);
        }
    }

    /// Reads and answers what the client sent, until nothing is left or the round's share.
    fn read_some(&mut self, shared: &Shared) -> Result<(), End> {
        for _ in 0..READS_PER_ROUND {
            if self.pending {
                return Ok(());
            }
            match self.ws.read() {
                Ok(Message::Text(text)) => self.request(shared, text.as_str())?,
                Ok(Message::Binary(_)) => self.status(
                    Level::Error,
                    "binary messages from clients are not supported (no clientPublish capability)",
                )?,
                Ok(Message::Ping(_) | Message::Pong(_) | Message::Frame(_) | Message::Close(_)) => {}
                Err(e) if would_block(&e) => return Ok(()),
                Err(e) => return Err(end_of(e)),
            }
        }
        Ok(())
    }

    /// Answers one text message.
    fn request(&mut self, shared: &Shared, text: &str) -> Result<(), End> {
        let mut problems = Vec::new();
        match protocol::parse(text) {
            Err(why) => problems.push(why),
            Ok(Op::Subscribe(list)) => {
                for s in list {
                    if let Some(ch) = self.subs.get(&s.id) {
                        problems.push(format!("subscription id {} is in use (channel {ch})", s.id));
                    } else if let Some((id, _)) = self.subs.iter().find(|(_, &ch)| ch == s.channel) {
                        problems.push(format!("channel {} is already subscribed as {id}", s.channel));
                    } else if shared.subscribe(&self.peer, s.channel, s.id) {
                        self.subs.insert(s.id, s.channel);
                    } else {
                        problems.push(format!("unknown channel {}", s.channel));
                    }
                }
            }
            Ok(Op::Unsubscribe(ids)) => {
                let mut unknown = Vec::new();
                for id in ids {
                    match self.subs.remove(&id) {
                        Some(ch) => shared.unsubscribe(&self.peer, ch),
                        None => unknown.push(id),
                    }
                }
                if !unknown.is_empty() {
                    return self.status(Level::Warning, &format!("unknown subscription ids {unknown:?}"));
                }
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            self.status(Level::Error, &problems.join("; "))
        }
    }

    fn status(&mut self, level: Level, message: &str) -> Result<(), End> {
        self.write(Message::text(protocol::status(level, message)))
    }

    /// Writes one message; a socket that takes no more leaves it buffered and sets `pending`.
    fn write(&mut self, msg: Message) -> Result<(), End> {
        match self.ws.write(msg) {
            Ok(()) => Ok(()),
            Err(e) if would_block(&e) => {
                self.pending = true;
                Ok(())
            }
            Err(e) => Err(end_of(e)),
        }
    }

    /// Writes what was queued, until the socket takes no more.
    fn write_queued(&mut self, shared: &Shared) -> Result<(), End> {
        while !self.pending {
            let Some(out) = self.peer.pop() else { return Ok(()) };
            let msg = match out {
                Out::Data { ch, sub, log_time, payload } => {
                    // Queued before an unsubscribe: not this subscription's any more.
                    if self.subs.get(&sub) != Some(&ch) {
                        continue;
                    }
                    Message::binary(protocol::message_data(sub, log_time, &payload))
                }
                Out::Time(ns) => Message::binary(protocol::time(ns)),
                Out::Text(text) => Message::text(text.as_ref()),
            };
            let data = matches!(msg, Message::Binary(_));
            self.write(msg)?;
            if data {
                self.peer.sent.fetch_add(1, Relaxed);
                shared.sent.fetch_add(1, Relaxed);
            }
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), End> {
        match self.ws.flush() {
            Ok(()) => {
                self.pending = false;
                Ok(())
            }
            Err(e) if would_block(&e) => {
                self.pending = true;
                Ok(())
            }
            Err(e) => Err(end_of(e)),
        }
    }

    /// Says why the connection ends, where it still can, and lets the socket go.
    fn close(mut self, end: End) {
        let (code, reason) = match &end {
            End::Closed | End::Io(_) => return,
            End::Shutdown => (CloseCode::Away, "server shutting down".to_string()),
            End::Lagging => (CloseCode::Policy, "client too slow: control messages backed up".into()),
            End::TooBig(why) => (CloseCode::Size, why.clone()),
            End::Violation(why) => (CloseCode::Protocol, why.clone()),
        };
        if matches!(end, End::TooBig(_)) {
            let _ = self.ws.write(Message::text(protocol::status(Level::Error, &reason)));
        }
        let reason: String = reason.chars().take(100).collect();
        let _ = self.ws.close(Some(CloseFrame { code, reason: reason.into() }));
        let deadline = Instant::now() + CLOSE_GRACE;
        while Instant::now() < deadline {
            match self.ws.flush() {
                Err(e) if would_block(&e) => std::thread::sleep(Duration::from_millis(5)),
                _ => break,
            }
        }
    }
}

fn end_of(e: WsError) -> End {
    match e {
        WsError::ConnectionClosed | WsError::AlreadyClosed => End::Closed,
        WsError::Io(io) => End::Io(io),
        WsError::Capacity(c) => End::TooBig(format!("message too large: {c}")),
        other => End::Violation(other.to_string()),
    }
}
