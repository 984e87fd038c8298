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


def test_coupled_aircraft_caps_cut_no_plan_and_the_twin_is_proven():
    """small/twin-8: two aircraft on two AOIs, coupled by f1 (2.9) only; the caps of each aircraft
    hold for its part of a plan the MILP proves optimal, and cp proves the same optimum."""
    inst = generated("small/twin-8")
    milp = solve_coverage_milp(inst, time_limit=120, kappa="full")
    assert milp.status is Status.OPTIMAL
    res = solve_coverage(inst, method="cp", time_limit=120)
    assert res.status is Status.OPTIMAL
    assert res.objective == pytest.approx(milp.objective, rel=1e-6)
    assert sum(res.stats["aircraft_caps"].values()) > 0  # the caps were computed and used


def test_caps_hold_for_the_optimal_plan_of_each_aircraft():
    from ortools.sat.python import cp_model

    inst = generated("small/twin-8")

    def run(sm, limit, name):
        solver = cp_model.CpSolver()
        solver.parameters.num_workers = 2
        solver.parameters.max_time_in_seconds = max(limit, 0.01)
        return solver, solver.Solve(sm.model)

    for a in range(inst.n_aircraft):
        bounds = C.component_caps(inst, a, unit_h=C.DEFAULT_UNIT_H, deadline=math.inf, run=run)
        assert bounds["best"] is not None and bounds["caps"]
        sm = C.build_slot_model(inst, relaxed=True, aircraft=[a])
        for (tau, k), cap in bounds["caps"].items():  # each cap is what its level's own solve proves
            level = C.build_slot_model(inst, relaxed=True, aircraft=[a])
            level.model.Add(level.profile[a][tau] >= k)
            solver, status = run(level, 60, "")
            if cap is None:
                assert status == cp_model.INFEASIBLE
            else:
                assert status == cp_model.OPTIMAL and solver.ObjectiveValue() <= cap + 1e-6 <= bounds["best"] + 1e-6
        assert len(sm.windows) == inst.n_windows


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
