//! Points that move: the target and the obstacles of a scenario.
//!
//! A [`Motion`] is fixed, at constant velocity from a start, or piecewise linear through
//! waypoints `(t_k, p_k)` (held before the first and after the last). Its velocity jumps at the
//! waypoints: those times are kinks, made step boundaries exactly like the kinks of constraint
//! schedules (THESIS_NOTES item 14), and [`Motion::at`] evaluates the branch that contains the
//! step's start, so a stage evaluated at the kink (the last stage of the step ending there) sees
//! the segment it integrates.

use serde::{Deserialize, Serialize};

use crate::time::Instant;
use crate::Vec2;

/// How a point moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// At rest at this point.
    Fixed(Vec2),
    /// `p(t) = start + velocity · t`.
    Linear {
        /// Position at t = 0.
        start: Vec2,
        /// Constant velocity.
        velocity: Vec2,
    },
    /// Piecewise linear through `(t_k, p_k)`, times strictly increasing; held at the first point
    /// before `t_0` and at the last after the last time.
    Waypoints(Vec<(f64, Vec2)>),
}

/// Position and velocity of a moving point at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionState {
    /// Position.
    pub position: Vec2,
    /// Velocity.
    pub velocity: Vec2,
}

/// A motion that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A coordinate or a time is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which number (`"start"`, `"velocity"`, `"waypoint 2"`, …).
        what: String,
    },
    /// Waypoint times must increase strictly.
    #[error("waypoint {index} at t = {t} is not after waypoint {} at t = {previous}", index - 1)]
    TimeOrder {
        /// Index of the offending waypoint.
        index: usize,
        /// Its time.
        t: f64,
        /// The previous waypoint's time.
        previous: f64,
    },
    /// A path needs at least one waypoint.
    #[error("a waypoint path needs at least one waypoint")]
    Empty,
}

impl From<Vec2> for Motion {
    fn from(p: Vec2) -> Self {
        Motion::Fixed(p)
    }
}

fn finite(v: Vec2) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

impl Motion {
    /// Checks finiteness and (for waypoints) at least one point and strictly increasing times.
    pub fn validate(&self) -> Result<(), MotionError> {
        let bad = |what: &str| MotionError::NonFinite { what: what.to_string() };
        match self {
            Motion::Fixed(p) => finite(*p).then_some(()).ok_or_else(|| bad("position")),
            Motion::Linear { start, velocity } => {
                if !finite(*start) {
                    return Err(bad("start"));
                }
                finite(*velocity).then_some(()).ok_or_else(|| bad("velocity"))
            }
            Motion::Waypoints(w) => {
                if w.is_empty() {
                    return Err(MotionError::Empty);
                }
                for (k, &(t, p)) in w.iter().enumerate() {
                    if !(t.is_finite() && finite(p)) {
                        return Err(bad(&format!("waypoint {k}")));
                    }
                    if k > 0 && t <= w[k - 1].0 {
                        return Err(MotionError::TimeOrder { index: k, t, previous: w[k - 1].0 });
                    }
                }
                Ok(())
            }
        }
    }

    /// Whether the point never moves (a single waypoint counts as fixed).
    pub fn is_fixed(&self) -> bool {
        match self {
            Motion::Fixed(_) => true,
            Motion::Linear { velocity, .. } => *velocity == Vec2::zeros(),
            Motion::Waypoints(w) => w.windows(2).all(|p| p[0].1 == p[1].1),
        }
    }

    /// The times where the velocity jumps (the waypoints' times; none otherwise).
    pub fn kinks(&self) -> impl Iterator<Item = f64> + '_ {
        let w: &[(f64, Vec2)] = match self {
            Motion::Waypoints(w) => w,
            _ => &[],
        };
        w.iter().map(|&(t, _)| t)
    }

    /// Position and velocity at `at.t`, on the branch that contains `at.step_start`.
    #[inline]
    pub fn at(&self, at: Instant) -> MotionState {
        match self {
            Motion::Fixed(p) => MotionState { position: *p, velocity: Vec2::zeros() },
            Motion::Linear { start, velocity } => {
                MotionState { position: start + velocity * at.t, velocity: *velocity }
            }
            Motion::Waypoints(w) => {
                // Number of waypoints at or before the step start selects the segment.
                let k = w.iter().take_while(|(t, _)| *t <= at.step_start).count();
                if w.is_empty() {
                    // Invalid (rejected by `validate`): nowhere, rather than a panic.
                    MotionState { position: Vec2::repeat(f64::NAN), velocity: Vec2::zeros() }
                } else if k == 0 {
                    MotionState { position: w[0].1, velocity: Vec2::zeros() }
                } else if k == w.len() {
                    MotionState { position: w[k - 1].1, velocity: Vec2::zeros() }
                } else {
                    let (t0, p0) = w[k - 1];
                    let (t1, p1) = w[k];
                    let velocity = (p1 - p0) / (t1 - t0);
                    MotionState { position: p0 + velocity * (at.t - t0), velocity }
                }
            }
        }
    }

    /// Position at `at` (see [`Motion::at`]).
    #[inline]
    pub fn position(&self, at: Instant) -> Vec2 {
        self.at(at).position
    }

    /// Position at t = 0.
    pub fn start(&self) -> Vec2 {
        self.position(Instant::at(0.0))
    }

    /// The same motion shifted by `d` (a shape's reference point to its centre, …).
    pub fn shifted(&self, d: Vec2) -> Motion {
        match self {
            Motion::Fixed(p) => Motion::Fixed(p + d),
            Motion::Linear { start, velocity } => Motion::Linear { start: start + d, velocity: *velocity },
            Motion::Waypoints(w) => Motion::Waypoints(w.iter().map(|&(t, p)| (t, p + d)).collect()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_interpolate_hold_and_take_the_branch_of_the_step_start() {
        let m = Motion::Waypoints(vec![(1.0, Vec2::new(0.0, 0.0)), (3.0, Vec2::new(4.0, 0.0))]);
        assert_eq!(m.at(Instant::at(0.5)), MotionState { position: Vec2::zeros(), velocity: Vec2::zeros() });
        let mid = m.at(Instant::at(2.0));
        assert_eq!((mid.position, mid.velocity), (Vec2::new(2.0, 0.0), Vec2::new(2.0, 0.0)));
        // The last stage of the step that ends at the last waypoint still moves ...
        let end = m.at(Instant { t: 3.0, step_start: 2.999 });
        assert_eq!((end.position, end.velocity), (Vec2::new(4.0, 0.0), Vec2::new(2.0, 0.0)));
        // ... and the step starting there holds.
        assert_eq!(m.at(Instant::at(3.0)).velocity, Vec2::zeros());
        assert_eq!(m.kinks().collect::<Vec<_>>(), [1.0, 3.0]);
        assert!(!m.is_fixed());
    }

    #[test]
    fn validation_names_the_problem() {
        let w = Motion::Waypoints(vec![(0.0, Vec2::zeros()), (0.0, Vec2::new(1.0, 0.0))]);
        assert_eq!(w.validate(), Err(MotionError::TimeOrder { index: 1, t: 0.0, previous: 0.0 }));
        assert_eq!(Motion::Waypoints(vec![]).validate(), Err(MotionError::Empty));
        let l = Motion::Linear { start: Vec2::zeros(), velocity: Vec2::new(f64::NAN, 0.0) };
        assert!(matches!(l.validate(), Err(MotionError::NonFinite { .. })));
        assert!(Motion::Fixed(Vec2::new(1.0, 2.0)).validate().is_ok());
    }
}
