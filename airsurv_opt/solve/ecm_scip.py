"""Global (SCIP) lower bound for one step of the JPPAPS receding-horizon problem (4.30).

``solve_step(prob, time_limit)`` solves each of the two mode patterns of (4.30) (``mode_patterns``;
the mixed-integer form with the mode bit binary is the minimum over the two patterns, which is what is
returned) with PySCIPOpt's spatial branch-and-bound on a model that **underestimates the objective
of ``evaluation.ecm.evaluate`` pointwise in the controls**, so that SCIP's dual bound is a
valid lower bound of the per-step optimum, and reports SCIP's dual bound, SCIP's incumbent, and the
numpy evaluator's value at that incumbent (the primal value used for the gap).

What is modelled, term by term (``evaluation.ecm`` / ``models.rhc_ecm``):

* **Kinematics (4.2)–(4.4): exact.**  Variables κ_{s,h} = gT tan ϑ / V (bank = atan(κV/(gT)), a
  bijection on the box (4.5)) and ψ_{s,h} (4.6); headings χ = χ_0 + Σκ (4.2); the step
  V T cos ψ [cos χ · sin κ/κ − sin χ · (1−cos κ)/κ, …] with SCIP's own ``cos``/``sin`` of χ and ψ and
  sin κ/κ, (1−cos κ)/κ as their Taylor polynomials to O(κ⁸) (|κ| ≤ 0.038: truncation < 1e-16 per
  step, i.e. below SCIP's feasibility tolerance; as in ``solve.sat_exact.solve_scip``).  Geometry in km.
* **Reachable sets (used for variable bounds and branch fixing): rigorous.**  The horizontal step is
  the chord L·[cos(χ+κ/2), sin(χ+κ/2)], L ∈ [VT cos Ψ sinc(κ_max/2), VT]; after h steps the UAV lies
  in the disc of radius Σ_t (VT − L_min + VT (t+½) κ_max) around the straight-flight point, its
  altitude in z_0 ± hVT sin Ψ, its heading in χ_0 ± hκ_max (``reach_sets``; ``tests`` sample it).
* **FOV, P_d (4.33)–(4.35), jamming branches.**  For every (UAV, target, step) the branch of every
  ``if_else`` (FOV: range, elevation, bearing; θ < ρ2, ρ2 ≤ θ < ρ1 per jammer; the jammer nearest
  the LOS; the range law's piece; the min/max of (4.35)) is decided by interval analysis over the
  reachable set (``pd_node``).  When every branch is decided, P_d is modelled **exactly**: the LOS
  angle θ by cos θ·|a||b| = a·b (θ ∈ [0, π]), (4.34) with θ_min ≤ θ_j, (4.35)'s
  max(f2, min(f2 + c, f1)) = min(f2 + c, max(f2, f1)) as ``pd ≤ f2 + c``, ``pd ≤ max(f2, f1)``
  (one binary when the sign of f1 − f2 is not decided).  These are ``≤`` forms; they are exact at
  the optimum because the objective is nonincreasing in P_d (below).  When the reachable set straddles
  an FOV edge or a ρ threshold, the branch is modelled **exactly with binaries** (kind "mixed",
  ``_pd_mixed``: per jammer "θ < ρ2" / "ρ2 ≤ θ < ρ1" forced by θ, the anti-jamming switch, the FOV
  switch forced by range, |Δz| ≤ sin 80° D and cos(bearing) ≥ cos 60°) — for the ``detection.pd_model``
  law with a constant M_c/N_c base, which is what the mission passes.  A base below 0.02 (a UAV without
  recent detections: M_c/N_c = 0) reverses the law's monotonicity — (4.34) then *raises* P_d towards 0.02
  with corruption — so there the branches are always modelled with binaries forced the other way
  (``_pd_weak_var``: a state only where θ allows it, P_d ≤ the state's value; exact).  Any other undecided branch
  (the ``predictive.irf_pd`` law's nearest-jammer choice, a range-law breakpoint inside the set, a
  jammer inside the reachable set) is **relaxed** to a rigorous constant upper bound of P_d over the
  reachable set: valid, not exact; counted in ``n_relaxed``.
* **Expected P_d** (``StepProblem.expected_pd``, the missions' default): the mean of the law over three
  sigma points θ' = θ + e, |θ − e|, √(θ² + e²) per jammer (``predictive.los_sigma_points``).  Each
  point's branches are decided over its transformed θ interval; when all are, the node ("expected") is
  exact: one geometric θ per jammer, θ' as variables tied to it (|θ − e| with one binary when θ's
  interval straddles e), each part as the formula above, P_d = Σ w_i P_d,i.  A part whose interval
  straddles ρ1 or ρ2 is in the binary form on its θ' (``_pd_mixed_var``), and an undecided FOV puts every
  part in it with one FOV switch for the node; only the laws without a binary form (``predictive.irf_pd``)
  leave the node relaxed to the mean of the parts' upper bounds — valid, loose.
* **IRF r(P_d): exact** — the piecewise-linear interpolant of ``estimation.irf`` at the instance's
  clutter density, by an SOS2 over the knots inside the node's P_d interval.
* **FIM (3.5b)/(3.11b), (4.18): exact** polynomial form with 1/ρ², 1/d² as auxiliary variables, in
  scaled units Ĩ = σ_r² I.
* **PCRLB recursion (4.16)–(4.17), traces (4.19)–(4.21): outer approximation (valid).**  For a fixed
  mode pattern, tr of the position block of P_{k+h} is a **convex**, Loewner-nonincreasing function
  φ_h of (I_{k+1}, …, I_{k+h}): it is a diagonal block of the inverse of the stacked trajectory's
  information matrix, which is affine in the I's (Γ singular: limit of Γ + δI, convexity survives the
  limit), and tr(Cᵀ M⁻¹ C) is convex in M ≻ 0.  It is represented by epigraph variables
  t_h ≥ φ_h(Î) + ⟨∇φ_h(Î), Ĩ − Î⟩ (gradient cuts, exact CasADi derivatives of the same recursion)
  at a set of points Î, refined in rounds (Kelley): after each SCIP solve a cut at the incumbent's
  information is added and SCIP is run again.  Every round's model underestimates the objective, so
  every round's dual bound is valid; the reported bound is the best of them.
* **Penalties (4.23)–(4.29): exact** epigraph form v ≥ 0, v ≥ violation (the objective increases with
  v), for every term the reachable set does not rule out.

Why the ``≤``/epigraph forms are exact at the optimum and valid always: φ_h is nonincreasing in each
I (Loewner), I is Σ r·FIM with FIM ⪰ 0, r(P_d) is nondecreasing (checked at build time), so the model
minimum over the auxiliary variables at fixed controls equals max_cuts(I(controls)) ≤ the true value,
with equality when a cut at that point is present (``model_value_at`` adds it; tests compare with
``evaluate``: agreement to ~1e-6 relative).

Caveats (what "valid" rests on):

* SCIP's tolerances: the solves use ``numerics/feastol`` = ``FEASTOL`` = 1e-7 (relative for large
  values).  The information equalities enter the cuts with gradients ~1e3–1e4 m², so the model's value can
  sit up to ~1e-6 relative *below* the evaluator (measured in the tests; 1e-5 with SCIP's default 1e-6).  The
  bound is therefore valid up to ~1e-6 relative; gaps below that are not resolved.
* SCIP itself: distances are variables with D² = ‖·‖² (``scip.sqrt`` expressions gave wrong "optimal" values
  on nearly fixed boxes in SCIP 9 / PySCIPOpt 6); point boxes make the presolve round to "infeasible", so
  ``model_value_at`` fixes the controls to boxes of width 2e-8 rad.  A solve that ends "infeasible" never
  contributes a bound (except under ``objlimit``, where it is SCIP's proof that no plan beats the limit).
* Relaxed nodes (a branch without a binary form undecided over the reachable set) make the bound valid but
  loose; the relaxed bound is max(base, 0.02) for ``detection.pd_model`` with a constant base.
* The mixed-integer form (mode bit as a binary) is solved as its two mode patterns; with a known value
  (``solve_step(primal=…)``) the pattern that cannot beat it is closed by SCIP under an objective limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import (
    detection,
    irf,
    kinematics,
    measurement,
    pcrlb,
    predictive,
)
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import StepProblem, evaluate, mode_patterns
from airsurv_opt.solve.taylor import cosc_series, sinc_series

KM = 1000.0
_UNIQ = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_WIDEN = 1e-7  # widening of interval bounds handed to SCIP as variable bounds
FEASTOL = 1e-7  # SCIP numerics/feastol of the solves (default 1e-6 let the model sit ~1e-5 below the evaluator)


# ----------------------------------------------------------------------------- reachable sets

@dataclass
class Reach:
    cxy: np.ndarray  # (S, H, 2) straight-flight points (m)
    R: np.ndarray  # (H,) horizontal radius (m)
    zlo: np.ndarray  # (S, H)
    zhi: np.ndarray
    chi_mid: np.ndarray  # (S, H) heading after the step, interval chi_mid ± dchi
    dchi: np.ndarray  # (H,)
    kmax: float

    def c3(self, s, h):
        return np.array([*self.cxy[s, h], 0.5 * (self.zlo[s, h] + self.zhi[s, h])])

    def R3(self, s, h):
        return float(np.hypot(self.R[h], 0.5 * (self.zhi[s, h] - self.zlo[s, h])))


def reach_sets(prob: StepProblem) -> Reach:
    """Rigorous reachable sets of the UAV waypoints after steps 1..H under (4.2)–(4.6) (module doc)."""
    S, H = prob.S, prob.H
    VT = kinematics.SPEED * kinematics.DT
    kmax = float(kinematics.kappa(prob.max_bank))
    Lmin = VT * np.cos(prob.max_fpa) * np.sinc(kmax / 2 / np.pi)
    dev = np.array([(VT - Lmin) + VT * (t + 0.5) * kmax for t in range(H)])
    R = np.cumsum(dev) + 1e-6
    hh = np.arange(1, H + 1)
    e = np.stack([np.cos(prob.heading0), np.sin(prob.heading0)], -1)  # (S, 2)
    cxy = prob.pos0[:, None, :2] + VT * hh[None, :, None] * e[:, None, :]
    dz = VT * np.sin(prob.max_fpa) * hh
    zlo = prob.pos0[:, 2:3] - dz[None]
    zhi = prob.pos0[:, 2:3] + dz[None]
    chi_mid = np.broadcast_to(prob.heading0[:, None], (S, H)).copy()
    return Reach(cxy, R, zlo, zhi, chi_mid, hh * kmax, kmax)


# ----------------------------------------------------------------------------- P_d branches over a reachable set

def _f1(D, eps):
    return float(detection.pd_range(D, eps))


def _lin_zone(eps):
    return max(detection.D_NEAR, (1 - detection.PD_NEAR) / eps), min(detection.D_FAR, (1 - detection.PD_FAR) / eps)


def _angle(a, b):
    return float(detection.los_angle(a, np.zeros(3), b))


def pd_node(prob: StepProblem, reach: Reach, s: int, q: int, h: int, aj_h: bool, theta_jj) -> dict:
    """Decide the branches of P_d for UAV s, target q, step h over the reachable set.

    Returns a dict with ``kind``: "zero" (target surely outside the FOV: P_d = 0), "const" (``value``),
    "expected" (sigma-point P_d, every part decided: ``parts`` [(name, weight, node)], geometric ``th``,
    spreads ``e``, ``lo``/``hi``), "formula" (every branch decided; the pieces ``base``, ``f1``, ``J1``, ``good``, ``c``, ``case`` and
    the rigorous interval ``lo``/``hi`` of P_d) or "relaxed" (``hi``: rigorous upper bound of P_d).

    The evaluator's P_d law is followed as the installed ``estimation.predictive`` implements it: with
    ``predictive.irf_pd`` (base M_c/N_c, (4.35) capped by the range law f1, the increase also for the jammer
    nearest the LOS when none is in J1, optionally its plausibility test ``PLAUSIBLE_SIGMAS``), or without it
    ``detection.pd_model`` with f1 := M_c/N_c (no increase when not corrupted, (4.35) capped by M_c/N_c)."""
    eps = prob.epsilon
    rho1, rho2 = detection.RHO1, detection.RHO2
    n = prob.target_pred.shape[-1]
    tq = prob.target_pred[q, h, pos_index(n)]
    c3, R3, Rxy = reach.c3(s, h), reach.R3(s, h), reach.R[h]
    a0 = tq - c3
    Da = float(np.linalg.norm(a0))
    Dlo, Dhi = max(Da - R3, 0.0), Da + R3
    # FOV (§4.6)
    fov_in = Dlo >= measurement.FOV_RANGE_MIN and Dhi <= measurement.FOV_RANGE_MAX
    fov_out = Dhi < measurement.FOV_RANGE_MIN or Dlo > measurement.FOV_RANGE_MAX
    dzl, dzh = tq[2] - reach.zhi[s, h], tq[2] - reach.zlo[s, h]
    adz_hi = max(abs(dzl), abs(dzh))
    adz_lo = 0.0 if dzl <= 0 <= dzh else min(abs(dzl), abs(dzh))
    se = np.sin(measurement.FOV_ELEVATION)
    fov_in &= Dlo > 0 and adz_hi / Dlo <= se
    fov_out |= adz_lo / Dhi > se
    rho0 = float(np.hypot(a0[0], a0[1]))
    daz = np.arcsin(Rxy / rho0) if Rxy < rho0 else np.pi
    b0 = float(measurement.wrap_angle(np.arctan2(a0[1], a0[0]) - reach.chi_mid[s, h]))
    dl = daz + reach.dchi[h]
    fov_in &= abs(b0) + dl <= measurement.FOV_BEARING
    fov_out |= abs(b0) - dl > measurement.FOV_BEARING and dl < np.pi / 2
    f1lo, f1hi = _f1(Dhi, eps), _f1(Dlo, eps)
    base_c = None if prob.pd_track is None else float(np.asarray(prob.pd_track, float).reshape(prob.S, -1)[s, q])
    blo, bhi = (f1lo, f1hi) if base_c is None else (base_c, base_c)
    new_law = hasattr(predictive, "irf_pd")  # see the doc above: which P_d law the evaluator implements
    # a rigorous upper bound of P_d over the reachable set: max(base, 0.02), and the range law f1 where it caps
    # (4.35) (predictive.irf_pd); with detection.pd_model (4.34) interpolates between the base and 0.02
    relaxed_hi = min(1.0, max(bhi, f1hi if new_law else 0.0, detection.PD_JAMMED)) + 1e-12
    if fov_out:
        return {"kind": "zero"}
    J = prob.jammer_pred.shape[0]
    tj = np.asarray(theta_jj, float)  # (J,)
    # binary form (kind "mixed") possible for the pd_model law with a constant base M_c/N_c; with a base below
    # 0.02 (4.34) *raises* P_d with corruption, so the branches are modelled with binaries forced the other way
    # (``_pd_weak_var``), also where the reachable set decides them
    mixed_ok = (not new_law) and base_c is not None and R3 < Da
    weak_base = base_c is not None and base_c < detection.PD_JAMMED
    mixed = {"kind": "mixed", "base": base_c, "aj": bool(aj_h), "tj": tj, "Da": Da, "Dlo": Dlo, "Dhi": Dhi,
             "adz_hi": adz_hi, "hi": min(1.0, max(base_c, detection.PD_JAMMED)) if base_c is not None else 1.0}
    if R3 >= Da:
        return {"kind": "relaxed", "hi": relaxed_hi, "why": "fov"}
    th = []
    for j in range(J):
        b = prob.jammer_pred[j, h] - c3
        Db = float(np.linalg.norm(b))
        if R3 >= Db:
            return {"kind": "relaxed", "hi": relaxed_hi, "why": "jammer inside reach"}
        t0 = _angle(a0, b)
        d = np.arcsin(R3 / Da) + np.arcsin(R3 / Db)
        th.append((max(0.0, t0 - d), min(np.pi, t0 + d)))
    th = np.array(th).reshape(J, 2)

    def decide(th, mixed_ok):
        mixed["th"] = th
        if not fov_in:
            if mixed_ok:
                return dict(mixed, fov_amb=True, why="fov")
            return {"kind": "relaxed", "hi": relaxed_hi, "why": "fov"}
        tot_sure = (th[:, 1] < rho2).any()
        tot_amb = ((th[:, 0] < rho2) & (th[:, 1] >= rho2)).any()
        if tot_sure:
            return {"kind": "const", "value": detection.PD_JAMMED}
        if weak_base and (th[:, 0] < rho1).any():  # the decided forms assume a base ≥ 0.02
            if mixed_ok:
                return dict(mixed, fov_amb=False, why="base below the jammed P_d")
            return {"kind": "relaxed", "hi": relaxed_hi, "why": "base below the jammed P_d"}
        in1_sure = (th[:, 0] >= rho2) & (th[:, 1] < rho1)
        in1_amb = ~in1_sure & (th[:, 0] < rho1) & (th[:, 1] >= rho2)
        if tot_amb or in1_amb.any():
            if mixed_ok:
                return dict(mixed, fov_amb=False, why="rho threshold")
            return {"kind": "relaxed", "hi": relaxed_hi, "why": "rho threshold"}
        J1 = [int(j) for j in np.flatnonzero(in1_sure)]
        if J1:
            tjm = float(tj[J1].max())
            good = bool(aj_h and tjm < rho2)
        elif not new_law:  # detection.pd_model: not corrupted → P_d = f1 (no anti-jamming increase)
            good, tjm = False, 0.0
        else:
            cand = np.flatnonzero(th[:, 0] <= th[:, 1].min()) if J else np.array([], int)
            kap_pl = getattr(predictive, "PLAUSIBLE_SIGMAS", None)  # plausibility test of predictive.irf_pd, if any
            goods = []
            for j in cand:
                g = bool(aj_h and tj[j] < rho2)
                if g and kap_pl is not None:
                    thr = rho1 + kap_pl * float(prob.jammer_angle_error[s, j, h])
                    if th[j, 1] < thr:
                        pass
                    elif th[j, 0] >= thr:
                        g = False
                    else:
                        return {"kind": "relaxed", "hi": relaxed_hi, "why": "plausibility threshold"}
                goods.append(g)
            if not any(goods):
                good, tjm = False, 0.0
            elif all(goods) and np.ptp(tj[cand]) == 0:
                good, tjm = True, float(tj[cand[0]])
            else:
                return {"kind": "relaxed", "hi": relaxed_hi, "why": "nearest jammer"}
        zlo_, zhi_ = _lin_zone(eps)
        if f1lo == f1hi:
            f1kind = "const"
        elif Dlo >= zlo_ and Dhi <= zhi_:
            f1kind = "lin"
        else:
            f1kind = "amb"
        needs_f1 = base_c is None or (good and new_law)
        if needs_f1 and f1kind == "amb":
            return {"kind": "relaxed", "hi": relaxed_hi, "why": "range law piece"}
        r1, r2 = np.rad2deg(rho1), np.rad2deg(rho2)

        def f2_of(base, thmin):
            fr = 0.0 if thmin is None else (r1 - np.rad2deg(thmin)) / (r1 - r2)
            return base - (base - detection.PD_JAMMED) * fr

        thlo = float(th[J1, 0].min()) if J1 else None
        thhi = float(th[J1, 1].min()) if J1 else None
        f2lo, f2hi = f2_of(blo, thlo), f2_of(bhi, thhi)
        # cap of (4.35): the range law f1 (predictive.irf_pd) or the base itself (detection.pd_model, f1 := M_c/N_c)
        cap_lo, cap_hi = (f1lo, f1hi) if new_law else (blo, bhi)
        node = {"kind": "formula", "base": base_c, "f1kind": f1kind, "f1const": f1lo, "J1": J1, "good": good,
                "th": th, "Dlo": Dlo, "Dhi": Dhi, "cap": "f1" if new_law else "base"}
        if not good:
            node.update(case="f2", lo=f2lo, hi=f2hi)
        else:
            c = 0.5 - 0.2 * np.rad2deg(tjm)
            node["c"] = c
            if cap_hi <= f2lo:
                node.update(case="f2", lo=f2lo, hi=f2hi)
            elif cap_lo >= f2hi:
                node.update(case="min", lo=min(f2lo + c, cap_lo), hi=min(f2hi + c, cap_hi))
            else:
                node.update(case="binary", lo=f2lo, hi=min(f2hi + c, max(f2hi, cap_hi)))
        if node["hi"] - node["lo"] <= 1e-15 and (J1 == [] and (base_c is not None or f1kind == "const")):
            return {"kind": "const", "value": float(node["lo"])}
        return node

    if not (prob.expected_pd and J):
        return decide(th, mixed_ok)
    # expected P_d (predictive.los_sigma_points): the mean of the law at three sigma points of θ per jammer.
    # Each point's branches are decided over its transformed θ interval, with the plain law's binary form
    # where a point straddles a ρ threshold (and for every point when the FOV is undecided: one FOV switch
    # for the node); the node ("expected": the parts in θ' = T(θ), modelled by _pd_expected) is then exact.
    # Otherwise it is relaxed to the mean of the parts' upper bounds (valid: each part is at most its bound)
    e = np.asarray(prob.jammer_angle_error[s, :, h], float)
    if not (fov_in or mixed_ok):
        return {"kind": "relaxed", "hi": relaxed_hi, "why": "fov"}
    parts = []
    for name, w in (("plus", 0.25), ("abs", 0.25), ("sq", 0.5)):
        th_i = _sigma_interval(th, e, name)
        nd = decide(th_i, mixed_ok) if fov_in else dict(mixed, th=th_i)
        parts.append((name, w, dict(nd, fov_amb=False) if nd["kind"] == "mixed" else nd))
    if all(nd["kind"] in ("const", "formula", "mixed") for _, _, nd in parts):
        lo = 0.0 if not fov_in else sum(w * _bounds(nd)[0] for _, w, nd in parts)
        hi = sum(w * _bounds(nd)[1] for _, w, nd in parts)
        return {"kind": "expected", "parts": parts, "th": th, "e": e, "lo": lo, "hi": hi, "fov_amb": not fov_in,
                "Dhi": Dhi, "adz_hi": adz_hi}
    hi = sum(w * (nd["value"] if nd["kind"] == "const" else nd.get("hi", relaxed_hi)) for _, w, nd in parts)
    return {"kind": "relaxed", "hi": min(hi, relaxed_hi), "why": "jammer LOS uncertainty"}


def _bounds(node):
    """(lo, hi) of P_d at a decided part of an "expected" node (a "mixed" part: [0, hi])."""
    if node["kind"] == "const":
        return float(node["value"]), float(node["value"])
    return (0.0 if node["kind"] == "mixed" else float(node["lo"])), float(node["hi"])


def _sigma_interval(th, e, name):
    """Interval (J, 2) of the sigma point ``name`` of θ ∈ th (predictive.los_sigma_points): θ + e, |θ − e|,
    √(θ² + e²)."""
    lo, hi = th[:, 0], th[:, 1]
    if name == "plus":
        return np.stack([lo + e, hi + e], 1)
    if name == "sq":
        return np.stack([np.sqrt(lo * lo + e * e), np.sqrt(hi * hi + e * e)], 1)
    straddle = (lo <= e) & (e <= hi)
    alo = np.where(straddle, 0.0, np.minimum(np.abs(lo - e), np.abs(hi - e)))
    return np.stack([alo, np.maximum(np.abs(lo - e), np.abs(hi - e))], 1)


# ----------------------------------------------------------------------------- the convex trace part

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
    return float(measurement.noise_cov("radar")[0, 0])  # Ĩ = σ_r² I (m² · m⁻²): O(1) entries


def info_at(prob: StepProblem, bank, fpa, modes) -> np.ndarray:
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
    return _sI() * np.stack([I[..., i, j] for i, j in _UNIQ], -1)


def traces_and_grad(prob: StepProblem, Ihat) -> tuple[np.ndarray, np.ndarray]:
    """φ_{q,h}(Î) (Q, H) and ∇ (Q, H, 6H) of the predicted traces for scaled information Î (Q, H, 6)."""
    n = prob.target_pred.shape[-1]
    f = _trace_fn(n, prob.H, prob.trace, _sI())
    T, Gr = [], []
    for q in range(prob.target_pred.shape[0]):
        t, g = f(prob.P0[q], prob.F, prob.Gamma, np.asarray(Ihat[q], float).ravel())
        T.append(np.array(t).ravel())
        Gr.append(np.array(g))
    return np.array(T), np.array(Gr)


# ----------------------------------------------------------------------------- the SCIP model



def _irf_knots(prob, lo, hi):
    R = measurement.noise_cov("radar")
    lam = float(irf.whitened_density(prob.clutter_density, R))
    g = irf.PD_GRID
    inner = g[(g > lo) & (g < hi)]
    x = np.concatenate([[lo], inner, [hi]]) if hi > lo else np.array([lo])
    return x, irf.irf(x, np.full(x.shape, lam), 3)


def _check_monotone(prob):
    R = measurement.noise_cov("radar")
    lam = float(irf.whitened_density(prob.clutter_density, R))
    v = irf.irf(irf.PD_GRID, np.full(irf.PD_GRID.shape, lam), 3)
    if np.any(np.diff(v) < 0):
        raise ParameterError("IRF not nondecreasing in P_d: the P_d relaxations of ecm_scip would be invalid")


@dataclass
class _Built:
    m: object
    kap: list
    psi: list
    tvars: dict  # (q, h) -> t var
    Ivars: dict  # (q, h) -> list of 6 vars (active steps)
    sigma: float
    n_relaxed: int
    nodes: dict = field(default_factory=dict)


def build_model(prob: StepProblem, modes, cuts, sigma: float, fix=None, hint=None, time_limit: float = 60.0,
                feastol: float | None = None, quiet: bool = True, fix_tol: float = 1e-9) -> _Built:
    """The SCIP model of one mode pattern (module doc).  ``cuts``: list of (Î (Q, H, 6), φ (Q, H),
    ∇φ (Q, H, 6H)); ``sigma`` objective scale; ``fix`` = (bank, fpa) fixes the controls; ``hint`` =
    (bank, fpa) is given to SCIP as a partial start."""
    import pyscipopt as scip

    _check_monotone(prob)
    if not cuts:
        raise ParameterError("build_model: at least one cut point is needed (t would be unbounded below)")
    S, H = prob.S, prob.H
    n = prob.target_pred.shape[-1]
    Q = prob.target_pred.shape[0]
    modes = np.asarray(modes, bool)
    aj = anti_jamming_available(modes[None], prob.L, prob.passive_now)[0]
    err = prob.angle_error_for(modes[0])  # (S, J, H)
    rs = reach_sets(prob)
    VT = kinematics.SPEED * kinematics.DT / KM
    var_r, var_t, var_p = np.diagonal(measurement.noise_cov("radar"))
    var_rk = var_r / KM**2
    ka, kb = var_rk / var_t, var_rk / var_p
    m = scip.Model("ecm_step")
    if quiet:
        m.hideOutput()
    m.setParam("limits/time", float(time_limit))
    m.setParam("limits/gap", 1e-7)
    if feastol is not None:
        m.setParam("numerics/feastol", feastol)
    kap = [[m.addVar(f"kap{s}_{h}", lb=-rs.kmax, ub=rs.kmax) for h in range(H)] for s in range(S)]
    psi = [[m.addVar(f"psi{s}_{h}", lb=-prob.max_fpa, ub=prob.max_fpa) for h in range(H)] for s in range(S)]
    if fix is not None:
        fb, ff = (np.clip(np.asarray(a, float), -mx, mx) for a, mx in zip(fix, (prob.max_bank, prob.max_fpa)))
        for s in range(S):
            for h in range(H):
                kv = float(kinematics.kappa(fb[s, h]))
                # a box of width 2·fix_tol, not a point: point intervals propagated through the nonlinear
                # equalities make SCIP's presolve declare infeasibility by rounding
                m.chgVarLb(kap[s][h], max(kv - fix_tol, -rs.kmax))
                m.chgVarUb(kap[s][h], min(kv + fix_tol, rs.kmax))
                m.chgVarLb(psi[s][h], max(float(ff[s, h]) - fix_tol, -prob.max_fpa))
                m.chgVarUb(psi[s][h], min(float(ff[s, h]) + fix_tol, prob.max_fpa))
    # kinematics (4.2)-(4.4), km
    X = [[None] * H for _ in range(S)]
    CHI = [[None] * H for _ in range(S)]
    for s in range(S):
        x, y, z = (float(v) / KM for v in prob.pos0[s])
        chi = float(prob.heading0[s])
        for h in range(H):
            k = kap[s][h]
            cp = m.addVar(f"cpsi{s}_{h}", lb=np.cos(prob.max_fpa) - 1e-9, ub=1.0)
            m.addCons(cp == scip.cos(psi[s][h]))
            if h == 0:
                cc, sc = float(np.cos(chi)), float(np.sin(chi))
            else:
                cc = m.addVar(f"cchi{s}_{h}", lb=-1.0, ub=1.0)
                sc = m.addVar(f"schi{s}_{h}", lb=-1.0, ub=1.0)
                m.addCons(cc == scip.cos(chi))
                m.addCons(sc == scip.sin(chi))
            s1, c1 = sinc_series(k), cosc_series(k)
            lo_xy = (rs.cxy[s, h] - rs.R[h]) / KM - 1e-6
            hi_xy = (rs.cxy[s, h] + rs.R[h]) / KM + 1e-6
            xn = m.addVar(f"x{s}_{h}", lb=lo_xy[0], ub=hi_xy[0])
            yn = m.addVar(f"y{s}_{h}", lb=lo_xy[1], ub=hi_xy[1])
            zn = m.addVar(f"z{s}_{h}", lb=rs.zlo[s, h] / KM - 1e-6, ub=rs.zhi[s, h] / KM + 1e-6)
            m.addCons(xn == x + VT * cp * (cc * s1 - sc * c1))  # (4.4)
            m.addCons(yn == y + VT * cp * (sc * s1 + cc * c1))  # (4.4)
            m.addCons(zn == z + VT * scip.sin(psi[s][h]))  # (4.4)
            chi = chi + k  # (4.2): κ = gT tan ϑ / V is the variable itself
            x, y, z = xn, yn, zn
            X[s][h] = (xn, yn, zn)
            CHI[s][h] = chi  # heading after step h (the FOV's array face)
    obj = 0
    n_relaxed = 0
    nodes = {}
    Ivars, tvars = {}, {}
    tpos = prob.target_pred[..., pos_index(n)] / KM
    jpos = prob.jammer_pred / KM
    geo = {}

    def geometry(s, q, h):
        if (s, q, h) in geo:
            return geo[(s, q, h)]
        dx, dy, dz = _diff(m, f"{s}{q}{h}", tpos[q, h], X[s][h])
        rho2 = m.addVar(f"rho2_{s}{q}{h}", lb=1e-9)
        d2 = m.addVar(f"d2_{s}{q}{h}", lb=1e-9)
        m.addCons(rho2 == dx * dx + dy * dy)
        m.addCons(d2 == rho2 + dz * dz)
        D = m.addVar(f"D_{s}{q}{h}", lb=0.0)
        m.addCons(D * D == d2)
        geo[(s, q, h)] = (dx, dy, dz, rho2, d2, D)
        return geo[(s, q, h)]

    for q in range(Q):
        for h in range(H):
            if not modes[h]:
                continue
            terms = [[] for _ in range(6)]
            for s in range(S):
                node = pd_node(prob, rs, s, q, h, bool(aj[h]), err[s, :, h])
                nodes[(s, q, h)] = node
                if node["kind"] == "zero":
                    continue
                if node["kind"] == "const":
                    r = float(_irf_knots(prob, node["value"], node["value"])[1][0])
                elif node["kind"] == "relaxed":
                    n_relaxed += 1
                    r = float(_irf_knots(prob, node["hi"], node["hi"])[1][0])
                elif node["kind"] == "expected":
                    r = _pd_expected(m, scip, prob, node, geometry(s, q, h), X[s][h], CHI[s][h], jpos[:, h], s, q, h)
                elif node["kind"] == "mixed":
                    r = _pd_mixed(m, scip, prob, node, geometry(s, q, h), X[s][h], CHI[s][h], jpos[:, h], s, q, h)
                else:
                    r = _pd_formula(m, scip, prob, node, geometry(s, q, h), X[s][h], jpos[:, h], s, q, h)
                if isinstance(r, float) and r == 0.0:
                    continue
                dx, dy, dz, rho2, d2, _ = geometry(s, q, h)
                ir = m.addVar(f"ir_{s}{q}{h}", lb=0.0)
                idd = m.addVar(f"id_{s}{q}{h}", lb=0.0)
                m.addCons(ir * rho2 == 1)
                m.addCons(idd * d2 == 1)
                A = m.addVar(f"A_{s}{q}{h}", lb=0.0)
                Bq = m.addVar(f"B_{s}{q}{h}", lb=0.0)
                m.addCons(A == ka * ir * ir)
                m.addCons(Bq == kb * ir * idd * idd)
                C2 = m.addVar(f"C_{s}{q}{h}", lb=0.0)
                m.addCons(C2 == kb * idd * idd)
                ent = [A * dy * dy + Bq * dx * dx * dz * dz + idd * dx * dx,
                       -A * dx * dy + Bq * dx * dy * dz * dz + idd * dx * dy,
                       -C2 * dx * dz + idd * dx * dz,
                       A * dx * dx + Bq * dy * dy * dz * dz + idd * dy * dy,
                       -C2 * dy * dz + idd * dy * dz,
                       C2 * rho2 + idd * dz * dz]  # (3.5b)/(3.11b) × σ_r², km
                for e in range(6):
                    fe = m.addVar(f"F{e}_{s}{q}{h}", lb=None, ub=None)
                    m.addCons(fe == ent[e])
                    terms[e].append(r * fe)
            Iv = []
            for e in range(6):
                v = m.addVar(f"I{e}_{q}{h}", lb=None, ub=None)
                m.addCons(v == scip.quicksum(terms[e]) if terms[e] else v == 0)
                Iv.append(v)
            Ivars[(q, h)] = Iv
    # epigraph of the traces: gradient cuts (valid: convex φ)
    for q in range(Q):
        for h in range(H):
            if not modes[h] or prob.decay[h] == 0:
                continue
            t = m.addVar(f"t_{q}{h}", lb=0.0, ub=None)
            tvars[(q, h)] = t
            for Ih, phi, g in cuts:
                expr = float(phi[q, h])
                for hh in range(h + 1):
                    if (q, hh) not in Ivars:
                        continue
                    for e in range(6):
                        ge = float(g[q, h, 6 * hh + e])
                        if ge != 0.0:
                            expr = expr + ge * (Ivars[(q, hh)][e] - float(Ih[q, hh, e]))
                m.addCons(sigma * t >= expr)
            obj = obj + float(prob.decay[h]) * t  # (4.20)-(4.21), scaled by 1/σ
    obj = obj + _penalties(m, scip, prob, rs, X, tpos, jpos, sigma)
    m.setObjective(obj, "minimize")
    if hint is not None and fix is None:
        sol = m.createPartialSol()
        hb, hf = hint
        for s in range(S):
            for h in range(H):
                m.setSolVal(sol, kap[s][h], float(kinematics.kappa(np.clip(hb[s, h], -prob.max_bank, prob.max_bank))))
                m.setSolVal(sol, psi[s][h], float(np.clip(hf[s, h], -prob.max_fpa, prob.max_fpa)))
        m.addSol(sol)
    return _Built(m, kap, psi, tvars, Ivars, sigma, n_relaxed, nodes)


def _diff(m, tag, a, b):
    """Variables a − b (3-vectors of constants or variables, km): products are then taken of these small
    differences, not expanded in the large absolute coordinates (cancellation in SCIP's presolve)."""
    out = []
    for i, (ai, bi) in enumerate(zip(a, b)):
        v = m.addVar(f"e{i}_{tag}", lb=None, ub=None)
        m.addCons(v == (float(ai) if isinstance(ai, (float, int, np.floating)) else ai) - bi)
        out.append(v)
    return out


def _pd_formula(m, scip, prob, node, geo, Xs, jpos_h, s, q, h):
    """P_d of a fully decided node (module doc) and r = IRF(P_d) by SOS2; returns the r variable."""
    tag = f"{s}{q}{h}"

    def theta_of(j, lo, hi):  # θ(x_q, s, x_j) itself
        return _theta_var(m, scip, f"{tag}_{j}", lo, hi, jpos_h[j], Xs, geo)

    pd, lo, hi = _pd_var(m, prob, node, geo, theta_of, tag)
    return _irf_of(m, scip, prob, pd, lo, hi, tag)


def _pd_expected(m, scip, prob, node, geo, Xs, chi_after, jpos_h, s, q, h):
    """Expected P_d (node kind "expected"): Σ_i w_i P_d(θ'_i) over the sigma points θ'_i = T_i(θ) of every
    jammer (θ + e, |θ − e| with one binary when θ's interval straddles e, √(θ² + e²)), each part modelled as
    ``_pd_var`` (decided) or ``_pd_mixed_var`` (binaries); the geometric θ of a jammer is one variable shared
    by the parts; P_d ≤ the FOV switch when the FOV is undecided.  Returns r = IRF(P_d)."""
    tag = f"{s}{q}{h}"
    th_geo, e = node["th"], node["e"]
    base = {}

    def geo_theta(j):
        if j not in base:
            base[j] = _theta_var(m, scip, f"{tag}_{j}", float(th_geo[j, 0]), float(th_geo[j, 1]), jpos_h[j], Xs, geo)
        return base[j]

    total = 0
    for name, w, part in node["parts"]:
        if part["kind"] == "const":
            total = total + w * float(part["value"])
            continue

        def theta_of(j, lo, hi, name=name):
            th, ej = geo_theta(j), float(e[j])
            v = m.addVar(f"th{name}_{tag}_{j}", lb=max(lo - 1e-9, 0.0), ub=hi + 1e-9)
            if name == "plus":
                m.addCons(v == th + ej)
            elif name == "sq":
                m.addCons(v * v == th * th + ej * ej)
            elif th_geo[j, 0] >= ej:
                m.addCons(v == th - ej)
            elif th_geo[j, 1] <= ej:
                m.addCons(v == ej - th)
            else:  # |θ − e| = t⁺ + t⁻, θ − e = t⁺ − t⁻, one of them zero
                big = float(np.pi)
                tp, tm = m.addVar(f"tp_{tag}_{j}", lb=0.0, ub=big), m.addVar(f"tm_{tag}_{j}", lb=0.0, ub=big)
                b = m.addVar(f"bs_{tag}_{j}", vtype="B")
                m.addCons(th - ej == tp - tm)
                m.addCons(tp <= big * b)
                m.addCons(tm <= big * (1 - b))
                m.addCons(v == tp + tm)
            return v

        if part["kind"] == "mixed":
            pd_i, _ = _pd_mixed_var(m, scip, part, theta_of, f"{tag}{name}")
        else:
            pd_i = _pd_var(m, prob, part, geo, theta_of, f"{tag}{name}")[0]
        total = total + w * pd_i
    lo, hi = max(node["lo"] - _WIDEN, 0.0), min(node["hi"] + _WIDEN, 1.0)
    pd = m.addVar(f"pd_{tag}", lb=lo, ub=hi)
    m.addCons(pd == total)
    if node["fov_amb"]:
        m.addCons(pd <= _fov_switch(m, scip, node, geo, chi_after, tag))
    return _irf_of(m, scip, prob, pd, lo, hi, tag)


def _pd_var(m, prob, node, geo, theta_of, tag):
    """The P_d variable of a decided "formula" node, (4.33)–(4.35) in ≤ form (module doc), with the LOS
    angle of jammer j given by ``theta_of(j, lo, hi)``; returns (pd, lo, hi)."""
    D = geo[5]
    eps_km = prob.epsilon * KM
    r1, r2 = np.rad2deg(detection.RHO1), np.rad2deg(detection.RHO2)
    if node["f1kind"] == "lin":
        f1 = 1 - eps_km * D  # (4.33) middle piece, D in km
    else:
        f1 = node["f1const"]
    base = node["base"] if node["base"] is not None else f1
    if node["J1"]:
        thmin = m.addVar(f"thmin_{tag}", lb=float(node["th"][node["J1"], 0].min()) - 1e-9,
                         ub=float(node["th"][node["J1"], 1].min()) + 1e-9)
        for j in node["J1"]:
            lo, hi = node["th"][j]
            m.addCons(thmin <= theta_of(j, float(lo), float(hi)))  # min over J1 (exact at the optimum)
        frac = (r1 - thmin * (180 / np.pi)) / (r1 - r2)
        f2 = base - (base - detection.PD_JAMMED) * frac  # (4.34)
    else:
        f2 = base
    if node.get("cap", "f1") == "base":
        f1 = base  # detection.pd_model with f1 := M_c/N_c: (4.35) is capped by the base
    lo, hi = float(node["lo"]) - _WIDEN, float(node["hi"]) + _WIDEN
    lo, hi = max(lo, 0.0), min(hi, 1.0)
    pd = m.addVar(f"pd_{tag}", lb=lo, ub=hi)
    if node["case"] == "f2":
        m.addCons(pd <= f2)
    else:
        c = float(node["c"])
        m.addCons(pd <= f2 + c)  # (4.35) = min(f2 + c, max(f2, f1))
        if node["case"] == "min":
            m.addCons(pd <= f1)
        else:
            b = m.addVar(f"beta_{tag}", vtype="B")
            m.addCons(pd <= f2 + 1.0 * b)
            m.addCons(pd <= f1 + 1.0 * (1 - b))
    return pd, lo, hi


def _irf_of(m, scip, prob, pd, lo, hi, tag):
    """r = IRF(pd) for pd ∈ [lo, hi]: linear on one segment, else SOS2 over the knots inside."""
    s, q, h = tag, "", ""
    xk, vk = _irf_knots(prob, lo, hi)
    r = m.addVar(f"r_{s}{q}{h}", lb=float(vk.min()) - 1e-12, ub=float(vk.max()) + 1e-12)
    if len(xk) <= 2:
        if len(xk) == 1 or xk[1] == xk[0]:
            m.addCons(r == float(vk[0]))
        else:
            sl = (vk[1] - vk[0]) / (xk[1] - xk[0])
            m.addCons(r == float(vk[0]) + float(sl) * (pd - float(xk[0])))
    else:
        lam = [m.addVar(f"lam_{s}{q}{h}_{i}", lb=0.0, ub=1.0) for i in range(len(xk))]
        m.addCons(scip.quicksum(lam) == 1)
        m.addCons(pd == scip.quicksum(float(a) * l for a, l in zip(xk, lam)))
        m.addCons(r == scip.quicksum(float(a) * l for a, l in zip(vk, lam)))
        m.addConsSOS2(lam)
    return r


def _theta_var(m, scip, tag, lo, hi, jpos_hj, Xs, geo):
    """θ(x_q, s, x_j) ∈ [lo, hi] ⊂ [0, π] by cos θ · |a| |b| = a·b (a: to the target, b: to the jammer)."""
    dx, dy, dz, _, _, D = geo
    th = m.addVar(f"th_{tag}", lb=max(lo - 1e-9, 0.0), ub=min(hi + 1e-9, np.pi))
    bx, by, bz = _diff(m, f"j{tag}", jpos_hj, Xs)
    Db = m.addVar(f"Db_{tag}", lb=0.0)
    m.addCons(Db * Db == bx * bx + by * by + bz * bz)
    ct = m.addVar(f"ct_{tag}", lb=-1.0, ub=1.0)
    m.addCons(ct == scip.cos(th))
    m.addCons(ct * D * Db == dx * bx + dy * by + dz * bz)
    return th


def _pd_mixed(m, scip, prob, node, geo, Xs, chi_after, jpos_h, s, q, h):
    """P_d of a "mixed" node (``_pd_mixed_var`` on the geometric θ, the FOV switch when the FOV is undecided);
    returns r = IRF(P_d)."""
    tag = f"{s}{q}{h}"

    def theta_of(j, lo, hi):
        return _theta_var(m, scip, f"{tag}_{j}", lo, hi, jpos_h[j], Xs, geo)

    pd, hi = _pd_mixed_var(m, scip, node, theta_of, tag)
    if node.get("fov_amb"):
        m.addCons(pd <= _fov_switch(m, scip, node, geo, chi_after, tag))
    return _irf_of(m, scip, prob, pd, 0.0, hi, tag)


def _pd_mixed_var(m, scip, node, theta_of, tag):
    """P_d of ``detection.pd_model`` (f1 := M_c/N_c, a constant base) inside the FOV, with binaries for the
    branches the reachable set does not decide (module doc), the LOS angle of jammer j given by
    ``theta_of(j, lo, hi)``: per jammer tot_j (θ_j < ρ2) and in1_j (ρ2 ≤ θ_j < ρ1), forced by
    θ_j ≥ ρ2 − π tot_j, θ_j ≥ ρ1 − π (tot_j + in1_j); a binary g for the anti-jamming increase
    (g ≤ Σ in1_j, g ≤ 1 − in1_j for every jammer with θ(x_j, s, x̂_j) ≥ ρ2).  Every constraint is an upper
    bound on P_d or forces a binary from the geometry, and P_d is nonincreasing in each "worse" state, so
    the optimum sits at the true branch: exact, and valid.  Returns (pd, hi)."""
    rho1, rho2_ = float(detection.RHO1), float(detection.RHO2)
    r1, r2 = np.rad2deg(rho1), np.rad2deg(rho2_)
    base = float(node["base"])
    if base < detection.PD_JAMMED:
        return _pd_weak_var(m, scip, node, theta_of, tag)
    th = node["th"]
    hi = min(float(node["hi"]) + _WIDEN, 1.0)
    pd = m.addVar(f"pd_{tag}", lb=0.0, ub=hi)
    m.addCons(pd <= base)
    thmin = m.addVar(f"thmin_{tag}", lb=rho2_ - 1e-9, ub=rho1)
    in1s = []
    for j in range(th.shape[0]):
        lo_j, hi_j = float(th[j, 0]), float(th[j, 1])
        if lo_j >= rho1:  # surely clear of this jammer
            continue
        if hi_j < rho2_:  # surely totally jammed (4.34): P_d = 0.02
            m.addCons(pd <= detection.PD_JAMMED)
            continue
        tv = theta_of(j, lo_j, hi_j)
        tot = m.addVar(f"tot_{tag}_{j}", vtype="B") if lo_j < rho2_ else 0.0
        in1 = m.addVar(f"in1_{tag}_{j}", vtype="B") if (lo_j < rho1 and hi_j >= rho2_) else 0.0
        if hi_j < rho1:  # never clear
            m.addCons(tot + in1 >= 1)
        m.addCons(tot + in1 <= 1)
        if not isinstance(tot, float):
            m.addCons(tv >= rho2_ - np.pi * tot)  # not total ⇒ θ_j ≥ ρ2
            m.addCons(pd <= detection.PD_JAMMED + (1 - tot))  # total ⇒ P_d = 0.02
        m.addCons(tv >= rho1 - np.pi * (tot + in1))  # clear ⇒ θ_j ≥ ρ1
        if not isinstance(in1, float):
            m.addCons(thmin <= tv + np.pi * (1 - in1))  # θ_min = min over J1
            in1s.append((j, in1))
    frac = (r1 - thmin * (180 / np.pi)) / (r1 - r2)
    f2 = base - (base - detection.PD_JAMMED) * frac  # (4.34); θ_min = ρ1 (f2 = base) when J1 is empty
    tjv = np.asarray(node["tj"], float)
    if node["aj"] and in1s and any(tjv[j] < rho2_ for j, _ in in1s):
        g = m.addVar(f"g_{tag}", vtype="B")
        m.addCons(g <= scip.quicksum(b for _, b in in1s))  # pd_model: the increase needs corruption
        cv = m.addVar(f"c_{tag}", lb=-1.0, ub=0.5)
        for j, b in in1s:
            if tjv[j] >= rho2_:
                m.addCons(g <= 1 - b)  # max θ(x_j, s, x̂_j) over J1 must be < ρ2
            else:
                m.addCons(cv <= 0.5 - 0.2 * np.rad2deg(tjv[j]) + 1.5 * (1 - b))  # c = 0.5 − 0.2 max θ (°)
        m.addCons(pd <= f2 + g)
        m.addCons(pd <= f2 + cv + 2.0 * (1 - g))  # (4.35), capped by the base (pd <= base above)
    else:
        m.addCons(pd <= f2)
    return pd, hi


def _pd_weak_var(m, scip, node, theta_of, tag):
    """``detection.pd_model`` inside the FOV for a constant base below 0.02 (M_c/N_c ≈ 0): then every state is
    in [base, 0.02] and *worse* jamming raises P_d — total (θ_j < ρ2): 0.02; corrupted, anti-jamming not
    applicable: f2 = base + (0.02 − base)·frac(θ_min), frac = (ρ1 − θ_min)/(ρ1 − ρ2) in degrees (4.34);
    corrupted with (4.35) applicable: min(f2 + c, base) = base (c > 0.1 as θ(x_j, s, x̂_j) < ρ2); clear: base.
    Binaries are therefore forced *down* by the geometry (a state only where θ allows it): tot_j = 1 only if
    θ_j ≤ ρ2, in1_j = 1 only if θ_j ≤ ρ1, and P_d ≤ base + (0.02 − base)(Σ tot_j + w) with
    w = max over the jammers in J1 of frac(θ_j) (one-hot z), w ≤ Σ in1_j over the jammers whose estimate
    error disables (4.35) (when anti-jamming is available).  The model picks the highest state the geometry
    allows, which is the true one: exact, and valid.  Returns (pd, hi)."""
    rho1, rho2_ = float(detection.RHO1), float(detection.RHO2)
    r1, r2 = np.rad2deg(rho1), np.rad2deg(rho2_)
    base, th, tjv = float(node["base"]), node["th"], np.asarray(node["tj"], float)
    hi = detection.PD_JAMMED + _WIDEN
    pd = m.addVar(f"pd_{tag}", lb=0.0, ub=hi)
    tots, vs, bad_in1 = [], [], []
    for j in range(th.shape[0]):
        lo_j, hi_j = float(th[j, 0]), float(th[j, 1])
        if lo_j >= rho1:  # surely clear of this jammer
            continue
        if hi_j < rho2_:  # surely totally jammed
            m.addCons(pd <= detection.PD_JAMMED)
            return pd, hi
        tv = theta_of(j, lo_j, hi_j)
        if lo_j < rho2_:
            tot = m.addVar(f"tot_{tag}_{j}", vtype="B")
            m.addCons(tv <= rho2_ + np.pi * (1 - tot))  # total only if θ_j ≤ ρ2
            tots.append(tot)
        if hi_j >= rho2_:
            in1 = m.addVar(f"in1_{tag}_{j}", vtype="B")
            m.addCons(tv <= rho1 + np.pi * (1 - in1))  # corrupted only if θ_j ≤ ρ1
            v = m.addVar(f"v_{tag}_{j}", lb=0.0, ub=1.0)
            m.addCons(v <= in1)
            m.addCons(v <= (r1 - tv * (180 / np.pi)) / (r1 - r2) + 50.0 * (1 - in1))  # frac(θ_j) if in J1
            vs.append(v)
            if tjv[j] >= rho2_:
                bad_in1.append(in1)
    w = m.addVar(f"w_{tag}", lb=0.0, ub=1.0)
    if len(vs) == 1:
        m.addCons(w <= vs[0])
    elif vs:  # w ≤ max_j v_j by a one-hot choice
        z = [m.addVar(f"z_{tag}_{i}", vtype="B") for i in range(len(vs))]
        m.addCons(scip.quicksum(z) == 1)
        for v, zi in zip(vs, z):
            m.addCons(w <= v + (1 - zi))
    else:
        m.addCons(w == 0)
    if node["aj"]:  # (4.35) applicable unless a jammer of J1 has θ(x_j, s, x̂_j) ≥ ρ2: then P_d = base
        m.addCons(w <= scip.quicksum(bad_in1) if bad_in1 else w <= 0)
    m.addCons(pd <= base + (detection.PD_JAMMED - base) * (scip.quicksum(tots) + w))
    return pd, hi


def _fov_switch(m, scip, node, geo, chi_after, tag):
    """A binary f with f = 1 only if the target is in the FOV (§4.6): D ∈ [0.2, 120] km, |Δz| ≤ sin 80° D and
    Δx cos χ + Δy sin χ ≥ cos 60° ρ (|bearing| ≤ 60°); the caller bounds P_d ≤ f."""
    dx, dy, dz, rho2, _, D = geo
    f = m.addVar(f"fov_{tag}", vtype="B")
    big_d = node["Dhi"] / KM + 1.0
    m.addCons(D >= measurement.FOV_RANGE_MIN / KM - big_d * (1 - f))
    m.addCons(D <= measurement.FOV_RANGE_MAX / KM + big_d * (1 - f))
    se = float(np.sin(measurement.FOV_ELEVATION))
    mz = node["adz_hi"] / KM + 1.0
    m.addCons(dz <= se * D + mz * (1 - f))
    m.addCons(-dz <= se * D + mz * (1 - f))
    rh = m.addVar(f"rh_{tag}", lb=0.0)
    m.addCons(rh * rh == rho2)
    cchi = m.addVar(f"cfa_{tag}", lb=-1.0, ub=1.0)
    schi = m.addVar(f"sfa_{tag}", lb=-1.0, ub=1.0)
    m.addCons(cchi == scip.cos(chi_after))
    m.addCons(schi == scip.sin(chi_after))
    mb = 2.0 * big_d
    m.addCons(dx * cchi + dy * schi >= float(np.cos(measurement.FOV_BEARING)) * rh - mb * (1 - f))
    return f


def _penalties(m, scip, prob, rs, X, tpos, jpos, sigma):
    """(4.23)–(4.29) in epigraph form, /σ; terms the reachable sets rule out are omitted (exactly 0)."""
    w, a, lim = prob.w, prob.alpha, prob.limits
    S, H = prob.S, prob.H
    total = 0
    for h in range(H):
        Ph = 0
        for s in range(S):
            x, y, z = X[s][h]
            c3, R3 = rs.c3(s, h), rs.R3(s, h)
            if rs.zhi[s, h] > a[0] * lim["h_max"]:
                v = m.addVar(f"p1a_{s}{h}", lb=0.0)
                m.addCons(v >= KM * z - a[0] * lim["h_max"])
                Ph = Ph + w[0] * v  # (4.23)
            if rs.zlo[s, h] < a[1] * lim["h_min"]:
                v = m.addVar(f"p1b_{s}{h}", lb=0.0)
                m.addCons(v >= a[1] * lim["h_min"] - KM * z)
                Ph = Ph + w[0] * v  # (4.23)
            for pts, wi, ai, dlim, tag in ((tpos[:, h], w[1], a[2], lim["d_target"], "q"),
                                           (jpos[:, h], w[2], a[3], lim["d_jammer"], "j")):
                for i, pt in enumerate(pts):
                    dc = float(np.linalg.norm(pt * KM - c3))
                    if dc - R3 < ai * dlim:
                        v = m.addVar(f"p_{tag}{s}{h}{i}", lb=0.0)
                        ex, ey, ez = _diff(m, f"p{tag}{s}{h}{i}", pt, (x, y, z))
                        # a distance variable, not scip.sqrt (SCIP 9 returned wrong "optimal" values with sqrt
                        # expressions over nearly fixed boxes)
                        dist = m.addVar(f"Dp_{tag}{s}{h}{i}", lb=max(dc - R3, 0.0) / KM - 1e-6, ub=(dc + R3) / KM + 1e-6)
                        m.addCons(dist * dist == ex * ex + ey * ey + ez * ez)
                        m.addCons(v >= ai * dlim - KM * dist)
                        Ph = Ph + wi * v  # (4.24), (4.25)
            for s2 in range(s + 1, S):
                x2, y2, z2 = X[s2][h]
                dc = np.linalg.norm(c3 - rs.c3(s2, h))
                rr = R3 + rs.R3(s2, h)
                ex, ey, ez = _diff(m, f"ss{s}{s2}{h}", (x2, y2, z2), (x, y, z))
                dist = m.addVar(f"Dss_{s}{s2}{h}", lb=max(dc - rr, 0.0) / KM - 1e-6, ub=(dc + rr) / KM + 1e-6)
                m.addCons(dist * dist == ex * ex + ey * ey + ez * ez)
                if dc - rr < a[4] * lim["d_uav_min"]:
                    v = m.addVar(f"p4_{s}{s2}{h}", lb=0.0)
                    m.addCons(v >= a[4] * lim["d_uav_min"] - KM * dist)
                    Ph = Ph + 2 * w[3] * v  # (4.26), ordered pairs s ≠ s2
                if dc + rr > a[5] * lim["d_uav_max"]:
                    v = m.addVar(f"p5_{s}{s2}{h}", lb=0.0)
                    m.addCons(v >= KM * dist - a[5] * lim["d_uav_max"])
                    Ph = Ph + 2 * w[4] * v  # (4.27)
        total = total + float(prob.decay[h]) / sigma * Ph  # (4.28)-(4.29)
    return total


def _controls(b: _Built, prob: StepProblem, sol):
    m = b.m
    kv = np.array([[m.getSolVal(sol, k) for k in row] for row in b.kap])
    bank = np.clip(np.arctan(kv * kinematics.SPEED / (kinematics.G * kinematics.DT)), -prob.max_bank, prob.max_bank)
    fpa = np.clip(np.array([[m.getSolVal(sol, p) for p in row] for row in b.psi]), -prob.max_fpa, prob.max_fpa)
    return bank, fpa


def _cut(prob, bank, fpa, modes):
    Ih = info_at(prob, bank, fpa, modes)
    phi, g = traces_and_grad(prob, Ih)
    return Ih, phi, g


def model_value_at(prob: StepProblem, modes, bank, fpa, feastol: float | None = FEASTOL, time_limit: float = 30.0) -> dict:
    """The SCIP model's objective with the controls fixed to (bank, fpa) (a box of half-width ``fix_tol``) and a
    cut at their information (so the trace epigraph is tight there): equals ``evaluate`` when no node is
    relaxed, up to SCIP's tolerances and the box (tests)."""
    cut = _cut(prob, bank, fpa, modes)
    ref = float(evaluate(prob, np.asarray(bank)[None], np.asarray(fpa)[None], np.asarray(modes)[None])[0])
    # smallest control box on which SCIP is numerically sound: on near-point boxes its presolve can round to
    # "infeasible" or (binary P_d nodes) stop above the evaluator's value, which a box containing the point
    # cannot have if the model is valid — such results are discarded and the box widened
    for fix_tol in (1e-8, 1e-6, 1e-4):
        b = build_model(prob, modes, [cut], 1.0, fix=(bank, fpa), time_limit=time_limit, feastol=feastol,
                        fix_tol=fix_tol)
        b.m.optimize()
        ok = b.m.getNSols() > 0 and b.m.getStatus() in ("optimal", "gaplimit")
        if ok and b.m.getObjVal() <= ref + 2e-6 * abs(ref):
            break
    return {"value": b.m.getObjVal() if ok else float("nan"), "status": b.m.getStatus(), "fix_tol": fix_tol, "ref": ref,
            "n_relaxed": b.n_relaxed, "nodes": b.nodes,
            "I": np.array([[b.m.getVal(v) for v in b.Ivars[k]] for k in sorted(b.Ivars)]) if ok else None}


# ----------------------------------------------------------------------------- solve

@dataclass
class PatternResult:
    modes: np.ndarray
    dual_bound: float  # best valid SCIP dual bound over the cut rounds (objective units)
    scip_primal: float  # SCIP's incumbent value in its (underestimating) model, last round
    eval_primal: float  # numpy evaluator at the best SCIP incumbent
    bank: np.ndarray
    fpa: np.ndarray
    status: list
    rounds: int
    n_cuts: int
    n_relaxed: int
    nodes: int
    time_s: float
    relaxed_why: list = field(default_factory=list)
    trail: list = field(default_factory=list)  # per cut round: time limit, dual bound, model / evaluator primal


@dataclass
class ScipStepResult:
    dual_bound: float  # min over the mode patterns: valid lower bound of the step optimum
    eval_primal: float  # best evaluator value of SCIP's incumbents
    bank: np.ndarray
    fpa: np.ndarray
    modes: np.ndarray
    patterns: list
    time_s: float

    def gap(self, reference: float | None = None) -> float:
        """(best known primal − dual bound)/|best known primal|; ``reference`` e.g. the exact RHC's value."""
        p = self.eval_primal if reference is None else min(self.eval_primal, reference)
        return (p - self.dual_bound) / max(abs(p), 1e-12)


def _initial_points(prob: StepProblem, n_sobol: int, hints):
    S, H = prob.S, prob.H
    pts = [(np.zeros((S, H)), np.zeros((S, H)))]
    for sb in (-1.0, 1.0):
        for sf in (-1.0, 1.0):
            pts.append((np.full((S, H), sb * prob.max_bank), np.full((S, H), sf * prob.max_fpa)))
    if n_sobol:
        from scipy.stats import qmc

        u = qmc.Sobol(2 * S * H, scramble=True, seed=7).random(n_sobol)
        for row in 2 * u - 1:
            pts.append((row[: S * H].reshape(S, H) * prob.max_bank, row[S * H:].reshape(S, H) * prob.max_fpa))
    pts += list(hints or [])
    return pts


def solve_pattern(prob: StepProblem, modes, time_limit: float = 60.0, hint=None, max_rounds: int = 2,
                  n_sobol: int = 16, tol: float = 1e-6, quiet: bool = True, feastol: float | None = FEASTOL,
                  objlimit: float | None = None) -> PatternResult:
    """SCIP on one mode pattern with gradient-cut rounds (module doc); ``hint`` = (bank, fpa) start.
    ``objlimit``: a known objective value (e.g. the other pattern's); SCIP then only looks for plans below it and,
    when it proves there are none, the pattern's bound is ``objlimit`` (valid: the model underestimates)."""
    t0 = time.perf_counter()
    modes = np.asarray(modes, bool)
    cuts = [_cut(prob, b, f, modes) for b, f in _initial_points(prob, n_sobol, [hint] if hint is not None else [])]
    base_pts = _initial_points(prob, 0, [])
    vals = evaluate(prob, np.array([b for b, _ in base_pts]), np.array([f for _, f in base_pts]),
                    np.broadcast_to(modes, (len(base_pts), prob.H)))
    sigma = max(1.0, float(np.min(np.abs(vals))))
    best = {"dual": -np.inf, "eval": np.inf, "bank": None, "fpa": None}
    if hint is None:  # SCIP's start: the best of the cut points
        pts = _initial_points(prob, n_sobol, [])
        ev = evaluate(prob, np.array([b_ for b_, _ in pts]), np.array([f_ for _, f_ in pts]),
                      np.broadcast_to(modes, (len(pts), prob.H)))
        hint = pts[int(np.argmin(ev))]
    best.update(eval=float(evaluate(prob, hint[0][None], hint[1][None], modes[None])[0]), bank=hint[0], fpa=hint[1])
    status, rounds, nodes, scip_primal, n_rel, why, trail = [], 0, 0, np.nan, 0, [], []
    for rnd in range(max_rounds):
        left = time_limit - (time.perf_counter() - t0)
        if left <= 1.0:
            break
        tl = left / (max_rounds - rnd) if rnd < max_rounds - 1 else left
        b = build_model(prob, modes, cuts, sigma, hint=(best["bank"], best["fpa"]) if best["bank"] is not None else None,
                        time_limit=tl, quiet=quiet, feastol=feastol)
        n_rel = b.n_relaxed
        why = sorted({nd.get("why") for nd in b.nodes.values() if nd["kind"] == "relaxed"})
        if objlimit is not None:
            b.m.setObjlimit(objlimit / sigma)
        b.m.optimize()
        rounds += 1
        status.append(b.m.getStatus())
        nodes += int(b.m.getNNodes())
        if objlimit is not None and status[-1] == "infeasible":  # proved: nothing below objlimit
            best["dual"] = max(best["dual"], float(objlimit))
            trail.append({"time_limit": tl, "dual": float(objlimit), "status": "no plan below objlimit",
                          "nodes": int(b.m.getNNodes())})
            break
        db = float(b.m.getDualbound())
        if status[-1] != "infeasible" and np.isfinite(db) and abs(db) < 1e19:  # never take +inf from a failed solve
            best["dual"] = max(best["dual"], sigma * db)
        if b.m.getNSols() == 0:
            continue
        sol = b.m.getBestSol()
        scip_primal = sigma * float(b.m.getSolObjVal(sol))
        bank, fpa = _controls(b, prob, sol)
        ev = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
        trail.append({"time_limit": tl, "dual": sigma * float(b.m.getDualbound()), "model_primal": scip_primal,
                      "eval": ev, "status": status[-1], "nodes": int(b.m.getNNodes())})
        if ev < best["eval"]:
            best.update(eval=ev, bank=bank, fpa=fpa)
        # stop when the model is tight at its incumbent and the gap is closed
        if ev - scip_primal <= tol * max(abs(ev), 1.0) and status[-1] == "optimal":
            break
        cuts.append(_cut(prob, bank, fpa, modes))
    return PatternResult(modes, best["dual"], scip_primal, best["eval"], best["bank"], best["fpa"], status, rounds,
                         len(cuts), n_rel, nodes, time.perf_counter() - t0, why, trail)


def solve_step(prob: StepProblem, time_limit: float = 120.0, hints: dict | None = None,
               primal: float | None = None, **kw) -> ScipStepResult:
    """Both mode patterns of (4.30); ``hints`` {pattern index: (bank, fpa)}.  The step's valid lower bound
    is the minimum of the two patterns' dual bounds.

    With a known objective value ``primal`` (e.g. the exact RHC's), the patterns without a hint are solved
    first, each with at most its even share of ``time_limit`` and ``objlimit=primal`` (a pattern that
    cannot beat ``primal`` is closed as soon as SCIP proves it); the time left goes to the hinted pattern."""
    t0 = time.perf_counter()
    pats = mode_patterns(prob.H)
    hints = hints or {}
    order = sorted(range(len(pats)), key=lambda i: i in hints)  # hinted pattern(s) last
    res = [None] * len(pats)
    for n_done, i in enumerate(order):
        left = time_limit - (time.perf_counter() - t0)
        share = left / (len(pats) - n_done)
        lim = primal if (primal is not None and i not in hints) else None
        res[i] = solve_pattern(prob, pats[i], share, hint=hints.get(i), objlimit=lim, **kw)
    j = int(np.argmin([r.eval_primal for r in res]))
    return ScipStepResult(float(min(r.dual_bound for r in res)), res[j].eval_primal, res[j].bank, res[j].fpa,
                          pats[j].copy(), res, time.perf_counter() - t0)
