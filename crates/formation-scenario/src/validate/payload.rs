//! `[payload]`: the outline, the mass properties, one attachment per robot, the solver, and
//! what a rigid payload asks of the rest of the file (point masses, constant edge lengths that
//! agree with the grip points, every robot starting at its grip).

use formation_core::Vec2;

use super::{v, Check};
use crate::payload::{
    Attachment, Grip, Joint, Payload, SolverSettings, DEFAULT_ITERATIONS, DEFAULT_SUBSTEPS, MAX_SOLVER_COUNT,
};
use crate::polygon::{self, NotConvex};
use crate::schema::*;

/// Largest accepted distance between a robot's start and its grip point, and between an edge's
/// length and its grip points' distance, m (the joints would otherwise jerk at the first step).
const GRIP_TOLERANCE: f64 = 1e-6;

/// `[payload]` over the robots named `names`; `None` when absent or invalid.
pub(super) fn payload(c: &mut Check, file: &ScenarioFile, names: &[String]) -> Option<Payload> {
    let p = file.payload.as_ref()?;
    let before = c.issues.len();
    point_masses_only(c, file);
    constant_lengths_only(c, file);
    let starts: Vec<Vec2> = file.robots.iter().map(|r| v(r.position)).collect();
    let starts_ok = file.robots.iter().all(|r| r.position.iter().all(|x| x.is_finite()));
    let position = match p.position {
        Some(x) => c.finite2("payload.position", x).then(|| v(x)),
        None if starts_ok && !starts.is_empty() => Some(starts.iter().sum::<Vec2>() / starts.len() as f64),
        None => None,
    };
    let heading = p.heading.unwrap_or(0.0);
    if !heading.is_finite() {
        c.add("payload.heading", format!("{heading} is not a finite angle"), "give the angle in radians");
    }
    let outline = outline(c, p, &starts, starts_ok, position);
    let mass_ok = c.positive("payload.mass", p.mass);
    let inertia = inertia(c, p, outline.as_deref());
    let solver = solver(c, p.solver.as_ref());
    let attachments = attachments(c, p, file, names, outline.as_deref(), position.map(|x| (x, heading)));
    if c.issues.len() > before {
        return None;
    }
    let (outline, position, inertia, attachments) = (outline?, position?, inertia?, attachments?);
    let finite = |p: &Vec2| p.x.is_finite() && p.y.is_finite();
    let resolved_ok = outline.iter().chain(attachments.iter().map(|a| &a.point)).all(finite)
        && finite(&position)
        && inertia.is_finite()
        && inertia > 0.0;
    if !resolved_ok {
        c.add(
            "payload",
            "resolves to coordinates or an inertia that are not finite positive numbers (values too large)",
            "give coordinates and masses of a physical size",
        );
        return None;
    }
    mass_ok.then(|| Payload {
        center_of_mass: polygon::centroid(&outline),
        outline,
        position,
        heading,
        mass: p.mass,
        inertia,
        attachments,
        solver,
    })
}

/// Only point masses carry a payload: the physics plant has no wheels.
fn point_masses_only(c: &mut Check, file: &ScenarioFile) {
    for (k, r) in file.robots.iter().enumerate() {
        let model = r.model.as_deref().or(file.defaults.model.as_deref()).unwrap_or("point_dynamic");
        if model != "point_dynamic" {
            c.add(
                format!("robots[{k}].model"),
                format!(
                    "robot {} is a {model}, but [payload] is given: only point masses (point_dynamic) carry a payload",
                    r.name
                ),
                "use model = \"point_dynamic\" for every robot, or remove [payload]",
            );
        }
    }
}

/// A rigid payload holds its grip points at fixed distances: no ramps, no knots.
fn constant_lengths_only(c: &mut Check, file: &ScenarioFile) {
    let Some(fm) = &file.formation else { return };
    for (k, e) in fm.edges.iter().enumerate() {
        if e.ramp.is_some() || e.knots.is_some() {
            c.add(
                format!("formation.edges[{k}]"),
                "changes its length in time, but [payload] is given: a rigid payload holds its grip points at fixed distances",
                "give every edge a constant length, or remove [payload]",
            );
        }
    }
}

/// The outline as given (convex, finite) or the hull of the starts about `position`.
fn outline(
    c: &mut Check,
    p: &PayloadCfg,
    starts: &[Vec2],
    starts_ok: bool,
    position: Option<Vec2>,
) -> Option<Vec<Vec2>> {
    let f = "payload.outline";
    let Some(given) = &p.outline else {
        let (true, Some(o)) = (starts_ok, position) else { return None };
        let hull = polygon::convex_hull(starts);
        if hull.len() < 3 {
            c.add(
                f,
                "is left out, and the robots' start positions enclose no area (fewer than three, or on one line)",
                "give payload.outline, a convex polygon [[x, y], ...] in the payload's frame",
            );
            return None;
        }
        let heading = p.heading.filter(|h| h.is_finite()).unwrap_or(0.0);
        return Some(hull.iter().map(|&q| Payload::to_local(o, heading, q)).collect());
    };
    let pts: Vec<Vec2> = given.iter().map(|&x| v(x)).collect();
    let mut ok = true;
    for (k, x) in given.iter().enumerate() {
        ok &= c.finite2(&format!("{f}[{k}]"), *x);
    }
    if !ok {
        return None;
    }
    match polygon::convex(&pts) {
        Ok(ccw) => Some(ccw),
        Err(e) => {
            let (field, problem) = match e {
                NotConvex::TooFew(n) => {
                    (f.to_string(), format!("has {n} points; a polygon needs at least 3"))
                }
                NotConvex::NoArea => (f.to_string(), "encloses no area (its points lie on one line)".into()),
                NotConvex::Reflex(k) => (
                    format!("{f}[{k}]"),
                    format!("{:?} is a reflex corner: the outline is not convex", given[k]),
                ),
                NotConvex::Winds(w) => (
                    f.to_string(),
                    format!("winds {w} times around its centre: it is not a simple convex polygon"),
                ),
            };
            c.add(
                field,
                problem,
                "give the corners of a convex polygon in order around it (either direction), e.g. its convex hull",
            );
            None
        }
    }
}

/// The moment of inertia about the centre of mass: given, from `density`, or a uniform plate.
fn inertia(c: &mut Check, p: &PayloadCfg, outline: Option<&[Vec2]>) -> Option<f64> {
    match (p.inertia, p.density) {
        (Some(_), Some(_)) => {
            c.add(
                "payload.density",
                "is given together with payload.inertia",
                "give one: inertia (kg m², about the centre of mass) or density (kg/m², the inertia of a uniform plate)",
            );
            None
        }
        (Some(i), None) => c.positive("payload.inertia", i).then_some(i),
        (None, Some(rho)) => {
            let ok = c.positive("payload.density", rho);
            Some(rho * polygon::polar_moment(outline?)).filter(|_| ok)
        }
        (None, None) => {
            let o = outline?;
            Some(p.mass / polygon::signed_area(o) * polygon::polar_moment(o))
        }
    }
}

fn solver(c: &mut Check, s: Option<&PayloadSolverCfg>) -> SolverSettings {
    let s = s.cloned().unwrap_or_default();
    let mut count = |what: &str, n: Option<u32>, default: u32| {
        let n = n.unwrap_or(default);
        if !(1..=MAX_SOLVER_COUNT).contains(&n) {
            c.add(
                format!("payload.solver.{what}"),
                format!("{n} is outside 1 ..= {MAX_SOLVER_COUNT}"),
                format!("give a count from 1 to {MAX_SOLVER_COUNT} (default {default})"),
            );
        }
        n
    };
    SolverSettings {
        substeps: count("substeps", s.substeps, DEFAULT_SUBSTEPS),
        iterations: count("iterations", s.iterations, DEFAULT_ITERATIONS),
    }
}

/// One attachment per robot, each on the outline, each robot starting at its grip, and the
/// constant edge lengths equal to the grip points' distances.
fn attachments(
    c: &mut Check,
    p: &PayloadCfg,
    file: &ScenarioFile,
    names: &[String],
    outline: Option<&[Vec2]>,
    frame: Option<(Vec2, f64)>,
) -> Option<Vec<Attachment>> {
    let (index, _) = crate::names::NameIndex::new(names);
    let mut by_robot: Vec<Option<(usize, Attachment)>> = vec![None; names.len()];
    let mut ok = true;
    for (k, a) in p.attach.iter().enumerate() {
        let f = format!("payload.attach[{k}]");
        let Some(r) = index.position(&a.robot) else {
            c.add(
                format!("{f}.robot"),
                format!("names robot \"{}\", which does not exist", a.robot),
                format!("use one of {names:?}"),
            );
            ok = false;
            continue;
        };
        let joint = match a.joint.as_deref().unwrap_or("pin") {
            "pin" => Joint::Pin,
            "weld" => Joint::Weld,
            other => {
                c.add(format!("{f}.joint"), format!("unknown joint \"{other}\""), "use \"pin\" or \"weld\"");
                ok = false;
                Joint::Pin
            }
        };
        let grip = match (a.stiffness, a.damping) {
            (None, None) => None,
            (None, Some(_)) => {
                c.add(
                    format!("{f}.damping"),
                    "is given without stiffness",
                    "give stiffness (N/m) for a compliant grip, or remove damping for a rigid one",
                );
                ok = false;
                None
            }
            (Some(k_s), d) => {
                ok &= c.positive(&format!("{f}.stiffness"), k_s);
                ok &= c.non_negative(&format!("{f}.damping"), d.unwrap_or(0.0));
                Some(Grip { stiffness: k_s, damping: d.unwrap_or(0.0) })
            }
        };
        let start = v(file.robots[r].position);
        let point = match (a.point, frame) {
            (Some(x), _) => {
                if !c.finite2(&format!("{f}.point"), x) {
                    ok = false;
                    continue;
                }
                v(x)
            }
            (None, Some((o, h))) => Payload::to_local(o, h, start),
            (None, None) => continue,
        };
        if let Some(o) = outline {
            let off = polygon::outside_by(o, point);
            if off > GRIP_TOLERANCE {
                let how = if a.point.is_some() {
                    format!("{:?}", [point.x, point.y])
                } else {
                    format!(
                        "left out, so it is where robot {} stands at t = 0, [{:.6}, {:.6}] in the payload's frame, which",
                        a.robot, point.x, point.y
                    )
                };
                c.add(
                    format!("{f}.point"),
                    format!("{how} is off the outline, {off:.3e} m outside it"),
                    "give a point inside payload.outline (or on its boundary)",
                );
                ok = false;
            }
        }
        if let (Some((o, h)), Some(_)) = (frame, a.point) {
            let world = Payload::to_world(o, h, point);
            let off = (world - start).norm();
            if off > GRIP_TOLERANCE {
                c.add(
                    format!("{f}.point"),
                    format!(
                        "is at [{:.6}, {:.6}] in the world at t = 0, but robot {} starts at {:?} ({off:.3e} m away)",
                        world.x, world.y, a.robot, file.robots[r].position
                    ),
                    "move the point (or payload.position, payload.heading) to where the robot starts, or leave point out",
                );
                ok = false;
            }
        }
        if let Some((first, _)) = by_robot[r] {
            c.add(
                format!("{f}.robot"),
                format!("attaches robot {} a second time (payload.attach[{first}] did already)", a.robot),
                "give every robot exactly one [[payload.attach]]",
            );
            ok = false;
            continue;
        }
        by_robot[r] = Some((k, Attachment { robot: r, point, joint, grip }));
    }
    for (r, a) in by_robot.iter().enumerate() {
        if a.is_none() {
            c.add(
                "payload.attach",
                format!("robot {} has no attachment: every robot holds the payload", names[r]),
                format!("add [[payload.attach]] with robot = \"{}\"", names[r]),
            );
        }
    }
    let all: Vec<Attachment> = by_robot.into_iter().flatten().map(|(_, a)| a).collect();
    if !ok || all.len() != names.len() {
        return None;
    }
    edges_agree(c, file, &all);
    Some(all)
}

/// Every constant edge length equals the distance of its robots' grip points.
fn edges_agree(c: &mut Check, file: &ScenarioFile, grips: &[Attachment]) {
    let Some(fm) = &file.formation else { return };
    let name_of = |s: &str| file.robots.iter().position(|r| r.name == s);
    for (k, e) in fm.edges.iter().enumerate() {
        let (Some(i), Some(j), Some(len)) = (name_of(&e.between[0]), name_of(&e.between[1]), e.length) else {
            continue;
        };
        let d = (grips[i].point - grips[j].point).norm();
        if (d - len).abs() > GRIP_TOLERANCE {
            c.add(
                format!("formation.edges[{k}]"),
                format!(
                    "wants {} and {} {len} apart, but their grip points on the payload are {d:.9} apart",
                    e.between[0], e.between[1]
                ),
                "make the edge's length the distance of the grip points, or move the points",
            );
        }
    }
}
