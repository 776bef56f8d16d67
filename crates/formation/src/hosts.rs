//! `formation launch --hosts hosts.toml`: where each process of a run runs.
//!
//! ```toml
//! port = 7447                      # the coordinator's port (default 7447)
//! exe = "/opt/formation/formation" # the executable on every host (default: this one's path)
//!
//! [coordinator]
//! address = "169.254.20.1"         # where it listens; agents connect here
//! prefix = "ssh base"              # or ["ip", "netns", "exec", "base"]; omitted: this host
//!
//! [[agent]]                        # one per robot, in scenario order
//! prefix = "ssh robot0"
//! ```
//!
//! The launcher starts every role as `<prefix…> <exe> <role> …`, with the run's secret on its
//! standard input (ssh forwards it), and keeps each one's log in the local run folder (the
//! process logs to its standard error, which the prefix brings back).

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A command prefix, as one string split at white space or as a list of words.
#[derive(Debug, Clone, Deserialize, PartialEq, Eq)]
#[serde(untagged)]
pub enum Prefix {
    /// `"ssh robot3"`.
    Line(String),
    /// `["ip", "netns", "exec", "robot3"]`.
    Words(Vec<String>),
}

impl Prefix {
    /// The words of the prefix.
    pub fn words(&self) -> Vec<String> {
        match self {
            Prefix::Line(s) => s.split_whitespace().map(str::to_owned).collect(),
            Prefix::Words(w) => w.clone(),
        }
    }
}

/// One role's host.
#[derive(Debug, Clone, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Host {
    /// The host's address (the coordinator listens there; an agent's is informative).
    pub address: Option<String>,
    /// The command that runs a command on that host (omitted: this host).
    pub prefix: Option<Prefix>,
}

impl Host {
    /// The prefix's words (empty: this host).
    pub fn prefix_words(&self) -> Vec<String> {
        self.prefix.as_ref().map(Prefix::words).unwrap_or_default()
    }
}

/// A hosts file.
#[derive(Debug, Clone, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Hosts {
    /// The coordinator's port.
    #[serde(default = "default_port")]
    pub port: u16,
    /// The executable on every host.
    pub exe: Option<PathBuf>,
    /// The coordinator.
    pub coordinator: Host,
    /// One per robot, in scenario order.
    #[serde(default, rename = "agent")]
    pub agents: Vec<Host>,
}

fn default_port() -> u16 {
    7447
}

/// Why a hosts file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum HostsError {
    /// Unreadable.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not a hosts file.
    #[error("{path}: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Robots and agents disagree.
    #[error("{path} lists {got} agents; the scenario has {want} robots: give one [[agent]] per robot")]
    Count {
        /// The file.
        path: PathBuf,
        /// Listed.
        got: usize,
        /// Robots.
        want: usize,
    },
    /// No coordinator address.
    #[error("{path}: [coordinator] needs an address (agents connect to it)")]
    NoAddress {
        /// The file.
        path: PathBuf,
    },
}

impl Hosts {
    /// Reads and checks `path` for a team of `robots`.
    pub fn load(path: &Path, robots: usize) -> Result<Self, HostsError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| HostsError::Read { path: path.to_path_buf(), source })?;
        let h: Hosts = toml::from_str(&text)
            .map_err(|e| HostsError::Parse { path: path.to_path_buf(), reason: e.to_string() })?;
        if h.agents.len() != robots {
            return Err(HostsError::Count { path: path.to_path_buf(), got: h.agents.len(), want: robots });
        }
        if h.coordinator.address.as_deref().is_none_or(str::is_empty) {
            return Err(HostsError::NoAddress { path: path.to_path_buf() });
        }
        Ok(h)
    }

    /// The coordinator's endpoint over `protocol` (`tls` or `tcp`).
    pub fn endpoint(&self, protocol: &str) -> String {
        let addr = self.coordinator.address.as_deref().unwrap_or_default();
        if addr.contains(':') && !addr.starts_with('[') {
            format!("{protocol}/[{addr}]:{}", self.port)
        } else {
            format!("{protocol}/{addr}:{}", self.port)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hosts_file_names_every_role() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("hosts.toml");
        std::fs::write(
            &p,
            "port = 9000\n[coordinator]\naddress = \"169.254.1.1\"\nprefix = [\"ip\", \"netns\", \"exec\", \"c\"]\n\
             [[agent]]\nprefix = \"ssh  robot0\"\n[[agent]]\naddress = \"169.254.1.3\"\n",
        )
        .unwrap();
        let h = Hosts::load(&p, 2).unwrap();
        assert_eq!(h.endpoint("tls"), "tls/169.254.1.1:9000");
        assert_eq!(h.coordinator.prefix_words(), ["ip", "netns", "exec", "c"]);
        assert_eq!(h.agents[0].prefix_words(), ["ssh", "robot0"]);
        assert!(h.agents[1].prefix_words().is_empty(), "no prefix: this host");
        assert!(matches!(Hosts::load(&p, 3), Err(HostsError::Count { got: 2, want: 3, .. })));
        std::fs::write(&p, "[coordinator]\nprefix = \"x\"\n").unwrap();
        assert!(matches!(Hosts::load(&p, 0), Err(HostsError::NoAddress { .. })));
        std::fs::write(&p, "[coordinator]\naddress = \"::1\"\nhost = 1\n").unwrap();
        assert!(matches!(Hosts::load(&p, 0), Err(HostsError::Parse { .. })), "unknown fields are refused");
        std::fs::write(&p, "[coordinator]\naddress = \"fe80::1\"\n").unwrap();
        assert_eq!(Hosts::load(&p, 0).unwrap().endpoint("tcp"), "tcp/[fe80::1]:7447");
    }
}
