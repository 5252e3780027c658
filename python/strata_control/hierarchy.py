"""Tasks, levels and hierarchies, built in code: the task kinds of scenario files.

Every class here is a plain description; the controller validates it when it is built
(`Controller(robot, hierarchy, ...)`), with the library's messages. Indices of levels and
tasks in the Python API are 0-based; messages from the library name levels and tasks
1-based, as the paper does.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence, Union

import numpy as np

_AXES = {"x": 0, "y": 1, "z": 2}
_ROWS = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


@dataclass(frozen=True)
class Unilateral:
    """One-sided spring of a 1-D task: potential ½ k (x − bound)² only while x < bound
    (``active="below"``) or x > bound (``active="above"``); zero elsewhere."""

    k: float
    bound: float
    active: str = "below"

    def to_spec(self) -> dict:
        if self.active not in ("below", "above"):
            raise ValueError(f"Unilateral.active: expected 'below' or 'above', got {self.active!r}")
        return {"k": float(self.k), "bound": float(self.bound), "active_below": self.active == "below"}


@dataclass(frozen=True)
class Tank:
    """An energy tank: E_max = ``max``, clutch level E_min = ``min``, initial energy
    (default ``max``), all in J."""

    max: float
    min: float
    initial: float | None = None

    def to_spec(self) -> dict:
        return {"max": self.max, "min": self.min, "initial": self.initial}


Stiffness = Union[float, Sequence[float], np.ndarray, Unilateral]


def _gain(k: Any) -> Any:
    if isinstance(k, Unilateral):
        return k.to_spec()
    if isinstance(k, (int, float, np.floating, np.integer)):
        return float(k)
    return np.ascontiguousarray(k, dtype=np.float64)


def _opt_array(x: Any) -> Any:
    return None if x is None else np.ascontiguousarray(x, dtype=np.float64)


def _indices(spec: str | Sequence[str] | Sequence[int], table: dict, what: str) -> list[int]:
    if isinstance(spec, str):
        spec = spec.split() if " " in spec or spec.startswith("r") else list(spec)
    out = []
    for a in spec:
        if isinstance(a, (int, np.integer)):
            out.append(int(a))
        elif a in table:
            out.append(table[a])
        else:
            raise ValueError(f"{what}: unknown axis {a!r} (expected one of {', '.join(table)})")
    return out


@dataclass
class Position:
    """World position of a frame's origin along ``axes`` (``"xyz"``, ``"xy"``, ``["x",
    "z"]`` ...). ``stiffness``: a number (k·I), a diagonal or an SPD matrix. ``target``:
    one number per axis (default: the value at the controller's ``q0``)."""

    frame: str
    stiffness: Stiffness
    axes: str | Sequence[str] = "xyz"
    target: Any = None

    def to_spec(self) -> dict:
        return {"kind": "position", "frame": self.frame,
                "axes": _indices(self.axes, _AXES, "axes"),
                "stiffness": _gain(self.stiffness), "target": _opt_array(self.target)}


@dataclass
class Orientation:
    """Orientation of a frame (potential k (1 − cos θ)); scalar stiffness; ``target``: a
    3 × 3 rotation matrix."""

    frame: str
    stiffness: float
    target: Any = None

    def to_spec(self) -> dict:
        return {"kind": "orientation", "frame": self.frame,
                "stiffness": _gain(self.stiffness), "target": _opt_array(self.target)}


def Pose(frame: str, stiffness: Stiffness, rotational_stiffness: float,
         target: Any = None, target_rotation: Any = None) -> list:
    """A pose task: a position task (x, y, z) and an orientation task — two tasks of the
    level (for ``set_target``: position first, then orientation)."""
    return [Position(frame, stiffness, "xyz", target),
            Orientation(frame, rotational_stiffness, target_rotation)]


@dataclass
class Joints:
    """Joint positions: a list of joint names, or ``"all"``."""

    joints: str | Sequence[str]
    stiffness: Stiffness
    target: Any = None

    def to_spec(self) -> dict:
        joints = self.joints if self.joints == "all" else list(self.joints)
        return {"kind": "joints", "joints": joints,
                "stiffness": _gain(self.stiffness), "target": _opt_array(self.target)}


@dataclass
class JointSum:
    """Sum of joint positions (the orientation of a planar chain)."""

    joints: Sequence[str]
    stiffness: Stiffness
    target: Any = None

    def to_spec(self) -> dict:
        return {"kind": "joint_sum", "joints": list(self.joints),
                "stiffness": _gain(self.stiffness), "target": _opt_array(self.target)}


@dataclass
class Manipulability:
    """Manipulability sqrt(det(J Jᵀ)) of some ``rows`` (``"x y rz"``, or indices 0..5) of
    a frame's world-aligned Jacobian; as a unilateral task, ``stiffness=Unilateral(k,
    bound)``."""

    frame: str
    stiffness: Stiffness
    rows: str | Sequence[str] | Sequence[int] = "x y z rx ry rz"

    def to_spec(self) -> dict:
        return {"kind": "manipulability", "frame": self.frame,
                "rows": _indices(self.rows, _ROWS, "rows"), "stiffness": _gain(self.stiffness)}


Task = Union[Position, Orientation, Joints, JointSum, Manipulability]


def _flatten(tasks: Any) -> list:
    if not isinstance(tasks, (list, tuple)):
        return [tasks]
    out: list = []
    for t in tasks:
        out.extend(_flatten(t))
    return out


@dataclass
class Level:
    """One priority level: its tasks (a task, or a list; a ``Pose`` counts as two), the
    damping — ``damping`` (a number d·I, a diagonal, an SPD matrix) or ``damping_ratio``
    ζ — the drift gain K_P (tank laws) and the local tank (levels ≥ 2, local law)."""

    tasks: Any
    damping: Any = None
    damping_ratio: float | None = None
    drift_gain: float = 0.0
    tank: Tank | None = None
    name: str | None = None

    def to_spec(self) -> dict:
        return {"name": self.name, "tasks": [t.to_spec() for t in _flatten(self.tasks)],
                "damping": None if self.damping is None else _gain(self.damping),
                "damping_ratio": self.damping_ratio, "drift_gain": float(self.drift_gain),
                "tank": None if self.tank is None else self.tank.to_spec()}


@dataclass
class Hierarchy:
    """Levels, highest priority first, and the global tank of the global-tank law (default:
    the sum of the levels' tanks, as in scenario files)."""

    levels: list[Level] = field(default_factory=list)
    global_tank: Tank | None = None

    def to_spec(self) -> list[dict]:
        return [lv.to_spec() for lv in self.levels]

    def __len__(self) -> int:
        return len(self.levels)

    # ---------------------------------------------------------------- the paper's presets
    @staticmethod
    def paper_simulation() -> "Hierarchy":
        """The five levels of the paper's simulation (Section V-A, Table I) for
        ``Robot.planar6()``: TCP x, y; Σq₂…₆; q₂; q₁; the unilateral manipulability
        m_kin > 0.2 of the TCP (rows x, y, rz). Local tanks with E_init = E_max; K_P = 10;
        the global tank is their sum (0.910 J, E_min 0.091 J)."""

        def tank(e: float, emin: float) -> Tank:
            return Tank(max=e, min=emin, initial=e)

        levels = [
            Level(Position("tcp", 20.0, "xy", [1.6, 1.8]), damping=8.0, name="TCP x, y"),
            Level(JointSum(["joint2", "joint3", "joint4", "joint5", "joint6"], 10.0, [1.2]),
                  damping=0.7, drift_gain=10.0, tank=tank(0.378, 0.038), name="sum q2..q6"),
            Level(Joints(["joint2"], 40.0, [-0.55]), damping=0.8, drift_gain=10.0,
                  tank=tank(0.456, 0.046), name="q2"),
            Level(Joints(["joint1"], 50.0, [0.5]), damping=3.0, drift_gain=10.0,
                  tank=tank(0.063, 0.006), name="q1"),
            Level(Manipulability("tcp", Unilateral(100.0, 0.2), [0, 1, 5]), damping=2.0,
                  drift_gain=10.0, tank=tank(0.013, 0.001), name="manipulability"),
        ]
        e = 0.378 + 0.456 + 0.063 + 0.013
        emin = 0.038 + 0.046 + 0.006 + 0.001
        return Hierarchy(levels, global_tank=Tank(max=e, min=emin, initial=e))

    @staticmethod
    def paper_experiment(robot: Any, hands: Sequence[str], torso: Sequence[str],
                         torso_stiffness: Sequence[float], arm_stiffness: float,
                         q0: Any, q_ref3: Any) -> "Hierarchy":
        """The three levels of the paper's experiment (Section V-B) for an upper body with
        two hands and a torso: level 1 both hands' pose (400 N/m, 20 Nm/rad) held where
        they are at ``q0``; level 2 the torso joints (``torso_stiffness``, one per joint)
        at q0; level 3 every joint (torso as level 2, ``arm_stiffness`` elsewhere) towards
        ``q_ref3``; damping ratio 0.7 everywhere; K_P = 5; tanks (29)–(30) and the global
        tank (31)."""
        if len(torso) != len(torso_stiffness):
            raise ValueError("torso_stiffness: one value per torso joint")
        q0 = np.ascontiguousarray(q0, dtype=np.float64)
        hand_tasks: list = []
        for hand in hands:
            x = robot.frame_placement(q0, hand)
            hand_tasks += Pose(hand, 400.0, 20.0, x[:3, 3].copy(), x[:3, :3].copy())
        idx = [robot.joint_index(j) for j in torso]
        k3 = np.full(robot.nv, float(arm_stiffness))
        k3[idx] = torso_stiffness
        return Hierarchy([
            Level(hand_tasks, damping_ratio=0.7, name="hands"),
            Level(Joints(list(torso), np.diag(np.asarray(torso_stiffness, dtype=float)),
                         q0[idx].copy()),
                  damping_ratio=0.7, drift_gain=5.0, tank=Tank(5.0, 2.0, 0.0), name="torso"),
            Level(Joints("all", np.diag(k3), q_ref3), damping_ratio=0.7, drift_gain=5.0,
                  tank=Tank(10.0, 1.0, 0.0), name="posture"),
        ], global_tank=Tank(15.0, 3.0, 0.0))
