//! Inverse dynamics by the recursive Newton–Euler algorithm, and the generalized gravity
//! `g(q)` of eq. (1) of Dietrich et al.

use super::check_vec;
use super::crba::composite_inertias;
use super::reduce::{body_rate, reduce_vector};
use crate::data::Data;
use crate::error::Result;
use crate::model::Model;
use crate::spatial::{cross_force, spatial, SpatialInertia};
use nalgebra::{DVector, Vector3, Vector6};

/// Spatial acceleration that stands for gravity: the base accelerates upwards.
#[inline]
fn gravity_acceleration(model: &Model) -> Vector6<f64> {
    spatial(&(-model.gravity()), &Vector3::zeros())
}

/// `S · (Y a_g)`: the torque of gravity on inertia `y` about motion `s`, with the
/// gravity acceleration `a_g = (−g, 0)`, for which `Y a_g = (−m g, g × h)`.
#[inline]
pub(super) fn gravity_component(y: &SpatialInertia, s: &Vector6<f64>, g: &Vector3<f64>) -> f64 {
    let f = spatial(&(-g * y.mass), &g.cross(&y.first_moment));
    s.dot(&f)
}

/// Generalized gravity `g(q)` into `data.gravity_torque`: `g_i = S_iᵀ Ycrb_i a_g` with
/// the composite inertias of the subtrees (the same numbers as in
/// [`compute_all_terms`]).
pub fn gravity_torque(model: &Model, data: &mut Data) {
    composite_inertias(model, data);
    let g = model.gravity();
    let mimic = model.has_mimic();
    let out = if mimic {
        &mut data.ext.gravity_torque
    } else {
        &mut data.gravity_torque
    };
    for i in 0..model.nbodies() {
        out[i] = gravity_component(&data.composite[i], &data.motion_subspace[i], &g);
    }
    if mimic {
        reduce_vector(model, &data.ext.gravity_torque, &mut data.gravity_torque);
    }
}

/// Sums body forces over subtrees and projects them on the joints, into `data.tau`.
fn backward_torques(model: &Model, data: &mut Data) {
    let mimic = model.has_mimic();
    let tau = if mimic {
        &mut data.ext.tau
    } else {
        &mut data.tau
    };
    for i in (0..model.nbodies()).rev() {
        tau[i] = data.motion_subspace[i].dot(&data.force[i]);
        if let Some(p) = model.bodies()[i].parent {
            let f = data.force[i];
            data.force[p] += f;
        }
    }
    if mimic {
        reduce_vector(model, &data.ext.tau, &mut data.tau);
    }
}

/// Inverse dynamics (recursive Newton–Euler): `τ = M q̈ + C q̇ + g` for the `(q, q̇)` of
/// the last kinematics update, into `data.tau`.
pub fn rnea(model: &Model, data: &mut Data, qdd: &DVector<f64>) -> Result<()> {
    check_vec("qdd", qdd, model.nv())?;
    rnea_unchecked(model, data, Some(qdd.as_slice()));
    Ok(())
}

/// RNEA without argument checks; `qdd = None` means zero acceleration (bias torques).
pub(super) fn rnea_unchecked(model: &Model, data: &mut Data, qdd: Option<&[f64]>) {
    let a0 = gravity_acceleration(model);
    for (i, body) in model.bodies().iter().enumerate() {
        let a_parent = body.parent.map_or(a0, |p| data.acc[p]);
        let qdd_i = qdd.map_or(0.0, |a| body_rate(model, i, a));
        let qd_i = body_rate(model, i, data.qd.as_slice());
        let a = a_parent + data.motion_subspace_dot[i] * qd_i + data.motion_subspace[i] * qdd_i;
        data.acc[i] = a;
        let y = &data.inertia_world[i];
        let v = &data.velocity[i];
        data.force[i] = y.mul_motion(&a) + cross_force(v, &y.mul_motion(v));
    }
    backward_torques(model, data);
}
