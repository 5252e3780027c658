//! `[robot]` and `[initial]`: the model, its gravity and the initial state.

use super::{finite_all, joint_list, Ctx};
use crate::scenario::error::Res;
use crate::scenario::file::RobotFile;
use nalgebra::{DVector, Vector3};
use std::path::{Path, PathBuf};
use strata_dynamics::{builtin, Data, DynamicsError, Model};

/// The validated robot.
pub(super) struct Robot {
    /// The model, with the scenario's gravity.
    pub model: Model,
    /// `paper-planar6` or the URDF path.
    pub label: String,
    /// The built-in robot's initial configuration (none for a URDF).
    pub default_q: Option<DVector<f64>>,
}

/// The robot of `[robot]`: a built-in one or a URDF (relative to `base`) with locks,
/// and the gravity vector.
pub(super) fn robot(cx: &Ctx, r: &RobotFile, base: Option<&Path>) -> Res<Robot> {
    let (mut model, label, default_q) = match (&r.builtin, &r.urdf) {
        (Some(_), Some(_)) => return cx.err("robot", "give either `builtin` or `urdf`, not both"),
        (None, None) => {
            return cx.err(
                "robot",
                "needs `builtin = \"paper-planar6\"` or `urdf = \"FILE\"`",
            )
        }
        (Some(b), None) => {
            if b != "paper-planar6" {
                return cx.err(
                    "robot.builtin",
                    format!("unknown built-in robot '{b}' (available: paper-planar6)"),
                );
            }
            if !r.locks.is_empty() {
                return cx.err("robot.locks", "locks apply to URDF robots only");
            }
            let m = builtin::paper_planar6();
            (
                m,
                b.clone(),
                Some(DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0)),
            )
        }
        (None, Some(u)) => {
            let p = PathBuf::from(u);
            let p = match base {
                Some(b) if p.is_relative() => b.join(p),
                _ => p,
            };
            let locks: Vec<(String, f64)> = r.locks.iter().map(|(k, v)| (k.clone(), *v)).collect();
            if locks.iter().any(|(_, v)| !v.is_finite()) {
                return cx.err("robot.locks", "lock positions must be finite");
            }
            let m = Model::from_urdf_file_with_locks(&p, &locks).or_else(|e| match e {
                DynamicsError::LockedFollower {
                    ref source_joint, ..
                } => cx.err(
                    "robot.locks",
                    format!("{e} (`locks = {{ {source_joint} = 0.0 }}`)"),
                ),
                DynamicsError::UnknownName { .. } => cx.err(
                    "robot.locks",
                    format!("{e}: not a joint of {}", p.display()),
                ),
                e => cx.err("robot.urdf", e.to_string()),
            })?;
            (m, p.display().to_string(), None)
        }
    };
    if let Some(g) = &r.gravity {
        if g.len() != 3 || !finite_all(g) {
            return cx.err("robot.gravity", "needs three finite numbers [gx, gy, gz]");
        }
        model
            .set_gravity(Vector3::new(g[0], g[1], g[2]))
            .or_else(|e| cx.err("robot.gravity", e.to_string()))?;
    }
    Ok(Robot {
        model,
        label,
        default_q,
    })
}

/// A vector of one number per joint (`initial.q`, `initial.qd`); `default` (else zeros)
/// when absent.
pub(super) fn joint_vector(
    cx: &Ctx,
    at: &str,
    model: &Model,
    v: &Option<Vec<f64>>,
    default: Option<DVector<f64>>,
) -> Res<DVector<f64>> {
    let n = model.nv();
    match v {
        None => Ok(default.unwrap_or_else(|| DVector::zeros(n))),
        Some(v) if v.len() != n => cx.err(
            at,
            format!(
                "has {} entries, the robot has {n} joints ({})",
                v.len(),
                joint_list(model)
            ),
        ),
        Some(v) if !finite_all(v) => cx.err(at, "must be finite"),
        Some(v) => Ok(DVector::from_column_slice(v)),
    }
}

/// The mass matrix at the initial configuration must be positive definite to working
/// precision: a joint that moves (almost) no mass makes `M` singular, and every law
/// needs `M⁻¹`. The error names the joint the null direction belongs to most and how
/// to lock it.
pub(super) fn check_mass_matrix(cx: &Ctx, model: &Model, data: &mut Data) -> Res<()> {
    strata_dynamics::crba(model, data);
    let m = &data.mass_matrix;
    let eig = nalgebra::SymmetricEigen::new(m.clone());
    let (mut imin, mut lmax) = (0, 0.0f64);
    for (i, &l) in eig.eigenvalues.iter().enumerate() {
        lmax = lmax.max(l.abs());
        if l < eig.eigenvalues[imin] {
            imin = i;
        }
    }
    let lmin = eig.eigenvalues[imin];
    if lmin > MASS_MATRIX_RCOND * lmax {
        return Ok(());
    }
    let v = eig.eigenvectors.column(imin);
    let j = v.iamax();
    let name = model.joint_names().nth(j).unwrap_or("?").to_string();
    cx.err(
        "robot",
        format!(
            "the mass matrix at the initial configuration is singular (smallest eigenvalue \
             {lmin:.1e}, largest {lmax:.1e}; its direction is mostly joint '{name}'): that joint \
             moves almost no mass; lock it (`locks = {{ {name} = 0.0 }}` in [robot]) or give \
             its child link an inertia"
        ),
    )
}

/// Smallest eigenvalue of `M(q0)` relative to its largest that a scenario accepts.
const MASS_MATRIX_RCOND: f64 = 1e-12;
