"""One `Controller.step` call from Python against the Rust step and Pinocchio's
`computeAllTerms` called from Python, in the same run (BENCHMARKS.md, section Python).

    python python/bench/step_speed.py [--rounds 3] [--steps 20000] [--reference PATH]

The Python call overhead is measured in one process: the same compiled step looped inside
Rust (`Controller._time_steps`) against `ctrl.step(q, qd)` called from a Python loop, in
alternating rounds; the out-of-process figure is the `step_reference` binary.

Robots: the Panda (fingers locked) with the hand pose / elbow / posture hierarchy of the
tests, and the iCub torso and arms (17 DOF) with the experiment's hierarchy; the local
tank law at 1 kHz; the controller steps along the Rust benchmarks' moving path
(`q0 + 0.1 sin(ω_j t + j)`). The Rust step is timed by
`crates/strata-control/examples/step_reference.rs --time` (built in release mode, like
the wheel); Pinocchio's bundle (`pin.computeAllTerms`) on the same robot and path. Each
figure is the median over the rounds of the mean time per call.
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "python", "tests"))
sys.path.insert(0, os.path.join(ROOT, "tools", "pinocchio"))

import strata_control as sc  # noqa: E402
from robots import PANDA_READY, icub17, icub_hierarchy, icub_q0, panda, panda_hierarchy  # noqa: E402


def moving_states(q0, count=1000):
    """`common::moving_states` of the Rust benchmarks."""
    n = len(q0)
    j = np.arange(n)
    w = 2 * np.pi * (1 + j % 2)
    out = []
    for k in range(count):
        t = k * 1e-3
        out.append((np.ascontiguousarray(q0 + 0.1 * np.sin(w * t + j)),
                    np.ascontiguousarray(0.1 * w * np.cos(w * t + j))))
    return out


def time_python(ctrl, states, steps):
    m = len(states)
    step = ctrl.step
    t0 = time.perf_counter()
    for k in range(steps):
        q, qd = states[k % m]
        step(q, qd)
    return (time.perf_counter() - t0) / steps * 1e6


def time_pin(name, states, steps):
    import crosscheck
    import pinocchio as pin
    pr = crosscheck.PinRobot(name, crosscheck.ROBOTS[name])
    m, d = pr.model, pr.model.createData()
    conv = [(pr.q_pin(q), pr.v_pin(qd)) for q, qd in states]
    t0 = time.perf_counter()
    for k in range(steps):
        q, v = conv[k % len(conv)]
        pin.computeAllTerms(m, d, q, v)
    return (time.perf_counter() - t0) / steps * 1e6


def reference_binary(path):
    if path:
        return path
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "strata-control",
                    "--example", "step_reference"], cwd=ROOT, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    return os.path.join(target, "release", "examples", "step_reference")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--reference", help="the step_reference binary (default: cargo build)")
    args = ap.parse_args()
    binary = reference_binary(args.reference)
    cases = [("panda", "panda", panda, lambda r: panda_hierarchy(), lambda r: PANDA_READY),
             ("icub17", "icub17", icub17, icub_hierarchy, icub_q0)]
    print(f"{'robot':8s} {'Rust binary':>11s} {'Rust in-process':>15s} {'Python step':>12s} "
          f"{'overhead':>9s} {'pin computeAllTerms':>20s}   (µs per call, median of "
          f"{args.rounds} rounds)")
    for name, pin_name, make_robot, make_h, make_q0 in cases:
        robot = make_robot()
        states = moving_states(np.asarray(make_q0(robot), dtype=float))
        qs = np.array([q for q, _ in states])
        qds = np.array([qd for _, qd in states])
        rust, inproc, py, over, pn = [], [], [], [], []
        for _ in range(args.rounds):
            out = subprocess.run([binary, name, "local", "--time", str(args.steps)],
                                 check=True, capture_output=True, text=True).stdout
            rust.append(float(out))
            # Alternating batches of 1000 steps (one period of the path), so that both see
            # the same minute of this machine.
            c_rust = sc.Controller(robot, make_h(robot), law="local")
            c_py = sc.Controller(robot, make_h(robot), law="local")
            pairs = [(c_rust._time_steps(qs, qds, 1000), time_python(c_py, states, 1000))
                     for _ in range(max(1, args.steps // 1000))]
            inproc.append(statistics.median(a for a, _ in pairs))
            py.append(statistics.median(b for _, b in pairs))
            over.append(statistics.median(b - a for a, b in pairs))
            pn.append(time_pin(pin_name, states, args.steps))
        r, i, p, o, q = (statistics.median(x) for x in (rust, inproc, py, over, pn))
        print(f"{name:8s} {r:11.2f} {i:15.2f} {p:12.2f} {o:9.2f} {q:20.2f}")


if __name__ == "__main__":
    main()
