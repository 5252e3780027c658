//! The closed loop of eq. (1), `M q̈ + C q̇ + g = τ + τ_ext`, with one controller, by
//! fixed-step classical Runge–Kutta (RK4), in two modes:
//!
//! - [`Mode::Continuous`]: the RK4 state is `(q, q̇, controller state, ext_work)`; every
//!   stage reads the stage's controller state (`x̂_i`, tank energies) into the
//!   controller, evaluates the law and its state derivative. The clutch β is latched at
//!   the start of a step and released after it (β is discontinuous in E); the overflow
//!   valve and the `E ≥ 0` bound on β are evaluated in every stage; the controller's
//!   period is set to the RK4 step (the horizon of that bound). After each step the
//!   tanks are clamped to `[0, E_max]` and the energy the clamp moved is recorded.
//! - [`Mode::Sampled`]: the controller runs at the control rate with
//!   [`Controller::step`] (explicit Euler on its state), its torque is held (zero-order
//!   hold) while the plant is integrated with `substeps` RK4 steps per period.
//!
//! In both modes the external power `q̇ᵀτ_ext` is integrated as a state of the same
//! RK4 (`ext_work`), so that the energy audit `total − ext_work` compares like with like.
//! The audit runs on every control period (not only on logged rows).

use crate::log::{Audit, Log};
use crate::scenario::{controller_name, external_torque, Mode, Scenario};
use nalgebra::{DVector, Matrix6xX};
use serde::Serialize;
use std::time::Instant;
use strata_control::{ControlError, Controller, ControllerKind};
use strata_dynamics::{Data, DynamicsError, Model};
use strata_linalg::strided::{self, MatMut, MatRef};

/// Per-step rises of the audited energy below this (J) are integration noise: they do
/// not open an active interval (they still count in `energy_generated`).
pub const NOISE_THRESHOLD: f64 = 1e-9;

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

type SimResult<T> = std::result::Result<T, SimError>;

/// Per-level results of a run.
#[derive(Clone, Debug, Serialize)]
pub struct LevelSummary {
    /// Level number (1 = highest).
    pub level: usize,
    /// Level name.
    pub name: String,
    /// Largest level energy `S_i` (J).
    pub max_level_energy: f64,
    /// Largest rise of `S_i` over any interval (J).
    pub max_level_energy_increase: f64,
    /// Sum of the rises of `S_i` (J).
    pub level_energy_generated: f64,
    /// Intervals where `S_i` rises by more than the noise threshold per control period.
    pub active_intervals: Vec<[f64; 2]>,
    /// `S_i` at the start and at the end (J).
    pub initial_level_energy: f64,
    /// `S_i` at the end (J).
    pub final_level_energy: f64,
    /// `‖x_i − x_i^d‖` at the end.
    pub final_error: f64,
    /// Largest `‖x̂_i − x_i‖`.
    pub max_deviation: f64,
    /// Smallest local tank energy (J; null without a local tank).
    pub min_tank: Option<f64>,
    /// Clutch switches (local tank).
    pub beta_switches: u64,
    /// Smallest and largest rank used.
    pub rank_min: usize,
    /// Largest rank used.
    pub rank_max: usize,
    /// Last logged time at which `‖x_i − x_i^d‖` exceeds 2 % of its initial value (s;
    /// null for unilateral or rotation levels, or a zero initial error).
    pub settling_time: Option<f64>,
    /// Largest overshoot: how far the error goes past zero along its initial direction,
    /// relative to the initial error (null as for `settling_time`).
    pub overshoot: Option<f64>,
}

/// Settling time (2 % band) and overshoot of level `lvl` (1-based) from the logged task
/// coordinates and set-points; `None` for levels with a rotation or a unilateral task.
fn settling(
    log: &Log,
    lvl: usize,
    coord_lens: &[usize],
    sc: &Scenario,
) -> (Option<f64>, Option<f64>) {
    let def = &sc.levels[lvl - 1];
    let plain = def.tasks.iter().all(|t| {
        !matches!(t.stiffness, strata_control::Stiffness::Unilateral { .. })
            && !matches!(t.kind, crate::scenario::TaskKind::Orientation { .. })
    });
    let m = coord_lens[lvl - 1];
    if !plain || m == 0 || log.rows() == 0 {
        return (None, None);
    }
    let t = log.column("t").unwrap_or_default();
    let cols: Vec<(Vec<f64>, Vec<f64>)> = (1..=m)
        .map(|k| {
            (
                log.column(&format!("x_{lvl}_{k}")).unwrap_or_default(),
                log.column(&format!("xd_{lvl}_{k}")).unwrap_or_default(),
            )
        })
        .collect();
    // (One error buffer for all rows: this runs over every logged step.)
    let err = |r: usize, e: &mut Vec<f64>| {
        e.clear();
        e.extend(cols.iter().map(|(x, xd)| x[r] - xd[r]));
    };
    let mut e0 = Vec::with_capacity(m);
    err(0, &mut e0);
    let n0 = e0.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n0 < 1e-12 {
        return (None, None);
    }
    let mut settle = 0.0;
    let mut over: f64 = 0.0;
    let mut e = Vec::with_capacity(m);
    for (r, &tr) in t.iter().enumerate() {
        err(r, &mut e);
        let norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.02 * n0 {
            settle = tr;
        }
        let along: f64 = e.iter().zip(&e0).map(|(a, b)| a * b).sum::<f64>() / n0;
        over = over.max(-along / n0);
    }
    (Some(settle), Some(over))
}

/// The integrator's own energy error: the unforced robot, τ = g(q) (gravity compensated,
/// so `½ q̇ᵀMq̇` is conserved), no controller, same RK4 step.
#[derive(Clone, Debug, Serialize)]
pub struct IntegratorCheck {
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 step (s).
    pub step: f64,
    /// Initial kinetic energy (J).
    pub initial_kinetic: f64,
    /// `max |E(t) − E(0)|` (J).
    pub max_abs_error: f64,
    /// The same relative to `E(0)`.
    pub max_rel_error: f64,
    /// `E(T) − E(0)` (J).
    pub final_error: f64,
}

/// `summary.json` of one run.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `classical`, `local` or `global`.
    pub controller: String,
    /// `continuous` or `sampled`.
    pub mode: String,
    /// Simulated time (s).
    pub duration: f64,
    /// Control rate (Hz).
    pub control_rate: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// RK4 step (s).
    pub integration_step: f64,
    /// Logged every k-th control period.
    pub log_every: usize,
    /// Number of RK4 steps taken.
    pub steps: usize,
    /// Wall time of the simulation loop (s).
    pub wall_time_s: f64,
    /// Sum of the increases of `total − ext_work − setpoint_work` over control periods (J).
    pub energy_generated: f64,
    /// The same, only counting rises above the noise threshold (J).
    pub energy_generated_above_noise: f64,
    /// Largest rise of `total − ext_work − setpoint_work` over any interval (J).
    pub max_energy_increase: f64,
    /// Merged intervals `[t0, t1]` where it rises by more than `noise_threshold` per
    /// control period.
    pub active_intervals: Vec<[f64; 2]>,
    /// The noise threshold (J per control period).
    pub noise_threshold: f64,
    /// Total storage `S` at the start and the end (J).
    pub initial_total: f64,
    /// `S` at the end (J).
    pub final_total: f64,
    /// `∫ q̇ᵀ τ_ext dt` (J).
    pub ext_work: f64,
    /// Energy put in by set-point changes (jumps of the potentials, J).
    pub setpoint_work: f64,
    /// Energy added to tanks by clamping to `[0, E_max]` after RK4 steps (J, ≥ 0).
    pub clamp_added: f64,
    /// Energy removed by that clamping (J, ≥ 0).
    pub clamp_removed: f64,
    /// Smallest global tank energy (J; null without).
    pub min_global_tank: Option<f64>,
    /// Global clutch switches.
    pub global_beta_switches: u64,
    /// Whether a residual (damping-only) level was added.
    pub residual_level: bool,
    /// The integrator's energy error on the unforced robot (filled by the caller).
    pub integrator_energy_error: Option<IntegratorCheck>,
    /// Per level.
    pub levels: Vec<LevelSummary>,
}

/// One finished run.
#[derive(Debug)]
pub struct Run {
    /// Controller.
    pub kind: ControllerKind,
    /// Mode.
    pub mode: Mode,
    /// Logged rows.
    pub log: Log,
    /// Results.
    pub summary: Summary,
}

/// The plant of eq. (1) on the scenario's model.
///
/// In [`Mode::Continuous`] every stage evaluates the controller at the stage state first,
/// and the controller knows the model exactly (the paper's idealised system), so its
/// rigid-body terms at that state are the plant's: [`Plant::accel_from_controller`]
/// solves `M q̈ = τ + τ_ext − C q̇ − g` with the controller's factor of `M`, its `C q̇`
/// and `g`, and frame loads use its kinematics, instead of a second pass over the same
/// model (13 % of a stage's instructions on `paper-sim`). In [`Mode::Sampled`] the plant is integrated at
/// states the controller never sees and runs its own pass ([`Plant::load`],
/// [`Plant::accel`]).
struct Plant<'a> {
    model: &'a Model,
    data: Data,
    jac: Matrix6xX<f64>,
    tau_ext: DVector<f64>,
    tau_tot: DVector<f64>,
}

impl<'a> Plant<'a> {
    fn new(model: &'a Model) -> Self {
        let n = model.nv();
        Self {
            model,
            data: Data::new(model),
            jac: Matrix6xX::zeros(n),
            tau_ext: DVector::zeros(n),
            tau_tot: DVector::zeros(n),
        }
    }

    /// Own kinematics at `(q, q̇)` and `τ_ext(t)`; returns the port power `q̇ᵀτ_ext`.
    fn load(
        &mut self,
        sc: &Scenario,
        t: f64,
        q: &DVector<f64>,
        qd: &DVector<f64>,
    ) -> SimResult<f64> {
        strata_dynamics::update_kinematics(self.model, &mut self.data, q, qd)
            .map_err(|e| SimError::Dynamics { t, source: e })?;
        load_external(
            sc,
            self.model,
            &self.data,
            t,
            qd,
            &mut self.jac,
            &mut self.tau_ext,
        )
    }

    /// `τ_ext(t)` from the kinematics the controller computed at `(q, q̇)` (same model,
    /// same state); returns the port power `q̇ᵀτ_ext`.
    fn load_from_controller(
        &mut self,
        sc: &Scenario,
        t: f64,
        ctrl: &Controller,
        qd: &DVector<f64>,
    ) -> SimResult<f64> {
        load_external(
            sc,
            self.model,
            ctrl.dynamics(),
            t,
            qd,
            &mut self.jac,
            &mut self.tau_ext,
        )
    }

    /// `q̈` for the kinematics of the last [`Plant::load`] and torque `τ + τ_ext`.
    fn accel(&mut self, t: f64, tau: &DVector<f64>) -> SimResult<()> {
        self.tau_tot.copy_from(tau);
        self.tau_tot += &self.tau_ext;
        strata_dynamics::forward_dynamics(self.model, &mut self.data, &self.tau_tot)
            .map_err(|e| SimError::Dynamics { t, source: e })
    }

    /// `q̈ = M⁻¹ (τ + τ_ext − C q̇ − g)` from the rigid-body terms of the controller's
    /// last evaluation (at the state of the last [`Plant::load_from_controller`]).
    fn accel_from_controller(
        &mut self,
        t: f64,
        tau: &DVector<f64>,
        ctrl: &Controller,
    ) -> SimResult<()> {
        let terms = ctrl.dynamics();
        let cq = ctrl.hierarchy().coriolis_velocity();
        let qdd = &mut self.data.qdd;
        for (i, a) in qdd.iter_mut().enumerate() {
            *a = tau[i] + self.tau_ext[i] - cq[i] - terms.gravity_torque[i];
        }
        let fail = |source| SimError::Dynamics { t, source };
        let n = qdd.len();
        // Shapes match by construction (one model); the solve cannot fail otherwise.
        strided::cholesky_solve_in_place(
            MatRef::from(ctrl.mass_matrix_factor()),
            MatMut::from(&mut *qdd),
        )
        .map_err(|_| {
            fail(DynamicsError::Dimension {
                what: "mass matrix factor",
                expected: n,
                got: ctrl.mass_matrix_factor().nrows(),
            })
        })?;
        // The controller checked its inputs finite: this is overflow of the solve.
        if !qdd.iter().all(|x| x.is_finite()) {
            return Err(fail(DynamicsError::NonFinite { what: "qdd" }));
        }
        Ok(())
    }

    /// Kinetic energy at the state of the last [`Plant::load`].
    fn kinetic(&self) -> f64 {
        strata_dynamics::kinetic_energy(self.model, &self.data)
    }
}

/// `τ_ext(t)` for the kinematics in `data` into `tau_ext`; returns `q̇ᵀτ_ext`.
fn load_external(
    sc: &Scenario,
    model: &Model,
    data: &Data,
    t: f64,
    qd: &DVector<f64>,
    jac: &mut Matrix6xX<f64>,
    tau_ext: &mut DVector<f64>,
) -> SimResult<f64> {
    if sc.external.is_empty() {
        tau_ext.fill(0.0);
        return Ok(0.0);
    }
    external_torque(&sc.external, model, data, t, jac, tau_ext)
        .map_err(|e| SimError::Dynamics { t, source: e })?;
    Ok(qd.dot(tau_ext))
}

/// Column indices of the log.
struct Layout {
    n: usize,
    levels: usize,
    level0: usize,
    q0: usize,
    extra0: usize,
    x0: usize,
    coord_lens: Vec<usize>,
    ncols: usize,
}

const PER_LEVEL: usize = 9;

impl Layout {
    fn new(n: usize, ctrl: &Controller) -> (Self, Vec<String>) {
        let mut names: Vec<String> = ["t", "kinetic", "total", "ext_work", "tank_global"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = ctrl.levels().len();
        for i in 1..=r {
            for c in [
                "kinetic",
                "potential",
                "tank",
                "level",
                "error",
                "deviation",
                "beta",
                "alpha",
                "rank",
            ] {
                names.push(format!("{c}_{i}"));
            }
        }
        let q0 = names.len();
        for c in ["q", "qd", "tau"] {
            for j in 1..=n {
                names.push(format!("{c}_{j}"));
            }
        }
        let extra0 = names.len();
        for c in [
            "audit",
            "setpoint_work",
            "clamp_energy",
            "power_ext",
            "beta_global",
            "alpha_global",
            "kinetic_residual",
        ] {
            names.push(c.into());
        }
        for j in 1..=n {
            names.push(format!("tau_ext_{j}"));
        }
        let x0 = names.len();
        let mut coord_lens = Vec::new();
        for (i, l) in ctrl.levels().iter().enumerate() {
            coord_lens.push(l.x.len());
            for k in 1..=l.x.len() {
                names.push(format!("x_{}_{k}", i + 1));
            }
        }
        for (i, l) in ctrl.levels().iter().enumerate() {
            for k in 1..=l.x.len() {
                names.push(format!("xhat_{}_{k}", i + 1));
            }
        }
        for (i, l) in ctrl.levels().iter().enumerate() {
            for k in 1..=l.x.len() {
                names.push(format!("xd_{}_{k}", i + 1));
            }
        }
        let ncols = names.len();
        (
            Self {
                n,
                levels: r,
                level0: 5,
                q0,
                extra0,
                x0,
                coord_lens,
                ncols,
            },
            names,
        )
    }
}

/// Where the tank energies sit in the controller state vector.
struct TankLayout {
    local: Vec<(usize, usize)>,
    global: Option<usize>,
}

impl TankLayout {
    fn new(ctrl: &Controller) -> Self {
        let kind = ctrl.kind();
        let lv = ctrl.levels();
        let mut k: usize = if kind == ControllerKind::Classical {
            0
        } else {
            lv.iter().skip(1).map(|l| l.x_hat.len()).sum()
        };
        let mut local = Vec::new();
        if kind == ControllerKind::LocalTanks {
            for i in 1..lv.len() {
                local.push((i, k));
                k += 1;
            }
        }
        let global = (kind == ControllerKind::GlobalTank).then_some(k);
        Self { local, global }
    }
}

/// Builds rows, feeds the audits, keeps the log.
struct Recorder {
    lay: Layout,
    row: Vec<f64>,
    log: Log,
    total: Audit,
    levels: Vec<Audit>,
    max_dev: Vec<f64>,
    min_tank: Vec<f64>,
    rank_min: Vec<usize>,
    rank_max: Vec<usize>,
    min_global: f64,
    first_total: Option<f64>,
    first_levels: Vec<f64>,
    tanks: Vec<f64>,
}

/// Energy bookkeeping carried along a run.
#[derive(Default, Clone, Copy)]
struct Books {
    ext_work: f64,
    setpoint_work: f64,
    clamp_added: f64,
    clamp_removed: f64,
}

impl Recorder {
    fn new(n: usize, ctrl: &Controller, rows_hint: usize) -> Self {
        let (lay, names) = Layout::new(n, ctrl);
        let r = lay.levels;
        let ncols = lay.ncols;
        Self {
            lay,
            row: vec![0.0; ncols],
            log: Log::with_capacity(names, rows_hint),
            total: Audit::new(NOISE_THRESHOLD),
            levels: (0..r).map(|_| Audit::new(NOISE_THRESHOLD)).collect(),
            max_dev: vec![0.0; r],
            min_tank: vec![f64::INFINITY; r],
            rank_min: vec![usize::MAX; r],
            rank_max: vec![0; r],
            min_global: f64::INFINITY,
            first_total: None,
            first_levels: vec![0.0; r],
            tanks: vec![0.0; r],
        }
    }

    /// Records the state of the last controller evaluation. `tanks`: the tank energies
    /// that belong to this state when the controller has already advanced them
    /// (sampled mode), as the controller state vector before the step.
    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        t: f64,
        ctrl: &Controller,
        kinetic: f64,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau_ext: &DVector<f64>,
        books: &Books,
        pre_state: Option<(&TankLayout, &[f64])>,
        log_it: bool,
    ) {
        let lay = &self.lay;
        let n = lay.n;
        let row = &mut self.row;
        let lv = ctrl.levels();
        let tanks = &mut self.tanks;
        let mut global = ctrl.global_tank();
        for (i, l) in lv.iter().enumerate() {
            tanks[i] = l.tank;
        }
        if let Some((tl, s)) = pre_state {
            for &(i, k) in &tl.local {
                tanks[i] = s[k];
            }
            if let Some(k) = tl.global {
                global = s[k];
            }
        }
        let (_, alpha_g, beta_g) = ctrl.global_tank_rate();
        let mut total = kinetic + global;
        let mut level_kinetic = 0.0;
        for (i, l) in lv.iter().enumerate() {
            let c = lay.level0 + PER_LEVEL * i;
            let tank = tanks[i];
            let s = l.kinetic + l.potential + tank;
            row[c] = l.kinetic;
            row[c + 1] = l.potential;
            row[c + 2] = tank;
            row[c + 3] = s;
            row[c + 4] = l.error;
            row[c + 5] = l.deviation;
            row[c + 6] = l.beta;
            row[c + 7] = l.alpha;
            row[c + 8] = l.rank as f64;
            total += l.potential + tank;
            level_kinetic += l.kinetic;
            self.levels[i].push(t, s);
            self.max_dev[i] = self.max_dev[i].max(l.deviation);
            if ctrl.kind() == ControllerKind::LocalTanks && i > 0 {
                self.min_tank[i] = self.min_tank[i].min(tank);
            }
            self.rank_min[i] = self.rank_min[i].min(l.rank);
            self.rank_max[i] = self.rank_max[i].max(l.rank);
            if self.first_total.is_none() {
                self.first_levels[i] = s;
            }
        }
        if ctrl.kind() == ControllerKind::GlobalTank {
            self.min_global = self.min_global.min(global);
        }
        row[0] = t;
        row[1] = kinetic;
        row[2] = total;
        row[3] = books.ext_work;
        row[4] = global;
        let audit = total - books.ext_work - books.setpoint_work;
        self.total.push(t, audit);
        if self.first_total.is_none() {
            self.first_total = Some(total);
        }
        if !log_it {
            return;
        }
        let tau = ctrl.torque();
        for j in 0..n {
            row[lay.q0 + j] = q[j];
            row[lay.q0 + n + j] = qd[j];
            row[lay.q0 + 2 * n + j] = tau[j];
        }
        let e = lay.extra0;
        row[e] = audit;
        row[e + 1] = books.setpoint_work;
        row[e + 2] = books.clamp_added - books.clamp_removed;
        row[e + 3] = qd.dot(tau_ext);
        row[e + 4] = if ctrl.kind() == ControllerKind::GlobalTank {
            beta_g
        } else {
            1.0
        };
        row[e + 5] = alpha_g;
        row[e + 6] = kinetic - level_kinetic;
        for j in 0..n {
            row[e + 7 + j] = tau_ext[j];
        }
        let mut c = lay.x0;
        for (i, l) in lv.iter().enumerate() {
            debug_assert_eq!(l.x.len(), lay.coord_lens[i]);
            row[c..c + l.x.len()].copy_from_slice(l.x.as_slice());
            c += l.x.len();
        }
        for l in lv {
            row[c..c + l.x_hat.len()].copy_from_slice(l.x_hat.as_slice());
            c += l.x_hat.len();
        }
        for l in lv {
            row[c..c + l.target.len()].copy_from_slice(l.target.as_slice());
            c += l.target.len();
        }
        self.log.push_row(row);
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Set-point changes due at time `t` (up to rounding of the grid): applies them and
/// returns the energy they put in (the potential jump at the current state).
fn apply_setpoints(
    sc: &Scenario,
    next: &mut usize,
    t: f64,
    h: f64,
    ctrl: &mut Controller,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> SimResult<f64> {
    let ce = |e| SimError::Control { t, source: e };
    if *next >= sc.setpoints.len() || sc.setpoints[*next].time > t + 1e-9 * h {
        return Ok(0.0);
    }
    ctrl.evaluate(q, qd).map_err(ce)?;
    let before: f64 = ctrl.levels().iter().map(|l| l.potential).sum();
    while *next < sc.setpoints.len() && sc.setpoints[*next].time <= t + 1e-9 * h {
        let p = &sc.setpoints[*next];
        ctrl.set_target(p.level, p.task, &p.target).map_err(ce)?;
        *next += 1;
    }
    ctrl.evaluate(q, qd).map_err(ce)?;
    let after: f64 = ctrl.levels().iter().map(|l| l.potential).sum();
    Ok(after - before)
}

/// Runs `sc` with controller `kind` in `mode`. `progress` is called with the fraction
/// done (about a hundred times).
pub fn simulate(
    sc: &Scenario,
    kind: ControllerKind,
    mode: Mode,
    progress: &mut dyn FnMut(f64),
) -> SimResult<Run> {
    let start = Instant::now();
    let n = sc.model.nv();
    let mut ctrl = Controller::new(sc.model.clone(), sc.controller_config(kind))
        .map_err(|e| SimError::Control { t: 0.0, source: e })?;
    let mut plant = Plant::new(&sc.model);
    let periods = sc.control_steps();
    let substeps = sc.substeps;
    let h = sc.step();
    let steps = periods * substeps;
    let mut q = sc.q0.clone();
    let mut qd = sc.qd0.clone();
    ctrl.evaluate(&q, &qd)
        .map_err(|e| SimError::Control { t: 0.0, source: e })?;
    let mut rec = Recorder::new(n, &ctrl, periods / sc.log_every + 2);
    let mut books = Books::default();
    let mut next_sp = 0;
    let report_every = (periods / 100).max(1);
    let ce = |t: f64| move |e| SimError::Control { t, source: e };

    match mode {
        Mode::Continuous => {
            ctrl.set_period(h).map_err(ce(0.0))?;
            let ns = ctrl.state_len();
            let len = 2 * n + ns + 1;
            let (iq, iqd, is, iw) = (0, n, 2 * n, 2 * n + ns);
            let mut y = vec![0.0; len];
            y[iq..iq + n].copy_from_slice(q.as_slice());
            y[iqd..iqd + n].copy_from_slice(qd.as_slice());
            ctrl.write_state(&mut y[is..is + ns]).map_err(ce(0.0))?;
            let mut ys = vec![0.0; len];
            let mut k = [
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
            ];
            let mut tau = DVector::zeros(n);
            // One RK4 stage: derivative of the full state at (t, ys) into dy.
            let mut deriv = |t: f64,
                             ys: &[f64],
                             dy: &mut [f64],
                             ctrl: &mut Controller,
                             plant: &mut Plant,
                             q: &mut DVector<f64>,
                             qd: &mut DVector<f64>|
             -> SimResult<()> {
                q.as_mut_slice().copy_from_slice(&ys[iq..iq + n]);
                qd.as_mut_slice().copy_from_slice(&ys[iqd..iqd + n]);
                ctrl.read_state(&ys[is..is + ns]).map_err(ce(t))?;
                tau.copy_from(ctrl.evaluate(q, qd).map_err(ce(t))?);
                let power = plant.load_from_controller(sc, t, ctrl, qd)?;
                plant.accel_from_controller(t, &tau, ctrl)?;
                dy[iq..iq + n].copy_from_slice(&ys[iqd..iqd + n]);
                dy[iqd..iqd + n].copy_from_slice(plant.data.qdd.as_slice());
                ctrl.write_state_derivative(&mut dy[is..is + ns])
                    .map_err(ce(t))?;
                dy[iw] = power;
                Ok(())
            };
            for step in 0..steps {
                let t = step as f64 * h;
                q.as_mut_slice().copy_from_slice(&y[iq..iq + n]);
                qd.as_mut_slice().copy_from_slice(&y[iqd..iqd + n]);
                books.setpoint_work += apply_setpoints(sc, &mut next_sp, t, h, &mut ctrl, &q, &qd)?;
                ctrl.latch_clutch();
                deriv(t, &y, &mut k[0], &mut ctrl, &mut plant, &mut q, &mut qd)?;
                if step.is_multiple_of(substeps) {
                    let period = step / substeps;
                    books.ext_work = y[iw];
                    rec.record(
                        t,
                        &ctrl,
                        strata_dynamics::kinetic_energy(&sc.model, ctrl.dynamics()),
                        &q,
                        &qd,
                        &plant.tau_ext,
                        &books,
                        None,
                        period.is_multiple_of(sc.log_every),
                    );
                    if period.is_multiple_of(report_every) {
                        progress(period as f64 / periods as f64);
                    }
                }
                for (stage, (c, dt)) in [(0usize, 0.5), (1, 0.5), (2, 1.0)].iter().enumerate() {
                    for i in 0..len {
                        ys[i] = y[i] + dt * h * k[*c][i];
                    }
                    let (_, dst) = k.split_at_mut(stage + 1);
                    deriv(
                        t + dt * h,
                        &ys,
                        &mut dst[0],
                        &mut ctrl,
                        &mut plant,
                        &mut q,
                        &mut qd,
                    )?;
                }
                for i in 0..len {
                    y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
                }
                ctrl.release_clutch();
                let t1 = t + h;
                if !finite(&y) {
                    return Err(SimError::Diverged { t: t1 });
                }
                ctrl.read_state(&y[is..is + ns]).map_err(ce(t1))?;
                let c = ctrl.clamp_state();
                if c > 0.0 {
                    books.clamp_added += c;
                } else {
                    books.clamp_removed -= c;
                }
                ctrl.write_state(&mut y[is..is + ns]).map_err(ce(t1))?;
            }
            let t = steps as f64 * h;
            q.as_mut_slice().copy_from_slice(&y[iq..iq + n]);
            qd.as_mut_slice().copy_from_slice(&y[iqd..iqd + n]);
            ctrl.evaluate(&q, &qd).map_err(ce(t))?;
            plant.load_from_controller(sc, t, &ctrl, &qd)?;
            books.ext_work = y[iw];
            rec.record(
                t,
                &ctrl,
                strata_dynamics::kinetic_energy(&sc.model, ctrl.dynamics()),
                &q,
                &qd,
                &plant.tau_ext,
                &books,
                None,
                true,
            );
        }
        Mode::Sampled => {
            let ns = ctrl.state_len();
            let tl = TankLayout::new(&ctrl);
            let mut pre = vec![0.0; ns];
            let mut tau = DVector::zeros(n);
            let len = 2 * n + 1;
            let mut z = vec![0.0; len];
            z[..n].copy_from_slice(q.as_slice());
            z[n..2 * n].copy_from_slice(qd.as_slice());
            let mut zs = vec![0.0; len];
            let mut k = [
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
                vec![0.0; len],
            ];
            let deriv = |t: f64,
                         zs: &[f64],
                         dz: &mut [f64],
                         plant: &mut Plant,
                         tau: &DVector<f64>,
                         q: &mut DVector<f64>,
                         qd: &mut DVector<f64>|
             -> SimResult<()> {
                q.as_mut_slice().copy_from_slice(&zs[..n]);
                qd.as_mut_slice().copy_from_slice(&zs[n..2 * n]);
                let power = plant.load(sc, t, q, qd)?;
                plant.accel(t, tau)?;
                dz[..n].copy_from_slice(&zs[n..2 * n]);
                dz[n..2 * n].copy_from_slice(plant.data.qdd.as_slice());
                dz[2 * n] = power;
                Ok(())
            };
            for period in 0..periods {
                let t = period as f64 * (1.0 / sc.control_rate);
                q.as_mut_slice().copy_from_slice(&z[..n]);
                qd.as_mut_slice().copy_from_slice(&z[n..2 * n]);
                books.setpoint_work += apply_setpoints(
                    sc,
                    &mut next_sp,
                    t,
                    1.0 / sc.control_rate,
                    &mut ctrl,
                    &q,
                    &qd,
                )?;
                // Before `step` advances x̂ and the tanks: the tank energies of this state.
                ctrl.write_state(&mut pre).map_err(ce(t))?;
                tau.copy_from(ctrl.step(&q, &qd).map_err(ce(t))?);
                plant.load(sc, t, &q, &qd)?;
                books.ext_work = z[2 * n];
                rec.record(
                    t,
                    &ctrl,
                    plant.kinetic(),
                    &q,
                    &qd,
                    &plant.tau_ext,
                    &books,
                    Some((&tl, &pre)),
                    period.is_multiple_of(sc.log_every),
                );
                if period.is_multiple_of(report_every) {
                    progress(period as f64 / periods as f64);
                }
                for sub in 0..substeps {
                    let ts = t + sub as f64 * h;
                    deriv(ts, &z, &mut k[0], &mut plant, &tau, &mut q, &mut qd)?;
                    for (stage, (c, dt)) in [(0usize, 0.5), (1, 0.5), (2, 1.0)].iter().enumerate() {
                        for i in 0..len {
                            zs[i] = z[i] + dt * h * k[*c][i];
                        }
                        let (_, dst) = k.split_at_mut(stage + 1);
                        deriv(
                            ts + dt * h,
                            &zs,
                            &mut dst[0],
                            &mut plant,
                            &tau,
                            &mut q,
                            &mut qd,
                        )?;
                    }
                    for i in 0..len {
                        z[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
                    }
                    if !finite(&z) {
                        return Err(SimError::Diverged { t: ts + h });
                    }
                }
            }
            let t = periods as f64 / sc.control_rate;
            q.as_mut_slice().copy_from_slice(&z[..n]);
            qd.as_mut_slice().copy_from_slice(&z[n..2 * n]);
            ctrl.evaluate(&q, &qd).map_err(ce(t))?;
            plant.load(sc, t, &q, &qd)?;
            books.ext_work = z[2 * n];
            rec.record(
                t,
                &ctrl,
                plant.kinetic(),
                &q,
                &qd,
                &plant.tau_ext,
                &books,
                None,
                true,
            );
        }
    }
    progress(1.0);
    let wall = start.elapsed().as_secs_f64();

    let lv = ctrl.levels();
    let convergence: Vec<(Option<f64>, Option<f64>)> = (0..lv.len())
        .map(|i| settling(&rec.log, i + 1, &rec.lay.coord_lens, sc))
        .collect();
    let levels = lv
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let a = &rec.levels[i];
            LevelSummary {
                level: i + 1,
                name: sc.levels[i].name.clone(),
                max_level_energy: a.max_value,
                max_level_energy_increase: a.max_rise,
                level_energy_generated: a.generated,
                active_intervals: a.intervals.clone(),
                initial_level_energy: rec.first_levels[i],
                final_level_energy: a.last,
                final_error: l.error,
                max_deviation: rec.max_dev[i],
                min_tank: (rec.min_tank[i].is_finite()).then_some(rec.min_tank[i]),
                beta_switches: l.beta_switches,
                rank_min: rec.rank_min[i],
                rank_max: rec.rank_max[i],
                settling_time: convergence[i].0,
                overshoot: convergence[i].1,
            }
        })
        .collect();
    let summary = Summary {
        scenario: sc.name.clone(),
        controller: controller_name(kind).into(),
        mode: mode.name().into(),
        duration: sc.duration,
        control_rate: sc.control_rate,
        substeps,
        integration_step: h,
        log_every: sc.log_every,
        steps,
        wall_time_s: wall,
        energy_generated: rec.total.generated,
        energy_generated_above_noise: rec.total.generated_above_noise,
        max_energy_increase: rec.total.max_rise,
        active_intervals: rec.total.intervals.clone(),
        noise_threshold: NOISE_THRESHOLD,
        initial_total: rec.first_total.unwrap_or(0.0),
        final_total: rec.row[2],
        ext_work: books.ext_work,
        setpoint_work: books.setpoint_work,
        clamp_added: books.clamp_added,
        clamp_removed: books.clamp_removed,
        min_global_tank: rec.min_global.is_finite().then_some(rec.min_global),
        global_beta_switches: ctrl.global_beta_switches(),
        residual_level: ctrl.hierarchy().residual().is_some(),
        integrator_energy_error: None,
        levels,
    };
    Ok(Run {
        kind,
        mode,
        log: rec.log,
        summary,
    })
}

/// The integrator's own energy error: the robot of `sc` from `q0` with an initial
/// velocity along (1, −1, 1, …) scaled to kinetic energy `energy` (J), torque `g(q)`
/// (gravity compensated; without gravity: zero), no controller, RK4 step `sc.step()`,
/// for `duration` seconds. The kinetic energy is then a constant of the motion.
pub fn integrator_check(sc: &Scenario, energy: f64, duration: f64) -> SimResult<IntegratorCheck> {
    let n = sc.model.nv();
    let model = &sc.model;
    let mut data = Data::new(model);
    let h = sc.step();
    let steps = (duration / h).round() as usize;
    let mut q = sc.q0.clone();
    let dir = DVector::from_fn(n, |i, _| if i % 2 == 0 { 1.0 } else { -1.0 });
    let dy = |t: f64| move |e| SimError::Dynamics { t, source: e };
    strata_dynamics::update_kinematics(model, &mut data, &q, &dir).map_err(dy(0.0))?;
    let e1 = strata_dynamics::kinetic_energy(model, &data);
    let mut qd = dir * (energy / e1).sqrt();
    let len = 2 * n;
    let mut y = vec![0.0; len];
    y[..n].copy_from_slice(q.as_slice());
    y[n..].copy_from_slice(qd.as_slice());
    let mut ys = vec![0.0; len];
    let mut k = [
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
        vec![0.0; len],
    ];
    let mut g = DVector::zeros(n);
    let mut deriv = |t: f64,
                     ys: &[f64],
                     dy_out: &mut [f64],
                     q: &mut DVector<f64>,
                     qd: &mut DVector<f64>|
     -> SimResult<f64> {
        q.as_mut_slice().copy_from_slice(&ys[..n]);
        qd.as_mut_slice().copy_from_slice(&ys[n..]);
        strata_dynamics::update_kinematics(model, &mut data, q, qd).map_err(dy(t))?;
        let ek = strata_dynamics::kinetic_energy(model, &data);
        strata_dynamics::gravity_torque(model, &mut data);
        g.copy_from(&data.gravity_torque);
        strata_dynamics::forward_dynamics(model, &mut data, &g).map_err(dy(t))?;
        dy_out[..n].copy_from_slice(&ys[n..]);
        dy_out[n..].copy_from_slice(data.qdd.as_slice());
        Ok(ek)
    };
    let mut e0 = None;
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    for step in 0..=steps {
        let t = step as f64 * h;
        let e = deriv(t, &y, &mut k[0], &mut q, &mut qd)?;
        let e0v = *e0.get_or_insert(e);
        worst = worst.max((e - e0v).abs());
        last = e - e0v;
        if step == steps {
            break;
        }
        for (stage, (c, dt)) in [(0usize, 0.5), (1, 0.5), (2, 1.0)].iter().enumerate() {
            for i in 0..len {
                ys[i] = y[i] + dt * h * k[*c][i];
            }
            let (_, dst) = k.split_at_mut(stage + 1);
            deriv(t + dt * h, &ys, &mut dst[0], &mut q, &mut qd)?;
        }
        for i in 0..len {
            y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        if !finite(&y) {
            return Err(SimError::Diverged { t: t + h });
        }
    }
    let e0 = e0.unwrap_or(0.0);
    Ok(IntegratorCheck {
        duration,
        step: h,
        initial_kinetic: e0,
        max_abs_error: worst,
        max_rel_error: worst / e0.max(1e-300),
        final_error: last,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::EMBEDDED;

    /// Every embedded scenario's controllers give a finite torque at random states far
    /// from any trajectory (jumps between unrelated states, up to ±1.5 rad and ±6 rad/s
    /// around `q0`), with warm starts carried from one state to the next.
    #[test]
    fn controllers_stay_finite_at_random_states() {
        let mut seed: u64 = 12345;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for (name, _) in EMBEDDED {
            let sc = Scenario::embedded(name).unwrap().unwrap();
            let n = sc.model.nv();
            for kind in [
                ControllerKind::Classical,
                ControllerKind::LocalTanks,
                ControllerKind::GlobalTank,
            ] {
                let mut ctrl =
                    Controller::new(sc.model.clone(), sc.controller_config(kind)).unwrap();
                for amp in [0.1, 1.0, 3.0] {
                    for _ in 0..100 {
                        let q = DVector::from_fn(n, |j, _| sc.q0[j] + amp * rnd());
                        let qd = DVector::from_fn(n, |_, _| 4.0 * amp * rnd());
                        let tau = ctrl
                            .step(&q, &qd)
                            .unwrap_or_else(|e| panic!("{name} {kind:?} amp {amp}: {e}"));
                        assert!(tau.iter().all(|x| x.is_finite()));
                    }
                }
            }
        }
    }

    /// The continuous-mode plant, fed by the controller's rigid-body terms, agrees with
    /// the plant's own pass (kinematics, CRBA, RNEA, Cholesky) on every embedded scenario
    /// (planar and iCub, frame pushes and a wall) at perturbed, moving states.
    #[test]
    fn plant_from_controller_terms_matches_own_pass() {
        let mut worst: f64 = 0.0;
        let mut loaded = 0;
        for (name, _) in EMBEDDED {
            let sc = Scenario::embedded(name).unwrap().unwrap();
            let n = sc.model.nv();
            for kind in [ControllerKind::Classical, ControllerKind::LocalTanks] {
                let mut ctrl =
                    Controller::new(sc.model.clone(), sc.controller_config(kind)).unwrap();
                let (mut own, mut shared) = (Plant::new(&sc.model), Plant::new(&sc.model));
                for s in 0..8 {
                    let t = sc.duration * s as f64 / 7.0;
                    let wave = |j: usize, f: f64| (f * (j + 1) as f64 + s as f64).sin();
                    let q = DVector::from_fn(n, |j, _| sc.q0[j] + 0.2 * wave(j, 1.3));
                    let qd = DVector::from_fn(n, |j, _| 0.8 * wave(j, 0.7));
                    let tau = match ctrl.evaluate(&q, &qd) {
                        Ok(t) => t.clone(),
                        Err(e) => panic!("{name} {kind:?} s={s}: {e}"),
                    };
                    let p_own = own.load(&sc, t, &q, &qd).unwrap();
                    own.accel(t, &tau).unwrap();
                    let p_shared = shared.load_from_controller(&sc, t, &ctrl, &qd).unwrap();
                    shared.accel_from_controller(t, &tau, &ctrl).unwrap();
                    let scale = own.data.qdd.norm().max(1.0);
                    let err = (&own.data.qdd - &shared.data.qdd).norm() / scale;
                    assert!(err < 1e-10, "{name} {kind:?} t = {t}: q̈ differs by {err:e}");
                    let ext = own.tau_ext.norm();
                    loaded += usize::from(ext > 0.0);
                    assert!((&own.tau_ext - &shared.tau_ext).norm() <= 1e-12 * ext.max(1.0));
                    assert!((p_own - p_shared).abs() <= 1e-12 * p_own.abs().max(1.0));
                    let k_own = own.kinetic();
                    let k_shared = strata_dynamics::kinetic_energy(&sc.model, ctrl.dynamics());
                    assert!((k_own - k_shared).abs() <= 1e-12 * k_own.max(1.0));
                    worst = worst.max(err);
                }
            }
        }
        eprintln!("worst relative q̈ difference: {worst:e}; {loaded} states under load");
        assert!(
            loaded > 0,
            "no state had an external load: τ_ext went unchecked"
        );
    }
}
