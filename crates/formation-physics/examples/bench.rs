//! Cost of one physics step against the planner's step (Method I, split form, DP5) for 3, 10
//! and 100 robots carrying one payload: chapter 7 case 1's triangle, team10-v's V and
//! team100-grid's 10 × 10 grid under the convex hull of their start positions.
//!
//! `cargo run --release -p formation-physics --example bench`

use std::path::Path;
use std::time::{Duration, Instant as Clock};

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;
use formation_core::time::Instant;
use formation_core::Vec2;
use formation_physics::{JointModel, World, WorldSpec};
use formation_scenario::{Form, Scenario};

/// `configs/<name>` with a `[payload]` (the hull of the starts, every robot pinned where it
/// stands) appended, unless it has one.
fn with_payload(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name);
    let mut text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if !text.contains("[payload]") {
        let sc = Scenario::from_str(&text, &path).unwrap_or_else(|e| panic!("{e}"));
        text.push_str(&format!("\n[payload]\nmass = {}\n", 0.1 * sc.names.len() as f64));
        for n in &sc.names {
            text.push_str(&format!("\n[[payload.attach]]\nrobot = \"{n}\"\n"));
        }
    }
    Scenario::from_str(&text, &path).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean wall time of one world step (drive forces computed outside the timing).
fn physics(sc: &Scenario, joints: JointModel, steps: usize) -> Duration {
    let mut spec = WorldSpec::from_scenario(sc).unwrap_or_else(|e| panic!("{e}"));
    spec.solver.joints = joints;
    let mut w = World::new(&spec).unwrap_or_else(|e| panic!("{e}"));
    let mut f = vec![Vec2::zeros(); sc.problem.n()];
    let mut spent = Duration::ZERO;
    for _ in 0..steps {
        let t = w.time();
        for (fk, s) in f.iter_mut().zip(w.robots()) {
            *fk = sc.problem.command(s.position, s.velocity, Instant::at(t));
        }
        let start = Clock::now();
        w.step(&f).unwrap_or_else(|e| panic!("{e}"));
        spent += start.elapsed();
    }
    spent / steps as u32
}

/// Mean wall time of one Method I DP5 step.
fn planner(sc: &Scenario, steps: usize) -> Duration {
    let method = sc.build_method(MethodKind::Lagrange, Form::Split).unwrap_or_else(|e| panic!("{e}"));
    let mut sim =
        Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim).unwrap_or_else(|e| panic!("{e}"));
    let start = Clock::now();
    for _ in 0..steps {
        sim.advance().unwrap_or_else(|e| panic!("{e}"));
    }
    start.elapsed() / steps as u32
}

fn main() {
    println!(
        "rapier2d build: {}; substeps and iterations of each file's [payload.solver] (default 4 × 1)",
        formation_physics::PRECISION
    );
    println!("\n| robots | scenario | physics, impulse (µs/step) | per robot | physics, multibody (µs/step) | per robot | Method I DP5 (µs/step) | per robot |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, steps) in
        [("ch7-case1-payload.toml", 4000), ("team10-v.toml", 2000), ("team100-grid.toml", 300)]
    {
        let sc = with_payload(name);
        let n = sc.problem.n() as f64;
        // A warm-up run of each, then the measured one.
        let _ = (physics(&sc, JointModel::Impulse, steps / 10), planner(&sc, steps / 10));
        let imp = physics(&sc, JointModel::Impulse, steps).as_secs_f64() * 1e6;
        let mb = physics(&sc, JointModel::Multibody, steps).as_secs_f64() * 1e6;
        let pl = planner(&sc, steps).as_secs_f64() * 1e6;
        println!(
            "| {n} | {name} | {imp:.1} | {:.2} | {mb:.1} | {:.2} | {pl:.1} | {:.2} |",
            imp / n,
            mb / n,
            pl / n
        );
    }
}
