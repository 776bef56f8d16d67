//! A Foxglove WebSocket server (subprotocol `foxglove.websocket.v1`) that a running team
//! publishes into, so that Foxglove or Lichtblick shows the run live with the channels and
//! schemas of the MCAP recording.
//!
//! ```no_run
//! use formation_live::{ChannelSpec, LiveOptions, LiveServer};
//! # fn main() -> Result<(), formation_live::LiveError> {
//! # let descriptor_set: &[u8] = &[];
//! let server = LiveServer::start(LiveOptions::default())?; // ws://127.0.0.1:8765
//! let robots = server.advertise(ChannelSpec::protobuf("/robots", "foxglove.PosesInFrame", descriptor_set))?;
//! # let (t_ns, encoded) = (0, Vec::new());
//! server.publish(robots, t_ns, &encoded); // never blocks
//! server.broadcast_time(t_ns);
//! server.shutdown()?;
//! # Ok(()) }
//! ```
//!
//! # What it speaks
//!
//! On connect, `serverInfo` (capabilities `["time"]` unless [`LiveOptions::time`] is off, no
//! supported encodings: clients publish nothing) and one `advertise` of every channel (schema
//! as base64 of the `FileDescriptorSet` for protobuf); channels advertised later reach every
//! connected client. `subscribe` and `unsubscribe` are served; message data (opcode 0x01) and
//! time (0x02) go out as binary frames. Whatever else a client sends gets a `status` error
//! (level 2): text that is not JSON, an op the server does not serve, binary messages, a
//! subscription to an unknown channel, a reused subscription id, a second subscription to a
//! channel. A message over 1 MiB ([`MAX_CLIENT_MESSAGE`]) or a WebSocket protocol violation
//! closes that connection (code 1009 or 1002); the server goes on. Clients that do not offer
//! the subprotocol are answered `400`; past [`LiveOptions::max_clients`], `503`.
//!
//! # Threads, and why the run never waits
//!
//! One acceptor thread and one thread per client (at most `max_clients`). [`LiveServer::publish`]
//! pushes the payload (one shared copy) onto each subscriber's bounded queue
//! ([`LiveOptions::queue_len`]) and returns: no socket, no wake-up; a channel nobody subscribed
//! costs one atomic load. Each client's thread writes its queue every
//! [`LiveOptions::interval`] on a non-blocking socket. A client that stops reading fills its
//! socket, then its thread stops taking from its queue and stops reading it, the queue fills,
//! and from then on messages for that client are **dropped and counted**
//! ([`ClientStats::dropped`], [`LiveStats::dropped`]); the client stays connected and gets what
//! is published once it reads again. It is disconnected only if its control messages
//! (`advertise`) back up past 1024. Memory is bounded by `max_clients` × (`queue_len`
//! messages + the socket's buffers + tungstenite's 128 KiB write buffer + 1 MiB of input).
//!
//! # Why this implementation (measured)
//!
//! The `foxglove` SDK's server against this one over `tungstenite`: see the figures below
//! once measured.
//!
//! No global state: every server is its own listener, threads and counters.

mod accept;
mod client;
mod options;
pub mod protocol;
mod registry;
mod server;

pub use client::MAX_CLIENT_MESSAGE;
pub use options::{ChannelId, ChannelSpec, ClientStats, LiveError, LiveOptions, LiveStats, DEFAULT_ADDR};
pub use server::LiveServer;
