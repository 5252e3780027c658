//! A level with tank dynamics (levels 2…r of both tank laws): the virtual coordinates
//! `x̂_i` (14), the force (16) and the tank flow, for a clutch `β` decided by the
//! [`local`](super::local) or [`global`](super::global) law.

use super::damping::Which;
use super::level::LevelState;
use super::{add_scaled, copy};
use crate::error::Result;
use crate::geometry::rotation_difference;
use crate::task::Geometry;

/// Pass 1: the deviation `x_i ⊖ x̂_i`, `ŵ_i = w_i + K_P,i (x_i ⊖ x̂_i)` (14), and the
/// coefficients of the tank flow `flow(β) = base + β c` with `base = κᵀDκ` and
/// `c = ŵᵀ(Dκ − ∇V)`.
pub(crate) fn flow_coefficients(lvl: &mut LevelState) -> Result<(f64, f64)> {
    for b in &lvl.blocks {
        match b.geometry {
            Geometry::Euclidean => {
                for a in 0..b.dim {
                    lvl.tmp_m2[b.vel + a] = lvl.x[b.coord + a] - lvl.x_hat[b.coord + a];
                }
            }
            Geometry::Rotation => {
                let d = rotation_difference(
                    &lvl.x.as_slice()[b.coord..b.coord + 9],
                    &lvl.x_hat.as_slice()[b.coord..b.coord + 9],
                );
                lvl.tmp_m2.rows_mut(b.vel, 3).copy_from(&d);
            }
        }
    }
    lvl.deviation = lvl.tmp_m2.norm();
    copy(&mut lvl.w_hat, &lvl.w);
    add_scaled(&mut lvl.w_hat, lvl.drift_gain, &lvl.tmp_m2);
    lvl.apply_damping(Which::Kappa)?;
    let base = lvl.kappa.dot(&lvl.tmp_m);
    for (t, g) in lvl.tmp_m.as_mut_slice().iter_mut().zip(lvl.grad.as_slice()) {
        *t -= g;
    }
    let c = lvl.w_hat.dot(&lvl.tmp_m);
    Ok((base, c))
}

/// Pass 2, with the level's clutch `β` set: `x̂̇_i = κ_i + β ŵ_i`, the force (16) and
/// the flow `x̂̇ᵀDx̂̇ + βŵᵀF` (returned; the tank's rate follows from its valve).
pub(crate) fn force_and_flow(lvl: &mut LevelState) -> Result<f64> {
    copy(&mut lvl.x_hat_dot, &lvl.kappa);
    add_scaled(&mut lvl.x_hat_dot, lvl.beta, &lvl.w_hat);
    lvl.apply_damping(Which::XHatDot)?;
    spring_damper_force(lvl);
    lvl.flow = lvl.x_hat_dot.dot(&lvl.tmp_m) + lvl.beta * lvl.w_hat.dot(&lvl.force);
    Ok(lvl.flow)
}

/// `F_i = −∇V_i − D_i x̂̇_i`, with `D_i x̂̇_i` already in `tmp_m`.
pub(crate) fn spring_damper_force(lvl: &mut LevelState) {
    for ((f, g), dx) in lvl
        .force
        .iter_mut()
        .zip(lvl.grad.as_slice())
        .zip(lvl.tmp_m.as_slice())
    {
        *f = -g - dx;
    }
}
