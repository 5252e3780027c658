//! Everything the simulator reads of a controller besides its torque: the one place that
//! knows the controller's diagnostics API (per-level energies and errors, the global
//! tank, the rigid-body terms of its last evaluation, the layout of its state vector).
//!
//! The rest of the crate drives the controller through its operational API only
//! (`evaluate`, `step`, `read_state`, `write_state`, `write_state_derivative`, the
//! clutch latch, `clamp_state`, `set_period`, `set_target`) and sees its diagnostics
//! through the plain views below.

use crate::plant::RigidBodyTerms;
use nalgebra::{DMatrixView, DVector};
use strata_control::Controller;

/// The rigid-body terms of the controller's last evaluation (the controller knows the
/// model exactly, so at its state they are the plant's).
pub fn rigid_body_terms(ctrl: &Controller) -> RigidBodyTerms<'_> {
    let diag = ctrl.diagnostics();
    let data = diag.dynamics();
    RigidBodyTerms {
        mass_factor: diag.mass_matrix_factor(),
        coriolis_velocity: diag.hierarchy().coriolis_velocity(),
        gravity: &data.gravity_torque,
        kinematics: data,
    }
}

/// One level of the controller's last evaluation.
#[derive(Clone, Copy, Debug)]
pub struct LevelView<'a> {
    /// Kinetic energy in the level's directions, `½ v_iᵀ Λ_i v_i` (J).
    pub kinetic: f64,
    /// Potential `V_i` (J).
    pub potential: f64,
    /// Local tank energy `E_i` (J; 0 without).
    pub tank: f64,
    /// `‖x_i − x_i^d‖`.
    pub error: f64,
    /// `‖x̂_i − x_i‖`.
    pub deviation: f64,
    /// Clutch β_i.
    pub beta: f64,
    /// Overflow valve α_i.
    pub alpha: f64,
    /// Rank used by the decoupling.
    pub rank: usize,
    /// Clutch switches so far.
    pub beta_switches: u64,
    /// Task coordinates `x_i`.
    pub x: &'a [f64],
    /// Virtual coordinates `x̂_i`.
    pub x_hat: &'a [f64],
    /// Set-point `x_i^d`.
    pub target: &'a [f64],
}

/// Number of levels (without the residual level).
pub fn level_count(ctrl: &Controller) -> usize {
    ctrl.levels().len()
}

/// Level `i` (0-based) of the last evaluation.
pub fn level(ctrl: &Controller, i: usize) -> LevelView<'_> {
    let l = &ctrl.levels()[i];
    LevelView {
        kinetic: l.kinetic(),
        potential: l.potential(),
        tank: l.tank(),
        error: l.error(),
        deviation: l.deviation(),
        beta: l.beta(),
        alpha: l.alpha(),
        rank: l.rank(),
        beta_switches: l.beta_switches(),
        x: l.x().as_slice(),
        x_hat: l.x_hat().as_slice(),
        target: l.target().as_slice(),
    }
}

/// `Σ V_i` of the last evaluation.
pub fn potential_sum(ctrl: &Controller) -> f64 {
    ctrl.report().potential()
}

/// The global tank of the last evaluation (all zero without one).
#[derive(Clone, Copy, Debug, Default)]
pub struct GlobalView {
    /// Energy (J; 0 without a global tank).
    pub energy: f64,
    /// Overflow valve.
    pub alpha: f64,
    /// Clutch.
    pub beta: f64,
    /// Clutch switches so far.
    pub beta_switches: u64,
}

/// The global tank.
pub fn global(ctrl: &Controller) -> GlobalView {
    ctrl.report()
        .global_tank()
        .map_or(GlobalView::default(), |t| GlobalView {
            energy: t.energy,
            alpha: t.alpha,
            beta: t.beta,
            beta_switches: t.switches,
        })
}

/// The port guard's reserve `E_p` (J) and scale `γ` (sampled mode, tank laws).
pub fn port(ctrl: &Controller) -> (f64, f64) {
    let r = ctrl.report();
    (r.port_reserve(), r.port_scale())
}

/// The torque of the last evaluation.
pub fn torque(ctrl: &Controller) -> &DVector<f64> {
    ctrl.torque()
}

/// Whether the hierarchy has a damping-only residual level.
pub fn has_residual_level(ctrl: &Controller) -> bool {
    ctrl.diagnostics().hierarchy().residual().is_some()
}

/// The task Jacobians `J_i` and `J̇_i` of the first `levels` levels of the last
/// evaluation.
pub fn task_jacobians(
    ctrl: &Controller,
    levels: usize,
) -> impl Iterator<Item = (DMatrixView<'_, f64>, DMatrixView<'_, f64>)> {
    ctrl.diagnostics()
        .hierarchy()
        .levels()
        .iter()
        .take(levels)
        .map(|l| (l.jacobian(), l.jacobian_dot()))
}

/// The local-tank controller's state vector from per-level values: `x̂` of the levels
/// ≥ 2, then their tank energies (`levels[i] = (x̂_{i+2}, E_{i+2})`).
pub fn local_tanks_state<'a>(levels: impl Iterator<Item = (&'a [f64], f64)> + Clone) -> Vec<f64> {
    let mut s: Vec<f64> = levels
        .clone()
        .flat_map(|(x, _)| x.iter().copied())
        .collect();
    s.extend(levels.map(|(_, e)| e));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Plant;
    use crate::scenario::{Scenario, EMBEDDED};
    use strata_control::ControllerKind;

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
                let (mut own, mut shared) = (
                    Plant::new(&sc.model, &sc.external),
                    Plant::new(&sc.model, &sc.external),
                );
                for s in 0..8 {
                    let t = sc.duration * s as f64 / 7.0;
                    let wave = |j: usize, f: f64| (f * (j + 1) as f64 + s as f64).sin();
                    let q = DVector::from_fn(n, |j, _| sc.q0[j] + 0.2 * wave(j, 1.3));
                    let qd = DVector::from_fn(n, |j, _| 0.8 * wave(j, 0.7));
                    let tau = match ctrl.evaluate(&q, &qd) {
                        Ok(t) => t.clone(),
                        Err(e) => panic!("{name} {kind:?} s={s}: {e}"),
                    };
                    let p_own = own.load(t, &q, &qd).unwrap();
                    own.accel(t, &tau).unwrap();
                    let terms = rigid_body_terms(&ctrl);
                    let p_shared = shared.load_at(t, &qd, terms.kinematics).unwrap();
                    shared.accel_from_terms(t, &tau, &terms).unwrap();
                    let (a, b) = (
                        DVector::from_column_slice(own.qdd()),
                        DVector::from_column_slice(shared.qdd()),
                    );
                    let scale = a.norm().max(1.0);
                    let err = (&a - &b).norm() / scale;
                    assert!(err < 1e-10, "{name} {kind:?} t = {t}: q̈ differs by {err:e}");
                    let ext = own.tau_ext().norm();
                    loaded += usize::from(ext > 0.0);
                    assert!((own.tau_ext() - shared.tau_ext()).norm() <= 1e-12 * ext.max(1.0));
                    assert!((p_own - p_shared).abs() <= 1e-12 * p_own.abs().max(1.0));
                    let k_own = own.kinetic();
                    let k_shared = shared.kinetic_at(terms.kinematics);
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
