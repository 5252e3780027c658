//! Passivity in discrete time at the controller's port (the tank laws in sampled
//! operation, [`Controller::step`]).
//!
//! A robot holds `τ_k` over a sample (zero-order hold), so the energy the controller
//! delivers from `t_k` to `t_{k+1}` is exactly `τ_kᵀ (q_{k+1} − q_k)` — with any plant,
//! contact, friction or model error. The port is taken at `τ_k − g(q_k)`: gravity
//! compensation belongs to the model's conservative field, and what holding it over a
//! sample leaks, `g(q_k)ᵀ Δq − ΔU_g`, is the controller's to pay. So the energy delivered
//! is `ΔW_k = τ_kᵀ Δq − (U_g(q_{k+1}) − U_g(q_k))` (`U_g` the model's gravity potential).
//!
//! The controller's storage `S_c = γ Σ V_i + Σ E_i (+ E_g) + E_p` must satisfy
//! `S_c(k+1) − S_c(k) ≤ −ΔW_k` (`docs/theory.md#passivity-in-discrete-time`). At each
//! sample the controller knows `S_c(k+1)` (its potentials at the measured `q_{k+1}` and its
//! advanced `x̂`, and its tanks), and `ΔW_k` from `q_{k+1}`, its own `τ_k` and `q_k`. The
//! excess `m_k = S_c(k+1) − S_c(k) + ΔW_k` — what holding springs, dampers and the
//! coupling over a sample generated — is paid after the fact, in this order:
//!
//! 1. from the port reserve `E_p`, which holds what earlier samples dissipated beyond what
//!    they delivered (a negative `m_k`), up to `E_p,max` (the largest `E_max` of the
//!    controller's tanks; a controller without tanks — one level under the local law —
//!    has nothing else to pay from and starts with a full reserve of 1 J);
//! 2. from the tanks: the global tank, or the local tanks from the lowest priority up;
//! 3. from the potentials: one scale `γ ∈ [0, 1]` multiplies every level's spring and
//!    damper, `τ_μ` and the residual damping, and lowering it releases `Δγ Σ V_i`
//!    (`V_i ≥ 0`). This suffices while any level holds potential energy, so the books do
//!    not run dry when the held torque drives the loop unstable (gains too stiff for the
//!    rate): the controller softens until the loop dissipates.
//!
//! A surplus (negative `m_k`) goes to the reserve, which first restores `γ` (raising it
//! costs `Δγ Σ V_i`). After paying or restoring, the law is evaluated again, so the
//! clutch, the empty-tank bound and the torque see the books as settled. What nothing
//! could pay — all storage spent, the held gravity compensation leaking — is booked as the
//! port deficit ([`crate::EnergyReport::port_deficit`]).
//!
//! A change of set-point between samples changes `S_c` by the user's decision, not by the
//! controller: the sample after it is settled with the storage under the set-points the
//! last torque was computed for. A change of stiffness restarts the accounting at the
//! next sample.

use crate::config::ControllerKind;
use crate::controller::Controller;
use crate::error::Result;
use nalgebra::DVector;
use strata_dynamics as dynamics;

/// The port's books between samples.
#[derive(Clone, Debug)]
pub(crate) struct PortBooks {
    /// `q_k` and `τ_k` of the last sample.
    q: DVector<f64>,
    tau: DVector<f64>,
    /// `S_c(k)` and `U_g(q_k)`.
    storage: f64,
    gravity_potential: f64,
    /// Whether the books hold a previous sample.
    valid: bool,
    /// The set-points of the last sample, per level, while a change is pending.
    old_targets: Vec<DVector<f64>>,
    retargeted: bool,
    /// Energy paid so far, from the reserve, the tanks and the potentials (J).
    pub(crate) paid: f64,
    /// Excess nothing could pay so far (J).
    pub(crate) deficit: f64,
    /// The port reserve `E_p` and its cap (J).
    pub(crate) reserve: f64,
    reserve_initial: f64,
    reserve_max: f64,
}

impl PortBooks {
    /// Books for `n` joints, levels whose set-points have the given lengths and a reserve
    /// of at most `reserve_max`, starting with `reserve_initial`.
    pub(crate) fn new(
        n: usize,
        target_lens: impl Iterator<Item = usize>,
        (reserve_initial, reserve_max): (f64, f64),
    ) -> Self {
        Self {
            old_targets: target_lens.map(DVector::zeros).collect(),
            retargeted: false,
            q: DVector::zeros(n),
            tau: DVector::zeros(n),
            storage: 0.0,
            gravity_potential: 0.0,
            valid: false,
            paid: 0.0,
            deficit: 0.0,
            reserve: reserve_initial,
            reserve_initial,
            reserve_max,
        }
    }

    /// Books as new: no previous sample, nothing paid, the reserve at its initial energy.
    pub(crate) fn reset(&mut self) {
        let reserve = (self.reserve_initial, self.reserve_max);
        let n = self.q.len();
        let lens: Vec<usize> = self.old_targets.iter().map(|t| t.len()).collect();
        *self = Self::new(n, lens.into_iter(), reserve);
    }

    /// The next sample starts a new accounting.
    pub(crate) fn restart(&mut self) {
        self.valid = false;
    }

    /// Keeps the set-points the last torque was computed for, before the first change
    /// since that sample.
    pub(crate) fn before_retarget<'a>(&mut self, targets: impl Iterator<Item = &'a DVector<f64>>) {
        if !self.retargeted {
            for (old, t) in self.old_targets.iter_mut().zip(targets) {
                old.copy_from(t);
            }
            self.retargeted = true;
        }
    }
}

impl Controller {
    /// After [`Controller::evaluate`] at sample `k + 1`: pays the excess of the last
    /// sample, or credits its surplus (and evaluates the law again if that changed the
    /// tanks or `γ`), then opens the books for the next sample. Only the tank laws have a port guard.
    pub(crate) fn settle_port(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<()> {
        if self.kind == ControllerKind::Classical {
            return Ok(());
        }
        let ug = dynamics::potential_energy(&self.model, &self.data);
        if self.port.valid {
            let delivered: f64 = self
                .port
                .tau
                .iter()
                .zip(q.iter().zip(self.port.q.iter()))
                .map(|(t, (a, b))| t * (a - b))
                .sum::<f64>()
                - (ug - self.port.gravity_potential);
            let excess = self.storage_under_last_targets(qd)? - self.port.storage + delivered;
            let changed = if excess > 0.0 {
                self.pay_excess(excess)
            } else {
                self.credit_surplus(-excess)
            };
            if changed {
                self.evaluate_law(qd)?;
            }
        }
        self.port.q.copy_from(q);
        self.port.tau.copy_from(&self.tau);
        self.port.storage = self.report().storage();
        self.port.gravity_potential = ug;
        self.port.valid = true;
        self.port.retargeted = false;
        Ok(())
    }

    /// `S_c(k+1)` under the set-points of sample `k`: after a set-point change the law is
    /// evaluated once with the old ones (swapped in and back), so the potential's jump is
    /// not taken for generated energy.
    fn storage_under_last_targets(&mut self, qd: &DVector<f64>) -> Result<f64> {
        if !self.port.retargeted {
            return Ok(self.report().storage());
        }
        self.swap_targets();
        let old = self.evaluate_law(qd).map(|_| self.report().storage());
        self.swap_targets();
        self.evaluate_law(qd)?;
        old
    }

    fn swap_targets(&mut self) {
        for (lvl, old) in self.levels.iter_mut().zip(&mut self.port.old_targets) {
            std::mem::swap(&mut lvl.target, old);
        }
    }

    /// Pays `excess` from the reserve, the tanks and the potentials (module docs); books
    /// what they could not pay. Returns whether the law's state changed.
    fn pay_excess(&mut self, excess: f64) -> bool {
        let from_reserve = self.port.reserve.min(excess);
        self.port.reserve -= from_reserve;
        let mut amount = excess - from_reserve;
        if amount <= 0.0 {
            self.port.paid += excess;
            return false;
        }
        let tanks = self
            .global
            .iter_mut()
            .chain(self.levels.iter_mut().rev().filter_map(|l| l.tank.as_mut()));
        for tank in tanks {
            let take = tank.energy.min(amount).max(0.0);
            tank.energy -= take;
            amount -= take;
        }
        let held: f64 = self.levels.iter().map(|l| l.potential.max(0.0)).sum();
        if amount > 0.0 && held > 0.0 {
            let take = held.min(amount);
            // γ' Σ V_i = γ Σ V_i − take, with V_i the unscaled potentials.
            self.set_port_scale(self.port_scale * (1.0 - take / held));
            amount -= take;
        }
        let unpaid = amount.max(0.0);
        self.port.paid += excess - unpaid;
        self.port.deficit += unpaid;
        true
    }

    /// Adds `surplus` to the reserve, restores the scale `γ` from it, and keeps at most
    /// `E_p,max`. Returns whether the scale changed.
    fn credit_surplus(&mut self, surplus: f64) -> bool {
        let mut pool = self.port.reserve + surplus;
        let changed = self.port_scale < 1.0;
        if changed {
            let unscaled: f64 = self
                .levels
                .iter()
                .map(|l| l.potential_unscaled.max(0.0))
                .sum();
            let cost = (1.0 - self.port_scale) * unscaled;
            if cost <= pool {
                self.set_port_scale(1.0);
                pool -= cost;
            } else {
                self.set_port_scale(self.port_scale + pool / unscaled);
                pool = 0.0;
            }
        }
        self.port.reserve = pool.min(self.port.reserve_max);
        changed
    }

    /// Sets `γ` on the controller and its copy on every level (read by the potentials and
    /// the damping, which see only their level).
    pub(crate) fn set_port_scale(&mut self, scale: f64) {
        self.port_scale = scale.clamp(0.0, 1.0);
        for lvl in &mut self.levels {
            lvl.port_scale = self.port_scale;
        }
    }
}
