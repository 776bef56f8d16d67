//! What a run may do to the host and to other runs: outputs never replace a device, a FIFO or a
//! folder; `--out` never changes the mode of a folder it did not make; two runs never share a
//! folder or a run id (the second is refused up front, the first is not affected); a real-time
//! run keeps the rows that arrived when it is interrupted or its coordinator is killed.

use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use formation_tests::{
    config, csv_rows, finish, long_scenario, pid_of, run_to, serial, signal, start, summary, unique,
    wait_rows,
};

fn mode(p: &Path) -> u32 {
    std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
}

/// A special file offered as an output: its path, what a refusal must call it, and how to check
/// that it is still that.
type Special = (std::path::PathBuf, &'static str, fn(&std::fs::FileType) -> bool);

/// Special files to offer as outputs: a FIFO always, a copy of /dev/null when mknod is allowed
/// (root).
fn special_files(dir: &Path) -> Vec<Special> {
    let fifo = dir.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let mut v: Vec<Special> = vec![(fifo, "a FIFO", |t| t.is_fifo())];
    let null = dir.join("null");
    if Command::new("mknod").arg(&null).args(["c", "1", "3"]).status().is_ok_and(|s| s.success()) {
        v.push((null, "a character device", |t| t.is_char_device()));
    } else {
        println!("mknod refused (not root): the device case is left to a root run; the FIFO is checked");
    }
    v
}

/// Item 1: `export --mcap P`, `view --html P` and `run --mcap P` with P a device or a FIFO are
/// refused, naming what P is, and P is left as it was.
#[test]
fn outputs_never_replace_a_special_file() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let run = work.path().join("run");
    let c1 = config("ch7-case1.toml");
    let (st, _, err) = run_to(
        &["run", c1.to_str().unwrap(), "-q", "--t-final", "0.2", "--out", run.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert!(st.success(), "{err}");
    for (p, what, still) in special_files(work.path()) {
        let ps = p.to_str().unwrap();
        let runs: Vec<Vec<&str>> = vec![
            vec!["export", run.to_str().unwrap(), "--mcap", ps],
            vec!["view", run.to_str().unwrap(), "--html", ps],
        ];
        for args in runs {
            let (st, _, err) = run_to(&args, Duration::from_secs(120));
            assert_eq!(st.code(), Some(1), "{args:?}: {err}");
            assert!(err.contains(&format!("is {what}, not a regular file")), "{args:?}: {err}");
            assert!(still(&std::fs::symlink_metadata(&p).unwrap().file_type()), "{args:?} replaced {ps}");
        }
        let out2 = work.path().join(format!("run-{}", p.file_name().unwrap().to_string_lossy()));
        let (st, _, err) = run_to(
            &[
                "run",
                c1.to_str().unwrap(),
                "-q",
                "--t-final",
                "0.2",
                "--out",
                out2.to_str().unwrap(),
                "--mcap",
                ps,
            ],
            Duration::from_secs(120),
        );
        assert_eq!(st.code(), Some(1), "run --mcap {ps}: {err}");
        assert!(err.contains(&format!("is {what}, not a regular file")), "{err}");
        assert!(still(&std::fs::symlink_metadata(&p).unwrap().file_type()), "run --mcap replaced {ps}");
        assert!(out2.join("summary.json").exists(), "the run's own outputs are kept");
    }
}

/// Item 2: an existing folder keeps its mode (1777 stays 1777, 0755 stays 0755), the run's files
/// in it are 0600, a folder the run makes is 0700.
#[test]
fn out_never_changes_the_mode_of_a_folder_it_did_not_make() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let c1 = config("ch7-case1.toml");
    for (m, name) in [(0o1777, "sticky"), (0o755, "open")] {
        let dir = work.path().join(name);
        std::fs::create_dir(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(m)).unwrap();
        for cmd in ["run", "launch"] {
            let out = dir.join(cmd);
            // Into the folder itself for `run`, into a new folder inside it for `launch`.
            let target = if cmd == "run" { dir.clone() } else { out.clone() };
            let (st, _, err) = run_to(
                &[cmd, c1.to_str().unwrap(), "-q", "--t-final", "0.2", "--out", target.to_str().unwrap()],
                Duration::from_secs(120),
            );
            assert!(st.success(), "{cmd} into {name}: {err}");
            assert_eq!(mode(&dir), m, "{cmd}: the mode of a folder it did not make");
            for e in std::fs::read_dir(&target).unwrap().flatten() {
                let p = e.path();
                if p.is_file() {
                    assert_eq!(mode(&p), 0o600, "{}", p.display());
                }
            }
        }
        assert_eq!(mode(&dir.join("launch")), 0o700, "a folder the launch made");
    }
}

/// Item 3: a second launch into a live run's folder, or under a live run's id, is refused up
/// front with a line that says so; the first run completes with every row. A finished run's
/// folder is refused unless `--replace` says to replace it.
#[test]
fn two_runs_never_share_a_folder_or_a_run_id() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let long = long_scenario(work.path(), "ch7-case1.toml", 20.0);
    let (out, other) = (work.path().join("first"), work.path().join("second"));
    let run = unique("clash");
    let first = start(&[
        "launch",
        long.to_str().unwrap(),
        "-q",
        "--method",
        "penalty",
        "--out",
        out.to_str().unwrap(),
        "--run",
        &run,
    ]);
    wait_rows(&out, 10, Duration::from_secs(60));
    // The same folder: refused, naming the run that holds it.
    let (st, _, err) = run_to(
        &["launch", long.to_str().unwrap(), "-q", "--out", out.to_str().unwrap(), "--replace"],
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("is in use by run") && err.contains(&run), "{err}");
    let (st, _, err) = run_to(
        &["run", long.to_str().unwrap(), "-q", "--out", out.to_str().unwrap(), "--replace"],
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "run into a live launch's folder: {err}");
    assert!(err.contains("is in use by run"), "{err}");
    // The same run id: refused before anything starts.
    let (st, _, err) = run_to(
        &["launch", long.to_str().unwrap(), "-q", "--out", other.to_str().unwrap(), "--run", &run],
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains(&format!("run id {run} is in use by a live run")), "{err}");
    assert!(!other.join("trajectory.csv").exists(), "the refused launch started nothing");
    let (st, _, err) = finish(first, Duration::from_secs(300));
    assert!(st.success(), "the first run was affected: {err}");
    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    let rows = csv_rows(&out.join("trajectory.csv"));
    assert_eq!(rows.len() as u64, s["steps"].as_u64().unwrap() + 1, "every row of the first run");
    // Finished: its results are refused, then replaced on request.
    let (st, _, err) = run_to(
        &["launch", config("ch7-case1.toml").to_str().unwrap(), "-q", "--out", out.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("already holds a run's results") && err.contains("--replace"), "{err}");
    let (st, _, err) = run_to(
        &[
            "launch",
            config("ch7-case1.toml").to_str().unwrap(),
            "-q",
            "--t-final",
            "0.5",
            "--out",
            out.to_str().unwrap(),
            "--replace",
        ],
        Duration::from_secs(120),
    );
    assert!(st.success(), "{err}");
    assert_eq!(summary(&out)["steps"].as_u64(), Some(500));
}

/// Item 4: a real-time run stopped by SIGTERM (to the launcher or to the coordinator) or whose
/// coordinator is SIGKILLed keeps the rows that had arrived: whole rows on the output grid from
/// t = 0, as many as the run had covered less what had not been flushed, and a summary that
/// says how it ended.
#[test]
fn an_interrupted_real_time_run_keeps_its_rows() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let c2 = config("ch7-case2.toml");
    // (whom to signal, the signal, the launcher's status, the summary's status)
    let cases = [
        ("launcher", libc::SIGTERM, 130, "terminated"),
        ("coordinator", libc::SIGTERM, 130, "terminated"),
        ("coordinator", libc::SIGKILL, 4, "failed"),
    ];
    for (who, sig, code, status) in cases {
        let out = work.path().join(format!("{who}-{sig}"));
        let run = unique("rtstop");
        let launcher = start(&[
            "launch",
            c2.to_str().unwrap(),
            "--clock",
            "realtime",
            "--method",
            "lagrange",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--run",
            &run,
        ]);
        // Rows are written while the run goes: act once 2 s of it are in the file.
        wait_rows(&out, 2000, Duration::from_secs(60));
        let pid = if who == "launcher" { launcher.id() as i32 } else { pid_of(&run, "coordinator") };
        signal(pid, sig);
        let (st, _, err) = finish(launcher, Duration::from_secs(120));
        assert_eq!(st.code(), Some(code), "{who} {sig}: {err}");
        let rows = csv_rows(&out.join("trajectory.csv"));
        assert!(rows.len() >= 2000, "{who} {sig}: {} rows kept", rows.len());
        assert!(rows.len() < 8001, "{who} {sig}: the run was stopped before its end");
        for (i, r) in rows.iter().enumerate() {
            assert!((r[0] - i as f64 * 1e-3).abs() < 1e-9, "{who} {sig}: row {i} at t = {}", r[0]);
            assert!(r.iter().take(13).all(|v| v.is_finite()), "{who} {sig}: row {i} is whole");
        }
        let s = summary(&out);
        assert_eq!(s["status"], status, "{who} {sig}: {s}");
        assert_eq!(
            s["steps"].as_u64(),
            Some(rows.len() as u64 - 1),
            "{who} {sig}: the summary counts the rows"
        );
    }
}
