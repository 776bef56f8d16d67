//! report.md's section on the K_s and σ sweeps: per case the thesis's claim beside ours, the
//! tables, the figures, and why ours differ.

use std::fmt::Write;

use super::cases::CH7;
use super::gallery::{Fig, Place};
use super::markdown::{cell, fig, sci};
use super::stability;
use super::sweeps::{Param, Sweep};
use super::thesis::{fmt_plain, SWEEP_CLAIMS, SWEEP_FIGURES};
use super::Results;

fn status(p: &super::sweeps::Point) -> String {
    match &p.error {
        None => "completed".into(),
        Some(e) => format!("stops at t = {:.3} s: {}", e.t, e.cause),
    }
}

/// What a K_s sweep shows, in one sentence.
fn ks_summary(sw: &Sweep) -> String {
    let at = |v: f64| sw.points.iter().find(|p| p.value == v).map(|p| p.metrics.formation_error_max);
    let mut s = String::new();
    if let (Some(a), Some(b)) = (at(10.0), at(1e4)) {
        let per_decade = (a / b).powf(1.0 / 3.0);
        let _ = write!(
            s,
            "the max falls from {} (K_s = 10) to {} (10⁴), ×{per_decade:.1} per decade",
            sci(a),
            sci(b)
        );
    }
    let max = |p: &&super::sweeps::Point| p.metrics.formation_error_max;
    let Some(best) = sw.points.iter().filter(|p| p.error.is_none()).min_by(|a, b| max(a).total_cmp(&max(b)))
    else {
        return s;
    };
    let bmax = best.metrics.formation_error_max;
    let _ = write!(s, "; smallest {} at K_s = {}", sci(bmax), fmt_plain(best.value));
    let Some(i) = sw.points.iter().position(|p| p.value > best.value && max(&p) > 100.0 * bmax) else {
        return s;
    };
    let (good, bad) = (&sw.points[i.saturating_sub(1)], &sw.points[i]);
    let _ = write!(
        s,
        "; at K_s = {} the formation breaks (max {}{})",
        fmt_plain(bad.value),
        sci(bad.metrics.formation_error_max),
        bad.error.as_ref().map(|e| format!(", {}", e.cause)).unwrap_or_default()
    );
    if let Some(c) = sw.side {
        let limit = stability::oscillation_limit(sw.integrator, sw.h * sw.damping / (2.0 * sw.mass));
        let hw = |ks: f64| sw.h * stability::breathing_omega(ks, c, sw.mass);
        let _ = write!(
            s,
            ": the explicit integrator's limit. The springs' fastest mode (the triangle's breathing, \
             ω = √(12 c² K_s / m), c = {c} m at the end) is amplified by {} at h = {} s with the robots' \
             damping once hω > {limit:.2}; hω = {:.2} at K_s = {} and {:.2} at K_s = {}",
            sw.integrator.name(),
            sw.h,
            hw(good.value),
            fmt_plain(good.value),
            hw(bad.value),
            fmt_plain(bad.value)
        );
    }
    s
}

/// What a σ sweep shows, in one sentence.
fn sigma_summary(sw: &Sweep) -> String {
    let max = |p: &super::sweeps::Point| p.metrics.formation_error_max;
    let lo = sw.points.iter().map(max).fold(f64::INFINITY, f64::min);
    let hi = sw.points.iter().map(max).fold(0.0, f64::max);
    let mut s = format!(
        "the max lies between {} and {} for every σ from {} to {}",
        sci(lo),
        sci(hi),
        fmt_plain(sw.points.first().map_or(0.0, |p| p.value)),
        fmt_plain(sw.points.last().map_or(0.0, |p| p.value))
    );
    let low = sw.points.iter().find(|p| max(p) == lo);
    if let Some(l) = low {
        if let Some(r) = sw.points.iter().find(|p| p.value > l.value && max(p) > 10.0 * lo) {
            let top = sw.points.iter().find(|p| max(p) == hi).map_or(0.0, |p| p.value);
            let _ = write!(
                s,
                "; smallest {} at σ = {}, rising from σ = {} on (to {} at σ = {})",
                sci(lo),
                fmt_plain(l.value),
                fmt_plain(r.value),
                sci(hi),
                fmt_plain(top)
            );
        }
    }
    let stops: Vec<f64> = sw.points.iter().filter_map(|p| p.error.as_ref().map(|e| e.t)).collect();
    if !stops.is_empty() {
        let (a, b) = stops.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        let _ = write!(
            s,
            "; {} of {} runs stop at the singularity, at t = {a:.3} … {b:.3} s",
            stops.len(),
            sw.points.len()
        );
    }
    s
}

fn sweep_table(md: &mut String, sw: &Sweep) {
    let _ = writeln!(md, "| {} | max | mean | final | run |", sw.param.symbol());
    let _ = writeln!(md, "|---|---|---|---|---|");
    for p in &sw.points {
        let m = &p.metrics;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            fmt_plain(p.value),
            sci(m.formation_error_max),
            sci(m.formation_error_mean),
            sci(m.formation_error_final),
            cell(&status(p))
        );
    }
    let _ = writeln!(md);
}

/// The sweeps section.
pub fn sweeps(md: &mut String, res: &Results, figs: &[Fig]) {
    let _ = writeln!(md, "\n## Sweeps of K_s and σ\n");
    let _ = writeln!(
        md,
        "Method II's K_s (every constraint alike) from 10 through 10⁴ and on until the explicit integrator \
         breaks (the sweep stops at the first run beyond 10⁴ that fails); Method III's σ from 1 to 1000. \
         Every other parameter as in the case.\n"
    );
    sweep_differences(md, res);
    for (k, name) in CH7.iter().enumerate() {
        let case = k as u8 + 1;
        let f = SWEEP_FIGURES[k];
        let (ks_fig, ks_range, s_fig, s_range) = (f.ks_fig, f.ks_range, f.sigma_fig, f.sigma_range);
        let (_, ks_claim, s_claim) = SWEEP_CLAIMS[k];
        let _ = writeln!(md, "### Case {case} ({name})\n");
        let find = |p: Param| res.sweeps.iter().find(|s| s.case == *name && s.param == p);
        if let Some(sw) = find(Param::Ks) {
            let _ = writeln!(
                md,
                "K_s, thesis {ks_fig} ({} to {}): {ks_claim}. Ours: {}.\n",
                fmt_plain(ks_range[0]),
                fmt_plain(ks_range[1]),
                ks_summary(sw)
            );
            sweep_table(md, sw);
        }
        if let Some(sw) = find(Param::Sigma) {
            let _ = writeln!(
                md,
                "σ, thesis {s_fig} ({} to {}): {s_claim}. Ours: {}.\n",
                fmt_plain(s_range[0]),
                fmt_plain(s_range[1]),
                sigma_summary(sw)
            );
            sweep_table(md, sw);
        }
        for f in figs.iter().filter(|f| f.place == Place::Sweep(case)) {
            fig(md, f);
        }
    }
}

/// Why our sweeps differ from the thesis's, one sentence each.
fn sweep_differences(md: &mut String, res: &Results) {
    let find = |case: &str, p: Param| res.sweeps.iter().find(|s| s.case == case && s.param == p);
    let _ = writeln!(md, "Where our sweeps differ from the thesis's, and why:\n");
    let iii: Vec<f64> = CH7[..3]
        .iter()
        .filter_map(|c| find(c, Param::Sigma))
        .flat_map(|s| s.points.iter().filter(|p| p.value <= 100.0).map(|p| p.metrics.formation_error_max))
        .collect();
    let _ = writeln!(
        md,
        "- Method III's level: ours stays at or near round-off (at most {} for σ ≤ 100 in cases 1–3) where \
         the thesis's sits at 10⁻⁹ (case 1) and 10⁻⁷ (case 2): the reasons are those of Table 7-5's notes \
         for these cases. Like the thesis's, ours rises with σ in case 2 (Fig. 7-9), from round-off.",
        sci(iii.iter().copied().fold(0.0, f64::max))
    );
    let stiff = res.exp.search_stiff.outcome.metrics.formation_error_max;
    // Our break interval of a K_s sweep: (last K_s before the formation breaks, first after).
    let breaks = |case: &str| -> Option<(f64, f64)> {
        let sw = find(case, Param::Ks)?;
        let max = |p: &super::sweeps::Point| p.metrics.formation_error_max;
        let best = sw.points.iter().filter(|p| p.error.is_none()).min_by(|a, b| max(a).total_cmp(&max(b)))?;
        let i = sw.points.iter().position(|p| p.value > best.value && max(p) > 100.0 * max(best))?;
        Some((sw.points[i.saturating_sub(1)].value, sw.points[i].value))
    };
    // How much stiffer the thesis's spring acts than ours (case 1's two printed maxima).
    let factor = find(CH7[0], Param::Ks).and_then(|sw| {
        let r: Vec<f64> = super::thesis::CASE1_II_MAX
            .iter()
            .filter_map(|&(ks, th)| {
                sw.points.iter().find(|p| p.value == ks).map(|p| p.metrics.formation_error_max / th)
            })
            .collect();
        (!r.is_empty()).then(|| r.iter().sum::<f64>() / r.len() as f64)
    });
    if let (Some((a1, b1)), Some((a2, b2)), Some(f)) = (breaks(CH7[0]), breaks(CH7[1]), factor) {
        let _ = writeln!(
            md,
            "- Method II's turning point: the thesis's error rises again above K_s = 10⁴ in case 1 and above 10³ \
             in case 2; ours keeps falling as 1/K_s until the explicit integrator's limit, computed below \
             (between K_s = {} and {} in case 1, {} and {} in case 2). The thesis's spring acts {f:.1}× stiffer \
             than ours (its case-1 maxima are 1/{f:.1} of ours), which at the same solver and step moves the \
             limit down by that factor, to between {} and {} in case 1{}; in case 2 that gives \
             {} to {}, not 10³, and the thesis's A.2 search does not change our law (K_s = {}: max {}), so the \
             thesis's case 2 rise stays unexplained.",
            fmt_plain(a1),
            fmt_plain(b1),
            fmt_plain(a2),
            fmt_plain(b2),
            sci(a1 / f),
            sci(b1 / f),
            if a1 / f <= 1e4 && 1e4 <= b1 / f { ", where the thesis saw it" } else { "" },
            sci(a2 / f),
            sci(b2 / f),
            fmt_plain(super::experiments::STIFF_KS),
            sci(stiff)
        );
    }
    if let Some(sw) = find(CH7[3], Param::Sigma) {
        let done: Vec<String> = sw
            .points
            .iter()
            .filter(|p| p.error.is_none())
            .map(|p| {
                format!(
                    "σ = {} (min rcond {}, final {})",
                    fmt_plain(p.value),
                    p.metrics.rcond_min.map_or("—".into(), sci),
                    sci(p.metrics.formation_error_final)
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "- Case 4, Method III: the thesis shows every σ running through; ours stops at the singularity \
             (Table 7-5's note on case 4) except {}, whose conditioning stays just above our threshold 1e-5.",
            if done.is_empty() { "none".to_string() } else { done.join(", ") }
        );
    }
    let _ = writeln!(md);
}
