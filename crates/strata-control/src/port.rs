//! Passivity in discrete time at the controller's port (the tank laws in sampled
//! operation, [`Controller::step`]).
//!
//! A robot holds `τ_k` over a sample (zero-order hold), so the energy the controller
//! delivers from `t_k` to `t_{k+1}` is exactly `τ_kᵀ (q_{k+1} − q_k)` — with any plant,
//! contact, friction or model error. The port is taken at `τ_k − g_hold`: gravity
//! compensation belongs to the model's conservative field, and what holding it over a
//! sample leaks, `g_holdᵀ Δq − ΔU_g`, is the controller's to pay. `g_hold` is gravity at
//! the midpoint `q_k + ½ T q̇_k` the measured velocity predicts, which makes that leak of
//! third order in `Δq`. So the energy delivered is
//! `ΔW_k = τ_kᵀ Δq − (U_g(q_{k+1}) − U_g(q_k))` (`U_g` the model's gravity potential).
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
//!    controller's tanks, or 1 J for a controller without tanks — one level under the
//!    local law). It starts full, so the first samples have something to pay from;
//! 2. from the tanks: the global tank, or the local tanks from the lowest priority up;
//! 3. from the potentials: one scale `γ ∈ [0, 1]` multiplies every level's spring and
//!    damper, `τ_μ` and the residual damping, and lowering it releases `Δγ Σ V_i`
//!    (`V_i ≥ 0`).
//!
//! A surplus (negative `m_k`) goes to the reserve, which first restores `γ` (raising it
//! costs `Δγ Σ V_i`). After paying or restoring, the law is evaluated again, so the
//! clutch, the empty-tank bound and the torque see the books as settled.
//!
//! Paying after the fact suffices exactly when the sample delivered at most `S_c(k)`
//! (`m_k ≤ S_c(k+1)` ⇔ `ΔW_k ≤ S_c(k)`), which gains too stiff for the rate break. So
//! before `τ_k` is held, a look-ahead ([`Controller::limit_delivery`]) predicts its work
//! with the model and softens `γ` until that is a small share of `S_c(k)`. What nothing
//! could pay — all storage spent, the held gravity compensation leaking — is booked as
//! the port deficit ([`crate::EnergyReport::port_deficit`]).
//!
//! A change of set-point between samples changes `S_c` by the user's decision, not by the
//! controller: the sample after it is settled with the storage under the set-points the
//! last torque was computed for. A change of stiffness restarts the accounting at the
//! next sample.

use crate::config::ControllerKind;
use crate::controller::Controller;
use crate::error::Result;
use nalgebra::DVector;
use strata_dynamics::{self as dynamics, Data};

/// The share of the storage `S_c(k)` the look-ahead lets one sample's predicted work
/// take ([`Controller::limit_delivery`]). A tenth: the constant-acceleration prediction
/// can be off several times over a long period (measured: up to ~5× at 50 Hz on the
/// iCub arms, planar robot at 10 Hz), and while the rate holds the gains a sample's work
/// stays orders of magnitude below it (the embedded scenarios never reach it).
pub(crate) const LEAD_SHARE: f64 = 0.1;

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
    /// Whether a sample has been settled since construction or reset (the reserve is
    /// filled then).
    sampled: bool,
    reserve_max: f64,
    /// Scratch for the look-ahead: `u = τ_k − g_hold`, `M⁻¹ u` and `C q̇`.
    lead_u: DVector<f64>,
    lead_minv_u: DVector<f64>,
    lead_cqd: DVector<f64>,
    /// The look-ahead's prediction for the torque held last, and how far the delivered
    /// work has lately exceeded what it predicts (≥ 1; model error, a long period).
    lead_predicted: f64,
    lead_ratio: f64,
    /// Samples whose torque the look-ahead softened.
    pub(crate) limited: u64,
    /// Gravity at the sample's midpoint `q_k + ½ T q̇_k`, held instead of `g(q_k)`
    /// while [`Controller::sample`] runs, and the kinematics it is computed on.
    pub(crate) midpoint_gravity: DVector<f64>,
    pub(crate) hold_midpoint: bool,
    mid: Data,
    mid_q: DVector<f64>,
}

impl PortBooks {
    /// Books for `n` joints, levels whose set-points have the given lengths and a reserve
    /// of at most `reserve_max`, filled with `reserve_initial` at the first sample
    /// (a controller evaluated in continuous time never holds a reserve).
    pub(crate) fn new(
        n: usize,
        target_lens: impl Iterator<Item = usize>,
        (reserve_initial, reserve_max): (f64, f64),
        mid: Data,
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
            reserve: 0.0,
            reserve_initial,
            sampled: false,
            reserve_max,
            lead_u: DVector::zeros(n),
            lead_minv_u: DVector::zeros(n),
            lead_cqd: DVector::zeros(n),
            lead_predicted: 0.0,
            lead_ratio: 1.0,
            limited: 0,
            midpoint_gravity: DVector::zeros(n),
            hold_midpoint: false,
            mid,
            mid_q: DVector::zeros(n),
        }
    }

    /// Books as new: no previous sample, nothing paid, the reserve at its initial energy.
    pub(crate) fn reset(&mut self) {
        self.valid = false;
        self.retargeted = false;
        self.paid = 0.0;
        self.deficit = 0.0;
        self.limited = 0;
        self.lead_predicted = 0.0;
        self.lead_ratio = 1.0;
        self.reserve = 0.0;
        self.sampled = false;
        self.hold_midpoint = false;
    }

    /// Compares the work the last sample delivered with the look-ahead's prediction: a
    /// ratio above 1 shrinks the look-ahead's bound by as much, and relaxes by a tenth
    /// per sample. Predictions below a thousandth of the storage say nothing.
    fn learn_prediction_error(&mut self, delivered: f64) {
        let relaxed = 1.0 + 0.9 * (self.lead_ratio - 1.0);
        self.lead_ratio = if self.lead_predicted > 1e-3 * self.storage {
            relaxed.max(delivered / self.lead_predicted)
        } else {
            relaxed
        };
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
    /// The gravity compensation a sample holds: `g` at the midpoint `q_k + ½ T q̇_k` of
    /// the motion the measured velocity predicts, so that what holding it leaks,
    /// `g_holdᵀ Δq − ΔU_g`, is of third order in `Δq` instead of second (the midpoint
    /// rule for `∫ g(q)ᵀ dq`). Only the measured `q̇` enters, no model of the plant.
    pub(crate) fn hold_gravity(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<()> {
        if self.kind == ControllerKind::Classical {
            return Ok(());
        }
        let books = &mut self.port;
        books.mid_q.copy_from(q);
        books.mid_q.axpy(0.5 * self.period, qd, 1.0);
        dynamics::update_kinematics(&self.model, &mut books.mid, &books.mid_q, qd)?;
        dynamics::gravity_torque(&self.model, &mut books.mid);
        books.midpoint_gravity.copy_from(&books.mid.gravity_torque);
        books.hold_midpoint = true;
        Ok(())
    }

    /// After [`Controller::evaluate`] at sample `k + 1`: pays the excess of the last
    /// sample, or credits its surplus (and evaluates the law again if that changed the
    /// tanks or `γ`), then opens the books for the next sample. Only the tank laws have a port guard.
    pub(crate) fn settle_port(&mut self, q: &DVector<f64>, qd: &DVector<f64>) -> Result<()> {
        if self.kind == ControllerKind::Classical {
            return Ok(());
        }
        let ug = dynamics::potential_energy(&self.model, &self.data);
        if !self.port.sampled {
            self.port.reserve = self.port.reserve_initial;
            self.port.sampled = true;
        }
        if self.port.valid {
            let delivered: f64 = self
                .port
                .tau
                .iter()
                .zip(q.iter().zip(self.port.q.iter()))
                .map(|(t, (a, b))| t * (a - b))
                .sum::<f64>()
                - (ug - self.port.gravity_potential);
            self.port.learn_prediction_error(delivered);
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
        self.limit_delivery(qd)?;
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

    /// The look-ahead: before `τ_k` is held, the work it will deliver over the sample is
    /// predicted with the model, `Ŵ = uᵀ Δq̂` with `u = τ_k − g_hold`,
    /// `Δq̂ = q̇ T + ½ T² M⁻¹ (u − C q̇)` (constant acceleration over the period `T`). Its
    /// excess is paid from `S_c(k + 1)` after the fact, and that suffices exactly when the
    /// delivered work is at most `S_c(k)`: `m_k = S_c(k+1) − S_c(k) + ΔW_k ≤ S_c(k+1)`.
    /// So when `Ŵ` exceeds [`LEAD_SHARE`] of `S_c(k)` (divided by how far recent samples
    /// delivered more than predicted), `γ` is lowered before the torque
    /// leaves: `u` scales with `γ`, so `Ŵ(r) = r A + r² Q` for `γ' = r γ`, solved for the
    /// largest `r` within the bound. The potential released, `(γ − γ') Σ V_i`, is parked
    /// in the reserve, so softening in advance spends no storage. This keeps a loop whose
    /// gains are too stiff for the rate from pumping more in one sample than the books can
    /// pay; the settlement stays exact whatever the prediction's error.
    fn limit_delivery(&mut self, qd: &DVector<f64>) -> Result<()> {
        let t = self.period;
        let books = &mut self.port;
        // u = τ − g_hold scales with γ; the plant's acceleration adds g_hold − g(q_k),
        // of order T, which the prediction leaves out.
        books.lead_u.copy_from(&self.tau);
        books.lead_u -= if books.hold_midpoint {
            &books.midpoint_gravity
        } else {
            &self.data.gravity_torque
        };
        books.lead_minv_u.gemv(1.0, &self.minv, &books.lead_u, 0.0);
        books
            .lead_cqd
            .gemv(1.0, &self.data.coriolis_matrix, qd, 0.0);
        let u = &books.lead_u;
        // Ŵ(r) = r (uᵀq̇ T − ½ T² uᵀM⁻¹C q̇) + r² ½ T² uᵀM⁻¹u; M⁻¹ is symmetric.
        let linear = t * u.dot(qd) - 0.5 * t * t * books.lead_minv_u.dot(&books.lead_cqd);
        let quadratic = 0.5 * t * t * books.lead_minv_u.dot(u);
        let predicted = linear + quadratic;
        let budget = LEAD_SHARE * self.report().storage() / self.port.lead_ratio;
        self.port.lead_predicted = predicted;
        if predicted <= budget || predicted.is_nan() || self.port_scale <= 0.0 {
            return Ok(());
        }
        self.port.lead_predicted = budget;
        let r = if quadratic > 0.0 {
            // The positive root of Q r² + A r − B, in the form that does not cancel.
            let root = (linear * linear + 4.0 * quadratic * budget).sqrt();
            if linear >= 0.0 {
                2.0 * budget / (linear + root)
            } else {
                (root - linear) / (2.0 * quadratic)
            }
            .clamp(0.0, 1.0)
        } else if linear > 0.0 {
            (budget / linear).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let unscaled: f64 = self
            .levels
            .iter()
            .map(|l| l.potential_unscaled.max(0.0))
            .sum();
        // Parked in the reserve beyond its cap, so that the storage the bound was set
        // against stays: it restores γ first when the loop dissipates again, and the
        // cap applies once γ is back at 1.
        self.port.reserve += (1.0 - r) * self.port_scale * unscaled;
        self.port.limited += 1;
        self.set_port_scale(r * self.port_scale);
        self.evaluate_law(qd)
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
