//! `formation field` and `formation kappa`: the navigation-function designer of the thesis's
//! §4.6 / App. A.4 GUI, with the spurious minima found by computation instead of by eye.
//!
//! `field` finds every critical point of a scenario's navigation function (4.17) (Newton on ∇φ
//! with the analytic Hessian from grid and ring seeds, see `formation_core::field::critical_points`),
//! prints them, and draws the contour plot (SVG, PNG) and the 3D surface (PNG) with them marked;
//! `--html` writes the interactive designer page instead. `kappa` scans κ and reports the
//! smallest κ whose only minimum is the target.

pub mod designer;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use formation_core::field::{
    critical_points, euler_characteristic, index_sum, kappa_scan, CriticalKind, CriticalOptions,
    CriticalPoint, KappaScan, NavigationFunction, Potential, Term,
};

use formation_plot::field::{field as field_plot, FieldPlot, PointKind};
use formation_plot::surface::{surface, SurfacePlot};
use formation_scenario::{Issue, Scenario, ScenarioError};

/// Options of `formation field`.
#[derive(clap::Args, Debug, Clone)]
pub struct FieldArgs {
    /// Scenario file with a `kind = "navigation"` term (e.g. configs/ch5-case3.toml).
    pub scenario: PathBuf,
    /// κ of (4.17) instead of the scenario's.
    #[arg(long, allow_negative_numbers = true)]
    pub kappa: Option<f64>,
    /// Folder for field.svg, field.png and surface.png (default runs/<scenario>-field/; with
    /// --html and no --out, no plots are written).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the interactive designer (one self-contained HTML page) to FILE.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Newton seeds per side of the grid over the workspace (plus rings around every obstacle).
    #[arg(long, default_value_t = 48)]
    pub grid: usize,
}

/// Options of `formation kappa`.
#[derive(clap::Args, Debug, Clone)]
pub struct KappaArgs {
    /// Scenario file with a `kind = "navigation"` term.
    pub scenario: PathBuf,
    /// First κ.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub from: f64,
    /// Last κ (included).
    #[arg(long, allow_negative_numbers = true, default_value_t = 10.0)]
    pub to: f64,
    /// κ increment.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.1)]
    pub step: f64,
    /// One line per κ (counts and spurious minima) instead of every critical point.
    #[arg(long)]
    pub brief: bool,
    /// Also write every critical point of every κ to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Newton seeds per side of the grid over the workspace.
    #[arg(long, default_value_t = 48)]
    pub grid: usize,
}

/// The scenario's navigation-function term, or an issue (exit status 2) saying there is none.
pub fn navigation_term(sc: &Scenario) -> Result<&NavigationFunction, ScenarioError> {
    sc.problem
        .field
        .terms
        .iter()
        .find_map(|t| match t {
            Term::Navigation(nf) => Some(nf),
            _ => None,
        })
        .ok_or_else(|| ScenarioError {
            path: sc.path.clone(),
            issues: vec![Issue {
                field: "field.terms".into(),
                problem: "has no navigation-function term (kind = \"navigation\"): `formation field` and \
                          `formation kappa` study the navigation function (4.17) only"
                    .into(),
                fix:
                    "add a [[field.terms]] table with kind = \"navigation\", kappa, workspace and obstacles \
                      (docs/scenario-format.md; configs/ch5-case3.toml is an example)"
                        .into(),
            }],
        })
}

fn options(grid: usize) -> Result<CriticalOptions> {
    if !(2..=2000).contains(&grid) {
        bail!("--grid {grid}: give a number of seeds per side from 2 to 2000");
    }
    Ok(CriticalOptions { grid, ..CriticalOptions::default() })
}

fn load(path: &Path) -> Result<(Scenario, NavigationFunction)> {
    let sc = Scenario::load(path)?;
    let nf = navigation_term(&sc)?.clone();
    Ok((sc, nf))
}

/// How a point is named in tables.
fn kind_name(p: &CriticalPoint) -> &'static str {
    match p.kind {
        CriticalKind::Minimum if p.is_target => "minimum (target)",
        CriticalKind::Minimum => "SPURIOUS MINIMUM",
        k => k.name(),
    }
}

/// The critical points as a table: x, y, φ, the Hessian's eigenvalues, kind.
pub fn critical_table(points: &[CriticalPoint], indent: &str) -> String {
    let mut s =
        format!("{indent}{:>12} {:>12} {:>14} {:>11} {:>11}  kind\n", "x", "y", "phi", "lambda1", "lambda2");
    for p in points {
        let _ = writeln!(
            s,
            "{indent}{:>12.6} {:>12.6} {:>14} {:>11.3e} {:>11.3e}  {}",
            p.position.x,
            p.position.y,
            fmt_phi(p.value),
            p.eigenvalues[0],
            p.eigenvalues[1],
            kind_name(p)
        );
    }
    s
}

/// φ with 10 decimals, or in scientific notation when that would show only zeros.
fn fmt_phi(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-4 {
        format!("{v:.6e}")
    } else {
        format!("{v:.10}")
    }
}

/// "index sum −3 = 1 − M (complete)" or what is wrong.
fn index_line(nf: &NavigationFunction, points: &[CriticalPoint]) -> String {
    let chi = euler_characteristic(nf);
    match index_sum(points) {
        Some(s) if s == chi => format!("index sum #min − #saddle + #max = {s} = 1 − M: the list is complete"),
        Some(s) => format!(
            "index sum #min − #saddle + #max = {s} ≠ 1 − M = {chi}: some critical points were missed \
             (try a larger --grid)"
        ),
        None => "a degenerate critical point: φ is not a Morse function at this κ".to_string(),
    }
}

/// One-line verdict for one κ.
fn verdict(kappa: f64, points: &[CriticalPoint]) -> String {
    let spurious: Vec<&CriticalPoint> = points.iter().filter(|p| p.is_spurious_minimum()).collect();
    let saddles = points.iter().filter(|p| p.kind == CriticalKind::Saddle).count();
    let degenerate = points.iter().filter(|p| p.kind == CriticalKind::Degenerate).count();
    if spurious.is_empty() && degenerate == 0 {
        format!(
            "κ = {kappa}: the target is the only minimum ({saddles} saddle{}): a navigation function",
            if saddles == 1 { "" } else { "s" }
        )
    } else {
        let at: Vec<String> =
            spurious.iter().map(|p| format!("({:.4}, {:.4})", p.position.x, p.position.y)).collect();
        format!(
            "κ = {kappa}: NOT a navigation function: {} spurious minim{}{}{}",
            spurious.len(),
            if spurious.len() == 1 { "um" } else { "a" },
            if at.is_empty() { String::new() } else { format!(" at {}", at.join(", ")) },
            if degenerate > 0 { format!(", {degenerate} degenerate point(s)") } else { String::new() }
        )
    }
}

/// `formation field`: prints the critical points and writes the plots and/or the designer.
///
/// # Errors
/// [`ScenarioError`] (exit status 2) for an invalid scenario or one without a navigation
/// term; other errors (exit status 1) for bad options or files that cannot be written.
pub fn field(args: &FieldArgs) -> Result<()> {
    let (sc, nf) = load(&args.scenario)?;
    let nf = match args.kappa {
        Some(k) => nf.with_kappa(k).map_err(|e| anyhow::anyhow!("--kappa {k}: {e}"))?,
        None => nf,
    };
    let opts = options(args.grid)?;
    let t = Instant::now();
    let points = critical_points(&nf, &opts);
    let elapsed = t.elapsed().as_secs_f64();
    let (c, r0) = (nf.workspace_center(), nf.workspace_radius());
    println!(
        "{}: navigation function (4.17), κ = {}, workspace r_0 = {r0} about ({}, {}), {} obstacles, target ({}, {})",
        sc.name(),
        nf.kappa(),
        c.x,
        c.y,
        nf.obstacle_count(),
        nf.target().x,
        nf.target().y
    );
    let others = sc.problem.field.terms.len() - 1;
    if others > 0 {
        println!(
            "(the scenario's field has {others} other term(s); only the navigation function is analysed)"
        );
    }
    println!("critical points ({} found in {elapsed:.3} s):", points.len());
    print!("{}", critical_table(&points, "  "));
    println!("{}", index_line(&nf, &points));
    println!("{}", verdict(nf.kappa(), &points));

    if let Some(html) = &args.html {
        let page = designer::page(&designer::World::new(&sc, &nf))?;
        write_file(html, page.as_bytes())?;
        println!("designer: {} (open it in a browser)", html.display());
    }
    if args.html.is_none() || args.out.is_some() {
        let out =
            args.out.clone().unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-field", sc.name())));
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
        plots(&sc, &nf, &points, &out)?;
        println!(
            "plots: {}, {}, {}",
            out.join("field.svg").display(),
            out.join("field.png").display(),
            out.join("surface.png").display()
        );
    }
    Ok(())
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// logit φ = ln(φ / (1 − φ)) = −ln(expm1(ln(1 + t)/κ)) with t = β/γ^κ, accurate where φ
/// rounds to 1 (the plateau of large κ) and where φ underflows (small κ); contours of it are
/// contours of φ. NaN outside the free space, −∞ at the target.
fn logit_phi(nf: &NavigationFunction, q: formation_core::Vec2) -> f64 {
    if !in_free_space(nf.clearance(q)) {
        return f64::NAN;
    }
    let k = nf.kappa();
    let g = (q - nf.target()).norm_squared();
    let t = nf.beta(q) * g.powf(-k);
    -((t.ln_1p() / k).exp_m1()).ln()
}

fn point_kind(p: &CriticalPoint) -> PointKind {
    match p.kind {
        CriticalKind::Minimum if p.is_target => PointKind::Target,
        CriticalKind::Minimum => PointKind::SpuriousMinimum,
        CriticalKind::Saddle => PointKind::Saddle,
        CriticalKind::Maximum => PointKind::Maximum,
        CriticalKind::Degenerate => PointKind::Degenerate,
    }
}

/// field.svg, field.png and surface.png in `out`.
fn plots(sc: &Scenario, nf: &NavigationFunction, points: &[CriticalPoint], out: &Path) -> Result<()> {
    let (c, r0) = (nf.workspace_center(), nf.workspace_radius());
    let pad = 1.03 * r0;
    let bounds = ([c.x - pad, c.x + pad], [c.y - pad, c.y + pad]);
    let obstacles: Vec<([f64; 2], f64)> = nf.obstacles().iter().map(|&(q, r)| (q.into(), r)).collect();
    let value = |x: f64, y: f64| nf.value(formation_core::Vec2::new(x, y));
    let logit = |x: f64, y: f64| logit_phi(nf, formation_core::Vec2::new(x, y));
    let mut critical: Vec<([f64; 2], PointKind)> =
        points.iter().map(|p| (p.position.into(), point_kind(p))).collect();
    if !points.iter().any(|p| p.is_target) {
        critical.push((nf.target().into(), PointKind::Target));
    }
    let robots: Vec<(String, [f64; 2])> =
        sc.names.iter().zip(&sc.init).map(|(n, i)| (n.clone(), i.position.into())).collect();
    let spurious = points.iter().filter(|p| p.is_spurious_minimum()).count();
    let title = format!(
        "{}: φ, κ = {}, {}",
        sc.name(),
        nf.kappa(),
        match spurious {
            0 => "no spurious minimum".to_string(),
            1 => "1 spurious minimum".to_string(),
            n => format!("{n} spurious minima"),
        }
    );
    field_plot(
        &FieldPlot {
            title: &title,
            bounds,
            workspace: (c.into(), r0),
            obstacles: &obstacles,
            value: &logit,
            critical: &critical,
            robots: &robots,
        },
        &out.join("field"),
    )?;
    let marked: Vec<([f64; 2], f64, PointKind)> =
        points.iter().map(|p| (p.position.into(), p.value, point_kind(p))).collect();
    let t = nf.target();
    let title = format!(
        "{}: φ (clipped to [0, 1]) over {:.0} % of r_0, κ = {}, minimum at ({}, {})",
        sc.name(),
        100.0 * formation_plot::surface::RIM,
        nf.kappa(),
        t.x,
        t.y
    );
    surface(
        &SurfacePlot {
            title: &title,
            domain: (c.into(), r0),
            value: &value,
            view: surface_view(nf, points),
            points: &marked,
        },
        &out.join("surface.png"),
    )
}

/// A viewpoint with the first spurious minimum, or else the target, in front (points behind
/// the obstacles' peaks would be hidden): plotters' front corner is at angle π/2 − yaw.
fn surface_view(nf: &NavigationFunction, points: &[CriticalPoint]) -> (f64, f64) {
    let focus = points.iter().find(|p| p.is_spurious_minimum()).map_or(nf.target(), |p| p.position);
    let d = focus - nf.workspace_center();
    let yaw = if d.norm() > 1e-9 * nf.workspace_radius() {
        std::f64::consts::FRAC_PI_2 - d.y.atan2(d.x) + 0.5
    } else {
        0.75
    };
    (yaw, 0.85)
}

/// κ from `from` to `to` (included) by `step`, each rounded to 10 decimals.
///
/// # Errors
/// Unless `0 < from ≤ to`, `step > 0`, all finite, and at most 100 000 values.
pub fn kappa_values(from: f64, to: f64, step: f64) -> Result<Vec<f64>> {
    if !(from.is_finite() && to.is_finite() && step.is_finite()) {
        bail!("--from {from} --to {to} --step {step}: give finite numbers");
    }
    if !(from > 0.0 && to >= from && step > 0.0) {
        bail!("--from {from} --to {to} --step {step}: need 0 < from ≤ to and step > 0");
    }
    let n = ((to - from) / step + 1e-9).floor() as u64 + 1;
    if n > 100_000 {
        bail!("--from {from} --to {to} --step {step}: {n} values of κ; use a larger step (at most 100000 values)");
    }
    Ok((0..n).map(|i| ((from + step * i as f64) * 1e10).round() / 1e10).collect())
}

/// The scan, split over the machine's cores.
fn parallel_scan(nf: &NavigationFunction, kappas: &[f64], opts: &CriticalOptions) -> Result<KappaScan> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, kappas.len().max(1));
    // Interleaved, so that every thread gets cheap and costly κ alike.
    let chunks: Vec<Vec<f64>> =
        (0..threads).map(|t| kappas.iter().copied().skip(t).step_by(threads).collect()).collect();
    let parts: Vec<Result<KappaScan, _>> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks.iter().map(|c| s.spawn(move || kappa_scan(nf, c, opts))).collect();
        handles.into_iter().map(|h| h.join().expect("a κ scan thread panicked")).collect()
    });
    let mut steps = vec![];
    for p in parts {
        steps.extend(p.map_err(|e| anyhow::anyhow!("κ: {e}"))?.steps);
    }
    steps.sort_by(|a, b| a.kappa.total_cmp(&b.kappa));
    Ok(KappaScan::from_steps(steps))
}

/// `formation kappa`: the critical points for every κ of the range, and the smallest κ whose
/// only minimum is the target.
///
/// # Errors
/// As [`field`].
pub fn kappa(args: &KappaArgs) -> Result<KappaScan> {
    let (sc, nf) = load(&args.scenario)?;
    let kappas = kappa_values(args.from, args.to, args.step)?;
    let opts = options(args.grid)?;
    let t = Instant::now();
    let scan = parallel_scan(&nf, &kappas, &opts)?;
    let elapsed = t.elapsed().as_secs_f64();
    println!(
        "{}: critical points of the navigation function for κ = {} … {} (step {}), {} obstacles",
        sc.name(),
        args.from,
        args.to,
        args.step,
        nf.obstacle_count()
    );
    println!(
        "{:>8} {:>4} {:>7} {:>4} {:>6} {:>6}  verdict",
        "kappa", "min", "saddle", "max", "degen", "index"
    );
    let mut csv = String::from("kappa,x,y,phi,lambda1,lambda2,kind,is_target\n");
    for step in &scan.steps {
        let n = |k| step.count(k);
        let idx = index_sum(&step.points).map_or("-".to_string(), |s| s.to_string());
        let v = verdict(step.kappa, &step.points);
        let short = v.split_once(": ").map_or(v.as_str(), |(_, rest)| rest);
        println!(
            "{:>8} {:>4} {:>7} {:>4} {:>6} {:>6}  {short}",
            step.kappa,
            n(CriticalKind::Minimum),
            n(CriticalKind::Saddle),
            n(CriticalKind::Maximum),
            n(CriticalKind::Degenerate),
            idx
        );
        if !args.brief {
            print!("{}", critical_table(&step.points, "           "));
        }
        for p in &step.points {
            let _ = writeln!(
                csv,
                "{},{:e},{:e},{:e},{:e},{:e},{},{}",
                step.kappa,
                p.position.x,
                p.position.y,
                p.value,
                p.eigenvalues[0],
                p.eigenvalues[1],
                p.kind.name(),
                p.is_target
            );
        }
    }
    println!("{}", summary(&scan, args));
    println!("({} values of κ in {elapsed:.2} s)", scan.steps.len());
    if let Some(path) = &args.csv {
        write_file(path, csv.as_bytes())?;
        println!("csv: {}", path.display());
    }
    Ok(scan)
}

/// The closing lines of `formation kappa`.
fn summary(scan: &KappaScan, args: &KappaArgs) -> String {
    let range = format!("[{}, {}] (step {})", args.from, args.to, args.step);
    let bad = |s: &&formation_core::field::KappaStep| !s.is_navigation_function();
    match (scan.first_valid, scan.valid_from) {
        (None, _) => format!(
            "no κ in {range} makes the target the only minimum: try a larger --to (Rimon–Koditschek: \
             every large enough κ does)"
        ),
        (Some(first), Some(from)) if first == from => {
            format!("smallest κ in {range} whose only minimum is the target: {first} (and every scanned κ above it)")
        }
        (Some(first), from) => {
            let failing: Vec<f64> =
                scan.steps.iter().filter(|s| s.kappa > first).filter(bad).map(|s| s.kappa).collect();
            let head = match from {
                Some(k) => format!("smallest κ in {range} from which the target is the only minimum: {k}"),
                None => format!("the largest κ scanned, {}, has spurious minima: try a larger --to", args.to),
            };
            format!(
                "{head}\n(κ = {first} is valid too, but κ = {} {} not)",
                ranges(&failing, &scan.steps.iter().map(|s| s.kappa).collect::<Vec<_>>()),
                if failing.len() == 1 { "is" } else { "are" }
            )
        }
    }
}

/// `values` (a subset of the sorted `all`) as runs of consecutive members: "1.1–3.1, 4.5".
fn ranges(values: &[f64], all: &[f64]) -> String {
    let mut out: Vec<String> = vec![];
    let mut run: Option<(f64, f64, usize)> = None;
    for (i, &k) in all.iter().enumerate() {
        if values.contains(&k) {
            run = Some(match run {
                Some((a, _, j)) if j + 1 == i => (a, k, i),
                Some((a, b, _)) => {
                    out.push(if a == b { a.to_string() } else { format!("{a}–{b}") });
                    (k, k, i)
                }
                None => (k, k, i),
            });
        }
    }
    if let Some((a, b, _)) = run {
        out.push(if a == b { a.to_string() } else { format!("{a}–{b}") });
    }
    out.join(", ")
}

/// Whether a clearance says "in free space": positive, and not NaN (a NaN clearance, at a
/// point where the field is undefined, is not free).
fn in_free_space(clearance: f64) -> bool {
    clearance > 0.0
}
