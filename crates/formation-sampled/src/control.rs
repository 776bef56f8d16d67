//! The model every robot and the coordinator run at their own instants, the same code under
//! the sampled clock (one process, virtual time) and the real-time clock (one process per
//! robot, CLOCK_MONOTONIC): the robot's [`Plant`], its [`Controller`], and the coordinator's
//! periodic computation ([`CoordinatorModel`]).
//!
//! Force law. Every robot's plant is its own model, `m q̈ = F − k q̇` for the point mass: the
//! damping `k q̇` is physics and acts continuously, `F` is what the controller applies and holds
//! between its instants (a zero-order hold). Each method is a constrained system
//! `M q̈ = u − K q̇ − Jᵀλ`, so a robot applies `F = u(qᵢ) − gᵢ`: its own drive, sampled at its
//! instant, minus the constraint force `gᵢ = Jᵢᵀλ` the method assigns it, held:
//!
//! - Method II: `gᵢ = Σₖ Jₖᵢᵀ (K_s Cₖ + K_d Ċₖ)` over its own edges, computed by the robot from
//!   its state and the latest (optionally extrapolated) states of its neighbours;
//! - Method I: `gᵢ = Jᵢᵀλ` from the coordinator's solve at the latest states it holds;
//! - Method III: λ is implicit; the coordinator's acceleration `q̈ᵢ = (S ẇ + γ)ᵢ` defines it
//!   through Newton's law, `gᵢ = fᵢ − mᵢ q̈ᵢ − κ mᵢ (q̇ᵢ − vᵢ)` with `fᵢ = uᵢ − k q̇ᵢ` at the
//!   projected velocity `q̇ = S w + η` and `vᵢ` the robot's own (sent) velocity. The plant
//!   then obeys `v̇ = q̈ + (κ + k/m)(q̇ − v)`: it tracks the projected velocity. Without the
//!   tracking term (κ = 0) the off-manifold velocity `e = v − q̇` obeys `ė = (σ − k/m) e`
//!   (the Baumgarte term `σ C` sees `J v`, not `J q̇`), which grows whenever σ > k/m — ch7
//!   case 2 (σ = 10, k/m = 5) collides at t ≈ 1.4 s at any period. κ = 2σ makes `e` decay at
//!   `σ + k/m`; on the manifold `v = q̇` the term vanishes, so the lock-step limit is unchanged.
//!
//! As the periods go to zero with no delay, `F` becomes the continuous `u − g` and every method
//! becomes its lock-step form (Method III's stored velocities equal the projected ones along the
//! exact flow); the error of a zero-order hold is first order in the period.
//!
//! Staleness. Data older than `max_age` (the neighbours' states under II, the coordinator's
//! forces under I and III, dated by the oldest state they were computed from) is stale: the
//! robot brakes (`F = −b m v`) while still applying the constraint forces it can compute
//! (Method II: those of its edges to neighbours with fresh data), logs it, and resumes when
//! fresh data returns.
//!
//! At t₀ every process knows every robot's initial state (the scenario), so the data every
//! process holds at t₀ are those states (and, under I and III, the coordinator's forces at
//! them); only later data travel.

use std::convert::Infallible;

use formation_core::integrate::{Integrator, Stepper};
use formation_core::method::{Downlink, MethodError, MethodKind, RobotKinematics, Split, Uplink};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::{Instant, Vec2};
use formation_scenario::comm::{Comm, Endpoint, Extrapolate};
use formation_scenario::{Scenario, ScenarioError};

use super::network::{Held, LinkModel, Slot};
use super::stats::LoopStats;

/// What the coordinator tells one robot (Methods I and III).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceMsg {
    /// Time of the oldest robot state it was computed from, s (its age decides staleness).
    pub t_data: f64,
    /// The constraint force `gᵢ` to hold.
    pub g: [f64; 2],
}

/// Something a controller noticed, for the log and the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// When (s).
    pub t: f64,
    /// What, in words.
    pub what: String,
}

/// What every process of a run knows at t₀.
#[derive(Debug, Clone)]
pub struct Start {
    /// Start time.
    pub t0: f64,
    /// The initial state of every robot (the method's layout; Method III's velocities projected).
    pub x0: Vec<f64>,
    /// Every robot's uplink at t₀.
    pub up0: Vec<Uplink>,
    /// Methods I and III: the coordinator's force on every robot at t₀.
    pub g0: Vec<[f64; 2]>,
    /// Each robot's slice of the state.
    pub slices: Vec<std::ops::Range<usize>>,
}

fn method_error(sc: &Scenario, kind: MethodKind, e: MethodError) -> ScenarioError {
    ScenarioError {
        path: sc.path.clone(),
        issues: vec![formation_scenario::Issue {
            field: format!("methods.{}", kind.name()),
            problem: format!("cannot start: {e}"),
            fix: "correct the scenario's start or the method's parameters".into(),
        }],
    }
}

impl Start {
    /// The start of `sc` under `kind`.
    pub fn new(sc: &Scenario, kind: MethodKind) -> Result<Self, ScenarioError> {
        let p = &sc.problem;
        let t0 = sc.sim.t0;
        let mut m = sc.build_split(kind)?;
        let mut x0 = vec![0.0; m.state_len()];
        m.init_state(p, Instant::at(t0), &sc.init, &mut x0).map_err(|e| method_error(sc, kind, e))?;
        let slices: Vec<_> = (0..p.n()).map(|r| m.slice(r)).collect();
        let up0 = (0..p.n())
            .map(|r| m.uplink(p, r, Instant::at(t0), &x0[slices[r].clone()]))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| method_error(sc, kind, e))?;
        let mut g0 = vec![[0.0; 2]; p.n()];
        if m.has_coordinator() {
            let mut down = vec![Downlink::default(); p.n()];
            m.coordinate(p, Instant::at(t0), &up0, &mut down).map_err(|e| method_error(sc, kind, e))?;
            constraint_forces(kind, tracking_gain(sc), p, &up0, &down, &mut g0);
        }
        Ok(Self { t0, x0, up0, g0, slices })
    }
}

/// The constraint force on every robot from the coordinator's downlinks: Method I's `Jᵢᵀλ`
/// as it is, Method III's `fᵢ − mᵢ q̈ᵢ` (see the module documentation).
fn constraint_forces(
    kind: MethodKind,
    tracking: f64,
    p: &Problem,
    up: &[Uplink],
    down: &[Downlink],
    g: &mut [[f64; 2]],
) {
    for (r, out) in g.iter_mut().enumerate() {
        let d = &down[r];
        *out = match kind {
            MethodKind::Projection => {
                let (m, k) = (p.robots[r].mass, p.robots[r].damping);
                let (u, v) = (up[r].b, up[r].a);
                let kt = tracking * m;
                [
                    u[0] - k * d.a[0] - m * d.b[0] - kt * (d.a[0] - v[0]),
                    u[1] - k * d.a[1] - m * d.b[1] - kt * (d.a[1] - v[1]),
                ]
            }
            _ => d.a,
        };
    }
}

/// Method III's velocity-tracking rate κ = 2σ (1/s): see the module documentation.
pub fn tracking_gain(sc: &Scenario) -> f64 {
    2.0 * sc.projection.as_ref().map_or(0.0, |p| p.sigma)
}

fn v2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

/// One robot's plant, integrated with the core's stepper in steps of at most `dt` under the
/// force it holds.
#[derive(Debug, Clone)]
pub struct Plant {
    robot: Robot,
    stepper: Stepper,
    x: Vec<f64>,
    t: f64,
    dt: f64,
    force: Vec2,
}

impl Plant {
    /// A plant starting in `x0` at `t0`.
    pub fn new(robot: Robot, integrator: Integrator, x0: &[f64], t0: f64, dt: f64) -> Self {
        Self {
            stepper: Stepper::new(integrator, x0.len()),
            robot,
            x: x0.to_vec(),
            t: t0,
            dt,
            force: Vec2::zeros(),
        }
    }

    /// Integrates to `to` (no-op if not later).
    pub fn advance(&mut self, to: f64) {
        let (robot, force) = (&self.robot, self.force);
        while self.t < to {
            let (h, end) = if to - self.t <= self.dt * (1.0 + 1e-9) {
                (to - self.t, to)
            } else {
                (self.dt, self.t + self.dt)
            };
            let _ = self.stepper.step(self.t, h, &mut self.x, |_, y, k| -> Result<(), Infallible> {
                robot.model.rate(robot, y, force, k);
                Ok(())
            });
            self.t = end;
        }
    }

    /// Sets the held force (the command `u` of a kinematic model).
    pub fn set_force(&mut self, f: Vec2) {
        self.force = f;
    }

    /// The state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The plant's time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Position, velocity (and heading) now.
    pub fn kinematics(&self) -> RobotKinematics {
        let x = &self.x;
        match self.robot.model {
            RobotModel::PointDynamic => RobotKinematics {
                position: Vec2::new(x[0], x[1]),
                velocity: Vec2::new(x[2], x[3]),
                heading: None,
            },
            model => {
                let mut rate = [0.0; 3];
                model.rate(&self.robot, x, self.force, &mut rate[..x.len()]);
                RobotKinematics {
                    position: Vec2::new(x[0], x[1]),
                    velocity: Vec2::new(rate[0], rate[1]),
                    heading: (x.len() == 3).then(|| x[2]),
                }
            }
        }
    }
}

/// The force that brakes a robot to rest: `−b m v` for the point mass, a zero command for the
/// kinematic models.
fn brake_force(robot: &Robot, b: f64, x: &[f64]) -> Vec2 {
    match robot.model {
        RobotModel::PointDynamic => -Vec2::new(x[2], x[3]) * (b * robot.mass),
        _ => Vec2::zeros(),
    }
}

/// Entering and leaving the safe action, with its time and log lines.
#[derive(Debug, Clone, Default)]
struct Staleness {
    since: Option<f64>,
}

impl Staleness {
    fn update(
        &mut self,
        stale: bool,
        t: f64,
        why: impl FnOnce() -> String,
        stats: &mut LoopStats,
        log: &mut Vec<Event>,
    ) {
        match (stale, self.since) {
            (true, None) => {
                self.since = Some(t);
                stats.stale_episodes += 1;
                log.push(Event { t, what: format!("stale: {}; braking", why()) });
            }
            (false, Some(s)) => {
                stats.stale_s += t - s;
                self.since = None;
                log.push(Event { t, what: format!("fresh data again after {:.3} s stale; resuming", t - s) });
            }
            _ => {}
        }
    }

    fn finish(&mut self, t: f64, stats: &mut LoopStats) {
        if let Some(s) = self.since.take() {
            stats.stale_s += t - s;
        }
    }
}

/// One constraint edge of a Method II robot.
#[derive(Debug, Clone, Copy)]
struct OwnEdge {
    edge: usize,
    /// Index of the neighbour's slot.
    slot: usize,
    /// This robot is the edge's first end.
    first: bool,
    k_s: f64,
    k_d: f64,
}

/// What a controller decided at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The force to hold until the next instant.
    pub force: Vec2,
    /// The uplink to send (stamped with the instant), if anyone reads it.
    pub up: Option<Uplink>,
    /// Whether it is in the safe action.
    pub stale: bool,
}

/// One robot's controller.
#[derive(Debug, Clone)]
pub struct Controller {
    robot: usize,
    kind: MethodKind,
    model: Robot,
    brake: f64,
    max_age: f64,
    extrapolate: Extrapolate,
    /// Method II: its constraint neighbours (sorted), one slot each.
    neighbours: Vec<usize>,
    /// Method II: the neighbours' uplinks.
    pub up_slots: Vec<Slot<Uplink>>,
    edges: Vec<OwnEdge>,
    /// Methods I and III: the coordinator's forces.
    pub down_slot: Option<Slot<ForceMsg>>,
    /// Whether anyone reads its uplinks.
    sends: bool,
    fresh: Vec<bool>,
    staleness: Staleness,
    halted: bool,
    /// Its loop's counts.
    pub stats: LoopStats,
}

impl Controller {
    /// The controller of `robot` in `sc` under `kind`, its links modelled per `comm`.
    pub fn new(sc: &Scenario, kind: MethodKind, comm: &Comm, robot: usize, start: &Start) -> Self {
        let p = &sc.problem;
        let me = Endpoint::Robot(robot);
        let neighbours =
            if kind == MethodKind::Penalty { p.formation.neighbours()[robot].clone() } else { vec![] };
        let up_slots = neighbours
            .iter()
            .map(|&j| {
                let from = Endpoint::Robot(j);
                let model = LinkModel::new(comm.link(from, me), comm.seed, from, me);
                Slot::new(model, Some(Held { t: start.t0, msg: start.up0[j] }))
            })
            .collect();
        let edges = match (&sc.penalty, kind) {
            (Some(pp), MethodKind::Penalty) => p
                .formation
                .incident(robot)
                .iter()
                .map(|&k| {
                    let e = &p.formation.edges()[k];
                    let other = if e.i == robot { e.j } else { e.i };
                    OwnEdge {
                        edge: k,
                        slot: neighbours.iter().position(|&j| j == other).unwrap_or(0),
                        first: e.i == robot,
                        k_s: pp.k_s[k],
                        k_d: pp.k_d[k],
                    }
                })
                .collect(),
            _ => vec![],
        };
        let coordinated = matches!(kind, MethodKind::Lagrange | MethodKind::Projection);
        let down_slot = coordinated.then(|| {
            let from = Endpoint::Coordinator;
            let model = LinkModel::new(comm.link(from, me), comm.seed, from, me);
            Slot::new(
                model,
                Some(Held { t: start.t0, msg: ForceMsg { t_data: start.t0, g: start.g0[robot] } }),
            )
        });
        Self {
            robot,
            kind,
            model: p.robots[robot].clone(),
            brake: comm.brake,
            max_age: comm.max_age,
            extrapolate: comm.extrapolate,
            fresh: vec![true; neighbours.len()],
            neighbours,
            up_slots,
            edges,
            down_slot,
            sends: coordinated || (kind == MethodKind::Penalty && !p.formation.is_empty()),
            staleness: Staleness::default(),
            halted: false,
            stats: LoopStats::default(),
        }
    }

    /// The robot.
    pub fn robot(&self) -> usize {
        self.robot
    }

    /// Method II: the neighbours whose uplinks it reads, in slot order.
    pub fn neighbours(&self) -> &[usize] {
        &self.neighbours
    }

    /// From now on, brake to rest whatever the data (a peer died; the run is ending).
    pub fn halt(&mut self) {
        self.halted = true;
    }

    /// The controller at instant `t` with its plant in state `x`: takes the data due by `t`,
    /// decides the force and the uplink. `method` supplies the uplink (its split form).
    pub fn tick(
        &mut self,
        p: &Problem,
        method: &dyn Split,
        t: f64,
        x: &[f64],
        log: &mut Vec<Event>,
    ) -> Result<Command, MethodError> {
        let r = self.robot;
        self.stats.ticks += 1;
        let q = Vec2::new(x[0], x[1]);
        // The field as it is at the controller's instant (moving targets and obstacles), the
        // velocity term (3.5) at the robot's own velocity (validation allows that term only
        // for robots whose state holds a velocity).
        let v = match p.robots[r].model {
            RobotModel::PointDynamic => Vec2::new(x[2], x[3]),
            _ => Vec2::zeros(),
        };
        let u = p.command(q, v, formation_core::Instant { t, step_start: t });
        if !(u.x.is_finite() && u.y.is_finite()) {
            return Err(MethodError::NonFinite { what: "potential gradient", robot: Some(r) });
        }
        let (g, stale, why) = match self.kind {
            MethodKind::Free => (Vec2::zeros(), false, String::new()),
            MethodKind::Penalty => self.penalty_force(p, t, x),
            MethodKind::Lagrange | MethodKind::Projection => {
                let slot = self.down_slot.as_mut().expect("a coordinated method has a downlink slot");
                slot.release(t);
                let held = slot.latest().copied().expect("seeded with the forces at t0");
                let age = t - held.msg.t_data;
                slot.stats.age.record(age);
                let stale = age > self.max_age;
                (
                    v2(held.msg.g),
                    stale,
                    format!("the coordinator's data are {age:.3} s old (max_age {} s)", self.max_age),
                )
            }
        };
        let stale = stale || self.halted;
        let (stats, staleness) = (&mut self.stats, &mut self.staleness);
        let why = if self.halted { "halted by the coordinator".to_string() } else { why };
        staleness.update(stale, t, || why, stats, log);
        let force = if stale { brake_force(&self.model, self.brake, x) - self.fresh_part(g) } else { u - g };
        let up = if self.sends { Some(method.uplink(p, r, Instant::at(t), x)?) } else { None };
        Ok(Command { force, up, stale })
    }

    /// Under I and III a stale robot has no constraint force it could compute; under II, `g`
    /// already holds only the fresh edges.
    fn fresh_part(&self, g: Vec2) -> Vec2 {
        if self.kind == MethodKind::Penalty {
            g
        } else {
            Vec2::zeros()
        }
    }

    /// Method II's constraint force over the edges whose neighbour's data is fresh, whether any
    /// is stale, and why.
    fn penalty_force(&mut self, p: &Problem, t: f64, x: &[f64]) -> (Vec2, bool, String) {
        let (q, v) = (Vec2::new(x[0], x[1]), Vec2::new(x[2], x[3]));
        let mut oldest: Option<(usize, f64)> = None;
        for (i, slot) in self.up_slots.iter_mut().enumerate() {
            slot.release(t);
            let held = slot.latest().expect("seeded with the initial states");
            let age = t - held.t;
            slot.stats.age.record(age);
            self.fresh[i] = age <= self.max_age;
            if !self.fresh[i] && oldest.is_none_or(|(_, a)| age > a) {
                oldest = Some((self.neighbours[i], age));
            }
        }
        let at = Instant::at(t);
        let mut g = Vec2::zeros();
        for e in &self.edges {
            if !self.fresh[e.slot] {
                continue;
            }
            let held = self.up_slots[e.slot].latest().expect("seeded");
            let mut qn = v2(held.msg.q);
            let vn = v2(held.msg.a);
            if self.extrapolate == Extrapolate::Velocity {
                qn += vn * (t - held.t);
            }
            let ev = if e.first {
                p.formation.eval_edge(e.edge, q, qn, v, vn, at)
            } else {
                p.formation.eval_edge(e.edge, qn, q, vn, v, at)
            };
            let lam = e.k_s * ev.c + e.k_d * ev.c_dot;
            g += ev.d * (if e.first { 2.0 } else { -2.0 } * lam);
        }
        let why = oldest.map_or(String::new(), |(j, age)| {
            format!("robot {}'s data are {age:.3} s old (max_age {} s)", p.robots[j].name, self.max_age)
        });
        (g, oldest.is_some(), why)
    }

    /// Closes the books at the end of the run.
    pub fn finish(&mut self, t: f64) {
        self.staleness.finish(t, &mut self.stats);
    }
}

/// The coordinator's periodic computation (Methods I and III): the method's coordinator step
/// at the latest (optionally extrapolated) states it holds, turned into constraint forces.
#[derive(Debug)]
pub struct CoordinatorModel {
    kind: MethodKind,
    tracking: f64,
    max_age: f64,
    extrapolate: Extrapolate,
    /// Every robot's uplinks.
    pub slots: Vec<Slot<Uplink>>,
    up: Vec<Uplink>,
    down: Vec<Downlink>,
    forces: Vec<[f64; 2]>,
    stale: Vec<bool>,
    staleness: Staleness,
    /// Its loop's counts (`stale_s`: time during which any robot's data was stale).
    pub stats: LoopStats,
}

impl CoordinatorModel {
    /// The coordinator of `sc` under `kind`.
    pub fn new(sc: &Scenario, kind: MethodKind, comm: &Comm, start: &Start) -> Self {
        let n = sc.problem.n();
        let me = Endpoint::Coordinator;
        let slots = (0..n)
            .map(|r| {
                let from = Endpoint::Robot(r);
                let model = LinkModel::new(comm.link(from, me), comm.seed, from, me);
                Slot::new(model, Some(Held { t: start.t0, msg: start.up0[r] }))
            })
            .collect();
        Self {
            kind,
            tracking: tracking_gain(sc),
            max_age: comm.max_age,
            extrapolate: comm.extrapolate,
            slots,
            up: start.up0.clone(),
            down: vec![Downlink::default(); n],
            forces: vec![[0.0; 2]; n],
            stale: vec![false; n],
            staleness: Staleness::default(),
            stats: LoopStats::default(),
        }
    }

    /// One instant at `t`: returns the data time (the oldest state used) and every robot's
    /// constraint force.
    pub fn tick(
        &mut self,
        p: &Problem,
        method: &mut dyn Split,
        t: f64,
        names: &[String],
        log: &mut Vec<Event>,
    ) -> Result<(f64, &[[f64; 2]]), MethodError> {
        self.stats.ticks += 1;
        let mut t_data = t;
        for (r, slot) in self.slots.iter_mut().enumerate() {
            slot.release(t);
            let held = slot.latest().copied().expect("seeded with the initial uplinks");
            let age = t - held.t;
            slot.stats.age.record(age);
            let stale = age > self.max_age;
            if stale != self.stale[r] {
                self.stale[r] = stale;
                let what = if stale {
                    format!("robot {}'s uplink is {age:.3} s old (max_age {} s)", names[r], self.max_age)
                } else {
                    format!("robot {}'s uplink is fresh again", names[r])
                };
                log.push(Event { t, what });
            }
            let mut m = held.msg;
            if self.extrapolate == Extrapolate::Velocity {
                m.q = [m.q[0] + m.a[0] * age, m.q[1] + m.a[1] * age];
            }
            self.up[r] = m;
            t_data = t_data.min(held.t);
        }
        let any = self.stale.iter().any(|&s| s);
        let (stats, staleness) = (&mut self.stats, &mut self.staleness);
        if any != staleness.since.is_some() {
            // The coordinator's own episodes are in the robots' lines above.
            let mut quiet = Vec::new();
            staleness.update(any, t, String::new, stats, &mut quiet);
        }
        method.coordinate(p, Instant::at(t), &self.up, &mut self.down)?;
        constraint_forces(self.kind, self.tracking, p, &self.up, &self.down, &mut self.forces);
        Ok((t_data, &self.forces))
    }

    /// Closes the books at the end of the run.
    pub fn finish(&mut self, t: f64) {
        self.staleness.finish(t, &mut self.stats);
    }
}
