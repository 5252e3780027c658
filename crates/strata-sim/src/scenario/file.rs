//! The scenario file as written: serde types, unknown keys rejected. The schema is
//! documented in `docs/scenario-format.md`; [`super::validate`] turns it into a
//! [`super::Scenario`].

use super::names::{Mode, PaperChecks};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The scenario file as written (see `docs/scenario-format.md`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name (default: the file stem).
    pub name: Option<String>,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Simulated time (s).
    pub duration: f64,
    /// `continuous` (default) or `sampled`.
    #[serde(default)]
    pub mode: Mode,
    /// Controllers to run: `classical`, `local`, `global` (default: all three).
    pub controllers: Option<Vec<String>>,
    /// The paper's checks the report adds: `simulation` (Section V-A) or `experiment`
    /// (Section V-B); default none (the generic report).
    pub paper_checks: Option<PaperChecks>,
    /// The robot.
    pub robot: RobotFile,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialFile,
    /// Rates.
    #[serde(default)]
    pub rates: RatesFile,
    /// Clutch law.
    #[serde(default)]
    pub clutch: ClutchFile,
    /// Global tank (default: the sums of the local tanks, as in the paper).
    pub global_tank: Option<TankFile>,
    /// Joint damping of the residual level (if the levels span fewer than n directions).
    pub residual_damping: Option<f64>,
    /// Relative rank threshold of the decoupling.
    pub rank_tol: Option<f64>,
    /// Priority levels, highest first.
    pub levels: Vec<LevelFile>,
    /// Set-point changes.
    #[serde(default)]
    pub setpoints: Vec<SetpointFile>,
    /// External joint torques and frame wrenches.
    #[serde(default)]
    pub external: Vec<ExternalFile>,
}

/// `[robot]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// A built-in robot (`paper-planar6`).
    pub builtin: Option<String>,
    /// A URDF file (relative to the scenario file).
    pub urdf: Option<String>,
    /// Joints locked at a position (URDF only): `{ joint = value }`.
    #[serde(default)]
    pub locks: BTreeMap<String, f64>,
    /// Gravity vector in world coordinates (default: the model's own).
    pub gravity: Option<Vec<f64>>,
}

/// `[initial]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialFile {
    /// Joint positions (default: the built-in robot's q0, zeros for a URDF).
    pub q: Option<Vec<f64>>,
    /// Joint velocities (default: zeros).
    pub qd: Option<Vec<f64>>,
}

/// `[rates]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatesFile {
    /// Control rate (Hz). Sampled mode: the controller runs at this rate.
    #[serde(default = "default_rate")]
    pub control: f64,
    /// RK4 steps per control period (the integration step is `1 / (control · substeps)`).
    #[serde(default = "one")]
    pub substeps: usize,
    /// Log every k-th control period (default: about 100 Hz, see
    /// [`crate::scenario::default_log_every`]).
    #[serde(default)]
    pub log_every: Option<usize>,
}

fn default_rate() -> f64 {
    1000.0
}
fn one() -> usize {
    1
}

impl Default for RatesFile {
    fn default() -> Self {
        Self {
            control: default_rate(),
            substeps: 1,
            log_every: None,
        }
    }
}

/// `[clutch]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClutchFile {
    /// `hard` (default) or `smooth`.
    #[serde(default)]
    pub kind: ClutchKindFile,
    /// Band above E_min over which a smooth clutch rises from 0 to 1 (J).
    pub band: Option<f64>,
}

/// Clutch law names.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ClutchKindFile {
    /// β ∈ {0, 1}.
    #[default]
    Hard,
    /// C¹ smoothstep over `band`.
    Smooth,
}

/// A tank: `{ initial, max, min }` (J); `initial` defaults to `max`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankFile {
    /// Initial energy (default: `max`).
    pub initial: Option<f64>,
    /// Overflow level.
    pub max: f64,
    /// Clutch level.
    pub min: f64,
}

/// `[[levels]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelFile {
    /// Name for logs and figures.
    pub name: Option<String>,
    /// Damping: a number (d·I), an array (diagonal), an array of rows (matrix) or
    /// `{ ratio = ζ }`.
    pub damping: GainFile,
    /// Drift gain K_P (tank controllers).
    #[serde(default)]
    pub drift_gain: f64,
    /// Local tank (needed on levels ≥ 2 by the local-tank controller).
    pub tank: Option<TankFile>,
    /// Tasks stacked on this level.
    pub tasks: Vec<TaskFile>,
}

/// A gain: a number, an array (diagonal), an array of rows, or a table.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    untagged,
    expecting = "a number, an array of numbers (diagonal), an array of rows (matrix), \
                 { ratio = ζ } (damping) or { k, bound, active } (unilateral stiffness)"
)]
pub enum GainFile {
    /// `k · I`.
    Scalar(f64),
    /// `diag(k)`.
    Diagonal(Vec<f64>),
    /// A full matrix, row by row.
    Matrix(Vec<Vec<f64>>),
    /// `{ ratio = ζ }`.
    Ratio(RatioFile),
    /// `{ k, bound, active = "below" | "above" }`.
    Unilateral(UnilateralFile),
}

/// `{ ratio = ζ }`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatioFile {
    /// Damping ratio in all modal directions.
    pub ratio: f64,
}

/// `{ k, bound, active }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnilateralFile {
    /// Stiffness.
    pub k: f64,
    /// Threshold.
    pub bound: f64,
    /// `below` (default: spring acts while x < bound) or `above`.
    #[serde(default = "below")]
    pub active: String,
}

fn below() -> String {
    "below".into()
}

/// Task kinds.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TaskKindFile {
    /// Position of a frame, any subset of the world axes.
    Position,
    /// Orientation of a frame (SO(3)).
    Orientation,
    /// Position and orientation of a frame (two tasks).
    Pose,
    /// Joint positions.
    Joints,
    /// Sum of joint positions (planar orientation).
    JointSum,
    /// Kinematic manipulability of a frame.
    Manipulability,
}

/// `[[levels.tasks]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// What kind of task.
    pub kind: TaskKindFile,
    /// Frame (position, orientation, pose, manipulability).
    pub frame: Option<String>,
    /// World axes `["x", "y", "z"]` (position; default all three).
    pub axes: Option<Vec<String>>,
    /// Jacobian rows `x y z rx ry rz` (manipulability).
    pub rows: Option<Vec<String>>,
    /// Joint names, or `"all"` (joints, joint_sum).
    pub joints: Option<JointsFile>,
    /// Stiffness (translational for a pose).
    pub stiffness: Option<GainFile>,
    /// Rotational stiffness of a pose (scalar).
    pub rotational_stiffness: Option<f64>,
    /// Set-point (default: the value at the initial configuration). Orientation: a
    /// 3×3 rotation matrix, row by row. Pose: the position.
    pub target: Option<TargetFile>,
    /// Orientation set-point of a pose (3×3, default: initial).
    pub target_rotation: Option<TargetFile>,
}

/// Joint list or `"all"`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged, expecting = "a list of joint names or \"all\"")]
pub enum JointsFile {
    /// `"all"`.
    Word(String),
    /// Names.
    List(Vec<String>),
}

/// A vector, or a matrix row by row.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged, expecting = "an array of numbers or an array of rows")]
pub enum TargetFile {
    /// Flat.
    Vector(Vec<f64>),
    /// Rows.
    Rows(Vec<Vec<f64>>),
}

impl TargetFile {
    /// The numbers, rows concatenated.
    pub(crate) fn flat(&self) -> Vec<f64> {
        match self {
            TargetFile::Vector(v) => v.clone(),
            TargetFile::Rows(r) => r.iter().flatten().copied().collect(),
        }
    }
}

/// `[[setpoints]]`: at `time`, task `task` of level `level` (both 1-based) gets `target`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointFile {
    /// Time (s).
    pub time: f64,
    /// Level (1 = highest).
    pub level: usize,
    /// Task within the level (1-based; a pose counts as two tasks, position then
    /// orientation). Default 1.
    #[serde(default = "one")]
    pub task: usize,
    /// New set-point.
    pub target: TargetFile,
}

/// `[[external]]`: a joint torque or a frame wrench over `[start, end)`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalFile {
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
    /// Linear ramp-up and ramp-down time (s), default 0 (a step).
    #[serde(default)]
    pub ramp: f64,
    /// Frame the wrench acts on (its origin; world-aligned axes).
    pub frame: Option<String>,
    /// Force (N), world axes.
    pub force: Option<Vec<f64>>,
    /// Moment (Nm), world axes.
    pub moment: Option<Vec<f64>>,
    /// Joint torques: an array of n numbers or `{ joint = value }`.
    pub joint_torques: Option<JointTorquesFile>,
    /// A stiff wall (spring–damper half-space) that pushes `frame`'s origin.
    pub wall: Option<WallFile>,
}

/// `wall = { point, normal, stiffness, damping }` of an `[[external]]` load: the
/// half-space `(p − point)·n ≥ 0` is free; at penetration `δ = (point − p)·n > 0` the
/// wall pushes the frame origin with `f = n · max(0, k δ − d (v·n))` (no pulling).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallFile {
    /// A point on the wall's surface (m, world).
    pub point: Vec<f64>,
    /// The surface normal, pointing into the free side (normalised on load).
    pub normal: Vec<f64>,
    /// Stiffness (N/m), > 0.
    pub stiffness: f64,
    /// Damping (Ns/m), ≥ 0.
    #[serde(default)]
    pub damping: f64,
}

/// Joint torques by position or by name.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    untagged,
    expecting = "an array of n numbers or a table { joint = value }"
)]
pub enum JointTorquesFile {
    /// In the order of q.
    Vector(Vec<f64>),
    /// By joint name.
    Named(BTreeMap<String, f64>),
}

// ---------------------------------------------------------------------------------------
// The validated scenario.
