//! Validation of a parsed scenario file into a [`Scenario`], one concern per module.
//!
//! Every error names the place in the file (`levels[2].tasks[1].stiffness`, 1-based)
//! and the reason. The checks run in file order (robot, initial state, times and rates,
//! controllers, clutch, levels, tanks, set-points, external loads), so the first error
//! of a file with several is always the same; last, every requested controller is built
//! once, so that anything its constructor rejects is a load error too.

mod external;
mod gains;
mod level;
mod options;
mod robot;
mod schedule;
mod tanks;

use super::error::{Res, ScenarioError};
use super::file::ScenarioFile;
use super::names::controller_name;
use super::types::Scenario;
use nalgebra::DVector;
use std::path::Path;
use strata_dynamics::{Data, Model};

/// Where validation errors point: the file (or embedded scenario) name.
pub(super) struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    /// An [`ScenarioError::Invalid`] at `at`.
    pub(super) fn err<T>(&self, at: impl Into<String>, reason: impl Into<String>) -> Res<T> {
        Err(ScenarioError::Invalid {
            origin: self.origin.to_owned(),
            at: at.into(),
            reason: reason.into(),
        })
    }
}

/// Whether all numbers are finite.
pub(super) fn finite_all(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The robot's joint names, comma-separated (for error messages).
pub(super) fn joint_list(model: &Model) -> String {
    model.joint_names().collect::<Vec<_>>().join(", ")
}

/// Validates a parsed file; `base` resolves a relative URDF path.
pub(super) fn scenario(f: ScenarioFile, origin: &str, base: Option<&Path>) -> Res<Scenario> {
    let cx = Ctx { origin };
    let robot = robot::robot(&cx, &f.robot, base)?;
    let model = robot.model;
    let n = model.nv();
    let q0 = robot::joint_vector(&cx, "initial.q", &model, &f.initial.q, robot.default_q)?;
    let qd0 = robot::joint_vector(&cx, "initial.qd", &model, &f.initial.qd, None)?;
    let rates = options::rates(&cx, f.duration, &f.rates)?;
    let controllers = options::controllers(&cx, &f.controllers)?;
    let clutch = options::clutch(&cx, &f.clutch)?;
    let residual_damping = options::residual_damping(&cx, f.residual_damping)?;
    options::rank_tol(&cx, f.rank_tol)?;

    if f.levels.is_empty() {
        return cx.err("levels", "needs at least one [[levels]] entry");
    }
    let mut data = Data::new(&model);
    strata_dynamics::update_kinematics(&model, &mut data, &q0, &DVector::zeros(n))
        .or_else(|e| cx.err("initial.q", e.to_string()))?;
    robot::check_mass_matrix(&cx, &model, &mut data)?;
    let mut levels = Vec::new();
    for (li, lf) in f.levels.iter().enumerate() {
        let at = format!("levels[{}]", li + 1);
        levels.push(level::level(&cx, &at, li, lf, &model, &data)?);
    }
    tanks::require_local_tanks(&cx, &controllers, &levels)?;
    let global_tank = tanks::global_tank(&cx, &controllers, f.global_tank.as_ref(), &levels)?;
    let setpoints = schedule::setpoints(&cx, &f.setpoints, &levels)?;
    let external = external::loads(&cx, &f.external, &model)?;

    let s = Scenario {
        name: f.name.clone().unwrap_or_default(),
        description: f.description.clone(),
        model,
        robot: robot.label,
        q0,
        qd0,
        duration: f.duration,
        mode: f.mode,
        controllers,
        paper_checks: f.paper_checks,
        control_rate: rates.control,
        substeps: rates.substeps,
        log_every: rates.log_every,
        clutch,
        global_tank,
        residual_damping,
        rank_tol: f.rank_tol,
        levels,
        setpoints,
        external,
        warnings: Vec::new(),
    };
    let mut s = s;
    // Build every requested controller once: the controller's own checks (positive
    // definite gains …) then also fail here, at load time.
    // and evaluate it at the initial state, where a law undefined there (a damping
    // ratio on a singular task …) is reported before anything runs.
    for &kind in &s.controllers {
        let at = format!("controller '{}'", controller_name(kind));
        let mut c = strata_control::Controller::new(s.model.clone(), s.controller_config(kind))
            .or_else(|e| cx.err(&at, e.to_string()))?;
        c.evaluate(&s.q0, &s.qd0)
            .or_else(|e| cx.err(format!("{at} at the initial state"), e.to_string()))?;
        if s.warnings.is_empty() {
            s.warnings = rank_warnings(&s, c.levels().iter().map(|l| l.rank()));
        }
    }
    Ok(s)
}

/// A warning for every level that the higher ones leave without a free direction at the
/// initial state (rank 0): it runs, but controls nothing.
fn rank_warnings(s: &Scenario, ranks: impl Iterator<Item = usize>) -> Vec<String> {
    let ranks: Vec<usize> = ranks.collect();
    let n = s.model.nv();
    let mut out = Vec::new();
    for (i, &r) in ranks.iter().enumerate() {
        if r > 0 || i == 0 && n == 0 {
            continue;
        }
        let used: usize = ranks[..i].iter().sum();
        let higher: Vec<String> = ranks[..i]
            .iter()
            .enumerate()
            .map(|(j, r)| format!("level {} ({}): rank {r}", j + 1, s.levels[j].name))
            .collect();
        out.push(format!(
            "level {} ({}) has no free direction at the initial state: {}",
            i + 1,
            s.levels[i].name,
            if i == 0 {
                "its task Jacobian is zero there".to_string()
            } else if used >= n {
                format!(
                    "the levels above take all {n} of the robot's directions ({}); it will \
                     control nothing",
                    higher.join(", ")
                )
            } else {
                format!(
                    "the levels above take {used} of the robot's {n} directions ({}) and this \
                     level's task moves only in those; it will control nothing",
                    higher.join(", ")
                )
            }
        ));
    }
    out
}
