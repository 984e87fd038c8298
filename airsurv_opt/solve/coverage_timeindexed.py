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
* (2.6), (2.34): a visit-sequence flow per POI (with ``f3_grid_h`` = h3). A column's visit to POI i
  goes to node (i, b), b = floor(visit range start / h3); a node's time bounds [lo_n, hi_n] are the
  extreme visit times of every take-off range in it (dropped columns' included). Per POI one unit of
  flow runs from a source through its visited nodes to a sink: into and out of each node as many
  units as the chosen columns put visits there; arc n -> n' (when a visit of n' can follow one of n,
  hi_n' >= lo_n) costs max(lo_n' - hi_n - Tr, 0), source -> n costs max(lo_n - Tr, 0) (the first
  visit, rvt(i, 1)) and source -> sink Tm - Tr (an unvisited POI). A plan's visits of i, in time
  order, are such a path, each arc costing at most its gap's violation, so f3 <= -(the flow's
  cost). A fractional visit carries only its fraction of the unit, the rest pays for what it skips:
  on small/twin-20's one-aircraft half (10 cells) this cut the LP bound from 0.0912 (the earlier
  point-coverage rows) to 0.0446, and its MILP was proven (0.02625) in 148 s instead of 0.0816 left
  after 300 s.

Every feasible plan maps to a feasible choice of columns (each flight to its route and the range
of its take-off) with at least its ws (2.36), so the master's optimum, and the dual bound of a
master solve stopped early, bound ws for the problem as stated: bound scope ``full``. Routes are
enumerated (every sequence of POIs, a POI again only after another one, within T^f): this is for
small instances, and :class:`TooLarge` says when the enumeration passes its cap. A column is
dropped when another one of the same group, first clique point and visit nodes covers a superset
of its (POI, window) pairs with at least as many visits and a busy end no later, which keeps the
optimum.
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
DEFAULT_F3_GRID_H = 0.25  # node width h3 of the visit-sequence flow (h), chosen here
MAX_ROUTES = 300_000  # per aircraft group
WINDOW_EPS = 1e-9  # the evaluator's window tolerance
PIECE_EPS = 2e-7  # half-width of the take-off neighbourhood of a pattern edge (> the evaluator's tolerances)
POINT_EPS = 1e-6  # clique points P_j = j D + POINT_EPS
LARGE_MASTER_NNZ = 1_000_000  # above it, HiGHS's presolve and root sub-MIPs go off (_highs_max)
SETUP_S_PER_NNZ = 0.6e-6  # HiGHS's late end per nonzero, kept back from its limit (_highs_max)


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
    evaluator's tolerance), the (POI, window) pairs it covers ((n_cols, S * NT), CSR) and its visits
    per node of the visit-sequence flow ((n_cols, S * NB), CSR; node i * NB + b: POI i, visits from
    b h3 on, :func:`visit_nodes`), with every node's time bounds (S * NB each; +-inf when empty)."""

    group: np.ndarray
    route: np.ndarray
    t_lo: np.ndarray
    t_hi: np.ndarray
    n_visits: np.ndarray
    busy_end: np.ndarray
    cover: sparse.csr_matrix
    visits: sparse.csr_matrix
    node_lo: np.ndarray
    node_hi: np.ndarray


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
                  f3_grid_h: float | None, deadline: float = math.inf) -> Columns:
    """The undominated columns of one aircraft group (module docstring) with their visit nodes (none
    when ``f3_grid_h`` is None); :class:`DeadlinePassed` at ``deadline`` (a ``time.perf_counter()``
    instant)."""
    S, NT = inst.n_pois, inst.n_windows
    nn = S * n_bins(inst, f3_grid_h) if f3_grid_h is not None else 0
    node_lo, node_hi = np.full(nn, np.inf), np.full(nn, -np.inf)
    K = routes.cells.shape[1] if nn else 0  # no visit nodes without the flow
    parts = {"route": [], "lo": [], "hi": [], "pat": [], "nodes": []}
    for r in range(routes.duration.size):
        if time.perf_counter() > deadline:  # every route: a route of a large instance takes milliseconds
            raise DeadlinePassed("the time limit struck while building the columns")
        keep = routes.cells[r] >= 0
        cells, offs = routes.cells[r][keep], routes.offsets[r][keep]
        lo, hi, pat = route_pieces(inst, cells, offs, float(routes.duration[r]), grid_h)
        nodes = np.full((lo.size, K), -1, dtype=np.int64)
        if nn:
            at = visit_nodes(inst, cells, offs, lo, f3_grid_h)
            nodes[:, :cells.size] = np.sort(at, axis=1)  # the multiset: a key of dominance
            np.minimum.at(node_lo, at, lo[:, None] + offs[None, :])  # bounds: every range, kept or not
            np.maximum.at(node_hi, at, hi[:, None] + offs[None, :])
        for key, val in (("route", np.full(lo.size, r)), ("lo", lo), ("hi", hi), ("pat", pat), ("nodes", nodes)):
            parts[key].append(val)
    if not parts["route"]:
        return Columns(*(np.zeros(0) for _ in range(6)), sparse.csr_matrix((0, S * NT)), sparse.csr_matrix((0, nn)),
                       node_lo, node_hi)
    route, lo, hi, pat, nodes = (np.concatenate(parts[k]) for k in ("route", "lo", "hi", "pat", "nodes"))
    n = routes.n_visits[route].astype(float)
    busy_end = lo + routes.duration[route] + dmin - EVAL_TOL
    # a column stands in for another only with the same first clique point and visit nodes
    key = _first_point(hi, grid_h)
    if nn:
        key = np.unique(np.column_stack([key, nodes]), axis=0, return_inverse=True)[1].ravel()
    keep = _undominated(pat, key, n, busy_end)  # equal patterns first: cheap, and most of the drop
    keep = keep[_not_covered_by_others(pat[keep], key[keep], n[keep], busy_end[keep], deadline=deadline)]
    kept = nodes[keep]
    rows, k = np.nonzero(kept >= 0)
    counts = sparse.csr_matrix((np.ones(rows.size), (rows, kept[rows, k])), shape=(keep.size, nn))
    return Columns(np.full(keep.size, group), route[keep], lo[keep], hi[keep], n[keep], busy_end[keep],
                   sparse.csr_matrix(pat[keep], dtype=float), counts, node_lo, node_hi)


def _first_point(t_hi: np.ndarray, grid_h: float) -> np.ndarray:
    """Index j of the first clique point P_j = j grid_h + POINT_EPS at or after ``t_hi``."""
    return np.maximum(np.ceil((t_hi - POINT_EPS) / grid_h - 1e-12), 0).astype(np.int64)


def _undominated(cover: np.ndarray, first: np.ndarray, n: np.ndarray, dur: np.ndarray) -> np.ndarray:
    """Rows not dominated by another row of the same cover pattern and key ``first`` (at least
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
    """Indices of the rows no other row with the same key ``first`` dominates: a superset of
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
                  deadline: float = math.inf, f3_grid_h: float | None = None
                  ) -> tuple[list[list[int]], list[Routes], Columns]:
    """The aircraft groups (:func:`~airsurv_opt.models.coverage.interchangeable_groups`), their
    routes and all their columns (with visit nodes of width ``f3_grid_h``, none when None)."""
    groups = interchangeable_groups(inst)
    parts, routes = [], []
    for gi, members in enumerate(groups):
        a = members[0]
        routes.append(flight_routes(inst, a, max_routes))
        parts.append(group_columns(inst, routes[-1], gi, float(inst.ac_dmin[a]), grid_h, f3_grid_h, deadline))
    arrays = [np.concatenate([getattr(p, f) for p in parts]) for f in ("group", "route", "t_lo", "t_hi", "n_visits",
                                                                          "busy_end")]
    mats = [sparse.vstack([getattr(p, f) for p in parts]).tocsr() for f in ("cover", "visits")]
    arrays[0], arrays[1] = arrays[0].astype(np.int64), arrays[1].astype(np.int64)
    node_lo = np.min([p.node_lo for p in parts], axis=0)
    node_hi = np.max([p.node_hi for p in parts], axis=0)
    return groups, routes, Columns(*arrays, *mats, node_lo, node_hi)


class _Master:
    """The master MILP as arrays: variables added by blocks, rows as COO triplets."""

    def __init__(self) -> None:
        self.ub, self.integer = [], []
        self.n = 0
        self.r, self.c, self.v, self.lo, self.hi = [], [], [], [], []
        self.m = 0

    def var(self, size: int, ub: float | np.ndarray, integer: bool) -> np.ndarray:
        """Add ``size`` variables in [0, ub]; their indices."""
        idx = np.arange(self.n, self.n + size)
        self.ub.append(np.broadcast_to(np.asarray(ub, dtype=float), (size,)))
        self.integer.append(np.full(size, 1 if integer else 0))
        self.n += size
        return idx

    def rows(self, n_rows: int, r: np.ndarray, c: np.ndarray, v: np.ndarray | float, hi: np.ndarray | float,
             lo: np.ndarray | float = -np.inf) -> None:
        """Add ``n_rows`` rows lo <= sum_k v_k x_(c_k) <= hi (entries at local row r_k)."""
        r = np.asarray(r, dtype=np.int64)
        self.r.append(r + self.m)
        self.c.append(np.asarray(c, dtype=np.int64))
        self.v.append(np.broadcast_to(np.asarray(v, dtype=float), r.shape))
        self.hi.append(np.broadcast_to(np.asarray(hi, dtype=float), (n_rows,)))
        self.lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (n_rows,)))
        self.m += n_rows

    def matrix(self) -> sparse.csr_matrix:
        mat = sparse.csr_matrix((np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
                                shape=(self.m, self.n))
        mat.eliminate_zeros()  # entries that cancel (a node's self-loop in and out)
        return mat

    def row_upper(self) -> np.ndarray:
        return np.concatenate(self.hi)

    def row_lower(self) -> np.ndarray:
        return np.concatenate(self.lo)

    def var_upper(self) -> np.ndarray:
        return np.concatenate(self.ub)

    def integrality(self) -> np.ndarray:
        return np.concatenate(self.integer)


def _highs_max(cost: np.ndarray, A: sparse.csr_matrix, row_hi: np.ndarray, lb: np.ndarray, ub: np.ndarray,
               integrality: np.ndarray, time_limit: float, row_lo: np.ndarray | None = None) -> dict:
    """max cost x s.t. row_lo <= A x <= row_hi (row_lo: -inf by default), lb <= x <= ub, integrality,
    by HiGHS through highspy (rather than scipy.optimize.milp, which drops HiGHS's dual bound when the
    limit strikes before an incumbent): status ("optimal" | "time_limit" | "infeasible" | "error"), x, value, dual bound.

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
    * feasibility jump (before the root LP): on small/ladder-14x2's visit-flow master (296k columns,
      11M nonzeros) a 15 s limit ended after 92 s, 21 s without it. Off above ``LARGE_MASTER_NNZ``.

    HiGHS's setup is not interrupted either: the limit passed to HiGHS is ``time_limit`` less
    ``SETUP_S_PER_NNZ`` per nonzero (those 21 s at 15 s: 5.7 s late on 11M nonzeros).

    A wall-clock interrupt at ``time_limit`` backs HiGHS's own clock up in the simplex, the IPM and
    the MIP loop; an interrupt is reported as "time_limit"."""
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    time_limit = max(float(time_limit) - SETUP_S_PER_NNZ * A.nnz, 1e-3)
    h.setOptionValue("time_limit", time_limit)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_find_analytic_centre", False)
    if A.nnz > LARGE_MASTER_NNZ:
        for option, value in (("presolve", "off"), ("mip_heuristic_run_rens", False),
                              ("mip_heuristic_run_rins", False), ("mip_heuristic_run_root_reduced_cost", False),
                              ("mip_heuristic_run_feasibility_jump", False)):
            h.setOptionValue(option, value)
    deadline = time.perf_counter() + time_limit

    def stop_at_deadline(event) -> None:
        if time.perf_counter() >= deadline:
            event.interrupt()

    for callback in (h.cbSimplexInterrupt, h.cbIpmInterrupt, h.cbMipInterrupt):
        callback.subscribe(stop_at_deadline)
    csc = A.tocsc()
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = A.shape[1], A.shape[0]
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, lb, ub
    lp.row_lower_ = np.full(A.shape[0], -np.inf) if row_lo is None else row_lo
    lp.row_upper_ = row_hi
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


def n_bins(inst: CoverageInstance, f3_grid_h: float) -> int:
    """Nodes per POI of the visit-sequence flow: bins of width h3 over [0, Tm]."""
    return int(math.floor(float(inst.horizon_h) / f3_grid_h + 1e-9)) + 1


def visit_nodes(inst: CoverageInstance, cells: np.ndarray, offs: np.ndarray, lo: np.ndarray,
                f3_grid_h: float) -> np.ndarray:
    """(P, K): the flow node i * NB + b of each visit k of one route for each take-off range starting
    at ``lo`` (b = floor(visit range start / h3), module docstring)."""
    nb = n_bins(inst, f3_grid_h)
    b = np.clip(np.floor((lo[:, None] + offs[None, :]) / f3_grid_h + 1e-9), 0, nb - 1).astype(np.int64)
    return cells[None, :] * nb + b


def time_indexed_bound(inst: CoverageInstance, *, grid_h: float = DEFAULT_GRID_H, time_limit: float = 60.0,
                       max_routes: int = MAX_ROUTES, f3_grid_h: float | None = None) -> dict:
    """Solve the master (module docstring) with HiGHS (highspy); the ws bound (2.36) that
    holds for every feasible plan, the master's own optimum when it was proven, sizes and times.

    ``time_limit`` (s) counts from the call, the enumeration included; on the limit the HiGHS dual
    bound is the bound (still valid), or None when the limit struck before the solve.
    ``f3_grid_h``: node width h3 of the visit-sequence flow (None: f3 <= 0 but for unvisited POIs;
    the visit nodes then do not split dominance, so the master is smaller and often much faster;
    ``DEFAULT_F3_GRID_H`` is a sensible width).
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

    In the master, f1 is its variable (2.9), f2 the chosen columns' visits (2.11) and f3 minus the
    cost of the visit-sequence flow with ``f3_grid_h`` (else -(Tm - Tr) per POI no chosen column
    visits, f3 <= 0 for every visited POI)."""

    def __init__(self, inst: CoverageInstance, *, grid_h: float = DEFAULT_GRID_H, max_routes: int = MAX_ROUTES,
                 f3_grid_h: float | None = None, deadline: float = math.inf) -> None:
        t0 = time.perf_counter()
        params.number(grid_h, "grid_h", minimum=0.0, strict_minimum=True)
        if f3_grid_h is not None:
            params.number(f3_grid_h, "f3_grid_h", minimum=0.0, maximum=float(inst.revisit_h), strict_minimum=True)
        self.inst = inst
        revisit = f3_grid_h is not None and float(inst.horizon_h) > float(inst.revisit_h)
        groups, routes, cols = build_columns(inst, grid_h, max_routes, deadline, f3_grid_h if revisit else None)
        self.groups, self.routes, self.cols = groups, routes, cols
        S, NT = inst.n_pois, inst.n_windows
        Tm = float(inst.horizon_h)
        nc = cols.t_lo.size
        M = _Master()
        self.lam = M.var(nc, [len(groups[g]) for g in cols.group], True)
        y = M.var(S * NT, 1.0, False)  # (2.8)
        self.f1 = M.var(1, S, True)  # (2.9)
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
        # the f2 level (2.11): -sum_c visits_c lambda_c <= -e2 (right-hand side set per solve)
        self.f2_row = M.m
        M.rows(1, np.zeros(nc), lam, -cols.n_visits, 0.0)
        if revisit:  # (2.6), (2.34): violation >= the flow's cost
            self.violation, self.vis = _add_visit_flow(M, inst, cols, lam), None
        else:  # vis_i - sum_c visits(c, i) lambda_c <= 0: a POI counts as visited only if a chosen column visits it
            self.violation, self.vis = None, M.var(S, 1.0, False)
            vr, vc = _coo(_visit_rows(cols.cover, S, NT))
            M.rows(S, np.concatenate([np.arange(S), vr]), np.concatenate([self.vis, lam[vc]]),
                   np.concatenate([np.ones(S), -np.ones(vr.size)]), 0.0)
        self.M = M
        self.A, self.row_lo, self.row_hi = M.matrix(), M.row_lower(), M.row_upper()
        self.var_ub, self.integrality = M.var_upper(), M.integrality()
        self.size = {"n_columns": int(nc), "n_rows": int(M.m), "grid_h": grid_h,
                     "f3_grid_h": f3_grid_h if revisit else None, "build_s": time.perf_counter() - t0}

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
        pen = 0.0
        if self.violation is not None:
            cost[self.violation] = -c[2]
        else:  # f3 holds -(Tm - Tr) (S - sum vis): the constant is added back below
            pen = c[2] * max(Tm - Tr, 0.0)
            cost[self.vis] = pen
        lb = np.zeros(self.M.n)
        lb[self.f1] = math.ceil(float(eps.get("f1", 0.0)) - 1e-9)  # f1 is an integer
        hi = self.row_hi.copy()
        hi[self.f2_row] = -math.ceil(float(eps.get("f2", 0.0)) - 1e-9)  # so is f2
        t0 = time.perf_counter()
        if time_limit <= 0:
            return {"bound": None, "master_value": None, "status": "time_limit", "plan": None, "master_f": None,
                    "message": "the time limit struck before the master solve", "solve_s": 0.0}
        res = _highs_max(cost, self.A, hi, lb, self.var_ub, self.integrality, time_limit, self.row_lo)
        const = -pen * S
        bound = None if res["dual"] is None else res["dual"] + const
        value = None if res["x"] is None else res["value"] + const
        status = res["status"]
        plan = master_f = None
        if res["x"] is not None:
            x = res["x"]
            count = np.round(x[self.lam]).astype(int)
            f3 = (-float(x[self.violation][0]) if self.violation is not None
                  else -max(Tm - Tr, 0.0) * (S - x[self.vis].sum()))
            master_f = [float(round(x[self.f1][0])), float(count @ self.cols.n_visits), float(f3)]
            plan = master_plan(inst, self.groups, self.routes, self.cols, count)
        return {"bound": bound, "master_value": value, "status": status, "message": res["message"], "plan": plan,
                "master_f": master_f, "objective": objective, "eps": dict(eps), "solve_s": time.perf_counter() - t0}


def _add_visit_flow(M: _Master, inst: CoverageInstance, cols: Columns, lam: np.ndarray) -> np.ndarray:
    """(2.6), (2.34) relaxed by the visit-sequence flow (module docstring); the index of the variable
    that is at least the flow's cost, the summed revisit violation's lower bound."""
    S, Tm, Tr = inst.n_pois, float(inst.horizon_h), float(inst.revisit_h)
    used = np.flatnonzero(np.isfinite(cols.node_lo))
    lo, hi, poi = cols.node_lo[used], cols.node_hi[used], used // (cols.node_lo.size // S)
    tail, head = [], []
    for i in range(S):  # arc n -> n' when a visit of n' may follow one of n
        mine = np.flatnonzero(poi == i)
        a, b = np.meshgrid(mine, mine, indexing="ij")
        ok = hi[b] >= lo[a] - WINDOW_EPS
        tail.append(a[ok])
        head.append(b[ok])
    tail, head = np.concatenate(tail), np.concatenate(head)
    nn, na = used.size, tail.size
    arc = M.var(na, np.inf, False)
    start = M.var(nn, 1.0, False)  # source -> node
    end = M.var(nn, 1.0, False)  # node -> sink
    skip = M.var(S, 1.0, False)  # source -> sink: i unvisited
    viol = M.var(1, np.inf, False)
    # one unit leaves each POI's source
    M.rows(S, np.concatenate([poi, np.arange(S)]), np.concatenate([start, skip]), 1.0, 1.0, 1.0)
    # into each node: the chosen columns' visits there
    visits = cols.visits[:, used].tocoo()  # (column, node): visits
    M.rows(nn, np.concatenate([head, np.arange(nn), visits.col]), np.concatenate([arc, start, lam[visits.row]]),
           np.concatenate([np.ones(na + nn), -visits.data]), 0.0, 0.0)
    # out of each node: what came in
    M.rows(nn, np.concatenate([tail, np.arange(nn), head, np.arange(nn)]), np.concatenate([arc, end, arc, start]),
           np.concatenate([np.ones(na + nn), -np.ones(na + nn)]), 0.0, 0.0)
    # violation >= the cost of the flow
    cost = np.concatenate([_positive(lo[head] - hi[tail] - Tr), _positive(lo - Tr),
                           np.full(S, max(Tm - Tr, 0.0)), [-1.0]])
    M.rows(1, np.zeros(cost.size), np.concatenate([arc, start, skip, viol]), cost, 0.0)
    return viol


def _positive(x: np.ndarray) -> np.ndarray:
    """max(x, 0), with rounding noise (|x| <= 1e-9) as 0: HiGHS drops tiny matrix values with a warning."""
    return np.where(x > 1e-9, x, 0.0)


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
