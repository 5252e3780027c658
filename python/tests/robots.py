"""Robots and hierarchies shared by the tests."""
import os

import numpy as np

import strata_control as sc

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PANDA_URDF = os.path.join(ROOT, "robots", "third_party", "panda", "panda.urdf")
PANDA_LOCKS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
HAND_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def panda() -> sc.Robot:
    return sc.Robot.from_urdf(PANDA_URDF, locks=PANDA_LOCKS)


def panda_hierarchy() -> sc.Hierarchy:
    """Hand pose (diagonal translational stiffness, damping ratio), elbow height (scalar
    stiffness, damping matrix), posture (every joint); the same hierarchy as the Rust
    reference `crates/strata-control/examples/step_reference.rs`."""
    return sc.Hierarchy([
        sc.Level(sc.Pose("panda_hand", np.diag([400.0, 300.0, 500.0]), 20.0,
                         [0.45, 0.1, 0.45], HAND_DOWN), damping_ratio=0.7, name="hand"),
        sc.Level(sc.Position("panda_link4", 100.0, "z", [0.55]), damping=[[10.0]],
                 drift_gain=5.0, tank=sc.Tank(max=2.0, min=0.1, initial=1.0), name="elbow"),
        sc.Level(sc.Joints("all", 10.0, [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]),
                 damping_ratio=0.7, drift_gain=5.0,
                 tank=sc.Tank(max=1.0, min=0.05, initial=0.5), name="posture"),
    ], global_tank=sc.Tank(max=3.0, min=0.15, initial=1.5))


ICUB_URDF = os.path.join(ROOT, "robots", "third_party", "icub", "icub.urdf")
# Legs and neck locked at 0: the 17-DOF torso and arms of the paper's experiment.
ICUB_LOCKED = ([f"{s}_{j}" for s in ("l", "r")
                for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch",
                          "ankle_roll")]
               + ["neck_pitch", "neck_roll", "neck_yaw"])


def icub17() -> sc.Robot:
    return sc.Robot.from_urdf(ICUB_URDF, locks={j: 0.0 for j in ICUB_LOCKED})


def icub_q0(robot: sc.Robot) -> np.ndarray:
    """A bent-arm configuration away from singularities (as the Rust benchmarks')."""
    q = np.zeros(robot.nv)
    for name, v in (("l_shoulder_pitch", -0.5), ("r_shoulder_pitch", -0.5),
                    ("l_shoulder_roll", 0.5), ("r_shoulder_roll", 0.5),
                    ("l_elbow", 1.0), ("r_elbow", 1.0), ("torso_pitch", 0.1)):
        q[robot.joint_index(name)] = v
    return q


def icub_hierarchy(robot: sc.Robot) -> sc.Hierarchy:
    """The paper's experiment (Section V-B) on the iCub upper body, as the Rust benchmarks
    build it with `presets::experiment_levels`."""
    q0 = icub_q0(robot)
    return sc.Hierarchy.paper_experiment(
        robot, ["l_hand", "r_hand"], ["torso_yaw", "torso_roll", "torso_pitch"],
        [150.0, 400.0, 400.0], 50.0, q0, q0 + 0.3)
