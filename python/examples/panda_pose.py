"""A Franka Panda with three priority levels, written as a new user would: end-effector
pose first, elbow height second, a posture last; local energy tanks keep the lower levels
passive. The loop is ours: the controller samples at 1 kHz and the robot is simulated by
RK4 with the package's forward dynamics; halfway through, the hand target moves.

    python python/examples/panda_pose.py [OUTPUT.png]
"""
import os
import sys

import numpy as np

import strata_control as sc

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "..", "robots", "third_party", "panda", "panda.urdf")

# The arm, with the fingers locked.
robot = sc.Robot.from_urdf(URDF, locks={"panda_finger_joint1": 0.0,
                                        "panda_finger_joint2": 0.0})
print(robot, robot.joint_names)

q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])   # "ready"
qd = np.zeros(robot.nv)
hand_down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])

hierarchy = sc.Hierarchy([
    # 1: the hand's pose (position 500 N/m, orientation 30 Nm/rad), damping ratio 0.7.
    sc.Level(sc.Pose("panda_hand", 500.0, 30.0, target=[0.5, 0.0, 0.4],
                     target_rotation=hand_down), damping_ratio=0.7, name="hand pose"),
    # 2: the elbow (link 4) stays high, in the hand task's null space.
    sc.Level(sc.Position("panda_link4", 200.0, axes="z", target=[0.6]),
             damping_ratio=0.7, drift_gain=5.0, tank=sc.Tank(max=2.0, min=0.1),
             name="elbow"),
    # 3: every joint towards the ready posture (target: its value at q0).
    sc.Level(sc.Joints("all", 10.0), damping_ratio=0.7, drift_gain=5.0,
             tank=sc.Tank(max=2.0, min=0.1), name="posture"),
])
ctrl = sc.Controller(robot, hierarchy, law="local", period=1e-3, q0=q)


def rk4(q, qd, tau, h):
    def f(q, qd):
        return qd, robot.forward_dynamics(q, qd, tau)
    k1 = f(q, qd)
    k2 = f(q + 0.5 * h * k1[0], qd + 0.5 * h * k1[1])
    k3 = f(q + 0.5 * h * k2[0], qd + 0.5 * h * k2[1])
    k4 = f(q + h * k3[0], qd + h * k3[1])
    return (q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


t_log, err_log, tank_log = [], [], []
for k in range(3000):
    t = k * ctrl.period
    if k == 1500:
        ctrl.set_target(0, 0, [0.4, 0.2, 0.5])        # level 0, task 0: the hand position
    tau = ctrl.step(q, qd)
    rep = ctrl.report()
    t_log.append(t)
    err_log.append(rep.error.copy())
    tank_log.append(rep.tank.copy())
    q, qd = rk4(q, qd, tau, ctrl.period)

hand = robot.frame_placement(q, "panda_hand")
print(f"hand at {np.round(hand[:3, 3], 4)} (target [0.4, 0.2, 0.5]), "
      f"elbow height {robot.frame_placement(q, 'panda_link4')[2, 3]:.4f} m (target 0.6)")
print("final errors per level:", np.array2string(err_log[-1], precision=4))
print("tank energies (J):", np.array2string(tank_log[-1], precision=4))

if len(sys.argv) > 1:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    a.semilogy(t_log, np.maximum(np.array(err_log), 1e-12), label=ctrl.level_names)
    a.set_ylabel("task error")
    a.legend()
    b.plot(t_log, np.array(tank_log)[:, 1:], label=ctrl.level_names[1:])
    b.set_ylabel("tank energy (J)")
    b.set_xlabel("t (s)")
    b.legend()
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=120)
    print(f"wrote {sys.argv[1]}")
