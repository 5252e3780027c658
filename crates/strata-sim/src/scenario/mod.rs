//! Scenario files (TOML): the robot, the hierarchy with its gains and tanks, schedules,
//! external loads, rates and what to run. The schema is documented in
//! `docs/scenario-format.md`.
//!
//! [`ScenarioFile`] is the raw file (serde, unknown keys rejected, [`file`]); a variant's
//! `extends` is resolved first (`extends.rs`); [`Scenario::from_file`] and
//! [`Scenario::from_toml_str`] parse **and validate** it (dimensions, signs, names of
//! frames and joints, tank bounds …, `validate/`) into a [`Scenario`] (`types.rs`), from
//! which [`Scenario::controller_config`] builds a fresh controller configuration for
//! each controller. [`EMBEDDED`] holds the scenarios shipped with the crate.

mod embedded;
mod error;
mod extends;
pub mod file;
mod load;
mod names;
mod types;
mod validate;

pub use embedded::{embedded_base, EMBEDDED};
pub use error::ScenarioError;
pub use extends::EXTENDS;
pub use file::ScenarioFile;
pub use names::{controller_name, parse_controller, Mode, PaperChecks};
pub use types::{
    default_log_every, LevelDef, Scenario, Setpoint, TaskDef, TaskKind, DEFAULT_LOG_RATE,
};
