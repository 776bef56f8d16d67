//! `summary.json` is one type: what `formation run` writes reads back to the same value.

use std::path::Path;
use std::time::Duration;

use formation_core::method::MethodKind;
use formation_core::sim::Simulation;
use formation_runfiles::{ChoiceSummary, RunForm, RunStatus, Summary};
use formation_scenario::{Form, Scenario};

fn config(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name)
}

#[test]
fn a_summary_round_trips_through_json() {
    let dir = tempfile::tempdir().unwrap();
    for (file, kind) in [("ch7-case2.toml", MethodKind::Projection), ("ch5-case1.toml", MethodKind::Free)] {
        let mut sc = Scenario::load(&config(file)).unwrap();
        sc.sim.t_final = 0.05;
        let method = sc.build_method(kind, Form::Split).unwrap();
        let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim).unwrap();
        let outcome = sim.run(|_| {});
        let mut s =
            Summary::new(&sc, kind, RunForm::Split, &outcome, Duration::from_millis(3), Path::new("t.csv"));
        s.choice = sim.method().repicks().map(|r| ChoiceSummary::new(r, &sc.names));
        assert_eq!(s.status, RunStatus::Completed);
        s.write(dir.path()).unwrap();
        let back = Summary::read(dir.path()).unwrap();
        let (a, b) = (serde_json::to_value(&s).unwrap(), serde_json::to_value(&back).unwrap());
        assert_eq!(a, b, "{file}");
        assert_eq!(back.metrics, outcome.metrics);
        assert!(!dir.path().join(".summary.json.tmp").exists());
    }
}

#[test]
fn reading_a_missing_or_foreign_summary_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let e = format!("{:#}", Summary::read(dir.path()).unwrap_err());
    assert!(e.contains("summary.json"), "{e}");
    std::fs::write(dir.path().join("summary.json"), "{\"status\": 3}").unwrap();
    let e = format!("{:#}", Summary::read(dir.path()).unwrap_err());
    assert!(e.contains("summary.json") && e.contains("not a summary"), "{e}");
}
