"""The JPPS per-step objective (3.34)–(3.43), sensors, feasibility checks, CasADi twin."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import kinematics, pcrlb
from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatParams
from airsurv_opt.instances import sat_sensors as ss


def _random_decision(pb, rng):
    th, ps = so.max_angles(pb.params)
    ns, nc, nd = so.n_uavs(pb), so.n_cubes(pb), so.n_targets(pb)
    m = so.scan_count(pb)
    cubes, targets = [], []
    for _ in pb.groups:
        pick = rng.choice(nc + nd, size=m, replace=False)
        cubes.append(tuple(int(i) for i in pick if i < nc))
        targets.append(tuple(int(i - nc) for i in pick if i >= nc))
    return SatDecision(bank=rng.uniform(-th, th, ns), fpa=rng.uniform(-ps, ps, ns),
                       scan_cubes=tuple(cubes), scan_targets=tuple(targets))


def test_pd_laws_decreasing_in_unit_interval():
    r = np.linspace(0, 20000, 401)
    for f in (ss.pd_s1, ss.pd_s2):
        p = f(r)
        assert np.all(np.diff(p) < 0) and np.all((p > 0) & (p <= 1))
    assert ss.noise_cov_s1().shape == (3, 3) and ss.noise_cov_s2().shape == (2, 2)
    # IRM without clutter is P_d exactly; with clutter it is below P_d and nondecreasing in P_d
    assert np.allclose(ss.S2.irm([0.2, 0.7]), [0.2, 0.7])
    cl = dataclasses.replace(ss.S2, clutter_density=1e4)
    q = cl.irm(np.linspace(0, 1, 21))
    assert np.all(np.diff(q) >= -1e-12) and np.all(q <= np.linspace(0, 1, 21) + 1e-9)


@pytest.mark.parametrize("sensor", ["s1", "s2"])
def test_information_traces_equal_position_information(sensor):
    rng = np.random.default_rng(3)
    params = SatParams()
    sm = params.s1 if sensor == "s1" else params.s2
    uav = rng.uniform(-2000, 2000, (4, 2, 3))
    pts = rng.uniform(-500, 500, (5, 3))
    tr = so.information_traces(uav, pts, sensor, params)
    assert tr.shape == (4, 2, 5)
    kind = "radar" if sensor == "s1" else "aoa"
    info = pcrlb.position_information(kind, pts[None, None, :, :], uav[:, :, None, :], sm.noise_cov())
    d = np.linalg.norm(pts[None, None] - uav[:, :, None], axis=-1)
    ref = np.trace(info, axis1=-2, axis2=-1) * sm.pd(d)
    np.testing.assert_allclose(tr, ref, rtol=1e-10)


def test_next_positions_match_kinematics_and_step_length():
    rng = np.random.default_rng(1)
    pb = so.sample_problem(rng)
    bank = rng.uniform(-0.5, 0.5, (7, 2))
    fpa = rng.uniform(-0.2, 0.2, (7, 2))
    s, chi = so.next_states(pb, bank, fpa)
    assert s.shape == (7, 2, 3) and chi.shape == (7, 2)
    for b in range(7):
        for i in range(2):
            p1, h1 = kinematics.step(pb.uav_pos[i], pb.uav_heading[i], bank[b, i], fpa[b, i], speed=50.0, dt=1.0)
            np.testing.assert_allclose(s[b, i], p1)
            assert h1 == pytest.approx(chi[b, i])
    # the chord of a 50 m arc is at most 50 m and at least 50·sinc-ish
    step = np.linalg.norm(s - pb.uav_pos, axis=-1)
    assert np.all(step <= 50.0 + 1e-9) and np.all(step > 49.0)


def test_penalties_by_hand():
    rng = np.random.default_rng(2)
    pb = so.sample_problem(rng)
    u = pb.params.penalty_u
    c = pb.centroid_pred
    # both fine
    s = np.array([c + [-3000, 1000, 800], c + [-3000, -1000, 800]])
    assert so.penalties(pb, s) == 0.0
    # UAV 0 at altitude 490 (10 m below), UAV 1 at 5010 (10 m above)
    s2 = s.copy()
    s2[0, 2], s2[1, 2] = 490.0, 5010.0
    assert so.penalty_terms(pb, s2)[0] == pytest.approx(-u * 20)
    # UAV 0 at 900 m from the centroid
    s3 = s.copy()
    s3[0] = c + [900.0, 0, 0]
    assert so.penalty_terms(pb, s3)[1] == pytest.approx(-u * 100)
    # UAVs 150 m apart: (3.41) counts both ordered pairs
    s4 = s.copy()
    s4[1] = s4[0] + [0, 150.0, 0]
    assert so.penalty_terms(pb, s4)[2] == pytest.approx(-u * 2 * 50)
    # (3.42) with a finite maximum distance
    pb5 = dataclasses.replace(pb, params=dataclasses.replace(pb.params, d_ss_max_m=1500.0))
    assert so.penalty_terms(pb5, s)[3] == pytest.approx(-u * 2 * 500)
    # switches b
    pb6 = dataclasses.replace(pb, params=dataclasses.replace(pb.params, b=(0, 1, 1, 1)))
    assert so.penalties(pb6, s2) == 0.0


def test_top_m_sum_and_best_objective_is_max_over_scan_sets():
    rng = np.random.default_rng(4)
    v = rng.random((3, 9))
    assert np.allclose(so.top_m_sum(v, 4), np.sort(v, -1)[:, -4:].sum(-1))
    assert np.allclose(so.top_m_sum(v, 20), v.sum(-1))
    pb = so.sample_problem(rng, n_cubes=7, n_targets=2)
    pb = dataclasses.replace(pb, params=dataclasses.replace(pb.params, scans_per_step=3))
    bank, fpa = np.array([0.1, -0.2]), np.array([0.05, 0.0])
    best = -np.inf
    for pick in itertools.combinations(range(9), 3):
        d = SatDecision(bank=bank, fpa=fpa, scan_cubes=(tuple(i for i in pick if i < 7),),
                        scan_targets=(tuple(i - 7 for i in pick if i >= 7),))
        best = max(best, so.evaluate(pb, d))
    assert so.best_objective(pb, bank[None], fpa[None])[0] == pytest.approx(best, rel=1e-12)
    c, t = so.best_scan_sets(pb, bank, fpa)
    d = SatDecision(bank=bank, fpa=fpa, scan_cubes=c, scan_targets=t)
    assert so.evaluate(pb, d) == pytest.approx(best, rel=1e-12)


def test_evaluate_equals_terms_and_batch():
    rng = np.random.default_rng(5)
    pb = so.sample_problem(rng)
    for _ in range(5):
        d = _random_decision(pb, rng)
        s = so.next_positions(pb, d.bank, d.fpa)
        v = so.scan_value(pb, s)[0]
        idx = list(d.scan_cubes[0]) + [so.n_cubes(pb) + t for t in d.scan_targets[0]]
        ref = so.centroid_term(pb, s) + so.penalties(pb, s) + v[idx].sum()
        assert so.evaluate(pb, d) == pytest.approx(ref, rel=1e-12)
        a, b = so.scan_arrays(pb, d)
        assert so.evaluate_batch(pb, d.bank[None], d.fpa[None], a[None], b[None])[0] == pytest.approx(ref, rel=1e-12)


def test_scan_value_groups_sum_their_members():
    rng = np.random.default_rng(6)
    pb = so.sample_problem(rng, n_uavs=3, groups=((0, 2), (1,)))
    s = so.next_positions(pb, np.zeros(3), np.zeros(3))
    v = so.scan_value(pb, s)
    assert v.shape == (2, 43)
    tc = so.information_traces(s, pb.cube_centers_pred, "s2", pb.params)
    np.testing.assert_allclose(v[0, :42], pb.weights[1] * pb.cube_importance * (tc[0] + tc[2]))
    np.testing.assert_allclose(v[1, :42], pb.weights[1] * pb.cube_importance * tc[1])
    assert np.all(v >= 0)


def test_not_scanning_counts_only_centroid_and_penalties():
    rng = np.random.default_rng(7)
    pb = so.sample_problem(rng, scanning=False)
    d = SatDecision(bank=np.zeros(2), fpa=np.zeros(2), scan_cubes=((),), scan_targets=((),))
    s = so.next_positions(pb, d.bank, d.fpa)
    assert so.evaluate(pb, d) == pytest.approx(float(so.centroid_term(pb, s) + so.penalties(pb, s)))
    with pytest.raises(ParameterError, match="must be empty"):
        so.evaluate(pb, dataclasses.replace(d, scan_cubes=((1,),)))


def test_check_decision_names_violations():
    rng = np.random.default_rng(8)
    pb = so.sample_problem(rng)
    d = _random_decision(pb, rng)
    so.check_decision(pb, d)
    th, ps = so.max_angles(pb.params)
    cases = [
        (dataclasses.replace(d, bank=np.array([th + 0.01, 0.0])), r"\(3.23\)"),
        (dataclasses.replace(d, fpa=np.array([0.0, -ps - 0.01])), r"\(3.24\)"),
        (dataclasses.replace(d, scan_cubes=(d.scan_cubes[0][:-1],) if d.scan_cubes[0] else ((0,),)), r"\(3.30\)"),
        (dataclasses.replace(d, scan_cubes=((0, 1, 2, 3, 4, 99),), scan_targets=((),)), "indices"),
        (dataclasses.replace(d, scan_cubes=((0, 0, 1, 2, 3, 4),), scan_targets=((),)), "twice"),
        (dataclasses.replace(d, scan_cubes=d.scan_cubes * 2), r"\(3.31\)"),
        (dataclasses.replace(d, bank=np.zeros(3)), "shape"),
    ]
    for bad, msg in cases:
        with pytest.raises(ParameterError, match=msg):
            so.check_decision(pb, bad)
    # fewer items than M: every group must scan all of them
    small = so.sample_problem(rng, n_cubes=3, n_targets=1)
    assert so.scan_count(small) == 4
    so.check_decision(small, SatDecision(bank=np.zeros(2), fpa=np.zeros(2), scan_cubes=((0, 1, 2),),
                                         scan_targets=((0,),)))


casadi = pytest.importorskip("casadi")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_casadi_twin_agrees_with_numpy(seed):
    rng = np.random.default_rng(seed)
    pb = so.sample_problem(rng, n_cubes=42, n_targets=2)
    F = so.casadi_objective(pb)
    th, ps = so.max_angles(pb.params)
    ng, nc, nd = len(pb.groups), so.n_cubes(pb), so.n_targets(pb)
    for _ in range(20):
        bank = rng.uniform(-th, th, 2)
        bank[rng.random(2) < 0.2] = 0.0  # the κ = 0 branch
        fpa = rng.uniform(-ps, ps, 2)
        a, b = rng.random((ng, nc)), rng.random((ng, nd))
        ref = so.evaluate_batch(pb, bank[None], fpa[None], a[None], b[None])[0]
        got = float(F(bank, fpa, a.reshape(-1), b.reshape(-1)))
        assert got == pytest.approx(ref, rel=1e-9, abs=1e-9 * abs(pb.params.penalty_u) * 1e-6)


def test_casadi_gradient_matches_finite_differences():
    rng = np.random.default_rng(11)
    pb = so.sample_problem(rng, n_cubes=12, n_targets=1)
    F = so.casadi_objective(pb)
    x = casadi.SX.sym("x", 4)
    nc, nd = so.n_cubes(pb), so.n_targets(pb)
    a = rng.random(nc)
    b = rng.random(nd)
    f = F(x[:2], x[2:], a, b)
    grad = casadi.Function("g", [x], [casadi.gradient(f, x)])
    for _ in range(5):
        x0 = np.concatenate([rng.uniform(-0.4, 0.4, 2), rng.uniform(-0.15, 0.15, 2)])
        g = np.asarray(grad(x0)).reshape(-1)
        h = 1e-6
        fd = np.array([(so.evaluate_batch(pb, (x0 + h * e)[None, :2], (x0 + h * e)[None, 2:], a[None, None], b[None, None])[0]
                        - so.evaluate_batch(pb, (x0 - h * e)[None, :2], (x0 - h * e)[None, 2:], a[None, None], b[None, None])[0])
                       / (2 * h) for e in np.eye(4)])
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-8 * max(1.0, np.abs(fd).max()))
