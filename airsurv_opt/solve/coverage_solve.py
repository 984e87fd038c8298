"""``coverage solve``'s one call: the best plan found and a bound that holds for (2.1)-(2.25).

=======  ====================================================================================
method   what runs
=======  ====================================================================================
milp     the MILP (:func:`~airsurv_opt.solve.coverage_milp.solve_coverage_milp`); its bound is
         then also compared with the relaxation bound (:mod:`~airsurv_opt.solve.coverage_bounds`)
         and the smaller one reported (the relaxation's only when the MILP's scope is full)
bound    the cyclic patrol heuristic with local search
         (:func:`~airsurv_opt.heuristics.coverage_patrol.plan_patrol`) for the whole time limit
         (or until a plan reaches the bound), and the relaxation bound: for instances whose MILP
         is too large to build
ti       the time-indexed flight-column relaxation (:mod:`~airsurv_opt.solve.coverage_timeindexed`,
         small instances: its routes are enumerated) for up to ``TI_SHARE`` of the time, the patrol
         heuristic against that bound for up to ``PATROL_SHARE`` (at most ``PATROL_MAX_S``), then,
         while no plan reaches the bound, the memetic method for up to ``MEMETIC_SHARE``, the
         relaxation again with its visit-sequence flow (the rest of ``TI_SHARE``) and the MILP from the
         best plan for the time left (when ``CLOSING_MILP_MIN_S`` are left); the bound is the smallest
         of these bounds
cp       CP-SAT on the slot model, relaxed for the bound and restricted for a plan
         (:mod:`~airsurv_opt.solve.coverage_cpsat`): exact for instances whose aircraft reach disjoint
         POIs (and flights no longer than a window), refused otherwise
auto     ``cp`` for ws as stated when two or more aircraft reach POIs and no POI is reached by two of
         them; else ``milp`` when the model with the derived caps (full scope) stays within
         ``models.coverage.AUTO_MAX_ARCS`` arcs or when caps are asked for, else ``bound``; for
         ws (2.36) of the problem as stated, the MILP gets ``AUTO_MILP_SHARE`` of the time first
         and, when it proves nothing, ``ti`` the rest with the MILP's plan and bound (the MILP
         again, from its plan, when the routes are too many to enumerate)
=======  ====================================================================================

Both give one :class:`~airsurv_opt.result.Result` scored by the one evaluator. Status
``optimal`` needs a proof: the solver's for the full model, or a plan whose value reaches the
relaxation bound; otherwise ``time_limit`` (the time was used up) or ``feasible``, with the
bound and the gap. ``stats["bound_source"]`` names where the bound comes from.

A given plan (``warm_start``: a :class:`~airsurv_opt.evaluation.coverage.MissionPlan`) is the MILP's
start and a candidate of ``ti`` and ``bound``; ``stats["given_plan"]`` certifies it: its ws and its gap
to the Result's bound (:func:`with_given_plan`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING

from airsurv_opt import params
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result, Status, relative_gap

if TYPE_CHECKING:
    from airsurv_opt.evaluation.coverage import MissionPlan

METHODS = ("auto", "milp", "bound", "ti", "cp")
WS_AS_STATED_METHODS = ("bound", "ti", "cp")  # methods for ws (2.36) of the problem as stated only
TI_SHARE = 0.5  # of the time limit for the time-indexed relaxation (``ti``)
PATROL_SHARE, PATROL_MAX_S = 0.1, 20.0  # of the time limit (at most) for the patrol heuristic (``ti``)
MEMETIC_SHARE = 0.25  # of the time limit for the memetic method (``ti``), when the patrol misses the bound
MEMETIC_POP, MEMETIC_GENS = 128, 100  # crossval coverage's EA settings
AUTO_MILP_SHARE = 0.25  # of the time limit for ``auto``'s first MILP before ``ti`` (ws of the problem as stated)
PROOF_TOL = 1e-9  # a plan within this (relative) of the relaxation bound is proven optimal
BOUND_RESERVE_S = 0.5  # of the time limit kept back in ``bound`` mode for scoring and the Result
# ``ti``'s closing MILP runs only with this much time left: with 2.3 s (small/twin-20 at 600 s) it built its
# model, found nothing and ended the command 35 ms past the limit
CLOSING_MILP_MIN_S = 10.0
# HiGHS checks its time limit between phases: on a large time-indexed master it ended up to 2 s late
# (small/ladder-14x2, 69k columns); kept back when the master is the last phase before the Result
HIGHS_LATE_S = 3.0
RELAXATION = "relaxation (2.16)-(2.19)"
TIME_INDEXED = "time-indexed relaxation"


def check_bound_mode(method: str, *, objective: str = "ws", weights: Sequence[float] | None = None,
                     eps: dict | None = None, ea_schedule_space: bool = False, revisit: str = "soft",
                     warm_start: object = None, **_: object) -> None:
    """Refuse options that ``bound``, ``ti`` and ``cp`` modes cannot honour (one-line ParameterError)."""
    from airsurv_opt.errors import ParameterError

    params.choice(method, "method", METHODS)
    if method in WS_AS_STATED_METHODS and (objective != "ws" or weights is not None or eps or ea_schedule_space
                              or revisit != "soft"):
        raise ParameterError(f"method: '{method}' maximises ws (2.36) of the problem as stated (soft revisit, default "
                             "weights, no eps, no --ea-space); use --method milp for the others")
    if method in WS_AS_STATED_METHODS and isinstance(warm_start, str):
        raise ParameterError(f"warm_start: '{warm_start}' is a MIP start, and method '{method}' runs no MILP from it "
                             "(auto picks 'bound' when the MILP is too large); give a plan file to add a plan")


def choose_method(inst: CoverageInstance, method: str = "auto", kappa: int | str | None = "auto",
                  flights: int | None = None) -> str:
    """``milp`` or ``bound`` for ``method`` (module docstring)."""
    params.choice(method, "method", METHODS)
    if method != "auto":
        return method
    if flights is not None or not (kappa is None or kappa in ("auto", "full")):
        return "milp"  # caps asked for: the user wants that model
    from airsurv_opt.models.coverage import AUTO_MAX_ARCS, model_bounds, model_size

    return "milp" if model_size(model_bounds(inst, "full")) <= AUTO_MAX_ARCS else "bound"


def with_relaxation_bound(inst: CoverageInstance, res: Result, objective: str,
                          weights: Sequence[float] | None, rb: float | None = None,
                          source: str = RELAXATION) -> Result:
    """``res`` with the smaller of its bound and the relaxation bound ``rb`` (the one of
    :mod:`~airsurv_opt.solve.coverage_bounds` when not given; full scope only), named ``source``, and
    the status ``optimal`` when the plan reaches that bound (the proof is the bound's)."""
    from airsurv_opt.solve.coverage_bounds import objective_bound

    if res.stats.get("bound_scope") != "full":
        return res
    if rb is None:
        rb = objective_bound(inst, objective, weights)
    stats = {**res.stats, "bound_source": res.stats.get("bound_source", "milp")}
    stats["relaxation_bound" if source == RELAXATION else "time_indexed_bound"] = rb
    bound = res.bound
    if rb is not None and (bound is None or rb < bound):
        bound, stats["bound_source"] = rb, source
    status, message = res.status, res.message
    if res.objective is not None and bound is not None and status is not Status.ERROR \
            and res.objective >= bound - PROOF_TOL * max(1.0, abs(bound)):
        if status is not Status.OPTIMAL:
            name = "relaxation" if source == RELAXATION else source
            message = "; ".join(x for x in (message, f"optimal: the plan reaches the {name} bound") if x)
        status = Status.OPTIMAL
    gap = None if res.objective is None else relative_gap(res.objective, bound)
    return res.model_copy(update={"bound": bound, "gap": gap, "status": status, "message": message,
                                  "stats": stats})


def solve_bound(inst: CoverageInstance, *, time_limit: float = 60.0, seed: int = 0, t_start: float | None = None,
                on_phase: Callable[[str], None] | None = None, plans: Sequence[MissionPlan] = ()) -> Result:
    """``bound`` mode: the patrol heuristic for the time limit (wall time from ``t_start``), the
    relaxation bound, the gap (module docstring); ``plans``: given plans, the Result's plan when one
    of them beats the heuristic's."""
    from airsurv_opt.heuristics.coverage_patrol import plan_patrol
    from airsurv_opt.solve.coverage_bounds import objective_bound

    t0 = time.perf_counter() if t_start is None else t_start
    say = on_phase or (lambda text: None)
    say("patrol heuristic and local search")
    rb = objective_bound(inst)
    budget = max(float(time_limit) - BOUND_RESERVE_S - (time.perf_counter() - t0), 0.0)
    res = plan_patrol(inst, seed=seed, time_limit=max(budget, 1e-3), target=rb,
                      on_progress=lambda phase, ws: say(f"patrol: {phase}, best ws {ws:.5f}"))
    stats = {**res.stats, "bound_scope": "full", "bound_source": RELAXATION,
             "time_limit_s": float(time_limit), "objective": "ws", "method": "bound"}
    status = res.status if res.objective is None or res.stats.get("target_reached") else Status.TIME_LIMIT
    solution, evaluation, objective = res.solution, res.evaluation, res.objective
    for plan, ev in _feasible(inst, plans):
        if objective is None or ev["ws"] > objective:
            solution, evaluation, objective, status = plan.to_dict(inst), ev, ev["ws"], Status.TIME_LIMIT
            stats["plan_source"] = "given"
    out = Result(problem="coverage", instance=inst.name, method="bound-ws", solver="patrol",
                 status=status, objective=objective, seed=seed, sense="max", time_s=time.perf_counter() - t0,
                 solution=solution, evaluation=evaluation, stats=stats,
                 message="the MILP is too large to build here; bound: the relaxation of (2.16)-(2.19) "
                         "(solve.coverage_bounds)")
    return with_relaxation_bound(inst, out, "ws", None, rb)


def solve_time_indexed(inst: CoverageInstance, *, time_limit: float = 60.0, seed: int = 0,
                       t_start: float | None = None, on_phase: Callable[[str], None] | None = None,
                       start: Result | None = None, plans: Sequence[MissionPlan] = ()) -> Result:
    """``ti`` mode (module docstring); ``start``: an earlier Result (``auto``'s MILP) whose feasible
    plan joins the candidates and whose bound joins the bounds when it holds for the full problem;
    ``plans``: given plans, candidates too."""
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
    from airsurv_opt.heuristics.coverage_patrol import plan_patrol
    from airsurv_opt.solve.coverage_bounds import objective_bound
    from airsurv_opt.solve.coverage_memetic import plan_memetic
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp
    from airsurv_opt.solve.coverage_timeindexed import DEFAULT_F3_GRID_H, TooLarge, time_indexed_bound

    t0 = time.perf_counter() if t_start is None else t_start
    phases: list[list] = []  # [seconds since the start, phase] of this function's phases: stats["phases"]
    tell = on_phase or (lambda text: None)

    def say(text: str) -> None:
        phases.append([round(time.perf_counter() - t0, 2), text])
        tell(text)

    def left() -> float:
        return float(time_limit) - (time.perf_counter() - t0)

    say("time-indexed relaxation: routes, columns, master")
    try:
        ti = time_indexed_bound(inst, time_limit=max(TI_SHARE * left(), 1e-3))
    except TooLarge as e:
        raise ParameterError(f"method: 'ti' enumerates every flight route, too many here ({e}); "
                             "use --method bound or milp") from None
    rb = objective_bound(inst)
    bound, source = rb, RELAXATION

    def tighten(value: float | None, name: str) -> None:
        nonlocal bound, source
        if value is not None and (bound is None or value < bound):
            bound, source = value, name

    tighten(ti["ws_bound"], TIME_INDEXED)
    plan, best = None, None

    def offer(candidate: dict | None, value: float | None) -> None:
        nonlocal plan, best
        if candidate is not None and value is not None and (best is None or value > best):
            plan, best = candidate, value

    def reached() -> bool:
        return best is not None and bound is not None and best >= bound - PROOF_TOL * max(1.0, abs(bound))

    if start is not None:
        if start.evaluation is not None and start.evaluation.get("feasible"):
            offer(start.solution, start.objective)
        if start.stats.get("bound_scope") == "full":
            tighten(start.bound, start.stats.get("bound_source", "milp"))
    master = [ti["plan"]] if ti.get("plan") is not None else []  # the master's own flights
    for candidate, ev in _feasible(inst, [*plans, *master]):  # the given plans and the master's, if feasible
        offer(candidate.to_dict(inst), float(ev["ws"]))
    say(f"patrol heuristic against the bound {bound}")
    res = plan_patrol(inst, seed=seed, time_limit=max(min(PATROL_SHARE * time_limit, PATROL_MAX_S,
                                                          left() - BOUND_RESERVE_S), 1e-3),
                      target=bound, on_progress=lambda phase, ws: tell(f"patrol: {phase}, best ws {ws:.5f}"))
    offer(res.solution, res.objective)
    if not reached() and left() > BOUND_RESERVE_S + 1.0:
        say("memetic method")
        mem = plan_memetic(inst, seed=seed, pop_size=MEMETIC_POP, max_gen=MEMETIC_GENS, select="ws", target=bound,
                           time_limit=max(min(MEMETIC_SHARE * time_limit, left() - BOUND_RESERVE_S), 1e-3))
        if mem.evaluation and mem.evaluation["feasible"]:
            offer(mem.solution, mem.objective)
    ti_stats = {k: v for k, v in ti.items() if k != "plan"}
    ti3_limit = min(TI_SHARE * time_limit - ti["time_s"], left() - BOUND_RESERVE_S - HIGHS_LATE_S)
    if not reached() and ti3_limit > 1.0 and ti["ws_bound"] is not None and inst.weights[2] > 0:
        say("time-indexed relaxation with the visit-sequence flow")
        ti3 = time_indexed_bound(inst, time_limit=ti3_limit, f3_grid_h=DEFAULT_F3_GRID_H)
        tighten(ti3["ws_bound"], TIME_INDEXED + " with the visit-sequence flow")
        ti_stats["with_visit_flow"] = {k: v for k, v in ti3.items() if k != "plan"}

    def best_plan_result() -> Result:
        ev = evaluate_plan(inst, MissionPlan.from_dict(inst, plan)) if plan is not None else None
        out = Result(problem="coverage", instance=inst.name, method="ti-ws", solver="highs",
                     status=Status.FEASIBLE if reached() else Status.TIME_LIMIT, objective=best, seed=seed, sense="max",
                     time_s=time.perf_counter() - t0, solution=plan, evaluation=ev,
                     stats={"bound_scope": "full", "bound_source": source, "time_limit_s": float(time_limit),
                            "objective": "ws", "method": "ti", "time_indexed": ti_stats, "relaxation_bound": rb,
                            "phases": phases},
                     message="plan: the master's flights, the patrol heuristic or the memetic method; bound: the "
                             "time-indexed relaxation")
        return with_relaxation_bound(inst, out, "ws", None, bound, source)

    if reached() or left() <= BOUND_RESERVE_S + (CLOSING_MILP_MIN_S if plan is not None else 1.0):
        return best_plan_result()
    say("MILP from the best plan")
    milp = solve_coverage_milp(inst, time_limit=max(left() - BOUND_RESERVE_S, 1e-3), kappa="full",
                               warm_start=MissionPlan.from_dict(inst, plan) if plan is not None else None,
                               on_phase=on_phase)
    if plan is not None and (milp.objective is None or milp.objective < best):
        # the MILP ran out of time before it held the start plan (or a better one): the best plan stays
        if milp.stats.get("bound_scope") == "full":
            tighten(milp.bound, "milp")
        return best_plan_result()
    milp = milp.model_copy(update={"method": "ti-ws", "time_s": time.perf_counter() - t0,
                                   "stats": {**milp.stats, "method": "ti", "time_indexed": ti_stats,
                                             "relaxation_bound": rb, "phases": phases}})
    return with_relaxation_bound(inst, milp, "ws", None, bound, source)


def solve_coverage(inst: CoverageInstance, *, method: str = "auto", objective: str = "ws",
                   time_limit: float = 60.0, seed: int = 0, kappa: int | str | None = "auto",
                   flights: int | None = None, weights: Sequence[float] | None = None,
                   on_phase: Callable[[str], None] | None = None, **milp: object) -> Result:
    """The Result of ``coverage solve`` (module docstring); ``milp``: further arguments of
    :func:`~airsurv_opt.solve.coverage_milp.solve_coverage_milp`. ``time_limit`` is the wall time
    of the whole call."""
    from airsurv_opt.solve.coverage_cpsat import cp_fits, solve_cpsat
    from airsurv_opt.solve.coverage_milp import check_milp_parameters, solve_coverage_milp

    t0 = time.perf_counter()
    check_milp_parameters(objective=objective, time_limit=time_limit, kappa=kappa, flights=flights,
                          **{k: v for k, v in milp.items() if k in ("solver", "mip_gap", "revisit", "threads",
                                                                      "f1_form", "first_wait")})
    params.seed(seed)
    check_bound_mode(method, objective=objective, weights=weights, **milp)
    chosen = choose_method(inst, method, kappa, flights)
    given = [] if milp.get("warm_start") is None or isinstance(milp["warm_start"], str) else [milp["warm_start"]]
    as_stated = (objective == "ws" and weights is None and not milp.get("eps") and not milp.get("ea_schedule_space")
                 and milp.get("revisit", "soft") == "soft" and not isinstance(milp.get("warm_start"), str)
                 and flights is None and kappa in ("auto", "full", None))
    if chosen == "cp" or (method == "auto" and as_stated and cp_fits(inst)):
        res = solve_cpsat(inst, time_limit=time_limit, seed=seed, threads=milp.get("threads") or 2, t_start=t0,
                          on_phase=on_phase, plans=given)
        if method == "auto":
            res = res.model_copy(update={"stats": {**res.stats, "auto": "cp"}})
    elif method == "auto" and chosen == "milp" and as_stated:
        res = _milp_then_ti(inst, time_limit=time_limit, seed=seed, t0=t0, kappa=kappa, on_phase=on_phase, **milp)
    elif chosen == "ti":
        res = solve_time_indexed(inst, time_limit=time_limit, seed=seed, t_start=t0, on_phase=on_phase, plans=given)
    elif chosen == "bound":
        check_bound_mode(chosen, objective=objective, weights=weights, **milp)
        res = solve_bound(inst, time_limit=time_limit, seed=seed, t_start=t0, on_phase=on_phase, plans=given)
    else:
        res = solve_coverage_milp(inst, objective=objective, time_limit=time_limit, kappa=kappa, flights=flights,
                                  weights=weights, on_phase=on_phase, **milp)
        if not milp.get("eps") and milp.get("revisit", "soft") == "soft":  # the relaxation bounds only these
            res = with_relaxation_bound(inst, res, objective, weights)
    return with_given_plan(inst, res, given[0]) if given else res


def _feasible(inst: CoverageInstance, plans: Sequence[MissionPlan]) -> Iterator[tuple[MissionPlan, dict]]:
    """The plans the evaluator accepts, each with its evaluation."""
    from airsurv_opt.evaluation.coverage import evaluate_plan

    for plan in plans:
        ev = evaluate_plan(inst, plan)
        if ev["feasible"]:
            yield plan, ev


def with_given_plan(inst: CoverageInstance, res: Result, plan: MissionPlan) -> Result:
    """``res`` with ``stats["given_plan"]``: the given plan's feasibility (its first violations when
    infeasible), ws, and its gap to the Result's bound (in that bound's scope)."""
    from airsurv_opt.evaluation.coverage import evaluate_plan

    ev = evaluate_plan(inst, plan)
    ok = ev["feasible"]
    info = {"feasible": ok, "ws": ev["ws"] if ok else None, "bound_scope": res.stats.get("bound_scope"),
            "gap": relative_gap(ev["ws"], res.bound) if ok and res.bound is not None else None}
    if not ok:
        info["violations"] = ev["violations"][:5]
    return res.model_copy(update={"stats": {**res.stats, "given_plan": info}})


def _milp_then_ti(inst: CoverageInstance, *, time_limit: float, seed: int, t0: float, kappa: str | None,
                  on_phase: Callable[[str], None] | None, **milp: object) -> Result:
    """``auto`` on ws of the problem as stated (module docstring)."""
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.evaluation.coverage import MissionPlan
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp

    first = solve_coverage_milp(inst, time_limit=AUTO_MILP_SHARE * time_limit, kappa=kappa, on_phase=on_phase, **milp)
    first = with_relaxation_bound(inst, first, "ws", None)
    left = float(time_limit) - (time.perf_counter() - t0)
    if first.status in (Status.OPTIMAL, Status.INFEASIBLE, Status.ERROR) or left <= 2 * BOUND_RESERVE_S + 1.0:
        return first.model_copy(update={"time_s": time.perf_counter() - t0,
                                        "stats": {**first.stats, "auto": "milp"}})
    given = milp.pop("warm_start", None)  # a given plan (the first MILP's start) or None
    try:
        res = solve_time_indexed(inst, time_limit=time_limit, seed=seed, t_start=t0, on_phase=on_phase, start=first,
                                 plans=[given] if given is not None else [])
        return res.model_copy(update={"stats": {**res.stats, "auto": "milp, then ti"}})
    except ParameterError:  # too many routes for ti: the MILP again, from its plan, for the time left
        start = MissionPlan.from_dict(inst, first.solution) if first.solution is not None else given
        res = solve_coverage_milp(inst, time_limit=max(float(time_limit) - (time.perf_counter() - t0), 1e-3),
                                  kappa=kappa, warm_start=start, on_phase=on_phase, **milp)
        res = with_relaxation_bound(inst, res, "ws", None)
        return res.model_copy(update={"time_s": time.perf_counter() - t0, "stats": {**res.stats, "auto": "milp"}})
