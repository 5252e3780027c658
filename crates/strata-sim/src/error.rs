//! Errors of a simulation run.

use strata_control::ControlError;
use strata_dynamics::DynamicsError;

/// Errors of a simulation run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The controller failed (bad state, numerical failure).
    #[error("t = {t:.4} s: controller: {source}")]
    Control {
        /// Simulated time.
        t: f64,
        /// Cause.
        source: ControlError,
    },
    /// The plant dynamics failed.
    #[error("t = {t:.4} s: dynamics: {source}")]
    Dynamics {
        /// Simulated time.
        t: f64,
        /// Cause.
        source: DynamicsError,
    },
    /// The state became non-finite.
    #[error("t = {t:.4} s: the state is not finite (unstable simulation)")]
    Diverged {
        /// Simulated time.
        t: f64,
    },
}

/// Result of a simulation step or run.
pub type SimResult<T> = std::result::Result<T, SimError>;

/// Wraps a controller error at time `t`.
pub(crate) fn control_at(t: f64) -> impl Fn(ControlError) -> SimError {
    move |source| SimError::Control { t, source }
}

/// Wraps a dynamics error at time `t`.
pub(crate) fn dynamics_at(t: f64) -> impl Fn(DynamicsError) -> SimError {
    move |source| SimError::Dynamics { t, source }
}
