"""MuJoCo as the plant: a MuJoCo model built from the URDF the controller uses, checked
against Strata's model before anything runs.

    import strata_control as sc
    from strata_control.mujoco import MujocoPlant, run_closed_loop
    urdf, locks = "robots/third_party/panda/panda.urdf", {"panda_finger_joint1": 0.0}
    robot = sc.Robot.from_urdf(urdf, locks=locks)
    plant = MujocoPlant(robot, urdf, locks)      # raises AgreementError if they disagree
    plant.set_state(q, qd); plant.step(tau); q, qd = plant.q, plant.qd   # Strata's order
    qs, taus = run_closed_loop(plant, controller, q0, qd0, steps=5000)

`mujoco` (the PyPI package) is an optional dependency: it is imported when a plant or a
model is built, and its absence raises an `ImportError` that says how to install it.

The model (`mjcf_spec`): the URDF with its `<visual>` and `<collision>` elements removed
(meshes are not needed: the plant has no contact unless geometry is added), loaded by
MuJoCo's URDF compiler with the URDF inertias kept exactly (`inertiafromgeom="false"`,
`balanceinertia="false"`, `fusestatic="false"`: every link stays a body, so every link
frame can be compared); joint limits, damping, armature and friction off; one `motor`
actuator per coordinate of q (gear 1, no control limit unless ``effort_limits``);
gravity the Strata robot's; timestep and integrator as asked; the energy flag on.

Locked joints (Strata's ``locks``) become fixed joints whose origin carries the locked
position; mimic joints that the locks do not remove are rejected (MuJoCo couples joints
only through soft equality constraints, which would not be Strata's exact reduction).

The start-up check (`check_agreement`): at random states, Strata's M(q), g(q), C(q, q̇)q̇
and every link placement against MuJoCo's `mj_fullM`, `qfrc_bias` (with q̇ = 0: g) and
body poses (`xpos`, `xmat`), relative to the size of each quantity; a disagreement above
the tolerance (1e-9) raises `AgreementError` naming the quantity, the state and the error.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Callable, Mapping

import numpy as np

from ._native import Robot

INTEGRATORS = ("euler", "implicitfast", "implicit", "rk4")


class AgreementError(ValueError):
    """Strata's model and MuJoCo's disagree (joint set, frame set, M, g, C q̇ or a link
    placement above the tolerance), or the URDF cannot be turned into an equivalent
    MuJoCo model (an unremoved mimic joint)."""


def _mujoco() -> Any:
    try:
        import mujoco  # noqa: PLC0415 (optional dependency, imported lazily)
    except ImportError as exc:  # pragma: no cover - exercised when mujoco is absent
        raise ImportError(
            "strata_control.mujoco needs the optional dependency `mujoco` "
            "(the PyPI package): pip install mujoco") from exc
    return mujoco


# --------------------------------------------------------------------------- URDF

def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix_rpy(rot: np.ndarray) -> np.ndarray:
    pitch = math.atan2(-rot[2, 0], math.hypot(rot[2, 1], rot[2, 2]))
    if math.hypot(rot[2, 1], rot[2, 2]) < 1e-9:
        raise AgreementError("a locked joint puts its child at pitch ±90° (gimbal lock of "
                             "the URDF rpy): lock it at another position")
    return np.array([math.atan2(rot[2, 1], rot[2, 2]), pitch,
                     math.atan2(rot[1, 0], rot[0, 0])])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _numbers(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    return np.array([float(v) for v in text.split()]) if text else np.array(default)


def _lock_joint(joint: ET.Element, value: float) -> None:
    """Turns a movable joint into a fixed one whose origin includes the locked position."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = _numbers(origin.get("xyz"), (0.0, 0.0, 0.0))
    rot = _rpy_matrix(_numbers(origin.get("rpy"), (0.0, 0.0, 0.0)))
    axis_el = joint.find("axis")
    axis = _numbers(axis_el.get("xyz") if axis_el is not None else None, (1.0, 0.0, 0.0))
    axis = axis / np.linalg.norm(axis)
    if joint.get("type") == "prismatic":
        xyz = xyz + rot @ axis * value
    else:
        rot = rot @ _axis_rotation(axis, value)
    origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
    origin.set("rpy", " ".join(repr(float(v)) for v in _matrix_rpy(rot)))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics", "mimic", "calibration", "safety_controller"):
        for el in joint.findall(tag):
            joint.remove(el)


def urdf_for_mujoco(urdf: str | PathLike[str], locks: Mapping[str, float] | None = None,
                    inertia_floor: float = 0.0) -> str:
    """The URDF text MuJoCo compiles: geometry removed, locked joints fixed at their
    positions (with the followers of locked mimic sources), a `<mujoco><compiler>` element
    that keeps the inertias as written and every link as a body. Raises `AgreementError`
    for an unknown or non-movable locked joint, or a mimic joint left free.

    ``inertia_floor`` (default 0: the inertias exactly as written): MuJoCo rejects a
    moving body whose mass or rotational inertia is below 1e-15 (point masses, massless
    links) and an inertia tensor that is not positive definite (tensors of rounding noise,
    ~1e-20). With a floor > 0, tensors whose entries are all below it become zero and
    every body's mass and principal inertias are raised to at least the floor (MuJoCo's
    `boundmass`, `boundinertia`); the start-up check measures what that changes."""
    root = ET.parse(urdf).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    locks = dict(locks or {})
    for name in locks:
        if name not in joints or joints[name].get("type") in ("fixed", "floating", "planar"):
            raise AgreementError(f"{urdf}: cannot lock {name!r}: not a movable joint")
    values = dict(locks)
    for name, joint in joints.items():
        mimic = joint.find("mimic")
        if mimic is None or name in locks:
            continue
        source = mimic.get("joint")
        if source not in locks:
            raise AgreementError(
                f"{urdf}: joint {name!r} mimics {source!r}; MuJoCo has no exact mimic "
                f"joint (only soft equality constraints): lock {source!r} to remove it")
        values[name] = (float(mimic.get("multiplier", "1")) * locks[source]
                        + float(mimic.get("offset", "0")))
    for name, value in values.items():
        _lock_joint(joints[name], float(value))
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    bounds = {}
    if inertia_floor > 0.0:
        for inertia in root.findall("link/inertial/inertia"):
            if all(abs(float(v)) < inertia_floor for v in inertia.attrib.values()):
                for key in inertia.attrib:
                    inertia.set(key, "0")
        bounds = {"boundmass": repr(inertia_floor), "boundinertia": repr(inertia_floor)}
    for el in root.findall("mujoco"):
        root.remove(el)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", inertiafromgeom="false", balanceinertia="false",
                  discardvisual="true", fusestatic="false", angle="radian", **bounds)
    return ET.tostring(root, encoding="unicode")


def _urdf_efforts(urdf_text: str) -> dict[str, float]:
    out = {}
    for j in ET.fromstring(urdf_text).findall("joint"):
        limit = j.find("limit")
        if limit is not None and limit.get("effort") is not None:
            out[j.get("name")] = float(limit.get("effort"))
    return out


def mjcf_spec(robot: Robot, urdf: str | PathLike[str], locks: Mapping[str, float] | None = None,
              *, timestep: float = 1e-3, integrator: str = "implicitfast",
              effort_limits: bool = False, inertia_floor: float = 0.0,
              edit: Callable[[Any], None] | None = None) -> Any:
    """A `mujoco.MjSpec` of ``urdf`` for the Strata ``robot`` (built from the same file
    and ``locks``): see the module's docstring. ``integrator``: one of `INTEGRATORS`.
    ``effort_limits``: clamp each motor at the URDF's `effort`. ``inertia_floor``: see
    `urdf_for_mujoco`. ``edit(spec)``: called
    before the actuators are added, e.g. to add a table (geoms, contact)."""
    mujoco = _mujoco()
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator {integrator!r}: expected one of {INTEGRATORS}")
    if not timestep > 0.0:
        raise ValueError(f"timestep {timestep!r}: must be positive")
    text = urdf_for_mujoco(urdf, locks, inertia_floor)
    spec = mujoco.MjSpec.from_string(text)
    spec.option.timestep = timestep
    spec.option.integrator = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "rk4": mujoco.mjtIntegrator.mjINT_RK4}[integrator]
    spec.option.gravity = np.asarray(robot.gravity_vector, dtype=float)
    spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    for joint in spec.joints:
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.damping = np.zeros_like(joint.damping)
        joint.stiffness = np.zeros_like(joint.stiffness)
        joint.springdamper = np.zeros_like(joint.springdamper)
        joint.armature = 0.0
        joint.frictionloss = 0.0
    if edit is not None:
        edit(spec)
    efforts = _urdf_efforts(text)
    for name in robot.joint_names:
        act = spec.add_actuator(name=f"motor_{name}", target=name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gainprm[0] = 1.0
        act.armature = 0.0
        act.damping = np.zeros_like(act.damping)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if effort_limits and efforts.get(name, 0.0) > 0.0:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-efforts[name], efforts[name]]
    return spec


# --------------------------------------------------------------------------- plant

@dataclass
class Agreement:
    """Largest relative errors of the start-up check (each ‖Strata − MuJoCo‖_max over
    max(1, ‖Strata‖_max)) over ``states`` random states, and the frames compared."""

    mass_matrix: float = 0.0
    gravity: float = 0.0
    coriolis: float = 0.0
    position: float = 0.0
    rotation: float = 0.0
    states: int = 0
    frames: list[str] = field(default_factory=list)

    @property
    def worst(self) -> float:
        return max(self.mass_matrix, self.gravity, self.coriolis, self.position, self.rotation)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(a)))))


class MujocoPlant:
    """A MuJoCo simulation of a Strata robot, in Strata's joint order.

    ``robot``: the Strata model the controller uses; ``urdf`` and ``locks``: the file and
    locks it was built from. The model is checked against ``robot`` when built
    (``check_states`` random states, tolerance ``tol``; `AgreementError` otherwise; the
    errors are in `agreement`). `step(tau)` applies τ (Strata order) through the motors
    and advances one timestep; `q`, `qd` read the state in Strata's order."""

    def __init__(self, robot: Robot, urdf: str | PathLike[str],
                 locks: Mapping[str, float] | None = None, *, timestep: float = 1e-3,
                 integrator: str = "implicitfast", effort_limits: bool = False,
                 inertia_floor: float = 0.0, edit: Callable[[Any], None] | None = None,
                 check_states: int = 20,
                 tol: float = 1e-9, seed: int = 0) -> None:
        mujoco = _mujoco()
        self.mujoco = mujoco
        self.robot = robot
        self.spec = mjcf_spec(robot, urdf, locks, timestep=timestep, integrator=integrator,
                              effort_limits=effort_limits, inertia_floor=inertia_floor,
                              edit=edit)
        try:
            self.model = self.spec.compile()
        except ValueError as exc:
            hint = ""
            if "mjMINVAL" in str(exc) or "positive eigenvalues" in str(exc):
                hint = (" (a point mass, a massless moving link or an inertia tensor of "
                        "rounding noise: pass inertia_floor=1e-12 to bound them; the "
                        "start-up check then measures the change)")
            raise AgreementError(f"MuJoCo cannot compile {urdf}: {exc}{hint}") from exc
        self.data = mujoco.MjData(self.model)
        self._map_joints()
        self.agreement = self.check_agreement(check_states, tol, seed) if check_states else None

    def _map_joints(self) -> None:
        m, mj = self.model, self.mujoco
        names = list(self.robot.joint_names)
        mj_joints = [m.joint(i).name for i in range(m.njnt)]
        if sorted(mj_joints) != sorted(names):
            raise AgreementError(
                f"joint sets differ: only in Strata {sorted(set(names) - set(mj_joints))}, "
                f"only in MuJoCo {sorted(set(mj_joints) - set(names))}")
        kinds = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
        for n in names:
            if int(m.joint(n).type[0]) not in kinds:
                raise AgreementError(f"joint {n!r}: MuJoCo type {m.joint(n).type[0]}, "
                                     f"expected a hinge or a slide")
        self.qpos_index = np.array([m.joint(n).qposadr[0] for n in names])
        self.dof_index = np.array([m.joint(n).dofadr[0] for n in names])
        self.actuator_index = np.array([m.actuator(f"motor_{n}").id for n in names])
        frames = set(self.robot.frame_names)
        self.bodies = [(m.body(i).name, i) for i in range(1, m.nbody)
                       if m.body(i).name in frames]

    # state in Strata's order --------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qpos_index].copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel[self.dof_index].copy()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Sets q, q̇ (Strata order), clears applied forces and the time, and runs
        `mj_forward`."""
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = qd
        self.data.qfrc_applied[:] = 0.0
        self.data.xfrc_applied[:] = 0.0
        self.data.ctrl[:] = 0.0
        self.data.time = 0.0
        self.mujoco.mj_forward(self.model, self.data)

    def step(self, tau: np.ndarray) -> None:
        """τ (Strata order) into the motors, held over one `mj_step`."""
        self.data.ctrl[self.actuator_index] = tau
        self.mujoco.mj_step(self.model, self.data)

    def energy(self) -> tuple[float, float]:
        """MuJoCo's (potential, kinetic) energy at the current state (runs `mj_forward`;
        after `step`, ``data.energy`` holds them at the state the step started from)."""
        self.mujoco.mj_forward(self.model, self.data)
        return float(self.data.energy[0]), float(self.data.energy[1])

    # MuJoCo quantities in Strata's order ---------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[:] = 0.0
        self.mujoco.mj_forward(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        self.mujoco.mj_fullM(self.model, self.data, full)
        return full[np.ix_(self.dof_index, self.dof_index)]

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """qfrc_bias = C(q, q̇)q̇ + g(q)."""
        self.data.qpos[self.qpos_index] = q
        self.data.qvel[self.dof_index] = qd
        self.mujoco.mj_forward(self.model, self.data)
        return self.data.qfrc_bias[self.dof_index].copy()

    def body_pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        return self.data.xpos[body].copy(), self.data.xmat[body].reshape(3, 3).copy()

    def check_agreement(self, states: int = 20, tol: float = 1e-9, seed: int = 0) -> Agreement:
        """Compares Strata and MuJoCo at ``states`` random states (q uniform in ±π,
        q̇ in ±2; prismatic joints in ±0.5 m, ±1 m/s); raises `AgreementError` if a
        relative error exceeds ``tol``. Leaves the data at the last state tested."""
        rng = np.random.default_rng(seed)
        n = self.robot.nv
        slide = np.array([int(self.model.joint(j).type[0]) == int(self.mujoco.mjtJoint.mjJNT_SLIDE)
                          for j in self.robot.joint_names])
        out = Agreement(states=states, frames=[b for b, _ in self.bodies])
        if not self.bodies:
            raise AgreementError("no link of the Strata model is a MuJoCo body")
        for k in range(states):
            q = np.where(slide, 0.5, math.pi) * rng.uniform(-1.0, 1.0, n)
            qd = np.where(slide, 1.0, 2.0) * rng.uniform(-1.0, 1.0, n)
            g = self.robot.gravity(q)
            errs = {"mass_matrix": _rel(self.robot.mass_matrix(q), self.mass_matrix(q)),
                    "gravity": _rel(g, self.bias(q, np.zeros(n)))}
            cqd = self.robot.rnea(q, qd, np.zeros(n)) - g
            errs["coriolis"] = _rel(cqd, self.bias(q, qd) - g)
            errs["position"] = errs["rotation"] = 0.0
            for name, body in self.bodies:
                placement = self.robot.frame_placement(q, name)
                pos, rot = self.body_pose(body)
                errs["position"] = max(errs["position"], _rel(placement[:3, 3], pos))
                errs["rotation"] = max(errs["rotation"], _rel(placement[:3, :3], rot))
            for key, err in errs.items():
                setattr(out, key, max(getattr(out, key), err))
                if not err <= tol:
                    raise AgreementError(
                        f"Strata and MuJoCo disagree on {key.replace('_', ' ')}: relative "
                        f"error {err:.3e} > {tol:.1e} at state {k} (q = {q.tolist()}); "
                        f"check the URDF, the locks and the gravity")
        return out


def run_closed_loop(plant: MujocoPlant, controller: Any, q0: np.ndarray, qd0: np.ndarray,
                    steps: int, hold: int = 1,
                    callback: Callable[[int, MujocoPlant, np.ndarray], None] | None = None,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Runs ``controller`` (a `Controller`) on the plant: one control step every ``hold``
    MuJoCo steps, its torque held in between (zero-order hold; the controller's period
    should be ``hold`` timesteps). ``steps``: control steps. Returns q at every control
    step (steps + 1 rows, the initial state first) and τ (steps rows).
    ``callback(k, plant, tau)`` is called after the torque of step k is computed, before
    the plant moves."""
    if hold < 1:
        raise ValueError(f"hold {hold!r}: must be at least 1")
    plant.set_state(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float))
    qs = np.empty((steps + 1, plant.robot.nv))
    taus = np.empty((steps, plant.robot.nv))
    qs[0] = plant.q
    for k in range(steps):
        tau = controller.step(plant.q, plant.qd)
        taus[k] = tau
        if callback is not None:
            callback(k, plant, tau)
        for _ in range(hold):
            plant.step(tau)
        qs[k + 1] = plant.q
    return qs, taus
