//! The fixed-layout messages of a formation run, shared by every process.
//!
//! Hot path (one per robot per integration stage), zero-copy `#[repr(C)]`:
//! - [`UpMsg`]: a robot's uplink of one stage (robot k's own service `formation/<run>/up/<k>`);
//! - [`DownMsg`]: the coordinator's answer to one robot for one stage (`formation/<run>/down/<k>`);
//! - [`RecMsg`]: a robot's state after a completed step, for the trajectory (`formation/<run>/rec`).
//!
//! Variable-size data (handshake, control, reports) travels as a [`Blob`] whose bytes are
//! produced by [`crate::codec`] only.
//!
//! Every message carries the run tag, the step and the stage it belongs to; a receiver treats a
//! message for another run, step or stage as a protocol error, never as data.

use iceoryx2::prelude::ZeroCopySend;

/// Version of the protocol; the handshake refuses agents with another one. 2: per-robot `up/<k>`
/// and `down/<k>` services instead of one shared `up` and `down`.
pub const PROTOCOL_VERSION: u32 = 2;

/// 64-bit FNV-1a of a run id: the tag every message carries.
pub fn run_tag(run: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in run.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A robot's message of one stage: position and two method-defined pairs (see
/// `formation_core::method::Uplink`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct UpMsg {
    /// [`run_tag`] of the run.
    pub run_tag: u64,
    /// Step (1-based: the step being taken).
    pub step: u64,
    /// Stage within the step (0-based).
    pub stage: u32,
    /// Sending robot.
    pub robot: u32,
    /// Stage time.
    pub t: f64,
    /// Position.
    pub q: [f64; 2],
    /// First pair.
    pub a: [f64; 2],
    /// Second pair.
    pub b: [f64; 2],
}

/// The coordinator's answer to one robot for one stage (see `formation_core::method::Downlink`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct DownMsg {
    /// [`run_tag`] of the run.
    pub run_tag: u64,
    /// Step.
    pub step: u64,
    /// Stage.
    pub stage: u32,
    /// Addressed robot.
    pub robot: u32,
    /// First pair.
    pub a: [f64; 2],
    /// Second pair.
    pub b: [f64; 2],
}

/// A robot's state slice after a completed step (step 0: the initial state).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct RecMsg {
    /// [`run_tag`] of the run.
    pub run_tag: u64,
    /// Steps completed.
    pub step: u64,
    /// Sending robot.
    pub robot: u32,
    /// Number of used entries of `state`.
    pub len: u32,
    /// Time after the step.
    pub t: f64,
    /// The robot's state slice (its first `len` entries): 4 for a point mass, 5 for an offset
    /// unicycle (`formation_core::robot::MAX_STATE_LEN`), one spare.
    pub state: [f64; 6],
}

/// Capacity of a [`Blob`].
pub const BLOB_CAPACITY: usize = 2048;

/// Variable-size data encoded by [`crate::codec`], in a fixed-size envelope.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Blob {
    /// [`run_tag`] of the run.
    pub run_tag: u64,
    /// Sender: robot index, or `u32::MAX` for the coordinator.
    pub sender: u32,
    /// Number of used bytes.
    pub len: u32,
    /// The encoded bytes (first `len`).
    pub bytes: [u8; BLOB_CAPACITY],
}

/// Sender id of the coordinator in a [`Blob`].
pub const COORDINATOR: u32 = u32::MAX;
