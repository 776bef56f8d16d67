//! Errors of the validating constructors of the potential terms and of [`Drive`](super::Drive).

/// An invalid parameter of a potential term or a drive.
///
/// Every variant names the offending parameter, its value and the admissible range. Obstacle
/// indices are 0-based positions in the obstacle list given to the constructor (so obstacle
/// `index` is `β_{index+1}` in the thesis's numbering of (4.8), where 0 is the workspace).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum FieldError {
    /// A parameter (or a component of a point) is NaN or infinite; every parameter must be finite.
    #[error("{name} = {value} is not finite; it must be a finite number")]
    NonFinite {
        /// Name of the parameter, e.g. `"target.x"`.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A parameter that must be strictly positive is not (ξ, m, k, s, η, ρ₀, n, κ, r₀, k_f, …).
    #[error("{name} = {value} must be > 0")]
    NonPositive {
        /// Name of the parameter, e.g. `"xi"`.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A gain that may be zero (it then turns its term off) is negative: (3.5)'s α_v.
    #[error("{name} = {value} must be > 0, or 0 for {zero_means}")]
    NegativeGain {
        /// Name of the parameter, e.g. `"alpha_v"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What a zero gain means.
        zero_means: &'static str,
    },
    /// The composite attraction (3.4) jumps at d = s unless ξ = k (THESIS_NOTES item 8).
    #[error(
        "composite attraction (3.4) is discontinuous at d = s unless xi == k (xi = {xi}, k = {k}); \
         pass allow_discontinuity = true to accept the jump"
    )]
    Discontinuous {
        /// Gain of the quadratic part.
        xi: f64,
        /// Gain of the linear part.
        k: f64,
    },
    /// A navigation-function obstacle disc (4.8) whose centre is not finite or whose radius is
    /// not finite and > 0.
    #[error(
        "obstacle {index} (centre {center:?}, radius {radius}) is invalid: the centre must be \
         finite and the radius finite and > 0 (4.8)"
    )]
    InvalidObstacle {
        /// 0-based index in the obstacle list.
        index: usize,
        /// Its centre.
        center: [f64; 2],
        /// Its radius.
        radius: f64,
    },
    /// Condition (4.10) violated: ‖q_i − q_0‖ + r_i < r_0 is required.
    #[error(
        "obstacle {index} reaches {reach} from the workspace centre; (4.10) requires \
         |q_i - q_0| + r_i < r_0 = {workspace_radius}"
    )]
    ObstacleOutsideWorkspace {
        /// 0-based index in the obstacle list.
        index: usize,
        /// ‖q_i − q_0‖ + r_i.
        reach: f64,
        /// r_0.
        workspace_radius: f64,
    },
    /// Condition (4.11) violated: ‖q_a − q_b‖ > r_a + r_b is required.
    #[error(
        "obstacles {a} and {b} overlap: (4.11) requires the centre distance {distance} > \
         r_a + r_b = {radii_sum}"
    )]
    ObstaclesOverlap {
        /// 0-based index of the first obstacle.
        a: usize,
        /// 0-based index of the second obstacle (`b > a`).
        b: usize,
        /// ‖q_a − q_b‖.
        distance: f64,
        /// r_a + r_b.
        radii_sum: f64,
    },
    /// The navigation-function target is not strictly inside the workspace disc (4.7).
    #[error(
        "target {target:?} is {distance} from the workspace centre; it must be < r_0 = \
         {workspace_radius} (4.7)"
    )]
    TargetOutsideWorkspace {
        /// The target.
        target: [f64; 2],
        /// ‖q_tar − q_0‖.
        distance: f64,
        /// r_0.
        workspace_radius: f64,
    },
    /// The target lies inside (or on) an obstacle; its clearance must be > 0.
    #[error("target {target:?} is inside obstacle {index}: clearance {clearance} must be > 0")]
    TargetInObstacle {
        /// 0-based index in the obstacle list (always 0 for single-shape terms such as Ge–Cui).
        index: usize,
        /// The target.
        target: [f64; 2],
        /// Signed distance from the target to the obstacle surface.
        clearance: f64,
    },
    /// The motion of a target or an obstacle is invalid (non-finite, waypoint times not
    /// increasing, no waypoints).
    #[error("the motion of {what} is invalid: {source}")]
    Motion {
        /// Whose motion (`"target"`, `"obstacle 1"`, …).
        what: String,
        /// Why.
        source: crate::motion::MotionError,
    },
    /// The A.2 search drive needs at least `min` directions (3 equally spaced directions are
    /// the fewest that positively span the plane).
    #[error("search drive: angles = {value} must be >= {min}")]
    TooFewAngles {
        /// The given number of angles.
        value: u32,
        /// The smallest admissible number.
        min: u32,
    },
}

/// Returns `Err(Motion)` unless the motion of `what` is valid.
pub(crate) fn valid_motion(what: &str, m: &crate::motion::Motion) -> Result<(), FieldError> {
    m.validate().map_err(|source| FieldError::Motion { what: what.to_string(), source })
}

/// Returns `Err(NonFinite)` unless `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<(), FieldError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(FieldError::NonFinite { name, value })
    }
}

/// Returns an error unless `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), FieldError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(FieldError::NonPositive { name, value })
    }
}

/// Returns an error unless `value` is finite and ≥ 0 (`zero_means`: what a zero turns off).
pub(crate) fn non_negative_gain(
    name: &'static str,
    value: f64,
    zero_means: &'static str,
) -> Result<(), FieldError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(FieldError::NegativeGain { name, value, zero_means })
    }
}

/// Returns an error unless both components of `p` are finite (`names` = component names).
pub(crate) fn finite_point(names: [&'static str; 2], p: crate::Vec2) -> Result<(), FieldError> {
    finite(names[0], p.x)?;
    finite(names[1], p.y)
}
