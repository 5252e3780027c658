//! # strata-sim
//!
//! Closed-loop simulation of eq. (1) with Strata's hierarchical impedance controllers
//! (classical, local tanks, global tank), in layers:
//!
//! - [`campaign`]: the passivity campaign (random robots and hierarchies, every law in
//!   every mode, the tank laws' energy and port bounds checked);
//! - [`scenario`]: scenario files (schema in `docs/scenario-format.md`), their
//!   validation, variants (`extends`) and the embedded scenarios;
//! - [`loads`]: external loads (joint torques, frame wrenches, walls) and `τ_ext`;
//! - [`plant`]: eq. (1) itself, from its own pass over the model or from given
//!   rigid-body terms;
//! - [`integrator`]: the RK4 method;
//! - [`controller_io`]: the one place that reads the controller's diagnostics;
//! - [`sim`]: the loop in continuous or sampled-data mode, with [`recorder`] (log rows
//!   and the energy audit, [`log`]), [`metrics`] (settling, overshoot) and [`summary`]
//!   (`summary.json`);
//! - [`checks`]: the integrator's own energy error and the decoupling of the levels;
//! - [`plot`] and [`study`]: figures, and studies written out as `log.csv`,
//!   `summary.json`, figures and `report.md`.
//!
//! ```no_run
//! use strata_sim::{Scenario, Mode, simulate};
//! use strata_control::ControllerKind;
//! let sc = Scenario::embedded("paper-sim").unwrap().unwrap();
//! let run = simulate(&sc, ControllerKind::LocalTanks, Mode::Continuous, &mut |_| {}).unwrap();
//! assert!(run.summary.max_energy_increase < 1e-6);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod campaign;
pub mod causes;
pub mod checks;
pub mod controller_io;
pub mod error;
pub mod integrator;
pub mod loads;
pub mod log;
pub mod metrics;
pub mod plant;
pub mod plot;
pub mod recorder;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod summary;

pub use checks::integrator_check;
pub use error::SimError;
pub use scenario::{
    controller_name, parse_controller, Mode, PaperChecks, Scenario, ScenarioError, EMBEDDED,
};
pub use sim::{simulate, Run};
pub use study::{
    run_study, write_run, write_study, Figure, OutputError, Study, StudyOptions, FIGURES,
};
pub use summary::{IntegratorCheck, Summary};
