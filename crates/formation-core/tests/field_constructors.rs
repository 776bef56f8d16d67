//! The validating constructors reject every invalid parameter with the right [`FieldError`].

use formation_core::field::{
    CompositeAttraction, Drive, FieldError, Firas, GeCui, NavigationFunction, PowerAttraction, Shape,
};
use formation_core::Vec2;
use proptest::prelude::*;

fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

fn non_positive(name: &'static str, value: f64) -> FieldError {
    FieldError::NonPositive { name, value }
}

/// The Fig. 4-2 obstacles.
fn four_obstacles() -> Vec<(Vec2, f64)> {
    vec![(v(2.0, 0.0), 0.5), (v(-2.0, 0.0), 0.5), (v(0.0, 2.0), 0.5), (v(0.0, -2.0), 0.5)]
}

#[test]
fn power_attraction() {
    assert!(PowerAttraction::new(v(1.0, 2.0), 1.0, 2.0).is_ok());
    let err = PowerAttraction::new(v(0.0, 0.0), 0.0, 2.0).unwrap_err();
    assert_eq!(err, non_positive("xi", 0.0));
    let err = PowerAttraction::new(v(0.0, 0.0), 1.0, -1.0).unwrap_err();
    assert_eq!(err, non_positive("m", -1.0));
    let err = PowerAttraction::new(v(f64::NAN, 0.0), 1.0, 2.0).unwrap_err();
    assert!(matches!(err, FieldError::NonFinite { name: "target.x", .. }), "{err:?}");
    let err = PowerAttraction::new(v(0.0, 0.0), f64::INFINITY, 2.0).unwrap_err();
    assert!(matches!(err, FieldError::NonFinite { name: "xi", .. }), "{err:?}");
}

#[test]
fn composite_attraction_continuity() {
    // The thesis's own example, ξ = 3 and k = 1.5, jumps at d = s (THESIS_NOTES item 8).
    let err = CompositeAttraction::new(v(0.0, 0.0), 3.0, 1.5, 1.0, false).unwrap_err();
    assert_eq!(err, FieldError::Discontinuous { xi: 3.0, k: 1.5 });
    assert!(err.to_string().contains("(3.4)"));
    let p = CompositeAttraction::new(v(0.0, 0.0), 3.0, 1.5, 1.0, true).unwrap();
    assert!(p.allows_discontinuity());
    assert!(CompositeAttraction::new(v(0.0, 0.0), 2.0, 2.0 * (1.0 + 1e-13), 1.0, false).is_ok());
    assert!(CompositeAttraction::new(v(0.0, 0.0), 2.0, 2.0 * (1.0 + 1e-9), 1.0, false).is_err());
    let err = CompositeAttraction::new(v(0.0, 0.0), 1.0, 1.0, 0.0, false).unwrap_err();
    assert_eq!(err, non_positive("s", 0.0));
    let err = CompositeAttraction::new(v(0.0, 0.0), 1.0, -1.0, 1.0, true).unwrap_err();
    assert_eq!(err, non_positive("k", -1.0));
}

#[test]
fn shapes_and_repulsions() {
    assert_eq!(Shape::disc(v(0.0, 0.0), 0.0).unwrap_err(), non_positive("radius", 0.0));
    assert_eq!(Shape::rect(v(0.0, 0.0), v(1.0, -0.5)).unwrap_err(), non_positive("half_extents.y", -0.5));
    let bad = Shape::Disc { center: v(0.0, 0.0), radius: -1.0 };
    assert_eq!(Firas::new(bad, 1.0, 1.0).unwrap_err(), non_positive("radius", -1.0));
    let disc = Shape::disc(v(0.0, 0.0), 1.0).unwrap();
    assert_eq!(Firas::new(disc, 0.0, 1.0).unwrap_err(), non_positive("eta", 0.0));
    assert_eq!(Firas::new(disc, 1.0, -2.0).unwrap_err(), non_positive("rho0", -2.0));
    assert_eq!(GeCui::new(disc, 1.0, 2.0, v(5.0, 0.0), 0.0).unwrap_err(), non_positive("n", 0.0));
    let err = GeCui::new(disc, 1.0, 2.0, v(0.5, 0.0), 2.0).unwrap_err();
    assert!(
        matches!(err, FieldError::TargetInObstacle { index: 0, clearance, .. } if clearance == -0.5),
        "{err:?}"
    );
    assert!(GeCui::new(disc, 1.0, 2.0, v(1.5, 0.0), 2.0).is_ok());
}

#[test]
fn navigation_accepts_the_thesis_worlds() {
    assert!(NavigationFunction::new(v(4.0, 0.0), 1.0, v(0.0, 0.0), 6.0, four_obstacles()).is_ok());
    let case3 = vec![(v(-3.0, -1.0), 0.5), (v(0.0, 1.0), 0.5), (v(0.0, 3.0), 0.5), (v(0.0, 4.1), 0.5)];
    assert!(NavigationFunction::new(v(15.0, 15.0), 3.6, v(0.0, 0.0), 25.0, case3).is_ok());
}

#[test]
fn navigation_rejects_bad_parameters() {
    let nf = |t: Vec2, kappa: f64, r0: f64, obs: Vec<(Vec2, f64)>| {
        NavigationFunction::new(t, kappa, v(0.0, 0.0), r0, obs).unwrap_err()
    };
    let t = v(4.0, 0.0);
    assert_eq!(nf(t, 0.0, 6.0, four_obstacles()), non_positive("kappa", 0.0));
    assert_eq!(nf(t, -2.0, 6.0, four_obstacles()), non_positive("kappa", -2.0));
    assert_eq!(nf(t, 1.0, 0.0, four_obstacles()), non_positive("workspace_radius", 0.0));

    // Obstacle radius ≤ 0.
    let mut obs = four_obstacles();
    obs[2].1 = 0.0;
    let err = nf(t, 1.0, 6.0, obs);
    assert!(matches!(err, FieldError::InvalidObstacle { index: 2, .. }), "{err:?}");

    // (4.10): ‖q_i‖ + r_i < r_0; an obstacle touching the workspace circle is rejected.
    let mut obs = four_obstacles();
    obs[1] = (v(-5.5, 0.0), 0.5);
    let err = nf(t, 1.0, 6.0, obs);
    assert_eq!(err, FieldError::ObstacleOutsideWorkspace { index: 1, reach: 6.0, workspace_radius: 6.0 });
    assert!(err.to_string().contains("(4.10)"));

    // (4.11): ‖q_i − q_j‖ > r_i + r_j; touching obstacles are rejected.
    let mut obs = four_obstacles();
    obs[3] = (v(2.0, 1.0), 0.5);
    let err = nf(t, 1.0, 6.0, obs);
    assert_eq!(err, FieldError::ObstaclesOverlap { a: 0, b: 3, distance: 1.0, radii_sum: 1.0 });
    assert!(err.to_string().contains("(4.11)"));

    // Target inside an obstacle, on its surface, outside the workspace.
    let err = nf(v(2.0, 0.2), 1.0, 6.0, four_obstacles());
    assert!(matches!(err, FieldError::TargetInObstacle { index: 0, .. }), "{err:?}");
    let err = nf(v(0.0, 2.5), 1.0, 6.0, four_obstacles());
    assert!(matches!(err, FieldError::TargetInObstacle { index: 2, .. }), "{err:?}");
    let err = nf(v(7.0, 0.0), 1.0, 6.0, four_obstacles());
    assert!(matches!(err, FieldError::TargetOutsideWorkspace { .. }), "{err:?}");
}

#[test]
fn drive_validation() {
    assert!(Drive::Raw { k_f: 10.0 }.validate().is_ok());
    assert_eq!(Drive::Raw { k_f: 0.0 }.validate().unwrap_err(), non_positive("k_f", 0.0));
    assert_eq!(Drive::Unit { k_f: 1.0, epsilon: 0.0 }.validate().unwrap_err(), non_positive("epsilon", 0.0));
    assert_eq!(
        Drive::Search { k_f: 1.0, angles: 2, step: 0.01 }.validate().unwrap_err(),
        FieldError::TooFewAngles { value: 2, min: 3 }
    );
    assert_eq!(
        Drive::Search { k_f: 1.0, angles: 360, step: -0.01 }.validate().unwrap_err(),
        non_positive("step", -0.01)
    );
    assert!(Drive::Search { k_f: 25.0, angles: 360, step: 0.01 }.validate().is_ok());
}

#[test]
fn messages_name_parameter_value_and_range() {
    let msg = PowerAttraction::new(v(0.0, 0.0), -3.5, 2.0).unwrap_err().to_string();
    assert!(msg.contains("xi") && msg.contains("-3.5") && msg.contains("> 0"), "{msg}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1 << 20,
        ..ProptestConfig::default()
    })]

    /// Any world whose obstacles break (4.10) or (4.11) is rejected; κ ≤ 0 always is.
    #[test]
    fn random_invalid_worlds_are_rejected(
        kappa in -5.0..5.0f64,
        obs in proptest::collection::vec(((-10.0..10.0f64, -10.0..10.0f64), 0.1..3.0f64), 0..5),
    ) {
        let obs: Vec<(Vec2, f64)> = obs.into_iter().map(|((x, y), r)| (v(x, y), r)).collect();
        let r0 = 10.0;
        let inside = obs.iter().all(|&(c, r)| c.norm() + r < r0);
        let disjoint = obs.iter().enumerate().all(|(i, &(a, ra))| {
            obs.iter().skip(i + 1).all(|&(b, rb)| (a - b).norm() > ra + rb)
        });
        let target = v(9.95, 0.0);
        let target_free = obs.iter().all(|&(c, r)| (target - c).norm() > r);
        let res = NavigationFunction::new(target, kappa, v(0.0, 0.0), r0, obs);
        let ok = kappa > 0.0 && inside && disjoint && target_free;
        prop_assert_eq!(res.is_ok(), ok, "{:?}", res.err());
        if let Err(e) = res {
            match e {
                FieldError::NonPositive { name: "kappa", .. } => prop_assert!(kappa <= 0.0),
                FieldError::ObstacleOutsideWorkspace { .. } => prop_assert!(!inside),
                FieldError::ObstaclesOverlap { .. } => prop_assert!(!disjoint),
                FieldError::TargetInObstacle { .. } => prop_assert!(!target_free),
                other => prop_assert!(false, "unexpected {:?}", other),
            }
        }
    }
}
