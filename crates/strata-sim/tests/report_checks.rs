//! The report is generic unless the scenario declares `paper_checks`: a user's scenario
//! gets no section about the paper's results, the embedded ones get theirs.

use strata_control::ControllerKind;
use strata_sim::study::report;
use strata_sim::{run_study, Mode, PaperChecks, Scenario, StudyOptions, EMBEDDED};

/// `paper-sim`'s text with `paper_checks` removed, its own name and description, and a
/// shorter duration.
fn user_copy_of_paper_sim(duration: f64) -> String {
    let text = EMBEDDED
        .iter()
        .find(|(n, _)| *n == "paper-sim")
        .map(|(_, t)| *t)
        .unwrap();
    assert!(text.contains("paper_checks = \"simulation\""));
    text.lines()
        .filter(|l| !l.starts_with("paper_checks"))
        .map(|l| {
            if l.starts_with("duration") {
                format!("duration = {duration}")
            } else if l.starts_with("name") {
                "name = \"my-planar\"".to_string()
            } else if l.starts_with("description") {
                "description = \"a planar robot of my own\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn study_report(sc: &Scenario) -> String {
    let opts = StudyOptions {
        kinds: vec![
            ControllerKind::Classical,
            ControllerKind::LocalTanks,
            ControllerKind::GlobalTank,
        ],
        mode: Mode::Continuous,
        compare_modes: false,
        decoupling: false,
        sampled_rates: Vec::new(),
        threads: 1,
    };
    let st = run_study(sc, &opts, &mut |_, _| {}).unwrap();
    report(&st)
}

#[test]
fn a_user_scenario_gets_the_generic_report_only() {
    let sc = Scenario::from_toml_str(&user_copy_of_paper_sim(0.5), "my-planar.toml", None).unwrap();
    assert_eq!(sc.paper_checks, None);
    let text = study_report(&sc);
    for generic in [
        "## Summary",
        "## Levels",
        "## Convergence",
        "## Figures",
        "## Scenario",
    ] {
        assert!(text.contains(generic), "missing {generic}:\n{text}");
    }
    for paper in [
        "Section V",
        "Table I",
        "paper's",
        "Tank sizing",
        "overshoot less",
    ] {
        assert!(
            !text.contains(paper),
            "'{paper}' in a user scenario's report:\n{text}"
        );
    }
}

#[test]
fn the_declared_paper_checks_are_reported() {
    let text = user_copy_of_paper_sim(0.5).replacen(
        "mode = \"continuous\"",
        "mode = \"continuous\"\npaper_checks = \"simulation\"",
        1,
    );
    let sc = Scenario::from_toml_str(&text, "my-planar.toml", None).unwrap();
    assert_eq!(sc.paper_checks, Some(PaperChecks::Simulation));
    let text = study_report(&sc);
    assert!(text.contains("## The paper's expectations (Section V-A), checked"));
    assert!(text.contains("## Tank sizing"));
    assert!(!text.contains("Section V-B"));
}

#[test]
fn embedded_scenarios_declare_their_checks_and_variants_inherit_them() {
    let checks = |name: &str| Scenario::embedded(name).unwrap().unwrap().paper_checks;
    assert_eq!(checks("paper-sim"), Some(PaperChecks::Simulation));
    for name in [
        "paper-experiment",
        "paper-experiment-push",
        "paper-experiment-wall",
    ] {
        assert_eq!(checks(name), Some(PaperChecks::Experiment), "{name}");
    }
}

#[test]
fn an_unknown_paper_checks_value_is_a_parse_error() {
    let text = user_copy_of_paper_sim(0.5).replacen(
        "mode = \"continuous\"",
        "mode = \"continuous\"\npaper_checks = \"panda\"",
        1,
    );
    let e = Scenario::from_toml_str(&text, "my-planar.toml", None).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("paper_checks") || msg.contains("panda"),
        "{msg}"
    );
    assert!(
        msg.contains("simulation") && msg.contains("experiment"),
        "{msg}"
    );
}

/// Every Markdown table of the report has as many cells in each row as in its header
/// (no stray `|` inside a cell), also the comparison with the other mode.
#[test]
fn report_tables_are_well_formed() {
    let text = EMBEDDED
        .iter()
        .find(|(n, _)| *n == "paper-sim")
        .map(|(_, t)| *t)
        .unwrap()
        .replace("duration = 10.0", "duration = 0.3");
    let sc = Scenario::from_toml_str(&text, "paper-sim.toml", None).unwrap();
    let opts = StudyOptions {
        kinds: vec![ControllerKind::Classical, ControllerKind::LocalTanks],
        mode: Mode::Continuous,
        compare_modes: true,
        decoupling: false,
        sampled_rates: Vec::new(),
        threads: 1,
    };
    let st = run_study(&sc, &opts, &mut |_, _| {}).unwrap();
    let rep = report(&st);
    let mut header_cells: Option<usize> = None;
    let mut tables = 0;
    for line in rep.lines() {
        if !line.starts_with('|') {
            header_cells = None;
            continue;
        }
        let cells = line.matches('|').count();
        match header_cells {
            None => {
                header_cells = Some(cells);
                tables += 1;
            }
            Some(h) => assert_eq!(
                cells, h,
                "row with {cells} pipes under a header of {h}: {line}"
            ),
        }
    }
    assert!(tables >= 3, "{tables} tables in:\n{rep}");
}
