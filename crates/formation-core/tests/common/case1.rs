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
