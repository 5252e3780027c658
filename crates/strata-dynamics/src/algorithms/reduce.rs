//! Models with mimic joints: the algorithms compute per body (one column per moving
//! joint, as if every joint were free) and these functions reduce the results to the
//! coordinates of `q`. With `G` the constant map from `q̇` to the joint velocities
//! (`G[b, dof_b] = multiplier_b`), the constrained system has `M = Gᵀ M_b G`,
//! `C = Gᵀ C_b G` (so `Ṁ = C + Cᵀ` still holds), `g = Gᵀ g_b` and `τ = Gᵀ τ_b`.

use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// `out = Gᵀ ext G` (`ext` is `nbodies × nbodies`, `out` is `nv × nv`); with
/// `symmetric`, the lower triangle is copied from the upper so that `out` is exactly
/// symmetric.
pub(super) fn reduce_matrix(
    model: &Model,
    ext: &DMatrix<f64>,
    out: &mut DMatrix<f64>,
    symmetric: bool,
) {
    let n = out.nrows();
    let nb = ext.nrows();
    let e = ext.as_slice();
    let o = out.as_mut_slice();
    o.fill(0.0);
    let bodies = model.bodies();
    for (b, bb) in bodies.iter().enumerate() {
        for (a, ba) in bodies.iter().enumerate() {
            o[ba.dof + bb.dof * n] += ba.multiplier * bb.multiplier * e[a + b * nb];
        }
    }
    if symmetric {
        for j in 0..n {
            for i in 0..j {
                o[j + i * n] = o[i + j * n];
            }
        }
    }
}

/// `out = Gᵀ ext` (`ext` has one entry per body, `out` one per coordinate of `q`).
pub(super) fn reduce_vector(model: &Model, ext: &DVector<f64>, out: &mut DVector<f64>) {
    out.fill(0.0);
    for (b, body) in model.bodies().iter().enumerate() {
        out[body.dof] += body.multiplier * ext[b];
    }
}

/// The joint velocity (or acceleration) of body `b` from the coordinates' `v`.
#[inline(always)]
pub(super) fn body_rate(model: &Model, b: usize, v: &[f64]) -> f64 {
    let body = &model.bodies()[b];
    if body.mimics.is_some() {
        body.multiplier * v[body.dof]
    } else {
        v[body.dof]
    }
}
