//! `[payload]`: the resolved plate of a valid file checked against values computed by hand,
//! and one invalid file per rule, each rejected with an issue naming the field and a fix.

use std::path::{Path, PathBuf};

use formation_core::Vec2;
use formation_scenario::payload::{Joint, DEFAULT_ITERATIONS};
use formation_scenario::Scenario;

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name)
}

fn base() -> String {
    let p = config("ch7-case1-payload.toml");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn load(text: &str) -> Result<Scenario, formation_scenario::ScenarioError> {
    Scenario::from_str(text, Path::new("mutated.toml"))
}

/// Applies `from → to` to the base scenario (asserting it applies) and expects rejection with an
/// issue on `field` whose text contains `needle`.
fn rejects(from: &str, to: &str, field: &str, needle: &str) {
    let text = base();
    assert!(text.contains(from), "mutation source {from:?} not in the base scenario");
    let err = match load(&text.replacen(from, to, 1)) {
        Ok(_) => panic!("accepted a scenario with {to:?}"),
        Err(e) => e,
    };
    let shown = err.to_string();
    assert!(shown.starts_with("mutated.toml:"), "message must name the file: {shown}");
    let hit = err.issues.iter().find(|i| i.field.starts_with(field) && i.problem.contains(needle));
    let hit = hit.unwrap_or_else(|| panic!("no issue on {field} mentioning {needle:?}: {shown}"));
    assert!(!hit.fix.is_empty(), "issue on {field} has no fix: {shown}");
}

const ROBOTS: [[f64; 2]; 3] = [[10.0, 10.0], [10.0, 12.0], [11.732050807568877, 11.0]];

fn centroid() -> Vec2 {
    ROBOTS.iter().map(|p| Vec2::new(p[0], p[1])).sum::<Vec2>() / 3.0
}

#[test]
fn the_default_plate_is_the_robots_triangle_about_their_centroid() {
    let sc = load(&base()).unwrap_or_else(|e| panic!("{e}"));
    let p = sc.payload.expect("a payload");
    let o = centroid();
    assert!((p.position - o).norm() < 1e-15);
    assert_eq!(p.heading, 0.0);
    assert_eq!(p.outline.len(), 3);
    // Equilateral, side 2: area √3, J_c = A s² / 12, so a uniform plate of mass m has
    // I = m s² / 12 = m / 3.
    assert!((p.area() - 3f64.sqrt()).abs() < 1e-12, "{}", p.area());
    assert!((p.inertia - p.mass / 3.0).abs() < 1e-15 * 1e3, "{} vs {}", p.inertia, p.mass / 3.0);
    assert!(p.center_of_mass.norm() < 1e-12, "{:?}", p.center_of_mass);
    for (k, a) in p.attachments.iter().enumerate() {
        assert_eq!((a.robot, a.joint, a.grip), (k, Joint::Pin, None));
        let start = Vec2::new(ROBOTS[k][0], ROBOTS[k][1]);
        assert!((a.point - (start - o)).norm() < 1e-15);
        assert!((p.grip_at_start(k).unwrap() - start).norm() < 1e-14);
    }
    assert_eq!(p.solver.iterations, DEFAULT_ITERATIONS);
}

#[test]
fn a_given_outline_points_density_and_weld_are_kept() {
    // A square of side 4 about the centroid, turned by 90°: the grips, given in the turned
    // frame, are where the robots stand.
    let o = centroid();
    let local = |k: usize| {
        let d = Vec2::new(ROBOTS[k][0], ROBOTS[k][1]) - o;
        Vec2::new(d.y, -d.x)
    };
    let attach: String = (0..3)
        .map(|k| {
            let p = local(k);
            format!("[[payload.attach]]\nrobot = \"{}\"\npoint = [{:?}, {:?}]\njoint = \"weld\"\nstiffness = 1e4\ndamping = 10.0\n\n", ["A", "B", "C"][k], p.x, p.y)
        })
        .collect();
    let text = base().split("[[payload.attach]]").next().unwrap().replace(
        "mass = 0.001 ",
        &format!(
            "mass = 0.5\ndensity = 2.0\nheading = {:?}\noutline = [[-2.0, -2.0], [-2.0, 2.0], [2.0, 2.0], [2.0, -2.0]]\n",
            std::f64::consts::FRAC_PI_2
        ),
    ) + &attach;
    let sc = load(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let p = sc.payload.expect("a payload");
    // Given clockwise, kept counter-clockwise.
    assert!(p.area() > 0.0 && (p.area() - 16.0).abs() < 1e-12);
    // ρ J = 2 · A (a² + a²) / 12 = 2 · 16 · 32 / 12.
    assert!((p.inertia - 2.0 * 16.0 * 32.0 / 12.0).abs() < 1e-12, "{}", p.inertia);
    assert_eq!(p.mass, 0.5);
    for (k, a) in p.attachments.iter().enumerate() {
        assert_eq!(a.joint, Joint::Weld);
        let g = a.grip.expect("compliant");
        assert_eq!((g.stiffness, g.damping), (1e4, 10.0));
        assert!((p.grip_at_start(k).unwrap() - Vec2::new(ROBOTS[k][0], ROBOTS[k][1])).norm() < 1e-12);
    }
}

#[test]
fn a_non_convex_outline_is_rejected_at_its_reflex_corner() {
    rejects(
        "mass = 0.001 ",
        "outline = [[-1.0, -2.0], [2.0, -2.0], [0.0, 0.0], [2.0, 2.0], [-1.0, 2.0]]\nmass = 0.001 ",
        "payload.outline[2]",
        "not convex",
    );
    rejects(
        "mass = 0.001 ",
        "outline = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]\nmass = 0.001 ",
        "payload.outline",
        "no area",
    );
}

#[test]
fn an_attachment_point_off_the_outline_is_rejected() {
    // A small square: every robot stands outside it, so the default points are off it.
    rejects(
        "mass = 0.001 ",
        "outline = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]\nmass = 0.001 ",
        "payload.attach[0].point",
        "off the outline",
    );
    // A given point beyond the default triangle.
    rejects(
        "robot = \"B\"",
        "robot = \"B\"\npoint = [-0.6, 3.0]",
        "payload.attach[1].point",
        "off the outline",
    );
}

#[test]
fn a_point_where_the_robot_does_not_start_is_rejected() {
    let a = centroid();
    let p = Vec2::new(ROBOTS[1][0], ROBOTS[1][1]) - a + Vec2::new(0.0, -0.5);
    rejects(
        "robot = \"B\"",
        &format!("robot = \"B\"\npoint = [{:?}, {:?}]", p.x, p.y),
        "payload.attach[1].point",
        "robot B starts at",
    );
}

#[test]
fn the_mass_must_be_positive_and_finite() {
    rejects("mass = 0.001 ", "mass = 0.0 ", "payload.mass", "not a positive number");
    rejects("mass = 0.001 ", "mass = -1.0 ", "payload.mass", "not a positive number");
    rejects("mass = 0.001 ", "mass = nan ", "payload.mass", "not a positive number");
    rejects("mass = 0.001 ", "mass = inf ", "payload.mass", "not a positive number");
}

#[test]
fn every_robot_holds_the_payload_once_by_its_name() {
    let text = base();
    let without_c = text.rsplit_once("[[payload.attach]]").unwrap().0.to_string();
    let err = load(&without_c).expect_err("C holds nothing");
    assert!(
        err.issues
            .iter()
            .any(|i| i.field == "payload.attach" && i.problem.contains("robot C has no attachment")),
        "{err}"
    );
    rejects("robot = \"C\"", "robot = \"Z\"", "payload.attach[2].robot", "does not exist");
    rejects("robot = \"C\"", "robot = \"B\"", "payload.attach[2].robot", "a second time");
}

#[test]
fn a_payload_with_a_time_varying_formation_is_rejected() {
    rejects(
        r#"{ between = ["A", "B"], length = 2.0 }"#,
        r#"{ between = ["A", "B"], ramp = { from = 2.0, to = 2.5, t_end = 4.0 } }"#,
        "formation.edges[0]",
        "changes its length in time",
    );
    rejects(
        r#"{ between = ["B", "C"], length = 2.0 }"#,
        r#"{ between = ["B", "C"], knots = [[0.0, 2.0], [4.0, 2.0]] }"#,
        "formation.edges[1]",
        "a rigid payload",
    );
}

#[test]
fn a_payload_with_unicycles_is_rejected() {
    rejects(
        "model = \"point_dynamic\"",
        "model = \"unicycle\"\nk_p = 1.0\nk_phi = 2.0",
        "robots[0].model",
        "only point masses (point_dynamic) carry a payload",
    );
}

#[test]
fn inertia_and_density_are_exclusive_and_positive() {
    rejects(
        "mass = 0.001 ",
        "mass = 0.001\ninertia = 1.0\ndensity = 1.0 ",
        "payload.density",
        "together with",
    );
    rejects("mass = 0.001 ", "mass = 0.001\ninertia = -1.0 ", "payload.inertia", "not a positive number");
    rejects("mass = 0.001 ", "mass = 0.001\ndensity = 0.0 ", "payload.density", "not a positive number");
}

#[test]
fn joints_grips_and_solver_counts_are_checked() {
    rejects("robot = \"C\"", "robot = \"C\"\njoint = \"hinge\"", "payload.attach[2].joint", "unknown joint");
    rejects(
        "robot = \"C\"",
        "robot = \"C\"\ndamping = 3.0",
        "payload.attach[2].damping",
        "without stiffness",
    );
    rejects(
        "robot = \"C\"",
        "robot = \"C\"\nstiffness = -3.0",
        "payload.attach[2].stiffness",
        "not a positive",
    );
    rejects("substeps = 4 ", "substeps = 0 ", "payload.solver.substeps", "outside 1 ..= 1000");
    rejects("iterations = 1 ", "iterations = 5000 ", "payload.solver.iterations", "outside");
}

#[test]
fn unknown_payload_fields_are_rejected_with_their_location() {
    rejects("mass = 0.001 ", "mass = 0.001\nvolume = 3.0 ", "line ", "unknown field `volume`");
    rejects("robot = \"C\"", "robot = \"C\"\ngrip = 1.0", "line ", "unknown field `grip`");
}

#[test]
fn the_payload_configs_are_valid_and_agree_with_their_formation() {
    for name in ["ch7-case1-payload.toml", "ch7-case2-payload.toml"] {
        let sc = Scenario::load(&config(name)).unwrap_or_else(|e| panic!("{e}"));
        let p = sc.payload.expect("a payload");
        for e in sc.problem.formation.edges() {
            let d = (p.attachments[e.i].point - p.attachments[e.j].point).norm();
            let c = e.length.eval(formation_core::Instant::at(0.0)).c;
            assert!((d - c).abs() < 1e-12, "{name}: {d} vs {c}");
        }
    }
}
