//! Method II: penalty springs and dampers, one per constraint (THESIS_NOTES item 5).
//!
//! `M q̈ = u − K q̇ − Jᵀ λ`, `λ = K_s C + K_d Ċ` with `K_s`, `K_d` diagonal over the constraints
//! and `Ċ = J q̇ + C_t` (the neighbours' velocities enter through `J q̇`).
//!
//! Split form: robot `i` sends `(qᵢ, vᵢ)`; it receives its constraint neighbours' messages and
//! computes the violations of its own constraints and their forces. No coordinator.

use serde::{Deserialize, Serialize};

use super::{
    finite, v2, Downlink, Layout, Method, MethodError, MethodKind, RobotInit, RobotKinematics, Split, Uplink,
};
use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Parameters of Method II, one entry per constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PenaltyParams {
    /// Spring stiffness `K_s` per constraint (> 0).
    pub k_s: Vec<f64>,
    /// Damping `K_d` per constraint (≥ 0).
    pub k_d: Vec<f64>,
}

/// Method II.
#[derive(Debug, Clone)]
pub struct Penalty {
    params: PenaltyParams,
    n: usize,
    layout: Layout,
    q: Vec<Vec2>,
    v: Vec<Vec2>,
    /// `Jᵀ λ` per robot.
    jtl: Vec<Vec2>,
}

impl Penalty {
    /// Sets up Method II for `p`; checks one gain per constraint.
    pub fn new(p: &Problem, params: PenaltyParams) -> Result<Self, MethodError> {
        let layout = Layout::new(p, "penalty")?;
        let m = p.formation.len();
        if m == 0 {
            return Err(MethodError::Unsupported {
                method: "penalty",
                reason: "the problem has no formation constraints; use the free method".into(),
            });
        }
        for (name, gains, min_ok) in [("k_s", &params.k_s, false), ("k_d", &params.k_d, true)] {
            if gains.len() != m {
                return Err(MethodError::Parameter {
                    method: "penalty",
                    name,
                    value: format!("{} entries", gains.len()),
                    expected: format!("must have one entry per constraint ({m})"),
                });
            }
            for g in gains {
                let ok = g.is_finite() && if min_ok { *g >= 0.0 } else { *g > 0.0 };
                if !ok {
                    return Err(MethodError::Parameter {
                        method: "penalty",
                        name,
                        value: g.to_string(),
                        expected: if min_ok { "must be ≥ 0".into() } else { "must be > 0".into() },
                    });
                }
            }
        }
        let n = p.n();
        Ok(Self {
            params,
            n,
            layout,
            q: vec![Vec2::zeros(); n],
            v: vec![Vec2::zeros(); n],
            jtl: vec![Vec2::zeros(); n],
        })
    }
}

impl Method for Penalty {
    fn kind(&self) -> MethodKind {
        MethodKind::Penalty
    }

    fn state_len(&self) -> usize {
        self.layout.len()
    }

    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        self.layout.slice(robot)
    }

    fn init_state(
        &mut self,
        _p: &Problem,
        _at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        self.layout.write_init(init, x);
        Ok(())
    }

    /// The matrix form (6.41), `J` kept as its 1 × 2 blocks `J_{k,i} = 2 dₖ = −J_{k,j}`:
    /// `λ = K_s C + K_d (J q̇ + C_t)` edge by edge, then `M q̈ = u − K q̇ − Jᵀ λ` accumulated per edge.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        for r in 0..self.n {
            let (q, v) = self.layout.pos_vel(x, r);
            self.q[r] = q;
            self.v[r] = v;
            self.jtl[r] = Vec2::zeros();
        }
        for (k, e) in p.formation.edges().iter().enumerate() {
            let jk = (self.q[e.i] - self.q[e.j]) * 2.0;
            let jv = jk.dot(&(self.v[e.i] - self.v[e.j]));
            let len = e.length.eval(at);
            let c = (self.q[e.i] - self.q[e.j]).norm_squared() - len.c * len.c;
            let c_dot = jv - 2.0 * len.c * len.c_dot;
            let lam = self.params.k_s[k] * c + self.params.k_d[k] * c_dot;
            self.jtl[e.i] += jk * lam;
            self.jtl[e.j] -= jk * lam;
        }
        for r in 0..self.n {
            let u = finite(p.command(self.q[r], self.v[r], at), "potential gradient", r)?;
            let f = u - self.v[r] * p.robots[r].damping;
            let acc = finite((f - self.jtl[r]) / p.robots[r].mass, "acceleration", r)?;
            let slice = self.layout.slice(r);
            p.robots[r].model.formation_rate(&x[slice.clone()], self.v[r], acc, &mut dx[slice]);
        }
        Ok(())
    }

    fn kinematics(
        &mut self,
        p: &Problem,
        _at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        self.layout.kinematics(p, x, out);
        Ok(())
    }

    fn last_rcond(&self) -> Option<f64> {
        None
    }
}

impl Split for Penalty {
    fn has_coordinator(&self) -> bool {
        false
    }

    fn uplink(
        &self,
        _p: &Problem,
        _robot: usize,
        _at: Instant,
        local: &[f64],
    ) -> Result<Uplink, MethodError> {
        Ok(Uplink { q: [local[0], local[1]], a: [local[2], local[3]], b: [0.0; 2] })
    }

    fn coordinate(
        &mut self,
        _p: &Problem,
        _at: Instant,
        _up: &[Uplink],
        _down: &mut [Downlink],
    ) -> Result<(), MethodError> {
        Ok(())
    }

    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        at: Instant,
        local: &[f64],
        up: &[Uplink],
        _down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        let q = Vec2::new(local[0], local[1]);
        let v = Vec2::new(local[2], local[3]);
        let u = finite(p.command(q, v, at), "potential gradient", robot)?;
        let mut force = u - v * p.robots[robot].damping;
        for &k in p.formation.incident(robot) {
            let e = &p.formation.edges()[k];
            let (ui, uj) = (&up[e.i], &up[e.j]);
            let ev = p.formation.eval_edge(k, v2(ui.q), v2(uj.q), v2(ui.a), v2(uj.a), at);
            let lam = self.params.k_s[k] * ev.c + self.params.k_d[k] * ev.c_dot;
            let s = if e.i == robot { 2.0 } else { -2.0 };
            force -= ev.d * (s * lam);
        }
        let acc = finite(force / p.robots[robot].mass, "acceleration", robot)?;
        p.robots[robot].model.formation_rate(local, v, acc, rate);
        Ok(())
    }
}
