//! Method III's linear algebra under one choice of coordinates: the sparse `J_d` (pattern, pivot
//! order, in-place refactorization, rcond estimate), then `S`, `η`, `q̇ = S w + η`, `γ`, and the
//! solve of `(Sᵀ M S) ẇ = …`.

use super::choice::{rcm_rank, Choice};
use crate::linalg;
use crate::linalg::condest;
use crate::linalg::sparse_lu::{self, Pattern, SparseLu};
use crate::method::MethodError;
use crate::problem::Problem;
use crate::time::Instant;
use crate::Vec2;

/// Re-analyse the static pivot order at a step start when the pivot quality falls below this.
const REANALYZE_BELOW: f64 = 1e-2;

/// Where the factorization of `J_d` stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// No choice installed: no pattern yet.
    Unchosen,
    /// A choice's pattern is installed; its pivot order is not analysed (or the analysis failed).
    Unanalysed,
    /// Pivot order analysed and the last numerical factorization succeeded.
    Factored,
    /// Pivot order analysed but the last numerical refactorization broke down.
    Broken,
}

/// `J_d`'s sparse LU and everything solved with it, under the installed choice.
#[derive(Debug, Clone)]
pub(super) struct Factorization {
    n: usize,
    m: usize,
    k: usize,
    edges: Vec<(usize, usize)>,
    /// Reverse Cuthill–McKee rank of every robot (the factorization's order).
    rank: Vec<usize>,
    stage: Stage,
    pattern: Pattern,
    row_order: Vec<usize>,
    col_rank: Vec<usize>,
    jd: Vec<f64>,
    lu: SparseLu,
    /// `J_ind`, the columns of J of the independent coordinates (m × k).
    jac: Vec<f64>,
    /// `S` (2n × k, row-major).
    pub s: Vec<f64>,
    /// `η` per coordinate.
    pub eta: Vec<f64>,
    /// `q̇ = S w + η` per coordinate.
    pub qdot: Vec<f64>,
    /// `γ` per coordinate.
    pub gamma: Vec<f64>,
    rhs_m: Vec<f64>,
    work: Vec<f64>,
    work_t: Vec<f64>,
    cwork: Vec<f64>,
    /// `Sᵀ M S` (k × k), assembled by the caller, factored in place by [`Self::solve_w`].
    pub nmat: Vec<f64>,
    /// The right-hand side `Sᵀ (f − M γ)`, then `ẇ`.
    pub wdot: Vec<f64>,
}

impl Factorization {
    /// Scratch for `n` robots and the edge list `edges` (`k = 2n − m` independent coordinates).
    pub fn new(n: usize, edges: Vec<(usize, usize)>) -> Self {
        let m = edges.len();
        let k = 2 * n - m;
        Self {
            n,
            m,
            k,
            rank: rcm_rank(n, &edges),
            edges,
            stage: Stage::Unchosen,
            pattern: Pattern::default(),
            row_order: Vec::with_capacity(m),
            col_rank: vec![0; m],
            jd: Vec::with_capacity(4 * m),
            lu: SparseLu::default(),
            jac: vec![0.0; m * k],
            s: vec![0.0; 2 * n * k],
            eta: vec![0.0; 2 * n],
            qdot: vec![0.0; 2 * n],
            gamma: vec![0.0; 2 * n],
            rhs_m: vec![0.0; m],
            work: vec![0.0; m],
            work_t: vec![0.0; m],
            cwork: vec![0.0; 3 * m],
            nmat: vec![0.0; k * k],
            wdot: vec![0.0; k],
        }
    }

    /// The edges, as `(i, j)` robot pairs.
    pub fn edges(&self) -> &[(usize, usize)] {
        &self.edges
    }

    /// Whether a choice is installed.
    pub fn has_choice(&self) -> bool {
        self.stage != Stage::Unchosen
    }

    /// Stored entries of the current factors `L + U` and of `J_d` (0 before the first
    /// evaluation): the fill of the sparse factorization.
    pub fn sizes(&self) -> (usize, usize) {
        let analysed = matches!(self.stage, Stage::Factored | Stage::Broken);
        (if analysed { self.lu.nnz() } else { 0 }, self.pattern.nnz())
    }

    /// Installs the pattern of `J_d` under `choice` and its elimination order (allocates; once
    /// per choice).
    pub fn install(&mut self, choice: &Choice) {
        let (m, k) = (self.m, self.k);
        for (i, &c) in choice.dep.iter().enumerate() {
            self.col_rank[i] = 2 * self.rank[c / 2] + c % 2;
        }
        // Pattern: row a holds edge a's dependent coordinates in the order (i.x, i.y, j.x, j.y).
        self.pattern.n = m;
        self.pattern.ptr.clear();
        self.pattern.col.clear();
        self.pattern.ptr.push(0);
        for &(i, j) in &self.edges {
            for c in [2 * i, 2 * i + 1, 2 * j, 2 * j + 1] {
                if !choice.is_ind[c] {
                    self.pattern.col.push(choice.pos[c]);
                }
            }
            self.pattern.ptr.push(self.pattern.col.len());
        }
        self.jd.clear();
        self.jd.resize(self.pattern.nnz(), 0.0);
        // Rows in the order their later robot enters the RCM order: a frontal elimination.
        self.row_order.clear();
        self.row_order.extend(0..m);
        let (rank, edges) = (&self.rank, &self.edges);
        self.row_order.sort_by_key(|&a| {
            let (i, j) = edges[a];
            (rank[i].max(rank[j]), rank[i].min(rank[j]), a)
        });
        // The rows of S for the independent coordinates are the identity.
        self.s.fill(0.0);
        for (kk, &c) in choice.ind.iter().enumerate() {
            self.s[c * k + kk] = 1.0;
        }
        self.stage = Stage::Unanalysed;
    }

    /// Fills `J_d` (sparse) and `J_ind` (m × k) at positions `q`: row a has 2 d on robot i's
    /// coordinates and −2 d on robot j's.
    fn fill_jacobian(&mut self, choice: &Choice, q: &[Vec2]) {
        let k = self.k;
        self.jac.fill(0.0);
        let mut e = 0;
        for (a, &(i, j)) in self.edges.iter().enumerate() {
            let d = (q[i] - q[j]) * 2.0;
            for (c, v) in [(2 * i, d.x), (2 * i + 1, d.y), (2 * j, -d.x), (2 * j + 1, -d.y)] {
                if choice.is_ind[c] {
                    self.jac[a * k + choice.pos[c]] = v;
                } else {
                    self.jd[e] = v;
                    e += 1;
                }
            }
        }
    }

    /// Factors `J_d` at `q` under the installed choice and estimates its rcond (0 if the
    /// factorization broke down). `step_start`: a re-analysis of the pivots is allowed.
    pub fn factor(&mut self, choice: &Choice, q: &[Vec2], step_start: bool) -> f64 {
        self.fill_jacobian(choice, q);
        let ok = match self.stage {
            Stage::Factored | Stage::Broken => match self.lu.refactor(&self.pattern, &self.jd) {
                Ok(quality) if quality >= REANALYZE_BELOW || !step_start => true,
                Ok(_) => self.analyse(),
                Err(_) if step_start => self.analyse(),
                Err(_) => false,
            },
            Stage::Unanalysed | Stage::Unchosen => self.analyse(),
        };
        if !ok {
            if self.stage == Stage::Factored {
                self.stage = Stage::Broken;
            }
            return 0.0;
        }
        self.stage = Stage::Factored;
        let norm = sparse_lu::norm1(&self.pattern, &self.jd, &mut self.rhs_m);
        let (lu, work, work_t) = (&self.lu, &mut self.work, &mut self.work_t);
        let inv =
            condest::inverse_norm1(self.m, &mut self.cwork, |b| lu.solve(b, work), |b| lu.solve_t(b, work_t));
        condest::rcond_estimate(norm, inv)
    }

    /// Whether the last [`Self::factor`] succeeded.
    pub fn is_factored(&self) -> bool {
        self.stage == Stage::Factored
    }

    /// Analyses the pivot order; the stage becomes `Factored` (by the caller) or `Unanalysed`.
    fn analyse(&mut self) -> bool {
        let ok = self.lu.analyze(&self.pattern, &self.jd, &self.row_order, &self.col_rank).is_ok();
        if !ok {
            self.stage = Stage::Unanalysed;
        }
        ok
    }

    /// With `J_d` factored at `q`: `S`, `η`, `q̇ = S w + η` and `γ` (σ the Baumgarte gain).
    pub fn project(&mut self, choice: &Choice, p: &Problem, at: Instant, q: &[Vec2], w: &[f64], sigma: f64) {
        let (m, k, cols) = (self.m, self.k, 2 * self.n);
        // S: identity rows for the independent coordinates (set per choice), −J_d⁻¹ J_ind for
        // the dependent ones.
        for kk in 0..k {
            for a in 0..m {
                self.rhs_m[a] = -self.jac[a * k + kk];
            }
            self.lu.solve(&mut self.rhs_m, &mut self.work);
            for (b, &d) in choice.dep.iter().enumerate() {
                self.s[d * k + kk] = self.rhs_m[b];
            }
        }
        // η = [0; −J_d⁻¹ (C_t + σ C)].
        for (a, e) in p.formation.edges().iter().enumerate() {
            let len = e.length.eval(at);
            let c = (q[e.i] - q[e.j]).norm_squared() - len.c * len.c;
            self.rhs_m[a] = -(-2.0 * len.c * len.c_dot + sigma * c);
        }
        self.lu.solve(&mut self.rhs_m, &mut self.work);
        self.eta.fill(0.0);
        for (b, &d) in choice.dep.iter().enumerate() {
            self.eta[d] = self.rhs_m[b];
        }
        // q̇ = S w + η.
        for c in 0..cols {
            let mut v = self.eta[c];
            for (kk, wk) in w.iter().enumerate() {
                v += self.s[c * k + kk] * wk;
            }
            self.qdot[c] = v;
        }
        // γ: J_d γ_dep = −(J̇ q̇ + σ Ċ + C_tt), γ_ind = 0.
        for (a, e) in p.formation.edges().iter().enumerate() {
            let vi = Vec2::new(self.qdot[2 * e.i], self.qdot[2 * e.i + 1]);
            let vj = Vec2::new(self.qdot[2 * e.j], self.qdot[2 * e.j + 1]);
            let ev = p.formation.eval_edge(a, q[e.i], q[e.j], vi, vj, at);
            self.rhs_m[a] = -(ev.jdot_v + sigma * ev.c_dot + ev.c_tt);
        }
        self.lu.solve(&mut self.rhs_m, &mut self.work);
        self.gamma.fill(0.0);
        for (b, &d) in choice.dep.iter().enumerate() {
            self.gamma[d] = self.rhs_m[b];
        }
    }

    /// Solves `(Sᵀ M S) ẇ = rhs` held in `wdot`, with `nmat` assembled.
    pub fn solve_w(&mut self, rcond_min: f64) -> Result<(), MethodError> {
        let k = self.k;
        if linalg::cholesky(&mut self.nmat, k).is_err() {
            return Err(MethodError::IllConditioned { matrix: "Sᵀ M S", rcond: 0.0, threshold: rcond_min });
        }
        linalg::cholesky_solve(&self.nmat, k, &mut self.wdot);
        if self.wdot.iter().any(|v| !v.is_finite()) {
            return Err(MethodError::NonFinite { what: "independent acceleration", robot: None });
        }
        Ok(())
    }

    /// The acceleration of coordinate `c`: `ẇ` if independent, `(S ẇ + γ)_c` otherwise.
    #[inline]
    pub fn accel(&self, choice: &Choice, c: usize) -> f64 {
        if choice.is_ind[c] {
            self.wdot[choice.pos[c]]
        } else {
            let k = self.k;
            let mut v = self.gamma[c];
            for kk in 0..k {
                v += self.s[c * k + kk] * self.wdot[kk];
            }
            v
        }
    }
}
