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
