"""One generational GA engine for the receding-horizon GAs: §3.5 (search and track) and §4.5 (ECM).

The engine (:func:`run`) owns what both GAs share: parameter validation (:class:`GAParams`), the
generational loop, binary tournament selection, elitism, the best-individual bookkeeping and the
count of fitness evaluations.  A family supplies its encoding and operators as :class:`Operators`:
initial population, fitness (decode + the family's evaluator), how the tournaments' contestants
are drawn, crossover, mutation and an optional repair.  :func:`one_point_crossover` is the
crossover of both families (§3.5, §4.5: "a locus is randomly chosen and the subsequences ... are
exchanged"; with probability P_c, otherwise the parents are copied).

One generation, with n_child = pop_size − n_elite:

1. rank the population by fitness; the ``n_elite`` fittest are copied unchanged (elitism);
2. binary tournaments pick the parent pairs (the fitter of two contestants wins; ties go to the
   first), crossover makes n_child children, then mutation, then repair;
3. the new population is elites + children; the children are scored, and the elites again when
   the family asks (``rescore_elites``; else their fitness is kept).

``sense`` is "max" or "min"; internally the engine ranks by a key where larger is better (the
fitness, or its negation for "min").  The engine draws nothing itself: every random draw is made
by the family's operators from the ``numpy.random.Generator`` passed in, in the loop's order
(init; then per generation contestants, crossover, mutation, repair), so a seeded run is
reproducible draw for draw.

The loop is written here rather than taken from pymoo's GA: pymoo seeds itself from an integer
(no passed Generator) and draws tournaments and crossover loci with its own streams, so the
families' seeded results could not be kept; and its per-generation machinery alone, on a trivial
fitness, costs more than the whole < 100 ms budget of a 50-generation decision repeated every step.
"""

from __future__ import annotations

import dataclasses
import operator
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from airsurv_opt.errors import ParameterError

SENSES = ("max", "min")


@dataclass(frozen=True)
class GAParams:
    """GA parameters (one naming for every family; each family subclasses it with its defaults).

    ``p_mutation`` None: 1 / chromosome length (:meth:`mutation_rate`); ``levels``: number of
    evenly spaced values a continuous gene takes on [0, 1].
    """

    pop_size: int
    generations: int
    p_crossover: float
    p_mutation: float | None
    n_elite: int
    levels: int

    def __post_init__(self):
        _check_int("pop_size", self.pop_size, 2)
        _check_int("generations", self.generations, 0)
        _check_int("levels", self.levels, 2)
        _check_int("n_elite", self.n_elite, 0)
        if self.n_elite >= self.pop_size:
            raise ParameterError(f"n_elite must be < pop_size ({self.pop_size}), got {self.n_elite!r}")
        _check_probability("p_crossover", self.p_crossover)
        if self.p_mutation is not None:
            _check_probability("p_mutation", self.p_mutation)

    def mutation_rate(self, length: int) -> float:
        """P_m per gene: ``p_mutation``, or 1 / ``length`` when it is None."""
        return 1.0 / length if self.p_mutation is None else self.p_mutation

    def with_options(self, **options: Any) -> "GAParams":
        """A copy with the given fields replaced (validated); an unknown name is a ParameterError."""
        names = [f.name for f in dataclasses.fields(self)]
        for key in options:
            if key not in names:
                raise ParameterError(f"unknown GA option {key!r} (expected one of {', '.join(names)})")
        return dataclasses.replace(self, **options)


def _check_int(name: str, value, minimum: int) -> None:
    try:
        ok = not isinstance(value, bool) and operator.index(value) >= minimum
    except TypeError:
        ok = False
    if not ok:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _check_probability(name: str, value) -> None:
    try:
        ok = not isinstance(value, bool) and 0.0 <= float(value) <= 1.0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ParameterError(f"{name} must be a probability in [0, 1], got {value!r}")


@dataclass(frozen=True)
class Operators:
    """A family's encoding and operators (arrays: one chromosome per row).

    * ``init(rng, pop_size)`` → initial population (pop_size, L);
    * ``fitness(pop)`` → fitness (C,) of the rows of ``pop`` (C, L);
    * ``contestants(rng, pop_size, n_child)`` → integer arrays a, b of shape (2, n_pairs): the
      tournament for parent side s (0 or 1) of pair j is a[s, j] against b[s, j];
    * ``crossover(rng, pa, pb, n_child)`` → n_child children (n_child, L) of the parent pairs (rows);
    * ``mutate(rng, kids)`` → mutated children; ``repair(rng, kids)`` → repaired children (None: no repair);
    * ``rescore_elites``: score the whole new population (else only the children);
    * ``elite_sort``: the ``numpy.argsort`` kind that ranks the population (it decides ties).
    """

    init: Callable[[np.random.Generator, int], np.ndarray]
    fitness: Callable[[np.ndarray], np.ndarray]
    contestants: Callable[[np.random.Generator, int, int], tuple[np.ndarray, np.ndarray]]
    crossover: Callable[[np.random.Generator, np.ndarray, np.ndarray, int], np.ndarray]
    mutate: Callable[[np.random.Generator, np.ndarray], np.ndarray]
    repair: Callable[[np.random.Generator, np.ndarray], np.ndarray] | None = None
    rescore_elites: bool = False
    elite_sort: str = "stable"


@dataclass(frozen=True)
class GAResult:
    """Outcome of :func:`run`.

    ``best``/``best_fitness``: the best individual ever scored (the first one to reach that value);
    ``population``/``fitness``: the final population; ``history``: the best fitness of the
    population after initialisation and after every generation; ``evaluations``: rows scored.
    """

    best: np.ndarray
    best_fitness: float
    population: np.ndarray
    fitness: np.ndarray
    history: list[float]
    evaluations: int
    sense: str

    def population_best(self) -> tuple[np.ndarray, float]:
        """The fittest of the final population (the first of equals).  With n_elite ≥ 1 its fitness
        is ``best_fitness`` (the elites keep theirs), though it may be another individual of equal fitness."""
        i = int(np.argmax(_key(self.fitness, self.sense)))
        return self.population[i].copy(), float(self.fitness[i])


def _key(fitness: np.ndarray, sense: str) -> np.ndarray:
    """Larger is better (negation is exact, so comparisons and ranks equal those of "min" on the fitness)."""
    return fitness if sense == "max" else -fitness


def binary_tournament(key: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Winners of the binary tournaments a[i] vs b[i] by ``key`` (larger is better; ties: a)."""
    return np.where(key[a] >= key[b], a, b)


def one_point_crossover(rng: np.random.Generator, pa: np.ndarray, pb: np.ndarray,
                        p_c: float) -> tuple[np.ndarray, np.ndarray]:
    """One-point crossover of the parent pairs (rows of pa, pb) with probability p_c, else copies.

    Draws: whether each pair crosses (uniform < p_c), then each pair's locus in 1..L−1; the genes
    from the locus on are exchanged.  Returns both children (c1 starts as pa, c2 as pb).
    """
    n, L = pa.shape
    c1, c2 = pa.copy(), pb.copy()
    if L < 2:
        return c1, c2
    do = rng.random(n) < p_c
    locus = rng.integers(1, L, n)
    tail = (np.arange(L)[None, :] >= locus[:, None]) & do[:, None]
    c1[tail], c2[tail] = pb[tail], pa[tail]
    return c1, c2


def run(params: GAParams, ops: Operators, rng: np.random.Generator, sense: str = "max") -> GAResult:
    """The generational GA (module doc) with the family's ``ops``, seeded by ``rng``."""
    if sense not in SENSES:
        raise ParameterError(f"sense must be one of {', '.join(SENSES)}, got {sense!r}")
    n_pop, n_elite = params.pop_size, params.n_elite
    n_child = n_pop - n_elite
    pop = ops.init(rng, n_pop)
    fit = ops.fitness(pop)
    evaluations = pop.shape[0]
    key = _key(fit, sense)
    i = int(np.argmax(key))
    best, best_key, best_fit = pop[i].copy(), key[i], fit[i]
    history = [float(fit[i])]
    for _ in range(params.generations):
        elite_idx = np.argsort(-key, kind=ops.elite_sort)[:n_elite]  # ranking by fitness; elitism
        a, b = ops.contestants(rng, n_pop, n_child)
        ia, ib = binary_tournament(key, a, b)
        kids = ops.crossover(rng, pop[ia], pop[ib], n_child)
        kids = ops.mutate(rng, kids)
        if ops.repair is not None:
            kids = ops.repair(rng, kids)
        pop = np.concatenate([pop[elite_idx], kids])
        if ops.rescore_elites:
            fit = ops.fitness(pop)
            evaluations += pop.shape[0]
        else:
            fit = np.concatenate([fit[elite_idx], ops.fitness(kids)])
            evaluations += kids.shape[0]
        key = _key(fit, sense)
        i = int(np.argmax(key))
        if key[i] > best_key:  # strict: the first individual to reach the best value is kept
            best, best_key, best_fit = pop[i].copy(), key[i], fit[i]
        history.append(float(fit[i]))
    return GAResult(best=best, best_fitness=float(best_fit), population=pop, fitness=fit, history=history,
                    evaluations=int(evaluations), sense=sense)
