"""IPDA/PDA in clutter, IMM-IPDA, M-of-N track logic and track-loss criterion, track-to-track fusion."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import association as asc
from airsurv_opt.estimation import filters as flt
from airsurv_opt.estimation import fusion, motion, track_logic, trajectories
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation.track_logic import TrackLogic, TrackState

SENSOR = np.array([0.0, 0.0, 1000.0])
R = meas.noise_cov("radar", sigma_angle=0.01)  # the thresholds below are set for 10 mrad (the ECM default is 20)


def _local_clutter(rng, zc, density, half=(3000.0, 0.15, 0.15)):
    """Poisson clutter of ``density`` (per m·rad²) in a box of measurement space around ``zc``."""
    half = np.asarray(half)
    vol = np.prod(2 * half)
    m = rng.poisson(density * vol)
    return zc + rng.uniform(-1, 1, (m, 3)) * half


def test_pda_reduces_to_ekf_without_clutter_and_skips_without_detection():
    rng = np.random.default_rng(0)
    x = np.array([20_000.0, -100, 5_000, 50, 3_000, 0])
    P = np.diag([200.0**2, 30.0**2] * 3)
    z = meas.measure("radar", x, SENSOR, rng, R)
    xe, Pe, *_ = flt.ekf_update(x, P, z, "radar", SENSOR, R)
    res = asc.ipda_update(x, P, z, "radar", SENSOR, R, pd=1.0, density=1e-30)
    np.testing.assert_allclose(res.x[0], xe, rtol=1e-9)
    # β0 = (1 − P_G)/(1 − P_G + N/λ) → 0 and the spread term vanishes → EKF covariance
    np.testing.assert_allclose(res.P[0], Pe, rtol=1e-6)
    res0 = asc.ipda_update(x, P, z, "radar", SENSOR, R, pd=0.0, density=1e-6, existence=0.7)
    np.testing.assert_array_equal(res0.x[0], x)
    assert res0.existence == pytest.approx(0.7) and res0.beta[0, 0] == 1.0
    with pytest.raises(ParameterError, match="pd"):
        asc.ipda_update(x, P, z, "radar", SENSOR, R, pd=1.5, density=1e-6)


def _pda_mc(runs, steps, density, seed):
    rng = np.random.default_rng(seed)
    F, Q = motion.cv(1.0, 1.0, 6)
    x0 = np.array([20_000.0, -150.0, 5_000.0, 100.0, 3_000.0, 0.0])
    P0 = np.diag([100.0**2, 20.0**2] * 3)
    err, lost, ex_end = [], 0, []
    for _ in range(runs):
        xt = x0.copy()
        x, P = x0 + rng.multivariate_normal(np.zeros(6), P0), P0.copy()
        ex = 0.9
        mon = track_logic.LossMonitor()
        e_run = []
        for _k in range(steps):
            xt = motion.propagate_linear(xt, F, Q, rng)
            x, P = flt.ekf_predict(x, P, F, Q)
            zt = meas.measure("radar", xt, SENSOR, rng, R)
            Z = _local_clutter(rng, meas.h("radar", x, SENSOR), density)
            if rng.random() < 0.9:  # Pd = 0.9
                Z = np.vstack([Z, zt])
            pd = 0.9 * meas.in_fov(x[[0, 2, 4]], SENSOR, np.arctan2(x[2], x[0]))
            res = asc.ipda_update(x, P, Z, "radar", SENSOR, R, pd=float(pd), density=density,
                                  existence=asc.predict_existence(ex))
            x, P, ex = res.x[0], res.P[0], res.existence
            e_run.append(np.sum((x - xt)[[0, 2, 4]] ** 2))
            mon.update(xt[[0, 2, 4]], x[[0, 2, 4]], P[np.ix_([0, 2, 4], [0, 2, 4])])
        lost += mon.lost
        err.append(e_run)
        ex_end.append(ex)
    return np.sqrt(np.mean(err, axis=0)), lost, np.array(ex_end)


def test_ipda_tracks_in_clutter():
    """CV target, Pd = 0.9, clutter density 1e-4 per m·rad² (≈ 18 false alarms in the
    3 km × 0.3 rad × 0.3 rad box around the prediction), 30 runs × 40 scans, seed 2: no track
    lost, position RMSE at the end below 150 m (clutter-free EKF ≈ 90 m here), existence
    probability of the true target above 0.95 at the end of most runs (median) and above 0.5
    in every run (a single miss drops it to ≈ 0.84 with P_SURVIVE = 0.98)."""
    rmse, lost, ex = _pda_mc(30, 40, 1e-4, seed=2)
    assert lost == 0
    assert rmse[-10:].max() < 150.0, rmse[-10:]
    assert np.median(ex) > 0.95 and ex.min() > 0.5


def test_ipda_existence_falls_on_clutter_only():
    rng = np.random.default_rng(5)
    x = np.array([20_000.0, -100, 5_000, 50, 3_000, 0])
    P = np.diag([100.0**2, 20.0**2] * 3)
    ex = 0.9
    F, Q = motion.cv(1.0, 1.0, 6)
    for _ in range(15):
        x, P = flt.ekf_predict(x, P, F, Q)
        Z = _local_clutter(rng, meas.h("radar", x, SENSOR), 1e-4)
        res = asc.ipda_update(x, P, Z, "radar", SENSOR, R, pd=0.9, density=1e-4, existence=asc.predict_existence(ex))
        x, P, ex = res.x[0], res.P[0], res.existence
    assert ex < 0.05


def test_imm_ipda_on_maneuvering_target():
    """IMM (CV/CA/CT±) with IPDA in clutter on the recorded maneuvering trajectory
    'benchmark-like-1' (3 g and 4 g turns), 10 runs, seed 9, sensor ≈ 33 km away (10 mrad
    angle noise ≈ 330 m cross-range): no track lost (criterion of ``track_logic``), RMSE < 350 m."""
    tr = trajectories.generate("benchmark-like-1")
    rng = np.random.default_rng(9)
    density = 1e-4
    runs = 10
    P0 = np.diag([100.0**2, 20.0**2, 5.0**2] * 3)
    sensor = np.array([30_000.0, 60_000.0, 500.0])
    sq, lost = [], 0
    for _ in range(runs):
        imm = flt.IMM.init(tr[0] + rng.multivariate_normal(np.zeros(9), P0), P0[None])
        ex, mon, e = 0.9, track_logic.LossMonitor(), []
        for k in range(1, len(tr)):
            imm.predict()
            zc = meas.h("radar", np.einsum("m,mn->n", imm.cbar[0], imm.x[0]), sensor)
            Z = _local_clutter(rng, zc, density)
            if rng.random() < 0.9:
                Z = np.vstack([Z, meas.measure("radar", tr[k], sensor, rng, R)])
            res = asc.imm_ipda_step(imm, 0, Z, "radar", sensor, R, pd=0.9, density=density, existence=ex)
            asc.imm_finish_scan(imm)
            ex = res.existence
            xe, Pe = imm.estimate()
            p = [0, 3, 6]
            e.append(np.sum((xe[0, p] - tr[k, p]) ** 2))
            mon.update(tr[k, p], xe[0, p], Pe[0][np.ix_(p, p)])
        lost += mon.lost
        sq.append(e)
    rmse = np.sqrt(np.mean(sq))
    assert lost == 0 and rmse < 350.0, (lost, rmse)


# ------------------------------------------------------------------ M-of-N
def test_m_of_n_confirmation_and_deletion():
    t = TrackLogic()
    for obs, assoc in [(True, True), (False, False), (True, False), (True, True)]:
        t.record(obs, assoc)
    assert t.state is TrackState.TENTATIVE  # 2 of 3 observable scans
    t.record(True, True)
    assert t.state is TrackState.CONFIRMED  # 3 of 4
    for _ in range(4):
        t.record(True, False)
    assert t.state is TrackState.CONFIRMED  # 4 misses: still one hit among the last 5
    for _ in range(10):
        t.record(False, False)  # passive / out of FOV scans do not count
    assert t.state is TrackState.CONFIRMED
    t.record(True, False)
    assert t.state is TrackState.DELETED  # 5 consecutive observable misses
    t2 = TrackLogic()
    t2.record(True, False)
    assert t2.state is TrackState.TENTATIVE
    t2.record(True, False)
    assert t2.state is TrackState.DELETED  # 3 of 4 no longer reachable
    with pytest.raises(ParameterError, match="m_confirm"):
        TrackLogic(m_confirm=5, n_confirm=4)


def test_pd_estimate_and_loss_monitor():
    t = TrackLogic()
    for a in [True] * 3 + [False] * 2 + [True] * 5:
        t.record(True, a)
    assert t.pd_estimate(0.5) == pytest.approx(0.8)
    t3 = TrackLogic()
    t3.record(True, True)
    assert t3.pd_estimate(0.5) == pytest.approx(0.1 * 1.0 + 0.9 * 0.5)
    mon = track_logic.LossMonitor()
    P = np.eye(3) * 100.0**2
    assert not mon.update(np.zeros(3), np.array([300.0, 0, 0]), P)  # d² = 9
    for _ in range(2):
        assert not mon.update(np.zeros(3), np.array([500.0, 0, 0]), P)  # d² = 25 > 21.1
    assert mon.update(np.zeros(3), np.array([500.0, 0, 0]), P)  # third consecutive → lost
    assert track_logic.LossMonitor().update(np.zeros(3), np.zeros(3), P, deleted=True)


def test_two_point_init_consistent():
    """NEES of the two-point initial position/velocity over 2000 draws (seed 1) ≈ 6 (±5 %)."""
    rng = np.random.default_rng(1)
    xt = np.array([20_000.0, -150.0, 5_000.0, 100.0, 3_000.0, 0.0])
    F, _ = motion.cv(1.0, 0.0, 6)
    x2 = F @ xt
    ne = []
    for _ in range(2000):
        z1 = meas.measure("radar", xt, SENSOR, rng, R)
        z2 = meas.measure("radar", x2, SENSOR, rng, R)
        x, P = track_logic.two_point_init(z1, z2, SENSOR, SENSOR, R, 1.0, n=6)
        ne.append(flt.nees(x2, x, P))
    assert np.mean(ne) == pytest.approx(6.0, rel=0.05)


# ------------------------------------------------------------------ fusion
def test_fusion():
    x1, P1 = np.array([0.0, 0.0]), np.diag([1.0, 4.0])
    x2, P2 = np.array([1.0, 1.0]), np.diag([4.0, 1.0])
    x, P = fusion.fuse_information([x1, x2], [P1, P2])
    np.testing.assert_allclose(P, np.diag([0.8, 0.8]))
    np.testing.assert_allclose(x, [0.2, 0.8])
    _, Pc = fusion.covariance_intersection([x1, x2], [P1, P2])
    assert np.trace(Pc) <= min(np.trace(P1), np.trace(P2)) + 1e-9
    assert np.all(np.linalg.eigvalsh(Pc - P) >= -1e-9)  # CI is never more optimistic than independence
    # correlated errors (common component): CI stays consistent, the information sum does not
    rng = np.random.default_rng(0)
    common = rng.normal(0, 1.0, (800, 2))
    e1 = common + rng.normal(0, 0.3, (800, 2))
    e2 = common + rng.normal(0, 0.3, (800, 2))
    Pt = np.eye(2) * (1 + 0.09)
    ne_ci, ne_inf = [], []
    for a, b in zip(e1, e2):
        xa, Pa = fusion.fuse([a, b], [Pt, Pt], "ci")
        xb, Pb = fusion.fuse([a, b], [Pt, Pt], "information")
        ne_ci.append(flt.nees(np.zeros(2), xa, Pa))
        ne_inf.append(flt.nees(np.zeros(2), xb, Pb))
    assert np.mean(ne_ci) <= 2.0 * 1.05
    assert np.mean(ne_inf) > 3.0
    x3, _ = fusion.covariance_intersection([x1, x2, x1], [P1, P2, P1])
    assert np.all(np.isfinite(x3))
    with pytest.raises(ParameterError, match="method"):
        fusion.fuse([x1], [P1], "mean")


# ------------------------------------------------------------------ track manager
def test_track_manager_initiates_confirms_and_deletes():
    """Maneuvering target + 10 false alarms per scan over the FOV (seed 0): a confirmed track
    on the target within 12 scans, no confirmed false track, position error < 1 km (≈ 3σ of the
    10 mrad angle noise at 35 km) while the
    target is seen; passive scans do not delete it; after the target vanishes the track is
    deleted after 5 observable scans."""
    from airsurv_opt.estimation import track_manager

    rng = np.random.default_rng(0)
    tr = trajectories.generate("benchmark-like-1")
    sensor, heading = np.array([30_000.0, 60_000.0, 500.0]), -np.pi / 2
    m = track_manager.TrackManager(R=R)
    first = None
    p = [0, 3, 6]
    for k in range(120):
        active = not (60 <= k < 63)  # three passive scans
        Z = meas.false_alarms(rng, heading)
        if rng.random() < 0.9:
            Z = np.vstack([Z, meas.measure("radar", tr[k], sensor, rng, R)])
        m.step(Z, sensor, heading, active=active)
        conf = m.confirmed()
        assert len(conf) <= 1
        if conf and first is None:
            first = k
        if first is not None and k > first + 5:
            assert len(conf) == 1
            assert np.linalg.norm(conf[0].estimate()[0][p] - tr[k, p]) < 1000.0
    assert first is not None and first <= 12
    tid = m.confirmed()[0].id
    for _ in range(5):
        m.step(meas.false_alarms(rng, heading), sensor, heading)
    assert tid in m.deleted and not m.confirmed()


def test_ipda_mse_not_below_irf_pcrlb_in_clutter():
    """In clutter (Pd = 0.8, 1e-2 false alarms per m·rad² ≈ 5 per scan in the box around the
    prediction) the IPDA's MSE (60 runs × 20 scans, seed 4) is not below the IRF-scaled PCRLB
    (4.16)–(4.18) by more than 3 Monte Carlo standard errors at any scan."""
    from airsurv_opt.estimation import pcrlb

    rng = np.random.default_rng(4)
    runs, steps, pd, dens = 60, 20, 0.8, 1e-2
    F, Q = motion.cv(1.0, 1.0, 6)
    xm = np.array([20_000.0, -150.0, 5_000.0, 100.0, 3_000.0, 0.0])
    P0 = np.diag([100.0**2, 20.0**2] * 3)
    truth = [xm + rng.multivariate_normal(np.zeros(6), P0, size=runs)]
    for _ in range(steps):
        truth.append(motion.propagate_linear(truth[-1], F, Q, rng))
    truth = np.stack(truth, 1)
    e2 = np.zeros((runs, steps))
    for r in range(runs):
        x, P = xm.copy(), P0.copy()
        for k in range(1, steps + 1):
            x, P = flt.ekf_predict(x, P, F, Q)
            Z = _local_clutter(rng, meas.h("radar", x, SENSOR), dens)
            if rng.random() < pd:
                Z = np.vstack([Z, meas.measure("radar", truth[r, k], SENSOR, rng, R)])
            res = asc.ipda_update(x, P, Z, "radar", SENSOR, R, pd=pd, density=dens)
            x, P = res.x[0], res.P[0]
            e2[r, k - 1] = np.sum((x - truth[r, k]) ** 2)
    J, bound = np.linalg.inv(P0), []
    for k in range(1, steps + 1):
        Jz = pcrlb.measurement_information("radar", truth[:, k], SENSOR[None], R, pd=pd, clutter_density=dens).mean(0)
        J = pcrlb.pcrlb_step(J, F, Q, Jz)
        bound.append(np.trace(np.linalg.inv(J)))
    mse, se = e2.mean(0), e2.std(0, ddof=1) / np.sqrt(runs)
    assert np.all(mse >= np.array(bound) - 3 * se)


def test_pd_frames_counts_passive_frames_as_misses_and_skips_jammed():
    """§4.4.1 M_c/N_c over the last N_c *frames*: passive scans (not observable) are misses; frames the
    radar estimated as jammed are left out (the un-jammed P_d that (4.34)-(4.35) reduce)."""
    t = TrackLogic(state=TrackState.CONFIRMED)
    for _ in range(10):
        t.record(True, True)
    assert t.pd_frames(0.5) == pytest.approx(1.0) and t.pd_estimate(0.5) == pytest.approx(1.0)
    for _ in range(4):
        t.record(False, False)  # passive scans
    assert t.pd_frames(0.5) == pytest.approx(0.6)  # 6 of the last 10 frames associated
    assert t.pd_estimate(0.5) == pytest.approx(1.0)  # the M-of-N history ignores them (not observable)
    for _ in range(3):
        t.record(True, False, jammed=True)
    assert t.pd_frames(0.5) == pytest.approx(0.6)  # jammed (observable) frames do not count
    for _ in range(2):
        t.record(False, False, jammed=True)  # passive while jammed: still a miss (no passive runaway in jamming)
    assert t.pd_frames(0.5) == pytest.approx(0.4)
    t.state = TrackState.DELETED
    assert t.pd_frames(0.5) == 0.0


def test_beam_loss_monitor_flags_coasting_track_the_mahalanobis_test_misses():
    """A coasting track 2 km off with a covariance grown to 10 km: the Mahalanobis criterion (old
    behaviour) never flags it; the beam criterion (off ρ1 from every sensor, 3 steps) does."""
    sensors = np.array([[-6000.0, 4000.0, 500.0], [-6000.0, -4000.0, 500.0]])
    truth, est = np.array([1000.0, 0.0, 2000.0]), np.array([1000.0, 2000.0, 2000.0])
    P = np.eye(3) * 10_000.0**2
    old, new = track_logic.LossMonitor(), track_logic.BeamLossMonitor()
    assert not any(old.update(truth, est, P) for _ in range(5))
    assert [new.update(truth, est, sensors) for _ in range(3)] == [False, False, True]
    # a confident track 300 m off (a manoeuvre) is flagged by the old test but stays on the beam
    near = truth + np.array([0.0, 300.0, 0.0])
    old2, new2 = track_logic.LossMonitor(), track_logic.BeamLossMonitor()
    assert any(old2.update(truth, near, np.eye(3) * 30.0**2) for _ in range(3))
    assert not any(new2.update(truth, near, sensors) for _ in range(5))
    # off the beam from one sensor only: still illuminated by the other → not lost
    assert not track_logic.BeamLossMonitor().off_beam(truth, est, [sensors[0], [-30000.0, 1000.0, 2000.0]])
    assert track_logic.BeamLossMonitor().update(truth, truth, sensors, deleted=True)
