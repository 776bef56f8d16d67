//! Random problems for the property tests.
#![allow(dead_code)]

use formation_core::field::{Drive, Field, Firas, PowerAttraction, Shape, Term};
use formation_core::formation::{Edge, Formation, Schedule};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::Vec2;

/// A "triangle strip" over `n` robots: edges (i, i+1) and (i, i+2), 2n − 3 of them, rigid.
pub fn strip_edges(n: usize) -> Vec<(usize, usize)> {
    let mut e = Vec::new();
    for i in 0..n.saturating_sub(1) {
        e.push((i, i + 1));
        if i + 2 < n {
            e.push((i, i + 2));
        }
    }
    e
}

/// Builds a problem from raw random numbers: positions, masses, damping, and per-edge length
/// perturbations; with `ramps`, lengths follow ramps with random rates and kinks.
pub fn problem(q: &[Vec2], masses: &[f64], damping: &[f64], scale: &[f64], ramps: bool) -> Problem {
    let n = q.len();
    let edges = strip_edges(n)
        .into_iter()
        .enumerate()
        .map(|(k, (i, j))| {
            let d = (q[i] - q[j]).norm() * scale[k % scale.len()];
            let length = if ramps {
                Schedule::PiecewiseLinear(vec![
                    (0.0, d),
                    (1.0 + k as f64, d * (1.0 + 0.3 * scale[k % scale.len()])),
                ])
            } else {
                Schedule::Constant(d)
            };
            Edge { i, j, length }
        })
        .collect();
    let robots = (0..n)
        .map(|r| Robot {
            name: format!("R{r}"),
            mass: masses[r % masses.len()],
            damping: damping[r % damping.len()],
            model: RobotModel::PointDynamic,
        })
        .collect();
    let target = Vec2::new(0.5, -0.25);
    let field = Field::new(vec![
        Term::Attraction(PowerAttraction::new(target, 1.3, 2.0).unwrap()),
        Term::Firas(Firas::new(Shape::disc(Vec2::new(40.0, 40.0), 1.0).unwrap(), 2.0, 60.0).unwrap()),
    ]);
    Problem::new(robots, field, Drive::Raw { k_f: 7.0 }, Formation::new(n, edges).unwrap(), target).unwrap()
}
