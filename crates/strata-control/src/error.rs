//! Errors of controller construction and of a control step.

use thiserror::Error;

/// What can go wrong when building a controller or running a step.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is invalid (non-symmetric or non-positive-definite gain, E_min > E_max …).
    #[error("invalid parameter: {what}: {reason}")]
    InvalidParameter {
        /// Which parameter, e.g. `level 2 stiffness`.
        what: String,
        /// Why.
        reason: String,
    },
    /// A vector of the wrong length.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: String,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// Non-finite input state (NaN or infinity); the step was not taken.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The dynamics rejected the state or model.
    #[error(transparent)]
    Dynamics(#[from] strata_dynamics::DynamicsError),
    /// The mass matrix at the given state is not positive definite to working precision
    /// (a singular or badly scaled model, or a state far outside the model's range).
    #[error("the mass matrix is not positive definite at this state ({source}); check the model's inertias, or whether the run diverged")]
    MassMatrix {
        /// The factorisation's failure.
        source: strata_linalg::LinalgError,
    },
    /// A task's coordinates or Jacobian came out non-finite.
    #[error("level {level}: the task evaluation is not finite (a task singular at this state?)")]
    NonFiniteTask {
        /// The level (1-based).
        level: usize,
    },
    /// The torque came out non-finite (the inputs were finite).
    #[error("the torque is not finite at this state")]
    NonFiniteTorque,
    /// A level's `J̇` was needed by the decoupling but not evaluated.
    #[error("decoupling: a level's J̇ is missing")]
    MissingRate,
    /// A damping ratio needs the level's task inertia, which the decoupling did not form.
    #[error("decoupling: the task inertia of a level with a damping ratio was not formed")]
    MissingTaskInertia,
    /// A level with a damping ratio whose task inertia `J M⁻¹ Jᵀ` is singular at this
    /// state: the modal design `D = 2ζ (Λ # K)` is undefined there.
    #[error(
        "level {level}: a damping ratio needs the task's inertia, but J M⁻¹ Jᵀ is singular at \
         this state (the task Jacobian lacks full row rank); give the level a damping matrix \
         or start away from the singular configuration ({source})"
    )]
    SingularTaskInertia {
        /// The level (1-based).
        level: usize,
        /// The design's failure.
        source: strata_linalg::LinalgError,
    },
    /// A linear-algebra kernel failed in the step.
    #[error("linear algebra: {0}")]
    Linalg(#[from] strata_linalg::LinalgError),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, ControlError>;

pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> ControlError {
    ControlError::InvalidParameter {
        what: what.into(),
        reason: reason.into(),
    }
}
