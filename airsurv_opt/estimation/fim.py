"""Fisher information of 3D AOA (passive) and range+AOA (active) sensors, thesis §3.3.

Everything is SI: positions in metres, angles and the noise standard deviations
sigma (azimuth), gamma (elevation) in radians, eta (range) in metres.

Two implementations of the same formulas:

* numpy (``fim``, ``trace_inv_fim``): vectorised over any leading batch axes of the
  positions, e.g. ``positions.shape == (n_configs, N, 3)``;
* CasADi (``fim_casadi``, ``trace_inv_fim_casadi``): symbolic twin used by the NLP
  models (exact derivatives for IPOPT).

The FIM is assembled from the per-sensor rank-one terms of (3.5b)/(3.11b):
    Phi_P = sum_i  u_i u_i^T / (d_i^2 sigma_i^2 cos^2 phi_i)  +  v_i v_i^T / (d_i^2 gamma_i^2)
    Phi_A = Phi_P + sum_i q_i q_i^T / eta_i^2
(the expanded matrices (3.7), (3.8), (3.13) are these outer products; the printed
(3.8) entry (2,2) "sin^2 theta sin^2 theta" and (3.13) entry (2,2) "cos^2 theta
sin^2 theta" are typos for sin^2 phi sin^2 theta and cos^2 phi sin^2 theta, which
is what v v^T and q q^T give).  d_i cos phi_i is the horizontal sensor-to-target
distance, so the azimuth weight is 1/(rho_i^2 sigma_i^2) with rho_i^2 = dx^2 + dy^2;
the formulas are evaluated in Cartesian form, which avoids atan2/asin and is smooth
wherever the sensor is not straight above/below the target (the thesis's
phi_i != ±90° condition after (3.7)).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca

__all__ = [
    "angles",
    "fim",
    "fim_from_angles",
    "trace_inv_fim",
    "trace_inv_fim_sym3",
    "fim_casadi",
    "trace_inv_fim_casadi",
]


def angles(positions: np.ndarray,
           target: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Azimuth theta_i (3.3), elevation phi_i (3.4) and distance d_i (3.9) of the target
    seen from each sensor.  ``positions``: (..., N, 3)."""
    s = np.asarray(positions, dtype=float)
    p = np.asarray(target, dtype=float)
    diff = p - s
    d = np.linalg.norm(diff, axis=-1)  # (3.9)
    theta = np.arctan2(diff[..., 1], diff[..., 0])  # (3.3) four-quadrant arctangent
    phi = np.arcsin(np.clip(diff[..., 2] / d, -1.0, 1.0))  # (3.4)
    return theta, phi, d


def _per_sensor(x, n, name):
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape[-1] != n:
        raise ValueError(f"{name} needs one value per sensor ({n}), got shape {arr.shape}")
    return arr


def fim_from_angles(theta: np.ndarray, phi: np.ndarray, d: np.ndarray, sigma: float | np.ndarray,
                    gamma: float | np.ndarray, eta: float | np.ndarray | None = None) -> np.ndarray:
    """FIM (3.5)/(3.11) from the angles of (3.3)-(3.4) via (3.6), (3.12).  Shapes (..., N)."""
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    d = np.asarray(d, dtype=float)
    n = theta.shape[-1]
    sigma = _per_sensor(sigma, n, "sigma")
    gamma = _per_sensor(gamma, n, "gamma")
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    zero = np.zeros_like(theta)
    u = np.stack([-st, ct, zero], axis=-1)  # (3.6)
    v = np.stack([-sp * ct, -sp * st, cp], axis=-1)  # (3.6)
    w1 = 1.0 / (d**2 * sigma**2 * cp**2)  # azimuth weight in (3.5b)/(3.7)
    w2 = 1.0 / (d**2 * gamma**2)  # elevation weight in (3.5b)/(3.8)
    F = np.einsum("...i,...ij,...ik->...jk", w1, u, u) + np.einsum("...i,...ij,...ik->...jk", w2, v, v)  # (3.5b)
    if eta is not None:
        eta = _per_sensor(eta, n, "eta")
        q = np.stack([cp * ct, cp * st, sp], axis=-1)  # (3.12)
        F = F + np.einsum("...i,...ij,...ik->...jk", 1.0 / eta**2, q, q)  # (3.11b), (3.13)
    return F


def fim(positions: np.ndarray, sigma: float | np.ndarray, gamma: float | np.ndarray,
        eta: float | np.ndarray | None = None, target: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> np.ndarray:
    """FIM of N sensors at ``positions`` (..., N, 3) for a target at ``target``.

    Passive (AOA) sensors give (3.5); with ``eta`` (range noise std per sensor, m) the
    active FIM (3.11).  Returns (..., 3, 3).
    """
    s = np.asarray(positions, dtype=float)
    diff = np.asarray(target, dtype=float) - s  # p - s_i
    n = s.shape[-2]
    sigma = _per_sensor(sigma, n, "sigma")
    gamma = _per_sensor(gamma, n, "gamma")
    dx, dy, dz = diff[..., 0], diff[..., 1], diff[..., 2]
    rho2 = dx**2 + dy**2  # = d^2 cos^2 phi
    d2 = rho2 + dz**2  # d_i^2 (3.9)
    d = np.sqrt(d2)
    rho = np.sqrt(rho2)
    # unit vectors of (3.6), (3.12) in Cartesian form: cos(theta)=dx/rho, sin(theta)=dy/rho,
    # cos(phi)=rho/d, sin(phi)=dz/d
    zero = np.zeros_like(dx)
    u = np.stack([-dy / rho, dx / rho, zero], axis=-1)  # (3.6)
    v = np.stack([-dz * dx / (d * rho), -dz * dy / (d * rho), rho / d], axis=-1)  # (3.6)
    w1 = 1.0 / (rho2 * sigma**2)  # 1/(d^2 sigma^2 cos^2 phi), (3.5b)/(3.7)
    w2 = 1.0 / (d2 * gamma**2)  # 1/(d^2 gamma^2), (3.5b)/(3.8)
    F = np.einsum("...i,...ij,...ik->...jk", w1, u, u) + np.einsum("...i,...ij,...ik->...jk", w2, v, v)  # (3.5b)
    if eta is not None:
        eta = _per_sensor(eta, n, "eta")
        q = diff / d[..., None]  # (3.12): [cos phi cos theta, cos phi sin theta, sin phi]
        F = F + np.einsum("...i,...ij,...ik->...jk", 1.0 / eta**2, q, q)  # (3.11b), (3.13)
    return F


def trace_inv_fim_sym3(F: np.ndarray) -> np.ndarray:
    """tr(F^-1) of symmetric 3x3 matrices (..., 3, 3) by tr(adj F)/det F; +inf if singular."""
    a, b, c = F[..., 0, 0], F[..., 1, 1], F[..., 2, 2]
    d, e, f = F[..., 0, 1], F[..., 0, 2], F[..., 1, 2]
    m1 = b * c - f * f
    m2 = a * c - e * e
    m3 = a * b - d * d
    det = a * m1 - d * (d * c - e * f) + e * (d * f - b * e)
    tr_adj = m1 + m2 + m3
    scale = np.maximum(np.abs(a) + np.abs(b) + np.abs(c), 1e-300) ** 3
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(det > 1e-13 * scale, tr_adj / det, np.inf)
    return out


def trace_inv_fim(positions: np.ndarray, sigma: float | np.ndarray, gamma: float | np.ndarray,
                  eta: float | np.ndarray | None = None,
                  target: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Objective (3.14): tr(Phi^-1), vectorised over leading axes; +inf if singular."""
    return trace_inv_fim_sym3(fim(positions, sigma, gamma, eta, target))  # (3.14)


# --------------------------------------------------------------------------- CasADi twin


def fim_casadi(positions: ca.SX | ca.MX | Sequence[ca.SX | ca.MX | Sequence[ca.SX | ca.MX]],
               sigma: float | np.ndarray, gamma: float | np.ndarray, eta: float | np.ndarray | None = None,
               target: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> ca.SX | ca.MX:
    """Symbolic FIM (3.5)/(3.11): ``positions`` a CasADi N×3 matrix (SX/MX) or list of 3-vectors."""
    import casadi as ca

    if isinstance(positions, (list, tuple)):
        rows = [ca.reshape(ca.vcat(list(p)) if isinstance(p, (list, tuple)) else p, 1, 3) for p in positions]
        S = ca.vcat(rows)
    else:
        S = positions
    n = S.shape[0]
    sigma = _per_sensor(sigma, n, "sigma")
    gamma = _per_sensor(gamma, n, "gamma")
    etas = None if eta is None else _per_sensor(eta, n, "eta")
    F = ca.SX.zeros(3, 3) if isinstance(S, ca.SX) else ca.MX.zeros(3, 3)
    for i in range(n):
        dx = target[0] - S[i, 0]
        dy = target[1] - S[i, 1]
        dz = target[2] - S[i, 2]
        rho2 = dx**2 + dy**2
        d2 = rho2 + dz**2
        # u u^T / rho^2 with u = [-dy, dx, 0]/rho  ->  [-dy, dx, 0][-dy, dx, 0]^T / rho^4
        uu = ca.vertcat(-dy, dx, 0)
        F = F + (uu @ uu.T) / (rho2**2 * sigma[i] ** 2)  # (3.5b), (3.7)
        # v v^T / d^2 with v = [-dz dx, -dz dy, rho^2]/(d rho)
        vv = ca.vertcat(-dz * dx, -dz * dy, rho2)
        F = F + (vv @ vv.T) / (d2**2 * rho2 * gamma[i] ** 2)  # (3.5b), (3.8)
        if etas is not None:
            qq = ca.vertcat(dx, dy, dz)
            F = F + (qq @ qq.T) / (d2 * etas[i] ** 2)  # (3.11b), (3.13)
    return F


def trace_inv_fim_casadi(F: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """Symbolic tr(F^-1) = tr(adj F)/det F of a symmetric 3x3 CasADi matrix, objective (3.14)."""
    a, b, c = F[0, 0], F[1, 1], F[2, 2]
    d, e, f = F[0, 1], F[0, 2], F[1, 2]
    m1 = b * c - f * f
    m2 = a * c - e * e
    m3 = a * b - d * d
    det = a * m1 - d * (d * c - e * f) + e * (d * f - b * e)
    return (m1 + m2 + m3) / det  # (3.14)
