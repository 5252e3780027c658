//! `[[external]]`: joint torques, frame wrenches and walls with their time windows.

use super::level::frame_index;
use super::{finite_all, joint_list, Ctx};
use crate::loads::{ExternalLoad, LoadKind};
use crate::scenario::error::Res;
use crate::scenario::file::{ExternalFile, JointTorquesFile, WallFile};
use nalgebra::{DVector, Vector3};
use strata_dynamics::Model;

/// All external loads.
pub(super) fn loads(cx: &Ctx, list: &[ExternalFile], model: &Model) -> Res<Vec<ExternalLoad>> {
    let mut external = Vec::new();
    for (k, e) in list.iter().enumerate() {
        let at = format!("external[{}]", k + 1);
        if !(e.start.is_finite() && e.end.is_finite() && e.start >= 0.0 && e.end > e.start) {
            return cx.err(&at, "needs 0 ≤ start < end");
        }
        if !(e.ramp >= 0.0 && 2.0 * e.ramp <= e.end - e.start + 1e-12) {
            return cx.err(
                format!("{at}.ramp"),
                "must be ≥ 0 and at most half of end − start",
            );
        }
        let kind = if let Some(w) = &e.wall {
            wall(cx, &at, e, w, model)?
        } else {
            match (&e.frame, &e.joint_torques) {
                (Some(_), Some(_)) => {
                    return cx.err(
                        &at,
                        "give either `frame` (with force/moment) or `joint_torques`",
                    )
                }
                (None, None) => {
                    return cx.err(
                        &at,
                        "needs `frame` with `force`/`moment`, or `joint_torques`",
                    )
                }
                (None, Some(jt)) => {
                    if e.force.is_some() || e.moment.is_some() {
                        return cx.err(&at, "`force`/`moment` need a `frame`");
                    }
                    joint_torques(cx, &at, jt, model)?
                }
                (Some(fr), None) => frame_wrench(cx, &at, e, fr, model)?,
            }
        };
        external.push(ExternalLoad {
            start: e.start,
            end: e.end,
            ramp: e.ramp,
            kind,
        });
    }
    Ok(external)
}

/// A wall on the origin of `frame`.
fn wall(cx: &Ctx, at: &str, e: &ExternalFile, w: &WallFile, model: &Model) -> Res<LoadKind> {
    let Some(fr) = &e.frame else {
        return cx.err(at, "a wall needs the `frame` it acts on");
    };
    if e.force.is_some() || e.moment.is_some() || e.joint_torques.is_some() {
        return cx.err(at, "a wall takes no `force`, `moment` or `joint_torques`");
    }
    let frame = frame_index(cx, &format!("{at}.frame"), model, fr)?;
    let v3 = |key: &str, v: &Vec<f64>| -> Res<Vector3<f64>> {
        if v.len() != 3 || !finite_all(v) {
            return cx.err(format!("{at}.wall.{key}"), "needs three finite numbers");
        }
        Ok(Vector3::new(v[0], v[1], v[2]))
    };
    let point = v3("point", &w.point)?;
    let normal = v3("normal", &w.normal)?;
    if normal.norm() < 1e-12 {
        return cx.err(format!("{at}.wall.normal"), "must not be zero");
    }
    if !(w.stiffness > 0.0 && w.stiffness.is_finite()) {
        return cx.err(format!("{at}.wall.stiffness"), "must be > 0 (N/m)");
    }
    if !(w.damping >= 0.0 && w.damping.is_finite()) {
        return cx.err(format!("{at}.wall.damping"), "must be ≥ 0 (Ns/m)");
    }
    Ok(LoadKind::Wall {
        frame,
        name: fr.clone(),
        point,
        normal: normal.normalize(),
        stiffness: w.stiffness,
        damping: w.damping,
    })
}

/// Joint torques, by position or by joint name.
fn joint_torques(cx: &Ctx, at: &str, jt: &JointTorquesFile, model: &Model) -> Res<LoadKind> {
    let n = model.nv();
    let v = match jt {
        JointTorquesFile::Vector(v) => {
            if v.len() != n {
                return cx.err(
                    format!("{at}.joint_torques"),
                    format!(
                        "has {} entries, the robot has {n} joints ({})",
                        v.len(),
                        joint_list(model)
                    ),
                );
            }
            DVector::from_column_slice(v)
        }
        JointTorquesFile::Named(m) => {
            let mut v = DVector::zeros(n);
            for (name, val) in m {
                let i = model.joint_index(name).or_else(|e| {
                    let why = match e {
                        e @ strata_dynamics::DynamicsError::MimicJoint { .. } => e.to_string(),
                        _ => format!("unknown joint '{name}'"),
                    };
                    cx.err(
                        format!("{at}.joint_torques"),
                        format!("{why} (joints: {})", joint_list(model)),
                    )
                })?;
                v[i] = *val;
            }
            v
        }
    };
    if !finite_all(v.as_slice()) {
        return cx.err(format!("{at}.joint_torques"), "must be finite");
    }
    Ok(LoadKind::Joints(v))
}

/// A wrench (force and/or moment, world axes) at the origin of frame `fr`.
fn frame_wrench(cx: &Ctx, at: &str, e: &ExternalFile, fr: &str, model: &Model) -> Res<LoadKind> {
    let frame = frame_index(cx, &format!("{at}.frame"), model, fr)?;
    let mut w = [0.0; 6];
    for (key, v, off) in [("force", &e.force, 0), ("moment", &e.moment, 3)] {
        if let Some(v) = v {
            if v.len() != 3 || !finite_all(v) {
                return cx.err(
                    format!("{at}.{key}"),
                    "needs three finite numbers (world axes)",
                );
            }
            w[off..off + 3].copy_from_slice(v);
        }
    }
    if e.force.is_none() && e.moment.is_none() {
        return cx.err(at, "a frame load needs `force` and/or `moment`");
    }
    Ok(LoadKind::Frame {
        frame,
        name: fr.to_owned(),
        wrench: w,
    })
}
