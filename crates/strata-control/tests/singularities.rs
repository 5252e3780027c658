//! Near and at singular configurations torques stay finite and bounded, and the rank
//! used per level is reported.

use nalgebra::DVector;
use strata_control::*;

mod common;

#[test]
fn torques_stay_bounded_through_a_level1_singularity() {
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let mut c = common::planar_controller(kind);
        let qd = DVector::from_column_slice(&[0.1, 0.3, -0.2, 0.1, 0.2, -0.1]);
        let mut report = Vec::new();
        // All links straight up: the TCP cannot move along y (level 1 loses a rank), and
        // the manipulability of level 5 goes to zero. Sweep through the transition band.
        let eps_list: Vec<f64> = (0..=300)
            .map(|k| {
                if k == 300 {
                    0.0
                } else {
                    10f64.powf(-1.0 - 9.0 * k as f64 / 300.0)
                }
            })
            .collect();
        let mut max_scale_drop: f64 = 1.0;
        for &eps in &eps_list {
            let q = DVector::from_column_slice(&[0.4, eps, 0.0, 0.0, 0.0, 0.0]);
            c.reset();
            let tau = c.evaluate(&q, &qd).unwrap().clone();
            assert!(tau.iter().all(|t| t.is_finite()));
            let ranks: Vec<usize> = c.levels().iter().map(|l| l.rank()).collect();
            report.push((eps, tau.norm(), ranks.clone()));
            max_scale_drop = max_scale_drop.min(c.diagnostics().coupling_scale());
            assert_eq!(
                ranks.iter().sum::<usize>()
                    + c.diagnostics()
                        .hierarchy()
                        .residual()
                        .map_or(0, |r| r.rank()),
                6
            );
        }
        let max = report.iter().map(|r| r.1).fold(0.0, f64::max);
        println!("{kind:?}: max |tau| {max:.3e} over the sweep (regular: {:.3e}); smallest τ_μ scale {max_scale_drop:.2e}", report[0].1);
        // Without the workless τ_μ limit the torque reached 8e5 N·m at ε ≈ 1e-7.
        assert!(
            max < 2.0 * report[0].1,
            "{kind:?}: torque {max} not bounded"
        );
        assert_eq!(report.last().unwrap().2[0], 1, "rank 1 at the singularity");
        assert_eq!(report[0].2[0], 2);
    }
}

/// Level 1's port balance `q̇ᵀτ_1^p = ẋ_1ᵀF_1` (so that `V̇_1 = −q̇ᵀτ_1^p − ẋ_1ᵀD_1ẋ_1`)
/// at every rank: where level 1 drops a row, the row's velocity `w_1 = ẋ_1 − κ_1` is
/// small but not zero, and a torque that left the row's force out would let `V_1`
/// change by `w_1ᵀ∇V_1` without the robot being paid for it.
#[test]
fn level1_power_balance_holds_through_its_rank_change() {
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let mut c = common::planar_controller(kind);
        let qd = DVector::from_column_slice(&[0.1, 0.3, -0.2, 0.1, 0.2, -0.1]);
        let (mut worst, mut w1_dropped): (f64, f64) = (0.0, 0.0);
        for k in 0..=300 {
            let eps = 10f64.powf(-1.0 - 9.0 * k as f64 / 300.0);
            let q = DVector::from_column_slice(&[0.4, eps, 0.0, 0.0, 0.0, 0.0]);
            c.reset();
            c.evaluate(&q, &qd).unwrap();
            let l1 = &c.levels()[0];
            let port = qd.dot(l1.tau_p());
            let task = l1.x_dot().dot(l1.force());
            let scale = qd.norm() * l1.tau_p().norm() + l1.x_dot().norm() * l1.force().norm();
            worst = worst.max((port - task).abs() / scale);
            if l1.rank() == 1 {
                w1_dropped = w1_dropped.max(l1.w().norm() * l1.force().norm() / scale);
            }
        }
        println!("{kind:?}: worst |q̇ᵀτ_1 − ẋ_1ᵀF_1| / scale {worst:.1e}; largest w_1ᵀF_1 share where a row is dropped {w1_dropped:.1e}");
        // The sweep reaches states where the dropped row still moves (the check has teeth).
        assert!(w1_dropped > 1e-9, "{kind:?}: {w1_dropped:.1e}");
        assert!(worst < 1e-13, "{kind:?}: {worst:.1e}");
    }
}
