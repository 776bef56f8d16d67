//! What went wrong with a peer, as a type: the runtime decides and reports with these, never by
//! reading words in a message.

use std::time::Duration;

use crate::ids::Role;
use crate::transport::Evidence;

/// A peer's fault, as seen by one process (and as an agent reports it to the coordinator).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PeerFault {
    /// Its process is gone.
    Gone {
        /// Its role.
        role: Role,
        /// How it was found gone.
        evidence: Evidence,
    },
    /// It is alive (as far as the transport tells) but sent nothing awaited for `silent`.
    Stuck {
        /// Its role.
        role: Role,
        /// How long it was awaited.
        silent: Duration,
    },
    /// It sent something it should not have.
    Protocol {
        /// Its role.
        role: Role,
        /// What.
        what: String,
    },
    /// This process's own transport failed.
    Transport(String),
}

/// "robot 1 (B)" or "the coordinator".
pub fn who(role: Role, names: &[String]) -> String {
    match role {
        Role::Agent(k) => match names.get(k as usize) {
            Some(n) => format!("robot {k} ({n})"),
            None => format!("robot {k}"),
        },
        Role::Coordinator => "the coordinator".into(),
    }
}

impl PeerFault {
    /// The peer at fault, if one is.
    pub fn role(&self) -> Option<Role> {
        match self {
            PeerFault::Gone { role, .. }
            | PeerFault::Stuck { role, .. }
            | PeerFault::Protocol { role, .. } => Some(*role),
            PeerFault::Transport(_) => None,
        }
    }

    /// The fault in words, robots named after the scenario.
    pub fn describe(&self, names: &[String]) -> String {
        match self {
            PeerFault::Gone { role, evidence: Evidence::Dead } => {
                format!("{} died (its process ended without leaving the run)", who(*role, names))
            }
            PeerFault::Gone { role, evidence: Evidence::Vanished } => {
                format!("{} is gone (its process ended or stopped answering)", who(*role, names))
            }
            PeerFault::Stuck { role, silent } => {
                format!("{} is stuck: alive but silent for {:.1} s", who(*role, names), silent.as_secs_f64())
            }
            PeerFault::Protocol { role, what } => format!("{} broke the protocol: {what}", who(*role, names)),
            PeerFault::Transport(e) => format!("the transport failed: {e}"),
        }
    }
}
