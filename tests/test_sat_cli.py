"""`airsurv-opt sat run|list` and `bench sat`: JSON-only stdout, one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def run(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "airsurv_opt.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def _one_line_error(p, needle):
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr, p.stderr


def test_list_json():
    p = run("sat", "list", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout) == ["sat/fixed-target", "sat/random-target"]


def test_run_json_prints_only_the_result(tmp_path):
    out = tmp_path / "runs.jsonl"
    p = run("sat", "run", "sat/random-target", "--method", "spiral", "--runs", "2", "--seed", "3",
            "--executor", "serial", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    data = json.loads(p.stdout)  # nothing but the JSON on stdout
    assert data["problem"] == "sat" and data["method"] == "spiral" and data["instance"] == "sat/random-target"
    sol = data["solution"]
    assert sol["runs"] == 2 and data["stats"]["errors"] == 0
    assert data["objective"] == sol["target_pcrlb_at10"] and "lower is better" in data["stats"]["objective"]
    ev = data["evaluation"]
    assert ev["runs"] == 2 and ev["failed_runs"] == 0 and ev["verified"] is (ev["error_steps"] == 0)
    assert len(out.read_text().splitlines()) == 2  # JSON lines, one per run
    # resume: the same command reads the stored runs back and gives the same metrics
    p2 = run("sat", "run", "sat/random-target", "--method", "spiral", "--runs", "2", "--seed", "3",
             "--executor", "serial", "--out", str(out), "--json")
    assert json.loads(p2.stdout)["solution"]["target_curve"] == sol["target_curve"]


@pytest.mark.parametrize("args,needle", [
    (["sat", "run", "sat/fixed-target", "--method", "nope"], "--method"),
    (["sat", "run", "sat/nope"], "unknown sat instance"),
    (["sat", "run", "sat/fixed-target", "--runs", "0"], "--runs"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    _one_line_error(run(*args), needle)


def test_bad_instance_file_names_the_field(tmp_path):
    from airsurv_opt.instances.library import open_instance

    data = open_instance("sat", "sat/fixed-target").model_dump()
    data["uav_heading_deg"] = [0.0]
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(data))
    _one_line_error(run("sat", "run", str(f), "--method", "lawnmower"), "uav_heading_deg")
    data = open_instance("sat", "sat/fixed-target").model_dump()
    data["dt"] = data.pop("dt_s")  # a field name from before the unit suffixes
    f.write_text(json.dumps(data))
    _one_line_error(run("sat", "run", str(f), "--method", "lawnmower"), "field 'dt': renamed to 'dt_s'")
    f.write_text("{not json")
    _one_line_error(run("sat", "run", str(f)), "invalid JSON")


@pytest.mark.slow  # ~21 s: a whole (tiny) SAT benchmark through the CLI
def test_bench_writes_tables_json_and_plots(tmp_path):
    p = run("bench", "sat", "--out", str(tmp_path), "--runs", "2", "--exact-runs", "0", "--gap-seeds", "0",
            "--measure-n", "0", "--methods", "lawnmower,spiral", "--scenarios", "sat/random-target",
            "--executor", "serial")
    assert p.returncode == 0, p.stderr
    data = json.loads((tmp_path / "sat.json").read_text())
    assert data["machine"]["date"] and {r["method"] for r in data["monte_carlo"]} == {"lawnmower", "spiral"}
    assert all(r["runs"] == 2 for r in data["monte_carlo"])
    md = (tmp_path / "sat.md").read_text()
    assert "sat/random-target" in md and "lawnmower" in md
    assert (tmp_path / "sat-plots" / "sat-random-target-target-pcrlb.png").stat().st_size > 1000
    assert (tmp_path / "sat-plots" / "sat-random-target-spiral-3d.png").stat().st_size > 1000
    assert "4 row(s) computed now, 0 reused: reports written" in p.stdout
    # a rerun reuses every stored run, computes nothing, says so and leaves the reports byte-identical
    before = {f: (tmp_path / f).read_bytes() for f in ("sat.md", "sat.json")}
    p = run("bench", "sat", "--out", str(tmp_path), "--runs", "2", "--exact-runs", "0", "--gap-seeds", "0",
            "--measure-n", "0", "--methods", "lawnmower,spiral", "--scenarios", "sat/random-target",
            "--executor", "serial", "--json")
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)  # --json: only the summary
    assert summary["computed"] == 0 and summary["reused"] == 4 and "left unchanged" in summary["note"]
    assert [r["reused_runs"] for r in summary["monte_carlo"]] == [2, 2]
    assert {f: (tmp_path / f).read_bytes() for f in ("sat.md", "sat.json")} == before
    # one more run is computed, the reports are rewritten
    p = run("bench", "sat", "--out", str(tmp_path), "--runs", "3", "--exact-runs", "0", "--gap-seeds", "0",
            "--measure-n", "0", "--methods", "spiral", "--scenarios", "sat/random-target", "--executor", "serial",
            "--json")
    summary = json.loads(p.stdout)
    assert summary["computed"] == 1 and summary["reused"] == 2
    assert json.loads((tmp_path / "sat.json").read_text())["monte_carlo"][0]["runs"] == 3
