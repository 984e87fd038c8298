"""`airsurv-opt placement ...` commands and `airsurv-opt bench placement` (wired by cli.py from the family registry)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from airsurv_opt.cli_common import (
    EXECUTOR_OPTION,
    WORKERS_OPTION,
    clean_errors,
    click_context,
    command_group,
    console,
    json_stdout,
    print_bench_report,
    work_path,
)
from airsurv_opt.errors import ParameterError

app = command_group("Optimal 3D sensor placement (thesis §3.3, §3.6).")

#: the options of `placement solve` that build the instance (not allowed together with INSTANCE)
_INSTANCE_FLAGS = ("sensors", "mode", "h_min", "h_max", "d_target", "d_target_min", "d_ss_min", "d_ss_max",
                   "sigma_deg", "gamma_deg", "eta_m", "equal_altitude")


def _instance(sensors, mode, h_min, h_max, d_target, d_target_min, d_ss_min, d_ss_max, sigma_deg, gamma_deg, eta_m,
              equal_altitude):
    """The instance of the command-line flags, each flag checked with its own one-line message."""
    from airsurv_opt import params
    from airsurv_opt.instances.placement import make_placement_instance

    params.integer(sensors, "sensors", minimum=1, maximum=12)
    params.choice(mode, "mode", ("passive", "active"))
    if sensors == 1 and mode == "passive":
        raise ParameterError("sensors: one passive (AOA, bearing-only) sensor cannot localise a 3D target: its FIM "
                             "has rank 2 (no range information); use --sensors 2 or more, or --mode active "
                             "with --eta-m")
    params.number(h_min, "h_min")
    params.number(h_max, "h_max")
    if h_min > h_max:
        raise ParameterError(f"h_min: must be <= --h-max ({h_max:g} m), got {h_min:g}")
    if (d_target is None) == (d_target_min is None):
        raise ParameterError("d_target: give exactly one of --d-target (fixed distance) and --d-target-min")
    if d_target is not None:
        params.number(d_target, "d_target", minimum=0.0, strict_minimum=True)
    if d_target_min is not None:
        params.number(d_target_min, "d_target_min", minimum=0.0, strict_minimum=True)
    params.number(d_ss_min, "d_ss_min", minimum=0.0)
    if d_ss_max is not None:
        params.number(d_ss_max, "d_ss_max", minimum=0.0, strict_minimum=True)
        if d_ss_max < d_ss_min:
            raise ParameterError(f"d_ss_max: must be >= --d-ss-min ({d_ss_min:g} m), got {d_ss_max:g}")
    params.number(sigma_deg, "sigma_deg", minimum=0.0, strict_minimum=True)
    params.number(gamma_deg, "gamma_deg", minimum=0.0, strict_minimum=True)
    if mode == "active" and eta_m is None:
        raise ParameterError("eta_m: active sensors need --eta-m (range noise std, m)")
    if mode == "passive" and eta_m is not None:
        raise ParameterError("eta_m: only active sensors have a range noise (use --mode active)")
    if eta_m is not None:
        params.number(eta_m, "eta_m", minimum=0.0, strict_minimum=True)
    fields = dict(
        name=f"cli-{sensors}{mode[0]}", n_sensors=sensors, mode=mode, sigma_deg=sigma_deg, gamma_deg=gamma_deg,
        h_min=h_min, h_max=h_max, d_ss_min=d_ss_min, d_ss_max=d_ss_max, equal_altitude=equal_altitude,
    )
    if eta_m is not None:
        fields["eta"] = eta_m
    if d_target is not None:
        fields["d_target"] = d_target
    else:
        fields["d_target_min"] = d_target_min
    return make_placement_instance(source="command line", **fields)


def _given_flags() -> list[str]:
    """The instance flags given on the command line (not left at their defaults)."""
    ctx = click_context()
    if ctx is None:
        return []
    given = []
    for param in ctx.command.params:
        if param.name in _INSTANCE_FLAGS:
            source = ctx.get_parameter_source(param.name)
            if source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP"):
                given.append(param.opts[0])
    return given


@app.command("solve")
@clean_errors
def solve(
    instance: Optional[str] = typer.Argument(
        None, metavar="INSTANCE",
        help="Embedded instance (placement/ex1 or ex1; see 'placement list') or a JSON file of placement fields; "
             "without it the instance is built from the flags below."),
    sensors: int = typer.Option(2, "--sensors", help="Number of sensors N (1..12; one sensor only in active mode)."),
    mode: str = typer.Option("passive", "--mode", help="passive (AOA, (3.5)) | active (range+AOA, (3.11))."),
    h_min: float = typer.Option(0.0, "--h-min", help="Minimum altitude (m), (3.15)."),
    h_max: float = typer.Option(95.0, "--h-max", help="Maximum altitude (m), (3.15); >= --h-min."),
    d_target: Optional[float] = typer.Option(None, "--d-target", help="Fixed sensor-to-target distance (m, > 0)."),
    d_target_min: Optional[float] = typer.Option(None, "--d-target-min",
                                                 help="Minimum sensor-to-target distance (m, > 0), (3.17)."),
    d_ss_min: float = typer.Option(0.0, "--d-ss-min", help="Minimum sensor-to-sensor distance (m, >= 0), (3.18)."),
    d_ss_max: Optional[float] = typer.Option(None, "--d-ss-max",
                                             help="Maximum sensor-to-sensor distance (m, > 0), (3.19)."),
    sigma_deg: float = typer.Option(1.0, "--sigma-deg", help="Azimuth noise std (degrees, > 0)."),
    gamma_deg: float = typer.Option(1.0, "--gamma-deg", help="Elevation noise std (degrees, > 0)."),
    eta_m: Optional[float] = typer.Option(None, "--eta-m", help="Range noise std (m, > 0), active mode."),
    equal_altitude: bool = typer.Option(False, "--equal-altitude", help="All sensors at one altitude, (3.16)."),
    use_global: bool = typer.Option(False, "--global", help="Certified global optimum (interval branch-and-bound; "
                                                            "with --d-target or --d-target-min)."),
    time_limit: float = typer.Option(60.0, "--time-limit", help="Seconds (finite, > 0)."),
    gap: float = typer.Option(1e-4, "--gap", help="Relative gap in (0, 1] at which --global stops."),
    starts: Optional[int] = typer.Option(None, "--starts",
                                         help="IPOPT multistart starts, >= 1 (default 8 for N<=2, 24 otherwise)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the multistart (>= 0)."),
    convex: bool = typer.Option(False, "--convex-bound", help="Also compute the cvxpy lower bound (fixed distance only)."),
    instance_option: Optional[str] = typer.Option(None, "--instance", hidden=True,
                                                  help="Deprecated: give INSTANCE as the argument."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Optimal placement of N sensors around a target at the origin (min tr(FIM^-1), (3.14))."""
    from airsurv_opt import params

    params.time_limit(time_limit)
    params.number(gap, "gap", minimum=0.0, strict_minimum=True, maximum=1.0)
    if starts is not None:
        params.integer(starts, "starts", minimum=1)
    params.seed(seed)
    if instance is not None and instance_option is not None:
        raise ParameterError("instance: give INSTANCE once (--instance is the deprecated spelling of the argument)")
    spec = instance if instance is not None else instance_option
    if spec is not None:
        from airsurv_opt.instances.library import open_instance

        flags = _given_flags()
        if flags:
            raise ParameterError(f"INSTANCE {spec} fixes the instance: leave out {', '.join(flags)} (or give the "
                                 "flags without INSTANCE)")
        inst = open_instance("placement", spec)
    else:
        inst = _instance(sensors, mode, h_min, h_max, d_target, d_target_min, d_ss_min, d_ss_max, sigma_deg,
                         gamma_deg, eta_m, equal_altitude)

    from airsurv_opt.solve.placement_solve import solve_placement

    status = not as_json and sys.stderr.isatty()
    if status:
        what = "certified global solve (interval branch-and-bound)" if use_global else "IPOPT multistart"
        print(f"placement {inst.name}: {what}, up to {time_limit:g} s ...", end="", file=sys.stderr, flush=True)
    with json_stdout(as_json) as emit:
        try:
            res = solve_placement(inst, "global" if use_global else "local", time_limit=time_limit, seed=seed,
                                  n_starts=starts, gap=gap, convex=convex)
        finally:
            if status:
                print("\r\033[K", end="", file=sys.stderr, flush=True)
        if as_json:
            emit(res.to_json())
    if not as_json:
        from rich.table import Table

        out = console()
        t = Table(title=inst.name)
        for c in ("method", "status", "tr(FIM^-1)", "bound", "gap", "time s"):
            t.add_column(c)
        t.add_row(res.method, res.status.value, f"{res.objective:.6g}" if res.objective is not None else "-",
                  f"{res.bound:.6g}" if res.bound is not None else "-", f"{res.gap:.2e}" if res.gap is not None else "-",
                  f"{res.time_s:.2f}")
        out.print(t)
        if res.solution:
            def z(v: float) -> float:  # no "-0.000" for a coordinate that prints as zero
                return 0.0 if abs(v) < 5e-4 else v

            for i, (q, az, el) in enumerate(zip(res.solution["positions"], res.solution["azimuth_deg"],
                                                res.solution["elevation_deg"])):
                dist = res.evaluation["target_distances"][i]
                p, az, el = [z(v) for v in q], z(az), z(el)
                out.print(f"sensor {i + 1}: [{p[0]:9.3f} {p[1]:9.3f} {p[2]:8.3f}] m  az {az:8.3f}°  el {el:7.3f}°  "
                          f"d {dist:8.3f} m", soft_wrap=True)
            daz = res.evaluation["azimuth_diff_deg"]
            if len(daz) == 2:
                out.print(f"|θ1-θ2| = {daz[0][1]:.3f}°   |φ1-φ2| = {res.evaluation['elevation_diff_deg'][0][1]:.3f}°")
        if "convex_bound" in res.stats:
            out.print(f"convex (cvxpy) lower bound: {res.stats['convex_bound']['bound']:.6g}")
        if res.message:
            out.print(res.message, soft_wrap=True, markup=False)
    raise typer.Exit(1 if res.status.value == "error" else 0)


@app.command("list")
@clean_errors
def list_examples(as_json: bool = typer.Option(False, "--json", help="Print the names as a JSON list.")) -> None:
    """Embedded thesis examples (placement/ex1 ... ex11, track3)."""
    import json

    from airsurv_opt.instances.library import family_names, load

    names = family_names("placement")
    if as_json:
        print(json.dumps(names))
        return
    out = console()
    for name in names:
        out.print(f"{name:22s} {load(name).description}", soft_wrap=True, markup=False, highlight=False)


@app.command("sweep")
@clean_errors
def sweep(
    examples: Optional[list[str]] = typer.Argument(None, help="Examples (default: all with sweeps), e.g. ex1 ex3 "
                                                              "(the placement/ prefix is optional)."),
    out_dir: Optional[Path] = typer.Option(None, "--out", help="Folder for the PNGs "
                                                               "(default: airsurv-runs/placement_figures)."),
    step: float = typer.Option(5.0, "--step", help="Altitude step of the sweep (m, in (0, 95]); the thesis uses 5 m."),
) -> None:
    """Redraw the thesis's sweep figures (Figs. 3.5–3.10, 3.13–3.18, 3.20, 3.21) as PNGs."""
    from airsurv_opt.solve.placement_sweep import run_sweeps

    out = console()
    for f in run_sweeps(examples or None, work_path("placement_figures") if out_dir is None else out_dir, step=step):
        out.print(f, soft_wrap=True, markup=False, highlight=False)


@app.command("track")
@clean_errors
def track(
    example: str = typer.Argument(..., metavar="INSTANCE",
                                  help="An instance with start positions: ex4 | ex5 | ex9 | track3 (the §3.6.6 "
                                       "three-sensor case; the placement/ prefix is optional) or a JSON file of "
                                       "placement fields with initial_positions."),
    runs: int = typer.Option(100, "--runs", help="Monte Carlo runs (>= 1)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the Monte Carlo (>= 0); run r draws from (seed, r)."),
    steps: int = typer.Option(60, "--steps", help="Time steps of dt seconds (>= 1)."),
    dt: float = typer.Option(1.0, "--dt", help="Time step (s, > 0); sensors move at most V·dt per step."),
    speed: float = typer.Option(4.0, "--speed", help="Sensor speed V (m/s, > 0)."),
    executor: str = EXECUTOR_OPTION,
    workers: Optional[int] = WORKERS_OPTION,
    out_dir: Optional[Path] = typer.Option(None, "--out", help="Folder for the runs (JSON lines, resumable) and the "
                                                               "PNGs (default: airsurv-runs/placement_tracking)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Trajectories at speed V toward the optimum with MMSE estimates, Monte Carlo through the runner."""
    import json

    from airsurv_opt.missions.placement_tracking import run_tracking

    with json_stdout(as_json) as emit:
        summary = run_tracking(example, runs=runs, seed=seed, steps=steps, dt=dt, speed=speed, executor=executor,
                               workers=workers, out_dir=work_path("placement_tracking") if out_dir is None else out_dir,
                               progress=not as_json)
    if as_json:
        emit(json.dumps(summary))
    else:
        out = console()
        for k in ("example", "runs", "final_positions_mean", "final_altitudes", "final_azimuth_diff_deg",
                  "per_run_final_azimuth_diff_deg_median", "per_run_final_altitudes_median", "final_mse_m2",
                  "static_optimum_objective", "final_objective", "figures"):
            out.print(f"{k}: {summary.get(k)}", soft_wrap=True, markup=False, highlight=False)


@clean_errors
def bench(
    out_dir: Optional[Path] = typer.Option(None, "--out", help="Folder for placement.md / .json / .jsonl "
                                                               "(default: airsurv-runs/bench)."),
    time_limit: float = typer.Option(60.0, "--time-limit",
                                     help="Global solver limit per two-sensor configuration (s, > 0)."),
    time_limit_3: float = typer.Option(600.0, "--time-limit-3",
                                       help="Global solver limit per configuration of three or four sensors (s, > 0)."),
    quick: bool = typer.Option(False, "--quick", help="Only the configurations stated in the text (no full sweeps)."),
    as_json: bool = typer.Option(False, "--json", help="Print only the summary as JSON."),
) -> None:
    """Every §3.6 example next to the thesis's stated values; local, global (gap) and convex bound."""

    from airsurv_opt import params

    params.output_dir(out_dir, "out_dir")  # checked before importing the benchmark
    from airsurv_opt.benchmarks.placement import run_placement_bench

    with json_stdout(as_json) as emit:
        res = run_placement_bench(work_path("bench") if out_dir is None else out_dir, time_limit=time_limit,
                                  time_limit_3=time_limit_3, quick=quick, progress=not as_json)
    print_bench_report(res, as_json, emit)


BENCHES = {"placement": bench}
