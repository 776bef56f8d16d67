//! Properties of the navigation function (4.17) and its obstacle functions (4.4), (4.13), (4.14)
//! in the sign convention of THESIS_NOTES item 1.

use formation_core::field::{NavigationFunction, Potential};
use formation_core::{Mat2, Vec2};
use proptest::prelude::*;

/// The world of Fig. 4-2: obstacles of radius 0.5 at (±2, 0), (0, ±2), target (4, 0), r_0 = 6.
fn fig_4_2(kappa: f64) -> NavigationFunction {
    let obstacles = [(2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0)]
        .iter()
        .map(|&(x, y)| (Vec2::new(x, y), 0.5))
        .collect();
    NavigationFunction::new(Vec2::new(4.0, 0.0), kappa, Vec2::zeros(), 6.0, obstacles).unwrap()
}

/// Chapter 5 case 3 (κ = 3.6, r_0 = 25, target (15, 15)).
fn case_3() -> NavigationFunction {
    let obstacles = [(-3.0, -1.0), (0.0, 1.0), (0.0, 3.0), (0.0, 4.1)]
        .iter()
        .map(|&(x, y)| (Vec2::new(x, y), 0.5))
        .collect();
    NavigationFunction::new(Vec2::new(15.0, 15.0), 3.6, Vec2::zeros(), 25.0, obstacles).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig {
        max_global_rejects: 1 << 20,
        ..ProptestConfig::default()
    })]

    #[test]
    fn phi_is_in_unit_interval(kappa in 0.2..6.0f64, x in -8.0..8.0f64, y in -8.0..8.0f64) {
        let nf = fig_4_2(kappa);
        let phi = nf.value(Vec2::new(x, y));
        prop_assert!((0.0..=1.0).contains(&phi), "phi = {phi}");
    }

    /// φ = 1 with zero derivatives wherever β ≤ 0 (inside an obstacle, outside the workspace).
    #[test]
    fn phi_is_one_outside_free_space(kappa in 0.2..6.0f64, j in 0usize..5, u in 0.0..1.0f64,
                                     t in 0.0..std::f64::consts::TAU) {
        let nf = fig_4_2(kappa);
        let dir = Vec2::new(t.cos(), t.sin());
        let q = if j == 0 {
            dir * (6.0 + 3.0 * u)
        } else {
            let (c, r) = nf.obstacles()[j - 1];
            c + dir * (r * u)
        };
        prop_assert!(nf.beta(q) <= 0.0 || nf.beta_j(j, q) <= 0.0);
        prop_assert_eq!(nf.value(q), 1.0);
        prop_assert_eq!(nf.gradient(q), Vec2::zeros());
        prop_assert_eq!(nf.hessian(q), Mat2::zeros());
        prop_assert!(nf.clearance(q) <= 0.0);
    }

    /// β_j > 0 exactly outside obstacle j, β_0 > 0 exactly inside the workspace, β = ∏ β_j.
    #[test]
    fn beta_sign_convention(x in -8.0..8.0f64, y in -8.0..8.0f64) {
        let nf = fig_4_2(2.0);
        let q = Vec2::new(x, y);
        prop_assert_eq!(nf.beta_j(0, q) > 0.0, q.norm() < 6.0);
        let mut prod = nf.beta_j(0, q);
        for (i, &(c, r)) in nf.obstacles().iter().enumerate() {
            prop_assert_eq!(nf.beta_j(i + 1, q) > 0.0, (q - c).norm() > r);
            prod *= nf.beta_j(i + 1, q);
        }
        prop_assert!((nf.beta(q) - prod).abs() <= 1e-12 * prod.abs());
        prop_assert!(nf.beta_j(5, q).is_nan());
        let free = nf.clearance(q) > 0.0;
        prop_assert_eq!(free, nf.beta(q) > 0.0);
    }

    /// φ → 1 approaching any obstacle surface (and the workspace circle) from the free space,
    /// monotonically in the last decades.
    #[test]
    fn phi_tends_to_one_at_the_boundary(kappa in 1.0..5.0f64, j in 0usize..5,
                                        t in 0.0..std::f64::consts::TAU) {
        let nf = fig_4_2(kappa);
        let dir = Vec2::new(t.cos(), t.sin());
        let at = |delta: f64| {
            if j == 0 {
                dir * (6.0 - delta)
            } else {
                let (c, r) = nf.obstacles()[j - 1];
                c + dir * (r + delta)
            }
        };
        let mut last = nf.value(at(1e-4));
        let mut prev_gap = 1.0 - last;
        for e in 5..=12 {
            let phi = nf.value(at(10f64.powi(-e)));
            prop_assert!(phi >= last, "phi not increasing towards the surface: {phi} < {last}");
            prev_gap = 1.0 - last;
            last = phi;
        }
        // Asymptotically 1 − φ ≈ β/(κ γ^κ) ∝ δ, the distance to the surface: one decade of δ
        // is one decade of 1 − φ (down to the resolution of f64 near 1).
        let gap = 1.0 - last;
        prop_assert!(gap <= 0.2 * prev_gap + 4.0 * f64::EPSILON, "1 - phi: {gap:e} at 1e-12, {prev_gap:e} at 1e-11");
        prop_assert!(gap < 1e-4, "phi = {last} at 1e-12 from the surface");
    }
}

#[test]
fn phi_vanishes_only_at_target() {
    for kappa in [0.5, 1.0, 2.0, 3.6, 5.0] {
        let nf = fig_4_2(kappa);
        assert_eq!(nf.value(nf.target()), 0.0);
        assert!(nf.value(nf.target() + Vec2::new(1e-3, 0.0)) > 0.0);
    }
}

#[test]
fn with_kappa_keeps_the_world() {
    let nf = fig_4_2(1.0);
    let other = nf.with_kappa(3.0).unwrap();
    assert_eq!(other.kappa(), 3.0);
    assert_eq!(other.obstacles(), nf.obstacles());
    assert_eq!(other.target(), nf.target());
    assert_eq!(other.workspace_radius(), nf.workspace_radius());
    assert!(nf.with_kappa(0.0).is_err());
    assert!(nf.with_kappa(-1.0).is_err());
    assert!(nf.with_kappa(f64::NAN).is_err());
}

/// (β, ∇β, ∇²β) is continuous through a surface β_j = 0, where the division-free product rule
/// is used, and agrees with central differences of β elsewhere.
#[test]
fn beta_derivatives_on_and_off_a_surface() {
    let nf = fig_4_2(2.0);
    let on = Vec2::new(2.5, 0.0);
    assert_eq!(nf.beta_j(1, on), 0.0);
    let (b0, g0, h0) = nf.beta_derivatives(on);
    let (b1, g1, h1) = nf.beta_derivatives(on + Vec2::new(1e-9, 1e-9));
    assert!(b1 > 0.0 && b1 < 1e-3);
    assert_eq!(b0, 0.0);
    assert!((g0 - g1).norm() <= 1e-6 * g1.norm(), "{g0:?} vs {g1:?}");
    assert!((h0 - h1).norm() <= 1e-6 * h1.norm(), "{h0:?} vs {h1:?}");
    let q = Vec2::new(1.0, 3.0);
    let h = 1e-5;
    let (_, g, hb) = nf.beta_derivatives(q);
    for (k, e) in [Vec2::new(h, 0.0), Vec2::new(0.0, h)].into_iter().enumerate() {
        let num = (nf.beta(q + e) - nf.beta(q - e)) / (2.0 * h);
        assert!((num - g[k]).abs() <= 1e-6 * g.norm(), "{num} vs {}", g[k]);
        let col = (nf.beta_derivatives(q + e).1 - nf.beta_derivatives(q - e).1) / (2.0 * h);
        assert!((col - hb.column(k)).norm() <= 1e-6 * hb.norm());
    }
}

/// THESIS_NOTES item 16: in chapter 5 case 3 the raw gradient at the robot's start (−2, 4) is
/// of order 1e-3, which is why the thesis drove the robots with a direction search.
#[test]
fn case_3_raw_gradient_is_tiny() {
    let nf = case_3();
    let g = nf.gradient(Vec2::new(-2.0, 4.0)).norm();
    assert!(g > 1e-4 && g < 1e-2, "|grad phi| = {g:e}");
    assert!(nf.value(Vec2::new(-2.0, 4.0)) > 0.99);
}

/// φ decreases strictly along a ray into the target of case 3 (no spurious minimum within
/// distance 2 of it).
#[test]
fn phi_decreases_radially_near_target() {
    let nf = case_3();
    let t = nf.target();
    let dir = Vec2::new(-1.0, -1.0).normalize();
    let mut last = nf.value(t + dir * 2.0);
    for i in (0..200).rev() {
        let phi = nf.value(t + dir * (2.0 * f64::from(i) / 200.0));
        assert!(phi < last, "phi not decreasing at step {i}");
        last = phi;
    }
}
