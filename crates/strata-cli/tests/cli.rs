//! The `strata` command as a user runs it: listing, a short run with its file contract
//! (the `log.csv` columns and `summary.json` keys of `docs/scenario-format.md`,
//! Outputs), and bad input as a clear error.

use std::path::PathBuf;
use std::process::Command;

fn strata() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strata"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("strata-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn scenarios_lists_the_embedded_ones() {
    let out = strata().arg("scenarios").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "paper-sim",
        "paper-experiment",
        "paper-experiment-push",
        "paper-experiment-wall",
    ] {
        assert!(text.contains(name), "{name} missing from:\n{text}");
    }
}

#[test]
fn a_short_run_writes_the_log_and_summary_contract() {
    let dir = scratch("run");
    let scenario = dir.join("short.toml");
    std::fs::write(&scenario, "extends = \"paper-sim\"\nduration = 0.05\n").unwrap();
    let out_dir = dir.join("out");
    let out = strata()
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--controller",
            "local",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(out_dir.join("local/log.csv")).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    // The full column order is tested on the simulator's log (strata-sim's
    // `log_columns_come_first_in_the_fixed_order`); here: the file the command writes
    // carries it (first columns, and the joint block after the 9 × 5 level columns).
    assert_eq!(
        &header[..5],
        &["t", "kinetic", "total", "ext_work", "tank_global"]
    );
    assert_eq!(header[5 + 9 * 5], "q_1");
    assert_eq!(header[5 + 9 * 5 + 3 * 6 - 1], "tau_6");
    // By default a row every 10 ms (0, 10, …, 50 ms), all numbers finite.
    let rows: Vec<&str> = log.lines().skip(1).collect();
    assert_eq!(rows.len(), 6);
    for fig in [
        "energies",
        "errors",
        "level_energies",
        "level_potentials",
        "deviations",
    ] {
        assert!(out_dir.join(format!("{fig}.png")).exists(), "{fig}.png");
        assert!(out_dir.join(format!("{fig}.svg")).exists(), "{fig}.svg");
    }
    for row in &rows {
        assert_eq!(row.split(',').count(), header.len());
        assert!(
            row.split(',')
                .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)),
            "{row}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("local/summary.json")).unwrap())
            .unwrap();
    for key in [
        "energy_generated",
        "max_energy_increase",
        "active_intervals",
        "wall_time_s",
    ] {
        assert!(
            summary.get(key).is_some(),
            "summary.json lacks {key}: {summary}"
        );
    }
    let levels = summary["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 5);
    for level in levels {
        for key in [
            "max_level_energy",
            "max_level_energy_increase",
            "final_error",
        ] {
            assert!(level.get(key).is_some(), "a level lacks {key}: {level}");
        }
    }
    assert!(summary["max_energy_increase"].as_f64().unwrap() <= 1e-6);
    // `--full-log`: one row per control period (0, 1 ms, …, 50 ms).
    let out = strata()
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--controller",
            "local",
            "--full-log",
            "-q",
        ])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(out_dir.join("local/log.csv")).unwrap();
    assert_eq!(log.lines().count(), 1 + 51);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mimic_joints_in_strata_dynamics() {
    let panda = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/third_party/panda/panda.urdf"
    );
    let out = strata()
        .args(["dynamics", "--urdf", panda, "--list-joints"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let joints = String::from_utf8_lossy(&out.stdout);
    assert_eq!(joints.lines().count(), 8, "{joints}");
    assert!(!joints.contains("panda_finger_joint2"), "{joints}");
    let out = strata()
        .args([
            "dynamics",
            "--urdf",
            panda,
            "--lock",
            "panda_finger_joint2=0",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("(--lock panda_finger_joint1=VALUE)"), "{err}");
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = scratch("bad");
    let missing = strata()
        .args(["run", dir.join("no-such-file.toml").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!missing.status.success());
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(err.contains("no-such-file"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let scenario = dir.join("bad.toml");
    std::fs::write(&scenario, "extends = \"paper-sim\"\nduration = -1.0\n").unwrap();
    let bad = strata()
        .args(["run", scenario.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("duration"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    // An unknown frame lists the robot's frames.
    let frame = strata()
        .args(["dynamics", "--frame", "nonexistent"])
        .output()
        .unwrap();
    assert!(!frame.status.success());
    let err = String::from_utf8_lossy(&frame.stderr);
    assert!(
        err.contains("unknown frame 'nonexistent' (frames: base,") && err.contains("tcp"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
