"""PCRLB (4.16)–(4.18), IRF, predictive batch, RHC objective, Pd models (4.33)–(4.35)."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import detection as det
from airsurv_opt.estimation import filters as flt
from airsurv_opt.estimation import irf, motion, pcrlb
from airsurv_opt.estimation import kinematics as kin
from airsurv_opt.estimation import measurement as meas

SENSOR = np.array([0.0, 0.0, 1000.0])


# ------------------------------------------------------------------ IRF
def test_irf_no_clutter_and_monotone():
    """r = 1 at Pd = 1 without clutter, r = Pd without clutter, r decreases as Pd falls
    (at every tabulated density) and as the clutter density rises (within 1e-3 QMC noise)."""
    for nz in (2, 3):
        assert irf.irf(1.0, 0.0, nz) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(irf.irf(np.linspace(0, 1, 11), 0.0, nz), np.linspace(0, 1, 11), atol=1e-12)
        tab = irf.table(nz)
        assert np.all(np.diff(tab, axis=0) > 0)  # increasing in Pd ⇔ decreasing as Pd falls
        assert np.all(np.diff(tab[1:], axis=1) < 1e-3)  # non-increasing in λ'
        assert tab[-1, -1] < 0.6 * tab[-1, 1]  # heavy clutter really reduces information
        assert np.all((tab >= 0) & (tab <= 1 + 1e-9))


def _irf_simulated(nz, pd, lam, N, seed, mmax=25):
    """Independent estimate of r: simulate gated scans, differentiate the log-likelihood
    numerically (central differences), average |score|²/n_z."""
    from scipy.stats import chi2

    rng = np.random.default_rng(seed)
    pg = irf.GATE_PROB
    g = np.sqrt(chi2.ppf(pg, nz))
    vg = irf.ball_volume(nz, g)
    m = rng.poisson(lam * vg, N)
    assert m.max() <= mmax
    cl = rng.normal(size=(N, mmax, nz))
    cl *= (g * rng.random((N, mmax, 1)) ** (1 / nz)) / np.linalg.norm(cl, axis=2, keepdims=True)
    valid = np.arange(mmax)[None] < m[:, None]
    t = rng.normal(size=(N, nz))
    det_ = (rng.random(N) < pd) & ((t**2).sum(1) <= g * g)
    pts = np.concatenate([t[:, None], cl], 1)
    ok = np.concatenate([det_[:, None], valid], 1)

    def loglik(hv):
        e = pts - hv
        phi = np.exp(-0.5 * (e**2).sum(2)) / (2 * np.pi) ** (nz / 2)
        return np.log((1 - pd * pg) * lam + pd * (phi * ok).sum(1))

    eps = 1e-5
    score = np.stack([(loglik(eps * np.eye(nz)[i]) - loglik(-eps * np.eye(nz)[i])) / (2 * eps)
                      for i in range(nz)], 1)
    return (score**2).sum(1).mean() / nz


def test_irf_against_independent_simulation():
    """Independent check of one table entry (nz = 2, Pd = 0.7, λ' = 0.01 per whitened unit area):
    20 000 simulated scans, seed 3; tolerance 5 % (≈ 4 standard errors)."""
    assert irf.irf(0.7, 0.01, 2) == pytest.approx(_irf_simulated(2, 0.7, 0.01, 20_000, 3), rel=0.05)


@pytest.mark.slow
def test_irf_against_independent_simulation_3d():
    """nz = 3 (radar), Pd = 0.9 and 0.5, λ' = 0.02: 50 000 simulated scans each; tolerance 4 %."""
    for pd in (0.9, 0.5):
        r_sim = _irf_simulated(3, pd, 0.02, 50_000, 17, mmax=40)
        assert irf.irf(pd, 0.02, 3) == pytest.approx(r_sim, rel=0.04)


def test_irf_parameters():
    with pytest.raises(ParameterError, match="lam_w"):
        irf.irf(0.5, -1.0)
    with pytest.raises(ParameterError, match="nz"):
        irf.table(4)


# ------------------------------------------------------------------ PCRLB
def test_position_information_matches_jacobian():
    rng = np.random.default_rng(0)
    t, s = rng.normal(0, 1e4, (30, 3)), rng.normal(0, 1e3, (30, 3))
    for kind in ("radar", "aoa"):
        R = meas.noise_cov(kind)
        H = meas.jacobian(kind, np.concatenate([t, np.zeros((30, 3))], 1)[:, [0, 3, 1, 4, 2, 5]], s)
        ref = np.swapaxes(H, -1, -2) @ np.linalg.inv(R) @ H
        got = pcrlb.position_information(kind, t, s, R)
        np.testing.assert_allclose(got, ref[:, [0, 2, 4]][:, :, [0, 2, 4]], rtol=1e-10, atol=1e-18)


def test_predictive_batch_matches_sequential_recursion():
    """The vectorized covariance-form batch equals (4.16)–(4.18) applied step by step."""
    rng = np.random.default_rng(1)
    C, S, Q, H = 7, 2, 2, 4
    F, G = motion.cv(1.0, 2.0, 6)
    J0 = np.stack([np.linalg.inv(np.diag([100.0**2, 20.0**2] * 3)), np.linalg.inv(np.diag([300.0**2, 30.0**2] * 3))])
    x = np.array([[0.0, 150, 0, 0, 2000, 0], [5000, -100, 3000, 50, 3000, 0]])
    xp = np.stack([x @ np.linalg.matrix_power(F, h + 1).T for h in range(H)], 1)
    pos, _ = kin.propagate(np.array([[-6000.0, 4000, 500], [-6000, -4000, 500]]), np.zeros(2),
                           rng.uniform(-0.5, 0.5, (C, S, H)), rng.uniform(-0.25, 0.25, (C, S, H)))
    observe = rng.random((C, H)) < 0.7
    pd = rng.uniform(0.3, 1.0, (C, S, Q, H))
    lam = 1e-2
    tr, Jend = pcrlb.predictive_pcrlb(J0, F, G, xp, pos, observe, "radar", pd=pd, clutter_density=lam,
                                      return_info=True)
    R = meas.noise_cov("radar")
    for c in range(C):
        for q in range(Q):
            J = J0[q]
            for h in range(H):
                Jz = pcrlb.measurement_information("radar", xp[q, h], pos[c, :, h], R, pd[c, :, q, h] * observe[c, h],
                                                   lam)
                J = pcrlb.pcrlb_step(J, F, G, Jz)
                assert tr[c, q, h] == pytest.approx(np.trace(np.linalg.inv(J)), rel=1e-9)
            np.testing.assert_allclose(Jend[c, q], J, rtol=1e-6, atol=1e-12 * np.abs(J).max())


def test_passive_mode_gives_no_target_information_and_fim_sums():
    F, G = motion.cv(1.0, 1.0, 6)
    J0 = np.linalg.inv(np.diag([100.0**2, 20.0**2] * 3))[None]
    xp = np.array([[[1000.0, 0, 20000, 0, 3000, 0]] * 3])
    pos = np.zeros((2, 2, 3, 3))
    pos[..., 2] = 500.0
    pos[:, 1, :, 0] = 8000.0
    tr = pcrlb.predictive_pcrlb(J0, F, G, xp, pos, np.array([[True] * 3, [False] * 3]))
    prior = J0[0]
    for h in range(3):
        prior = pcrlb.prior_information(prior, F, G)
        assert tr[1, 0, h] == pytest.approx(np.trace(np.linalg.inv(prior)))
    assert np.all(tr[0] < tr[1])
    # multi-UAV FIM = sum of single-UAV FIMs
    R = meas.noise_cov("radar")
    both = pcrlb.measurement_information("radar", xp[0, 0], pos[0, :, 0], R)
    one = [pcrlb.measurement_information("radar", xp[0, 0], pos[0, s:s + 1, 0], R) for s in range(2)]
    np.testing.assert_allclose(both, one[0] + one[1])


def test_mode_sequences_and_objective():
    u = pcrlb.mode_sequences(3)
    np.testing.assert_array_equal(u, [[False, True, True], [True, True, False]])
    traces = np.arange(2 * 2 * 3, dtype=float).reshape(2, 2, 3)
    obj = pcrlb.rhc_objective(traces, u, decay=[1.0, 0.5, 0.25])
    assert obj[0] == pytest.approx(0.5 * (1 + 4) + 0.25 * (2 + 5))
    assert obj[1] == pytest.approx(1.0 * (6 + 9) + 0.5 * (7 + 10))
    with pytest.raises(ParameterError, match="H"):
        pcrlb.mode_sequences(1)


def _ekf_mse_vs_pcrlb(runs, steps, seed):
    rng = np.random.default_rng(seed)
    F, Q = motion.cv(1.0, 1.0, 6)
    P0 = np.diag([200.0**2, 20.0**2] * 3)
    xm = np.array([20_000.0, -150.0, 5_000.0, 100.0, 3_000.0, 0.0])
    x0 = xm + rng.multivariate_normal(np.zeros(6), P0, size=runs)
    truth = [x0]
    for _ in range(steps):
        truth.append(motion.propagate_linear(truth[-1], F, Q, rng))
    truth = np.stack(truth, 1)
    R = meas.noise_cov("radar", sigma_angle=0.01)  # 10 mrad: the EKF is nearly efficient at 20 km
    x, P = np.broadcast_to(xm, (runs, 6)).copy(), np.broadcast_to(P0, (runs, 6, 6)).copy()
    J = np.linalg.inv(P0)
    mse, se, bound = [], [], []
    for k in range(1, steps + 1):
        x, P = flt.ekf_predict(x, P, F, Q)
        z = meas.measure("radar", truth[:, k], SENSOR, rng, R)
        x, P, *_ = flt.ekf_update(x, P, z, "radar", SENSOR, R)
        # (4.18): expectation over the true-state distribution, by averaging over the runs
        Jz = pcrlb.measurement_information("radar", truth[:, k], SENSOR[None], R).mean(0)
        J = pcrlb.pcrlb_step(J, F, Q, Jz)
        e2 = ((x - truth[:, k]) ** 2).sum(1)
        mse.append(e2.mean())
        se.append(e2.std(ddof=1) / np.sqrt(runs))
        bound.append(np.trace(np.linalg.inv(J)))
    return np.array(mse), np.array(se), np.array(bound)


def test_ekf_mse_not_below_pcrlb():
    """(4.15) in trace form. Clutter-free, Pd = 1: the EKF's MSE (trace, 200 MC runs, seed 8) is not below the PCRLB
    by more than 3 Monte Carlo standard errors at any step — and stays within 25 % of it
    (the EKF is nearly efficient here, so the bound is not vacuous)."""
    mse, se, bound = _ekf_mse_vs_pcrlb(200, 30, seed=8)
    assert np.all(mse >= bound - 3 * se)
    assert np.all(mse[5:] <= 1.25 * bound[5:])


@pytest.mark.slow
def test_ekf_mse_not_below_pcrlb_heavy():
    mse, se, bound = _ekf_mse_vs_pcrlb(2000, 60, seed=9)
    assert np.all(mse >= bound - 3 * se)


# ------------------------------------------------------------------ Pd models
def test_pd_range_law_breakpoints():
    """(4.33) by hand: 0.9 below 2.22 km, 1 − 4.5e-5 D in between, 0.1 beyond 20 km."""
    D = np.array([100.0, 2219.0, 2300.0, 10_000.0, 19_999.0, 20_001.0])
    np.testing.assert_allclose(det.pd_range(D), [0.9, 0.9, 1 - 4.5e-5 * 2300, 0.55, 1 - 4.5e-5 * 19_999, 0.1])


def test_pd_jammer_breakpoints():
    """(4.34)–(4.35) and total corruption by hand, D = 10 km (f1 = 0.55)."""
    d = np.deg2rad
    D = 10_000.0
    f1 = 0.55
    # no jammer within 6°
    assert det.pd_model(D, d([[7.0, 30.0]]))[0] == pytest.approx(f1)
    assert det.pd_model(D, d([[6.0]]))[0] == pytest.approx(f1)
    # corrupted, θ = 4° → f1 − (f1 − 0.02)(6 − 4)/4
    assert det.pd_model(D, d([[4.0, 10.0]]))[0] == pytest.approx(f1 - (f1 - 0.02) * 0.5)
    assert det.pd_model(D, d([[2.0]]))[0] == pytest.approx(0.02)  # θ = ρ2: f2 = 0.02
    assert det.pd_model(D, d([[5.0, 3.0]]))[0] == pytest.approx(f1 - (f1 - 0.02) * 0.75)  # min over J1
    # total corruption below 2°
    assert det.pd_model(D, d([[1.9, 5.0]]), d([[0.0, 0.0]]), anti_jamming=True)[0] == pytest.approx(0.02)
    # spatial anti-jamming, estimate 0.5° off: min(f2 + 0.5 − 0.2·0.5, f1)
    f2 = f1 - (f1 - 0.02) * 0.5
    assert det.pd_model(D, d([[4.0]]), d([[0.5]]), anti_jamming=True)[0] == pytest.approx(min(f2 + 0.4, f1))
    f2b = f1 - (f1 - 0.02) * 0.875  # θ = 2.5°
    assert det.pd_model(D, d([[2.5]]), d([[1.5]]), anti_jamming=True)[0] == pytest.approx(f2b + 0.2)
    # estimate ≥ 2° off: no increment ("otherwise" branch of (4.35))
    assert det.pd_model(D, d([[4.0]]), d([[2.5]]), anti_jamming=True)[0] == pytest.approx(f2)
    # only jammers in J1 count for the max in (4.35)
    assert det.pd_model(D, d([[4.0, 20.0]]), d([[0.5, 9.0]]), anti_jamming=True)[0] == pytest.approx(min(f2 + 0.4, f1))
    assert det.corruption_state(d([[7.0], [4.0], [1.0]])).tolist() == [0, 1, 2]


def test_los_angle():
    s = np.zeros(3)
    assert det.los_angle([1.0, 0, 0], s, [0, 1.0, 0]) == pytest.approx(np.pi / 2)
    assert det.los_angle([1000.0, 0, 0], s, [1000.0, 1000.0 * np.tan(0.01), 0]) == pytest.approx(0.01, rel=1e-12)
    assert det.los_angle([5.0, 5, 5], [1.0, 1, 1], [9.0, 9, 9]) == pytest.approx(0.0, abs=1e-7)
