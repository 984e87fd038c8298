"""The certified Pareto front (solve.coverage_front) and the time-indexed master's epsilon levels."""

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.heuristics.moea import plan_coverage
from airsurv_opt.instances.coverage_small import fixture, small_instance
from airsurv_opt.solve.coverage_front import certified_front, front_hypervolumes
from airsurv_opt.solve.coverage_milp import hypervolume
from airsurv_opt.solve.coverage_timeindexed import TimeIndexedMaster


def _dominated_by(point, upper, tol=1e-6) -> bool:
    return any(all(u[k] >= point[k] - tol for k in range(3)) for u in upper)


def test_hand_derived_front_is_proven_exact():
    """one-cell-tight: the front is (0, 1, -0.5) and (1, 2, -3) (tests/test_coverage_milp derives it);
    the sweep proves it with no known plan to start from, and lower = upper."""
    cf = certified_front(fixture("one-cell-tight"), time_limit=120)
    assert cf["exact"] and cf["complete"]
    assert np.allclose(cf["lower"], [[0.0, 1.0, -0.5], [1.0, 2.0, -3.0]], atol=1e-6)
    assert np.allclose(cf["upper"], cf["lower"], atol=1e-6)
    assert all(r.get("closed") or "empty" in r for r in cf["levels"])
    assert cf["levels"][-1] == {"e1": 2, "e2": 0, "empty": "f1 <= 1 (plain master)"}  # the master's f1 cap ends it


def test_upper_points_dominate_every_heuristic_plan_and_the_hypervolumes_nest():
    inst = small_instance(0)
    eas = [plan_coverage(inst, "nsga2", seed=s, pop_size=64, max_gen=30, select="ws") for s in range(2)]
    pts = [p[:3] for r in eas for p in r.stats["pareto_front"]]
    cf = certified_front(inst, pts[:1], time_limit=120)  # one known point: the rest must come from the sweep
    assert cf["complete"]
    for p in pts:  # every feasible plan is weakly dominated by an upper point
        assert _dominated_by(p, cf["upper"])
    hv = front_hypervolumes(cf["lower"], cf["upper"], {"ea": pts})
    assert hv["hv_lower"] <= hv["hv_upper"] + 1e-9
    assert hv["hv_ratio_ea_certified"] <= hv["hv_ratio_ea_known"] + 1e-12
    if cf["exact"]:
        assert hv["hv_lower"] == pytest.approx(hv["hv_upper"], abs=1e-6)
        assert hv["hv_ea"] <= hv["hv_lower"] + 1e-9  # no plan beyond the exact front
    assert hv["hv_lower"] == pytest.approx(hypervolume(cf["lower"], np.array(hv["hv_ref"])))


def test_known_f3_zero_points_close_their_levels_without_a_solve():
    """f3 <= 0 for every plan (2.34): a known plan with f3 = 0 is the best of its level at once."""
    inst = small_instance(7)  # its front has f3 = 0 points (4, 22, 0), (3, 23, 0)
    cf = certified_front(inst, [[4.0, 22.0, 0.0]], time_limit=5)  # the first level needs no time
    first = cf["levels"][0]
    assert first["by"] == "f3 = 0" and "master_status" not in first and first["next_e2"] == 23


def test_master_epsilon_levels_bound_and_prove_empty():
    inst = small_instance(7)
    m = TimeIndexedMaster(inst)
    top = m.solve("f2", time_limit=60)
    assert top["status"] == "optimal" and top["bound"] >= 22 - 1e-9  # (4, 22, 0) is feasible
    assert m.solve("f3", {"f2": np.floor(top["bound"]) + 1}, time_limit=60)["status"] == "infeasible"
    f1 = m.solve("f1", time_limit=60)
    assert f1["bound"] <= inst.n_pois + 1e-9 and f1["master_f"][0] >= 4 - 1e-9
    ws = m.solve("ws", time_limit=60)
    assert ws["bound"] == pytest.approx(0.3359375, abs=1e-9)  # the proven optimum (tests/test_coverage_timeindexed)


def test_time_limit_leaves_the_front_incomplete_and_unproven():
    cf = certified_front(small_instance(2), time_limit=0.6)
    assert not cf["complete"] and not cf["exact"]


def test_bad_parameters():
    inst = fixture("one-cell")
    with pytest.raises(ParameterError, match="level_time_limit"):
        certified_front(inst, level_time_limit=-1.0)
    with pytest.raises(ParameterError, match="time_limit"):
        certified_front(inst, time_limit=float("nan"))
    with pytest.raises(ParameterError, match="f3_grid_h"):
        certified_front(inst, f3_grid_h=0.0)
    with pytest.raises(ParameterError, match="objective"):
        TimeIndexedMaster(inst).solve("f4")
