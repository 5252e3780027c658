//! `Scenario` (a validated scenario file or an embedded scenario) and `simulate`, which
//! runs it with the GIL released and returns the log and the summary.

use crate::arrays::vec_out;
use crate::controller::Controller;
use crate::errors::{err, scenario_err, sim_err, strata};
use crate::robot::Robot;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use strata_sim::{Mode, Scenario as RustScenario};

/// Names of the embedded scenarios.
pub fn embedded_names() -> Vec<&'static str> {
    strata_sim::EMBEDDED.iter().map(|(n, _)| *n).collect()
}

/// A validated scenario: robot, hierarchy, gains, tanks, schedules, loads and rates.
#[pyclass(module = "strata_control", frozen)]
pub struct Scenario {
    pub(crate) inner: RustScenario,
}

fn parse_mode(mode: &str) -> PyResult<Mode> {
    match mode {
        "continuous" => Ok(Mode::Continuous),
        "sampled" => Ok(Mode::Sampled),
        _ => Err(strata(format!(
            "mode: expected 'continuous' or 'sampled', got '{mode}'"
        ))),
    }
}

#[pymethods]
impl Scenario {
    /// Loads a scenario file, or an embedded scenario by name (`EMBEDDED_SCENARIOS`).
    #[staticmethod]
    fn load(path_or_name: std::path::PathBuf) -> PyResult<Self> {
        let arg = path_or_name.to_string_lossy();
        Ok(Self {
            inner: RustScenario::load(&arg).map_err(scenario_err)?,
        })
    }

    /// Parses and validates TOML text (`base`: the directory relative URDF paths start
    /// from).
    #[staticmethod]
    #[pyo3(signature = (text, base=None, origin="<string>"))]
    fn from_toml(text: &str, base: Option<std::path::PathBuf>, origin: &str) -> PyResult<Self> {
        Ok(Self {
            inner: RustScenario::from_toml_str(text, origin, base.as_deref())
                .map_err(scenario_err)?,
        })
    }

    /// Name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Simulated time (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// Integration mode of the file: "continuous" or "sampled".
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode.name()
    }

    /// The controllers the file runs by default.
    #[getter]
    fn controllers(&self) -> Vec<&'static str> {
        self.inner
            .controllers
            .iter()
            .map(|k| strata_sim::controller_name(*k))
            .collect()
    }

    /// Control rate (Hz).
    #[getter]
    fn control_rate(&self) -> f64 {
        self.inner.control_rate
    }

    /// RK4 steps per control period.
    #[getter]
    fn substeps(&self) -> usize {
        self.inner.substeps
    }

    /// Level names, highest priority first.
    #[getter]
    fn level_names(&self) -> Vec<String> {
        self.inner.levels.iter().map(|l| l.name.clone()).collect()
    }

    /// Warnings found when the scenario was loaded.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// Initial configuration.
    #[getter]
    fn q0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.q0.as_slice())
    }

    /// Initial velocity.
    #[getter]
    fn qd0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.qd0.as_slice())
    }

    /// The scenario's robot (with its gravity).
    #[getter]
    fn robot(&self) -> Robot {
        Robot::new(self.inner.model.clone())
    }

    /// A controller of the scenario's hierarchy, gains, tanks and control period.
    #[pyo3(signature = (law="local"))]
    fn controller(&self, law: &str) -> PyResult<Controller> {
        let kind = strata_sim::parse_controller(law).ok_or_else(|| {
            strata(format!(
                "law: expected 'classical', 'local' or 'global', got '{law}'"
            ))
        })?;
        let config = self.inner.controller_config(kind);
        Controller::from_config(self.inner.model.clone(), config)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}', robot='{}', levels={}, duration={})",
            self.inner.name,
            self.inner.robot,
            self.inner.levels.len(),
            self.inner.duration
        )
    }
}

/// Runs `scenario` with one controller; returns `(columns, rows, summary_json)`.
#[pyfunction]
#[pyo3(signature = (scenario, controller, mode=None))]
pub fn simulate_native<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    controller: &str,
    mode: Option<&str>,
) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>, String)> {
    let kind = strata_sim::parse_controller(controller).ok_or_else(|| {
        strata(format!(
            "controller: expected 'classical', 'local' or 'global', got '{controller}'"
        ))
    })?;
    let mode = match mode {
        Some(m) => parse_mode(m)?,
        None => scenario.inner.mode,
    };
    let sc = &scenario.inner;
    let run = py
        .detach(|| strata_sim::simulate(sc, kind, mode, &mut |_| {}))
        .map_err(sim_err)?;
    let log = &run.log;
    let cols = log.columns().len();
    let rows = log.rows();
    let table = Array2::from_shape_fn((rows, cols), |(i, j)| log.row(i)[j]);
    let summary = serde_json::to_string(&run.summary).map_err(err)?;
    Ok((
        log.columns().to_vec(),
        PyArray2::from_owned_array(py, table),
        summary,
    ))
}
