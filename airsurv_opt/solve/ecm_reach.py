"""Reachable sets of the UAV waypoints and interval analysis of the P_d branches, for the SCIP bound of (4.30).

* **Reachable sets: rigorous** (``reach_sets``).  The horizontal step is the chord
  L·[cos(χ+κ/2), sin(χ+κ/2)], L ∈ [VT cos Ψ sinc(κ_max/2), VT]; after h steps the UAV lies in the
  disc of radius Σ_t (VT − L_min + VT (t+½) κ_max) around the straight-flight point, its altitude in
  z_0 ± hVT sin Ψ, its heading in χ_0 ± hκ_max ((4.2)–(4.6); ``tests/test_ecm_scip.py`` samples it).
* **P_d branches over a reachable set** (``pd_node``).  For every (UAV, target, step) the branch of
  every ``if_else`` of the evaluator's P_d — FOV (§4.6: range, elevation, bearing), θ < ρ2 and
  ρ2 ≤ θ < ρ1 per jammer (4.34), the jammer nearest the LOS, the range law's piece (4.33), the
  min/max of (4.35) — is decided by interval analysis of the LOS angles θ over the reachable set.
  The node's ``kind`` tells ``solve.ecm_scip_forms`` how to model P_d: "zero" (target surely outside
  the FOV), "const", "formula" (every branch decided: the exact ≤ form), "mixed" (branches the set
  does not decide, modelled with binaries: the ``detection.pd_model`` law with a constant M_c/N_c
  base, which is what the mission passes), "expected" (the sigma-point P_d of
  ``predictive.los_sigma_points``, each part decided or "mixed") or "relaxed" (a rigorous constant
  upper bound ``hi`` of P_d over the set).

A base M_c/N_c below 0.02 (a UAV without recent detections) reverses the law's monotonicity —
(4.34) then *raises* P_d towards 0.02 with corruption — so there the jammed branches are always
"mixed" for the SCIP model (forced the other way in ``ecm_scip_forms._pd_weak_var``).  The branch-and-bound
(``solve.ecm_bnb``) asks for its ``lipschitz`` forms instead (``pd_node``): the weak base decided like any
other (f2 = base + (0.02 − base)·(6 − min θ)/4, (4.35) = base), a LOS interval straddling ρ1 or ρ2 as the
clipped (4.34) over the candidate jammers where (4.35) cannot switch (``_clip_ok``: P_d is continuous in θ
there), and an undecided FOV as the in-FOV node's upper bound (P_d = 0 outside).  The evaluator's P_d law is
followed as the installed ``estimation.predictive`` implements it: ``detection.pd_model`` with
f1 := M_c/N_c, or, when ``predictive`` provides ``irf_pd``, that law (base M_c/N_c, (4.35) capped
by the range law f1, the increase also for the jammer nearest the LOS when none is in J1,
optionally its plausibility test ``PLAUSIBLE_SIGMAS``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from airsurv_opt.estimation import detection, kinematics, measurement, predictive
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.evaluation.ecm import StepProblem

SIGMA_POINTS = (("plus", 0.25), ("abs", 0.25), ("sq", 0.5))  # predictive.los_sigma_points: θ+e, |θ−e|, √(θ²+e²)


@dataclass
class Reach:
    """Reachable sets of the waypoints after steps 1..H: discs of radius ``R[h]`` around ``cxy[s, h]``,
    altitudes [zlo, zhi], headings chi_mid ± dchi (rad)."""

    cxy: np.ndarray  # (S, H, 2) straight-flight points (m)
    R: np.ndarray  # (H,) horizontal radius (m)
    zlo: np.ndarray  # (S, H)
    zhi: np.ndarray
    chi_mid: np.ndarray  # (S, H) heading after the step, interval chi_mid ± dchi
    dchi: np.ndarray  # (H,)
    kmax: float  # largest heading change per step κ_max = gT tan Θ / V (4.2)

    def c3(self, s: int, h: int) -> np.ndarray:
        """Centre (3,) of the ball around the reachable set of UAV s after step h."""
        return np.array([*self.cxy[s, h], 0.5 * (self.zlo[s, h] + self.zhi[s, h])])

    def R3(self, s: int, h: int) -> float:
        """Radius of that ball."""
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


# ----------------------------------------------------------------------------- helpers

def _f1(D, eps) -> float:
    return float(detection.pd_range(D, eps))  # (4.33)


def _lin_zone(eps) -> tuple[float, float]:
    """Range interval of the middle (linear) piece of (4.33)."""
    return max(detection.D_NEAR, (1 - detection.PD_NEAR) / eps), min(detection.D_FAR, (1 - detection.PD_FAR) / eps)


def _angle(a, b) -> float:
    return float(detection.los_angle(a, np.zeros(3), b))


def _bounds(node: dict) -> tuple[float, float]:
    """(lo, hi) of P_d at a decided part of an "expected" node (a "mixed" part: [0, hi])."""
    if node["kind"] == "const":
        return float(node["value"]), float(node["value"])
    return (0.0 if node["kind"] == "mixed" else float(node["lo"])), float(node["hi"])


def _sigma_interval(th: np.ndarray, e: np.ndarray, name: str) -> np.ndarray:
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


# ----------------------------------------------------------------------------- P_d branches over a reachable set

@dataclass
class _NodeBox:
    """Interval data of one (UAV s, target q, step h) over the reachable set."""

    prob: StepProblem
    s: int
    q: int
    h: int
    aj: bool  # anti-jamming available at k+h (§4.4.1)
    tj: np.ndarray  # (J,) θ(x_j, s, x̂_j), the jammer estimates' angular errors
    c3: np.ndarray
    R3: float
    a0: np.ndarray  # centre → target
    Da: float
    Dlo: float  # range interval
    Dhi: float
    adz_hi: float  # largest |Δz|
    fov_in: bool  # target surely in the FOV
    fov_out: bool  # target surely outside
    f1lo: float  # range law (4.33) over [Dlo, Dhi]
    f1hi: float
    base_c: float | None  # M_c/N_c (§4.4.1), None: the range law
    blo: float
    bhi: float
    new_law: bool  # predictive.irf_pd (module doc)
    relaxed_hi: float  # rigorous upper bound of P_d over the set
    lipschitz: bool = False  # the branch-and-bound's decided forms (``pd_node``'s ``lipschitz``)

    def relaxed(self, why: str) -> dict:
        return {"kind": "relaxed", "hi": self.relaxed_hi, "why": why}

    def mixed(self, th: np.ndarray, **extra) -> dict:
        """The binary form ("mixed") with LOS intervals ``th``."""
        base = self.base_c
        return {"kind": "mixed", "base": base, "aj": bool(self.aj), "tj": self.tj, "Da": self.Da, "Dlo": self.Dlo,
                "Dhi": self.Dhi, "adz_hi": self.adz_hi,
                "hi": min(1.0, max(base, detection.PD_JAMMED)) if base is not None else 1.0, "th": th, **extra}

    @property
    def mixed_ok(self) -> bool:
        """The binary form applies: the pd_model law with a constant base, the set clear of the target."""
        return (not self.new_law) and self.base_c is not None and self.R3 < self.Da

    @property
    def weak_base(self) -> bool:
        """A base below the jammed P_d 0.02: (4.34) raises P_d with corruption."""
        return self.base_c is not None and self.base_c < detection.PD_JAMMED


def _node_box(prob: StepProblem, reach: Reach, s: int, q: int, h: int, aj_h: bool, theta_jj) -> _NodeBox:
    """Range, FOV (§4.6) and range-law intervals of target q seen from UAV s's reachable set at step h."""
    eps = prob.epsilon
    n = prob.target_pred.shape[-1]
    tq = prob.target_pred[q, h, pos_index(n)]
    c3, R3, Rxy = reach.c3(s, h), reach.R3(s, h), reach.R[h]
    a0 = tq - c3
    Da = float(np.linalg.norm(a0))
    Dlo, Dhi = max(Da - R3, 0.0), Da + R3
    # FOV (§4.6): range
    fov_in = Dlo >= measurement.FOV_RANGE_MIN and Dhi <= measurement.FOV_RANGE_MAX
    fov_out = Dhi < measurement.FOV_RANGE_MIN or Dlo > measurement.FOV_RANGE_MAX
    # elevation
    dzl, dzh = tq[2] - reach.zhi[s, h], tq[2] - reach.zlo[s, h]
    adz_hi = max(abs(dzl), abs(dzh))
    adz_lo = 0.0 if dzl <= 0 <= dzh else min(abs(dzl), abs(dzh))
    se = np.sin(measurement.FOV_ELEVATION)
    fov_in &= Dlo > 0 and adz_hi / Dlo <= se
    fov_out |= adz_lo / Dhi > se
    # bearing with respect to the heading (array face)
    rho0 = float(np.hypot(a0[0], a0[1]))
    daz = np.arcsin(Rxy / rho0) if Rxy < rho0 else np.pi
    b0 = float(measurement.wrap_angle(np.arctan2(a0[1], a0[0]) - reach.chi_mid[s, h]))
    dl = daz + reach.dchi[h]
    fov_in &= abs(b0) + dl <= measurement.FOV_BEARING
    fov_out |= abs(b0) - dl > measurement.FOV_BEARING and dl < np.pi / 2
    f1lo, f1hi = _f1(Dhi, eps), _f1(Dlo, eps)
    base_c = None if prob.pd_track is None else float(np.asarray(prob.pd_track, float).reshape(prob.S, -1)[s, q])
    blo, bhi = (f1lo, f1hi) if base_c is None else (base_c, base_c)
    new_law = hasattr(predictive, "irf_pd")
    # a rigorous upper bound of P_d over the reachable set: max(base, 0.02), and the range law f1 where it caps
    # (4.35) (predictive.irf_pd); with detection.pd_model (4.34) interpolates between the base and 0.02
    relaxed_hi = min(1.0, max(bhi, f1hi if new_law else 0.0, detection.PD_JAMMED)) + 1e-12
    return _NodeBox(prob, s, q, h, aj_h, np.asarray(theta_jj, float), c3, R3, a0, Da, Dlo, Dhi, adz_hi, fov_in,
                    fov_out, f1lo, f1hi, base_c, blo, bhi, new_law, relaxed_hi)


def _los_intervals(box: _NodeBox) -> np.ndarray | dict:
    """Intervals (J, 2) of θ(x_q, s, x_j) over the reachable set (a relaxed node when a jammer is inside it)."""
    prob, h = box.prob, box.h
    th = []
    for j in range(prob.jammer_pred.shape[0]):
        b = prob.jammer_pred[j, h] - box.c3
        Db = float(np.linalg.norm(b))
        if box.R3 >= Db:
            return box.relaxed("jammer inside reach")
        t0 = _angle(box.a0, b)
        d = np.arcsin(box.R3 / box.Da) + np.arcsin(box.R3 / Db)
        th.append((max(0.0, t0 - d), min(np.pi, t0 + d)))
    return np.array(th).reshape(prob.jammer_pred.shape[0], 2)


def _jamming_branch(box: _NodeBox, th: np.ndarray, mixed_ok: bool) -> dict | tuple[list[int], np.ndarray, bool]:
    """FOV and (4.34)'s jamming states over ``th``: a final node (const / mixed / relaxed), or the decided
    corrupted set J1, the "surely in J1" flags and whether J1 holds the candidates of the clipped form
    (``_clip_ok``)."""
    rho1, rho2 = detection.RHO1, detection.RHO2
    if not box.fov_in:
        if mixed_ok:
            return box.mixed(th, fov_amb=True, why="fov")
        return box.relaxed("fov")
    tot_sure = (th[:, 1] < rho2).any()
    tot_amb = ((th[:, 0] < rho2) & (th[:, 1] >= rho2)).any()
    if tot_sure:
        return {"kind": "const", "value": detection.PD_JAMMED}
    in1_sure = (th[:, 0] >= rho2) & (th[:, 1] < rho1)
    in1_amb = ~in1_sure & (th[:, 0] < rho1) & (th[:, 1] >= rho2)
    amb = bool(tot_amb or in1_amb.any())
    cand = th[:, 0] < rho1
    if amb and _clip_ok(box, cand, bool(tot_amb)):
        return [int(j) for j in np.flatnonzero(cand)], in1_sure, True
    weak_open = box.weak_base and bool(cand.any())
    if weak_open and box.lipschitz and not box.new_law:  # (4.34) with a constant base below 0.02
        if tot_amb:
            return box.relaxed("rho threshold")
        if amb:  # not surely in J1: P_d ≤ (4.34) at the smallest θ a jammer may reach, θ ≥ ρ2
            r1, r2 = np.rad2deg(rho1), np.rad2deg(rho2)
            thmin = float(np.rad2deg(th[cand, 0].min()))
            fr = min(max((r1 - thmin) / (r1 - r2), 0.0), 1.0)
            base = float(box.base_c)
            hi = base + (detection.PD_JAMMED - base) * fr  # ≥ base, the not-corrupted and (4.35) values
            return {"kind": "relaxed", "hi": min(hi * (1 + 1e-12) + 1e-15, box.relaxed_hi), "why": "rho threshold"}
        weak_open = False  # every jammer surely in J1 or surely out: the decided forms below
    if weak_open:  # the decided forms assume a base ≥ 0.02
        if mixed_ok:
            return box.mixed(th, fov_amb=False, why="base below the jammed P_d")
        return box.relaxed("base below the jammed P_d")
    if amb:
        if mixed_ok:
            return box.mixed(th, fov_amb=False, why="rho threshold")
        return box.relaxed("rho threshold")
    return [int(j) for j in np.flatnonzero(in1_sure)], in1_sure, False


def _clip_ok(box: _NodeBox, cand: np.ndarray, tot_amb: bool) -> bool:
    """Whether P_d over the set is the clipped (4.34) f2 = base − (base − 0.02)·clip((6 − min_{j∈cand} θ_j)/4,
    0, 1) — a Lipschitz function of θ across both thresholds, valid for whatever subset of the candidates
    (θ_j < ρ1 possible) is corrupted, and at total corruption (f2 = 0.02) — or, when (4.35) surely applies
    (anti-jamming, every candidate's θ(x_j, s, x̂_j) the same and < ρ2; no total corruption possible),
    min(f2 + c, base).  Only with the ``lipschitz`` forms, the pd_model law and a constant base."""
    if not (box.lipschitz and not box.new_law and box.base_c is not None and cand.any()):
        return False
    tj = box.tj[cand]
    if not box.aj or (tj >= detection.RHO2).all():
        return True  # (4.35) never applies: f2 throughout
    return (not tot_amb) and bool((tj < detection.RHO2).all()) and np.ptp(tj) == 0


def _anti_jamming_case(box: _NodeBox, th: np.ndarray, J1: list[int]) -> dict | tuple[bool, float]:
    """Whether (4.35)'s increase applies (``good``) and max θ(x_j, s, x̂_j) over J1, or a relaxed node."""
    rho1, rho2 = detection.RHO1, detection.RHO2
    tj, aj_h = box.tj, box.aj
    if J1:
        tjm = float(tj[J1].max())
        return bool(aj_h and tjm < rho2), tjm
    if not box.new_law:  # detection.pd_model: not corrupted → P_d = f1 (no anti-jamming increase)
        return False, 0.0
    J = th.shape[0]
    cand = np.flatnonzero(th[:, 0] <= th[:, 1].min()) if J else np.array([], int)
    kap_pl = getattr(predictive, "PLAUSIBLE_SIGMAS", None)  # plausibility test of predictive.irf_pd, if any
    goods = []
    for j in cand:
        g = bool(aj_h and tj[j] < rho2)
        if g and kap_pl is not None:
            thr = rho1 + kap_pl * float(box.prob.jammer_angle_error[box.s, j, box.h])
            if th[j, 1] < thr:
                pass
            elif th[j, 0] >= thr:
                g = False
            else:
                return box.relaxed("plausibility threshold")
        goods.append(g)
    if not any(goods):
        return False, 0.0
    if all(goods) and np.ptp(tj[cand]) == 0:
        return True, float(tj[cand[0]])
    return box.relaxed("nearest jammer")


def _formula_node(box: _NodeBox, th: np.ndarray, J1: list[int], good: bool, tjm: float, clip: bool = False) -> dict:
    """The decided form ("formula", or "const" when P_d is a constant): the pieces of (4.33)–(4.35) and the
    rigorous interval [lo, hi] of P_d."""
    rho1, rho2 = detection.RHO1, detection.RHO2
    eps, base_c, new_law = box.prob.epsilon, box.base_c, box.new_law
    zlo_, zhi_ = _lin_zone(eps)
    if box.f1lo == box.f1hi:
        f1kind = "const"
    elif box.Dlo >= zlo_ and box.Dhi <= zhi_:
        f1kind = "lin"
    else:
        f1kind = "amb"
    needs_f1 = base_c is None or (good and new_law)
    if needs_f1 and f1kind == "amb":
        return box.relaxed("range law piece")
    r1, r2 = np.rad2deg(rho1), np.rad2deg(rho2)

    def f2_of(base, thmin):  # (4.34) (clipped to [0, 1]: the candidates' form, ``_clip_ok``)
        fr = 0.0 if thmin is None else (r1 - np.rad2deg(thmin)) / (r1 - r2)
        if clip:
            fr = min(max(fr, 0.0), 1.0)
        return base - (base - detection.PD_JAMMED) * fr

    thlo = float(th[J1, 0].min()) if J1 else None
    thhi = float(th[J1, 1].min()) if J1 else None
    # (4.34) decreases in the base's excess over 0.02 times the fraction: its extremes sit at the ends (a base
    # below 0.02 reverses the order in θ, hence min / max)
    f2a, f2b = f2_of(box.blo, thlo), f2_of(box.bhi, thhi)
    f2lo, f2hi = min(f2a, f2b), max(f2a, f2b)
    # cap of (4.35): the range law f1 (predictive.irf_pd) or the base itself (detection.pd_model, f1 := M_c/N_c)
    cap_lo, cap_hi = (box.f1lo, box.f1hi) if new_law else (box.blo, box.bhi)
    node = {"kind": "formula", "base": base_c, "f1kind": f1kind, "f1const": box.f1lo, "J1": J1, "good": good,
            "th": th, "Dlo": box.Dlo, "Dhi": box.Dhi, "cap": "f1" if new_law else "base", "clip": clip}
    if not good:
        node.update(case="f2", lo=f2lo, hi=f2hi)
    else:
        c = 0.5 - 0.2 * np.rad2deg(tjm)  # (4.35)
        node["c"] = c
        if not new_law and base_c is not None and c >= 0 and base_c <= f2lo:
            # cap = the constant base ≤ f2 (always so for a base below 0.02): min(f2 + c, base) = base
            return {"kind": "const", "value": float(base_c)}
        if cap_hi <= f2lo:
            node.update(case="f2", lo=f2lo, hi=f2hi)
        elif cap_lo >= f2hi:
            node.update(case="min", lo=min(f2lo + c, cap_lo), hi=min(f2hi + c, cap_hi))
        else:
            node.update(case="binary", lo=f2lo, hi=min(f2hi + c, max(f2hi, cap_hi)))
    if node["hi"] - node["lo"] <= 1e-15 and (J1 == [] and (base_c is not None or f1kind == "const")):
        return {"kind": "const", "value": float(node["lo"])}
    return node


def _decide(box: _NodeBox, th: np.ndarray, mixed_ok: bool) -> dict:
    """The node of the plain law (θ from the jammer estimates) over LOS intervals ``th``."""
    state = _jamming_branch(box, th, mixed_ok)
    if isinstance(state, dict):
        return state
    J1, _, clip = state
    case = _anti_jamming_case(box, th, J1)
    if isinstance(case, dict):
        return case
    return _formula_node(box, th, J1, *case, clip=clip)


def _expected_node(box: _NodeBox, th: np.ndarray) -> dict:
    """The sigma-point P_d (``predictive.los_sigma_points``): each point's branches decided over its
    transformed θ interval, in the binary form where a point straddles a ρ threshold (and for every point
    when the FOV is undecided: one FOV switch for the node).  The node ("expected") is then exact; otherwise
    it is relaxed to the mean of the parts' upper bounds (valid: each part is at most its bound)."""
    prob, s, h = box.prob, box.s, box.h
    e = np.asarray(prob.jammer_angle_error[s, :, h], float)
    mixed_ok = box.mixed_ok
    if not (box.fov_in or mixed_ok):
        return box.relaxed("fov")
    parts = []
    for name, w in SIGMA_POINTS:
        th_i = _sigma_interval(th, e, name)
        nd = _decide(box, th_i, mixed_ok) if box.fov_in else box.mixed(th_i)
        parts.append((name, w, dict(nd, fov_amb=False) if nd["kind"] == "mixed" else nd))
    if all(nd["kind"] in ("const", "formula", "mixed") for _, _, nd in parts):
        lo = 0.0 if not box.fov_in else sum(w * _bounds(nd)[0] for _, w, nd in parts)
        hi = sum(w * _bounds(nd)[1] for _, w, nd in parts)
        return {"kind": "expected", "parts": parts, "th": th, "e": e, "lo": lo, "hi": hi, "fov_amb": not box.fov_in,
                "Dhi": box.Dhi, "adz_hi": box.adz_hi}
    hi = sum(w * (nd["value"] if nd["kind"] == "const" else nd.get("hi", box.relaxed_hi)) for _, w, nd in parts)
    return {"kind": "relaxed", "hi": min(hi, box.relaxed_hi), "why": "jammer LOS uncertainty"}


def pd_node(prob: StepProblem, reach: Reach, s: int, q: int, h: int, aj_h: bool, theta_jj: np.ndarray,
            lipschitz: bool = False) -> dict:
    """Decide the branches of P_d for UAV s, target q, step h over the reachable set (module doc).

    Returns a dict with ``kind``: "zero" (target surely outside the FOV: P_d = 0), "const" (``value``),
    "expected" (sigma-point P_d, every part decided: ``parts`` [(name, weight, node)], geometric ``th``,
    spreads ``e``, ``lo``/``hi``), "formula" (every branch decided; the pieces ``base``, ``f1kind``, ``J1``,
    ``good``, ``c``, ``case`` and the rigorous interval ``lo``/``hi`` of P_d), "mixed" (binary form; ``th``,
    ``tj``, ``hi``, ``fov_amb``) or "relaxed" (``hi``: rigorous upper bound of P_d; ``why``).

    ``lipschitz``: with a base M_c/N_c below 0.02 (``detection.pd_model`` law), decide the jamming branches
    as for any base — (4.34) is then base + (0.02 − base)·(6 − min θ)/4, increasing towards 0.02, and (4.35)
    min(f2 + c, base) = base — instead of the "mixed" form (the SCIP model's ``_pd_weak_var``); where a
    jammer's LOS interval straddles ρ1 the node is "relaxed" to (4.34) at the smallest θ it may reach
    (``solve.ecm_bnb``); where the FOV is undecided, the node is "relaxed" to the upper bound of the in-FOV node
    (P_d is 0 outside; "zero" when that is 0, e.g. a base 0 with no corruption possible)."""
    box = _node_box(prob, reach, s, q, h, aj_h, theta_jj)
    box.lipschitz = bool(lipschitz)
    if box.fov_out:
        return {"kind": "zero"}
    if box.R3 >= box.Da:
        return box.relaxed("fov")
    th = _los_intervals(box)
    if isinstance(th, dict):
        return th
    if box.lipschitz and not box.fov_in:  # P_d is 0 outside the FOV: the in-FOV node's upper bound holds
        inside = replace(box, fov_in=True)
        nd = _decide(inside, th, inside.mixed_ok) if not (prob.expected_pd and prob.jammer_pred.shape[0]) else \
            _expected_node(inside, th)
        hi = 0.0 if nd["kind"] == "zero" else float(nd["value"] if nd["kind"] == "const" else nd["hi"])
        if hi <= 0.0:
            return {"kind": "zero"}
        return {"kind": "relaxed", "hi": min(hi, box.relaxed_hi), "why": "fov"}
    if not (prob.expected_pd and prob.jammer_pred.shape[0]):
        return _decide(box, th, box.mixed_ok)
    return _expected_node(box, th)
