"""The tangent bound of the certified placement solvers: the identity (T), the per-sensor
enclosures and their gradients, the bound on boxes of the fixed-distance model, the
outward rounding, and the three-sensor certificates it makes possible."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from airsurv_opt.estimation.fim import fim, trace_inv_fim
from airsurv_opt.instances.placement import example_instance, make_placement_instance
from airsurv_opt.solve import placement_tangent as T
from airsurv_opt.solve.placement_global import _box_bounds, _Reduced, solve_global
from airsurv_opt.solve.placement_interval import I, _dn, _up


def test_identity_T_holds_for_every_symmetric_H_and_is_tight_at_the_inverse():
    rng = np.random.default_rng(0)
    for _ in range(200):
        A = rng.normal(size=(3, 3))
        F = A @ A.T + 1e-3 * np.eye(3)
        H = rng.normal(size=(3, 3)) * rng.choice([1e-3, 1.0, 1e3])
        H = H + H.T
        lhs = np.trace(np.linalg.inv(F))
        rhs = 2 * np.trace(H) - np.trace(H @ F @ H)
        assert rhs <= lhs * (1 + 1e-9) + 1e-9
        Hs = np.linalg.inv(F)
        assert 2 * np.trace(Hs) - np.trace(Hs @ F @ Hs) == pytest.approx(lhs, rel=1e-8)


def test_outward_rounding_is_at_least_nextafter():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(size=5000) * 10.0 ** rng.integers(-320, 300, 5000),
                        [0.0, -0.0, 5e-324, -5e-324, 2.0**-1022, 1.0, -1.0, 2.0, -4.0, np.finfo(float).max],
                        2.0 ** np.arange(-1074, 1023, 5.0), -(2.0 ** np.arange(-1074, 1023, 5.0))])
    for k in (1, 2, 3, 8):
        ref_dn, ref_up = x.copy(), x.copy()
        with np.errstate(over="ignore"):
            for _ in range(k):
                ref_dn, ref_up = np.nextafter(ref_dn, -np.inf), np.nextafter(ref_up, np.inf)
        assert np.all(_dn(x, k) <= ref_dn) and np.all(_up(x, k) >= ref_up)
    assert _dn(np.inf) == np.finfo(float).max and _up(-np.inf) == -np.finfo(float).max
    assert _dn(-np.inf) == -np.inf and _up(np.inf) == np.inf


def _values(Kf, s, a, w, consts):
    F = T.float_fim(s[:, None], a[:, None], w[:, None], *consts)
    return np.einsum("jk,mkj->m", Kf, F)


@pytest.mark.parametrize("active", [False, True])
@pytest.mark.parametrize("tied", [False, True])
@pytest.mark.parametrize("first", [False, True])
def test_per_sensor_enclosures_contain_every_value_and_derivative(active, tied, first):
    """tr(K F_i) on random boxes: the value interval and the upper bound contain every sampled
    value, the interval derivatives every central difference (sensor 1 has azimuth 0)."""
    rng = np.random.default_rng(2 + 4 * active + 2 * tied + first)
    m = 40
    sig, gam, eta = 0.02, 0.01, (3.0 if active else None)
    consts = (np.array([1 / sig**2]), np.array([1 / gam**2]), None if eta is None else np.array([1 / eta**2]))
    H = rng.normal(size=(m, 3, 3))
    H = H + np.swapaxes(H, 1, 2)
    Kf = H @ H
    c0, a0 = rng.uniform(-0.95, 0.95, m), rng.uniform(-3, 3, m)
    wd = rng.choice([1.0, 0.1, 0.01], m)
    s = I(np.clip(c0 - 0.3 * wd, -0.99, 0.99), np.clip(c0 + 0.3 * wd, -0.99, 0.99))
    a = None if first else I(a0 - wd, a0 + wd)
    w0 = rng.uniform(1e-5, 1e-3, m)
    ih2 = 1 / 40.0**2
    kw = dict(tied=np.ones(m, bool), ih2=I(np.array(ih2))) if tied else {}
    sb = T.SensorBox(s, a, I(w0), *T.noise_constants(sig, gam, eta), **kw)
    K = T._K(H)
    up, _, _ = T._upper(K, sb)
    w, dw = sb.weight(s)
    h, hs, ha = T._parts(K, sb, s, a, w, dw, True)
    e = 1e-7
    for q in range(m):
        S = rng.uniform(s.lo[q] + e, s.hi[q] - e, 300)
        A = np.zeros(300) if first else rng.uniform(a.lo[q] + e, a.hi[q] - e, 300)

        def val(S_, A_, q=q):
            return _values(Kf[q], S_, A_, S_**2 * ih2 if tied else np.full(S_.shape, w0[q]), consts)
        v = val(S, A)
        tol = 1e-9 * np.abs(v).max()
        assert v.max() <= up[q] + tol and v.max() <= h.hi[q] + tol and v.min() >= h.lo[q] - tol
        gs = (val(S + e, A) - val(S - e, A)) / (2 * e)
        slack = 1e-4 * np.abs(gs).max() + 1e-6 * np.abs(v).max()
        assert hs.lo[q] - slack <= gs.min() and gs.max() <= hs.hi[q] + slack
        if not first:
            ga = (val(S, A + e) - val(S, A - e)) / (2 * e)
            slack = 1e-4 * np.abs(ga).max() + 1e-6 * np.abs(v).max()
            assert ha.lo[q] - slack <= ga.min() and ga.max() <= ha.hi[q] + slack


def test_float_fim_is_the_fim_of_the_positions():
    rng = np.random.default_rng(3)
    s, a, d = rng.uniform(-0.9, 0.9, (20, 3)), rng.uniform(-3, 3, (20, 3)), rng.uniform(50, 200, (20, 3))
    c = np.sqrt(1 - s**2)
    P = np.stack([d * c * np.cos(a), d * c * np.sin(a), d * s], axis=-1)
    sig, gam, eta = np.array([0.01, 0.02, 0.03]), np.array([0.02, 0.01, 0.02]), np.array([2.0, 3.0, 4.0])
    ref = fim(P, sig, gam, eta)
    got = T.float_fim(s, a, 1 / d**2, 1 / sig**2, 1 / gam**2, 1 / eta**2)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("case", [("ex10", {"h_min": 0.0}), ("ex11", {"h_min": 30.0}),
                                  ("ex10", {"h_min": 0.0, "n_sensors": 4}), ("ex1", {"h_min": 30.0})])
def test_fixed_distance_box_bounds_are_below_every_feasible_point(case):
    """Random sub-boxes (wide to tiny, some at the optimum): the bound never exceeds tr(FIM^-1)
    at a feasible point sampled inside the box."""
    inst = example_instance(case[0], **case[1])
    red = _Reduced(inst)
    sig, gam, eta = inst.noise()
    rng = np.random.default_rng(4)
    m = 300
    c = rng.uniform(red.lo0, red.hi0, (m, red.nv))
    width = rng.choice([0.5, 0.05, 0.005, 0.0005], (m, 1)) * (red.hi0 - red.lo0)
    lo, hi = np.maximum(c - width, red.lo0), np.minimum(c + width, red.hi0)
    boxes = _box_bounds(red, lo.copy(), hi.copy())
    checked = 0
    for q in range(boxes.lo.shape[0]):
        X = rng.uniform(boxes.lo[q], boxes.hi[q], (200, red.nv))
        X = np.vstack([X, np.where(rng.random((50, red.nv)) < 0.5, boxes.lo[q], boxes.hi[q])])  # corners
        P = np.stack([red.positions(x) for x in X])
        ok = np.array([np.all([np.linalg.norm(p[i] - p[j]) >= inst.d_ss_min for i in range(len(p)) for j in range(i)]) for p in P])
        if not ok.any():
            continue
        v = trace_inv_fim(P[ok], sig, gam, eta)
        assert boxes.lb[q] <= v.min() * (1 + 1e-12), (q, boxes.lb[q], v.min())
        checked += 1
    assert checked > 50
    # and it is informative: on the smallest boxes within 5 % of the value at the midpoint
    tiny = np.max((boxes.hi - boxes.lo) / (red.hi0 - red.lo0), axis=1) <= 1.01e-3
    mid = np.stack([red.positions(x) for x in 0.5 * (boxes.lo[tiny] + boxes.hi[tiny])])
    fm = trace_inv_fim(mid, sig, gam, eta)
    assert tiny.sum() >= 3 and np.all(boxes.lb[tiny][np.isfinite(fm)] >= 0.95 * fm[np.isfinite(fm)])


def test_example10_at_h_min_0_is_certified_and_is_the_thesis_configuration():
    """The case the mean-value bound left at a 15 % gap after 10 minutes: certified with a box
    budget (a bound that lost its second order would hit it), thesis geometry
    θ = 0, 90, -90°, φ1 = asin 0.95, φ2 = φ3 = 0."""
    inst = example_instance("ex10", h_min=0.0)
    g = solve_global(inst, time_limit=300, max_boxes=200_000)
    assert g.status.value == "optimal" and g.gap <= 1e-4 and g.bound <= g.objective
    P = np.array(g.solution["positions"])
    sig, gam, eta = inst.noise()
    assert float(trace_inv_fim(P, sig, gam, eta)) == pytest.approx(g.objective, rel=1e-12)
    assert sorted(np.round(P[:, 2], 3)) == pytest.approx([0.0, 0.0, 95.0], abs=0.01)
    ev = g.evaluation
    daz = sorted(ev["azimuth_diff_deg"][i][j] for i in range(3) for j in range(i + 1, 3))
    assert daz == pytest.approx([90.0, 90.0, 180.0], abs=0.05)
    # the thesis's configuration, evaluated directly, is within the certified gap
    thesis = np.array([[math.sqrt(100**2 - 95**2), 0, 95], [0, 100, 0], [0, -100, 0]])
    assert g.bound <= float(trace_inv_fim(thesis, sig, gam, eta)) <= g.objective * (1 + 1e-6)


def test_three_sensors_with_a_minimum_distance_certified_off_d_min():
    """§3.6.6 (h in [85, 95] m, d >= 100 m): certified, sensors on the 85 m plane at 103.9 m."""
    g = solve_global(example_instance("track3"), time_limit=300, max_boxes=300_000)
    assert g.status.value == "optimal" and g.gap <= 1e-4
    assert g.evaluation["target_distances"] == pytest.approx([103.945] * 3, abs=0.01)
    assert g.evaluation["altitudes"] == pytest.approx([85.0] * 3, abs=1e-3)


def test_active_three_sensors_certified_below_the_multistart():
    from airsurv_opt.solve.placement_local import solve_local

    inst = make_placement_instance(name="t", n_sensors=3, mode="active", sigma_deg=1.0, gamma_deg=1.0, eta=2.0,
                                   h_min=20.0, h_max=95.0, d_target=100.0, d_ss_min=15.0)
    g = solve_global(inst, time_limit=120, max_boxes=300_000)
    loc = solve_local(inst, n_starts=30, seed=5)
    assert g.status.value == "optimal" and g.bound <= loc.objective * (1 + 1e-12)
    assert g.objective <= loc.objective * (1 + 1e-4)


def test_cli_three_sensor_global_json():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "airsurv_opt.cli", "placement", "solve", "--sensors", "3", "--mode", "passive",
                          "--h-min", "90", "--h-max", "95", "--d-target", "100", "--d-ss-min", "15", "--sigma-deg", "1",
                          "--gamma-deg", "1", "--global", "--time-limit", "120", "--json"],
                         capture_output=True, text=True, check=True)
    r = json.loads(out.stdout)
    assert r["status"] == "optimal" and r["gap"] <= 1e-4
    P = np.array(r["solution"]["positions"])
    assert float(trace_inv_fim(P, [math.radians(1)] * 3, [math.radians(1)] * 3)) == pytest.approx(r["objective"], rel=1e-12)
    assert np.round(P[:, 2], 6).tolist() == [90.0, 90.0, 90.0]
