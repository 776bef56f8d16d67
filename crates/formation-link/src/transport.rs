//! The seam between the runtime and a transport.
//!
//! A transport moves frames (bytes made by [`crate::protocol::wire`]) between the processes of
//! a run, wakes a waiting process when one arrives, and says whether a peer's process is still
//! there. Everything else — what the frames mean, deadlines, who is stuck, flow control,
//! membership, authentication — is the runtime's, identical over every transport.
//!
//! Each role has its own endpoint set ([`AgentLink`], [`CoordinatorLink`]), built from a plan of
//! the channels it needs, so a role cannot send or receive on a channel it does not own. The
//! channels of a run `<run>`:
//!
//! | channel | sender | receivers |
//! |---|---|---|
//! | `up/<k>` | agent k | its constraint neighbours (Method II), the coordinator (I, III, real time) |
//! | `down/<k>` | coordinator | agent k |
//! | `rec` | every agent | coordinator (no wake-up per frame) |
//! | `status` | every agent (and tools) | coordinator |
//! | `ctl` | coordinator | every agent |
//!
//! Delivery contract: on each channel, the frames of one sender arrive in order and none is
//! dropped or overwritten while the receiver keeps within the capacity the runtime states
//! (stage channels: two frames per sender; `rec`: [`RECORD_CAPACITY`]; `status` and `ctl`:
//! [`BLOB_CAPACITY`]). No history: a receiver that joins late does not get earlier frames.
//! Receivers check sequence numbers, so a transport that broke this would be caught, not
//! believed.
//!
//! A transport lends its endpoints to a closure ([`Transport::agent`],
//! [`Transport::coordinator`]) rather than returning them, so that its resources (and anything
//! that borrows them, such as a wait set over its listeners) live on its own stack and are
//! released, in order, when the closure returns.

use std::time::Instant;

use crate::ids::{Member, Peer, RunId, RunIdError};
use crate::protocol::coordinator_to_agent::RECORD_WINDOW;

/// Frames of one sender the `rec` channel holds unread: the flow-control window plus slack for
/// the records sent while the coordinator's acknowledgement travels.
pub const RECORD_CAPACITY: usize = RECORD_WINDOW as usize + 64;

/// Frames of one sender the `status` and `ctl` channels hold unread.
pub const BLOB_CAPACITY: usize = 64;

/// What a transport holds for a run while it lasts ([`Transport::claim`]); released when dropped.
#[derive(Default)]
pub struct RunClaim(Option<Box<dyn std::any::Any + Send>>);

impl RunClaim {
    /// A claim that holds `what` (a lock, say) until it is dropped.
    pub fn holding(what: impl std::any::Any + Send) -> Self {
        Self(Some(Box::new(what)))
    }
}

impl std::fmt::Debug for RunClaim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "RunClaim(held)" } else { "RunClaim(none)" })
    }
}

/// The channels an agent needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentPlan {
    /// Its robot.
    pub robot: u32,
    /// The robots whose uplinks it reads (Method II: its constraint neighbours; else none), in
    /// the order [`AgentLink::recv_up`] indexes them.
    pub neighbours: Vec<u32>,
    /// Whether it reads its downlink (Methods I and III).
    pub downlink: bool,
    /// The number of constraint neighbours of every robot (sizes the `up/<k>` channels the same
    /// way in every process).
    pub degrees: Vec<u32>,
}

/// The channels the coordinator needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoordinatorPlan {
    /// Whether it reads every robot's uplink (Methods I and III, real time).
    pub uplinks: bool,
    /// Whether it writes every robot's downlink (Methods I and III).
    pub downlinks: bool,
    /// The number of constraint neighbours of every robot.
    pub degrees: Vec<u32>,
}

impl CoordinatorPlan {
    /// Team size.
    pub fn n(&self) -> usize {
        self.degrees.len()
    }
}

/// How a peer was found gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Evidence {
    /// The transport saw the process die (killed, crashed) without leaving the run.
    Dead,
    /// The process was seen before and is no longer there (it exited, or died and was cleaned
    /// up, or its host stopped answering).
    Vanished,
}

/// A peer that is gone.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{peer} is gone ({evidence:?})")]
pub struct PeerGone {
    /// Which.
    pub peer: Peer,
    /// How it was found gone.
    pub evidence: Evidence,
}

/// A transport failure.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// Opening the endpoints failed.
    #[error("cannot open the run's channels: {0}")]
    Open(String),
    /// Sending failed.
    #[error("sending on {channel} failed: {reason}")]
    Send {
        /// The channel.
        channel: String,
        /// Why.
        reason: String,
    },
    /// Receiving or waiting failed.
    #[error("receiving on {channel} failed: {reason}")]
    Receive {
        /// The channel.
        channel: String,
        /// Why.
        reason: String,
    },
    /// A frame too large for its channel.
    #[error("a frame of {len} bytes exceeds the {max} of channel {channel}")]
    TooLarge {
        /// The channel.
        channel: String,
        /// The frame's length.
        len: usize,
        /// The channel's limit.
        max: usize,
    },
    /// Checking peers failed.
    #[error("checking the run's peers failed: {0}")]
    Liveness(String),
    /// The machine lacks what the run needs.
    #[error("{0}")]
    Resources(String),
    /// The transport's options are wrong (an endpoint, a certificate, a configuration file):
    /// said before any process starts, a bad option like any other.
    #[error("{0}")]
    Config(String),
    /// The run id (or another resource of the run) is held by a live run.
    #[error("{0}")]
    InUse(String),
    /// Cleaning up failed.
    #[error("cleaning up run {run}: {reason}")]
    Cleanup {
        /// The run.
        run: RunId,
        /// Why.
        reason: String,
    },
    /// A bad run id.
    #[error(transparent)]
    RunId(#[from] RunIdError),
}

/// The inputs a wait is for ([`Link::wait_on`]).
///
/// A lock-step receiver waits for one frame from each of several senders. Waking for every one
/// costs, per sender and stage, a wake-up the sender sends and the receiver consumes; waking for
/// the first still missing, and taking the others by polling once it is in, costs one (they
/// have usually arrived by then).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inputs {
    /// Every input of the role that wakes (see the channel table).
    All,
    /// One uplink, with the role's control input (an agent's `ctl`, the coordinator's
    /// `status`): the coordinator's `up/<robot>`, or for an agent the neighbour at this index
    /// of [`AgentPlan::neighbours`].
    Up(u32),
}

/// What every endpoint set offers.
pub trait Link {
    /// This process.
    fn me(&self) -> Member;

    /// Blocks until a frame may have arrived on one of this process's inputs (of those that
    /// wake, see the channel table), `until` passes, or a signal interrupts the wait; may return
    /// early. Never blocks past `until`. True when a wake-up ended it (rather than `until` or a
    /// signal).
    fn wait(&mut self, until: Instant) -> Result<bool, TransportError>;

    /// [`Link::wait`] for the frames of `on` only: a transport whose wake-ups cost something
    /// per input (on one host: a datagram from each sender, a read by the receiver) wakes for
    /// nothing else, its role's control input excepted. The default waits on every input.
    fn wait_on(&mut self, until: Instant, on: Inputs) -> Result<bool, TransportError> {
        let _ = on;
        self.wait(until)
    }

    /// Consumes, without blocking, the wake-ups already pending on the inputs of `on`; true if
    /// there were any. A wake-up is pending after a frame was taken by polling before the
    /// process blocked: consuming it first keeps [`Link::wait_on`] from ending at once for a
    /// frame already read. A transport whose waits never end for frames already taken keeps the
    /// default (none pending).
    fn take_wakeups(&mut self, on: Inputs) -> Result<bool, TransportError> {
        let _ = on;
        Ok(false)
    }

    /// The process id of a member admitted to the run (from the handshake; a pid on that
    /// member's host), so that a transport which judges liveness by processes can follow it
    /// without listing the run's members: at tens of processes listing at once, one listing
    /// took seconds and overran a real-time epoch. The default ignores it (across hosts pids
    /// mean nothing).
    fn learn_pid(&mut self, _member: Member, _pid: u32) {}

    /// Fails with the first of `peers` whose process is gone. A peer given by role only is gone
    /// when it was seen and no process holds its role any more, or the transport saw it die;
    /// one given exactly (after the handshake) is gone as soon as that process is.
    fn check_peers(&mut self, peers: &[Peer]) -> Result<(), PeerGone>;
}

/// An agent's endpoints.
pub trait AgentLink: Link {
    /// Publishes on its own `up/<robot>`.
    fn send_up(&mut self, frame: &[u8]) -> Result<(), TransportError>;
    /// Publishes on `rec`.
    fn send_record(&mut self, frame: &[u8]) -> Result<(), TransportError>;
    /// Publishes on `status`.
    fn send_status(&mut self, frame: &[u8]) -> Result<(), TransportError>;
    /// The next frame on the uplink of neighbour `index` (position in
    /// [`AgentPlan::neighbours`]) into `buf`; false if none is waiting.
    fn recv_up(&mut self, index: usize, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
    /// The next frame on its `down/<robot>` into `buf`; false if none (always false without a
    /// downlink).
    fn recv_down(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
    /// The next frame on `ctl` into `buf`; false if none.
    fn recv_control(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
}

/// The coordinator's endpoints.
pub trait CoordinatorLink: Link {
    /// Publishes on `down/<robot>` (only with [`CoordinatorPlan::downlinks`]).
    fn send_down(&mut self, robot: u32, frame: &[u8]) -> Result<(), TransportError>;
    /// Publishes on `ctl`.
    fn send_control(&mut self, frame: &[u8]) -> Result<(), TransportError>;
    /// The next frame on `up/<robot>` into `buf`; false if none (always false without
    /// [`CoordinatorPlan::uplinks`]).
    fn recv_up(&mut self, robot: u32, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
    /// The next frame on `rec` into `buf`; false if none.
    fn recv_record(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
    /// The next frame on `status` into `buf`; false if none.
    fn recv_status(&mut self, buf: &mut Vec<u8>) -> Result<bool, TransportError>;
}

/// A way for the processes of a run to reach each other.
pub trait Transport {
    /// Short name (as `--transport` spells it, or `memory`), for logs and summaries.
    fn name(&self) -> &'static str;

    /// Opens the endpoints of agent `me` per `plan` and runs `f` with them; everything is
    /// released when `f` returns.
    fn agent<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &AgentPlan,
        f: impl FnOnce(&mut dyn AgentLink) -> R,
    ) -> Result<R, TransportError>;

    /// Opens the coordinator's endpoints per `plan` and runs `f` with them.
    fn coordinator<R>(
        &self,
        run: &RunId,
        me: Member,
        plan: &CoordinatorPlan,
        f: impl FnOnce(&mut dyn CoordinatorLink) -> R,
    ) -> Result<R, TransportError>;

    /// Checks, before any process starts, that this machine can carry a run of this shape
    /// (shared memory, file descriptors, …); the error says what is needed and how to get it.
    fn check_resources(&self, plan: &CoordinatorPlan) -> Result<(), TransportError> {
        let _ = plan;
        Ok(())
    }

    /// Claims `run` for one launch before any process starts, so that a second launch under a
    /// live run's id is refused up front ([`TransportError::InUse`]) instead of breaking into
    /// the first run. The claim holds while the returned value lives. The default claims
    /// nothing (a transport whose runs cannot meet each other).
    fn claim(&self, run: &RunId) -> Result<RunClaim, TransportError> {
        let _ = run;
        Ok(RunClaim::default())
    }

    /// Removes what the transport keeps of `run` once every process of it is gone (reaped).
    fn cleanup(&self, run: &RunId) -> Result<(), TransportError> {
        let _ = run;
        Ok(())
    }
}
