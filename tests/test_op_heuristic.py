"""Chao–Golden–Wasil OP heuristic (airsurv_opt.heuristics.orienteering)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airsurv_opt.data import op_optima
from airsurv_opt.evaluation.orienteering import evaluate_op
from airsurv_opt.heuristics.orienteering import CGWParams, cgw_route, solve_op_heuristic
from airsurv_opt.instances import available, load, make_op_instance, read_op_file
from airsurv_opt.instances.generators import random_op_instance
from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE
from airsurv_opt.result import Status
from op_brute import brute_force_optimum


def _check(inst, result):
    assert result.status is Status.FEASIBLE, result.message
    route = result.solution["route"]
    ev = evaluate_op(inst, route)
    assert ev.feasible, ev.violations
    assert ev.objective == pytest.approx(result.objective)
    assert ev.length <= inst.budget + LENGTH_TOLERANCE
    assert all(inst.reachable[v] for v in route)
    return route


@pytest.mark.parametrize("name", [n for n in available() if n.startswith("op/")])
@pytest.mark.parametrize("improve", [True, False])
def test_embedded_instances_pass_the_evaluator(name, improve):
    inst = load(name)
    result = solve_op_heuristic(inst, seed=0, improve=improve)
    _check(inst, result)
    assert result.method == "heuristic"
    assert result.solver == ("cgw+ils" if improve else "cgw")
    assert result.seed == 0
    assert result.bound is None and result.status is not Status.OPTIMAL


@pytest.mark.parametrize("name", ["op/default-40", "op/base-loop-20"])
def test_same_seed_same_route(name):
    inst = load(name)
    routes = {tuple(solve_op_heuristic(inst, seed=7).solution["route"]) for _ in range(2)}
    assert len(routes) == 1
    # the generator is the only source of randomness: cgw_route with equal generators agrees
    a = cgw_route(inst, np.random.default_rng(3))
    b = cgw_route(inst, np.random.default_rng(3))
    assert a == b
    # other seeds are allowed to differ, but must be feasible too
    _check(inst, solve_op_heuristic(inst, seed=8))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 8), seed=st.integers(0, 10_000), closed=st.booleans(), frac=st.floats(0.15, 0.9))
def test_never_beats_brute_force(n, seed, closed, frac):
    inst = random_op_instance(n, seed, closed=closed, budget_fraction=frac)
    opt = brute_force_optimum(inst)
    for improve in (True, False):
        result = solve_op_heuristic(inst, seed=seed, improve=improve)
        _check(inst, result)
        assert result.objective <= opt + 1e-9


def test_equals_brute_force_on_most_tiny_instances():
    hits = total = 0
    for seed in range(30):
        for closed in (False, True):
            inst = random_op_instance(8, seed, closed=closed)
            opt = brute_force_optimum(inst)
            result = solve_op_heuristic(inst, seed=0)
            _check(inst, result)
            total += 1
            hits += math.isclose(result.objective, opt, abs_tol=1e-9)
    assert hits >= 0.9 * total, f"optimum on only {hits}/{total}"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_closed_tours(seed):
    inst = random_op_instance(25, seed, closed=True)
    assert inst.closed
    route = _check(inst, solve_op_heuristic(inst, seed=seed))
    assert route[0] == route[-1] == inst.start
    assert len(set(route[1:-1])) == len(route) - 2 and inst.start not in route[1:-1]
    assert len(route) > 2  # the budget lets it collect something


def test_no_reachable_customer():
    # budget equal to the start-end distance: every customer lies outside the ellipse
    pts = ((0.0, 0.0), (4.0, 0.0), (2.0, 1.0), (1.0, -2.0), (5.0, 5.0))
    inst = make_op_instance(name="none-reachable", points=pts, scores=(0, 0, 5, 3, 9), start=0, end=1, budget=4.0)
    assert inst.reachable.sum() == 2
    result = solve_op_heuristic(inst)
    assert _check(inst, result) == [0, 1]
    assert result.objective == 0.0


def test_closed_tour_with_zero_budget():
    pts = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
    inst = make_op_instance(name="closed-zero", points=pts, scores=(0, 2, 3), start=0, end=0, budget=0.0)
    assert _check(inst, solve_op_heuristic(inst)) == [0, 0]


def test_all_scores_zero():
    base = random_op_instance(12, 5)
    inst = make_op_instance(**{**base.model_dump(), "name": "zero", "scores": (0.0,) * base.n})
    result = solve_op_heuristic(inst)
    assert _check(inst, result) == [inst.start, inst.end]
    assert result.objective == 0.0


def test_time_limit_zero_still_returns_a_feasible_route():
    inst = load("op/default-40")
    _check(inst, solve_op_heuristic(inst, time_limit=0.0))


def test_params_are_recorded_and_respected():
    inst = load("op/random-25")
    result = solve_op_heuristic(inst, params=CGWParams(K=2, I=1, ils_iters=3))
    _check(inst, result)
    assert result.stats["params"]["K"] == 2
    assert result.stats["cgw_loops"] <= 2 * 2


# (file, budget) pairs of Tsiligirides (1984) instances; the optimum is read from optima.tsv
# (which agrees with Fischetti, Salazar-González & Toth 1998).
TSILIGIRIDES = [
    "tsiligirides_1/tsiligirides_problem_1_budget_25.txt",
    "tsiligirides_1/tsiligirides_problem_1_budget_50.txt",
    "tsiligirides_2/tsiligirides_problem_2_budget_30.txt",
    "tsiligirides_2/tsiligirides_problem_2_budget_45.txt",
    "tsiligirides_3/tsiligirides_problem_3_budget_040.txt",
    "tsiligirides_3/tsiligirides_problem_3_budget_080.txt",
]


def test_tsiligirides_published_optima(op_data):
    optima = op_optima(op_data)
    for f in TSILIGIRIDES:
        inst = read_op_file(op_data / f)
        result = solve_op_heuristic(inst, seed=0)
        _check(inst, result)
        assert result.objective == pytest.approx(optima[f]), f
