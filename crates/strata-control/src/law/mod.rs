//! The control laws of the paper, level by level: classical (5), local energy tanks
//! (Section III, (13)–(22)) and one global energy tank (Section IV).
//!
//! Every law computes, per level `i`, the velocities `ẋ_i = J_i q̇`, `κ_i` (the level's
//! own directions) and `w_i = ẋ_i − κ_i` (from the higher levels), the potential
//! `V_i` with its gradient ([`potential`]) and the damping `D_i` ([`damping`]); they
//! differ in the coordinates the spring acts on and the velocity the damper sees:
//!
//! - [`classical`]: `F_i = −∇V_i(x_i) − D_i ẋ_i` on every level.
//! - Tank laws, levels 2…r ([`tanked`]): virtual coordinates `x̂_i` with
//!   `x̂̇_i = β ŵ_i + κ_i`, `ŵ_i = w_i + K_P,i (x_i ⊖ x̂_i)` (14) and
//!   `F_i = −∇V_i(x̂_i) − D_i x̂̇_i` (16); the energy the level's force takes from the
//!   coupling flows through a tank, `Ė = (1 − α)(x̂̇ᵀ D x̂̇ + β ŵᵀ F)`, integrated directly
//!   (never divided by a state). With `D` symmetric the flow is affine in the clutch,
//!   `flow(β) = κᵀDκ + β ŵᵀ(Dκ − ∇V)`, so the largest admissible `β ≤ β_clutch(E)` that
//!   keeps `E + h·flow ≥ 0` over a period `h` is explicit ([`tank`]): the tank never
//!   holds negative energy, whatever the period. The valve closes the tank at `E_max`.
//!   [`local`] gives each level its own tank, [`global`] one tank to all of them.
//!
//! Level 1 has no tank in any law (it has no higher level to be coupled to).

pub(crate) mod classical;
pub(crate) mod damping;
pub(crate) mod global;
pub(crate) mod level;
pub(crate) mod local;
pub(crate) mod potential;
pub(crate) mod tank;
pub(crate) mod tanked;

use crate::decoupling::LevelDecoupling;
use crate::error::{ControlError, Result};
use level::LevelState;
use nalgebra::DVector;
use strata_linalg::strided::MatRef;

/// The part every law shares: rank and kinetic energy of the level's directions, the
/// velocities `ẋ_i`, `κ_i`, `w_i`, this step's damping design, the error and the
/// potential with its gradient at the coordinates the force uses.
pub(crate) fn prepare_level(
    lvl: &mut LevelState,
    hl: &LevelDecoupling,
    qd: &DVector<f64>,
) -> Result<()> {
    lvl.rank = hl.rank;
    lvl.kinetic = hl.kinetic;
    damping::mat_vec(&hl.j, qd.as_slice(), lvl.x_dot.as_mut_slice())?;
    damping::mat_vec(&hl.j, hl.qd_share.as_slice(), lvl.kappa.as_mut_slice())?;
    for ((w, xd), k) in lvl
        .w
        .as_mut_slice()
        .iter_mut()
        .zip(lvl.x_dot.as_slice())
        .zip(lvl.kappa.as_slice())
    {
        *w = xd - k;
    }
    if let Some(zeta) = lvl.damping_ratio {
        let phi = hl
            .task_inverse_inertia()
            .ok_or(ControlError::MissingTaskInertia)?;
        lvl.damping_design.design_factor(MatRef::from(phi), zeta)?;
    }
    potential::update_error(lvl);
    potential::update_potential(lvl)
}

/// `y ← x` on the contiguous storage (nalgebra's generic vector copy costs several times
/// the copy at a task's dimensions).
pub(crate) fn copy(y: &mut DVector<f64>, x: &DVector<f64>) {
    y.as_mut_slice().copy_from_slice(x.as_slice());
}

/// `y ← y + a x` on the contiguous storage (the same sums as nalgebra's
/// `y.axpy(a, x, 1.0)`).
pub(crate) fn add_scaled(y: &mut DVector<f64>, a: f64, x: &DVector<f64>) {
    for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
        *yi += a * xi;
    }
}
