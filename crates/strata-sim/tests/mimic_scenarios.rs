//! URDF robots with mimic joints in scenarios: the follower moves with its source,
//! locks are checked with messages in the file's own syntax, and frame tasks that do not
//! handle mimic joints are rejected with what to do.

use std::path::PathBuf;
use strata_sim::Scenario;

fn load(robot: &str, levels: &str) -> Result<Scenario, String> {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/third_party/panda");
    let text = format!(
        "duration = 0.1\ncontrollers = [\"classical\"]\n[robot]\nurdf = \"panda.urdf\"\n\
         gravity = [0.0, 0.0, 0.0]\n{robot}\n{levels}"
    );
    Scenario::from_toml_str(&text, "test.toml", Some(&base)).map_err(|e| e.to_string())
}

const JOINTS: &str = r#"
[initial]
q = [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.7, 0.02]
[[levels]]
damping = 1.0
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 10.0
"#;

#[test]
fn the_fingers_are_one_coordinate() {
    let sc = load("", JOINTS).unwrap();
    assert_eq!(sc.model.nv(), 8);
    let r = strata_sim::simulate(
        &sc,
        sc.controllers[0],
        strata_sim::Mode::Continuous,
        &mut |_| {},
    )
    .unwrap();
    assert!(
        r.summary.levels[0].final_error < 1e-6,
        "{:?}",
        r.summary.levels[0]
    );
}

#[test]
fn locking_the_follower_alone_says_to_lock_the_source_in_toml() {
    let e = load("locks = { panda_finger_joint2 = 0.0 }", JOINTS).unwrap_err();
    assert!(e.contains("robot.locks"), "{e}");
    assert!(e.contains("`locks = { panda_finger_joint1 = 0.0 }`"), "{e}");
    assert!(!e.contains("--lock"), "{e}");
}

#[test]
fn locking_the_source_locks_the_follower() {
    let levels = JOINTS.replace(", 0.02]", "]");
    let sc = load("locks = { panda_finger_joint1 = 0.01 }", &levels).unwrap();
    assert_eq!(sc.model.nv(), 7);
}

#[test]
fn a_follower_is_not_a_joint_of_a_task() {
    let levels = JOINTS.replace("\"all\"", "[\"panda_finger_joint2\"]");
    let e = load("", &levels).unwrap_err();
    assert!(e.contains("mimics 'panda_finger_joint1'"), "{e}");
}

#[test]
fn position_tasks_behind_a_mimic_joint_are_rejected() {
    let task = |frame: &str| {
        format!(
            "{JOINTS}[[levels]]\ndamping = 1.0\n[[levels.tasks]]\nkind = \"position\"\n\
             frame = \"{frame}\"\nstiffness = 10.0\n"
        )
    };
    // The hand comes before the fingers in the joint order: fine.
    load("", &task("panda_hand")).unwrap();
    let e = load("", &task("panda_rightfinger")).unwrap_err();
    assert!(e.contains("levels[2].tasks[1].frame"), "{e}");
    assert!(e.contains("`locks = { panda_finger_joint1 = 0.0 }`"), "{e}");
}
