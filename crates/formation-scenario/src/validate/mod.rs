//! Validation: the raw file becomes a typed, checked [`Scenario`], or a list of issues each
//! naming the field, what is wrong and what would fix it. One function per table, called in the
//! file's order by [`validate`]; cross-table checks (robots and target in free space, the start
//! against the constraints, the method against the robots) sit with the later table.

mod field;
mod formation;
mod methods;
mod motion;
mod payload;
mod robots;

use formation_core::field::FieldError;
use formation_core::formation::Formation;
use formation_core::grid::TimeGrid;
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;
use formation_core::problem::Problem;
use formation_core::sim::SimConfig;
use formation_core::Vec2;

use super::schema::*;
use super::{Issue, Scenario};

pub(crate) use methods::check_method_fits;

/// Collects issues while building.
pub(super) struct Check {
    pub(super) issues: Vec<Issue>,
}

impl Check {
    pub(super) fn add(
        &mut self,
        field: impl Into<String>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) {
        self.issues.push(Issue { field: field.into(), problem: problem.into(), fix: fix.into() });
    }

    pub(super) fn positive(&mut self, field: &str, v: f64) -> bool {
        let ok = v.is_finite() && v > 0.0;
        if !ok {
            self.add(field, format!("{v} is not a positive number"), "give a finite value > 0");
        }
        ok
    }

    pub(super) fn non_negative(&mut self, field: &str, v: f64) -> bool {
        let ok = v.is_finite() && v >= 0.0;
        if !ok {
            self.add(field, format!("{v} is negative or not finite"), "give a finite value ≥ 0");
        }
        ok
    }

    pub(super) fn finite2(&mut self, field: &str, v: [f64; 2]) -> bool {
        let ok = v.iter().all(|c| c.is_finite());
        if !ok {
            self.add(field, format!("{v:?} is not a finite point"), "give two finite numbers [x, y]");
        }
        ok
    }

    /// Reports a term's or the drive's error on `field`, with the fix for its kind.
    pub(super) fn field_error(&mut self, field: &str, e: &FieldError) {
        let fix = match e {
            FieldError::NonFinite { .. } => "give a finite number".to_string(),
            FieldError::NonPositive { .. } => "give a value > 0".to_string(),
            FieldError::NegativeGain { name, zero_means, .. } => {
                format!("give {name} ≥ 0 ({name} = 0 is {zero_means})")
            }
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
            FieldError::Motion { what, .. } => {
                format!("give the {what} finite numbers and waypoint times that increase strictly")
            }
        };
        self.add(field, e.to_string(), fix);
    }
}

pub(super) fn v(a: [f64; 2]) -> Vec2 {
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

/// Validates a parsed file; `check_default_method` = false leaves out whether the scenario's
/// default method can run it (`formation rigidity` wants the verdict regardless).
/// The scenario's `path`, `hash` and `file` are left for the caller.
pub(super) fn validate(file: &ScenarioFile, check_default_method: bool) -> Result<Scenario, Vec<Issue>> {
    let mut c = Check { issues: Vec::new() };
    let default_method = scenario(&mut c, &file.scenario);
    let integrator = time(&mut c, &file.time, &file.limits);
    let target = field::target(&mut c, &file.target);
    let (terms, built) = field::field(&mut c, &file.field, &target);
    let drive = field::drive(&mut c, &file.drive, built.has_velocity_term());
    let robots = robots::robots(&mut c, file, &terms, &built);
    let edges = formation::formation(&mut c, file, &robots.names, &robots.init);
    let motion_kinks: Vec<f64> = target.kinks().chain(built.kinks()).collect();
    let moves = !target.is_fixed() || built.moves();
    let grid = if moves { step_grid(&file.time, &file.limits, &edges.edges, motion_kinks) } else { None };
    if let Some(grid) = grid {
        motion::check_along(&mut c, &target, &field::target_field(&target), &terms, grid);
    }
    let (n, m) = (file.robots.len(), edges.edges.len());
    let asked = default_method.filter(|_| check_default_method);
    let methods = methods::methods(&mut c, file, &robots.names, n, m, asked, edges.rigidity.as_ref());
    limits(&mut c, &file.limits);
    let payload = payload::payload(&mut c, file, &robots.names);
    let comm = crate::comm::validate(file, &robots.names, &mut c.issues);

    if !c.issues.is_empty() {
        return Err(c.issues);
    }
    let formation = Formation::new(n, edges.edges).map_err(|e| {
        vec![Issue {
            field: "formation.edges".into(),
            problem: e.to_string(),
            fix: "correct the edge list".into(),
        }]
    })?;
    let (Some(drive), Some(integrator), Some(default_method)) = (drive, integrator, default_method) else {
        unreachable_issue()?
    };
    let problem = Problem::new(robots.robots, built, drive, formation, target).map_err(|e| {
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
    Ok(Scenario {
        path: Default::default(),
        file: None,
        hash: 0,
        problem,
        init: robots.init,
        sim,
        default_method,
        lagrange: methods.lagrange,
        penalty: methods.penalty,
        projection: methods.projection,
        names: robots.names,
        warnings: edges.warnings,
        rigidity: edges.rigidity,
        edges_from_shape: edges.from_shape,
        comm,
        payload,
    })
}

/// `[scenario]`: a usable name and a known default method.
fn scenario(c: &mut Check, meta: &Meta) -> Option<MethodKind> {
    if let Some(problem) = crate::names::name_problem(&meta.name) {
        c.add("scenario.name", problem, crate::names::NAME_FIX);
    }
    let default_method = parse_method(&meta.method);
    if default_method.is_none() {
        c.add(
            "scenario.method",
            format!("unknown method \"{}\"", meta.method),
            "use \"free\", \"lagrange\", \"penalty\" or \"projection\"",
        );
    }
    default_method
}

/// `[time]`: positive step and span, the step within the span and the step count within
/// `[limits] max_steps`, a known integrator.
fn time(c: &mut Check, t: &TimeCfg, limits: &LimitsCfg) -> Option<Integrator> {
    let dt_ok = c.positive("time.dt", t.dt);
    let tf_ok = c.positive("time.t_final", t.t_final);
    if dt_ok && tf_ok {
        let steps = t.t_final / t.dt;
        let max = limits.max_steps;
        if steps > max as f64 {
            c.add(
                "time.dt",
                format!("t_final / dt = {steps:.3e} steps, more than limits.max_steps = {max}"),
                "raise dt or lower t_final, or raise [limits] max_steps if you mean it",
            );
        }
    }
    if dt_ok && tf_ok && t.dt > t.t_final {
        c.add("time.dt", format!("{} is longer than t_final = {}", t.dt, t.t_final), "make dt ≤ t_final");
    }
    let integrator = parse_integrator(&t.integrator);
    if integrator.is_none() {
        c.add(
            "time.integrator",
            format!("unknown integrator \"{}\"", t.integrator),
            "use \"euler\", \"heun\", \"rk3\", \"rk4\" or \"dp5\"",
        );
    }
    integrator
}

/// The step times of the run the file describes (its kinks included), if `[time]` is valid
/// (a step count beyond `[limits] max_steps` is refused by [`time`], and never built here).
fn step_grid(
    t: &TimeCfg,
    limits: &LimitsCfg,
    edges: &[formation_core::formation::Edge],
    mut kinks: Vec<f64>,
) -> Option<TimeGrid> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(t.dt) && ok(t.t_final) && t.dt <= t.t_final && t.t_final / t.dt <= limits.max_steps as f64) {
        return None;
    }
    kinks.extend(edges.iter().flat_map(|e| e.length.kinks().iter().map(|k| k.0)));
    Some(TimeGrid::new(0.0, t.dt, t.t_final, &kinks))
}

/// `[limits]`: a positive divergence limit.
fn limits(c: &mut Check, l: &LimitsCfg) {
    c.positive("limits.divergence", l.divergence);
}

fn unreachable_issue<T>() -> Result<T, Vec<Issue>> {
    Err(vec![Issue {
        field: "(scenario)".into(),
        problem: "internal: a value failed validation without an issue".into(),
        fix: "report this".into(),
    }])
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

#[cfg(test)]
mod tests {
    use super::*;

    /// What the fix of each kind of [`FieldError`] must talk about. Exhaustive: a new variant
    /// does not compile here until its fix is named (and `field_error` gives it one).
    fn expected(e: &FieldError) -> &'static str {
        match e {
            FieldError::NonFinite { .. } => "finite",
            FieldError::NonPositive { .. } => "> 0",
            FieldError::NegativeGain { .. } => "alpha_v = 0 is the pure position well",
            FieldError::Discontinuous { .. } => "allow_discontinuity",
            FieldError::InvalidObstacle { .. } => "radius > 0",
            FieldError::ObstacleOutsideWorkspace { .. } => "(4.10)",
            FieldError::ObstaclesOverlap { .. } => "(4.11)",
            FieldError::TargetOutsideWorkspace { .. } => "inside the workspace",
            FieldError::TargetInObstacle { .. } => "out of obstacles[2]",
            FieldError::TooFewAngles { .. } => "at least 3 angles",
            FieldError::Motion { .. } => "increase strictly",
        }
    }

    #[test]
    fn every_field_error_gets_its_own_fix() {
        let all = [
            FieldError::NonFinite { name: "xi", value: f64::NAN },
            FieldError::NonPositive { name: "xi", value: -1.0 },
            FieldError::NegativeGain { name: "alpha_v", value: -0.5, zero_means: "the pure position well" },
            FieldError::Discontinuous { xi: 3.0, k: 1.5 },
            FieldError::InvalidObstacle { index: 0, center: [0.0, 0.0], radius: -1.0 },
            FieldError::ObstacleOutsideWorkspace { index: 1, reach: 7.0, workspace_radius: 6.0 },
            FieldError::ObstaclesOverlap { a: 0, b: 1, distance: 1.0, radii_sum: 2.0 },
            FieldError::TargetOutsideWorkspace { target: [9.0, 0.0], distance: 9.0, workspace_radius: 6.0 },
            FieldError::TargetInObstacle { index: 2, target: [0.0, 0.0], clearance: -0.5 },
            FieldError::TooFewAngles { value: 2, min: 3 },
            FieldError::Motion {
                what: "target".into(),
                source: formation_core::motion::MotionError::TimeOrder { index: 1, t: 0.0, previous: 1.0 },
            },
        ];
        let mut fixes = Vec::new();
        for e in &all {
            let mut c = Check { issues: Vec::new() };
            c.field_error("field.terms[0]", e);
            let issue = &c.issues[0];
            assert_eq!(issue.problem, e.to_string());
            assert!(issue.fix.contains(expected(e)), "{e:?}: fix {:?} lacks {:?}", issue.fix, expected(e));
            fixes.push(issue.fix.clone());
        }
        fixes.sort();
        fixes.dedup();
        assert_eq!(fixes.len(), all.len(), "two kinds of error share a fix: {fixes:?}");
    }
}
