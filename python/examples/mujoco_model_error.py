"""Model error on MuJoCo: the Panda's plant carries a 1 kg payload at the hand and viscous
joint friction that the controller does not know.

    python python/examples/mujoco_model_error.py [OUT_DIR]   (needs `pip install mujoco`)

Controller (the nominal Panda, fingers locked): hand pose, elbow height, posture (the
hierarchy of `python/tests/robots.py`), 1 kHz, torque held. Plant: `MujocoPlant` built
from the same URDF and checked against the controller's model, then rebuilt with a 1 kg
point-like payload 10 cm beyond the hand flange and joint damping 0.5 N·m·s/rad on every
joint (`implicitfast`, 1 ms), which the check is skipped for (it would, rightly, fail).
5 s from the ready pose, for the three laws, and the same run on the exact plant.

What is measured per control period (MuJoCo quantities after `mj_step`, at the state the
step started from): the tanks; the task errors; the controller's port
p_k = τₖᵀΔq − ΔV_ctrl + ΔS (V_ctrl: the gravity potential of the controller's model,
S: its storage), which its port guard keeps ≤ 0 whatever the plant does; and the plant's
audit with the energy it really has: B = KE + (V_plant − V_ctrl) + S (V_plant − V_ctrl: the
payload's potential, which the controller does not compensate), whose per-period change
is p_k + W_friction,k + e_k (W_friction = qfrc_damperᵀΔq, e_k MuJoCo's integrator
residual). Writes OUT_DIR/report.md and OUT_DIR/model_error.png.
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
HAND_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
PERIOD, DURATION = 1e-3, 5.0
PAYLOAD, FRICTION = 1.0, 0.5


def hierarchy() -> sc.Hierarchy:
    return sc.Hierarchy([
        sc.Level(sc.Pose("panda_hand", np.diag([400.0, 300.0, 500.0]), 20.0,
                         [0.45, 0.1, 0.45], HAND_DOWN), damping_ratio=0.7, name="hand"),
        sc.Level(sc.Position("panda_link4", 100.0, "z", [0.55]), damping=[[10.0]],
                 drift_gain=5.0, tank=sc.Tank(max=2.0, min=0.1, initial=1.0), name="elbow"),
        sc.Level(sc.Joints("all", 10.0, [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]),
                 damping_ratio=0.7, drift_gain=5.0,
                 tank=sc.Tank(max=1.0, min=0.05, initial=0.5), name="posture"),
    ], global_tank=sc.Tank(max=3.0, min=0.15, initial=1.5))


def perturb(spec) -> None:
    body = spec.body("panda_hand").add_body(name="payload", pos=[0.0, 0.0, 0.1])
    body.explicitinertial = True
    body.mass = PAYLOAD
    body.inertia = [1e-4, 1e-4, 1e-4]
    for joint in spec.joints:
        damping = np.zeros_like(joint.damping)
        damping[0] = FRICTION
        joint.damping = damping


def run(law: str, model_error: bool, duration: float = DURATION) -> dict[str, np.ndarray]:
    robot = sc.Robot.from_urdf(URDF, locks=LOCKS)
    MujocoPlant(robot, URDF, LOCKS)  # the nominal model: checked (raises on disagreement)
    plant = MujocoPlant(robot, URDF, LOCKS, timestep=PERIOD,
                        edit=perturb if model_error else None,
                        check_states=0 if model_error else 20)
    d = plant.data
    ctrl = sc.Controller(robot, hierarchy(), law=law, period=PERIOD)
    plant.set_state(Q0, np.zeros(robot.nv))
    steps = int(round(duration / PERIOD))
    out = {k: np.zeros(steps) for k in ("t", "S", "tank", "KE", "Vp", "Vc", "Wf", "tdq")}
    out["error"] = np.zeros((steps, 3))
    for k in range(steps):
        q = plant.q
        tau = ctrl.sample(q, plant.qd)
        rep = ctrl.report()  # S at the sample, before the tanks advance
        ctrl.advance()
        plant.step(tau)
        dq = plant.q - q
        out["t"][k], out["S"][k], out["tank"][k] = k * PERIOD, rep.storage, rep.tank_total
        out["Vp"][k], out["KE"][k] = d.energy
        out["Vc"][k] = robot.potential_energy(q)
        out["Wf"][k] = d.qfrc_damper[plant.dof_index] @ dq
        out["tdq"][k] = tau @ dq
        out["error"][k] = rep.error
    return out


def audit(r: dict[str, np.ndarray]) -> dict[str, float]:
    port = r["tdq"][:-1] - np.diff(r["Vc"]) + np.diff(r["S"])
    b = r["KE"] + (r["Vp"] - r["Vc"]) + r["S"]
    e = np.diff(r["KE"] + r["Vp"]) - r["tdq"][:-1] - r["Wf"][:-1]
    a = r["KE"] + r["S"]  # the audit that ignores the payload
    return {"port_max": float(np.max(port)), "port_sum": float(np.sum(port)),
            "B_excess": float(np.max(np.diff(b) - r["Wf"][:-1] - np.maximum(e, 0.0))),
            "A_rise": float(np.max(a - np.minimum.accumulate(a))),
            "Wf": float(np.sum(r["Wf"])), "e_pos": float(np.sum(np.maximum(e, 0.0))),
            "injected": float(np.sum(r["tdq"])), "dS": float(r["S"][-1] - r["S"][0]),
            "tank_min": float(np.min(r["tank"]))}


def report(results: dict, out_dir: str) -> str:
    lines = ["# The Panda on MuJoCo with model error (1 kg payload, joint friction)", "",
             __doc__.split("\n\n", 1)[1].strip(), "",
             "| law | plant | max p_k (J) | Σ τᵀΔq (J) | ΔS (J) | W_friction (J) | "
             "max ΔB − W_f − e⁺ (J) | rise of KE + S (J) | tanks min (J) | final errors "
             "(hand, elbow m, posture rad) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (law, err), r in results.items():
        a = audit(r)
        tanks = "–" if law == "classical" else f"{a['tank_min']:.3f}"
        errs = ", ".join(f"{x:.3g}" for x in r["error"][-1])
        lines.append(f"| {law} | {'payload + friction' if err else 'exact'} | "
                     f"{a['port_max']:.1e} | {a['injected']:.3f} | {a['dS']:.3f} | "
                     f"{a['Wf']:.3f} | {a['B_excess']:.1e} | {a['A_rise']:.3f} | {tanks} | "
                     f"{errs} |")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(text)
    return text


def figure(results: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, ((law, err), r) in enumerate(results.items()):
        style = "-" if err else ":"
        label = f"{law}, {'payload + friction' if err else 'exact'}"
        if law != "classical":
            axes[0].plot(r["t"], r["tank"], style, color=f"C{i // 2}", label=label)
        axes[1].plot(r["t"], r["error"][:, 0], style, color=f"C{i // 2}", label=label)
    axes[0].set_ylabel("tank energy, all tanks (J)")
    axes[1].set_ylabel("hand pose error (m, rad)")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[1].legend(loc="upper right", fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "out", "mujoco_model_error")
    os.makedirs(out_dir, exist_ok=True)
    results = {(law, err): run(law, err) for law in ("classical", "local", "global")
               for err in (False, True)}
    print(report(results, out_dir))
    figure(results, os.path.join(out_dir, "model_error.png"))


if __name__ == "__main__":
    main()
