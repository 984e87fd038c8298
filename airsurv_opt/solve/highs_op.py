"""Exact OP by HiGHS: a cut-and-resolve loop on the undirected model.

highspy 1.16 exposes no way to add lazy constraints or user cuts during the MIP
search (``kCallbackMipDefineLazyConstraints`` is registered but never called, and
the callback input has no cut fields; checked in ``tests/test_op_exact.py``), so the
HiGHS backend cannot host a branch-and-cut. It runs the proven-exact equivalent:

1. root cutting planes: rounds of fractional GSEC separation (components and
   max-flow min cuts, :mod:`op_separation`) on the LP relaxation;
2. MIP solve (HiGHS branch-and-bound, warm-started from the best known route);
   components of the integer solution that miss the depot give violated GSECs,
   which are added before the next MIP solve; stop when the MIP optimum has none.

The final MIP optimum satisfies all GSECs, so it is optimal for the OP; its bound is
valid throughout because every added row is a valid inequality.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import highspy
import numpy as np

from airsurv_opt import params
from airsurv_opt.evaluation.orienteering import no_customer_result, op_result
from airsurv_opt.instances.orienteering import OPInstance
from airsurv_opt.models.op_undirected import build_op_undirected
from airsurv_opt.solve.op_root import HighsOP, root_cutting_planes
from airsurv_opt.solve.op_separation import separate

if TYPE_CHECKING:
    from airsurv_opt.result import Result


def solve_op_highs(
    inst: OPInstance,
    *,
    time_limit: float = 60.0,
    mip_gap: float = 0.0,
    warm_start: list[int] | None = None,
    max_root_rounds: int = 200,
    method: str = "highs",
) -> Result:
    """Solve the OP exactly with HiGHS by root cuts and MIP re-solves (module docstring)."""
    time_limit = params.time_limit(time_limit)  # SCIP and HiGHS refuse inf / nan with a traceback
    mip_gap = params.number(mip_gap, "mip_gap", minimum=0.0)
    t0 = time.perf_counter()
    op = build_op_undirected(inst)
    graph, base = op.graph, op.graph.base_score
    if graph.trivial:
        return no_customer_result(inst, method=method, solver="highs", bound=base,
                                  time_s=time.perf_counter() - t0)
    model = HighsOP(op)
    h = model.h
    version = h.version()
    remaining = lambda: time_limit - (time.perf_counter() - t0)  # noqa: E731
    root = root_cutting_planes(model, t0 + time_limit, max_rounds=max_root_rounds)
    root_bound, rounds = root.bound, root.rounds
    model.set_integer(True)
    h.setOptionValue("mip_rel_gap", mip_gap)
    best_route, best_bound, status, mip_solves = None, root_bound, "time_limit", 0
    incumbent = warm_start
    while remaining() > 0:
        h.setOptionValue("time_limit", max(remaining(), 0.01))
        if incumbent:
            model.set_start(incumbent)
        ms = model.run()
        mip_solves += 1
        info = h.getInfo()
        if ms == highspy.HighsModelStatus.kInfeasible:
            status = "infeasible"
            break
        if info.primal_solution_status < 2:  # no integer point yet
            best_bound = min(best_bound, base - info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else best_bound
            break
        values = model.values()
        best_bound = min(best_bound, base - info.mip_dual_bound)
        cuts = separate(graph, *op.point(values), fractional=False)
        if cuts:
            model.add_cuts(cuts)
            continue
        best_route = op.route(values)
        status = "optimal" if ms == highspy.HighsModelStatus.kOptimal else "time_limit"
        if ms == highspy.HighsModelStatus.kOptimal and mip_gap > 0:
            status = "feasible"
        break
    if best_route is None and warm_start:
        best_route = warm_start
    return op_result(
        inst, method=method, solver="highs", solver_version=version, route=best_route, status=status,
        bound=best_bound if status != "infeasible" else None, time_s=time.perf_counter() - t0,
        stats={"root_rounds": rounds, "root_bound": root_bound, "mip_solves": mip_solves, "gsec_cuts": len(model.cuts),
               "edges": len(graph.edges), "points": len(graph.nodes)},
    )
