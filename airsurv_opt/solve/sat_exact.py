"""Certified per-step decision for JPPS (3.38)/(3.43): top-M scans + branch-and-bound over the angles.

``solve_exact`` follows the decision-maker protocol ``decide(problem, rng) -> StepResult``
(``airsurv_opt.result``; ``decision`` a ``SatDecision``, ``objective`` the evaluator's 𝓕, ``bound``
the certified upper bound); it is deterministic and ignores ``rng``.  The SCIP cross-check of the
same step is ``solve.sat_scip.solve_scip``.

1. **Scans for fixed controls.**  For given (ϑ, ψ) the scan terms α_{g,τ} w_c δ_τ Σ_{i∈g} tr Φ_{iτ}
   and β_{g,t} w_d ρ_t Σ_{i∈g} tr Φ_{it} are nonnegative and (3.30)–(3.31) is one cardinality
   constraint per group (groups are independent), so the best scan set of each group is the
   top-M of its ``scan_value`` terms (``evaluation.sat.best_objective``).  What remains is
   max_u f(u) over the box |ϑ_i| ≤ Θ, |ψ_i| ≤ Ψ (2·Ns continuous angles).

2. **Branch-and-bound over boxes of angles** (vectorized numpy).  For a box B with centre u_c
   and half-widths (h_ϑ, h_ψ) the upper bound is valid because:

   * altitude z_i = z_i(k) + V T sin ψ_i (3.22) is monotone in ψ_i: its interval is exact;
   * horizontal position: ∂s_h/∂ψ = −V T sin ψ · e(κ) with |e| ≤ 1 (e(κ) = chord/κ is the mean
     of unit vectors), and ∂s_h/∂ϑ = V T cos ψ · e'(κ) · dκ/dϑ with |e'(κ)| = |u(κ) − e(κ)|/|κ| ≤ 1/2
     (u(κ) the unit vector at the arc's end; |u(κ) − u(t)| ≤ |κ − t|) and dκ/dϑ = g T sec²ϑ / V
     (3.21).  By the mean-value inequality along the segment from u_c (inside B),
     ‖s_h(u) − s_h(u_c)‖ ≤ r_h = g T² h_ϑ / (2 cos² ϑ_max) + V T sin ψ_max h_ψ,
     ϑ_max, ψ_max the largest |angle| in B.  So every UAV lies in a vertical cylinder of radius
     r_h around s_h(u_c) and height [z_lo, z_hi];
   * for every point p (centroid, cube, target): ρ ∈ [ρ_c − r_h, ρ_c + r_h], |Δz| ∈ [its interval],
     hence d ∈ [d_lo, d_hi]; tr Φ = Q(P_d(d)) [1/(ρ² σ_θ²) + 1/(d² σ_φ²) (+ 1/σ_d²)] is decreasing
     in ρ and d (P_d decreasing in d, the IRM nondecreasing in P_d — checked), so tr Φ ≤ its
     value at (ρ_lo, d_lo).  The top-M sum is monotone in each term, so top-M of the upper
     bounds bounds the scan part;
   * penalties (3.39)–(3.42) are nonincreasing in the violation; they are bounded from the box's
     **position ranges** (altitude interval; largest centroid distance; largest / smallest
     UAV–UAV distance from the cylinders), never from a Lipschitz constant — with 𝒰 = 10⁶ a
     Lipschitz bound would be useless.

   Boxes are scored best-first in batches, bisected along the side whose collapse to its midpoint
   lowers the box bound most (ties: the largest positional effect g T² w_ϑ / (2 cos² ϑ_max) vs
   V T w_ψ), and pruned when their bound is within the gap
   tolerance of the incumbent.  The certified bound is the maximum of the incumbent, the bounds of
   the pruned boxes and those of the boxes still open (time limit).  Incumbents: the exact value
   (top-M scans) at every box centre, plus IPOPT (CasADi ``nlpsol``, bundled) from the best
   centres with the scan set fixed at that centre's top-M (re-scored by the evaluator, whose
   top-M can only be better).  ``gap_tol`` is relative: stop when bound − objective ≤
   gap_tol · max(|objective|, 1e-12).
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.instances.sat_sensors import SensorModel
from airsurv_opt.result import Status, StepResult

_BATCH = 4096  # boxes bisected per iteration


def _check_irm_monotone(sm: SensorModel) -> None:
    if sm.clutter_density == 0.0:
        return
    q = sm.irm(np.linspace(0.0, 1.0, 201))
    if np.any(np.diff(q) < -1e-12):
        raise ParameterError("IRM is not nondecreasing in P_d; the branch-and-bound bound would be invalid")


def trace_upper_bound(rho_lo: np.ndarray, rho_hi: np.ndarray, dz_lo: np.ndarray, dz_hi: np.ndarray,
                      sm: SensorModel) -> np.ndarray:
    """Upper bound of Q(P_d(d)) tr(Hᵀ Σ⁻¹ H) over ρ ∈ [ρ_lo, ρ_hi], |Δz| ∈ [dz_lo, dz_hi]."""
    d2_lo = rho_lo**2 + dz_lo**2
    with np.errstate(divide="ignore"):
        tr = 1.0 / (rho_lo**2 * sm.sigma_angle_rad**2) + 1.0 / (d2_lo * sm.sigma_angle_rad**2)
    if sm.kind == "radar":
        tr = tr + 1.0 / sm.sigma_range_m**2
    return sm.irm(sm.pd(np.sqrt(d2_lo))) * tr


def _abs_interval(lo, hi):
    """[min |x|, max |x|] for x ∈ [lo, hi]."""
    a_lo = np.maximum(0.0, np.maximum(lo, -hi))
    return a_lo, np.maximum(np.abs(lo), np.abs(hi))


def cylinders(problem: SatStepProblem, lo: np.ndarray,
              hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per box and UAV: horizontal centre (N, Ns, 2), radius r_h (N, Ns), altitude interval (module doc)."""
    p = problem.params
    ns = so.n_uavs(problem)
    c = 0.5 * (lo + hi)
    h = 0.5 * (hi - lo)
    s_c = so.next_positions(problem, c[:, :ns], c[:, ns:])  # (N, Ns, 3)
    bmax = np.maximum(np.abs(lo[:, :ns]), np.abs(hi[:, :ns]))
    fmax = np.maximum(np.abs(lo[:, ns:]), np.abs(hi[:, ns:]))
    vt = p.speed_m_s * p.dt_s
    r_h = p.g_m_s2 * p.dt_s**2 * h[:, :ns] / (2.0 * np.cos(bmax) ** 2) + vt * np.sin(fmax) * h[:, ns:]  # (N, Ns)
    z0 = np.asarray(problem.uav_pos, dtype=float)[:, 2]
    z_lo = z0 + vt * np.sin(lo[:, ns:])  # (3.22), exact
    z_hi = z0 + vt * np.sin(hi[:, ns:])
    return s_c[..., :2], r_h, z_lo, z_hi


def point_ranges(cyl: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                 pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ρ and |Δz| intervals (N, Ns, P) between the cylinders and points (P, 3)."""
    xy, r_h, z_lo, z_hi = cyl
    pts = np.asarray(pts, dtype=float).reshape(-1, 3)
    rc = np.linalg.norm(pts[None, None, :, :2] - xy[:, :, None, :], axis=-1)
    rho_lo = np.maximum(rc - r_h[..., None], 0.0)
    rho_hi = rc + r_h[..., None]
    dz_lo, dz_hi = _abs_interval(pts[None, None, :, 2] - z_hi[..., None], pts[None, None, :, 2] - z_lo[..., None])
    return rho_lo, rho_hi, dz_lo, dz_hi


def box_upper_bounds(problem: SatStepProblem, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Valid upper bound of max 𝓕 over each box [lo, hi] (N, 2Ns) of (bank..., fpa...) (module doc)."""
    p = problem.params
    ns = so.n_uavs(problem)
    cyl = cylinders(problem, lo, hi)
    xy, r_h, z_lo, z_hi = cyl

    def ranges_of(pts):
        return point_ranges(cyl, pts)

    cen = np.asarray(problem.centroid_pred, dtype=float).reshape(1, 3)
    rl, rh, zl, zh = ranges_of(cen)
    ub = problem.weights[0] * trace_upper_bound(rl, rh, zl, zh, p.s1)[..., 0].sum(-1)  # w_o G_o (3.34)
    d_cen_hi = np.sqrt(rh[..., 0] ** 2 + zh[..., 0] ** 2)
    if problem.scanning:
        pts = np.concatenate([np.asarray(problem.cube_centers_pred, dtype=float).reshape(-1, 3), so._targets(problem)])
        tr = trace_upper_bound(*ranges_of(pts), p.s2)  # (N, Ns, Nc+Nd)
        imp = np.concatenate([problem.weights[1] * np.asarray(problem.cube_importance, dtype=float),
                              problem.weights[2] * np.asarray(problem.target_importance, dtype=float).reshape(-1)])
        v = imp * np.einsum("gi,nip->ngp", so.group_matrix(problem), tr)
        ub = ub + so.top_m_sum(v, so.scan_count(problem)).sum(-1)  # G_c, G_d (3.35)–(3.36)
    u = p.penalty_u
    b = np.asarray(p.b, dtype=float)
    pen = np.zeros((lo.shape[0], 4))
    pen[:, 0] = -u * (np.maximum(p.h_min_m - z_hi, 0.0) + np.maximum(z_lo - p.h_max_m, 0.0)).sum(-1)  # (3.39)
    pen[:, 1] = -u * np.maximum(p.d_centroid_min_m - d_cen_hi, 0.0).sum(-1)  # (3.40)
    if ns > 1:
        rc = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)  # (N, Ns, Ns)
        rsum = r_h[:, :, None] + r_h[:, None, :]
        dzl, dzh = _abs_interval(z_lo[:, :, None] - z_hi[:, None, :], z_hi[:, :, None] - z_lo[:, None, :])
        d_hi = np.sqrt((rc + rsum) ** 2 + dzh**2)
        d_lo = np.sqrt(np.maximum(rc - rsum, 0.0) ** 2 + dzl**2)
        off = ~np.eye(ns, dtype=bool)
        pen[:, 2] = -u * np.where(off, np.maximum(p.d_ss_min_m - d_hi, 0.0), 0.0).sum((-1, -2))  # (3.41)
        if np.isfinite(p.d_ss_max_m):
            pen[:, 3] = -u * np.where(off, np.maximum(d_lo - p.d_ss_max_m, 0.0), 0.0).sum((-1, -2))  # (3.42)
    return ub + pen @ b


# ----------------------------------------------------------------------------- IPOPT refinement

_SOLVERS: dict = {}


def _ipopt(problem: SatStepProblem):
    """Cached parametric IPOPT solver for this problem structure: x = angles, p = step data + α, β + scale."""
    import casadi as ca

    ns, nc, nd, ng = so.n_uavs(problem), so.n_cubes(problem), so.n_targets(problem), len(problem.groups)
    # repr, not the dataclass: S2's sigma_range is NaN, and NaN != NaN would defeat the cache
    key = (ns, nc, nd, problem.groups, problem.scanning, repr(problem.params))
    if key not in _SOLVERS:
        if len(_SOLVERS) >= 32:
            _SOLVERS.pop(next(iter(_SOLVERS)))
        x = ca.SX.sym("x", 2 * ns)
        sizes = [("pos0", 3 * ns), ("head0", ns), ("centroid", 3), ("cubes", 3 * nc), ("targets", 3 * nd),
                 ("delta", nc), ("rho", nd), ("weights", 3), ("alpha", ng * nc), ("beta", ng * nd), ("scale", 1)]
        pv = ca.SX.sym("p", sum(n for _, n in sizes))
        parts, at = {}, 0
        for name, n in sizes:
            parts[name] = pv[at:at + n]
            at += n
        data = {"pos0": ca.reshape(parts["pos0"], 3, ns).T, "head0": parts["head0"], "centroid": parts["centroid"],
                "cubes": ca.reshape(parts["cubes"], 3, nc).T if nc else ca.SX(0, 3),
                "targets": ca.reshape(parts["targets"], 3, nd).T if nd else ca.SX(0, 3),
                "delta": parts["delta"], "rho": parts["rho"], "weights": parts["weights"]}
        f = so.casadi_expression(x[:ns], x[ns:], parts["alpha"], parts["beta"], data, problem.params,
                                 problem.groups, problem.scanning)
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 40,
                "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-7, "ipopt.max_cpu_time": 0.3}
        _SOLVERS[key] = ca.nlpsol("sat_step", "ipopt", {"x": x, "p": pv, "f": -f / parts["scale"]}, opts)
    return _SOLVERS[key]


def _pack(problem: SatStepProblem, alpha, beta, scale) -> np.ndarray:
    d = so.problem_data(problem)
    return np.concatenate([d["pos0"].reshape(-1), d["head0"], d["centroid"], d["cubes"].reshape(-1),
                           d["targets"].reshape(-1), d["delta"], d["rho"], d["weights"],
                           np.asarray(alpha).reshape(-1), np.asarray(beta).reshape(-1), [scale]])


def ipopt_refine(problem: SatStepProblem, u0: np.ndarray) -> np.ndarray:
    """Local maximum from ``u0`` (2Ns,) with the scan set fixed at u0's top-M; returns angles (2Ns,)."""
    ns = so.n_uavs(problem)
    th, ps = so.max_angles(problem.params)
    lbx = np.concatenate([np.full(ns, -th), np.full(ns, -ps)])
    c, t = so.best_scan_sets(problem, u0[:ns], u0[ns:])
    a, b = so.scan_arrays(problem, SatDecision(bank=u0[:ns], fpa=u0[ns:], scan_cubes=c, scan_targets=t))
    f0 = float(so.best_objective(problem, u0[None, :ns], u0[None, ns:])[0])
    sol = _ipopt(problem)(x0=u0, p=_pack(problem, a, b, max(abs(f0), 1e-12)), lbx=lbx, ubx=-lbx)
    return np.clip(np.asarray(sol["x"]).reshape(-1), lbx, -lbx)


# ----------------------------------------------------------------------------- the solver

def _branch_dims(problem: SatStepProblem, lo: np.ndarray, hi: np.ndarray, vt: float, gt2: float) -> np.ndarray:
    """Side to bisect per box: the one whose collapse to its midpoint lowers the bound most.

    (With one UAV's unavoidable penalty dominating, the other UAVs' angles barely matter; splitting
    by width alone would multiply boxes along them.)  Ties fall back to the largest positional
    effect g T² w_ϑ / (2 cos² ϑ_max) or V T w_ψ.
    """
    K, D = lo.shape
    ns = D // 2
    w = hi - lo
    amax = np.maximum(np.abs(lo[:, :ns]), np.abs(hi[:, :ns]))
    eff = np.concatenate([gt2 * w[:, :ns] / (2 * np.cos(amax) ** 2), vt * w[:, ns:]], axis=1)
    mid = 0.5 * (lo + hi)
    clo = np.repeat(lo[None], D, 0)
    chi = np.repeat(hi[None], D, 0)
    for d in range(D):
        clo[d, :, d] = chi[d, :, d] = mid[:, d]
    ubd = box_upper_bounds(problem, clo.reshape(D * K, D), chi.reshape(D * K, D)).reshape(D, K).T  # (K, D)
    spread = ubd.max(1) - ubd.min(1)
    flat = spread <= 1e-12 * np.maximum(np.abs(ubd).max(1), 1e-300)
    return np.where(flat, np.argmax(eff, axis=1), np.argmin(ubd, axis=1))


def solve_exact(problem: SatStepProblem, rng: np.random.Generator | None = None, *, gap_tol: float = 1e-3,
                time_limit: float = 2.0, refine: bool = True, n_init: tuple[int, int] = (4, 3), n_refine: int = 1,
                starts: Iterable[SatDecision | StepResult | np.ndarray] | None = None) -> StepResult:
    """Certified decision: ``objective`` = 𝓕 of the returned decision (the evaluator), ``bound`` ≥ max 𝓕.

    ``status`` is ``OPTIMAL`` when bound − objective ≤ gap_tol·max(|objective|, 1e-12), else ``TIME_LIMIT``;
    ``nodes`` = boxes scored.  ``n_init`` = pieces per bank / fpa angle of the initial partition;
    ``n_refine`` = IPOPT runs at the end, from the best box centres seen.  ``starts``: optional extra
    incumbents — SatDecisions, StepResults (e.g. a GA's) or control vectors (K, 2Ns) [bank..., fpa...] —
    scored with top-M scans before the search.  ``rng`` is unused (the search is deterministic).
    """
    t0 = time.perf_counter()
    if not gap_tol >= 0:
        raise ParameterError("gap_tol must be >= 0")
    if not time_limit > 0:
        raise ParameterError("time_limit must be > 0")
    so.check_problem(problem)
    _check_irm_monotone(problem.params.s1)
    _check_irm_monotone(problem.params.s2)
    ns = so.n_uavs(problem)
    th, ps = so.max_angles(problem.params)
    nb, nf = n_init
    eb, ef = np.linspace(-th, th, nb + 1), np.linspace(-ps, ps, nf + 1)
    cells = np.array(np.meshgrid(*([np.arange(nb)] * ns + [np.arange(nf)] * ns), indexing="ij")).reshape(2 * ns, -1).T
    lo = np.concatenate([eb[cells[:, :ns]], ef[cells[:, ns:]]], axis=1)
    hi = np.concatenate([eb[cells[:, :ns] + 1], ef[cells[:, ns:] + 1]], axis=1)
    use_ipopt = refine and not (problem.params.s1.clutter_density or problem.params.s2.clutter_density)

    vt = problem.params.speed_m_s * problem.params.dt_s
    gt2 = problem.params.g_m_s2 * problem.params.dt_s**2
    best_f, best_u = -np.inf, None
    pruned_ub = -np.inf
    open_lo, open_hi, open_ub = lo, hi, None
    nodes, it = 0, 0

    def tol(f):
        return gap_tol * max(abs(f), 1e-12)

    pool_u, pool_f = np.zeros((0, 2 * ns)), np.zeros(0)  # best centres seen (IPOPT starts at the end)

    def consider(us):
        nonlocal best_f, best_u, pool_u, pool_f
        vals = so.best_objective(problem, us[:, :ns], us[:, ns:])
        j = int(np.argmax(vals))
        if vals[j] > best_f:
            best_f, best_u = float(vals[j]), us[j].copy()
        top = np.argsort(-vals)[:n_refine]
        pool_u, pool_f = np.concatenate([pool_u, us[top]]), np.concatenate([pool_f, vals[top]])
        keep = np.argsort(-pool_f)[:n_refine]
        pool_u, pool_f = pool_u[keep], pool_f[keep]
        return vals

    if starts is not None:
        decs = [x.decision if isinstance(x, StepResult) else x for x in starts]
        rows = [np.concatenate([np.asarray(x.bank, float), np.asarray(x.fpa, float)]) if isinstance(x, SatDecision)
                else np.asarray(x, float) for x in decs]
        if rows:
            us = np.clip(np.array(rows, dtype=float).reshape(-1, 2 * ns), np.concatenate([eb[:1]] * ns + [ef[:1]] * ns),
                         np.concatenate([eb[-1:]] * ns + [ef[-1:]] * ns))
            consider(us)
    status = Status.OPTIMAL
    t_batch = 0.0
    while True:
        if open_ub is None:  # new boxes: score them
            c = 0.5 * (open_lo + open_hi)
            vals = consider(c)
            open_ub = np.maximum(box_upper_bounds(problem, open_lo, open_hi), vals)
            nodes += open_lo.shape[0]
            if it == 0 and use_ipopt:
                for j in np.argsort(-vals)[:1]:
                    consider(ipopt_refine(problem, c[j])[None])
        it += 1
        keep = open_ub > best_f + tol(best_f)
        if np.any(~keep):
            pruned_ub = max(pruned_ub, float(open_ub[~keep].max()))
        open_lo, open_hi, open_ub = open_lo[keep], open_hi[keep], open_ub[keep]
        if open_lo.shape[0] == 0:
            break
        now = time.perf_counter()
        # stop when the next batch (as long as the last one) would not end before the limit,
        # keeping time for the final IPOPT run
        if now - t0 + t_batch > time_limit - (0.05 if use_ipopt else 0.0):
            status = Status.TIME_LIMIT
            break
        order = np.argsort(-open_ub)
        sel, rest = order[:_BATCH], order[_BATCH:]
        slo, shi = open_lo[sel], open_hi[sel]
        k = _branch_dims(problem, slo, shi, vt, gt2)
        mid = 0.5 * (slo[np.arange(len(k)), k] + shi[np.arange(len(k)), k])
        lo_a, hi_a = slo.copy(), shi.copy()
        hi_a[np.arange(len(k)), k] = mid
        lo_b, hi_b = slo.copy(), shi.copy()
        lo_b[np.arange(len(k)), k] = mid
        new_lo, new_hi = np.concatenate([lo_a, lo_b]), np.concatenate([hi_a, hi_b])
        c = 0.5 * (new_lo + new_hi)
        vals = consider(c)
        new_ub = np.minimum(np.maximum(box_upper_bounds(problem, new_lo, new_hi), vals),
                            np.concatenate([open_ub[sel], open_ub[sel]]))  # a child's bound ≤ its parent's
        nodes += new_lo.shape[0]
        open_lo = np.concatenate([open_lo[rest], new_lo])
        open_hi = np.concatenate([open_hi[rest], new_hi])
        open_ub = np.concatenate([open_ub[rest], new_ub])
        t_batch = time.perf_counter() - now
    if use_ipopt:
        for u0 in pool_u.copy():
            consider(ipopt_refine(problem, u0)[None])
    bound = max(best_f, pruned_ub, float(open_ub.max()) if open_ub.size else -np.inf)
    bank, fpa = best_u[:ns].copy(), best_u[ns:].copy()
    cubes, targets = so.best_scan_sets(problem, bank, fpa)
    dec = SatDecision(bank=bank, fpa=fpa, scan_cubes=cubes, scan_targets=targets)
    obj = so.evaluate(problem, dec)
    if status is Status.OPTIMAL and bound - obj > tol(obj) * (1 + 1e-9):
        status = Status.TIME_LIMIT
    return StepResult(status=status, decision=dec, objective=obj, bound=max(bound, obj),
                      time_s=time.perf_counter() - t0, nodes=nodes, stats={"gap_tol": gap_tol})
