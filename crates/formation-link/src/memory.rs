//! An in-process [`Transport`]: every member is a thread of one process, frames are copied
//! through queues under one lock. It keeps the delivery contract of the trait (per-sender order,
//! no loss, no history) and lets tests run agents and the coordinator without processes, and
//! make a member vanish or die on purpose ([`MemoryTransport::kill`]).

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Instant;

use crate::ids::{Member, Peer, Role, RunId};
use crate::transport::{
    AgentLink, AgentPlan, CoordinatorLink, CoordinatorPlan, Evidence, Link, PeerGone, Transport,
    TransportError,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Alive,
    Left,
    Dead,
}

#[derive(Debug, Default)]
struct Hub {
    /// Every member that ever joined, per run.
    members: HashMap<(String, Member), State>,
    /// Queue of (run, channel, receiver).
    queues: HashMap<(String, String, Member), VecDeque<Vec<u8>>>,
    /// Subscribers of (run, channel).
    subscribers: HashMap<(String, String), Vec<Member>>,
}

/// The in-process transport (clone it into every thread of a run).
#[derive(Debug, Clone, Default)]
pub struct MemoryTransport {
    hub: Arc<(Mutex<Hub>, Condvar)>,
}

impl MemoryTransport {
    /// A fresh hub.
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, Hub> {
        self.hub.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Marks `m` of `run` dead (as if killed): peers checking it see [`Evidence::Dead`].
    pub fn kill(&self, run: &RunId, m: Member) {
        self.lock().members.insert((run.to_string(), m), State::Dead);
        self.hub.1.notify_all();
    }

    fn link(&self, run: &RunId, me: Member, inputs: Vec<String>) -> MemoryLink {
        let mut hub = self.lock();
        hub.members.insert((run.to_string(), me), State::Alive);
        for ch in &inputs {
            hub.subscribers.entry((run.to_string(), ch.clone())).or_default().push(me);
            hub.queues.insert((run.to_string(), ch.clone(), me), VecDeque::new());
        }
        MemoryLink { t: self.clone(), run: run.to_string(), me, inputs }
    }
}

/// One member's endpoints.
#[derive(Debug)]
pub struct MemoryLink {
    t: MemoryTransport,
    run: String,
    me: Member,
    inputs: Vec<String>,
}

impl Drop for MemoryLink {
    fn drop(&mut self) {
        let mut hub = self.t.lock();
        let key = (self.run.clone(), self.me);
        if hub.members.get(&key) == Some(&State::Alive) {
            hub.members.insert(key, State::Left);
        }
        for ch in &self.inputs {
            if let Some(subs) = hub.subscribers.get_mut(&(self.run.clone(), ch.clone())) {
                subs.retain(|m| *m != self.me);
            }
            hub.queues.remove(&(self.run.clone(), ch.clone(), self.me));
        }
        drop(hub);
        self.t.hub.1.notify_all();
    }
}

impl MemoryLink {
    fn send(&mut self, channel: &str, frame: &[u8]) -> Result<(), TransportError> {
        let mut hub = self.t.lock();
        let subs = hub.subscribers.get(&(self.run.clone(), channel.to_string())).cloned().unwrap_or_default();
        for s in subs {
            if let Some(q) = hub.queues.get_mut(&(self.run.clone(), channel.to_string(), s)) {
                q.push_back(frame.to_vec());
            }
        }
        drop(hub);
        self.t.hub.1.notify_all();
        Ok(())
    }

    fn recv(&mut self, channel: &str, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        let mut hub = self.t.lock();
        match hub
            .queues
            .get_mut(&(self.run.clone(), channel.to_string(), self.me))
            .and_then(VecDeque::pop_front)
        {
            Some(f) => {
                buf.clear();
                buf.extend_from_slice(&f);
                Ok(true)
            }
            None => Ok(false),
        }
    }
}

impl Link for MemoryLink {
    fn me(&self) -> Member {
        self.me
    }

    fn wait(&mut self, until: Instant) -> Result<bool, TransportError> {
        let hub = self.t.lock();
        let ready = self.inputs.iter().any(|ch| {
            hub.queues.get(&(self.run.clone(), ch.clone(), self.me)).is_some_and(|q| !q.is_empty())
        });
        if ready {
            return Ok(true);
        }
        let left = until.saturating_duration_since(Instant::now());
        let (hub, timeout) = self.t.hub.1.wait_timeout(hub, left).unwrap_or_else(|p| p.into_inner());
        drop(hub);
        Ok(!timeout.timed_out())
    }

    fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
        let hub = self.t.lock();
        for p in peers {
            let mut seen = false;
            let mut alive = false;
            let mut dead = false;
            for ((run, m), st) in &hub.members {
                if *run == self.run && p.matches(m) {
                    seen = true;
                    match st {
                        State::Alive => alive = true,
                        State::Dead => dead = true,
                        State::Left => {}
                    }
                }
            }
            if alive {
                continue;
            }
            if dead {
                return Err(PeerGone { peer: *p, evidence: Evidence::Dead });
            }
            if seen || p.instance.is_some() {
                return Err(PeerGone { peer: *p, evidence: Evidence::Vanished });
            }
        }
        Ok(())
    }
}

/// An agent's endpoints over [`MemoryTransport`].
#[derive(Debug)]
pub struct MemoryAgent {
    link: MemoryLink,
    own_up: String,
    ups: Vec<String>,
    down: Option<String>,
}

impl Link for MemoryAgent {
    fn me(&self) -> Member {
        self.link.me()
    }
    fn wait(&mut self, until: Instant) -> Result<bool, TransportError> {
        self.link.wait(until)
    }
    fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
        self.link.check_peers(peers)
    }
}

impl AgentLink for MemoryAgent {
    fn send_up(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        let ch = self.own_up.clone();
        self.link.send(&ch, frame)
    }
    fn send_record(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.link.send("rec", frame)
    }
    fn send_status(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.link.send("status", frame)
    }
    fn recv_up(&mut self, index: usize, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        match self.ups.get(index).cloned() {
            Some(ch) => self.link.recv(&ch, buf),
            None => Ok(false),
        }
    }
    fn recv_down(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        match self.down.clone() {
            Some(ch) => self.link.recv(&ch, buf),
            None => Ok(false),
        }
    }
    fn recv_control(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        self.link.recv("ctl", buf)
    }
}

/// The coordinator's endpoints over [`MemoryTransport`].
#[derive(Debug)]
pub struct MemoryCoordinator {
    link: MemoryLink,
    plan: CoordinatorPlan,
}

impl Link for MemoryCoordinator {
    fn me(&self) -> Member {
        self.link.me()
    }
    fn wait(&mut self, until: Instant) -> Result<bool, TransportError> {
        self.link.wait(until)
    }
    fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
        self.link.check_peers(peers)
    }
}

impl CoordinatorLink for MemoryCoordinator {
    fn send_down(&mut self, robot: u32, frame: &[u8]) -> Result<(), TransportError> {
        if !self.plan.downlinks || robot as usize >= self.plan.n() {
            return Err(TransportError::Send { channel: format!("down/{robot}"), reason: "not open".into() });
        }
        self.link.send(&format!("down/{robot}"), frame)
    }
    fn send_control(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.link.send("ctl", frame)
    }
    fn recv_up(&mut self, robot: u32, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        if !self.plan.uplinks || robot as usize >= self.plan.n() {
            return Ok(false);
        }
        self.link.recv(&format!("up/{robot}"), buf)
    }
    fn recv_record(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        self.link.recv("rec", buf)
    }
    fn recv_status(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        self.link.recv("status", buf)
    }
}

impl Transport for MemoryTransport {
    fn name(&self) -> &'static str {
        "memory"
    }

    fn agent<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &AgentPlan,
        f: impl FnOnce(&mut dyn AgentLink) -> R,
    ) -> Result<R, TransportError> {
        let ups: Vec<String> = plan.neighbours.iter().map(|j| format!("up/{j}")).collect();
        let down = plan.downlink.then(|| format!("down/{}", plan.robot));
        let mut inputs = ups.clone();
        inputs.extend(down.clone());
        inputs.push("ctl".into());
        let link = self.link(run, me, inputs);
        let mut a = MemoryAgent { link, own_up: format!("up/{}", plan.robot), ups, down };
        Ok(f(&mut a))
    }

    fn coordinator<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &CoordinatorPlan,
        f: impl FnOnce(&mut dyn CoordinatorLink) -> R,
    ) -> Result<R, TransportError> {
        debug_assert_eq!(me.role, Role::Coordinator);
        let mut inputs: Vec<String> = vec!["rec".into(), "status".into()];
        if plan.uplinks {
            inputs.extend((0..plan.n()).map(|k| format!("up/{k}")));
        }
        let link = self.link(run, me, inputs);
        let mut c = MemoryCoordinator { link, plan: plan.clone() };
        Ok(f(&mut c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn frames_reach_subscribers_in_order_and_liveness_follows_members() {
        let t = MemoryTransport::new();
        let run = RunId::new("mem").unwrap();
        let coord = Member { role: Role::Coordinator, instance: 1 };
        let agent = Member { role: Role::Agent(0), instance: 2 };
        let plan = CoordinatorPlan { uplinks: true, downlinks: true, degrees: vec![0] };
        t.coordinator(&run, coord, &plan, |c| {
            let aplan = AgentPlan { robot: 0, neighbours: vec![], downlink: true, degrees: vec![0] };
            let t2 = t.clone();
            let run2 = run.clone();
            let h = std::thread::spawn(move || {
                t2.agent(&run2, agent, &aplan, |a| {
                    a.send_up(b"one").unwrap();
                    a.send_up(b"two").unwrap();
                    let mut buf = Vec::new();
                    let end = Instant::now() + Duration::from_secs(5);
                    while !a.recv_down(&mut buf).unwrap() && Instant::now() < end {
                        a.wait(end).unwrap();
                    }
                    buf
                })
                .unwrap()
            });
            let mut buf = Vec::new();
            let end = Instant::now() + Duration::from_secs(5);
            let mut got = vec![];
            while got.len() < 2 && Instant::now() < end {
                if c.recv_up(0, &mut buf).unwrap() {
                    got.push(buf.clone());
                } else {
                    c.wait(end).unwrap();
                }
            }
            assert_eq!(got, [b"one".to_vec(), b"two".to_vec()]);
            assert!(c.check_peers(&[Peer::exactly(agent)]).is_ok());
            c.send_down(0, b"back").unwrap();
            assert_eq!(h.join().unwrap(), b"back");
            let gone = c.check_peers(&[Peer::exactly(agent)]).unwrap_err();
            assert_eq!(gone.evidence, Evidence::Vanished);
            assert!(c.check_peers(&[Peer::any(Role::Agent(5))]).is_ok(), "never seen: not started yet");
            t.kill(&run, agent);
            assert_eq!(c.check_peers(&[Peer::any(Role::Agent(0))]).unwrap_err().evidence, Evidence::Dead);
        })
        .unwrap();
    }
}
