"""`airsurv-opt ecm run ...`, `airsurv-opt bench ecm` and `airsurv-opt bench ecm-global` (thesis Chapter 4).

The family registry (``airsurv_opt.families``) adds the group ``app`` and the commands of ``BENCHES``.
"""

from __future__ import annotations

from pathlib import Path

import typer

from airsurv_opt.cli_common import (
    EXECUTOR_OPTION,
    SCHEDULER_OPTION,
    WORKERS_OPTION,
    clean_errors,
    json_stdout,
    run_monte_carlo,
)

app = typer.Typer(no_args_is_help=True, help="Chapter 4: joint path planning and radar active/passive scheduling.")


@app.callback()
def _group() -> None:
    """Chapter 4: joint path planning and radar active/passive scheduling against jammers."""


@app.command("run")
@clean_errors
def run(
    scenario: str = typer.Argument(..., help="4.6.1 or 4.6.2"),
    method: str = typer.Option("jppaps-ga", "--method", help="jppaps-ga | jppaps-exact | ppa1p1 | ppa4p1 | ppa9p1"),
    runs: int = typer.Option(1, "--runs", min=1, help="Monte Carlo runs (seeds seed..seed+runs-1)."),
    seed: int = typer.Option(0, "--seed"),
    steps: int = typer.Option(None, "--steps", help="Shorter mission (default: the scenario's length)."),
    executor: str = EXECUTOR_OPTION,
    scheduler: str = SCHEDULER_OPTION,
    workers: int = WORKERS_OPTION,
    out: Path = typer.Option(None, "--out", help="JSON-lines file of the runs (resumable)."),
    plot: Path = typer.Option(None, "--plot", help="Write Figs. 4.2/4.3-like plots of the first run here (PNG)."),
    as_json: bool = typer.Option(False, "--json", help="Print one Result JSON (metrics in solution/stats)."),
) -> None:
    """Closed-loop Monte Carlo of SCENARIO with one decision method; prints the Tables 4.1–4.2 metrics."""
    import time

    from airsurv_opt.errors import ParameterError
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.montecarlo import ecm as mc
    from airsurv_opt.result import Result, Status

    if method not in mc.METHODS:
        raise ParameterError(f"--method must be one of {', '.join(mc.METHODS)}, got {method!r}")
    sc = open_ecm(scenario, steps)
    with json_stdout(as_json) as emit:
        t0 = time.perf_counter()
        res, errors = run_monte_carlo(mc.tasks(scenario, method, runs, seed, steps), mc.run_task, out=out,
                                      executor=executor, scheduler=scheduler, workers=workers, progress=not as_json)
        agg = mc.aggregate(res)
        if plot:
            from airsurv_opt.missions.ecm_plots import plot_run

            one = mc.run_task({"key": "plot", "scenario": scenario, "method": method, "seed": seed, "steps": steps,
                               "record": True})
            plot_run(one, sc, plot)
        r = Result(problem="ecm", instance=sc.name, method=method, status=Status.FEASIBLE if not errors else
                   Status.ERROR, objective=None, time_s=time.perf_counter() - t0, solver=method, seed=seed,
                   sense="min", solution=agg, stats={"runs": len(res), "errors": len(errors),
                                                     "error_steps": agg["error_steps"],
                                                     "decision_ms_mean": agg["decision_ms_mean"]},
                   message="; ".join(errors[:3]))
        if as_json:
            emit(r.to_json())
            return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"ecm {scenario} {method}: {len(res)} runs ({len(errors)} errors)")
    for c in ("target", "RMSE corrupted m [95% CI]", "RMSE not corrupted m [95% CI]", "track loss % [95% CI]"):
        t.add_column(c)
    for q, m in enumerate(agg["targets"]):
        f = lambda v, ci: "–" if v is None else f"{v:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]"
        t.add_row(str(q + 1), f(m["rmse_corrupted_m"], m["rmse_corrupted_ci95"]),
                  f(m["rmse_not_corrupted_m"], m["rmse_not_corrupted_ci95"]),
                  f(m["track_loss_pct"], m["track_loss_ci95"]))
    Console().print(t)
    Console().print(f"passive mode {agg['passive_pct']:.1f} %, mean decision {agg['decision_ms_mean']:.1f} ms, "
                    f"{agg['error_steps']} decisions rejected by the evaluator")


@clean_errors
def bench(
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out", help="Folder for ecm.md / ecm.json / *.jsonl."),
    runs: int = typer.Option(20, "--runs", min=0, help="Monte Carlo runs per method on 4.6.1 (thesis: 200)."),
    runs_462: int = typer.Option(None, "--runs-462", min=0, help="Runs per method on 4.6.2 (default: --runs)."),
    exact_runs: int = typer.Option(None, "--exact-runs", min=0, help="Runs of jppaps-exact (default: min(--runs, 20))."),
    steps_462: int = typer.Option(105, "--steps-462", min=1,
                                  help="4.6.2 mission length (chosen: both targets turn back past the UAVs, out of "
                                       "their one-face arrays, and their tracks are deleted at ~113 s)."),
    scenarios: str = typer.Option("4.6.1,4.6.2", "--scenarios"),
    methods: str = typer.Option("ppa1p1,ppa4p1,ppa9p1,jppaps-ga,jppaps-exact", "--methods"),
    exact_scenarios: str = typer.Option("4.6.1", "--exact-scenarios", help="Scenarios on which jppaps-exact is run."),
    gap_seeds: int = typer.Option(2, "--gap-seeds", min=0, help="GA missions of the per-step gap study."),
    gap_every: int = typer.Option(5, "--gap-every", min=1),
    executor: str = EXECUTOR_OPTION,
    scheduler: str = SCHEDULER_OPTION,
    workers: int = WORKERS_OPTION,
) -> None:
    """GA vs exact per step, decision speed, and Tables 4.1–4.2 next to the thesis's."""
    from rich.console import Console

    from airsurv_opt.benchmarks import ecm

    scs = [s for s in scenarios.split(",") if s]
    mc_rows = []
    for s in scs:
        for m in [m for m in methods.split(",") if m]:
            if m == "jppaps-exact" and s not in exact_scenarios.split(","):
                continue
            n = runs if s != "4.6.2" or runs_462 is None else runs_462
            if m == "jppaps-exact":
                n = min(n, 20) if exact_runs is None else exact_runs
            if n:
                mc_rows.append(ecm.monte_carlo(s, m, n, out_dir, executor="dask" if scheduler else executor,
                                               scheduler=scheduler, workers=workers,
                                               steps=steps_462 if s == "4.6.2" else None))
    ecm.write(out_dir, [], mc_rows)  # Monte Carlo first (resumable), then the per-step gap study
    gap = [ecm.gap_study(s, list(range(gap_seeds)), every=gap_every, steps=steps_462 if s == "4.6.2" else None)
           for s in scs] if gap_seeds else []
    ecm.write(out_dir, gap, mc_rows)
    Console().print((Path(out_dir) / "ecm.md").read_text())


@clean_errors
def bench_global(
    scenario: str = typer.Option("4.6.1", "--scenario", help="4.6.1 or 4.6.2"),
    steps: int = typer.Option(12, "--steps", min=1, help="Sampled steps of GA-flown missions."),
    time_limit: float = typer.Option(90.0, "--time-limit", min=1.0, help="SCIP time per step (s), over both patterns."),
    node_limit: int = typer.Option(None, "--node-limit", min=1,
                                   help="SCIP branch-and-bound nodes per cut round (also bounds the work)."),
    seed: int = typer.Option(0, "--seed", help="Mission seed the steps are sampled from."),
    every: int = typer.Option(5, "--every", min=1, help="Sample every N-th step."),
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out"),
    name: str = typer.Option("ecm_global", "--name", help="File stem of the .md / .json."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Global check of the exact RHC: SCIP's certified lower bound of sampled steps (4.30)."""
    import json

    from airsurv_opt.benchmarks.ecm_global import global_check

    with json_stdout(as_json) as emit:
        res = global_check(scenario, steps, time_limit, seeds=(seed,), every=every, out_dir=out_dir, name=name,
                           progress=not as_json, node_limit=node_limit)
    if as_json:
        emit(json.dumps(res.get("summary", res), default=str))
    else:
        typer.echo((out_dir / f"{name}.md").read_text())


BENCHES = {"ecm": bench, "ecm-global": bench_global}
