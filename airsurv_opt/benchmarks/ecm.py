"""``bench ecm``: Chapter 4 — GA vs exact per step, decision speed, Tables 4.1–4.2 by Monte Carlo.

1. **Per-step gap.**  A JPPAPS-GA mission is flown; on every ``every``-th step the same
   ``StepProblem`` is also solved by the exact RHC (IPOPT multistart per mode pattern,
   ``solve.rhc_ecm``) and both decisions are scored by the one numpy evaluator.  Reported:
   exact ≤ GA on every sampled step (count of violations), the GA's relative gap
   (GA − exact)/|exact| (median, 95th percentile, max), and on a subset of steps the
   sampled global check (best of 20 000 uniform candidates never beats exact).
2. **Speed.**  Decision times of GA and exact on those steps (median, p95, max; targets
   100 ms and 1 s).
3. **Tables 4.1 / 4.2.**  Monte Carlo through ``runner.run_many`` (JSON lines under
   ``out_dir``, resumable) for each method; metrics of ``montecarlo.ecm.aggregate``
   next to the thesis's numbers.
Results: ``ecm.md`` / ``ecm.json`` with the machine stamp.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from airsurv_opt.benchmarks.machine import machine_info

# Per method and target: RMSE corrupted (m), RMSE not corrupted (m), track loss (%); then passive (%).
THESIS = {
    "4.6.1": {"ppa1p1": [[208, 238, 13]], "ppa4p1": [[320, 183, 11.9]], "ppa9p1": [[443, 135, 10.1]],
              "jppaps": [[260, 101, 9.5]]},
    # Table 4.2 as printed has shifted row labels.  Read here, with the text of §4.6.2: row 2 is target 2
    # corrupted (JPPAPS best, 1327); row 3 is target 1 not corrupted (JPPAPS lowest, 345; second lowest,
    # 460, when corrupted); row 4 holds target 1's track loss (0: "no track loss for target 1") for
    # PPA1P1/PPA4P1 but target 2's not-corrupted RMSE (324, 317) for PPA9P1/JPPAPS; the not-corrupted
    # RMSE of target 2 for PPA1P1/PPA4P1 is not printed (None).
    "4.6.2": {"ppa1p1": [[642, 574, 0], [1951, None, 10.7]], "ppa4p1": [[592, 513, 0], [1996, None, 7.2]],
              "ppa9p1": [[429, 424, 0], [2017, 324, 6.8]], "jppaps": [[460, 345, 0], [1327, 317, 7.7]]},
}
THESIS_PASSIVE = {"4.6.1": {"ppa1p1": 50, "ppa4p1": 20, "ppa9p1": 10, "jppaps": 15},
                  "4.6.2": {"ppa1p1": 50, "ppa4p1": 20, "ppa9p1": 10, "jppaps": 9}}
TARGET_GA_MS, TARGET_EXACT_MS = 100.0, 1000.0


class _GapRecorder:
    """GA decision maker that also solves the sampled steps (every ``every``-th step k) exactly and records
    both; the mission flies the GA's decisions."""

    def __init__(self, every: int, global_every: int, seed: int):
        from airsurv_opt.heuristics.ga_ecm import GADecisionMaker

        self.ga = GADecisionMaker()
        self.every, self.global_every = every, global_every
        self.rng = np.random.default_rng(seed)
        self.rows = []

    def __call__(self, prob, rng: np.random.Generator):
        from airsurv_opt.solve import rhc_ecm

        k = prob.k
        t0 = time.perf_counter()
        dec = self.ga(prob, rng)
        ga_ms = 1e3 * (time.perf_counter() - t0)
        if k % self.every == 0:
            if not self.rows:
                rhc_ecm.solve(prob, self.rng)  # warm-up: builds the CasADi function / IPOPT solver (untimed)
            ex = rhc_ecm.solve(prob, self.rng)
            row = {"k": k, "ga": dec.objective, "exact": ex.objective, "ga_ms": ga_ms, "exact_ms": 1e3 * ex.time_s,
                   "gap": (dec.objective - ex.objective) / max(abs(ex.objective), 1e-9),
                   "exact_le_ga": ex.objective <= dec.objective + 1e-9 * max(1.0, abs(dec.objective))}
            if self.global_every and (k // self.every) % self.global_every == 0:
                row["global"] = rhc_ecm.sampled_global_check(prob, ex, self.rng)
            self.rows.append(row)
        return dec


def _gap_rows(task: dict) -> dict:
    """Runner task of the gap study: {"scenario", "seed", "every", "global_every", "steps"} → one GA-flown
    mission's sampled-step rows."""
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.missions.ecm_tracking import run_mission

    rec = _GapRecorder(task["every"], task["global_every"], task["seed"])
    run_mission(open_ecm(task["scenario"], task.get("steps")), rec, task["seed"])
    return {"rows": [dict(r, seed=task["seed"]) for r in rec.rows]}


def gap_study(scenario: str, seeds: list[int], every: int = 5, global_every: int = 4, steps: int | None = None,
              out: Path | str | None = None, progress: bool = False) -> dict:
    """GA vs exact RHC on every ``every``-th step of GA-flown missions of ``scenario`` (module doc, item 1); one
    mission per runner task (in-process: the times are measured), stored in ``out`` (JSON lines, resumable) when
    given. ``computed`` / ``reused``: missions flown now / read back from ``out``."""
    from airsurv_opt import __version__, params
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.runner import run_many

    every = params.integer(every, "gap_every", minimum=1)
    seeds = [params.seed(s) for s in seeds]
    open_ecm(scenario, steps)  # checked before any work
    tl = [{"key": f"gap|{scenario}|{s}|{every}|{global_every}|{steps}", "scenario": scenario, "seed": s,
           "every": every, "global_every": global_every, "steps": steps, "version": __version__} for s in seeds]
    recs = run_many(tl, _gap_rows, out=out, executor="serial", progress=progress)
    bad = [r["error"] for r in recs if "error" in r]
    if bad:
        raise ParameterError(f"gap study of {scenario} failed: {bad[0]}")
    rows = [row for r in recs for row in r["result"]["rows"]]
    if not rows:
        raise ParameterError(f"gap study of {scenario}: no step sampled (mission shorter than every={every})")
    gaps = np.array([r["gap"] for r in rows])
    gl = [r["global"] for r in rows if "global" in r]
    ga_ms = np.array([r["ga_ms"] for r in rows])
    ex_ms = np.array([r["exact_ms"] for r in rows])
    return {"scenario": scenario, "steps_sampled": len(rows), "exact_le_ga_violations": int(sum(not r["exact_le_ga"]
                                                                                                for r in rows)),
            "gap_median": float(np.median(gaps)), "gap_p95": float(np.percentile(gaps, 95)),
            "gap_max": float(gaps.max()),
            "global_checked": len(gl), "global_violations": int(sum(not g["exact_le_sample"] for g in gl)),
            "global_margin_min": float(min((g["rel_margin"] for g in gl), default=float("nan"))),
            "global_margin_median": float(np.median([g["rel_margin"] for g in gl])) if gl else float("nan"),
            "ga_ms": {"median": float(np.median(ga_ms)), "p95": float(np.percentile(ga_ms, 95)),
                      "max": float(ga_ms.max())},
            "exact_ms": {"median": float(np.median(ex_ms)), "p95": float(np.percentile(ex_ms, 95)),
                         "max": float(ex_ms.max())},
            # the load while the steps were computed (None when every step was reused: not measured now)
            "loadavg": os.getloadavg()[0] if recs.computed else None, "rows": rows, "computed": recs.computed,
            "reused": recs.reused}


def monte_carlo(scenario: str, method: str, runs: int, out_dir: Path, executor: str = "local",
                scheduler: str | None = None, workers: int | None = None, steps: int | None = None,
                progress: bool = True) -> dict:
    """``runs`` Monte Carlo runs of ``method`` on ``scenario`` through the runner (JSON lines
    ``ecm-{scenario}-{method}.jsonl`` under ``out_dir``, resumable) and their Tables 4.1–4.2 metrics.  The tasks
    hold the package version: a stored run of another version is recomputed, not reused."""
    from airsurv_opt import __version__
    from airsurv_opt.montecarlo import ecm as mc
    from airsurv_opt.runner import run_many

    stem = Path(scenario).stem if Path(scenario).is_file() else scenario.split("/")[-1]
    out = Path(out_dir) / f"ecm-{stem}-{method}.jsonl"
    meta_path = out.with_suffix(".meta.json")
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    recs = run_many(mc.tasks(scenario, method, runs, steps=steps, version=__version__), mc.run_task, out=out,
                    executor=executor, scheduler=scheduler, workers=workers, progress=progress)
    wall = time.perf_counter() - t0
    res = [r["result"] for r in recs if "result" in r]
    errors = [r["error"] for r in recs if "error" in r]
    agg = mc.aggregate(res) if res else {}
    if recs.computed:  # the wall time of the runs actually computed here (a resumed file keeps its first measurement)
        meta = {"new_runs": recs.computed, "wall_s": wall, "workers": workers, "loadavg_start": load0,
                "loadavg_end": os.getloadavg(), "date": machine_info()["date"], "steps": steps}
        meta_path.write_text(json.dumps(meta, indent=1))
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    agg.update({"method": method, "scenario": scenario, "errors": len(errors), "wall_s": wall, "jsonl": str(out),
                "measured": meta, "steps": steps, "computed_runs": recs.computed, "reused_runs": recs.reused})
    return agg


METRICS_MD = """Metrics (as Tables 4.1–4.2 state them; definitions where the thesis is silent are ours):
* **position RMSE** when the target is corrupted (some UAV sees a jammer within ρ1 = 6° of its true LOS to
  the target) / not corrupted: sqrt(Σ e² / Σ n) pooled over all steps of all runs in that class, **only
  while the target is tracked** (up to the step its track is lost; a lost track's error is not averaged in);
  95 % CI by a percentile bootstrap over runs;
* **track loss (%)**: share of runs in which the target's track is lost (Wilson 95 % CI); lost = no UAV
  holds a confirmed track (M-of-N deletion), or the fused estimate is off the beam — angle ≥ ρ1 or range
  error > 1.5 km from every UAV — on 3 consecutive steps (``estimation.track_logic.BeamLossMonitor``;
  the thesis gives no definition);
* **passive %**: share of passive scans.

Baselines (PPA1P1/4P1/9P1): the fixed mode order, paths planned by the same GA as JPPAPS with that mode
sequence fixed (``missions.baselines_ecm``, planner "ga"), so that the comparison isolates the mode
scheduling.  Paired comparisons below use the same seeds (same truth and initial errors)."""


def _per_seed_values(runs: dict, key: str, q: int, seeds: list) -> np.ndarray:
    """``runs[seed][key][q]`` over ``seeds``."""
    return np.array([runs[s][key][q] for s in seeds], float)


def paired_comparisons(mc_rows: list[dict], B: int = 2000, seed: int = 0) -> list[dict]:
    """JPPAPS vs each baseline on the seeds both ran (per scenario, target): track loss as a paired
    (McNemar, exact binomial) test on the discordant runs, and the not-corrupted RMSE difference
    (JPPAPS − baseline) with a paired percentile bootstrap over seeds."""
    from scipy.stats import binomtest

    def per_seed(row):
        out = {}
        for line in Path(row["jsonl"]).read_text().splitlines():
            rec = json.loads(line)
            if "result" in rec:
                out[rec["task"]["seed"]] = rec["result"]
        return out

    rng = np.random.default_rng(seed)
    res = []
    for sc in sorted({r["scenario"] for r in mc_rows}):
        rows = {r["method"]: r for r in mc_rows if r["scenario"] == sc and r.get("runs") and r.get("jsonl")}
        for jm in ("jppaps-ga", "jppaps-exact"):
            if jm not in rows:
                continue
            J = per_seed(rows[jm])
            for bm in ("ppa1p1", "ppa4p1", "ppa9p1"):
                if bm not in rows:
                    continue
                Bm = per_seed(rows[bm])
                seeds = sorted(set(J) & set(Bm))
                if not seeds:
                    continue
                for q in range(len(J[seeds[0]]["lost"])):
                    jl = np.array([bool(J[s]["lost"][q]) for s in seeds])
                    bl = np.array([bool(Bm[s]["lost"][q]) for s in seeds])
                    n_j, n_b = int((jl & ~bl).sum()), int((bl & ~jl).sum())
                    p = float(binomtest(n_b, n_j + n_b).pvalue) if n_j + n_b else 1.0
                    js, jn, bs, bn = (_per_seed_values(R, key, q, seeds)
                                      for R, key in ((J, "sse_nc"), (J, "n_nc"), (Bm, "sse_nc"), (Bm, "n_nc")))
                    diff = float(np.sqrt(js.sum() / jn.sum()) - np.sqrt(bs.sum() / bn.sum()))
                    idx = rng.integers(0, len(seeds), (B, len(seeds)))
                    d = np.sqrt(js[idx].sum(1) / np.maximum(jn[idx].sum(1), 1)) - \
                        np.sqrt(bs[idx].sum(1) / np.maximum(bn[idx].sum(1), 1))
                    res.append({"scenario": sc, "target": q + 1, "jppaps": jm, "baseline": bm, "seeds": len(seeds),
                                "lost_jppaps_only": n_j, "lost_baseline_only": n_b, "mcnemar_p": p,
                                "rmse_nc_diff_m": diff,
                                "rmse_nc_diff_ci95": [float(np.percentile(d, 2.5)), float(np.percentile(d, 97.5))]})
    return res


def paired_md(pairs: list[dict]) -> str:
    """Markdown table of ``paired_comparisons``."""
    if not pairs:
        return ""
    lines = ["### Paired comparisons (same seeds)", "",
             "| scenario | target | JPPAPS | baseline | seeds | lost only by JPPAPS / only by baseline | McNemar p | "
             "RMSE not corrupted, JPPAPS − baseline (m) [95 % paired bootstrap] |", "|---|---|---|---|---|---|---|---|"]
    for p in pairs:
        lo, hi = p["rmse_nc_diff_ci95"]
        lines.append(f"| {p['scenario']} | {p['target']} | {p['jppaps']} | {p['baseline']} | {p['seeds']} | "
                     f"{p['lost_jppaps_only']} / {p['lost_baseline_only']} | {p['mcnemar_p']:.3g} | "
                     f"{p['rmse_nc_diff_m']:+.1f} [{lo:+.1f}, {hi:+.1f}] |")
    return "\n".join(lines + [""])


def qualitative_md(mc_rows: list[dict]) -> str:
    """Table 4.1's qualitative claim: JPPAPS has the lowest track loss and the lowest not-corrupted RMSE."""
    out = []
    for sc in sorted({r["scenario"] for r in mc_rows}):
        rows = {r["method"]: r for r in mc_rows if r["scenario"] == sc and r.get("runs")}
        base = [rows[m] for m in ("ppa1p1", "ppa4p1", "ppa9p1") if m in rows]
        for jm in ("jppaps-ga", "jppaps-exact"):
            if jm not in rows or not base:
                continue
            for q, t in enumerate(rows[jm]["targets"]):
                bt = [b["targets"][q] for b in base]
                rm = t["rmse_not_corrupted_m"]
                rmse_low = all(rm is not None and b["rmse_not_corrupted_m"] is not None and rm < b["rmse_not_corrupted_m"]
                               for b in bt)
                rmse_sig = all(t["rmse_not_corrupted_ci95"][1] < b["rmse_not_corrupted_ci95"][0] for b in bt
                               if b["rmse_not_corrupted_ci95"][0] is not None)
                loss_low = all(t["track_loss_pct"] < b["track_loss_pct"] for b in bt)
                loss_tie = all(t["track_loss_pct"] <= b["track_loss_pct"] for b in bt)
                out.append(f"* {sc} target {q + 1}, {jm} ({rows[jm]['runs']} runs) vs the three baselines: "
                           f"not-corrupted RMSE lowest: **{'yes' if rmse_low else 'no'}**"
                           f"{' (95 % CIs disjoint)' if rmse_low and rmse_sig else (' (CIs overlap)' if rmse_low else '')}; "
                           f"track loss lowest: **{'yes' if loss_low else ('tied' if loss_tie else 'no')}**")
    return "\n".join(["### Qualitative result of Table 4.1 / 4.2", ""] + out + [""]) if out else ""


def _fmt(v, ci=None):
    if v is None:
        return "–"
    s = f"{v:.1f}"
    if ci and ci[0] is not None:
        s += f" [{ci[0]:.0f}, {ci[1]:.0f}]"
    return s


def tables_md(mc_rows: list[dict]) -> str:
    """Markdown Tables 4.1 / 4.2 of the Monte Carlo rows next to the thesis's numbers."""
    lines = []
    for sc in sorted({r["scenario"] for r in mc_rows}):
        rows = [r for r in mc_rows if r["scenario"] == sc and r.get("runs")]
        if not rows:
            continue
        lines += [f"### Scenario {sc} (Table {'4.1' if sc == '4.6.1' else '4.2'})", "",
                  "| method | runs | target | RMSE corrupted (m) [95% CI] | RMSE not corrupted (m) [95% CI] | "
                  "track loss % [95% CI] | passive % | thesis (corr / not corr / loss / passive) |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            key = "jppaps" if r["method"].startswith("jppaps") else r["method"]
            th = THESIS.get(sc, {}).get(key)
            for q, t in enumerate(r["targets"]):
                ths = (" / ".join("?" if x is None else str(x) for x in th[q] + [THESIS_PASSIVE[sc][key]])
                       if th and q < len(th) else "")
                lines.append(f"| {r['method']} | {r['runs']} | {q + 1} | {_fmt(t['rmse_corrupted_m'], t['rmse_corrupted_ci95'])}"
                             f" | {_fmt(t['rmse_not_corrupted_m'], t['rmse_not_corrupted_ci95'])}"
                             f" | {_fmt(t['track_loss_pct'], t['track_loss_ci95'])} | {r['passive_pct']:.1f} | {ths} |")
        if sc == "4.6.2":
            lines += ["", "Thesis column: Table 4.2 as printed has shifted row labels; read as stated at "
                      "`THESIS` in airsurv_opt/benchmarks/ecm.py (? = not printed)."]
        lines.append("")
    return "\n".join(lines)


def write(out_dir: Path, gap: list[dict], mc_rows: list[dict], name: str = "ecm") -> Path:
    """Write ``{name}.json`` and ``{name}.md`` (machine stamp, gap study, Monte Carlo tables) under ``out_dir``
    (always; :func:`run` leaves them unchanged on a rerun that computes nothing)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for file, text in render(gap, mc_rows, name)[0].items():
        (out_dir / file).write_text(text)
    return out_dir


def render(gap: list[dict], mc_rows: list[dict], name: str = "ecm") -> tuple[dict[str, str], dict]:
    """The reports ({file name: text} of ``{name}.md`` and ``{name}.json``) and the JSON data."""
    pairs = paired_comparisons(mc_rows) if mc_rows else []
    data = {"machine": machine_info(), "gap": gap, "monte_carlo": mc_rows, "paired": pairs, "thesis": THESIS,
            "thesis_passive": THESIS_PASSIVE}
    json_text = json.dumps(data, indent=1, default=float)
    md = [f"# bench ecm — {data['machine']['date']} on {data['machine']['cpu']} ({data['machine']['cores']} cores, "
          "shared)", ""]
    if gap:
        md += ["## GA vs exact RHC per step (same evaluator)", "",
               "| scenario | sampled steps | exact ≤ GA violations | GA gap median | GA gap p95 | GA gap max | "
               "global sample checks (violations) | global check gap min / median | GA ms median / p95 / max | "
               "exact ms median / p95 / max |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for g in gap:
            md.append(f"| {g['scenario']} | {g['steps_sampled']} | {g['exact_le_ga_violations']} | {g['gap_median']:.2e} | "
                      f"{g['gap_p95']:.2e} | {g['gap_max']:.2e} | {g['global_checked']} ({g['global_violations']}) | "
                      f"{g['global_margin_min']:.2e} / {g.get('global_margin_median', float('nan')):.2e} | "
                      f"{g['ga_ms']['median']:.0f} / {g['ga_ms']['p95']:.0f} / {g['ga_ms']['max']:.0f} | "
                      f"{g['exact_ms']['median']:.0f} / {g['exact_ms']['p95']:.0f} / {g['exact_ms']['max']:.0f} |")
        md += ["", f"Targets: GA < {TARGET_GA_MS:g} ms, exact < {TARGET_EXACT_MS:g} ms per decision. GA gap = "
               "(GA − exact)/|exact| on the sampled steps of GA-flown missions. Exact = per mode pattern a coarse global "
               "stage (constant-control grid, 3^{SH} bank sequences, 512 Sobol points) + IPOPT from the 4 best distinct "
               "coarse points + compass-search polish of the 2 best distinct plans. Global check (a statistical check, not a certificate): best of "
               "20 000 uniform random candidates and of a long GA (200 × 100, 1001 levels) on the same step; gap = "
               "(best sampled − exact)/|exact| (≥ 0: nothing sampled beats the exact plan). The global certificate "
               "(a certified lower bound of the step: branch-and-bound on the path controls, solve/ecm_bnb.py) "
               "is `airsurv-opt bench ecm-global` → ecm_global.md, ecm_global_4.6.2.md.", ""]
        ld = [g.get("loadavg") for g in gap if g.get("loadavg")]
        if ld:
            md += [f"Load average during the gap study: {', '.join(f'{x:.1f}' for x in ld)} (2 cores shared).", ""]
    if mc_rows:
        md += ["## Monte Carlo (Tables 4.1–4.2)", "", METRICS_MD, ""]
        for r in mc_rows:
            me = r.get("measured") or {}
            ls = f"{me['loadavg_start'][0]:.1f} → " if me.get("loadavg_start") else ""
            wall = (f"{me['new_runs']} runs computed in {me['wall_s']:.0f} s wall with {me.get('workers')} workers, "
                    f"load average {ls}{me['loadavg_end'][0]:.1f} ({me['date']})"
                    if me else f"{r['wall_s']:.0f} s wall")
            md.append(f"* {r['scenario']} {r['method']}: {r.get('runs', 0)} runs"
                      f"{'' if not r.get('steps') else ', ' + str(r['steps']) + ' steps'}; {wall}; {r['errors']} errors, {r.get('error_steps', 0)} rejected decisions;"
                      f" mean decision {r.get('decision_ms_mean', float('nan')):.1f} ms")
        md += ["", tables_md(mc_rows), qualitative_md(mc_rows), paired_md(pairs)]
    return {f"{name}.md": "\n".join(md) + "\n", f"{name}.json": json_text}, data


def run(out_dir: Path | str, *, runs: int = 20, runs_462: int | None = None, exact_runs: int | None = None,
        steps_462: int = 105, scenarios: Sequence[str] = ("4.6.1", "4.6.2"),
        methods: Sequence[str] = ("ppa1p1", "ppa4p1", "ppa9p1", "jppaps-ga", "jppaps-exact"),
        exact_scenarios: Sequence[str] = ("4.6.1",), gap_seeds: int = 2, gap_every: int = 5, executor: str = "local",
        scheduler: str | None = None, workers: int | None = None, progress: bool = True) -> dict:
    """``bench ecm`` (module doc): the Monte Carlo of every method on every scenario (jppaps-exact only on
    ``exact_scenarios``, ``exact_runs`` runs, default min(runs, 20)), then the per-step gap study of ``gap_seeds``
    missions.  Everything is stored in JSON lines under ``out_dir`` and reused on a rerun; ``ecm.md`` /
    ``ecm.json`` are rewritten only when something was computed (``machine.write_reports``).  Parameters are
    checked before any work.  Returns {"summary", "markdown", "note", "computed", "reused", "out"}."""
    from airsurv_opt import params
    from airsurv_opt.benchmarks.machine import write_reports
    from airsurv_opt.errors import ParameterError
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.montecarlo import ecm as mc
    from airsurv_opt.montecarlo import runner_options

    params.output_dir(out_dir, "out_dir")
    out_dir = Path(out_dir)
    runs = params.integer(runs, "runs", minimum=0)
    runs_462 = None if runs_462 is None else params.integer(runs_462, "runs_462", minimum=0)
    exact_runs = None if exact_runs is None else params.integer(exact_runs, "exact_runs", minimum=0)
    steps_462 = params.integer(steps_462, "steps_462", minimum=1)
    gap_seeds = params.integer(gap_seeds, "gap_seeds", minimum=0)
    gap_every = params.integer(gap_every, "gap_every", minimum=1)
    runner_options(executor, workers, scheduler)
    scenarios, methods, exact_scenarios = list(scenarios), list(methods), list(exact_scenarios)
    if not scenarios:
        raise ParameterError("scenarios: give at least one ECM scenario")
    for m in methods:
        params.choice(m, "methods", mc.METHODS)

    def steps_of(s):
        return steps_462 if s in ("4.6.2", "ecm/4.6.2") else None

    for s in scenarios:
        open_ecm(s, steps_of(s))
    for s in exact_scenarios:
        open_ecm(s)
    mc_rows = []
    for s in scenarios:
        for m in methods:
            if m == "jppaps-exact" and s not in exact_scenarios:
                continue
            n = runs if steps_of(s) is None or runs_462 is None else runs_462
            if m == "jppaps-exact":
                n = min(n, 20) if exact_runs is None else exact_runs
            if n:
                mc_rows.append(monte_carlo(s, m, n, out_dir, executor="dask" if scheduler else executor,
                                           scheduler=scheduler, workers=workers, steps=steps_of(s), progress=progress))
    if sum(r["computed_runs"] for r in mc_rows):  # the Monte Carlo tables first (the gap study takes long)
        write_reports(out_dir, render([], mc_rows)[0], computed=1, reused=0)
    gap = [gap_study(s, list(range(gap_seeds)), every=gap_every, steps=steps_of(s), out=out_dir / "ecm-gap.jsonl",
                     progress=progress) for s in scenarios] if gap_seeds else []
    computed = sum(r["computed_runs"] for r in mc_rows) + sum(g["computed"] for g in gap)
    reused = sum(r["reused_runs"] for r in mc_rows) + sum(g["reused"] for g in gap)
    reports, data = render(gap, mc_rows)
    note = write_reports(out_dir, reports, computed=computed, reused=reused)
    summary = {"out": str(out_dir), "computed": computed, "reused": reused, "note": note,
               "monte_carlo": [{"scenario": r["scenario"], "method": r["method"], "runs": r.get("runs", 0),
                                "errors": r["errors"], "error_steps": r.get("error_steps"),
                                "passive_pct": r.get("passive_pct"), "targets": r.get("targets"),
                                "computed_runs": r["computed_runs"], "reused_runs": r["reused_runs"]} for r in mc_rows],
               "gap": [{k: g[k] for k in ("scenario", "steps_sampled", "exact_le_ga_violations", "gap_median",
                                          "gap_p95", "gap_max", "global_checked", "global_violations", "ga_ms",
                                          "exact_ms")} for g in gap],
               "paired": data["paired"]}
    return {"summary": summary, "markdown": reports["ecm.md"], "note": note, "computed": computed,
            "reused": reused, "out": str(out_dir)}
