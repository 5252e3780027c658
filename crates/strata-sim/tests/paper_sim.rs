//! The paper's simulation (`paper-sim`, Section V-A: 10 s, 1 kHz) in continuous mode,
//! with the three controllers: energy generation, passivity (total and level-wise),
//! convergence, decoupling of the levels, and sampled-data mode against continuous mode.

use std::sync::OnceLock;
use strata_control::ControllerKind;
use strata_sim::checks::decoupling;
use strata_sim::{integrator_check, simulate, Mode, Run, Scenario};

fn scenario() -> &'static Scenario {
    static S: OnceLock<Scenario> = OnceLock::new();
    S.get_or_init(|| Scenario::embedded("paper-sim").unwrap().unwrap())
}

fn run(kind: ControllerKind, mode: Mode) -> &'static Run {
    static RUNS: OnceLock<Vec<(ControllerKind, Mode, OnceLock<Run>)>> = OnceLock::new();
    let runs = RUNS.get_or_init(|| {
        let mut v = Vec::new();
        for k in [
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ] {
            for m in [Mode::Continuous, Mode::Sampled] {
                v.push((k, m, OnceLock::new()));
            }
        }
        v
    });
    let (_, _, cell) = runs
        .iter()
        .find(|(k, m, _)| *k == kind && *m == mode)
        .unwrap();
    cell.get_or_init(|| simulate(scenario(), kind, mode, &mut |_| {}).unwrap())
}

fn continuous(kind: ControllerKind) -> &'static Run {
    run(kind, Mode::Continuous)
}

#[test]
fn scenario_is_table_one() {
    let sc = scenario();
    assert_eq!(sc.levels.len(), 5);
    assert_eq!(sc.duration, 10.0);
    assert_eq!(sc.control_rate, 1000.0);
    let tanks: Vec<f64> = sc.levels[1..]
        .iter()
        .map(|l| l.tank.unwrap().initial)
        .collect();
    assert_eq!(tanks, vec![0.378, 0.456, 0.063, 0.013]);
    let g = sc.global_tank.unwrap();
    assert!((g.initial - 0.91).abs() < 1e-12 && (g.min - 0.091).abs() < 1e-12);
    // Initial potentials of the paper's Table I setup (see docs/theory.md, robot model).
    let l = continuous(ControllerKind::Classical);
    let v: Vec<f64> = (1..=5)
        .map(|i| l.log.column(&format!("potential_{i}")).unwrap()[0])
        .collect();
    assert!((v[0] - 3.077).abs() < 1e-3 && (v[1] - 1.5125).abs() < 1e-12);
    assert!((v[2] - 0.45).abs() < 1e-12 && (v[3] - 0.25).abs() < 1e-12 && v[4] == 0.0);
}

#[test]
fn log_columns_come_first_in_the_fixed_order() {
    let r = continuous(ControllerKind::LocalTanks);
    let mut want: Vec<String> = ["t", "kinetic", "total", "ext_work", "tank_global"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for i in 1..=5 {
        for c in [
            "kinetic",
            "potential",
            "tank",
            "level",
            "error",
            "deviation",
            "beta",
            "alpha",
            "rank",
        ] {
            want.push(format!("{c}_{i}"));
        }
    }
    for c in ["q", "qd", "tau"] {
        for j in 1..=6 {
            want.push(format!("{c}_{j}"));
        }
    }
    assert_eq!(&r.log.columns()[..want.len()], want.as_slice());
    // The default log rate: 100 Hz (every 10th period of 1 kHz), the last period too.
    assert_eq!(scenario().log_every, 10);
    assert_eq!(r.log.rows(), 1_001);
    // total = kinetic + Σ potentials + Σ tanks (+ global), row by row.
    let row = r.log.row(250);
    let sum: f64 = row[1]
        + row[4]
        + (0..5)
            .map(|i| row[5 + 9 * i + 1] + row[5 + 9 * i + 2])
            .sum::<f64>();
    assert!((row[2] - sum).abs() < 1e-12);
}

#[test]
fn classical_generates_energy() {
    let s = &continuous(ControllerKind::Classical).summary;
    println!(
        "classical: energy generated {:.4e} J, max increase {:.4e} J, intervals {:?}",
        s.energy_generated, s.max_energy_increase, s.active_intervals
    );
    assert!(s.energy_generated > 1e-2, "{}", s.energy_generated);
    assert!(s.max_energy_increase > 1e-2);
    assert!(!s.active_intervals.is_empty());
    // Level energies rise on all subtask levels (paper Fig. 6, left column).
    for l in &s.levels[1..] {
        assert!(l.max_level_energy_increase > 1e-2, "level {}", l.level);
    }
}

#[test]
fn tank_controllers_never_raise_total_energy() {
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        let s = &continuous(kind).summary;
        println!(
            "{}: max increase {:.3e} J, generated {:.3e} J, clamp removed {:.3e} J",
            s.controller, s.max_energy_increase, s.energy_generated, s.clamp_removed
        );
        assert!(
            s.max_energy_increase <= 1e-6,
            "{}: {}",
            s.controller,
            s.max_energy_increase
        );
        assert!(s.active_intervals.is_empty());
        // Clamping after RK4 steps only ever removes energy here.
        assert_eq!(s.clamp_added, 0.0);
    }
}

#[test]
fn local_tanks_keep_every_level_passive() {
    let s = &continuous(ControllerKind::LocalTanks).summary;
    let rises: Vec<f64> = s
        .levels
        .iter()
        .map(|l| l.max_level_energy_increase)
        .collect();
    println!("local tanks, max level-energy rises: {rises:?}");
    // Measured: 0, 5e-10, 3.5e-8, 7e-11, 8.3e-7 J (level 5: RK4 error where its small
    // tank chatters at E_min; 1e-10 J at 2 kHz, 7e-12 J at 4 kHz).
    for (i, r) in rises.iter().enumerate() {
        assert!(*r <= 1e-6, "level {}: S_i rose by {r:.3e} J", i + 1);
    }
    // The global tank does not keep the levels passive (paper Fig. 6, right column).
    let g = &continuous(ControllerKind::GlobalTank).summary;
    assert!(g.levels[1..]
        .iter()
        .all(|l| l.max_level_energy_increase > 1e-2));
}

#[test]
fn all_controllers_converge_on_levels_one_to_four() {
    // Measured final errors (10 s): classical 2e-12, 1.1e-5, 2.1e-7, 2.2e-4;
    // local 1e-9, 6.7e-11, 9.1e-10, 3.8e-4; global 2e-12, 9.3e-6, 1.9e-7, 2.2e-4.
    let bounds = [1e-7, 1e-4, 1e-5, 2e-3];
    let initial = [0.5, 0.5, 0.1, 0.09];
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let r = continuous(kind);
        for i in 0..4 {
            let e = r.summary.levels[i].final_error;
            let e0 = r.log.column(&format!("error_{}", i + 1)).unwrap()[0];
            assert!(
                e0 > initial[i],
                "{} level {}: e0 {e0}",
                r.summary.controller,
                i + 1
            );
            assert!(
                e < bounds[i],
                "{} level {}: {e:.3e}",
                r.summary.controller,
                i + 1
            );
        }
        // m_kin never falls to the bound: the level-5 spring never engages.
        let m = r.log.column("x_5_1").unwrap();
        assert!(m.iter().all(|&x| x > 1.4), "{}", r.summary.controller);
    }
}

#[test]
fn lower_levels_do_not_disturb_higher_ones() {
    // Task accelerations of levels 1..k at the states of the full run are those of the
    // hierarchy cut after level k (exact decoupling: round-off).
    for kind in [ControllerKind::Classical, ControllerKind::LocalTanks] {
        let full = continuous(kind);
        let checks = decoupling(scenario(), full, &[1, 2, 3, 4], false, &mut |_| {}).unwrap();
        for c in checks {
            let d = c.max_accel_rel_diff.unwrap();
            println!(
                "{} levels 1–{}: accel rel diff {d:.2e}",
                c.controller, c.kept
            );
            assert!(d < 1e-9, "{} levels 1–{}: {d:.3e}", c.controller, c.kept);
        }
    }
}

#[test]
fn sampled_mode_stays_close_to_continuous() {
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let c = continuous(kind);
        let s = run(kind, Mode::Sampled);
        let mut worst: f64 = 0.0;
        for j in 1..=6 {
            let a = c.log.column(&format!("q_{j}")).unwrap();
            let b = s.log.column(&format!("q_{j}")).unwrap();
            for (x, y) in a.iter().zip(&b) {
                worst = worst.max((x - y).abs());
            }
        }
        println!(
            "{}: sampled vs continuous max |Δq| {worst:.3e}, sampled max energy increase {:.3e} J",
            c.summary.controller, s.summary.max_energy_increase
        );
        // Measured: |Δq| ≈ 1e-2; sampling costs ≈ 1.4e-4 J for the tank controllers.
        assert!(worst < 5e-2, "{worst}");
        if kind != ControllerKind::Classical {
            assert!(s.summary.max_energy_increase < 1e-3);
        }
        for i in 0..4 {
            assert!(s.summary.levels[i].final_error < 2e-3);
        }
    }
}

#[test]
fn integrator_conserves_energy_of_the_unforced_robot() {
    let ic = integrator_check(scenario(), 5.0, 10.0).unwrap();
    println!("{ic:?}");
    assert!(ic.max_rel_error < 1e-6, "{ic:?}");
}

/// paper-sim for 3 s with a push on the TCP and a set-point step: the tank controllers
/// stay passive with respect to the port (τ_ext, q̇): S(t) − S(0) ≤ ∫ q̇ᵀτ_ext dt.
#[test]
fn passive_with_external_forces_and_setpoint_changes() {
    let text = strata_sim::EMBEDDED[0]
        .1
        .replace("duration = 10.0", "duration = 3.0")
        .replace(
            "controllers = [\"classical\", \"local\", \"global\"]",
            "controllers = [\"local\", \"global\"]",
        )
        + r#"
[[external]]
start = 0.5
end = 0.9
ramp = 0.05
frame = "tcp"
force = [3.0, -2.0, 0.0]

[[external]]
start = 1.2
end = 1.4
joint_torques = { joint3 = 0.5 }

[[setpoints]]
time = 1.5
level = 2
target = [1.0]
"#;
    let sc = Scenario::from_toml_str(&text, "push", None).unwrap();
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        let r = simulate(&sc, kind, Mode::Continuous, &mut |_| {}).unwrap();
        let s = &r.summary;
        println!(
            "{}: ext_work {:.4} J, setpoint_work {:.4} J, max increase {:.3e} J",
            s.controller, s.ext_work, s.setpoint_work, s.max_energy_increase
        );
        assert!(s.ext_work.abs() > 1e-3, "the push did work");
        assert!(
            s.setpoint_work.abs() > 1e-3,
            "the set-point step changed the potential"
        );
        assert!(s.max_energy_increase <= 1e-6, "{}", s.max_energy_increase);
    }
}
