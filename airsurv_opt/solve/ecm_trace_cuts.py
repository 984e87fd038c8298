"""The convex part of the SCIP model of (4.30): predicted PCRLB traces as functions of the information.

For a fixed mode pattern, tr of the position block of P_{k+h} ((4.16)–(4.19), covariance form) is a
**convex**, Loewner-nonincreasing function φ_h of the scaled information Ĩ_{k+1}, …, Ĩ_{k+h} (4.18): it
is a diagonal block of the inverse of the stacked trajectory's information matrix, which is affine in
the I's (Γ singular: limit of Γ + δI, convexity survives the limit), and tr(Cᵀ M⁻¹ C) is convex in
M ≻ 0.  ``traces_and_grad`` evaluates φ and its exact gradient (CasADi), ``info_at`` the information
of a plan as the evaluator computes it, and ``cut`` the gradient cut t_h ≥ φ_h(Î) + ⟨∇φ_h(Î), Ĩ − Î⟩
at a plan: valid everywhere (convexity), tight at Î.

Scaled units: Ĩ = σ_r² I (entries O(1)); the six entries per step are (xx, xy, xz, yy, yz, zz).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from airsurv_opt.estimation import irf, measurement, pcrlb
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.evaluation.ecm import StepProblem, evaluate

UNIQ = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # the entries of a symmetric 3 × 3 block

@lru_cache(maxsize=32)
def _trace_fn(n: int, H: int, trace: str, sI: float):
    """CasADi function (P0, F, Gamma, Ĩ (6H)) -> (traces (H), d traces / d Ĩ (H × 6H)) of (4.16)–(4.19)."""
    import casadi as ca

    p = [int(i) for i in pos_index(n)]
    P0 = ca.SX.sym("P0", n, n)
    F = ca.SX.sym("F", n, n)
    G = ca.SX.sym("G", n, n)
    Iv = ca.SX.sym("I", 6 * H)
    P = P0
    out = []
    for h in range(H):
        e = Iv[6 * h: 6 * h + 6] / sI
        I = ca.vertcat(ca.horzcat(e[0], e[1], e[2]), ca.horzcat(e[1], e[3], e[4]), ca.horzcat(e[2], e[4], e[5]))
        Pm = G + F @ P @ F.T  # (4.17)
        B = Pm[:, p]
        P = Pm - B @ (ca.inv(ca.SX.eye(3) + I @ B[p, :]) @ I) @ B.T  # (4.16), covariance form
        P = 0.5 * (P + P.T)
        out.append(ca.trace(P[p, p]) if trace == "position" else ca.trace(P))
    tr = ca.vertcat(*out)
    return ca.Function("phi", [P0, F, G, Iv], [tr, ca.jacobian(tr, Iv)])


def _sI() -> float:
    """σ_r² (m²) of the scaling Ĩ = σ_r² I."""
    return float(measurement.noise_cov("radar")[0, 0])  # Ĩ = σ_r² I (m² · m⁻²): O(1) entries


def info_at(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """Scaled information Ĩ (Q, H, 6) of (4.18) at controls (S, H) and a mode sequence, as the evaluator
    computes it (P_d of ``predict_pd``, IRF, ``pcrlb.position_information``)."""
    _, parts = evaluate(prob, np.asarray(bank)[None], np.asarray(fpa)[None], np.asarray(modes)[None],
                        return_parts=True)
    n = prob.target_pred.shape[-1]
    R = measurement.noise_cov("radar")
    r = irf.irf(parts["pd"], irf.whitened_density(prob.clutter_density, R), 3)[0]  # (S, Q, H)
    r = r * np.asarray(modes, bool)[None, None, :]
    I = pcrlb.position_information("radar", prob.target_pred[..., pos_index(n)][None], parts["pos"][0][:, None],
                                   R, weight=r).sum(0)  # (Q, H, 3, 3)
    return _sI() * np.stack([I[..., i, j] for i, j in UNIQ], -1)


def traces_and_grad(prob: StepProblem, Ihat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ_{q,h}(Î) (Q, H) and ∇ (Q, H, 6H) of the predicted traces for scaled information Î (Q, H, 6)."""
    n = prob.target_pred.shape[-1]
    f = _trace_fn(n, prob.H, prob.trace, _sI())
    T, Gr = [], []
    for q in range(prob.target_pred.shape[0]):
        t, g = f(prob.P0[q], prob.F, prob.Gamma, np.asarray(Ihat[q], float).ravel())
        T.append(np.array(t).ravel())
        Gr.append(np.array(g))
    return np.array(T), np.array(Gr)


def cut(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray, modes: np.ndarray) -> tuple:
    """The gradient cut at a plan: (Î (Q, H, 6), φ(Î) (Q, H), ∇φ(Î) (Q, H, 6H))."""
    Ih = info_at(prob, bank, fpa, modes)
    phi, g = traces_and_grad(prob, Ih)
    return Ih, phi, g
