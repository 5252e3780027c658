//! Writing a study: per-run `log.csv` and `summary.json`, figures, `report.md` and
//! `study.json`.

use super::paper_experiment::{experiment_observations, Observation};
use super::report::report;
use super::Study;
use crate::checks::DecouplingCheck;
use crate::plot::PlotError;
use crate::scenario::{controller_name, PaperChecks};
use crate::sim::Run;
use crate::summary::{IntegratorCheck, Summary};
use serde::Serialize;
use std::io::Write as _;
use std::path::Path;

/// Errors of writing a study.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// File system.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Drawing.
    #[error("figures: {0}")]
    Plot(#[from] PlotError),
}

fn io<T>(path: &Path, r: std::io::Result<T>) -> Result<T, OutputError> {
    r.map_err(|e| OutputError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

/// Writes `log.csv` and `summary.json` of `run` into `dir`.
pub fn write_run(dir: &Path, run: &Run) -> Result<(), OutputError> {
    io(dir, std::fs::create_dir_all(dir))?;
    let p = dir.join("log.csv");
    let f = io(&p, std::fs::File::create(&p))?;
    let mut w = std::io::BufWriter::new(f);
    io(&p, run.log.write_csv(&mut w))?;
    io(&p, w.flush())?;
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&run.summary).expect("summary serialises");
    io(&p, std::fs::write(&p, text + "\n"))?;
    Ok(())
}

#[derive(Serialize)]
struct StudyJson<'a> {
    scenario: &'a str,
    integrator_energy_error: &'a IntegratorCheck,
    runs: Vec<&'a Summary>,
    other_mode: Vec<&'a Summary>,
    sampled_rates: Vec<&'a Summary>,
    decoupling: &'a [DecouplingCheck],
    /// The observations of the paper's Section V-B (scenarios with
    /// `paper_checks = "experiment"` only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    observations: Vec<Observation>,
}

/// Writes everything: per-run logs and summaries, figures, `report.md`, `study.json`.
pub fn write_study(dir: &Path, study: &Study) -> Result<(), OutputError> {
    io(dir, std::fs::create_dir_all(dir))?;
    for run in &study.runs {
        write_run(&dir.join(controller_name(run.kind)), run)?;
    }
    for run in &study.other_mode {
        write_run(
            &dir.join(run.mode.name()).join(controller_name(run.kind)),
            run,
        )?;
    }
    for (rate, runs) in &study.sampled_rates {
        for run in runs {
            write_run(
                &dir.join(format!("sampled-{rate}Hz"))
                    .join(controller_name(run.kind)),
                run,
            )?;
        }
    }
    let runs: Vec<&Run> = study.runs.iter().collect();
    super::figures::write(dir, &runs, &study.scenario)?;
    let p = dir.join("report.md");
    io(&p, std::fs::write(&p, report(study)))?;
    let p = dir.join("study.json");
    let j = StudyJson {
        scenario: &study.scenario.name,
        integrator_energy_error: &study.integrator,
        runs: study.runs.iter().map(|r| &r.summary).collect(),
        other_mode: study.other_mode.iter().map(|r| &r.summary).collect(),
        sampled_rates: study
            .sampled_rates
            .iter()
            .flat_map(|(_, v)| v.iter().map(|r| &r.summary))
            .collect(),
        decoupling: &study.decoupling,
        observations: if study.scenario.paper_checks == Some(PaperChecks::Experiment) {
            experiment_observations(study)
        } else {
            Vec::new()
        },
    };
    io(
        &p,
        std::fs::write(
            &p,
            serde_json::to_string_pretty(&j).expect("serialises") + "\n",
        ),
    )?;
    Ok(())
}
