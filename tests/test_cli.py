"""The CLI: --json prints only the Result, bad input exits 2 with one line, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from airsurv_opt import __version__


def run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "airsurv_opt.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_version():
    p = run("--version")
    assert p.returncode == 0 and __version__ in p.stdout


@pytest.mark.parametrize("method", ["bc", "highs", "mtz", "scip", "heuristic"])
def test_op_solve_json_prints_only_the_result(method):
    p = run("op", "solve", "op/tiny-6", "--method", method, "--json", "--seed", "3", "--time-limit", "20")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)  # nothing but the JSON on stdout
    assert data["schema"] == "airsurv_opt.result/1" and data["objective"] == 16
    assert data["seed"] == (None if method in ("mtz", "scip") else 3)  # MTZ solves take no seed
    assert data["method"] == method
    assert data["status"] == ("feasible" if method == "heuristic" else "optimal")
    for key in ("status", "objective", "bound", "gap", "time_s", "solution"):
        assert key in data


def test_op_solve_reads_files(tmp_path):
    f = tmp_path / "op.txt"
    f.write_text("10 1\n0 0 0\n2 0 0\n1 1 5\n1 -1 4\n9 9 100\n")
    p = run("op", "solve", str(f), "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["objective"] == 9


@pytest.mark.parametrize(
    "content, args, needle",
    [
        (None, ["op", "solve", "/no/such/file.txt"], "file not found"),
        ("", ["op", "solve", "{f}"], "empty file"),
        ("10 1\n0 0 0\n1 zz 0\n", ["op", "solve", "{f}"], "field 'y'"),
        ("10 1\n0 0 0\n1 1 0\n", ["op", "solve", "{f}", "--method", "nope"], "method"),
        ("10 1\n0 0 0\n1 1 0\n", ["op", "solve", "{f}", "--time-limit", "-1"], "time-limit"),
        ("10 1\n0 0 0\n1 1 0\n", ["crossval", "op", "{f}", "/no/such.txt"], "file not found"),
        (None, ["bench", "op", "--data", "/no/such/dir"], "data"),
        (None, ["bench", "ecm-global", "--scenario", "9.9", "--out", "{f}.d"], "scenario"),
        (None, ["coverage", "plan", "coverage/scenario-1", "--select", "best"], "select"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, content, args, needle):
    f = tmp_path / "bad.txt"
    if content is not None:
        f.write_text(content)
    p = run(*[a.replace("{f}", str(f)) for a in args])
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr


def test_crossval_op_json(tmp_path):
    out = tmp_path / "cv.jsonl"
    p = run("crossval", "op", "op/tiny-6", "op/base-loop-20", "--json", "--time-limit", "20", "--out", str(out))
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    assert [r["instance"] for r in rows] == ["op/tiny-6", "op/base-loop-20"]
    for r in rows:
        assert r["exact_status"] == "optimal" and r["heuristic_objective"] <= r["exact_objective"]
        assert not r["issues"]
    assert len(out.read_text().splitlines()) == 2


def test_demo_runs_on_the_embedded_default():
    p = run("demo", "--json", "--time-limit", "30")
    assert p.returncode == 0, p.stderr
    exact, heur = json.loads(p.stdout)
    assert exact["status"] == "optimal" and heur["objective"] <= exact["objective"]
