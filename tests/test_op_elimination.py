"""The OP branch-and-cut's root: HiGHS cutting planes, Gomory–Hu separation, bound-driven elimination."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airsurv_opt.instances.generators import random_op_instance
from airsurv_opt.models.op_undirected import build_op_undirected
from airsurv_opt.result import Status
from airsurv_opt.solve.op_elimination import eliminate, granularity
from airsurv_opt.solve.op_root import HighsOP, root_cutting_planes
from airsurv_opt.solve.op_separation import GSEC, mincut_cuts
from airsurv_opt.solve.scip_op import solve_op_scip
from op_brute import brute_force_route


def _integer_scores(inst):
    return type(inst).model_validate({**inst.model_dump(), "scores": tuple(float(round(s)) for s in inst.scores)})


def _first_lp(model):
    """The LP relaxation without any GSEC: a fractional point with subtours to separate."""
    h = HighsOP(model)
    h.set_integer(False)
    h.run()
    return model.point(h.values())


def _max_violation(graph, x, y) -> float:
    """max over all S ⊆ customers, k ∈ S of 2 y_k − x(δ(S)) (start and end together), by enumeration."""
    best = -np.inf
    cust = [int(c) for c in graph.customers]
    for r in range(1, len(cust) + 1):
        for subset in itertools.combinations(cust, r):
            k = max(subset, key=lambda v: y[v])
            best = max(best, GSEC(subset, k).violation(graph, x, y))
    return best


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(4, 10), seed=st.integers(0, 10_000), closed=st.booleans(), frac=st.floats(0.2, 0.9))
def test_gomory_hu_separation_is_exact(n, seed, closed, frac):
    model = build_op_undirected(random_op_instance(n, seed, closed=closed, budget_fraction=frac))
    if model.graph.trivial:
        return
    x, y = _first_lp(model)
    worst = _max_violation(model.graph, x, y)
    cuts = mincut_cuts(model.graph, x, y)
    assert all(c.violation(model.graph, x, y) > 1e-6 for c in cuts)
    if worst > 1e-4:
        assert cuts and max(c.violation(model.graph, x, y) for c in cuts) == pytest.approx(worst, abs=1e-6)
    else:
        assert not cuts or worst > 1e-6


def test_gsec_row_forms_are_the_same_inequality():
    model = build_op_undirected(random_op_instance(12, 3, budget_fraction=0.7))
    x, y = _first_lp(model)
    values = np.concatenate([x, y[model.graph.customers]])
    g = model.graph
    for size in (2, 5, 9):  # the small sets take the x(E(S)) form, the large the x(δ(S)) form
        subset = tuple(int(v) for v in g.customers[:size])
        row = model.gsec_row(subset, subset[0])
        lhs = float(values[row.cols] @ row.coefs)
        violation = GSEC(subset, subset[0]).violation(g, x, y)  # x(E(S)) − y(S∖k)
        if np.isfinite(row.hi):
            assert set(row.cols[row.coefs > 0]) == set(g.inner_edges(subset))
            assert lhs - row.hi == pytest.approx(violation, abs=1e-9)
        else:
            assert set(row.cols[row.coefs > 0]) == set(g.boundary_edges(subset))
            assert (row.lo - lhs) / 2 == pytest.approx(violation, abs=1e-9)  # x(δ(S)) ≥ 2 y_k, halved
    assert not np.isfinite(model.gsec_row(tuple(int(v) for v in g.customers), int(g.customers[0])).hi)


def test_granularity_of_scores():
    assert granularity(np.array([2.0, 4.0, 6.0])) == 2
    assert granularity(np.array([0.0, 3.0, 9.0])) == 3
    assert granularity(np.array([1.5, 2.0])) == 0
    assert granularity(np.array([])) == 0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(4, 10), seed=st.integers(0, 10_000), closed=st.booleans(), frac=st.floats(0.2, 0.9),
       quality=st.sampled_from(["direct", "optimal", "one-less"]))
def test_elimination_keeps_every_improving_route(n, seed, closed, frac, quality):
    """Whatever the incumbent, the restricted model still holds the optimal route when that is better, and
    the branch-and-cut after elimination ends at the brute-force optimum."""
    inst = _integer_scores(random_op_instance(n, seed, closed=closed, budget_fraction=frac))
    opt, opt_route = brute_force_route(inst)
    model = build_op_undirected(inst)
    if model.graph.trivial:
        return
    incumbent = {"direct": [inst.start, inst.end], "optimal": opt_route,
                 "one-less": [v for v in opt_route if v not in opt_route[1:2]] if len(opt_route) > 3 else opt_route}[quality]
    from airsurv_opt.evaluation.orienteering import evaluate_op

    value = evaluate_op(inst, incumbent).objective
    root = root_cutting_planes(HighsOP(model), time.perf_counter() + 30)
    elim = eliminate(model, root, value)
    if opt > value + 0.5:
        assert not elim.proven
        start = elim.model.start_values(opt_route)
        assert start is not None and (start >= elim.model.lower - 1e-9).all()
    res = solve_op_scip(inst, time_limit=30, warm_start=incumbent)
    assert res.status is Status.OPTIMAL and res.objective == pytest.approx(opt) and res.gap == 0.0


def test_elimination_shrinks_a_real_instance(oplib_data):
    """eil51 (gen 2): with the heuristic's route most edges go, and bc proves the optimum the root alone
    does not."""
    from airsurv_opt.instances import read_op_file
    from airsurv_opt.orienteering import solve_op

    res = solve_op(read_op_file(oplib_data / "gen2" / "eil51-gen2-50.oplib"), "bc", time_limit=120)
    assert res.status is Status.OPTIMAL and res.objective == 1674
    assert res.stats["edges_dropped"] > res.stats["edges"] / 2
    assert res.stats["root_bound"] > res.objective
