"""Memetic iterated local search for the orienteering problem at OPLib scale (50–400 nodes).

Built for the TSPLIB-based OPLib instances (Fischetti, Salazar-González & Toth 1998;
Kobeaga, Merino & Lozano 2018), where the classic heuristic
(:mod:`airsurv_opt.heuristics.orienteering`) runs out of steam: routes of 25–200 points,
where the tour length decides how many points fit.

Ingredients taken from EA4OP (Kobeaga, Merino & Lozano, *Computers & OR* 90, 2018):
a population of distinct routes initialised from *random subsets* of the points (made a tour,
then dropped to fit); recombination of two members; solutions that pass through *infeasible*
states (an "add" step that overfills the route, then tour improvement, then EA4OP's "drop":
remove the point with the smallest score / removal-saving ratio until the route fits again);
insertion by the largest score / insertion-cost ratio; tour improvement by 2-opt and Or-opt
over neighbour lists (EA4OP uses Lin–Kernighan).  What differs: the recombination keeps the
points both parents visit in the first parent's order and adds each point only one visits with
probability 1/2 (EA4OP adapts edge recombination); half the initial routes grow from a random
anchor point by noisy ratio insertion (as CGW starts from single far points: on gen3 a route
must reach a distant high-score region, which growth from the depot rarely does); and the
steady-state loop is an iterated local search around a current solution, not generations.

Search: ``pop`` distinct initial routes (after local search) form the elite pool (the best
``pop`` distinct feasible routes seen, by score then length).  Then ``iters`` iterations (the
main stopping rule, so a seed gives one route; a deadline only cuts the search short), each:

1. *Make a candidate*: with probability ``crossover_prob`` recombine two random pool members;
   else perturb the current solution, either by **overfill** (noisy ratio insertion up to a
   random 2–15 % over the budget, shorten, drop to fit) or by **ruin and recreate** (remove a
   random segment, or the route points nearest a random route point, then noisy ratio
   insertion).
2. *Local search*: neighbour-list 2-opt and Or-opt (segments of 1–3 points, both orientations,
   candidates pruned by the gain criterion) to a local optimum, then ratio insertion of every
   point that fits, then the best 1–1 exchange that raises the score (or keeps it and
   shortens the route), repeated while any applies.
3. *Accept* the candidate as current when its score does not drop (plateau moves are how
   gen1's unit scores move); after ``stall`` iterations without a new best, restart from a
   fresh initial route (probability ``fresh_prob``) or a random pool member.

Measured (seed 0, defaults, one run on a shared 2-core machine, side by side with the
``heuristic`` method): on the 102 OPLib instances with <= 200 nodes the mean gap to EA4OP's
published scores is -0.06 / -0.04 / 0.13 % (gen1 / gen2 / gen3; negative = better, max 3.6 /
3.0 / 11.9 %) in a median 0.8–1.0 s, against 2.8 / 2.1 / 2.5 % for ``heuristic``; on all 135
with <= 400 nodes 0.03 / -0.00 / -0.06 % in a median 0.9–1.3 s (max 3.9 s).  Pure numpy: a
move costs a few dozen array calls whatever the route length.

Feasibility never rests on the triangle inequality: every length is the sum of ``inst.dist``
along the route (the evaluator's sum), and a route enters the elite pool only when that sum
fits the budget.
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
    relocate_segment,
    removal_savings,
)
from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE, OPInstance

if TYPE_CHECKING:
    from airsurv_opt.result import Result


@dataclass(frozen=True)
class EAParams:
    """Parameters of :func:`solve_op_evolutionary`."""

    iters: int = 400  #: perturbation + local-search iterations (the main stopping rule)
    pop: int = 14  #: elite pool size (initial solutions and restart points)
    neighbours: int = 12  #: neighbour-list length of the 2-opt / Or-opt moves
    overfill_prob: float = 0.5  #: share of perturbations that overfill (else ruin and recreate)
    overfill_max: float = 0.15  #: overfill up to this fraction over the budget
    ruin_frac: float = 0.2  #: ruin removes at most this fraction of the route's points
    noise: float = 0.5  #: multiplicative noise on insertion ratios during perturbation
    stall: int = 40  #: iterations without a new best before a restart from the pool
    fresh_prob: float = 0.5  #: share of restarts from a fresh initial route (else from a pool member)
    crossover_prob: float = 0.5  #: share of iterations that recombine two pool members (else perturb one)
    anchor_prob: float = 0.5  #: share of initial routes grown from a random anchor point (else random subsets)
    init_frac: float = 0.5  #: random initial subsets take each candidate point with up to this probability


class _Ctx(PathContext):
    def __init__(self, inst: OPInstance, P: EAParams):
        self.D = np.ascontiguousarray(inst.dist, dtype=float)
        self.Dflat = self.D.ravel()
        self.s = inst.score_array.astype(float).copy()
        self.s[[inst.start, inst.end]] = 0.0
        self.start, self.end, self.n = inst.start, inst.end, inst.n
        self.limit = inst.budget + 0.5 * LENGTH_TOLERANCE
        mask = inst.reachable.copy()
        mask[[inst.start, inst.end]] = False
        mask &= self.s > 0
        self.pool = np.flatnonzero(mask)
        self.upper = float(self.s[self.pool].sum())
        nodes = np.concatenate(([inst.start], [inst.end] if inst.end != inst.start else [], self.pool)).astype(np.intp)
        k = min(P.neighbours, len(nodes) - 1)
        sub = self.D[np.ix_(nodes, nodes)].copy()
        np.fill_diagonal(sub, np.inf)
        order = np.argsort(sub, axis=1, kind="stable")[:, :k]
        self.nbr = np.zeros((self.n, max(k, 1)), dtype=np.intp)
        self.nbr[nodes] = nodes[order] if k > 0 else nodes[:, None]
        self.nd = np.full(self.nbr.shape, np.inf)
        self.nd[nodes] = self.D[nodes[:, None], self.nbr[nodes]] if k > 0 else np.inf

    def positions(self, path: np.ndarray) -> np.ndarray:
        pos = np.full(self.n, -1, dtype=np.intp)
        pos[path[::-1]] = np.arange(len(path) - 1, -1, -1)  # the first occurrence wins (the depot: 0)
        return pos


# --------------------------------------------------------------------------- tour improvement


def _two_opt_move(ctx: _Ctx, p: np.ndarray, pos: np.ndarray) -> tuple[float, int, int]:
    """Best neighbour-list 2-opt move: reverse ``p[i+1 .. j]`` (new edges p[i]p[j], p[i+1]p[j+1]).

    Every improving move has a new edge shorter than a removed edge at the same point (no triangle
    inequality needed), so from each point only neighbours closer than its successor (the move
    that replaces its outgoing edge) or its predecessor (its incoming edge) are tried."""
    D = ctx.D
    m = len(p) - 1  # edges
    a = p[:m]
    d_next = D[a, p[1:]]
    d_prev = np.concatenate(([0.0], d_next[:-1]))
    nd, y = ctx.nd[a], pos[ctx.nbr[a]]
    W = y.shape[1]
    cand = []
    for variant, dref in ((0, d_next), (1, d_prev)):
        idx = np.flatnonzero(((nd < dref[:, None]) & (y >= 0)).ravel())
        x, yy = idx // W, y.ravel()[idx]
        lo, hi = np.minimum(x, yy) - variant, np.maximum(x, yy) - variant
        cand.append((lo, hi))
    i = np.concatenate((cand[0][0], cand[1][0]))
    j = np.concatenate((cand[0][1], cand[1][1]))
    ok = (i >= 0) & (j - i >= 2) & (j <= m - 1)
    i, j = i[ok], j[ok]
    if len(i) == 0:
        return 0.0, 0, 0
    a, b, c, d = p[i], p[i + 1], p[j], p[j + 1]
    n, Df = ctx.n, ctx.Dflat
    delta = Df.take(a * n + c) + Df.take(b * n + d) - Df.take(a * n + b) - Df.take(c * n + d)
    k = int(delta.argmin())
    return float(delta[k]), int(i[k]), int(j[k])


def _or_opt_move(ctx: _Ctx, p: np.ndarray, pos: np.ndarray) -> tuple[float, tuple[int, int, int, bool] | None]:
    """Best neighbour-list Or-opt move: a segment of 1–3 interior points, either way round, into an edge
    next to a neighbour ``c`` of one of its ends ``e`` (``(first position, length, edge index, reversed)``).
    Pruned as in Lin–Kernighan: only neighbours with d(e, c) below the removal gain are tried."""
    D, n, Df = ctx.D, ctx.n, ctx.Dflat
    m = len(p) - 1
    f = np.concatenate([np.arange(1, m - L + 1) for L in (1, 2, 3)])
    L = np.concatenate([np.full(max(m - L, 0), L) for L in (1, 2, 3)])
    if len(f) == 0:
        return 0.0, None
    e1, e2 = p[f], p[f + L - 1]
    before, after = p[f - 1], p[f + L]
    gain = D[before, e1] + D[e2, after] - D[before, after]
    W = ctx.nbr.shape[1]
    parts = []
    for end, shifts in ((e1, ((0, False), (-1, True))), (e2, ((-1, False), (0, True)))):
        y = pos[ctx.nbr[end]]
        idx = np.flatnonzero(((ctx.nd[end] < gain[:, None]) & (y >= 0)).ravel())
        r, yy = idx // W, y.ravel()[idx]
        for shift, rev in shifts:
            parts.append((r, yy + shift, np.full(len(r), rev)))
    r = np.concatenate([q[0] for q in parts])
    k = np.concatenate([q[1] for q in parts])
    rv = np.concatenate([q[2] for q in parts])
    F, LL = f[r], L[r]
    ok = (k >= 0) & (k <= m - 1) & ((k <= F - 2) | (k >= F + LL))
    r, k, rv = r[ok], k[ok], rv[ok]
    if len(r) == 0:
        return 0.0, None
    u, v = p[k], p[k + 1]
    first = np.where(rv, e2[r], e1[r])
    last = np.where(rv, e1[r], e2[r])
    delta = Df.take(u * n + first) + Df.take(last * n + v) - Df.take(u * n + v) - gain[r]
    t = int(delta.argmin())
    if not delta[t] < 0.0:
        return 0.0, None
    return float(delta[t]), (int(f[r[t]]), int(L[r[t]]), int(k[t]), bool(rv[t]))


def shorten_nb(ctx: _Ctx, path: np.ndarray, max_moves: int = 100_000) -> np.ndarray:
    """2-opt and Or-opt over neighbour lists (best move first) until neither shortens the route."""
    p = path.copy()
    for _ in range(max_moves):
        if len(p) < 4:
            return p
        pos = ctx.positions(p)
        d, i, j = _two_opt_move(ctx, p, pos)
        if d < -EPS:
            p[i + 1 : j + 1] = p[i + 1 : j + 1][::-1].copy()
            continue
        d, mv = _or_opt_move(ctx, p, pos)
        if mv is None or d >= -EPS:
            return p
        p = relocate_segment(p, *mv)
    return p


# --------------------------------------------------------------------------- add / drop


def _drop_to_fit(ctx: _Ctx, p: np.ndarray) -> np.ndarray:
    """EA4OP's drop: remove the point with the smallest score / removal saving until the route fits."""
    length = path_length(ctx.D, p)
    while length > ctx.limit and len(p) > 2:
        sav = removal_savings(ctx.D, p)
        pos_sav = sav > EPS
        if pos_sav.any():
            ratio = np.where(pos_sav, ctx.s[p[1:-1]] / np.maximum(sav, EPS), np.inf)
            k = int(ratio.argmin())
        else:
            k = int(ctx.s[p[1:-1]].argmin())
        p = np.delete(p, k + 1)
        length = path_length(ctx.D, p)
    return p


def _add(ctx: _Ctx, p: np.ndarray, limit: float, noise: float = 0.0, rng: np.random.Generator | None = None
         ) -> np.ndarray:
    q, _, _ = greedy_insert(ctx.D, p, path_length(ctx.D, p), ctx.off(p), ctx.s, limit, noise=noise, rng=rng)
    return q


def _exchange(ctx: _Ctx, p: np.ndarray, length: float) -> np.ndarray | None:
    """Best 1–1 exchange that raises the score, or keeps it and shortens the route."""
    off = ctx.off(p)
    if len(off) == 0 or len(p) < 3:
        return None
    NL = exchange_lengths(ctx.D, p, length, off)
    gain = ctx.s[off][:, None] - ctx.s[p[1:-1]][None, :]
    ok = (NL <= ctx.limit) & ((gain > EPS) | ((gain > -EPS) & (NL < length - 1e-7)))
    if not ok.any():
        return None
    g = np.where(ok, gain, -np.inf)
    top = g >= g.max() - EPS
    idx = int(np.where(top, NL, np.inf).argmin())
    r, i = divmod(idx, NL.shape[1])
    j = int(off[r])
    shorter = np.delete(p, i + 1)
    _, at = best_insertion(ctx.D, shorter, np.array([j]))
    return insert_at(shorter, int(at[0]), j)


def _local_search(ctx: _Ctx, p: np.ndarray) -> np.ndarray:
    p = shorten_nb(ctx, p)
    while True:
        q = _add(ctx, p, ctx.limit)
        if len(q) > len(p):
            p = shorten_nb(ctx, q)
            continue
        q = _exchange(ctx, p, path_length(ctx.D, p))
        if q is None:
            return p
        p = shorten_nb(ctx, q)


# --------------------------------------------------------------------------- perturbation


def _overfill(ctx: _Ctx, p: np.ndarray, rng: np.random.Generator, P: EAParams) -> np.ndarray:
    over = ctx.limit * (1.0 + rng.uniform(0.02, P.overfill_max))
    q = _add(ctx, p, over, noise=P.noise, rng=rng)
    q = shorten_nb(ctx, q)
    return _drop_to_fit(ctx, q)


def _ruin(ctx: _Ctx, p: np.ndarray, rng: np.random.Generator, P: EAParams) -> np.ndarray:
    m = len(p) - 2
    if m <= 0:
        return np.array([ctx.start, int(rng.choice(ctx.pool)), ctx.end], dtype=np.intp)
    q = int(rng.integers(1, max(2, int(P.ruin_frac * m)) + 1))
    q = min(q, m)
    keep = np.ones(len(p), dtype=bool)
    if rng.random() < 0.5:  # a contiguous segment
        f = int(rng.integers(1, m - q + 2))
        keep[f : f + q] = False
    else:  # the q route points nearest to a random route point
        c = int(p[1 + rng.integers(m)])
        near = np.argsort(ctx.D[c, p[1:-1]], kind="stable")[:q]
        keep[1 + near] = False
    r = p[keep]
    return _add(ctx, r, ctx.limit, noise=P.noise, rng=rng)


# --------------------------------------------------------------------------- search


class _Sol:
    __slots__ = ("path", "length", "score", "key")

    def __init__(self, ctx: _Ctx, path: np.ndarray):
        self.path = path
        self.length = path_length(ctx.D, path)
        self.score = ctx.score(path)
        self.key = frozenset(path[1:-1].tolist())

    def better_than(self, other: _Sol) -> bool:
        return self.score > other.score + EPS or (abs(self.score - other.score) <= EPS
                                                  and self.length < other.length - EPS)


def _tour_of(ctx: _Ctx, p: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """Cheapest insertion of ``extra`` into ``p`` (no budget), then neighbour-list 2-opt / Or-opt."""
    if len(extra):
        p, _, _ = greedy_insert(ctx.D, p, path_length(ctx.D, p), extra, ctx.s, np.inf, rule="cheapest")
    return shorten_nb(ctx, p)


def _initial(ctx: _Ctx, rng: np.random.Generator, P: EAParams) -> np.ndarray:
    """EA4OP's initialisation: a random subset of the candidate points made a tour, then dropped to fit;
    or (half the time) a route through one random anchor point filled by noisy ratio insertion, as in CGW's
    start from far points (a route reaching a distant high-score region is hard to grow from the depot)."""
    if rng.random() < P.anchor_prob:
        i = int(rng.choice(ctx.pool))
        p = np.array([ctx.start, i, ctx.end], dtype=np.intp)
        if path_length(ctx.D, p) <= ctx.limit:
            return _add(ctx, p, ctx.limit, noise=P.noise, rng=rng)
    frac = rng.uniform(0.1, P.init_frac)
    pick = ctx.pool[rng.random(len(ctx.pool)) < frac]
    base = np.array([ctx.start, ctx.end], dtype=np.intp)
    return _drop_to_fit(ctx, _tour_of(ctx, base, rng.permutation(pick)))


def _crossover(ctx: _Ctx, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The points both parents visit, in the first parent's order, plus each point only one visits with
    probability 1/2 (cheapest insertion), made a tour and dropped to fit."""
    in_b = np.zeros(ctx.n, dtype=bool)
    in_b[b[1:-1]] = True
    in_a = np.zeros(ctx.n, dtype=bool)
    in_a[a[1:-1]] = True
    inner = a[1:-1]
    common = inner[in_b[inner]]
    only = np.concatenate((inner[~in_b[inner]], b[1:-1][~in_a[b[1:-1]]]))
    extra = only[rng.random(len(only)) < 0.5]
    p = np.concatenate(([a[0]], common, [a[-1]])).astype(np.intp)
    return _drop_to_fit(ctx, _tour_of(ctx, p, rng.permutation(extra)))


def _search(ctx: _Ctx, rng: np.random.Generator, P: EAParams, deadline: float | None, stats: dict) -> _Sol:
    def expired() -> bool:
        return deadline is not None and time.perf_counter() >= deadline

    elite: list[_Sol] = []

    def offer(sol: _Sol) -> None:
        if sol.length > ctx.limit:
            return
        for k, e in enumerate(elite):
            if e.key == sol.key:
                if sol.length < e.length - EPS:
                    elite[k] = sol
                return
        elite.append(sol)
        elite.sort(key=lambda e: (-e.score, e.length))
        del elite[P.pop:]

    base = np.array([ctx.start, ctx.end], dtype=np.intp)
    offer(_Sol(ctx, _local_search(ctx, _add(ctx, base, ctx.limit))))
    for _ in range(3 * P.pop):
        if len(elite) >= P.pop or expired():
            break
        offer(_Sol(ctx, _local_search(ctx, _initial(ctx, rng, P))))
    best = elite[0]
    cur = best
    stats["initial_score"] = best.score
    since = 0
    it = 0
    for it in range(P.iters):  # noqa: B007
        if best.score >= ctx.upper - EPS or expired():
            break
        if len(elite) >= 2 and rng.random() < P.crossover_prob:
            i, j = rng.choice(len(elite), size=2, replace=False)
            q = _crossover(ctx, elite[i].path, elite[j].path, rng)
        elif rng.random() < P.overfill_prob:
            q = _overfill(ctx, cur.path, rng, P)
        else:
            q = _ruin(ctx, cur.path, rng, P)
        cand = _Sol(ctx, _local_search(ctx, q))
        offer(cand)
        if cand.score >= cur.score - EPS:
            cur = cand
        if cand.better_than(best) and cand.length <= ctx.limit:
            best, since = cand, 0
            stats.setdefault("trace", []).append((it, best.score))
        else:
            since += 1
        if since >= P.stall:  # restart: a fresh initial route (diversity) or a pool member
            if rng.random() < P.fresh_prob:
                cur = _Sol(ctx, _local_search(ctx, _initial(ctx, rng, P)))
                offer(cur)
            else:
                cur = elite[int(rng.integers(len(elite)))]
            since = 0
    stats["iters"] = it + 1 if P.iters else 0
    return best


# --------------------------------------------------------------------------- public API


def evolutionary_route(
    inst: OPInstance,
    rng: np.random.Generator,
    *,
    deadline: float | None = None,
    params: EAParams | None = None,
    stats: dict | None = None,
) -> list[int]:
    """A feasible route by the memetic search; ``deadline`` is a ``time.perf_counter()`` value."""
    P = params or EAParams()
    stats = {} if stats is None else stats
    ctx = _Ctx(inst, P)
    if len(ctx.pool) == 0:
        return [inst.start, inst.end]
    best = _search(ctx, rng, P, deadline, stats)
    if best.length > ctx.limit:  # cannot happen (only fitting routes enter the pool); the direct route fits
        return [inst.start, inst.end]
    return [int(v) for v in best.path]


def solve_op_evolutionary(
    inst: OPInstance,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    params: EAParams | None = None,
) -> Result:
    """Run :func:`evolutionary_route` with ``numpy.random.default_rng(seed)``; the route is re-checked by the
    evaluator (status ``feasible``).  ``seed`` an integer >= 0, ``time_limit`` None or a finite number > 0, else
    :class:`~airsurv_opt.errors.ParameterError` before any work."""
    from airsurv_opt import params as check
    from airsurv_opt.errors import InstanceError, ParameterError
    from airsurv_opt.evaluation.orienteering import op_result

    if not isinstance(inst, OPInstance):
        raise InstanceError(f"inst: expected an OP instance (OPInstance), got {type(inst).__name__}")
    seed = check.seed(seed)
    if time_limit is not None:
        time_limit = check.time_limit(time_limit)
    if params is not None and not isinstance(params, EAParams):
        raise ParameterError(f"params: must be an EAParams, got {type(params).__name__}")
    P = params or EAParams()
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    stats: dict = {}
    route = evolutionary_route(inst, np.random.default_rng(seed), deadline=deadline, params=P, stats=stats)
    stats["params"] = asdict(P)
    return op_result(inst, method="ea", solver="memetic-ils", route=route, status="feasible",
                     time_s=time.perf_counter() - t0, seed=seed, stats=stats)
