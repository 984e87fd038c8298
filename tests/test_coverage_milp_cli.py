"""CLI (`coverage solve`, `crossval coverage`) and the resumable cross-validation runner."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import typer
from typer.testing import CliRunner

from airsurv_opt import cli_coverage_exact as X
from airsurv_opt.crossval_coverage import run_crossval_coverage, summarise


def _app():
    app, cov, cv = typer.Typer(), typer.Typer(), typer.Typer()
    cov.command("solve")(X.solve)
    cov.command("noop")(lambda: None)
    cv.command("coverage")(X.crossval)
    cv.command("noop")(lambda: None)
    app.add_typer(cov, name="coverage")
    app.add_typer(cv, name="crossval")
    return app


def _run(*args):
    return subprocess.run([sys.executable, "-m", "airsurv_opt.cli_coverage_exact", *args], capture_output=True,
                          text=True, timeout=120)


def test_solve_json_is_only_json():
    r = _run("solve", "small/one-cell", "--kappa", "auto", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["status"] == "optimal" and abs(d["objective"] - 0.4) < 1e-9
    assert d["stats"]["bounds"]["bounds_exact"] and d["stats"]["agree"]
    assert d["stats"]["bound_scope"] == "full" and d["stats"]["restricted_optimal"] is False
    assert d["solution"]["aircraft"][0]["flights"]


def test_solve_time_limit_and_bad_input():
    r = _run("solve", "small/seed-3", "--time-limit", "1", "--json")
    d = json.loads(r.stdout)
    assert d["status"] in ("time_limit", "optimal")
    assert d["stats"]["bound_scope"] == "full"  # the default caps ("auto") are the derived ones here
    if d["status"] == "time_limit":
        assert d["objective"] is None or d["bound"] >= d["objective"] - 1e-9
    r = CliRunner().invoke(_app(), ["coverage", "solve", "small/nope"])
    assert r.exit_code == 2
    r = CliRunner().invoke(_app(), ["coverage", "solve", "small/one-cell", "--objective", "f9"])
    assert r.exit_code == 2
    r = CliRunner().invoke(_app(), ["crossval", "coverage", "--suite", "nope"])
    assert r.exit_code == 2
    r = CliRunner().invoke(_app(), ["coverage", "solve", "small/one-cell", "--ea-space", "--first-wait", "late"])
    assert r.exit_code == 2 and "--first-wait" in r.output


def test_crossval_streams_and_resumes(tmp_path):
    out = tmp_path / "cv.jsonl"
    kw = dict(time_limit=20, pop_size=16, max_gen=5, out=out)
    rows = run_crossval_coverage(["small/one-cell", "small/two-aircraft"], **kw)
    assert len(out.read_text().splitlines()) == 2
    assert all(r["exact_status"] == "optimal" and not r["ea_exceeds_optimum"] and not r["issues"] for r in rows)
    again = run_crossval_coverage(["small/one-cell", "small/two-aircraft", "small/two-cell"], **kw)
    assert len(out.read_text().splitlines()) == 3  # only the new instance ran
    assert again[0] == rows[0]
    s = summarise(again)
    assert s["proven_optimal"] == 3 and s["ea_exceeds_optimum"] == 0


def test_crossval_front_hypervolume(tmp_path):
    rows = run_crossval_coverage(["small/one-cell"], time_limit=20, pop_size=16, max_gen=5, front=True,
                                 front_time_limit=10, out=None, ea_space=True)
    r = rows[0]
    assert r["front_exact_proven"] and r["front_exact"] == [[1.0, 2.0, 0.0]]
    assert 0 < r["hv_ratio_union"] <= 1 + 1e-12
    # the EA-space front is dominated by (or equal to) the problem's front
    assert r["front_ea_space_proven"] and all(p[0] <= 1 and p[1] <= 2 for p in r["front_ea_space"])
    assert r["hv_ratio"] <= r["hv_ratio_ea_space"] + 1e-12 and 0 < r["hv_ratio_ea_space"] <= 1 + 1e-12
    # what the chromosome can represent at best: between the EA's own HV ratio and 1
    (rep,) = summarise(rows)["representable_hv_ratio"]
    assert r["hv_ratio"] - 1e-12 <= rep <= 1 + 1e-12
    assert summarise(rows)["representable_gap_abs"] == [pytest.approx(r["exact_objective"] - r["ea_space_objective"])]


def test_crossval_warm_start_and_ea_space(tmp_path):
    rows = run_crossval_coverage(["small/two-cell"], time_limit=20, pop_size=16, max_gen=5, out=None,
                                 warm_start=True, ea_space=True)
    r = rows[0]
    assert r["exact_warm_start"]["used"] and not r["issues"]
    assert r["exact_status"] == "optimal"
    # the EA's space is a restriction: proven there, reported as feasible (never optimal for a restricted model)
    assert r["ea_space_status"] == "feasible" and r["ea_space_proven"] and "EA schedule space" in r["ea_space_scope"]
    # the EA's space is a subset of the problem's: optimum over it <= optimum; the EA <= both
    assert r["ea_space_objective"] <= r["exact_objective"] + 1e-9
    assert r["ea_objective"] <= r["ea_space_objective"] + 1e-9
    assert r["ea_space_gap_abs"] == pytest.approx(r["ea_space_objective"] - r["ea_objective"])


def test_crossval_reports_the_memetic_method_and_the_bound_scope():
    rows = run_crossval_coverage(["small/two-cell"], time_limit=20, pop_size=16, max_gen=5,
                                 front=True, front_time_limit=10, out=None, memetic=True)
    for r in rows:
        assert r["exact_status"] == "optimal" and r["exact_bound_scope"] == "full" and not r["issues"]
        assert r["memetic_objective"] <= r["exact_objective"] + 1e-9 and not r["memetic_exceeds_optimum"]
        assert r["memetic_gap_abs"] == pytest.approx(r["exact_objective"] - r["memetic_objective"])
        assert r["memetic_objective"] >= r["ea_objective"] - 1e-12  # its first stage is this EA
        assert 0 < r["hv_ratio_memetic"] <= 1 + 1e-12 and r["front_memetic"]
    s = summarise(rows)
    assert s["memetic_exceeds_optimum"] == 0 and s["max_memetic_gap_abs_proven"] >= s["mean_memetic_gap_abs_proven"]
    assert "memetic_exceeds_optimum" not in summarise([{k: v for k, v in r.items() if not k.startswith("memetic")}
                                                        for r in rows])
