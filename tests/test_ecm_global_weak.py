"""The branch-and-bound of the JPPAPS step (solve.ecm_bnb) with a weak base M_c/N_c < 0.02 (a UAV without recent
detections), where (4.34) raises P_d towards 0.02 with corruption: the weak-base P_d is decided on the box
(``ecm_reach.pd_node(weak_decided=True)``), its upper bounds hold at sampled waypoints, the box bounds stay
below the evaluator and become tight on small boxes, and a node-limited search stays below the exact RHC and
a dense sample.  Node limits only (no seconds)."""

import numpy as np
import pytest

from airsurv_opt.estimation import detection
from airsurv_opt.evaluation.ecm import evaluate, mode_patterns
from airsurv_opt.solve import ecm_bnb as eb
from ecm_geometry import jammed
from test_ecm_global_bnb import (
    _f,
    _inside,
    _problem,
    assert_box_bounds_below_evaluator,
    assert_tight_around_exact,
    random_boxes,
    search_below_exact_and_sample,
)


def _weak(base=(0.0, 0.012), passive_now=True):
    """The jammed geometry (UAV 0's target LOS 4° from jammer 0, UAV 1's 1° from jammer 1) with weak bases."""
    prob = jammed(_problem(), passive_now=passive_now)
    prob.pd_track = np.array(base, float).reshape(prob.S, -1)
    return prob


@pytest.mark.parametrize("passive_now", [True, False])
def test_weak_pd_upper_bounds_hold_at_sampled_waypoints(passive_now):
    prob = _weak(passive_now=passive_now)
    rng = np.random.default_rng(4)
    n_decided = 0
    for modes in mode_patterns(prob.H):
        pat = eb.Pattern.of(prob, modes)
        ex_z = eb.from_controls(prob, np.zeros((prob.S, prob.H)), np.zeros((prob.S, prob.H)))[None]
        lo, hi = random_boxes(pat, rng, 24, centre=None)
        lo2, hi2 = random_boxes(pat, rng, 24, centre=ex_z, wmin=1e-4, wmax=1e-2)
        lo, hi = np.concatenate([lo, lo2]), np.concatenate([hi, hi2])
        nodes, _, _ = _pd_and_box_bounds_hold(prob, pat, modes, lo, hi, rng)
        for nd in nodes[:, 0].ravel():  # UAV 0 has the weak base: no "mixed" part any more
            if nd is not None and nd["kind"] == "expected":
                n_decided += 1
                assert all(p["kind"] != "mixed" for _, _, p in nd["parts"])
    assert n_decided > 0


@pytest.mark.parametrize("passive_now", [True, False])
def test_weak_box_bounds_below_the_evaluator(passive_now):
    prob = _weak(passive_now=passive_now)
    rng = np.random.default_rng(5)
    for modes in mode_patterns(prob.H):
        pat = eb.Pattern.of(prob, modes)
        lo, hi = random_boxes(pat, rng, 24)
        assert_box_bounds_below_evaluator(prob, pat, modes, lo, hi, rng)


def test_weak_bound_is_tight_on_small_boxes():
    """Before the weak base was decided, P_d of UAV 0 was held at 0.02 on every box and the gap stayed at the
    size of its information; now it closes to second order."""
    assert_tight_around_exact(_weak(passive_now=False))


def test_weak_search_bound_below_exact_and_dense_sample():
    search_below_exact_and_sample(_weak(passive_now=False), seed=6)


def test_weak_law_matches_pd_model():
    """The facts the decided weak form rests on, on the law itself: with a base below 0.02, (4.34) rises from the
    base at ρ1 to 0.02 at ρ2, and (4.35) returns the base."""
    base = 0.004
    th = np.deg2rad(np.linspace(2.0, 6.0, 41))[:, None]
    f2 = detection.pd_model(np.full(41, 5e3), th, f1=base)
    r1, r2 = 6.0, 2.0
    assert np.allclose(f2, base + (detection.PD_JAMMED - base) * (r1 - np.rad2deg(th[:, 0])) / (r1 - r2))
    f3 = detection.pd_model(np.full(41, 5e3), th, np.deg2rad(np.full((41, 1), 0.5)), anti_jamming=True, f1=base)
    assert np.allclose(f3, base)  # θ = 6° is not corrupted: the base too


def _pd_and_box_bounds_hold(prob, pat, modes, lo, hi, rng):
    """P_d's upper bounds and the box bounds at 40 sampled points of each box: ≥ P_d, ≤ the evaluator.
    Returns the P_d nodes, the box bounds and the sampled minima."""
    wp, chis = eb.waypoint_enclosure(prob, lo, hi)
    Q = prob.target_pred.shape[0]
    pdh, _, nodes = eb.pd_upper(pat, wp, chis, np.full((lo.shape[0], prob.S, Q, prob.H), np.nan))
    Z = _inside(lo, hi, rng, 40)
    b, f = eb.to_controls(prob, Z.reshape((-1,) + Z.shape[-2:]))
    _, parts = evaluate(prob, b, f, np.broadcast_to(modes, (b.shape[0], prob.H)), return_parts=True)
    # (M, n, S, Q, H); the bounds are those of the active steps (passive: no radar FIM)
    pd = parts["pd"].reshape(Z.shape[:2] + parts["pd"].shape[1:]) * np.asarray(modes, bool)
    assert (pd <= pdh[:, None] + 1e-12).all(), float((pd - pdh[:, None]).max())
    bc, fc = eb.to_controls(prob, 0.5 * (lo + hi))
    lb = eb.bound_boxes(pat, lo, hi, [eb.cut_at(prob, modes, bc, fc)])[0]
    vals = _f(prob, modes, Z).min(1)
    assert (lb <= vals + 1e-9 * np.abs(vals)).all(), np.max((lb - vals) / np.abs(vals))
    return nodes, lb, vals


def _near_thresholds(prob, angles=(6.0, 2.0), passive_now=False):
    """Jammer 0 about ``angles[0]``° off UAV 0's target LOS, jammer 1 about ``angles[1]``° off UAV 1's (the
    thresholds ρ1, ρ2 of (4.34): the LOS intervals of most boxes straddle them)."""
    return jammed(prob, passive_now, angles)


@pytest.mark.parametrize("base", [None, (0.0, 0.012)])
def test_clipped_form_across_thresholds_is_valid_and_tight(base):
    """Where a LOS interval straddles ρ1 or ρ2 the (not anti-jammed) P_d is the clipped (4.34), a Lipschitz form
    (``ecm_reach._clip_ok``): P_d upper bounds and box bounds hold at sampled points, and on small boxes the bound
    meets the sampled minimum to second order."""
    prob = _near_thresholds(_problem())
    if base is not None:
        prob.pd_track = np.array(base, float).reshape(prob.S, -1)
    rng = np.random.default_rng(7)
    n_clip = 0
    for modes in mode_patterns(prob.H):
        pat = eb.Pattern.of(prob, modes)
        lo, hi = random_boxes(pat, rng, 32, centre=eb.from_controls(prob, np.zeros((2, 3)), np.zeros((2, 3)))[None],
                        wmin=1e-4, wmax=0.2)
        nodes, lb, vals = _pd_and_box_bounds_hold(prob, pat, modes, lo, hi, rng)
        n_clip += sum(1 for nd in nodes.ravel() if nd is not None and nd["kind"] == "expected"
                      and any(p.get("clip") for _, _, p in nd["parts"]) and eb._smooth_node(nd))
        small = (hi - lo).max((1, 2)) <= 2e-3 * (pat.root()[1] - pat.root()[0]).max()
        if small.any():
            assert ((vals[small] - lb[small]) / vals[small]).max() <= 1e-4
    assert n_clip > 0


@pytest.mark.parametrize("base", [None, (0.0, 0.012)])
def test_fov_edge_upper_bound_is_the_in_fov_node(base):
    """Targets at the edge of the bearing FOV (§4.6): where the box does not decide the FOV, P_d's upper bound is
    the in-FOV node's (0 outside; "zero" for a base 0 without corruption) — valid at sampled points, and the
    box bounds stay below the evaluator."""
    from airsurv_opt.estimation import measurement

    prob = _problem()
    if base is not None:
        prob.pd_track = np.array(base, float).reshape(prob.S, -1)
    tq = prob.target_pred[0, 0, [0, 3, 6]]
    for s in range(prob.S):
        a = tq - prob.pos0[s]
        prob.heading0[s] = np.arctan2(a[1], a[0]) - measurement.FOV_BEARING + np.deg2rad(1.0)
    rng = np.random.default_rng(8)
    kinds = set()
    for modes in mode_patterns(prob.H):
        pat = eb.Pattern.of(prob, modes)
        lo, hi = random_boxes(pat, rng, 32, wmin=1e-3, wmax=0.3)
        nodes, _, _ = _pd_and_box_bounds_hold(prob, pat, modes, lo, hi, rng)
        kinds |= {(nd["kind"], nd.get("why")) for nd in nodes.ravel() if nd is not None}
    assert ("relaxed", "fov") in kinds or ("zero", None) in kinds
