"""The single scorer of OP solutions, from any source (exact, heuristic, file)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE, OPInstance

if TYPE_CHECKING:
    from airsurv_opt.result import Result, Status


class OPSolution(BaseModel):
    """A path given as the sequence of point indices, start first, end last."""

    model_config = ConfigDict(frozen=True)

    route: tuple[int, ...]

    def to_dict(self) -> dict:
        return {"route": list(self.route)}


@dataclass(frozen=True)
class OPEvaluation:
    feasible: bool
    objective: float
    length: float
    violations: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "feasible": self.feasible,
            "objective": self.objective,
            "length": self.length,
            "violations": list(self.violations),
        }


def route_length(inst: OPInstance, route: Sequence[int] | np.ndarray) -> float:
    r = np.asarray(route, dtype=int)
    return float(inst.dist[r[:-1], r[1:]].sum()) if len(r) > 1 else 0.0


def evaluate_op(inst: OPInstance, solution: OPSolution | list[int] | tuple[int, ...]) -> OPEvaluation:
    """Check a path and return its collected score (2.27) and length (2.30).

    Feasible iff it starts at ``start``, ends at ``end``, repeats no point (the end
    may equal the start for closed paths), uses valid indices and has length
    ≤ budget + :data:`LENGTH_TOLERANCE`. The objective is the total score of the
    distinct points visited (start and end count once each).
    """
    route = list(solution.route if isinstance(solution, OPSolution) else solution)
    violations: list[str] = []
    if not route:
        return OPEvaluation(False, 0.0, 0.0, ["empty route"])
    bad = [v for v in route if not 0 <= v < inst.n]
    if bad:
        return OPEvaluation(False, 0.0, 0.0, [f"invalid point indices {bad}"])
    if route[0] != inst.start:
        violations.append(f"starts at {route[0]}, not at start {inst.start}")
    if route[-1] != inst.end or (inst.closed and len(route) < 2):
        violations.append(f"ends at {route[-1]}, not at end {inst.end}")
    body = route[:-1] if inst.closed else route
    if len(set(body)) != len(body):
        violations.append("a point is visited more than once")
    length = route_length(inst, route)
    if length > inst.budget + LENGTH_TOLERANCE:
        violations.append(f"length {length:.6f} exceeds budget {inst.budget}")
    objective = float(inst.score_array[sorted(set(route))].sum())
    return OPEvaluation(not violations, objective, length, violations)


def op_result(inst: OPInstance, *, route: Sequence[int] | None, status: Status | str, **fields: Any) -> Result:
    """Wrap a solver's route into a :class:`Result`, re-checked by :func:`evaluate_op`.

    ``fields``: ``method``, ``solver`` and optionally ``bound``, ``time_s``, ``solver_version``, ``seed``,
    ``stats``, ``claimed_objective`` (the solver's own value), ``message``.  A route the evaluator rejects, or a
    ``claimed_objective`` that disagrees with the evaluator, turns the result into ``error``.
    """
    from airsurv_opt.result import verified_result

    ev = evaluate_op(inst, route) if route is not None else None
    return verified_result("op", inst.name, "max", status, evaluation=ev,
                           solution={"route": [int(v) for v in route]} if ev is not None else None,
                           objective=ev.objective if ev is not None else None, **fields)


def no_customer_result(inst: OPInstance, *, method: str, solver: str, bound: float, time_s: float) -> Result:
    """The proven answer when preprocessing leaves no reachable customer: the direct route start → end."""
    return op_result(inst, method=method, solver=solver, route=[inst.start, inst.end], status="optimal",
                     bound=bound, time_s=time_s, stats={"note": "no reachable customer"})
