//! The protocol of a multi-process run, one module per direction (as dora does):
//!
//! - [`agent_to_agent`]: a robot's stage uplink, read by its constraint neighbours (Method II);
//! - [`agent_to_coordinator`]: the same uplink read by the coordinator (Methods I and III), the
//!   step records of the trajectory, and the status blobs (hello, failure, done);
//! - [`coordinator_to_agent`]: the per-robot downlink of a stage and the control blobs (start,
//!   refusal, flow-control acknowledgements, stop);
//! - [`control`]: requests of tools outside the team (steering a running real-time run).
//!
//! Every message travels as one frame encoded by [`wire`], the only place where bytes are
//! produced or parsed: an explicit little-endian layout with a version, the run's tag, the
//! sender, a per-sender sequence number and a MAC keyed with the run's secret. A decode checks
//! all of it and the body's layout; what the message means (its step and stage, the robot it is
//! for) is checked by the receiver against what it awaits ([`check_stage`]), so that a stray,
//! late, duplicated or forged frame is a protocol error naming the sender, never data.

pub mod agent_to_agent;
pub mod agent_to_coordinator;
pub mod control;
pub mod coordinator_to_agent;
pub mod wire;

/// Version of the protocol; the handshake refuses agents with another one. 3: framed wire
/// format with MACs and sequence numbers, membership by instance, flow-controlled records.
pub const PROTOCOL_VERSION: u32 = 3;

/// What a stage message claims and what the receiver awaits, for [`check_stage`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageKey {
    /// The step (1-based).
    pub step: u64,
    /// The stage within it (0-based).
    pub stage: u32,
    /// The stage time.
    pub t: f64,
}

/// Why a stage message is not the one awaited.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StageMismatch {
    /// Another step or stage.
    #[error("sent step {got_step} stage {got_stage} while the receiver is at step {step} stage {stage}")]
    Stage {
        /// Awaited step.
        step: u64,
        /// Awaited stage.
        stage: u32,
        /// Received step.
        got_step: u64,
        /// Received stage.
        got_stage: u32,
    },
    /// The right stage evaluated at another time.
    #[error("evaluated stage {stage} of step {step} at t = {got} instead of {want}")]
    Time {
        /// Step.
        step: u64,
        /// Stage.
        stage: u32,
        /// Received time.
        got: f64,
        /// Awaited time.
        want: f64,
    },
}

/// The one check of an incoming stage message used by agents and the coordinator: `got` must be
/// exactly the awaited step and stage (`want`); with `check_time`, at exactly the awaited time
/// (uplinks carry their stage time, downlinks do not).
pub fn check_stage(got: StageKey, want: StageKey, check_time: bool) -> Result<(), StageMismatch> {
    if got.step != want.step || got.stage != want.stage {
        return Err(StageMismatch::Stage {
            step: want.step,
            stage: want.stage,
            got_step: got.step,
            got_stage: got.stage,
        });
    }
    if check_time && got.t.to_bits() != want.t.to_bits() {
        return Err(StageMismatch::Time { step: want.step, stage: want.stage, got: got.t, want: want.t });
    }
    Ok(())
}

/// The global index of a stage: `step · stages + stage`.
pub fn stage_index(step: u64, stage: u32, stages: usize) -> u64 {
    step * stages as u64 + u64::from(stage)
}

/// Counts a frame that no member of the run vouches for ([`wire::WireError::verified`] is
/// false: MAC, run tag or layout) and logs it with the channel and the sender it claims: the
/// first ten, then at every power of two, so a flood of forged frames cannot fill the log. Such
/// a frame cannot be told apart from an intruder's, so it is never blamed on the channel's owner.
pub fn note_ignored(count: &mut u64, channel: &str, frame: &[u8], e: &wire::WireError) {
    *count += 1;
    if *count <= 10 || count.is_power_of_two() {
        let claimed = match wire::claimed_sender(frame) {
            Some(crate::ids::COORDINATOR_ID) => "the coordinator".to_string(),
            Some(crate::ids::TOOL_ID) => "a tool".to_string(),
            Some(k) => format!("robot {k}"),
            None => "nobody (too short to say)".to_string(),
        };
        tracing::warn!(
            ignored = *count,
            channel,
            "ignored a frame on {channel} claiming to come from {claimed}: {e}"
        );
    }
}
