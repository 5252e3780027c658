"""Every class of bad input raises `StrataError` (a `ValueError`) with a clear message,
never a crash: wrong array length, dimension or dtype, non-contiguous or non-finite
arrays, unknown frames and joints, gains that are not positive definite, invalid tanks,
laws, scenarios; and the library's own errors keep the library's message."""
import re

import numpy as np
import pytest

import strata_control as sc
from robots import PANDA_URDF, panda


@pytest.fixture
def ctrl():
    return sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="local")


def raises(match):
    return pytest.raises(sc.StrataError, match=match)


def test_exception_hierarchy():
    assert issubclass(sc.StrataError, ValueError)
    assert issubclass(sc.ScenarioError, sc.StrataError)
    assert issubclass(sc.SimulationError, sc.StrataError)


def test_wrong_length(ctrl):
    with raises(r"^q: expected length 6, got 5$"):
        ctrl.step(np.zeros(5), np.zeros(6))
    with raises(r"^qd: expected length 6, got 7$"):
        ctrl.step(sc.PLANAR6_Q0, np.zeros(7))
    with raises(r"^q: expected length 6, got 3$"):
        sc.Robot.planar6().mass_matrix([1.0, 2.0, 3.0])


@pytest.mark.parametrize("dtype", [np.int64, np.float32, np.complex128, bool])
def test_wrong_dtype(ctrl, dtype):
    name = np.dtype(dtype).name
    with raises(rf"^q: expected dtype float64, got {name} \(convert with np.asarray"):
        ctrl.step(np.zeros(6, dtype=dtype), np.zeros(6))


def test_wrong_dimension(ctrl):
    with raises(r"^q: expected a 1-D array, got 2 dimensions \(shape \[2, 3\]\)$"):
        ctrl.step(np.zeros((2, 3)), np.zeros(6))


def test_not_an_array(ctrl):
    with raises(r"^q: expected a float64 NumPy array of length 6, got str$"):
        ctrl.step("abc", np.zeros(6))
    with raises(r"^q: expected numbers$"):
        ctrl.step(["a"] * 6, np.zeros(6))


def test_non_contiguous(ctrl):
    q = np.zeros(12)[::2]
    assert not q.flags.c_contiguous
    with raises(r"^q: the array is not contiguous \(pass np.ascontiguousarray\(q\)\)$"):
        ctrl.step(q, np.zeros(6))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite(ctrl, bad):
    qd = np.zeros(6)
    qd[2] = bad
    with raises(rf"^qd: non-finite value {re.escape(str(bad).replace('nan', 'NaN'))} at index 2$"):
        ctrl.step(sc.PLANAR6_Q0, qd)
    with raises(r"^tau: non-finite value"):
        sc.Robot.planar6().forward_dynamics(sc.PLANAR6_Q0, np.zeros(6), qd)


def test_lists_are_accepted(ctrl):
    tau = ctrl.step(list(sc.PLANAR6_Q0), (0.0,) * 6)
    assert tau.dtype == np.float64 and tau.shape == (6,)


def test_unknown_frame():
    robot = panda()
    with raises(r"^unknown frame 'nope' \(frames: .*panda_hand"):
        robot.frame_jacobian(np.zeros(7), "nope")
    with raises(r"^unknown frame 'nope'"):
        robot.frame_placement(np.zeros(7), "nope")
    h = sc.Hierarchy([sc.Level(sc.Position("nope", 10.0, "xyz", [0, 0, 0]), damping=1.0)])
    with raises(r"^invalid parameter: task frame 'nope': unknown frame 'nope'$"):
        sc.Controller(robot, h, law="classical")


def test_unknown_joint():
    robot = panda()
    with raises(r"^unknown joint 'nope'$"):
        robot.joint_index("nope")
    h = sc.Hierarchy([sc.Level(sc.Joints(["panda_joint1", "nope"], 10.0, [0, 0]), damping=1.0)])
    with raises(r"unknown joint 'nope'"):
        sc.Controller(robot, h, law="classical")
    with raises(r"unknown joint 'nope'|nope"):
        sc.Robot.from_urdf(PANDA_URDF, locks={"nope": 0.0})


def test_locked_follower_names_its_source():
    with raises(r"mimics 'panda_finger_joint1'.*locks=\{'panda_finger_joint1': \.\.\.\}"):
        sc.Robot.from_urdf(PANDA_URDF, locks={"panda_finger_joint2": 0.0})


def planar_level(stiffness=20.0, damping=8.0, **kw):
    return sc.Hierarchy([sc.Level(sc.Position("tcp", stiffness, "xy", [1.6, 1.8]),
                                  damping=damping, **kw)])


@pytest.mark.parametrize("stiffness, reason", [
    (-1.0, "must be positive"),
    (0.0, "must be positive"),
    (np.array([[20.0, 30.0], [30.0, 20.0]]), "must be positive definite"),
    (np.array([[20.0, 1.0], [0.0, 20.0]]), "must be symmetric"),
    (np.array([20.0, -5.0]), "must be positive definite"),
])
def test_stiffness_not_positive_definite(stiffness, reason):
    with raises(rf"^invalid parameter: level 1 \(level1\) task 'tcp.position' stiffness: {reason}$"):
        sc.Controller(sc.Robot.planar6(), planar_level(stiffness), law="classical")


def test_damping_not_positive_definite():
    with raises(r"^invalid parameter: level 1 \(level1\) damping: must be positive definite$"):
        sc.Controller(sc.Robot.planar6(), planar_level(damping=[[1.0, 2.0], [2.0, 1.0]]),
                      law="classical")
    with raises(r"^invalid parameter: level 1 \(level1\) damping ratio: must be positive$"):
        sc.Controller(sc.Robot.planar6(), sc.Hierarchy([sc.Level(
            sc.Position("tcp", 20.0, "xy", [1.6, 1.8]), damping_ratio=-0.7)]), law="classical")
    with raises(r"^level 1 damping: give exactly one of damping and damping_ratio$"):
        sc.Controller(sc.Robot.planar6(), sc.Hierarchy([sc.Level(
            sc.Position("tcp", 20.0, "xy", [1.6, 1.8]))]), law="classical")


def test_gains_changed_between_steps_are_validated(ctrl):
    ctrl.step(sc.PLANAR6_Q0, np.zeros(6))
    with raises(r"^invalid parameter: level 1 task 1 stiffness: must be positive definite$"):
        ctrl.set_stiffness(0, 0, np.array([[1.0, 2.0], [2.0, 1.0]]))
    with raises(r"^invalid parameter: level 2 damping: must be positive definite$"):
        ctrl.set_damping(1, [[-1.0]])
    with raises(r"^dimension mismatch"):
        ctrl.set_target(0, 0, [1.0, 2.0, 3.0])
    with raises(r"^level 9: the hierarchy has levels 0..5 \(0-based\)$"):
        ctrl.set_target(9, 0, [1.0])
    with raises(r"^invalid parameter: control period: must be positive$"):
        ctrl.period = -1.0
    # Valid changes are taken.
    ctrl.set_stiffness(0, 0, np.diag([30.0, 25.0]))
    ctrl.set_damping(0, damping_ratio=0.7)
    ctrl.set_target(0, 0, [1.5, 1.9])
    ctrl.period = 2e-3
    assert ctrl.period == 2e-3 and list(ctrl.target(0)) == [1.5, 1.9]
    ctrl.step(sc.PLANAR6_Q0, np.zeros(6))


def test_invalid_tanks_and_laws():
    h = sc.Hierarchy.paper_simulation()
    h.levels[1].tank = sc.Tank(max=0.1, min=0.5)
    with raises(r"^invalid parameter: level 2 \(sum q2..q6\) tank: need 0 ≤ E_min ≤ E_max "
                r"and 0 ≤ E_init ≤ E_max \(got E_init 0.1, E_max 0.1, E_min 0.5\)$"):
        sc.Controller(sc.Robot.planar6(), h, law="local")
    h.levels[1].tank = None
    with raises(r"the local-tank controller needs a tank here"):
        sc.Controller(sc.Robot.planar6(), h, law="local")
    with raises(r"^law: expected 'classical', 'local' or 'global', got 'tanks'$"):
        sc.Controller(sc.Robot.planar6(), h, law="tanks")
    # No global tank given, and not every level ≥ 2 has a tank to sum.
    with raises(r"^invalid parameter: global tank: the global-tank controller needs one$"):
        sc.Controller(sc.Robot.planar6(), sc.Hierarchy(h.levels), law="global")


def test_targets():
    robot = sc.Robot.planar6()
    h = sc.Hierarchy([sc.Level(sc.Position("tcp", 20.0, "xy"), damping=8.0)])
    with raises(r"^level 1 task 1: no target: give target=\.\.\., or q0=\.\.\."):
        sc.Controller(robot, h, law="classical")
    # With q0, the task holds its value there.
    c = sc.Controller(robot, h, law="classical", q0=sc.PLANAR6_Q0)
    assert np.allclose(c.target(0), [1.34, 2.29], atol=1e-12)
    rot = sc.Hierarchy([sc.Level(sc.Orientation("tcp", 5.0, np.diag([1.0, 1.0, 2.0])),
                                 damping=1.0)])
    with raises(r"^level 1 task 1.target: not a rotation matrix"):
        sc.Controller(robot, rot, law="classical")


def test_scenarios():
    with pytest.raises(sc.ScenarioError, match=r"^no scenario 'paper-sm': .*did you mean 'paper-sim'\?"):
        sc.Scenario.load("paper-sm")
    with pytest.raises(sc.ScenarioError, match=r"duration"):
        sc.Scenario.from_toml('name = "x"\n[robot]\nbuiltin = "paper-planar6"\n')
    with raises(r"^controller: expected 'classical', 'local' or 'global', got 'x'$"):
        sc.simulate("paper-sim", controller="x")
    with raises(r"^mode: expected 'continuous' or 'sampled', got 'x'$"):
        sc.simulate("paper-sim", controller="local", mode="x")


def test_reference_frame():
    with raises(r"^reference: expected 'local_world_aligned', 'local' or 'world', got 'LWA'$"):
        sc.Robot.planar6().frame_jacobian(sc.PLANAR6_Q0, "tcp", "LWA")
