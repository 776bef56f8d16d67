//! Parameter sweeps: Method II's stiffness K_s and Method III's Baumgarte gain σ (thesis
//! Figs. 7-3, 7-4, 7-8, 7-9, 7-12, 7-14).

use anyhow::{Context, Result};
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;
use formation_core::metrics::Metrics;
use formation_core::sim::SimError;
use formation_core::Instant;

use super::cases;
use formation_scenario::Scenario;

/// Which parameter is swept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// Method II's spring stiffness K_s (every constraint alike).
    Ks,
    /// Method III's Baumgarte gain σ.
    Sigma,
}

impl Param {
    /// The method the parameter belongs to.
    pub fn method(self) -> MethodKind {
        match self {
            Param::Ks => MethodKind::Penalty,
            Param::Sigma => MethodKind::Projection,
        }
    }

    /// Symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            Param::Ks => "K_s",
            Param::Sigma => "σ",
        }
    }

    /// Axis label with units (K_s multiplies C [m²] times ∂C/∂q [m] into a force).
    pub fn axis_label(self) -> &'static str {
        match self {
            Param::Ks => "spring stiffness K_s [N/m³]",
            Param::Sigma => "Baumgarte gain σ [1/s]",
        }
    }

    /// Short file-name tag.
    pub fn tag(self) -> &'static str {
        match self {
            Param::Ks => "ks",
            Param::Sigma => "sigma",
        }
    }

    /// The values swept: K_s from 10 through 10⁴ and on until the explicit integrator breaks
    /// (the sweep stops at the first run that fails beyond 10⁴); σ from 1 to 1000.
    pub fn grid(self) -> &'static [f64] {
        match self {
            Param::Ks => &[
                10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 1.5e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5, 5e5,
                1e6,
            ],
            Param::Sigma => &[1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 70.0, 100.0, 200.0, 500.0, 1000.0],
        }
    }

    /// A shorter grid for `--quick`.
    pub fn quick_grid(self) -> &'static [f64] {
        match self {
            Param::Ks => &[10.0, 100.0, 1e3, 1.5e3, 1e4, 1e5, 1e6],
            Param::Sigma => &[1.0, 10.0, 100.0, 1000.0],
        }
    }

    /// The values whose formation error against time is kept for the figures.
    pub fn shown(self) -> &'static [f64] {
        match self {
            Param::Ks => &[10.0, 100.0, 1e3, 1e4],
            Param::Sigma => &[1.0, 10.0, 100.0, 1000.0],
        }
    }
}

/// `sc` with the parameter set to `value`.
pub fn with_param(sc: &Scenario, param: Param, value: f64) -> Result<Scenario> {
    let name = sc.name().to_string();
    let mut sc = sc.clone();
    let m = sc.problem.formation.len();
    match param {
        Param::Ks => {
            let p = sc.penalty.as_mut().with_context(|| format!("{name} has no [methods.penalty]"))?;
            p.k_s = vec![value; m];
        }
        Param::Sigma => {
            let p = sc.projection.as_mut().with_context(|| format!("{name} has no [methods.projection]"))?;
            p.sigma = value;
        }
    }
    Ok(sc)
}

/// One run of a sweep.
#[derive(Debug, Clone)]
pub struct Point {
    /// Parameter value.
    pub value: f64,
    /// Metrics of the run (up to its failure, if any).
    pub metrics: Metrics,
    /// The failure, if the run stopped early.
    pub error: Option<SimError>,
    /// (t, formation error) of every sample, for the values in [`Param::shown`].
    pub series: Option<(Vec<f64>, Vec<f64>)>,
}

/// A sweep of one parameter over one scenario.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Scenario name.
    pub case: String,
    /// Parameter.
    pub param: Param,
    /// Runs in increasing parameter order.
    pub points: Vec<Point>,
    /// Step size and integrator of the runs.
    pub h: f64,
    /// Integrator of the runs.
    pub integrator: Integrator,
    /// Mass and damping k of the first robot.
    pub mass: f64,
    /// Damping k of the first robot.
    pub damping: f64,
    /// The side of the triangle at the end, if the formation ends an equilateral triangle.
    pub side: Option<f64>,
}

impl Sweep {
    /// The point of the smallest `stat` among completed runs with `value ≤ max`.
    pub fn best(&self, max: f64, stat: impl Fn(&Metrics) -> f64) -> Option<&Point> {
        self.points
            .iter()
            .filter(|p| p.value <= max * (1.0 + 1e-12) && p.error.is_none())
            .min_by(|a, b| stat(&a.metrics).total_cmp(&stat(&b.metrics)))
    }
}

/// Runs `param` over `grid` on `sc`. A K_s sweep stops after the first failing run beyond 10⁴.
/// `progress` is called with each value before its run.
pub fn run(sc: &Scenario, param: Param, grid: &[f64], mut progress: impl FnMut(f64)) -> Result<Sweep> {
    let mut points = Vec::with_capacity(grid.len());
    for &value in grid {
        progress(value);
        let variant = with_param(sc, param, value)?;
        let keep = param.shown().contains(&value);
        let r = cases::run(&variant, param.method(), keep)?;
        let failed = r.outcome.error.is_some();
        points.push(Point {
            value,
            metrics: r.outcome.metrics,
            error: r.outcome.error,
            series: keep.then_some((r.trajectory.t, r.trajectory.formation_error)),
        });
        if failed && param == Param::Ks && value > 1e4 {
            break;
        }
    }
    let robot = sc.problem.robots.first().context("a scenario without robots")?;
    Ok(Sweep {
        case: sc.name().to_string(),
        param,
        points,
        h: sc.sim.dt,
        integrator: sc.sim.integrator,
        mass: robot.mass,
        damping: robot.damping,
        side: equilateral_side(sc),
    })
}

/// The common length of the three edges of a three-robot formation at the end of the run, if
/// they are equal (an equilateral triangle).
pub fn equilateral_side(sc: &Scenario) -> Option<f64> {
    let f = &sc.problem.formation;
    if sc.problem.n() != 3 || f.len() != 3 {
        return None;
    }
    let end = Instant::at(sc.sim.t_final);
    let c: Vec<f64> = f.edges().iter().map(|e| e.length.eval(end).c).collect();
    (c.iter().all(|x| (x - c[0]).abs() <= 1e-12 * c[0].abs())).then_some(c[0])
}
