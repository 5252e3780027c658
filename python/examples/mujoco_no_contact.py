"""No contact, no model error: the controller on MuJoCo against Strata's own simulator.

    python python/examples/mujoco_no_contact.py [OUT_DIR]    (needs `pip install mujoco`)

The paper's planar robot with its five levels (`paper-sim`, 5 s) and the Panda with hand
pose, elbow height and posture (the hierarchy of `python/tests/robots.py`, 5 s from the
ready pose), each with the three laws. Reference: `strata_control.simulate` in sampled
mode (the controller at 1 kHz, its torque held over one RK4 step of 1 ms). MuJoCo: the
same controller (`Scenario.controller`) on `MujocoPlant` (checked against Strata's model)
with MuJoCo's `rk4` at 1 ms (the same integration: the difference is round-off, and for
the planar robot the 1e-12 inertia floor its point masses need), its semi-implicit
`euler` at 1 ms and at 0.5 ms with the torque held over two steps (first order: the
difference halves with the step, the integrator's error and not the model's).
Writes OUT_DIR/report.md and OUT_DIR/no_contact.png.
"""
from __future__ import annotations

import os
import sys

import numpy as np

import strata_control as sc
from strata_control.mujoco import MujocoPlant, run_closed_loop

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
FLOOR = 1e-12  # kg, kg·m²: the planar robot's point masses (see MujocoPlant)

DURATION = 5.0
PERIOD = 1e-3


def paper_sim() -> tuple[sc.Scenario, str, float]:
    with open(os.path.join(ROOT, "crates/strata-sim/scenarios/paper-sim.toml")) as f:
        text = f.read()
    for old, new in (("duration = 10.0", f"duration = {DURATION}"),
                     ('mode = "continuous"', 'mode = "sampled"'),
                     ("substeps = 1", "substeps = 1\nlog_every = 1")):
        if old not in text:
            raise RuntimeError(f"paper-sim.toml changed: {old!r} not found")
        text = text.replace(old, new)
    return sc.Scenario.from_toml(text, origin="paper-sim (5 s, sampled)"), \
        os.path.join(ROOT, "robots/planar6/planar6.urdf"), FLOOR


PANDA_TOML = f"""
name = "panda-3-levels"
duration = {DURATION}
mode = "sampled"
controllers = ["classical", "local", "global"]
[robot]
urdf = "robots/third_party/panda/panda.urdf"
locks = {{ panda_finger_joint1 = 0.0 }}
[initial]
q = {PANDA_READY.tolist()}
[rates]
control = 1000.0
substeps = 1
log_every = 1
[global_tank]
initial = 1.5
max = 3.0
min = 0.15
[[levels]]
name = "hand"
damping = {{ ratio = 0.7 }}
[[levels.tasks]]
kind = "pose"
frame = "panda_hand"
stiffness = [400.0, 300.0, 500.0]
rotational_stiffness = 20.0
target = [0.45, 0.1, 0.45]
target_rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
[[levels]]
name = "elbow"
damping = [[10.0]]
drift_gain = 5.0
tank = {{ initial = 1.0, max = 2.0, min = 0.1 }}
[[levels.tasks]]
kind = "position"
frame = "panda_link4"
axes = ["z"]
stiffness = 100.0
target = [0.55]
[[levels]]
name = "posture"
damping = {{ ratio = 0.7 }}
drift_gain = 5.0
tank = {{ initial = 0.5, max = 1.0, min = 0.05 }}
[[levels.tasks]]
kind = "joints"
joints = "all"
stiffness = 10.0
target = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]
"""


def panda3() -> tuple[sc.Scenario, str, float]:
    """The hierarchy of `robots.panda_hierarchy` as a scenario file."""
    return sc.Scenario.from_toml(PANDA_TOML, base=ROOT, origin="panda-3-levels"), \
        os.path.join(ROOT, "robots/third_party/panda/panda.urdf"), 0.0


SCENARIOS = {"planar6": paper_sim, "panda": panda3}
LOCKS = {"planar6": {}, "panda": {"panda_finger_joint1": 0.0}}


def strata_reference(scen, law):
    res = sc.simulate(scen, law)
    n = scen.robot.nv
    assert res["t"].shape == (int(round(DURATION / PERIOD)) + 1,)
    return np.column_stack([res[f"q_{i + 1}"] for i in range(n)])


def mujoco_run(scen, urdf, floor, locks, law, integrator, hold=1):
    plant = MujocoPlant(scen.robot, urdf, locks, timestep=PERIOD / hold,
                        integrator=integrator, inertia_floor=floor)
    ctrl = scen.controller(law)
    assert abs(ctrl.period - PERIOD) < 1e-15, ctrl.period
    qs, _ = run_closed_loop(plant, ctrl, scen.q0, scen.qd0, int(round(DURATION / PERIOD)),
                            hold=hold)
    return qs


def compare(robot: str, law: str) -> dict:
    """Largest joint differences over the run (rad, m for the planar robot's joint 1)
    and the difference over time for each MuJoCo integrator."""
    scen, urdf, floor = SCENARIOS[robot]()
    ref = strata_reference(scen, law)
    out = {"moved": float(np.max(np.abs(ref - ref[0]))),
           "t": np.arange(len(ref)) * PERIOD}
    for key, integrator, hold in (("rk4", "rk4", 1), ("euler", "euler", 1),
                                  ("euler_half", "euler", 2)):
        diff = np.max(np.abs(mujoco_run(scen, urdf, floor, LOCKS[robot], law, integrator,
                                        hold) - ref), axis=1)
        out[key], out[key + "_t"] = float(np.max(diff)), diff
    return out


def main() -> None:
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "out", "mujoco_no_contact")
    os.makedirs(out_dir, exist_ok=True)
    lines = [__doc__.split("\n\n", 1)[1].strip(), "",
             "| robot | law | joints move up to | RK4 1 ms | Euler 1 ms | Euler 0.5 ms | ratio |",
             "|---|---|---|---|---|---|---|"]
    results = {}
    for robot in SCENARIOS:
        for law in ("classical", "local", "global"):
            c = results[(robot, law)] = compare(robot, law)
            lines.append(f"| {robot} | {law} | {c['moved']:.2f} | {c['rk4']:.1e} | "
                         f"{c['euler']:.1e} | {c['euler_half']:.1e} | "
                         f"{c['euler'] / c['euler_half']:.2f} |")
    text = "# MuJoCo against Strata, no contact\n\n" + "\n".join(lines) + "\n"
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(text)
    print(text)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, robot in zip(axes, SCENARIOS):
        for i, law in enumerate(("classical", "local", "global")):
            c = results[(robot, law)]
            for key, style in (("rk4", "-"), ("euler", "--"), ("euler_half", ":")):
                ax.semilogy(c["t"], np.maximum(c[key + "_t"], 1e-17), style, color=f"C{i}",
                            label=f"{law}, {key.replace('_half', ' 0.5 ms')}")
        ax.set_ylabel(f"{robot}: max |Δq| (rad, m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    axes[1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "no_contact.png"), dpi=120)


if __name__ == "__main__":
    main()
