"""Chapter 4 RHC objective: CasADi expression (models.rhc_ecm) vs numpy evaluator, GA coding, exact ≤ GA."""

import numpy as np
import pytest

from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import evaluate, mode_patterns, penalties
from airsurv_opt.heuristics import ga_ecm
from airsurv_opt.instances.library import open_ecm
from airsurv_opt.missions.ecm_tracking import EcmMission
from ecm_geometry import jammed


def _problem(name="4.6.1", seed=3, k=3):
    m = EcmMission(open_ecm(name), seed)
    for t in range(1, k + 1):
        m.scan(t, True)
    return m.problem(k)


# the exact RHC with IPOPT cut at 30 iterations and no CPU-time cap: the result does not depend on the load
IPOPT = {"ipopt_max_iter": 30, "ipopt_max_cpu_s": None}


@pytest.mark.parametrize("name,jam,trace,expected", [("4.6.1", False, "position", False),
                                                     ("4.6.1", True, "position", False),
                                                     ("4.6.2", False, "position", False),
                                                     ("4.6.1", True, "full", False),
                                                     ("4.6.1", True, "position", True),
                                                     ("4.6.2", False, "position", True)])
def test_casadi_objective_agrees_with_numpy(name, jam, trace, expected):
    from airsurv_opt.models import rhc_ecm

    prob = _problem(name)
    prob.trace = trace
    prob.expected_pd = expected
    if jam:
        prob = jammed(prob)
        prob.passive_now = True
        if expected:  # spreads that move sigma points across ρ2 and ρ1
            prob.jammer_angle_error[:] = np.deg2rad([[[1.5]], [[2.5]]])
    f = rhc_ecm.function_for(prob)
    rng = np.random.default_rng(0)
    C = 60
    bank = rng.uniform(-prob.max_bank, prob.max_bank, (C, prob.S, prob.H))
    fpa = rng.uniform(-prob.max_fpa, prob.max_fpa, (C, prob.S, prob.H))
    modes = mode_patterns(prob.H)[np.arange(C) % 2]
    ref, parts = evaluate(prob, bank, fpa, modes, return_parts=True)
    if jam and not expected:  # the jammed geometry really exercises (4.34)/(4.35) and the total corruption
        assert (parts["pd"] == 0.02).any() and ((parts["pd"] > 0.02) & (parts["pd"] < 0.9)).any()
    if jam and expected:  # the sigma points change P_d against the plain law
        from dataclasses import replace

        plain = evaluate(replace(prob, expected_pd=False), bank, fpa, modes, return_parts=True)[1]["pd"]
        assert np.abs(parts["pd"] - plain).max() > 0.05
    aj = anti_jamming_available(modes, prob.L, prob.passive_now)
    cs = np.array([float(f(rhc_ecm.controls_to_z(bank[c], fpa[c]), rhc_ecm.pack(prob, modes[c], aj[c])))
                   for c in range(C)])
    np.testing.assert_allclose(cs, ref, rtol=1e-9)


def test_penalties_match_definitions():
    prob = _problem()
    pos = np.zeros((1, prob.S, prob.H, 3))
    pos[0, 0, :, :] = [0, 0, 100.0]  # below α2 h_min = 250 by 150 m
    pos[0, 1, :, :] = [50.0, 0, 6000.0]  # above α1 h_max = 4800 by 1200 m
    prob.target_pred[:] = 1e6
    prob.jammer_pred[:] = 1e6
    p = penalties(prob, pos)
    w = prob.w
    d01 = np.linalg.norm(pos[0, 0, 0] - pos[0, 1, 0])
    expect = w[0] * (150 + 1200) + 2 * w[3] * max(1.25 * 200 - d01, 0) + 2 * w[4] * max(d01 - 0.8 * 10000, 0)
    np.testing.assert_allclose(p[0], expect)


def test_ga_encode_decode_roundtrip_and_bounds():
    prob = _problem()
    rng = np.random.default_rng(1)
    bank = rng.uniform(-prob.max_bank, prob.max_bank, (prob.S, prob.H))
    fpa = rng.uniform(-prob.max_fpa, prob.max_fpa, (prob.S, prob.H))
    g = ga_ecm.encode(prob, bank, fpa, False)
    assert g.shape == (2 * prob.S * prob.H + 1,) and (g >= 0).all() and (g <= 1).all()  # (4.32)
    b2, f2, m2 = ga_ecm.decode(prob, g[None])
    np.testing.assert_allclose(b2[0], bank)
    np.testing.assert_allclose(f2[0], fpa)
    assert list(m2[0]) == [False, True, True]  # (4.30)


def test_ga_is_seeded_and_improves():
    prob = _problem()
    a = ga_ecm.solve(prob, np.random.default_rng(5))
    b = ga_ecm.solve(prob, np.random.default_rng(5))
    np.testing.assert_array_equal(a[0], b[0])
    assert a[2][-1] <= a[2][0]  # elitism: best never gets worse
    assert all(x >= y - 1e-12 for x, y in zip(a[2], a[2][1:]))


def test_exact_not_worse_than_ga_on_a_step():
    from airsurv_opt.evaluation.ecm import score
    from airsurv_opt.result import Status
    from airsurv_opt.solve import rhc_ecm

    prob = _problem()
    rng = np.random.default_rng(0)
    ex = rhc_ecm.solve(prob, rng, **IPOPT)
    assert ex.status is Status.FEASIBLE and ex.bound is None  # multistart local: no proof
    assert ex.decision.bank.shape == (prob.S, prob.H) and ex.decision.mode.shape == (prob.H,)
    assert ex.objective == min(ex.stats["per_pattern"])
    _, ga_obj, _ = ga_ecm.solve(prob, np.random.default_rng(1))
    assert ex.objective <= ga_obj + 1e-9 * abs(ga_obj)
    # the reported objective is the evaluator's value of the returned plan
    np.testing.assert_allclose(score(prob, ex.decision), ex.objective, rtol=1e-12)
    assert ex.verified(score(prob, ex.decision)).status is Status.FEASIBLE
    chk = rhc_ecm.sampled_global_check(prob, ex, rng, n_samples=4000, ga_pop=60, ga_gen=30)
    # a multistart local method: within 1e-4 of the best of 4000 samples and a GA
    assert chk["rel_margin"] >= -1e-4


def test_exact_is_reproducible_without_the_cpu_cap():
    """With only the iteration cap, the same step gives the same plan (the CPU cap makes it load-dependent)."""
    from airsurv_opt.solve import rhc_ecm

    prob = _problem()
    a = rhc_ecm.solve(prob, None, **IPOPT)
    b = rhc_ecm.ExactDecisionMaker(**IPOPT)(prob, np.random.default_rng(9))
    assert a.objective == b.objective and a.stats["per_pattern"] == b.stats["per_pattern"]
    np.testing.assert_array_equal(a.decision.bank, b.decision.bank)


def test_exact_not_worse_than_ga_on_mission_steps():
    """Coarse global stage + IPOPT + compass polish: ≤ the GA (three seeds) on jammed and plain steps."""
    from airsurv_opt.solve import rhc_ecm

    for prob in (_problem(), jammed(_problem(seed=5, k=4)), _problem("4.6.2", seed=1, k=2)):
        ex = rhc_ecm.solve(prob, **IPOPT)
        for sd in range(3):
            _, ga_obj, _ = ga_ecm.solve(prob, np.random.default_rng(sd))
            assert ex.objective <= ga_obj + 1e-9 * abs(ga_obj)


def test_position_traces_match_core_recursion():
    from airsurv_opt.estimation import kinematics, pcrlb, predictive
    from airsurv_opt.estimation.measurement import noise_cov
    from airsurv_opt.evaluation.ecm import position_traces

    prob = jammed(_problem())
    rng = np.random.default_rng(4)
    C = 30
    bank = rng.uniform(-prob.max_bank, prob.max_bank, (C, prob.S, prob.H))
    fpa = rng.uniform(-prob.max_fpa, prob.max_fpa, (C, prob.S, prob.H))
    modes = mode_patterns(prob.H)[np.arange(C) % 2]
    pos, chi = kinematics.propagate(prob.pos0, prob.heading0, bank, fpa)
    tpos = prob.target_pred[..., [0, 3, 6]]
    pd = predictive.predict_pd(pos, chi, tpos, prob.jammer_pred, modes, prob.jammer_angle_error, epsilon=prob.epsilon)
    full, Jf = pcrlb.predictive_pcrlb(pcrlb.inv_spd(prob.P0), prob.F, prob.Gamma, prob.target_pred, pos, modes,
                                      "radar", R=noise_cov("radar"), pd=pd, clutter_density=prob.clutter_density,
                                      return_info=True)
    mine = position_traces(prob, pos, modes, pd)
    Pf = np.linalg.inv(Jf)[..., [0, 3, 6], :][..., [0, 3, 6]]
    np.testing.assert_allclose(mine[:, :, -1], np.trace(Pf, axis1=-2, axis2=-1), rtol=1e-6)
    assert (mine < full).all()
