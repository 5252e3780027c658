//! Runs one embedded scenario's simulation several times, for profiling with
//! `valgrind --tool=callgrind` (deterministic instruction counts per RK4 stage, without
//! the CLI's logs, figures and integrator check).
//!
//! `cargo run --release -p strata-sim --example sim_loop -- [scenario] [classical|local|global] [continuous|sampled] [runs]`

use std::hint::black_box;
use strata_sim::{parse_controller, simulate, Mode, Scenario};

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper-sim".into());
    let controller = args.next().unwrap_or_else(|| "classical".into());
    let mode = match args.next().as_deref().unwrap_or("continuous") {
        "continuous" => Mode::Continuous,
        "sampled" => Mode::Sampled,
        other => panic!("unknown mode {other} (continuous or sampled)"),
    };
    let runs: usize = args.next().map_or(1, |s| s.parse().expect("runs"));
    let sc = Scenario::embedded(&name)
        .unwrap_or_else(|| panic!("no embedded scenario {name}"))
        .expect("embedded scenario parses");
    let kind = parse_controller(&controller).expect("controller name");
    for _ in 0..runs {
        let run = simulate(&sc, kind, mode, &mut |_| {}).expect("simulation runs");
        black_box(run.summary.max_energy_increase);
    }
}
