"""The rest of the API: the energy report, reset, set-points between steps, scenarios
and `simulate` (log columns as in log.csv, the summary, the GIL released)."""
import threading
import time

import numpy as np
import pytest

import strata_control as sc

SMALL = """
name = "push"
duration = 0.4
controllers = ["classical", "local"]
[robot]
builtin = "paper-planar6"
[[levels]]
name = "tcp"
damping = { ratio = 0.7 }
[[levels.tasks]]
kind = "position"
frame = "tcp"
axes = ["x", "y"]
stiffness = [20.0, 40.0]
target = [1.5, 2.0]
[[levels]]
name = "posture"
damping = 0.5
drift_gain = 10.0
tank = { initial = 0.5, max = 1.0, min = 0.05 }
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 5.0
[[external]]
start = 0.1
end = 0.3
frame = "tcp"
force = [0.0, -5.0, 0.0]
"""


def test_report_arrays():
    ctrl = sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="local")
    ctrl.step(sc.PLANAR6_Q0, np.full(6, 0.1))
    rep = ctrl.report()
    for name in ("kinetic", "potential", "tank", "tank_rate", "level_energy", "beta",
                 "alpha", "error", "deviation"):
        arr = getattr(rep, name)
        assert arr.dtype == np.float64 and arr.shape == (5,), name
    assert rep.rank.dtype == np.int64 and list(rep.rank) == [2, 1, 1, 1, 1]
    np.testing.assert_allclose(rep.level_energy, rep.kinetic + rep.potential + rep.tank,
                               rtol=1e-15)
    assert rep.tank[0] == 0.0 and rep.tank[1:].min() > 0.0
    assert rep.potential_total == pytest.approx(rep.potential.sum(), rel=1e-15)
    assert rep.storage == pytest.approx(rep.potential_total + rep.tank_total
                                        + rep.port_reserve, rel=1e-15)
    assert rep.global_tank is None and rep.torque.shape == (6,)
    g = sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="global")
    g.step(sc.PLANAR6_Q0, np.zeros(6))
    assert g.report().global_tank["energy"] == pytest.approx(0.91)


def test_reset_repeats_the_first_step():
    ctrl = sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="global")
    first = ctrl.step(sc.PLANAR6_Q0, np.zeros(6))
    for k in range(50):
        ctrl.step(sc.PLANAR6_Q0 + 0.01 * k, np.full(6, 0.2))
    ctrl.reset()
    again = ctrl.step(sc.PLANAR6_Q0, np.zeros(6))
    assert np.array_equal(first, again)


def test_set_target_moves_the_torque():
    ctrl = sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="classical")
    before = ctrl.step(sc.PLANAR6_Q0, np.zeros(6))
    ctrl.set_target(0, 0, [1.34, 2.29])   # the TCP's own position: level 1 at rest
    after = ctrl.step(sc.PLANAR6_Q0, np.zeros(6))
    assert not np.allclose(before, after)
    assert ctrl.report().error[0] == pytest.approx(0.0, abs=1e-12)


def test_scenario_properties_and_controller():
    s = sc.Scenario.load("paper-sim")
    assert "paper-sim" in sc.EMBEDDED_SCENARIOS
    assert s.name == "paper-sim" and s.duration == 10.0 and s.mode == "continuous"
    assert s.controllers == ["classical", "local", "global"]
    assert s.level_names[0] == "TCP x, y" and s.control_rate == 1000.0
    np.testing.assert_array_equal(s.q0, sc.PLANAR6_Q0)
    ctrl = s.controller("local")
    ours = sc.Controller(sc.Robot.planar6(), sc.Hierarchy.paper_simulation(), law="local")
    for k in range(20):
        q = sc.PLANAR6_Q0 + 0.01 * k
        assert np.array_equal(ctrl.step(q, np.zeros(6)), ours.step(q, np.zeros(6)))


def test_simulate_log_and_summary():
    s = sc.Scenario.from_toml(SMALL)
    run = sc.simulate(s, controller="local", mode="sampled")
    head = ["t", "kinetic", "total", "ext_work", "tank_global"]
    per_level = ["kinetic_{}", "potential_{}", "tank_{}", "level_{}", "error_{}",
                 "deviation_{}", "beta_{}", "alpha_{}", "rank_{}"]
    expected = head + [c.format(i) for i in (1, 2) for c in per_level] \
        + [f"{v}_{j}" for v in ("q", "qd", "tau") for j in range(1, 7)]
    assert run.columns[:len(expected)] == expected
    assert "audit" in run.columns and run.data.shape == (len(run["t"]), len(run.columns))
    assert run["t"][0] == 0.0 and run["t"][-1] == pytest.approx(0.4, abs=0.011)
    assert run.summary["mode"] == "sampled" and run.mode == "sampled"
    assert run.summary["ext_work"] != 0.0           # the push did work
    assert run.summary["max_energy_increase"] < 1e-6  # and the tank law stayed passive
    assert len(run.summary["levels"]) == 2


def test_simulate_releases_the_gil():
    s = sc.Scenario.from_toml(SMALL.replace("duration = 0.4", "duration = 10.0"))
    done = threading.Event()
    ticks = []

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    sc.simulate(s, controller="local")
    elapsed = time.perf_counter() - start
    done.set()
    t.join()
    during = [x for x in ticks if start < x < start + elapsed]
    # The other thread ran all along (about one tick per ms), not only after the run.
    assert elapsed > 0.05 and len(during) > 0.3 * elapsed / 0.0011


def test_tanks_argument():
    robot, h = sc.Robot.planar6(), sc.Hierarchy.paper_simulation()
    tanks = [None] + [sc.Tank(max=2.0, min=0.1, initial=1.0 + i) for i in range(4)]
    with pytest.raises(sc.StrataError, match=r"^invalid parameter: level 4 \(q1\) tank: .*\(got E_init 3, E_max 2, E_min 0.1\)$"):
        sc.Controller(robot, h, law="local", tanks=tanks)   # E_init above E_max
    tanks = [None] + [sc.Tank(max=2.0, min=0.1, initial=0.5 + 0.25 * i) for i in range(4)]
    local = sc.Controller(robot, h, law="local", tanks=tanks)
    local.sample(sc.PLANAR6_Q0, np.zeros(6))
    assert list(local.report().tank) == [0.0, 0.5, 0.75, 1.0, 1.25]
    glob = sc.Controller(robot, h, law="global", tanks=sc.Tank(max=3.0, min=0.2, initial=2.5))
    glob.sample(sc.PLANAR6_Q0, np.zeros(6))
    assert glob.report().global_tank["energy"] == 2.5
    with pytest.raises(sc.StrataError, match=r"^tanks: expected one entry per level \(5\), got 2$"):
        sc.Controller(robot, h, law="local", tanks=[None, None])
    with pytest.raises(sc.StrataError, match=r"^tanks: the classical law has no tanks$"):
        sc.Controller(robot, h, law="classical", tanks=[None] * 5)
