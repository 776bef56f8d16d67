//! The split form of every method, composed in one process, equals its centralized matrix form
//! to 1e-12 (relative to the largest component) at random states, with constant and
//! time-varying lengths, and on the move (a moving target with (3.5), a moving obstacle, offset
//! unicycles with wheel limits).

#[path = "common/case1.rs"]
mod case1;
mod common;

use formation_core::method::{
    Composed, Independent, Lagrange, LagrangeParams, Method, MethodError, MethodKind, Penalty, PenaltyParams,
    Projection, ProjectionParams,
};
use formation_core::problem::Problem;
use formation_core::{Instant, Vec2};
use proptest::prelude::*;

fn compare(
    central: &mut dyn Method,
    split: &mut dyn Method,
    p: &Problem,
    at: Instant,
    x: &[f64],
    min_rcond: f64,
) -> Result<(), TestCaseError> {
    let mut a = vec![0.0; x.len()];
    let mut b = vec![0.0; x.len()];
    match central.rhs(p, at, x, &mut a) {
        // A random configuration can be singular for the chosen factorization; not this test's subject.
        Err(MethodError::IllConditioned { .. }) => {
            prop_assume!(false, "singular configuration");
        }
        r => r.map_err(|e| TestCaseError::fail(e.to_string()))?,
    }
    // Two formulations round differently; near a singular configuration the difference is
    // amplified by the condition number. The 1e-12 agreement is asserted where the factored
    // matrix is reasonably conditioned: rcond ≥ 5e-2 (Method III squares the amplification of
    // J_d into Sᵀ M S, so a J_d with rcond 1e-3 already costs six digits, and one at 1.2e-2 was seen to differ by 1e-12).
    // prop_assume makes proptest fail if too many cases are rejected, so the test cannot pass
    // vacuously.
    prop_assume!(central.last_rcond().is_none_or(|r| r >= min_rcond));
    split.rhs(p, at, x, &mut b).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let scale = a.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    for (k, (u, v)) in a.iter().zip(&b).enumerate() {
        prop_assert!(
            (u - v).abs() <= 1e-12 * scale,
            "component {k}: centralized {u}, split {v} (scale {scale}, rcond {:?})",
            central.last_rcond()
        );
    }
    Ok(())
}

prop_compose! {
    fn state()(n in 3usize..6)(
        q in prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64), n),
        v in prop::collection::vec((-2.0..2.0f64, -2.0..2.0f64), n),
        masses in prop::collection::vec(0.5..3.0f64, n),
        damping in prop::collection::vec(0.0..6.0f64, n),
        scale in prop::collection::vec(0.9..1.1f64, 2 * n - 3),
        t in 0.0..6.0f64,
        ramps in any::<bool>(),
    ) -> (Vec<Vec2>, Vec<Vec2>, Vec<f64>, Vec<f64>, Vec<f64>, f64, bool) {
        (q.into_iter().map(|(a, b)| Vec2::new(a, b)).collect(), v.into_iter().map(|(a, b)| Vec2::new(a, b)).collect(), masses, damping, scale, t, ramps)
    }
}

fn layout(q: &[Vec2], v: &[Vec2]) -> Vec<f64> {
    q.iter().zip(v).flat_map(|(q, v)| [q.x, q.y, v.x, v.y]).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn lagrange_split_equals_centralized((q, v, masses, damping, scale, t, ramps) in state()) {
        let p = common::problem(&q, &masses, &damping, &scale, ramps);
        let params = LagrangeParams { sigma: 25.0, beta: 10.0, rcond_min: 0.0 };
        let mut c = Lagrange::new(&p, params).unwrap();
        let mut s = Composed::new(Lagrange::new(&p, params).unwrap(), p.n());
        compare(&mut c, &mut s, &p, Instant { t, step_start: t * 0.99 }, &layout(&q, &v), 1e-2)?;
    }

    #[test]
    fn penalty_split_equals_centralized((q, v, masses, damping, scale, t, ramps) in state(), ks in 1.0..1e4f64, kd in 0.0..50.0f64) {
        let p = common::problem(&q, &masses, &damping, &scale, ramps);
        let m = p.formation.len();
        let params = PenaltyParams { k_s: (0..m).map(|k| ks * (1.0 + k as f64)).collect(), k_d: vec![kd; m] };
        let mut c = Penalty::new(&p, params.clone()).unwrap();
        let mut s = Composed::new(Penalty::new(&p, params).unwrap(), p.n());
        compare(&mut c, &mut s, &p, Instant { t, step_start: t }, &layout(&q, &v), 1e-2)?;
    }

    #[test]
    fn projection_split_equals_centralized((q, v, masses, damping, scale, t, ramps) in state(), sigma in 1.0..100.0f64, choice in 0usize..4) {
        let p = common::problem(&q, &masses, &damping, &scale, ramps);
        // 2n − m = 3 independent coordinates; three fixed choices and the automatic one.
        let independent = match choice {
            0 => Independent::Fixed(vec![0, 1, 2]),
            1 => Independent::Fixed(vec![0, 1, 3]),
            2 => Independent::Fixed(vec![1, 2, 5]),
            _ => Independent::Auto,
        };
        let params = ProjectionParams { sigma, independent, rcond_min: 0.0, repick_below: 5e-2 };
        let mut c = Projection::new(&p, params.clone()).unwrap();
        let mut s = Composed::new(Projection::new(&p, params).unwrap(), p.n());
        let mut x = layout(&q, &v);
        let mut init = vec![formation_core::method::RobotInit::default(); p.n()];
        for (r, i) in init.iter_mut().enumerate() {
            i.position = q[r];
            i.velocity = v[r];
        }
        c.init_state(&p, Instant::at(t), &init, &mut x).unwrap();
        compare(&mut c, &mut s, &p, Instant { t, step_start: t }, &x, 5e-2)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Chapter 7 case 1 on the move, at random states near the start and random instants (the
    /// stage at a waypoint's kink included, on the branch of its step).
    #[test]
    fn every_method_split_equals_centralized_on_the_move(
        dq in prop::collection::vec((-0.3..0.3f64, -0.3..0.3f64, -2.0..2.0f64, -2.0..2.0f64, -3.0..3.0f64), 3),
        t in 0.0..20.0f64, at_kink in any::<bool>(), kind in 0usize..3,
    ) {
        let (p, init) = case1::moving_problem();
        let kind = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection][kind];
        let mut c = case1::method(&p, kind, false);
        let mut s = case1::method(&p, kind, true);
        let mut x = vec![0.0; c.state_len()];
        let mut init = init.clone();
        for (i, d) in init.iter_mut().zip(&dq) {
            i.position += Vec2::new(d.0, d.1);
            i.velocity = Vec2::new(d.2, d.3);
            i.heading = d.4;
        }
        // The kink at 8.2505 s, evaluated as the last stage of the step that ends there.
        let at = if at_kink { Instant { t: 8.2505, step_start: 8.2495 } } else { Instant::at(t) };
        c.init_state(&p, at, &init, &mut x).unwrap();
        compare(c.as_mut(), s.as_mut(), &p, at, &x, 5e-2)?;
    }
}
