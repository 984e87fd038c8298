"""Exact-per-pattern RHC for (4.30): enumerate the mode patterns; per pattern a coarse global stage,
IPOPT multistart and a compass-search polish of the path NLP.

(4.30) fixes u_{k+2..k+H−1} = 1 and u_{k+H} = 1 − u_{k+1}, so only two mode patterns exist;
for each the problem is a continuous NLP in the 2SH path controls with the box (4.5)–(4.6).
Per pattern (``solve``): (1) a deterministic coarse global stage over the 2SH angles — the
constant-control grid, all per-step bank sequences on {−Θ, 0, Θ}, 512 scrambled-Sobol points —
scored in one batch by the numpy evaluator; (2) IPOPT (CasADi, exact derivatives of
``models.rhc_ecm``) from the 4 best mutually distinct coarse points; (3) a compass-search polish
of the 2 best distinct plans (the objective has kinks — FOV and P_d branches — and flat directions where
IPOPT stalls).  The decision is the best point over both patterns, scored by the one numpy
evaluator.

This is a *multistart local* method: the objective is nonconvex and piecewise smooth (FOV
and P_d branches), so IPOPT proves only local optimality and the result's status is ``feasible``
(``solve.ecm_scip`` computes a certified lower bound of the step).  ``sampled_global_check``
compares the result with a dense random sample and a long GA run on the same step (a statistical
check, not a certificate).

Each IPOPT solve is capped by iterations only (``IPOPT_MAX_ITER`` = 20; the loop is real time, T = 1 s,
with up to 8 solves per decision), so a decision does not depend on the machine's speed or load: the
same step gives the same plan on any machine.  (Until 2026-12 a CPU-time cap of 0.05 s per solve was used
with 100 iterations; 20 iterations take about as long on this machine — measured on 24 sampled steps of
§4.6.1/§4.6.2: same objective to ≤ 2e-6 relative, same first mode on all of them.)  A CPU cap is still
accepted (``ipopt_max_cpu_s``) for experiments; it makes the result load-dependent.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable
from functools import lru_cache

import casadi as ca
import numpy as np

from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate, mode_patterns
from airsurv_opt.models import rhc_ecm
from airsurv_opt.result import Status, StepResult

IPOPT_MAX_CPU_S = None  # s of CPU per IPOPT solve (None: no CPU cap — the decisions are load-independent)
IPOPT_MAX_ITER = 20  # iterations per IPOPT solve (the deterministic work limit)

_SOLVERS: dict = {}


def _solver(prob: StepProblem, max_iter: int, max_cpu_s: float | None):
    """IPOPT on the CasADi objective of ``models.rhc_ecm`` (one per problem shape and caps)."""
    f = rhc_ecm.function_for(prob)
    key = (id(f), max_iter, max_cpu_s)
    if key not in _SOLVERS:
        z = ca.SX.sym("z", f.size1_in(0))
        p = ca.SX.sym("p", f.size1_in(1) + 1)  # last entry: objective scale (the best start's |objective|)
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": int(max_iter),
                "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6}
        if max_cpu_s is not None:
            opts["ipopt.max_cpu_time"] = float(max_cpu_s)
        _SOLVERS[key] = ca.nlpsol("jppaps", "ipopt", {"x": z, "p": p, "f": f(z, p[:-1]) / p[-1]}, opts)
    return _SOLVERS[key]


@lru_cache(maxsize=8)
def _sobol_unit(d: int, n: int) -> np.ndarray:
    """n deterministic space-filling points of [0, 1]^d (scrambled Sobol, fixed seed)."""
    from scipy.stats import qmc

    return qmc.Sobol(d, scramble=True, seed=12345).random(n)


def coarse_candidates(prob: StepProblem, n_sobol: int = 512) -> np.ndarray:
    """The coarse global stage over the 2SH angles, before IPOPT: (C, 2SH) z-vectors —
    the constant-control grid (bank 5 levels × flight path 3 levels per UAV, (15)^S points),
    every per-step bank sequence on {−Θ, 0, Θ} with level flight (3^{SH}), and ``n_sobol``
    scrambled-Sobol points of the whole box (4.5)–(4.6)."""
    S, H = prob.S, prob.H
    per = np.array([(b, f) for b in np.linspace(-prob.max_bank, prob.max_bank, 5)
                    for f in np.linspace(-prob.max_fpa, prob.max_fpa, 3)])
    combos = np.array(list(itertools.product(range(len(per)), repeat=S)))
    g_b = np.repeat(per[combos, 0][:, :, None], H, 2)
    g_f = np.repeat(per[combos, 1][:, :, None], H, 2)
    Z = [np.concatenate([g_b.reshape(len(combos), -1), g_f.reshape(len(combos), -1)], 1)]
    if 3 ** (S * H) <= 6561:
        lv = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=S * H))) * prob.max_bank
        Z.append(np.concatenate([lv, np.zeros_like(lv)], 1))
    if n_sobol:
        u = _sobol_unit(2 * S * H, n_sobol)
        hi = np.concatenate([np.full(S * H, prob.max_bank), np.full(S * H, prob.max_fpa)])
        Z.append((2 * u - 1) * hi)
    return np.vstack(Z)


def _score(prob: StepProblem, Z, modes) -> np.ndarray:
    S, H = prob.S, prob.H
    Z = np.atleast_2d(Z)
    return evaluate(prob, Z[:, : S * H].reshape(-1, S, H), Z[:, S * H:].reshape(-1, S, H),
                    np.broadcast_to(modes, (Z.shape[0], H)))


def pattern_search(prob: StepProblem, modes: np.ndarray, z: np.ndarray, f: float, lb: np.ndarray, ub: np.ndarray,
                   step: float = 0.05, min_step: float = 1e-5, max_iter: int = 60) -> tuple[np.ndarray, float]:
    """Derivative-free polish (compass search) of one plan with the numpy evaluator: every iteration
    scores the 2·2SH axis moves of relative size ``step`` in one batch, moves to the best improving
    one or halves the step.  IPOPT's exact-derivative steps stall at the kinks of (4.33)–(4.35)
    and on the flat directions (controls of steps whose mode is passive); the compass search does not."""
    n = z.size
    span = ub - lb
    E = np.vstack([np.eye(n), -np.eye(n)])
    for _ in range(max_iter):
        if step < min_step:
            break
        C = np.clip(z[None] + step * span[None] * E, lb, ub)
        fc = _score(prob, C, modes)
        i = int(np.argmin(fc))
        if fc[i] < f - 1e-12 * max(1.0, abs(f)):
            z, f = C[i], float(fc[i])
            step *= 1.5
        else:
            step *= 0.5
    return z, f


def solve(prob: StepProblem, rng: np.random.Generator | None = None, n_starts: int = 4, n_random: int = 0,
          extra_starts: Iterable[tuple[np.ndarray, np.ndarray]] | None = None, n_sobol: int = 512,
          polish: bool = True, n_polish: int = 2, ipopt_max_iter: int = IPOPT_MAX_ITER,
          ipopt_max_cpu_s: float | None = IPOPT_MAX_CPU_S) -> StepResult:
    """Best plan over both mode patterns of (4.30), as a ``feasible`` :class:`StepResult` (no bound).

    Per pattern: (1) coarse global stage — ``coarse_candidates`` scored by the numpy evaluator;
    (2) IPOPT (exact derivatives of ``models.rhc_ecm``) from the ``n_starts`` best coarse points
    that are mutually apart (plus ``n_random`` uniform points and ``extra_starts``);
    (3) compass-search polish (``pattern_search``) of the ``n_polish`` best distinct plans.  Every candidate
    is re-scored by the one numpy evaluator and the best is returned.  IPOPT caps per solve:
    ``ipopt_max_iter`` iterations (the default cap: deterministic), ``ipopt_max_cpu_s`` s of CPU (None, the
    default: no CPU cap; a number makes the result load-dependent).
    ``stats``: ``per_pattern`` (best objective per pattern, in the order of ``mode_patterns``) and ``n_solves``."""
    t0 = time.perf_counter()
    S, H = prob.S, prob.H
    solver = _solver(prob, ipopt_max_iter, ipopt_max_cpu_s)
    lb = np.concatenate([np.full(S * H, -prob.max_bank), np.full(S * H, -prob.max_fpa)])  # (4.5)-(4.6)
    ub = -lb
    coarse = coarse_candidates(prob, n_sobol)
    best, per_pattern, n_solves = None, [], 0
    for modes in mode_patterns(H):
        aj = anti_jamming_available(modes[None], prob.L, prob.passive_now)[0]
        p = rhc_ecm.pack(prob, modes, aj)
        fc = _score(prob, coarse, modes)
        order = np.argsort(fc)
        starts = []
        for i in order:  # best coarse points, at least 10 % of the box apart
            if all(np.max(np.abs(coarse[i] - coarse[j]) / (ub - lb)) > 0.1 for j in starts):
                starts.append(int(i))
            if len(starts) >= n_starts:
                break
        p = np.append(p, max(abs(float(fc[order[0]])), 1.0))
        Z0 = [coarse[i] for i in starts]
        if rng is not None:
            Z0 += [rng.uniform(lb, ub) for _ in range(n_random)]
        if extra_starts:
            Z0 += [rhc_ecm.controls_to_z(b, f) for b, f in extra_starts]
        cand = [coarse[order[0]]]
        for z0 in Z0:
            sol = solver(x0=z0, p=p, lbx=lb, ubx=ub)
            n_solves += 1
            cand.append(np.clip(np.array(sol["x"]).ravel(), lb, ub))
            cand.append(z0)
        Z = np.array(cand)
        obj = _score(prob, Z, modes)  # the single evaluator
        i = int(np.argmin(obj))
        z, f = Z[i], float(obj[i])
        if polish:  # polish the best n_polish mutually distinct plans, keep the best
            picked = []
            for j in np.argsort(obj):
                if all(np.max(np.abs(Z[j] - Z[m]) / (ub - lb)) > 0.02 for m in picked):
                    picked.append(int(j))
                if len(picked) >= n_polish:
                    break
            for j in picked:
                zj, fj = pattern_search(prob, modes, Z[j], float(obj[j]), lb, ub)
                if fj < f:
                    z, f = zj, fj
        per_pattern.append(f)
        if best is None or f < best[0]:
            best = (f, z, modes.copy())
    f, z, modes = best
    bank, fpa = rhc_ecm.z_to_controls(z, S, H)
    return StepResult(status=Status.FEASIBLE, decision=Decision(bank=bank, fpa=fpa, mode=modes), objective=f,
                      time_s=time.perf_counter() - t0, sense="min",
                      stats={"per_pattern": per_pattern, "n_solves": n_solves})


def sampled_global_check(prob: StepProblem, exact: StepResult, rng: np.random.Generator, n_samples: int = 20000,
                         ga_pop: int = 200, ga_gen: int = 100) -> dict:
    """Sampled global verification of one step (a statistical check, not a certificate): the best of
    ``n_samples`` uniform random candidates (half per pattern) and of a long GA run (``ga_pop`` ×
    ``ga_gen``) vs the exact objective.  ``rel_margin`` = (best sampled − exact)/|exact| (≥ 0: no
    sampled point beats the exact plan)."""
    from airsurv_opt.heuristics.ga_ecm import GAParams
    from airsurv_opt.heuristics.ga_ecm import solve as ga_solve

    S, H = prob.S, prob.H
    bank = rng.uniform(-prob.max_bank, prob.max_bank, (n_samples, S, H))
    fpa = rng.uniform(-prob.max_fpa, prob.max_fpa, (n_samples, S, H))
    modes = mode_patterns(H)[np.arange(n_samples) % 2]
    best = float("inf")
    for c in range(0, n_samples, 2000):
        best = min(best, float(evaluate(prob, bank[c:c + 2000], fpa[c:c + 2000], modes[c:c + 2000]).min()))
    ga_best = float("inf")
    if ga_gen:
        ga_best = ga_solve(prob, rng, GAParams(pop_size=ga_pop, generations=ga_gen, levels=1001))[1]
    sb = min(best, ga_best)
    return {"sample_best": best, "long_ga_best": ga_best, "exact": exact.objective,
            "exact_le_sample": exact.objective <= sb + 1e-9 * max(1.0, abs(sb)),
            "rel_margin": (sb - exact.objective) / max(abs(exact.objective), 1e-9)}


class ExactDecisionMaker:
    """JPPAPS-exact: the best multistart-IPOPT plan over the mode patterns (``solve``); the mission flies
    its first step.  ``ipopt_max_iter`` / ``ipopt_max_cpu_s``: the IPOPT caps of ``solve``."""

    def __init__(self, n_starts: int = 4, n_random: int = 0, ipopt_max_iter: int = IPOPT_MAX_ITER,
                 ipopt_max_cpu_s: float | None = IPOPT_MAX_CPU_S):
        self.n_starts, self.n_random = n_starts, n_random
        self.ipopt_max_iter, self.ipopt_max_cpu_s = ipopt_max_iter, ipopt_max_cpu_s

    def __call__(self, prob: StepProblem, rng: np.random.Generator) -> StepResult:
        return solve(prob, rng, self.n_starts, self.n_random, ipopt_max_iter=self.ipopt_max_iter,
                     ipopt_max_cpu_s=self.ipopt_max_cpu_s)
