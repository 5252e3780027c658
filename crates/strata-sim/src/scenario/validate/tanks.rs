//! Energy tanks: `{ initial, max, min }` values, the local tanks the local-tank
//! controller needs, and the global tank (given, or the sum of the local ones).

use super::Ctx;
use crate::scenario::error::Res;
use crate::scenario::file::TankFile;
use crate::scenario::types::LevelDef;
use strata_control::{ControllerKind, TankParams};

/// The largest tank capacity (J) the energy audit can follow: one rounding of a tank
/// value, `E_max · ε ≈ 2.2e-11 J` at this size, stays well below the audit's noise
/// threshold per control period ([`crate::log::NOISE_THRESHOLD`]).
pub const MAX_TANK_ENERGY: f64 = 1e5;

/// A tank: finite energies, `0 ≤ E_min < E_max ≤` [`MAX_TANK_ENERGY`],
/// `E_init ∈ [0, E_max]` (default `E_max`).
pub(super) fn tank(cx: &Ctx, at: &str, t: &TankFile) -> Res<TankParams> {
    let initial = t.initial.unwrap_or(t.max);
    if ![initial, t.max, t.min].iter().all(|x| x.is_finite()) {
        return cx.err(at, "energies must be finite");
    }
    if t.min < 0.0 {
        return cx.err(at, format!("E_min = {} must be ≥ 0", t.min));
    }
    if t.max <= 0.0 {
        return cx.err(
            at,
            format!(
                "E_max = {} holds no energy: a tank needs E_max > 0 (and E_min below it) for its \
                 clutch to pass any energy; give the level a tank of a few joules, or run it \
                 with the classical controller",
                t.max
            ),
        );
    }
    if t.min >= t.max {
        return cx.err(
            at,
            format!(
                "E_min = {} must be below E_max = {}: the clutch opens below E_min, so the \
                 tank could never be used",
                t.min, t.max
            ),
        );
    }
    if t.max > MAX_TANK_ENERGY {
        return cx.err(
            at,
            format!(
                "E_max = {:e} J is too large for the energy audit: one rounding of the tank \
                 value is {:.1e} J, against the audit's threshold of {:e} J per control \
                 period, so energy the controller generates would be hidden; use at most \
                 {MAX_TANK_ENERGY:e} J (robot tasks need a few joules)",
                t.max,
                t.max * f64::EPSILON,
                crate::log::NOISE_THRESHOLD
            ),
        );
    }
    if initial < 0.0 || initial > t.max {
        return cx.err(
            at,
            format!("E_init = {initial} must be in [0, E_max = {}]", t.max),
        );
    }
    Ok(TankParams {
        initial,
        max: t.max,
        min: t.min,
    })
}

/// The local-tank controller needs a tank on every level ≥ 2.
pub(super) fn require_local_tanks(
    cx: &Ctx,
    controllers: &[ControllerKind],
    levels: &[LevelDef],
) -> Res<()> {
    let needs_local = controllers.contains(&ControllerKind::LocalTanks);
    for (li, l) in levels.iter().enumerate().skip(1) {
        if needs_local && l.tank.is_none() {
            return cx.err(
                format!("levels[{}].tank", li + 1),
                "the local-tank controller needs a tank { initial, max, min } on every level ≥ 2",
            );
        }
    }
    Ok(())
}

/// `[global_tank]`, or (as in the paper) the sums of the local tanks when every level
/// ≥ 2 has one; required by the global-tank controller.
pub(super) fn global_tank(
    cx: &Ctx,
    controllers: &[ControllerKind],
    given: Option<&TankFile>,
    levels: &[LevelDef],
) -> Res<Option<TankParams>> {
    let global = match given {
        Some(t) => Some(tank(cx, "global_tank", t)?),
        None => {
            let tanks: Vec<TankParams> = levels.iter().skip(1).filter_map(|l| l.tank).collect();
            if tanks.len() == levels.len() - 1 && !tanks.is_empty() {
                Some(TankParams {
                    initial: tanks.iter().map(|t| t.initial).sum(),
                    max: tanks.iter().map(|t| t.max).sum(),
                    min: tanks.iter().map(|t| t.min).sum(),
                })
            } else {
                None
            }
        }
    };
    if controllers.contains(&ControllerKind::GlobalTank) && global.is_none() {
        return cx.err(
            "global_tank",
            "the global-tank controller needs [global_tank] (or local tanks on every level ≥ 2 to sum)",
        );
    }
    Ok(global)
}
