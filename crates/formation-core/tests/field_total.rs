//! The total field (3.1): sums of terms, clearance and free-space test.

use approx::assert_relative_eq;
use formation_core::field::{
    CompositeAttraction, Drive, Field, Firas, GeCui, NavigationFunction, Potential, PowerAttraction, Shape,
    Term,
};
use formation_core::{Mat2, Vec2};
use proptest::prelude::*;

fn three_terms() -> Field {
    let target = Vec2::new(1.5, -1.5);
    Field::new(vec![
        PowerAttraction::new(target, 1.0, 2.0).unwrap().into(),
        Firas::new(Shape::rect(Vec2::zeros(), Vec2::new(0.5, 1.0)).unwrap(), 2.0, 3.0).unwrap().into(),
        GeCui::new(Shape::disc(Vec2::new(2.0, 2.0), 0.5).unwrap(), 2.0, 2.5, target, 2.0).unwrap().into(),
    ])
}

proptest! {
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1 << 20,
        ..ProptestConfig::default()
    })]

    /// (3.1): value, gradient and Hessian of a 3-term field are the sums over its terms.
    #[test]
    fn field_is_the_sum_of_its_terms(x in -5.0..5.0f64, y in -5.0..5.0f64) {
        let field = three_terms();
        let q = Vec2::new(x, y);
        prop_assume!(field.is_free(q));
        let (mut v, mut g, mut h) = (0.0, Vec2::zeros(), Mat2::zeros());
        for t in &field.terms {
            v += t.value(q);
            g += t.gradient(q);
            h += t.hessian(q);
        }
        prop_assert!(g.norm() > 0.0);
        prop_assert!((field.value(q) - v).abs() <= 1e-14 * v.abs());
        prop_assert!((field.gradient(q) - g).norm() <= 1e-14 * g.norm());
        prop_assert!((field.hessian(q) - h).norm() <= 1e-14 * h.norm());
    }

    /// The clearance is the minimum over all obstacle surfaces, including the workspace circle
    /// measured inward; is_free ⇔ clearance > 0.
    #[test]
    fn clearance_is_the_nearest_surface(x in -8.0..8.0f64, y in -8.0..8.0f64) {
        let nf = NavigationFunction::new(
            Vec2::new(4.0, 0.0), 2.0, Vec2::zeros(), 6.0, vec![(Vec2::new(2.0, 0.0), 0.5)],
        ).unwrap();
        let disc = Shape::disc(Vec2::new(-3.0, 1.0), 1.0).unwrap();
        let field = Field::new(vec![
            Term::Navigation(nf),
            Term::Firas(Firas::new(disc, 1.0, 1.0).unwrap()),
        ]);
        let q = Vec2::new(x, y);
        let expect = (6.0 - q.norm())
            .min((q - Vec2::new(2.0, 0.0)).norm() - 0.5)
            .min((q - Vec2::new(-3.0, 1.0)).norm() - 1.0);
        let c = field.clearance(q).unwrap();
        prop_assert!((c - expect).abs() <= 1e-12, "{} vs {}", c, expect);
        prop_assert_eq!(field.is_free(q), expect > 0.0);
    }
}

proptest! {
    /// No input makes evaluation, clearance or a drive panic (NaN, ±∞, huge coordinates).
    #[test]
    fn evaluation_never_panics(x in proptest::num::f64::ANY, y in proptest::num::f64::ANY) {
        let q = Vec2::new(x, y);
        let nf = NavigationFunction::new(
            Vec2::new(4.0, 0.0), 0.7, Vec2::zeros(), 6.0, vec![(Vec2::new(2.0, 0.0), 0.5)],
        ).unwrap();
        let mut field = three_terms();
        field.terms.push(nf.into());
        field.terms.push(CompositeAttraction::new(Vec2::zeros(), 1.0, 2.0, 1.0, true).unwrap().into());
        field.terms.push(PowerAttraction::new(Vec2::zeros(), 1.0, 0.5).unwrap().into());
        let _ = (field.value(q), field.gradient(q), field.hessian(q), field.clearance(q));
        let _ = field.is_free(q);
        for t in &field.terms {
            let _ = (t.value(q), t.gradient(q), t.hessian(q), t.clearance(q));
        }
        for d in [
            Drive::Raw { k_f: 1.0 },
            Drive::Unit { k_f: 1.0, epsilon: 1e-3 },
            Drive::Search { k_f: 1.0, angles: 8, step: 0.01 },
        ] {
            let _ = d.command(&field, q);
        }
    }
}

/// At a point in the influence range of both repulsions every term contributes.
#[test]
fn all_three_terms_contribute() {
    let field = three_terms();
    let q = Vec2::new(1.0, 1.5);
    let sum: Vec2 = field.terms.iter().map(|t| t.gradient(q)).sum();
    for t in &field.terms {
        assert!(t.gradient(q).norm() > 1e-3, "{t:?}");
    }
    assert_relative_eq!(field.gradient(q), sum, max_relative = 1e-14);
}

#[test]
fn inside_an_obstacle_value_is_infinite_and_derivatives_nan() {
    let field = three_terms();
    let q = Vec2::new(0.1, 0.2);
    assert!(field.clearance(q).unwrap() < 0.0);
    assert!(!field.is_free(q));
    assert_eq!(field.value(q), f64::INFINITY);
    assert!(field.gradient(q).iter().all(|x| x.is_nan()));
    assert!(field.hessian(q).iter().all(|x| x.is_nan()));
    // A rectangle's inside distance is minus the distance to the nearest edge.
    assert_relative_eq!(field.clearance(q).unwrap(), -0.4, epsilon = 1e-15);
}

#[test]
fn attraction_only_fields_have_no_obstacles() {
    let field = Field::new(vec![
        PowerAttraction::new(Vec2::zeros(), 1.0, 2.0).unwrap().into(),
        CompositeAttraction::new(Vec2::zeros(), 1.0, 1.0, 2.0, false).unwrap().into(),
    ]);
    assert_eq!(field.clearance(Vec2::new(1e6, 0.0)), None);
    assert!(field.is_free(Vec2::new(1e6, 0.0)));
    assert!(!field.is_free(Vec2::new(f64::NAN, 0.0)));
    let empty = Field::default();
    assert_eq!(empty.value(Vec2::new(1.0, 1.0)), 0.0);
    assert_eq!(empty.gradient(Vec2::new(1.0, 1.0)), Vec2::zeros());
    assert_eq!(empty.clearance(Vec2::zeros()), None);
}

#[test]
fn clearance_propagates_nan() {
    let field = three_terms();
    assert!(field.clearance(Vec2::new(f64::NAN, 0.0)).unwrap().is_nan());
    assert!(!field.is_free(Vec2::new(f64::NAN, 0.0)));
}
