//! A unicycle (5.12) driven through its offset point, the standard near-identity transformation
//! that puts wheeled robots into the formation methods.
//!
//! The robot's axle is at `a`, its heading φ; the controlled point is `p = a + L e(φ)` at
//! distance `L > 0` ahead, `e = (cos φ, sin φ)`, `n = (−sin φ, cos φ)`. With forward speed v and
//! turn rate ω (the unicycle's inputs, ȧ = v e, φ̇ = ω):
//!
//! - kinematic map: `ṗ = v e + L ω n = T(φ) (v, ω)`, `T = [e, L n]`, det T = L; its inverse
//!   `v = e·ṗ`, `ω = n·ṗ / L`. So the offset point of the kinematic unicycle is a point with
//!   `ṗ` free (a fully actuated first-order point) for every L > 0, and `φ̇ = n·ṗ / L`;
//! - dynamic map (the unicycle with inputs v̇, ω̇, i.e. force and torque): differentiating,
//!   `p̈ = (v̇ − L ω²) e + (v ω + L ω̇) n`, inverse `v̇ = e·p̈ + L ω²`, `ω̇ = (n·p̈ − v ω) / L`. The
//!   state `(a, φ, v, ω)` and `(p, ṗ, φ)` determine each other, so the offset point of the
//!   dynamic unicycle is exactly a point mass with `p̈` free.
//!
//! The state is therefore `[p_x, p_y, ṗ_x, ṗ_y, φ]`: the formation methods integrate `(p, ṗ)`
//! as they integrate a point mass, the robot adds φ̇ = ω. As L → 0 the turn rate `n·ṗ / L` needed
//! for a sideways `ṗ` grows without bound (T is singular at L = 0: the axle cannot move
//! sideways), so L must be > 0.
//!
//! Wheel limits: |v| ≤ `max_speed`, |ω| ≤ `max_turn_rate`. When the wheel command
//! `T⁻¹ ṗ_planned` exceeds a limit it is clipped and the offset point moves at `T (v, ω)_clipped`
//! instead of the planned velocity, while `ṗ` (the planner's velocity, which the methods
//! integrate) goes on: the robot lags its plan and the formation error that results is measured
//! (`Sample::saturation`). Without clipping the position rate is the planned one exactly, so a
//! unicycle team computes bit for bit what a point-mass team computes.
//!
//! Method III moves positions at its projected `q̇ = S w + η`, and a dependent robot's stored
//! velocity is a copy that follows `q̇` only along the unclipped flow (its rate `S ẇ + γ` assumes
//! the positions moved at `q̇`). A robot with limits therefore pulls its stored velocity towards
//! the planned position rate it is given, at [`RESYNC_RATE`]; under Methods I and II, and for
//! Method III's independent coordinates, the two are the same number and nothing changes.

use serde::{Deserialize, Serialize};

use crate::Vec2;

/// Rate (1/s) at which a robot with wheel limits pulls its stored velocity towards the planned
/// position rate when they differ (Method III's dependent coordinates under clipping): a time
/// constant of 20 ms, short against the motion (metres at about 1 m/s) and at 2 ms steps far inside
/// DP5's stability region (λ h = 0.1).
pub const RESYNC_RATE: f64 = 50.0;

/// An offset-point unicycle: the offset `L` and the wheel limits (`None`: unlimited).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OffsetUnicycle {
    /// Distance `L` of the controlled point ahead of the axle (> 0).
    pub offset: f64,
    /// Largest forward speed |v| (> 0), if limited.
    pub max_speed: Option<f64>,
    /// Largest turn rate |ω| (> 0), if limited.
    pub max_turn_rate: Option<f64>,
}

/// The wheel command of one instant: what the planner asks, what the wheels do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelCommand {
    /// Forward speed asked for.
    pub v: f64,
    /// Turn rate asked for.
    pub omega: f64,
    /// Forward speed within the limit.
    pub v_applied: f64,
    /// Turn rate within the limit.
    pub omega_applied: f64,
}

impl WheelCommand {
    /// Whether a limit clipped the command.
    pub fn clipped(&self) -> bool {
        self.v_applied != self.v || self.omega_applied != self.omega
    }
}

fn clip(x: f64, limit: Option<f64>) -> f64 {
    match limit {
        Some(l) => x.clamp(-l, l),
        None => x,
    }
}

impl OffsetUnicycle {
    /// Checks `L` and the limits: finite and > 0. On failure, (parameter, value, what it must be).
    pub fn check(&self) -> Result<(), (&'static str, f64, &'static str)> {
        let positive = "a positive finite number";
        if !(self.offset.is_finite() && self.offset > 0.0) {
            return Err(("offset", self.offset, positive));
        }
        for (name, l) in [("max_speed", self.max_speed), ("max_turn_rate", self.max_turn_rate)] {
            if let Some(l) = l.filter(|l| !(l.is_finite() && *l > 0.0)) {
                return Err((name, l, positive));
            }
        }
        Ok(())
    }

    /// Kinematic map: the offset point's velocity `T(φ) (v, ω)`.
    #[inline]
    pub fn point_velocity(&self, phi: f64, v: f64, omega: f64) -> Vec2 {
        let (sin, cos) = phi.sin_cos();
        let lw = self.offset * omega;
        Vec2::new(v * cos - lw * sin, v * sin + lw * cos)
    }

    /// Inverse kinematic map: `(v, ω) = (e·ṗ, n·ṗ / L)`.
    #[inline]
    pub fn wheel_speeds(&self, phi: f64, pdot: Vec2) -> (f64, f64) {
        let (sin, cos) = phi.sin_cos();
        (cos * pdot.x + sin * pdot.y, (cos * pdot.y - sin * pdot.x) / self.offset)
    }

    /// Dynamic map: `p̈ = (v̇ − L ω²) e + (v ω + L ω̇) n`.
    pub fn point_acceleration(
        &self,
        phi: f64,
        (v, omega): (f64, f64),
        (v_dot, omega_dot): (f64, f64),
    ) -> Vec2 {
        let (sin, cos) = phi.sin_cos();
        let l = self.offset;
        let (a_e, a_n) = (v_dot - l * omega * omega, v * omega + l * omega_dot);
        Vec2::new(a_e * cos - a_n * sin, a_e * sin + a_n * cos)
    }

    /// Inverse dynamic map: `(v̇, ω̇) = (e·p̈ + L ω², (n·p̈ − v ω) / L)`.
    pub fn wheel_accelerations(&self, phi: f64, (v, omega): (f64, f64), pddot: Vec2) -> (f64, f64) {
        let (sin, cos) = phi.sin_cos();
        let l = self.offset;
        let (a_e, a_n) = (cos * pddot.x + sin * pddot.y, cos * pddot.y - sin * pddot.x);
        (a_e + l * omega * omega, (a_n - v * omega) / l)
    }

    /// The axle's position for the offset point `p` and heading φ: `p − L e`.
    pub fn axle(&self, p: Vec2, phi: f64) -> Vec2 {
        let (sin, cos) = phi.sin_cos();
        p - Vec2::new(cos, sin) * self.offset
    }

    /// The wheel command for the planned offset-point velocity `pdot` at heading φ.
    #[inline]
    pub fn command(&self, phi: f64, pdot: Vec2) -> WheelCommand {
        let (v, omega) = self.wheel_speeds(phi, pdot);
        WheelCommand {
            v,
            omega,
            v_applied: clip(v, self.max_speed),
            omega_applied: clip(omega, self.max_turn_rate),
        }
    }

    /// The offset point's velocity under the planned `pdot`: `pdot` itself unless a limit clips
    /// the wheels, then `T(φ) (v, ω)_clipped`.
    #[inline]
    pub fn achieved_velocity(&self, phi: f64, pdot: Vec2, w: &WheelCommand) -> Vec2 {
        if w.clipped() {
            self.point_velocity(phi, w.v_applied, w.omega_applied)
        } else {
            pdot
        }
    }

    /// Whether a wheel limit is set.
    pub fn is_limited(&self) -> bool {
        self.max_speed.is_some() || self.max_turn_rate.is_some()
    }

    /// Rate of the state `[p, ṗ, φ]` when the planner asks for the position rate `r_q` and the
    /// velocity rate `r_v`: `ṗ`'s rate is `r_v` (with limits, plus the pull towards `r_q` where
    /// the stored `ṗ` differs from it, see [`RESYNC_RATE`]), `p` moves at the achieved velocity,
    /// φ̇ = ω.
    #[inline]
    pub fn rate(&self, s: &[f64], r_q: Vec2, r_v: Vec2, out: &mut [f64]) {
        let phi = s[4];
        let w = self.command(phi, r_q);
        let p_rate = self.achieved_velocity(phi, r_q, &w);
        let stored = Vec2::new(s[2], s[3]);
        let r_v = if self.is_limited() && stored != r_q { r_v + (r_q - stored) * RESYNC_RATE } else { r_v };
        out[..5].copy_from_slice(&[p_rate.x, p_rate.y, r_v.x, r_v.y, w.omega_applied]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_offset_point_of_a_rolling_unicycle_moves_at_the_kinematic_map() {
        // Integrate the axle (ȧ = v e, φ̇ = ω) and compare p = a + L e by finite differences.
        let u = OffsetUnicycle { offset: 0.3, max_speed: None, max_turn_rate: None };
        let (v, omega, phi, a) = (0.7, -1.3, 0.4, Vec2::new(1.0, 2.0));
        let h = 1e-6;
        let p = |t: f64| {
            let ph = phi + omega * t;
            let ax = if omega == 0.0 {
                a + Vec2::new(phi.cos(), phi.sin()) * (v * t)
            } else {
                a + Vec2::new(ph.sin() - phi.sin(), phi.cos() - ph.cos()) * (v / omega)
            };
            ax + Vec2::new(ph.cos(), ph.sin()) * u.offset
        };
        let fd = (p(h) - p(-h)) / (2.0 * h);
        assert!((fd - u.point_velocity(phi, v, omega)).norm() < 1e-8, "{fd}");
        assert!((u.axle(p(0.0), phi) - a).norm() < 1e-15);
    }
}
