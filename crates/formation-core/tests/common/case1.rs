#![allow(dead_code)]
//! Chapter 7 case study 1, built directly (the core crate does not read TOML): three unit
//! masses, side-2 triangle at (10, 10), quadratic well at the origin, k_f = 10, k = 5.

use formation_core::field::{Drive, Field, PowerAttraction, Term};
use formation_core::formation::{Edge, Formation, Schedule};
use formation_core::integrate::Integrator;
use formation_core::method::{
    Composed, Independent, Lagrange, LagrangeParams, Method, MethodKind, Penalty, PenaltyParams, Projection,
    ProjectionParams, RobotInit,
};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::sim::SimConfig;
use formation_core::Vec2;

pub fn problem() -> (Problem, Vec<RobotInit>) {
    let target = Vec2::zeros();
    let robots = ["A", "B", "C"]
        .iter()
        .map(|n| Robot { name: n.to_string(), mass: 1.0, damping: 5.0, model: RobotModel::PointDynamic })
        .collect();
    let edges = [(0, 1), (1, 2), (2, 0)]
        .iter()
        .map(|&(i, j)| Edge { i, j, length: Schedule::Constant(2.0) })
        .collect();
    let field = Field::new(vec![Term::Attraction(PowerAttraction::new(target, 1.0, 2.0).unwrap())]);
    let p = Problem::new(robots, field, Drive::Raw { k_f: 10.0 }, Formation::new(3, edges).unwrap(), target)
        .unwrap();
    let init = [(10.0, 10.0), (10.0, 12.0), (10.0 + 3f64.sqrt(), 11.0)]
        .iter()
        .map(|&(x, y)| RobotInit { position: Vec2::new(x, y), ..RobotInit::default() })
        .collect();
    (p, init)
}

pub fn config() -> SimConfig {
    SimConfig {
        t0: 0.0,
        dt: 1e-3,
        t_final: 10.0,
        integrator: Integrator::Dp5,
        divergence_limit: 1e6,
        target_tolerance: 0.1,
    }
}

/// The method as `formation run` builds it (split form composed), or its centralized form.
pub fn method(p: &Problem, kind: MethodKind, split: bool) -> Box<dyn Method> {
    fn wrap<M: formation_core::method::Split + 'static>(m: M, split: bool, n: usize) -> Box<dyn Method> {
        if split {
            Box::new(Composed::new(m, n))
        } else {
            Box::new(m)
        }
    }
    match kind {
        MethodKind::Lagrange => wrap(
            Lagrange::new(p, LagrangeParams { sigma: 25.0, beta: 10.0, rcond_min: 1e-5 }).unwrap(),
            split,
            3,
        ),
        MethodKind::Penalty => {
            wrap(Penalty::new(p, PenaltyParams { k_s: vec![10.0; 3], k_d: vec![0.0; 3] }).unwrap(), split, 3)
        }
        MethodKind::Projection => wrap(
            Projection::new(
                p,
                ProjectionParams {
                    sigma: 10.0,
                    independent: Independent::Fixed(vec![0, 1, 2]),
                    rcond_min: 1e-5,
                    repick_below: 5e-2,
                },
            )
            .unwrap(),
            split,
            3,
        ),
        MethodKind::Free => unreachable!("case 1 has a formation"),
    }
}

/// Case 1 with robots `which` turned into offset unicycles (offset 0.25 m, the given limits),
/// headed along `headings` (one per robot, used by the unicycles only).
pub fn with_unicycles(
    which: &[usize],
    max_speed: Option<f64>,
    max_turn_rate: Option<f64>,
) -> (Problem, Vec<RobotInit>) {
    use formation_core::robot::OffsetUnicycle;
    let (mut p, mut init) = problem();
    for &r in which {
        p.robots[r].model =
            RobotModel::OffsetUnicycle(OffsetUnicycle { offset: 0.25, max_speed, max_turn_rate });
        init[r].heading = [0.3, 2.0, -2.5][r];
    }
    (p, init)
}

/// Case 1 on the move: the target waits at (10, 10) until t = 0.2505 s (a kink off the step
/// grid), then runs a polyline ((10, 10) → (14, 10) → (14, 14) at 0.5 m/s), the field is Ge and
/// Cui's (3.5) with a FIRAS disc crossing far from the team, robots B and C are offset unicycles
/// with wheel limits. Every feature of the step loop at once.
pub fn moving_problem() -> (Problem, Vec<RobotInit>) {
    use formation_core::field::{Firas, Shape, VelocityAttraction};
    use formation_core::motion::Motion;
    let (mut p, init) = with_unicycles(&[1, 2], Some(3.0), Some(4.0));
    let path = Motion::Waypoints(vec![
        (0.2505, Vec2::new(10.0, 10.0)),
        (8.2505, Vec2::new(14.0, 10.0)),
        (16.2505, Vec2::new(14.0, 14.0)),
    ]);
    let crossing = Motion::Linear { start: Vec2::new(30.0, -10.0), velocity: Vec2::new(0.0, 1.0) };
    p.field = Field::new(vec![
        Term::Velocity(VelocityAttraction::new(path.clone(), 0.5, 2.0, 0.25, 2.0).unwrap()),
        Term::Firas(
            Firas::new(Shape::disc(Vec2::zeros(), 0.5).unwrap(), 1.0, 1.0).unwrap().moving(crossing).unwrap(),
        ),
    ]);
    p.target = path;
    (p, init)
}
