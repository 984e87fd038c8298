"""Chao–Golden–Wasil (1996) heuristic for the single-vehicle orienteering problem.

I.-M. Chao, B. L. Golden, E. A. Wasil, "A fast and effective heuristic for the
orienteering problem", EJOR 88 (1996) 475–489.  Five steps:

1. *Initialization* — keep the points inside the ellipse with foci ``start``/``end``
   and major axis ``budget`` (``inst.reachable``); take the ``L`` points farthest
   from the foci (largest d(s,i)+d(i,e)); from each build a path s→i→e and extend
   it by cheapest insertion until nothing fits; the best of the ``L`` paths is the
   initial solution and its score the first *record*.
2. *Two-point exchange* — for each point off the path (random scan order from the
   seeded generator), the feasible exchange with a path point that gains most is
   made if it raises the score, else the best feasible one whose score is still
   ≥ record − deviation (record-to-record acceptance, deviation = ``p`` % of record).
3. *One-point movement* — each point in turn: a point off the path is inserted at
   its cheapest position if that is feasible (the score rises); a point on the path
   is moved off it if the score stays ≥ record − deviation.
4. *Clean-up* — 2-opt on the path.
   Steps 2–4 form one loop, run ``K`` times.  The record is updated after every
   accepted move (updating it only at the end of a loop lost the good solutions
   the exchanges pass through: with p = 5, mean gap 6.9 % instead of 0.5 %).
5. *Reinitialization* — from the record, remove the ``k`` path points with the
   smallest score / removal-saving ratio (``k`` grows with each reinitialization)
   and run ``K`` more loops; ``I`` reinitializations in all.

Where this differs from the paper: the paper keeps the points off the path in
*non-included paths*, each feasible on its own.  In the single-vehicle OP those paths
never contribute score and every reachable point fits on its own s→i→e path, so they
only act as a pool; here the pool is a plain set.  The ``L`` initial paths are each
built from all points (the paper builds them in sequence from unassigned points).
Points with a zero score are never inserted (visiting them can only lengthen a
path), and points outside the ellipse are never considered.

Improvement (``improve=True``, solver name ``"cgw+ils"``): a short iterated local
search from the CGW record.  Local search = 2-opt and Or-opt length reduction,
then best score/length-ratio insertion of unvisited points, then 1–1 exchanges that
raise the score or keep it and shorten the path, repeated until none applies.
Perturbation = ruin-and-recreate: remove a random segment or random points (at most
``ruin_frac`` of the path, at least up to 3), or with probability ``restart_prob``
everything but one random reachable point, then reinsert by noisy ratio; the result
replaces the current solution when its score does not drop.  The iteration count is
fixed (``ils_iters``), so a seed gives one route; a ``deadline`` only cuts it short.
Why this one: CGW inserts by plain cheapest insertion and shortens only with 2-opt,
so its paths keep slack that Or-opt plus ratio insertion turns into score, and its
moves are all local, while the restarts let the search jump to another region of
the plane (e.g. Tsiligirides set 1, budget 20: the optimum shares two points with
CGW's local optimum).

Measured (throwaway script, ``solve_op_heuristic(inst, seed=s)`` on the 78 instances
of ``/work/shared/data/op`` with a proven optimum, 2-core machine shared with other
jobs; gap = (opt − heuristic)/opt, time = wall time per instance):

=================  ==============  ==============  ================
set (instances)    cgw+ils mean    cgw+ils max     cgw+ils median
                   gap (seed 0)    gap             time (max)
=================  ==============  ==============  ================
tsiligirides_1 18  0.30 %          3.2 %           25 ms (46)
tsiligirides_2 11  0.00 %          0.0 %           19 ms (28)
tsiligirides_3 20  0.00 %          0.0 %           28 ms (41)
set_64_1 14        0.14 %          1.0 %           59 ms (82)
set_66_1 15        0.02 %          0.4 %           63 ms (84)
all 78             0.10 %          3.2 %           30 ms (84)
=================  ==============  ==============  ================

Over seeds 0–4 the defaults give mean gaps 0.07–0.13 % (max 3.2 %), median 30 ms
CPU.  CGW alone (``improve=False``, defaults): mean 0.40 % (max 6.3 %), median
12 ms.  Given a similar CPU time (``I=14``, median 25 ms) CGW alone reaches
0.14–0.32 % over seeds 0–4 (average 0.24 %, max 7.9 %); the improvement roughly
halves both the average (0.11 %) and the worst case (3.2 %) at that cost.
Deviation ``p``: CGW alone averaged 0.40 % with p = 2, 0.53 % with p = 5 and 1.25 %
with p = 10 (seed 0), hence p = 2.  No run ever exceeded a proven optimum.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.heuristics.op_moves import (
    EPS,
    PathContext,
    best_insertion,
    exchange_lengths,
    greedy_insert,
    insert_at,
    path_length,
    removal_savings,
    shorten,
    two_opt,
)
from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE, OPInstance

if TYPE_CHECKING:
    from airsurv_opt.result import Result


@dataclass(frozen=True)
class CGWParams:
    """Parameters of :func:`cgw_route` (defaults chosen by the measurements in the module docstring)."""

    L: int = 5  #: initial paths built from the farthest points
    K: int = 10  #: loops of steps 2–4 per (re)initialization
    I: int = 5  #: reinitializations (step 5)
    p: float = 2.0  #: deviation, percent of the record
    reinit_frac: float = 0.1  #: k = ceil(r * reinit_frac * points on the path) at reinit r
    ils_iters: int = 40  #: ruin-and-recreate iterations of the improvement
    ruin_frac: float = 0.3  #: at most this fraction of the path is ruined per iteration
    noise: float = 0.5  #: multiplicative noise on the recreate ratios
    restart_prob: float = 0.2  #: chance that a ruin empties the path and reseeds it


class _Ctx(PathContext):
    """Per-instance arrays shared by all steps."""

    def __init__(self, inst: OPInstance):
        self.D = inst.dist
        self.s = inst.score_array.copy()
        self.s[[inst.start, inst.end]] = 0.0
        self.start, self.end = inst.start, inst.end
        self.n = inst.n
        # half the tolerance as working limit: incremental sums never reach budget + tol
        self.limit = inst.budget + 0.5 * LENGTH_TOLERANCE
        D = self.D
        mask = inst.reachable & (D[inst.start] + D[:, inst.end] <= self.limit)
        mask[[inst.start, inst.end]] = False
        mask &= self.s > 0
        self.pool = np.flatnonzero(mask)
        self.upper = float(self.s[self.pool].sum())


@dataclass
class _Sol:
    path: np.ndarray
    length: float
    score: float

    def better_than(self, other: "_Sol") -> bool:
        return self.score > other.score + EPS or (abs(self.score - other.score) <= EPS and self.length < other.length - EPS)


def _sol(ctx: _Ctx, path: np.ndarray) -> _Sol:
    return _Sol(path, path_length(ctx.D, path), ctx.score(path))


def _expired(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() >= deadline


# --------------------------------------------------------------------------- CGW steps


def _initial(ctx: _Ctx, P: CGWParams) -> _Sol:
    """Step 1: L paths from the farthest points of the ellipse, cheapest insertion."""
    D, pool = ctx.D, ctx.pool
    far = D[ctx.start, pool] + D[pool, ctx.end]
    seeds = pool[np.argsort(-far, kind="stable")[: max(1, P.L)]]
    best = None
    for i in seeds:
        path = np.array([ctx.start, i, ctx.end], dtype=np.intp)
        path, _, _ = greedy_insert(D, path, path_length(D, path), pool[pool != i], ctx.s, ctx.limit, rule="cheapest")
        sol = _sol(ctx, path)
        if best is None or sol.better_than(best):
            best = sol
    return best


class _Record:
    """The record (best solution so far) and the record-to-record threshold."""

    def __init__(self, sol: _Sol, p: float):
        self.sol, self.factor = sol, 1.0 - p / 100.0

    @property
    def threshold(self) -> float:
        return self.sol.score * self.factor

    def offer(self, sol: _Sol) -> _Sol:
        if sol.better_than(self.sol):
            self.sol = sol
        return sol


def _two_point_exchange(ctx: _Ctx, cur: _Sol, rec: _Record, rng) -> _Sol:
    """Step 2 over all off-path points in random order."""
    D, s = ctx.D, ctx.s
    order = rng.permutation(ctx.off(cur.path))
    start = 0
    while start < len(order) and len(cur.path) >= 3:
        cand = order[start:]
        NL = exchange_lengths(D, cur.path, cur.length, cand)
        gain = s[cand][:, None] - s[cur.path[1:-1]][None, :]
        acc = (NL <= ctx.limit) & ((gain > EPS) | (cur.score + gain >= rec.threshold - EPS))
        rows = acc.any(axis=1)
        if not rows.any():
            break
        r = int(rows.argmax())
        g = np.where(acc[r], gain[r], -np.inf)
        top = g >= g.max() - EPS
        i = int(np.where(top, NL[r], np.inf).argmin())  # best gain, then shortest
        j = int(cand[r])
        shorter = np.delete(cur.path, i + 1)
        cost, pos = best_insertion(D, shorter, np.array([j]))
        cur = rec.offer(_sol(ctx, insert_at(shorter, int(pos[0]), j)))
        start += r + 1
    return cur


def _one_point_movement(ctx: _Ctx, cur: _Sol, rec: _Record, rng) -> _Sol:
    """Step 3 over all candidate points in random order."""
    D, s = ctx.D, ctx.s
    order = rng.permutation(ctx.pool)
    start = 0
    while start < len(order):
        cand = order[start:]
        on = np.zeros(ctx.n, dtype=bool)
        on[cur.path[1:-1]] = True
        is_on = on[cand]
        acc = is_on & (cur.score - s[cand] >= rec.threshold - EPS)
        off = np.flatnonzero(~is_on)
        if len(off):
            cost, pos = best_insertion(D, cur.path, cand[off])
            acc[off] = cur.length + cost <= ctx.limit
        if not acc.any():
            break
        r = int(acc.argmax())
        j = int(cand[r])
        if is_on[r]:
            cur = _sol(ctx, cur.path[cur.path != j])
        else:
            k = int(np.searchsorted(off, r))
            cur = rec.offer(_sol(ctx, insert_at(cur.path, int(pos[k]), j)))
        start += r + 1
    return cur


def _clean_up(ctx: _Ctx, cur: _Sol) -> _Sol:
    """Step 4: 2-opt."""
    return _sol(ctx, two_opt(ctx.D, cur.path))


def _reinitialize(ctx: _Ctx, sol: _Sol, k: int) -> _Sol:
    """Step 5: drop the k path points with the smallest score / removal-saving ratio."""
    path = sol.path
    k = min(k, len(path) - 2)
    if k <= 0:
        return sol
    ratio = ctx.s[path[1:-1]] / np.maximum(removal_savings(ctx.D, path), EPS)
    drop = path[1:-1][np.argsort(ratio, kind="stable")[:k]]
    return _sol(ctx, path[~np.isin(path, drop)])


def _cgw(ctx: _Ctx, rng, P: CGWParams, deadline: float | None, stats: dict) -> _Sol:
    cur = _initial(ctx, P)
    rec = _Record(cur, P.p)
    stats["initial_score"] = cur.score
    loops = 0
    for r in range(P.I + 1):
        if r > 0:
            k = int(np.ceil(r * P.reinit_frac * max(1, len(rec.sol.path) - 2)))
            cur = _reinitialize(ctx, rec.sol, k)
        for _ in range(P.K):
            if rec.sol.score >= ctx.upper - EPS or _expired(deadline):
                stats["cgw_loops"] = loops
                return rec.sol
            cur = _two_point_exchange(ctx, cur, rec, rng)
            cur = _one_point_movement(ctx, cur, rec, rng)
            cur = rec.offer(_clean_up(ctx, cur))
            loops += 1
    stats["cgw_loops"] = loops
    return rec.sol


# --------------------------------------------------------------------------- improvement


def _improving_exchange(ctx: _Ctx, cur: _Sol) -> _Sol | None:
    """Best 1–1 exchange that raises the score, or keeps it and shortens the path."""
    off = ctx.off(cur.path)
    if len(off) == 0 or len(cur.path) < 3:
        return None
    NL = exchange_lengths(ctx.D, cur.path, cur.length, off)
    gain = ctx.s[off][:, None] - ctx.s[cur.path[1:-1]][None, :]
    ok = (NL <= ctx.limit) & ((gain > EPS) | ((gain > -EPS) & (NL < cur.length - 1e-7)))
    if not ok.any():
        return None
    g = np.where(ok, gain, -np.inf)
    top = g >= g.max() - EPS
    idx = int(np.where(top, NL, np.inf).argmin())
    r, i = divmod(idx, NL.shape[1])
    j = int(off[r])
    shorter = np.delete(cur.path, i + 1)
    _, pos = best_insertion(ctx.D, shorter, np.array([j]))
    return _sol(ctx, shorten(ctx.D, insert_at(shorter, int(pos[0]), j)))


def _local_search(ctx: _Ctx, cur: _Sol) -> _Sol:
    cur = _sol(ctx, shorten(ctx.D, cur.path))
    while True:
        path, _, _ = greedy_insert(ctx.D, cur.path, cur.length, ctx.off(cur.path), ctx.s, ctx.limit)
        if len(path) > len(cur.path):
            cur = _sol(ctx, shorten(ctx.D, path))
            continue
        nxt = _improving_exchange(ctx, cur)
        if nxt is None:
            return cur
        cur = nxt


def _ruin(ctx: _Ctx, sol: _Sol, rng, P: CGWParams) -> np.ndarray:
    """Remove a random segment or random points; sometimes everything (a restart
    from a random reachable point, so the search can leave a region of the plane)."""
    path = sol.path
    m = len(path) - 2
    if rng.random() < P.restart_prob or m <= 0:
        return np.array([ctx.start, int(rng.choice(ctx.pool)), ctx.end], dtype=np.intp)
    q = int(rng.integers(1, min(m, max(3, int(P.ruin_frac * m))) + 1))
    keep = np.ones(len(path), dtype=bool)
    if rng.random() < 0.5:  # a contiguous segment
        f = int(rng.integers(1, m - q + 2))
        keep[f : f + q] = False
    else:  # scattered points
        keep[1 + rng.choice(m, size=q, replace=False)] = False
    return path[keep]


def _ils(ctx: _Ctx, start: _Sol, rng, P: CGWParams, deadline: float | None, stats: dict) -> _Sol:
    best = cur = _local_search(ctx, start)
    it = 0
    for it in range(P.ils_iters):  # noqa: B007  (the count is reported after the loop)
        if best.score >= ctx.upper - EPS or _expired(deadline):
            break
        path = _ruin(ctx, cur, rng, P)
        path, _, _ = greedy_insert(
            ctx.D, path, path_length(ctx.D, path), rng.permutation(ctx.off(path)), ctx.s, ctx.limit, noise=P.noise, rng=rng
        )
        cand = _local_search(ctx, _sol(ctx, path))
        if cand.score >= cur.score - EPS:
            cur = cand
        if cur.better_than(best):
            best = cur
    stats["ils_iters"] = it + 1 if P.ils_iters else 0
    return best


# --------------------------------------------------------------------------- public API


def cgw_route(
    inst: OPInstance,
    rng: np.random.Generator,
    *,
    improve: bool = True,
    deadline: float | None = None,
    params: CGWParams | None = None,
    stats: dict | None = None,
) -> list[int]:
    """CGW heuristic (plus the ILS improvement when ``improve``): a feasible route.

    ``deadline`` is a ``time.perf_counter()`` value after which the search stops and
    returns its best route; ``stats`` (a dict) receives a few counters.
    """
    P = params or CGWParams()
    stats = {} if stats is None else stats
    ctx = _Ctx(inst)
    if len(ctx.pool) == 0:
        return [inst.start, inst.end]
    best = _cgw(ctx, rng, P, deadline, stats)
    stats["cgw_score"] = best.score
    if improve:
        best = _ils(ctx, best, rng, P, deadline, stats)
    return [int(v) for v in best.path]


def solve_op_heuristic(
    inst: OPInstance,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    improve: bool = True,
    params: CGWParams | None = None,
) -> Result:
    """Run :func:`cgw_route` with ``numpy.random.default_rng(seed)`` and wrap the route
    in a :class:`~airsurv_opt.result.Result` re-checked by the evaluator (status
    ``feasible``; a heuristic never claims optimality).

    ``seed`` must be an integer >= 0 and ``time_limit`` None (no limit) or a finite number >= 0 (0 stops the
    search at its first check), else :class:`~airsurv_opt.errors.ParameterError` before any work."""
    from airsurv_opt import params as check
    from airsurv_opt.errors import InstanceError
    from airsurv_opt.evaluation.orienteering import op_result

    if not isinstance(inst, OPInstance):
        raise InstanceError(f"inst: expected an OP instance (OPInstance), got {type(inst).__name__}")
    seed = check.seed(seed)
    if time_limit is not None:
        time_limit = check.number(time_limit, "time_limit", minimum=0.0)
    P = params or CGWParams()
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    stats: dict = {}
    route = cgw_route(inst, np.random.default_rng(seed), improve=improve, deadline=deadline, params=P, stats=stats)
    elapsed = time.perf_counter() - t0
    stats["params"] = asdict(P)
    return op_result(
        inst,
        method="heuristic",
        solver="cgw+ils" if improve else "cgw",
        route=route,
        status="feasible",
        time_s=elapsed,
        seed=seed,
        stats=stats,
    )
