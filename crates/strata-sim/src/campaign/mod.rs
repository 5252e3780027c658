//! The passivity campaign: random robots and hierarchies, each run with every law in
//! continuous mode and sampled at 1 kHz, 200 Hz and 50 Hz, checking that the tank laws
//! generate no energy and keep the discrete port inequality at every sample.
//!
//! - [`generate`] makes a case from a seed: a robot ([`robot`]: chains and trees of 3–20
//!   revolute, continuous and prismatic joints, as URDF text) and a scenario
//!   ([`hierarchy`]: 1–5 levels of mixed tasks, often more task dimensions than joints,
//!   dependent tasks, singular starts, tanks full or empty, pushes, walls, set-point
//!   steps, as TOML text). The same seed gives the same files everywhere ([`rng`]).
//! - [`run_case`] writes the files and loads them with the scenario loader, as a user's
//!   files are, then runs [`LAWS`] × [`MODES`] and reads each run's energy audit
//!   (`max_energy_increase`), port deficit and the per-sample port excess recomputed
//!   from its log ([`port_margin`]).
//! - [`Tally`] collects cases: errors by kind, the worst values per law and mode with
//!   their seeds, and the [`Violation`]s of [`ENERGY_BOUND`] and [`PORT_BOUND`].
//!
//! [`run_campaign`] runs many cases on worker threads; `strata campaign` is its
//! command line, and `crates/strata-sim/tests/campaign.rs` runs 200 cases in the tests.

pub mod generate;
pub mod hierarchy;
pub mod rng;
pub mod robot;
pub mod run;
pub mod tally;

pub use generate::{generate, Case, Traits, DURATION, URDF_FILE};
pub use run::{
    load_case, port_margin, run_case, scenario_for, write_case, CaseMode, CaseOutcome, ErrorKind,
    Failure, Measure, RunOutcome, LAWS, MODES,
};
pub use tally::{Broken, Tally, Violation, ENERGY_BOUND, PORT_BOUND};

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Runs the cases of seeds `first_seed .. first_seed + cases` on `jobs` threads (0: one
/// per core); `progress(done, total)` is called after each case. Returns the tally and
/// every case's outcome, in seed order. Each case is deterministic, so the results do
/// not depend on `jobs`.
pub fn run_campaign(
    first_seed: u64,
    cases: usize,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> (Tally, Vec<CaseOutcome>) {
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    }
    .clamp(1, cases.max(1));
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<CaseOutcome>>> = Mutex::new(vec![None; cases]);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= cases {
                    break;
                }
                let out = run_case(&generate(first_seed.wrapping_add(i as u64)));
                results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(out);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, cases);
            });
        }
    });
    let outcomes: Vec<CaseOutcome> = results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .flatten()
        .collect();
    let mut tally = Tally::default();
    for o in &outcomes {
        tally.add(o);
    }
    (tally, outcomes)
}
