//! Validation of `[control]` and `[network]`: every bad value becomes an issue naming the
//! field, what is wrong and the fix; the result is a [`Comm`] (meaningful only without issues).

use super::{
    default_max_age, Comm, Endpoint, Extrapolate, JitterDistribution, LinkSpec, Timing, COORDINATOR,
    DEFAULT_BRAKE, DEFAULT_SEED, NS,
};
use crate::schema::{ControlCfg, LinkCfg, NetworkCfg, ScenarioFile};
use crate::Issue;

struct Sink<'a>(&'a mut Vec<Issue>);

impl Sink<'_> {
    fn add(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: impl Into<String>) {
        self.0.push(Issue { field: field.into(), problem: problem.into(), fix: fix.into() });
    }

    /// A period: positive, finite, at least `dt` (when `dt` is valid).
    fn period(&mut self, field: &str, v: f64, dt: f64) -> Option<u64> {
        let dt_ok = dt.is_finite() && dt > 0.0;
        if !(v.is_finite() && v > 0.0) {
            self.add(
                field,
                format!("{v} s is not a positive period"),
                "give a period > 0 s, at least time.dt",
            );
            return None;
        }
        if dt_ok && v < dt {
            self.add(
                field,
                format!("{v} s is shorter than the integration step time.dt = {dt} s"),
                format!("give a period ≥ {dt} s, or lower time.dt"),
            );
            return None;
        }
        Some(((v * NS).round() as u64).max(1))
    }

    /// A phase in [0, period).
    fn phase(&mut self, field: &str, v: f64, period_ns: u64) -> u64 {
        let period = period_ns as f64 / NS;
        if !(v.is_finite() && v >= 0.0 && v < period) {
            self.add(
                field,
                format!("{v} s is outside [0, period) = [0, {period})"),
                "give a phase offset ≥ 0 and shorter than the period",
            );
            return 0;
        }
        ((v * NS).round() as u64).min(period_ns - 1)
    }

    fn non_negative(&mut self, field: &str, v: f64, what: &str) -> f64 {
        if !(v.is_finite() && v >= 0.0) {
            self.add(field, format!("{v} s is a negative {what}"), format!("give a {what} ≥ 0 s"));
            return 0.0;
        }
        v
    }
}

fn distribution(s: &mut Sink, field: &str, name: &str) -> JitterDistribution {
    match JitterDistribution::ALL.iter().find(|(n, _)| *n == name) {
        Some((_, d)) => *d,
        None => {
            s.add(
                field,
                format!("unknown distribution \"{name}\""),
                "use \"uniform\", \"exponential\" or \"half_normal\"",
            );
            JitterDistribution::Uniform
        }
    }
}

/// Loss rate and burst length: loss in [0, 1); burst ≥ 1 and compatible with the rate (the
/// Gilbert–Elliott chain with this rate and mean burst length must exist).
fn loss(s: &mut Sink, prefix: &str, loss: f64, burst: Option<f64>) -> (f64, Option<f64>) {
    let f = format!("{prefix}.loss");
    if !(loss.is_finite() && (0.0..1.0).contains(&loss)) {
        s.add(
            f,
            format!("{loss} is outside [0, 1)"),
            "give the fraction of messages lost, ≥ 0 and < 1 (0.05 for 5 %)",
        );
        return (0.0, None);
    }
    let Some(b) = burst else { return (loss, None) };
    let f = format!("{prefix}.burst");
    if !(b.is_finite() && b >= 1.0) {
        s.add(
            f,
            format!("{b} is not a burst length"),
            "give the mean length of a loss burst in messages, ≥ 1",
        );
        return (loss, None);
    }
    if loss > b / (1.0 + b) {
        s.add(
            f,
            format!("bursts of {b} messages cannot lose a fraction {loss}: at most {:.4}", b / (1.0 + b)),
            format!("lengthen the bursts to ≥ {:.4}, or lower the loss", loss / (1.0 - loss)),
        );
        return (loss, None);
    }
    (loss, Some(b))
}

fn endpoint(s: &mut Sink, field: &str, name: &str, names: &[String]) -> Option<Endpoint> {
    if name == COORDINATOR {
        return Some(Endpoint::Coordinator);
    }
    match names.iter().position(|n| n == name) {
        Some(k) => Some(Endpoint::Robot(k)),
        None => {
            s.add(
                field,
                format!("names \"{name}\", which is neither a robot nor \"{COORDINATOR}\""),
                format!("use \"{COORDINATOR}\" or one of {names:?}"),
            );
            None
        }
    }
}

fn link(s: &mut Sink, prefix: &str, l: &LinkCfg, base: &LinkSpec) -> LinkSpec {
    let delay = l.delay.map_or(base.delay, |v| s.non_negative(&format!("{prefix}.delay"), v, "delay"));
    let jitter = l.jitter.map_or(base.jitter, |v| s.non_negative(&format!("{prefix}.jitter"), v, "jitter"));
    let dist = l
        .jitter_distribution
        .as_deref()
        .map_or(base.distribution, |n| distribution(s, &format!("{prefix}.jitter_distribution"), n));
    let (loss_rate, burst) = if l.loss.is_some() || l.burst.is_some() {
        loss(s, prefix, l.loss.unwrap_or(base.loss), l.burst.or(base.burst))
    } else {
        (base.loss, base.burst)
    };
    let mut outages = Vec::new();
    for (k, w) in l.outages.iter().flatten().enumerate() {
        if w.iter().all(|v| v.is_finite()) && w[0] >= 0.0 && w[0] < w[1] {
            outages.push(*w);
        } else {
            s.add(
                format!("{prefix}.outages[{k}]"),
                format!("{w:?} is not a time window"),
                "give [start, end] with 0 ≤ start < end, in seconds",
            );
        }
    }
    LinkSpec { delay, jitter, distribution: dist, loss: loss_rate, burst, outages }
}

type Timings = (Vec<Timing>, Timing, Vec<Option<f64>>);

fn timings(s: &mut Sink, c: &ControlCfg, names: &[String], dt: f64, t0: f64) -> Timings {
    let fallback = ((dt.max(1e-9) * NS).round() as u64).max(1);
    let base_period = match c.period {
        Some(p) => s.period("control.period", p, dt).unwrap_or(fallback),
        None => fallback,
    };
    let base_phase = c.phase.map_or(0, |p| s.phase("control.phase", p, base_period));
    let mut robots = vec![Timing { period_ns: base_period, phase_ns: base_phase }; names.len()];
    let mut dies = vec![None; names.len()];
    let mut seen: Vec<usize> = Vec::new();
    for (k, r) in c.robots.iter().enumerate() {
        let f = format!("control.robots[{k}]");
        let Some(i) = names.iter().position(|n| *n == r.name) else {
            s.add(
                format!("{f}.name"),
                format!("names robot \"{}\", which does not exist", r.name),
                format!("use one of {names:?}"),
            );
            continue;
        };
        if seen.contains(&i) {
            s.add(
                format!("{f}.name"),
                format!("robot \"{}\" is listed twice", r.name),
                "keep one entry per robot",
            );
            continue;
        }
        seen.push(i);
        let period = match r.period {
            Some(p) => s.period(&format!("{f}.period"), p, dt).unwrap_or(base_period),
            None => base_period,
        };
        let phase = match r.phase {
            Some(p) => s.phase(&format!("{f}.phase"), p, period),
            None if period == base_period => base_phase,
            None => 0,
        };
        robots[i] = Timing { period_ns: period, phase_ns: phase };
        if let Some(d) = r.dies_at {
            if d.is_finite() && d >= t0 {
                dies[i] = Some(d);
            } else {
                s.add(format!("{f}.dies_at"), format!("{d} s is not a time in the run"), "give a time ≥ 0 s");
            }
        }
    }
    let shortest = robots.iter().map(|t| t.period_ns).min().unwrap_or(base_period);
    let co = c.coordinator.clone().unwrap_or_default();
    let period = match co.period {
        Some(p) => s.period("control.coordinator.period", p, dt).unwrap_or(shortest),
        None => shortest,
    };
    let phase = match co.phase {
        Some(p) => s.phase("control.coordinator.phase", p, period),
        None => period / 2,
    };
    (robots, Timing { period_ns: period, phase_ns: phase }, dies)
}

/// Validates `[control]` and `[network]` of `file` (robots `names`), adding an issue per bad
/// value.
pub(crate) fn validate(file: &ScenarioFile, names: &[String], issues: &mut Vec<Issue>) -> Comm {
    let mut s = Sink(issues);
    let dt = file.time.dt;
    let control = file.control.clone().unwrap_or_default();
    let (robots, coordinator, dies) = timings(&mut s, &control, names, dt, 0.0);
    let mut comm = Comm::defaults(names.len(), if dt.is_finite() && dt > 0.0 { dt } else { 1e-3 });
    comm.robots = robots;
    comm.coordinator = coordinator;
    comm.dies_at = dies;
    let longest = comm.longest_period();
    if let Some(b) = control.brake {
        if !(b.is_finite() && b > 0.0) {
            s.add(
                "control.brake",
                format!("{b} is not a positive braking rate"),
                "give a rate > 0 in 1/s (default 2)",
            );
        } else if b * longest >= 1.0 {
            s.add(
                "control.brake",
                format!(
                    "{b} /s held over the longest period {longest} s reverses the velocity (b · period ≥ 1)"
                ),
                format!("give a rate < {:.4} /s, or shorten the periods", 1.0 / longest),
            );
        } else {
            comm.brake = b;
        }
    } else {
        comm.brake = DEFAULT_BRAKE.min(0.5 / longest);
    }
    let net = file.network.clone().unwrap_or_default();
    let base = default_link(&mut s, &net);
    let mut pairs: Vec<(Endpoint, Endpoint)> = Vec::new();
    for (k, l) in net.links.iter().enumerate() {
        let f = format!("network.links[{k}]");
        let spec = link(&mut s, &f, l, &base);
        let (Some(from), Some(to)) = (
            endpoint(&mut s, &format!("{f}.from"), &l.from, names),
            endpoint(&mut s, &format!("{f}.to"), &l.to, names),
        ) else {
            continue;
        };
        if from == to {
            s.add(format!("{f}.to"), format!("\"{}\" sends to itself", l.to), "name two different ends");
            continue;
        }
        if let Some(first) = pairs.iter().position(|p| *p == (from, to)) {
            s.add(
                f.clone(),
                format!("duplicates network.links[{first}] ({} → {})", l.from, l.to),
                "keep one entry per direction of a pair",
            );
            continue;
        }
        pairs.push((from, to));
        comm.links.push((from, to, spec));
    }
    comm.default_link = base;
    comm.max_age = match net.max_age {
        None => default_max_age(longest),
        Some(a) => {
            let slowest = comm
                .robots
                .iter()
                .enumerate()
                .map(|(k, t)| (names[k].as_str(), t.period()))
                .chain([("the coordinator", comm.coordinator.period())])
                .fold(("", 0.0), |m, x| if x.1 > m.1 { x } else { m });
            if !(a.is_finite() && a > slowest.1) {
                s.add(
                    "network.max_age",
                    format!("{a} s is not longer than the period {} s of {}", slowest.1, slowest.0),
                    format!(
                        "give max_age > {} s (data arrive at most once a period), or shorten that period",
                        slowest.1
                    ),
                );
            }
            a
        }
    };
    comm.extrapolate = match net.extrapolate.as_deref() {
        None | Some("none") => Extrapolate::None,
        Some("velocity") => Extrapolate::Velocity,
        Some(other) => {
            s.add(
                "network.extrapolate",
                format!("unknown choice \"{other}\""),
                "use \"none\" or \"velocity\" (q + v · age)",
            );
            Extrapolate::None
        }
    };
    comm.seed = net.seed.unwrap_or(DEFAULT_SEED);
    comm
}

/// `[network]`'s own link values (the default of every link).
fn default_link(s: &mut Sink, net: &NetworkCfg) -> LinkSpec {
    let as_link = LinkCfg {
        from: String::new(),
        to: String::new(),
        delay: net.delay,
        jitter: net.jitter,
        jitter_distribution: net.jitter_distribution.clone(),
        loss: net.loss,
        burst: net.burst,
        outages: None,
    };
    link(s, "network", &as_link, &LinkSpec::default())
}
