#!/usr/bin/env python3
"""Test aid: a stand-in for `strata dynamics` computed with Pinocchio.

It implements the `strata dynamics` CLI contract (ARCHITECTURE.md) that crosscheck.py drives, so the cross-check
harness can be tested before (or independently of) the Rust binary:

  fake_strata.py dynamics --urdf FILE [--lock J=V ...] [--gravity gx,gy,gz]
                 (--list-joints | --states FILE [--frame NAME ...])

FAKE_STRATA_PERTURB=eps adds eps to every entry of C (to see the harness fail).
  python tools/pinocchio/crosscheck.py --strata "python tools/pinocchio/fake_strata.py"
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import crosscheck as cc  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("command", choices=["dynamics"])
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--lock", action="append", default=[])
    ap.add_argument("--gravity")
    ap.add_argument("--list-joints", action="store_true")
    ap.add_argument("--states")
    ap.add_argument("--frame", action="append", default=[])
    a = ap.parse_args()
    locks = {}
    for item in a.lock:
        k, v = item.split("=", 1)
        locks[k] = float(v)
    gravity = [float(x) for x in a.gravity.split(",")] if a.gravity else None
    cfg = dict(urdf=os.path.abspath(a.urdf), locks=locks, gravity=gravity, frames=a.frame)
    rob = cc.PinRobot("fake", cfg)
    if a.list_joints:
        print("\n".join(rob.order))
        return 0
    with open(a.states) as f:
        states = json.load(f)["states"]
    eps = float(os.environ.get("FAKE_STRATA_PERTURB", "0"))
    out = []
    for st in states:
        r = rob.compute(st)
        r["C"] = r["C"] + eps
        out.append(r)
    json.dump(cc.to_json(dict(joints=rob.order, frames=rob.frames, states=out)), sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
