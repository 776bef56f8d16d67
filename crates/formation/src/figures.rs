//! Figures of a scenario and its runs: the workspace drawn to scale with the potential's
//! contours and the robots' paths, and the formation error against time. Shared by
//! `formation plot` and the reproduction report.

use std::path::Path;

use anyhow::Result;
use formation_core::field::{Potential, Shape, Term};
use formation_core::Vec2;

use formation_plot::{self as plot, robot_color, Obstacle, Series, WorkspacePlot};
use formation_runtime::output::Trajectory;
use formation_scenario::Scenario;

/// Obstacles of every term, and the navigation function's workspace disc.
pub fn obstacles(sc: &Scenario) -> (Vec<Obstacle>, Option<([f64; 2], f64)>) {
    let mut obs = Vec::new();
    let mut disc = None;
    let shape = |s: &Shape| match *s {
        Shape::Disc { center, radius } => Obstacle::Disc { center: [center.x, center.y], radius },
        Shape::Rect { center, half_extents } => Obstacle::Rect {
            center: [center.x, center.y],
            size: [2.0 * half_extents.x, 2.0 * half_extents.y],
        },
    };
    for t in &sc.problem.field.terms {
        match t {
            Term::Firas(f) => obs.push(shape(f.shape())),
            Term::GeCui(g) => obs.push(shape(g.shape())),
            Term::Navigation(nf) => {
                for &(c, r) in nf.obstacles() {
                    obs.push(Obstacle::Disc { center: [c.x, c.y], radius: r });
                }
                let c = nf.workspace_center();
                disc = Some(([c.x, c.y], nf.workspace_radius()));
            }
            Term::Attraction(_) | Term::Composite(_) | Term::Velocity(_) => {}
        }
    }
    (obs, disc)
}

/// Plot bounds covering the workspace disc, obstacles, target and every path, with a margin.
pub fn bounds(sc: &Scenario, trajectories: &[&Trajectory]) -> ([f64; 2], [f64; 2]) {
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
    for o in &obs {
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

/// The workspace with contours of the potential and one run's paths (robots A green, B red,
/// C blue, as in the thesis) with a few formation snapshots.
pub fn workspace_figure(sc: &Scenario, tr: &Trajectory, title: &str, out_stem: &Path) -> Result<()> {
    let (obs, disc) = obstacles(sc);
    let field = &sc.problem.field;
    let potential = |x: f64, y: f64| {
        let q = Vec2::new(x, y);
        if field.is_free(q) {
            field.value(q)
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
    let rows = tr.t.len();
    let snapshots: Vec<Vec<[f64; 2]>> = if sc.problem.formation.is_empty() || rows == 0 {
        Vec::new()
    } else {
        (0..5).map(|s| s * (rows - 1) / 4).map(|i| tr.pos.iter().map(|p| p[i]).collect()).collect()
    };
    let edges: Vec<(usize, usize)> = sc.problem.formation.edges().iter().map(|e| (e.i, e.j)).collect();
    let t = sc.problem.target.start();
    plot::workspace(
        &WorkspacePlot {
            title,
            bounds: bounds(sc, &[tr]),
            obstacles: &obs,
            workspace_disc: disc,
            target: Some([t.x, t.y]),
            contours: Some(&potential),
            paths: &paths,
            formation_snapshots: &snapshots,
            snapshot_edges: &edges,
            x_label: "x [m]",
            y_label: "y [m]",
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
    let summary = formation_runtime::output::Summary::read(dir)?;
    let file = match scenario {
        Some(p) => p.to_path_buf(),
        None => std::path::PathBuf::from(&summary.file),
    };
    let sc = Scenario::load(&file)?;
    let tr = formation_runtime::output::read_trajectory(&dir.join("trajectory.csv"))?;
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
