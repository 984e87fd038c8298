"""The per-step receding-horizon problem (4.30) of §4.4: data, decisions and the vectorized numpy evaluator.

``StepProblem`` holds everything the objective A_kᵀ(U_k + P_k) of (4.30) needs at step k
(current UAV states, fused target covariances, predicted targets and jammers, the jammer
estimates' angular errors, the passive flags of the last L scans, the step index k).
``evaluate`` scores a batch of candidates (controls (C, S, H) + mode sequences (C, H)); it is the
numpy twin of the CasADi expression in ``airsurv_opt.models.rhc_ecm`` (``tests/test_ecm_objective.py``
checks that they agree), the fitness of the GA, the path planner of the baselines and the scorer
with which the mission re-scores every decision (``score``).

A decision maker is any callable ``decide(problem, rng) -> result.StepResult`` (``DecisionMaker``)
whose ``decision`` is a ``Decision``: the plan over the horizon (controls of the H steps and the
mode sequence u_{k+1..k+H}); the mission flies its first step.

Terms:
* predicted PCRLB traces G̃_{Q,k+h} (4.19) through ``estimation.pcrlb.predictive_pcrlb``
  (4.16)–(4.18) with P_d from ``estimation.predictive.predict_pd`` ((4.33)–(4.35), FOV,
  anti-jamming within L steps after a passive step), U_{k+h} = u_{k+h} 1ᵀ G̃ (4.20), A_kᵀ U_k (4.21);
* §4.4.1: "the detection probability used in the IRF is M_c/N_c" — ``pd_track`` (S, Q), the
  track logic's associated share of the last N_c frames, takes the place of the range law f1
  inside (4.34)–(4.35) (the mission always passes it; ``None`` falls back to f1 (4.33)).  It makes
  the predicted information of an active scan depend on how long the radar has been passive, so
  that deferring the active scan (pattern u_{k+1} = 0) is not free while the real track coasts;
* θ(x_j, s, x̂_j) of (4.35) at k+h comes from the jammer tracks' covariance predicted to k+h;
  for the pattern u_{k+1} = 0 that covariance includes the AOA update of the passive scan at
  k+1 (``jammer_angle_error_passive``), so that a passive scan is credited with the better
  jammer estimates it brings;
* ``trace="position"`` (default, chosen here) uses the trace of the *position* block of
  J⁻¹ in G̃ (4.19) — the quantity of the position RMSE in Tables 4.1–4.2.  The full-state
  trace (``trace="full"``, ``estimation.pcrlb.predictive_pcrlb``) adds m², m²/s² and m²/s⁴, whose
  velocity/acceleration terms make the passive-first pattern (first term 0) look cheaper;
* ``expected_pd`` (the missions set it from the scenario's ``expected_pd``): P_d is the
  mean of the law over the jammer LOS uncertainty (``predictive.los_sigma_points``, spreads
  ``jammer_angle_error``, the same for both patterns: a passive scan does not move the truth);
* penalties p1…p5 (4.23)–(4.29), P(k) (4.28), P_k (4.29).  (4.25) is printed without the
  ", 0" of the other max(·, 0) terms; it is read as max(α4 d_S^J − D, 0) like (4.24).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from airsurv_opt.estimation import detection, irf, kinematics, pcrlb, predictive
from airsurv_opt.estimation.measurement import CLUTTER_DENSITY, noise_cov
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.result import StepResult


@dataclass
class StepProblem:
    """The data of the step problem (4.30) at step k (built by ``missions.ecm_tracking.EcmMission.problem``)."""

    pos0: np.ndarray  # (S, 3) UAV positions at step k
    heading0: np.ndarray  # (S,)
    P0: np.ndarray  # (Q, n, n) fused target covariances at k (J0 = P0⁻¹)
    F: np.ndarray  # (n, n) prediction model of the PCRLB (4.13)
    Gamma: np.ndarray  # (n, n)
    target_pred: np.ndarray  # (Q, H, n) predicted target states k+1..k+H
    jammer_pred: np.ndarray  # (J, H, 3) predicted jammer positions
    jammer_angle_error: np.ndarray  # (S, J, H) θ(x_j, s, x̂_j) predicted (rad)
    passive_now: bool | tuple  # step k passive, or the passive flags of steps k−L+1 … k (oldest first)
    epsilon: float
    decay: np.ndarray  # (H,) a_{k+h}
    w: np.ndarray  # (5,) w1..w5
    alpha: np.ndarray  # (6,) α1..α6
    limits: dict  # h_min, h_max, d_target, d_jammer, d_uav_min, d_uav_max
    max_bank: float = kinematics.MAX_BANK
    max_fpa: float = kinematics.MAX_FPA
    L: int = predictive.L_STEPS
    clutter_density: float = CLUTTER_DENSITY
    trace: str = "position"  # "position": tr of the position block of J⁻¹; "full": tr J⁻¹ (see module doc)
    pd_track: np.ndarray | None = None  # (S, Q) M_c/N_c of §4.4.1 (replaces f1 (4.33) in the IRF); None: f1
    # (S, J, H) θ(x_j, s, x̂_j) predicted when u_{k+1} = 0: the passive scan at k+1 measures the jammers' AOA
    # (None: same as jammer_angle_error)
    jammer_angle_error_passive: np.ndarray | None = None
    expected_pd: bool = False  # P_d as the mean over the jammer LOS uncertainty (module doc)
    k: int = 0  # the step index (the mission's clock; fixed mode schedules of the baselines use it)
    # Σ of (4.14) of the active radar (None: measurement.noise_cov("radar"), the default the CasADi twin
    # models.rhc_ecm is built for); snr_pfa: when set, the FIM of a return with predicted P_d is divided by
    # detection.noise_variance_scale(P_d, snr_pfa) (noise ∝ 1/SNR of the P_d law; off by default)
    R: np.ndarray | None = None
    snr_pfa: float | None = None

    def radar_cov(self) -> np.ndarray:
        """Σ of the active radar (4.14)."""
        return noise_cov("radar") if self.R is None else self.R

    def angle_error_for(self, first_mode_active: bool) -> np.ndarray:
        """θ(x_j, s, x̂_j) (S, J, H) for a pattern whose u_{k+1} is ``first_mode_active``."""
        if self.jammer_angle_error_passive is None or bool(first_mode_active):
            return self.jammer_angle_error
        return self.jammer_angle_error_passive

    @property
    def S(self) -> int:
        return self.pos0.shape[0]

    @property
    def H(self) -> int:
        return self.target_pred.shape[1]


@dataclass(frozen=True)
class Decision:
    """A plan of the step problem (4.30): bank ϑ and flight-path ψ angles of the S UAVs for the H steps
    k → k+H (4.5)–(4.6) and the radar modes u_{k+1..k+H} (4.1).  The mission flies the first step
    (``next_bank``, ``next_fpa``) and scans in ``next_mode``; ``score`` re-scores the whole plan.

    A decision without the plan (``bank``/``fpa`` of shape (S,), ``mode`` one bool: the first step only)
    is accepted for flying but cannot be re-scored (``has_plan`` is false)."""

    bank: np.ndarray  # (S, H) rad, or (S,) for the first step only
    fpa: np.ndarray  # (S, H) rad, or (S,)
    mode: np.ndarray  # (H,) bool u_{k+1..k+H}, or one bool u_{k+1}

    def __post_init__(self):
        object.__setattr__(self, "bank", np.asarray(self.bank, dtype=float))
        object.__setattr__(self, "fpa", np.asarray(self.fpa, dtype=float))
        object.__setattr__(self, "mode", np.asarray(self.mode, dtype=bool))

    @property
    def has_plan(self) -> bool:
        return self.bank.ndim == 2 and self.fpa.shape == self.bank.shape and self.mode.shape == self.bank.shape[1:]

    @property
    def next_bank(self) -> np.ndarray:
        """(S,) bank angles of step k → k+1."""
        return self.bank[:, 0] if self.bank.ndim == 2 else self.bank

    @property
    def next_fpa(self) -> np.ndarray:
        """(S,) flight-path angles of step k → k+1."""
        return self.fpa[:, 0] if self.fpa.ndim == 2 else self.fpa

    @property
    def next_mode(self) -> bool:
        """u_{k+1}: True = active."""
        return bool(self.mode.ravel()[0])


class DecisionMaker(Protocol):
    """What a mission calls every step: JPPAPS-exact, JPPAPS-GA, the baselines."""

    def __call__(self, problem: StepProblem, rng: np.random.Generator) -> StepResult: ...


def penalties(prob: StepProblem, uav_pos: np.ndarray) -> np.ndarray:
    """P(k+h) (4.28) for candidate waypoints ``uav_pos`` (C, S, H, 3) → (C, H)."""
    w, a, lim = prob.w, prob.alpha, prob.limits
    z = uav_pos[..., 2]  # (C, S, H)
    p1 = w[0] * (np.maximum(z - a[0] * lim["h_max"], 0) + np.maximum(a[1] * lim["h_min"] - z, 0))  # (4.23)
    tp = prob.target_pred[..., pos_index(prob.target_pred.shape[-1])]  # (Q, H, 3)
    Dq = np.linalg.norm(uav_pos[:, :, None] - tp[None, None], axis=-1)  # (C, S, Q, H)
    p2 = w[1] * np.maximum(a[2] * lim["d_target"] - Dq, 0)  # (4.24)
    Dj = np.linalg.norm(uav_pos[:, :, None] - prob.jammer_pred[None, None], axis=-1)  # (C, S, J, H)
    p3 = w[2] * np.maximum(a[3] * lim["d_jammer"] - Dj, 0)  # (4.25)
    Dss = np.linalg.norm(uav_pos[:, :, None] - uav_pos[:, None], axis=-1)  # (C, S, S, H)
    off = ~np.eye(prob.S, dtype=bool)[None, :, :, None]
    p4 = w[3] * np.maximum(a[4] * lim["d_uav_min"] - Dss, 0) * off  # (4.26)
    p5 = w[4] * np.maximum(Dss - a[5] * lim["d_uav_max"], 0) * off  # (4.27)
    return p1.sum(1) + p2.sum((1, 2)) + p3.sum((1, 2)) + p4.sum((1, 2)) + p5.sum((1, 2))  # (4.28)


def evaluate(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray, modes: np.ndarray,
             return_parts: bool = False) -> np.ndarray | tuple[np.ndarray, dict]:
    """A_kᵀ(U_k + P_k) of (4.30) for candidates ``bank``, ``fpa`` (C, S, H), ``modes`` (C, H) bool → (C,)
    (with ``return_parts``: also the dict of U (4.20), P (4.29), P_d, waypoints and headings)."""
    bank = np.clip(np.asarray(bank, dtype=float), -prob.max_bank, prob.max_bank)  # (4.5)
    fpa = np.clip(np.asarray(fpa, dtype=float), -prob.max_fpa, prob.max_fpa)  # (4.6)
    modes = np.asarray(modes, dtype=bool)
    pos, chi = kinematics.propagate(prob.pos0, prob.heading0, bank, fpa, max_bank=None, max_fpa=None)  # (4.2)-(4.4)
    n = prob.target_pred.shape[-1]
    tpos = prob.target_pred[..., pos_index(n)]
    err = prob.jammer_angle_error
    if prob.jammer_angle_error_passive is not None:  # per candidate: passive at k+1 updates the jammer estimates
        err = np.where(modes[:, 0][:, None, None, None], prob.jammer_angle_error[None],
                       prob.jammer_angle_error_passive[None])
    pd = predictive.predict_pd(pos, chi, tpos, prob.jammer_pred, modes, err, L=prob.L,
                               passive_now=prob.passive_now, epsilon=prob.epsilon,
                               pd_track=prob.pd_track,
                               jammer_los_spread=prob.jammer_angle_error if prob.expected_pd else None)  # (4.33)-(4.35), FOV
    if prob.trace == "full":
        J0 = pcrlb.inv_spd(prob.P0)
        traces = pcrlb.predictive_pcrlb(J0, prob.F, prob.Gamma, prob.target_pred, pos, modes, "radar",
                                        R=prob.radar_cov(), pd=pd, clutter_density=prob.clutter_density)  # (4.16)-(4.19)
    else:
        traces = position_traces(prob, pos, modes, pd)
    U = modes * traces.sum(1)  # (4.20)
    Pk = penalties(prob, pos)  # (4.29)
    obj = (U + Pk) @ prob.decay  # (4.21), (4.30): A_kᵀ(U_k + P_k)
    if return_parts:
        return obj, {"U": U, "P": Pk, "pd": pd, "pos": pos, "heading": chi}
    return obj


def position_traces(prob: StepProblem, pos: np.ndarray, modes: np.ndarray, pd: np.ndarray) -> np.ndarray:
    """tr of the position block of the predicted PCRLB, (C, Q, H): the recursion (4.16)–(4.18) of
    ``estimation.pcrlb.predictive_pcrlb`` (same covariance form, same IRF and FIM blocks)."""
    n = prob.target_pred.shape[-1]
    p = pos_index(n)
    C, S = pos.shape[:2]
    Qn, H = prob.target_pred.shape[:2]
    R = prob.radar_cov()
    r = irf.irf(np.broadcast_to(pd, (C, S, Qn, H)), irf.whitened_density(prob.clutter_density, R), 3)  # (4.18)
    r = r * np.asarray(modes, dtype=bool)[:, None, None, :]
    if prob.snr_pfa is not None:  # Σ ∝ 1/SNR(P_d): the FIM of (4.18) scales by SNR(P_d)/SNR(0.5)
        r = r / detection.noise_variance_scale(pd, prob.snr_pfa)
    Ipos = pcrlb.position_information("radar", prob.target_pred[..., p][None, None], pos[:, :, None], R,
                                      weight=r).sum(1)  # (4.18), Σ_s
    P = np.broadcast_to(prob.P0, (C,) + prob.P0.shape)
    F, Ft = prob.F, prob.F.T
    out = np.empty((C, Qn, H))
    for h in range(H):
        Pm = prob.Gamma + F @ P @ Ft  # (4.17) in covariance form
        B = Pm[..., :, p]
        Ih = Ipos[:, :, h]
        P = Pm - B @ (pcrlb.inv3(np.eye(3) + Ih @ B[..., p, :]) @ Ih) @ np.swapaxes(B, -1, -2)  # (4.16)
        P = 0.5 * (P + np.swapaxes(P, -1, -2))
        out[:, :, h] = np.trace(P[..., p[:, None], p[None, :]], axis1=-2, axis2=-1)  # (4.19), position block
    return out


def mode_patterns(H: int) -> np.ndarray:
    """The two mode sequences (4.30) allows: row 0 passive first (0,1,…,1,1), row 1 active first (1,1,…,1,0)."""
    return pcrlb.mode_sequences(H)


def score(prob: StepProblem, decision: Decision) -> float:
    """The objective (4.30) of a decision's plan (``Decision.has_plan`` must hold)."""
    if not decision.has_plan:
        raise ValueError("decision: the plan over the horizon is needed to score it (bank/fpa (S, H), mode (H,))")
    return float(evaluate(prob, decision.bank[None], decision.fpa[None], decision.mode[None])[0])
