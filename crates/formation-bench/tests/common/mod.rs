//! Helpers shared by the integration tests: run `ipc-barrier`, read its output with
//! timestamps, and make sure nothing started by a test outlives it.

#![allow(dead_code)]
#![allow(unsafe_code)] // libc::kill of the processes the test started

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use formation_ipc::RunId;

pub const BIN: &str = env!("CARGO_BIN_EXE_ipc-barrier");

/// A running `ipc-barrier` launcher. Dropping it kills the launcher and every agent it
/// reported (SIGKILL), reaps the launcher and removes the run's files.
pub struct Launch {
    pub run: RunId,
    child: Option<Child>,
    lines: Receiver<(Instant, String)>,
    /// Every line read so far, with its arrival time.
    pub seen: Vec<(Instant, String)>,
    agent_pids: Vec<i32>,
}

impl Launch {
    /// Starts `ipc-barrier ARGS --run RUN`.
    pub fn start(run: &RunId, args: &[&str]) -> Self {
        let run = run.clone();
        let mut child = Command::new(BIN)
            .args(args)
            .args(["--run", run.as_str()])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn ipc-barrier");
        let stdout = child.stdout.take().expect("piped stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send((Instant::now(), line)).is_err() {
                    break;
                }
            }
        });
        Self { run, child: Some(child), lines: rx, seen: Vec::new(), agent_pids: Vec::new() }
    }

    fn record(&mut self, at: Instant, line: String) {
        if line.starts_with("SPAWNED ") {
            if let Some(pid) = field(&line, "pid").and_then(|p| p.parse().ok()) {
                self.agent_pids.push(pid);
            }
        }
        self.seen.push((at, line));
    }

    /// Reads lines until one satisfies `pred` (returned) or `timeout` passes (panics).
    pub fn wait_for_line(
        &mut self,
        timeout: Duration,
        mut pred: impl FnMut(&str) -> bool,
    ) -> (Instant, String) {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok((at, line)) => {
                    let hit = pred(&line);
                    self.record(at, line.clone());
                    if hit {
                        return (at, line);
                    }
                }
                Err(RecvTimeoutError::Timeout) => panic!("timed out; output so far:\n{}", self.dump()),
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("launcher output ended; output so far:\n{}", self.dump())
                }
            }
        }
    }

    /// Waits (bounded) for the launcher to exit and collects the rest of its output.
    pub fn finish(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            // Drain output first so the launcher never blocks on a full pipe.
            while let Ok((at, line)) = self.lines.try_recv() {
                self.record(at, line);
            }
            let child = self.child.as_mut().expect("launcher running");
            if let Some(status) = child.try_wait().expect("try_wait") {
                // The reader thread ends at EOF; collect what is left.
                while let Ok((at, line)) = self.lines.recv_timeout(Duration::from_secs(2)) {
                    self.record(at, line);
                }
                self.child = None;
                return status;
            }
            if Instant::now() >= deadline {
                panic!("launcher did not exit within {timeout:?}; output:\n{}", self.dump());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn agent_pid(&self, agent: u32) -> i32 {
        let key = format!("SPAWNED agent={agent} ");
        self.seen
            .iter()
            .find(|(_, l)| l.starts_with(&key))
            .and_then(|(_, l)| field(l, "pid"))
            .and_then(|p| p.parse().ok())
            .expect("agent was spawned")
    }

    pub fn agent_pids(&self) -> &[i32] {
        &self.agent_pids
    }

    pub fn lines_starting(&self, prefix: &str) -> Vec<&str> {
        self.seen.iter().map(|(_, l)| l.as_str()).filter(|l| l.starts_with(prefix)).collect()
    }

    pub fn dump(&self) -> String {
        self.seen.iter().map(|(_, l)| l.as_str()).collect::<Vec<_>>().join("\n")
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        for &pid in &self.agent_pids {
            if process_exists(pid) {
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        // Agents were children of the launcher, which is gone now; if any lingered they are
        // reparented and reaped by init. Give them a moment, then sweep the run's files.
        let deadline = Instant::now() + Duration::from_secs(2);
        while self.agent_pids.iter().any(|&p| process_exists(p)) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = formation_ipc::Liveness::new(&self.run).cleanup_stale(Duration::from_millis(500));
        let _ = formation_ipc::purge_run_files(&self.run);
    }
}

/// `key=value` field of an output line.
pub fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    line.split_whitespace().find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
}

/// Whether a process (not a zombie) with this pid exists.
pub fn process_exists(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // Field 3 is the state; 'Z' = zombie, 'X' = dead.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

/// Every file or directory under `/dev/shm` and the iceoryx2 root whose name mentions `run`.
pub fn leftovers_of(run: &RunId) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let root = formation_ipc::purge::iceoryx2_root(run);
    walk(Path::new("/dev/shm"), run.as_str(), &mut out);
    walk(&root, run.as_str(), &mut out);
    out
}

fn walk(dir: &Path, needle: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let path = e.path();
        if e.file_name().to_string_lossy().contains(needle) {
            out.push(path.clone());
        }
        if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            walk(&path, needle, out);
        }
    }
}

/// A fresh temporary directory for one test.
pub fn temp_dir(run: &RunId) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("formation-ipc-test-{run}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}
