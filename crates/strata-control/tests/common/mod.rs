//! The iCub 17-DOF upper body with the experiment's hierarchy (shared by tests).
#![allow(dead_code)]

use nalgebra::DVector;
use strata_control::*;
use strata_dynamics::Model;

pub const ICUB_LOCKED: [&str; 15] = [
    "l_hip_pitch",
    "l_hip_roll",
    "l_hip_yaw",
    "l_knee",
    "l_ankle_pitch",
    "l_ankle_roll",
    "r_hip_pitch",
    "r_hip_roll",
    "r_hip_yaw",
    "r_knee",
    "r_ankle_pitch",
    "r_ankle_roll",
    "neck_pitch",
    "neck_roll",
    "neck_yaw",
];

pub fn icub17() -> Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/third_party/icub/icub.urdf"
    );
    let locks: Vec<(String, f64)> = ICUB_LOCKED.iter().map(|j| (j.to_string(), 0.0)).collect();
    Model::from_urdf_file_with_locks(path, &locks).unwrap()
}

/// A bent-arm configuration away from singularities.
pub fn icub_q0(model: &Model) -> DVector<f64> {
    let mut q = DVector::zeros(model.nv());
    for (name, v) in [
        ("l_shoulder_pitch", -0.5),
        ("r_shoulder_pitch", -0.5),
        ("l_shoulder_roll", 0.5),
        ("r_shoulder_roll", 0.5),
        ("l_elbow", 1.0),
        ("r_elbow", 1.0),
        ("torso_pitch", 0.1),
    ] {
        q[model.joint_index(name).unwrap()] = v;
    }
    q
}

/// The paper's simulation (planar 6-DOF robot, five levels, Table I) with the global tank
/// of Section IV, as a configuration to adjust.
pub fn planar_config(kind: ControllerKind) -> (strata_dynamics::Model, ControllerConfig) {
    let model = strata_dynamics::builtin::paper_planar6();
    let mut cfg = ControllerConfig::new(kind, presets::paper_simulation_levels(&model).unwrap());
    cfg.global_tank = Some(presets::paper_simulation_global_tank());
    (model, cfg)
}

/// [`planar_config`] built.
pub fn planar_controller(kind: ControllerKind) -> Controller {
    let (model, cfg) = planar_config(kind);
    Controller::new(model, cfg).unwrap()
}

/// The experiment's three levels on the iCub from `q0`, the posture target 0.3 rad away.
pub fn icub_levels(model: &Model, q0: &DVector<f64>) -> Vec<LevelSpec> {
    let qref = q0.map(|x| x + 0.3);
    presets::experiment_levels(
        model,
        ["l_hand", "r_hand"],
        &["torso_yaw", "torso_roll", "torso_pitch"],
        &[150.0, 400.0, 400.0],
        50.0,
        q0,
        &qref,
    )
    .unwrap()
}

pub fn icub_controller(kind: ControllerKind) -> (Controller, DVector<f64>) {
    let model = icub17();
    let q0 = icub_q0(&model);
    let levels = icub_levels(&model, &q0);
    let mut cfg = ControllerConfig::new(kind, levels);
    cfg.global_tank = Some(presets::experiment_global_tank());
    (Controller::new(model, cfg).unwrap(), q0)
}

/// A small deterministic generator (uniform in [−1, 1)) for the random tests.
pub struct Rng(pub u64);
impl Rng {
    pub fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// States along a smooth joint-space path at 1 kHz, for benchmarks: every joint moves as
/// `q0 + 0.1 sin(ω_j t + j)` with `ω_j = 2π` or `4π` (0.6–1.3 rad/s peak), so warm starts
/// see realistic changes; the path is periodic over 1000 states.
pub fn moving_states(q0: &DVector<f64>, count: usize) -> Vec<(DVector<f64>, DVector<f64>)> {
    (0..count)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let q = DVector::from_fn(q0.len(), |j, _| {
                let w = std::f64::consts::TAU * (1 + j % 2) as f64;
                q0[j] + 0.1 * (w * t + j as f64).sin()
            });
            let qd = DVector::from_fn(q0.len(), |j, _| {
                let w = std::f64::consts::TAU * (1 + j % 2) as f64;
                0.1 * w * (w * t + j as f64).cos()
            });
            (q, qd)
        })
        .collect()
}
