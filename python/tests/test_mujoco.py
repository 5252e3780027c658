"""MuJoCo as the plant (`strata_control.mujoco`; skipped without the `mujoco` package).

1. The start-up agreement check on every robot in robots/: Strata's M, g, C q̇ and link
   placements against MuJoCo's at random states, to 1e-9 relative. Robots MuJoCo cannot
   load as written are listed with MuJoCo's reason and then loaded with the smallest
   change that makes them loadable (`inertia_floor`), whose effect the check measures.
2. Closed loop without contact: the controller at 1 kHz on MuJoCo against Strata's own
   `simulate` (sampled mode, the same controller, torque held, one RK4 step per period)
   over 5 s, for the paper's planar robot (five levels) and the Panda (three levels).
   MuJoCo's RK4 is the same integration: the trajectories agree to round-off and the
   inertia floor. MuJoCo's semi-implicit Euler is first order: its difference is the
   integrator's, and halving its step (controller unchanged, torque held over two
   steps) halves it (the scenarios: `python/examples/mujoco_no_contact.py`).
3. Contact and push (`python/examples/mujoco_contact.py`) and model error
   (`python/examples/mujoco_model_error.py`): the tank laws' port inequality on MuJoCo's
   motion, measured from MuJoCo's energies and constraint forces.
"""
import os
import sys

import numpy as np

import pytest

import strata_control as sc
from conftest import record
from robots import ICUB_LOCKED, ROOT

mujoco = pytest.importorskip(
    "mujoco", reason="MuJoCo as the plant needs the optional `mujoco` package "
                     "(pip install mujoco)")
from strata_control.mujoco import AgreementError, MujocoPlant  # noqa: E402

TOL = 1e-9
FLOOR = 1e-12  # kg, kg·m²: what makes point masses and massless links loadable

# (name, URDF, locks, gravity, why MuJoCo cannot load it exactly as written)
ROBOTS = [
    ("planar6", "robots/planar6/planar6.urdf", {}, [0.0, -9.81, 0.0], "point masses"),
    ("ur5", "robots/third_party/ur5/ur5_robot.urdf", {}, None, None),
    ("panda", "robots/third_party/panda/panda.urdf", {"panda_finger_joint1": 0.0}, None,
     None),
    ("icub17", "robots/third_party/icub/icub.urdf", {j: 0.0 for j in ICUB_LOCKED}, None,
     "rounding-noise tensors"),
    ("icub32", "robots/third_party/icub/icub.urdf", {}, None, "rounding-noise tensors"),
    ("talos_arm", "robots/third_party/talos_left_arm/talos_left_arm.urdf",
     {"gripper_left_joint": 0.0}, None, None),
    ("tree8", "robots/tree8/tree8.urdf", {"lockme": 0.3}, [1.2, -2.0, -9.5],
     "massless link"),
    ("upper_body17", "robots/upper_body17/upper_body17.urdf", {}, None, None),
]
# Mimic joints left free: MuJoCo has only soft equality constraints, not Strata's exact
# reduction; the plant refuses them (lock the source instead).
MIMIC = [("panda_mimic", "robots/third_party/panda/panda.urdf", "panda_finger_joint1"),
         ("mimic6", "robots/mimic6/mimic6.urdf", "j2")]


def test_every_robot_in_robots_is_covered():
    files = {os.path.relpath(os.path.join(d, f), ROOT)
             for d, _, fs in os.walk(os.path.join(ROOT, "robots")) for f in fs
             if f.endswith(".urdf")}
    assert files == {u for _, u, *_ in ROBOTS} | {u for _, u, _ in MIMIC}


@pytest.mark.parametrize("name,urdf,locks,gravity,reason", ROBOTS, ids=[r[0] for r in ROBOTS])
def test_agreement(name, urdf, locks, gravity, reason):
    path = os.path.join(ROOT, urdf)
    robot = sc.Robot.from_urdf(path, locks=locks, gravity=gravity)
    floor = 0.0
    if reason is not None:
        with pytest.raises(AgreementError, match="inertia_floor"):
            MujocoPlant(robot, path, locks)
        floor = FLOOR
    plant = MujocoPlant(robot, path, locks, inertia_floor=floor, check_states=30, tol=TOL)
    a = plant.agreement
    record(f"mujoco agreement {name:12s}",
           f"{robot.nv:2d} DOF, {len(a.frames):2d} frames, 30 states: M {a.mass_matrix:.1e} "
           f"g {a.gravity:.1e} Cq̇ {a.coriolis:.1e} pos {a.position:.1e} rot {a.rotation:.1e}"
           + (f" (inertia floor {floor:g}: {reason})" if floor else " (exact)"))
    assert a.worst <= TOL
    assert len(a.frames) >= robot.nv
    if not floor:  # the URDF as written: agreement to round-off
        assert a.worst <= 1e-12


@pytest.mark.parametrize("name,urdf,source", MIMIC, ids=[m[0] for m in MIMIC])
def test_free_mimic_joints_are_refused(name, urdf, source):
    path = os.path.join(ROOT, urdf)
    with pytest.raises(AgreementError, match=f"lock '{source}'"):
        MujocoPlant(sc.Robot.from_urdf(path), path)


def test_wrong_model_is_caught():
    """A plant that is not the controller's model fails the check: gravity 9.80 instead
    of 9.81, and a Panda link 1 % heavier."""
    path = os.path.join(ROOT, "robots/third_party/panda/panda.urdf")
    locks = {"panda_finger_joint1": 0.0}
    robot = sc.Robot.from_urdf(path, locks=locks)
    plant = MujocoPlant(robot, path, locks, check_states=0)
    plant.model.opt.gravity[:] = [0.0, 0.0, -9.80]
    with pytest.raises(AgreementError, match="disagree on gravity"):
        plant.check_agreement(3)
    plant = MujocoPlant(robot, path, locks, check_states=0)
    plant.model.body("panda_link3").mass[0] *= 1.01
    with pytest.raises(AgreementError, match="disagree on mass matrix"):
        plant.check_agreement(3)


def test_state_and_motor_mapping():
    """q, q̇ and τ go through the name mapping: the state reads back as set, and τ = g(q)
    from Strata holds the branched tree8 (a lock at 0.3, gravity off the axes) at rest."""
    path = os.path.join(ROOT, "robots/tree8/tree8.urdf")
    locks, gravity = {"lockme": 0.3}, [1.2, -2.0, -9.5]
    robot = sc.Robot.from_urdf(path, locks=locks, gravity=gravity)
    plant = MujocoPlant(robot, path, locks, inertia_floor=FLOOR, integrator="euler")
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-1, 1, robot.nv), rng.uniform(-1, 1, robot.nv)
    plant.set_state(q, qd)
    assert np.array_equal(plant.q, q) and np.array_equal(plant.qd, qd)
    plant.set_state(q, np.zeros(robot.nv))
    for _ in range(200):
        plant.step(robot.gravity(plant.q))
    drift = float(np.max(np.abs(plant.q - q)))
    record("mujoco gravity hold tree8", f"200 steps of τ = g(q): |Δq| {drift:.1e}")
    assert drift < 1e-9
    plant.step(robot.gravity(plant.q) + 1.0)  # and a torque moves it
    assert np.max(np.abs(plant.qd)) > 1e-4


def test_effort_limits():
    path = os.path.join(ROOT, "robots/third_party/panda/panda.urdf")
    locks = {"panda_finger_joint1": 0.0}
    robot = sc.Robot.from_urdf(path, locks=locks)
    free = MujocoPlant(robot, path, locks, check_states=1)
    limited = MujocoPlant(robot, path, locks, check_states=1, effort_limits=True)
    assert not free.model.actuator_forcelimited.any()
    ranges = limited.model.actuator_forcerange[limited.actuator_index]
    assert ranges[:, 1].tolist() == [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    assert np.array_equal(ranges[:, 0], -ranges[:, 1])


# --------------------------------------------------------------------------- closed loop

def example(name):
    sys.path.insert(0, os.path.join(ROOT, "python", "examples"))
    try:
        return __import__(name)
    finally:
        sys.path.pop(0)


@pytest.mark.parametrize("robot", ["planar6", "panda"])
@pytest.mark.parametrize("law", ["classical", "local", "global"])
def test_closed_loop_matches_strata_simulate(robot, law):
    """`python/examples/mujoco_no_contact.py`: MuJoCo's RK4 is Strata's sampled-mode
    integration (torque held, one RK4 step per period), so the difference is round-off
    and the planar robot's inertia floor; MuJoCo's semi-implicit Euler is first order."""
    c = example("mujoco_no_contact").compare(robot, law)
    record(f"mujoco closed loop {robot:7s} {law:9s}",
           f"5 s at 1 kHz, joints move up to {c['moved']:.2f}; max |q_MuJoCo − q_Strata|: "
           f"RK4 {c['rk4']:.1e}, Euler 1 ms {c['euler']:.1e}, Euler 0.5 ms "
           f"{c['euler_half']:.1e} (ratio {c['euler'] / c['euler_half']:.2f})")
    assert c["moved"] > 0.1
    assert c["rk4"] <= 1e-8
    assert c["euler"] > 100 * c["rk4"]
    assert 1.6 < c["euler"] / c["euler_half"] < 2.5


def test_planar_rk4_difference_is_the_inertia_floor():
    """The planar robot's RK4 difference scales with the inertia floor (1e-12 → 1e-14:
    100 times smaller): it is the floor's, not the model's or the integrator's."""
    m = example("mujoco_no_contact")
    scen, urdf, _ = m.paper_sim()
    ref = m.strata_reference(scen, "local")
    diffs = [float(np.max(np.abs(m.mujoco_run(scen, urdf, floor, {}, "local", "rk4") - ref)))
             for floor in (1e-12, 1e-14)]
    record("mujoco closed loop planar6 floor",
           f"RK4 difference {diffs[0]:.1e} (floor 1e-12), {diffs[1]:.1e} (floor 1e-14)")
    assert 50 < diffs[0] / diffs[1] < 200


# --------------------------------------------------------------------------- contact

def test_contact_port_passivity():
    """`python/examples/mujoco_contact.py`: the Panda pressing on a MuJoCo table, released,
    pushed at the elbow. The tank laws keep, over every interval, the rise of KE + S at or
    below the work of the contact and push forces plus MuJoCo's positive integrator
    residual (port excess ≤ 1e-9 J: the controller's per-sample port guard admits 1e-9 J,
    sums of ~10 J round at 1e-12); the classical law does not."""
    mc = example("mujoco_contact")
    out = {}
    for law in ("classical", "local", "global"):
        r = mc.run(law)
        a = mc.audit(r)
        out[law] = a
        record(f"mujoco contact {law:9s}",
               f"port excess {a['excess']:.2e} J, max τᵀΔq−ΔV+ΔS {a['port_max']:.1e} J, Σe⁺ {a['e_pos']:.1e} J, Σe⁻ "
               f"{a['e_neg']:.3f} J, W_contact {a['Wc']:.3f} J, W_push {a['We']:.3f} J, "
               f"contact peak {a['force_peak']:.0f} N, final hand error "
               f"{r['error'][-1][0]:.1e} m"
               + ("" if law == "classical" else f", tanks min {a['tank_min']:.3f} J"))
        assert a["force_peak"] > 20.0        # it pressed on the table
        assert a["Wc"] < 0.0                 # the contact dissipated
        assert a["We"] != 0.0                # the push did work
        assert a["tank_min"] >= 0.0
        assert r["error"][-1][0] < 1e-3      # released: the hand reached its lifted target
    assert out["local"]["excess"] <= 1e-9
    assert out["global"]["excess"] <= 1e-9
    assert out["local"]["port_max"] <= 1e-9
    assert out["global"]["port_max"] <= 1e-9
    assert out["classical"]["excess"] > 1.0
    assert out["classical"]["port_max"] > 1e-3


def test_model_error():
    """`python/examples/mujoco_model_error.py`: a 1 kg payload and joint friction the
    controller does not know. What stays true for the tank laws: tanks ≥ 0, the
    controller's port p_k = τᵀΔq − ΔV_ctrl + ΔS ≤ 1e-9 J at every sample, and the plant's
    audit with the payload's potential counted rises by at most the friction work plus
    MuJoCo's positive integrator residual. What changes: the hand sags by about
    m g / k_z (the uncompensated payload on the 500 N/m spring)."""
    me = example("mujoco_model_error")
    sag = me.PAYLOAD * 9.81 / 500.0
    for law in ("classical", "local", "global"):
        exact, err = me.run(law, False), me.run(law, True)
        a0, a1 = me.audit(exact), me.audit(err)
        record(f"mujoco model error {law:9s}",
               f"max p_k exact {a0['port_max']:.1e} J, payload+friction {a1['port_max']:.1e} J;"
               f" W_friction {a1['Wf']:.3f} J; final hand error {exact['error'][-1][0]:.1e} → "
               f"{err['error'][-1][0]:.2e} (m g/k_z {sag:.2e})"
               + ("" if law == "classical" else f"; tanks min {a1['tank_min']:.3f} J"))
        assert a1["Wf"] < -0.1
        assert abs(err["error"][-1][0] - sag) < 0.3 * sag
        assert exact["error"][-1][0] < 0.01 * sag
        if law == "classical":
            assert a0["port_max"] > 1e-4
            continue
        for a in (a0, a1):
            assert a["port_max"] <= 1e-9
            assert a["B_excess"] <= 1e-9
            assert a["tank_min"] >= 0.0
