//! The paper's experiment in simulation (`paper-experiment`, Section V-B): the embedded
//! scenario as written, and shortened runs of it.
//!
//! The observations of Section V-B are checked on the whole scenario (12 s, 1 kHz, the
//! three controllers in parallel); the other tests use shortened runs: the first two
//! transients (T1: hands up, T2: torso yaw), 4 s at 500 Hz (RK4 step 2 ms).

// q_home as printed in robots/upper_body17/README.md (7 decimals), not π fractions.
#![allow(clippy::approx_constant)]

use std::sync::OnceLock;
use strata_control::ControllerKind;
use strata_sim::scenario::embedded_base;
use strata_sim::study::experiment_observations;
use strata_sim::{run_study, simulate, Mode, Run, Scenario, StudyOptions, EMBEDDED};

const Q_HOME: [f64; 17] = [
    0.0, 0.0, 0.0, -2.2689280, -1.0471976, 1.9198622, 1.5707963, -1.2217305, -1.0471976, 0.0,
    2.2689280, -1.0471976, -1.9198622, 1.5707963, 1.2217305, -1.0471976, 0.0,
];

fn text() -> &'static str {
    EMBEDDED
        .iter()
        .find(|(n, _)| *n == "paper-experiment")
        .unwrap()
        .1
}

/// The embedded text shortened to `duration` s at 500 Hz, plus `extra` TOML appended.
fn short(duration: f64, extra: &str) -> Scenario {
    let d = format!("duration = {duration:?}");
    let t = text()
        .replace("duration = 12.0", &d)
        .replace("control = 1000.0", "control = 500.0");
    assert!(t.contains(&d) && t.contains("control = 500.0"));
    let t = format!("{t}\n{extra}");
    Scenario::from_toml_str(&t, "paper-experiment (short)", embedded_base().as_deref()).unwrap()
}

fn short_run(kind: ControllerKind) -> &'static Run {
    static SC: OnceLock<Scenario> = OnceLock::new();
    static RUNS: [OnceLock<Run>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let sc = SC.get_or_init(|| short(4.0, ""));
    let i = match kind {
        ControllerKind::Classical => 0,
        ControllerKind::LocalTanks => 1,
        ControllerKind::GlobalTank => 2,
    };
    RUNS[i].get_or_init(|| simulate(sc, kind, Mode::Continuous, &mut |_| {}).unwrap())
}

#[test]
fn scenario_is_section_v_b() {
    let sc = Scenario::embedded("paper-experiment").unwrap().unwrap();
    assert_eq!(sc.model.nv(), 17);
    assert_eq!(sc.robot, "robots/upper_body17/upper_body17.urdf");
    assert_eq!(sc.duration, 12.0);
    assert_eq!(sc.control_rate, 1000.0);
    let dims: Vec<usize> = sc.levels.iter().map(|l| l.dim()).collect();
    assert_eq!(dims, vec![12, 3, 17]);
    for (q, h) in sc.q0.iter().zip(Q_HOME) {
        assert_eq!(*q, h);
    }
    assert!(sc.qd0.iter().all(|v| *v == 0.0));
    let t2 = sc.levels[1].tank.unwrap();
    let t3 = sc.levels[2].tank.unwrap();
    assert_eq!((t2.initial, t2.max, t2.min), (0.0, 5.0, 2.0));
    assert_eq!((t3.initial, t3.max, t3.min), (0.0, 10.0, 1.0));
    let g = sc.global_tank.unwrap();
    assert_eq!((g.initial, g.max, g.min), (0.0, 15.0, 3.0));
    assert_eq!(sc.levels[1].drift_gain, 5.0);
    assert_eq!(sc.levels[2].drift_gain, 5.0);
    // Four transients, levels 1 and 2 only; level 3 constant.
    let mut times: Vec<f64> = sc.setpoints.iter().map(|p| p.time).collect();
    times.dedup();
    assert_eq!(times, vec![0.5, 3.5, 6.5, 9.5]);
    assert!(sc.setpoints.iter().all(|p| p.level < 2));
    assert_eq!(strata_sim::plot::step_windows(&sc).len(), 4);
}

/// The whole embedded scenario: every observation of Section V-B that the report checks
/// holds (`study::experiment_observations`), except the
/// stricter reading of "similar level-2 performance", which the report explains (the
/// level-2 tank starts below E_min). The key numbers are also asserted directly.
#[test]
fn full_scenario_reproduces_the_observations_of_section_v_b() {
    let sc =
        Scenario::from_toml_str(text(), "paper-experiment", embedded_base().as_deref()).unwrap();
    let opts = StudyOptions {
        kinds: vec![
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ],
        mode: Mode::Continuous,
        compare_modes: false,
        decoupling: false,
        sampled_rates: vec![],
        threads: 0,
    };
    let st = run_study(&sc, &opts, &mut |_, _| {}).unwrap();
    let obs = experiment_observations(&st);
    assert!(obs.len() >= 8);
    for o in &obs {
        println!(
            "[{}] {} — {}",
            if o.holds { "yes" } else { "no" },
            o.expectation,
            o.measured
        );
    }
    for o in obs.iter().filter(|o| !o.stricter_reading) {
        assert!(o.holds, "{}: {}", o.expectation, o.measured);
    }
    let run = |k| st.runs.iter().find(|r| r.kind == k).unwrap();
    let (c, l, g) = (
        run(ControllerKind::Classical),
        run(ControllerKind::LocalTanks),
        run(ControllerKind::GlobalTank),
    );
    for r in [l, g] {
        assert!(r.summary.max_energy_increase <= 1e-6);
        assert!(r.summary.levels[1].max_deviation < 0.031);
    }
    assert!(c.summary.max_energy_increase > 1.0);
    assert!(g.summary.levels[2].final_error < l.summary.levels[2].final_error);
}

#[test]
fn tank_controllers_are_passive_and_level_two_deviation_small() {
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        let r = short_run(kind);
        let s = &r.summary;
        println!(
            "{kind:?}: max increase {:.3e} J, max dev L2 {:.4}, L3 {:.4}",
            s.max_energy_increase, s.levels[1].max_deviation, s.levels[2].max_deviation
        );
        assert!(s.max_energy_increase <= 1e-6, "{}", s.max_energy_increase);
        assert!(s.levels[1].max_deviation < 0.031);
        // Level 1 has settled after T2 (hands within 1 mm / 0.01 rad).
        assert!(
            s.levels[0].final_error < 1e-2,
            "{}",
            s.levels[0].final_error
        );
    }
}

#[test]
fn classical_generates_energy_and_loads_level_three() {
    let c = short_run(ControllerKind::Classical);
    let l = short_run(ControllerKind::LocalTanks);
    let s = &c.summary;
    println!(
        "classical: max increase {:.3e} J, intervals {:?}",
        s.max_energy_increase, s.active_intervals
    );
    assert!(s.max_energy_increase > 1e-3);
    assert!(!s.active_intervals.is_empty());
    let rise = |r: &Run| strata_sim::study::col_rise(r, "potential_3");
    assert!(rise(c) > 2.0 * rise(l), "{} vs {}", rise(c), rise(l));
    // Similar level-1 performance.
    let e1c = strata_sim::study::rms(c, "error_1");
    let e1l = strata_sim::study::rms(l, "error_1");
    assert!((e1c - e1l).abs() <= 0.2 * e1c, "{e1c} vs {e1l}");
}

/// `max_t [S(t) − S(0) − ∫₀ᵗ q̇ᵀ τ_ext dt − setpoint work]` over the logged steps: the
/// port-passivity inequality checked at every step.
fn worst_port_excess(r: &Run) -> f64 {
    let col = |c: &str| r.log.column(c).unwrap();
    let (total, ext, sp) = (col("total"), col("ext_work"), col("setpoint_work"));
    let s0 = total[0] - ext[0] - sp[0];
    total
        .iter()
        .zip(&ext)
        .zip(&sp)
        .map(|((s, w), p)| s - w - p - s0)
        .fold(f64::MIN, f64::max)
}

fn embedded(name: &str) -> Scenario {
    Scenario::embedded(name).unwrap().unwrap()
}

/// Embedded `paper-experiment-push`: a push on the left hand (30 N forward and
/// 20 N down over 0.8 s, ramped; 3 s). For both tank controllers
/// `S(t) − S(0) ≤ ∫ q̇ᵀ τ_ext dt` at every logged step; the classical controller
/// generates energy on top of the person's work.
#[test]
fn push_on_a_hand_keeps_tank_controllers_passive() {
    let sc = embedded("paper-experiment-push");
    assert_eq!(sc.external.len(), 1);
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let r = simulate(&sc, kind, Mode::Continuous, &mut |_| {}).unwrap();
        let s = &r.summary;
        let excess = worst_port_excess(&r);
        println!(
            "{kind:?} push: ext_work {:.4} J, max increase {:.3e} J, max S(t)−S(0)−W(t) {excess:.3e} J",
            s.ext_work, s.max_energy_increase
        );
        let pw = r.log.column("power_ext").unwrap();
        assert!(pw.iter().any(|p| p.abs() > 1e-3));
        assert!(s.ext_work.abs() > 1e-3);
        if kind == ControllerKind::Classical {
            assert!(excess > 1.0, "the classical controller generates energy");
        } else {
            assert!(excess <= 1e-6, "{excess}");
            assert!(s.max_energy_increase <= 1e-6, "{}", s.max_energy_increase);
        }
    }
}

/// Embedded `paper-experiment-wall`: a stiff wall (10 kN/m, 50 Ns/m) 4 cm below
/// the left hand's target after T1, so the hand presses against it from ≈ 0.6 s on (3 s).
/// Port passivity up to the integrator's error at the contact's kink: it shrinks with the
/// RK4 step (here 16× for a 4× smaller step), so it is not the controller's.
#[test]
fn stiff_wall_keeps_tank_controllers_passive() {
    let sc = embedded("paper-experiment-wall");
    let mut fine = sc.clone();
    fine.substeps = 4;
    for kind in [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ] {
        let r = simulate(&sc, kind, Mode::Continuous, &mut |_| {}).unwrap();
        let s = &r.summary;
        let excess = worst_port_excess(&r);
        let z = r.log.column("x_1_3").unwrap();
        let zmax = z.iter().copied().fold(f64::MIN, f64::max);
        println!(
            "{kind:?} wall: ext_work {:.4} J, max increase {:.3e} J, max S(t)−S(0)−W(t) {excess:.3e} J, max hand z {zmax:.4} m",
            s.ext_work, s.max_energy_increase
        );
        // In contact: the hand stops a few mm inside the wall, far below its target 0.56 m.
        assert!(zmax > 0.52 && zmax < 0.53, "{zmax}");
        if kind == ControllerKind::Classical {
            assert!(excess > 1.0, "the classical controller generates energy");
            continue;
        }
        // From t = 0 the inequality holds to rounding (measured 8.2e-9 J); over some
        // intervals inside the contact the audit rises by the integrator's error at the
        // kink: 2.9e-6 J with the 1 ms RK4 step, 1.8e-7 J with 0.25 ms.
        assert!(excess <= 1e-6, "{excess}");
        assert!(s.max_energy_increase <= 1e-5, "{}", s.max_energy_increase);
        if kind == ControllerKind::LocalTanks {
            let rf = simulate(&fine, kind, Mode::Continuous, &mut |_| {}).unwrap();
            let mf = rf.summary.max_energy_increase;
            println!("{kind:?} wall, RK4 step 0.25 ms: max increase {mf:.3e} J");
            assert!(
                mf < s.max_energy_increase / 8.0,
                "{mf} vs {}",
                s.max_energy_increase
            );
        }
    }
}
