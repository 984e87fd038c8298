"""The GA engine (heuristics.ga): parameters, building blocks, loop invariants, and both families
reproduce their straight hand-written loops draw for draw."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation import sat as so
from airsurv_opt.heuristics import ga, ga_ecm, ga_sat
from airsurv_opt.result import Status, StepResult

# ---------------------------------------------------------------- parameters


@pytest.mark.parametrize("field,value", [("pop_size", 1), ("pop_size", 2.5), ("generations", -1),
                                         ("levels", 1), ("n_elite", -1), ("n_elite", 40), ("p_crossover", -0.1),
                                         ("p_crossover", float("nan")), ("p_mutation", 1.01), ("p_mutation", "x"),
                                         ("pop_size", True)])
def test_params_reject_bad_values_naming_the_parameter(field, value):
    with pytest.raises(ParameterError, match=field) as e:
        ga_ecm.GAParams(**{field: value})
    assert "\n" not in str(e.value)


def test_params_defaults_per_family_and_options():
    e, s = ga_ecm.GAParams(), ga_sat.GAParams()
    assert (e.pop_size, e.generations, e.p_crossover, e.n_elite, e.levels) == (40, 25, 0.9, 2, 101)
    assert (s.pop_size, s.generations, s.p_crossover, s.n_elite, s.levels) == (64, 50, 0.8, 2, 41)
    assert isinstance(e, ga.GAParams) and isinstance(s, ga.GAParams)
    assert e.mutation_rate(19) == 1 / 19 and e.with_options(p_mutation=0.3).mutation_rate(19) == 0.3
    assert s.with_options(generations=3) == ga_sat.GAParams(generations=3)
    with pytest.raises(ParameterError, match="n_gen"):
        s.with_options(n_gen=3)
    with pytest.raises(ParameterError, match="n_elite"):
        s.with_options(pop_size=2)  # n_elite 2 no longer < pop_size


# ---------------------------------------------------------------- building blocks


def test_binary_tournament_ties_go_to_the_first_and_frequencies():
    key = np.array([1.0, 1.0, 0.0])
    np.testing.assert_array_equal(ga.binary_tournament(key, np.array([0, 1, 2]), np.array([1, 0, 0])), [0, 1, 0])
    rng = np.random.default_rng(0)
    key = np.arange(10.0)
    a, b = rng.integers(0, 10, (2, 20000))
    freq = np.bincount(ga.binary_tournament(key, a, b), minlength=10) / 20000
    np.testing.assert_allclose(freq, (2 * np.arange(10) + 1) / 100, atol=0.01)  # P(i) = (2i + 1)/N²


@settings(max_examples=50, deadline=None)
@given(n=st.integers(1, 8), L=st.integers(1, 9), pc=st.floats(0, 1), seed=st.integers(0, 2**32 - 1))
def test_one_point_crossover_exchanges_one_tail(n, L, pc, seed):
    rng = np.random.default_rng(seed)
    pa, pb = rng.integers(0, 5, (n, L)), rng.integers(5, 10, (n, L))
    c1, c2 = ga.one_point_crossover(rng, pa, pb, pc)
    for x, y, u, v in zip(c1, c2, pa, pb):
        cut = L if np.array_equal(x, u) else int(np.argmax(x != u))
        np.testing.assert_array_equal(x, np.r_[u[:cut], v[cut:]])
        np.testing.assert_array_equal(y, np.r_[v[:cut], u[cut:]])
    if pc == 0 or L == 1:
        np.testing.assert_array_equal(c1, pa)


# ---------------------------------------------------------------- the loop on a toy family


def _toy_ops(target, sign=1.0, rescore=False, n_elite_sort="stable"):
    """Integer genes in 0..9, fitness = sign · (number of genes equal to ``target``)."""
    L = target.size

    def contestants(rng, n_pop, n_child):
        return rng.integers(0, n_pop, (2, n_child)), rng.integers(0, n_pop, (2, n_child))

    def mutate(rng, kids):
        hit = rng.random(kids.shape) < 1 / L
        return np.where(hit, rng.integers(0, 10, kids.shape), kids)

    return ga.Operators(init=lambda rng, n: rng.integers(0, 10, (n, L)),
                        fitness=lambda pop: sign * (pop == target).sum(1).astype(float),
                        contestants=contestants,
                        crossover=lambda rng, pa, pb, n: ga.one_point_crossover(rng, pa, pb, 0.9)[0][:n],
                        mutate=mutate, rescore_elites=rescore, elite_sort=n_elite_sort)


@pytest.mark.parametrize("rescore", [False, True])
def test_loop_elitism_history_and_evaluations(rescore):
    target = np.arange(10) % 10
    p = ga_ecm.GAParams(pop_size=30, generations=40, n_elite=2)
    r = ga.run(p, _toy_ops(target, rescore=rescore), np.random.default_rng(1), "max")
    assert all(y >= x for x, y in zip(r.history, r.history[1:]))  # elitism: never worse
    assert len(r.history) == 41 and r.best_fitness == max(r.history) == r.population_best()[1]
    assert r.evaluations == 30 + 40 * (30 if rescore else 28)
    assert (r.best == target).sum() == r.best_fitness
    r2 = ga.run(p, _toy_ops(target, rescore=rescore), np.random.default_rng(1), "max")
    np.testing.assert_array_equal(r.population, r2.population)


def test_min_sense_is_max_of_the_negated_fitness():
    target = np.array([3, 1, 4, 1, 5, 9, 2, 6])
    p = ga_ecm.GAParams(pop_size=12, generations=15, n_elite=1)
    up = ga.run(p, _toy_ops(target, 1.0), np.random.default_rng(7), "max")
    down = ga.run(p, _toy_ops(target, -1.0), np.random.default_rng(7), "min")
    np.testing.assert_array_equal(up.population, down.population)
    np.testing.assert_array_equal(up.best, down.best)
    assert down.best_fitness == -up.best_fitness and down.history == [-h for h in up.history]


def test_without_elites_the_best_ever_is_kept():
    target = np.zeros(12, dtype=int)
    p = ga_ecm.GAParams(pop_size=6, generations=30, n_elite=0)
    r = ga.run(p, _toy_ops(target), np.random.default_rng(3), "max")
    assert r.best_fitness == max(r.history) >= r.population_best()[1]


def test_bad_sense():
    with pytest.raises(ParameterError, match="sense"):
        ga.run(ga_ecm.GAParams(), _toy_ops(np.zeros(3, dtype=int)), np.random.default_rng(0), "maximise")


# ---------------------------------------------------------------- the families reproduce straight loops


def _sat_straight(problem, rng, pop_size=64, generations=50, p_crossover=0.8, n_elite=2, levels=41):
    """The §3.5 GA written as one loop (one group, p_mutation = 1/N_ind): bank, fpa, α, β, evaluations."""
    ns, nc, nd = so.n_uavs(problem), so.n_cubes(problem), so.n_targets(problem)
    th, ps = so.max_angles(problem.params)
    m, n_bits, n_ang = so.scan_count(problem), nc + nd, 2 * ns
    pm = 1.0 / (n_bits + n_ang)

    def fitness(pop):
        b, f = ga_sat.decode_angles(pop[:, n_bits:], levels, th, ps, ns)
        return so.evaluate_batch(problem, b, f, pop[:, None, :nc], pop[:, None, nc:n_bits])

    pop = ga_sat.init_population(rng, pop_size, n_bits, m, n_ang, levels)
    fit = fitness(pop)
    evals = pop_size
    best_i = int(np.argmax(fit))
    best, best_f = pop[best_i].copy(), fit[best_i]
    n_child = pop_size - n_elite
    n_pairs = (n_child + 1) // 2
    for _ in range(generations):
        elite = pop[np.argsort(-fit, kind="stable")[:n_elite]]
        par = ga_sat.tournament(rng, fit, 2 * n_pairs)
        c1, c2 = ga.one_point_crossover(rng, pop[par[:n_pairs]], pop[par[n_pairs:]], p_crossover)
        kids = ga_sat.mutate(rng, np.concatenate([c1, c2])[:n_child], n_bits, pm, levels)
        kids[:, :n_bits] = ga_sat.repair(rng, kids[:, :n_bits], m)
        pop = np.concatenate([elite, kids])
        fit = fitness(pop)
        evals += pop_size
        i = int(np.argmax(fit))
        if fit[i] > best_f:
            best, best_f = pop[i].copy(), fit[i]
    b, f = ga_sat.decode_angles(best[None, n_bits:], levels, th, ps, ns)
    return b[0], f[0], best[:nc], best[nc:n_bits], evals


@pytest.mark.parametrize("seed,opts", [(0, {}), (1, dict(pop_size=17, generations=9, n_elite=0)),
                                       (2, dict(pop_size=33, generations=6, n_elite=3, levels=11))])
def test_sat_family_reproduces_the_straight_loop(seed, opts):
    pb = so.sample_problem(np.random.default_rng(seed), n_targets=seed % 2)
    r = ga_sat.solve_ga(pb, np.random.default_rng([seed, 4]), **opts)
    bank, fpa, alpha, beta, evals = _sat_straight(pb, np.random.default_rng([seed, 4]), **opts)
    np.testing.assert_array_equal(r.decision.bank, bank)
    np.testing.assert_array_equal(r.decision.fpa, fpa)
    assert r.decision.scan_cubes == (tuple(np.flatnonzero(alpha)),)
    assert r.decision.scan_targets == (tuple(np.flatnonzero(beta)),)
    assert r.nodes == evals


def _ecm_straight(prob, rng, p, fixed_modes=None):
    """The §4.5 GA written as one loop: (best genes, best objective, history)."""
    n = 2 * prob.S * prob.H + 1
    pm = p.mutation_rate(n)
    lv = p.levels - 1
    pop = rng.integers(0, lv + 1, (p.pop_size, n)) / lv
    pop[:, -1] = rng.integers(0, 2, p.pop_size)

    def fit(P):
        return ga_ecm.evaluate(prob, *ga_ecm.decode(prob, P, fixed_modes))

    f = fit(pop)
    hist = [float(f.min())]
    m = p.pop_size - p.n_elite
    for _ in range(p.generations):
        order = np.argsort(f)
        elite = pop[order[: p.n_elite]]
        a, b = rng.integers(0, p.pop_size, (2, m + 1))
        pa = np.where(f[a] <= f[b], a, b)
        a, b = rng.integers(0, p.pop_size, (2, m + 1))
        pb = np.where(f[a] <= f[b], a, b)
        cx = rng.random(m + 1) < p.p_crossover
        loci = rng.integers(1, n, m + 1)
        mask = (np.arange(n)[None] >= loci[:, None]) & cx[:, None]
        kids = np.where(mask, pop[pb], pop[pa])[:m]
        mut = rng.random((m, n)) < pm
        new = rng.integers(0, lv + 1, (m, n)) / lv
        new[:, -1] = 1.0 - kids[:, -1]
        pop = np.vstack([elite, np.where(mut, new, kids)])
        f = np.concatenate([f[order[: p.n_elite]], fit(pop[p.n_elite:])])
        hist.append(float(f.min()))
    i = int(np.argmin(f))
    return pop[i], float(f[i]), hist


@pytest.fixture(scope="module")
def ecm_problem():
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.missions.ecm_tracking import EcmMission

    m = EcmMission(open_ecm("4.6.1"), 3)
    for t in range(1, 4):
        m.scan(t, True)
    return m.problem(3)


@pytest.mark.parametrize("params,fixed", [(ga_ecm.GAParams(), None),
                                          (ga_ecm.GAParams(pop_size=15, generations=8, n_elite=0, p_mutation=0.3,
                                                           levels=11), None),
                                          (ga_ecm.GAParams(pop_size=21, generations=6, n_elite=3), [False, True, False])])
def test_ecm_family_reproduces_the_straight_loop(ecm_problem, params, fixed):
    fm = None if fixed is None else np.array(fixed)
    genes, obj, hist = ga_ecm.solve(ecm_problem, np.random.default_rng(11), params, fixed_modes=fm)
    g2, o2, h2 = _ecm_straight(ecm_problem, np.random.default_rng(11), params, fm)
    np.testing.assert_array_equal(genes, g2)
    assert obj == o2 and hist == h2


def test_ecm_decision_maker_returns_a_step_result(ecm_problem):
    r = ga_ecm.GADecisionMaker(ga_ecm.GAParams(generations=5))(ecm_problem, np.random.default_rng(2))
    assert isinstance(r, StepResult) and r.status is Status.FEASIBLE and r.sense == "min"
    assert r.nodes == 40 + 5 * 38
    genes = r.stats["genes"]
    bank, fpa, modes = ga_ecm.decode(ecm_problem, genes[None])
    np.testing.assert_array_equal(r.decision.bank, bank[0])
    np.testing.assert_array_equal(r.decision.next_bank, bank[0, :, 0])
    assert r.decision.next_mode == bool(modes[0, 0])
    assert r.objective == pytest.approx(float(ga_ecm.evaluate(ecm_problem, bank, fpa, modes)[0]), rel=1e-12)
    genes2, obj2, _ = ga_ecm.solve(ecm_problem, np.random.default_rng(2), ga_ecm.GAParams(generations=5))
    np.testing.assert_array_equal(genes, genes2)
    assert r.objective == obj2
