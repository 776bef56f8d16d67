//! What the tests share: a plain tungstenite client, bounded reads, and `foxglove.PosesInFrame`
//! messages written with a protobuf writer of the test's own.
#![allow(dead_code)]

use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use formation_live::{ChannelSpec, LiveServer};
use serde_json::Value;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// Foxglove's published `FileDescriptorSet` of `foxglove.PosesInFrame`, as the MCAP recording
/// carries it (vendored with its licence in crates/formation/src/replay/foxglove/).
pub const POSES_IN_FRAME: &[u8] = include_bytes!("../../../formation/src/replay/foxglove/PosesInFrame.bin");

/// The longest any single wait in these tests lasts before it fails.
pub const PATIENCE: Duration = Duration::from_secs(20);

pub type Client = WebSocket<TcpStream>;

pub fn poses_channel() -> ChannelSpec {
    ChannelSpec::protobuf("/robots", "foxglove.PosesInFrame", POSES_IN_FRAME)
}

/// Connects with subprotocol `foxglove.websocket.v1`; reads time out after [`PATIENCE`].
pub fn connect(addr: SocketAddr) -> Client {
    try_connect(addr).unwrap_or_else(|e| panic!("connecting to {addr}: {e}"))
}

pub fn try_connect(addr: SocketAddr) -> Result<Client, tungstenite::Error> {
    let (ws, selected) = connect_offering(addr, "foxglove.websocket.v1")?;
    assert_eq!(selected, "foxglove.websocket.v1", "subprotocol selected");
    Ok(ws)
}

/// Connects offering the subprotocols `offer` (a header value); returns the one selected.
pub fn connect_offering(addr: SocketAddr, offer: &str) -> Result<(Client, String), tungstenite::Error> {
    let mut req = format!("ws://{addr}/").into_client_request()?;
    req.headers_mut().insert("sec-websocket-protocol", offer.parse().unwrap());
    let stream = TcpStream::connect(addr)?;
    stream.set_read_timeout(Some(PATIENCE))?;
    let (ws, resp) = tungstenite::client(req, stream).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => e,
        tungstenite::HandshakeError::Interrupted(_) => panic!("blocking handshake interrupted"),
    })?;
    let selected = resp.headers().get("sec-websocket-protocol").map(|v| v.to_str().unwrap().to_string());
    Ok((ws, selected.unwrap_or_default()))
}

/// The next message that is not a ping or pong; panics after [`PATIENCE`].
pub fn next(ws: &mut Client) -> Message {
    loop {
        match ws.read() {
            Ok(Message::Ping(_) | Message::Pong(_)) => {}
            Ok(m) => return m,
            Err(e) => panic!("no message: {e}"),
        }
    }
}

/// The next text message, as JSON.
pub fn next_json(ws: &mut Client) -> Value {
    match next(ws) {
        Message::Text(t) => serde_json::from_str(t.as_str()).expect("the server sends JSON"),
        other => panic!("expected a JSON message, got {other:?}"),
    }
}

/// The next status message (skipping binary frames).
pub fn next_status(ws: &mut Client) -> Value {
    loop {
        if let Message::Text(t) = next(ws) {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["op"] == "status" {
                return v;
            }
        }
    }
}

/// Reads `serverInfo` and the first `advertise`; returns the advertised channels.
pub fn hello(ws: &mut Client) -> Vec<Value> {
    let info = next_json(ws);
    assert_eq!(info["op"], "serverInfo");
    let adv = next_json(ws);
    assert_eq!(adv["op"], "advertise");
    adv["channels"].as_array().unwrap().clone()
}

pub fn send(ws: &mut Client, v: Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}

pub fn subscribe(ws: &mut Client, sub: u32, channel: u32) {
    send(ws, serde_json::json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel}]}));
}

/// A message data frame: (subscription, log time, payload).
pub fn data(m: &Message) -> Option<(u32, u64, Vec<u8>)> {
    let Message::Binary(b) = m else { return None };
    if b.len() < 13 || b[0] != 1 {
        return None;
    }
    let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
    let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
    Some((sub, t, b[13..].to_vec()))
}

/// The next message data frame, skipping time frames and JSON.
pub fn next_data(ws: &mut Client) -> (u32, u64, Vec<u8>) {
    loop {
        if let Some(d) = data(&next(ws)) {
            return d;
        }
    }
}

/// Waits until `cond` holds on the server's stats; panics after [`PATIENCE`].
pub fn until(server: &LiveServer, what: &str, cond: impl Fn(&formation_live::LiveStats) -> bool) {
    let start = Instant::now();
    loop {
        let s = server.stats();
        if cond(&s) {
            return;
        }
        assert!(start.elapsed() < PATIENCE, "waited {PATIENCE:?} for {what}: {s:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Protobuf fields, as much as `PosesInFrame` needs.
#[derive(Default)]
pub struct Pb(pub Vec<u8>);

impl Pb {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push(v as u8 | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }
    pub fn uint(&mut self, field: u32, v: u64) -> &mut Self {
        self.varint(u64::from(field) << 3);
        self.varint(v);
        self
    }
    pub fn double(&mut self, field: u32, v: f64) -> &mut Self {
        self.varint(u64::from(field) << 3 | 1);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn bytes(&mut self, field: u32, v: &[u8]) -> &mut Self {
        self.varint(u64::from(field) << 3 | 2);
        self.varint(v.len() as u64);
        self.0.extend_from_slice(v);
        self
    }
}

/// Log time of message `i` in ns: `T0 + DT * i`.
pub const T0: u64 = 17;
/// See [`T0`]: 1 ms apart.
pub const DT: u64 = 1_000_000;
/// Pose `k` of message `i`: x = X.0 i + X.1 k, y = Y.0 i + Y.1 k, z = 0, yaw = YAW.0 i + YAW.1 k.
pub const X: (f64, f64) = (0.5, 1.0);
/// See [`X`].
pub const Y: (f64, f64) = (0.001, -0.25);
/// See [`X`].
pub const YAW: (f64, f64) = (0.01, 0.5);

pub fn log_time(i: u64) -> u64 {
    T0 + DT * i
}

/// Position and yaw of pose `k` of message `i` (the formula of [`X`]).
pub fn pose(i: u64, k: u64) -> ([f64; 3], f64) {
    let (i, k) = (i as f64, k as f64);
    ([X.0 * i + X.1 * k, Y.0 * i + Y.1 * k, 0.0], YAW.0 * i + YAW.1 * k)
}

/// `foxglove.PosesInFrame` of message `i` with `robots` poses in frame `world`, stamped with
/// [`log_time`].
pub fn poses_in_frame(i: u64, robots: u64) -> Vec<u8> {
    let t = log_time(i);
    let mut stamp = Pb::default();
    stamp.uint(1, t / 1_000_000_000).uint(2, t % 1_000_000_000);
    let mut m = Pb::default();
    m.bytes(1, &stamp.0).bytes(2, b"world");
    for k in 0..robots {
        let ([x, y, z], yaw) = pose(i, k);
        let mut p = Pb::default();
        p.double(1, x).double(2, y).double(3, z);
        let mut q = Pb::default();
        q.double(1, 0.0).double(2, 0.0).double(3, (0.5 * yaw).sin()).double(4, (0.5 * yaw).cos());
        let mut pose = Pb::default();
        pose.bytes(1, &p.0).bytes(2, &q.0);
        m.bytes(3, &pose.0);
    }
    m.0
}
