//! One invalid scenario per validation rule, each rejected with a message that names the field
//! and a fix; and no input, however mangled, makes loading panic.

use std::path::Path;

use formation_scenario::Scenario;
use formation_tests::config;
use proptest::prelude::*;

fn base() -> String {
    read("ch7-case2.toml")
}

fn read(name: &str) -> String {
    std::fs::read_to_string(config(name)).unwrap_or_else(|e| panic!("configs/{name}: {e}"))
}

/// Applies `from → to` to the base scenario (asserting it applies) and expects rejection with an
/// issue on `field` whose text contains `needle`.
fn rejects(from: &str, to: &str, field: &str, needle: &str) {
    rejects_in("ch7-case2.toml", from, to, field, needle);
}

/// [`rejects`] with `configs/<name>` as the base.
fn rejects_in(name: &str, from: &str, to: &str, field: &str, needle: &str) {
    let text = read(name);
    assert!(text.contains(from), "mutation source {from:?} not in the base scenario");
    let text = text.replacen(from, to, 1);
    let err = match Scenario::from_str(&text, Path::new("mutated.toml")) {
        Ok(_) => panic!("accepted a scenario with {to:?}"),
        Err(e) => e,
    };
    let shown = err.to_string();
    assert!(shown.starts_with("mutated.toml:"), "message must name the file: {shown}");
    let hit = err.issues.iter().find(|i| i.field.starts_with(field));
    let hit = hit.unwrap_or_else(|| panic!("no issue on {field}: {shown}"));
    assert!(hit.problem.contains(needle), "issue on {field} should mention {needle:?}: {shown}");
    assert!(!hit.fix.is_empty(), "issue on {field} has no fix: {shown}");
}

#[test]
fn the_base_scenario_is_valid() {
    Scenario::from_str(&base(), Path::new("base.toml")).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn obstacle_must_lie_inside_the_workspace_4_10() {
    rejects(
        "{ center = [0.0, 0.0], radius = 1.5 }]",
        "{ center = [5.0, 0.0], radius = 1.5 }]",
        "field.terms[0]",
        "(4.10)",
    );
}

#[test]
fn obstacles_must_be_disjoint_4_11() {
    rejects(
        "obstacles = [{ center = [0.0, 0.0], radius = 1.5 }]",
        "obstacles = [{ center = [0.0, 0.0], radius = 1.5 }, { center = [2.0, 0.0], radius = 1.0 }]",
        "field.terms[0]",
        "(4.11)",
    );
}

#[test]
fn kappa_must_be_positive() {
    rejects("kappa = 1.6", "kappa = 0.0", "field.terms[0]", "kappa");
}

#[test]
fn robots_must_start_in_free_space() {
    rejects("position = [-2.0, -3.0]", "position = [0.5, 0.5]", "robots[0].position", "free space");
}

#[test]
fn target_must_be_in_free_space() {
    rejects("position = [2.5, 2.5]", "position = [0.2, 0.1]", "field.terms[0]", "inside obstacle");
}

#[test]
fn a_robot_in_an_obstacle_is_reported_even_when_the_target_is_in_one_too() {
    // The target's problem invalidates the navigation term; the robot is still checked against
    // the obstacles as written.
    let text = base().replacen("position = [2.5, 2.5]", "position = [0.2, 0.1]", 1).replacen(
        "position = [-2.0, -3.0]",
        "position = [0.5, 0.5]",
        1,
    );
    let err = Scenario::from_str(&text, Path::new("mutated.toml")).expect_err("two problems");
    let shown = err.to_string();
    assert!(
        err.issues.iter().any(|i| i.field == "field.terms[0]" && i.problem.contains("inside obstacle")),
        "{shown}"
    );
    assert!(
        err.issues.iter().any(|i| i.field == "robots[0].position" && i.problem.contains("not in free space")),
        "{shown}"
    );
}

#[test]
fn edges_must_name_existing_robots() {
    rejects(
        r#"{ between = ["B", "C"], length = 1.0 }"#,
        r#"{ between = ["B", "Z"], length = 1.0 }"#,
        "formation.edges[1].between",
        "does not exist",
    );
}

#[test]
fn edges_must_not_repeat() {
    rejects(
        r#"{ between = ["B", "C"], length = 1.0 }"#,
        r#"{ between = ["B", "A"], length = 1.0 }"#,
        "formation.edges[1].between",
        "duplicates",
    );
}

#[test]
fn lengths_must_be_positive() {
    rejects(
        r#"{ between = ["A", "B"], length = 1.0 }"#,
        r#"{ between = ["A", "B"], length = -1.0 }"#,
        "formation.edges[0]",
        "positive",
    );
}

#[test]
fn initial_lengths_must_match_the_constraints_unless_declared() {
    rejects(
        r#"{ between = ["A", "B"], length = 1.0 }"#,
        r#"{ between = ["A", "B"], length = 1.1 }"#,
        "formation.edges[0]",
        "apart",
    );
    // Declared deliberately: accepted.
    let text = base()
        .replacen(r#"{ between = ["A", "B"], length = 1.0 }"#, r#"{ between = ["A", "B"], length = 1.1 }"#, 1)
        .replacen("[formation]\n", "[formation]\ninconsistent_start = true\n", 1);
    Scenario::from_str(&text, Path::new("declared.toml")).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn dt_must_be_positive() {
    rejects("dt = 0.001", "dt = 0.0", "time.dt", "positive");
}

#[test]
fn t_final_must_be_positive() {
    rejects("t_final = 8.0", "t_final = -8.0", "time.t_final", "positive");
}

#[test]
fn lagrange_gains_must_be_positive() {
    rejects("sigma = 25.0", "sigma = -25.0", "methods.lagrange.sigma", "positive");
}

#[test]
fn penalty_stiffness_must_be_positive_and_one_per_edge() {
    rejects("k_s = 100.0", "k_s = -100.0", "methods.penalty.k_s", "positive");
    rejects("k_s = 100.0", "k_s = [100.0, 100.0]", "methods.penalty.k_s", "3 constraints");
}

#[test]
fn projection_needs_2n_minus_m_known_coordinates() {
    rejects(
        r#"independent = ["A.x", "A.y", "B.x"]"#,
        r#"independent = ["A.x", "A.y"]"#,
        "methods.projection.independent",
        "2n − m = 3",
    );
    rejects(
        r#"independent = ["A.x", "A.y", "B.x"]"#,
        r#"independent = ["A.x", "A.y", "Q.x"]"#,
        "methods.projection.independent[2]",
        "not a coordinate",
    );
}

#[test]
fn projection_independent_is_auto_or_a_list_and_repick_below_in_range() {
    rejects(
        r#"independent = ["A.x", "A.y", "B.x"]"#,
        r#"independent = "best""#,
        "methods.projection.independent",
        "neither \"auto\" nor a list",
    );
    rejects(
        r#"independent = ["A.x", "A.y", "B.x"]"#,
        "independent = \"auto\"\nrepick_below = 1e-7",
        "methods.projection.repick_below",
        "outside [rcond_min, 1)",
    );
    rejects(
        r#"independent = ["A.x", "A.y", "B.x"]"#,
        "independent = \"auto\"\nrepick_below = 1.5",
        "methods.projection.repick_below",
        "outside [rcond_min, 1)",
    );
    // "auto", and the default when the field is left out.
    for replacement in ["independent = \"auto\"\nrepick_below = 0.1", ""] {
        let text = base().replacen(r#"independent = ["A.x", "A.y", "B.x"]"#, replacement, 1);
        let sc = Scenario::from_str(&text, Path::new("auto.toml")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(sc.projection.unwrap().independent, formation_core::method::Independent::Auto);
    }
}

#[test]
fn unknown_fields_are_rejected_with_their_location() {
    rejects("k_f = 10.0", "k_f = 10.0\nk_g = 3.0", "line ", "unknown field `k_g`");
}

#[test]
fn a_method_without_parameters_is_rejected() {
    let text = base().replacen("method = \"lagrange\"", "method = \"penalty\"", 1);
    let text = text.replacen("[methods.penalty]", "[methods.unused]", 1);
    let err = Scenario::from_str(&text, Path::new("m.toml")).expect_err("must be rejected");
    assert!(
        err.to_string().contains("unknown field") || err.to_string().contains("[methods.penalty] is missing"),
        "{err}"
    );
}

#[test]
fn the_new_configs_are_valid() {
    for name in
        ["follow-polyline", "follow-polyline-v", "crossing", "unicycle-team", "unicycle-limits", "mixed-team"]
    {
        Scenario::load(&config(&format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn waypoint_times_must_increase() {
    rejects(
        "position = [2.5, 2.5]",
        "waypoints = [[0.0, 2.5, 2.5], [1.0, 2.0, 2.0], [1.0, 1.0, 1.0]]",
        "target.waypoints[2]",
        "not after the previous waypoint's t = 1",
    );
    rejects_in(
        "crossing.toml",
        "center = [0.3, -5.4], radius = 0.6, velocity = [0.0, 0.9]",
        "radius = 0.6, waypoints = [[2.0, 0.3, -5.4], [1.0, 0.3, 5.0]]",
        "field.terms[1].disc.waypoints[1]",
        "not after",
    );
}

#[test]
fn a_path_is_position_and_velocity_or_waypoints() {
    rejects(
        "position = [2.5, 2.5]",
        "position = [2.5, 2.5]\nwaypoints = [[0.0, 2.5, 2.5]]",
        "target.waypoints",
        "together with target.position",
    );
    rejects(
        "position = [2.5, 2.5]",
        "waypoints = [[0.0, 2.5, 2.5]]\nvelocity = [1.0, 0.0]",
        "target.velocity",
        "with waypoints",
    );
    rejects("position = [2.5, 2.5]", "velocity = [1.0, 0.0]", "target.position", "is missing");
}

#[test]
fn velocity_term_gains_must_be_positive() {
    rejects_in(
        "follow-polyline-v.toml",
        "alpha_v = 0.25",
        "alpha_v = -0.25",
        "field.terms[0]",
        "alpha_v = -0.25 must be > 0",
    );
    rejects_in(
        "follow-polyline-v.toml",
        "alpha_p = 0.5",
        "alpha_p = 0.0",
        "field.terms[0]",
        "alpha_p = 0 must be > 0",
    );
}

/// A sweep of the velocity term may start at α_v = 0: the pure position well, accepted.
#[test]
fn a_zero_velocity_gain_is_the_position_well_and_accepted() {
    let text = read("follow-polyline-v.toml");
    assert!(text.contains("alpha_v = 0.25"));
    let text = text.replacen("alpha_v = 0.25", "alpha_v = 0.0", 1);
    let sc = Scenario::from_str(&text, Path::new("zero.toml")).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = formation_tests::simulate(&sc, formation_core::method::MethodKind::Penalty);
    assert!(sim.error.take().is_none(), "the run with alpha_v = 0 completes");
}

#[test]
fn the_velocity_term_needs_a_gradient_drive_and_robots_with_velocities() {
    rejects_in(
        "follow-polyline-v.toml",
        "mode = \"raw\"",
        "mode = \"search\"",
        "drive.mode",
        "velocity term (3.5)",
    );
    rejects_in(
        "follow-polyline-v.toml",
        "model = \"point_dynamic\"",
        "model = \"point_kinematic\"",
        "robots[0].model",
        "has no velocity",
    );
}

#[test]
fn offset_unicycles_need_a_positive_offset_and_positive_limits() {
    rejects_in("unicycle-team.toml", "offset = 0.2 ", "offset = 0.0 ", "robots[0].offset", "L → 0");
    rejects_in(
        "unicycle-team.toml",
        "offset = 0.2 ",
        "offset = -0.2 ",
        "robots[2].offset",
        "not a positive distance",
    );
    rejects_in("unicycle-team.toml", "offset = 0.2 ", "", "robots[0].offset", "is missing");
    rejects_in(
        "unicycle-limits.toml",
        "max_speed = 1.2 ",
        "max_speed = 0.0 ",
        "robots[0].max_speed",
        "not a positive limit",
    );
    rejects_in(
        "unicycle-limits.toml",
        "max_turn_rate = 1.5",
        "max_turn_rate = -1.5",
        "robots[1].max_turn_rate",
        "not a positive limit",
    );
    rejects_in(
        "crossing.toml",
        "position = [-6.288675134594813, -0.5]",
        "position = [-6.288675134594813, -0.5]\noffset = 0.3",
        "robots[0].offset",
        "not used by model",
    );
}

#[test]
fn a_target_path_leaving_the_workspace_is_named_with_its_times() {
    // At 1 m/s east from (2.5, 2.5) the target crosses r_0 = 6 at x = √(36 − 6.25) = 5.454.
    rejects(
        "position = [2.5, 2.5]",
        "position = [2.5, 2.5]\nvelocity = [1.0, 0.0]",
        "target.velocity",
        "from t = 2.955 s to t = 8.000 s",
    );
    rejects(
        "position = [2.5, 2.5]",
        "position = [2.5, 2.5]\nvelocity = [1.0, 0.0]",
        "target.velocity",
        "(4.7)",
    );
    // Into the obstacle, then out again.
    rejects(
        "position = [2.5, 2.5]",
        "waypoints = [[0.0, 2.5, 2.5], [4.0, -2.5, -2.5]]",
        "target.waypoints",
        "inside obstacle 0",
    );
}

#[test]
fn moving_navigation_obstacles_are_checked_along_the_motion() {
    // Drifting east at 1 m/s the disc reaches the workspace circle at t = 4.5 s (4.10).
    rejects(
        "{ center = [0.0, 0.0], radius = 1.5 }]",
        "{ center = [0.0, 0.0], radius = 1.5, velocity = [1.0, 0.0] }]",
        "field.terms[0].obstacles[0]",
        "from t = 4.500 s to t = 8.000 s",
    );
    // Two discs that meet (4.11).
    rejects(
        "obstacles = [{ center = [0.0, 0.0], radius = 1.5 }]",
        "obstacles = [{ center = [0.0, 0.0], radius = 1.5 }, { center = [-4.0, 3.0], radius = 0.5, velocity = [0.5, -0.5] }]",
        "field.terms[0].obstacles",
        "(4.11)",
    );
    // The workspace itself does not move.
    rejects(
        "workspace = { center = [0.0, 0.0], radius = 6.0 }",
        "workspace = { center = [0.0, 0.0], radius = 6.0, velocity = [1.0, 0.0] }",
        "field.terms[0].workspace",
        "fixed",
    );
}

#[test]
fn a_moving_obstacle_on_a_robots_start_is_rejected() {
    rejects_in(
        "crossing.toml",
        "center = [0.3, -5.4], radius = 0.6, velocity = [0.0, 0.9]",
        "center = [-6.2, -0.6], radius = 0.6, velocity = [0.0, 0.9]",
        "robots[0].position",
        "inside the obstacle of field.terms[1] (where it is at t = 0)",
    );
    // And a fixed target the obstacle's path runs over.
    rejects_in(
        "crossing.toml",
        "center = [0.3, -5.4], radius = 0.6, velocity = [0.0, 0.9]",
        "center = [6.0, -5.4], radius = 0.6, velocity = [0.0, 0.9]",
        "field.terms[1]",
        "the target at [6.000, 0.000] is inside the obstacle",
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Deleting, duplicating or overwriting bytes of a valid file never panics the loader.
    #[test]
    fn mangled_scenarios_never_panic(cut in 0usize..4000, len in 0usize..40, fill in "[ -~]{0,12}") {
        let text = base();
        let start = cut.min(text.len());
        let end = (start + len).min(text.len());
        let (a, b) = (text.get(..start), text.get(end..));
        if let (Some(a), Some(b)) = (a, b) {
            let mangled = format!("{a}{fill}{b}");
            let _ = Scenario::from_str(&mangled, Path::new("fuzz.toml"));
        }
    }
}
