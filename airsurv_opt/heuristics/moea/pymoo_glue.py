"""The problem-specific parts plugged into pymoo 0.6.2: Problem, Sampling, Crossover,
Mutation, Repair, duplicate elimination and the thesis's termination (§2.6.2).

Individuals carry one object-typed variable, a :class:`Plan`. The Problem is pymoo's
vectorised ``Problem``: ``_evaluate`` receives the whole population and scores it with
the one evaluator (:func:`airsurv_opt.evaluation.coverage.score`) in one pass.
pymoo minimises, so F = -(selected objectives); G = number of violated constraints
(always 0 with these operators; it makes pymoo's constrained dominance (§2.5.5)
apply if ever not).
"""

from __future__ import annotations

import numpy as np
from pymoo.core.crossover import Crossover
from pymoo.core.duplicate import HashDuplicateElimination
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.sampling import Sampling
from pymoo.core.termination import Termination

from airsurv_opt.evaluation.coverage import flatten, score, weighted_sum
from airsurv_opt.heuristics.moea.chromosome import Context, random_plan
from airsurv_opt.heuristics.moea.operators import crossover, mutate, repair

OBJ_INDEX = {"f1": 0, "f2": 1, "f3": 2, "f4": 3, "ws": 4}


class CoverageProblem(Problem):
    def __init__(self, ctx: Context, objectives: tuple[str, ...] = ("f1", "f2", "f3"), weights=None):
        self.ctx = ctx
        self.objectives = objectives
        self.weights = weights
        super().__init__(n_var=1, n_obj=len(objectives), n_ieq_constr=1, vtype=object)

    def _evaluate(self, X, out, *args, **kwargs):
        plans = [x[0] for x in X]
        r = score(self.ctx.inst, flatten(plans))
        ws = weighted_sum(self.ctx.inst, r["f1"], r["f2"], r["f3"], self.weights)  # (2.36)
        cols = {"f1": r["f1"], "f2": r["f2"], "f3": r["f3"], "f4": -r["f4"], "ws": ws}
        out["F"] = -np.column_stack([cols[o] for o in self.objectives])
        out["G"] = r["n_bad"].astype(float)[:, None]
        out["OBJ"] = np.column_stack([r["f1"], r["f2"], r["f3"], r["f4"], ws])


class PlanSampling(Sampling):
    def _do(self, problem, n_samples, *args, random_state=None, **kwargs):
        X = np.empty((n_samples, 1), dtype=object)
        for k in range(n_samples):
            X[k, 0] = random_plan(problem.ctx, random_state)
        return X


class PlanCrossover(Crossover):
    """With p_c the path-wise crossover; otherwise copies, marked for mutation."""

    def __init__(self):
        super().__init__(n_parents=2, n_offsprings=2, prob=1.0)

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        ctx = problem.ctx
        _, n_matings, _ = X.shape
        Y = np.empty((2, n_matings, 1), dtype=object)
        for k in range(n_matings):
            a, b = X[0, k, 0], X[1, k, 0]
            if random_state.random() < ctx.p_c:
                c1, c2 = crossover(ctx, a, b, random_state)
                c1.crossed = c2.crossed = True
            else:
                c1, c2 = a.copy(), b.copy()
            Y[0, k, 0], Y[1, k, 0] = c1, c2
        return Y


class PlanMutation(Mutation):
    """Algorithm 2 on the offspring the crossover did not produce (§2.5.5)."""

    def __init__(self):
        super().__init__(prob=1.0)

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        ctx = problem.ctx
        Y = np.empty_like(X)
        for k in range(len(X)):
            p = X[k, 0]
            if ctx.mutate and not p.crossed:
                q = mutate(ctx, p, random_state)
            else:
                q = p
            q.crossed = False
            Y[k, 0] = repair(ctx, q, random_state)
        return Y


class PlanRepair(Repair):
    """Deterministic part of the repair (no generator here): drop flights that break
    (2.16)/(2.19). The tail filling runs inside the mutation, which has the generator."""

    def _do(self, problem, X, **kwargs):
        for k in range(len(X)):
            repair(problem.ctx, X[k, 0], None)
        return X


def _plan_hash(x):
    if isinstance(x, int):
        return x
    return x.X[0].key()


def duplicate_elimination() -> HashDuplicateElimination:
    return HashDuplicateElimination(func=_plan_hash)


class WeightedSumTermination(Termination):
    """§2.6.2: stop when the best weighted sum (2.36) changes by less than ``tol`` over
    ``n_last`` successive generations, or at ``n_max_gen`` (cap, chosen here)."""

    def __init__(self, n_last: int = 10, tol: float = 1e-5, n_max_gen: int = 200):
        super().__init__()
        self.n_last, self.tol, self.n_max_gen = n_last, tol, n_max_gen
        self.history: list[float] = []

    def _update(self, algorithm):
        obj = algorithm.pop.get("OBJ")
        G = algorithm.pop.get("G")
        feas = (G <= 0).all(axis=1) if G is not None and len(G) else np.ones(len(obj), bool)
        ws = obj[:, 4][feas] if feas.any() else obj[:, 4]
        self.history.append(float(ws.max()))
        if len(self.history) >= self.n_max_gen:  # one update per generation
            return 1.0
        h = self.history
        if len(h) > self.n_last and max(h[-self.n_last - 1:]) - min(h[-self.n_last - 1:]) < self.tol:
            return 1.0
        return min(len(h) / self.n_max_gen, 0.99)
