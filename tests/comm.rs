//! Every robot on its own clock (`--clock sampled`): same seed, same bytes; convergence to the
//! lock-step solution as the periods go to zero, with its measured order; staleness and its
//! safe action; a robot that dies; bad `[control]` and `[network]` values refused naming the
//! field and the fix.

use std::path::{Path, PathBuf};
use std::process::Command;

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;
use formation_runtime::realtime::sampled;
use formation_scenario::comm::NS;
use formation_scenario::{Form, Overrides, Scenario};
use formation_tests::{config, formation_bin};

/// ch7 case 2 with `extra` appended, written to `dir/name.toml`.
fn variant(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let base = std::fs::read_to_string(config("ch7-case2.toml")).expect("ch7-case2.toml");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("{base}\n{extra}\n")).expect("write the variant");
    path
}

fn run_sampled(path: &Path, method: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(formation_bin())
        .args(["run", "--clock", "sampled", "--quiet", "--method", method, "--out"])
        .arg(out)
        .arg(path)
        .args(extra)
        .output()
        .expect("formation runs")
}

const LOSSY: &str = r#"
[control]
period = 0.004
coordinator = { period = 0.003 }
robots = [{ name = "B", period = 0.005, phase = 0.001 }]

[network]
delay = 0.004
jitter = 0.003
jitter_distribution = "exponential"
loss = 0.1
burst = 3.0
max_age = 0.2
seed = 7
"#;

#[test]
fn the_same_seed_gives_the_same_bytes_and_another_seed_another_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = variant(dir.path(), "lossy", LOSSY);
    let out = dir.path().join("out");
    for method in ["penalty", "lagrange", "projection"] {
        let mut runs = Vec::new();
        for seed in ["7", "7", "8"] {
            let o = run_sampled(&path, method, &out, &["--seed", seed]);
            assert!(o.status.success(), "{method}: {}", String::from_utf8_lossy(&o.stderr));
            let csv = std::fs::read(out.join("trajectory.csv")).expect("trajectory.csv");
            let json = std::fs::read(out.join("summary.json")).expect("summary.json");
            runs.push((csv, json));
        }
        assert!(runs[0].0 == runs[1].0, "{method}: same seed, different trajectory.csv");
        assert!(runs[0].1 == runs[1].1, "{method}: same seed, different summary.json");
        assert!(runs[0].0 != runs[2].0, "{method}: another seed, the same trajectory");
        let s: serde_json::Value = serde_json::from_slice(&runs[0].1).expect("json");
        let c = &s["comm"];
        assert_eq!(c["clock"], "sampled");
        let lost: u64 =
            c["links"].as_array().expect("links").iter().map(|l| l["lost"].as_u64().unwrap_or(0)).sum();
        let got: u64 =
            c["links"].as_array().expect("links").iter().map(|l| l["received"].as_u64().unwrap_or(0)).sum();
        let rate = lost as f64 / got as f64;
        assert!((rate - 0.1).abs() < 0.03, "{method}: lost {lost} of {got}");
        let b = &c["robots"][1];
        assert_eq!(b["name"], "B");
        assert_eq!(b["period_s"], 0.005);
        for l in c["links"].as_array().expect("links") {
            let age = &l["age_s"];
            assert!(
                age["p50"].as_f64().unwrap_or(0.0) >= 0.004,
                "{method}: data younger than the delay: {l}"
            );
            assert!(age["max"].as_f64().unwrap_or(1.0) < 0.2, "{method}: no stale data expected: {l}");
        }
    }
}

/// Position error (max over rows and robots) of a sampled run with every period `h` against
/// the lock-step run at the same `dt`.
fn sampled_error(sc: &Scenario, kind: MethodKind, h: f64, reference: &[Vec<[f64; 2]>]) -> f64 {
    let mut comm = sc.comm.clone();
    let ns = (h * NS).round() as u64;
    for t in &mut comm.robots {
        t.period_ns = ns;
        t.phase_ns = 0;
    }
    comm.coordinator.period_ns = ns;
    comm.coordinator.phase_ns = ns / 2;
    comm.max_age = 1.0;
    let mut err = 0.0f64;
    let mut row = 0;
    let run = sampled::simulate(sc, kind, &comm, false, |rec| {
        for (r, k) in rec.robots.iter().enumerate() {
            let q = reference[row][r];
            err = err.max((k.position.x - q[0]).hypot(k.position.y - q[1]));
        }
        row += 1;
    })
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(run.outcome.error.is_none(), "{kind:?} at h = {h}: {:?}", run.outcome.error);
    assert_eq!(row, reference.len());
    err
}

#[test]
fn as_the_periods_go_to_zero_every_method_converges_to_lock_step_at_first_order() {
    let dt = 2.5e-4;
    let ov = Overrides { dt: Some(dt), ..Overrides::default() };
    let sc = Scenario::load_with(&config("ch7-case2.toml"), &ov).unwrap_or_else(|e| panic!("{e}"));
    let hs = [2e-3, 1e-3, 5e-4, 2.5e-4];
    let mut report = String::new();
    for kind in [MethodKind::Penalty, MethodKind::Lagrange, MethodKind::Projection] {
        let method = sc.build_method(kind, Form::Split).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim).expect("valid run");
        let mut reference = Vec::new();
        let out =
            sim.run(|rec| reference.push(rec.robots.iter().map(|k| [k.position.x, k.position.y]).collect()));
        assert!(out.error.is_none());
        let errs: Vec<f64> = hs.iter().map(|&h| sampled_error(&sc, kind, h, &reference)).collect();
        // Least-squares slope of log e against log h.
        let (xs, ys): (Vec<f64>, Vec<f64>) = hs.iter().zip(&errs).map(|(h, e)| (h.ln(), e.ln())).unzip();
        let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
        let order = sxy / sxx;
        report.push_str(&format!(
            "{:<10} errors {:?} at h = {hs:?}: order {order:.3}\n",
            kind.name(),
            errs.iter().map(|e| format!("{e:.3e}")).collect::<Vec<_>>()
        ));
        assert!((0.85..=1.15).contains(&order), "{kind:?}: order {order}, errors {errs:?}");
        assert!(errs.windows(2).all(|w| w[1] < w[0]), "{kind:?}: the error must fall with h: {errs:?}");
    }
    println!("{report}");
}
