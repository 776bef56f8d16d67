//! The Rimon–Koditschek navigation function of a sphere world, (4.2)–(4.17).

mod beta;

use super::error::{finite_point, positive, valid_motion, FieldError};
use super::{Potential, T0};
use crate::motion::Motion;
use crate::time::Instant;
use crate::{Mat2, Vec2};

/// Navigation function of a Euclidean sphere world (4.17), with γ = ‖q − q_tar‖² (4.2 with
/// κ = 1) and β = ∏_{j=0}^{M} β_j (4.4):
///
/// φ(q) = γ / (γ^κ + β)^(1/κ) where every β_j > 0 (free space), and φ = 1 elsewhere
/// (gradient and Hessian 0 there).
///
/// Sign convention (THESIS_NOTES item 1, the standard Rimon–Koditschek one, not the printed
/// (4.13)/(4.14)): β_0 = r_0² − ‖q − q_0‖² > 0 inside the workspace disc and
/// β_j = ‖q − q_j‖² − r_j² > 0 outside obstacle j, so β > 0 exactly on the free space (4.9).
/// φ ∈ [0, 1], φ(q_tar) = 0 and φ → 1 on the boundary of the free space.
///
/// With D = γ^κ + β, d = q − q_tar, e = d/‖d‖ and V = 2 β d − (γ/κ) ∇β, the analytic
/// derivatives are ∇φ = D^(−1/κ−1) V and, with c = (1 + 1/κ)/D and A = 2 − 2 c β,
/// ∇²φ = D^(−1/κ−1) [2 β I + A (d ∇βᵀ + ∇β dᵀ) − (γ/κ)(∇²β − c ∇β∇βᵀ) − 4 c κ γ^κ β e eᵀ].
/// This form has no singular intermediate at the target for any κ > 0 and no cancellation of
/// O(φ) terms where φ ≈ 1 (the raw gradient there is tiny, THESIS_NOTES item 16).
///
/// The target and the obstacles may move ([`NavigationFunction::moving`]): φ at `at` is the
/// function of the sphere world as it is then, re-centred at the target's position. The
/// constructor checks (4.7)–(4.11) at t = 0; [`NavigationFunction::violations_at`] lists what
/// fails at another instant. The [`Potential`] implementation is the function at t = 0.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec", into = "Spec")]
pub struct NavigationFunction {
    target: Motion,
    kappa: f64,
    workspace_center: Vec2,
    workspace_radius: f64,
    /// Centres at t = 0 and radii.
    obstacles: Vec<(Vec2, f64)>,
    /// The centres' motions, one per obstacle.
    motions: Vec<Motion>,
}

impl NavigationFunction {
    /// Validating constructor for (4.17): κ > 0, r_0 > 0, every obstacle radius > 0, every
    /// obstacle inside the workspace (4.10), obstacles pairwise disjoint (4.11), and the target
    /// in the free space (4.9). `obstacles` lists (centre q_j, radius r_j), j = 1…M.
    ///
    /// # Errors
    /// [`FieldError::NonFinite`], [`FieldError::NonPositive`] (κ, r_0),
    /// [`FieldError::InvalidObstacle`], [`FieldError::ObstacleOutsideWorkspace`] (4.10),
    /// [`FieldError::ObstaclesOverlap`] (4.11), [`FieldError::TargetOutsideWorkspace`] or
    /// [`FieldError::TargetInObstacle`]; the first violation found, in this order.
    pub fn new(
        target: Vec2,
        kappa: f64,
        workspace_center: Vec2,
        workspace_radius: f64,
        obstacles: Vec<(Vec2, f64)>,
    ) -> Result<Self, FieldError> {
        finite_point(["target.x", "target.y"], target)?;
        positive("kappa", kappa)?;
        finite_point(["workspace_center.x", "workspace_center.y"], workspace_center)?;
        positive("workspace_radius", workspace_radius)?;
        for (index, &(center, radius)) in obstacles.iter().enumerate() {
            if !(center.x.is_finite() && center.y.is_finite() && radius.is_finite() && radius > 0.0) {
                return Err(FieldError::InvalidObstacle { index, center: center.into(), radius });
            }
            let reach = (center - workspace_center).norm() + radius;
            if reach >= workspace_radius {
                return Err(FieldError::ObstacleOutsideWorkspace { index, reach, workspace_radius });
            }
        }
        for (a, &(ca, ra)) in obstacles.iter().enumerate() {
            for (b, &(cb, rb)) in obstacles.iter().enumerate().skip(a + 1) {
                let distance = (ca - cb).norm();
                if distance <= ra + rb {
                    return Err(FieldError::ObstaclesOverlap { a, b, distance, radii_sum: ra + rb });
                }
            }
        }
        let distance = (target - workspace_center).norm();
        if distance >= workspace_radius {
            return Err(FieldError::TargetOutsideWorkspace {
                target: target.into(),
                distance,
                workspace_radius,
            });
        }
        for (index, &(center, radius)) in obstacles.iter().enumerate() {
            let clearance = (target - center).norm() - radius;
            if clearance <= 0.0 {
                return Err(FieldError::TargetInObstacle { index, target: target.into(), clearance });
            }
        }
        let motions = obstacles.iter().map(|&(c, _)| Motion::Fixed(c)).collect();
        Ok(Self {
            target: Motion::Fixed(target),
            kappa,
            workspace_center,
            workspace_radius,
            obstacles,
            motions,
        })
    }

    /// The same world with the target moving along `target` and obstacle j along
    /// `obstacles[j - 1]` (one motion per obstacle). (4.7)–(4.11) are checked again at t = 0.
    ///
    /// # Errors
    /// [`FieldError::Motion`] for an invalid motion, or a motion per obstacle missing; the errors
    /// of [`NavigationFunction::new`] for the world at t = 0.
    pub fn moving(self, target: Motion, obstacles: Vec<Motion>) -> Result<Self, FieldError> {
        valid_motion("target", &target)?;
        if obstacles.len() != self.obstacles.len() {
            return Err(FieldError::Motion {
                what: format!("{} obstacles", self.obstacles.len()),
                source: crate::motion::MotionError::NonFinite {
                    what: format!("the list of {} motions", obstacles.len()),
                },
            });
        }
        for (j, m) in obstacles.iter().enumerate() {
            valid_motion(&format!("obstacle {j}"), m)?;
        }
        let at_start = obstacles.iter().zip(&self.obstacles).map(|(m, &(_, r))| (m.start(), r)).collect();
        let mut me =
            Self::new(target.start(), self.kappa, self.workspace_center, self.workspace_radius, at_start)?;
        me.target = target;
        me.motions = obstacles;
        Ok(me)
    }

    /// The target's motion.
    pub fn target_motion(&self) -> &Motion {
        &self.target
    }

    /// The obstacles' motions (obstacle j is `obstacle_motions()[j - 1]`).
    pub fn obstacle_motions(&self) -> &[Motion] {
        &self.motions
    }

    /// The obstacles (centre, radius) where they are at `at`.
    pub fn obstacles_at(&self, at: Instant) -> impl Iterator<Item = (Vec2, f64)> + '_ {
        self.motions.iter().zip(&self.obstacles).map(move |(m, &(_, r))| (m.position(at), r))
    }

    /// Every violation of (4.7)–(4.11) of the world as it is at `at`: obstacles reaching out of
    /// the workspace (4.10), overlapping pairs (4.11), the target outside the workspace or
    /// inside an obstacle. Empty where the world is valid.
    pub fn violations_at(&self, at: Instant) -> Vec<FieldError> {
        let (c0, r0) = (self.workspace_center, self.workspace_radius);
        let obs: Vec<(Vec2, f64)> = self.obstacles_at(at).collect();
        let mut out = Vec::new();
        for (index, &(c, r)) in obs.iter().enumerate() {
            let reach = (c - c0).norm() + r;
            if reach >= r0 {
                out.push(FieldError::ObstacleOutsideWorkspace { index, reach, workspace_radius: r0 });
            }
        }
        for (a, &(ca, ra)) in obs.iter().enumerate() {
            for (b, &(cb, rb)) in obs.iter().enumerate().skip(a + 1) {
                let distance = (ca - cb).norm();
                if distance <= ra + rb {
                    out.push(FieldError::ObstaclesOverlap { a, b, distance, radii_sum: ra + rb });
                }
            }
        }
        let target = self.target.position(at);
        let distance = (target - c0).norm();
        if distance >= r0 {
            out.push(FieldError::TargetOutsideWorkspace {
                target: target.into(),
                distance,
                workspace_radius: r0,
            });
        }
        for (index, &(c, r)) in obs.iter().enumerate() {
            let clearance = (target - c).norm() - r;
            if clearance <= 0.0 {
                out.push(FieldError::TargetInObstacle { index, target: target.into(), clearance });
            }
        }
        out
    }

    /// The same world with another κ of (4.17).
    ///
    /// # Errors
    /// [`FieldError::NonFinite`] or [`FieldError::NonPositive`] unless κ is finite and > 0.
    pub fn with_kappa(&self, kappa: f64) -> Result<Self, FieldError> {
        positive("kappa", kappa)?;
        Ok(Self { kappa, ..self.clone() })
    }

    /// The target q_tar of (4.2) at t = 0.
    pub fn target(&self) -> Vec2 {
        self.target.start()
    }

    /// The control parameter κ of (4.17).
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// The workspace centre q_0 of (4.13).
    pub fn workspace_center(&self) -> Vec2 {
        self.workspace_center
    }

    /// The workspace radius r_0 of (4.13).
    pub fn workspace_radius(&self) -> f64 {
        self.workspace_radius
    }

    /// The obstacles (q_j, r_j), j = 1…M, of (4.14); `obstacles()[j - 1]` is obstacle j.
    pub fn obstacles(&self) -> &[(Vec2, f64)] {
        &self.obstacles
    }

    /// Number M of internal obstacles of (4.8); `beta_j` accepts j = 0…M.
    pub fn obstacle_count(&self) -> usize {
        self.obstacles.len()
    }

    /// Signed clearance to the boundary of the free space (4.9): the smallest distance from q to
    /// an obstacle circle (4.8) or, inward, to the workspace circle (4.7); negative inside an
    /// obstacle or outside the workspace.
    pub fn clearance(&self, q: Vec2) -> f64 {
        self.clearance_at(q, T0)
    }

    /// [`NavigationFunction::clearance`] with the obstacles where they are at `at`.
    pub fn clearance_at(&self, q: Vec2, at: Instant) -> f64 {
        let mut best = self.workspace_radius - (q - self.workspace_center).norm();
        for (c, r) in self.obstacles_at(at) {
            let d = (q - c).norm() - r;
            if d.is_nan() || d < best {
                best = d;
            }
        }
        best
    }
}

impl NavigationFunction {
    /// φ of (4.17) at `at` (the world as it is then); 1 outside the free space.
    pub fn value_at(&self, q: Vec2, at: Instant) -> f64 {
        let Some((beta, _, _)) = self.free_beta(q, at) else {
            return if q.x.is_nan() || q.y.is_nan() { f64::NAN } else { 1.0 };
        };
        let g = (q - self.target.position(at)).norm_squared();
        let dd = g.powf(self.kappa) + beta;
        (g * dd.powf(-1.0 / self.kappa)).min(1.0)
    }

    /// ∇φ = D^(−1/κ−1) (2 β d − (γ/κ) ∇β) of (4.17) at `at`; 0 outside the free space.
    pub fn gradient_at(&self, q: Vec2, at: Instant) -> Vec2 {
        let Some((beta, gb, _)) = self.free_beta(q, at) else {
            return if q.x.is_nan() || q.y.is_nan() { Vec2::repeat(f64::NAN) } else { Vec2::zeros() };
        };
        let k = self.kappa;
        let d = q - self.target.position(at);
        let g = d.norm_squared();
        let dd = g.powf(k) + beta;
        let ad = dd.powf(-1.0 / k - 1.0);
        (d * (2.0 * beta) - gb * (g / k)) * ad
    }
}

impl Potential for NavigationFunction {
    /// φ of (4.17) at t = 0; 1 outside the free space.
    fn value(&self, q: Vec2) -> f64 {
        self.value_at(q, T0)
    }

    /// ∇φ of (4.17) at t = 0; 0 outside the free space.
    fn gradient(&self, q: Vec2) -> Vec2 {
        self.gradient_at(q, T0)
    }

    /// ∇²φ of (4.17), see the type's documentation; 0 outside the free space.
    fn hessian(&self, q: Vec2) -> Mat2 {
        let Some((beta, gb, hb)) = self.free_beta(q, T0) else {
            return if q.x.is_nan() || q.y.is_nan() { Mat2::repeat(f64::NAN) } else { Mat2::zeros() };
        };
        let k = self.kappa;
        let d = q - self.target();
        let g = d.norm_squared();
        let r = g.sqrt();
        let e = if r > 0.0 { d / r } else { Vec2::zeros() };
        let gk = g.powf(k);
        let dd = gk + beta;
        let ad = dd.powf(-1.0 / k - 1.0);
        let c = (1.0 + 1.0 / k) / dd;
        let a = 2.0 - 2.0 * c * beta;
        let m = Mat2::identity() * (2.0 * beta) + (d * gb.transpose() + gb * d.transpose()) * a
            - (hb - gb * gb.transpose() * c) * (g / k)
            - e * e.transpose() * (4.0 * c * k * gk * beta);
        m * ad
    }
}

/// Serialized form of [`NavigationFunction`]; deserialization validates through `new`.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    target: Motion,
    kappa: f64,
    workspace_center: [f64; 2],
    workspace_radius: f64,
    /// (centre, radius) pairs.
    obstacles: Vec<([f64; 2], f64)>,
    /// One motion per obstacle (absent: fixed).
    #[serde(default)]
    motions: Option<Vec<Motion>>,
}

impl TryFrom<Spec> for NavigationFunction {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        let obstacles: Vec<(Vec2, f64)> = s.obstacles.into_iter().map(|(c, r)| (c.into(), r)).collect();
        let motions = s.motions.unwrap_or_else(|| obstacles.iter().map(|&(c, _)| Motion::Fixed(c)).collect());
        let nf =
            Self::new(s.target.start(), s.kappa, s.workspace_center.into(), s.workspace_radius, obstacles)?;
        nf.moving(s.target, motions)
    }
}

impl From<NavigationFunction> for Spec {
    fn from(p: NavigationFunction) -> Self {
        Spec {
            target: p.target,
            kappa: p.kappa,
            workspace_center: p.workspace_center.into(),
            workspace_radius: p.workspace_radius,
            obstacles: p.obstacles.into_iter().map(|(c, r)| (c.into(), r)).collect(),
            motions: Some(p.motions),
        }
    }
}
