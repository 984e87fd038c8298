"""A time-indexed flight-column relaxation of (2.1)-(2.25): a full-problem bound for small instances.

The columns are single flights (the single-period paths of §2.5.1) with a take-off slot: column
(route r, slot g) is a base-to-base path of aircraft group A (same type and base) taking off at some
t0 in [g D, (g + 1) D] (D = ``slot_h``). Its visit k then happens in [g D + L_k, (g + 1) D + L_k]
(L_k: the route's time to visit k, (2.3), (2.24)), and it *may* count in every sliding window
(2.7) that interval meets. The master chooses columns:

* (2.17) relaxed: two flights of one aircraft take off t0 <= t0' only when
  t0' >= t0 + d_r + T^dmin; with the slots that needs (g' + 1) D >= g D + d_r + T^dmin. The
  intervals [(g + 1) D, g D + d_r + T^dmin) of an aircraft's flights are then pairwise disjoint,
  and a group of k identical aircraft can fly a set of columns iff no grid point lies in more
  than k of them (interval graphs are perfect): one clique row per grid point.
* (2.16) every route lasts <= T^f, (2.19) g D + d_r <= Tm; (2.18) T^dmax is dropped.
* (2.7)-(2.9): y(i, tau) <= the columns that may visit POI i in window tau; f1 <= sum_i y(i, tau).
* (2.11): f2 = the visits of the chosen columns; (2.34): f3 <= -(Tm - Tr) per POI no column
  visits (the evaluator's penalty of an unvisited POI); the other revisit violations are dropped
  (f3 <= 0).

Every feasible plan maps to a feasible choice of columns (each flight to its route and the slot of
its take-off) of at least its ws (2.36), so the master's optimum, and the dual bound of a master
solve stopped early, bound ws for the problem as stated: bound scope ``full``. Routes are
enumerated (every sequence of POIs, a POI again only after another one, within T^f), so this is
for small instances; :class:`TooLarge` says when the enumeration passes its cap. Columns that
another column of the same slot dominates (may cover a superset ... here: the same windows, at
least as many visits, a shorter flight) are dropped, which keeps the optimum.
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

DEFAULT_SLOT_H = 0.05  # take-off grid step D (h): the relaxation's looseness per flight, chosen here
MAX_ROUTES = 300_000  # per aircraft group
WINDOW_EPS = 1e-9  # the evaluator's window tolerance


class TooLarge(ValueError):
    """The route enumeration or the master would pass its cap: the instance is too large for this bound."""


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
    """Master columns: aircraft group, route (index into the group's :class:`Routes`), slot, visits,
    the end of the certain busy interval g D + d_r + T^dmin, and the (POI, window) pairs each may
    cover ((n_cols, S * NT), CSR)."""

    group: np.ndarray
    route: np.ndarray
    slot: np.ndarray
    n_visits: np.ndarray
    busy_end: np.ndarray
    cover: sparse.csr_matrix


def slot_columns(inst: CoverageInstance, routes: Routes, group: int, dmin: float, slot_h: float) -> Columns:
    """The undominated (route, slot) columns of one aircraft group (module docstring)."""
    S, NT, d, Tc, Tm = inst.n_pois, inst.n_windows, inst.window_step_h, inst.window_h, float(inst.horizon_h)
    n_slots = int(math.floor((Tm + EVAL_TOL) / slot_h)) + 1
    span = int(math.ceil(Tc / d)) + 2  # windows one visit interval can meet, at most
    nv = routes.n_visits
    out = {"route": [], "slot": [], "n": [], "busy": [], "rows": [], "cols": []}
    for g in range(n_slots):
        ok = np.flatnonzero(g * slot_h + routes.duration <= Tm + EVAL_TOL)
        if ok.size == 0:
            continue
        t0_hi = np.minimum((g + 1) * slot_h, Tm + EVAL_TOL - routes.duration[ok])
        cells, offs = routes.cells[ok], routes.offsets[ok]
        lo = g * slot_h + offs
        hi = t0_hi[:, None] + offs
        tau_lo = np.maximum(np.ceil((lo - Tc - WINDOW_EPS) / d - 1e-9), 0).astype(np.int64)
        tau_hi = np.minimum(np.floor((hi + WINDOW_EPS) / d + 1e-9), NT - 1).astype(np.int64)
        cover = np.zeros((ok.size, S * NT), dtype=bool)
        for j in range(span):
            tau = tau_lo + j
            hit = (cells >= 0) & (tau <= tau_hi)
            r, k = np.nonzero(hit)
            cover[r, cells[r, k] * NT + tau[r, k]] = True
        keep = _undominated(cover, nv[ok], routes.duration[ok])
        for r in keep:
            cols = np.flatnonzero(cover[r])
            out["rows"].append(np.full(cols.size, len(out["slot"]), dtype=np.int64))
            out["cols"].append(cols)
            out["route"].append(ok[r])
            out["slot"].append(g)
            out["n"].append(nv[ok][r])
            out["busy"].append(g * slot_h + routes.duration[ok][r] + dmin)
    n = len(out["slot"])
    rows = np.concatenate(out["rows"]) if n else np.zeros(0, dtype=np.int64)
    cols = np.concatenate(out["cols"]) if n else np.zeros(0, dtype=np.int64)
    cover = sparse.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, S * NT))
    return Columns(np.full(n, group), np.asarray(out["route"], dtype=np.int64), np.asarray(out["slot"], dtype=np.int64), np.asarray(out["n"], dtype=float),
                   np.asarray(out["busy"], dtype=float), cover)


def _undominated(cover: np.ndarray, n: np.ndarray, dur: np.ndarray) -> np.ndarray:
    """Rows not dominated by another row of the same cover pattern (more visits and a shorter
    flight): per pattern, in order of visits (descending) then duration, each row that is shorter
    than every row before it."""
    packed = np.packbits(cover, axis=1)
    key = np.unique(packed, axis=0, return_inverse=True)[1].ravel()
    order = np.lexsort((dur, -n, key))
    k, dd = key[order], dur[order]
    big = float(dd.max() - dd.min() + 1.0) if dd.size else 1.0
    run = np.minimum.accumulate(dd - k * big)  # a running minimum that restarts at each pattern
    first = np.ones(k.size, dtype=bool)
    first[1:] = k[1:] != k[:-1]
    prev = np.empty_like(run)
    prev[0], prev[1:] = np.inf, run[:-1]
    better = first | (dd - k * big < prev - 1e-12)
    return order[better]


def build_columns(inst: CoverageInstance, slot_h: float = DEFAULT_SLOT_H,
                  max_routes: int = MAX_ROUTES) -> tuple[list[list[int]], list[Routes], Columns]:
    """The aircraft groups (:func:`~airsurv_opt.models.coverage.interchangeable_groups`), their
    routes and all their columns."""
    groups = interchangeable_groups(inst)
    parts, routes = [], []
    for gi, members in enumerate(groups):
        a = members[0]
        routes.append(flight_routes(inst, a, max_routes))
        parts.append(slot_columns(inst, routes[-1], gi, float(inst.ac_dmin[a]), slot_h))
    cols = Columns(np.concatenate([p.group for p in parts]), np.concatenate([p.route for p in parts]),
                   np.concatenate([p.slot for p in parts]),
                   np.concatenate([p.n_visits for p in parts]), np.concatenate([p.busy_end for p in parts]),
                   sparse.vstack([p.cover for p in parts]).tocsr())
    return groups, routes, cols


def time_indexed_bound(inst: CoverageInstance, *, slot_h: float = DEFAULT_SLOT_H, time_limit: float = 60.0,
                       max_routes: int = MAX_ROUTES) -> dict:
    """Solve the master (module docstring) with HiGHS (scipy.optimize.milp); the ws bound (2.36) that
    holds for every feasible plan, the master's own optimum when it was proven, sizes and times.

    ``time_limit`` (s) counts from the call, the enumeration included; on the limit the HiGHS dual
    bound is the bound (still valid)."""
    t0 = time.perf_counter()
    if not (slot_h > 0 and math.isfinite(slot_h)):
        from airsurv_opt.errors import ParameterError

        raise ParameterError(f"slot_h: must be a positive number of hours, got {slot_h!r}")
    groups, routes, cols = build_columns(inst, slot_h, max_routes)
    S, NT = inst.n_pois, inst.n_windows
    Tm, Tr = float(inst.horizon_h), float(inst.revisit_h)
    w1, w2, w3 = (float(x) for x in inst.weights)
    nc = cols.slot.size
    # variables: lambda (nc, integer 0..|group|), y (S NT, [0, 1]), f1 (integer 0..S), u (S, [0, 1])
    iy, if1, iu = nc, nc + S * NT, nc + S * NT + 1
    nvar = iu + S
    c = np.zeros(nvar)
    c[:nc] = -w2 * cols.n_visits / inst.f2_norm
    c[if1] = -w1 / S
    pen = w3 * max(Tm - Tr, 0.0) / (S * Tr)
    c[iu:] = -pen  # ws contains -pen * (S - sum u): the constant is added back below
    rows, lo, hi = [], [], []
    # (2.17) relaxed: per group and grid point p = j D, the columns whose certain busy interval
    # [(g + 1) D, busy_end - TOL) holds p, at most |group|
    n_points = int(math.floor((Tm + EVAL_TOL) / slot_h)) + 2
    clique = []
    for gi, members in enumerate(groups):
        sel = np.flatnonzero(cols.group == gi)
        start = cols.slot[sel] + 1
        stop = np.ceil((cols.busy_end[sel] - EVAL_TOL) / slot_h - 1e-9).astype(np.int64)  # j D < busy_end - TOL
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
    size = {"n_columns": int(nc), "n_rows": int(A.shape[0]), "slot_h": slot_h,
            "build_s": time.perf_counter() - t0}
    ub = np.concatenate([np.array([len(groups[g]) for g in cols.group], dtype=float), np.ones(S * NT), [S],
                         np.ones(S)])
    integrality = np.zeros(nvar)
    integrality[:nc] = 1
    integrality[if1] = 1
    left = time_limit - (time.perf_counter() - t0)
    if left <= 0:
        return {"ws_bound": None, "status": "time_limit", **size, "time_s": time.perf_counter() - t0}
    res = optimize.milp(c, constraints=optimize.LinearConstraint(A, np.concatenate(lo), np.concatenate(hi)),
                        integrality=integrality, bounds=optimize.Bounds(np.zeros(nvar), ub),
                        options={"time_limit": left, "mip_rel_gap": 0.0})
    const = -pen * S
    dual = getattr(res, "mip_dual_bound", None)
    bound = None if dual is None or not np.isfinite(dual) else -float(dual) + const
    value = None if res.x is None else -float(res.fun) + const
    status = "optimal" if res.status == 0 else "time_limit" if res.status == 1 else "error"
    plan = None if res.x is None else master_plan(inst, groups, routes, cols, np.round(res.x[:nc]).astype(int), slot_h)
    return {"ws_bound": bound, "master_value": value, "status": status, "message": res.message,
            "plan": plan, **size, "time_s": time.perf_counter() - t0}


def master_plan(inst: CoverageInstance, groups: list[list[int]], routes: list[Routes], cols: Columns,
                count: np.ndarray, slot_h: float):
    """A plan from a master solution (``count`` per column): each group's chosen flights in slot
    order, each to the group's aircraft free the longest, taking off at the earliest time in its
    slot that (2.17) allows. Often infeasible for the problem as stated ((2.18) is not in the master,
    and the slots let flights overlap by up to D): only the evaluator can say."""
    from airsurv_opt.evaluation.coverage import MissionPlan

    takeoff = [[] for _ in range(inst.n_aircraft)]
    paths = [[] for _ in range(inst.n_aircraft)]
    for gi, members in enumerate(groups):
        chosen = [c for c in np.flatnonzero((cols.group == gi) & (count > 0)) for _ in range(count[c])]
        free = {a: 0.0 for a in members}
        for c in sorted(chosen, key=lambda c: cols.slot[c]):
            a = min(free, key=free.get)
            r = cols.route[c]
            t0 = max(cols.slot[c] * slot_h, free[a])
            takeoff[a].append(float(t0))
            paths[a].append([int(i) for i in routes[gi].cells[r] if i >= 0])
            free[a] = t0 + float(routes[gi].duration[r]) + float(inst.ac_dmin[a])
    return MissionPlan(takeoff, paths)


def _visit_rows(cover: sparse.csr_matrix, S: int, NT: int) -> sparse.csr_matrix:
    """(S, nc): 1 where a column visits POI i (covers some window of i: every visit lies in a window)."""
    agg = sparse.kron(sparse.identity(S, format="csr"), np.ones((1, NT)), format="csr")  # (S, S NT)
    return (agg @ cover.T > 0).astype(float).tocsr()
