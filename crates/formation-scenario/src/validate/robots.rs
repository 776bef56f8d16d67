//! `[defaults]` and `[[robots]]`: names, masses, models, and every robot's start in free space.

use formation_core::field::{Field, Term};
use formation_core::method::RobotInit;
use formation_core::robot::{Robot, RobotModel};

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
    for (k, r) in file.robots.iter().enumerate() {
        let f = format!("robots[{k}]");
        if r.name.is_empty() {
            c.add(format!("{f}.name"), "is empty", "give every robot a name");
        } else if names[..k].contains(&r.name) {
            c.add(
                format!("{f}.name"),
                format!("\"{}\" is used twice", r.name),
                "give every robot a unique name",
            );
        }
        let mass = r.mass.or(d.mass).unwrap_or(1.0);
        let damping = r.damping.or(d.damping).unwrap_or(0.0);
        c.positive(&format!("{f}.mass"), mass);
        c.non_negative(&format!("{f}.damping"), damping);
        let model_name = r.model.clone().or(d.model.clone()).unwrap_or_else(|| "point_dynamic".into());
        let m = model(c, &f, &model_name, r.k_p.or(d.k_p), r.k_phi.or(d.k_phi));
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
        if let Some(model) = m {
            robots.push(Robot { name: r.name.clone(), mass, damping, model });
        }
        init.push(RobotInit { position: v(r.position), velocity: v(r.velocity), heading: r.heading });
    }
    Robots { robots, init, names }
}

fn model(c: &mut Check, field: &str, name: &str, k_p: Option<f64>, k_phi: Option<f64>) -> Option<RobotModel> {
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
        other => {
            c.add(
                format!("{field}.model"),
                format!("unknown model \"{other}\""),
                "use \"point_dynamic\", \"point_kinematic\" or \"unicycle\"",
            );
            None
        }
    }
}
