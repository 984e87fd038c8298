"""Solve the coverage MILP (:mod:`airsurv_opt.models.coverage`) with HiGHS or SCIP.

Every incumbent is (1) polished: the binaries are fixed at their rounded values and the
remaining LP (times, MTZ positions, violations) is re-solved, so that the times are a
vertex of the exact LP and not within a big-M times integrality tolerance; (2) decoded
into the evaluator's :class:`~airsurv_opt.evaluation.coverage.MissionPlan`; (3) scored
by :func:`~airsurv_opt.evaluation.coverage.evaluate_plan`. The Result's objective is the
evaluator's value of the optimised objective; the MILP's own value is in
``stats["milp"]``; a disagreement (> :data:`AGREE_TOL`) or an evaluator rejection makes
the status ``error`` (:func:`airsurv_opt.result.checked_status`), also flagged in
``stats["agree"]`` (a test fails on it).

Scope and status: ``stats["bound_scope"]`` is ``"full"`` when the bound holds for (2.1)-(2.25)
as stated (the index caps are the derived ones of
:func:`~airsurv_opt.models.coverage.sufficient_bounds`, no ``ea_schedule_space``), else the
name of the restriction (``"kappa-restricted model"``, ``"EA schedule space (...)"``, ...).
``optimal`` only with the solver's proof and full scope: a proof for a restricted model is
status ``feasible`` with ``stats["restricted_optimal"] = True``; a time limit gives
``time_limit`` with incumbent, bound and gap.

:func:`pareto_front` enumerates the exact Pareto front of (f1, f2, f3) of a small
instance by the epsilon-constraint method; :func:`hypervolume` measures fronts.
"""

from __future__ import annotations

import itertools
import numbers
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result, Status, checked_status, relative_gap

if TYPE_CHECKING:
    import pyomo.environ as pyo

    from airsurv_opt.models.coverage import Bounds

# Pyomo, the model and the backend are imported where they are used: checking parameters (the CLI
# refuses bad input before any work) does not pay for importing Pyomo.

AGREE_TOL = 1e-6
SOLVERS = ("highs", "scip")
OBJECTIVES = ("ws", "f1", "f2", "f3")  # = models.coverage.OBJECTIVES (a test checks)
KAPPA_RULES = ("auto", "full")  # = models.coverage.KAPPA_RULES (a test checks)


def _polish(m, solver: str, time_limit: float = 30.0, deadline: float | None = None) -> dict:
    """Two stages on the incumbent: (A) fix the routing (x, z, v) and re-solve the MILP
    over take-offs, window and chain binaries (re-timing: an incumbent found before the
    time limit may have slack window/violation variables; this makes them tight and may
    only improve the plan); (B) fix every binary and re-solve the LP, so that the times
    are an exact LP vertex and not within a big-M times integrality tolerance. A stage
    that fails restores the values before it; at ``deadline`` the stages left are skipped
    (``done["time_limit"]``)."""
    import pyomo.environ as pyo

    from airsurv_opt.solve.pyomo_backend import solve_pyomo

    allv = list(m.component_data_objects(pyo.Var))
    routing = [v for comp in (m.x, m.z, m.v) for v in comp.values() if not v.fixed]
    done = {}
    for stage, fix in (("retime", routing), ("lp", None)):
        saved = {id(v): v.value for v in allv}
        if fix is None:
            fix = [v for v in allv if v.is_integer() and not v.fixed]
        for v in fix:
            v.fix(round(v.value or 0.0))
        # with a deadline, re-timing (an improvement) may use half of the time left, the LP stage (exactness) the rest
        stage_deadline = deadline if deadline is None or stage == "lp" else \
            time.perf_counter() + 0.5 * (deadline - time.perf_counter())
        out = solve_pyomo(m, "highs", time_limit, deadline=stage_deadline)
        for v in fix:
            v.unfix()
        if out.stats.get("deadline_phase"):
            done["time_limit"] = True
        ok = out.objective is not None and (stage == "lp" or out.status == "optimal")
        if not ok:
            for v in allv:
                if not v.fixed:
                    v.set_value(saved[id(v)], skip_validation=True)
        done[stage] = ok
    return done


def canonical_plan(inst: CoverageInstance, plan: MissionPlan) -> MissionPlan:
    """The same plan in the model's symmetry-broken labelling: empty flights dropped,
    flights in take-off order, and interchangeable aircraft (same type and base) ordered by
    first take-off, as ``add_symmetry_breaking`` requires. The evaluator scores it the same."""
    from airsurv_opt.models.coverage import interchangeable_groups

    takeoff, paths = [], []
    for a in range(inst.n_aircraft):
        fl = sorted((t, list(p)) for t, p in zip(plan.takeoff[a], plan.paths[a]) if p)
        takeoff.append([t for t, _ in fl])
        paths.append([p for _, p in fl])
    order = list(range(inst.n_aircraft))
    for members in interchangeable_groups(inst):
        ranked = sorted(members, key=lambda a: takeoff[a][0] if takeoff[a] else float("inf"))
        for slot, a in zip(members, ranked):
            order[slot] = a
    return MissionPlan([takeoff[a] for a in order], [paths[a] for a in order])


def load_mip_start(m: pyo.ConcreteModel, inst: CoverageInstance, plan: MissionPlan, time_limit: float = 30.0,
                   deadline: float | None = None) -> dict:
    """Complete ``plan`` to a full MILP solution and leave it in ``m``'s variables (a MIP start).

    The routing (x, z, v) and take-offs are fixed to the plan (:func:`fix_plan`), the
    remaining MILP (visit times, MTZ positions, window and chain binaries, violations)
    is solved, and everything is unfixed again. A feasible plan always fits a model with the derived
    caps, or one built with ``hold=canonical_plan(inst, plan)`` (:func:`solve_coverage_milp` does);
    a plan the model cannot represent (more flights or visit indices than its caps) or rejects
    (infeasible with the plan fixed) gives ``used=False`` with the reason: the model then starts cold."""
    import pyomo.environ as pyo

    from airsurv_opt.models.coverage import fix_plan
    from airsurv_opt.solve.pyomo_backend import solve_pyomo

    plan = canonical_plan(inst, plan)
    t0 = time.perf_counter()
    info = {"used": False, "plan_ws": float(evaluate_plan(inst, plan)["ws"])}
    try:
        fix_plan(m, inst, plan)
    except KeyError as exc:
        info["why"] = f"plan outside the model's index bounds: {exc}"
    else:
        out = solve_pyomo(m, "highs", time_limit, deadline=deadline)
        if out.objective is None:
            info["why"] = f"model rejects the plan with routing fixed ({out.status})"
        else:
            info.update(used=True, milp_objective=float(out.objective))
    for v in m.component_data_objects(pyo.Var):
        v.unfix()
    info["time_s"] = time.perf_counter() - t0
    return info


def ea_plan(inst: CoverageInstance, *, seed: int = 0, pop_size: int = 128, max_gen: int = 100) -> tuple[MissionPlan, dict]:
    """The NSGA-II plan of largest weighted sum (§2.5) used as a MIP start, with its time."""
    from airsurv_opt.heuristics.moea import plan_coverage

    r = plan_coverage(inst, "nsga2", seed=seed, pop_size=pop_size, max_gen=max_gen, select="ws")
    return MissionPlan.from_dict(inst, r.solution), {"source": "ea", "seed": seed, "pop_size": pop_size,
                                                     "ea_ws": r.objective, "ea_time_s": r.time_s}


def patrol_start(inst: CoverageInstance, *, seed: int = 0, time_limit: float = 10.0) -> tuple[MissionPlan, dict]:
    """The cyclic patrol plan (:mod:`airsurv_opt.heuristics.coverage_patrol`) used as a MIP start."""
    from airsurv_opt.heuristics.coverage_patrol import plan_patrol

    r = plan_patrol(inst, seed=seed, time_limit=time_limit)
    return MissionPlan.from_dict(inst, r.solution), {"source": "patrol", "seed": seed, "patrol_ws": r.objective,
                                                     "patrol_time_s": r.time_s}


WARM_STARTS = ("ea", "patrol")
PATROL_START_SHARE, PATROL_START_MAX_S = 0.2, 30.0  # time of the patrol warm start: this share, at most so long
F1_FORMS = ("bigm", "slots")
REVISITS = ("soft", "hard")
#: time kept back from the solver for polishing the incumbent: this share of the time limit, at least
#: POLISH_RESERVE_MIN_S and at most POLISH_RESERVE_MAX_S (never more than 30 % of the limit), or 2.5 times
#: the time it took to pass the model to the solver when that is more (the solver keeps at least half)
POLISH_RESERVE = 0.1
POLISH_RESERVE_MIN_S = 1.0
POLISH_RESERVE_MAX_S = 10.0


def polish_reserve(time_limit: float) -> float:
    """Seconds of ``time_limit`` kept back from the solver for polishing (see :data:`POLISH_RESERVE`)."""
    return min(max(POLISH_RESERVE * time_limit, POLISH_RESERVE_MIN_S), POLISH_RESERVE_MAX_S, 0.3 * time_limit)


def check_milp_parameters(*, objective: str = "ws", solver: str = "highs", time_limit: float = 60.0,
                          mip_gap: float = 0.0, kappa: int | str | None = "auto", flights: int | None = None,
                          revisit: str = "soft", threads: int = 1, f1_form: str = "bigm",
                          first_wait: str = "downtime") -> None:
    """Refuse a bad parameter of :func:`solve_coverage_milp` (one-line :class:`ParameterError` naming it)."""
    from airsurv_opt import params
    from airsurv_opt.instances.coverage import FIRST_WAITS

    params.choice(objective, "objective", OBJECTIVES)
    params.choice(solver, "solver", SOLVERS)
    params.time_limit(time_limit)
    ok = isinstance(mip_gap, numbers.Real) and not isinstance(mip_gap, bool) and 0.0 <= mip_gap < 1.0
    if not ok:  # also NaN (every comparison false) and inf
        raise ParameterError(f"mip_gap: must be a number in [0, 1), got {mip_gap!r}")
    if isinstance(kappa, str) and kappa not in KAPPA_RULES:
        raise ParameterError(f"kappa: must be an integer >= 1, 'auto' or 'full', got {kappa!r}")
    if kappa is not None and not isinstance(kappa, str):
        params.integer(kappa, "kappa", minimum=1)
    if flights is not None:
        params.integer(flights, "flights", minimum=1)
    params.choice(revisit, "revisit", REVISITS)
    params.integer(threads, "threads", minimum=1)
    params.choice(f1_form, "f1_form", F1_FORMS)
    params.choice(first_wait, "first_wait", FIRST_WAITS)


def bound_scope(bounds: Bounds, ea_schedule_space: bool = False, first_wait: str = "downtime") -> str:
    """``"full"`` when a bound of the model holds for (2.1)-(2.25) as stated (derived index caps, no
    EA schedule space), else the name of the restriction(s)."""
    parts = []
    if ea_schedule_space:
        parts.append(f"EA schedule space (integer wait slots of T_h, first wait bound: {first_wait}, §2.5.3)")
    if bounds.scope != "full":
        parts.append(bounds.scope)
    return ", ".join(parts) or "full"


def scoped_status(status: Status, scope: str, message: str = "") -> tuple[Status, str, dict]:
    """``optimal`` only for full scope: a proof for a restricted model becomes ``feasible`` with
    ``restricted_optimal``; ``infeasible`` of a restricted model is flagged ``restricted_infeasible``
    (the full problem may have plans). Returns (status, message, flags for ``stats``)."""
    flags = {"restricted_optimal": False}
    if scope == "full":
        return status, message, flags
    if status is Status.OPTIMAL:
        flags["restricted_optimal"] = True
        note = f"optimal for the {scope} only; the bound does not hold for (2.1)-(2.25) as stated"
        return Status.FEASIBLE, "; ".join(x for x in (message, note) if x), flags
    if status is Status.INFEASIBLE:
        flags["restricted_infeasible"] = True
        note = f"infeasible within the {scope}; the problem (2.1)-(2.25) as stated may have plans"
        return status, "; ".join(x for x in (message, note) if x), flags
    return status, message, flags


def proven(result: Result) -> bool:
    """The solver proved ``result`` optimal for the model it solved (full scope or a named restriction)."""
    return result.status is Status.OPTIMAL or bool(result.stats.get("restricted_optimal"))


def solve_coverage_milp(inst: CoverageInstance, *, objective: str = "ws", solver: str = "highs",
                        time_limit: float = 60.0, mip_gap: float = 0.0, kappa: int | str | None = "auto",
                        flights: int | None = None, revisit: str = "soft", symmetry: bool = True,
                        eps: dict | None = None, weights: Sequence[float] | None = None, threads: int = 1,
                        f1_form: str = "bigm",
                        warm_start: MissionPlan | str | None = None, ea_schedule_space: bool = False,
                        first_wait: str = "downtime", on_phase: Callable[[str], None] | None = None) -> Result:
    """Build, solve, polish, decode and evaluate; one :class:`Result` (problem ``coverage``).

    ``time_limit`` (s) is the wall time of the whole call, model building included (the model of a
    thesis scenario takes tens of seconds to build and as long again to pass to the solver): the
    build and the translation stop at the deadline, the solver gets the time left minus a reserve
    for polishing (``POLISH_RESERVE``). On the limit the status is ``time_limit`` with the incumbent
    and bound if the solver had them (else neither) and a message saying in which phase it struck.
    ``on_phase(text)`` hears the phases as they start (and HiGHS's incumbent, bound and gap).

    ``kappa``, ``flights``: the index caps (:func:`~airsurv_opt.models.coverage.model_bounds`; default
    "auto": the derived caps, which hold every feasible plan, when the model stays small).
    ``stats["bound_scope"]`` says for which problem the bound holds (:func:`bound_scope`); ``optimal``
    only for ``"full"`` (:func:`scoped_status`).

    ``warm_start``: a :class:`MissionPlan`, or ``"ea"`` to run the NSGA-II first, ``"patrol"`` the
    cyclic patrol heuristic for ``PATROL_START_SHARE`` of the time limit (at most
    ``PATROL_START_MAX_S``; their time counts in ``time_s``), given to the solver as a MIP start
    (:func:`load_mip_start`); the caps are widened to hold a feasible start
    (``stats["bounds"]["held_plan"]``), so it is never refused for want of an index. The proof of optimality stays the solver's: a start only supplies an incumbent.
    ``ea_schedule_space``: solve over the chromosome's schedules only, integer wait slots
    (see :func:`~airsurv_opt.models.coverage.add_ea_schedule_space`); the bound then holds for
    that restricted problem, which ``stats["bound_scope"]`` says; ``first_wait`` is the
    chromosome's bound of the first wait ("downtime" | "horizon", ``heuristics.moea.chromosome``)."""
    check_milp_parameters(objective=objective, solver=solver, time_limit=time_limit, mip_gap=mip_gap, kappa=kappa,
                          flights=flights, revisit=revisit, threads=threads, f1_form=f1_form, first_wait=first_wait)
    if warm_start is not None and not isinstance(warm_start, MissionPlan) and warm_start not in WARM_STARTS:
        raise ParameterError(f"warm_start: must be a MissionPlan, 'ea', 'patrol' or None, got {warm_start!r}")
    from airsurv_opt.models.coverage import (
        BuildDeadline,
        DecodeError,
        build_coverage_model,
        decode_plan,
        milp_values,
        model_bounds,
    )
    from airsurv_opt.solve.pyomo_backend import solve_pyomo

    say = on_phase or (lambda text: None)
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    method = f"milp-{objective}" + ("-eps" if eps else "")
    base = dict(problem="coverage", instance=inst.name, method=method, solver=solver, sense="max")
    common = {"kappa_param": kappa, "flights_param": flights, "objective": objective, "revisit": revisit,
              "symmetry": symmetry, "time_limit_s": float(time_limit)}

    def scoped(bnd) -> dict:
        return {"bounds": bnd.to_dict(), "bound_scope": bound_scope(bnd, ea_schedule_space, first_wait),
                "restricted_optimal": False}

    def struck(phase: str, stats: dict, bound: float | None = None, version: str = "") -> Result:
        return Result(**base, solver_version=version, status=Status.TIME_LIMIT, bound=bound,
                      time_s=time.perf_counter() - t0, stats={**stats, "time_limit_phase": phase},
                      message=f"the time limit ({time_limit:g} s) struck while {phase}; no incumbent"
                              + ("" if bound is None else ", bound only"))

    # the start first: the model's caps are widened to hold it (a feasible plan is then always representable)
    hold, src = None, None
    if warm_start is not None:
        src = {"source": "plan"}
        if isinstance(warm_start, str):
            say(f"computing the {warm_start} warm start")
            warm_start, src = ea_plan(inst) if warm_start == "ea" else \
                patrol_start(inst, time_limit=min(PATROL_START_SHARE * float(time_limit), PATROL_START_MAX_S))
            if time.perf_counter() > deadline:
                return struck(f"computing the {src['source']} warm start",
                              {**common, **scoped(model_bounds(inst, kappa, flights)), "warm_start": src})
        warm_start = canonical_plan(inst, warm_start)
        if evaluate_plan(inst, warm_start)["feasible"]:
            hold = warm_start
    try:
        m = build_coverage_model(inst, kappa=kappa, flights=flights, objective=objective, weights=weights,
                                 revisit=revisit, symmetry=symmetry, eps=eps, need=("f1", "f3"),
                                 f1_form=f1_form, ea_schedule_space=ea_schedule_space, first_wait=first_wait,
                                 deadline=deadline, on_phase=say, hold=hold)
    except BuildDeadline as exc:
        return struck(f"building the model ({exc.phase})", {**common, **scoped(exc.bounds),
                                                             **({"warm_start": src} if src else {})})
    t_build = time.perf_counter() - t0
    start = None
    if warm_start is not None:
        say("completing the MIP start")
        start = {**src, **load_mip_start(m, inst, warm_start, deadline=deadline)}
    reserve = polish_reserve(float(time_limit))
    # the solver stops early enough to polish: the reserve, or the time of two more translations (re-timing, LP)
    out = solve_pyomo(m, solver, float(time_limit), mip_gap, threads=threads,
                      warmstart=bool(start and start["used"]), deadline=deadline, on_phase=say,
                      keep_back=lambda translation_s: max(reserve, 2.5 * translation_s))
    meta = m.meta
    stats = {**out.stats, **common, **scoped(meta["bounds"]), "weights": list(meta["weights"]),
             "eps": meta["eps"], "f1_form": meta["f1_form"], "time_build_s": t_build, "time_solve_s": out.time_s,
             "warm_start": start}
    scope = stats["bound_scope"]
    if out.stats.get("deadline_phase"):
        return struck(out.stats["deadline_phase"], stats, version=out.solver_version)
    base["solver_version"] = out.solver_version
    phase_note = f"the time limit ({time_limit:g} s) struck while solving ({solver})" \
        if out.status == "time_limit" else ""
    if out.objective is None:
        status = {"infeasible": Status.INFEASIBLE, "time_limit": Status.TIME_LIMIT}.get(out.status, Status.ERROR)
        if status == Status.TIME_LIMIT:
            stats["time_limit_phase"] = f"solving ({solver})"
            message = phase_note + "; no incumbent" + ("" if out.bound is None else ", bound only")
        else:
            message = out.message
        status, message, flags = scoped_status(status, scope, message)
        stats.update(flags)
        return Result(**base, status=status, bound=out.bound, time_s=time.perf_counter() - t0, stats=stats,
                      message=message)
    say("polishing the incumbent")
    stats["polished"] = _polish(m, solver, deadline=deadline)
    mv = milp_values(m)
    stats["milp"] = mv
    try:
        plan = decode_plan(m, inst)
    except DecodeError as exc:
        return Result(**base, status=Status.ERROR, objective=None, bound=out.bound, time_s=time.perf_counter() - t0,
                      stats=stats, message=f"decode failed: {exc}")
    say("scoring the plan with the evaluator")
    ev = evaluate_plan(inst, plan)
    if weights is not None:
        from airsurv_opt.evaluation.coverage import weighted_sum

        ev["ws_weights"] = float(weighted_sum(inst, ev["f1"], ev["f2"], ev["f3"], weights))
    val = ev["ws_weights"] if (objective == "ws" and weights is not None) else ev[objective]
    diffs = {k: abs(ev[k] - mv[k]) for k in ("f1", "f2", "f3") if mv.get(k) is not None}
    diffs["objective"] = abs(val - mv["objective"])
    agree = ev["feasible"] and diffs["objective"] <= AGREE_TOL * max(1.0, abs(val))
    stats["agree"] = bool(agree)
    stats["disagreement"] = diffs
    if out.status == "time_limit":
        stats["time_limit_phase"] = f"solving ({solver})"
    message = "; ".join(x for x in (out.message, phase_note) if x)
    if stats["polished"].get("time_limit"):
        message = "; ".join(x for x in (message, "the incumbent was not polished within the time limit") if x)
    # the one verdict (result.checked_status): evaluator rejection or MILP/evaluator disagreement -> error
    status, message = checked_status(out.status if out.status in ("optimal", "feasible", "time_limit") else "feasible",
                                     evaluated=True, feasible=ev["feasible"], violations=ev["violations"],
                                     objective=val, claimed_objective=mv["objective"], bound=out.bound,
                                     message=message)
    status, message, flags = scoped_status(status, scope, message)  # optimal only for full scope
    stats.update(flags)
    bound = None if out.bound is None else out.bound + 0.0  # + 0.0: no -0.0 in reports
    val += 0.0
    return Result(**base, status=status, objective=val, bound=bound, gap=relative_gap(val, bound),
                  time_s=time.perf_counter() - t0, solution=plan.to_dict(inst), evaluation=ev, stats=stats,
                  message=message)


def lp_relaxation_bound(inst: CoverageInstance, *, objective: str = "ws", kappa: int | str | None = "auto",
                        flights: int | None = None, time_limit: float = 300.0,
                        weights: Sequence[float] | None = None) -> dict:
    """LP relaxation of the MILP (binaries relaxed to [0, 1]): an upper bound on ``objective``
    for the model with the caps ``kappa``, ``flights``; ``bound_scope`` says for which problem
    (``"full"``: (2.1)-(2.25) as stated)."""
    import pyomo.environ as pyo

    from airsurv_opt.models.coverage import build_coverage_model
    from airsurv_opt.solve.pyomo_backend import solve_pyomo

    t0 = time.perf_counter()
    m = build_coverage_model(inst, kappa=kappa, flights=flights, objective=objective, weights=weights)
    for v in m.component_data_objects(pyo.Var):
        if v.is_integer():
            v.domain = pyo.Reals
            lb, ub = v.bounds
            v.setlb(0 if lb is None else lb)
            v.setub(1 if ub is None else ub)
    out = solve_pyomo(m, "highs", time_limit)
    return {"objective": objective, "bound": out.objective if out.status == "optimal" else out.bound,
            "status": out.status, "bounds": m.meta["bounds"].to_dict(), "bound_scope": m.meta["bounds"].scope,
            "time_s": time.perf_counter() - t0,
            "n_vars": out.stats.get("n_vars"), "n_constraints": out.stats.get("n_constraints")}


# ------------------------------------------------------------------ Pareto front (eps)


def pareto_front(inst: CoverageInstance, *, solver: str = "highs", time_limit: float = 60.0,
                 kappa: int | str | None = "auto", flights: int | None = None,
                 ea_schedule_space: bool = False, first_wait: str = "downtime",
                 total_time_limit: float | None = None) -> dict:
    """The complete exact Pareto front of max (f1, f2, f3) by the epsilon-constraint method on the two
    integer objectives: f1 (2.9) and f2 (2.11) take integer values, f3 (2.34) is continuous.

    For every level e1 = 0, 1, ... of f1 (until f1 >= e1 is infeasible), e2 sweeps upwards: the MILP
    maximises f3 subject to f1 >= e1, f2 >= e2, gives the plan p, and the next level is e2 = f2(p) + 1,
    until infeasible.  Every non-dominated point q is found: at the last e2 <= q2 of the sweep with
    e1 = q1, p has f1 >= q1, f2 >= q2 (else the sweep would go on to f2(p) + 1 <= q2) and f3 >= q3 (q is
    feasible there), so p weakly dominates q and has q's values.  The points found are filtered for
    dominance.  Complete only if every sub-MILP was proven optimal or infeasible (``exact``) for the model
    of ``bound_scope`` (``"full"``: (2.1)-(2.25) as stated) within ``time_limit`` s each and, if given,
    ``total_time_limit`` s in all (then ``exact`` is False when it struck).  ``ea_schedule_space``: the front
    of the EA's schedule space (see :func:`solve_coverage_milp`)."""
    from airsurv_opt import params

    t0 = time.perf_counter()
    if total_time_limit is not None:
        total_time_limit = params.time_limit(total_time_limit, "total_time_limit")
    runs = []
    kw = dict(solver=solver, kappa=kappa, flights=flights, ea_schedule_space=ea_schedule_space, first_wait=first_wait)

    def run(eps: dict) -> Result | None:
        left = None if total_time_limit is None else total_time_limit - (time.perf_counter() - t0)
        if left is not None and left <= 0.5:
            return None
        r = solve_coverage_milp(inst, objective="f3", eps=eps, time_limit=time_limit if left is None
                                else min(time_limit, left), **kw)
        runs.append({"objective": "f3", "eps": eps, "status": r.status.value, "value": r.objective,
                     "bound": r.bound, "time_s": r.time_s, "proven": proven(r) or r.status is Status.INFEASIBLE,
                     "bound_scope": r.stats.get("bound_scope"),
                     "f": None if r.evaluation is None else [r.evaluation[k] for k in ("f1", "f2", "f3")]})
        return r

    points, complete, e1 = [], True, 0
    while True:
        e2, level_points = 0, 0
        while True:
            r = run({"f1": e1 - 1e-6, "f2": e2 - 1e-6})  # f1, f2 integers: the margin only absorbs round-off
            if r is None:
                complete = False
                break
            if r.evaluation is None:  # infeasible (proven or not: runs[-1]["proven"] says)
                break
            f = [r.evaluation[k] for k in ("f1", "f2", "f3")]
            points.append(f)
            level_points += 1
            e2 = int(round(f[1])) + 1
        if r is None or level_points == 0:
            break
        e1 += 1
    scope = runs[0]["bound_scope"] if runs else None
    if any(x["bound_scope"] != scope for x in runs):  # the caps are the same for every sub-MILP; never mixed
        scope = "mixed: " + ", ".join(sorted({str(x["bound_scope"]) for x in runs}))
    return {"points": nondominated(points) if points else [], "exact": complete and all(x["proven"] for x in runs),
            "bound_scope": scope, "runs": runs, "n_milps": len(runs), "time_s": time.perf_counter() - t0}


def nondominated(points: Sequence[Sequence[float]] | np.ndarray) -> list[list[float]]:
    """Unique non-dominated points of a maximisation front."""
    P = np.unique(np.round(np.asarray(points, dtype=float).reshape(-1, 3), 9), axis=0)
    keep = []
    for p in P:
        dom = np.any(np.all(P >= p - 1e-9, axis=1) & np.any(P > p + 1e-9, axis=1))
        if not dom:
            keep.append([float(x) for x in p])
    return keep


def hypervolume(points: Sequence[Sequence[float]] | np.ndarray, ref: Sequence[float] | np.ndarray) -> float:
    """Hypervolume (maximisation) of ``points`` w.r.t. the reference point ``ref`` (exact,
    by inclusion on the grid of coordinates; fine for the small fronts here)."""
    P = np.asarray(points, dtype=float).reshape(-1, len(ref))
    ref = np.asarray(ref, dtype=float)
    P = P[np.all(P > ref, axis=1)]
    if not len(P):
        return 0.0
    axes = [np.unique(np.concatenate([[ref[d]], P[:, d]])) for d in range(len(ref))]
    vol = 0.0
    for cell in itertools.product(*[range(len(ax) - 1) for ax in axes]):
        lo = np.array([axes[d][c] for d, c in enumerate(cell)])
        hi = np.array([axes[d][c + 1] for d, c in enumerate(cell)])
        if np.any(np.all(P >= hi - 1e-12, axis=1)):
            vol += float(np.prod(hi - lo))
    return vol
