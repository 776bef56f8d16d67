//! Distance constraints over an edge list (chapter 6, (6.27)–(6.35), corrected).
//!
//! For an edge `e = (i, j)` with desired length `c(t)`:
//! `C_e = ‖q_i − q_j‖² − c²`, `∂C_e/∂q_i = 2 (q_i − q_j)ᵀ = −∂C_e/∂q_j` (THESIS_NOTES item 2: the
//! thesis drops the factor 2), `C_t = −2 c ċ`, `C_tt = −2 (ċ² + c c̈)` (item 4), and
//! `J̇ v = 2 ‖v_i − v_j‖²`.

use serde::{Deserialize, Serialize};

use super::schedule::{LengthState, Schedule, ScheduleError};
use crate::time::Instant;
use crate::Vec2;

/// One distance constraint between robots `i` and `j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// First robot (index).
    pub i: usize,
    /// Second robot (index).
    pub j: usize,
    /// Desired distance over time.
    pub length: Schedule,
}

/// Everything one evaluation of an edge needs, computed once.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EdgeEval {
    /// `q_i − q_j`
    pub d: Vec2,
    /// `v_i − v_j`
    pub dv: Vec2,
    /// Desired length and its derivatives.
    pub len: LengthState,
    /// `C = ‖d‖² − c²`
    pub c: f64,
    /// `∂C/∂t = −2 c ċ`
    pub c_t: f64,
    /// `∂²C/∂t² = −2 (ċ² + c c̈)`
    pub c_tt: f64,
    /// `Ċ = J v + C_t = 2 d·dv + C_t`
    pub c_dot: f64,
    /// `J̇ v = 2 ‖dv‖²`
    pub jdot_v: f64,
}

/// A formation that cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormationError {
    /// An edge names a robot that does not exist.
    #[error("edge {edge} names robot {robot}, but there are only {n} robots")]
    UnknownRobot {
        /// Edge index.
        edge: usize,
        /// Offending robot index.
        robot: usize,
        /// Number of robots.
        n: usize,
    },
    /// An edge joins a robot to itself.
    #[error("edge {edge} joins robot {robot} to itself")]
    SelfLoop {
        /// Edge index.
        edge: usize,
        /// Robot index.
        robot: usize,
    },
    /// Two edges join the same pair.
    #[error("edges {first} and {second} both join robots {i} and {j}")]
    Duplicate {
        /// Earlier edge.
        first: usize,
        /// Later edge.
        second: usize,
        /// Robot.
        i: usize,
        /// Robot.
        j: usize,
    },
    /// A schedule is invalid.
    #[error("edge {edge}: {source}")]
    Schedule {
        /// Edge index.
        edge: usize,
        /// Why.
        source: ScheduleError,
    },
}

/// Distance constraints among `n` robots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Formation {
    n_robots: usize,
    edges: Vec<Edge>,
    incident: Vec<Vec<usize>>,
    kinks: Vec<f64>,
}

/// Edge `edge` joins two distinct existing robots of `n`: the check every edge list passes,
/// here and in the rigidity analysis (which, unlike a formation, accepts repeated pairs).
pub(crate) fn check_endpoints(edge: usize, i: usize, j: usize, n: usize) -> Result<(), FormationError> {
    for robot in [i, j] {
        if robot >= n {
            return Err(FormationError::UnknownRobot { edge, robot, n });
        }
    }
    if i == j {
        return Err(FormationError::SelfLoop { edge, robot: i });
    }
    Ok(())
}

impl Formation {
    /// Builds and validates a formation over `n_robots` robots.
    pub fn new(n_robots: usize, edges: Vec<Edge>) -> Result<Self, FormationError> {
        let mut incident = vec![Vec::new(); n_robots];
        // Unordered robot pair → first edge joining it (linear in m, not quadratic).
        let mut seen = std::collections::HashMap::with_capacity(edges.len());
        for (k, e) in edges.iter().enumerate() {
            check_endpoints(k, e.i, e.j, n_robots)?;
            if let Some(&first) = seen.get(&(e.i.min(e.j), e.i.max(e.j))) {
                return Err(FormationError::Duplicate { first, second: k, i: e.i, j: e.j });
            }
            seen.insert((e.i.min(e.j), e.i.max(e.j)), k);
            e.length.validate().map_err(|source| FormationError::Schedule { edge: k, source })?;
            incident[e.i].push(k);
            incident[e.j].push(k);
        }
        let mut kinks: Vec<f64> = edges.iter().flat_map(|e| e.length.kinks().iter().map(|k| k.0)).collect();
        kinks.sort_by(f64::total_cmp);
        kinks.dedup();
        Ok(Self { n_robots, edges, incident, kinks })
    }

    /// A formation without constraints.
    pub fn none(n_robots: usize) -> Self {
        Self { n_robots, edges: Vec::new(), incident: vec![Vec::new(); n_robots], kinks: Vec::new() }
    }

    /// Number of robots.
    pub fn n_robots(&self) -> usize {
        self.n_robots
    }

    /// Number of constraints `m`.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// True without constraints.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The edges.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Edges incident to `robot`.
    pub fn incident(&self, robot: usize) -> &[usize] {
        &self.incident[robot]
    }

    /// The constraint neighbours of every robot (the other ends of its edges), sorted, each
    /// once: whose uplinks a robot reads under Method II, and how the channels are sized.
    pub fn neighbours(&self) -> Vec<Vec<usize>> {
        (0..self.n_robots())
            .map(|r| {
                let mut v: Vec<usize> = self
                    .incident(r)
                    .iter()
                    .map(|&e| {
                        let edge = &self.edges()[e];
                        if edge.i == r {
                            edge.j
                        } else {
                            edge.i
                        }
                    })
                    .collect();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect()
    }

    /// Sorted times at which some schedule has a kink; the integrator makes them step boundaries.
    pub fn kinks(&self) -> &[f64] {
        &self.kinks
    }

    /// Evaluates edge `e` from the positions and velocities of its two robots.
    #[inline]
    pub fn eval_edge(&self, e: usize, qi: Vec2, qj: Vec2, vi: Vec2, vj: Vec2, at: Instant) -> EdgeEval {
        let len = self.edges[e].length.eval(at);
        let d = qi - qj;
        let dv = vi - vj;
        let c_t = -2.0 * len.c * len.c_dot;
        EdgeEval {
            d,
            dv,
            len,
            c: d.norm_squared() - len.c * len.c,
            c_t,
            c_tt: -2.0 * (len.c_dot * len.c_dot + len.c * len.c_ddot),
            c_dot: 2.0 * d.dot(&dv) + c_t,
            jdot_v: 2.0 * dv.norm_squared(),
        }
    }

    /// Constraint values `C(q, t)`, one per edge.
    pub fn residuals(&self, q: &[Vec2], at: Instant, out: &mut [f64]) {
        for (k, e) in self.edges.iter().enumerate() {
            let c = e.length.eval(at).c;
            out[k] = (q[e.i] - q[e.j]).norm_squared() - c * c;
        }
    }

    /// The constraint Jacobian `J = ∂C/∂q` (m × 2n, row-major, coordinates ordered
    /// x₁, y₁, x₂, y₂, …).
    pub fn jacobian(&self, q: &[Vec2], out: &mut [f64]) {
        self.fill_pairs(q, out, 2.0);
    }

    /// `J̇ = ∂(J v)/∂q` for velocities `v` (m × 2n, row-major).
    pub fn jacobian_dot(&self, v: &[Vec2], out: &mut [f64]) {
        self.fill_pairs(v, out, 2.0);
    }

    fn fill_pairs(&self, p: &[Vec2], out: &mut [f64], scale: f64) {
        let cols = 2 * self.n_robots;
        out[..self.edges.len() * cols].fill(0.0);
        for (k, e) in self.edges.iter().enumerate() {
            let d = (p[e.i] - p[e.j]) * scale;
            let row = &mut out[k * cols..(k + 1) * cols];
            row[2 * e.i] = d.x;
            row[2 * e.i + 1] = d.y;
            row[2 * e.j] = -d.x;
            row[2 * e.j + 1] = -d.y;
        }
    }

    /// Total formation error (7.4): `sqrt(Σ_e (‖q_i − q_j‖ − c_e(t))²)`.
    pub fn formation_error(&self, q: &[Vec2], at: Instant) -> f64 {
        self.edges
            .iter()
            .map(|e| {
                let r = (q[e.i] - q[e.j]).norm() - e.length.eval(at).c;
                r * r
            })
            // Not `sum`: an empty f64 sum is −0.0, which a free group would report as "-0.0".
            .fold(0.0, |acc, r2| acc + r2)
            .sqrt()
    }
}
