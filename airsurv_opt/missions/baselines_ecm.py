"""Baselines of §4.6.1: PPA1P1, PPA4P1, PPA9P1 — pre-defined mode order, independent path planning.

The mode order is fixed (a active steps, then one passive step: a = 1, 4, 9); the path
minimizes the predictive PCRLB trace of the targets — the objective of (4.30) with the
mode sequence over the horizon *fixed* to the schedule (so the planner knows which steps
observe; penalties (4.23)–(4.29) kept for the flyable region).  The path search (chosen
here; the thesis does not say how the baselines' paths are optimised):

* ``planner="ga"`` (default): the JPPAPS GA of §4.5 (``heuristics.ga_ecm``, same parameters) with
  the mode sequence fixed, so that the comparison isolates the mode scheduling;
* ``planner="grid"``: every combination of per-UAV constant controls over the horizon on a
  grid (bank ∈ 7 values in [−Θ, Θ], flight path ∈ 3 values in [−Ψ, Ψ]: 21^S candidates).
  Until 2026-12-14 this was the only planner; with the 20 mrad angle noise it lost 18.5 % of
  the §4.6.1 tracks (PPA9P1, 200 runs) against 7.0 % with the GA — a weaker optimiser, not
  a property of the fixed mode order.
"""

from __future__ import annotations

import itertools

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate

BASELINES = {"ppa1p1": 1, "ppa4p1": 4, "ppa9p1": 9}


def scheduled_mode(t: int, n_active: int) -> bool:
    """u_t of the fixed order: steps 1..n_active of each period active, then one passive."""
    return (t - 1) % (n_active + 1) != n_active


def control_grid(prob: StepProblem, n_bank: int = 7, n_fpa: int = 3):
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
    def __init__(self, name: str, planner: str = "ga"):
        if name not in BASELINES:
            raise ParameterError(f"method must be one of {', '.join(BASELINES)}, got {name!r}")
        if planner not in PLANNERS:
            raise ParameterError(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
        self.name, self.n_active, self.planner = name, BASELINES[name], planner

    def __call__(self, prob: StepProblem, k: int, rng):
        modes = np.array([scheduled_mode(k + h, self.n_active) for h in range(1, prob.H + 1)])
        if self.planner == "ga":
            from airsurv_opt.heuristics import ga_ecm

            genes, obj, _ = ga_ecm.solve(prob, rng, fixed_modes=modes)
            bank, fpa, _ = ga_ecm.decode(prob, genes[None], modes)
            return Decision(bank=bank[0, :, 0], fpa=fpa[0, :, 0], mode=bool(modes[0]), objective=obj)
        bank, fpa = control_grid(prob)
        obj = evaluate(prob, bank, fpa, np.broadcast_to(modes, (bank.shape[0], prob.H)))
        i = int(np.argmin(obj))
        return Decision(bank=bank[i, :, 0], fpa=fpa[i, :, 0], mode=bool(modes[0]), objective=float(obj[i]))
