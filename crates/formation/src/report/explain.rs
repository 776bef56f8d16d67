//! Why our numbers differ from the thesis's: one sentence per difference, written from the
//! runs and experiments so that every number in it is measured, never typed in.
//!
//! [`EXPLAINED`] lists the rows of Table 7-5 where we are more than one order of magnitude from
//! the thesis (or fail where it succeeds); the test `tests/report.rs` checks the claim behind
//! each [`Reason`] by experiment. [`notes`] adds a sentence for the remaining differences.

use formation_core::method::{MethodError, MethodKind};
use formation_core::sim::SimCause;

use super::cases::{CaseRun, CH7};
use super::compare::{order, Row};
use super::experiments::{Experiments, LOW_RCOND, NO_SIGMA, SEARCH_ANGLES, SEARCH_STEP, SLOW_RATE};
use super::markdown::sci;
use super::sweeps::{Param, Sweep};
use super::thesis::{CASE1_III_LEVEL, CASE1_II_MAX};

/// Why a row of Table 7-5 is more than one order from the thesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// Ours is at round-off for every σ; the thesis's σ-independent 10⁻⁹ is not a Baumgarte
    /// residue (case 1, Method III).
    RoundOff,
    /// We use analytic gradients where the thesis searched numerically (App. A.2); the search
    /// raises our error by orders but not to the thesis's level (case 2, Methods I and III).
    NumericGradient,
    /// The final level is the decay of the t = 4 s transient at Baumgarte gains the thesis does
    /// not print (case 3, Method I).
    BaumgarteGains,
    /// The case is singular by construction; the method stops with the loss of rank (case 4,
    /// Methods I and III).
    Singular,
}

/// The rows of Table 7-5 the report explains, keyed by (case, method).
pub const EXPLAINED: [(u8, MethodKind, Reason); 6] = [
    (1, MethodKind::Projection, Reason::RoundOff),
    (2, MethodKind::Lagrange, Reason::NumericGradient),
    (2, MethodKind::Projection, Reason::NumericGradient),
    (3, MethodKind::Lagrange, Reason::BaumgarteGains),
    (4, MethodKind::Lagrange, Reason::Singular),
    (4, MethodKind::Projection, Reason::Singular),
];

/// The reason given for a row, if the report explains it.
pub fn reason(case: u8, method: MethodKind) -> Option<Reason> {
    EXPLAINED.iter().find(|(c, m, _)| *c == case && *m == method).map(|e| e.2)
}

/// Everything the sentences are written from.
pub struct Evidence<'a> {
    /// The chapter 7 runs with the cases' parameters (recorded).
    pub runs: &'a [CaseRun],
    /// The sweeps of the chapter 7 cases.
    pub sweeps: &'a [Sweep],
    /// The experiments.
    pub exp: &'a Experiments,
}

impl Evidence<'_> {
    fn run(&self, case: u8, kind: MethodKind) -> Option<&CaseRun> {
        let name = CH7.get(usize::from(case).checked_sub(1)?)?;
        self.runs.iter().find(|r| r.name == *name && r.kind == kind)
    }

    fn sweep(&self, case: u8, param: Param) -> Option<&Sweep> {
        let name = CH7.get(usize::from(case).checked_sub(1)?)?;
        self.sweeps.iter().find(|s| s.case == *name && s.param == param)
    }
}

/// The largest formation error of a recorded run before time `t`.
pub fn max_before(run: &CaseRun, t: f64) -> f64 {
    let tr = &run.trajectory;
    tr.t.iter().zip(&tr.formation_error).filter(|(s, _)| **s < t).map(|(_, e)| *e).fold(0.0, f64::max)
}

/// The reciprocal condition number an ill-conditioning stop reports.
pub fn stop_rcond(run: &CaseRun) -> Option<(f64, &'static str)> {
    match &run.outcome.error.as_ref()?.cause {
        SimCause::Method(MethodError::IllConditioned { rcond, matrix, .. }) => Some((*rcond, matrix)),
        _ => None,
    }
}

/// The sentence explaining an out-of-tolerance row.
pub fn explain(reason: Reason, row: &Row, ev: &Evidence) -> String {
    let case = row.cell.case;
    match reason {
        Reason::RoundOff => {
            let worst = ev
                .sweep(case, Param::Sigma)
                .map(|s| s.points.iter().map(|p| p.metrics.formation_error_max).fold(0.0, f64::max))
                .unwrap_or(f64::NAN);
            format!(
                "We do better: ours is at round-off (max {:.2e}, and at most {worst:.2e} for every σ from 1 \
                 to 1000 in the sweep below), while the thesis's {CASE1_III_LEVEL:.3e} stays the same for \
                 every σ, so it is not a Baumgarte residue (which would scale as 1/σ); we compute γ \
                 exactly and start exactly on the manifold (THESIS_NOTES items 6 and 10), and the \
                 printed (6.45)–(6.50) and (7.8) carry several errata (item 6) that could leave such a floor.",
                row.max
            )
        }
        Reason::NumericGradient => {
            let kind = row.cell.method;
            let search = ev.exp.search_run(kind).map(|r| r.outcome.metrics.formation_error_max);
            let search = search.unwrap_or(f64::NAN);
            let up = search / row.max;
            let thesis = row.cell.order.unwrap_or(0);
            let mut s = format!(
                "We do better: we use the analytic gradient (unit descent direction) where the thesis \
                 searched numerically (App. A.2, THESIS_NOTES item 16); rerun with that search \
                 ({SEARCH_ANGLES} angles, step {SEARCH_STEP}) our max rises {up:.0}-fold to {search:.2e}, so \
                 the numeric gradient accounts for part of the gap but leaves ours {} orders below the \
                 thesis's 1e{thesis}",
                thesis - order(search)
            );
            if kind == MethodKind::Lagrange {
                let ns = ev.exp.search_no_sigma.outcome.metrics.formation_error_max;
                s.push_str(&format!(
                    "; dropping the σC term as (7.1) prints it (item 3; σ = {NO_SIGMA:e}) still gives only \
                     {ns:.2e}, and the rest we cannot attribute."
                ));
            } else {
                s.push_str("; the rest we cannot attribute (the printed (7.8) has the errata of item 6).");
            }
            s
        }
        Reason::BaumgarteGains => {
            let slow = ev.exp.slow_baumgarte.outcome.metrics.formation_error_final;
            let verdict = match row.cell.order {
                Some(t) if (order(slow) - t).abs() <= 1 => "the thesis's order".to_string(),
                Some(t) => format!("{} orders from the thesis's", order(slow) - t),
                None => String::new(),
            };
            format!(
                "The final level is what remains at t = 10 s of the transient at the kink t = 4 s, decaying \
                 at the Baumgarte rate, and the thesis does not print its gains: ours (β = 10, σ = 25, \
                 critically damped at 5/s) leave {:.2e}, and rerun critically damped at {SLOW_RATE}/s \
                 (β = {}, σ = {}) the final error is {slow:.2e}, {verdict} (the C_tt the thesis drops, item \
                 4, is zero after t = 4 s).",
                row.final_,
                2.0 * SLOW_RATE,
                SLOW_RATE * SLOW_RATE
            )
        }
        Reason::Singular => singular(row, ev),
    }
}

/// How a rerun through the singularity (rcond threshold [`LOW_RCOND`]) ended.
fn through(ev: &Evidence, kind: MethodKind) -> String {
    let Some(r) = ev.exp.through(kind) else { return String::new() };
    let m = &r.outcome.metrics;
    match &r.outcome.error {
        Some(e) => format!(
            "rerun with the threshold lowered to {LOW_RCOND:e} (MATLAB's inverse only warns) it goes on and \
             stops at t = {:.3} s: {}",
            e.t, e.cause
        ),
        None => format!(
            "rerun with the threshold lowered to {LOW_RCOND:e} (MATLAB's inverse only warns) it runs to t = \
             {:.0} s with final formation error {} (min rcond {}), but its centroid ends {:.1} m from the \
             target{}: through the singularity a small formation error says nothing about the motion",
            m.t_final,
            sci(m.formation_error_final),
            m.rcond_min.map_or("—".into(), sci),
            m.centroid_distance_final,
            if m.target_reached { "" } else { ", which it had reached before t = 4 s" }
        ),
    }
}

fn singular(row: &Row, ev: &Evidence) -> String {
    let Some(run) = ev.run(row.cell.case, row.cell.method) else { return String::new() };
    let Some(e) = &run.outcome.error else {
        return "Our run completed, against THESIS_NOTES item 12: investigate.".into();
    };
    let (t, centroid) = (e.t, run.outcome.metrics.centroid_distance_final);
    let (rc, matrix) = stop_rcond(run).unwrap_or((f64::NAN, "the matrix"));
    match row.cell.method {
        MethodKind::Lagrange => format!(
            "Both fail: at t = 4 s the robots must be collinear, the constraint Jacobian loses rank and \
             {matrix} becomes singular (THESIS_NOTES item 12); ours stops at t = {t:.3} s with reciprocal \
             condition number {rc:.1e} (below 1e-5) and says so, the group's centroid then {centroid:.3} m \
             from the target; {}.",
            through(ev, MethodKind::Lagrange)
        ),
        _ => {
            // Max of each recorded σ run over [0, 3.9 s) and over [3.9 s, 4 s).
            let window = |ts: &[f64], es: &[f64], lo: f64, hi: f64| {
                ts.iter().zip(es).filter(|(t, _)| **t >= lo && **t < hi).map(|(_, e)| *e).fold(0.0, f64::max)
            };
            let (early, late): (Vec<String>, Vec<String>) = ev
                .sweep(row.cell.case, Param::Sigma)
                .map(|s| {
                    s.points
                        .iter()
                        .filter_map(|p| {
                            let (ts, es) = p.series.as_ref()?;
                            let v = super::thesis::fmt_plain(p.value);
                            Some((
                                format!("{} at σ = {v}", sci(window(ts, es, 0.0, 3.9))),
                                format!("{} at σ = {v}", sci(window(ts, es, 3.9, 4.0))),
                            ))
                        })
                        .unzip()
                })
                .unwrap_or_default();
            let at4 = centroid_distance_at(run, 4.0);
            format!(
                "For t ≥ 4 s the robots must be collinear, and there {matrix} (det ∝ (y_A − y_B) × area of \
                 the triangle, item 13) is singular on the whole manifold (item 12). Up to t = 3.9 s ours \
                 holds the formation to {} (the thesis: 10⁻¹² for σ from 10 to 100, rising to 10⁻⁸ above), \
                 and in the last 0.1 s before the singularity to {}; it stops at t = {t:.3} s with \
                 reciprocal condition number {rc:.1e}, its centroid, {at4:.3} m from the target at t = 4 s, \
                 already {centroid:.2} m away; {}.",
                early.join(", "),
                late.join(", "),
                through(ev, MethodKind::Projection)
            )
        }
    }
}

/// The centroid's distance to the target at the first recorded sample at or after `t`.
pub fn centroid_distance_at(run: &CaseRun, t: f64) -> f64 {
    let tr = &run.trajectory;
    let Some(k) = tr.t.iter().position(|&s| s >= t) else { return f64::NAN };
    let n = tr.pos.len() as f64;
    let (x, y) = tr.pos.iter().fold((0.0, 0.0), |(x, y), p| (x + p[k][0] / n, y + p[k][1] / n));
    (x - run.target[0]).hypot(y - run.target[1])
}

/// Sentences for the rows within one order that still differ visibly, keyed like [`EXPLAINED`].
pub fn notes(rows: &[Row], ev: &Evidence) -> Vec<(u8, MethodKind, String)> {
    let mut out = Vec::new();
    for row in rows {
        let (case, kind) = (row.cell.case, row.cell.method);
        let text = match (case, kind) {
            (1, MethodKind::Penalty) => case1_penalty(ev),
            (3, MethodKind::Lagrange) => Some(format!(
                "Our maximum {:.2e} comes from two transients, at t ≈ 0.2 s and t ≈ 4.2 s, where ċ jumps (0 → \
                 0.5 m/s at the start with the robots at rest, THESIS_NOTES item 15; 0.5 → 0 at the kink, item \
                 14): Method I's second-order Baumgarte follows a jump of Ċ only over its decay time, whereas \
                 Method III puts C_t into q̇ directly (η) and stays at round-off.",
                row.max
            )),
            (_, MethodKind::Penalty) => penalty_best(row),
            _ => None,
        };
        if let Some(t) = text {
            out.push((case, kind, t));
        }
    }
    out
}

fn penalty_best(row: &Row) -> Option<String> {
    let (ks, v) = (row.best_ks?, row.value?);
    Some(format!(
        "At the case's K_s our max/final is {:.2e}/{:.2e}; the thesis's number is Method II at its best \
         stiffness, which for us is K_s = {} with {v:.2e}.",
        row.max,
        row.final_,
        super::thesis::fmt_plain(ks)
    ))
}

/// Case 1, Method II: the static balance law against the thesis's two maxima.
fn case1_penalty(ev: &Evidence) -> Option<String> {
    let sweep = ev.sweep(1, Param::Ks)?;
    let at = |ks: f64| sweep.points.iter().find(|p| p.value == ks).map(|p| &p.metrics);
    let (a, b) = (at(CASE1_II_MAX[0].0)?, at(CASE1_II_MAX[1].0)?);
    // Springs against the attraction's inward pull on an equilateral triangle of side c:
    // ε = k_f ξ / (12 c K_s) per side, error (7.4) = √3 ε.
    let law = |ks: f64| 3f64.sqrt() * 10.0 * 1.0 / (12.0 * 2.0 * ks);
    Some(format!(
        "Our error is the static balance of the springs against the attraction's inward pull, \
         √3 k_f ξ/(12 c K_s) = {:.3}/K_s with k_f = 10, ξ = 1, c = 2 m (final {:.3e} at K_s = 10, {:.3e} at 10⁴, against {:.3e} and {:.3e} \
         from the formula), with an overshoot to {:.2e} and {:.2e} at the start; the thesis's maxima are \
         {:.2}× and {:.2}× ours, the same 1/K_s law with an effectively stiffer spring, a factor its \
         printed equations and parameters do not pin down.",
        law(1.0),
        a.formation_error_final,
        b.formation_error_final,
        law(CASE1_II_MAX[0].0),
        law(CASE1_II_MAX[1].0),
        a.formation_error_max,
        b.formation_error_max,
        CASE1_II_MAX[0].1 / a.formation_error_max,
        CASE1_II_MAX[1].1 / b.formation_error_max,
    ))
}
