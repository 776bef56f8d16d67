//! Method I's sparse path (both forms) equals the dense matrix form (6.36) — `J` and `J̇` as full
//! m × 2n matrices, `J M⁻¹ Jᵀ` assembled densely and factored by the dense Cholesky — at random
//! states of triangle strips of 3 to 40 robots, and its condition estimate brackets the exact
//! reciprocal condition number computed from the dense inverse.

mod common;

use formation_core::linalg;
use formation_core::method::{Composed, Lagrange, LagrangeParams, Method, MethodError};
use formation_core::problem::Problem;
use formation_core::{Instant, Vec2};
use proptest::prelude::*;

const PARAMS: LagrangeParams = LagrangeParams { sigma: 25.0, beta: 10.0, rcond_min: 0.0 };

/// The dense reference: `ẋ` and the exact rcond of `J M⁻¹ Jᵀ`.
fn dense(p: &Problem, at: Instant, x: &[f64]) -> Option<(Vec<f64>, f64)> {
    let (n, m, cols) = (p.n(), p.formation.len(), 2 * p.n());
    let q: Vec<Vec2> = (0..n).map(|r| Vec2::new(x[4 * r], x[4 * r + 1])).collect();
    let v: Vec<Vec2> = (0..n).map(|r| Vec2::new(x[4 * r + 2], x[4 * r + 3])).collect();
    let f: Vec<Vec2> = (0..n).map(|r| p.command(q[r], v[r], at) - v[r] * p.robots[r].damping).collect();
    let (mut jac, mut jdot, mut c) = (vec![0.0; m * cols], vec![0.0; m * cols], vec![0.0; m]);
    p.formation.jacobian(&q, &mut jac);
    p.formation.jacobian_dot(&v, &mut jdot);
    p.formation.residuals(&q, at, &mut c);
    let coord = |w: &[Vec2], k: usize| if k.is_multiple_of(2) { w[k / 2].x } else { w[k / 2].y };
    let inv_m = |k: usize| 1.0 / p.robots[k / 2].mass;
    let mut a = vec![0.0; m * m];
    let mut b = vec![0.0; m];
    for i in 0..m {
        for j in 0..m {
            a[i * m + j] = (0..cols).map(|k| jac[i * cols + k] * inv_m(k) * jac[j * cols + k]).sum();
        }
        let jmf: f64 = (0..cols).map(|k| jac[i * cols + k] * inv_m(k) * coord(&f, k)).sum();
        let jv: f64 = (0..cols).map(|k| jac[i * cols + k] * coord(&v, k)).sum();
        let jdv: f64 = (0..cols).map(|k| jdot[i * cols + k] * coord(&v, k)).sum();
        let len = p.formation.edges()[i].length.eval(at);
        let c_t = -2.0 * len.c * len.c_dot;
        let c_tt = -2.0 * (len.c_dot * len.c_dot + len.c * len.c_ddot);
        b[i] = jmf + jdv + c_tt + PARAMS.beta * (jv + c_t) + PARAMS.sigma * c[i];
    }
    let norm = linalg::norm1(&a, m);
    linalg::cholesky(&mut a, m).ok()?;
    let rcond = linalg::rcond1(norm, m, &mut vec![0.0; m], |y| linalg::cholesky_solve(&a, m, y));
    linalg::cholesky_solve(&a, m, &mut b);
    let mut dx = vec![0.0; 4 * n];
    for k in 0..cols {
        let jtl: f64 = (0..m).map(|i| jac[i * cols + k] * b[i]).sum();
        let r = k / 2;
        dx[4 * r + k % 2] = coord(&v, k);
        dx[4 * r + 2 + k % 2] = (coord(&f, k) - jtl) * inv_m(k);
    }
    Some((dx, rcond))
}

prop_compose! {
    fn state()(n in 3usize..40)(
        jitter in prop::collection::vec((-0.3..0.3f64, -0.3..0.3f64), n),
        v in prop::collection::vec((-2.0..2.0f64, -2.0..2.0f64), n),
        masses in prop::collection::vec(0.5..3.0f64, n),
        damping in prop::collection::vec(0.0..6.0f64, n),
        scale in prop::collection::vec(0.9..1.1f64, 2 * n - 3),
        t in 0.0..6.0f64,
        ramps in any::<bool>(),
    ) -> (Vec<Vec2>, Vec<Vec2>, Vec<f64>, Vec<f64>, Vec<f64>, f64, bool) {
        // A perturbed zigzag strip: robot i at (i/2, i mod 2), so the strip is well conditioned
        // for the dense reference to be a fair judge.
        let q = jitter
            .iter()
            .enumerate()
            .map(|(i, &(dx, dy))| Vec2::new(i as f64 * 0.5 + dx, (i % 2) as f64 + dy))
            .collect();
        (q, v.into_iter().map(|(x, y)| Vec2::new(x, y)).collect(), masses, damping, scale, t, ramps)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn sparse_method_one_equals_the_dense_matrix_form((q, v, masses, damping, scale, t, ramps) in state()) {
        let p = common::problem(&q, &masses, &damping, &scale, ramps);
        let n = p.n();
        let mut x = vec![0.0; 4 * n];
        for r in 0..n {
            x[4 * r..4 * r + 4].copy_from_slice(&[q[r].x, q[r].y, v[r].x, v[r].y]);
        }
        let at = Instant { t, step_start: t };
        let Some((reference, exact)) = dense(&p, at, &x) else {
            return Err(TestCaseError::reject("dense factorization failed"));
        };
        prop_assume!(exact >= 1e-4);
        let scale = reference.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
        let tol = 1e-14 / exact * scale;
        let mut central = Lagrange::new(&p, PARAMS).unwrap();
        let mut split = Composed::new(Lagrange::new(&p, PARAMS).unwrap(), n);
        for m in [&mut central as &mut dyn Method, &mut split] {
            let mut dx = vec![0.0; 4 * n];
            match m.rhs(&p, at, &x, &mut dx) {
                Err(MethodError::IllConditioned { .. }) => prop_assert!(false, "sparse says singular"),
                r => r.map_err(|e| TestCaseError::fail(e.to_string()))?,
            }
            for (k, (a, b)) in reference.iter().zip(&dx).enumerate() {
                prop_assert!((a - b).abs() <= tol, "n = {n}, component {k}: dense {a}, sparse {b} (tol {tol:.1e})");
            }
            let est = m.last_rcond().unwrap();
            prop_assert!(est >= exact * (1.0 - 1e-9) && est <= 10.0 * exact, "n = {n}: rcond estimate {est}, exact {exact}");
        }
    }
}
