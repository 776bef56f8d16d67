//! The critical points of a navigation function (4.17), found by computation instead of by eye
//! (the thesis's §4.6 GUI tuned κ until the contour plot showed no spurious minimum).
//!
//! Seeds on a grid over the workspace disc and on rings around every obstacle and the target
//! are refined by Newton's method on ∇φ with the analytic Hessian ∇²φ, damped by a trust region
//! (a step never goes further than half the clearance, so iterates stay in the free space) and
//! a backtracking line search on ‖∇φ‖. A seed counts as converged when the full Newton step is
//! shorter than `step_tolerance · r_0`: that is scale-free, which matters because ∇φ itself
//! spans many orders of magnitude (≈1e-19 on the plateau of chapter 5 case 3 at κ = 10, where
//! an absolute gradient tolerance would accept every point). Converged points are merged by
//! distance and classified by the eigenvalues of ∇²φ.
//!
//! Check of completeness: ∇φ points out of the free space F on its whole boundary (φ = 1 there,
//! < 1 inside), so by Poincaré–Hopf the indices of the critical points add up to the Euler
//! characteristic of F, a disc with M holes: #minima − #saddles + #maxima = 1 − M. When the
//! first pass misses that sum, [`critical_points`] retries with finer seeds.

use super::{FieldError, NavigationFunction, Potential};
use crate::{Mat2, Vec2};

/// What a critical point is, from the signs of the Hessian's eigenvalues.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CriticalKind {
    /// Both eigenvalues > 0: a local minimum (index +1).
    Minimum,
    /// One eigenvalue of each sign (index −1). Rimon–Koditschek: at least one per obstacle.
    Saddle,
    /// Both eigenvalues < 0: a local maximum (index +1).
    Maximum,
    /// An eigenvalue indistinguishable from 0 at the rounding level of ∇²φ: φ is not Morse here.
    Degenerate,
}

impl CriticalKind {
    /// "minimum", "saddle", "maximum" or "degenerate".
    pub fn name(self) -> &'static str {
        match self {
            CriticalKind::Minimum => "minimum",
            CriticalKind::Saddle => "saddle",
            CriticalKind::Maximum => "maximum",
            CriticalKind::Degenerate => "degenerate",
        }
    }

    /// Poincaré–Hopf index: +1 for extrema, −1 for saddles, None if degenerate.
    pub fn index(self) -> Option<i64> {
        match self {
            CriticalKind::Minimum | CriticalKind::Maximum => Some(1),
            CriticalKind::Saddle => Some(-1),
            CriticalKind::Degenerate => None,
        }
    }
}

/// A point of the free space where ∇φ = 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CriticalPoint {
    /// Where.
    pub position: Vec2,
    /// φ there.
    pub value: f64,
    /// ‖∇φ‖ there (tiny: ∇φ spans many orders of magnitude, so compare with `step`).
    pub gradient_norm: f64,
    /// Length of the last Newton step: an estimate of the distance to the exact point.
    pub step: f64,
    /// Eigenvalues of ∇²φ, ascending.
    pub eigenvalues: [f64; 2],
    /// Classification from the eigenvalues' signs.
    pub kind: CriticalKind,
    /// Distance to the nearest obstacle or workspace circle (> 0).
    pub clearance: f64,
    /// Whether this is the target q_tar (the minimum a navigation function must have).
    pub is_target: bool,
}

impl CriticalPoint {
    /// A minimum that is not the target: what makes φ fail Definition 1 (2).
    pub fn is_spurious_minimum(&self) -> bool {
        self.kind == CriticalKind::Minimum && !self.is_target
    }
}

/// How [`critical_points`] searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalOptions {
    /// Seeds per side of the grid over the workspace's bounding square (cell centres inside
    /// the free space and at least a quarter cell from its boundary are used).
    pub grid: usize,
    /// Seeds per ring; rings at 1.05, 1.2, 1.5, 2 and 3 radii around every obstacle and at
    /// 0.05, 0.2 and 0.5 obstacle radii around the target.
    pub ring: usize,
    /// Newton iterations per seed.
    pub max_iterations: usize,
    /// Converged when the full Newton step is shorter than this times r_0.
    pub step_tolerance: f64,
    /// Points closer than this times r_0 are one point.
    pub merge_distance: f64,
    /// An eigenvalue is 0 when its modulus is below this times the rounding scale of ∇²φ (the
    /// size of the terms it is summed from).
    pub degenerate_tolerance: f64,
    /// Passes with doubled seed densities while the index sum misses 1 − M (0: none).
    pub retries: usize,
}

impl Default for CriticalOptions {
    /// 48 × 48 grid, 24 seeds per ring, 100 iterations, step 1e-10 r_0, merge 1e-6 r_0,
    /// degenerate below 1e-9 of the Hessian's scale, 2 retries.
    fn default() -> Self {
        Self {
            grid: 48,
            ring: 24,
            max_iterations: 100,
            step_tolerance: 1e-10,
            merge_distance: 1e-6,
            degenerate_tolerance: 1e-9,
            retries: 2,
        }
    }
}

/// Every critical point of `nf` in its free space that the search finds, sorted by φ (the
/// target, φ = 0, first). Deterministic; no allocation beyond the result and the seed list.
pub fn critical_points(nf: &NavigationFunction, opts: &CriticalOptions) -> Vec<CriticalPoint> {
    let mut o = *opts;
    let mut points = search(nf, &o);
    for _ in 0..opts.retries {
        if index_sum(&points) == Some(euler_characteristic(nf)) {
            break;
        }
        o.grid = o.grid.saturating_mul(2);
        o.ring = o.ring.saturating_mul(2);
        points = search(nf, &o);
    }
    points
}

/// Euler characteristic of the free space (4.9), a disc with M holes: 1 − M.
pub fn euler_characteristic(nf: &NavigationFunction) -> i64 {
    1 - nf.obstacle_count() as i64
}

/// Σ indices of `points` (#min − #saddle + #max); None if one is degenerate. A complete list
/// of a Morse φ gives [`euler_characteristic`].
pub fn index_sum(points: &[CriticalPoint]) -> Option<i64> {
    points.iter().map(|p| p.kind.index()).sum()
}

/// One search pass with the given densities.
fn search(nf: &NavigationFunction, opts: &CriticalOptions) -> Vec<CriticalPoint> {
    let r0 = nf.workspace_radius();
    let merge = opts.merge_distance * r0;
    let mut found: Vec<CriticalPoint> = Vec::new();
    for seed in seeds(nf, opts) {
        let Some(p) = refine(nf, seed, opts) else { continue };
        if found.iter().all(|f| (f.position - p.position).norm() > merge) {
            found.push(p);
        }
    }
    found.sort_by(|a, b| {
        a.value
            .total_cmp(&b.value)
            .then(a.position.x.total_cmp(&b.position.x))
            .then(a.position.y.total_cmp(&b.position.y))
    });
    found
}

/// The seeds: the target, rings around the target and the obstacles, and the grid.
fn seeds(nf: &NavigationFunction, opts: &CriticalOptions) -> Vec<Vec2> {
    let (c, r0) = (nf.workspace_center(), nf.workspace_radius());
    let target = nf.target();
    let mut out = vec![target];
    let ring = opts.ring.max(3);
    let add_ring = |out: &mut Vec<Vec2>, centre: Vec2, radius: f64| {
        for k in 0..ring {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / ring as f64;
            let q = centre + Vec2::new(a.cos(), a.sin()) * radius;
            if nf.clearance(q) > 0.0 {
                out.push(q);
            }
        }
    };
    let r_min = nf.obstacles().iter().map(|o| o.1).fold(r0 * 0.05, f64::min);
    for f in [0.05, 0.2, 0.5] {
        add_ring(&mut out, target, f * r_min);
    }
    for &(centre, radius) in nf.obstacles() {
        for f in [1.05, 1.2, 1.5, 2.0, 3.0] {
            add_ring(&mut out, centre, f * radius);
        }
    }
    let n = opts.grid.max(2);
    let h = 2.0 * r0 / n as f64;
    for j in 0..n {
        for i in 0..n {
            let q = c + Vec2::new(-r0 + h * (i as f64 + 0.5), -r0 + h * (j as f64 + 0.5));
            if nf.clearance(q) > 0.25 * h {
                out.push(q);
            }
        }
    }
    out
}

/// Newton's method on ∇φ from `seed` (see the module documentation). Returns the classified
/// critical point it converges to, or None if the seed is not in the free space, the Hessian
/// becomes singular, the line search stalls or `max_iterations` run out.
pub fn refine(nf: &NavigationFunction, seed: Vec2, opts: &CriticalOptions) -> Option<CriticalPoint> {
    let r0 = nf.workspace_radius();
    let tol = opts.step_tolerance * r0;
    let mut q = seed;
    if !in_free_space(nf.clearance(q)) {
        return None;
    }
    let mut g = nf.gradient(q);
    for _ in 0..opts.max_iterations {
        let h = nf.hessian(q);
        let p = newton_step(&h, g)?;
        let len = p.norm();
        if len <= tol {
            let next = q + p;
            if nf.clearance(next) > 0.0 {
                q = next;
            }
            return Some(classify(nf, q, len, opts));
        }
        // Trust region: never further than half the clearance (nor a fifth of the workspace).
        let max = (0.5 * nf.clearance(q)).min(0.2 * r0);
        let p = if len > max { p * (max / len) } else { p };
        let gn = g.norm();
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..LINE_SEARCH_HALVINGS {
            let qn = q + p * t;
            if nf.clearance(qn) > 0.0 {
                let gq = nf.gradient(qn);
                if gq.norm() <= (1.0 - 1e-4 * t) * gn {
                    accepted = Some((qn, gq));
                    break;
                }
            }
            t *= 0.5;
        }
        (q, g) = accepted?;
    }
    None
}

/// Backtracking halvings of a Newton step before the seed is given up.
const LINE_SEARCH_HALVINGS: usize = 12;

/// −H⁻¹ g for a 2 × 2 H, None if H is singular or anything is not finite.
fn newton_step(h: &Mat2, g: Vec2) -> Option<Vec2> {
    let (a, b, c, d) = (h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]);
    let det = a * d - b * c;
    let p = Vec2::new(-(d * g.x - b * g.y) / det, -(-c * g.x + a * g.y) / det);
    (det != 0.0 && p.x.is_finite() && p.y.is_finite()).then_some(p)
}

/// Eigenvalues (ascending) of the symmetric part of a 2 × 2 matrix.
fn eigenvalues(h: &Mat2) -> [f64; 2] {
    let (a, b, c) = (h[(0, 0)], 0.5 * (h[(0, 1)] + h[(1, 0)]), h[(1, 1)]);
    let m = 0.5 * (a + c);
    let r = (0.5 * (a - c)).hypot(b);
    [m - r, m + r]
}

/// Classifies the converged point q.
fn classify(nf: &NavigationFunction, q: Vec2, step: f64, opts: &CriticalOptions) -> CriticalPoint {
    let h = nf.hessian(q);
    let eigenvalues = eigenvalues(&h);
    let zero = opts.degenerate_tolerance * hessian_scale(nf, q);
    let kind = match eigenvalues {
        [l, u] if l.abs() <= zero || u.abs() <= zero || !(l.is_finite() && u.is_finite()) => {
            CriticalKind::Degenerate
        }
        [l, _] if l > 0.0 => CriticalKind::Minimum,
        [_, u] if u < 0.0 => CriticalKind::Maximum,
        _ => CriticalKind::Saddle,
    };
    let target = nf.target();
    CriticalPoint {
        position: q,
        value: nf.value(q),
        gradient_norm: nf.gradient(q).norm(),
        step,
        eigenvalues,
        kind,
        clearance: nf.clearance(q),
        is_target: (q - target).norm() <= opts.merge_distance * nf.workspace_radius(),
    }
}

/// The size of the terms ∇²φ is summed from at a critical point, where
/// ∇²φ = D^(−1/κ−1) [2β I + 2 d ∇βᵀ − (2/κ) ∇β dᵀ − (γ/κ) ∇²β]: rounding errors are a few
/// ulps of this.
fn hessian_scale(nf: &NavigationFunction, q: Vec2) -> f64 {
    let (beta, gb, hb) = nf.beta_derivatives(q);
    let k = nf.kappa();
    let d = q - nf.target();
    let g = d.norm_squared();
    let s = (g.powf(k) + beta).powf(-1.0 / k - 1.0);
    s * (2.0 * beta.abs() + 2.0 * (1.0 + 1.0 / k) * d.norm() * gb.norm() + g / k * hb.norm())
}

/// The critical points of the world at one κ.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KappaStep {
    /// κ of (4.17).
    pub kappa: f64,
    /// What [`critical_points`] found, sorted by φ.
    pub points: Vec<CriticalPoint>,
}

impl KappaStep {
    /// How many points are of `kind`.
    pub fn count(&self, kind: CriticalKind) -> usize {
        self.points.iter().filter(|p| p.kind == kind).count()
    }

    /// The minima other than the target.
    pub fn spurious_minima(&self) -> impl Iterator<Item = &CriticalPoint> {
        self.points.iter().filter(|p| p.is_spurious_minimum())
    }

    /// Whether φ passes Definition 1 as far as the search can tell: the target is the only
    /// minimum and no critical point is degenerate (saddles are allowed, and unavoidable).
    pub fn is_navigation_function(&self) -> bool {
        self.count(CriticalKind::Minimum) == 1
            && self.points.iter().any(|p| p.is_target && p.kind == CriticalKind::Minimum)
            && self.count(CriticalKind::Degenerate) == 0
    }
}

/// The result of [`kappa_scan`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KappaScan {
    /// One entry per κ, in the order given.
    pub steps: Vec<KappaStep>,
    /// The smallest κ scanned whose only minimum is the target.
    pub first_valid: Option<f64>,
    /// The smallest κ scanned from which every larger scanned κ is valid too (equal to
    /// `first_valid` unless validity is not monotone in κ).
    pub valid_from: Option<f64>,
}

/// The critical points of `nf`'s world for every κ of `kappas`, and the smallest κ for which
/// the only minimum is the target.
///
/// # Errors
/// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] for a κ that is not finite and > 0.
pub fn kappa_scan(
    nf: &NavigationFunction,
    kappas: &[f64],
    opts: &CriticalOptions,
) -> Result<KappaScan, FieldError> {
    let mut steps = Vec::with_capacity(kappas.len());
    for &kappa in kappas {
        let world = nf.with_kappa(kappa)?;
        steps.push(KappaStep { kappa, points: critical_points(&world, opts) });
    }
    Ok(KappaScan::from_steps(steps))
}

impl KappaScan {
    /// The scan made of these steps (in any order of κ): finds `first_valid` and `valid_from`.
    /// Lets a caller compute the steps in parallel chunks with [`kappa_scan`] and join them.
    pub fn from_steps(steps: Vec<KappaStep>) -> KappaScan {
        let valid = |s: &&KappaStep| s.is_navigation_function();
        let first_valid = steps.iter().filter(valid).map(|s| s.kappa).reduce(f64::min);
        let valid_from = steps
            .iter()
            .filter(valid)
            .map(|s| s.kappa)
            .filter(|&k| steps.iter().filter(|s| s.kappa >= k).all(|s| s.is_navigation_function()))
            .reduce(f64::min);
        KappaScan { steps, first_valid, valid_from }
    }
}

/// Whether a clearance says "in free space": positive, and not NaN (a NaN clearance, at a
/// point where the field is undefined, is not free).
fn in_free_space(clearance: f64) -> bool {
    clearance > 0.0
}
