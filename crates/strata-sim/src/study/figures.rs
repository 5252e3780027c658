//! The figures of a study: the files they are written to (named by what they show), their
//! captions, and the paper's figure each corresponds to for the scenarios built for the
//! paper (`paper_checks`).

use super::output::OutputError;
use crate::plot::{write_figure, FigureKind, STEP_WINDOW};
use crate::scenario::{PaperChecks, Scenario};
use crate::sim::Run;
use std::path::Path;

/// One figure of a study.
pub struct Figure {
    /// What the plotting module draws.
    drawn: FigureKind,
    /// File stem in the study's directory (`.png` and `.svg`).
    pub file: &'static str,
    /// Short title.
    pub title: &'static str,
    /// What it shows (`{w}`: the length of the step periods).
    caption: &'static str,
    /// The paper's figure showing the same quantities, and for which of its results.
    pub paper: (PaperChecks, u8),
}

/// The five figures, in the order of the report.
pub const FIGURES: [Figure; 5] = [
    Figure {
        drawn: FigureKind::Energies,
        file: "energies",
        title: "energies",
        caption: "kinetic, potential (Σ V_i), tank and total energy per controller; shaded: \
                  total energy rises.",
        paper: (PaperChecks::Simulation, 4),
    },
    Figure {
        drawn: FigureKind::Errors,
        file: "errors",
        title: "task errors",
        caption: "task errors per level in their units (positions and prismatic joints in m, \
                  orientations and revolute joints in rad), the controllers overlaid.",
        paper: (PaperChecks::Simulation, 5),
    },
    Figure {
        drawn: FigureKind::LevelEnergies,
        file: "level_energies",
        title: "level energies",
        caption: "level energies S_i, one column per controller; shaded: S_i rises; green: \
                  local tank energies.",
        paper: (PaperChecks::Simulation, 6),
    },
    Figure {
        drawn: FigureKind::LevelPotentials,
        file: "level_potentials",
        title: "level potentials",
        caption: "level potentials V_i (at xhat_i for tank levels) and total energy, the \
                  controllers overlaid; grey: the first {w} s after each set-point change.",
        paper: (PaperChecks::Experiment, 7),
    },
    Figure {
        drawn: FigureKind::Deviations,
        file: "deviations",
        title: "deviations",
        caption: "deviations ‖xhat_i − x_i‖ of the levels ≥ 2 and the lowest level's error in \
                  its original coordinates, the controllers overlaid; grey: the first {w} s \
                  after each set-point change.",
        paper: (PaperChecks::Experiment, 8),
    },
];

impl Figure {
    /// What it shows.
    pub fn caption(&self) -> String {
        self.caption.replace("{w}", &STEP_WINDOW.to_string())
    }

    /// The paper's figure number if the scenario was built for that result of the paper.
    pub fn paper_figure(&self, sc: &Scenario) -> Option<u8> {
        (sc.paper_checks == Some(self.paper.0)).then_some(self.paper.1)
    }
}

/// Draws the figures of `runs` into `dir` under the file names of [`FIGURES`].
pub fn write(dir: &Path, runs: &[&Run], sc: &Scenario) -> Result<(), OutputError> {
    for f in &FIGURES {
        write_figure(dir, f.file, f.drawn, runs, sc, f.paper_figure(sc))?;
    }
    Ok(())
}
