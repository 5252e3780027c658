//! Checks that lower levels do not disturb higher ones.
//!
//! Two comparisons against the same scenario with only its first `k` levels (the rest
//! of the null space then goes to the damping-only residual level):
//!
//! - **instantaneous** (exact): at every logged state of the full run, the task
//!   accelerations `ẍ_j = J_j q̈ + J̇_j q̇` of the levels `j ≤ k` are the same whether the
//!   levels below `k` act or not (dynamically consistent projection, `τ_μ`). For tank
//!   controllers the controller state of the kept levels (`x̂_j`, `E_j`) is copied from
//!   the full run. Not defined for the global tank, which couples all levels through one
//!   tank on purpose.
//! - **trajectory**: the largest difference of `x_j(t)` between the two runs. This is
//!   *not* zero: the null-space posture that the lower levels change enters the
//!   higher levels' inertia `Λ_j(q)` — reported, not asserted.

use crate::controller_io as cio;
use crate::error::{control_at, dynamics_at, SimResult};
use crate::log::Log;
use crate::scenario::{controller_name, Scenario};
use crate::sim::{simulate, Run};
use nalgebra::DVector;
use serde::Serialize;
use strata_control::{Controller, ControllerKind};
use strata_dynamics::{Data, Model};

/// One comparison with the hierarchy cut after `kept` levels.
#[derive(Clone, Debug, Serialize)]
pub struct DecouplingCheck {
    /// Controller.
    pub controller: String,
    /// Levels kept.
    pub kept: usize,
    /// Largest `|ẍ_j − ẍ_j'|` over the logged states and kept levels, relative to the
    /// largest `|ẍ_j|` (null for the global tank).
    pub max_accel_rel_diff: Option<f64>,
    /// Largest `|x_j(t) − x_j'(t)|` per kept level (trajectory comparison; empty if
    /// not run).
    pub max_trajectory_diff: Vec<f64>,
}

/// Compares the full run `full` of `sc` with the hierarchy cut after `k` levels, for
/// each `k` in `kept`: task accelerations at the states of `full` always, and with
/// `trajectories` also a simulation of the cut hierarchy.
pub fn decoupling(
    sc: &Scenario,
    full: &Run,
    kept: &[usize],
    trajectories: bool,
    progress: &mut dyn FnMut(f64),
) -> SimResult<Vec<DecouplingCheck>> {
    let kind = full.kind;
    let r = sc.levels.len();
    let mut out = Vec::new();
    for (ki, &k) in kept.iter().enumerate() {
        if k == 0 || k >= r {
            continue;
        }
        let cut = sc.truncated(k);
        let traj = if trajectories {
            let part = simulate(&cut, kind, full.mode, &mut |f| {
                progress((ki as f64 + f) / kept.len() as f64)
            })?;
            (1..=k)
                .map(|j| trajectory_diff(&full.log, &part.log, j))
                .collect()
        } else {
            Vec::new()
        };
        let accel = if kind == ControllerKind::GlobalTank {
            None
        } else {
            Some(accel_diff(sc, &cut, full, k)?)
        };
        out.push(DecouplingCheck {
            controller: controller_name(kind).into(),
            kept: k,
            max_accel_rel_diff: accel,
            max_trajectory_diff: traj,
        });
    }
    Ok(out)
}

/// Largest `|x_j(t) − x_j'(t)|` over the coordinates of level `j` of two logs.
fn trajectory_diff(a: &Log, b: &Log, j: usize) -> f64 {
    let mut worst: f64 = 0.0;
    let mut c = 1;
    while let (Some(a), Some(b)) = (
        a.column(&format!("x_{j}_{c}")),
        b.column(&format!("x_{j}_{c}")),
    ) {
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x - y).abs());
        }
        c += 1;
    }
    worst
}

/// Largest difference of the task accelerations of the first `k` levels between the
/// full hierarchy of `sc` and `cut`, at (up to 500 of) the logged states of `full`,
/// relative to their largest magnitude.
fn accel_diff(sc: &Scenario, cut: &Scenario, full: &Run, k: usize) -> SimResult<f64> {
    let kind = full.kind;
    let n = sc.model.nv();
    let new = |s: &Scenario| Controller::new(s.model.clone(), s.controller_config(kind));
    let mut cf = new(sc).map_err(control_at(0.0))?;
    let mut cp = new(cut).map_err(control_at(0.0))?;
    // The task accelerations J q̈ + J̇ q̇ need J̇ on every kept level.
    cf.set_full_diagnostics(true);
    cp.set_full_diagnostics(true);
    let mut data = Data::new(&sc.model);
    let (q0, qd0) = (sc.q0.clone(), sc.qd0.clone());
    let _ = cf.evaluate(&q0, &qd0);
    let _ = cp.evaluate(&q0, &qd0);
    let log = &full.log;
    let idx = |name: String| log.index(&name).expect("log column");
    let iq = idx("q_1".into());
    let iqd = idx("qd_1".into());
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    let rows = log.rows();
    let stride = (rows / 500).max(1);
    for row_i in (0..rows).step_by(stride) {
        let row = log.row(row_i);
        let t = row[0];
        let q = DVector::from_column_slice(&row[iq..iq + n]);
        let qd = DVector::from_column_slice(&row[iqd..iqd + n]);
        if kind == ControllerKind::LocalTanks {
            // The controller state of the kept levels, copied from the full run.
            let levels: Vec<(Vec<f64>, f64)> = (2..=sc.levels.len())
                .map(|lvl| {
                    let mut x_hat = Vec::new();
                    let mut c = 1;
                    while let Some(ix) = log.index(&format!("xhat_{lvl}_{c}")) {
                        x_hat.push(row[ix]);
                        c += 1;
                    }
                    (x_hat, row[idx(format!("tank_{lvl}"))])
                })
                .collect();
            let view = levels.iter().map(|(x, e)| (x.as_slice(), *e));
            let fs = cio::local_tanks_state(view.clone());
            let ps = cio::local_tanks_state(view.take(k - 1));
            cf.read_state(&fs).map_err(control_at(t))?;
            cp.read_state(&ps).map_err(control_at(t))?;
        }
        let af = task_accel(&mut cf, &sc.model, &mut data, t, &q, &qd, k)?;
        let ap = task_accel(&mut cp, &sc.model, &mut data, t, &q, &qd, k)?;
        for (x, y) in af.iter().zip(&ap) {
            worst = worst.max((x - y).abs());
            scale = scale.max(x.abs());
        }
    }
    Ok(worst / scale.max(1e-300))
}

/// `ẍ_j = J_j q̈ + J̇_j q̇` of the first `levels` levels under the controller's torque at
/// `(q, q̇)`.
fn task_accel(
    ctrl: &mut Controller,
    model: &Model,
    data: &mut Data,
    t: f64,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    levels: usize,
) -> SimResult<Vec<f64>> {
    let tau = ctrl.evaluate(q, qd).map_err(control_at(t))?.clone();
    strata_dynamics::update_kinematics(model, data, q, qd).map_err(dynamics_at(t))?;
    strata_dynamics::forward_dynamics(model, data, &tau).map_err(dynamics_at(t))?;
    let qdd = &data.qdd;
    let mut out = Vec::new();
    for (j, jd) in cio::task_jacobians(ctrl, levels) {
        let a = j * qdd + jd * qd;
        out.extend(a.iter().copied());
    }
    Ok(out)
}
