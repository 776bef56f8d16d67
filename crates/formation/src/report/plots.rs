//! The report's figures, drawn with [`crate::figures`] and [`formation_plot`]: workspaces with
//! paths, formation error against time, and the sweeps.

use std::path::Path;

use anyhow::Result;

use super::cases::{label, numeral, CaseRun};
use super::compare::ROUND_OFF;
use super::sweeps::Sweep;
use crate::figures::{error_figure, workspace_figure, workspace_figure_at};
use formation_plot::{self as plot, LinePlot, Rgb, Series};
use formation_runfiles::Trajectory;
use formation_scenario::Scenario;

/// Exact zeros of the formation error are drawn here on log axes (they would vanish).
pub const ZERO_FLOOR: f64 = ROUND_OFF / 10.0;

/// Colours of the statistics in a sweep figure, and of the thesis's points.
const MAX: Rgb = Rgb(31, 119, 180);
const MEAN: Rgb = Rgb(255, 127, 14);
const FINAL: Rgb = Rgb(44, 160, 44);
const THESIS: Rgb = Rgb(0, 0, 0);
/// Colours of the parameter values in an error-against-time figure, low to high.
const VALUES: [Rgb; 4] = [Rgb(118, 42, 131), Rgb(33, 102, 172), Rgb(27, 158, 119), Rgb(217, 95, 2)];

/// The workspace with a run's paths: `<stem>.svg|png`.
pub fn workspace(sc: &Scenario, run: &CaseRun, figure: &str, stem: &Path) -> Result<()> {
    let what = match run.kind {
        formation_core::method::MethodKind::Free if run.trajectory.pos.len() == 1 => "one robot".to_string(),
        formation_core::method::MethodKind::Free => "free group".to_string(),
        k => format!("Method {}", numeral(k)),
    };
    let mut title = format!("{} · {what} (cf. {figure})", sc.name());
    if let Some(e) = &run.outcome.error {
        title.push_str(&format!(" · stopped at t = {:.2} s", e.t));
    }
    workspace_figure(sc, &run.trajectory, &title, stem)
}

/// [`workspace`] with the snapshots at `times` (a scenario beyond the thesis).
pub fn workspace_at(sc: &Scenario, run: &CaseRun, stem: &Path, times: &[f64]) -> Result<()> {
    let title = format!("{} · Method {}", sc.name(), numeral(run.kind));
    workspace_figure_at(sc, &run.trajectory, &title, stem, Some(times))
}

/// The tracking error against time of the following cases' Method I runs and their
/// predictions: `<stem>.svg|png`.
pub fn tracking(cases: &[super::moving::FollowCase], stem: &Path) -> Result<()> {
    let mut series = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let Some((run, _)) = c.runs.first() else { continue };
        let measured: Vec<(f64, f64)> = super::moving::centroid(run)
            .iter()
            .zip(run.trajectory.tracking_error.iter())
            .map(|((t, _), e)| (*t, *e))
            .collect();
        series.push(Series {
            label: format!("{}, Method {}", c.name, numeral(run.kind)),
            color: VALUES[2 * k % VALUES.len()],
            points: measured,
        });
        let predicted: Vec<(f64, f64)> = c
            .predicted_path
            .iter()
            .zip(&run.trajectory.target)
            .map(|((t, p), q)| (*t, (p - formation_core::Vec2::new(q[0], q[1])).norm()))
            .collect();
        series.push(Series {
            label: format!("{}, centroid's equation", c.name),
            color: VALUES[(2 * k + 1) % VALUES.len()],
            points: predicted,
        });
    }
    plot::lines(
        &LinePlot {
            title: "Following a target on a polyline: tracking error",
            x_label: "t [s]",
            y_label: "centroid to target [m]",
            series: &series,
            log_x: false,
            log_y: false,
        },
        stem,
    )
}

/// A copy of a trajectory whose exact-zero formation errors sit at [`ZERO_FLOOR`].
fn floored(tr: &Trajectory) -> Trajectory {
    let mut t = tr.clone();
    for e in &mut t.formation_error {
        if *e == 0.0 {
            *e = ZERO_FLOOR;
        }
    }
    t
}

/// Formation error (7.4) against time, one line per method: `<stem>.svg|png`.
pub fn errors(case: &str, runs: &[&CaseRun], figure: &str, stem: &Path) -> Result<()> {
    let trs: Vec<(String, Trajectory)> = runs
        .iter()
        .map(|r| {
            let mut l = label(r.kind);
            if let Some(e) = &r.outcome.error {
                l.push_str(&format!(", stops at {:.2} s", e.t));
            }
            (l, floored(&r.trajectory))
        })
        .collect();
    let refs: Vec<(&str, &Trajectory)> = trs.iter().map(|(l, t)| (l.as_str(), t)).collect();
    error_figure(&refs, &format!("{case}: formation error (7.4) per method (cf. {figure})"), stem)
}

/// Max, mean and final formation error against the swept parameter, log-log, with the thesis's
/// printed points if any: `<stem>.svg|png`.
pub fn sweep(sw: &Sweep, figure: &str, thesis: &[(f64, f64)], stem: &Path) -> Result<()> {
    let pick = |f: fn(&Sweep, usize) -> f64| -> Vec<(f64, f64)> {
        (0..sw.points.len()).map(|i| (sw.points[i].value, f(sw, i).max(ZERO_FLOOR))).collect()
    };
    let mut series = vec![
        Series {
            label: "max".into(),
            color: MAX,
            points: pick(|s, i| s.points[i].metrics.formation_error_max),
        },
        Series {
            label: "mean".into(),
            color: MEAN,
            points: pick(|s, i| s.points[i].metrics.formation_error_mean),
        },
        Series {
            label: "final".into(),
            color: FINAL,
            points: pick(|s, i| s.points[i].metrics.formation_error_final),
        },
    ];
    if !thesis.is_empty() {
        series.push(Series { label: "thesis (max)".into(), color: THESIS, points: thesis.to_vec() });
    }
    let method = numeral(sw.param.method());
    plot::lines(
        &LinePlot {
            title: &format!(
                "{}: Method {method}, formation error against {} (cf. {figure})",
                sw.case,
                sw.param.symbol()
            ),
            x_label: sw.param.axis_label(),
            y_label: "formation error (7.4) [m]",
            series: &series,
            log_x: true,
            log_y: true,
        },
        stem,
    )
}

/// Formation error against time for the values of [`Param::shown`]: `<stem>.svg|png`.
pub fn sweep_series(sw: &Sweep, figure: &str, stem: &Path) -> Result<()> {
    let series: Vec<Series> = sw
        .points
        .iter()
        .filter_map(|p| p.series.as_ref().map(|s| (p, s)))
        .enumerate()
        .map(|(k, (p, (t, e)))| Series {
            label: format!(
                "{} = {}{}",
                sw.param.symbol(),
                super::thesis::fmt_plain(p.value),
                p.error.as_ref().map(|e| format!(", stops at {:.2} s", e.t)).unwrap_or_default()
            ),
            color: VALUES[k % VALUES.len()],
            points: t.iter().zip(e).map(|(&t, &e)| (t, if e == 0.0 { ZERO_FLOOR } else { e })).collect(),
        })
        .collect();
    let method = numeral(sw.param.method());
    plot::lines(
        &LinePlot {
            title: &format!(
                "{}: Method {method}, formation error for several {} (cf. {figure})",
                sw.case,
                sw.param.symbol()
            ),
            x_label: "t [s]",
            y_label: "formation error (7.4) [m]",
            series: &series,
            log_x: false,
            log_y: true,
        },
        stem,
    )
}

/// The formation error (5.17) of a group against one common side length: every pair of robots
/// counts, as in §5.4.6.
pub fn pair_error(tr: &Trajectory, side: f64) -> Vec<(f64, f64)> {
    let n = tr.pos.len();
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect();
    (0..tr.t.len())
        .map(|k| {
            let sq: f64 = pairs
                .iter()
                .map(|&(i, j)| {
                    let (a, b) = (tr.pos[i][k], tr.pos[j][k]);
                    ((a[0] - b[0]).hypot(a[1] - b[1]) - side).powi(2)
                })
                .sum();
            (tr.t[k], sq.sqrt())
        })
        .collect()
}

/// The free group's formation error (5.17) on a linear axis with its limit `limit` (all robots
/// on the target): `<stem>.svg|png` (Fig. 5-15).
pub fn free_group_error(name: &str, points: &[(f64, f64)], limit: f64, stem: &Path) -> Result<()> {
    let t_end = points.last().map_or(1.0, |p| p.0);
    let series = [
        Series { label: "formation error (5.17), side 1 m".into(), color: MAX, points: points.to_vec() },
        Series {
            label: format!("limit √3 = {limit:.3} m (all robots on the target)"),
            color: THESIS,
            points: vec![(0.0, limit), (t_end, limit)],
        },
    ];
    plot::lines(
        &LinePlot {
            title: &format!("{name}: formation error of the free group (cf. Fig. 5-15)"),
            x_label: "t [s]",
            y_label: "formation error (5.17) [m]",
            series: &series,
            log_x: false,
            log_y: false,
        },
        stem,
    )
}
