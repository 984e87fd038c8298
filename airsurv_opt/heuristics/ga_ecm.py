"""GA of §4.5 for the per-step JPPAPS problem (4.30).

Chromosome: 2SH continuous genes in [0, 1] — bank angles then flight-path angles of the S
UAVs for the H steps, mapped by (4.31)–(4.32) (ϑ = (2ϑ̄ − 1)Θ, ψ = (2ψ̄ − 1)Ψ) — and one
mode bit u_{k+1}; the rest of the mode sequence follows from (4.30).  Continuous genes are
drawn from ``levels`` evenly spaced values (§4.5 "divided into evenly spaced numbers").
Binary tournament selection, one-point crossover with probability P_c, per-gene mutation
with probability P_m (bit flipped, continuous gene redrawn uniformly), elitism of the
``n_elite`` best.  Fitness = −objective of (4.30), evaluated by the vectorized numpy
evaluator ``evaluation.ecm.evaluate`` (one batched call per generation).

Defaults (chosen here; the thesis gives no numbers): N_pop = 40, N_gen = 25, P_c = 0.9,
P_m = 1/(2SH+1), 2 elites, 101 levels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate, mode_patterns


@dataclass
class GAParams:
    n_pop: int = 40
    n_gen: int = 25
    p_c: float = 0.9
    p_m: float | None = None
    n_elite: int = 2
    levels: int = 101


def decode(prob: StepProblem, genes: np.ndarray, fixed_modes=None):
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


def encode(prob: StepProblem, bank, fpa, mode: bool) -> np.ndarray:
    gb = (np.asarray(bank) / prob.max_bank + 1) / 2  # (4.31)
    gf = (np.asarray(fpa) / prob.max_fpa + 1) / 2  # (4.31)
    return np.concatenate([np.clip(gb, 0, 1).ravel(), np.clip(gf, 0, 1).ravel(), [float(mode)]])  # (4.32)


def solve(prob: StepProblem, rng: np.random.Generator, params: GAParams = GAParams(), fixed_modes=None):
    """Returns (best genes, best objective, history of best objectives).  ``fixed_modes`` (H,): path
    planning only, for that mode sequence (the baselines' independent path planning)."""
    S, H = prob.S, prob.H
    n = 2 * S * H + 1
    pm = 1.0 / n if params.p_m is None else params.p_m
    lv = params.levels - 1

    def draw(shape):
        return rng.integers(0, lv + 1, shape) / lv

    pop = draw((params.n_pop, n))
    pop[:, -1] = rng.integers(0, 2, params.n_pop)

    def fit(P):
        return evaluate(prob, *decode(prob, P, fixed_modes))

    f = fit(pop)
    hist = [float(f.min())]
    for _ in range(params.n_gen):
        order = np.argsort(f)
        elite = pop[order[: params.n_elite]]
        m = params.n_pop - params.n_elite
        a, b = rng.integers(0, params.n_pop, (2, m + 1))
        pa = np.where(f[a] <= f[b], a, b)  # binary tournament
        a, b = rng.integers(0, params.n_pop, (2, m + 1))
        pb = np.where(f[a] <= f[b], a, b)
        kids = pop[pa].copy()
        other = pop[pb]
        cx = rng.random(m + 1) < params.p_c
        loci = rng.integers(1, n, m + 1)
        mask = (np.arange(n)[None] >= loci[:, None]) & cx[:, None]  # one-point crossover
        kids = np.where(mask, other, kids)[:m]
        mut = rng.random((m, n)) < pm
        new = draw((m, n))
        new[:, -1] = 1.0 - kids[:, -1]  # bit flip
        kids = np.where(mut, new, kids)
        pop = np.vstack([elite, kids])
        f = np.concatenate([f[order[: params.n_elite]], fit(kids)])
        hist.append(float(f.min()))
    i = int(np.argmin(f))
    return pop[i], float(f[i]), hist


class GADecisionMaker:
    """JPPAPS-GA: decision for k+1 = first step of the best chromosome."""

    def __init__(self, params: GAParams = GAParams()):
        self.params = params

    def __call__(self, prob: StepProblem, k: int, rng: np.random.Generator):
        genes, obj, _ = solve(prob, rng, self.params)
        bank, fpa, modes = decode(prob, genes[None])
        return Decision(bank=bank[0, :, 0], fpa=fpa[0, :, 0], mode=bool(modes[0, 0]), objective=obj,
                        info={"genes": genes})
