//! Figures of a scenario and its runs: the workspace drawn to scale with the potential's
//! contours and the robots' paths, and the formation error against time. Shared by
//! `formation plot` and the reproduction report.

use std::path::Path;

use anyhow::Result;
use formation_core::field::{Shape, Term};
use formation_core::{Instant, Vec2};

use formation_plot::{self as plot, robot_color, Obstacle, Series, WorkspacePlot};
use formation_runfiles::Trajectory;
use formation_scenario::Scenario;

fn shape(s: &Shape) -> Obstacle {
    match *s {
        Shape::Disc { center, radius } => Obstacle::Disc { center: [center.x, center.y], radius },
        Shape::Rect { center, half_extents } => Obstacle::Rect {
            center: [center.x, center.y],
            size: [2.0 * half_extents.x, 2.0 * half_extents.y],
        },
    }
}

/// The fixed obstacles of every term, and the navigation function's workspace disc.
pub fn obstacles(sc: &Scenario) -> (Vec<Obstacle>, Option<([f64; 2], f64)>) {
    let mut obs = Vec::new();
    let mut disc = None;
    for t in &sc.problem.field.terms {
        match t {
            Term::Firas(f) if f.motion().is_fixed() => obs.push(shape(f.shape())),
            Term::GeCui(g) if g.motion().is_fixed() => obs.push(shape(g.shape())),
            Term::Navigation(nf) => {
                for (&(c, r), m) in nf.obstacles().iter().zip(nf.obstacle_motions()) {
                    if m.is_fixed() {
                        obs.push(Obstacle::Disc { center: [c.x, c.y], radius: r });
                    }
                }
                let c = nf.workspace_center();
                disc = Some(([c.x, c.y], nf.workspace_radius()));
            }
            _ => {}
        }
    }
    (obs, disc)
}

/// The obstacles that move, where they are at `t`.
pub fn moving_obstacles(sc: &Scenario, t: f64) -> Vec<Obstacle> {
    let at = Instant::at(t);
    let mut obs = Vec::new();
    for term in &sc.problem.field.terms {
        match term {
            Term::Firas(f) if !f.motion().is_fixed() => obs.push(shape(&f.shape_at(at))),
            Term::GeCui(g) if !g.motion().is_fixed() => obs.push(shape(&g.shape_at(at))),
            Term::Navigation(nf) => {
                for ((c, r), m) in nf.obstacles_at(at).zip(nf.obstacle_motions()) {
                    if !m.is_fixed() {
                        obs.push(Obstacle::Disc { center: [c.x, c.y], radius: r });
                    }
                }
            }
            _ => {}
        }
    }
    obs
}

/// A moving target's path over the times of `tr` (every row's time, thinned to at most 2000
/// points); empty if the target is fixed.
pub fn target_path(sc: &Scenario, tr: &Trajectory) -> Vec<(f64, f64)> {
    if sc.problem.target.is_fixed() {
        return Vec::new();
    }
    let step = tr.t.len().div_ceil(2000).max(1);
    let mut times: Vec<f64> = tr.t.iter().step_by(step).copied().collect();
    if let Some(&last) = tr.t.last() {
        times.push(last);
    }
    times.iter().map(|&t| sc.problem.target.position(Instant::at(t))).map(|p| (p.x, p.y)).collect()
}

/// Plot bounds covering the workspace disc, the fixed obstacles and `moving` (the moving ones
/// where they are drawn), the target and every path, with a margin.
pub fn bounds(sc: &Scenario, trajectories: &[&Trajectory], moving: &[Obstacle]) -> ([f64; 2], [f64; 2]) {
    let (obs, disc) = obstacles(sc);
    if let Some((c, r)) = disc {
        let m = 0.05 * r;
        return ([c[0] - r - m, c[0] + r + m], [c[1] - r - m, c[1] + r + m]);
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut add = |p: [f64; 2], pad: f64| {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] - pad);
            hi[k] = hi[k].max(p[k] + pad);
        }
    };
    let t = sc.problem.target.start();
    add([t.x, t.y], 0.0);
    for tr in trajectories {
        for p in target_path(sc, tr) {
            add([p.0, p.1], 0.0);
        }
    }
    for o in obs.iter().chain(moving) {
        match *o {
            Obstacle::Disc { center, radius } => add(center, radius),
            Obstacle::Rect { center, size } => add(center, 0.5 * size[0].max(size[1])),
        }
    }
    for tr in trajectories {
        for path in &tr.pos {
            for p in path {
                if p[0].is_finite() && p[1].is_finite() {
                    add(*p, 0.0);
                }
            }
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let m = 0.08 * span;
    ([lo[0] - m, hi[0] + m], [lo[1] - m, hi[1] + m])
}

/// Whether a FIRAS or Ge–Cui term's obstacle moves.
fn local_obstacle_moves(t: &Term) -> bool {
    match t {
        Term::Firas(f) => !f.motion().is_fixed(),
        Term::GeCui(g) => !g.motion().is_fixed(),
        _ => false,
    }
}

/// The rows of the five snapshots of a trajectory of `rows` rows (none if empty).
fn snapshot_rows(rows: usize) -> Vec<usize> {
    if rows == 0 {
        return Vec::new();
    }
    (0..5).map(|s| s * (rows - 1) / 4).collect()
}

/// The workspace with contours of the potential and one run's paths (robots A green, B red,
/// C blue, as in the thesis) with a few formation snapshots: wheeled robots as triangles along
/// their headings, moving obstacles where they were at each snapshot, a moving target's path.
/// The contours are the field at the run's last instant (the target's last position) without
/// the moving FIRAS and Ge–Cui obstacles; the same field at any time when nothing moves.
pub fn workspace_figure(sc: &Scenario, tr: &Trajectory, title: &str, out_stem: &Path) -> Result<()> {
    workspace_figure_at(sc, tr, title, out_stem, None)
}

/// [`workspace_figure`] with the snapshots at the rows nearest `times` (default: five evenly
/// spaced rows, first and last included).
pub fn workspace_figure_at(
    sc: &Scenario,
    tr: &Trajectory,
    title: &str,
    out_stem: &Path,
    times: Option<&[f64]>,
) -> Result<()> {
    let (obs, disc) = obstacles(sc);
    // The field at the end without the terms of moving FIRAS and Ge–Cui obstacles (drawn where
    // they are at each snapshot instead): the same field as at t = 0 when nothing moves.
    let mut field = sc.problem.field.clone();
    field.terms.retain(|t| !local_obstacle_moves(t));
    let field = &field;
    let end = Instant::at(tr.t.last().copied().unwrap_or(0.0));
    let potential = |x: f64, y: f64| {
        let q = Vec2::new(x, y);
        let free = q.x.is_finite() && q.y.is_finite() && field.clearance_at(q, end).is_none_or(|c| c > 0.0);
        if free {
            field.value_at(q, Vec2::zeros(), end)
        } else {
            f64::NAN
        }
    };
    let paths: Vec<Series> = tr
        .names
        .iter()
        .enumerate()
        .map(|(k, n)| Series {
            label: format!("robot {n}"),
            color: robot_color(k),
            points: tr.pos[k].iter().map(|p| (p[0], p[1])).collect(),
        })
        .collect();
    let rows = match times {
        None => snapshot_rows(tr.t.len()),
        Some(times) => times
            .iter()
            .filter_map(|&t| {
                (0..tr.t.len()).min_by(|&a, &b| (tr.t[a] - t).abs().total_cmp(&(tr.t[b] - t).abs()))
            })
            .collect(),
    };
    let snapshots: Vec<Vec<[f64; 2]>> = if sc.problem.formation.is_empty() && tr.heading.is_empty() {
        Vec::new()
    } else {
        rows.iter().map(|&i| tr.pos.iter().map(|p| p[i]).collect()).collect()
    };
    let headings: Vec<Vec<Option<f64>>> = rows
        .iter()
        .map(|&i| tr.heading.iter().map(|h| h.get(i).copied().filter(|x| x.is_finite())).collect())
        .collect();
    let moving: Vec<Vec<Obstacle>> = rows.iter().map(|&i| moving_obstacles(sc, tr.t[i])).collect();
    let moves = moving.iter().any(|m| !m.is_empty());
    let times: Vec<f64> = rows.iter().map(|&i| tr.t[i]).collect();
    let edges: Vec<(usize, usize)> = sc.problem.formation.edges().iter().map(|e| (e.i, e.j)).collect();
    let track = target_path(sc, tr);
    let t = sc.problem.target.position(end);
    plot::workspace(
        &WorkspacePlot {
            title,
            bounds: bounds(sc, &[tr], &moving.concat()),
            obstacles: &obs,
            workspace_disc: disc,
            target: Some([t.x, t.y]),
            contours: Some(&potential),
            paths: &paths,
            formation_snapshots: &snapshots,
            snapshot_edges: &edges,
            x_label: "x [m]",
            y_label: "y [m]",
            snapshot_headings: if tr.heading.is_empty() { &[] } else { &headings },
            moving_obstacles: if moves { &moving } else { &[] },
            snapshot_times: &times,
            target_path: &track,
        },
        out_stem,
    )
}

/// Formation error (7.4) against time on a log axis, one series per labelled run.
pub fn error_figure(runs: &[(&str, &Trajectory)], title: &str, out_stem: &Path) -> Result<()> {
    let palette = [robot_color(0), robot_color(1), robot_color(2), robot_color(3), robot_color(4)];
    let series: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(k, (label, tr))| Series {
            label: label.to_string(),
            color: palette[k % palette.len()],
            points: tr.t.iter().zip(&tr.formation_error).map(|(&t, &e)| (t, e)).collect(),
        })
        .collect();
    plot::lines(
        &plot::LinePlot {
            title,
            x_label: "t [s]",
            y_label: "formation error (7.4) [m]",
            series: &series,
            log_x: false,
            log_y: true,
        },
        out_stem,
    )
}

/// `formation plot <run dir>`: the run's workspace and formation-error figures, next to its
/// outputs. The scenario is the one named in the run's summary unless given.
pub fn plot_run(dir: &Path, scenario: Option<&Path>) -> Result<Vec<std::path::PathBuf>> {
    let summary = formation_runfiles::Summary::read(dir)?;
    let file = match scenario {
        Some(p) => p.to_path_buf(),
        None => std::path::PathBuf::from(&summary.file),
    };
    let sc = Scenario::load(&file)?;
    let tr = formation_runfiles::read_trajectory(&dir.join("trajectory.csv"))?;
    if sc.name() != summary.scenario || sc.names != tr.names {
        anyhow::bail!(
            "{} is not the scenario of the run in {} (that run is of scenario {:?} with robots {:?}; this file \
             describes {:?} with robots {:?}): omit --scenario to use the run's own file, or give the file it ran",
            file.display(),
            dir.display(),
            summary.scenario,
            tr.names,
            sc.name(),
            sc.names
        );
    }
    let method = summary.method.name();
    let name = sc.name().to_string();
    let title = format!("{name}: {method}");
    workspace_figure(&sc, &tr, &title, &dir.join("workspace"))?;
    error_figure(
        &[(method, &tr)],
        &format!("{name}: formation error, {method}"),
        &dir.join("formation_error"),
    )?;
    Ok(["workspace.svg", "workspace.png", "formation_error.svg", "formation_error.png"]
        .iter()
        .map(|f| dir.join(f))
        .collect())
}
