"""MTZ formulation (2.27)–(2.33), the undirected backends and brute force agree on small OPs.

Known optimum: ``op/tiny-6`` = 16 (hand-derived, see the instance's description).
"""

from __future__ import annotations

import pyomo.environ as pyo
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.orienteering import evaluate_op
from airsurv_opt.instances import load, make_op_instance, read_op_file
from airsurv_opt.instances.generators import random_op_instance
from airsurv_opt.models.orienteering import SubtourError, build_op_mtz_model, decode_directed_route
from airsurv_opt.result import Status
from airsurv_opt.solve.pyomo_backend import solve_op_mtz, solve_pyomo, solver_available
from op_brute import brute_force_optimum

HAS_HIGHS = solver_available("highs")
HAS_SCIP = solver_available("scip")
needs_highs = pytest.mark.skipif(not HAS_HIGHS, reason="HiGHS (highspy) not available")
needs_scip = pytest.mark.skipif(not HAS_SCIP, reason="SCIP (pyscipopt) not available")


def undirected_highs(inst, **kw):
    """The undirected model (models/op_undirected.py) in HiGHS, without warm start."""
    from airsurv_opt.solve.highs_op import solve_op_highs

    return solve_op_highs(inst, **kw)


def undirected_scip(inst, **kw):
    """The undirected model (models/op_undirected.py) in SCIP branch-and-cut, without warm start."""
    from airsurv_opt.solve.scip_op import solve_op_scip

    return solve_op_scip(inst, **kw)


def check_optimal(res, expected=None):
    assert res.status is Status.OPTIMAL, res.message
    assert res.evaluation["feasible"]
    assert res.bound is not None and res.bound >= res.objective - 1e-6
    if expected is not None:
        assert res.objective == pytest.approx(expected, abs=1e-6)


# ------------------------------------------------------------------ known optimum

SOLVES = [
    pytest.param(lambda i: solve_op_mtz(i, solver="highs", time_limit=20), id="mtz-highs", marks=needs_highs),
    pytest.param(lambda i: solve_op_mtz(i, solver="scip", time_limit=20), id="mtz-scip", marks=needs_scip),
    pytest.param(lambda i: solve_op_mtz(i, solver="scip", bilinear=True, time_limit=20), id="mtz-bilinear-scip",
                 marks=needs_scip),
    pytest.param(lambda i: undirected_highs(i, time_limit=20), id="undirected-highs", marks=needs_highs),
    pytest.param(lambda i: undirected_scip(i, time_limit=20), id="undirected-scip", marks=needs_scip),
]


@pytest.mark.parametrize("solve", SOLVES)
def test_tiny6_hand_derived_optimum(solve):
    inst = load("op/tiny-6")
    res = solve(inst)
    check_optimal(res, 16.0)
    assert res.solution["route"] in ([0, 2, 3, 4, 1],)
    assert brute_force_optimum(inst) == 16.0


@needs_highs
@pytest.mark.parametrize("name", ["op/base-loop-20", "op/random-25"])
def test_embedded_instances_mtz_equals_undirected(name):
    inst = load(name)
    mtz = solve_op_mtz(inst, solver="highs", time_limit=120)  # ~1 s; the limit only guards a loaded machine
    undirected = undirected_highs(inst, time_limit=120)
    check_optimal(mtz)
    check_optimal(undirected, mtz.objective)
    route = mtz.solution["route"]
    assert route[0] == inst.start and route[-1] == inst.end


# ---------------------------------------------------------- formulations agree

RANDOM = [(n, seed, closed) for closed in (False, True) for n, seed in ((5, 0), (7, 1), (8, 2), (9, 3), (10, 4), (10, 5))]


@pytest.mark.parametrize("n,seed,closed", RANDOM)
def test_random_tiny_all_methods_agree_with_brute_force(n, seed, closed):
    inst = random_op_instance(n, seed, closed=closed)
    expected = brute_force_optimum(inst)
    results = {}
    if HAS_HIGHS:
        results["mtz-highs"] = solve_op_mtz(inst, solver="highs", time_limit=20)
        results["undirected-highs"] = undirected_highs(inst, time_limit=20)
    if HAS_SCIP:
        results["undirected-scip"] = undirected_scip(inst, time_limit=20)
        results["mtz-scip"] = solve_op_mtz(inst, solver="scip", time_limit=20)
        results["mtz-bilinear-scip"] = solve_op_mtz(inst, solver="scip", bilinear=True, time_limit=20)
    if not results:
        pytest.skip("no solver available")
    for key, res in results.items():
        assert res.status is Status.OPTIMAL, (key, res.message)
        assert res.objective == pytest.approx(expected, abs=1e-6), key
        assert evaluate_op(inst, res.solution["route"]).feasible, key


@needs_highs
@pytest.mark.parametrize("closed", [False, True])
def test_prune_does_not_change_the_optimum(closed):
    inst = random_op_instance(9, 7, closed=closed, budget_fraction=0.35)
    pruned = solve_op_mtz(inst, solver="highs", time_limit=20)
    full = solve_op_mtz(inst, solver="highs", time_limit=20, prune=False)
    check_optimal(pruned)
    check_optimal(full, pruned.objective)
    assert full.stats["n_arcs"] >= pruned.stats["n_arcs"]
    m = build_op_mtz_model(inst, prune=False)
    # closed: all ordered pairs; open path: none into the start, none out of the end
    expected_arcs = inst.n * (inst.n - 1) if closed else (inst.n - 1) * (inst.n - 2) + 1
    assert len(m.A) == expected_arcs


# --------------------------------------------------------------- closed flights


@needs_highs
def test_closed_flight_from_base():
    inst = random_op_instance(8, 11, closed=True)
    assert inst.closed
    res = solve_op_mtz(inst, solver="highs", time_limit=20)
    check_optimal(res, brute_force_optimum(inst))
    route = res.solution["route"]
    assert route[0] == route[-1] == inst.start and len(route) >= 3


@needs_highs
def test_closed_flight_with_single_poi_uses_edge_twice():
    inst = make_op_instance(name="one-poi", points=((0, 0), (1, 0), (50, 50)), scores=(0, 4, 9),
                            start=0, end=0, budget=2.5)
    solves = [undirected_highs] + ([undirected_scip] if HAS_SCIP else [])
    for res in [solve(inst, time_limit=10) for solve in solves]:
        check_optimal(res, 4.0)
        assert res.solution["route"] == [0, 1, 0]
    check_optimal(solve_op_mtz(inst, solver="highs", time_limit=10), 4.0)


@needs_highs
@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("prune", [False, True])
def test_no_poi_within_reach_gives_trivial_route(closed, prune):
    inst = make_op_instance(name="far", points=((0, 0), (1, 0), (50, 50), (60, 40)), scores=(1, 2, 9, 9),
                            start=0, end=0 if closed else 1, budget=1.5)
    for res in (solve_op_mtz(inst, solver="highs", time_limit=10, prune=prune), undirected_highs(inst, time_limit=10)):
        check_optimal(res, 1.0 if closed else 3.0)
        assert res.solution["route"] == ([0, 0] if closed else [0, 1])


# ------------------------------------------------------------------ time limit


@pytest.mark.parametrize("solver", [pytest.param("highs", marks=needs_highs), pytest.param("scip", marks=needs_scip)])
def test_time_limit_is_never_reported_optimal(solver, op_data):
    inst = read_op_file(op_data / "set_66_1" / "set_66_1_050.txt")
    res = solve_op_mtz(inst, solver=solver, time_limit=1)
    assert res.status is Status.TIME_LIMIT, res.message
    # within 1 s SCIP may not finish its root node: then neither incumbent nor bound
    if res.objective is not None:
        assert res.evaluation["feasible"]
    if res.objective is not None and res.bound is not None:
        assert res.bound >= res.objective - 1e-6
        assert res.gap > 0


# ------------------------------------------------------------- model details


def test_decode_directed_route_and_subtours():
    inst = load("op/tiny-6")
    assert decode_directed_route(inst, [(3, 4), (0, 2), (4, 1), (2, 3)]) == [0, 2, 3, 4, 1]
    with pytest.raises(SubtourError, match="subtour"):
        decode_directed_route(inst, [(0, 2), (2, 1), (3, 4), (4, 3)])
    with pytest.raises(SubtourError):
        decode_directed_route(inst, [(0, 2), (2, 3)])  # never reaches the end


def test_mtz_model_structure():
    inst = load("op/tiny-6")
    lin = build_op_mtz_model(inst)
    bil = build_op_mtz_model(inst, bilinear=True)
    for m in (lin, bil):
        for name in ("leave_start", "enter_end", "flow", "visit_once", "budget", "position_ub", "mtz"):
            assert hasattr(m, name), name
        assert all(i != inst.end and j != inst.start for i, j in m.A)  # open path
        assert all(m.x[a].is_binary() for a in m.A)  # (2.33)
        assert len(m.S) == 4 and all(m.u[k].lb == 2 for k in m.S)  # point 5 is reachable (score 3)
    assert lin.mtz[2, 3].body.polynomial_degree() == 1
    assert bil.mtz[2, 3].body.polynomial_degree() == 2


@needs_highs
def test_solve_pyomo_reports_infeasible_and_bad_parameters():
    inst = load("op/tiny-6")
    m = build_op_mtz_model(inst)
    m.impossible = pyo.Constraint(expr=m.n_arcs >= len(m.A) + 1)
    out = solve_pyomo(m, "highs", time_limit=5)
    assert out.status == "infeasible" and out.objective is None
    with pytest.raises(ParameterError):
        solve_pyomo(m, "cplex", time_limit=5)
    with pytest.raises(ParameterError, match="bilinear"):
        solve_op_mtz(inst, solver="highs", bilinear=True)
