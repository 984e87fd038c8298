"""`airsurv-opt coverage ...`, `bench coverage`, `bench coverage-exact`, `crossval coverage` (wired by cli.py from the family registry).

Module level: only the standard library, typer and the light CLI helpers (start-up time is measured);
rich, numpy, pymoo, pyomo are imported inside the commands.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer

from airsurv_opt import cli_coverage_exact, params
from airsurv_opt.cli_common import FIRST_WAIT_OPTION, clean_errors, command_group, console, json_stdout, work_path
from airsurv_opt.cli_coverage_exact import INSTANCE_HELP, comma_list, legend, num
from airsurv_opt.errors import InstanceError, ParameterError

app = command_group("Multi-period coverage path planning and scheduling (thesis Ch. 2).")



def _table(title: str, inst: Any, ev: dict, time_s: float | None = None) -> None:
    from rich.table import Table

    t = Table(title=title)
    for c in ("feasible", "f1", "f2", "f3 (h)", "(2.20)", "f4 (km)", "ws (2.36)", "flights per aircraft", "time s"):
        t.add_column(c)
    revisit = "met" if ev["f3"] >= -1e-9 else f"violated by {num(-ev['f3'], '.3f')} h"
    t.add_row(str(ev["feasible"]), num(ev["f1"], ".0f"), num(ev["f2"], ".0f"), num(ev["f3"], ".3f"), revisit,
              num(ev["f4"], ".0f"), num(ev["ws"], ".5f"), ", ".join(str(n) for n in ev["n_flights"]),
              num(time_s, ".1f"))
    console().print(t)
    console().print(legend(inst), markup=False, highlight=False)


@app.command("plan")
@clean_errors
def plan(
    instance: str = typer.Argument(..., help=INSTANCE_HELP),
    method: str = typer.Option("nsga2", help="nsga2 | weighted | nsga3 | method1 | method2 | method3 | method4 | "
                                             "obj13 | obj23 (§2.6.4-§2.6.6) | memetic (beyond the thesis: the "
                                             "EA up to --max-gen, then generations with local search and MILP "
                                             "fix-and-optimize steps, a CP-SAT step where aircraft reach disjoint "
                                             "POIs; see --time-limit) | patrol (beyond the "
                                             "thesis: TSP cycles flown at minimum downtime, local search, kicks; "
                                             "--pop and --max-gen do not apply)."),
    seed: int = typer.Option(0, help="Seed of Algorithm 1 and of the EA (an integer >= 0)."),
    pop_size: int = typer.Option(1024, "--pop", help="Population size (>= 4)."),
    max_gen: int = typer.Option(200, "--max-gen", help="Generation cap (>= 1; termination: (2.36) stalls < 1e-5 "
                                                       "over 10 generations)."),
    p_c: float = typer.Option(0.7, "--pc", help="Crossover probability p_c in [0, 1] (else mutation)."),
    select: str = typer.Option("feasible-ws", help="§2.5.6 decision: feasible-ws (plans meeting (2.20) first, "
                               "then largest (2.36)) | min-violation (least revisit violation when no plan "
                               "meets (2.20)) | ws (largest (2.36), ignoring (2.20))."),
    first_wait: str = FIRST_WAIT_OPTION,
    time_limit: float | None = typer.Option(None, "--time-limit", help="Wall time (s, > 0) of the whole command "
                                            "(--method memetic or patrol only; default: none, the run ends on its "
                                            "generation, stall or kick budgets)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Folder for plan.json, result.json, pareto.json and "
                                                            "the plots (created; checked before the run)."),
    plots: bool = typer.Option(True, help="With --out: write map, Gantt, Pareto and convergence plots."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Plan a multi-period coverage mission (Algorithm 1 + EA) and score it with the evaluator.

    Exit status: 0 when the plan meets the hard constraints, 1 when it does not, 2 on bad input."""
    import time

    from airsurv_opt.heuristics.moea.methods import PLAN_METHODS, TIMED_METHODS, check_plan_parameters

    t_start = time.perf_counter()
    memetic = method == "memetic"
    check_plan_parameters(method=method, seed=seed, pop_size=pop_size, max_gen=max_gen, p_c=p_c, select=select,
                          first_wait=first_wait, methods=PLAN_METHODS)
    if time_limit is not None:
        if method not in TIMED_METHODS:
            raise ParameterError(f"time_limit: only --method memetic or patrol takes a time limit (method {method!r} "
                                 "ends on its generation budget)")
        params.time_limit(time_limit)
    params.output_dir(out_dir, "out_dir")
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from airsurv_opt.evaluation.coverage import MissionPlan
    from airsurv_opt.heuristics.moea import plan_coverage
    from airsurv_opt.instances.library import open_instance

    inst = open_instance("coverage", instance)
    err = console(stderr=True)
    with json_stdout(as_json) as emit:
        show = sys.stderr.isatty() and not as_json and method not in ("method2", "patrol")
        with Progress(TextColumn("generation {task.completed:.0f}"), BarColumn(), TextColumn("best ws {task.fields[ws]}"),
                      TimeElapsedColumn(), console=err, disable=not show, transient=True) as prog:
            task = prog.add_task("ea", total=max_gen, ws="–")

            def on_gen(g, ws):
                prog.update(task, completed=g, total=max(max_gen, g), ws=f"{ws:.5f}")

            if method == "patrol":
                from airsurv_opt.heuristics.coverage_patrol import plan_patrol

                res = plan_patrol(inst, seed=seed, time_limit=time_limit, t_start=t_start)
            elif memetic:
                from airsurv_opt.solve.coverage_memetic import plan_memetic

                res = plan_memetic(inst, seed=seed, pop_size=pop_size, max_gen=max_gen, p_c=p_c, select=select,
                                   first_wait=first_wait, time_limit=time_limit, on_generation=on_gen,
                                   t_start=t_start)
            else:
                res = plan_coverage(inst, method, seed=seed, pop_size=pop_size, max_gen=max_gen, p_c=p_c,
                                    on_generation=on_gen, select=select, first_wait=first_wait)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / "result.json").write_text(res.to_json(indent=1))
            (out_dir / "plan.json").write_text(json.dumps(res.solution, indent=1))
            (out_dir / "pareto.json").write_text(json.dumps({"columns": ["f1", "f2", "f3", "f4"],
                                                             "sense": ["max", "max", "max", "min"],
                                                             "front": res.stats.get("pareto_front", [])}))
            if plots:
                from airsurv_opt import plots as P

                mp = MissionPlan.from_dict(inst, res.solution)
                P.coverage_map(inst, mp, out_dir / "map.png")
                P.coverage_gantt(inst, mp, out_dir / "gantt.png")
                ev = res.evaluation
                P.coverage_pareto(res.stats.get("pareto_front", []), (ev["f1"], ev["f2"], ev["f3"]), out_dir / "pareto.png")
                if res.stats.get("best_ws_history"):
                    P.coverage_convergence(res.stats["best_ws_history"], out_dir / "convergence.png", label=method)
    if as_json:
        emit(res.to_json())
    else:
        _table(f"{inst.name} — {method} (seed {seed}, pop {pop_size}, {res.stats.get('n_gen', 0)} generations)",
               inst, res.evaluation, res.time_s)
        for v in res.evaluation["violations"]:
            err.print(v, markup=False)
        if out_dir is not None:
            console().print(f"written to {out_dir}/", markup=False, highlight=False)
    raise typer.Exit(0 if res.evaluation["feasible"] else 1)


@app.command("evaluate")
@clean_errors
def evaluate(
    plan_file: Path = typer.Argument(..., help="plan.json (or a result.json) written by `coverage plan` or "
                                               "`coverage solve --out`."),
    instance: str | None = typer.Option(None, help="Instance, same rule as `coverage plan`'s INSTANCE "
                                                   "(default: the one named in the plan)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Re-score a stored plan with the evaluator (feasibility, f1..f4, weighted sum).

    Exit status: 0 when the plan meets the hard constraints, 1 when it does not, 2 on bad input."""
    import time

    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan, read_plan_data
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.result import Result, Status

    data = read_plan_data(plan_file)
    name = instance or data.get("instance")
    if not name:
        raise InstanceError(f"{plan_file}: names no instance; pass --instance")
    inst = open_instance("coverage", name)
    t0 = time.perf_counter()
    mp = MissionPlan.from_dict(inst, data, source=str(plan_file))
    ev = evaluate_plan(inst, mp)
    res = Result(problem="coverage", instance=inst.name, method="evaluate",
                 status=Status.FEASIBLE if ev["feasible"] else Status.INFEASIBLE, objective=ev["ws"],
                 time_s=time.perf_counter() - t0, solver="evaluator", sense="max", solution=mp.to_dict(inst),
                 evaluation=ev)
    if as_json:
        print(res.to_json())
    else:
        _table(f"{inst.name} — {plan_file}", inst, ev)
        for v in ev["violations"]:
            console(stderr=True).print(v, markup=False)
    raise typer.Exit(0 if ev["feasible"] else 1)


@app.command("list")
def list_instances(as_json: bool = typer.Option(False, "--json", help="Print only a JSON list of the instances.")) -> None:
    """List the embedded coverage instances (generated ones: small/seed-N, small/<fixture>, small/ladder-N, small/twin-N[-trR])."""
    from airsurv_opt.instances.library import family_names, load

    rows = []
    for name in family_names("coverage"):
        inst = load(name)
        rows.append({"name": name, "cells": inst.n_pois, "aircraft": inst.n_aircraft, "horizon_h": inst.horizon_h,
                     "revisit_h": inst.revisit_h})
    if as_json:
        print(json.dumps(rows))
        return
    for r in rows:
        console().print(f"{r['name']}: {r['cells']} cells, {r['aircraft']} aircraft, {r['horizon_h']:g} h, "
                        f"Tr {r['revisit_h']:g} h", highlight=False, markup=False)


@clean_errors
def bench(
    seeds: int = typer.Option(10, help="Seeds per method and table (>= 1)."),
    pop_size: int = typer.Option(1024, "--pop", help="Population size (>= 4)."),
    max_gen: int = typer.Option(200, "--max-gen", help="Generation cap (>= 1)."),
    tables: str = typer.Option("2.2,2.3,2.4,speed", help="Comma list of 2.2, 2.3, 2.4, 2.6.7 (real-world case), "
                                                         "speed (the pop-1024 run under cProfile)."),
    out_dir: Path = typer.Option(work_path("bench"), "--out", help="Folder of <stem>.jsonl/.json/.md (the tracked "
                                                                   "tables only with --out benchmarks/results)."),
    executor: str = typer.Option("serial", help="serial | local | dask (runs must not share the CPU for timings)."),
    scheduler: str | None = typer.Option(None, help="Dask scheduler address tcp://... (with --executor dask)."),
    resume: bool = typer.Option(True, help="Reuse the runs already in <stem>.jsonl whose whole task matches."),
    methods: str | None = typer.Option(None, help="Comma list: only these methods' rows (e.g. nsga2,method3)."),
    stem: str = typer.Option("coverage", help="File stem of the outputs (<stem>.md/.json/.jsonl)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Tables 2.2-2.4 (mean ± sd over seeds, next to the thesis) and the pop-1024 speed run."""
    from airsurv_opt.benchmarks.coverage import check_benchmark_parameters, run_coverage_benchmark

    kw = dict(seeds=seeds, pop_size=pop_size, max_gen=max_gen, tables=comma_list(tables, "tables"), out_dir=out_dir,
              executor=executor, scheduler=scheduler, resume=resume,
              methods=comma_list(methods, "methods") if methods is not None else None, stem=stem)
    check_benchmark_parameters(**kw)
    with json_stdout(as_json) as emit:
        res = run_coverage_benchmark(**kw, progress=not as_json and sys.stderr.isatty())
    if as_json:
        emit(json.dumps({k: res[k] for k in ("out", "computed", "reused", "summary")}, default=str))
    else:
        console().print((Path(res["out"]) / f"{stem}.md").read_text(), markup=False, highlight=False)
        console().print(res["note"], markup=False, highlight=False)


# the exact MILP's commands join this group
app.command("solve")(cli_coverage_exact.solve)
@clean_errors
def bench_memetic(
    instance: str = typer.Option("coverage/scenario-1", help=INSTANCE_HELP),
    seeds: int = typer.Option(10, help="Seeds, one pair each (>= 2)."),
    pop_size: int = typer.Option(1024, "--pop", help="Population of both methods (>= 4)."),
    max_gen: int = typer.Option(200, "--max-gen", help="Generation cap of the EA (>= 1)."),
    out_dir: Path = typer.Option(work_path("bench"), "--out", help="Folder of coverage_memetic.jsonl/.json/.md (the "
                                                                   "tracked tables only with --out benchmarks/results)."),
    resume: bool = typer.Option(True, help="Reuse the pairs already in coverage_memetic.jsonl whose task matches."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """The memetic method vs the thesis's EA, paired by seed at equal wall time."""
    from airsurv_opt.benchmarks.coverage_memetic import (
        check_memetic_benchmark_parameters,
        run_coverage_memetic_benchmark,
    )

    check_memetic_benchmark_parameters(instance=instance, seeds=seeds, pop_size=pop_size, max_gen=max_gen)
    params.output_dir(out_dir, "out_dir")
    with json_stdout(as_json) as emit:
        res = run_coverage_memetic_benchmark(instance=instance, seeds=seeds, pop_size=pop_size, max_gen=max_gen,
                                             out_dir=out_dir, resume=resume,
                                             progress=not as_json and sys.stderr.isatty())
    cli_coverage_exact.print_bench(res, "coverage_memetic.md", as_json, emit)


BENCHES = {"coverage": bench, "coverage-memetic": bench_memetic, "coverage-exact": cli_coverage_exact.bench, "coverage-bound": cli_coverage_exact.bench_bound}
CROSSVAL = cli_coverage_exact.crossval
