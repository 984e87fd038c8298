"""Jammer-to-target-LOS angle θ(x_q, s, x_j) and the detection-probability models (4.33)–(4.35).

Angles are radians at the interface; the thesis states the breakpoints and the
coefficients of (4.34)–(4.35) in **degrees** (``(6 − min θ)/4``, ``0.5 − 0.2 max θ``), so
those two formulas convert θ to degrees internally.

Boundary conventions (the thesis leaves the equalities open; chosen here):
θ < ρ2 → totally corrupted (P_d = 0.02); ρ2 ≤ θ < ρ1 → corrupted (the set J1(k));
θ ≥ ρ1 → not corrupted.  Defaults ρ1 = 6°, ρ2 = 2°, ε = 4.5e-5 /m (§4.6.1).

(4.33) as printed is 1 − εD between 2.22 km and 20 km; with ε = 4.5e-5 it is continuous
with the outer branches (0.9001 at 2.22 km, 0.1 at 20 km).  §4.6.2 uses ε = 3.3e-3, for
which 1 − εD is negative on most of that interval; we therefore clip the middle branch to
[0.1, 0.9] (the values of the outer branches), which changes the §4.6.1 law by at most
1e-4 just above 2.22 km.
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.errors import ParameterError

RHO1 = np.deg2rad(6.0)  # ρ1, §4.6.1 (half the 12° beamwidth)
RHO2 = np.deg2rad(2.0)  # ρ2, §4.6.1
EPSILON = 4.5e-5  # ε of (4.33), §4.6.1 (1/m); §4.6.2 uses 3.3e-3
PD_FAR, PD_NEAR = 0.1, 0.9  # outer branches of (4.33)
D_FAR, D_NEAR = 2.0e4, 2.22e3  # m, breakpoints of (4.33)
PD_JAMMED = 0.02  # total corruption (θ < ρ2) and floor of (4.34)


def los_angle(x_q: np.ndarray, s: np.ndarray, x_j: np.ndarray) -> np.ndarray:
    """θ(x_q, s, x_j): angle at the UAV ``s`` between the LOS to ``x_q`` and the LOS to ``x_j``.

    Positions (..., 3), broadcasting; returns radians in [0, π].
    """
    a = np.asarray(x_q, dtype=float) - np.asarray(s, dtype=float)
    b = np.asarray(x_j, dtype=float) - np.asarray(s, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # a × b
    return np.arctan2(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2), a0 * b0 + a1 * b1 + a2 * b2)


def pd_range(D: float | np.ndarray, epsilon: float = EPSILON) -> np.ndarray:
    """f1(D) of (4.33)."""
    D = np.asarray(D, dtype=float)
    mid = np.clip(1.0 - epsilon * D, PD_FAR, PD_NEAR)  # (4.33) middle branch (clipped, see module doc)
    return np.where(D > D_FAR, PD_FAR, np.where(D < D_NEAR, PD_NEAR, mid))  # (4.33)


def pd_model(D: float | np.ndarray, theta_qj: np.ndarray, theta_jj: np.ndarray | None = None,
             anti_jamming: bool | np.ndarray = False, epsilon: float = EPSILON, rho1: float = RHO1,
             rho2: float = RHO2, f1: float | np.ndarray | None = None) -> np.ndarray:
    """P_d(s, q, k) of §4.6.1, vectorized.

    ``D`` (...) UAV–target range (m); ``theta_qj`` (..., J) angles θ(x_q, s, x_j) between
    the target LOS and each jammer LOS (rad); ``theta_jj`` (..., J) angles θ(x_j, s, x̂_j)
    between the true and the estimated jammer LOS (rad), used by the spatial anti-jamming
    law (4.35) where ``anti_jamming`` (bool or bool array broadcasting with ``D``) is true.  J = 0 (shape (..., 0)) means no jammer.
    """
    if not 0 < rho2 < rho1:
        raise ParameterError("rho2 and rho1 must satisfy 0 < rho2 < rho1")
    f1 = pd_range(D, epsilon) if f1 is None else np.broadcast_to(np.asarray(f1, dtype=float), np.shape(D))  # (4.33)
    th = np.asarray(theta_qj, dtype=float)
    if th.shape[-1] == 0:
        return f1
    total = (th < rho2).any(-1)
    in_j1 = (th >= rho2) & (th < rho1)
    corrupted = in_j1.any(-1)
    th_min = np.where(in_j1, th, np.inf).min(-1)
    th_min = np.where(corrupted, th_min, rho1)
    frac = (np.rad2deg(rho1) - np.rad2deg(th_min)) / (np.rad2deg(rho1) - np.rad2deg(rho2))  # = (6 − min θ)/4
    f2 = f1 - (f1 - PD_JAMMED) * frac  # (4.34)
    pd = f2
    aj = np.asarray(anti_jamming, dtype=bool)
    if aj.any():
        if theta_jj is None:
            raise ParameterError("theta_jj: needed when anti_jamming is true (4.35)")
        tj = np.asarray(theta_jj, dtype=float)
        tj_max = np.where(in_j1, tj, -np.inf).max(-1)
        good = corrupted & (tj_max < rho2) & aj
        f3 = np.minimum(f2 + (0.5 - 0.2 * np.rad2deg(np.where(good, tj_max, 0.0))), f1)  # (4.35)
        pd = np.where(good, f3, f2)  # (4.35) "otherwise" branch = f2
    pd = np.where(corrupted, pd, f1)
    return np.where(total, PD_JAMMED, pd)


def corruption_state(theta_qj: np.ndarray, rho1: float = RHO1, rho2: float = RHO2) -> np.ndarray:
    """0 = not corrupted, 1 = corrupted (ρ2 ≤ min θ < ρ1), 2 = totally corrupted (min θ < ρ2)."""
    th = np.asarray(theta_qj, dtype=float)
    if th.shape[-1] == 0:
        return np.zeros(th.shape[:-1], dtype=int)
    m = th.min(-1)
    return np.where(m < rho2, 2, np.where(m < rho1, 1, 0))


def snr_swerling1(pd: float | np.ndarray, pfa: float) -> np.ndarray:
    """Linear SNR at which a Swerling I target is detected with probability ``pd`` at false-alarm
    probability ``pfa``: P_d = P_fa^{1/(1+SNR)}, so SNR = ln P_fa / ln P_d − 1 (chosen here to read the
    SNR off the P_d law (4.33)–(4.35); the thesis keeps radar equations out, Assumption 3)."""
    if not 0 < pfa < 1:
        raise ParameterError(f"pfa: must be in (0, 1), got {pfa!r}")
    pd = np.clip(np.asarray(pd, dtype=float), pfa * (1 + 1e-9), 1 - 1e-12)
    return np.log(pfa) / np.log(pd) - 1.0


def noise_variance_scale(pd: float | np.ndarray, pfa: float, pd_ref: float = 0.5) -> np.ndarray:
    """SNR(pd_ref) / SNR(pd): the factor of the measurement noise variances (range and angles, both ∝ 1/SNR)
    of a return detected with P_d ``pd``, relative to the noise of a return at ``pd_ref``.  P_d is clipped to
    [PD_JAMMED, PD_NEAR], the range of the law (4.33)–(4.35)."""
    pd = np.clip(np.asarray(pd, dtype=float), PD_JAMMED, PD_NEAR)
    return snr_swerling1(pd_ref, pfa) / snr_swerling1(pd, pfa)
