//! # strata-control
//!
//! Strictly prioritized impedance control of redundant torque-controlled robots with
//! dynamically consistent decoupling (Dietrich et al., RA-L 2017, Section II) and
//! passivity by energy tanks (Sections III–IV).
//!
//! | module | contents |
//! |---|---|
//! | [`config`] | what a controller is built from (law, levels, tasks, gains, tanks, options) |
//! | [`task`] | the [`Task`] trait and the built-in task families |
//! | [`decoupling`] | the hierarchical decoupling: bases, `Λ_i`, `v_i`, `τ_μ` (Section II-A) |
//! | `law` | the classical, local-tank and global-tank laws, level by level |
//! | [`controller`] | [`Controller`]: builds, evaluates and steps |
//! | [`continuous`] | the controller as a continuous-time system, for simulators |
//! | [`port`] | passivity in discrete time at the controller's port (sampled operation) |
//! | [`report`] | the energy report and the diagnostics view |
//! | [`presets`] | the paper's hierarchies |
//!
//! See [`controller`] for an example.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod config;
pub mod continuous;
pub mod controller;
pub mod decoupling;
pub mod error;
pub mod geometry;
mod law;
pub mod port;
pub mod presets;
pub mod report;
pub mod task;

pub use config::{
    Clutch, ControllerConfig, ControllerKind, Damping, LevelSpec, Stiffness, TankParams, TaskSpec,
    DEFAULT_COUPLING_LIMIT,
};
pub use controller::Controller;
pub use decoupling::{BasisKind, Hierarchy, LevelDecoupling};
pub use error::{ControlError, Result};
pub use law::level::LevelState;
pub use report::{Diagnostics, EnergyReport, TankReport};
pub use task::{FrameOrientation, FramePosition, Geometry, JointCombination, Manipulability, Task};
