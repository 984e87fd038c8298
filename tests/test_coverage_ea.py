"""The EA end to end (small populations): seeded determinism, every method's plan passes
the evaluator, termination, pymoo integration, no-fly zones, runner resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
from airsurv_opt.heuristics.moea import METHODS, plan_coverage
from airsurv_opt.heuristics.single_period import SPParams
from airsurv_opt.instances import load
from airsurv_opt.instances.coverage import make_coverage_instance
from airsurv_opt.result import Result

FAST = SPParams(improve=False)


@pytest.fixture(scope="module")
def s1():
    return load("coverage/scenario-1")


@pytest.fixture(scope="module")
def lib1(s1):
    from airsurv_opt.heuristics.single_period import path_library

    return path_library(s1, seed=0, params=FAST)


def test_seeded_determinism(s1, lib1):
    a = plan_coverage(s1, "nsga2", seed=3, pop_size=16, max_gen=4, sp_params=FAST)
    b = plan_coverage(s1, "nsga2", seed=3, pop_size=16, max_gen=4, sp_params=FAST)
    c = plan_coverage(s1, "nsga2", seed=4, pop_size=16, max_gen=4, library=lib1)
    assert a.solution == b.solution and a.evaluation == b.evaluation
    assert a.stats["best_ws_history"] == b.stats["best_ws_history"]
    assert c.solution != a.solution


@pytest.mark.parametrize("method", METHODS)
def test_every_method_returns_a_plan_that_passes_the_evaluator(s1, lib1, method):
    r = plan_coverage(s1, method, seed=0, pop_size=12, max_gen=3, library=lib1)
    assert isinstance(r, Result) and r.problem == "coverage" and r.method == method
    mp = MissionPlan.from_dict(s1, r.solution)
    ev = evaluate_plan(s1, mp)
    assert ev["feasible"], ev["violations"]
    assert ev["ws"] == pytest.approx(r.objective)
    assert Result.from_json(r.to_json()).evaluation["f1"] == ev["f1"]
    if method == "method3" or method == "method2":
        # no additional wait: the first take-off at 0, every later one min downtime after the previous landing
        durations = iter(ev["flight_time_h"])  # flights of aircraft 0, then 1, ... in flight order
        for a, takeoffs in enumerate(ev["takeoff_h"]):
            landing = None
            for takeoff in takeoffs:
                expected = 0.0 if landing is None else landing + float(s1.ac_dmin[a])
                assert takeoff == pytest.approx(expected, abs=1e-9)
                landing = takeoff + next(durations)
        assert next(durations, None) is None
        assert max(len(t) for t in ev["takeoff_h"]) > 1  # the downtime rule was exercised
    if method != "method2":
        assert 1 <= r.stats["n_gen"] <= 3


def test_ea_improves_on_its_initial_population(s1, lib1):
    r = plan_coverage(s1, "nsga2", seed=1, pop_size=40, max_gen=25, library=lib1, select="ws")
    h = r.stats["best_ws_history"]
    assert h == sorted(h)  # elitist: the best weighted sum never drops
    assert h[-1] > h[0]
    assert r.evaluation["ws"] == pytest.approx(h[-1])
    d = plan_coverage(s1, "nsga2", seed=1, pop_size=40, max_gen=25, library=lib1)  # (2.20) first
    assert d.stats["best_ws_history"] == h and d.evaluation["ws"] <= h[-1] + 1e-12
    assert d.evaluation["f3"] >= r.evaluation["f3"] - 1e-9
    front = np.array(r.stats["pareto_front"])
    assert front.shape[1] == 4 and len(front) >= 1


def test_termination_on_stall(s1, lib1):
    r = plan_coverage(s1, "nsga2", seed=0, pop_size=8, max_gen=500, n_last=3, tol=1e9, library=lib1)
    assert r.stats["n_gen"] == 4  # 3 + 1 generations with "no change" (huge tolerance)


def test_weighted_sum_mode_and_nsga3(s1, lib1):
    w = plan_coverage(s1, "weighted", seed=0, pop_size=12, max_gen=3, library=lib1)
    assert w.stats["objectives"] == ["ws"]
    n3 = plan_coverage(s1, "nsga3", seed=0, pop_size=12, max_gen=3, library=lib1)
    assert n3.stats["objectives"] == ["f1", "f2", "f3", "f4"]


def test_method2_strip_plan_copies_one_path(s1):
    r = plan_coverage(s1, "method2")
    for ac in r.solution["aircraft"]:
        paths = [f["path"] for f in ac["flights"]]
        assert paths and all(p == paths[0] for p in paths)


def test_bad_parameters(s1):
    with pytest.raises(ParameterError, match="method"):
        plan_coverage(s1, "nope")
    with pytest.raises(ParameterError, match="pop"):
        plan_coverage(s1, "nsga2", pop_size=2)
    with pytest.raises(ParameterError, match="library"):
        plan_coverage(s1, "nsga2", pop_size=8, library=[[[0]]])


def nofly_instance():
    d = json.loads(load("coverage/scenario-1").model_dump_json())
    d["name"] = "nofly"
    # a wall between base B1 (0, 80) and AOI1, and one between AOI2 and B2
    d["no_fly_zones"] = [{"name": "Z1", "vertices_km": [[30, 100], [60, 100], [60, 330], [30, 330]]},
                         {"name": "Z2", "vertices_km": [[450, 20], [560, 20], [560, 60], [450, 60]]}]
    return make_coverage_instance(**d)


def test_no_fly_zones_legs_and_paths_avoid_zones():
    from airsurv_opt.geometry import path_polyline, polyline_crosses

    inst = nofly_instance()
    zones = [z.polygon() for z in inst.no_fly_zones]
    base = load("coverage/scenario-1")
    assert np.all(inst.dist >= base.dist - 1e-9)
    b1 = int(inst.ac_base_node[0])
    assert inst.dist[b1, 0] > base.dist[b1, 0] + 1  # the straight leg B1-POI0 is blocked
    assert inst.legs  # detours exist
    r = plan_coverage(inst, "nsga2", seed=0, pop_size=12, max_gen=3, sp_params=FAST)
    assert r.evaluation["feasible"]
    for a, ac in enumerate(r.solution["aircraft"]):
        b = int(inst.ac_base_node[a])
        for f in ac["flights"]:
            poly = path_polyline(inst.node_xy, inst.legs, [b] + f["path"] + [b])
            assert not polyline_crosses(poly, zones)
    # and a straight line through the zone is detected
    assert polyline_crosses([(0, 200), (100, 200)], zones)


def test_benchmark_tasks_resume_through_the_runner(tmp_path):
    from airsurv_opt.benchmarks.coverage import _task
    from airsurv_opt.runner import run_many

    tasks = [{"key": f"s{s}", "instance": "coverage/scenario-1", "method": "method2", "seed": s, "pop": 8,
              "max_gen": 1} for s in range(2)]
    out = tmp_path / "c.jsonl"
    first = run_many(tasks[:1], _task, out=out, executor="serial", progress=False)
    again = run_many(tasks, _task, out=out, executor="serial", progress=False)
    assert again[0] == first[0]
    assert len(out.read_text().splitlines()) == 2
    assert all(r["result"]["feasible"] for r in again)


@pytest.mark.slow
def test_coverage_seeds_on_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from airsurv_opt.benchmarks.coverage import _task
    from airsurv_opt.runner import run_many

    tasks = [{"key": f"s{s}", "instance": "coverage/scenario-1", "method": "nsga2", "seed": s, "pop": 8,
              "max_gen": 2} for s in range(2)]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        recs = run_many(tasks, _task, out=tmp_path / "d.jsonl", executor="dask", scheduler=cl.scheduler_address,
                        progress=False)
    serial = run_many(tasks, _task, out=None, executor="serial", progress=False)
    assert [r["result"]["ws"] for r in recs] == [r["result"]["ws"] for r in serial]


def test_realworld_case_three_aircraft_two_types():
    inst = load("coverage/realworld")
    r = plan_coverage(inst, "nsga2", seed=0, pop_size=8, max_gen=2, sp_params=SPParams(improve=False, step_h=1.0))
    assert r.evaluation["feasible"], r.evaluation["violations"]
    assert len(r.solution["aircraft"]) == 3
    ft = r.evaluation["flight_time_h"]
    assert max(ft) <= 10 + 1e-9


def test_decision_making_rules_of_2_5_6(s1):
    """(2.20) first when any plan meets it; least violation on request; ties by f4."""
    from airsurv_opt.evaluation.coverage import weighted_sum
    from airsurv_opt.heuristics.moea.methods import choose_plan

    w = (0.25, 0.15, 0.6)
    #            f1   f2    f3    f4
    rows = np.array([[40, 400, -1.0, 900.0],   # 0: best (2.36), violates (2.20)
                     [30, 300, 0.0, 800.0],    # 1: meets (2.20)
                     [30, 300, 0.0, 700.0],    # 2: same, shorter
                     [10, 100, -0.5, 100.0]])  # 3
    ws = weighted_sum(s1, rows[:, 0], rows[:, 1], rows[:, 2], w)
    assert ws[0] > ws[1] == ws[2] > ws[3]
    assert choose_plan(s1, rows, w, "feasible-ws") == 2
    assert choose_plan(s1, rows, w, "min-violation") == 2
    assert choose_plan(s1, rows, w, "ws") == 0
    assert choose_plan(s1, rows, w, "feasible-ws", revisit=False) == 0  # Method-4: (2.20) removed
    none_ok = rows[[0, 3]]
    assert choose_plan(s1, none_ok, w, "feasible-ws") == 0
    assert choose_plan(s1, none_ok, w, "min-violation") == 1


def test_plan_reports_the_other_decision_rule(s1, lib1):
    r = plan_coverage(s1, "nsga2", seed=0, pop_size=12, max_gen=3, library=lib1, select="min-violation")
    alt = r.stats["alternative"]
    assert r.stats["select"] == "min-violation" and alt["select"] == "feasible-ws"
    assert r.evaluation["f3"] >= alt["f3"] - 1e-9  # the least-violation plan violates no more
    with pytest.raises(ParameterError, match="select"):
        plan_coverage(s1, "nsga2", pop_size=12, max_gen=1, library=lib1, select="best")
