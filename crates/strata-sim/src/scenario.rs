//! Scenario files (TOML): the robot, the hierarchy with its gains and tanks, schedules,
//! rates and what to run. The schema is documented in `docs/scenario-format.md`.
//!
//! [`ScenarioFile`] is the raw file (serde, unknown keys rejected); [`Scenario::from_file`]
//! and [`Scenario::from_toml_str`] parse **and validate** it (dimensions, signs, names of
//! frames and joints, tank bounds …) into a [`Scenario`], from which
//! [`Scenario::controller_config`] builds a fresh [`ControllerConfig`] for each
//! controller.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use strata_control::{
    Clutch, ControllerConfig, ControllerKind, Damping, FrameOrientation, FramePosition,
    JointCombination, LevelSpec, Manipulability, Stiffness, TankParams, Task, TaskSpec,
};
use strata_dynamics::{builtin, Data, Model};

/// Errors of loading or validating a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, wrong type), with its location.
    #[error("{origin}: {message}")]
    Parse {
        /// File name or embedded scenario name.
        origin: String,
        /// The parser's message (line, column, what was expected).
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{origin}: {at}: {reason}")]
    Invalid {
        /// File name or embedded scenario name.
        origin: String,
        /// Where in the file, e.g. `levels[2].tasks[1].stiffness`.
        at: String,
        /// What is wrong.
        reason: String,
    },
    /// No embedded scenario of that name and no such file.
    #[error(
        "no scenario '{0}': not a file, and not an embedded scenario (see `strata scenarios`)"
    )]
    NotFound(String),
}

type Res<T> = std::result::Result<T, ScenarioError>;

// ---------------------------------------------------------------------------------------
// The raw file.

/// Integration mode of the closed loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Controller state integrated with the plant in every RK4 stage (the paper's
    /// idealised continuous-time system).
    #[default]
    Continuous,
    /// Controller at its own rate, zero-order-hold torque, plant sub-stepped.
    Sampled,
}

impl Mode {
    /// `continuous` / `sampled`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Continuous => "continuous",
            Mode::Sampled => "sampled",
        }
    }
}

/// Short name of a controller kind as used in files, directories and the CLI.
pub fn controller_name(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Classical => "classical",
        ControllerKind::LocalTanks => "local",
        ControllerKind::GlobalTank => "global",
    }
}

/// Parses `classical`, `local` (`local_tanks`) or `global` (`global_tank`).
pub fn parse_controller(s: &str) -> Option<ControllerKind> {
    match s {
        "classical" => Some(ControllerKind::Classical),
        "local" | "local_tanks" | "local-tanks" => Some(ControllerKind::LocalTanks),
        "global" | "global_tank" | "global-tank" => Some(ControllerKind::GlobalTank),
        _ => None,
    }
}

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
    /// Log every k-th control period.
    #[serde(default = "one")]
    pub log_every: usize,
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
            log_every: 1,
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
    fn flat(&self) -> Vec<f64> {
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

/// What an external load acts on.
#[derive(Clone, Debug)]
pub enum LoadKind {
    /// Joint torques (n).
    Joints(DVector<f64>),
    /// A wrench `[f; m]` at the origin of a frame, world axes: `τ_ext = Jᵀ w` with the
    /// local-world-aligned Jacobian.
    Frame {
        /// Frame index.
        frame: usize,
        /// Frame name.
        name: String,
        /// Wrench (force, moment).
        wrench: [f64; 6],
    },
    /// A spring–damper wall acting on a frame origin (see [`WallFile`]).
    Wall {
        /// Frame index.
        frame: usize,
        /// Frame name.
        name: String,
        /// Point on the surface.
        point: Vector3<f64>,
        /// Unit normal into the free side.
        normal: Vector3<f64>,
        /// Stiffness (N/m).
        stiffness: f64,
        /// Damping (Ns/m).
        damping: f64,
    },
}

/// An external load with its time profile.
#[derive(Clone, Debug)]
pub struct ExternalLoad {
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Ramp time (s).
    pub ramp: f64,
    /// What.
    pub kind: LoadKind,
}

impl ExternalLoad {
    /// Profile factor in [0, 1] at time `t`.
    pub fn factor(&self, t: f64) -> f64 {
        if t < self.start || t >= self.end {
            return 0.0;
        }
        if self.ramp <= 0.0 {
            return 1.0;
        }
        ((t - self.start) / self.ramp)
            .min((self.end - t) / self.ramp)
            .clamp(0.0, 1.0)
    }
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
    /// Control rate (Hz).
    pub control_rate: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// Log every k-th control period.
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
}

/// Embedded scenarios: `(name, TOML text)`.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("paper-sim", include_str!("../scenarios/paper-sim.toml")),
    (
        "paper-experiment",
        include_str!("../scenarios/paper-experiment.toml"),
    ),
    (
        "paper-experiment-push",
        include_str!("../scenarios/paper-experiment-push.toml"),
    ),
    (
        "paper-experiment-wall",
        include_str!("../scenarios/paper-experiment-wall.toml"),
    ),
];

/// Top-level key of a variant scenario naming the scenario it modifies.
pub const EXTENDS: &str = "extends";

/// Longest chain of `extends` followed (deeper is taken for a cycle).
const MAX_EXTENDS_DEPTH: usize = 8;

/// The merged table of a variant and the directory its robot path resolves from.
fn resolve_variant(
    mut table: toml::Table,
    origin: &str,
    base: Option<&Path>,
    depth: usize,
) -> Res<(toml::Table, Option<PathBuf>)> {
    let invalid = |reason: String| ScenarioError::Invalid {
        origin: origin.to_owned(),
        at: EXTENDS.into(),
        reason,
    };
    let Some(ext) = table.remove(EXTENDS) else {
        return Ok((table, base.map(Path::to_path_buf)));
    };
    let name = ext
        .as_str()
        .ok_or_else(|| invalid("must be an embedded scenario name or a file path".into()))?
        .to_owned();
    if depth >= MAX_EXTENDS_DEPTH {
        return Err(invalid(format!(
            "more than {MAX_EXTENDS_DEPTH} nested `extends` (a cycle?)"
        )));
    }
    let (text, borigin, bbase) = match EMBEDDED.iter().find(|(n, _)| *n == name) {
        Some((n, t)) => ((*t).to_owned(), (*n).to_owned(), embedded_base()),
        None => {
            let p = base.map_or_else(|| PathBuf::from(&name), |b| b.join(&name));
            let t = std::fs::read_to_string(&p).map_err(|_| {
                invalid(format!(
                    "'{name}' is neither an embedded scenario nor a readable file"
                ))
            })?;
            (
                t,
                p.display().to_string(),
                p.parent().map(Path::to_path_buf),
            )
        }
    };
    let btable: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ScenarioError::Parse {
            origin: borigin.clone(),
            message: e.to_string(),
        })?;
    let (mut merged, merged_base) = resolve_variant(btable, &borigin, bbase.as_deref(), depth + 1)?;
    let own_robot = table.contains_key("robot");
    merge_tables(&mut merged, table);
    let robot_base = if own_robot {
        base.map(Path::to_path_buf)
    } else {
        merged_base
    };
    Ok((merged, robot_base))
}

/// `dst ← src`, key by key; tables present in both are merged recursively.
fn merge_tables(dst: &mut toml::Table, src: toml::Table) {
    for (k, v) in src {
        match (dst.get_mut(&k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge_tables(d, s),
            (_, v) => {
                dst.insert(k, v);
            }
        }
    }
}

/// Where embedded scenarios resolve relative URDF paths: the repository root as it was
/// at build time (`CARGO_MANIFEST_DIR/../..`), if it still exists; else the working
/// directory.
pub fn embedded_base() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if root.join("robots").is_dir() {
        Some(root.canonicalize().unwrap_or(root))
    } else {
        None
    }
}

struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    fn err<T>(&self, at: impl Into<String>, reason: impl Into<String>) -> Res<T> {
        Err(ScenarioError::Invalid {
            origin: self.origin.to_owned(),
            at: at.into(),
            reason: reason.into(),
        })
    }
}

fn finite_all(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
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

impl Scenario {
    /// Loads `arg`: a file path if it exists, else an embedded scenario name.
    pub fn load(arg: &str) -> Res<Scenario> {
        let p = Path::new(arg);
        if p.is_file() {
            return Self::from_file(p);
        }
        Self::embedded(arg).unwrap_or_else(|| Err(ScenarioError::NotFound(arg.to_owned())))
    }

    /// An embedded scenario by name.
    pub fn embedded(name: &str) -> Option<Res<Scenario>> {
        EMBEDDED.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            let base = embedded_base();
            let mut s = Self::from_toml_str(text, n, base.as_deref());
            if let (Ok(sc), Some(b)) = (&mut s, &base) {
                // Name the robot by its repository-relative path.
                if let Ok(rel) = Path::new(&sc.robot).strip_prefix(b) {
                    sc.robot = rel.display().to_string();
                }
            }
            s
        })
    }

    /// Reads and validates a scenario file (URDF paths are relative to its directory).
    pub fn from_file(path: &Path) -> Res<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let mut s = Self::from_toml_str(&text, &path.display().to_string(), path.parent())?;
        if s.name.is_empty() {
            s.name = path
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into());
        }
        Ok(s)
    }

    /// Parses and validates TOML text; `origin` names it in errors; `base` resolves
    /// relative URDF paths.
    ///
    /// A file with a top-level `extends = "<embedded name or path>"` is a *variant*: the
    /// scenario it names (a path is relative to `base`) is read first, then every key of
    /// the variant replaces the base's, tables (`[rates]`, `[robot]`, …) merged key by key,
    /// arrays (`levels`, `setpoints`, `external`) replaced whole. Relative URDF paths
    /// resolve where the robot was given.
    pub fn from_toml_str(text: &str, origin: &str, base: Option<&Path>) -> Res<Scenario> {
        let parse_err = |e: &dyn std::fmt::Display| ScenarioError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        };
        let table: toml::Table = text.parse().map_err(|e| parse_err(&e))?;
        if !table.contains_key(EXTENDS) {
            // Straight from the text, so schema errors keep their line and column.
            let file: ScenarioFile = toml::from_str(text).map_err(|e| parse_err(&e))?;
            return Self::from_parsed(file, origin, base);
        }
        let (merged, robot_base) = resolve_variant(table, origin, base, 0)?;
        let file: ScenarioFile = toml::Value::Table(merged)
            .try_into()
            .map_err(|e| parse_err(&e))?;
        Self::from_parsed(file, origin, robot_base.as_deref())
    }

    /// Validates a parsed file.
    pub fn from_parsed(f: ScenarioFile, origin: &str, base: Option<&Path>) -> Res<Scenario> {
        let cx = Ctx { origin };
        // Robot.
        let (mut model, robot, default_q) = match (&f.robot.builtin, &f.robot.urdf) {
            (Some(_), Some(_)) => {
                return cx.err("robot", "give either `builtin` or `urdf`, not both")
            }
            (None, None) => {
                return cx.err(
                    "robot",
                    "needs `builtin = \"paper-planar6\"` or `urdf = \"FILE\"`",
                )
            }
            (Some(b), None) => {
                if b != "paper-planar6" {
                    return cx.err(
                        "robot.builtin",
                        format!("unknown built-in robot '{b}' (available: paper-planar6)"),
                    );
                }
                if !f.robot.locks.is_empty() {
                    return cx.err("robot.locks", "locks apply to URDF robots only");
                }
                let m = builtin::paper_planar6();
                (
                    m,
                    b.clone(),
                    Some(DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0)),
                )
            }
            (None, Some(u)) => {
                let p = PathBuf::from(u);
                let p = match base {
                    Some(b) if p.is_relative() => b.join(p),
                    _ => p,
                };
                let locks: Vec<(String, f64)> =
                    f.robot.locks.iter().map(|(k, v)| (k.clone(), *v)).collect();
                if locks.iter().any(|(_, v)| !v.is_finite()) {
                    return cx.err("robot.locks", "lock positions must be finite");
                }
                let m = Model::from_urdf_file_with_locks(&p, &locks)
                    .or_else(|e| cx.err("robot.urdf", e.to_string()))?;
                (m, p.display().to_string(), None)
            }
        };
        let n = model.nv();
        if let Some(g) = &f.robot.gravity {
            if g.len() != 3 || !finite_all(g) {
                return cx.err("robot.gravity", "needs three finite numbers [gx, gy, gz]");
            }
            model
                .set_gravity(Vector3::new(g[0], g[1], g[2]))
                .or_else(|e| cx.err("robot.gravity", e.to_string()))?;
        }
        let joint_list = || model.joint_names().collect::<Vec<_>>().join(", ");
        let vecn =
            |at: &str, v: &Option<Vec<f64>>, default: Option<DVector<f64>>| -> Res<DVector<f64>> {
                match v {
                    None => Ok(default.unwrap_or_else(|| DVector::zeros(n))),
                    Some(v) if v.len() != n => cx.err(
                        at,
                        format!(
                            "has {} entries, the robot has {n} joints ({})",
                            v.len(),
                            joint_list()
                        ),
                    ),
                    Some(v) if !finite_all(v) => cx.err(at, "must be finite"),
                    Some(v) => Ok(DVector::from_column_slice(v)),
                }
            };
        let q0 = vecn("initial.q", &f.initial.q, default_q)?;
        let qd0 = vecn("initial.qd", &f.initial.qd, None)?;

        // Times and rates.
        if !(f.duration > 0.0 && f.duration.is_finite()) {
            return cx.err("duration", "must be a positive number of seconds");
        }
        let r = &f.rates;
        if !(r.control > 0.0 && r.control.is_finite()) {
            return cx.err("rates.control", "must be a positive rate in Hz");
        }
        if r.substeps == 0 {
            return cx.err("rates.substeps", "must be ≥ 1");
        }
        if r.log_every == 0 {
            return cx.err("rates.log_every", "must be ≥ 1");
        }
        let steps = f.duration * r.control;
        if steps > 1e8 {
            return cx.err(
                "duration",
                format!("{steps:.3e} control periods is too many"),
            );
        }
        let controllers = match &f.controllers {
            None => vec![
                ControllerKind::Classical,
                ControllerKind::LocalTanks,
                ControllerKind::GlobalTank,
            ],
            Some(list) => {
                if list.is_empty() {
                    return cx.err("controllers", "must name at least one controller");
                }
                let mut out = Vec::new();
                for (k, s) in list.iter().enumerate() {
                    let c = parse_controller(s).map_or_else(
                        || {
                            cx.err(
                                format!("controllers[{k}]"),
                                format!("unknown controller '{s}' (classical, local, global)"),
                            )
                        },
                        Ok,
                    )?;
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
                out
            }
        };
        let clutch = match (f.clutch.kind, f.clutch.band) {
            (ClutchKindFile::Hard, None) => Clutch::Hard,
            (ClutchKindFile::Hard, Some(_)) => {
                return cx.err("clutch.band", "only a smooth clutch has a band")
            }
            (ClutchKindFile::Smooth, Some(b)) if b > 0.0 && b.is_finite() => {
                Clutch::Smooth { band: b }
            }
            (ClutchKindFile::Smooth, _) => {
                return cx.err("clutch.band", "a smooth clutch needs a positive band (J)")
            }
        };
        let residual_damping = f.residual_damping.unwrap_or(1.0);
        if !(residual_damping >= 0.0 && residual_damping.is_finite()) {
            return cx.err("residual_damping", "must be ≥ 0");
        }
        if let Some(t) = f.rank_tol {
            if !(t > 0.0 && t < 1.0) {
                return cx.err("rank_tol", "must be in (0, 1)");
            }
        }

        // Levels.
        if f.levels.is_empty() {
            return cx.err("levels", "needs at least one [[levels]] entry");
        }
        let mut data = Data::new(&model);
        strata_dynamics::update_kinematics(&model, &mut data, &q0, &DVector::zeros(n))
            .or_else(|e| cx.err("initial.q", e.to_string()))?;
        let mut levels = Vec::new();
        for (li, lf) in f.levels.iter().enumerate() {
            let at = format!("levels[{}]", li + 1);
            levels.push(validate_level(&cx, &at, li, lf, &model, &data)?);
        }
        let needs_local = controllers.contains(&ControllerKind::LocalTanks);
        for (li, l) in levels.iter().enumerate().skip(1) {
            if needs_local && l.tank.is_none() {
                return cx.err(
                    format!("levels[{}].tank", li + 1),
                    "the local-tank controller needs a tank { initial, max, min } on every level ≥ 2",
                );
            }
        }
        let global_tank = match f.global_tank {
            Some(t) => Some(validate_tank(&cx, "global_tank", &t)?),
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
        if controllers.contains(&ControllerKind::GlobalTank) && global_tank.is_none() {
            return cx.err(
                "global_tank",
                "the global-tank controller needs [global_tank] (or local tanks on every level ≥ 2 to sum)",
            );
        }

        // Set-points.
        let mut setpoints = Vec::new();
        for (k, s) in f.setpoints.iter().enumerate() {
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
            let target = check_target(&cx, &format!("{at}.target"), &td.kind, &s.target.flat())?;
            setpoints.push(Setpoint {
                time: s.time,
                level: s.level - 1,
                task: s.task - 1,
                target,
            });
        }
        setpoints.sort_by(|a, b| a.time.total_cmp(&b.time));

        // External loads.
        let mut external = Vec::new();
        for (k, e) in f.external.iter().enumerate() {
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
                let Some(fr) = &e.frame else {
                    return cx.err(&at, "a wall needs the `frame` it acts on");
                };
                if e.force.is_some() || e.moment.is_some() || e.joint_torques.is_some() {
                    return cx.err(&at, "a wall takes no `force`, `moment` or `joint_torques`");
                }
                let frame = frame_index(&cx, &format!("{at}.frame"), &model, fr)?;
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
                LoadKind::Wall {
                    frame,
                    name: fr.clone(),
                    point,
                    normal: normal.normalize(),
                    stiffness: w.stiffness,
                    damping: w.damping,
                }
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
                        let v = match jt {
                            JointTorquesFile::Vector(v) => {
                                if v.len() != n {
                                    return cx.err(
                                        format!("{at}.joint_torques"),
                                        format!(
                                            "has {} entries, the robot has {n} joints ({})",
                                            v.len(),
                                            joint_list()
                                        ),
                                    );
                                }
                                DVector::from_column_slice(v)
                            }
                            JointTorquesFile::Named(m) => {
                                let mut v = DVector::zeros(n);
                                for (name, val) in m {
                                    let i = model.joint_index(name).or_else(|_| {
                                        cx.err(
                                            format!("{at}.joint_torques"),
                                            format!(
                                                "unknown joint '{name}' (joints: {})",
                                                joint_list()
                                            ),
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
                        LoadKind::Joints(v)
                    }
                    (Some(fr), None) => {
                        let frame = frame_index(&cx, &format!("{at}.frame"), &model, fr)?;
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
                            return cx.err(&at, "a frame load needs `force` and/or `moment`");
                        }
                        LoadKind::Frame {
                            frame,
                            name: fr.clone(),
                            wrench: w,
                        }
                    }
                }
            };
            external.push(ExternalLoad {
                start: e.start,
                end: e.end,
                ramp: e.ramp,
                kind,
            });
        }

        let s = Scenario {
            name: f.name.clone().unwrap_or_default(),
            description: f.description.clone(),
            model,
            robot,
            q0,
            qd0,
            duration: f.duration,
            mode: f.mode,
            controllers,
            control_rate: r.control,
            substeps: r.substeps,
            log_every: r.log_every,
            clutch,
            global_tank,
            residual_damping,
            rank_tol: f.rank_tol,
            levels,
            setpoints,
            external,
        };
        // Build every requested controller once: the controller's own checks (positive
        // definite gains …) then also fail here, at load time.
        for &kind in &s.controllers {
            strata_control::Controller::new(s.model.clone(), s.controller_config(kind)).or_else(
                |e| {
                    cx.err(
                        format!("controller '{}'", controller_name(kind)),
                        e.to_string(),
                    )
                },
            )?;
        }
        Ok(s)
    }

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
}

fn frame_index(cx: &Ctx, at: &str, model: &Model, name: &str) -> Res<usize> {
    model.frame_index(name).or_else(|_| {
        let mut names: Vec<&str> = model.frames().iter().map(|f| f.name.as_str()).collect();
        names.dedup();
        cx.err(
            at,
            format!("unknown frame '{name}' (frames: {})", names.join(", ")),
        )
    })
}

fn validate_tank(cx: &Ctx, at: &str, t: &TankFile) -> Res<TankParams> {
    let initial = t.initial.unwrap_or(t.max);
    if ![initial, t.max, t.min].iter().all(|x| x.is_finite()) {
        return cx.err(at, "energies must be finite");
    }
    if t.min < 0.0 {
        return cx.err(at, format!("E_min = {} must be ≥ 0", t.min));
    }
    if t.min > t.max {
        return cx.err(at, format!("E_min = {} is above E_max = {}", t.min, t.max));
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

fn square(cx: &Ctx, at: &str, rows: &[Vec<f64>], dim: usize) -> Res<DMatrix<f64>> {
    if rows.len() != dim || rows.iter().any(|r| r.len() != dim) {
        return cx.err(
            at,
            format!("must be a {dim}×{dim} matrix (the level/task has dimension {dim})"),
        );
    }
    let m = DMatrix::from_fn(dim, dim, |i, j| rows[i][j]);
    if !finite_all(m.as_slice()) {
        return cx.err(at, "must be finite");
    }
    if (&m - m.transpose()).abs().max() > 1e-12 * m.abs().max().max(1.0) {
        return cx.err(at, "must be symmetric");
    }
    if m.clone().cholesky().is_none() {
        return cx.err(at, "must be positive definite");
    }
    Ok(m)
}

fn positive_diag(cx: &Ctx, at: &str, d: &[f64], dim: usize) -> Res<DMatrix<f64>> {
    if d.len() != dim {
        return cx.err(
            at,
            format!("has {} entries, the dimension is {dim}", d.len()),
        );
    }
    if let Some(x) = d.iter().find(|x| !(**x > 0.0 && x.is_finite())) {
        return cx.err(at, format!("entries must be positive (got {x})"));
    }
    Ok(DMatrix::from_diagonal(&DVector::from_column_slice(d)))
}

fn positive(cx: &Ctx, at: &str, x: f64) -> Res<f64> {
    if !(x > 0.0 && x.is_finite()) {
        return cx.err(at, format!("must be positive (got {x})"));
    }
    Ok(x)
}

fn stiffness_of(cx: &Ctx, at: &str, g: &GainFile, dim: usize, rotation: bool) -> Res<Stiffness> {
    Ok(match g {
        GainFile::Scalar(k) => Stiffness::Scalar(positive(cx, at, *k)?),
        _ if rotation => return cx.err(at, "an orientation takes a scalar stiffness"),
        GainFile::Diagonal(d) => Stiffness::Matrix(positive_diag(cx, at, d, dim)?),
        GainFile::Matrix(rows) => Stiffness::Matrix(square(cx, at, rows, dim)?),
        GainFile::Ratio(_) => return cx.err(at, "a damping ratio is not a stiffness"),
        GainFile::Unilateral(u) => {
            if dim != 1 {
                return cx.err(
                    at,
                    format!("a unilateral spring needs a 1-D task (this one has {dim})"),
                );
            }
            let active_below = match u.active.as_str() {
                "below" => true,
                "above" => false,
                other => {
                    return cx.err(
                        format!("{at}.active"),
                        format!("must be \"below\" or \"above\" (got '{other}')"),
                    )
                }
            };
            if !u.bound.is_finite() {
                return cx.err(format!("{at}.bound"), "must be finite");
            }
            Stiffness::Unilateral {
                k: positive(cx, &format!("{at}.k"), u.k)?,
                bound: u.bound,
                active_below,
            }
        }
    })
}

fn check_target(cx: &Ctx, at: &str, kind: &TaskKind, v: &[f64]) -> Res<Vec<f64>> {
    let len = match kind {
        TaskKind::Position { axes, .. } => axes.len(),
        TaskKind::Orientation { .. } => 9,
        TaskKind::Joints(j) => j.len(),
        TaskKind::JointSum(_) | TaskKind::Manipulability { .. } => 1,
    };
    if v.len() != len {
        let what = if len == 9 {
            " (a 3×3 rotation matrix)".to_string()
        } else {
            String::new()
        };
        return cx.err(
            at,
            format!("has {} numbers, the task needs {len}{what}", v.len()),
        );
    }
    if !finite_all(v) {
        return cx.err(at, "must be finite");
    }
    if len == 9 {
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
            return cx.err(
                at,
                format!("unknown joint '{name}' (joints: {})", all.join(", ")),
            );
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

fn validate_level(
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
        let tat = format!("{at}.tasks[{}]", ti + 1);
        let unused = |fields: &[(&str, bool)]| -> Res<()> {
            for (name, present) in fields {
                if *present {
                    return cx.err(
                        &tat,
                        format!("`{name}` is not used by a {:?} task", tf.kind).to_lowercase(),
                    );
                }
            }
            Ok(())
        };
        let need_frame = || -> Res<String> {
            match &tf.frame {
                Some(f) => {
                    frame_index(cx, &format!("{tat}.frame"), model, f)?;
                    Ok(f.clone())
                }
                None => cx.err(&tat, "needs `frame`"),
            }
        };
        let need_stiffness = || -> Res<&GainFile> {
            tf.stiffness
                .as_ref()
                .map_or_else(|| cx.err(&tat, "needs `stiffness`"), Ok)
        };
        let mut push = |kind: TaskKind,
                        stiffness: Stiffness,
                        target: Option<&TargetFile>,
                        tat: &str|
         -> Res<()> {
            let target = match (&stiffness, target) {
                (Stiffness::Unilateral { bound, .. }, None) => vec![*bound],
                (Stiffness::Unilateral { .. }, Some(_)) => {
                    return cx.err(
                        format!("{tat}.target"),
                        "a unilateral task has no target (its bound is the threshold)",
                    )
                }
                (_, Some(t)) => check_target(cx, &format!("{tat}.target"), &kind, &t.flat())?,
                (_, None) => initial_value(&kind, model, data),
            };
            tasks.push(TaskDef {
                kind,
                stiffness,
                target,
            });
            Ok(())
        };
        match tf.kind {
            TaskKindFile::Position => {
                unused(&[
                    ("rows", tf.rows.is_some()),
                    ("joints", tf.joints.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = need_frame()?;
                let axes = axes_of(cx, &tat, &tf.axes)?;
                let k = stiffness_of(
                    cx,
                    &format!("{tat}.stiffness"),
                    need_stiffness()?,
                    axes.len(),
                    false,
                )?;
                push(
                    TaskKind::Position { frame, axes },
                    k,
                    tf.target.as_ref(),
                    &tat,
                )?;
            }
            TaskKindFile::Orientation => {
                unused(&[
                    ("rows", tf.rows.is_some()),
                    ("joints", tf.joints.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = need_frame()?;
                let k = stiffness_of(cx, &format!("{tat}.stiffness"), need_stiffness()?, 3, true)?;
                push(TaskKind::Orientation { frame }, k, tf.target.as_ref(), &tat)?;
            }
            TaskKindFile::Pose => {
                unused(&[
                    ("rows", tf.rows.is_some()),
                    ("joints", tf.joints.is_some()),
                    ("axes", tf.axes.is_some()),
                ])?;
                let frame = need_frame()?;
                let kt =
                    stiffness_of(cx, &format!("{tat}.stiffness"), need_stiffness()?, 3, false)?;
                if matches!(kt, Stiffness::Unilateral { .. }) {
                    return cx.err(
                        format!("{tat}.stiffness"),
                        "a pose takes a scalar, diagonal or matrix stiffness",
                    );
                }
                let kr = match tf.rotational_stiffness {
                    Some(k) => positive(cx, &format!("{tat}.rotational_stiffness"), k)?,
                    None => return cx.err(&tat, "a pose needs `rotational_stiffness`"),
                };
                push(
                    TaskKind::Position {
                        frame: frame.clone(),
                        axes: vec![0, 1, 2],
                    },
                    kt,
                    tf.target.as_ref(),
                    &tat,
                )?;
                push(
                    TaskKind::Orientation { frame },
                    Stiffness::Scalar(kr),
                    tf.target_rotation.as_ref(),
                    &format!("{tat}.rotation"),
                )?;
            }
            TaskKindFile::Joints | TaskKindFile::JointSum => {
                unused(&[
                    ("rows", tf.rows.is_some()),
                    ("frame", tf.frame.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let sum = tf.kind == TaskKindFile::JointSum;
                let joints = joint_names(cx, &format!("{tat}.joints"), model, &tf.joints, true)?;
                let dim = if sum { 1 } else { joints.len() };
                let k = stiffness_of(
                    cx,
                    &format!("{tat}.stiffness"),
                    need_stiffness()?,
                    dim,
                    false,
                )?;
                let kind = if sum {
                    TaskKind::JointSum(joints)
                } else {
                    TaskKind::Joints(joints)
                };
                push(kind, k, tf.target.as_ref(), &tat)?;
            }
            TaskKindFile::Manipulability => {
                unused(&[
                    ("joints", tf.joints.is_some()),
                    ("axes", tf.axes.is_some()),
                    ("rotational_stiffness", tf.rotational_stiffness.is_some()),
                    ("target_rotation", tf.target_rotation.is_some()),
                ])?;
                let frame = need_frame()?;
                let rows = match &tf.rows {
                    None => return cx.err(
                        &tat,
                        "needs `rows`, a subset of [\"x\", \"y\", \"z\", \"rx\", \"ry\", \"rz\"]",
                    ),
                    Some(r) => {
                        let mut out = Vec::new();
                        for s in r {
                            let i = row_index(s).map_or_else(
                                || {
                                    cx.err(
                                        format!("{tat}.rows"),
                                        format!("unknown row '{s}' (x, y, z, rx, ry, rz)"),
                                    )
                                },
                                Ok,
                            )?;
                            if out.contains(&i) {
                                return cx
                                    .err(format!("{tat}.rows"), format!("row '{s}' given twice"));
                            }
                            out.push(i);
                        }
                        if out.is_empty() {
                            return cx.err(format!("{tat}.rows"), "must not be empty");
                        }
                        out
                    }
                };
                if rows.len() > model.nv() {
                    return cx.err(
                        format!("{tat}.rows"),
                        format!(
                            "{} rows but only {} joints: the manipulability would be 0 everywhere",
                            rows.len(),
                            model.nv()
                        ),
                    );
                }
                let k = stiffness_of(cx, &format!("{tat}.stiffness"), need_stiffness()?, 1, false)?;
                push(
                    TaskKind::Manipulability { frame, rows },
                    k,
                    tf.target.as_ref(),
                    &tat,
                )?;
            }
        }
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
    let dat = format!("{at}.damping");
    level.damping = match &lf.damping {
        GainFile::Scalar(d) => {
            Damping::Matrix(DMatrix::identity(dim, dim) * positive(cx, &dat, *d)?)
        }
        GainFile::Diagonal(d) => Damping::Matrix(positive_diag(cx, &dat, d, dim)?),
        GainFile::Matrix(rows) => Damping::Matrix(square(cx, &dat, rows, dim)?),
        GainFile::Ratio(r) => Damping::Ratio(positive(cx, &format!("{dat}.ratio"), r.ratio)?),
        GainFile::Unilateral(_) => {
            return cx.err(
                &dat,
                "damping is a number, a diagonal, a matrix or { ratio = ζ }",
            )
        }
    };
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
        level.tank = Some(validate_tank(cx, &format!("{at}.tank"), t)?);
    }
    Ok(level)
}

fn axes_of(cx: &Ctx, at: &str, axes: &Option<Vec<String>>) -> Res<Vec<usize>> {
    let Some(a) = axes else {
        return Ok(vec![0, 1, 2]);
    };
    let mut out = Vec::new();
    for s in a {
        let i = axis_index(s).map_or_else(
            || {
                cx.err(
                    format!("{at}.axes"),
                    format!("unknown axis '{s}' (x, y, z)"),
                )
            },
            Ok,
        )?;
        if out.contains(&i) {
            return cx.err(format!("{at}.axes"), format!("axis '{s}' given twice"));
        }
        out.push(i);
    }
    if out.is_empty() {
        return cx.err(format!("{at}.axes"), "must not be empty");
    }
    Ok(out)
}

/// `τ_ext` of all loads at time `t` into `out`, for the kinematics in `data` (frame
/// loads use the local-world-aligned Jacobian, written into `jac`).
pub fn external_torque(
    loads: &[ExternalLoad],
    model: &Model,
    data: &Data,
    t: f64,
    jac: &mut Matrix6xX<f64>,
    out: &mut DVector<f64>,
) -> strata_dynamics::Result<()> {
    out.fill(0.0);
    for l in loads {
        let s = l.factor(t);
        if s == 0.0 {
            continue;
        }
        match &l.kind {
            LoadKind::Joints(v) => out.axpy(s, v, 1.0),
            LoadKind::Frame { frame, wrench, .. } => {
                strata_dynamics::frame_jacobian(
                    model,
                    data,
                    *frame,
                    strata_dynamics::ReferenceFrame::LocalWorldAligned,
                    jac,
                )?;
                for j in 0..model.nv() {
                    let mut acc = 0.0;
                    for (r, w) in wrench.iter().enumerate() {
                        acc += jac[(r, j)] * w;
                    }
                    out[j] += s * acc;
                }
            }
            LoadKind::Wall {
                frame,
                point,
                normal,
                stiffness,
                damping,
                ..
            } => {
                let p = strata_dynamics::frame_placement(model, data, *frame).translation;
                let depth = (point - p).dot(normal);
                if depth <= 0.0 {
                    continue;
                }
                let v = strata_dynamics::frame_velocity(model, data, *frame);
                let vn = v[0] * normal[0] + v[1] * normal[1] + v[2] * normal[2];
                let f = (stiffness * depth - damping * vn).max(0.0);
                if f == 0.0 {
                    continue;
                }
                strata_dynamics::frame_jacobian(
                    model,
                    data,
                    *frame,
                    strata_dynamics::ReferenceFrame::LocalWorldAligned,
                    jac,
                )?;
                for j in 0..model.nv() {
                    let mut acc = 0.0;
                    for r in 0..3 {
                        acc += jac[(r, j)] * normal[r];
                    }
                    out[j] += s * f * acc;
                }
            }
        }
    }
    Ok(())
}
