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
    command_group,
    console,
    json_stdout,
    print_bench_report,
    print_family_list,
    run_monte_carlo,
    work_path,
)

app = command_group("Chapter 4: joint path planning and radar active/passive scheduling.")


@app.callback()
def _group() -> None:
    """Chapter 4: joint path planning and radar active/passive scheduling against jammers."""


@app.command("list")
@clean_errors
def list_scenarios(as_json: bool = typer.Option(False, "--json", help="Print the names as a JSON list.")) -> None:
    """Embedded §4.6 scenarios."""
    print_family_list("ecm", as_json)


@app.command("run")
@clean_errors
def run(
    scenario: str = typer.Argument(..., metavar="INSTANCE",
                                   help="Scenario: 4.6.1 | 4.6.2 (the ecm/ prefix is optional; see 'ecm list') | a "
                                        "JSON file of ECM instance fields."),
    method: str = typer.Option("jppaps-ga", "--method", help="jppaps-ga | jppaps-exact | ppa1p1 | ppa4p1 | ppa9p1"),
    runs: int = typer.Option(1, "--runs", min=1, help="Monte Carlo runs (seeds seed..seed+runs-1)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the first run (>= 0); run i uses seed + i."),
    steps: int = typer.Option(None, "--steps", help="Shorter mission: its first STEPS steps (default: the "
                                                    "scenario's length)."),
    executor: str = EXECUTOR_OPTION,
    scheduler: str = SCHEDULER_OPTION,
    workers: int = WORKERS_OPTION,
    out: Path = typer.Option(None, "--out", help="JSON-lines file of the runs (resumable)."),
    plot: Path = typer.Option(None, "--plot", help="Folder: write Figs. 4.2/4.3-like plots of the first run there "
                                                   "(PNG)."),
    as_json: bool = typer.Option(False, "--json", help="Print one Result JSON (metrics in solution/stats)."),
) -> None:
    """Closed-loop Monte Carlo of INSTANCE with one decision method; prints the Tables 4.1–4.2 metrics."""
    import time

    from airsurv_opt import params
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.montecarlo import ecm as mc
    from airsurv_opt.montecarlo import runner_options

    params.choice(method, "method", mc.METHODS)
    params.integer(runs, "runs", minimum=1)
    params.seed(seed)
    if steps is not None:
        params.integer(steps, "steps", minimum=1)
    runner_options(executor, workers, scheduler)
    params.output_file(out, "out")
    params.output_dir(plot, "plot")
    task_list = mc.tasks(scenario, method, runs, seed, steps)
    sc = open_ecm(scenario, steps)
    from airsurv_opt.result import Result, Status

    with json_stdout(as_json) as emit:
        t0 = time.perf_counter()
        res, errors = run_monte_carlo(task_list, mc.run_task, out=out, executor=executor, scheduler=scheduler,
                                      workers=workers, progress=not as_json)
        agg = mc.aggregate(res)
        if plot:
            from airsurv_opt.missions.ecm_plots import plot_run

            one = mc.run_task({"key": "plot", "scenario": scenario, "method": method, "seed": seed, "steps": steps,
                               "record": True})
            plot_run(one, sc, plot)
        notes = list(errors[:3])
        if agg["error_steps"]:
            notes.append(f"{agg['error_steps']} decisions rejected by the evaluator")
        objective = mc.objective(agg)
        if objective is None:
            notes.append("no target was tracked on a step without corruption: no objective")
        evaluation = {"evaluator": "airsurv_opt.evaluation.ecm.evaluate (every decision re-scored by the mission, "
                                   "missions.ecm_tracking.verified_step)",
                      "runs": len(res), "failed_runs": len(errors), "error_steps": agg["error_steps"],
                      "verified": not errors and not agg["error_steps"], "passive_pct": agg["passive_pct"],
                      "targets": agg["targets"]}
        r = Result(problem="ecm", instance=sc.name, method=method,
                   status=Status.FEASIBLE if not errors and not agg["error_steps"] else Status.ERROR,
                   objective=objective, time_s=time.perf_counter() - t0, solver=method, seed=seed, sense="min",
                   solution=agg, evaluation=evaluation,
                   stats={"runs": len(res), "errors": len(errors), "error_steps": agg["error_steps"],
                          "decision_ms_mean": agg["decision_ms_mean"], "objective": mc.OBJECTIVE},
                   message="; ".join(notes))
        if as_json:
            emit(r.to_json())
            return
    from rich.table import Table

    def f(v, ci):
        return "–" if v is None else f"{v:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]"

    t = Table(title=f"ecm {sc.name} {method}: {len(res)} runs ({len(errors)} errors)")
    for c in ("target", "RMSE corrupted m [95% CI]", "RMSE not corrupted m [95% CI]", "track loss % [95% CI]"):
        t.add_column(c)
    for q, m in enumerate(agg["targets"]):
        t.add_row(str(q + 1), f(m["rmse_corrupted_m"], m["rmse_corrupted_ci95"]),
                  f(m["rmse_not_corrupted_m"], m["rmse_not_corrupted_ci95"]),
                  f(m["track_loss_pct"], m["track_loss_ci95"]))
    out_console = console()
    out_console.print(t)
    out_console.print(f"passive mode {agg['passive_pct']:.1f} %, mean decision {agg['decision_ms_mean']:.1f} ms, "
                      f"{agg['error_steps']} decisions rejected by the evaluator", soft_wrap=True)
    if notes:
        out_console.print("; ".join(notes), soft_wrap=True, markup=False)


@clean_errors
def bench(
    out_dir: Path = typer.Option(None, "--out", help="Folder for ecm.md / ecm.json / *.jsonl "
                                                     "(default: airsurv-runs/bench)."),
    runs: int = typer.Option(20, "--runs", min=0, help="Monte Carlo runs per method on 4.6.1 (thesis: 200)."),
    runs_462: int = typer.Option(None, "--runs-462", min=0, help="Runs per method on 4.6.2 (default: --runs)."),
    exact_runs: int = typer.Option(None, "--exact-runs", min=0, help="Runs of jppaps-exact (default: min(--runs, 20))."),
    steps_462: int = typer.Option(105, "--steps-462", min=1,
                                  help="4.6.2 mission length (chosen: both targets turn back past the UAVs, out of "
                                       "their one-face arrays, and their tracks are deleted at ~113 s)."),
    scenarios: str = typer.Option("4.6.1,4.6.2", "--scenarios", help="Comma-separated ECM scenarios."),
    methods: str = typer.Option("ppa1p1,ppa4p1,ppa9p1,jppaps-ga,jppaps-exact", "--methods",
                                help="Comma-separated methods: ppa1p1, ppa4p1, ppa9p1, jppaps-ga, jppaps-exact."),
    exact_scenarios: str = typer.Option("4.6.1", "--exact-scenarios", help="Scenarios on which jppaps-exact is run."),
    gap_seeds: int = typer.Option(2, "--gap-seeds", min=0, help="GA missions of the per-step gap study."),
    gap_every: int = typer.Option(5, "--gap-every", min=1, help="Solve exactly every n-th step of those missions."),
    executor: str = EXECUTOR_OPTION,
    scheduler: str = SCHEDULER_OPTION,
    workers: int = WORKERS_OPTION,
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """GA vs exact per step, decision speed, and Tables 4.1–4.2 next to the thesis's."""

    from airsurv_opt import params

    params.output_dir(out_dir, "out_dir")  # checked before importing the benchmark
    from airsurv_opt.benchmarks import ecm

    with json_stdout(as_json) as emit:
        res = ecm.run(work_path("bench") if out_dir is None else out_dir, runs=runs, runs_462=runs_462,
                      exact_runs=exact_runs, steps_462=steps_462, scenarios=[s for s in scenarios.split(",") if s],
                      methods=[m for m in methods.split(",") if m],
                      exact_scenarios=[s for s in exact_scenarios.split(",") if s], gap_seeds=gap_seeds,
                      gap_every=gap_every, executor=executor, scheduler=scheduler, workers=workers,
                      progress=not as_json)
    print_bench_report(res, as_json, emit)


@clean_errors
def bench_global(
    scenario: str = typer.Option("4.6.1", "--scenario", help="4.6.1 | 4.6.2 | a JSON file of ECM instance fields."),
    steps: int = typer.Option(12, "--steps", min=1, help="Sampled steps of GA-flown missions (shared evenly by "
                                                         "the seeds)."),
    time_limit: float = typer.Option(90.0, "--time-limit", min=1.0,
                                     help="Time of the bound per step (s), over both mode patterns."),
    node_limit: int = typer.Option(None, "--node-limit", min=1,
                                   help="Work limit per pattern: boxes of the branch-and-bound (bnb; default 20000), "
                                        "SCIP nodes per cut round (scip)."),
    bound: str = typer.Option("bnb", "--bound", help="bnb (branch-and-bound on the path controls, "
                                                      "solve/ecm_bnb.py) | scip (solve/ecm_scip.py)."),
    seed: int = typer.Option(None, "--seed", help="One mission seed (>= 0) the steps are sampled from; "
                                                  "same as --seeds N."),
    seeds: str = typer.Option("0", "--seeds", help="Comma-separated mission seeds (>= 0) the steps are sampled from."),
    every: int = typer.Option(5, "--every", min=1, help="Sample every N-th step."),
    out_dir: Path = typer.Option(None, "--out", help="Folder for the .md / .json (default: airsurv-runs/bench)."),
    name: str = typer.Option("ecm_global", "--name", help="File stem of the .md / .json."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Global check of the exact RHC: a certified lower bound of (4.30) on sampled steps, next to its value."""
    import json

    from airsurv_opt import params

    params.output_dir(out_dir, "out_dir")  # checked before importing the benchmark
    params.choice(bound, "bound", ("bnb", "scip"))
    mission_seeds = (params.seed(seed),) if seed is not None else params.number_list(seeds, "seeds", int, 0)
    from airsurv_opt.benchmarks.ecm_global import global_check

    out_dir = work_path("bench") if out_dir is None else out_dir
    with json_stdout(as_json) as emit:
        res = global_check(scenario, steps, time_limit, seeds=mission_seeds, every=every, out_dir=out_dir, name=name,
                           progress=not as_json, node_limit=node_limit, bound=bound)
    if as_json:
        emit(json.dumps(res.get("summary", res), default=str))
    else:
        console().print((Path(out_dir) / f"{name}.md").read_text(), soft_wrap=True, markup=False, highlight=False)


@clean_errors
def bench_sensitivity(
    out_dir: Path = typer.Option(None, "--out", help="Folder for ecm_sensitivity.md / .json / *.jsonl "
                                                     "(default: airsurv-runs/bench)."),
    runs: int = typer.Option(8, "--runs", min=1, help="Monte Carlo runs per method and setting (paired seeds)."),
    baseline_runs: int = typer.Option(None, "--baseline-runs", min=1, help="Runs of the baselines (default: --runs)."),
    only: str = typer.Option(None, "--only", help="Comma-separated setting keys, e.g. 4.6.1/default,4.6.1/decay-0.9."),
    objective_seeds: int = typer.Option(2, "--objective-seeds", min=0, help="Missions of the objective study."),
    objective_every: int = typer.Option(5, "--objective-every", min=1, help="Sample every n-th step there."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Sensitivity of the Chapter 4 gap to the values the thesis leaves open (passive share, RMSE, ordering)."""
    import sys

    from airsurv_opt import params

    params.output_dir(out_dir, "out_dir")  # checked before importing the benchmark
    from airsurv_opt.benchmarks import ecm_sensitivity

    with json_stdout(as_json) as emit:
        res = ecm_sensitivity.run(work_path("bench") if out_dir is None else out_dir, runs=runs,
                                  baseline_runs=baseline_runs,
                                  only=None if only is None else [k for k in only.split(",") if k],
                                  objective_seeds=objective_seeds, objective_every=objective_every,
                                  progress=not as_json,
                                  command="airsurv-opt bench ecm-sensitivity " + " ".join(sys.argv[3:]))
    print_bench_report(res, as_json, emit)


BENCHES = {"ecm": bench, "ecm-global": bench_global, "ecm-sensitivity": bench_sensitivity}
