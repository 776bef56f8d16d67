//! Choosing Method III's independent coordinates, and the record of the choices a run made.
//!
//! `J_d` (the columns of `J` of the dependent coordinates) is invertible exactly when the rows of
//! a null-space basis `N` of `J` at the independent coordinates are (`J S = 0` with
//! `S = [I; −J_d⁻¹ J_ind]` spans the null space, so `N = S N_ind`). By the CS decomposition, if
//! `J = R Vᵀ` with orthonormal `V` and `N` orthonormal, the singular values of `V_d` that are
//! not 1 are those of `N_ind`, so `κ(J_d) ≤ κ(J) / σ_min(N_ind)`: a well-conditioned choice is
//! a set of rows of `N` of large volume.
//!
//! For a minimally rigid formation (`m = 2n − 3`, rank `m`) the null space is the rigid motions,
//! known in closed form and orthogonal once centred: translations `(1, 0, 1, 0, …)/√n`,
//! `(0, 1, 0, 1, …)/√n` and the rotation `(−(yᵢ − ȳ), xᵢ − x̄, …)/ρ`. Greedy volume maximization
//! (column-pivoted QR of `Nᵀ`, 3 × 2n) then picks the three coordinates in O(n). Other formations
//! (`2n − m > 3`) use column-pivoted QR of `J` itself (O(m² n)): its pivots are the dependent
//! columns. Either way the choice is a pure function of the positions.

use super::Independent;
use crate::Vec2;

/// A re-pick also needs the rcond to have fallen below this fraction of its value right after
/// the last pick. Large minimally rigid teams are ill-conditioned at every orientation (a
/// 10 × 10 lattice's best J_d has rcond ≈ 4 × 10⁻⁴, below any useful absolute threshold): on
/// `team100-grid` the absolute test alone re-picked at 3102 of 12 000 steps, ending with a
/// worse minimum rcond than one fixed choice. Small teams are unaffected (turn360's choices
/// start at 0.25–0.45, so `repick_below` = 5 × 10⁻² decides there).
const REPICK_DROP: f64 = 0.5;

/// The independent coordinates in use, their index maps, and when to change them.
///
/// A fixed choice is installed at construction; the automatic one by [`Choice::pick`] at the
/// first evaluation, and changed by [`Choice::repick`] when [`Choice::wants_repick`] says so.
#[derive(Debug, Clone)]
pub(super) struct Choice {
    auto: bool,
    repick_below: f64,
    /// Number of independent coordinates `2n − m`.
    k: usize,
    /// The independent coordinates, ascending (empty before the first pick).
    pub ind: Vec<usize>,
    /// The dependent coordinates, ascending.
    pub dep: Vec<usize>,
    /// Whether each coordinate is independent.
    pub is_ind: Vec<bool>,
    /// Position of each coordinate within the independent or the dependent list.
    pub pos: Vec<usize>,
    history: Repicks,
    /// rcond of J_d right after the last pick (∞ before the first factorization).
    rcond_at_pick: f64,
    picker: Picker,
    /// The latest pick (compared with the current choice before anything is rebuilt).
    picked: Vec<usize>,
}

impl Choice {
    /// The choice of `independent` among `2n` coordinates, `k` of them independent; a fixed
    /// list is installed at once.
    pub fn new(n: usize, k: usize, independent: &Independent, repick_below: f64) -> Self {
        let mut me = Self {
            auto: *independent == Independent::Auto,
            repick_below,
            k,
            ind: Vec::with_capacity(k),
            dep: Vec::with_capacity(2 * n),
            is_ind: vec![false; 2 * n],
            pos: vec![0; 2 * n],
            history: Repicks::new(k),
            rcond_at_pick: f64::INFINITY,
            picker: Picker::default(),
            picked: Vec::with_capacity(k),
        };
        if let Independent::Fixed(list) = independent {
            me.install(list);
            me.history.set_initial(list);
        }
        me
    }

    /// Whether a choice is in place.
    pub fn is_made(&self) -> bool {
        !self.ind.is_empty()
    }

    /// The initial automatic choice at positions `q`.
    pub fn pick(&mut self, q: &[Vec2], edges: &[(usize, usize)]) {
        self.picker.pick(q, edges, self.k, &mut self.picked);
        let ind = std::mem::take(&mut self.picked);
        self.install(&ind);
        self.history.set_initial(&ind);
        self.picked = ind;
    }

    /// After a factorization with estimated rcond `rcond`: whether to re-pick now (automatic
    /// choice, re-picks allowed, at a step start, and rcond below both `repick_below` and half
    /// its value after the last pick). The first call records the rcond after the first pick.
    pub fn wants_repick(&mut self, rcond: f64, step_start: bool, may_repick: bool) -> bool {
        if self.rcond_at_pick.is_infinite() {
            self.rcond_at_pick = rcond;
        }
        let repick_at = self.repick_below.min(REPICK_DROP * self.rcond_at_pick);
        self.auto && may_repick && step_start && rcond < repick_at
    }

    /// Picks again at `q`; installs the pick and returns true if it differs from the current
    /// choice. Picking allocates nothing; installing a new choice is once per re-pick.
    pub fn repick(&mut self, q: &[Vec2], edges: &[(usize, usize)]) -> bool {
        self.picker.pick(q, edges, self.k, &mut self.picked);
        if self.picked == self.ind {
            return false;
        }
        let ind = std::mem::take(&mut self.picked);
        self.install(&ind);
        self.picked = ind;
        true
    }

    /// Records the re-pick just installed at time `t` (rcond before and after it).
    pub fn record_repick(&mut self, t: f64, before: f64, after: f64) {
        self.rcond_at_pick = after;
        self.history.push(t, before, after, &self.ind);
    }

    /// The initial choice and every re-pick so far.
    pub fn history(&self) -> &Repicks {
        &self.history
    }

    /// Installs the index maps of the choice `ind`.
    fn install(&mut self, ind: &[usize]) {
        self.ind.clear();
        self.ind.extend_from_slice(ind);
        self.is_ind.fill(false);
        for &c in ind {
            self.is_ind[c] = true;
        }
        self.dep.clear();
        let is_ind = &self.is_ind;
        self.dep.extend((0..is_ind.len()).filter(|&c| !is_ind[c]));
        for (i, &c) in self.ind.iter().enumerate() {
            self.pos[c] = i;
        }
        for (i, &c) in self.dep.iter().enumerate() {
            self.pos[c] = i;
        }
    }
}

/// Picks independent coordinates; keeps its scratch so that picking again allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct Picker {
    jac: Vec<f64>,
    norm2: Vec<f64>,
    dep: Vec<bool>,
}

impl Picker {
    /// Writes the `k = 2n − m` independent coordinates (indices into `(x₁, y₁, x₂, …)`) at
    /// positions `q` into `out`, sorted ascending.
    pub fn pick(&mut self, q: &[Vec2], edges: &[(usize, usize)], k: usize, out: &mut Vec<usize>) {
        out.clear();
        if k == 3 {
            out.extend_from_slice(&pick_rigid(q));
        } else {
            self.pick_qr(q, edges, out);
        }
        out.sort_unstable();
    }

    /// Column-pivoted (modified Gram–Schmidt) QR of `J`: the `m` pivot columns are dependent.
    fn pick_qr(&mut self, q: &[Vec2], edges: &[(usize, usize)], out: &mut Vec<usize>) {
        let (m, cols) = (edges.len(), 2 * q.len());
        // Column-major: column c is jac[c * m..(c + 1) * m].
        let jac = &mut self.jac;
        jac.clear();
        jac.resize(m * cols, 0.0);
        for (a, &(i, j)) in edges.iter().enumerate() {
            let d = (q[i] - q[j]) * 2.0;
            jac[(2 * i) * m + a] = d.x;
            jac[(2 * i + 1) * m + a] = d.y;
            jac[(2 * j) * m + a] = -d.x;
            jac[(2 * j + 1) * m + a] = -d.y;
        }
        let (dep, norm2) = (&mut self.dep, &mut self.norm2);
        dep.clear();
        dep.resize(cols, false);
        norm2.clear();
        norm2.extend((0..cols).map(|c| jac[c * m..(c + 1) * m].iter().map(|v| v * v).sum::<f64>()));
        for _ in 0..m {
            let Some(p) = (0..cols).filter(|&c| !dep[c]).max_by(|&a, &b| norm2[a].total_cmp(&norm2[b]))
            else {
                break;
            };
            dep[p] = true;
            let s = norm2[p].sqrt();
            if s == 0.0 {
                continue;
            }
            let (lo, hi) = jac.split_at_mut(p * m);
            let (piv, hi) = hi.split_at_mut(m);
            piv.iter_mut().for_each(|v| *v /= s);
            let rest =
                lo.chunks_mut(m).enumerate().chain(hi.chunks_mut(m).enumerate().map(|(c, x)| (c + p + 1, x)));
            for (c, col) in rest {
                if dep[c] {
                    continue;
                }
                let dot: f64 = col.iter().zip(piv.iter()).map(|(a, b)| a * b).sum();
                col.iter_mut().zip(piv.iter()).for_each(|(a, b)| *a -= dot * b);
                norm2[c] = col.iter().map(|v| v * v).sum();
            }
        }
        out.extend((0..cols).filter(|&c| !dep[c]));
    }
}

/// Three coordinates of largest volume in the rigid-motion basis (greedy, O(n), no allocation).
fn pick_rigid(q: &[Vec2]) -> [usize; 3] {
    let n = q.len() as f64;
    let c = q.iter().fold(Vec2::zeros(), |a, p| a + p) / n;
    let rho = q.iter().map(|p| (p - c).norm_squared()).sum::<f64>().sqrt().max(f64::MIN_POSITIVE);
    let t = 1.0 / n.sqrt();
    let row = |coord: usize| -> [f64; 3] {
        let d = q[coord / 2] - c;
        if coord.is_multiple_of(2) {
            [t, 0.0, -d.y / rho]
        } else {
            [0.0, t, d.x / rho]
        }
    };
    let mut basis = [[0.0; 3]; 3];
    let mut chosen = [usize::MAX; 3];
    for step in 0..3 {
        let reduce = |coord: usize| {
            let mut r = row(coord);
            for b in &basis[..step] {
                let dot = r[0] * b[0] + r[1] * b[1] + r[2] * b[2];
                for a in 0..3 {
                    r[a] -= dot * b[a];
                }
            }
            r
        };
        let mut best = (0, -1.0);
        for coord in 0..2 * q.len() {
            if chosen[..step].contains(&coord) {
                continue;
            }
            let r = reduce(coord);
            let norm2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            if norm2 > best.1 {
                best = (coord, norm2);
            }
        }
        let (coord, norm2) = best;
        let r = reduce(coord);
        let s = norm2.sqrt().max(f64::MIN_POSITIVE);
        basis[step] = [r[0] / s, r[1] / s, r[2] / s];
        chosen[step] = coord;
    }
    chosen
}

/// Reverse Cuthill–McKee order of the robots in the constraint graph (a small-profile order for
/// the sparse factorization of `J_d`): `rank[r]` is robot `r`'s position.
pub fn rcm_rank(n: usize, edges: &[(usize, usize)]) -> Vec<usize> {
    let mut adj = vec![Vec::new(); n];
    for &(i, j) in edges {
        adj[i].push(j);
        adj[j].push(i);
    }
    for a in &mut adj {
        a.sort_by_key(|&r| (0, r));
    }
    let deg: Vec<usize> = adj.iter().map(Vec::len).collect();
    let mut order = Vec::with_capacity(n);
    let mut seen = vec![false; n];
    while order.len() < n {
        let start = (0..n).filter(|&r| !seen[r]).min_by_key(|&r| (deg[r], r)).expect("unvisited robot");
        seen[start] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let r = order[head];
            head += 1;
            let mut next: Vec<usize> = adj[r].iter().copied().filter(|&s| !seen[s]).collect();
            next.sort_by_key(|&s| (deg[s], s));
            next.dedup();
            for s in next {
                seen[s] = true;
                order.push(s);
            }
        }
    }
    let mut rank = vec![0; n];
    for (pos, &r) in order.iter().rev().enumerate() {
        rank[r] = pos;
    }
    rank
}

/// Capacity of [`Repicks`]: the first this many re-picks are kept in full, all are counted.
pub const REPICK_CAPACITY: usize = 64;

/// One change of the independent coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repick<'a> {
    /// Time of the step start at which it happened.
    pub t: f64,
    /// Estimated rcond of `J_d` under the old choice (0 if its factorization broke down).
    pub rcond_before: f64,
    /// Estimated rcond under the new choice.
    pub rcond_after: f64,
    /// The new independent coordinates.
    pub independent: &'a [usize],
}

/// The choices of a run: the initial one and every re-pick (fixed capacity, no allocation after
/// construction).
#[derive(Debug, Clone)]
pub struct Repicks {
    k: usize,
    initial: Vec<usize>,
    count: usize,
    t: Vec<f64>,
    rcond: Vec<(f64, f64)>,
    choices: Vec<usize>,
}

impl Repicks {
    pub(super) fn new(k: usize) -> Self {
        Self {
            k,
            initial: Vec::with_capacity(k),
            count: 0,
            t: Vec::with_capacity(REPICK_CAPACITY),
            rcond: Vec::with_capacity(REPICK_CAPACITY),
            choices: Vec::with_capacity(REPICK_CAPACITY * k),
        }
    }

    pub(super) fn set_initial(&mut self, ind: &[usize]) {
        self.initial.clear();
        self.initial.extend_from_slice(ind);
    }

    pub(super) fn push(&mut self, t: f64, before: f64, after: f64, ind: &[usize]) {
        self.count += 1;
        if self.t.len() < REPICK_CAPACITY {
            self.t.push(t);
            self.rcond.push((before, after));
            self.choices.extend_from_slice(ind);
        }
    }

    /// The first choice (empty before the first evaluation).
    pub fn initial(&self) -> &[usize] {
        &self.initial
    }

    /// How many re-picks happened (may exceed the number kept).
    pub fn count(&self) -> usize {
        self.count
    }

    /// The re-picks kept (the first [`REPICK_CAPACITY`]), in order.
    pub fn iter(&self) -> impl Iterator<Item = Repick<'_>> + '_ {
        (0..self.t.len()).map(move |e| Repick {
            t: self.t[e],
            rcond_before: self.rcond[e].0,
            rcond_after: self.rcond[e].1,
            independent: &self.choices[e * self.k..(e + 1) * self.k],
        })
    }
}
