"""Exact OP backends: the undirected model description, branch-and-cut (SCIP), HiGHS loop,
against oracles and each other."""

from __future__ import annotations

import highspy
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from airsurv_opt.data import op_optima
from airsurv_opt.instances import load, read_op_file
from airsurv_opt.instances.generators import random_op_instance
from airsurv_opt.models.op_graph import build_op_graph
from airsurv_opt.models.op_undirected import build_op_undirected
from airsurv_opt.orienteering import solve_op
from airsurv_opt.result import Status
from airsurv_opt.solve.highs_op import solve_op_highs
from airsurv_opt.solve.op_separation import mincut_cuts, separate
from airsurv_opt.solve.scip_op import solve_op_scip
from op_brute import brute_force_optimum, brute_force_route

EXACT = ("bc", "highs", "mtz", "scip")


def _optimal(res, expected=None):
    assert res.status is Status.OPTIMAL, (res.status, res.message)
    assert res.evaluation["feasible"] and res.gap == 0.0
    if expected is not None:
        assert res.objective == pytest.approx(expected)
    return res.objective


@pytest.mark.parametrize("method", EXACT)
def test_tiny6_hand_derived_optimum(method):
    res = solve_op(load("op/tiny-6"), method, time_limit=30)
    _optimal(res, 16)
    assert res.solution["route"] == [0, 2, 3, 4, 1] or res.solution["route"] == [0, 4, 3, 2, 1]


@pytest.mark.parametrize("name", ["op/random-25", "op/base-loop-20", "op/default-40"])
def test_embedded_instances_all_exact_methods_agree(name):
    inst = load(name)
    values = {m: _optimal(solve_op(inst, m, time_limit=60)) for m in ("bc", "highs")}
    values["mtz"] = _optimal(solve_op(inst, "mtz", time_limit=60)) if inst.n <= 25 else values["bc"]
    assert len(set(values.values())) == 1, values


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(3, 9), seed=st.integers(0, 10_000), closed=st.booleans(), frac=st.floats(0.2, 0.9))
def test_branch_and_cut_equals_brute_force(n, seed, closed, frac):
    inst = random_op_instance(n, seed, closed=closed, budget_fraction=frac)
    opt = brute_force_optimum(inst)
    bc = solve_op_scip(inst, time_limit=30)
    hi = solve_op_highs(inst, time_limit=30)
    _optimal(bc, opt)
    _optimal(hi, opt)
    heur = solve_op(inst, "heuristic", seed=seed)
    assert heur.objective <= opt + 1e-9


def test_warm_start_does_not_change_the_optimum():
    inst = load("op/random-25")
    cold = solve_op(inst, "bc", warm_start=False)
    warm = solve_op(inst, "bc", warm_start=True)
    assert cold.objective == warm.objective and cold.seed is None and warm.seed == 0


@pytest.mark.parametrize("method", ["bc", "highs"])
def test_time_limit_reports_incumbent_bound_gap_never_optimal(oplib_data, method):
    inst = read_op_file(oplib_data / "gen3" / "pr107-gen3-50.oplib")  # bc: gap > 10 % after 60 s
    res = solve_op(inst, method, time_limit=3.0)
    assert res.status is Status.TIME_LIMIT, res.status
    assert res.objective is not None and res.bound >= res.objective and res.gap > 0
    assert res.evaluation["feasible"]


def test_preprocessing_drops_only_unreachable_points_and_edges():
    inst = random_op_instance(12, 5, budget_fraction=0.3)
    g = build_op_graph(inst)
    d = inst.dist
    for i in range(inst.n):
        assert (i in g.nodes) == (d[inst.start, i] + d[i, inst.end] <= inst.budget + 1e-6)
    for a, b in g.edges:
        assert min(d[inst.start, a] + d[a, b] + d[b, inst.end], d[inst.start, b] + d[b, a] + d[a, inst.end]) <= inst.budget + 1e-6
    no_edge = {(int(a), int(b)) for a in g.customers for b in g.customers if a < b and g.edge_id(a, b) is None}
    assert {(int(a), int(b)) for a, b in g.conflicts} == no_edge


def _holds(row, values, tol=1e-9):
    lhs = float(row.coefs @ values[row.cols])
    return row.lo - tol <= lhs <= row.hi + tol


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(n=st.integers(3, 9), seed=st.integers(0, 10_000), closed=st.booleans(), frac=st.floats(0.2, 0.9))
def test_description_admits_the_optimal_route_at_its_score(n, seed, closed, frac):
    inst = random_op_instance(n, seed, closed=closed, budget_fraction=frac)
    value, route = brute_force_route(inst)
    assume(len(route) > 2 or not closed)  # a closed model visits a POI (cf. (2.28)); [base, base] is trivial
    op = build_op_undirected(inst)
    values = op.start_values(route)
    assert values is not None
    assert ((op.lower <= values) & (values <= op.upper)).all()
    assert all(_holds(row, values) for row in op.rows)
    assert float(op.objective @ values) + op.graph.base_score == pytest.approx(value)
    assert not separate(op.graph, *op.point(values), fractional=True)  # no GSEC cuts a route
    assert op.route(values) in (route, route[::-1])


def test_description_columns_rows_and_gsec():
    inst = load("op/tiny-6")
    op = build_op_undirected(inst)
    g = op.graph
    assert op.n_cols == len(g.edges) + len(g.customers) and (op.upper == 1).all()
    assert [r.name for r in op.rows] == [f"deg_{v}" for v in g.nodes] + ["budget"] + [
        f"conflict_{a}_{b}" for a, b in g.conflicts]
    deg = {r.name: r for r in op.rows}
    assert deg["deg_0"].lo == deg["deg_0"].hi == 1 and deg["deg_1"].lo == 1  # open path: start and end
    assert deg["deg_2"].lo == deg["deg_2"].hi == 0 and -2.0 in deg["deg_2"].coefs  # x(δ(i)) = 2 y_i
    assert deg["budget"].hi == pytest.approx(inst.budget) and deg["budget"].lo == -np.inf
    assert all(op.objective[op.y_col[i]] == inst.scores[i] for i in g.customers)
    assert (op.objective[: len(g.edges)] == 0).all()
    cut = op.gsec_row((2, 3, 4), 3)  # x(E(S)) ≤ y_2 + y_4
    assert cut.hi == 0 and sorted(cut.cols[cut.coefs < 0]) == [op.y_col[2], op.y_col[4]]
    assert set(cut.cols[cut.coefs > 0]) == set(g.inner_edges((2, 3, 4)))
    closed = build_op_undirected(random_op_instance(6, 0, closed=True, budget_fraction=2.0))
    at_base = (closed.graph.edges == 0).any(axis=1)
    assert (closed.upper[: len(at_base)] == np.where(at_base, 2, 1)).all()
    assert closed.rows[0].lo == closed.rows[0].hi == 2  # closed flight: deg(base) = 2


def test_route_of_column_values_and_subtours():
    inst = load("op/tiny-6")
    op = build_op_undirected(inst)
    assert op.route(op.start_values([0, 2, 3, 4, 1])) == [0, 2, 3, 4, 1]
    sub = np.zeros(op.n_cols)
    for a, b in [(0, 1), (2, 3), (3, 4), (2, 4)]:
        sub[op.graph.edge_id(a, b)] = 1
    assert op.route(sub) is None  # the triangle 2-3-4 is a subtour
    closed = build_op_undirected(random_op_instance(6, 0, closed=True, budget_fraction=2.0))
    assert closed.route(closed.start_values([0, 3, 0])) == [0, 3, 0]  # edge {0, 3} twice
    assert closed.route(closed.start_values([0, 3, 2, 0])) in ([0, 3, 2, 0], [0, 2, 3, 0])


def test_separation_finds_a_disconnected_cycle():
    inst = random_op_instance(8, 1, budget_fraction=2.0)
    g = build_op_graph(inst)
    x = np.zeros(len(g.edges))
    y = np.zeros(inst.n)
    y[[inst.start, inst.end]] = 1
    # the direct start-end path plus a triangle on three customers
    x[g.edge_id(inst.start, inst.end)] = 1
    tri = [int(v) for v in g.customers[:3]]
    for a, b in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[0], tri[2])]:
        x[g.edge_id(a, b)] = 1
    y[tri] = 1
    cuts = separate(g, x, y, fractional=False)
    assert len(cuts) == 1 and set(cuts[0].subset) == set(tri)
    half = x * 0.5
    yh = y.copy()
    yh[tri] = 0.5
    assert mincut_cuts(g, half, yh) or separate(g, half, yh)


def test_tsiligirides_published_optima(op_data):
    optima = op_optima(op_data.parent)
    for key in ["tsiligirides_1/tsiligirides_problem_1_budget_40.txt",
                "tsiligirides_2/tsiligirides_problem_2_budget_30.txt",
                "tsiligirides_3/tsiligirides_problem_3_budget_060.txt"]:
        res = solve_op(read_op_file(op_data / key), "bc", time_limit=60)
        _optimal(res, optima[key])


def test_highspy_has_no_usable_lazy_constraint_callback():
    """The reason the HiGHS backend is a cut-and-resolve loop: the callback is never called."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    for _ in range(4):
        h.addVar(0, 1)
    h.changeColsIntegrality(4, np.arange(4, dtype=np.int32), np.array([highspy.HighsVarType.kInteger] * 4))
    h.changeColsCost(4, np.arange(4, dtype=np.int32), -np.ones(4))
    h.addRow(-highspy.kHighsInf, 2.5, 4, np.arange(4, dtype=np.int32), np.ones(4))
    calls = []
    h.setCallback(lambda *args: calls.append(args[0]), None)
    h.startCallback(highspy.cb.HighsCallbackType.kCallbackMipDefineLazyConstraints)
    h.run()
    assert h.getInfo().objective_function_value == pytest.approx(-2)
    assert not calls, "HiGHS now calls the lazy-constraint callback: a HiGHS branch-and-cut became possible"
