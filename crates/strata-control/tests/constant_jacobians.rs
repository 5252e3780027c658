//! Tasks with a constant Jacobian (joint tasks) have `J`, `J̇` written once and only
//! their coordinates evaluated afterwards: the torques must be exactly those of the same
//! tasks re-evaluated in full every step, and a task that claims a constant Jacobian
//! without providing its coordinates is a clear error.

use nalgebra::{DMatrix, DMatrixViewMut, DVector};
use strata_control::*;
use strata_dynamics::{builtin, Data, Model};

mod common;

/// A task forwarded to another one, reporting a state-dependent Jacobian (so the
/// controller evaluates it in full every step).
#[derive(Debug)]
struct Reevaluated(Box<dyn Task>);

impl Task for Reevaluated {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        j: DMatrixViewMut<'_, f64>,
        jd: DMatrixViewMut<'_, f64>,
    ) -> strata_control::Result<()> {
        self.0.evaluate(model, data, x, j, jd)
    }
}

/// Claims a constant Jacobian but keeps the default `coordinates`.
#[derive(Debug)]
struct Incomplete(JointCombination);

impl Task for Incomplete {
    fn name(&self) -> &str {
        "incomplete"
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn constant_jacobian(&self) -> bool {
        true
    }
    fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        x: &mut [f64],
        j: DMatrixViewMut<'_, f64>,
        jd: DMatrixViewMut<'_, f64>,
    ) -> strata_control::Result<()> {
        self.0.evaluate(model, data, x, j, jd)
    }
}

#[test]
fn held_constant_jacobians_give_the_same_torques() {
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let (model, cfg) = common::planar_config(kind);
        let constant = cfg
            .levels
            .iter()
            .flat_map(|l| &l.tasks)
            .filter(|t| t.task.constant_jacobian())
            .count();
        // Levels 2–4 of the paper's hierarchy are joint tasks.
        assert_eq!(constant, 3);
        let mut held = Controller::new(model.clone(), cfg).unwrap();
        let (_, mut cfg) = common::planar_config(kind);
        for level in &mut cfg.levels {
            for t in &mut level.tasks {
                let task =
                    std::mem::replace(&mut t.task, Box::new(JointCombination::all_joints(&model)));
                t.task = Box::new(Reevaluated(task));
            }
        }
        let mut full = Controller::new(model, cfg).unwrap();
        let q0 = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
        for (q, qd) in common::moving_states(&q0, 200) {
            let a = held.step(&q, &qd).unwrap().clone();
            let b = full.step(&q, &qd).unwrap();
            assert_eq!(&a, b, "{kind:?}");
        }
    }
}

#[test]
fn a_constant_jacobian_without_coordinates_is_an_error() {
    let (model, mut cfg) = common::planar_config(ControllerKind::Classical);
    let joint = JointCombination::new(
        "q1",
        DMatrix::from_row_slice(1, 6, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    cfg.levels[3].tasks[0].task = Box::new(Incomplete(joint));
    let mut c = Controller::new(model, cfg).unwrap();
    let q0 = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    let qd = DVector::zeros(6);
    // The first step evaluates in full; the second asks for the coordinates alone.
    c.evaluate(&q0, &qd).unwrap();
    let e = c.evaluate(&q0, &qd).unwrap_err().to_string();
    assert!(e.contains("coordinates"), "{e}");
}
