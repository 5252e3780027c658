#!/usr/bin/env python3
"""Cross-check Strata's rigid-body dynamics against Pinocchio.

For every robot configuration in ROBOTS:
  1. build the Pinocchio model (pin.buildModelFromUrdf: fixed base; pin.buildReducedModel
     to lock joints), with the configuration's gravity;
  2. draw random states (fixed seed): q uniform in the joint limits ([-pi, pi] for
     continuous joints or where a revolute joint has no usable limits), qd and qdd normal
     (sigma 1 rad/s, 1 rad/s^2; prismatic: min(1, half the range) m/s, m/s^2); the first
     state has qd = 0 (so C, Mdot, Jdot vanish);
  3. write the states file {"states": [{"q", "qd", "qdd"}], "frames": [...]} in Strata's
     joint order (taken from `strata dynamics --list-joints`);
  4. run `strata dynamics --urdf FILE [--lock J=V ...] [--gravity gx,gy,gz] --states F
     [--frame NAME ...]` and read its JSON (stdout, layout in ARCHITECTURE.md);
  5. compare, printing one table per robot, and exit non-zero if any error > --tol (1e-9).

Error measure, for every quantity A (matrix, vector, or scalar) and every state:
      rel(A) = ||A_strata - A_pin||_F / max(||A_pin||_F, 1e-3)
(the Frobenius norm; absolute error below a reference norm of 1e-3, so quantities that
vanish, e.g. C at qd = 0, are compared absolutely). The table shows the maximum over the
states and the state index where it occurs.

Pinocchio quantities (in Pinocchio's joint order, then permuted into Strata's by joint
name): M = pin.crba (upper triangle, symmetrized), C = pin.computeCoriolisMatrix,
Mdot = C + C^T, g = pin.computeGeneralizedGravity, rnea = pin.rnea(q, qd, qdd),
kinetic = pin.computeKineticEnergy, potential = pin.computePotentialEnergy,
J = pin.getFrameJacobian(LOCAL_WORLD_ALIGNED) after computeJointJacobians +
updateFramePlacements, Jdot = pin.getFrameJacobianTimeVariation(LOCAL_WORLD_ALIGNED) after
computeJointJacobiansTimeVariation, placement = data.oMf[frame].homogeneous.
Continuous joints: an angle in Strata, (cos, sin) in Pinocchio's q (converted here).

Before comparing, the script checks Pinocchio against itself (reported as "self-check"):
Jdot (LWA and LOCAL) against a central finite difference of J along qd, Mdot = C + C^T
against a finite difference of M along qd, C against the Christoffel-symbol matrix
C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k from finite differences of M,
C qd + g = rnea(q, qd, 0), kinetic = 1/2 qd^T M qd, and potential = -sum_i m_i g . c_i.

Joint order rule (Strata's, used for the states file, the fixtures, and checked against
`--list-joints`): depth-first (pre-order) traversal of the URDF kinematic tree from the
root link; at each link its child joints are visited in the order in which the <joint>
elements appear in the URDF file; a joint is appended when visited, then its child link's
subtree is traversed; fixed joints, locked joints and mimic joints are not appended (their
subtrees are still traversed).

Mimic joints: robots with `mimic=True` are built with pin.buildModelFromUrdf(path,
mimic=True), whose reduced model has the followers' motion in the columns of their
sources (q_follower = multiplier * q_source + offset); the other robots lock every
mimic joint (Strata's locks of a source lock its followers too).

Modes:
  crosscheck.py [--robots a,b] [--strata PATH]      live comparison against Strata
  crosscheck.py --write-fixtures DIR                  write DIR/<robot>.json (no Strata)
  crosscheck.py --self-check-only                     only Pinocchio's self-consistency
"""
import argparse
import json
import math
import os
import shutil
import shlex
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pinocchio as pin

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SEED = 20170101
G_DEFAULT = [0.0, 0.0, -9.81]

ICUB_KEEP = (["torso_pitch", "torso_roll", "torso_yaw"]
             + [f"{s}_{j}" for s in ("l", "r")
                for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                          "wrist_prosup", "wrist_pitch", "wrist_yaw")])
# Every other movable joint of icub.urdf, locked at 0 (legs and neck).
ICUB_LOCKED = ([f"{s}_{j}" for s in ("l", "r")
                for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch",
                          "ankle_roll")]
               + ["neck_pitch", "neck_roll", "neck_yaw"])

ROBOTS = {
    "planar6": dict(
        urdf="robots/planar6/planar6.urdf", locks={}, gravity=[0.0, -9.81, 0.0],
        frames=["tcp", "link3"], dof=6,
        # state 1 is at the scenario's q0 (TCP (1.34, 2.29)), with random qd, qdd
        q_at={1: [0.4, -0.4, 0.6847040358755563, 0.3212896534687131,
                  0.3446322024539432, -0.30062589179821253]}),
    "ur5": dict(
        urdf="robots/third_party/ur5/ur5_robot.urdf", locks={}, gravity=None,
        frames=["tool0", "forearm_link"], dof=6),
    "panda": dict(
        urdf="robots/third_party/panda/panda.urdf",
        locks={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}, gravity=None,
        frames=["panda_hand", "panda_link4"], dof=7),
    "icub17": dict(
        urdf="robots/third_party/icub/icub.urdf",
        locks={j: 0.0 for j in ICUB_LOCKED}, gravity=None,
        frames=["l_hand", "r_hand", "chest"], dof=17, keep=ICUB_KEEP,
        chains={"l_hand": 10, "r_hand": 10}),
    "talos_arm": dict(
        urdf="robots/third_party/talos_left_arm/talos_left_arm.urdf",
        locks={"gripper_left_joint": 0.0}, gravity=None,
        frames=["gripper_left_base_link", "arm_left_4_link"], dof=6),
    # Synthetic: continuous joints (one locked at 0.3), unaligned axes, a massless link,
    # a branched tree whose file order differs from Pinocchio's, gravity off the axes.
    "tree8": dict(
        urdf="robots/tree8/tree8.urdf", locks={"lockme": 0.3},
        gravity=[1.2, -2.0, -9.5], frames=["left_tip", "right_tip", "l2", "r_after"],
        dof=8),
    # Mimic joints (pin.buildModelFromUrdf(..., mimic=True)): the Panda with its fingers
    # free (panda_finger_joint2 follows panda_finger_joint1), and the synthetic mimic6
    # (followers on the source's chain, on other branches, with multipliers and offsets).
    "panda_mimic": dict(
        urdf="robots/third_party/panda/panda.urdf", locks={}, gravity=None, mimic=True,
        frames=["panda_leftfinger", "panda_rightfinger", "panda_hand"], dof=8),
    "mimic6": dict(
        urdf="robots/mimic6/mimic6.urdf", locks={}, gravity=[0.5, 1.0, -9.7], mimic=True,
        frames=["tip3", "tip5", "l6", "l2"], dof=3),
}


# --------------------------------------------------------------------------- URDF tree
class UrdfJoint:
    def __init__(self, el):
        self.name = el.get("name")
        self.type = el.get("type")
        self.parent = el.find("parent").get("link")
        self.child = el.find("child").get("link")
        lim = el.find("limit")
        self.lower = float(lim.get("lower", 0.0)) if lim is not None else 0.0
        self.upper = float(lim.get("upper", 0.0)) if lim is not None else 0.0
        mimic = el.find("mimic")
        # A <mimic> on a fixed joint means nothing (Strata and Pinocchio ignore it).
        self.mimics = mimic.get("joint") if mimic is not None and self.type != "fixed" \
            else None


def parse_urdf(path):
    root = ET.parse(path).getroot()
    links = [l.get("name") for l in root.findall("link")]
    joints = [UrdfJoint(j) for j in root.findall("joint")]
    children = {l: [] for l in links}
    child_links = set()
    for j in joints:
        if j.type not in ("revolute", "continuous", "prismatic", "fixed"):
            raise SystemExit(f"{path}: joint {j.name}: unsupported type {j.type}")
        children[j.parent].append(j)
        child_links.add(j.child)
    roots = [l for l in links if l not in child_links]
    if len(roots) != 1:
        raise SystemExit(f"{path}: expected one root link, found {roots}")
    return roots[0], children, {j.name: j for j in joints}


def strata_joint_order(path, locks, mimic=False):
    """Strata's joint order: see the module docstring. With `mimic`, joints carrying a
    <mimic> are not coordinates (they follow their source)."""
    root, children, joints = parse_urdf(path)
    for name in locks:
        if name not in joints or joints[name].type == "fixed":
            raise SystemExit(f"{path}: cannot lock {name}: not a movable joint")
    order = []

    def visit(link):
        for j in children[link]:
            follower = mimic and j.mimics is not None
            if j.type != "fixed" and j.name not in locks and not follower:
                order.append(j.name)
            visit(j.child)

    visit(root)
    return order, joints


def movable_path(path, link):
    """Movable joints on the path from the root link to `link`."""
    _, children, joints = parse_urdf(path)
    parent_joint = {j.child: j for j in joints.values()}
    out = []
    while link in parent_joint:
        j = parent_joint[link]
        if j.type != "fixed":
            out.append(j.name)
        link = j.parent
    return out[::-1]


# ------------------------------------------------------------------------ Pinocchio side
class PinRobot:
    def __init__(self, name, cfg):
        self.name = name
        self.cfg = cfg
        self.urdf = os.path.join(ROOT, cfg["urdf"])
        self.locks = dict(cfg["locks"])
        self.gravity = list(cfg["gravity"] or G_DEFAULT)
        self.frames = list(cfg["frames"])
        self.mimic = bool(cfg.get("mimic", False))
        self.order, self.urdf_joints = strata_joint_order(self.urdf, self.locks, self.mimic)
        # Mimic joints: follower -> (source, multiplier, offset). The reference is the
        # model with every joint free, evaluated on q_follower = m q_source + o and
        # reduced (P below): Pinocchio 4.1's own mimic=True model agrees with that for M,
        # g, rnea, J and placements, but its computeCoriolisMatrix and
        # getFrameJacobianTimeVariation fail Mdot = C + C^T and Jdot = dJ/dt
        # (self_check_native shows both).
        self.followers = {}
        if self.mimic:
            for el in ET.parse(self.urdf).getroot().findall("joint"):
                mim = el.find("mimic")
                if mim is not None and el.get("type") != "fixed":
                    self.followers[el.get("name")] = (
                        mim.get("joint"), float(mim.get("multiplier", 1.0)),
                        float(mim.get("offset", 0.0)))
            self.native = pin.buildModelFromUrdf(self.urdf, mimic=True)
            self.native.gravity.linear = np.array(self.gravity, dtype=float)

        full = pin.buildModelFromUrdf(self.urdf)
        lock_ids = []
        qref = pin.neutral(full)
        for jn, val in self.locks.items():
            jid = full.getJointId(jn)
            jm = full.joints[jid]
            if jm.nq == 2:
                qref[jm.idx_q:jm.idx_q + 2] = [math.cos(val), math.sin(val)]
            else:
                qref[jm.idx_q] = val
            lock_ids.append(jid)
        if lock_ids:
            self.model = pin.buildReducedModel(full, sorted(lock_ids), qref)
        else:
            self.model = full
        self.model.gravity.linear = np.array(self.gravity, dtype=float)
        m = self.model
        pin_names = [n for n in list(m.names)[1:] if n not in self.followers]
        if sorted(pin_names) != sorted(self.order):
            raise SystemExit(f"{name}: joint sets differ: pinocchio {pin_names}, "
                             f"strata rule {self.order}")
        self.set_order(self.order)
        self.frame_ids = {}
        for fname in self.frames:
            if not m.existFrame(fname, pin.BODY):
                raise SystemExit(f"{name}: no link frame {fname}")
            self.frame_ids[fname] = m.getFrameId(fname, pin.BODY)

    def set_order(self, order):
        """The map from an ordering of the coordinates (Strata's joint names) to
        Pinocchio's model: P (Pinocchio v x Strata q) with P[v_j, i] = 1 for the joint of
        coordinate i and, for a mimic joint j following coordinate i, its multiplier (the
        Pinocchio model of a mimic robot has every joint free, and the states move along
        q_j = multiplier * q_i + offset)."""
        m = self.model
        self.order = list(order)
        index = {jn: i for i, jn in enumerate(self.order)}
        self.P = np.zeros((m.nv, len(self.order)))
        self.qinfo = []     # (idx_q, nq, Strata index, multiplier, offset) per joint
        for jn in list(m.names)[1:]:
            jm = m.joints[m.getJointId(jn)]
            assert jm.nv == 1, (jn, jm.shortname())
            if jn in index:
                i, mult, off = index[jn], 1.0, 0.0
            else:
                src, mult, off = self.followers[jn]
                i = index[src]
            self.P[jm.idx_v, i] = mult
            self.qinfo.append((jm.idx_q, jm.nq, i, mult, off))
        assert sorted(np.nonzero(self.P)[0].tolist()) == list(range(m.nv))

    # Conversions Strata <-> Pinocchio ------------------------------------------------
    def q_pin(self, q):
        out = np.zeros(self.model.nq)
        for iq, nq, i, mult, off in self.qinfo:
            val = mult * q[i] + off
            if nq == 2:
                out[iq:iq + 2] = [math.cos(val), math.sin(val)]
            else:
                out[iq] = val
        return out

    def v_pin(self, v):
        return self.P @ np.asarray(v, dtype=float)

    def mat(self, A):   # Pinocchio v x v -> Strata n x n: P^T A P
        return self.P.T @ A @ self.P

    def vec(self, a):
        return self.P.T @ a

    def cols(self, J):  # 6 x v -> 6 x n: J P
        return J @ self.P

    # Random states ------------------------------------------------------------------
    def random_states(self, count):
        rng = np.random.default_rng(SEED + zlib.crc32(self.name.encode()))
        lo, hi, sd = [], [], []
        for jn in self.order:
            j = self.urdf_joints[jn]
            if j.type == "continuous" or not (j.upper > j.lower):
                a, b = -math.pi, math.pi
            else:
                a, b = j.lower, j.upper
            lo.append(a)
            hi.append(b)
            sd.append(min(1.0, 0.5 * (b - a)) if j.type == "prismatic" else 1.0)
        lo, hi, sd = map(np.array, (lo, hi, sd))
        states = []
        for k in range(count):
            q = rng.uniform(lo, hi)
            qd = rng.normal(size=len(lo)) * sd
            qdd = rng.normal(size=len(lo)) * sd
            if k == 0:
                qd[:] = 0.0
            if k in self.cfg.get("q_at", {}):
                q = np.array(self.cfg["q_at"][k], dtype=float)
            states.append(dict(q=q.tolist(), qd=qd.tolist(), qdd=qdd.tolist()))
        return states

    # Reference values ---------------------------------------------------------------
    def compute(self, state, local=False):
        m = self.model
        d = m.createData()
        q = self.q_pin(state["q"])
        v = self.v_pin(np.array(state["qd"]))
        a = self.v_pin(np.array(state["qdd"]))
        M = pin.crba(m, d, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(m, d, q, v).copy()
        g = pin.computeGeneralizedGravity(m, d, q).copy()
        tau = pin.rnea(m, d, q, v, a).copy()
        kinetic = float(pin.computeKineticEnergy(m, d, q, v))
        potential = float(pin.computePotentialEnergy(m, d, q))
        out = dict(M=self.mat(M), C=self.mat(C), Mdot=self.mat(C + C.T), g=self.vec(g),
                   rnea=self.vec(tau), kinetic=kinetic, potential=potential, frames={})
        d = m.createData()
        pin.computeJointJacobians(m, d, q)
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        pin.updateFramePlacements(m, d)
        for fname, fid in self.frame_ids.items():
            fr = dict(
                J=self.cols(pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)),
                Jdot=self.cols(pin.getFrameJacobianTimeVariation(
                    m, d, fid, pin.LOCAL_WORLD_ALIGNED)),
                placement=d.oMf[fid].homogeneous.copy())
            if local:
                fr["J_local"] = self.cols(pin.getFrameJacobian(m, d, fid, pin.LOCAL))
                fr["Jdot_local"] = self.cols(pin.getFrameJacobianTimeVariation(
                    m, d, fid, pin.LOCAL))
            out["frames"][fname] = fr
        return out

    def self_check_native(self, states):
        """Mimic robots: Pinocchio's mimic=True model against the reference (the free
        model reduced by P), per quantity the worst relative error. M, g, rnea, J and
        placements must agree; C and Jdot are printed for information."""
        nat = self.native
        d = nat.createData()
        must, info = {}, {}
        for st in states:
            ref = self.compute(st)
            q = np.zeros(nat.nq)
            idx = {jn: i for i, jn in enumerate(self.order)}
            for jn in self.order:
                jm = nat.joints[nat.getJointId(jn)]
                q[jm.idx_q] = st["q"][idx[jn]]
            perm = [nat.joints[nat.getJointId(jn)].idx_v for jn in self.order]
            v = np.zeros(nat.nv)
            a = np.zeros(nat.nv)
            v[perm] = st["qd"]
            a[perm] = st["qdd"]
            ix = np.ix_(perm, perm)
            M = pin.crba(nat, d, q).copy()
            M = (np.triu(M) + np.triu(M, 1).T)[ix]
            vals = dict(M=M, g=pin.computeGeneralizedGravity(nat, d, q)[perm],
                        rnea=pin.rnea(nat, d, q, v, a)[perm])
            C = pin.computeCoriolisMatrix(nat, d, q, v)[ix]
            pin.computeJointJacobians(nat, d, q)
            pin.computeJointJacobiansTimeVariation(nat, d, q, v)
            pin.updateFramePlacements(nat, d)
            for key, val in vals.items():
                must[key] = max(must.get(key, 0.0), rel(val, ref[key]))
            info["C"] = max(info.get("C", 0.0), rel(C, ref["C"]))
            for fn in self.frames:
                fid = nat.getFrameId(fn, pin.BODY)
                J = pin.getFrameJacobian(nat, d, fid, pin.LOCAL_WORLD_ALIGNED)[:, perm]
                Jd = pin.getFrameJacobianTimeVariation(
                    nat, d, fid, pin.LOCAL_WORLD_ALIGNED)[:, perm]
                fr = ref["frames"][fn]
                must["J"] = max(must.get("J", 0.0), rel(J, fr["J"]))
                must["placement"] = max(must.get("placement", 0.0),
                                        rel(d.oMf[fid].homogeneous, fr["placement"]))
                info["Jdot"] = max(info.get("Jdot", 0.0), rel(Jd, fr["Jdot"]))
        return ({f"pin mimic=True {k} = reference": v for k, v in must.items()},
                {f"pin mimic=True {k} vs reference (information)": v for k, v in info.items()})

    # Pinocchio against itself -------------------------------------------------------
    def self_check(self, states, h=1e-3):
        """Worst relative errors of Pinocchio's own identities. Derivatives by the
        fourth-order central difference f' = (8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / 12h
        along a tangent direction of the configuration space (pin.integrate)."""
        m = self.model
        d = m.createData()
        worst = {}

        def upd(key, val):
            worst[key] = max(worst.get(key, 0.0), val)

        def Mof(q):
            A = pin.crba(m, d, q).copy()
            return np.triu(A) + np.triu(A, 1).T

        def jac(q, fid, ref):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            return pin.getFrameJacobian(m, d, fid, ref).copy()

        def deriv(f, q, dv):
            at = lambda t: f(pin.integrate(m, q, t * dv))
            return (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h)

        for st in states:
            q = self.q_pin(st["q"])
            v = self.v_pin(np.array(st["qd"]))
            for fname, fid in self.frame_ids.items():
                for ref, tag in ((pin.LOCAL_WORLD_ALIGNED, "LWA"), (pin.LOCAL, "LOCAL")):
                    pin.computeJointJacobiansTimeVariation(m, d, q, v)
                    pin.updateFramePlacements(m, d)
                    Jd = pin.getFrameJacobianTimeVariation(m, d, fid, ref).copy()
                    fd = deriv(lambda x: jac(x, fid, ref), q, v)
                    upd(f"Jdot {tag} = d/dt J (FD)", rel(Jd, fd))
            M = Mof(q)
            C = pin.computeCoriolisMatrix(m, d, q, v).copy()
            upd("C + C^T = d/dt M (FD)", rel(C + C.T, deriv(Mof, q, v)))
            n = m.nv
            dM = np.array([deriv(Mof, q, np.eye(n)[k]) for k in range(n)])
            # Christoffel symbols of the first kind: C_ij = sum_k G_ijk v_k.
            Cc = 0.5 * (np.einsum("kij,k->ij", dM, v) + np.einsum("jik,k->ij", dM, v)
                        - np.einsum("ijk,k->ij", dM, v))
            upd("C = Christoffel C (FD of M)", rel(C, Cc))
            g = pin.computeGeneralizedGravity(m, d, q).copy()
            upd("C qd + g = rnea(q, qd, 0)", rel(C @ v + g, pin.rnea(m, d, q, v, np.zeros(n))))
            upd("kinetic = 1/2 qd^T M qd",
                rel(pin.computeKineticEnergy(m, d, q, v), 0.5 * v @ M @ v))
            # The conversion layer (Strata order, continuous angles): J columns and g as
            # derivatives of the placements and of the potential w.r.t. Strata's q_i.
            ref = self.compute(st)
            qs = np.array(st["q"], dtype=float)
            nS = len(qs)

            def placements(qstrata):
                pin.framesForwardKinematics(m, d, self.q_pin(qstrata))
                return {fn: d.oMf[fid].homogeneous.copy() for fn, fid in self.frame_ids.items()}

            def potential(qstrata):
                return float(pin.computePotentialEnergy(m, d, self.q_pin(qstrata)))

            def sderiv(f, i):
                e = np.eye(nS)[i]
                at = lambda t: f(qs + t * e)
                return (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h)

            Jfd = {fn: np.zeros((6, nS)) for fn in self.frame_ids}
            for i in range(nS):
                e = np.eye(nS)[i]
                P = {t: placements(qs + t * h * e) for t in (-2, -1, 1, 2)}
                for fn in self.frame_ids:
                    dH = (8 * (P[1][fn] - P[-1][fn]) - (P[2][fn] - P[-2][fn])) / (12 * h)
                    R = ref["frames"][fn]["placement"][:3, :3]
                    W = dH[:3, :3] @ R.T
                    Jfd[fn][:3, i] = dH[:3, 3]
                    Jfd[fn][3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
            for fn in self.frame_ids:
                upd("J (Strata order) = d placement/dq (FD)", rel(ref["frames"][fn]["J"], Jfd[fn]))
            gfd = np.array([sderiv(potential, i) for i in range(nS)])
            upd("g (Strata order) = dV/dq (FD)", rel(ref["g"], gfd))
            qd_s = np.array(st["qd"])
            upd("kinetic = 1/2 qd^T M qd (Strata order)",
                rel(ref["kinetic"], 0.5 * qd_s @ ref["M"] @ qd_s))
            pin.forwardKinematics(m, d, q)
            pot = 0.0
            for i in range(1, m.njoints):
                com = d.oMi[i].act(m.inertias[i].lever)
                pot -= m.inertias[i].mass * float(m.gravity.linear @ com)
            upd("potential = -sum m g.c", rel(pin.computePotentialEnergy(m, d, q), pot))
        return worst


def rel(a, b):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-3))


def to_json(x):
    if isinstance(x, dict):
        return {k: to_json(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (list, tuple)):
        return [to_json(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x)
    return x


# --------------------------------------------------------------------------- Strata side
def strata_base_args(strata, rob):
    args = shlex.split(strata) + ["dynamics", "--urdf", rob.urdf]
    for jn, val in rob.locks.items():
        args += ["--lock", f"{jn}={val!r}"]
    return args


def run(args):
    res = subprocess.run(args, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"`{' '.join(args)}` exited {res.returncode}:\n{res.stderr}")
    return res.stdout


def compare(rob, ours, theirs, table):
    """Fill table[key] = (max rel err, state index)."""
    def upd(key, val, k):
        if key not in table or val > table[key][0] or math.isnan(val):
            table[key] = (val, k)

    for k, (p, s) in enumerate(zip(ours, theirs)):
        for key in ("M", "C", "g", "rnea", "Mdot", "kinetic", "potential"):
            upd(key, rel(s[key], p[key]) if key in s else math.inf, k)
        sf = s.get("frames", {})
        for fname in rob.frames:
            for key in ("J", "Jdot", "placement"):
                val = rel(sf[fname][key], p["frames"][fname][key]) \
                    if fname in sf and key in sf[fname] else math.inf
                upd(f"{key}[{fname}]", val, k)


def print_table(title, rows, tol):
    print(title)
    print(f"  {'quantity':40s} {'max rel err':>12s}  {'state':>5s}")
    bad = 0
    for key, (val, k) in rows.items():
        ok = val <= tol
        bad += not ok
        where = f"{k:5d}" if k >= 0 else "    -"
        print(f"  {key:40s} {val:12.3e}  {where}  {'ok' if ok else 'FAIL'}")
    return bad


def live(rob, args, workdir):
    strata = args.strata
    base = strata_base_args(strata, rob)
    listed = [l.strip() for l in run(base + ["--list-joints"]).splitlines() if l.strip()]
    if listed != rob.order:
        print(f"  WARNING: strata --list-joints order {listed} differs from the rule's "
              f"{rob.order}; using Strata's")
        rob.set_order(listed)
    states = rob.random_states(args.num_states)
    sfile = os.path.join(workdir, f"{rob.name}.states.json")
    with open(sfile, "w") as f:
        json.dump(dict(states=states, frames=rob.frames), f)
    cmd = list(base)
    if rob.cfg["gravity"] is not None:
        # `--gravity=...` so that a leading minus sign is not taken for an option
        cmd += ["--gravity=" + ",".join(repr(float(x)) for x in rob.gravity)]
    cmd += ["--states", sfile]
    for fname in rob.frames:
        cmd += ["--frame", fname]
    out = run(cmd)
    with open(os.path.join(workdir, f"{rob.name}.strata.json"), "w") as f:
        f.write(out)
    res = json.loads(out)
    problems = []
    if res.get("joints") != rob.order:
        problems.append(f"output joints {res.get('joints')} != {rob.order}")
    if list(res.get("frames", [])) != rob.frames:
        problems.append(f"output frames {res.get('frames')} != {rob.frames}")
    if len(res.get("states", [])) != len(states):
        problems.append(f"{len(res.get('states', []))} output states for {len(states)}")
    ours = [rob.compute(s) for s in states]
    table = {}
    compare(rob, ours, res.get("states", []), table)
    return table, problems, len(states)


def write_fixture(rob, outdir, count):
    states = rob.random_states(count)
    out_states = []
    for s in states:
        ref = rob.compute(s, local=True)
        out_states.append(dict(q=s["q"], qd=s["qd"], qdd=s["qdd"], **ref))
    doc = dict(
        robot=rob.name,
        generator=f"tools/pinocchio/crosscheck.py --write-fixtures (pin {pin.__version__})",
        urdf=rob.cfg["urdf"], locks=rob.locks, gravity=rob.gravity,
        tolerance=1e-9, joints=rob.order, frames=rob.frames, states=out_states)
    path = os.path.join(outdir, f"{rob.name}.json")
    with open(path, "w") as f:
        json.dump(to_json(doc), f, separators=(",", ":"))
        f.write("\n")
    return path, os.path.getsize(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", default=",".join(ROBOTS),
                    help=f"comma-separated subset of {','.join(ROBOTS)}")
    ap.add_argument("--strata", default=os.path.join(ROOT, "target", "release", "strata"),
                    help="the strata binary (or a command line, split like a shell)")
    ap.add_argument("--num-states", type=int, default=60)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--self-check-tol", type=float, default=1e-7,
                    help="tolerance of the finite-difference self-checks")
    ap.add_argument("--self-check-states", type=int, default=10)
    ap.add_argument("--write-fixtures", metavar="DIR")
    ap.add_argument("--fixture-states", type=int, default=5)
    ap.add_argument("--self-check-only", action="store_true")
    ap.add_argument("--check-fixtures", metavar="DIR",
                    help="compare DIR/<robot>.json (fixtures) against Pinocchio")
    ap.add_argument("--keep", metavar="DIR", help="keep states/outputs files in DIR")
    args = ap.parse_args()

    names = [n for n in args.robots.split(",") if n]
    for n in names:
        if n not in ROBOTS:
            ap.error(f"unknown robot {n}")
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}")
    failures = 0
    robots = []
    for n in names:
        rob = PinRobot(n, ROBOTS[n])
        cfg = rob.cfg
        assert len(rob.order) == cfg["dof"], (n, rob.order)
        if "keep" in cfg:
            assert sorted(cfg["keep"]) == sorted(rob.order), (n, rob.order)
        for link, cnt in cfg.get("chains", {}).items():
            path = [j for j in movable_path(rob.urdf, link) if j not in rob.locks]
            assert len(path) == cnt, (link, path)
        robots.append(rob)
        print(f"\n== {n}: {rob.cfg['urdf']}, {len(rob.order)} dof, gravity {rob.gravity}")
        print(f"   joints (Strata order): {' '.join(rob.order)}")
        print(f"   Pinocchio order:       {' '.join(list(rob.model.names)[1:])}")
        if rob.locks:
            print(f"   locked: {' '.join(f'{k}={v}' for k, v in rob.locks.items())}")
        sc_states = rob.random_states(args.self_check_states)
        sc = rob.self_check(sc_states)
        failures += print_table(f"   self-check of Pinocchio ({len(sc_states)} states, "
                                f"finite differences, tol {args.self_check_tol:g}):",
                                dict((k, (v, -1)) for k, v in sc.items()),
                                args.self_check_tol)
        if rob.mimic:
            must, info = rob.self_check_native(sc_states)
            failures += print_table(f"   Pinocchio's mimic=True model against the reduced "
                                    f"free model (tol {args.tol:g}):",
                                    dict((k, (v, -1)) for k, v in must.items()), args.tol)
            for k, v in info.items():
                print(f"  {k:40s} {v:12.3e}")

    if args.self_check_only:
        return 1 if failures else 0

    if args.write_fixtures:
        os.makedirs(args.write_fixtures, exist_ok=True)
        print()
        for rob in robots:
            path, size = write_fixture(rob, args.write_fixtures, args.fixture_states)
            print(f"wrote {path} ({size / 1024:.0f} KiB)")
            if size > 300 * 1024:
                print("  FAIL: fixture larger than 300 KiB")
                failures += 1
        return 1 if failures else 0

    if args.check_fixtures:
        for rob in robots:
            path = os.path.join(args.check_fixtures, f"{rob.name}.json")
            with open(path) as f:
                fx = json.load(f)
            problems = []
            for key, want in (("urdf", rob.cfg["urdf"]), ("locks", rob.locks),
                              ("gravity", rob.gravity), ("joints", rob.order),
                              ("frames", rob.frames)):
                if fx.get(key) != want:
                    problems.append(f"{key}: {fx.get(key)} != {want}")
            ours = [rob.compute(st) for st in fx["states"]]
            table = {}
            compare(rob, ours, fx["states"], table)
            print()
            bad = print_table(f"== fixture {path} ({len(ours)} states) vs Pinocchio:",
                              table, args.tol)
            for p in problems:
                print(f"  FAIL: {p}")
            failures += bad + len(problems)
        return 1 if failures else 0

    if not os.path.exists(shlex.split(args.strata)[0]):
        print(f"\nstrata binary {args.strata} not found", file=sys.stderr)
        return 2
    workdir = args.keep or tempfile.mkdtemp(prefix="strata-crosscheck-")
    os.makedirs(workdir, exist_ok=True)
    summary = []
    for rob in robots:
        print()
        try:
            table, problems, count = live(rob, args, workdir)
        except (RuntimeError, json.JSONDecodeError, KeyError, TypeError) as e:
            print(f"== {rob.name}: FAIL: {e}")
            failures += 1
            summary.append((rob.name, "FAIL (error)"))
            continue
        bad = print_table(f"== {rob.name} vs Strata ({count} states, tol {args.tol:g}):",
                          table, args.tol)
        for p in problems:
            print(f"  FAIL: {p}")
        bad += len(problems)
        failures += bad
        summary.append((rob.name, "ok" if bad == 0 else f"FAIL ({bad})"))
    print("\nsummary: " + ", ".join(f"{n} {s}" for n, s in summary))
    if failures or args.keep:
        print(f"states and Strata outputs kept in {workdir}")
    else:
        shutil.rmtree(workdir, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
