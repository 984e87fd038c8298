"""`coverage solve --method cp`: the CP-SAT slot models (solve.coverage_cpsat). The relaxed model's
bound holds (never below a proven optimum), the restricted model's plans are feasible, the per-aircraft
value caps of f1-coupled aircraft cut no plan, and instances outside the method's scope are refused."""

from __future__ import annotations

import math

import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
from airsurv_opt.instances.coverage_small import fixture, generated, small_instance
from airsurv_opt.result import Status
from airsurv_opt.solve import coverage_cpsat as C
from airsurv_opt.solve.coverage_milp import solve_coverage_milp
from airsurv_opt.solve.coverage_solve import solve_coverage


@pytest.mark.parametrize("seed", [0, 6])
def test_cp_proves_the_milp_optimum_of_one_aircraft_instances(seed):
    inst = small_instance(seed)
    milp = solve_coverage_milp(inst, time_limit=60, kappa="full")
    assert milp.status is Status.OPTIMAL
    res = solve_coverage(inst, method="cp", time_limit=60)
    assert res.status is Status.OPTIMAL and res.stats["bound_scope"] == "full"
    assert res.objective == pytest.approx(milp.objective, rel=1e-6)
    assert res.bound >= milp.objective - 1e-12  # the relaxed model bounds every plan
    assert evaluate_plan(inst, MissionPlan.from_dict(inst, res.solution))["ws"] == pytest.approx(res.objective)


def test_the_relaxed_model_bounds_and_the_restricted_one_decodes_to_feasible_plans():
    from ortools.sat.python import cp_model

    inst = small_instance(1)
    values = {}
    for relaxed in (True, False):
        sm = C.build_slot_model(inst, relaxed=relaxed)
        solver = cp_model.CpSolver()
        solver.parameters.num_workers = 2
        assert solver.Solve(sm.model) == cp_model.OPTIMAL
        values[relaxed] = solver.ObjectiveValue() * sm.scale
        ev = evaluate_plan(inst, MissionPlan.from_dict(inst, C.decode(inst, sm, solver.Value)))
        if not relaxed:
            assert ev["feasible"] and ev["ws"] >= values[False] - 1e-9  # the model never overstates its plan
    optimum = solve_coverage_milp(inst, time_limit=60, kappa="full")
    assert optimum.status is Status.OPTIMAL
    assert values[False] - 1e-9 <= optimum.objective <= values[True] + 1e-12


def test_coupled_aircraft_are_proven():
    """small/twin-8: two aircraft on two AOIs, coupled by f1 (2.9) only; cp proves the MILP's optimum."""
    inst = generated("small/twin-8")
    milp = solve_coverage_milp(inst, time_limit=120, kappa="full")
    assert milp.status is Status.OPTIMAL
    res = solve_coverage(inst, method="cp", time_limit=120)
    assert res.status is Status.OPTIMAL
    assert res.objective == pytest.approx(milp.objective, rel=1e-6)


def _run(sm, limit, name):
    from ortools.sat.python import cp_model

    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 2
    solver.parameters.max_time_in_seconds = max(limit, 0.01)
    return solver, solver.Solve(sm.model)


def test_the_caps_keep_every_plan_the_evaluator_accepts():
    """small/twin-12 (caps on both aircraft): the relaxed model with every cap, its routes and take-offs
    fixed to a feasible plan's (take-offs rounded down to units), stays feasible with a model ws >= the
    evaluator's. The caps: aircraft A1's; the plans: the patrol heuristic's and A1's part of it."""
    from ortools.sat.python import cp_model

    from airsurv_opt.heuristics.coverage_patrol import plan_patrol

    inst = generated("small/twin-12")
    caps = {0: C.component_caps(inst, 0, unit_h=C.DEFAULT_UNIT_H, deadline=math.inf, run=_run)}
    assert caps[0]["caps"]  # the test needs caps to cut with
    patrol = MissionPlan.from_dict(inst, plan_patrol(inst, seed=0, time_limit=5).solution)
    plans = [patrol] + [MissionPlan([t if b == a else [] for b, t in enumerate(patrol.takeoff)],
                                    [p if b == a else [] for b, p in enumerate(patrol.paths)]) for a in (0,)]
    for plan in plans:
        ev = evaluate_plan(inst, plan)
        assert ev["feasible"]
        sm = C.build_slot_model(inst, relaxed=True)
        for a, bounds in caps.items():
            C.add_caps(sm, a, bounds)
        routes = {a: {tuple(int(c) for c in r[r >= 0]): k for k, r in enumerate(sm.routes[a].cells)} for a in range(2)}
        for a, slots in enumerate(sm.slots):
            for w, (flown, route, T) in enumerate(slots):
                if w < len(plan.paths[a]):
                    sm.model.Add(flown == 1)
                    sm.model.Add(route == routes[a][tuple(plan.paths[a][w])])
                    sm.model.Add(T == math.floor(ev["takeoff_h"][a][w] / sm.unit))
                else:
                    sm.model.Add(flown == 0)
        solver, status = _run(sm, 60, "")
        assert status == cp_model.OPTIMAL
        assert solver.ObjectiveValue() * sm.scale >= ev["ws"] - 1e-9


def test_a_given_plan_is_a_candidate():
    inst = fixture("one-cell")
    plan = MissionPlan([[0.0]], [[[0]]])
    res = solve_coverage(inst, method="cp", time_limit=30, warm_start=plan)
    assert res.stats["given_plan"]["feasible"] and res.objective >= res.stats["given_plan"]["ws"] - 1e-12


@pytest.mark.parametrize("name, message", [
    ("small/seed-3", r"needs each POI within reach of one aircraft only"),
])
def test_out_of_scope_instances_are_refused(name, message):
    with pytest.raises(ParameterError, match=message):
        C.check_cpsat_instance(generated(name))
