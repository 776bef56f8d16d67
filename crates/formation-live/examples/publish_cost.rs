//! What `publish` costs the run: ns per message with 0, 1 and 3 subscribed clients that read,
//! and with one subscribed client that never reads (stalled), in two patterns:
//!
//! - burst: 200 000 messages back to back (the publisher outruns the clients' threads, so
//!   queues fill and messages are dropped: the cost of the full-queue path);
//! - paced: batches of 60 messages every millisecond (60 000 messages/s, four times what a
//!   10-agent run makes on three channels at a row every 160-240 µs), the time inside `publish`
//!   only.
//!
//! Messages are 700 bytes (a 10-robot `foxglove.PosesInFrame`). Also printed: the CPU time the
//! server's own threads (acceptor, one per client) took while paced, per second. Run:
//! `cargo run --release -p formation-live --example publish_cost`.

use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use formation_live::{ChannelId, ChannelSpec, LiveOptions, LiveServer};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

const BURST: u64 = 200_000;
const BATCH: u64 = 60;
const BATCHES: u64 = 3000;

type Ws = tungstenite::WebSocket<TcpStream>;

fn connect(addr: SocketAddr) -> Ws {
    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut().insert("sec-websocket-protocol", "foxglove.websocket.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::client(req, TcpStream::connect(addr).unwrap()).unwrap();
    // serverInfo, advertise
    ws.read().unwrap();
    ws.read().unwrap();
    ws.send(Message::text(r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":0}]}"#)).unwrap();
    ws
}

/// A client that reads everything until `stop`.
fn reader(addr: SocketAddr, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    let mut ws = connect(addr);
    ws.get_ref().set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            let _ = ws.read();
        }
    })
}

fn wait_subscribed(server: &LiveServer, n: usize) {
    let start = Instant::now();
    while server.stats().per_client.iter().filter(|c| c.subscriptions == 1).count() < n {
        assert!(start.elapsed() < Duration::from_secs(10), "clients did not subscribe");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// CPU time (user + system, in clock ticks, 100 a second on Linux) of this process's threads
/// whose name starts with `live-`: the server's own threads. 0 where /proc is missing.
fn server_ticks() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return 0 };
    tasks
        .flatten()
        .filter(|t| std::fs::read_to_string(t.path().join("comm")).is_ok_and(|c| c.starts_with("live-")))
        .filter_map(|t| std::fs::read_to_string(t.path().join("stat")).ok())
        .map(|stat| {
            // Fields after the command's closing parenthesis: utime and stime are the 12th and 13th.
            let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
            let f: Vec<u64> = rest.split_whitespace().filter_map(|x| x.parse().ok()).collect();
            f.get(10).copied().unwrap_or(0) + f.get(11).copied().unwrap_or(0)
        })
        .sum()
}

fn burst(server: &LiveServer, ch: ChannelId, payload: &[u8]) -> f64 {
    let t = Instant::now();
    for i in 0..BURST {
        server.publish(ch, i, payload);
    }
    t.elapsed().as_nanos() as f64 / BURST as f64
}

/// Per-batch ns per message: (median, 99th percentile, max).
fn paced(server: &LiveServer, ch: ChannelId, payload: &[u8]) -> (f64, f64, f64) {
    let mut per = Vec::with_capacity(BATCHES as usize);
    let mut i = 0;
    for _ in 0..BATCHES {
        let t = Instant::now();
        for _ in 0..BATCH {
            server.publish(ch, i, payload);
            i += 1;
        }
        per.push(t.elapsed().as_nanos() as f64 / BATCH as f64);
        std::thread::sleep(Duration::from_millis(1));
    }
    per.sort_by(f64::total_cmp);
    let q = |f: f64| per[((per.len() - 1) as f64 * f) as usize];
    (q(0.5), q(0.99), q(1.0))
}

fn case(name: &str, readers: usize, stalled: usize) {
    let opts = LiveOptions { addr: "127.0.0.1:0".parse().unwrap(), ..Default::default() };
    let server = LiveServer::start(opts).unwrap();
    let ch = server.advertise(ChannelSpec::protobuf("/robots", "foxglove.PosesInFrame", &[0; 920])).unwrap();
    let addr = server.local_addr();
    let stop = Arc::new(AtomicBool::new(false));
    let threads: Vec<_> = (0..readers).map(|_| reader(addr, stop.clone())).collect();
    let stalled: Vec<Ws> = (0..stalled).map(|_| connect(addr)).collect();
    wait_subscribed(&server, readers + stalled.len());
    let payload = vec![0x5a; 700];
    let b = burst(&server, ch, &payload);
    let after_burst = server.stats();
    // Let the clients' threads empty their queues, so that the paced pattern starts clean.
    let start = Instant::now();
    while server.stats().per_client.iter().any(|c| c.queued > 0 && c.sent > 0)
        && start.elapsed() < Duration::from_secs(5)
    {
        std::thread::sleep(Duration::from_millis(5));
    }
    let (ticks, t) = (server_ticks(), Instant::now());
    let (p50, p99, max) = paced(&server, ch, &payload);
    let cpu = (server_ticks() - ticks) as f64 * 10.0 / t.elapsed().as_secs_f64();
    let s = server.stats();
    let paced_drops: Vec<u64> = s
        .per_client
        .iter()
        .map(|c| {
            c.dropped - after_burst.per_client.iter().find(|b| b.addr == c.addr).map_or(0, |b| b.dropped)
        })
        .collect();
    println!(
        "{name:<22} burst {b:5.0} ns/msg (dropped {:>6}) | paced median {p50:4.0} p99 {p99:5.0} max {max:6.0} ns/msg (dropped per client {paced_drops:?}); server threads {cpu:.0} ms CPU/s",
        after_burst.dropped,
    );
    stop.store(true, Ordering::Relaxed);
    for t in threads {
        t.join().unwrap();
    }
    drop(stalled);
    server.shutdown().unwrap();
}

fn main() {
    println!(
        "publish cost, 700-byte messages; burst {BURST} back to back, paced {BATCHES} x {BATCH} every 1 ms"
    );
    case("0 clients", 0, 0);
    case("1 client", 1, 0);
    case("3 clients", 3, 0);
    case("1 stalled", 0, 1);
    case("3 clients + 1 stalled", 3, 1);
}
