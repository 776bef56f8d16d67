//! The run folder: made private when the run makes it, never changed when it existed, and
//! claimed by one run at a time.
//!
//! - A folder the run creates is created `0700` (its parents with the usual mode). A folder
//!   that existed keeps its mode and owner: `--out /tmp` must not turn a `1777` folder into
//!   `0700`. The run's own files are created `0600` ([`create_private`]), so they stay private
//!   inside a folder that others can list.
//! - One run writes into a folder at a time. The claim is an exclusive lock on
//!   [`LOCK_FILE`] inside it (released by the kernel when its holder exits, however it exits),
//!   whose text names the run that holds it. A launcher claims the folder before it starts its
//!   children; the coordinator it starts finds its own run named there and joins the claim
//!   ([`join`]); a second run is refused up front and the first never notices.
//! - A folder that holds a finished run's results ([`RESULTS`]) is refused unless the caller
//!   asked to replace them ([`Existing::Replace`]), so that a result is never lost silently.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// The lock file of a claimed run folder.
pub const LOCK_FILE: &str = ".formation.lock";

/// The files that make a folder hold a run's results.
pub const RESULTS: [&str; 2] = ["summary.json", "trajectory.csv"];

/// What to do with a folder that holds a finished run's results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Existing {
    /// Refuse it, naming the files (the default: nothing is lost silently).
    #[default]
    Refuse,
    /// Remove the earlier run's files (results, logs, secret, mailbox) first. A live run's
    /// folder is refused all the same.
    Replace,
}

/// A run folder claimed by this process: the lock holds until it is dropped (or the process
/// ends). Children started while it is held inherit nothing: the lock is on a file description
/// that is closed on exec.
#[derive(Debug)]
pub struct RunDir {
    path: PathBuf,
    _lock: File,
}

impl RunDir {
    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Creates `path` (mode `0600`, truncated if it exists) for one of the run's files. Refuses a
/// path that exists and is not a regular file, so that a run never writes into a device or a
/// FIFO someone left in its folder.
pub fn create_private(path: &Path) -> Result<File> {
    refuse_special(path)?;
    OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot create {}", path.display()))
}

/// Opens `path` for appending (created `0600`): a log file of the run.
pub fn append_private(path: &Path) -> Result<File> {
    refuse_special(path)?;
    OpenOptions::new()
        .create(true)
        .append(true)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))
}

/// Fails when `path` exists and is neither a regular file nor a link to one.
fn refuse_special(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => {
            bail!("{} exists and is {}, not a regular file: remove it", path.display(), crate::kind_of(&m))
        }
        _ => Ok(()),
    }
}

/// Makes sure `dir` exists: created `0700` (parents as usual) when missing, left as it is when
/// it exists. What a process of a run does for the folder its launcher (or coordinator) claims.
pub fn ensure(dir: &Path) -> Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return Ok(()),
        Ok(m) => bail!("{} exists and is {}, not a folder", dir.display(), crate::kind_of(&m)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", dir.display())),
    }
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the output folder {}", dir.display()))?;
    }
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => Ok(()),
        // Another process of the run made it meanwhile.
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(e).with_context(|| format!("cannot create the output folder {}", dir.display())),
    }
}

/// Claims `dir` for run `run`: creates it if missing, takes its lock, and refuses it when
/// another run holds it or (with [`Existing::Refuse`]) it holds a finished run's results.
pub fn claim(dir: &Path, run: &str, existing: Existing) -> Result<RunDir> {
    ensure(dir)?;
    let Some(mut lock) = try_lock(dir)? else {
        bail!("{}", busy(dir));
    };
    let earlier = run_files(dir)?;
    let results: Vec<&String> = earlier.iter().filter(|f| RESULTS.contains(&f.as_str())).collect();
    match existing {
        Existing::Refuse if !results.is_empty() => bail!(
            "the output folder {} already holds a run's results ({}): give a new folder, or \
             --replace to replace them",
            dir.display(),
            results.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
        ),
        Existing::Refuse => {}
        Existing::Replace => {
            for f in &earlier {
                let p = dir.join(f);
                let r = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                r.with_context(|| format!("cannot remove the earlier run's {}", p.display()))?;
            }
        }
    }
    lock.set_len(0)
        .and_then(|()| lock.rewind())
        .and_then(|()| writeln!(lock, "run {run} pid {}", std::process::id()))
        .with_context(|| format!("cannot write {}", dir.join(LOCK_FILE).display()))?;
    Ok(RunDir { path: dir.to_path_buf(), _lock: lock })
}

/// What a coordinator does with its output folder: when the launcher of run `run` holds it,
/// joins that claim (`None`: nothing to hold); when nobody holds it (a hand-started run),
/// claims it as [`claim`] does; when another run holds it, refuses.
pub fn join(dir: &Path, run: &str) -> Result<Option<RunDir>> {
    ensure(dir)?;
    let path = dir.join(LOCK_FILE);
    if try_lock(dir)?.is_some() {
        // Nobody holds it: let go of this probe and claim it properly (results refused).
        return claim(dir, run, Existing::Refuse).map(Some);
    }
    let mut text = String::new();
    let _ = File::open(&path).and_then(|f| f.take(256).read_to_string(&mut text));
    if holder(&text) == Some(run) {
        return Ok(None);
    }
    bail!("{}", busy(dir))
}

/// The run named by a lock file's text.
fn holder(text: &str) -> Option<&str> {
    text.strip_prefix("run ")?.split_whitespace().next()
}

/// The lock of `dir`, if nobody else holds it.
fn try_lock(dir: &Path) -> Result<Option<File>> {
    let path = dir.join(LOCK_FILE);
    let f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .open(&path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(TryLockError::WouldBlock) => Ok(None),
        Err(TryLockError::Error(e)) => Err(e).with_context(|| format!("cannot lock {}", path.display())),
    }
}

/// The refusal of a folder another run holds, naming that run when its lock says.
fn busy(dir: &Path) -> String {
    let mut text = String::new();
    let _ = File::open(dir.join(LOCK_FILE)).and_then(|f| f.take(256).read_to_string(&mut text));
    let who = match text.trim() {
        "" => "another run".to_string(),
        t => t.to_string(),
    };
    format!(
        "the output folder {} is in use by {who}: give another folder (the run that uses it is \
         not affected)",
        dir.display()
    )
}

/// The files of an earlier run in `dir`: its results, logs, secret and request mailbox.
fn run_files(dir: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let name = entry.with_context(|| format!("cannot read {}", dir.display()))?.file_name();
        let name = name.to_string_lossy();
        let ours = RESULTS.contains(&name.as_ref())
            || name == "coordinator.log"
            || name == "requests"
            || (name.starts_with("agent-") && name.ends_with(".log"))
            || name.ends_with(".secret");
        if ours {
            out.push(name.into_owned());
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::PermissionsExt;

    use super::*;

    fn mode(p: &Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
    }

    #[test]
    fn a_folder_it_makes_is_private_and_one_it_finds_keeps_its_mode() {
        let tmp = tempfile::tempdir().unwrap();
        let made = tmp.path().join("a/b/run");
        let _c = claim(&made, "r1", Existing::Refuse).unwrap();
        assert_eq!(mode(&made), 0o700);
        for (m, name) in [(0o1777, "sticky"), (0o755, "open")] {
            let found = tmp.path().join(name);
            std::fs::create_dir(&found).unwrap();
            std::fs::set_permissions(&found, std::fs::Permissions::from_mode(m)).unwrap();
            let c = claim(&found, "r2", Existing::Refuse).unwrap();
            assert_eq!(mode(&found), m, "{name}: the mode of a folder the run did not make");
            let f = create_private(&c.path().join("trajectory.csv")).unwrap();
            drop(f);
            assert_eq!(mode(&found.join("trajectory.csv")), 0o600);
            assert_eq!(mode(&found.join(LOCK_FILE)), 0o600);
        }
    }

    #[test]
    fn a_second_run_is_refused_while_the_first_holds_the_folder() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let first = claim(&dir, "first", Existing::Replace).unwrap();
        let e = claim(&dir, "second", Existing::Replace).unwrap_err().to_string();
        assert!(e.contains("in use by run first") && e.contains(&std::process::id().to_string()), "{e}");
        // The first run's coordinator joins its launcher's claim; another run's is refused.
        assert!(join(&dir, "first").unwrap().is_none());
        let e = join(&dir, "second").unwrap_err().to_string();
        assert!(e.contains("in use by run first"), "{e}");
        drop(first);
        let again = claim(&dir, "second", Existing::Refuse).unwrap();
        drop(again);
        // Nobody holds it: a hand-started coordinator claims it itself.
        assert!(join(&dir, "third").unwrap().is_some());
    }

    #[test]
    fn results_are_refused_unless_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        std::fs::create_dir(&dir).unwrap();
        for f in ["summary.json", "trajectory.csv", "agent-0.log", "r.secret", "keep.txt"] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        std::fs::create_dir(dir.join("requests")).unwrap();
        let e = claim(&dir, "r", Existing::Refuse).unwrap_err().to_string();
        assert!(e.contains("summary.json, trajectory.csv") && e.contains("--replace"), "{e}");
        assert!(dir.join("summary.json").exists(), "a refusal removes nothing");
        let _c = claim(&dir, "r", Existing::Replace).unwrap();
        let mut left: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        left.sort();
        assert_eq!(left, [LOCK_FILE, "keep.txt"]);
    }

    #[test]
    fn special_files_are_never_written_into() {
        let tmp = tempfile::tempdir().unwrap();
        let fifo = tmp.path().join("trajectory.csv");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let e = create_private(&fifo).unwrap_err().to_string();
        assert!(e.contains("is a FIFO, not a regular file"), "{e}");
        let e = append_private(&fifo).unwrap_err().to_string();
        assert!(e.contains("FIFO"), "{e}");
        let e = ensure(&fifo).unwrap_err().to_string();
        assert!(e.contains("not a folder"), "{e}");
    }
}
