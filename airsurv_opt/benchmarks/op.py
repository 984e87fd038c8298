"""``bench op``: exact method and heuristic on the whole shared OP benchmark set.

Per instance: the heuristic (seed 0, default parameters) and the exact method
(default ``bc``, 60 s time limit, warm-started from its own heuristic run), both
re-checked by the evaluator, compared with the proven optimum of ``optima.tsv``.
Records stream to ``<out>/op.jsonl`` (resumable); the tables go to ``op.md`` and
``op.json``. Instances run one at a time so timings are not disturbed.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from airsurv_opt.benchmarks.machine import cell, machine_info
from airsurv_opt.data import op_benchmark_files, op_data_dir, op_optima
from airsurv_opt.instances.readers import read_op_file
from airsurv_opt.orienteering import solve_op
from airsurv_opt.runner import run_many


def _op_task(task: dict) -> dict:
    inst = read_op_file(task["path"], name=task["key"])
    heur = solve_op(inst, "heuristic", seed=task["seed"], time_limit=task["time_limit"])
    exact = solve_op(inst, task["method"], seed=task["seed"], time_limit=task["time_limit"])
    return {"exact": exact.to_dict(), "heuristic": heur.to_dict()}


def _row(rec: dict, optima: dict[str, float]) -> dict:
    key = rec["key"]
    opt = optima.get(key)
    if "error" in rec:
        return {"instance": key, "set": key.split("/")[0], "optimum": opt, "error": rec["error"]}
    ex, he = rec["result"]["exact"], rec["result"]["heuristic"]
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


def _summary(rows: list[dict]) -> dict:
    out = {}
    for name in sorted({r["set"] for r in rows}) + ["all"]:
        rs = [r for r in rows if (name == "all" or r["set"] == name) and "error" not in r]
        known = [r for r in rs if r["optimum"] is not None]
        gaps = [r["heuristic_gap"] for r in known]
        out[name] = {
            "instances": len(rs),
            "with_proven_optimum": len(known),
            "exact_optimal": sum(r["exact_status"] == "optimal" for r in rs),
            "exact_matches_published": sum(r["exact_matches_optimum"] for r in known),
            "exact_median_time_s": statistics.median(r["exact_time_s"] for r in rs) if rs else None,
            "exact_max_time_s": max((r["exact_time_s"] for r in rs), default=None),
            "heuristic_mean_gap": statistics.fmean(gaps) if gaps else None,
            "heuristic_max_gap": max(gaps, default=None),
            "heuristic_above_optimum": sum(r["heuristic_above_optimum"] for r in known),
            "heuristic_median_time_s": statistics.median(r["heuristic_time_s"] for r in rs) if rs else None,
            "proven_here": sum(r["optimum"] is None and r["exact_status"] == "optimal" for r in rs),
        }
    return out


def _fmt(v: object, spec: str = ".3g") -> str:
    return cell(v, spec)


def _markdown(meta: dict, summary: dict, rows: list[dict]) -> str:
    m = meta["machine"]
    lines = [
        "# OP benchmark (`airsurv-opt bench op`)",
        "",
        f"Date {m['date']} · host {m['host']} · {m['cpu']} · {m['cores']} cores · Python {m['python']} · "
        + " · ".join(f"{k} {v}" for k, v in m["versions"].items()),
        "",
        f"Exact method `{meta['method']}`, time limit {meta['time_limit']} s per instance; heuristic seed {meta['seed']}. "
        f"Data: `{meta['data']}`. Gap of the heuristic = (optimum − heuristic)/optimum over instances with a "
        "proven optimum in optima.tsv. *Proven here*: instances without a published optimum that the exact "
        "method proved optimal (optimum column '–', status optimal).",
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
            f"| {r['instance']} | {_fmt(r['optimum'], 'g')} | {r['exact_status']} | {_fmt(r['exact_objective'], 'g')} | "
            f"{_fmt(r['exact_bound'], '.6g')} | {_fmt(r['exact_gap'], '.2%')} | {_fmt(r['exact_time_s'])} | "
            f"{_fmt(r['heuristic_objective'], 'g')} | {_fmt(r['heuristic_gap'], '.2%')} | {_fmt(r['heuristic_time_s'])} |"
        )
    return "\n".join(lines) + "\n"


def run_op_benchmark(
    *,
    data_dir: Path | str | None = None,
    out_dir: Path | str = "benchmarks/results",
    time_limit: float = 60.0,
    method: str = "bc",
    seed: int = 0,
    only: str | None = None,
    resume: bool = True,
    progress: bool = True,
) -> dict:
    """Run the suite, write ``op.jsonl``, ``op.md``, ``op.json`` under ``out_dir``."""
    op_dir = op_data_dir(data_dir)
    optima = op_optima(data_dir)
    files = [f for f in op_benchmark_files(data_dir) if only is None or only in str(f)]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = [{"key": str(f.relative_to(op_dir)), "path": str(f), "time_limit": time_limit, "method": method,
              "seed": seed} for f in files]
    records = run_many(tasks, _op_task, out=out_dir / "op.jsonl", executor="serial", progress=progress, resume=resume)
    rows = [_row(r, optima) for r in records]
    meta = {"machine": machine_info(), "method": method, "time_limit": time_limit, "seed": seed, "data": str(op_dir)}
    summary = _summary(rows)
    (out_dir / "op.json").write_text(json.dumps({**meta, "summary": summary, "rows": rows}, indent=1))
    (out_dir / "op.md").write_text(_markdown(meta, summary, rows))
    return {"summary": summary, "rows": rows, "out": str(out_dir)}
