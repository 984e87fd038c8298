"""Batched best-first interval branch-and-bound (minimisation), shared by the certified
placement solvers :mod:`~airsurv_opt.solve.placement_global` (fixed distance) and
:mod:`~airsurv_opt.solve.placement_global_min` (minimum distance), and the Result they
build from its outcome.

The search keeps open boxes in a heap ordered by (lower bound, creation number).  Per
round it pops up to ``batch`` boxes, closes those whose bound is within ``gap``
(relative) of the incumbent, bisects the others along the coordinate the solver chose
and hands the halves, all at once, to the solver's ``bound`` function; the solver's
``candidate`` function then offers a feasible point of the surviving halves as a new
incumbent.  The search is ``optimal`` when no box is left open; the reported bound is
the smallest bound of any box closed or left open (and at most the incumbent's value),
so bound <= optimum <= incumbent.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from airsurv_opt.evaluation.placement import evaluate_placement, placement_result
from airsurv_opt.solve.placement_interval import bisect

if TYPE_CHECKING:
    from airsurv_opt.instances.placement import PlacementInstance
    from airsurv_opt.result import Result


@dataclass
class Boxes:
    """Boxes (rows) that survived the solver's tests, with what the search needs of them.

    ``dim``: the coordinate to bisect each box along, -1 for a box that cannot be split
    (it is closed at its bound).  ``centre``: solver-defined points of the boxes, for
    ``candidate``.  ``tag``: one value per box that its halves inherit (or None)."""

    lo: np.ndarray
    hi: np.ndarray
    lb: np.ndarray
    dim: np.ndarray
    centre: np.ndarray
    tag: np.ndarray | None = None


@dataclass
class Search:
    """Outcome of :func:`branch_and_bound`: incumbent ``x`` (None if none) with ``value``,
    ``bound``, ``status`` (``optimal`` or ``time_limit``), why it stopped early, box counts,
    and whether a box that could not be split was closed at a bound below the incumbent's
    value (``unresolved``: then a search without incumbent does not prove infeasibility)."""

    x: Any
    value: float
    bound: float
    status: str
    stop_reason: str
    boxes: int
    open_boxes: int
    unresolved: bool


def _tolerance(gap, ub):
    return gap * abs(ub) * 0.999 if math.isfinite(ub) else 0.0


def branch_and_bound(
    lo: np.ndarray,
    hi: np.ndarray,
    bound: Callable[[np.ndarray, np.ndarray, np.ndarray | None], Boxes | None],
    candidate: Callable[[Boxes], tuple[Any, float] | None],
    *,
    gap: float,
    time_limit: float,
    batch: int,
    max_boxes: int,
    t0: float,
    tag: Any = None,
    incumbent: tuple[Any, float] | None = None,
) -> Search:
    """Minimise over the box [lo, hi] (1-D arrays).

    ``bound(lo, hi, tag)`` takes boxes as rows (it may narrow them in place), drops those
    it can discard and returns the rest as :class:`Boxes`, or None when none is left.
    ``candidate(boxes)`` returns a feasible point of them with its objective value, or
    None.  ``tag``: the root box's tag (see :class:`Boxes`); ``incumbent``: a starting
    (point, value); ``t0``: the ``time.perf_counter()`` the time limit counts from."""
    best, ub = incumbent if incumbent is not None else (None, math.inf)
    heap = []  # (lb, creation number, lo, hi, dim, tag)
    nid = 0

    def push(boxes, q):
        nonlocal nid
        t = None if boxes.tag is None else boxes.tag[q]
        heapq.heappush(heap, (float(boxes.lb[q]), nid, boxes.lo[q], boxes.hi[q], int(boxes.dim[q]), t))
        nid += 1

    root = bound(np.array(lo, float)[None, :], np.array(hi, float)[None, :], None if tag is None else np.array([tag]))
    for q in range(0 if root is None else root.lo.shape[0]):
        push(root, q)
    closed_min = math.inf  # smallest bound of the closed boxes
    unresolved = False
    nodes = 0
    status, stop_reason = "optimal", ""
    while heap:
        if time.perf_counter() - t0 > time_limit or nodes > max_boxes:
            status = "time_limit"
            stop_reason = "time limit" if nodes <= max_boxes else f"box limit ({max_boxes} boxes, memory guard)"
            break
        tol = _tolerance(gap, ub)
        take = []
        while heap and len(take) < batch:
            item = heapq.heappop(heap)
            if item[0] >= ub - tol:
                closed_min = min(closed_min, item[0])
            else:
                take.append(item)
        point = [it for it in take if it[4] < 0]  # cannot be split: closed at its bound
        if point:
            closed_min = min([closed_min] + [it[0] for it in point])
            unresolved = True
            take = [it for it in take if it[4] >= 0]
        if not take:
            continue
        los = np.array([it[2] for it in take])
        his = np.array([it[3] for it in take])
        dim = np.array([it[4] for it in take], int)
        tags = None if take[0][5] is None else np.array([it[5] for it in take])
        clo, chi = bisect(los, his, dim)
        nodes += clo.shape[0]
        kids = bound(clo, chi, None if tags is None else np.concatenate([tags, tags]))
        if kids is None:
            continue
        cand = candidate(kids)
        if cand is not None and cand[1] < ub:
            best, ub = cand
        tol = _tolerance(gap, ub)
        for q in range(kids.lo.shape[0]):
            if kids.lb[q] >= ub - tol:
                closed_min = min(closed_min, float(kids.lb[q]))
            else:
                push(kids, q)
    open_min = min((it[0] for it in heap), default=math.inf)
    return Search(best, ub, min(closed_min, open_min, ub), status, stop_reason, nodes, len(heap), unresolved)


def local_incumbent(inst: PlacementInstance, seed: int,
                    encode: Callable[[np.ndarray], tuple[Any, float]]) -> tuple[Any, float] | None:
    """Starting incumbent from the IPOPT multistart: ``encode(positions)`` gives (point,
    value), value inf when the point fails the solver's own check; None if not finite."""
    from airsurv_opt.solve.placement_local import solve_local

    loc = solve_local(inst, seed=seed)
    if loc.solution is None or loc.status.value == "error":
        return None
    x, v = encode(np.asarray(loc.solution["positions"], float))
    return (x, v) if math.isfinite(v) else None


def certified_result(inst: PlacementInstance, search: Search, positions: np.ndarray | None, *, stats: dict,
                     seed: int, elapsed: float, infeasible: bool, message: str | None = None) -> Result:
    """Result of a certified placement search; ``positions`` those of its incumbent (None if
    none).  Without incumbent: ``infeasible`` if the search proved it, else ``time_limit``
    with the bound reached and ``message`` (default: why the search stopped)."""
    common = dict(method="global", solver="interval-bb", time_s=elapsed, stats=stats)
    stopped = f"stopped at the {search.stop_reason}" if search.stop_reason else ""
    if positions is None:
        if infeasible:
            return placement_result(inst, positions=None, status="infeasible",
                                    message="every box violates a constraint for sure", **common)
        return placement_result(inst, positions=None, status="time_limit", message=stopped if message is None else message,
                                bound=search.bound if math.isfinite(search.bound) else None, **common)
    ev = evaluate_placement(inst, positions)
    return placement_result(inst, positions=positions, status=search.status, bound=float(search.bound), seed=seed,
                            claimed_objective=search.value if ev.feasible else None, message=stopped, **common)
