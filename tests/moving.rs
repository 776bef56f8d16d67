//! The scenarios of moving targets, moving obstacles and wheeled robots: every one reaches its
//! target (or says why not) under every method, the moving obstacle never touches the team, the
//! wheel limits are measured, and every one runs under `formation launch` (one process per
//! robot) computing what `formation run` computes.

use std::path::Path;
use std::time::Duration;

use formation_core::method::MethodKind;
use formation_tests::{config, run_to, scenario, serial, simulate};

const CONFIGS: [&str; 6] =
    ["follow-polyline", "follow-polyline-v", "crossing", "unicycle-team", "unicycle-limits", "mixed-team"];
const METHODS: [MethodKind; 3] = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection];

#[test]
fn every_new_config_reaches_its_target_under_every_method() {
    for name in CONFIGS {
        let sc = scenario(&format!("{name}.toml"));
        for kind in METHODS {
            let out = simulate(&sc, kind);
            let m = &out.metrics;
            assert!(out.error.is_none(), "{name} {kind:?}: {:?}", out.error);
            assert!(
                m.target_reached,
                "{name} {kind:?}: centroid {} from the target at the end",
                m.centroid_distance_final
            );
            // Exact formations (I, III) at round-off unless a wheel limit clips; II at its springs.
            let level = match (kind, name) {
                (_, "unicycle-limits") => 1.0,
                (MethodKind::Penalty, _) => 0.05,
                _ => 1e-13,
            };
            assert!(
                m.formation_error_max < level,
                "{name} {kind:?}: formation error {:e}",
                m.formation_error_max
            );
            println!(
                "{name:<18} {:<10}: reached at t = {:.3} s, tracking error max {:.4} final {:.2e}, formation error max {:.2e}{}",
                kind.name(),
                m.target_first_reached_t.unwrap_or(f64::NAN),
                m.tracking_error_max,
                m.centroid_distance_final,
                m.formation_error_max,
                m.clearance_min.map(|c| format!(", clearance min {c:.3}")).unwrap_or_default()
            );
        }
    }
}

#[test]
fn the_moving_obstacle_never_touches_the_team() {
    let sc = scenario("crossing.toml");
    for kind in METHODS {
        let m = simulate(&sc, kind).metrics;
        let c = m.clearance_min.expect("the crossing has an obstacle");
        // The disc's influence (ρ₀ = 1) holds the robots off by about half of it.
        assert!(c > 0.3, "{kind:?}: clearance {c}");
        // It did get in the way: the team arrives later than the 13.2 s it takes without the disc.
        assert!(m.target_first_reached_t.unwrap() > 15.0, "{kind:?}: {:?}", m.target_first_reached_t);
    }
}

#[test]
fn wheel_limits_are_measured_where_they_bind_and_only_there() {
    let limited = scenario("unicycle-limits.toml");
    let free = scenario("unicycle-team.toml");
    for kind in METHODS {
        let m = simulate(&limited, kind).metrics;
        let sat = m.saturation.clone().expect("limits are measured");
        assert!(sat.samples > 100 && sat.first_t.unwrap() < 1.0, "{kind:?}: {sat:?}");
        assert!(
            sat.formation_error_max.unwrap() > 1e-3,
            "{kind:?}: the clipping shows in the formation: {sat:?}"
        );
        assert!(simulate(&free, kind).metrics.saturation.is_none());
    }
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("json")
}

/// How long the launch test runs a config: past its last kink and what it exercises, not to the
/// end (every later step exchanges the same messages). The polylines turn at 20 s and stop at
/// 30 s; the crossing's disc passes at 6 s, the wheel limits clip within the first second, and the
/// other teams have turned onto their paths by then.
fn launch_t_final(file: &Path) -> &'static str {
    if file.file_stem().is_some_and(|s| s.to_string_lossy().contains("polyline") || s == "off-grid") {
        "31"
    } else {
        "10"
    }
}

/// Runs scenario `file` under `kind` with `formation launch` and with `formation run`, both cut
/// to [`launch_t_final`]; returns their output folders (below `work`, named after `tag`).
fn launch_and_run(
    file: &Path,
    tag: &str,
    kind: MethodKind,
    work: &Path,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let t_final = launch_t_final(file);
    let file = file.to_str().unwrap();
    let (mp, sp) =
        (work.join(format!("mp-{tag}-{}", kind.name())), work.join(format!("sp-{tag}-{}", kind.name())));
    let run = format!("tmv{}-{}-{}", std::process::id(), tag, &kind.name()[..1]);
    let (st, out, err) = run_to(
        &[
            "launch",
            file,
            "--method",
            kind.name(),
            "--out",
            mp.to_str().unwrap(),
            "--run",
            &run,
            "--quiet",
            "--t-final",
            t_final,
        ],
        Duration::from_secs(120),
    );
    assert!(st.success(), "{file} {kind:?}: {st}\n{out}\n{err}");
    let (st, _, err) = run_to(
        &["run", file, "--method", kind.name(), "-q", "--out", sp.to_str().unwrap(), "--t-final", t_final],
        Duration::from_secs(120),
    );
    assert!(st.success(), "{err}");
    (mp, sp)
}

/// Every new scenario under every method, one process per robot, writes the trajectory file
/// `formation run` writes, byte for byte (the shortest round-trip decimals of every double):
/// positions, velocities, formation error and rcond, a moving target's and the tracking columns,
/// the unicycles' heading columns; and every metric equals to the bit — tracking error,
/// clearance and wheel-limit saturation included. Also on a copy of follow-polyline whose corner
/// is off the step grid (t = 20.001 s at 2 ms steps): a kink every process must make a step
/// boundary (every process steps on the problem's kinks, target and obstacles included).
#[test]
fn every_new_config_runs_under_launch_as_it_runs_in_one_process() {
    let _serial = serial();
    let work = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config("follow-polyline.toml")).unwrap();
    let off_grid = text.replace("[20.0, 10.0, 0.0]", "[20.001, 10.0, 0.0]");
    assert_ne!(off_grid, text);
    let copy = work.path().join("off-grid.toml");
    std::fs::write(&copy, off_grid).unwrap();
    let files: Vec<std::path::PathBuf> =
        CONFIGS.iter().map(|name| config(&format!("{name}.toml"))).chain([copy]).collect();
    for (k, file) in files.iter().enumerate() {
        let sc = formation_scenario::Scenario::load(file).unwrap_or_else(|e| panic!("{e}"));
        let n = sc.problem.n();
        // The columns the file must have: a moving target's, and a heading per robot of a team
        // with a wheeled robot (every robot's, NaN for point masses).
        let mut want: Vec<String> = Vec::new();
        if !sc.problem.target.is_fixed() {
            want.push(",formation_error,rcond,target.x,target.y,tracking_error".into());
        }
        if sc.problem.has_headings() {
            want.push(sc.names.iter().map(|r| format!(",{r}.phi")).collect());
        }
        for kind in METHODS {
            let (mp, sp) = launch_and_run(file, &format!("f{k}"), kind, work.path());
            let (a, b) = (
                std::fs::read(mp.join("trajectory.csv")).unwrap(),
                std::fs::read(sp.join("trajectory.csv")).unwrap(),
            );
            let header = String::from_utf8_lossy(&a).lines().next().unwrap_or_default().to_string();
            for w in &want {
                assert!(header.contains(w.as_str()), "{}: header {header:?} lacks {w:?}", file.display());
            }
            assert!(a == b, "{} {kind:?}: trajectory.csv differs (launch header {header:?})", file.display());
            let (sm, ss) = (summary(&mp), summary(&sp));
            assert_eq!(
                sm["metrics"],
                ss["metrics"],
                "{} {kind:?}: the same metrics, to the bit",
                file.display()
            );
            assert_eq!(sm["runtime"]["processes"], n + 1);
        }
    }
}
