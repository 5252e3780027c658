"""The Panda on MuJoCo pressing on a table, released, then pushed at the elbow; the
interaction port audited from MuJoCo's own energies and constraint forces.

    python python/examples/mujoco_contact.py [OUT_DIR]      (needs `pip install mujoco`)

Plant: `strata_control.mujoco.MujocoPlant` (the Panda URDF, fingers locked, checked
against Strata's model at start-up), `implicitfast` at 1 ms, plus a 1.5 cm sphere at the
hand's TCP and a table (box, top at z = 0.40 m) with MuJoCo's default contact (friction
1, soft constraint). Controller at 1 kHz (zero-order hold): hand position (level 1, its
set-point 5 cm below the table top), elbow height, posture (levels 2, 3, with
tanks). At 2.0 s the set-point moves 15 cm above the table (release); from 3.0 to 3.3 s
a 30 N push along +y acts on link 4. Laws: classical, local, global.

The audit (per control period k, everything read from MuJoCo after `mj_step`, i.e. at the
state the step started from): A = KE + S (MuJoCo's kinetic energy, the controller's
storage S), the work of the contact forces W_c = Σ qfrc_constraintᵀ Δq and of the push
W_e = Σ Q_eᵀ Δq (Q_e: `mj_applyFT` of the push at link 4's centre of mass), and MuJoCo's
integrator residual e_k = ΔKE + ΔV − (τ + qfrc_constraint + Q_e)ᵀ Δq (V: MuJoCo's
potential). Port passivity: over any interval, the rise of A is at most W_c + W_e + Σe⁺
over it; the port excess is the largest rise of A − W_c − W_e − Σe⁺ over any interval
(≤ 0 up to rounding: passive). Per sample, A's change less the work and e_k is
τₖᵀΔq − ΔV + ΔS, the controller's discrete port inequality evaluated on MuJoCo's motion
(≤ 0 for the tank laws by their port guard). The release (a set-point the user
commands) changes S by itself: the audit is restarted there. Writes OUT_DIR/report.md and OUT_DIR/contact.png.
"""
from __future__ import annotations

import os
import sys

import numpy as np

import strata_control as sc
from strata_control.mujoco import MujocoPlant

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
URDF = os.path.join(ROOT, "robots", "third_party", "panda", "panda.urdf")
LOCKS = {"panda_finger_joint1": 0.0}
Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PERIOD, DURATION = 1e-3, 5.0
TABLE_TOP, RADIUS = 0.40, 0.015
PRESS = [0.45, 0.0, TABLE_TOP - 0.05]
LIFT = [0.45, 0.0, TABLE_TOP + 0.15]
RELEASE, PUSH = 2.0, (3.0, 3.3)
PUSH_FORCE = np.array([0.0, 30.0, 0.0])


def hierarchy() -> sc.Hierarchy:
    return sc.Hierarchy([
        sc.Level(sc.Position("panda_hand_tcp", 500.0, "xyz", PRESS), damping_ratio=0.7,
                 name="hand"),
        sc.Level(sc.Position("panda_link4", 100.0, "z", [0.55]), damping=[[10.0]],
                 drift_gain=5.0, tank=sc.Tank(max=2.0, min=0.1, initial=1.0), name="elbow"),
        sc.Level(sc.Joints("all", 10.0), damping_ratio=0.7, drift_gain=5.0,
                 tank=sc.Tank(max=1.0, min=0.05, initial=0.5), name="posture"),
    ], global_tank=sc.Tank(max=3.0, min=0.15, initial=1.5))


def add_table(spec) -> None:
    import mujoco
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=[0.3, 0.3, 0.02], pos=[0.45, 0.0, TABLE_TOP - 0.02])
    spec.body("panda_hand_tcp").add_geom(name="tip", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                         size=[RADIUS, 0.0, 0.0])


def run(law: str, duration: float = DURATION) -> dict[str, np.ndarray]:
    """One run; per control period: t, A, S, KE, V, tank_total, W_c, W_e, e, the contact
    normal force, the task errors per level, and the release index."""
    import mujoco
    robot = sc.Robot.from_urdf(URDF, locks=LOCKS)
    plant = MujocoPlant(robot, URDF, LOCKS, timestep=PERIOD, edit=add_table)
    m, d = plant.model, plant.data
    link4 = m.body("panda_link4").id
    ctrl = sc.Controller(robot, hierarchy(), law=law, period=PERIOD, q0=Q0)
    plant.set_state(Q0, np.zeros(robot.nv))
    steps = int(round(duration / PERIOD))
    keys = ("t", "A", "S", "KE", "V", "tank", "Wc", "We", "e", "force")
    out = {k: np.zeros(steps) for k in keys}
    out["error"] = np.zeros((steps, 3))
    release = int(round(RELEASE / PERIOD))
    f6, qfrc = np.zeros(6), np.zeros(m.nv)
    for k in range(steps):
        t = k * PERIOD
        if k == release:
            ctrl.set_target(0, 0, LIFT)
        q = plant.q
        tau = ctrl.sample(q, plant.qd)
        rep = ctrl.report()
        ctrl.advance()
        pushing = PUSH[0] <= t < PUSH[1]
        d.xfrc_applied[link4, :3] = PUSH_FORCE if pushing else 0.0
        plant.step(tau)  # data now holds forces, contacts and energy of state k
        dq = plant.q - q
        qc = d.qfrc_constraint[plant.dof_index]
        qe = np.zeros(robot.nv)
        if pushing:
            qfrc[:] = 0.0
            mujoco.mj_applyFT(m, d, PUSH_FORCE, np.zeros(3), d.xipos[link4], link4, qfrc)
            qe = qfrc[plant.dof_index]
        normal = 0.0
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f6)
            normal += f6[0]
        out["t"][k], out["S"][k], out["tank"][k] = t, rep.storage, rep.tank_total
        out["V"][k], out["KE"][k] = d.energy
        out["A"][k] = out["KE"][k] + rep.storage
        out["Wc"][k], out["We"][k], out["force"][k] = qc @ dq, qe @ dq, normal
        out["e"][k] = -(tau + qc + qe) @ dq  # completed below with ΔKE + ΔV
        out["error"][k] = rep.error
    kinetic_v = out["KE"] + out["V"]
    out["e"][:-1] += np.diff(kinetic_v)
    out["e"][-1] = 0.0
    out["release"] = np.array([release])
    return out


def audit(r: dict[str, np.ndarray]) -> dict[str, float]:
    """The largest rise of y = A − W_c − W_e − Σe⁺ over any interval inside a segment
    (before, after the release): ≤ 0 up to rounding is port passivity."""
    k = int(r["release"][0])
    excess = 0.0
    for a, b in ((0, k), (k, len(r["t"]))):
        work = np.concatenate([[0.0], np.cumsum((r["Wc"] + r["We"])[a:b - 1])])
        tol = np.concatenate([[0.0], np.cumsum(np.maximum(r["e"][a:b - 1], 0.0))])
        y = r["A"][a:b] - work - tol
        excess = max(excess, float(np.max(y - np.minimum.accumulate(y))))
    # The controller's discrete port, with MuJoCo's Δq and potential: τᵀΔq − ΔV + ΔS.
    port = np.diff(r["A"]) - (r["Wc"] + r["We"] + r["e"])[:-1]
    port[k - 1] = -np.inf  # the commanded release
    return {"excess": excess, "port_max": float(np.max(port)),
            "e_pos": float(np.sum(np.maximum(r["e"], 0.0))),
            "e_neg": float(np.sum(np.minimum(r["e"], 0.0))),
            "Wc": float(np.sum(r["Wc"])), "We": float(np.sum(r["We"])),
            "force_peak": float(np.max(r["force"])), "tank_min": float(np.min(r["tank"]))}


def report(results: dict[str, dict], out_dir: str) -> str:
    lines = ["# The Panda on MuJoCo: table contact, release, elbow push", "",
             __doc__.split("\n\n", 1)[1].strip(), "",
             "| law | port excess (J) | max τᵀΔq − ΔV + ΔS (J) | Σe⁺, Σe⁻ (J) | W_contact (J) | W_push (J) | "
             "contact peak (N) | tanks min (J) | final errors (hand m, elbow m, posture "
             "rad) |", "|---|---|---|---|---|---|---|---|---|"]
    for law, r in results.items():
        a = audit(r)
        err = ", ".join(f"{x:.3g}" for x in r["error"][-1])
        tanks = "–" if law == "classical" else f"{a['tank_min']:.3f}"
        lines.append(f"| {law} | {a['excess']:.2e} | {a['port_max']:.1e} | "
                     f"{a['e_pos']:.1e}, {a['e_neg']:.3f} | "
                     f"{a['Wc']:.3f} | {a['We']:.3f} | {a['force_peak']:.1f} | "
                     f"{tanks} | {err} |")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(text)
    return text


def figure(results: dict[str, dict], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for law, r in results.items():
        k = int(r["release"][0])
        w = np.concatenate([[0.0], np.cumsum(r["Wc"] + r["We"])[:-1]])
        rise = r["A"] - r["A"][0] - w
        rise[k:] = r["A"][k:] - r["A"][k] - (w[k:] - w[k])
        axes[0].plot(r["t"], rise, label=law)
        if law != "classical":  # no tanks
            axes[1].plot(r["t"], r["tank"], label=law, color=f"C{list(results).index(law)}")
        axes[2].plot(r["t"], r["force"], label=law)
    axes[0].set_ylabel("A − W since 0 s / the release (J)")
    axes[1].set_ylabel("tank energy, all tanks (J)")
    axes[2].set_ylabel("contact normal force (N)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "out", "mujoco_contact")
    os.makedirs(out_dir, exist_ok=True)
    results = {law: run(law) for law in ("classical", "local", "global")}
    print(report(results, out_dir))
    figure(results, os.path.join(out_dir, "contact.png"))


if __name__ == "__main__":
    main()
