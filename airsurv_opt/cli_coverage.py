"""`airsurv-opt coverage ...`, `bench coverage`, `bench coverage-exact`, `crossval coverage` (wired by cli.py from the family registry)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from airsurv_opt.cli_common import FIRST_WAIT_OPTION, clean_errors, json_stdout
from airsurv_opt.errors import InstanceError

app = typer.Typer(no_args_is_help=True, help="Multi-period coverage path planning and scheduling (thesis Ch. 2).")
out = Console()
err = Console(stderr=True)


def _table(title: str, ev: dict, time_s: float | None = None):
    t = Table(title=title)
    for c in ("feasible", "f1", "f2", "f3 (h)", "f4 (km)", "ws (2.36)", "flights", "time s"):
        t.add_column(c)
    t.add_row(str(ev["feasible"]), f"{ev['f1']:.0f}", f"{ev['f2']:.0f}", f"{ev['f3']:.3f}", f"{ev['f4']:.0f}",
              f"{ev['ws']:.5f}", str(ev["n_flights"]), "–" if time_s is None else f"{time_s:.1f}")
    out.print(t)


@app.command("plan")
@clean_errors
def plan(
    instance: str = typer.Argument(..., help="Embedded name (coverage/scenario-1, scenario-1-tr4, realworld) or JSON file."),
    method: str = typer.Option("nsga2", help="nsga2 | weighted | nsga3 | method1 | method2 | method3 | method4 | obj13 | obj23"),
    seed: int = typer.Option(0, help="Seed of Algorithm 1 and of the EA."),
    pop: int = typer.Option(1024, help="Population size."),
    max_gen: int = typer.Option(200, "--max-gen", help="Generation cap (termination: (2.36) stalls < 1e-5 over 10 generations)."),
    p_c: float = typer.Option(0.7, "--pc", help="Crossover probability p_c (else mutation)."),
    select: str = typer.Option("feasible-ws", help="§2.5.6 decision: feasible-ws (plans meeting (2.20) first, "
                               "then largest (2.36)) | min-violation (least revisit violation when no plan "
                               "meets (2.20)) | ws (largest (2.36), ignoring (2.20))."),
    first_wait: str = FIRST_WAIT_OPTION,
    out_dir: Path | None = typer.Option(None, "--out", help="Write plan.json, result.json, pareto.json and plots here."),
    plots: bool = typer.Option(True, help="With --out: write map, Gantt, Pareto and convergence plots."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Plan a multi-period coverage mission (Algorithm 1 + EA) and score it with the evaluator."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from airsurv_opt.evaluation.coverage import MissionPlan
    from airsurv_opt.heuristics.moea import plan_coverage
    from airsurv_opt.instances.library import open_instance

    inst = open_instance("coverage", instance)
    with json_stdout(as_json) as emit:
        show = sys.stderr.isatty() and method != "method2"
        with Progress(TextColumn("generation {task.completed:.0f}"), BarColumn(), TextColumn("best ws {task.fields[ws]}"),
                      TimeElapsedColumn(), console=err, disable=not show, transient=True) as prog:
            task = prog.add_task("ea", total=max_gen, ws="–")

            def on_gen(g, ws):
                prog.update(task, completed=g, ws=f"{ws:.5f}")

            res = plan_coverage(inst, method, seed=seed, pop_size=pop, max_gen=max_gen, p_c=p_c,
                                on_generation=on_gen, select=select, first_wait=first_wait)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / "result.json").write_text(res.to_json(indent=1))
            (out_dir / "plan.json").write_text(json.dumps(res.solution, indent=1))
            (out_dir / "pareto.json").write_text(json.dumps({"columns": ["f1", "f2", "f3", "f4"],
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
        _table(f"{inst.name} — {method} (seed {seed}, pop {pop}, {res.stats.get('n_gen', 0)} generations)",
               res.evaluation, res.time_s)
        for v in res.evaluation["violations"]:
            err.print(v, markup=False)
        if out_dir is not None:
            out.print(f"written to {out_dir}/")
    raise typer.Exit(0 if res.evaluation["feasible"] else 1)


@app.command("evaluate")
@clean_errors
def evaluate(
    plan_file: Path = typer.Argument(..., help="plan.json (or a result.json) written by `coverage plan`."),
    instance: str | None = typer.Option(None, help="Instance (default: the one named in the plan)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Re-score a stored plan with the evaluator (feasibility, f1..f4, weighted sum)."""
    import time

    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.instances.validation import read_json_file
    from airsurv_opt.result import Result, Status

    data = read_json_file(plan_file)
    if isinstance(data, dict) and "solution" in data and "schema" in data:
        data = data["solution"] or {}
    if not isinstance(data, dict):
        raise InstanceError(f"{plan_file}: expected a JSON object")
    name = instance or data.get("instance")
    if not name:
        raise InstanceError(f"{plan_file}: names no instance; pass --instance")
    inst = open_instance("coverage", name)
    t0 = time.perf_counter()
    mp = MissionPlan.from_dict(inst, data)
    ev = evaluate_plan(inst, mp)
    res = Result(problem="coverage", instance=inst.name, method="evaluate",
                 status=Status.FEASIBLE if ev["feasible"] else Status.INFEASIBLE, objective=ev["ws"],
                 time_s=time.perf_counter() - t0, solver="evaluator", sense="max", solution=mp.to_dict(inst),
                 evaluation=ev)
    if as_json:
        print(res.to_json())
    else:
        _table(f"{inst.name} — {plan_file}", ev)
        for v in ev["violations"]:
            err.print(v, markup=False)
    raise typer.Exit(0 if ev["feasible"] else 1)


@app.command("list")
def list_instances() -> None:
    """List the embedded coverage instances."""
    from airsurv_opt.instances.library import family_names, load

    for name in family_names("coverage"):
        inst = load(name)
        out.print(f"{name}: {inst.n_pois} cells, {inst.n_aircraft} aircraft, {inst.horizon_h:g} h, "
                  f"Tr {inst.revisit_h:g} h", highlight=False)


@clean_errors
def bench(
    seeds: int = typer.Option(10, help="Seeds per method and table."),
    pop: int = typer.Option(1024, help="Population size."),
    max_gen: int = typer.Option(200, "--max-gen"),
    tables: str = typer.Option("2.2,2.3,2.4,speed", help="Comma list of 2.2, 2.3, 2.4, 2.6.7 (real-world case), speed."),
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out"),
    executor: str = typer.Option("serial", help="serial | local | dask (runs must not share the CPU for timings)."),
    scheduler: str | None = typer.Option(None, help="dask scheduler address tcp://..."),
    resume: bool = typer.Option(True, help="Skip runs already in <stem>.jsonl."),
    methods: Optional[str] = typer.Option(None, help="Comma list: only these methods' rows (e.g. nsga2,method3)."),
    stem: str = typer.Option("coverage", help="File stem of the outputs (<stem>.md/.json/.jsonl)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Tables 2.2-2.4 (mean ± sd over seeds, next to the thesis) and the pop-1024 speed run."""
    from airsurv_opt.benchmarks.coverage import run_coverage_benchmark

    with json_stdout(as_json) as emit:
        res = run_coverage_benchmark(seeds=seeds, pop_size=pop, max_gen=max_gen, tables=tables.split(","),
                                     out_dir=out_dir, executor=executor, scheduler=scheduler, resume=resume,
                                     progress=not as_json and sys.stderr.isatty(),
                                     methods=methods.split(",") if methods else None, stem=stem)
    if as_json:
        emit(json.dumps(res["summary"], default=str))
    else:
        out.print((Path(res["out"]) / f"{stem}.md").read_text())


from airsurv_opt import cli_coverage_exact  # noqa: E402  (the exact MILP's commands join this group)

app.command("solve")(cli_coverage_exact.solve)
BENCHES = {"coverage": bench, "coverage-exact": cli_coverage_exact.bench}
CROSSVAL = cli_coverage_exact.crossval
