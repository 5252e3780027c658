//! Running one case: its files are written to a directory and loaded by the scenario
//! loader (the path a user's files take), then every law runs in every mode, and each
//! run's energy audit and port books are read back.

use super::generate::{Case, Traits, URDF_FILE};
use crate::error::SimError;
use crate::log::Log;
use crate::scenario::{Mode, Scenario, ScenarioError};
use crate::sim::simulate;
use nalgebra::DVector;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use strata_control::{ControlError, ControllerKind};
use strata_dynamics::{Data, Model};

/// How a case is integrated: continuous mode, or sampled at a control rate (Hz). The
/// plant's RK4 step is 1 ms in every mode (sampled: `1000 / rate` sub-steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CaseMode {
    /// Continuous mode, RK4 step 1 ms.
    Continuous,
    /// Sampled mode at this control rate (Hz).
    Sampled(u32),
}

impl CaseMode {
    /// `continuous`, `sampled 1000 Hz`, …
    pub fn label(self) -> String {
        match self {
            CaseMode::Continuous => "continuous".into(),
            CaseMode::Sampled(r) => format!("sampled {r} Hz"),
        }
    }
}

/// The modes every case runs in.
pub const MODES: [CaseMode; 4] = [
    CaseMode::Continuous,
    CaseMode::Sampled(1000),
    CaseMode::Sampled(200),
    CaseMode::Sampled(50),
];

/// The laws every case runs with.
pub const LAWS: [ControllerKind; 3] = [
    ControllerKind::Classical,
    ControllerKind::LocalTanks,
    ControllerKind::GlobalTank,
];

/// Why a case did not load or a run did not finish.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ErrorKind {
    /// Writing or reading the case's files failed.
    Io,
    /// TOML syntax or schema.
    Parse,
    /// The URDF was rejected.
    Urdf,
    /// The mass matrix at the initial configuration is singular (a massless moving link).
    SingularMassMatrix,
    /// A controller is undefined at the initial state: a damping ratio on a level whose
    /// task inertia is singular there.
    SingularAtStart,
    /// A controller's constructor or first evaluation failed otherwise.
    ControllerAtLoad,
    /// Another value the loader rejected.
    Invalid,
    /// The run diverged.
    Diverged,
    /// A damping ratio met a singular task inertia during the run.
    SingularTaskInertia,
    /// The controller failed otherwise during the run.
    Controller,
    /// The plant's dynamics failed during the run.
    Dynamics,
}

impl ErrorKind {
    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            ErrorKind::Io => "load: io",
            ErrorKind::Parse => "load: parse",
            ErrorKind::Urdf => "load: urdf",
            ErrorKind::SingularMassMatrix => "load: singular mass matrix",
            ErrorKind::SingularAtStart => "load: damping ratio at a singular start",
            ErrorKind::ControllerAtLoad => "load: controller",
            ErrorKind::Invalid => "load: invalid value",
            ErrorKind::Diverged => "run: diverged",
            ErrorKind::SingularTaskInertia => "run: damping ratio at a singular state",
            ErrorKind::Controller => "run: controller",
            ErrorKind::Dynamics => "run: dynamics",
        }
    }

    /// The kind of a load error.
    pub fn of_load(e: &ScenarioError) -> Self {
        match e {
            ScenarioError::Io { .. } | ScenarioError::NotFound { .. } => ErrorKind::Io,
            ScenarioError::Parse { .. } => ErrorKind::Parse,
            ScenarioError::Invalid { at, reason, .. } => {
                if at == "robot.urdf" {
                    ErrorKind::Urdf
                } else if at == "robot" && reason.contains("mass matrix") {
                    ErrorKind::SingularMassMatrix
                } else if at.starts_with("controller") && reason.contains("singular") {
                    ErrorKind::SingularAtStart
                } else if at.starts_with("controller") {
                    ErrorKind::ControllerAtLoad
                } else {
                    ErrorKind::Invalid
                }
            }
        }
    }

    /// The kind of a run's error.
    pub fn of_run(e: &SimError) -> Self {
        match e {
            SimError::Diverged { .. } => ErrorKind::Diverged,
            SimError::Control {
                source: ControlError::SingularTaskInertia { .. },
                ..
            } => ErrorKind::SingularTaskInertia,
            SimError::Control { .. } => ErrorKind::Controller,
            SimError::Dynamics { .. } => ErrorKind::Dynamics,
            SimError::InRun { source, .. } => Self::of_run(source),
        }
    }
}

/// A load or run error: its kind and message.
#[derive(Clone, Debug)]
pub struct Failure {
    /// Kind.
    pub kind: ErrorKind,
    /// The error's message.
    pub message: String,
}

/// What a finished run measured.
#[derive(Clone, Copy, Debug)]
pub struct Measure {
    /// Energy generated: the largest rise of the audited signal
    /// `total − ext_work − setpoint_work` over any interval (`summary.json`
    /// `max_energy_increase`, J).
    pub generated: f64,
    /// The sum of its rises over control periods (`energy_generated`, J; includes
    /// rounding noise).
    pub generated_sum: f64,
    /// Sampled mode: energy the port guard could not pay (`port_deficit`, J).
    pub port_deficit: f64,
    /// Sampled mode: the worst per-sample excess of the discrete port inequality,
    /// `max_k [S_c(k+1) − S_c(k) + τ_kᵀΔq − ΔU_g − ΔW_setpoints]` (J; ≤ 0 where it holds),
    /// recomputed from the log independently of the controller's books.
    pub port_margin: Option<f64>,
}

/// One law in one mode.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    /// The law.
    pub law: ControllerKind,
    /// The mode.
    pub mode: CaseMode,
    /// What it measured, or why it stopped.
    pub result: Result<Measure, Failure>,
}

/// One case: whether it loaded, and its runs.
#[derive(Clone, Debug)]
pub struct CaseOutcome {
    /// The case's seed.
    pub seed: u64,
    /// What the case contains.
    pub traits: Traits,
    /// The load error, if it did not load (then there are no runs).
    pub load_error: Option<Failure>,
    /// Load-time warnings (levels left without a free direction …).
    pub warnings: usize,
    /// Every law in every mode ([`LAWS`] × [`MODES`]).
    pub runs: Vec<RunOutcome>,
}

/// Writes the case's `robot.urdf` and `campaign-<seed>.toml` into `dir` (created if
/// needed); returns the scenario's path. `strata run` runs it as it is.
pub fn write_case(case: &Case, dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join(URDF_FILE), &case.urdf)?;
    let path = dir.join(format!("campaign-{}.toml", case.seed));
    std::fs::write(&path, &case.scenario)?;
    Ok(path)
}

/// A scratch directory for one load, removed when dropped.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes the case to a scratch directory and loads it with [`Scenario::from_file`].
pub fn load_case(case: &Case) -> Result<Scenario, Failure> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir().join(format!(
        "strata-campaign-{}-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed),
        case.seed
    ));
    let scratch = Scratch(dir);
    let path = write_case(case, &scratch.0).map_err(|e| Failure {
        kind: ErrorKind::Io,
        message: format!("{}: {e}", scratch.0.display()),
    })?;
    Scenario::from_file(&path).map_err(|e| Failure {
        kind: ErrorKind::of_load(&e),
        message: e.to_string(),
    })
}

/// The scenario set up for `mode`: control rate and sub-steps for a 1 ms RK4 step, every
/// period logged (the port margin reads every sample).
pub fn scenario_for(sc: &Scenario, mode: CaseMode) -> (Scenario, Mode) {
    let mut s = sc.clone();
    s.log_every = 1;
    match mode {
        CaseMode::Continuous => {
            s.control_rate = 1000.0;
            s.substeps = 1;
            (s, Mode::Continuous)
        }
        CaseMode::Sampled(rate) => {
            s.control_rate = f64::from(rate);
            s.substeps = (1000 / rate.max(1)).max(1) as usize;
            (s, Mode::Sampled)
        }
    }
}

/// Loads the case and runs every law in every mode.
pub fn run_case(case: &Case) -> CaseOutcome {
    let mut out = CaseOutcome {
        seed: case.seed,
        traits: case.traits.clone(),
        load_error: None,
        warnings: 0,
        runs: Vec::new(),
    };
    let sc = match load_case(case) {
        Ok(sc) => sc,
        Err(f) => {
            out.load_error = Some(f);
            return out;
        }
    };
    out.warnings = sc.warnings.len();
    for mode in MODES {
        let (s, m) = scenario_for(&sc, mode);
        for law in LAWS {
            let result = simulate(&s, law, m, &mut |_| {})
                .map(|run| Measure {
                    generated: run.summary.max_energy_increase,
                    generated_sum: run.summary.energy_generated,
                    port_deficit: run.summary.port_deficit,
                    port_margin: (m == Mode::Sampled).then(|| port_margin(&s.model, &run.log)),
                })
                .map_err(|e| Failure {
                    kind: ErrorKind::of_run(&e),
                    message: e.to_string(),
                });
            out.runs.push(RunOutcome { law, mode, result });
        }
    }
    out
}

/// The worst per-sample excess of the port inequality in a sampled run's log (every
/// period and the final sample logged):
/// `S_c(k+1) − S_c(k) + τ_kᵀ(q_{k+1} − q_k) − (U_g(q_{k+1}) − U_g(q_k))`, less the
/// set-point work booked between the samples. `S_c` is the logged `total` less
/// `kinetic`: potentials, tanks and the port reserve. `−∞` for a log of fewer than two
/// rows.
pub fn port_margin(model: &Model, log: &Log) -> f64 {
    let n = model.nv();
    let col = |name: &str| log.index(name);
    let (Some(q0), Some(tau0), Some(sp), Some(total), Some(kinetic)) = (
        col("q_1"),
        col("tau_1"),
        col("setpoint_work"),
        col("total"),
        col("kinetic"),
    ) else {
        return f64::NAN;
    };
    let mut data = Data::new(model);
    let zero = DVector::zeros(n);
    let mut q = DVector::zeros(n);
    let mut gravity_potential = |row: &[f64]| {
        q.as_mut_slice().copy_from_slice(&row[q0..q0 + n]);
        match strata_dynamics::update_kinematics(model, &mut data, &q, &zero) {
            Ok(()) => strata_dynamics::potential_energy(model, &data),
            Err(_) => f64::NAN,
        }
    };
    let storage = |row: &[f64]| row[total] - row[kinetic];
    let mut worst = f64::NEG_INFINITY;
    let rows = log.rows();
    let mut prev: Option<(f64, f64)> = None;
    for k in 0..rows {
        let row = log.row(k);
        let u = gravity_potential(row);
        if let Some((s0, u0)) = prev {
            let last = log.row(k - 1);
            let delivered: f64 = (0..n)
                .map(|j| last[tau0 + j] * (row[q0 + j] - last[q0 + j]))
                .sum::<f64>()
                - (u - u0);
            let excess = storage(row) - s0 + delivered - (row[sp] - last[sp]);
            worst = worst.max(excess);
        }
        prev = Some((storage(row), u));
    }
    worst
}
