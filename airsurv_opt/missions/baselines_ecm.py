"""Baselines of §4.6.1: PPA1P1, PPA4P1, PPA9P1 — pre-defined mode order, independent path planning.

The mode order is fixed (a active steps, then one passive step: a = 1, 4, 9); the path
minimizes the predictive PCRLB trace of the targets — the objective of (4.30) with the
mode sequence over the horizon *fixed* to the schedule (so the planner knows which steps
observe; penalties (4.23)–(4.29) kept for the flyable region).  The path search (chosen
here; the thesis does not say how the baselines' paths are optimised):

* ``planner="ga"`` (default): the JPPAPS GA of §4.5 (``heuristics.ga_ecm``, same parameters) with
  the mode sequence fixed, so that the comparison isolates the mode scheduling;
* ``planner="grid"``: every combination of per-UAV constant controls over the horizon on a
  grid (bank ∈ 7 values in [−Θ, Θ], flight path ∈ 3 values in [−Ψ, Ψ]: 21^S candidates); a
  weaker path optimiser than the GA, which loses more tracks for the same mode order.

The decision makers return a ``feasible`` :class:`StepResult` whose plan carries the scheduled
mode sequence u_{k+1..k+H} (the step index k is ``StepProblem.k``).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate
from airsurv_opt.result import Status, StepResult

BASELINES = {"ppa1p1": 1, "ppa4p1": 4, "ppa9p1": 9}


def scheduled_mode(t: int, n_active: int) -> bool:
    """u_t of the fixed order: steps 1..n_active of each period active, then one passive."""
    return (t - 1) % (n_active + 1) != n_active


def scheduled_modes(k: int, H: int, n_active: int) -> np.ndarray:
    """u_{k+1..k+H} (H,) of the fixed order."""
    return np.array([scheduled_mode(k + h, n_active) for h in range(1, H + 1)])


def control_grid(prob: StepProblem, n_bank: int = 7, n_fpa: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(C, S, H) bank / fpa of all per-UAV constant-control combinations."""
    per = [(b, f) for b in np.linspace(-prob.max_bank, prob.max_bank, n_bank)
           for f in np.linspace(-prob.max_fpa, prob.max_fpa, n_fpa)]
    combos = np.array(list(itertools.product(range(len(per)), repeat=prob.S)))
    per = np.array(per)
    bank = np.repeat(per[combos, 0][:, :, None], prob.H, 2)
    fpa = np.repeat(per[combos, 1][:, :, None], prob.H, 2)
    return bank, fpa


PLANNERS = ("ga", "grid")


class BaselineDecisionMaker:
    """PPA1P1 / PPA4P1 / PPA9P1 (``name``): the fixed mode order with the path planned by ``planner``."""

    def __init__(self, name: str, planner: str = "ga"):
        if name not in BASELINES:
            raise ParameterError(f"method must be one of {', '.join(BASELINES)}, got {name!r}")
        if planner not in PLANNERS:
            raise ParameterError(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
        self.name, self.n_active, self.planner = name, BASELINES[name], planner

    def __call__(self, prob: StepProblem, rng: np.random.Generator) -> StepResult:
        t0 = time.perf_counter()
        modes = scheduled_modes(prob.k, prob.H, self.n_active)
        if self.planner == "ga":
            from airsurv_opt.heuristics import ga_ecm

            genes, obj, _ = ga_ecm.solve(prob, rng, fixed_modes=modes)
            bank, fpa, _ = ga_ecm.decode(prob, genes[None], modes)
            bank, fpa = bank[0], fpa[0]
        else:
            B, F = control_grid(prob)
            objs = evaluate(prob, B, F, np.broadcast_to(modes, (B.shape[0], prob.H)))
            i = int(np.argmin(objs))
            bank, fpa, obj = B[i], F[i], float(objs[i])
        return StepResult(status=Status.FEASIBLE, decision=Decision(bank=bank, fpa=fpa, mode=modes),
                          objective=float(obj), time_s=time.perf_counter() - t0, sense="min",
                          stats={"planner": self.planner})
