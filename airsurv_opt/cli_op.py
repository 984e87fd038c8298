"""`airsurv-opt op ...`, `crossval op`, `bench op`, `bench startup`: the orienteering problem (thesis §2.3.2,
(2.27)–(2.33)).

Only the standard library, typer and the light airsurv_opt helpers are imported here at start-up; the
solvers, numpy, pydantic and rich are imported inside the commands (``bench startup`` measures it).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer

from airsurv_opt.cli_common import clean_errors, command_group, console, json_stdout, work_path

app = command_group("Orienteering problem (thesis §2.3.2, (2.27)–(2.33)).")

METHOD_HELP = ("bc (branch-and-cut, SCIP) | highs | mtz (MTZ model, HiGHS) | scip (bilinear MTZ, SCIP) | "
               "heuristic (cgw on classic files, ea on TSPLIB files) | cgw (Chao-Golden-Wasil + ILS) | "
               "ea (evolutionary, 50-400 nodes)")
EXACT_METHOD_HELP = "Exact method compared with the heuristic: bc | highs | mtz | scip."
TIME_LIMIT_HELP = "Seconds per solve: a finite number > 0."
GAP_HELP = "Relative MIP gap at which the exact methods stop: in [0, 1) (0 = prove optimality)."


def _fmt(v: object) -> str:
    return "–" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def print_result_table(rows: list[tuple], title: str) -> None:
    """One table row per Result (method, status, objective, bound, gap, time) on stdout, never cut."""
    from rich.table import Table

    table = Table(title=title)
    for col in ("method", "status", "objective", "bound", "gap", "time s"):
        table.add_column(col)
    for r in rows:
        table.add_row(*[_fmt(v) for v in r])
    console().print(table)


@app.command("solve")
@clean_errors
def op_solve(
    instance: str = typer.Argument(..., help="Embedded name (op/tiny-6 or tiny-6; see 'op list') or an OP file: "
                                             "the classic 'Tmax P' / 'x y S' text format or JSON instance fields."),
    method: str = typer.Option("bc", help=METHOD_HELP),
    time_limit: float = typer.Option(60.0, "--time-limit", help=TIME_LIMIT_HELP),
    seed: int = typer.Option(0, help="Seed of the heuristic (and of the exact methods' warm start): an integer >= 0."),
    gap: float = typer.Option(0.0, help=GAP_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Solve one OP instance."""
    from airsurv_opt.instances import open_op
    from airsurv_opt.orienteering import check_mip_gap, solve_op

    check_mip_gap(gap, "gap")  # solve_op checks the rest (its name for it is mip_gap)
    inst = open_op(instance)
    with json_stdout(as_json) as emit:
        res = solve_op(inst, method, time_limit=time_limit, seed=seed, mip_gap=gap)
    if as_json:
        emit(res.to_json())
    else:
        print_result_table([(res.method, res.status.value, res.objective, res.bound, res.gap, res.time_s)], inst.name)
        out = console()
        if res.solution:
            out.print("route:", " ".join(map(str, res.solution["route"])), highlight=False)
        if res.message:
            out.print(res.message, markup=False, highlight=False)
    raise typer.Exit(1 if res.status.value == "error" else 0)


@app.command("list")
def op_list(
    as_json: bool = typer.Option(False, "--json", help="Print only a JSON list of {name, points, budget, description}."),
) -> None:
    """List the embedded OP instances."""
    from airsurv_opt.instances.library import family_names, load

    entries = [{"name": name, "points": inst.n, "budget": inst.budget, "description": inst.description}
               for name, inst in ((name, load(name)) for name in family_names("op"))]
    if as_json:
        print(json.dumps(entries))
        return
    out = console()
    for e in entries:
        out.print(f"{e['name']}: {e['points']} points, budget {e['budget']} — {e['description']}",
                  highlight=False, markup=False)


@clean_errors
def crossval_op(
    files: Optional[List[str]] = typer.Argument(None, help="OP files or embedded names (default: all embedded)."),
    method: str = typer.Option("bc", help=EXACT_METHOD_HELP),
    time_limit: float = typer.Option(60.0, "--time-limit", help=TIME_LIMIT_HELP + " The same for both methods."),
    seed: int = typer.Option(0, help="Seed of the heuristic and of the exact method's warm start: an integer >= 0."),
    out_file: Optional[Path] = typer.Option(None, "--out",
                                            help="Stream rows to this JSON-lines file; a rerun resumes from it "
                                                 "(default: no file)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the rows as JSON."),
) -> None:
    """Exact solver and heuristic on each instance: objective, bound, gap, time, heuristic gap."""
    from airsurv_opt import params
    from airsurv_opt.crossval import run_crossval_op
    from airsurv_opt.instances import available
    from airsurv_opt.orienteering import EXACT_METHODS

    params.choice(method, "method", EXACT_METHODS)  # run_crossval_op checks the rest before any solve
    specs = files or [n for n in available() if n.startswith("op/")]
    with json_stdout(as_json) as emit:
        rows = run_crossval_op(specs, exact_method=method, time_limit=time_limit, seed=seed, out=out_file,
                               progress=not as_json and sys.stderr.isatty())
    if as_json:
        emit(json.dumps(rows))
    else:
        from rich.table import Table

        table = Table(title=f"crossval op ({method} vs heuristic, {time_limit:g} s)")
        for col in ("instance", "status", "objective", "bound", "gap", "exact s", "heuristic", "heur. gap", "heur. s"):
            table.add_column(col)
        for r in rows:
            vals = tuple(r.get(k) for k in ("instance", "exact_status", "exact_objective", "exact_bound", "exact_gap",
                                            "exact_time_s", "heuristic_objective", "heuristic_gap", "heuristic_time_s"))
            table.add_row(*[_fmt(v) for v in vals])
        console().print(table)
        err = console(stderr=True)
        for r in rows:
            for issue in r["issues"]:
                err.print(f"{r['instance']}: {issue}", markup=False, highlight=False)
    raise typer.Exit(1 if any(r["issues"] for r in rows) else 0)


@clean_errors
def bench_op(
    data: Optional[Path] = typer.Option(None, help="Shared data folder holding op/optima.tsv (default: $AIRSURV_DATA, "
                                                   "else shared/data beside the checkout)."),
    out_dir: Path = typer.Option(work_path("bench"), "--out",
                                 help="Folder of op.jsonl (resumable), op.md and op.json; the tracked results only "
                                      "with --out benchmarks/results."),
    time_limit: float = typer.Option(60.0, "--time-limit", help=TIME_LIMIT_HELP + " Per instance and method."),
    method: str = typer.Option("bc", help=EXACT_METHOD_HELP[:-1] + " | none (the heuristic alone; writes "
                                                                    "op_heuristic.* / oplib_heuristic.*)."),
    seed: int = typer.Option(0, help="Seed of the heuristic and of the exact method's warm start: an integer >= 0."),
    only: Optional[str] = typer.Option(None, help="Only the instances whose path (e.g. set_64_1/set_64_1_35.txt) "
                                                  "contains this text; at least one must."),
    resume: bool = typer.Option(True, help="Reuse the rows of op.jsonl whose whole task matches (instance, data "
                                           "file, method, time limit, seed, version); --no-resume recomputes all."),
    instance_set: str = typer.Option("classic", "--set", help="classic (op/: the 89 classic instances, proven optima) "
                                     "| oplib (oplib/gen1-3: TSPLIB files, next to EA4OP's published scores)."),
    max_dimension: Optional[int] = typer.Option(None, "--max-dimension",
                                                help="With --set oplib: only instances of at most this many nodes."),
    heuristic: str = typer.Option("heuristic", "--heuristic", help="The heuristic next to the exact method: heuristic "
                                  "(cgw on classic files, ea on TSPLIB files) | cgw | ea."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON (with computed/reused)."),
) -> None:
    """Exact + heuristic on a shared OP set; writes op.md / op.json, or oplib.md / oplib.json (says what was
    computed now and what reused)."""
    from airsurv_opt.benchmarks.op import run_op_benchmark

    with json_stdout(as_json) as emit:
        res = run_op_benchmark(data_dir=data, out_dir=out_dir, time_limit=time_limit, method=method, seed=seed,
                               only=only, resume=resume, progress=not as_json and sys.stderr.isatty(),
                               instance_set=instance_set, max_dimension=max_dimension, heuristic=heuristic)
    for note in res["warnings"]:
        print(f"note: {note}", file=sys.stderr)
    if as_json:
        emit(json.dumps({"computed": res["computed"], "reused": res["reused"], "note": res["note"],
                         "summary": res["summary"]}))
    else:
        sys.stdout.write(Path(res["report"]).read_text())
    print(res["note"], file=sys.stderr)


@clean_errors
def bench_startup(
    rounds: int = typer.Option(10, help="Rounds, each running the three commands once (interleaved): an integer >= 1."),
    out_dir: Path = typer.Option(work_path("bench"), "--out",
                                 help="Folder of startup.md and startup.json; the tracked results only with "
                                      "--out benchmarks/results."),
    as_json: bool = typer.Option(False, "--json", help="Print only the measurements as JSON."),
) -> None:
    """Start-up time of `airsurv-opt --help` and a tiny `op solve` against `python -c "import numpy"`."""
    from airsurv_opt.benchmarks.startup import run_startup_benchmark

    res = run_startup_benchmark(rounds=rounds, out_dir=out_dir, progress=not as_json and sys.stderr.isatty())
    if as_json:
        print(json.dumps({k: v for k, v in res.items() if k != "note"}))
    else:
        sys.stdout.write((Path(out_dir) / "startup.md").read_text())
    print(res["note"], file=sys.stderr)


BENCHES = {"op": bench_op, "startup": bench_startup}
CROSSVAL = crossval_op
