"""Genetic operators of §2.5.5: crossover per single-period path, the Remove / Insert /
Reschedule mutation of Algorithm 2, and the repair.

Every operator keeps a plan feasible w.r.t. (2.13)-(2.19): a move that would break the
maximum flight time or the mission time is undone, as in the thesis.

Choices made here where Algorithm 2 is not specific:

* Remove visits the AOIs in random order (Algorithm 2 loops "for e in E" and breaks at
  the first hit, which in a fixed order would always strike the first AOI) and only
  strikes an AOI when the path also visits another AOI, so the flight never empties.
* Insert picks a run of successive POIs of one AOI in the path, a segment of length
  1..min(run, |S_e|) of it, and inserts it at a random locus adjacent to a POI of the
  same AOI (the revisit of Fig. 2.5), never next to the same POI.
* Repair (after both operators) drops a trailing flight that would land after Tm and,
  when ``fill_tail``, appends library flights while the remaining time allows one
  (§2.5.1: the mission ends with slots only when no flight fits any more).
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.heuristics.moea.chromosome import TOL, Context, Plan, feasible_aircraft


def crossover(ctx: Context, p1: Plan, p2: Plan, rng: np.random.Generator) -> tuple[Plan, Plan]:
    """Exchange single-period paths (same aircraft) flight by flight with p_c^s; take-off
    slots stay; a swap after which a child ends past Tm is undone."""
    c1, c2 = p1.copy(), p2.copy()
    for a in range(ctx.inst.n_aircraft):
        for w in range(min(len(c1.paths[a]), len(c2.paths[a]))):
            if rng.random() >= ctx.p_cs:
                continue
            c1.paths[a][w], c2.paths[a][w] = c2.paths[a][w], c1.paths[a][w]
            c1.durs[a][w], c2.durs[a][w] = c2.durs[a][w], c1.durs[a][w]
            if ctx.end_time(c1, a) > ctx.Tm + TOL or ctx.end_time(c2, a) > ctx.Tm + TOL:
                c1.paths[a][w], c2.paths[a][w] = c2.paths[a][w], c1.paths[a][w]
                c1.durs[a][w], c2.durs[a][w] = c2.durs[a][w], c1.durs[a][w]
    return c1, c2


def _dedupe(path: list[int]) -> list[int]:
    out = []
    for v in path:
        if not out or out[-1] != v:
            out.append(v)
    return out


def move_remove(ctx: Context, path: list[int], rng: np.random.Generator) -> list[int] | None:
    """Remove {i in sp_aw} that is a proper subset of S_e (Algorithm 2, lines 4-10)."""
    aois = {ctx.poi_aoi[i] for i in path}
    if len(aois) < 2:
        return None
    for e in rng.permutation(len(ctx.aoi_sets)):
        e = int(e)
        if e not in aois:
            continue
        visited = {i for i in path if ctx.poi_aoi[i] == e}
        if visited < ctx.aoi_sets[e]:  # proper subset
            return _dedupe([i for i in path if ctx.poi_aoi[i] != e])
    return None


def move_insert(ctx: Context, path: list[int], rng: np.random.Generator) -> list[int] | None:
    """Insert a gene segment GS within one AOI after a locus (Algorithm 2, lines 11-13)."""
    n = len(path)
    if n == 0:
        return None
    runs, s = [], 0
    for k in range(1, n + 1):
        if k == n or ctx.poi_aoi[path[k]] != ctx.poi_aoi[path[s]]:
            runs.append((s, k))
            s = k
    s, t = runs[int(rng.integers(len(runs)))]
    e = ctx.poi_aoi[path[s]]
    L = int(rng.integers(1, min(t - s, len(ctx.aoi_sets[e])) + 1))
    st = int(rng.integers(s, t - L + 1))
    seg = path[st:st + L]
    loci = [j for j in range(n + 1)
            if ((j > 0 and ctx.poi_aoi[path[j - 1]] == e) or (j < n and ctx.poi_aoi[path[j]] == e))
            and (j == 0 or path[j - 1] != seg[0]) and (j == n or path[j] != seg[-1])]
    if not loci:
        return None
    j = loci[int(rng.integers(len(loci)))]
    return path[:j] + seg + path[j:]


def mutate(ctx: Context, plan: Plan, rng: np.random.Generator) -> Plan:
    """Algorithm 2 on a copy of ``plan``: per flight, Remove with p_rm, Insert with p_in,
    else Reschedule (a no-op when ``ctx.wait`` is False: Method-3); a move that breaks
    (2.16) or (2.19) is undone."""
    p_rm, p_in = ctx.p_rm, ctx.p_in
    q = plan.copy()
    for a in range(ctx.inst.n_aircraft):
        for w in range(len(q.paths[a])):
            r = rng.random()
            old_path, old_dur, old_slot = q.paths[a][w], q.durs[a][w], q.slots[a][w]
            if r < p_rm:
                new = move_remove(ctx, old_path, rng)
                if new is None:
                    continue
                q.paths[a][w], q.durs[a][w] = new, ctx.dur(a, new)
            elif r < p_rm + p_in:
                new = move_insert(ctx, old_path, rng)
                if new is None:
                    continue
                q.paths[a][w], q.durs[a][w] = new, ctx.dur(a, new)
            else:
                if not ctx.wait:  # Method-3: no Reschedule
                    continue
                q.slots[a][w] = ctx.slot(a, rng, first=w == 0)  # Reschedule t_b1aw
            if not feasible_aircraft(ctx, q, a):  # Algorithm 2, lines 18-20: undo
                q.paths[a][w], q.durs[a][w], q.slots[a][w] = old_path, old_dur, old_slot
    return q


def repair(ctx: Context, plan: Plan, rng: np.random.Generator | None) -> Plan:
    """Drop flights that break (2.16)/(2.19) from the end; optionally fill the tail."""
    plan._key = None
    for a in range(ctx.inst.n_aircraft):
        while plan.paths[a] and not feasible_aircraft(ctx, plan, a):
            # the offending flight is the last one for (2.19); a too long flight (2.16) is removed where it is
            bad = [w for w, d in enumerate(plan.durs[a]) if d > ctx.tf[a] + TOL]
            w = bad[0] if bad else len(plan.paths[a]) - 1
            del plan.paths[a][w], plan.durs[a][w], plan.slots[a][w]
        if ctx.fill_tail and rng is not None:
            ctx.add_flights(plan, a, rng)
    return plan
