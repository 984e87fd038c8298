"""The time-indexed flight-column relaxation (solve.coverage_timeindexed) and `coverage solve --method ti`."""

import json
import subprocess
import sys

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan, weighted_sum
from airsurv_opt.heuristics.moea import plan_coverage
from airsurv_opt.instances.coverage_small import fixture, fixture_optima, small_instance
from airsurv_opt.solve.coverage_solve import solve_coverage
from airsurv_opt.solve.coverage_timeindexed import (
    DEFAULT_F3_GRID_H,
    TooLarge,
    _pattern,
    build_columns,
    flight_routes,
    route_pieces,
    time_indexed_bound,
)


@pytest.mark.parametrize("name", ["one-cell", "two-aircraft"])
def test_bound_equals_the_hand_derived_optimum(name):
    inst = fixture(name)
    best = fixture_optima()[name]  # f3 = 0 is reached on both (Tr = 4 h is met)
    res = time_indexed_bound(inst, time_limit=60)
    assert res["status"] == "optimal"
    assert res["ws_bound"] == pytest.approx(float(weighted_sum(inst, best["f1"], best["f2"], 0.0)), abs=1e-9)


def test_routes_are_every_sequence_within_the_flight_time():
    inst = fixture("two-cell")  # a flight with n visits lasts 1.6 + n h <= 4.6: n <= 3, no POI twice in a row
    routes = flight_routes(inst, 0)
    seqs = {tuple(int(i) for i in row if i >= 0) for row in routes.cells}
    assert seqs == {(0,), (1,), (0, 1), (1, 0), (0, 1, 0), (1, 0, 1)}
    assert np.all(routes.duration <= inst.ac_max_flight[0] + 1e-6)


@pytest.mark.parametrize("seed", [2, 7])
def test_each_take_off_range_covers_exactly_the_windows_of_its_flights(seed):
    """The claim the bound rests on: every take-off t0 lies in a range whose pattern holds the flight's
    (POI, window) pairs at t0, and on the open pieces the pattern is exactly the flight's."""
    inst = small_instance(seed)
    routes = flight_routes(inst, 0)
    rng = np.random.default_rng(seed)
    for r in rng.choice(routes.duration.size, size=min(40, routes.duration.size), replace=False):
        keep = routes.cells[r] >= 0
        cells, offs, dur = routes.cells[r][keep], routes.offsets[r][keep], float(routes.duration[r])
        lo, hi, pat = route_pieces(inst, cells, offs, dur, 0.1)
        t_end = inst.horizon_h - dur
        t0s = np.concatenate([rng.uniform(0, t_end, 30), [0.0, t_end],
                              np.arange(inst.n_windows) * inst.window_step_h - offs[0]])  # a visit on a window edge
        for t0 in t0s[(t0s >= 0) & (t0s <= t_end)]:
            real = _pattern(inst, cells, offs, np.array([t0]))[0]
            where = np.flatnonzero((lo <= t0) & (t0 <= hi))
            assert where.size >= 1
            assert any(np.all(pat[c] >= real) for c in where)
        wide = hi - lo > 1e-6  # open pieces: one pattern throughout
        for c in np.flatnonzero(wide)[:20]:
            inner = np.linspace(lo[c], hi[c], 5)
            assert np.all(_pattern(inst, cells, offs, inner) == pat[c])


@pytest.mark.parametrize("seed", [2, 6])
def test_every_visit_of_a_column_lies_in_its_flow_node(seed):
    """The visit-sequence flow rests on this: whatever the take-off in a column's range, each visit
    falls within the time bounds of the node the column sends it to, and on its POI."""
    inst = small_instance(seed)
    groups, routes, cols = build_columns(inst, f3_grid_h=DEFAULT_F3_GRID_H)
    nb = cols.node_lo.size // inst.n_pois
    rng = np.random.default_rng(seed)
    for c in rng.choice(cols.t_lo.size, size=200, replace=False):
        rt, r = routes[cols.group[c]], cols.route[c]
        keep = rt.cells[r] >= 0
        nodes = np.repeat(np.arange(cols.node_lo.size), cols.visits[c].toarray().ravel().astype(int))
        assert nodes.size == keep.sum() == cols.n_visits[c]
        assert sorted(nodes // nb) == sorted(rt.cells[r][keep])
        for t0 in np.linspace(cols.t_lo[c], cols.t_hi[c], 4):
            v = np.sort(t0 + rt.offsets[r][keep])
            inside = (cols.node_lo[nodes][:, None] <= v + 1e-12) & (v <= cols.node_hi[nodes][:, None] + 1e-12)
            assert inside.any(axis=0).all()


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_no_feasible_plan_beats_the_bound(seed):
    inst = small_instance(seed)
    bound = time_indexed_bound(inst, time_limit=120)["ws_bound"]
    assert bound is not None
    for ea_seed in range(3):
        res = plan_coverage(inst, "nsga2", seed=ea_seed, pop_size=64, max_gen=30, select="ws")
        assert res.evaluation["feasible"] and res.objective <= bound + 1e-9
        front = np.array([p[:3] for p in res.stats["pareto_front"]])  # the EA's plans meet (2.13)-(2.19)
        assert np.all(weighted_sum(inst, front[:, 0], front[:, 1], front[:, 2]) <= bound + 1e-9)


@pytest.mark.parametrize("name", ["one-cell-tight", "seed-6"])
def test_revisit_rows_tighten_the_bound_and_keep_it_valid(name):
    inst = fixture(name) if not name.startswith("seed-") else small_instance(int(name[5:]))
    plain = time_indexed_bound(inst, time_limit=120)["ws_bound"]
    rows = time_indexed_bound(inst, time_limit=120, f3_grid_h=DEFAULT_F3_GRID_H)["ws_bound"]
    assert rows < plain - 1e-3  # both have plans with revisit violations: the rows see them
    for ea_seed in range(3):
        res = plan_coverage(inst, "nsga2", seed=ea_seed, pop_size=64, max_gen=30, select="ws")
        front = np.array([p[:3] for p in res.stats["pareto_front"]])
        assert np.all(weighted_sum(inst, front[:, 0], front[:, 1], front[:, 2]) <= rows + 1e-9)


def test_solve_ti_proves_small_seed_7_optimal_with_the_evaluators_value():
    inst = small_instance(7)
    res = solve_coverage(inst, method="ti", time_limit=120, seed=0)
    assert res.status.value == "optimal" and res.gap == pytest.approx(0.0, abs=1e-9)
    assert res.stats["bound_scope"] == "full" and res.stats["method"] == "ti"
    ev = evaluate_plan(inst, MissionPlan.from_dict(inst, res.solution))
    assert ev["feasible"] and ev["ws"] == pytest.approx(res.objective, abs=1e-12)
    assert res.bound == pytest.approx(res.stats["time_indexed"]["ws_bound"], abs=1e-12)
    phases = res.stats["phases"]  # [seconds since the start, phase], in order, within the time taken
    assert phases[0][1].startswith("time-indexed relaxation") and "patrol heuristic" in phases[1][1]
    assert [t for t, _ in phases] == sorted(t for t, _ in phases) and phases[-1][0] <= res.time_s
    assert not any("kick" in p for _, p in phases)  # the heuristics' progress is shown, not recorded


def test_bad_grid_and_too_many_routes_are_clear_errors():
    inst = small_instance(2)
    with pytest.raises(ParameterError, match="grid_h"):
        time_indexed_bound(inst, grid_h=0.0)
    with pytest.raises(ParameterError, match="f3_grid_h"):
        time_indexed_bound(inst, f3_grid_h=5.0)  # > Tr
    with pytest.raises(TooLarge, match="more than 10 flight routes"):
        time_indexed_bound(inst, max_routes=10)


def test_cli_ti_on_a_scenario_exits_2_with_one_line():
    out = subprocess.run([sys.executable, "-m", "airsurv_opt.cli", "coverage", "solve", "coverage/scenario-1",
                          "--method", "ti", "--time-limit", "60", "--json"], capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "method: 'ti' enumerates every flight route" in lines[0]


def test_cli_ti_json_is_the_result():
    out = subprocess.run([sys.executable, "-m", "airsurv_opt.cli", "coverage", "solve", "small/two-aircraft",
                          "--method", "ti", "--time-limit", "30", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["status"] == "optimal" and d["objective"] == pytest.approx(0.4)
    assert d["stats"]["bound_source"] in ("time-indexed relaxation", "relaxation (2.16)-(2.19)")


def test_auto_hands_over_to_ti_when_the_milp_proves_nothing():
    """small/seed-7: the MILP alone stops at its limit (crossval), the time-indexed relaxation proves
    the optimum at once; ``auto`` runs the MILP for its share, then ``ti`` with the MILP's plan."""
    res = solve_coverage(small_instance(7), time_limit=40, seed=0)
    assert res.status.value == "optimal" and res.stats["auto"] == "milp, then ti"
    assert res.objective == pytest.approx(0.3359375, abs=1e-9) and res.stats["bound_scope"] == "full"
    assert res.time_s <= 40 + 5
    quick = solve_coverage(fixture("one-cell"), time_limit=30)  # the MILP proves it: no hand-over
    assert quick.status.value == "optimal" and quick.stats["auto"] == "milp"


def test_bench_report_stems_keep_the_tracked_scenario_table_apart():
    from airsurv_opt.benchmarks.coverage_bound import SCENARIOS, report_stem

    assert report_stem("auto") == report_stem("auto", SCENARIOS) == "coverage_bound"
    assert report_stem("auto", ["small/seed-0"]) == "coverage_bound_auto"
    assert report_stem("ti", ["small/seed-0"]) == report_stem("ti") == "coverage_bound_ti"


def _small_milp():
    """A 10 x 40 bounded integer knapsack-like MILP HiGHS proves in well under a second."""
    from scipy import sparse

    rng = np.random.default_rng(0)
    m, n = 10, 40
    A = sparse.csr_matrix(rng.integers(1, 20, (m, n)) * (rng.random((m, n)) < 0.3))
    return (rng.integers(1, 30, n).astype(float), A, np.full(m, 50.0), np.zeros(n), np.full(n, 3.0),
            np.ones(n, dtype=np.uint8))


def test_highs_wall_clock_interrupt_reports_time_limit(monkeypatch):
    """The wall-clock deadline stops HiGHS through its interrupt callbacks (backing up HiGHS's own
    clock, which some phases do not check) and the stop is a "time_limit", never an "optimal"."""
    import types

    import airsurv_opt.solve.coverage_timeindexed as ti

    problem = _small_milp()
    proven = ti._highs_max(*problem, time_limit=20)
    assert proven["status"] == "optimal" and proven["dual"] == pytest.approx(proven["value"])
    clock = iter([0.0])  # the deadline is set at t = 0; every later reading is past it
    monkeypatch.setattr(ti, "time", types.SimpleNamespace(perf_counter=lambda: next(clock, 1e9)))
    stopped = ti._highs_max(*problem, time_limit=20)
    assert stopped["status"] == "time_limit" and "Interrupted" in stopped["message"]
    assert stopped["value"] is None or stopped["value"] <= proven["value"] + 1e-9
    assert stopped["dual"] is None or stopped["dual"] >= proven["value"] - 1e-9


def test_large_master_options_keep_the_optimum(monkeypatch):
    """Presolve and root sub-MIPs off (masters above LARGE_MASTER_NNZ) change the route, not the optimum."""
    import airsurv_opt.solve.coverage_timeindexed as ti

    problem = _small_milp()
    default = ti._highs_max(*problem, time_limit=20)
    monkeypatch.setattr(ti, "LARGE_MASTER_NNZ", 0)
    large = ti._highs_max(*problem, time_limit=20)
    assert default["status"] == large["status"] == "optimal"
    assert large["value"] == pytest.approx(default["value"]) and large["dual"] == pytest.approx(default["dual"])


def test_highs_rows_with_lower_bounds_are_kept_as_equalities():
    """The master's flow rows are equalities (row_lo = row_hi): max x1 with x0 - x1 = 0.5, x0 <= 2
    gives x1 = 1.5; as a <= row (no lower bound) x1 would reach its upper bound 3."""
    from scipy import sparse

    import airsurv_opt.solve.coverage_timeindexed as ti

    args = (np.array([0.0, 1.0]), sparse.csr_matrix(np.array([[1.0, -1.0]])), np.array([0.5]), np.zeros(2),
            np.array([2.0, 3.0]), np.zeros(2))
    eq = ti._highs_max(*args, time_limit=20, row_lo=np.array([0.5]))
    assert eq["status"] == "optimal" and eq["x"] == pytest.approx([2.0, 1.5])
    assert ti._highs_max(*args, time_limit=20)["value"] == pytest.approx(3.0)


def test_ti_keeps_its_best_plan_when_the_last_milp_holds_none(monkeypatch):
    """The closing MILP may run out of time before it holds its start plan (small/ladder-12x2 at 600 s:
    3.5 s were left for it): the Result is then the best plan found before, with every full bound."""
    import airsurv_opt.solve.coverage_milp as milp_module
    import airsurv_opt.solve.coverage_solve as coverage_solve
    import airsurv_opt.solve.coverage_timeindexed as ti_module
    from airsurv_opt.result import Result, Status

    inst = small_instance(2)
    calls = []

    def quick_master(inst, **kw):  # the master's speed depends on the machine's load: not this test's subject
        return {"ws_bound": 0.4, "master_value": None, "status": "time_limit", "plan": None, "time_s": 0.0}

    def no_plan_milp(inst, **kw):
        calls.append(kw)
        return Result(problem="coverage", instance=inst.name, method="milp-ws", status=Status.TIME_LIMIT,
                      bound=0.5, stats={"bound_scope": "full"}, message="no incumbent")

    monkeypatch.setattr(ti_module, "time_indexed_bound", quick_master)
    monkeypatch.setattr(milp_module, "solve_coverage_milp", no_plan_milp)
    monkeypatch.setattr(coverage_solve, "CLOSING_MILP_MIN_S", 0.0)  # the MILP phase runs with what is left
    res = solve_coverage(inst, method="ti", time_limit=20, seed=0)
    assert calls and calls[0]["warm_start"] is not None  # the MILP phase ran, with the best plan as its start
    assert res.solution is not None and res.status.value in ("time_limit", "optimal")
    ev = evaluate_plan(inst, MissionPlan.from_dict(inst, res.solution))
    assert ev["feasible"] and ev["ws"] == pytest.approx(res.objective, abs=1e-12)
    assert res.bound is not None and res.bound <= 0.4 and res.gap == pytest.approx((res.bound - res.objective) / res.objective)


def test_ti_skips_the_closing_milp_when_too_little_time_is_left(monkeypatch):
    """With less than CLOSING_MILP_MIN_S left the closing MILP is not started (with 2.3 s it only built
    its model and ended small/twin-20's command past its limit): the best plan is the Result."""
    import airsurv_opt.solve.coverage_milp as milp_module
    import airsurv_opt.solve.coverage_solve as coverage_solve

    calls = []
    monkeypatch.setattr(milp_module, "solve_coverage_milp", lambda inst, **kw: calls.append(kw))
    monkeypatch.setattr(coverage_solve, "CLOSING_MILP_MIN_S", 1e6)
    inst = small_instance(2)
    res = solve_coverage(inst, method="ti", time_limit=15, seed=0)
    assert not calls and res.solution is not None and res.time_s <= 15
    assert not any("MILP" in p for _, p in res.stats["phases"])
