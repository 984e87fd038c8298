"""Bad input of the placement, sat, ecm and estimation commands (issue 18): refused before any computing.

Through the CLI (a subprocess, as a user runs it): exit status 2, nothing on stdout, one line ``error: ...`` on
stderr naming the option and the allowed range, no traceback.  Through the Python entry points (in-process): the
project's own ParameterError / InstanceError for the same bad values.
"""

from __future__ import annotations

import json
import math

import pytest

from airsurv_opt.errors import InstanceError, ParameterError
from cli_run import assert_refused, run_cli

FILE = "{file}"  # an existing regular file (not a folder)
DIR = "{dir}"  # an existing folder (not a file)
D100 = ("--d-target", "100")

CASES = [
    # placement solve: the one INSTANCE rule
    (("placement", "solve", "--instance", "op/tiny-6"), r"op/tiny-6: belongs to family 'op', not 'placement'"),
    (("placement", "solve", "op/tiny-6"), r"belongs to family 'op'"),
    (("placement", "solve", "placement/nope"), r"unknown placement instance 'placement/nope'; available: placement/ex1"),
    (("placement", "solve", DIR), r"is a folder, not an instance file"),
    (("placement", "solve", "ex1", "--sensors", "3"), r"leave out --sensors"),
    (("placement", "solve", "ex1", "--instance", "ex2"), r"--instance: give INSTANCE once"),
    # placement solve: the flags
    (("placement", "solve", "--sensors", "1", *D100), r"^error: --sensors: one passive .* cannot localise a 3D target: "
                                                      r"its FIM has rank 2"),
    (("placement", "solve", "--sensors", "13", *D100), r"--sensors: must be an integer in \[1, 12\], got 13"),
    (("placement", "solve", "--sensors", "0", *D100), r"--sensors: must be an integer in \[1, 12\], got 0"),
    (("placement", "solve", "--mode", "sideways", *D100), r"--mode: must be one of passive, active"),
    (("placement", "solve", "--starts", "0", *D100), r"--starts: must be an integer >= 1, got 0"),
    (("placement", "solve", "--gap", "0", *D100), r"--gap: must be a finite number > 0 and <= 1, got 0"),
    (("placement", "solve", "--gap", "1.5", "--global", *D100), r"--gap: .*<= 1, got 1.5"),
    (("placement", "solve", "--time-limit", "inf", *D100), r"--time-limit: must be a finite number > 0, got inf"),
    (("placement", "solve", "--time-limit", "0", "--global", *D100), r"--time-limit: must be a finite number > 0"),
    (("placement", "solve", "--seed", "-1", *D100), r"--seed: must be an integer >= 0, got -1"),
    (("placement", "solve", "--sigma-deg", "0", *D100), r"--sigma-deg: must be a finite number > 0, got 0"),
    (("placement", "solve", "--gamma-deg", "-1", *D100), r"--gamma-deg: must be a finite number > 0, got -1"),
    (("placement", "solve", "--mode", "active", "--eta-m", "0", *D100), r"--eta-m: must be a finite number > 0"),
    (("placement", "solve", "--mode", "active", *D100), r"--eta-m: active sensors need --eta-m"),
    (("placement", "solve", "--h-min", "50", "--h-max", "10", *D100), r"--h-min: must be <= --h-max \(10 m\), got 50"),
    (("placement", "solve", "--d-target", "-5"), r"--d-target: must be a finite number > 0, got -5"),
    (("placement", "solve", "--d-target-min", "0"), r"--d-target-min: must be a finite number > 0, got 0"),
    (("placement", "solve"), r"--d-target: give exactly one of --d-target .* and --d-target-min"),
    (("placement", "solve", "--d-ss-min", "-1", *D100), r"--d-ss-min: must be a finite number >= 0, got -1"),
    (("placement", "solve", "--d-ss-max", "0", *D100), r"--d-ss-max: must be a finite number > 0, got 0"),
    (("placement", "solve", "--d-target-min", "100", "--convex-bound"), r"--convex-bound: the cvxpy bound needs a fixed"),
    # placement track / sweep / bench placement
    (("placement", "track", "placement/ex1"), r"placement/ex1: has no initial_positions .* ex4, ex5, ex9, track3"),
    (("placement", "track", "op/tiny-6"), r"belongs to family 'op'"),
    (("placement", "track", "ex4", "--runs", "0"), r"--runs: must be an integer >= 1, got 0"),
    (("placement", "track", "ex4", "--steps", "0"), r"--steps: must be an integer >= 1, got 0"),
    (("placement", "track", "ex4", "--dt", "0"), r"--dt: must be a finite number > 0, got 0"),
    (("placement", "track", "ex4", "--speed", "-4"), r"--speed: must be a finite number > 0, got -4"),
    (("placement", "track", "ex4", "--seed", "-2"), r"--seed: must be an integer >= 0, got -2"),
    (("placement", "track", "ex4", "--workers", "0"), r"--workers: must be an integer >= 1, got 0"),
    (("placement", "track", "ex4", "--executor", "foo"), r"--executor: must be one of local, serial, dask"),
    (("placement", "track", "ex4", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("placement", "sweep", "ex4"), r"examples: 'ex4' has no sweep figure; examples with sweeps: ex1"),
    (("placement", "sweep", "ex1", "--step", "0"), r"--step: must be a finite number > 0 and <= 95, got 0"),
    (("placement", "sweep", "ex1", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "placement", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "placement", "--time-limit", "-1"), r"--time-limit: must be a finite number > 0, got -1"),
    (("bench", "placement", "--time-limit-3", "inf"), r"--time-limit-3: must be a finite number > 0, got inf"),
    # sat run / bench sat
    (("sat", "run", "--seed", "-1"), r"--seed: must be an integer >= 0, got -1"),
    (("sat", "run", "--method", "foo"), r"--method: must be one of jpps-ga, jpps-exact, lawnmower, spiral"),
    (("sat", "run", "--runs", "0"), r"--runs"),
    (("sat", "run", "--method", "jpps-exact", "--time-limit", "0"), r"--time-limit: must be a finite number > 0"),
    (("sat", "run", "--method", "lawnmower", "--time-limit", "5"), r"--time-limit: only --method jpps-exact"),
    (("sat", "run", "--workers", "0"), r"--workers: must be an integer >= 1, got 0"),
    (("sat", "run", "--executor", "foo"), r"--executor: must be one of local, serial, dask, got 'foo'"),
    (("sat", "run", "--plot", FILE), r"--plot: .* exists and is not a folder"),
    (("sat", "run", "--out", DIR), r"--out: .* is a folder, not a file"),
    (("sat", "run", "op/tiny-6"), r"belongs to family 'op', not 'sat'"),
    (("sat", "run", DIR), r"is a folder, not an instance file"),
    (("bench", "sat", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "sat", "--methods", "foo"), r"--methods: must be one of"),
    (("bench", "sat", "--scenarios", "sat/nope"), r"unknown sat instance 'sat/nope'"),
    # ecm run / ecm list / bench ecm / bench ecm-global / bench estimation
    (("ecm", "run", "4.6.1", "--seed", "-1"), r"--seed: must be an integer >= 0, got -1"),
    (("ecm", "run", "4.6.1", "--steps", "0"), r"--steps: must be an integer >= 1, got 0"),
    (("ecm", "run", "4.6.1", "--steps", "99999"), r"--steps: must be in \[1, 150\], got 99999"),
    (("ecm", "run", "4.6.1", "--method", "foo"), r"--method: must be one of jppaps-ga, jppaps-exact"),
    (("ecm", "run", "4.6.1", "--runs", "0"), r"--runs"),
    (("ecm", "run", "4.6.1", "--plot", FILE), r"--plot: .* exists and is not a folder"),
    (("ecm", "run", "4.6.1", "--out", DIR), r"--out: .* is a folder, not a file"),
    (("ecm", "run", "4.6.1", "--workers", "0"), r"--workers: must be an integer >= 1, got 0"),
    (("ecm", "run", "4.6.1", "--executor", "foo"), r"--executor: must be one of local, serial, dask"),
    (("ecm", "run", "9.9"), r"unknown ECM scenario '9.9'; available: ecm/4.6.1, ecm/4.6.2$"),
    (("ecm", "run", "sat/fixed-target"), r"belongs to family 'sat', not 'ecm'"),
    (("ecm", "run", DIR), r"is a folder, not an instance file"),
    (("ecm", "list", "--bogus"), r"No such option"),
    (("bench", "ecm", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "ecm", "--methods", "foo"), r"--methods: must be one of"),
    (("bench", "ecm", "--scenarios", "9.9"), r"unknown ECM scenario '9.9'"),
    (("bench", "ecm-global", "--seed", "-1"), r"--seed: must be an integer >= 0, got -1"),
    (("bench", "ecm-global", "--seeds", "0,x"), r"--seeds: must be a comma list of integers >= 0, got '0,x'"),
    (("bench", "ecm-global", "--seeds", "0,-2"), r"--seeds: must be a comma list of integers >= 0, got '0,-2'"),
    (("bench", "ecm-global", "--bound", "cplex"), r"--bound: must be one of bnb, scip, got 'cplex'"),
    (("bench", "ecm-global", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "ecm-global", "--name", "a/b"), r"--name: must be a file stem"),
    (("bench", "estimation", "--out", FILE), r"--out: .* exists and is not a folder"),
    (("bench", "estimation", "--repeats", "0"), r"--repeats"),
]


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    base = tmp_path_factory.mktemp("bad_input")
    f = base / "a-file"
    f.write_text("not a folder\n")
    d = base / "a-folder"
    d.mkdir()
    return {"file": str(f), "dir": str(d)}


@pytest.mark.parametrize("args, match", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_cli_refuses_bad_input(args, match, paths):
    assert_refused(*[a.format(**paths) for a in args], match=match)


def test_cli_refuses_a_bad_placement_file(tmp_path):
    f = tmp_path / "one-aoa.json"
    f.write_text(json.dumps({"n_sensors": 1, "sigma_deg": 1, "gamma_deg": 1, "h_min": 0, "h_max": 95,
                             "d_target": 100}))
    assert_refused("placement", "solve", str(f), match=r"field 'n_sensors': one passive .* rank 2")
    f.write_text(json.dumps({"n_sensors": 2, "sigma_deg": 1, "gamma_deg": 1, "h_min": 0, "h_max": 95}))
    assert_refused("placement", "solve", str(f), match=r"field 'd_target': give exactly one of")


def test_cli_lists_take_json():
    for family in ("placement", "sat", "ecm"):
        p = run_cli(family, "list", "--json")
        assert p.returncode == 0, p.stderr
        names = json.loads(p.stdout)
        assert names and all(n.startswith(f"{family}/") for n in names)
    assert json.loads(run_cli("ecm", "list", "--json").stdout) == ["ecm/4.6.1", "ecm/4.6.2"]


def test_cli_placement_solve_takes_an_instance_argument(tmp_path):
    """INSTANCE: an embedded name with or without its prefix, or a JSON file of placement fields; the same
    instance gives the same answer."""
    a = json.loads(run_cli("placement", "solve", "placement/ex1", "--json").stdout)
    b = json.loads(run_cli("placement", "solve", "ex1", "--json").stdout)
    assert a["instance"] == b["instance"] == "placement/ex1" and a["objective"] == b["objective"]
    from airsurv_opt.instances.placement import example_data

    data = example_data("ex1")
    data.pop("stated")
    data.pop("sweep", None)
    f = tmp_path / "mine.json"
    f.write_text(json.dumps(data))
    c = json.loads(run_cli("placement", "solve", str(f), "--json").stdout)
    assert c["objective"] == pytest.approx(a["objective"], rel=1e-9)


# ----------------------------------------------------------------------------------- Python entry points


def _inst(**kw):
    from airsurv_opt.instances.placement import make_placement_instance

    fields = {"name": "t", "n_sensors": 2, "sigma_deg": 1.0, "gamma_deg": 1.0, "h_min": 0.0, "h_max": 95.0,
              "d_target": 100.0, **kw}
    return make_placement_instance(**fields)


@pytest.mark.parametrize("kw, match", [
    ({"time_limit": math.inf}, r"^time_limit: must be a finite number > 0, got inf"),
    ({"time_limit": -1}, r"^time_limit: "),
    ({"seed": -1}, r"^seed: must be an integer >= 0, got -1"),
    ({"n_starts": 0}, r"^n_starts: must be an integer >= 1, got 0"),
    ({"gap": 0.0}, r"^gap: must be a finite number > 0 and <= 1"),
    ({"gap": 2.0, "method": "global"}, r"^gap: "),
    ({"method": "nope"}, r"^method: must be one of local, global, convex"),
])
def test_solve_placement_refuses_bad_parameters(kw, match):
    from airsurv_opt.solve.placement_solve import solve_placement

    with pytest.raises(ParameterError, match=match):
        solve_placement(_inst(), **kw)


def test_one_passive_sensor_is_refused_and_one_active_sensor_solves():
    """One AOA sensor's FIM has rank 2 (refused); one active sensor (range + azimuth + elevation) localises the
    target: the optimum is the highest allowed altitude at the fixed distance, tr = η² + (dσ)² + (d cosφ σ)²
    (range along the LOS, elevation and azimuth across it), certified by the global solver."""
    from airsurv_opt.estimation.fim import fim
    from airsurv_opt.solve.placement_solve import solve_placement

    with pytest.raises(InstanceError, match=r"field 'n_sensors': one passive .* rank 2"):
        _inst(n_sensors=1)
    import numpy as np

    assert np.linalg.matrix_rank(fim(np.array([[60.0, 0.0, 80.0]]), [0.01], [0.01])) == 2
    inst = _inst(n_sensors=1, mode="active", eta=5.0)
    s = math.radians(1.0)
    cos_phi = math.sqrt(1 - 0.95**2)
    expected = 5.0**2 + (100 * s) ** 2 + (100 * cos_phi * s) ** 2
    loc = solve_placement(inst, "local")
    glob = solve_placement(inst, "global", time_limit=30)
    assert loc.status.value == "feasible" and loc.objective == pytest.approx(expected, rel=1e-6)
    assert glob.status.value == "optimal" and glob.bound <= glob.objective * (1 + 1e-9)
    assert glob.objective == pytest.approx(expected, rel=1e-6)
    assert loc.solution["positions"][0][2] == pytest.approx(95.0, abs=1e-4)


def test_solve_placement_refuses_another_family_s_instance():
    from airsurv_opt.instances.library import load
    from airsurv_opt.solve.placement_solve import solve_placement

    with pytest.raises(InstanceError, match=r"^inst: expected a placement instance, got OPInstance"):
        solve_placement(load("op/tiny-6"))


@pytest.mark.parametrize("kw, match", [
    ({"runs": 0}, r"^runs: must be an integer >= 1, got 0"),
    ({"steps": 0}, r"^steps: "),
    ({"dt": 0.0}, r"^dt: must be a finite number > 0"),
    ({"speed": math.nan}, r"^speed: "),
    ({"seed": -1}, r"^seed: "),
    ({"executor": "foo"}, r"^executor: must be one of"),
    ({"workers": 0}, r"^workers: "),
])
def test_run_tracking_refuses_bad_parameters(kw, match):
    from airsurv_opt.missions.placement_tracking import run_tracking

    with pytest.raises(ParameterError, match=match):
        run_tracking("ex4", out_dir=None, plot=False, **kw)


def test_run_tracking_instances(tmp_path):
    from airsurv_opt.missions.placement_tracking import run_tracking

    with pytest.raises(ParameterError, match=r"has no initial_positions"):
        run_tracking("placement/ex1", out_dir=None)
    with pytest.raises(InstanceError, match=r"belongs to family 'op'"):
        run_tracking("op/tiny-6", out_dir=None)
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(ParameterError, match=r"^out_dir: .* exists and is not a folder"):
        run_tracking("ex4", out_dir=f)
    # the prefixed name is the same instance as the bare one (same seeded runs)
    a = run_tracking("placement/ex9", runs=1, steps=2, executor="serial", out_dir=None, plot=False)
    b = run_tracking("ex9", runs=1, steps=2, executor="serial", out_dir=None, plot=False)
    assert a["example"] == b["example"] == "ex9" and a["mse_m2"] == b["mse_m2"]
    # a JSON file of the same fields (with initial_positions) is the same mission
    from airsurv_opt.instances.placement import example_data

    data = example_data("ex9")
    data.pop("stated", None)
    data.pop("sweep", None)
    g = tmp_path / "mine.json"
    g.write_text(json.dumps(data))
    c = run_tracking(str(g), runs=1, steps=2, executor="serial", out_dir=None, plot=False)
    assert c["example"] == "mine" and c["mse_m2"] == pytest.approx(a["mse_m2"], rel=1e-9)


def test_run_sweeps_refuses_bad_parameters(tmp_path):
    from airsurv_opt.solve.placement_sweep import run_sweeps

    with pytest.raises(ParameterError, match=r"^examples: 'ex4' has no sweep figure"):
        run_sweeps(["ex4"], tmp_path)
    with pytest.raises(ParameterError, match=r"^step: "):
        run_sweeps(["ex1"], tmp_path, step=-5)


@pytest.mark.parametrize("call, match", [
    (lambda mc: mc.tasks("sat/fixed-target", "jpps-ga", 2, -1), r"^seed: must be an integer >= 0, got -1"),
    (lambda mc: mc.tasks("sat/fixed-target", "jpps-ga", 0), r"^runs: must be an integer >= 1, got 0"),
    (lambda mc: mc.tasks("sat/fixed-target", "nope", 1), r"^method: must be one of"),
    (lambda mc: mc.tasks("sat/fixed-target", "jpps-exact", 1, exact_options={"time_limit": math.inf}),
     r"^time_limit: "),
    (lambda mc: mc.run_task({"key": "k", "instance": "sat/fixed-target", "method": "spiral", "seed": -3}),
     r"^seed: must be an integer >= 0, got -3"),
])
def test_sat_monte_carlo_refuses_bad_parameters(call, match):
    from airsurv_opt.montecarlo import sat as mc

    with pytest.raises(ParameterError, match=match):
        call(mc)


@pytest.mark.parametrize("call, match", [
    (lambda mc: mc.tasks("4.6.1", "jppaps-ga", 2, -1), r"^seed: must be an integer >= 0, got -1"),
    (lambda mc: mc.tasks("4.6.1", "jppaps-ga", 0), r"^runs: "),
    (lambda mc: mc.tasks("4.6.1", "jppaps-ga", 1, 0, 0), r"^steps: must be an integer >= 1, got 0"),
    (lambda mc: mc.tasks("4.6.1", "nope", 1), r"^method: must be one of jppaps-ga"),
    (lambda mc: mc.run_task({"key": "k", "scenario": "4.6.1", "method": "ppa9p1", "seed": -1, "steps": 3}),
     r"^seed: "),
])
def test_ecm_monte_carlo_refuses_bad_parameters(call, match):
    from airsurv_opt.montecarlo import ecm as mc

    with pytest.raises(ParameterError, match=match):
        call(mc)


def test_instances_refused_in_process(tmp_path):
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.montecarlo import ecm, sat

    with pytest.raises(InstanceError, match=r"unknown sat instance 'sat/nope'"):
        sat.run_task({"key": "k", "instance": "sat/nope", "method": "spiral", "seed": 0})
    with pytest.raises(InstanceError, match=r"unknown ECM scenario '9.9'"):
        ecm.run_task({"key": "k", "scenario": "9.9", "method": "ppa9p1", "seed": 0})
    with pytest.raises(InstanceError, match=r"^steps: must be in \[1, 150\]"):
        open_ecm("4.6.1", 999)
    with pytest.raises(InstanceError, match=r"is a folder"):
        open_ecm(str(tmp_path))
    assert open_ecm("ecm/4.6.1").name == open_ecm("4.6.1").name


def test_runner_options():
    from airsurv_opt.montecarlo import runner_options

    assert runner_options("serial", 2) == ("serial", 2, None)
    with pytest.raises(ParameterError, match=r"^executor: must be one of local, serial, dask, got 'x'"):
        runner_options("x")
    with pytest.raises(ParameterError, match=r"^workers: must be an integer >= 1, got 0"):
        runner_options("local", 0)
    with pytest.raises(ParameterError, match=r"^workers: cannot be set together with scheduler"):
        runner_options("dask", 2, "tcp://h:8786")


def test_benchmarks_refuse_bad_parameters(tmp_path):
    from airsurv_opt.benchmarks import ecm, sat
    from airsurv_opt.benchmarks.ecm_global import global_check
    from airsurv_opt.benchmarks.estimation import run_estimation_benchmark
    from airsurv_opt.benchmarks.placement import run_placement_bench

    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(ParameterError, match=r"^out_dir: .* exists and is not a folder"):
        run_placement_bench(f)
    with pytest.raises(ParameterError, match=r"^time_limit_3: "):
        run_placement_bench(tmp_path, time_limit_3=-1)
    with pytest.raises(ParameterError, match=r"^methods: must be one of"):
        sat.run(tmp_path, methods=["foo"])
    with pytest.raises(ParameterError, match=r"^out_dir: "):
        sat.run(f)
    with pytest.raises(ParameterError, match=r"^methods: must be one of"):
        ecm.run(tmp_path, methods=["foo"])
    with pytest.raises(ParameterError, match=r"^gap_every: "):
        ecm.run(tmp_path, gap_every=0)
    with pytest.raises(ParameterError, match=r"^seed: "):
        global_check("4.6.1", 1, 1.0, seeds=(-1,), out_dir=None)
    with pytest.raises(InstanceError, match=r"unknown ECM scenario|file not found"):
        global_check("9.9", 1, 1.0, out_dir=None)
    with pytest.raises(ParameterError, match=r"^repeats: "):
        run_estimation_benchmark(tmp_path, repeats=0)
    assert not any(p.name != "f" for p in tmp_path.iterdir())  # nothing was written
