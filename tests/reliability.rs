//! The runtime when things go wrong (one test per finding of the reliability review): pauses
//! that resume to the same bytes, stuck and dead peers named within the timeout, the output kept
//! when the coordinator dies, forged and duplicate participants ignored, private run files, a
//! full /dev/shm refused up front, SIGTERM in the handshake, and bounded inputs. Every process is
//! pinned to two cores (`taskset -c 0,1`); every test bounds its waits and kills what it started.
#![allow(unsafe_code)] // libc::kill of the processes the tests started

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use formation_tests::{
    config, finish, formation_bin, leftovers, long_scenario, pid_of, processes_with, run_to, serial, signal,
    start, summary, unique, wait_rows,
};

fn agent(k: usize) -> String {
    format!("--robot\u{0}{k}\u{0}")
}

/// Launches `scenario` under `method` as run `run` into `out`, with extra arguments.
fn launch(scenario: &Path, method: &str, out: &Path, run: &str, extra: &[&str]) -> Child {
    let mut args = vec![
        "launch",
        scenario.to_str().unwrap(),
        "--method",
        method,
        "--out",
        out.to_str().unwrap(),
        "--run",
        run,
        "--quiet",
    ];
    args.extend(extra);
    start(&args)
}

/// `formation run` of `scenario` under `method` into `out`.
fn reference(scenario: &Path, method: &str, out: &Path) -> String {
    let (st, _, err) = run_to(
        &["run", scenario.to_str().unwrap(), "--method", method, "-q", "--out", out.to_str().unwrap()],
        Duration::from_secs(300),
    );
    assert!(st.success(), "{err}");
    std::fs::read_to_string(out.join("trajectory.csv")).unwrap()
}

/// Every line of a trajectory has the header's number of cells, each a number.
fn whole_rows(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.is_empty() || text.ends_with('\n'), "{} ends mid-line", path.display());
    let mut lines = text.lines();
    let cols = lines.next().expect("a header").split(',').count();
    let mut n = 0;
    for (i, l) in lines.enumerate() {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), cols, "{} line {}: {l:?}", path.display(), i + 2);
        for c in cells {
            assert!(c.is_empty() || c.parse::<f64>().is_ok(), "{} line {}: {c:?}", path.display(), i + 2);
        }
        n += 1;
    }
    n
}

/// Item 1 and flow control: a paused coordinator (0.25, 1 and 5 s) or a paused agent, under
/// every method, resumes to a completed run identical to `formation run`, byte for byte.
#[test]
fn paused_processes_resume_to_the_bytes_of_formation_run() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    // 20 000 steps: long enough that the pause falls mid-run on any machine. The free method
    // runs a team without [formation] (chapter 5 case 5).
    let formation = long_scenario(work.path(), "ch7-case1.toml", 20.0);
    // Free agents never wait for each other: 200 000 steps, so the run outlasts the pause.
    let free = long_scenario(work.path(), "ch5-case5.toml", 200.0);
    let cases: [(&str, String, f64); 8] = [
        ("penalty", "coordinator".into(), 0.25),
        ("penalty", "coordinator".into(), 1.0),
        ("penalty", "coordinator".into(), 5.0),
        ("free", "coordinator".into(), 1.0),
        ("lagrange", "coordinator".into(), 1.0),
        ("projection", "coordinator".into(), 0.25),
        ("penalty", agent(1), 1.0),
        ("projection", agent(0), 1.0),
    ];
    let mut refs = std::collections::HashMap::new();
    for (i, (method, victim, pause)) in cases.iter().enumerate() {
        let scenario = if *method == "free" { &free } else { &formation };
        let expected = refs
            .entry(*method)
            .or_insert_with(|| reference(scenario, method, &work.path().join(format!("ref-{method}"))))
            .clone();
        let out = work.path().join(format!("pause-{i}"));
        let run = unique(&format!("pz{i}"));
        let mut launcher = launch(scenario, method, &out, &run, &[]);
        let pid = pid_of(&run, victim);
        wait_rows(&out, 2, Duration::from_secs(120));
        signal(pid, libc::SIGSTOP);
        std::thread::sleep(Duration::from_secs_f64(*pause));
        let mid_run = launcher.try_wait().unwrap().is_none();
        signal(pid, libc::SIGCONT);
        let (st, _, err) = finish(launcher, Duration::from_secs(300));
        assert!(st.success(), "{method}, {victim:?} paused {pause} s: {st:?}\n{err}");
        assert!(mid_run, "the run was still going during the pause");
        let got = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert!(
            got == expected,
            "{method}, {victim:?} paused {pause} s: trajectory differs from formation run"
        );
        assert_eq!(summary(&out)["status"], "completed");
        println!("{method}: {} paused {pause} s, identical", victim.replace('\u{0}', " "));
    }
}

/// Items 2 and 3: a SIGSTOPped agent (alive, silent) is reported stuck under every method,
/// naming robot B (not A), within --timeout + 1 s of its stop.
#[test]
fn a_stopped_agent_is_named_stuck_within_the_timeout() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    // The free method runs a team without [formation] (chapter 5 case 5).
    let free = long_scenario(work.path(), "ch5-case5.toml", 200.0);
    let formation = long_scenario(work.path(), "ch7-case1.toml", 200.0);
    let timeout = 2.0;
    for method in ["free", "penalty", "lagrange", "projection"] {
        let scenario = if method == "free" { &free } else { &formation };
        let out = work.path().join(format!("stop-{method}"));
        let run = unique(&format!("st{}", &method[..1]));
        let launcher = launch(scenario, method, &out, &run, &["--timeout", "2"]);
        let pid = pid_of(&run, &agent(1));
        std::thread::sleep(Duration::from_millis(1500));
        signal(pid, libc::SIGSTOP);
        let stopped = Instant::now();
        // The report is summary.json (the coordinator writes it once it has decided).
        while !out.join("summary.json").exists() && stopped.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(5));
        }
        let took = stopped.elapsed();
        let (st, _, err) = finish(launcher, Duration::from_secs(60));
        signal(pid, libc::SIGCONT);
        assert_eq!(st.code(), Some(4), "{method}: {err}");
        let sm = summary(&out);
        assert_eq!(sm["status"], "failed", "{method}: {sm}");
        assert_eq!(sm["error"]["robot"], "B", "{method}: {sm}");
        let msg = sm["error"]["message"].as_str().unwrap_or_default().to_owned();
        assert!(msg.contains("stuck") && msg.contains("robot 1 (B)"), "{method}: {msg}");
        assert!(
            took.as_secs_f64() < timeout + 1.0,
            "{method}: the stuck agent was reported {took:?} after its stop (timeout {timeout} s)"
        );
        assert!(processes_with(&run).is_empty(), "{method}: nothing of {run} survives");
        whole_rows(&out.join("trajectory.csv"));
        println!("{method}: robot B stopped, run ended {took:?} later naming it");
    }
}

/// Item 4: the coordinator SIGKILLed mid-run: the launcher exits 4 (a documented status),
/// writes summary.json, keeps whole rows, and `formation plot` draws the result.
#[test]
fn a_killed_coordinator_leaves_a_summary_and_whole_rows() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "ch7-case1.toml", 200.0);
    for method in ["penalty", "lagrange"] {
        let out = work.path().join(format!("kc-{method}"));
        let run = unique(&format!("kc{}", &method[..1]));
        let launcher = launch(&scenario, method, &out, &run, &[]);
        let pid = pid_of(&run, "coordinator");
        // Mid-run: once rows are being written (a loaded machine may take seconds to start).
        wait_rows(&out, 200, Duration::from_secs(120));
        signal(pid, libc::SIGKILL);
        let (st, _, err) = finish(launcher, Duration::from_secs(30));
        assert_eq!(st.code(), Some(4), "{method}: {err}");
        let sm = summary(&out);
        assert_eq!(sm["status"], "failed", "{sm}");
        assert!(sm["error"]["message"].as_str().unwrap().contains("coordinator"), "{sm}");
        let rows = whole_rows(&out.join("trajectory.csv"));
        assert!(rows > 10, "{method}: {rows} rows kept");
        assert_eq!(sm["steps"].as_u64().unwrap() + 1, rows as u64, "{sm}");
        let (st, _, err) = run_to(&["plot", out.to_str().unwrap()], Duration::from_secs(120));
        assert!(st.success(), "{method}: plot of the kept trajectory: {err}");
        assert!(processes_with(&run).is_empty());
        assert!(leftovers(&run).is_empty(), "{:?}", leftovers(&run));
    }
}

/// Item 5: a process of the same user without the run's secret publishes forged statuses
/// (`Failed` for robot 1 and for robot 5 of a 3-robot run), garbage and truncated frames on
/// every channel an agent may write: all ignored, the run completes identical to `formation run`.
#[test]
fn forged_frames_are_ignored_and_cannot_stop_or_crash_a_run() {
    use formation_link::ids::{Member, Role, RunId};
    use formation_link::protocol::agent_to_coordinator::Status;
    use formation_link::protocol::wire::Codec;
    use formation_link::secret::RunSecret;
    use formation_link::transport::{AgentPlan, Transport};

    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "ch7-case1.toml", 15.0);
    for method in ["penalty", "projection"] {
        let expected = reference(&scenario, method, &work.path().join(format!("ref-{method}")));
        let out = work.path().join(format!("forge-{method}"));
        let run = unique(&format!("fg{}", &method[..1]));
        let launcher = launch(&scenario, method, &out, &run, &[]);
        pid_of(&run, &agent(2));
        wait_rows(&out, 2, Duration::from_secs(120));
        let run_id = RunId::new(&run).unwrap();
        let wrong = RunSecret::from_bytes([7; 32]);
        let plan = AgentPlan {
            robot: 1,
            neighbours: if method == "penalty" { vec![0, 2] } else { vec![] },
            downlink: method != "penalty",
            degrees: vec![2, 2, 2],
        };
        let me = Member::new(Role::Agent(1)).unwrap();
        let sent = formation_ipc::Iceoryx2
            .agent(&run_id, me, &plan, |link| {
                let mut n = 0;
                let mut frame = Vec::new();
                for (sender, robot) in [(1u32, 1u32), (5, 5), (1, 5)] {
                    let codec = Codec::new(run_id.tag(), &wrong, sender, me.instance);
                    let forged = Status::Failed { robot, step: 3, t: 0.003, cause: "forged".into() };
                    codec.status(1, &forged, &mut frame).unwrap();
                    for _ in 0..20 {
                        n += usize::from(link.send_status(&frame).is_ok());
                        n += usize::from(link.send_up(&frame).is_ok());
                        n += usize::from(link.send_record(&frame).is_ok());
                    }
                    // Truncations and garbage of every length up to the frame's.
                    for len in (0..frame.len()).step_by(7) {
                        let _ = link.send_status(&frame[..len]);
                        let _ = link.send_record(&frame[..len]);
                    }
                    let garbage: Vec<u8> = (0..200u32).map(|i| (i * 37 + sender) as u8).collect();
                    let _ = link.send_up(&garbage);
                    let _ = link.send_record(&garbage);
                    let _ = link.send_status(&garbage);
                }
                n
            })
            .unwrap_or(0);
        let (st, _, err) = finish(launcher, Duration::from_secs(300));
        assert!(st.success(), "{method}: the forged frames stopped the run: {st:?}\n{err}");
        let got = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert!(got == expected, "{method}: the trajectory differs from formation run");
        let log = std::fs::read_to_string(out.join("coordinator.log")).unwrap();
        assert!(!log.contains("panicked"), "{log}");
        println!("{method}: {sent} forged frames published, run completed identical");
    }
}

/// Hand-started roles (secret in the run folder): coordinator and three agents.
fn hand_started(scenario: &Path, out: &Path, run: &str, method: &str) -> (Child, Vec<Child>) {
    let common = ["--run", run, "--method", method, "--timeout", "3"];
    let mut args = vec!["coordinator", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(common);
    let coord = start(&args);
    let agents = (0..3)
        .map(|k| {
            let k = k.to_string();
            let mut args =
                vec!["agent", scenario.to_str().unwrap(), "--robot", &k, "--log-dir", out.to_str().unwrap()];
            args.extend(common);
            start(&args)
        })
        .collect();
    (coord, agents)
}

/// Item 6: an agent for robot 0 started into a running run (with the run's secret, even) is
/// refused and logged; it cannot mask the real agent 0, whose death is then named.
#[test]
fn a_late_duplicate_agent_is_refused_and_cannot_mask_the_real_one() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "ch7-case1.toml", 200.0);
    let out = work.path().join("late");
    let run = unique("late");
    let (coord, agents) = hand_started(&scenario, &out, &run, "penalty");
    let real0 = pid_of(&run, &agent(0));
    std::thread::sleep(Duration::from_millis(1500));
    let late_logs = work.path().join("late-logs");
    std::fs::create_dir_all(&late_logs).unwrap();
    let secret = out.join(format!("{run}.secret"));
    let late = start(&[
        "agent",
        scenario.to_str().unwrap(),
        "--robot",
        "0",
        "--run",
        &run,
        "--method",
        "penalty",
        "--timeout",
        "3",
        "--log-dir",
        late_logs.to_str().unwrap(),
        "--secret-file",
        secret.to_str().unwrap(),
    ]);
    let (st, _, err) = finish(late, Duration::from_secs(30));
    assert!(!st.success(), "the late agent must be refused: {err}");
    let log = std::fs::read_to_string(out.join("coordinator.log")).unwrap();
    assert!(log.contains("refused a late agent"), "{log}");
    // The run goes on; now the real agent 0 dies.
    signal(real0, libc::SIGKILL);
    let (st, _, _) = finish(coord, Duration::from_secs(30));
    assert_eq!(st.code(), Some(4));
    for a in agents {
        finish(a, Duration::from_secs(30));
    }
    let sm = summary(&out);
    assert_eq!(sm["error"]["robot"], "A", "the real agent 0's death is named: {sm}");
    assert!(processes_with(&run).is_empty());
}

/// Item 7: no file of a run is readable or writable by other users, and user `nobody` cannot
/// write into any of them.
#[test]
fn run_files_are_private_to_their_owner() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let scenario = long_scenario(work.path(), "ch7-case1.toml", 30.0);
    let out = work.path().join("modes");
    let run = unique("modes");
    let launcher = launch(&scenario, "penalty", &out, &run, &[]);
    let coordinator = pid_of(&run, "coordinator");
    // Mid-run (rows are being written, so every process has joined and restricted its files),
    // held there: the coordinator paused, the agents wait for it at the end of their record
    // window.
    wait_rows(&out, 2, Duration::from_secs(120));
    signal(coordinator, libc::SIGSTOP);
    let files = leftovers(&run);
    let can_switch =
        Command::new("runuser").args(["-u", "nobody", "--", "true"]).status().is_ok_and(|s| s.success());
    let (mut regular, mut open_to_others) = (Vec::new(), Vec::new());
    for f in &files {
        use std::os::unix::fs::PermissionsExt;
        let Ok(meta) = std::fs::metadata(f) else { continue }; // removed meanwhile
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            open_to_others.push(format!("{} has mode {mode:o}", f.display()));
        }
        if meta.is_file() {
            regular.push(f.display().to_string());
        }
    }
    // One shell as `nobody` tries each file (opening existing files only: a file removed
    // meanwhile is not created) and names those it could write.
    let written = can_switch.then(|| {
        let script = "for f in \"$@\"; do printf 0123456789abcdef 2>/dev/null | \
             dd of=\"$f\" conv=notrunc,nocreat status=none 2>/dev/null && echo \"$f\"; done";
        let o = Command::new("runuser")
            .args(["-u", "nobody", "--", "sh", "-c", script, "sh"])
            .args(&regular)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    });
    signal(coordinator, libc::SIGCONT);
    assert!(!files.is_empty(), "the run's shared-memory files exist while it runs");
    assert!(open_to_others.is_empty(), "{open_to_others:#?}");
    assert_eq!(written.as_deref().unwrap_or(""), "", "nobody wrote into these files");
    let (st, _, err) = finish(launcher, Duration::from_secs(300));
    assert!(st.success(), "{err}");
    println!(
        "{} files, all private; nobody {}",
        files.len(),
        if can_switch { "refused" } else { "not tried (no runuser)" }
    );
}

/// Runs `script` with `sh -c` in a private mount namespace (where it may mount a small tmpfs);
/// `None` when this machine cannot make one.
fn in_mount_namespace(script: &str) -> Option<(ExitStatus, String)> {
    if !formation_tests::root_or_fail("the full-/dev/shm test (a mount namespace)") {
        return None;
    }
    let probe = Command::new("unshare").args(["--mount", "true"]).status();
    assert!(
        probe.is_ok_and(|s| s.success()),
        "`unshare --mount` fails as root: install util-linux (`apt-get install -y util-linux`)"
    );
    let child = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c", script])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (st, _, err) = finish(child, Duration::from_secs(60));
    Some((st, err))
}

/// Item 8: a /dev/shm too small for the run (64 KiB tmpfs in a private mount namespace) is
/// refused before any process starts, saying what is needed; nothing dies of SIGBUS.
#[test]
fn a_full_dev_shm_is_refused_up_front() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("shm");
    let script = format!(
        "mount -t tmpfs -o size=64k tmpfs /dev/shm && exec taskset -c 0,1 '{}' launch '{}' --method penalty --out '{}' --quiet",
        formation_bin().display(),
        config("ch7-case1.toml").display(),
        out.display()
    );
    let Some((st, err)) = in_mount_namespace(&script) else { return };
    assert_eq!(st.code(), Some(2), "{st:?}: {err}");
    assert!(err.contains("/dev/shm") && err.contains("need"), "{err}");
}

/// Item 9: SIGTERM during the handshake (a coordinator waiting for agents, an agent waiting
/// for its coordinator) ends the process with 130 at once.
#[test]
fn sigterm_during_the_handshake_ends_each_role_with_130() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let s = config("ch7-case1.toml");
    let out = work.path().join("hs");
    for role in ["coordinator", "agent"] {
        let run = unique(&format!("hs{}", &role[..1]));
        let mut args =
            vec![role, s.to_str().unwrap(), "--run", &run, "--method", "penalty", "--timeout", "60"];
        let secret = work.path().join("s.secret");
        formation_link::secret::RunSecret::generate().unwrap().write_file(&secret).unwrap();
        let secret = secret.to_str().unwrap().to_owned();
        if role == "coordinator" {
            args.extend(["--out", out.to_str().unwrap()]);
        } else {
            args.extend(["--robot", "0", "--log-dir", out.to_str().unwrap(), "--secret-file", &secret]);
        }
        let child = start(&args);
        std::thread::sleep(Duration::from_millis(1500));
        let pid = pid_of(&run, role);
        let sent = Instant::now();
        signal(pid, libc::SIGTERM);
        let (st, _, err) = finish(child, Duration::from_secs(10));
        assert_eq!(st.code(), Some(130), "{role}: {err}");
        println!("{role}: exited 130 {:?} after SIGTERM", sent.elapsed());
        let _ = std::fs::remove_file(work.path().join("s.secret"));
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn validate(path: &Path) -> (ExitStatus, String) {
    let (st, _, err) = run_to(&["validate", path.to_str().unwrap()], Duration::from_secs(30));
    (st, err)
}

/// Item 10: inputs without bounds are refused before any work, each naming what and how.
#[test]
fn unbounded_inputs_are_refused_naming_the_field_and_the_fix() {
    let work = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(config("ch7-case1.toml")).unwrap();

    // dt = 1e-300: 10^301 steps.
    let tiny = write(work.path(), "tiny.toml", &base.replace("dt = 0.001", "dt = 1e-300"));
    let (st, err) = validate(&tiny);
    assert_eq!(st.code(), Some(2), "{err}");
    assert!(err.contains("time.dt") && err.contains("max_steps"), "{err}");

    // Not regular files: a device that never ends and a FIFO that blocks.
    let (st, err) = validate(Path::new("/dev/zero"));
    assert_eq!(st.code(), Some(2), "{err}");
    assert!(err.contains("/dev/zero") && err.contains("not a regular file"), "{err}");
    let fifo = work.path().join("fifo.toml");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let (st, err) = validate(&fifo);
    assert_eq!(st.code(), Some(2), "{err}");
    assert!(err.contains("not a regular file"), "{err}");

    // Names that would corrupt the CSV header or a folder name.
    let long = "x".repeat(300);
    for (label, name) in [("comma", "A,B"), ("newline", "A\\nB"), ("long", long.as_str())] {
        let text = base.replacen("name = \"A\"", &format!("name = \"{name}\""), 1);
        assert_ne!(text, base, "the robot A's name line is found");
        let f = write(work.path(), &format!("{label}.toml"), &text);
        let (st, err) = validate(&f);
        assert_eq!(st.code(), Some(2), "{label}: {err}");
        assert!(err.contains("robots[0].name") && err.contains("letters, digits"), "{label}: {err}");
    }
    let long_scenario_name = base.replacen("name = \"ch7-case1\"", &format!("name = \"{long}\""), 1);
    if long_scenario_name != base {
        let f = write(work.path(), "longname.toml", &long_scenario_name);
        let (st, err) = validate(&f);
        assert_eq!(st.code(), Some(2), "{err}");
        assert!(err.contains("scenario.name"), "{err}");
    }

    // --timeout that is not a duration in (0, 1 day].
    for bad in ["nan", "inf", "1e30", "-1", "0"] {
        for cmd in ["launch", "agent", "coordinator"] {
            let c = config("ch7-case1.toml");
            let mut args = vec![cmd, c.to_str().unwrap(), "--timeout", bad, "--run", "tbad"];
            if cmd == "agent" {
                args.extend(["--robot", "0"]);
            }
            let (st, _, err) = run_to(&args, Duration::from_secs(30));
            assert_eq!(st.code(), Some(1), "{cmd} --timeout {bad}: {err}");
            assert!(err.contains("--timeout") && err.contains("86400"), "{cmd} --timeout {bad}: {err}");
        }
    }

    // An unwritable --out is refused before the work starts.
    let blocker = write(work.path(), "file-not-dir", "");
    let inside = blocker.join("out");
    let t0 = Instant::now();
    let (st, _, err) = run_to(&["report", "--out", inside.to_str().unwrap()], Duration::from_secs(120));
    assert!(!st.success());
    assert!(err.contains(inside.to_str().unwrap()) || err.contains(blocker.to_str().unwrap()), "{err}");
    println!("report --out <unwritable> refused after {:?}", t0.elapsed());
    for cmd in ["run", "launch"] {
        let (st, _, err) = run_to(
            &[cmd, config("ch7-case1.toml").to_str().unwrap(), "-q", "--out", inside.to_str().unwrap()],
            Duration::from_secs(60),
        );
        assert_eq!(st.code(), Some(1), "{cmd}: {err}");
        assert!(err.contains(blocker.to_str().unwrap()), "{cmd}: {err}");
    }

    // A plot against another scenario than the run's.
    let out = work.path().join("p");
    let (st, _, _) = run_to(
        &["run", config("ch7-case2.toml").to_str().unwrap(), "-q", "--out", out.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert!(st.success());
    let (st, _, err) = run_to(
        &["plot", out.to_str().unwrap(), "--scenario", config("ch5-case1.toml").to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(!st.success(), "plot against another scenario must be refused");
    assert!(err.contains("ch5-case1") && err.contains("not the scenario"), "{err}");
}

/// The launcher reports a role's own refusal (here: too few file descriptors for the
/// coordinator) on its stderr, not only in coordinator.log.
#[test]
fn the_launcher_surfaces_a_file_descriptor_refusal() {
    let _serial = serial();
    assert!(
        Command::new("prlimit").arg("--version").output().is_ok_and(|o| o.status.success()),
        "this test needs prlimit: install util-linux (`apt-get install -y util-linux`)"
    );
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("fd");
    let child = Command::new("prlimit")
        .arg("--nofile=24:24")
        .arg(formation_bin())
        .args([
            "launch",
            config("team30-ring.toml").to_str().unwrap(),
            "--method",
            "penalty",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (st, _, err) = finish(child, Duration::from_secs(60));
    assert_eq!(st.code(), Some(2), "{err}");
    assert!(err.contains("open files") && err.contains("ulimit -n"), "{err}");
}

/// A child that cannot be started (its log path is a directory) makes the launcher kill and
/// reap every child already started, clean the run's files, and say which one failed.
#[test]
fn a_failed_spawn_leaves_no_child_behind() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("spawn");
    std::fs::create_dir_all(out.join("agent-1.log")).unwrap();
    let run = unique("spawn");
    let launcher = launch(&config("ch7-case1.toml"), "penalty", &out, &run, &[]);
    let (st, _, err) = finish(launcher, Duration::from_secs(60));
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("agent-1.log"), "{err}");
    assert!(processes_with(&run).is_empty(), "a child of {run} survived: {:?}", processes_with(&run));
    assert!(leftovers(&run).is_empty(), "{:?}", leftovers(&run));
}

/// `launch --quiet` still says why a run failed (Method I hits the singular configuration of
/// chapter 7 case 4), as `run --quiet` does.
#[test]
fn a_quiet_launch_still_prints_its_failure() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    for cmd in ["run", "launch"] {
        let out = work.path().join(cmd);
        let (st, stdout, err) = run_to(
            &[
                cmd,
                config("ch7-case4.toml").to_str().unwrap(),
                "--method",
                "lagrange",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(120),
        );
        assert_eq!(st.code(), Some(3), "{cmd}: {err}");
        assert!(stdout.is_empty(), "{cmd} --quiet printed {stdout:?}");
        assert!(err.contains("error") && err.contains("singular"), "{cmd}: {err:?}");
    }
}

/// An output folder on a file system too small for the trajectory is refused before the first
/// step, by `run` and `launch`, saying how much is needed (a 256 KiB tmpfs in a private mount
/// namespace).
#[test]
fn an_output_folder_too_small_is_refused_before_the_run() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let small = work.path().join("small");
    std::fs::create_dir_all(&small).unwrap();
    for cmd in ["run", "launch"] {
        let script = format!(
            "mount -t tmpfs -o size=256k tmpfs '{}' && exec '{}' {cmd} '{}' --method penalty --quiet --out '{}/out'",
            small.display(),
            formation_bin().display(),
            config("ch7-case1.toml").display(),
            small.display()
        );
        let Some((st, err)) = in_mount_namespace(&script) else { return };
        assert_eq!(st.code(), Some(1), "{cmd}: {err}");
        assert!(err.contains("needs up to") && err.contains("MiB free"), "{cmd}: {err}");
    }
}
