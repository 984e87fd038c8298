"""SCIP cross-check of the per-step JPPS decision (3.38)/(3.43): the mixed-integer form, spatial B&B.

Decision-maker protocol ``decide(problem, rng) -> StepResult`` like ``solve.sat_exact.solve_exact``,
whose root bound (``box_upper_bounds``) supplies the big-M bounds of the scan terms.
"""

from __future__ import annotations

import time

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.result import Status, StepResult, relative_gap
from airsurv_opt.solve.sat_exact import cylinders, point_ranges, trace_upper_bound
from airsurv_opt.solve.taylor import cosc_series, sinc_series


def solve_scip(problem: SatStepProblem, rng: np.random.Generator | None = None, *, time_limit: float = 60.0,
               gap: float = 1e-6, model_out: dict | None = None) -> StepResult:
    """The mixed-integer form of (3.38)/(3.43) solved by SCIP (PySCIPOpt, spatial branch-and-bound).

    Binary α_{g,τ}, β_{g,t} with (3.30)–(3.31) per group; continuous κ_i (3.21) (ϑ = atan(κV/(gT)))
    and ψ_i; positions (3.22) with sin κ/κ, (1 − cos κ)/κ as their Taylor polynomials (module
    ``solve.taylor``; error < 1e-13 on the bank range); trace variables tr ≤ Q(P_d(d)) tr(Hᵀ Σ⁻¹ H)
    (exact at an optimum: the objective increases with every trace); scan terms y ≤ w δ Σ tr and
    y ≤ ȳ α (ȳ the root bound of ``box_upper_bounds``'s cylinders); violations v ≥ 0 for (3.39)–(3.42).
    ``bound`` = SCIP's dual bound, ``objective`` = the evaluator's 𝓕 at SCIP's incumbent; ``stats`` holds
    SCIP's status and its own objective value.  Status: ``OPTIMAL`` when SCIP reports "optimal" and its
    bound is within ``gap`` of the evaluator's 𝓕, ``TIME_LIMIT`` on SCIP's time limit, else ``FEASIBLE``.
    Numerics: SCIP's feasibility tolerance (relative, 1e-6) on the penalty couplings lets a
    position violate a constraint of (3.15)–(3.19) by ~1e-6·|rhs| m unpenalized; the evaluator
    then charges 𝒰 times that.  SCIP's numbers are therefore compared with ours on steps whose
    optimum does not sit on a penalty boundary (``sample_problem(p_near=0)``).
    ``model_out`` (a dict), if given, receives the solved SCIP model under "model" (inspection).
    ``rng`` is unused.
    """
    import pyscipopt as scip

    t0 = time.perf_counter()
    so.check_problem(problem)
    p = problem.params
    if p.s1.clutter_density or p.s2.clutter_density:
        raise ParameterError("solve_scip: clutter_density must be 0 (IRM Q = P_d)")
    ns, nc, nd, ng = so.n_uavs(problem), so.n_cubes(problem), so.n_targets(problem), len(problem.groups)
    th, ps = so.max_angles(p)
    vt = p.speed_m_s * p.dt_s
    kmax = p.g_m_s2 * p.dt_s * np.tan(th) / p.speed_m_s
    full_lo = np.concatenate([np.full(ns, -th), np.full(ns, -ps)])[None]
    cyl = cylinders(problem, full_lo, -full_lo)
    xy, r_h, z_lo, z_hi = cyl
    m = scip.Model("sat_step")
    m.hideOutput()
    m.setParam("limits/time", float(time_limit))
    m.setParam("limits/gap", float(gap))
    kap = [m.addVar(f"kappa{i}", lb=-kmax, ub=kmax) for i in range(ns)]
    psi = [m.addVar(f"psi{i}", lb=-ps, ub=ps) for i in range(ns)]
    pos0, head0 = np.asarray(problem.uav_pos, dtype=float), np.asarray(problem.uav_heading, dtype=float)
    S = []
    for i in range(ns):
        cx, sx = np.cos(head0[i]), np.sin(head0[i])
        x = m.addVar(f"x{i}", lb=xy[0, i, 0] - r_h[0, i] - 1, ub=xy[0, i, 0] + r_h[0, i] + 1)
        y = m.addVar(f"y{i}", lb=xy[0, i, 1] - r_h[0, i] - 1, ub=xy[0, i, 1] + r_h[0, i] + 1)
        z = m.addVar(f"z{i}", lb=z_lo[0, i] - 1e-6, ub=z_hi[0, i] + 1e-6)
        cp = m.addVar(f"cpsi{i}", lb=np.cos(ps) - 1e-9, ub=1.0)
        m.addCons(cp == scip.cos(psi[i]))
        s1, c1 = sinc_series(kap[i]), cosc_series(kap[i])
        m.addCons(x == pos0[i, 0] + vt * cp * (cx * s1 - sx * c1))  # (3.22)
        m.addCons(y == pos0[i, 1] + vt * cp * (sx * s1 + cx * c1))  # (3.22)
        m.addCons(z == pos0[i, 2] + vt * scip.sin(psi[i]))  # (3.22)
        S.append((x, y, z))

    def trace_var(i, pt, sm, name, ub):
        rl, rh, zl, zh = (a[0, i, 0] for a in point_ranges(cyl, np.asarray(pt)[None]))
        rho2 = m.addVar(f"rho2_{name}", lb=rl**2, ub=rh**2)
        d2 = m.addVar(f"d2_{name}", lb=rl**2 + zl**2, ub=rh**2 + zh**2)
        x, y, z = S[i]
        m.addCons(rho2 == (pt[0] - x) ** 2 + (pt[1] - y) ** 2)
        m.addCons(d2 == rho2 + (pt[2] - z) ** 2)
        tr = m.addVar(f"tr_{name}", lb=0.0, ub=ub)
        inner = 1.0 / (sm.sigma_angle_rad**2) * (1.0 / rho2) + 1.0 / (sm.sigma_angle_rad**2) * (1.0 / d2)
        if sm.kind == "radar":
            inner = inner + 1.0 / sm.sigma_range_m**2
        pd_den = 1 + scip.exp((scip.sqrt(d2) - sm.pd_r50_m) / sm.pd_width_m)
        m.addCons(tr * pd_den <= sm.pd_max * inner)  # (3.25)–(3.27)
        return tr

    cen = np.asarray(problem.centroid_pred, dtype=float).reshape(3)
    ub_c = trace_upper_bound(*point_ranges(cyl, cen[None]), p.s1)[0, :, 0]
    obj = problem.weights[0] * scip.quicksum(trace_var(i, cen, p.s1, f"o{i}", float(ub_c[i])) for i in range(ns))  # (3.34)
    alpha, beta = {}, {}
    if problem.scanning:
        pts = np.concatenate([np.asarray(problem.cube_centers_pred, dtype=float).reshape(-1, 3), so._targets(problem)])
        imp = np.concatenate([problem.weights[1] * np.asarray(problem.cube_importance, dtype=float),
                              problem.weights[2] * np.asarray(problem.target_importance, dtype=float).reshape(-1)])
        trub = trace_upper_bound(*point_ranges(cyl, pts), p.s2)[0]  # (Ns, P)
        trs = {(i, q): trace_var(i, pts[q], p.s2, f"{i}_{q}", float(trub[i, q]))
               for i in range(ns) for q in range(nc + nd) if imp[q] > 0}
        for g, members in enumerate(problem.groups):
            bits = []
            for q in range(nc + nd):
                a = m.addVar(f"a{g}_{q}", vtype="B")  # (3.28)–(3.29), shared by the group (3.31)
                bits.append(a)
                (alpha if q < nc else beta)[(g, q if q < nc else q - nc)] = a
                if imp[q] > 0:
                    ybar = float(imp[q] * trub[list(members), q].sum())
                    yv = m.addVar(f"y{g}_{q}", lb=0.0, ub=ybar)
                    m.addCons(yv <= imp[q] * scip.quicksum(trs[(i, q)] for i in members))  # (3.35)–(3.36)
                    m.addCons(yv <= ybar * a)
                    obj = obj + yv
            m.addCons(scip.quicksum(bits) == so.scan_count(problem))  # (3.30)
    # penalties: w ≥ 0 in objective units, w ≥ 𝒰·violation (so SCIP's bound tolerance on w is
    # in objective units, not multiplied by 𝒰)
    u, b = p.penalty_u, p.b
    pen = 0
    for i in range(ns):
        x, y, z = S[i]
        if b[0]:
            w = m.addVar(f"w1_{i}", lb=0.0)
            m.addCons(w >= u * (p.h_min_m - z))
            m.addCons(w >= u * (z - p.h_max_m))
            pen = pen - w  # (3.39) (at most one side is violated)
        if b[1]:
            w = m.addVar(f"w2_{i}", lb=0.0)
            dist_c = scip.sqrt((x - cen[0]) ** 2 + (y - cen[1]) ** 2 + (z - cen[2]) ** 2)
            m.addCons(w / u + dist_c >= p.d_centroid_min_m)
            pen = pen - w  # (3.40)
        for j in range(i + 1, ns):
            xj, yj, zj = S[j]
            dist = scip.sqrt((x - xj) ** 2 + (y - yj) ** 2 + (z - zj) ** 2)
            if b[2]:
                w = m.addVar(f"w3_{i}_{j}", lb=0.0)
                m.addCons(w / u + dist >= p.d_ss_min_m)
                pen = pen - 2 * w  # (3.41): ordered pairs i≠j
            if b[3] and np.isfinite(p.d_ss_max_m):
                w = m.addVar(f"w4_{i}_{j}", lb=0.0)
                m.addCons(w / u >= dist - p.d_ss_max_m)
                pen = pen - 2 * w  # (3.42)
    tvar = m.addVar("F", lb=-1e12, ub=1e12)
    m.addCons(tvar <= obj + pen)
    m.setObjective(tvar, "maximize")
    m.optimize()
    if model_out is not None:
        model_out["model"] = m
    status = m.getStatus()
    if m.getNSols() == 0:
        raise ParameterError(f"solve_scip: no incumbent within {time_limit} s (status {status})")
    sol = m.getBestSol()
    kv = np.array([m.getSolVal(sol, k) for k in kap])
    bank = np.clip(np.arctan(kv * p.speed_m_s / (p.g_m_s2 * p.dt_s)), -th, th)
    fpa = np.clip(np.array([m.getSolVal(sol, q) for q in psi]), -ps, ps)
    cubes = tuple(tuple(q for q in range(nc) if m.getSolVal(sol, alpha[(g, q)]) > 0.5) for g in range(ng)) \
        if problem.scanning else tuple(() for _ in range(ng))
    targets = tuple(tuple(t for t in range(nd) if m.getSolVal(sol, beta[(g, t)]) > 0.5) for g in range(ng)) \
        if problem.scanning else tuple(() for _ in range(ng))
    dec = SatDecision(bank=bank, fpa=fpa, scan_cubes=cubes, scan_targets=targets)
    obj, bound = so.evaluate(problem, dec), float(m.getDualbound())
    return StepResult(status=_scip_status(status, obj, bound, gap), decision=dec, objective=obj, bound=bound,
                      time_s=time.perf_counter() - t0, nodes=int(m.getNNodes()), message=f"SCIP status {status}",
                      stats={"scip_status": status, "scip_objective": float(m.getObjVal())})


def _scip_status(scip_status: str, objective: float, bound: float, gap: float) -> Status:
    """SCIP's verdict as a :class:`Status`; "optimal" needs its bound within ``gap`` of the evaluator's 𝓕."""
    if scip_status == "optimal":
        g = relative_gap(objective, bound)
        if g is not None and g <= max(gap, 1e-9) * (1 + 1e-9):
            return Status.OPTIMAL
        return Status.FEASIBLE
    if scip_status == "timelimit":
        return Status.TIME_LIMIT
    return Status.FEASIBLE
