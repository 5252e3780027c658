//! Scenarios that cannot run well are rejected when they are loaded, with a message that
//! says where and what to do; scenarios that are fine are not.

use std::path::PathBuf;
use strata_sim::Scenario;

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

fn load(text: &str, base: &str) -> Result<Scenario, String> {
    Scenario::from_toml_str(text, "test.toml", Some(&robots().join(base)))
        .map_err(|e| e.to_string())
}

const TREE8_JOINTS: &str = r#"
duration = 0.2
[robot]
urdf = "tree8.urdf"
gravity = [0.0, 0.0, 0.0]
[global_tank]
initial = 1.0
max = 1.0
min = 0.1
[[levels]]
damping = 1.0
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 10.0
target = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
"#;

/// Nine joints take nine numbers as a target, not a rotation matrix.
#[test]
fn a_nine_joint_target_is_a_joint_target() {
    let sc = load(TREE8_JOINTS, "tree8").unwrap();
    assert_eq!(sc.model.nv(), 9);
}

/// A joint that moves no mass (the iCub's `neck_yaw`) makes M(q0) singular: the error
/// names it and says how to lock it.
#[test]
fn a_singular_mass_matrix_names_the_joint() {
    let text = r#"
duration = 0.1
[robot]
urdf = "icub.urdf"
[global_tank]
initial = 1.0
max = 1.0
min = 0.1
[[levels]]
damping = 1.0
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 10.0
"#;
    let msg = load(text, "third_party/icub").unwrap_err();
    assert!(
        msg.contains("mass matrix at the initial configuration is singular"),
        "{msg}"
    );
    assert!(
        msg.contains("'neck_yaw'") && msg.contains("locks = { neck_yaw = 0.0 }"),
        "{msg}"
    );
}

/// A damping ratio on a level whose Jacobian is zero at q0 (a frame on the root).
#[test]
fn a_damping_ratio_on_a_singular_task_is_rejected_at_load_time() {
    let text = r#"
duration = 0.2
[robot]
urdf = "tree8.urdf"
locks = { lockme = 0.3 }
[global_tank]
initial = 1.0
max = 1.0
min = 0.1
[[levels]]
damping = { ratio = 0.7 }
[[levels.tasks]]
kind = "position"
frame = "trunk"
stiffness = 100.0
"#;
    let msg = load(text, "tree8").unwrap_err();
    assert!(
        msg.contains("at the initial state: level 1: a damping ratio"),
        "{msg}"
    );
    assert!(msg.contains("give the level a damping matrix"), "{msg}");
}

/// Tanks that hold nothing, or so much that rounding hides generated energy.
#[test]
fn tanks_of_zero_or_huge_capacity_are_rejected() {
    let with = |tank: &str| {
        TREE8_JOINTS.replace(
            "[global_tank]\ninitial = 1.0\nmax = 1.0\nmin = 0.1",
            &format!("[global_tank]\n{tank}"),
        )
    };
    let zero = load(&with("initial = 0.0\nmax = 0.0\nmin = 0.0"), "tree8").unwrap_err();
    assert!(
        zero.contains("global_tank") && zero.contains("E_max = 0 holds no energy"),
        "{zero}"
    );
    let full = load(&with("initial = 1.0\nmax = 1.0\nmin = 1.0"), "tree8").unwrap_err();
    assert!(full.contains("must be below E_max"), "{full}");
    let huge = load(&with("initial = 1e12\nmax = 1e12\nmin = 0.1"), "tree8").unwrap_err();
    assert!(
        huge.contains("too large for the energy audit") && huge.contains("2.2e-4 J"),
        "{huge}"
    );
    load(&with("initial = 1e5\nmax = 1e5\nmin = 0.1"), "tree8").unwrap();
}

/// A level the higher ones leave without free directions runs, with a warning that
/// names it and what took its directions; a hierarchy without such a level has none.
#[test]
fn a_level_without_free_directions_is_warned_about() {
    assert!(load(TREE8_JOINTS, "tree8").unwrap().warnings.is_empty());
    let text = format!(
        "{TREE8_JOINTS}
[[levels]]
name = \"posture\"
damping = 1.0
tank = {{ initial = 1.0, max = 1.0, min = 0.1 }}
[[levels.tasks]]
kind = \"joints\"
joints = \"all\"
stiffness = 5.0
"
    );
    let sc = load(&text, "tree8").unwrap();
    assert_eq!(sc.warnings.len(), 1, "{:?}", sc.warnings);
    let w = &sc.warnings[0];
    assert!(
        w.starts_with("level 2 (posture) has no free direction at the initial state"),
        "{w}"
    );
    assert!(
        w.contains("take all 9 of the robot's directions (level 1 (level1): rank 9)"),
        "{w}"
    );
}
