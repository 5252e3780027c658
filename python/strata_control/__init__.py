"""Strata from Python: strictly prioritized impedance control with energy tanks.

>>> import numpy as np, strata_control as sc
>>> robot = sc.Robot.planar6()
>>> ctrl = sc.Controller(robot, sc.Hierarchy.paper_simulation(), law="local")
>>> tau = ctrl.step(sc.PLANAR6_Q0, np.zeros(6))

Robots and their dynamics (`Robot`), hierarchies built in code (`hierarchy`), controllers
(`Controller`, `EnergyReport`), scenario files and closed-loop simulations (`Scenario`,
`simulate`). Arrays are NumPy float64; errors are `StrataError` (a `ValueError`).
"""
from __future__ import annotations

from ._native import (
    EMBEDDED_SCENARIOS,
    Controller,
    EnergyReport,
    Robot,
    Scenario,
    ScenarioError,
    SimulationError,
    StrataError,
)
from .hierarchy import (
    Hierarchy,
    JointSum,
    Joints,
    Level,
    Manipulability,
    Orientation,
    Pose,
    Position,
    Tank,
    Unilateral,
)
from .sim import SimResult, simulate

import numpy as _np

#: The paper's planar robot's initial configuration (TCP at (1.34, 2.29) m).
PLANAR6_Q0 = _np.array([0.4, -0.4, 0.6847040358755563, 0.3212896534687131,
                        0.3446322024539432, -0.30062589179821253])
PLANAR6_Q0.setflags(write=False)

__all__ = [
    "EMBEDDED_SCENARIOS", "Controller", "EnergyReport", "Robot", "Scenario", "ScenarioError",
    "SimulationError", "StrataError", "Hierarchy", "JointSum", "Joints", "Level",
    "Manipulability", "Orientation", "Pose", "Position", "Tank", "Unilateral", "SimResult",
    "simulate", "PLANAR6_Q0",
]
