//! [`Zenoh`]: the runtime's [`Transport`] over Zenoh sessions, for the processes of a run on any
//! hosts.
//!
//! Every channel of the runtime is one key expression, `formation/<run>/<channel>` (`up/<k>`,
//! `down/<k>`, `rec`, `status`, `ctl`), and a frame travels as the payload of one put, its bytes
//! unchanged ([`formation_link::protocol::wire`] is the only format). Publishers are reliable
//! (TCP) with blocking congestion control, so a full queue slows the sender instead of dropping;
//! they are `express` (sent at once, not batched), since every stage waits for them. Zenoh keeps
//! per-publisher order over one route; no history is asked for. Subscriber callbacks copy each
//! payload into this process's [`Inbox`]; the runtime's `recv_*` drain it and `wait` blocks on its
//! condition variable. Liveness: [`crate::liveness`].

use std::sync::Arc;
use std::time::Instant;

use formation_link::ids::{Member, Peer, Role, RunId};
use formation_link::protocol::wire::MAX_FRAME;
use formation_link::transport::{
    AgentLink, AgentPlan, CoordinatorLink, CoordinatorPlan, Link, PeerGone, Transport, TransportError,
    BLOB_CAPACITY, RECORD_CAPACITY,
};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use crate::inbox::Inbox;
use crate::liveness::{member_of, token_key, Members, SharedMembers};
use crate::options::ZenohOptions;

/// Unread frames a stage channel holds per sender before a flood is cut (lock step keeps a
/// sender within two).
const STAGE_QUEUE: usize = 1024;

/// The Zenoh transport.
#[derive(Debug, Clone, Default)]
pub struct Zenoh {
    options: ZenohOptions,
}

impl Zenoh {
    /// A transport with these endpoints and keys.
    pub fn new(options: ZenohOptions) -> Self {
        Self { options }
    }

    /// The options.
    pub fn options(&self) -> &ZenohOptions {
        &self.options
    }
}

/// The key prefix of a run.
pub fn run_prefix(run: &RunId) -> String {
    format!("formation/{run}")
}

fn open_err(what: &str, e: impl std::fmt::Display) -> TransportError {
    TransportError::Open(format!("{what}: {e}"))
}

/// A process's session, its token, its liveliness subscriber and its inbox: what every link
/// shares. Dropping it closes the session (other processes see the token go).
struct Joined {
    me: Member,
    prefix: String,
    session: Session,
    inbox: Arc<Inbox>,
    members: SharedMembers,
    _token: LivelinessToken,
    _subscribers: Vec<Subscriber<()>>,
}

impl Joined {
    fn open(options: &ZenohOptions, run: &RunId, me: Member) -> Result<Self, TransportError> {
        let cfg = options.config(me.role).map_err(|e| TransportError::Config(e.to_string()))?;
        let session = zenoh::open(cfg).wait().map_err(|e| open_err("opening the Zenoh session", e))?;
        let prefix = run_prefix(run);
        let inbox = Arc::new(Inbox::default());
        let members: SharedMembers = Arc::new(Members::default());
        let (m2, i2, p2) = (Arc::clone(&members), Arc::clone(&inbox), prefix.clone());
        let live = session
            .liveliness()
            .declare_subscriber(format!("{prefix}/member/**"))
            .history(true)
            .callback(move |s: Sample| {
                if let Some(m) = member_of(&p2, s.key_expr().as_str()) {
                    m2.update(m, s.kind() == SampleKind::Put);
                    i2.event();
                }
            })
            .wait()
            .map_err(|e| open_err("subscribing to the run's members", e))?;
        let token = session
            .liveliness()
            .declare_token(token_key(&prefix, &me))
            .wait()
            .map_err(|e| open_err("declaring this process's liveliness token", e))?;
        members.update(me, true);
        Ok(Self { me, prefix, session, inbox, members, _token: token, _subscribers: vec![live] })
    }

    fn key(&self, channel: &str) -> String {
        format!("{}/{channel}", self.prefix)
    }

    fn publisher(&self, channel: &str) -> Result<Channel, TransportError> {
        let key = self.key(channel);
        let p = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| open_err(&format!("publishing on {key}"), e))?;
        Ok(Channel { name: channel.to_string(), publisher: p })
    }

    /// Subscribes to `channel` into a new inbox queue; returns its index.
    fn subscribe(&mut self, channel: &str, cap: usize, wakes: bool) -> Result<usize, TransportError> {
        let ch = self.inbox.channel(channel, cap, wakes);
        let inbox = Arc::clone(&self.inbox);
        let key = self.key(channel);
        let s = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |s: Sample| inbox.push(ch, s.payload().to_bytes().into_owned()))
            .wait()
            .map_err(|e| open_err(&format!("subscribing to {key}"), e))?;
        self._subscribers.push(s);
        Ok(ch)
    }

    fn wait(&self, until: Instant) -> bool {
        self.inbox.wait(until)
    }

    fn close(self) {
        let Self { session, _subscribers, _token, .. } = self;
        drop(_subscribers);
        drop(_token);
        if let Err(e) = session.close().wait() {
            tracing::warn!("closing the Zenoh session: {e}");
        }
    }
}

/// One output channel.
struct Channel {
    name: String,
    publisher: Publisher<'static>,
}

impl Channel {
    fn send(&self, frame: &[u8]) -> Result<(), TransportError> {
        if frame.len() > MAX_FRAME {
            return Err(TransportError::TooLarge {
                channel: self.name.clone(),
                len: frame.len(),
                max: MAX_FRAME,
            });
        }
        self.publisher
            .put(frame)
            .wait()
            .map_err(|e| TransportError::Send { channel: self.name.clone(), reason: e.to_string() })
    }
}

struct ZenohAgent {
    j: Joined,
    up_own: Channel,
    rec: Channel,
    status: Channel,
    ups: Vec<usize>,
    down: Option<usize>,
    ctl: usize,
}

impl AgentLink for ZenohAgent {
    fn send_up(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.up_own.send(frame)
    }
    fn send_record(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.rec.send(frame)
    }
    fn send_status(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.status.send(frame)
    }
    fn recv_up(&mut self, index: usize, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.ups.get(index).is_some_and(|&ch| self.j.inbox.pop(ch, buf)))
    }
    fn recv_down(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.down.is_some_and(|ch| self.j.inbox.pop(ch, buf)))
    }
    fn recv_control(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.j.inbox.pop(self.ctl, buf))
    }
}

struct ZenohCoordinator {
    j: Joined,
    downs: Vec<Channel>,
    ctl: Channel,
    ups: Vec<usize>,
    rec: usize,
    status: usize,
}

/// `Link` of a role's endpoints: every role waits on and judges its peers through its session.
macro_rules! link_through_session {
    ($($role:ty),*) => {$(
        impl Link for $role {
            fn me(&self) -> Member {
                self.j.me
            }
            fn wait(&mut self, until: Instant) -> Result<bool, TransportError> {
                Ok(self.j.wait(until))
            }
            fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
                self.j.members.check(peers)
            }
        }
    )*};
}

link_through_session!(ZenohAgent, ZenohCoordinator);

impl CoordinatorLink for ZenohCoordinator {
    fn send_down(&mut self, robot: u32, frame: &[u8]) -> Result<(), TransportError> {
        match self.downs.get(robot as usize) {
            Some(c) => c.send(frame),
            None => Err(TransportError::Send { channel: format!("down/{robot}"), reason: "not open".into() }),
        }
    }
    fn send_control(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        self.ctl.send(frame)
    }
    fn recv_up(&mut self, robot: u32, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.ups.get(robot as usize).is_some_and(|&ch| self.j.inbox.pop(ch, buf)))
    }
    fn recv_record(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.j.inbox.pop(self.rec, buf))
    }
    fn recv_status(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        Ok(self.j.inbox.pop(self.status, buf))
    }
}

impl Transport for Zenoh {
    fn name(&self) -> &'static str {
        "zenoh"
    }

    fn agent<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &AgentPlan,
        f: impl FnOnce(&mut dyn AgentLink) -> R,
    ) -> Result<R, TransportError> {
        let n = plan.degrees.len();
        let mut j = Joined::open(&self.options, run, me)?;
        // Inputs first, so that nothing sent to this process after its hello is missed.
        let ups = plan
            .neighbours
            .iter()
            .map(|k| j.subscribe(&format!("up/{k}"), STAGE_QUEUE, true))
            .collect::<Result<Vec<_>, _>>()?;
        let down = if plan.downlink {
            Some(j.subscribe(&format!("down/{}", plan.robot), STAGE_QUEUE, true)?)
        } else {
            None
        };
        let ctl = j.subscribe("ctl", BLOB_CAPACITY * 4, true)?;
        let mut link = ZenohAgent {
            up_own: j.publisher(&format!("up/{}", plan.robot))?,
            rec: j.publisher("rec")?,
            status: j.publisher("status")?,
            ups,
            down,
            ctl,
            j,
        };
        tracing::debug!(robot = plan.robot, robots = n, "zenoh endpoints open");
        let r = f(&mut link);
        let ZenohAgent { j, .. } = link;
        j.close();
        Ok(r)
    }

    fn coordinator<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &CoordinatorPlan,
        f: impl FnOnce(&mut dyn CoordinatorLink) -> R,
    ) -> Result<R, TransportError> {
        debug_assert_eq!(me.role, Role::Coordinator);
        let n = plan.n();
        let mut j = Joined::open(&self.options, run, me)?;
        let ups = if plan.uplinks {
            (0..n)
                .map(|k| j.subscribe(&format!("up/{k}"), STAGE_QUEUE, true))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let rec = j.subscribe("rec", (RECORD_CAPACITY * 2).max(1024) * n.max(1), false)?;
        let status = j.subscribe("status", BLOB_CAPACITY * (n + 2), true)?;
        let downs = if plan.downlinks {
            (0..n).map(|k| j.publisher(&format!("down/{k}"))).collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        let mut link = ZenohCoordinator { ctl: j.publisher("ctl")?, downs, ups, rec, status, j };
        let r = f(&mut link);
        let ZenohCoordinator { j, .. } = link;
        j.close();
        Ok(r)
    }

    fn check_resources(&self, plan: &CoordinatorPlan) -> Result<(), TransportError> {
        let _ = plan;
        // The configuration is checked before any process starts (a bad endpoint or a missing
        // certificate is said once, here, rather than by every process).
        self.options.config(Role::Coordinator).map(|_| ()).map_err(|e| TransportError::Config(e.to_string()))
    }
}
