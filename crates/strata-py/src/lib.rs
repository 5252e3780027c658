//! # strata-py
//!
//! The native part of the Python package `strata_control` (module
//! `strata_control._native`, built by maturin from `python/pyproject.toml`): robots and
//! their dynamics ([`robot`]), hierarchies parsed from the Python package's plain
//! descriptions ([`spec`]), controllers and their energy report ([`controller`]),
//! scenarios and closed-loop simulations ([`scenario`]). Arrays cross the boundary as
//! NumPy `float64` ([`arrays`]); every Rust error becomes a Python exception deriving from
//! `StrataError` (a `ValueError`) with the Rust message ([`errors`]).

pub mod arrays;
pub mod controller;
pub mod errors;
pub mod robot;
pub mod scenario;
pub mod spec;

use pyo3::prelude::*;

/// The extension module `strata_control._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("StrataError", py.get_type::<errors::StrataError>())?;
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<controller::EnergyReport>()?;
    m.add_class::<scenario::Scenario>()?;
    m.add_function(wrap_pyfunction!(scenario::simulate_native, m)?)?;
    m.add("EMBEDDED_SCENARIOS", scenario::embedded_names())?;
    Ok(())
}
