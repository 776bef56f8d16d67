//! The time at which a right-hand side is evaluated.

/// A stage time `t` together with the start of the step it belongs to.
///
/// Scheduled constraint lengths are piecewise smooth. The integrator never lets a step straddle
/// a kink (THESIS_NOTES item 14), and every stage of a step evaluates the branch of the schedule
/// that contains the step's start — so a stage evaluated exactly at a kink (the last stage of
/// the step that ends there) still sees the branch it is integrating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instant {
    /// Stage time.
    pub t: f64,
    /// Start of the current step; selects the branch of piecewise schedules.
    pub step_start: f64,
}

impl Instant {
    /// An instant at the start of its own step.
    pub fn at(t: f64) -> Self {
        Self { t, step_start: t }
    }
}
