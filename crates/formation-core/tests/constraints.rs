//! The constraint Jacobian J and its time derivative J̇ against central differences, and the
//! velocity-level identity Ċ = J q̇ + C_t.

mod common;

use formation_core::{Instant, Vec2};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn jacobian_and_its_derivative_match_central_differences(
        n in 3usize..6,
        raw in prop::collection::vec(-5.0..5.0f64, 20),
        vel in prop::collection::vec(-2.0..2.0f64, 20),
        t in 0.2..5.0f64,
    ) {
        let q: Vec<Vec2> = (0..n).map(|r| Vec2::new(raw[2 * r], raw[2 * r + 1])).collect();
        let v: Vec<Vec2> = (0..n).map(|r| Vec2::new(vel[2 * r], vel[2 * r + 1])).collect();
        let p = common::problem(&q, &[1.0], &[0.0], &[1.05, 0.95], true);
        let f = &p.formation;
        let (m, cols) = (f.len(), 2 * n);
        let at = Instant { t, step_start: t };
        let mut jac = vec![0.0; m * cols];
        f.jacobian(&q, &mut jac);
        let h = 1e-6;
        let mut cp = vec![0.0; m];
        let mut cm = vec![0.0; m];
        for c in 0..cols {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[c / 2][c % 2] += h;
            qm[c / 2][c % 2] -= h;
            f.residuals(&qp, at, &mut cp);
            f.residuals(&qm, at, &mut cm);
            for a in 0..m {
                let fd = (cp[a] - cm[a]) / (2.0 * h);
                prop_assert!((fd - jac[a * cols + c]).abs() < 1e-6 * (1.0 + fd.abs()), "J[{a},{c}] = {} vs {fd}", jac[a * cols + c]);
            }
        }
        // J̇ = d/dt J(q + t v): central difference of J along v.
        let mut jdot = vec![0.0; m * cols];
        f.jacobian_dot(&v, &mut jdot);
        let qp: Vec<Vec2> = q.iter().zip(&v).map(|(q, v)| q + v * h).collect();
        let qm: Vec<Vec2> = q.iter().zip(&v).map(|(q, v)| q - v * h).collect();
        let mut jp = vec![0.0; m * cols];
        let mut jm = vec![0.0; m * cols];
        f.jacobian(&qp, &mut jp);
        f.jacobian(&qm, &mut jm);
        for k in 0..m * cols {
            let fd = (jp[k] - jm[k]) / (2.0 * h);
            prop_assert!((fd - jdot[k]).abs() < 1e-6 * (1.0 + fd.abs()));
        }
        // Ċ and C̈ along the motion q(t) + v τ: d/dτ C(q + v τ, t + τ) = J v + C_t, and
        // d²/dτ² = J̇ v + C_tt (straight-line motion, so q̈ = 0).
        for e in 0..m {
            let edge = &f.edges()[e];
            let ev = f.eval_edge(e, q[edge.i], q[edge.j], v[edge.i], v[edge.j], at);
            let c_at = |tau: f64| {
                let a = Instant { t: t + tau, step_start: t };
                let len = edge.length.eval(a).c;
                ((q[edge.i] + v[edge.i] * tau) - (q[edge.j] + v[edge.j] * tau)).norm_squared() - len * len
            };
            let h = 1e-4;
            let d1 = (c_at(h) - c_at(-h)) / (2.0 * h);
            let d2 = (c_at(h) - 2.0 * c_at(0.0) + c_at(-h)) / (h * h);
            prop_assert!((d1 - ev.c_dot).abs() < 1e-6 * (1.0 + d1.abs()), "Ċ {} vs {d1}", ev.c_dot);
            prop_assert!((d2 - (ev.jdot_v + ev.c_tt)).abs() < 1e-4 * (1.0 + d2.abs()), "C̈ {} vs {d2}", ev.jdot_v + ev.c_tt);
        }
    }
}

#[test]
fn a_group_without_constraints_has_formation_error_plus_zero() {
    // An empty f64 sum is −0.0; summaries of free groups must say 0, not -0.
    let f = formation_core::formation::Formation::none(3);
    let q = [Vec2::new(0.0, 0.0); 3];
    let e = f.formation_error(&q, Instant::at(0.0));
    assert!(e == 0.0 && e.is_sign_positive(), "{e:?}");
}
