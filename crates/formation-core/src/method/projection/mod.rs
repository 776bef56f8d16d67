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
//! State. Every robot stores its full velocity, `[x, y, vx, vy]`; under any choice of
//! independent coordinates `w = v_ind`, so changing the choice needs no remapping. The position
//! rate is the projected `q̇ = S w + η` (positions stay on the manifold), the velocity rate is
//! `q̈ = S ẇ + γ` for every coordinate (for the independent ones exactly `ẇ`): the stored
//! dependent velocities follow `(S w + η)_dep` up to the integration error (they obey the same
//! ODE along the exact flow).
//!
//! Choice (`choice.rs`). `independent` is either a fixed list or [`Independent::Auto`]: the
//! choice of [`choice::Picker`] at the first evaluation, re-picked at the first stage of a step
//! (`at.t == at.step_start`, so every stage of a step uses one choice) whenever the estimated
//! rcond of `J_d` is below `repick_below`. The run still fails with `IllConditioned` if the
//! best choice is below `rcond_min` (a genuine singularity of `J`, e.g. collinear robots).
//!
//! Factorization (`factorization.rs`). `J_d` is sparse (a row per edge, ≤ 4 entries): its
//! pattern and pivot order are analysed once per choice (`SparseLu::analyze`, rows and columns in the reverse
//! Cuthill–McKee order of the robots), refactored in place every stage, its rcond estimated from
//! solves (Hager–Higham, [`crate::linalg::condest`]); `S`'s dependent rows take `k` solves, η and γ one
//! each. Nothing on the per-stage path is dense beyond `2n × k` and `k × k`.
//!
//! Split form: robot `i` sends `(qᵢ, vᵢ, uᵢ)`; the coordinator computes `S`, `η`, `γ`,
//! `(Sᵀ M S)⁻¹` and the per-robot sums, and returns `(q̇ᵢ, q̈ᵢ)`; robot `i` integrates its
//! slice with them. Robots never need the choice.

pub mod choice;
mod factorization;

use serde::{Deserialize, Serialize};

use self::choice::{Choice, Repicks};
use self::factorization::Factorization;
use super::{
    finite, v2, Downlink, Layout, Method, MethodError, MethodKind, RobotInit, RobotKinematics, Split, Uplink,
};
use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Which coordinates are independent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Independent {
    /// Chosen from the positions, re-chosen when `J_d`'s conditioning degrades.
    Auto,
    /// Fixed indices into `(x₁, y₁, x₂, y₂, …)`; `2n − m` of them.
    Fixed(Vec<usize>),
}

/// Default `repick_below`: re-pick once the estimated rcond of `J_d` falls under 5 × 10⁻².
/// Measured on `turn360` (a triangle turning 495°): the best choice's rcond is 0.25–0.45 at
/// every orientation; thresholds from 10⁻² to 10⁻¹ all give the same 5 re-picks at round-off
/// formation error (3 × 10⁻¹⁵), 2 × 10⁻³ lets the error grow to 2.6 × 10⁻¹⁴, and 0.2 / 0.3
/// re-pick 8 / 16 times for nothing. 5 × 10⁻² sits a factor 5 below the worst best choice and
/// 5000 above the default `rcond_min`; it is also where the split ≡ centralized test needs
/// rcond for 10⁻¹² agreement. Chapter 7 case 2 never re-picks (its automatic choice stays
/// above 0.23).
pub const DEFAULT_REPICK_BELOW: f64 = 5e-2;

/// Parameters of Method III.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProjectionParams {
    /// First-order Baumgarte gain σ (> 0).
    pub sigma: f64,
    /// Independent coordinates.
    pub independent: Independent,
    /// Smallest acceptable reciprocal condition number of `J_d`.
    pub rcond_min: f64,
    /// With [`Independent::Auto`]: re-pick at a step start when rcond(`J_d`) is below this
    /// (ignored for a fixed choice).
    pub repick_below: f64,
}

/// Method III.
#[derive(Debug, Clone)]
pub struct Projection {
    params: ProjectionParams,
    n: usize,
    layout: Layout,
    /// The independent coordinates and when to change them.
    choice: Choice,
    /// `J_d` and everything solved with it.
    fact: Factorization,
    // Scratch.
    q: Vec<Vec2>,
    /// Full velocities per coordinate (`w = v_ind` once the choice is settled).
    v: Vec<f64>,
    u: Vec<Vec2>,
    w: Vec<f64>,
    rcond: Option<f64>,
}

/// Why `J_d` could not be used.
fn ill(rcond: f64, threshold: f64) -> MethodError {
    MethodError::IllConditioned { matrix: "J_d", rcond, threshold }
}

impl Projection {
    /// Sets up Method III for `p`; checks σ, the thresholds and a fixed set of independent
    /// coordinates.
    pub fn new(p: &Problem, params: ProjectionParams) -> Result<Self, MethodError> {
        let layout = Layout::new(p, "projection")?;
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
        if !(params.repick_below.is_finite() && (params.rcond_min..1.0).contains(&params.repick_below)) {
            return Err(bad(
                "repick_below",
                params.repick_below.to_string(),
                format!("must be in [rcond_min, 1) = [{}, 1)", params.rcond_min),
            ));
        }
        let k = 2 * n - m;
        if let Independent::Fixed(list) = &params.independent {
            if list.len() != k {
                return Err(bad(
                    "independent",
                    format!("{} coordinates", list.len()),
                    format!("must list 2n − m = {k} coordinates"),
                ));
            }
            let mut seen = vec![false; 2 * n];
            for &c in list {
                if c >= 2 * n {
                    return Err(bad(
                        "independent",
                        format!("coordinate {c}"),
                        format!("must be < 2n = {}", 2 * n),
                    ));
                }
                if seen[c] {
                    return Err(bad(
                        "independent",
                        format!("coordinate {c} twice"),
                        "must be distinct".into(),
                    ));
                }
                seen[c] = true;
            }
        }
        let edges: Vec<(usize, usize)> = p.formation.edges().iter().map(|e| (e.i, e.j)).collect();
        let choice = Choice::new(n, k, &params.independent, params.repick_below);
        let mut fact = Factorization::new(n, edges);
        if choice.is_made() {
            fact.install(&choice);
        }
        Ok(Self {
            n,
            layout,
            choice,
            fact,
            q: vec![Vec2::zeros(); n],
            v: vec![0.0; 2 * n],
            u: vec![Vec2::zeros(); n],
            w: vec![0.0; k],
            rcond: None,
            params,
        })
    }

    /// The independent coordinates in use (empty for an automatic choice before the first
    /// evaluation).
    pub fn independent(&self) -> &[usize] {
        &self.choice.ind
    }

    /// The parameters.
    pub fn params(&self) -> &ProjectionParams {
        &self.params
    }

    /// Stored entries of the current factors `L + U` and of `J_d` (0 before the first
    /// evaluation): the fill of the sparse factorization.
    pub fn factor_sizes(&self) -> (usize, usize) {
        self.fact.sizes()
    }

    /// The initial choice and every re-pick so far.
    pub fn history(&self) -> &Repicks {
        self.choice.history()
    }

    /// From `self.q` and `self.v`: factors `J_d` (choosing or re-choosing the independent
    /// coordinates if allowed), then computes `S`, `η`, `q̇ = S w + η` and `γ`.
    fn project(&mut self, p: &Problem, at: Instant, may_repick: bool) -> Result<(), MethodError> {
        let threshold = self.params.rcond_min;
        if !self.fact.has_choice() {
            self.choice.pick(&self.q, self.fact.edges());
            self.fact.install(&self.choice);
        }
        let step_start = at.t == at.step_start;
        let mut rcond = self.fact.factor(&self.choice, &self.q, step_start);
        // Picking again allocates nothing; only a different choice is installed (and analysed,
        // which allocates: once per re-pick).
        if self.choice.wants_repick(rcond, step_start, may_repick)
            && self.choice.repick(&self.q, self.fact.edges())
        {
            self.fact.install(&self.choice);
            let before = rcond;
            rcond = self.fact.factor(&self.choice, &self.q, true);
            self.choice.record_repick(at.t, before, rcond);
        }
        self.rcond = Some(rcond);
        if rcond.is_nan() || rcond < threshold || !self.fact.is_factored() {
            return Err(ill(rcond, threshold));
        }
        for (kk, &c) in self.choice.ind.iter().enumerate() {
            self.w[kk] = self.v[c];
        }
        self.fact.project(&self.choice, p, at, &self.q, &self.w, self.params.sigma);
        Ok(())
    }

    /// Loads positions into `self.q` and the full velocities into `self.v`.
    fn load(&mut self, x: &[f64]) {
        for r in 0..self.n {
            let (q, v) = self.layout.pos_vel(x, r);
            self.q[r] = q;
            (self.v[2 * r], self.v[2 * r + 1]) = (v.x, v.y);
        }
    }
}

impl Method for Projection {
    fn kind(&self) -> MethodKind {
        MethodKind::Projection
    }

    fn state_len(&self) -> usize {
        self.layout.len()
    }

    fn slice(&self, robot: usize) -> std::ops::Range<usize> {
        self.layout.slice(robot)
    }

    /// Positions as given; velocities projected onto the velocity constraint through the
    /// (initial) choice: `v = S v_ind + η` (left as given if `J_d` is singular there).
    fn init_state(
        &mut self,
        p: &Problem,
        at: Instant,
        init: &[RobotInit],
        x: &mut [f64],
    ) -> Result<(), MethodError> {
        self.layout.write_init(init, x);
        let rcond = self.rcond;
        self.load(x);
        let r = self.project(p, at, false);
        self.rcond = rcond;
        // A choice singular at the start keeps the given velocities: the first evaluation then
        // fails with the reason, at step 1, like any other numerical failure of the run.
        if r.is_ok() {
            for r in 0..self.n {
                let o = self.layout.slice(r).start;
                x[o + 2] = self.fact.qdot[2 * r];
                x[o + 3] = self.fact.qdot[2 * r + 1];
            }
        }
        Ok(())
    }

    /// The matrix form (6.46) corrected: dense `Sᵀ M S` and `Sᵀ (f − M γ)`.
    fn rhs(&mut self, p: &Problem, at: Instant, x: &[f64], dx: &mut [f64]) -> Result<(), MethodError> {
        let (k, cols) = (self.w.len(), 2 * self.n);
        self.load(x);
        for r in 0..self.n {
            let v = Vec2::new(self.v[2 * r], self.v[2 * r + 1]);
            self.u[r] = finite(p.command(self.q[r], v, at), "potential gradient", r)?;
        }
        self.project(p, at, true)?;
        let mass = |c: usize| p.robots[c / 2].mass;
        let fact = &mut self.fact;
        for a in 0..k {
            let mut rhs = 0.0;
            for c in 0..cols {
                let u = if c % 2 == 0 { self.u[c / 2].x } else { self.u[c / 2].y };
                let f = u - p.robots[c / 2].damping * fact.qdot[c];
                rhs += fact.s[c * k + a] * (f - mass(c) * fact.gamma[c]);
            }
            fact.wdot[a] = rhs;
            for b in 0..k {
                let mut nab = 0.0;
                for c in 0..cols {
                    nab += fact.s[c * k + a] * mass(c) * fact.s[c * k + b];
                }
                fact.nmat[a * k + b] = nab;
            }
        }
        self.fact.solve_w(self.params.rcond_min)?;
        for r in 0..self.n {
            let (fact, choice) = (&self.fact, &self.choice);
            let r_q = Vec2::new(fact.qdot[2 * r], fact.qdot[2 * r + 1]);
            let r_v = Vec2::new(fact.accel(choice, 2 * r), fact.accel(choice, 2 * r + 1));
            let slice = self.layout.slice(r);
            p.robots[r].model.formation_rate(&x[slice.clone()], r_q, r_v, &mut dx[slice]);
        }
        Ok(())
    }

    /// Positions and velocities. A fixed choice reports the projected `q̇ = S w + η` (as the
    /// position rate uses); the automatic choice reports the stored velocities, which differ
    /// from it by the integration error only — so the report depends on the state alone, never
    /// on the re-pick history (a second instance that only measures, like the multi-process
    /// coordinator's trajectory book, reports the same).
    fn kinematics(
        &mut self,
        p: &Problem,
        at: Instant,
        x: &[f64],
        out: &mut [RobotKinematics],
    ) -> Result<(), MethodError> {
        if self.params.independent == Independent::Auto {
            self.layout.kinematics(p, x, out);
            return Ok(());
        }
        // Measuring a state is not an evaluation: keep the rcond of the last right-hand side.
        let rcond = self.rcond;
        self.load(x);
        let r = self.project(p, at, false);
        self.rcond = rcond;
        r?;
        for (r, o) in out.iter_mut().enumerate().take(self.n) {
            *o = RobotKinematics {
                position: self.q[r],
                velocity: Vec2::new(self.fact.qdot[2 * r], self.fact.qdot[2 * r + 1]),
                heading: p.robots[r].model.heading(&x[self.layout.slice(r)]),
            };
        }
        Ok(())
    }

    fn last_rcond(&self) -> Option<f64> {
        self.rcond
    }

    fn repicks(&self) -> Option<&Repicks> {
        Some(self.choice.history())
    }
}

impl Split for Projection {
    fn has_coordinator(&self) -> bool {
        true
    }

    fn uplink(&self, p: &Problem, robot: usize, at: Instant, local: &[f64]) -> Result<Uplink, MethodError> {
        let q = Vec2::new(local[0], local[1]);
        let u = finite(p.command(q, Vec2::new(local[2], local[3]), at), "potential gradient", robot)?;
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
        let k = self.w.len();
        for (r, msg) in up.iter().enumerate().take(self.n) {
            self.q[r] = v2(msg.q);
            self.u[r] = v2(msg.b);
            self.v[2 * r] = msg.a[0];
            self.v[2 * r + 1] = msg.a[1];
        }
        self.project(p, at, true)?;
        let fact = &mut self.fact;
        fact.nmat.fill(0.0);
        fact.wdot.fill(0.0);
        for r in 0..self.n {
            let robot = &p.robots[r];
            let (c0, c1) = (2 * r, 2 * r + 1);
            let fx = self.u[r].x - robot.damping * fact.qdot[c0] - robot.mass * fact.gamma[c0];
            let fy = self.u[r].y - robot.damping * fact.qdot[c1] - robot.mass * fact.gamma[c1];
            for a in 0..k {
                let (sxa, sya) = (fact.s[c0 * k + a], fact.s[c1 * k + a]);
                fact.wdot[a] += sxa * fx + sya * fy;
                for b in 0..k {
                    fact.nmat[a * k + b] +=
                        robot.mass * (sxa * fact.s[c0 * k + b] + sya * fact.s[c1 * k + b]);
                }
            }
        }
        self.fact.solve_w(self.params.rcond_min)?;
        let (fact, choice) = (&self.fact, &self.choice);
        for (r, d) in down.iter_mut().enumerate().take(self.n) {
            *d = Downlink {
                a: [fact.qdot[2 * r], fact.qdot[2 * r + 1]],
                b: [fact.accel(choice, 2 * r), fact.accel(choice, 2 * r + 1)],
            };
        }
        Ok(())
    }

    fn local_rate(
        &self,
        p: &Problem,
        robot: usize,
        _at: Instant,
        local: &[f64],
        _up: &[Uplink],
        down: &Downlink,
        rate: &mut [f64],
    ) -> Result<(), MethodError> {
        finite(v2(down.a), "velocity", robot)?;
        p.robots[robot].model.formation_rate(local, v2(down.a), v2(down.b), rate);
        Ok(())
    }
}
