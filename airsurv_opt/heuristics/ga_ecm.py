"""GA of §4.5 for the per-step JPPAPS problem (4.30).

The ECM family of the engine ``heuristics.ga`` (loop, tournaments, elitism, bookkeeping there).
Chromosome: 2SH continuous genes in [0, 1] — bank angles then flight-path angles of the S UAVs
for the H steps, mapped by (4.31)–(4.32) (ϑ = (2ϑ̄ − 1)Θ, ψ = (2ψ̄ − 1)Ψ) — and one mode bit
u_{k+1}; the rest of the mode sequence follows from (4.30).  Continuous genes are drawn from
``levels`` evenly spaced values (§4.5 "divided into evenly spaced numbers").

* binary tournament selection: for each parent side, both contestant arrays drawn at once;
  n_child + 1 pairs are drawn and one child is made per pair (the last one is dropped);
* one-point crossover with probability P_c (the child starts as its first parent), per-gene
  mutation with probability P_m (bit flipped, continuous gene redrawn uniformly on the levels);
* elitism of the ``n_elite`` best (they keep their fitness; only the children are scored);
* fitness = objective of (4.30), minimised, by the vectorized numpy evaluator
  ``evaluation.ecm.evaluate`` (one batched call per generation); the best of the final
  population is returned.

Defaults (chosen here; the thesis gives no numbers): N_pop = 40, N_gen = 25, P_c = 0.9,
P_m = 1/(2SH+1), 2 elites, 101 levels.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate, mode_patterns
from airsurv_opt.heuristics import ga
from airsurv_opt.result import Status, StepResult


@dataclass(frozen=True)
class GAParams(ga.GAParams):
    """:class:`heuristics.ga.GAParams` with the Chapter 4 defaults chosen here (module doc)."""

    pop_size: int = 40
    generations: int = 25
    p_crossover: float = 0.9
    p_mutation: float | None = None
    n_elite: int = 2
    levels: int = 101


def decode(prob: StepProblem, genes: np.ndarray,
           fixed_modes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chromosomes (C, 2SH+1) → bank, fpa (C, S, H) by (4.31) inverted, modes (C, H) by (4.30)
    (``fixed_modes`` (H,): that mode sequence for every chromosome, the mode bit ignored)."""
    S, H = prob.S, prob.H
    C = genes.shape[0]
    g = genes[:, : 2 * S * H].reshape(C, 2, S, H)
    bank = (2 * g[:, 0] - 1) * prob.max_bank  # (4.31)
    fpa = (2 * g[:, 1] - 1) * prob.max_fpa  # (4.31)
    if fixed_modes is not None:
        return bank, fpa, np.broadcast_to(np.asarray(fixed_modes, dtype=bool), (C, H))
    modes = mode_patterns(H)[(genes[:, -1] > 0.5).astype(int)]  # (4.30): row 1 = u_{k+1} = 1
    return bank, fpa, modes


def encode(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray, mode: bool) -> np.ndarray:
    """bank, fpa (S, H) and the mode bit u_{k+1} → one chromosome (2SH+1,)."""
    gb = (np.asarray(bank) / prob.max_bank + 1) / 2  # (4.31)
    gf = (np.asarray(fpa) / prob.max_fpa + 1) / 2  # (4.31)
    return np.concatenate([np.clip(gb, 0, 1).ravel(), np.clip(gf, 0, 1).ravel(), [float(mode)]])  # (4.32)


def operators(prob: StepProblem, params: GAParams, fixed_modes: np.ndarray | None = None) -> ga.Operators:
    """The engine's operators for one step problem (``fixed_modes``: see :func:`decode`)."""
    n = 2 * prob.S * prob.H + 1
    pm = params.mutation_rate(n)
    lv = params.levels - 1

    def draw(rng, shape):
        return rng.integers(0, lv + 1, shape) / lv

    def init(rng, n_pop):
        pop = draw(rng, (n_pop, n))
        pop[:, -1] = rng.integers(0, 2, n_pop)
        return pop

    def contestants(rng, n_pop, n_child):
        a1, b1 = rng.integers(0, n_pop, (2, n_child + 1))  # first parents' tournaments
        a2, b2 = rng.integers(0, n_pop, (2, n_child + 1))  # second parents'
        return np.stack([a1, a2]), np.stack([b1, b2])

    def crossover(rng, pa, pb, n_child):
        return ga.one_point_crossover(rng, pa, pb, params.p_crossover)[0][:n_child]

    def mutate(rng, kids):
        hit = rng.random(kids.shape) < pm
        new = draw(rng, kids.shape)
        new[:, -1] = 1.0 - kids[:, -1]  # bit flip
        return np.where(hit, new, kids)

    return ga.Operators(init=init, fitness=lambda pop: evaluate(prob, *decode(prob, pop, fixed_modes)),
                        contestants=contestants, crossover=crossover, mutate=mutate, repair=None,
                        # ties (e.g. chromosomes that differ only in the mode bit ignored under fixed_modes)
                        # are ranked by numpy's default sort
                        rescore_elites=False, elite_sort="quicksort")


def run(prob: StepProblem, rng: np.random.Generator, params: GAParams = GAParams(),
        fixed_modes: np.ndarray | None = None) -> ga.GAResult:
    """The engine's full result for one step problem."""
    return ga.run(params, operators(prob, params, fixed_modes), rng, "min")


def solve(prob: StepProblem, rng: np.random.Generator, params: GAParams = GAParams(),
          fixed_modes: np.ndarray | None = None) -> tuple[np.ndarray, float, list[float]]:
    """Returns (best genes, best objective, history of best objectives): the best of the final
    population and the population's best after every generation.  ``fixed_modes`` (H,): path
    planning only, for that mode sequence (the baselines' independent path planning)."""
    res = run(prob, rng, params, fixed_modes)
    genes, obj = res.population_best()
    return genes, obj, res.history


class GADecisionMaker:
    """JPPAPS-GA: the best chromosome's plan; the mission flies its first step."""

    def __init__(self, params: GAParams = GAParams()):
        self.params = params

    def __call__(self, prob: StepProblem, rng: np.random.Generator) -> StepResult:
        t0 = time.perf_counter()
        res = run(prob, rng, self.params)
        genes, obj = res.population_best()
        bank, fpa, modes = decode(prob, genes[None])
        return StepResult(status=Status.FEASIBLE,
                          decision=Decision(bank=bank[0], fpa=fpa[0], mode=modes[0]),
                          objective=obj, time_s=time.perf_counter() - t0, sense="min", nodes=res.evaluations,
                          stats={"genes": genes})
