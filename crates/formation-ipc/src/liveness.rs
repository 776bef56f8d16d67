//! Peer liveness and stale-resource cleanup, built on iceoryx2's node registry.
//!
//! Every participant owns one iceoryx2 node named after its [`Role`](crate::Role)
//! (`<run>/agent-3`, `<run>/coordinator`). iceoryx2 keeps a lock-file based "monitor token" per
//! node, so [`Node::list`] reports the node of a killed process as `Dead` right away, while a
//! process that exited normally has removed its node. iceoryx2's *blocking* waits never notice
//! either case, which is why the receive loop of [`Topic`](crate::Topic) checks liveness with
//! [`Liveness::check`] every few tens of milliseconds.
//!
//! [`Node::list`] is not cheap: it reads and deserializes every node's details file (≈0.8 ms for
//! 10 nodes on the development machine), and every waiting process of an N-agent run lists N
//! nodes. Between full listings, [`Liveness::check`] therefore only looks at the awaited peers'
//! processes (`/proc/<pid>/stat`, pids taken from the last listing); a listing is made when one
//! of them is gone or a zombie, when a peer's pid is not known yet, and, for peers given by
//! role only, at least every [`Liveness::full_interval`] (default 1 s). A peer given exactly
//! (after the handshake) is followed by its pid until that process is gone: its pid could only
//! be reused after its death, which the next check (every 50–100 ms) sees first.

use std::collections::{HashMap, HashSet};
use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCleanupFailure, NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::*;

use formation_link::ids::{Member, Peer, RunId};

use crate::naming::{member_of, run_config};

/// State of a node as reported by iceoryx2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NodeStatus {
    /// Its process is running.
    Alive,
    /// Its process is gone without having released its resources (killed or crashed).
    Dead,
    /// This process lacks the permissions to tell.
    Inaccessible,
    /// Inconsistent node resources (iceoryx2 bug or tampering).
    Undefined,
}

/// One node of a run, as listed by [`Liveness::nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// Node name (`<run>/agent-3`), `None` if the node details are unreadable.
    pub name: Option<String>,
    /// Process id of the node's owner, if known.
    pub pid: Option<i32>,
    /// iceoryx2's verdict.
    pub status: NodeStatus,
    /// iceoryx2's unique node id (decimal), useful to correlate with files under
    /// `/tmp/iceoryx2/nodes/`.
    pub id: String,
}

/// How a peer was found to be gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeathEvidence {
    /// iceoryx2 lists the peer's node as dead: the process died without cleaning up.
    Dead,
    /// The peer's node was seen before and is no longer listed: the process exited (or died
    /// and someone already removed its stale resources).
    Vanished,
}

/// Errors of listing nodes ([`Liveness::nodes`], [`Liveness::cleanup_stale`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LivenessError {
    /// iceoryx2 failed to list the nodes.
    #[error("listing iceoryx2 nodes failed: {0}")]
    List(#[source] NodeListFailure),
}

/// Errors of [`Liveness::check`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckError {
    /// An awaited peer is gone.
    #[error("peer {name} is dead ({evidence:?})")]
    PeerDead {
        /// Node name of the peer.
        name: String,
        /// Why it is considered dead.
        evidence: DeathEvidence,
    },
    /// Listing the nodes failed.
    #[error(transparent)]
    Liveness(#[from] LivenessError),
}

/// Outcome of [`Liveness::cleanup_stale`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Names (or ids, if the name was unreadable) of dead nodes whose resources were removed
    /// by this call (or concurrently by another process while this call waited).
    pub removed: Vec<String>,
    /// Dead nodes that could not be cleaned up, with the reason.
    pub failed: Vec<(String, NodeCleanupFailure)>,
}

/// A fixed set of named peers, each either *awaited* or not.
///
/// Used by [`Topic::recv_until`](crate::Topic::recv_until): only awaited peers are checked for
/// liveness, so a peer that already delivered what was needed may exit without being reported
/// as dead. Indexing is by position in the name list given to [`PeerSet::new`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerSet {
    names: Vec<String>,
    awaited: Vec<bool>,
    count: usize,
}

impl PeerSet {
    /// A set of peers with the given node names, all awaited.
    pub fn new<I, S>(names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        let count = names.len();
        Self { awaited: vec![true; count], names, count }
    }

    /// Marks every peer as awaited again.
    pub fn await_all(&mut self) {
        self.awaited.iter_mut().for_each(|a| *a = true);
        self.count = self.names.len();
    }

    /// Marks peer `index` as no longer awaited. Returns whether it was awaited; out-of-range
    /// indices return `false`.
    pub fn mark_done(&mut self, index: usize) -> bool {
        match self.awaited.get_mut(index) {
            Some(a) if *a => {
                *a = false;
                self.count -= 1;
                true
            }
            _ => false,
        }
    }

    /// Whether peer `index` is still awaited.
    pub fn is_awaited(&self, index: usize) -> bool {
        self.awaited.get(index).copied().unwrap_or(false)
    }

    /// Position of the peer called `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// True when no peer is awaited any more.
    pub fn is_complete(&self) -> bool {
        self.count == 0
    }

    /// Number of peers still awaited.
    pub fn awaited_count(&self) -> usize {
        self.count
    }

    /// Names of the peers still awaited.
    pub fn awaited(&self) -> impl Iterator<Item = &str> + Clone {
        self.names.iter().zip(&self.awaited).filter(|(_, a)| **a).map(|(n, _)| n.as_str())
    }

    /// All peer names.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// One listing's view of a set of peers.
enum Verdict {
    Alive,
    Dead(Peer),
    Vanished(Peer),
}

/// Liveness monitor for the nodes of one run.
#[derive(Debug, Clone)]
pub struct Liveness {
    run: RunId,
    config: Config,
    name_prefix: String,
    seen: HashSet<String>,
    pids: HashMap<String, i32>,
    last_full: Option<Instant>,
    full_interval: Duration,
    /// Alive members with their pids, from the last full listing.
    members: HashMap<Member, i32>,
    /// Every member ever seen alive.
    seen_members: HashSet<Member>,
}

/// Default of [`Liveness::full_interval`].
pub const DEFAULT_FULL_INTERVAL: Duration = Duration::from_secs(1);

/// Whether process `pid` exists and is neither a zombie nor dead (Linux `/proc`).
fn process_running(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X" && state != "x"),
        Err(_) => false,
    }
}

impl Liveness {
    /// Monitor for `run`, using the run's iceoryx2 configuration ([`run_config`]).
    pub fn new(run: &RunId) -> Self {
        Self::with_config(run, run_config(run))
    }

    /// Monitor for `run` using an explicit iceoryx2 configuration.
    pub fn with_config(run: &RunId, config: Config) -> Self {
        Self {
            run: run.clone(),
            config,
            name_prefix: format!("{run}/"),
            seen: HashSet::new(),
            pids: HashMap::new(),
            last_full: None,
            full_interval: DEFAULT_FULL_INTERVAL,
            members: HashMap::new(),
            seen_members: HashSet::new(),
        }
    }

    /// Longest time [`check`](Self::check) relies on the `/proc` fast path without a full
    /// [`Node::list`]. `Duration::ZERO` makes every check a full listing.
    pub fn full_interval(&self) -> Duration {
        self.full_interval
    }

    /// Sets [`full_interval`](Self::full_interval).
    pub fn set_full_interval(&mut self, interval: Duration) {
        self.full_interval = interval;
    }

    /// The run being monitored.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    fn belongs_to_run(&self, name: &str) -> bool {
        name.starts_with(&self.name_prefix)
    }

    /// Lists the nodes of this run (nodes whose name starts with `<run>/`; nodes with unreadable
    /// details are included with `name: None`, since they live in the run's iceoryx2 domain).
    pub fn nodes(&self) -> Result<Vec<NodeInfo>, LivenessError> {
        let mut out = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            let info = match &state {
                NodeState::Alive(v) => info_of(v, NodeStatus::Alive),
                NodeState::Dead(v) => info_of(v, NodeStatus::Dead),
                NodeState::Inaccessible(id) => NodeInfo {
                    name: None,
                    pid: None,
                    status: NodeStatus::Inaccessible,
                    id: id.value().to_string(),
                },
                NodeState::Undefined(id) => NodeInfo {
                    name: None,
                    pid: None,
                    status: NodeStatus::Undefined,
                    id: id.value().to_string(),
                },
            };
            if info.name.as_deref().is_none_or(|n| self.belongs_to_run(n)) {
                out.push(info);
            }
            CallbackProgression::Continue
        })
        .map_err(LivenessError::List)?;
        Ok(out)
    }

    /// Fails with [`CheckError::PeerDead`] if any of `names` is listed as dead, or was seen
    /// alive before (by this monitor) and is no longer listed. Peers never seen are assumed not
    /// to have started yet. Uses the `/proc` fast path described in the module docs.
    pub fn check_names<'a, I>(&mut self, names: I) -> Result<(), CheckError>
    where
        I: IntoIterator<Item = &'a str> + Clone,
    {
        let fresh = self.last_full.is_some_and(|t| t.elapsed() < self.full_interval);
        // A node of this very process (e.g. in tests) cannot be judged by its pid.
        let own = std::process::id() as i32;
        let looks_alive = |n: &str| self.pids.get(n).is_some_and(|&pid| pid != own && process_running(pid));
        if fresh && names.clone().into_iter().all(looks_alive) {
            return Ok(());
        }
        self.check_names_full(names)
    }

    /// [`check_names`](Self::check_names) without the fast path: always lists the nodes, and
    /// records every live node as seen.
    pub fn check_names_full<'a, I>(&mut self, names: I) -> Result<(), CheckError>
    where
        I: IntoIterator<Item = &'a str>,
    {
        let nodes = self.nodes()?;
        self.last_full = Some(Instant::now());
        for n in &nodes {
            if let (Some(name), Some(pid), NodeStatus::Alive) = (&n.name, n.pid, n.status) {
                self.pids.insert(name.clone(), pid);
            }
        }
        let mut alive: HashSet<&str> = HashSet::new();
        let mut dead: HashSet<&str> = HashSet::new();
        for n in &nodes {
            if let Some(name) = n.name.as_deref() {
                match n.status {
                    NodeStatus::Dead => {
                        dead.insert(name);
                    }
                    // Only a positive "dead" verdict counts as dead.
                    _ => {
                        alive.insert(name);
                    }
                }
            }
        }
        // A positive "dead" verdict is preferred over a vanished peer: when one process dies,
        // others may exit in reaction (and clean it up) before this check runs.
        let mut vanished: Option<&str> = None;
        let mut verdict = Ok(());
        for name in names {
            // A restarted peer may leave a dead predecessor of the same name: alive wins.
            if alive.contains(name) {
                continue;
            }
            if dead.contains(name) {
                verdict = Err(CheckError::PeerDead { name: name.to_owned(), evidence: DeathEvidence::Dead });
                break;
            }
            if vanished.is_none() && self.seen.contains(name) {
                vanished = Some(name);
            }
        }
        if let (Ok(()), Some(name)) = (&verdict, vanished) {
            verdict = Err(CheckError::PeerDead { name: name.to_owned(), evidence: DeathEvidence::Vanished });
        }
        for name in alive {
            if !self.seen.contains(name) {
                self.seen.insert(name.to_owned());
            }
        }
        verdict
    }

    /// [`check_names`](Self::check_names) for the awaited peers of `peers`.
    pub fn check(&mut self, peers: &PeerSet) -> Result<(), CheckError> {
        self.check_names(peers.awaited())
    }

    /// Whether every name in `names` has been seen alive (fails if one of them died).
    pub fn all_alive<'a, I>(&mut self, names: I) -> Result<bool, CheckError>
    where
        I: IntoIterator<Item = &'a str> + Clone,
    {
        self.check_names(names.clone())?;
        Ok(names.into_iter().all(|n| self.seen.contains(n)))
    }

    /// Follows `member` by `pid` (told by the handshake), as if a listing had shown it alive.
    pub fn learn(&mut self, member: Member, pid: i32) {
        self.members.insert(member, pid);
        self.seen_members.insert(member);
    }

    /// Fails with the first of `peers` that is gone, judging members by their node names
    /// (`<run>/<role>/<instance>`, see [`crate::naming`]): a peer given by role is alive while
    /// any process holds the role, dead when the only ones left are listed dead, and gone
    /// (vanished) when it was seen and no longer is; a peer given exactly is gone as soon as
    /// that node is not alive. A positive "dead" verdict of any peer wins over a vanished one.
    /// Uses the `/proc` fast path of [`check_names`](Self::check_names) between full listings.
    pub fn check_peers(&mut self, peers: &[Peer]) -> Result<(), (Peer, DeathEvidence)> {
        let own = std::process::id() as i32;
        // Peers known exactly (after the handshake) are followed by pid for as long as their
        // processes run: a listing would tell nothing more, and at tens of processes listing
        // at once each listing takes 50–170 ms (a real-time agent's 10 ms loop overran by that
        // much every full interval; 30 agents, 2 cores). Peers by role are listed every
        // full_interval.
        let exact = peers.iter().all(|p| p.instance.is_some());
        let fresh = exact || self.last_full.is_some_and(|t| t.elapsed() < self.full_interval);
        if fresh {
            let members = &self.members;
            let ok = peers
                .iter()
                .all(|p| members.iter().any(|(m, &pid)| p.matches(m) && pid != own && process_running(pid)));
            if ok {
                return Ok(());
            }
        }
        // Two listings must agree before a peer counts as vanished: that is negative evidence,
        // and a node being written, or read while the machine is loaded, can be missing from
        // one listing. A dead verdict (positive evidence from iceoryx2) needs one.
        let first = self.judge(peers);
        match first {
            Verdict::Vanished(_) => match self.judge(peers) {
                Verdict::Alive => Ok(()),
                Verdict::Dead(p) => Err((p, DeathEvidence::Dead)),
                Verdict::Vanished(p) => Err((p, DeathEvidence::Vanished)),
            },
            Verdict::Dead(p) => Err((p, DeathEvidence::Dead)),
            Verdict::Alive => Ok(()),
        }
    }

    /// One full listing's verdict on `peers`; [`Verdict::Alive`] when the listing
    /// cannot tell (it failed, or a node's details were unreadable).
    fn judge(&mut self, peers: &[Peer]) -> Verdict {
        // A failed listing (the file system in flux) judges nobody; the next check lists again,
        // and a peer that never answers is caught by the caller's deadline.
        let Ok(nodes) = self.nodes() else { return Verdict::Alive };
        self.last_full = Some(Instant::now());
        self.members.clear();
        let mut listed: Vec<(Member, NodeStatus)> = Vec::new();
        let mut unreadable = false;
        for n in &nodes {
            if n.name.is_none() || matches!(n.status, NodeStatus::Inaccessible | NodeStatus::Undefined) {
                unreadable = true;
            }
            let Some(m) = n.name.as_deref().and_then(|name| member_of(&self.run, name)) else { continue };
            if n.status == NodeStatus::Alive {
                if let Some(pid) = n.pid {
                    self.members.insert(m, pid);
                }
                self.seen_members.insert(m);
            }
            listed.push((m, n.status));
        }
        let mut vanished = None;
        for p in peers {
            let alive = listed.iter().any(|(m, st)| p.matches(m) && *st != NodeStatus::Dead);
            if alive {
                continue;
            }
            if listed.iter().any(|(m, st)| p.matches(m) && *st == NodeStatus::Dead) {
                return Verdict::Dead(*p);
            }
            let seen = self.seen_members.iter().any(|m| p.matches(m));
            if vanished.is_none() && (seen || p.instance.is_some()) && !unreadable {
                vanished = Some(*p);
            }
        }
        vanished.map_or(Verdict::Alive, Verdict::Vanished)
    }

    /// The dead nodes of this run.
    pub fn dead_nodes(&self) -> Result<Vec<NodeInfo>, LivenessError> {
        Ok(self.nodes()?.into_iter().filter(|n| n.status == NodeStatus::Dead).collect())
    }

    /// Removes the stale resources (shared memory, node and service files, registrations in
    /// services) of every dead node of this run, waiting up to `per_node_timeout` for a node that
    /// another process is already cleaning up.
    pub fn cleanup_stale(&self, per_node_timeout: Duration) -> Result<CleanupReport, LivenessError> {
        let mut dead = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Dead(view) = state {
                let name = view.details().as_ref().map(|d| d.name().as_str().to_owned());
                if name.as_deref().is_none_or(|n| self.belongs_to_run(n)) {
                    let label = name.unwrap_or_else(|| view.id().value().to_string());
                    dead.push((label, view));
                }
            }
            CallbackProgression::Continue
        })
        .map_err(LivenessError::List)?;

        let mut report = CleanupReport::default();
        for (label, view) in dead {
            match view.blocking_remove_stale_resources(per_node_timeout) {
                Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => report.removed.push(label),
                Err(e) => report.failed.push((label, e)),
            }
        }
        Ok(report)
    }
}

fn info_of<V: NodeView>(view: &V, status: NodeStatus) -> NodeInfo {
    let details = view.details().as_ref();
    NodeInfo {
        name: details.map(|d| d.name().as_str().to_owned()),
        pid: details.map(|d| d.process_id().value()),
        status,
        id: view.id().value().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peer_set_tracks_awaited() {
        let mut p = PeerSet::new(["a", "b", "c"]);
        assert_eq!(p.awaited_count(), 3);
        assert!(p.mark_done(1));
        assert!(!p.mark_done(1));
        assert!(!p.mark_done(7));
        assert_eq!(p.awaited().collect::<Vec<_>>(), ["a", "c"]);
        assert_eq!(p.position("c"), Some(2));
        p.mark_done(0);
        p.mark_done(2);
        assert!(p.is_complete());
        p.await_all();
        assert_eq!(p.awaited_count(), 3);
    }
}
