"""Gating and (IMM-)IPDA data association in clutter (4.14), gated with the FOV and P_d.

IPDA (Mušicki, Evans & Stanković 1994) with Poisson clutter of density λ per unit
measurement volume; the PDA of Bar-Shalom & Tse is its special case with the target
existence fixed to 1 (the association weights are the same).  For an IMM track the
update is model by model (IMM-IPDA, Mušicki & Suvorova): model j validates the
measurements i with d²_ij = ν_ijᵀ S_j⁻¹ ν_ij ≤ γ and gets

    Λ_j = 1 − P_d P_G + P_d Σ_i N(ν_ij; 0, S_j) / λ,
    β_0j = (1 − P_d P_G)/Λ_j,   β_ij = P_d N(ν_ij; 0, S_j)/(λ Λ_j),
    x_j⁺ = x_j + K_j Σ β_ij ν_ij,
    P_j⁺ = β_0j P_j + (1 − β_0j)(P_j − K_j S_j K_jᵀ) + K_j (Σ β_ij ν_ij ν_ijᵀ − ν_j ν_jᵀ) K_jᵀ,

μ_j ∝ c̄_j Λ_j, and with Λ = Σ_j c̄_j Λ_j the existence probability
χ⁺ = Λ χ⁻ / (1 − χ⁻ + Λ χ⁻).

P_d is the detection probability of the scan (from ``detection.pd_model``) and must be
set to 0 when the predicted target is outside the sensor FOV (``measurement.in_fov``) or
the radar is passive: then nothing is validated, Λ = 1 and only the prediction remains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation.filters import IMM, innovation

GATE_PROB = 0.99  # P_G of the validation gate (chosen here)
P_SURVIVE = 0.98  # existence Markov chain: P(exists at k | exists at k−1) (chosen here)


def gate_threshold(nz: int, gate_prob: float = GATE_PROB) -> float:
    """γ with P(χ²_nz ≤ γ) = P_G."""
    if not 0 < gate_prob < 1:
        raise ParameterError(f"gate_prob must be in (0, 1), got {gate_prob}")
    return float(chi2.ppf(gate_prob, nz))


def predict_existence(chi: float | np.ndarray, p_survive: float = P_SURVIVE) -> float | np.ndarray:
    return p_survive * np.asarray(chi, dtype=float)


@dataclass
class PDAResult:
    x: np.ndarray  # (M, n) updated model states
    P: np.ndarray  # (M, n, n)
    mu: np.ndarray  # (M,) updated mode probabilities
    existence: float
    beta: np.ndarray  # (M, m+1): β_0j then β_ij
    validated: np.ndarray  # (M, m) bool
    lam_ratio: float  # Λ


def ipda_update(x: np.ndarray, P: np.ndarray, Z: np.ndarray, kind: str, sensor: np.ndarray, R: np.ndarray, pd: float,
                density: float, cbar: np.ndarray | None = None, existence: float = 1.0,
                gate_prob: float = GATE_PROB) -> PDAResult:
    """IMM-IPDA update of one track: ``x`` (M, n), ``P`` (M, n, n) predicted model states
    (M = 1 for a single-model IPDA/PDA), ``cbar`` (M,) predicted mode probabilities, ``Z``
    (m, nz) the scan's measurements, ``existence`` the *predicted* existence probability."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    P = np.asarray(P, dtype=float).reshape(x.shape[0], x.shape[1], x.shape[1])
    M = x.shape[0]
    cbar = np.ones(M) / M if cbar is None else np.asarray(cbar, dtype=float)
    Z = np.asarray(Z, dtype=float).reshape(-1, R.shape[0])
    m = Z.shape[0]
    if not 0 <= pd <= 1:
        raise ParameterError(f"pd must be in [0, 1], got {pd}")
    if density <= 0 and m > 0 and pd > 0:
        raise ParameterError("density: clutter density must be > 0 when measurements are present")
    if pd == 0 or m == 0:
        lam_ratio = np.full(M, 1.0 - pd * gate_prob)
        beta = np.zeros((M, m + 1))
        beta[:, 0] = 1.0
        validated = np.zeros((M, m), dtype=bool)
        xn, Pn = x.copy(), P.copy()
    else:
        zhat = meas.h(kind, x, sensor)  # (M, nz)
        H = meas.jacobian(kind, x, sensor)  # (M, nz, n)
        S = H @ P @ np.swapaxes(H, -1, -2) + R
        S = 0.5 * (S + np.swapaxes(S, -1, -2))
        Sinv = np.linalg.inv(S)
        nu = innovation(kind, Z[None, :, :], zhat[:, None, :])  # (M, m, nz)
        d2 = np.einsum("jia,jab,jib->ji", nu, Sinv, nu)
        validated = d2 <= gate_threshold(R.shape[0], gate_prob)
        _, logdet = np.linalg.slogdet(S)
        lik = np.exp(-0.5 * (d2 + logdet[:, None] + R.shape[0] * np.log(2 * np.pi))) * validated  # N(ν; 0, S)
        lam_ratio = 1.0 - pd * gate_prob + pd * lik.sum(1) / density
        beta = np.concatenate([np.full((M, 1), 1.0 - pd * gate_prob), pd * lik / density], 1)
        beta /= lam_ratio[:, None]
        K = P @ np.swapaxes(H, -1, -2) @ Sinv  # (M, n, nz)
        bi = beta[:, 1:]
        nu_c = np.einsum("ji,jia->ja", bi, nu)  # combined innovation
        xn = x + np.einsum("jna,ja->jn", K, nu_c)
        Pc = P - K @ S @ np.swapaxes(K, -1, -2)
        spread = np.einsum("ji,jia,jib->jab", bi, nu, nu) - nu_c[:, :, None] * nu_c[:, None, :]
        b0 = beta[:, 0][:, None, None]
        Pn = b0 * P + (1 - b0) * Pc + K @ spread @ np.swapaxes(K, -1, -2)
        Pn = 0.5 * (Pn + np.swapaxes(Pn, -1, -2))
    w = cbar * lam_ratio
    Lam = float(w.sum())
    mu = w / Lam
    ex = Lam * existence / (1.0 - existence + Lam * existence)
    return PDAResult(x=xn, P=Pn, mu=mu, existence=float(ex), beta=beta, validated=validated, lam_ratio=Lam)


def imm_ipda_step(imm: IMM, t: int, Z: np.ndarray, kind: str, sensor: np.ndarray, R: np.ndarray, pd: float,
                  density: float, existence: float, gate_prob: float = GATE_PROB) -> PDAResult:
    """IMM-IPDA update of track ``t`` of a (predicted) ``filters.IMM`` batch, in place.

    ``existence`` is the track's existence probability *before* prediction; the existence
    prediction ``P_SURVIVE`` is applied here.  Returns the PDAResult (existence updated)."""
    cbar = imm.cbar[t] if imm.cbar is not None else imm.mu[t] @ imm.Pi
    res = ipda_update(imm.x[t], imm.P[t], Z, kind, sensor, R, pd, density, cbar, predict_existence(existence),
                      gate_prob)
    imm.x[t], imm.P[t], imm.mu[t] = res.x, res.P, res.mu
    return res


def imm_finish_scan(imm: IMM) -> None:
    """Mark the scan's updates done (the next ``predict`` mixes from the updated μ)."""
    imm.cbar = None
