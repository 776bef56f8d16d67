//! `formation launch --clock realtime`: every robot on CLOCK_MONOTONIC in its own process.
//! These run on a loaded two-core machine, so they assert only what load cannot break: no
//! wall-clock limits, every wait bounded, bands chosen from measurements with margin.

#![allow(unsafe_code)] // libc::kill of the processes the tests started

use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

// One real-time run at a time (`serial`): each is a team of processes sleeping to its
// deadlines, and two teams on two cores would measure each other.
use formation_tests::{
    centroid, ch7_case2_with as variant, csv_rows, finish, leftovers, processes_with, run_to, serial, start,
    summary, unique, LAGRANGE_BAND, PENALTY_BAND, REALTIME_AGREE,
};

fn launch(path: &Path, method: &str, out: &Path, run: &str) -> Child {
    start(&[
        "launch",
        path.to_str().unwrap(),
        "--clock",
        "realtime",
        "--method",
        method,
        "--out",
        out.to_str().unwrap(),
        "--run",
        run,
        "--quiet",
    ])
}

/// Generous bound on a run of `t_final` simulated seconds in real time.
fn bound(t_final: f64) -> Duration {
    Duration::from_secs_f64(t_final + 120.0)
}

/// The pid of agent `k` of `run`, waiting up to 20 s.
fn agent_pid(run: &str, k: usize) -> i32 {
    let needle = format!("--robot\u{0}{k}\u{0}");
    let t0 = Instant::now();
    loop {
        let found = processes_with(&needle).into_iter().find(|&p| {
            let cmd = std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default();
            String::from_utf8_lossy(&cmd).contains(run)
        });
        if let Some(p) = found {
            return p as i32;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "no agent {k} of {run}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits (at most 60 s) until `log` contains `text`.
fn wait_for_log(log: &Path, text: &str) {
    let t0 = Instant::now();
    while !std::fs::read_to_string(log).unwrap_or_default().contains(text) {
        assert!(t0.elapsed() < Duration::from_secs(60), "{} never said {text:?}", log.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: a plain syscall on a child of this test's launch.
    unsafe { libc::kill(pid, sig) };
}

/// The centroid of every robot in a trajectory row (3 robots).
fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn check_clean(run: &str) {
    assert!(processes_with(run).is_empty(), "a process of {run} survived");
    assert!(leftovers(run).is_empty(), "files of {run} left: {:?}", leftovers(run));
}

/// (a) A real-time run and the sampled model of the same scenario, periods and network agree:
/// under Method II (agent to agent) and Method I (through the coordinator), the maximum
/// formation error and the final centroid of two real-time runs stay within a band of the
/// sampled run's. Bands: see the constants below.
#[test]
fn realtime_agrees_with_the_sampled_model() {
    let _s = serial();
    let dir = tempfile::tempdir().unwrap();
    let path = variant(dir.path(), "agree", None, REALTIME_AGREE);
    for (method, (ratio_band, centroid_band)) in [("penalty", PENALTY_BAND), ("lagrange", LAGRANGE_BAND)] {
        let sampled = dir.path().join(format!("{method}-sampled"));
        let (st, _, err) = run_to(
            &[
                "run",
                path.to_str().unwrap(),
                "--clock",
                "sampled",
                "-q",
                "--method",
                method,
                "--out",
                sampled.to_str().unwrap(),
            ],
            Duration::from_secs(300),
        );
        assert!(st.success(), "{method} sampled: {err}");
        let s = summary(&sampled);
        let e_s = s["metrics"]["formation_error_max"].as_f64().unwrap();
        let rows = csv_rows(&sampled.join("trajectory.csv"));
        let c_s = centroid(rows.last().unwrap());
        for k in 0..2 {
            let run = unique(&format!("agree{k}"));
            let out = dir.path().join(format!("{method}-rt{k}"));
            let (st, _, err) = finish(launch(&path, method, &out, &run), bound(8.0));
            assert!(st.success(), "{method} real time {k}: {err}");
            let r = summary(&out);
            assert_eq!(r["form"], "realtime", "{r}");
            assert_eq!(r["comm"]["clock"], "realtime");
            let e_r = r["metrics"]["formation_error_max"].as_f64().unwrap();
            let rows_r = csv_rows(&out.join("trajectory.csv"));
            assert_eq!(rows_r.len(), rows.len(), "{method}: resampled on the output grid, every row");
            let c_r = centroid(rows_r.last().unwrap());
            eprintln!(
                "{method} run {k}: formation error max {e_r:.4e} (sampled {e_s:.4e}, ratio {:.3}), final centroid {:.4} from the sampled one, misses {}",
                e_r / e_s,
                dist(c_r, c_s),
                r["comm"]["robots"].as_array().unwrap().iter().map(|x| x["deadline_misses"].as_u64().unwrap()).sum::<u64>()
            );
            let ratio = e_r / e_s;
            assert!(
                ratio < ratio_band && ratio > 1.0 / ratio_band,
                "{method} run {k}: formation error max {e_r} vs sampled {e_s}: ratio {ratio} outside the band"
            );
            assert!(
                dist(c_r, c_s) < centroid_band,
                "{method} run {k}: final centroid {c_r:?} vs the sampled {c_s:?}: more than {centroid_band} m apart"
            );
            check_clean(&run);
        }
    }
}

/// (b) A paused robot (SIGSTOP) makes its neighbours' data of it stale: they brake (and log it),
/// and resume when it continues (SIGCONT) before it is taken for dead.
#[test]
fn a_paused_robot_makes_its_neighbours_brake_and_resume() {
    let _s = serial();
    let dir = tempfile::tempdir().unwrap();
    // Stale after 2 s of silence, dead after 4 s; the pause lasts 2.6 s, so a loaded machine
    // has 1.4 s to deliver the SIGCONT and let the robot speak again.
    let path =
        variant(dir.path(), "stale", Some(8.0), "[control]\nperiod = 0.002\n\n[network]\nmax_age = 2.0\n");
    let run = unique("stale");
    let out = dir.path().join("out");
    let child = launch(&path, "penalty", &out, &run);
    wait_for_log(&out.join("agent-1.log"), "real-time loop starting");
    std::thread::sleep(Duration::from_millis(1500));
    let pid = agent_pid(&run, 1);
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(2600));
    signal(pid, libc::SIGCONT);
    let (st, _, err) = finish(child, bound(8.0));
    let s = summary(&out);
    assert!(st.success(), "the run completes after the pause: {err}\n{s}");
    let robots = s["comm"]["robots"].as_array().unwrap();
    for k in [0, 2] {
        let r = &robots[k];
        assert!(r["stale_episodes"].as_u64().unwrap() >= 1, "robot {k} went stale: {r}");
        assert!(r["stale_s"].as_f64().unwrap() > 0.0, "{r}");
    }
    let log = std::fs::read_to_string(out.join("agent-0.log")).unwrap();
    assert!(log.contains("braking"), "A logs the safe action:\n{log}");
    assert!(log.contains("resuming"), "A logs the resumption:\n{log}");
    check_clean(&run);
}

/// (c) A robot killed mid-run: the others take it for dead after 2 × max_age, brake to rest,
/// and the run ends failed naming it; every process exits and nothing is left in /dev/shm.
#[test]
fn a_killed_robot_ends_the_run_failed_naming_it_with_the_others_at_rest() {
    let _s = serial();
    let dir = tempfile::tempdir().unwrap();
    let path =
        variant(dir.path(), "dead", Some(20.0), "[control]\nperiod = 0.002\n\n[network]\nmax_age = 0.5\n");
    for method in ["penalty", "projection"] {
        let run = unique("dead");
        let out = dir.path().join(method);
        let child = launch(&path, method, &out, &run);
        wait_for_log(&out.join("agent-2.log"), "real-time loop starting");
        std::thread::sleep(Duration::from_millis(1500));
        signal(agent_pid(&run, 2), libc::SIGKILL);
        let (st, _, err) = finish(child, bound(20.0));
        assert_eq!(st.code(), Some(4), "{method}: {err}");
        let s = summary(&out);
        assert_eq!(s["status"], "failed", "{method}: {s}");
        assert_eq!(s["error"]["robot"], "C", "{method}: names the dead robot: {s}");
        let msg = s["error"]["message"].as_str().unwrap();
        assert!(msg.contains("came to rest"), "{method}: {msg}");
        let rows = csv_rows(&out.join("trajectory.csv"));
        let last = rows.last().unwrap();
        // The coordinator ends the run once every survivor's newest record is slower than
        // 1 mm/s; the last row (resampled a little earlier, Method II's spring still ringing
        // under the brake) is at rest to 1 cm/s, against about 1 m/s before the kill.
        for r in 0..2 {
            let v = last[3 + 4 * r].hypot(last[4 + 4 * r]);
            assert!(v < 1e-2, "{method}: robot {r} still moves at {v} m/s in the last row");
        }
        assert!(last[0] < 20.0, "{method}: the run ended before t_final");
        check_clean(&run);
    }
}

/// (d) `formation steer` moves the target of a running run: the trajectory's target columns
/// change to it and the team's centroid moves towards it.
#[test]
fn steering_moves_the_target_and_the_team_follows() {
    let _s = serial();
    let dir = tempfile::tempdir().unwrap();
    let path =
        variant(dir.path(), "steer", Some(10.0), "[control]\nperiod = 0.002\n\n[network]\nmax_age = 1.0\n");
    let run = unique("steer");
    let out = dir.path().join("out");
    let child = launch(&path, "lagrange", &out, &run);
    wait_for_log(&out.join("agent-0.log"), "real-time loop starting");
    std::thread::sleep(Duration::from_millis(2000));
    let (st, so, se) =
        run_to(&["steer", out.to_str().unwrap(), "--target", "-3,-1"], Duration::from_secs(30));
    assert!(st.success(), "steer: {so}{se}");
    let (st, _, err) = finish(child, bound(10.0));
    assert!(st.success(), "{err}");
    let text = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let tx = header.iter().position(|&h| h == "target.x").expect("a target.x column");
    let rows = csv_rows(&out.join("trajectory.csv"));
    assert_eq!((rows[0][tx], rows[0][tx + 1]), (2.5, 2.5), "the scenario's target first");
    let k = rows.iter().position(|r| r[tx] == -3.0 && r[tx + 1] == -1.0).expect("the steered target appears");
    assert!(rows[k..].iter().all(|r| r[tx] == -3.0), "and stays");
    let new = [-3.0, -1.0];
    let (before, after) = (dist(centroid(&rows[k]), new), dist(centroid(rows.last().unwrap()), new));
    assert!(after < 0.5 * before, "the centroid moves towards the new target: {before} → {after}");
    let s = summary(&out);
    assert!(s["comm"]["events"].to_string().contains("target moved"), "{s}");
    assert!(!out.join(format!("{run}.secret")).exists(), "the secret is removed with the run");
    check_clean(&run);
}

/// A steer request for a folder without a running real-time run is refused, naming why.
#[test]
fn steering_a_folder_without_a_run_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (st, _, err) =
        run_to(&["steer", dir.path().to_str().unwrap(), "--target", "1,2"], Duration::from_secs(30));
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("no <run id>.secret"), "{err}");
    let (st, _, err) =
        run_to(&["steer", dir.path().to_str().unwrap(), "--target", "1"], Duration::from_secs(30));
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("x,y"), "{err}");
}
