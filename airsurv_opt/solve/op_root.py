"""The root LP of the undirected OP model with GSEC cutting planes, solved by HiGHS.

:class:`HighsOP` holds the model (:mod:`airsurv_opt.models.op_undirected`) in one ``highspy.Highs``;
:func:`root_cutting_planes` runs rounds of fractional GSEC separation (:mod:`op_separation`) on its LP
relaxation until none is violated, and returns the LP bound, the cuts and the LP's reduced costs, which
bound-driven elimination (:mod:`op_elimination`) and both exact backends (``bc``, ``highs``) use.  HiGHS's
dual simplex re-optimises from the previous basis after each round of rows, which makes this loop several
times faster than SCIP's root over the same rows.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import highspy
import numpy as np

from airsurv_opt.models.op_undirected import OPModel, Row
from airsurv_opt.solve.op_separation import GSEC, separate


class HighsOP:
    """The undirected OP model held in one ``highspy.Highs`` (HiGHS minimises: costs are −scores)."""

    def __init__(self, model: OPModel):
        self.op = model
        h = self.h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        ncol = model.n_cols
        h.addVars(ncol, model.lower, model.upper)
        h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32), -model.objective)
        self.integrality = np.full(ncol, highspy.HighsVarType.kInteger)
        for row in model.rows:
            self._row(row)
        self.cuts: list[GSEC] = []

    def _row(self, row: Row) -> None:
        self.h.addRow(row.lo, row.hi, len(row.cols), row.cols.astype(np.int32), row.coefs)

    def add_cuts(self, cuts: list[GSEC]) -> None:
        for cut in cuts:
            self._row(self.op.gsec_row(cut.subset, cut.k))
        self.cuts += cuts

    def values(self) -> np.ndarray:
        return np.asarray(self.h.getSolution().col_value)

    def reduced_costs(self) -> np.ndarray:
        """Reduced costs of the maximisation: the LP bound falls by at least −r_j per unit x_j moves
        up from its lower bound (r_j ≤ 0) or by r_j per unit it moves down from its upper bound (r_j ≥ 0)."""
        return -np.asarray(self.h.getSolution().col_dual)

    def set_integer(self, integer: bool) -> None:
        kinds = self.integrality if integer else np.full(len(self.integrality), highspy.HighsVarType.kContinuous)
        self.h.changeColsIntegrality(len(kinds), np.arange(len(kinds), dtype=np.int32), kinds)

    def set_start(self, route: list[int]) -> None:
        col = self.op.start_values(route)
        if col is None:
            return
        sol = highspy.HighsSolution()
        sol.col_value = list(col)
        self.h.setSolution(sol)


@dataclass(frozen=True)
class RootLP:
    """The root LP after the cutting-plane loop (``solved`` False: interrupted, ``bound`` is then the
    last solved round's, or the sum of all scores if none was solved)."""

    bound: float  # including the start/end score
    solved: bool
    values: np.ndarray  # column values of the last solved LP (empty if none)
    reduced_costs: np.ndarray  # of the maximisation, see HighsOP.reduced_costs
    cuts: list[GSEC]
    rounds: int
    time_s: float


def root_cutting_planes(model: HighsOP, deadline: float, max_rounds: int = 200) -> RootLP:
    """GSEC rounds on ``model``'s LP relaxation until none is violated, ``max_rounds`` or ``deadline``
    (a ``time.perf_counter()`` value)."""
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
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            solved = False
            break  # interrupted: an unfinished LP gives no bound
        bound = min(bound, base - h.getInfo().objective_function_value)
        values, reduced = model.values(), model.reduced_costs()
        cuts = separate(op.graph, *op.point(values), fractional=True)
        solved = not cuts
        if solved:
            break
        model.add_cuts(cuts)
    return RootLP(bound, solved, values, reduced, list(model.cuts), rounds, time.perf_counter() - t0)
