//! Validation: the raw file becomes a typed, checked [`Scenario`], or a list of issues each
//! naming the field, what is wrong and what would fix it.

use formation_core::field::{
    CompositeAttraction, Drive, Field, FieldError, Firas, GeCui, NavigationFunction, PowerAttraction, Shape,
    Term, MIN_SEARCH_ANGLES,
};
use formation_core::formation::rigidity::RigidityReport;
use formation_core::formation::{Edge, Formation, Schedule};
use formation_core::integrate::Integrator;
use formation_core::method::{
    Independent, LagrangeParams, MethodKind, PenaltyParams, ProjectionParams, RobotInit, DEFAULT_REPICK_BELOW,
};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::sim::SimConfig;
use formation_core::{Instant, Vec2};

use super::rigidity as rigid;
use super::schema::*;
use super::{Issue, Scenario};

/// Collects issues while building.
struct Check {
    issues: Vec<Issue>,
}

impl Check {
    fn add(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) {
        self.issues.push(Issue { field: field.into(), problem: problem.into(), fix: fix.into() });
    }

    fn positive(&mut self, field: &str, v: f64) -> bool {
        let ok = v.is_finite() && v > 0.0;
        if !ok {
            self.add(field, format!("{v} is not a positive number"), "give a finite value > 0");
        }
        ok
    }

    fn non_negative(&mut self, field: &str, v: f64) -> bool {
        let ok = v.is_finite() && v >= 0.0;
        if !ok {
            self.add(field, format!("{v} is negative or not finite"), "give a finite value ≥ 0");
        }
        ok
    }

    fn finite2(&mut self, field: &str, v: [f64; 2]) -> bool {
        let ok = v.iter().all(|c| c.is_finite());
        if !ok {
            self.add(field, format!("{v:?} is not a finite point"), "give two finite numbers [x, y]");
        }
        ok
    }

    fn field_error(&mut self, field: &str, e: &FieldError) {
        let fix = match e {
            FieldError::NonFinite { .. } => "give a finite number".to_string(),
            FieldError::NonPositive { .. } => "give a value > 0".to_string(),
            FieldError::Discontinuous { .. } => {
                "set k equal to xi, or set allow_discontinuity = true to accept the jump".to_string()
            }
            FieldError::InvalidObstacle { .. } => "give a finite centre and a radius > 0".to_string(),
            FieldError::ObstacleOutsideWorkspace { index, .. } => {
                format!("move obstacles[{index}] inwards, shrink it, or enlarge the workspace radius (4.10)")
            }
            FieldError::ObstaclesOverlap { a, b, .. } => {
                format!("move obstacles[{a}] and obstacles[{b}] apart or shrink them (4.11)")
            }
            FieldError::TargetOutsideWorkspace { .. } => {
                "move [target].position inside the workspace or enlarge it".to_string()
            }
            FieldError::TargetInObstacle { index, .. } => {
                format!("move [target].position out of obstacles[{index}]")
            }
            FieldError::TooFewAngles { min, .. } => format!("use at least {min} angles"),
            #[allow(unreachable_patterns)]
            _ => "correct the value".to_string(),
        };
        self.add(field, e.to_string(), fix);
    }
}

fn v(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

fn parse_method(s: &str) -> Option<MethodKind> {
    match s {
        "free" => Some(MethodKind::Free),
        "lagrange" | "I" => Some(MethodKind::Lagrange),
        "penalty" | "II" => Some(MethodKind::Penalty),
        "projection" | "III" => Some(MethodKind::Projection),
        _ => None,
    }
}

/// Parses an integrator name.
pub fn parse_integrator(s: &str) -> Option<Integrator> {
    Integrator::ALL.into_iter().find(|i| i.name() == s)
}

fn shape(c: &mut Check, field: &str, disc: Option<DiscCfg>, rect: Option<RectCfg>) -> Option<Shape> {
    let r = match (disc, rect) {
        (Some(d), None) => Shape::disc(v(d.center), d.radius),
        (None, Some(r)) => Shape::rect(v(r.center), v(r.size) / 2.0),
        _ => {
            c.add(
                field,
                "needs exactly one obstacle shape",
                "give either disc = { center = [x, y], radius = r } or rect = { center = [x, y], size = [w, h] }",
            );
            return None;
        }
    };
    r.map_err(|e| c.field_error(field, &e)).ok()
}

fn term(c: &mut Check, k: usize, t: &TermCfg, target: Vec2) -> Option<Term> {
    let f = format!("field.terms[{k}]");
    let r = match t {
        TermCfg::Power { xi, m } => PowerAttraction::new(target, *xi, *m).map(Term::Attraction),
        TermCfg::Composite { xi, k: kk, s, allow_discontinuity } => {
            CompositeAttraction::new(target, *xi, *kk, *s, *allow_discontinuity).map(Term::Composite)
        }
        TermCfg::Firas { eta, rho0, disc, rect } => {
            let s = shape(c, &f, *disc, *rect)?;
            Firas::new(s, *eta, *rho0).map(Term::Firas)
        }
        TermCfg::GeCui { eta, rho0, n, disc, rect } => {
            let s = shape(c, &f, *disc, *rect)?;
            GeCui::new(s, *eta, *rho0, target, *n).map(Term::GeCui)
        }
        TermCfg::Navigation { kappa, workspace, obstacles } => {
            let obstacles: Vec<(Vec2, f64)> = obstacles.iter().map(|o| (v(o.center), o.radius)).collect();
            let (center, radius) = (v(workspace.center), workspace.radius);
            match NavigationFunction::new(target, *kappa, center, radius, obstacles.clone()) {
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
fn inside_unbuilt_obstacle(cfg: &[TermCfg], terms: &[(usize, Term)], q: Vec2) -> Option<String> {
    for (k, t) in cfg.iter().enumerate() {
        let TermCfg::Navigation { obstacles, .. } = t else { continue };
        if terms.iter().any(|(built, _)| *built == k) {
            continue;
        }
        for (i, o) in obstacles.iter().enumerate() {
            let depth = o.radius - (q - v(o.center)).norm();
            if depth >= 0.0 {
                return Some(format!(
                    "inside field.terms[{k}].obstacles[{i}] (centre {:?}, radius {}) by {depth:.3}",
                    o.center, o.radius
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
                what.push(format!("inside the obstacle of field.terms[{k}]"));
            }
            _ => {}
        }
    }
    (!what.is_empty()).then(|| what.join("; "))
}

fn drive(c: &mut Check, d: &DriveCfg) -> Option<Drive> {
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
    let _ = MIN_SEARCH_ANGLES;
    Some(drive)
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

/// Validates a parsed file; `check_default_method` = false leaves out whether the scenario's
/// default method can run it (`formation rigidity` wants the verdict regardless).
pub(super) fn validate(file: &ScenarioFile, check_default_method: bool) -> Result<ValidParts, Vec<Issue>> {
    let mut c = Check { issues: Vec::new() };
    let meta = &file.scenario;
    if meta.name.is_empty()
        || !meta.name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
    {
        c.add(
            "scenario.name",
            format!("\"{}\" is not a usable name", meta.name),
            "use letters, digits, '-' and '_' only",
        );
    }
    let default_method = parse_method(&meta.method);
    if default_method.is_none() {
        c.add(
            "scenario.method",
            format!("unknown method \"{}\"", meta.method),
            "use \"free\", \"lagrange\", \"penalty\" or \"projection\"",
        );
    }
    // Time.
    let dt_ok = c.positive("time.dt", file.time.dt);
    let tf_ok = c.positive("time.t_final", file.time.t_final);
    if dt_ok && tf_ok && file.time.dt > file.time.t_final {
        c.add(
            "time.dt",
            format!("{} is longer than t_final = {}", file.time.dt, file.time.t_final),
            "make dt ≤ t_final",
        );
    }
    let integrator = parse_integrator(&file.time.integrator);
    if integrator.is_none() {
        c.add(
            "time.integrator",
            format!("unknown integrator \"{}\"", file.time.integrator),
            "use \"euler\", \"heun\", \"rk3\", \"rk4\" or \"dp5\"",
        );
    }
    // Target and field.
    c.finite2("target.position", file.target.position);
    c.positive("target.tolerance", file.target.tolerance);
    let target = v(file.target.position);
    if file.field.terms.is_empty() {
        c.add("field.terms", "no potential terms", "add at least one [[field.terms]] table");
    }
    let terms: Vec<(usize, Term)> = file
        .field
        .terms
        .iter()
        .enumerate()
        .filter_map(|(k, t)| term(&mut c, k, t, target).map(|t| (k, t)))
        .collect();
    let field = Field::new(terms.iter().map(|(_, t)| t.clone()).collect());
    let blocked = |q: Vec2, cl: f64| blocked_by(&terms, q).unwrap_or_else(|| format!("clearance {cl:.3}"));
    if let Some(cl) = field.clearance(target) {
        if cl <= 0.0 {
            c.add(
                "target.position",
                format!("[{}, {}] is not in free space: {}", target.x, target.y, blocked(target, cl)),
                "move the target out of the obstacles and into the workspace",
            );
        }
    }
    let drive = drive(&mut c, &file.drive);
    // Robots.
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
        let m = model(&mut c, &f, &model_name, r.k_p.or(d.k_p), r.k_phi.or(d.k_phi));
        if c.finite2(&format!("{f}.position"), r.position) {
            if let Some(why) = inside_unbuilt_obstacle(&file.field.terms, &terms, v(r.position)) {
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
                            blocked(v(r.position), cl)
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
    // Formation.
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
                if let Some(ch) = rigid::choose(&mut c.issues, &mut warnings, shape, file, &names) {
                    edges.extend(ch.edges.iter().map(|&(i, j, l)| Edge { i, j, length: Schedule::Constant(l) }));
                    shape_points = Some(ch.points);
                }
            }
            (None, false) => {}
        }
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        for (k, e) in fm.edges.iter().enumerate() {
            let f = format!("formation.edges[{k}]");
            let idx: Vec<Option<usize>> =
                e.between.iter().map(|nm| names.iter().position(|x| x == nm)).collect();
            for (s, i) in e.between.iter().zip(&idx) {
                if i.is_none() {
                    c.add(
                        format!("{f}.between"),
                        format!("names robot \"{s}\", which does not exist"),
                        format!("use one of {names:?}"),
                    );
                }
            }
            let sched = schedule(&mut c, &f, e);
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
        rigid::warnings(&mut warnings, r, &names, &start, from_shape);
    }
    // Methods.
    let methods = &file.methods;
    let lagrange = methods.lagrange.as_ref().map(|l| {
        c.positive("methods.lagrange.sigma", l.sigma);
        c.positive("methods.lagrange.beta", l.beta);
        rcond(&mut c, "methods.lagrange.rcond_min", l.rcond_min);
        LagrangeParams { sigma: l.sigma, beta: l.beta, rcond_min: l.rcond_min }
    });
    let penalty = methods.penalty.as_ref().map(|p| PenaltyParams {
        k_s: gains(&mut c, "methods.penalty.k_s", &p.k_s, m, false),
        k_d: gains(&mut c, "methods.penalty.k_d", &p.k_d, m, true),
    });
    let projection = methods.projection.as_ref().map(|p| {
        c.positive("methods.projection.sigma", p.sigma);
        rcond(&mut c, "methods.projection.rcond_min", p.rcond_min);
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
            IndependentCfg::List(list) => Independent::Fixed(fixed_independent(&mut c, list, &names, n, m)),
        };
        ProjectionParams { sigma: p.sigma, independent, rcond_min: p.rcond_min, repick_below }
    });
    if let Some(dm) = default_method.filter(|_| check_default_method) {
        check_method_fits(&mut c, "scenario.method", dm, m, file);
        rigid::check_redundancy(&mut c, "scenario.method", dm, rigidity.as_ref(), &names);
    }
    c.positive("limits.divergence", file.limits.divergence);
    let comm = super::comm::validate(file, &names, &mut c.issues);

    if !c.issues.is_empty() {
        return Err(c.issues);
    }
    let formation = Formation::new(n, edges).map_err(|e| {
        vec![Issue {
            field: "formation.edges".into(),
            problem: e.to_string(),
            fix: "correct the edge list".into(),
        }]
    })?;
    let (Some(drive), Some(integrator), Some(default_method)) = (drive, integrator, default_method) else {
        unreachable_issue()?
    };
    let problem = Problem::new(robots, field, drive, formation, target).map_err(|e| {
        vec![Issue { field: "robots".into(), problem: e.to_string(), fix: "correct the robots".into() }]
    })?;
    let sim = SimConfig {
        t0: 0.0,
        dt: file.time.dt,
        t_final: file.time.t_final,
        integrator,
        divergence_limit: file.limits.divergence,
        target_tolerance: file.target.tolerance,
    };
    Ok(ValidParts {
        problem,
        init,
        sim,
        default_method,
        lagrange,
        penalty,
        projection,
        names,
        warnings,
        rigidity,
        edges_from_shape: from_shape,
        comm,
    })
}

fn unreachable_issue<T>() -> Result<T, Vec<Issue>> {
    Err(vec![Issue {
        field: "(scenario)".into(),
        problem: "internal: a value failed validation without an issue".into(),
        fix: "report this".into(),
    }])
}

/// Checks that a method can run this scenario (also used for `--method`).
pub(super) fn check_method_fits(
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
        if model != "point_dynamic" {
            c_issues.issue(
                format!("robots[{k}].model"),
                format!("{} needs point_dynamic robots, robot {} is {model}", kind.name(), r.name),
                "use model = \"point_dynamic\", or method \"free\"",
            );
        }
    }
}

/// Something that collects issues.
pub(super) trait IssueSink {
    fn issue(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>);
}

impl IssueSink for Check {
    fn issue(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) {
        self.add(field, problem, fix)
    }
}

impl IssueSink for Vec<Issue> {
    fn issue(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) {
        self.push(Issue { field: field.into(), problem: problem.into(), fix: fix.into() })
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

/// What validation produces.
pub(super) struct ValidParts {
    pub problem: Problem,
    pub init: Vec<RobotInit>,
    pub sim: SimConfig,
    pub default_method: MethodKind,
    pub lagrange: Option<LagrangeParams>,
    pub penalty: Option<PenaltyParams>,
    pub projection: Option<ProjectionParams>,
    pub names: Vec<String>,
    pub warnings: Vec<Issue>,
    pub rigidity: Option<RigidityReport>,
    pub edges_from_shape: bool,
    pub comm: super::comm::Comm,
}

impl From<ValidParts> for Scenario {
    fn from(p: ValidParts) -> Self {
        Scenario {
            path: Default::default(),
            file: None,
            hash: 0,
            problem: p.problem,
            init: p.init,
            sim: p.sim,
            default_method: p.default_method,
            lagrange: p.lagrange,
            penalty: p.penalty,
            projection: p.projection,
            names: p.names,
            warnings: p.warnings,
            rigidity: p.rigidity,
            edges_from_shape: p.edges_from_shape,
            comm: p.comm,
        }
    }
}
