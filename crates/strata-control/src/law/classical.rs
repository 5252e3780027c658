//! The classical law (5) on a level without tank dynamics (every level of the classical
//! controller, level 1 of the tank controllers): `F_i = −∇V_i(x_i) − D_i ẋ_i`.

use super::damping::Which;
use super::level::LevelState;
use super::{copy, tanked};
use crate::error::Result;

/// Pass 1: no virtual coordinates, so `ŵ_i = w_i` and the clutch is closed (`β = 1`).
pub(crate) fn prepare(lvl: &mut LevelState) {
    lvl.deviation = 0.0;
    copy(&mut lvl.w_hat, &lvl.w);
    lvl.beta = 1.0;
}

/// Pass 2: the force along `ẋ_i`; no tank flow.
pub(crate) fn force(lvl: &mut LevelState) -> Result<()> {
    copy(&mut lvl.x_hat_dot, &lvl.x_dot);
    lvl.apply_damping(Which::XHatDot)?;
    tanked::spring_damper_force(lvl);
    lvl.flow = 0.0;
    Ok(())
}
