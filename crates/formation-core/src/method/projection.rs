//! Method III: constraint-manifold projection with first-order Baumgarte stabilization.
//!
//! Velocities are parametrized by the independent velocities `w` (one per independent
//! coordinate): `q̇ = S w + η` with `J q̇ + C_t + σ C = 0` (6.23), i.e. in the order
//! (independent, dependent): `S = [I; −J_d⁻¹ J_ind]`, `η = [0; −J_d⁻¹ (C_t + σ C)]`
//! (THESIS_NOTES item 6: the thesis omits `C_t` in η).
//!
//! Accelerations: `q̈ = S ẇ + γ`, exactly (item 6): differentiating the velocity constraint,
//! `J q̈ + J̇ q̇ + C_tt + σ Ċ = 0`; with `J S = 0` this gives `γ_ind = 0` and
//! `J_d γ_dep = −(J̇ q̇ + σ Ċ + C_tt)`. Projecting `M q̈ = f − Jᵀ λ` with `Sᵀ`:
//! `(Sᵀ M S) ẇ = Sᵀ (f − M γ)`, `f = u − K q̇`, where `Sᵀ M S = Σᵢ Sᵢᵀ Mᵢ Sᵢ` (6.48).
//!
//! Split form: robot `i` sends `(qᵢ, its w slots, uᵢ)`; the coordinator computes `S`, `η`, `γ`,
//! `(Sᵀ M S)⁻¹` and the per-robot sums, and returns `(q̇ᵢ, ẇ of i's slots)`; robot `i`
//! integrates its slice with them.

use serde::{Deserialize, Serialize};

use super::{
    finite, require_point_dynamic, v2, Downlink, Method, MethodError, MethodKind, RobotInit, RobotKinematics,
    Split, Uplink,
};
use crate::linalg;
use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Parameters of Method III.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProjectionParams {
    /// First-order Baumgarte gain σ (> 0).
    pub sigma: f64,
    /// Independent coordinates, as indices into `(x₁, y₁, x₂, y₂, …)`; `2n − m` of them.
    pub independent: Vec<usize>,
    /// Smallest acceptable reciprocal condition number of `J_d`.
    pub rcond_min: f64,
}

/// Method III.
#[derive(Debug, Clone)]
pub struct Projection {
    params: ProjectionParams,
    n: usize,
    m: usize,
    /// Number of independent coordinates `2n − m`.
    k: usize,
    dep: Vec<usize>,
    is_ind: Vec<bool>,
    /// Position of each coordinate within the independent or the dependent list.
    pos: Vec<usize>,
    // Scratch.
    q: Vec<Vec2>,
    u: Vec<Vec2>,
    w: Vec<f64>,
    /// `J_ind`, the columns of J of the independent coordinates (m × k).
    jac: Vec<f64>,
    jd: Vec<f64>,
    jd_inv: Vec<f64>,
    piv: Vec<usize>,
    tmp: Vec<f64>,
    s: Vec<f64>,
    eta: Vec<f64>,
    qdot: Vec<f64>,
    gamma: Vec<f64>,
    rhs_m: Vec<f64>,
    work: Vec<f64>,
    col: Vec<f64>,
    nmat: Vec<f64>,
    wdot: Vec<f64>,
    rcond: Option<f64>,
}

/// State slot of coordinate `c`'s independent velocity.
#[inline]
fn slot(c: usize) -> usize {
    4 * (c / 2) + 2 + (c % 2)
}

impl Projection {
    /// Sets up Method III for `p`; checks σ and the set of independent coordinates.
    pub fn new(p: &Problem, params: ProjectionParams) -> Result<Self, MethodError> {
        require_point_dynamic(p, "projection")?;
        let (n, m) = (p.n(), p.formation.len());
        let bad = |name: &'static str, value: String, expected: String| MethodError::Parameter {
            method: "projection",
            name,
            value,
            expected,
        };
        if m == 0 {
            return Err(MethodError::Unsupported {
                method: "projection",
                reason: "the problem has no formation constraints; use the free method".into(),
            });
        }
        if m >= 2 * n {
            return Err(MethodError::Unsupported {
                method: "projection",
                reason: format!("{m} constraints on {n} robots leave no independent coordinate"),
            });
        }
        if !(params.sigma.is_finite() && params.sigma > 0.0) {
            return Err(bad("sigma", params.sigma.to_string(), "must be a positive finite number".into()));
        }
        if !(params.rcond_min.is_finite() && (0.0..1.0).contains(&params.rcond_min)) {
            return Err(bad("rcond_min", params.rcond_min.to_string(), "must be in [0, 1)".into()));
        }
        let k = 2 * n - m;
        if params.independent.len() != k {
            return Err(bad(
                "independent",
                format!("{} coordinates", params.independent.len()),
                format!("must list 2n − m = {k} coordinates"),
            ));
        }
        let mut is_ind = vec![false; 2 * n];
        for &c in &params.independent {
            if c >= 2 * n {
                return Err(bad(
                    "independent",
                    format!("coordinate {c}"),
                    format!("must be < 2n = {}", 2 * n),
                ));
            }
            if is_ind[c] {
                return Err(bad("independent", format!("coordinate {c} twice"), "must be distinct".into()));
            }
            is_ind[c] = true;
        }
        let dep: Vec<usize> = (0..2 * n).filter(|&c| !is_ind[c]).collect();
        let mut pos = vec![0; 2 * n];
        for (i, &c) in params.independent.iter().enumerate() {
            pos[c] = i;
        }
        for (i, &c) in dep.iter().enumerate() {
            pos[c] = i;
        }
        // The rows of S for the independent coordinates are the identity, once and for all.
        let mut s = vec![0.0; 2 * n * k];
        for (kk, &c) in params.independent.iter().enumerate() {
            s[c * k + kk] = 1.0;
        }
        Ok(Self {
            params,
            n,
            m,
            k,
            dep,
            is_ind,
            pos,
            q: vec![Vec2::zeros(); n],
            u: vec![Vec2::zeros(); n],
            w: vec![0.0; k],
            jac: vec![0.0; m * k],
            jd: vec![0.0; m * m],
            jd_inv: vec![0.0; m * m],
            piv: vec![0; m],
            tmp: vec![0.0; m],
            s,
            eta: vec![0.0; 2 * n],
            qdot: vec![0.0; 2 * n],
            gamma: vec![0.0; 2 * n],
            rhs_m: vec![0.0; m],
            work: vec![0.0; m.max(k)],
            col: vec![0.0; m.max(k)],
            nmat: vec![0.0; k * k],
            wdot: vec![0.0; k],
            rcond: None,
        })
    }

    /// The independent coordinates.
    pub fn independent(&self) -> &[usize] {
        &self.params.independent
    }

    /// From `self.q` and `self.w`: factors `J_d`, then computes `S`, `η`, `q̇ = S w + η` and `γ`.
    fn project(&mut self, p: &Problem, at: Instant) -> Result<(), MethodError> {
        let (m, k, cols) = (self.m, self.k, 2 * self.n);
        let sigma = self.params.sigma;
        // J split by columns into J_d (m × m) and J_ind (m × k), straight from the edges:
        // row a has 2 d on robot i's coordinates and −2 d on robot j's.
        self.jd.fill(0.0);
        self.jac.fill(0.0);
        for (a, e) in p.formation.edges().iter().enumerate() {
            let d = (self.q[e.i] - self.q[e.j]) * 2.0;
            for (r, sign) in [(e.i, 1.0), (e.j, -1.0)] {
                for (axis, v) in [(0, d.x), (1, d.y)] {
                    let c = 2 * r + axis;
                    if self.is_ind[c] {
                        self.jac[a * k + self.pos[c]] = sign * v;
                    } else {
                        self.jd[a * m + self.pos[c]] = sign * v;
                    }
                }
            }
        }
        let norm = linalg::norm1(&self.jd, m);
        let threshold = self.params.rcond_min;
        if linalg::lu(&mut self.jd, m, &mut self.piv).is_err() {
            self.rcond = Some(0.0);
            return Err(MethodError::IllConditioned { matrix: "J_d", rcond: 0.0, threshold });
        }
        let (jd, piv, work) = (&self.jd, &self.piv, &mut self.work);
        linalg::inverse(m, &mut self.jd_inv, &mut self.col, |b| linalg::lu_solve(jd, m, piv, b, work));
        let rcond = linalg::rcond_from_inverse(norm, &self.jd_inv, m);
        self.rcond = Some(rcond);
        if rcond < threshold {
            return Err(MethodError::IllConditioned { matrix: "J_d", rcond, threshold });
        }
        // S: identity rows for the independent coordinates (set once), −J_d⁻¹ J_ind for the
        // dependent ones.
        for (b, &d) in self.dep.iter().enumerate() {
            let inv = &self.jd_inv[b * m..(b + 1) * m];
            let row = &mut self.s[d * k..(d + 1) * k];
            for (kk, out) in row.iter_mut().enumerate() {
                let mut v = 0.0;
                for (a, ia) in inv.iter().enumerate() {
                    v -= ia * self.jac[a * k + kk];
                }
                *out = v;
            }
        }
        // η = [0; −J_d⁻¹ (C_t + σ C)].
        for (a, e) in p.formation.edges().iter().enumerate() {
            let len = e.length.eval(at);
            let c = (self.q[e.i] - self.q[e.j]).norm_squared() - len.c * len.c;
            self.rhs_m[a] = -(-2.0 * len.c * len.c_dot + sigma * c);
        }
        linalg::matvec(&self.jd_inv, m, m, &self.rhs_m, &mut self.tmp);
        self.eta.fill(0.0);
        for (b, &d) in self.dep.iter().enumerate() {
            self.eta[d] = self.tmp[b];
        }
        // q̇ = S w + η.
        for c in 0..cols {
            let mut v = self.eta[c];
            for kk in 0..k {
                v += self.s[c * k + kk] * self.w[kk];
            }
            self.qdot[c] = v;
        }
        // γ: J_d γ_dep = −(J̇ q̇ + σ Ċ + C_tt), γ_ind = 0.
        for (a, e) in p.formation.edges().iter().enumerate() {
            let vi = Vec2::new(self.qdot[2 * e.i], self.qdot[2 * e.i + 1]);
            let vj = Vec2::new(self.qdot[2 * e.j], self.qdot[2 * e.j + 1]);
            let ev = p.formation.eval_edge(a, self.q[e.i], self.q[e.j], vi, vj, at);
            self.rhs_m[a] = -(ev.jdot_v + sigma * ev.c_dot + ev.c_tt);
        }
        linalg::matvec(&self.jd_inv, m, m, &self.rhs_m, &mut self.tmp);
        self.gamma.fill(0.0);
        for (b, &d) in self.dep.iter().enumerate() {
            self.gamma[d] = self.tmp[b];
        }
        Ok(())
    }

    /// Solves `(Sᵀ M S) ẇ = rhs` held in `self.wdot`, with `self.nmat` assembled.
    fn solve_w(&mut self) -> Result<(), MethodError> {
        let k = self.k;
        if linalg::cholesky(&mut self.nmat, k).is_err() {
            return Err(MethodError::IllConditioned {
                matrix: "Sᵀ M S",
                rcond: 0.0,
                threshold: self.params.rcond_min,
            });
        }
        linalg::cholesky_solve(&self.nmat, k, &mut self.wdot);
        if self.wdot.iter().any(|v| !v.is_finite()) {
            return Err(MethodError::NonFinite { what: "independent acceleration", robot: None });
        }
        Ok(())
    }

    fn load(&mut self, x: &[f64]) {
        for r in 0..self.n {
            self.q[r] = Vec2::new(x[4 * r], x[4 * r + 1]);
        }
        for (kk, &c) in self.params.independent.iter().enumerate() {
            self.w[kk] = x[slot(c)];
        }
    }
}

impl Method for Projection {
    fn kind(&self) -> MethodKind {
        MethodKind::Projection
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
            let v = [i.velocity.x, i.velocity.y];
            x[4 * r] = i.position.x;
            x[4 * r + 1] = i.position.y;
            for axis in 0..2 {
                x[4 * r + 2 + axis] = if self.is_ind[2 * r + axis] { v[axis] } else { 0.0 };
            }
        }
        Ok(())
    }

    /// The matrix form (6.46) corrected: dense `Sᵀ M S` and `Sᵀ (f − M γ)`.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        let (k, cols) = (self.k, 2 * self.n);
        self.load(x);
        for r in 0..self.n {
            self.u[r] = finite(p.command(self.q[r]), "potential gradient", r)?;
        }
        self.project(p, at)?;
        let mass = |c: usize| p.robots[c / 2].mass;
        for a in 0..k {
            let mut rhs = 0.0;
            for c in 0..cols {
                let u = if c % 2 == 0 { self.u[c / 2].x } else { self.u[c / 2].y };
                let f = u - p.robots[c / 2].damping * self.qdot[c];
                rhs += self.s[c * k + a] * (f - mass(c) * self.gamma[c]);
            }
            self.wdot[a] = rhs;
            for b in 0..k {
                let mut nab = 0.0;
                for c in 0..cols {
                    nab += self.s[c * k + a] * mass(c) * self.s[c * k + b];
                }
                self.nmat[a * k + b] = nab;
            }
        }
        self.solve_w()?;
        dx[..4 * self.n].fill(0.0);
        for c in 0..cols {
            dx[4 * (c / 2) + (c % 2)] = self.qdot[c];
        }
        for (kk, &c) in self.params.independent.iter().enumerate() {
            dx[slot(c)] = self.wdot[kk];
        }
        Ok(())
    }

    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        // Measuring a state is not an evaluation: keep the rcond of the last right-hand side.
        let rcond = self.rcond;
        self.load(x);
        let r = self.project(p, at);
        self.rcond = rcond;
        r?;
        for (r, o) in out.iter_mut().enumerate().take(self.n) {
            *o = RobotKinematics {
                position: self.q[r],
                velocity: Vec2::new(self.qdot[2 * r], self.qdot[2 * r + 1]),
                heading: None,
            };
        }
        Ok(())
    }

    fn last_rcond(&self) -> Option<f64> {
        self.rcond
    }
}

impl Split for Projection {
    fn has_coordinator(&self) -> bool {
        true
    }

    fn uplink(&self, p: &Problem, robot: usize, _at: Instant, local: &[f64]) -> Result<Uplink, MethodError> {
        let q = Vec2::new(local[0], local[1]);
        let u = finite(p.command(q), "potential gradient", robot)?;
        Ok(Uplink { q: [q.x, q.y], a: [local[2], local[3]], b: [u.x, u.y] })
    }

    /// Per robot: `Sᵀ M S = Σᵢ Sᵢᵀ Mᵢ Sᵢ` and `Sᵀ (f − M γ) = Σᵢ Sᵢᵀ (fᵢ − Mᵢ γᵢ)` (6.48).
    fn coordinate(
        &mut self,
        p: &Problem,
        at: Instant,
        up: &[Uplink],
        down: &mut [Downlink],
    ) -> Result<(), MethodError> {
        let k = self.k;
        for (r, msg) in up.iter().enumerate().take(self.n) {
            self.q[r] = v2(msg.q);
            self.u[r] = v2(msg.b);
        }
        for (kk, &c) in self.params.independent.iter().enumerate() {
            self.w[kk] = up[c / 2].a[c % 2];
        }
        self.project(p, at)?;
        self.nmat.fill(0.0);
        self.wdot.fill(0.0);
        for r in 0..self.n {
            let robot = &p.robots[r];
            let (c0, c1) = (2 * r, 2 * r + 1);
            let fx = self.u[r].x - robot.damping * self.qdot[c0] - robot.mass * self.gamma[c0];
            let fy = self.u[r].y - robot.damping * self.qdot[c1] - robot.mass * self.gamma[c1];
            for a in 0..k {
                let (sxa, sya) = (self.s[c0 * k + a], self.s[c1 * k + a]);
                self.wdot[a] += sxa * fx + sya * fy;
                for b in 0..k {
                    self.nmat[a * k + b] +=
                        robot.mass * (sxa * self.s[c0 * k + b] + sya * self.s[c1 * k + b]);
                }
            }
        }
        self.solve_w()?;
        for (r, d) in down.iter_mut().enumerate().take(self.n) {
            *d = Downlink { a: [self.qdot[2 * r], self.qdot[2 * r + 1]], b: [0.0; 2] };
        }
        for (kk, &c) in self.params.independent.iter().enumerate() {
            down[c / 2].b[c % 2] = self.wdot[kk];
        }
        Ok(())
    }

    fn local_rate(
        &self,
        _p: &Problem,
        robot: usize,
        _at: Instant,
        _local: &[f64],
        _up: &[Uplink],
        down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        finite(v2(down.a), "velocity", robot)?;
        rate[..4].copy_from_slice(&[down.a[0], down.a[1], down.b[0], down.b[1]]);
        Ok(())
    }
}
