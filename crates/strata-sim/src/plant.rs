//! The plant of eq. (1), `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + τ_ext`, on the scenario's
//! model with its external loads.
//!
//! Two ways to get `q̈`:
//!
//! - its own pass over the model ([`Plant::load`] then [`Plant::accel`]: kinematics,
//!   `τ_ext`, forward dynamics), for states no one else has evaluated (sampled mode,
//!   where the plant runs between controller samples);
//! - from rigid-body terms computed elsewhere at the same state on the same model
//!   ([`RigidBodyTerms`]: the Cholesky factor of `M`, `C q̇`, `g` and the kinematics;
//!   [`Plant::load_at`] then [`Plant::accel_from_terms`]), which saves a second pass
//!   over the model (continuous mode, where the controller has just evaluated them).
//!
//! The plant knows nothing of where the terms come from.

use crate::error::{dynamics_at, SimError, SimResult};
use crate::loads::{external_torque, ExternalLoad};
use nalgebra::{DMatrix, DVector, Matrix6xX};
use strata_dynamics::{Data, DynamicsError, Model};
use strata_linalg::strided::{self, MatMut, MatRef};

/// The rigid-body terms of eq. (1) at one state `(q, q̇)`.
#[derive(Clone, Copy, Debug)]
pub struct RigidBodyTerms<'a> {
    /// Lower Cholesky factor `L` of the mass matrix, `M = L Lᵀ` (lower triangle used).
    pub mass_factor: &'a DMatrix<f64>,
    /// `C(q, q̇) q̇`.
    pub coriolis_velocity: &'a DVector<f64>,
    /// `g(q)`.
    pub gravity: &'a DVector<f64>,
    /// Kinematics at `(q, q̇)` (frame placements, velocities and Jacobians), for the
    /// external loads and the kinetic energy.
    pub kinematics: &'a Data,
}

/// The plant with its workspace.
pub struct Plant<'a> {
    model: &'a Model,
    loads: &'a [ExternalLoad],
    data: Data,
    jac: Matrix6xX<f64>,
    tau_ext: DVector<f64>,
    tau_tot: DVector<f64>,
    /// Whether loads are evaluated as their limits from below (the last stage of an
    /// integration step, [`Plant::set_step_end`]).
    step_end: bool,
}

impl<'a> Plant<'a> {
    /// The plant of `model` under `loads`.
    pub fn new(model: &'a Model, loads: &'a [ExternalLoad]) -> Self {
        let n = model.nv();
        Self {
            model,
            loads,
            data: Data::new(model),
            jac: Matrix6xX::zeros(n),
            tau_ext: DVector::zeros(n),
            tau_tot: DVector::zeros(n),
            step_end: false,
        }
    }

    /// Evaluates the loads' time profiles as their limits from below (`true`, the last
    /// stage of an integration step) or from above (`false`, the default), so that a
    /// step ending where a load switches integrates it as on (or off) throughout.
    pub fn set_step_end(&mut self, at_end: bool) {
        self.step_end = at_end;
    }

    /// Own kinematics at `(q, q̇)` and `τ_ext(t)`; returns the port power `q̇ᵀτ_ext`.
    pub fn load(&mut self, t: f64, q: &DVector<f64>, qd: &DVector<f64>) -> SimResult<f64> {
        strata_dynamics::update_kinematics(self.model, &mut self.data, q, qd)
            .map_err(dynamics_at(t))?;
        external(
            self.loads,
            self.model,
            &self.data,
            (t, self.step_end),
            qd,
            &mut self.jac,
            &mut self.tau_ext,
        )
    }

    /// `τ_ext(t)` for the given kinematics at `(q, q̇)`; returns `q̇ᵀτ_ext`.
    pub fn load_at(&mut self, t: f64, qd: &DVector<f64>, kinematics: &Data) -> SimResult<f64> {
        external(
            self.loads,
            self.model,
            kinematics,
            (t, self.step_end),
            qd,
            &mut self.jac,
            &mut self.tau_ext,
        )
    }

    /// `q̈` for the kinematics of the last [`Plant::load`] and the torque `τ + τ_ext`.
    pub fn accel(&mut self, t: f64, tau: &DVector<f64>) -> SimResult<()> {
        self.tau_tot.copy_from(tau);
        self.tau_tot += &self.tau_ext;
        strata_dynamics::forward_dynamics(self.model, &mut self.data, &self.tau_tot)
            .map_err(dynamics_at(t))
    }

    /// `q̈ = M⁻¹ (τ + τ_ext − C q̇ − g)` from `terms` (at the state of the last
    /// [`Plant::load_at`]).
    pub fn accel_from_terms(
        &mut self,
        t: f64,
        tau: &DVector<f64>,
        terms: &RigidBodyTerms,
    ) -> SimResult<()> {
        let (cq, g) = (terms.coriolis_velocity, terms.gravity);
        let qdd = &mut self.data.qdd;
        for (i, a) in qdd.iter_mut().enumerate() {
            *a = tau[i] + self.tau_ext[i] - cq[i] - g[i];
        }
        let fail = |source| SimError::Dynamics { t, source };
        let n = qdd.len();
        strided::cholesky_solve_in_place(MatRef::from(terms.mass_factor), MatMut::from(&mut *qdd))
            .map_err(|_| {
                fail(DynamicsError::Dimension {
                    what: "mass matrix factor",
                    expected: n,
                    got: terms.mass_factor.nrows(),
                })
            })?;
        // The terms came from finite inputs: a non-finite q̈ is overflow of the solve.
        if !qdd.iter().all(|x| x.is_finite()) {
            return Err(fail(DynamicsError::NonFinite { what: "qdd" }));
        }
        Ok(())
    }

    /// `q̈` of the last [`Plant::accel`] or [`Plant::accel_from_terms`].
    pub fn qdd(&self) -> &[f64] {
        self.data.qdd.as_slice()
    }

    /// `τ_ext` of the last load.
    pub fn tau_ext(&self) -> &DVector<f64> {
        &self.tau_ext
    }

    /// The plant's energy `T + U_g` at `(q, q̇)` (its own kinematics updated).
    pub fn energy(&mut self, t: f64, q: &DVector<f64>, qd: &DVector<f64>) -> SimResult<f64> {
        strata_dynamics::update_kinematics(self.model, &mut self.data, q, qd)
            .map_err(dynamics_at(t))?;
        Ok(strata_dynamics::kinetic_energy(self.model, &self.data)
            + strata_dynamics::potential_energy(self.model, &self.data))
    }

    /// Kinetic energy at the state of the last [`Plant::load`].
    pub fn kinetic(&self) -> f64 {
        strata_dynamics::kinetic_energy(self.model, &self.data)
    }

    /// Kinetic energy `½ q̇ᵀ M q̇` for the given kinematics.
    pub fn kinetic_at(&self, kinematics: &Data) -> f64 {
        strata_dynamics::kinetic_energy(self.model, kinematics)
    }
}

/// `τ_ext(t)` for the kinematics in `data` into `tau_ext`; returns `q̇ᵀτ_ext`.
fn external(
    loads: &[ExternalLoad],
    model: &Model,
    data: &Data,
    (t, left): (f64, bool),
    qd: &DVector<f64>,
    jac: &mut Matrix6xX<f64>,
    tau_ext: &mut DVector<f64>,
) -> SimResult<f64> {
    if loads.is_empty() {
        tau_ext.fill(0.0);
        return Ok(0.0);
    }
    external_torque(loads, model, data, (t, left), jac, tau_ext).map_err(dynamics_at(t))?;
    Ok(qd.dot(tau_ext))
}
