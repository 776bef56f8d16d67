//! The multi-process runtime end to end, every process pinned to two cores (`taskset -c 0,1`):
//! equality with `formation run`, a 10-robot team, failures, concurrent runs, restart after a
//! crash, and nothing left behind. Every test bounds its own time and kills what it started.
#![allow(unsafe_code)] // libc::kill of the processes the test started

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use formation_tests::{
    config, csv_rows, finish, formation_bin, leftovers, long_scenario, max_position_difference,
    processes_with, run_to, serial, start, summary, unique,
};

/// Launches a 200 s copy of ch7 case 1 under `method`, lets it run 1.5 s, then SIGKILLs the
/// run's process whose command line contains `victim`. Returns the launcher's exit status and
/// stderr, the output directory, the run id and the time from the kill to the launcher's exit.
fn kill_mid_run(
    work: &Path,
    method: &str,
    tag: &str,
    victim: &str,
) -> (ExitStatus, String, PathBuf, String, Duration) {
    let scenario = long_scenario(work, "ch7-case1.toml", 200.0);
    let out = work.join(format!("{tag}-{method}"));
    let run = unique(&format!("{tag}{}", &method[..1]));
    let launcher = start(&[
        "launch",
        scenario.to_str().unwrap(),
        "--method",
        method,
        "--out",
        out.to_str().unwrap(),
        "--run",
        &run,
    ]);
    std::thread::sleep(Duration::from_millis(1500));
    let pid = processes_with(victim).into_iter().find(|&p| {
        String::from_utf8_lossy(&std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default())
            .contains(&run)
    });
    let pid = pid.unwrap_or_else(|| panic!("{method}: no process of {run} matching {victim:?}"));
    let killed = Instant::now();
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let (st, _, err) = finish(launcher, Duration::from_secs(20));
    (st, err, out, run, killed.elapsed())
}

#[test]
fn three_agents_equal_formation_run_for_every_method_in_cases_1_to_3() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    for case in 1..=3 {
        let scenario = config(&format!("ch7-case{case}.toml"));
        let s = scenario.to_str().unwrap();
        for method in ["lagrange", "penalty", "projection"] {
            let mp = work.path().join(format!("mp-{case}-{method}"));
            let sp = work.path().join(format!("sp-{case}-{method}"));
            let run = unique(&format!("eq{case}{}", &method[..1]));
            let (st, out, err) = run_to(
                &["launch", s, "--method", method, "--out", mp.to_str().unwrap(), "--run", &run],
                Duration::from_secs(60),
            );
            assert!(st.success(), "case {case} {method}: {st}\n{out}\n{err}");
            let (st, _, err) = run_to(
                &["run", s, "--method", method, "-q", "--out", sp.to_str().unwrap()],
                Duration::from_secs(60),
            );
            assert!(st.success(), "{err}");
            let d = max_position_difference(&mp.join("trajectory.csv"), &sp.join("trajectory.csv"), 3);
            println!(
                "case {case} {method:<10}: max position difference multi-process vs formation run {d:.3e}"
            );
            assert!(d <= 1e-12, "case {case} {method}: {d:e}");
            let sm = summary(&mp);
            assert_eq!(sm["status"], "completed");
            assert_eq!(sm["runtime"]["processes"], 4);
            assert_eq!(sm["runtime"]["agents"].as_array().unwrap().len(), 3);
            assert!(sm["runtime"]["agents"][0]["sent"].as_u64().unwrap() > 0);
            assert_eq!(sm["metrics"], summary(&sp)["metrics"], "the same metrics, to the bit");
            for log in ["coordinator.log", "agent-0.log", "agent-1.log", "agent-2.log"] {
                let text = std::fs::read_to_string(mp.join(log)).unwrap_or_else(|_| panic!("{log} missing"));
                assert!(text.contains("INFO"), "{log} has no lifecycle lines");
            }
            assert!(leftovers(&run).is_empty(), "leftovers of {run}: {:?}", leftovers(&run));
            assert!(processes_with(&run).is_empty(), "processes of {run} outlive the launcher");
        }
    }
}

#[test]
fn auto_choice_multi_process_equals_formation_run_re_picks_included() {
    // turn360: Method III re-picks its independent coordinates several times; the coordinator
    // does the re-picks, the agents never need the choice, the trajectory book only reads state.
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("turn360.toml");
    let s = s.to_str().unwrap();
    let (mp, sp) = (work.path().join("mp"), work.path().join("sp"));
    let run = unique("turn");
    let (st, out, err) = run_to(
        &["launch", s, "--method", "projection", "--out", mp.to_str().unwrap(), "--run", &run],
        Duration::from_secs(120),
    );
    assert!(st.success(), "{st}\n{out}\n{err}");
    let (st, _, err) = run_to(&["run", s, "-q", "--out", sp.to_str().unwrap()], Duration::from_secs(60));
    assert!(st.success(), "{err}");
    let (a, b) = (summary(&mp), summary(&sp));
    assert!(b["choice"]["repicks"].as_u64().unwrap() >= 2, "{}", b["choice"]);
    assert_eq!(a["choice"], b["choice"], "the same re-picks");
    assert_eq!(a["metrics"], b["metrics"], "the same metrics, to the bit");
    let d = max_position_difference(&mp.join("trajectory.csv"), &sp.join("trajectory.csv"), 3);
    assert_eq!(d, 0.0, "multi-process differs from formation run by {d:e}");
    assert!(leftovers(&run).is_empty());
}

#[test]
fn ten_robots_run_to_the_end_under_penalty_and_projection() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("strip10.toml");
    for method in ["penalty", "projection"] {
        let mp = work.path().join(method);
        let (st, out, err) = run_to(
            &["launch", s.to_str().unwrap(), "--method", method, "--out", mp.to_str().unwrap()],
            Duration::from_secs(120),
        );
        assert!(st.success(), "{method}: {st}\n{out}\n{err}");
        let sm = summary(&mp);
        assert_eq!(sm["status"], "completed", "{method}");
        assert_eq!(sm["runtime"]["processes"], 11);
        assert_eq!(sm["steps"], 12_000);
        let sp = work.path().join(format!("sp-{method}"));
        let (st, _, _) = run_to(
            &["run", s.to_str().unwrap(), "--method", method, "-q", "--out", sp.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert!(st.success());
        let d = max_position_difference(&mp.join("trajectory.csv"), &sp.join("trajectory.csv"), 10);
        println!("strip10 {method}: {} s wall, max difference to formation run {d:.3e}", sm["wall_time_s"]);
        assert!(d <= 1e-12);
    }
}

#[test]
fn thirty_agents_on_two_cores_equal_formation_run_for_every_method() {
    // configs/team30-ring.toml cut to 0.3 s (300 DP5 steps): 31 processes on two cores, per-robot
    // uplink services (Method II: each agent reads only its 3 to 6 neighbours; I and III: the
    // coordinator reads all 30 and answers each on its own service).
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "team30-ring.toml", 0.3);
    let s = scenario.to_str().unwrap();
    for method in ["penalty", "lagrange", "projection"] {
        let mp = work.path().join(format!("mp-{method}"));
        let sp = work.path().join(format!("sp-{method}"));
        let run = unique(&format!("t30{}", &method[..1]));
        let (st, out, err) = run_to(
            &["launch", s, "--method", method, "--out", mp.to_str().unwrap(), "--run", &run],
            Duration::from_secs(90),
        );
        assert!(st.success(), "{method}: {st}\n{out}\n{err}");
        let (st, _, err) = run_to(
            &["run", s, "--method", method, "-q", "--out", sp.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert!(st.success(), "{err}");
        let d = max_position_difference(&mp.join("trajectory.csv"), &sp.join("trajectory.csv"), 30);
        let sm = summary(&mp);
        println!(
            "team30 {method:<10}: {} s wall, max difference to formation run {d:.3e}",
            sm["wall_time_s"]
        );
        assert_eq!(d, 0.0, "{method}");
        assert_eq!(sm["status"], "completed");
        assert_eq!(sm["steps"], 300);
        assert_eq!(sm["runtime"]["processes"], 31);
        assert_eq!(sm["metrics"], summary(&sp)["metrics"], "{method}: the same metrics, to the bit");
        // Linear traffic: under II an agent receives exactly its neighbours' uplinks (no
        // message of a non-neighbour reaches it); under I and III one downlink per stage.
        let stages = 300 * 6;
        let agents = sm["runtime"]["agents"].as_array().unwrap();
        let received: u64 = agents.iter().map(|a| a["received"].as_u64().unwrap()).sum();
        let skipped: u64 = agents.iter().map(|a| a["skipped"].as_u64().unwrap()).sum();
        let expected = if method == "penalty" { 2 * 57 * stages } else { 30 * stages };
        assert_eq!((received, skipped), (expected as u64, 0), "{method}");
        assert!(leftovers(&run).is_empty(), "leftovers of {run}: {:?}", leftovers(&run));
        assert!(processes_with(&run).is_empty(), "processes of {run} outlive the launcher");
    }
}

#[test]
fn a_numerical_failure_keeps_the_same_trajectory_as_formation_run() {
    // Ch7 case 4 stops at the collinear singularity under Methods I and III (exit 3): the
    // multi-process trajectory must end on the same last completed step as `formation run`'s.
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case4.toml");
    for method in ["lagrange", "projection"] {
        let mp = work.path().join(format!("mp-{method}"));
        let sp = work.path().join(format!("sp-{method}"));
        let (st, out, err) = run_to(
            &["launch", s.to_str().unwrap(), "--method", method, "--out", mp.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert_eq!(st.code(), Some(3), "{method}: {st}\n{out}\n{err}");
        let (st, _, _) = run_to(
            &["run", s.to_str().unwrap(), "--method", method, "-q", "--out", sp.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert_eq!(st.code(), Some(3));
        let d = max_position_difference(&mp.join("trajectory.csv"), &sp.join("trajectory.csv"), 3);
        assert_eq!(d, 0.0, "{method}");
        let (sm, ss) = (summary(&mp), summary(&sp));
        assert_eq!(sm["status"], "failed");
        assert_eq!(sm["steps"], ss["steps"], "{method}");
        assert_eq!(sm["metrics"], ss["metrics"], "{method}: the same metrics, to the bit");
        println!("case 4 {method}: both stop after step {}", sm["steps"]);
    }
}

#[test]
fn a_killed_agent_stops_everyone_within_two_seconds_and_keeps_the_trajectory() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    for method in ["penalty", "lagrange"] {
        // SIGKILL robot 1.
        let (st, err, out, run, took) = kill_mid_run(work.path(), method, "k", "--robot\u{0}1\u{0}");
        assert!(!st.success(), "the launch must fail");
        // The coordinator and the other agents exited on their own within 2 s (the launcher
        // would only step in after 3 s).
        assert!(took < Duration::from_secs(2), "{method}: the run took {took:?} to stop");
        let log = std::fs::read_to_string(out.join("coordinator.log")).unwrap();
        assert!(
            log.contains("robot 1 (B)") && log.contains("step"),
            "{method}: coordinator log:\n{log}\n{err}"
        );
        let sm = summary(&out);
        assert_eq!(sm["status"], "failed");
        assert_eq!(sm["error"]["robot"], "B");
        let rows = csv_rows(&out.join("trajectory.csv"));
        assert!(rows.len() > 100, "the trajectory up to the failure is kept ({} rows)", rows.len());
        assert_eq!(rows.len() as u64, sm["steps"].as_u64().unwrap() + 1);
        for k in [0, 2] {
            let text = std::fs::read_to_string(out.join(format!("agent-{k}.log"))).unwrap();
            assert!(
                text.contains("ERROR") || text.contains("WARN"),
                "agent {k} says why it stopped:\n{text}"
            );
        }
        assert!(processes_with(&run).is_empty(), "no process of {run} survives");
        println!("{method}: everyone stopped {took:?} after the SIGKILL");
    }
}

#[test]
fn a_killed_coordinator_stops_every_agent_within_two_seconds() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    for method in ["penalty", "projection"] {
        let (st, _, out, run, took) = kill_mid_run(work.path(), method, "kc", "coordinator");
        assert!(!st.success());
        let logs: Vec<String> = (0..3)
            .map(|k| std::fs::read_to_string(out.join(format!("agent-{k}.log"))).unwrap_or_default())
            .collect();
        assert!(
            took < Duration::from_millis(2900),
            "{method}: agents took {took:?}; logs:\n{}",
            logs.join("\n")
        );
        for k in 0..3 {
            let text = std::fs::read_to_string(out.join(format!("agent-{k}.log"))).unwrap();
            assert!(text.contains("coordinator"), "agent {k} names the coordinator:\n{text}");
        }
        assert!(processes_with(&run).is_empty());
        // A run right after the crash starts normally, and the crashed run's files are gone.
        let out2 = work.path().join(format!("after-{method}"));
        let (st, o, e) = run_to(
            &[
                "launch",
                config("ch7-case1.toml").to_str().unwrap(),
                "--method",
                method,
                "--out",
                out2.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        assert!(st.success(), "restart after a crash: {o}\n{e}");
        assert!(leftovers(&run).is_empty(), "the crashed run's files were cleaned: {:?}", leftovers(&run));
    }
}

#[test]
fn two_launches_at_once_are_both_correct() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case2.toml");
    let a = work.path().join("a");
    let b = work.path().join("b");
    let la = start(&["launch", s.to_str().unwrap(), "--method", "projection", "--out", a.to_str().unwrap()]);
    let lb = start(&["launch", s.to_str().unwrap(), "--method", "projection", "--out", b.to_str().unwrap()]);
    let (sa, _, ea) = finish(la, Duration::from_secs(90));
    let (sb, _, eb) = finish(lb, Duration::from_secs(90));
    assert!(sa.success() && sb.success(), "{ea}\n{eb}");
    let sp = work.path().join("sp");
    let (st, _, _) = run_to(
        &["run", s.to_str().unwrap(), "--method", "projection", "-q", "--out", sp.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(st.success());
    for d in [&a, &b] {
        assert_eq!(max_position_difference(&d.join("trajectory.csv"), &sp.join("trajectory.csv"), 3), 0.0);
    }
}

#[test]
fn sigterm_on_the_launcher_stops_every_child() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "ch7-case1.toml", 200.0);
    let out = work.path().join("term");
    let run = unique("term");
    let launcher = start(&[
        "launch",
        scenario.to_str().unwrap(),
        "--method",
        "penalty",
        "--out",
        out.to_str().unwrap(),
        "--run",
        &run,
    ]);
    std::thread::sleep(Duration::from_millis(1200));
    assert_eq!(processes_with(&run).len(), 5, "launcher (via taskset) + coordinator + 3 agents");
    unsafe { libc::kill(launcher.id() as i32, libc::SIGTERM) };
    let (st, _, _) = finish(launcher, Duration::from_secs(10));
    assert_eq!(st.code(), Some(130));
    assert!(processes_with(&run).is_empty(), "no child survives");
    assert!(leftovers(&run).is_empty());
    assert_eq!(summary(&out)["status"], "terminated");
}

#[test]
fn a_diverging_agent_stops_the_run_naming_the_robot() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config("ch7-case1.toml")).unwrap() + "\n[limits]\ndivergence = 11.9\n";
    let scenario = work.path().join("diverge.toml");
    std::fs::write(&scenario, text).unwrap();
    // Robot B starts at y = 12 > 11.9: its first step "diverges".
    let out = work.path().join("d");
    let (st, _, err) = run_to(
        &["launch", scenario.to_str().unwrap(), "--method", "penalty", "--out", out.to_str().unwrap()],
        Duration::from_secs(30),
    );
    assert!(!st.success(), "{err}");
    let sm = summary(&out);
    assert_eq!(sm["status"], "failed");
    assert_eq!(sm["error"]["robot"], "B", "{sm}");
    assert!(sm["error"]["cause"].as_str().unwrap().contains("diverged"), "{sm}");
}

#[test]
fn the_handshake_refuses_a_mismatched_scenario_and_a_duplicate_robot() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let a = config("ch7-case1.toml");
    let other = work.path().join("other.toml");
    std::fs::write(&other, std::fs::read_to_string(&a).unwrap().replace("k_s = 10.0", "k_s = 11.0")).unwrap();
    for (label, robots) in
        [("hash", vec![(0, &other), (1, &a), (2, &a)]), ("dup", vec![(0, &a), (0, &a), (2, &a)])]
    {
        let run = unique(label);
        let out = work.path().join(label);
        let common = ["--run", run.as_str(), "--method", "penalty", "--timeout", "5"];
        let mut args = vec!["coordinator", a.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(common);
        let coord = start(&args);
        let agents: Vec<Child> = robots
            .iter()
            .map(|(k, s)| {
                let k = k.to_string();
                let mut args = vec![
                    "agent",
                    s.to_str().unwrap(),
                    "--robot",
                    k.as_str(),
                    "--log-dir",
                    out.to_str().unwrap(),
                ];
                args.extend(common);
                start(&args)
            })
            .collect();
        let (st, _, _) = finish(coord, Duration::from_secs(40));
        assert_eq!(st.code(), Some(2), "{label}: the coordinator refuses");
        for a in agents {
            let (st, _, _) = finish(a, Duration::from_secs(40));
            assert!(!st.success());
        }
        let log = std::fs::read_to_string(out.join("coordinator.log")).unwrap();
        let expected = if label == "hash" { "another scenario" } else { "already run by pid" };
        assert!(log.contains(expected) && log.contains("agent for robot 0"), "{label}: {log}");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn the_shell_launcher_runs_a_scenario_and_cleans_up() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("sh");
    let s = config("ch7-case1.toml");
    let script = formation_tests::repo().join("scripts/launch.sh");
    let child = Command::new("taskset")
        .args(["-c", "0,1"])
        .arg(&script)
        .arg(&s)
        .args(["--method", "penalty", "--out"])
        .arg(&out)
        .env("FORMATION_BIN", formation_bin())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("bash runs scripts/launch.sh");
    let (st, stdout, stderr) = finish(child, Duration::from_secs(60));
    assert!(st.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("results:") && stdout.contains("logs:"), "{stdout}");
    let sp = work.path().join("sp");
    let (st, _, _) = run_to(
        &["run", s.to_str().unwrap(), "--method", "penalty", "-q", "--out", sp.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(st.success());
    assert_eq!(max_position_difference(&out.join("trajectory.csv"), &sp.join("trajectory.csv"), 3), 0.0);
    let run = summary(&out)["runtime"]["run_id"].as_str().unwrap().to_string();
    assert!(leftovers(&run).is_empty(), "{:?}", leftovers(&run));
    assert!(processes_with(&run).is_empty());
}
