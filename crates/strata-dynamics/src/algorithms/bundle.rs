//! The one-pass bundle of one control step: kinematics, `M`, `C`, `Ṁ` and `g`.

use super::coriolis::{composite_factors, mass_matrix_dot_from_coriolis};
use super::crba::composite_inertias;
use super::kinematics::update_kinematics;
use super::rnea::gravity_component;
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::ang;
use nalgebra::{DVector, Vector3};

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
    let n = model.nv();
    mass_and_coriolis(n, model, data, &g, gravity_free);
    mass_matrix_dot_from_coriolis(data);
    Ok(())
}

/// `M`, `C` and `g` of [`compute_all_terms`] from the composite inertias and factors:
/// for each joint `k`, its entries with every ancestor `i` (and itself).
#[inline(always)]
fn mass_and_coriolis(
    n: usize,
    model: &Model,
    data: &mut Data,
    g: &Vector3<f64>,
    gravity_free: bool,
) {
    let m = &mut data.mass_matrix.as_mut_slice()[..n * n];
    let c = &mut data.coriolis_matrix.as_mut_slice()[..n * n];
    m.fill(0.0);
    c.fill(0.0);
    for k in 0..n {
        let s_k = &data.motion_subspace[k];
        let ycrb = &data.composite[k];
        let bcrb = &data.composite_factor[k];
        let support = model.support(k);
        let f = ycrb.mul_motion(s_k);
        let df = ycrb.mul_motion(&data.motion_subspace_dot[k]) + bcrb.mul_motion(s_k);
        // Bᵀ S has no linear part: only its angular part pairs with S_j below.
        let b = ang(&bcrb.transpose_mul_motion(s_k));
        // (No gravity, e.g. a robot moving in a horizontal plane: no products.)
        data.gravity_torque[k] = if gravity_free {
            0.0
        } else {
            gravity_component(ycrb, s_k, g)
        };
        for &i in support {
            let s_i = &data.motion_subspace[i];
            let mik = s_i.dot(&f);
            m[k + i * n] = mik;
            m[i + k * n] = mik;
            c[i + k * n] = s_i.dot(&df);
        }
        for &j in &support[1..] {
            c[k + j * n] =
                f.dot(&data.motion_subspace_dot[j]) + b.dot(&ang(&data.motion_subspace[j]));
        }
    }
}
