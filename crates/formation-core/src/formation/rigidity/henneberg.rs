//! A minimally rigid constraint graph for a shape, by Henneberg type-I steps.
//!
//! Start from a triangle, then add one robot at a time with two bars to robots already placed.
//! Every step keeps the count `2n − 3` and Laman's condition, and it keeps infinitesimal
//! rigidity as long as the new robot is not on the line through its two anchors — so the result
//! is rigid at the shape itself, not only generically.
//!
//! Criterion. For a new robot `v` with anchors `a`, `b` let θ be the angle at `v` between the two
//! bars. The position of `v` given `a` and `b` is determined by the 2 × 2 matrix of the bars'
//! unit directions, whose determinant is sin θ: errors in the lengths move `v` by up to
//! 1/sin θ times as much. A pair is acceptable when sin θ ≥ sin 20° (θ between 20° and 160°),
//! and among acceptable pairs the cost `max(|va|, |vb|) / √(sin θ)` is smallest: short bars
//! first, a right angle preferred over a sharp one of the same length (on a unit grid a unit
//! pair at 90° costs 1, a unit-and-diagonal pair at 45° 1.68, any pair with a bar of 2 at least
//! 2, so no bar longer than the diagonal is chosen). The starting triangle minimizes the same
//! cost with its smallest angle.
//!
//! Order. Each robot keeps its best acceptable pair among the placed robots of its K = 10
//! nearest neighbours; the robot with the cheapest pair is placed next (a heap). When no robot
//! has an acceptable pair there (separate clusters, robots along a gentle arc), the unplaced
//! robot nearest to the placed set takes the best pair among all placed robots (the 32 nearest
//! with every other), even if its angle is below 20°; [`Henneberg::worst_sin`] tells how good
//! the worst step was.
//!
//! Cost: O(n²) for the neighbour lists and the distances to the placed set, O(n K² log n) for
//! the heap, and O(32 n) per fallback step.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::Vec2;

/// Smallest accepted sin θ at a new robot: θ ∈ [20°, 160°].
pub const SIN_MIN: f64 = 0.342_020_143_325_668_7;

/// Below this sin θ a triple counts as collinear and is never used.
pub const SIN_COLLINEAR: f64 = 1e-9;

const K: usize = 10;
const FALLBACK_NEAR: usize = 32;

/// Why a shape has no rigid constraint graph.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// A coordinate is NaN or infinite.
    #[error("the point of robot {robot} is not finite")]
    NonFinite {
        /// Robot index.
        robot: usize,
    },
    /// Two robots at one point (a constraint of length 0).
    #[error("robots {i} and {j} are at the same point")]
    Coincident {
        /// Robot index.
        i: usize,
        /// Robot index.
        j: usize,
    },
    /// Three or more robots on one line: no framework on them is infinitesimally rigid.
    #[error("all {n} robots lie on one line, where no set of distance constraints is rigid")]
    Collinear {
        /// Number of robots.
        n: usize,
    },
}

/// The chosen constraint graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Henneberg {
    /// `2n − 3` edges (n ≥ 2), each as (placed earlier, placed later) or the starting ones.
    pub edges: Vec<(usize, usize)>,
    /// Smallest sin θ over all steps (1 when there was no step with an angle).
    pub worst_sin: f64,
    /// The robot added at that step.
    pub worst_robot: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Choice {
    cost: f64,
    v: usize,
    a: usize,
    b: usize,
    sin: f64,
}

impl Eq for Choice {}

impl Ord for Choice {
    fn cmp(&self, o: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap, the cheapest must come first.
        o.cost.total_cmp(&self.cost).then_with(|| (o.v, o.a, o.b).cmp(&(self.v, self.a, self.b)))
    }
}

impl PartialOrd for Choice {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// sin θ at `v` and the cost of anchoring `v` to `a` and `b`.
fn pair(p: &[Vec2], v: usize, a: usize, b: usize) -> (f64, f64) {
    let (da, db) = (p[a] - p[v], p[b] - p[v]);
    let (la, lb) = (da.norm(), db.norm());
    let sin = (da.x * db.y - da.y * db.x).abs() / (la * lb);
    (sin, la.max(lb) / sin.sqrt())
}

/// Chooses `2n − 3` constraints that hold the shape `p` rigidly (see the module text).
pub fn henneberg(p: &[Vec2]) -> Result<Henneberg, ShapeError> {
    let n = p.len();
    if let Some(robot) = p.iter().position(|q| !(q.x.is_finite() && q.y.is_finite())) {
        return Err(ShapeError::NonFinite { robot });
    }
    let scale = p.iter().map(|q| (q - p[0]).norm()).fold(0.0, f64::max);
    for i in 0..n {
        for j in i + 1..n {
            if (p[i] - p[j]).norm() <= 1e-12 * scale || p[i] == p[j] {
                return Err(ShapeError::Coincident { i, j });
            }
        }
    }
    match n {
        0 | 1 => return Ok(Henneberg { edges: vec![], worst_sin: 1.0, worst_robot: None }),
        2 => return Ok(Henneberg { edges: vec![(0, 1)], worst_sin: 1.0, worst_robot: None }),
        _ => {}
    }
    // Collinear: every point within a relative 1e-9 of the line through p0 and the farthest one.
    let far = (0..n).max_by(|&i, &j| (p[i] - p[0]).norm().total_cmp(&(p[j] - p[0]).norm())).unwrap_or(0);
    let axis = (p[far] - p[0]) / scale;
    if p.iter().all(|q| {
        let d = (q - p[0]) / scale;
        (axis.x * d.y - axis.y * d.x).abs() <= SIN_COLLINEAR
    }) {
        return Err(ShapeError::Collinear { n });
    }
    // K nearest neighbours of every robot, and who has whom among them.
    let k = K.min(n - 1);
    let mut knn: Vec<Vec<usize>> = Vec::with_capacity(n);
    let mut others: Vec<(f64, usize)> = Vec::with_capacity(n);
    for v in 0..n {
        others.clear();
        others.extend((0..n).filter(|&u| u != v).map(|u| ((p[u] - p[v]).norm_squared(), u)));
        let cmp = |x: &(f64, usize), y: &(f64, usize)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
        if others.len() > k {
            others.select_nth_unstable_by(k - 1, cmp);
            others.truncate(k);
        }
        others.sort_by(cmp);
        knn.push(others.iter().map(|o| o.1).collect());
    }
    let mut rknn: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (v, list) in knn.iter().enumerate() {
        for &u in list {
            rknn[u].push(v);
        }
    }
    // Starting triangle: v with two of its neighbours, smallest angle of the three.
    let mut start: Option<(f64, usize, usize, usize)> = None;
    for v in 0..n {
        for (x, &a) in knn[v].iter().enumerate() {
            for &b in &knn[v][x + 1..] {
                let s = pair(p, v, a, b).0.min(pair(p, a, v, b).0).min(pair(p, b, v, a).0);
                if s < SIN_MIN {
                    continue;
                }
                let long = (p[a] - p[v]).norm().max((p[b] - p[v]).norm()).max((p[a] - p[b]).norm());
                let cost = long / s.sqrt();
                if start.is_none_or(|st| cost < st.0) {
                    start = Some((cost, v, a, b));
                }
            }
        }
    }
    let mut st = State {
        p,
        placed: vec![false; n],
        near: vec![f64::INFINITY; n],
        best: vec![f64::INFINITY; n],
        heap: BinaryHeap::new(),
        edges: Vec::with_capacity(2 * n - 3),
        worst_sin: 1.0,
        worst_robot: None,
        count: 0,
        knn: &knn,
        rknn: &rknn,
    };
    match start {
        Some((_, v, a, b)) => {
            st.edges.push((a, b));
            st.place(a);
            st.place(b);
            st.attach(Choice { cost: 0.0, v, a, b, sin: pair(p, v, a, b).0 });
        }
        None => {
            let (a, b) = (0..n)
                .map(|v| (v, knn[v][0]))
                .min_by(|x, y| (p[x.0] - p[x.1]).norm().total_cmp(&(p[y.0] - p[y.1]).norm()))
                .expect("n ≥ 3");
            st.edges.push((a, b));
            st.place(a);
            st.place(b);
        }
    }
    while st.count < n {
        let next = loop {
            match st.heap.pop() {
                Some(c) if st.placed[c.v] => continue,
                other => break other,
            }
        };
        let choice = match next {
            Some(c) => c,
            None => st.fallback().ok_or(ShapeError::Collinear { n })?,
        };
        st.attach(choice);
    }
    Ok(Henneberg { edges: st.edges, worst_sin: st.worst_sin, worst_robot: st.worst_robot })
}

struct State<'a> {
    p: &'a [Vec2],
    placed: Vec<bool>,
    /// Distance to the nearest placed robot.
    near: Vec<f64>,
    /// Cost of the best acceptable pair found for an unplaced robot.
    best: Vec<f64>,
    heap: BinaryHeap<Choice>,
    edges: Vec<(usize, usize)>,
    worst_sin: f64,
    worst_robot: Option<usize>,
    count: usize,
    knn: &'a [Vec<usize>],
    rknn: &'a [Vec<usize>],
}

impl State<'_> {
    fn attach(&mut self, c: Choice) {
        self.edges.push((c.a, c.v));
        self.edges.push((c.b, c.v));
        if c.sin < self.worst_sin {
            self.worst_sin = c.sin;
            self.worst_robot = Some(c.v);
        }
        self.place(c.v);
    }

    fn place(&mut self, w: usize) {
        self.placed[w] = true;
        self.count += 1;
        let p = self.p;
        for (v, d) in self.near.iter_mut().enumerate() {
            *d = d.min((p[v] - p[w]).norm());
        }
        // Robots that have w among their neighbours may now anchor to w and another.
        for &v in &self.rknn[w] {
            if self.placed[v] {
                continue;
            }
            for &u in &self.knn[v] {
                if u == w || !self.placed[u] {
                    continue;
                }
                let (sin, cost) = pair(p, v, w, u);
                if sin >= SIN_MIN && cost < self.best[v] {
                    self.best[v] = cost;
                    self.heap.push(Choice { cost, v, a: u.min(w), b: u.max(w), sin });
                }
            }
        }
    }

    /// The unplaced robot nearest to the placed ones with the best pair among all placed robots.
    fn fallback(&self) -> Option<Choice> {
        let p = self.p;
        let mut order: Vec<usize> = (0..p.len()).filter(|&v| !self.placed[v]).collect();
        order.sort_by(|&x, &y| self.near[x].total_cmp(&self.near[y]).then(x.cmp(&y)));
        let mut placed: Vec<(f64, usize)> = Vec::new();
        for v in order {
            placed.clear();
            placed.extend((0..p.len()).filter(|&u| self.placed[u]).map(|u| ((p[u] - p[v]).norm(), u)));
            placed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut good: Option<Choice> = None;
            let mut widest: Option<Choice> = None;
            for x in 0..placed.len().min(FALLBACK_NEAR) {
                for y in x + 1..placed.len() {
                    let (a, b) = (placed[x].1, placed[y].1);
                    let (sin, cost) = pair(p, v, a, b);
                    let c = Choice { cost, v, a: a.min(b), b: a.max(b), sin };
                    if sin >= SIN_MIN && good.is_none_or(|g| cost < g.cost) {
                        good = Some(c);
                    }
                    if sin > SIN_COLLINEAR && widest.is_none_or(|w| sin > w.sin) {
                        widest = Some(c);
                    }
                }
            }
            if let Some(c) = good.or(widest) {
                return Some(c);
            }
        }
        None
    }
}
