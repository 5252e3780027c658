//! `J̇` is not evaluated on a level that took the remaining-space basis (the decoupling
//! never reads it there). The torques must be exactly those of a controller that
//! evaluates every `J̇`, also when that prediction fails: when a higher level loses rank,
//! the last level needs a projected basis, and so its `J̇`, after all. The
//! manipulability task's `J`-only evaluation must give the full evaluation's `x` and `J`.

use nalgebra::{DMatrix, DVector};
use strata_control::*;
use strata_dynamics::{builtin, Data};

mod common;

#[test]
fn skipped_rates_give_the_same_torques() {
    let q0 = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    // All links straight up: level 1 loses a rank, so level 5 (m = 1) no longer fills
    // the remaining space and takes a projected basis.
    let singular = DVector::from_column_slice(&[0.4, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut states = common::moving_states(&q0, 40);
    for k in [5, 6, 20, 31] {
        states[k].0 = singular.clone();
    }
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let mut lean = common::planar_controller(kind);
        let mut full = common::planar_controller(kind);
        full.set_full_diagnostics(true);
        let mut bases = Vec::new();
        for (q, qd) in &states {
            let a = lean.evaluate(q, qd).unwrap().clone();
            let b = full.evaluate(q, qd).unwrap().clone();
            assert_eq!(a, b, "{kind:?}: torques differ at q = {q}");
            let last = &lean.diagnostics().hierarchy().levels()[4];
            assert_eq!(
                last.basis(),
                full.diagnostics().hierarchy().levels()[4].basis()
            );
            bases.push(last.basis());
        }
        // Both kinds occur, and a projected basis right after a remaining one (the step
        // that had skipped J̇ and had to evaluate it).
        assert!(bases.contains(&BasisKind::Remaining), "{kind:?}: {bases:?}");
        assert_eq!(bases[5], BasisKind::Projected, "{kind:?}: {bases:?}");
        assert_eq!(bases[4], BasisKind::Remaining, "{kind:?}: {bases:?}");
        // With every J̇ evaluated, the accessor holds the task's J̇ on every level.
        let last = full.diagnostics().hierarchy().levels()[4]
            .jacobian_dot()
            .clone_owned();
        assert!(last.iter().any(|&v| v != 0.0));
    }
}

#[test]
fn manipulability_jacobian_alone_equals_the_full_evaluation() {
    let model = builtin::paper_planar6();
    let mut data = Data::new(&model);
    let q0 = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    let n = model.nv();
    for (q, qd) in common::moving_states(&q0, 25).iter().step_by(3) {
        strata_dynamics::update_kinematics(&model, &mut data, q, qd).unwrap();
        for rows in [&[0usize, 1, 5][..], &[0, 1], &[1, 5], &[5]] {
            let mut task = Manipulability::new(&model, "tcp", rows).unwrap();
            let (mut x, mut j, mut jd) = ([0.0], DMatrix::zeros(1, n), DMatrix::zeros(1, n));
            task.evaluate(&model, &data, &mut x, j.rows_mut(0, 1), jd.rows_mut(0, 1))
                .unwrap();
            let (mut x2, mut j2) = ([0.0], DMatrix::from_element(1, n, 3.0));
            let mut untouched = DMatrix::from_element(1, n, 7.0);
            task.evaluate_jacobian(
                &model,
                &data,
                &mut x2,
                j2.rows_mut(0, 1),
                untouched.rows_mut(0, 1),
            )
            .unwrap();
            assert_eq!(x, x2, "rows {rows:?}");
            assert_eq!(j, j2, "rows {rows:?}");
            assert!(untouched.iter().all(|&v| v == 7.0));
            // (The rotation row alone has a constant measure, sqrt(5): J = J̇ = 0.)
            assert!(rows == [5] || jd.iter().any(|&v| v != 0.0), "rows {rows:?}");
        }
    }
}
