//! Multi-process tests of the barrier, peer-death detection and cleanup, driving the
//! `ipc-barrier` binary. Every test uses its own RunId (hence its own iceoryx2 domain), bounds
//! its own time, and kills what it started (see `common::Launch`).
#![allow(unsafe_code)] // libc::kill of the processes the test started

mod common;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use common::{field, leftovers_of, process_exists, temp_dir, Launch};
use formation_ipc::{Role, RunId};

const AGENTS: u32 = 3;
const ROUNDS: u64 = 300;

/// 3 processes, 300 rounds: every agent received every round of every peer, in order, with the
/// right payload (checked by the agents), and the run exits cleanly.
#[test]
fn three_process_barrier_delivers_every_round_in_order() {
    let run = RunId::unique("t-order").unwrap();
    let dir = temp_dir(&run);
    let dir_s = dir.to_string_lossy().into_owned();
    let rounds = ROUNDS.to_string();
    let mut launch = Launch::start(
        &run,
        &["--procs", "3", "--rounds", &rounds, "--trace-dir", &dir_s, "--round-timeout", "10s"],
    );
    let status = launch.finish(Duration::from_secs(60));
    assert!(status.success(), "launcher failed:\n{}", launch.dump());

    let results = launch.lines_starting("RESULT ");
    assert_eq!(results.len(), AGENTS as usize, "{}", launch.dump());
    for r in &results {
        assert_eq!(field(r, "status"), Some("ok"), "{r}");
        assert_eq!(field(r, "rounds"), Some(rounds.as_str()), "{r}");
    }
    assert_eq!(launch.lines_starting("SUMMARY status=ok").len(), 1, "{}", launch.dump());

    for me in 0..AGENTS {
        let trace = std::fs::read_to_string(dir.join(format!("agent-{me}.trace")))
            .unwrap_or_else(|e| panic!("trace of agent {me}: {e}"));
        let mut per_peer: BTreeMap<u32, Vec<u64>> = BTreeMap::new();
        for line in trace.lines() {
            let mut it = line.split_whitespace();
            let sender: u32 = it.next().and_then(|s| s.parse().ok()).expect("sender");
            let round: u64 = it.next().and_then(|s| s.parse().ok()).expect("round");
            per_peer.entry(sender).or_default().push(round);
        }
        let expected_peers: Vec<u32> = (0..AGENTS).filter(|&p| p != me).collect();
        assert_eq!(per_peer.keys().copied().collect::<Vec<_>>(), expected_peers, "agent {me}");
        for (peer, got) in &per_peer {
            let want: Vec<u64> = (0..ROUNDS).collect();
            assert_eq!(got, &want, "agent {me} saw rounds of agent {peer} out of order or incomplete");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGKILL one agent mid-run: both others fail with PeerDead naming it within 2 s, the launcher
/// reaps everyone, and the dead agent's resources are removed.
#[test]
fn killed_agent_is_reported_dead_by_the_others_within_2s() {
    let run = RunId::unique("t-kill").unwrap();
    let mut launch = Launch::start(
        &run,
        &["--procs", "3", "--rounds", "1000000000", "--grace", "5s", "--round-timeout", "30s"],
    );
    let mut ready = 0;
    launch.wait_for_line(Duration::from_secs(30), |l| {
        if l.starts_with("READY ") {
            ready += 1;
        }
        ready == AGENTS
    });
    // Let the barrier run for a while.
    std::thread::sleep(Duration::from_millis(300));
    assert!(launch.lines_starting("RESULT ").is_empty(), "{}", launch.dump());

    let victim = 1;
    let pid = launch.agent_pid(victim);
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0, "kill {pid}");
    let killed_at = Instant::now();

    let status = launch.finish(Duration::from_secs(20));
    assert!(!status.success(), "launcher must report the failure:\n{}", launch.dump());
    let victim_name = formation_ipc::role_node_name(&run, Role::Agent(victim));

    for agent in (0..AGENTS).filter(|&a| a != victim) {
        let result = launch
            .seen
            .iter()
            .find(|(_, l)| l.starts_with(&format!("RESULT agent={agent} ")))
            .unwrap_or_else(|| panic!("no RESULT of agent {agent}:\n{}", launch.dump()));
        assert_eq!(field(&result.1, "status"), Some("peer-dead"), "{}", result.1);
        assert_eq!(field(&result.1, "peer"), Some(victim_name.as_str()), "{}", result.1);
        let (exited_at, exit) = launch
            .seen
            .iter()
            .find(|(_, l)| l.starts_with(&format!("EXIT agent={agent} ")))
            .unwrap_or_else(|| panic!("no EXIT of agent {agent}:\n{}", launch.dump()));
        assert_eq!(field(exit, "code"), Some("11"), "PeerDead exit code expected: {exit}");
        let latency = exited_at.duration_since(killed_at);
        assert!(latency < Duration::from_secs(2), "agent {agent} exited {latency:?} after the kill");
        eprintln!("agent {agent}: PeerDead({victim_name}) and exit {latency:?} after SIGKILL");
    }
    let victim_exit = launch.lines_starting(&format!("EXIT agent={victim} "));
    assert_eq!(victim_exit.len(), 1);
    assert_eq!(field(victim_exit[0], "signal"), Some("9"));

    for &pid in launch.agent_pids() {
        assert!(!process_exists(pid), "agent pid {pid} still exists");
    }
    let left = leftovers_of(&run);
    assert!(left.is_empty(), "files of the killed run left behind: {left:#?}\n{}", launch.dump());
}

/// After a normal run nothing of the run remains in /dev/shm or under /tmp/iceoryx2, and
/// iceoryx2 itself removed everything except its per-domain management segment (which the
/// launcher's purge removes).
#[test]
fn normal_run_leaves_nothing_behind() {
    let run = RunId::unique("t-clean").unwrap();
    let mut launch = Launch::start(&run, &["--procs", "3", "--rounds", "200"]);
    let status = launch.finish(Duration::from_secs(60));
    assert!(status.success(), "{}", launch.dump());

    let cleanup = launch.lines_starting("CLEANUP ");
    assert_eq!(cleanup, ["CLEANUP removed= failed="], "no dead nodes expected after a normal run");
    let purge = launch.lines_starting("PURGE ");
    assert_eq!(purge.len(), 1, "{}", launch.dump());
    let purged = field(purge[0], "removed").unwrap_or_default();
    let purged: Vec<&str> = purged.split(',').filter(|s| !s.is_empty()).collect();
    assert!(
        purged.len() == 1 && purged[0].ends_with(".global_mgmt"),
        "iceoryx2 should leave only its management segment for the purge, got {purged:?}"
    );

    for &pid in launch.agent_pids() {
        assert!(!process_exists(pid), "agent pid {pid} still exists");
    }
    let left = leftovers_of(&run);
    assert!(left.is_empty(), "files of the run left behind: {left:#?}");
    assert!(formation_ipc::run_files(&run).is_empty());
}

/// SIGTERM to one agent: it stops gracefully (Terminated, releasing its resources), the others
/// report it dead (it vanished), all within 2 s, and nothing is left behind.
#[test]
fn sigterm_stops_an_agent_gracefully() {
    let run = RunId::unique("t-term").unwrap();
    let mut launch = Launch::start(
        &run,
        &["--procs", "3", "--rounds", "1000000000", "--grace", "5s", "--round-timeout", "30s"],
    );
    let mut ready = 0;
    launch.wait_for_line(Duration::from_secs(30), |l| {
        if l.starts_with("READY ") {
            ready += 1;
        }
        ready == AGENTS
    });
    std::thread::sleep(Duration::from_millis(200));
    let victim = 2;
    let pid = launch.agent_pid(victim);
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0, "kill -TERM {pid}");
    let sent_at = Instant::now();
    let status = launch.finish(Duration::from_secs(20));
    assert!(!status.success());

    let victim_result = launch.lines_starting(&format!("RESULT agent={victim} "));
    assert_eq!(victim_result.len(), 1, "{}", launch.dump());
    assert_eq!(field(victim_result[0], "status"), Some("terminated"), "{}", victim_result[0]);
    let victim_name = formation_ipc::role_node_name(&run, Role::Agent(victim));
    for agent in 0..AGENTS {
        let (at, exit) = launch
            .seen
            .iter()
            .find(|(_, l)| l.starts_with(&format!("EXIT agent={agent} ")))
            .unwrap_or_else(|| panic!("no EXIT of agent {agent}:\n{}", launch.dump()));
        let want = if agent == victim { "14" } else { "11" };
        assert_eq!(field(exit, "code"), Some(want), "{exit}");
        assert!(
            at.duration_since(sent_at) < Duration::from_secs(2),
            "agent {agent} took {:?}",
            at.duration_since(sent_at)
        );
        if agent != victim {
            let r = launch.lines_starting(&format!("RESULT agent={agent} "));
            assert_eq!(field(r[0], "status"), Some("peer-dead"), "{}", r[0]);
            assert_eq!(field(r[0], "peer"), Some(victim_name.as_str()), "{}", r[0]);
        }
    }
    let left = leftovers_of(&run);
    assert!(left.is_empty(), "files left behind: {left:#?}");
}
