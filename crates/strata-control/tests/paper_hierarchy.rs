//! Decoupling identities and closed-loop behaviour on the paper's planar robot with the
//! five levels of Table I (scenario A).

use nalgebra::{DMatrix, DVector};
use strata_control::*;
use strata_dynamics::{builtin, Data};

mod common;

fn controller(kind: ControllerKind) -> Controller {
    common::planar_controller(kind)
}

fn rel(a: f64, scale: f64) -> f64 {
    a.abs() / scale.max(1e-300)
}

#[test]
fn manipulability_at_q0_is_table_value() {
    let mut c = controller(ControllerKind::Classical);
    let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    c.evaluate(&q, &DVector::zeros(6)).unwrap();
    let l = c.levels();
    assert!((l[0].x()[0] - 1.34).abs() < 1e-12 && (l[0].x()[1] - 2.29).abs() < 1e-12);
    assert!((l[1].x()[0] - 0.65).abs() < 1e-12);
    assert!((l[4].x()[0] - 1.89).abs() < 5e-3, "m_kin = {}", l[4].x()[0]);
    let v: Vec<f64> = l.iter().map(|l| l.potential()).collect();
    assert!((v[0] - 3.077).abs() < 1e-3 && (v[1] - 1.5125).abs() < 1e-12);
    assert!((v[2] - 0.45).abs() < 1e-12 && (v[3] - 0.25).abs() < 1e-12 && v[4] == 0.0);
}

#[test]
fn decoupling_identities_at_random_states() {
    let mut c = controller(ControllerKind::Classical);
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut worst = [0.0f64; 5];
    for _ in 0..40 {
        let q = DVector::from_fn(6, |i, _| builtin::PAPER_PLANAR6_Q0[i] + 0.5 * rnd());
        let qd = DVector::from_fn(6, |_, _| rnd());
        c.evaluate(&q, &qd).unwrap();
        let h = c.diagnostics().hierarchy();
        let m = &c.diagnostics().dynamics().mass_matrix;
        let mnorm = m.norm();
        let lv = h.levels();
        let ranks: Vec<usize> = lv.iter().map(|l| l.rank()).collect();
        assert_eq!(ranks, vec![2, 1, 1, 1, 1]);
        assert!(h.residual().is_none());
        // J_j Z_iᵀ = 0 for j < i and Z_i M Z_jᵀ = 0 for i ≠ j.
        let js: Vec<DMatrix<f64>> = {
            let model = c.model().clone();
            let mut data = Data::new(&model);
            strata_dynamics::update_kinematics(&model, &mut data, &q, &qd).unwrap();
            let mut jac = nalgebra::Matrix6xX::zeros(6);
            let tcp = model.frame_index("tcp").unwrap();
            strata_dynamics::frame_jacobian(
                &model,
                &data,
                tcp,
                strata_dynamics::ReferenceFrame::LocalWorldAligned,
                &mut jac,
            )
            .unwrap();
            let j1 = jac.rows(0, 2).into_owned();
            let j2 = DMatrix::from_row_slice(1, 6, &[0.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
            let j3 = DMatrix::from_row_slice(1, 6, &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
            let j4 = DMatrix::from_row_slice(1, 6, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
            vec![j1, j2, j3, j4]
        };
        for i in 0..5 {
            let zi = lv[i].z().into_owned();
            for (j, jj) in js.iter().enumerate().take(i) {
                let r = (jj * zi.transpose()).norm() / (jj.norm() * zi.norm());
                worst[0] = worst[0].max(r);
                let _ = j;
            }
            for lj in lv.iter().take(i) {
                let zj = lj.z().into_owned();
                let r = (&zi * m * zj.transpose()).norm() / (zi.norm() * zj.norm() * mnorm);
                worst[1] = worst[1].max(r);
            }
        }
        // q̇ = Σ Z_jᵀ v_j and q̇ᵀ τ_μ = 0.
        let mut qsum = DVector::zeros(6);
        for l in lv {
            qsum += l.z().transpose() * l.v();
        }
        worst[2] = worst[2].max((qsum - &qd).norm() / qd.norm());
        let tmu = h.tau_mu();
        let cq = &c.diagnostics().dynamics().coriolis_matrix * &qd;
        worst[3] = worst[3].max(rel(qd.dot(tmu), qd.norm() * (tmu.norm() + cq.norm())));
        // Kinetic energy splits into the level energies.
        let ek: f64 = c.levels().iter().map(|l| l.kinetic()).sum();
        let e = 0.5 * qd.dot(&(m * &qd));
        worst[4] = worst[4].max(rel(ek - e, e));
    }
    println!(
        "JZ {:.1e}  ZMZ {:.1e}  qd {:.1e}  qd·tau_mu {:.1e}  kinetic {:.1e}",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
    assert!(
        worst[0] < 1e-12
            && worst[1] < 1e-12
            && worst[2] < 1e-10
            && worst[3] < 1e-12
            && worst[4] < 1e-10,
        "{worst:?}"
    );
}

/// RK4 plant, controller at 1 kHz (zero-order hold), 10 s from rest.
fn simulate(kind: ControllerKind) -> (Controller, Vec<f64>, f64, f64) {
    let mut c = controller(kind);
    let model = c.model().clone();
    let mut data = Data::new(&model);
    let mut q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    let mut qd = DVector::zeros(6);
    let h = 1e-3;
    let mut totals = Vec::new();
    let mut min_tank = f64::INFINITY;
    let mut max_tank_excess = f64::NEG_INFINITY;
    let acc = |data: &mut Data, q: &DVector<f64>, qd: &DVector<f64>, tau: &DVector<f64>| {
        strata_dynamics::update_kinematics(&model, data, q, qd).unwrap();
        strata_dynamics::forward_dynamics(&model, data, tau).unwrap();
        data.qdd.clone()
    };
    for _ in 0..10_000 {
        // Energies of one consistent state (before the controller state advances).
        c.evaluate(&q, &qd).unwrap();
        let lv = c.levels();
        let total: f64 = lv.iter().map(|l| l.level_energy()).sum::<f64>()
            + c.report().global_tank().map_or(0.0, |t| t.energy);
        totals.push(total);
        for l in lv.iter().skip(1) {
            min_tank = min_tank.min(l.tank());
            max_tank_excess = max_tank_excess.max(l.tank() - 0.5);
        }
        let tau = c.step(&q, &qd).unwrap().clone();
        let k1v = acc(&mut data, &q, &qd, &tau);
        let k1q = qd.clone();
        let k2q = &qd + &k1v * (h / 2.0);
        let k2v = acc(&mut data, &(&q + &k1q * (h / 2.0)), &k2q, &tau);
        let k3q = &qd + &k2v * (h / 2.0);
        let k3v = acc(&mut data, &(&q + &k2q * (h / 2.0)), &k3q, &tau);
        let k4q = &qd + &k3v * h;
        let k4v = acc(&mut data, &(&q + &k3q * h), &k4q, &tau);
        q += (&k1q + &k2q * 2.0 + &k3q * 2.0 + &k4q) * (h / 6.0);
        qd += (&k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (h / 6.0);
    }
    (c, totals, min_tank, max_tank_excess)
}

fn max_rise(t: &[f64]) -> f64 {
    let mut lo = f64::INFINITY;
    let mut best: f64 = 0.0;
    for &x in t {
        lo = lo.min(x);
        best = best.max(x - lo);
    }
    best
}

#[test]
fn classical_generates_energy_tanks_do_not() {
    let (c, tc, _, _) = simulate(ControllerKind::Classical);
    let (l, tl, lmin, _) = simulate(ControllerKind::LocalTanks);
    let (g, tg, _, _) = simulate(ControllerKind::GlobalTank);
    let (rc, rl, rg) = (max_rise(&tc), max_rise(&tl), max_rise(&tg));
    println!("max energy rise: classical {rc:.4e} J, local {rl:.3e} J, global {rg:.3e} J; min local tank {lmin:.4}");
    for (name, ctrl) in [("classical", &c), ("local", &l), ("global", &g)] {
        let e: Vec<f64> = ctrl.levels().iter().map(|l| l.error()).collect();
        let es: Vec<String> = e.iter().map(|x| format!("{x:.2e}")).collect();
        println!("{name}: final errors {}", es.join(" "));
        assert!(e[0] < 1e-3 && e[1] < 1e-2, "{name} {e:?}");
    }
    assert!(rc > 1e-2, "classical rise {rc}");
    // Sampled-data loop (controller at 1 kHz, explicit Euler on x̂ and E, ZOH torque):
    // measured rises 1.4e-4 J for both tank laws against 0.46 J of the classical law.
    // The 1e-6 J bound of the idealized continuous-time system is the simulator's
    // continuous-mode test; this residue is the cost of sampling.
    assert!(rl < 5e-4 && rg < 5e-4, "{rl} {rg}");
    assert!(lmin >= 0.0);
}
