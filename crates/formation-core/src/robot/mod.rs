//! Robot models of chapter 5: point mass (kinematic (5.1), dynamic (5.2)), the unicycle
//! (kinematic (5.12) with the corrected heading, THESIS_NOTES item 7), and the unicycle driven
//! through its offset point ([`OffsetUnicycle`]), which the formation methods take as a point
//! mass.

mod offset;

use serde::{Deserialize, Serialize};

pub use offset::{OffsetUnicycle, WheelCommand, RESYNC_RATE};

use crate::Vec2;

/// How one robot moves under its command `u` (the drive of the field at its position).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum RobotModel {
    /// (5.1): `q̇ = u`. State `[x, y]`.
    PointKinematic,
    /// (5.2): `m q̈ = u − k q̇`. State `[x, y, ẋ, ẏ]`.
    PointDynamic,
    /// (5.12) with the heading of the descent direction `atan2(ẏ_d, ẋ_d)` (item 7):
    /// `ẋ = u₁ cos φ, ẏ = u₁ sin φ, φ̇ = u₂`, `u₁ = k_p (ẋ_d cos φ + ẏ_d sin φ)`,
    /// `u₂ = k_φ wrap(atan2(ẏ_d, ẋ_d) − φ)` with the error wrapped to (−π, π]. State `[x, y, φ]`.
    UnicycleKinematic {
        /// Forward gain `k_p`.
        k_p: f64,
        /// Heading gain `k_φ`.
        k_phi: f64,
    },
    /// A unicycle controlled at its offset point `p = axle + L e(φ)`: `m p̈ = u − k ṗ` (alone or
    /// with the formation's constraint forces), wheel commands from the kinematic map, heading
    /// `φ̇ = ω`. State `[p_x, p_y, ṗ_x, ṗ_y, φ]`.
    OffsetUnicycle(OffsetUnicycle),
}

/// The longest state slice of any robot model: what a robot's step record must hold.
pub const MAX_STATE_LEN: usize = 5;

/// One robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// Name used in messages and outputs (e.g. "A").
    pub name: String,
    /// Mass `m` (used by dynamic models and the constrained methods).
    pub mass: f64,
    /// Viscous damping `k` of (5.2).
    pub damping: f64,
    /// Motion model.
    pub model: RobotModel,
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

impl RobotModel {
    /// Length of this model's state (at most [`MAX_STATE_LEN`]).
    pub fn state_len(&self) -> usize {
        match self {
            RobotModel::PointKinematic => 2,
            RobotModel::PointDynamic => 4,
            RobotModel::UnicycleKinematic { .. } => 3,
            RobotModel::OffsetUnicycle(_) => 5,
        }
    }

    /// Whether the state has a heading.
    pub fn has_heading(&self) -> bool {
        matches!(self, RobotModel::UnicycleKinematic { .. } | RobotModel::OffsetUnicycle(_))
    }

    /// The heading φ in the state `s`, for the models that have one.
    pub fn heading(&self, s: &[f64]) -> Option<f64> {
        match self {
            RobotModel::UnicycleKinematic { .. } => Some(s[2]),
            RobotModel::OffsetUnicycle(_) => Some(s[4]),
            RobotModel::PointKinematic | RobotModel::PointDynamic => None,
        }
    }

    /// Whether the model has a velocity in its state (`[x, y, ẋ, ẏ, …]`): the models the
    /// formation methods and the velocity term (3.5) accept.
    pub fn is_dynamic(&self) -> bool {
        matches!(self, RobotModel::PointDynamic | RobotModel::OffsetUnicycle(_))
    }

    /// Checks the model's own parameters; on failure (parameter, value, what it must be).
    pub fn check(&self) -> Result<(), (&'static str, f64, &'static str)> {
        match self {
            RobotModel::OffsetUnicycle(u) => u.check(),
            _ => Ok(()),
        }
    }

    /// The velocity a robot has in state `s` for the field's velocity term: its state's velocity
    /// for the dynamic models, 0 for the kinematic ones (which validation keeps away from (3.5)).
    #[inline]
    pub fn velocity(&self, s: &[f64]) -> Vec2 {
        if self.is_dynamic() {
            Vec2::new(s[2], s[3])
        } else {
            Vec2::zeros()
        }
    }

    /// Writes the rate of a `[x, y, ẋ, ẏ, …]` state given the position rate `r_q` and the
    /// velocity rate `r_v` a formation method computed: a point mass takes them as they are, an
    /// offset unicycle through its wheels (see [`OffsetUnicycle::rate`]).
    #[inline]
    pub fn formation_rate(&self, s: &[f64], r_q: Vec2, r_v: Vec2, out: &mut [f64]) {
        match self {
            RobotModel::OffsetUnicycle(u) => u.rate(s, r_q, r_v, out),
            _ => out[..4].copy_from_slice(&[r_q.x, r_q.y, r_v.x, r_v.y]),
        }
    }

    /// Writes the state derivative of one unconstrained robot with command `u`.
    pub fn rate(&self, robot: &Robot, s: &[f64], u: Vec2, out: &mut [f64]) {
        match *self {
            RobotModel::PointKinematic => {
                out[0] = u.x;
                out[1] = u.y;
            }
            RobotModel::PointDynamic => {
                out[0] = s[2];
                out[1] = s[3];
                out[2] = (u.x - robot.damping * s[2]) / robot.mass;
                out[3] = (u.y - robot.damping * s[3]) / robot.mass;
            }
            RobotModel::UnicycleKinematic { k_p, k_phi } => {
                let (sin, cos) = s[2].sin_cos();
                let u1 = k_p * (u.x * cos + u.y * sin);
                let heading = if u.norm_squared() > 0.0 { u.y.atan2(u.x) } else { s[2] };
                out[0] = u1 * cos;
                out[1] = u1 * sin;
                out[2] = k_phi * wrap_angle(heading - s[2]);
            }
            RobotModel::OffsetUnicycle(w) => {
                let v = Vec2::new(s[2], s[3]);
                w.rate(s, v, (u - v * robot.damping) / robot.mass, out);
            }
        }
    }

    /// Position of a robot in this model from its state.
    pub fn position(&self, s: &[f64]) -> Vec2 {
        Vec2::new(s[0], s[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_in_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn unicycle_satisfies_rolling_constraint_and_turns_towards_command() {
        let r = Robot { name: "A".into(), mass: 1.0, damping: 0.0, model: RobotModel::PointDynamic };
        let m = RobotModel::UnicycleKinematic { k_p: 1.0, k_phi: 5.0 };
        let s = [0.0, 0.0, 0.3];
        let mut out = [0.0; 3];
        m.rate(&r, &s, Vec2::new(0.0, 2.0), &mut out);
        // (5.4) corrected: ẋ sin φ − ẏ cos φ = 0.
        assert!((out[0] * s[2].sin() - out[1] * s[2].cos()).abs() < 1e-15);
        // Command points at +π/2; heading 0.3 must increase.
        assert!(out[2] > 0.0);
        assert!((out[2] - 5.0 * (std::f64::consts::FRAC_PI_2 - 0.3)).abs() < 1e-12);
    }
}
