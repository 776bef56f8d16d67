//! The thesis's case studies as runs: load a scenario from `configs/`, run it in one process
//! (the split form, which the multi-process runtime reproduces bit for bit) and keep its
//! trajectory in memory.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};

use crate::progress::Progress;
use formation_runfiles::Trajectory;
use formation_scenario::{Form, Scenario};

/// The chapter 7 case studies, in order (case k is `CH7[k - 1]`).
pub const CH7: [&str; 4] = ["ch7-case1", "ch7-case2", "ch7-case3", "ch7-case4"];
/// The chapter 5 case studies, in order.
pub const CH5: [&str; 6] = ["ch5-case1", "ch5-case2", "ch5-case3", "ch5-case4", "ch5-case5", "ch5-case6"];
/// The three constrained methods, in the thesis's order I, II, III.
pub const METHODS: [MethodKind; 3] = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection];

/// The thesis's numeral of a method: I, II, III (free groups: "free").
pub fn numeral(kind: MethodKind) -> &'static str {
    match kind {
        MethodKind::Lagrange => "I",
        MethodKind::Penalty => "II",
        MethodKind::Projection => "III",
        MethodKind::Free => "free",
    }
}

/// "Method I (Lagrange)" and so on.
pub fn label(kind: MethodKind) -> String {
    match kind {
        MethodKind::Lagrange => "Method I (Lagrange)".into(),
        MethodKind::Penalty => "Method II (penalty)".into(),
        MethodKind::Projection => "Method III (projection)".into(),
        MethodKind::Free => "free group".into(),
    }
}

/// Index into [`METHODS`] (and the thesis's tables' columns).
pub fn column(kind: MethodKind) -> Option<usize> {
    METHODS.iter().position(|&k| k == kind)
}

/// `<configs>/<name>.toml`.
pub fn config_path(configs: &Path, name: &str) -> PathBuf {
    configs.join(format!("{name}.toml"))
}

/// Loads `<configs>/<name>.toml`.
pub fn load(configs: &Path, name: &str) -> Result<Scenario> {
    let path = config_path(configs, name);
    Ok(Scenario::load(&path)?)
}

/// One run of a scenario under one method.
#[derive(Debug, Clone)]
pub struct CaseRun {
    /// Scenario name.
    pub name: String,
    /// Method.
    pub kind: MethodKind,
    /// Metrics, steps, failure.
    pub outcome: Outcome,
    /// Every sample (empty unless recorded).
    pub trajectory: Trajectory,
    /// Wall time of the integration (and the recording, if any).
    pub wall: Duration,
    /// The scenario's target.
    pub target: [f64; 2],
}

impl CaseRun {
    /// One-line description of how the run ended: "completed" or "stopped at t = … s: …".
    pub fn ending(&self) -> String {
        match &self.outcome.error {
            None => "completed".into(),
            Some(e) => format!("stopped at t = {:.3} s: {}", e.t, e.cause),
        }
    }
}

/// Runs `sc` under `kind`; with `record`, keeps every sample as a [`Trajectory`].
pub fn run(sc: &Scenario, kind: MethodKind, record: bool) -> Result<CaseRun> {
    run_observed(sc, kind, record, Progress::hidden())
}

/// [`run`], reporting its progress (shown on runs longer than a second).
pub fn run_observed(
    sc: &Scenario,
    kind: MethodKind,
    record: bool,
    mut progress: Progress,
) -> Result<CaseRun> {
    let method = sc.build_method(kind, Form::Split)?;
    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim)
        .map_err(|e| anyhow::anyhow!("{}: cannot start {}: {e}", sc.name(), kind.name()))?;
    let n = sc.problem.n();
    let mut tr = Trajectory {
        names: sc.names.clone(),
        pos: vec![Vec::new(); n],
        vel: vec![Vec::new(); n],
        heading: if sc.problem.has_headings() { vec![Vec::new(); n] } else { Vec::new() },
        ..Trajectory::default()
    };
    let start = Clock::now();
    let outcome = sim.run(|rec| {
        if record {
            tr.t.push(rec.sample.t);
            for (r, k) in rec.robots.iter().enumerate() {
                tr.pos[r].push([k.position.x, k.position.y]);
                tr.vel[r].push([k.velocity.x, k.velocity.y]);
            }
            tr.formation_error.push(rec.sample.formation_error);
            tr.rcond.push(rec.sample.rcond);
            for (h, k) in tr.heading.iter_mut().zip(rec.robots) {
                h.push(k.heading.unwrap_or(f64::NAN));
            }
            if !sc.problem.target.is_fixed() {
                let q = sc.problem.target.position(formation_core::Instant::at(rec.sample.t));
                tr.target.push([q.x, q.y]);
                tr.tracking_error.push(rec.sample.centroid_distance);
            }
        }
        progress.update(rec.step as u64, rec.sample.t);
    });
    let wall = start.elapsed();
    progress.finish();
    let t0 = sc.problem.target.start();
    let target = [t0.x, t0.y];
    Ok(CaseRun { name: sc.name().to_string(), kind, outcome, trajectory: tr, wall, target })
}

/// The median wall time of `reps` unrecorded runs (at least one).
pub fn median_time(sc: &Scenario, kind: MethodKind, reps: usize) -> Result<Duration> {
    let mut times = Vec::with_capacity(reps.max(1));
    for _ in 0..reps.max(1) {
        times.push(
            run(sc, kind, false).with_context(|| format!("timing {} {}", sc.name(), kind.name()))?.wall,
        );
    }
    times.sort();
    Ok(times[times.len() / 2])
}

/// The chapter 7 case number of a scenario name (`ch7-case3` → 3).
pub fn ch7_case(name: &str) -> Option<u8> {
    name.strip_prefix("ch7-case").and_then(|s| s.parse().ok())
}
