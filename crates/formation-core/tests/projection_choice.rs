//! Method III's automatic choice: re-picks happen only at the first stage of a step, the new
//! choice is exactly the fixed method with that choice, and the split and centralized forms
//! re-pick alike.

use formation_core::field::{Drive, Field, PowerAttraction, Term};
use formation_core::formation::{Edge, Formation, Schedule};
use formation_core::method::{
    Composed, Independent, Method, MethodError, Projection, ProjectionParams, RobotInit,
};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::{Instant, Vec2};

fn triangle() -> Problem {
    let robots = (0..3)
        .map(|k| Robot {
            name: format!("R{k}"),
            mass: 1.0 + k as f64,
            damping: 0.5,
            model: RobotModel::PointDynamic,
        })
        .collect();
    let edges = [(0, 1), (1, 2), (2, 0)]
        .iter()
        .map(|&(i, j)| Edge { i, j, length: Schedule::Constant(2.0) })
        .collect();
    let target = Vec2::new(3.0, -1.0);
    let field = Field::new(vec![Term::Attraction(PowerAttraction::new(target, 1.0, 2.0).unwrap())]);
    Problem::new(robots, field, Drive::Raw { k_f: 1.0 }, Formation::new(3, edges).unwrap(), target).unwrap()
}

fn params(independent: Independent) -> ProjectionParams {
    ProjectionParams { sigma: 10.0, independent, rcond_min: 1e-8, repick_below: 5e-2 }
}

/// Equilateral triangle of side 2 turned by `theta` about (1, 1), spinning at 0.7 rad/s.
fn state(theta: f64) -> (Vec<RobotInit>, Vec<f64>) {
    let c = Vec2::new(1.0, 1.0);
    let r = 2.0 / 3f64.sqrt();
    let init: Vec<RobotInit> = (0..3)
        .map(|k| {
            let a = theta + std::f64::consts::FRAC_PI_2 + k as f64 * 2.0 * std::f64::consts::PI / 3.0;
            let d = Vec2::new(r * a.cos(), r * a.sin());
            RobotInit { position: c + d, velocity: Vec2::new(-d.y, d.x) * 0.7, heading: 0.0 }
        })
        .collect();
    let x = init.iter().flat_map(|i| [i.position.x, i.position.y, i.velocity.x, i.velocity.y]).collect();
    (init, x)
}

/// The orientation at which `choice` is singular: the two robots sharing an axis aligned
/// along the other one (two x's: edge horizontal; two y's: edge vertical).
fn singular_theta(choice: &[usize]) -> f64 {
    let xs: Vec<usize> = choice.iter().filter(|&&c| c % 2 == 0).map(|&c| c / 2).collect();
    let ys: Vec<usize> = choice.iter().filter(|&&c| c % 2 == 1).map(|&c| c / 2).collect();
    let (pair, want) = if xs.len() == 2 { (xs, 0.0) } else { (ys, std::f64::consts::FRAC_PI_2) };
    let (_, x) = state(0.0);
    let d = Vec2::new(x[4 * pair[1]] - x[4 * pair[0]], x[4 * pair[1] + 1] - x[4 * pair[0] + 1]);
    want - d.y.atan2(d.x)
}

fn check(form_split: bool) {
    let p = triangle();
    let build = |ind: Independent| -> Box<dyn Method> {
        let m = Projection::new(&p, params(ind)).unwrap();
        if form_split {
            Box::new(Composed::new(m, 3))
        } else {
            Box::new(m)
        }
    };
    let mut auto = build(Independent::Auto);
    let (init, mut x0) = state(0.3);
    auto.init_state(&p, Instant::at(0.0), &init, &mut x0).unwrap();
    let first = auto.repicks().unwrap().initial().to_vec();
    assert_eq!(first.len(), 3);
    // Move to where the first choice is singular.
    let (init, _) = state(singular_theta(&first));
    let mut x = vec![0.0; 12];
    build(Independent::Fixed(vec![0, 1, 3])).init_state(&p, Instant::at(0.0), &init, &mut x).ok();
    let mut dx = vec![0.0; 12];
    // An inner stage must not re-pick: it fails with the reason.
    let inner = auto.rhs(&p, Instant { t: 0.5, step_start: 0.4 }, &x, &mut dx);
    assert!(
        matches!(inner, Err(MethodError::IllConditioned { matrix: "J_d", .. })),
        "inner stage at a singular choice: {inner:?}"
    );
    assert_eq!(auto.repicks().unwrap().count(), 0, "re-picked at an inner stage");
    // The first stage of a step re-picks and evaluates with the new choice.
    auto.rhs(&p, Instant { t: 0.4, step_start: 0.4 }, &x, &mut dx).unwrap();
    let h = auto.repicks().unwrap();
    assert_eq!(h.count(), 1);
    let e = h.iter().next().unwrap();
    assert_eq!(e.t, 0.4);
    assert!(e.rcond_before < 1e-8 && e.rcond_after >= 5e-2, "{e:?}");
    assert_ne!(e.independent, &first[..]);
    // … which is exactly the fixed method with that choice.
    let mut fixed = build(Independent::Fixed(e.independent.to_vec()));
    let mut dx_fixed = vec![0.0; 12];
    fixed.rhs(&p, Instant { t: 0.4, step_start: 0.4 }, &x, &mut dx_fixed).unwrap();
    assert_eq!(dx, dx_fixed, "auto after the re-pick differs from the fixed choice");
    // Inner stages keep the new choice.
    auto.rhs(&p, Instant { t: 0.45, step_start: 0.4 }, &x, &mut dx).unwrap();
    assert_eq!(auto.repicks().unwrap().count(), 1);
}

#[test]
fn repicks_happen_only_at_step_starts_centralized() {
    check(false);
}

#[test]
fn repicks_happen_only_at_step_starts_split() {
    check(true);
}
