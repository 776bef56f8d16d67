//! The contract between `formation launch` and the processes it starts.
//!
//! A launcher starts each child as `formation coordinator --run <id> --spec-stdin` or `formation
//! agent --run <id> --robot <k> --spec-stdin` (the run and the robot stay on the command line so
//! that `ps` tells the processes apart) and writes one [`RoleSpec`] to its standard input: one
//! JSON document on one line, the run's secret inside it (a pipe is private to the two
//! processes, unlike a command line). Everything a child needs is in it; the child refuses a spec
//! of another version, of another role or run than its command line names, or one with a field
//! it does not know.

use std::io::BufRead;
use std::path::PathBuf;

use formation_link::{Role, RunId, RunSecret, Termination};
use serde::{Deserialize, Serialize};

use crate::{RunSpec, SharedOptions};

/// The version of [`RoleSpec`]; a child refuses another.
pub const ROLE_SPEC_VERSION: u32 = 1;

/// The longest spec a child reads (bytes): a spec is a few hundred bytes plus the transport's
/// options.
pub const ROLE_SPEC_MAX: usize = 64 * 1024;

/// What a launched process is told.
#[derive(Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoleSpec {
    /// [`ROLE_SPEC_VERSION`].
    pub version: u32,
    /// The run.
    pub run: RunId,
    /// Which process this is.
    pub role: Role,
    /// What every process of the run shares.
    pub options: SharedOptions,
    /// The run's secret.
    #[serde(with = "hex_secret")]
    pub secret: RunSecret,
    /// Its folder: the coordinator's outputs and log, an agent's log.
    pub dir: PathBuf,
    /// Log to standard error (which the launcher appends to the log in its own run folder: a
    /// process on another host) rather than into `dir`.
    pub log_stderr: bool,
    /// The transport, as `--transport` names it.
    pub transport: String,
    /// The transport's options for this role, in the transport's own format.
    pub transport_options: serde_json::Value,
}

impl std::fmt::Debug for RoleSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RoleSpec")
            .field("run", &self.run)
            .field("role", &self.role)
            .field("options", &self.options)
            .field("dir", &self.dir)
            .field("transport", &self.transport)
            .finish_non_exhaustive()
    }
}

/// Why a spec was refused.
#[derive(Debug, thiserror::Error)]
pub enum RoleSpecError {
    /// Reading standard input failed.
    #[error("cannot read the launcher's spec from standard input: {0}")]
    Read(#[from] std::io::Error),
    /// Nothing came (a process started by hand with --spec-stdin).
    #[error("no spec on standard input: --spec-stdin is how `formation launch` starts a process; started by hand, give the run's options as flags instead")]
    Missing,
    /// Longer than [`ROLE_SPEC_MAX`].
    #[error("the spec on standard input is longer than {ROLE_SPEC_MAX} bytes")]
    TooLong,
    /// Not a spec.
    #[error("the spec on standard input is not valid: {0}")]
    Format(#[from] serde_json::Error),
    /// Another version.
    #[error("the spec is version {got}, this formation reads version {ROLE_SPEC_VERSION}: every host of a run needs the same formation binary")]
    Version {
        /// The spec's.
        got: u32,
    },
    /// Not this process's.
    #[error(
        "the spec is for {spec_role} of run {spec_run}, but this process was started as {role} of run {run}"
    )]
    Mismatch {
        /// The spec's role.
        spec_role: Role,
        /// The spec's run.
        spec_run: RunId,
        /// The command line's role.
        role: Role,
        /// The command line's run.
        run: RunId,
    },
}

impl RoleSpec {
    /// The spec as the one line a launcher writes.
    pub fn to_line(&self) -> String {
        // Serializing plain data into a String cannot fail.
        let mut s = serde_json::to_string(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Reads the spec of `role` of `run` from `input` (its first line).
    pub fn read(input: impl BufRead, role: Role, run: &RunId) -> Result<Self, RoleSpecError> {
        let mut line = Vec::new();
        let n = input.take(ROLE_SPEC_MAX as u64 + 1).read_until(b'\n', &mut line)?;
        if n == 0 {
            return Err(RoleSpecError::Missing);
        }
        if n > ROLE_SPEC_MAX {
            return Err(RoleSpecError::TooLong);
        }
        let spec: RoleSpec = serde_json::from_slice(&line)?;
        if spec.version != ROLE_SPEC_VERSION {
            return Err(RoleSpecError::Version { got: spec.version });
        }
        if spec.role != role || spec.run != *run {
            return Err(RoleSpecError::Mismatch {
                spec_role: spec.role,
                spec_run: spec.run,
                role,
                run: run.clone(),
            });
        }
        Ok(spec)
    }

    /// The run spec of this process, with its own signal flag.
    pub fn run_spec(&self, termination: Termination) -> RunSpec {
        RunSpec {
            run: self.run.clone(),
            options: self.options.clone(),
            secret: self.secret.clone(),
            termination,
        }
    }
}

/// The secret as 64 hex digits in the spec.
mod hex_secret {
    use formation_link::RunSecret;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(s: &RunSecret, ser: S) -> Result<S::Ok, S::Error> {
        ser.serialize_str(&s.to_hex())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<RunSecret, D::Error> {
        let text = String::deserialize(de)?;
        RunSecret::from_hex(&text, "the launcher's spec").map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use formation_link::WaitStrategy;

    use super::*;
    use crate::realtime::ClockMode;

    fn spec() -> RoleSpec {
        RoleSpec {
            version: ROLE_SPEC_VERSION,
            run: RunId::new("r1").unwrap(),
            role: Role::Agent(2),
            options: SharedOptions {
                scenario: "configs/ch7-case1.toml".into(),
                overrides: formation_scenario::Overrides {
                    dt: Some(5e-4),
                    t_final: None,
                    integrator: Some("rk4".into()),
                },
                method: Some(formation_core::method::MethodKind::Projection),
                wait: WaitStrategy::DEFAULT,
                timeout: Duration::from_millis(2500),
                clock: ClockMode::Realtime,
            },
            secret: RunSecret::generate().unwrap(),
            dir: "/tmp/run".into(),
            log_stderr: true,
            transport: "zenoh".into(),
            transport_options: serde_json::json!({"listen": ["tcp/127.0.0.1:1"]}),
        }
    }

    #[test]
    fn a_spec_reads_back_as_written_and_the_secret_stays_out_of_debug() {
        let s = spec();
        let line = s.to_line();
        assert!(line.ends_with('\n') && line.matches('\n').count() == 1);
        let back = RoleSpec::read(line.as_bytes(), Role::Agent(2), &s.run).unwrap();
        assert_eq!(back.options, s.options);
        assert_eq!(back.secret, s.secret);
        assert_eq!(back.transport_options, s.transport_options);
        assert!(!format!("{back:?}").contains(&s.secret.to_hex()[..16]));
    }

    #[test]
    fn a_wrong_spec_is_refused_saying_why() {
        let s = spec();
        let line = s.to_line();
        let e = RoleSpec::read(line.as_bytes(), Role::Agent(1), &s.run).unwrap_err().to_string();
        assert!(e.contains("agent-2") && e.contains("agent-1"), "{e}");
        let e = RoleSpec::read(&b""[..], Role::Agent(2), &s.run).unwrap_err().to_string();
        assert!(e.contains("no spec"), "{e}");
        let old = line.replace("\"version\":1", "\"version\":0");
        let e = RoleSpec::read(old.as_bytes(), Role::Agent(2), &s.run).unwrap_err().to_string();
        assert!(e.contains("version 0"), "{e}");
        let extra = line.replacen('{', "{\"nice\":1,", 1);
        let e = RoleSpec::read(extra.as_bytes(), Role::Agent(2), &s.run).unwrap_err().to_string();
        assert!(e.contains("unknown field"), "{e}");
        let long = vec![b' '; ROLE_SPEC_MAX + 10];
        assert!(matches!(RoleSpec::read(&long[..], Role::Agent(2), &s.run), Err(RoleSpecError::TooLong)));
    }
}
