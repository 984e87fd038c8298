"""The coverage evaluator against hand-computed plans, a loop reference and itself vectorised."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.evaluation.coverage import (
    MissionPlan,
    evaluate_plan,
    evaluate_population,
)
from airsurv_opt.instances.coverage import make_coverage_instance


def tiny(**kw):
    """Two POIs (120, 20) and (160, 20), base (0, 20), speed 40 km/h: legs of 3 h, 1 h, 4 h."""
    d = dict(name="tiny", aois=[{"name": "A", "shape": "rectangle", "x_km": 100, "y_km": 0, "width_km": 80,
                                 "height_km": 40}],
             cell_size_km=40, bases=[{"name": "B", "x_km": 0, "y_km": 20}],
             aircraft_types=[{"name": "t", "speed_kmh": 40, "max_flight_time_h": 10, "min_downtime_h": 1,
                              "max_downtime_h": 2}],
             aircraft=[{"name": "a", "type": "t", "base": "B"}], horizon_h=24, revisit_h=8, window_h=4,
             window_step_h=1, slot_h=0.5, f2_ref=10)
    d.update(kw)
    return make_coverage_instance(**d)


def test_geometry_of_tiny():
    inst = tiny()
    assert inst.poi_xy.tolist() == [[120, 20], [160, 20]]
    assert inst.dist[2, 0] == 120 and inst.dist[0, 1] == 40 and inst.dist[1, 2] == 160


def test_hand_computed_two_flights():
    inst = tiny()
    # flight 1: t=0, B-P0 (3 h) - P1 (1 h) - B (4 h), lands 8; flight 2: t=9, B-P1 (13) - P0 (14) - P1 (15) - B (19)
    plan = MissionPlan([[0.0, 9.0]], [[[0, 1], [1, 0, 1]]])
    ev = evaluate_plan(inst, plan)
    assert ev["feasible"], ev["violations"]
    assert ev["f2"] == 5  # (2.11)
    assert ev["f4"] == pytest.approx(320 + 400)  # (2.37)
    # (2.34): P0 visits 3, 14 -> rvt 3, 11 -> 3 h late; P1 visits 4, 13, 15 -> rvt 4, 9, 2 -> 1 h late
    assert ev["f3"] == pytest.approx(-4.0)
    # (2.9): window [8, 12] holds no visit
    assert ev["f1"] == 0
    assert ev["flight_time_h"] == pytest.approx([8.0, 10.0])


def test_hand_computed_sliding_window_and_weighted_sum():
    inst = tiny(horizon_h=8, revisit_h=3.5)
    # visits P0 at 3, P1 at 4; windows [0,4], [1,5], [2,6], [3,7] hold both, [4,8] only P1
    ev = evaluate_plan(inst, MissionPlan([[0.0]], [[[0, 1]]]))
    assert ev["feasible"]
    assert ev["f1"] == 1
    assert ev["f3"] == pytest.approx(-0.5)  # P1 first visit at 4 > Tr = 3.5
    ws = 0.25 * 1 / 2 + 0.15 * 2 / 10 + 0.6 * (-0.5) / (2 * 3.5)  # (2.36)
    assert ev["ws"] == pytest.approx(ws)


def test_unvisited_poi_counts_as_visit_at_mission_end():
    inst = tiny()
    ev = evaluate_plan(inst, MissionPlan([[0.0]], [[[0]]]))
    assert ev["unvisited_pois"] == 1
    assert ev["f3"] == pytest.approx(-(24 - 8))


@pytest.mark.parametrize("takeoff, paths, kw, reason", [
    ([[0.0]], [[[0, 1, 0, 1]]], {"aircraft_types": [{"name": "t", "speed_kmh": 40, "max_flight_time_h": 8.5,
                                                 "min_downtime_h": 1, "max_downtime_h": 2}]}, "(2.16)"),
    ([[0.0, 6.5]], [[[0], [1]]], {}, "(2.17)"),
    ([[0.0, 8.0 + 2.5]], [[[0, 1], [1]]], {}, "(2.18)"),
    ([[17.0]], [[[0, 1]]], {}, "(2.19)"),
    ([[0.0]], [[[]]], {}, "(2.13)"),
    ([[0.0]], [[[0, 0, 1]]], {}, "(2.1)"),
    ([[-1.0]], [[[0]]], {}, "(2.23)"),
])
def test_infeasible_plans_are_reported(takeoff, paths, kw, reason):
    inst = tiny(**kw)
    ev = evaluate_plan(inst, MissionPlan(takeoff, paths))
    assert not ev["feasible"]
    assert any(reason in v for v in ev["violations"]), ev["violations"]


def reference(inst, plan):
    """Straight loop implementation of (2.3), (2.6)-(2.11), (2.34), (2.37)."""
    D, visits, f4 = inst.dist, [], 0.0
    for a in range(inst.n_aircraft):
        b, v = int(inst.ac_base_node[a]), float(inst.ac_speed[a])
        for t0, path in zip(plan.takeoff[a], plan.paths[a]):
            t, prev = t0, b
            for i in path:
                t += D[prev, i] / v
                f4 += D[prev, i]
                visits.append((i, t))
                prev = i
            f4 += D[prev, b]
    f2 = len(visits)
    counts = []
    for tau in range(inst.n_windows):
        lo = tau * inst.window_step_h
        counts.append(len({i for i, t in visits if lo - 1e-9 <= t <= lo + inst.window_h + 1e-9}))
    f3 = 0.0
    for i in range(inst.n_pois):
        ts = sorted(t for j, t in visits if j == i)
        if not ts:
            f3 -= inst.horizon_h - inst.revisit_h
            continue
        prev = 0.0
        for t in ts:
            f3 -= max(t - prev - inst.revisit_h, 0.0)
            prev = t
    return min(counts), f2, f3, f4


def random_plan(inst, rng):
    takeoff, paths = [], []
    for _ in range(inst.n_aircraft):
        t, tk, pa = float(rng.uniform(0, 2)), [], []
        while t < inst.horizon_h - 3:
            n = int(rng.integers(1, 8))
            p = [int(x) for x in rng.integers(0, inst.n_pois, size=n)]
            tk.append(t)
            pa.append(p)
            t += float(rng.uniform(1.5, 5))
        takeoff.append(tk)
        paths.append(pa)
    return MissionPlan(takeoff, paths)


def test_vectorised_population_equals_reference_loops():
    from airsurv_opt.instances import load

    inst = load("coverage/scenario-1")
    rng = np.random.default_rng(7)
    plans = [random_plan(inst, rng) for _ in range(25)]
    pop = evaluate_population(inst, plans)
    for k, p in enumerate(plans):
        f1, f2, f3, f4 = reference(inst, p)
        assert pop["f1"][k] == f1
        assert pop["f2"][k] == f2
        assert pop["f3"][k] == pytest.approx(f3)
        assert pop["f4"][k] == pytest.approx(f4)
        single = evaluate_plan(inst, p)
        assert single["ws"] == pytest.approx(pop["ws"][k])
        assert single["feasible"] == bool(pop["feasible"][k])
