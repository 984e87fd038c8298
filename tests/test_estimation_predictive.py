"""Predictive P_d (§4.4.1), candidate evaluation, jammer (passive AOA) PCRLB, bench smoke test."""

from __future__ import annotations

import json

import numpy as np
import pytest

from airsurv_opt.estimation import detection as det
from airsurv_opt.estimation import kinematics as kin
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation import motion, pcrlb, predictive


def test_anti_jamming_window():
    modes = np.array([[False, True, True, True, True], [True, True, True, True, False]])
    aj = predictive.anti_jamming_available(modes, L=3)
    np.testing.assert_array_equal(aj[0], [False, True, True, True, False])
    np.testing.assert_array_equal(aj[1], [False, False, False, False, False])
    aj = predictive.anti_jamming_available(modes[1:], L=3, passive_now=True)
    np.testing.assert_array_equal(aj[0], [True, True, True, False, False])



def test_anti_jamming_window_remembers_the_last_L_steps():
    """§4.4.1: a passive scan raises the IRF P_d for the next L steps — also when it happened before step k.
    With L = 3, passive at k−1 covers k+1 and k+2; passive at k−2 covers k+1 only (the mission's true P_d
    uses the same window, ``EcmMission._true_pd``)."""
    act = np.array([[True, True, False]])  # pattern u_{k+1} = 1 of (4.30)
    # flags of steps k−2, k−1, k (oldest first)
    np.testing.assert_array_equal(predictive.anti_jamming_available(act, 3, (False, True, False))[0],
                                  [True, True, False])
    np.testing.assert_array_equal(predictive.anti_jamming_available(act, 3, (True, False, False))[0],
                                  [True, False, False])
    np.testing.assert_array_equal(predictive.anti_jamming_available(act, 3, (False, False, False))[0],
                                  [False, False, False])
    # a single bool is step k only (as before)
    np.testing.assert_array_equal(predictive.anti_jamming_available(act, 3, True)[0], [True, True, True])
    np.testing.assert_array_equal(predictive.anti_jamming_available(act, 3, (True,))[0], [True, True, True])


def test_mission_problem_carries_the_last_L_modes():
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.missions.ecm_tracking import EcmMission

    m = EcmMission(open_ecm("4.6.1", steps=5), seed=0)
    m.modes = [True, True, False, True]  # u_0 … u_3: passive at k−1 = 2
    prob = m.problem(3)
    assert tuple(prob.passive_now) == (False, True, False)
    aj = predictive.anti_jamming_available(np.array([[True, True, False]]), prob.L, prob.passive_now)
    np.testing.assert_array_equal(aj[0], [True, True, False])

def _corrupted_geometry(offset_deg):
    """UAV at the origin heading east, target 10 km east, jammer at 30 km seen offset_deg off the target LOS."""
    uav = np.zeros((1, 1, 2, 3))
    uav[..., 2] = 1000.0
    uav[..., 0] = [0.0, 150.0]
    head = np.zeros((1, 1, 2))
    tgt = np.array([[[10_000.0, 0.0, 1000.0], [10_150.0, 0.0, 1000.0]]])
    a = np.deg2rad(offset_deg)
    jam = np.array([[[30_000.0 * np.cos(a), 30_000.0 * np.sin(a), 1000.0]] * 2])
    return uav, head, tgt, jam


def test_predict_pd_matches_detection_model():
    uav, head, tgt, jam = _corrupted_geometry(4.0)
    modes = np.array([[False, True]])
    err = np.full((1, 1, 2), np.deg2rad(0.5))
    pd = predictive.predict_pd(uav, head, tgt, jam, modes, err, L=1)
    D = np.linalg.norm(tgt[0] - uav[0, 0], axis=-1)
    th = det.los_angle(tgt[0], uav[0, 0], jam[0])
    f2 = det.pd_model(D[0:1], th[0:1, None])[0]
    assert pd[0, 0, 0, 0] == pytest.approx(f2)  # step 1: nothing passive before it → (4.34)
    f3 = det.pd_model(D[1:2], th[1:2, None], np.deg2rad([[0.5]]), anti_jamming=True)[0]
    assert pd[0, 0, 0, 1] == pytest.approx(f3) and f3 > f2  # after the passive step → (4.35)
    # total corruption: no increase after passive mode
    uav, head, tgt, jam = _corrupted_geometry(1.0)
    pd = predictive.predict_pd(uav, head, tgt, jam, modes, err, L=1)
    np.testing.assert_allclose(pd, 0.02)
    # outside the FOV (target behind the array face): P_d = 0
    pd = predictive.predict_pd(uav, head + np.pi, tgt, jam, modes, err)
    np.testing.assert_array_equal(pd, 0.0)
    # track-logic P_d replaces the range law
    uav, head, tgt, jam = _corrupted_geometry(30.0)
    pd = predictive.predict_pd(uav, head, tgt, jam, modes, pd_track=np.array([0.7]))
    np.testing.assert_allclose(pd, 0.7)


def test_expected_pd_over_the_jammer_los_uncertainty():
    """Sigma points of θ: no spread → the plain law; a target 7° off a jammer whose LOS is uncertain by 2°
    is corrupted with some probability → P_d below f1; the mean of the three points' laws by hand."""
    uav, head, tgt, jam = _corrupted_geometry(7.0)
    modes = np.array([[True, True]])
    err = np.full((1, 1, 2), np.deg2rad(0.5))
    plain = predictive.predict_pd(uav, head, tgt, jam, modes, err)
    zero = predictive.predict_pd(uav, head, tgt, jam, modes, err, jammer_los_spread=np.zeros((1, 1, 2)))
    np.testing.assert_allclose(zero, plain)
    e = np.deg2rad(2.0)
    exp = predictive.predict_pd(uav, head, tgt, jam, modes, err, jammer_los_spread=np.full((1, 1, 2), e))
    D = np.linalg.norm(tgt[0] - uav[0, 0], axis=-1)
    th = det.los_angle(tgt[0], uav[0, 0], jam[0])
    by_hand = sum(w * det.pd_model(D, t[:, None]) for t, w in predictive.los_sigma_points(th, e))
    np.testing.assert_allclose(exp[0, 0, 0], by_hand)
    assert (exp < plain - 1e-3).all() and (plain == det.pd_range(D)).all()  # θ − e = 5° < ρ1: corrupted


def test_evaluate_matches_composition():
    rng = np.random.default_rng(2)
    C, S, H = 6, 2, 3
    F, G = motion.cv(1.0, 1.0, 6)
    x0 = np.array([[0.0, 150, 0, 0, 2000, 0]])
    xp = np.stack([x0 @ np.linalg.matrix_power(F, h + 1).T for h in range(H)], 1)
    jam = motion.racetrack(np.arange(1, H + 1.0), [26000.0, -3000.0, 3050.0])[None][..., [0, 3, 6]]
    J0 = np.linalg.inv(np.diag([100.0**2, 20.0**2] * 3))[None]
    p0 = np.array([[-6000.0, 4000, 500], [-6000, -4000, 500]])
    bank = rng.uniform(-kin.MAX_BANK, kin.MAX_BANK, (C, S, H))
    fpa = rng.uniform(-kin.MAX_FPA, kin.MAX_FPA, (C, S, H))
    modes = pcrlb.mode_sequences(H)[np.arange(C) % 2]
    obj, traces, pd = predictive.evaluate(J0, F, G, xp, jam, p0, np.zeros(S), bank, fpa, modes, decay=[1, 0.9, 0.8])
    pos, _ = kin.propagate(p0, np.zeros(S), bank, fpa)
    ref = pcrlb.predictive_pcrlb(J0, F, G, xp, pos, modes, pd=pd, clutter_density=meas.CLUTTER_DENSITY)
    np.testing.assert_allclose(traces, ref)
    np.testing.assert_allclose(obj, pcrlb.rhc_objective(ref, modes, [1, 0.9, 0.8]))
    assert pd.shape == (C, S, 1, H) and np.all((pd >= 0) & (pd <= 0.9))


def test_jammer_passive_pcrlb():
    """Jammers: AOA information in passive steps only; the AOA FIM has rank 2 per UAV
    (no range), so two UAVs are needed for full position information."""
    F, G = motion.ca(1.0, 0.1)
    jam = motion.racetrack(np.arange(0, 4.0), [26000.0, -3000.0, 3050.0])
    J0 = np.linalg.inv(np.diag([500.0**2, 20.0**2, 2.0**2] * 3))[None]
    pos = np.zeros((2, 2, 3, 3))
    pos[:, 0, :, 1], pos[:, 1, :, 1] = 4000.0, -4000.0
    pos[..., 2] = 500.0
    passive = np.array([[True] * 3, [False] * 3])
    tr = pcrlb.predictive_pcrlb(J0, F, G, jam[None, 1:], pos, passive, "aoa")
    assert np.all(tr[0] < tr[1])
    Ip = pcrlb.position_information("aoa", jam[1, [0, 3, 6]], pos[0, 0, 0], meas.noise_cov("aoa"))
    assert np.linalg.matrix_rank(Ip, tol=1e-6 * np.abs(Ip).max()) == 2


def test_bench_smoke(tmp_path):
    """The benchmark runs and writes its tables (speed is measured there, never asserted here)."""
    from airsurv_opt.benchmarks.estimation import run_estimation_benchmark

    res = run_estimation_benchmark(out_dir=tmp_path, repeats=2)
    data = json.loads((tmp_path / "estimation.json").read_text())
    assert len(data["rows"]) == 2 and "machine" in data
    assert (tmp_path / "estimation.md").read_text().startswith("# Estimation benchmark")
    assert all(np.isfinite(r["median_ms"]) for r in res["rows"])


def test_evaluate_passes_epsilon_and_per_uav_track_pd():
    """``evaluate`` passes the scenario's ε and the (S, Q) M_c/N_c estimates to ``predict_pd``, so the
    predicted P_d is the simulation's."""
    rng = np.random.default_rng(4)
    C, S, H = 4, 2, 3
    F, G = motion.cv(1.0, 1.0, 6)
    x0 = np.array([[0.0, 150, 0, 0, 2000, 0]])
    xp = np.stack([x0 @ np.linalg.matrix_power(F, h + 1).T for h in range(H)], 1)
    jam = np.full((1, H, 3), 1e6)
    J0 = np.linalg.inv(np.diag([100.0**2, 20.0**2] * 3))[None]
    p0 = np.array([[-6000.0, 4000, 500], [-6000, -4000, 500]])
    bank = rng.uniform(-kin.MAX_BANK, kin.MAX_BANK, (C, S, H))
    fpa = np.zeros((C, S, H))
    modes = np.ones((C, H), dtype=bool)
    args = (J0, F, G, xp, jam, p0, np.zeros(S), bank, fpa, modes)
    _, _, pd_a = predictive.evaluate(*args)
    _, _, pd_b = predictive.evaluate(*args, epsilon=3.3e-5)
    pos, _ = kin.propagate(p0, np.zeros(S), bank, fpa)
    D = np.linalg.norm(xp[None, None, :, :, [0, 2, 4]] - pos[:, :, None], axis=-1)
    np.testing.assert_allclose(pd_b, np.clip(1 - 3.3e-5 * D, 0.1, 0.9))
    assert not np.allclose(pd_a, pd_b)
    _, _, pd_c = predictive.evaluate(*args, pd_track=np.array([[0.3], [0.7]]))  # (S, Q)
    np.testing.assert_allclose(pd_c[:, 0], 0.3)
    np.testing.assert_allclose(pd_c[:, 1], 0.7)
