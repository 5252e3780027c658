//! Names used in scenario files, output directories and the command line: the
//! integration mode and the controller kinds.

use serde::Deserialize;
use strata_control::ControllerKind;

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

/// The paper's checks a study's report adds for a scenario (scenario key
/// `paper_checks`); without it the report is the generic one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PaperChecks {
    /// The expectations of the paper's simulation (Section V-A) and its tank sizing
    /// (Table I): for the planar robot of `paper-sim`.
    Simulation,
    /// The observations of the paper's experiment (Section V-B) and the step schedule:
    /// for `paper-experiment` and its variants.
    Experiment,
}
