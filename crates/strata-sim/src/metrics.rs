//! Convergence metrics of a level from its logged task coordinates and set-points.

use crate::log::Log;
use crate::scenario::{LevelDef, TaskKind};
use strata_control::Stiffness;

/// Settling time (2 % band) and overshoot of level `lvl` (1-based) from the logged task
/// coordinates (`m` of them) and set-points, the log columns `x_<lvl>_<k>` and
/// `xd_<lvl>_<k>`; `None` for levels with a rotation or a unilateral task, or a zero
/// initial error.
///
/// Settling time: the last logged time at which `‖x − x^d‖` exceeds 2 % of its initial
/// value. Overshoot: how far the error goes past zero along its initial direction,
/// relative to the initial error.
pub fn settling(log: &Log, lvl: usize, m: usize, def: &LevelDef) -> (Option<f64>, Option<f64>) {
    let plain = def.tasks.iter().all(|t| {
        !matches!(t.stiffness, Stiffness::Unilateral { .. })
            && !matches!(t.kind, TaskKind::Orientation { .. })
    });
    if !plain || m == 0 || log.rows() == 0 {
        return (None, None);
    }
    let t = log.column("t").unwrap_or_default();
    let cols: Vec<(Vec<f64>, Vec<f64>)> = (1..=m)
        .map(|k| {
            (
                log.column(&format!("x_{lvl}_{k}")).unwrap_or_default(),
                log.column(&format!("xd_{lvl}_{k}")).unwrap_or_default(),
            )
        })
        .collect();
    // (One error buffer for all rows: this runs over every logged step.)
    let err = |r: usize, e: &mut Vec<f64>| {
        e.clear();
        e.extend(cols.iter().map(|(x, xd)| x[r] - xd[r]));
    };
    let mut e0 = Vec::with_capacity(m);
    err(0, &mut e0);
    let n0 = e0.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n0 < 1e-12 {
        return (None, None);
    }
    let mut settle = 0.0;
    let mut over: f64 = 0.0;
    let mut e = Vec::with_capacity(m);
    for (r, &tr) in t.iter().enumerate() {
        err(r, &mut e);
        let norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.02 * n0 {
            settle = tr;
        }
        let along: f64 = e.iter().zip(&e0).map(|(a, b)| a * b).sum::<f64>() / n0;
        over = over.max(-along / n0);
    }
    (Some(settle), Some(over))
}
