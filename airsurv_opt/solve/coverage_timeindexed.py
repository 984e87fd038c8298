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
* (2.11): f2 = the chosen columns' visits.
* (2.6), (2.34): the revisit violation of POI i is the length of the times t in (Tr, last visit]
  with no visit in (t - Tr, t] (the evaluator counts the first visit from t = 0, and an unvisited
  POI as Tm - Tr). On points s_j = Tr + j h3 (h3 = ``f3_grid_h`` <= Tr) the cell [s_j, s_(j+1)] is
  all violation when no visit lies in (s - Tr, s] at either end and a visit comes after s_(j+1):
  u_poss(i, s) <= the columns that may put a visit there, later(i, s) binary >= (the columns that
  surely visit i after s) / (the most flights a plan has), and w >= later - u_poss - u_poss per
  cell; f3 <= -(h3 sum w + (Tm - Tr) per POI no chosen column visits).

Every feasible plan maps to a feasible choice of columns (each flight to its route and the range
of its take-off) with at least its ws (2.36), so the master's optimum, and the dual bound of a
master solve stopped early, bound ws for the problem as stated: bound scope ``full``. Routes are
enumerated (every sequence of POIs, a POI again only after another one, within T^f): this is for
small instances, and :class:`TooLarge` says when the enumeration passes its cap. A column is
dropped when another one of the same group and first clique point covers a superset of its
(POI, window) pairs with at least as many visits and a busy end no later, which keeps the optimum
(its revisit patterns count too: the dominating column may cover at least the same revisit points
and surely visits after no more of them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import sparse

from airsurv_opt import params
from airsurv_opt.evaluation.coverage import TOL as EVAL_TOL
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.models.coverage import interchangeable_groups

if TYPE_CHECKING:
    from airsurv_opt.evaluation.coverage import MissionPlan

DEFAULT_GRID_H = 0.1  # clique-point grid step D (h): the relaxation's looseness per flight, chosen here
DEFAULT_F3_GRID_H = 0.25  # step h3 of the revisit relaxation's points (h), chosen here
MAX_ROUTES = 300_000  # per aircraft group
WINDOW_EPS = 1e-9  # the evaluator's window tolerance
PIECE_EPS = 2e-7  # half-width of the take-off neighbourhood of a pattern edge (> the evaluator's tolerances)
POINT_EPS = 1e-6  # clique points P_j = j D + POINT_EPS
LARGE_MASTER_NNZ = 1_000_000  # above it, HiGHS's presolve and root sub-MIPs go off (_highs_max)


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
    evaluator's tolerance), the (POI, window) pairs it covers ((n_cols, S * NT), CSR) and, on the
    revisit points s_j, the (POI, point) pairs it may cover and those it surely visits after
    ((n_cols, S * NP) each, :func:`revisit_patterns`)."""

    group: np.ndarray
    route: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    n_visits: np.ndarray
    busy_end: np.ndarray
    cover: sparse.csr_matrix
    may_cover_point: sparse.csr_matrix
    visits_after: sparse.csr_matrix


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
    start = min(0.0, t_end)  # the evaluator accepts take-offs from -TOL (2.23)
    pts = np.concatenate([(edges[None, :] - offs[:, None]).ravel(), np.arange(0.0, t_end, grid_h), [start, t_end]])
    pts = np.unique(pts[(pts >= max(start, -EVAL_TOL)) & (pts <= t_end)])
    if pts.size == 0:  # the route does not fit in the horizon (2.19)
        return np.zeros(0), np.zeros(0), np.zeros((0, inst.n_pois * NT), dtype=bool)
    pts = pts[np.concatenate([[True], np.diff(pts) > 2 * PIECE_EPS])]
    lo = np.maximum(pts - PIECE_EPS, -EVAL_TOL)
    hi = np.minimum(pts + PIECE_EPS, t_end)
    pat = (_pattern(inst, cells, offs, lo) | _pattern(inst, cells, offs, pts) | _pattern(inst, cells, offs, hi))
    gap = np.diff(pts) > 2 * PIECE_EPS  # open pieces between neighbourhoods
    o_lo, o_hi = pts[:-1][gap] + PIECE_EPS, pts[1:][gap] - PIECE_EPS
    o_pat = _pattern(inst, cells, offs, 0.5 * (o_lo + o_hi))
    return (np.concatenate([lo, o_lo]), np.concatenate([hi, o_hi]), np.concatenate([pat, o_pat]))


def group_columns(inst: CoverageInstance, routes: Routes, group: int, dmin: float, grid_h: float,
                  points: np.ndarray, deadline: float = math.inf) -> Columns:
    """The undominated columns of one aircraft group (module docstring) with their patterns on the
    revisit ``points``; :class:`DeadlinePassed` at ``deadline`` (a ``time.perf_counter()`` instant)."""
    S, NT, NP = inst.n_pois, inst.n_windows, points.size
    parts = {"route": [], "lo": [], "hi": [], "pat": [], "poss": [], "after": []}
    for r in range(routes.duration.size):
        if time.perf_counter() > deadline:  # every route: a route of a large instance takes milliseconds
            raise DeadlinePassed("the time limit struck while building the columns")
        keep = routes.cells[r] >= 0
        lo, hi, pat = route_pieces(inst, routes.cells[r][keep], routes.offsets[r][keep], float(routes.duration[r]),
                                   grid_h)
        poss, after = revisit_patterns(inst, routes.cells[r][keep], routes.offsets[r][keep], lo, hi, points)
        for key, val in (("route", np.full(lo.size, r)), ("lo", lo), ("hi", hi), ("pat", pat), ("poss", poss),
                         ("after", after)):
            parts[key].append(val)
    if not parts["route"]:
        empty = sparse.csr_matrix((0, S * NT))
        return Columns(*(np.zeros(0) for _ in range(6)), empty, sparse.csr_matrix((0, S * NP)),
                       sparse.csr_matrix((0, S * NP)))
    route, lo, hi, pat, poss, after = (np.concatenate(parts[k]) for k in ("route", "lo", "hi", "pat", "poss", "after"))
    n = routes.n_visits[route].astype(float)
    busy_end = lo + routes.duration[route] + dmin - EVAL_TOL
    first = _first_point(hi, grid_h)
    # better = more: windows covered, revisit points possibly covered, fewer sure later visits
    merit = np.concatenate([pat, poss, ~after], axis=1)
    keep = _undominated(merit, first, n, busy_end)  # equal merits first: cheap, and most of the drop
    keep = keep[_not_covered_by_others(merit[keep], first[keep], n[keep], busy_end[keep], deadline=deadline)]
    return Columns(np.full(keep.size, group), route[keep], lo[keep], hi[keep], n[keep], busy_end[keep],
                   sparse.csr_matrix(pat[keep], dtype=float), sparse.csr_matrix(poss[keep], dtype=float),
                   sparse.csr_matrix(after[keep], dtype=float))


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


def _not_covered_by_others(cover: np.ndarray, first: np.ndarray, n: np.ndarray, busy_end: np.ndarray,
                           chunk: int = 128, deadline: float = math.inf) -> np.ndarray:
    """Indices of the rows no other row with the same first clique point dominates: a superset of
    its merits (``cover``), at least as many visits, a busy end no later (and, among equals, the
    lower index). Dropping a dominated column keeps the master's optimum: the dominating one fits
    wherever it fits and scores at least as much. Compared ``chunk`` rows at a time;
    :class:`DeadlinePassed` at ``deadline``."""
    words = np.packbits(cover, axis=1)
    keep = np.ones(first.size, dtype=bool)
    for j in np.unique(first):
        idx = np.flatnonzero(first == j)
        w, nn, be = words[idx], n[idx], busy_end[idx]
        order = np.arange(idx.size)
        for s0 in range(0, idx.size, chunk):
            if time.perf_counter() > deadline:
                raise DeadlinePassed("the time limit struck while filtering the columns")
            a = order[s0:s0 + chunk]
            sup = (np.all((w[a][:, None, :] & ~w[None, :, :]) == 0, axis=2)
                   & (nn[None, :] >= nn[a][:, None]) & (be[None, :] <= be[a][:, None] + 1e-12))  # (chunk, m)
            equal = (np.all(w[a][:, None, :] == w[None, :, :], axis=2) & (nn[None, :] == nn[a][:, None])
                     & (np.abs(be[None, :] - be[a][:, None]) <= 1e-12))
            # a row dominated only by equals goes when an equal of lower index stays
            beats = sup & (~equal | (order[None, :] < a[:, None]))
            beats[np.arange(a.size), a] = False
            keep[idx[a[beats.any(axis=1)]]] = False
    return np.flatnonzero(keep)


def build_columns(inst: CoverageInstance, grid_h: float = DEFAULT_GRID_H, max_routes: int = MAX_ROUTES,
                  deadline: float = math.inf, points: np.ndarray | None = None
                  ) -> tuple[list[list[int]], list[Routes], Columns]:
    """The aircraft groups (:func:`~airsurv_opt.models.coverage.interchangeable_groups`), their
    routes and all their columns."""
    groups = interchangeable_groups(inst)
    parts, routes = [], []
    for gi, members in enumerate(groups):
        a = members[0]
        routes.append(flight_routes(inst, a, max_routes))
        parts.append(group_columns(inst, routes[-1], gi, float(inst.ac_dmin[a]), grid_h,
                                   np.zeros(0) if points is None else points, deadline))
    arrays = [np.concatenate([getattr(p, f) for p in parts]) for f in ("group", "route", "t_lo", "t_hi", "n_visits",
                                                                          "busy_end")]
    mats = [sparse.vstack([getattr(p, f) for p in parts]).tocsr() for f in ("cover", "may_cover_point", "visits_after")]
    arrays[0], arrays[1] = arrays[0].astype(np.int64), arrays[1].astype(np.int64)
    return groups, routes, Columns(*arrays, *mats)


class _Master:
    """The master MILP as arrays: variables added by blocks, rows as COO triplets."""

    def __init__(self) -> None:
        self.ub, self.integer = [], []
        self.n = 0
        self.r, self.c, self.v, self.hi = [], [], [], []
        self.m = 0

    def var(self, size: int, ub: float | np.ndarray, integer: bool) -> np.ndarray:
        """Add ``size`` variables in [0, ub]; their indices."""
        idx = np.arange(self.n, self.n + size)
        self.ub.append(np.broadcast_to(np.asarray(ub, dtype=float), (size,)))
        self.integer.append(np.full(size, 1 if integer else 0))
        self.n += size
        return idx

    def rows(self, n_rows: int, r: np.ndarray, c: np.ndarray, v: np.ndarray | float, hi: np.ndarray | float) -> None:
        """Add ``n_rows`` rows sum_k v_k x_(c_k) <= hi (entries at local row r_k)."""
        r = np.asarray(r, dtype=np.int64)
        self.r.append(r + self.m)
        self.c.append(np.asarray(c, dtype=np.int64))
        self.v.append(np.broadcast_to(np.asarray(v, dtype=float), r.shape))
        self.hi.append(np.broadcast_to(np.asarray(hi, dtype=float), (n_rows,)))
        self.m += n_rows

    def matrix(self) -> sparse.csr_matrix:
        return sparse.csr_matrix((np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
                                 shape=(self.m, self.n))

    def row_upper(self) -> np.ndarray:
        return np.concatenate(self.hi)

    def var_upper(self) -> np.ndarray:
        return np.concatenate(self.ub)

    def integrality(self) -> np.ndarray:
        return np.concatenate(self.integer)


def _highs_max(cost: np.ndarray, A: sparse.csr_matrix, row_hi: np.ndarray, lb: np.ndarray, ub: np.ndarray,
               integrality: np.ndarray, time_limit: float) -> dict:
    """max cost x s.t. A x <= row_hi, lb <= x <= ub, integrality, by HiGHS through highspy (rather
    than scipy.optimize.milp, which drops HiGHS's dual bound when the limit strikes before an
    incumbent): status ("optimal" | "time_limit" | "infeasible" | "error"), x, value, dual bound.

    Some HiGHS phases check neither the time limit nor interrupts, and on the large revisit masters
    they overran it by minutes (measured with HiGHS 1.16):

    * the analytic centre (IPX, at the root): on small/ladder-12x2's revisit master (5.2M nonzeros)
      it ran > 300 s past a 90 s limit. Switched off always.
    * presolve (dominated columns, probing): on small/seed-2's revisit master (3.6M nonzeros) it ate
      all of a 120 s limit and the solve ended at 148 s with no bound; without it the root LP takes
      19 s, the solve ends at 121 s with bound 0.2990, and small/seed-5's (1.3M) is proven in 99 s
      where presolve ran out of time. On the smaller masters presolve pays (small/seed-2's plain
      master, 0.6M: 48 s with it, 58 s without), so it goes off only above ``LARGE_MASTER_NNZ``.
    * the root sub-MIP heuristics (RENS, RINS, root reduced-cost): ~37 s silent after the root cuts
      on small/ladder-12x2's revisit master, 12 s past its limit. Off above ``LARGE_MASTER_NNZ``.

    A wall-clock interrupt at ``time_limit`` backs HiGHS's own clock up in the simplex, the IPM and
    the MIP loop; an interrupt is reported as "time_limit"."""
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(time_limit))
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_find_analytic_centre", False)
    if A.nnz > LARGE_MASTER_NNZ:
        for option, value in (("presolve", "off"), ("mip_heuristic_run_rens", False),
                              ("mip_heuristic_run_rins", False), ("mip_heuristic_run_root_reduced_cost", False)):
            h.setOptionValue(option, value)
    deadline = time.perf_counter() + float(time_limit)

    def stop_at_deadline(event) -> None:
        if time.perf_counter() >= deadline:
            event.interrupt()

    for callback in (h.cbSimplexInterrupt, h.cbIpmInterrupt, h.cbMipInterrupt):
        callback.subscribe(stop_at_deadline)
    csc = A.tocsc()
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = A.shape[1], A.shape[0]
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, lb, ub
    lp.row_lower_, lp.row_upper_ = np.full(A.shape[0], -np.inf), row_hi
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = A.shape[1], A.shape[0]
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = csc.indptr, csc.indices, csc.data
    lp.integrality_ = [highspy.HighsVarType.kInteger if k else highspy.HighsVarType.kContinuous for k in integrality]
    lp.sense_ = highspy.ObjSense.kMaximize
    h.passModel(lp)
    h.run()
    ms, info = h.getModelStatus(), h.getInfo()
    status = {highspy.HighsModelStatus.kOptimal: "optimal", highspy.HighsModelStatus.kTimeLimit: "time_limit",
              highspy.HighsModelStatus.kInterrupt: "time_limit",  # only stop_at_deadline interrupts
              highspy.HighsModelStatus.kInfeasible: "infeasible"}.get(ms, "error")
    has_x = info.primal_solution_status >= 2 and status != "infeasible"
    value = float(info.objective_function_value) if has_x else None
    dual = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else None
    if status == "optimal":
        dual = value if dual is None else dual
    return {"status": status, "x": np.asarray(h.getSolution().col_value) if has_x else None, "value": value,
            "dual": dual if status in ("optimal", "time_limit") else None,
            "message": f"HiGHS: {h.modelStatusToString(ms)}"}


def _coo(mat: sparse.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    m = mat.tocoo()
    return m.row, m.col


def revisit_points(inst: CoverageInstance, f3_grid_h: float) -> np.ndarray:
    """Points s_j = Tr + j h3 <= Tm where the revisit relaxation looks for cover (module docstring)."""
    Tm, Tr = float(inst.horizon_h), float(inst.revisit_h)
    return Tr + f3_grid_h * np.arange(int(math.floor((Tm - Tr) / f3_grid_h + 1e-9)) + 1) if Tm > Tr else np.zeros(0)


def revisit_patterns(inst: CoverageInstance, cells: np.ndarray, offs: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P, S * NP) each, for one route's take-off ranges [lo, hi]: the (POI, point) pairs it may cover
    (a visit v with v <= s_j < v + Tr for some take-off in the range) and those it surely visits
    after (v > s_j for every take-off in the range)."""
    S, NP, Tr = inst.n_pois, points.size, float(inst.revisit_h)
    poss = np.zeros((lo.size, S, NP), dtype=bool)
    after = np.zeros((lo.size, S, NP), dtype=bool)
    for k, i in enumerate(cells):
        v_lo, v_hi = lo[:, None] + offs[k], hi[:, None] + offs[k]  # the visit's time range
        poss[:, i, :] |= (points >= v_lo - WINDOW_EPS) & (points < v_hi + Tr + WINDOW_EPS)
        after[:, i, :] |= v_lo > points + WINDOW_EPS
    return poss.reshape(lo.size, S * NP), after.reshape(lo.size, S * NP)


def _max_flights(inst: CoverageInstance, routes: list[Routes], groups: list[list[int]]) -> int:
    """An upper bound on the flights of a plan: an aircraft's take-offs are >= (its shortest flight
    + T^dmin) apart (2.17) within [0, Tm] (2.19)."""
    total = 0
    for rt, members in zip(routes, groups):
        gap = float(rt.duration.min()) + float(inst.ac_dmin[members[0]]) if rt.duration.size else math.inf
        total += len(members) * (int(math.floor(float(inst.horizon_h) / gap)) + 1)
    return max(total, 1)


def time_indexed_bound(inst: CoverageInstance, *, grid_h: float = DEFAULT_GRID_H, time_limit: float = 60.0,
                       max_routes: int = MAX_ROUTES, f3_grid_h: float | None = None) -> dict:
    """Solve the master (module docstring) with HiGHS (highspy); the ws bound (2.36) that
    holds for every feasible plan, the master's own optimum when it was proven, sizes and times.

    ``time_limit`` (s) counts from the call, the enumeration included; on the limit the HiGHS dual
    bound is the bound (still valid), or None when the limit struck before the solve.
    ``f3_grid_h``: step of the revisit relaxation's points (None: f3 <= 0 but for unvisited POIs;
    the revisit patterns then do not split dominance, so the master is smaller and often much faster;
    ``DEFAULT_F3_GRID_H`` is a sensible step).
    :class:`TooLarge` when there are more than ``max_routes`` routes per aircraft group."""
    t0 = time.perf_counter()
    try:
        master = TimeIndexedMaster(inst, grid_h=grid_h, max_routes=max_routes, deadline=t0 + time_limit,
                                   f3_grid_h=f3_grid_h if float(inst.weights[2]) > 0 else None)
    except DeadlinePassed as e:
        return {"ws_bound": None, "master_value": None, "status": "time_limit", "message": str(e), "plan": None,
                "grid_h": grid_h, "time_s": time.perf_counter() - t0}
    out = master.solve("ws", time_limit=time_limit - (time.perf_counter() - t0))
    out["ws_bound"] = out.pop("bound")
    return {**out, **master.size, "time_s": time.perf_counter() - t0}


class TimeIndexedMaster:
    """The master (module docstring), built once and solved for any objective of (2.36), (2.9), (2.11)
    or (2.34) and any epsilon levels f1 >= e1, f2 >= e2: every solve bounds the problem as stated.

    In the master, f1 is its variable (2.9), f2 the chosen columns' visits (2.11) and f3 the revisit
    relaxation: -(Tm - Tr) per POI no chosen column visits, and -h3 per violated cell with
    ``f3_grid_h`` (else f3 <= 0 for every visited POI)."""

    def __init__(self, inst: CoverageInstance, *, grid_h: float = DEFAULT_GRID_H, max_routes: int = MAX_ROUTES,
                 f3_grid_h: float | None = None, deadline: float = math.inf) -> None:
        t0 = time.perf_counter()
        params.number(grid_h, "grid_h", minimum=0.0, strict_minimum=True)
        if f3_grid_h is not None:
            params.number(f3_grid_h, "f3_grid_h", minimum=0.0, maximum=float(inst.revisit_h), strict_minimum=True)
        self.inst = inst
        points = revisit_points(inst, f3_grid_h) if f3_grid_h is not None else np.zeros(0)
        points = points if points.size > 1 else np.zeros(0)
        groups, routes, cols = build_columns(inst, grid_h, max_routes, deadline, points)
        self.groups, self.routes, self.cols = groups, routes, cols
        S, NT = inst.n_pois, inst.n_windows
        Tm = float(inst.horizon_h)
        nc = cols.t_lo.size
        M = _Master()
        self.lam = M.var(nc, [len(groups[g]) for g in cols.group], True)
        y = M.var(S * NT, 1.0, False)  # (2.8)
        self.f1 = M.var(1, S, True)  # (2.9)
        self.vis = M.var(S, 1.0, False)  # POI visited
        lam = self.lam
        # (2.17) relaxed: per group and point P_j, the columns whose certain busy interval [t_hi, busy_end)
        # holds P_j, at most |group|
        n_points = int(math.floor((Tm + EVAL_TOL) / grid_h)) + 2
        for gi, members in enumerate(groups):
            sel = np.flatnonzero(cols.group == gi)
            start = _first_point(cols.t_hi[sel], grid_h)
            stop = np.ceil((cols.busy_end[sel] - POINT_EPS) / grid_h - 1e-12).astype(np.int64)  # P_j < busy_end
            holds = [sel[(start <= j) & (j < stop)] for j in range(n_points)]
            holds = [h for h in holds if h.size > len(members)]
            M.rows(len(holds), np.concatenate([np.full(h.size, r) for r, h in enumerate(holds)] or [np.zeros(0)]),
                   lam[np.concatenate(holds or [np.zeros(0, dtype=np.int64)])], 1.0, float(len(members)))
        # (2.8): y(i, tau) - sum_c cover(c, i tau) lambda_c <= 0
        cr, cc = _coo(cols.cover)
        M.rows(S * NT, np.concatenate([np.arange(S * NT), cc]), np.concatenate([y, lam[cr]]),
               np.concatenate([np.ones(S * NT), -np.ones(cr.size)]), 0.0)
        # (2.9): f1 - sum_i y(i, tau) <= 0
        tau = np.arange(NT)
        M.rows(NT, np.concatenate([tau, np.repeat(tau, S)]),
               np.concatenate([np.full(NT, self.f1[0]), y[(np.arange(S)[None, :] * NT + tau[:, None]).ravel()]]),
               np.concatenate([np.ones(NT), -np.ones(NT * S)]), 0.0)
        # vis_i - sum_c visits(c, i) lambda_c <= 0: a POI counts as visited only if a chosen column visits it
        vr, vc = _coo(_visit_rows(cols.cover, S, NT))
        M.rows(S, np.concatenate([np.arange(S), vr]), np.concatenate([self.vis, lam[vc]]),
               np.concatenate([np.ones(S), -np.ones(vr.size)]), 0.0)
        # the f2 level (2.11): -sum_c visits_c lambda_c <= -e2 (right-hand side set per solve)
        self.f2_row = M.m
        M.rows(1, np.zeros(nc), lam, -cols.n_visits, 0.0)
        self.cells = M.var(0, 1.0, False)
        self.h3 = f3_grid_h
        if points.size:
            self.cells = _add_revisit_relaxation(M, inst, routes, groups, cols, lam, points)
        self.M = M
        self.A, self.row_hi, self.var_ub, self.integrality = M.matrix(), M.row_upper(), M.var_upper(), M.integrality()
        self.size = {"n_columns": int(nc), "n_rows": int(M.m), "grid_h": grid_h,
                     "f3_grid_h": f3_grid_h if points.size else None, "build_s": time.perf_counter() - t0}

    def solve(self, objective: str = "ws", eps: dict | None = None, time_limit: float = 60.0) -> dict:
        """Maximise ``objective`` ("ws", "f1", "f2", "f3") subject to f >= ``eps`` (keys f1, f2); the
        bound (valid for every feasible plan at those levels, None when the limit struck first or the
        master is infeasible: then ``status`` is "infeasible", proven), the master's value and its
        solution's (f1, f2, f3) in the master's terms, and its flights as a plan."""
        inst, S = self.inst, self.inst.n_pois
        Tm, Tr = float(inst.horizon_h), float(inst.revisit_h)
        w1, w2, w3 = (float(x) for x in inst.weights)
        c = {"ws": (w1 / S, w2 / inst.f2_norm, w3 / (S * Tr)), "f1": (1.0, 0.0, 0.0), "f2": (0.0, 1.0, 0.0),
             "f3": (0.0, 0.0, 1.0)}[params.choice(objective, "objective", ("ws", "f1", "f2", "f3"))]
        eps = eps or {}
        cost = np.zeros(self.M.n)
        cost[self.f1] = c[0]
        cost[self.lam] = c[1] * self.cols.n_visits
        pen = c[2] * max(Tm - Tr, 0.0)  # f3 holds -(Tm - Tr) (S - sum vis): the constant is added back below
        cost[self.vis] = pen
        if self.cells.size:
            cost[self.cells] = -c[2] * self.h3
        lb = np.zeros(self.M.n)
        lb[self.f1] = math.ceil(float(eps.get("f1", 0.0)) - 1e-9)  # f1 is an integer
        hi = self.row_hi.copy()
        hi[self.f2_row] = -math.ceil(float(eps.get("f2", 0.0)) - 1e-9)  # so is f2
        t0 = time.perf_counter()
        if time_limit <= 0:
            return {"bound": None, "master_value": None, "status": "time_limit", "plan": None, "master_f": None,
                    "message": "the time limit struck before the master solve", "solve_s": 0.0}
        res = _highs_max(cost, self.A, hi, lb, self.var_ub, self.integrality, time_limit)
        const = -pen * S
        bound = None if res["dual"] is None else res["dual"] + const
        value = None if res["x"] is None else res["value"] + const
        status = res["status"]
        plan = master_f = None
        if res["x"] is not None:
            x = res["x"]
            count = np.round(x[self.lam]).astype(int)
            f3 = -max(Tm - Tr, 0.0) * (S - x[self.vis].sum()) - (self.h3 or 0.0) * x[self.cells].sum()
            master_f = [float(round(x[self.f1][0])), float(count @ self.cols.n_visits), float(f3)]
            plan = master_plan(inst, self.groups, self.routes, self.cols, count)
        return {"bound": bound, "master_value": value, "status": status, "message": res["message"], "plan": plan,
                "master_f": master_f, "objective": objective, "eps": dict(eps), "solve_s": time.perf_counter() - t0}


def _add_revisit_relaxation(M: _Master, inst: CoverageInstance, routes: list[Routes], groups: list[list[int]],
                            cols: Columns, lam: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(2.6), (2.34) relaxed on the points s_j (module docstring): the cell [s_j, s_(j+1)] is revisit
    violation of POI i when neither end is covered (no visit in (s - Tr, s]) and a chosen column
    surely visits i after s_(j+1). ``later`` is binary: the chosen columns that surely visit i after
    s_j number at most K (every flight of the plan) times it."""
    S, NP = inst.n_pois, points.size
    poss, after = cols.may_cover_point, cols.visits_after
    K = _max_flights(inst, routes, groups)
    n = S * NP
    u_poss = M.var(n, 1.0, False)
    later = M.var(n, 1.0, True)
    ij = [(i, j) for i in range(S) for j in range(NP - 1)]
    w = M.var(len(ij), 1.0, False)
    pr, pc = _coo(poss)
    M.rows(n, np.concatenate([np.arange(n), pc]), np.concatenate([u_poss, lam[pr]]),
           np.concatenate([np.ones(n), -np.ones(pr.size)]), 0.0)  # u_poss <= possible cover
    qr, qc = _coo(after)
    M.rows(n, np.concatenate([qc, np.arange(n)]), np.concatenate([lam[qr], later]),
           np.concatenate([np.ones(qr.size), np.full(n, -float(K))]), 0.0)  # sure later visits <= K later
    M.rows(len(ij), np.repeat(np.arange(len(ij)), 2),
           np.array([[later[i * NP + j + 1], later[i * NP + j]] for i, j in ij]).ravel(),
           np.tile([1.0, -1.0], len(ij)), 0.0)  # later_ij >= later_(i, j+1)
    M.rows(len(ij), np.repeat(np.arange(len(ij)), 4),
           np.array([[later[i * NP + j + 1], u_poss[i * NP + j], u_poss[i * NP + j + 1], w[k]]
                     for k, (i, j) in enumerate(ij)]).ravel(),
           np.tile([1.0, -1.0, -1.0, -1.0], len(ij)), 0.0)  # w_ij >= later_i(j+1) - u_poss_ij - u_poss_i(j+1)
    return w


def master_plan(inst: CoverageInstance, groups: list[list[int]], routes: list[Routes], cols: Columns,
                count: np.ndarray) -> MissionPlan:
    """A plan from a master solution (``count`` per column): each group's chosen flights in take-off
    order, each to the group's aircraft free the longest, taking off at the start of its range or
    as soon after as (2.17) allows (the earliest schedule leaves the most room to the later flights:
    feasible more often than the middle of the range on the small suite). Often infeasible for the
    problem as stated ((2.18) is not in the master, and the ranges let flights overlap by up to D):
    only the evaluator can say."""
    from airsurv_opt.evaluation.coverage import MissionPlan

    takeoff = [[] for _ in range(inst.n_aircraft)]
    paths = [[] for _ in range(inst.n_aircraft)]
    for gi, members in enumerate(groups):
        chosen = [c for c in np.flatnonzero((cols.group == gi) & (count > 0)) for _ in range(count[c])]
        free = {a: 0.0 for a in members}
        for c in sorted(chosen, key=lambda c: cols.t_lo[c]):
            a = min(free, key=free.get)
            r = cols.route[c]
            t0 = min(max(float(cols.t_lo[c]), free[a]), cols.t_hi[c])
            takeoff[a].append(float(t0))
            paths[a].append([int(i) for i in routes[gi].cells[r] if i >= 0])
            free[a] = t0 + float(routes[gi].duration[r]) + float(inst.ac_dmin[a])
    return MissionPlan(takeoff, paths)


def _visit_rows(cover: sparse.csr_matrix, S: int, NT: int) -> sparse.csr_matrix:
    """(S, nc): 1 where a column visits POI i (covers some window of i: every visit lies in a window)."""
    agg = sparse.kron(sparse.identity(S, format="csr"), np.ones((1, NT)), format="csr")  # (S, S NT)
    return (agg @ cover.T > 0).astype(float).tocsr()
