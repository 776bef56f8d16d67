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
//! closes that connection (code 1009 or 1002); the server goes on. Clients that offer neither
//! `foxglove.websocket.v1` nor `foxglove.sdk.v1` are answered `400`; past
//! [`LiveOptions::max_clients`], `503`.
//!
//! # Threads, and why the run never waits
//!
//! One acceptor thread and one thread per client (at most `max_clients`). [`LiveServer::publish`]
//! pushes the payload (one shared copy) onto each subscriber's bounded queue
//! ([`LiveOptions::queue_len`]) and returns: no socket, no wake-up; a channel nobody subscribed
//! costs one atomic load. Each client's thread writes its queue every
//! [`LiveOptions::interval`] on a non-blocking socket. A client that stops reading fills its
//! socket, then its thread stops taking from its queue and stops reading it, the queue fills,
//! and from then on every message published pushes that client's **oldest queued message out,
//! counted** ([`ClientStats::dropped`], [`LiveStats::dropped`]): the client stays connected,
//! and once it reads again it gets the newest `queue_len` messages, then what follows. It is
//! disconnected only if its control messages (`advertise`) back up past 1024. Memory is
//! bounded by `max_clients` × (`queue_len` messages + the socket's buffers + tungstenite's
//! 128 KiB write buffer + 1 MiB of input).
//!
//! # Why this implementation (measured)
//!
//! Two candidates, each a minimal program (one server, one protobuf channel, 1000 messages, a
//! time message, shutdown) in a scratch crate of its own: the `foxglove` SDK 0.30.3 with only
//! its `websocket` feature, and this crate over `tungstenite` 0.30 (handshake only). Measured
//! on the project's machine, 2 cores shared with other builds (load average 5–10, so the wall
//! times are loose; the CPU time less so):
//!
//! | | `foxglove` 0.30.3 | this crate |
//! |---|---|---|
//! | clean release build, wall (`cargo build --release --timings`, two builds) | 246 s, 411 s | 79 s, 82 s |
//! | its CPU time, second build (`/usr/bin/time`, user + sys) | 209 s | 54 s |
//! | compilation units | 150 | 62 |
//! | units of the crates new to the workspace, their summed time (two builds) | 31: 124 s, 175 s | 12: 40 s, 44 s |
//! | crates new in Cargo.lock | 23 | 9: tungstenite, http, httparse, sha1 and 5 `digest` crates |
//! | stripped binary, over a std-only one (0.37 MB) | +1.40 MB | +0.58 MB |
//! | stripped, over one already running tokio with zenoh's features (0.64 MB) | +1.19 MB | +0.57 MB |
//!
//! The cost of `publish`, ns per 700-byte message in the publisher's thread, from
//! `examples/publish_cost.rs` (and a copy of it against the SDK, not kept; three runs of
//! each, alternated; the range of the three). *Paced*: 60 messages every millisecond (60 000 a
//! second, four times what a 10-agent run makes on three channels at a row every 160–240 µs,
//! docs/runtime-scaling.md, strip10), median and 99th percentile over 3000 batches. *Burst*:
//! 200 000 back to back.
//!
//! | subscribed clients | `foxglove` paced median / p99 | this crate paced median / p99 | `foxglove` burst | this crate burst |
//! |---|---|---|---|---|
//! | 0 | 22–26 / 41–53 | 15–19 / 29–43 | 15–36 | 31–54 |
//! | 1 reading | 269–678 / 1536–3073 | 173–182 / 613–636 | 519–1481 | 187–339 |
//! | 3 reading | 1001–1312 / 8803–48 405 | 239–318 / 795–1172 | 3119–6718 | 426–542 |
//! | 1 stalled | 264–387 / 617–1171 | 184–208 / 606–631 | 314–951 | 183–274 |
//! | 3 reading + 1 stalled | 1509–2115 / 42 985–66 332 | 307–354 / 888–1174 | 2561–6319 | 797–1144 |
//!
//! Paced, the reading clients of this crate lost no message (the stalled one all but a socket
//! and a queue's worth); in a burst the publisher outruns every client's 10 ms round and the
//! queues drop. At 3 messages a row, 3 viewers cost the publisher about 1 µs of a 10-agent
//! row's 160–240 µs, under 1 %; the SDK's 1–2 µs a message with tails of 10–60 µs (a task
//! woken per message per client, on the run's two cores) would be 2–3 % with spikes. The
//! server's own threads took 23–25 ms of CPU a second with 1 reading client and 50–52 ms with
//! 3 (3 ms with none) at the paced 60 000 messages a second, so about a quarter of that at a
//! 10-agent run's rate: a few per cent of one of the two cores the team runs on. Dropping the oldest queued message rather than the newest
//! costs the stalled case about 100 ns (73–108 before), for a viewer that resumes on fresh
//! data. Waking a client's thread when its queue is half full was tried and left out: with 3
//! clients it raised the 99th percentile from about 1 µs to 6–38 µs, for no fewer drops.
//!
//! Beyond the numbers: the SDK's 0.30 server accepts only the subprotocols `foxglove.sdk.v1`
//! and `foxglove.sdk.v1.1`, and answers a client offering `foxglove.websocket.v1` (Lichtblick
//! before its late-2025 releases, every `ws-protocol` client) with 400; it logs through a
//! process-wide default context, and starts a process-wide tokio runtime of its own when the
//! caller is not inside one. This crate serves `foxglove.websocket.v1` and `foxglove.sdk.v1`
//! (one protocol under two names, [`protocol::SUBPROTOCOLS`]) and keeps everything in the
//! server value; the run shares no runtime with it. The protocol's standalone specification
//! was withdrawn from `foxglove/ws-protocol` in 2025 in favour of the SDK, so a later change
//! of the protocol has to be followed by hand; what this crate speaks is that last published
//! `docs/spec.md` of v1.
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
