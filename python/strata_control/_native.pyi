"""Type stubs of the native module ``strata_control._native`` (Rust, PyO3).

Arrays are NumPy ``float64``. Inputs may also be lists or tuples of numbers; an array of
another dtype, the wrong length or dimension, a non-contiguous array or a non-finite value
raises `StrataError` naming the argument. Outputs are new C-contiguous arrays.
"""
from __future__ import annotations

from os import PathLike
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

EMBEDDED_SCENARIOS: list[str]
"""Names of the scenarios shipped with the package (``Scenario.load(name)``)."""


class StrataError(ValueError):
    """Any error of Strata: invalid input (length, dtype, layout, non-finite values),
    unknown frame or joint, invalid gains or tanks, a failure of the dynamics or the
    controller. The message is the library's."""


class ScenarioError(StrataError):
    """A scenario that cannot be loaded (not found, TOML error, invalid value)."""


class SimulationError(StrataError):
    """A simulation that failed (the controller or dynamics at some time, divergence)."""


class Robot:
    """A fixed-base robot model and a workspace for its dynamics. Joint order (of q, q̇, τ
    and every matrix) is `joint_names`: depth-first from the root link, fixed, locked and
    mimic joints skipped. Spatial quantities are (linear, angular), as in Pinocchio."""

    @staticmethod
    def from_urdf(path: str | PathLike[str], locks: Mapping[str, float] | None = None,
                  gravity: ArrayLike | None = None) -> Robot:
        """Loads a URDF file. ``locks``: joints locked at a position (locking the source
        of mimic joints locks its followers). ``gravity``: 3 numbers (m/s²), default
        (0, 0, −9.81)."""

    @staticmethod
    def planar6() -> Robot:
        """The paper's planar 6-DOF robot (joint 1 prismatic, joints 2–6 revolute; frame
        ``tcp``; no gravity). Initial configuration: ``strata_control.PLANAR6_Q0``."""

    def with_gravity(self, gravity: ArrayLike) -> Robot:
        """The same robot with another gravity vector."""

    @property
    def name(self) -> str: """Robot name."""
    @property
    def nv(self) -> int: """Degrees of freedom (length of q, q̇, τ)."""
    @property
    def joint_names(self) -> list[str]: """Joint names in the order of q."""
    @property
    def frame_names(self) -> list[str]: """Every link and joint frame."""
    @property
    def mimic_joints(self) -> list[tuple[str, str, float, float]]:
        """``(joint, source, multiplier, offset)``: q_joint = multiplier·q_source + offset."""
    @property
    def gravity_vector(self) -> Vector: """Gravity in world coordinates (m/s²)."""

    def joint_index(self, name: str) -> int:
        """Index in q of a joint (unknown or mimic joints raise)."""

    def mass_matrix(self, q: ArrayLike) -> Matrix:
        """M(q), n × n."""

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        """C(q, q̇) with Ṁ = C + Cᵀ (Pinocchio's computeCoriolisMatrix), n × n."""

    def mass_matrix_dot(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        """Ṁ(q, q̇) = C + Cᵀ, n × n."""

    def gravity(self, q: ArrayLike) -> Vector:
        """Generalized gravity g(q)."""

    def rnea(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """Inverse dynamics τ = M q̈ + C q̇ + g."""

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """Forward dynamics q̈ = M⁻¹ (τ − C q̇ − g)."""

    def frame_placement(self, q: ArrayLike, frame: str) -> Matrix:
        """World placement of a frame, 4 × 4 homogeneous."""

    def frame_jacobian(self, q: ArrayLike, frame: str,
                       reference: str = "local_world_aligned") -> Matrix:
        """Frame Jacobian, 6 × n, linear rows first; ``reference``:
        ``"local_world_aligned"`` (frame origin, world axes), ``"local"`` or ``"world"``."""

    def frame_jacobian_dot(self, q: ArrayLike, qd: ArrayLike, frame: str,
                           reference: str = "local_world_aligned") -> Matrix:
        """J̇(q, q̇) of `frame_jacobian`, 6 × n."""

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """½ q̇ᵀ M q̇ (J)."""

    def potential_energy(self, q: ArrayLike) -> float:
        """Gravity potential −Σ mᵢ gᵀcᵢ (J, zero at the world origin)."""


class EnergyReport:
    """The energies of the last evaluation. Per-level arrays, highest priority first
    (levels without a tank: tank 0, α 0, β 1), and totals."""

    kinetic: Vector
    """Kinetic energy ½ vᵢᵀΛᵢvᵢ in each level's directions (J)."""
    potential: Vector
    """Potential Vᵢ (J; at x̂ᵢ for tank levels)."""
    tank: Vector
    """Local tank energies Eᵢ (J)."""
    tank_rate: Vector
    """Local tank rates Ėᵢ (W)."""
    level_energy: Vector
    """Sᵢ = kineticᵢ + potentialᵢ + tankᵢ (J)."""
    beta: Vector
    """Clutches βᵢ."""
    alpha: Vector
    """Overflow valves αᵢ."""
    rank: NDArray[np.int64]
    """Rank of each level's free directions."""
    error: Vector
    """Task errors ‖xᵢ ⊖ xᵢᵈ‖ (a unilateral task: the violation of its bound)."""
    deviation: Vector
    """Deviations ‖x̂ᵢ ⊖ xᵢ‖ (0 without tank dynamics)."""
    kinetic_total: float
    potential_total: float
    tank_total: float
    """Energy in all tanks, local and global (J)."""
    storage: float
    """Controller storage: potentials + tanks + port reserve (J)."""
    port_reserve: float
    port_scale: float
    """Port guard scale γ ∈ [0, 1] (1 unless the potentials paid an excess)."""
    port_paid: float
    port_deficit: float
    global_tank: dict[str, float] | None
    """Global tank: energy, rate, alpha, beta, switches (global law), else None."""
    torque: Vector


class Controller:
    """A hierarchical impedance controller on a robot: law ``"classical"`` (eq. 5, not
    passive), ``"local"`` (one tank per level 2…r) or ``"global"`` (one tank for levels
    2…r). Everything is validated here; `step` allocates only its output array."""

    def __init__(self, robot: Robot, hierarchy: Any, law: str = "local", *,
                 tanks: Any = None, global_tank: Any = None, period: float = 1e-3,
                 clutch: str = "hard", clutch_band: float | None = None,
                 residual_damping: float = 1.0, rank_tol: float | None = None,
                 coupling_limit: float = 100.0, q0: ArrayLike | None = None) -> None:
        """``hierarchy``: a `Hierarchy` (or its ``to_spec()``). ``tanks``: overrides the
        levels' tanks — for ``"local"`` a list with one `Tank` or None per level, for
        ``"global"`` the global `Tank`. ``global_tank``: the global tank (default: the
        hierarchy's, else the sum of the levels' tanks). ``period``: control period (s).
        ``clutch``: ``"hard"`` or ``"smooth"`` (with ``clutch_band``, J). ``q0``: where
        tasks without a target take their target."""

    def step(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """One control cycle (sample, then advance x̂ and the tanks by the period); τ."""

    def sample(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """The law at (q, q̇) and the settlement of the port, without advancing; τ."""

    def advance(self) -> None:
        """Advances x̂ and the tanks by one period (the second half of `step`)."""

    def report(self) -> EnergyReport:
        """The energy report of the last evaluation."""

    def _time_steps(self, q: ArrayLike, qd: ArrayLike, steps: int) -> float:
        """Benchmark aid: ``steps`` Rust steps along the rows of ``q``, ``qd`` (m × n,
        cycled) with no Python call in between; the mean µs per step."""

    def reset(self) -> None:
        """Forgets x̂, refills the tanks, clears the port's books."""

    def set_target(self, level: int, task: int, target: ArrayLike) -> None:
        """New set-point of task ``task`` of level ``level`` (0-based; a rotation as 3 × 3)."""

    def target(self, level: int) -> Vector:
        """The set-points of a level's tasks, concatenated (rotations: 9 numbers)."""

    def set_stiffness(self, level: int, task: int, stiffness: Any) -> None:
        """New stiffness (number, diagonal, SPD matrix or `Unilateral`), validated."""

    def set_damping(self, level: int, damping: ArrayLike | float | None = None,
                    damping_ratio: float | None = None) -> None:
        """New damping of a level: a matrix (number, diagonal, SPD) or a ratio."""

    period: float
    """Control period (s); settable between steps."""

    @property
    def law(self) -> str: """``"classical"``, ``"local"`` or ``"global"``."""
    @property
    def nv(self) -> int: """Degrees of freedom."""
    @property
    def level_names(self) -> list[str]: """Level names, highest priority first."""
    @property
    def torque(self) -> Vector: """The last torque."""


class Scenario:
    """A validated scenario (docs/scenario-format.md): robot, hierarchy, gains, tanks,
    schedules, loads, rates."""

    @staticmethod
    def load(path_or_name: str | PathLike[str]) -> Scenario:
        """A scenario file, or an embedded scenario by name (`EMBEDDED_SCENARIOS`)."""

    @staticmethod
    def from_toml(text: str, base: str | PathLike[str] | None = None,
                  origin: str = "<string>") -> Scenario:
        """Parses and validates TOML text; ``base``: directory of relative URDF paths."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def duration(self) -> float: """Simulated time (s)."""
    @property
    def mode(self) -> str: """``"continuous"`` or ``"sampled"``."""
    @property
    def controllers(self) -> list[str]: """The laws the file runs by default."""
    @property
    def control_rate(self) -> float: """Hz."""
    @property
    def substeps(self) -> int: """RK4 steps per control period."""
    @property
    def level_names(self) -> list[str]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def q0(self) -> Vector: ...
    @property
    def qd0(self) -> Vector: ...
    @property
    def robot(self) -> Robot: """The scenario's robot, with its gravity."""

    def controller(self, law: str = "local") -> Controller:
        """A controller with the scenario's hierarchy, gains, tanks and control period."""


def simulate_native(scenario: Scenario, controller: str,
                    mode: str | None = None) -> tuple[list[str], Matrix, str]:
    """The run as (columns, rows × columns table, summary JSON); use
    `strata_control.simulate`."""
