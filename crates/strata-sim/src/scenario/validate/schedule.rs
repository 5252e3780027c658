//! `[[setpoints]]`: scheduled set-point changes of existing, bilateral tasks.

use super::level::check_target;
use super::Ctx;
use crate::scenario::error::Res;
use crate::scenario::file::SetpointFile;
use crate::scenario::types::{LevelDef, Setpoint};
use strata_control::Stiffness;

/// The set-point changes (0-based level and task), sorted by time.
pub(super) fn setpoints(
    cx: &Ctx,
    list: &[SetpointFile],
    levels: &[LevelDef],
) -> Res<Vec<Setpoint>> {
    let mut setpoints = Vec::new();
    for (k, s) in list.iter().enumerate() {
        let at = format!("setpoints[{}]", k + 1);
        if !(s.time >= 0.0 && s.time.is_finite()) {
            return cx.err(format!("{at}.time"), "must be ≥ 0");
        }
        if s.level == 0 || s.level > levels.len() {
            return cx.err(
                format!("{at}.level"),
                format!("must be 1..={}", levels.len()),
            );
        }
        let lvl = &levels[s.level - 1];
        if s.task == 0 || s.task > lvl.tasks.len() {
            return cx.err(
                format!("{at}.task"),
                format!(
                    "level {} has {} task(s) (a pose counts as two)",
                    s.level,
                    lvl.tasks.len()
                ),
            );
        }
        let td = &lvl.tasks[s.task - 1];
        if matches!(td.stiffness, Stiffness::Unilateral { .. }) {
            return cx.err(
                at.to_string(),
                "a unilateral task has no set-point to change",
            );
        }
        let target = check_target(cx, &format!("{at}.target"), &td.kind, &s.target.flat())?;
        setpoints.push(Setpoint {
            time: s.time,
            level: s.level - 1,
            task: s.task - 1,
            target,
        });
    }
    setpoints.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(setpoints)
}
