"""§3.7 search-and-track instances and closed-loop mission: rules, importance factors, layout, seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from airsurv_opt.errors import InstanceError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.instances.library import open_instance
from airsurv_opt.missions import search_track as st
from airsurv_opt.missions.baselines_sat import PatternDecisionMaker
from airsurv_opt.missions.sat_run import run_mission
from airsurv_opt.result import Status


@pytest.fixture(scope="module")
def fixed():
    return open_instance("sat", "sat/fixed-target")


@pytest.fixture(scope="module")
def lawn_run(fixed):
    return run_mission(fixed, PatternDecisionMaker("lawnmower", fixed.grid, fixed.n_end), seed=3, record=True)


def test_instances_carry_thesis_values(fixed):
    assert fixed.n_uavs == 2 and fixed.groups == ((0, 1),)
    np.testing.assert_allclose(fixed.uav_start_m, [[-1500, 1200, 660], [-1500, -1200, 660]])
    assert (fixed.speed_m_s, fixed.max_bank_deg, fixed.max_fpa_deg) == (50, 30, 12)
    assert (fixed.h_min_m, fixed.h_max_m) == (500, 5000)
    assert (fixed.d_ss_min_m, fixed.d_centroid_min_m, fixed.b) == (200, 1000, (1, 1, 1, 1))
    assert fixed.grid == (7, 3, 2) and fixed.n_cubes == 42 and fixed.scans_per_step == 6 and fixed.n_end == 4
    assert fixed.target_offset_m == (-400, 200, 100) and fixed.start_threshold == 25
    np.testing.assert_allclose(fixed.psd_m2_s3, [0.1, 0.1, 0.01])
    r = open_instance("sat", "random-target")
    assert r.target_mode == "random" and r.track_steps_after_detection == 10
    for key in ("dt_s", "d_ss_max_m", "penalty_u", "delta_recovery_steps", "rho_ref_m", "w_search", "s2_pd"):
        assert "not stated; chosen" in fixed.chosen[key] or "chosen" in fixed.chosen[key]
    p = fixed.sat_params()
    assert p.scans_per_step == 6 and p.d_centroid_min_m == 1000 and p.s1.kind == "radar" and p.s2.kind == "aoa"


def test_bad_instance_file_names_the_field(tmp_path, fixed):
    data = fixed.model_dump()
    data["scans_per_step"] = 99
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(data))
    with pytest.raises(InstanceError, match="field 'scans_per_step'") as e:
        open_instance("sat", str(f))
    assert "\n" not in str(e.value)
    data = fixed.model_dump()
    data["space_est_size"] = [1000.0, 450.0, 300.0]  # not a multiple of the 150 m cube
    f.write_text(json.dumps(data))
    with pytest.raises(InstanceError, match="space_est_size"):
        open_instance("sat", str(f))
    with pytest.raises(InstanceError, match="unknown sat instance"):
        open_instance("sat", "sat/nope")


def test_cwna_process_noise_and_importance_functions():
    Q = st.cwna_q(2.0, [0.1, 0.1, 0.01])
    np.testing.assert_allclose(Q[:2, :2], 0.1 * np.array([[8 / 3, 2], [2, 2]]))
    np.testing.assert_allclose(Q[4:, 4:], 0.01 * np.array([[8 / 3, 2], [2, 2]]))
    n = np.array([0, 1, 1, 2, 4, 5])
    kl = np.array([0, 10, 3, 9, 8, 1])
    d = st.importance_delta(10, n, kl, n_end=4, tau=7.0)
    assert d[0] == 1.0 and d[1] == 0.0 and d[4] == 0.0 and d[5] == 0.0  # never / just scanned / done
    assert d[2] == pytest.approx(1 - np.exp(-1.0)) and 0 < d[3] < d[2]  # grows with k − k_τ (3.33)
    rho = st.importance_rho(np.array([np.eye(3) * 100.0, np.eye(3) * 1.0]), r_ref=25.0)
    np.testing.assert_allclose(rho, [min(1, np.sqrt(300) / 25), np.sqrt(3) / 25])
    P = np.diag([36.0, 4.0, 1.0])
    assert st.start_quantity(P, "eigenvalue") == pytest.approx(36.0)
    assert st.start_quantity(P, "sqrt_eigenvalue") == pytest.approx(6.0)


def test_start_and_end_rules(lawn_run, fixed):
    rec = lawn_run.record
    s = lawn_run.start_step
    assert s is not None and s > 0
    for r in rec[:s]:
        assert not r["scanning"] and r["start_q"] > fixed.start_threshold and r["scan_cubes"] == []
    assert rec[s]["start_q"] <= fixed.start_threshold and rec[s]["scanning"]
    assert rec[s]["scan_cubes"] == [] and len(rec[s + 1]["scan_cubes"][0]) == fixed.scans_per_step  # scans from k+1
    assert lawn_run.end == "end" and min(lawn_run.n_scans) >= fixed.n_end
    counts = np.zeros(fixed.n_cubes, int)
    for r in rec[:-1]:
        for c in r["scan_cubes"]:
            counts[c] += 1
    assert counts.min() < fixed.n_end  # the step before the end the rule had not fired
    # the lawnmower scans 42 cubes x 4 at M = 6: exactly 28 scanning steps
    assert lawn_run.steps - s == 28


def test_importance_factors_update_in_the_mission(fixed):
    m = st.SatMission(fixed, seed=0)
    dm = PatternDecisionMaker("spiral", fixed.grid, fixed.n_end)
    dec = None
    k = 0
    while not m.scanning:
        k += 1
        m.step(k, dec)
        dec = dm(m.problem()).decision
    np.testing.assert_allclose(m.delta, 1.0)  # nothing scanned yet
    k += 1
    m.step(k, dec)  # the first decision made while scanning carries scans
    assert m.prev.scans == (dec.scan_cubes, dec.scan_targets)
    scanned = list(dec.scan_cubes[0])
    assert (m.n_scans[scanned] == 1).all() and (m.k_last[scanned] == k).all() and m.n_scans.sum() == 6
    assert (m.delta[scanned] == 0).all()  # just scanned (3.33): k − k_τ = 0
    others = np.setdiff1d(np.arange(m.Nc), scanned)
    assert (m.delta[others] == 1).all()
    for j in range(3):  # later: δ recovers as 1 − exp(−(k − k_τ)/τ)
        m.step(k + 1 + j, None)
    np.testing.assert_allclose(m.delta[scanned], 1 - np.exp(-3 / fixed.delta_recovery_steps))


def test_cube_layout_follows_the_centroid_estimate(fixed):
    m = st.SatMission(fixed, seed=5)
    for k in range(1, 4):
        m.step(k, None)
    c = m.cube_centres()
    np.testing.assert_allclose(c, m.cen.fx[[0, 2, 4]] + fixed.cube_offsets())
    assert not np.allclose(c.mean(0), m.centroid_pos(3))  # the estimate, not the truth
    np.testing.assert_allclose(c.mean(0), m.cen.fx[[0, 2, 4]], atol=1e-9)
    pb = m.problem()
    np.testing.assert_allclose(pb.cube_centers_pred, pb.centroid_pred + fixed.cube_offsets())
    np.testing.assert_allclose(pb.centroid_pred, (m.F @ m.cen.fx)[[0, 2, 4]])


def test_every_recorded_decision_is_feasible_and_scored(lawn_run, fixed):
    probs, decs = lawn_run.problems, lawn_run.decisions
    assert len(probs) == len(decs) == len(lawn_run.results) == lawn_run.steps
    assert lawn_run.error_steps == 0
    for pb, d, r in zip(probs, decs, lawn_run.results):
        so.check_decision(pb, d)  # (3.23), (3.24), (3.30), (3.31)
        assert r.status is Status.FEASIBLE and so.evaluate(pb, d) == r.objective
        if pb.scanning:
            n_scanned = sum(len(c) + len(t) for c, t in zip(d.scan_cubes, d.scan_targets))
            assert n_scanned == fixed.scans_per_step  # (3.32)
    # weights: centroid only before scanning, w_d = 0 while no target is detected
    for pb in probs:
        if not pb.scanning:
            assert pb.weights[1] == 0 and pb.weights[2] == 0
        if so.n_targets(pb) == 0:
            assert pb.weights[2] == 0


def test_target_detected_tracked_and_pcrlb_recorded(lawn_run):
    d = lawn_run.detect_step[0]
    assert d is not None and d > lawn_run.start_step
    t = lawn_run.target_pcrlb[0]
    assert len(t) == lawn_run.steps + 1 - d and all(v > 0 for v in t)
    looked = lawn_run.target_looked[0]
    assert looked[0]  # detected at a scan
    for j in range(1, len(t)):  # PCRLB falls exactly when the target was looked at (information added)
        if not looked[j]:
            assert t[j] > t[j - 1]
    err = np.sqrt(lawn_run.target_err2[0])
    assert err[-1] < 150.0  # within a cube of the truth


def test_seeded_reproducibility_short_mission(fixed):
    inst = fixed.with_(max_steps=12, start_threshold=400.0)
    a = run_mission(inst, PatternDecisionMaker("spiral", inst.grid, inst.n_end), seed=11)
    b = run_mission(inst, PatternDecisionMaker("spiral", inst.grid, inst.n_end), seed=11)
    c = run_mission(inst, PatternDecisionMaker("spiral", inst.grid, inst.n_end), seed=12)
    for key in ("centroid_pcrlb", "centroid_err2", "target_pcrlb", "detect_step", "n_scans"):
        assert getattr(a, key) == getattr(b, key)
    assert a.end == "max_steps" and a.steps == 12
    assert a.centroid_err2 != c.centroid_err2


def test_random_target_ends_ten_steps_after_detection():
    inst = open_instance("sat", "sat/random-target")
    r = run_mission(inst, PatternDecisionMaker("lawnmower", inst.grid, inst.n_end), seed=2)
    off = np.array(r.target_offset[0])
    assert (np.abs(off) <= np.array(inst.space_size_m) / 2).all()
    if r.detect_step[0] is not None:
        assert r.end == "tracked" and r.steps - r.detect_step[0] == 10
        assert len(r.target_pcrlb[0]) == 11
    else:
        assert r.end == "end"


def test_sqrt_start_rule_would_skip_the_tracking_phase(fixed):
    # the reason the literal eigenvalue rule is the default: with the chosen initial track errors
    # (30 m per axis, two independent tracks fused) √λ_max = 21 m ≤ 25 m already at k = 0
    m = st.SatMission(fixed.with_(start_rule="sqrt_eigenvalue"), seed=0)
    assert st.start_quantity(m.cen.fP[np.ix_([0, 2, 4], [0, 2, 4])], "sqrt_eigenvalue") < 25.0
    m2 = st.SatMission(fixed, seed=0)
    assert st.start_quantity(m2.cen.fP[np.ix_([0, 2, 4], [0, 2, 4])], "eigenvalue") > 25.0


def test_decider_rng_is_one_generator_per_mission(fixed):
    inst = fixed.with_(max_steps=5)
    seen = []
    dm = PatternDecisionMaker("spiral", inst.grid, inst.n_end)

    def decide(pb, rng):
        if not seen:  # the first call gets a fresh default_rng([seed, 4])
            assert rng.bit_generator.state == np.random.default_rng([7, 4]).bit_generator.state
        seen.append(rng)
        rng.random()
        return dm(pb, rng)

    run_mission(inst, decide, seed=7)
    assert len(seen) == 5 and all(r is seen[0] for r in seen)


def test_a_decider_that_lies_about_its_objective_makes_error_steps(fixed):
    import dataclasses

    inst = fixed.with_(max_steps=6)
    honest = run_mission(inst, PatternDecisionMaker("lawnmower", inst.grid, inst.n_end), seed=1)
    dm = PatternDecisionMaker("lawnmower", inst.grid, inst.n_end)
    calls = []

    def liar(pb, rng):  # claims 1 more than its decision is worth on every second step
        calls.append(pb)
        r = dm(pb, rng)
        return dataclasses.replace(r, objective=r.objective + 1.0) if len(calls) % 2 == 0 else r

    r = run_mission(inst, liar, seed=1, record=True)
    assert r.error_steps == 3 and [x.status for x in r.results] == [Status.FEASIBLE, Status.ERROR] * 3
    assert all("disagrees with evaluator" in x.message for x in r.results if x.status is Status.ERROR)
    assert [s.get("status") for s in r.record[:-1]] == ["feasible", "error"] * 3
    # the recorded objective is the evaluator's; the flown decisions and the world are the same
    assert r.objective_mean == honest.objective_mean and r.centroid_pcrlb == honest.centroid_pcrlb
    assert r.to_dict()["error_steps"] == 3 and honest.error_steps == 0


def test_metrics_to_dict_keys(lawn_run, fixed):
    keys = ["end", "steps", "start_step", "steps_scanning", "detect_step", "centroid_pcrlb", "centroid_err2",
            "target_pcrlb", "target_err2", "target_looked", "target_offset", "n_scans", "decision_ms_mean",
            "decision_ms_p95", "decision_ms_max", "objective_mean", "error_steps"]
    assert list(lawn_run.to_dict()) == keys + ["record"]
    inst = fixed.with_(max_steps=3)
    d = run_mission(inst, PatternDecisionMaker("spiral", inst.grid, inst.n_end), seed=0).to_dict()
    assert list(d) == keys
    json.dumps(d, allow_nan=False)


def test_old_field_names_are_rejected_naming_the_field(tmp_path, fixed):
    data = fixed.model_dump()
    data["speed"] = data.pop("speed_m_s")
    f = tmp_path / "old.json"
    f.write_text(json.dumps(data))
    with pytest.raises(InstanceError, match="field 'speed': renamed to 'speed_m_s'") as e:
        open_instance("sat", str(f))
    assert "\n" not in str(e.value)
    data = fixed.model_dump()
    data["chosen"] = {**data["chosen"], "nope": "chosen"}
    f.write_text(json.dumps(data))
    with pytest.raises(InstanceError, match="field 'chosen': nope"):
        open_instance("sat", str(f))
