//! Who is who in a run: the [`RunId`] every process of a run shares, the [`Role`] a process
//! plays, and the [`Member`] a process is (its role and a random instance number, so that a
//! second process claiming the same role is a different member and can neither be mistaken for
//! the first nor hide its death).

use core::fmt;
use core::str::FromStr;

use serde::{Deserialize, Serialize};

/// Maximum length of a [`RunId`] in bytes.
pub const RUN_ID_MAX_LEN: usize = 32;

/// Errors of [`RunId::new`] / [`RunId::unique`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunIdError {
    /// The id was empty.
    #[error("run id is empty")]
    Empty,
    /// The id was longer than [`RUN_ID_MAX_LEN`].
    #[error("run id {id:?} is {len} bytes long, at most {RUN_ID_MAX_LEN} are allowed")]
    TooLong {
        /// The rejected id.
        id: String,
        /// Its length in bytes.
        len: usize,
    },
    /// The id contained a character outside `[A-Za-z0-9_-]`.
    #[error("run id {id:?} contains {ch:?}; only [A-Za-z0-9_-] are allowed")]
    InvalidChar {
        /// The rejected id.
        id: String,
        /// The first offending character.
        ch: char,
    },
}

/// Identifier of one run of a formation: a short ASCII string matching `[A-Za-z0-9_-]{1,32}`.
///
/// All processes of a run agree on it; the launcher generates it ([`RunId::unique`]) and passes
/// it to the children on the command line. It is public (it names services and files): what a
/// process may do in a run is decided by the run's secret (see [`crate::secret`]), not by
/// knowing its id.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct RunId(String);

impl RunId {
    /// Validates `id` and wraps it.
    pub fn new(id: &str) -> Result<Self, RunIdError> {
        if id.is_empty() {
            return Err(RunIdError::Empty);
        }
        if id.len() > RUN_ID_MAX_LEN {
            return Err(RunIdError::TooLong { id: id.to_owned(), len: id.len() });
        }
        if let Some(ch) = id.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-')) {
            return Err(RunIdError::InvalidChar { id: id.to_owned(), ch });
        }
        Ok(Self(id.to_owned()))
    }

    /// Generates a fresh id `<tag>-<pid>-<nanos>` (hex), unique on this machine for practical
    /// purposes. `tag` is truncated so that the result fits in [`RUN_ID_MAX_LEN`]; characters
    /// outside `[A-Za-z0-9_-]` are dropped from it.
    pub fn unique(tag: &str) -> Result<Self, RunIdError> {
        use std::sync::atomic::{AtomicU32, Ordering};
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let count = COUNTER.fetch_add(1, Ordering::Relaxed);
        // Mix the counter in so that two calls within one clock tick still differ.
        let suffix =
            format!("{:x}-{:x}", std::process::id(), (nanos & 0xffff_ffff_ffff) ^ ((count as u64) << 40));
        let room = RUN_ID_MAX_LEN.saturating_sub(suffix.len() + 1);
        let tag: String =
            tag.chars().filter(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '-').take(room).collect();
        if tag.is_empty() {
            Self::new(&suffix)
        } else {
            Self::new(&format!("{tag}-{suffix}"))
        }
    }

    /// The id as a string slice.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The tag every message of this run carries: SipHash-1-3 of the id under a fixed zero key
    /// (the same in every process; `siphasher` is the frames' MAC already). It keeps runs apart;
    /// it authenticates nothing (see [`crate::secret`] for that).
    pub fn tag(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = siphasher::sip::SipHasher13::new_with_keys(0, 0);
        h.write(self.0.as_bytes());
        h.finish()
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Debug for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "RunId({})", self.0)
    }
}

impl FromStr for RunId {
    type Err = RunIdError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

impl TryFrom<String> for RunId {
    type Error = RunIdError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        Self::new(&s)
    }
}

impl From<RunId> for String {
    fn from(id: RunId) -> Self {
        id.0
    }
}

impl AsRef<str> for RunId {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

/// The part a process plays in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Role {
    /// Robot / agent number `i` (0-based, scenario order).
    Agent(u32),
    /// The coordinator process.
    Coordinator,
}

/// Sender id of the coordinator in a frame header (agents send their robot index).
pub const COORDINATOR_ID: u32 = u32::MAX;

/// Sender id of a tool (`formation steer`) in a frame header.
pub const TOOL_ID: u32 = u32::MAX - 1;

impl Role {
    /// The sender id this role writes into frame headers: its robot index, or
    /// [`COORDINATOR_ID`].
    pub fn sender_id(self) -> u32 {
        match self {
            Role::Agent(i) => i,
            Role::Coordinator => COORDINATOR_ID,
        }
    }

    /// The robot of an agent.
    pub fn robot(self) -> Option<usize> {
        match self {
            Role::Agent(i) => Some(i as usize),
            Role::Coordinator => None,
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Role::Agent(i) => write!(f, "agent-{i}"),
            Role::Coordinator => f.write_str("coordinator"),
        }
    }
}

/// A name that is no [`Role`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is not a role (expected \"coordinator\" or \"agent-<k>\")")]
pub struct RoleParseError(pub String);

impl FromStr for Role {
    type Err = RoleParseError;
    /// Parses `coordinator` or `agent-<k>` (the [`Display`](fmt::Display) form).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "coordinator" {
            return Ok(Role::Coordinator);
        }
        s.strip_prefix("agent-")
            .filter(|k| {
                !k.is_empty()
                    && k.bytes().all(|b| b.is_ascii_digit())
                    && (k.len() == 1 || !k.starts_with('0'))
            })
            .and_then(|k| k.parse().ok())
            .map(Role::Agent)
            .ok_or_else(|| RoleParseError(s.to_owned()))
    }
}

/// One process of a run: its role and a random instance number drawn at start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Member {
    /// What it does.
    pub role: Role,
    /// Which process claiming that role it is (random, never 0).
    pub instance: u64,
}

impl Member {
    /// `role` with a fresh random instance number.
    pub fn new(role: Role) -> std::io::Result<Self> {
        let mut b = [0u8; 8];
        crate::secret::fill_random(&mut b)?;
        Ok(Self { role, instance: u64::from_le_bytes(b).max(1) })
    }

    /// `<role>/<instance as 16 hex digits>`: the name a transport gives this member (under the
    /// run's own namespace).
    pub fn name(&self) -> String {
        format!("{}/{:016x}", self.role, self.instance)
    }

    /// Parses [`Member::name`]'s form.
    pub fn parse(s: &str) -> Option<Self> {
        let (role, inst) = s.split_once('/')?;
        if inst.len() != 16 {
            return None;
        }
        Some(Self { role: role.parse().ok()?, instance: u64::from_str_radix(inst, 16).ok()? })
    }
}

impl fmt::Display for Member {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({:016x})", self.role, self.instance)
    }
}

/// A peer a process waits for: a role, and once known (after the handshake) the exact member.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Peer {
    /// Its role.
    pub role: Role,
    /// Its instance, once known; `None` matches any process in that role.
    pub instance: Option<u64>,
}

impl Peer {
    /// Any process in `role`.
    pub fn any(role: Role) -> Self {
        Self { role, instance: None }
    }

    /// Exactly `m`.
    pub fn exactly(m: Member) -> Self {
        Self { role: m.role, instance: Some(m.instance) }
    }

    /// Whether `m` is this peer.
    pub fn matches(&self, m: &Member) -> bool {
        m.role == self.role && self.instance.is_none_or(|i| i == m.instance)
    }
}

impl fmt::Display for Peer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.instance {
            Some(i) => write!(f, "{} ({i:016x})", self.role),
            None => write!(f, "{}", self.role),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_id_validation() {
        assert!(RunId::new("abc_DEF-123").is_ok());
        assert_eq!(RunId::new(""), Err(RunIdError::Empty));
        assert!(matches!(RunId::new(&"a".repeat(33)), Err(RunIdError::TooLong { len: 33, .. })));
        assert!(RunId::new(&"a".repeat(32)).is_ok());
        assert!(matches!(RunId::new("a/b"), Err(RunIdError::InvalidChar { ch: '/', .. })));
        assert!(matches!(RunId::new("a.b"), Err(RunIdError::InvalidChar { ch: '.', .. })));
        assert!(matches!(RunId::new("ä"), Err(RunIdError::InvalidChar { .. })));
    }

    #[test]
    fn unique_ids_are_valid_and_distinct() {
        let a = RunId::unique("a-very-long-tag-that-must-be-truncated").unwrap();
        let b = RunId::unique("a-very-long-tag-that-must-be-truncated").unwrap();
        assert_ne!(a, b);
        assert!(a.as_str().len() <= RUN_ID_MAX_LEN);
        assert!(RunId::unique("").is_ok());
        assert!(RunId::unique("spaces and ü").is_ok());
    }

    #[test]
    fn roles_and_members_parse_back() {
        for r in [Role::Coordinator, Role::Agent(0), Role::Agent(17)] {
            assert_eq!(r.to_string().parse::<Role>().unwrap(), r);
            let m = Member { role: r, instance: 0x0123_4567_89ab_cdef };
            assert_eq!(Member::parse(&m.name()), Some(m));
        }
        for bad in ["", "agent-", "agent-x", "agent-01", "agent--1", "Coordinator", "agent-99999999999"] {
            assert!(bad.parse::<Role>().is_err(), "{bad}");
        }
        assert_eq!(Member::parse("agent-1/12"), None);
        assert_eq!(Member::parse("agent-1"), None);
        let m = Member::new(Role::Agent(2)).unwrap();
        assert_ne!(m.instance, Member::new(Role::Agent(2)).unwrap().instance);
        assert!(Peer::any(Role::Agent(2)).matches(&m));
        assert!(Peer::exactly(m).matches(&m));
        assert!(!Peer::exactly(Member { instance: m.instance ^ 1, ..m }).matches(&m));
    }

    #[test]
    fn serde_round_trip_validates() {
        let run: RunId = serde_json::from_str("\"ok-1\"").unwrap();
        assert_eq!(run.as_str(), "ok-1");
        assert!(serde_json::from_str::<RunId>("\"not ok\"").is_err());
        assert_eq!(serde_json::to_string(&run).unwrap(), "\"ok-1\"");
    }
}
