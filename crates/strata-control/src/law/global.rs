//! One global energy tank (Section IV): the levels 2…r share a tank `E` with one clutch
//! `β` and one valve, so energy one level gives back can feed another.

use super::level::LevelState;
use super::tank::Tank;
use crate::config::Clutch;

/// The shared clutch for the summed flow coefficients `(base, c)` of the tank levels,
/// over a period `h`, set on every level with tank dynamics.
pub(crate) fn set_clutch(
    tank: &mut Tank,
    levels: &mut [LevelState],
    clutch: Clutch,
    h: f64,
    (base, c): (f64, f64),
) {
    let beta = tank.set_clutch(clutch, h, base, c);
    for lvl in levels.iter_mut().filter(|l| l.tanked) {
        lvl.beta = beta;
    }
}
