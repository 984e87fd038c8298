"""``bench op``: exact method and heuristic on the whole shared OP benchmark set.

Per instance: the heuristic (seed 0, default parameters) and the exact method
(default ``bc``, 60 s time limit, warm-started from its own heuristic run), both
re-checked by the evaluator, compared with the proven optimum of ``optima.tsv``.
Records stream to ``<out>/op.jsonl`` (resumable: a stored row is reused only when its whole
task matches: instance, data file, method, time limit, seed and package version); the tables
go to ``op.md`` and ``op.json``, which say how many rows this run computed and how many it
reused, and are left byte-identical by a rerun that computes nothing. Instances run one at a
time so timings are not disturbed. Default output folder: ``airsurv-runs/bench`` (the
tracked ``benchmarks/results/`` only when asked for with ``out_dir``).
"""

from __future__ import annotations

import json
import shlex
import statistics
import warnings
from pathlib import Path

from airsurv_opt import __version__, params
from airsurv_opt.benchmarks.machine import cell, machine_info, write_reports
from airsurv_opt.data import op_benchmark_files, op_data_dir, op_optima, oplib_data_dir, oplib_reference
from airsurv_opt.errors import ParameterError
from airsurv_opt.instances.readers import read_op_file
from airsurv_opt.orienteering import EXACT_METHODS, METHODS, solve_op
from airsurv_opt.runner import ResumeWarning, run_many

#: the default output folder (``cli_common.work_path("bench")``; the CLI sits above this layer)
DEFAULT_OUT = Path("airsurv-runs", "bench")

#: the instance sets: ``classic`` (``op/``, proven optima in optima.tsv) and ``oplib`` (``oplib/gen1..3``,
#: TSPLIB files; reference = the published EA4OP route's score, not a proven optimum)
SETS = ("classic", "oplib")
HEURISTICS = tuple(m for m in METHODS if m not in EXACT_METHODS)
#: ``method`` value of a heuristic-only run (no exact solve; reports ``<stem>_heuristic.*``)
NO_EXACT = "none"


#: OPLib summaries also show the instances of at most this many nodes (issue 19's targets: ≤ 200 and ≤ 400)
OPLIB_SMALL = 200


def _instances(which: str, data_dir: Path | str | None, max_dimension: int | None
               ) -> tuple[Path, list[Path], dict[str, float], dict[str, int]]:
    """(folder, files, reference value by key, nodes by key (OPLib only)) of one instance set."""
    if which == "classic":
        folder = op_data_dir(data_dir)
        return folder, op_benchmark_files(data_dir), op_optima(data_dir), {}
    folder = oplib_data_dir(data_dir)
    ref = {k: r for k, r in oplib_reference(data_dir).items()
           if max_dimension is None or int(r["dimension"]) <= max_dimension}
    return (folder, [folder / k for k in sorted(ref)], {k: float(r["ea4op_score"]) for k, r in ref.items()},
            {k: int(r["dimension"]) for k, r in ref.items()})


def _op_task(task: dict) -> dict:
    inst = read_op_file(task["path"], name=task["key"])
    heur = solve_op(inst, task.get("heuristic", "heuristic"), seed=task["seed"], time_limit=task["time_limit"])
    if task["method"] == NO_EXACT:
        return {"exact": None, "heuristic": heur.to_dict()}
    exact = solve_op(inst, task["method"], seed=task["seed"], time_limit=task["time_limit"])
    return {"exact": exact.to_dict(), "heuristic": heur.to_dict()}


def _row(rec: dict, optima: dict[str, float]) -> dict:
    key = rec["key"]
    opt = optima.get(key)
    if "error" in rec:
        return {"instance": key, "set": key.split("/")[0], "optimum": opt, "error": rec["error"]}
    ex, he = rec["result"]["exact"], rec["result"]["heuristic"]
    ex = ex or dict.fromkeys(("status", "objective", "bound", "gap", "time_s"))  # a heuristic-only run
    return {
        "instance": key,
        "set": key.split("/")[0],
        "optimum": opt,
        "exact_status": ex["status"],
        "exact_objective": ex["objective"],
        "exact_bound": ex["bound"],
        "exact_gap": ex["gap"],
        "exact_time_s": ex["time_s"],
        "exact_matches_optimum": opt is not None and ex["objective"] == opt and ex["status"] == "optimal",
        "heuristic_objective": he["objective"],
        "heuristic_gap": None if opt is None or he["objective"] is None else (opt - he["objective"]) / opt if opt else 0.0,
        "heuristic_time_s": he["time_s"],
        "heuristic_above_optimum": opt is not None and he["objective"] is not None and he["objective"] > opt + 1e-9,
    }


def _groups(rows: list[dict], nodes: dict[str, int]) -> dict[str, list[dict]]:
    """Rows by set and all; with OPLib files above OPLIB_SMALL nodes also the sets' files up to it."""
    ok = [r for r in rows if "error" not in r]
    sets = sorted({r["set"] for r in rows})
    groups = {name: [r for r in ok if r["set"] == name] for name in sets} | {"all": ok}
    small = [r for r in ok if nodes.get(r["instance"], 0) <= OPLIB_SMALL]
    if nodes and len(small) < len(ok):
        groups |= {f"{name} ≤ {OPLIB_SMALL}": [r for r in small if r["set"] == name] for name in sets}
        groups[f"all ≤ {OPLIB_SMALL}"] = small
    return groups


def _summary(rows: list[dict], nodes: dict[str, int] | None = None) -> dict:
    out = {}
    for name, rs in _groups(rows, nodes or {}).items():
        known = [r for r in rs if r["optimum"] is not None]
        gaps = [r["heuristic_gap"] for r in known]
        out[name] = {
            "instances": len(rs),
            "with_proven_optimum": len(known),
            "exact_optimal": sum(r["exact_status"] == "optimal" for r in rs),
            "exact_matches_published": sum(r["exact_matches_optimum"] for r in known),
            "exact_median_time_s": statistics.median(ts) if (ts := [r["exact_time_s"] for r in rs
                                                                     if r["exact_time_s"] is not None]) else None,
            "exact_max_time_s": max(ts, default=None),
            "heuristic_mean_gap": statistics.fmean(gaps) if gaps else None,
            "heuristic_max_gap": max(gaps, default=None),
            "heuristic_above_optimum": sum(r["heuristic_above_optimum"] for r in known),
            "heuristic_median_time_s": statistics.median(r["heuristic_time_s"] for r in rs) if rs else None,
            "proven_here": sum(r["optimum"] is None and r["exact_status"] == "optimal" for r in rs),
        }
    return out


def _fmt(v: object, spec: str = ".3g") -> str:
    return cell(v, spec)


_EXPLAIN = {
    "classic": "Gap of the heuristic = (optimum − heuristic)/optimum over instances with a proven optimum in "
               "optima.tsv. *Proven here*: instances without a published optimum that the exact method proved "
               "optimal (optimum column '–', status optimal).",
    "oplib": "OPLib (TSPLIB `TYPE : OP`, generations 1–3, integer TSPLIB weights, closed tours through the depot, "
             "whose score counts). The *optimum* column holds the **reference**: the score of the published EA4OP "
             "route (`reference.tsv`, Kobeaga, Merino & Lozano 2018), not a proven optimum. Gap of the heuristic "
             "= (reference − heuristic)/reference, negative where it beats EA4OP's route; *proven opt.* counts "
             "instances with a reference, *= published* exact results proved optimal at the reference value, "
             "*heur. > opt* heuristic routes that beat the reference.",
}


def _markdown(meta: dict, summary: dict, rows: list[dict]) -> str:
    m = meta["machine"]
    lines = [
        f"# OP benchmark (`airsurv-opt bench op{' --set oplib' if meta['set'] == 'oplib' else ''}"
        f"{' --method none' if meta['method'] == NO_EXACT else ''}`)",
        "",
        f"Date {m['date']} · host {m['host']} · {m['cpu']} · {m['cores']} cores · Python {m['python']} · "
        + " · ".join(f"{k} {v}" for k, v in m["versions"].items()),
        "",
        f"Command: `{meta['command']}`",
        "",
        f"This run computed {meta['computed']} row(s) and reused {meta['reused']} stored in `{meta['stem']}.jsonl` "
        "(a row is reused only when its whole task matches: instance, data file, method, time limit, seed, "
        "package version).",
        "",
        f"Exact method `{meta['method']}`, time limit {meta['time_limit']} s per instance; heuristic "
        f"`{meta.get('heuristic', 'heuristic')}`, seed {meta['seed']}. "
        f"Data: `{meta['data']}`. " + _EXPLAIN[meta["set"]],
        "",
        "| set | instances | proven opt. | exact optimal | = published | exact median s | exact max s "
        "| heur. mean gap | heur. max gap | heur. > opt | heur. median s | proven here |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in summary.items():
        lines.append(
            f"| {name} | {s['instances']} | {s['with_proven_optimum']} | {s['exact_optimal']} | "
            f"{s['exact_matches_published']} | {_fmt(s['exact_median_time_s'])} | {_fmt(s['exact_max_time_s'])} | "
            f"{_fmt(s['heuristic_mean_gap'], '.3%')} | {_fmt(s['heuristic_max_gap'], '.3%')} | "
            f"{s['heuristic_above_optimum']} | {_fmt(s['heuristic_median_time_s'])} | {s['proven_here']} |"
        )
    lines += ["", "## Per instance", "",
              "| instance | optimum | exact status | exact obj. | bound | gap | exact s | heur. obj. | heur. gap | heur. s |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['instance']} | {_fmt(r['optimum'])} | error: {r['error']} |||||||")
            continue
        lines.append(
            f"| {r['instance']} | {_fmt(r['optimum'], 'g')} | {_fmt(r['exact_status'])} | {_fmt(r['exact_objective'], 'g')} | "
            f"{_fmt(r['exact_bound'], '.6g')} | {_fmt(r['exact_gap'], '.2%')} | {_fmt(r['exact_time_s'])} | "
            f"{_fmt(r['heuristic_objective'], 'g')} | {_fmt(r['heuristic_gap'], '.2%')} | {_fmt(r['heuristic_time_s'])} |"
        )
    return "\n".join(lines) + "\n"


#: the fields of op.json that, with the rows, say which run a report describes
_RUN_FIELDS = ("command", "version", "method", "time_limit", "seed", "only", "data")


def _reports_describe(path: Path, meta: dict, summary: dict, rows: list[dict]) -> bool:
    """Whether the stored ``op.json`` describes this very run (same parameters, summary and rows)."""
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(stored, dict) and all(stored.get(k) == meta[k] for k in _RUN_FIELDS)
            and stored.get("rows") == json.loads(json.dumps(rows))
            and stored.get("summary") == json.loads(json.dumps(summary)))


def command_line(*, data_dir: Path | str | None, out_dir: Path | str, time_limit: float, method: str, seed: int,
                 only: str | None, instance_set: str = "classic", max_dimension: int | None = None,
                 heuristic: str = "heuristic") -> str:
    """The ``airsurv-opt bench op`` command that reproduces a run with these parameters."""
    args = ["airsurv-opt", "bench", "op", "--method", method, "--time-limit", f"{time_limit:g}", "--seed", str(seed)]
    if instance_set != "classic":
        args += ["--set", instance_set]
    if max_dimension is not None:
        args += ["--max-dimension", str(max_dimension)]
    if heuristic != "heuristic":
        args += ["--heuristic", heuristic]
    if only is not None:
        args += ["--only", only]
    if data_dir is not None:
        args += ["--data", str(Path(data_dir))]
    return shlex.join([*args, "--out", str(out_dir)])


def run_op_benchmark(
    *,
    data_dir: Path | str | None = None,
    out_dir: Path | str = DEFAULT_OUT,
    time_limit: float = 60.0,
    method: str = "bc",
    seed: int = 0,
    only: str | None = None,
    resume: bool = True,
    progress: bool = True,
    instance_set: str = "classic",
    max_dimension: int | None = None,
    heuristic: str = "heuristic",
) -> dict:
    """Run the suite, write ``op.jsonl``, ``op.md``, ``op.json`` under ``out_dir`` (``oplib.*`` for
    ``instance_set="oplib"``, the OPLib files of at most ``max_dimension`` nodes).

    Every parameter is checked before anything is run or written (:class:`ParameterError`, one line):
    ``method`` one of :data:`~airsurv_opt.orienteering.EXACT_METHODS` or ``"none"`` (the heuristic alone, reports
    ``op_heuristic.*`` / ``oplib_heuristic.*``), ``time_limit`` finite > 0,
    ``seed`` >= 0, ``out_dir`` a folder (not a file), ``data_dir`` holding the OP set, ``only`` matching
    at least one instance path. Returns ``summary``, ``rows``, ``out``, ``computed``, ``reused``, ``note``
    (one line: what was computed and whether the reports were written) and ``warnings`` (resume notes)."""
    params.choice(method, "method", (*EXACT_METHODS, NO_EXACT))
    time_limit = params.time_limit(time_limit)
    seed = params.seed(seed)
    out_dir = params.output_dir(out_dir, "out_dir")
    if only is not None and not isinstance(only, str):
        raise ParameterError(f"only: must be a text to look for in the instance paths, got {only!r}")
    instance_set = params.choice(instance_set, "instance_set", SETS)
    heuristic = params.choice(heuristic, "heuristic", HEURISTICS)
    if max_dimension is not None:
        max_dimension = params.integer(max_dimension, "max_dimension", minimum=2)
    stem = ("op" if instance_set == "classic" else "oplib") + ("_heuristic" if method == NO_EXACT else "")
    op_dir, all_files, optima, nodes = _instances(instance_set, data_dir, max_dimension)
    files = [f for f in all_files if only is None or only in str(f.relative_to(op_dir))]
    if not files:
        raise ParameterError(f"only: no instance path under {op_dir} contains {only!r}")
    tasks = [{"key": str(f.relative_to(op_dir)), "path": str(f.resolve()), "time_limit": time_limit, "method": method,
              "seed": seed, "heuristic": heuristic, "version": __version__} for f in files]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResumeWarning)
        records = run_many(tasks, _op_task, out=out_dir / f"{stem}.jsonl", executor="serial", progress=progress,
                           resume=resume)
    notes = []
    for w in caught:  # the runner's resume notes are returned (one line each); anything else is shown as usual
        if issubclass(w.category, ResumeWarning):
            notes.append(str(w.message))
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    rows = [_row(r, optima) for r in records]
    meta = {"machine": machine_info(), "version": __version__,
            "command": command_line(data_dir=data_dir, out_dir=out_dir, time_limit=time_limit, method=method,
                                    seed=seed, only=only, instance_set=instance_set, max_dimension=max_dimension,
                                    heuristic=heuristic),
            "set": instance_set, "stem": stem, "max_dimension": max_dimension, "heuristic": heuristic,
            "computed": records.computed, "reused": records.reused,
            "method": method, "time_limit": time_limit, "seed": seed, "only": only, "data": str(op_dir)}
    summary = _summary(rows, nodes)
    if records.computed == 0 and not _reports_describe(out_dir / f"{stem}.json", meta, summary, rows):
        for name in (f"{stem}.md", f"{stem}.json"):  # every row reused, but the reports there show another run: replace them
            (out_dir / name).unlink(missing_ok=True)
    note = write_reports(out_dir, {f"{stem}.md": _markdown(meta, summary, rows),
                                   f"{stem}.json": json.dumps({**meta, "summary": summary, "rows": rows}, indent=1)
                                   + "\n"},
                         computed=records.computed, reused=records.reused)
    return {"summary": summary, "rows": rows, "out": str(out_dir), "report": str(out_dir / f"{stem}.md"),
            "computed": records.computed,
            "reused": records.reused, "note": note, "warnings": notes}
