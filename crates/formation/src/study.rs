//! `formation study comm SCENARIO`: what each method can stand. Sweeps the controller period,
//! the network delay and the loss rate under every method in the sampled model (one process,
//! virtual time, deterministic), and writes `comm.csv`, figures of formation error and target
//! reached against delay (one curve per method and loss rate), and `margins.csv`: each method's
//! delay margin — the largest swept delay at which the run completes (no collision, no
//! divergence) with a maximum formation error at most [`MARGIN_MULTIPLE`] times its zero-delay
//! one, at the same period and no loss.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use formation_core::method::MethodKind;
use formation_plot::{lines, robot_color, LinePlot, Series};
use formation_sampled::sampled;
use formation_scenario::comm::{Comm, NS};
use formation_scenario::{Overrides, Scenario};

/// The stated multiple of the zero-delay error within which a delay is tolerated.
pub const MARGIN_MULTIPLE: f64 = 3.0;

/// `formation study …`
#[derive(clap::Args, Debug, Clone)]
pub struct StudyArgs {
    #[command(subcommand)]
    what: StudyKind,
}

#[derive(clap::Subcommand, Debug, Clone)]
enum StudyKind {
    /// Sweep period, delay and loss under each method (sampled clock); CSV, figures, margins.
    Comm(CommArgs),
}

/// `formation study comm`
#[derive(clap::Args, Debug, Clone)]
pub struct CommArgs {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Methods (default: lagrange, penalty, projection, those the scenario can run).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Controller periods of every robot and the coordinator, s.
    #[arg(long, value_delimiter = ',', default_value = "0.01")]
    pub periods: Vec<f64>,
    /// Fixed one-way delays of every link, s.
    #[arg(long, value_delimiter = ',', default_value = "0,0.005,0.01,0.02,0.05,0.1,0.2")]
    pub delays: Vec<f64>,
    /// Bernoulli loss rates of every link, in [0, 1).
    #[arg(long, value_delimiter = ',', default_value = "0,0.2")]
    pub losses: Vec<f64>,
    /// Network seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// End time, s (default: the scenario's).
    #[arg(long = "t-final")]
    pub t_final: Option<f64>,
    /// Output folder (comm.csv, margins.csv, figures).
    #[arg(long, default_value = "study-comm")]
    pub out: PathBuf,
}

/// One point of the sweep.
#[derive(Debug, Clone)]
pub struct Point {
    /// Method.
    pub method: MethodKind,
    /// Period, s.
    pub period: f64,
    /// Delay, s.
    pub delay: f64,
    /// Loss rate.
    pub loss: f64,
    /// Completed without a numerical failure.
    pub ok: bool,
    /// Maximum and final formation error.
    pub err_max: f64,
    /// Final formation error.
    pub err_final: f64,
    /// Target reached.
    pub reached: bool,
    /// Time of first reaching the target, s.
    pub reached_t: Option<f64>,
    /// Messages lost / received.
    pub lost: u64,
    /// Messages received.
    pub received: u64,
    /// Robot-seconds spent stale.
    pub stale_s: f64,
    /// The failure, if any.
    pub failure: String,
}

/// The `[control]`/`[network]` of one sweep point: every process at `period` (the coordinator
/// half a period later), every link `delay` and Bernoulli `loss`, stale only beyond
/// `delay + max(0.25 s, 10 periods)` so that the sweep measures the delay, not the safe action.
pub fn point_comm(base: &Comm, period: f64, delay: f64, loss: f64, seed: u64) -> Comm {
    let mut c = base.clone();
    let ns = ((period * NS).round() as u64).max(1);
    for t in &mut c.robots {
        t.period_ns = ns;
        t.phase_ns = 0;
    }
    c.coordinator.period_ns = ns;
    c.coordinator.phase_ns = ns / 2;
    c.default_link = formation_scenario::comm::LinkSpec { delay, loss, ..Default::default() };
    c.links.clear();
    c.max_age = delay + formation_scenario::comm::default_max_age(period);
    c.brake = formation_scenario::comm::DEFAULT_BRAKE.min(0.5 / period);
    c.seed = seed;
    c
}

/// Runs one point.
pub fn run_point(sc: &Scenario, kind: MethodKind, comm: &Comm) -> Result<Point> {
    let r = sampled::simulate(sc, kind, comm, false, |_| {})?;
    let m = &r.outcome.metrics;
    let period = comm.robots[0].period();
    Ok(Point {
        method: kind,
        period,
        delay: comm.default_link.delay,
        loss: comm.default_link.loss,
        ok: r.outcome.error.is_none(),
        err_max: m.formation_error_max,
        err_final: m.formation_error_final,
        reached: r.outcome.error.is_none() && m.target_reached,
        reached_t: m.target_first_reached_t,
        lost: r.comm.links.iter().map(|l| l.lost).sum(),
        received: r.comm.links.iter().map(|l| l.received).sum(),
        stale_s: r.comm.robots.iter().map(|x| x.stale_s).sum(),
        failure: r.outcome.error.map(|e| e.to_string()).unwrap_or_default(),
    })
}

/// The delay margin of `kind` at `period` (no loss): the largest delay up to which every swept
/// delay completes within [`MARGIN_MULTIPLE`] × the zero-delay error; `None` when even the
/// smallest swept delay fails.
pub fn margin(points: &[Point], kind: MethodKind, period: f64) -> Option<f64> {
    let mut row: Vec<&Point> =
        points.iter().filter(|p| p.method == kind && p.period == period && p.loss == 0.0).collect();
    row.sort_by(|a, b| a.delay.total_cmp(&b.delay));
    let zero = row.first().filter(|p| p.delay == 0.0 && p.ok)?.err_max;
    let mut best = None;
    for p in row {
        if p.ok && p.err_max <= MARGIN_MULTIPLE * zero {
            best = Some(p.delay);
        } else {
            break;
        }
    }
    best
}

fn methods(args: &CommArgs, sc: &Scenario) -> Result<Vec<MethodKind>> {
    let names: Vec<String> = if args.methods.is_empty() {
        vec!["lagrange".into(), "penalty".into(), "projection".into()]
    } else {
        args.methods.clone()
    };
    let mut out = Vec::new();
    for n in names {
        let kind = [MethodKind::Lagrange, MethodKind::Penalty, MethodKind::Projection, MethodKind::Free]
            .into_iter()
            .find(|k| k.name() == n)
            .with_context(|| {
                format!("--methods: unknown method \"{n}\" (use lagrange, penalty, projection)")
            })?;
        match sc.build_split(kind) {
            Ok(_) => out.push(kind),
            Err(e) if args.methods.is_empty() => eprintln!("study: {} skipped: {e}", kind.name()),
            Err(e) => return Err(e.into()),
        }
    }
    Ok(out)
}

/// Runs the sweep and writes its outputs; returns the points.
pub fn comm(args: &CommArgs) -> Result<Vec<Point>> {
    let ov = Overrides { t_final: args.t_final, ..Overrides::default() };
    let sc = Scenario::load_with(&args.scenario, &ov)?;
    let kinds = methods(args, &sc)?;
    for &h in &args.periods {
        anyhow::ensure!(
            h.is_finite() && h >= sc.sim.dt,
            "--periods: {h} s must be ≥ time.dt = {} s",
            sc.sim.dt
        );
    }
    for &d in &args.delays {
        anyhow::ensure!(d.is_finite() && d >= 0.0, "--delays: {d} s is negative; give delays ≥ 0");
    }
    for &l in &args.losses {
        anyhow::ensure!((0.0..1.0).contains(&l), "--losses: {l} is outside [0, 1)");
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut points = Vec::new();
    for &kind in &kinds {
        for &h in &args.periods {
            for &l in &args.losses {
                for &d in &args.delays {
                    let p = run_point(&sc, kind, &point_comm(&sc.comm, h, d, l, args.seed))?;
                    eprintln!(
                        "study {} {}: h {h} s, delay {d} s, loss {l}: {} err max {:.3e}",
                        sc.name(),
                        kind.name(),
                        if p.ok { "ok" } else { "FAILED" },
                        p.err_max
                    );
                    points.push(p);
                }
            }
        }
    }
    write_outputs(&sc, &args.out, &kinds, &args.periods, &args.losses, &points)?;
    Ok(points)
}

fn write_outputs(
    sc: &Scenario,
    out: &Path,
    kinds: &[MethodKind],
    periods: &[f64],
    losses: &[f64],
    points: &[Point],
) -> Result<()> {
    let mut csv = String::from(
        "scenario,method,period_s,delay_s,loss,completed,formation_error_max,formation_error_final,target_reached,target_reached_t,messages_lost,messages_received,stale_robot_s,failure\n",
    );
    for p in points {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:e},{:e},{},{},{},{},{},\"{}\"",
            sc.name(),
            p.method.name(),
            p.period,
            p.delay,
            p.loss,
            p.ok,
            p.err_max,
            p.err_final,
            p.reached,
            p.reached_t.map(|t| t.to_string()).unwrap_or_default(),
            p.lost,
            p.received,
            p.stale_s,
            p.failure.replace('"', "'")
        );
    }
    std::fs::write(out.join("comm.csv"), csv).context("cannot write comm.csv")?;
    let mut m = String::from("scenario,method,period_s,delay_margin_s,zero_delay_error_max,multiple\n");
    for &kind in kinds {
        for &h in periods {
            let zero = points
                .iter()
                .find(|p| p.method == kind && p.period == h && p.loss == 0.0 && p.delay == 0.0)
                .map_or(f64::NAN, |p| p.err_max);
            let mg = margin(points, kind, h).map_or("none".to_string(), |d| d.to_string());
            let _ = writeln!(m, "{},{},{h},{mg},{zero:e},{MARGIN_MULTIPLE}", sc.name(), kind.name());
        }
    }
    std::fs::write(out.join("margins.csv"), m).context("cannot write margins.csv")?;
    let h = periods[0];
    for (stem, title, y, log_y, f) in [
        ("error-max", "maximum formation error", "max formation error (7.4)", true, 0usize),
        ("error-final", "final formation error", "final formation error (7.4)", true, 1),
        ("reached", "target reached (1) or not (0)", "target reached", false, 2),
    ] {
        let mut series = Vec::new();
        for (ki, &kind) in kinds.iter().enumerate() {
            for (li, &l) in losses.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.method == kind && p.period == h && p.loss == l)
                    .map(|p| {
                        // Delay 0 is drawn at 1 ms on the log axis.
                        let x = (p.delay * 1e3).max(1.0);
                        let v = match f {
                            0 if p.ok => p.err_max,
                            1 if p.ok => p.err_final,
                            2 => f64::from(u8::from(p.reached)) + 0.02 * (ki * losses.len() + li) as f64,
                            _ => f64::NAN,
                        };
                        (x, v)
                    })
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut color = robot_color(ki);
                if li > 0 {
                    color = formation_plot::Rgb(color.0 / 2 + 100, color.1 / 2 + 100, color.2 / 2 + 100);
                }
                series.push(Series { label: format!("{} · loss {l}", kind.name()), color, points: pts });
            }
        }
        let t = format!("{} · {title} against delay (period {h} s)", sc.name());
        let plot = LinePlot {
            title: &t,
            x_label: "one-way delay, ms (0 drawn at 1)",
            y_label: y,
            series: &series,
            log_x: true,
            log_y,
        };
        lines(&plot, &out.join(stem)).map_err(|e| anyhow::anyhow!("cannot draw {stem}: {e}"))?;
    }
    Ok(())
}

/// `formation study …`
pub fn study(args: &StudyArgs) -> Result<()> {
    match &args.what {
        StudyKind::Comm(c) => {
            let points = comm(c)?;
            let kinds: Vec<MethodKind> = {
                let mut k: Vec<MethodKind> = points.iter().map(|p| p.method).collect();
                k.dedup();
                k
            };
            for kind in kinds {
                for &h in &c.periods {
                    match margin(&points, kind, h) {
                        Some(d) => println!("{}: delay margin at period {h} s: {d} s", kind.name()),
                        None => println!("{}: no delay margin at period {h} s", kind.name()),
                    }
                }
            }
            println!(
                "{}/ (comm.csv, margins.csv, error-max, error-final, reached .svg/.png)",
                c.out.display()
            );
            Ok(())
        }
    }
}
