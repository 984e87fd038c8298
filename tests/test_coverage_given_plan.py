"""`coverage solve --warm-start PLAN`: a given plan is certified (its ws and its gap to the Result's
bound, stats.given_plan), is the MILP's start and a candidate of every method, and bad plan files are
one-line errors with exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from airsurv_opt import cli_coverage_exact as X
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
from airsurv_opt.instances.coverage_small import small_instance
from airsurv_opt.result import Result, Status, relative_gap
from airsurv_opt.solve.coverage_solve import solve_coverage


def _one_visit_plan(inst) -> MissionPlan:
    """The first aircraft flies once, at 0 h, to the POI nearest its base; the others stay home."""
    b = int(inst.ac_base_node[0])
    near = int(np.argmin(inst.dist[b, :inst.n_pois]))
    plan = MissionPlan([[0.0]] + [[] for _ in range(inst.n_aircraft - 1)],
                       [[[near]]] + [[] for _ in range(inst.n_aircraft - 1)])
    assert evaluate_plan(inst, plan)["feasible"]
    return plan


def _app():
    app, cov = typer.Typer(), typer.Typer()
    cov.command("solve")(X.solve)
    cov.command("noop")(lambda: None)
    app.add_typer(cov, name="coverage")
    return app


def test_the_milp_certifies_a_given_plan():
    inst = small_instance(0)
    plan = _one_visit_plan(inst)
    ws = evaluate_plan(inst, plan)["ws"]
    res = solve_coverage(inst, time_limit=30, warm_start=plan)
    given = res.stats["given_plan"]
    assert res.status is Status.OPTIMAL and res.objective >= ws
    assert given["feasible"] and given["ws"] == pytest.approx(ws, abs=1e-12) and given["bound_scope"] == "full"
    assert given["gap"] == pytest.approx(relative_gap(ws, res.bound)) and given["gap"] > 0


def test_an_infeasible_given_plan_is_reported_and_left_out():
    inst = small_instance(0)
    plan = _one_visit_plan(inst)
    plan.takeoff[0][0] = -5.0  # (2.23)
    res = solve_coverage(inst, time_limit=30, warm_start=plan)
    given = res.stats["given_plan"]
    assert not given["feasible"] and given["ws"] is None and given["gap"] is None
    assert any("take-off before 0" in v for v in given["violations"])
    assert res.status is Status.OPTIMAL  # the solve itself is unchanged


@pytest.mark.parametrize("method", ["ti", "bound"])
def test_the_heuristic_methods_keep_a_given_plan(monkeypatch, method):
    """With heuristics that find nothing (stubbed), the given plan is the Result's plan, scored by the
    evaluator and set against the bound."""
    import airsurv_opt.heuristics.coverage_patrol as patrol
    import airsurv_opt.solve.coverage_memetic as memetic
    import airsurv_opt.solve.coverage_solve as coverage_solve
    import airsurv_opt.solve.coverage_timeindexed as ti_module

    def nothing(inst, **kw):
        return Result(problem="coverage", instance=inst.name, method="stub", status=Status.ERROR)

    monkeypatch.setattr(patrol, "plan_patrol", nothing)
    monkeypatch.setattr(memetic, "plan_memetic", nothing)
    monkeypatch.setattr(ti_module, "time_indexed_bound", lambda inst, **kw: {
        "ws_bound": 0.4, "master_value": None, "status": "time_limit", "plan": None, "time_s": 0.0})
    monkeypatch.setattr(coverage_solve, "CLOSING_MILP_MIN_S", 1e6)  # no closing MILP
    inst = small_instance(2)
    plan = _one_visit_plan(inst)
    ws = evaluate_plan(inst, plan)["ws"]
    res = solve_coverage(inst, method=method, time_limit=10, warm_start=plan)
    assert res.solution == plan.to_dict(inst) and res.objective == pytest.approx(ws, abs=1e-12)
    assert res.status is Status.TIME_LIMIT and res.bound >= ws
    assert res.stats["given_plan"]["gap"] == pytest.approx(res.gap)


def test_cli_reads_a_plan_or_a_result_and_refuses_another_instances_plan(tmp_path):
    inst = small_instance(0)
    plan_file, first, second = tmp_path / "plan.json", tmp_path / "first.json", tmp_path / "second.json"
    plan_file.write_text(json.dumps(_one_visit_plan(inst).to_dict(inst)))

    def solve(given, out):
        r = CliRunner().invoke(_app(), ["coverage", "solve", "small/seed-0", "--warm-start", str(given),
                                        "--time-limit", "30", "--json", "--out", str(out)])
        assert r.exit_code == 0, r.output
        return json.loads(out.read_text())["stats"]["given_plan"]

    assert solve(plan_file, first)["gap"] > 0
    # the Result written by --out holds the optimum: given back, it is certified with gap 0
    assert solve(first, second)["gap"] == pytest.approx(0.0, abs=1e-9)
    r = CliRunner().invoke(_app(), ["coverage", "solve", "small/seed-1", "--warm-start", str(plan_file), "--json"])
    assert r.exit_code == 2 and "is a plan of instance 'small/seed-0', not of 'small/seed-1'" in r.output
    assert len(r.output.strip().splitlines()) == 1


@pytest.mark.parametrize("given", [False, True])
def test_auto_falls_back_to_the_milp_with_or_without_a_given_plan(monkeypatch, given):
    """When ti cannot enumerate the routes, auto runs the MILP again from its plan (or the given one); the
    CLI passes warm_start=None explicitly, which once collided with that restart's own start."""
    import airsurv_opt.solve.coverage_solve as coverage_solve
    from airsurv_opt.errors import ParameterError

    def too_many_routes(inst, **kw):
        raise ParameterError("method: 'ti' enumerates every flight route, too many here")

    monkeypatch.setattr(coverage_solve, "solve_time_indexed", too_many_routes)
    inst = small_instance(2)  # its MILP proves nothing in 2 s
    plan = _one_visit_plan(inst) if given else None
    res = solve_coverage(inst, time_limit=8, warm_start=plan)
    assert res.stats["auto"] == "milp" and res.solution is not None and res.stats["bound_scope"] == "full"
    assert ("given_plan" in res.stats) == given
