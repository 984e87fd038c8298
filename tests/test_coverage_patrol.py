"""The cyclic patrol heuristic (heuristics.coverage_patrol) and ``coverage solve``'s facade
(solve.coverage_solve): plans scored by the one evaluator, bounds that hold, proofs only with one."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.evaluation.coverage import evaluate_plan
from airsurv_opt.heuristics.coverage_patrol import deadlines, partitions, patrol_plan, plan_patrol, tsp_cycle
from airsurv_opt.instances import load
from airsurv_opt.instances.coverage_small import fixture, fixture_optima, small_instance
from airsurv_opt.result import Result, Status
from airsurv_opt.solve.coverage_bounds import objective_bound
from airsurv_opt.solve.coverage_solve import choose_method, solve_coverage, with_relaxation_bound


@pytest.fixture(scope="module")
def s1():
    return load("coverage/scenario-1")


def test_deadlines_follow_the_windows_and_the_revisit_time(s1):
    # scenario 1: windows of Tc = 4 h every delta = 1 h over Tm = 24 h (last window starts at 20), Tr = 8 h
    last = np.array([0.0, 1.9, 2.0, 19.5, 21.0, 0.0])
    seen = np.array([False, True, True, True, True, True])
    # never visited: window 0 ends at 4; at 1.9 the next window starts at 2 (ends 6); at 2.0 (inside window 2)
    # the next starts at 3; at 19.5 the last window [20, 24]; at 21 no later window, Tr: 29; at 0.0 seen: [1, 5]
    assert deadlines(s1, last, seen).tolist() == [4.0, 6.0, 7.0, 24.0, 29.0, 5.0]


def test_patrol_plans_are_feasible_at_minimum_downtime():
    for seed in range(4):
        inst = small_instance(seed)
        for cells in partitions(inst):
            plan = patrol_plan(inst, [tsp_cycle(inst, c) for c in cells])
            ev = evaluate_plan(inst, plan)
            assert ev["feasible"], (seed, ev["violations"])
            for a in range(inst.n_aircraft):
                b, v = inst.ac_base_node[a], inst.ac_speed[a]
                tk = plan.takeoff[a]
                assert not tk or tk[0] == 0.0
                for w in range(len(tk) - 1):
                    seq = [b, *plan.paths[a][w], b]
                    landing = tk[w] + sum(inst.dist[i, j] for i, j in zip(seq[:-1], seq[1:])) / v
                    assert tk[w + 1] == pytest.approx(landing + inst.ac_dmin[a])  # (2.17) with zero wait


def test_patrol_cycle_visits_every_cell_once(s1):
    cells = sorted(int(c) for c in s1.aoi_sets[2])
    cyc = tsp_cycle(s1, cells, seed=3)
    assert sorted(cyc) == cells


def test_plan_patrol_is_reproducible_and_not_worse_than_its_starts():
    inst = small_instance(5)
    a = plan_patrol(inst, seed=2, kicks=2)
    b = plan_patrol(inst, seed=2, kicks=2)
    assert a.solution == b.solution and a.objective == b.objective
    assert a.stats["deterministic"] and a.status is Status.FEASIBLE
    assert a.objective >= max(s["start_ws"] for s in a.stats["starts"]) - 1e-12
    assert a.objective == pytest.approx(evaluate_plan(inst, _plan(inst, a))["ws"], abs=1e-12)
    assert a.objective <= objective_bound(inst) + 1e-12  # the relaxation bound holds


def test_solve_bound_proves_optimality_when_the_plan_reaches_the_relaxation_bound():
    inst = fixture("two-aircraft")
    r = solve_coverage(inst, method="bound", time_limit=10)
    assert r.status is Status.OPTIMAL and r.gap == 0.0
    assert r.bound == pytest.approx(objective_bound(inst)) and r.stats["bound_scope"] == "full"
    assert "relaxation" in r.stats["bound_source"] and "reaches the relaxation bound" in r.message
    assert r.stats["target_reached"]  # it stopped there: nothing better exists


def test_auto_uses_the_milp_on_small_instances_and_keeps_its_proofs():
    inst = fixture("one-cell")
    assert choose_method(inst) == "milp" and choose_method(inst, "bound") == "bound"
    r = solve_coverage(inst, kappa=None, time_limit=30)
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(fixture_optima()["one-cell"]["ws"])
    assert r.stats["relaxation_bound"] >= r.objective - 1e-12


def test_auto_uses_the_bound_mode_on_scenario_1(s1):
    assert choose_method(s1) == "bound"
    assert choose_method(s1, kappa=2) == "milp"  # caps asked for: that model


def _result(bound, objective, scope="full", status=Status.TIME_LIMIT):
    return Result(problem="coverage", instance="x", method="milp-ws", status=status, objective=objective,
                  bound=bound, sense="max", stats={"bound_scope": scope})


def test_relaxation_bound_tightens_full_scope_results_only():
    inst = fixture("two-cell")
    rb = objective_bound(inst)
    r = with_relaxation_bound(inst, _result(rb + 1.0, rb - 0.1), "ws", None)
    assert r.bound == pytest.approx(rb) and r.stats["bound_source"].startswith("relaxation")
    assert r.status is Status.TIME_LIMIT and r.gap == pytest.approx(0.1 / (rb - 0.1))
    reached = with_relaxation_bound(inst, _result(rb + 1.0, rb), "ws", None)
    assert reached.status is Status.OPTIMAL
    restricted = _result(rb + 1.0, rb, scope="kappa-restricted model", status=Status.FEASIBLE)
    assert with_relaxation_bound(inst, restricted, "ws", None) == restricted
    kept = with_relaxation_bound(inst, _result(rb - 0.05, rb - 0.1), "ws", None)
    assert kept.bound == pytest.approx(rb - 0.05) and kept.stats["bound_source"] == "milp"


def _plan(inst, res):
    from airsurv_opt.evaluation.coverage import MissionPlan

    return MissionPlan.from_dict(inst, res.solution)


def test_cli_plan_patrol_json_is_the_python_result():
    import json

    from cli_run import run_cli

    proc = run_cli("coverage", "plan", "small/seed-3", "--method", "patrol", "--seed", "1", "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    d = json.loads(proc.stdout)
    r = plan_patrol(small_instance(3), seed=1)
    assert d["method"] == "patrol" and d["solution"] == r.solution and d["objective"] == r.objective
