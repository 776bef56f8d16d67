//! `[defaults]` and `[[robots]]`: names, masses, models, and every robot's start in free space.

use formation_core::field::{Field, Term};
use formation_core::method::RobotInit;
use formation_core::robot::{OffsetUnicycle, Robot, RobotModel};

use super::field::{blocked, inside_unbuilt_obstacle};
use super::{v, Check};
use crate::schema::*;

/// What `[[robots]]` gives: the robots whose model is valid, every robot's initial condition, and
/// every robot's name (in file order).
pub(super) struct Robots {
    pub robots: Vec<Robot>,
    pub init: Vec<RobotInit>,
    pub names: Vec<String>,
}

/// `[[robots]]` with `[defaults]`, checked against the built terms (and, for a navigation term
/// that failed validation, its obstacles as written).
pub(super) fn robots(c: &mut Check, file: &ScenarioFile, terms: &[(usize, Term)], field: &Field) -> Robots {
    if file.robots.is_empty() {
        c.add("robots", "no robots", "add at least one [[robots]] table");
    }
    let d = &file.defaults;
    let mut robots = Vec::new();
    let mut init = Vec::new();
    let names: Vec<String> = file.robots.iter().map(|r| r.name.clone()).collect();
    // Names end up in CSV headers, folder names and logs: a safe set, checked in linear time.
    let (_, duplicates) = crate::names::NameIndex::new(&names);
    for &(k, first) in &duplicates {
        c.add(
            format!("robots[{k}].name"),
            format!("\"{}\" is also the name of robots[{first}]", names[k]),
            "give every robot a unique name",
        );
    }
    for (k, r) in file.robots.iter().enumerate() {
        let f = format!("robots[{k}]");
        if let Some(problem) = crate::names::name_problem(&r.name) {
            c.add(format!("{f}.name"), problem, crate::names::NAME_FIX);
        }
        let mass = r.mass.or(d.mass).unwrap_or(1.0);
        let damping = r.damping.or(d.damping).unwrap_or(0.0);
        c.positive(&format!("{f}.mass"), mass);
        c.non_negative(&format!("{f}.damping"), damping);
        let model_name = r.model.clone().or(d.model.clone()).unwrap_or_else(|| "point_dynamic".into());
        let m = model(c, &f, &model_name, r, d);
        if field.has_velocity_term() && m.is_some_and(|m| !m.is_dynamic()) {
            c.add(
                format!("{f}.model"),
                format!(
                    "{model_name} has no velocity, but the velocity term (3.5) acts on the robot's velocity"
                ),
                "use model = \"point_dynamic\" or \"offset_unicycle\", or a position-only attraction (power)",
            );
        }
        if c.finite2(&format!("{f}.position"), r.position) {
            if let Some(why) = inside_unbuilt_obstacle(&file.field.terms, terms, v(r.position)) {
                c.add(
                    format!("{f}.position"),
                    format!("robot {} at {:?} is not in free space: {why}", r.name, r.position),
                    "move the robot out of the obstacles and into the workspace",
                );
            } else if let Some(cl) = field.clearance(v(r.position)) {
                if cl <= 0.0 {
                    c.add(
                        format!("{f}.position"),
                        format!(
                            "robot {} at {:?} is not in free space: {}",
                            r.name,
                            r.position,
                            blocked(terms, v(r.position), cl)
                        ),
                        "move the robot out of the obstacles and into the workspace",
                    );
                }
            }
        }
        c.finite2(&format!("{f}.velocity"), r.velocity);
        if !r.heading.is_finite() {
            c.add(
                format!("{f}.heading"),
                format!("{} is not a finite angle", r.heading),
                "give the heading in radians, e.g. heading = 1.57 (omit it for 0)",
            );
        }
        if let Some(model) = m {
            robots.push(Robot { name: r.name.clone(), mass, damping, model });
        }
        init.push(RobotInit { position: v(r.position), velocity: v(r.velocity), heading: r.heading });
    }
    Robots { robots, init, names }
}

/// The model of robot `r` (its own fields, else `[defaults]`).
fn model(c: &mut Check, field: &str, name: &str, r: &RobotCfg, d: &RobotDefaults) -> Option<RobotModel> {
    // Fields of the offset unicycle given on a robot of another model.
    let unused = |c: &mut Check, what: &str, given: bool| {
        if given {
            c.add(
                format!("{field}.{what}"),
                format!("is not used by model = \"{name}\""),
                format!("remove {field}.{what}, or use model = \"offset_unicycle\""),
            );
        }
    };
    if name != "offset_unicycle" {
        unused(c, "offset", r.offset.is_some());
        unused(c, "max_speed", r.max_speed.is_some());
        unused(c, "max_turn_rate", r.max_turn_rate.is_some());
    }
    let (k_p, k_phi) = (r.k_p.or(d.k_p), r.k_phi.or(d.k_phi));
    match name {
        "point_dynamic" => Some(RobotModel::PointDynamic),
        "point_kinematic" => Some(RobotModel::PointKinematic),
        "unicycle" => {
            let (Some(k_p), Some(k_phi)) = (k_p, k_phi) else {
                c.add(
                    field,
                    "a unicycle needs k_p and k_phi",
                    "set k_p and k_phi on the robot or in [defaults]",
                );
                return None;
            };
            let ok = c.positive(&format!("{field}.k_p"), k_p) & c.positive(&format!("{field}.k_phi"), k_phi);
            ok.then_some(RobotModel::UnicycleKinematic { k_p, k_phi })
        }
        "offset_unicycle" => {
            let Some(offset) = r.offset.or(d.offset) else {
                c.add(
                    format!("{field}.offset"),
                    "is missing: an offset unicycle is steered at the point `offset` ahead of its axle",
                    "set offset = L > 0 (m) on the robot or in [defaults]",
                );
                return None;
            };
            let mut ok = true;
            if !(offset.is_finite() && offset > 0.0) {
                c.add(
                    format!("{field}.offset"),
                    format!(
                        "{offset} is not a positive distance: the turn rate ω = n·ṗ / L that moves the offset point \
                         sideways grows without bound as L → 0 (at L = 0 the axle cannot move sideways at all)"
                    ),
                    "give offset = L > 0, e.g. 0.1 to 0.3 m ahead of the axle",
                );
                ok = false;
            }
            let limit = |c: &mut Check, what: &str, l: Option<f64>| {
                let good = l.is_none_or(|l| l.is_finite() && l > 0.0);
                if !good {
                    c.add(
                        format!("{field}.{what}"),
                        format!("{} is not a positive limit", l.unwrap_or(f64::NAN)),
                        format!("give {what} > 0, or leave it out for no limit"),
                    );
                }
                good
            };
            let (max_speed, max_turn_rate) =
                (r.max_speed.or(d.max_speed), r.max_turn_rate.or(d.max_turn_rate));
            ok &= limit(c, "max_speed", max_speed);
            ok &= limit(c, "max_turn_rate", max_turn_rate);
            ok.then_some(RobotModel::OffsetUnicycle(OffsetUnicycle { offset, max_speed, max_turn_rate }))
        }
        other => {
            c.add(
                format!("{field}.model"),
                format!("unknown model \"{other}\""),
                "use \"point_dynamic\", \"point_kinematic\", \"unicycle\" or \"offset_unicycle\"",
            );
            None
        }
    }
}
