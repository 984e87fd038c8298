"""Benchmark ``bench coverage-memetic``: the memetic method against the thesis's EA at equal wall time.

Per seed: the thesis's EA (``coverage plan --method nsga2``, §2.5) runs to its own termination
and takes T seconds; then the memetic method (``coverage plan --method memetic --time-limit T``)
gets the same seed, population and T. The pairs give the mean difference in the weighted sum
(2.36) with a 95 % t interval and the seeds the memetic method wins. Records stream to
``<out>/coverage_memetic.jsonl`` (resumable); ``coverage_memetic.json`` and ``.md`` hold the summary.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from airsurv_opt import __version__, params
from airsurv_opt.benchmarks.machine import machine_info, write_reports
from airsurv_opt.errors import ParameterError
from airsurv_opt.runner import run_many

DEFAULT_OUT = "airsurv-runs/bench"


def _task(task: dict) -> dict:
    from airsurv_opt.heuristics.moea import plan_coverage
    from airsurv_opt.instances.library import open_instance
    from airsurv_opt.solve.coverage_memetic import plan_memetic

    inst = open_instance("coverage", task["instance"])
    ea = plan_coverage(inst, "nsga2", seed=task["seed"], pop_size=task["pop"], max_gen=task["max_gen"])
    me = plan_memetic(inst, seed=task["seed"], pop_size=task["pop"], max_gen=task["max_gen"], time_limit=ea.time_s)
    row = {"seed": task["seed"], "budget_s": ea.time_s}
    for name, r in (("ea", ea), ("memetic", me)):
        ev = r.evaluation
        row[name] = {"ws": ev["ws"], "f1": ev["f1"], "f2": ev["f2"], "f3": ev["f3"], "feasible": ev["feasible"],
                     "time_s": r.time_s}
    row["memetic"]["patrol_ws"] = me.stats["memetic"].get("patrol_ws")
    return row


def check_memetic_benchmark_parameters(*, instance: str = "coverage/scenario-1", seeds: int = 10,
                                       pop_size: int = 1024, max_gen: int = 200) -> None:
    """Refuse a bad parameter before any work (one line naming it)."""
    params.integer(seeds, "seeds", minimum=2)
    params.integer(pop_size, "pop_size", minimum=4)
    params.integer(max_gen, "max_gen", minimum=1)
    if not instance:
        raise ParameterError("instance: give one")


def run_coverage_memetic_benchmark(*, instance: str = "coverage/scenario-1", seeds: int = 10, pop_size: int = 1024,
                                   max_gen: int = 200, out_dir: Path | str = DEFAULT_OUT, resume: bool = True,
                                   progress: bool = True) -> dict:
    """Run the pairs (module docstring), one at a time; write the reports."""
    from scipy import stats as sps

    from airsurv_opt.instances.library import open_instance

    check_memetic_benchmark_parameters(instance=instance, seeds=seeds, pop_size=pop_size, max_gen=max_gen)
    open_instance("coverage", instance)  # a bad name is refused now, not as a failed row
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [{"key": f"{instance}|pop{pop_size}|gen{max_gen}|seed{s}", "instance": instance, "seed": s,
              "pop": pop_size, "max_gen": max_gen, "version": __version__} for s in range(seeds)]
    recs = run_many(tasks, _task, out=out / "coverage_memetic.jsonl", executor="serial", progress=progress,
                    resume=resume)
    rows = [r["result"] for r in recs if "result" in r]
    d = [r["memetic"]["ws"] - r["ea"]["ws"] for r in rows]
    summary = {"instance": instance, "pop_size": pop_size, "max_gen": max_gen, "pairs": len(d), "rows": rows,
               "errors": [r.get("error") for r in recs if "error" in r]}
    if len(d) >= 2:
        mean, sd = statistics.fmean(d), statistics.stdev(d)
        half = float(sps.t.ppf(0.975, len(d) - 1)) * sd / len(d) ** 0.5
        summary.update(mean_diff=mean, ci95=[mean - half, mean + half], memetic_wins=sum(x > 1e-12 for x in d),
                       ties=sum(abs(x) <= 1e-12 for x in d), ea_wins=sum(x < -1e-12 for x in d),
                       mean_ea_ws=statistics.fmean(r["ea"]["ws"] for r in rows),
                       mean_memetic_ws=statistics.fmean(r["memetic"]["ws"] for r in rows))
    meta = {"machine": machine_info(), "version": __version__, "rows_computed": recs.computed,
            "rows_reused": recs.reused,
            "command": f"airsurv-opt bench coverage-memetic --instance {instance} --seeds {seeds} --pop {pop_size} "
                       f"--max-gen {max_gen}"}
    note = write_reports(out, {"coverage_memetic.json": json.dumps({**meta, "summary": summary}, indent=1,
                                                                   default=str),
                               "coverage_memetic.md": _markdown(meta, summary)},
                         computed=recs.computed, reused=recs.reused)
    return {"summary": summary, "out": str(out), "note": note, "computed": recs.computed, "reused": recs.reused}


def _markdown(meta: dict, s: dict) -> str:
    m = meta["machine"]
    lines = ["# bench coverage memetic (beyond the thesis: memetic method vs the thesis's EA, equal wall time)", "",
             f"Machine: {m.get('cpu', m)}; date {m.get('date', '')}. Shared 2-core machine: times are indicative.",
             f"Command: `{meta['command']}` (resumable from coverage_memetic.jsonl).",
             f"Rows: {meta['rows_computed']} computed in this run, {meta['rows_reused']} reused.", "",
             f"Instance `{s['instance']}`, population {s['pop_size']}, generation cap {s['max_gen']}. Per seed the "
             "EA runs to its termination (§2.6.2) in T seconds; the memetic method gets the same seed and "
             "`--time-limit T` (its EA stage, patrol immigrants, local search, MILP steps and front sweep all "
             "inside T). ws = weighted sum (2.36) from the evaluator.", "",
             "| seed | T (s) | EA ws | EA f1 / f2 / f3 | memetic ws | memetic f1 / f2 / f3 | memetic time s | "
             "difference |", "|---|---|---|---|---|---|---|---|"]
    for r in s["rows"]:
        e, me = r["ea"], r["memetic"]
        lines.append(f"| {r['seed']} | {r['budget_s']:.1f} | {e['ws']:.4f} | {e['f1']:.0f} / {e['f2']:.0f} / "
                     f"{e['f3']:.2f} | {me['ws']:.4f} | {me['f1']:.0f} / {me['f2']:.0f} / {me['f3']:.2f} | "
                     f"{me['time_s']:.1f} | {me['ws'] - e['ws']:+.4f} |")
    if "mean_diff" in s:
        lines += ["", f"Paired over {s['pairs']} seeds: memetic - EA = {s['mean_diff']:+.4f} ws "
                      f"(95 % CI [{s['ci95'][0]:+.4f}, {s['ci95'][1]:+.4f}]); memetic higher on {s['memetic_wins']}, "
                      f"equal on {s['ties']}, lower on {s['ea_wins']}. Means: EA {s['mean_ea_ws']:.4f}, memetic "
                      f"{s['mean_memetic_ws']:.4f}."]
    lines.append("")
    return "\n".join(lines)
