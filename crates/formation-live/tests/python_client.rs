//! The proof by a party that did not write the server: a Python client (`websockets`, with
//! `foxglove-schemas-protobuf` to decode) connects while the server publishes
//! `foxglove.PosesInFrame` messages, subscribes, and checks every value and log time against
//! the formula they were made with (tests/live_client.py).

mod common;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use formation_live::{ChannelSpec, LiveOptions, LiveServer};

const PIP: &str = "python3 -m pip install websockets==17.4 foxglove-schemas-protobuf==0.4.0 protobuf==7.37.0";
const ROBOTS: u64 = 5;
const COUNT: u64 = 300;

#[test]
fn a_python_client_decodes_what_the_run_publishes_live() {
    let server = Arc::new(
        LiveServer::start(LiveOptions { addr: "127.0.0.1:0".parse().unwrap(), ..Default::default() })
            .unwrap(),
    );
    // A decoy first, so that the client has to find its channel by topic.
    let decoy =
        server.advertise(ChannelSpec::protobuf("/decoy", "foxglove.PosesInFrame", POSES_IN_FRAME)).unwrap();
    let robots = server.advertise(poses_channel()).unwrap();

    // The run: publishes message i every 0.2 ms, with the time, until told to stop.
    let (stop, next) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicU64::new(0)));
    let publisher = {
        let (server, stop, next) = (server.clone(), stop.clone(), next.clone());
        std::thread::spawn(move || {
            let mut i = 0;
            while !stop.load(Ordering::Relaxed) {
                server.publish(robots, log_time(i), &poses_in_frame(i, ROBOTS));
                server.publish(decoy, log_time(i), b"not a pose");
                server.broadcast_time(log_time(i));
                i += 1;
                next.store(i, Ordering::Relaxed);
                std::thread::sleep(Duration::from_micros(200));
            }
        })
    };
    while next.load(Ordering::Relaxed) < 10 {
        std::thread::sleep(Duration::from_millis(1));
    }
    let before = next.load(Ordering::Relaxed);

    let spec = serde_json::json!({
        "t0": T0, "dt": DT, "robots": ROBOTS, "x": [X.0, X.1], "y": [Y.0, Y.1], "yaw": [YAW.0, YAW.1],
    });
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live_client.py");
    let url = format!("ws://{}", server.local_addr());
    let mut child = Command::new("python3")
        .arg(&script)
        .args([&url, "/robots", &COUNT.to_string(), &spec.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): the live client needs python3 and `{PIP}`"));
    // Read both pipes as they fill, so that a talkative client never blocks on them.
    let drain = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            text
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the Python client did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    stop.store(true, Ordering::Relaxed);
    publisher.join().unwrap();
    let (out, err) = (out.join().unwrap(), err.join().unwrap());
    assert_ne!(status.code(), Some(3), "a Python package is missing ({err}); install them with `{PIP}`");
    assert!(status.success(), "the Python client's checks failed:\n{out}{err}");

    let summary: serde_json::Value = serde_json::from_str(out.trim()).expect("the client's summary");
    let (first, last) = (summary["first"].as_u64().unwrap(), summary["last"].as_u64().unwrap());
    assert_eq!(summary["received"], COUNT);
    assert_eq!(last - first + 1, COUNT, "consecutive messages");
    assert!(
        first >= before,
        "it joined a run already publishing (message {first}, {before} published before it started)"
    );
    assert!(last < next.load(Ordering::Relaxed));
    assert!(summary["times"].as_u64().unwrap() > 0);
    let s = server.stats();
    assert!(s.sent >= COUNT && s.dropped == 0, "{s:?}");
}
