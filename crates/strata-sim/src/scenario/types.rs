//! The validated scenario: robot, hierarchy, schedules, loads and rates, and the
//! controller configurations built from it.

use super::names::{Mode, PaperChecks};
use crate::loads::ExternalLoad;
use nalgebra::DVector;
use strata_control::{
    Clutch, ControllerConfig, ControllerKind, Damping, FrameOrientation, FramePosition,
    JointCombination, LevelSpec, Manipulability, Stiffness, TankParams, Task, TaskSpec,
};
use strata_dynamics::Model;

/// A task with its resolved parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskKind {
    /// Position of `frame` along `axes` (0 = x, 1 = y, 2 = z).
    Position {
        /// Frame name.
        frame: String,
        /// Axes.
        axes: Vec<usize>,
    },
    /// Orientation of a frame.
    Orientation {
        /// Frame name.
        frame: String,
    },
    /// Joint positions.
    Joints(Vec<String>),
    /// Sum of joint positions.
    JointSum(Vec<String>),
    /// Manipulability with Jacobian rows `rows`.
    Manipulability {
        /// Frame name.
        frame: String,
        /// Rows 0..6.
        rows: Vec<usize>,
    },
}

impl TaskKind {
    /// Builds the controller task.
    pub fn build(&self, model: &Model) -> strata_control::Result<Box<dyn Task>> {
        Ok(match self {
            TaskKind::Position { frame, axes } => Box::new(FramePosition::new(model, frame, axes)?),
            TaskKind::Orientation { frame } => Box::new(FrameOrientation::new(model, frame)?),
            TaskKind::Joints(j) => {
                let names: Vec<&str> = j.iter().map(String::as_str).collect();
                Box::new(JointCombination::joints(model, &names)?)
            }
            TaskKind::JointSum(j) => {
                let names: Vec<&str> = j.iter().map(String::as_str).collect();
                Box::new(JointCombination::sum(model, &names)?)
            }
            TaskKind::Manipulability { frame, rows } => {
                Box::new(Manipulability::new(model, frame, rows)?)
            }
        })
    }

    /// A short label for figures.
    pub fn label(&self) -> String {
        match self {
            TaskKind::Position { frame, axes } => {
                let a: String = axes.iter().map(|&a| ['x', 'y', 'z'][a]).collect();
                format!("{frame} {a}")
            }
            TaskKind::Orientation { frame } => format!("{frame} orientation"),
            TaskKind::Joints(j) => j.join(","),
            TaskKind::JointSum(j) => format!("Σ {}", j.join("+")),
            TaskKind::Manipulability { frame, .. } => format!("m_kin({frame})"),
        }
    }
}

/// One task of a level.
#[derive(Clone, Debug)]
pub struct TaskDef {
    /// What.
    pub kind: TaskKind,
    /// Stiffness.
    pub stiffness: Stiffness,
    /// Set-point (coordinates of the task; rotations 9 numbers row-major).
    pub target: Vec<f64>,
}

/// One level.
#[derive(Clone, Debug)]
pub struct LevelDef {
    /// Name.
    pub name: String,
    /// Tasks (a pose is two).
    pub tasks: Vec<TaskDef>,
    /// Damping.
    pub damping: Damping,
    /// K_P.
    pub drift_gain: f64,
    /// Local tank.
    pub tank: Option<TankParams>,
}

impl LevelDef {
    /// Velocity dimension of the level.
    pub fn dim(&self) -> usize {
        self.tasks
            .iter()
            .map(|t| match &t.kind {
                TaskKind::Position { axes, .. } => axes.len(),
                TaskKind::Orientation { .. } => 3,
                TaskKind::Joints(j) => j.len(),
                TaskKind::JointSum(_) | TaskKind::Manipulability { .. } => 1,
            })
            .sum()
    }
}

/// A scheduled set-point change (0-based level and task).
#[derive(Clone, Debug)]
pub struct Setpoint {
    /// Time (s).
    pub time: f64,
    /// Level (0-based).
    pub level: usize,
    /// Task (0-based).
    pub task: usize,
    /// Target.
    pub target: Vec<f64>,
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The robot (with the scenario's gravity).
    pub model: Model,
    /// Robot label (`paper-planar6` or the URDF path).
    pub robot: String,
    /// Initial state.
    pub q0: DVector<f64>,
    /// Initial velocity.
    pub qd0: DVector<f64>,
    /// Duration (s).
    pub duration: f64,
    /// Integration mode.
    pub mode: Mode,
    /// Controllers to run.
    pub controllers: Vec<ControllerKind>,
    /// The paper's checks a study's report adds (none: the generic report).
    pub paper_checks: Option<PaperChecks>,
    /// Control rate (Hz).
    pub control_rate: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// Log every k-th control period (`log.csv`, figures; the energy audit and the
    /// summary's extremes use every period).
    pub log_every: usize,
    /// Clutch.
    pub clutch: Clutch,
    /// Global tank.
    pub global_tank: Option<TankParams>,
    /// Residual-level damping.
    pub residual_damping: f64,
    /// Rank threshold.
    pub rank_tol: Option<f64>,
    /// Levels.
    pub levels: Vec<LevelDef>,
    /// Set-point changes, by time.
    pub setpoints: Vec<Setpoint>,
    /// External loads.
    pub external: Vec<ExternalLoad>,
    /// What the scenario runs but a user should know (a level left without free
    /// directions at the initial state …), found when it was loaded.
    pub warnings: Vec<String>,
}

impl Scenario {
    /// A fresh controller configuration for `kind` (period = one control period).
    pub fn controller_config(&self, kind: ControllerKind) -> ControllerConfig {
        let levels = self
            .levels
            .iter()
            .map(|l| LevelSpec {
                name: l.name.clone(),
                tasks: l
                    .tasks
                    .iter()
                    .map(|t| TaskSpec {
                        task: t.kind.build(&self.model).expect("validated task"),
                        stiffness: t.stiffness.clone(),
                        target: t.target.clone(),
                    })
                    .collect(),
                damping: l.damping.clone(),
                drift_gain: l.drift_gain,
                tank: if kind == ControllerKind::LocalTanks {
                    l.tank
                } else {
                    None
                },
            })
            .collect();
        let mut c = ControllerConfig::new(kind, levels);
        c.global_tank = if kind == ControllerKind::GlobalTank {
            self.global_tank
        } else {
            None
        };
        c.clutch = self.clutch;
        c.period = 1.0 / self.control_rate;
        if let Some(t) = self.rank_tol {
            c.rank_tol = t;
        }
        c.residual_damping = self.residual_damping;
        c
    }

    /// The scenario with only its first `k` levels (set-points of removed levels
    /// dropped; the global tank kept as it is).
    pub fn truncated(&self, k: usize) -> Scenario {
        let mut s = self.clone();
        s.levels.truncate(k.max(1));
        s.setpoints.retain(|p| p.level < s.levels.len());
        s
    }

    /// Integration step `1 / (control · substeps)` (s).
    pub fn step(&self) -> f64 {
        1.0 / (self.control_rate * self.substeps as f64)
    }

    /// Number of control periods.
    pub fn control_steps(&self) -> usize {
        (self.duration * self.control_rate).round() as usize
    }

    /// The scenario at another control rate with the same log interval in time
    /// (`log_every` scaled; a scenario that logs every period still does).
    pub fn log_every_at(&self, rate: f64) -> usize {
        ((self.log_every as f64 * rate / self.control_rate).round() as usize).max(1)
    }
}

/// The log rate a scenario gets when it gives no `log_every` (Hz). The energy audit
/// does not depend on it: it uses every control period.
pub const DEFAULT_LOG_RATE: f64 = 100.0;

/// `log_every` for a control rate when the scenario gives none: every period that
/// keeps the log at about [`DEFAULT_LOG_RATE`] (every period at or below it).
pub fn default_log_every(control_rate: f64) -> usize {
    ((control_rate / DEFAULT_LOG_RATE).round() as usize).max(1)
}
