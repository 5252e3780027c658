//! `[[levels]]` and `[[levels.tasks]]`: the tasks of a level with their frames, joints,
//! axes, stiffness and targets, the level's damping, drift gain and local tank.

use super::gains::{damping_of, positive, stiffness_of};
use super::tanks::tank;
use super::{finite_all, Ctx};
use crate::scenario::error::Res;
use crate::scenario::file::{GainFile, JointsFile, LevelFile, TargetFile, TaskFile, TaskKindFile};
use crate::scenario::types::{LevelDef, TaskDef, TaskKind};
use nalgebra::DMatrix;
use strata_control::{Damping, Stiffness};
use strata_dynamics::{Data, Model};

/// Level `li` (0-based) at `at`; `data` holds the kinematics at `q0` (default targets).
pub(super) fn level(
    cx: &Ctx,
    at: &str,
    li: usize,
    lf: &LevelFile,
    model: &Model,
    data: &Data,
) -> Res<LevelDef> {
    if lf.tasks.is_empty() {
        return cx.err(
            format!("{at}.tasks"),
            "a level needs at least one [[levels.tasks]] entry",
        );
    }
    let mut tasks = Vec::new();
    for (ti, tf) in lf.tasks.iter().enumerate() {
        let t = TaskCx {
            cx,
            at: format!("{at}.tasks[{}]", ti + 1),
            tf,
            model,
            data,
        };
        t.tasks(&mut tasks)?;
    }
    let mut level = LevelDef {
        name: lf
            .name
            .clone()
            .unwrap_or_else(|| format!("level{}", li + 1)),
        tasks,
        damping: Damping::Ratio(1.0),
        drift_gain: lf.drift_gain,
        tank: None,
    };
    let dim = level.dim();
    level.damping = damping_of(cx, &format!("{at}.damping"), &lf.damping, dim)?;
    if !(lf.drift_gain >= 0.0 && lf.drift_gain.is_finite()) {
        return cx.err(
            format!("{at}.drift_gain"),
            format!("must be ≥ 0 (got {})", lf.drift_gain),
        );
    }
    if let Some(t) = &lf.tank {
        if li == 0 {
            return cx.err(
                format!("{at}.tank"),
                "level 1 is classical in every controller and has no tank",
            );
        }
        level.tank = Some(tank(cx, &format!("{at}.tank"), t)?);
    }
    Ok(level)
}

/// One `[[levels.tasks]]` entry being validated.
struct TaskCx<'a> {
    cx: &'a Ctx<'a>,
    /// `levels[i].tasks[j]`.
    at: String,
    tf: &'a TaskFile,
    model: &'a Model,
    data: &'a Data,
}

impl TaskCx<'_> {
    /// The task(s) of the entry (a pose is two), appended to `tasks`.
    fn tasks(&self, tasks: &mut Vec<TaskDef>) -> Res<()> {
        let tf = self.tf;
        match tf.kind {
            TaskKindFile::Position => {
                self.unused(&[
                    ("rows", tf.rows.is_some()),
                    ("joints", tf.joints.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = self.frame(true)?;
                let axes = axes_of(self.cx, &self.at, &tf.axes)?;
                let k = self.stiffness(axes.len(), false)?;
                let kind = TaskKind::Position { frame, axes };
                tasks.push(self.task(kind, k, tf.target.as_ref(), &self.at)?);
            }
            TaskKindFile::Orientation => {
                self.unused(&[
                    ("rows", tf.rows.is_some()),
                    ("joints", tf.joints.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = self.frame(false)?;
                let k = self.stiffness(3, true)?;
                let kind = TaskKind::Orientation { frame };
                tasks.push(self.task(kind, k, tf.target.as_ref(), &self.at)?);
            }
            TaskKindFile::Pose => self.pose(tasks)?,
            TaskKindFile::Joints | TaskKindFile::JointSum => {
                self.unused(&[
                    ("rows", tf.rows.is_some()),
                    ("frame", tf.frame.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let sum = tf.kind == TaskKindFile::JointSum;
                let at = format!("{}.joints", self.at);
                let joints = joint_names(self.cx, &at, self.model, &tf.joints, true)?;
                let dim = if sum { 1 } else { joints.len() };
                let k = self.stiffness(dim, false)?;
                let kind = if sum {
                    TaskKind::JointSum(joints)
                } else {
                    TaskKind::Joints(joints)
                };
                tasks.push(self.task(kind, k, tf.target.as_ref(), &self.at)?);
            }
            TaskKindFile::Manipulability => {
                self.unused(&[
                    ("joints", tf.joints.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = self.frame(true)?;
                let rows = self.rows()?;
                let k = self.stiffness(1, false)?;
                let kind = TaskKind::Manipulability { frame, rows };
                tasks.push(self.task(kind, k, tf.target.as_ref(), &self.at)?);
            }
        }
        Ok(())
    }

    /// A pose: a position task (all three axes) and an orientation task.
    fn pose(&self, tasks: &mut Vec<TaskDef>) -> Res<()> {
        let tf = self.tf;
        self.unused(&[
            ("rows", tf.rows.is_some()),
            ("joints", tf.joints.is_some()),
            ("axes", tf.axes.is_some()),
        ])?;
        let frame = self.frame(true)?;
        let kt = self.stiffness(3, false)?;
        if matches!(kt, Stiffness::Unilateral { .. }) {
            return self.cx.err(
                format!("{}.stiffness", self.at),
                "a pose takes a scalar, diagonal or matrix stiffness",
            );
        }
        let kr = match tf.rotational_stiffness {
            Some(k) => positive(self.cx, &format!("{}.rotational_stiffness", self.at), k)?,
            None => return self.cx.err(&self.at, "a pose needs `rotational_stiffness`"),
        };
        let position = TaskKind::Position {
            frame: frame.clone(),
            axes: vec![0, 1, 2],
        };
        tasks.push(self.task(position, kt, tf.target.as_ref(), &self.at)?);
        let rotation = format!("{}.rotation", self.at);
        tasks.push(self.task(
            TaskKind::Orientation { frame },
            Stiffness::Scalar(kr),
            tf.target_rotation.as_ref(),
            &rotation,
        )?);
        Ok(())
    }

    /// An error if a key the task kind does not use is present.
    fn unused(&self, fields: &[(&str, bool)]) -> Res<()> {
        for (name, present) in fields {
            if *present {
                return self.cx.err(
                    &self.at,
                    format!("`{name}` is not used by a {:?} task", self.tf.kind).to_lowercase(),
                );
            }
        }
        Ok(())
    }

    /// The task's frame, which must exist. With `columns` (position, pose and
    /// manipulability tasks, which write one Jacobian column per joint supporting the
    /// frame), no joint moving the frame may mimic another or come after one in the joint
    /// order: those tasks do not take mimic joints into account.
    fn frame(&self, columns: bool) -> Res<String> {
        let Some(f) = &self.tf.frame else {
            return self.cx.err(&self.at, "needs `frame`");
        };
        let at = format!("{}.frame", self.at);
        let index = frame_index(self.cx, &at, self.model, f)?;
        let support = match self.model.frames()[index].body {
            Some(b) if columns => self.model.support(b),
            _ => &[],
        };
        let bodies = self.model.bodies();
        if support
            .iter()
            .any(|&k| bodies[k].dof != k || bodies[k].mimics.is_some())
        {
            let mimic: Vec<String> = self
                .model
                .mimic_joints()
                .map(|(j, s, ..)| format!("'{j}' (follows '{s}')"))
                .collect();
            let sources: Vec<String> = {
                let mut s: Vec<&str> = self.model.mimic_joints().map(|(_, s, ..)| s).collect();
                s.sort_unstable();
                s.dedup();
                s.iter().map(|s| format!("{s} = 0.0")).collect()
            };
            return self.cx.err(
                at,
                format!(
                    "frame '{f}' is moved by, or after, mimic joints ({}), which this task \
                     kind does not handle yet; lock their sources (`locks = {{ {} }}` in \
                     [robot], which locks the followers too) or use an orientation or \
                     joint task",
                    mimic.join(", "),
                    sources.join(", ")
                ),
            );
        }
        Ok(f.clone())
    }

    /// The task's stiffness for dimension `dim`.
    fn stiffness(&self, dim: usize, rotation: bool) -> Res<Stiffness> {
        let g: &GainFile = self
            .tf
            .stiffness
            .as_ref()
            .map_or_else(|| self.cx.err(&self.at, "needs `stiffness`"), Ok)?;
        stiffness_of(self.cx, &format!("{}.stiffness", self.at), g, dim, rotation)
    }

    /// The Jacobian rows of a manipulability task (at most one per joint).
    fn rows(&self) -> Res<Vec<usize>> {
        let (cx, at) = (self.cx, &self.at);
        let Some(r) = &self.tf.rows else {
            return cx.err(
                at,
                "needs `rows`, a subset of [\"x\", \"y\", \"z\", \"rx\", \"ry\", \"rz\"]",
            );
        };
        let rows = distinct_indices(
            cx,
            &format!("{at}.rows"),
            r,
            row_index,
            "row",
            "x, y, z, rx, ry, rz",
        )?;
        let nv = self.model.nv();
        if rows.len() > nv {
            return cx.err(
                format!("{at}.rows"),
                format!(
                    "{} rows but only {nv} joints: the manipulability would be 0 everywhere",
                    rows.len(),
                ),
            );
        }
        Ok(rows)
    }

    /// The task with its target: given (checked), the bound of a unilateral task, or
    /// the value at `q0`.
    fn task(
        &self,
        kind: TaskKind,
        stiffness: Stiffness,
        target: Option<&TargetFile>,
        at: &str,
    ) -> Res<TaskDef> {
        let target = match (&stiffness, target) {
            (Stiffness::Unilateral { bound, .. }, None) => vec![*bound],
            (Stiffness::Unilateral { .. }, Some(_)) => {
                return self.cx.err(
                    format!("{at}.target"),
                    "a unilateral task has no target (its bound is the threshold)",
                )
            }
            (_, Some(t)) => check_target(self.cx, &format!("{at}.target"), &kind, &t.flat())?,
            (_, None) => initial_value(&kind, self.model, self.data),
        };
        Ok(TaskDef {
            kind,
            stiffness,
            target,
        })
    }
}

/// Index of an existing frame.
pub(super) fn frame_index(cx: &Ctx, at: &str, model: &Model, name: &str) -> Res<usize> {
    model.frame_index(name).or_else(|_| {
        let mut names: Vec<&str> = model.frames().iter().map(|f| f.name.as_str()).collect();
        names.dedup();
        cx.err(
            at,
            format!("unknown frame '{name}' (frames: {})", names.join(", ")),
        )
    })
}

/// A target of the task's length (orientations: a proper rotation matrix, re-orthonormalised).
pub(super) fn check_target(cx: &Ctx, at: &str, kind: &TaskKind, v: &[f64]) -> Res<Vec<f64>> {
    let rotation = matches!(kind, TaskKind::Orientation { .. });
    let len = match kind {
        TaskKind::Position { axes, .. } => axes.len(),
        TaskKind::Orientation { .. } => 9,
        TaskKind::Joints(j) => j.len(),
        TaskKind::JointSum(_) | TaskKind::Manipulability { .. } => 1,
    };
    if v.len() != len {
        let what = if rotation {
            " (a 3×3 rotation matrix)"
        } else {
            ""
        };
        return cx.err(
            at,
            format!("has {} numbers, the task needs {len}{what}", v.len()),
        );
    }
    if !finite_all(v) {
        return cx.err(at, "must be finite");
    }
    if rotation {
        let r = nalgebra::Matrix3::from_row_slice(v);
        let e = (r.transpose() * r - nalgebra::Matrix3::identity())
            .abs()
            .max();
        if e > 1e-6 || r.determinant() < 0.0 {
            return cx.err(at, "is not a rotation matrix (RᵀR = I, det R = 1, to 1e-6)");
        }
        // Re-orthonormalise to machine precision.
        let svd = r.svd(true, true);
        let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
        let r = u * vt;
        let mut out = vec![0.0; 9];
        for a in 0..3 {
            for b in 0..3 {
                out[3 * a + b] = r[(a, b)];
            }
        }
        return Ok(out);
    }
    Ok(v.to_vec())
}

/// The task's value at the kinematics in `data`.
fn initial_value(kind: &TaskKind, model: &Model, data: &Data) -> Vec<f64> {
    let mut task = kind.build(model).expect("validated task");
    let n = model.nv();
    let mut x = vec![0.0; task.coord_len()];
    let mut j = DMatrix::zeros(task.dim(), n);
    let mut jd = DMatrix::zeros(task.dim(), n);
    task.evaluate(model, data, &mut x, j.as_view_mut(), jd.as_view_mut())
        .expect("task evaluation at q0");
    x
}

/// Existing, distinct joint names (`"all"` if `allow_all`).
fn joint_names(
    cx: &Ctx,
    at: &str,
    model: &Model,
    j: &Option<JointsFile>,
    allow_all: bool,
) -> Res<Vec<String>> {
    let all: Vec<String> = model.joint_names().map(str::to_owned).collect();
    let list = match j {
        None => return cx.err(at, "needs `joints = [\"name\", …]`"),
        Some(JointsFile::Word(w)) if w == "all" && allow_all => all.clone(),
        Some(JointsFile::Word(w)) => {
            return cx.err(
                at,
                format!(
                    "expected a list of joint names{} (got \"{w}\")",
                    if allow_all { " or \"all\"" } else { "" }
                ),
            )
        }
        Some(JointsFile::List(l)) => l.clone(),
    };
    if list.is_empty() {
        return cx.err(at, "must name at least one joint");
    }
    for name in &list {
        if !all.contains(name) {
            let why = match model.joint_index(name) {
                Err(e @ strata_dynamics::DynamicsError::MimicJoint { .. }) => e.to_string(),
                _ => format!("unknown joint '{name}'"),
            };
            return cx.err(at, format!("{why} (joints: {})", all.join(", ")));
        }
    }
    let mut dedup = list.clone();
    dedup.sort();
    dedup.dedup();
    if dedup.len() != list.len() {
        return cx.err(at, "names a joint twice");
    }
    Ok(list)
}

/// World axes `x y z` (default all three), distinct.
fn axes_of(cx: &Ctx, at: &str, axes: &Option<Vec<String>>) -> Res<Vec<usize>> {
    let Some(a) = axes else {
        return Ok(vec![0, 1, 2]);
    };
    distinct_indices(cx, &format!("{at}.axes"), a, axis_index, "axis", "x, y, z")
}

/// The indices of `names` (each known to `index`, none twice, at least one); `what` and
/// `valid` name one item and the valid names in the messages.
fn distinct_indices(
    cx: &Ctx,
    at: &str,
    names: &[String],
    index: fn(&str) -> Option<usize>,
    what: &str,
    valid: &str,
) -> Res<Vec<usize>> {
    let mut out = Vec::new();
    for s in names {
        let Some(i) = index(s) else {
            return cx.err(at, format!("unknown {what} '{s}' ({valid})"));
        };
        if out.contains(&i) {
            return cx.err(at, format!("{what} '{s}' given twice"));
        }
        out.push(i);
    }
    if out.is_empty() {
        return cx.err(at, "must not be empty");
    }
    Ok(out)
}

fn axis_index(s: &str) -> Option<usize> {
    match s {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    }
}

fn row_index(s: &str) -> Option<usize> {
    match s {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        "rx" => Some(3),
        "ry" => Some(4),
        "rz" => Some(5),
        _ => None,
    }
}
