//! Two runs of the same world with the same forces give the same bytes: the state history's
//! f64 bits (robots, payload, joint forces) of chapter 7 case 2 carrying its payload, for both
//! joint models.

use formation_core::time::Instant;
use formation_physics::{JointModel, World, WorldSpec};
use formation_scenario::Scenario;

/// Every robot driven by its drive for `steps`; the history as bits.
fn history(sc: &Scenario, joints: JointModel, steps: usize) -> Vec<u64> {
    let mut spec = WorldSpec::from_scenario(sc).unwrap();
    spec.solver.joints = joints;
    let mut w = World::new(&spec).unwrap();
    let mut bits = Vec::new();
    let mut f = vec![formation_core::Vec2::zeros(); sc.problem.n()];
    for _ in 0..steps {
        let t = w.time();
        for (fk, s) in f.iter_mut().zip(w.robots()) {
            *fk = sc.problem.command(s.position, s.velocity, Instant::at(t));
        }
        w.step(&f).unwrap();
        for s in w.robots() {
            bits.extend([s.position.x, s.position.y, s.velocity.x, s.velocity.y].map(f64::to_bits));
        }
        let p = w.payload().unwrap();
        bits.extend(
            [p.position.x, p.position.y, p.theta, p.velocity.x, p.velocity.y, p.omega].map(f64::to_bits),
        );
        bits.extend(w.joint_forces().iter().flat_map(|j| [j.x.to_bits(), j.y.to_bits()]));
    }
    bits
}

#[test]
fn two_runs_give_the_same_bits() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/ch7-case2-payload.toml");
    let sc = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    for joints in [JointModel::Impulse, JointModel::Multibody] {
        let (a, b) = (history(&sc, joints, 1500), history(&sc, joints, 1500));
        assert_eq!(a.len(), b.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{joints:?}: the histories differ at word {first:?}");
        // And the run moved: the history is not a constant.
        assert_ne!(a[0], a[a.len() - 24], "{joints:?}");
    }
}
