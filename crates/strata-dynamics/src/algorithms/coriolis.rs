//! The Coriolis matrix `C(q, q̇)` of eq. (1) of Dietrich et al., factorised so that
//! `Ṁ = C + Cᵀ`, and `Ṁ` from it.

use super::crba::composite_inertias;
use super::reduce::reduce_matrix;
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{ang, CoriolisFactor};

/// Composite Coriolis factors `Bcrb_i` of the subtrees, into `data.composite_factor`.
pub(super) fn composite_factors(model: &Model, data: &mut Data) {
    let n = model.nbodies();
    for i in 0..n {
        data.composite_factor[i] = CoriolisFactor::new(&data.inertia_world[i], &data.velocity[i]);
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let b = data.composite_factor[i];
            data.composite_factor[p].add_assign(&b);
        }
    }
}

/// Coriolis matrix `C(q, q̇)` into `data.coriolis_matrix`: the factorisation of
/// Pinocchio's `computeCoriolisMatrix` (Echeandia & Wensing's `B`), for which
/// `Ṁ = C + Cᵀ` and `C q̇` is the Coriolis/centrifugal vector:
/// `C = Σ_b J_bᵀ (Y_b J̇_b + B_b J_b)` over bodies `b` with body Jacobians `J_b`
/// (with mimic joints, `Gᵀ C_b G` of the per-body matrix, see the module `reduce`).
pub fn coriolis_matrix(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    composite_factors(model, data);
    let n = model.nbodies();
    let mimic = model.has_mimic();
    let c = if mimic {
        data.ext.coriolis_matrix.as_mut_slice()
    } else {
        data.coriolis_matrix.as_mut_slice()
    };
    c.fill(0.0);
    for k in 0..n {
        let s_k = &data.motion_subspace[k];
        let ycrb = &data.composite[k];
        let bcrb = &data.composite_factor[k];
        let support = model.support(k);
        // Column k, rows k and its ancestors: S_iᵀ (Ycrb_k Ṡ_k + Bcrb_k S_k).
        let df = ycrb.mul_motion(&data.motion_subspace_dot[k]) + bcrb.mul_motion(s_k);
        for &i in support {
            c[i + k * n] = data.motion_subspace[i].dot(&df);
        }
        // Row k, strict ancestors j: S_kᵀ (Ycrb_k Ṡ_j + Bcrb_k S_j).
        let a = ycrb.mul_motion(s_k);
        let b = ang(&bcrb.transpose_mul_motion(s_k));
        for &j in &support[1..] {
            c[k + j * n] =
                a.dot(&data.motion_subspace_dot[j]) + b.dot(&ang(&data.motion_subspace[j]));
        }
    }
    if mimic {
        reduce_matrix(
            model,
            &data.ext.coriolis_matrix,
            &mut data.coriolis_matrix,
            false,
        );
    }
}

/// `Ṁ = C + Cᵀ` from the Coriolis matrix already in `data`.
pub(super) fn mass_matrix_dot_from_coriolis(data: &mut Data) {
    let n = data.coriolis_matrix.nrows();
    let c = data.coriolis_matrix.as_slice();
    let md = data.mass_matrix_dot.as_mut_slice();
    let (c, md) = (&c[..n * n], &mut md[..n * n]);
    for j in 0..n {
        for i in 0..n {
            md[i + j * n] = c[i + j * n] + c[j + i * n];
        }
    }
}

/// `Ṁ = C + Cᵀ` into `data.mass_matrix_dot` (computes the Coriolis matrix as well).
pub fn mass_matrix_derivative(model: &Model, data: &mut Data) {
    coriolis_matrix(model, data);
    mass_matrix_dot_from_coriolis(data);
}
