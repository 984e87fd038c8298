"""Memetic OP search for OPLib-sized instances (airsurv_opt.heuristics.op_evolutionary)."""

from __future__ import annotations

import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.heuristics.op_evolutionary import EAParams, solve_op_evolutionary
from airsurv_opt.instances import load, read_op_file
from airsurv_opt.orienteering import METHODS, solve_op
from op_brute import brute_force_optimum
from test_op_heuristic import _check
from test_tsplib_reader import _explicit_file

#: a short search keeps the module fast; feasibility does not depend on the budget
SHORT = EAParams(iters=30, pop=4)


@pytest.mark.parametrize("name", ["gen1/berlin52-gen1-50.oplib", "gen2/eil76-gen2-50.oplib",
                                  "gen3/gr96-gen3-50.oplib", "gen1/brazil58-gen1-50.oplib"])
def test_oplib_routes_pass_the_evaluator(oplib_data, name):
    inst = read_op_file(oplib_data / name)
    result = solve_op_evolutionary(inst, seed=1, params=SHORT)
    route = _check(inst, result)
    assert route[0] == route[-1] == inst.start
    assert result.method == "ea" and result.seed == 1 and result.bound is None


def test_same_seed_same_route(oplib_data):
    inst = read_op_file(oplib_data / "gen2/berlin52-gen2-50.oplib")
    routes = {tuple(solve_op_evolutionary(inst, seed=3, params=SHORT).solution["route"]) for _ in range(2)}
    assert len(routes) == 1
    _check(inst, solve_op_evolutionary(inst, seed=4, params=SHORT))


def test_non_metric_explicit_instance_reaches_the_brute_force_optimum(tmp_path):
    """Random integer weights break the triangle inequality: lengths must be the evaluator's sums."""
    path, _ = _explicit_file(tmp_path)
    inst = read_op_file(path)
    assert (inst.shortest < inst.dist).any()
    best = brute_force_optimum(inst)
    for seed in range(5):
        res = solve_op_evolutionary(inst, seed=seed)
        route = _check(inst, res)
        assert route[0] == route[-1] == 2
        assert res.objective == best


@pytest.mark.parametrize("name", ["op/default-40", "op/base-loop-20"])
def test_embedded_instances_and_open_paths(name):
    inst = load(name)
    _check(inst, solve_op_evolutionary(inst, seed=0, params=SHORT))


def test_registered_in_solve_op(oplib_data):
    assert "ea" in METHODS
    inst = read_op_file(oplib_data / "gen1/att48-gen1-50.oplib")
    res = solve_op(inst, "ea", time_limit=30, seed=2)
    _check(inst, res)
    assert res.method == "ea" and res.seed == 2


def test_a_time_limit_only_caps_the_search(oplib_data):
    inst = read_op_file(oplib_data / "gen3/kroA100-gen3-50.oplib")
    _check(inst, solve_op_evolutionary(inst, seed=0, time_limit=1e-6))


@pytest.mark.parametrize("kwargs", [{"seed": -1}, {"seed": 1.5}, {"seed": True}, {"time_limit": 0},
                                    {"time_limit": -1.0}, {"time_limit": float("inf")}, {"time_limit": "1"},
                                    {"params": {"iters": 3}}])
def test_bad_parameters_are_refused(kwargs):
    with pytest.raises(ParameterError):
        solve_op_evolutionary(load("op/default-40"), **kwargs)


def test_bad_parameters_are_refused_by_solve_op():
    with pytest.raises(ParameterError):
        solve_op(load("op/default-40"), "ea", seed=-1)
    with pytest.raises(ParameterError):
        solve_op(load("op/default-40"), "ea", time_limit=0)
