//! Local energy tanks (Section III, (13)–(22)): each level 2…r exchanges energy with its
//! own tank `E_i`, so a level whose task is infeasible can only spend what its tank holds
//! and the lower levels cannot drain the higher ones.

use super::level::LevelState;
use crate::config::Clutch;

/// The level's clutch `β_i` from its own tank, for flow coefficients `(base, c)` over a
/// period `h`.
pub(crate) fn set_clutch(lvl: &mut LevelState, clutch: Clutch, h: f64, (base, c): (f64, f64)) {
    if let Some(tank) = lvl.tank.as_mut() {
        lvl.beta = tank.set_clutch(clutch, h, base, c);
    }
}

/// The level's valve and tank rate for the flow of this evaluation.
pub(crate) fn open_valve(lvl: &mut LevelState) {
    let flow = lvl.flow;
    if let Some(tank) = lvl.tank.as_mut() {
        tank.open_valve(flow);
    }
}
