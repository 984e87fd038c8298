"""The CLI: --json prints only the Result, bad input exits 2 with one line, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from airsurv_opt import __version__
from cli_run import run_cli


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


# --------------------------------------------------------------------------- piped output, op list --json


def test_piped_tables_are_not_cut():
    p = run_cli("crossval", "op", "op/tiny-6", "op/base-loop-20", "--time-limit", "10")  # stdout is a pipe
    assert p.returncode == 0, p.stderr
    assert "op/base-loop-20" in p.stdout and "…" not in p.stdout
    assert max(len(line) for line in p.stdout.splitlines()) > 80  # wider than the COLUMNS=80 run_cli sets
    p = run_cli("op", "solve", "op/base-loop-20", "--method", "heuristic")
    assert p.returncode == 0, p.stderr
    assert "op/base-loop-20" in p.stdout and "…" not in p.stdout


def test_op_list_text_and_json():
    from airsurv_opt.instances.library import family_names, load

    p = run_cli("op", "list", "--json")
    assert p.returncode == 0, p.stderr
    entries = json.loads(p.stdout)
    assert [e["name"] for e in entries] == family_names("op")
    for e in entries:
        inst = load(e["name"])
        assert (e["points"], e["budget"], e["description"]) == (inst.n, inst.budget, inst.description)
    text = run_cli("op", "list").stdout.splitlines()
    assert [line.split(":")[0] for line in text] == family_names("op")


# --------------------------------------------------------------------------- bench op: honest resume

ONLY = "problem_1_budget_05.txt"  # one Tsiligirides instance, solved in milliseconds


def _bench(out, op_data, *args):
    p = run_cli("bench", "op", "--only", ONLY, "--data", str(op_data.parent), "--out", str(out), *args)
    assert p.returncode == 0, p.stderr
    return p


def _files(out):
    return {name: (out / name).read_bytes() for name in ("op.md", "op.json", "op.jsonl")}


def test_bench_op_rerun_computes_nothing_and_leaves_the_reports_unchanged(tmp_path, op_data):
    out = tmp_path / "bench"
    first = _bench(out, op_data, "--time-limit", "5")
    assert first.stderr.strip().splitlines()[-1] == f"1 row(s) computed now, 0 reused: reports written to {out}/ " \
                                                    "(op.md, op.json)"
    md = (out / "op.md").read_text()
    assert "This run computed 1 row(s) and reused 0" in md
    assert (f"Command: `airsurv-opt bench op --method bc --time-limit 5 --seed 0 --only {ONLY} "
            f"--data {op_data.parent} --out {out}`") in md
    assert "tsiligirides_1/tsiligirides_problem_1_budget_05.txt" in md and "time limit 5.0 s" in md
    before = _files(out)

    second = _bench(out, op_data, "--time-limit", "5")
    assert second.stderr.strip().splitlines() == [f"0 row(s) computed now, 1 reused: nothing new, reports in {out}/ "
                                                  "left unchanged"]
    assert _files(out) == before  # byte-identical, the journal included

    third = _bench(out, op_data, "--time-limit", "6")  # another task: recomputed, and the reports say so
    assert third.stderr.strip().splitlines()[-1].startswith("1 row(s) computed now, 0 reused: reports written")
    assert "time_limit 5.0 -> 6.0" in third.stderr and "Traceback" not in third.stderr
    assert "time limit 6.0 s" in (out / "op.md").read_text()
    assert len((out / "op.jsonl").read_text().splitlines()) == 2

    fourth = _bench(out, op_data, "--time-limit", "5")  # the 5 s row is reused, but the reports showed 6 s
    assert fourth.stderr.strip().splitlines()[-1].startswith("0 row(s) computed now, 1 reused: reports written")
    md = (out / "op.md").read_text()
    assert "time limit 5.0 s" in md and "This run computed 0 row(s) and reused 1" in md


def test_bench_op_json_prints_only_json(tmp_path, op_data):
    p = _bench(tmp_path, op_data, "--time-limit", "5", "--json")
    data = json.loads(p.stdout)
    assert (data["computed"], data["reused"]) == (1, 0)
    assert data["summary"]["all"]["instances"] == 1


def test_bench_op_task_is_the_whole_task(tmp_path, op_data):
    """A stored row is reused only for the same instance, data file, method, time limit, seed and version."""
    from airsurv_opt.benchmarks.op import run_op_benchmark

    run = dict(data_dir=op_data.parent, out_dir=tmp_path, time_limit=5, only=ONLY, progress=False)
    res = run_op_benchmark(**run)
    assert (res["computed"], res["reused"]) == (1, 0)
    (record,) = [json.loads(line) for line in (tmp_path / "op.jsonl").read_text().splitlines()]
    assert record["task"] == {"key": f"tsiligirides_1/tsiligirides_{ONLY}",
                              "path": str((op_data / "tsiligirides_1" / f"tsiligirides_{ONLY}").resolve()),
                              "time_limit": 5.0, "method": "bc", "seed": 0, "heuristic": "heuristic",
                              "version": __version__}
    assert (run_op_benchmark(**run)["computed"], run_op_benchmark(**{**run, "seed": 1})["computed"]) == (0, 1)
    stored = {**record, "task": {**record["task"], "version": "0.0.0"}}  # a row of another package version
    (tmp_path / "op.jsonl").write_text(json.dumps(stored) + "\n")
    res = run_op_benchmark(**run)
    assert (res["computed"], res["reused"]) == (1, 0)
    assert any("version '0.0.0' -> " in w for w in res["warnings"])


def test_bench_op_method_none_runs_the_heuristic_alone(tmp_path, op_data):
    """``--method none``: no exact solve, the heuristic's row checked against the optimum, own report files."""
    p = _bench(tmp_path, op_data, "--method", "none", "--time-limit", "5", "--json")
    summary = json.loads(p.stdout)["summary"]["all"]
    assert (summary["instances"], summary["exact_optimal"], summary["exact_median_time_s"]) == (1, 0, None)
    assert summary["heuristic_mean_gap"] is not None and summary["heuristic_median_time_s"] > 0
    assert not (tmp_path / "op.md").exists()
    md = (tmp_path / "op_heuristic.md").read_text()
    assert "`airsurv-opt bench op --method none`" in md and "--method none --time-limit 5" in md
    (record,) = [json.loads(line) for line in (tmp_path / "op_heuristic.jsonl").read_text().splitlines()]
    assert record["result"]["exact"] is None and record["result"]["heuristic"]["status"] == "feasible"


# --------------------------------------------------------------------------- start-up

HEAVY = ("numpy", "pydantic", "scipy", "pyomo", "pyscipopt", "highspy", "matplotlib", "casadi")


@pytest.mark.parametrize("argv", [None, ["airsurv-opt", "--help"]], ids=["import", "help"])
def test_the_cli_starts_without_heavy_libraries(argv):
    code = "import sys\n"
    if argv is None:
        code += "import airsurv_opt.cli\n"
    else:
        code += (f"sys.argv = {argv!r}\nimport contextlib, io, runpy\n"
                 "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
                 "    runpy.run_module('airsurv_opt.cli', run_name='__main__')\n")
    code += f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_bench_startup_writes_its_reports(tmp_path):
    """One round (six short processes); what is measured is not checked, only what is reported."""
    from airsurv_opt.benchmarks.startup import CASES, run_startup_benchmark

    res = run_startup_benchmark(rounds=1, out_dir=tmp_path)
    data = json.loads((tmp_path / "startup.json").read_text())
    assert set(data["cases"]) == set(CASES) and data["rounds"] == 1
    assert data["command"] == f"airsurv-opt bench startup --rounds 1 --out {tmp_path}"
    for name, case in data["cases"].items():
        assert len(case["times_s"]) == 1 and case["median_s"] == case["times_s"][0]
        assert len(case["cpu_times_s"]) == 1 and case["cpu_median_s"] == case["cpu_times_s"][0]
        assert case["target_ratio"] == CASES[name][1]
        assert case["within_target"] == (None if case["target_ratio"] is None else case["ratio"] <= case["target_ratio"])
    md = (tmp_path / "startup.md").read_text()
    assert f"Command: `{data['command']}`" in md and "op solve op/tiny-6 --method heuristic" in md
    assert res["note"] == f"reports written to {tmp_path}/ (startup.md, startup.json)"


@pytest.mark.parametrize("path", [["op", "solve"], ["op", "list"], ["bench", "op"], ["bench", "startup"],
                                  ["crossval", "op"], ["demo"]], ids=" ".join)
def test_every_op_option_has_help(path):
    from typer.main import get_command

    from airsurv_opt.cli import app

    command = get_command(app)
    for name in path:
        command = command.commands[name]
    assert command.help
    missing = [p.name for p in command.params if not (getattr(p, "help", None) or "").strip()]
    assert missing == [], f"{' '.join(path)}: options without help: {missing}"


def test_bench_op_writes_to_the_working_folder_by_default(tmp_path, op_data):
    p = run_cli("bench", "op", "--only", ONLY, "--data", str(op_data.parent), "--time-limit", "5", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in (tmp_path / "airsurv-runs" / "bench").iterdir()) == ["op.json", "op.jsonl", "op.md"]
    assert "--out airsurv-runs/bench`" in (tmp_path / "airsurv-runs" / "bench" / "op.md").read_text()
