"""Benchmark of the exact coverage MILP: certified bounds for the thesis scenarios next to
the EA, and the largest size solved to proven optimality per time budget.

* **Scenario bounds** (``coverage/scenario-1``, ``-tr4``): the full MILP has ~55 visits
  per flight and ~17 possible flights per aircraft, far beyond an LP solve; the bounds
  come from a relaxation of the MILP that keeps only its length/time constraints
  ((2.16)-(2.19) with every leg at least its smallest possible length, see
  :func:`relaxation_bounds`), valid for every feasible plan. They are compared with the
  EA's values (NSGA-II, this run, and the coverage benchmark's mean if its JSON exists).
* **Size ladder** (:func:`~airsurv_opt.instances.coverage_small.ladder_instance`, 2
  aircraft, flights per aircraft 3, kappa 1): the weighted sum (2.36) per size and time
  budget; the largest size with status ``optimal`` per budget is stated. With kappa=1 and
  3 flights the proof is for that restricted model (stated in each row).

Records stream to ``<out>/coverage_exact.jsonl`` (resumable); ``coverage_exact.json`` and
``coverage_exact.md`` hold the summary.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

from airsurv_opt.benchmarks.coverage_bound import ea_means
from airsurv_opt.benchmarks.machine import machine_info
from airsurv_opt.runner import run_many
from airsurv_opt.solve.coverage_bounds import relaxation_bounds


def _scenario_task(task: dict) -> dict:
    from airsurv_opt.heuristics.moea import plan_coverage
    from airsurv_opt.instances import load

    inst = load(task["instance"])
    t0 = time.perf_counter()
    rb = relaxation_bounds(inst)
    rb["time_bound_s"] = time.perf_counter() - t0
    ea = plan_coverage(inst, "nsga2", seed=task["seed"], pop_size=task["pop"], max_gen=task["max_gen"],
                       select="ws")
    ev = ea.evaluation
    rb["ea"] = {"f1": ev["f1"], "f2": ev["f2"], "f3": ev["f3"], "ws": ev["ws"], "time_s": ea.time_s,
                "pop": task["pop"], "seed": task["seed"], "feasible": ev["feasible"]}
    rb["ea_gap_upper"] = {"f1": (rb["f1_bound"] - ev["f1"]) / rb["f1_bound"],
                          "f2": (rb["f2_bound"] - ev["f2"]) / rb["f2_bound"],
                          "ws": (rb["ws_bound"] - ev["ws"]) / abs(rb["ws_bound"])}
    return rb


def _ladder_task(task: dict) -> dict:
    from airsurv_opt.instances.coverage_small import ladder_instance
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp

    inst = ladder_instance(task["n"], task["aircraft"])
    start = task.get("start", "cold")
    r = solve_coverage_milp(inst, objective="ws", solver=task["solver"], time_limit=task["budget"],
                            kappa=task["kappa"], flights=task["flights"],
                            warm_start=None if start == "cold" else start)
    ws = r.stats.get("warm_start") or {}
    return {"instance": inst.name, "n_cells": inst.n_pois, "n_aircraft": inst.n_aircraft, "budget_s": task["budget"],
            "start": start, "start_used": ws.get("used"), "start_ws": ws.get("plan_ws"),
            "status": r.status.value, "objective": r.objective, "bound": r.bound, "gap": r.gap, "time_s": r.time_s,
            "n_vars": r.stats.get("n_vars"), "n_constraints": r.stats.get("n_constraints"),
            "nodes": r.stats.get("nodes"), "bounds": r.stats.get("bounds"), "agree": r.stats.get("agree"),
            "bound_scope": r.stats.get("bound_scope"), "restricted_optimal": r.stats.get("restricted_optimal")}


#: default output folder (the CLI's work_path("bench")); the tracked benchmarks/results/ only when asked
DEFAULT_OUT = "airsurv-runs/bench"
STARTS = ("cold", "ea")


def check_exact_benchmark_parameters(*, sizes: Sequence[int] = (4, 6, 8, 10, 12),
                                     budgets: Sequence[float] = (60.0,), aircraft: int = 2, flights: int = 3,
                                     kappa: int = 1, solver: str = "highs", ea_pop: int = 128, ea_max_gen: int = 100,
                                     starts: Sequence[str] = STARTS,
                                     scenarios: Sequence[str] = ("coverage/scenario-1", "coverage/scenario-1-tr4"),
                                     out_dir: Path | str = DEFAULT_OUT, resume: bool = True) -> None:
    """Refuse a bad parameter of :func:`run_coverage_exact_benchmark` before any work (one line naming it)."""
    from airsurv_opt import params
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.heuristics.moea.methods import MIN_POP
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.solve.coverage_milp import check_milp_parameters

    for name, values in (("sizes", sizes), ("budgets", budgets), ("starts", starts)):
        if isinstance(values, str) or not len(values):
            raise ParameterError(f"{name}: must be a non-empty list, got {values!r}")
    for n in sizes:
        params.integer(n, "sizes", minimum=1)
    for b in budgets:
        params.time_limit(b, "budgets")
    for st in starts:
        params.choice(st, "starts", STARTS)
    params.integer(aircraft, "aircraft", minimum=1)
    check_milp_parameters(solver=solver, kappa=kappa, flights=flights)
    params.integer(ea_pop, "ea_pop", minimum=MIN_POP)
    params.integer(ea_max_gen, "ea_max_gen", minimum=1)
    for sc in scenarios:
        open_instance("coverage", sc)
    params.output_dir(out_dir, "out_dir")


def run_coverage_exact_benchmark(*, sizes: Sequence[int] = (4, 6, 8, 10, 12), budgets: Sequence[float] = (60.0,),
                                 aircraft: int = 2, flights: int = 3, kappa: int = 1, solver: str = "highs",
                                 ea_pop: int = 128, ea_max_gen: int = 100, starts: Sequence[str] = STARTS,
                                 scenarios: Sequence[str] = ("coverage/scenario-1", "coverage/scenario-1-tr4"),
                                 out_dir: Path | str = DEFAULT_OUT, resume: bool = True,
                                 progress: bool = False) -> dict:
    """Run the scenario bounds and the ladder (tasks reused from ``coverage_exact.jsonl`` only when they
    match whole, code version included), write ``coverage_exact.json``/``.md`` unless nothing was computed
    and they exist (``note`` says which happened)."""
    from airsurv_opt import __version__
    from airsurv_opt.benchmarks.machine import write_reports

    check_exact_benchmark_parameters(sizes=sizes, budgets=budgets, aircraft=aircraft, flights=flights, kappa=kappa,
                                     solver=solver, ea_pop=ea_pop, ea_max_gen=ea_max_gen, starts=starts,
                                     scenarios=scenarios, out_dir=out_dir, resume=resume)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [{"key": f"scenario|{s}|ea={ea_pop}x{ea_max_gen}", "kind": "scenario", "instance": s, "seed": 0,
              "pop": ea_pop, "max_gen": ea_max_gen, "version": __version__} for s in scenarios]
    for start in starts:
        for budget in budgets:
            for n in sizes:
                key = f"ladder|{n}x{aircraft}|w={flights}|k={kappa}|{solver}|{budget:g}s" + ("" if start == "cold"
                                                                                           else f"|start={start}")
                tasks.append({"key": key, "kind": "ladder", "n": n, "aircraft": aircraft, "flights": flights,
                              "kappa": kappa, "solver": solver, "budget": budget, "start": start,
                              "version": __version__})
    recs = run_many(tasks, _task, out=out / "coverage_exact.jsonl", executor="serial", progress=progress,
                    resume=resume)
    scen = {r["task"]["instance"]: r.get("result", {"error": r.get("error")}) for r in recs
            if r["task"]["kind"] == "scenario"}
    ladder = [r.get("result", {"error": r.get("error"), **r["task"]}) for r in recs if r["task"]["kind"] == "ladder"]
    largest = {}
    for start in starts:
        for budget in budgets:
            solved = [r["n_cells"] for r in ladder if r.get("budget_s") == budget and r.get("start", "cold") == start
                      and (r.get("status") == "optimal" or r.get("restricted_optimal"))]  # proven for its scope
            largest[f"{budget:g}" + ("" if start == "cold" else f" ({start} start)")] = max(solved) if solved else None
    summary = {"scenarios": scen, "ea_bench": ea_means(out),
               "ladder": ladder, "largest_proven_cells_per_budget_s": largest,
               "ladder_setup": {"aircraft": aircraft, "flights": flights, "kappa": kappa, "solver": solver}}
    meta = {"machine": machine_info(), "command": _command(sizes, budgets, aircraft, flights, kappa, solver, ea_pop, starts),
            "version": __version__, "rows_computed": recs.computed, "rows_reused": recs.reused}
    note = write_reports(out, {"coverage_exact.json": json.dumps({**meta, "summary": summary}, indent=1, default=str),
                               "coverage_exact.md": _markdown(meta, summary)},
                         computed=recs.computed, reused=recs.reused)
    return {"summary": summary, "out": str(out), "note": note, "computed": recs.computed, "reused": recs.reused}


def _task(task: dict) -> dict:
    return _scenario_task(task) if task["kind"] == "scenario" else _ladder_task(task)


def _command(sizes, budgets, aircraft, flights, kappa, solver, ea_pop, starts) -> str:
    return ("python -c 'from airsurv_opt.benchmarks.coverage_exact import run_coverage_exact_benchmark as r; "
            f"r(sizes={tuple(sizes)}, budgets={tuple(budgets)}, aircraft={aircraft}, flights={flights}, "
            f"kappa={kappa}, solver=\"{solver}\", ea_pop={ea_pop}, starts={tuple(starts)})'")


def _f(x, spec=".4g"):
    return "–" if x is None else format(x, spec)


def _markdown(meta: dict, s: dict) -> str:
    m = meta["machine"]
    lines = ["# bench coverage exact (thesis Ch. 2, MILP (2.1)-(2.25))", "",
             f"Machine: {m.get('cpu', m)}; date {m.get('date', '')}. Shared 2-core machine: times are indicative.",
             f"Command: `{meta['command']}` (resumable from coverage_exact.jsonl).",
             *([f"Runs: {meta['rows_computed']} computed in this run, {meta['rows_reused']} reused from "
                f"coverage_exact.jsonl (same task and code version {meta.get('version', '?')})."]
               if "rows_computed" in meta else []), "",
             "## Certified upper bounds for the thesis scenarios vs the EA", "",
             "Relaxation of the MILP keeping only the length/time constraints (2.16)-(2.19) with every leg at its "
             "smallest possible length (see `relaxation_bounds`); f3 <= 0. EA: NSGA-II (§2.5), seed 0, this run; "
             "`EA bench` is the mean of `bench coverage` (its reports in this folder) when present. The plans of "
             "`coverage solve` (the patrol heuristic) against the same bound: `bench coverage-bound`, "
             "coverage_bound.md.", "",
             "| instance | f1 bound | EA f1 | f2 bound | EA f2 | ws bound | EA ws | EA f3 | EA bench f1 / f2 | "
             "max gap f1 | max gap f2 | max gap ws |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in s["scenarios"].items():
        if "error" in r:
            lines.append(f"| {name} | error: {r['error']} |")
            continue
        eb = s.get("ea_bench", {}).get(name)
        ebs = "–" if not eb else f"{eb['f1']:.1f} / {eb['f2']:.1f} (n={eb['n']}, {eb['report']})"
        g = r["ea_gap_upper"]
        lines.append(f"| {name} | {r['f1_bound']} | {r['ea']['f1']:.0f} | {r['f2_bound']} | {r['ea']['f2']:.0f} | "
                     f"{r['ws_bound']:.4f} | {r['ea']['ws']:.4f} | {r['ea']['f3']:.2f} | {ebs} | {g['f1']:.1%} | "
                     f"{g['f2']:.1%} | {g['ws']:.1%} |")
    lines += ["", "`max gap` = (bound - EA) / bound: the EA is at most this far from the optimum "
              "(the bounds are not tight, so the true gap is smaller).", "",
              "## Largest size proven optimal per time budget", "",
              f"Ladder: {s['ladder_setup']}; weighted sum (2.36); proven = the solver's proof for the model in the "
              "`bound scope` column: status `optimal` for the full problem (2.1)-(2.25), `feasible` with "
              "`restricted_optimal` for a restricted model (smaller kappa or flight caps).", "",
              "Start `ea`: the NSGA-II plan (pop 128, seed 0) is given to HiGHS as a MIP start "
              "(`solve_coverage_milp(..., warm_start=\"ea\")`); its time is included. The proof stays HiGHS's.", "",
              "| instance | cells | start | budget s | status | ws | bound | gap | time s | vars | cons | nodes | agree | bound scope |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in s["ladder"]:
        if "error" in r:
            lines.append(f"| ladder-{r.get('n')} | {r.get('n')} | {r.get('budget')} | error: {r['error']} |")
            continue
        lines.append(f"| {r['instance']} | {r['n_cells']} | {r.get('start', 'cold')} | {r['budget_s']:g} | {r['status']} | {_f(r['objective'])} | "
                     f"{_f(r['bound'])} | {_f(r['gap'])} | {r['time_s']:.1f} | {r['n_vars']} | {r['n_constraints']} | "
                     f"{r['nodes']} | {r['agree']} | {r['bound_scope']} |")
    lines += ["", "Largest number of cells proven optimal (for the row's bound scope) per budget (s): "
              + ", ".join(f"{k} s: {v}" for k, v in s["largest_proven_cells_per_budget_s"].items()), ""]
    return "\n".join(lines)
