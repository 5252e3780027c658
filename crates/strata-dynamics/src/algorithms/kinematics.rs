//! Forward kinematics and velocities of the tree, and the placement and velocity of
//! frames read from them.

use super::check_vec;
use super::reduce::body_rate;
use crate::data::Data;
use crate::error::Result;
use crate::model::{DofKind, Model};
use crate::spatial::{ang, cross_motion, lin, spatial, Transform};
use nalgebra::{DVector, Vector3, Vector6};

/// Forward kinematics and velocities: body placements, world motion subspaces `S_i`,
/// their derivatives `Ṡ_i`, body velocities and world inertias. Every other algorithm
/// reads these, so call this first for each new `(q, q̇)`.
pub fn update_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Result<()> {
    let n = model.nv();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    data.q.copy_from(q);
    data.qd.copy_from(qd);
    for (i, body) in model.bodies().iter().enumerate() {
        let p = &body.placement;
        let axis = body.axis.as_ref();
        let q_i = if body.mimics.is_some() {
            body.multiplier * q[body.dof] + body.offset
        } else {
            q[body.dof]
        };
        let local = match body.kind {
            DofKind::Revolute => {
                let (s, c) = q_i.sin_cos();
                let [pa, paa] = model.rodrigues(i);
                Transform {
                    rotation: p.rotation + pa * s + paa * (1.0 - c),
                    translation: p.translation,
                }
            }
            DofKind::Prismatic => Transform {
                rotation: p.rotation,
                translation: p.translation + p.rotation * (axis * q_i),
            },
        };
        let (placement, v_parent) = match body.parent {
            Some(pi) => (data.body_placement[pi].compose(&local), data.velocity[pi]),
            None => (local, Vector6::zeros()),
        };
        let w = placement.rotation * axis;
        let s = match body.kind {
            DofKind::Revolute => spatial(&placement.translation.cross(&w), &w),
            DofKind::Prismatic => spatial(&w, &Vector3::zeros()),
        };
        let v = v_parent + s * body_rate(model, i, qd.as_slice());
        data.motion_subspace[i] = s;
        data.motion_subspace_dot[i] = cross_motion(&v, &s);
        data.velocity[i] = v;
        data.inertia_world[i] = body.inertia.transformed(&placement);
        data.body_placement[i] = placement;
    }
    Ok(())
}

/// World placement of frame `frame` (index from [`Model::frame_index`]).
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Transform {
    let f = &model.frames()[frame];
    match f.body {
        Some(b) => data.body_placement[b].compose(&f.placement),
        None => f.placement,
    }
}

/// Velocity of a frame: linear velocity of its origin and angular velocity, in world
/// axes (the local-world-aligned twist).
pub fn frame_velocity(model: &Model, data: &Data, frame: usize) -> Vector6<f64> {
    let f = &model.frames()[frame];
    match f.body {
        Some(b) => {
            let p = frame_placement(model, data, frame).translation;
            let v = &data.velocity[b];
            spatial(&(lin(v) + ang(v).cross(&p)), &ang(v))
        }
        None => Vector6::zeros(),
    }
}
