//! The passivity campaign in the tests: 200 random robots and hierarchies (seeds 1–200;
//! `strata campaign --cases 10000` runs the same generator on more), each with the three
//! laws in continuous mode and sampled at 1 kHz, 200 Hz and 50 Hz. The tank laws must
//! generate no more than 1e-6 J (the audit's largest rise, `max_energy_increase`) and, in
//! sampled mode, keep the discrete port inequality at every sample: no port deficit and
//! no per-sample excess recomputed from the log above 1e-9 J. A diverged tank-law run
//! breaks the bound too. The classical law runs for comparison and must show the
//! generation the tank laws prevent.

use strata_sim::campaign::{
    generate, load_case, run_campaign, CaseMode, ErrorKind, LAWS, MODES, PORT_BOUND,
};

/// Cases in the test (seeds `1..=CASES`).
const CASES: usize = 200;

#[test]
fn tank_laws_stay_passive_on_random_robots_and_hierarchies() {
    let start = std::time::Instant::now();
    let (tally, outcomes) = run_campaign(1, CASES, 0, &|_, _| {});
    println!(
        "{CASES} cases in {:.1} s\n\n{}",
        start.elapsed().as_secs_f64(),
        tally.table()
    );
    assert_eq!(outcomes.len(), CASES);
    // The generator makes cases that load, and runs that finish: otherwise the bounds
    // below would be checked on almost nothing.
    assert!(
        tally.loaded >= CASES * 9 / 10,
        "only {} of {CASES} cases loaded: {:?}",
        tally.loaded,
        tally.errors
    );
    let run_errors: usize = tally
        .errors
        .iter()
        .filter(|(k, _)| k.name().starts_with("run"))
        .map(|(_, v)| v)
        .sum();
    let runs = tally.loaded * LAWS.len() * MODES.len();
    assert!(
        run_errors * 10 <= runs,
        "{run_errors} of {runs} runs failed"
    );
    // The measurements see generation where there is some: the classical law generates
    // energy on these hierarchies, and sampling it breaks the port inequality.
    let classical = |mode| &tally.cells[&(0, mode)];
    assert!(classical(CaseMode::Continuous).energy.value > 1e-3);
    assert!(classical(CaseMode::Sampled(50)).margin.value > 1e-3);
    let broken = tally.broken_runs();
    assert!(
        broken.is_empty(),
        "the tank laws broke a bound in {} runs (energy ≤ 1e-6 J, port ≤ {PORT_BOUND:.0e} J):\n{}",
        broken.len(),
        broken.join("\n")
    );
}

/// The generator is a function of the seed, and 200 seeds cover what the campaign is
/// for: chains and trees of 3–20 joints, 1–5 levels, more task dimensions than joints,
/// dependent tasks, singular starts, pushes, walls and set-point steps.
#[test]
fn generated_cases_are_reproducible_and_varied() {
    let a = generate(42);
    let b = generate(42);
    assert_eq!(a.urdf, b.urdf);
    assert_eq!(a.scenario, b.scenario);
    assert_ne!(generate(43).scenario, a.scenario);
    let cases: Vec<_> = (1..=CASES as u64).map(generate).collect();
    let count = |f: &dyn Fn(&strata_sim::campaign::Traits) -> bool| {
        cases.iter().filter(|c| f(&c.traits)).count()
    };
    let joints: Vec<usize> = cases.iter().map(|c| c.traits.joints).collect();
    assert_eq!(joints.iter().min(), Some(&3));
    assert!(joints.iter().any(|&n| n >= 18), "{joints:?}");
    assert!(joints.iter().all(|&n| n <= 20));
    for l in 1..=5 {
        assert!(count(&|t| t.hierarchy.levels == l) > 10, "levels {l}");
    }
    assert!(count(&|t| t.tree) > 40);
    assert!(count(&|t| !t.tree) > 40);
    assert!(count(&|t| t.overdetermined()) > 40);
    assert!(count(&|t| t.hierarchy.dependent) > 20);
    assert!(count(&|t| t.singular_start) > 10);
    assert!(count(&|t| t.hierarchy.pushes > 0) > 20);
    assert!(count(&|t| t.hierarchy.walls > 0) > 10);
    assert!(count(&|t| t.hierarchy.setpoint_steps > 0) > 20);
    for kind in [
        "kind = \"position\"",
        "kind = \"orientation\"",
        "kind = \"pose\"",
        "kind = \"joints\"",
        "kind = \"joint_sum\"",
        "kind = \"manipulability\"",
        "ratio = ",
        "active = ",
        "kind = \"smooth\"",
        "[global_tank]",
        "type=\"prismatic\"",
        "type=\"continuous\"",
        "type=\"fixed\"",
    ] {
        assert!(
            cases
                .iter()
                .any(|c| c.scenario.contains(kind) || c.urdf.contains(kind)),
            "no case has {kind}"
        );
    }
}

/// A case whose last moving link has no mass is rejected at load time with the loader's
/// message (which names the joint), and counted by kind rather than run.
#[test]
fn load_errors_are_classified() {
    let massless = (1..5000u64)
        .map(generate)
        .find(|c| c.traits.massless_leaf)
        .expect("a seed with a massless moving leaf");
    let err = load_case(&massless).unwrap_err();
    assert!(
        matches!(err.kind, ErrorKind::SingularMassMatrix | ErrorKind::Urdf),
        "{err:?}"
    );
    assert!(err.message.contains("mass"), "{}", err.message);
    let ok = load_case(&generate(1));
    assert!(ok.is_ok(), "{:?}", ok.err());
}
