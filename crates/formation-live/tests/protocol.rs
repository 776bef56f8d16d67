//! The protocol as a plain WebSocket client (tungstenite) sees it: connect, advertise,
//! subscribe, message data, time, channels added while connected, unsubscribe.

mod common;

use std::time::Duration;

use base64::Engine as _;
use common::*;
use formation_live::{ChannelSpec, LiveOptions, LiveServer};
use serde_json::json;
use tungstenite::Message;

fn local() -> LiveOptions {
    LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        interval: Duration::from_millis(1),
        ..Default::default()
    }
}

#[test]
fn a_client_gets_server_info_every_channel_and_what_it_subscribed() {
    let server = LiveServer::start(LiveOptions { name: "team".into(), ..local() }).unwrap();
    let robots = server.advertise(poses_channel()).unwrap();
    let metrics = ChannelSpec::protobuf("/metrics", "formation.Metrics", &[1, 2, 3]);
    let metrics = server.advertise(metrics).unwrap();
    let mut ws = connect(server.local_addr());

    let info = next_json(&mut ws);
    assert_eq!(info["op"], "serverInfo");
    assert_eq!(info["name"], "team");
    assert_eq!(info["capabilities"], json!(["time"]));
    assert_eq!(info["supportedEncodings"], json!([]));
    assert!(info["sessionId"].as_str().is_some_and(|s| !s.is_empty()));
    let adv = next_json(&mut ws);
    assert_eq!(adv["op"], "advertise");
    let channels = adv["channels"].as_array().unwrap();
    assert_eq!(channels.len(), 2);
    let c = &channels[0];
    assert_eq!(c["id"], robots.get());
    assert_eq!((c["topic"].as_str(), c["encoding"].as_str()), (Some("/robots"), Some("protobuf")));
    assert_eq!(
        (c["schemaName"].as_str(), c["schemaEncoding"].as_str()),
        (Some("foxglove.PosesInFrame"), Some("protobuf"))
    );
    let schema = base64::engine::general_purpose::STANDARD.decode(c["schema"].as_str().unwrap()).unwrap();
    assert_eq!(schema, POSES_IN_FRAME, "the schema is the FileDescriptorSet, base64");
    assert_eq!(channels[1]["id"], metrics.get());

    // Nothing is sent for a channel nobody subscribed.
    assert_eq!(server.publish(robots, 5, b"before"), 0);
    subscribe(&mut ws, 40, robots.get());
    until(&server, "the subscription", |s| s.per_client.first().is_some_and(|c| c.subscriptions == 1));
    assert_eq!(server.publish(metrics, 6, b"other channel"), 0);
    assert_eq!(server.publish(robots, 0x0102_0304_0506_0708, b"pose bytes"), 1);
    server.broadcast_time(123_456_789);
    match next(&mut ws) {
        Message::Binary(b) => {
            assert_eq!(b[0], 0x01, "message data opcode");
            assert_eq!(&b[1..5], 40u32.to_le_bytes(), "subscription id, u32 LE");
            assert_eq!(&b[5..13], 0x0102_0304_0506_0708u64.to_le_bytes(), "log time, u64 LE");
            assert_eq!(&b[13..], b"pose bytes");
        }
        m => panic!("expected message data, got {m:?}"),
    }
    match next(&mut ws) {
        Message::Binary(b) => assert_eq!(&b[..], [&[0x02][..], &123_456_789u64.to_le_bytes()].concat()),
        m => panic!("expected a time frame, got {m:?}"),
    }
    until(&server, "the counters", |s| s.sent == 2 && s.published == 3 && s.dropped == 0);
    server.shutdown().unwrap();
}

#[test]
fn channels_advertised_while_connected_reach_every_client_once() {
    let server = LiveServer::start(local()).unwrap();
    let first = server.advertise(poses_channel()).unwrap();
    let mut early = connect(server.local_addr());
    assert_eq!(hello(&mut early).len(), 1);
    let late_spec = ChannelSpec {
        topic: "/events".into(),
        encoding: "json".into(),
        schema_name: "Event".into(),
        schema: br#"{"type":"object"}"#.to_vec(),
        schema_encoding: "jsonschema".into(),
    };
    let late = server.advertise(late_spec).unwrap();
    assert_ne!(first, late);
    let adv = next_json(&mut early);
    assert_eq!(adv["op"], "advertise");
    assert_eq!(adv["channels"].as_array().unwrap().len(), 1, "only the new channel");
    assert_eq!(adv["channels"][0]["id"], late.get());
    assert_eq!(adv["channels"][0]["schema"], r#"{"type":"object"}"#, "a text schema goes as text");
    // A client that connects now sees both in its first advertise.
    let mut later = connect(server.local_addr());
    let ids: Vec<_> = hello(&mut later).iter().map(|c| c["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [u64::from(first.get()), u64::from(late.get())]);
    // The new channel works for the client that was already there.
    subscribe(&mut early, 1, late.get());
    until(&server, "the subscription", |s| s.per_client.iter().any(|c| c.subscriptions == 1));
    assert_eq!(server.publish(late, 9, br#"{"a":1}"#), 1);
    assert_eq!(next_data(&mut early), (1, 9, br#"{"a":1}"#.to_vec()));
    assert!(
        matches!(server.advertise(poses_channel()), Err(formation_live::LiveError::DuplicateTopic(t)) if t == "/robots")
    );
    server.shutdown().unwrap();
}

#[test]
fn unsubscribe_stops_the_data_and_subscriptions_are_per_client() {
    let server = LiveServer::start(local()).unwrap();
    let ch = server.advertise(poses_channel()).unwrap();
    let (mut a, mut b) = (connect(server.local_addr()), connect(server.local_addr()));
    hello(&mut a);
    hello(&mut b);
    subscribe(&mut a, 7, ch.get());
    subscribe(&mut b, 8, ch.get());
    until(&server, "two subscriptions", |s| {
        s.per_client.iter().filter(|c| c.subscriptions == 1).count() == 2
    });
    assert_eq!(server.publish(ch, 1, b"one"), 2);
    assert_eq!(next_data(&mut a), (7, 1, b"one".to_vec()), "each client under its own subscription id");
    assert_eq!(next_data(&mut b), (8, 1, b"one".to_vec()));
    send(&mut a, json!({"op": "unsubscribe", "subscriptionIds": [7]}));
    until(&server, "the unsubscribe", |s| s.per_client.iter().filter(|c| c.subscriptions == 1).count() == 1);
    assert_eq!(server.publish(ch, 2, b"two"), 1);
    assert_eq!(next_data(&mut b), (8, 2, b"two".to_vec()));
    // a gets nothing more: the next thing it reads is the answer to a request sent now.
    send(&mut a, json!({"op": "unsubscribe", "subscriptionIds": [7]}));
    let status = next_json(&mut a);
    assert_eq!((status["op"].as_str(), status["level"].as_u64()), (Some("status"), Some(1)));
    assert!(status["message"].as_str().unwrap().contains("unknown subscription ids [7]"));
    server.shutdown().unwrap();
}

/// `foxglove.websocket.v1` is preferred; `foxglove.sdk.v1` (the same protocol, the only name
/// the `foxglove` SDK's servers accept, and what newer viewers offer) is served too; anything
/// else is refused with 400.
#[test]
fn the_subprotocol_is_negotiated() {
    let server = LiveServer::start(local()).unwrap();
    let addr = server.local_addr();
    for (offer, selected) in [
        ("foxglove.websocket.v1", "foxglove.websocket.v1"),
        ("foxglove.sdk.v1", "foxglove.sdk.v1"),
        ("foxglove.sdk.v1, foxglove.websocket.v1", "foxglove.websocket.v1"),
        ("foxglove.sdk.v1.1,foxglove.sdk.v1", "foxglove.sdk.v1"),
    ] {
        let (mut ws, got) = connect_offering(addr, offer).unwrap();
        assert_eq!(got, selected, "offered {offer}");
        assert_eq!(next_json(&mut ws)["op"], "serverInfo");
    }
    for offer in ["foxglove.sdk.v1.1", "foxglove.websocket.v2", "x"] {
        match connect_offering(addr, offer) {
            Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 400, "offered {offer}"),
            other => panic!("offered {offer}: expected 400, got {:?}", other.map(|(_, p)| p)),
        }
    }
    server.shutdown().unwrap();
}

/// Without the `time` option the server declares no capability and sends no time frames.
#[test]
fn without_time_nothing_of_time_is_sent() {
    let server = LiveServer::start(LiveOptions { time: false, ..local() }).unwrap();
    let ch = server.advertise(poses_channel()).unwrap();
    let mut ws = connect(server.local_addr());
    let info = next_json(&mut ws);
    assert_eq!(info["capabilities"], json!([]));
    assert_eq!(next_json(&mut ws)["op"], "advertise");
    subscribe(&mut ws, 2, ch.get());
    until(&server, "the subscription", |s| s.per_client.first().is_some_and(|c| c.subscriptions == 1));
    server.broadcast_time(5);
    server.publish(ch, 6, b"data");
    match next(&mut ws) {
        Message::Binary(b) => assert_eq!(b[0], 0x01, "message data, no time frame before it"),
        m => panic!("expected message data, got {m:?}"),
    }
    server.shutdown().unwrap();
}
