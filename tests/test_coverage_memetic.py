"""The memetic method (``coverage plan --method memetic``, beyond the thesis): never worse than its EA
stage (which is the plain EA), real improvements (local search and MILP steps), exact line search on
take-offs, reproducibility, the exact step's neighbourhoods, input errors. Small populations only."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, decode, evaluate_plan, evaluate_population
from airsurv_opt.heuristics.moea import plan_coverage
from airsurv_opt.heuristics.moea.chromosome import Context
from airsurv_opt.heuristics.moea.local_search import Scorer, best_shift, local_search, plan_from_mission, takeoffs
from airsurv_opt.heuristics.moea.memetic import MemeticParams, run_memetic
from airsurv_opt.heuristics.single_period import path_library
from airsurv_opt.instances import load
from airsurv_opt.instances.coverage_small import fixture, generated, small_instance
from airsurv_opt.result import Result
from airsurv_opt.solve.coverage_memetic import MilpImprover, plan_memetic

QUICK = MemeticParams(mem_gen=10, stall=3)
EA = dict(pop_size=8, max_gen=5, select="ws")


@pytest.fixture(scope="module")
def seed0():
    return small_instance(0)


def _ctx(inst, seed=0):
    return Context(inst, path_library(inst, seed))


def test_ea_stage_is_the_plain_ea_and_the_result_is_never_worse(seed0):
    """Without a time limit the first stage is ``plan_coverage(nsga2)`` with the same seed; the memetic
    plan is the §2.5.6 choice over a superset, so never worse (here strictly better)."""
    for inst in (seed0, small_instance(6)):
        ea = plan_coverage(inst, "nsga2", seed=1, **EA)
        me = plan_memetic(inst, seed=1, exact=False, memetic=QUICK, **EA)
        assert me.stats["ea_stage"]["ws"] == pytest.approx(ea.objective, abs=1e-12)
        assert me.objective >= ea.objective - 1e-12
        assert me.objective > ea.objective + 1e-3  # the local search alone improves on these
        assert me.stats["memetic"]["ls_improved"] >= 1
        # the Result is the EA's kind: same problem, plan form, evaluator verdict
        assert isinstance(me, Result) and me.method == "memetic" and me.problem == "coverage"
        ev = evaluate_plan(inst, MissionPlan.from_dict(inst, me.solution))
        assert ev["feasible"] and ev["ws"] == pytest.approx(me.objective, abs=1e-12)
        assert Result.from_json(me.to_json()).objective == me.objective


def test_milp_step_reaches_the_proven_optimum(seed0):
    """small/seed-0: HiGHS proves the full model (derived caps) optimal; the memetic method (MILP
    steps with a node limit) reaches that optimum and never exceeds the bound; the plain EA at the same
    population and generations does not."""
    from airsurv_opt.solve.coverage_milp import solve_coverage_milp

    exact = solve_coverage_milp(seed0, kappa=None, time_limit=60)
    assert exact.status.value == "optimal"
    ea = plan_coverage(seed0, "nsga2", seed=1, **EA)
    me = plan_memetic(seed0, seed=1, node_limit=50, memetic=QUICK, **EA)
    assert me.objective == pytest.approx(exact.objective, abs=1e-7)
    assert me.objective <= exact.bound + 1e-7
    assert ea.objective < exact.objective - 1e-3
    steps = me.stats["memetic"]["exact_steps"]
    assert any(s["accepted"] for s in steps) and me.stats["memetic"]["deterministic"]
    assert me.solver == "pymoo+highs"


def test_seeded_and_reproducible(seed0):
    a = plan_memetic(seed0, seed=3, node_limit=30, memetic=QUICK, **EA)
    b = plan_memetic(seed0, seed=3, node_limit=30, memetic=QUICK, **EA)
    assert a.solution == b.solution and a.evaluation == b.evaluation
    assert a.stats["best_ws_history"] == b.stats["best_ws_history"]
    assert [s.get("objective") for s in a.stats["memetic"]["exact_steps"]] == \
        [s.get("objective") for s in b.stats["memetic"]["exact_steps"]]


def test_line_search_on_a_take_off_is_exact(seed0):
    """The best shift over the breakpoints (f1 window ends, f3 kinks, interval ends) is at least the
    best of a fine grid of shifts over the same feasible interval."""
    from airsurv_opt.heuristics.moea.local_search import _retime_candidates, _shifted

    ctx = _ctx(seed0)
    ea = plan_coverage(seed0, "nsga2", seed=2, **EA)
    plan = plan_from_mission(ctx, MissionPlan.from_dict(seed0, ea.solution))
    scorer = Scorer(seed0, seed0.weights, "ws")
    tried = 0
    for w in range(len(plan.paths[0])):
        for mode in ("tail", "one"):
            cand = _retime_candidates(ctx, plan, 0, w, mode, 10**6, np.random.default_rng(0))
            q, _ = best_shift(ctx, scorer, plan, 0, w, mode, np.random.default_rng(0))
            if q is None:
                continue
            tried += 1
            grid = np.linspace(min(cand.min(), 0.0), max(cand.max(), 0.0), 2001)
            r = evaluate_population(seed0, [_shifted(ctx, plan, 0, w, mode, float(d)) for d in grid])
            assert r["feasible"].all()  # the interval is feasible throughout
            assert evaluate_plan(seed0, decode(seed0, q))["ws"] >= r["ws"].max() - 1e-9, (w, mode)
    assert tried


def test_take_offs_leave_the_grid_and_plans_round_trip(seed0):
    ctx = _ctx(seed0)
    ea = plan_coverage(seed0, "nsga2", seed=1, **EA)
    mp = MissionPlan.from_dict(seed0, ea.solution)
    plan = plan_from_mission(ctx, mp)
    assert evaluate_plan(seed0, decode(seed0, plan))["ws"] == pytest.approx(ea.objective, abs=1e-12)
    q, _, _ = local_search(ctx, Scorer(seed0, seed0.weights, "ws"), plan, np.random.default_rng(0), 2000)
    ev = evaluate_plan(seed0, decode(seed0, q))
    assert ev["feasible"] and ev["ws"] > ea.objective
    off = [t / seed0.slot_h for t in takeoffs(ctx, q, 0)]
    assert any(abs(s - round(s)) > 1e-6 for s in off)  # some take-off is off the T_h grid


def test_aircraft_neighbourhood_keeps_the_other_aircraft():
    inst = fixture("two-aircraft")
    ea = plan_coverage(inst, "nsga2", seed=0, **EA)
    from airsurv_opt.solve.coverage_milp import canonical_plan

    inc = canonical_plan(inst, MissionPlan.from_dict(inst, ea.solution))
    imp = MilpImprover(inst, seed=0, node_limit=20)
    for step in (0, 1):  # aircraft 0, then aircraft 1 free
        cand, info = imp(inc, step, None)
        assert info["neighbourhood"] == f"aircraft {step}" and cand is not None, info
        other = 1 - step
        assert cand.paths[other] == inc.paths[other]
        assert np.allclose(cand.takeoff[other], inc.takeoff[other], atol=1e-6)
        assert evaluate_plan(inst, cand)["ws"] >= evaluate_plan(inst, inc)["ws"] - 1e-7


def test_cp_sat_neighbourhood_on_disjoint_aircraft_is_feasible_and_reproducible():
    """small/twin-8 (aircraft reaching disjoint POIs): the cp-sat step comes first and returns an
    evaluator-feasible plan, the same on a second call; elsewhere it is not offered."""
    inst = generated("small/twin-8")
    plan = MissionPlan.from_dict(inst, plan_coverage(inst, "nsga2", seed=0, **EA).solution)
    imp = MilpImprover(inst, seed=0)
    assert imp.neighbourhoods[0] == ("cp-sat", 0)
    cand, info = imp(plan, 0, None)
    assert cand is not None and info["deterministic"] and info["hinted_flights"] > 0, info
    assert evaluate_plan(inst, cand)["feasible"]
    assert evaluate_plan(inst, cand)["ws"] >= evaluate_plan(inst, plan)["ws"] - 1e-9
    assert imp(plan, 0, None)[0].to_dict(inst) == cand.to_dict(inst)
    assert all(name != "cp-sat" for name, _ in MilpImprover(fixture("two-aircraft")).neighbourhoods)


def test_the_exact_step_switches_off_on_a_large_model():
    s1 = load("coverage/scenario-1")
    imp = MilpImprover(s1)
    plan = MissionPlan([[0.0], [0.0]], [[[0]], [[1]]])
    cand, info = imp(plan, 0, None)
    assert cand is None and info["disabled"] and "too large" in info["skipped"]


def test_time_limit_is_honoured_and_reported(seed0):
    r = plan_memetic(seed0, seed=0, time_limit=0.5, pop_size=8, max_gen=200, select="ws")
    assert r.evaluation["feasible"]
    assert r.stats["params"]["time_limit_s"] == 0.5
    st = r.stats["memetic"]
    assert not (st["time_limit_struck"] and st["deterministic"])  # a struck limit is reported


def test_bad_parameters(seed0):
    with pytest.raises(ParameterError, match="^time_limit"):
        plan_memetic(seed0, time_limit=math.nan)
    with pytest.raises(ParameterError, match="^time_limit"):
        plan_memetic(seed0, time_limit=-1.0)
    with pytest.raises(ParameterError, match="^pop_size"):
        plan_memetic(seed0, pop_size=2)
    with pytest.raises(ParameterError, match="^mem_gen"):
        run_memetic(seed0, memetic=MemeticParams(mem_gen=-1))
    with pytest.raises(ParameterError, match="^node_limit"):
        plan_memetic(seed0, node_limit=0)
    with pytest.raises(ParameterError, match="^method"):
        plan_coverage(seed0, "memetic")  # the EA entry does not run it: the MILP lives a layer above


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "airsurv_opt.cli", "coverage", "plan", *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_memetic_json_is_the_python_result():
    p = _cli("small/two-aircraft", "--method", "memetic", "--seed", "1", "--pop", "8", "--max-gen", "5", "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["method"] == "memetic" and res["status"] == "feasible"
    py = plan_memetic(fixture("two-aircraft"), seed=1, pop_size=8, max_gen=5)
    assert res["solution"] == py.solution and res["objective"] == py.objective


@pytest.mark.parametrize("args,name", [(["--method", "bogus"], "--method"),
                                       (["--method", "memetic", "--time-limit", "nan"], "--time-limit"),
                                       (["--time-limit", "5"], "--time-limit")])
def test_cli_bad_input_exits_2_with_one_line(args, name):
    p = _cli("small/seed-0", *args)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and p.stderr.startswith(f"error: {name}")


def test_patrol_immigrants_join_and_the_result_is_never_worse_than_them():
    """The first memetic generation receives the best cyclic patrol plans (heuristics.coverage_patrol);
    the memetic plan is never worse than the best of them (ws is the decision rule here)."""
    inst = small_instance(7)
    me = plan_memetic(inst, seed=0, exact=False, memetic=QUICK, **EA)
    patrol = me.stats["memetic"]["patrol_ws"]
    assert 1 <= len(patrol) <= QUICK.patrol
    assert me.objective >= max(patrol) - 1e-12
    off = plan_memetic(inst, seed=0, exact=False, memetic=MemeticParams(mem_gen=10, stall=3, patrol=0), **EA)
    assert "patrol_ws" not in off.stats["memetic"]


def test_front_sweep_finds_plans_of_more_visits():
    """The epsilon-constraint sweep: with f1 held at its level, the local search maximises f2 (EpsilonScorer's
    keys); the swept plans join the final front."""
    from airsurv_opt.heuristics.moea.local_search import EpsilonScorer

    inst = small_instance(3)
    ea = plan_coverage(inst, "nsga2", seed=0, **EA)
    ctx = _ctx(inst)
    start = plan_from_mission(ctx, MissionPlan.from_dict(inst, ea.solution))
    level = ea.evaluation["f1"]
    sc = EpsilonScorer(inst, inst.weights, "ws", f1_min=level)
    q, key, _ = local_search(ctx, sc, start, np.random.default_rng(0), 3000)
    ev = evaluate_plan(inst, decode(inst, q))
    assert ev["feasible"] and ev["f1"] >= level and ev["f2"] >= ea.evaluation["f2"]
    assert key[2] == ev["f2"]
    me = plan_memetic(inst, seed=0, exact=False, memetic=QUICK, **EA)
    assert me.stats["memetic"]["front_sweep"] >= 2
    front = np.array(me.stats["pareto_front"])
    assert front[:, 1].max() >= ev["f2"]  # the sweep reaches at least as many visits as this search


def test_target_stops_the_generations_once_reached(seed0):
    """``target`` (an upper bound, e.g. the time-indexed relaxation's) ends the memetic stage at the
    first generation whose incumbent reaches it; without it the same seed runs on."""
    free = plan_memetic(seed0, seed=3, node_limit=30, memetic=QUICK, **EA)
    first = free.stats["memetic"]["incumbent_ws"][0]
    hit = plan_memetic(seed0, seed=3, node_limit=30, memetic=QUICK, target=first, **EA)
    assert hit.stats["memetic"]["stop"] == "target" and hit.stats["memetic"]["generations"] == 1
    assert hit.objective >= first - 1e-12 and hit.evaluation["feasible"]
    assert free.stats["memetic"]["stop"] != "target"
    with pytest.raises(ParameterError, match="target"):
        plan_memetic(seed0, seed=3, memetic=QUICK, target=float("nan"), **EA)


def test_fitting_plan_drops_the_last_flights_until_the_schedule_fits():
    """Overlapping flights (as the time-indexed relaxation's plans may have) are pushed apart to
    T^dmin; what then lands after Tm goes, the latest take-off first."""
    from airsurv_opt.heuristics.moea.memetic import fitting_plan

    inst = small_instance(7)  # T^f 1.5 h, T^dmin 1 h, Tm 8 h: [0, 2, 0] takes 1.25 h
    ctx = _ctx(inst)
    fits = MissionPlan([[0.0, 2.0, 4.0, 6.0], []], [[[0, 2, 0]] * 4, []])
    q, dropped = fitting_plan(ctx, fits)
    assert dropped == 0 and takeoffs(ctx, q, 0) == pytest.approx([0.0, 2.25, 4.5, 6.75])
    q, dropped = fitting_plan(ctx, MissionPlan([[0.0, 1.5, 3.0, 4.5, 6.0], [0.0]], [[[0, 2, 0]] * 5, [[1]]]))
    assert dropped == 1 and len(q.paths[0]) == 4 and len(q.paths[1]) == 1
    assert evaluate_plan(inst, decode(inst, q))["feasible"]


def test_master_levels_propose_the_point_the_local_search_missed():
    """small/seed-7's exact front holds (3, 23, 0); the plain sweep found only (3, 24, -4) and (4, 22, 0).
    The relaxation at f1 >= 3, f2 >= 23 bounds f3 by 0, and the fine try's visit-flow plan of largest ws,
    fitted and searched at the level, reaches it (the other two plans reach only f2 = 22 there)."""
    from airsurv_opt.solve.coverage_memetic import MasterLevels

    inst = small_instance(7)
    levels = MasterLevels(inst)
    plans, info = levels("f2", 3.0, None, None)
    assert info["status"] == "optimal" and info["bound"] == pytest.approx(24.0) and len(plans) == 1
    plans, info = levels("f3", 3.0, 23.0, None, fine=True)
    assert info["grid_h"] == 0.05 and info["bound"] == pytest.approx(0.0, abs=1e-9)
    assert len(plans) == 3  # the plain master's largest ws, the visit-flow master's largest f3 and ws
    assert _searched_at_level(inst, plans, 3.0, 23.0)[-1] == 0.0  # the visit-flow master's largest ws


def test_master_levels_fine_try_proposes_the_plain_masters_plan_too():
    """small/seed-6's exact front holds (2, 7, -4). At f1 >= 2, f2 >= 7 the fine try's plain-master plan
    (the largest ws) is one the local search takes there; the visit-flow master's need not be."""
    from airsurv_opt.solve.coverage_memetic import MasterLevels

    inst = small_instance(6)
    plans, info = MasterLevels(inst)("f3", 2.0, 7.0, None, fine=True)
    assert _searched_at_level(inst, plans[:1], 2.0, 7.0) == [pytest.approx(-4.0, abs=1e-6)]


def _searched_at_level(inst, plans, f1_min, f2_min):
    """f3 of each plan, fitted and searched at the level (None: the search left the level)."""
    from airsurv_opt.heuristics.moea.local_search import EpsilonScorer
    from airsurv_opt.heuristics.moea.memetic import fitting_plan

    ctx, out = _ctx(inst), []
    sc = EpsilonScorer(inst, inst.weights, "ws", f1_min=f1_min, f2_min=f2_min)
    for plan in plans:
        start, _ = fitting_plan(ctx, plan)
        q, _, _ = local_search(ctx, sc, start, np.random.default_rng(0), 4000)
        ev = evaluate_plan(inst, decode(inst, q))
        ok = ev["feasible"] and ev["f1"] >= f1_min and ev["f2"] >= f2_min
        out.append(round(ev["f3"], 9) if ok else None)
    return out


def test_master_levels_switch_off_when_the_routes_are_too_many():
    from airsurv_opt.solve.coverage_memetic import MasterLevels

    levels = MasterLevels(load("coverage/scenario-1"))
    plans, info = levels("f2", 0.0, None, None)
    assert plans == [] and "routes" in info["skipped"] and info["deterministic"]
    assert levels("f3", 0.0, 0.0, None)[1]["skipped"] == info["skipped"]


def test_front_sweep_keeps_a_better_proposal_and_stops_at_its_bound():
    """With a proposer, a level's search also starts from the proposed plan; the better result stands,
    and once a plan reaches the proposer's bound no further (fine) try is asked for."""
    from airsurv_opt.heuristics.moea.local_search import _Moves
    from airsurv_opt.heuristics.moea.memetic import front_sweep

    inst = small_instance(6)
    ctx = _ctx(inst)
    best = MissionPlan([[0.0, 3.2836725609052797, 6.382949445058608]], [[[0, 2, 0], [1, 0], [0, 1]]])
    assert [evaluate_plan(inst, best)[k] for k in ("f1", "f2")] == [2.0, 7.0]  # the exact front's (2, 7, -4)
    ea = plan_coverage(inst, "nsga2", seed=0, **EA)
    calls = []

    def propose(f1_min, f2_min, fine):
        # the coarse try of the f2 levels says it had to drop flights: a fine try follows
        plans = [plan_from_mission(ctx, best)] if f2_min is None else []
        info = {"bound": 7.0 if f2_min is None and f1_min <= 2 else None, "dropped_flights": [int(not fine)] * len(plans)}
        calls.append(((f1_min, f2_min, fine), info))
        return plans, info

    swept = front_sweep(ctx, inst, inst.weights, [plan_from_mission(ctx, MissionPlan.from_dict(inst, ea.solution))],
                        np.random.default_rng(0), _Moves(ctx), 24, 2000, lambda: False, propose)
    rows = evaluate_population(inst, swept)
    assert any(f and f1 >= 2 and f2 >= 7 for f, f1, f2 in zip(rows["feasible"], rows["f1"], rows["f2"]))
    at = {key: info for key, info in calls}
    assert at[(1.0, None, False)]["accepted"]  # the proposal beat the population's best at f1 >= 1 (the EA's f1)
    assert at[(1.0, None, True)].get("bound_reached")  # the coarse plan dropped flights: a fine try, at the bound
    assert at[(0.0, None, False)].get("bound_reached") and (0.0, None, True) not in at  # f2 = 7 reached: done


def test_front_sweep_lifts_a_lower_levels_better_f3():
    """small/seed-4's exact front holds (1, 11, -0.2503). The level f1 >= 1, f2 >= 0 reaches only -0.2572
    from these starts; the level f1 >= 0 then finds (0, 11, -0.2503), and the second look lifts it to f1 = 1."""
    from airsurv_opt.heuristics.moea.local_search import _Moves
    from airsurv_opt.heuristics.moea.memetic import front_sweep

    inst = small_instance(4)
    ctx = _ctx(inst)
    starts = [MissionPlan([[0.0, 3.274754878398196, 6.767507147890479, 10.225245121601803]],
                          [[[0, 2, 0], [1, 3, 0], [1, 0, 1], [0, 1, 0]]]),  # (1, 12, -0.2572)
              MissionPlan([[0.009069170207628208, 3.478868986855663, 6.753623865253859, 10.028378743652057]],
                          [[[0, 3, 1], [0, 2, 0], [0, 2, 0], [0, 2, 0]]]),  # (2, 12, -0.3662)
              MissionPlan([[0.0, 3.2712609156822827, 6.741060732374567, 10.015815610772764]],
                          [[[0, 2], [1, 3, 0], [0, 1, 0], [0, 1, 0]]])]  # (0, 11, -0.2503)
    assert [round(evaluate_plan(inst, p)["f3"], 4) for p in starts] == [-0.2572, -0.3662, -0.2503]
    swept = front_sweep(ctx, inst, inst.weights, [plan_from_mission(ctx, p) for p in starts],
                        np.random.default_rng(0), _Moves(ctx), 24, 4000, lambda: False)
    rows = evaluate_population(inst, swept)
    assert any(f and f1 >= 1 and f2 >= 11 and f3 >= -0.2503
               for f, f1, f2, f3 in zip(rows["feasible"], rows["f1"], rows["f2"], rows["f3"]))
