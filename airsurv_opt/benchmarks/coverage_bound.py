"""Benchmark ``bench coverage-bound``: certified gaps on the thesis's own scenarios (issue 17).

Each row is the Result of ``airsurv-opt coverage solve NAME --time-limit S --json`` (same call,
:func:`~airsurv_opt.solve.coverage_solve.solve_coverage`, method ``auto``): for the scenarios the
MILP is too large, so the patrol heuristic runs for the whole limit against the relaxation bound
(bound scope ``full``). The thesis's EA (mean f1 / f2 / time of ``bench coverage``'s NSGA-II rows,
from its reports in the same folder when present) is shown beside it.

``method`` (default ``auto``) is the ``--method`` of every row; ``ti`` (the time-indexed relaxation,
for small instances such as ``small/seed-N``) and ``cp`` (CP-SAT, for aircraft that reach disjoint POIs)
write their own files.

Records stream to ``<out>/STEM.jsonl`` (resumable); ``STEM.json`` and ``STEM.md`` hold the summary,
STEM = :func:`report_stem` (``coverage_bound`` for ``auto`` on the thesis scenarios).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from airsurv_opt import __version__, params
from airsurv_opt.benchmarks.machine import machine_info, write_reports
from airsurv_opt.errors import ParameterError
from airsurv_opt.runner import run_many

SCENARIOS = ("coverage/scenario-1", "coverage/scenario-1-tr4", "coverage/realworld")
DEFAULT_OUT = "airsurv-runs/bench"
#: report of bench coverage (file stem, table) holding the thesis EA's mean per scenario
EA_TABLES = {"coverage/scenario-1": ("coverage.tr8", "2.2"), "coverage/scenario-1-tr4": ("coverage.tr4-pop1024", "2.4"),
             "coverage/realworld": ("coverage.realworld", "2.6.7")}


def _task(task: dict) -> dict:
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.solve.coverage_solve import solve_coverage

    inst = open_instance("coverage", task["instance"])
    r = solve_coverage(inst, method=task.get("method", "auto"), time_limit=task["time_limit"], seed=task["seed"])
    ev = r.evaluation or {}
    return {"instance": inst.name, "n_cells": inst.n_pois, "n_aircraft": inst.n_aircraft, "status": r.status.value,
            "objective": r.objective, "bound": r.bound, "gap": r.gap, "time_s": r.time_s,
            "f1": ev.get("f1"), "f2": ev.get("f2"), "f3": ev.get("f3"), "method": r.stats.get("method", "milp"),
            "bound_scope": r.stats.get("bound_scope"), "bound_source": r.stats.get("bound_source"),
            "kicks": len(r.stats.get("kicks", [])), "phases": r.stats.get("phases"), "solution": r.solution}


def report_stem(method: str, instances: Sequence[str] = SCENARIOS) -> str:
    """File stem of the reports of ``method`` on ``instances``: ``coverage_bound`` for ``auto`` on the
    thesis scenarios (the tracked table), else ``coverage_bound_<method>``."""
    return "coverage_bound" if method == "auto" and list(instances) == list(SCENARIOS) else f"coverage_bound_{method}"


def check_bound_benchmark_parameters(*, instances: Sequence[str] = SCENARIOS, time_limit: float = 600.0,
                                     seed: int = 0, method: str = "auto", workers: int = 1) -> None:
    """Refuse a bad parameter before any work (one line naming it)."""
    from airsurv_opt.solve.coverage_solve import METHODS

    if not instances:
        raise ParameterError("instances: give at least one")
    params.choice(method, "method", METHODS)
    params.time_limit(time_limit)
    params.seed(seed)
    params.integer(workers, "workers", minimum=1)


def run_coverage_bound_benchmark(*, instances: Sequence[str] = SCENARIOS, time_limit: float = 600.0, seed: int = 0,
                                 method: str = "auto", workers: int = 1, out_dir: Path | str = DEFAULT_OUT,
                                 resume: bool = True, progress: bool = True) -> dict:
    """Run the rows (module docstring), write the reports; returns summary, out folder and counts."""
    from airsurv_opt.instances.library import open_instance

    check_bound_benchmark_parameters(instances=instances, time_limit=time_limit, seed=seed, method=method,
                                     workers=workers)
    stem = report_stem(method, instances)
    for name in instances:
        open_instance("coverage", name)  # a bad name is refused now, not as a failed row
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [{"key": f"{name}|{time_limit:g}s|seed={seed}" + ("" if method == "auto" else f"|{method}"),
              "instance": name, "time_limit": float(time_limit), "seed": seed, "version": __version__,
              **({} if method == "auto" else {"method": method})} for name in instances]
    recs = run_many(tasks, _task, out=out / f"{stem}.jsonl", executor="serial" if workers == 1 else "local",
                    workers=workers, progress=progress, resume=resume)
    rows = [r.get("result", {"error": r.get("error"), "instance": r["task"]["instance"]}) for r in recs]
    summary = {"rows": [{k: v for k, v in r.items() if k != "solution"} for r in rows],
               "ea_bench": ea_means(out)}
    meta = {"machine": machine_info(), "version": __version__, "rows_computed": recs.computed,
            "rows_reused": recs.reused,
            "command": f"airsurv-opt bench coverage-bound --time-limit {time_limit:g} --seed {seed} "
                       f"--method {method} --instances {','.join(instances)}", "stem": stem}
    note = write_reports(out, {f"{stem}.json": json.dumps({**meta, "summary": summary,
                                                                  "plans": {r.get("instance"): r.get("solution")
                                                                            for r in rows}}, indent=1, default=str),
                               f"{stem}.md": _markdown(meta, summary)},
                         computed=recs.computed, reused=recs.reused)
    return {"summary": summary, "out": str(out), "note": note, "computed": recs.computed, "reused": recs.reused}


def ea_means(folder: Path) -> dict:
    """The thesis EA's mean f1, f2 and time per scenario from ``bench coverage``'s reports (EA_TABLES)."""
    out = {}
    for name, (stem, table) in EA_TABLES.items():
        try:
            row = json.loads((folder / f"{stem}.json").read_text())["summary"][table]["nsga2"]
            out[name] = {"f1": row["f1"][0], "f2": row["f2"][0], "time_s": row["time_s"][0], "n": row["n"],
                         "report": f"{stem}.md"}
        except (OSError, KeyError, ValueError, TypeError, IndexError):
            continue
    return out


def _f(x, spec: str = ".4g") -> str:
    return "–" if x is None else format(x, spec)


def _markdown(meta: dict, s: dict) -> str:
    m = meta["machine"]
    lines = ["# bench coverage bound (thesis Ch. 2: certified gaps at the thesis's scale)", "",
             f"Machine: {m.get('cpu', m)}; date {m.get('date', '')}. Shared 2-core machine: times are indicative.",
             f"Command: `{meta['command']}` (resumable from {meta['stem']}.jsonl); each row is "
             "`airsurv-opt coverage solve NAME --time-limit S --method M --json`.",
             f"Rows: {meta['rows_computed']} computed in this run, {meta['rows_reused']} reused.", "",
             "Method auto on the scenarios: the cyclic patrol heuristic with local search and kicks "
             "(`heuristics.coverage_patrol`) for the whole time limit against the relaxation of (2.16)-(2.19) "
             "with every leg at its smallest length, f1 <= |S|, f3 <= 0 (`solve.coverage_bounds`); on instances "
             "whose full MILP is small: the MILP for a quarter of the time, then method ti with its plan and bound "
             "when it proves nothing; where two or more aircraft reach disjoint POIs: method cp. Method ti: the "
             "time-indexed flight-column relaxation (`solve.coverage_timeindexed`), the patrol heuristic and the "
             "memetic method against it, then the MILP from the best plan. Method cp: CP-SAT on the slot model "
             "(`solve.coverage_cpsat`; aircraft reaching disjoint POIs), per-aircraft value caps by window "
             "coverage first when f1 couples aircraft, then the relaxed model (the bound) and the restricted one "
             "(a plan). Every bound here holds for every "
             "feasible plan of (2.1)-(2.25) (bound scope `full`). Gap = (bound - ws) / ws.", "",
             "| instance | cells | aircraft | status | ws | bound | gap | f1 | f2 | f3 (h) | time s | kicks | "
             "bound source | thesis EA mean f1 / f2, time (bench coverage) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in s["rows"]:
        if "error" in r and r["error"]:
            lines.append(f"| {r['instance']} | error: {r['error']} |")
            continue
        eb = s["ea_bench"].get(r["instance"])
        ebs = "–" if not eb else f"{eb['f1']:.1f} / {eb['f2']:.1f}, {eb['time_s']:.0f} s (n={eb['n']}, {eb['report']})"
        lines.append(f"| {r['instance']} | {r['n_cells']} | {r['n_aircraft']} | {r['status']} | {_f(r['objective'])} | "
                     f"{_f(r['bound'])} | {_f(r['gap'], '.2%')} | {_f(r['f1'], '.0f')} | {_f(r['f2'], '.0f')} | "
                     f"{_f(r['f3'], '.2f')} | {r['time_s']:.1f} | {r['kicks']} | {r['bound_source']} | {ebs} |")
    lines.append("")
    return "\n".join(lines)
