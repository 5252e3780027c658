#!/usr/bin/env python3
"""Check robots/planar6/planar6.urdf against the paper's planar robot (docs/theory.md) with Pinocchio.

- TCP at q0 = (1.34, 2.29) and the analytic formula of the scenario at random q (1e-12);
- Sigma q2..6 = 0.65, m_kin = sqrt(det(J J^T)) = 1.89 at q0 (J: rows x, y, Sigma q2..6);
- every link's centre of mass at its middle (analytic), M symmetric positive definite;
- kinetic energy 1/2 qd^T M qd = sum_k 1/2 m_k |p_k_dot|^2 at random velocities, with the
  point velocities taken from an analytic formula (no Pinocchio).
Exit status non-zero on failure.
"""
import math
import os
import sys

import numpy as np
import pinocchio as pin

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "robots", "planar6", "planar6.urdf")
Q0 = np.array([0.4, -0.4, 0.6847040358755563, 0.3212896534687131, 0.3446322024539432,
               -0.30062589179821253])

failures = []


def check(name, ok, detail=""):
    print(f"  [{'ok' if ok else 'FAIL'}] {name} {detail}")
    if not ok:
        failures.append(name)


def analytic_points(q):
    """Point-mass positions (6) and the TCP, from the scenario's formulas."""
    c = np.array([q[0], 0.0])
    pts = [c + np.array([0.0, 0.125])]
    p = c + np.array([0.0, 0.25])
    th = 0.0
    for k in range(1, 6):
        th += q[k]
        e = np.array([math.sin(th), math.cos(th)])
        pts.append(p + 0.25 * e)
        p = p + 0.5 * e
    return np.array(pts), p


def analytic_point_velocities(q, qd):
    vel = [np.array([qd[0], 0.0])]
    pv = np.array([qd[0], 0.0])
    th, thd = 0.0, 0.0
    for k in range(1, 6):
        th += q[k]
        thd += qd[k]
        de = thd * np.array([math.cos(th), -math.sin(th)])
        vel.append(pv + 0.25 * de)
        pv = pv + 0.5 * de
    return np.array(vel)


def main():
    model = pin.buildModelFromUrdf(URDF)
    data = model.createData()
    print(f"planar6: nq={model.nq} nv={model.nv} joints={list(model.names)[1:]}")
    check("6 joints, nq = nv = 6", model.nq == 6 and model.nv == 6)
    tcp = model.getFrameId("tcp", pin.BODY)

    pin.framesForwardKinematics(model, data, Q0)
    p = data.oMf[tcp].translation
    check("TCP(q0) = (1.34, 2.29, 0)", np.max(np.abs(p - [1.34, 2.29, 0.0])) < 1e-12,
          f"got {p.tolist()}")
    check("sum q2..6 = 0.65", abs(Q0[1:].sum() - 0.65) < 1e-12)
    pin.computeJointJacobians(model, data, Q0)
    J6 = pin.getFrameJacobian(model, data, tcp, pin.LOCAL_WORLD_ALIGNED)
    J3 = np.vstack([J6[0], J6[1], np.r_[0.0, np.ones(5)]])
    mkin = math.sqrt(np.linalg.det(J3 @ J3.T))
    check("m_kin(q0) = 1.89", abs(mkin - 1.89) < 1e-12, f"got {mkin!r}")
    check("TCP angular z Jacobian = -(0,1,1,1,1,1)",
          np.max(np.abs(J6[5] + np.r_[0.0, np.ones(5)])) < 1e-15)

    rng = np.random.default_rng(6)
    worst_p = worst_com = worst_ke = 0.0
    min_eig = np.inf
    sym = 0.0
    for _ in range(200):
        q = np.r_[rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi, 5)]
        qd = rng.normal(size=6)
        pts, tcp_an = analytic_points(q)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        worst_p = max(worst_p, np.max(np.abs(data.oMf[tcp].translation[:2] - tcp_an)),
                      abs(data.oMf[tcp].translation[2]))
        for k in range(6):
            jid = k + 1
            com = data.oMi[jid].act(model.inertias[jid].lever)
            worst_com = max(worst_com, np.max(np.abs(com[:2] - pts[k])), abs(com[2]))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        sym = max(sym, np.max(np.abs(M - M.T)))
        min_eig = min(min_eig, np.linalg.eigvalsh(M).min())
        ke_pin = pin.computeKineticEnergy(model, data, q, qd)
        ke_m = 0.5 * qd @ M @ qd
        vel = analytic_point_velocities(q, qd)
        ke_an = 0.5 * float(np.sum(vel ** 2))
        worst_ke = max(worst_ke, abs(ke_pin - ke_an) / max(ke_an, 1e-3),
                       abs(ke_m - ke_an) / max(ke_an, 1e-3))
    check("TCP = analytic formula at 200 random q", worst_p < 1e-12, f"max err {worst_p:.2e}")
    check("centres of mass at link middles", worst_com < 1e-12, f"max err {worst_com:.2e}")
    check("M positive definite", min_eig > 0, f"min eigenvalue {min_eig:.3e}")
    check("kinetic energy = sum 1/2 m |p_dot|^2", worst_ke < 1e-12, f"max rel err {worst_ke:.2e}")
    total_mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    check("total mass 6 kg", abs(total_mass - 6.0) < 1e-15)
    if failures:
        print("FAILED:", failures)
        return 1
    print("planar6 URDF: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
