"""The GA of §3.5 for the per-step JPPS decision (3.38)/(3.43), one group after another.

The SAT family of the engine ``heuristics.ga`` (loop, tournaments, elitism, bookkeeping there).
Chromosome of group g (§3.5): N_c cube bits, N_d target bits, then 2·N_s^g angle genes
(ϑ̄ then ψ̄ of the group's UAVs) on ``levels`` evenly spaced values of [0, 1] (3.49)–(3.50),
decoded by ϑ = (2ϑ̄ − 1)Θ, ψ = (2ψ̄ − 1)Ψ, so (3.23)–(3.24) hold by construction.

* initial population: random, exactly M ones among the N_c + N_d bits (3.30);
* binary tournament selection (contestants a, then b, each drawn for all parents at once);
  one-point crossover (a random locus over the whole chromosome) with probability P_c, otherwise
  the parents are copied; two children per pair; per-gene mutation with probability P_m (bits
  flipped, angle genes redrawn uniformly on the levels);
* repair (§3.5): surplus ones are cleared at random; missing ones are set at random, so (3.30)
  holds exactly (the thesis only describes the surplus case; filling up is chosen here);
* elitism: the n_elite fittest are copied unchanged (ties by a stable sort), the whole population
  is scored every generation, and the best individual ever seen is returned;
* groups in order (§3.5): group g decides given the decisions of groups < g; the UAVs of later
  groups are taken as flying straight and level (ϑ = ψ = 0, chosen) and their scans are not
  counted while g decides;
* fitness = ``evaluation.sat.evaluate_batch`` (the one evaluator) on the whole step problem.

N_pop, N_gen, P_c, P_m, the number of levels and of elites are not stated in §3.7 (chosen):
N_pop = 64, N_gen = 50, P_c = 0.8, P_m = 1/N_ind, 2 elites, 41 levels.  The decision time is
mostly per generation, so N_gen is the knob for it (``benchmarks.sat.measure_decisions``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.heuristics import ga
from airsurv_opt.result import Status, StepResult


@dataclass(frozen=True)
class GAParams(ga.GAParams):
    """:class:`heuristics.ga.GAParams` with the §3.7 defaults chosen here (module doc)."""

    pop_size: int = 64
    generations: int = 50
    p_crossover: float = 0.8
    p_mutation: float | None = None
    n_elite: int = 2
    levels: int = 41


def repair(rng: np.random.Generator, bits: np.ndarray, m: int) -> np.ndarray:
    """Make every row of ``bits`` (P, n) have exactly m ones: clear surplus / set missing ones at random."""
    bits = bits.copy()
    n = bits.shape[1]
    if n == 0:
        return bits
    bad = np.flatnonzero(bits.sum(1) != m)
    if bad.size == 0:
        return bits
    sub = bits[bad]
    key = rng.random(sub.shape)
    # rank the ones (random order) and keep the first m; rank the zeros and switch on the first (m − count)
    cnt = sub.sum(1, keepdims=True)
    ones_rank = np.argsort(np.argsort(np.where(sub == 1, key, 2.0), axis=1), axis=1)
    zeros_rank = np.argsort(np.argsort(np.where(sub == 0, key, 2.0), axis=1), axis=1)
    sub[(sub == 1) & (ones_rank >= m)] = 0
    sub[(sub == 0) & (zeros_rank < (m - cnt))] = 1
    bits[bad] = sub
    return bits


def init_population(rng: np.random.Generator, n_pop: int, n_bits: int, m: int, n_ang: int, levels: int) -> np.ndarray:
    """(n_pop, n_bits + n_ang) integer genomes with exactly m ones in the bits (3.30)."""
    bits = np.zeros((n_pop, n_bits), dtype=np.int64)
    if n_bits:
        idx = np.argsort(rng.random((n_pop, n_bits)), axis=1)[:, :m]
        np.put_along_axis(bits, idx, 1, axis=1)
    ang = rng.integers(0, levels, (n_pop, n_ang))
    return np.concatenate([bits, ang], axis=1)


def contestants(rng: np.random.Generator, n_pop: int, n_child: int) -> tuple[np.ndarray, np.ndarray]:
    """Tournament contestants for ⌈n_child/2⌉ pairs (two children each): all a's, then all b's."""
    n_pairs = (n_child + 1) // 2
    a = rng.integers(0, n_pop, 2 * n_pairs)
    b = rng.integers(0, n_pop, 2 * n_pairs)
    return a.reshape(2, n_pairs), b.reshape(2, n_pairs)


def tournament(rng: np.random.Generator, fitness: np.ndarray, n: int) -> np.ndarray:
    """Indices of n parents by binary tournament (larger fitness wins)."""
    a = rng.integers(0, fitness.size, n)
    b = rng.integers(0, fitness.size, n)
    return ga.binary_tournament(fitness, a, b)


def mutate(rng: np.random.Generator, pop: np.ndarray, n_bits: int, p_m: float, levels: int) -> np.ndarray:
    """Per-gene mutation: bits flipped, angle genes redrawn on the levels, each with probability p_m."""
    pop = pop.copy()
    hit = rng.random(pop.shape) < p_m
    pop[:, :n_bits] = np.where(hit[:, :n_bits], 1 - pop[:, :n_bits], pop[:, :n_bits])
    new = rng.integers(0, levels, pop[:, n_bits:].shape)
    pop[:, n_bits:] = np.where(hit[:, n_bits:], new, pop[:, n_bits:])
    return pop


def decode_angles(genes: np.ndarray, levels: int, max_bank: float, max_fpa: float,
                  n_members: int) -> tuple[np.ndarray, np.ndarray]:
    """Level indices (P, 2·n_members) → bank, fpa (P, n_members) by the inverse of (3.49)."""
    x = genes / (levels - 1)  # ϑ̄, ψ̄ ∈ [0, 1] (3.50)
    return (2 * x[:, :n_members] - 1) * max_bank, (2 * x[:, n_members:] - 1) * max_fpa  # (3.49)


def group_operators(problem: SatStepProblem, params: GAParams, g: int, bank: np.ndarray, fpa: np.ndarray,
                    alpha: np.ndarray, beta: np.ndarray) -> ga.Operators:
    """The engine's operators for group g, given the decisions (bank, fpa, alpha, beta) of the other groups."""
    nc = so.n_cubes(problem)
    th, ps = so.max_angles(problem.params)
    m = so.scan_count(problem)
    n_bits = nc + so.n_targets(problem) if problem.scanning else 0
    mem = list(problem.groups[g])
    n_ang = 2 * len(mem)
    pm = params.mutation_rate(n_bits + n_ang)
    levels = params.levels

    def fitness(pop):
        P = pop.shape[0]
        b = np.repeat(bank[None], P, 0)
        f = np.repeat(fpa[None], P, 0)
        b[:, mem], f[:, mem] = decode_angles(pop[:, n_bits:], levels, th, ps, len(mem))
        a = np.repeat(alpha[None], P, 0)
        be = np.repeat(beta[None], P, 0)
        if n_bits:
            a[:, g, :] = pop[:, :nc]
            be[:, g, :] = pop[:, nc:n_bits]
        return so.evaluate_batch(problem, b, f, a, be)

    def crossover(rng, pa, pb, n_child):
        c1, c2 = ga.one_point_crossover(rng, pa, pb, params.p_crossover)
        return np.concatenate([c1, c2])[:n_child]

    def repair_bits(rng, kids):
        kids[:, :n_bits] = repair(rng, kids[:, :n_bits], m)
        return kids

    return ga.Operators(
        init=lambda rng, n_pop: init_population(rng, n_pop, n_bits, m, n_ang, levels),
        fitness=fitness, contestants=contestants, crossover=crossover,
        mutate=lambda rng, kids: mutate(rng, kids, n_bits, pm, levels),
        repair=repair_bits, rescore_elites=True, elite_sort="stable")


def solve_ga(problem: SatStepProblem, rng: np.random.Generator, params: GAParams | None = None,
             **options: Any) -> StepResult:
    """GA decision of §3.5 (module doc).  ``params`` (default :class:`GAParams`) with ``options``
    (its field names, e.g. ``generations=20``) replaced.  ``objective`` is 𝓕 of the returned decision
    (``evaluation.sat.evaluate``), ``nodes`` the fitness evaluations."""
    t0 = time.perf_counter()
    params = (params or GAParams()).with_options(**options)
    so.check_problem(problem)
    ns, nc, nd, ng = so.n_uavs(problem), so.n_cubes(problem), so.n_targets(problem), len(problem.groups)
    th, ps = so.max_angles(problem.params)
    n_bits = nc + nd if problem.scanning else 0
    bank, fpa = np.zeros(ns), np.zeros(ns)  # later groups: straight and level (chosen)
    alpha, beta = np.zeros((ng, nc)), np.zeros((ng, nd))
    evals = 0
    for g, members in enumerate(problem.groups):
        mem = list(members)
        res = ga.run(params, group_operators(problem, params, g, bank, fpa, alpha, beta), rng, "max")
        evals += res.evaluations
        best = res.best
        bb, ff = decode_angles(best[None, n_bits:], params.levels, th, ps, len(mem))
        bank[mem], fpa[mem] = bb[0], ff[0]
        if n_bits:
            alpha[g], beta[g] = best[:nc], best[nc:n_bits]
    cubes = tuple(tuple(int(i) for i in np.flatnonzero(alpha[g])) for g in range(ng))
    targets = tuple(tuple(int(i) for i in np.flatnonzero(beta[g])) for g in range(ng))
    dec = SatDecision(bank=bank, fpa=fpa, scan_cubes=cubes, scan_targets=targets)
    obj = float(so.evaluate(problem, dec))
    return StepResult(status=Status.FEASIBLE, decision=dec, objective=obj, time_s=time.perf_counter() - t0,
                      sense="max", nodes=evals)
