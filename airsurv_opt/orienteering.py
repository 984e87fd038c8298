"""One call for every OP method: ``solve_op(inst, method=...)`` → :class:`Result`.

=============  ==============================================================
method         what runs
=============  ==============================================================
``bc``         branch-and-cut in SCIP on the undirected model (GSECs separated
               on fractional and integer points at every node) after a HiGHS
               root with pricing and bound-driven elimination of the edges and
               points no route better than the heuristic's can use. The
               default and the fastest.
``highs``      HiGHS on the same undirected model: root GSEC rounds, then MIP
               re-solves with integer GSECs until none is violated (exact;
               HiGHS offers no lazy-constraint callback).
``mtz``        the thesis's MTZ formulation (2.27)–(2.33), (2.32) linearised,
               in Pyomo, solved by HiGHS.
``scip``       the thesis's MTZ formulation with (2.32) as stated (bilinear),
               in Pyomo, solved by SCIP.
``heuristic``  the toolkit's heuristic for the instance: ``cgw`` on the classic
               (Euclidean) instances, where it was measured best, ``ea`` on
               TSPLIB/OPLib instances (integer weights, 48–400 nodes).
``cgw``        Chao–Golden–Wasil five-step heuristic plus an iterated local
               search (:mod:`airsurv_opt.heuristics.orienteering`).
``ea``         memetic search for large instances (OPLib, 50–400 nodes): an elite
               pool, EA4OP-style random-subset starts, recombination, overfill /
               drop and ruin-and-recreate perturbations, neighbour-list 2-opt and
               Or-opt (:mod:`airsurv_opt.heuristics.op_evolutionary`).
=============  ==============================================================

This module, like :mod:`airsurv_opt.crossval`, is where models and heuristics meet:
the exact backends only receive the heuristic's route as a warm start.
"""

from __future__ import annotations

import time

from airsurv_opt import params
from airsurv_opt.errors import InstanceError, ParameterError
from airsurv_opt.heuristics.orienteering import solve_op_heuristic
from airsurv_opt.instances.orienteering import OPInstance
from airsurv_opt.result import Result

METHODS = ("bc", "highs", "mtz", "scip", "heuristic", "cgw", "ea")
#: the methods that prove optimality (``crossval op`` and ``bench op`` compare one of them with the heuristic)
EXACT_METHODS = ("bc", "highs", "mtz", "scip")

#: Share of the time limit (at most) that the warm-start heuristic may use.
WARM_START_SHARE = 0.1


def run_heuristic(inst: OPInstance, method: str, *, seed: int, time_limit: float | None) -> Result:
    """``cgw``, ``ea``, or ``heuristic`` = ``cgw`` on a Euclidean instance and ``ea`` on a TSPLIB one; the
    Result keeps the method asked for and names the one that ran as its solver."""
    chosen = method if method != "heuristic" else "cgw" if inst.metric == "euclidean" else "ea"
    if chosen == "cgw":
        res = solve_op_heuristic(inst, seed=seed, time_limit=time_limit)
    else:
        from airsurv_opt.heuristics.op_evolutionary import solve_op_evolutionary

        res = solve_op_evolutionary(inst, seed=seed, time_limit=time_limit)
    return res if res.method == method else res.model_copy(update={"method": method})


def solve_op(
    inst: OPInstance,
    method: str = "bc",
    *,
    time_limit: float = 60.0,
    seed: int = 0,
    mip_gap: float = 0.0,
    warm_start: bool = True,
    verbose: bool = False,
) -> Result:
    """Solve ``inst`` by ``method`` (see the module table) within ``time_limit`` seconds.

    Every parameter is checked before any work (:class:`~airsurv_opt.errors.ParameterError`, one line
    naming it): ``method`` one of :data:`METHODS`, ``time_limit`` finite and > 0, ``seed`` an integer
    >= 0, ``mip_gap`` in [0, 1); ``inst`` must be an :class:`OPInstance` (else InstanceError)."""
    if not isinstance(inst, OPInstance):
        raise InstanceError(f"inst: expected an OP instance (OPInstance), got {type(inst).__name__}")
    params.choice(method, "method", METHODS)
    time_limit = params.time_limit(time_limit)
    seed = params.seed(seed)
    mip_gap = check_mip_gap(mip_gap)
    if method in ("heuristic", "cgw", "ea"):
        return run_heuristic(inst, method, seed=seed, time_limit=time_limit)
    if method in ("mtz", "scip"):
        from airsurv_opt.solve.pyomo_backend import solve_op_mtz

        result = solve_op_mtz(inst, solver="highs" if method == "mtz" else "scip", time_limit=time_limit,
                              mip_gap=mip_gap, bilinear=method == "scip", verbose=verbose)
        return result.model_copy(update={"method": method})
    t0 = time.perf_counter()
    start_route, start_stats = None, {}
    if warm_start:
        heur = run_heuristic(inst, "heuristic", seed=seed, time_limit=WARM_START_SHARE * time_limit)
        if heur.evaluation and heur.evaluation["feasible"]:
            start_route = heur.solution["route"]
            start_stats = {"warm_start_objective": heur.objective, "warm_start_time_s": heur.time_s}
    remaining = max(time_limit - (time.perf_counter() - t0), 0.1)
    if method == "bc":
        from airsurv_opt.solve.scip_op import solve_op_scip

        result = solve_op_scip(inst, time_limit=remaining, mip_gap=mip_gap, warm_start=start_route,
                               verbose=verbose, method="bc")
    else:
        from airsurv_opt.solve.highs_op import solve_op_highs

        result = solve_op_highs(inst, time_limit=remaining, mip_gap=mip_gap, warm_start=start_route, method="highs")
    return result.model_copy(update={
        "time_s": time.perf_counter() - t0,
        "seed": seed if warm_start else None,
        "stats": {**result.stats, **start_stats},
    })


def check_mip_gap(value: object, name: str = "mip_gap") -> float:
    """A relative MIP gap at which the exact methods stop: a finite number in [0, 1) (the MTZ backend's
    range too; 0 = prove optimality)."""
    try:
        gap = params.number(value, name, minimum=0.0)
    except ParameterError:
        gap = None
    if gap is None or gap >= 1:
        raise ParameterError(f"{name}: must be a finite number >= 0 and < 1, got {value!r}")
    return gap
