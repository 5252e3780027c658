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

use crate::scenario::{controller_name, Scenario};
use crate::sim::{simulate, Run, SimError};
use nalgebra::DVector;
use serde::Serialize;
use strata_control::{Controller, ControllerKind};
use strata_dynamics::Data;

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

fn task_accel(
    ctrl: &mut Controller,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    levels: usize,
) -> Result<Vec<f64>, String> {
    let tau = ctrl.evaluate(q, qd).map_err(|e| e.to_string())?.clone();
    let model = ctrl.model().clone();
    strata_dynamics::update_kinematics(&model, data, q, qd).map_err(|e| e.to_string())?;
    strata_dynamics::forward_dynamics(&model, data, &tau).map_err(|e| e.to_string())?;
    let qdd = data.qdd.clone();
    let mut out = Vec::new();
    for l in ctrl.hierarchy().levels().iter().take(levels) {
        let a = l.jacobian() * &qdd + l.jacobian_dot() * qd;
        out.extend(a.iter().copied());
    }
    Ok(out)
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
) -> Result<Vec<DecouplingCheck>, SimError> {
    let kind = full.kind;
    let r = sc.levels.len();
    let n = sc.model.nv();
    let mut out = Vec::new();
    for (ki, &k) in kept.iter().enumerate() {
        if k == 0 || k >= r {
            continue;
        }
        let cut = sc.truncated(k);
        // Trajectories.
        let mut traj = Vec::new();
        let part = if trajectories {
            Some(simulate(&cut, kind, full.mode, &mut |f| {
                progress((ki as f64 + f) / kept.len() as f64)
            })?)
        } else {
            None
        };
        for j in (1..=k).filter(|_| trajectories) {
            let part = part.as_ref().expect("simulated");
            let mut worst: f64 = 0.0;
            let mut c = 1;
            while let (Some(a), Some(b)) = (
                full.log.column(&format!("x_{j}_{c}")),
                part.log.column(&format!("x_{j}_{c}")),
            ) {
                for (x, y) in a.iter().zip(&b) {
                    worst = worst.max((x - y).abs());
                }
                c += 1;
            }
            traj.push(worst);
        }
        // Instantaneous task accelerations along the full run.
        let accel = if kind == ControllerKind::GlobalTank {
            None
        } else {
            let mut cf = Controller::new(sc.model.clone(), sc.controller_config(kind))
                .map_err(|e| SimError::Control { t: 0.0, source: e })?;
            let mut cp = Controller::new(cut.model.clone(), cut.controller_config(kind))
                .map_err(|e| SimError::Control { t: 0.0, source: e })?;
            // The task accelerations J q̈ + J̇ q̇ need J̇ on every kept level.
            cf.set_unused_rates(true);
            cp.set_unused_rates(true);
            let mut data = Data::new(&sc.model);
            let q0 = sc.q0.clone();
            let qd0 = sc.qd0.clone();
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
            let mut fs = vec![0.0; cf.state_len()];
            let mut ps = vec![0.0; cp.state_len()];
            for row_i in (0..rows).step_by(stride) {
                let row = log.row(row_i);
                let q = DVector::from_column_slice(&row[iq..iq + n]);
                let qd = DVector::from_column_slice(&row[iqd..iqd + n]);
                if kind == ControllerKind::LocalTanks {
                    // State: x̂ of levels 2..r, then tanks of levels 2..r.
                    let (mut a, mut b) = (0, 0);
                    for lvl in 2..=r {
                        let mut c = 1;
                        while let Some(ix) = log.index(&format!("xhat_{lvl}_{c}")) {
                            fs[a] = row[ix];
                            a += 1;
                            if lvl <= k {
                                ps[b] = row[ix];
                                b += 1;
                            }
                            c += 1;
                        }
                    }
                    for lvl in 2..=r {
                        let e = row[idx(format!("tank_{lvl}"))];
                        fs[a] = e;
                        a += 1;
                        if lvl <= k {
                            ps[b] = e;
                            b += 1;
                        }
                    }
                    cf.read_state(&fs).map_err(|e| SimError::Control {
                        t: row[0],
                        source: e,
                    })?;
                    cp.read_state(&ps).map_err(|e| SimError::Control {
                        t: row[0],
                        source: e,
                    })?;
                }
                let af = task_accel(&mut cf, &mut data, &q, &qd, k)
                    .map_err(|_| SimError::Diverged { t: row[0] })?;
                let ap = task_accel(&mut cp, &mut data, &q, &qd, k)
                    .map_err(|_| SimError::Diverged { t: row[0] })?;
                for (x, y) in af.iter().zip(&ap) {
                    worst = worst.max((x - y).abs());
                    scale = scale.max(x.abs());
                }
            }
            Some(worst / scale.max(1e-300))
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
