"""bench ecm-sensitivity: overrides reach the mission, the report's shares and orderings, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest

from airsurv_opt.benchmarks import ecm_sensitivity as es
from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import detection, measurement, track_logic
from airsurv_opt.evaluation.ecm import evaluate, mode_patterns
from airsurv_opt.instances.library import open_ecm
from airsurv_opt.missions.ecm_tracking import EcmMission, run_mission


def _const_decision(prob, rng):
    from airsurv_opt.evaluation.ecm import Decision
    from airsurv_opt.result import Status, StepResult

    modes = mode_patterns(prob.H)[1]
    dec = Decision(bank=np.zeros((prob.S, prob.H)), fpa=np.zeros((prob.S, prob.H)), mode=modes)
    obj = float(evaluate(prob, dec.bank[None], dec.fpa[None], dec.mode[None])[0])
    return StepResult(status=Status.FEASIBLE, decision=dec, objective=obj, time_s=0.0, sense="min")


def test_defaults_are_the_module_constants():
    m = EcmMission(open_ecm("4.6.1", 3), 0)
    assert np.array_equal(m.R, measurement.noise_cov("radar")) and np.array_equal(m.Ra, measurement.noise_cov("aoa"))
    assert m.loss[0].range_gate == 1500.0 and m.loss[0].steps == track_logic.LOSS_STEPS
    assert m.tracks[0][0]["logic"].n_keep == track_logic.N_KEEP and m.snr_pfa is None
    prob = m.problem(1)
    assert prob.snr_pfa is None and np.array_equal(prob.radar_cov(), measurement.noise_cov("radar"))


def test_overrides_change_the_data_the_mission_uses():
    sc = open_ecm("4.6.1", 3).with_(sigma_range_m=100.0, sigma_angle_mrad=40.0, sigma_aoa_mrad=3.0,
                                     snr_noise_pfa=1e-6, delete_misses=8, loss_range_gate_m=3000.0, loss_steps=5,
                                     decay=es.decay(0.9))
    m = EcmMission(sc, 0)
    assert np.allclose(np.diag(m.R), [100.0**2, 0.04**2, 0.04**2]) and np.allclose(np.diag(m.Ra), [0.003**2] * 2)
    assert (m.loss[0].range_gate, m.loss[0].steps, m.tracks[1][0]["logic"].n_keep) == (3000.0, 5, 8)
    prob = m.problem(1)
    assert np.array_equal(prob.radar_cov(), m.R) and prob.snr_pfa == 1e-6
    assert np.allclose(prob.decay, [1.0, 0.9, 0.81])
    # the angle noise reaches the measurements: same seed and decisions, other errors
    base = run_mission(open_ecm("4.6.1", 4), _const_decision, seed=1)
    noisy = run_mission(open_ecm("4.6.1", 4).with_(sigma_angle_mrad=40.0), _const_decision, seed=1)
    assert base.sse_nc != noisy.sse_nc


def test_snr_law_scales_the_rhc_information():
    m = EcmMission(open_ecm("4.6.1", 3), 0)
    prob = m.problem(1)
    bank = np.zeros((1, prob.S, prob.H))
    modes = mode_patterns(prob.H)[1][None]
    fixed = evaluate(prob, bank, bank, modes)[0]
    from dataclasses import replace

    snr = evaluate(replace(prob, snr_pfa=1e-6), bank, bank, modes)[0]
    assert snr != fixed
    s = detection.noise_variance_scale(np.array([0.02, 0.1, 0.5, 0.9]), 1e-6)
    assert s[2] == pytest.approx(1.0) and np.all(np.diff(s) < 0)
    with pytest.raises(ParameterError, match="^pfa: must be in"):
        detection.snr_swerling1(0.5, 1.5)


def test_trajectory_variants_scale_the_manoeuvres():
    half, straight = es.scaled_targets("4.6.2", 0.5), es.scaled_targets("4.6.2", 0.0)
    ref = open_ecm("4.6.2").instance.targets
    assert half[0]["segments"][1]["load_factor_g"] == pytest.approx(ref[0].segments[1].load_factor_g / 2)
    assert all(s["kind"] == "cv" for t in straight for s in t["segments"])
    sc = open_ecm("4.6.2", 105).with_(targets=straight)
    v = sc.target_truth[0, :, [1, 4]]
    assert np.allclose(v[:, 0], v[:, -1])  # straight: the velocity never changes


def _row(setting, method, passive, steps=10, sse_c=0.0, n_c=0, sse_nc=100.0, n_nc=10, lost=False):
    return {"setting": setting, "method": method, "passive": passive, "steps": steps, "sse_c": [sse_c],
            "n_c": [n_c], "sse_nc": [sse_nc], "n_nc": [n_nc], "lost": [lost], "lost_step": [-1],
            "decision_ms_mean": 1.0, "decision_ms_max": 1.0, "decision_ms_p95": 1.0, "error_steps": 0}


def test_report_shares_and_orderings_from_rows():
    rows = [_row("x", "jppaps-ga", 0), _row("x", "jppaps-ga", 3), _row("x", "jppaps-ga", 6, steps=30),
            _row("x", "ppa1p1", 5, sse_c=400.0, n_c=4, sse_nc=900.0), _row("x", "ppa1p1", 5, sse_c=400.0, n_c=4,
                                                                         sse_nc=900.0, lost=True)]
    s = es.summarize(rows)["x"]["methods"]
    assert s["jppaps-ga"]["passive_pct"] == pytest.approx(100 * 9 / 50)  # Σ passive / Σ steps, not a mean of shares
    assert s["jppaps-ga"]["runs_never_passive"] == 1 and s["jppaps-ga"]["runs"] == 3
    assert s["ppa1p1"]["passive_pct"] == pytest.approx(50.0)
    assert s["ppa1p1"]["targets"][0]["rmse_corrupted_m"] == pytest.approx(10.0)  # sqrt(800 / 8)
    assert s["ppa1p1"]["targets"][0]["track_loss_pct"] == pytest.approx(50.0)
    assert s["jppaps-ga"]["targets"][0]["rmse_corrupted_m"] is None
    orders = {(o["target"], o["kind"]): o["order"] for o in es.summarize(rows)["x"]["orders"]}
    assert orders[(1, "nc")] == "jppaps-ga < ppa1p1" and orders[(1, "c")] == "ppa1p1"


def test_tie_gamma():
    # A = (1, 1, 0), P = (0, 1.1, 1): passive wins while γ² + 0.1 γ − 1 ≤ 0, γ* = 0.95125
    assert es.tie_gamma([1.0, 1.0, 0.0], [0.0, 1.1, 1.0]) == pytest.approx(0.95125, abs=1e-3)
    assert es.tie_gamma([1.0, 1.0, 0.0], [0.0, 0.5, 0.5]) == 1.0


@pytest.mark.parametrize("kwargs, message", [
    ({"runs": 0}, "^runs: must be an integer >= 1, got 0$"),
    ({"only": ["4.6.1/nope"]}, "^settings: unknown setting '4.6.1/nope'"),
    ({"objective_every": 0}, "^objective_every: must be an integer >= 1, got 0$"),
])
def test_bad_parameters_are_one_line_errors(tmp_path, kwargs, message):
    with pytest.raises(ParameterError, match=message) as exc:
        es.run(tmp_path / "out", **kwargs)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "out").exists()


def test_bad_overrides_name_the_field():
    with pytest.raises(ParameterError, match="^overrides: .*sigma_angle_mrad") as exc:
        es.extra_setting("4.6.1", sigma_angle_mrad=-1.0)
    assert "\n" not in str(exc.value)
    with pytest.raises(ParameterError, match="^overrides: 'sigma_nope' is not an ECM instance field$"):
        es.check_overrides("4.6.1", {"sigma_nope": 1.0})
