//! The reproduction report's claims: every formation-error order of Table 7-5 is within one
//! order of magnitude of the thesis's, except the rows the report explains, and every
//! explanation's claim holds when checked by experiment.
//!
//! The orders are computed here through the library (the same runs `formation report` makes),
//! not read from report.md.

use formation::report::compare::{self, order, Row};
use formation::report::experiments::{baumgarte_rate, low_threshold, search_drive, without_sigma, LOW_RCOND};
use formation::report::explain::{self, Reason, EXPLAINED};
use formation::report::sweeps::{self, Param};
use formation::report::{cases, stability, thesis};
use formation_core::method::{MethodError, MethodKind};
use formation_core::sim::SimCause;
use formation_core::Instant;
use formation_scenario::Scenario;
use formation_tests::repo;

fn ch7() -> Vec<Scenario> {
    let configs = repo().join("configs");
    cases::CH7.iter().map(|n| cases::load(&configs, n).unwrap_or_else(|e| panic!("{n}: {e:#}"))).collect()
}

fn run(sc: &Scenario, kind: MethodKind) -> cases::CaseRun {
    cases::run(sc, kind, true).unwrap_or_else(|e| panic!("{} {}: {e:#}", sc.name(), kind.name()))
}

/// Every row of Table 7-5, from the cases' runs and Method II's K_s sweeps over the thesis's
/// ranges.
fn table(ch7: &[Scenario]) -> (Vec<cases::CaseRun>, Vec<Row>) {
    let mut runs = Vec::new();
    for sc in ch7 {
        for kind in cases::METHODS {
            runs.push(run(sc, kind));
        }
    }
    let mut ks = Vec::new();
    for (k, sc) in ch7.iter().enumerate() {
        let top = thesis::SWEEP_FIGURES[k].ks_range[1];
        let grid: Vec<f64> = Param::Ks.grid().iter().copied().filter(|&v| v <= top).collect();
        ks.push(sweeps::run(sc, Param::Ks, &grid, |_| {}).expect("K_s sweep"));
    }
    let rows = compare::rows(&runs, &ks);
    (runs, rows)
}

fn find(runs: &[cases::CaseRun], case: u8, kind: MethodKind) -> &cases::CaseRun {
    let name = cases::CH7[usize::from(case) - 1];
    runs.iter().find(|r| r.name == name && r.kind == kind).expect("run")
}

fn ill_conditioned(r: &cases::CaseRun) -> bool {
    matches!(
        r.outcome.error.as_ref().map(|e| &e.cause),
        Some(SimCause::Method(MethodError::IllConditioned { rcond, threshold, .. })) if rcond < threshold
    )
}

#[test]
fn table_7_5_orders_are_within_one_of_the_thesis_or_truly_explained() {
    let ch7 = ch7();
    let (runs, rows) = table(&ch7);
    assert_eq!(rows.len(), thesis::TABLE_7_5.len());
    for r in &rows {
        let (case, kind) = (r.cell.case, r.cell.method);
        println!(
            "case {case} {:<3} thesis {:>4} ours {:>4} ({}; max {:.2e} mean {:.2e} final {:.2e}){}",
            cases::numeral(kind),
            r.cell.order.map_or("fail".into(), |o| o.to_string()),
            r.ours.map_or("fail".into(), |o| o.to_string()),
            r.cell.basis.describe(),
            r.max,
            r.mean,
            r.final_,
            if r.within { "" } else { "  <- explained" }
        );
        assert!(
            r.within || explain::reason(case, kind).is_some(),
            "case {case} Method {}: ours {:?} vs the thesis's {:?}, more than one order apart and not explained",
            cases::numeral(kind),
            r.ours,
            r.cell.order
        );
    }
    for (case, kind, reason) in EXPLAINED {
        let row = rows.iter().find(|r| r.cell.case == case && r.cell.method == kind).expect("row");
        check(reason, row, &ch7, &runs);
    }
}

/// The claim behind each reason, checked by experiment.
fn check(reason: Reason, row: &Row, ch7: &[Scenario], runs: &[cases::CaseRun]) {
    let (case, kind) = (row.cell.case, row.cell.method);
    let sc = &ch7[usize::from(case) - 1];
    let thesis = row.cell.order;
    match reason {
        Reason::RoundOff => {
            // At round-off for every σ from 1 to 1000, far below the thesis.
            let sw = sweeps::run(sc, Param::Sigma, &[1.0, 10.0, 100.0, 1000.0], |_| {}).expect("σ sweep");
            for p in &sw.points {
                assert!(p.error.is_none());
                assert!(
                    p.metrics.formation_error_max < 1e-13,
                    "σ = {}: {:.3e}",
                    p.value,
                    p.metrics.formation_error_max
                );
            }
            assert!(row.ours.expect("order") < thesis.expect("thesis order") - 1);
        }
        Reason::NumericGradient => {
            // The A.2 search raises our error by more than an order, yet leaves it more than one
            // order below the thesis's ("accounts for part of the gap"). Each search run evaluates
            // the navigation function ~5·10⁷ times: seconds in release, many minutes unoptimized,
            // so an unoptimized build checks only that ours is below the thesis.
            assert!(row.ours.expect("order") < thesis.expect("thesis order") - 1);
            if cfg!(debug_assertions) {
                println!("case {case} {}: A.2-search claim checked in release builds only", kind.name());
                return;
            }
            let ours = row.max;
            let searched = run(&search_drive(sc), kind);
            assert!(searched.outcome.error.is_none());
            let s = searched.outcome.metrics.formation_error_max;
            println!("case {case} {}: analytic {ours:.2e}, A.2 search {s:.2e}", kind.name());
            assert!(
                s > 10.0 * ours,
                "the search should raise the error tenfold or more: {ours:.2e} → {s:.2e}"
            );
            assert!(order(s) < thesis.expect("thesis order") - 1, "{s:.2e} reaches the thesis's order");
            if kind == MethodKind::Lagrange {
                let ns = run(&without_sigma(&search_drive(sc)).expect("lagrange"), kind);
                let v = ns.outcome.metrics.formation_error_max;
                println!("  without σC: {v:.2e}");
                assert!(order(v) < thesis.expect("thesis order") - 1, "without σC: {v:.2e}");
            }
        }
        Reason::BaumgarteGains => {
            // Our final level at β = 10, σ = 25 is far below 1e-7; critically damped at 3/s it is
            // the thesis's order; C_tt is zero after t = 4 s.
            assert!(row.final_ < 1e-11, "{:.3e}", row.final_);
            let slow = run(&baumgarte_rate(sc, 3.0).expect("lagrange"), kind);
            assert!(slow.outcome.error.is_none());
            let f = slow.outcome.metrics.formation_error_final;
            println!("case 3 I at rate 3/s: final {f:.2e}");
            assert!((order(f) - thesis.expect("thesis order")).abs() <= 1, "{f:.3e}");
            for e in sc.problem.formation.edges() {
                let l = e.length.eval(Instant::at(5.0));
                assert_eq!((l.c_dot, l.c_ddot), (0.0, 0.0));
            }
            // The transients of the other note: at the start and after the kink, III stays exact.
            let tr = &find(runs, 3, MethodKind::Lagrange).trajectory;
            let peak = |lo: f64, hi: f64| {
                tr.t.iter()
                    .zip(&tr.formation_error)
                    .filter(|(t, _)| **t >= lo && **t < hi)
                    .map(|p| *p.1)
                    .fold(0.0, f64::max)
            };
            assert!(peak(0.0, 1.0) > 1e-2 && peak(4.0, 5.0) > 1e-2 && peak(3.0, 3.99) < 1e-5);
            assert!(find(runs, 3, MethodKind::Projection).outcome.metrics.formation_error_max < 1e-13);
        }
        Reason::Singular => {
            // Methods I and III report the singularity near t = 4 s (THESIS_NOTES item 12); rerun
            // with the threshold lowered, I diverges and III runs on to a wrong place.
            let r = find(runs, case, kind);
            assert!(ill_conditioned(r), "case 4 {}: {:?}", kind.name(), r.outcome.error);
            let t = r.outcome.error.as_ref().map_or(0.0, |e| e.t);
            assert!((3.9..4.5).contains(&t), "case 4 {}: stopped at t = {t}", kind.name());
            let on = run(&low_threshold(sc, LOW_RCOND), kind);
            let m = &on.outcome.metrics;
            println!(
                "case 4 {} through the singularity: {:?}, centroid {:.3}",
                kind.name(),
                on.outcome.error.as_ref().map(|e| e.to_string()),
                m.centroid_distance_final
            );
            match kind {
                MethodKind::Lagrange => assert!(on.outcome.error.is_some(), "Method I ran through"),
                _ => {
                    if on.outcome.error.is_none() {
                        assert!(m.formation_error_final < 1e-12 && m.centroid_distance_final > 1.0, "{m:?}");
                    }
                }
            }
            // Penalty runs through.
            assert!(find(runs, case, MethodKind::Penalty).outcome.error.is_none());
        }
    }
}

#[test]
fn case1_penalty_follows_the_static_balance_and_breaks_at_the_integrators_limit() {
    let sc = &ch7()[0];
    let grid = [10.0, 1e4, 2e4, 5e4];
    let sw = sweeps::run(sc, Param::Ks, &grid, |_| {}).expect("sweep");
    let law = |ks: f64| 3f64.sqrt() * 10.0 / (12.0 * 2.0 * ks);
    for p in &sw.points[..2] {
        let f = p.metrics.formation_error_final;
        assert!((f / law(p.value) - 1.0).abs() < 0.02, "K_s = {}: {f:.4e} vs {:.4e}", p.value, law(p.value));
    }
    // The thesis's maxima are smaller than ours ("an effectively stiffer spring").
    for (ks, th) in thesis::CASE1_II_MAX {
        let p = sw.points.iter().find(|p| p.value == ks).expect("point");
        assert!(th < p.metrics.formation_error_max);
    }
    // 2·10⁴ holds, 5·10⁴ breaks, and the breathing mode's hω straddles DP5's limit.
    let (good, bad) = (&sw.points[2], &sw.points[3]);
    assert!(good.metrics.formation_error_max < 1e-4 && bad.metrics.formation_error_max > 1e-2);
    let limit = stability::oscillation_limit(sc.sim.integrator, sc.sim.dt * 5.0 / 2.0);
    let hw = |ks: f64| sc.sim.dt * stability::breathing_omega(ks, 2.0, 1.0);
    println!("DP5 limit hω = {limit:.3}; hω = {:.3} at 2e4, {:.3} at 5e4", hw(2e4), hw(5e4));
    assert!(hw(good.value) < limit && limit < hw(bad.value));
}

/// The section beyond the thesis: every claim of its text holds on the runs. The lag is
/// k |v_t| / K with and without the velocity term; (3.5) cuts the corner's overshoot and the
/// settling after the stop; every method's centroid follows the centroid's equation; the disc
/// never touches the team and delays it; unicycles without limits are the point masses exactly.
#[test]
fn the_velocity_term_study_and_the_wheeled_claims_hold() {
    use formation::report::moving::{self, CROSSING, WHEELED};
    let scs = moving::scenarios(&repo().join("configs")).expect("scenarios");
    let s = moving::run(&scs, |_| {}).expect("study");
    let [plain, with_v] = &s.follow[..] else { panic!("two following cases") };
    for c in &s.follow {
        let lag = c.model.lag(c.speed);
        assert!((c.predicted.lag - lag).abs() < 1e-4, "{}: {} vs {lag}", c.name, c.predicted.lag);
        for ((r, m), dev) in c.runs.iter().zip(&c.deviation) {
            println!("{} {}: {m:?}, centroid within {dev:.2e} of the equation", c.name, r.kind.name());
            assert!(*dev < 1e-6, "{} {}: {dev:e}", c.name, r.kind.name());
            assert!((m.lag - c.predicted.lag).abs() < 1e-6);
            assert!((m.overshoot - c.predicted.overshoot).abs() < 1e-6);
            let (a, b) = (m.settling.expect("settles"), c.predicted.settling.expect("settles"));
            assert!((a - b).abs() <= 2.0 * scs[0].sim.dt, "{a} vs {b}");
        }
    }
    assert_eq!(plain.model.stiffness, with_v.model.stiffness, "the same position stiffness");
    // Equal up to what is left of the start's transient under (3.2) (e^(−ζ ω_n 15 s) ≈ 5e-4 of it).
    assert!((plain.predicted.lag - with_v.predicted.lag).abs() < 1e-4, "the velocity term leaves the lag");
    assert!(with_v.predicted.overshoot < 0.5 * plain.predicted.overshoot);
    assert!(with_v.predicted.settling.unwrap() < 0.5 * plain.predicted.settling.unwrap());
    assert!(plain.model.zeta() < 0.2 && with_v.model.zeta() > 0.9);

    let alone = s.crossing_alone_t.expect("reaches without the disc");
    for r in &s.crossing {
        let m = &r.outcome.metrics;
        assert!(r.outcome.error.is_none() && m.clearance_min.unwrap() > 0.3);
        assert!(m.target_first_reached_t.unwrap() > alone + 2.0, "{:?} vs {alone}", m.target_first_reached_t);
    }
    for (kind, d) in &s.as_points {
        assert_eq!(*d, 0.0, "{kind:?}: unicycle-team differs from its point masses by {d:e}");
    }
    for r in s.wheeled.iter().filter(|r| r.name == WHEELED[1]) {
        let sat = r.outcome.metrics.saturation.clone().expect("measured");
        assert!(sat.samples > 0 && sat.formation_error_max.unwrap() > 1e-3, "{sat:?}");
        assert!(r.outcome.metrics.formation_error_final < 1e-2, "pulled back: {:?}", r.outcome.metrics);
    }
    let iii = s
        .wheeled
        .iter()
        .filter(|r| r.name == WHEELED[1])
        .map(|r| r.outcome.metrics.saturation.clone().unwrap().samples);
    let counts: Vec<usize> = iii.collect();
    assert!(counts[2] > counts[0] && counts[2] > counts[1], "Method III clips longest: {counts:?}");
    let _ = CROSSING;
}
