//! The one-pass bundle of one control step: kinematics, `M`, `C`, `Ṁ` and `g`.

use super::coriolis::{composite_factors, mass_matrix_dot_from_coriolis};
use super::crba::composite_inertias;
use super::kinematics::update_kinematics;
use super::reduce::{reduce_matrix, reduce_vector};
use super::rnea::gravity_component;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{ang, CoriolisFactor, SpatialInertia};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};

/// Everything one control step needs, in one pass: the kinematics of `(q, q̇)` (as
/// [`update_kinematics`], so frame Jacobians and their derivatives can be read
/// afterwards), `M` (`data.mass_matrix`), `C` (`data.coriolis_matrix`), `Ṁ = C + Cᵀ`
/// (`data.mass_matrix_dot`) and `g` (`data.gravity_torque`). The results are
/// bit-for-bit those of the separate functions, but composite inertias are computed once
/// and `M`, `C` and `g` share their products.
pub fn compute_all_terms(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Result<()> {
    update_kinematics(model, data, q, qd)?;
    composite_inertias(model, data);
    composite_factors(model, data);
    let g = model.gravity();
    let gravity_free = g == Vector3::zeros();
    let n = model.nbodies();
    let mimic = model.has_mimic();
    let Data {
        motion_subspace,
        motion_subspace_dot,
        composite,
        composite_factor,
        mass_matrix,
        coriolis_matrix,
        gravity_torque,
        ext,
        ..
    } = data;
    let terms = Terms {
        s: motion_subspace,
        sd: motion_subspace_dot,
        ycrb: composite,
        bcrb: composite_factor,
    };
    // With mimic joints, the per-body results are reduced to the coordinates of q.
    let out = if mimic {
        (
            &mut ext.mass_matrix,
            &mut ext.coriolis_matrix,
            &mut ext.gravity_torque,
        )
    } else {
        (mass_matrix, coriolis_matrix, gravity_torque)
    };
    mass_and_coriolis(n, model, &terms, out, &g, gravity_free);
    if mimic {
        reduce_matrix(model, &data.ext.mass_matrix, &mut data.mass_matrix, true);
        reduce_matrix(
            model,
            &data.ext.coriolis_matrix,
            &mut data.coriolis_matrix,
            false,
        );
        reduce_vector(model, &data.ext.gravity_torque, &mut data.gravity_torque);
    }
    mass_matrix_dot_from_coriolis(data);
    Ok(())
}

/// What [`mass_and_coriolis`] reads: per body, `S`, `Ṡ` and the composite inertias and
/// Coriolis factors of the subtrees.
struct Terms<'a> {
    s: &'a [Vector6<f64>],
    sd: &'a [Vector6<f64>],
    ycrb: &'a [SpatialInertia],
    bcrb: &'a [CoriolisFactor],
}

/// `M`, `C` and `g` of [`compute_all_terms`] (per body: `n` is the number of bodies)
/// from the composite inertias and factors: for each joint `k`, its entries with every
/// ancestor `i` (and itself).
#[inline(always)]
fn mass_and_coriolis(
    n: usize,
    model: &Model,
    t: &Terms<'_>,
    (mass, coriolis, gravity): (&mut DMatrix<f64>, &mut DMatrix<f64>, &mut DVector<f64>),
    g: &Vector3<f64>,
    gravity_free: bool,
) {
    let m = &mut mass.as_mut_slice()[..n * n];
    let c = &mut coriolis.as_mut_slice()[..n * n];
    m.fill(0.0);
    c.fill(0.0);
    for k in 0..n {
        let s_k = &t.s[k];
        let ycrb = &t.ycrb[k];
        let bcrb = &t.bcrb[k];
        let support = model.support(k);
        let f = ycrb.mul_motion(s_k);
        let df = ycrb.mul_motion(&t.sd[k]) + bcrb.mul_motion(s_k);
        // Bᵀ S has no linear part: only its angular part pairs with S_j below.
        let b = ang(&bcrb.transpose_mul_motion(s_k));
        // (No gravity, e.g. a robot moving in a horizontal plane: no products.)
        gravity[k] = if gravity_free {
            0.0
        } else {
            gravity_component(ycrb, s_k, g)
        };
        for &i in support {
            let s_i = &t.s[i];
            let mik = s_i.dot(&f);
            m[k + i * n] = mik;
            m[i + k * n] = mik;
            c[i + k * n] = s_i.dot(&df);
        }
        for &j in &support[1..] {
            c[k + j * n] = f.dot(&t.sd[j]) + b.dot(&ang(&t.s[j]));
        }
    }
}
