"""`airsurv-opt coverage solve` (exact MILP (2.1)–(2.25)), `crossval coverage`, `bench coverage-exact`.

Plain typer functions; ``cli_coverage`` adds them to the coverage slice. Module level: only the
standard library, typer and the light CLI helpers (start-up time is measured).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import typer

from airsurv_opt import params
from airsurv_opt.cli_common import FIRST_WAIT_OPTION, clean_errors, command_group, console, json_stdout, work_path
from airsurv_opt.errors import InstanceError, ParameterError

app = command_group("Exact multi-period coverage MILP (thesis (2.1)-(2.25)).")

INSTANCE_HELP = ("Embedded name (coverage/scenario-1, scenario-1-tr4, realworld; the coverage/ prefix optional), "
                 "a generated small/seed-N, small/<fixture>, small/ladder-N, small/twin-N[-trR], or a JSON file.")


def num(x: float | None, spec: str = ".4g") -> str:
    """``x`` formatted with ``spec``, "–" for None, never a negative zero ("-0.000" -> "0.000")."""
    if x is None:
        return "–"
    text = format(x, spec)
    if text.startswith("-") and float(text) == 0:
        text = text[1:]
    return text


def legend(inst: Any, feasible: bool = True) -> str:
    """What the columns of the coverage tables mean (thesis §2.4.2, §2.5.4, §2.5.6; evaluation.coverage);
    ``feasible``: also the "feasible" and "(2.20)" columns."""
    text = (f"f1 = fewest distinct cells visited in any {inst.window_h:g} h window (2.9); "
            "f2 = total cell visits (2.11); "
            f"f3 = revisit slack in hours (2.34): 0 = every cell first visited and revisited within Tr = "
            f"{inst.revisit_h:g} h, negative = hours of violation of (2.20); "
            "f4 = total distance flown, km (2.37); ws = weighted sum (2.36) of the normalised f1, f2, f3. "
            "f1, f2, f3, ws: higher is better; f4 is reported only.")
    if feasible:
        text += (" feasible = meets the hard constraints: no empty flight (2.13), flight time <= T^f (2.16), "
                 "min/max downtime between flights (2.17)-(2.18), landing by Tm (2.19), take-off >= 0 (2.23), "
                 "no cell twice in a row and no blocked leg (2.1). The revisit requirement (2.20) is soft "
                 "(objective f3, §2.5.4): a feasible plan may violate it, see the column (2.20).")
    return text


def comma_list(text: str, name: str) -> list[str]:
    """The non-empty items of a comma list, or a ParameterError naming the option."""
    items = [x.strip() for x in text.split(",")]
    if not text.strip() or any(not x for x in items):
        raise ParameterError(f"{name}: must be a comma list without empty items, got {text!r}")
    return items


KAPPA_HELP = ("Visit indices per POI and flight: 'full' (the caps derived from the data, which hold every feasible "
              "plan: the bound holds for (2.1)-(2.25)), 'auto' (full when the model stays small, else 2), or an "
              "integer >= 1 (a restricted model).")


def _kappa(value: str) -> int | str:
    if value in ("auto", "full"):
        return value
    if value in ("none", "sufficient"):  # older spellings of 'full'
        return "full"
    try:
        k = int(value)
    except ValueError:
        k = None
    if k is None or k < 1:
        raise ParameterError(f"kappa: must be an integer >= 1, 'auto' or 'full', got {value!r}")
    return k


def _warm(value: str) -> str | Path | None:
    """None, "ea", "patrol", or the path of a plan file (checked to exist, read once the instance is open)."""
    if value in ("none", "ea", "patrol"):
        return None if value == "none" else value
    if Path(value).is_file():
        return Path(value)
    raise ParameterError(f"warm_start: must be none, ea, patrol or a plan file (plan.json or a Result JSON), "
                         f"got {value!r} (not a file)")


def _given_plan(inst, path: Path):
    """The plan stored in ``path`` for ``inst`` (a one-line InstanceError when it names another instance
    or does not fit this one)."""
    from airsurv_opt.evaluation.coverage import MissionPlan, read_plan_data

    data = read_plan_data(path)
    named = data.get("instance")
    if named and named != inst.name:
        raise InstanceError(f"{path}: is a plan of instance '{named}', not of '{inst.name}'")
    return MissionPlan.from_dict(inst, data, source=str(path))


@contextlib.contextmanager
def phase_display(enabled: bool) -> Iterator[Callable[[str], None]]:
    """A one-line progress display on the terminal (phase and elapsed time) when ``enabled``; yields
    ``say(text)`` that sets the phase. It writes to a duplicate of stderr, so that it stays visible while
    a solver captures the process's output streams."""
    if not enabled:
        yield lambda text: None
        return
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    stream = os.fdopen(os.dup(sys.stderr.fileno()), "w", buffering=1)
    try:
        with Progress(SpinnerColumn(), TimeElapsedColumn(), TextColumn("{task.description}"),
                      console=Console(file=stream), transient=True) as prog:
            task = prog.add_task("starting")
            last = [0.0]

            def say(text: str) -> None:
                prog.update(task, description=text)
                now = time.perf_counter()
                if now - last[0] > 0.2:  # also while a solver holds the interpreter
                    last[0] = now
                    prog.refresh()

            yield say
    finally:
        stream.close()


@app.command("solve")
@clean_errors
def solve(
    instance: str = typer.Argument(..., help=INSTANCE_HELP),
    objective: str = typer.Option("ws", help="ws (2.36) | f1 (2.9) | f2 (2.11) | f3 (2.34)."),
    solver: str = typer.Option("highs", help="highs | scip."),
    time_limit: float = typer.Option(60.0, "--time-limit", help="Wall time of the whole command in seconds, model "
                                     "building included (> 0); on the limit: incumbent, bound and gap if any."),
    mip_gap: float = typer.Option(0.0, "--mip-gap", help="Relative gap in [0, 1) at which the solver may stop."),
    kappa: str = typer.Option("auto", help=KAPPA_HELP),
    flights: int | None = typer.Option(None, help="Flights per aircraft, >= 1 (default: the cap derived from the "
                                       "data, which holds every feasible plan)."),
    revisit: str = typer.Option("soft", help="soft: f3 violations (2.34) | hard: constraint (2.20)."),
    symmetry: bool = typer.Option(True, help="Symmetry breaking (visit indices, identical aircraft)."),
    warm_start: str = typer.Option("none", "--warm-start", help="none | ea: the NSGA-II plan | patrol: the cyclic "
                                   "patrol plan, as MIP start (--method milp, or auto when it runs the MILP) | a "
                                   "plan file (plan.json of `coverage plan --out`, or a Result JSON): a plan to "
                                   "certify, the MIP start and a candidate of every method; stats.given_plan: its ws "
                                   "and its gap to the bound."),
    method: str = typer.Option("auto", help="milp: the MILP | bound: the patrol heuristic for the whole time limit "
                               "with the relaxation bound (for instances whose MILP is too large) | ti: the "
                               "time-indexed flight-column relaxation, the patrol heuristic, then the MILP from "
                               "the best plan (small instances) | cp: CP-SAT on a slot model, exact for instances whose "
                               "aircraft reach disjoint POIs (relaxed for the bound, restricted for a plan) | auto: cp for ws as "
                               "stated when two or more aircraft reach disjoint POIs, else milp when the full model stays small or "
                               "caps are given (for ws as stated: the MILP for a quarter of the time, then ti "
                               "with its plan and bound), else bound."),
    seed: int = typer.Option(0, help="Seed of the patrol heuristic (--method bound or ti, --warm-start patrol) or of "
                      "CP-SAT (--method cp)."),
    ea_schedule_space: bool = typer.Option(False, "--ea-space", help="Restrict the schedule to the EA's: integer "
                                           "wait slots of T_h, at most l_max (§2.5.3)."),
    first_wait: str = FIRST_WAIT_OPTION,
    out_file: Path | None = typer.Option(None, "--out", help="Also write the Result JSON to this file "
                                                             "(checked before the run)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Solve the exact MILP, or for instances whose MILP is too large (thesis scenarios) run the patrol heuristic
    against the relaxation bound; the plan is decoded and scored by the coverage evaluator.

    The Result's stats.bound_scope is "full" when the bound holds for (2.1)-(2.25) as stated, else it names the
    restriction; status optimal only for full scope (a restricted proof: feasible, stats.restricted_optimal).

    Exit status: 0 with a solution (optimal, feasible or time limit with incumbent), 1 without, 2 on bad input."""
    from airsurv_opt.solve.coverage_milp import check_milp_parameters

    k = _kappa(kappa)
    check_milp_parameters(objective=objective, solver=solver, time_limit=time_limit, mip_gap=mip_gap, kappa=k,
                          flights=flights, revisit=revisit, first_wait=first_wait)
    warm = _warm(warm_start)
    from airsurv_opt.solve.coverage_solve import check_bound_mode

    check_bound_mode(method, objective=objective, revisit=revisit, ea_schedule_space=ea_schedule_space,
                     warm_start=warm)
    params.seed(seed)
    params.output_file(out_file, "out_file")
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.solve.coverage_solve import solve_coverage

    inst = open_instance("coverage", instance)
    if isinstance(warm, Path):
        warm = _given_plan(inst, warm)
    with json_stdout(as_json) as emit, phase_display(sys.stderr.isatty() and not as_json) as say:
        res = solve_coverage(inst, method=method, seed=seed, objective=objective, solver=solver, time_limit=time_limit,
                             mip_gap=mip_gap, kappa=k, flights=flights, revisit=revisit, symmetry=symmetry,
                             warm_start=warm, ea_schedule_space=ea_schedule_space, first_wait=first_wait,
                             on_phase=say)
    if out_file is not None:
        out_file.parent.mkdir(parents=True, exist_ok=True)
        out_file.write_text(res.to_json(indent=1))
    if as_json:
        emit(res.to_json())
    else:
        from rich.table import Table

        how = {"bound": "patrol heuristic vs relaxation bound",
               "ti": "time-indexed relaxation, patrol heuristic, MILP",
               "cp": "CP-SAT slot models"}.get(res.stats.get("method"), f"MILP ({solver})")
        t = Table(title=f"{inst.name} — max {objective}, {how}, time limit {time_limit:g} s")
        for c in ("status", "objective", "bound", "gap", "f1", "f2", "f3 (h)", "time s", "kappa",
                  "flights per aircraft", "bound scope", "bound source"):
            t.add_column(c)
        ev, b = res.evaluation or {}, res.stats.get("bounds", {})
        t.add_row(res.status.value, num(res.objective, ".6g"), num(res.bound, ".6g"), num(res.gap, ".6g"),
                  num(ev.get("f1"), ".6g"), num(ev.get("f2"), ".6g"), num(ev.get("f3"), ".6g"), f"{res.time_s:.2f}",
                  str(b.get("kappa_max")), ", ".join(str(f) for f in b.get("flights_per_aircraft") or []) or "–",
                  str(res.stats.get("bound_scope")) + (" (proven optimal)" if res.stats.get("restricted_optimal")
                                                       else ""), str(res.stats.get("bound_source", "–")))
        console().print(t)
        console().print("objective: the evaluator's value of the decoded plan; bound: the proven upper "
                        "bound (the solver's or the relaxation's, see 'bound source') for the problem named by 'bound scope' (full = (2.1)-(2.25) as stated; otherwise a "
                        "restricted model, and status optimal is then reported as feasible); "
                        "gap = (bound - objective) / |objective|. " + legend(inst, feasible=False),
                        markup=False, highlight=False)
        given = res.stats.get("given_plan")
        if given is not None:
            text = (f"given plan: ws {num(given['ws'], '.6g')}, gap to the bound {num(given['gap'], '.6g')}"
                    if given["feasible"] else "given plan: infeasible (" + "; ".join(given["violations"]) + ")")
            console().print(text, markup=False, highlight=False)
        if res.message:
            console(stderr=True).print(res.message, markup=False, highlight=False)
        if out_file is not None:
            console().print(f"written to {out_file}", markup=False, highlight=False)
    raise typer.Exit(0 if res.objective is not None else 1)


SUMMARY_LABELS = {
    "instances": "instances",
    "proven_optimal": "proven optimal (exact MILP)",
    "ea_exceeds_optimum": "EA above a proven optimum (must be 0)",
    "mean_ea_gap_rel_proven": "mean EA gap, relative (proven instances)",
    "mean_ea_gap_abs_proven": "mean EA gap, absolute ws (proven instances)",
    "ea_space_proven": "EA-space optima proven",
    "mean_ea_gap_rel_ea_space": "mean EA gap to the EA-space optimum, relative",
    "mean_ea_gap_abs_ea_space": "mean EA gap to the EA-space optimum, absolute",
    "mean_hv_ratio": "mean hypervolume ratio EA / exact front",
    "mean_hv_ratio_union": "mean hypervolume ratio EA / union of fronts",
    "mean_hv_ratio_ea_space": "mean hypervolume ratio EA / EA-space front",
    "representable_gap_abs": "representable gap per instance (optimum - EA-space optimum)",
    "mean_representable_gap_abs": "mean representable gap",
    "representable_hv_ratio": "representable hypervolume ratio per instance",
    "memetic_exceeds_optimum": "memetic above a proven optimum (must be 0)",
    "mean_memetic_gap_abs_proven": "mean memetic gap, absolute ws (proven instances)",
    "max_memetic_gap_abs_proven": "largest memetic gap, absolute ws (proven instances)",
    "mean_hv_ratio_memetic": "mean hypervolume ratio memetic / exact front",
    "min_hv_ratio_memetic": "smallest hypervolume ratio memetic / exact front",
    "min_hv_ratio_memetic_certified": "smallest certified hypervolume ratio memetic / exact front (--front-method ti)",
    "fronts_proven": "exact fronts proven complete",
    "mean_hv_ratio_certified": "mean certified hypervolume ratio EA / exact front (--front-method ti)",
    "issues": "issues (see stderr)",
}


def _summary_value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ", ".join(_summary_value(v) for v in value) or "–"
    if isinstance(value, float):
        return num(value, ".4g")
    return "–" if value is None else str(value)


@clean_errors
def crossval(
    suite: str = typer.Option("small", help="small (seeded generator, --seeds instances) | fixtures (hand-made)."),
    seeds: int = typer.Option(5, help="Number of seeded small instances of suite small (>= 1)."),
    instances: list[str] | None = typer.Option(None, "--instance", help="Explicit instances instead of the suite "
                                               "(repeatable; same rule as `coverage solve`'s INSTANCE)."),
    time_limit: float = typer.Option(60.0, "--time-limit", help="MILP time limit per instance (s, > 0; the whole "
                                                                "solve, model building included)."),
    solver: str = typer.Option("highs", help="highs | scip."),
    kappa: str = typer.Option("auto", help=KAPPA_HELP),
    ea_seeds: int = typer.Option(1, "--ea-seeds", help="EA seeds per instance (>= 1; best weighted sum kept)."),
    pop_size: int = typer.Option(128, "--pop", help="EA population size (>= 4)."),
    max_gen: int = typer.Option(100, "--max-gen", help="EA generation cap (>= 1)."),
    front: bool = typer.Option(False, help="Also the epsilon-constraint Pareto front and hypervolume ratio."),
    front_time_limit: float = typer.Option(20.0, "--front-time-limit", help="Time limit per sub-MILP of the "
                                                                            "front (s, > 0; ti: per level)."),
    front_method: str = typer.Option("milp", "--front-method", help="milp: the epsilon-constraint MILP sweep | ti: "
                                     "the certified front (time-indexed bounds per level, the MILP where they stay "
                                     "open, the heuristics' points as known plans; HV ratios with proven lower "
                                     "bounds)."),
    front_total_limit: float = typer.Option(600.0, "--front-total-limit", help="With --front-method ti: time limit "
                                            "of the whole front per instance (s, > 0)."),
    ea_space: bool = typer.Option(False, "--ea-space",
                                  help="Also solve over the EA's schedule space (representation vs search gap)."),
    warm_start: bool = typer.Option(False, "--warm-start", help="The EA's best plan as the MILP's MIP start."),
    memetic: bool = typer.Option(False, "--memetic", help="Also the memetic method (same seeds, population and "
                                 "generation cap as the EA), its gaps and, with --front, its hypervolume ratio."),
    exact_method: str = typer.Option("milp", "--exact-method", help="milp: the MILP for --time-limit | ti: "
                                     "`coverage solve --method ti` (time-indexed relaxation, heuristics, then MILP) | cp: "
                                     "`coverage solve --method cp` (CP-SAT, aircraft reaching disjoint POIs) | auto: "
                                     "`coverage solve`'s default."),
    first_wait: str = FIRST_WAIT_OPTION,
    out: Path = typer.Option(work_path("crossval_coverage.jsonl"), "--out",
                             help="JSON-lines file of the rows (a rerun reuses the rows whose whole task matches; "
                                  "the tracked file only with --out benchmarks/results/crossval_coverage.jsonl)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the rows and summary as JSON."),
) -> None:
    """Exact MILP vs EA on a suite of small coverage instances, through the one evaluator."""
    from airsurv_opt.crossval_coverage import check_crossval_parameters, run_crossval_coverage, summarise

    kw = dict(suite=suite, seeds=seeds, time_limit=time_limit, solver=solver, kappa=_kappa(kappa), ea_seeds=ea_seeds,
              pop_size=pop_size, max_gen=max_gen, front=front, front_time_limit=front_time_limit, out=out,
              ea_space=ea_space, warm_start=warm_start, first_wait=first_wait, exact_method=exact_method,
              front_method=front_method, front_total_limit=front_total_limit)
    check_crossval_parameters(**kw)
    kw["memetic"] = memetic
    with json_stdout(as_json) as emit:
        rows = run_crossval_coverage(instances, **kw, progress=not as_json and sys.stderr.isatty())
    summary = summarise(rows)
    if as_json:
        emit(json.dumps({"rows": [{k: v for k, v in r.items() if k != "exact"} for r in rows], "summary": summary,
                         "computed": rows.computed, "reused": rows.reused, "out": str(out)}, default=str))
        return
    from rich.table import Table

    how = f"MILP {solver}" if exact_method == "milp" else "coverage solve --method ti"
    t = Table(title=f"crossval coverage ({suite if not instances else 'explicit instances'}, {how} "
                    f"{time_limit:g} s vs EA pop {pop_size} x {ea_seeds} seed(s))")
    cols = ["instance", "cells", "ac", "status", "bound scope", "exact ws", "bound", "gap", "t exact", "EA ws",
            "EA gap abs", "EA gap rel", "EA-space opt", "EA gap rel (EA space)", "t EA", "HV ratio"]
    certified = front and front_method == "ti"
    if certified:
        cols += ["front proven", "HV ratio certified"]
    if memetic:
        cols += ["memetic ws", "memetic gap abs", "t memetic", "HV ratio memetic"]
        cols += ["HV ratio memetic certified"] if certified else []
    for c in cols:
        t.add_column(c)
    for r in rows:
        cells = [r.get("instance", "?"), str(r.get("n_cells")), str(r.get("n_aircraft")), str(r.get("exact_status")),
                 str(r.get("exact_bound_scope")), num(r.get("exact_objective")), num(r.get("exact_bound")),
                 num(r.get("exact_gap")), num(r.get("exact_time_s"), ".1f"), num(r.get("ea_objective")),
                 num(r.get("ea_gap_abs")), num(r.get("ea_gap_rel")), num(r.get("ea_space_objective")),
                 num(r.get("ea_space_gap_rel")), num(r.get("ea_time_s"), ".1f"), num(r.get("hv_ratio"))]
        if certified:
            cells += [str(r.get("front_exact_proven")), num(r.get("hv_ratio_ea_certified"))]
        if memetic:
            cells += [num(r.get("memetic_objective")), num(r.get("memetic_gap_abs")),
                      num(r.get("memetic_time_s"), ".1f"), num(r.get("hv_ratio_memetic"))]
            cells += [num(r.get("hv_ratio_memetic_certified"))] if certified else []
        t.add_row(*cells)
    console().print(t)
    console().print("ws = weighted sum (2.36), higher is better; EA gap = reference - EA ws (rel: over |reference|); "
                    "the reference is the proven optimum when the status is optimal, else the MILP bound (the gap is "
                    "then an upper estimate); HV = hypervolume of the (f1, f2, f3) front.", markup=False,
                    highlight=False)
    s = Table(title="summary")
    s.add_column("quantity")
    s.add_column("value")
    for key, value in summary.items():
        s.add_row(SUMMARY_LABELS.get(key, key), _summary_value(value))
    console().print(s)
    console().print(f"rows: {rows.computed} computed now, {rows.reused} reused from {out}", markup=False,
                    highlight=False)
    for r in rows:
        for i in r.get("issues", []):
            console(stderr=True).print(f"{r.get('instance')}: {i}", markup=False, highlight=False)


def print_bench(res: dict, report: str, as_json: bool, emit: Callable[[str], None]) -> None:
    """A benchmark's output: its summary JSON (``--json``) or its markdown report and the rows note."""
    if as_json:
        emit(json.dumps({k: res[k] for k in ("out", "computed", "reused", "summary")}, default=str))
    else:
        console().print((Path(res["out"]) / report).read_text(), markup=False, highlight=False)
        console().print(res["note"], markup=False, highlight=False)


@clean_errors
def bench(
    sizes: str = typer.Option("4,6,8,10,12", help="Ladder sizes (cells, integers >= 1), comma list."),
    budgets: str = typer.Option("60,300", help="Time budgets per ladder solve (s, > 0), comma list."),
    aircraft: int = typer.Option(2, help="Aircraft on the ladder (>= 1)."),
    flights: int = typer.Option(3, help="Flights per aircraft (model bound, >= 1)."),
    kappa: int = typer.Option(1, help="Visit indices per POI and flight (>= 1)."),
    solver: str = typer.Option("highs", help="highs | scip."),
    starts: str = typer.Option("cold,ea", help="Ladder MIP starts, comma list of cold | ea."),
    ea_pop: int = typer.Option(128, "--ea-pop", help="EA population for the scenario comparison (>= 4)."),
    out_dir: Path = typer.Option(work_path("bench"), "--out", help="Folder of coverage_exact.jsonl/.json/.md (the "
                                                                   "tracked tables only with --out benchmarks/results)."),
    resume: bool = typer.Option(True, help="Reuse the runs already in coverage_exact.jsonl whose whole task matches."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Scenario bounds vs the EA and the largest ladder size proven optimal per budget."""
    from airsurv_opt.benchmarks.coverage_exact import check_exact_benchmark_parameters, run_coverage_exact_benchmark

    st = [x.strip() for x in starts.split(",")]
    for x in st:
        params.choice(x, "starts", ("cold", "ea"))
    kw = dict(sizes=params.number_list(sizes, "sizes", int, 1),
              budgets=params.number_list(budgets, "budgets", float, 0, True),
              aircraft=aircraft, flights=flights, kappa=kappa, solver=solver, ea_pop=ea_pop, starts=tuple(st),
              out_dir=out_dir, resume=resume)
    check_exact_benchmark_parameters(**kw)
    with json_stdout(as_json) as emit:
        res = run_coverage_exact_benchmark(**kw, progress=not as_json and sys.stderr.isatty())
    print_bench(res, "coverage_exact.md", as_json, emit)


@clean_errors
def bench_bound(
    instances: str = typer.Option(",".join(("coverage/scenario-1", "coverage/scenario-1-tr4", "coverage/realworld")),
                                  help="Comma list of coverage instances (names or JSON files)."),
    time_limit: float = typer.Option(600.0, "--time-limit", help="Wall time of each `coverage solve` (s, > 0)."),
    seed: int = typer.Option(0, help="Seed of the patrol heuristic (>= 0)."),
    method: str = typer.Option("auto", help="`coverage solve --method` of every row (auto | milp | bound | ti | cp); "
                               "the files are coverage_bound.* for auto, else coverage_bound_METHOD.*."),
    workers: int = typer.Option(1, help="Rows run at once (>= 1; each is single-threaded)."),
    out_dir: Path = typer.Option(work_path("bench"), "--out", help="Folder of coverage_bound[_METHOD].jsonl/.json/.md "
                                                                   "(coverage_bound: auto on the scenarios, else "
                                                                   "_METHOD; the tracked tables only with --out "
                                                                   "benchmarks/results)."),
    resume: bool = typer.Option(True, help="Reuse the rows already in the .jsonl whose whole task matches."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Certified gaps: `coverage solve NAME --time-limit S [--method M]` on the scenarios (or the instances given)."""
    from airsurv_opt.benchmarks.coverage_bound import (
        check_bound_benchmark_parameters,
        report_stem,
        run_coverage_bound_benchmark,
    )

    kw = dict(instances=tuple(comma_list(instances, "instances")), time_limit=time_limit,
              seed=seed, method=method, workers=workers, out_dir=out_dir, resume=resume)
    check_bound_benchmark_parameters(**{k: kw[k] for k in ("instances", "time_limit", "seed", "method", "workers")})
    with json_stdout(as_json) as emit:
        res = run_coverage_bound_benchmark(**kw, progress=not as_json and sys.stderr.isatty())
    print_bench(res, f"{report_stem(method, kw['instances'])}.md", as_json, emit)


#: ``python -m airsurv_opt.cli_coverage_exact solve|crossval ...`` (before/without cli.py registration)
standalone = command_group("Exact coverage MILP: solve | crossval.")
standalone.command("solve")(solve)
standalone.command("crossval")(crossval)
standalone.command("bench")(bench)

if __name__ == "__main__":
    standalone()
