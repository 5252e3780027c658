//! The Python exceptions: `StrataError` (a `ValueError`) for every error of the library
//! and of the inputs, `ScenarioError` and `SimulationError` below it.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    strata_control,
    StrataError,
    PyValueError,
    "An error of Strata: invalid input (array length, dtype, layout, non-finite values), unknown frame or joint, invalid gains or tanks, or a failure of the dynamics or the controller. A ValueError; the message is the library's."
);
create_exception!(
    strata_control,
    ScenarioError,
    StrataError,
    "A scenario that cannot be loaded: not found, a TOML error, or an invalid value (the message names the place)."
);
create_exception!(
    strata_control,
    SimulationError,
    StrataError,
    "A simulation that failed: the controller or the dynamics at some time, or a diverged run."
);

/// A `StrataError` with `msg`.
pub fn strata(msg: impl Into<String>) -> PyErr {
    StrataError::new_err(msg.into())
}

/// Maps a library error to a `StrataError` with its message.
pub fn err<E: std::fmt::Display>(e: E) -> PyErr {
    strata(e.to_string())
}

/// Maps a scenario error to a `ScenarioError` with its message.
pub fn scenario_err(e: strata_sim::ScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// Maps a simulation error to a `SimulationError` with its message.
pub fn sim_err(e: strata_sim::SimError) -> PyErr {
    SimulationError::new_err(e.to_string())
}
