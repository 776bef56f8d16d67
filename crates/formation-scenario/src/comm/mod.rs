//! The configuration of the sampled and real-time clocks, typed and checked: `[control]` (when
//! each robot's controller and the coordinator run) and `[network]` (what happens to a message
//! between two processes). The lock-step clock ignores both.
//!
//! Times are kept in integer nanoseconds where they schedule instants (periods and phases), so
//! that instants of different processes and the output grid compare exactly.

mod validate;

pub(crate) use validate::validate;

/// The name a link table uses for the coordinator.
pub const COORDINATOR: &str = "coordinator";

/// Nanoseconds in a second.
pub const NS: f64 = 1e9;

/// When a process's controller runs: at `phase + k · period`, k = 0, 1, …
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// Period, ns (≥ 1).
    pub period_ns: u64,
    /// Phase offset, ns, in [0, period).
    pub phase_ns: u64,
}

impl Timing {
    /// Period, s.
    pub fn period(&self) -> f64 {
        self.period_ns as f64 / NS
    }

    /// Phase, s.
    pub fn phase(&self) -> f64 {
        self.phase_ns as f64 / NS
    }

    /// The first instant at or after `t_ns`.
    pub fn next_at_or_after(&self, t_ns: u64) -> u64 {
        if t_ns <= self.phase_ns {
            return self.phase_ns;
        }
        let k = (t_ns - self.phase_ns).div_ceil(self.period_ns);
        self.phase_ns + k * self.period_ns
    }
}

/// One end of a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Endpoint {
    /// Robot `k` (scenario order).
    Robot(usize),
    /// The coordinator.
    Coordinator,
}

impl Endpoint {
    /// A stable number for seeding (robots 0…n−1, the coordinator `u32::MAX`).
    pub fn id(self) -> u64 {
        match self {
            Endpoint::Robot(k) => k as u64,
            Endpoint::Coordinator => u64::from(u32::MAX),
        }
    }

    /// The robot's name or "coordinator".
    pub fn name(self, names: &[String]) -> String {
        match self {
            Endpoint::Robot(k) => names.get(k).cloned().unwrap_or_else(|| format!("robot {k}")),
            Endpoint::Coordinator => COORDINATOR.to_string(),
        }
    }
}

/// How a link's random extra delay is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JitterDistribution {
    /// Uniform on [0, jitter].
    Uniform,
    /// Exponential with mean `jitter`.
    Exponential,
    /// |N(0, jitter²)|.
    HalfNormal,
}

impl JitterDistribution {
    /// Every distribution, by its name in the file.
    pub const ALL: [(&'static str, JitterDistribution); 3] = [
        ("uniform", JitterDistribution::Uniform),
        ("exponential", JitterDistribution::Exponential),
        ("half_normal", JitterDistribution::HalfNormal),
    ];

    /// The name in the file.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, d)| *d == self).map_or("uniform", |(n, _)| n)
    }
}

/// What one directed link does to every message.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSpec {
    /// Fixed delay, s (≥ 0).
    pub delay: f64,
    /// Random extra delay, s (≥ 0), drawn from `distribution`.
    pub jitter: f64,
    /// The jitter's distribution.
    pub distribution: JitterDistribution,
    /// Long-run fraction of messages lost, [0, 1).
    pub loss: f64,
    /// Mean loss-burst length in messages (Gilbert–Elliott); `None`: independent (Bernoulli).
    pub burst: Option<f64>,
    /// Windows `[start, end)` of the sender's time in which every message is lost.
    pub outages: Vec<[f64; 2]>,
}

impl Default for LinkSpec {
    fn default() -> Self {
        Self {
            delay: 0.0,
            jitter: 0.0,
            distribution: JitterDistribution::Uniform,
            loss: 0.0,
            burst: None,
            outages: Vec::new(),
        }
    }
}

/// Whether a receiver extrapolates the states it holds over their age.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extrapolate {
    /// Use the received state as it is.
    None,
    /// `q + v · age` (the velocity as received).
    Velocity,
}

/// The validated `[control]` and `[network]` of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Comm {
    /// Every robot's controller timing, in robot order.
    pub robots: Vec<Timing>,
    /// The coordinator's timing (Methods I and III; it records the trajectory under every method).
    pub coordinator: Timing,
    /// Braking rate b of the safe action (1/s): a stale robot applies `−b m v`.
    pub brake: f64,
    /// The link of every pair without a `[[network.links]]` entry.
    pub default_link: LinkSpec,
    /// Per-link overrides.
    pub links: Vec<(Endpoint, Endpoint, LinkSpec)>,
    /// Data older than this (s) is stale.
    pub max_age: f64,
    /// Extrapolation of held states.
    pub extrapolate: Extrapolate,
    /// Seed of every random draw of the network model.
    pub seed: u64,
    /// Fault injection, per robot: the time its controller stops (`[[control.robots]] dies_at`).
    pub dies_at: Vec<Option<f64>>,
}

/// Default braking rate of the safe action, 1/s.
pub const DEFAULT_BRAKE: f64 = 2.0;

/// Default seed.
pub const DEFAULT_SEED: u64 = 1;

/// The default `max_age`: 10 periods of the slowest process, at least 0.25 s.
pub fn default_max_age(longest_period: f64) -> f64 {
    (10.0 * longest_period).max(0.25)
}

impl Comm {
    /// The link from `from` to `to`.
    pub fn link(&self, from: Endpoint, to: Endpoint) -> &LinkSpec {
        self.links.iter().find(|(f, t, _)| *f == from && *t == to).map_or(&self.default_link, |(_, _, l)| l)
    }

    /// How long a robot may send nothing before the others take it for dead: 2 × `max_age`.
    pub fn dead_after(&self) -> f64 {
        2.0 * self.max_age
    }

    /// The longest period of any process, s.
    pub fn longest_period(&self) -> f64 {
        self.robots.iter().chain([&self.coordinator]).map(Timing::period).fold(0.0, f64::max)
    }

    /// The timing every process gets without a `[control]` table: every robot at `dt`, the
    /// coordinator at `dt` half a period later; a perfect network.
    pub fn defaults(n: usize, dt: f64) -> Self {
        let period_ns = ((dt * NS).round() as u64).max(1);
        let robot = Timing { period_ns, phase_ns: 0 };
        Comm {
            robots: vec![robot; n],
            coordinator: Timing { period_ns, phase_ns: period_ns / 2 },
            brake: DEFAULT_BRAKE,
            default_link: LinkSpec::default(),
            links: Vec::new(),
            max_age: default_max_age(dt),
            extrapolate: Extrapolate::None,
            seed: DEFAULT_SEED,
            dies_at: vec![None; n],
        }
    }
}
