//! What can go wrong building or stepping a world.

/// A world that cannot be built or a step that failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// A value of the spec is out of range.
    #[error("{field}: {problem}")]
    Spec {
        /// The field, e.g. `robots[1].mass`.
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// The scenario cannot become a world.
    #[error("the scenario cannot be simulated physically: {0}")]
    Scenario(String),
    /// A step was given the wrong number of forces.
    #[error("step {step}: {got} forces for {expected} robots")]
    ForceCount {
        /// The step being taken (the first is 1).
        step: u64,
        /// Robots in the world.
        expected: usize,
        /// Forces given.
        got: usize,
    },
    /// A force given to a step is NaN or infinite.
    #[error("step {step}, t = {time:.6} s: the force on {body} is not finite")]
    NonFiniteForce {
        /// The step being taken.
        step: u64,
        /// Its start time.
        time: f64,
        /// The robot.
        body: String,
    },
    /// A body's state became NaN or infinite.
    #[error("step {step}, t = {time:.6} s: the state of {body} became non-finite")]
    NonFinite {
        /// The step taken.
        step: u64,
        /// Its start time.
        time: f64,
        /// The body (a robot's name, `payload`, or an obstacle's).
        body: String,
    },
}
