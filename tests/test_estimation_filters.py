"""EKF / IMM: NEES consistency over Monte Carlo runs, cross-check against FilterPy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from airsurv_opt.estimation import filters as flt
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation import motion

SENSOR = np.array([0.0, 0.0, 1000.0])
R_RADAR = meas.noise_cov("radar", sigma_angle=0.01)  # 10 mrad: the EKF/IMM consistency checks below (ECM default: 20)


def _cv_truth(rng, runs, steps, q=1.0):
    F, Q = motion.cv(1.0, q, 6)
    x0 = np.array([20_000.0, -150.0, 5_000.0, 100.0, 3_000.0, 0.0])
    return F, Q, motion.simulate(x0, F, Q, steps, rng, n_runs=runs)


def _anees_check(nees_runs, dim, min_frac):
    """ANEES_k over N runs inside the two-sided 95 % interval of χ²(N·dim)/N for at least
    ``min_frac`` of the steps, and the time-averaged ANEES inside that same interval (the
    NEES of one run is correlated over time, so no narrower χ²(N·K·dim) band is claimed)."""
    N = nees_runs.shape[0]
    anees = nees_runs.mean(0)
    lo, hi = chi2.ppf([0.025, 0.975], N * dim) / N
    frac = np.mean((anees >= lo) & (anees <= hi))
    return frac, anees.mean(), (lo, hi), frac >= min_frac and lo <= anees.mean() <= hi


def run_ekf_mc(runs, steps, seed):
    rng = np.random.default_rng(seed)
    F, Q, truth = _cv_truth(rng, runs, steps)
    P0 = np.diag([100.0**2, 20.0**2] * 3)
    x = truth[:, 0] + rng.multivariate_normal(np.zeros(6), P0, size=runs)
    P = np.broadcast_to(P0, (runs, 6, 6)).copy()
    out = []
    for k in range(1, steps + 1):
        x, P = flt.ekf_predict(x, P, F, Q)
        z = meas.measure("radar", truth[:, k], SENSOR, rng, R_RADAR)
        x, P, *_ = flt.ekf_update(x, P, z, "radar", SENSOR, R_RADAR)
        out.append(flt.nees(truth[:, k], x, P))
    return np.array(out).T


def test_ekf_nees_consistent_cv():
    """EKF on a CV truth, 100 MC runs × 40 steps (seed 11): ANEES_k inside the 95 % χ²
    interval on ≥ 85 % of the steps (≈ 95 % expected) and the time-averaged ANEES inside it."""
    nr = run_ekf_mc(100, 40, seed=11)
    frac, mean, band, ok = _anees_check(nr, 6, 0.85)
    assert ok, (frac, mean, band)


@pytest.mark.slow
def test_ekf_nees_consistent_cv_heavy():
    nr = run_ekf_mc(500, 100, seed=12)
    frac, mean, band, ok = _anees_check(nr, 6, 0.88)
    assert ok, (frac, mean, band)


def test_ekf_nees_detects_inconsistency():
    """The same check must fail for a filter with a 10× too small measurement covariance."""
    rng = np.random.default_rng(11)
    F, Q, truth = _cv_truth(rng, 100, 30)
    P0 = np.diag([100.0**2, 20.0**2] * 3)
    x = truth[:, 0] + rng.multivariate_normal(np.zeros(6), P0, size=100)
    P = np.broadcast_to(P0, (100, 6, 6)).copy()
    out = []
    for k in range(1, 31):
        x, P = flt.ekf_predict(x, P, F, Q)
        z = meas.measure("radar", truth[:, k], SENSOR, rng, R_RADAR)
        x, P, *_ = flt.ekf_update(x, P, z, "radar", SENSOR, R_RADAR / 10)
        out.append(flt.nees(truth[:, k], x, P))
    assert not _anees_check(np.array(out).T, 6, 0.85)[3]


def test_imm_nees_cv_truth():
    """IMM (default CV/CA/CT± set) on the CV truth of the EKF test, 100 MC runs × 30 steps
    (seed 13), position NEES: time-averaged ANEES inside the 95 % χ²(300)/100 interval and
    ANEES_k inside it on ≥ 70 % of the steps.  The maneuver models make the IMM slightly
    conservative on a pure CV truth (ANEES ≈ 2.7 for 3 dof with the default p_switch = 0.01)."""
    rng = np.random.default_rng(13)
    _, _, truth6 = _cv_truth(rng, 100, 30)
    truth = np.zeros(truth6.shape[:2] + (9,))
    truth[..., [0, 1, 3, 4, 6, 7]] = truth6
    P0 = np.diag([100.0**2, 20.0**2, 1.0] * 3)
    x = truth[:, 0] + rng.multivariate_normal(np.zeros(9), P0, size=100)
    imm = flt.IMM.init(x, np.broadcast_to(P0, (100, 9, 9)))
    p = motion.pos_index(9)
    out = []
    for k in range(1, 31):
        imm.predict()
        imm.update(meas.measure("radar", truth[:, k], SENSOR, rng, R_RADAR), "radar", np.broadcast_to(SENSOR, (100, 3)), R_RADAR)
        xe, Pe = imm.estimate()
        out.append(flt.nees(truth[:, k][:, p], xe[:, p], Pe[:, p][:, :, p]))
    frac, mean, band, ok = _anees_check(np.array(out).T, 3, 0.7)
    assert ok, (frac, mean, band)


def run_imm_mc(runs, steps, seed):
    """Maneuvering truth drawn from the IMM's own Markov-switching model set (CV/CA/CT±)."""
    rng = np.random.default_rng(seed)
    Fm, Qm = flt.default_models()
    Pi = flt.transition_matrix(4)
    x0 = np.zeros(9)
    x0[[0, 1, 3, 4, 6]] = [15_000.0, -200.0, 8_000.0, 50.0, 3_000.0]
    truth = np.empty((runs, steps + 1, 9))
    truth[:, 0] = x0
    mode = np.zeros(runs, dtype=int)
    for k in range(1, steps + 1):
        u = rng.random(runs)
        mode = (Pi[mode].cumsum(1) < u[:, None]).sum(1)
        noise = np.stack([rng.multivariate_normal(np.zeros(9), Qm[m], method="eigh") for m in mode])
        truth[:, k] = np.einsum("rij,rj->ri", Fm[mode], truth[:, k - 1]) + noise
    P0 = np.diag([100.0**2, 20.0**2, 1.0] * 3)
    x = truth[:, 0] + rng.multivariate_normal(np.zeros(9), P0, size=runs)
    imm = flt.IMM.init(x, np.broadcast_to(P0, (runs, 9, 9)), Fm, Qm, Pi)
    out = []
    for k in range(1, steps + 1):
        imm.predict()
        z = meas.measure("radar", truth[:, k], SENSOR, rng, R_RADAR)
        imm.update(z, "radar", np.broadcast_to(SENSOR, (runs, 3)), R_RADAR)
        xe, Pe = imm.estimate()
        p = motion.pos_index(9)
        out.append(flt.nees(truth[:, k][:, p], xe[:, p], Pe[:, p][:, :, p]))
    return np.array(out).T


def test_imm_nees_maneuvering():
    """IMM on Markov-switching maneuvering truths, 100 MC runs × 30 steps (seed 5), position
    NEES (3 dof).  The IMM's Gaussian-mixture approximation is not exactly consistent, so the
    stated tolerance is looser: ANEES_k inside the 95 % interval on ≥ 70 % of the steps and
    the grand mean inside [0.8, 1.25] × 3."""
    nr = run_imm_mc(100, 30, seed=5)
    frac, mean, band, _ = _anees_check(nr, 3, 0.7)
    assert frac >= 0.7 and 0.8 * 3 <= nr.mean() <= 1.25 * 3, (frac, mean, band)


@pytest.mark.slow
def test_imm_nees_maneuvering_heavy():
    nr = run_imm_mc(400, 60, seed=6)
    frac, mean, band, _ = _anees_check(nr, 3, 0.7)
    assert frac >= 0.7 and 0.8 * 3 <= nr.mean() <= 1.25 * 3, (frac, mean, band)


# ------------------------------------------------------------------ FilterPy
filterpy = pytest.importorskip("filterpy")


def _residual(a, b):
    y = a - b
    y[1] = meas.wrap_angle(y[1])
    return y


def test_ekf_matches_filterpy():
    """Same data through our EKF and filterpy.kalman.ExtendedKalmanFilter: x and P agree to
    1e-8 (relative, with an absolute floor of 1e-8 × the largest entry)."""
    from filterpy.kalman import ExtendedKalmanFilter

    rng = np.random.default_rng(21)
    F, Q, truth = _cv_truth(rng, None, 40)
    P0 = np.diag([100.0**2, 20.0**2] * 3)
    x0 = truth[0] + rng.multivariate_normal(np.zeros(6), P0)
    ek = ExtendedKalmanFilter(dim_x=6, dim_z=3)
    ek.x, ek.P, ek.F, ek.Q, ek.R = x0.copy(), P0.copy(), F, Q, R_RADAR
    x, P = x0.copy(), P0.copy()
    for k in range(1, 41):
        z = meas.measure("radar", truth[k], SENSOR, rng, R_RADAR)
        ek.predict()
        ek.update(z, lambda v: meas.jacobian("radar", v, SENSOR), lambda v: meas.h("radar", v, SENSOR),
                  residual=_residual)
        x, P = flt.ekf_predict(x, P, F, Q)
        x, P, *_ = flt.ekf_update(x, P, z, "radar", SENSOR, R_RADAR)
        np.testing.assert_allclose(x, ek.x, rtol=1e-8, atol=1e-8 * np.abs(ek.x).max())
        np.testing.assert_allclose(P, ek.P, rtol=1e-8, atol=1e-8 * np.abs(ek.P).max())


def test_imm_matches_filterpy():
    """Same data through our IMM (4 models, 9-D) and filterpy.kalman.IMMEstimator with EKF
    members: combined x, P and mode probabilities agree to 1e-8."""
    from filterpy.kalman import ExtendedKalmanFilter, IMMEstimator

    class RadarEKF(ExtendedKalmanFilter):
        def update(self, z):  # IMMEstimator calls update(z)
            super().update(z, lambda v: meas.jacobian("radar", v, SENSOR), lambda v: meas.h("radar", v, SENSOR),
                           residual=_residual)

    Fm, Qm = flt.default_models()
    Pi = flt.transition_matrix(4)
    from airsurv_opt.estimation import trajectories

    tr = trajectories.generate("benchmark-like-1")[:60]
    rng = np.random.default_rng(4)
    P0 = np.diag([100.0**2, 20.0**2, 5.0**2] * 3)
    x0 = tr[0] + rng.multivariate_normal(np.zeros(9), P0)
    fs = []
    for m in range(4):
        f = RadarEKF(dim_x=9, dim_z=3)
        f.x, f.P, f.F, f.Q, f.R = x0.copy(), P0.copy(), Fm[m], Qm[m], R_RADAR
        f.B = 0.0
        fs.append(f)
    ref = IMMEstimator(fs, np.full(4, 0.25), Pi)
    imm = flt.IMM.init(x0[None], P0[None], Fm, Qm, Pi)
    for k in range(1, 60):
        z = meas.measure("radar", tr[k], SENSOR, rng, R_RADAR)
        ref.predict(0)
        ref.update(z)
        imm.predict()
        imm.update(z[None], "radar", SENSOR[None], R_RADAR)
        xe, Pe = imm.estimate()
        np.testing.assert_allclose(imm.mu[0], ref.mu, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(xe[0], ref.x, rtol=1e-8, atol=1e-8 * np.abs(ref.x).max())
        np.testing.assert_allclose(Pe[0], ref.P, rtol=1e-8, atol=1e-8 * np.abs(ref.P).max())
