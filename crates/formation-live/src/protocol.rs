//! The messages of `foxglove.websocket.v1` this server speaks, encoded and decoded in one place.
//!
//! Sent: `serverInfo`, `advertise`, `status` (JSON text), message data (binary, opcode 0x01:
//! subscription id u32 LE, log time u64 LE nanoseconds, payload) and time (opcode 0x02, u64 LE
//! nanoseconds). Received: `subscribe` and `unsubscribe`; every other op is answered with an
//! error status, since the server declares no capability that would allow it.

use std::collections::BTreeMap;

use base64::Engine as _;
use serde::Deserialize;
use serde_json::{json, Value};

use crate::options::{ChannelSpec, LiveError};

/// The WebSocket subprotocol, selected in the handshake.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The subprotocols accepted, in order of preference: `foxglove.websocket.v1`, and
/// `foxglove.sdk.v1`, the same protocol under the name the `foxglove` SDK's servers (and so
/// foxglove_bridge 3) answer to and only accept; viewers offer one or both.
pub const SUBPROTOCOLS: [&str; 2] = [SUBPROTOCOL, "foxglove.sdk.v1"];

/// Opcode of a binary message data frame.
pub const OP_MESSAGE_DATA: u8 = 0x01;
/// Opcode of a binary time frame.
pub const OP_TIME: u8 = 0x02;

/// `status` levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    Warning = 1,
    Error = 2,
}

/// `serverInfo`.
pub(crate) fn server_info(
    name: &str,
    time: bool,
    metadata: &BTreeMap<String, String>,
    session: &str,
) -> String {
    let capabilities: &[&str] = if time { &["time"] } else { &[] };
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": capabilities,
        "supportedEncodings": [],
        "metadata": metadata,
        "sessionId": session,
    })
    .to_string()
}

/// One channel of an `advertise`: binary schemas (`protobuf`, `flatbuffer`) as base64, others
/// as their text.
pub(crate) fn channel_json(id: u32, spec: &ChannelSpec) -> Result<Value, LiveError> {
    let schema = match spec.schema_encoding.as_str() {
        "protobuf" | "flatbuffer" => base64::engine::general_purpose::STANDARD.encode(&spec.schema),
        _ => String::from_utf8(spec.schema.clone()).map_err(|_| LiveError::SchemaNotText {
            topic: spec.topic.clone(),
            encoding: spec.schema_encoding.clone(),
        })?,
    };
    Ok(json!({
        "id": id,
        "topic": spec.topic,
        "encoding": spec.encoding,
        "schemaName": spec.schema_name,
        "schema": schema,
        "schemaEncoding": spec.schema_encoding,
    }))
}

/// `advertise` of already encoded channels.
pub(crate) fn advertise(channels: &[Value]) -> String {
    json!({ "op": "advertise", "channels": channels }).to_string()
}

/// `status`.
pub(crate) fn status(level: Level, message: &str) -> String {
    json!({ "op": "status", "level": level as u8, "message": message }).to_string()
}

/// A message data frame for subscription `sub`.
pub(crate) fn message_data(sub: u32, log_time: u64, payload: &[u8]) -> Vec<u8> {
    let mut frame = Vec::with_capacity(13 + payload.len());
    frame.push(OP_MESSAGE_DATA);
    frame.extend_from_slice(&sub.to_le_bytes());
    frame.extend_from_slice(&log_time.to_le_bytes());
    frame.extend_from_slice(payload);
    frame
}

/// A time frame.
pub(crate) fn time(ns: u64) -> Vec<u8> {
    let mut frame = Vec::with_capacity(9);
    frame.push(OP_TIME);
    frame.extend_from_slice(&ns.to_le_bytes());
    frame
}

/// One requested subscription: the client's id for it and the channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub(crate) struct Subscription {
    pub id: u32,
    #[serde(rename = "channelId")]
    pub channel: u32,
}

/// What a client asked for in a text message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Request {
    Subscribe(Vec<Subscription>),
    Unsubscribe(Vec<u32>),
}

#[derive(Deserialize)]
struct Subscribe {
    subscriptions: Vec<Subscription>,
}

#[derive(Deserialize)]
struct Unsubscribe {
    #[serde(rename = "subscriptionIds")]
    ids: Vec<u32>,
}

/// Decodes a client's text message; the error is the status message to answer with.
pub(crate) fn parse(text: &str) -> Result<Request, String> {
    let value: Value = serde_json::from_str(text).map_err(|e| format!("not a JSON message: {e}"))?;
    let Some(op) = value.get("op").and_then(Value::as_str) else {
        return Err("a JSON message needs a string field \"op\"".into());
    };
    match op {
        "subscribe" => serde_json::from_value::<Subscribe>(value)
            .map(|s| Request::Subscribe(s.subscriptions))
            .map_err(|e| format!("invalid subscribe: {e}")),
        "unsubscribe" => serde_json::from_value::<Unsubscribe>(value)
            .map(|u| Request::Unsubscribe(u.ids))
            .map_err(|e| format!("invalid unsubscribe: {e}")),
        other => Err(format!("op {:?} is not supported by this server", truncate(other, 64))),
    }
}

/// `s` cut to at most `max` bytes at a character boundary, so a status never echoes a huge field.
fn truncate(s: &str, max: usize) -> &str {
    let mut end = s.len().min(max);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_decode_and_garbage_is_named() {
        assert_eq!(
            parse(r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":2}]}"#),
            Ok(Request::Subscribe(vec![Subscription { id: 7, channel: 2 }]))
        );
        assert_eq!(
            parse(r#"{"op":"unsubscribe","subscriptionIds":[1,2]}"#),
            Ok(Request::Unsubscribe(vec![1, 2]))
        );
        assert!(parse("not json").unwrap_err().contains("not a JSON message"));
        assert!(parse(r#"{"x":1}"#).unwrap_err().contains("\"op\""));
        assert!(parse(r#"{"op":"getParameters"}"#)
            .unwrap_err()
            .contains("\"getParameters\" is not supported"));
        assert!(parse(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]}"#)
            .unwrap_err()
            .contains("invalid subscribe"));
        assert!(parse(r#"{"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":2}]}"#).is_err());
        let long = format!(r#"{{"op":"{}"}}"#, "é".repeat(100));
        assert!(parse(&long).unwrap_err().len() < 120, "a status does not echo a long op");
    }

    #[test]
    fn binary_frames_follow_the_spec_layout() {
        let f = message_data(0x0403_0201, 0x0c0b_0a09_0807_0605, b"xy");
        assert_eq!(f, [1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, b'x', b'y']);
        assert_eq!(time(1), [2, 1, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn binary_schemas_go_as_base64_and_text_schemas_as_text() {
        let spec = ChannelSpec::protobuf("/a", "A", &[0, 1, 2, 255]);
        assert_eq!(channel_json(3, &spec).unwrap()["schema"], "AAEC/w==");
        let text =
            ChannelSpec { schema_encoding: "jsonschema".into(), schema: b"{}".to_vec(), ..spec.clone() };
        assert_eq!(channel_json(3, &text).unwrap()["schema"], "{}");
        let bad = ChannelSpec { schema_encoding: "jsonschema".into(), ..spec };
        assert!(matches!(channel_json(3, &bad), Err(LiveError::SchemaNotText { .. })));
    }
}
