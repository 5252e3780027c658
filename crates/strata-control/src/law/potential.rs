//! Task errors and potentials `V_i` with their gradients, per task block: quadratic
//! springs, the rotation potential `k (1 − cos θ)` on SO(3) and unilateral springs.

use super::level::{LevelState, PotentialKind};
use crate::error::Result;
use crate::geometry::{rotation_difference, rotation_potential};
use crate::task::Geometry;

/// Whether a unilateral coordinate's offset `e = x − bound` violates the bound.
#[inline(always)]
fn violates(e: f64, below: bool) -> bool {
    (below && e < 0.0) || (!below && e > 0.0)
}

/// `‖x_i ⊖ x_i^d‖` in the task's own coordinates (for a unilateral block, the violation
/// of its bound).
pub(crate) fn update_error(lvl: &mut LevelState) {
    let mut err2 = 0.0_f64;
    for b in &lvl.blocks {
        let (x, xd) = (
            &lvl.x.as_slice()[b.coord..],
            &lvl.target.as_slice()[b.coord..],
        );
        err2 += match (b.geometry, b.potential) {
            (Geometry::Rotation, _) => rotation_difference(&x[..9], &xd[..9]).norm_squared(),
            (_, PotentialKind::Unilateral { bound, below, .. }) => {
                let e = x[0] - bound;
                if violates(e, below) {
                    e * e
                } else {
                    0.0
                }
            }
            _ => (0..b.dim).map(|a| (x[a] - xd[a]).powi(2)).sum::<f64>(),
        };
    }
    lvl.error = err2.sqrt();
}

/// `γ V_i` and `γ ∇V_i` at the coordinates the force uses: `x̂_i` on levels with tank
/// dynamics, `x_i` otherwise (`γ` the port guard's scale, [`crate::port`]).
pub(crate) fn update_potential(lvl: &mut LevelState) -> Result<()> {
    let coords = if lvl.tanked { &lvl.x_hat } else { &lvl.x };
    lvl.diff.as_mut_slice().fill(0.0);
    for b in &lvl.blocks {
        if b.potential == PotentialKind::Quadratic {
            for a in 0..b.dim {
                lvl.diff[b.vel + a] = coords[b.coord + a] - lvl.target[b.coord + a];
            }
        }
    }
    super::damping::mat_vec(&lvl.k_quad, lvl.diff.as_slice(), lvl.grad.as_mut_slice())?;
    let mut v = 0.5 * lvl.diff.dot(&lvl.grad);
    for b in &lvl.blocks {
        match b.potential {
            PotentialKind::Quadratic => {}
            PotentialKind::Rotation(k) => {
                let c = &coords.as_slice()[b.coord..b.coord + 9];
                let xd = &lvl.target.as_slice()[b.coord..b.coord + 9];
                let (vr, g) = rotation_potential(c, xd, k);
                v += vr;
                lvl.grad.rows_mut(b.vel, 3).copy_from(&g);
            }
            PotentialKind::Unilateral { k, bound, below } => {
                let e = coords[b.coord] - bound;
                let active = violates(e, below);
                lvl.grad[b.vel] = if active { k * e } else { 0.0 };
                v += if active { 0.5 * k * e * e } else { 0.0 };
            }
        }
    }
    lvl.potential_unscaled = v;
    lvl.potential = v;
    if lvl.port_scale != 1.0 {
        lvl.potential *= lvl.port_scale;
        for g in lvl.grad.iter_mut() {
            *g *= lvl.port_scale;
        }
    }
    Ok(())
}
