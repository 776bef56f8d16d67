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

use serde::{Deserialize, Serialize};

use super::{
    arr, finite, pos_vel, require_point_dynamic, v2, Downlink, Method, MethodError, MethodKind, RobotInit,
    RobotKinematics, Split, Uplink,
};
use crate::formation::EdgeEval;
use crate::linalg;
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

/// Method I.
#[derive(Debug, Clone)]
pub struct Lagrange {
    params: LagrangeParams,
    n: usize,
    m: usize,
    // Centralized scratch.
    q: Vec<Vec2>,
    v: Vec<Vec2>,
    f: Vec<Vec2>,
    jac: Vec<f64>,
    jac_dot: Vec<f64>,
    c: Vec<f64>,
    // Shared scratch.
    a: Vec<f64>,
    a_inv: Vec<f64>,
    b: Vec<f64>,
    lam: Vec<f64>,
    col: Vec<f64>,
    ev: Vec<EdgeEval>,
    /// Pairs of distinct edges sharing a robot: (edge a, edge b, robot, sign product).
    shared: Vec<(usize, usize, usize, f64)>,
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
    /// Sets up Method I for `p`; checks parameters and robot models.
    pub fn new(p: &Problem, params: LagrangeParams) -> Result<Self, MethodError> {
        require_point_dynamic(p, "lagrange")?;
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
        let mut shared = Vec::new();
        for r in 0..n {
            let inc = p.formation.incident(r);
            for (x, &ea) in inc.iter().enumerate() {
                for &eb in &inc[x + 1..] {
                    shared.push((ea, eb, r, sign(p, ea, r) * sign(p, eb, r)));
                }
            }
        }
        Ok(Self {
            params,
            n,
            m,
            q: vec![Vec2::zeros(); n],
            v: vec![Vec2::zeros(); n],
            f: vec![Vec2::zeros(); n],
            jac: vec![0.0; m * 2 * n],
            jac_dot: vec![0.0; m * 2 * n],
            c: vec![0.0; m],
            a: vec![0.0; m * m],
            a_inv: vec![0.0; m * m],
            b: vec![0.0; m],
            lam: vec![0.0; m],
            col: vec![0.0; m],
            ev: vec![EdgeEval::default(); m],
            shared,
            rcond: None,
        })
    }

    /// Factors `self.a` (m × m, SPD), checks its conditioning (exactly, from its inverse) and
    /// sets `λ = a⁻¹ b`.
    fn factor_and_solve(&mut self) -> Result<(), MethodError> {
        let m = self.m;
        let norm = linalg::norm1(&self.a, m);
        let threshold = self.params.rcond_min;
        if linalg::cholesky(&mut self.a, m).is_err() {
            self.rcond = Some(0.0);
            return Err(MethodError::IllConditioned { matrix: "J M⁻¹ Jᵀ", rcond: 0.0, threshold });
        }
        let a = &self.a;
        linalg::inverse(m, &mut self.a_inv, &mut self.col, |x| linalg::cholesky_solve(a, m, x));
        let rcond = linalg::rcond_from_inverse(norm, &self.a_inv, m);
        self.rcond = Some(rcond);
        if rcond < threshold {
            return Err(MethodError::IllConditioned { matrix: "J M⁻¹ Jᵀ", rcond, threshold });
        }
        linalg::matvec(&self.a_inv, m, m, &self.b, &mut self.lam);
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
        4 * self.n
    }

    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        4 * robot..4 * robot + 4
    }

    fn init_state(
        &mut self,
        _p: &Problem,
        _at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        for (r, i) in init.iter().enumerate() {
            x[4 * r..4 * r + 4].copy_from_slice(&[i.position.x, i.position.y, i.velocity.x, i.velocity.y]);
        }
        Ok(())
    }

    /// The matrix form: dense `J`, `J̇` and `J M⁻¹ Jᵀ`.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        let (n, m, cols) = (self.n, self.m, 2 * self.n);
        for r in 0..n {
            let (q, v) = pos_vel(x, r);
            let u = finite(p.command(q), "potential gradient", r)?;
            self.q[r] = q;
            self.v[r] = v;
            self.f[r] = u - v * p.robots[r].damping;
        }
        p.formation.jacobian(&self.q, &mut self.jac);
        p.formation.jacobian_dot(&self.v, &mut self.jac_dot);
        p.formation.residuals(&self.q, at, &mut self.c);
        let inv_mass = |c: usize| 1.0 / p.robots[c / 2].mass;
        let coord = |w: &[Vec2], c: usize| if c.is_multiple_of(2) { w[c / 2].x } else { w[c / 2].y };
        for a in 0..m {
            for b in 0..m {
                let mut s = 0.0;
                for c in 0..cols {
                    s += self.jac[a * cols + c] * inv_mass(c) * self.jac[b * cols + c];
                }
                self.a[a * m + b] = s;
            }
            let (mut jmf, mut jv, mut jdv) = (0.0, 0.0, 0.0);
            for c in 0..cols {
                jmf += self.jac[a * cols + c] * inv_mass(c) * coord(&self.f, c);
                jv += self.jac[a * cols + c] * coord(&self.v, c);
                jdv += self.jac_dot[a * cols + c] * coord(&self.v, c);
            }
            let len = p.formation.edges()[a].length.eval(at);
            let c_t = -2.0 * len.c * len.c_dot;
            let c_tt = -2.0 * (len.c_dot * len.c_dot + len.c * len.c_ddot);
            self.b[a] = jmf + jdv + c_tt + self.params.beta * (jv + c_t) + self.params.sigma * self.c[a];
        }
        self.factor_and_solve()?;
        for c in 0..cols {
            let mut jtl = 0.0;
            for a in 0..m {
                jtl += self.jac[a * cols + c] * self.lam[a];
            }
            let r = c / 2;
            let fc = coord(&self.f, c);
            dx[4 * r + (c % 2)] = coord(&self.v, c);
            dx[4 * r + 2 + (c % 2)] = (fc - jtl) * inv_mass(c);
        }
        Ok(())
    }

    fn kinematics(
        &mut self,
        _p: &Problem,
        _at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        for (r, o) in out.iter_mut().enumerate().take(self.n) {
            let (q, v) = pos_vel(x, r);
            *o = RobotKinematics { position: q, velocity: v, heading: None };
        }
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

    fn uplink(&self, p: &Problem, robot: usize, _at: Instant, local: &[f64]) -> Result<Uplink, MethodError> {
        let q = Vec2::new(local[0], local[1]);
        let v = Vec2::new(local[2], local[3]);
        let u = finite(p.command(q), "potential gradient", robot)?;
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
        let m = self.m;
        let (sigma, beta) = (self.params.sigma, self.params.beta);
        self.a.fill(0.0);
        for (k, e) in p.formation.edges().iter().enumerate() {
            let (ui, uj) = (&up[e.i], &up[e.j]);
            let ev = p.formation.eval_edge(k, v2(ui.q), v2(uj.q), v2(ui.a), v2(uj.a), at);
            let (mi, mj) = (p.robots[e.i].mass, p.robots[e.j].mass);
            self.a[k * m + k] = 4.0 * ev.d.norm_squared() * (1.0 / mi + 1.0 / mj);
            let jmf = 2.0 * ev.d.dot(&(v2(ui.b) / mi - v2(uj.b) / mj));
            self.b[k] = jmf + ev.jdot_v + ev.c_tt + beta * ev.c_dot + sigma * ev.c;
            self.ev[k] = ev;
        }
        for &(ea, eb, r, s) in &self.shared {
            let v = 4.0 * s * self.ev[ea].d.dot(&self.ev[eb].d) / p.robots[r].mass;
            self.a[ea * m + eb] = v;
            self.a[eb * m + ea] = v;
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
        rate[..4].copy_from_slice(&[local[2], local[3], acc.x, acc.y]);
        Ok(())
    }
}
