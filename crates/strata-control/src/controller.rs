//! The controller: one object per robot and hierarchy that runs one of the paper's three
//! laws (classical (5), local tanks (Section III), global tank (Section IV)).
//!
//! Build once with [`Controller::new`] (validates everything, allocates everything), then
//! per cycle call [`Controller::step`] (`q`, `q̇`) → `τ`, which allocates nothing and has
//! a fixed bound on its cost. The controller state (`x̂_i`, tank energies) advances by the
//! control period on each `step`; a simulator that integrates it in continuous time uses
//! [`Controller::evaluate`] and the interface of [`crate::continuous`] instead.
//!
//! One evaluation, in order: the rigid-body terms (`M`, `C`, `Ṁ`, `g` in one pass) and
//! the Cholesky factor and inverse of `M`; every level's task coordinates, `J` and `J̇`;
//! the decoupling ([`crate::decoupling`]: bases, `Λ_i`, `v_i`, `τ_μ`); the law, level by
//! level ([`crate::law`]); the task torques `τ_i^p`; the residual damping. The result is
//! `τ = g + s τ_μ + Σ τ_i^p + τ_res` (`s` the coupling scale, see
//! [`ControllerConfig::coupling_limit`]).
//!
//! ```
//! use strata_control::{presets, Controller, ControllerConfig, ControllerKind};
//! use nalgebra::DVector;
//! let model = strata_dynamics::builtin::paper_planar6();
//! let levels = presets::paper_simulation_levels(&model)?;
//! let mut ctrl = Controller::new(model, ControllerConfig::new(ControllerKind::LocalTanks, levels))?;
//! let q = DVector::from_vec(strata_dynamics::builtin::PAPER_PLANAR6_Q0.to_vec());
//! let tau = ctrl.step(&q, &DVector::zeros(6))?;
//! assert!(tau.iter().all(|t| t.is_finite()));
//! let report = ctrl.report();
//! assert_eq!(report.levels().len(), 5);
//! assert!(report.tank_energy() > 0.0);
//! # Ok::<(), strata_control::ControlError>(())
//! ```

use crate::config::{Clutch, ControllerConfig, ControllerKind, Damping, Stiffness};
use crate::decoupling::{BasisKind, CouplingMethod, Hierarchy, LevelDecoupling};
use crate::error::{invalid, ControlError, Result};
use crate::law::level::{take_tasks, LevelState};
use crate::law::tank::Tank;
use crate::law::{self, add_scaled, classical, global, local, tanked};
use crate::port::PortBooks;
use crate::task::Task;
use nalgebra::{DMatrix, DVector};
use strata_dynamics::{self as dynamics, Data, Model};
use strata_linalg::strided::{self, MatMut, MatRef};
use strata_linalg::Op;

/// The port reserve (J) of a controller without tanks: its initial energy and cap (with
/// tanks, the largest `E_max`).
const NO_TANK_RESERVE: f64 = 1.0;

/// A hierarchical impedance controller (classical, local tanks or global tank).
#[derive(Debug)]
pub struct Controller {
    pub(crate) model: Model,
    pub(crate) data: Data,
    pub(crate) kind: ControllerKind,
    pub(crate) clutch: Clutch,
    pub(crate) period: f64,
    residual_damping: f64,
    coupling_limit: f64,
    pub(crate) coupling_scale: f64,
    /// The port guard's scale `γ ∈ [0, 1]` of every level's spring and damper, of `τ_μ`
    /// and of the residual damping (1 unless the sampled port guard paid an excess from
    /// the potentials; module [`crate::port`]).
    pub(crate) port_scale: f64,
    /// Each level's tasks, beside its state in `levels`.
    tasks: Vec<Vec<Box<dyn Task>>>,
    pub(crate) levels: Vec<LevelState>,
    pub(crate) hierarchy: Hierarchy,
    pub(crate) minv: DMatrix<f64>,
    /// Lower Cholesky factor of `M` (strict upper triangle unspecified).
    pub(crate) chol: DMatrix<f64>,
    pub(crate) tau: DVector<f64>,
    pub(crate) tau_res: DVector<f64>,
    res_tmp: DVector<f64>,
    scratch_k: DVector<f64>,
    /// The global-tank law's tank.
    pub(crate) global: Option<Tank>,
    time: f64,
    pub(crate) initialised: bool,
    /// Evaluate every level's `J̇`, also where the decoupling does not read it.
    unused_rates: bool,
    /// The discrete-time port guard's books (tank laws, [`Controller::step`]).
    pub(crate) port: PortBooks,
}

impl Controller {
    /// Builds a controller for `model` (validates gains, tanks, dimensions).
    pub fn new(model: Model, config: ControllerConfig) -> Result<Self> {
        let n = model.nv();
        if config.levels.is_empty() {
            return Err(invalid("hierarchy", "needs at least one level"));
        }
        if !(config.period > 0.0 && config.period.is_finite()) {
            return Err(invalid("control period", "must be positive"));
        }
        if config.coupling_limit.is_nan() || config.coupling_limit <= 0.0 {
            return Err(invalid("coupling limit", "must be positive (or infinite)"));
        }
        if !(config.residual_damping >= 0.0 && config.residual_damping.is_finite()) {
            return Err(invalid("residual damping", "must be ≥ 0"));
        }
        if let Clutch::Smooth { band } = config.clutch {
            if !(band > 0.0 && band.is_finite()) {
                return Err(invalid("smooth clutch band", "must be positive"));
            }
        }
        let global = match config.kind {
            ControllerKind::GlobalTank => {
                let g = config.global_tank.ok_or_else(|| {
                    invalid("global tank", "the global-tank controller needs one")
                })?;
                g.validate("global tank")?;
                Some(Tank::new(g))
            }
            _ => None,
        };
        let mut levels = Vec::new();
        let mut tasks = Vec::new();
        for (li, spec) in config.levels.into_iter().enumerate() {
            levels.push(LevelState::new(li, &spec, config.kind, n)?);
            tasks.push(take_tasks(spec));
        }
        let dims: Vec<usize> = levels.iter().map(|l| l.x_dot.len()).collect();
        // The port reserve holds at most what the largest tank may (1 J for a tank law
        // without tanks: one level, local law) and starts full, so the first samples have
        // something to pay from. The classical law has no port guard.
        let largest_tank = levels
            .iter()
            .filter_map(|l| l.tank.as_ref().map(|t| t.params.max))
            .chain(
                config
                    .global_tank
                    .filter(|_| config.kind == ControllerKind::GlobalTank)
                    .map(|t| t.max),
            )
            .reduce(f64::max);
        let reserve = match (config.kind, largest_tank) {
            (ControllerKind::Classical, _) => (0.0, 0.0),
            (_, Some(max)) => (max, max),
            (_, None) => (NO_TANK_RESERVE, NO_TANK_RESERVE),
        };
        let port = PortBooks::new(
            n,
            levels.iter().map(|l| l.target.len()),
            reserve,
            Data::new(&model),
        );
        let max_m = dims.iter().copied().max().unwrap_or(1).max(n);
        Ok(Self {
            data: Data::new(&model),
            kind: config.kind,
            clutch: config.clutch,
            period: config.period,
            residual_damping: config.residual_damping,
            coupling_limit: config.coupling_limit,
            coupling_scale: 1.0,
            port_scale: 1.0,
            tasks,
            levels,
            hierarchy: Hierarchy::new(n, &dims, config.rank_tol),
            minv: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            tau_res: DVector::zeros(n),
            res_tmp: DVector::zeros(n),
            scratch_k: DVector::zeros(max_m),
            global,
            time: 0.0,
            initialised: false,
            unused_rates: false,
            port,
            model,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Control law.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Control period (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Sets the control period (also the horizon of the `E ≥ 0` bound on β).
    pub fn set_period(&mut self, period: f64) -> Result<()> {
        if !(period > 0.0 && period.is_finite()) {
            return Err(invalid("control period", "must be positive"));
        }
        self.period = period;
        Ok(())
    }

    /// The last torque.
    pub fn torque(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Per-level quantities of the last evaluation (also in [`Controller::report`]).
    pub fn levels(&self) -> &[LevelState] {
        &self.levels
    }

    /// Changes the set-point of task `task` on level `level` (both 0-based), between steps.
    /// The potential's jump is the user's, not the controller's: the port guard settles
    /// the next sample under the old set-points (module [`crate::port`]).
    pub fn set_target(&mut self, level: usize, task: usize, target: &[f64]) -> Result<()> {
        self.port
            .before_retarget(self.levels.iter().map(|l| &l.target));
        self.levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_target", "no such level"))?
            .set_target(task, target)
    }

    /// Changes the stiffness of task `task` on level `level` (0-based) between steps.
    /// Validated as at construction; allocates (not for the real-time loop's hot path).
    pub fn set_stiffness(
        &mut self,
        level: usize,
        task: usize,
        stiffness: &Stiffness,
    ) -> Result<()> {
        let what = format!("level {} task {} stiffness", level + 1, task + 1);
        self.port.restart();
        self.levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_stiffness", "no such level"))?
            .set_stiffness(&what, task, stiffness)
    }

    /// Changes the damping of level `level` (0-based) between steps (validated).
    pub fn set_damping(&mut self, level: usize, damping: &Damping) -> Result<()> {
        let what = format!("level {} damping", level + 1);
        self.levels
            .get_mut(level)
            .ok_or_else(|| invalid("set_damping", "no such level"))?
            .set_damping(&what, damping)
    }

    /// Forgets `x̂`, refills the tanks to their initial energy and clears the port's
    /// books (the reserve at its initial energy, `γ = 1`); the next evaluation
    /// initialises `x̂_i = x_i`. Allocates.
    pub fn reset(&mut self) {
        self.initialised = false;
        self.port.reset();
        self.set_port_scale(1.0);
        for tank in self.tanks_mut() {
            tank.reset();
        }
        self.time = 0.0;
    }

    /// Also evaluates `J̇` on levels that take the remaining-space basis, where the
    /// decoupling does not read it, and forms every level's `Ż_i` (see
    /// [`Hierarchy::set_z_dot`]): for checks of the decoupling's identities and of task
    /// accelerations `J q̈ + J̇ q̇`. Off by default; the torques do not depend on it.
    pub fn set_full_diagnostics(&mut self, on: bool) {
        self.unused_rates = on;
        self.hierarchy.set_z_dot(on);
    }

    /// How the step computes the coupling velocities of `τ_μ` (the default picks by size).
    #[allow(dead_code)]
    pub(crate) fn set_coupling_method(&mut self, method: CouplingMethod) {
        self.hierarchy.set_coupling_method(method);
    }

    /// Every tank of the law: the local ones, then the global one.
    pub(crate) fn tanks_mut(&mut self) -> impl Iterator<Item = &mut Tank> {
        self.levels
            .iter_mut()
            .filter_map(|l| l.tank.as_mut())
            .chain(self.global.as_mut())
    }

    /// One control cycle, as a robot runs it: [`Controller::sample`] then
    /// [`Controller::advance`]. Returns the torque to hold until the next sample.
    pub fn step(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        self.sample(q, qd)?;
        self.advance();
        Ok(&self.tau)
    }

    /// The first half of [`Controller::step`]: evaluates the law at the measured
    /// `(q, q̇)` and, for the tank laws, settles the port of the last sample — the energy
    /// the held torque delivered, `τ_kᵀ (q_{k+1} − q_k)` less the change of the model's
    /// gravity potential, against the change of the controller's storage; an excess is
    /// paid from the port reserve, the tanks and the potentials (module [`crate::port`]).
    /// [`Controller::report`] then shows this sample's state.
    pub fn sample(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        self.check_state(q, qd)?;
        let held = self.hold_gravity(q, qd).and_then(|_| {
            self.evaluate_checked(q, qd)?;
            self.settle_port(q, qd)
        });
        self.port.hold_midpoint = false;
        held.map(|_| &self.tau)
    }

    /// The second half of [`Controller::step`]: advances `x̂` and the tanks by one period
    /// with the flows of the last [`Controller::sample`] (explicit Euler; the tank energy
    /// stays in `[0, E_max]`).
    pub fn advance(&mut self) {
        self.count_switches();
        let h = self.period;
        for lvl in self.levels.iter_mut().filter(|l| l.tanked) {
            lvl.advance_coordinates(h);
            if let Some(tank) = lvl.tank.as_mut() {
                tank.advance(h);
            }
        }
        if let Some(g) = self.global.as_mut() {
            g.advance(h);
        }
        self.time += h;
    }

    pub(crate) fn count_switches(&mut self) {
        for tank in self.tanks_mut() {
            tank.count_switch();
        }
    }

    /// Evaluates the control law at `(q, q̇)` and the current controller state: torque,
    /// energies, and the state derivative. Does not advance the state.
    pub fn evaluate(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        self.check_state(q, qd)?;
        self.evaluate_checked(q, qd)
    }

    /// [`Controller::evaluate`] for a state [`Controller::check_state`] accepted.
    fn evaluate_checked(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<&DVector<f64>> {
        self.evaluate_dynamics(q, qd)?;
        self.evaluate_decoupling(qd)?;
        self.evaluate_law(qd)?;
        if !self.tau.as_slice().iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFiniteTorque);
        }
        Ok(&self.tau)
    }

    /// `q` and `q̇` have one finite entry per joint.
    fn check_state(&self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<()> {
        let n = self.model.nv();
        for (what, v) in [("q", q), ("qd", qd)] {
            if v.len() != n {
                return Err(ControlError::Dimension {
                    what: what.into(),
                    expected: n,
                    got: v.len(),
                });
            }
            if !v.as_slice().iter().all(|x| x.is_finite()) {
                return Err(ControlError::NonFinite { what });
            }
        }
        Ok(())
    }

    /// Kinematics, `M`, `C`, `Ṁ` and `g` in one pass (composite inertias computed once),
    /// then the Cholesky factor and the inverse of `M`.
    fn evaluate_dynamics(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<()> {
        let n = self.model.nv();
        dynamics::compute_all_terms(&self.model, &mut self.data, q, qd)?;
        self.chol
            .as_mut_slice()
            .copy_from_slice(self.data.mass_matrix.as_slice());
        let mass_scale = (0..n).map(|i| self.chol[(i, i)]).fold(0.0, f64::max);
        strided::cholesky_in_place(
            MatMut::from(&mut self.chol),
            n as f64 * f64::EPSILON * mass_scale,
        )
        .map_err(|source| ControlError::MassMatrix { source })?;
        strided::cholesky_inverse(MatRef::from(&self.chol), MatMut::from(&mut self.minv))?;
        Ok(())
    }

    /// Every level's tasks, then the decoupling of the levels.
    fn evaluate_decoupling(&mut self, qd: &DVector<f64>) -> Result<()> {
        let (model, data) = (&self.model, &self.data);
        for (li, tasks) in self.tasks.iter_mut().enumerate() {
            let lvl = &mut self.levels[li];
            let hl = &mut self.hierarchy.levels[li];
            // Constant Jacobians (every task of the level) are written once.
            let held = lvl.jacobian_held;
            let rates = held || lvl.rate_needed || self.unused_rates;
            evaluate_tasks(model, data, tasks, lvl, hl, held, rates, li)?;
            lvl.jacobian_held = lvl.jacobian_constant;
            hl.jacobian_held = held;
            hl.rate_valid = rates;
        }
        if !self.initialised {
            for l in &mut self.levels {
                l.x_hat.copy_from(&l.x);
            }
            self.initialised = true;
        }
        for (hl, lvl) in self.hierarchy.levels.iter_mut().zip(&self.levels) {
            hl.want_phi = lvl.damping_ratio.is_some();
        }
        let (m, minv, c, mdot) = (
            &data.mass_matrix,
            &self.minv,
            &data.coriolis_matrix,
            &data.mass_matrix_dot,
        );
        if !self.hierarchy.compute_levels(m, minv, c, mdot, qd)? {
            // A level predicted to take the remaining-space basis needs a projected one
            // (a higher level lost rank): its J̇ after all, then the decoupling again.
            for (li, tasks) in self.tasks.iter_mut().enumerate() {
                let (lvl, hl) = (&mut self.levels[li], &mut self.hierarchy.levels[li]);
                if !hl.rate_valid {
                    evaluate_tasks(model, data, tasks, lvl, hl, false, true, li)?;
                    hl.rate_valid = true;
                }
            }
            if !self.hierarchy.compute_levels(m, minv, c, mdot, qd)? {
                return Err(ControlError::MissingRate);
            }
        }
        for (lvl, hl) in self.levels.iter_mut().zip(&self.hierarchy.levels) {
            lvl.rate_needed = hl.basis != BasisKind::Remaining;
        }
        Ok(())
    }

    /// The law level by level, in two passes: velocities, potentials and the clutch
    /// (which needs every tank level's flow coefficients for the global tank), then the
    /// forces, tank flows and valves; the torque from the projected forces, `τ_μ` and
    /// the residual damping.
    pub(crate) fn evaluate_law(&mut self, qd: &DVector<f64>) -> Result<()> {
        let h = self.period;
        let (mut base_sum, mut c_sum) = (0.0, 0.0);
        for (li, (lvl, hl)) in self
            .levels
            .iter_mut()
            .zip(&self.hierarchy.levels)
            .enumerate()
        {
            law::prepare_level(lvl, hl, qd).map_err(|e| match e {
                ControlError::Linalg(source) if lvl.damping_ratio.is_some() => {
                    ControlError::SingularTaskInertia {
                        level: li + 1,
                        source,
                    }
                }
                e => e,
            })?;
            if lvl.tanked {
                let (base, c) = tanked::flow_coefficients(lvl)?;
                base_sum += base;
                c_sum += c;
                local::set_clutch(lvl, self.clutch, h, (base, c));
            } else {
                classical::prepare(lvl);
            }
        }
        if let Some(g) = self.global.as_mut() {
            global::set_clutch(g, &mut self.levels, self.clutch, h, (base_sum, c_sum));
        }
        let gravity = if self.port.hold_midpoint {
            &self.port.midpoint_gravity
        } else {
            &self.data.gravity_torque
        };
        self.tau.copy_from(gravity);
        self.add_coupling_torque();
        let mut flow_sum = 0.0;
        for (li, lvl) in self.levels.iter_mut().enumerate() {
            if lvl.tanked {
                flow_sum += tanked::force_and_flow(lvl)?;
                local::open_valve(lvl);
            } else {
                classical::force(lvl)?;
            }
            self.hierarchy
                .force_slot(li)
                .copy_from_slice(lvl.force.as_slice());
        }
        // τ_i^p = J̄_iᵀ Z_i J_iᵀ F_i = M X_iᵀ Z_i J_iᵀ F_i, all levels at once.
        self.hierarchy.project_forces(&self.data.mass_matrix)?;
        for (li, lvl) in self.levels.iter_mut().enumerate() {
            lvl.tau_p
                .as_mut_slice()
                .copy_from_slice(self.hierarchy.projected(li));
            for (t, p) in self.tau.as_mut_slice().iter_mut().zip(lvl.tau_p.as_slice()) {
                *t += p;
            }
        }
        if let Some(g) = self.global.as_mut() {
            g.open_valve(flow_sum);
        }
        self.add_residual_torque()
    }

    /// `τ += s τ_μ`: the cross-level Coriolis feedback with a uniform, workless scale
    /// `s ≤ 1` near algorithmic singularities (see [`ControllerConfig::coupling_limit`]).
    fn add_coupling_torque(&mut self) {
        let (tau_mu, cqv) = (
            self.hierarchy.tau_mu().as_slice(),
            self.hierarchy.coriolis_velocity().as_slice(),
        );
        let (t2, cq2) = (strided::dot(tau_mu, tau_mu), strided::dot(cqv, cqv));
        let limit = self.coupling_limit;
        // The common case, ‖τ_μ‖ ≤ limit·‖C q̇‖ ≤ bound, without square roots.
        self.coupling_scale = if t2 <= limit * limit * cq2 {
            1.0
        } else {
            let m = self.data.mass_matrix.as_slice();
            let bound = limit * (cq2.sqrt() + 1e-6 * strided::dot(m, m).sqrt());
            let t = t2.sqrt();
            if t > bound {
                bound / t
            } else {
                1.0
            }
        };
        add_scaled(
            &mut self.tau,
            self.coupling_scale * self.port_scale,
            self.hierarchy.tau_mu(),
        );
    }

    /// The largest residual damping a held sample keeps dissipative (infinite outside
    /// [`Controller::sample`] and for the classical law). Held over `T`, the residual
    /// damper moves its own velocity as `v_res ← (I − T d Λ_res⁻¹ Z_res Z_resᵀ) v_res`,
    /// whose eigenvalues lie in `(0, T d λ_max(M⁻¹)]`: with `d ≤ 1 / (T λ̄)`, `λ̄` the
    /// Gershgorin bound of `M⁻¹` (largest absolute row sum, `≥ λ_max`), it slows the
    /// motion at most to rest within the sample and never reverses it, so its work over
    /// the sample is negative. A larger `d` on light links overshoots, and the held
    /// damper then pumps energy into the residual motion at every sample.
    fn held_damping_limit(&self) -> f64 {
        if !self.port.hold_midpoint {
            return f64::INFINITY;
        }
        let n = self.minv.nrows();
        let bound = (0..n)
            .map(|i| (0..n).map(|j| self.minv[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        1.0 / (self.period * bound)
    }

    /// The residual level: damping of the remaining null-space motion,
    /// `τ_res = −d J̄ᵀ Z q̇_res = −d M Xᵀ Z q̇_res`, added to `τ` (in a sample, `d` at most
    /// [`Controller::held_damping_limit`]).
    fn add_residual_torque(&mut self) -> Result<()> {
        self.tau_res.as_mut_slice().fill(0.0);
        let Some(res) = self.hierarchy.residual() else {
            return Ok(());
        };
        let k = res.rank();
        let zq = &mut self.scratch_k.as_mut_slice()[..k];
        strided::gemm(
            1.0,
            res.z_transpose_ref(),
            Op::T,
            MatRef::from(&res.qd_share),
            Op::N,
            0.0,
            MatMut::from(&mut *zq),
        )?;
        strided::gemm(
            1.0,
            res.x_transpose_ref(),
            Op::N,
            MatRef::from(&*zq),
            Op::N,
            0.0,
            MatMut::from(&mut self.res_tmp),
        )?;
        let gain = self.residual_damping.min(self.held_damping_limit()) * self.port_scale;
        strided::gemm(
            -gain,
            MatRef::from(&self.data.mass_matrix),
            Op::N,
            MatRef::from(&self.res_tmp),
            Op::N,
            0.0,
            MatMut::from(&mut self.tau_res),
        )?;
        add_scaled(&mut self.tau, 1.0, &self.tau_res);
        Ok(())
    }
}

/// Writes the coordinates, `J` and (with `rates`) `J̇` of one level's tasks into its
/// state and decoupling slots; `held`: the level's constant Jacobians are already there.
#[allow(clippy::too_many_arguments)]
fn evaluate_tasks(
    model: &Model,
    data: &Data,
    tasks: &mut [Box<dyn Task>],
    lvl: &mut LevelState,
    hl: &mut LevelDecoupling,
    held: bool,
    rates: bool,
    li: usize,
) -> Result<()> {
    for (task, b) in tasks.iter_mut().zip(&lvl.blocks) {
        let cl = task.coord_len();
        let x = &mut lvl.x.as_mut_slice()[b.coord..b.coord + cl];
        let (j, jd) = (hl.j.rows_mut(b.vel, b.dim), hl.jdot.rows_mut(b.vel, b.dim));
        if held {
            task.coordinates(model, data, x)?;
        } else if rates {
            task.evaluate(model, data, x, j, jd)?;
        } else {
            task.evaluate_jacobian(model, data, x, j, jd)?;
        }
    }
    if !lvl.x.as_slice().iter().all(|v| v.is_finite())
        || (!held && !hl.j.as_slice().iter().all(|v| v.is_finite()))
    {
        return Err(ControlError::NonFiniteTask { level: li + 1 });
    }
    Ok(())
}
