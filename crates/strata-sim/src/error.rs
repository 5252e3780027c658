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
    /// The closed loop blew up: its state became non-finite, or its kinetic energy grew
    /// far beyond every energy the run started with or was given.
    #[error(
        "diverged at t = {t:.4} s: {what}. Likely causes: a stiffness too high for the \
         control rate (raise `control_rate`, or lower the stiffness), a target the robot \
         cannot reach (check the set-points against the workspace), or an integration \
         step too large for the dynamics (raise `substeps`)"
    )]
    Diverged {
        /// Simulated time.
        t: f64,
        /// What was seen (the state not finite, or the energy against its budget).
        what: String,
    },
    /// One run of a study failed (the others may have finished).
    #[error("{run}: {source}")]
    InRun {
        /// Which run: controller, mode and control rate.
        run: String,
        /// Why.
        source: Box<SimError>,
    },
}

impl SimError {
    /// `self`, naming the run it happened in (controller, mode, control rate).
    pub fn in_run(self, run: String) -> Self {
        match self {
            SimError::InRun { .. } => self,
            source => SimError::InRun {
                run,
                source: Box::new(source),
            },
        }
    }

    /// The state became non-finite at `t`.
    pub fn not_finite(t: f64) -> Self {
        SimError::Diverged {
            t,
            what: "the state is not finite".into(),
        }
    }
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
