"""Problem-specific local search of the memetic method (``coverage plan --method memetic``; beyond
the thesis, issue 17 item 4).

Written by hand because pymoo has no local search for an object-typed chromosome, and the moves need
the problem's structure: flights, the wait before each take-off, and where the evaluator's objectives
change. Every candidate is scored by the one evaluator (:func:`airsurv_opt.evaluation.coverage.score`,
vectorised over a batch of candidates); nothing here computes an objective of its own.

The chromosome is the EA's :class:`~airsurv_opt.heuristics.moea.chromosome.Plan` with one extension:
wait slots ``slots[a][w]`` may be fractional, so take-offs leave the T_h grid (the evaluator's time
table multiplies them by T_h as for integers, Fig. 2.4 / (2.25)). The bounds are the problem's, not
the chromosome's: a wait after a downtime lies in [0, (T^dmax - T^dmin)/T_h] ((2.17)-(2.18)), the first
take-off in [0, Tm] ((2.19), (2.23)).

Moves (each keeps (2.13), (2.16)-(2.19) or is dropped before scoring):

* :func:`retime`, an exact line search per take-off: the wait of one flight changes by delta, either
  shifting the aircraft's later flights with it ("tail") or taking the difference out of the next
  wait ("one": the flight alone moves). f1 ((2.7)-(2.9), closed windows) is a step function of delta
  that only changes where a moved visit reaches a window end; f3 ((2.6), (2.34)) is piecewise linear
  with kinks where a revisit gap equals Tr, where two visits of a POI swap order, and where a first
  visit passes Tr. The maximum over the feasible interval is therefore at one of those breakpoints or
  at an end of the interval, and all of them are scored (exact for that coordinate).
* :func:`path_search`, first improvement in seeded random batches over: drop a visit (shortens the
  flight; a one-visit flight is dropped), insert a nearby POI, replace a visit by a nearby POI, 2-opt
  reversal (re-route: same visits, another order and length), relocate a visit by up to 3 positions,
  transfer a visit to another flight (of any aircraft) next to a POI near it, and append a one-visit
  flight after the aircraft's last one. By default a changed flight leaves the
  later take-offs where they were (the next wait absorbs the change), else they shift.
* :func:`local_search` alternates the two until neither improves or the evaluation budget is spent.

Acceptance is lexicographic in the §2.5.6 decision rule (:func:`select_keys`): with ``select="ws"``
the weighted sum (2.36), then two tie-breaks that guide the search across plateaus of (2.36): fewer
sliding windows at the minimum coverage (f1 (2.9) only grows when every such window gains a POI), and
a shorter total distance f4 (2.37) (so moves that only shorten flights are taken); with "feasible-ws"
plans meeting (2.20) come first. An accepted move is a strict improvement, so the search cannot cycle.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from airsurv_opt.evaluation.coverage import MissionPlan, flatten, score, weighted_sum
from airsurv_opt.heuristics.moea.chromosome import TOL, Context, Plan
from airsurv_opt.instances.coverage import CoverageInstance

#: per-column tolerances of the keys (feasible, [revisit met, [f3]], ws, -f4)
_TOL_WS, _TOL_F3, _TOL_F4 = 1e-10, 1e-9, 1e-7


def _never() -> bool:
    return False


# ------------------------------------------------------------------ acceptance (§2.5.6 decision rule)


def select_keys(r: dict, weights: Sequence[float], select: str,
                inst: CoverageInstance) -> tuple[np.ndarray, np.ndarray]:
    """Lexicographic keys (larger is better) of scored plans ``r`` (:func:`score`'s dict) for the
    decision rule ``select`` of :func:`~airsurv_opt.heuristics.moea.methods.choose_plan`, and their
    column tolerances. Infeasible plans get -inf everywhere but the first column."""
    ws = weighted_sum(inst, r["f1"], r["f2"], r["f3"], weights)  # (2.36)
    feas = r["feasible"].astype(float)
    ok = (r["f3"] >= -1e-9).astype(float)  # (2.20) met
    # tie-breaks after ws: fewer windows at the minimum coverage of (2.9) (a plateau move towards a
    # larger f1, which needs every such window covered once more), then a shorter distance f4 (2.37)
    guide = [-r["n_f1_windows"].astype(float), -r["f4"]]
    if select == "ws":
        cols, tol = [feas, ws, *guide], [0.5, _TOL_WS, 0.5, _TOL_F4]
    elif select == "feasible-ws":
        cols, tol = [feas, ok, ws, *guide], [0.5, 0.5, _TOL_WS, 0.5, _TOL_F4]
    else:  # min-violation
        cols, tol = [feas, ok, np.where(ok > 0, 0.0, r["f3"]), ws, *guide], [0.5, 0.5, _TOL_F3, _TOL_WS, 0.5, _TOL_F4]
    K = np.column_stack(cols)
    K[feas < 0.5, 1:] = -np.inf
    return K, np.array(tol)


def lex_better(a: np.ndarray, b: np.ndarray, tol: np.ndarray) -> bool:
    """Is key ``a`` strictly better than ``b`` (first column differing by more than its tolerance)?"""
    for x, y, t in zip(a, b, tol):
        if x > y + t:
            return True
        if x < y - t:
            return False
    return False


def lex_best(K: np.ndarray, tol: np.ndarray) -> int:
    """Index of the best row of ``K`` (ties within tolerance: the first)."""
    cand = np.arange(len(K))
    for c in range(K.shape[1]):
        col = K[cand, c]
        top = col.max()
        if not np.isfinite(top):
            continue
        cand = cand[col >= top - tol[c]]
    return int(cand[0])


@dataclass
class Scorer:
    """Scores batches of plans with the one evaluator and keeps count (the search budget is in evaluations)."""

    inst: object
    weights: Sequence[float]
    select: str
    n_evals: int = 0
    tol: np.ndarray | None = None  # column tolerances of the keys (set by the first call)

    def keys(self, plans: Sequence) -> np.ndarray:
        self.n_evals += len(plans)
        K, self.tol = select_keys(score(self.inst, flatten(list(plans))), self.weights, self.select, self.inst)
        return K


@dataclass
class EpsilonScorer(Scorer):
    """Keys of the epsilon-constraint method on (f1, f2, f3): f1 >= ``f1_min`` first, then the larger
    f2 (``f2_min`` None), or f2 >= ``f2_min`` and then the larger f3; ties: the larger ws. Used by the
    memetic method's front sweep, which fills the front between the plans of largest ws."""

    f1_min: float = 0.0
    f2_min: float | None = None

    def keys(self, plans: Sequence) -> np.ndarray:
        self.n_evals += len(plans)
        r = score(self.inst, flatten(list(plans)))
        ws = weighted_sum(self.inst, r["f1"], r["f2"], r["f3"], self.weights)
        feas = r["feasible"].astype(float)
        lvl1 = (r["f1"] >= self.f1_min - 0.5).astype(float)
        if self.f2_min is None:
            cols, tol = [feas, lvl1, r["f2"], r["f3"], ws], [0.5, 0.5, 0.5, _TOL_F3, _TOL_WS]
        else:
            lvl2 = (r["f2"] >= self.f2_min - 0.5).astype(float)
            cols, tol = [feas, lvl1, lvl2, r["f3"], ws], [0.5, 0.5, 0.5, _TOL_F3, _TOL_WS]
        K = np.column_stack(cols)
        K[feas < 0.5, 1:] = -np.inf
        self.tol = np.array(tol)
        return K


# ------------------------------------------------------------------ schedule helpers


def wait_cap(ctx: Context, a: int) -> float:
    """Largest wait after a downtime, in slots: (T^dmax - T^dmin) / T_h ((2.17)-(2.18)), not floored."""
    return max(float(ctx.inst.ac_dmax[a] - ctx.inst.ac_dmin[a]) / ctx.Th, 0.0)


def takeoffs(ctx: Context, plan: Plan, a: int) -> list[float]:
    """Take-off times of aircraft a (Fig. 2.4 time table, fractional waits allowed)."""
    out, t = [], 0.0
    for w, (s, d) in enumerate(zip(plan.slots[a], plan.durs[a])):
        t += s * ctx.Th + (ctx.dmin[a] if w else 0.0)
        out.append(t)
        t += d
    return out


def _visit_times(ctx: Context, a: int, path: list[int], t0: float) -> list[float]:
    """Visit times of one flight taking off at t0 ((2.3))."""
    D, v = ctx.Dl, ctx.speed[a]
    out, t, prev = [], t0, ctx.base[a]
    for i in path:
        t += D[prev][i] / v
        out.append(t)
        prev = i
    return out


def _shallow(plan: Plan, a: int) -> Plan:
    """A copy that owns aircraft a's lists (the rest is shared and must not be changed in place)."""
    paths, slots, durs = list(plan.paths), list(plan.slots), list(plan.durs)
    paths[a], slots[a], durs[a] = list(paths[a]), list(slots[a]), list(durs[a])
    return Plan(paths, slots, durs)


def plan_from_mission(ctx: Context, mp: MissionPlan) -> Plan | None:
    """A :class:`MissionPlan` (e.g. a MILP incumbent) as a chromosome with fractional waits: flights in
    take-off order, waits clamped to the problem's bounds (a MILP's tolerances can leave a downtime a
    hair below T^dmin), a last landing a hair after Tm taken out of the latest waits. None when the
    plan cannot be represented (a flight too long, a schedule that does not fit)."""
    paths, slots, durs = [], [], []
    for a in range(ctx.inst.n_aircraft):
        fl = sorted((t, list(p)) for t, p in zip(mp.takeoff[a], mp.paths[a]) if p)
        pa, sa, da = [], [], []
        landing = None
        for t, p in fl:
            d = ctx.dur(a, p)
            if d > ctx.tf[a] + TOL:
                return None
            wait = t if landing is None else t - landing - ctx.dmin[a]
            cap = np.inf if landing is None else wait_cap(ctx, a) * ctx.Th
            wait = min(max(wait, 0.0), cap)
            landing = (landing + ctx.dmin[a] if landing is not None else 0.0) + wait + d
            pa.append(p)
            sa.append(wait / ctx.Th)
            da.append(d)
        excess = (landing or 0.0) - ctx.Tm
        for w in range(len(sa) - 1, -1, -1):
            if excess <= 0:
                break
            cut = min(sa[w] * ctx.Th, excess)
            sa[w] -= cut / ctx.Th
            excess -= cut
        if excess > TOL:
            return None
        paths.append(pa), slots.append(sa), durs.append(da)
    return Plan(paths, slots, durs)


# ------------------------------------------------------------------ exact line search on take-offs


def _retime_candidates(ctx: Context, plan: Plan, a: int, w: int, mode: str, max_cand: int,
                       rng: np.random.Generator) -> np.ndarray:
    """Shifts delta (h) of flight w's take-off worth scoring (module docstring): the interval ends and
    the breakpoints of f1 and f3 inside the feasible interval."""
    inst = ctx.inst
    n = len(plan.paths[a])
    x = plan.slots[a][w] * ctx.Th
    cap = np.inf if w == 0 else wait_cap(ctx, a) * ctx.Th
    lo, hi = -x, cap - x
    if mode == "tail" or w == n - 1:
        hi = min(hi, ctx.Tm - ctx.end_time(plan, a))  # (2.19)
        moving = range(w, n)
    else:  # the next wait takes the difference: it stays in [0, cap] ((2.17)-(2.18))
        y = plan.slots[a][w + 1] * ctx.Th
        hi = min(hi, y)
        lo = max(lo, y - wait_cap(ctx, a) * ctx.Th)
        moving = range(w, w + 1)
    if hi - lo <= 1e-12:
        return np.zeros(0)
    tk = takeoffs(ctx, plan, a)
    tm, pm = [], []
    for v in moving:
        tm += _visit_times(ctx, a, plan.paths[a][v], tk[v])
        pm += plan.paths[a][v]
    ts, ps = [], []
    for b in range(inst.n_aircraft):
        tb = tk if b == a else takeoffs(ctx, plan, b)
        for v, p in enumerate(plan.paths[b]):
            if b == a and v in moving:
                continue
            ts += _visit_times(ctx, b, p, tb[v])
            ps += p
    tm, pm, ts, ps = np.array(tm), np.array(pm, dtype=np.int64), np.array(ts), np.array(ps, dtype=np.int64)
    d, Tc, NT, Tr = inst.window_step_h, inst.window_h, inst.n_windows, inst.revisit_h
    ends = np.concatenate([np.arange(NT) * d, np.arange(NT) * d + Tc])  # window ends (2.7)
    parts = [np.array([lo, hi]), (ends[None, :] - tm[:, None]).ravel(), Tr - tm]  # (2.34): first visit at Tr
    if len(ts):
        same = pm[:, None] == ps[None, :]
        gap = (ts[None, :] - tm[:, None])[same]  # (2.6): a moved visit meets a fixed one of its POI
        parts += [gap, gap + Tr, gap - Tr]
    cand = np.concatenate(parts)
    cand = cand[(cand >= lo - 1e-12) & (cand <= hi + 1e-12)]
    cand = np.clip(cand, lo, hi)
    cand = np.unique(np.round(cand, 10))
    cand = cand[np.abs(cand) > 1e-10]
    if len(cand) > max_cand:
        keep = rng.choice(len(cand), size=max_cand - 2, replace=False)
        cand = np.unique(np.concatenate([cand[keep], [lo, hi]]))
        cand = cand[np.abs(cand) > 1e-10]
    return cand


def _shifted(ctx: Context, plan: Plan, a: int, w: int, mode: str, delta: float) -> Plan:
    q = _shallow(plan, a)
    q.slots[a][w] = max(q.slots[a][w] + delta / ctx.Th, 0.0)
    if mode == "one" and w + 1 < len(q.slots[a]):
        q.slots[a][w + 1] = max(q.slots[a][w + 1] - delta / ctx.Th, 0.0)
    return q


def best_shift(ctx: Context, scorer: Scorer, plan: Plan, a: int, w: int, mode: str, rng: np.random.Generator,
               max_cand: int = 256) -> tuple[Plan | None, np.ndarray | None]:
    """The exact line search of the module docstring on one take-off: the best plan (and its key) over
    the breakpoints of shifting flight w of aircraft a (``mode`` "tail": with the later flights; "one":
    alone, the next wait absorbs the shift); None when the flight cannot move. Exact (the best shift
    of the interval) unless there are more than ``max_cand`` breakpoints (then a seeded sample)."""
    cand = _retime_candidates(ctx, plan, a, w, mode, max_cand, rng)
    if not len(cand):
        return None, None
    qs = [_shifted(ctx, plan, a, w, mode, float(dl)) for dl in cand]
    K = scorer.keys(qs)
    k = lex_best(K, scorer.tol)
    return qs[k], K[k]


def retime(ctx: Context, scorer: Scorer, plan: Plan, key: np.ndarray, rng: np.random.Generator,
           budget: int, max_cand: int = 256, max_passes: int = 4,
           deadline_passed: Callable[[], bool] = _never) -> tuple[Plan, np.ndarray, bool]:
    """Coordinate ascent over the take-off waits, each step the exact line search of the module
    docstring; stops after a pass without improvement (then the third value is True: no single
    take-off shift improves), ``max_passes`` passes, ``budget`` evaluations or ``deadline_passed()``."""
    start = scorer.n_evals
    for _ in range(max_passes):
        improved = False
        for a in range(ctx.inst.n_aircraft):
            for w in range(len(plan.paths[a])):
                for mode in ("tail", "one"):
                    if scorer.n_evals - start >= budget or deadline_passed():
                        return plan, key, False
                    if mode == "one" and w == len(plan.paths[a]) - 1:
                        continue
                    q, kq = best_shift(ctx, scorer, plan, a, w, mode, rng, max_cand)
                    if q is not None and lex_better(kq, key, scorer.tol):
                        plan, key, improved = q, kq, True
        if not improved:
            return plan, key, True
    return plan, key, False


# ------------------------------------------------------------------ path moves


def _with_path(ctx: Context, plan: Plan, a: int, w: int, path: list[int], d: float) -> Plan | None:
    """Flight w of aircraft a flies ``path`` of duration ``d`` (checked against (2.1), (2.16) by the
    caller); the next wait absorbs the change of duration so the later take-offs stay when it can
    ((2.17)-(2.18)), else they shift; a last landing after Tm (2.19) is pulled back by earlier
    take-offs (:func:`_within_horizon`), else None."""
    q = _shallow(plan, a)
    change = d - q.durs[a][w]
    q.paths[a][w], q.durs[a][w] = path, d
    if w + 1 < len(q.slots[a]):
        y = q.slots[a][w + 1] - change / ctx.Th
        if -1e-12 <= y <= wait_cap(ctx, a) + 1e-12:
            q.slots[a][w + 1] = min(max(y, 0.0), wait_cap(ctx, a))
            return q
    return _within_horizon(ctx, q, a, w)


def _within_horizon(ctx: Context, q: Plan, a: int, w: int) -> Plan | None:
    """``q`` with aircraft a's last landing pulled back to Tm (2.19) by shortening the waits before flight
    w and the flights before it, latest first ((2.17) holds: a wait never goes below 0); None if they
    cannot absorb the excess. ``q`` owns aircraft a's lists (:func:`_shallow`)."""
    excess = ctx.end_time(q, a) - ctx.Tm
    for k in range(w, -1, -1):
        if excess <= TOL:
            break
        take = min(q.slots[a][k] * ctx.Th, excess)
        q.slots[a][k] -= take / ctx.Th
        excess -= take
    return None if excess > TOL else q


def _without_flight(ctx: Context, plan: Plan, a: int, w: int) -> Plan:
    """Flight w dropped; the next flight keeps its take-off when its wait allows (else it moves earlier)."""
    tk = takeoffs(ctx, plan, a)
    q = _shallow(plan, a)
    del q.paths[a][w], q.slots[a][w], q.durs[a][w]
    if w < len(q.paths[a]):
        if w == 0:
            q.slots[a][0] = tk[w + 1] / ctx.Th
        else:
            free = tk[w + 1] - (tk[w - 1] + plan.durs[a][w - 1] + ctx.dmin[a])
            q.slots[a][w] = min(max(free / ctx.Th, 0.0), wait_cap(ctx, a))
    return q


def _with_new_flight(ctx: Context, plan: Plan, a: int, i: int) -> Plan | None:
    """A one-visit flight b_a -> i -> b_a after aircraft a's last flight, as early as (2.17) allows (earlier
    take-offs making room before Tm, :func:`_within_horizon`)."""
    d = ctx.dur(a, [i])
    if d > ctx.tf[a] + TOL:
        return None
    q = _shallow(plan, a)
    q.paths[a].append([i]), q.slots[a].append(0.0), q.durs[a].append(d)
    return _within_horizon(ctx, q, a, len(q.paths[a]) - 1)


class _Moves:
    """The path neighbourhood of a plan as a list of lazily applied moves (module docstring)."""

    def __init__(self, ctx: Context, n_near: int = 6):
        self.ctx = ctx
        S = ctx.inst.n_pois
        D = np.asarray(ctx.inst.dist)[:S, :S]
        order = np.argsort(D + np.diag(np.full(S, np.inf)), axis=1, kind="stable")
        self.near = [list(map(int, order[i, : min(n_near, S - 1)])) for i in range(S)]
        self.base_near = []
        for a in range(ctx.inst.n_aircraft):
            reach = np.flatnonzero(ctx.inst.poi_reach[a])
            db = np.asarray(ctx.inst.dist)[ctx.base[a], reach]
            self.base_near.append([int(reach[k]) for k in np.argsort(db, kind="stable")[:n_near]])

    def enumerate(self, plan: Plan) -> list[tuple]:
        out: list[tuple] = []
        for a, pa in enumerate(plan.paths):
            for w, p in enumerate(pa):
                n = len(p)
                for k in range(n):
                    out.append(("drop", a, w, k))
                    for i in self.near[p[k]]:
                        out.append(("swap", a, w, k, i))
                    for j in range(max(0, k - 3), min(n, k + 4)):
                        if j != k:
                            out.append(("relocate", a, w, k, j))
                for k in range(n + 1):
                    around = set()
                    for nb in (p[k - 1] if k > 0 else None, p[k] if k < n else None):
                        if nb is not None:
                            around.update(self.near[nb])
                            around.add(nb)
                    if not around:
                        around.update(self.base_near[a])
                    for i in sorted(around):
                        out.append(("insert", a, w, k, i))
                for k1 in range(n - 1):
                    for k2 in range(k1 + 1, n):
                        out.append(("2opt", a, w, k1, k2))
            for i in self.base_near[a]:
                out.append(("newflight", a, i))
        # transfer a visit to another flight, next to a POI near it (moves coverage between periods)
        adj = defaultdict(list)
        for a, pa in enumerate(plan.paths):
            for w, p in enumerate(pa):
                for j in range(len(p) + 1):
                    for nb in {p[j - 1] if j > 0 else None, p[j] if j < len(p) else None} - {None}:
                        adj[nb].append((a, w, j))
        for a, pa in enumerate(plan.paths):
            for w, p in enumerate(pa):
                if len(p) < 2:
                    continue
                for k, i in enumerate(p):
                    spots = sorted({s for x in self.near[i] for s in adj[x] if s[:2] != (a, w)})
                    out += [("transfer", a, w, k, *s) for s in spots]
        return out

    def apply(self, plan: Plan, mv: tuple) -> Plan | None:
        """The plan after move ``mv``, or None when it breaks (2.1) i != j, (2.16) or (2.19). The
        change of flight length is computed from the legs it touches (d is a symmetric shortest-path
        metric), so infeasible moves cost no copy."""
        ctx, kind = self.ctx, mv[0]
        if kind == "newflight":
            return _with_new_flight(ctx, plan, mv[1], mv[2])
        if kind == "transfer":
            q = self.apply(plan, ("drop", *mv[1:4]))
            i = plan.paths[mv[1]][mv[2]][mv[3]]
            return None if q is None else self.apply(q, ("insert", *mv[4:7], i))
        a, w = mv[1], mv[2]
        p = plan.paths[a][w]
        D, b = ctx.Dl, ctx.base[a]
        seq = [b, *p, b]  # seq[k + 1] = p[k]
        if kind == "drop":
            if len(p) == 1:
                return _without_flight(ctx, plan, a, w)
            k = mv[3]
            u, x, y = seq[k], seq[k + 1], seq[k + 2]
            if u == y:  # (2.1): the neighbours would be the same POI
                return None
            delta = D[u][y] - D[u][x] - D[x][y]
            new = p[:k] + p[k + 1:]
        elif kind == "swap":
            k, i = mv[3], mv[4]
            u, x, y = seq[k], seq[k + 1], seq[k + 2]
            if i in (u, x, y):
                return None
            delta = D[u][i] + D[i][y] - D[u][x] - D[x][y]
            new = list(p)
            new[k] = i
        elif kind == "insert":
            k, i = mv[3], mv[4]
            u, y = seq[k], seq[k + 1]
            if i in (u, y):
                return None
            delta = D[u][i] + D[i][y] - D[u][y]
            new = p[:k] + [i] + p[k:]
        elif kind == "2opt":
            k1, k2 = mv[3], mv[4]
            u, x, y, z = seq[k1], seq[k1 + 1], seq[k2 + 1], seq[k2 + 2]
            if u == y or x == z:
                return None
            delta = D[u][y] + D[x][z] - D[u][x] - D[y][z]
            new = p[:k1] + p[k1:k2 + 1][::-1] + p[k2 + 1:]
        else:  # relocate
            new = list(p)
            v = new.pop(mv[3])
            new.insert(mv[4], v)
            if any(i == j for i, j in zip(new[:-1], new[1:])):
                return None
            delta = (ctx.dur(a, new) - plan.durs[a][w]) * ctx.speed[a]
        if new == p:
            return None
        d = plan.durs[a][w] + delta / ctx.speed[a]
        if d > ctx.tf[a] + TOL:  # (2.16)
            return None
        return _with_path(ctx, plan, a, w, new, d)


def path_search(ctx: Context, scorer: Scorer, plan: Plan, key: np.ndarray, rng: np.random.Generator,
                budget: int, moves: _Moves | None = None, batch: int = 64,
                deadline_passed: Callable[[], bool] = _never) -> tuple[Plan, np.ndarray, bool]:
    """First improvement over the path moves: the neighbourhood in seeded random order, scored in
    batches; the best improving candidate of a batch is taken and the neighbourhood rebuilt. Stops at
    a local optimum (a whole neighbourhood without improvement; third value True), after ``budget``
    evaluations or when ``deadline_passed()``."""
    moves = moves or _Moves(ctx)
    start = scorer.n_evals
    while scorer.n_evals - start < budget:
        nbh = moves.enumerate(plan)
        order = rng.permutation(len(nbh))
        improved = False
        for s in range(0, len(order), batch):
            qs = [q for q in (moves.apply(plan, nbh[k]) for k in order[s:s + batch]) if q is not None]
            if not qs:
                continue
            K = scorer.keys(qs)
            k = lex_best(K, scorer.tol)
            if lex_better(K[k], key, scorer.tol):
                plan, key, improved = qs[k], K[k], True
                break
            if scorer.n_evals - start >= budget or deadline_passed():
                return plan, key, False
        if not improved:
            return plan, key, True
        if deadline_passed():
            break
    return plan, key, False


def local_search(ctx: Context, scorer: Scorer, plan: Plan, rng: np.random.Generator, budget: int,
                 moves: _Moves | None = None, key: np.ndarray | None = None,
                 deadline_passed: Callable[[], bool] = _never) -> tuple[Plan, np.ndarray, bool]:
    """Alternate :func:`retime` and :func:`path_search` from ``plan`` until neither improves, the
    budget (evaluations) is spent or ``deadline_passed()``; returns a deep copy of the best plan, its
    key, and whether it is a local optimum of both neighbourhoods (else the search was cut short)."""
    start = scorer.n_evals
    if key is None:
        key = scorer.keys([plan])[0]
    moves = moves or _Moves(ctx)
    while True:
        before = key
        complete = True
        for step in (retime, path_search):
            left = budget - (scorer.n_evals - start)
            if left <= 0 or deadline_passed():
                return plan.copy(), key, False
            if step is retime:
                plan, key, done = retime(ctx, scorer, plan, key, rng, left, deadline_passed=deadline_passed)
            else:
                plan, key, done = path_search(ctx, scorer, plan, key, rng, left, moves,
                                              deadline_passed=deadline_passed)
            complete &= done
        if not lex_better(key, before, scorer.tol):
            return plan.copy(), key, complete
