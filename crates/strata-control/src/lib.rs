//! # strata-control
//!
//! Strictly prioritized impedance control of redundant torque-controlled robots with
//! dynamically consistent decoupling (Dietrich et al., RA-L 2017, Section II) and
//! passivity by energy tanks (Sections III–IV). See [`controller`] for the API.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod controller;
pub mod error;
pub mod geometry;
pub mod hierarchy;
pub mod presets;
pub mod task;

pub use controller::{
    Clutch, Controller, ControllerConfig, ControllerKind, Damping, LevelSpec, LevelState,
    Stiffness, TankParams, TaskSpec, DEFAULT_COUPLING_LIMIT,
};
pub use error::{ControlError, Result};
pub use hierarchy::{BasisKind, CouplingMethod, Hierarchy, LevelDecoupling};
pub use task::{FrameOrientation, FramePosition, Geometry, JointCombination, Manipulability, Task};
