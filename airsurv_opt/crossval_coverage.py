"""Cross-validation of the coverage EA against the exact MILP, through the one evaluator.

Per instance (one JSON line each, :func:`airsurv_opt.runner.run_many`, resumable):
exact weighted-sum (2.36) objective, bound, gap, status and time; EA (NSGA-II of §2.5,
best weighted sum over ``seeds`` seeds, decision making §2.5.6) objective and time; the
EA gap (absolute ``ref - ea`` and relative ``(ref - ea) / |ref|``, ref = exact optimum
when proven, else the MILP bound, then an upper estimate of the true gap); and, with
``front=True``, the epsilon-constraint Pareto front of (f1, f2, f3) and the hypervolume
ratio of the EA's final non-dominated set (feasible plans) to the exact front.

With ``warm_start=True`` the EA's best plan is the MILP's MIP start (the bound, and so
any proof, stays the solver's); a feasible EA plan the model rejects is an issue.
With ``ea_space=True`` the MILP is solved a second time over the EA's own schedule space
(take-offs on the chromosome's integer wait slots, §2.5.3), and the EA gap is also
given against that optimum: the difference between the two gaps is what the chromosome
cannot represent, the rest is search. With ``front=True`` as well, the EA-space front is
computed too and ``hv_ratio_ea_space`` is the EA's hypervolume over that of the union of
the EA-space front and the EA's points.

``first_wait`` ("downtime", the thesis's chromosome, default | "horizon", an extension)
is the EA's bound of the wait before the first flight (``heuristics.moea.chromosome``); the
EA-space MILP uses the same bound.

What the chromosome allows at best (with ``front`` and ``ea_space``): ``representable_*`` —
the optimum minus the EA-space optimum (weighted sum), and the hypervolume of the proven
EA-space front over the exact front's: no search over the EA's representation can get closer.

Hypervolume reference point (chosen here): the componentwise minimum over both fronts
minus (1, 1, 1 h). The exact front is complete when every sub-MILP is proven
(``front_exact_proven``; :func:`~airsurv_opt.solve.coverage_milp.pareto_front` enumerates the integer
levels of f1 and f2); the ratio is also given against the union of both fronts (``hv_ratio_union`` <= 1
always, = ``hv_ratio`` for a complete front).

With ``memetic=True`` the memetic method (``coverage plan --method memetic``: the EA with the same
seeds, population and generation cap, then local search, patrol immigrants and MILP steps) gets the
same fields (``memetic_*``) and, with ``front``, its hypervolume ratio to the exact front
(``hv_ratio_memetic``).

``front_method`` "ti" (with ``front``) computes the certified front instead
(:func:`~airsurv_opt.solve.coverage_front.certified_front`: the time-indexed master bounds each (f1, f2)
level, the MILP closes the levels it leaves open, within ``front_total_limit`` s per instance and
``front_time_limit`` s per solve; the EA's and the memetic method's points are its known plans):
``front_exact`` are the lower points (the exact front when ``front_exact_proven``), ``front_upper`` the
upper points, and ``hv_ratio_<name>_certified`` = HV(front) / HV(upper points) is a proven lower bound
of the ratio to the exact front (``hv_ratio``, ``hv_ratio_memetic``: over the lower points).

Each row names the bound's scope (``exact_bound_scope``; "full" = (2.1)-(2.25) as stated).

``exact_method`` "milp" (default) solves the MILP; "ti" is ``coverage solve --method ti`` (the
time-indexed flight-column relaxation, the patrol heuristic and memetic method against it, then the
MILP from the best plan; :func:`~airsurv_opt.solve.coverage_solve.solve_time_indexed`): its proofs
are the relaxation's or the MILP's, its plan may come from the heuristics; "cp" and "auto" are
``coverage solve --method cp`` (CP-SAT slot models, aircraft reaching disjoint POIs) and ``--method auto``.

An issue is recorded when the EA or the memetic method exceeds a proven bound (it never may) or when the
MILP and the evaluator disagree.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from airsurv_opt import params
from airsurv_opt.instances.coverage_small import small_instance
from airsurv_opt.instances.library import open_instance
from airsurv_opt.runner import RunRecords, run_many
from airsurv_opt.solve.coverage_milp import (
    hypervolume,
    nondominated,
    pareto_front,
    solve_coverage_milp,
)
from airsurv_opt.solve.coverage_milp import proven as proven_for_model

if TYPE_CHECKING:
    from pathlib import Path

SUITES = ("small", "fixtures")
EXACT_METHODS = ("milp", "ti", "cp", "auto")
FRONT_METHODS = ("milp", "ti")


def suite_specs(suite: str, seeds: int) -> list[str]:
    """The instance names of a suite: small/seed-0 .. small/seed-(seeds-1), or the hand-made fixtures."""
    from airsurv_opt.instances.coverage_small import FIXTURES

    params.choice(suite, "suite", SUITES)
    params.integer(seeds, "seeds", minimum=1)
    if suite == "small":
        return [f"small/seed-{s}" for s in range(seeds)]
    return [f"small/{k}" for k in FIXTURES]


def check_crossval_parameters(*, suite: str = "small", seeds: int = 5, time_limit: float = 60.0,
                              solver: str = "highs", kappa: int | str | None = "auto", ea_seeds: int = 1, pop_size: int = 128,
                              max_gen: int = 100, front: bool = False, front_time_limit: float = 20.0,
                              out: Path | str | None = None, ea_space: bool = False, warm_start: bool = False,
                              first_wait: str = "downtime", exact_method: str = "milp", front_method: str = "milp",
                              front_total_limit: float = 600.0) -> None:
    """Refuse a bad parameter of :func:`run_crossval_coverage` before any work (one line naming it)."""
    from airsurv_opt.heuristics.moea.methods import check_plan_parameters
    from airsurv_opt.solve.coverage_milp import check_milp_parameters

    suite_specs(suite, seeds)
    params.choice(exact_method, "exact_method", EXACT_METHODS)
    if exact_method != "milp" and warm_start:
        from airsurv_opt.errors import ParameterError

        raise ParameterError(f"warm_start: the exact method '{exact_method}' makes its own start; drop --warm-start")
    check_milp_parameters(solver=solver, time_limit=time_limit, kappa=kappa, first_wait=first_wait)
    params.time_limit(front_time_limit, "front_time_limit")
    params.choice(front_method, "front_method", FRONT_METHODS)
    params.time_limit(front_total_limit, "front_total_limit")
    params.integer(ea_seeds, "ea_seeds", minimum=1)
    check_plan_parameters(pop_size=pop_size, max_gen=max_gen, first_wait=first_wait)
    params.output_file(out, "out")


def _heuristic_fields(prefix: str, results: list, exact, ref: float | None, proven: bool,
                      issues: list[str]) -> dict[str, Any]:
    """The row fields of one heuristic (the EA or the memetic method) over its seeds, and an issue when
    its best feasible plan exceeds a bound that holds for the full problem (it never may)."""
    best = _best_feasible(results)
    obj = None if best is None else best.objective
    gap_abs = gap_rel = None
    if ref is not None and obj is not None:
        gap_abs = ref - obj
        gap_rel = gap_abs / max(abs(ref), 1e-9)
        if exact.bound is not None and obj > exact.bound + 1e-6 and exact.stats.get("bound_scope") == "full":
            issues.append(f"{prefix} {obj} exceeds the proven bound {exact.bound}")
    return {f"{prefix}_objective": obj, f"{prefix}_objectives": [r.objective for r in results],
            f"{prefix}_f": None if best is None else [best.evaluation[k] for k in ("f1", "f2", "f3")],
            f"{prefix}_time_s": float(sum(r.time_s for r in results)),
            f"{prefix}_exceeds_optimum": bool(proven and obj is not None and obj > exact.objective + 1e-9),
            f"{prefix}_gap_abs": gap_abs, f"{prefix}_gap_rel": gap_rel}


def _best_feasible(results: list):
    """The feasible result of highest objective (None when none is feasible)."""
    feas = [r for r in results if r.evaluation["feasible"]]
    return max(feas, key=lambda r: r.objective) if feas else None


def _front_points(results: list) -> list:
    """Non-dominated (f1, f2, f3) of heuristic runs: their final fronts and chosen plans."""
    pts = []
    for r in results:
        pts += [p[:3] for p in r.stats.get("pareto_front", [])]
        if r.evaluation and r.evaluation["feasible"]:
            pts.append([r.evaluation[k] for k in ("f1", "f2", "f3")])
    return nondominated(pts) if pts else []


def crossval_coverage_row(spec: str, *, time_limit: float = 60.0, solver: str = "highs", kappa: int | str | None = "auto",
                          ea_seeds: int = 1, pop_size: int = 128, max_gen: int = 100, front: bool = False,
                          front_time_limit: float = 20.0, ea_space: bool = False,
                          warm_start: bool = False, first_wait: str = "downtime", memetic: bool = False,
                          exact_method: str = "milp", front_method: str = "milp",
                          front_total_limit: float = 600.0) -> dict[str, Any]:
    from airsurv_opt.evaluation.coverage import MissionPlan
    from airsurv_opt.heuristics.moea import plan_coverage

    inst = open_instance("coverage", spec)
    # select="ws": the EA's best (2.36), the quantity the MILP maximises
    eas = [plan_coverage(inst, "nsga2", seed=s, pop_size=pop_size, max_gen=max_gen, select="ws",
                         first_wait=first_wait) for s in range(ea_seeds)]
    best = _best_feasible(eas)
    start = MissionPlan.from_dict(inst, best.solution) if (warm_start and best is not None) else None
    if exact_method != "milp":
        from airsurv_opt.solve.coverage_solve import solve_coverage

        exact = solve_coverage(inst, method=exact_method, time_limit=time_limit, seed=0)
    else:
        exact = solve_coverage_milp(inst, objective="ws", solver=solver, time_limit=time_limit, kappa=kappa,
                                    warm_start=start)
    proven = exact.status.value == "optimal"
    ref = exact.objective if proven else exact.bound
    issues = []
    if exact.status.value == "error":
        issues.append(f"exact: {exact.message}")
    if exact.stats.get("agree") is False:
        issues.append(f"exact: {exact.message}")
    ea_fields = _heuristic_fields("ea", eas, exact, ref, proven, issues)
    row = {
        "instance": inst.name, "n_cells": inst.n_pois, "n_aircraft": inst.n_aircraft, "horizon_h": inst.horizon_h,
        "exact_status": exact.status.value, "exact_objective": exact.objective, "exact_bound": exact.bound,
        "exact_gap": exact.gap, "exact_time_s": exact.time_s, "exact_bounds": exact.stats.get("bounds"),
        "exact_bound_scope": exact.stats.get("bound_scope"), "exact_method": exact_method,
        "exact_bound_source": exact.stats.get("bound_source"),
        "exact_f": None if exact.evaluation is None else [exact.evaluation[k] for k in ("f1", "f2", "f3")],
        **ea_fields, "ea_seeds": ea_seeds, "ea_pop": pop_size, "first_wait": first_wait,
        "gap_reference": "optimum" if proven else "bound",
        "issues": issues, "exact": exact.to_dict(),
        "exact_warm_start": exact.stats.get("warm_start"),
    }
    mems = []
    if memetic:  # beyond the thesis: the EA, then local search and MILP steps (same seeds, population, cap)
        from airsurv_opt.solve.coverage_memetic import plan_memetic

        mems = [plan_memetic(inst, seed=s, pop_size=pop_size, max_gen=max_gen, select="ws", first_wait=first_wait)
                for s in range(ea_seeds)]
        row.update(_heuristic_fields("memetic", mems, exact, ref, proven, issues))
    if start is not None and not (exact.stats.get("warm_start") or {}).get("used"):
        # the MILP must accept every plan the evaluator calls feasible, unless the plan needs
        # more visit indices / flights than the model's bounds allow
        why = (exact.stats.get("warm_start") or {}).get("why", "")
        if "index bounds" not in why:
            issues.append(f"exact model rejects the EA's feasible plan: {why}")
    if ea_space:
        sub = solve_coverage_milp(inst, objective="ws", solver=solver, time_limit=time_limit, kappa=kappa,
                                  ea_schedule_space=True, first_wait=first_wait, warm_start=start)
        # a proof over the EA's space is a restricted one (status feasible, stats.restricted_optimal)
        row.update({"ea_space_status": sub.status.value, "ea_space_proven": proven_for_model(sub),
                    "ea_space_objective": sub.objective, "ea_space_bound": sub.bound, "ea_space_time_s": sub.time_s,
                    "ea_space_scope": sub.stats.get("bound_scope")})
        if proven_for_model(sub) and row["ea_objective"] is not None:
            row["ea_space_gap_abs"] = sub.objective - row["ea_objective"]
            row["ea_space_gap_rel"] = (sub.objective - row["ea_objective"]) / max(abs(sub.objective), 1e-9)
    if front and front_method == "ti":
        row.update(_certified_front_fields(inst, _front_points(eas), _front_points(mems), front_time_limit,
                                           front_total_limit))
    elif front:
        pf = pareto_front(inst, solver=solver, time_limit=front_time_limit, kappa=kappa)
        ea_nd = _front_points(eas)
        mem_nd = _front_points(mems)
        ex = pf["points"]
        row.update({"front_exact": ex, "front_exact_proven": pf["exact"], "front_time_s": pf["time_s"],
                    "front_ea": ea_nd, **({"front_memetic": mem_nd} if memetic else {})})
        sub_ex = []
        if ea_space:  # the front of the EA's own schedule space: HV lost to search alone
            pf_sub = pareto_front(inst, solver=solver, time_limit=front_time_limit, kappa=kappa,
                                  ea_schedule_space=True, first_wait=first_wait)
            sub_ex = pf_sub["points"]
            row.update({"front_ea_space": sub_ex, "front_ea_space_proven": pf_sub["exact"],
                        "front_ea_space_time_s": pf_sub["time_s"]})
        if ex and ea_nd:
            allp = np.array(ex + ea_nd + mem_nd + sub_ex)
            ref_pt = allp.min(axis=0) - np.array([1.0, 1.0, 1.0])  # one reference point for all ratios
            hv_ex = hypervolume(ex, ref_pt)
            hv_ea = hypervolume(ea_nd, ref_pt)
            hv_un = hypervolume(nondominated(ex + ea_nd + mem_nd), ref_pt)
            row.update({"hv_ref": ref_pt.tolist(), "hv_exact": hv_ex, "hv_ea": hv_ea,
                        "hv_ratio": hv_ea / hv_ex if hv_ex > 0 else None,
                        "hv_ratio_union": hv_ea / hv_un if hv_un > 0 else None})
            if mem_nd:
                hv_mem = hypervolume(mem_nd, ref_pt)
                row.update({"hv_memetic": hv_mem, "hv_ratio_memetic": hv_mem / hv_ex if hv_ex > 0 else None,
                            "hv_ratio_memetic_union": hv_mem / hv_un if hv_un > 0 else None})
            if sub_ex:
                hv_sub = hypervolume(nondominated(sub_ex + ea_nd), ref_pt)
                row["hv_ratio_ea_space"] = hv_ea / hv_sub if hv_sub > 0 else None
    return row


def _certified_front_fields(inst, ea_nd: list, mem_nd: list, level_time_limit: float, total: float) -> dict:
    """``front_method="ti"``: the certified front (:func:`~airsurv_opt.solve.coverage_front.certified_front`,
    the heuristics' points given as known plans) and the hypervolumes: ``hv_ratio_*`` over the lower
    points (the exact front when ``front_exact_proven``), ``hv_ratio_*_certified`` over the upper
    points (a proven lower bound of the ratio to the exact front)."""
    from airsurv_opt.solve.coverage_front import certified_front, front_hypervolumes

    cf = certified_front(inst, ea_nd + mem_nd, time_limit=total, level_time_limit=level_time_limit)
    fronts = {"ea": ea_nd, **({"memetic": mem_nd} if mem_nd else {})}
    hv = front_hypervolumes(cf["lower"], cf["upper"], fronts)
    out = {"front_method": "ti", "front_exact": cf["lower"], "front_upper": cf["upper"],
           "front_exact_proven": cf["exact"], "front_complete": cf["complete"], "front_levels": cf["levels"],
           "front_time_s": cf["time_s"], "front_ea": ea_nd, **({"front_memetic": mem_nd} if mem_nd else {}), **hv,
           "hv_exact": hv.get("hv_lower")}
    for name in fronts:
        out["hv_ratio" if name == "ea" else f"hv_ratio_{name}"] = hv.get(f"hv_ratio_{name}_known")
    return out


def _task(task: dict) -> dict:
    kw = {k: v for k, v in task.items() if k not in ("key", "version")}
    kw.setdefault("ea_space", False)
    kw.setdefault("warm_start", False)
    kw.setdefault("first_wait", "downtime")
    kw.setdefault("memetic", False)
    kw.setdefault("exact_method", "milp")
    kw.setdefault("front_method", "milp")
    return crossval_coverage_row(kw.pop("spec"), **kw)


def run_crossval_coverage(specs: Sequence[str] | None = None, *, suite: str = "small", seeds: int = 5,
                          time_limit: float = 60.0, solver: str = "highs", kappa: int | str | None = "auto", ea_seeds: int = 1,
                          pop_size: int = 128, max_gen: int = 100, front: bool = False,
                          front_time_limit: float = 20.0, out: Path | str | None = None,
                          progress: bool = False, ea_space: bool = False,
                          warm_start: bool = False, first_wait: str = "downtime", memetic: bool = False,
                          exact_method: str = "milp", front_method: str = "milp",
                          front_total_limit: float = 600.0) -> RunRecords:
    """:func:`crossval_coverage_row` for each instance (``specs``, or the ``suite`` with
    ``seeds`` instances), one at a time (timings stay comparable), streamed to the JSON-lines
    file ``out``; a rerun reuses the rows whose whole task (parameters and code version) matches.
    Every parameter is checked (and every instance opened) before the first row runs. Returns the
    rows (a :class:`~airsurv_opt.runner.RunRecords`: ``computed`` now, ``reused`` from ``out``)."""
    from airsurv_opt import __version__

    check_crossval_parameters(suite=suite, seeds=seeds, time_limit=time_limit, solver=solver, kappa=kappa,
                              ea_seeds=ea_seeds, pop_size=pop_size, max_gen=max_gen, front=front,
                              front_time_limit=front_time_limit, out=out, ea_space=ea_space, warm_start=warm_start,
                              first_wait=first_wait, exact_method=exact_method, front_method=front_method,
                              front_total_limit=front_total_limit)
    specs = list(specs) if specs else suite_specs(suite, seeds)
    for s in specs:
        open_instance("coverage", s)  # a bad name is refused now, not as a failed row
    tasks = [{"key": f"{s}|tl={time_limit}|{solver}|k={kappa}|ea={ea_seeds}x{pop_size}x{max_gen}|front={front}"
                     + ("|ea_space" if ea_space else "") + ("|warm" if warm_start else "")
                     + ("" if first_wait == "downtime" else f"|first_wait={first_wait}")
                     + ("|memetic" if memetic else "") + ("" if exact_method == "milp" else f"|exact={exact_method}")
                     + ("" if not front or front_method == "milp" else f"|front={front_method}x{front_total_limit}"),
              "spec": s, "time_limit": time_limit, "solver": solver, "kappa": kappa, "ea_seeds": ea_seeds,
              "pop_size": pop_size, "max_gen": max_gen, "front": front, "front_time_limit": front_time_limit,
              "ea_space": ea_space, "warm_start": warm_start, "first_wait": first_wait,
              **({"memetic": True} if memetic else {}),
              **({} if exact_method == "milp" else {"exact_method": exact_method}),
              **({} if front_method == "milp" else {"front_method": front_method, "front_total_limit": front_total_limit}),
              "version": __version__}
             for s in specs]
    records = run_many(tasks, _task, out=out, executor="serial", progress=progress)
    rows = [r["result"] if "result" in r else {"instance": r["task"]["spec"], "issues": [r["error"]]} for r in records]
    return RunRecords(rows, computed=getattr(records, "computed", len(rows)), reused=getattr(records, "reused", 0))


def summarise(rows: list[dict]) -> dict:
    """Suite summary: proven instances, EA never above a proven optimum, mean EA gaps, HV ratios."""
    proven = [r for r in rows if r.get("exact_status") == "optimal"]
    gaps = [r["ea_gap_rel"] for r in proven if r.get("ea_gap_rel") is not None]
    gaps_abs = [r["ea_gap_abs"] for r in proven if r.get("ea_gap_abs") is not None]
    hv = [r["hv_ratio"] for r in rows if r.get("hv_ratio") is not None]
    hvu = [r["hv_ratio_union"] for r in rows if r.get("hv_ratio_union") is not None]
    hvs = [r["hv_ratio_ea_space"] for r in rows if r.get("hv_ratio_ea_space") is not None]
    sub = [r["ea_space_gap_rel"] for r in rows if r.get("ea_space_gap_rel") is not None]
    sub_abs = [r["ea_space_gap_abs"] for r in rows if r.get("ea_space_gap_abs") is not None]
    rep_gap = [r["exact_objective"] - r["ea_space_objective"] for r in proven
               if r.get("ea_space_proven") or r.get("ea_space_status") == "optimal"]
    rep_hv = [hypervolume(nondominated(r["front_ea_space"]), np.array(r["hv_ref"])) / r["hv_exact"]
              for r in rows if r.get("front_ea_space") and r.get("front_ea_space_proven") and r.get("hv_exact")]
    mem_abs = [r["memetic_gap_abs"] for r in proven if r.get("memetic_gap_abs") is not None]
    hvm = [r["hv_ratio_memetic"] for r in rows if r.get("hv_ratio_memetic") is not None]
    hvm_c = [r["hv_ratio_memetic_certified"] for r in rows if r.get("hv_ratio_memetic_certified") is not None]
    hv_c = [r["hv_ratio_ea_certified"] for r in rows if r.get("hv_ratio_ea_certified") is not None]
    memetic = {} if not any("memetic_objective" in r for r in rows) else {
        "memetic_exceeds_optimum": sum(bool(r.get("memetic_exceeds_optimum")) for r in rows),
        "mean_memetic_gap_abs_proven": float(np.mean(mem_abs)) if mem_abs else None,
        "max_memetic_gap_abs_proven": float(np.max(mem_abs)) if mem_abs else None,
        "mean_hv_ratio_memetic": float(np.mean(hvm)) if hvm else None,
        "min_hv_ratio_memetic": float(np.min(hvm)) if hvm else None,
        "min_hv_ratio_memetic_certified": float(np.min(hvm_c)) if hvm_c else None,
    }
    return {
        "instances": len(rows), "proven_optimal": len(proven),
        "ea_exceeds_optimum": sum(bool(r.get("ea_exceeds_optimum")) for r in rows),
        "mean_ea_gap_rel_proven": float(np.mean(gaps)) if gaps else None,
        "mean_ea_gap_abs_proven": float(np.mean(gaps_abs)) if gaps_abs else None,
        "ea_space_proven": len(sub),
        "mean_ea_gap_rel_ea_space": float(np.mean(sub)) if sub else None,
        "mean_ea_gap_abs_ea_space": float(np.mean(sub_abs)) if sub_abs else None,
        "mean_hv_ratio": float(np.mean(hv)) if hv else None,
        "mean_hv_ratio_union": float(np.mean(hvu)) if hvu else None,
        "mean_hv_ratio_ea_space": float(np.mean(hvs)) if hvs else None,
        "fronts_proven": sum(bool(r.get("front_exact_proven")) for r in rows),
        "mean_hv_ratio_certified": float(np.mean(hv_c)) if hv_c else None,
        # the best any search in the chromosome's space can do (proven EA-space optima / fronts)
        "representable_gap_abs": [float(x) for x in rep_gap],
        "mean_representable_gap_abs": float(np.mean(rep_gap)) if rep_gap else None,
        "representable_hv_ratio": [float(x) for x in rep_hv],
        **memetic,
        "issues": sum(len(r.get("issues", [])) for r in rows),
    }


__all__ = ["check_crossval_parameters", "crossval_coverage_row", "run_crossval_coverage", "small_instance", "suite_specs", "summarise"]
