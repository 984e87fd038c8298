"""PCRLB recursion (4.16)–(4.18) with the IRF, multi-UAV FIM sum, predictive PCRLB (4.19)–(4.21).

The expectation in (4.18) is evaluated at the predicted target state (the usual
predictive-PCRLB approximation of [34]); the measurement Jacobian only touches the
position components, so J_Z is assembled from 3×3 position blocks.

Radar modes (4.1): u = 1 active → targets get radar (range, az, el) information and
jammers none; u = 0 passive → jammers get AOA (az, el) information, targets none.
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import irf as irf_mod
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation.motion import pos_index


def inv_spd(A: np.ndarray) -> np.ndarray:
    """Inverse of symmetric positive-definite matrices (..., n, n), symmetrized."""
    Ai = np.linalg.inv(A)
    return 0.5 * (Ai + np.swapaxes(Ai, -1, -2))


def prior_information(J_prev: np.ndarray, F: np.ndarray, Gamma: np.ndarray) -> np.ndarray:
    """J_X(x_k) = [Γ_{k−1} + F J(x_{k−1})⁻¹ Fᵀ]⁻¹.  # (4.17)"""
    return inv_spd(Gamma + F @ inv_spd(J_prev) @ np.swapaxes(F, -1, -2))  # (4.17)


def inv3(A: np.ndarray) -> np.ndarray:
    """Closed-form inverse of 3×3 matrices (..., 3, 3) (adjugate / determinant)."""
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    co = np.stack([np.stack([e * i - f * h, c * h - b * i, b * f - c * e], -1),
                   np.stack([f * g - d * i, a * i - c * g, c * d - a * f], -1),
                   np.stack([d * h - e * g, b * g - a * h, a * e - b * d], -1)], -2)
    det = a * co[..., 0, 0] + b * co[..., 1, 0] + c * co[..., 2, 0]
    return co / det[..., None, None]


def position_information(kind: str, target_pos: np.ndarray, sensor_pos: np.ndarray, R: np.ndarray,
                         weight: float | np.ndarray | None = None) -> np.ndarray:
    """Hᵀ Σ⁻¹ H restricted to position (..., 3, 3) for one sensor per entry, times ``weight`` (...).

    For diagonal Σ this is the closed form (3.5b)/(3.11b): u uᵀ/(d² σ_θ² cos²φ) +
    v vᵀ/(d² σ_φ²) [+ q qᵀ/σ_d² in active mode], with u, v, q of (3.6), (3.12).
    """
    R = np.asarray(R, dtype=float)
    if np.count_nonzero(R - np.diag(np.diagonal(R))):
        Jp = meas.radar_jacobian_pos(target_pos, sensor_pos)
        if kind == "aoa":
            Jp = Jp[..., 1:, :]
        I = np.swapaxes(Jp, -1, -2) @ np.linalg.inv(R) @ Jp
        return I if weight is None else I * np.asarray(weight)[..., None, None]
    var = np.diagonal(R)
    if kind == "radar":
        var_r, var_t, var_p = var
    elif kind == "aoa":
        var_r, (var_t, var_p) = None, var
    else:
        raise ParameterError(f"kind must be 'radar' or 'aoa', got {kind!r}")
    dv = np.asarray(target_pos, dtype=float) - np.asarray(sensor_pos, dtype=float)
    dx, dy, dz = dv[..., 0], dv[..., 1], dv[..., 2]
    rho2 = dx * dx + dy * dy
    d2 = rho2 + dz * dz
    w = 1.0 if weight is None else np.asarray(weight, dtype=float)
    # with u = [−sinθ, cosθ, 0] (3.6):  u uᵀ/(d² σ_θ² cos²φ) = [dy², −dx dy, 0; ·, dx², 0; 0, 0, 0]/(ρ⁴ σ_θ²)   Φ1 (3.5b)
    a = w / (rho2 * rho2 * var_t)
    # with v = [−sinφ cosθ, −sinφ sinθ, cosφ] (3.6): v = [−dx dz, −dy dz, ρ²]/(ρ d);  Φ2 = v vᵀ/(d² σ_φ²)  (3.5b)
    b = w / (rho2 * d2 * d2 * var_p)
    vx, vy, vz = -dx * dz, -dy * dz, rho2
    I00 = a * dy * dy + b * vx * vx
    I01 = -a * dx * dy + b * vx * vy
    I11 = a * dx * dx + b * vy * vy
    I02 = b * vx * vz
    I12 = b * vy * vz
    I22 = b * vz * vz
    if var_r is not None:  # q = [dx, dy, dz]/d (3.12);  Φ3 = q qᵀ/σ_d²  (3.11b)
        c = w / (d2 * var_r)
        I00, I01, I02 = I00 + c * dx * dx, I01 + c * dx * dy, I02 + c * dx * dz
        I11, I12, I22 = I11 + c * dy * dy, I12 + c * dy * dz, I22 + c * dz * dz
    return np.stack([np.stack([I00, I01, I02], -1), np.stack([I01, I11, I12], -1),
                     np.stack([I02, I12, I22], -1)], -2)


def measurement_information(kind: str, x: np.ndarray, sensors: np.ndarray, R: np.ndarray,
                            pd: float | np.ndarray = 1.0, clutter_density: float = 0.0) -> np.ndarray:
    """J_Z(x_k) = Σ_s r_s Hᵀ_s Σ⁻¹ H_s (multi-UAV sum, §4.3.3).  # (4.18)

    ``x`` (..., n) target state, ``sensors`` (..., S, 3); ``pd`` (..., S) detection
    probabilities (0 outside the FOV), ``clutter_density`` in measurement units.
    Returns (..., n, n).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    p = pos_index(n)
    Ip = position_information(kind, x[..., None, :][..., p], sensors, R)  # (..., S, 3, 3)
    nz = 3 if kind == "radar" else 2
    r = irf_mod.irf(pd, irf_mod.whitened_density(clutter_density, R), nz)  # r_k of (4.18)
    Ipos = (np.broadcast_to(r, Ip.shape[:-2])[..., None, None] * Ip).sum(-3)  # Σ_s
    J = np.zeros(Ipos.shape[:-2] + (n, n))
    J[..., p[:, None], p[None, :]] = Ipos
    return J


def pcrlb_step(J_prev: np.ndarray, F: np.ndarray, Gamma: np.ndarray, Jz: np.ndarray) -> np.ndarray:
    """J(x_k) = J_X(x_k) + J_Z(x_k).  # (4.16)"""
    return prior_information(J_prev, F, Gamma) + Jz  # (4.16)


def predictive_pcrlb(J0: np.ndarray, F: np.ndarray, Gamma: np.ndarray, x_pred: np.ndarray, uav_pos: np.ndarray,
                     observe: bool | np.ndarray, kind: str = "radar", R: np.ndarray | None = None,
                     pd: float | np.ndarray = 1.0, clutter_density: float = 0.0,
                     return_info: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Predicted traces tr(J⁻¹(x_{q,k+h})) for a batch of candidate UAV paths / mode sequences.

    ``J0`` (Q, n, n) current FIMs of the Q objects (targets, or jammers with ``kind="aoa"``);
    ``F``, ``Gamma`` (n, n) or (Q, n, n); ``x_pred`` (Q, H, n) predicted object states;
    ``uav_pos`` (C, S, H, 3) candidate UAV waypoints (from ``kinematics.propagate``);
    ``observe`` (C, H) bool — whether the objects are measured at step h (u_{k+h} = 1 for
    targets, u_{k+h} = 0 for jammers); ``pd`` broadcastable to (C, S, Q, H) (0 outside the
    FOV).  Returns traces (C, Q, H) — the entries of G̃_{Q,k+h} (4.19) — and optionally the
    final FIMs (C, Q, n, n).
    """
    J0 = np.asarray(J0, dtype=float)
    x_pred = np.asarray(x_pred, dtype=float)
    uav_pos = np.asarray(uav_pos, dtype=float)
    if x_pred.ndim != 3 or uav_pos.ndim != 4:
        raise ParameterError("x_pred must be (Q, H, n) and uav_pos (C, S, H, 3)")
    Qn, H, n = x_pred.shape
    C, S = uav_pos.shape[:2]
    if uav_pos.shape[2] != H:
        raise ParameterError(f"uav_pos: horizon {uav_pos.shape[2]} differs from x_pred horizon {H}")
    R = meas.noise_cov(kind) if R is None else np.asarray(R, dtype=float)
    observe = np.broadcast_to(np.asarray(observe, dtype=bool), (C, H))
    p = pos_index(n)
    # position information for every (C, S, Q, H): (C, S, Q, H, 3, 3)
    tp = x_pred[..., p][None, None]  # (1, 1, Q, H, 3)
    up = uav_pos[:, :, None]  # (C, S, 1, H, 3)
    nz = 3 if kind == "radar" else 2
    r = irf_mod.irf(np.broadcast_to(pd, (C, S, Qn, H)), irf_mod.whitened_density(clutter_density, R), nz)  # (4.18)
    r = r * observe[:, None, None, :]
    Ipos = position_information(kind, tp, up, R, weight=r).sum(1)  # Σ_s r_s H'Σ⁻¹H  (4.18), multi-UAV sum
    # (4.16)–(4.17) in covariance form P = J⁻¹: with P⁻ = Γ + F P Fᵀ (the inverse of (4.17)),
    # J = (P⁻)⁻¹ + E I Eᵀ (E selects positions), the matrix inversion lemma gives
    # P = P⁻ − P⁻E (I₃ + I Eᵀ P⁻ E)⁻¹ I Eᵀ P⁻ — only 3×3 inverses, identical to (4.16).
    traces = np.empty((C, Qn, H))
    P = inv_spd(J0)  # (Q, n, n): the first prior step is shared by all candidates
    Ft = np.swapaxes(F, -1, -2)
    eye3 = np.eye(3)
    for h in range(H):
        Pm = Gamma + F @ P @ Ft  # [J_X]⁻¹ (4.17)
        B = Pm[..., :, p]  # P⁻ E  (..., n, 3)
        Ih = Ipos[:, :, h]  # (C, Q, 3, 3)
        Minv = inv3(eye3 + Ih @ B[..., p, :])
        P = Pm - B @ (Minv @ Ih) @ np.swapaxes(B, -1, -2)  # [J_X + J_Z]⁻¹ (4.16)
        P = 0.5 * (P + np.swapaxes(P, -1, -2))
        traces[:, :, h] = np.trace(P, axis1=-2, axis2=-1)
    return (traces, inv_spd(P)) if return_info else traces


def mode_sequences(H: int) -> np.ndarray:
    """The two admissible radar-mode sequences of (4.30): u_{k+1} ∈ {0,1}, u_{k+H} = 1 − u_{k+1},
    u_{k+2..k+H−1} = 1.  Returns (2, H) bool: row 0 starts passive, row 1 active."""
    if H < 2:
        raise ParameterError(f"H must be >= 2 for (4.30), got {H}")
    u = np.ones((2, H), dtype=bool)
    u[0, 0], u[0, -1] = False, True  # (4.30)
    u[1, 0], u[1, -1] = True, False  # (4.30)
    return u


def rhc_objective(traces: np.ndarray, active: np.ndarray, decay: np.ndarray | None = None) -> np.ndarray:
    """A_kᵀ U_k with U_{k+h} = u_{k+h} 1ᵀ G̃_{Q,k+h}.  # (4.20) (4.21)

    ``traces`` (C, Q, H), ``active`` (C, H), ``decay`` (H,) (default all ones).
    """
    traces = np.asarray(traces, dtype=float)
    H = traces.shape[-1]
    a = np.ones(H) if decay is None else np.asarray(decay, dtype=float)
    U = np.asarray(active, dtype=float) * traces.sum(-2)  # (4.20)
    return U @ a  # (4.21)
