//! The convergence table: chapter 7 cases 1 and 2 carrying a payload, each robot pushed by its
//! drive alone, against Method I (DP5 at 0.1 ms): max position difference and max joint-force
//! difference against step × substeps × payload mass, iterations, impulse against multibody
//! joints, and push = "planned" against "drive" (the internal force), with the cost per step.
//!
//! `cargo run --release -p formation-physics --example convergence [-- --quick]`
//! (`--features f32` for rapier's f32 build).

use std::path::Path;
use std::time::Instant as Clock;

use formation_physics::compare::{compare, reference, Push, Reference, Settings};
use formation_physics::JointModel;
use formation_scenario::Scenario;

const REFERENCE_DT: f64 = 1e-4;

fn row(sc: &Scenario, r: &Reference, s: Settings) {
    let start = Clock::now();
    match compare(sc, r, &s) {
        Ok(c) => {
            let us = start.elapsed().as_secs_f64() * 1e6 / c.steps as f64;
            println!(
                "| {:>6} | {:>2} | {:>2} | {:>7.0e} | {:?} | {:?} | {:>9.2e} | {:>9.2e} | {:>9.2e} | {:>6.2} | {:>9.2e} | {:>9.2e} | {:>9.2e} | {:>5} | {:>6.2} |",
                s.dt,
                s.substeps,
                s.iterations,
                s.payload_mass,
                s.joints,
                s.push,
                c.position,
                c.joint_force,
                c.joint_force_start,
                c.force_scale,
                c.drift,
                c.grasp.internal.rms,
                c.grasp.internal.max,
                c.contacts,
                us
            );
        }
        Err(e) => println!(
            "| {:>6} | {:>2} | {:>2} | {:>7.0e} | {:?} | {:?} | failed: {e} |",
            s.dt, s.substeps, s.iterations, s.payload_mass, s.joints, s.push
        ),
    }
}

fn header(title: &str) {
    println!("\n{title}\n");
    println!("| dt (s) | ss | it | payload (kg) | joints | push | max ‖Δq‖ (m) | max ‖Δf‖, t > 50 ms (N) | max ‖Δf‖, first 50 ms (N) | max ‖Jᵀλ‖ (N) | max drift (m) | f_int RMS (N) | f_int max (N) | contacts | µs/step |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    println!(
        "rapier2d build: {}; reference: Method I, split form, DP5 at {REFERENCE_DT} s",
        formation_physics::PRECISION
    );
    for name in ["ch7-case1-payload.toml", "ch7-case2-payload.toml"] {
        let sc = Scenario::load(&configs.join(name)).unwrap_or_else(|e| panic!("{e}"));
        let start = Clock::now();
        let r = reference(&sc, REFERENCE_DT).unwrap_or_else(|e| panic!("{e}"));
        println!("\n## {name} ({} s; reference in {:.2} s)", sc.sim.t_final, start.elapsed().as_secs_f64());
        let base = Settings {
            dt: 1e-3,
            substeps: 4,
            iterations: 1,
            payload_mass: 1e-3,
            joints: JointModel::Multibody,
            push: Push::Drive,
        };
        let dts: &[f64] = if quick { &[1e-2, 1e-3] } else { &[1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4] };
        let substeps: &[u32] = if quick { &[1, 4] } else { &[1, 4, 16] };
        header("Step × substeps (payload 1 g, 1 iteration, multibody joints, push = drive)");
        for &dt in dts {
            for &ss in substeps {
                row(&sc, &r, Settings { dt, substeps: ss, ..base });
            }
        }
        header("Payload mass (multibody, dt = 0.2 ms, 4 substeps)");
        for m in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5] {
            row(&sc, &r, Settings { payload_mass: m, dt: 2e-4, ..base });
        }
        header("Iterations per substep (multibody, dt = 1 ms, 4 substeps, 1 g)");
        for it in [1, 4] {
            row(&sc, &r, Settings { iterations: it, ..base });
        }
        header("Impulse joints (dt × substeps × payload mass)");
        for &dt in dts {
            for &ss in substeps {
                for m in [1e-1, 1e-3] {
                    row(
                        &sc,
                        &r,
                        Settings { dt, substeps: ss, payload_mass: m, joints: JointModel::Impulse, ..base },
                    );
                }
            }
        }
        header("Push: the drive alone against Method I's full force (internal force), multibody");
        for dt in [1e-3, 2e-4] {
            for push in [Push::Drive, Push::Planned] {
                row(&sc, &r, Settings { push, dt, ..base });
            }
        }
    }
}
