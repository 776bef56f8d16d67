//! Every robot on its own clock (`--clock sampled`): same seed, same bytes; convergence to the
//! lock-step solution as the periods go to zero, with its measured order; staleness and its
//! safe action; a robot that dies; bad `[control]` and `[network]` values refused naming the
//! field and the fix.

use std::path::{Path, PathBuf};
use std::process::Command;

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;
use formation_sampled::sampled;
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
        .args(["run", "--clock", "sampled", "--quiet", "--replace", "--method", method, "--out"])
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

#[test]
fn stale_data_brake_the_robot_and_it_resumes_when_fresh_data_return() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = variant(
        dir.path(),
        "stale",
        r#"
[control]
period = 0.002

[network]
max_age = 0.1
links = [
  { from = "A", to = "B", outages = [[2.0, 3.0]] },
  { from = "coordinator", to = "A", outages = [[2.0, 3.0]] },
]
"#,
    );
    // Method II: B loses A's data; Method I: A loses the coordinator's.
    for (method, who) in [("penalty", 1usize), ("lagrange", 0)] {
        let out = dir.path().join(method);
        let o = run_sampled(&path, method, &out, &[]);
        assert!(o.status.success(), "{method}: {}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(s["status"], "completed", "{method}");
        let robots = s["comm"]["robots"].as_array().expect("robots");
        for (k, r) in robots.iter().enumerate() {
            let stale = r["stale_s"].as_f64().expect("stale_s");
            if k == who {
                // Stale from 2.0 + max_age to the first instant after 3.0 at which data arrive.
                assert!((stale - 0.9).abs() < 0.01, "{method}: robot {k} stale {stale} s");
                assert_eq!(r["stale_episodes"], 1, "{method}");
            } else {
                assert_eq!(stale, 0.0, "{method}: robot {k} was never stale");
            }
        }
        let events = s["comm"]["events"].as_array().expect("events");
        let says = |w: &str| events.iter().any(|e| e["what"].as_str().is_some_and(|t| t.contains(w)));
        assert!(says("stale:") && says("braking") && says("resuming"), "{method}: {events:?}");
        let name = ["A", "B"][who];
        assert!(events.iter().all(|e| e["who"] == name || e["who"] == "coordinator"), "{method}: {events:?}");
    }
}

#[test]
fn a_robot_that_dies_makes_the_others_come_to_rest_and_the_run_fails_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = variant(
        dir.path(),
        "dead",
        r#"
[control]
period = 0.002
robots = [{ name = "C", dies_at = 2.0 }]

[network]
max_age = 0.05
"#,
    );
    for method in ["penalty", "lagrange", "projection"] {
        let out = dir.path().join(method);
        let o = run_sampled(&path, method, &out, &[]);
        assert_eq!(o.status.code(), Some(4), "{method}: {}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("robot C stopped sending"), "{method}: {err}");
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(s["status"], "failed");
        assert_eq!(s["error"]["robot"], "C");
        let cause = s["error"]["cause"].as_str().expect("cause");
        assert!(cause.contains("came to rest"), "{method}: {cause}");
        let ended = s["error"]["t"].as_f64().expect("t");
        assert!(ended > 2.1 && ended < 2.1 + 10.0 / 2.0, "{method}: ended at {ended}");
        // The survivors' last rows: at rest.
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
        let head: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
        let last: Vec<f64> =
            csv.lines().last().expect("rows").split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect();
        for r in ["A", "B"] {
            let vx = last[head.iter().position(|h| *h == format!("{r}.vx")).expect("vx")];
            let vy = last[head.iter().position(|h| *h == format!("{r}.vy")).expect("vy")];
            assert!(vx.hypot(vy) < 1e-3, "{method}: {r} still moving at {}", vx.hypot(vy));
        }
    }
}

#[test]
fn bad_timing_and_network_values_are_refused_naming_the_field_and_the_fix() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (extra, field, fix) in [
        ("[control]\nperiod = 0.0", "control.period", "period > 0"),
        ("[control]\nperiod = -0.01", "control.period", "period > 0"),
        ("[control]\nperiod = 0.0005", "control.period", "≥ 0.001"),
        ("[control]\nrobots = [{ name = \"B\", period = 0.0002 }]", "control.robots[0].period", "≥ 0.001"),
        ("[control]\ncoordinator = { period = 0.0 }", "control.coordinator.period", "period > 0"),
        ("[network]\nloss = 1.0", "network.loss", "< 1"),
        ("[network]\nloss = -0.1", "network.loss", "≥ 0"),
        ("[network]\nlinks = [{ from = \"A\", to = \"B\", loss = 1.5 }]", "network.links[0].loss", "< 1"),
        ("[network]\ndelay = -0.01", "network.delay", "delay ≥ 0"),
        (
            "[network]\nlinks = [{ from = \"A\", to = \"C\", delay = -1.0 }]",
            "network.links[0].delay",
            "delay ≥ 0",
        ),
        ("[network]\njitter = -0.01", "network.jitter", "jitter ≥ 0"),
        ("[control]\nperiod = 0.01\n[network]\nmax_age = 0.01", "network.max_age", "max_age > 0.01"),
        ("[control]\nperiod = 0.01\n[network]\nmax_age = 0.005", "network.max_age", "max_age > 0.01"),
    ] {
        let path = variant(dir.path(), "bad", extra);
        let e = match Scenario::load(&path) {
            Ok(_) => panic!("{extra}: accepted"),
            Err(e) => e,
        };
        let issue = e.issues.iter().find(|i| i.field == field).unwrap_or_else(|| panic!("{extra}: {e}"));
        assert!(issue.fix.contains(fix), "{extra}: fix \"{}\" does not say \"{fix}\"", issue.fix);
        // The message a user sees names the field and the fix.
        let text = e.to_string();
        assert!(text.contains(field) && text.contains(&issue.fix), "{extra}: {text}");
    }
}
