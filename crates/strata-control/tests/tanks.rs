//! Tank logic: the passivity identity (24) per level at every evaluation, the global
//! balance, clutch and valve at their boundaries, E ≥ 0 in discrete time, bad input.

use common::Rng;
use nalgebra::{DMatrix, DVector};
use strata_control::*;
use strata_dynamics::builtin;

mod common;

fn paper(kind: ControllerKind, clutch: Clutch) -> Controller {
    let (model, mut cfg) = common::planar_config(kind);
    cfg.clutch = clutch;
    Controller::new(model, cfg).unwrap()
}

/// Sets x̂ = x + δ and the tank energies, then evaluates at (q, q̇).
fn at_state(c: &mut Controller, q: &DVector<f64>, qd: &DVector<f64>, rng: &mut Rng, tanks: &[f64]) {
    c.evaluate(q, qd).unwrap();
    let mut s = vec![0.0; c.state_len()];
    c.write_state(&mut s).unwrap();
    let nx = s.len() - tanks.len();
    for v in s.iter_mut().take(nx) {
        *v += 0.1 * rng.f();
    }
    s[nx..].copy_from_slice(tanks);
    c.read_state(&s).unwrap();
    c.evaluate(q, qd).unwrap();
}

#[test]
fn passivity_identity_24_per_level() {
    // Ṡ_pot,i = ∇V(x̂)ᵀ x̂̇ + Ė_i = −q̇ᵀ τ_i^p − α_i flow_i  (≤ −q̇ᵀ τ_i^p)
    for clutch in [Clutch::Hard, Clutch::Smooth { band: 0.01 }] {
        let mut c = paper(ControllerKind::LocalTanks, clutch);
        let mut rng = Rng(7);
        let mut worst: f64 = 0.0;
        let mut seen = [0usize; 3]; // clutch closed, valve open, normal
        for case in 0..300 {
            let q = DVector::from_fn(6, |i, _| builtin::PAPER_PLANAR6_Q0[i] + 0.6 * rng.f());
            let qd = DVector::from_fn(6, |_, _| 2.0 * rng.f());
            // Tank energies across the range, including exactly E_min, E_max and 0.
            let maxes = [0.378, 0.456, 0.063, 0.013];
            let mins = [0.038, 0.046, 0.006, 0.001];
            let tanks: Vec<f64> = (0..4)
                .map(|i| match case % 4 {
                    0 => mins[i],
                    1 => maxes[i],
                    2 => 0.0,
                    _ => mins[i] + (maxes[i] - mins[i]) * (rng.f() + 1.0) / 2.0,
                })
                .collect();
            at_state(&mut c, &q, &qd, &mut rng, &tanks);
            for l in c.levels().iter().skip(1) {
                let s_pot_dot = l.grad().dot(l.x_hat_dot()) + l.tank_rate();
                let port = -qd.dot(l.tau_p());
                let rhs = port - l.alpha() * l.flow();
                // Each side is a sum of products whose rounding is relative to the
                // magnitudes multiplied, not to the (possibly cancelling) result:
                // |q̇|·|τ_p| for the port, |∇V|·|x̂̇| for the potential rate.
                let scale = qd.norm() * l.tau_p().norm()
                    + l.flow().abs()
                    + l.grad().norm() * l.x_hat_dot().norm()
                    + 1e-9;
                worst = worst.max((s_pot_dot - rhs).abs() / scale);
                assert!(
                    s_pot_dot <= port + 1e-10 * scale,
                    "(24) inequality violated"
                );
                assert!(l.alpha() == 0.0 || l.flow() > 0.0);
                if l.beta() == 0.0 {
                    seen[0] += 1;
                }
                if l.alpha() == 1.0 {
                    seen[1] += 1;
                }
                if l.beta() == 1.0 && l.alpha() == 0.0 {
                    seen[2] += 1;
                }
            }
        }
        println!("{clutch:?}: largest residual of (24) {worst:.1e}; closed clutch {}, open valve {}, normal {}", seen[0], seen[1], seen[2]);
        assert!(worst < 1e-12, "{worst}");
        assert!(seen.iter().all(|&s| s > 20), "{seen:?}");
    }
}

#[test]
fn global_tank_balance_28() {
    // Σ_i≥2 (∇V_iᵀ x̂̇_i) + Ė_g = −Σ q̇ᵀ τ_i^p − α_g Σ flow_i
    let mut c = paper(ControllerKind::GlobalTank, Clutch::Hard);
    let mut rng = Rng(9);
    let mut worst: f64 = 0.0;
    for case in 0..200 {
        let q = DVector::from_fn(6, |i, _| builtin::PAPER_PLANAR6_Q0[i] + 0.6 * rng.f());
        let qd = DVector::from_fn(6, |_, _| 2.0 * rng.f());
        let e = match case % 3 {
            0 => 0.091,
            1 => 0.910,
            _ => 0.5,
        };
        at_state(&mut c, &q, &qd, &mut rng, &[e]);
        let g = c.report().global_tank().unwrap();
        let (rate, alpha, beta) = (g.rate, g.alpha, g.beta);
        let lhs: f64 = c
            .levels()
            .iter()
            .skip(1)
            .map(|l| l.grad().dot(l.x_hat_dot()))
            .sum::<f64>()
            + rate;
        let port: f64 = c.levels().iter().skip(1).map(|l| -qd.dot(l.tau_p())).sum();
        let flow: f64 = c.levels().iter().skip(1).map(|l| l.flow()).sum();
        worst = worst.max((lhs - (port - alpha * flow)).abs() / (port.abs() + flow.abs() + 1e-9));
        if case % 3 == 0 {
            assert_eq!(beta, 0.0, "clutch must be closed at E = E_min");
        }
        if case % 3 == 1 {
            assert_eq!(alpha, if flow > 0.0 { 1.0 } else { 0.0 });
        }
        assert!(c.levels().iter().skip(1).all(|l| l.beta() == beta));
    }
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn clutch_and_valve_boundaries() {
    let c = Clutch::Hard;
    let p = TankParams {
        initial: 0.5,
        max: 1.0,
        min: 0.2,
    };
    assert_eq!(c.value(0.2, &p), 0.0, "E = E_min: closed");
    assert_eq!(c.value(0.0, &p), 0.0, "E = 0: closed");
    assert_eq!(c.value(0.2 + 1e-12, &p), 1.0);
    assert_eq!(c.value(1.0, &p), 1.0, "E = E_max: engaged");
    let s = Clutch::Smooth { band: 0.1 };
    assert_eq!(s.value(0.2, &p), 0.0);
    assert!((s.value(0.25, &p) - 0.5).abs() < 1e-12);
    assert_eq!(s.value(0.3, &p), 1.0);
    let (a, b) = (s.value(0.2 + 1e-6, &p), s.value(0.3 - 1e-6, &p));
    assert!(
        a > 0.0 && a < 1e-9 && b < 1.0 && b > 1.0 - 1e-9,
        "C¹ at both ends"
    );
}

#[test]
fn tank_never_negative_in_discrete_time_even_with_slow_control() {
    // A control period of 50 ms: the explicit β bound keeps E ≥ 0 anyway.
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        let mut c = paper(kind, Clutch::Hard);
        c.set_period(0.05).unwrap();
        let mut rng = Rng(11);
        for _ in 0..400 {
            let q = DVector::from_fn(6, |i, _| builtin::PAPER_PLANAR6_Q0[i] + 0.6 * rng.f());
            let qd = DVector::from_fn(6, |_, _| 5.0 * rng.f());
            c.step(&q, &qd).unwrap();
            for (l, max) in c.levels().iter().skip(1).zip([0.378, 0.456, 0.063, 0.013]) {
                if kind == ControllerKind::LocalTanks {
                    assert!(l.tank() >= 0.0 && l.tank() <= max + 1e-15, "{}", l.tank());
                }
            }
            assert!(
                c.report().global_tank().map_or(0.0, |t| t.energy) >= 0.0
                    && c.report().global_tank().map_or(0.0, |t| t.energy) <= 0.910 + 1e-15
            );
        }
    }
}

#[test]
fn bad_input_is_an_error_not_nan() {
    let mut c = paper(ControllerKind::LocalTanks, Clutch::Hard);
    let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    let mut bad = q.clone();
    bad[2] = f64::NAN;
    assert!(matches!(
        c.step(&bad, &DVector::zeros(6)),
        Err(ControlError::NonFinite { .. })
    ));
    assert!(matches!(
        c.step(&q, &DVector::zeros(5)),
        Err(ControlError::Dimension { .. })
    ));
    bad[2] = f64::INFINITY;
    assert!(c.evaluate(&q, &bad).is_err());
    assert!(c
        .step(&q, &DVector::zeros(6))
        .unwrap()
        .iter()
        .all(|t| t.is_finite()));
}

#[test]
fn invalid_gains_and_tanks_are_rejected() {
    let model = builtin::paper_planar6();
    let build = |edit: &dyn Fn(&mut Vec<LevelSpec>, &mut ControllerConfig)| {
        let mut levels = presets::paper_simulation_levels(&model).unwrap();
        let mut cfg = ControllerConfig::new(ControllerKind::LocalTanks, Vec::new());
        edit(&mut levels, &mut cfg);
        cfg.levels = levels;
        Controller::new(model.clone(), cfg)
    };
    let err = |r: Result<Controller>| r.err().map(|e| e.to_string()).unwrap_or_default();
    let e = err(build(&|l, _| {
        l[0].damping = Damping::Matrix(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.0, 1.0]))
    }));
    assert!(e.contains("symmetric"), "{e}");
    let e = err(build(&|l, _| {
        l[0].damping = Damping::Matrix(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]))
    }));
    assert!(e.contains("positive definite"), "{e}");
    let e = err(build(&|l, _| {
        l[1].tasks[0].stiffness = Stiffness::Scalar(-1.0)
    }));
    assert!(e.contains("positive"), "{e}");
    let e = err(build(&|l, _| {
        l[2].tank = Some(TankParams {
            initial: 0.1,
            max: 0.1,
            min: 0.2,
        })
    }));
    assert!(e.contains("E_min"), "{e}");
    let e = err(build(&|l, _| l[2].tank = None));
    assert!(e.contains("tank"), "{e}");
    let e = err(build(&|l, _| l[0].tasks[0].target = vec![1.0]));
    assert!(e.contains("dimension"), "{e}");
    let e = err(build(&|_, c| c.period = 0.0));
    assert!(e.contains("period"), "{e}");
}

/// A robot of the repository's `robots/` directory, with the given joints locked at 0.
fn urdf_robot(rel: &str, locks: &[&str]) -> strata_dynamics::Model {
    let path = format!("{}/../../robots/{rel}", env!("CARGO_MANIFEST_DIR"));
    let locks: Vec<(String, f64)> = locks.iter().map(|j| (j.to_string(), 0.0)).collect();
    strata_dynamics::Model::from_urdf_file_with_locks(&path, &locks).unwrap()
}

/// Largest relative errors of the manipulability's gradient `J` and of `J̇` against
/// central differences, at 30 random states around `q0`.
fn manipulability_fd_errors(
    model: &strata_dynamics::Model,
    frame: &str,
    rows: &[usize],
    q0: &DVector<f64>,
    seed: u64,
) -> [f64; 2] {
    let n = model.nv();
    let mut task = Manipulability::new(model, frame, rows).unwrap();
    let mut data = strata_dynamics::Data::new(model);
    let mut rng = Rng(seed);
    let mut eval = |q: &DVector<f64>, qd: &DVector<f64>| {
        strata_dynamics::update_kinematics(model, &mut data, q, qd).unwrap();
        let (mut j, mut jd) = (DMatrix::zeros(1, n), DMatrix::zeros(1, n));
        let mut x = [0.0];
        task.evaluate(
            model,
            &data,
            &mut x,
            j.columns_mut(0, n),
            jd.columns_mut(0, n),
        )
        .unwrap();
        (x[0], j, jd)
    };
    let mut worst = [0.0f64; 2];
    for _ in 0..30 {
        let q = DVector::from_fn(n, |i, _| q0[i] + 0.7 * rng.f());
        let qd = DVector::from_fn(n, |_, _| rng.f());
        let (_, j, jd) = eval(&q, &qd);
        let h = 1e-6;
        for k in 0..n {
            let mut e = DVector::zeros(n);
            e[k] = h;
            let fd = (eval(&(&q + &e), &qd).0 - eval(&(&q - &e), &qd).0) / (2.0 * h);
            worst[0] = worst[0].max((fd - j[(0, k)]).abs() / j.norm());
        }
        let jp = eval(&(&q + &qd * h), &qd).1;
        let jm = eval(&(&q - &qd * h), &qd).1;
        worst[1] = worst[1].max(((jp - jm) / (2.0 * h) - jd.clone()).norm() / jd.norm().max(1e-9));
    }
    worst
}

#[test]
fn manipulability_gradient_and_its_derivative_match_finite_differences() {
    let planar = builtin::paper_planar6();
    let fingers = ["panda_finger_joint1", "panda_finger_joint2"];
    let panda = urdf_robot("third_party/panda/panda.urdf", &fingers);
    let tree = urdf_robot("tree8/tree8.urdf", &[]);
    let bent = |m: &strata_dynamics::Model| DVector::from_fn(m.nv(), |i, _| 0.3 + 0.2 * i as f64);
    // The paper's planar rows; a 3-D arm with the translational rows (3 × 3 adjugate) and
    // all six (the general Cholesky path); a branch of a tree, with rows of mixed kinds.
    type Case<'a> = (
        &'a str,
        &'a strata_dynamics::Model,
        &'a str,
        &'a [usize],
        DVector<f64>,
    );
    let cases: [Case; 5] = [
        (
            "planar tcp (x, y, θ)",
            &planar,
            "tcp",
            &[0, 1, 5],
            DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0),
        ),
        (
            "panda hand (x, y, z)",
            &panda,
            "panda_hand_tcp",
            &[0, 1, 2],
            bent(&panda),
        ),
        (
            "panda hand, all rows",
            &panda,
            "panda_hand",
            &[0, 1, 2, 3, 4, 5],
            bent(&panda),
        ),
        (
            "tree8 left tip (y, ωx)",
            &tree,
            "left_tip",
            &[1, 3],
            bent(&tree),
        ),
        (
            "tree8 right tip (x, z, ωz)",
            &tree,
            "right_tip",
            &[0, 2, 5],
            bent(&tree),
        ),
    ];
    for (i, (label, model, frame, rows, q0)) in cases.iter().enumerate() {
        let worst = manipulability_fd_errors(model, frame, rows, q0, 3 + i as u64);
        println!(
            "manipulability, {label}: gradient vs FD {:.1e}, J̇ vs FD {:.1e}",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1e-7 && worst[1] < 1e-6, "{label}: {worst:?}");
    }
}

#[test]
fn gains_change_between_steps_with_validation() {
    let mut c = paper(ControllerKind::LocalTanks, Clutch::Hard);
    let q = DVector::from_column_slice(&builtin::PAPER_PLANAR6_Q0);
    c.step(&q, &DVector::zeros(6)).unwrap();
    let v_before = c.levels()[2].potential();
    c.set_stiffness(2, 0, &Stiffness::Scalar(80.0)).unwrap();
    c.step(&q, &DVector::zeros(6)).unwrap();
    assert!((c.levels()[2].potential() - 2.0 * v_before).abs() < 1e-9 * v_before.max(1.0));
    assert!(c.set_stiffness(2, 0, &Stiffness::Scalar(-1.0)).is_err());
    assert!(c
        .set_stiffness(2, 0, &Stiffness::Matrix(DMatrix::from_element(2, 2, 1.0)))
        .is_err());
    c.set_damping(0, &Damping::Ratio(0.7)).unwrap();
    c.step(&q, &DVector::zeros(6)).unwrap();
    let d = &c.levels()[0].damping();
    assert!(d[(0, 0)] > 0.0 && (d - d.transpose()).norm() < 1e-9);
    assert!(c
        .set_damping(1, &Damping::Matrix(DMatrix::from_element(1, 1, -2.0)))
        .is_err());
    c.set_target(1, 0, &[1.0]).unwrap();
    assert!(c.set_target(1, 0, &[1.0, 2.0]).is_err());
}

/// The position task's `J` and `J̇` are the chosen linear rows of the dynamics crate's
/// local-world-aligned frame Jacobian and its derivative (which the Pinocchio
/// cross-check covers), on a 3-D arm and a branched tree at random moving states.
#[test]
fn position_task_rows_match_the_frame_jacobian() {
    let panda = urdf_robot(
        "third_party/panda/panda.urdf",
        &["panda_finger_joint1", "panda_finger_joint2"],
    );
    let tree = urdf_robot("tree8/tree8.urdf", &[]);
    let mut rng = Rng(21);
    for (model, frame, axes) in [
        (&panda, "panda_hand_tcp", &[0usize, 1, 2][..]),
        (&panda, "panda_link4", &[2, 0][..]),
        (&tree, "left_tip", &[1][..]),
        (&tree, "right_tip", &[0, 2][..]),
    ] {
        let n = model.nv();
        let f = model.frame_index(frame).unwrap();
        let mut task = FramePosition::new(model, frame, axes).unwrap();
        let mut data = strata_dynamics::Data::new(model);
        let mut full = nalgebra::Matrix6xX::zeros(n);
        for _ in 0..20 {
            let q = DVector::from_fn(n, |_, _| 1.5 * rng.f());
            let qd = DVector::from_fn(n, |_, _| rng.f());
            strata_dynamics::update_kinematics(model, &mut data, &q, &qd).unwrap();
            let m = axes.len();
            let (mut j, mut jd) = (
                DMatrix::from_element(m, n, 7.0),
                DMatrix::from_element(m, n, 7.0),
            );
            let mut x = vec![0.0; m];
            task.evaluate(
                model,
                &data,
                &mut x,
                j.columns_mut(0, n),
                jd.columns_mut(0, n),
            )
            .unwrap();
            let p = strata_dynamics::frame_placement(model, &data, f).translation;
            let lwa = strata_dynamics::ReferenceFrame::LocalWorldAligned;
            strata_dynamics::frame_jacobian(model, &data, f, lwa, &mut full).unwrap();
            for (r, &a) in axes.iter().enumerate() {
                assert_eq!(x[r], p[a]);
                assert!((j.row(r) - full.row(a)).norm() < 1e-12, "{frame} J row {a}");
            }
            strata_dynamics::frame_jacobian_dot(model, &data, f, lwa, &mut full).unwrap();
            for (r, &a) in axes.iter().enumerate() {
                assert!(
                    (jd.row(r) - full.row(a)).norm() < 1e-12,
                    "{frame} J̇ row {a}"
                );
            }
        }
    }
}
