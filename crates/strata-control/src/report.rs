//! Read-only views of a controller after an evaluation: the energy report a user logs
//! every cycle ([`Controller::report`]), and the internals of the last evaluation for
//! checks and simulators ([`Controller::diagnostics`]). Neither allocates.

use crate::controller::Controller;
use crate::decoupling::Hierarchy;
use crate::law::level::LevelState;
use nalgebra::{DMatrix, DVector};
use strata_dynamics::Data;

/// The global tank of the last evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TankReport {
    /// Energy `E` (J).
    pub energy: f64,
    /// `Ė = (1 − α) flow` (W).
    pub rate: f64,
    /// Overflow valve `α` (1 open).
    pub alpha: f64,
    /// Clutch `β`.
    pub beta: f64,
    /// Clutch switches so far.
    pub switches: u64,
}

/// The energies of the last evaluation: per level (kinetic energy in the level's
/// directions, potential, tank, `S_i` (25), `β`, `α`, rank, error, deviation through
/// [`LevelState`]), the global tank, and totals.
#[derive(Clone, Copy, Debug)]
pub struct EnergyReport<'a> {
    ctrl: &'a Controller,
}

impl<'a> EnergyReport<'a> {
    /// The levels, highest priority first.
    pub fn levels(&self) -> &'a [LevelState] {
        &self.ctrl.levels
    }

    /// The global tank (global-tank law only).
    pub fn global_tank(&self) -> Option<TankReport> {
        self.ctrl.global.as_ref().map(|t| TankReport {
            energy: t.energy,
            rate: t.rate,
            alpha: t.alpha,
            beta: t.beta,
            switches: t.switches,
        })
    }

    /// `Σ_i ½ v_iᵀ Λ_i v_i` (J).
    pub fn kinetic(&self) -> f64 {
        self.levels().iter().map(|l| l.kinetic).sum()
    }

    /// `Σ_i V_i` (J).
    pub fn potential(&self) -> f64 {
        self.levels().iter().map(|l| l.potential).sum()
    }

    /// Energy in all tanks, local and global (J).
    pub fn tank_energy(&self) -> f64 {
        self.levels().iter().map(|l| l.tank()).sum::<f64>()
            + self.global_tank().map_or(0.0, |t| t.energy)
    }

    /// The controller's storage: potentials plus tanks plus the port reserve (J, never
    /// negative).
    pub fn storage(&self) -> f64 {
        self.potential() + self.tank_energy() + self.port_reserve()
    }

    /// The port reserve `E_p` (J): energy dissipated at the port beyond what was
    /// delivered, kept to pay later samples' excess (tank laws, sampled operation,
    /// module [`crate::port`]).
    pub fn port_reserve(&self) -> f64 {
        self.ctrl.port.reserve
    }

    /// The port guard's scale `γ ∈ [0, 1]` of the levels' springs and dampers, `τ_μ` and
    /// the residual damping (1 unless the potentials paid an excess; module
    /// [`crate::port`]).
    pub fn port_scale(&self) -> f64 {
        self.ctrl.port_scale
    }

    /// Energy the port guard has paid so far, from the reserve, the tanks and the
    /// potentials (J; tank laws, sampled operation, module [`crate::port`]).
    pub fn port_paid(&self) -> f64 {
        self.ctrl.port.paid
    }

    /// Samples whose torque the look-ahead softened before it was held: its predicted
    /// work exceeded half the storage (module [`crate::port`]).
    pub fn port_limited_samples(&self) -> u64 {
        self.ctrl.port.limited
    }

    /// Energy generated at the port that nothing could pay so far (J; 0 when
    /// discrete-time passivity held at every sample).
    pub fn port_deficit(&self) -> f64 {
        self.ctrl.port.deficit
    }

    /// The torque `τ`.
    pub fn torque(&self) -> &'a DVector<f64> {
        &self.ctrl.tau
    }
}

/// The internals of the last evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Diagnostics<'a> {
    ctrl: &'a Controller,
}

impl<'a> Diagnostics<'a> {
    /// The decoupling (bases, `Λ_i`, `v_i`, `C q̇`, `τ_μ`).
    pub fn hierarchy(&self) -> &'a Hierarchy {
        &self.ctrl.hierarchy
    }

    /// The dynamics workspace (kinematics, `M`, `C`, `Ṁ`, `g`).
    pub fn dynamics(&self) -> &'a Data {
        &self.ctrl.data
    }

    /// Lower Cholesky factor `L` of the mass matrix (`M = L Lᵀ`; the strict upper
    /// triangle is unspecified). With [`Diagnostics::dynamics`] and
    /// [`Hierarchy::coriolis_velocity`] it gives a simulator whose plant is the
    /// controller's model the forward dynamics at the same state,
    /// `q̈ = L⁻ᵀ L⁻¹ (τ − C q̇ − g)`, without a second pass over the model.
    pub fn mass_matrix_factor(&self) -> &'a DMatrix<f64> {
        &self.ctrl.chol
    }

    /// Scale applied to `τ_μ` (1 = exact decoupling).
    pub fn coupling_scale(&self) -> f64 {
        self.ctrl.coupling_scale
    }

    /// Residual damping torque `τ_res`.
    pub fn residual_torque(&self) -> &'a DVector<f64> {
        &self.ctrl.tau_res
    }
}

impl Controller {
    /// The energy report of the last evaluation.
    pub fn report(&self) -> EnergyReport<'_> {
        EnergyReport { ctrl: self }
    }

    /// The internals of the last evaluation.
    pub fn diagnostics(&self) -> Diagnostics<'_> {
        Diagnostics { ctrl: self }
    }
}
