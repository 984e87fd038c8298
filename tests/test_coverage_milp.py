"""Exact coverage MILP (2.1)-(2.25): hand-derived optima, decode + evaluator agreement,
MTZ / visit-timing rejection of crafted plans, symmetry breaking keeps the optimum."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
from airsurv_opt.instances.coverage_small import fixture, fixture_optima, small_instance
from airsurv_opt.models.coverage import (
    BASE,
    build_coverage_model,
    decode_plan,
    fix_plan,
    sufficient_bounds,
)
from airsurv_opt.solve.coverage_milp import (
    hypervolume,
    nondominated,
    solve_coverage_milp,
)
from airsurv_opt.solve.pyomo_backend import solve_pyomo, solver_available

OPT = fixture_optima()


@pytest.mark.parametrize("name,obj", [(n, o) for n, d in OPT.items() for o in d if not o.endswith("_hard")])
def test_hand_derived_optima(name, obj):
    r = solve_coverage_milp(fixture(name), objective=obj, kappa=None, time_limit=30)
    assert r.status.value == "optimal", r.message
    assert r.stats["bounds"]["bounds_exact"]  # kappa=None: sufficient index bounds
    assert r.objective == pytest.approx(OPT[name][obj], abs=1e-6)
    assert r.bound == pytest.approx(OPT[name][obj], abs=1e-5)
    assert r.stats["agree"], r.message


def test_hard_revisit_infeasible():
    r = solve_coverage_milp(fixture("one-cell-tight"), objective="f2", revisit="hard", kappa=None, time_limit=30)
    assert r.status.value == "infeasible"
    r = solve_coverage_milp(fixture("one-cell"), objective="f2", revisit="hard", kappa=None, time_limit=30)
    assert r.status.value == "optimal" and r.evaluation["f3"] == pytest.approx(0.0)


@pytest.mark.skipif(not solver_available("scip"), reason="SCIP not available")
def test_scip_backend_agrees():
    r = solve_coverage_milp(fixture("one-cell"), objective="ws", solver="scip", kappa=None, time_limit=30)
    assert r.status.value == "optimal" and r.objective == pytest.approx(0.4, abs=1e-6) and r.stats["agree"]


def _random_feasible_plans(inst, rng, n):
    """Random feasible plans: random POI sequences (no immediate repeat), take-offs pushed
    as early as the downtime allows plus a random wait; kept when the evaluator accepts."""
    S, plans = inst.n_pois, []
    while len(plans) < n:
        paths, takeoff = [], []
        for a in range(inst.n_aircraft):
            t, pa, ta = float(rng.uniform(0, 1)), [], []
            for _ in range(int(rng.integers(1, 4))):
                p = [int(rng.integers(S))]
                for _ in range(int(rng.integers(0, 3))):
                    j = int(rng.integers(S))
                    if j != p[-1]:
                        p.append(j)
                pa.append(p)
                ta.append(t)
                fl = MissionPlan([[t] if b == a else [] for b in range(inst.n_aircraft)],
                                 [[p] if b == a else [] for b in range(inst.n_aircraft)])
                dur = evaluate_plan(inst, fl)["flight_time_h"][0]
                t = t + dur + float(inst.ac_dmin[a]) + float(rng.uniform(0, inst.ac_dmax[a] - inst.ac_dmin[a]))
            paths.append(pa)
            takeoff.append(ta)
        mp = MissionPlan(takeoff, paths)
        if evaluate_plan(inst, mp)["feasible"]:
            plans.append(mp)
    return plans


def test_decode_and_evaluator_agree_on_random_feasible_plans():
    """Fix the MILP's routing and take-offs to random feasible plans, solve the remaining
    (window, chain, violation) part, decode: same plan; MILP f1, f2, f3 == evaluator."""
    rng = np.random.default_rng(1)
    inst = fixture("two-cell")
    for mp in _random_feasible_plans(inst, rng, 4):
        for obj in ("f1", "f3"):  # maximise the free part so that f1 / f3 variables are tight
            m = build_coverage_model(inst, kappa=None, objective=obj, need=("f1", "f3"), symmetry=False)
            fix_plan(m, inst, mp)
            out = solve_pyomo(m, "highs", 30)
            assert out.status == "optimal", (mp, out.message)
            back = decode_plan(m, inst)
            assert back.paths == mp.paths
            np.testing.assert_allclose(sum(back.takeoff, []), sum(mp.takeoff, []), atol=1e-9)
            ev = evaluate_plan(inst, back)
            assert pyo.value(m.f2) == pytest.approx(ev["f2"])
            assert pyo.value(getattr(m, obj)) == pytest.approx(ev[obj], abs=1e-6)


def test_mtz_rejects_subtour():
    """(2.21): a flight b -> 0 -> b plus a detached cycle 0' <-> 1 (flow-feasible) is infeasible."""
    inst = fixture("two-cell")
    m = build_coverage_model(inst, kappa=None, objective="f2")
    for e in m.ARC:
        m.x[e].fix(0)
    ones = [(0, 0, BASE, 1, 0, 1), (0, 0, 0, 1, BASE, 2), (0, 0, 0, 2, 1, 1), (0, 0, 1, 1, 0, 2)]
    for e in ones:
        m.x[e].fix(1)
    assert solve_pyomo(m, "highs", 30).status == "infeasible"
    # the same arcs without the cycle are accepted
    for e in ones[2:]:
        m.x[e].fix(0)
    assert solve_pyomo(m, "highs", 30).status == "optimal"


def test_visit_timing_rejects_wrong_times():
    """(2.24): visit times follow the take-off and the legs exactly; a shifted visit time
    or a second flight taking off before the downtime (2.17) is rejected."""
    inst = fixture("one-cell")
    m = build_coverage_model(inst, kappa=None, objective="f2")
    good = MissionPlan([[1.0, 4.0]], [[[0], [0]]])
    fix_plan(m, inst, good)
    assert solve_pyomo(m, "highs", 30).status == "optimal"
    assert pyo.value(m.t[0, 0, 0, 1]) == pytest.approx(2.0) and pyo.value(m.t[0, 1, 0, 1]) == pytest.approx(5.0)
    m.t[0, 0, 0, 1].fix(2.5)  # loitering / wrong arrival time
    assert solve_pyomo(m, "highs", 30).status == "infeasible"
    m.t[0, 0, 0, 1].unfix()
    fix_plan(m, inst, MissionPlan([[1.0, 3.5]], [[[0], [0]]]))  # downtime 0.5 < 1 h
    assert solve_pyomo(m, "highs", 30).status == "infeasible"
    fix_plan(m, inst, MissionPlan([[1.0, 4.5]], [[[0], [0]]]))  # lands at 6.5 > Tm (2.19)
    assert solve_pyomo(m, "highs", 30).status == "infeasible"


@pytest.mark.parametrize("name,obj", [("two-aircraft", "ws"), ("two-aircraft", "f2"), ("two-cell", "f1"),
                                      ("two-cell", "ws")])
def test_symmetry_breaking_keeps_optimum(name, obj):
    inst = fixture(name)
    a = solve_coverage_milp(inst, objective=obj, kappa=None, symmetry=True, time_limit=60)
    b = solve_coverage_milp(inst, objective=obj, kappa=None, symmetry=False, time_limit=60)
    assert a.status.value == b.status.value == "optimal"
    assert a.objective == pytest.approx(b.objective, abs=1e-6)


def test_symmetry_breaking_keeps_optimum_seeded():
    inst = small_instance(2)
    kw = dict(objective="f2", kappa=1, flights=2, time_limit=60)
    a = solve_coverage_milp(inst, symmetry=True, **kw)
    b = solve_coverage_milp(inst, symmetry=False, **kw)
    # kappa=1, flights=2 are below the derived caps: a proof for that restricted model, not status optimal
    assert a.status.value == b.status.value == "feasible"
    assert a.stats["restricted_optimal"] and b.stats["restricted_optimal"]
    assert a.stats["bound_scope"] == "kappa/flights-restricted model"
    assert a.objective == pytest.approx(b.objective)


def test_bounds_reported_and_sufficient():
    inst = fixture("two-cell")
    suff = sufficient_bounds(inst)
    assert suff.visits_per_flight == [3] and suff.kappa == [[2, 2]]
    r = solve_coverage_milp(inst, objective="f2", kappa=1, flights=1, time_limit=30)
    b = r.stats["bounds"]
    assert b["flights_per_aircraft"] == [1] and b["kappa_max"] == 1 and not b["bounds_exact"]
    assert r.stats["bound_scope"] == "kappa/flights-restricted model"
    assert r.objective == 2.0  # one flight, each POI once: b -> 0 -> 1 -> b


def test_time_limit_semantics():
    r = solve_coverage_milp(small_instance(1), objective="ws", time_limit=1.0)
    assert r.status.value in ("time_limit", "optimal")
    if r.status.value == "time_limit" and r.objective is not None:
        assert r.bound >= r.objective - 1e-9 and r.gap is not None and r.stats["agree"]


def test_hypervolume_and_nondominated():
    pts = [[1, 1, 1], [0, 2, 0], [0, 1, 0]]
    assert nondominated(pts) == [[0.0, 2.0, 0.0], [1.0, 1.0, 1.0]]
    assert hypervolume([[1, 1, 1]], [0, 0, 0]) == pytest.approx(1.0)
    assert hypervolume([[1, 1, 1], [0.5, 2, 0.5]], [0, 0, 0]) == pytest.approx(1 + 0.5 * 1 * 0.5)


def test_relaxation_bounds_dominate_exact_and_ea():
    """The scenario bound (relaxation of the MILP) is >= the exact optimum on fixtures."""
    from airsurv_opt.benchmarks.coverage_exact import relaxation_bounds

    for name in ("one-cell", "two-cell", "two-aircraft"):
        inst = fixture(name)
        rb = relaxation_bounds(inst)
        for k in ("f1", "f2"):
            if k in OPT[name]:
                assert rb[f"{k}_bound"] >= OPT[name][k] - 1e-9
    assert relaxation_bounds(fixture("two-cell"))["f2_bound"] == 6  # tight here: 2 flights x 3 visits


def test_lp_relaxation_bound_is_upper_bound():
    from airsurv_opt.solve.coverage_milp import lp_relaxation_bound

    lp = lp_relaxation_bound(fixture("two-cell"), objective="f2", kappa=None)
    assert lp["status"] == "optimal" and lp["bound"] >= OPT["two-cell"]["f2"] - 1e-9


def test_f1_slot_linearisation_matches():
    r = solve_coverage_milp(fixture("one-cell"), objective="f1", kappa=None, f1_form="slots", time_limit=30)
    assert r.status.value == "optimal" and r.objective == pytest.approx(1.0) and r.stats["f1_form"] == "slots"
    assert r.stats["agree"]


# ---------------------------------------------------------------- MIP start and EA schedule space


def test_canonical_plan_relabels_identical_aircraft_and_scores_the_same():
    from airsurv_opt.instances.coverage_small import ladder_instance
    from airsurv_opt.solve.coverage_milp import canonical_plan

    inst = ladder_instance(4, 2)  # two identical aircraft at one base
    plan = MissionPlan([[2.0], [0.5, 3.0]], [[[0, 1]], [[2, 3], []]])
    can = canonical_plan(inst, plan)
    assert can.takeoff == [[0.5], [2.0]]  # aircraft ordered by first take-off, empty flight dropped
    assert can.paths == [[[2, 3]], [[0, 1]]]
    assert evaluate_plan(inst, can)["ws"] == pytest.approx(evaluate_plan(inst, plan)["ws"])


def test_mip_start_from_the_optimum_and_from_a_plan_outside_the_bounds():
    from airsurv_opt.solve.coverage_milp import load_mip_start

    inst = fixture("two-cell")
    cold = solve_coverage_milp(inst, kappa=None, time_limit=30)
    best = MissionPlan.from_dict(inst, cold.solution)
    m = build_coverage_model(inst, kappa=None, need=("f1", "f3"))
    info = load_mip_start(m, inst, best)
    assert info["used"], info
    assert info["milp_objective"] == pytest.approx(cold.objective, abs=1e-6)
    assert not any(v.fixed for v in m.component_data_objects(pyo.Var))  # everything unfixed again
    warm = solve_coverage_milp(inst, kappa=None, time_limit=30, warm_start=best)
    assert warm.status.value == "optimal" and warm.objective == pytest.approx(cold.objective, abs=1e-6)
    assert warm.stats["warm_start"]["used"]
    # kappa=1: a flight visiting POI 0 twice cannot be represented -> cold start, reason given
    m1 = build_coverage_model(inst, kappa=1, need=("f1", "f3"))
    twice = MissionPlan([[0.0]], [[[0, 1, 0]]])
    info = load_mip_start(m1, inst, twice)
    assert not info["used"] and "index bounds" in info["why"]


def test_ea_schedule_space_bounds_the_first_takeoff_and_never_beats_the_full_problem():
    inst = small_instance(6)
    full = solve_coverage_milp(inst, time_limit=60)
    sub = solve_coverage_milp(inst, time_limit=60, ea_schedule_space=True)
    assert full.status.value == "optimal" and full.stats["bound_scope"] == "full"
    assert sub.status.value == "feasible" and sub.stats["restricted_optimal"]  # proven for the EA space only
    lmax, Th, dmin = int(inst.ac_max_slots[0]), float(inst.slot_h), float(inst.ac_dmin[0])
    durs = iter(sub.evaluation["flight_time_h"])
    for takeoffs in sub.evaluation["takeoff_h"]:  # every take-off on the chromosome's grid (Fig. 2.4, (2.25))
        t_free = 0.0
        for t in takeoffs:
            slots = (t - t_free) / Th
            assert -1e-6 <= slots <= lmax + 1e-6 and abs(slots - round(slots)) < 1e-5
            t_free = t + next(durs) + dmin
    assert sub.objective <= full.objective + 1e-9
    assert "EA schedule space" in sub.stats["bound_scope"]


@pytest.mark.slow  # ~9 s
def test_ea_space_with_the_horizon_first_wait_lies_between():
    """small/seed-1: the optimum takes off at 1.32 h > l_max T_h = 1 h; allowing the first wait
    up to the horizon (on the slot grid) recovers most of it but never beats the full problem."""
    inst = small_instance(1)
    full = solve_coverage_milp(inst, time_limit=60)
    thesis = solve_coverage_milp(inst, time_limit=60, ea_schedule_space=True)
    ext = solve_coverage_milp(inst, time_limit=60, ea_schedule_space=True, first_wait="horizon")
    assert full.status.value == "optimal"
    assert thesis.stats["restricted_optimal"] and ext.stats["restricted_optimal"]
    assert thesis.objective < ext.objective - 1e-3 and ext.objective <= full.objective + 1e-9
    t0 = ext.evaluation["takeoff_h"][0][0]
    assert t0 > float(inst.ac_max_slots[0] * inst.slot_h) and abs(t0 / inst.slot_h - round(t0 / inst.slot_h)) < 1e-5
    assert "horizon" in ext.stats["bound_scope"]
    with pytest.raises(ParameterError, match="first_wait"):
        solve_coverage_milp(inst, ea_schedule_space=True, first_wait="late")


def test_complete_front_of_one_cell_tight_is_the_hand_derived_one():
    """one-cell-tight (Tr = 0.5 h, windows [tau, tau + 2], tau = 0..4): one flight, visit at 1 h: f1 = 0
    (windows from tau = 2 unseen), f2 = 1, f3 = -0.5; two flights, visits at t1 >= 1 and t2 >= t1 + 3
    (2 h flight + 1 h downtime): t1 = 1, t2 = 4 see every window (f1 = 1), violations 0.5 + 2.5: f3 = -3.
    The f2 sweep per f1 level finds both and nothing else (every sub-MILP proven)."""
    from airsurv_opt.solve.coverage_milp import pareto_front

    pf = pareto_front(fixture("one-cell-tight"), time_limit=30)
    assert pf["exact"] and pf["bound_scope"] == "full"
    assert np.allclose(pf["points"], [[0.0, 1.0, -0.5], [1.0, 2.0, -3.0]], atol=1e-6)
    assert pf["n_milps"] == len(pf["runs"]) == 6  # (f1 >= 0: f2 >= 0, 2, 3), (f1 >= 1: f2 >= 0, 3), f1 >= 2
