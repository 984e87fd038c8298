"""The root LP of the undirected OP model with GSEC cutting planes, solved by HiGHS.

:class:`HighsOP` holds the model (:mod:`airsurv_opt.models.op_undirected`) in one ``highspy.Highs``;
:func:`root_cutting_planes` runs rounds of fractional GSEC separation (:mod:`op_separation`) on its LP
relaxation until none is violated, and returns the LP bound, the cuts and the LP's reduced costs, which
bound-driven elimination (:mod:`op_elimination`) and both exact backends (``bc``, ``highs``) use.  HiGHS's
dual simplex re-optimises from the previous basis after each round of rows, which makes this loop several
times faster than SCIP's root over the same rows.  For ``bc`` the LP starts on a sparse edge set (nearest
neighbours, :func:`sparse_edges`) and prices the other edges in from the duals, as Concorde does for the
TSP; GSEC rows that are slack at an LP optimum are deleted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import highspy
import numpy as np

from airsurv_opt.models.op_undirected import OPModel, Row
from airsurv_opt.solve.op_separation import GSEC, separate

#: GSECs added per round of the root loop, most violated first (components first).
MAX_CUTS_PER_ROUND = 60
#: Edge columns priced into a sparse root LP per round, most improving first.
MAX_PRICED_PER_ROUND = 400


class HighsOP:
    """The undirected OP model held in one ``highspy.Highs`` (HiGHS minimises: costs are −scores).

    ``edges``: the edge columns the LP starts with (all when None); the others are priced in by
    :meth:`price` from the duals.  Every vector in and out is over the model's full column space."""

    def __init__(self, model: OPModel, edges: np.ndarray | None = None):
        self.op = model
        h = self.h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        m = model.n_edges
        active = np.ones(model.n_cols, dtype=bool)
        if edges is not None:
            active[:m] = False
            active[np.asarray(edges, dtype=np.int64)] = True
        self.cols = np.nonzero(active)[0]  # model column of each HiGHS column
        self.pos = np.full(model.n_cols, -1, dtype=np.int64)
        self.pos[self.cols] = np.arange(len(self.cols))
        h.addVars(len(self.cols), model.lower[self.cols], model.upper[self.cols])
        h.changeColsCost(len(self.cols), np.arange(len(self.cols), dtype=np.int32), -model.objective[self.cols])
        self._add_rows(list(model.rows))
        self.solution: dict[str, np.ndarray] = {}  # of the last run
        self.cuts: list[GSEC] = []  # the GSEC rows of the LP, in row order after ``model.rows``
        self._cut_lo, self._cut_hi = np.empty(0), np.empty(0)
        self._cut_members = np.zeros((0, model.graph.inst.n), dtype=bool)
        self._cut_inner = np.zeros(0, dtype=bool)  # x(E(S)) form (else x(δ(S)))
        node_row = {int(v): i for i, v in enumerate(model.graph.nodes)}  # the degree rows come first
        self._deg_rows = np.array([[node_row[int(a)], node_row[int(b)]] for a, b in model.graph.edges],
                                  dtype=np.int64).reshape(-1, 2)
        self._budget_row = len(model.graph.nodes)

    def _add_rows(self, rows: list[Row]) -> None:
        """``rows`` (over model columns) in one call, restricted to the columns in the LP."""
        if not rows:
            return
        cols, coefs = [], []
        for r in rows:
            keep = self.pos[r.cols] >= 0
            cols.append(self.pos[r.cols[keep]])
            coefs.append(r.coefs[keep])
        starts = np.cumsum([0] + [len(c) for c in cols[:-1]]).astype(np.int32)
        self.h.addRows(len(rows), np.array([r.lo for r in rows]), np.array([r.hi for r in rows]),
                       int(sum(len(c) for c in cols)), starts, np.concatenate(cols).astype(np.int32),
                       np.concatenate(coefs))

    def add_cuts(self, cuts: list[GSEC]) -> None:
        """The GSEC rows of ``cuts`` (HiGHS adds rows one by one several times slower than in one call)."""
        rows = [self.op.gsec_row(cut.subset, cut.k) for cut in cuts]
        self._add_rows(rows)
        self.cuts += cuts
        self._cut_lo = np.concatenate([self._cut_lo, [r.lo for r in rows]])
        self._cut_hi = np.concatenate([self._cut_hi, [r.hi for r in rows]])
        members = np.zeros((len(cuts), self.op.graph.inst.n), dtype=bool)
        for t, cut in enumerate(cuts):
            members[t, list(cut.subset)] = True
        self._cut_members = np.vstack([self._cut_members, members])
        self._cut_inner = np.concatenate([self._cut_inner, [np.isfinite(r.hi) for r in rows]])

    def drop_slack_cuts(self, tol: float = 1e-6) -> int:
        """Delete the GSEC rows that are slack with a zero dual at the current LP optimum (they are found
        again if violated later): keeps the LP small.  Returns how many went."""
        first = len(self.op.rows)
        value, dual = self.solution["row_value"][first:], self.solution["row_dual"][first:]
        tight = (np.abs(dual) > 1e-9) | (np.minimum(np.abs(value - self._cut_lo), np.abs(value - self._cut_hi)) <= tol)
        slack = np.nonzero(~tight)[0]
        if len(slack) == 0:
            return 0
        self.h.deleteRows(len(slack), (first + slack).astype(np.int32))
        keep = ~np.isin(np.arange(len(self.cuts)), slack)
        self.cuts = [c for c, k in zip(self.cuts, keep) if k]
        self._cut_lo, self._cut_hi = self._cut_lo[keep], self._cut_hi[keep]
        self._cut_members, self._cut_inner = self._cut_members[keep], self._cut_inner[keep]
        return len(slack)

    def values(self) -> np.ndarray:
        full = np.zeros(self.op.n_cols)
        full[self.cols] = self.solution["col_value"]
        return full

    def _cut_coefs(self, edges: np.ndarray) -> np.ndarray:
        """Coefficients (cuts × edges, 0/1) of ``edges`` in the GSEC rows of the LP."""
        a, b = self.op.graph.edges[edges, 0], self.op.graph.edges[edges, 1]
        in_a, in_b = self._cut_members[:, a], self._cut_members[:, b]
        return np.where(self._cut_inner[:, None], in_a & in_b, in_a != in_b)

    def edge_reduced_costs(self, edges: np.ndarray) -> np.ndarray:
        """Reduced costs (maximisation) of edge columns from the row duals, whether in the LP or not:
        r_j = π_a + π_b + d_j π_budget + Σ_cuts a_cj π_c (HiGHS: c_j − Σ_i a_ij π_i for the minimisation, and
        c_j = 0 on edges).  The cut sum through n × n matrices: with M the cuts' membership, an x(E(S)) cut
        contributes (Mᵀ diag π M)[a, b], an x(δ(S)) cut v_a + v_b − 2 (Mᵀ diag π M)[a, b] with v = Mᵀ π."""
        pi = self.solution["row_dual"]
        a, b = self.op.graph.edges[edges, 0], self.op.graph.edges[edges, 1]
        pc = pi[len(self.op.rows):]
        m = self._cut_members.astype(float)
        inner, bnd = np.where(self._cut_inner, pc, 0.0), np.where(self._cut_inner, 0.0, pc)
        q_inner, q_bnd, v = (m.T * inner) @ m, (m.T * bnd) @ m, m.T @ bnd
        cut_sum = q_inner[a, b] + v[a] + v[b] - 2 * q_bnd[a, b]
        return pi[self._deg_rows[edges]].sum(axis=1) + self.op.graph.cost[edges] * pi[self._budget_row] + cut_sum

    def run(self) -> highspy.HighsModelStatus:
        """Solve the LP/MIP; the solution's arrays are fetched once into :attr:`solution`."""
        self.h.run()
        sol = self.h.getSolution()
        self.solution = {k: np.asarray(getattr(sol, k)) for k in ("col_value", "col_dual", "row_value", "row_dual")}
        return self.h.getModelStatus()

    def reduced_costs(self) -> np.ndarray:
        """Reduced costs of the maximisation: the LP bound falls by at least −r_j per unit x_j moves
        up from its lower bound (r_j ≤ 0) or by r_j per unit it moves down from its upper bound (r_j ≥ 0);
        for the edge columns not in the LP from the row duals (:meth:`edge_reduced_costs`)."""
        full = np.zeros(self.op.n_cols)
        out = np.nonzero(self.pos[: self.op.n_edges] < 0)[0]
        if len(out):
            full[out] = self.edge_reduced_costs(out)
        full[self.cols] = -self.solution["col_dual"]
        return full

    def price(self, reduced: np.ndarray, limit: int, tol: float = 1e-7) -> int:
        """Add the edge columns not in the LP whose reduced cost is > ``tol`` (improving), best first, at
        most ``limit``; returns how many."""
        out = np.nonzero(self.pos[: self.op.n_edges] < 0)[0]
        cand = out[reduced[out] > tol]
        cand = cand[np.argsort(-reduced[cand], kind="stable")][:limit]
        if len(cand) == 0:
            return 0
        first = len(self.op.rows)
        coef = self._cut_coefs(cand)
        starts, index, value = [], [], []
        for t, j in enumerate(cand):
            starts.append(len(index))
            cut_rows = first + np.nonzero(coef[:, t])[0]
            index += [*self._deg_rows[j], self._budget_row, *cut_rows]
            value += [1.0, 1.0, float(self.op.graph.cost[j])] + [1.0] * len(cut_rows)
        self.h.addCols(len(cand), np.zeros(len(cand)), self.op.lower[cand], self.op.upper[cand], len(index),
                       np.array(starts, dtype=np.int32), np.array(index, dtype=np.int32), np.array(value))
        self.cols = np.concatenate([self.cols, cand])
        self.pos[cand] = np.arange(len(self.cols) - len(cand), len(self.cols))
        return len(cand)

    def set_integer(self, integer: bool) -> None:
        kind = highspy.HighsVarType.kInteger if integer else highspy.HighsVarType.kContinuous
        n = len(self.cols)
        self.h.changeColsIntegrality(n, np.arange(n, dtype=np.int32), np.full(n, kind))

    def set_start(self, route: list[int]) -> None:
        col = self.op.start_values(route)
        if col is None or (col[self.pos < 0] != 0).any():
            return
        sol = highspy.HighsSolution()
        sol.col_value = list(col[self.cols])
        self.h.setSolution(sol)


@dataclass(frozen=True)
class RootLP:
    """The root LP after the cutting-plane (and pricing) loop.  ``bound`` is valid for the full model in
    any case: the LP value plus Σ max(0, r_j) u_j over the edges not priced in (a Lagrangian bound from
    the LP's duals), the smallest over the rounds; the sum of all scores if no LP was solved."""

    bound: float  # including the start/end score
    solved: bool  # no violated GSEC and no improving column left
    values: np.ndarray  # column values of the last solved LP (empty if none)
    reduced_costs: np.ndarray  # of the maximisation, see HighsOP.reduced_costs
    cuts: list[GSEC]  # the GSEC rows of the LP at the end
    rounds: int
    time_s: float
    columns: int = 0  # edge columns in the LP at the end


def sparse_edges(model: OPModel, neighbours: int, route: list[int] | None = None) -> np.ndarray:
    """The edges to each kept point's ``neighbours`` nearest kept points, every edge at the start and the
    end, and ``route``'s edges: the LP's first columns (Concorde's way for the TSP)."""
    g = model.graph
    dist = g.inst.dist[np.ix_(g.nodes, g.nodes)].astype(float)
    np.fill_diagonal(dist, np.inf)
    near = np.argsort(dist, axis=1)[:, :neighbours]
    pairs = {(int(g.nodes[i]), int(g.nodes[j])) for i in range(len(g.nodes)) for j in near[i]}
    if route:
        pairs |= set(zip(route[:-1], route[1:]))
    ids = {g.edge_id(a, b) for a, b in pairs} - {None}
    at_ends = np.nonzero(np.isin(g.edges, [g.inst.start, g.inst.end]).any(axis=1))[0]
    return np.union1d(np.fromiter(ids, dtype=np.int64), at_ends)


def root_cutting_planes(model: HighsOP, deadline: float, max_rounds: int = 300) -> RootLP:
    """GSEC rounds (and pricing rounds when ``model`` started sparse) on the LP relaxation until nothing is
    violated or improving, ``max_rounds`` or ``deadline`` (a ``time.perf_counter()`` value)."""
    t0 = time.perf_counter()
    op, h = model.op, model.h
    base = op.graph.base_score
    model.set_integer(False)
    bound = base + float(op.objective[op.objective > 0].sum())  # every reachable score: valid before any LP
    values = reduced = np.empty(0)
    solved, rounds = False, 0
    for rounds in range(1, max_rounds + 1):  # noqa: B007  (the count is reported after the loop)
        left = deadline - time.perf_counter()
        if left <= 0:
            break
        h.setOptionValue("time_limit", max(left, 0.01))
        if model.run() != highspy.HighsModelStatus.kOptimal:
            solved = False
            break  # interrupted or infeasible with the columns so far: an unfinished LP gives no bound
        values, reduced = model.values(), model.reduced_costs()
        out = model.pos[: op.n_edges] < 0
        lagrangian = float((np.maximum(reduced[: op.n_edges][out], 0) * op.upper[: op.n_edges][out]).sum())
        bound = min(bound, base - h.getInfo().objective_function_value + lagrangian)
        cuts = separate(op.graph, *op.point(values), fractional=True)
        model.drop_slack_cuts()
        known = {(c.subset, c.k) for c in model.cuts}
        model.add_cuts([c for c in cuts[:MAX_CUTS_PER_ROUND] if (c.subset, c.k) not in known])
        priced = model.price(reduced, MAX_PRICED_PER_ROUND)
        solved = not cuts and not priced
        if solved:
            break
    return RootLP(bound, solved, values, reduced, list(model.cuts), rounds, time.perf_counter() - t0,
                  int((model.pos[: op.n_edges] >= 0).sum()))
