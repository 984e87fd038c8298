"""bench coverage: a tiny run writes the tables next to the thesis values; orderings are checked."""

from __future__ import annotations

import json

import pytest

from airsurv_opt.benchmarks.coverage import (
    _orderings,
    rewrite_markdown,
    run_coverage_benchmark,
)
from airsurv_opt.runner import ResumeWarning


def test_tiny_benchmark_writes_tables(tmp_path):
    res = run_coverage_benchmark(seeds=1, pop_size=8, max_gen=2, tables=["2.3"], out_dir=tmp_path, progress=False)
    md = (tmp_path / "coverage.md").read_text()
    assert "Table 2.3" in md and "[41.4]" in md and "Method-2" in md
    data = json.loads((tmp_path / "coverage.json").read_text())
    rows = data["summary"]["2.3"]
    assert rows["nsga2"]["n"] == 1 and rows["method2"]["all_feasible"]
    assert len((tmp_path / "coverage.jsonl").read_text().splitlines()) == 3
    assert rewrite_markdown(tmp_path) == md
    assert res["summary"]["2.3"]["method1"]["n"] == 1
    assert res["computed"] == 3 and "3 computed in this run, 0 reused" in md


def test_rerun_computes_nothing_and_leaves_the_reports_byte_identical(tmp_path):
    kw = dict(seeds=1, pop_size=8, max_gen=2, tables=["2.3"], methods=["method2"], out_dir=tmp_path, progress=False)
    first = run_coverage_benchmark(**kw)
    files = {n: (tmp_path / n).read_bytes() for n in ("coverage.md", "coverage.json")}
    again = run_coverage_benchmark(**kw)
    assert (first["computed"], again["computed"], again["reused"]) == (1, 0, 1)
    assert "nothing new" in again["note"] and "left unchanged" in again["note"]
    assert {n: (tmp_path / n).read_bytes() for n in files} == files
    with pytest.warns(ResumeWarning, match="max_gen 2 -> 3"):  # a different task: recomputed, reports rewritten
        changed = run_coverage_benchmark(**{**kw, "max_gen": 3})
    assert changed["computed"] == 1 and "written" in changed["note"]
    assert "--max-gen 3" in (tmp_path / "coverage.md").read_text()


def test_exact_benchmark_rerun_computes_nothing(tmp_path):
    from airsurv_opt.benchmarks.coverage_exact import run_coverage_exact_benchmark

    kw = dict(sizes=(1,), budgets=(20.0,), starts=("cold",), scenarios=(), kappa=1, flights=1, out_dir=tmp_path)
    first = run_coverage_exact_benchmark(**kw)
    md = (tmp_path / "coverage_exact.md").read_bytes()
    row = first["summary"]["ladder"][0]
    # flights=1 is below the derived cap: a proof for that restricted model is not status optimal
    assert first["computed"] == 1 and row["status"] == "feasible" and row["bound_scope"] == "flights-restricted model"
    again = run_coverage_exact_benchmark(**kw)
    assert (again["computed"], again["reused"]) == (0, 1) and "left unchanged" in again["note"]
    assert (tmp_path / "coverage_exact.md").read_bytes() == md


def test_orderings_report_both_outcomes():
    row = lambda f1, f2, v: {"f1": (f1, 0), "f2": (f2, 0), "neg_f3": (v, 0)}
    s = {"2.3": {"nsga2": row(41, 460, 0), "method1": row(37, 365, 0), "method2": row(42, 330, 0)},
         "2.4": {"nsga2": row(42, 445, 26), "method3": row(40, 441, 37), "method4": row(41, 472, 20)}}
    out = _orderings(s)
    assert any("method1" in o and "holds" in o and "f1" in o for o in out)
    assert any("method2" in o and "f1" in o and "DOES NOT HOLD" in o for o in out)
    assert any("method3" in o and o.endswith("holds") for o in out)
    assert any("method4" in o and "DOES NOT HOLD" in o for o in out)


def test_paired_violation_by_seed():
    from airsurv_opt.benchmarks.coverage import _paired_violation

    def rec(m, s, f3, mv):
        return {"key": f"coverage/scenario-1-tr4/{m}/pop8/seed{s}",
                "result": {"f3": f3, "minviol": {"f3": mv}}}

    ea = [(-1.0, 0.0), (-2.0, -0.1), (-3.0, 0.0), (-1.5, 0.0)]  # (f3 default, f3 least violation)
    m3 = [(-1.0, -2.0), (-1.0, -3.0), (-2.0, -2.5), (-4.0, -1.0)]
    by_key = {r["key"]: r for r in [rec("nsga2", s, *v) for s, v in enumerate(ea)]
              + [rec("method3", s, *v) for s, v in enumerate(m3)]}
    p = _paired_violation("2.4", by_key, 8, 4, lambda m: True)
    d = p["method3/default"]  # EA - M3 in -f3: 0, 1, 1, -2.5
    assert d["n"] == 4 and d["ea_less"] == 1 and d["ea_more"] == 2
    assert d["ci95"][0] < 0 < d["ci95"][1]
    v = p["method3/minviol"]  # -2, -2.9, -2.5, -1
    assert v["mean_diff"] == sum([-2, -2.9, -2.5, -1]) / 4 and v["ci95"][1] < 0
    assert "method4/default" not in p  # no Method-4 runs
    lines = _orderings({"2.4_paired": p})
    assert any("least-violation" in o and o.endswith("EA lower") for o in lines)
    assert any("default" in o and o.endswith("no significant difference") for o in lines)


def test_speed_run_is_a_resumable_task(monkeypatch, tmp_path):
    import airsurv_opt.benchmarks.coverage as bc

    calls = []

    def fake_speed_run(pop_size, seed, max_gen):
        calls.append((pop_size, seed, max_gen))
        return {"error": "stand-in"}  # rendered as a failed speed run

    monkeypatch.setattr(bc, "speed_run", fake_speed_run)
    kw = dict(seeds=1, pop_size=8, max_gen=2, tables=["speed"], out_dir=tmp_path, progress=False)
    first = run_coverage_benchmark(**kw)
    again = run_coverage_benchmark(**kw)
    assert calls == [(1024, 0, 2)] and (first["computed"], again["computed"], again["reused"]) == (1, 0, 1)
    assert "The speed run failed: stand-in" in (tmp_path / "coverage.md").read_text()
