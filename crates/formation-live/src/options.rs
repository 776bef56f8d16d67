//! What a server is started with, what a channel is, what it reports, and how it fails.

use std::collections::BTreeMap;
use std::net::{Ipv4Addr, SocketAddr};
use std::time::Duration;

/// The address Foxglove's "Foxglove WebSocket" connection opens by default: `127.0.0.1:8765`.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(std::net::IpAddr::V4(Ipv4Addr::LOCALHOST), 8765);

/// How a [`crate::LiveServer`] is started. `Default` gives every default named below.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Where to listen. Default [`DEFAULT_ADDR`]; port 0 picks a free port
    /// ([`crate::LiveServer::local_addr`] tells which).
    pub addr: SocketAddr,
    /// Most connections at once, handshaking ones included; one more is answered
    /// `503 Service Unavailable` and closed. Default 32.
    pub max_clients: usize,
    /// Most data messages (message data and time) queued for one client; a message published
    /// while its queue is full takes the place of the oldest one, which is dropped for that
    /// client and counted. Default 1024.
    pub queue_len: usize,
    /// The server's name in `serverInfo`. Default `"formation"`.
    pub name: String,
    /// `serverInfo`'s `metadata`. Default empty.
    pub metadata: BTreeMap<String, String>,
    /// Declare the `time` capability, so a viewer follows [`crate::LiveServer::broadcast_time`]
    /// (without it, `broadcast_time` sends nothing). Default true.
    pub time: bool,
    /// How often each client's thread writes what was queued for it and reads what the client
    /// sent: the most a message waits before it is written, and the publisher never wakes a
    /// thread itself. Default 10 ms.
    pub interval: Duration,
    /// Most time a connection may take to complete its WebSocket handshake. Default 5 s.
    pub handshake_timeout: Duration,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            addr: DEFAULT_ADDR,
            max_clients: 32,
            queue_len: 1024,
            name: "formation".into(),
            metadata: BTreeMap::new(),
            time: true,
            interval: Duration::from_millis(10),
            handshake_timeout: Duration::from_secs(5),
        }
    }
}

/// A channel to advertise: one topic, its message encoding and schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Topic, e.g. `/robots`.
    pub topic: String,
    /// Message encoding, e.g. `protobuf`, `json`.
    pub encoding: String,
    /// Schema name, e.g. `foxglove.PosesInFrame`.
    pub schema_name: String,
    /// The schema: for `protobuf` a binary `FileDescriptorSet`, for `flatbuffer` a binary
    /// schema (both sent as base64), for every other encoding UTF-8 text.
    pub schema: Vec<u8>,
    /// Schema encoding, e.g. `protobuf`, `jsonschema`.
    pub schema_encoding: String,
}

impl ChannelSpec {
    /// A protobuf channel whose schema is the `FileDescriptorSet` `descriptor_set` (as MCAP
    /// recordings carry it).
    pub fn protobuf(topic: &str, schema_name: &str, descriptor_set: &[u8]) -> Self {
        Self {
            topic: topic.into(),
            encoding: "protobuf".into(),
            schema_name: schema_name.into(),
            schema: descriptor_set.to_vec(),
            schema_encoding: "protobuf".into(),
        }
    }
}

/// A channel of one server, as [`crate::LiveServer::advertise`] returned it; its number is the
/// `id` advertised to clients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(pub(crate) u32);

impl ChannelId {
    /// The channel's id on the wire.
    pub fn get(self) -> u32 {
        self.0
    }
}

/// Counters of a server since it started.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Clients connected now (handshake done).
    pub clients: usize,
    /// Connections accepted since the start (handshakes that failed included).
    pub accepted: u64,
    /// Connections refused since the start because `max_clients` were connected.
    pub refused: u64,
    /// Calls to `publish`.
    pub published: u64,
    /// Data messages written to clients, summed over clients.
    pub sent: u64,
    /// Data messages dropped (pushed out of a full queue by a newer one), summed over clients.
    pub dropped: u64,
    /// The clients connected now, in the order they connected.
    pub per_client: Vec<ClientStats>,
}

/// Counters of one connected client.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClientStats {
    /// The client's address.
    pub addr: SocketAddr,
    /// Its subscriptions now.
    pub subscriptions: usize,
    /// Data messages queued for it and not yet written.
    pub queued: usize,
    /// Data messages written to it.
    pub sent: u64,
    /// Data messages dropped for it (pushed out of its full queue by newer ones).
    pub dropped: u64,
}

/// How starting or using a server fails.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address could not be bound (in use, not local, no permission).
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The listening socket could not be set up or its thread not started.
    #[error("cannot start the live server on {addr}: {source}")]
    Start {
        /// The address bound.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// An option is out of range.
    #[error("invalid live server option `{field}`: {reason}")]
    Option {
        /// The field of [`LiveOptions`].
        field: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// A channel with this topic is already advertised.
    #[error("topic {0:?} is already advertised")]
    DuplicateTopic(String),
    /// A schema in a text encoding that is not UTF-8.
    #[error("the schema of {topic:?} ({encoding}) is not UTF-8 text")]
    SchemaNotText {
        /// The channel's topic.
        topic: String,
        /// Its schema encoding.
        encoding: String,
    },
    /// A server thread panicked (found when joining it at shutdown).
    #[error("a live server thread panicked: {0}")]
    Panicked(String),
}
