//! Who is in the run: every process declares a Zenoh liveliness token
//! `formation/<run>/member/<role>/<instance>` ([`Member::name`]) for as long as its session
//! lives, and every process subscribes to the run's tokens (with history). A token goes away
//! when its process closes its session, when the process dies (its TCP connection closes), or
//! when its host stops answering for a lease ([`crate::options::DEFAULT_LEASE`]); all three read
//! as [`Evidence::Vanished`], since Zenoh does not tell them apart.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use formation_link::ids::{Member, Peer};
use formation_link::transport::{Evidence, PeerGone};

/// How long an exact peer (known from the handshake) may stay unseen before it counts as gone:
/// its token travels on its own and may arrive after its first frames.
const UNSEEN_GRACE: Duration = Duration::from_secs(1);

/// The members seen so far and whether their tokens are still there.
#[derive(Debug, Default)]
pub(crate) struct Members {
    alive: Mutex<HashMap<Member, bool>>,
    unseen_since: Mutex<HashMap<Member, Instant>>,
}

impl Members {
    /// A token appeared (`true`) or went away (`false`).
    pub(crate) fn update(&self, m: Member, alive: bool) {
        self.alive.lock().unwrap_or_else(|p| p.into_inner()).insert(m, alive);
    }

    /// The first of `peers` that is gone (see [`formation_link::transport::Link::check_peers`]).
    pub(crate) fn check(&self, peers: &[Peer]) -> Result<(), PeerGone> {
        let table = self.alive.lock().unwrap_or_else(|p| p.into_inner());
        for p in peers {
            let mut seen = false;
            let mut alive = false;
            for (m, &a) in table.iter() {
                if p.matches(m) {
                    seen = true;
                    alive |= a;
                }
            }
            if alive {
                continue;
            }
            let gone = PeerGone { peer: *p, evidence: Evidence::Vanished };
            if seen {
                return Err(gone);
            }
            if let Some(instance) = p.instance {
                let m = Member { role: p.role, instance };
                let mut unseen = self.unseen_since.lock().unwrap_or_else(|p| p.into_inner());
                if unseen.entry(m).or_insert_with(Instant::now).elapsed() > UNSEEN_GRACE {
                    return Err(gone);
                }
            }
        }
        Ok(())
    }
}

/// The key of `m`'s token in the run with key prefix `prefix` (`formation/<run>`).
pub(crate) fn token_key(prefix: &str, m: &Member) -> String {
    format!("{prefix}/member/{}", m.name())
}

/// The member a token key names, if it is one.
pub(crate) fn member_of(prefix: &str, key: &str) -> Option<Member> {
    Member::parse(key.strip_prefix(prefix)?.strip_prefix("/member/")?)
}

/// Shared by the subscriber callback and the link.
pub(crate) type SharedMembers = Arc<Members>;

#[cfg(test)]
mod tests {
    use super::*;
    use formation_link::ids::Role;

    #[test]
    fn peers_are_gone_once_seen_and_vanished_and_exact_ones_when_never_seen() {
        let ms = Members::default();
        let a = Member { role: Role::Agent(1), instance: 7 };
        assert!(ms.check(&[Peer::any(Role::Agent(1))]).is_ok(), "never seen: not started yet");
        assert!(ms.check(&[Peer::exactly(a)]).is_ok(), "exact, unseen: within the grace");
        ms.update(a, true);
        assert!(ms.check(&[Peer::any(Role::Agent(1)), Peer::exactly(a)]).is_ok());
        let b = Member { role: Role::Agent(1), instance: 8 };
        ms.update(b, true);
        ms.update(a, false);
        assert!(ms.check(&[Peer::any(Role::Agent(1))]).is_ok(), "another process holds the role");
        let e = ms.check(&[Peer::exactly(a)]).unwrap_err();
        assert_eq!((e.peer, e.evidence), (Peer::exactly(a), Evidence::Vanished));
        let prefix = "formation/r1";
        assert_eq!(member_of(prefix, &token_key(prefix, &a)), Some(a));
        assert_eq!(member_of(prefix, "formation/r2/member/agent-1/0000000000000007"), None);
    }
}
