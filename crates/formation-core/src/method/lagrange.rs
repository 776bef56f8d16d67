//! Method I: Lagrange-multiplier elimination with second-order Baumgarte stabilization.
//!
//! `M q̈ = f − Jᵀ λ` with `f = u − K q̇`, and `C̈ = −σ C − β Ċ` imposed (6.36), which gives
//! (THESIS_NOTES item 3, with `C_tt` of item 4):
//!
//! `(J M⁻¹ Jᵀ) λ = J M⁻¹ f + J̇ q̇ + C_tt + β Ċ + σ C`, `Ċ = J q̇ + C_t`.
//!
//! Split form: robot `i` sends `(qᵢ, vᵢ, fᵢ)`; the coordinator assembles `J M⁻¹ Jᵀ` edge by
//! edge, solves for `λ` and returns `gᵢ = Jᵢᵀ λ`; robot `i` integrates
//! `q̇ᵢ = vᵢ, v̇ᵢ = (fᵢ − gᵢ) / mᵢ`.
//!
//! Both forms are sparse and linear in the team size for a formation of bounded degree: `J M⁻¹ Jᵀ`
//! has an entry `(a, b)` only where edges `a` and `b` share a robot, so its pattern is fixed by
//! the edge list. [`Lagrange::new`] orders and analyses it once ([`SparseCholesky`]); each
//! evaluation writes the values into their slots, refactors numerically and solves, and guards
//! the solve with the Hager–Higham estimate of the 1-norm condition number (a few extra solves).

use serde::{Deserialize, Serialize};

use super::{
    arr, finite, v2, Downlink, Layout, Method, MethodError, MethodKind, RobotInit, RobotKinematics, Split,
    Uplink,
};
use crate::formation::EdgeEval;
use crate::linalg::SparseCholesky;
use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Parameters of Method I.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LagrangeParams {
    /// Baumgarte position gain σ (> 0); critically damped when β² = 4σ.
    pub sigma: f64,
    /// Baumgarte velocity gain β (> 0).
    pub beta: f64,
    /// Smallest acceptable reciprocal condition number of `J M⁻¹ Jᵀ`.
    pub rcond_min: f64,
}

/// Two distinct edges sharing a robot: one off-diagonal entry of `J M⁻¹ Jᵀ`.
#[derive(Debug, Clone, Copy)]
struct Shared {
    a: usize,
    b: usize,
    robot: usize,
    /// Product of the two edges' signs at `robot` (+1 at an edge's `i`, −1 at its `j`).
    sign: f64,
    /// Slot of the entry in the factorization's storage.
    slot: usize,
}

/// Method I.
#[derive(Debug, Clone)]
pub struct Lagrange {
    params: LagrangeParams,
    n: usize,
    layout: Layout,
    // Centralized scratch: per robot.
    q: Vec<Vec2>,
    v: Vec<Vec2>,
    f: Vec<Vec2>,
    // Shared scratch: per edge.
    b: Vec<f64>,
    lam: Vec<f64>,
    ev: Vec<EdgeEval>,
    /// Sparse `J M⁻¹ Jᵀ`: pattern analysed once, values refactored per evaluation.
    chol: SparseCholesky,
    /// Slot of each diagonal entry.
    diag: Vec<usize>,
    shared: Vec<Shared>,
    rcond: Option<f64>,
}

fn sign(p: &Problem, e: usize, r: usize) -> f64 {
    if p.formation.edges()[e].i == r {
        1.0
    } else {
        -1.0
    }
}

impl Lagrange {
    /// Sets up Method I for `p`; checks parameters and robot models, and analyses the sparsity
    /// pattern of `J M⁻¹ Jᵀ`.
    pub fn new(p: &Problem, params: LagrangeParams) -> Result<Self, MethodError> {
        let layout = Layout::new(p, "lagrange")?;
        for (name, v) in [("sigma", params.sigma), ("beta", params.beta)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MethodError::Parameter {
                    method: "lagrange",
                    name,
                    value: v.to_string(),
                    expected: "must be a positive finite number".into(),
                });
            }
        }
        if !(params.rcond_min.is_finite() && (0.0..1.0).contains(&params.rcond_min)) {
            return Err(MethodError::Parameter {
                method: "lagrange",
                name: "rcond_min",
                value: params.rcond_min.to_string(),
                expected: "must be in [0, 1)".into(),
            });
        }
        if p.formation.is_empty() {
            return Err(MethodError::Unsupported {
                method: "lagrange",
                reason: "the problem has no formation constraints; use the free method".into(),
            });
        }
        let (n, m) = (p.n(), p.formation.len());
        let mut pairs = Vec::new();
        for r in 0..n {
            let inc = p.formation.incident(r);
            for (x, &ea) in inc.iter().enumerate() {
                for &eb in &inc[x + 1..] {
                    pairs.push((ea, eb, r));
                }
            }
        }
        let edge_pairs: Vec<(usize, usize)> = pairs.iter().map(|&(a, b, _)| (a, b)).collect();
        let chol = SparseCholesky::new(m, &edge_pairs)
            .map_err(|e| MethodError::Unsupported { method: "lagrange", reason: e.to_string() })?;
        let slot = |a: usize, b: usize| chol.slot(a, b).expect("every coupled pair is in the pattern");
        let diag = (0..m).map(|k| slot(k, k)).collect();
        let shared = pairs
            .iter()
            .map(|&(a, b, robot)| Shared {
                a,
                b,
                robot,
                sign: sign(p, a, robot) * sign(p, b, robot),
                slot: slot(a, b),
            })
            .collect();
        Ok(Self {
            params,
            n,
            layout,
            q: vec![Vec2::zeros(); n],
            v: vec![Vec2::zeros(); n],
            f: vec![Vec2::zeros(); n],
            b: vec![0.0; m],
            lam: vec![0.0; m],
            ev: vec![EdgeEval::default(); m],
            chol,
            diag,
            shared,
            rcond: None,
        })
    }

    /// Factors the assembled `J M⁻¹ Jᵀ`, checks its conditioning (the Hager–Higham estimate
    /// from solves with the factor) and sets `λ = (J M⁻¹ Jᵀ)⁻¹ b`.
    fn factor_and_solve(&mut self) -> Result<(), MethodError> {
        let norm = self.chol.norm1();
        let threshold = self.params.rcond_min;
        if self.chol.factor().is_err() {
            self.rcond = Some(0.0);
            return Err(MethodError::IllConditioned { matrix: "J M⁻¹ Jᵀ", rcond: 0.0, threshold });
        }
        let rcond = self.chol.rcond(norm);
        self.rcond = Some(rcond);
        if rcond < threshold {
            return Err(MethodError::IllConditioned { matrix: "J M⁻¹ Jᵀ", rcond, threshold });
        }
        self.lam.copy_from_slice(&self.b);
        self.chol.solve(&mut self.lam);
        for l in &self.lam {
            if !l.is_finite() {
                return Err(MethodError::NonFinite { what: "Lagrange multiplier", robot: None });
            }
        }
        Ok(())
    }
}

impl Method for Lagrange {
    fn kind(&self) -> MethodKind {
        MethodKind::Lagrange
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

    /// The matrix form, with `J` kept as its 1 × 2 blocks `J_{k,r} = ±2 dₖ` (robot `r` on edge `k`):
    /// `J M⁻¹ Jᵀ = Σ_r J_{·,r} J_{·,r}ᵀ / m_r` robot by robot, `b = J M⁻¹ f + J̇ q̇ + C_tt + β Ċ + σ C`,
    /// and `M q̈ = f − Jᵀ λ` robot by robot.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        let (sigma, beta) = (self.params.sigma, self.params.beta);
        for r in 0..self.n {
            let (q, v) = self.layout.pos_vel(x, r);
            let u = finite(p.command(q, v, at), "potential gradient", r)?;
            self.q[r] = q;
            self.v[r] = v;
            self.f[r] = u - v * p.robots[r].damping;
        }
        let edges = p.formation.edges();
        let block = |k: usize, r: usize, q: &[Vec2]| (q[edges[k].i] - q[edges[k].j]) * (2.0 * sign(p, k, r));
        self.chol.values_mut().fill(0.0);
        for r in 0..self.n {
            let inv_m = 1.0 / p.robots[r].mass;
            for &k in p.formation.incident(r) {
                let jk = block(k, r, &self.q);
                self.chol.values_mut()[self.diag[k]] += jk.norm_squared() * inv_m;
            }
        }
        for s in &self.shared {
            let inv_m = 1.0 / p.robots[s.robot].mass;
            let v = block(s.a, s.robot, &self.q).dot(&block(s.b, s.robot, &self.q)) * inv_m;
            self.chol.values_mut()[s.slot] = v;
        }
        for (k, e) in edges.iter().enumerate() {
            let (bi, bj) = (block(k, e.i, &self.q), block(k, e.j, &self.q));
            let jmf = bi.dot(&self.f[e.i]) / p.robots[e.i].mass + bj.dot(&self.f[e.j]) / p.robots[e.j].mass;
            let jv = bi.dot(&self.v[e.i]) + bj.dot(&self.v[e.j]);
            // J̇ has the blocks ±2 (vᵢ − vⱼ).
            let jdv = block(k, e.i, &self.v).dot(&self.v[e.i]) + block(k, e.j, &self.v).dot(&self.v[e.j]);
            let len = e.length.eval(at);
            let c = (self.q[e.i] - self.q[e.j]).norm_squared() - len.c * len.c;
            let c_t = -2.0 * len.c * len.c_dot;
            let c_tt = -2.0 * (len.c_dot * len.c_dot + len.c * len.c_ddot);
            self.b[k] = jmf + jdv + c_tt + beta * (jv + c_t) + sigma * c;
        }
        self.factor_and_solve()?;
        for r in 0..self.n {
            let mut jtl = Vec2::zeros();
            for &k in p.formation.incident(r) {
                jtl += block(k, r, &self.q) * self.lam[k];
            }
            let acc = (self.f[r] - jtl) / p.robots[r].mass;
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
        self.rcond
    }
}

impl Split for Lagrange {
    fn has_coordinator(&self) -> bool {
        true
    }

    fn uplink(&self, p: &Problem, robot: usize, at: Instant, local: &[f64]) -> Result<Uplink, MethodError> {
        let q = Vec2::new(local[0], local[1]);
        let v = Vec2::new(local[2], local[3]);
        let u = finite(p.command(q, v, at), "potential gradient", robot)?;
        let f = u - v * p.robots[robot].damping;
        Ok(Uplink { q: arr(q), a: arr(v), b: arr(f) })
    }

    /// Edge by edge: `A_aa = 4‖d_a‖² (1/m_i + 1/m_j)`, `A_ab = 4 s_a s_b d_a·d_b / m_r` for
    /// edges sharing robot `r`.
    fn coordinate(
        &mut self,
        p: &Problem,
        at: Instant,
        up: &[Uplink],
        down: &mut [Downlink],
    ) -> Result<(), MethodError> {
        let (sigma, beta) = (self.params.sigma, self.params.beta);
        for (k, e) in p.formation.edges().iter().enumerate() {
            let (ui, uj) = (&up[e.i], &up[e.j]);
            let ev = p.formation.eval_edge(k, v2(ui.q), v2(uj.q), v2(ui.a), v2(uj.a), at);
            let (mi, mj) = (p.robots[e.i].mass, p.robots[e.j].mass);
            self.chol.values_mut()[self.diag[k]] = 4.0 * ev.d.norm_squared() * (1.0 / mi + 1.0 / mj);
            let jmf = 2.0 * ev.d.dot(&(v2(ui.b) / mi - v2(uj.b) / mj));
            self.b[k] = jmf + ev.jdot_v + ev.c_tt + beta * ev.c_dot + sigma * ev.c;
            self.ev[k] = ev;
        }
        for s in &self.shared {
            let v = 4.0 * s.sign * self.ev[s.a].d.dot(&self.ev[s.b].d) / p.robots[s.robot].mass;
            self.chol.values_mut()[s.slot] = v;
        }
        self.factor_and_solve()?;
        for d in down.iter_mut() {
            *d = Downlink::default();
        }
        for (k, e) in p.formation.edges().iter().enumerate() {
            let g = self.ev[k].d * (2.0 * self.lam[k]);
            down[e.i].a[0] += g.x;
            down[e.i].a[1] += g.y;
            down[e.j].a[0] -= g.x;
            down[e.j].a[1] -= g.y;
        }
        Ok(())
    }

    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        _at: Instant,
        local: &[f64],
        up: &[Uplink],
        down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        let f = v2(up[robot].b);
        let g = v2(down.a);
        let acc = finite((f - g) / p.robots[robot].mass, "acceleration", robot)?;
        let v = Vec2::new(local[2], local[3]);
        p.robots[robot].model.formation_rate(local, v, acc, rate);
        Ok(())
    }
}
