//! The Zenoh transport on this host's loopback (no namespaces needed): a launched run equals
//! `formation run` byte for byte; mutual TLS keeps out a process without a valid certificate and
//! plain TCP is refused unless asked for; a rogue session injecting frames corrupted in every
//! header field disturbs nothing. The same across network namespaces: tests/netns.rs.

use std::path::Path;
use std::time::Duration;

use formation_link::ids::{RunId, COORDINATOR_ID};
use formation_link::protocol::agent_to_agent::UpMsg;
use formation_link::protocol::agent_to_coordinator::{AgentReport, RecMsg, Status};
use formation_link::protocol::coordinator_to_agent::{Control, DownMsg};
use formation_link::protocol::wire::Codec;
use formation_link::secret::RunSecret;
use formation_tests::{
    assert_same_as_formation_run, config, finish, free_port, make_certs, processes_with, run_to, serial,
    start, summary, unique, wait_rows,
};
use formation_zenoh::zenoh::qos::CongestionControl;
use formation_zenoh::zenoh::{self, Wait};

/// ch7 case 1 cut to this long: long enough to inject into, short enough for CI.
const T_FINAL: &str = "2";
/// The TLS run's t_final: long enough that the run is still going after every join attempt
/// (3.5 s of wall time per simulated second here on an idle machine; the attempts take about
/// 4 s), which the test checks rather than assumes.
const TLS_T_FINAL: &str = "6";

#[test]
fn a_launch_over_zenoh_on_loopback_equals_formation_run() {
    let _s = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case2.toml");
    for method in ["lagrange", "penalty", "projection"] {
        let out = work.path().join(format!("z-{method}"));
        let run = unique(&format!("zl{}", &method[..1]));
        let (st, o, e) = run_to(
            &[
                "launch",
                s.to_str().unwrap(),
                "--method",
                method,
                "--transport",
                "zenoh",
                "--plain-tcp",
                "--out",
                out.to_str().unwrap(),
                "--run",
                &run,
                "--t-final",
                T_FINAL,
            ],
            Duration::from_secs(300),
        );
        assert!(st.success(), "{method}: {st}\n{o}\n{e}");
        assert_same_as_formation_run(&out, &s, method, &["--t-final", T_FINAL], work.path());
        assert_eq!(summary(&out)["status"], "completed");
        assert!(processes_with(&run).is_empty(), "processes of {run} outlive the launcher");
    }
}

/// Opens a Zenoh client session to `endpoint`, with TLS checked against a CA and optionally a
/// certificate and key of its own, giving up after 3 s: Ok when it joined.
fn try_join(endpoint: &str, tls: Option<(&Path, Option<(&Path, &Path)>)>) -> Result<zenoh::Session, String> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).unwrap();
    set(&mut c, "mode", "\"client\"");
    set(&mut c, "connect/endpoints", &format!("[\"{endpoint}\"]"));
    // A refused handshake is retried until this timeout: one second is enough to connect.
    set(&mut c, "connect/timeout_ms", "1000");
    set(&mut c, "connect/exit_on_failure", "true");
    set(&mut c, "scouting/multicast/enabled", "false");
    if let Some((ca, own)) = tls {
        set(&mut c, "transport/link/tls/root_ca_certificate", &format!("\"{}\"", ca.display()));
        if let Some((cert, key)) = own {
            set(&mut c, "transport/link/tls/connect_certificate", &format!("\"{}\"", cert.display()));
            set(&mut c, "transport/link/tls/connect_private_key", &format!("\"{}\"", key.display()));
            // Without it Zenoh's client sends no certificate at all.
            set(&mut c, "transport/link/tls/enable_mtls", "true");
        }
    }
    zenoh::open(c).wait().map_err(|e| e.to_string())
}

#[test]
fn mutual_tls_keeps_out_processes_without_a_valid_certificate_and_plain_tcp_needs_asking() {
    let _s = serial();
    let work = tempfile::tempdir().unwrap();
    let certs = make_certs(work.path(), &["127.0.0.1"]);
    let s = config("ch7-case1.toml");
    // Plain TCP is refused before anything starts, by the launcher and by a hand-started role.
    let port = free_port();
    let tcp = format!("tcp/127.0.0.1:{port}");
    let (st, _, err) = run_to(
        &[
            "launch",
            s.to_str().unwrap(),
            "--transport",
            "zenoh",
            "--listen",
            &tcp,
            "--out",
            work.path().join("refused").to_str().unwrap(),
        ],
        Duration::from_secs(30),
    );
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("plain TCP") && err.contains("--plain-tcp"), "{err}");
    let run = unique("ztcp");
    let (st, _, _) = run_to(
        &[
            "coordinator",
            s.to_str().unwrap(),
            "--run",
            &run,
            "--transport",
            "zenoh",
            "--listen",
            &tcp,
            "--out",
            work.path().join("refused2").to_str().unwrap(),
        ],
        Duration::from_secs(30),
    );
    assert!(!st.success(), "a coordinator told plain TCP without --plain-tcp does not run");
    let log = std::fs::read_to_string(work.path().join("refused2/coordinator.log")).unwrap_or_default();
    assert!(log.contains("--plain-tcp"), "{log}");

    // A TLS run; while it runs, processes without the team's certificate try to join.
    let port = free_port();
    let tls = format!("tls/127.0.0.1:{port}");
    let out = work.path().join("tls");
    let run = unique("ztls");
    let launcher = start(&[
        "launch",
        s.to_str().unwrap(),
        "--method",
        "penalty",
        "--transport",
        "zenoh",
        "--listen",
        &tls,
        "--tls-ca",
        certs.ca.to_str().unwrap(),
        "--tls-cert",
        certs.cert.to_str().unwrap(),
        "--tls-key",
        certs.key.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--run",
        &run,
        "--t-final",
        TLS_T_FINAL,
    ]);
    wait_rows(&out, 10, Duration::from_secs(120));
    let ca = certs.ca.as_path();
    // The team's own certificate joins (so the refusals below are the certificates' doing).
    let member = try_join(&tls, Some((ca, Some((&certs.cert, &certs.key)))));
    assert!(member.is_ok(), "the team's certificate joins: {:?}", member.err());
    drop(member);
    let refused = [
        ("no client certificate", try_join(&tls, Some((ca, None)))),
        (
            "a certificate of another CA",
            try_join(&tls, Some((ca, Some((&certs.rogue_cert, &certs.rogue_key))))),
        ),
        ("plain TCP to the TLS port", try_join(&format!("tcp/127.0.0.1:{port}"), None)),
    ];
    for (what, r) in refused {
        assert!(r.is_err(), "{what}: the session was opened");
    }
    let mut launcher = launcher;
    assert!(
        launcher.try_wait().expect("the launcher's status").is_none(),
        "the run ended before the join attempts were done: they proved nothing (raise TLS_T_FINAL)"
    );
    let (st, o, e) = finish(launcher, Duration::from_secs(300));
    assert!(st.success(), "{st}\n{o}\n{e}");
    assert_same_as_formation_run(&out, &s, "penalty", &["--t-final", TLS_T_FINAL], work.path());
    for log in ["coordinator.log", "agent-0.log", "agent-1.log", "agent-2.log"] {
        let text = std::fs::read_to_string(out.join(log)).unwrap();
        assert!(!text.contains("ignored a frame"), "{log}: nothing reached the run:\n{text}");
    }
}

/// Every corruption of a header field, applied to a valid frame `f`, named.
fn corruptions(f: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let flip = |at: usize, x: u8| {
        let mut g = f.to_vec();
        g[at] ^= x;
        g
    };
    vec![
        ("too short", f[..20].to_vec()),
        ("magic", flip(0, 0x20)),
        ("version", flip(2, 0x02)),
        ("kind", flip(3, 0x08)),
        ("sender", flip(4, 0x40)),
        ("run tag", flip(9, 0x01)),
        ("instance", flip(16, 0x01)),
        ("sequence", flip(25, 0x01)),
        ("body length", flip(32, 0x08)),
        ("reserved", flip(37, 0x01)),
        ("body", flip(44, 0x01)),
        ("mac", flip(f.len() - 1, 0x80)),
    ]
}

#[test]
fn a_rogue_session_injecting_frames_corrupted_in_every_field_disturbs_nothing() {
    let _s = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case1.toml");
    let secret = RunSecret::generate().unwrap();
    let secret_file = work.path().join("run.secret");
    secret.write_file(&secret_file).unwrap();
    // Under I the coordinator reads up/<k>, status and rec, the agents down/<k> and ctl; under
    // II the agents read their neighbours' up/<k>.
    for method in ["lagrange", "penalty"] {
        let port = free_port();
        let ep = format!("tcp/127.0.0.1:{port}");
        let run = unique(&format!("zr{}", &method[..1]));
        let out = work.path().join(format!("rogue-{method}"));
        let common = [
            "--run",
            run.as_str(),
            "--method",
            method,
            "--transport",
            "zenoh",
            "--plain-tcp",
            "--secret-file",
            secret_file.to_str().unwrap(),
            "--t-final",
            T_FINAL,
        ];
        let mut args =
            vec!["coordinator", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--listen", &ep];
        args.extend(common);
        let coordinator = start(&args);
        let agents: Vec<_> = (0..3)
            .map(|k| {
                let k = k.to_string();
                let mut a =
                    vec!["agent", s.to_str().unwrap(), "--robot", &k, "--log-dir", out.to_str().unwrap()];
                a.extend(["--connect", &ep]);
                a.extend(common);
                start(&a)
            })
            .collect();
        wait_rows(&out, 10, Duration::from_secs(120));
        // The rogue: a plain member of the Zenoh network (it reached the port), with frames made
        // with the run's secret and then corrupted, and valid frames of a process never admitted.
        let rogue = try_join(&ep, None).expect("the rogue joins the Zenoh network");
        let tag = RunId::new(&run).unwrap().tag();
        let prefix = formation_zenoh::run_prefix(&RunId::new(&run).unwrap());
        let agent = Codec::new(tag, &secret, 0, 0xbad);
        let coord = Codec::new(tag, &secret, COORDINATOR_ID, 0xbad);
        let mut frames: Vec<(String, Vec<u8>)> = Vec::new();
        let mut f = Vec::new();
        agent.up(0, &UpMsg { step: 5, ..UpMsg::default() }, &mut f);
        frames.push(("up/0".into(), f.clone()));
        coord.down(0, &DownMsg { step: 5, ..DownMsg::default() }, &mut f);
        frames.push(("down/0".into(), f.clone()));
        agent.record(0, &RecMsg { step: 5, len: 4, ..RecMsg::default() }, &mut f);
        frames.push(("rec".into(), f.clone()));
        agent.status(0, &Status::Done(AgentReport::default()), &mut f).unwrap();
        frames.push(("status".into(), f.clone()));
        coord.control(0, &Control::Stop { ok: false, reason: "forged".into() }, &mut f).unwrap();
        frames.push(("ctl".into(), f.clone()));
        let mut sent = 0;
        for (channel, valid) in &frames {
            let key = format!("{prefix}/{channel}");
            let mut all = corruptions(valid);
            all.push(("valid, from a process never admitted", valid.clone()));
            for (_, bytes) in all {
                rogue.put(&key, bytes).congestion_control(CongestionControl::Block).wait().unwrap();
                sent += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(300));
        drop(rogue);
        let (st, o, e) = finish(coordinator, Duration::from_secs(300));
        assert!(st.success(), "{method}: the run was disturbed: {st}\n{o}\n{e}");
        for a in agents {
            let (st, _, e) = finish(a, Duration::from_secs(60));
            assert!(st.success(), "{method}: an agent: {e}");
        }
        assert_same_as_formation_run(&out, &s, method, &["--t-final", T_FINAL], work.path());
        let logs: String = ["coordinator.log", "agent-0.log", "agent-1.log", "agent-2.log"]
            .iter()
            .map(|l| std::fs::read_to_string(out.join(l)).unwrap())
            .collect();
        assert!(!logs.contains("panicked"), "{logs}");
        // Each channel's reader logged the corrupted frames as ignored, naming the claimed sender.
        let readers: &[(&str, &str)] = if method == "lagrange" {
            &[
                ("up/0", "robot 0"),
                ("down/0", "the coordinator"),
                ("rec", "robot 0"),
                ("status", "robot 0"),
                ("ctl", "the coordinator"),
            ]
        } else {
            &[("up/0", "robot 0"), ("rec", "robot 0"), ("status", "robot 0"), ("ctl", "the coordinator")]
        };
        for (channel, who) in readers {
            let line = format!("ignored a frame on {channel} claiming to come from {who}");
            assert!(logs.contains(&line), "{method}: no {line:?} in the logs:\n{logs}");
        }
        for reason in [
            "too short",
            "bad magic",
            "wire version",
            "unknown frame kind",
            "reserved header bytes",
            "the header declares",
            "another run",
            "MAC does not verify",
            "robot 64",
        ] {
            assert!(logs.contains(reason), "{method}: no corruption logged as {reason:?}");
        }
        println!("{method}: {sent} rogue frames, none disturbed the run");
    }
}

#[test]
fn a_numerical_failure_over_zenoh_keeps_the_same_trajectory_as_formation_run() {
    // Ch7 case 4 stops at the collinear singularity under Method I (exit 3); over Zenoh the
    // agents' last frames must still arrive before their sessions close.
    let _s = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case4.toml");
    let out = work.path().join("case4");
    let (st, o, e) = run_to(
        &[
            "launch",
            s.to_str().unwrap(),
            "--method",
            "lagrange",
            "--transport",
            "zenoh",
            "--plain-tcp",
            "--out",
            out.to_str().unwrap(),
        ],
        Duration::from_secs(300),
    );
    assert_eq!(st.code(), Some(3), "{st}\n{o}\n{e}");
    let sp = work.path().join("sp");
    let (st, _, _) = run_to(
        &["run", s.to_str().unwrap(), "--method", "lagrange", "-q", "--out", sp.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(st.code(), Some(3));
    assert_eq!(
        std::fs::read(out.join("trajectory.csv")).unwrap(),
        std::fs::read(sp.join("trajectory.csv")).unwrap()
    );
    assert_eq!(summary(&out)["steps"], summary(&sp)["steps"]);
    assert_eq!(summary(&out)["status"], "failed");
}
