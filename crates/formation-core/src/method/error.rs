//! Numerical failure inside a method evaluation.

/// Why a right-hand-side evaluation failed. The simulator adds the step and the time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MethodError {
    /// The matrix a method factors is singular or worse conditioned than allowed.
    #[error(
        "{matrix} is singular or ill-conditioned: reciprocal condition number {rcond:.3e} below the threshold {threshold:.1e} (the constraint Jacobian is losing rank, e.g. robots becoming collinear)"
    )]
    IllConditioned {
        /// Which matrix (`"J M⁻¹ Jᵀ"`, `"J_d"`, `"Sᵀ M S"`).
        matrix: &'static str,
        /// Its reciprocal 1-norm condition number (0 if the factorization broke down).
        rcond: f64,
        /// The configured threshold.
        threshold: f64,
    },
    /// A value that must be finite is not (NaN or infinite).
    #[error("non-finite {what}{}", robot.map(|r| format!(" at robot {r}")).unwrap_or_default())]
    NonFinite {
        /// What was not finite.
        what: &'static str,
        /// Which robot, when known.
        robot: Option<usize>,
    },
    /// The method cannot handle this problem.
    #[error("{method} cannot run this problem: {reason}")]
    Unsupported {
        /// Method name.
        method: &'static str,
        /// Why.
        reason: String,
    },
    /// A method parameter is out of range.
    #[error("{method}: parameter {name} = {value} {expected}")]
    Parameter {
        /// Method name.
        method: &'static str,
        /// Parameter name.
        name: &'static str,
        /// Offending value (as text).
        value: String,
        /// What it must be.
        expected: String,
    },
}
