//! Files the user names (`--mcap FILE`, `--html FILE`): written whole or not at all, and never
//! over something that is not a regular file.
//!
//! An output is written into a temporary file beside its path and renamed over it once complete,
//! so a failure leaves the earlier file as it was. Renaming replaces whatever the path names, so
//! the path is checked first (and again just before the rename): missing, a regular file, or a
//! symbolic link to one (then the file it points to is replaced and the link kept). A device,
//! FIFO, socket or folder is refused: `--mcap /dev/null` as root would otherwise replace
//! `/dev/null` with a regular file. To stream an output into a pipe, write a file and `cat` it.

use std::fs::{File, Metadata};
use std::io::BufWriter;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// What a file system entry is, in words.
pub fn kind_of(m: &Metadata) -> &'static str {
    let t = m.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_file() {
        "a regular file"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

/// The regular file an output named `path` is written to: `path` itself when it is missing or a
/// regular file, the file a symbolic link points to; an error naming what `path` is otherwise.
pub fn output_target(path: &Path) -> Result<PathBuf> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_path_buf()),
        // Its folder is missing or not a folder: the output cannot be created.
        Err(e) => return Err(e).with_context(|| format!("cannot create {}", path.display())),
    };
    if meta.file_type().is_symlink() {
        let target = std::fs::canonicalize(path)
            .with_context(|| format!("{} is a symbolic link to nothing: remove it", path.display()))?;
        let m = std::fs::metadata(&target).with_context(|| format!("cannot read {}", target.display()))?;
        if !m.is_file() {
            bail!(refusal(path, &format!("a symbolic link to {}", kind_of(&m))));
        }
        return Ok(target);
    }
    if !meta.is_file() {
        bail!(refusal(path, kind_of(&meta)));
    }
    Ok(path.to_path_buf())
}

fn refusal(path: &Path, what: &str) -> String {
    format!(
        "{} is {what}, not a regular file: formation writes an output beside its path and renames \
         it into place, which would replace it; give the path of a regular file",
        path.display()
    )
}

/// Writes `path` through `write`, atomically: into a temporary file beside it (mode `0600`
/// until it is whole), renamed over it only when everything was written, so a failure leaves
/// nothing half-written. `path` must be missing, a regular file or a link to one
/// ([`output_target`]).
pub fn write_atomically(path: &Path, write: impl FnOnce(&mut BufWriter<File>) -> Result<()>) -> Result<()> {
    let target = output_target(path)?;
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = target.file_name().with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let f = File::create(&tmp).with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 20, f);
        write(&mut out)?;
        let f = out
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", path.display()))?;
        f.sync_all().with_context(|| format!("cannot write {}", path.display()))?;
        // Again, just before the rename: something may have been put there meanwhile.
        output_target(&target)?;
        std::fs::rename(&tmp, &target).with_context(|| format!("cannot write {}", path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use std::io::Write;
    use std::os::unix::fs::FileTypeExt;

    use super::*;

    #[test]
    fn an_atomic_write_that_fails_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let e = write_atomically(&path, |w| {
            w.write_all(b"half")?;
            bail!("stopped")
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "stopped");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing left behind");
        write_atomically(&path, |w| Ok(w.write_all(b"whole")?)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"whole");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn an_unwritable_path_names_the_file() {
        let e = write_atomically(Path::new("/nonexistent-dir/x.html"), |_| Ok(())).unwrap_err();
        assert!(format!("{e:#}").contains("/nonexistent-dir/x.html"), "{e:#}");
    }

    /// A character device (a copy of /dev/null, made as root) and a FIFO stay what they are.
    #[test]
    fn special_files_are_refused_and_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let mut paths = vec![(fifo, "a FIFO")];
        let null = dir.path().join("null");
        let made = std::process::Command::new("mknod").arg(&null).args(["c", "1", "3"]).status();
        if made.is_ok_and(|s| s.success()) {
            paths.push((null, "a character device"));
        } else {
            println!("mknod refused (not root): the device case is covered by tests/reliability.rs");
        }
        std::fs::create_dir(dir.path().join("folder")).unwrap();
        paths.push((dir.path().join("folder"), "a folder"));
        for (p, what) in &paths {
            let e = write_atomically(p, |w| Ok(w.write_all(b"data")?)).unwrap_err().to_string();
            assert!(e.contains(&format!("is {what}, not a regular file")), "{e}");
            let t = std::fs::symlink_metadata(p).unwrap().file_type();
            assert!(t.is_fifo() || t.is_char_device() || t.is_dir(), "{} was replaced", p.display());
        }
        // Through a link: refused for a FIFO, the linked file replaced (and the link kept).
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&paths[0].0, &link).unwrap();
        let e = write_atomically(&link, |_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("a symbolic link to a FIFO"), "{e}");
        let file = dir.path().join("file");
        std::fs::write(&file, "old").unwrap();
        let link2 = dir.path().join("link2");
        std::os::unix::fs::symlink(&file, &link2).unwrap();
        write_atomically(&link2, |w| Ok(w.write_all(b"new")?)).unwrap();
        assert!(std::fs::symlink_metadata(&link2).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&file).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), paths.len() + 3, "no temporary left");
    }
}
