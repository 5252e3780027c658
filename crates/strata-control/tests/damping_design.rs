//! The modal damping design tracks the exact design along a fast motion: one warm Jacobi
//! sweep per step (bounded cost) against a design converged to the tolerance at every
//! step, on the 17-DOF upper body (levels of dimension 12, 3 and 17, ζ = 0.7). D stays
//! positive definite at every step whatever the residual.

use nalgebra::DMatrix;
use strata_control::ControllerKind;
use strata_linalg::eigen::{damping_from_ratio, GeneralizedEigenWorkspace};

mod common;

#[test]
fn tracked_modal_damping_stays_close_to_the_exact_design() {
    let (mut c, q0) = common::icub_controller(ControllerKind::LocalTanks);
    // 0.6–1.3 rad/s on every joint: faster than the paper's experiment.
    let states = common::moving_states(&q0, 400);
    let mut worst = [0.0_f64; 3];
    let mut worst_residual = 0.0_f64;
    let mut ws = GeneralizedEigenWorkspace::new(17);
    for (step, (q, qd)) in states.iter().enumerate() {
        c.step(q, qd).unwrap();
        for (li, (lvl, hl)) in c
            .levels()
            .iter()
            .zip(c.diagnostics().hierarchy().levels())
            .enumerate()
        {
            let phi = hl.task_inverse_inertia().expect("ratio damping needs Φ");
            let lambda = phi.clone().try_inverse().unwrap();
            let m = phi.nrows();
            let mut exact = DMatrix::zeros(m, m);
            damping_from_ratio(lvl.design_stiffness(), &lambda, 0.7, &mut exact, &mut ws).unwrap();
            let err = (&lvl.damping() - &exact).norm() / exact.norm();
            // The first step is a cold, fully converged design.
            if step == 0 {
                assert!(err < 1e-9, "level {} cold design: {err}", li + 1);
            }
            worst[li] = worst[li].max(err);
            worst_residual = worst_residual.max(lvl.damping_design_residual());
            assert!(
                lvl.damping().cholesky().is_some(),
                "D must stay positive definite"
            );
        }
    }
    println!(
        "largest relative deviation from the exact modal design per level: {:.1e} {:.1e} {:.1e}; \
         largest relative off-diagonal left {:.1e}",
        worst[0], worst[1], worst[2], worst_residual
    );
    // Measured: 4.8e-5, 1.7e-7, 2.5e-6 (the 12-dim level has nearly equal modes of the
    // two hands, which a single sweep mixes least accurately; D barely depends on that).
    for w in worst {
        assert!(w < 2e-4, "{worst:?}");
    }
}
