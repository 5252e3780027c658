//! Errors of model construction and of the algorithms.

use thiserror::Error;

/// Everything that can go wrong when building a model or evaluating it.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DynamicsError {
    /// The URDF file could not be read or parsed, or describes something unsupported.
    #[error("{file}: {element}: {reason}")]
    Urdf {
        /// File name (or `<string>` when parsed from memory).
        file: String,
        /// The offending element, e.g. `joint 'elbow'` or `link 'forearm' <inertial>`.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// The robot description (from URDF or the builder) is inconsistent.
    #[error("invalid model: {element}: {reason}")]
    InvalidModel {
        /// The offending element.
        element: String,
        /// What is wrong.
        reason: String,
    },
    /// A joint or frame name that the model does not have.
    #[error("unknown {kind} '{name}'")]
    UnknownName {
        /// `joint` or `frame`.
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// A lock of a mimic joint whose source joint is free: the follower moves with its
    /// source, so only the source can be locked (which locks its followers too).
    #[error(
        "joint '{joint}' mimics '{source_joint}' and moves with it: lock '{source_joint}' \
         instead (that locks its followers too)"
    )]
    LockedFollower {
        /// The mimic joint that was to be locked.
        joint: String,
        /// The joint it follows (the independent one, at the end of a chain of mimics).
        source_joint: String,
    },
    /// A mimic joint named where a coordinate of `q` is meant.
    #[error("joint '{joint}' mimics '{source_joint}' and is not a coordinate of q: use '{source_joint}'")]
    MimicJoint {
        /// The mimic joint asked for.
        joint: String,
        /// The joint it follows.
        source_joint: String,
    },
    /// A vector or matrix argument of the wrong size.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A state or input containing NaN or infinity.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
    },
    /// The mass matrix could not be factorised (only for degenerate models).
    #[error("mass matrix is not positive definite at joint index {pivot}")]
    SingularMassMatrix {
        /// Pivot where the factorisation failed.
        pivot: usize,
    },
    /// A linear-algebra kernel refused its input for another reason than a failing
    /// pivot.
    #[error("linear algebra: {0}")]
    Linalg(#[from] strata_linalg::LinalgError),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, DynamicsError>;
