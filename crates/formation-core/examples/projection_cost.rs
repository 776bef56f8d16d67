//! Cost of the sparse Method III on minimally rigid grids (n = 10, 100, 300, 1000): the choice
//! of independent coordinates (rigid-motion volume, and the general column-pivoted QR of J for
//! comparison), the symbolic analysis with the first factorization, the fill of L + U, and the
//! per-stage cost of the split form (uplinks, coordinator, local rates).
//!
//! `cargo run --release -p formation-core --example projection_cost`

use std::time::Instant as Clock;

use formation_core::field::{Drive, Field, PowerAttraction, Term};
use formation_core::formation::{Edge, Formation, Schedule};
use formation_core::method::{
    choice, Composed, Independent, Method, Projection, ProjectionParams, RobotInit,
};
use formation_core::problem::Problem;
use formation_core::robot::{Robot, RobotModel};
use formation_core::{Instant, Vec2};

/// A `rows × cols` grid made minimally rigid by Henneberg steps: the first two rows as a
/// zig-zag strip, every later robot tied to the robot below it and the one below-right
/// (below-left in the last column). m = 2n − 3.
fn grid(rows: usize, cols: usize) -> (Vec<Vec2>, Vec<(usize, usize)>) {
    let id = |i: usize, j: usize| i * cols + j;
    let q = (0..rows * cols).map(|k| Vec2::new((k % cols) as f64, (k / cols) as f64)).collect();
    let mut strip = Vec::new();
    for j in 0..cols {
        strip.push(id(0, j));
        strip.push(id(1, j));
    }
    let mut edges = vec![(strip[0], strip[1])];
    for k in 2..strip.len() {
        edges.push((strip[k], strip[k - 1]));
        edges.push((strip[k], strip[k - 2]));
    }
    for i in 2..rows {
        for j in 0..cols {
            let side = if j + 1 < cols { j + 1 } else { j - 1 };
            edges.push((id(i, j), id(i - 1, j)));
            edges.push((id(i, j), id(i - 1, side)));
        }
    }
    (q, edges)
}

fn main() {
    println!("     n      m  pick(rigid)  pick(QR of J)  analysis+1st  nnz(L+U)/nnz(J_d)   per stage");
    for (rows, cols) in [(2, 5), (10, 10), (15, 20), (25, 40)] {
        let (q, edges) = grid(rows, cols);
        let n = q.len();
        assert_eq!(edges.len(), 2 * n - 3);
        let robots = (0..n)
            .map(|k| Robot {
                name: format!("R{k}"),
                mass: 1.0,
                damping: 5.0,
                model: RobotModel::PointDynamic,
            })
            .collect();
        let edge_list = edges
            .iter()
            .map(|&(i, j)| Edge { i, j, length: Schedule::Constant((q[i] - q[j]).norm()) })
            .collect();
        let target = Vec2::new(-5.0, -5.0);
        let field = Field::new(vec![Term::Attraction(PowerAttraction::new(target, 1.0, 2.0).unwrap())]);
        let p = Problem::new(
            robots,
            field,
            Drive::Raw { k_f: 1.0 },
            Formation::new(n, edge_list).unwrap(),
            target,
        )
        .unwrap();
        // Choice.
        let mut picker = choice::Picker::default();
        let mut picked = Vec::new();
        let t0 = Clock::now();
        let reps = 20;
        for _ in 0..reps {
            picker.pick(&q, &edges, 3, &mut picked);
            std::hint::black_box(&picked);
        }
        let pick = t0.elapsed().as_secs_f64() / reps as f64;
        // The general path (used when 2n − m > 3), timed on the same J.
        let qr = if n <= 300 {
            let t0 = Clock::now();
            picker.pick(&q, &edges, 4, &mut picked);
            std::hint::black_box(&picked);
            format!("{:>10.3} ms", t0.elapsed().as_secs_f64() * 1e3)
        } else {
            "  (skipped)  ".into()
        };
        // Analysis and the first factorization happen at the first evaluation.
        let params = ProjectionParams {
            sigma: 10.0,
            independent: Independent::Auto,
            rcond_min: 1e-8,
            repick_below: 5e-2,
        };
        let mut m = Composed::new(Projection::new(&p, params).unwrap(), n);
        let init: Vec<RobotInit> =
            q.iter().map(|&x| RobotInit { position: x, ..RobotInit::default() }).collect();
        let mut x = vec![0.0; m.state_len()];
        m.init_state(&p, Instant::at(0.0), &init, &mut x).unwrap();
        let mut fresh = Composed::new(
            Projection::new(
                &p,
                ProjectionParams { independent: Independent::Auto, ..m.inner().params().clone() },
            )
            .unwrap(),
            n,
        );
        let mut dx = vec![0.0; x.len()];
        let t0 = Clock::now();
        fresh.rhs(&p, Instant { t: 0.0, step_start: 0.0 }, &x, &mut dx).unwrap();
        let first = t0.elapsed().as_secs_f64();
        let (nnz_lu, nnz_jd) = fresh.inner().factor_sizes();
        // Per stage: an inner stage (no re-pick check), averaged.
        let reps = (200_000 / n).max(20);
        let t0 = Clock::now();
        for _ in 0..reps {
            m.rhs(&p, Instant { t: 0.0005, step_start: 0.0 }, &x, &mut dx).unwrap();
        }
        let stage = t0.elapsed().as_secs_f64() / reps as f64;
        println!(
            "{n:>6} {:>6} {:>9.1} µs  {qr} {:>10.3} ms  {:>8}/{:<8}  {:>9.1} µs",
            edges.len(),
            pick * 1e6,
            first * 1e3,
            nnz_lu,
            nnz_jd,
            stage * 1e6
        );
    }
}
