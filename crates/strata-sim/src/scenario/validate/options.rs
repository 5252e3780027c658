//! Top-level options: duration and `[rates]`, the controllers to run, `[clutch]`, the
//! residual level's damping and the rank threshold.

use super::Ctx;
use crate::scenario::error::Res;
use crate::scenario::file::{ClutchFile, ClutchKindFile, RatesFile};
use crate::scenario::names::parse_controller;
use strata_control::{Clutch, ControllerKind};

/// Validated `[rates]`.
pub(super) struct Rates {
    /// Control rate (Hz).
    pub control: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// Log every k-th control period.
    pub log_every: usize,
}

/// `duration` and `[rates]` (at most 1e8 control periods).
pub(super) fn rates(cx: &Ctx, duration: f64, r: &RatesFile) -> Res<Rates> {
    if !(duration > 0.0 && duration.is_finite()) {
        return cx.err("duration", "must be a positive number of seconds");
    }
    if !(r.control > 0.0 && r.control.is_finite()) {
        return cx.err("rates.control", "must be a positive rate in Hz");
    }
    if r.substeps == 0 {
        return cx.err("rates.substeps", "must be ≥ 1");
    }
    if r.log_every == Some(0) {
        return cx.err(
            "rates.log_every",
            "must be ≥ 1 (1 logs every control period)",
        );
    }
    let steps = duration * r.control;
    if steps > 1e8 {
        return cx.err(
            "duration",
            format!("{steps:.3e} control periods is too many"),
        );
    }
    Ok(Rates {
        control: r.control,
        substeps: r.substeps,
        log_every: r
            .log_every
            .unwrap_or_else(|| crate::scenario::default_log_every(r.control)),
    })
}

/// `controllers` (default: all three), duplicates dropped.
pub(super) fn controllers(cx: &Ctx, list: &Option<Vec<String>>) -> Res<Vec<ControllerKind>> {
    let Some(list) = list else {
        return Ok(vec![
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ]);
    };
    if list.is_empty() {
        return cx.err("controllers", "must name at least one controller");
    }
    let mut out = Vec::new();
    for (k, s) in list.iter().enumerate() {
        let c = parse_controller(s).map_or_else(
            || {
                cx.err(
                    format!("controllers[{}]", k + 1),
                    format!("unknown controller '{s}' (classical, local, global)"),
                )
            },
            Ok,
        )?;
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Ok(out)
}

/// `[clutch]`: hard, or smooth with a positive band.
pub(super) fn clutch(cx: &Ctx, c: &ClutchFile) -> Res<Clutch> {
    match (c.kind, c.band) {
        (ClutchKindFile::Hard, None) => Ok(Clutch::Hard),
        (ClutchKindFile::Hard, Some(_)) => cx.err("clutch.band", "only a smooth clutch has a band"),
        (ClutchKindFile::Smooth, Some(b)) if b > 0.0 && b.is_finite() => {
            Ok(Clutch::Smooth { band: b })
        }
        (ClutchKindFile::Smooth, _) => {
            cx.err("clutch.band", "a smooth clutch needs a positive band (J)")
        }
    }
}

/// `residual_damping` (default 1), ≥ 0.
pub(super) fn residual_damping(cx: &Ctx, d: Option<f64>) -> Res<f64> {
    let d = d.unwrap_or(1.0);
    if !(d >= 0.0 && d.is_finite()) {
        return cx.err("residual_damping", "must be ≥ 0");
    }
    Ok(d)
}

/// `rank_tol`, in (0, 1) if given.
pub(super) fn rank_tol(cx: &Ctx, t: Option<f64>) -> Res<()> {
    if let Some(t) = t {
        if !(t > 0.0 && t < 1.0) {
            return cx.err("rank_tol", "must be in (0, 1)");
        }
    }
    Ok(())
}
