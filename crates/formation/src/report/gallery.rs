//! Draws every figure of the report into `figures/` and lists them, with captions, for
//! report.md.

use std::path::Path;

use anyhow::{Context, Result};

use super::cases::{label, numeral, CaseRun, CH7};
use super::plots;
use super::sweeps::Param;
use super::thesis::{CASE1_III_LEVEL, CASE1_II_MAX, CH7_FIGURES, CHAPTER5, SWEEP_FIGURES};
use super::Results;
use formation_scenario::Scenario;

/// Where a figure goes in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// Chapter 7 case k: its trajectories and error.
    Case(u8),
    /// Chapter 7 case k: its sweeps.
    Sweep(u8),
    /// A chapter 5 case (index into CH5).
    Ch5(usize),
    /// Beyond the thesis: moving targets and obstacles, wheeled robots.
    Moving,
}

/// One figure: `figures/<stem>.svg` and `.png`.
#[derive(Debug, Clone)]
pub struct Fig {
    /// Where in the report it goes.
    pub place: Place,
    /// File name without extension.
    pub stem: String,
    /// The caption under it.
    pub caption: String,
}

/// The stem of the trajectory figure of a run.
pub fn workspace_stem(run: &CaseRun) -> String {
    match run.kind {
        formation_core::method::MethodKind::Free => run.name.clone(),
        k => format!("{}-{}", run.name, k.name()),
    }
}

/// Draws every figure; returns them in report order.
pub fn draw(
    res: &Results,
    ch7: &[Scenario],
    ch5: &[Scenario],
    moving: &[Scenario],
    dir: &Path,
) -> Result<Vec<Fig>> {
    let mut figs = Vec::new();
    let stem = |s: &str| dir.join(s);
    for (k, sc) in ch7.iter().enumerate() {
        let case = k as u8 + 1;
        let (ws_fig, panels, err_fig) = CH7_FIGURES[k];
        let runs: Vec<&CaseRun> = res.runs.iter().filter(|r| r.name == CH7[k]).collect();
        for (run, panel) in runs.iter().zip(panels) {
            let s = workspace_stem(run);
            let cf = panel.map_or(format!("{ws_fig}: no panel"), |p| format!("{ws_fig}{p}"));
            plots::workspace(sc, run, &cf, &stem(&s)).with_context(|| format!("figure {s}"))?;
            let caption = format!(
                "{}, {}: paths of robots A (green), B (red), C (blue) over the potential's contours, \
                 formation at five instants (thesis {cf}){}.",
                sc.name(),
                label(run.kind),
                run.outcome
                    .error
                    .as_ref()
                    .map(|e| format!("; the run stops at t = {:.3} s", e.t))
                    .unwrap_or_default()
            );
            figs.push(Fig { place: Place::Case(case), stem: s, caption });
        }
        let s = format!("{}-error", sc.name());
        plots::errors(sc.name(), &runs, err_fig, &stem(&s))?;
        figs.push(Fig {
            place: Place::Case(case),
            stem: s,
            caption: format!(
                "{}: formation error (7.4) against time, log axis (thesis {err_fig}; exact zeros drawn at {:.0e}).",
                sc.name(),
                plots::ZERO_FLOOR
            ),
        });
        let (ks_fig, sigma_fig) = (SWEEP_FIGURES[k].ks_fig, SWEEP_FIGURES[k].sigma_fig);
        for param in [Param::Ks, Param::Sigma] {
            let Some(sw) = res.sweeps.iter().find(|w| w.case == sc.name() && w.param == param) else {
                continue;
            };
            let fig = if param == Param::Ks { ks_fig } else { sigma_fig };
            let thesis: Vec<(f64, f64)> = match (case, param) {
                (1, Param::Ks) => CASE1_II_MAX.to_vec(),
                (1, Param::Sigma) => vec![(10.0, CASE1_III_LEVEL), (1000.0, CASE1_III_LEVEL)],
                _ => vec![],
            };
            let s = format!("{}-{}", sc.name(), param.tag());
            plots::sweep(sw, fig, &thesis, &stem(&s))?;
            figs.push(Fig {
                place: Place::Sweep(case),
                stem: s,
                caption: format!(
                    "{}: Method {}'s max, mean and final formation error against {}, log-log (thesis {fig}){}{}.",
                    sc.name(),
                    numeral(param.method()),
                    param.symbol(),
                    if thesis.is_empty() { "" } else { "; black: the values §7.1 prints" },
                    if sw.points.iter().any(|p| p.error.is_some()) {
                        "; a run that stops early (see the table) counts up to its stop"
                    } else {
                        ""
                    }
                ),
            });
            let s = format!("{}-{}-time", sc.name(), param.tag());
            plots::sweep_series(sw, fig, &stem(&s))?;
            figs.push(Fig {
                place: Place::Sweep(case),
                stem: s,
                caption: format!(
                    "{}: Method {}'s formation error against time for several {} (thesis {fig}).",
                    sc.name(),
                    numeral(param.method()),
                    param.symbol()
                ),
            });
        }
    }
    for (k, (sc, run)) in ch5.iter().zip(&res.ch5).enumerate() {
        let (_, figures, _) = CHAPTER5[k];
        let s = workspace_stem(run);
        plots::workspace(sc, run, figures, &stem(&s))?;
        figs.push(Fig {
            place: Place::Ch5(k),
            stem: s,
            caption: format!(
                "{}: {} (thesis {figures}).",
                sc.name(),
                sc.file.as_ref().map_or("", |f| f.scenario.title.as_str())
            ),
        });
    }
    if let Some(points) = &res.ch5_case6_error {
        if let Some(k) = res.ch5.iter().position(|r| r.name == "ch5-case6") {
            let s = "ch5-case6-error".to_string();
            plots::free_group_error("ch5-case6", points, 3f64.sqrt(), &stem(&s))?;
            figs.push(Fig {
                place: Place::Ch5(k),
                stem: s,
                caption:
                    "ch5-case6: formation error (5.17) of the free group against side 1 (thesis Fig. 5-15)."
                        .into(),
            });
        }
    }
    figs.extend(draw_moving(res, moving, dir)?);
    Ok(figs)
}

/// The figures of the section beyond the thesis (Method I's runs, the tracking errors).
fn draw_moving(res: &Results, scs: &[Scenario], dir: &Path) -> Result<Vec<Fig>> {
    use super::moving::{CROSSING, CROSSING_SNAPSHOTS, WHEELED};
    use formation_core::method::MethodKind;
    let s = &res.moving;
    let mut figs = Vec::new();
    let sc_of = |name: &str| scs.iter().find(|sc| sc.name() == name);
    let lagrange = |runs: &[CaseRun], name: &str| -> Option<CaseRun> {
        runs.iter().find(|r| r.name == name && r.kind == MethodKind::Lagrange).cloned()
    };
    plots::tracking(&s.follow, &dir.join("follow-tracking"))?;
    figs.push(Fig {
        place: Place::Moving,
        stem: "follow-tracking".into(),
        caption: "follow-polyline (3.2) and follow-polyline-v (3.5), Method I: the centroid's distance to the \
                  target against time, and the centroid's equation's, drawn over the run's and hiding it (see the \
                  text for how close); the corner at 20 s, the stop at 30 s."
            .into(),
    });
    for c in &s.follow {
        let (Some(sc), Some((run, _))) = (sc_of(&c.name), c.runs.first()) else { continue };
        let stem = workspace_stem(run);
        plots::workspace(sc, run, "no thesis figure", &dir.join(&stem))?;
        figs.push(Fig {
            place: Place::Moving,
            stem,
            caption: format!(
                "{}, {}: paths over the potential at the end, the target's path (grey), the triangle at five instants.",
                c.name,
                label(run.kind)
            ),
        });
    }
    if let (Some(sc), Some(run)) = (sc_of(CROSSING), lagrange(&s.crossing, CROSSING)) {
        let stem = workspace_stem(&run);
        plots::workspace_at(sc, &run, &dir.join(&stem), &CROSSING_SNAPSHOTS)?;
        figs.push(Fig {
            place: Place::Moving,
            stem,
            caption: format!(
                "{CROSSING}, {}: the disc where it is at each snapshot (labelled with the time, the later the \
                 darker), the triangle at the same instants.",
                label(run.kind)
            ),
        });
    }
    for name in &WHEELED[..2] {
        if let (Some(sc), Some(run)) = (sc_of(name), lagrange(&s.wheeled, name)) {
            let stem = workspace_stem(&run);
            plots::workspace(sc, &run, "no thesis figure", &dir.join(&stem))?;
            figs.push(Fig {
                place: Place::Moving,
                stem,
                caption: format!(
                    "{name}, {}: each unicycle as a triangle along its heading at five instants (positions are \
                     the offset points).",
                    label(run.kind)
                ),
            });
        }
    }
    let limited: Vec<&CaseRun> = s.wheeled.iter().filter(|r| r.name == WHEELED[1]).collect();
    if !limited.is_empty() {
        let stem = format!("{}-error", WHEELED[1]);
        plots::errors(WHEELED[1], &limited, "no thesis figure", &dir.join(&stem))?;
        figs.push(Fig {
            place: Place::Moving,
            stem,
            caption: format!(
                "{}: formation error (7.4) against time per method, log axis: from round-off (I, III) or the \
                 springs' balance (II) up while the wheels clip.",
                WHEELED[1]
            ),
        });
    }
    Ok(figs)
}
