"""CasADi-symbolic twin of the UAV model (4.2)–(4.4) for derivative-based RHC solvers.

Same formulation as ``kinematics.step`` (sin κ/κ and (1 − cos κ)/κ, with a Taylor branch
for |κ| < 1e-4 so that the expression and its derivatives are smooth at κ = 0).
``tests/test_estimation_models.py`` checks that both twins agree numerically.
Imports casadi, so it is not imported by ``airsurv_opt.estimation``.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from airsurv_opt.estimation.kinematics import DT, SPEED, G

_SMALL = 1e-4


def _sin_over(k):
    return ca.if_else(ca.fabs(k) < _SMALL, 1 - k**2 / 6 + k**4 / 120, ca.sin(k) / k)


def _one_minus_cos_over(k):
    return ca.if_else(ca.fabs(k) < _SMALL, k / 2 - k**3 / 24, (1 - ca.cos(k)) / k)


def step(pos: ca.SX | ca.MX | ca.DM, heading: ca.SX | ca.MX | ca.DM | float, bank: ca.SX | ca.MX | ca.DM | float,
         fpa: ca.SX | ca.MX | ca.DM | float, speed: float = SPEED, dt: float = DT,
         g: float = G) -> tuple[ca.SX | ca.MX | ca.DM, ca.SX | ca.MX | ca.DM]:
    """One step of (4.2)–(4.4): ``pos`` 3-vector, scalars ``heading``, ``bank``, ``fpa`` (SX/MX/DM)."""
    k = g * dt * ca.tan(bank) / speed  # (4.3)
    vt = speed * dt * ca.cos(fpa)
    s1, c1 = _sin_over(k), _one_minus_cos_over(k)
    d = ca.vertcat(vt * (ca.cos(heading) * s1 - ca.sin(heading) * c1),  # (4.4)
                   vt * (ca.sin(heading) * s1 + ca.cos(heading) * c1),  # (4.4)
                   speed * dt * ca.sin(fpa))  # (4.4)
    return pos + d, heading + k  # (4.2)


def propagate(pos0: ca.SX | ca.MX | ca.DM, heading0: ca.SX | ca.MX | ca.DM | float,
              bank: ca.SX | ca.MX | ca.DM | Sequence[float], fpa: ca.SX | ca.MX | ca.DM | Sequence[float],
              speed: float = SPEED, dt: float = DT, g: float = G) -> tuple[ca.SX | ca.MX | ca.DM, ca.SX | ca.MX | ca.DM]:
    """Waypoints after each of the H steps: returns (3×H positions, 1×H headings)."""
    H = bank.shape[0] if hasattr(bank, "shape") else len(bank)
    p, chi = pos0, heading0
    ps, cs = [], []
    for h in range(H):
        p, chi = step(p, chi, bank[h], fpa[h], speed, dt, g)
        ps.append(p)
        cs.append(chi)
    return ca.horzcat(*ps), ca.horzcat(*cs)
