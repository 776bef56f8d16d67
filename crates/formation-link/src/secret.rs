//! The run's secret: 32 random bytes drawn by the launcher for every run, handed to its children
//! on their standard input (never on a command line, which every user of the machine can read
//! in `ps`), and the key of the MAC every frame of the run carries (SipHash-2-4, 128-bit tag,
//! see [`crate::protocol::wire`]). A process without it can neither join a run nor inject a
//! message into one.
//!
//! What it does not protect against: a process of the *same user* can read another process's
//! memory (ptrace, `/proc/<pid>/mem`) and so the secret; on one host, the shared-memory transport's
//! segments are readable by that user too. See docs/reliability.md.

use std::io::Read;
use std::path::Path;

/// Length of the secret in bytes.
pub const SECRET_LEN: usize = 32;

/// Errors of obtaining a secret.
#[derive(Debug, thiserror::Error)]
pub enum SecretError {
    /// Reading the operating system's random source failed.
    #[error("cannot read random bytes from /dev/urandom: {0}")]
    Random(#[source] std::io::Error),
    /// The secret could not be read.
    #[error("cannot read the run's secret from {from}: {source}")]
    Read {
        /// Where from.
        from: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The text is not 64 hexadecimal digits.
    #[error("the run's secret from {from} is not 64 hexadecimal digits")]
    Format {
        /// Where from.
        from: String,
    },
    /// A secret file others can read.
    #[error("{path} is readable by other users (mode {mode:o}); `chmod 600 {path}`")]
    Permissions {
        /// The file.
        path: String,
        /// Its mode bits.
        mode: u32,
    },
}

/// Fills `buf` from the operating system's random source.
pub fn fill_random(buf: &mut [u8]) -> std::io::Result<()> {
    std::fs::File::open("/dev/urandom")?.read_exact(buf)
}

/// The key of a run.
#[derive(Clone, PartialEq, Eq)]
pub struct RunSecret([u8; SECRET_LEN]);

impl core::fmt::Debug for RunSecret {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("RunSecret(…)")
    }
}

impl RunSecret {
    /// A fresh random secret.
    pub fn generate() -> Result<Self, SecretError> {
        let mut k = [0u8; SECRET_LEN];
        fill_random(&mut k).map_err(SecretError::Random)?;
        Ok(Self(k))
    }

    /// From raw bytes (tests and tools).
    pub fn from_bytes(bytes: [u8; SECRET_LEN]) -> Self {
        Self(bytes)
    }

    /// The key bytes.
    pub fn bytes(&self) -> &[u8; SECRET_LEN] {
        &self.0
    }

    /// The secret as 64 lowercase hexadecimal digits (what travels to a child).
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Parses 64 hexadecimal digits (surrounding white space ignored).
    pub fn from_hex(text: &str, from: &str) -> Result<Self, SecretError> {
        let t = text.trim();
        let bad = || SecretError::Format { from: from.to_owned() };
        if t.len() != 2 * SECRET_LEN || !t.is_ascii() {
            return Err(bad());
        }
        let mut k = [0u8; SECRET_LEN];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
        }
        Ok(Self(k))
    }

    /// Reads the first line of standard input (how `formation launch` hands the secret over).
    pub fn from_stdin() -> Result<Self, SecretError> {
        let mut line = String::new();
        std::io::stdin()
            .take(4 * SECRET_LEN as u64)
            .read_to_string(&mut line)
            .map_err(|source| SecretError::Read { from: "standard input".into(), source })?;
        Self::from_hex(line.lines().next().unwrap_or(""), "standard input")
    }

    /// Reads a secret file (64 hex digits), refusing one that other users can read.
    pub fn from_file(path: &Path) -> Result<Self, SecretError> {
        use std::os::unix::fs::PermissionsExt;
        let from = path.display().to_string();
        let meta =
            std::fs::metadata(path).map_err(|source| SecretError::Read { from: from.clone(), source })?;
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            return Err(SecretError::Permissions { path: from, mode });
        }
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(4 * SECRET_LEN as u64).read_to_string(&mut text))
            .map_err(|source| SecretError::Read { from: from.clone(), source })?;
        Self::from_hex(&text, &from)
    }

    /// Writes the secret to a new file only its owner can read.
    pub fn write_file(&self, path: &Path) -> std::io::Result<()> {
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path)?;
        writeln!(f, "{}", self.to_hex())
    }
}

/// The secret of a hand-started run (no launcher to hand it over): `<dir>/<run>.secret` in the
/// run folder, which only its owner can read. The coordinator (`create`) writes a fresh one;
/// an agent waits up to `wait` for it to appear. `formation launch` does not use this: it hands
/// the secret to its children on their standard input.
pub fn in_run_dir(
    run: &crate::ids::RunId,
    dir: &Path,
    create: bool,
    wait: std::time::Duration,
) -> Result<RunSecret, SecretError> {
    let path = dir.join(format!("{run}.secret"));
    let from = path.display().to_string();
    if create {
        let s = RunSecret::generate()?;
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(SecretError::Read { from, source }),
        }
        s.write_file(&path).map_err(|source| SecretError::Read { from, source })?;
        return Ok(s);
    }
    let end = std::time::Instant::now() + wait;
    loop {
        match RunSecret::from_file(&path) {
            // A file being written reads as too short: wait for the whole line.
            Err(SecretError::Read { .. }) | Err(SecretError::Format { .. })
                if std::time::Instant::now() < end =>
            {
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            r => return r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trip_and_refusals() {
        let s = RunSecret::generate().unwrap();
        assert_eq!(RunSecret::from_hex(&format!(" {}\n", s.to_hex()), "x").unwrap(), s);
        assert_ne!(RunSecret::generate().unwrap(), s);
        assert!(RunSecret::from_hex("abc", "x").is_err());
        assert!(RunSecret::from_hex(&"zz".repeat(32), "x").is_err());
        assert!(RunSecret::from_hex(&"é".repeat(32), "x").is_err());
        assert!(!format!("{s:?}").contains(&s.to_hex()[..8]), "Debug never shows the key");
    }

    #[test]
    fn a_secret_file_must_be_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("secret");
        let s = RunSecret::generate().unwrap();
        s.write_file(&p).unwrap();
        assert_eq!(std::fs::metadata(&p).unwrap().permissions().mode() & 0o777, 0o600);
        assert_eq!(RunSecret::from_file(&p).unwrap(), s);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = RunSecret::from_file(&p).unwrap_err().to_string();
        assert!(e.contains("chmod 600"), "{e}");
    }
}
