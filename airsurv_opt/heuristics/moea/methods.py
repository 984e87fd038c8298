"""The proposed EA and the comparison methods of §2.6.4-§2.6.6, one entry point.

=========  =====================================================================
method     what runs
=========  =====================================================================
nsga2      proposed EA: NSGA-II on max(f1, f2, f3), custom operators (§2.5)
weighted   weighted-sum MOO: single-objective GA on (2.36) (§2.6.2)
nsga3      NSGA-III on max(f1, f2, f3, -f4) (§2.5.6, four objectives)
method1    NSGA-II without the custom mutation moves (§2.6.5)
method2    one strip-search path per aircraft copied with minimum downtime (§2.6.5)
method3    NSGA-II without Reschedule and without extra wait slots (§2.6.6)
method4    NSGA-II on max(f1, f2) only, no revisit objective (§2.6.6)
obj13      NSGA-II on max(f1, f3) (Table 2.2)
obj23      NSGA-II on max(f2, f3) (Table 2.2)
=========  =====================================================================

Decision making (§2.5.6, ``select``): the final population's plans that satisfy the
revisit constraint (2.20) (f3 = 0) are the candidates when there are any; among the
candidates the largest weighted sum (2.36) wins, ties broken by the smallest distance f4
(2.37) ("feasible-ws", the default). When no plan satisfies (2.20), "min-violation" picks
the plan of least violation (the thesis's w3 >> w1 + w2, for a user who emphasises the
revisit constraint), "feasible-ws" the largest weighted sum. "ws" ignores (2.20) and takes
the largest weighted sum: the MILP's objective, used by the cross-validation. Method-4
drops the revisit constraint, so (2.20) never filters its plans. For methods that drop an
objective, the weights of the remaining f1..f3 are renormalised (chosen here); the
reported f1..f4 always come from the one evaluator.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt import params
from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import (
    MissionPlan,
    decode,
    evaluate_plan,
    weighted_sum,
)
from airsurv_opt.heuristics.moea.chromosome import Context, Plan
from airsurv_opt.heuristics.single_period import SPParams, path_library
from airsurv_opt.instances.coverage import FIRST_WAITS, CoverageInstance
from airsurv_opt.result import Result, Status

if TYPE_CHECKING:
    from pymoo.core.algorithm import Algorithm
    from pymoo.core.problem import Problem
    from pymoo.core.termination import Termination

METHODS = ("nsga2", "weighted", "nsga3", "method1", "method2", "method3", "method4", "obj13", "obj23")
#: every method of ``coverage plan``: the EA's, and beyond the thesis "memetic" (which needs the MILP, a layer
#: above the heuristics, and so runs from :func:`airsurv_opt.solve.coverage_memetic.plan_memetic`) and
#: "patrol" (:func:`airsurv_opt.heuristics.coverage_patrol.plan_patrol`)
PLAN_METHODS = (*METHODS, "memetic", "patrol")
TIMED_METHODS = ("memetic", "patrol")  # the methods of ``coverage plan`` that take a time limit
_OBJECTIVES = {"nsga2": ("f1", "f2", "f3"), "weighted": ("ws",), "nsga3": ("f1", "f2", "f3", "f4"),
               "method1": ("f1", "f2", "f3"), "method3": ("f1", "f2", "f3"), "method4": ("f1", "f2"),
               "obj13": ("f1", "f3"), "obj23": ("f2", "f3")}


def selection_weights(inst: CoverageInstance, method: str) -> tuple[float, float, float]:
    w = np.array(inst.weights, dtype=float)
    keep = {"method4": (1, 1, 0), "obj13": (1, 0, 1), "obj23": (0, 1, 1)}.get(method, (1, 1, 1))
    w = w * np.array(keep)
    return tuple(float(x) for x in w / w.sum())


def strip_plan(inst: CoverageInstance) -> Plan:
    """Method-2 (§2.6.5, after [19]): each AOI goes to the aircraft with the nearest base;
    each aircraft flies one strip-search (boustrophedon) path over its AOIs, nearest AOI
    first, cut where the return to base would exceed T^f; the path is repeated with the
    minimum downtime while it fits before Tm. Assignment and strip direction chosen here."""
    ctx = Context(inst, [[] for _ in range(inst.n_aircraft)], wait=False, fill_tail=False)
    xy = inst.node_xy
    owner = {}
    for e, S in enumerate(inst.aoi_sets):
        c = xy[S].mean(axis=0)
        owner[e] = int(np.argmin([np.hypot(*(xy[b] - c)) for b in inst.ac_base_node]))
    paths, slots, durs = [], [], []
    for a in range(inst.n_aircraft):
        mine = [e for e in owner if owner[e] == a] or [int(np.argmin(
            [inst.dist[inst.ac_base_node[a], S].min() for S in inst.aoi_sets]))]
        pos, path = int(inst.ac_base_node[a]), []
        todo = list(mine)
        while todo:
            e = min(todo, key=lambda e: inst.dist[pos, inst.aoi_sets[e]].min())
            todo.remove(e)
            S = inst.aoi_sets[e]
            cols = np.round(xy[S, 0], 6)
            order = []
            for k, x in enumerate(sorted(set(cols))):
                col = S[cols == x]
                col = col[np.argsort(xy[col, 1])]
                order.extend(col if k % 2 == 0 else col[::-1])
            # start the strips from the end nearer to the current position
            if inst.dist[pos, order[-1]] < inst.dist[pos, order[0]]:
                order = order[::-1]
            for i in order:
                if ctx.dur(a, path + [int(i)]) <= ctx.tf[a] + 1e-9:
                    path.append(int(i))
                else:
                    todo = []
                    break
            if path:
                pos = path[-1]
        d = ctx.dur(a, path)
        pa, sa, da = [], [], []
        t = 0.0
        while path and t + d <= inst.horizon_h + 1e-9:
            pa.append(list(path)); sa.append(0); da.append(d)
            t += d + float(inst.ac_dmin[a])
        paths.append(pa); slots.append(sa); durs.append(da)
    return Plan(paths, slots, durs)


SELECTIONS = ("feasible-ws", "min-violation", "ws")
F3_TOL = 1e-9  # f3 >= -F3_TOL counts as satisfying (2.20)


def choose_plan(inst: CoverageInstance, obj: np.ndarray, weights: Sequence[float] | None, select: str = "feasible-ws",
                revisit: bool = True) -> int:
    """§2.5.6 decision making over rows (f1, f2, f3, f4, ...): the index of the chosen plan
    (see the module docstring for ``select``; ``revisit=False``: (2.20) was removed)."""
    ws = weighted_sum(inst, obj[:, 0], obj[:, 1], obj[:, 2], weights)
    cand = np.ones(len(obj), dtype=bool)
    if revisit and select != "ws":
        ok = obj[:, 2] >= -F3_TOL
        if ok.any():
            cand = ok
        elif select == "min-violation":
            cand = obj[:, 2] >= obj[:, 2].max() - 1e-9
    ws = np.where(cand, ws, -np.inf)
    best = np.flatnonzero(ws >= ws.max() - 1e-12)
    return int(best[np.argmin(obj[best, 3])])


#: smallest population the EA runs with (binary tournaments need pairs of pairs)
MIN_POP = 4


def check_plan_parameters(*, method: str = "nsga2", seed: int = 0, pop_size: int = 1024, max_gen: int = 200,
                          n_last: int = 10, tol: float = 1e-5, p_c: float = 0.7, select: str = "feasible-ws",
                          first_wait: str = "downtime", methods: Sequence[str] = METHODS) -> None:
    """Refuse a bad parameter of :func:`plan_coverage` before any work (one-line :class:`ParameterError`
    naming it and the allowed range); ``methods``: the accepted names (``PLAN_METHODS`` for ``coverage plan``)."""
    params.choice(method, "method", methods)
    params.seed(seed)
    params.integer(pop_size, "pop_size", minimum=MIN_POP)
    params.integer(max_gen, "max_gen", minimum=1)
    params.integer(n_last, "n_last", minimum=1)
    params.number(tol, "tol", minimum=0.0)
    params.probability(p_c, "p_c")
    params.choice(select, "select", SELECTIONS)
    params.choice(first_wait, "first_wait", FIRST_WAITS)


def plan_coverage(inst: CoverageInstance, method: str = "nsga2", *, seed: int = 0, pop_size: int = 1024,
                  max_gen: int = 200, n_last: int = 10, tol: float = 1e-5, p_c: float = 0.7,
                  sp_params: SPParams | None = None, on_generation: Callable[[int, float], None] | None = None,
                  library: list[list[list[int]]] | None = None, select: str = "feasible-ws",
                  first_wait: str = "downtime") -> Result:
    """Plan a mission with ``method``; the returned plan is re-scored by the evaluator.

    ``first_wait``: bound of the wait before the first flight, "downtime" (the thesis's
    chromosome) or "horizon" (an extension; see ``chromosome`` module docstring).

    ``select`` is the decision rule of §2.5.6 (module docstring); the plan the other rule
    "min-violation" / "feasible-ws" would pick is evaluated too, in ``stats["alternative"]``.

    ``library`` (per aircraft, lists of POI paths) replaces Algorithm 1's output, e.g. to
    share one path library between runs; by default Algorithm 1 runs with ``seed``."""
    check_plan_parameters(method=method, seed=seed, pop_size=pop_size, max_gen=max_gen, n_last=n_last, tol=tol,
                          p_c=p_c, select=select, first_wait=first_wait)
    t0 = time.perf_counter()
    weights = selection_weights(inst, method)
    stats: dict = {"weights": weights}
    if method == "method2":
        plan = strip_plan(inst)
        stats.update({"n_gen": 0, "pop_size": 0, "objectives": [], "best_ws_history": [], "pareto_front": []})
        return _result(inst, method, seed, plan, time.perf_counter() - t0, stats, weights)

    from pymoo.core.callback import Callback
    from pymoo.optimize import minimize

    ctx, problem, algo, term = ea_components(inst, method, seed=seed, pop_size=pop_size, max_gen=max_gen,
                                             n_last=n_last, tol=tol, p_c=p_c, sp_params=sp_params, library=library,
                                             first_wait=first_wait, weights=weights, stats=stats)
    objectives = problem.objectives
    t_lib = time.perf_counter() - t0
    gen_times: list[float] = []

    class _CB(Callback):
        def notify(self, algorithm):
            gen_times.append(time.perf_counter())
            if on_generation is not None:
                on_generation(algorithm.n_gen, float(algorithm.pop.get("OBJ")[:, 4].max()))

    res = minimize(problem, algo, term, seed=seed, verbose=False, callback=_CB())
    history = list(getattr(res.algorithm.termination, "history", []))  # pymoo runs a copy of `term`
    pop = res.pop
    obj = pop.get("OBJ")
    plans = [x[0] for x in pop.get("X")]
    G_ = pop.get("G")
    feas = (G_ <= 0).all(axis=1)
    idx = np.flatnonzero(feas) if feas.any() else np.arange(len(plans))
    revisit = "f3" in objectives or method == "weighted"
    k = idx[choose_plan(inst, obj[idx], weights, select, revisit)]
    other = "feasible-ws" if select == "min-violation" else "min-violation"
    k_alt = idx[choose_plan(inst, obj[idx], weights, other, revisit)]
    alt = evaluate_plan(inst, decode(inst, plans[k_alt]))
    opt = res.opt
    front = opt.get("OBJ")[:, :4] if opt is not None and len(opt) else np.zeros((0, 4))
    stats.update({
        "n_gen": len(history), "pop_size": pop_size, "objectives": list(objectives),
        "time_library_s": t_lib,
        "time_init_pop_s": (gen_times[0] - t0 - t_lib) if gen_times else None,
        "time_evolve_s": (gen_times[-1] - gen_times[0]) if gen_times else None,
        "best_ws_history": history,
        "select": select,
        "alternative": {"select": other, **{f: float(alt[f]) for f in ("f1", "f2", "f3", "f4", "ws")}},
        "pareto_front": [[float(v) + 0.0 for v in row] for row in np.unique(front, axis=0)],  # + 0.0: no -0.0
        "params": {"p_c": p_c, "p_cs": ctx.p_cs, "p_rm": ctx.p_rm, "p_in": ctx.p_in, "p_rs": ctx.p_rs,
                   "m": ctx.m, "Th_h": inst.slot_h, "first_wait": first_wait, "max_gen": max_gen, "n_last": n_last, "tol": tol},
    })
    return _result(inst, method, seed, plans[k], time.perf_counter() - t0, stats, weights)


def ea_components(inst: CoverageInstance, method: str, *, seed: int, pop_size: int, max_gen: int, n_last: int,
                  tol: float, p_c: float, sp_params: SPParams | None, library: list[list[list[int]]] | None,
                  first_wait: str, weights: Sequence[float], stats: dict
                  ) -> tuple[Context, Problem, Algorithm, Termination]:
    """The EA of ``method`` as :func:`plan_coverage` runs it: Algorithm 1's library (into ``stats``),
    the operators' :class:`Context`, pymoo's Problem, algorithm and the §2.6.2 termination, not yet
    set up. Shared with the memetic method (``heuristics.moea.memetic``), whose first stage is this EA."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.util.ref_dirs import get_reference_directions

    from airsurv_opt.heuristics.moea import pymoo_glue as G

    lib_stats: dict = {}
    if library is None:
        library = path_library(inst, seed, sp_params, lib_stats)
    elif len(library) != inst.n_aircraft:
        raise ParameterError(f"library: has {len(library)} aircraft, instance has {inst.n_aircraft}")
    stats["library"] = {"paths_per_aircraft": [len(l) for l in library], **lib_stats}
    ctx = Context(inst, library, p_c=p_c, wait=method != "method3", mutate=method != "method1",
                  first_wait=first_wait)
    problem = G.CoverageProblem(ctx, _OBJECTIVES[method], weights)
    common = dict(pop_size=pop_size, sampling=G.PlanSampling(), crossover=G.PlanCrossover(),
                  mutation=G.PlanMutation(), repair=G.PlanRepair(), eliminate_duplicates=G.duplicate_elimination())
    if method == "weighted":
        algo = GA(**common)
    elif method == "nsga3":
        ref = get_reference_directions("das-dennis", 4, n_partitions=6)
        algo = NSGA3(ref_dirs=ref, **common)
    else:
        algo = NSGA2(**common)
    term = G.WeightedSumTermination(n_last=n_last, tol=tol, n_max_gen=max_gen)
    return ctx, problem, algo, term


def _result(inst, method, seed, plan, elapsed, stats, weights) -> Result:
    mp: MissionPlan = decode(inst, plan)
    ev = evaluate_plan(inst, mp)
    ev["ws_selection"] = float(weighted_sum(inst, ev["f1"], ev["f2"], ev["f3"], weights))
    return Result(problem="coverage", instance=inst.name, method=method,
                  status=Status.FEASIBLE if ev["feasible"] else Status.INFEASIBLE,
                  objective=ev["ws"], time_s=elapsed, solver="pymoo" if method != "method2" else "strip",
                  solver_version=_pymoo_version(), seed=seed, sense="max", solution=mp.to_dict(inst),
                  evaluation=ev, stats=stats)


def _pymoo_version() -> str:
    try:
        import pymoo

        return pymoo.__version__
    except Exception:  # pragma: no cover
        return ""
