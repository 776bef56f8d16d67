//! The grasp analysis, pure functions: the planar grasp map G, the internal force (the part of
//! the robots' forces in G's null space, Erhart and Hirche's decomposition
//! f_int = (I − G⁺G) f), each robot's share of the load, and running statistics.

use formation_core::Vec2;

/// The planar grasp map G (3 × 2n, row-major): the net force and the torque about `center`
/// of forces `f_i` applied at `points[i]`, `G f = [Σ f_i; Σ (r_i − c) × f_i]`.
pub fn grasp_map(center: Vec2, points: &[Vec2]) -> Vec<[f64; 3]> {
    // Column pairs per robot: (1, 0, −r_y) for f_x and (0, 1, r_x) for f_y; stored by column.
    let mut cols = Vec::with_capacity(2 * points.len());
    for p in points {
        let r = p - center;
        cols.push([1.0, 0.0, -r.y]);
        cols.push([0.0, 1.0, r.x]);
    }
    cols
}

/// `G f`: the net wrench `[F_x, F_y, τ]` of forces `f` at the columns' points.
pub fn wrench(g: &[[f64; 3]], f: &[Vec2]) -> [f64; 3] {
    let mut w = [0.0; 3];
    for (k, fk) in f.iter().enumerate() {
        for (c, x) in [(2 * k, fk.x), (2 * k + 1, fk.y)] {
            if let Some(col) = g.get(c) {
                for r in 0..3 {
                    w[r] += col[r] * x;
                }
            }
        }
    }
    w
}

/// Solves the symmetric 3 × 3 system `a x = b` by Cholesky; `None` if `a` is not positive
/// definite (fewer than two distinct grip points).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s <= 1e-12 * (a[0][0] + a[1][1] + a[2][2]) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; 3];
    for i in 0..3 {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        x[i] = (y[i] - (i + 1..3).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

/// The decomposition `f = f_m + f_int` of robot forces on the payload: the manipulating part
/// `f_m = G⁺ G f` (the least-norm forces that make the same net wrench, G⁺ = Gᵀ (G Gᵀ)⁻¹) and
/// the internal part `f_int = (I − G⁺G) f`, which squeezes or stretches the payload and moves
/// nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// The net wrench `G f`: `[F_x, F_y, τ]`.
    pub wrench: [f64; 3],
    /// The manipulating forces, per robot.
    pub manipulating: Vec<Vec2>,
    /// The internal forces, per robot.
    pub internal: Vec<Vec2>,
}

impl Decomposition {
    /// ‖f_int‖, the internal force's 2-norm over all robots, N.
    pub fn internal_norm(&self) -> f64 {
        self.internal.iter().map(|f| f.norm_squared()).sum::<f64>().sqrt()
    }

    /// Each robot's share of the load: ‖f_m,i‖ / Σ ‖f_m,j‖ (zeros when nothing is carried).
    pub fn load_shares(&self) -> Vec<f64> {
        let total: f64 = self.manipulating.iter().map(|f| f.norm()).sum();
        self.manipulating.iter().map(|f| if total > 0.0 { f.norm() / total } else { 0.0 }).collect()
    }
}

/// Decomposes the forces `f` (on the payload, at `points`) about the payload's centre of mass;
/// `None` with fewer than two distinct points (G has no full row rank) or mismatched lengths.
pub fn decompose(center: Vec2, points: &[Vec2], f: &[Vec2]) -> Option<Decomposition> {
    if points.len() != f.len() {
        return None;
    }
    let g = grasp_map(center, points);
    let mut ggt = [[0.0; 3]; 3];
    for col in &g {
        for i in 0..3 {
            for j in 0..3 {
                ggt[i][j] += col[i] * col[j];
            }
        }
    }
    let w = wrench(&g, f);
    let y = solve3(ggt, w)?;
    let mut manipulating = Vec::with_capacity(f.len());
    for k in 0..f.len() {
        let (cx, cy) = (g[2 * k], g[2 * k + 1]);
        let dot = |c: [f64; 3]| c[0] * y[0] + c[1] * y[1] + c[2] * y[2];
        manipulating.push(Vec2::new(dot(cx), dot(cy)));
    }
    let internal = f.iter().zip(&manipulating).map(|(a, b)| a - b).collect();
    Some(Decomposition { wrench: w, manipulating, internal })
}

/// RMS and maximum of a series, and where the maximum is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Samples.
    pub count: usize,
    /// √(Σ x² / n).
    pub rms: f64,
    /// max x.
    pub max: f64,
    /// The sample's index of the maximum.
    pub argmax: usize,
    sum_sq: f64,
}

impl Stats {
    /// Adds one sample.
    pub fn add(&mut self, x: f64) {
        if self.count == 0 || x > self.max {
            self.max = x;
            self.argmax = self.count;
        }
        self.count += 1;
        self.sum_sq += x * x;
        self.rms = (self.sum_sq / self.count as f64).sqrt();
    }
}

/// A run's grasp statistics: the internal force's norm per step (RMS, max), each robot's peak
/// joint force and its mean share of the load.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GraspStats {
    /// ‖f_int‖ over the steps, N.
    pub internal: Stats,
    /// Peak ‖joint force‖ per robot, N.
    pub peak_joint_force: Vec<f64>,
    /// Mean share of the load per robot over the steps that carried a load.
    pub mean_share: Vec<f64>,
    loaded_steps: usize,
}

impl GraspStats {
    /// Adds one step: the joint forces on the robots (the payload gets their opposite) at the
    /// grip points, about the payload's centre of mass. Steps whose grasp map is degenerate
    /// count only in the peaks.
    pub fn add(&mut self, center: Vec2, points: &[Vec2], joint_forces: &[Vec2]) {
        let n = joint_forces.len();
        self.peak_joint_force.resize(n, 0.0);
        self.mean_share.resize(n, 0.0);
        for (p, f) in self.peak_joint_force.iter_mut().zip(joint_forces) {
            *p = p.max(f.norm());
        }
        let on_payload: Vec<Vec2> = joint_forces.iter().map(|f| -f).collect();
        let Some(d) = decompose(center, points, &on_payload) else { return };
        self.internal.add(d.internal_norm());
        let shares = d.load_shares();
        if shares.iter().any(|s| *s > 0.0) {
            self.loaded_steps += 1;
            let w = 1.0 / self.loaded_steps as f64;
            for (m, s) in self.mean_share.iter_mut().zip(shares) {
                *m += (s - *m) * w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn the_grasp_map_sums_forces_and_their_torques_about_the_centre() {
        // Two robots at (±1, 0) about the origin, pushing up and down: no net force, a torque
        // of 1·(−1) − (−1)·(1)... r × f = x f_y − y f_x: 1·1 + (−1)(−1) = 2.
        let g = grasp_map(v(0.0, 0.0), &[v(1.0, 0.0), v(-1.0, 0.0)]);
        assert_eq!(g.len(), 4);
        assert_eq!(wrench(&g, &[v(0.0, 1.0), v(0.0, -1.0)]), [0.0, 0.0, 2.0]);
        // About another centre the torque changes by −c × F.
        let g = grasp_map(v(0.0, 1.0), &[v(1.0, 0.0), v(-1.0, 0.0)]);
        assert_eq!(wrench(&g, &[v(3.0, 0.0), v(0.0, 0.0)]), [3.0, 0.0, 3.0]);
    }

    #[test]
    fn squeezing_is_all_internal_and_a_common_push_none() {
        let pts = [v(1.0, 0.0), v(-1.0, 0.0)];
        // Squeeze: equal and opposite along the line joining the grips.
        let d = decompose(v(0.0, 0.0), &pts, &[v(-2.0, 0.0), v(2.0, 0.0)]).unwrap();
        assert!(d.manipulating.iter().all(|f| f.norm() < 1e-15), "{d:?}");
        assert!((d.internal_norm() - 8f64.sqrt()).abs() < 1e-14);
        // The same force on both: all manipulating, shared equally.
        let d = decompose(v(0.0, 0.0), &pts, &[v(0.0, 1.0), v(0.0, 1.0)]).unwrap();
        assert!(d.internal_norm() < 1e-15);
        assert_eq!(d.load_shares(), vec![0.5, 0.5]);
        // One robot pulls alone: half of it is the other's share of the motion (least norm),
        // the other half squeezes: f_m = (0.5, 0) each, f_int = (0.5, 0), (−0.5, 0).
        let d = decompose(v(0.0, 0.0), &pts, &[v(1.0, 0.0), v(0.0, 0.0)]).unwrap();
        assert!(
            (d.manipulating[0] - v(0.5, 0.0)).norm() < 1e-15
                && (d.manipulating[1] - v(0.5, 0.0)).norm() < 1e-15
        );
        assert!((d.internal[0] - v(0.5, 0.0)).norm() < 1e-15 && (d.internal[1] + v(0.5, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn the_internal_part_makes_no_wrench_and_is_orthogonal_to_the_manipulating_part() {
        let pts = [v(0.3, -0.2), v(-1.1, 0.4), v(0.9, 1.3)];
        let f = [v(1.0, 2.0), v(-0.5, 0.25), v(3.0, -1.0)];
        let c = v(0.1, 0.2);
        let d = decompose(c, &pts, &f).unwrap();
        let g = grasp_map(c, &pts);
        let w_int = wrench(&g, &d.internal);
        assert!(w_int.iter().all(|x| x.abs() < 1e-13), "{w_int:?}");
        let w_m = wrench(&g, &d.manipulating);
        for (a, b) in w_m.iter().zip(&d.wrench) {
            assert!((a - b).abs() < 1e-13);
        }
        let dot: f64 = d.internal.iter().zip(&d.manipulating).map(|(a, b)| a.dot(b)).sum();
        assert!(dot.abs() < 1e-13, "{dot}");
        // Hand-computed wrench: F = (3.5, 1.25); τ = Σ (r − c) × f.
        let tau: f64 = pts.iter().zip(&f).map(|(p, f)| (p - c).x * f.y - (p - c).y * f.x).sum();
        assert!((d.wrench[0] - 3.5).abs() < 1e-15 && (d.wrench[1] - 1.25).abs() < 1e-15);
        assert!((d.wrench[2] - tau).abs() < 1e-14);
    }

    #[test]
    fn one_grip_point_has_no_decomposition() {
        assert!(decompose(v(0.0, 0.0), &[v(1.0, 0.0), v(1.0, 0.0)], &[v(1.0, 0.0), v(0.0, 1.0)]).is_none());
        assert!(decompose(v(0.0, 0.0), &[v(1.0, 0.0)], &[]).is_none());
    }

    #[test]
    fn stats_and_grasp_stats_accumulate_rms_max_peaks_and_shares() {
        let mut s = Stats::default();
        for x in [3.0, 4.0, 0.0] {
            s.add(x);
        }
        assert_eq!((s.count, s.max, s.argmax), (3, 4.0, 1));
        assert!((s.rms - (25.0f64 / 3.0).sqrt()).abs() < 1e-15);
        let mut g = GraspStats::default();
        let pts = [v(1.0, 0.0), v(-1.0, 0.0)];
        g.add(v(0.0, 0.0), &pts, &[v(2.0, 0.0), v(-2.0, 0.0)]); // a pure stretch of the plate
        g.add(v(0.0, 0.0), &pts, &[v(0.0, -1.0), v(0.0, -3.0)]);
        assert_eq!(g.peak_joint_force, vec![2.0, 3.0]);
        assert_eq!(g.internal.count, 2);
        assert!((g.internal.max - 8f64.sqrt()).abs() < 1e-14);
        // Only the second step carries a load: on the payload (0, 1) at (1, 0) and (0, 3) at
        // (−1, 0), F = (0, 4), τ = 1 − 3 = −2; the null space is the squeeze along x, which these
        // forces lack, so f_m = f and the shares are 1/4 and 3/4.
        assert!(
            (g.mean_share[0] - 0.25).abs() < 1e-15 && (g.mean_share[1] - 0.75).abs() < 1e-15,
            "{:?}",
            g.mean_share
        );
    }
}
