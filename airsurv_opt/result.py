"""The one result type returned by every solver and heuristic in the toolkit.

JSON layout of :meth:`Result.to_json` (stable: keys always present, in this order)::

    {
      "schema": "airsurv_opt.result/1",
      "problem": "op",                 # problem family
      "instance": "tsiligirides_1_05", # instance name
      "method": "bc",                  # method asked for
      "status": "optimal",             # optimal | feasible | infeasible | time_limit | error
      "objective": 10.0,               # objective of the returned solution (null if none)
      "bound": 10.0,                   # best proven bound (null if unknown)
      "gap": 0.0,                      # |bound - objective| / max(|objective|, 1e-9), null if unknown
      "time_s": 0.12,                  # wall time in seconds
      "solver": "highs", "solver_version": "1.16.0",
      "seed": 0,                       # null for deterministic methods without a seed
      "sense": "max",
      "solution": {...},               # the decoded solution (problem-specific, JSON-able)
      "evaluation": {...},             # the evaluator's verdict on that solution
      "stats": {...},                  # solver statistics (nodes, cuts, iterations, ...)
      "message": ""                    # human-readable note (e.g. error text)
    }

``optimal`` is only ever set from a solver's proof (bound == objective within the
solver's tolerance); on a time limit a solver reports ``time_limit`` with its
incumbent, bound and gap.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

SCHEMA = "airsurv_opt.result/1"


class Status(str, Enum):
    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIME_LIMIT = "time_limit"
    ERROR = "error"


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """|bound - objective| / max(|objective|, 1e-9); None when either is unknown."""
    if objective is None or bound is None or not math.isfinite(bound):
        return None
    diff = abs(bound - objective)
    if diff <= 1e-9:
        return 0.0
    return diff / max(abs(objective), 1e-9)


class Result(BaseModel):
    """Outcome of one solve: status, objective, bound, gap, time and decoded solution."""

    model_config = ConfigDict(frozen=True, use_enum_values=False)

    problem: str
    instance: str
    method: str
    status: Status
    objective: float | None = None
    bound: float | None = None
    gap: float | None = None
    time_s: float = 0.0
    solver: str = ""
    solver_version: str = ""
    seed: int | None = None
    sense: str = "max"
    solution: dict[str, Any] | None = None
    evaluation: dict[str, Any] | None = None
    stats: dict[str, Any] = Field(default_factory=dict)
    message: str = ""

    @property
    def has_solution(self) -> bool:
        return self.solution is not None

    def to_dict(self) -> dict[str, Any]:
        data = {"schema": SCHEMA}
        data.update(self.model_dump(mode="json"))
        return data

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False, default=_jsonable)

    @classmethod
    def from_json(cls, text: str) -> "Result":
        data = json.loads(text)
        data.pop("schema", None)
        return cls(**data)


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalar
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def checked_status(
    status: Status | str,
    *,
    evaluated: bool,
    feasible: bool = True,
    violations: Sequence[str] = (),
    objective: float | None = None,
    claimed_objective: float | None = None,
    bound: float | None = None,
    optimal_gap: float = 1e-6,
    message: str = "",
) -> tuple[Status, str]:
    """A solver's status after the evaluator's verdict on its solution.

    ``error`` when the evaluator rejected the solution or the solver's own objective
    (``claimed_objective``) disagrees with the evaluator's (relative 1e-6); ``optimal``
    survives only with a bound within ``optimal_gap`` (else ``time_limit``, or
    ``feasible`` without a bound).
    """
    status = Status(status)
    if evaluated and not feasible:
        return Status.ERROR, "evaluator rejected the solution: " + "; ".join(violations)
    if evaluated and claimed_objective is not None and objective is not None and (
        abs(claimed_objective - objective) > 1e-6 * max(1.0, abs(objective))
    ):
        return Status.ERROR, f"solver objective {claimed_objective} disagrees with evaluator {objective}"
    if status is Status.OPTIMAL:
        gap = relative_gap(objective, bound)
        if gap is None or gap > optimal_gap:
            status = Status.FEASIBLE if bound is None else Status.TIME_LIMIT
    return status, message


def verified_result(problem: str, instance: str, sense: str, status: Status | str, *, evaluation: Any,
                    solution: dict[str, Any] | None, objective: float | None, bound: float | None = None,
                    claimed_objective: float | None = None, optimal_gap: float = 1e-6, message: str = "",
                    stats: dict | None = None, **fields: Any) -> Result:
    """The :class:`Result` of a solver's answer after the evaluator's verdict ``evaluation`` (an object with
    ``feasible``, ``violations``, ``to_dict()``; ``None``: no solution): the status by :func:`checked_status`,
    the gap from ``objective`` and ``bound``; ``fields``: the other Result fields (method, solver, time_s, …)."""
    ev = evaluation
    status, message = checked_status(
        status, evaluated=ev is not None, feasible=ev is None or ev.feasible,
        violations=() if ev is None else ev.violations, objective=objective, claimed_objective=claimed_objective,
        bound=bound, optimal_gap=optimal_gap, message=message)
    return Result(problem=problem, instance=instance, sense=sense, status=status, objective=objective, bound=bound,
                  gap=relative_gap(objective, bound), solution=solution,
                  evaluation=None if ev is None else ev.to_dict(), stats=stats or {}, message=message, **fields)


@dataclass(frozen=True)
class StepResult:
    """One decision of a receding-horizon family (SAT, ECM): what every decision maker returns.

    ``decision`` is the family's decision type (``evaluation.sat_step.SatDecision``,
    ``evaluation.ecm.Decision``); ``objective`` is the decision maker's claim of its value,
    which the mission re-scores with the family's evaluator (:meth:`verified`).  ``status``
    follows :class:`Status`: ``optimal`` only with the solver's proof (``bound`` within its
    tolerance), ``feasible`` for heuristics and baselines, ``time_limit`` with incumbent and bound.
    """

    status: Status
    decision: Any
    objective: float
    bound: float | None = None
    time_s: float = 0.0
    sense: str = "max"
    nodes: int = 0
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> float | None:
        return relative_gap(self.objective, self.bound)

    def verified(self, objective: float) -> "StepResult":
        """This result as scored by the evaluator (``objective``): ``error`` when the claim disagrees."""
        status, message = checked_status(self.status, evaluated=True, objective=objective,
                                         claimed_objective=self.objective, bound=self.bound,
                                         optimal_gap=math.inf, message=self.message)
        return replace(self, status=status, objective=float(objective), message=message)
