//! Offset-point unicycles in formation: the kinematic and dynamic maps against their inverses,
//! a unicycle team equal to the point-mass team under Methods I, II and III (the offset points
//! are point masses, bit for bit, while no wheel limit clips), the axle rolling without
//! slipping, mixed teams, and saturation measured.

#[path = "common/case1.rs"]
mod case1;

use formation_core::method::{MethodKind, RobotKinematics};
use formation_core::metrics::Metrics;
use formation_core::problem::Problem;
use formation_core::robot::{OffsetUnicycle, RobotModel};
use formation_core::sim::Simulation;
use formation_core::Vec2;
use proptest::prelude::*;

const METHODS: [MethodKind; 3] = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// (v, ω) → ṗ → (v, ω) and ṗ → (v, ω) → ṗ agree to round-off, and so do (v̇, ω̇) → p̈ → (v̇, ω̇)
    /// and back, for offsets from 1 cm to 1 m.
    #[test]
    fn maps_and_inverses_agree(
        l in 0.01..1.0f64, phi in -7.0..7.0f64, v in -3.0..3.0f64, w in -5.0..5.0f64,
        vd in -3.0..3.0f64, wd in -5.0..5.0f64, px in -3.0..3.0f64, py in -3.0..3.0f64,
    ) {
        let u = OffsetUnicycle { offset: l, max_speed: None, max_turn_rate: None };
        let tol = 1e-13;
        let p = u.point_velocity(phi, v, w);
        let (v2, w2) = u.wheel_speeds(phi, p);
        prop_assert!((v2 - v).abs() <= tol * (1.0 + v.abs()) && (w2 - w).abs() * l <= tol * (1.0 + p.norm()), "{v2} {w2}");
        let pdot = Vec2::new(px, py);
        let (a, b) = u.wheel_speeds(phi, pdot);
        prop_assert!((u.point_velocity(phi, a, b) - pdot).norm() <= tol * (1.0 + pdot.norm()));
        let acc = u.point_acceleration(phi, (v, w), (vd, wd));
        let (vd2, wd2) = u.wheel_accelerations(phi, (v, w), acc);
        let scale = 1.0 + acc.norm() + l * w * w + v.abs() * w.abs();
        prop_assert!((vd2 - vd).abs() <= tol * scale && (wd2 - wd).abs() * l <= tol * scale, "{vd2} {wd2}");
        // The dynamic map is the time derivative of the kinematic one along the motion.
        let h = 1e-6;
        let p1 = u.point_velocity(phi + w * h, v + vd * h, w + wd * h);
        let p0 = u.point_velocity(phi - w * h, v - vd * h, w - wd * h);
        prop_assert!(((p1 - p0) / (2.0 * h) - acc).norm() <= 1e-6 * scale);
    }
}

fn run(
    p: Problem,
    init: &[formation_core::method::RobotInit],
    kind: MethodKind,
    split: bool,
) -> (Vec<Vec<RobotKinematics>>, Metrics) {
    let m = case1::method(&p, kind, split);
    let mut sim = Simulation::new(p, m, init, case1::config()).unwrap();
    let mut rows = Vec::new();
    let out = sim.run(|rec| rows.push(rec.robots.to_vec()));
    assert!(out.error.is_none(), "{kind:?}: {:?}", out.error);
    (rows, out.metrics)
}

/// Chapter 7 case 1 with all three robots offset unicycles (no limits): the offset points move
/// exactly as the point masses under every method and form, so the formation error is the same
/// round-off (I, III) and spring balance (II).
#[test]
fn unicycle_team_equals_the_point_mass_team() {
    for kind in METHODS {
        for split in [true, false] {
            let (p, init) = case1::problem();
            let (points, pm) = run(p, &init, kind, split);
            let (p, init) = case1::with_unicycles(&[0, 1, 2], None, None);
            let (wheels, um) = run(p, &init, kind, split);
            assert_eq!(points.len(), wheels.len());
            for (a, b) in points.iter().zip(&wheels) {
                for (x, y) in a.iter().zip(b) {
                    assert_eq!((x.position, x.velocity), (y.position, y.velocity), "{kind:?} split {split}");
                    assert!(y.heading.is_some());
                }
            }
            assert_eq!(pm.formation_error_max, um.formation_error_max);
            // I and III: round-off; II: the springs' balance at K_s = 10 (0.124, as the point masses).
            let level = if kind == MethodKind::Penalty { 0.13 } else { 1e-13 };
            assert!(um.formation_error_max < level, "{kind:?}: {:e}", um.formation_error_max);
            assert!(um.saturation.is_none(), "no limits, nothing to measure");
        }
    }
}

/// The axle of each unicycle rolls without slipping ((5.3)–(5.4) corrected): its velocity, by
/// central differences along the run, has no component along n(φ), and the heading turns at
/// φ̇ = n·ṗ / L. Both hold exactly in continuous time; along the run they hold up to the
/// differences' truncation, which halving the step divides by four (second order), so what is
/// left is not slip.
#[test]
fn the_axle_rolls_without_slipping() {
    let l = 0.25;
    let measure = |dt: f64| {
        let (p, init) = case1::with_unicycles(&[0, 1, 2], None, None);
        let m = case1::method(&p, MethodKind::Lagrange, true);
        let cfg = formation_core::sim::SimConfig { dt, ..case1::config() };
        let mut sim = Simulation::new(p, m, &init, cfg).unwrap();
        let mut rows: Vec<Vec<RobotKinematics>> = Vec::new();
        assert!(sim.run(|rec| rows.push(rec.robots.to_vec())).error.is_none());
        let axle = |k: &RobotKinematics| {
            let phi = k.heading.unwrap();
            k.position - Vec2::new(phi.cos(), phi.sin()) * l
        };
        let (mut slip, mut speed, mut turn) = (0.0_f64, 0.0_f64, 0.0_f64);
        // The same instants at both steps: every 10 ms.
        let every = (1e-2 / dt).round() as usize;
        for k in (1..rows.len() - 1).step_by(every) {
            let (a, b, c) = (&rows[k - 1], &rows[k], &rows[k + 1]);
            for r in 0..3 {
                let a_dot = (axle(&c[r]) - axle(&a[r])) / (2.0 * dt);
                let phi = b[r].heading.unwrap();
                let n = Vec2::new(-phi.sin(), phi.cos());
                slip = slip.max(a_dot.dot(&n).abs());
                speed = speed.max(a_dot.norm());
                let phi_dot = (c[r].heading.unwrap() - a[r].heading.unwrap()) / (2.0 * dt);
                turn = turn.max((phi_dot - n.dot(&b[r].velocity) / l).abs());
            }
        }
        (slip, speed, turn)
    };
    let (slip1, speed, turn1) = measure(1e-3);
    let (slip2, _, turn2) = measure(5e-4);
    println!("sideways axle speed {slip1:e} → {slip2:e}, turn-rate gap {turn1:e} → {turn2:e} (speed up to {speed:.1} m/s)");
    assert!(speed > 10.0, "the robots moved");
    assert!(slip1 < 1e-3 * speed && slip1 / slip2 > 3.5, "slip {slip1:e} → {slip2:e}");
    assert!(turn1 / turn2 > 3.5, "turn {turn1:e} → {turn2:e}");
}

/// A mixed team (A a point mass, B and C unicycles) runs under every method; the offset points
/// are again the point masses of the all-point-mass run.
#[test]
fn mixed_team_equals_the_point_mass_team() {
    for kind in METHODS {
        let (p, init) = case1::problem();
        let (points, _) = run(p, &init, kind, true);
        let (p, init) = case1::with_unicycles(&[1, 2], None, None);
        let (mixed, _) = run(p, &init, kind, true);
        for (a, b) in points.iter().zip(&mixed) {
            for (x, y) in a.iter().zip(b) {
                assert_eq!(x.position, y.position, "{kind:?}");
            }
            assert_eq!(b[0].heading, None);
        }
    }
}

/// Wheel limits that bind: the clipping is counted, the robots fall behind their plan, and the
/// formation error that follows is reported (orders above the round-off of the unlimited team
/// under Methods I and III); limits that never bind change nothing, to the bit.
#[test]
fn saturation_is_measured_not_hidden() {
    for kind in [MethodKind::Lagrange, MethodKind::Projection] {
        let (p, init) = case1::with_unicycles(&[0, 1, 2], None, None);
        let (free, _) = run(p, &init, kind, true);
        let (p, init) = case1::with_unicycles(&[0, 1, 2], Some(1e3), Some(1e3));
        let (loose, lm) = run(p, &init, kind, true);
        assert_eq!(free.last().unwrap()[0].position, loose.last().unwrap()[0].position);
        let sat = lm.saturation.expect("limits are measured");
        assert_eq!((sat.samples, sat.first_t, sat.formation_error_max), (0, None, None));

        // Case 1 starts 14 m from the target: the plan asks up to ~13 m/s and fast turns.
        let (p, init) = case1::with_unicycles(&[0, 1, 2], Some(4.0), Some(3.0));
        let (_, m) = run(p, &init, kind, true);
        let sat = m.saturation.expect("limits are measured");
        assert!(sat.samples > 100, "{kind:?}: {sat:?}");
        assert!(sat.shortfall_max > 1.0, "{sat:?}");
        let after = sat.formation_error_max.unwrap();
        assert!(
            after > 1e-6 && after == m.formation_error_max,
            "{kind:?}: {sat:?} {}",
            m.formation_error_max
        );
        assert!(m.target_reached, "the team still arrives, late");
    }
}

#[test]
fn unicycles_are_offset_models_with_five_numbers() {
    let m = RobotModel::OffsetUnicycle(OffsetUnicycle { offset: 0.2, max_speed: None, max_turn_rate: None });
    assert_eq!(m.state_len(), 5);
    assert!(m.state_len() <= formation_core::robot::MAX_STATE_LEN);
    let bad =
        RobotModel::OffsetUnicycle(OffsetUnicycle { offset: 0.0, max_speed: None, max_turn_rate: None });
    assert_eq!(bad.check(), Err(("offset", 0.0, "a positive finite number")));
}
