"""The index caps of the coverage MILP derived from the data hold every feasible plan (brute force on tiny
instances), and the scope/status rule of ``coverage solve``: ``stats.bound_scope`` is ``"full"`` exactly
when the bound holds for (2.1)-(2.25) as stated; ``optimal`` only then (issue 17, item 2)."""

from __future__ import annotations

import math

import pytest

from airsurv_opt.evaluation.coverage import TOL, MissionPlan, evaluate_plan
from airsurv_opt.instances.coverage import make_coverage_instance
from airsurv_opt.instances.coverage_small import FIXTURES, fixture, small_instance
from airsurv_opt.models.coverage import AUTO_KAPPA, model_bounds, sufficient_bounds
from airsurv_opt.result import Status
from airsurv_opt.solve.coverage_milp import bound_scope, scoped_status, solve_coverage_milp

TINY = [fixture(n) for n in FIXTURES] + [small_instance(s) for s in range(8)]


def _all_flights(inst, a):
    """Every single-period path aircraft a can fly (2.1), (2.13), (2.16), by depth-first enumeration:
    POI sequences without a repeat in a row whose closed length is <= T^f v (+ the evaluator's TOL);
    a prefix longer than that has no feasible extension (legs are >= 0)."""
    S, D, b = inst.n_pois, inst.dist, int(inst.ac_base_node[a])
    L = (float(inst.ac_max_flight[a]) + TOL) * float(inst.ac_speed[a])
    stack, out = [((i,), D[b, i]) for i in range(S)], []
    while stack:
        seq, length = stack.pop()
        if length > L:
            continue
        if length + D[seq[-1], b] <= L:
            out.append((seq, (length + D[seq[-1], b]) / float(inst.ac_speed[a])))
        stack += [(seq + (j,), length + D[seq[-1], j]) for j in range(S) if j != seq[-1]]
    return out


@pytest.mark.parametrize("inst", TINY, ids=lambda i: i.name)
def test_derived_caps_hold_every_flight_and_plan(inst):
    suff = sufficient_bounds(inst)
    for a in range(inst.n_aircraft):
        flights = _all_flights(inst, a)
        most = max(len(p) for p, _ in flights)
        per_poi = [max(p.count(i) for p, _ in flights) for i in range(inst.n_pois)]
        assert most <= suff.visits_per_flight[a]  # N_aw of (2.4), (2.21)
        assert all(k <= s for k, s in zip(per_poi, suff.sufficient_kappa[a]))  # |F_iaw|
        assert per_poi == suff.sufficient_kappa[a]  # and tight here: some flight needs every index
        # flights: W shortest flights back to back at the minimum downtime is the most any plan has
        # ((2.16)-(2.19), (2.23)); that plan is feasible, so the cap is reached and not exceeded
        path, dur = min(flights, key=lambda f: f[1])
        dmin, Tm = float(inst.ac_dmin[a]), float(inst.horizon_h)
        W = math.floor((Tm + dmin) / (dur + dmin) + 1e-9)
        assert W == suff.sufficient_flights[a]
        takeoff = [[w * (dur + dmin) if b == a else 0.0 for w in range(W)] for b in range(inst.n_aircraft)]
        paths = [[list(path) for _ in range(W)] if b == a else [] for b in range(inst.n_aircraft)]
        assert evaluate_plan(inst, MissionPlan([t if p else [] for t, p in zip(takeoff, paths)], paths))["feasible"]
        longer = MissionPlan([[w * (dur + dmin) for w in range(W + 1)] if b == a else []
                              for b in range(inst.n_aircraft)],
                             [[list(path)] * (W + 1) if b == a else [] for b in range(inst.n_aircraft)])
        assert not evaluate_plan(inst, longer)["feasible"]  # lands after Tm (2.19)


def test_hand_argument_two_cell():
    """Two cells 1 km apart, the base 1.3 km from each, T^f v = 4.6 km, Tm = 11 h, T^dmin = 1 h (fixture).
    A flight is b -> i (1.3) -> ... -> b (1.3) with legs of 1 km between the cells (2.1): 2.6 + (n - 1) <= 4.6
    (2.16), n <= 3 visits (b, 0, 1, 0, b); a cell twice needs the detour to the other one and back:
    2.6 + 2 (k - 1) <= 4.6, k <= 2; a flight lasts >= 2.6 h, so W 2.6 + (W - 1) 1 <= 11 ((2.17), (2.19)): W <= 3."""
    inst = fixture("two-cell")
    b = sufficient_bounds(inst)
    assert b.visits_per_flight == [3] and b.sufficient_kappa == [[2, 2]] and b.sufficient_flights == [3]
    assert b.exact


def test_no_finite_cap_for_degenerate_data():
    """Two cells at one point (overlapping AOIs on a global grid): b -> 0 -> 1 -> 0 -> ... costs nothing
    between the cells, so f2 (2.11) is unbounded and no finite kappa holds every plan: never "full"."""
    ac = {"aircraft_types": [{"name": "T", "speed_kmh": 1.0, "max_flight_time_h": 3.0, "min_downtime_h": 1.0,
                              "max_downtime_h": 2.0}], "aircraft": [{"name": "A1", "type": "T", "base": "B"}]}
    box = {"shape": "rectangle", "x_km": 0, "y_km": 0, "width_km": 1, "height_km": 1}
    inst = make_coverage_instance(name="dup", aois=[{"name": "E", **box}, {"name": "F", **box}], cell_size_km=1.0,
                                  grid_anchor="global", bases=[{"name": "B", "x_km": 0.5, "y_km": -0.5}],
                                  horizon_h=6.0, revisit_h=3.0, window_h=2.0, window_step_h=1.0, **ac)
    b = model_bounds(inst, "full")
    assert b.sufficient_kappa == [[None, None]] and not b.to_dict()["finite_caps"]
    assert b.kappa == [[AUTO_KAPPA, AUTO_KAPPA]] and b.scope == "kappa-restricted model"
    from airsurv_opt.solve.coverage_bounds import objective_bound, relaxation_bounds

    assert relaxation_bounds(inst)["f2_bound"] == float("inf")  # nor does the relaxation bound f2 or ws
    assert objective_bound(inst) is None and objective_bound(inst, "f1") == 2


def test_auto_uses_the_derived_caps_where_affordable():
    for inst in TINY:
        b = model_bounds(inst)  # the default, "auto"
        assert b.exact and b.scope == "full" and b.rule == "auto", inst.name
    assert model_bounds(small_instance(3), 2).scope == "kappa-restricted model"  # seed-3 needs 3
    assert model_bounds(small_instance(3), 3).scope == "full"
    assert model_bounds(small_instance(3), "full", flights=4).scope == "flights-restricted model"
    assert model_bounds(small_instance(3), 1, flights=1).scope == "kappa/flights-restricted model"


def test_auto_falls_back_to_a_named_restriction_on_a_thesis_scenario():
    from airsurv_opt.instances.library import open_instance

    inst = open_instance("coverage", "coverage/scenario-1")
    b = model_bounds(inst)
    assert max(max(k) for k in b.kappa) == AUTO_KAPPA and b.rule.startswith("auto: kappa=")
    assert b.scope == "kappa-restricted model" and b.flights_exact  # flights stay the derived caps
    assert model_bounds(inst, "full").scope == "full"


def test_scoped_status_rule():
    for st in Status:
        assert scoped_status(st, "full")[0] is st  # nothing changes for full scope
    st, msg, flags = scoped_status(Status.OPTIMAL, "kappa-restricted model")
    assert st is Status.FEASIBLE and flags["restricted_optimal"] and "kappa-restricted model only" in msg
    st, msg, flags = scoped_status(Status.INFEASIBLE, "kappa-restricted model")
    assert st is Status.INFEASIBLE and flags["restricted_infeasible"] and "may have plans" in msg
    assert scoped_status(Status.TIME_LIMIT, "kappa-restricted model")[0] is Status.TIME_LIMIT
    b = model_bounds(fixture("two-cell"))
    assert bound_scope(b) == "full"
    assert bound_scope(b, ea_schedule_space=True).startswith("EA schedule space")
    assert bound_scope(model_bounds(fixture("two-cell"), 1), True).endswith(", kappa-restricted model")


def test_solve_reports_scope_and_never_optimal_for_a_restricted_model():
    inst = fixture("two-cell")
    full = solve_coverage_milp(inst, objective="f2", time_limit=30)
    assert full.status.value == "optimal" and full.stats["bound_scope"] == "full"
    assert full.stats["restricted_optimal"] is False and full.objective == 6.0
    cut = solve_coverage_milp(inst, objective="f2", kappa=1, time_limit=30)  # b -> 0 -> 1 -> b per flight
    assert cut.stats["bound_scope"] == "kappa-restricted model" and cut.stats["restricted_optimal"]
    assert cut.status.value == "feasible" and cut.bound == pytest.approx(cut.objective)
    assert cut.objective < full.objective  # the restricted "optimum" is not the problem's
    assert "optimal for the kappa-restricted model only" in cut.message
    ea = solve_coverage_milp(fixture("one-cell"), time_limit=30, ea_schedule_space=True)
    assert ea.status.value == "feasible" and ea.stats["restricted_optimal"]
    assert ea.stats["bound_scope"].startswith("EA schedule space")


def test_kappa_rules_agree():
    from airsurv_opt.models.coverage import KAPPA_RULES as MODEL
    from airsurv_opt.solve.coverage_milp import KAPPA_RULES

    assert KAPPA_RULES == MODEL
