//! The coordinator's record of a real-time run: every robot's states as it sampled them (at its
//! own instants, stamped with its clock), resampled on the scenario's output grid so that the
//! run writes the rows a lock-step run writes.
//!
//! Between two samples (t₀, q₀, v₀) and (t₁, q₁, v₁) of a point mass the position is the cubic
//! Hermite interpolant of the positions and velocities (exact for a constant acceleration, the
//! plant under a held force without damping; error O(h⁴) otherwise), the velocity and the
//! heading are interpolated linearly. Before its first sample a robot is where it started;
//! after its last one (a dead robot, the last instant before the end) it stays there.

use formation_core::method::RobotKinematics;
use formation_core::Vec2;

/// A robot's samples in time order.
#[derive(Debug, Clone, Default)]
pub struct Track {
    t: Vec<f64>,
    k: Vec<RobotKinematics>,
    cursor: usize,
}

impl Track {
    /// A track starting with `k0` at `t0`.
    pub fn new(t0: f64, k0: RobotKinematics) -> Self {
        Self { t: vec![t0], k: vec![k0], cursor: 0 }
    }

    /// Adds a sample; one not later than the last is dropped (returns false).
    pub fn push(&mut self, t: f64, k: RobotKinematics) -> bool {
        if self.t.last().is_some_and(|&l| t <= l) {
            return false;
        }
        self.t.push(t);
        self.k.push(k);
        true
    }

    /// Time of the newest sample.
    pub fn last_time(&self) -> f64 {
        self.t.last().copied().unwrap_or(f64::NEG_INFINITY)
    }

    /// The newest sample.
    pub fn last(&self) -> Option<&RobotKinematics> {
        self.k.last()
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether it holds no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The state at `t`; successive calls must not go back in time (a cursor walks the samples).
    pub fn at(&mut self, t: f64) -> RobotKinematics {
        let n = self.t.len();
        if n == 0 {
            return RobotKinematics::default();
        }
        if t <= self.t[0] {
            return self.k[0];
        }
        if t >= self.t[n - 1] {
            return self.k[n - 1];
        }
        while self.cursor + 1 < n && self.t[self.cursor + 1] < t {
            self.cursor += 1;
        }
        let (t0, t1) = (self.t[self.cursor], self.t[self.cursor + 1]);
        let (a, b) = (self.k[self.cursor], self.k[self.cursor + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (s2, s3) = (s * s, s * s * s);
        let position = a.position * (2.0 * s3 - 3.0 * s2 + 1.0)
            + a.velocity * (h * (s3 - 2.0 * s2 + s))
            + b.position * (-2.0 * s3 + 3.0 * s2)
            + b.velocity * (h * (s3 - s2));
        let velocity = a.velocity + (b.velocity - a.velocity) * s;
        let heading = match (a.heading, b.heading) {
            (Some(x), Some(y)) => Some(x + (y - x) * s),
            (h, _) => h,
        };
        RobotKinematics { position, velocity, heading }
    }
}

/// Kinematics from a record's state entries `[x, y, vx, vy, (φ)]`.
pub fn kinematics_of(state: &[f64]) -> RobotKinematics {
    let g = |i: usize| state.get(i).copied().unwrap_or(0.0);
    RobotKinematics {
        position: Vec2::new(g(0), g(1)),
        velocity: Vec2::new(g(2), g(3)),
        heading: state.get(4).copied(),
    }
}

/// The record entries of `k` (4, or 5 with a heading).
pub fn state_of(k: &RobotKinematics) -> ([f64; 6], usize) {
    let mut s = [k.position.x, k.position.y, k.velocity.x, k.velocity.y, 0.0, 0.0];
    match k.heading {
        Some(h) => {
            s[4] = h;
            (s, 5)
        }
        None => (s, 4),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(q: [f64; 2], v: [f64; 2]) -> RobotKinematics {
        RobotKinematics { position: Vec2::new(q[0], q[1]), velocity: Vec2::new(v[0], v[1]), heading: None }
    }

    #[test]
    fn hermite_is_exact_under_constant_acceleration() {
        // q = q0 + v0 t + a t²/2 with a = (2, −1).
        let (q0, v0, acc) = (Vec2::new(1.0, 2.0), Vec2::new(0.5, 0.25), Vec2::new(2.0, -1.0));
        let at = |t: f64| k((q0 + v0 * t + acc * (0.5 * t * t)).into(), (v0 + acc * t).into());
        let mut tr = Track::new(0.0, at(0.0));
        for t in [0.013, 0.031, 0.05] {
            assert!(tr.push(t, at(t)));
        }
        assert!(!tr.push(0.04, at(0.04)), "older than the newest: dropped");
        for i in 0..=50 {
            let t = i as f64 * 0.001;
            let got = tr.at(t);
            assert!((got.position - at(t).position).norm() < 1e-14, "t = {t}");
            assert!((got.velocity - at(t).velocity).norm() < 1e-13, "t = {t}");
        }
        assert_eq!(tr.at(1.0), at(0.05), "held after the last sample");
        let (s, len) = state_of(&at(0.02));
        assert_eq!(kinematics_of(&s[..len]), at(0.02));
    }
}
