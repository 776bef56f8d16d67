//! `[formation]`: the edges (given, or chosen from a shape), their schedules, the start against
//! them, and the rigidity of the edge list.

use formation_core::formation::rigidity::RigidityReport;
use formation_core::formation::{Edge, Schedule};
use formation_core::method::RobotInit;
use formation_core::{Instant, Vec2};

use super::{v, Check};
use crate::rigidity as rigid;
use crate::schema::*;
use crate::Issue;

/// What `[formation]` gives.
pub(super) struct Edges {
    pub edges: Vec<Edge>,
    pub warnings: Vec<Issue>,
    pub rigidity: Option<RigidityReport>,
    pub from_shape: bool,
}

/// `[formation]` over the robots named `names` starting at `init`.
pub(super) fn formation(c: &mut Check, file: &ScenarioFile, names: &[String], init: &[RobotInit]) -> Edges {
    let n = file.robots.len();
    let mut edges = Vec::new();
    let mut warnings = Vec::new();
    let mut shape_points = None;
    if let Some(fm) = &file.formation {
        c.non_negative("formation.initial_tolerance", fm.initial_tolerance);
        match (&fm.shape, fm.edges.is_empty()) {
            (Some(_), false) => c.add(
                "formation.shape",
                "is given together with formation.edges",
                "give one of them: shape (the program chooses the edges) or edges (your own list)",
            ),
            (None, true) => c.add(
                "formation.edges",
                "is empty",
                "list at least one edge, give formation.shape = \"initial\" to have them chosen, or remove [formation]",
            ),
            (Some(shape), true) => {
                if let Some(ch) = rigid::choose(&mut c.issues, &mut warnings, shape, file, names) {
                    edges.extend(ch.edges.iter().map(|&(i, j, l)| Edge { i, j, length: Schedule::Constant(l) }));
                    shape_points = Some(ch.points);
                }
            }
            (None, false) => {}
        }
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        let (index, _) = crate::names::NameIndex::new(names);
        for (k, e) in fm.edges.iter().enumerate() {
            let f = format!("formation.edges[{k}]");
            let idx: Vec<Option<usize>> = e.between.iter().map(|nm| index.position(nm)).collect();
            for (s, i) in e.between.iter().zip(&idx) {
                if i.is_none() {
                    c.add(
                        format!("{f}.between"),
                        format!("names robot \"{s}\", which does not exist"),
                        format!("use one of {names:?}"),
                    );
                }
            }
            let sched = schedule(c, &f, e);
            let (Some(i), Some(j)) = (idx[0], idx[1]) else { continue };
            if i == j {
                c.add(
                    format!("{f}.between"),
                    format!("joins robot \"{}\" to itself", e.between[0]),
                    "name two different robots",
                );
                continue;
            }
            let key = (i.min(j), i.max(j));
            if let Some(first) = pairs.iter().position(|p| *p == key) {
                c.add(
                    format!("{f}.between"),
                    format!("duplicates formation.edges[{first}] ({} – {})", e.between[0], e.between[1]),
                    "remove one of the two edges",
                );
                continue;
            }
            pairs.push(key);
            let Some(sched) = sched else { continue };
            if !fm.inconsistent_start {
                let c0 = sched.eval(Instant::at(0.0)).c;
                let d0 = (v(file.robots[i].position) - v(file.robots[j].position)).norm();
                if (d0 - c0).abs() > fm.initial_tolerance {
                    c.add(
                        f.to_string(),
                        format!(
                            "robots {} and {} start {d0:.12} apart but the constraint wants {c0} (off by {:.3e}, tolerance {:.1e})",
                            e.between[0], e.between[1], (d0 - c0).abs(), fm.initial_tolerance
                        ),
                        "correct the initial positions or the length, raise formation.initial_tolerance, or declare formation.inconsistent_start = true",
                    );
                }
            }
            edges.push(Edge { i, j, length: sched });
        }
    }
    let m = edges.len();
    // Rigidity of the edge list: at the shape, or at the start positions (only when every given
    // edge was valid, so that indices are the file's).
    let from_shape = shape_points.is_some();
    let given = file.formation.as_ref().map_or(0, |f| f.edges.len());
    let start: Vec<Vec2> = init.iter().map(|r| r.position).collect();
    let rigidity = (m > 0 && (from_shape || m == given) && start.len() == n)
        .then(|| {
            let pairs: Vec<(usize, usize)> = edges.iter().map(|e| (e.i, e.j)).collect();
            rigid::report(n, &pairs, shape_points.as_deref().unwrap_or(&start))
        })
        .flatten();
    if let Some(r) = &rigidity {
        rigid::warnings(&mut warnings, r, names, &start, from_shape);
    }
    Edges { edges, warnings, rigidity, from_shape }
}

fn schedule(c: &mut Check, f: &str, e: &EdgeCfg) -> Option<Schedule> {
    let s = match (&e.length, &e.ramp, &e.knots) {
        (Some(l), None, None) => Schedule::Constant(*l),
        (None, Some(r), None) => {
            if !(r.t_end.is_finite() && r.t_start.is_finite() && r.t_end > r.t_start) {
                c.add(
                    format!("{f}.ramp"),
                    format!("t_end = {} is not after t_start = {}", r.t_end, r.t_start),
                    "give t_end > t_start",
                );
                return None;
            }
            Schedule::ramp(r.from, r.to, r.t_start, r.t_end)
        }
        (None, None, Some(k)) => Schedule::PiecewiseLinear(k.iter().map(|p| (p[0], p[1])).collect()),
        _ => {
            c.add(
                f,
                "needs exactly one of length, ramp, knots",
                "give length = c, or ramp = { from, to, t_end }, or knots = [[t, c], ...]",
            );
            return None;
        }
    };
    match s.validate() {
        Ok(()) => Some(s),
        Err(err) => {
            c.add(f, err.to_string(), "give positive lengths and strictly increasing knot times");
            None
        }
    }
}
