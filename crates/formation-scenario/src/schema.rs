//! The scenario file as written: plain serde types, every table `deny_unknown_fields`.
//! Nothing here is checked beyond its type; [`super::validate`] does the rest, once.

use serde::{Deserialize, Serialize};

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Identification.
    pub scenario: Meta,
    /// Time span and integrator.
    pub time: TimeCfg,
    /// The goal.
    pub target: TargetCfg,
    /// The potential field.
    pub field: FieldCfg,
    /// How robots follow the field.
    pub drive: DriveCfg,
    /// Defaults for every robot.
    #[serde(default)]
    pub defaults: RobotDefaults,
    /// The robots.
    pub robots: Vec<RobotCfg>,
    /// Distance constraints (absent: a free group).
    #[serde(default)]
    pub formation: Option<FormationCfg>,
    /// Parameters of each method.
    #[serde(default)]
    pub methods: MethodsCfg,
    /// Numerical safeguards.
    #[serde(default)]
    pub limits: LimitsCfg,
    /// Controller timing of the sampled and real-time clocks (absent: every robot at `dt`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlCfg>,
    /// The network model of the sampled and real-time clocks (absent: a perfect network).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<NetworkCfg>,
    /// A rigid payload the robots carry (absent: none; read by the physics plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadCfg>,
}

/// `[scenario]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Short name used in output folder names (letters, digits, `-`, `_`).
    pub name: String,
    /// One-line title.
    #[serde(default)]
    pub title: String,
    /// Where in the thesis this comes from.
    #[serde(default)]
    pub thesis: String,
    /// Method used when the command line names none: free, lagrange, penalty, projection.
    pub method: String,
}

/// `[time]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeCfg {
    /// Step size, seconds.
    pub dt: f64,
    /// End time, seconds (start is 0).
    pub t_final: f64,
    /// euler, heun, rk3, rk4, dp5.
    #[serde(default = "default_integrator")]
    pub integrator: String,
}

fn default_integrator() -> String {
    "dp5".into()
}

/// `[target]`: `position` (fixed, or the start of `velocity`) or `waypoints`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TargetCfg {
    /// Goal position (with `velocity`: its position at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 2]>,
    /// Constant velocity from `position`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// `[t, x, y]` points of a piecewise-linear path (instead of `position`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
    /// Centroid distance that counts as reached.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
}

fn default_tolerance() -> f64 {
    0.1
}

/// `[field]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FieldCfg {
    /// Summed potential terms.
    pub terms: Vec<TermCfg>,
}

/// A disc obstacle: `center` (fixed, or the start of `velocity`) or `waypoints`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DiscCfg {
    /// Centre (with `velocity`: at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 2]>,
    /// Radius.
    pub radius: f64,
    /// Constant velocity of the centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// `[t, x, y]` path of the centre (instead of `center`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
}

/// An axis-aligned rectangle obstacle: `center` (fixed, or the start of `velocity`) or
/// `waypoints`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RectCfg {
    /// Centre (with `velocity`: at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 2]>,
    /// Width (x) and height (y).
    pub size: [f64; 2],
    /// Constant velocity of the centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// `[t, x, y]` path of the centre (instead of `center`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
}

/// One `[[field.terms]]` entry, by `kind`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TermCfg {
    /// (3.2) `½ ξ ‖q − q_t‖^m`.
    Power {
        /// ξ
        xi: f64,
        /// m
        m: f64,
    },
    /// (3.4) quadratic within `s`, conic beyond.
    Composite {
        /// ξ
        xi: f64,
        /// k
        k: f64,
        /// s
        s: f64,
        /// Accept ξ ≠ k (a jump at d = s, THESIS_NOTES item 8).
        #[serde(default)]
        allow_discontinuity: bool,
    },
    /// (3.6) FIRAS around one obstacle (`disc` or `rect`).
    Firas {
        /// η
        eta: f64,
        /// Influence distance ρ₀.
        rho0: f64,
        /// A disc obstacle.
        disc: Option<DiscCfg>,
        /// A rectangle obstacle.
        rect: Option<RectCfg>,
    },
    /// (3.14) Ge–Cui around one obstacle.
    GeCui {
        /// η
        eta: f64,
        /// Influence distance ρ₀.
        rho0: f64,
        /// Exponent n of ρ_RT.
        n: f64,
        /// A disc obstacle.
        disc: Option<DiscCfg>,
        /// A rectangle obstacle.
        rect: Option<RectCfg>,
    },
    /// (3.5) Ge and Cui's attraction with the relative velocity, for a moving target.
    Velocity {
        /// α_p
        alpha_p: f64,
        /// m
        m: f64,
        /// α_v
        alpha_v: f64,
        /// n
        n: f64,
    },
    /// (4.17) Rimon–Koditschek navigation function of a sphere world.
    Navigation {
        /// κ
        kappa: f64,
        /// Workspace disc.
        workspace: DiscCfg,
        /// Disc obstacles.
        #[serde(default)]
        obstacles: Vec<DiscCfg>,
    },
}

/// `[drive]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DriveCfg {
    /// raw (u = −k_f ∇U), unit (u = −k_f ∇U/‖∇U‖), search (thesis App. A.2).
    pub mode: String,
    /// Gain k_f.
    pub k_f: f64,
    /// unit: regularization of ‖∇U‖ near critical points.
    pub epsilon: Option<f64>,
    /// search: number of directions tried.
    pub angles: Option<u32>,
    /// search: probe distance.
    pub step: Option<f64>,
}

/// `[defaults]`: values every robot takes unless it says otherwise.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDefaults {
    /// Mass.
    pub mass: Option<f64>,
    /// Damping k.
    pub damping: Option<f64>,
    /// point_dynamic, point_kinematic, unicycle, offset_unicycle.
    pub model: Option<String>,
    /// Unicycle forward gain.
    pub k_p: Option<f64>,
    /// Unicycle heading gain.
    pub k_phi: Option<f64>,
    /// Offset unicycle: distance L of the controlled point ahead of the axle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Offset unicycle: largest forward speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// Offset unicycle: largest turn rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_turn_rate: Option<f64>,
}

/// `[[robots]]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotCfg {
    /// Name (unique).
    pub name: String,
    /// Initial position.
    pub position: [f64; 2],
    /// Initial velocity.
    #[serde(default)]
    pub velocity: [f64; 2],
    /// Initial heading, radians (unicycles).
    #[serde(default)]
    pub heading: f64,
    /// Mass (else `[defaults]`, else 1).
    pub mass: Option<f64>,
    /// Damping (else `[defaults]`, else 0).
    pub damping: Option<f64>,
    /// Model (else `[defaults]`, else point_dynamic).
    pub model: Option<String>,
    /// Unicycle forward gain.
    pub k_p: Option<f64>,
    /// Unicycle heading gain.
    pub k_phi: Option<f64>,
    /// Offset unicycle: distance L of the controlled point ahead of the axle (else `[defaults]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Offset unicycle: largest forward speed (else `[defaults]`, else unlimited).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// Offset unicycle: largest turn rate (else `[defaults]`, else unlimited).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_turn_rate: Option<f64>,
}

/// `[formation]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FormationCfg {
    /// The constraints (leave out when `shape` is given).
    #[serde(default)]
    pub edges: Vec<EdgeCfg>,
    /// The desired shape, from which the program chooses a minimally rigid set of constant
    /// lengths (Henneberg construction); exclusive with `edges`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeCfg>,
    /// Largest accepted |‖q_i − q_j‖ − c(0)| at the start.
    #[serde(default = "default_initial_tolerance")]
    pub initial_tolerance: f64,
    /// Declares that the start deliberately violates the constraints.
    #[serde(default)]
    pub inconsistent_start: bool,
}

/// `formation.shape`: `"initial"` (the robots' start positions) or one `[x, y]` per robot, in
/// `[[robots]]` order (relative positions: any translation and rotation).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ShapeCfg {
    /// A named shape; only `"initial"` exists.
    Named(String),
    /// One point per robot.
    Points(Vec<[f64; 2]>),
}

fn default_initial_tolerance() -> f64 {
    1e-9
}

/// One constraint: exactly one of `length`, `ramp`, `knots`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeCfg {
    /// The two robots, by name.
    pub between: [String; 2],
    /// Constant length.
    pub length: Option<f64>,
    /// Linear ramp.
    pub ramp: Option<RampCfg>,
    /// Piecewise-linear knots `[t, c]`.
    pub knots: Option<Vec<[f64; 2]>>,
}

/// A linear change of length, (7.5)/(7.9).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RampCfg {
    /// Length before and at `t_start`.
    pub from: f64,
    /// Length at and after `t_end`.
    pub to: f64,
    /// Start of the ramp (default 0).
    #[serde(default)]
    pub t_start: f64,
    /// End of the ramp.
    pub t_end: f64,
}

/// `[methods]`
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MethodsCfg {
    /// Method I.
    pub lagrange: Option<LagrangeCfg>,
    /// Method II.
    pub penalty: Option<PenaltyCfg>,
    /// Method III.
    pub projection: Option<ProjectionCfg>,
}

/// `[methods.lagrange]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LagrangeCfg {
    /// Baumgarte σ.
    pub sigma: f64,
    /// Baumgarte β.
    pub beta: f64,
    /// Smallest accepted rcond of J M⁻¹ Jᵀ.
    #[serde(default = "default_rcond_min")]
    pub rcond_min: f64,
}

/// A gain given once for every constraint, or one per constraint.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Gains {
    /// Same gain on every constraint.
    All(f64),
    /// One gain per constraint, in edge order.
    Each(Vec<f64>),
}

/// `[methods.penalty]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PenaltyCfg {
    /// Spring stiffness K_s.
    pub k_s: Gains,
    /// Damping K_d.
    #[serde(default = "zero_gains")]
    pub k_d: Gains,
}

fn zero_gains() -> Gains {
    Gains::All(0.0)
}

/// `[methods.projection]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectionCfg {
    /// Baumgarte σ.
    pub sigma: f64,
    /// Independent coordinates: "auto" (the default: chosen from the positions, re-chosen when
    /// J_d's conditioning degrades) or a list, e.g. ["A.x", "A.y", "B.x"].
    #[serde(default = "auto")]
    pub independent: IndependentCfg,
    /// Smallest accepted rcond of J_d.
    #[serde(default = "default_rcond_min")]
    pub rcond_min: f64,
    /// With "auto": re-pick at a step start when the estimated rcond of J_d is below this.
    #[serde(default)]
    pub repick_below: Option<f64>,
}

/// `independent = "auto"` or `independent = ["A.x", …]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum IndependentCfg {
    /// A keyword; only "auto" is valid.
    Keyword(String),
    /// Coordinates `<robot>.x` / `<robot>.y`.
    List(Vec<String>),
}

fn auto() -> IndependentCfg {
    IndependentCfg::Keyword("auto".into())
}

/// Default threshold on the reciprocal condition number: a factored matrix that amplifies
/// errors by more than 10⁵ means the constraint Jacobian is losing rank (chapter 7 case 4 crosses
/// it just before the robots become collinear, while regular formations stay near 0.2–0.4).
fn default_rcond_min() -> f64 {
    1e-5
}

/// `[limits]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsCfg {
    /// A state magnitude beyond this is divergence.
    #[serde(default = "default_divergence")]
    pub divergence: f64,
    /// Most steps a run may take (t_final / dt): a typo such as `dt = 1e-30` is refused
    /// before it writes gigabytes. Default 10⁷.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
}

impl Default for LimitsCfg {
    fn default() -> Self {
        Self { divergence: default_divergence(), max_steps: default_max_steps() }
    }
}

/// Default of `[limits] max_steps`.
pub const DEFAULT_MAX_STEPS: u64 = 10_000_000;

fn default_max_steps() -> u64 {
    DEFAULT_MAX_STEPS
}

fn default_divergence() -> f64 {
    1e6
}

/// `[control]`: when each robot's controller (and the coordinator) runs, under
/// `--clock sampled` and `--clock realtime` (the lock-step clock ignores it).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControlCfg {
    /// Controller period of every robot, s (default `time.dt`).
    pub period: Option<f64>,
    /// Phase offset of every robot's instants, s, in [0, period) (default 0).
    pub phase: Option<f64>,
    /// The safe action's braking rate b, 1/s: a stale robot applies `−b m v` (default 2).
    pub brake: Option<f64>,
    /// The coordinator's period and phase (Methods I and III).
    pub coordinator: Option<TimingCfg>,
    /// Per-robot overrides.
    #[serde(default)]
    pub robots: Vec<RobotTimingCfg>,
}

/// `[control.coordinator]`
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimingCfg {
    /// Period, s (default: the smallest robot period).
    pub period: Option<f64>,
    /// Phase offset, s, in [0, period) (default: half the period).
    pub phase: Option<f64>,
}

/// `[[control.robots]]`
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotTimingCfg {
    /// The robot, by name.
    pub name: String,
    /// Its period, s.
    pub period: Option<f64>,
    /// Its phase offset, s.
    pub phase: Option<f64>,
    /// Fault injection: its controller stops at this time, s (it sends nothing more and its
    /// plant gets no force); the others must come to rest and the run ends failed naming it.
    pub dies_at: Option<f64>,
}

/// `[network]`: the default link and what applies to every message.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkCfg {
    /// Fixed delay of every link, s (default 0).
    pub delay: Option<f64>,
    /// Random extra delay, s (default 0).
    pub jitter: Option<f64>,
    /// uniform | exponential | half_normal (default uniform).
    pub jitter_distribution: Option<String>,
    /// Long-run fraction of messages lost, [0, 1) (default 0).
    pub loss: Option<f64>,
    /// Mean length of a loss burst in messages (≥ 1): Gilbert–Elliott; absent: Bernoulli.
    pub burst: Option<f64>,
    /// Data older than this is stale, s (default max(0.25 s, 10 × the longest period)).
    pub max_age: Option<f64>,
    /// none | velocity: whether received states are extrapolated over their age (default none).
    pub extrapolate: Option<String>,
    /// Seed of every random draw (default 1).
    pub seed: Option<u64>,
    /// Per-link overrides.
    #[serde(default)]
    pub links: Vec<LinkCfg>,
}

/// `[[network.links]]`: one directed link; absent fields take `[network]`'s values.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCfg {
    /// Sender: a robot name or "coordinator".
    pub from: String,
    /// Receiver: a robot name or "coordinator".
    pub to: String,
    /// Fixed delay, s.
    pub delay: Option<f64>,
    /// Random extra delay, s.
    pub jitter: Option<f64>,
    /// uniform | exponential | half_normal.
    pub jitter_distribution: Option<String>,
    /// Long-run fraction lost.
    pub loss: Option<f64>,
    /// Mean loss-burst length in messages.
    pub burst: Option<f64>,
    /// Windows `[start, end]` (s, sender's time) in which every message is lost.
    pub outages: Option<Vec<[f64; 2]>>,
}

/// `[payload]`: a rigid plate the robots hold, each by one `[[payload.attach]]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadCfg {
    /// Convex polygon `[x, y]` in the payload's frame (default: the convex hull of the robots'
    /// start positions, in a frame at their centroid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outline: Option<Vec<[f64; 2]>>,
    /// Where the payload's frame is at t = 0, m (default: the centroid of the robots' start
    /// positions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 2]>,
    /// The payload frame's angle at t = 0, rad (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Moment of inertia about the centre of mass, kg m² (exclusive with `density`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// Areal density of a uniform plate, kg/m², from which the inertia is derived (exclusive
    /// with `inertia`). Neither: a uniform plate of `mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// One grip per robot.
    #[serde(default)]
    pub attach: Vec<AttachCfg>,
    /// The physics solver's settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<PayloadSolverCfg>,
}

/// `[[payload.attach]]`: how one robot holds the payload.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AttachCfg {
    /// The robot, by name.
    pub robot: String,
    /// Grip point in the payload's frame (default: where the robot stands at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f64; 2]>,
    /// `"pin"` (revolute, the default) or `"weld"` (fixed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
    /// A compliant grip's stiffness, N/m (with `damping`; absent: rigid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// A compliant grip's damping, N s/m (default 0 with `stiffness`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
}

/// `[payload.solver]`
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSolverCfg {
    /// Solver substeps per step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substeps: Option<u32>,
    /// Solver iterations per substep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
}
