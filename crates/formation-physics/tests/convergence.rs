//! The acceptance: chapter 7 cases 1 and 2 carrying a 1 g plate pinned where the robots stand,
//! each robot pushed by its drive alone, follow Method I's trajectory and the pins carry
//! Method I's constraint forces −Jᵢᵀλ, at the finest point affordable in a test (dt = 0.2 ms,
//! 4 substeps, multibody joints; `--example convergence` shows the errors falling towards it).
//! The same check fails when the robots lack their damping and when the joint force's sign is
//! flipped; and pushing with Method I's full force leaves the plate nothing to carry.
//!
//! Both converge at about O(dt) (the table, 4 substeps: case 1 from 0.15 m at dt = 10 ms to
//! 2.2 mm at 0.2 ms, case 2 from 3.2 cm to 0.26 mm), and the joint forces with them.

use std::path::Path;

use formation_physics::compare::{compare, compare_world, reference, world_spec, Push, Reference, Settings};
use formation_physics::JointModel;
use formation_scenario::Scenario;

/// Tolerances of one case: position (m) and joint force after the first 50 ms (relative to the
/// largest constraint force).
struct Tol {
    position: f64,
    force: f64,
}

/// Case 1: measured 2.2 × 10⁻³ m and 1.1 × 10⁻² N of 11.5 N (0.1 %).
const CASE1: Tol = Tol { position: 5e-3, force: 0.01 };
/// Case 2: measured 2.6 × 10⁻⁴ m and 6.9 × 10⁻³ N of 11.5 N (0.06 %).
const CASE2: Tol = Tol { position: 1e-3, force: 0.01 };

fn load(name: &str) -> (Scenario, Reference) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name);
    let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let r = reference(&sc, 1e-4).unwrap_or_else(|e| panic!("{e}"));
    (sc, r)
}

fn settings(push: Push) -> Settings {
    Settings { dt: 2e-4, substeps: 4, iterations: 1, payload_mass: 1e-3, joints: JointModel::Multibody, push }
}

fn check(name: &str, tol: Tol) {
    let (position_tol, force_tol) = (tol.position, tol.force);
    let (sc, r) = load(name);
    let c = compare(&sc, &r, &settings(Push::Drive)).unwrap_or_else(|e| panic!("{e}"));
    assert!(c.steps as f64 * 2e-4 >= sc.sim.t_final - 1e-9, "{name}: ran {} steps", c.steps);
    assert!(c.position < position_tol, "{name}: max ‖Δq‖ = {:e} m", c.position);
    let rel = c.joint_force / c.force_scale;
    assert!(rel < force_tol, "{name}: max ‖Δf‖ = {:e} N of {:e} N ({rel:.3})", c.joint_force, c.force_scale);
    // A flipped sign is off by at least 2 max‖Jᵀλ‖ − max‖Δf‖, which the tolerance refuses.
    assert!(c.force_scale > 0.1 && 2.0 * c.force_scale - c.joint_force > force_tol * c.force_scale, "{name}");
    // Without damping (the reference keeps it) the check must fail.
    let s = settings(Push::Drive);
    let mut undamped = world_spec(&sc, &s).unwrap();
    for robot in &mut undamped.robots {
        robot.damping = 0.0;
    }
    let u = compare_world(&sc, &r, &s, &undamped).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        u.position > 10.0 * position_tol || u.joint_force > 2.0 * force_tol * u.force_scale,
        "{name}: the undamped world passes ({:e} m, {:e} N)",
        u.position,
        u.joint_force
    );
    // Pushed by Method I's full force, the robots need nothing from the plate: the internal
    // force is a small fraction of what the drive alone makes it carry.
    let p = compare(&sc, &r, &settings(Push::Planned)).unwrap_or_else(|e| panic!("{e}"));
    assert!(p.position < position_tol, "{name}: planned push: max ‖Δq‖ = {:e}", p.position);
    assert!(
        p.grasp.internal.max < 0.05 * c.grasp.internal.max,
        "{name}: internal force planned {:e} N against drive {:e} N",
        p.grasp.internal.max,
        c.grasp.internal.max
    );
    // With the drive alone the internal force is Method I's constraint force: a massless plate
    // makes no net wrench (Σ Jᵢᵀλ = 0, no torque), so all it carries is internal, and its norm
    // is √(Σᵢ ‖Jᵢᵀλ‖²).
    let expected =
        r.g.iter().map(|g| g.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt()).fold(0.0, f64::max);
    let rel = (c.grasp.internal.max - expected).abs() / expected;
    assert!(
        rel < 0.01,
        "{name}: internal force {:e} N against Method I's {expected:e} N",
        c.grasp.internal.max
    );
}

#[test]
fn case1_follows_method_i() {
    check("ch7-case1-payload.toml", CASE1);
}

#[test]
fn case2_follows_method_i() {
    check("ch7-case2-payload.toml", CASE2);
}
