//! A run that blows up says so — "diverged at t = …" with its likely causes — instead of
//! the numerical fault it ends in, and a study names the run that failed.

use strata_control::ControllerKind;
use strata_sim::{run_study, simulate, Mode, Scenario, StudyOptions, EMBEDDED};

/// `paper-sim`'s text with `edits` (line prefix → replacement line) applied.
fn paper_sim_with(edits: &[(&str, &str)]) -> Scenario {
    let text = EMBEDDED
        .iter()
        .find(|(n, _)| *n == "paper-sim")
        .map(|(_, t)| *t)
        .unwrap();
    let mut done = vec![false; edits.len()];
    let edited: Vec<String> = text
        .lines()
        .map(|l| {
            for (i, (prefix, new)) in edits.iter().enumerate() {
                if !done[i] && l.starts_with(prefix) {
                    done[i] = true;
                    return new.to_string();
                }
            }
            l.to_string()
        })
        .collect();
    assert!(done.iter().all(|d| *d), "an edit found no line: {edits:?}");
    Scenario::from_toml_str(&edited.join("\n"), "edited.toml", None).unwrap()
}

fn assert_diverged(msg: &str) {
    assert!(msg.contains("diverged at t = "), "{msg}");
    assert!(msg.contains("Likely causes"), "{msg}");
}

/// A level-1 set-point far out of reach: under the classical law the kinetic energy runs
/// away within 0.2 s.
#[test]
fn an_unreachable_target_is_reported_as_divergence() {
    let sc = paper_sim_with(&[
        ("duration", "duration = 0.5"),
        ("target = [1.60, 1.80]", "target = [10.0, 10.0]"),
    ]);
    let err = simulate(
        &sc,
        ControllerKind::Classical,
        Mode::Continuous,
        &mut |_| {},
    )
    .unwrap_err();
    let msg = err.to_string();
    assert_diverged(&msg);
    assert!(!msg.starts_with("t = "), "{msg}");
    // The tank laws do not run away: their clutches open. With the switches located the
    // local tanks generate nothing here.
    for kind in [ControllerKind::LocalTanks, ControllerKind::GlobalTank] {
        let run = simulate(&sc, kind, Mode::Continuous, &mut |_| {}).unwrap();
        assert!(run.summary.refined_steps > 0, "{kind:?}");
        if kind == ControllerKind::LocalTanks {
            assert!(
                run.summary.max_energy_increase <= 1e-6,
                "{}",
                run.summary.max_energy_increase
            );
        }
    }
}

/// Sampled at 20 Hz the paper's gains are unstable: the run ends in a failing mass
/// matrix, reported as the divergence it is.
#[test]
fn a_too_slow_control_rate_is_reported_as_divergence() {
    let sc = paper_sim_with(&[
        ("duration", "duration = 1.0"),
        ("control = 1000.0", "control = 20.0"),
        ("substeps", "substeps = 50"),
    ]);
    let err = simulate(&sc, ControllerKind::Classical, Mode::Sampled, &mut |_| {}).unwrap_err();
    assert_diverged(&err.to_string());
}

/// A study's error names the controller, mode and rate of the run that failed.
#[test]
fn a_failed_study_names_the_run() {
    let sc = paper_sim_with(&[
        ("duration", "duration = 0.5"),
        ("target = [1.60, 1.80]", "target = [10.0, 10.0]"),
    ]);
    let opts = StudyOptions {
        kinds: vec![ControllerKind::Classical],
        mode: Mode::Continuous,
        compare_modes: false,
        decoupling: false,
        sampled_rates: Vec::new(),
        threads: 1,
    };
    let msg = run_study(&sc, &opts, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("controller classical, continuous mode at 1000 Hz: diverged at t = "),
        "{msg}"
    );
}

/// One controller diverging does not discard the others: the study keeps the runs that
/// finished and lists the failure.
#[test]
fn a_study_keeps_the_runs_that_finished() {
    // The paper's robot from the stretched, singular configuration.
    let sc = paper_sim_with(&[
        ("duration", "duration = 0.5"),
        ("q = ", "q = [0.4, 0.0, 0.0, 0.0, 0.0, 0.0]"),
    ]);
    let opts = StudyOptions {
        kinds: vec![ControllerKind::Classical, ControllerKind::LocalTanks],
        mode: Mode::Continuous,
        compare_modes: false,
        decoupling: false,
        sampled_rates: Vec::new(),
        threads: 1,
    };
    let st = run_study(&sc, &opts, &mut |_, _| {}).unwrap();
    let kinds: Vec<ControllerKind> = st.runs.iter().map(|r| r.kind).collect();
    assert_eq!(kinds, vec![ControllerKind::LocalTanks]);
    assert_eq!(st.failures.len(), 1);
    let msg = st.failures[0].to_string();
    assert!(
        msg.starts_with("controller classical, continuous mode at 1000 Hz: diverged at t = "),
        "{msg}"
    );
    assert!(strata_sim::study::report(&st).contains("Runs that failed"));
}
