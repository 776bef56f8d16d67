//! `[methods]`: the parameters of Methods I, II and III, and whether the scenario's method can run
//! it.

use formation_core::formation::rigidity::RigidityReport;
use formation_core::method::{
    Independent, LagrangeParams, MethodKind, PenaltyParams, ProjectionParams, DEFAULT_REPICK_BELOW,
};

use super::{Check, IssueSink};
use crate::rigidity as rigid;
use crate::schema::*;

/// What `[methods]` gives.
pub(super) struct Methods {
    pub lagrange: Option<LagrangeParams>,
    pub penalty: Option<PenaltyParams>,
    pub projection: Option<ProjectionParams>,
}

/// `[methods]` for `n` robots and `m` constraints; with `default_method`, also whether that
/// method can run the scenario (with its table, point-mass robots, no redundant constraints).
pub(super) fn methods(
    c: &mut Check,
    file: &ScenarioFile,
    names: &[String],
    n: usize,
    m: usize,
    default_method: Option<MethodKind>,
    rigidity: Option<&RigidityReport>,
) -> Methods {
    let methods = &file.methods;
    let lagrange = methods.lagrange.as_ref().map(|l| {
        c.positive("methods.lagrange.sigma", l.sigma);
        c.positive("methods.lagrange.beta", l.beta);
        rcond(c, "methods.lagrange.rcond_min", l.rcond_min);
        LagrangeParams { sigma: l.sigma, beta: l.beta, rcond_min: l.rcond_min }
    });
    let penalty = methods.penalty.as_ref().map(|p| PenaltyParams {
        k_s: gains(c, "methods.penalty.k_s", &p.k_s, m, false),
        k_d: gains(c, "methods.penalty.k_d", &p.k_d, m, true),
    });
    let projection = methods.projection.as_ref().map(|p| {
        c.positive("methods.projection.sigma", p.sigma);
        rcond(c, "methods.projection.rcond_min", p.rcond_min);
        let repick_below = p.repick_below.unwrap_or(DEFAULT_REPICK_BELOW.max(p.rcond_min));
        if !(repick_below.is_finite() && repick_below >= p.rcond_min && repick_below < 1.0) {
            c.add(
                "methods.projection.repick_below",
                format!("{repick_below} is outside [rcond_min, 1) = [{}, 1)", p.rcond_min),
                format!(
                    "give a threshold between rcond_min and 1, such as the default {DEFAULT_REPICK_BELOW}"
                ),
            );
        }
        let independent = match &p.independent {
            IndependentCfg::Keyword(k) if k == "auto" => Independent::Auto,
            IndependentCfg::Keyword(k) => {
                c.add(
                    "methods.projection.independent",
                    format!("\"{k}\" is neither \"auto\" nor a list of coordinates"),
                    "write independent = \"auto\" or a list such as [\"A.x\", \"A.y\", \"B.x\"]",
                );
                Independent::Auto
            }
            IndependentCfg::List(list) => Independent::Fixed(fixed_independent(c, list, names, n, m)),
        };
        ProjectionParams { sigma: p.sigma, independent, rcond_min: p.rcond_min, repick_below }
    });
    if let Some(dm) = default_method {
        check_method_fits(c, "scenario.method", dm, m, file);
        rigid::check_redundancy(c, "scenario.method", dm, rigidity, names);
    }
    Methods { lagrange, penalty, projection }
}

/// Coordinates named like "A.x".
fn coordinate(names: &[String], s: &str) -> Option<usize> {
    let (robot, axis) = s.rsplit_once('.')?;
    let r = names.iter().position(|n| n == robot)?;
    match axis {
        "x" => Some(2 * r),
        "y" => Some(2 * r + 1),
        _ => None,
    }
}

/// Checks that a method can run this scenario (also used for `--method`).
pub(crate) fn check_method_fits(
    c_issues: &mut impl IssueSink,
    field: &str,
    kind: MethodKind,
    m: usize,
    file: &ScenarioFile,
) {
    let table = match kind {
        MethodKind::Free => {
            if m > 0 {
                c_issues.issue(
                    field,
                    "free ignores the [formation] constraints",
                    "choose lagrange, penalty or projection, or remove [formation]",
                );
            }
            return;
        }
        MethodKind::Lagrange => file.methods.lagrange.is_some(),
        MethodKind::Penalty => file.methods.penalty.is_some(),
        MethodKind::Projection => file.methods.projection.is_some(),
    };
    if m == 0 {
        c_issues.issue(
            field,
            format!("{} needs formation constraints", kind.name()),
            "add a [formation] table, or use method \"free\"",
        );
    }
    if !table {
        c_issues.issue(
            field,
            format!("{} has no parameters: [methods.{}] is missing", kind.name(), kind.name()),
            format!("add a [methods.{}] table", kind.name()),
        );
    }
    let d = &file.defaults;
    for (k, r) in file.robots.iter().enumerate() {
        let model = r.model.clone().or(d.model.clone()).unwrap_or_else(|| "point_dynamic".into());
        if model != "point_dynamic" && model != "offset_unicycle" {
            c_issues.issue(
                format!("robots[{k}].model"),
                format!(
                    "{} needs point_dynamic or offset_unicycle robots, robot {} is {model}",
                    kind.name(),
                    r.name
                ),
                "use model = \"point_dynamic\" or \"offset_unicycle\", or method \"free\"",
            );
        }
    }
}

/// A fixed list of independent coordinates: `2n − m` of them, each a coordinate, none twice.
fn fixed_independent(c: &mut Check, list: &[String], names: &[String], n: usize, m: usize) -> Vec<usize> {
    let want = (2 * n).saturating_sub(m);
    if list.len() != want {
        c.add(
            "methods.projection.independent",
            format!("lists {} coordinates; 2n − m = {want}", list.len()),
            format!(
                "list exactly {want} coordinates such as \"{}.x\"",
                names.first().map(String::as_str).unwrap_or("A")
            ),
        );
    }
    let mut idx = Vec::new();
    for (k, s) in list.iter().enumerate() {
        match coordinate(names, s) {
            Some(i) if idx.contains(&i) => c.add(
                format!("methods.projection.independent[{k}]"),
                format!("\"{s}\" is listed twice"),
                "list each coordinate once",
            ),
            Some(i) => idx.push(i),
            None => c.add(
                format!("methods.projection.independent[{k}]"),
                format!("\"{s}\" is not a coordinate"),
                "write <robot name>.x or <robot name>.y",
            ),
        }
    }
    idx
}

fn rcond(c: &mut Check, field: &str, r: f64) {
    if !(r.is_finite() && (0.0..1.0).contains(&r)) {
        c.add(
            field,
            format!("{r} is outside [0, 1)"),
            "give a reciprocal condition number threshold such as 1e-8",
        );
    }
}

fn gains(c: &mut Check, field: &str, g: &Gains, m: usize, zero_ok: bool) -> Vec<f64> {
    let v = match g {
        Gains::All(x) => vec![*x; m],
        Gains::Each(xs) => {
            if xs.len() != m {
                c.add(
                    field,
                    format!("has {} entries for {m} constraints", xs.len()),
                    format!("give one value, or exactly {m} (one per edge, in order)"),
                );
            }
            xs.clone()
        }
    };
    for (k, x) in v.iter().enumerate() {
        let f = if matches!(g, Gains::All(_)) { field.to_string() } else { format!("{field}[{k}]") };
        if zero_ok {
            c.non_negative(&f, *x);
        } else {
            c.positive(&f, *x);
        }
        if matches!(g, Gains::All(_)) {
            break;
        }
    }
    v
}
