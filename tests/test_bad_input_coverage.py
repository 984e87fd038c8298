"""Bad input to the coverage family (thesis Ch. 2) is refused cleanly, before any work.

Through the CLI (a subprocess, as a user runs it): exit status 2, nothing on stdout, one line on
stderr naming the option as the CLI spells it, no traceback. Through the Python entry points:
the project's own error (ParameterError / InstanceError) with the parameter's Python name, raised
before anything is computed or written. Also: the time limit of ``coverage solve`` is the wall
time of the whole call (model building included), and the reports say what their numbers mean.
"""

from __future__ import annotations

import ast
import json
import math
import time
from pathlib import Path

import pytest

from airsurv_opt.errors import InstanceError, ParameterError
from cli_run import ROOT, assert_refused, run_cli

S1 = "coverage/scenario-1"


@pytest.fixture(scope="module")
def paths(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad")
    a_file = d / "a_file.txt"
    a_file.write_text("not a folder\n")
    folder = d / "folder"
    folder.mkdir()
    plans = {
        # scenario-1 has 2 aircraft and 48 cells (POI indices 0..47)
        "bad_index": {"instance": S1, "aircraft": [{"flights": [{"takeoff_h": 0.0, "path": [3, 99]}]},
                                                   {"flights": []}]},
        "negative_index": {"instance": S1, "aircraft": [{"flights": []},
                                                        {"flights": [{"takeoff_h": 1.0, "path": [-1]}]}]},
        "one_aircraft": {"instance": S1, "aircraft": [{"flights": []}]},
        "no_instance": {"aircraft": [{"flights": []}, {"flights": []}]},
        "nan_takeoff": {"instance": S1, "aircraft": [{"flights": [{"takeoff_h": float("nan"), "path": [1]}]},
                                                     {"flights": []}]},
    }
    out = {"file": a_file, "folder": folder, "under_file": a_file / "x" / "y.json", "dir": d}
    for name, plan in plans.items():
        p = d / f"{name}.json"
        p.write_text(json.dumps(plan))
        out[name] = p
    return out


# (arguments, regex the one stderr line must match); "{file}" etc. are filled from the fixture
CASES = [
    # coverage plan
    (["coverage", "plan", S1, "--seed", "-3"], r"--seed: must be an integer >= 0, got -3"),
    (["coverage", "plan", S1, "--pc", "2"], r"--pc: must be .*<= 1, got 2"),
    (["coverage", "plan", S1, "--pc", "-0.1"], r"--pc: must be .*>= 0"),
    (["coverage", "plan", S1, "--pop", "2"], r"--pop: must be an integer >= 4, got 2"),
    (["coverage", "plan", S1, "--max-gen", "0"], r"--max-gen: must be an integer >= 1, got 0"),
    (["coverage", "plan", S1, "--method", "foo"], r"--method: must be one of nsga2, .*patrol, got 'foo'"),
    (["coverage", "plan", S1, "--time-limit", "5"], r"--time-limit: only --method memetic or patrol takes a time limit"),
    (["coverage", "plan", S1, "--method", "patrol", "--time-limit", "nan"], r"--time-limit: must be a finite number"),
    (["coverage", "plan", S1, "--select", "foo"], r"--select: must be one of feasible-ws, min-violation, ws"),
    (["coverage", "plan", S1, "--first-wait", "late"], r"--first-wait: must be one of downtime, horizon"),
    (["coverage", "plan", S1, "--out", "{file}"], r"--out: .*a_file.txt exists and is not a folder"),
    (["coverage", "plan", S1, "--out", "{under_file}"], r"--out: .*a_file.txt is a file"),
    (["coverage", "plan", "coverage/nope"], r"unknown coverage instance 'coverage/nope'"),
    (["coverage", "plan", "op/tiny-6"], r"belongs to family 'op'"),
    (["coverage", "plan", "{folder}"], r"is a folder"),
    (["coverage", "plan", S1, "--pop", "abc"], r"Invalid value for '--pop'"),
    # coverage evaluate
    (["coverage", "evaluate", "{folder}"], r"folder: is a folder, not a plan file"),
    (["coverage", "evaluate", "{dir}/missing.json"], r"missing.json: no such file"),
    (["coverage", "evaluate", "{bad_index}"],
     r"bad_index.json: aircraft 1 \(\w+\) flight 1: POI index 99 out of range 0\.\.47"),
    (["coverage", "evaluate", "{negative_index}"],
     r"negative_index.json: aircraft 2 \(\w+\) flight 1: POI index -1 out of range 0\.\.47"),
    (["coverage", "evaluate", "{one_aircraft}"], r"one_aircraft.json: has 1 aircraft, instance .* has 2"),
    (["coverage", "evaluate", "{no_instance}"], r"names no instance; pass --instance"),
    (["coverage", "evaluate", "{nan_takeoff}"], r"nan_takeoff.json: aircraft 1 \(\w+\) flight 1: takeoff_h must be"),
    (["coverage", "evaluate", "{bad_index}", "--instance", "coverage/nope"], r"unknown coverage instance"),
    # coverage solve
    (["coverage", "solve", "small/one-cell", "--time-limit", "-1"], r"--time-limit: must be a finite number > 0"),
    (["coverage", "solve", "small/one-cell", "--time-limit", "0"], r"--time-limit: must be a finite number > 0"),
    (["coverage", "solve", "small/one-cell", "--time-limit", "inf"], r"--time-limit: .*got inf"),
    (["coverage", "solve", "small/one-cell", "--time-limit", "abc"], r"Invalid value for '--time-limit'"),
    (["coverage", "solve", "small/one-cell", "--time-limit", "nan"], r"--time-limit: must be a finite number > 0, got nan"),
    (["coverage", "solve", "small/one-cell", "--time-limit", "-0.5"], r"--time-limit: must be a finite number > 0"),
    (["coverage", "solve", "small/one-cell", "--method", "foo"], r"--method: must be one of auto, milp, bound, ti, cp, got 'foo'"),
    (["coverage", "solve", "small/one-cell", "--method", "ti", "--objective", "f1"], r"method: 'ti' maximises ws"),
    (["coverage", "solve", "small/one-cell", "--method", "cp", "--objective", "f1"], r"method: 'cp' maximises ws"),
    (["coverage", "solve", "small/seed-3", "--method", "cp"],
     r"method: 'cp' needs each POI within reach of one aircraft only; POI 0 is within reach of A1 and A2"),
    (["coverage", "solve", "small/one-cell", "--seed", "-1"], r"--seed: must be an integer >= 0, got -1"),
    (["coverage", "solve", "small/one-cell", "--method", "bound", "--revisit", "hard"],
     r"method: 'bound' maximises ws \(2.36\) of the problem as stated"),
    (["coverage", "solve", "small/one-cell", "--method", "bound", "--objective", "f2"], r"method: 'bound' maximises ws"),
    (["coverage", "solve", "small/one-cell", "--objective", "f9"], r"--objective: must be one of ws, f1, f2, f3"),
    (["coverage", "solve", "small/one-cell", "--solver", "foo"], r"--solver: must be one of highs, scip"),
    (["coverage", "solve", "small/one-cell", "--revisit", "foo"], r"--revisit: must be one of soft, hard"),
    (["coverage", "solve", "small/one-cell", "--mip-gap", "1"], r"--mip-gap: must be a number in \[0, 1\)"),
    (["coverage", "solve", "small/one-cell", "--mip-gap", "-0.5"], r"--mip-gap: must be a number in \[0, 1\)"),
    (["coverage", "solve", "small/one-cell", "--mip-gap", "1.5"], r"--mip-gap: must be a number in \[0, 1\), got 1.5"),
    (["coverage", "solve", "small/one-cell", "--mip-gap", "nan"], r"--mip-gap: must be a number in \[0, 1\), got nan"),
    (["coverage", "solve", "small/one-cell", "--mip-gap", "inf"], r"--mip-gap: must be a number in \[0, 1\), got inf"),
    (["coverage", "solve", "small/one-cell", "--flights", "0"], r"--flights: must be an integer >= 1, got 0"),
    (["coverage", "solve", "small/one-cell", "--kappa", "0"], r"--kappa: must be an integer >= 1, 'auto' or 'full'"),
    (["coverage", "solve", "small/one-cell", "--kappa", "many"], r"--kappa: must be an integer >= 1, 'auto' or 'full'"),
    (["coverage", "solve", "small/one-cell", "--warm-start", "foo"], r"--warm-start: must be none, ea, patrol or a plan file .*got .foo. \(not a file\)"),
    (["coverage", "solve", "small/one-cell", "--warm-start", "{folder}"], r"--warm-start: .*plan file .*\(not a file\)"),
    (["coverage", "solve", S1, "--warm-start", "{bad_index}"],
     r"bad_index.json: aircraft 1 \(\w+\) flight 1: POI index 99 out of range 0\.\.47"),
    (["coverage", "solve", "small/one-cell", "--warm-start", "{bad_index}"],
     r"bad_index.json: is a plan of instance 'coverage/scenario-1', not of 'small/one-cell'"),
    (["coverage", "solve", "small/one-cell", "--ea-space", "--first-wait", "late"], r"--first-wait: must be one of"),
    (["coverage", "solve", "small/one-cell", "--out", "{folder}"], r"--out: .*folder is a folder, not a file"),
    (["coverage", "solve", "small/one-cell", "--out", "{under_file}"], r"--out: .*a_file.txt is a file"),
    (["coverage", "solve", "small/nope"], r"small/nope"),
    # crossval coverage
    (["crossval", "coverage", "--time-limit", "-1"], r"--time-limit: must be a finite number > 0"),
    (["crossval", "coverage", "--seeds", "0"], r"--seeds: must be an integer >= 1, got 0"),
    (["crossval", "coverage", "--ea-seeds", "0"], r"--ea-seeds: must be an integer >= 1, got 0"),
    (["crossval", "coverage", "--pop", "3"], r"--pop: must be an integer >= 4, got 3"),
    (["crossval", "coverage", "--max-gen", "0"], r"--max-gen: must be an integer >= 1, got 0"),
    (["crossval", "coverage", "--front-time-limit", "-1"], r"--front-time-limit: must be a finite number > 0"),
    (["crossval", "coverage", "--front-method", "foo"], r"--front-method: must be one of milp, ti, got 'foo'"),
    (["crossval", "coverage", "--exact-method", "foo"], r"--exact-method: must be one of milp, ti, cp, auto, got 'foo'"),
    (["crossval", "coverage", "--exact-method", "cp", "--warm-start"], r"--warm-start: the exact method 'cp' makes"),
    (["crossval", "coverage", "--front-total-limit", "nan"], r"--front-total-limit: must be a finite number > 0"),
    (["crossval", "coverage", "--suite", "foo"], r"--suite: must be one of small, fixtures, got 'foo'"),
    (["crossval", "coverage", "--solver", "foo"], r"--solver: must be one of highs, scip"),
    (["crossval", "coverage", "--kappa", "0"], r"--kappa: must be an integer >= 1, 'auto' or 'full'"),
    (["crossval", "coverage", "--first-wait", "late"], r"--first-wait: must be one of downtime, horizon"),
    (["crossval", "coverage", "--out", "{folder}"], r"--out: .*folder is a folder, not a file"),
    (["crossval", "coverage", "--instance", "small/one-cell", "--instance", "small/nope"], r"small/nope"),
    # bench coverage
    (["bench", "coverage", "--seeds", "0"], r"--seeds: must be an integer >= 1, got 0"),
    (["bench", "coverage", "--pop", "1"], r"--pop: must be an integer >= 4, got 1"),
    (["bench", "coverage", "--max-gen", "0"], r"--max-gen: must be an integer >= 1, got 0"),
    (["bench", "coverage", "--tables", "2.9"], r"--tables: must be one of 2.2, 2.3, 2.4, 2.6.7, speed, got '2.9'"),
    (["bench", "coverage", "--tables", "2.2,,2.3"], r"--tables: must be a comma list without empty items"),
    (["bench", "coverage", "--methods", "foo"], r"--methods: must be among the rows of tables .*got 'foo'"),
    (["bench", "coverage", "--tables", "2.2", "--methods", "method3"], r"--methods: .*got 'method3'"),
    (["bench", "coverage", "--executor", "foo"], r"--executor: must be one of local, serial, dask"),
    (["bench", "coverage", "--scheduler", "tcp://x:1"], r"--scheduler: needs --executor dask"),
    (["bench", "coverage", "--stem", "a/b"], r"--stem: must be a plain file stem"),
    (["bench", "coverage", "--out", "{file}"], r"--out: .*a_file.txt exists and is not a folder"),
    # bench coverage-exact
    (["bench", "coverage-exact", "--sizes", "0"], r"--sizes: must be a comma list of integers >= 1, got '0'"),
    (["bench", "coverage-exact", "--sizes", "4,x"], r"--sizes: must be a comma list of integers >= 1"),
    (["bench", "coverage-exact", "--budgets", "-1"], r"--budgets: must be a comma list of numbers > 0"),
    (["bench", "coverage-exact", "--budgets", "60,inf"], r"--budgets: must be a comma list of numbers > 0"),
    (["bench", "coverage-exact", "--aircraft", "0"], r"--aircraft: must be an integer >= 1, got 0"),
    (["bench", "coverage-exact", "--flights", "0"], r"--flights: must be an integer >= 1, got 0"),
    (["bench", "coverage-exact", "--kappa", "0"], r"--kappa: must be an integer >= 1, got 0"),
    (["bench", "coverage-exact", "--solver", "foo"], r"--solver: must be one of highs, scip"),
    (["bench", "coverage-exact", "--starts", "cold,warm"], r"--starts: must be one of cold, ea, got 'warm'"),
    (["bench", "coverage-exact", "--ea-pop", "2"], r"--ea-pop: must be an integer >= 4, got 2"),
    (["bench", "coverage-exact", "--out", "{file}"], r"--out: .*a_file.txt exists and is not a folder"),
    # bench coverage-bound
    (["bench", "coverage-bound", "--time-limit", "0"], r"--time-limit: must be a finite number > 0"),
    (["bench", "coverage-bound", "--seed", "-2"], r"--seed: must be an integer >= 0, got -2"),
    (["bench", "coverage-bound", "--workers", "0"], r"--workers: must be an integer >= 1, got 0"),
    (["bench", "coverage-bound", "--method", "nope"], r"--method: must be one of auto, milp, bound, ti, cp, got 'nope'"),
    (["bench", "coverage-bound", "--instances", ","], r"--instances: must be a comma list without empty items"),
    (["bench", "coverage-bound", "--instances", "coverage/nope"], r"unknown coverage instance 'coverage/nope'"),
    (["bench", "coverage-memetic", "--seeds", "1"], r"--seeds: must be an integer >= 2, got 1"),
    (["bench", "coverage-memetic", "--pop", "2"], r"--pop: must be an integer >= 4, got 2"),
    (["bench", "coverage-memetic", "--instance", "coverage/nope"], r"unknown coverage instance 'coverage/nope'"),
]


@pytest.mark.parametrize("args,match", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_cli_refuses(args, match, paths, tmp_path):
    filled = [a.format(**{k: str(v) for k, v in paths.items()}) for a in args]
    # run from an empty folder: nothing may be written there (default outputs go to ./airsurv-runs)
    assert_refused(*filled, match=match, cwd=tmp_path)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ Python entry points


@pytest.fixture(scope="module")
def s1():
    from airsurv_opt.instances.library import open_instance

    return open_instance("coverage", S1)


@pytest.fixture()
def no_work(monkeypatch):
    """Fail the test if any of the heavy steps starts (validation must come first)."""
    import airsurv_opt.benchmarks.coverage as bc
    import airsurv_opt.benchmarks.coverage_exact as bx
    import airsurv_opt.crossval_coverage as cv
    import airsurv_opt.heuristics.moea.methods as hm
    import airsurv_opt.models.coverage as mc

    def boom(*a, **k):
        raise AssertionError("work started before the parameters were checked")

    for mod, name in ((hm, "path_library"), (mc, "_build"), (bc, "run_many"), (bx, "run_many"), (cv, "run_many")):
        monkeypatch.setattr(mod, name, boom)


@pytest.mark.parametrize("kw,match", [
    ({"seed": -3}, r"^seed: must be an integer >= 0, got -3"),
    ({"seed": 1.5}, r"^seed: must be an integer"),
    ({"pop_size": 2}, r"^pop_size: must be an integer >= 4"),
    ({"max_gen": 0}, r"^max_gen: must be an integer >= 1"),
    ({"p_c": 2.0}, r"^p_c: must be .*<= 1"),
    ({"p_c": float("nan")}, r"^p_c: must be a finite number"),
    ({"method": "foo"}, r"^method: must be one of"),
    ({"select": "foo"}, r"^select: must be one of"),
    ({"first_wait": "late"}, r"^first_wait: must be one of"),
    ({"n_last": 0}, r"^n_last: must be an integer >= 1"),
    ({"tol": -1.0}, r"^tol: must be"),
])
def test_plan_coverage_refuses(s1, no_work, kw, match):
    from airsurv_opt.heuristics.moea import plan_coverage

    with pytest.raises(ParameterError, match=match):
        plan_coverage(s1, **kw)


def test_path_library_refuses_a_negative_seed(s1):
    from airsurv_opt.heuristics.single_period import path_library

    with pytest.raises(ParameterError, match=r"^seed: must be an integer >= 0"):
        path_library(s1, -1)


@pytest.mark.parametrize("kw,match", [
    ({"time_limit": -1}, r"^time_limit: must be a finite number > 0"),
    ({"time_limit": 0}, r"^time_limit: must be a finite number > 0"),
    ({"time_limit": math.inf}, r"^time_limit: .*got inf"),
    ({"time_limit": math.nan}, r"^time_limit: must be a finite number > 0, got nan"),
    ({"objective": "f9"}, r"^objective: must be one of ws, f1, f2, f3"),
    ({"solver": "gurobi"}, r"^solver: must be one of highs, scip"),
    ({"mip_gap": 1.0}, r"^mip_gap: must be a number in \[0, 1\)"),
    ({"mip_gap": -0.1}, r"^mip_gap: must be a number in \[0, 1\)"),
    ({"mip_gap": math.nan}, r"^mip_gap: must be a number in \[0, 1\), got nan"),
    ({"mip_gap": math.inf}, r"^mip_gap: must be a number in \[0, 1\), got inf"),
    ({"kappa": 0}, r"^kappa: must be an integer >= 1"),
    ({"kappa": "many"}, r"^kappa: must be an integer >= 1, 'auto' or 'full', got 'many'"),
    ({"kappa": 1.5}, r"^kappa: must be an integer >= 1"),
    ({"flights": 0}, r"^flights: must be an integer >= 1"),
    ({"revisit": "maybe"}, r"^revisit: must be one of soft, hard"),
    ({"threads": 0}, r"^threads: must be an integer >= 1"),
    ({"f1_form": "x"}, r"^f1_form: must be one of bigm, slots"),
    ({"first_wait": "late"}, r"^first_wait: must be one of downtime, horizon"),
    ({"warm_start": "nsga2"}, r"^warm_start: must be a MissionPlan, 'ea', 'patrol' or None"),
])
def test_solve_coverage_milp_refuses(s1, no_work, kw, match):
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp

    with pytest.raises(ParameterError, match=match):
        solve_coverage_milp(s1, **kw)


@pytest.mark.parametrize("args", [["--time-limit", "nan"], ["--time-limit", "-1"], ["--mip-gap", "1"],
                                  ["--mip-gap", "nan"], ["--objective", "f9"], ["--solver", "gurobi"],
                                  ["--revisit", "x"], ["--kappa", "0"], ["--warm-start", "ga"],
                                  ["--warm-start", "no/such/plan.json"], ["--method", "ti", "--warm-start", "ea"],
                                  ["--method", "bound", "--warm-start", "patrol"], ["--method", "foo"],
                                  ["--seed", "-1"]],
                         ids=" ".join)
def test_cli_solve_refuses_before_any_work(monkeypatch, args):
    """`coverage solve` checks its options before it opens the instance (scenario 1: its no-fly-zone
    distances), builds a model or runs the EA: none of them may start."""
    import typer
    from typer.testing import CliRunner

    import airsurv_opt.instances.library as lib
    import airsurv_opt.solve.coverage_milp as cm
    import airsurv_opt.solve.coverage_solve as cs
    from airsurv_opt import cli_coverage_exact as X

    def boom(*a, **k):
        raise AssertionError("work started before the options were checked")

    for mod, name in ((lib, "open_instance"), (cm, "solve_coverage_milp"), (cm, "ea_plan"), (cm, "patrol_start"),
                      (cs, "solve_coverage")):
        monkeypatch.setattr(mod, name, boom)
    app, cov = typer.Typer(), typer.Typer()
    cov.command("solve")(X.solve)
    cov.command("noop")(lambda: None)
    app.add_typer(cov, name="coverage")
    r = CliRunner().invoke(app, ["coverage", "solve", S1, *args])
    assert r.exit_code == 2 and isinstance(r.exception, SystemExit), (r.exception, r.output)


@pytest.mark.parametrize("kw,match", [
    ({"time_limit": -1}, r"^time_limit: must be a finite number > 0"),
    ({"seeds": 0}, r"^seeds: must be an integer >= 1"),
    ({"ea_seeds": 0}, r"^ea_seeds: must be an integer >= 1"),
    ({"pop_size": 3}, r"^pop_size: must be an integer >= 4"),
    ({"max_gen": 0}, r"^max_gen: must be an integer >= 1"),
    ({"front_time_limit": -1}, r"^front_time_limit: must be a finite number > 0"),
    ({"suite": "foo"}, r"^suite: must be one of small, fixtures"),
    ({"solver": "foo"}, r"^solver: must be one of highs, scip"),
    ({"kappa": 0}, r"^kappa: must be an integer >= 1"),
    ({"first_wait": "late"}, r"^first_wait: must be one of"),
])
def test_run_crossval_coverage_refuses(no_work, kw, match):
    from airsurv_opt.crossval_coverage import run_crossval_coverage

    with pytest.raises(ParameterError, match=match):
        run_crossval_coverage(**kw)


def test_run_crossval_coverage_refuses_bad_out_and_instances(no_work, tmp_path):
    from airsurv_opt.crossval_coverage import run_crossval_coverage

    with pytest.raises(ParameterError, match=r"^out: .* is a folder, not a file"):
        run_crossval_coverage(out=tmp_path)
    with pytest.raises(InstanceError, match=r"small/nope"):
        run_crossval_coverage(["small/one-cell", "small/nope"], out=tmp_path / "cv.jsonl")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kw,match", [
    ({"seeds": 0}, r"^seeds: must be an integer >= 1"),
    ({"pop_size": 1}, r"^pop_size: must be an integer >= 4"),
    ({"max_gen": 0}, r"^max_gen: must be an integer >= 1"),
    ({"tables": ["2.9"]}, r"^tables: must be one of"),
    ({"tables": "2.2"}, r"^tables: must be a non-empty list"),
    ({"tables": ["2.2"], "methods": ["method1"]}, r"^methods: must be among the rows"),
    ({"executor": "threads"}, r"^executor: must be one of"),
    ({"stem": "../x"}, r"^stem: must be a plain file stem"),
])
def test_run_coverage_benchmark_refuses(no_work, tmp_path, kw, match):
    from airsurv_opt.benchmarks.coverage import run_coverage_benchmark

    with pytest.raises(ParameterError, match=match):
        run_coverage_benchmark(out_dir=tmp_path / "out", progress=False, **kw)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kw,match", [
    ({"sizes": (0,)}, r"^sizes: must be an integer >= 1"),
    ({"sizes": ()}, r"^sizes: must be a non-empty list"),
    ({"budgets": (-1.0,)}, r"^budgets: must be a finite number > 0"),
    ({"aircraft": 0}, r"^aircraft: must be an integer >= 1"),
    ({"flights": 0}, r"^flights: must be an integer >= 1"),
    ({"kappa": 0}, r"^kappa: must be an integer >= 1"),
    ({"solver": "foo"}, r"^solver: must be one of highs, scip"),
    ({"starts": ("warm",)}, r"^starts: must be one of cold, ea"),
    ({"ea_pop": 2}, r"^ea_pop: must be an integer >= 4"),
])
def test_run_coverage_exact_benchmark_refuses(no_work, tmp_path, kw, match):
    from airsurv_opt.benchmarks.coverage_exact import run_coverage_exact_benchmark

    with pytest.raises(ParameterError, match=match):
        run_coverage_exact_benchmark(out_dir=tmp_path / "out", **kw)
    assert not (tmp_path / "out").exists()


def test_benchmarks_refuse_an_output_folder_that_is_a_file(no_work, paths):
    from airsurv_opt.benchmarks.coverage import run_coverage_benchmark
    from airsurv_opt.benchmarks.coverage_exact import run_coverage_exact_benchmark

    with pytest.raises(ParameterError, match=r"^out_dir: .* exists and is not a folder"):
        run_coverage_benchmark(out_dir=paths["file"], progress=False)
    with pytest.raises(ParameterError, match=r"^out_dir: .* exists and is not a folder"):
        run_coverage_exact_benchmark(out_dir=paths["file"])


def test_mission_plan_names_file_aircraft_and_flight(s1):
    from airsurv_opt.evaluation.coverage import MissionPlan

    plan = {"aircraft": [{"flights": [{"takeoff_h": 0, "path": [1, 2]}, {"takeoff_h": 5, "path": [48]}]},
                         {"flights": []}]}
    with pytest.raises(InstanceError, match=r"^p.json: aircraft 1 \(\w+\) flight 2: POI index 48 out of range 0\.\.47"):
        MissionPlan.from_dict(s1, plan, source="p.json")
    plan["aircraft"][0]["flights"][1]["path"] = [2.5]
    with pytest.raises(InstanceError, match=r"flight 2: POI index 2.5 is not an integer"):
        MissionPlan.from_dict(s1, plan)
    plan["aircraft"][0]["flights"][1] = {"path": [1]}
    with pytest.raises(InstanceError, match=r"^plan: aircraft 1 \(\w+\) flight 2: malformed"):
        MissionPlan.from_dict(s1, plan)


# ------------------------------------------------------------------ the time limit of `coverage solve`


def test_time_limit_strikes_while_building_scenario_1(s1):
    """The scenario's model takes tens of seconds to build: a tiny limit stops the build."""
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp

    phases = []
    r = solve_coverage_milp(s1, time_limit=0.2, on_phase=phases.append)
    assert r.status.value == "time_limit"
    assert r.objective is None and r.bound is None and r.solution is None
    assert "struck while building the model" in r.message and "no incumbent" in r.message
    assert r.stats["time_limit_phase"].startswith("building the model")
    assert r.stats["bounds"]["flights_per_aircraft"]  # the index-set bounds are known before any constraint
    assert r.stats["bound_scope"] == "kappa-restricted model"  # every Result says for which problem it holds
    assert r.time_s <= 0.2 + 30  # generous: a loaded machine; without the deadline the build alone takes ~30 s
    assert phases and phases[0].startswith("building the model")


def test_time_limit_strikes_while_passing_the_model():
    """A deadline already passed when the model reaches the solver: no solve, status time_limit."""
    from airsurv_opt.instances.coverage_small import fixture
    from airsurv_opt.models.coverage import build_coverage_model
    from airsurv_opt.solve.pyomo_backend import solve_pyomo, solver_available

    m = build_coverage_model(fixture("two-cell"), kappa=None)
    for solver in ("highs", "scip"):
        if not solver_available(solver):
            continue
        out = solve_pyomo(m, solver, 60.0, deadline=time.perf_counter() - 1.0)
        assert out.status == "time_limit" and out.objective is None and out.bound is None, solver
        assert "struck while passing the model to" in out.message, out.message
        assert out.time_s < 30


def test_build_deadline_and_progress_change_nothing_else():
    """With a deadline far away the guarded build gives the same constraints, and every phase is told."""
    import pyomo.environ as pyo

    from airsurv_opt.instances.coverage_small import small_instance
    from airsurv_opt.models.coverage import BuildDeadline, build_coverage_model

    inst = small_instance(3)
    plain = build_coverage_model(inst, need=("f1", "f3"))
    phases = []
    guarded = build_coverage_model(inst, need=("f1", "f3"), deadline=time.perf_counter() + 600, on_phase=phases.append)
    rows = lambda m: [str(c.expr) for c in m.component_data_objects(pyo.Constraint)]  # noqa: E731
    assert rows(plain) == rows(guarded)
    assert {"building the model: (2.24) visit timing", "building the model: f3 (2.6), (2.34)"} <= set(phases)
    with pytest.raises(BuildDeadline, match="building the model"):
        build_coverage_model(inst, deadline=time.perf_counter() - 1)


def test_solve_reports_phases_and_keeps_time_for_polishing():
    from airsurv_opt.instances.coverage_small import fixture
    from airsurv_opt.solve.coverage_milp import polish_reserve, solve_coverage_milp

    phases = []
    r = solve_coverage_milp(fixture("one-cell"), kappa=None, time_limit=30, on_phase=phases.append)
    assert r.status.value == "optimal" and r.stats["polished"] == {"retime": True, "lp": True}
    assert any(p.startswith("building the model") for p in phases)
    assert any(p.startswith("passing the model to HiGHS") for p in phases)
    assert any(p.startswith("solving (HiGHS)") for p in phases)
    assert "polishing the incumbent" in phases
    assert polish_reserve(1.0) == pytest.approx(0.3) and polish_reserve(60.0) == pytest.approx(6.0)
    assert polish_reserve(1000.0) == 10.0


def test_cli_solve_scenario_1_returns_at_its_time_limit():
    proc = run_cli("coverage", "solve", S1, "--method", "milp", "--time-limit", "2", "--json")
    assert proc.returncode == 1, proc.stderr[-2000:]  # the MILP has no solution within 2 s
    d = json.loads(proc.stdout)
    assert d["status"] == "time_limit" and d["objective"] is None
    assert "struck while building the model" in d["message"]
    assert d["time_s"] <= 2 + 30


def test_cli_solve_scenario_1_auto_gives_a_plan_and_a_full_bound():
    """The default method on a scenario whose MILP is too large: the patrol plan and the relaxation bound."""
    proc = run_cli("coverage", "solve", S1, "--time-limit", "3", "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    d = json.loads(proc.stdout)
    assert d["status"] == "time_limit" and d["stats"]["method"] == "bound"
    assert d["stats"]["bound_scope"] == "full" and d["stats"]["bound_source"].startswith("relaxation")
    assert d["evaluation"]["feasible"] and d["objective"] <= d["bound"]
    assert d["gap"] == pytest.approx((d["bound"] - d["objective"]) / d["objective"])
    assert d["time_s"] <= 3 + 30


def test_milp_objectives_agree_with_the_model():
    from airsurv_opt.models.coverage import OBJECTIVES as MODEL
    from airsurv_opt.solve.coverage_milp import OBJECTIVES

    assert OBJECTIVES == MODEL


# ------------------------------------------------------------------ honest reports


def test_no_negative_zero():
    from airsurv_opt.cli_coverage_exact import num
    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
    from airsurv_opt.instances.coverage_small import fixture

    inst = fixture("one-cell")  # take-offs 1 and 4: visits at 2 and 5, every revisit within Tr = 4 h
    ev = evaluate_plan(inst, MissionPlan([[1.0, 4.0]], [[[0], [0]]]))
    assert ev["feasible"] and ev["f3"] == 0 and math.copysign(1.0, ev["f3"]) == 1.0
    assert num(-0.0, ".3f") == "0.000" and num(-0.0004, ".3f") == "0.000" and num(-0.5, ".1f") == "-0.5"
    assert num(None) == "–"


def test_evaluate_table_says_what_the_columns_mean(paths):
    plan = {"instance": "coverage/scenario-1-tr4", "aircraft": [{"flights": [{"takeoff_h": 0.5, "path": [0, 1]}]},
                                                                 {"flights": []}]}
    p = paths["dir"] / "legend.json"
    p.write_text(json.dumps(plan))
    proc = run_cli("coverage", "evaluate", str(p))
    assert proc.returncode == 0, proc.stderr  # meets the hard constraints ...
    out = proc.stdout
    assert "True" in out and "violated by" in out  # ... and violates (2.20): both shown
    for text in ("f1 = fewest distinct cells", "f3 = revisit slack in hours", "negative = hours of violation of (2.20)",
                 "feasible = meets the hard constraints", "(2.16)", "(2.19)", "is soft"):
        assert text in out, text
    assert "-0.000" not in out and "…" not in out  # piped: nothing cut


def test_pareto_plot_says_which_direction_is_better(monkeypatch, tmp_path):
    import airsurv_opt.plots as P

    seen = {}

    def keep(fig, path):
        ax, cbar = fig.axes[0], fig.axes[1]
        seen.update(x=ax.get_xlabel(), y=ax.get_ylabel(), c=cbar.get_ylabel(), title=ax.get_title())
        return Path(path)

    monkeypatch.setattr(P, "_save", keep)
    P.coverage_pareto([[40, 450, -1.0, 9000], [42, 400, 0.0, 9500]], (40, 450, -1.0), tmp_path / "p.png")
    assert "higher is better" in seen["x"] and "higher is better" in seen["y"] and "higher is better" in seen["c"]
    assert seen["x"].startswith("f2") and seen["y"].startswith("f1") and seen["c"].startswith("f3")


def test_list_json():
    proc = run_cli("coverage", "list", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert {r["name"] for r in rows} >= {"coverage/scenario-1", "coverage/scenario-1-tr4", "coverage/realworld"}
    assert all(r["cells"] > 0 and r["aircraft"] > 0 for r in rows)


def test_crossval_prints_a_summary_table_and_reuses_rows(tmp_path):
    args = ["crossval", "coverage", "--instance", "small/one-cell", "--pop", "8", "--max-gen", "2",
            "--time-limit", "20", "--out", str(tmp_path / "cv.jsonl")]
    first = run_cli(*args)
    assert first.returncode == 0, first.stderr[-2000:]
    assert "proven optimal (exact MILP)" in first.stdout and "{'instances'" not in first.stdout
    assert "rows: 1 computed now, 0 reused" in first.stdout
    again = run_cli(*args, "--json")
    d = json.loads(again.stdout)
    assert (d["computed"], d["reused"]) == (0, 1) and d["summary"]["proven_optimal"] == 1


def test_crossval_default_output_is_the_work_folder(tmp_path):
    from typer.main import get_command

    from airsurv_opt.cli import app
    from airsurv_opt.cli_common import work_path

    for group, name, option, default in (("crossval", "coverage", "out", work_path("crossval_coverage.jsonl")),
                                         ("bench", "coverage", "out_dir", work_path("bench")),
                                         ("bench", "coverage-exact", "out_dir", work_path("bench"))):
        cmd = get_command(app).commands[group].commands[name]
        (param,) = [p for p in cmd.params if p.name == option]
        assert Path(param.default) == default and "benchmarks/results" not in str(param.default)


def test_every_option_has_help():
    from typer.main import get_command

    from airsurv_opt.cli import app

    root = get_command(app)
    commands = [root.commands["coverage"].commands[c] for c in ("plan", "evaluate", "solve", "list")]
    commands += [root.commands["crossval"].commands["coverage"], root.commands["bench"].commands["coverage"],
                 root.commands["bench"].commands["coverage-exact"]]
    for cmd in commands:
        for p in cmd.params:
            if p.name != "help":
                assert (getattr(p, "help", None) or "").strip(), (cmd.name, p.name)


def test_cli_modules_import_only_light_modules():
    """Start-up time: rich, numpy, pyomo, ... only inside the commands."""
    allowed = {"__future__", "typer", "airsurv_opt", "airsurv_opt.cli_common", "airsurv_opt.errors",
               "airsurv_opt.params", "airsurv_opt.cli_coverage_exact"}
    for name in ("cli_coverage.py", "cli_coverage_exact.py"):
        tree = ast.parse((ROOT / "airsurv_opt" / name).read_text())
        for node in tree.body:
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            else:
                continue
            for mod in mods:
                stdlib = mod.split(".")[0] in {"json", "sys", "os", "time", "contextlib", "pathlib", "typing",
                                               "collections"}
                assert stdlib or mod in allowed, (name, mod)
