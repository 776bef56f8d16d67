//! The command laws of [`Drive`]: raw gradient (7.20), unit descent direction, App. A.2 search.

use formation_core::field::{
    Drive, Field, Firas, NavigationFunction, Potential, PowerAttraction, Shape, Term,
};
use formation_core::Vec2;
use proptest::prelude::*;

/// A quadratic well at `target` (m = 2) plus a FIRAS disc of radius 1 at (3, 3).
fn well_and_disc(target: Vec2) -> Field {
    Field::new(vec![
        Term::Attraction(PowerAttraction::new(target, 1.0, 2.0).unwrap()),
        Term::Firas(Firas::new(Shape::disc(Vec2::new(3.0, 3.0), 1.0).unwrap(), 2.0, 2.0).unwrap()),
    ])
}

fn fig_4_2(kappa: f64) -> NavigationFunction {
    let obstacles = [(2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0)]
        .iter()
        .map(|&(x, y)| (Vec2::new(x, y), 0.5))
        .collect();
    NavigationFunction::new(Vec2::new(4.0, 0.0), kappa, Vec2::zeros(), 6.0, obstacles).unwrap()
}

/// Angle in degrees between u and −∇U.
fn angle_to_descent(u: Vec2, g: Vec2) -> f64 {
    let c = (u.dot(&-g) / (u.norm() * g.norm())).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

/// The A.2 search with 360 directions is within 1° of −∇U wherever the field is smooth on the
/// scale of the step: the best probe deviates from −∇U by at most step·‖∇²U‖/‖∇U‖ radians
/// (second-order term), plus 0.5° of angular resolution.
fn check_search<P: Potential>(p: &P, q: Vec2, step: f64) -> Result<(), TestCaseError> {
    let g = p.gradient(q);
    prop_assume!(g.norm() > 1e-6 && step * p.hessian(q).norm() < 0.008 * g.norm());
    let drive = Drive::Search { k_f: 7.0, angles: 360, step };
    let u = drive.command(p, q);
    prop_assert!((u.norm() - 7.0).abs() < 1e-12, "|u| = {}", u.norm());
    let angle = angle_to_descent(u, g);
    prop_assert!(angle <= 1.0, "search direction {angle}° off -grad at {q:?}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1 << 20,
        ..ProptestConfig::default()
    })]

    #[test]
    fn search_follows_descent_in_well(x in -6.0..6.0f64, y in -6.0..6.0f64) {
        let field = well_and_disc(Vec2::new(-1.0, 0.5));
        let q = Vec2::new(x, y);
        prop_assume!(field.clearance(q).unwrap() > 0.1);
        check_search(&field, q, 0.01)?;
    }

    #[test]
    fn search_follows_descent_in_navigation_function(kappa in 1.0..5.0f64, r in 0.0..5.9f64,
                                                     t in 0.0..std::f64::consts::TAU) {
        let nf = fig_4_2(kappa);
        let q = Vec2::new(t.cos(), t.sin()) * r;
        prop_assume!(nf.clearance(q) > 0.05);
        check_search(&nf, q, 1e-3)?;
    }

    /// Unit: |u| ≈ k_f away from critical points, along −∇U.
    #[test]
    fn unit_has_magnitude_k_f_along_descent(x in -6.0..6.0f64, y in -6.0..6.0f64,
                                            k_f in 0.1..30.0f64) {
        let field = well_and_disc(Vec2::new(-1.0, 0.5));
        let q = Vec2::new(x, y);
        prop_assume!(field.clearance(q).unwrap() > 0.0);
        let g = field.gradient(q);
        prop_assume!(g.norm() > 1e-2);
        let u = Drive::Unit { k_f, epsilon: 1e-6 }.command(&field, q);
        prop_assert!((u.norm() - k_f).abs() <= 1e-8 * k_f, "|u| = {}, k_f = {}", u.norm(), k_f);
        prop_assert!(angle_to_descent(u, g) < 1e-5);
        let raw = Drive::Raw { k_f }.command(&field, q);
        prop_assert_eq!(raw, g * -k_f);
    }
}

#[test]
fn unit_is_regularised_at_critical_points() {
    let target = Vec2::new(-1.0, 0.5);
    let field = well_and_disc(target);
    let drive = Drive::Unit { k_f: 10.0, epsilon: 1e-3 };
    assert_eq!(drive.command(&field, target), Vec2::zeros());
    // Within ε of the critical point the command shrinks to k_f |∇U| / ε at most.
    let q = target + Vec2::new(1e-6, 0.0);
    let g = field.gradient(q).norm();
    assert!(drive.command(&field, q).norm() <= 10.0 * g / 1e-3);
}

#[test]
fn search_is_zero_at_the_minimum_of_a_quadratic_well() {
    let target = Vec2::new(0.3, -0.7);
    let well = PowerAttraction::new(target, 1.0, 2.0).unwrap();
    let drive = Drive::Search { k_f: 10.0, angles: 360, step: 0.01 };
    assert_eq!(drive.command(&well, target), Vec2::zeros());
}

#[test]
fn search_starts_at_angle_zero_counter_clockwise() {
    let drive = Drive::Search { k_f: 2.0, angles: 360, step: 0.01 };
    let east = PowerAttraction::new(Vec2::new(100.0, 0.0), 1.0, 2.0).unwrap();
    assert_eq!(drive.command(&east, Vec2::zeros()), Vec2::new(2.0, 0.0));
    let north = PowerAttraction::new(Vec2::new(0.0, 100.0), 1.0, 2.0).unwrap();
    let u = drive.command(&north, Vec2::zeros());
    assert!((u - Vec2::new(0.0, 2.0)).norm() < 1e-12, "{u:?}");
    // With 4 directions a target at 100° is reached through the direction at 90°.
    let drive4 = Drive::Search { k_f: 1.0, angles: 4, step: 0.01 };
    let t = Vec2::new(100f64.to_radians().cos(), 100f64.to_radians().sin()) * 50.0;
    let p = PowerAttraction::new(t, 1.0, 2.0).unwrap();
    let u = drive4.command(&p, Vec2::zeros());
    assert!((u - Vec2::new(0.0, 1.0)).norm() < 1e-12, "{u:?}");
}

#[test]
fn non_finite_fields_give_non_finite_commands() {
    let field = well_and_disc(Vec2::new(-1.0, 0.5));
    let inside = Vec2::new(3.2, 3.1);
    assert!(field.clearance(inside).unwrap() < 0.0);
    for drive in [
        Drive::Raw { k_f: 1.0 },
        Drive::Unit { k_f: 1.0, epsilon: 1e-3 },
        Drive::Search { k_f: 1.0, angles: 36, step: 0.01 },
    ] {
        let u = drive.command(&field, inside);
        assert!(!(u.x.is_finite() && u.y.is_finite()), "{drive:?}: {u:?}");
    }
}

#[test]
fn k_f_accessor() {
    assert_eq!(Drive::Raw { k_f: 3.0 }.k_f(), 3.0);
    assert_eq!(Drive::Unit { k_f: 25.0, epsilon: 1e-9 }.k_f(), 25.0);
    assert_eq!(Drive::Search { k_f: 6.0, angles: 360, step: 0.01 }.k_f(), 6.0);
}
