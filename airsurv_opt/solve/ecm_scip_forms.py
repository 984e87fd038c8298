"""The P_d forms, the IRF, the Fisher information and the penalties of the SCIP model of (4.30).

Per ``solve.ecm_reach.pd_node`` kind (geometry in km):

* **"formula"** (every branch decided): P_d exactly, in ``≤`` form — the LOS angle θ by
  cos θ·|a||b| = a·b (θ ∈ [0, π]), (4.34) with θ_min ≤ θ_j, (4.35)'s max(f2, min(f2 + c, f1)) =
  min(f2 + c, max(f2, f1)) as ``pd ≤ f2 + c``, ``pd ≤ max(f2, f1)`` (one binary when the sign of
  f1 − f2 is not decided).  These are exact at the optimum because the objective is nonincreasing
  in P_d (``solve.ecm_scip``).
* **"mixed"**: the ``detection.pd_model`` law with a constant M_c/N_c base, exact with binaries — per
  jammer "θ < ρ2" / "ρ2 ≤ θ < ρ1" forced by θ, the anti-jamming switch, the FOV switch forced by range,
  |Δz| ≤ sin 80° D and cos(bearing) ≥ cos 60° (``_pd_mixed_var``, ``_fov_switch``); for a base below
  0.02 the binaries are forced the other way (``_pd_weak_var``).
* **"expected"**: Σ_i w_i P_d(θ'_i) over the sigma points θ' = θ + e, |θ − e|, √(θ² + e²) per jammer
  (``predictive.los_sigma_points``): one geometric θ per jammer, θ' as variables tied to it (|θ − e|
  with one binary when θ's interval straddles e), each part as above.
* **"const"/"relaxed"**: a constant (the rigorous upper bound of a relaxed node).
* **IRF r(P_d): exact** — the piecewise-linear interpolant of ``estimation.irf`` at the instance's
  clutter density, by an SOS2 over the knots inside the node's P_d interval (``_irf_of``).
* **FIM (3.5b)/(3.11b) in (4.18): exact** polynomial form with 1/ρ², 1/d² as auxiliary variables, in
  scaled units Ĩ = σ_r² I (``fim_entries``).
* **Penalties (4.23)–(4.29): exact** epigraph form v ≥ 0, v ≥ violation (the objective increases with
  v), for every term the reachable set does not rule out (``penalties``).

Distances are variables with D² = ‖·‖², not ``scip.sqrt`` expressions (on nearly fixed boxes SCIP 9 /
PySCIPOpt 6 can return wrong "optimal" values with those), and products are taken of difference variables
(``_diff``).
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.estimation import detection, irf, measurement
from airsurv_opt.evaluation.ecm import StepProblem
from airsurv_opt.solve.ecm_reach import Reach

if TYPE_CHECKING:
    import pyscipopt

KM = 1000.0  # the model's length unit (m)
_WIDEN = 1e-7  # widening of interval bounds handed to SCIP as variable bounds


def irf_knots(prob: StepProblem, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the piecewise-linear IRF r(P_d) (4.18) on [lo, hi] and its values there."""
    R = measurement.noise_cov("radar")
    lam = float(irf.whitened_density(prob.clutter_density, R))
    g = irf.PD_GRID
    inner = g[(g > lo) & (g < hi)]
    x = np.concatenate([[lo], inner, [hi]]) if hi > lo else np.array([lo])
    return x, irf.irf(x, np.full(x.shape, lam), 3)


def _diff(m, tag, a, b):
    """Variables a − b (3-vectors of constants or variables, km): products are then taken of these small
    differences, not expanded in the large absolute coordinates (cancellation in SCIP's presolve)."""
    out = []
    for i, (ai, bi) in enumerate(zip(a, b)):
        v = m.addVar(f"e{i}_{tag}", lb=None, ub=None)
        m.addCons(v == (float(ai) if isinstance(ai, (float, int, np.floating)) else ai) - bi)
        out.append(v)
    return out


def pd_formula(m: pyscipopt.Model, scip: ModuleType, prob: StepProblem, node: dict,
               geo: tuple[pyscipopt.Variable, ...], Xs: tuple[pyscipopt.Variable, ...], jpos_h: np.ndarray,
               s: int, q: int, h: int) -> pyscipopt.Variable:
    """P_d of a fully decided node (module doc) and r = IRF(P_d) by SOS2; returns the r variable."""
    tag = f"{s}{q}{h}"

    def theta_of(j, lo, hi):  # θ(x_q, s, x_j) itself
        return _theta_var(m, scip, f"{tag}_{j}", lo, hi, jpos_h[j], Xs, geo)

    pd, lo, hi = _pd_var(m, prob, node, geo, theta_of, tag)
    return _irf_of(m, scip, prob, pd, lo, hi, tag)


def pd_expected(m: pyscipopt.Model, scip: ModuleType, prob: StepProblem, node: dict,
                geo: tuple[pyscipopt.Variable, ...], Xs: tuple[pyscipopt.Variable, ...], chi_after: pyscipopt.Expr,
                jpos_h: np.ndarray, s: int, q: int, h: int) -> pyscipopt.Variable:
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
            return _sigma_theta(m, name, f"{tag}_{j}", lo, hi, geo_theta(j), float(e[j]), th_geo[j])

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


def _sigma_theta(m, name: str, tag: str, lo: float, hi: float, th, ej: float, th_geo_j):
    """The sigma point ``name`` of θ (a variable over the geometric interval ``th_geo_j``) with spread ``ej``
    (``predictive.los_sigma_points``): θ + e, √(θ² + e²), or |θ − e| (with one binary when θ's interval
    straddles e), as a variable bounded by [lo, hi]."""
    v = m.addVar(f"th{name}_{tag}", lb=max(lo - 1e-9, 0.0), ub=hi + 1e-9)
    if name == "plus":
        m.addCons(v == th + ej)
    elif name == "sq":
        m.addCons(v * v == th * th + ej * ej)
    elif th_geo_j[0] >= ej:
        m.addCons(v == th - ej)
    elif th_geo_j[1] <= ej:
        m.addCons(v == ej - th)
    else:  # |θ − e| = t⁺ + t⁻, θ − e = t⁺ − t⁻, one of them zero
        big = float(np.pi)
        tp, tm = m.addVar(f"tp_{tag}", lb=0.0, ub=big), m.addVar(f"tm_{tag}", lb=0.0, ub=big)
        b = m.addVar(f"bs_{tag}", vtype="B")
        m.addCons(th - ej == tp - tm)
        m.addCons(tp <= big * b)
        m.addCons(tm <= big * (1 - b))
        m.addCons(v == tp + tm)
    return v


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
    xk, vk = irf_knots(prob, lo, hi)
    r = m.addVar(f"r_{tag}", lb=float(vk.min()) - 1e-12, ub=float(vk.max()) + 1e-12)
    if len(xk) <= 2:
        if len(xk) == 1 or xk[1] == xk[0]:
            m.addCons(r == float(vk[0]))
        else:
            sl = (vk[1] - vk[0]) / (xk[1] - xk[0])
            m.addCons(r == float(vk[0]) + float(sl) * (pd - float(xk[0])))
    else:
        lam = [m.addVar(f"lam_{tag}_{i}", lb=0.0, ub=1.0) for i in range(len(xk))]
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


def pd_mixed(m: pyscipopt.Model, scip: ModuleType, prob: StepProblem, node: dict,
             geo: tuple[pyscipopt.Variable, ...], Xs: tuple[pyscipopt.Variable, ...], chi_after: pyscipopt.Expr,
             jpos_h: np.ndarray, s: int, q: int, h: int) -> pyscipopt.Variable:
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


def _altitude_terms(m, prob: StepProblem, rs: Reach, s: int, h: int, z) -> list:
    """(4.23) of UAV s at step h: [(w1, v)] for the altitude violations the reachable set allows."""
    w, a, lim = prob.w, prob.alpha, prob.limits
    terms = []
    if rs.zhi[s, h] > a[0] * lim["h_max"]:
        v = m.addVar(f"p1a_{s}{h}", lb=0.0)
        m.addCons(v >= KM * z - a[0] * lim["h_max"])
        terms.append((w[0], v))
    if rs.zlo[s, h] < a[1] * lim["h_min"]:
        v = m.addVar(f"p1b_{s}{h}", lb=0.0)
        m.addCons(v >= a[1] * lim["h_min"] - KM * z)
        terms.append((w[0], v))
    return terms


def _keep_out_terms(m, prob: StepProblem, rs: Reach, s: int, h: int, xyz, tpos, jpos) -> list:
    """(4.24) and (4.25) of UAV s at step h (targets, then jammers): [(w, v)] for the distances the reachable
    set does not rule out."""
    w, a, lim = prob.w, prob.alpha, prob.limits
    c3, R3 = rs.c3(s, h), rs.R3(s, h)
    terms = []
    for pts, wi, ai, dlim, tag in ((tpos[:, h], w[1], a[2], lim["d_target"], "q"),
                                   (jpos[:, h], w[2], a[3], lim["d_jammer"], "j")):
        for i, pt in enumerate(pts):
            dc = float(np.linalg.norm(pt * KM - c3))
            if dc - R3 < ai * dlim:
                v = m.addVar(f"p_{tag}{s}{h}{i}", lb=0.0)
                ex, ey, ez = _diff(m, f"p{tag}{s}{h}{i}", pt, xyz)
                dist = m.addVar(f"Dp_{tag}{s}{h}{i}", lb=max(dc - R3, 0.0) / KM - 1e-6, ub=(dc + R3) / KM + 1e-6)
                m.addCons(dist * dist == ex * ex + ey * ey + ez * ez)
                m.addCons(v >= ai * dlim - KM * dist)
                terms.append((wi, v))
    return terms


def _separation_terms(m, prob: StepProblem, rs: Reach, s: int, s2: int, h: int, X) -> list:
    """(4.26) and (4.27) of the UAV pair s < s2 at step h (counted twice: ordered pairs s ≠ s2)."""
    w, a, lim = prob.w, prob.alpha, prob.limits
    c3, R3 = rs.c3(s, h), rs.R3(s, h)
    dc = np.linalg.norm(c3 - rs.c3(s2, h))
    rr = R3 + rs.R3(s2, h)
    ex, ey, ez = _diff(m, f"ss{s}{s2}{h}", X[s2][h], X[s][h])
    dist = m.addVar(f"Dss_{s}{s2}{h}", lb=max(dc - rr, 0.0) / KM - 1e-6, ub=(dc + rr) / KM + 1e-6)
    m.addCons(dist * dist == ex * ex + ey * ey + ez * ez)
    terms = []
    if dc - rr < a[4] * lim["d_uav_min"]:
        v = m.addVar(f"p4_{s}{s2}{h}", lb=0.0)
        m.addCons(v >= a[4] * lim["d_uav_min"] - KM * dist)
        terms.append((2 * w[3], v))  # (4.26)
    if dc + rr > a[5] * lim["d_uav_max"]:
        v = m.addVar(f"p5_{s}{s2}{h}", lb=0.0)
        m.addCons(v >= KM * dist - a[5] * lim["d_uav_max"])
        terms.append((2 * w[4], v))  # (4.27)
    return terms


def penalties(m: pyscipopt.Model, prob: StepProblem, rs: Reach, X: list[list[tuple[pyscipopt.Variable, ...]]],
              tpos: np.ndarray, jpos: np.ndarray, sigma: float) -> pyscipopt.Expr | float:
    """A_kᵀ P_k of (4.23)–(4.29) in epigraph form, /σ; terms the reachable sets rule out are omitted (exactly 0).
    ``X[s][h]``: the waypoint variables (km); ``tpos``, ``jpos``: predicted targets / jammers (km)."""
    S, H = prob.S, prob.H
    total = 0
    for h in range(H):
        Ph = 0
        for s in range(S):
            terms = _altitude_terms(m, prob, rs, s, h, X[s][h][2])
            terms += _keep_out_terms(m, prob, rs, s, h, X[s][h], tpos, jpos)
            for s2 in range(s + 1, S):
                terms += _separation_terms(m, prob, rs, s, s2, h, X)
            for wi, v in terms:
                Ph = Ph + wi * v  # (4.28)
        total = total + float(prob.decay[h]) / sigma * Ph  # (4.29)
    return total


def fim_entries(m: pyscipopt.Model, geo: tuple[pyscipopt.Variable, ...], tag: str, ka: float,
                kb: float) -> list[pyscipopt.Variable]:
    """The six entries (xx, xy, xz, yy, yz, zz) of the position FIM (3.5b)/(3.11b) of one radar measurement,
    × σ_r², km, as variables: 1/ρ² and 1/d² are auxiliary variables (ρ: horizontal, d: 3D distance).
    ``ka`` = σ_r²/σ_θ², ``kb`` = σ_r²/σ_φ² (km)."""
    dx, dy, dz, rho2, d2, _ = geo
    ir = m.addVar(f"ir_{tag}", lb=0.0)
    idd = m.addVar(f"id_{tag}", lb=0.0)
    m.addCons(ir * rho2 == 1)
    m.addCons(idd * d2 == 1)
    A = m.addVar(f"A_{tag}", lb=0.0)
    Bq = m.addVar(f"B_{tag}", lb=0.0)
    m.addCons(A == ka * ir * ir)
    m.addCons(Bq == kb * ir * idd * idd)
    C2 = m.addVar(f"C_{tag}", lb=0.0)
    m.addCons(C2 == kb * idd * idd)
    ent = [A * dy * dy + Bq * dx * dx * dz * dz + idd * dx * dx,
           -A * dx * dy + Bq * dx * dy * dz * dz + idd * dx * dy,
           -C2 * dx * dz + idd * dx * dz,
           A * dx * dx + Bq * dy * dy * dz * dz + idd * dy * dy,
           -C2 * dy * dz + idd * dy * dz,
           C2 * rho2 + idd * dz * dz]  # (3.5b)/(3.11b) × σ_r², km
    out = []
    for e in range(6):
        fe = m.addVar(f"F{e}_{tag}", lb=None, ub=None)
        m.addCons(fe == ent[e])
        out.append(fe)
    return out
