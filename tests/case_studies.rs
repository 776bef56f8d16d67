//! The thesis's case studies: chapter 7 cases 1–4 under every method, chapter 5 cases 1–6.

use formation_core::method::{MethodError, MethodKind};
use formation_core::sim::SimCause;
use formation_tests::{scenario, simulate};

const METHODS: [MethodKind; 3] = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection];

fn order(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("1e{}", x.log10().floor() as i32)
    }
}

#[test]
fn chapter7_case1_methods_i_and_iii_hold_the_formation_to_1e_12() {
    let sc = scenario("ch7-case1.toml");
    for kind in [MethodKind::Lagrange, MethodKind::Projection] {
        let out = simulate(&sc, kind);
        assert!(out.error.is_none(), "{}: {:?}", kind.name(), out.error);
        let m = &out.metrics;
        println!("case 1 {}: max formation error {:.3e}", kind.name(), m.formation_error_max);
        assert!(m.formation_error_max <= 1e-12, "{}: {:.3e}", kind.name(), m.formation_error_max);
        assert!(m.target_reached);
    }
}

#[test]
fn chapter7_case1_penalty_error_falls_as_stiffness_rises() {
    // The trend of the thesis's Fig. 7-3: K_s from 10 to 10⁴.
    let mut sc = scenario("ch7-case1.toml");
    let m = sc.problem.formation.len();
    let mut last = f64::INFINITY;
    for ks in [10.0, 100.0, 1000.0, 10000.0] {
        sc.penalty.as_mut().expect("ch7-case1 has [methods.penalty]").k_s = vec![ks; m];
        let out = simulate(&sc, MethodKind::Penalty);
        assert!(out.error.is_none(), "K_s = {ks}: {:?}", out.error);
        let e = out.metrics.formation_error_max;
        println!("K_s = {ks:>7}: max formation error {e:.3e}");
        assert!(e < last / 5.0, "K_s = {ks}: error {e:.3e} did not fall well below {last:.3e}");
        last = e;
    }
}

#[test]
fn chapter7_every_case_and_method_reaches_the_target_or_fails_clearly() {
    println!("formation-error order (max / mean / final) per case and method:");
    for case in 1..=4 {
        let sc = scenario(&format!("ch7-case{case}.toml"));
        for kind in METHODS {
            let out = simulate(&sc, kind);
            let m = &out.metrics;
            println!(
                "  case {case} {:<10} max {:<6} mean {:<6} final {:<6} centroid {:.4}{}",
                kind.name(),
                order(m.formation_error_max),
                order(m.formation_error_mean),
                order(m.formation_error_final),
                m.centroid_distance_final,
                out.error.as_ref().map(|e| format!("  FAILED: {e}")).unwrap_or_default()
            );
            let singular_expected = case == 4 && kind != MethodKind::Penalty;
            if singular_expected {
                let e = out.error.as_ref().unwrap_or_else(|| {
                    panic!("case 4 {} must report the loss of rank, but it completed", kind.name())
                });
                match &e.cause {
                    SimCause::Method(MethodError::IllConditioned { rcond, threshold, .. }) => {
                        assert!(rcond < threshold);
                    }
                    other => {
                        panic!("case 4 {}: expected an ill-conditioning error, got {other}", kind.name())
                    }
                }
                // The rank is lost as the robots become collinear at t = 4 (Method I just before,
                // Method III on the collinear manifold after it).
                assert!((3.9..4.5).contains(&e.t), "case 4 {}: failed at t = {}", kind.name(), e.t);
            } else {
                assert!(out.error.is_none(), "case {case} {}: {:?}", kind.name(), out.error);
                assert!(
                    m.target_reached,
                    "case {case} {}: centroid {:.4} from the target",
                    kind.name(),
                    m.centroid_distance_final
                );
            }
        }
    }
}

#[test]
fn chapter5_every_case_reaches_its_target() {
    for case in 1..=6 {
        let sc = scenario(&format!("ch5-case{case}.toml"));
        let out = simulate(&sc, sc.default_method);
        let m = &out.metrics;
        println!(
            "ch5 case {case}: centroid {:.2e} from the target, clearance {:?}",
            m.centroid_distance_final, m.clearance_min
        );
        assert!(out.error.is_none(), "case {case}: {:?}", out.error);
        assert!(m.target_reached, "case {case}: centroid {:.4} from the target", m.centroid_distance_final);
        if let Some(c) = m.clearance_min {
            assert!(c > 0.0);
        }
    }
}
