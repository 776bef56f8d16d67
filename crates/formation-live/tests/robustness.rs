//! What a misbehaving client cannot do to the server or to the publisher: stall it, crash it
//! with garbage, exhaust it by numbers; and what the server owes its host: a clean shutdown
//! that frees the port, and a typed error for a port in use.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::{Arc, Barrier};
use std::time::Duration;

use common::*;
use formation_live::{LiveError, LiveOptions, LiveServer};
use serde_json::json;
use tungstenite::Message;

fn local() -> LiveOptions {
    LiveOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        interval: Duration::from_millis(1),
        ..Default::default()
    }
}

/// A client that subscribes and then never reads fills its socket and its queue; from then on
/// its oldest queued messages are dropped and counted, while the publisher goes on and a
/// reading client gets every message. Once the stalled client reads again, it gets the newest
/// messages and what is published next.
#[test]
fn a_stalled_client_loses_its_own_messages_and_nothing_else() {
    const N: u64 = 600;
    let server = LiveServer::start(LiveOptions { queue_len: 8, ..local() }).unwrap();
    let ch = server.advertise(poses_channel()).unwrap();
    let mut stalled = connect(server.local_addr());
    hello(&mut stalled);
    subscribe(&mut stalled, 1, ch.get());
    let mut healthy = connect(server.local_addr());
    hello(&mut healthy);
    subscribe(&mut healthy, 2, ch.get());
    until(&server, "two subscriptions", |s| {
        s.per_client.iter().filter(|c| c.subscriptions == 1).count() == 2
    });

    // 64 KiB messages: 600 of them (39 MB) are more than loopback socket buffers hold.
    let payload: Vec<u8> = (0..65_536u32).map(|i| (i % 251) as u8).collect();
    for i in 0..N {
        assert_eq!(server.publish(ch, i, &payload), 2, "queued for both subscribers");
        let (sub, t, bytes) = next_data(&mut healthy);
        assert_eq!((sub, t), (2, i), "the reading client gets every message, in order");
        assert_eq!(bytes.len(), payload.len());
    }
    until(&server, "every message accounted for", |s| {
        s.per_client.iter().all(|c| c.sent + c.dropped + c.queued as u64 == N)
    });
    let s = server.stats();
    let stalled_stats =
        s.per_client.iter().find(|c| c.dropped > 0).expect("the stalled client dropped messages");
    assert!(stalled_stats.queued <= 8, "its queue stays bounded: {stalled_stats:?}");
    assert_eq!(
        s.per_client.iter().filter(|c| c.dropped == 0).count(),
        1,
        "the reading client dropped nothing"
    );
    assert_eq!(s.dropped, stalled_stats.dropped);
    assert_eq!(s.clients, 2, "the stalled client is still connected");

    // It reads again: what was written to it, then what was still queued, which is the newest
    // (a full queue drops its oldest), in order; then the next message.
    let mut last = None;
    for _ in 0..stalled_stats.sent + stalled_stats.queued as u64 {
        let (sub, t, _) = next_data(&mut stalled);
        assert_eq!(sub, 1);
        assert!(last.is_none_or(|l| t > l), "in order");
        last = Some(t);
    }
    assert_eq!(last, Some(N - 1), "the newest messages were kept");
    assert_eq!(server.publish(ch, N, b"after"), 2);
    assert_eq!(next_data(&mut stalled), (1, N, b"after".to_vec()));
    server.shutdown().unwrap();
}

fn status_of(ws: &mut Client) -> (u64, String) {
    let s = next_status(ws);
    (s["level"].as_u64().unwrap(), s["message"].as_str().unwrap().to_string())
}

#[test]
fn garbage_gets_an_error_status_and_the_connection_goes_on() {
    let server = LiveServer::start(local()).unwrap();
    let ch = server.advertise(poses_channel()).unwrap();
    let mut ws = connect(server.local_addr());
    hello(&mut ws);

    ws.send(Message::text("this is not JSON {")).unwrap();
    let (level, msg) = status_of(&mut ws);
    assert_eq!(level, 2);
    assert!(msg.contains("not a JSON message"), "{msg}");
    send(&mut ws, json!({"op": "fly", "to": "the moon"}));
    assert!(status_of(&mut ws).1.contains("op \"fly\" is not supported"));
    send(&mut ws, json!({"nop": 1}));
    assert!(status_of(&mut ws).1.contains("\"op\""));
    ws.send(Message::binary(vec![0x01, 0xde, 0xad, 0xbe, 0xef])).unwrap();
    assert!(status_of(&mut ws).1.contains("binary messages from clients are not supported"));
    subscribe(&mut ws, 5, 99);
    assert_eq!(status_of(&mut ws), (2, "unknown channel 99".to_string()));
    send(&mut ws, json!({"op": "subscribe", "subscriptions": [{"id": "x", "channelId": 0}]}));
    assert!(status_of(&mut ws).1.contains("invalid subscribe"));
    subscribe(&mut ws, 5, ch.get());
    subscribe(&mut ws, 5, ch.get());
    assert!(status_of(&mut ws).1.contains("subscription id 5 is in use"));
    subscribe(&mut ws, 6, ch.get());
    assert!(status_of(&mut ws).1.contains("already subscribed as 5"));

    // After all that, the one valid subscription works.
    assert_eq!(server.publish(ch, 3, b"still here"), 1);
    assert_eq!(next_data(&mut ws), (5, 3, b"still here".to_vec()));
    assert_eq!(server.stats().clients, 1);
    server.shutdown().unwrap();
}

/// A frame over the 1 MiB limit closes that connection (status and close code 1009); another
/// client is served as before.
#[test]
fn a_huge_frame_closes_that_connection_only() {
    let server = LiveServer::start(local()).unwrap();
    let ch = server.advertise(poses_channel()).unwrap();
    let mut other = connect(server.local_addr());
    hello(&mut other);
    subscribe(&mut other, 1, ch.get());
    let mut big = connect(server.local_addr());
    hello(&mut big);
    // The server reads the frame's header, says why (status, close code 1009) and closes; the
    // frame's unread rest may turn the close into a reset, even before the client has written
    // it all, so what must hold is that the connection ends.
    match big.send(Message::text("x".repeat(2 << 20))) {
        Ok(()) => {}
        Err(tungstenite::Error::Io(e)) => assert!(
            matches!(e.kind(), std::io::ErrorKind::ConnectionReset | std::io::ErrorKind::BrokenPipe),
            "{e}"
        ),
        Err(e) => panic!("sending the frame: {e}"),
    }
    loop {
        match big.read() {
            Ok(Message::Close(Some(f))) => assert_eq!(u16::from(f.code), 1009),
            Ok(Message::Text(t)) => assert!(t.as_str().contains("message too large"), "{t}"),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                panic!("not closed")
            }
            Err(_) => break,
        }
    }
    until(&server, "the big client gone", |s| s.clients == 1);
    assert_eq!(server.publish(ch, 1, b"ok"), 1);
    assert_eq!(next_data(&mut other), (1, 1, b"ok".to_vec()));
    server.shutdown().unwrap();
}

#[test]
fn raw_junk_and_missing_subprotocol_are_refused_and_the_server_goes_on() {
    let server = LiveServer::start(local()).unwrap();
    let addr = server.local_addr();
    // Not HTTP at all: the connection is closed.
    let mut junk = TcpStream::connect(addr).unwrap();
    junk.set_read_timeout(Some(PATIENCE)).unwrap();
    junk.write_all(b"\x00\xff\x13garbage\r\n\r\n").unwrap();
    let mut buf = Vec::new();
    let _ = junk.read_to_end(&mut buf);
    assert!(!String::from_utf8_lossy(&buf).contains("101"), "no upgrade: {buf:?}");
    // A WebSocket client without the subprotocol: 400.
    let stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(PATIENCE)).unwrap();
    match tungstenite::client(format!("ws://{addr}/"), stream) {
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => assert_eq!(r.status(), 400),
        Err(e) => panic!("expected 400, got {e}"),
        Ok(_) => panic!("a client without foxglove.websocket.v1 was accepted"),
    }
    // A handshake done, then bytes that are no WebSocket frame (unmasked, reserved opcode).
    let mut ws = connect(addr);
    hello(&mut ws);
    ws.get_mut().write_all(&[0x8b, 0x02, 0xab, 0xcd]).unwrap();
    loop {
        match ws.read() {
            Ok(Message::Close(Some(f))) => assert_eq!(u16::from(f.code), 1002),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                panic!("not closed")
            }
            Err(_) => break,
        }
    }
    until(&server, "every bad connection gone", |s| s.clients == 0);
    let mut good = connect(addr);
    assert!(hello(&mut good).is_empty());
    assert_eq!(server.stats().accepted, 4);
    server.shutdown().unwrap();
}

/// 100 clients at once against the default maximum of 32: exactly 32 are served, 68 get a 503,
/// and once they leave, the server takes new clients again.
#[test]
fn a_hundred_clients_at_once_are_bounded() {
    let server = LiveServer::start(local()).unwrap();
    assert_eq!(LiveOptions::default().max_clients, 32);
    let ch = server.advertise(poses_channel()).unwrap();
    let addr = server.local_addr();
    let go = Arc::new(Barrier::new(100));
    let done = Arc::new(Barrier::new(101));
    let threads: Vec<_> = (0..100)
        .map(|_| {
            let (go, done) = (go.clone(), done.clone());
            std::thread::spawn(move || {
                go.wait();
                let mut r = try_connect(addr);
                let outcome = match &mut r {
                    Ok(ws) => {
                        hello(ws);
                        subscribe(ws, 1, 0);
                        Ok(())
                    }
                    Err(tungstenite::Error::Http(resp)) => Err(resp.status().as_u16()),
                    Err(e) => panic!("neither served nor refused: {e}"),
                };
                // Hold the connection, reading nothing, until every client has its answer
                // and the messages below are published.
                done.wait();
                done.wait();
                drop(r);
                outcome
            })
        })
        .collect();
    done.wait();
    assert_eq!(server.stats().refused, 68);
    until(&server, "32 subscriptions", |s| {
        s.per_client.iter().filter(|c| c.subscriptions == 1).count() == 32
    });
    // Served clients that read nothing: every client's queue stays within queue_len, and
    // each message is accounted for once per client (written, dropped, or still queued).
    for i in 0..2000 {
        server.publish(ch, i, &[0u8; 1024]);
    }
    // (A message popped and not yet counted as written is in neither count for a moment.)
    until(&server, "every message accounted for", |s| {
        s.per_client.iter().all(|c| c.sent + c.dropped + c.queued as u64 == 2000)
    });
    let s = server.stats();
    assert_eq!((s.clients, s.per_client.len()), (32, 32));
    assert!(s.per_client.iter().all(|c| c.queued <= 1024), "{s:?}");
    done.wait();
    let outcomes: Vec<_> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(outcomes.iter().filter(|o| o.is_ok()).count(), 32);
    assert!(outcomes.iter().all(|o| matches!(o, Ok(()) | Err(503))));
    until(&server, "every client gone", |s| s.clients == 0);
    let mut again = connect(addr);
    hello(&mut again);
    subscribe(&mut again, 1, ch.get());
    until(&server, "the new subscription", |s| s.per_client.first().is_some_and(|c| c.subscriptions == 1));
    assert_eq!(server.publish(ch, 9, b"served"), 1);
    assert_eq!(next_data(&mut again), (1, 9, b"served".to_vec()));
    server.shutdown().unwrap();
}

/// A connection that never completes its handshake holds its slot only for
/// `handshake_timeout`: meanwhile the next client is refused, afterwards served.
#[test]
fn a_silent_connection_gives_its_slot_back_after_the_handshake_timeout() {
    let opts = LiveOptions { max_clients: 1, handshake_timeout: Duration::from_secs(1), ..local() };
    let server = LiveServer::start(opts).unwrap();
    let addr = server.local_addr();
    let mut silent = TcpStream::connect(addr).unwrap();
    until(&server, "the silent connection accepted", |s| s.accepted == 1);
    match try_connect(addr) {
        Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 503),
        other => panic!("expected 503 while the slot is held, got {:?}", other.map(|_| ())),
    }
    silent.set_read_timeout(Some(PATIENCE)).unwrap();
    let mut buf = [0u8; 16];
    assert_eq!(silent.read(&mut buf).unwrap_or(0), 0, "the server closes the silent connection");
    let start = std::time::Instant::now();
    let mut ws = loop {
        // The slot is released as the client thread ends, just after the close.
        match try_connect(addr) {
            Ok(ws) => break ws,
            Err(tungstenite::Error::Http(r)) if r.status() == 503 && start.elapsed() < PATIENCE => {
                std::thread::sleep(Duration::from_millis(5))
            }
            Err(e) => panic!("not served after the timeout: {e}"),
        }
    };
    assert!(hello(&mut ws).is_empty());
    server.shutdown().unwrap();
}

#[test]
fn shutdown_closes_clients_joins_and_frees_the_port() {
    let server = LiveServer::start(local()).unwrap();
    let addr = server.local_addr();
    let mut ws = connect(addr);
    hello(&mut ws);
    server.shutdown().unwrap();
    // The client was told (close code 1001, "going away").
    loop {
        match ws.read() {
            Ok(Message::Close(Some(f))) => assert_eq!(u16::from(f.code), 1001),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                panic!("not closed")
            }
            Err(_) => break,
        }
    }
    assert!(TcpStream::connect(addr).is_err(), "nobody listens on {addr} any more");
    let again = LiveServer::start(LiveOptions { addr, ..local() }).expect("the port is free again");
    assert_eq!(again.local_addr(), addr);
    drop(again); // Drop shuts down as well.
    assert!(TcpStream::connect(addr).is_err());
}

#[test]
fn a_port_in_use_is_a_typed_error_naming_the_address() {
    let server = LiveServer::start(local()).unwrap();
    let addr = server.local_addr();
    match LiveServer::start(LiveOptions { addr, ..local() }) {
        Err(e @ LiveError::Bind { .. }) => {
            let LiveError::Bind { addr: named, source } = &e else { unreachable!() };
            assert_eq!(*named, addr);
            assert_eq!(source.kind(), std::io::ErrorKind::AddrInUse);
            assert!(e.to_string().contains(&addr.to_string()), "{e}");
        }
        other => panic!("expected a bind error, got {other:?}"),
    }
    assert!(matches!(
        LiveServer::start(LiveOptions { max_clients: 0, ..local() }),
        Err(LiveError::Option { field: "max_clients", .. })
    ));
    server.shutdown().unwrap();
}
