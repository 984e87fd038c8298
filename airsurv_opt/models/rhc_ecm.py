"""CasADi-symbolic objective of the JPPAPS receding-horizon problem (4.30), written once.

``build(S, Q, J, H, n)`` returns a ``casadi.Function`` ``f(z, p) -> obj`` where
``z`` = [ϑ (S·H, UAV-major), ψ (S·H)] are the path controls and ``p`` packs the step data
(see ``pack``) including the mode sequence u_{k+1..k+H} and the anti-jamming availability
of each future step, so that each mode pattern of (4.30) is a continuous NLP in z.

Same formulation, term by term, as the numpy evaluator ``evaluation.ecm``:
(4.2)–(4.4) (``estimation.kinematics_casadi``), the §4.6 FOV, the LOS angles θ and the P_d
laws (4.33)–(4.35) (``if_else``), the IRF r(P_d) at the instance's clutter density as the
exact piecewise-linear interpolant of ``estimation.irf`` (hinge form), the position FIM
(3.5b)/(3.11b) in (4.18), the PCRLB recursion (4.16)–(4.17) in covariance form, (4.19)–(4.21),
the penalties (4.23)–(4.29).  With ``expected=True`` P_d is the expectation over the jammer LOS
uncertainty (``estimation.predictive.los_sigma_points``: three weighted sigma points of θ per
jammer; the spreads are the parameter ``thsp``).  ``tests/test_ecm_objective.py`` checks the agreement.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from airsurv_opt.estimation import detection, irf, kinematics_casadi, measurement, predictive
from airsurv_opt.estimation.motion import pos_index

if TYPE_CHECKING:
    from airsurv_opt.evaluation.ecm import StepProblem


def _irf_hinge(clutter_density: float, R):
    """Coefficients of r(pd) = v0 + s0 pd + Σ_i c_i max(pd − g_i, 0) equal to ``irf.irf`` at fixed λ'."""
    lam = float(irf.whitened_density(clutter_density, R))
    g = irf.PD_GRID
    v = irf.irf(g, np.full(g.shape, lam), 3)
    sl = np.diff(v) / np.diff(g)
    return float(v[0]), float(sl[0]), g[1:-1], np.diff(sl)


def _angle(a, b):
    c = ca.cross(a, b)
    return ca.atan2(ca.norm_2(c), ca.dot(a, b))  # θ(x_q, s, x_j)


@lru_cache(maxsize=16)
def build(S: int, Q: int, J: int, H: int, n: int, clutter_density: float = measurement.CLUTTER_DENSITY,
          trace: str = "position", expected: bool = False) -> ca.Function:
    """``f(z, p) -> obj``: the objective (4.30) of S UAVs, Q targets, J jammers over H steps (state size n)
    for one mode sequence packed in ``p`` (module doc, ``pack``)."""
    R = measurement.noise_cov("radar")
    var_r, var_t, var_p = np.diagonal(R)
    v0, s0, knots, cs = _irf_hinge(clutter_density, R)
    pidx = [int(i) for i in pos_index(n)]
    z = ca.SX.sym("z", 2 * S * H)
    sizes = {"pos0": S * 3, "heading0": S, "P0": Q * n * n, "F": n * n, "Gamma": n * n, "tpos": Q * H * 3,
             "jpos": J * H * 3, "thjj": S * J * H, "modes": H, "aj": H, "eps": 1, "decay": H, "w": 5, "alpha": 6,
             "lim": 6, "bounds": 2, "pdt": S * Q, "use_pdt": 1, "thsp": S * J * H if expected else 0}
    p = ca.SX.sym("p", sum(sizes.values()))
    P_, off = {}, 0
    for key, sz in sizes.items():
        P_[key] = p[off:off + sz]
        off += sz
    pos0 = ca.reshape(P_["pos0"], 3, S)
    F = ca.reshape(P_["F"], n, n).T
    Gam = ca.reshape(P_["Gamma"], n, n).T
    tpos = [[P_["tpos"][(q * H + h) * 3:(q * H + h) * 3 + 3] for h in range(H)] for q in range(Q)]
    jpos = [[P_["jpos"][(j * H + h) * 3:(j * H + h) * 3 + 3] for h in range(H)] for j in range(J)]
    eps = P_["eps"][0]
    w, al, lim = P_["w"], P_["alpha"], P_["lim"]
    h_min, h_max, d_t, d_j, d_smin, d_smax = (lim[i] for i in range(6))
    rho1, rho2 = float(detection.RHO1), float(detection.RHO2)
    bank = ca.reshape(z[: S * H], H, S)  # column s = UAV s
    fpa = ca.reshape(z[S * H:], H, S)
    # (4.2)-(4.4)
    ups, chis = [], []
    for s in range(S):
        ps, cs_ = kinematics_casadi.propagate(pos0[:, s], P_["heading0"][s], bank[:, s], fpa[:, s])
        ups.append(ps)
        chis.append(cs_)
    obj = 0
    # PCRLB recursion per target (4.16)-(4.19)
    for q in range(Q):
        P = ca.reshape(P_["P0"][q * n * n:(q + 1) * n * n], n, n).T
        for h in range(H):
            u = P_["modes"][h]
            Ipos = ca.SX.zeros(3, 3)
            for s in range(S):
                sp = ups[s][:, h]
                d = tpos[q][h] - sp
                dx, dy, dz = d[0], d[1], d[2]
                rho2h = dx * dx + dy * dy
                d2 = rho2h + dz * dz
                D = ca.sqrt(d2)
                # §4.6 FOV: range, elevation, bearing w.r.t. the heading
                az = ca.atan2(dy, dx)
                el = ca.asin(dz / D)
                br = az - chis[s][h]
                br = ca.atan2(ca.sin(br), ca.cos(br))
                fov = (D >= measurement.FOV_RANGE_MIN) * (D <= measurement.FOV_RANGE_MAX) \
                    * (ca.fabs(el) <= measurement.FOV_ELEVATION) * (ca.fabs(br) <= measurement.FOV_BEARING)
                # (4.33)
                mid = ca.fmin(ca.fmax(1 - eps * D, detection.PD_FAR), detection.PD_NEAR)
                f1 = ca.if_else(D > detection.D_FAR, detection.PD_FAR, ca.if_else(D < detection.D_NEAR,
                                                                                detection.PD_NEAR, mid))
                f1 = ca.if_else(P_["use_pdt"][0] > 0.5, P_["pdt"][s * Q + q], f1)  # §4.4.1: f1 := M_c/N_c
                ths = [_angle(d, jpos[j][h] - sp) for j in range(J)]
                tjs = [P_["thjj"][(s * J + j) * H + h] for j in range(J)]
                if expected:  # expectation over the jammer LOS uncertainty (three sigma points)
                    pts = [predictive.los_sigma_points(th, P_["thsp"][(s * J + j) * H + h]) for j, th in enumerate(ths)]
                    pd = sum(pts[0][i][1] * _pd_law(f1, [p_[i][0] for p_ in pts], tjs, P_["aj"][h], rho1, rho2)
                             for i in range(3))
                else:
                    pd = _pd_law(f1, ths, tjs, P_["aj"][h], rho1, rho2)
                pd = pd * fov
                r = v0 + s0 * pd  # IRF r_k of (4.18), piecewise-linear in P_d
                for kn, c in zip(knots, cs):
                    r = r + float(c) * ca.fmax(pd - float(kn), 0)
                wgt = r * u
                # (3.5b)/(3.11b) position information
                a = wgt / (rho2h * rho2h * var_t)
                b = wgt / (rho2h * d2 * d2 * var_p)
                c3 = wgt / (d2 * var_r)
                uu = ca.vertcat(-dy, dx, 0)
                vv = ca.vertcat(-dx * dz, -dy * dz, rho2h)
                Ipos = Ipos + a * (uu @ uu.T) + b * (vv @ vv.T) + c3 * (d @ d.T)  # (4.18), multi-UAV sum
            Pm = Gam + F @ P @ F.T  # [J_X]⁻¹ (4.17)
            B = Pm[:, pidx]
            Minv = ca.inv(ca.SX.eye(3) + Ipos @ B[pidx, :])
            P = Pm - B @ (Minv @ Ipos) @ B.T  # (4.16) in covariance form
            P = 0.5 * (P + P.T)
            tr = ca.trace(P[pidx, pidx]) if trace == "position" else ca.trace(P)  # (4.19)
            obj = obj + P_["decay"][h] * u * tr  # (4.20)-(4.21)
    # penalties (4.23)-(4.29)
    for h in range(H):
        Ph = 0
        for s in range(S):
            sp = ups[s][:, h]
            zz = sp[2]
            Ph += w[0] * (ca.fmax(zz - al[0] * h_max, 0) + ca.fmax(al[1] * h_min - zz, 0))  # (4.23)
            for q in range(Q):
                Ph += w[1] * ca.fmax(al[2] * d_t - ca.norm_2(sp - tpos[q][h]), 0)  # (4.24)
            for j in range(J):
                Ph += w[2] * ca.fmax(al[3] * d_j - ca.norm_2(sp - jpos[j][h]), 0)  # (4.25)
            for s2 in range(S):
                if s2 != s:
                    Dss = ca.norm_2(sp - ups[s2][:, h])
                    Ph += w[3] * ca.fmax(al[4] * d_smin - Dss, 0)  # (4.26)
                    Ph += w[4] * ca.fmax(Dss - al[5] * d_smax, 0)  # (4.27)
        obj = obj + P_["decay"][h] * Ph  # (4.28)-(4.30)
    return ca.Function("jppaps_obj", [z, p], [obj], ["z", "p"], ["obj"])


def _pd_law(f1, ths, tjs, aj, rho1, rho2):
    """(4.34)–(4.35) for LOS angles ``ths`` and jammer-estimate errors ``tjs`` (one per jammer)."""
    total, corrupted = 0, 0
    th_min, tj_max = rho1, -1e9
    for th, tj in zip(ths, tjs):
        inj1 = (th >= rho2) * (th < rho1)
        total = ca.fmax(total, th < rho2)
        corrupted = ca.fmax(corrupted, inj1)
        th_min = ca.if_else(inj1, ca.fmin(th_min, th), th_min)
        tj_max = ca.if_else(inj1, ca.fmax(tj_max, tj), tj_max)
    frac = (np.rad2deg(rho1) - th_min * 180 / np.pi) / (np.rad2deg(rho1) - np.rad2deg(rho2))
    f2 = f1 - (f1 - detection.PD_JAMMED) * frac  # (4.34)
    good = corrupted * (tj_max < rho2) * aj
    f3 = ca.fmin(f2 + (0.5 - 0.2 * tj_max * 180 / np.pi), f1)  # (4.35)
    pd = ca.if_else(good, f3, f2)
    pd = ca.if_else(corrupted, pd, f1)
    return ca.if_else(total, detection.PD_JAMMED, pd)


def pack(prob: StepProblem, modes: np.ndarray, aj: np.ndarray) -> np.ndarray:
    """Parameter vector of ``build``'s function for a ``evaluation.ecm.StepProblem``,
    a mode sequence ``modes`` (H,) and anti-jamming availability ``aj`` (H,)."""
    n = prob.target_pred.shape[-1]
    Q = prob.target_pred.shape[0]
    lim = prob.limits
    parts = [prob.pos0.ravel(), prob.heading0, prob.P0.ravel(), prob.F.ravel(), prob.Gamma.ravel(),
             prob.target_pred[..., pos_index(n)].ravel(), prob.jammer_pred.ravel(), prob.angle_error_for(modes[0]).ravel(),
             np.asarray(modes, float), np.asarray(aj, float), [prob.epsilon], prob.decay, prob.w, prob.alpha,
             [lim["h_min"], lim["h_max"], lim["d_target"], lim["d_jammer"], lim["d_uav_min"], lim["d_uav_max"]],
             [prob.max_bank, prob.max_fpa],
             np.zeros(prob.S * Q) if prob.pd_track is None else np.asarray(prob.pd_track, float).reshape(prob.S, Q),
             [0.0 if prob.pd_track is None else 1.0],
             prob.jammer_angle_error.ravel() if prob.expected_pd else []]  # spreads of the sigma points
    return np.concatenate([np.asarray(x, float).ravel() for x in parts])


def controls_to_z(bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """(S, H) bank / fpa → z (UAV-major columns: z[s·H + h])."""
    return np.concatenate([np.asarray(bank).ravel(), np.asarray(fpa).ravel()])


def z_to_controls(z: np.ndarray, S: int, H: int) -> tuple[np.ndarray, np.ndarray]:
    """z → (S, H) bank / fpa (inverse of ``controls_to_z``)."""
    z = np.asarray(z, float).ravel()
    return z[: S * H].reshape(S, H), z[S * H:].reshape(S, H)


def function_for(prob: StepProblem) -> ca.Function:
    """The cached ``build`` function for the shape and options of a ``StepProblem``."""
    n = prob.target_pred.shape[-1]
    return build(prob.S, prob.target_pred.shape[0], prob.jammer_pred.shape[0], prob.H, n, prob.clutter_density,
                 prob.trace, bool(prob.expected_pd))
