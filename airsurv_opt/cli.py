"""``airsurv-opt`` command line (typer + rich).

Every solve-like command takes ``--json`` and then prints only the Result JSON on
stdout. Bad input (instance files, parameters) prints one line on stderr and exits
with status 2, without a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from airsurv_opt import __version__
from airsurv_opt.cli_common import clean_errors, json_stdout
from airsurv_opt.instances import open_op

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Exact models and heuristics for airborne surveillance planning.")
op_app = typer.Typer(no_args_is_help=True, help="Orienteering problem (thesis §2.3.2, (2.27)–(2.33)).")
crossval_app = typer.Typer(no_args_is_help=True, help="Exact vs heuristic on the same instances, same evaluator.")
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks; tables go to benchmarks/results/.")
app.add_typer(op_app, name="op")
app.add_typer(crossval_app, name="crossval")
app.add_typer(bench_app, name="bench")

# Problem families plug in here: each module has its group `app` and a `bench` command.
from airsurv_opt import cli_coverage, cli_coverage_exact, cli_ecm, cli_estimation, cli_placement  # noqa: E402
from airsurv_opt import cli_sat  # noqa: E402

app.add_typer(cli_coverage.app, name="coverage")
app.add_typer(cli_placement.app, name="placement")
app.add_typer(cli_ecm.app, name="ecm")
app.add_typer(cli_sat.app, name="sat")
cli_coverage.app.command("solve")(cli_coverage_exact.solve)
crossval_app.command("coverage")(cli_coverage_exact.crossval)
bench_app.command("coverage")(cli_coverage.bench)
bench_app.command("coverage-exact")(cli_coverage_exact.bench)
bench_app.command("placement")(cli_placement.bench)
bench_app.command("estimation")(cli_estimation.bench)
bench_app.command("ecm")(cli_ecm.bench)
bench_app.command("ecm-global")(cli_ecm.bench_global)
bench_app.command("sat")(cli_sat.bench)

out = Console()
err = Console(stderr=True)

DEFAULT_INSTANCE = "op/default-40"


def _version(value: bool):
    if value:
        out.print(f"airsurv-opt {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Show the version.")):
    """airsurv-opt: solve exactly where possible, run heuristics where not, and measure the gap."""


def _print_result_table(rows: list[tuple], title: str):
    table = Table(title=title)
    for col in ("method", "status", "objective", "bound", "gap", "time s"):
        table.add_column(col)
    for r in rows:
        table.add_row(*[("–" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)) for v in r])
    out.print(table)


@op_app.command("solve")
@clean_errors
def op_solve(
    instance: str = typer.Argument(..., help="OP file (classic Tmax/x y S format) or embedded name, e.g. op/tiny-6"),
    method: str = typer.Option("bc", help="bc | highs | mtz | scip | heuristic"),
    time_limit: float = typer.Option(60.0, "--time-limit", help="Seconds."),
    seed: int = typer.Option(0, help="Seed of the heuristic (and of the exact methods' warm start)."),
    gap: float = typer.Option(0.0, help="Relative MIP gap at which exact methods stop."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
):
    """Solve one OP instance."""
    from airsurv_opt.orienteering import solve_op

    inst = open_op(instance)
    with json_stdout(as_json) as emit:
        res = solve_op(inst, method, time_limit=time_limit, seed=seed, mip_gap=gap)
    if as_json:
        emit(res.to_json())
    else:
        _print_result_table([(res.method, res.status.value, res.objective, res.bound, res.gap, res.time_s)], inst.name)
        if res.solution:
            out.print("route:", " ".join(map(str, res.solution["route"])))
        if res.message:
            out.print(res.message)
    raise typer.Exit(1 if res.status.value == "error" else 0)


@op_app.command("list")
def op_list():
    """List the embedded OP instances."""
    from airsurv_opt.instances import available, load

    for name in available():
        if name.startswith("op/"):
            inst = load(name)
            out.print(f"{name}: {inst.n} points, budget {inst.budget} — {inst.description}", highlight=False)


@crossval_app.command("op")
@clean_errors
def crossval_op(
    files: Optional[List[str]] = typer.Argument(None, help="OP files or embedded names (default: all embedded)."),
    method: str = typer.Option("bc", help="Exact method: bc | highs | mtz | scip."),
    time_limit: float = typer.Option(60.0, "--time-limit"),
    seed: int = typer.Option(0),
    out_file: Optional[Path] = typer.Option(None, "--out", help="Stream rows to this JSON-lines file; a rerun resumes from it."),
    as_json: bool = typer.Option(False, "--json", help="Print only the rows as JSON."),
):
    """Exact solver and heuristic on each instance: objective, bound, gap, time, heuristic gap."""
    from airsurv_opt.crossval import run_crossval_op
    from airsurv_opt.instances import available

    specs = files or [n for n in available() if n.startswith("op/")]
    for spec in specs:  # validate every input before running anything
        open_op(spec)
    with json_stdout(as_json) as emit:
        rows = run_crossval_op(specs, exact_method=method, time_limit=time_limit, seed=seed, out=out_file,
                               progress=not as_json and sys.stderr.isatty())
    if as_json:
        emit(json.dumps(rows))
    else:
        table = Table(title=f"crossval op ({method} vs heuristic)")
        for col in ("instance", "status", "objective", "bound", "gap", "exact s", "heuristic", "heur. gap", "heur. s"):
            table.add_column(col)
        for r in rows:
            vals = tuple(r.get(k) for k in ("instance", "exact_status", "exact_objective", "exact_bound", "exact_gap",
                                            "exact_time_s", "heuristic_objective", "heuristic_gap", "heuristic_time_s"))
            table.add_row(*[("–" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)) for v in vals])
        out.print(table)
        for r in rows:
            for issue in r["issues"]:
                err.print(f"{r['instance']}: {issue}", markup=False)
    raise typer.Exit(1 if any(r["issues"] for r in rows) else 0)


@bench_app.command("op")
@clean_errors
def bench_op(
    data: Optional[Path] = typer.Option(None, help="Shared data folder (default ../shared/data beside the repo)."),
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out"),
    time_limit: float = typer.Option(60.0, "--time-limit"),
    method: str = typer.Option("bc"),
    seed: int = typer.Option(0),
    only: Optional[str] = typer.Option(None, help="Only files whose path contains this text."),
    resume: bool = typer.Option(True, help="Skip instances already in op.jsonl."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
):
    """Exact + heuristic on the whole shared OP set; writes op.md / op.json."""
    from airsurv_opt.benchmarks.op import run_op_benchmark

    with json_stdout(as_json) as emit:
        res = run_op_benchmark(data_dir=data, out_dir=out_dir, time_limit=time_limit, method=method, seed=seed,
                               only=only, resume=resume, progress=not as_json and sys.stderr.isatty())
    if as_json:
        emit(json.dumps(res["summary"]))
    else:
        out.print((Path(res["out"]) / "op.md").read_text())


@app.command("demo")
@clean_errors
def demo(
    instance: str = typer.Argument(DEFAULT_INSTANCE, help="Embedded instance or OP file."),
    time_limit: float = typer.Option(60.0, "--time-limit"),
    seed: int = typer.Option(0),
    as_json: bool = typer.Option(False, "--json", help="Print the two Results as a JSON list."),
):
    """Main job: solve an OP instance exactly (bc) and with the heuristic; compare."""
    from airsurv_opt.orienteering import solve_op

    inst = open_op(instance)
    with json_stdout(as_json) as emit:
        results = [solve_op(inst, "bc", time_limit=time_limit, seed=seed),
                   solve_op(inst, "heuristic", time_limit=time_limit, seed=seed)]
    if as_json:
        emit(json.dumps([r.to_dict() for r in results]))
        return
    _print_result_table([(r.method, r.status.value, r.objective, r.bound, r.gap, r.time_s) for r in results],
                        f"{inst.name}: {inst.n} points, budget {inst.budget}")
    exact, heur = results
    if exact.objective:
        out.print(f"heuristic gap to the exact solution: {(exact.objective - heur.objective) / exact.objective:.2%}")


def main():
    app()


if __name__ == "__main__":
    main()
