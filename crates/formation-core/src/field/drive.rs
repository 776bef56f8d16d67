//! How a robot turns a potential field into a force command u (thesis (7.20): u = −k_f ∇V;
//! App. A.2; THESIS_NOTES item 16).

use super::error::{positive, FieldError};
use super::{Field, Potential};
use crate::time::Instant;
use crate::Vec2;

/// Fewest search directions accepted by [`Drive::Search`] (App. A.2): 3 equally spaced directions are the
/// smallest set that positively spans the plane.
pub const MIN_SEARCH_ANGLES: u32 = 3;

/// The command law u(q) of a robot in a potential field U.
///
/// The navigation function's raw gradient is tiny and very non-uniform (THESIS_NOTES item 16),
/// so besides the raw gradient law of (7.20) the thesis's A.2 direction search and its smooth
/// limit (the unit descent direction) are offered. A scenario must say which it uses.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Spec")]
pub enum Drive {
    /// u = −k_f ∇U (7.20).
    Raw {
        /// Force gain k_f > 0.
        k_f: f64,
    },
    /// u = −k_f ∇U / √(‖∇U‖² + ε²): the unit descent direction times k_f (the smooth limit of
    /// App. A.2), regularised within ε of a critical point.
    Unit {
        /// Force gain k_f > 0.
        k_f: f64,
        /// Regularisation ε > 0 (in units of ‖∇U‖).
        epsilon: f64,
    },
    /// Thesis App. A.2: test `angles` equally spaced directions d_i = (cos θ_i, sin θ_i),
    /// θ_i = 2π i/angles (i = 0 first, counter-clockwise), at distance `step`; take the direction
    /// with the most negative U(q + step d) − U(q) (the first on ties); u = k_f d, or 0 if no
    /// direction decreases U.
    Search {
        /// Force gain k_f > 0.
        k_f: f64,
        /// Number of directions, ≥ [`MIN_SEARCH_ANGLES`].
        angles: u32,
        /// Probe distance > 0.
        step: f64,
    },
}

impl Drive {
    /// Checks the parameters: k_f, ε and step finite and > 0, angles ≥ [`MIN_SEARCH_ANGLES`].
    ///
    /// # Errors
    /// [`FieldError::NonFinite`], [`FieldError::NonPositive`] or [`FieldError::TooFewAngles`].
    pub fn validate(&self) -> Result<(), FieldError> {
        match *self {
            Drive::Raw { k_f } => positive("k_f", k_f),
            Drive::Unit { k_f, epsilon } => {
                positive("k_f", k_f)?;
                positive("epsilon", epsilon)
            }
            Drive::Search { k_f, angles, step } => {
                positive("k_f", k_f)?;
                if angles < MIN_SEARCH_ANGLES {
                    return Err(FieldError::TooFewAngles { value: angles, min: MIN_SEARCH_ANGLES });
                }
                positive("step", step)
            }
        }
    }

    /// The force gain k_f of (7.20).
    pub fn k_f(&self) -> f64 {
        match *self {
            Drive::Raw { k_f } | Drive::Unit { k_f, .. } | Drive::Search { k_f, .. } => k_f,
        }
    }

    /// The command u at q in a static potential. Never panics: if ∇U(q) (Raw, Unit) or U(q)
    /// (Search) is not finite, the result is not finite either (NaN), for the caller to report.
    pub fn command<P: Potential + ?Sized>(&self, field: &P, q: Vec2) -> Vec2 {
        match *self {
            Drive::Search { k_f, angles, step } => search(|p| field.value(p), q, k_f, angles, step),
            _ => self.gradient_law(field.gradient(q)),
        }
    }

    /// The command u of a robot at q moving at v, at `at`: the field as it is then, and Ge and
    /// Cui's u = −k_f (∇_q U + ∇_v U) with the velocity gradient of (3.5) (Raw; Unit normalizes
    /// the sum). The A.2 search probes positions only, so it ignores ∇_v U (validation refuses
    /// the combination).
    #[inline]
    pub fn command_at(&self, field: &Field, q: Vec2, v: Vec2, at: Instant) -> Vec2 {
        match *self {
            Drive::Search { k_f, angles, step } => search(|p| field.value_at(p, v, at), q, k_f, angles, step),
            _ => {
                let mut g = field.gradient_at(q, at);
                if let Some(gv) = field.velocity_gradient_at(v, at) {
                    g += gv;
                }
                self.gradient_law(g)
            }
        }
    }

    /// u from the gradient g: −k_f g (Raw) or −k_f g/√(‖g‖² + ε²) (Unit); Search is not a
    /// gradient law (0).
    #[inline]
    fn gradient_law(&self, g: Vec2) -> Vec2 {
        match *self {
            Drive::Raw { k_f } => g * -k_f,
            Drive::Unit { k_f, epsilon } => {
                if !(g.x.is_finite() && g.y.is_finite()) {
                    return Vec2::repeat(f64::NAN);
                }
                let big = g.x.abs().max(g.y.abs()).max(epsilon);
                // sqrt of the sum of squares, unless squaring could overflow (then hypot).
                let norm = if big < 1e150 {
                    (g.x * g.x + g.y * g.y + epsilon * epsilon).sqrt()
                } else {
                    g.x.hypot(g.y).hypot(epsilon)
                };
                g * (-k_f / norm)
            }
            Drive::Search { .. } => Vec2::zeros(),
        }
    }
}

/// The A.2 direction search (see [`Drive::Search`]) over the potential `value`.
fn search(value: impl Fn(Vec2) -> f64, q: Vec2, k_f: f64, angles: u32, step: f64) -> Vec2 {
    let u0 = value(q);
    if !u0.is_finite() {
        return Vec2::repeat(f64::NAN);
    }
    let mut best = 0.0;
    let mut best_dir = Vec2::zeros();
    let n = f64::from(angles.max(1));
    for i in 0..angles {
        let theta = std::f64::consts::TAU * f64::from(i) / n;
        let dir = Vec2::new(theta.cos(), theta.sin());
        let check = value(q + dir * step) - u0;
        if check < best {
            best = check;
            best_dir = dir;
        }
    }
    best_dir * k_f
}

/// Serialized form of [`Drive`]; deserialization validates.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
enum Spec {
    Raw { k_f: f64 },
    Unit { k_f: f64, epsilon: f64 },
    Search { k_f: f64, angles: u32, step: f64 },
}

impl TryFrom<Spec> for Drive {
    type Error = FieldError;
    fn try_from(s: Spec) -> Result<Self, FieldError> {
        let d = match s {
            Spec::Raw { k_f } => Drive::Raw { k_f },
            Spec::Unit { k_f, epsilon } => Drive::Unit { k_f, epsilon },
            Spec::Search { k_f, angles, step } => Drive::Search { k_f, angles, step },
        };
        d.validate()?;
        Ok(d)
    }
}
