//! Our formation-error orders beside the thesis's Table 7-5, each on the basis the thesis's
//! number stands for.

use formation_core::metrics::Metrics;

use super::cases::{CaseRun, CH7};
use super::sweeps::{Param, Sweep};
use super::thesis::{Basis, Cell, Stat, TABLE_7_5};

/// Values below this are round-off: their order is taken as −16.
pub const ROUND_OFF: f64 = 1e-16;

/// The order of magnitude of a formation error: ⌊log10 x⌋, with round-off (and exact zeros)
/// counted as 10⁻¹⁶.
pub fn order(x: f64) -> i32 {
    x.max(ROUND_OFF).log10().floor() as i32
}

/// One statistic of a run.
pub fn stat(m: &Metrics, s: Stat) -> f64 {
    match s {
        Stat::Max => m.formation_error_max,
        Stat::Mean => m.formation_error_mean,
        Stat::Final => m.formation_error_final,
    }
}

/// One row of the comparison with Table 7-5.
#[derive(Debug, Clone)]
pub struct Row {
    /// The thesis's entry.
    pub cell: Cell,
    /// Our run with the case's parameters: max, mean and final formation error.
    pub max: f64,
    /// … the mean …
    pub mean: f64,
    /// … and the final formation error.
    pub final_: f64,
    /// Where and why our run stopped, if it did: (t, cause).
    pub stopped: Option<(f64, String)>,
    /// Our value on the thesis's basis (`None` when our run stopped and the basis needs a whole
    /// run, or the basis is "fails").
    pub value: Option<f64>,
    /// The K_s of `value`, for a best-of-sweep basis.
    pub best_ks: Option<f64>,
    /// Our order on the basis.
    pub ours: Option<i32>,
    /// Orders between ours and the thesis's (ours − thesis; negative: ours is smaller).
    pub delta: Option<i32>,
    /// Within one order of magnitude, or both failed.
    pub within: bool,
}

/// The run of chapter 7 case `case` under `cell.method`.
fn find<'a>(runs: &'a [CaseRun], cell: &Cell) -> Option<&'a CaseRun> {
    let name = CH7.get(usize::from(cell.case).checked_sub(1)?)?;
    runs.iter().find(|r| r.name == *name && r.kind == cell.method)
}

/// Every row of Table 7-5 for which a run is given, in the table's order. `ks_sweeps` are the
/// K_s sweeps of the chapter 7 cases (for the best-of-sweep entries).
pub fn rows(runs: &[CaseRun], ks_sweeps: &[Sweep]) -> Vec<Row> {
    TABLE_7_5.iter().filter_map(|cell| row(cell, find(runs, cell)?, ks_sweeps)).collect()
}

fn row(cell: &Cell, run: &CaseRun, ks_sweeps: &[Sweep]) -> Option<Row> {
    let m = &run.outcome.metrics;
    let stopped = run.outcome.error.as_ref().map(|e| (e.t, e.cause.to_string()));
    let (value, best_ks) = match cell.basis {
        Basis::Run(s) if stopped.is_none() => (Some(stat(m, s)), None),
        Basis::Run(_) | Basis::Fails => (None, None),
        Basis::BestKs { stat: s, ks_max } => {
            let sweep = ks_sweeps.iter().find(|w| w.case == run.name && w.param == Param::Ks)?;
            match sweep.best(ks_max, |m| stat(m, s)) {
                Some(p) => (Some(stat(&p.metrics, s)), Some(p.value)),
                None => (None, None),
            }
        }
    };
    let ours = value.map(order);
    let delta = match (ours, cell.order) {
        (Some(o), Some(t)) => Some(o - t),
        _ => None,
    };
    let within = match (cell.order, delta) {
        (None, _) => stopped.is_some(),
        (Some(_), Some(d)) => d.abs() <= 1,
        (Some(_), None) => false,
    };
    Some(Row {
        cell: *cell,
        max: m.formation_error_max,
        mean: m.formation_error_mean,
        final_: m.formation_error_final,
        stopped,
        value,
        best_ks,
        ours,
        delta,
        within,
    })
}
