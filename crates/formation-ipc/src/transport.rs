//! [`Iceoryx2`]: the runtime's [`Transport`] over iceoryx2 shared memory, for the processes of a
//! run on one host.
//!
//! Every channel of the runtime is one iceoryx2 publish-subscribe service plus an event service
//! of the same name (`formation/<run>/<channel>`); a frame travels as a fixed-size byte array
//! (the stage and record channels carry [`SmallFrame`]s, the blob channels [`BlobFrame`]s; the
//! frame's header says how many bytes are used). A waiting process blocks in an iceoryx2
//! `WaitSet`, with the caller's deadline: on the listeners of all its inputs, or of the one
//! uplink a lock-step wait is for and its control input ([`Inputs::Up`]). Liveness is read from
//! iceoryx2's node registry and `/proc` (each process is one node named after its member).
//!
//! Capacities ([`Limits::for_ports`]) are sized to the ports each channel really has, with one
//! spare publisher or subscriber where a duplicate process must be able to connect (so that the
//! runtime's handshake refuses it, rather than iceoryx2).

use std::time::{Duration, Instant};

use formation_link::ids::{Member, Peer, RunId};
use formation_link::protocol::wire::{HEADER_LEN, MAC_LEN, MAX_FRAME, MAX_SMALL_FRAME};
use formation_link::transport::{
    AgentLink, AgentPlan, CoordinatorLink, CoordinatorPlan, Evidence, Inputs, Link, PeerGone, RunClaim,
    Transport, TransportError, BLOB_CAPACITY, RECORD_CAPACITY,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSet, WaitSetGuard};

use crate::limits::Limits;
use crate::liveness::{DeathEvidence, Liveness};
use crate::participant::Participant;
use crate::resources;
use crate::topic::{Topic, TopicOptions};

/// The bytes of a frame as they lie in shared memory: on cache lines of their own (64-byte
/// aligned, a multiple of 64 long), so that a publisher writing the next frame never shares a
/// line with a reader still taking the last one on the other core.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[repr(align(64))]
pub struct Frame<const N: usize>(pub [u8; N]);

/// A frame of a stage or record channel.
pub type SmallFrame = Frame<MAX_SMALL_FRAME>;
/// A frame of a blob channel.
pub type BlobFrame = Frame<MAX_FRAME>;

/// The iceoryx2 transport (one host).
#[derive(Debug, Clone, Copy, Default)]
pub struct Iceoryx2;

/// Subscriber queue of a stage channel per publisher: a lock-step sender is at most two frames
/// ahead of its reader; the rest is headroom.
const STAGE_BUFFER: usize = 8;

fn small_options(limits: Limits, buffer: usize, publish: bool, notify: bool) -> TopicOptions {
    let mut l = limits;
    l.subscriber_buffer = buffer;
    l.history = 0;
    let mut o = TopicOptions::new(l);
    o.publish = publish;
    o.subscribe = !publish;
    o.notify = notify;
    o
}

/// `up/<k>`: the robot (and a duplicate) publish; its neighbours, the coordinator and a spare
/// subscribe.
fn up_limits(deg: u32) -> Limits {
    Limits::for_ports(2, deg as usize + 2)
}

/// `down/<k>`: the coordinator (and a duplicate) publish; the agent and a spare subscribe.
fn down_limits() -> Limits {
    Limits::for_ports(2, 2)
}

/// Many-to-one channels (`rec`, `status`): every agent, a duplicate and a tool publish; the
/// coordinator and a spare subscribe.
fn many_limits(n: usize) -> Limits {
    Limits::for_ports(n + 2, 2)
}

/// `ctl`: the coordinator (and a duplicate) publish; every agent and two spares subscribe.
fn ctl_limits(n: usize) -> Limits {
    Limits::for_ports(2, n + 2)
}

/// How often a full node listing is made (between listings peers are checked by pid in
/// `/proc`): at least every second, and every 50 ms per robot beyond, so that the listings of all
/// processes together cost O(n) rather than O(n²) per second (a listing reads one file per
/// process).
pub fn full_liveness_interval(n: usize) -> Duration {
    Duration::from_millis((50 * n as u64).max(1000))
}

fn open_err(e: impl std::fmt::Display) -> TransportError {
    TransportError::Open(e.to_string())
}

/// Copies the used bytes of a received fixed-size frame into `buf`: the header's body length,
/// clamped to the array (a bogus length is then caught by the decoder's checks).
fn take_frame(frame: &[u8], buf: &mut Vec<u8>) {
    let used = if frame.len() >= HEADER_LEN {
        let mut len = [0u8; 4];
        len.copy_from_slice(&frame[32..36]);
        (HEADER_LEN + MAC_LEN).saturating_add(u32::from_le_bytes(len) as usize).min(frame.len())
    } else {
        frame.len()
    };
    buf.clear();
    buf.extend_from_slice(&frame[..used]);
}

fn publish<const N: usize>(t: &Topic<Frame<N>>, frame: &[u8]) -> Result<(), TransportError> {
    if frame.len() > N {
        return Err(TransportError::TooLarge { channel: t.topic().to_owned(), len: frame.len(), max: N });
    }
    let mut a = Frame([0u8; N]);
    a.0[..frame.len()].copy_from_slice(frame);
    t.publish(&a)
        .map(|_| ())
        .map_err(|e| TransportError::Send { channel: t.topic().to_owned(), reason: e.to_string() })
}

fn receive<const N: usize>(t: &Topic<Frame<N>>, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
    match t.try_recv_with(|a| take_frame(&a.0, buf)) {
        Ok(got) => Ok(got.is_some()),
        Err(e) => Err(TransportError::Receive { channel: t.topic().to_owned(), reason: e.to_string() }),
    }
}

/// A wait set with the listeners it drains.
struct Set<'a> {
    waitset: &'a WaitSet<ipc::Service>,
    attached: Vec<(WaitSetGuard<'a, 'a, ipc::Service>, &'a Listener<ipc::Service>)>,
}

impl<'a> Set<'a> {
    fn new(
        waitset: &'a WaitSet<ipc::Service>,
        listeners: impl IntoIterator<Item = &'a Listener<ipc::Service>>,
    ) -> Result<Self, TransportError> {
        let mut attached = Vec::new();
        for l in listeners {
            attached.push((waitset.attach_notification(l).map_err(open_err)?, l));
        }
        Ok(Self { waitset, attached })
    }

    /// Waits at most `timeout` (zero: only looks) and consumes the notifications of every
    /// listener that has one, or the wait set would wake at once again; true if one had. A
    /// notifier-dead event wakes the waiter too; the runtime's next liveness check then sees who
    /// died.
    fn process(&self, timeout: Duration) -> Result<bool, TransportError> {
        let mut woken = false;
        self.waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    for (guard, listener) in &self.attached {
                        if id.has_event_from(guard) {
                            woken = true;
                            let _ = listener.try_wait(|_| {});
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(|e| TransportError::Receive { channel: "wait set".into(), reason: format!("{e:?}") })?;
        Ok(woken)
    }
}

/// How a process waits: a wait set over all its input listeners ([`Inputs::All`]), and one
/// over its control input and the one uplink a focused wait is for ([`Inputs::Up`]), kept
/// attached while the focus stays (the coordinator of a lock-step run waits for robot 0's
/// uplink stage after stage). Only the listeners a wait is for are drained, so the senders of
/// the others, whose notification stays pending, send no wake-up until it is consumed.
struct Waits<'a> {
    me: Member,
    all: Set<'a>,
    one: Set<'a>,
    /// The uplink listeners, indexed as the link's `recv_up`.
    ups: Vec<Option<&'a Listener<ipc::Service>>>,
    /// The uplink attached last to `one`.
    focus: Option<u32>,
    liveness: Liveness,
}

impl<'a> Waits<'a> {
    fn new(
        me: Member,
        [all, one]: [&'a WaitSet<ipc::Service>; 2],
        ups: Vec<Option<&'a Listener<ipc::Service>>>,
        others: Vec<&'a Listener<ipc::Service>>,
        control: &'a Listener<ipc::Service>,
        liveness: Liveness,
    ) -> Result<Self, TransportError> {
        let every = ups.iter().flatten().copied().chain(others).chain([control]);
        let all = Set::new(all, every)?;
        let one = Set::new(one, [control])?;
        Ok(Self { me, all, one, ups, focus: None, liveness })
    }

    /// The set a wait on `on` blocks in: for an uplink, the control set with that uplink's
    /// listener attached last (re-attached only when the focus moves).
    fn set(&mut self, on: Inputs) -> Result<&Set<'a>, TransportError> {
        let Inputs::Up(i) = on else { return Ok(&self.all) };
        let Some(&Some(l)) = self.ups.get(i as usize) else { return Ok(&self.all) };
        if self.focus != Some(i) {
            if self.focus.take().is_some() {
                self.one.attached.pop();
            }
            let waitset: &'a WaitSet<ipc::Service> = self.one.waitset;
            self.one.attached.push((waitset.attach_notification(l).map_err(open_err)?, l));
            self.focus = Some(i);
        }
        Ok(&self.one)
    }

    fn wait(&mut self, until: Instant, on: Inputs) -> Result<bool, TransportError> {
        let timeout = until.saturating_duration_since(Instant::now());
        if timeout.is_zero() {
            return Ok(false);
        }
        self.set(on)?.process(timeout)
    }

    fn take_wakeups(&mut self, on: Inputs) -> Result<bool, TransportError> {
        self.set(on)?.process(Duration::ZERO)
    }

    fn check(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
        self.liveness.check_peers(peers).map_err(|(peer, ev)| PeerGone {
            peer,
            evidence: match ev {
                DeathEvidence::Dead => Evidence::Dead,
                DeathEvidence::Vanished => Evidence::Vanished,
            },
        })
    }
}

/// `Link` of a role's endpoints: every role waits and judges its peers through its `Waits`.
macro_rules! link_through_waits {
    ($($role:ident),*) => {$(
        impl Link for $role<'_> {
            fn me(&self) -> Member {
                self.waits.me
            }
            fn wait(&mut self, until: Instant) -> Result<bool, TransportError> {
                self.waits.wait(until, Inputs::All)
            }
            fn wait_on(&mut self, until: Instant, on: Inputs) -> Result<bool, TransportError> {
                self.waits.wait(until, on)
            }
            fn take_wakeups(&mut self, on: Inputs) -> Result<bool, TransportError> {
                self.waits.take_wakeups(on)
            }
            fn learn_pid(&mut self, member: Member, pid: u32) {
                if let Ok(pid) = i32::try_from(pid) {
                    self.waits.liveness.learn(member, pid);
                }
            }
            fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone> {
                self.waits.check(peers)
            }
        }
    )*};
}

link_through_waits!(IpcAgent, IpcCoordinator);

/// An agent's channels.
struct AgentTopics {
    up_own: Topic<SmallFrame>,
    ups: Vec<Topic<SmallFrame>>,
    down: Option<Topic<SmallFrame>>,
    rec: Topic<SmallFrame>,
    status: Topic<BlobFrame>,
    ctl: Topic<BlobFrame>,
}

struct IpcAgent<'a> {
    t: &'a AgentTopics,
    waits: Waits<'a>,
}

impl AgentLink for IpcAgent<'_> {
    fn send_up(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        publish(&self.t.up_own, frame)
    }
    fn send_record(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        publish(&self.t.rec, frame)
    }
    fn send_status(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        publish(&self.t.status, frame)
    }
    fn recv_up(&mut self, index: usize, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        match self.t.ups.get(index) {
            Some(t) => receive(t, buf),
            None => Ok(false),
        }
    }
    fn recv_down(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        match &self.t.down {
            Some(t) => receive(t, buf),
            None => Ok(false),
        }
    }
    fn recv_control(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        receive(&self.t.ctl, buf)
    }
}

/// The coordinator's channels.
struct CoordinatorTopics {
    ups: Vec<Topic<SmallFrame>>,
    downs: Vec<Topic<SmallFrame>>,
    rec: Topic<SmallFrame>,
    status: Topic<BlobFrame>,
    ctl: Topic<BlobFrame>,
}

struct IpcCoordinator<'a> {
    t: &'a CoordinatorTopics,
    waits: Waits<'a>,
}

impl CoordinatorLink for IpcCoordinator<'_> {
    fn send_down(&mut self, robot: u32, frame: &[u8]) -> Result<(), TransportError> {
        match self.t.downs.get(robot as usize) {
            Some(t) => publish(t, frame),
            None => Err(TransportError::Send { channel: format!("down/{robot}"), reason: "not open".into() }),
        }
    }
    fn send_control(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        publish(&self.t.ctl, frame)
    }
    fn recv_up(&mut self, robot: u32, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        match self.t.ups.get(robot as usize) {
            Some(t) => receive(t, buf),
            None => Ok(false),
        }
    }
    fn recv_record(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        receive(&self.t.rec, buf)
    }
    fn recv_status(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError> {
        receive(&self.t.status, buf)
    }
}

fn waitset() -> Result<WaitSet<ipc::Service>, TransportError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(open_err)
}

fn join(run: &RunId, me: Member, n: usize) -> Result<Participant, TransportError> {
    let p = Participant::join_member(run, me)
        .map_err(open_err)?
        .with_full_liveness_interval(full_liveness_interval(n));
    resources::restrict_run_files(run);
    Ok(p)
}

/// Leaves the run: drops this process's node, and if it was the last process of the run (a
/// hand-started role ending on its own, say), removes the files iceoryx2 keeps of it;
/// [`purge_run_files`](crate::purge_run_files) refuses while any other node is alive.
fn leave(run: &RunId, p: Participant) {
    drop(p);
    let _ = crate::purge::purge_run_files(run);
}

impl Transport for Iceoryx2 {
    fn name(&self) -> &'static str {
        "iceoryx2"
    }

    fn agent<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &AgentPlan,
        f: impl FnOnce(&mut dyn AgentLink) -> R,
    ) -> Result<R, TransportError> {
        let n = plan.degrees.len();
        let robot = plan.robot as usize;
        let links = plan.neighbours.len() + usize::from(plan.downlink) + 1;
        resources::ensure_fds(&format!("agent {robot}"), links, n)?;
        let p = join(run, me, n)?;
        let deg = |k: usize| plan.degrees.get(k).copied().unwrap_or(0);
        let topics = AgentTopics {
            up_own: p
                .topic(&format!("up/{robot}"), small_options(up_limits(deg(robot)), STAGE_BUFFER, true, true))
                .map_err(open_err)?,
            ups: plan
                .neighbours
                .iter()
                .map(|&j| {
                    p.topic(
                        &format!("up/{j}"),
                        small_options(up_limits(deg(j as usize)), STAGE_BUFFER, false, true),
                    )
                })
                .collect::<Result<_, _>>()
                .map_err(open_err)?,
            down: if plan.downlink {
                Some(
                    p.topic(
                        &format!("down/{robot}"),
                        small_options(down_limits(), STAGE_BUFFER, false, true),
                    )
                    .map_err(open_err)?,
                )
            } else {
                None
            },
            rec: p
                .topic("rec", small_options(many_limits(n), RECORD_CAPACITY, true, false))
                .map_err(open_err)?,
            status: p
                .topic("status", small_options(many_limits(n), BLOB_CAPACITY, true, true))
                .map_err(open_err)?,
            ctl: p
                .topic("ctl", small_options(ctl_limits(n), BLOB_CAPACITY, false, true))
                .map_err(open_err)?,
        };
        resources::restrict_run_files(run);
        let sets = [waitset()?, waitset()?];
        let ups = topics.ups.iter().map(Topic::listener).collect();
        let down = topics.down.as_ref().and_then(Topic::listener).into_iter().collect();
        let ctl = topics.ctl.listener().ok_or_else(|| open_err("ctl has no listener"))?;
        let waits = Waits::new(me, [&sets[0], &sets[1]], ups, down, ctl, p.liveness())?;
        let mut link = IpcAgent { t: &topics, waits };
        let r = f(&mut link);
        drop(link);
        drop(sets);
        drop(topics);
        leave(run, p);
        Ok(r)
    }

    fn coordinator<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &CoordinatorPlan,
        f: impl FnOnce(&mut dyn CoordinatorLink) -> R,
    ) -> Result<R, TransportError> {
        let n = plan.n();
        let links = if plan.uplinks { 2 * n } else { 0 };
        resources::ensure_fds("coordinator", links, n)?;
        resources::check_shm(plan)?;
        let p = join(run, me, n)?;
        match p.liveness().cleanup_stale(Duration::from_millis(200)) {
            Ok(r) => tracing::debug!(?r, "stale resources"),
            Err(e) => tracing::warn!("cleaning stale resources failed: {e}"),
        }
        let deg = |k: usize| plan.degrees.get(k).copied().unwrap_or(0);
        let topics = CoordinatorTopics {
            ups: if plan.uplinks {
                (0..n)
                    .map(|k| {
                        p.topic(
                            &format!("up/{k}"),
                            small_options(up_limits(deg(k)), STAGE_BUFFER, false, true),
                        )
                    })
                    .collect::<Result<_, _>>()
                    .map_err(open_err)?
            } else {
                Vec::new()
            },
            downs: if plan.downlinks {
                (0..n)
                    .map(|k| {
                        p.topic(&format!("down/{k}"), small_options(down_limits(), STAGE_BUFFER, true, true))
                    })
                    .collect::<Result<_, _>>()
                    .map_err(open_err)?
            } else {
                Vec::new()
            },
            rec: p
                .topic("rec", small_options(many_limits(n), RECORD_CAPACITY, false, false))
                .map_err(open_err)?,
            status: p
                .topic("status", small_options(many_limits(n), BLOB_CAPACITY, false, true))
                .map_err(open_err)?,
            ctl: p.topic("ctl", small_options(ctl_limits(n), BLOB_CAPACITY, true, true)).map_err(open_err)?,
        };
        resources::restrict_run_files(run);
        let sets = [waitset()?, waitset()?];
        let ups = topics.ups.iter().map(Topic::listener).collect();
        let status = topics.status.listener().ok_or_else(|| open_err("status has no listener"))?;
        let waits = Waits::new(me, [&sets[0], &sets[1]], ups, Vec::new(), status, p.liveness())?;
        let mut link = IpcCoordinator { t: &topics, waits };
        let r = f(&mut link);
        drop(link);
        drop(sets);
        drop(topics);
        leave(run, p);
        Ok(r)
    }

    fn check_resources(&self, plan: &CoordinatorPlan) -> Result<(), TransportError> {
        let swept = crate::purge::purge_stale_runs();
        if !swept.is_empty() {
            tracing::info!(runs = swept.len(), "removed the leftovers of crashed runs");
        }
        // The children inherit the launcher's limits: the coordinator, the process with the
        // most services, must fit in them (checked here so the launcher, not only the
        // coordinator's log, says so).
        let n = plan.n();
        resources::ensure_fds("coordinator", if plan.uplinks { 2 * n } else { 0 }, n)?;
        resources::check_shm(plan)
    }

    fn claim(&self, run: &RunId) -> Result<RunClaim, TransportError> {
        crate::claim::claim_run_id(run).map(RunClaim::holding)
    }

    fn cleanup(&self, run: &RunId) -> Result<(), TransportError> {
        let _ = Liveness::new(run).cleanup_stale(Duration::from_millis(200));
        crate::purge::purge_run_files(run)
            .map(|_| ())
            .map_err(|e| TransportError::Cleanup { run: run.clone(), reason: e.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_lie_on_cache_lines_of_their_own() {
        // iceoryx2 lays a payload out by its type: 64-byte alignment and a length that is a
        // multiple of 64 keep every frame of a channel's pool off its neighbours' lines.
        for (align, size) in [
            (core::mem::align_of::<SmallFrame>(), core::mem::size_of::<SmallFrame>()),
            (core::mem::align_of::<BlobFrame>(), core::mem::size_of::<BlobFrame>()),
        ] {
            assert_eq!(align, 64);
            assert_eq!(size % 64, 0, "{size} bytes");
        }
        assert!(core::mem::size_of::<SmallFrame>() >= MAX_SMALL_FRAME);
        assert!(core::mem::size_of::<BlobFrame>() >= MAX_FRAME);
    }

    #[test]
    fn a_received_frame_is_cut_to_its_declared_length() {
        let mut f = [0u8; MAX_SMALL_FRAME];
        f[32..36].copy_from_slice(&48u32.to_le_bytes());
        let mut buf = Vec::new();
        take_frame(&f, &mut buf);
        assert_eq!(buf.len(), HEADER_LEN + 48 + MAC_LEN);
        // A bogus length is clamped to the frame (the decoder then refuses it).
        f[32..36].copy_from_slice(&u32::MAX.to_le_bytes());
        take_frame(&f, &mut buf);
        assert_eq!(buf.len(), MAX_SMALL_FRAME);
    }
}
