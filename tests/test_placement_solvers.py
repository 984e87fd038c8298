"""Instances, evaluator, global certificate, convex bound, CLI, seeded Monte Carlo."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from airsurv_opt.errors import InstanceError, ParameterError
from airsurv_opt.evaluation.placement import evaluate_placement, placement_result
from airsurv_opt.instances.library import load
from airsurv_opt.instances.placement import example_instance, make_placement_instance

BASE = dict(name="t", n_sensors=2, sigma_deg=1.0, gamma_deg=1.0, h_min=0.0, h_max=95.0, d_target=100.0, d_ss_min=15.0)


@pytest.mark.parametrize(
    "change,field",
    [
        ({"h_min": 96.0}, "h_min"),
        ({"d_ss_min": 250.0}, "d_ss_min"),
        ({"d_ss_max": 10.0}, "d_ss_max"),
        ({"h_min": 100.0, "h_max": 120.0}, "d_target"),
        ({"mode": "active"}, "eta"),
        ({"sigma_deg": 0.0}, "sigma"),
        ({"d_target_min": 50.0}, "d_target"),
        ({"equal_altitude": True, "h_min": [0.0, 50.0], "h_max": [40.0, 95.0]}, "equal_altitude"),
    ],
)
def test_infeasible_or_invalid_parameters_are_clear_errors(change, field):
    with pytest.raises(InstanceError, match=f"field '{field}'"):
        make_placement_instance(**{**BASE, **change})


def test_library_loads_every_example():
    for ex in ("ex1", "ex2", "ex3", "ex4", "ex5", "ex6", "ex7", "ex8", "ex9", "ex10", "ex11", "track3"):
        inst = load(f"placement/{ex}")
        assert inst.n_sensors in (2, 3)


def _at(z, az_deg, d=100.0):
    r = math.sqrt(d * d - z * z)
    return [r * math.cos(math.radians(az_deg)), r * math.sin(math.radians(az_deg)), z]


def test_evaluator_flags_each_constraint():
    inst = make_placement_instance(**{**BASE, "d_ss_max": 100.0, "h_min": 10.0})
    far = evaluate_placement(inst, [_at(20.0, 0.0), _at(30.0, 90.0)])
    assert len(far.violations) == 1 and far.violations[0].startswith("(3.19)")
    bad = evaluate_placement(inst, [[100.0, 0.0, 0.0], [99.0, 5.0, 0.0]])
    text = " ".join(bad.violations)
    assert "(3.15)" in text and "(3.18)" in text and "target distance" in text
    good = evaluate_placement(inst, [_at(20.0, 0.0), _at(30.0, 50.0)])
    assert good.feasible, good.violations
    assert good.azimuth_diff_deg[0][1] == pytest.approx(50.0, abs=1e-9)
    assert good.elevation_diff_deg[0][1] == pytest.approx(math.degrees(math.asin(0.3) - math.asin(0.2)), abs=1e-9)
    eq = make_placement_instance(**{**BASE, "equal_altitude": True})
    assert any(v.startswith("(3.16)") for v in evaluate_placement(eq, [_at(20.0, 0.0), _at(30.0, 90.0)]).violations)
    dmin = make_placement_instance(**{**BASE, "d_target": None, "d_target_min": 100.0})
    assert any(v.startswith("(3.17)") for v in evaluate_placement(dmin, [_at(20.0, 0.0, 90.0), _at(30.0, 90.0, 120.0)]).violations)


def test_result_of_infeasible_configuration_is_error():
    inst = make_placement_instance(**BASE)
    res = placement_result(inst, method="x", solver="x", positions=[[100.0, 0, 0], [100.0, 0, 0]], status="optimal", bound=0.0)
    assert res.status.value == "error" and "evaluator rejected" in res.message


def test_global_certifies_example2_and_matches_local():
    from airsurv_opt.solve.placement_global import solve_global
    from airsurv_opt.solve.placement_local import solve_local

    inst = example_instance("ex2", h_min=30.0)
    g = solve_global(inst, time_limit=60)
    assert g.status.value == "optimal" and g.gap <= 1e-4 and g.sense == "min"
    assert g.bound <= g.objective
    loc = solve_local(inst)
    assert loc.objective <= g.objective * (1 + 1e-6)
    assert loc.objective >= g.bound * (1 - 1e-9)


def test_global_bound_is_below_a_dense_grid_minimum():
    """The certified bound never exceeds the best of 400k sampled feasible configurations."""
    from airsurv_opt.estimation.fim import trace_inv_fim
    from airsurv_opt.solve.placement_global import solve_global

    inst = example_instance("ex6", h_min=75.0)
    g = solve_global(inst, time_limit=60)
    assert g.status.value == "optimal"
    z1, z2, a = np.meshgrid(np.linspace(75, 95, 41), np.linspace(75, 95, 41), np.radians(np.linspace(0, 180, 241)), indexing="ij")
    z1, z2, a = z1.ravel(), z2.ravel(), a.ravel()
    r1, r2 = np.sqrt(100**2 - z1**2), np.sqrt(100**2 - z2**2)
    P = np.stack([np.stack([r1, 0 * r1, z1], -1), np.stack([r2 * np.cos(a), r2 * np.sin(a), z2], -1)], axis=1)
    ok = np.linalg.norm(P[:, 0] - P[:, 1], axis=1) >= 15
    sig, gam, eta = inst.noise()
    grid_best = trace_inv_fim(P[ok], sig, gam, eta).min()
    assert g.bound <= grid_best + 1e-12
    assert g.objective <= grid_best + 1e-9


def test_global_proves_infeasibility():
    from airsurv_opt.solve.placement_global import solve_global

    # three sensors on a 100 m sphere cannot be pairwise 190 m apart (max is 173.2 m)
    inst = make_placement_instance(**{**BASE, "n_sensors": 3, "d_ss_min": 190.0, "h_min": -95.0})
    g = solve_global(inst, time_limit=30, warm_start=False)
    assert g.status.value == "infeasible"


def test_global_gap_must_be_positive():
    from airsurv_opt.solve.placement_global import solve_global

    # a fixed distance (ex1) and a minimum distance (ex4)
    for ex in ("ex1", "ex4"):
        with pytest.raises(ParameterError):
            solve_global(example_instance(ex), gap=0.0)


def test_convex_bound_is_a_lower_bound():
    from airsurv_opt.solve.placement_convex import convex_bound
    from airsurv_opt.solve.placement_local import solve_local

    inst = example_instance("ex2", h_min=30.0)
    cb = convex_bound(inst, nz=16, na=60)
    assert cb["bound"] is not None and 0 < cb["bound"] <= solve_local(inst).objective


class _Out:
    def __init__(self, p):
        self.exit_code, self.output, self.stderr = p.returncode, p.stdout, p.stderr


def _cli(args):
    """Run the real CLI in a subprocess (--json writes to the process's fd 1)."""
    import subprocess
    import sys

    return _Out(subprocess.run([sys.executable, "-m", "airsurv_opt.cli", *args], capture_output=True, text=True, timeout=300))


def test_cli_solve_json_example3():
    r = _cli(["placement", "solve", "--sensors", "2", "--mode", "passive", "--h-min", "0", "--h-max", "95", "--d-target", "100",
              "--d-ss-min", "15", "--d-ss-max", "100", "--sigma-deg", "1", "--gamma-deg", "1", "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)
    P = np.asarray(res["solution"]["positions"])
    assert P.shape == (2, 3)
    assert res["evaluation"]["azimuth_diff_deg"][0][1] == pytest.approx(84.6, abs=0.1)
    assert res["solution"]["elevation_deg"] and res["sense"] == "min"


def test_cli_solve_global_json():
    r = _cli(["placement", "solve", "--sensors", "2", "--h-min", "30", "--h-max", "95", "--d-target", "100", "--d-ss-min", "15",
              "--sigma-deg", "0.1", "--gamma-deg", "2", "--global", "--time-limit", "60", "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)
    assert res["status"] == "optimal" and res["gap"] <= 1e-4 and res["bound"] <= res["objective"]


@pytest.mark.parametrize(
    "args",
    [
        ["--h-min", "100", "--h-max", "95", "--d-target", "100"],
        ["--d-target", "100", "--d-target-min", "100"],
        ["--mode", "active", "--d-target", "100"],
        ["--mode", "sideways", "--d-target", "100"],
        ["--d-target", "100", "--d-ss-min", "500"],
    ],
)
def test_cli_bad_input_is_one_line_exit_2(args):
    r = _cli(["placement", "solve", *args])
    assert r.exit_code == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error: ")


def test_monte_carlo_is_seeded_and_estimates_converge():
    from airsurv_opt.missions.placement_tracking import run_tracking

    a = run_tracking("ex9", runs=2, steps=12, seed=5, executor="serial", out_dir=None, plot=False)
    b = run_tracking("ex9", runs=2, steps=12, seed=5, executor="serial", out_dir=None, plot=False)
    assert a["mse_m2"] == b["mse_m2"] and a["final_positions_mean"] == b["final_positions_mean"]
    c = run_tracking("ex9", runs=2, steps=12, seed=6, executor="serial", out_dir=None, plot=False)
    assert c["mse_m2"] != a["mse_m2"]
    assert a["mse_m2"][-1] < a["mse_m2"][0]


def test_tracking_moves_at_most_v_dt_per_step():
    from airsurv_opt.missions.placement_tracking import _run

    rec = _run({"example": "ex4", "run": 0, "seed": 0, "steps": 8, "dt": 1.0, "speed": 4.0})
    T = np.asarray(rec["trajectory"])
    steps = np.linalg.norm(np.diff(T, axis=0), axis=2)
    assert steps.max() <= 4.0 + 1e-9
    assert steps.max() > 3.9  # the sensors do move toward the optimum


@pytest.mark.slow
def test_tracking_ex4_reaches_the_static_optimum_geometry():
    from airsurv_opt.missions.placement_tracking import run_tracking

    s = run_tracking("ex4", runs=10, steps=60, executor="serial", out_dir=None, plot=False)
    assert s["per_run_final_altitudes_median"] == pytest.approx([0.0, 95.0], abs=0.5)
    assert s["per_run_final_azimuth_diff_deg_median"][0] == pytest.approx(90.0, abs=1.0)


def test_cli_track_and_sweep_write_pngs(tmp_path):
    r = _cli(["placement", "track", "ex9", "--runs", "2", "--steps", "4", "--executor", "serial", "--json", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.output.strip().splitlines()[-1])
    assert s["runs"] == 2 and len(s["mse_m2"]) == 4 and all(p.endswith(".png") for p in s["figures"])
    r = _cli(["placement", "sweep", "ex1", "--step", "47.5", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("fig_*.png")) == ["fig_3_5_ex1_h_min.png", "fig_3_6_ex1_h_max.png"]
    assert _cli(["placement", "track", "ex1"]).exit_code == 2
