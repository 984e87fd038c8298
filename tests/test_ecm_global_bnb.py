"""The branch-and-bound lower bound of the JPPAPS step (solve.ecm_bnb): interval waypoints contain the
trajectories, the box bounds never exceed the evaluator inside the box (clear and jammed geometry, sigma-point
P_d, penalties active), they are tight on small boxes, and a node-limited search gives a bound below the exact
RHC and a dense sample.  Node limits only (no seconds)."""

import numpy as np
import pytest

from airsurv_opt.estimation import kinematics
from airsurv_opt.evaluation.ecm import evaluate, mode_patterns
from airsurv_opt.instances.library import open_ecm
from airsurv_opt.missions.ecm_tracking import EcmMission
from airsurv_opt.solve import ecm_bnb as eb
from airsurv_opt.solve import rhc_ecm
from ecm_geometry import jammed

IPOPT = {"ipopt_max_iter": 20}


def _problem(name="4.6.1", seed=3, k=3):
    m = EcmMission(open_ecm(name), seed)
    for t in range(1, k + 1):
        m.scan(t, True)
    return m.problem(k)


def _inside(lo, hi, rng, n):
    """n points of each box (M, S, 2H) → (M, n, S, 2H), the corners' halves included."""
    u = rng.uniform(size=(lo.shape[0], n) + lo.shape[1:])
    u[:, 0], u[:, 1] = 0.0, 1.0
    return lo[:, None] + u * (hi - lo)[:, None]


def _f(prob, modes, Z):
    b, f = eb.to_controls(prob, Z.reshape((-1,) + Z.shape[-2:]))
    return evaluate(prob, b, f, np.broadcast_to(modes, (b.shape[0], prob.H))).reshape(Z.shape[:-2])


def random_boxes(pat, rng, n, centre=None, wmin=1e-4, wmax=0.6):
    """n boxes in the pattern's control box: centres uniform (or ``centre``), half-widths log-uniform in
    [wmin, wmax] of the box, clipped to it."""
    lo0, hi0 = pat.root()
    c = rng.uniform(lo0, hi0, (n,) + lo0.shape[1:]) if centre is None else np.broadcast_to(centre, (n,) + lo0.shape[1:])
    w = np.exp(rng.uniform(np.log(wmin), np.log(wmax), (n, 1, 1))) * (hi0 - lo0)
    return np.maximum(c - w, lo0), np.minimum(c + w, hi0)


def assert_box_bounds_below_evaluator(prob, pat, modes, lo, hi, rng) -> None:
    """The box bounds (cuts at the first box's centre and at every box's centre) are ≤ the objective at 40
    sampled points of each box."""
    b, f = eb.to_controls(prob, 0.5 * (lo + hi))
    cuts = [eb.cut_at(prob, modes, b[:1], f[:1]), eb.cut_at(prob, modes, b, f)]
    lb, _, _, _ = eb.bound_boxes(pat, lo, hi, cuts)
    vals = _f(prob, modes, _inside(lo, hi, rng, 40)).min(1)
    assert (lb <= vals + 1e-9 * np.abs(vals)).all(), np.max((lb - vals) / np.abs(vals))


def test_interval_waypoints_contain_trajectories_and_derivatives():
    prob = _problem()
    pat = eb.Pattern.of(prob, mode_patterns(prob.H)[1])
    lo0, hi0 = pat.root()
    rng = np.random.default_rng(0)
    c = rng.uniform(lo0, hi0, (20,) + lo0.shape[1:])
    w = rng.uniform(0.001, 0.3, c.shape) * (hi0 - lo0)
    lo, hi = np.maximum(c - w, lo0), np.minimum(c + w, hi0)
    wp, chis = eb.waypoint_enclosure(prob, lo, hi)
    Z = _inside(lo, hi, rng, 30)
    b, f = eb.to_controls(prob, Z)
    pos, chi = kinematics.propagate(prob.pos0, prob.heading0, b, f, max_bank=None, max_fpa=None)
    for h in range(prob.H):
        for i in range(3):
            v = wp[h][i].v
            assert (pos[..., h, i] >= v.lo[:, None] - 1e-9).all() and (pos[..., h, i] <= v.hi[:, None] + 1e-9).all()
        assert (chi[..., h] >= chis[h].v.lo[:, None] - 1e-12).all() and (chi[..., h] <= chis[h].v.hi[:, None] + 1e-12).all()
    # central differences of the waypoints lie in the derivative enclosures (UAV-own controls)
    eps = 1e-7
    for k in range(2 * prob.H):
        dZ = np.zeros(Z.shape)
        dZ[..., k] = eps
        zp, zm = np.clip(Z + dZ, lo[:, None], hi[:, None]), np.clip(Z - dZ, lo[:, None], hi[:, None])
        pp = kinematics.propagate(prob.pos0, prob.heading0, *eb.to_controls(prob, zp), max_bank=None, max_fpa=None)[0]
        pm = kinematics.propagate(prob.pos0, prob.heading0, *eb.to_controls(prob, zm), max_bank=None, max_fpa=None)[0]
        step = (zp - zm)[..., k]
        ok = step > 0.5 * eps
        for h in range(prob.H):
            for i in range(3):
                fd = np.where(ok, (pp[..., h, i] - pm[..., h, i]) / np.where(ok, step, 1.0), 0.0)
                d = wp[h][i].d[k]
                slack = 1e-4 * (1 + np.abs(fd))
                assert ((fd >= d.lo[:, None, :] - slack) | ~ok).all()
                assert ((fd <= d.hi[:, None, :] + slack) | ~ok).all()


@pytest.mark.parametrize("case", ["clear", "jammed", "late"])
def test_box_bounds_below_the_evaluator(case):
    """On random boxes of every size the bound is ≤ the objective at every sampled point of the box (both
    patterns, with cuts at the exact plan and at the box centres)."""
    if case == "late":  # a step of §4.6.2 after 40 scans: penalties active
        prob = _problem("4.6.2", seed=1, k=8)
    else:
        prob = _problem()
        if case == "jammed":
            prob = jammed(prob, passive_now=True)
    rng = np.random.default_rng(1)
    for modes in mode_patterns(prob.H):
        pat = eb.Pattern.of(prob, modes)
        lo, hi = random_boxes(pat, rng, 24)
        assert_box_bounds_below_evaluator(prob, pat, modes, lo, hi, rng)


def test_bound_is_tight_on_small_boxes_and_in_jammed_geometry():
    """Around the exact plan, boxes of 1 % and 0.1 % of the control box: gap ≤ 1e-4 and ≤ 1e-6 — the bound
    converges to second order, also where P_d varies with the geometry (the jammed case)."""
    for prob in (_problem(), jammed(_problem(), passive_now=True)):
        assert_tight_around_exact(prob)


def assert_tight_around_exact(prob) -> None:
    """Boxes of 1 % and 0.1 % of the control box around the exact plan: bound ≤ exact, gap ≤ 1e-4 / 1e-6."""
    ex = rhc_ecm.solve(prob, None, **IPOPT)
    d = ex.decision
    pat = eb.Pattern.of(prob, d.mode)
    lo0, hi0 = pat.root()
    z0 = eb.from_controls(prob, d.bank, d.fpa)[None]
    cut = eb.cut_at(prob, d.mode, d.bank[None], d.fpa[None])
    for fr, tol in ((1e-2, 1e-4), (1e-3, 1e-6)):
        lo, hi = np.maximum(z0 - fr * (hi0 - lo0), lo0), np.minimum(z0 + fr * (hi0 - lo0), hi0)
        lb = eb.bound_boxes(pat, lo, hi, [cut])[0][0]
        assert lb <= ex.objective * (1 + 1e-12)
        assert (ex.objective - lb) / ex.objective <= tol


def search_below_exact_and_sample(prob, seed: int):
    """A 200-box search from the exact plan: its bound ≤ the exact RHC and ≤ the best of 4000 random plans
    per pattern. Returns the search's result and the exact RHC's."""
    ex = rhc_ecm.solve(prob, None, **IPOPT)
    pats = mode_patterns(prob.H)
    hint = {int(np.flatnonzero((pats == ex.decision.mode).all(1))[0]): (ex.decision.bank, ex.decision.fpa)}
    res = eb.solve_step(prob, hints=hint, primal=ex.objective, node_limit=200)
    rng = np.random.default_rng(seed)
    n = 4000
    bank = rng.uniform(-prob.max_bank, prob.max_bank, (n, prob.S, prob.H))
    fpa = rng.uniform(-prob.max_fpa, prob.max_fpa, (n, prob.S, prob.H))
    best = min(float(evaluate(prob, bank, fpa, np.broadcast_to(m, (n, prob.H))).min()) for m in pats)
    assert res.bound <= ex.objective * (1 + 1e-12)
    assert res.bound <= best * (1 + 1e-12)
    return res, ex


@pytest.mark.parametrize("jam", [False, pytest.param(True, marks=pytest.mark.slow)])  # True: ~7 s
def test_search_bound_below_exact_and_dense_sample(jam):
    prob = jammed(_problem(), passive_now=True) if jam else _problem()
    res, ex = search_below_exact_and_sample(prob, seed=2)
    assert res.objective <= ex.objective * (1 + 1e-12)  # the exact plan is its start
    if not jam:  # the bound is not trivial (in the jammed geometry relaxed P_d nodes keep it loose at 200 boxes)
        assert res.bound > 0.95 * ex.objective
    assert all(p.nodes <= 200 + 2 * 128 for p in res.stats["patterns"])
    assert res.status.value != "optimal" or (res.objective - res.bound) <= 5e-6 * abs(res.objective) * 1.001
