"""A time-indexed flight-column relaxation of (2.1)-(2.25): a full-problem bound for small instances.

The columns are single flights (the single-period paths of §2.5.1) with a take-off range: column
(route r, [lo, hi]) is a base-to-base path of an aircraft group (same type and base) taking off at
some t0 in [lo, hi]; visit k then happens at t0 + L_k (L_k: the route's time to visit k, (2.3),
(2.24)). The ranges of a route split [0, Tm - d_r] at every take-off where a visit meets a
window's edge and at the grid points j D (D = ``grid_h``): on the open pieces between them the
(POI, window) pairs the flight covers (2.7)-(2.8) do not change; a small neighbourhood of each split
point gets the union of its sides. So a column covers exactly what its flight covers. The master:

* (2.17) relaxed: two flights of one aircraft, t0 <= t0', need t0' >= t0 + d_r + T^dmin, so the
  intervals [hi, lo + d_r + T^dmin) of an aircraft's columns are pairwise disjoint, and a group of
  k identical aircraft can fly a set of columns only if no point P_j = j D (+ 1e-6) lies in more
  than k of them (interval graphs are perfect): one clique row per point. This is where the
  relaxation is loose, by at most the length of a range (<= D) per flight.
* (2.16) every route lasts <= T^f, (2.19), (2.23) 0 <= t0 <= Tm - d_r; (2.18) T^dmax is dropped.
* (2.8)-(2.9): y(i, tau) <= the chosen columns covering (i, tau); f1 <= sum_i y(i, tau).
* (2.11): f2 = the chosen columns' visits; (2.34): f3 <= -(Tm - Tr) per POI no chosen column
  visits (the evaluator's penalty of an unvisited POI); the other revisit violations are dropped.

Every feasible plan maps to a feasible choice of columns (each flight to its route and the range
of its take-off) with at least its ws (2.36), so the master's optimum, and the dual bound of a
master solve stopped early, bound ws for the problem as stated: bound scope ``full``. Routes are
enumerated (every sequence of POIs, a POI again only after another one, within T^f): this is for
small instances, and :class:`TooLarge` says when the enumeration passes its cap. A column is
dropped when another one of the same group, cover and first clique point has at least as many
visits and an earlier busy end, which keeps the optimum.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize, sparse

from airsurv_opt.evaluation.coverage import TOL as EVAL_TOL
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.models.coverage import interchangeable_groups

DEFAULT_GRID_H = 0.1  # clique-point grid step D (h): the relaxation's looseness per flight, chosen here
MAX_ROUTES = 300_000  # per aircraft group
WINDOW_EPS = 1e-9  # the evaluator's window tolerance
PIECE_EPS = 2e-7  # half-width of the take-off neighbourhood of a pattern edge (> the evaluator's tolerances)
POINT_EPS = 1e-6  # clique points P_j = j D + POINT_EPS


class TooLarge(ValueError):
    """The route enumeration passes its cap: the instance is too large for this bound."""


class DeadlinePassed(RuntimeError):
    """The time limit struck before the master was built."""


@dataclass(frozen=True)
class Routes:
    """Every flight route of one aircraft group: POIs (R, K; -1 pads), visit offsets L_k (R, K) and
    durations d_r (R,)."""

    cells: np.ndarray
    offsets: np.ndarray
    duration: np.ndarray

    @property
    def n_visits(self) -> np.ndarray:
        return (self.cells >= 0).sum(axis=1)


def flight_routes(inst: CoverageInstance, a: int, max_routes: int = MAX_ROUTES) -> Routes:
    """All routes of aircraft ``a``: base -> i1 -> ... -> in -> base with i_k != i_(k+1) and
    duration <= T^f_a (+ the evaluator's tolerance) (2.13)-(2.16)."""
    S, b = inst.n_pois, int(inst.ac_base_node[a])
    C = inst.dist / float(inst.ac_speed[a])
    tf = float(inst.ac_max_flight[a]) + EVAL_TOL
    back = C[:S, b]
    seqs, offs, durs = [], [], []
    stack = [((i,), (C[b, i],)) for i in range(S) if C[b, i] + back[i] <= tf]
    while stack:
        seq, off = stack.pop()
        last, t = seq[-1], off[-1]
        seqs.append(seq)
        offs.append(off)
        durs.append(t + back[last])
        if len(seqs) > max_routes:
            raise TooLarge(f"more than {max_routes} flight routes for aircraft {inst.aircraft[a].name}")
        for j in range(S):
            tj = t + C[last, j]
            if j != last and tj + back[j] <= tf:
                stack.append((seq + (j,), off + (tj,)))
    K = max((len(s) for s in seqs), default=0)
    cells = np.full((len(seqs), K), -1, dtype=np.int64)
    offsets = np.zeros((len(seqs), K))
    for r, (s, o) in enumerate(zip(seqs, offs)):
        cells[r, :len(s)] = s
        offsets[r, :len(o)] = o
    return Routes(cells, offsets, np.asarray(durs, dtype=float))


@dataclass(frozen=True)
class Columns:
    """Master columns: aircraft group, route (index into the group's :class:`Routes`), take-off
    range [t_lo, t_hi], visits, the end of the certain busy interval t_lo + d_r + T^dmin (- the
    evaluator's tolerance), and the (POI, window) pairs it covers ((n_cols, S * NT), CSR)."""

    group: np.ndarray
    route: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    n_visits: np.ndarray
    busy_end: np.ndarray
    cover: sparse.csr_matrix


def _pattern(inst: CoverageInstance, cells: np.ndarray, offs: np.ndarray, t0: np.ndarray) -> np.ndarray:
    """(len(t0), S * NT): the (POI, window) pairs a route's visits fall in for each take-off t0,
    with the evaluator's closed windows and tolerance (2.7)-(2.8)."""
    S, NT, d, Tc = inst.n_pois, inst.n_windows, inst.window_step_h, inst.window_h
    t = t0[:, None] + offs[None, :]  # (P, K) visit times (2.3)
    tau = np.arange(NT) * d
    inside = (t[:, :, None] >= tau - WINDOW_EPS) & (t[:, :, None] <= tau + Tc + WINDOW_EPS)  # (P, K, NT)
    out = np.zeros((t0.size, S, NT), dtype=bool)
    for k, i in enumerate(cells):
        out[:, i, :] |= inside[:, k, :]
    return out.reshape(t0.size, S * NT)


def route_pieces(inst: CoverageInstance, cells: np.ndarray, offs: np.ndarray, duration: float,
                 grid_h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Take-off ranges [lo, hi] of one route that together hold every take-off (2.19), (2.23)
    allows, with the window pattern each range can give (the union over the range): a small
    neighbourhood of each point where a visit meets a window's edge or the grid (``grid_h``) lies,
    and the open pieces between them, on which the pattern is constant."""
    d, Tc, NT = inst.window_step_h, inst.window_h, inst.n_windows
    t_end = float(inst.horizon_h) + EVAL_TOL - duration
    edges = np.concatenate([np.arange(NT) * d, np.arange(NT) * d + Tc])
    pts = np.concatenate([(edges[None, :] - offs[:, None]).ravel(), np.arange(0.0, t_end, grid_h), [0.0, t_end]])
    pts = np.unique(pts[(pts >= 0.0) & (pts <= t_end)])
    pts = pts[np.concatenate([[True], np.diff(pts) > 2 * PIECE_EPS])]
    lo = np.maximum(pts - PIECE_EPS, -EVAL_TOL)
    hi = np.minimum(pts + PIECE_EPS, t_end)
    pat = (_pattern(inst, cells, offs, lo) | _pattern(inst, cells, offs, pts) | _pattern(inst, cells, offs, hi))
    gap = np.diff(pts) > 2 * PIECE_EPS  # open pieces between neighbourhoods
    o_lo, o_hi = pts[:-1][gap] + PIECE_EPS, pts[1:][gap] - PIECE_EPS
    o_pat = _pattern(inst, cells, offs, 0.5 * (o_lo + o_hi))
    return (np.concatenate([lo, o_lo]), np.concatenate([hi, o_hi]), np.concatenate([pat, o_pat]))


def group_columns(inst: CoverageInstance, routes: Routes, group: int, dmin: float, grid_h: float,
                  deadline: float = math.inf) -> Columns:
    """The undominated columns of one aircraft group (module docstring); :class:`DeadlinePassed` at
    ``deadline`` (a ``time.perf_counter()`` instant)."""
    S, NT = inst.n_pois, inst.n_windows
    parts = {"route": [], "lo": [], "hi": [], "pat": []}
    for r in range(routes.duration.size):
        if r % 256 == 0 and time.perf_counter() > deadline:
            raise DeadlinePassed("the time limit struck while building the columns")
        keep = routes.cells[r] >= 0
        lo, hi, pat = route_pieces(inst, routes.cells[r][keep], routes.offsets[r][keep], float(routes.duration[r]),
                                   grid_h)
        parts["route"].append(np.full(lo.size, r))
        parts["lo"].append(lo)
        parts["hi"].append(hi)
        parts["pat"].append(pat)
    route = np.concatenate(parts["route"]) if parts["route"] else np.zeros(0, dtype=np.int64)
    lo = np.concatenate(parts["lo"]) if parts["lo"] else np.zeros(0)
    hi = np.concatenate(parts["hi"]) if parts["hi"] else np.zeros(0)
    pat = np.concatenate(parts["pat"]) if parts["pat"] else np.zeros((0, S * NT), dtype=bool)
    n = routes.n_visits[route].astype(float)
    busy_end = lo + routes.duration[route] + dmin - EVAL_TOL
    keep = _undominated(pat, _first_point(hi, grid_h), n, busy_end) if route.size else np.zeros(0, dtype=np.int64)
    cover = sparse.csr_matrix(pat[keep], dtype=float)
    return Columns(np.full(keep.size, group), route[keep], lo[keep], hi[keep], n[keep], busy_end[keep], cover)


def _first_point(t_hi: np.ndarray, grid_h: float) -> np.ndarray:
    """Index j of the first clique point P_j = j grid_h + POINT_EPS at or after ``t_hi``."""
    return np.maximum(np.ceil((t_hi - POINT_EPS) / grid_h - 1e-12), 0).astype(np.int64)


def _undominated(cover: np.ndarray, first: np.ndarray, n: np.ndarray, dur: np.ndarray) -> np.ndarray:
    """Rows not dominated by another row of the same cover pattern and first clique point (at least
    as many visits and an earlier busy end ``dur``): per key, in order of visits (descending) then
    ``dur``, each row whose ``dur`` is below that of every row before it."""
    packed = np.concatenate([np.packbits(cover, axis=1), first.astype(np.int64).view(np.uint8).reshape(-1, 8)], axis=1)
    key = np.unique(packed, axis=0, return_inverse=True)[1].ravel()
    order = np.lexsort((dur, -n, key))
    k, dd = key[order], dur[order]
    big = float(dd.max() - dd.min() + 1.0) if dd.size else 1.0
    run = np.minimum.accumulate(dd - k * big)  # a running minimum that restarts at each pattern
    new = np.ones(k.size, dtype=bool)
    new[1:] = k[1:] != k[:-1]
    prev = np.empty_like(run)
    prev[0], prev[1:] = np.inf, run[:-1]
    better = new | (dd - k * big < prev - 1e-12)
    return order[better]


def build_columns(inst: CoverageInstance, grid_h: float = DEFAULT_GRID_H, max_routes: int = MAX_ROUTES,
                  deadline: float = math.inf) -> tuple[list[list[int]], list[Routes], Columns]:
    """The aircraft groups (:func:`~airsurv_opt.models.coverage.interchangeable_groups`), their
    routes and all their columns."""
    groups = interchangeable_groups(inst)
    parts, routes = [], []
    for gi, members in enumerate(groups):
        a = members[0]
        routes.append(flight_routes(inst, a, max_routes))
        parts.append(group_columns(inst, routes[-1], gi, float(inst.ac_dmin[a]), grid_h, deadline))
    cols = Columns(np.concatenate([p.group for p in parts]), np.concatenate([p.route for p in parts]),
                   np.concatenate([p.t_lo for p in parts]), np.concatenate([p.t_hi for p in parts]),
                   np.concatenate([p.n_visits for p in parts]), np.concatenate([p.busy_end for p in parts]),
                   sparse.vstack([p.cover for p in parts]).tocsr())
    return groups, routes, cols


def time_indexed_bound(inst: CoverageInstance, *, grid_h: float = DEFAULT_GRID_H, time_limit: float = 60.0,
                       max_routes: int = MAX_ROUTES) -> dict:
    """Solve the master (module docstring) with HiGHS (scipy.optimize.milp); the ws bound (2.36) that
    holds for every feasible plan, the master's own optimum when it was proven, sizes and times.

    ``time_limit`` (s) counts from the call, the enumeration included; on the limit the HiGHS dual
    bound is the bound (still valid), or None when the limit struck before the solve.
    :class:`TooLarge` when there are more than ``max_routes`` routes per aircraft group."""
    t0 = time.perf_counter()
    if not (grid_h > 0 and math.isfinite(grid_h)):
        from airsurv_opt.errors import ParameterError

        raise ParameterError(f"grid_h: must be a positive number of hours, got {grid_h!r}")
    try:
        groups, routes, cols = build_columns(inst, grid_h, max_routes, t0 + time_limit)
    except DeadlinePassed as e:
        return {"ws_bound": None, "master_value": None, "status": "time_limit", "message": str(e), "plan": None,
                "grid_h": grid_h, "time_s": time.perf_counter() - t0}
    S, NT = inst.n_pois, inst.n_windows
    Tm, Tr = float(inst.horizon_h), float(inst.revisit_h)
    w1, w2, w3 = (float(x) for x in inst.weights)
    nc = cols.t_lo.size
    # variables: lambda (nc, integer 0..|group|), y (S NT, [0, 1]), f1 (integer 0..S), u (S, [0, 1])
    iy, if1, iu = nc, nc + S * NT, nc + S * NT + 1
    nvar = iu + S
    c = np.zeros(nvar)
    c[:nc] = -w2 * cols.n_visits / inst.f2_norm
    c[if1] = -w1 / S
    pen = w3 * max(Tm - Tr, 0.0) / (S * Tr)
    c[iu:] = -pen  # ws contains -pen * (S - sum u): the constant is added back below
    rows, lo, hi = [], [], []
    # (2.17) relaxed: per group and point P_j, the columns whose certain busy interval
    # [t_hi, busy_end) holds P_j, at most |group|
    n_points = int(math.floor((Tm + EVAL_TOL) / grid_h)) + 2
    clique = []
    for gi, members in enumerate(groups):
        sel = np.flatnonzero(cols.group == gi)
        start = _first_point(cols.t_hi[sel], grid_h)
        stop = np.ceil((cols.busy_end[sel] - POINT_EPS) / grid_h - 1e-12).astype(np.int64)  # P_j < busy_end
        for j in range(n_points):
            hold = sel[(start <= j) & (j < stop)]
            if hold.size > 1:
                clique.append((hold, len(members)))
    m_clique = sparse.csr_matrix(
        (np.ones(sum(h.size for h, _ in clique)),
         (np.concatenate([np.full(h.size, r) for r, (h, _) in enumerate(clique)]) if clique else np.zeros(0, int),
          np.concatenate([h for h, _ in clique]) if clique else np.zeros(0, int))),
        shape=(len(clique), nvar))
    rows.append(m_clique)
    lo.append(np.full(len(clique), -np.inf))
    hi.append(np.array([k for _, k in clique], dtype=float))
    # (2.8): y(i, tau) - sum_c cover(c, i tau) lambda_c <= 0
    cov_t = cols.cover.T.tocsr()  # (S NT, nc)
    rows.append(sparse.hstack([-cov_t, sparse.identity(S * NT), sparse.csr_matrix((S * NT, 1 + S))]).tocsr())
    lo.append(np.full(S * NT, -np.inf))
    hi.append(np.zeros(S * NT))
    # (2.9): f1 - sum_i y(i, tau) <= 0
    a29 = sparse.lil_matrix((NT, nvar))
    for tau in range(NT):
        a29[tau, [iy + i * NT + tau for i in range(S)]] = -1.0
        a29[tau, if1] = 1.0
    rows.append(a29.tocsr())
    lo.append(np.full(NT, -np.inf))
    hi.append(np.zeros(NT))
    # u_i - sum_c visits(c, i) lambda_c <= 0 (a POI counts as visited only if a chosen column visits it)
    rows.append(sparse.hstack([-_visit_rows(cols.cover, S, NT),
                               sparse.csr_matrix((S, S * NT + 1)), sparse.identity(S)]).tocsr())
    lo.append(np.full(S, -np.inf))
    hi.append(np.zeros(S))
    A = sparse.vstack(rows).tocsr()
    size = {"n_columns": int(nc), "n_rows": int(A.shape[0]), "grid_h": grid_h,
            "build_s": time.perf_counter() - t0}
    ub = np.concatenate([np.array([len(groups[g]) for g in cols.group], dtype=float), np.ones(S * NT), [S],
                         np.ones(S)])
    integrality = np.zeros(nvar)
    integrality[:nc] = 1
    integrality[if1] = 1
    left = time_limit - (time.perf_counter() - t0)
    if left <= 0:
        return {"ws_bound": None, "master_value": None, "status": "time_limit", "plan": None,
                "message": "the time limit struck before the master solve", **size, "time_s": time.perf_counter() - t0}
    res = optimize.milp(c, constraints=optimize.LinearConstraint(A, np.concatenate(lo), np.concatenate(hi)),
                        integrality=integrality, bounds=optimize.Bounds(np.zeros(nvar), ub),
                        options={"time_limit": left, "mip_rel_gap": 0.0})
    const = -pen * S
    dual = getattr(res, "mip_dual_bound", None)
    bound = None if dual is None or not np.isfinite(dual) else -float(dual) + const
    value = None if res.x is None else -float(res.fun) + const
    status = "optimal" if res.status == 0 else "time_limit" if res.status == 1 else "error"
    plan = None if res.x is None else master_plan(inst, groups, routes, cols, np.round(res.x[:nc]).astype(int))
    return {"ws_bound": bound, "master_value": value, "status": status, "message": res.message,
            "plan": plan, **size, "time_s": time.perf_counter() - t0}


def master_plan(inst: CoverageInstance, groups: list[list[int]], routes: list[Routes], cols: Columns,
                count: np.ndarray):
    """A plan from a master solution (``count`` per column): each group's chosen flights in take-off
    order, each to the group's aircraft free the longest, taking off at the middle of its range or
    as soon after as (2.17) allows. Often infeasible for the problem as stated ((2.18) is not in the
    master, and the ranges let flights overlap by up to D): only the evaluator can say."""
    from airsurv_opt.evaluation.coverage import MissionPlan

    takeoff = [[] for _ in range(inst.n_aircraft)]
    paths = [[] for _ in range(inst.n_aircraft)]
    for gi, members in enumerate(groups):
        chosen = [c for c in np.flatnonzero((cols.group == gi) & (count > 0)) for _ in range(count[c])]
        free = {a: 0.0 for a in members}
        for c in sorted(chosen, key=lambda c: cols.t_lo[c]):
            a = min(free, key=free.get)
            r = cols.route[c]
            t0 = min(max(0.5 * (cols.t_lo[c] + cols.t_hi[c]), free[a]), cols.t_hi[c])
            takeoff[a].append(float(t0))
            paths[a].append([int(i) for i in routes[gi].cells[r] if i >= 0])
            free[a] = t0 + float(routes[gi].duration[r]) + float(inst.ac_dmin[a])
    return MissionPlan(takeoff, paths)


def _visit_rows(cover: sparse.csr_matrix, S: int, NT: int) -> sparse.csr_matrix:
    """(S, nc): 1 where a column visits POI i (covers some window of i: every visit lies in a window)."""
    agg = sparse.kron(sparse.identity(S, format="csr"), np.ones((1, NT)), format="csr")  # (S, S NT)
    return (agg @ cover.T > 0).astype(float).tocsr()
