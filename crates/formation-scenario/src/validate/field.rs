//! `[target]`, `[field]` and `[drive]`: the goal, the potential terms (with every violation of a
//! navigation term's sphere world on its own field) and the command law.

use formation_core::field::{
    CompositeAttraction, Drive, Field, FieldError, Firas, GeCui, NavigationFunction, PowerAttraction, Shape,
    Term, VelocityAttraction,
};
use formation_core::motion::Motion;
use formation_core::Vec2;

use super::motion::{motion, motion_field};
use super::{v, Check};
use crate::schema::*;

/// `[target]`: a fixed position, a position with a velocity, or waypoints; a positive tolerance.
/// An invalid target is `Fixed(NaN)` (its issues reported), so the terms are still checked.
pub(super) fn target(c: &mut Check, t: &TargetCfg) -> Motion {
    let m = motion(c, "target", "position", t.position, t.velocity, t.waypoints.as_deref());
    c.positive("target.tolerance", t.tolerance);
    m.unwrap_or(Motion::Fixed(Vec2::repeat(f64::NAN)))
}

/// The field that defines the target's motion (`target.position`, `.velocity`, `.waypoints`).
pub(super) fn target_field(target: &Motion) -> String {
    motion_field("target", "position", target)
}

/// `[field]`: every term built (or its issues reported), and the target in free space at t = 0.
/// Returns the built terms with their index in the file, and their sum.
pub(super) fn field(c: &mut Check, f: &FieldCfg, target: &Motion) -> (Vec<(usize, Term)>, Field) {
    if f.terms.is_empty() {
        c.add("field.terms", "no potential terms", "add at least one [[field.terms]] table");
    }
    let terms: Vec<(usize, Term)> =
        f.terms.iter().enumerate().filter_map(|(k, t)| term(c, k, t, target).map(|t| (k, t))).collect();
    let field = Field::new(terms.iter().map(|(_, t)| t.clone()).collect());
    let start = target.start();
    if let Some(cl) = field.clearance(start) {
        if cl <= 0.0 {
            c.add(
                target_field(target),
                format!("[{}, {}] is not in free space: {}", start.x, start.y, blocked(&terms, start, cl)),
                "move the target out of the obstacles and into the workspace",
            );
        }
    }
    (terms, field)
}

/// What blocks `q` (see [`blocked_by`]), else its clearance `cl`.
pub(super) fn blocked(terms: &[(usize, Term)], q: Vec2, cl: f64) -> String {
    blocked_by(terms, q).unwrap_or_else(|| format!("clearance {cl:.3}"))
}

/// An obstacle's shape at t = 0 and its centre's motion.
fn shape(
    c: &mut Check,
    field: &str,
    disc: Option<&DiscCfg>,
    rect: Option<&RectCfg>,
) -> Option<(Shape, Motion)> {
    let (table, center, velocity, waypoints) = match (disc, rect) {
        (Some(d), None) => (format!("{field}.disc"), d.center, d.velocity, d.waypoints.as_deref()),
        (None, Some(r)) => (format!("{field}.rect"), r.center, r.velocity, r.waypoints.as_deref()),
        _ => {
            c.add(
                field,
                "needs exactly one obstacle shape",
                "give either disc = { center = [x, y], radius = r } or rect = { center = [x, y], size = [w, h] }",
            );
            return None;
        }
    };
    let m = motion(c, &table, "center", center, velocity, waypoints)?;
    let r = match (disc, rect) {
        (Some(d), _) => Shape::disc(m.start(), d.radius),
        (_, Some(r)) => Shape::rect(m.start(), v(r.size) / 2.0),
        _ => return None,
    };
    r.map_err(|e| c.field_error(field, &e)).ok().map(|s| (s, m))
}

/// A workspace disc: fixed (the workspace does not move).
fn workspace_disc(c: &mut Check, f: &str, w: &DiscCfg) -> Option<(Vec2, f64)> {
    if w.velocity.is_some() || w.waypoints.is_some() {
        c.add(
            format!("{f}.workspace"),
            "moves, but the workspace of a navigation function is fixed",
            "give the workspace a center only; obstacles and the target may move",
        );
        return None;
    }
    let Some(center) = w.center else {
        c.add(format!("{f}.workspace.center"), "is missing", "give center = [x, y]");
        return None;
    };
    Some((v(center), w.radius))
}

fn term(c: &mut Check, k: usize, t: &TermCfg, target: &Motion) -> Option<Term> {
    let f = format!("field.terms[{k}]");
    let t0 = target.start();
    let r = match t {
        TermCfg::Power { xi, m } => {
            PowerAttraction::new(t0, *xi, *m).and_then(|p| p.moving(target.clone())).map(Term::Attraction)
        }
        TermCfg::Composite { xi, k: kk, s, allow_discontinuity } => {
            CompositeAttraction::new(t0, *xi, *kk, *s, *allow_discontinuity)
                .and_then(|p| p.moving(target.clone()))
                .map(Term::Composite)
        }
        TermCfg::Velocity { alpha_p, m, alpha_v, n } => {
            VelocityAttraction::new(target.clone(), *alpha_p, *m, *alpha_v, *n).map(Term::Velocity)
        }
        TermCfg::Firas { eta, rho0, disc, rect } => {
            let (s, m) = shape(c, &f, disc.as_ref(), rect.as_ref())?;
            Firas::new(s, *eta, *rho0).and_then(|p| p.moving(m)).map(Term::Firas)
        }
        TermCfg::GeCui { eta, rho0, n, disc, rect } => {
            let (s, m) = shape(c, &f, disc.as_ref(), rect.as_ref())?;
            GeCui::new(s, *eta, *rho0, t0, *n).and_then(|p| p.moving(m, target.clone())).map(Term::GeCui)
        }
        TermCfg::Navigation { kappa, workspace, obstacles } => {
            let motions: Vec<Option<Motion>> = obstacles
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    motion(
                        c,
                        &format!("{f}.obstacles[{i}]"),
                        "center",
                        o.center,
                        o.velocity,
                        o.waypoints.as_deref(),
                    )
                })
                .collect();
            let ws = workspace_disc(c, &f, workspace);
            let (Some(motions), Some((center, radius))) =
                (motions.into_iter().collect::<Option<Vec<_>>>(), ws)
            else {
                return None;
            };
            let obstacles: Vec<(Vec2, f64)> =
                motions.iter().zip(obstacles).map(|(m, o)| (m.start(), o.radius)).collect();
            let moving = target.clone();
            let target = t0;
            match NavigationFunction::new(target, *kappa, center, radius, obstacles.clone())
                .and_then(|nf| nf.moving(moving, motions))
            {
                Ok(nf) => Ok(Term::Navigation(nf)),
                Err(first) => {
                    sphere_world_issues(
                        c,
                        &f,
                        &first,
                        |obs| NavigationFunction::new(target, *kappa, center, radius, obs).err(),
                        &obstacles,
                    );
                    return None;
                }
            }
        }
    };
    r.map_err(|e| c.field_error(&f, &e)).ok()
}

/// Every violation of a navigation term's sphere world, each on its own field: the constructor
/// stops at the first, so it is asked again about each obstacle alone ((4.8), (4.10), the
/// target's clearance), each pair ((4.11)) and the bare workspace (the target inside it).
/// `check(obstacles)` is the constructor's error for the term with those obstacles.
fn sphere_world_issues(
    c: &mut Check,
    f: &str,
    first: &FieldError,
    check: impl Fn(Vec<(Vec2, f64)>) -> Option<FieldError>,
    obstacles: &[(Vec2, f64)],
) {
    let before = c.issues.len();
    match first {
        FieldError::NonFinite { name, .. } | FieldError::NonPositive { name, .. } => {
            let field = match *name {
                "kappa" => format!("{f}.kappa"),
                "workspace_radius" => format!("{f}.workspace.radius"),
                n if n.starts_with("workspace_center") => format!("{f}.workspace.center"),
                _ => f.to_string(),
            };
            return c.field_error(&field, first);
        }
        _ => {}
    }
    let mut valid = vec![true; obstacles.len()];
    for (i, &o) in obstacles.iter().enumerate() {
        match check(vec![o]) {
            Some(FieldError::InvalidObstacle { center, radius, .. }) => {
                valid[i] = false;
                c.field_error(
                    &format!("{f}.obstacles[{i}]"),
                    &FieldError::InvalidObstacle { index: i, center, radius },
                );
            }
            Some(FieldError::ObstacleOutsideWorkspace { reach, workspace_radius, .. }) => c.field_error(
                &format!("{f}.obstacles[{i}]"),
                &FieldError::ObstacleOutsideWorkspace { index: i, reach, workspace_radius },
            ),
            Some(FieldError::TargetInObstacle { target, clearance, .. }) => {
                c.field_error(f, &FieldError::TargetInObstacle { index: i, target, clearance })
            }
            _ => {}
        }
    }
    for a in (0..obstacles.len()).filter(|&a| valid[a]) {
        for b in (a + 1..obstacles.len()).filter(|&b| valid[b]) {
            if let Some(FieldError::ObstaclesOverlap { distance, radii_sum, .. }) =
                check(vec![obstacles[a], obstacles[b]])
            {
                c.field_error(
                    &format!("{f}.obstacles"),
                    &FieldError::ObstaclesOverlap { a, b, distance, radii_sum },
                );
            }
        }
    }
    if let Some(e @ FieldError::TargetOutsideWorkspace { .. }) = check(vec![]) {
        c.field_error(f, &e);
    }
    if c.issues.len() == before {
        c.field_error(f, first);
    }
}

/// What blocks q, for messages: "inside field.terms[0].obstacles[1] (centre [0, 1], radius
/// 0.5) by 0.359", "outside the workspace of field.terms[0] …"; None if nothing does.
/// For a navigation term that failed validation (so `terms` lacks it and the field cannot
/// measure clearance), whether `q` lies in one of its discs as written: the robots' free-space
/// problems are then still reported beside the term's own.
pub(super) fn inside_unbuilt_obstacle(cfg: &[TermCfg], terms: &[(usize, Term)], q: Vec2) -> Option<String> {
    for (k, t) in cfg.iter().enumerate() {
        let TermCfg::Navigation { obstacles, .. } = t else { continue };
        if terms.iter().any(|(built, _)| *built == k) {
            continue;
        }
        for (i, o) in obstacles.iter().enumerate() {
            // Where it is at t = 0 as written (its motion may be invalid too).
            let Some(center) = o.center.or_else(|| o.waypoints.as_ref()?.first().map(|w| [w[1], w[2]]))
            else {
                continue;
            };
            let depth = o.radius - (q - v(center)).norm();
            if depth >= 0.0 {
                return Some(format!(
                    "inside field.terms[{k}].obstacles[{i}] (centre {center:?}, radius {}) by {depth:.3}",
                    o.radius
                ));
            }
        }
    }
    None
}

fn blocked_by(terms: &[(usize, Term)], q: Vec2) -> Option<String> {
    let mut what = vec![];
    for (k, t) in terms {
        match t {
            Term::Navigation(nf) => {
                let (c, r0) = (nf.workspace_center(), nf.workspace_radius());
                let d = (q - c).norm();
                if d >= r0 {
                    what.push(format!(
                        "outside the workspace of field.terms[{k}] (|q - q_0| = {d:.3} >= r_0 = {r0})"
                    ));
                }
                for (i, &(oc, r)) in nf.obstacles().iter().enumerate() {
                    let depth = r - (q - oc).norm();
                    if depth >= 0.0 {
                        what.push(format!(
                            "inside field.terms[{k}].obstacles[{i}] (centre [{}, {}], radius {r}) by {depth:.3}",
                            oc.x, oc.y
                        ));
                    }
                }
            }
            Term::Firas(_) | Term::GeCui(_) if t.clearance(q).is_some_and(|d| d <= 0.0) => {
                let moves = t.motions().iter().any(|m| !m.is_fixed());
                what.push(format!(
                    "inside the obstacle of field.terms[{k}]{}",
                    if moves { " (where it is at t = 0)" } else { "" }
                ));
            }
            _ => {}
        }
    }
    (!what.is_empty()).then(|| what.join("; "))
}

/// `[drive]`: the mode and its parameters (and only those); not the A.2 search with the
/// velocity term (3.5) (`velocity_term`), whose position probes cannot see ∇_v U.
pub(super) fn drive(c: &mut Check, d: &DriveCfg, velocity_term: bool) -> Option<Drive> {
    let unused = |c: &mut Check, name: &str, given: bool, mode: &str| {
        if given {
            c.add(
                format!("drive.{name}"),
                format!("is not used by mode = \"{mode}\""),
                format!("remove drive.{name}, or choose the mode that uses it"),
            );
        }
    };
    let drive = match d.mode.as_str() {
        "raw" => {
            unused(c, "epsilon", d.epsilon.is_some(), "raw");
            unused(c, "angles", d.angles.is_some(), "raw");
            unused(c, "step", d.step.is_some(), "raw");
            Drive::Raw { k_f: d.k_f }
        }
        "unit" => {
            unused(c, "angles", d.angles.is_some(), "unit");
            unused(c, "step", d.step.is_some(), "unit");
            Drive::Unit { k_f: d.k_f, epsilon: d.epsilon.unwrap_or(1e-9) }
        }
        "search" => {
            unused(c, "epsilon", d.epsilon.is_some(), "search");
            if velocity_term {
                c.add(
                    "drive.mode",
                    "\"search\" probes the potential at nearby positions, so it cannot follow the velocity term \
                     (3.5), whose force −k_f ∇_v U depends on the robot's velocity",
                    "use mode = \"raw\" (Ge and Cui's u = −k_f (∇_q U + ∇_v U)) or \"unit\"",
                );
            }
            Drive::Search { k_f: d.k_f, angles: d.angles.unwrap_or(360), step: d.step.unwrap_or(0.01) }
        }
        other => {
            c.add("drive.mode", format!("unknown mode \"{other}\""), "use \"raw\", \"unit\" or \"search\"");
            return None;
        }
    };
    if let Err(e) = drive.validate() {
        c.field_error("drive", &e);
        return None;
    }
    Some(drive)
}
