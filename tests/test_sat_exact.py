"""Certified per-step JPPS decision: top-M exactness, valid box bounds, bound ≥ every feasible objective."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision
from airsurv_opt.result import Status
from airsurv_opt.solve import sat_exact as se
from airsurv_opt.solve.sat_scip import solve_scip


def _random_feasible(pb, rng, n):
    th, ps = so.max_angles(pb.params)
    ns, nc, nd, m = so.n_uavs(pb), so.n_cubes(pb), so.n_targets(pb), so.scan_count(pb)
    out = []
    for _ in range(n):
        cubes, targets = [], []
        for _g in pb.groups:
            pick = rng.choice(nc + nd, size=m, replace=False)
            cubes.append(tuple(int(i) for i in pick if i < nc))
            targets.append(tuple(int(i - nc) for i in pick if i >= nc))
        out.append(SatDecision(bank=rng.uniform(-th, th, ns), fpa=rng.uniform(-ps, ps, ns),
                               scan_cubes=tuple(cubes), scan_targets=tuple(targets)))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_box_bounds_are_valid_inside_random_boxes(seed):
    rng = np.random.default_rng(100 + seed)
    pb = so.sample_problem(rng, scanning=seed != 5)
    th, ps = so.max_angles(pb.params)
    full = np.array([th, th, ps, ps])
    # random boxes of several sizes, 200 random points each
    for scale in (1.0, 0.3, 0.05, 0.005):
        c = rng.uniform(-1, 1, (20, 4)) * full
        h = rng.uniform(0.2, 1.0, (20, 4)) * scale * full
        lo, hi = np.maximum(c - h, -full), np.minimum(c + h, full)
        ub = se.box_upper_bounds(pb, lo, hi)
        u = lo[:, None, :] + (hi - lo)[:, None, :] * rng.random((20, 200, 4))
        f = so.best_objective(pb, u[..., :2], u[..., 2:])
        assert np.all(f.max(1) <= ub + 1e-12 * np.abs(ub))


def test_bound_tightens_on_small_boxes():
    rng = np.random.default_rng(7)
    pb = so.sample_problem(rng)
    u = np.array([0.1, -0.2, 0.05, -0.1])
    f = so.best_objective(pb, u[None, :2], u[None, 2:])[0]
    ub = se.box_upper_bounds(pb, (u - 1e-6)[None], (u + 1e-6)[None])[0]
    assert f <= ub <= f + 1e-5 * abs(f)


@pytest.mark.parametrize("seed", range(8))
def test_exact_decision_is_certified(seed):
    rng = np.random.default_rng(seed)
    pb = so.sample_problem(rng, n_targets=seed % 3, scanning=seed != 3)
    r = se.solve_exact(pb)
    d = r.decision
    so.check_decision(pb, d)
    assert r.objective == so.evaluate(pb, d)
    assert r.verified(so.evaluate(pb, d)).status is r.status
    assert r.status in (Status.OPTIMAL, Status.TIME_LIMIT) and r.bound >= r.objective and r.nodes > 0
    if r.status is Status.OPTIMAL:
        assert r.bound - r.objective <= 1e-3 * abs(r.objective) * (1 + 1e-9)
    # the bound dominates many random feasible decisions and a dense sample of controls with top-M scans
    vals = [so.evaluate(pb, x) for x in _random_feasible(pb, rng, 300)]
    assert max(vals) <= r.bound
    th, ps = so.max_angles(pb.params)
    u = rng.uniform(-1, 1, (20000, 4)) * np.array([th, th, ps, ps])
    assert so.best_objective(pb, u[:, :2], u[:, 2:]).max() <= r.bound
    if not pb.scanning:
        assert d.scan_cubes == ((),) and d.scan_targets == ((),)


def test_exact_scan_set_is_top_m_by_brute_force():
    rng = np.random.default_rng(21)
    pb = so.sample_problem(rng, n_cubes=7, n_targets=1)
    pb = dataclasses.replace(pb, params=dataclasses.replace(pb.params, scans_per_step=3))
    r = se.solve_exact(pb)
    d = r.decision
    best = -np.inf
    for pick in itertools.combinations(range(8), 3):
        x = SatDecision(bank=d.bank, fpa=d.fpa, scan_cubes=(tuple(i for i in pick if i < 7),),
                        scan_targets=(tuple(i - 7 for i in pick if i >= 7),))
        best = max(best, so.evaluate(pb, x))
    assert r.objective == pytest.approx(best, rel=1e-12)


def test_two_groups_and_three_uavs():
    rng = np.random.default_rng(5)
    pb = so.sample_problem(rng, n_cubes=7, n_targets=1, n_uavs=3, groups=((0, 2), (1,)))
    pb = dataclasses.replace(pb, params=dataclasses.replace(pb.params, scans_per_step=2))
    r = se.solve_exact(pb, time_limit=1.0)
    d = r.decision
    so.check_decision(pb, d)
    assert r.bound >= r.objective
    # per-group top-M is the brute-force best for the returned controls
    best = -np.inf
    combos = list(itertools.combinations(range(8), 2))
    for p0, p1 in itertools.product(combos, combos):
        x = SatDecision(bank=d.bank, fpa=d.fpa,
                        scan_cubes=(tuple(i for i in p0 if i < 7), tuple(i for i in p1 if i < 7)),
                        scan_targets=(tuple(i - 7 for i in p0 if i >= 7), tuple(i - 7 for i in p1 if i >= 7)))
        best = max(best, so.evaluate(pb, x))
    assert r.objective == pytest.approx(best, rel=1e-12)
    vals = [so.evaluate(pb, x) for x in _random_feasible(pb, rng, 300)]
    assert max(vals) <= r.bound


def test_time_limit_status_keeps_incumbent_and_bound():
    rng = np.random.default_rng(9)
    pb = so.sample_problem(rng)
    r = se.solve_exact(pb, gap_tol=0.0, time_limit=0.05, refine=False)
    assert r.status is Status.TIME_LIMIT and r.sense == "max"
    assert r.bound > r.objective == so.evaluate(pb, r.decision) and r.gap > 0 and r.time_s > 0
    assert r.decision.bank.shape == (2,)


def test_solve_exact_is_a_decision_maker_and_takes_step_results_as_starts():
    rng = np.random.default_rng(10)
    pb = so.sample_problem(rng)
    a = se.solve_exact(pb, np.random.default_rng(0))
    b = se.solve_exact(pb, starts=[a])
    assert b.objective >= a.objective - 1e-12 * abs(a.objective)


def test_without_ipopt_still_certified():
    rng = np.random.default_rng(9)
    pb = so.sample_problem(rng)
    a = se.solve_exact(pb, refine=False)
    b = se.solve_exact(pb)
    assert a.bound >= b.objective - 1e-12 and b.bound >= a.objective - 1e-12


def _scip_consistent(pb, ours, sc, rel):
    tol = rel * abs(ours.objective)
    so.check_decision(pb, sc.decision)
    assert sc.objective == so.evaluate(pb, sc.decision)
    assert sc.objective <= ours.bound + 1e-9 * abs(ours.bound)  # SCIP's incumbent (re-scored) ≤ our certificate
    assert ours.objective >= sc.objective - tol  # our objective within tolerance of SCIP's incumbent
    assert sc.bound >= ours.objective - 1e-6 * abs(ours.objective)  # SCIP's bound dominates our decision
    scip_own = sc.stats["scip_objective"]  # SCIP's own incumbent value
    assert scip_own <= ours.bound + 1e-6 * abs(ours.bound)
    if sc.status is Status.OPTIMAL:
        assert sc.stats["scip_status"] == "optimal" and sc.gap <= 1e-6 * (1 + 1e-9)


@pytest.mark.parametrize("seed,limit", [(0, 3.0), pytest.param(1, 20.0, marks=pytest.mark.slow),
                                         pytest.param(2, 20.0, marks=pytest.mark.slow)])
def test_scip_agrees_on_small_steps(seed, limit):
    pytest.importorskip("pyscipopt")
    rng = np.random.default_rng(300 + seed)
    pb = so.sample_problem(rng, n_cubes=2, n_targets=1, p_near=0.0)
    pb = dataclasses.replace(pb, params=dataclasses.replace(pb.params, scans_per_step=1))
    ours = se.solve_exact(pb, gap_tol=1e-4)
    sc = solve_scip(pb, time_limit=limit)
    _scip_consistent(pb, ours, sc, 1e-4)
    if sc.status is Status.OPTIMAL:
        assert ours.objective == pytest.approx(sc.objective, rel=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3])
def test_scip_agrees_on_full_steps(seed):
    pytest.importorskip("pyscipopt")
    rng = np.random.default_rng(seed)
    pb = so.sample_problem(rng, n_cubes=42, n_targets=1, p_near=0.0)
    ours = se.solve_exact(pb)
    sc = solve_scip(pb, time_limit=30.0)
    _scip_consistent(pb, ours, sc, 1e-3)


def test_exact_with_clutter_irm_is_certified():
    rng = np.random.default_rng(31)
    pb = so.sample_problem(rng)
    params = dataclasses.replace(pb.params, s1=dataclasses.replace(pb.params.s1, clutter_density=1.0),
                                 s2=dataclasses.replace(pb.params.s2, clutter_density=100.0))
    pb = dataclasses.replace(pb, params=params)
    th, ps = so.max_angles(params)
    full = np.array([th, th, ps, ps])
    c = rng.uniform(-1, 1, (20, 4)) * full
    h = rng.uniform(0.01, 0.3, (20, 4)) * full
    lo, hi = np.maximum(c - h, -full), np.minimum(c + h, full)
    u = lo[:, None, :] + (hi - lo)[:, None, :] * rng.random((20, 100, 4))
    assert np.all(so.best_objective(pb, u[..., :2], u[..., 2:]).max(1) <= se.box_upper_bounds(pb, lo, hi))
    r = se.solve_exact(pb)  # IPOPT is skipped (the CasADi twin is clutter-free only)
    uu = rng.uniform(-1, 1, (20000, 4)) * full
    assert so.best_objective(pb, uu[:, :2], uu[:, 2:]).max() <= r.bound
    so.check_decision(pb, r.decision)
