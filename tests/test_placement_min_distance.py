"""Global solver with a minimum sensor-to-target distance (3.17): monotonicity of the FIM
in the distance, the reduced objective, validity of the box bounds, agreement with the
fixed-distance solver, a dense grid, infeasible inputs, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airsurv_opt.errors import InstanceError, ParameterError
from airsurv_opt.estimation.fim import fim, trace_inv_fim
from airsurv_opt.instances.placement import example_instance, make_placement_instance
from airsurv_opt.solve.placement_global import solve_global
from airsurv_opt.solve.placement_global_min import MinDistanceModel, _bounds

BASE = dict(name="t", n_sensors=2, sigma_deg=1.0, gamma_deg=1.0, h_min=0.0, h_max=95.0, d_target_min=100.0, d_ss_min=15.0)


def _pos(az, el, d):
    az, el, d = np.asarray(az, float), np.asarray(el, float), np.asarray(d, float)
    return np.stack([d * np.cos(el) * np.cos(az), d * np.cos(el) * np.sin(az), d * np.sin(el)], axis=-1)


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    active=st.booleans(),
    scale=st.floats(1.01, 20.0),
)
def test_fim_is_loewner_non_increasing_in_each_distance(seed, active, scale):
    """For fixed directions, moving one sensor away along its direction can only lose
    information: F(d) - F(d') is PSD for d < d', so tr(F^-1) does not decrease."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4))
    az = rng.uniform(-math.pi, math.pi, n)
    el = rng.uniform(-1.5, 1.5, n)
    d = rng.uniform(10.0, 500.0, n)
    sig = rng.uniform(0.001, 0.05, n)
    gam = rng.uniform(0.001, 0.05, n)
    eta = rng.uniform(0.5, 20.0, n) if active else None
    k = int(rng.integers(0, n))
    d2 = d.copy()
    d2[k] *= scale
    F1 = fim(_pos(az, el, d), sig, gam, eta)
    F2 = fim(_pos(az, el, d2), sig, gam, eta)
    ev = np.linalg.eigvalsh(F1 - F2)
    assert ev.min() >= -1e-9 * np.abs(F1).max()
    # the difference is exactly (1/d^2 - 1/d'^2) times the unit-distance angular term
    M = fim(_pos(az[k : k + 1], el[k : k + 1], [1.0]), sig[k : k + 1], gam[k : k + 1], None)
    np.testing.assert_allclose(F1 - F2, (1 / d[k] ** 2 - 1 / d2[k] ** 2) * M, rtol=1e-7, atol=1e-9 * np.abs(F1).max())
    t1 = trace_inv_fim(_pos(az, el, d), sig, gam, eta)
    t2 = trace_inv_fim(_pos(az, el, d2), sig, gam, eta)
    if math.isfinite(t1):
        assert t2 >= t1 * (1 - 1e-9)


def _random_points(mod, rng, m):
    n = mod.n
    s = rng.uniform(-0.95, 0.95, (m, n))
    al = np.concatenate([np.zeros((m, 1)), rng.uniform(-math.pi, math.pi, (m, n - 1))], axis=1)
    t = rng.uniform(0.05, 1.0, (m, n))
    return s, al, t


@pytest.mark.parametrize("ex", ["ex5", "ex9", "track3"])
def test_reduced_objective_equals_the_fim_objective(ex):
    from airsurv_opt.solve.placement_interval import F as Fl

    mod = MinDistanceModel(example_instance(ex))
    s, al, t = _random_points(mod, np.random.default_rng(1), 500)
    P = mod.positions(s, al, t)
    ref = mod.values(P)
    got = mod.objective([Fl(s[:, i]) for i in range(mod.n)], [Fl(al[:, i]) for i in range(1, mod.n)],
                        [Fl((t[:, i] / mod.dm) ** 2) for i in range(mod.n)])[0].x
    fin = np.isfinite(ref)
    np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-8)
    # reduce() inverts positions() up to the symmetry (same objective)
    for q in range(5):
        s2, a2, t2 = mod.reduce(P[q])
        P2 = mod.positions(s2[None], a2[None], t2[None])[0]
        assert mod.values(P2[None])[0] == pytest.approx(ref[q], rel=1e-9)


@pytest.mark.parametrize("ex", ["ex5", "ex9"])
def test_box_bounds_are_below_every_feasible_point_of_the_box(ex):
    """Random sub-boxes of the domain: the lower bound never exceeds tr(FIM^-1) at a
    feasible point sampled inside the box (the certificate's basic invariant)."""
    mod = MinDistanceModel(example_instance(ex))
    rng = np.random.default_rng(7)
    m = 400
    a = rng.uniform(mod.lo0, mod.hi0, (m, mod.nv))
    b = rng.uniform(mod.lo0, mod.hi0, (m, mod.nv))
    width = rng.choice([1.0, 0.2, 0.02], (m, 1))
    lo, hi = np.minimum(a, b), np.minimum(a, b) + width * np.abs(b - a)
    hi = np.minimum(hi, mod.hi0)
    live = mod.propagate(lo, hi)
    lo, hi = lo[live], hi[live]
    pc = mod.pair_class(lo, hi)
    lb, _, _ = _bounds(mod, lo.copy(), hi.copy(), pc)
    checked = 0
    n = mod.n
    for q in range(lo.shape[0]):
        x = rng.uniform(lo[q], hi[q], (200, mod.nv))
        s, t = x[:, :n], x[:, mod.ti]
        al = np.concatenate([np.zeros((200, 1)), x[:, n : 2 * n - 1]], axis=1)
        P = mod.positions(s, al, np.maximum(t, 1e-9))
        ok = mod.feasible_points(P)
        if not np.any(ok):
            continue
        v = mod.values(P[ok])
        assert lb[q] <= v.min() + 1e-12, (q, lb[q], v.min())
        assert pc[q] != 0
        checked += 1
    assert checked > 20


def test_min_distance_equals_fixed_distance_when_the_band_allows_d_min_everywhere():
    """Ex 4 (h in [0, 95] m, d >= 100 m): every direction allows d = d_min, so by the
    monotonicity the optimum is Example 1's at d = 100 m (h_min = 0)."""
    g_min = solve_global(example_instance("ex4"), time_limit=60)
    g_fix = solve_global(example_instance("ex1", h_min=0.0), time_limit=60)
    assert g_min.status.value == g_fix.status.value == "optimal"
    assert g_min.gap <= 1e-4 and g_fix.gap <= 1e-4
    assert g_min.objective == pytest.approx(g_fix.objective, rel=1e-6)
    assert g_min.bound <= g_fix.objective and g_fix.bound <= g_min.objective
    assert g_min.evaluation["target_distances"] == pytest.approx([100.0, 100.0], abs=1e-4)
    assert sorted(g_min.evaluation["altitudes"]) == pytest.approx([0.0, 95.0], abs=1e-3)


def _grid_values(inst, zlo, zhi, nz, dmax, nd, step_deg=1.0):
    z = np.linspace(zlo, zhi, nz)
    d = np.linspace(inst.d_target_min, dmax, nd)
    a = np.radians(np.arange(0.0, 180.0 + 1e-9, step_deg))
    Z1, Z2, D1, D2, A = (x.ravel() for x in np.meshgrid(z, z, d, d, a, indexing="ij"))
    R1, R2 = np.sqrt(D1**2 - Z1**2), np.sqrt(D2**2 - Z2**2)
    P = np.stack([np.stack([R1, 0 * R1, Z1], -1), np.stack([R2 * np.cos(A), R2 * np.sin(A), Z2], -1)], axis=1)
    ok = np.linalg.norm(P[:, 0] - P[:, 1], axis=1) >= inst.d_ss_min
    sig, gam, eta = inst.noise()
    return trace_inv_fim(P[ok], sig, gam, eta)


def test_example9_certified_below_a_dense_grid_and_found_by_the_multistart():
    """Ex 9 (active, h in [65, 95] m, d >= 100 m): the bound is below every point of a dense
    feasible grid over both altitudes, both distances and the azimuth difference, the
    incumbent below the grid minimum; IPOPT's multistart reaches the certified optimum."""
    from airsurv_opt.solve.placement_local import solve_local

    inst = example_instance("ex9")
    g = solve_global(inst, time_limit=60)
    assert g.status.value == "optimal" and g.gap <= 1e-4 and g.bound <= g.objective
    vals = _grid_values(inst, 65, 95, 7, 140, 9, 0.5)
    assert g.bound <= vals.min() + 1e-12
    assert g.objective <= vals.min() * (1 + 1e-9)
    assert vals.min() <= g.objective * (1 + 0.01)  # the grid gets close: the incumbent is not an outlier
    assert g.evaluation["azimuth_diff_deg"][0][1] == pytest.approx(105.6, abs=0.1)
    assert sorted(g.evaluation["altitudes"]) == pytest.approx([65.0, 95.0], abs=1e-3)
    loc = solve_local(inst)
    assert g.bound <= loc.objective <= g.objective * (1 + 1e-6)


@pytest.mark.slow
def test_example5_certified_below_a_dense_grid_and_beats_the_fixed_distance():
    """Ex 5 (sigma 0.1°, gamma 2°, h in [75, 95] m, d >= 100 m): the certified optimum keeps
    both sensors at 75 m but moves them out to d ≈ 106 m; its bound is below every point
    of a dense feasible grid (altitudes, distances, azimuth difference) and its objective
    below the grid minimum and below the fixed-distance optimum (Example 2 at h_min 75)."""
    inst = example_instance("ex5")
    g = solve_global(inst, time_limit=300)
    assert g.status.value == "optimal" and g.gap <= 1e-4 and g.bound <= g.objective
    vals = _grid_values(inst, 75, 95, 6, 130, 16)
    assert g.bound <= vals.min() + 1e-12
    assert g.objective <= vals.min() * (1 + 1e-9)
    assert vals.min() <= g.objective * (1 + 0.01)  # the grid gets close: the incumbent is not an outlier
    fixed = solve_global(example_instance("ex2", h_min=75.0), time_limit=60)
    assert fixed.status.value == "optimal"
    assert g.objective < fixed.bound  # strictly better than any d = 100 m configuration
    assert min(g.evaluation["target_distances"]) > 104.0
    assert g.evaluation["altitudes"] == pytest.approx([75.0, 75.0], abs=1e-3)


def test_infeasible_or_unsupported_inputs_are_clear():
    # the altitude bands alone are farther apart than (3.19) allows
    with pytest.raises(InstanceError, match="field 'd_ss_max'"):
        make_placement_instance(**{**BASE, "h_min": [0.0, 60.0], "h_max": [10.0, 95.0], "d_ss_max": 40.0})
    with pytest.raises(InstanceError, match="field 'h_min'"):
        make_placement_instance(**{**BASE, "h_min": 96.0})
    # (3.16) with a minimum distance: not handled by the certified solver
    with pytest.raises(ParameterError, match="equal altitudes"):
        solve_global(make_placement_instance(**{**BASE, "equal_altitude": True}), time_limit=5)


def test_unprovable_infeasibility_is_not_reported_as_a_solution():
    """Four sensors on one altitude plane cannot be pairwise exactly 15 m apart (four
    equidistant points are not coplanar); without an upper distance bound the boxes near
    infinity cannot be closed, so the solver must end without a configuration."""
    inst = make_placement_instance(**{**BASE, "n_sensors": 4, "h_min": 0.0, "h_max": 0.0, "d_ss_min": 15.0, "d_ss_max": 15.0})
    g = solve_global(inst, time_limit=3, warm_start=False)
    assert g.status.value in ("infeasible", "time_limit") and g.objective is None


def test_cli_solve_min_distance_global():
    """The CLI's certified answer on Example 9, checked from its positions alone: the
    constraints hold, the evaluator and a direct tr(FIM^-1) agree with the reported
    objective, bound <= objective with a consistent gap, the bound is below a dense
    feasible grid and below IPOPT's multistart, and the objective is near the grid minimum."""
    import subprocess
    import sys

    from airsurv_opt.evaluation.placement import evaluate_placement
    from airsurv_opt.solve.placement_local import solve_local

    p = subprocess.run([sys.executable, "-m", "airsurv_opt.cli", "placement", "solve", "--sensors", "2", "--mode", "active",
                        "--eta-m", "5", "--h-min", "65", "--h-max", "95", "--d-target-min", "100", "--d-ss-min", "15",
                        "--sigma-deg", "1", "--gamma-deg", "1", "--global", "--time-limit", "60", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    inst = make_placement_instance(name="cli", n_sensors=2, mode="active", eta=5.0, sigma_deg=1.0, gamma_deg=1.0, h_min=65.0,
                                   h_max=95.0, d_target_min=100.0, d_ss_min=15.0)
    P = np.asarray(res["solution"]["positions"], float)
    assert P.shape == (2, 3)
    # (3.15), (3.17), (3.18) checked directly (the target is at the origin)
    assert np.all((P[:, 2] >= 65.0 - 1e-6) & (P[:, 2] <= 95.0 + 1e-6))
    assert np.all(np.linalg.norm(P, axis=1) >= 100.0 - 1e-6)
    assert np.linalg.norm(P[0] - P[1]) >= 15.0 - 1e-6
    ev = evaluate_placement(inst, P)
    assert ev.feasible, ev.violations
    sig, gam, eta = inst.noise()
    direct = float(trace_inv_fim(P, sig, gam, eta))
    assert res["objective"] == pytest.approx(ev.objective, rel=1e-12)
    assert res["objective"] == pytest.approx(direct, rel=1e-9)
    obj, bound = res["objective"], res["bound"]
    assert res["status"] == "optimal" and 0 < bound <= obj
    assert res["gap"] == pytest.approx((obj - bound) / abs(obj), rel=1e-9, abs=1e-15) and res["gap"] <= 1e-4
    vals = _grid_values(inst, 65, 95, 7, 140, 9, 0.5)
    assert bound <= vals.min() + 1e-12
    assert obj <= vals.min() * (1 + 1e-9)
    assert vals.min() <= obj * (1 + 0.01)
    loc = solve_local(inst)
    assert bound <= loc.objective * (1 + 1e-12)
    assert obj == pytest.approx(loc.objective, rel=1e-4)
    # the thesis's Example 9 geometry: 95 m and 65 m, |θ1-θ2| = 105.6°
    assert res["evaluation"]["azimuth_diff_deg"][0][1] == pytest.approx(105.6, abs=0.1)


def test_bench_section_says_where_the_optimum_leaves_d_min():
    from airsurv_opt.benchmarks.placement import _min_distance_section

    row = {"example": "ex5", "min_distance": True, "thesis": "a | b", "global_status": "optimal", "global_objective": 13.749,
           "global_bound": 13.7477, "global_gap": 1e-4, "global_time_s": 10.0, "global_altitudes": [75.0, 75.0],
           "global_distances": [105.93, 105.93], "global_azimuth_diff_deg": [99.95], "local_finds_global": True,
           "local_starts_needed": 1, "local_starts": 8, "fixed_objective": 13.9588, "fixed_status": "optimal"}
    same = {**row, "example": "ex9", "global_distances": [100.0, 100.0], "global_objective": 5.2375, "fixed_objective": 5.2375}
    text = "\n".join(_min_distance_section([row, same]))
    assert "a \\| b" in text
    assert "ex5: the certified optimum is **not** at the minimum distance" in text and "13.9588" in text
    assert "ex9: the certified optimum has every sensor at d_min" in text
