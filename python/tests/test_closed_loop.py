"""A closed loop written in Python: the Panda (fingers locked) under the 3-level hierarchy
of `robots.panda_hierarchy`, the controller sampled at 1 kHz with its torque held
(zero-order hold), the plant integrated by RK4 with `Robot.forward_dynamics`.

The energy audited is A_k = ½ q̇ₖᵀM q̇ₖ + S_k, with S_k the controller's storage
(potentials + tanks + port reserve) at sample k. Over one period the plant's kinetic
energy changes by exactly τₖᵀΔq − ΔV_g (the held torque's work less the change of the
gravity potential) up to the integrator's error

    e_k = ΔKE_k − (τₖᵀ(q_{k+1} − q_k) − (V_g(q_{k+1}) − V_g(q_k))),

and the tank laws settle every sample so that τₖᵀΔq − ΔV_g + ΔS ≤ 0. So any rise of A
over any interval is at most Σ max(e_k, 0): that sum, measured along the same run, is the
tolerance. Halving the RK4 step (two RK4 steps per period, the same controller) must
shrink both the rise and the integrator error by about 2⁴ (RK4 is fourth order): the
rise is the integrator's, not the controller's. The classical law, which the paper shows
generating energy, is the contrast: its rise is many orders above the integrator's.
"""
import numpy as np
import pytest

import strata_control as sc
from conftest import record
from robots import PANDA_READY, panda, panda_hierarchy

PERIOD = 1e-3
DURATION = 1.0
ROUNDOFF = 1e-12  # J: rounding of sums of energies of ~15 J over 1000 periods


def rk4(robot, q, qd, tau, h):
    def f(q, qd):
        return qd, robot.forward_dynamics(q, qd, tau)

    k1q, k1v = f(q, qd)
    k2q, k2v = f(q + 0.5 * h * k1q, qd + 0.5 * h * k1v)
    k3q, k3v = f(q + 0.5 * h * k2q, qd + 0.5 * h * k2v)
    k4q, k4v = f(q + h * k3q, qd + h * k3v)
    return (q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def closed_loop(law, substeps):
    """Returns (largest rise of A over any interval, Σ e⁺, Σ |e|, A, last report)."""
    robot = panda()
    ctrl = sc.Controller(robot, panda_hierarchy(), law=law, period=PERIOD)
    q, qd = PANDA_READY.copy(), np.zeros(robot.nv)
    audit, errors = [], []
    for _ in range(int(round(DURATION / PERIOD))):
        tau = ctrl.sample(q, qd)
        audit.append(robot.kinetic_energy(q, qd) + ctrl.report().storage)
        ctrl.advance()
        q1, qd1 = q, qd
        for _ in range(substeps):
            q1, qd1 = rk4(robot, q1, qd1, tau, PERIOD / substeps)
        work = tau @ (q1 - q) - (robot.potential_energy(q1) - robot.potential_energy(q))
        errors.append(robot.kinetic_energy(q1, qd1) - robot.kinetic_energy(q, qd) - work)
        q, qd = q1, qd1
    audit, errors = np.array(audit), np.array(errors)
    rise = float(np.max(audit - np.minimum.accumulate(audit)))
    return rise, float(np.sum(np.maximum(errors, 0.0))), float(np.sum(np.abs(errors))), \
        audit, ctrl.report()


@pytest.mark.parametrize("law", ["local", "global"])
def test_tank_laws_generate_no_energy_beyond_the_integrator(law):
    rise1, pos1, abs1, audit, rep = closed_loop(law, 1)
    rise2, pos2, abs2, _, _ = closed_loop(law, 2)
    record(f"closed loop {law:6s}",
           f"A(0) {audit[0]:.4f} J -> A(1 s) {audit[-1]:.4f} J; rise {rise1:.2e} J "
           f"(tolerance Σe⁺ {pos1:.2e} J, Σ|e| {abs1:.2e}); halved step: rise {rise2:.2e} J "
           f"(Σe⁺ {pos2:.2e}), ratio {rise1 / max(rise2, 1e-300):.1f}; "
           f"port paid {rep.port_paid:.2e} J, deficit {rep.port_deficit:.1e} J")
    # The run moved and dissipated: the hierarchy converges from the ready pose.
    assert audit[0] - audit[-1] > 1.0
    assert rep.port_deficit == 0.0
    # Passive up to the integrator's error along the same run.
    assert rise1 <= pos1 + ROUNDOFF
    assert rise2 <= pos2 + ROUNDOFF
    # ... which is the integrator's: halving the step shrinks it (RK4: about 16x).
    assert abs2 < abs1 / 4
    assert rise2 < rise1 / 4 or rise1 <= ROUNDOFF


def test_classical_law_generates_energy():
    """The contrast: the same audit on the classical law shows energy generated far
    above the integrator's error (the tank laws' bound is not met by construction)."""
    rise, pos, _, _, _ = closed_loop("classical", 1)
    record("closed loop classical", f"rise {rise:.2e} J against Σe⁺ {pos:.2e} J")
    assert rise > 1e6 * pos
