//! Frame Jacobians and their time derivatives, column by column from the world motion
//! subspaces stored by [`update_kinematics`](super::update_kinematics).

use crate::data::Data;
use crate::error::{DynamicsError, Result};
use crate::model::Model;
use crate::spatial::{ang, lin, spatial};
use nalgebra::{Dyn, Matrix, Matrix3, StorageMut, Vector3, Vector6, U6};

/// Frame in which a frame Jacobian is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// Spatial velocity at the world origin, world axes (Pinocchio `WORLD`).
    World,
    /// Velocity of the frame origin and angular velocity, in the frame's own axes
    /// (Pinocchio `LOCAL`).
    Local,
    /// Velocity of the frame origin and angular velocity, in world axes (Pinocchio
    /// `LOCAL_WORLD_ALIGNED`). This is what task-space controllers use.
    LocalWorldAligned,
}

/// Column `j` of the local-world-aligned Jacobian of a point `p` (world coordinates)
/// that moves with a descendant of body `j`: `(v_j + ω_j × p, ω_j)` for the joint's
/// world motion subspace `S_j = (v_j, ω_j)`. Columns of joints that do not support the
/// point are zero; that choice is the caller's (see [`Model::support`]). This is the
/// column per unit velocity of body `j`'s joint: in the Jacobian with respect to `q̇`
/// it belongs to column `bodies()[j].dof`, scaled by `bodies()[j].multiplier` and
/// added to the other bodies' of that coordinate (the same column unless the model
/// has mimic joints, [`Model::has_mimic`]).
#[inline]
pub fn point_jacobian_column(data: &Data, j: usize, p: &Vector3<f64>) -> Vector6<f64> {
    let s = &data.motion_subspace[j];
    spatial(&(lin(s) + ang(s).cross(p)), &ang(s))
}

/// Time derivative of [`point_jacobian_column`] for the point velocity `ṗ`:
/// `(v̇_j + ω̇_j × p + ω_j × ṗ, ω̇_j)` with `Ṡ_j = (v̇_j, ω̇_j)`.
#[inline]
pub fn point_jacobian_column_dot(
    data: &Data,
    j: usize,
    p: &Vector3<f64>,
    p_dot: &Vector3<f64>,
) -> Vector6<f64> {
    let (s, sd) = (&data.motion_subspace[j], &data.motion_subspace_dot[j]);
    spatial(
        &(lin(sd) + ang(sd).cross(p) + ang(s).cross(p_dot)),
        &ang(sd),
    )
}

/// Frame Jacobian (6 × n, linear rows first) in the chosen reference frame (with
/// respect to `q̇`; a mimic joint adds its column, times its multiplier, to its
/// source's).
pub fn frame_jacobian<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
) -> Result<()> {
    frame_jacobian_impl(model, data, frame, reference, out, false)
}

/// Time derivative `J̇(q, q̇)` of [`frame_jacobian`] in the same reference frame
/// (the exact derivative along the velocity of the last kinematics update).
pub fn frame_jacobian_dot<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
) -> Result<()> {
    frame_jacobian_impl(model, data, frame, reference, out, true)
}

fn frame_jacobian_impl<S: StorageMut<f64, U6, Dyn>>(
    model: &Model,
    data: &Data,
    frame: usize,
    reference: ReferenceFrame,
    out: &mut Matrix<f64, U6, Dyn, S>,
    derivative: bool,
) -> Result<()> {
    let n = model.nv();
    if out.ncols() != n {
        return Err(DynamicsError::Dimension {
            what: "frame Jacobian columns",
            expected: n,
            got: out.ncols(),
        });
    }
    if frame >= model.frames().len() {
        return Err(DynamicsError::Dimension {
            what: "frame index",
            expected: model.frames().len(),
            got: frame,
        });
    }
    let Some(body) = model.frames()[frame].body else {
        out.fill(0.0);
        return Ok(());
    };
    let f = &model.frames()[frame];
    let xb = &data.body_placement[body];
    let p = xb.rotation * f.placement.translation + xb.translation;
    // Frame axes, needed only for the LOCAL reference.
    let rt = match reference {
        ReferenceFrame::Local => (xb.rotation * f.placement.rotation).transpose(),
        _ => Matrix3::identity(),
    };
    let vb = &data.velocity[body];
    // Velocity of the frame origin and angular velocity of the frame (world axes).
    let p_dot = lin(vb) + ang(vb).cross(&p);
    let omega = ang(vb);
    // Columns of the support of `body` are written, all others are zero (columns above
    // `body` are never in its support: parents come first in depth-first order). With
    // mimic joints, a body's column is added to its coordinate's, scaled.
    let support = model.support(body);
    let mimic = model.has_mimic();
    if mimic {
        out.fill(0.0);
    }
    let mut next = 0;
    for j in (0..model.nbodies()).rev() {
        if next >= support.len() || support[next] != j {
            if !mimic && j < n {
                for r in 0..6 {
                    out[(r, j)] = 0.0;
                }
            }
            continue;
        }
        next += 1;
        let col = if !derivative {
            match reference {
                ReferenceFrame::World => data.motion_subspace[j],
                ReferenceFrame::LocalWorldAligned => point_jacobian_column(data, j, &p),
                ReferenceFrame::Local => {
                    let c = point_jacobian_column(data, j, &p);
                    spatial(&(rt * lin(&c)), &(rt * ang(&c)))
                }
            }
        } else {
            match reference {
                ReferenceFrame::World => data.motion_subspace_dot[j],
                ReferenceFrame::LocalWorldAligned => point_jacobian_column_dot(data, j, &p, &p_dot),
                ReferenceFrame::Local => {
                    // d/dt (Rᵀ x) = Rᵀ (ẋ − ω × x)
                    let c = point_jacobian_column(data, j, &p);
                    let cd = point_jacobian_column_dot(data, j, &p, &p_dot);
                    spatial(
                        &(rt * (lin(&cd) - omega.cross(&lin(&c)))),
                        &(rt * (ang(&cd) - omega.cross(&ang(&c)))),
                    )
                }
            }
        };
        if mimic {
            let b = &model.bodies()[j];
            for r in 0..6 {
                out[(r, b.dof)] += b.multiplier * col[r];
            }
        } else {
            for r in 0..6 {
                out[(r, j)] = col[r];
            }
        }
    }
    Ok(())
}
