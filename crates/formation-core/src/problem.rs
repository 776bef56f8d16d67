//! The planning problem: robots, field, how robots follow it, and the formation they keep.

use crate::field::{Drive, Field, Potential};
use crate::formation::Formation;
use crate::motion::Motion;
use crate::robot::Robot;
use crate::time::Instant;
use crate::Vec2;

/// A problem that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// No robots.
    #[error("a problem needs at least one robot")]
    NoRobots,
    /// The formation was built for a different number of robots.
    #[error("the formation is over {formation} robots but the problem has {robots}")]
    RobotCount {
        /// Robots in the formation.
        formation: usize,
        /// Robots in the problem.
        robots: usize,
    },
    /// A robot parameter is out of range.
    #[error("robot {robot}: {name} = {value} must be {expected}")]
    RobotParameter {
        /// Robot index.
        robot: usize,
        /// Parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
}

/// Robots in a potential field, possibly bound by a formation.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The robots, in index order.
    pub robots: Vec<Robot>,
    /// The potential field every robot descends.
    pub field: Field,
    /// How a robot turns the field into its command `u`.
    pub drive: Drive,
    /// Distance constraints (possibly none).
    pub formation: Formation,
    /// The goal, for metrics (distance of the centroid to it), possibly moving.
    pub target: Motion,
}

impl Problem {
    /// Checks robot parameters and that the formation matches the robots.
    pub fn new(
        robots: Vec<Robot>,
        field: Field,
        drive: Drive,
        formation: Formation,
        target: impl Into<Motion>,
    ) -> Result<Self, ProblemError> {
        if robots.is_empty() {
            return Err(ProblemError::NoRobots);
        }
        if formation.n_robots() != robots.len() {
            return Err(ProblemError::RobotCount { formation: formation.n_robots(), robots: robots.len() });
        }
        for (k, r) in robots.iter().enumerate() {
            if !(r.mass.is_finite() && r.mass > 0.0) {
                return Err(ProblemError::RobotParameter {
                    robot: k,
                    name: "mass",
                    value: r.mass,
                    expected: "a positive finite number",
                });
            }
            r.model.check().map_err(|(name, value, expected)| ProblemError::RobotParameter {
                robot: k,
                name,
                value,
                expected,
            })?;
            if !(r.damping.is_finite() && r.damping >= 0.0) {
                return Err(ProblemError::RobotParameter {
                    robot: k,
                    name: "damping",
                    value: r.damping,
                    expected: "a non-negative finite number",
                });
            }
        }
        Ok(Self { robots, field, drive, formation, target: target.into() })
    }

    /// Number of robots.
    pub fn n(&self) -> usize {
        self.robots.len()
    }

    /// The command `u` of a robot at `q` moving at `v`, at `at`: the drive applied to the field
    /// as it is then.
    #[inline]
    pub fn command(&self, q: Vec2, v: Vec2, at: Instant) -> Vec2 {
        self.drive.command_at(&self.field, q, v, at)
    }

    /// The potential at `q` at t = 0.
    pub fn potential(&self, q: Vec2) -> f64 {
        self.field.value(q)
    }

    /// Every time a step must end at: the kinks of the constraint schedules, of the target's
    /// motion and of the obstacles' motions (sorted, each once).
    pub fn kinks(&self) -> Vec<f64> {
        let mut k: Vec<f64> = self.formation.kinks().to_vec();
        k.extend(self.target.kinks());
        k.extend(self.field.kinks());
        k.sort_by(f64::total_cmp);
        k.dedup();
        k
    }

    /// Whether some robot has a heading (a unicycle): the trajectory then has heading columns.
    pub fn has_headings(&self) -> bool {
        self.robots.iter().any(|r| r.model.has_heading())
    }
}
