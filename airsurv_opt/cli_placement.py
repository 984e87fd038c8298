"""`airsurv-opt placement ...` commands and `airsurv-opt bench placement` (wired by cli.py from the family registry)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from airsurv_opt.cli_common import EXECUTOR_OPTION, WORKERS_OPTION, clean_errors, json_stdout
from airsurv_opt.errors import ParameterError

app = typer.Typer(no_args_is_help=True, help="Optimal 3D sensor placement (thesis §3.3, §3.6).")


def _instance(sensors, mode, h_min, h_max, d_target, d_target_min, d_ss_min, d_ss_max, sigma_deg, gamma_deg, eta_m, equal_altitude):
    from airsurv_opt.instances.placement import make_placement_instance

    if mode not in ("passive", "active"):
        raise ParameterError(f"mode: '{mode}' is not passive or active")
    if (d_target is None) == (d_target_min is None):
        raise ParameterError("give exactly one of --d-target and --d-target-min")
    if mode == "active" and eta_m is None:
        raise ParameterError("eta-m: active sensors need --eta-m (range noise std, m)")
    if mode == "passive" and eta_m is not None:
        raise ParameterError("eta-m: only active sensors have a range noise (use --mode active)")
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


@app.command("solve")
@clean_errors
def solve(
    sensors: int = typer.Option(2, "--sensors", help="Number of sensors N."),
    mode: str = typer.Option("passive", "--mode", help="passive (AOA, (3.5)) | active (range+AOA, (3.11))."),
    h_min: float = typer.Option(0.0, "--h-min", help="Minimum altitude (m), (3.15)."),
    h_max: float = typer.Option(95.0, "--h-max", help="Maximum altitude (m), (3.15)."),
    d_target: Optional[float] = typer.Option(None, "--d-target", help="Fixed sensor-to-target distance (m)."),
    d_target_min: Optional[float] = typer.Option(None, "--d-target-min", help="Minimum sensor-to-target distance (m), (3.17)."),
    d_ss_min: float = typer.Option(0.0, "--d-ss-min", help="Minimum sensor-to-sensor distance (m), (3.18)."),
    d_ss_max: Optional[float] = typer.Option(None, "--d-ss-max", help="Maximum sensor-to-sensor distance (m), (3.19)."),
    sigma_deg: float = typer.Option(1.0, "--sigma-deg", help="Azimuth noise std (degrees)."),
    gamma_deg: float = typer.Option(1.0, "--gamma-deg", help="Elevation noise std (degrees)."),
    eta_m: Optional[float] = typer.Option(None, "--eta-m", help="Range noise std (m), active mode."),
    equal_altitude: bool = typer.Option(False, "--equal-altitude", help="All sensors at one altitude, (3.16)."),
    use_global: bool = typer.Option(False, "--global", help="Certified global optimum (interval branch-and-bound; with --d-target or --d-target-min)."),
    time_limit: float = typer.Option(60.0, "--time-limit", help="Seconds."),
    gap: float = typer.Option(1e-4, "--gap", help="Relative gap at which --global stops."),
    starts: Optional[int] = typer.Option(None, "--starts", help="IPOPT multistart starts (default 8 for N<=2, 24 otherwise)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the multistart."),
    convex: bool = typer.Option(False, "--convex-bound", help="Also compute the cvxpy lower bound (fixed distance only)."),
    instance: Optional[str] = typer.Option(None, "--instance", help="Embedded instance instead of the flags, e.g. placement/ex1."),
    as_json: bool = typer.Option(False, "--json", help="Print only the Result as JSON."),
) -> None:
    """Optimal placement of N sensors around a target at the origin (min tr(FIM^-1), (3.14))."""
    from rich.console import Console
    from rich.table import Table

    from airsurv_opt.solve.placement_solve import solve_placement

    if sensors < 1:
        raise ParameterError(f"sensors: must be >= 1, got {sensors}")
    if instance is not None:
        from airsurv_opt.instances.library import load

        inst = load(instance if "/" in instance else f"placement/{instance}")
    else:
        inst = _instance(sensors, mode, h_min, h_max, d_target, d_target_min, d_ss_min, d_ss_max, sigma_deg, gamma_deg, eta_m, equal_altitude)
    with json_stdout(as_json) as emit:
        res = solve_placement(inst, "global" if use_global else "local", time_limit=time_limit, seed=seed, n_starts=starts, gap=gap, convex=convex)
        if as_json:
            emit(res.to_json())
    if not as_json:
        out = Console()
        t = Table(title=inst.name)
        for c in ("method", "status", "tr(FIM^-1)", "bound", "gap", "time s"):
            t.add_column(c)
        t.add_row(res.method, res.status.value, f"{res.objective:.6g}" if res.objective is not None else "-",
                  f"{res.bound:.6g}" if res.bound is not None else "-", f"{res.gap:.2e}" if res.gap is not None else "-", f"{res.time_s:.2f}")
        out.print(t)
        if res.solution:
            for i, (p, az, el) in enumerate(zip(res.solution["positions"], res.solution["azimuth_deg"], res.solution["elevation_deg"])):
                dist = res.evaluation["target_distances"][i]
                out.print(f"sensor {i + 1}: [{p[0]:9.3f} {p[1]:9.3f} {p[2]:8.3f}] m  az {az:8.3f}°  el {el:7.3f}°  d {dist:8.3f} m", soft_wrap=True)
            daz = res.evaluation["azimuth_diff_deg"]
            if len(daz) == 2:
                out.print(f"|θ1-θ2| = {daz[0][1]:.3f}°   |φ1-φ2| = {res.evaluation['elevation_diff_deg'][0][1]:.3f}°")
        if "convex_bound" in res.stats:
            out.print(f"convex (cvxpy) lower bound: {res.stats['convex_bound']['bound']:.6g}")
        if res.message:
            out.print(res.message)
    raise typer.Exit(1 if res.status.value == "error" else 0)


@app.command("list")
def list_examples() -> None:
    """Embedded thesis examples."""
    from airsurv_opt.instances.library import family_names, load

    for name in family_names("placement"):
        print(f"{name:22s} {load(name).description}")


@app.command("sweep")
@clean_errors
def sweep(
    examples: Optional[list[str]] = typer.Argument(None, help="Examples (default: all with sweeps), e.g. ex1 ex3."),
    out_dir: Path = typer.Option(Path("benchmarks/results/placement_figures"), "--out", help="Folder for the PNGs."),
    step: float = typer.Option(5.0, "--step", help="Altitude step of the sweep (m); the thesis uses 5 m."),
) -> None:
    """Redraw the thesis's sweep figures (Figs. 3.5–3.10, 3.13–3.18, 3.20, 3.21) as PNGs."""
    from airsurv_opt.solve.placement_sweep import FIGURES, run_sweeps

    names = examples or sorted({ex for ex, _, _ in FIGURES.values()})
    for f in run_sweeps(names, out_dir, step=step):
        print(f)


@app.command("track")
@clean_errors
def track(
    example: str = typer.Argument(..., help="ex4 | ex5 | ex9 | track3 (the §3.6.6 three-sensor case)."),
    runs: int = typer.Option(100, "--runs", help="Monte Carlo runs."),
    seed: int = typer.Option(0, "--seed"),
    steps: int = typer.Option(60, "--steps", help="Time steps of dt seconds."),
    dt: float = typer.Option(1.0, "--dt", help="Time step (s); sensors move at most V·dt per step."),
    speed: float = typer.Option(4.0, "--speed", help="Sensor speed V (m/s)."),
    executor: str = EXECUTOR_OPTION,
    workers: Optional[int] = WORKERS_OPTION,
    out_dir: Path = typer.Option(Path("benchmarks/results/placement_tracking"), "--out"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Trajectories at speed V toward the optimum with MMSE estimates, Monte Carlo through the runner."""
    import json

    from airsurv_opt.missions.placement_tracking import run_tracking

    if runs < 1 or steps < 1 or dt <= 0 or speed <= 0:
        raise ParameterError("runs, steps must be >= 1 and dt, speed > 0")
    summary = run_tracking(example, runs=runs, seed=seed, steps=steps, dt=dt, speed=speed, executor=executor,
                           workers=workers, out_dir=out_dir, progress=True)
    if as_json:
        print(json.dumps(summary))
    else:
        for k in ("example", "runs", "final_positions_mean", "final_altitudes", "final_azimuth_diff_deg", "per_run_final_azimuth_diff_deg_median", "per_run_final_altitudes_median", "final_mse_m2", "static_optimum_objective", "final_objective", "figures"):
            print(f"{k}: {summary.get(k)}")


@clean_errors
def bench(
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out"),
    time_limit: float = typer.Option(60.0, "--time-limit", help="Global solver limit per two-sensor configuration (s)."),
    time_limit_3: float = typer.Option(600.0, "--time-limit-3", help="Global solver limit per three-sensor configuration (s)."),
    quick: bool = typer.Option(False, "--quick", help="Only the configurations stated in the text (no full sweeps)."),
) -> None:
    """Every §3.6 example next to the thesis's stated values; local, global (gap) and convex bound."""
    from airsurv_opt.benchmarks.placement import run_placement_bench

    md = run_placement_bench(out_dir, time_limit=time_limit, time_limit_3=time_limit_3, quick=quick)
    print(md)


BENCHES = {"placement": bench}
