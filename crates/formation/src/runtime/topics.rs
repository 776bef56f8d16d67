//! The services of a run and their capacities, identical in every process (iceoryx2 refuses to
//! open a service with other limits than it was created with).

use formation_ipc::control::{Control, Status};
use formation_ipc::messages::{Blob, DownMsg, RecMsg, UpMsg};
use formation_ipc::{codec, Limits, OpenError, Participant, PublishError, Topic, TopicOptions, WaitStrategy};

/// Which end of the services a process holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// An agent; `peers` when it receives the other agents' uplinks (Method II and free runs do
    /// not need them for free runs, but II does).
    Agent { peers: bool },
    /// The coordinator; `stages` when it takes part in every stage (Methods I and III).
    Coordinator { stages: bool },
}

/// Open services.
pub struct Topics {
    /// Stage uplinks.
    pub up: Topic<UpMsg>,
    /// Stage downlinks.
    pub down: Topic<DownMsg>,
    /// Step records.
    pub rec: Topic<RecMsg>,
    /// Agent → coordinator blobs.
    pub status: Topic<Blob>,
    /// Coordinator → agent blobs.
    pub ctl: Topic<Blob>,
}

fn options(n: usize, buffer: usize, wait: WaitStrategy, publish: bool, subscribe: bool) -> TopicOptions {
    let mut limits = Limits::for_agents(n);
    limits.subscriber_buffer = buffer;
    let mut o = TopicOptions::new(limits).wait(wait);
    o.publish = publish;
    o.subscribe = subscribe;
    o
}

impl Topics {
    /// Opens every service of the run for `n` agents.
    pub fn open(p: &Participant, n: usize, side: Side, wait: WaitStrategy) -> Result<Self, OpenError> {
        let (agent, peers, stages) = match side {
            Side::Agent { peers } => (true, peers, false),
            Side::Coordinator { stages } => (false, false, stages),
        };
        // Per-publisher queues: an uplink queue holds at most a couple of stages of skew; the
        // coordinator answers n robots per stage; step records must absorb a coordinator that
        // is descheduled for a while.
        Ok(Self {
            up: p.topic("up", options(n, 8, wait, agent, peers || stages))?,
            down: p.topic("down", options(n, 2 * n + 8, wait, !agent, agent))?,
            rec: p.topic("rec", options(n, 4096, wait, agent, !agent))?,
            status: p.topic("status", options(n, 64, wait, agent, !agent))?,
            ctl: p.topic("ctl", options(n, 16, wait, !agent, agent))?,
        })
    }
}

/// A blob that could not be sent or read.
#[derive(Debug, thiserror::Error)]
pub enum BlobError {
    /// Encoding/decoding.
    #[error(transparent)]
    Codec(#[from] codec::CodecError),
    /// Publishing.
    #[error(transparent)]
    Publish(#[from] PublishError),
}

/// Publishes a status from robot `robot`.
pub fn send_status(t: &Topic<Blob>, tag: u64, robot: u32, s: &Status) -> Result<(), BlobError> {
    t.publish(&codec::to_blob(tag, robot, s)?)?;
    Ok(())
}

/// Publishes a control message from the coordinator.
pub fn send_control(t: &Topic<Blob>, tag: u64, c: &Control) -> Result<(), BlobError> {
    t.publish(&codec::to_blob(tag, formation_ipc::messages::COORDINATOR, c)?)?;
    Ok(())
}
