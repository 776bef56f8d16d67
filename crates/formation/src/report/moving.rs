//! Beyond the thesis: a moving target, a moving obstacle, wheeled robots.
//!
//! - What Ge and Cui's velocity term (3.5) changes when the team follows a target along a
//!   polyline (`follow-polyline` with (3.2), `follow-polyline-v` with (3.5)): the lag on the
//!   straight segment, the overshoot at the corner and the settling after the target stops, each
//!   measured on every method and predicted from the centroid's equation (the constraint forces
//!   cancel in the sum over the robots, so the centroid is one damped point mass driven by the
//!   target).
//! - The moving obstacle's crossing (`crossing`): clearance and delay.
//! - The wheeled teams (`unicycle-team`, `unicycle-limits`, `mixed-team`): offset points as point
//!   masses, and what wheel limits cost.

use std::path::Path;

use anyhow::{bail, Context, Result};
use formation_core::field::{Drive, Term};
use formation_core::method::MethodKind;
use formation_core::motion::Motion;
use formation_core::robot::RobotModel;
use formation_core::{Instant, Vec2};
use formation_scenario::Scenario;

use super::cases::{self, CaseRun, METHODS};

/// The two following scenarios: without and with the velocity term.
pub const FOLLOW: [&str; 2] = ["follow-polyline", "follow-polyline-v"];
/// The moving obstacle's scenario.
pub const CROSSING: &str = "crossing";
/// The wheeled teams.
pub const WHEELED: [&str; 3] = ["unicycle-team", "unicycle-limits", "mixed-team"];
/// The lag is the mean tracking error over [`LAG_FROM`, corner): the straight segment after the
/// start's transient has died out (e^{−ζ ω_n t} < 10⁻³ at ζ ω_n = 0.5/s).
pub const LAG_FROM: f64 = 15.0;
/// Settled: the tracking error stays below this for the rest of the run.
pub const SETTLED: f64 = 0.01;
/// The snapshots of the crossing figure, s.
pub const CROSSING_SNAPSHOTS: [f64; 6] = [0.0, 4.0, 6.0, 7.5, 9.0, 16.0];

/// The centroid's equation m c̈ = −K (c − q_t) − k ċ − c_v (ċ − v_t): summing M q̈ = u − k q̇ − Jᵀλ
/// over the robots, the constraint forces cancel (each edge pushes its two robots equally and
/// oppositely), and with a quadratic attraction every robot's pull is linear in its distance to
/// the target, so the pulls sum to the centroid's. Read off a scenario with equal masses and
/// dampings, the raw drive and one attraction: (3.2) with m = 2 (K = k_f ξ, c_v = 0) or (3.5)
/// with m = n = 2 (K = 2 k_f α_p, c_v = 2 k_f α_v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centroid {
    /// m.
    pub mass: f64,
    /// K.
    pub stiffness: f64,
    /// k, on the absolute velocity.
    pub damping: f64,
    /// c_v, on the velocity relative to the target.
    pub relative: f64,
}

impl Centroid {
    /// The equation of `sc`'s centroid, if its field and robots have the form above.
    pub fn of(sc: &Scenario) -> Option<Self> {
        let p = &sc.problem;
        let Drive::Raw { k_f } = p.drive else { return None };
        let r0 = p.robots.first()?;
        if p.robots.iter().any(|r| r.mass != r0.mass || r.damping != r0.damping) {
            return None;
        }
        let [term] = &p.field.terms[..] else { return None };
        let (stiffness, relative) = match term {
            Term::Attraction(a) if a.m() == 2.0 => (k_f * a.xi(), 0.0),
            Term::Velocity(v) => {
                let (alpha_p, m, alpha_v, n) = v.gains();
                if m != 2.0 || n != 2.0 {
                    return None;
                }
                (2.0 * k_f * alpha_p, 2.0 * k_f * alpha_v)
            }
            _ => return None,
        };
        Some(Self { mass: r0.mass, stiffness, damping: r0.damping, relative })
    }

    /// Natural frequency ω_n = √(K/m).
    pub fn natural(&self) -> f64 {
        (self.stiffness / self.mass).sqrt()
    }

    /// Damping ratio ζ = (k + c_v) / (2 √(m K)).
    pub fn zeta(&self) -> f64 {
        (self.damping + self.relative) / (2.0 * (self.mass * self.stiffness).sqrt())
    }

    /// Steady lag behind a target at constant speed: e = k |v_t| / K (only the absolute
    /// damping lags; (3.5)'s term vanishes at ċ = v_t).
    pub fn lag(&self, speed: f64) -> f64 {
        self.damping * speed / self.stiffness
    }

    /// The centroid's path along `target` from `c0` at rest, by RK4 on the scenario's step grid
    /// (a waypoint's kink is a step boundary, each stage on its step's segment): one point per
    /// grid time.
    pub fn path(
        &self,
        target: &Motion,
        c0: Vec2,
        grid: &mut formation_core::grid::TimeGrid,
    ) -> Vec<(f64, Vec2)> {
        let acc = |c: Vec2, v: Vec2, at: Instant| {
            let q = target.at(at);
            (-(c - q.position) * self.stiffness - v * self.damping - (v - q.velocity) * self.relative)
                / self.mass
        };
        let (mut c, mut v) = (c0, Vec2::zeros());
        let mut out = vec![(grid.time(), c)];
        while let Some((t0, t1)) = grid.next_step() {
            let h = t1 - t0;
            let at = |t: f64| Instant { t, step_start: t0 };
            let (k1c, k1v) = (v, acc(c, v, at(t0)));
            let (k2c, k2v) =
                (v + k1v * (h / 2.0), acc(c + k1c * (h / 2.0), v + k1v * (h / 2.0), at(t0 + h / 2.0)));
            let (k3c, k3v) =
                (v + k2v * (h / 2.0), acc(c + k2c * (h / 2.0), v + k2v * (h / 2.0), at(t0 + h / 2.0)));
            let (k4c, k4v) = (v + k3v * h, acc(c + k3c * h, v + k3v * h, at(t1)));
            c += (k1c + k2c * 2.0 + k3c * 2.0 + k4c) * (h / 6.0);
            v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
            out.push((t1, c));
        }
        out
    }
}

/// The corner and the stop of a target path with three waypoints: (corner time, corner point,
/// the first segment's direction, stop time).
fn corner(target: &Motion) -> Option<(f64, Vec2, Vec2, f64)> {
    let Motion::Waypoints(w) = target else { return None };
    let [a, b, c] = w[..] else { return None };
    Some((b.0, b.1, (b.1 - a.1).normalize(), c.0))
}

/// What following a target along a polyline looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Following {
    /// Mean tracking error over [`LAG_FROM`, corner).
    pub lag: f64,
    /// Largest distance of the centroid beyond the corner along the first segment's direction,
    /// between the corner and the stop.
    pub overshoot: f64,
    /// Time after the stop until the tracking error stays below [`SETTLED`]; `None` if it never
    /// does.
    pub settling: Option<f64>,
}

/// Measures a centroid path `(t, c)` against `target`.
pub fn measure(path: &[(f64, Vec2)], target: &Motion) -> Option<Following> {
    let (t_corner, q_corner, dir, t_stop) = corner(target)?;
    let err = |&(t, c): &(f64, Vec2)| (c - target.position(Instant::at(t))).norm();
    let lagging: Vec<f64> = path.iter().filter(|(t, _)| (LAG_FROM..t_corner).contains(t)).map(err).collect();
    let lag = lagging.iter().sum::<f64>() / lagging.len().max(1) as f64;
    let overshoot = path
        .iter()
        .filter(|(t, _)| (t_corner..t_stop).contains(t))
        .map(|(_, c)| (c - q_corner).dot(&dir))
        .fold(f64::NEG_INFINITY, f64::max);
    let last_unsettled = path.iter().rposition(|p| err(p) >= SETTLED)?;
    let settling = path.get(last_unsettled + 1).map(|p| (p.0 - t_stop).max(0.0));
    Some(Following { lag, overshoot, settling })
}

/// The centroid of every row of a run.
pub fn centroid(run: &CaseRun) -> Vec<(f64, Vec2)> {
    let tr = &run.trajectory;
    let n = tr.pos.len() as f64;
    (0..tr.t.len())
        .map(|i| {
            let c = tr.pos.iter().fold(Vec2::zeros(), |a, p| a + Vec2::new(p[i][0], p[i][1])) / n;
            (tr.t[i], c)
        })
        .collect()
}

/// One following scenario: its equation, the prediction, and every method's run.
#[derive(Debug, Clone)]
pub struct FollowCase {
    /// Scenario name.
    pub name: String,
    /// The centroid's equation.
    pub model: Centroid,
    /// The target's speed.
    pub speed: f64,
    /// The equation's path.
    pub predicted_path: Vec<(f64, Vec2)>,
    /// Measured on the equation's path.
    pub predicted: Following,
    /// Each method's run and its measures.
    pub runs: Vec<(CaseRun, Following)>,
    /// Largest distance between each run's centroid and the equation's, per run.
    pub deviation: Vec<f64>,
}

/// Everything the section is written from.
#[derive(Debug, Clone)]
pub struct Study {
    /// follow-polyline and follow-polyline-v.
    pub follow: Vec<FollowCase>,
    /// The crossing under each method.
    pub crossing: Vec<CaseRun>,
    /// When the crossing team first reaches the target without the disc (Method I).
    pub crossing_alone_t: Option<f64>,
    /// The wheeled teams under each method, in [`WHEELED`] order.
    pub wheeled: Vec<CaseRun>,
    /// Largest position difference between unicycle-team and the same team as point masses,
    /// per method.
    pub as_points: Vec<(MethodKind, f64)>,
}

/// The scenarios of the section, loaded from `configs`.
pub fn scenarios(configs: &Path) -> Result<Vec<Scenario>> {
    FOLLOW.iter().chain([CROSSING].iter()).chain(WHEELED.iter()).map(|n| cases::load(configs, n)).collect()
}

/// Largest difference of any robot's position between two runs with the same rows.
fn max_difference(a: &CaseRun, b: &CaseRun) -> f64 {
    let (a, b) = (&a.trajectory, &b.trajectory);
    if a.t != b.t {
        return f64::INFINITY;
    }
    let mut worst = 0.0_f64;
    for (pa, pb) in a.pos.iter().zip(&b.pos) {
        for (x, y) in pa.iter().zip(pb) {
            worst = worst.max((x[0] - y[0]).abs()).max((x[1] - y[1]).abs());
        }
    }
    worst
}

/// Runs the section's scenarios (`scs` from [`scenarios`]).
pub fn run(scs: &[Scenario], mut progress: impl FnMut(&str)) -> Result<Study> {
    let find = |n: &str| scs.iter().find(|s| s.name() == n).with_context(|| format!("no scenario {n}"));
    let mut follow = Vec::new();
    for name in FOLLOW {
        let sc = find(name)?;
        let Some(model) = Centroid::of(sc) else { bail!("{name}: not a single quadratic attraction") };
        let c0 = sc.init.iter().fold(Vec2::zeros(), |a, i| a + i.position) / sc.init.len() as f64;
        let predicted_path = model.path(&sc.problem.target, c0, &mut sc.sim.grid(&sc.problem.kinks()));
        let predicted =
            measure(&predicted_path, &sc.problem.target).with_context(|| format!("{name}: no corner"))?;
        let speed = sc.problem.target.at(Instant::at(LAG_FROM)).velocity.norm();
        let mut runs = Vec::new();
        let mut deviation = Vec::new();
        for kind in METHODS {
            progress(&format!("{name} {}", kind.name()));
            let r = cases::run(sc, kind, true)?;
            let path = centroid(&r);
            let m = measure(&path, &sc.problem.target).context("measure")?;
            if path.len() != predicted_path.len() {
                bail!(
                    "{name} {}: {} rows, the equation has {}",
                    kind.name(),
                    path.len(),
                    predicted_path.len()
                );
            }
            deviation
                .push(path.iter().zip(&predicted_path).map(|(a, b)| (a.1 - b.1).norm()).fold(0.0, f64::max));
            runs.push((r, m));
        }
        follow.push(FollowCase {
            name: name.into(),
            model,
            speed,
            predicted_path,
            predicted,
            runs,
            deviation,
        });
    }
    let sc = find(CROSSING)?;
    let mut crossing = Vec::new();
    for kind in METHODS {
        progress(&format!("{CROSSING} {}", kind.name()));
        crossing.push(cases::run(sc, kind, true)?);
    }
    let mut alone = sc.clone();
    alone.problem.field.terms.retain(|t| t.motions().iter().all(|m| m.is_fixed()));
    progress(&format!("{CROSSING} lagrange without the disc"));
    let crossing_alone_t =
        cases::run(&alone, MethodKind::Lagrange, false)?.outcome.metrics.target_first_reached_t;
    let mut wheeled = Vec::new();
    for name in WHEELED {
        let sc = find(name)?;
        for kind in METHODS {
            progress(&format!("{name} {}", kind.name()));
            wheeled.push(cases::run(sc, kind, true)?);
        }
    }
    let team = find(WHEELED[0])?;
    let mut points = team.clone();
    for r in &mut points.problem.robots {
        r.model = RobotModel::PointDynamic;
    }
    let mut as_points = Vec::new();
    for (k, kind) in METHODS.into_iter().enumerate() {
        progress(&format!("{} {} as point masses", team.name(), kind.name()));
        let p = cases::run(&points, kind, true)?;
        as_points.push((kind, max_difference(&wheeled[k], &p)));
    }
    Ok(Study { follow, crossing, crossing_alone_t, wheeled, as_points })
}

fn seconds(s: Option<f64>) -> String {
    s.map_or("never".into(), |s| format!("{s:.2} s"))
}

/// The section, into `md`; `figs` the figures of [`super::gallery::Place::Moving`].
pub fn render(md: &mut String, s: &Study, figs: &[super::gallery::Fig]) {
    use super::cases::numeral;
    use super::markdown::{fig, sci};
    use std::fmt::Write;
    let _ = writeln!(md, "\n## Beyond the thesis: moving targets, a moving obstacle, wheeled robots\n");
    let _ = writeln!(
        md,
        "Scenarios of issue 14, not in the thesis (§3.1.1 introduces the velocity form (3.5) for a moving \
         target \"later\"; §5.2's unicycle runs alone). Every run: DP5, one process, split form.\n"
    );
    let _ = writeln!(md, "### What the velocity term changes\n");
    let (Some(a), Some(b)) = (s.follow.first(), s.follow.get(1)) else { return };
    let _ = writeln!(
        md,
        "`{}` and `{}`: a triangle follows a target along a polyline at {} m/s (east for 20 s, a right-angle \
         turn, north for 10 s, stop), pulled by (3.2) in the first and by Ge and Cui's (3.5) in the second, \
         with the same position stiffness. Summing M q̈ = u − k q̇ − Jᵀλ over the robots, the constraint \
         forces cancel and the quadratic pulls add up to the centroid's, so the centroid c is one damped \
         point mass driven by the target: m c̈ = −K (c − q_t) − k ċ − c_v (ċ − v_t), with K = k_f ξ = {} and \
         c_v = 0 under (3.2), K = 2 k_f α_p = {} and c_v = 2 k_f α_v = {} under (3.5), m = {}, k = {}. The \
         \"predicted\" rows integrate that equation (RK4 on the same steps); the others are the runs.\n",
        a.name, b.name, a.speed, a.model.stiffness, b.model.stiffness, b.model.relative, a.model.mass, a.model.damping
    );
    let _ = writeln!(
        md,
        "| scenario | run | lag on the straight, t ∈ [{LAG_FROM}, 20) s [m] | overshoot past the corner [m] | \
         settling below {SETTLED} m after the stop | formation error max |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for c in &s.follow {
        let p = &c.predicted;
        let _ = writeln!(
            md,
            "| {} | predicted (ζ = {:.2}, ω_n = {:.2}/s) | {:.4} | {:.4} | {} | — |",
            c.name,
            c.model.zeta(),
            c.model.natural(),
            p.lag,
            p.overshoot,
            seconds(p.settling)
        );
        for (r, m) in &c.runs {
            let _ = writeln!(
                md,
                "| {} | Method {} | {:.4} | {:.4} | {} | {} |",
                c.name,
                numeral(r.kind),
                m.lag,
                m.overshoot,
                seconds(m.settling),
                sci(r.outcome.metrics.formation_error_max)
            );
        }
    }
    let lag = a.model.lag(a.speed);
    let _ = writeln!(
        md,
        "\n- Lag: on a straight segment the steady error solves 0 = −K e − k v_t − c_v (v_t − v_t), so \
         e = k |v_t| / K = {lag:.4} m behind the target in both runs. The velocity term cannot remove it: it \
         vanishes once the team moves with the target, while the robots' own damping −k v acts on their \
         absolute velocity and keeps pulling back by k |v_t| = {:.2} N per unit mass.\n\
         - Overshoot at the corner: the target's velocity turns by 90° at once (Δv = {:.3} m/s); the centroid \
         keeps its own, so the error's velocity jumps by −Δv and the oscillator rings it out. Its damping ratio \
         ζ = (k + c_v)/(2√(mK)) is {:.2} under (3.2): the centroid runs {:.3} m past the corner; (3.5) adds c_v \
         = {} to the damping, ζ = {:.2}, and the overshoot drops to {:.3} m.\n\
         - Settling after the stop: the same kick, now of −v_t; the envelope decays as e^(−ζ ω_n t) with \
         ζ ω_n = (k + c_v)/(2m) = {:.2}/s under (3.2) and {:.2}/s under (3.5): below {SETTLED} m after {} and {}.\n",
        a.model.damping * a.speed,
        a.speed * 2f64.sqrt(),
        a.model.zeta(),
        a.predicted.overshoot,
        b.model.relative,
        b.model.zeta(),
        b.predicted.overshoot,
        (a.model.damping + a.model.relative) / (2.0 * a.model.mass),
        (b.model.damping + b.model.relative) / (2.0 * b.model.mass),
        seconds(a.predicted.settling),
        seconds(b.predicted.settling),
    );
    let dev = |c: &FollowCase| c.deviation.iter().map(|&d| sci(d)).collect::<Vec<_>>().join(" / ");
    let _ = writeln!(
        md,
        "Every method follows the equation: the runs' centroids stay within {} (I / II / III, {}) and {} ({}) of \
         the equation's, the difference of two integrations. Methods I and III hold the triangle at round-off; \
         Method II's springs give way by their static balance, which moves the robots but not their centroid \
         (the spring forces cancel in the sum too).\n",
        dev(a),
        a.name,
        dev(b),
        b.name
    );
    for f in figs.iter().filter(|f| f.stem.starts_with("follow")) {
        fig(md, f);
    }

    let _ = writeln!(md, "### A moving obstacle crosses the team's path\n");
    let _ = writeln!(
        md,
        "`{CROSSING}`: a disc of radius 0.6 m drives north at 0.9 m/s across the line the triangle travels east \
         on (at 1 m/s under a composite (3.4) well), reaching it at t = 6 s, just ahead of the team. Its FIRAS \
         repulsion (3.6) is evaluated where the disc is at each stage; the clearance is measured to where it is \
         at each step.\n"
    );
    let _ = writeln!(
        md,
        "| method | ending | clearance min [m] | first within the tolerance | formation error max |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for r in &s.crossing {
        let m = &r.outcome.metrics;
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | t = {} | {} |",
            numeral(r.kind),
            r.ending(),
            m.clearance_min.unwrap_or(f64::NAN),
            m.target_first_reached_t.map_or("never".into(), |t| format!("{t:.3} s")),
            sci(m.formation_error_max)
        );
    }
    let _ = writeln!(
        md,
        "\nWithout the disc the team is within the tolerance at t = {}: it yields, the repulsion pushing it back \
         and aside while the disc passes, then goes on behind it; the robots never come closer to the disc's \
         surface than the table's clearance.\n",
        s.crossing_alone_t.map_or("never".into(), |t| format!("{t:.3} s"))
    );
    for f in figs.iter().filter(|f| f.stem.starts_with(CROSSING)) {
        fig(md, f);
    }

    let _ = writeln!(md, "### Wheeled robots in formation\n");
    let _ = writeln!(
        md,
        "Unicycles (5.12) steered at their offset point p = axle + L (cos φ, sin φ): p obeys the point-mass \
         dynamics the methods already handle, the wheel commands follow from v = e·ṗ, ω = n·ṗ / L (ARCHITECTURE.md). \
         Without limits the offset points are the point masses: `{}` run with its robots made point masses \
         differs from it by at most {} (I), {} (II), {} (III) in any position at any step. With limits \
         (`unicycle-limits`: |v| ≤ 1.2 m/s, |ω| ≤ 1.5 rad/s, robots starting turned away from the target) the \
         clipped wheels move p slower or straighter than planned, and the formation error that follows is \
         measured:\n",
        WHEELED[0],
        s.as_points.first().map_or("—".into(), |p| sci(p.1)),
        s.as_points.get(1).map_or("—".into(), |p| sci(p.1)),
        s.as_points.get(2).map_or("—".into(), |p| sci(p.1)),
    );
    let _ = writeln!(
        md,
        "| scenario | method | ending | first within the tolerance | formation error max | wheel limits |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for r in &s.wheeled {
        let m = &r.outcome.metrics;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            r.name,
            numeral(r.kind),
            r.ending(),
            m.target_first_reached_t.map_or("never".into(), |t| format!("t = {t:.3} s")),
            sci(m.formation_error_max),
            formation_runfiles::saturation_text(m).unwrap_or_else(|| "no limits".into())
        );
    }
    let limited: Vec<&CaseRun> = s.wheeled.iter().filter(|r| r.name == WHEELED[1]).collect();
    let finals: Vec<String> = limited
        .iter()
        .map(|r| format!("{} {}", numeral(r.kind), sci(r.outcome.metrics.formation_error_final)))
        .collect();
    let _ = writeln!(
        md,
        "\nOnce the wheels release, the methods' corrections pull the formation back (final formation error {}). \
         Method III clips longest: its projection asks the dependent robots for the velocity that restores the \
         constraints at once (η = −J_d⁻¹ σ C), which clipped wheels cannot deliver, so the violation feeds the \
         demand that keeps them clipped.\n",
        finals.join(", ")
    );
    for f in figs.iter().filter(|f| WHEELED.iter().any(|w| f.stem.starts_with(w))) {
        fig(md, f);
    }
}
