"""Predictive P_d and the PCRLB part of the RHC objective for a batch of candidates (§4.4.1).

For every candidate c (UAV control sequence + radar-mode sequence of (4.30)), UAV s,
target q and future step h:

* the UAV waypoints and headings come from ``kinematics.propagate`` (4.2)–(4.4);
* P_d = 0 when the predicted target is outside the FOV (§4.6, array face along the heading);
* otherwise P_d follows (4.33)–(4.35) with the predicted LOS angles
  θ(x̂_q, s, x̂_j).  §4.4.1: "once the radar systems start operating in passive mode, the
  probability of detection in IRF in the next L steps will increase" and "when
  θ < ρ2 the detection probability in the IRF will not increase".  We model this (our
  reading, the thesis gives no formula) as: spatial anti-jamming (4.35) is available at step
  h when one of the steps k+h−L … k+h−1 was passive — the candidate's own steps or the
  past ones, ``passive_now`` (the flags of the last L steps up to k, or one bool for k);
  its input θ(x_j, s, x̂_j) is the angular error of the
  jammer estimate, ``jammer_angle_error`` (from the jammer tracks' covariances);
  otherwise (4.34) applies; θ < ρ2 gives 0.02 either way;
* optionally the range law f1 is replaced by the track-logic estimate M_c/N_c
  (``pd_track``, §4.4.1) inside (4.34)–(4.35);
* optionally (``jammer_los_spread``, the missions' default, chosen here) P_d is the *expected*
  law over the jammer LOS uncertainty: the thesis models P_d "considering ... the accuracy of
  jammer state estimates"; with θ(x̂_q, s, x̂_j) alone a jammer estimate that has drifted by
  1–2 km (no passive scan for a minute) predicted no corruption where the true geometry was
  jammed, and the RHC neither avoided that geometry nor valued a passive scan.  The three
  sigma points of ``los_sigma_points`` use the jammer estimate's rms angular error.

``L`` = 3 (§4.6).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.estimation import detection, kinematics, measurement, pcrlb
from airsurv_opt.estimation.motion import pos_index

if TYPE_CHECKING:
    import casadi as ca

L_STEPS = 3  # L of §4.4.1, §4.6


def anti_jamming_available(modes: np.ndarray, L: int = L_STEPS,
                           passive_now: bool | Sequence[bool] = False) -> np.ndarray:
    """(C, H) bool: a passive step among the previous L steps of future step k+h (§4.4.1: "once the
    radar systems start operating in passive mode, the probability of detection in IRF in the next
    L steps will increase").

    ``passive_now``: a bool — step k was passive — or a sequence of the passive flags of the last
    steps, oldest first, the last one being step k (…, k−2, k−1, k).  The window of k+h is
    k+h−L … k+h−1, so with L = 3 a passive scan at k−1 (k−2) still gives anti-jamming at k+1
    (and k+2 for k−1); a bool alone forgets them (the objective then under-valued the active-first
    pattern right after a passive scan and alternated passive / active like PPA1P1)."""
    modes = np.asarray(modes, dtype=bool)
    C, H = modes.shape
    past = np.atleast_1d(np.asarray(passive_now, dtype=bool))
    if past.size == 0:
        past = np.zeros(1, dtype=bool)
    P = past.size  # index P-1 = step k
    passive = np.concatenate([np.broadcast_to(past, (C, P)), ~modes], 1)
    out = np.zeros((C, H), dtype=bool)
    for h in range(H):  # future step k+h+1 = index P+h
        lo = max(0, P + h - L)
        out[:, h] = passive[:, lo:P + h].any(1)
    return out


def _angle_axes(e, shape):
    """(S, J, H) or (C, S, J, H) per-jammer angles → broadcast to the (C, S, Q, H, J) of θ."""
    e = np.asarray(e, dtype=float)
    if e.ndim == 4:
        return np.broadcast_to(np.swapaxes(e, -1, -2)[:, :, None], shape)
    return np.broadcast_to(np.moveaxis(e, 1, -1)[None, :, None], shape)


def los_sigma_points(
    theta: np.ndarray | ca.SX | ca.MX, spread: float | np.ndarray | ca.SX | ca.MX
) -> tuple[tuple[np.ndarray | ca.SX | ca.MX, float], ...]:
    """Unscented points of the true θ(x_q, s, x_j) given the estimate θ̂ and the jammer LOS's rms angular
    error ``spread`` (2D, isotropic: σ = spread/√2 per axis; the 2n = 4 points at ±√2σ = ±spread): θ̂ + e,
    |θ̂ − e| (along the target–jammer direction) and √(θ̂² + e²) (across it, twice).  Weights 1/4, 1/4, 1/2."""
    # operators only (abs, ** 0.5): the same function serves numpy arrays and CasADi expressions (models.rhc_ecm)
    return ((theta + spread, 0.25), (abs(theta - spread), 0.25), ((theta * theta + spread * spread) ** 0.5, 0.5))


def predict_pd(uav_pos: np.ndarray, uav_heading: np.ndarray, target_pos: np.ndarray, jammer_pos: np.ndarray,
               modes: np.ndarray, jammer_angle_error: np.ndarray | None = None, L: int = L_STEPS,
               passive_now: bool | Sequence[bool] = False, epsilon: float = detection.EPSILON,
               pd_track: np.ndarray | None = None, jammer_los_spread: np.ndarray | None = None) -> np.ndarray:
    """P_d (C, S, Q, H) for candidate waypoints ``uav_pos`` (C, S, H, 3), headings (C, S, H),
    predicted targets (Q, H, 3), predicted jammers (J, H, 3), modes (C, H).

    ``jammer_angle_error`` (S, J, H) or broadcastable, or (C, S, J, H) per candidate:
    θ(x_j, s, x̂_j) in rad (default 0 — a perfect jammer estimate).  ``pd_track`` optional M_c/N_c estimates, (Q,) per target or
    (S, Q) per UAV and target; they replace the range law f1 (4.33) inside (4.34)–(4.35).
    """
    tp = np.asarray(target_pos, dtype=float)[None, None]  # (1, 1, Q, H, 3)
    up = np.asarray(uav_pos, dtype=float)[:, :, None]  # (C, S, 1, H, 3)
    fov = measurement.in_fov(tp, up, np.asarray(uav_heading)[:, :, None])  # §4.6
    D = np.linalg.norm(tp - up, axis=-1)
    jp = np.moveaxis(np.asarray(jammer_pos, dtype=float), 0, -2)[None, None, None]  # (1, 1, 1, H, J, 3)
    th_qj = detection.los_angle(tp[..., None, :], up[..., None, :], jp)  # (C, S, Q, H, J)
    th_jj = np.zeros(th_qj.shape) if jammer_angle_error is None else _angle_axes(jammer_angle_error, th_qj.shape)
    aj = anti_jamming_available(modes, L, passive_now)[:, None, None, :]  # (C, 1, 1, H)
    if pd_track is None:
        f1 = None
    else:
        pt = np.asarray(pd_track, dtype=float)
        pt = pt[None, None, :, None] if pt.ndim == 1 else pt[None, :, :, None]  # (Q,) or (S, Q)
        f1 = np.broadcast_to(pt, D.shape)
    if jammer_los_spread is None:
        pd = detection.pd_model(D, th_qj, th_jj, anti_jamming=aj, epsilon=epsilon, f1=f1)  # (4.33)–(4.35)
    else:  # expected P_d over the jammer LOS uncertainty
        e = _angle_axes(jammer_los_spread, th_qj.shape)
        pd = sum(wt * detection.pd_model(D, th, th_jj, anti_jamming=aj, epsilon=epsilon, f1=f1)
                 for th, wt in los_sigma_points(th_qj, e))
    return pd * fov


def evaluate(J0: np.ndarray, F: np.ndarray, Gamma: np.ndarray, target_pred: np.ndarray, jammer_pred: np.ndarray,
             uav_pos0: np.ndarray, uav_heading0: np.ndarray, bank: np.ndarray, fpa: np.ndarray, modes: np.ndarray,
             jammer_angle_error: np.ndarray | None = None, decay: np.ndarray | None = None,
             clutter_density: float = measurement.CLUTTER_DENSITY, passive_now: bool = False,
             R: np.ndarray | None = None, epsilon: float = detection.EPSILON, pd_track: np.ndarray | None = None,
             **kin: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Objective term A_kᵀ U_k (4.21) of every candidate (C,), plus traces (C, Q, H) and P_d.

    ``target_pred`` (Q, H, n) predicted target states (n = 6 or 9), ``jammer_pred`` (J, H, 3)
    predicted jammer positions; controls ``bank``/``fpa`` (C, S, H); ``modes`` (C, H);
    ``epsilon`` the ε of (4.33) (the scenario's: 4.5e-5 in §4.6.1), ``pd_track`` as in ``predict_pd``.
    """
    pos, chi = kinematics.propagate(uav_pos0, uav_heading0, bank, fpa, **kin)  # (4.2)–(4.4)
    n = target_pred.shape[-1]
    tpos = target_pred[..., pos_index(n)]
    pd = predict_pd(pos, chi, tpos, jammer_pred, modes, jammer_angle_error, passive_now=passive_now,
                    epsilon=epsilon, pd_track=pd_track)
    traces = pcrlb.predictive_pcrlb(J0, F, Gamma, target_pred, pos, modes, "radar", R=R, pd=pd,
                                    clutter_density=clutter_density)  # (4.16)–(4.19)
    return pcrlb.rhc_objective(traces, modes, decay), traces, pd  # (4.20)–(4.21)
