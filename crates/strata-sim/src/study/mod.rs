//! A study: several controllers on one scenario, with the checks that make the energy
//! audit trustworthy, written out as logs, summaries, figures and a report.
//!
//! Layout of the output directory `DIR`:
//!
//! - `DIR/<controller>/log.csv`, `DIR/<controller>/summary.json` (one per controller);
//! - `DIR/energies.{png,svg}`, `DIR/errors.{png,svg}`, `DIR/level_energies.{png,svg}`,
//!   `DIR/level_potentials.{png,svg}`, `DIR/deviations.{png,svg}` ([`FIGURES`]);
//! - `DIR/report.md`, `DIR/study.json` (everything of the report in one JSON file);
//! - with [`StudyOptions::compare_modes`]: `DIR/<other mode>/<controller>/…` for the
//!   runs in the other integration mode.
//!
//! The report ([`report`]) is generic: energy audit, per-level results and convergence
//! of every controller, figures, scenario parameters. A scenario that declares
//! `paper_checks` ([`crate::scenario::PaperChecks`]) also gets the paper's checks for
//! it: the expectations of Section V-A (`simulation`) or the observations of Section
//! V-B (`experiment`).

mod figures;
mod format;
mod output;
mod paper_experiment;
mod paper_sim;
mod report;

pub use figures::{Figure, FIGURES};
pub use output::{write_run, write_study, OutputError};
pub use paper_experiment::{col_max, col_rise, experiment_observations, rms, Observation};
pub use report::report;

use crate::checks::{decoupling, integrator_check, DecouplingCheck};
use crate::error::SimError;
use crate::scenario::{controller_name, Mode, Scenario};
use crate::sim::{simulate, Run};
use crate::summary::IntegratorCheck;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use strata_control::ControllerKind;

/// What to run besides the controllers themselves.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Controllers.
    pub kinds: Vec<ControllerKind>,
    /// Integration mode of the main runs.
    pub mode: Mode,
    /// Also run every controller in the other mode (for the report's comparison).
    pub compare_modes: bool,
    /// Compare with the hierarchy cut after each level (classical and local tanks).
    pub decoupling: bool,
    /// Also run every controller in sampled mode at these control rates (Hz), the
    /// plant still integrated with the scenario's RK4 step (substeps adjusted).
    pub sampled_rates: Vec<f64>,
    /// Worker threads for the independent runs (0: one per available core). Each run is
    /// single-threaded and deterministic, so the results do not depend on this.
    pub threads: usize,
}

/// Results of a study.
#[derive(Debug)]
pub struct Study {
    /// The scenario.
    pub scenario: Scenario,
    /// The main runs.
    pub runs: Vec<Run>,
    /// Runs in the other mode (if asked for).
    pub other_mode: Vec<Run>,
    /// Sampled-mode runs at other control rates: `(rate, runs)`.
    pub sampled_rates: Vec<(f64, Vec<Run>)>,
    /// The integrator's own energy error.
    pub integrator: IntegratorCheck,
    /// Decoupling checks (if asked for).
    pub decoupling: Vec<DecouplingCheck>,
    /// The runs that failed, each with its error (the others are in the study).
    pub failures: Vec<SimError>,
}

/// One independent simulation of a study.
struct Job {
    scenario: Scenario,
    kind: ControllerKind,
    mode: Mode,
}

/// Runs independent simulations on up to `threads` worker threads; results in job order.
fn run_jobs(
    jobs: &[Job],
    threads: usize,
    progress: &mut (dyn FnMut(&str, f64) + Send),
) -> Vec<Result<Run, SimError>> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
    .clamp(1, jobs.len().max(1));
    let next = AtomicUsize::new(0);
    // Reported as one bar over all runs: "<done>/<total> runs", mean completion.
    let total = jobs.len();
    let progress = Mutex::new((progress, vec![0.0_f64; total]));
    let report = |i: usize, f: f64| {
        let mut g = progress.lock().unwrap_or_else(|e| e.into_inner());
        let (p, fr) = &mut *g;
        fr[i] = f.clamp(0.0, 1.0);
        let done = fr.iter().filter(|x| **x >= 1.0).count();
        let mean = fr.iter().sum::<f64>() / total as f64;
        p(&format!("{done}/{total} runs"), mean);
    };
    let results: Mutex<Vec<Option<Result<Run, SimError>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(i) else { break };
                let r = simulate(&job.scenario, job.kind, job.mode, &mut |f| report(i, f)).map_err(
                    |e| {
                        e.in_run(format!(
                            "controller {}, {} mode at {} Hz",
                            controller_name(job.kind),
                            job.mode.name(),
                            job.scenario.control_rate
                        ))
                    },
                );
                report(i, 1.0);
                results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

/// The next `count` results: the runs that finished, and the errors of those that did
/// not into `failures`.
fn take_runs(
    done: &mut impl Iterator<Item = Result<Run, SimError>>,
    count: usize,
    failures: &mut Vec<SimError>,
) -> Vec<Run> {
    let mut runs = Vec::new();
    for r in done.take(count) {
        match r {
            Ok(run) => runs.push(run),
            Err(e) => failures.push(e),
        }
    }
    runs
}

/// Runs a study. `progress(label, fraction)` reports each run. The independent runs (main,
/// other mode, sampled rates) run in parallel ([`StudyOptions::threads`]).
pub fn run_study(
    sc: &Scenario,
    opts: &StudyOptions,
    progress: &mut (dyn FnMut(&str, f64) + Send),
) -> Result<Study, SimError> {
    let mut jobs = Vec::new();
    for &k in &opts.kinds {
        jobs.push(Job {
            scenario: sc.clone(),
            kind: k,
            mode: opts.mode,
        });
    }
    if opts.compare_modes {
        let other = match opts.mode {
            Mode::Continuous => Mode::Sampled,
            Mode::Sampled => Mode::Continuous,
        };
        for &k in &opts.kinds {
            jobs.push(Job {
                scenario: sc.clone(),
                kind: k,
                mode: other,
            });
        }
    }
    for &rate in &opts.sampled_rates {
        let mut sr = sc.clone();
        let h = sc.step();
        sr.substeps = ((1.0 / (rate * h)).round() as usize).max(1);
        sr.log_every = sc.log_every_at(rate);
        sr.control_rate = rate;
        for &k in &opts.kinds {
            jobs.push(Job {
                scenario: sr.clone(),
                kind: k,
                mode: Mode::Sampled,
            });
        }
    }
    let mut done = run_jobs(&jobs, opts.threads, progress).into_iter();
    let nk = opts.kinds.len();
    let mut failures = Vec::new();
    let mut runs = take_runs(&mut done, nk, &mut failures);
    if runs.is_empty() && !failures.is_empty() {
        // Nothing to report: the first failure is the study's.
        return Err(failures.swap_remove(0));
    }
    for r in &mut runs {
        r.summary.integrator_energy_error = None;
    }
    let mut other_mode: Vec<Run> = Vec::new();
    if opts.compare_modes {
        other_mode = take_runs(&mut done, nk, &mut failures);
    }
    let mut sampled_rates = Vec::new();
    for &rate in &opts.sampled_rates {
        sampled_rates.push((rate, take_runs(&mut done, nk, &mut failures)));
    }
    // Integrator check at the initial storage of the scenario (at least 1 J).
    let e_ref = runs
        .first()
        .map(|r| r.summary.initial_total)
        .unwrap_or(1.0)
        .max(1.0);
    progress("integrator check", 0.0);
    let integrator = integrator_check(sc, e_ref, sc.duration)?;
    progress("integrator check", 1.0);
    for r in runs.iter_mut().chain(other_mode.iter_mut()) {
        r.summary.integrator_energy_error = Some(integrator.clone());
    }
    let checks = if opts.decoupling {
        decoupling_checks(sc, &runs, progress)?
    } else {
        Vec::new()
    };
    Ok(Study {
        scenario: sc.clone(),
        runs,
        other_mode,
        sampled_rates,
        integrator,
        decoupling: checks,
        failures,
    })
}

/// The decoupling checks of the classical and local-tank runs, with the hierarchy cut
/// after each level, one thread per checked controller.
fn decoupling_checks(
    sc: &Scenario,
    runs: &[Run],
    progress: &mut (dyn FnMut(&str, f64) + Send),
) -> Result<Vec<DecouplingCheck>, SimError> {
    let mut checks = Vec::new();
    let r = sc.levels.len();
    let kept: Vec<usize> = (1..r).collect();
    // One thread per checked controller (each simulates its cut hierarchies).
    let checked: Vec<&Run> = runs
        .iter()
        .filter(|r| r.kind != ControllerKind::GlobalTank)
        .collect();
    let shared = Mutex::new((&mut *progress, vec![0.0_f64; checked.len()]));
    let results: Vec<Result<Vec<DecouplingCheck>, SimError>> = std::thread::scope(|s| {
        let handles: Vec<_> = checked
            .iter()
            .enumerate()
            .map(|(i, run)| {
                let (kept, shared) = (&kept, &shared);
                s.spawn(move || {
                    decoupling(sc, run, kept, true, &mut |f| {
                        let mut g = shared.lock().unwrap_or_else(|e| e.into_inner());
                        let (p, fr) = &mut *g;
                        fr[i] = f;
                        let mean = fr.iter().sum::<f64>() / fr.len() as f64;
                        p("decoupling checks", mean);
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("decoupling check panicked"))
            .collect()
    });
    for r in results {
        checks.extend(r?);
    }
    Ok(checks)
}
