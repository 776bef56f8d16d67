//! Contour lines of a scalar field: marching squares on a grid, segments joined into polylines.

use std::collections::HashMap;

use super::axis::Span;
use super::clip::{Pt, ViewBox};
use super::color::{contour_color, Rgb};

/// One level of a field's contour lines.
#[derive(Debug, Clone, PartialEq)]
pub struct ContourLevel {
    /// The field's value on the lines.
    pub level: f64,
    /// The colour the workspace figure draws them in.
    pub color: Rgb,
    /// Polylines in plot coordinates (closed ones end where they start).
    pub lines: Vec<Vec<(f64, f64)>>,
}

/// The contour lines of `f` over the box `x × y` as the workspace figure draws them: about
/// `levels` levels at quantiles of the values, from a grid of `nodes` nodes along the longer
/// side.
pub fn contour_lines(
    f: &dyn Fn(f64, f64) -> f64,
    x: [f64; 2],
    y: [f64; 2],
    nodes: usize,
    levels: usize,
) -> Vec<ContourLevel> {
    let view =
        ViewBox { x: Span::sanitize(x[0], x[1], (-1.0, 1.0)), y: Span::sanitize(y[0], y[1], (-1.0, 1.0)) };
    let grid = Grid::sample_view(f, view, nodes as f64);
    let values = grid.quantile_levels(levels);
    let n = values.len();
    values
        .iter()
        .enumerate()
        .map(|(k, &level)| ContourLevel {
            level,
            color: contour_color(k as f64 / (n.max(2) - 1) as f64),
            lines: grid.contour(level),
        })
        .collect()
}

/// Samples of `f` on an `nx × ny` grid of nodes spanning the box (row-major, x fastest).
pub(crate) struct Grid {
    nx: usize,
    ny: usize,
    b: ViewBox,
    z: Vec<f64>,
}

impl Grid {
    pub fn sample(f: &dyn Fn(f64, f64) -> f64, b: ViewBox, nx: usize, ny: usize) -> Grid {
        let (nx, ny) = (nx.max(2), ny.max(2));
        let mut z = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = node(&b, nx, ny, i, j);
                z.push(f(x, y));
            }
        }
        Grid { nx, ny, b, z }
    }

    /// Samples over `view` with `nodes` nodes along its longer side (and proportionally fewer
    /// along the shorter one).
    pub fn sample_view(f: &dyn Fn(f64, f64) -> f64, view: ViewBox, nodes: f64) -> Grid {
        let longer = view.x.len().max(view.y.len());
        let nx = (nodes * view.x.len() / longer).round().clamp(2.0, nodes) as usize;
        let ny = (nodes * view.y.len() / longer).round().clamp(2.0, nodes) as usize;
        Grid::sample(f, view, nx, ny)
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.z[j * self.nx + i]
    }

    /// `n` levels at the quantiles (k + ½)/n of the finite samples, so that they spread over
    /// the area whatever the field's scale (a navigation function bunched near 1, a quadratic
    /// well growing without bound); duplicates and the extremes are dropped.
    pub fn quantile_levels(&self, n: usize) -> Vec<f64> {
        let mut v: Vec<f64> = self.z.iter().copied().filter(|z| z.is_finite()).collect();
        if v.len() < 2 || n == 0 {
            return vec![];
        }
        v.sort_by(f64::total_cmp);
        let (min, max) = (v[0], v[v.len() - 1]);
        let tol = (max - min) * 1e-9;
        if max - min <= 0.0 || !tol.is_finite() {
            return vec![];
        }
        let mut levels: Vec<f64> = Vec::with_capacity(n);
        for k in 0..n {
            let q = (k as f64 + 0.5) / n as f64;
            let l = v[((q * v.len() as f64) as usize).min(v.len() - 1)];
            if l > min + tol && l < max - tol && levels.last().is_none_or(|&p| l > p + tol) {
                levels.push(l);
            }
        }
        levels
    }

    /// The contour lines at `level`, as polylines in plot coordinates.
    pub fn contour(&self, level: f64) -> Vec<Vec<Pt>> {
        // An edge crossing is named by the edge: (i, j, 0) from node (i, j) to (i+1, j),
        // (i, j, 1) from (i, j) to (i, j+1).
        type Edge = (usize, usize, u8);
        let mut segs: Vec<[Edge; 2]> = vec![];
        for j in 0..self.ny - 1 {
            for i in 0..self.nx - 1 {
                let c = [self.at(i, j), self.at(i + 1, j), self.at(i + 1, j + 1), self.at(i, j + 1)];
                if c.iter().any(|v| !v.is_finite()) {
                    continue;
                }
                let bits = c.iter().enumerate().fold(0u8, |m, (k, &v)| m | (u8::from(v >= level) << k));
                // Edges of the cell: bottom, right, top, left.
                let (b, r, t, l) = ((i, j, 0), (i + 1, j, 1), (i, j + 1, 0), (i, j, 1));
                let centre_above = (c[0] + c[1] + c[2] + c[3]) / 4.0 >= level;
                match bits {
                    0 | 15 => {}
                    1 | 14 => segs.push([l, b]),
                    2 | 13 => segs.push([b, r]),
                    3 | 12 => segs.push([l, r]),
                    4 | 11 => segs.push([r, t]),
                    6 | 9 => segs.push([b, t]),
                    7 | 8 => segs.push([l, t]),
                    5 => {
                        if centre_above {
                            segs.extend([[l, t], [b, r]]);
                        } else {
                            segs.extend([[l, b], [r, t]]);
                        }
                    }
                    10 => {
                        if centre_above {
                            segs.extend([[l, b], [r, t]]);
                        } else {
                            segs.extend([[l, t], [b, r]]);
                        }
                    }
                    _ => {}
                }
            }
        }
        let point = |(i, j, d): Edge| -> Pt {
            let (i2, j2) = if d == 0 { (i + 1, j) } else { (i, j + 1) };
            let (a, b) = (self.at(i, j), self.at(i2, j2));
            let t = ((level - a) / (b - a)).clamp(0.0, 1.0);
            let t = if t.is_finite() { t } else { 0.5 };
            let p = node(&self.b, self.nx, self.ny, i, j);
            let q = node(&self.b, self.nx, self.ny, i2, j2);
            (p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1))
        };
        join(&segs).into_iter().map(|chain| chain.into_iter().map(point).collect()).collect()
    }
}

fn node(b: &ViewBox, nx: usize, ny: usize, i: usize, j: usize) -> Pt {
    (b.x.lo + b.x.len() * i as f64 / (nx - 1) as f64, b.y.lo + b.y.len() * j as f64 / (ny - 1) as f64)
}

/// Chains segments that share an endpoint into polylines (closed loops end where they start).
fn join<K: Copy + Eq + std::hash::Hash>(segs: &[[K; 2]]) -> Vec<Vec<K>> {
    let mut at: HashMap<K, Vec<usize>> = HashMap::with_capacity(segs.len() * 2);
    for (s, seg) in segs.iter().enumerate() {
        for &e in seg {
            at.entry(e).or_default().push(s);
        }
    }
    let mut used = vec![false; segs.len()];
    let next = |e: K, used: &[bool]| at.get(&e).and_then(|v| v.iter().copied().find(|&s| !used[s]));
    let mut chains = vec![];
    for s0 in 0..segs.len() {
        if used[s0] {
            continue;
        }
        used[s0] = true;
        let mut chain = std::collections::VecDeque::from([segs[s0][0], segs[s0][1]]);
        // Forward from the end, then backward from the start.
        for forward in [true, false] {
            loop {
                let end = if forward { chain[chain.len() - 1] } else { chain[0] };
                let Some(s) = next(end, &used) else { break };
                used[s] = true;
                let other = if segs[s][0] == end { segs[s][1] } else { segs[s][0] };
                if forward {
                    chain.push_back(other);
                } else {
                    chain.push_front(other);
                }
            }
        }
        chains.push(chain.into_iter().collect());
    }
    chains
}

#[cfg(test)]
mod tests {
    use super::super::axis::Span;
    use super::*;

    #[test]
    fn circles_of_a_quadratic_well() {
        let b = ViewBox { x: Span { lo: -2.0, hi: 2.0 }, y: Span { lo: -2.0, hi: 2.0 } };
        let g = Grid::sample(&|x, y| x * x + y * y, b, 81, 81);
        let lines = g.contour(1.0);
        assert_eq!(lines.len(), 1, "one closed curve");
        let l = &lines[0];
        assert_eq!(l.first(), l.last());
        assert!(l.iter().all(|&(x, y)| ((x * x + y * y).sqrt() - 1.0).abs() < 0.01));
        let levels = g.quantile_levels(15);
        assert!(levels.len() >= 12 && levels.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn flat_and_nan_fields_give_nothing() {
        let b = ViewBox { x: Span { lo: 0.0, hi: 1.0 }, y: Span { lo: 0.0, hi: 1.0 } };
        assert!(Grid::sample(&|_, _| 3.0, b, 10, 10).quantile_levels(15).is_empty());
        assert!(Grid::sample(&|_, _| f64::NAN, b, 10, 10).quantile_levels(15).is_empty());
        let half = Grid::sample(&|x, _| if x < 0.5 { f64::INFINITY } else { x }, b, 10, 10);
        for l in half.quantile_levels(15) {
            assert!(half.contour(l).iter().flatten().all(|p| p.0 >= 0.5));
        }
    }
}
