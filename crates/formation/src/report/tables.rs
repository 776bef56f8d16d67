//! report.md's tables beside the thesis's: Table 7-5 (order of the formation error) with the
//! notes that explain every difference, Table 7-6 (times; measured) and Table 7-7.

use std::fmt::Write;

use formation_core::method::MethodKind;

use super::cases::{numeral, METHODS};
use super::compare::{order, Row};
use super::explain::{self, Evidence};
use super::markdown::{cell, sci, ten, MEASURED_BEGIN, MEASURED_END};
use super::thesis::{Basis, CASE3_METHOD_I_TEXT_SECONDS, TABLE_7_6, TABLE_7_7};
use super::Results;

/// A numbered note of Table 7-5.
pub struct Note {
    /// Chapter 7 case (1–4).
    pub case: u8,
    /// Method of the row.
    pub method: MethodKind,
    /// How the row compares: "more than one order apart", "within one order", "both fail".
    pub standing: &'static str,
    /// The note, in words.
    pub text: String,
}

fn standing(row: &Row) -> &'static str {
    match (row.within, row.cell.order) {
        (true, None) => "both fail",
        (true, Some(_)) => "within one order",
        (false, _) => "more than one order apart",
    }
}

/// The notes in table order: the explanation of every out-of-tolerance row and the sentences
/// for the other differences.
pub fn notes(rows: &[Row], ev: &Evidence) -> Vec<Note> {
    let extra = explain::notes(rows, ev);
    let mut out = Vec::new();
    for row in rows {
        let (case, method) = (row.cell.case, row.cell.method);
        match explain::reason(case, method) {
            Some(r) => {
                out.push(Note { case, method, standing: standing(row), text: explain::explain(r, row, ev) })
            }
            None if !row.within => out.push(Note {
                case,
                method,
                standing: standing(row),
                text: "UNEXPLAINED: more than one order from the thesis and no reason is known.".into(),
            }),
            None => {}
        }
        for (c, m, text) in &extra {
            if *c == case && *m == method {
                let standing = if explain::reason(case, method).is_some() || !row.within {
                    "another difference"
                } else {
                    standing(row)
                };
                out.push(Note { case, method, standing, text: text.clone() });
            }
        }
    }
    out
}

fn note_refs(notes: &[Note], case: u8, method: MethodKind) -> String {
    let refs: Vec<String> = notes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.case == case && n.method == method)
        .map(|(i, _)| format!("({})", i + 1))
        .collect();
    refs.join(" ")
}

fn thesis_order(row: &Row) -> String {
    row.cell.order.map_or("fails".to_string(), ten)
}

fn ours_short(row: &Row) -> String {
    let s = match (row.ours, &row.stopped) {
        (Some(o), _) => ten(o),
        (None, Some((t, _))) => format!("fails (t = {t:.3} s)"),
        (None, None) => "—".into(),
    };
    if row.within {
        s
    } else {
        format!("**{s}**")
    }
}

/// Table 7-5 beside ours, the detailed comparison, the sources and the notes.
pub fn table_7_5(md: &mut String, rows: &[Row], notes: &[Note]) {
    let _ = writeln!(md, "| case | I thesis | I ours | II thesis | II ours | III thesis | III ours |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for case in 1..=4u8 {
        let mut line = format!("| {case} |");
        for kind in METHODS {
            match rows.iter().find(|r| r.cell.case == case && r.cell.method == kind) {
                Some(r) => {
                    let n = note_refs(notes, case, kind);
                    let _ = write!(
                        line,
                        " {} | {}{}{} |",
                        thesis_order(r),
                        ours_short(r),
                        if n.is_empty() { "" } else { " " },
                        n
                    );
                }
                None => line.push_str(" — | — |"),
            }
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(
        md,
        "\nBold: more than one order of magnitude from the thesis; every such entry has a note saying why. \
         The numbers in parentheses are the notes below.\n"
    );
    let _ = writeln!(
        md,
        "| case | method | thesis | the thesis's number is | our max | our mean | our final | ours on that basis | Δ orders | notes |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let basis_value = match (r.value, r.best_ks, &r.stopped) {
            (Some(v), Some(ks), _) => {
                format!("{} at K_s = {} → {}", sci(v), super::thesis::fmt_plain(ks), ten(order(v)))
            }
            (Some(v), None, _) => format!("{} → {}", sci(v), ten(order(v))),
            (None, _, Some((t, _))) => format!("stops at t = {t:.3} s"),
            (None, _, None) => "—".into(),
        };
        let delta = match (r.delta, r.cell.basis, &r.stopped) {
            (Some(d), _, _) => format!("{d:+}"),
            (None, Basis::Fails, Some(_)) => "both fail".into(),
            _ => "—".into(),
        };
        let upto = if r.stopped.is_some() { " (until the stop)" } else { "" };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {}{upto} | {} | {} | {basis_value} | {delta} | {} |",
            r.cell.case,
            numeral(r.cell.method),
            thesis_order(r),
            r.cell.basis.describe(),
            sci(r.max),
            sci(r.mean),
            sci(r.final_),
            note_refs(notes, r.cell.case, r.cell.method)
        );
    }
    let _ = writeln!(md, "\nWhat each of the thesis's numbers is, in its own words:\n");
    for r in rows {
        let _ = writeln!(md, "- case {}, Method {}: {}", r.cell.case, numeral(r.cell.method), r.cell.source);
    }
    let _ = writeln!(md, "\n### Why ours differs\n");
    for (i, n) in notes.iter().enumerate() {
        let (case, m, what) = (n.case, numeral(n.method), n.standing);
        let _ = writeln!(md, "{}. **Case {case}, Method {m}** ({what}). {}", i + 1, n.text);
    }
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn ratio(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => format!("{:.2}", a / b),
        _ => "—".into(),
    }
}

/// Table 7-6 beside our times (a measured block).
pub fn table_7_6(md: &mut String, res: &Results) {
    let _ = writeln!(
        md,
        "Every run is a fixed-step DP5 run (the thesis's ode5) of the same number of steps for every method: \
         six right-hand-side evaluations per step whatever the method's stiffness, so a fixed-step solver \
         cannot spend more time on a stiffer method (the reason §7.5.2 gives for Method II being slower \
         than Method I does not apply); the times compare the cost of one evaluation. The thesis's are \
         seconds of MATLAB on a 1 GHz Pentium III, ours milliseconds of this program (median of {} runs, \
         one process, no output): only the ratios between methods compare. Case 2 in the thesis used the \
         numeric gradient search of App. A.2, which dominated its times; our case 2 uses the analytic \
         gradient, and the extra row reruns it with the A.2 search. §7.3 gives {CASE3_METHOD_I_TEXT_SECONDS} s \
         for Method I in case 3 where Table 7-6 gives 24.27 s. Case 4's Method I time is up to its stop at \
         the singularity.\n",
        res.reps
    );
    let _ = writeln!(md, "{MEASURED_BEGIN}");
    let _ = writeln!(
        md,
        "| case | thesis I [s] | thesis II [s] | thesis III [s] | thesis II/I | thesis III/I | ours I [ms] | ours II [ms] | ours III [ms] | ours II/I | ours III/I |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    let cell = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |v| format!("{v:.d$}"));
    for (case, t) in &res.times {
        let Some((_, th)) = TABLE_7_6.iter().find(|(c, _)| c == case) else { continue };
        let ours: Vec<Option<f64>> = t.iter().map(|&d| Some(ms(d))).collect();
        let _ = writeln!(
            md,
            "| {case} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            cell(th[0], 2),
            cell(th[1], 2),
            cell(th[2], 2),
            ratio(th[1], th[0]),
            ratio(th[2], th[0]),
            cell(ours[0], 1),
            cell(ours[1], 1),
            cell(ours[2], 1),
            ratio(ours[1], ours[0]),
            ratio(ours[2], ours[0])
        );
    }
    let s: Vec<Option<f64>> = METHODS.iter().map(|&k| res.exp.search_run(k).map(|r| ms(r.wall))).collect();
    let _ = writeln!(
        md,
        "| 2, with the A.2 search | 147.38 | 145.27 | 148.52 | {} | {} | {} | {} | {} | {} | {} |",
        ratio(Some(145.27), Some(147.38)),
        ratio(Some(148.52), Some(147.38)),
        cell(s[0], 0),
        cell(s[1], 0),
        cell(s[2], 0),
        ratio(s[1], s[0]),
        ratio(s[2], s[0])
    );
    let vals: Vec<f64> = s.iter().flatten().copied().collect();
    let hi = vals.iter().copied().fold(0.0, f64::max);
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        md,
        "\nWith the A.2 search (one run each) the slowest method takes {:.2}× the fastest's time, against {:.2}× \
         in the thesis's case 2: the search's potential evaluations dominate, as the thesis says.",
        hi / lo,
        148.52 / 145.27
    );
    let _ = writeln!(md, "{MEASURED_END}");
}

/// Table 7-7: the thesis's verdicts beside what our runs show.
pub fn table_7_7(md: &mut String, rows: &[Row], res: &Results) {
    let max_of = |kind: MethodKind, cases: &[u8]| -> f64 {
        rows.iter()
            .filter(|r| r.cell.method == kind && cases.contains(&r.cell.case))
            .map(|r| r.max)
            .fold(0.0, f64::max)
    };
    let ii: Vec<f64> = res
        .sweeps
        .iter()
        .filter(|s| s.param == super::sweeps::Param::Ks)
        .flat_map(|s| s.points.iter().filter(|p| p.value <= 1e4 && p.error.is_none()))
        .map(|p| p.metrics.formation_error_max)
        .collect();
    let ii_lo = ii.iter().cloned().fold(f64::INFINITY, f64::min);
    let ii_hi = ii.iter().cloned().fold(0.0, f64::max);
    let ours = [
        format!(
            "I: ≤ {} in cases 1–2, transients to {} where ċ jumps (case 3); II: {} … {} for K_s from 10 to 10⁴, ∝ 1/K_s; III: ≤ {} in cases 1–3",
            sci(max_of(MethodKind::Lagrange, &[1, 2])),
            sci(max_of(MethodKind::Lagrange, &[3])),
            sci(ii_lo),
            sci(ii_hi),
            sci(max_of(MethodKind::Projection, &[1, 2, 3]))
        ),
        "see Table 7-6 (measured): II needs no linear solve; I and III one small factorization per evaluation".to_string(),
        "I: a coordinator solves for λ every stage; II: each robot talks to its constraint neighbours only, no coordinator; III: a coordinator applies (SᵀMS)⁻¹ every stage (ARCHITECTURE.md)".to_string(),
        "I: expansion (case 3) with transients, stops at the collinear singularity (case 4); II: both; III: expansion exactly, stops at the singularity too (case 4)".to_string(),
    ];
    let _ = writeln!(md, "| aspect | thesis I | thesis II | thesis III | our runs |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for ((aspect, v), o) in TABLE_7_7.iter().zip(&ours) {
        let _ = writeln!(md, "| {aspect} | {} | {} | {} | {o} |", v[0], v[1], v[2]);
    }
}

/// The experiments the notes cite, with their results.
pub fn experiments(md: &mut String, res: &Results) {
    use super::experiments::{LOW_RCOND, NO_SIGMA, SEARCH_ANGLES, SEARCH_STEP, SLOW_RATE, STIFF_KS};
    let e = &res.exp;
    let line = |md: &mut String, what: &str, change: &str, r: &super::cases::CaseRun| {
        let m = &r.outcome.metrics;
        let _ = writeln!(
            md,
            "| {what} | {change} | {} | {} | {} | {:.3} m | {} |",
            sci(m.formation_error_max),
            sci(m.formation_error_mean),
            sci(m.formation_error_final),
            m.centroid_distance_final,
            cell(&r.ending())
        );
    };
    let _ = writeln!(md, "\nThe experiments the notes cite (each changes one thing of the case):\n");
    let _ = writeln!(md, "| run | change | max | mean | final | centroid to target | run |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    let search = format!("u from App. A.2's search ({SEARCH_ANGLES} angles, step {SEARCH_STEP}) instead of the unit descent direction");
    for r in &e.search {
        line(md, &format!("case 2, Method {}", numeral(r.kind)), &search, r);
    }
    line(md, "case 2, Method I", &format!("A.2 search and σ = {NO_SIGMA:e} (no σC)"), &e.search_no_sigma);
    line(
        md,
        "case 2, Method II",
        &format!("A.2 search and K_s = {}", super::thesis::fmt_plain(STIFF_KS)),
        &e.search_stiff,
    );
    line(
        md,
        "case 3, Method I",
        &format!(
            "β = {}, σ = {} (critically damped at {SLOW_RATE}/s)",
            2.0 * SLOW_RATE,
            SLOW_RATE * SLOW_RATE
        ),
        &e.slow_baumgarte,
    );
    for r in &e.through_singularity {
        line(
            md,
            &format!("case 4, Method {}", numeral(r.kind)),
            &format!("rcond threshold {LOW_RCOND:e} instead of 1e-5"),
            r,
        );
    }
}
