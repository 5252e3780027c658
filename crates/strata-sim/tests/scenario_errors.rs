//! Scenario validation: every mistake is an error that says where and what.

use strata_sim::{Scenario, ScenarioError, EMBEDDED};

fn paper() -> &'static str {
    EMBEDDED.iter().find(|(n, _)| *n == "paper-sim").unwrap().1
}

/// Loads the paper scenario with `from` replaced by `to` and returns the error text.
fn error_of(from: &str, to: &str) -> String {
    let text = paper();
    assert!(
        text.contains(from),
        "test fixture: '{from}' not in paper-sim.toml"
    );
    let text = text.replacen(from, to, 1);
    match Scenario::from_toml_str(&text, "test.toml", None) {
        Ok(_) => panic!("'{to}' should be rejected"),
        Err(e) => e.to_string(),
    }
}

fn expect(from: &str, to: &str, needles: &[&str]) {
    let e = error_of(from, to);
    for n in needles {
        assert!(e.contains(n), "error for '{to}' should mention '{n}':\n{e}");
    }
}

#[test]
fn embedded_scenarios_load() {
    for (name, _) in EMBEDDED {
        let s = Scenario::load(name).unwrap();
        assert_eq!(&s.name, name);
    }
    assert!(matches!(
        Scenario::load("no-such-scenario"),
        Err(ScenarioError::NotFound { ref hint, .. }) if hint.is_empty()
    ));
    // A near miss gets the embedded name it is closest to.
    let msg = Scenario::load("paper-simm").unwrap_err().to_string();
    assert!(msg.contains("did you mean 'paper-sim'?"), "{msg}");
}

#[test]
fn unknown_keys_are_rejected_with_their_location() {
    expect(
        "duration = 10.0",
        "duration = 10.0\ndurationn = 3",
        &["unknown field `durationn`", "line"],
    );
    expect(
        "drift_gain = 10.0",
        "drift_gain = 10.0\ndrift = 1",
        &["unknown field `drift`"],
    );
    expect(
        "substeps = 1",
        "substeps = 1\nrate = 3",
        &["unknown field `rate`"],
    );
    expect(
        "frame = \"tcp\"\naxes",
        "frame = \"tcp\"\naxis = 1\naxes",
        &["unknown field `axis`"],
    );
    expect(
        "tank = { initial = 0.378,",
        "tank = { init = 0.378,",
        &["unknown field `init`"],
    );
}

#[test]
fn wrong_dimensions() {
    expect(
        "target = [1.60, 1.80]",
        "target = [1.60, 1.80, 0.0]",
        &[
            "levels[1].tasks[1].target",
            "has 3 numbers, the task needs 2",
        ],
    );
    expect(
        "q = [0.4, -0.4,",
        "q = [-0.4,",
        &["initial.q", "has 5 entries, the robot has 6 joints"],
    );
    expect(
        "damping = 8.0",
        "damping = [8.0, 8.0, 8.0]",
        &["levels[1].damping", "has 3 entries, the dimension is 2"],
    );
    expect(
        "damping = 8.0",
        "damping = [[8.0, 0.0], [0.0]]",
        &["must be a 2×2 matrix"],
    );
    expect(
        "stiffness = 20.0",
        "stiffness = [[20.0, 1.0], [0.0, 20.0]]",
        &["must be symmetric"],
    );
}

#[test]
fn bad_gains() {
    expect(
        "stiffness = 20.0",
        "stiffness = -20.0",
        &["levels[1].tasks[1].stiffness", "must be positive"],
    );
    expect(
        "damping = 0.7",
        "damping = -0.7",
        &["levels[2].damping", "must be positive"],
    );
    expect(
        "damping = 8.0",
        "damping = [[1.0, 2.0], [2.0, 1.0]]",
        &["positive definite"],
    );
    expect(
        "drift_gain = 10.0",
        "drift_gain = -1.0",
        &["levels[2].drift_gain", "must be ≥ 0"],
    );
    expect(
        "damping = 0.7",
        "damping = { ratio = 0.0 }",
        &["ratio", "must be positive"],
    );
    expect(
        "stiffness = { k = 100.0",
        "stiffness = { k = -1.0",
        &["levels[5].tasks[1].stiffness.k", "must be positive"],
    );
    expect(
        "active = \"below\"",
        "active = \"under\"",
        &["must be \"below\" or \"above\""],
    );
    expect(
        "stiffness = 20.0",
        "stiffness = \"stiff\"",
        &["a number, an array of numbers"],
    );
}

#[test]
fn unknown_names() {
    expect(
        "frame = \"tcp\"\naxes",
        "frame = \"hand\"\naxes",
        &["levels[1].tasks[1].frame", "unknown frame 'hand'", "tcp"],
    );
    expect(
        "joints = [\"joint2\"]",
        "joints = [\"elbow\"]",
        &[
            "levels[3].tasks[1].joints",
            "unknown joint 'elbow'",
            "joint1",
        ],
    );
    expect(
        "axes = [\"x\", \"y\"]",
        "axes = [\"x\", \"w\"]",
        &["unknown axis 'w'"],
    );
    expect(
        "rows = [\"x\", \"y\", \"rz\"]",
        "rows = [\"x\", \"y\", \"yaw\"]",
        &["unknown row 'yaw'"],
    );
    expect(
        "builtin = \"paper-planar6\"",
        "builtin = \"ur5\"",
        &["unknown built-in robot 'ur5'"],
    );
    expect(
        "controllers = [\"classical\", \"local\", \"global\"]",
        "controllers = [\"classical\", \"passive\"]",
        &["controllers[2]", "unknown controller 'passive'"],
    );
    expect(
        "kind = \"joints\"",
        "kind = \"joint\"",
        &["unknown variant `joint`"],
    );
    expect(
        "mode = \"continuous\"",
        "mode = \"discrete\"",
        &["unknown variant `discrete`"],
    );
}

#[test]
fn bad_tanks() {
    expect(
        "tank = { initial = 0.378, max = 0.378, min = 0.038 }",
        "tank = { initial = 0.378, max = 0.378, min = 0.5 }",
        &["levels[2].tank", "E_min = 0.5 must be below E_max = 0.378"],
    );
    expect(
        "tank = { initial = 0.378, max = 0.378, min = 0.038 }",
        "tank = { initial = 0.5, max = 0.378, min = 0.038 }",
        &["E_init = 0.5 must be in [0, E_max"],
    );
    expect(
        "tank = { initial = 0.378, max = 0.378, min = 0.038 }",
        "tank = { initial = 0.378, max = 0.378, min = -0.1 }",
        &["must be ≥ 0"],
    );
    expect(
        "min = 0.091",
        "min = 1.0",
        &["global_tank", "must be below E_max"],
    );
    expect(
        "tank = { initial = 0.378, max = 0.378, min = 0.038 }\n",
        "\n",
        &["levels[2].tank", "the local-tank controller needs a tank"],
    );
    expect(
        "damping = 8.0",
        "damping = 8.0\ntank = { max = 1.0, min = 0.1 }",
        &["levels[1].tank", "level 1"],
    );
}

#[test]
fn bad_times_and_rates() {
    expect(
        "duration = 10.0",
        "duration = -1.0",
        &["duration", "positive"],
    );
    expect("control = 1000.0", "control = 0.0", &["rates.control"]);
    expect("substeps = 1", "substeps = 0", &["rates.substeps"]);
    expect(
        "kind = \"hard\"",
        "kind = \"smooth\"",
        &["clutch.band", "positive band"],
    );
}

#[test]
fn bad_schedules() {
    let with = |extra: &str| format!("{}\n{extra}", paper());
    let err = |extra: &str| {
        Scenario::from_toml_str(&with(extra), "t.toml", None)
            .unwrap_err()
            .to_string()
    };
    let e = err("[[setpoints]]\ntime = 1.0\nlevel = 7\ntarget = [0.0]\n");
    assert!(
        e.contains("setpoints[1].level") && e.contains("1..=5"),
        "{e}"
    );
    let e = err("[[setpoints]]\ntime = 1.0\nlevel = 1\ntarget = [0.0]\n");
    assert!(
        e.contains("setpoints[1].target") && e.contains("needs 2"),
        "{e}"
    );
    let e = err("[[setpoints]]\ntime = 1.0\nlevel = 5\ntarget = [0.3]\n");
    assert!(e.contains("unilateral"), "{e}");
    let e = err("[[external]]\nstart = 1.0\nend = 0.5\nframe = \"tcp\"\nforce = [1.0, 0.0, 0.0]\n");
    assert!(
        e.contains("external[1]") && e.contains("start < end"),
        "{e}"
    );
    let e =
        err("[[external]]\nstart = 0.0\nend = 0.5\nframe = \"wrist\"\nforce = [1.0, 0.0, 0.0]\n");
    assert!(e.contains("unknown frame 'wrist'"), "{e}");
    let e = err("[[external]]\nstart = 0.0\nend = 0.5\njoint_torques = [1.0, 2.0]\n");
    assert!(e.contains("has 2 entries, the robot has 6 joints"), "{e}");
    let e = err("[[external]]\nstart = 0.0\nend = 0.5\njoint_torques = { knee = 1.0 }\n");
    assert!(e.contains("unknown joint 'knee'"), "{e}");
    // And a valid schedule loads.
    let ok = with(
        "[[setpoints]]\ntime = 1.0\nlevel = 1\ntarget = [1.5, 1.9]\n\
         [[external]]\nstart = 0.0\nend = 0.5\nramp = 0.1\nframe = \"tcp\"\nforce = [1.0, 0.0, 0.0]\n",
    );
    let s = Scenario::from_toml_str(&ok, "t.toml", None).unwrap();
    assert_eq!(s.setpoints.len(), 1);
    assert!((s.external[0].factor(0.05) - 0.5).abs() < 1e-12);
}

#[test]
fn every_task_kind_builds_on_a_urdf_robot() {
    // The planar robot as a URDF, with pose, orientation, joints "all" and position
    // tasks; targets omitted hold the initial values.
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/planar6/planar6.urdf"
    );
    if !std::path::Path::new(urdf).exists() {
        eprintln!("skipping: {urdf} not found");
        return;
    }
    let text = format!(
        r#"
duration = 0.05
controllers = ["classical", "local"]
[robot]
urdf = "{urdf}"
gravity = [0.0, -9.81, 0.0]
[initial]
q = [0.4, -0.4, 0.68, 0.32, 0.34, -0.3]
[[levels]]
damping = {{ ratio = 0.7 }}
[[levels.tasks]]
kind = "pose"
frame = "tcp"
stiffness = [100.0, 100.0, 100.0]
rotational_stiffness = 5.0
[[levels]]
damping = 1.0
tank = {{ max = 1.0, min = 0.1 }}
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 10.0
"#
    );
    let sc = Scenario::from_toml_str(&text, "urdf.toml", None).unwrap();
    assert_eq!(sc.levels[0].tasks.len(), 2);
    assert_eq!(sc.levels[0].dim(), 6);
    for &k in &sc.controllers {
        let r = strata_sim::simulate(&sc, k, strata_sim::Mode::Continuous, &mut |_| {}).unwrap();
        assert!(
            r.summary.levels[0].final_error < 1e-2,
            "{:?}",
            r.summary.levels[0]
        );
    }
}

#[test]
fn the_documented_example_is_valid() {
    let doc = include_str!("../../../docs/scenario-format.md");
    let start = doc.find("## A complete example").expect("section");
    let rest = &doc[start..];
    let a = rest.find("```toml\n").expect("block") + "```toml\n".len();
    let b = a + rest[a..].find("```").expect("end of block");
    let sc = Scenario::from_toml_str(&rest[a..b], "docs example", None).unwrap();
    assert_eq!(sc.name, "push");
    assert_eq!(sc.levels.len(), 2);
    assert_eq!(sc.external.len(), 1);
    assert!(sc.residual_damping > 0.0);
}

#[test]
fn bad_walls() {
    let wall = |w: &str| {
        let text = format!(
            "{}\n[[external]]\nstart = 0.0\nend = 1.0\nframe = \"tcp\"\n{w}\n",
            paper()
        );
        match Scenario::from_toml_str(&text, "test.toml", None) {
            Ok(_) => panic!("'{w}' should be rejected"),
            Err(e) => e.to_string(),
        }
    };
    let e = wall("wall = { point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 0.0], stiffness = 1e4 }");
    assert!(e.contains("external[1].wall.normal"), "{e}");
    let e = wall("wall = { point = [0.0, 0.0], normal = [1.0, 0.0, 0.0], stiffness = 1e4 }");
    assert!(e.contains("external[1].wall.point"), "{e}");
    let e = wall("wall = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0], stiffness = -1.0 }");
    assert!(e.contains("external[1].wall.stiffness"), "{e}");
    let e = wall("wall = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0], stiffness = 1e4, damping = -2.0 }");
    assert!(e.contains("external[1].wall.damping"), "{e}");
    let e = wall("force = [1.0, 0.0, 0.0]\nwall = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0], stiffness = 1e4 }");
    assert!(e.contains("takes no `force`"), "{e}");
    // A valid wall loads.
    let text = format!(
        "{}\n[[external]]\nstart = 0.0\nend = 1.0\nframe = \"tcp\"\nwall = {{ point = [2.0, 0.0, 0.0], normal = [-1.0, 0.0, 0.0], stiffness = 1e4, damping = 10.0 }}\n",
        paper()
    );
    Scenario::from_toml_str(&text, "test.toml", None).unwrap();
}

#[test]
fn variants_extend_a_scenario_and_bad_bases_are_errors() {
    // A variant replaces top-level keys and merges tables key by key.
    let v = "extends = \"paper-sim\"\nname = \"v\"\nduration = 2.0\n[rates]\nlog_every = 5\n";
    let s = Scenario::from_toml_str(v, "v.toml", None).unwrap();
    let base = Scenario::load("paper-sim").unwrap();
    assert_eq!((s.name.as_str(), s.duration, s.log_every), ("v", 2.0, 5));
    assert_eq!(s.control_rate, base.control_rate);
    assert_eq!(s.levels.len(), base.levels.len());
    // Unknown base, wrong type, unknown key in the variant, a cycle through files.
    let err = |t: &str| {
        Scenario::from_toml_str(t, "v.toml", None)
            .unwrap_err()
            .to_string()
    };
    assert!(err("extends = \"no-such\"\n").contains("neither an embedded scenario"));
    assert!(err("extends = 3\n").contains("extends"));
    assert!(err("extends = \"paper-sim\"\ndurration = 1.0\n").contains("durration"));
    let dir = std::env::temp_dir().join(format!("strata-extends-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("a.toml"), "extends = \"b.toml\"\n").unwrap();
    std::fs::write(dir.join("b.toml"), "extends = \"a.toml\"\n").unwrap();
    let e = Scenario::from_file(&dir.join("a.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cycle"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
