//! Runs many controller steps of the benchmark hierarchies, for profiling with
//! `valgrind --tool=callgrind` (deterministic instruction counts per step).
//!
//! `cargo run --release -p strata-control --example step_loop -- icub17|planar6 [steps]`

use nalgebra::DVector;
use std::hint::black_box;
use strata_control::*;
use strata_dynamics::builtin;

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let mut args = std::env::args().skip(1);
    let robot = args.next().unwrap_or_else(|| "planar6".into());
    let steps: usize = args.next().map_or(1000, |s| s.parse().expect("steps"));
    let (mut ctrl, q, _qd) = match robot.as_str() {
        "planar6" => {
            let model = builtin::paper_planar6();
            let mut cfg = ControllerConfig::new(
                ControllerKind::LocalTanks,
                presets::paper_simulation_levels(&model).unwrap(),
            );
            cfg.global_tank = Some(presets::paper_simulation_global_tank());
            let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
            (
                Controller::new(model, cfg).unwrap(),
                q,
                DVector::from_element(6, 0.3),
            )
        }
        "icub17" => {
            let (c, q0) = common::icub_controller(ControllerKind::LocalTanks);
            (c, q0, DVector::from_element(17, 0.2))
        }
        other => panic!("unknown robot {other} (planar6 or icub17)"),
    };
    // A moving state, so that warm starts see realistic changes from step to step.
    let states = common::moving_states(&q, 1000);
    let t0 = std::time::Instant::now();
    for k in 0..steps {
        let (q, qd) = &states[k % states.len()];
        ctrl.step(black_box(q), black_box(qd)).unwrap();
    }
    let dt = t0.elapsed().as_secs_f64() / steps as f64;
    println!("{robot}: {steps} steps, {:.2} us/step", dt * 1e6);
}
