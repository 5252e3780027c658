"""Dynamics from Python against Pinocchio (`pin`) on the repository's URDFs, at random
states, to 1e-9: the robots, locks, mimic joints and reference conversions of
tools/pinocchio/crosscheck.py (whose `PinRobot` computes the reference)."""
import numpy as np
import pytest

import strata_control as sc
from conftest import ROOT, record

crosscheck = pytest.importorskip("crosscheck")  # tools/pinocchio/crosscheck.py (needs pin)

TOL = 1e-9
STATES = 20
WORST: dict[str, float] = {}


def rel(a, b):
    return crosscheck.rel(a, b)


def strata_robot(cfg):
    import os
    return sc.Robot.from_urdf(os.path.join(ROOT, cfg["urdf"]), locks=cfg["locks"],
                              gravity=cfg["gravity"])


def compare(robot, ref, st, frames, errs):
    q, qd, qdd = (np.array(st[k]) for k in ("q", "qd", "qdd"))
    M = robot.mass_matrix(q)
    ours = {
        "M": M,
        "C": robot.coriolis_matrix(q, qd),
        "Mdot": robot.mass_matrix_dot(q, qd),
        "g": robot.gravity(q),
        "rnea": robot.rnea(q, qd, qdd),
        "kinetic": robot.kinetic_energy(q, qd),
        "potential": robot.potential_energy(q),
    }
    for key, val in ours.items():
        errs[key] = max(errs.get(key, 0.0), rel(val, ref[key]))
    # Forward dynamics: q̈ = M⁻¹ (τ − C q̇ − g) with Pinocchio's M and bias C q̇ + g.
    tau = ref["rnea"]
    qdd_fd = robot.forward_dynamics(q, qd, tau)
    errs["forward_dynamics"] = max(errs.get("forward_dynamics", 0.0), rel(qdd_fd, qdd))
    for f in frames:
        r = ref["frames"][f]
        for key, val in (("J", robot.frame_jacobian(q, f)),
                         ("Jdot", robot.frame_jacobian_dot(q, qd, f)),
                         ("placement", robot.frame_placement(q, f))):
            errs[key] = max(errs.get(key, 0.0), rel(val, r[key]))
    if "J_local" in r:
        for f in frames:
            r = ref["frames"][f]
            errs["J_local"] = max(errs.get("J_local", 0.0),
                                  rel(robot.frame_jacobian(q, f, "local"), r["J_local"]))
            errs["Jdot_local"] = max(errs.get("Jdot_local", 0.0),
                                     rel(robot.frame_jacobian_dot(q, qd, f, "local"),
                                         r["Jdot_local"]))


@pytest.mark.parametrize("name", list(crosscheck.ROBOTS))
def test_dynamics_match_pinocchio(name):
    cfg = crosscheck.ROBOTS[name]
    pr = crosscheck.PinRobot(name, cfg)
    robot = strata_robot(cfg)
    assert robot.joint_names == pr.order
    assert robot.nv == cfg["dof"]
    if pr.mimic:
        assert robot.mimic_joints, "the mimic robot has mimic joints"
    errs: dict[str, float] = {}
    for st in pr.random_states(STATES):
        ref = pr.compute(st, local=True)
        compare(robot, ref, st, pr.frames, errs)
    worst = max(errs.values())
    WORST[name] = worst
    record(f"pin {name:12s}", f"max rel err {worst:.2e} over {STATES} states "
           f"({', '.join(f'{k} {v:.1e}' for k, v in sorted(errs.items()))})")
    bad = {k: v for k, v in errs.items() if not v <= TOL}
    assert not bad, f"{name}: errors above {TOL}: {bad}"


def test_builtin_planar6_matches_its_urdf():
    """Robot.planar6() (built in code) against Pinocchio's model of
    robots/planar6/planar6.urdf, with the URDF's gravity."""
    cfg = crosscheck.ROBOTS["planar6"]
    pr = crosscheck.PinRobot("planar6", cfg)
    robot = sc.Robot.planar6().with_gravity(cfg["gravity"])
    assert robot.joint_names == pr.order
    errs: dict[str, float] = {}
    for st in pr.random_states(STATES):
        compare(robot, pr.compute(st), st, ["tcp"], errs)
    worst = max(errs.values())
    record("pin planar6 (builtin)", f"max rel err {worst:.2e}")
    assert worst <= TOL, errs
