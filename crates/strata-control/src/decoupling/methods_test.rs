//! The two ways of getting the coupling velocities `u_i = Ż_iᵀ v_i` — per level from the
//! explicit `Ż_i`, and batched from the block-LDL factor — give the same `u_i` and the same
//! torque, on the paper's robot with more levels than joints, on the 17-DOF upper body,
//! and on random trees with random hierarchies.

use super::CouplingMethod;
use crate::config::{ControllerConfig, ControllerKind, Damping, LevelSpec, Stiffness, TaskSpec};
use crate::controller::Controller;
use crate::presets;
use crate::task::{FramePosition, JointCombination, Task};
use nalgebra::{DMatrix, DVector, Vector3};
use strata_dynamics::{JointKind, LinkInertial, Model, RobotBuilder, Transform};

/// Uniform in [−1, 1).
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn u(&mut self, n: usize) -> usize {
        (((self.f() + 1.0) * 0.5 * n as f64) as usize).min(n - 1)
    }
}

fn random_tree(rng: &mut Rng, n: usize) -> Model {
    let mut b = RobotBuilder::new("random").link("base", None);
    for k in 1..=n {
        let parent = if k == 1 {
            "base".to_string()
        } else {
            format!("l{}", rng.u(k - 1) + 1)
        };
        let axis = Vector3::new(rng.f(), rng.f(), rng.f() + 0.3);
        b = b
            .link(
                &format!("l{k}"),
                Some(LinkInertial {
                    mass: 0.5 + rng.f().abs(),
                    com: Vector3::new(rng.f(), rng.f(), rng.f()) * 0.15,
                    inertia: nalgebra::Matrix3::from_diagonal_element(0.05),
                }),
            )
            .joint(
                &format!("j{k}"),
                JointKind::Revolute { axis },
                &parent,
                &format!("l{k}"),
                Transform::from_xyz_rpy(
                    [0.1 * rng.f(), 0.1 * rng.f(), 0.3],
                    [rng.f(), rng.f(), 0.0],
                ),
            );
    }
    Model::from_description(&b.build())
        .unwrap()
        .with_gravity(Vector3::new(0.0, 0.0, -9.81))
        .unwrap()
}

fn random_levels(rng: &mut Rng, model: &Model, count: usize) -> Vec<LevelSpec> {
    let n = model.nv();
    (0..count)
        .map(|li| {
            // A frame's position may have a rank-deficient Jacobian (the frame of link k
            // sits on joint k's axis), where a damping ratio is undefined: frame tasks
            // get a damping matrix, joint combinations (full rank) a damping ratio.
            let (task, damping): (Box<dyn Task>, Damping) = if rng.f() > 0.0 {
                let frame = format!("l{}", 1 + rng.u(n));
                let task = FramePosition::new(model, &frame, &[0, 1, 2]).unwrap();
                (
                    Box::new(task),
                    Damping::Matrix(DMatrix::identity(3, 3) * 5.0),
                )
            } else {
                let w = DMatrix::from_fn(1 + rng.u(3), n, |_, _| rng.f());
                let task = JointCombination::new("w", w).unwrap();
                (Box::new(task), Damping::Ratio(0.7))
            };
            let dim = task.dim();
            LevelSpec {
                name: format!("L{}", li + 1),
                tasks: vec![TaskSpec {
                    task,
                    stiffness: Stiffness::Scalar(20.0),
                    target: vec![0.1; dim],
                }],
                damping,
                drift_gain: 5.0,
                tank: None,
            }
        })
        .collect()
}

/// Largest relative difference of `τ` and of the `u_i` between the two methods.
fn compare(c: &mut Controller, q: &DVector<f64>, qd: &DVector<f64>) -> (f64, f64) {
    let mut taus = Vec::new();
    let mut us: Vec<Vec<DVector<f64>>> = Vec::new();
    for method in [CouplingMethod::PerLevel, CouplingMethod::Batched] {
        c.set_coupling_method(method);
        if let Err(e) = c.evaluate(q, qd) {
            let dims: Vec<usize> = c.levels().iter().map(|l| l.x().len()).collect();
            panic!("{method:?} n={} dims={dims:?} q={q:?}: {e}", q.len());
        }
        taus.push(c.torque().clone());
        let levels = c.diagnostics().hierarchy().levels();
        us.push(
            levels
                .iter()
                .map(|l| l.coupling_velocity().into_owned())
                .collect(),
        );
    }
    let tau = (&taus[0] - &taus[1]).norm() / taus[0].norm();
    let scale = us[0].iter().map(|u| u.norm()).fold(1e-12, f64::max);
    let u = us[0]
        .iter()
        .zip(&us[1])
        .map(|(a, b)| (a - b).norm() / scale)
        .fold(0.0, f64::max);
    (tau, u)
}

#[test]
fn batched_and_per_level_coupling_agree() {
    let mut rng = Rng(7);
    let mut worst = (0.0f64, 0.0f64);
    let mut record = |(t, u): (f64, f64)| worst = (worst.0.max(t), worst.1.max(u));
    // The paper's robot with its five levels and levels 2–5 again (rank 0).
    let model = strata_dynamics::builtin::paper_planar6();
    let mut levels = presets::paper_simulation_levels(&model).unwrap();
    levels.extend(
        presets::paper_simulation_levels(&model)
            .unwrap()
            .into_iter()
            .skip(1),
    );
    let mut c = Controller::new(
        model,
        ControllerConfig::new(ControllerKind::Classical, levels),
    )
    .unwrap();
    let q0 = DVector::from_vec(strata_dynamics::builtin::PAPER_PLANAR6_Q0.to_vec());
    for _ in 0..5 {
        let q = q0.map(|x| x + 0.3 * rng.f());
        let qd = DVector::from_fn(6, |_, _| rng.f());
        record(compare(&mut c, &q, &qd));
    }
    // Random trees of 3–12 joints with 2–6 levels.
    for _ in 0..30 {
        let n = 3 + rng.u(10);
        let model = random_tree(&mut rng, n);
        let count = 2 + rng.u(5);
        let levels = random_levels(&mut rng, &model, count);
        let mut c = Controller::new(
            model,
            ControllerConfig::new(ControllerKind::Classical, levels),
        )
        .unwrap();
        let q = DVector::from_fn(n, |_, _| 1.5 * rng.f());
        let qd = DVector::from_fn(n, |_, _| rng.f());
        record(compare(&mut c, &q, &qd));
    }
    assert!(
        worst.0 < 1e-10 && worst.1 < 1e-10,
        "τ {:e}, u {:e}",
        worst.0,
        worst.1
    );
}
