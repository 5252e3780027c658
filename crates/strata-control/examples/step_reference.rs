//! The controller step in Rust on states read from standard input, for the Python
//! package's test that `strata_control.Controller.step` equals it bit for bit
//! (`python/tests/test_step_equality.py`).
//!
//! ```text
//! step_reference ROBOT LAW < states
//! step_reference ROBOT LAW --time STEPS
//! ```
//!
//! `ROBOT`: `planar6` (the paper's hierarchy, [`presets::paper_simulation_levels`]),
//! `panda` (`robots/third_party/panda/panda.urdf`, fingers locked: hand pose, elbow
//! height, posture — the hierarchy the test builds in Python) or `icub17` (the
//! experiment's hierarchy, [`presets::experiment_levels`], as in the benchmarks); `LAW`:
//! `classical`, `local` or `global`. Each input line is `q` then `q̇` (2n numbers); each
//! output line is τ after one `step`, then the controller's storage and tank energy after
//! it, as the hexadecimal bits of each `f64`. With `--time`, the controller steps along the
//! benchmarks' moving path from the robot's initial configuration instead
//! (`python/bench/step_speed.py` times the Python call on the same path) and the mean
//! time per step is printed in µs.

use nalgebra::{DMatrix, DVector};
use std::io::{BufRead, Write};
use strata_control::{
    presets, Controller, ControllerConfig, ControllerKind, Damping, FrameOrientation,
    FramePosition, JointCombination, LevelSpec, Stiffness, TankParams, TaskSpec,
};
use strata_dynamics::{builtin, Model};

#[path = "../tests/common/mod.rs"]
mod common;

/// The Panda's "ready" configuration (the Python tests' `PANDA_READY`).
const PANDA_READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

fn tank(initial: f64, max: f64, min: f64) -> Option<TankParams> {
    Some(TankParams { initial, max, min })
}

/// The Panda hierarchy of the Python test (`panda_hierarchy` there).
fn panda_levels(model: &Model) -> Vec<LevelSpec> {
    let names: Vec<&str> = model.joint_names().collect();
    let hand = vec![
        TaskSpec {
            task: Box::new(FramePosition::new(model, "panda_hand", &[0, 1, 2]).unwrap()),
            stiffness: Stiffness::Matrix(DMatrix::from_diagonal(&DVector::from_vec(vec![
                400.0, 300.0, 500.0,
            ]))),
            target: vec![0.45, 0.1, 0.45],
        },
        TaskSpec {
            task: Box::new(FrameOrientation::new(model, "panda_hand").unwrap()),
            stiffness: Stiffness::Scalar(20.0),
            target: vec![1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
        },
    ];
    vec![
        LevelSpec {
            name: "hand".into(),
            tasks: hand,
            damping: Damping::Ratio(0.7),
            drift_gain: 0.0,
            tank: None,
        },
        LevelSpec {
            name: "elbow".into(),
            tasks: vec![TaskSpec {
                task: Box::new(FramePosition::new(model, "panda_link4", &[2]).unwrap()),
                stiffness: Stiffness::Scalar(100.0),
                target: vec![0.55],
            }],
            damping: Damping::Matrix(DMatrix::from_element(1, 1, 10.0)),
            drift_gain: 5.0,
            tank: tank(1.0, 2.0, 0.1),
        },
        LevelSpec {
            name: "posture".into(),
            tasks: vec![TaskSpec {
                task: Box::new(JointCombination::joints(model, &names).unwrap()),
                stiffness: Stiffness::Scalar(10.0),
                target: vec![0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8],
            }],
            damping: Damping::Ratio(0.7),
            drift_gain: 5.0,
            tank: tank(0.5, 1.0, 0.05),
        },
    ]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 && !(args.len() == 5 && args[3] == "--time") {
        eprintln!(
            "usage: step_reference planar6|panda|icub17 classical|local|global [--time STEPS] < states"
        );
        std::process::exit(2);
    }
    let kind = match args[2].as_str() {
        "classical" => ControllerKind::Classical,
        "local" => ControllerKind::LocalTanks,
        "global" => ControllerKind::GlobalTank,
        other => panic!("unknown law {other}"),
    };
    let (model, mut levels, global, q0) = match args[1].as_str() {
        "planar6" => {
            let model = builtin::paper_planar6();
            let levels = presets::paper_simulation_levels(&model).unwrap();
            let q0 = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
            (model, levels, presets::paper_simulation_global_tank(), q0)
        }
        "icub17" => {
            let model = common::icub17();
            let q0 = common::icub_q0(&model);
            let levels = common::icub_levels(&model, &q0);
            (model, levels, presets::experiment_global_tank(), q0)
        }
        "panda" => {
            let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
            let path = format!("{root}/robots/third_party/panda/panda.urdf");
            let locks = [
                ("panda_finger_joint1".to_owned(), 0.0),
                ("panda_finger_joint2".to_owned(), 0.0),
            ];
            let model = Model::from_urdf_file_with_locks(&path, &locks).unwrap();
            let levels = panda_levels(&model);
            let global = TankParams {
                initial: 1.5,
                max: 3.0,
                min: 0.15,
            };
            (
                model,
                levels,
                global,
                DVector::from_column_slice(&PANDA_READY),
            )
        }
        other => panic!("unknown robot {other}"),
    };
    if kind != ControllerKind::LocalTanks {
        for l in &mut levels {
            l.tank = None;
        }
    }
    let n = model.nv();
    let mut config = ControllerConfig::new(kind, levels);
    if kind == ControllerKind::GlobalTank {
        config.global_tank = Some(global);
    }
    let mut ctrl = Controller::new(model, config).unwrap();
    if let Some(steps) = args.get(4) {
        let steps: usize = steps.parse().expect("STEPS");
        let states = common::moving_states(&q0, 1000);
        let t0 = std::time::Instant::now();
        for k in 0..steps {
            let (q, qd) = &states[k % states.len()];
            std::hint::black_box(ctrl.step(std::hint::black_box(q), qd).unwrap());
        }
        println!("{:.4}", t0.elapsed().as_secs_f64() / steps as f64 * 1e6);
        return;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for line in std::io::stdin().lock().lines() {
        let v: Vec<f64> = line
            .unwrap()
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(v.len(), 2 * n, "a line needs q and qd ({} numbers)", 2 * n);
        let q = DVector::from_column_slice(&v[..n]);
        let qd = DVector::from_column_slice(&v[n..]);
        let tau = ctrl.step(&q, &qd).unwrap().clone();
        let r = ctrl.report();
        let bits: Vec<String> = tau
            .iter()
            .chain([r.storage(), r.tank_energy()].iter())
            .map(|x| format!("{:016x}", x.to_bits()))
            .collect();
        writeln!(out, "{}", bits.join(" ")).unwrap();
    }
}
