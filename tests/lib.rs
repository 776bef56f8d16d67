//! Helpers shared by the end-to-end tests.

use std::path::PathBuf;

use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};
use formation_scenario::{Form, Scenario};

/// Repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// A file under `configs/`.
pub fn config(name: &str) -> PathBuf {
    repo().join("configs").join(name)
}

/// Loads `configs/<name>`.
pub fn scenario(name: &str) -> Scenario {
    Scenario::load(&config(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in one process (split form) without writing anything.
pub fn simulate(sc: &Scenario, kind: MethodKind) -> Outcome {
    let method = sc.build_method(kind, Form::Split).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim).expect("valid run");
    sim.run(|_| {})
}

/// The built `formation` binary next to this test executable (`target/<profile>/formation`;
/// `cargo test --workspace` builds it).
pub fn formation_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>/deps");
    let bin = dir.join("formation");
    assert!(bin.exists(), "{} is missing: build it first (cargo build --workspace)", bin.display());
    bin
}

/// Runs `formation <args>` pinned to two cores (`taskset -c 0,1`), killing it (and failing) if
/// it takes longer than `limit`; returns its exit status, stdout and stderr.
pub fn formation_pinned(
    args: &[&str],
    limit: std::time::Duration,
) -> (std::process::ExitStatus, String, String) {
    use std::process::{Command, Stdio};
    let mut child = Command::new("taskset")
        .arg("-c")
        .arg("0,1")
        .arg(formation_bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("taskset and the formation binary run");
    let t0 = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let out = child.wait_with_output().expect("output");
            let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
            return (status, text(&out.stdout), text(&out.stderr));
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("formation {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
