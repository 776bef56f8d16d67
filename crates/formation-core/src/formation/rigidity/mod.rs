//! Rigidity of a formation's constraint graph in the plane.
//!
//! - [`analyze`]: the combinatorial verdict by the (2,3) pebble game (Laman's theorem, exact for
//!   generic positions): which edges are independent and which redundant (and what already
//!   holds a redundant edge's ends), how many degrees of freedom are missing beyond rigid motion,
//!   and concrete edges that would complete rigidity; with positions also the rank of the
//!   rigidity matrix there, which sees special positions (collinear robots) Laman cannot.
//! - [`henneberg`]: a minimally rigid graph (2n − 3 edges) for a shape.
//!
//! Everything is O(n²) in the number of robots n (and linear in the number of edges beyond
//! that), except the rigidity matrix's rank, which is factored up to [`MAX_ROBOTS`] robots.

mod henneberg;
mod matrix;
mod pebble;

use std::fmt;

pub use henneberg::{henneberg, Henneberg, ShapeError, SIN_COLLINEAR, SIN_MIN};
pub use matrix::{rigidity_rank, Infinitesimal, MAX_ROBOTS, RANK_TOL};
use pebble::PebbleGame;

use super::constraints::check_endpoints;
use super::FormationError;
use crate::Vec2;

/// An edge list that cannot be analyzed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigidityError {
    /// An edge names a robot that does not exist, or joins one to itself.
    #[error(transparent)]
    Edge(#[from] FormationError),
    /// Positions of the wrong length.
    #[error("{got} positions for {n} robots")]
    Positions {
        /// Positions given.
        got: usize,
        /// Robots.
        n: usize,
    },
}

/// An edge the pebble game could not insert.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Redundant {
    /// Its index in the edge list.
    pub edge: usize,
    /// The earlier independent edges of the rigid component that already held both its ends
    /// (sorted). A repeated pair is held by its first occurrence.
    pub held_by: Vec<usize>,
}

/// The overall answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Minimally rigid: 2n − 3 independent edges and no others.
    Rigid,
    /// Rigid, with edges beyond the 2n − 3 needed.
    RigidWithRedundant {
        /// Number of redundant edges.
        redundant: usize,
    },
    /// Independent edges only, but too few: `dof` degrees of freedom beyond rigid motion.
    Flexible {
        /// Missing independent edges.
        dof: usize,
    },
    /// Some edges are redundant while elsewhere some are missing (the count m = 2n − 3 alone
    /// can hide this).
    FlexibleWithRedundant {
        /// Missing independent edges.
        dof: usize,
        /// Number of redundant edges.
        redundant: usize,
    },
}

/// The rigidity of one edge list.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidityReport {
    /// Robots.
    pub n: usize,
    /// The edges analyzed, as given.
    pub edges: Vec<(usize, usize)>,
    /// Indices of the independent edges.
    pub independent: Vec<usize>,
    /// The redundant edges, in order.
    pub redundant: Vec<Redundant>,
    /// `2n − 3 −` number of independent edges (0 for n < 2).
    pub missing_dof: usize,
    /// Edges that would complete rigidity (`missing_dof` of them), shortest first when
    /// positions were given.
    pub suggested: Vec<(usize, usize)>,
    /// Rank of the rigidity matrix at the positions (None without positions or above
    /// [`MAX_ROBOTS`]).
    pub infinitesimal: Option<Infinitesimal>,
}

impl RigidityReport {
    /// The combinatorial verdict.
    pub fn verdict(&self) -> Verdict {
        match (self.missing_dof, self.redundant.len()) {
            (0, 0) => Verdict::Rigid,
            (0, redundant) => Verdict::RigidWithRedundant { redundant },
            (dof, 0) => Verdict::Flexible { dof },
            (dof, redundant) => Verdict::FlexibleWithRedundant { dof, redundant },
        }
    }

    /// Rigid in the generic (Laman) sense.
    pub fn is_rigid(&self) -> bool {
        self.missing_dof == 0
    }

    /// Rigid at the positions given: generically rigid and the rigidity matrix of full rank
    /// (None when the rank was not computed).
    pub fn is_infinitesimally_rigid(&self) -> Option<bool> {
        self.infinitesimal.map(|i| i.is_rigid())
    }

    /// The report with robots called by their names.
    pub fn named<'a>(&'a self, names: &'a [String]) -> Named<'a> {
        Named { report: self, names }
    }
}

/// [`RigidityReport`] displayed with robot names.
pub struct Named<'a> {
    report: &'a RigidityReport,
    names: &'a [String],
}

/// "0, 1, 2, 4" written as "0–2, 4"; past 12 runs the rest is counted: "0–2, 4, …, 90 (57 edges)".
pub fn edge_ranges(list: &[usize]) -> String {
    let mut out = Vec::new();
    let mut k = 0;
    while k < list.len() {
        let mut e = k;
        while e + 1 < list.len() && list[e + 1] == list[e] + 1 {
            e += 1;
        }
        out.push(match e - k {
            0 => list[k].to_string(),
            1 => format!("{}, {}", list[k], list[e]),
            _ => format!("{}–{}", list[k], list[e]),
        });
        k = e + 1;
    }
    const RUNS: usize = 12;
    if out.len() > RUNS {
        let last = out.pop().unwrap_or_default();
        out.truncate(RUNS - 1);
        return format!("{}, …, {last} ({} edges)", out.join(", "), list.len());
    }
    out.join(", ")
}

fn write_report(
    f: &mut fmt::Formatter<'_>,
    r: &RigidityReport,
    name: &dyn Fn(usize) -> String,
) -> fmt::Result {
    let full = (2 * r.n).saturating_sub(3);
    let pair = |(i, j): (usize, usize)| format!("{}–{}", name(i), name(j));
    match r.verdict() {
        Verdict::Rigid => write!(f, "rigid: {} independent edges = 2n − 3 for n = {}", r.independent.len(), r.n)?,
        Verdict::RigidWithRedundant { redundant } => write!(
            f,
            "rigid with {redundant} redundant edge{}: {} edges, {} independent = 2n − 3 for n = {}",
            if redundant == 1 { "" } else { "s" },
            r.edges.len(),
            r.independent.len(),
            r.n
        )?,
        Verdict::Flexible { dof } => write!(
            f,
            "flexible: {dof} degree{} of freedom beyond rigid motion ({} independent edges, 2n − 3 = {full})",
            if dof == 1 { "" } else { "s" },
            r.independent.len()
        )?,
        Verdict::FlexibleWithRedundant { dof, redundant } => write!(
            f,
            "flexible with {redundant} redundant edge{}: {dof} degree{} of freedom beyond rigid motion ({} edges, {} independent, 2n − 3 = {full})",
            if redundant == 1 { "" } else { "s" },
            if dof == 1 { "" } else { "s" },
            r.edges.len(),
            r.independent.len()
        )?,
    }
    for red in &r.redundant {
        let (i, j) = r.edges[red.edge];
        write!(f, "\n  edge {} ({}) is redundant", red.edge, pair((i, j)))?;
        if !red.held_by.is_empty() {
            write!(
                f,
                ": {} and {} are already held rigidly by edge{} {}",
                name(i),
                name(j),
                if red.held_by.len() == 1 { "" } else { "s" },
                edge_ranges(&red.held_by)
            )?;
        }
    }
    if !r.suggested.is_empty() {
        let list: Vec<String> = r.suggested.iter().map(|&e| pair(e)).collect();
        write!(f, "\n  adding {} would make it rigid", list.join(", "))?;
    }
    match r.infinitesimal {
        Some(i) if i.is_rigid() => write!(
            f,
            "\n  at the positions: rigidity matrix rank {} = 2n − 3 (infinitesimally rigid; pivot ratio {:.1e})",
            i.rank, i.pivot_ratio
        )?,
        Some(i) if i.rank >= r.independent.len() => write!(
            f,
            "\n  at the positions: rigidity matrix rank {} = the number of independent edges (no special position)",
            i.rank
        )?,
        Some(i) => write!(
            f,
            "\n  at the positions: rigidity matrix rank {} < {} independent edges: {}robots in a special position \
             (e.g. three on a line){}",
            i.rank,
            r.independent.len(),
            if r.is_rigid() { "not infinitesimally rigid, " } else { "" },
            if r.is_rigid() { ", although the graph is Laman-rigid" } else { "" }
        )?,
        None => {}
    }
    Ok(())
}

impl fmt::Display for RigidityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_report(f, self, &|i| i.to_string())
    }
}

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = self.names;
        write_report(f, self.report, &|i| names.get(i).cloned().unwrap_or_else(|| i.to_string()))
    }
}

/// Analyzes `edges` on `n` robots; with `positions`, suggestions go shortest first and the
/// rigidity matrix is factored there (n ≤ [`MAX_ROBOTS`]).
pub fn analyze(
    n: usize,
    edges: &[(usize, usize)],
    positions: Option<&[Vec2]>,
) -> Result<RigidityReport, RigidityError> {
    for (k, &(i, j)) in edges.iter().enumerate() {
        check_endpoints(k, i, j, n)?;
    }
    if let Some(p) = positions {
        if p.len() != n {
            return Err(RigidityError::Positions { got: p.len(), n });
        }
    }
    let mut game = PebbleGame::new(n);
    let mut independent = Vec::new();
    let mut redundant = Vec::new();
    for (k, &(i, j)) in edges.iter().enumerate() {
        match game.insert(i, j, k) {
            Ok(()) => independent.push(k),
            Err(c) => {
                let mut held_by = c.map(|c| game.component_edges(c).to_vec()).unwrap_or_default();
                held_by.sort_unstable();
                redundant.push(Redundant { edge: k, held_by });
            }
        }
    }
    let full = (2 * n).saturating_sub(3);
    let missing_dof = full - game.independent();
    let suggested = complete(&mut game, n, missing_dof, positions);
    let infinitesimal = positions.and_then(|p| rigidity_rank(p, edges));
    Ok(RigidityReport {
        n,
        edges: edges.to_vec(),
        independent,
        redundant,
        missing_dof,
        suggested,
        infinitesimal,
    })
}

/// Greedy completion: candidate pairs shortest first (index order without positions), each
/// kept if the pebble game inserts it, until none is missing.
fn complete(game: &mut PebbleGame, n: usize, mut missing: usize, p: Option<&[Vec2]>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    if missing == 0 {
        return out;
    }
    let try_pair = |game: &mut PebbleGame, i: usize, j: usize, out: &mut Vec<(usize, usize)>| {
        let ok = game.insert(i, j, usize::MAX).is_ok();
        if ok {
            out.push((i, j));
        }
        ok
    };
    match p {
        Some(p) => {
            let mut pairs: Vec<(f64, u32, u32)> = Vec::with_capacity(n * (n - 1) / 2);
            for i in 0..n {
                for j in i + 1..n {
                    let d2 = (p[i] - p[j]).norm_squared();
                    if d2 > 0.0 {
                        pairs.push((d2, i as u32, j as u32));
                    }
                }
            }
            pairs.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
            for &(_, i, j) in &pairs {
                if try_pair(game, i as usize, j as usize, &mut out) {
                    missing -= 1;
                    if missing == 0 {
                        break;
                    }
                }
            }
        }
        None => {
            'all: for i in 0..n {
                for j in i + 1..n {
                    if try_pair(game, i, j, &mut out) {
                        missing -= 1;
                        if missing == 0 {
                            break 'all;
                        }
                    }
                }
            }
        }
    }
    out
}
