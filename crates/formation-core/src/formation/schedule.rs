//! Desired constraint lengths over time: constant, linear ramp, piecewise linear.

use serde::{Deserialize, Serialize};

use crate::time::Instant;

/// A desired length `c(t)` with its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LengthState {
    /// c(t)
    pub c: f64,
    /// ċ(t)
    pub c_dot: f64,
    /// c̈(t)
    pub c_ddot: f64,
}

/// The schedule of one desired length.
///
/// A ramp `c0 → c1` over `[t0, t1]` as in (7.5) and (7.9) is the piecewise-linear schedule with
/// knots `(t0, c0), (t1, c1)`; before the first knot and after the last one the length is held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Schedule {
    /// `c(t) = c` for all t.
    Constant(f64),
    /// Linear interpolation between knots `(t_k, c_k)`, strictly increasing in t, held
    /// constant outside them.
    PiecewiseLinear(Vec<(f64, f64)>),
}

/// A schedule that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    /// A length is not strictly positive (or not finite).
    #[error("length {value} at knot {knot} is not a positive finite number")]
    NonPositiveLength {
        /// Knot index (0 for a constant).
        knot: usize,
        /// The offending length.
        value: f64,
    },
    /// Knot times are not strictly increasing and finite.
    #[error("knot times must be finite and strictly increasing (knot {knot} at t = {t})")]
    KnotOrder {
        /// Knot index.
        knot: usize,
        /// Its time.
        t: f64,
    },
    /// A piecewise schedule needs at least one knot.
    #[error("a piecewise-linear schedule needs at least one knot")]
    Empty,
}

impl Schedule {
    /// The ramp `c0 → c1` over `[t0, t1]`.
    pub fn ramp(c0: f64, c1: f64, t0: f64, t1: f64) -> Self {
        Schedule::PiecewiseLinear(vec![(t0, c0), (t1, c1)])
    }

    /// Checks lengths and knot order.
    pub fn validate(&self) -> Result<(), ScheduleError> {
        match self {
            Schedule::Constant(c) => {
                if !(c.is_finite() && *c > 0.0) {
                    return Err(ScheduleError::NonPositiveLength { knot: 0, value: *c });
                }
            }
            Schedule::PiecewiseLinear(knots) => {
                if knots.is_empty() {
                    return Err(ScheduleError::Empty);
                }
                for (k, &(t, c)) in knots.iter().enumerate() {
                    if !(c.is_finite() && c > 0.0) {
                        return Err(ScheduleError::NonPositiveLength { knot: k, value: c });
                    }
                    if !t.is_finite() || (k > 0 && t <= knots[k - 1].0) {
                        return Err(ScheduleError::KnotOrder { knot: k, t });
                    }
                }
            }
        }
        Ok(())
    }

    /// Kinks of the schedule: the times where ċ jumps.
    pub fn kinks(&self) -> &[(f64, f64)] {
        match self {
            Schedule::Constant(_) => &[],
            Schedule::PiecewiseLinear(k) => k,
        }
    }

    /// `c`, `ċ`, `c̈` at `at.t`, on the branch that contains `at.step_start`.
    pub fn eval(&self, at: Instant) -> LengthState {
        match self {
            Schedule::Constant(c) => LengthState { c: *c, c_dot: 0.0, c_ddot: 0.0 },
            Schedule::PiecewiseLinear(knots) => {
                // Number of knots at or before the step start selects the branch.
                let k = knots.iter().take_while(|(t, _)| *t <= at.step_start).count();
                if k == 0 {
                    LengthState { c: knots[0].1, c_dot: 0.0, c_ddot: 0.0 }
                } else if k == knots.len() {
                    LengthState { c: knots[k - 1].1, c_dot: 0.0, c_ddot: 0.0 }
                } else {
                    let (t0, c0) = knots[k - 1];
                    let (t1, c1) = knots[k];
                    let slope = (c1 - c0) / (t1 - t0);
                    LengthState { c: c0 + slope * (at.t - t0), c_dot: slope, c_ddot: 0.0 }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_of_case_3_and_its_kink_branches() {
        let s = Schedule::ramp(2.0, 4.0, 0.0, 4.0);
        let mid = s.eval(Instant::at(2.0));
        assert_eq!((mid.c, mid.c_dot), (3.0, 0.5));
        // The last stage of the step ending at the kink stays on the ramp branch ...
        let end = s.eval(Instant { t: 4.0, step_start: 3.999 });
        assert_eq!((end.c, end.c_dot), (4.0, 0.5));
        // ... and the step starting at the kink is on the constant branch.
        let after = s.eval(Instant::at(4.0));
        assert_eq!((after.c, after.c_dot), (4.0, 0.0));
        assert_eq!(s.eval(Instant::at(-1.0)).c, 2.0);
    }

    #[test]
    fn validation_rejects_bad_schedules() {
        assert!(Schedule::Constant(0.0).validate().is_err());
        assert!(Schedule::PiecewiseLinear(vec![(1.0, 1.0), (1.0, 2.0)]).validate().is_err());
        assert!(Schedule::PiecewiseLinear(vec![]).validate().is_err());
        assert!(Schedule::ramp(2.0, 4.0, 0.0, 4.0).validate().is_ok());
    }
}
