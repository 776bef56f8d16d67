//! The field at an instant: the gradients in q and v of Ge and Cui's (3.5) against central
//! differences, the moving terms' gradients against differences of their values, motions at
//! their kinks, the drive's u = −k_f (∇_q U + ∇_v U), and the navigation world checked along the
//! motion.

use formation_core::field::{
    CompositeAttraction, Drive, Field, FieldError, Firas, GeCui, NavigationFunction, Potential,
    PowerAttraction, Shape, Term, VelocityAttraction,
};
use formation_core::motion::Motion;
use formation_core::{Instant, Vec2};
use proptest::prelude::*;

/// Relative tolerance of the gradient checks.
const RTOL: f64 = 1e-6;

fn fd(f: impl Fn(Vec2) -> f64, x: Vec2, h: f64) -> Vec2 {
    let (ex, ey) = (Vec2::new(h, 0.0), Vec2::new(0.0, h));
    Vec2::new((f(x + ex) - f(x - ex)) / (2.0 * h), (f(x + ey) - f(x - ey)) / (2.0 * h))
}

/// The analytic gradient `a` against the difference quotient `n` (step `h` at a point of size
/// `size`, function of size `f`): relative error, with the rounding floor of the quotient.
fn close(a: Vec2, n: Vec2, f: f64, size: f64, h: f64) -> Result<(), TestCaseError> {
    let floor = 300.0 * f64::EPSILON * (f.abs() + a.norm() * (size + 1.0)) / h;
    let err = (a - n).norm();
    prop_assert!(
        err <= RTOL * a.norm() + floor,
        "analytic {a:?}, numeric {n:?}, error {err:e}, floor {floor:e}"
    );
    Ok(())
}

/// A polyline at 0.5 m/s: (0, 0) → (5, 0) over [0, 10], → (5, 5) over [10, 20], then held.
fn polyline() -> Motion {
    Motion::Waypoints(vec![(0.0, Vec2::zeros()), (10.0, Vec2::new(5.0, 0.0)), (20.0, Vec2::new(5.0, 5.0))])
}

fn pt() -> impl Strategy<Value = Vec2> {
    (-6.0..6.0f64, -6.0..6.0f64).prop_map(|(x, y)| Vec2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// (3.5): ∇_q U and ∇_v U against central differences in q and in v, for exponents m and n
    /// on both sides of 2, at any time of the target's path (kinks excluded by a margin).
    #[test]
    fn velocity_term_gradients_in_q_and_v(
        q in pt(), v in pt(), t in 0.0..25.0f64, m in 1.2..3.5f64, n in 1.2..3.5f64,
        ap in 0.1..3.0f64, av in 0.1..3.0f64,
    ) {
        prop_assume!((t - 10.0).abs() > 1e-3 && (t - 20.0).abs() > 1e-3);
        let u = VelocityAttraction::new(polyline(), ap, m, av, n).unwrap();
        let at = Instant::at(t);
        let target = polyline().at(at);
        // Away from the exponents' singular points q = q_t, v = v_t.
        prop_assume!((q - target.position).norm() > 0.05 && (v - target.velocity).norm() > 0.05);
        let h = 1e-5;
        let gq = u.gradient_at(q, at);
        close(gq, fd(|x| u.value_at(x, v, at), q, h), u.value_at(q, v, at), q.norm(), h)?;
        let gv = u.velocity_gradient_at(v, at);
        close(gv, fd(|x| u.value_at(q, x, at), v, h), u.value_at(q, v, at), v.norm(), h)?;
        // The velocity part vanishes once the robot moves with the target.
        prop_assert_eq!(u.velocity_gradient_at(target.velocity, at), Vec2::zeros());
    }

    /// Every term with a moving target or obstacle: ∇U at the instant against differences of U
    /// at the instant (the field frozen at `t`).
    #[test]
    fn moving_terms_gradients(q in pt(), t in 0.0..25.0f64) {
        prop_assume!((t - 10.0).abs() > 1e-3 && (t - 20.0).abs() > 1e-3);
        let at = Instant::at(t);
        let crossing = Motion::Linear { start: Vec2::new(2.0, -4.0), velocity: Vec2::new(0.0, 0.4) };
        let terms: Vec<Term> = vec![
            PowerAttraction::new(Vec2::zeros(), 1.3, 2.5).unwrap().moving(polyline()).unwrap().into(),
            CompositeAttraction::new(Vec2::zeros(), 0.7, 0.7, 1.5, false).unwrap().moving(polyline()).unwrap().into(),
            Firas::new(Shape::disc(Vec2::zeros(), 0.5).unwrap(), 2.0, 3.0).unwrap().moving(crossing.clone()).unwrap().into(),
            GeCui::new(Shape::rect(Vec2::zeros(), Vec2::new(0.4, 0.3)).unwrap(), 2.0, 3.0, Vec2::new(0.0, 3.0), 2.0)
                .unwrap()
                .moving(crossing.clone(), polyline().shifted(Vec2::new(0.0, 3.0)))
                .unwrap()
                .into(),
            NavigationFunction::new(Vec2::zeros(), 2.0, Vec2::new(2.0, 2.0), 12.0, vec![(Vec2::new(2.0, -4.0), 0.6)])
                .unwrap()
                .moving(polyline(), vec![crossing])
                .unwrap()
                .into(),
        ];
        for term in &terms {
            // Away from obstacle surfaces, the FIRAS/Ge–Cui influence boundary and the target.
            if let Some(cl) = term.clearance_at(q, at) {
                prop_assume!(cl > 0.05 && (cl - 3.0).abs() > 0.05);
            }
            prop_assume!((q - polyline().position(at)).norm() > 0.05);
            prop_assume!((q - polyline().position(at) - Vec2::new(0.0, 3.0)).norm() > 0.05);
            let h = 1e-6;
            let v = Vec2::zeros();
            let g = term.gradient_at(q, at);
            close(g, fd(|x| term.value_at(x, v, at), q, h), term.value_at(q, v, at), q.norm(), h)?;
        }
    }

    /// Fixed motions are the static terms exactly: the field at any instant equals the
    /// [`Potential`] the chapter 5 and 7 cases use, bit for bit.
    #[test]
    fn fixed_motions_are_the_static_field(q in pt(), t in 0.0..25.0f64) {
        let field = Field::new(vec![
            PowerAttraction::new(Vec2::new(1.0, 0.5), 1.0, 2.0).unwrap().into(),
            Firas::new(Shape::disc(Vec2::new(3.0, 3.0), 0.5).unwrap(), 2.0, 2.0).unwrap().into(),
            NavigationFunction::new(Vec2::new(1.0, 0.5), 1.6, Vec2::zeros(), 8.0, vec![(Vec2::new(-2.0, 1.0), 1.0)])
                .unwrap()
                .into(),
        ]);
        let at = Instant { t, step_start: t * 0.9 };
        prop_assert_eq!(field.value_at(q, Vec2::new(1.0, 1.0), at).to_bits(), field.value(q).to_bits());
        let (a, b) = (field.gradient_at(q, at), field.gradient(q));
        prop_assert_eq!((a.x.to_bits(), a.y.to_bits()), (b.x.to_bits(), b.y.to_bits()));
        prop_assert_eq!(field.clearance_at(q, at).map(f64::to_bits), field.clearance(q).map(f64::to_bits));
        prop_assert_eq!(field.velocity_gradient_at(q, at), None);
    }
}

/// A waypoint path at its kinks: continuous in position; a stage evaluated at the kink sees the
/// segment of its step (left velocity for the step ending there, right for the one starting
/// there); one-sided differences of the position on each side are those velocities.
#[test]
fn motion_at_its_kinks() {
    let m = polyline();
    let kink = 10.0;
    let left = m.at(Instant { t: kink, step_start: kink - 1e-3 });
    let right = m.at(Instant::at(kink));
    assert_eq!(left.position, right.position, "continuous at the kink");
    assert_eq!(left.velocity, Vec2::new(0.5, 0.0));
    assert_eq!(right.velocity, Vec2::new(0.0, 0.5));
    let h = 1e-4;
    let back = (m.position(Instant::at(kink)) - m.position(Instant::at(kink - h))) / h;
    let ahead = (m.position(Instant::at(kink + h)) - m.position(Instant::at(kink))) / h;
    assert!((back - left.velocity).norm() < 1e-9 && (ahead - right.velocity).norm() < 1e-9, "{back} {ahead}");
    // Held after the last waypoint.
    assert_eq!(m.at(Instant::at(20.0)).velocity, Vec2::zeros());
    assert_eq!(m.position(Instant::at(99.0)), Vec2::new(5.0, 5.0));
    // The velocity term's ∇_v U jumps with the target's velocity at the kink, on the step's side.
    let u = VelocityAttraction::new(m, 1.0, 2.0, 0.5, 2.0).unwrap();
    let v = Vec2::new(0.3, 0.3);
    assert_eq!(
        u.velocity_gradient_at(v, Instant { t: kink, step_start: kink - 1e-3 }),
        (v - left.velocity) * 1.0
    );
    assert_eq!(u.velocity_gradient_at(v, Instant::at(kink)), (v - right.velocity) * 1.0);
}

/// Ge and Cui's force u = −k_f (∇_q U + ∇_v U) under the raw drive; the unit drive normalizes
/// the sum.
#[test]
fn drive_adds_the_velocity_gradient() {
    let u = VelocityAttraction::new(polyline(), 0.5, 2.0, 0.25, 2.0).unwrap();
    let field = Field::new(vec![u.clone().into()]);
    let (q, v, at) = (Vec2::new(1.0, -2.0), Vec2::new(0.1, 0.7), Instant::at(3.0));
    let g = u.gradient_at(q, at) + u.velocity_gradient_at(v, at);
    // α_p ∇‖q − q_t‖² = 2 α_p (q − q_t), α_v ∇‖v − v_t‖² = 2 α_v (v − v_t), at t = 3 the target is
    // at (1.5, 0) moving at (0.5, 0).
    let expect = (q - Vec2::new(1.5, 0.0)) * 1.0 + (v - Vec2::new(0.5, 0.0)) * 0.5;
    assert!((g - expect).norm() < 1e-15, "{g} {expect}");
    assert_eq!(Drive::Raw { k_f: 10.0 }.command_at(&field, q, v, at), g * -10.0);
    let unit = Drive::Unit { k_f: 10.0, epsilon: 1e-12 }.command_at(&field, q, v, at);
    assert!((unit - g.normalize() * -10.0).norm() < 1e-12, "{unit}");
    // The static view of the term is its position part.
    assert_eq!(u.gradient(Vec2::new(1.0, 1.0)), Vec2::new(1.0, 1.0));
}

/// The navigation function's world along the motion: an obstacle drifting out of the workspace
/// and into another is named with each violation at the instant it holds.
#[test]
fn navigation_violations_along_the_motion() {
    let nf = NavigationFunction::new(
        Vec2::zeros(),
        1.6,
        Vec2::zeros(),
        6.0,
        vec![(Vec2::new(3.0, 0.0), 1.0), (Vec2::new(-3.0, 0.0), 1.0)],
    )
    .unwrap()
    .moving(
        Motion::Fixed(Vec2::zeros()),
        vec![
            Motion::Linear { start: Vec2::new(3.0, 0.0), velocity: Vec2::new(1.0, 0.0) },
            Motion::Fixed(Vec2::new(-3.0, 0.0)),
        ],
    )
    .unwrap();
    assert!(nf.violations_at(Instant::at(1.0)).is_empty());
    let late = nf.violations_at(Instant::at(2.5));
    assert!(
        matches!(late[..], [FieldError::ObstacleOutsideWorkspace { index: 0, reach, workspace_radius: 6.0 }] if (reach - 6.5).abs() < 1e-12),
        "{late:?}"
    );
    // Moving the target into an obstacle.
    let into = nf.clone().moving(
        Motion::Linear { start: Vec2::zeros(), velocity: Vec2::new(-1.0, 0.0) },
        vec![Motion::Fixed(Vec2::new(3.0, 0.0)), Motion::Fixed(Vec2::new(-3.0, 0.0))],
    );
    let into = into.unwrap();
    assert!(matches!(
        into.violations_at(Instant::at(2.5))[..],
        [FieldError::TargetInObstacle { index: 1, .. }]
    ));
    // The function re-centres at the moving target: 0 there.
    assert_eq!(into.value_at(Vec2::new(-1.0, 0.0), Instant::at(1.0)), 0.0);
}
