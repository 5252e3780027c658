//! `Controller`: one of the three laws on a robot and a hierarchy, validated at
//! construction; `step(q, qd)` → τ; the energy report as arrays; set-points, gains and
//! the control period changed between steps.

use crate::arrays::{read_into, read_vector, vec_out};
use crate::errors::{err, strata};
use crate::robot::Robot;
use crate::spec;
use nalgebra::DVector;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Mutex, MutexGuard};
use strata_control::{
    Clutch, Controller as RustController, ControllerConfig, ControllerKind, Damping, TankParams,
};

/// A hierarchical impedance controller (law "classical", "local" or "global").
#[pyclass(module = "strata_control")]
pub struct Controller {
    inner: Mutex<RustController>,
    q: DVector<f64>,
    qd: DVector<f64>,
    names: Vec<String>,
}

fn parse_law(law: &str) -> PyResult<ControllerKind> {
    strata_sim::parse_controller(law).ok_or_else(|| {
        strata(format!(
            "law: expected 'classical', 'local' or 'global', got '{law}'"
        ))
    })
}

fn law_name(kind: ControllerKind) -> &'static str {
    strata_sim::controller_name(kind)
}

fn parse_clutch(clutch: &str, band: Option<f64>) -> PyResult<Clutch> {
    match (clutch, band) {
        ("hard", None) => Ok(Clutch::Hard),
        ("hard", Some(_)) => Err(strata("clutch_band: only for clutch='smooth'")),
        ("smooth", Some(band)) => Ok(Clutch::Smooth { band }),
        ("smooth", None) => Err(strata("clutch='smooth' needs clutch_band (J)")),
        (other, _) => Err(strata(format!(
            "clutch: expected 'hard' or 'smooth', got '{other}'"
        ))),
    }
}

/// The hierarchy's description: `obj.to_spec()` if it has one, else `obj` itself.
fn hierarchy_spec<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    if obj.hasattr("to_spec")? {
        obj.call_method0("to_spec")
    } else {
        Ok(obj.clone())
    }
}

/// `tanks`: per level (local law) or one (global law).
fn apply_tanks(
    kind: ControllerKind,
    config: &mut ControllerConfig,
    tanks: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let Some(tanks) = tanks.filter(|t| !t.is_none()) else {
        return Ok(());
    };
    match kind {
        ControllerKind::LocalTanks => {
            let list = tanks.cast::<PyList>().map_err(|_| {
                strata("tanks: the local-tank law takes a list with one Tank (or None) per level")
            })?;
            if list.len() != config.levels.len() {
                return Err(strata(format!(
                    "tanks: expected one entry per level ({}), got {}",
                    config.levels.len(),
                    list.len()
                )));
            }
            for (i, (t, level)) in list.iter().zip(config.levels.iter_mut()).enumerate() {
                level.tank = spec::optional_tank(Some(&t), &format!("level {} tank", i + 1))?;
            }
        }
        ControllerKind::GlobalTank => {
            config.global_tank = spec::optional_tank(Some(tanks), "global tank")?;
        }
        ControllerKind::Classical => {
            return Err(strata("tanks: the classical law has no tanks"));
        }
    }
    Ok(())
}

/// The global tank a scenario file would take when none is given: the sum of the
/// levels' tanks, if every level ≥ 2 has one.
fn summed_tank(levels: &[Option<TankParams>]) -> Option<TankParams> {
    let rest = levels.get(1..)?;
    if rest.is_empty() || rest.iter().any(Option::is_none) {
        return None;
    }
    Some(rest.iter().flatten().fold(
        TankParams {
            initial: 0.0,
            max: 0.0,
            min: 0.0,
        },
        |a, t| TankParams {
            initial: a.initial + t.initial,
            max: a.max + t.max,
            min: a.min + t.min,
        },
    ))
}

impl Controller {
    /// A controller from a configuration (validated by the constructor).
    pub(crate) fn from_config(
        model: strata_dynamics::Model,
        config: ControllerConfig,
    ) -> PyResult<Self> {
        let n = model.nv();
        let names = config.levels.iter().map(|l| l.name.clone()).collect();
        let ctrl = RustController::new(model, config).map_err(err)?;
        Ok(Self {
            inner: Mutex::new(ctrl),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            names,
        })
    }

    fn lock(&self) -> MutexGuard<'_, RustController> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn level(&self, level: usize) -> PyResult<()> {
        if level >= self.names.len() {
            return Err(strata(format!(
                "level {level}: the hierarchy has levels 0..{} (0-based)",
                self.names.len()
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl Controller {
    /// Builds and validates a controller; see the type stubs for the arguments.
    #[new]
    #[pyo3(signature = (robot, hierarchy, law="local", *, tanks=None, global_tank=None,
        period=1e-3, clutch="hard", clutch_band=None, residual_damping=1.0, rank_tol=None,
        coupling_limit=strata_control::DEFAULT_COUPLING_LIMIT, q0=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: PyRef<'_, Robot>,
        hierarchy: &Bound<'_, PyAny>,
        law: &str,
        tanks: Option<&Bound<'_, PyAny>>,
        global_tank: Option<&Bound<'_, PyAny>>,
        period: f64,
        clutch: &str,
        clutch_band: Option<f64>,
        residual_damping: f64,
        rank_tol: Option<f64>,
        coupling_limit: f64,
        q0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let kind = parse_law(law)?;
        let model = robot.model.clone();
        let n = model.nv();
        let q0 = q0.map(|q| read_vector(q, "q0", n)).transpose()?;
        let spec = hierarchy_spec(hierarchy)?;
        let levels = spec::levels(&model, &spec, q0.as_ref())?;
        let level_tanks: Vec<Option<TankParams>> = levels.iter().map(|l| l.tank).collect();
        let mut config = ControllerConfig::new(kind, levels);
        config.clutch = parse_clutch(clutch, clutch_band)?;
        config.period = period;
        config.residual_damping = residual_damping;
        config.coupling_limit = coupling_limit;
        if let Some(t) = rank_tol {
            config.rank_tol = t;
        }
        if kind == ControllerKind::GlobalTank {
            let own = match hierarchy.getattr("global_tank") {
                Ok(t) if !t.is_none() => Some(t),
                _ => None,
            };
            config.global_tank = match global_tank.filter(|t| !t.is_none()).or(own.as_ref()) {
                Some(t) => spec::optional_tank(Some(t), "global tank")?,
                None => summed_tank(&level_tanks),
            };
        } else if global_tank.is_some_and(|t| !t.is_none()) {
            return Err(strata("global_tank: only for law='global'"));
        }
        apply_tanks(kind, &mut config, tanks)?;
        if kind != ControllerKind::LocalTanks {
            for l in &mut config.levels {
                l.tank = None;
            }
        }
        Self::from_config(model, config)
    }

    /// One control cycle: evaluates the law at (q, q̇), settles the port (tank laws),
    /// advances x̂ and the tanks by the period; returns τ.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into(q, "q", self.q.as_mut_slice())?;
        read_into(qd, "qd", self.qd.as_mut_slice())?;
        let mut c = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let tau = c.step(&self.q, &self.qd).map_err(err)?;
        Ok(vec_out(py, tau.as_slice()))
    }

    /// The first half of `step`: evaluates the law and settles the port, without
    /// advancing the controller state; returns τ.
    fn sample<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into(q, "q", self.q.as_mut_slice())?;
        read_into(qd, "qd", self.qd.as_mut_slice())?;
        let mut c = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let tau = c.sample(&self.q, &self.qd).map_err(err)?;
        Ok(vec_out(py, tau.as_slice()))
    }

    /// The second half of `step`: advances x̂ and the tanks by one period.
    fn advance(&self) {
        self.lock().advance();
    }

    /// Benchmark aid (`python/bench/step_speed.py`): `steps` calls of the Rust step along
    /// the rows of `q` and `qd` (cycled), inside Rust, with no Python call in between;
    /// returns the mean time per step in µs. The controller state advances as with `step`.
    fn _time_steps(
        &mut self,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        steps: usize,
    ) -> PyResult<f64> {
        let (qm, qdm) = (
            crate::arrays::read_matrix(q, "q")?,
            crate::arrays::read_matrix(qd, "qd")?,
        );
        let n = self.q.len();
        if qm.ncols() != n || qdm.shape() != qm.shape() || qm.nrows() == 0 {
            return Err(strata(format!("q, qd: expected two m × {n} arrays")));
        }
        let rows: Vec<(DVector<f64>, DVector<f64>)> = (0..qm.nrows())
            .map(|i| (qm.row(i).transpose(), qdm.row(i).transpose()))
            .collect();
        let mut c = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let t0 = std::time::Instant::now();
        for k in 0..steps {
            let (q, qd) = &rows[k % rows.len()];
            std::hint::black_box(c.step(std::hint::black_box(q), qd).map_err(err)?);
        }
        Ok(t0.elapsed().as_secs_f64() / steps.max(1) as f64 * 1e6)
    }

    /// The energy report of the last evaluation.
    fn report(&self, py: Python<'_>) -> PyResult<EnergyReport> {
        EnergyReport::from(py, &self.lock())
    }

    /// Forgets x̂, refills the tanks, clears the port's books.
    fn reset(&self) {
        self.lock().reset();
    }

    /// Changes the set-point of `task` on `level` (0-based); rotations: 3 × 3.
    fn set_target(&self, level: usize, task: usize, target: &Bound<'_, PyAny>) -> PyResult<()> {
        self.level(level)?;
        let v = if let Ok(m) = crate::arrays::read_matrix(target, "target") {
            m.transpose().iter().copied().collect()
        } else {
            crate::arrays::read_any_vector(target, "target")?
        };
        self.lock().set_target(level, task, &v).map_err(err)
    }

    /// The current set-point of every task of `level` (concatenated coordinates).
    fn target<'py>(&self, py: Python<'py>, level: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.level(level)?;
        Ok(vec_out(py, self.lock().levels()[level].target().as_slice()))
    }

    /// Changes the stiffness of `task` on `level` (0-based): a number, a diagonal, a
    /// matrix or a `Unilateral`.
    fn set_stiffness(
        &self,
        level: usize,
        task: usize,
        stiffness: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        self.level(level)?;
        let s = if stiffness.hasattr("to_spec")? {
            stiffness.call_method0("to_spec")?
        } else {
            stiffness.clone()
        };
        let k = spec::stiffness(
            &s,
            &format!("level {} task {} stiffness", level + 1, task + 1),
        )?;
        self.lock().set_stiffness(level, task, &k).map_err(err)
    }

    /// Changes the damping of `level` (0-based): `damping` (number, diagonal or matrix)
    /// or `damping_ratio`.
    #[pyo3(signature = (level, damping=None, damping_ratio=None))]
    fn set_damping(
        &self,
        level: usize,
        damping: Option<&Bound<'_, PyAny>>,
        damping_ratio: Option<f64>,
    ) -> PyResult<()> {
        self.level(level)?;
        let dim = self.lock().levels()[level].x_dot().len();
        let what = format!("level {} damping", level + 1);
        let d: Damping = spec::damping_of(damping, damping_ratio, dim, &what)?;
        self.lock().set_damping(level, &d).map_err(err)
    }

    /// Control period h (s): the state advances by h per `step`.
    #[getter]
    fn period(&self) -> f64 {
        self.lock().period()
    }

    #[setter]
    fn set_period(&self, period: f64) -> PyResult<()> {
        self.lock().set_period(period).map_err(err)
    }

    /// The control law: "classical", "local" or "global".
    #[getter]
    fn law(&self) -> &'static str {
        law_name(self.lock().kind())
    }

    /// Number of degrees of freedom.
    #[getter]
    fn nv(&self) -> usize {
        self.q.len()
    }

    /// Level names, highest priority first.
    #[getter]
    fn level_names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// The last torque.
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.lock().torque().as_slice())
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(law='{}', levels={:?}, period={})",
            self.law(),
            self.names,
            self.period()
        )
    }
}

/// The energies of the last evaluation: per level (arrays, highest priority first) and
/// totals. Levels without a tank have tank 0, α 0 and β 1.
#[pyclass(module = "strata_control", frozen, get_all)]
pub struct EnergyReport {
    /// Kinetic energy ½ vᵢᵀ Λᵢ vᵢ in each level's directions (J).
    kinetic: Py<PyArray1<f64>>,
    /// Potential Vᵢ (J; at x̂ᵢ for tank levels).
    potential: Py<PyArray1<f64>>,
    /// Local tank energy Eᵢ (J).
    tank: Py<PyArray1<f64>>,
    /// Local tank rate Ėᵢ (W).
    tank_rate: Py<PyArray1<f64>>,
    /// Level energy Sᵢ = kineticᵢ + potentialᵢ + tankᵢ (J).
    level_energy: Py<PyArray1<f64>>,
    /// Clutch βᵢ.
    beta: Py<PyArray1<f64>>,
    /// Overflow valve αᵢ.
    alpha: Py<PyArray1<f64>>,
    /// Rank of each level's free directions.
    rank: Py<PyArray1<i64>>,
    /// Task error ‖xᵢ ⊖ xᵢᵈ‖ (a unilateral task: the violation of its bound).
    error: Py<PyArray1<f64>>,
    /// Deviation ‖x̂ᵢ ⊖ xᵢ‖ (0 without tank dynamics).
    deviation: Py<PyArray1<f64>>,
    /// Σ kinetic (J).
    kinetic_total: f64,
    /// Σ potential (J).
    potential_total: f64,
    /// Energy in all tanks, local and global (J).
    tank_total: f64,
    /// Controller storage: potentials + tanks + port reserve (J).
    storage: f64,
    /// Port reserve (J).
    port_reserve: f64,
    /// Port guard scale γ ∈ [0, 1].
    port_scale: f64,
    /// Energy the port guard paid so far (J).
    port_paid: f64,
    /// Energy generated at the port that nothing could pay (J).
    port_deficit: f64,
    /// Global tank: dict(energy, rate, alpha, beta, switches), or None.
    global_tank: Option<Py<PyDict>>,
    /// The torque τ.
    torque: Py<PyArray1<f64>>,
}

impl EnergyReport {
    fn from(py: Python<'_>, c: &RustController) -> PyResult<Self> {
        let r = c.report();
        let lv = r.levels();
        let col = |f: &dyn Fn(&strata_control::LevelState) -> f64| -> Py<PyArray1<f64>> {
            let v: Vec<f64> = lv.iter().map(f).collect();
            vec_out(py, &v).unbind()
        };
        let global_tank = match r.global_tank() {
            Some(t) => {
                let d = PyDict::new(py);
                d.set_item("energy", t.energy)?;
                d.set_item("rate", t.rate)?;
                d.set_item("alpha", t.alpha)?;
                d.set_item("beta", t.beta)?;
                d.set_item("switches", t.switches)?;
                Some(d.unbind())
            }
            None => None,
        };
        let ranks: Vec<i64> = lv.iter().map(|l| l.rank() as i64).collect();
        Ok(Self {
            kinetic: col(&|l| l.kinetic()),
            potential: col(&|l| l.potential()),
            tank: col(&|l| l.tank()),
            tank_rate: col(&|l| l.tank_rate()),
            level_energy: col(&|l| l.level_energy()),
            beta: col(&|l| l.beta()),
            alpha: col(&|l| l.alpha()),
            rank: PyArray1::from_vec(py, ranks).unbind(),
            error: col(&|l| l.error()),
            deviation: col(&|l| l.deviation()),
            kinetic_total: r.kinetic(),
            potential_total: r.potential(),
            tank_total: r.tank_energy(),
            storage: r.storage(),
            port_reserve: r.port_reserve(),
            port_scale: r.port_scale(),
            port_paid: r.port_paid(),
            port_deficit: r.port_deficit(),
            global_tank,
            torque: vec_out(py, r.torque().as_slice()).unbind(),
        })
    }
}

#[pymethods]
impl EnergyReport {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "EnergyReport(levels={}, kinetic_total={:.6e}, potential_total={:.6e}, tank_total={:.6e}, storage={:.6e})",
            self.kinetic.bind(py).len().unwrap_or(0),
            self.kinetic_total,
            self.potential_total,
            self.tank_total,
            self.storage
        )
    }
}
