"""`Controller.step` from Python equals the Rust controller on the same inputs, bit for
bit: the hierarchies built in Python (the paper's two presets, on the planar robot and the
iCub upper body, and a Panda hierarchy) against the ones built in Rust by
`crates/strata-control/examples/step_reference.rs` (`presets::paper_simulation_levels`,
`presets::experiment_levels`, and the same Panda levels written in Rust), stepped
on the same sequence of states. τ, the storage and the tank energy after every step are
compared as IEEE-754 bit patterns."""
import os
import shutil
import subprocess

import numpy as np
import pytest

import strata_control as sc
from conftest import ROOT, record
from robots import PANDA_READY, icub17, icub_hierarchy, icub_q0, panda, panda_hierarchy

STEPS = 600


@pytest.fixture(scope="module")
def reference_binary():
    """The Rust reference: `$STRATA_STEP_REFERENCE`, else built with cargo."""
    path = os.environ.get("STRATA_STEP_REFERENCE")
    if path:
        return path
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo not found (set STRATA_STEP_REFERENCE to the step_reference binary)")
    # The test profile: `cargo test --workspace` has built the crates with it already.
    subprocess.run([cargo, "build", "--quiet", "--profile", "test", "-p", "strata-control", "--example",
                    "step_reference"], cwd=ROOT, check=True)
    meta = subprocess.run([cargo, "metadata", "--format-version", "1", "--no-deps"],
                          cwd=ROOT, check=True, capture_output=True, text=True).stdout
    import json
    target = json.loads(meta)["target_directory"]
    return os.path.join(target, "debug", "examples", "step_reference")


def trajectory(q0: np.ndarray, steps: int, h: float = 1e-3):
    """A smooth trajectory around q0: q = q0 + a sin(ω t + φ), per joint."""
    n = len(q0)
    a = 0.1 + 0.075 * (np.arange(n) % 3)
    w = 2.0 + 0.7 * np.arange(n)
    phi = 0.3 * np.arange(n)
    t = h * np.arange(steps)[:, None]
    q = q0 + a * np.sin(w * t + phi)
    qd = a * w * np.cos(w * t + phi)
    return q, qd


def run_rust(binary, robot, law, q, qd):
    lines = "\n".join(" ".join(repr(float(x)) for x in np.concatenate([a, b]))
                      for a, b in zip(q, qd)) + "\n"
    out = subprocess.run([binary, robot, law], input=lines, capture_output=True, text=True,
                         check=True).stdout
    return np.array([[int(w, 16) for w in line.split()] for line in out.splitlines()],
                    dtype=np.uint64)


CASES = {
    "planar6": (sc.Robot.planar6, lambda r: sc.Hierarchy.paper_simulation(),
                lambda r: sc.PLANAR6_Q0),
    "panda": (panda, lambda r: panda_hierarchy(), lambda r: PANDA_READY),
    "icub17": (icub17, icub_hierarchy, icub_q0),
}


@pytest.mark.parametrize("law", ["classical", "local", "global"])
@pytest.mark.parametrize("robot_name", list(CASES))
def test_step_equals_rust(reference_binary, robot_name, law):
    make_robot, make_hierarchy, make_q0 = CASES[robot_name]
    robot = make_robot()
    q, qd = trajectory(np.asarray(make_q0(robot)), STEPS)
    ctrl = sc.Controller(robot, make_hierarchy(robot), law=law)
    rows = []
    for qk, qdk in zip(q, qd):
        tau = ctrl.step(qk, qdk)
        rep = ctrl.report()
        rows.append(np.concatenate([tau, [rep.storage, rep.tank_total]]))
    ours = np.array(rows)
    theirs = run_rust(reference_binary, robot_name, law, q, qd)
    assert theirs.shape == ours.shape
    bits = ours.view(np.uint64)
    mismatched = int(np.count_nonzero(bits != theirs))
    diff = float(np.max(np.abs(ours - theirs.view(np.float64))))
    record(f"step {robot_name:7s} {law:9s}",
           f"{STEPS} steps, {mismatched} of {bits.size} values differ in bits, max |diff| {diff:.1e}")
    assert mismatched == 0, f"max difference {diff}"
    # The run did something: the torques vary and, for the tank laws, the tanks moved.
    assert np.ptp(ours[:, 0]) > 1e-3
    if law != "classical":
        assert np.ptp(ours[:, -1]) > 1e-6
