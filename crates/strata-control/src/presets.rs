//! Ready-made hierarchies of the paper, for examples, benchmarks and tests.

use crate::config::{Damping, LevelSpec, Stiffness, TankParams, TaskSpec};
use crate::error::Result;
use crate::task::{FramePosition, JointCombination, Manipulability};
use nalgebra::DMatrix;
use strata_dynamics::Model;

/// The five levels of the paper's simulation (Section V-A, Table I) for
/// [`strata_dynamics::builtin::paper_planar6`]: TCP x, y; Σq₂…₆; q₂; q₁; and the
/// unilateral manipulability `m_kin > 0.2` of the TCP (rows x, y and the rotation about
/// z of its Jacobian). Local tanks with Table I's E_init = E_max and E_min; K_P = 10.
///
/// ```
/// use strata_control::{presets, Controller, ControllerConfig, ControllerKind};
/// use strata_dynamics::builtin;
/// use nalgebra::DVector;
///
/// let model = builtin::paper_planar6();
/// let levels = presets::paper_simulation_levels(&model).unwrap();
/// let mut config = ControllerConfig::new(ControllerKind::LocalTanks, levels);
/// config.period = 1e-3;
/// let mut controller = Controller::new(model, config).unwrap();
/// let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
/// let tau = controller.step(&q, &DVector::zeros(6)).unwrap();
/// assert!(tau.iter().all(|t| t.is_finite()));
/// assert_eq!(controller.levels().len(), 5);
/// ```
pub fn paper_simulation_levels(model: &Model) -> Result<Vec<LevelSpec>> {
    let tank = |e: f64, emin: f64| {
        Some(TankParams {
            initial: e,
            max: e,
            min: emin,
        })
    };
    let d1 = |d: f64| Damping::Matrix(DMatrix::from_element(1, 1, d));
    let level = |name: &str, task: TaskSpec, damping, tank| LevelSpec {
        name: name.into(),
        tasks: vec![task],
        damping,
        drift_gain: 10.0,
        tank,
    };
    Ok(vec![
        LevelSpec {
            drift_gain: 0.0,
            ..level(
                "TCP x, y",
                TaskSpec {
                    task: Box::new(FramePosition::new(model, "tcp", &[0, 1])?),
                    stiffness: Stiffness::Scalar(20.0),
                    target: vec![1.6, 1.8],
                },
                Damping::Matrix(DMatrix::identity(2, 2) * 8.0),
                None,
            )
        },
        level(
            "sum q2..q6",
            TaskSpec {
                task: Box::new(JointCombination::sum(
                    model,
                    &["joint2", "joint3", "joint4", "joint5", "joint6"],
                )?),
                stiffness: Stiffness::Scalar(10.0),
                target: vec![1.2],
            },
            d1(0.7),
            tank(0.378, 0.038),
        ),
        level(
            "q2",
            TaskSpec {
                task: Box::new(JointCombination::joints(model, &["joint2"])?),
                stiffness: Stiffness::Scalar(40.0),
                target: vec![-0.55],
            },
            d1(0.8),
            tank(0.456, 0.046),
        ),
        level(
            "q1",
            TaskSpec {
                task: Box::new(JointCombination::joints(model, &["joint1"])?),
                stiffness: Stiffness::Scalar(50.0),
                target: vec![0.5],
            },
            d1(3.0),
            tank(0.063, 0.006),
        ),
        level(
            "manipulability",
            TaskSpec {
                task: Box::new(Manipulability::new(model, "tcp", &[0, 1, 5])?),
                stiffness: Stiffness::Unilateral {
                    k: 100.0,
                    bound: 0.2,
                    active_below: true,
                },
                target: vec![0.2],
            },
            d1(2.0),
            tank(0.013, 0.001),
        ),
    ])
}

/// The global tank of the paper's simulation: E_init = E_max = Σ E_init,i = 0.910 J,
/// E_min = Σ E_min,i = 0.091 J.
pub fn paper_simulation_global_tank() -> TankParams {
    TankParams {
        initial: 0.378 + 0.456 + 0.063 + 0.013,
        max: 0.378 + 0.456 + 0.063 + 0.013,
        min: 0.038 + 0.046 + 0.006 + 0.001,
    }
}

/// The three levels of the paper's experiment (Section V-B) for any upper body with two
/// hands and a torso: level 1 both hands' pose (m₁ = 12; 400 N/m, 20 Nm/rad), level 2
/// torso joint impedance (`torso_stiffness`, one value per torso joint: 150 Nm/rad for
/// the vertical axis and 400 Nm/rad for the horizontal ones in the paper), level 3 joint
/// impedance of every joint (torso as level 2, `arm_stiffness` = 50 Nm/rad elsewhere) with
/// reference `q_ref3`; damping ratio 0.7 on every level; tanks (29)–(30), K_P = 5.
///
/// Targets: hands and torso at their values for the configuration `q0`.
pub fn experiment_levels(
    model: &Model,
    hands: [&str; 2],
    torso: &[&str],
    torso_stiffness: &[f64],
    arm_stiffness: f64,
    q0: &nalgebra::DVector<f64>,
    q_ref3: &nalgebra::DVector<f64>,
) -> Result<Vec<LevelSpec>> {
    use crate::error::invalid;
    use crate::task::FrameOrientation;
    if torso.len() != torso_stiffness.len() {
        return Err(invalid("torso stiffness", "one value per torso joint"));
    }
    let mut data = strata_dynamics::Data::new(model);
    strata_dynamics::update_kinematics(
        model,
        &mut data,
        q0,
        &nalgebra::DVector::zeros(model.nv()),
    )?;
    let mut hand_tasks = Vec::new();
    for hand in hands {
        let f = model
            .frame_index(hand)
            .map_err(|e| invalid("hand frame", e.to_string()))?;
        let x = strata_dynamics::frame_placement(model, &data, f);
        hand_tasks.push(TaskSpec {
            task: Box::new(FramePosition::new(model, hand, &[0, 1, 2])?),
            stiffness: Stiffness::Scalar(400.0),
            target: x.translation.iter().copied().collect(),
        });
        let mut r = vec![0.0; 9];
        crate::geometry::write_rot(&x.rotation, &mut r);
        hand_tasks.push(TaskSpec {
            task: Box::new(FrameOrientation::new(model, hand)?),
            stiffness: Stiffness::Scalar(20.0),
            target: r,
        });
    }
    let torso_idx: Vec<usize> = torso
        .iter()
        .map(|j| {
            model
                .joint_index(j)
                .map_err(|e| invalid("torso joint", e.to_string()))
        })
        .collect::<Result<_>>()?;
    let mut k3 = vec![arm_stiffness; model.nv()];
    for (i, &k) in torso_idx.iter().zip(torso_stiffness) {
        k3[*i] = k;
    }
    let tank = |max: f64, min: f64| {
        Some(TankParams {
            initial: 0.0,
            max,
            min,
        })
    };
    Ok(vec![
        LevelSpec {
            name: "hands".into(),
            tasks: hand_tasks,
            damping: Damping::Ratio(0.7),
            drift_gain: 0.0,
            tank: None,
        },
        LevelSpec {
            name: "torso".into(),
            tasks: vec![TaskSpec {
                task: Box::new(JointCombination::joints(model, torso)?),
                stiffness: Stiffness::Matrix(DMatrix::from_diagonal(
                    &nalgebra::DVector::from_column_slice(torso_stiffness),
                )),
                target: torso_idx.iter().map(|&i| q0[i]).collect(),
            }],
            damping: Damping::Ratio(0.7),
            drift_gain: 5.0,
            tank: tank(5.0, 2.0),
        },
        LevelSpec {
            name: "posture".into(),
            tasks: vec![TaskSpec {
                task: Box::new(JointCombination::all_joints(model)),
                stiffness: Stiffness::Matrix(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(
                    k3,
                ))),
                target: q_ref3.iter().copied().collect(),
            }],
            damping: Damping::Ratio(0.7),
            drift_gain: 5.0,
            tank: tank(10.0, 1.0),
        },
    ])
}

/// The global tank of the experiment (31): E_init 0 J, E_max 15 J, E_min 3 J.
pub fn experiment_global_tank() -> TankParams {
    TankParams {
        initial: 0.0,
        max: 15.0,
        min: 3.0,
    }
}
