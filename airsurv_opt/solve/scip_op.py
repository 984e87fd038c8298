"""Branch-and-cut for the OP in SCIP (pyscipopt): GSECs in a constraint handler.

With a feasible warm start (the heuristic's route, value z*) the search is preceded by the root of
Kobeaga et al. (2023)'s revisited branch-and-cut:

1. the root LP with GSEC cutting planes in HiGHS, on a sparse edge set with pricing
   (:mod:`op_root`; exact separation by Gomory–Hu trees, :mod:`op_separation`);
2. bound-driven elimination (:mod:`op_elimination`): every edge and customer that no route better
   than z* can use is dropped, columns every such route uses are fixed to 1; if the root bound is
   already below z* + δ (δ the scores' granularity), z* is proven optimal here;
3. SCIP on the restricted model with the root's tight GSECs as rows and the objective limit
   z* + δ/2: it looks only for better routes; if it finds none, z* is optimal.

SCIP does the branching, node LPs, its own cuts and conflict analysis (lighter settings when the root gap
is small, :data:`FAST_SETTINGS`), and prunes by
objective integrality when the scores are integers; the constraint handler separates GSECs on
fractional LP points at every node and enforces them on integer points, so the tree search is a real
branch-and-cut.  Measured effect of each step: ``benchmarks/results/oplib.md`` and the note of issue 19.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
import pyscipopt
from pyscipopt import SCIP_PARAMSETTING, SCIP_RESULT, Conshdlr, ExprCons, quicksum

from airsurv_opt import params
from airsurv_opt.evaluation.orienteering import evaluate_op, no_customer_result, op_result
from airsurv_opt.instances.orienteering import OPInstance
from airsurv_opt.models.op_undirected import OPModel, Row, build_op_undirected
from airsurv_opt.solve.op_elimination import carried_cuts
from airsurv_opt.solve.op_elimination import eliminate as eliminate_by_bound
from airsurv_opt.solve.op_root import HighsOP, root_cutting_planes, sparse_edges
from airsurv_opt.solve.op_separation import GSEC, separate

if TYPE_CHECKING:
    from airsurv_opt.result import Result

Y_BRANCH_PRIORITY = 10
#: Nearest neighbours per point whose edges start the root LP (the rest are priced in).
SPARSE_NEIGHBOURS = 10
#: SCIP settings for a small root gap, measured on OPLib (benchmarks/results/oplib.md): the aggregation
#: separator (c-MIR, flow and knapsack covers over row aggregations) and the linear handler's separation
#: cost most of the root time and moved the bound little; strong branching (reliability branching's
#: default) took over half of the search's time for fewer nodes than pseudo-cost branching saves
#: (rat99-gen3, root gap 6 %: 39 s → 15 s).  With a large root gap SCIP's defaults win: set_64_1_35
#: (gap 11 %) 983 nodes / 46 s with these, 205 nodes / 15.5 s with the defaults.
FAST_SETTINGS = {"separating/aggregation/freq": -1, "constraints/linear/sepafreq": -1,
                 "branching/pscost/priority": 100_000}
#: The largest relative root gap (root bound − incumbent)/incumbent for which FAST_SETTINGS are used.
FAST_SETTINGS_MAX_GAP = 0.08


def _side(value: float) -> float | None:
    return None if np.isinf(value) else value


class _GsecHandler(Conshdlr):
    def __init__(self, model: OPModel, cols):
        super().__init__()
        self.op, self.cols = model, cols
        self.n_cuts = 0
        self.n_sepa_calls = 0

    def _point(self, sol):
        m = self.model
        return self.op.point(np.fromiter((m.getSolVal(sol, v) for v in self.cols), float, len(self.cols)))

    def _add(self, cuts: list[GSEC]) -> bool:
        m = self.model
        for cut in cuts:
            gsec = self.op.gsec_row(cut.subset, cut.k)
            row = m.createEmptyRowUnspec(name=f"gsec{self.n_cuts}", lhs=_side(gsec.lo), rhs=_side(gsec.hi),
                                         local=False, removable=True)
            m.cacheRowExtensions(row)
            for j, c in zip(gsec.cols, gsec.coefs):
                m.addVarToRow(row, self.tcols[j], float(c))
            m.flushRowExtensions(row)
            m.addCut(row, forcecut=True)
            self.n_cuts += 1
        return bool(cuts)

    def _violated(self, sol) -> bool:
        return bool(separate(self.op.graph, *self._point(sol), fractional=False))

    def consinitsol(self, constraints):
        self.tcols = [self.model.getTransformedVar(v) for v in self.cols]

    def conscheck(self, constraints, solution, checkintegrality, checklprows, printreason, completely):
        return {"result": SCIP_RESULT.INFEASIBLE if self._violated(solution) else SCIP_RESULT.FEASIBLE}

    def consenfolp(self, constraints, nusefulconss, solinfeasible):
        cuts = separate(self.op.graph, *self._point(None), fractional=False)
        return {"result": SCIP_RESULT.SEPARATED if self._add(cuts) else SCIP_RESULT.FEASIBLE}

    def consenfops(self, constraints, nusefulconss, solinfeasible, objinfeasible):
        return {"result": SCIP_RESULT.INFEASIBLE if self._violated(None) else SCIP_RESULT.FEASIBLE}

    def conssepalp(self, constraints, nusefulconss):
        self.n_sepa_calls += 1
        cuts = separate(self.op.graph, *self._point(None), fractional=True)
        return {"result": SCIP_RESULT.SEPARATED if self._add(cuts) else SCIP_RESULT.DIDNOTFIND}

    def conslock(self, constraint, locktype, nlockspos, nlocksneg):
        for v in self.cols:
            self.model.addVarLocks(v, nlockspos + nlocksneg, nlockspos + nlocksneg)


def _constraint(row: Row, cols) -> ExprCons:
    expr = quicksum(float(c) * cols[j] for j, c in zip(row.cols, row.coefs))
    return ExprCons(expr, lhs=_side(row.lo), rhs=_side(row.hi))


def _build(model: OPModel, cuts: list[GSEC]):
    """The description as a pyscipopt.Model (maximise), with ``cuts`` (GSECs of the root LP) as removable
    rows; returns it and its columns."""
    m = pyscipopt.Model(f"op-{model.graph.inst.name}")
    cols = [
        m.addVar(name, vtype="B" if (lo, up) == (0, 1) else "I", lb=float(lo), ub=float(up), obj=float(c))
        for name, lo, up, c in zip(model.names, model.lower, model.upper, model.objective)
    ]
    m.setMaximize()
    for row in model.rows:
        m.addCons(_constraint(row, cols), name=row.name)
    for n, cut in enumerate(cuts):
        m.addCons(_constraint(model.gsec_row(cut.subset, cut.k), cols), name=f"root_gsec{n}", removable=True)
    for j in model.y_col.values():  # branching on points first
        m.chgVarBranchPriority(cols[j], Y_BRANCH_PRIORITY)
    if np.allclose(model.objective, np.round(model.objective)):
        m.setObjIntegral()  # a node is pruned once its bound is below the incumbent + 1
    return m, cols


def _set_parameters(m, time_left: float, mip_gap: float, verbose: bool, fast: bool) -> None:
    m.setPresolve(SCIP_PARAMSETTING.OFF)  # keep variables active: the handler's rows use them
    m.setParam("limits/time", max(time_left, 0.1))
    m.setParam("limits/gap", mip_gap)
    m.setParam("parallel/maxnthreads", 1)
    for name, value in (FAST_SETTINGS if fast else {}).items():
        m.setParam(name, value)
    if not verbose:
        m.hideOutput()


def solve_op_scip(
    inst: OPInstance,
    *,
    time_limit: float = 60.0,
    mip_gap: float = 0.0,
    warm_start: list[int] | None = None,
    verbose: bool = False,
    method: str = "scip",
    eliminate: bool = True,
) -> Result:
    """Solve the OP to proven optimality (or the time limit) by SCIP branch-and-cut (module docstring);
    with a feasible ``warm_start`` and ``eliminate``, after the HiGHS root and bound-driven elimination."""
    time_limit = params.time_limit(time_limit)  # SCIP and HiGHS refuse inf / nan with a traceback
    mip_gap = params.number(mip_gap, "mip_gap", minimum=0.0)
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    model = build_op_undirected(inst)
    graph, base = model.graph, model.graph.base_score
    if graph.trivial:
        return no_customer_result(inst, method=method, solver="scip", bound=base,
                                  time_s=time.perf_counter() - t0)
    done = lambda route, status, bound, stats, claimed=None: op_result(  # noqa: E731
        inst, method=method, solver="scip", solver_version=str(pyscipopt.Model().version()), route=route,
        status=status, bound=bound, time_s=time.perf_counter() - t0, claimed_objective=claimed,
        stats={"edges": len(graph.edges), "points": len(graph.nodes), **stats})
    incumbent = _value(inst, model, warm_start)
    cuts, limit, stats, fast = [], None, {}, False
    if incumbent is not None and eliminate:
        root = root_cutting_planes(HighsOP(model, sparse_edges(model, SPARSE_NEIGHBOURS, warm_start)), deadline)
        elim = eliminate_by_bound(model, root, incumbent)
        stats = {"root_bound": root.bound, "root_lp_rounds": root.rounds, "root_lp_s": round(root.time_s, 3),
                 "root_lp_columns": root.columns,
                 "root_cuts": len(root.cuts), "edges_dropped": elim.edges_dropped,
                 "customers_dropped": elim.customers_dropped, "fixed_to_one": elim.fixed_to_one}
        if elim.proven or elim.model.graph.trivial:
            return done(warm_start, "optimal", incumbent, {**stats, "nodes": 0, "gsec_cuts": len(root.cuts)})
        if time.perf_counter() >= deadline:
            return done(warm_start, "time_limit", max(root.bound, incumbent), {**stats, "nodes": 0})
        model, limit = elim.model, elim.limit
        cuts = carried_cuts(root.cuts, model)
        fast = root.bound - incumbent <= FAST_SETTINGS_MAX_GAP * max(1.0, abs(incumbent))
        stats["scip_settings"] = "fast" if fast else "default"
    m, cols = _build(model, cuts)
    hdlr = _GsecHandler(model, cols)
    m.includeConshdlr(hdlr, "gsec", "generalized subtour elimination", sepapriority=100, enfopriority=-10,
                      chckpriority=-10, sepafreq=1, needscons=False)
    _set_parameters(m, deadline - time.perf_counter(), mip_gap, verbose, fast)
    if limit is not None:
        m.setObjlimit(limit - base)  # only routes better than the incumbent: the restricted model's scope
    elif warm_start:
        _add_warm_start(m, model, cols, warm_start)
    m.optimize()
    status = m.getStatus()
    res_status = {"optimal": "optimal", "timelimit": "time_limit", "infeasible": "infeasible",
                  "gaplimit": "feasible"}.get(status, "feasible")
    route, bound, claimed = None, _finite(m.getDualbound(), base), None
    # SCIP keeps the solutions its heuristics find below the objective limit too: only better ones count
    if m.getNSols() > 0 and (limit is None or m.getObjVal() + base > limit):
        sol = m.getBestSol()
        route = model.route(np.array([m.getSolVal(sol, v) for v in cols]))
        claimed = m.getObjVal() + base
    elif limit is not None:  # nothing better than the incumbent in the explored tree
        route = warm_start
        res_status = "optimal" if status == "infeasible" else res_status
        if status == "infeasible":
            bound = incumbent
        else:  # SCIP's bound covers the improving routes only, and only once its root LP is solved
            scip = bound if bound is not None and m.getNNodes() >= 1 else np.inf
            bound = min(stats["root_bound"], max(incumbent, scip))
    if res_status == "optimal" and route is None:
        res_status = "error"
    stats = {**stats, "nodes": m.getNNodes(), "gsec_cuts": hdlr.n_cuts + len(cuts), "scip_status": status,
             "root_bound": stats.get("root_bound", _finite(m.getDualboundRoot(), base))}  # the HiGHS root's if run
    return done(route, res_status, None if res_status == "infeasible" else bound, stats, claimed)


def _value(inst: OPInstance, model: OPModel, route: list[int] | None) -> float | None:
    """The evaluator's value of ``route`` when it is feasible and uses only edges of the model; else None."""
    if not route or model.start_values(route) is None:
        return None
    ev = evaluate_op(inst, route)
    return ev.objective if ev.feasible else None


def _finite(value: float, base: float) -> float | None:
    """SCIP reports ±1e20 for 'no bound'; None then."""
    return None if abs(value) >= 1e19 else value + base


def _add_warm_start(m, model: OPModel, cols, route: list[int]) -> bool:
    values = model.start_values(route)
    if values is None:
        return False
    sol = m.createSol()
    for v, value in zip(cols, values):
        m.setSolVal(sol, v, value)
    return m.addSol(sol)
