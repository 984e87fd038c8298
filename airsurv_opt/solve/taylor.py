"""Polynomial forms of the turn terms of the kinematics (3.22)/(4.2)-(4.4) for MINLP solvers.

SCIP has no sinc; sin κ/κ and (1 − cos κ)/κ enter the positions. For |κ| ≤ gT tan Θ / V
(≈ 0.11 with the thesis's bank limits) the truncation error is below 1e-13.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pyscipopt


def sinc_series(k: float | pyscipopt.Expr) -> float | pyscipopt.Expr:
    """sin κ / κ to O(κ⁸)."""
    k2 = k * k
    return 1 - k2 / 6 + k2 * k2 / 120 - k2 * k2 * k2 / 5040


def cosc_series(k: float | pyscipopt.Expr) -> float | pyscipopt.Expr:
    """(1 − cos κ)/κ to O(κ⁹)."""
    k2 = k * k
    return k * (0.5 - k2 / 24 + k2 * k2 / 720 - k2 * k2 * k2 / 40320)
