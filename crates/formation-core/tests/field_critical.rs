//! The critical points of the navigation function (4.17) found by `critical_points`: that they
//! are critical, correctly classified and complete (Poincaré–Hopf), that the target is always
//! the minimum, and what the thesis's worlds actually have (Fig. 4-2, chapter 5 case 3, and the
//! Fig. 4-5 behaviour of the case 3 obstacles in a small workspace).

use formation_core::field::{
    critical_points, euler_characteristic, index_sum, kappa_scan, refine, CriticalKind, CriticalOptions,
    CriticalPoint, NavigationFunction, Potential,
};
use formation_core::Vec2;

fn world(
    obstacles: &[(f64, f64)],
    radius: f64,
    target: (f64, f64),
    r0: f64,
    kappa: f64,
) -> NavigationFunction {
    let obstacles = obstacles.iter().map(|&(x, y)| (Vec2::new(x, y), radius)).collect();
    NavigationFunction::new(Vec2::new(target.0, target.1), kappa, Vec2::zeros(), r0, obstacles).unwrap()
}

/// Fig. 4-2: obstacles of radius 0.5 at (±2, 0), (0, ±2), target (4, 0); r_0 = 6 (not printed).
fn fig_4_2(kappa: f64) -> NavigationFunction {
    world(&[(2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0)], 0.5, (4.0, 0.0), 6.0, kappa)
}

const CASE_3: [(f64, f64); 4] = [(-3.0, -1.0), (0.0, 1.0), (0.0, 3.0), (0.0, 4.1)];

/// Chapter 5 case 3 as configs/ch5-case3.toml has it: r_0 = 25, target (15, 15).
fn case_3(kappa: f64) -> NavigationFunction {
    world(&CASE_3, 0.5, (15.0, 15.0), 25.0, kappa)
}

/// The case 3 obstacles in a workspace of radius 6 with the target at (3.6, 3.6).
fn case_3_small(kappa: f64) -> NavigationFunction {
    world(&CASE_3, 0.5, (3.6, 3.6), 6.0, kappa)
}

fn find(nf: &NavigationFunction) -> Vec<CriticalPoint> {
    critical_points(nf, &CriticalOptions::default())
}

fn spurious(points: &[CriticalPoint]) -> Vec<Vec2> {
    points.iter().filter(|p| p.is_spurious_minimum()).map(|p| p.position).collect()
}

fn count(points: &[CriticalPoint], kind: CriticalKind) -> usize {
    points.iter().filter(|p| p.kind == kind).count()
}

fn sample_worlds() -> Vec<(String, NavigationFunction)> {
    let mut w = vec![];
    for k in [0.3, 1.0, 2.6, 3.6, 6.0] {
        w.push((format!("fig 4-2, kappa {k}"), fig_4_2(k)));
    }
    for k in [1.0, 2.6, 3.6, 10.0] {
        w.push((format!("case 3, kappa {k}"), case_3(k)));
    }
    for k in [2.6, 3.6] {
        w.push((format!("case 3 small, kappa {k}"), case_3_small(k)));
    }
    w
}

#[test]
fn every_point_is_critical_and_classified_by_its_hessian() {
    for (name, nf) in sample_worlds() {
        let r0 = nf.workspace_radius();
        let points = find(&nf);
        assert!(!points.is_empty(), "{name}");
        for p in &points {
            let q = p.position;
            assert!(nf.clearance(q) > 0.0, "{name}: {p:?} is not in free space");
            let (g, h) = (nf.gradient(q), nf.hessian(q));
            // The Newton step from the point is negligible: within 1e-9 r_0 of the exact zero.
            let step = h.try_inverse().map(|hi| (hi * g).norm()).unwrap_or(f64::INFINITY);
            assert!(step <= 1e-9 * r0, "{name}: Newton step {step:e} at {p:?}");
            // ‖∇φ‖ is negligible against what the Hessian makes of a displacement of 1e-9 r_0.
            assert!(g.norm() <= 1e-9 * r0 * h.norm(), "{name}: |grad| {:e} at {p:?}", g.norm());
            let e = h.symmetric_eigen().eigenvalues;
            let (lo, hi) = (e.min(), e.max());
            let expected = match p.kind {
                CriticalKind::Minimum => lo > 0.0,
                CriticalKind::Saddle => lo < 0.0 && hi > 0.0,
                CriticalKind::Maximum => hi < 0.0,
                CriticalKind::Degenerate => false,
            };
            assert!(expected, "{name}: {p:?} has eigenvalues {lo:e}, {hi:e}");
            assert!((p.eigenvalues[0] - lo).abs() <= 1e-9 * hi.abs().max(lo.abs()), "{name}: {p:?}");
        }
        // Complete: #min − #saddle + #max = χ(free space) = 1 − M.
        assert_eq!(index_sum(&points), Some(euler_characteristic(&nf)), "{name}: {points:#?}");
        // Distinct.
        for (i, a) in points.iter().enumerate() {
            for b in &points[i + 1..] {
                assert!((a.position - b.position).norm() > 1e-6 * r0, "{name}: duplicate {a:?}");
            }
        }
    }
}

#[test]
fn target_is_always_the_first_minimum() {
    for (name, nf) in sample_worlds() {
        let points = find(&nf);
        let targets: Vec<&CriticalPoint> = points.iter().filter(|p| p.is_target).collect();
        assert_eq!(targets.len(), 1, "{name}");
        let t = targets[0];
        assert_eq!(t.kind, CriticalKind::Minimum, "{name}");
        assert_eq!(t.value, 0.0, "{name}");
        assert_eq!(points[0].position, t.position, "{name}: sorted by phi, the target first");
        assert!((t.position - nf.target()).norm() < 1e-12);
    }
}

#[test]
fn a_world_without_obstacles_has_only_the_target_unless_kappa_is_small() {
    // Target at the centre: the only critical point for every κ.
    for k in [0.3, 1.0, 2.0, 5.0] {
        let nf = world(&[], 0.0, (0.0, 0.0), 3.0, k);
        let p = find(&nf);
        assert_eq!(p.len(), 1, "kappa {k}: {p:#?}");
        assert!(p[0].is_target && p[0].kind == CriticalKind::Minimum);
    }
    // Off centre, κ ≥ 1: still only the target.
    for k in [1.0, 2.0, 5.0] {
        let p = find(&world(&[], 0.0, (0.9, 0.0), 1.0, k));
        assert_eq!(p.len(), 1, "kappa {k}: {p:#?}");
    }
    // Off centre at (a, 0), κ small: on the axis ∇φ ∝ (x − a)[r_0² − x² + x (x − a)/κ], so
    // (1/κ − 1) x² − (a/κ) x + r_0² = 0 adds two critical points between the centre and the
    // target; with r_0 = 1, a = 0.9, κ = 0.1: 9x² − 9x + 1 = 0, a spurious minimum near the
    // centre and a saddle between it and the target (the index sum stays 1).
    let p = find(&world(&[], 0.0, (0.9, 0.0), 1.0, 0.1));
    assert_eq!(p.len(), 3, "{p:#?}");
    let mut roots = [(9.0 - 45f64.sqrt()) / 18.0, (9.0 + 45f64.sqrt()) / 18.0];
    roots.sort_by(f64::total_cmp);
    let mut found: Vec<f64> = p.iter().filter(|c| !c.is_target).map(|c| c.position.x).collect();
    found.sort_by(f64::total_cmp);
    for (f, r) in found.iter().zip(roots) {
        assert!((f - r).abs() < 1e-9, "{found:?} vs {roots:?}");
    }
    assert!(p.iter().all(|c| c.position.y.abs() < 1e-9));
    assert_eq!(spurious(&p).len(), 1);
    assert!((spurious(&p)[0].x - roots[0]).abs() < 1e-9);
    assert_eq!(count(&p, CriticalKind::Saddle), 1);
}

#[test]
fn fig_4_2_has_one_saddle_per_obstacle_and_no_spurious_minimum_from_kappa_0_42() {
    // Rimon–Koditschek: at least one saddle per obstacle; here exactly one each.
    for k in [0.42, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0] {
        let p = find(&fig_4_2(k));
        assert!(count(&p, CriticalKind::Saddle) >= 4, "kappa {k}: {p:#?}");
        assert_eq!(count(&p, CriticalKind::Saddle), 4, "kappa {k}");
        assert_eq!(spurious(&p), Vec::<Vec2>::new(), "kappa {k}");
    }
    // Below κ ≈ 0.41 a spurious minimum sits behind the target, between it and the wall.
    for k in [0.1, 0.3, 0.4] {
        let s = spurious(&find(&fig_4_2(k)));
        assert!(
            s.iter().any(|q| q.y.abs() < 1e-6 && q.x > 4.5 && q.x < 5.5),
            "kappa {k}: spurious minima {s:?}"
        );
    }
    let kappas: Vec<f64> = (0..=18).map(|i| 0.1 + 0.05 * f64::from(i)).collect();
    let scan = kappa_scan(&fig_4_2(1.0), &kappas, &CriticalOptions::default()).unwrap();
    assert!(scan.first_valid.is_some_and(|k| (k - 0.45).abs() < 1e-9), "{:?}", scan.first_valid);
    assert_eq!(scan.first_valid, scan.valid_from);
}

#[test]
fn chapter_5_case_3_world_has_no_spurious_minimum_at_any_kappa_from_1() {
    for k in [1.0, 2.0, 2.6, 3.0, 3.6, 5.0, 10.0] {
        let p = find(&case_3(k));
        assert_eq!(spurious(&p), Vec::<Vec2>::new(), "kappa {k}: {p:#?}");
        assert_eq!(count(&p, CriticalKind::Saddle), 4, "kappa {k}");
        assert_eq!(count(&p, CriticalKind::Degenerate) + count(&p, CriticalKind::Maximum), 0);
    }
}

#[test]
fn case_3_obstacles_in_a_small_workspace_behave_as_fig_4_5_says() {
    // Fig. 4-5: a local minimum near (−3.5, 2) at κ = 2.6 that is gone at κ = 3.6.
    let s = spurious(&find(&case_3_small(2.6)));
    assert_eq!(s.len(), 1, "{s:?}");
    assert!((s[0] - Vec2::new(-4.108, 3.003)).norm() < 1e-2, "{s:?}");
    assert_eq!(spurious(&find(&case_3_small(3.6))), Vec::<Vec2>::new());
    let kappas: Vec<f64> = (0..=30).map(|i| 2.0 + 0.1 * f64::from(i)).collect();
    let scan = kappa_scan(&case_3_small(1.0), &kappas, &CriticalOptions::default()).unwrap();
    let from = scan.valid_from.unwrap();
    assert!((from - 3.2).abs() < 1e-9, "valid from {from}");
    for step in &scan.steps {
        assert_eq!(step.is_navigation_function(), step.kappa >= from - 1e-9, "kappa {}", step.kappa);
        assert_eq!(index_sum(&step.points), Some(-3), "kappa {}", step.kappa);
    }
}

#[test]
fn minima_are_stable_under_perturbation() {
    let opts = CriticalOptions::default();
    for nf in [fig_4_2(0.3), case_3_small(2.6), case_3(3.6)] {
        let r0 = nf.workspace_radius();
        let points = find(&nf);
        for m in points.iter().filter(|p| p.kind == CriticalKind::Minimum) {
            // Up to a tenth of the way to the nearest other critical point.
            let nearest = points
                .iter()
                .map(|p| (p.position - m.position).norm())
                .filter(|&d| d > 0.0)
                .fold(f64::INFINITY, f64::min);
            for radius in [1e-3 * r0, (0.2 * m.clearance).min(0.1 * nearest)] {
                for k in 0..12 {
                    let a = std::f64::consts::TAU * f64::from(k) / 12.0;
                    let seed = m.position + Vec2::new(a.cos(), a.sin()) * radius;
                    let back = refine(&nf, seed, &opts).expect("converges");
                    assert!((back.position - m.position).norm() < 1e-8 * r0, "{m:?} from {seed:?}: {back:?}");
                    assert_eq!(back.kind, CriticalKind::Minimum);
                    // And φ really is higher around it.
                    assert!(nf.value(seed) > m.value, "{m:?} at {seed:?}");
                }
            }
        }
    }
}

/// Strict local minima of φ sampled on an n × n grid over the workspace's square.
fn grid_minima(nf: &NavigationFunction, n: usize) -> (Vec<Vec2>, f64) {
    let r0 = nf.workspace_radius();
    let h = 2.0 * r0 / (n - 1) as f64;
    let at = |i: usize, j: usize| Vec2::new(-r0 + h * i as f64, -r0 + h * j as f64);
    let z: Vec<f64> = (0..n * n)
        .map(|k| {
            let q = at(k % n, k / n);
            if nf.clearance(q) > 0.0 {
                nf.value(q)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let mut out = vec![];
    for j in 1..n - 1 {
        for i in 1..n - 1 {
            let c = z[j * n + i];
            let lower = (-1i64..=1).all(|dj| {
                (-1i64..=1).all(|di| {
                    (di == 0 && dj == 0) || c < z[(j as i64 + dj) as usize * n + (i as i64 + di) as usize]
                })
            });
            if c.is_finite() && lower {
                out.push(at(i, j));
            }
        }
    }
    (out, h)
}

#[test]
fn newton_agrees_with_a_brute_force_grid() {
    for nf in [fig_4_2(0.3), fig_4_2(2.0), case_3_small(2.6), case_3_small(3.6)] {
        let points = find(&nf);
        let (grid, h) = grid_minima(&nf, 601);
        // Every minimum Newton finds shows on the grid …
        for m in points.iter().filter(|p| p.kind == CriticalKind::Minimum) {
            assert!(grid.iter().any(|g| (g - m.position).norm() < 3.0 * h), "{m:?} not in {grid:?}");
        }
        // … and every grid minimum is next to a critical point Newton found.
        for g in &grid {
            assert!(points.iter().any(|p| (g - p.position).norm() < 3.0 * h), "{g:?} not in {points:#?}");
        }
    }
}
