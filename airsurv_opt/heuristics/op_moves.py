"""Vectorised path moves for the orienteering heuristics (insertion, exchange, 2-opt, Or-opt).

A *path* is a 1-D ``numpy`` integer array ``[start, ..., end]`` (``end == start``
for closed tours); ``D`` is the instance's distance matrix.  Every function works on
whole candidate sets at once with numpy, so the per-move Python cost is a handful of
array operations regardless of the path length.  Edge ``k`` of a path is
``(path[k], path[k + 1])``; interior positions are ``1 .. len(path) - 2``.
"""

from __future__ import annotations

import numpy as np

#: Moves that shorten a path by less than this are not improvements (float noise).
EPS = 1e-9


class PathContext:
    """What both OP heuristics' per-instance contexts share: scores ``s``, ``n`` points, the ``pool`` of
    points worth visiting."""

    s: np.ndarray
    n: int
    pool: np.ndarray

    def score(self, path: np.ndarray) -> float:
        """Score of the points strictly inside ``path`` (start and end excluded)."""
        return float(self.s[path[1:-1]].sum())

    def off(self, path: np.ndarray) -> np.ndarray:
        """The pool's points not on ``path``."""
        on = np.zeros(self.n, dtype=bool)
        on[path] = True
        return self.pool[~on[self.pool]]


def path_length(D: np.ndarray, path: np.ndarray) -> float:
    """Exact length of ``path`` (the same sum the evaluator computes)."""
    return float(D[path[:-1], path[1:]].sum())


def insertion_matrix(D: np.ndarray, path: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """``C[j, k]``: extra length of inserting ``cand[j]`` into edge ``k`` of ``path``."""
    a, b = path[:-1], path[1:]
    rows = D[cand]
    return rows[:, a] + rows[:, b] - D[a, b]


def best_insertion(D: np.ndarray, path: np.ndarray, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cheapest insertion of every candidate: ``(extra length, edge index)``."""
    C = insertion_matrix(D, path, cand)
    pos = C.argmin(axis=1)
    return C[np.arange(len(cand)), pos], pos


def insert_at(path: np.ndarray, edge: int, point: int) -> np.ndarray:
    """Insert ``point`` into edge ``edge`` (between positions ``edge`` and ``edge + 1``)."""
    return np.concatenate((path[: edge + 1], [point], path[edge + 1 :]))


def removal_savings(D: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Length saved by removing each interior position ``1 .. m-2`` (array of ``m - 2``)."""
    a, v, b = path[:-2], path[1:-1], path[2:]
    return D[a, v] + D[v, b] - D[a, b]


def exchange_lengths(D: np.ndarray, path: np.ndarray, length: float, cand: np.ndarray) -> np.ndarray:
    """``NL[j, i]``: path length after removing interior position ``i + 1`` and inserting
    ``cand[j]`` at its cheapest position in the shortened path (``m >= 3`` required).

    The cheapest position avoids the two edges that disappear with the removed point:
    a prefix/suffix minimum over the insertion costs of the other edges, and the new
    edge that bridges the gap.
    """
    m = len(path)
    a, b = path[:-1], path[1:]
    rows = D[cand]
    Ra, Rb = rows[:, a], rows[:, b]
    C = Ra + Rb - D[a, b]  # insertion costs, (nj, m-1)
    pre = np.minimum.accumulate(C, axis=1)
    suf = np.minimum.accumulate(C[:, ::-1], axis=1)[:, ::-1]
    best = Ra[:, :-1] + Rb[:, 1:] - D[path[:-2], path[2:]]  # the edge bridging the gap
    np.minimum(best[:, 1:], pre[:, : m - 3], out=best[:, 1:])  # edges 0 .. i-2
    np.minimum(best[:, :-1], suf[:, 2:], out=best[:, :-1])  # edges i+1 .. m-2
    best += length - removal_savings(D, path)[None, :]
    return best


def two_opt(D: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Best-improvement 2-opt with fixed end points, until no reversal shortens the path."""
    p = path.copy()
    m = len(p)
    if m < 4:
        return p
    while True:
        a, b = p[:-1], p[1:]
        e = D[a, b]
        Da, Db = D[a], D[b]
        delta = Da[:, a] + Db[:, b] - e[:, None] - e[None, :]
        delta = np.triu(delta, 2)
        idx = int(delta.argmin())
        i, j = divmod(idx, m - 1)
        if delta[i, j] >= -EPS:
            return p
        p[i + 1 : j + 1] = p[i + 1 : j + 1][::-1].copy()


def or_opt_move(D: np.ndarray, path: np.ndarray, max_seg: int = 3) -> np.ndarray | None:
    """The best Or-opt move (a segment of 1..``max_seg`` points relocated, possibly
    reversed, into another edge), or ``None`` when none shortens the path."""
    m = len(path)
    best_delta, best = -EPS, None
    a_all, b_all = path[:-1], path[1:]
    e = D[a_all, b_all]
    for seg in range(1, min(max_seg, m - 2) + 1):
        first = np.arange(1, m - seg)  # segment positions first .. first+seg-1
        last = first + seg - 1
        pf, pl = path[first], path[last]
        prev, nxt = path[first - 1], path[last + 1]
        gain = D[prev, pf] + D[pl, nxt] - D[prev, nxt]  # (ns,)
        Df, Dl = D[pf], D[pl]
        fwd = Df[:, a_all] + Dl[:, b_all]  # segment kept: a -> pf ... pl -> b
        rev = Dl[:, a_all] + Df[:, b_all]
        ins = np.minimum(fwd, rev) - e[None, :]
        k = np.arange(m - 1)
        ok = (k[None, :] <= first[:, None] - 2) | (k[None, :] >= last[:, None] + 1)
        delta = np.where(ok, ins - gain[:, None], np.inf)
        idx = int(delta.argmin())
        s, k0 = divmod(idx, m - 1)
        if delta[s, k0] < best_delta:
            best_delta = float(delta[s, k0])
            best = (int(first[s]), seg, int(k0), bool(rev[s, k0] < fwd[s, k0]))
    if best is None:
        return None
    return relocate_segment(path, *best)


def relocate_segment(path: np.ndarray, first: int, length: int, edge: int, reverse: bool) -> np.ndarray:
    """``path`` with its ``length`` points from position ``first`` moved (reversed if ``reverse``) into
    edge ``edge`` (``path[edge]``–``path[edge + 1]``) of the original path: an Or-opt move."""
    segment = path[first : first + length]
    if reverse:
        segment = segment[::-1]
    rest = np.concatenate((path[:first], path[first + length :]))
    at = edge if edge < first else edge - length  # the edge shifts when it lies after the removed segment
    return np.concatenate((rest[: at + 1], segment, rest[at + 1 :]))


def shorten(D: np.ndarray, path: np.ndarray) -> np.ndarray:
    """2-opt and Or-opt alternately until neither shortens the path."""
    p = two_opt(D, path)
    while True:
        q = or_opt_move(D, p)
        if q is None:
            return p
        p = two_opt(D, q)


def greedy_insert(
    D: np.ndarray,
    path: np.ndarray,
    length: float,
    cand: np.ndarray,
    scores: np.ndarray,
    limit: float,
    *,
    rule: str = "ratio",
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, float, np.ndarray]:
    """Insert candidates one at a time at their cheapest position while any fits.

    ``rule="cheapest"`` picks the smallest extra length (the classic cheapest
    insertion), ``rule="ratio"`` the largest score / extra length; ``noise > 0``
    multiplies the ratios by ``1 + noise * U(0, 1)`` (randomised recreate).
    Returns the new path, its length and the candidates left out.
    """
    cand = np.asarray(cand, dtype=np.intp)
    if len(cand) == 0:
        return path, length, cand
    C = insertion_matrix(D, path, cand)
    rows = D[cand]
    rank = np.arange(len(cand))
    alive = np.ones(len(cand), dtype=bool)
    ratio_base = scores[cand]
    while True:
        pos = C.argmin(axis=1)
        cost = C[rank, pos]
        feas = alive & (length + cost <= limit)
        if not feas.any():
            break
        if rule == "cheapest":
            pick = int(np.where(feas, cost, np.inf).argmin())
        else:
            key = ratio_base / np.maximum(cost, EPS)
            if noise > 0.0:
                key *= 1.0 + noise * rng.random(len(cand))
            pick = int(np.where(feas, key, -np.inf).argmax())
        j, k = int(cand[pick]), int(pos[pick])
        length += float(cost[pick])
        path = insert_at(path, k, j)
        alive[pick] = False
        a, b = path[k], path[k + 2]
        c1 = rows[:, a] + rows[:, j] - D[a, j]
        c2 = rows[:, j] + rows[:, b] - D[j, b]
        C = np.concatenate((C[:, :k], c1[:, None], c2[:, None], C[:, k + 1 :]), axis=1)
    return path, length, cand[alive]
