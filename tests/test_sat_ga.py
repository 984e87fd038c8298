"""GA of §3.5 for the JPPS step: scan feasibility after every operator, reproducibility, never above the bound."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.heuristics import ga, ga_sat
from airsurv_opt.result import Status
from airsurv_opt.solve import sat_exact as se


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 50), m_frac=st.floats(0, 1), p=st.floats(0, 1), seed=st.integers(0, 2**32 - 1))
def test_repair_gives_exactly_m_ones(n, m_frac, p, seed):
    rng = np.random.default_rng(seed)
    m = int(round(m_frac * n))
    bits = (rng.random((7, n)) < p).astype(np.int64)
    out = ga_sat.repair(rng, bits, m)
    assert np.all(out.sum(1) == m)
    for b, o in zip(bits, out):
        if b.sum() >= m:  # only ones cleared
            assert np.all(o <= b)
        else:  # only ones set
            assert np.all(o >= b)


@settings(max_examples=100, deadline=None)
@given(n_bits=st.integers(0, 45), n_ang=st.integers(2, 6), m_frac=st.floats(0, 1), pc=st.floats(0, 1),
       pm=st.floats(0, 1), seed=st.integers(0, 2**32 - 1))
def test_operators_keep_scan_feasibility(n_bits, n_ang, m_frac, pc, pm, seed):
    rng = np.random.default_rng(seed)
    m = int(round(m_frac * n_bits))
    levels = 11
    pop = ga_sat.init_population(rng, 12, n_bits, m, n_ang, levels)
    assert pop.shape == (12, n_bits + n_ang)
    assert np.all(pop[:, :n_bits].sum(1) == m)
    assert np.all((pop[:, n_bits:] >= 0) & (pop[:, n_bits:] < levels))
    fit = rng.random(12)
    par = ga_sat.tournament(rng, fit, 12)
    assert np.all((par >= 0) & (par < 12))
    c1, c2 = ga.one_point_crossover(rng, pop[par[:6]], pop[par[6:]], pc)
    # one-point crossover: at every locus the children carry the parents' genes
    pa, pb = pop[par[:6]], pop[par[6:]]
    assert np.all(((c1 == pa) & (c2 == pb)) | ((c1 == pb) & (c2 == pa)))
    kids = ga_sat.mutate(rng, np.concatenate([c1, c2]), n_bits, pm, levels)
    assert np.all(np.isin(kids[:, :n_bits], [0, 1]))
    assert np.all((kids[:, n_bits:] >= 0) & (kids[:, n_bits:] < levels))
    kids[:, :n_bits] = ga_sat.repair(rng, kids[:, :n_bits], m)
    assert np.all(kids[:, :n_bits].sum(1) == m)  # (3.30) after repair


def test_tournament_prefers_fitter():
    rng = np.random.default_rng(0)
    fit = np.arange(10.0)
    par = ga_sat.tournament(rng, fit, 20000)
    # P(select i) = (2i + 1)/100 for a binary tournament with replacement
    freq = np.bincount(par, minlength=10) / 20000
    np.testing.assert_allclose(freq, (2 * np.arange(10) + 1) / 100, atol=0.01)


def test_decode_angles_maps_levels_to_bounds():
    b, f = ga_sat.decode_angles(np.array([[0, 20, 10, 5]]), 21, 0.5, 0.2, 2)
    np.testing.assert_allclose(b, [[-0.5, 0.5]])
    np.testing.assert_allclose(f, [[0.0, -0.1]])


def test_contestants_shape_and_range():
    a, b = ga_sat.contestants(np.random.default_rng(0), 64, 61)  # 31 pairs, two children each
    assert a.shape == b.shape == (2, 31)
    assert a.min() >= 0 and b.max() < 64


def test_ga_is_reproducible_and_feasible():
    pb = so.sample_problem(np.random.default_rng(3))
    a = ga_sat.solve_ga(pb, np.random.default_rng(42))
    b = ga_sat.solve_ga(pb, np.random.default_rng(42))
    so.check_decision(pb, a.decision)
    assert a.status is Status.FEASIBLE and a.sense == "max" and a.bound is None
    assert a.objective == b.objective and a.decision.scan_cubes == b.decision.scan_cubes
    np.testing.assert_array_equal(a.decision.bank, b.decision.bank)
    assert a.objective == so.evaluate(pb, a.decision)
    assert a.nodes == len(pb.groups) * 64 * 51  # the whole population scored at init and every generation
    assert a.verified(so.evaluate(pb, a.decision)).status is Status.FEASIBLE


def test_ga_params_object_and_options_agree():
    pb = so.sample_problem(np.random.default_rng(5))
    a = ga_sat.solve_ga(pb, np.random.default_rng(1), generations=7, pop_size=20)
    b = ga_sat.solve_ga(pb, np.random.default_rng(1), ga_sat.GAParams(pop_size=20, generations=7))
    assert a.objective == b.objective and a.nodes == b.nodes == 20 * 8


@pytest.mark.parametrize("opts,name", [({"pop_size": 1}, "pop_size"), ({"generations": -1}, "generations"),
                                       ({"n_elite": 64}, "n_elite"), ({"levels": 1}, "levels"),
                                       ({"p_crossover": 1.5}, "p_crossover"), ({"p_mutation": -0.1}, "p_mutation"),
                                       ({"n_pop": 10}, "n_pop")])
def test_ga_rejects_bad_options_naming_them(opts, name):
    pb = so.sample_problem(np.random.default_rng(0))
    with pytest.raises(ParameterError, match=name):
        ga_sat.solve_ga(pb, np.random.default_rng(0), **opts)


@pytest.mark.parametrize("seed", range(6))
def test_ga_never_beats_the_certificate(seed):
    rng = np.random.default_rng(200 + seed)
    pb = so.sample_problem(rng, n_targets=seed % 2, scanning=seed != 4)
    ex = se.solve_exact(pb, gap_tol=1e-3)
    ga_res = ga_sat.solve_ga(pb, np.random.default_rng(seed))
    so.check_decision(pb, ga_res.decision)
    assert ga_res.objective <= ex.bound
    assert ga_res.objective <= ex.objective + 1e-3 * abs(ex.objective)


def test_ga_groups_in_order():
    rng = np.random.default_rng(8)
    pb = so.sample_problem(rng, n_cubes=12, n_targets=1, n_uavs=3, groups=((0, 2), (1,)))
    d = ga_sat.solve_ga(pb, np.random.default_rng(1), generations=20)
    so.check_decision(pb, d.decision)
    assert len(d.decision.scan_cubes) == 2
    ex = se.solve_exact(pb, time_limit=1.0)
    assert d.objective <= ex.bound


def test_exact_with_the_ga_as_start_is_not_worse():
    rng = np.random.default_rng(12)
    for _ in range(3):
        pb = so.sample_problem(rng)
        ga_res = ga_sat.solve_ga(pb, np.random.default_rng(0))
        ex = se.solve_exact(pb, starts=[ga_res.decision])
        assert ex.objective >= ga_res.objective - 1e-12 * abs(ga_res.objective)
        assert ga_res.objective <= ex.bound
