"""EKF and IMM (CV / CA / CT), vectorized over leading batch axes (tracks, Monte Carlo runs).

EKF: linear prediction with (4.13), nonlinear update with the radar / AOA models (4.14),
Joseph-form covariance update (as FilterPy's ``ExtendedKalmanFilter``), azimuth residual
wrapped to (−π, π].

IMM (Blom & Bar-Shalom 1988; Bar-Shalom, Li & Kirubarajan 2001 §11.6): mixing with
c̄_j = Σ_i p_ij μ_i, ω_ij = p_ij μ_i / c̄_j, model-matched EKFs, mode probabilities
μ_j ∝ c̄_j Λ_j, moment-matched combination.  Default models and transition matrix are
chosen here (``default_models``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation import motion

LOG2PI = np.log(2 * np.pi)


def ekf_predict(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x⁻ = F x, P⁻ = F P Fᵀ + Q  (F, Q (n, n) or batched (..., n, n)).  # (4.13)"""
    x = np.einsum("...ij,...j->...i", F, x)
    P = F @ P @ np.swapaxes(F, -1, -2) + Q
    return x, P


def innovation(kind: str, z: np.ndarray, zhat: np.ndarray) -> np.ndarray:
    y = np.asarray(z, dtype=float) - zhat
    i = 1 if kind == "radar" else 0
    y[..., i] = meas.wrap_angle(y[..., i])
    return y


def ekf_update(x: np.ndarray, P: np.ndarray, z: np.ndarray, kind: str, sensor: np.ndarray,
               R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """EKF update with measurement ``z`` (..., m) from ``sensor`` (..., 3).

    Returns ``(x⁺, P⁺, loglik, y, S)``; loglik is log N(y; 0, S).
    """
    zhat = meas.h(kind, x, sensor)
    H = meas.jacobian(kind, x, sensor)
    y = innovation(kind, z, zhat)
    return kf_update(x, P, y, H, R)


def kf_update(x: np.ndarray, P: np.ndarray, y: np.ndarray, H: np.ndarray,
              R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Kalman update given innovation ``y`` and (linearized) ``H``; Joseph form."""
    Ht = np.swapaxes(H, -1, -2)
    PHt = P @ Ht
    S = H @ PHt + R
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    Sinv = np.linalg.inv(S)
    K = PHt @ Sinv
    x = x + np.einsum("...ij,...j->...i", K, y)
    n = P.shape[-1]
    IKH = np.eye(n) - K @ H
    P = IKH @ P @ np.swapaxes(IKH, -1, -2) + K @ R @ np.swapaxes(K, -1, -2)
    maha = np.einsum("...i,...ij,...j->...", y, Sinv, y)
    _, logdet = np.linalg.slogdet(S)
    loglik = -0.5 * (maha + logdet + y.shape[-1] * LOG2PI)
    return x, P, loglik, y, S


def nees(x_true: np.ndarray, x_est: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Normalized estimation error squared (x − x̂)ᵀ P⁻¹ (x − x̂)."""
    e = np.asarray(x_true) - np.asarray(x_est)
    return np.einsum("...i,...i->...", e, np.linalg.solve(P, e[..., None])[..., 0])


# -------------------------------------------------------------------------- IMM
# Chosen here (not given in Chapter 4): DWNA q = 1 (m/s²)² for CV, 4 for CT, DWPA q = 50 for CA,
# CT turn rate ±0.15 rad/s (≈ 4 g at 250 m/s), switching probability 0.01 per step; tuned on the
# recorded trajectories of ``trajectories`` (IMM-IPDA, clutter 1e-4 per m·rad², no track lost).
CV_Q = 1.0
CA_Q = 50.0
CT_Q = 4.0
CT_OMEGA = 0.15
P_SWITCH = 0.01


def default_models(dt: float = 1.0, cv_q: float = CV_Q, ca_q: float = CA_Q, ct_q: float = CT_Q,
                   omega: float = CT_OMEGA) -> tuple[np.ndarray, np.ndarray]:
    """The IMM's model set on the common 9-D state: CV, CA, CT(+ω), CT(−ω) → (F (4,9,9), Q (4,9,9))."""
    mods = [motion.cv(dt, cv_q, 9), motion.ca(dt, ca_q), motion.ct(dt, ct_q, omega, 9),
            motion.ct(dt, ct_q, -omega, 9)]
    return np.stack([m[0] for m in mods]), np.stack([m[1] for m in mods])


def transition_matrix(n_models: int, p_switch: float = P_SWITCH) -> np.ndarray:
    """Markov matrix p_ij: stay with 1 − p_switch, switch uniformly to the others."""
    if not 0 <= p_switch < 1:
        raise ParameterError(f"p_switch must be in [0, 1), got {p_switch}")
    if n_models == 1:
        return np.ones((1, 1))
    M = np.full((n_models, n_models), p_switch / (n_models - 1))
    np.fill_diagonal(M, 1 - p_switch)
    return M


@dataclass
class IMM:
    """IMM over a batch of tracks: ``x`` (T, M, n), ``P`` (T, M, n, n), ``mu`` (T, M).

    ``F``, ``Q`` (M, n, n) are the model-matched linear dynamics; ``Pi`` (M, M) the
    mode transition matrix (row i → column j).
    """

    F: np.ndarray
    Q: np.ndarray
    Pi: np.ndarray
    x: np.ndarray
    P: np.ndarray
    mu: np.ndarray
    cbar: np.ndarray = field(default=None)

    @classmethod
    def init(cls, x0: np.ndarray, P0: np.ndarray, F: np.ndarray | None = None, Q: np.ndarray | None = None,
             Pi: np.ndarray | None = None, mu0: np.ndarray | None = None, dt: float = 1.0) -> IMM:
        """Start every model of every track at ``x0`` (T, n), ``P0`` (T, n, n) or (n, n)."""
        if F is None:
            F, Q = default_models(dt)
        M = F.shape[0]
        Pi = transition_matrix(M) if Pi is None else np.asarray(Pi, dtype=float)
        if not np.allclose(Pi.sum(1), 1.0):
            raise ParameterError("Pi: rows of the mode transition matrix must sum to 1")
        x0 = np.atleast_2d(np.asarray(x0, dtype=float))
        T, n = x0.shape
        P0 = np.broadcast_to(np.asarray(P0, dtype=float), (T, n, n)).copy()
        mu0 = np.full(M, 1.0 / M) if mu0 is None else np.asarray(mu0, dtype=float)
        return cls(F=F, Q=Q, Pi=Pi, x=np.repeat(x0[:, None], M, 1), P=np.repeat(P0[:, None], M, 1),
                   mu=np.broadcast_to(mu0, (T, M)).copy())

    def predict(self) -> None:
        """Mixing (interaction) and model-matched prediction."""
        cbar = self.mu @ self.Pi  # (T, M): c̄_j = Σ_i p_ij μ_i
        cbar = np.maximum(cbar, 1e-300)
        w = self.Pi[None] * self.mu[:, :, None] / cbar[:, None, :]  # ω_ij (T, i, j)
        x0 = np.einsum("tij,tin->tjn", w, self.x)
        d = self.x[:, :, None, :] - x0[:, None, :, :]  # (T, i, j, n)
        P0 = np.einsum("tij,tijab->tjab", w, self.P[:, :, None] + d[..., :, None] * d[..., None, :])
        self.x, self.P = ekf_predict(x0, P0, self.F[None], self.Q[None])
        self.cbar = cbar

    def update(self, z: np.ndarray, kind: str, sensor: np.ndarray, R: np.ndarray,
               mask: np.ndarray | None = None) -> np.ndarray:
        """Model-matched EKF updates and mode-probability update; ``z`` (T, m), ``sensor`` (T, 3).

        ``mask`` (T,) bool selects the tracks that have a measurement (others keep the
        prediction, μ = c̄).  Returns the per-track log-likelihood of the IMM (T,).
        """
        if self.cbar is None:
            self.cbar = self.mu @ self.Pi
        sensor = np.asarray(sensor, dtype=float)
        s = sensor[:, None, :] if sensor.ndim == 2 else sensor
        zz = np.asarray(z, dtype=float)[:, None, :]
        xu, Pu, ll, _, _ = ekf_update(self.x, self.P, zz, kind, s, R)
        lw = ll + np.log(self.cbar)
        lmax = lw.max(1, keepdims=True)
        tot = lmax[:, 0] + np.log(np.exp(lw - lmax).sum(1))
        mu = np.exp(lw - tot[:, None])
        if mask is None:
            self.x, self.P, self.mu = xu, Pu, mu
        else:
            m = np.asarray(mask, dtype=bool)
            self.x = np.where(m[:, None, None], xu, self.x)
            self.P = np.where(m[:, None, None, None], Pu, self.P)
            self.mu = np.where(m[:, None], mu, self.cbar)
            tot = np.where(m, tot, 0.0)
        self.cbar = None
        return tot

    def skip_update(self) -> None:
        """No measurement this scan (missed detection / passive mode): μ = c̄."""
        if self.cbar is not None:
            self.mu = self.cbar
            self.cbar = None

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Moment-matched combined estimate (x (T, n), P (T, n, n))."""
        x = np.einsum("tm,tmn->tn", self.mu, self.x)
        d = self.x - x[:, None]
        P = np.einsum("tm,tmab->tab", self.mu, self.P + d[..., :, None] * d[..., None, :])
        return x, P
