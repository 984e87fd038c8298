"""SCIP global bound of the JPPAPS step (solve.ecm_scip and its parts ecm_reach, ecm_trace_cuts): reachable
sets, cut validity, P_d branch fixing, the SCIP model's value at fixed controls vs the numpy evaluator, dual
bound ≤ exact RHC.  SCIP runs are bounded by node limits (not seconds), the exact RHC by iterations."""

import numpy as np
import pytest

from ecm_geometry import jammed

pytest.importorskip("pyscipopt")

from airsurv_opt.estimation import kinematics
from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import evaluate, mode_patterns, position_traces, score
from airsurv_opt.instances.library import open_ecm
from airsurv_opt.missions.ecm_tracking import EcmMission
from airsurv_opt.result import Status
from airsurv_opt.solve import ecm_reach as er
from airsurv_opt.solve import ecm_scip as es
from airsurv_opt.solve import ecm_trace_cuts as tc

IPOPT = {"ipopt_max_iter": 30, "ipopt_max_cpu_s": None}  # the exact RHC, load-independent


def _problem(name="4.6.1", seed=3, k=3, expected=False):
    """Step k of a mission; ``expected``: the sigma-point P_d the missions use (default here: the plain
    law, which the model represents exactly, binaries included)."""
    m = EcmMission(open_ecm(name), seed)
    for t in range(1, k + 1):
        m.scan(t, True)
    prob = m.problem(k)
    prob.expected_pd = expected
    return prob


def _without_detections_of_uav0(prob, expected):
    """M_c/N_c = 0 for UAV 0 (a base below the jammed P_d 0.02); with the sigma-point P_d, jammer LOS errors of
    2° (sigma points straddling ρ1/ρ2)."""
    prob.pd_track = np.asarray(prob.pd_track, float).reshape(prob.S, -1).copy()
    prob.pd_track[0] = 0.0
    if expected:
        prob.jammer_angle_error[:] = np.deg2rad(2.0)
    return prob


def _controls(prob, rng, C=None):
    shape = (prob.S, prob.H) if C is None else (C, prob.S, prob.H)
    return rng.uniform(-prob.max_bank, prob.max_bank, shape), rng.uniform(-prob.max_fpa, prob.max_fpa, shape)


def test_reach_sets_contain_every_trajectory():
    prob = _problem()
    rs = er.reach_sets(prob)
    rng = np.random.default_rng(0)
    bank, fpa = _controls(prob, rng, 4000)
    # the corners of the box too (extreme turns / climbs): constant ones, and bank reversing every step
    corners = [(sb, sf, alt) for sb in (-1, 1) for sf in (-1, 1) for alt in (False, True)]
    for i, (sb, sf, alt) in enumerate(corners):
        sign = sb * (np.array([(-1) ** h for h in range(prob.H)]) if alt else np.ones(prob.H))
        bank[i] = sign[None, :] * prob.max_bank
        fpa[i] = sf * prob.max_fpa
    assert len({(bank[i].tobytes(), fpa[i].tobytes()) for i in range(len(corners))}) == len(corners)
    pos, chi = kinematics.propagate(prob.pos0, prob.heading0, bank, fpa, max_bank=None, max_fpa=None)
    d = np.linalg.norm(pos[..., :2] - rs.cxy[None], axis=-1)
    assert (d <= rs.R[None, None, :]).all()
    assert (pos[..., 2] >= rs.zlo[None] - 1e-9).all() and (pos[..., 2] <= rs.zhi[None] + 1e-9).all()
    assert (np.abs(chi - rs.chi_mid[None]) <= rs.dchi[None, None, :] + 1e-12).all()
    # the extreme corners reach the altitude and heading bounds (the sets are tight there)
    np.testing.assert_allclose(pos[:8:2, :, -1, 2].min(), rs.zlo[:, -1].min(), rtol=1e-12)
    np.testing.assert_allclose(np.abs(chi[:8:2] - rs.chi_mid[None]).max(), rs.dchi[-1], rtol=1e-9)


def test_trace_oracle_matches_evaluator_and_cuts_are_valid():
    prob = _problem()
    rng = np.random.default_rng(1)
    for modes in mode_patterns(prob.H):
        pts = [_controls(prob, rng) for _ in range(6)]
        Is = [tc.info_at(prob, b, f, modes) for b, f in pts]
        for (b, f), I in zip(pts, Is):
            _, parts = evaluate(prob, b[None], f[None], modes[None], return_parts=True)
            tr = position_traces(prob, parts["pos"], modes[None], parts["pd"])[0]
            np.testing.assert_allclose(tc.traces_and_grad(prob, I)[0], tr, rtol=1e-10)
        # gradient cuts underestimate φ everywhere (convexity), also far outside the sampled points
        extra = [I * 3.0 for I in Is] + [I * 0.2 for I in Is]
        for I1 in Is:
            phi1, g1 = tc.traces_and_grad(prob, I1)
            for I2 in Is + extra:
                phi2 = tc.traces_and_grad(prob, I2)[0]
                lin = phi1 + np.einsum("qhk,qk->qh", g1, (I2 - I1).reshape(I1.shape[0], -1))
                assert (phi2 >= lin - 1e-9 * np.abs(phi2)).all()


@pytest.mark.parametrize("jam,expected", [(False, False), (True, False), (False, True), (True, True)])
def test_pd_nodes_bound_the_evaluator(jam, expected):
    """Decided nodes reproduce (const) or bracket (formula) the evaluator's P_d; relaxed nodes bound it above
    (with the sigma-point P_d too: jammed nodes are relaxed, clear ones stay exact)."""
    from airsurv_opt.estimation import irf, measurement

    prob = jammed(_problem(expected=expected), passive_now=True) if jam else _problem(expected=expected)
    if expected and jam:
        prob.jammer_angle_error[:] = np.deg2rad(2.0)
    rs = er.reach_sets(prob)
    rng = np.random.default_rng(2)
    kinds = set()
    for modes in mode_patterns(prob.H):
        aj = anti_jamming_available(modes[None], prob.L, prob.passive_now)[0]
        err = prob.angle_error_for(modes[0])
        bank, fpa = _controls(prob, rng, 200)
        _, parts = evaluate(prob, bank, fpa, np.broadcast_to(modes, (200, prob.H)), return_parts=True)
        pd = parts["pd"]  # (C, S, Q, H)
        for s in range(prob.S):
            for h in range(prob.H):
                nd = er.pd_node(prob, rs, s, 0, h, bool(aj[h]), err[s, :, h])
                kinds.add(nd["kind"])
                v = pd[:, s, 0, h]
                if nd["kind"] == "zero":
                    assert (v == 0).all()
                elif nd["kind"] == "const":
                    np.testing.assert_allclose(v, nd["value"], atol=1e-12)
                elif nd["kind"] in ("formula", "expected"):
                    assert (v >= nd["lo"] - 1e-12).all() and (v <= nd["hi"] + 1e-12).all()
                else:  # relaxed (an upper bound) or mixed (binaries; P_d ≤ its hi)
                    assert (v <= nd["hi"]).all()
    if not (jam and expected):
        assert kinds & {"const", "formula", "expected"}
    if jam and not expected:
        assert "mixed" in kinds  # ρ-threshold branches inside the reachable set: binary form
    if jam and expected:  # sigma points: each part decided or in the binary form, the node "expected"
        assert "expected" in kinds and "mixed" not in kinds
    lam = float(irf.whitened_density(prob.clutter_density, measurement.noise_cov("radar")))
    assert (np.diff(irf.irf(irf.PD_GRID, np.full(21, lam), 3)) >= 0).all()  # monotone IRF (validity)


@pytest.mark.parametrize("name,pattern", [("4.6.1", 0), ("4.6.1", 1),
                                          pytest.param("4.6.2", 1, marks=pytest.mark.slow)])  # ~30 s
def test_scip_model_value_equals_evaluator_at_fixed_controls(name, pattern):
    prob = _problem(name)
    modes = mode_patterns(prob.H)[pattern]
    rng = np.random.default_rng(3)
    for _ in range(2):
        bank, fpa = _controls(prob, rng)
        ref = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
        r = es.model_value_at(prob, modes, bank, fpa)
        assert r["n_relaxed"] == 0  # every branch decided: the model is exact here
        # SCIP feastol 1e-7 (relative) on the information equalities × cut gradients ~1e4: ~1e-6 relative
        # with SCIP 9, up to 1.0e-5 below with SCIP 10 (PySCIPOpt 6.x; 8e-8 at feastol 1e-8), module docstring
        np.testing.assert_allclose(r["value"], ref, rtol=2e-5)
        np.testing.assert_allclose(r["I"], tc.info_at(prob, bank, fpa, modes)[:, modes].reshape(-1, 6), rtol=5e-5,
                                   atol=1e-5)  # (q, h) of the active steps, q-major; entries O(1)


@pytest.mark.parametrize("pattern", [0, 1])
def test_scip_model_is_exact_for_the_expected_pd(pattern):
    """Sigma-point P_d (kind "expected": three θ' = T(θ) per jammer, |θ − e| with a binary where needed) equals
    the evaluator at fixed controls when every part is decided: UAV 1 jammed, jammer 0 moved off UAV 0's LOS."""
    prob = jammed(_problem(expected=True), passive_now=True)
    prob.jammer_angle_error[:] = np.deg2rad(2.0)
    prob.jammer_pred[0] += np.array([0.0, 30_000.0, 0.0])
    modes = mode_patterns(prob.H)[pattern]
    bank, fpa = _controls(prob, np.random.default_rng(3))
    ref = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
    r = es.model_value_at(prob, modes, bank, fpa)
    assert r["n_relaxed"] == 0 and any(nd["kind"] == "expected" for nd in r["nodes"].values())
    np.testing.assert_allclose(r["value"], ref, rtol=5e-6)


def test_scip_model_is_exact_for_the_expected_pd_with_binaries():
    """Sigma points straddling ρ1/ρ2 (both jammers on the LOS, e = 2°): the parts in the binary form, the
    node "expected", nothing relaxed; the model never exceeds the evaluator and matches it."""
    prob = jammed(_problem(expected=True), passive_now=True)
    prob.jammer_angle_error[:] = np.deg2rad(2.0)
    modes = mode_patterns(prob.H)[0]
    bank, fpa = _controls(prob, np.random.default_rng(4))
    ref = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
    r = es.model_value_at(prob, modes, bank, fpa)
    parts = [p[2]["kind"] for nd in r["nodes"].values() for p in nd.get("parts", [])]
    assert r["n_relaxed"] == 0 and "mixed" in parts
    assert ref * (1 - 1e-4) <= r["value"] <= ref * (1 + 2e-6)


@pytest.mark.parametrize("expected", [False, True])
def test_scip_model_is_exact_with_a_base_below_the_jammed_pd(expected):
    """M_c/N_c = 0 for UAV 0 (no recent detection): (4.34) then *raises* P_d towards 0.02 with corruption, the
    binaries are forced the other way (``_pd_weak_var``); nothing relaxed, the model matches the evaluator."""
    prob = _without_detections_of_uav0(jammed(_problem(expected=expected), passive_now=True), expected)
    modes = mode_patterns(prob.H)[0]
    bank, fpa = _controls(prob, np.random.default_rng(5))
    ref = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
    r = es.model_value_at(prob, modes, bank, fpa)
    whys = [nd.get("why") for nd in r["nodes"].values()]
    whys += [p[2].get("why") for nd in r["nodes"].values() for p in nd.get("parts", [])]
    assert r["n_relaxed"] == 0 and "base below the jammed P_d" in whys
    assert ref * (1 - 1e-4) <= r["value"] <= ref * (1 + 2e-6)


def _exact_and_hints(prob):
    from airsurv_opt.solve import rhc_ecm

    ex = rhc_ecm.solve(prob, np.random.default_rng(0), **IPOPT)
    pats = mode_patterns(prob.H)
    d = ex.decision
    return ex, {j: (d.bank, d.fpa) for j in range(2) if np.array_equal(pats[j], d.mode)}


@pytest.mark.parametrize("expected,weak", [(False, False), (True, False),
                                           pytest.param(True, True, marks=pytest.mark.slow)])  # ~12 s
def test_scip_dual_bound_below_exact_rhc(expected, weak):
    """SCIP's dual bound ≤ the exact RHC (and ≤ the evaluator at random plans), also on the jammed geometry
    with a base below 0.02 for UAV 0 (``weak``); 100 branch-and-bound nodes per cut round already certify the
    exact plan within 1e-3.  The step's StepResult: SCIP's plan, its evaluator value, the bound, ``optimal``
    only with the gap closed."""
    prob = _problem(expected=expected)
    if weak:
        prob = _without_detections_of_uav0(jammed(prob, passive_now=True), expected)
    ex, hints = _exact_and_hints(prob)
    pats = mode_patterns(prob.H)
    bank, fpa = _controls(prob, np.random.default_rng(6), 2000)
    for i, modes in enumerate(pats):
        sampled = evaluate(prob, bank, fpa, np.broadcast_to(modes, (2000, prob.H))).min()
        assert ex.stats["per_pattern"][i] <= sampled + 1e-9
    sr = es.solve_step(prob, time_limit=None, node_limit=100, hints=hints, primal=ex.objective)
    tol = 1e-7 * abs(ex.objective)
    assert sr.bound <= ex.objective + tol
    assert sr.bound <= sr.objective + tol
    assert sr.objective == pytest.approx(score(prob, sr.decision), rel=1e-12)
    assert sr.verified(score(prob, sr.decision)).status is sr.status
    assert (sr.status is Status.OPTIMAL) == (sr.gap <= es.OPTIMAL_GAP)
    assert len(sr.stats["patterns"]) == 2 and sr.nodes == sum(p.nodes for p in sr.stats["patterns"])
    for p in sr.stats["patterns"]:  # per pattern too
        i = int(np.flatnonzero((pats == p.decision.mode).all(1))[0])
        assert p.bound <= ex.stats["per_pattern"][i] + tol
        assert p.stats["rounds"] >= 1 and p.stats["n_relaxed"] == 0
    gap = (ex.objective - sr.bound) / abs(ex.objective)
    assert 0 <= gap < 1e-3


@pytest.mark.slow  # ~6 s
def test_scip_is_reproducible_under_a_node_limit():
    """With a node limit and no time limit, SCIP's bound and plan do not depend on the machine: two runs agree;
    a tiny limit cannot prove the plan (``time_limit``, bound below the plan)."""
    prob = _problem()
    a = es.solve_pattern(prob, mode_patterns(prob.H)[1], time_limit=None, node_limit=5, n_sobol=4)
    b = es.solve_pattern(prob, mode_patterns(prob.H)[1], time_limit=None, node_limit=5, n_sobol=4)
    assert a.bound == b.bound and a.objective == b.objective
    np.testing.assert_array_equal(a.decision.bank, b.decision.bank)
    assert a.status is Status.TIME_LIMIT and a.bound < a.objective and a.stats["scip_status"][0] == "nodelimit"


@pytest.mark.slow
def test_scip_certifies_exact_rhc_within_1e4():
    prob = _problem()
    ex, hints = _exact_and_hints(prob)
    sr = es.solve_step(prob, time_limit=None, node_limit=2000, hints=hints, primal=ex.objective)
    assert sr.bound <= ex.objective + 1e-7 * abs(ex.objective)
    assert (ex.objective - sr.bound) / abs(ex.objective) < 1e-4
    # without the exact plan's value and start, SCIP alone still brackets the exact objective
    sr2 = es.solve_step(prob, time_limit=None, node_limit=2000)
    assert sr2.bound <= ex.objective + 1e-7 * abs(ex.objective)


@pytest.mark.slow
def test_binary_pd_nodes_on_jammed_geometry():
    """ρ-threshold branches inside the reachable set (binary "mixed" nodes): the model never exceeds the evaluator
    and matches it up to the control box model_value_at needs there (SCIP is unreliable on point boxes)."""
    prob = jammed(_problem(), passive_now=True)
    rng = np.random.default_rng(4)
    n_mixed = 0
    for c in range(4):
        modes = mode_patterns(prob.H)[c % 2]
        bank, fpa = _controls(prob, rng)
        ref = float(evaluate(prob, bank[None], fpa[None], modes[None])[0])
        r = es.model_value_at(prob, modes, bank, fpa, time_limit=60.0)
        n_mixed += sum(nd["kind"] == "mixed" for nd in r["nodes"].values())
        assert r["n_relaxed"] == 0
        assert ref * (1 - 1e-3) <= r["value"] <= ref * (1 + 2e-6)
    assert n_mixed > 0
