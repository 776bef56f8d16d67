//! Infinitesimal rigidity at given positions: the rank of the rigidity matrix.
//!
//! The rigidity matrix has one row per edge `i–j`: `2(pᵢ − pⱼ)` in robot `i`'s columns,
//! `−2(pᵢ − pⱼ)` in robot `j`'s (the constraint Jacobian `J` of `formation::constraints`). A
//! framework is infinitesimally rigid iff its rank is `2n − 3`; at generic positions the rank
//! equals the pebble game's count, at special ones (three robots on a line, parallel bars) it is
//! lower, and then J M⁻¹ Jᵀ and J_d are singular.
//!
//! Rank by Householder QR with column pivoting on the largest remaining column norm
//! (Businger–Golub), on rows scaled to unit length (row scaling does not change the rank and
//! makes the tolerance independent of the formation's size). A pivot counts when it exceeds
//! [`RANK_TOL`] times the first: exact special positions leave pivots near 1e-16, a triangle with
//! an angle θ at a vertex keeps pivots of order sin θ, so the margin is wide on both sides.
//!
//! Cost O(m · (2n)²): [`MAX_ROBOTS`] keeps it near a tenth of a second; above it the check is
//! not made (the combinatorial verdict is always made, in O(n²)).

use crate::Vec2;

/// Relative size below which a pivot of the QR factorization counts as zero.
pub const RANK_TOL: f64 = 1e-9;

/// Largest team whose rigidity matrix is factored: 200 robots mean a 400-column matrix,
/// about 10⁸ flops (≈ 0.1 s); 1000 robots would take about 125 times as long, O(n³).
pub const MAX_ROBOTS: usize = 200;

/// The rank of the rigidity matrix at some positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Infinitesimal {
    /// Numerical rank.
    pub rank: usize,
    /// The rank of an infinitesimally rigid framework: `2n − 3` (0 for n < 2).
    pub full: usize,
    /// Last counted pivot over the first (unit rows): a conditioning indicator, near 0 when
    /// the positions are close to special ones.
    pub pivot_ratio: f64,
}

impl Infinitesimal {
    /// True if the framework is infinitesimally rigid.
    pub fn is_rigid(&self) -> bool {
        self.rank >= self.full
    }
}

/// Rank of the rigidity matrix of `edges` at `p`; `None` above [`MAX_ROBOTS`].
pub fn rigidity_rank(p: &[Vec2], edges: &[(usize, usize)]) -> Option<Infinitesimal> {
    let n = p.len();
    if n > MAX_ROBOTS {
        return None;
    }
    let full = (2 * n).saturating_sub(3);
    let (m, c) = (edges.len(), 2 * n);
    // Column-major m × c.
    let mut a = vec![0.0; m * c];
    for (r, &(i, j)) in edges.iter().enumerate() {
        let d = p[i] - p[j];
        let len = d.norm();
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let d = d / len;
        a[2 * i * m + r] = d.x;
        a[(2 * i + 1) * m + r] = d.y;
        a[2 * j * m + r] = -d.x;
        a[(2 * j + 1) * m + r] = -d.y;
    }
    let mut norms = vec![0.0; c];
    let mut first = 0.0;
    let mut last = 0.0;
    let mut rank = 0;
    for k in 0..m.min(c) {
        for (j, nj) in norms.iter_mut().enumerate().skip(k) {
            *nj = a[j * m + k..(j + 1) * m].iter().map(|x| x * x).sum::<f64>();
        }
        let (jmax, &best) =
            norms.iter().enumerate().skip(k).max_by(|x, y| x.1.total_cmp(y.1)).expect("k < c");
        let alpha = best.sqrt();
        if k == 0 {
            first = alpha;
        }
        if first == 0.0 || alpha.is_nan() || alpha <= RANK_TOL * first {
            break;
        }
        if jmax != k {
            for r in 0..m {
                a.swap(k * m + r, jmax * m + r);
            }
            norms.swap(k, jmax);
        }
        // Householder reflection taking column k (rows k..) to alpha e_k.
        let x0 = a[k * m + k];
        let alpha = if x0 > 0.0 { -alpha } else { alpha };
        let mut v: Vec<f64> = a[k * m + k..(k + 1) * m].to_vec();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        if vv > 0.0 {
            for j in k + 1..c {
                let col = &mut a[j * m + k..(j + 1) * m];
                let s = 2.0 * col.iter().zip(&v).map(|(x, y)| x * y).sum::<f64>() / vv;
                for (x, y) in col.iter_mut().zip(&v) {
                    *x -= s * y;
                }
            }
        }
        last = alpha.abs();
        rank += 1;
    }
    Some(Infinitesimal { rank, full, pivot_ratio: if first > 0.0 { last / first } else { 0.0 } })
}
