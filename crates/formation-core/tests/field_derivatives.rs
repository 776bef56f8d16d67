//! Analytic gradients and Hessians of every potential term against central differences, at
//! random points of the free space away from the places where the term is not C² (obstacle
//! surfaces, the FIRAS influence boundary ρ₀, the target for singular exponents, the region
//! boundaries of a rectangle's distance function).

use formation_core::field::{
    CompositeAttraction, Firas, GeCui, NavigationFunction, Potential, PowerAttraction, Shape,
};
use formation_core::{Mat2, Vec2};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Relative tolerance of the gradient check.
const GRAD_RTOL: f64 = 1e-6;
/// Relative tolerance of the Hessian check (Frobenius norm).
const HESS_RTOL: f64 = 1e-6;
/// Points closer than this (in units of the local length scale) to a non-smooth place are
/// rejected.
const MARGIN: f64 = 1e-3;
/// Finite-difference step as a fraction of the local length scale.
const STEP: f64 = 1e-4;

fn fd_gradient(f: impl Fn(Vec2) -> f64, q: Vec2, h: f64) -> Vec2 {
    let (ex, ey) = (Vec2::new(h, 0.0), Vec2::new(0.0, h));
    Vec2::new((f(q + ex) - f(q - ex)) / (2.0 * h), (f(q + ey) - f(q - ey)) / (2.0 * h))
}

fn fd_jacobian(g: impl Fn(Vec2) -> Vec2, q: Vec2, h: f64) -> Mat2 {
    let (ex, ey) = (Vec2::new(h, 0.0), Vec2::new(0.0, h));
    let cx = (g(q + ex) - g(q - ex)) / (2.0 * h);
    let cy = (g(q + ey) - g(q - ey)) / (2.0 * h);
    Mat2::from_columns(&[cx, cy])
}

/// ∇f against central differences of f with step `scale · STEP`; the absolute floor is the
/// rounding error of the difference quotient (|f| and |∇f|·|q| at a few hundred ulp, over h).
fn check_gradient(
    f: impl Fn(Vec2) -> f64,
    grad: impl Fn(Vec2) -> Vec2,
    q: Vec2,
    scale: f64,
) -> Result<(), TestCaseError> {
    let h = scale * STEP;
    let a = grad(q);
    let n = fd_gradient(&f, q, h);
    let floor = 300.0 * f64::EPSILON * (f(q).abs() + a.norm() * (q.norm() + 1.0)) / h;
    let err = (a - n).norm();
    prop_assert!(
        a.iter().all(|x| x.is_finite()) && err <= GRAD_RTOL * a.norm() + floor,
        "gradient at {:?} (h = {:e}): analytic {:?}, numeric {:?}, error {:e}, floor {:e}",
        q,
        h,
        a,
        n,
        err,
        floor
    );
    Ok(())
}

/// ∇²f against central differences of ∇f, plus symmetry of the analytic Hessian; the floor
/// is the rounding error of the quotient (|∇f| and |∇²f|·scale at a few hundred ulp, over h).
fn check_hessian(
    grad: impl Fn(Vec2) -> Vec2,
    hess: impl Fn(Vec2) -> Mat2,
    q: Vec2,
    scale: f64,
) -> Result<(), TestCaseError> {
    let h = scale * STEP;
    let a = hess(q);
    let n = fd_jacobian(&grad, q, h);
    let floor = 300.0 * f64::EPSILON * (grad(q).norm() + a.norm() * scale) * (q.norm() + 1.0) / h;
    let err = (a - n).norm();
    prop_assert!(
        a.iter().all(|x| x.is_finite()) && err <= HESS_RTOL * a.norm() + floor,
        "Hessian at {:?} (h = {:e}): analytic {:?}, numeric {:?}, error {:e}, floor {:e}",
        q,
        h,
        a,
        n,
        err,
        floor
    );
    prop_assert!((a[(0, 1)] - a[(1, 0)]).abs() <= 1e-12 * a.norm() + 1e-300);
    Ok(())
}

/// Both checks for a potential at q with local length scale `scale`.
fn check_potential<P: Potential>(p: &P, q: Vec2, scale: f64) -> Result<(), TestCaseError> {
    check_gradient(|x| p.value(x), |x| p.gradient(x), q, scale)?;
    check_hessian(|x| p.gradient(x), |x| p.hessian(x), q, scale)
}

/// Distance from q to the lines where a shape's distance function is not C².
fn region_margin(shape: &Shape, q: Vec2) -> f64 {
    match *shape {
        Shape::Disc { center, .. } => (q - center).norm(),
        Shape::Rect { center, half_extents } => {
            let p = q - center;
            let (dx, dy) = (p.x.abs() - half_extents.x, p.y.abs() - half_extents.y);
            if dx > 0.0 || dy > 0.0 {
                dx.abs().min(dy.abs())
            } else {
                // Inside: the medial lines |dx| = |dy| and the axes.
                ((dx - dy).abs() / 2.0).min(p.x.abs()).min(p.y.abs())
            }
        }
    }
}

fn vec2(lo: f64, hi: f64) -> impl Strategy<Value = Vec2> {
    (lo..hi, lo..hi).prop_map(|(x, y)| Vec2::new(x, y))
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (vec2(-3.0, 3.0), 0.2..2.0f64).prop_map(|(c, r)| Shape::disc(c, r).unwrap()),
        (vec2(-3.0, 3.0), vec2(0.2, 2.0)).prop_map(|(c, h)| Shape::rect(c, h).unwrap()),
    ]
}

/// A point in the disc of radius `r` about `c` (uniform in area).
fn point_in_disc(c: Vec2, r: f64) -> impl Strategy<Value = Vec2> {
    (0.0..1.0f64, 0.0..std::f64::consts::TAU)
        .prop_map(move |(u, t)| c + Vec2::new(t.cos(), t.sin()) * (r * u.sqrt()))
}

/// The world of Fig. 4-2: obstacles of radius 0.5 at (±2, 0), (0, ±2), target (4, 0), r_0 = 6.
fn fig_4_2(kappa: f64) -> NavigationFunction {
    let obstacles = [(2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0)]
        .iter()
        .map(|&(x, y)| (Vec2::new(x, y), 0.5))
        .collect();
    NavigationFunction::new(Vec2::new(4.0, 0.0), kappa, Vec2::zeros(), 6.0, obstacles).unwrap()
}

/// Chapter 5 case 3: obstacles r = 0.5 at (−3,−1), (0,1), (0,3), (0,4.1), target (15,15),
/// workspace centre (0,0), radius 25, κ = 3.6.
fn case_3() -> NavigationFunction {
    let obstacles = [(-3.0, -1.0), (0.0, 1.0), (0.0, 3.0), (0.0, 4.1)]
        .iter()
        .map(|&(x, y)| (Vec2::new(x, y), 0.5))
        .collect();
    NavigationFunction::new(Vec2::new(15.0, 15.0), 3.6, Vec2::zeros(), 25.0, obstacles).unwrap()
}

/// Local length scale of a navigation function at q, or None within MARGIN of a boundary or
/// of the target.
fn nav_scale(nf: &NavigationFunction, q: Vec2) -> Option<f64> {
    let s = nf.clearance(q).min((q - nf.target()).norm()).min(1.0);
    (s > MARGIN).then_some(s)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        max_global_rejects: 1 << 20,
        ..ProptestConfig::default()
    })]

    #[test]
    fn power_attraction(t in vec2(-5.0, 5.0), xi in 0.1..10.0f64, m in 0.3..5.0f64,
                        q in vec2(-10.0, 10.0)) {
        let p = PowerAttraction::new(t, xi, m).unwrap();
        let r = (q - t).norm();
        prop_assume!(r > MARGIN);
        check_potential(&p, q, r.min(1.0))?;
    }

    #[test]
    fn composite_attraction(t in vec2(-5.0, 5.0), xi in 0.1..10.0f64, s in 0.3..3.0f64,
                            q in vec2(-10.0, 10.0)) {
        let p = CompositeAttraction::new(t, xi, xi, s, false).unwrap();
        let d = (q - t).norm();
        prop_assume!((d - s).abs() > MARGIN);
        check_potential(&p, q, (d - s).abs().min(1.0))?;
    }

    #[test]
    fn composite_attraction_discontinuous(t in vec2(-5.0, 5.0), xi in 0.1..10.0f64,
                                          k in 0.1..10.0f64, s in 0.3..3.0f64,
                                          q in vec2(-10.0, 10.0)) {
        let p = CompositeAttraction::new(t, xi, k, s, true).unwrap();
        let d = (q - t).norm();
        prop_assume!((d - s).abs() > MARGIN);
        check_potential(&p, q, (d - s).abs().min(1.0))?;
    }

    #[test]
    fn shape_distance(sh in shape(), q in vec2(-8.0, 8.0)) {
        let scale = region_margin(&sh, q).min(sh.distance(q).abs()).min(1.0);
        prop_assume!(scale > MARGIN);
        check_gradient(|x| sh.distance(x), |x| sh.distance_gradient(x), q, scale)?;
        check_hessian(|x| sh.distance_gradient(x), |x| sh.distance_hessian(x), q, scale)?;
    }

    #[test]
    fn firas(sh in shape(), eta in 0.5..5.0f64, rho0 in 0.3..3.0f64, q in vec2(-8.0, 8.0)) {
        let p = Firas::new(sh, eta, rho0).unwrap();
        let rho = sh.distance(q);
        let scale = rho.min((rho - rho0).abs()).min(region_margin(&sh, q)).min(1.0);
        prop_assume!(rho > 0.0 && scale > MARGIN);
        check_potential(&p, q, scale)?;
    }

    #[test]
    fn ge_cui(sh in shape(), eta in 0.5..5.0f64, rho0 in 0.3..3.0f64, n in 0.5..4.0f64,
              t in vec2(-6.0, 6.0), q in vec2(-8.0, 8.0)) {
        prop_assume!(sh.distance(t) > 0.0);
        let p = GeCui::new(sh, eta, rho0, t, n).unwrap();
        let rho = sh.distance(q);
        let scale = rho
            .min((rho - rho0).abs())
            .min(region_margin(&sh, q))
            .min((q - t).norm())
            .min(1.0);
        prop_assume!(rho > 0.0 && scale > MARGIN);
        check_potential(&p, q, scale)?;
    }

    #[test]
    fn navigation_fig_4_2(kappa in 1.0..5.0f64, q in point_in_disc(Vec2::zeros(), 6.0)) {
        let nf = fig_4_2(kappa);
        let scale = nav_scale(&nf, q);
        prop_assume!(scale.is_some());
        check_potential(&nf, q, scale.unwrap())?;
    }

    #[test]
    fn navigation_case_3(q in point_in_disc(Vec2::zeros(), 25.0)) {
        let nf = case_3();
        let scale = nav_scale(&nf, q);
        prop_assume!(scale.is_some());
        check_potential(&nf, q, scale.unwrap())?;
    }

    #[test]
    fn navigation_near_target(kappa in 0.2..6.0f64, r in 1e-3..0.5f64,
                              t in 0.0..std::f64::consts::TAU) {
        let nf = fig_4_2(1.0).with_kappa(kappa).unwrap();
        let q = nf.target() + Vec2::new(t.cos(), t.sin()) * r;
        check_potential(&nf, q, r)?;
    }

    #[test]
    fn navigation_random_world(
        kappa in 0.2..6.0f64,
        r0 in 3.0..20.0f64,
        candidates in proptest::collection::vec(
            (point_in_disc(Vec2::zeros(), 1.0), 0.02..0.2f64), 0..8),
        targets in proptest::collection::vec(point_in_disc(Vec2::zeros(), 1.0), 4),
        q in point_in_disc(Vec2::zeros(), 1.0),
    ) {
        // Scale the unit-disc candidates to the workspace and keep those that fit (4.10, 4.11).
        let mut obstacles: Vec<(Vec2, f64)> = Vec::new();
        for (c, r) in candidates {
            let (c, r) = (c * r0, r * r0);
            let fits = c.norm() + r < r0
                && obstacles.iter().all(|&(o, ro)| (c - o).norm() > r + ro);
            if fits {
                obstacles.push((c, r));
            }
        }
        let free = |p: Vec2| p.norm() < r0 && obstacles.iter().all(|&(o, ro)| (p - o).norm() > ro);
        let target = targets.into_iter().map(|t| t * r0).find(|&t| free(t));
        prop_assume!(target.is_some());
        let nf = NavigationFunction::new(target.unwrap(), kappa, Vec2::zeros(), r0, obstacles)
            .unwrap();
        let q = q * r0;
        let scale = nav_scale(&nf, q);
        prop_assume!(scale.is_some());
        check_potential(&nf, q, scale.unwrap())?;
    }
}

/// The navigation function's Hessian at the target is 2 β(q_tar)^(−1/κ) I for every κ > 0.
#[test]
fn navigation_hessian_at_target() {
    for kappa in [0.3, 0.5, 1.0, 1.6, 2.0, 3.6, 5.0] {
        let nf = fig_4_2(1.0).with_kappa(kappa).unwrap();
        let t = nf.target();
        let expect = Mat2::identity() * (2.0 * nf.beta(t).powf(-1.0 / kappa));
        let h = nf.hessian(t);
        assert!((h - expect).norm() <= 1e-12 * expect.norm(), "kappa {kappa}: {h:?}");
        assert_eq!(nf.gradient(t), Vec2::zeros());
        assert_eq!(nf.value(t), 0.0);
    }
}

/// (3.2) at the target: gradient 0, Hessian ξ I for m = 2, finite (0) otherwise, never NaN.
#[test]
fn power_attraction_at_target() {
    let t = Vec2::new(1.0, -2.0);
    for m in [0.5, 1.0, 1.5, 2.0, 2.5, 3.0] {
        let p = PowerAttraction::new(t, 3.0, m).unwrap();
        assert_eq!(p.gradient(t), Vec2::zeros());
        let h = p.hessian(t);
        assert!(h.iter().all(|x| x.is_finite()), "m = {m}: {h:?}");
        if m == 2.0 {
            assert_eq!(h, Mat2::identity() * 3.0);
        }
        let near = p.hessian(t + Vec2::new(1e-300, 0.0));
        assert!(near.iter().all(|x| !x.is_nan()), "m = {m}: {near:?}");
    }
}
