"""Cyclic patrol plans for multi-period coverage (beyond the thesis; issue 17).

The thesis's EA (§2.5) assembles plans from Algorithm 1's single-period paths; on the
thesis's own scenarios it leaves most of the aircraft's capacity unused (scenario 1: f2 about
400 of the 545 visits the flight-time relaxation allows). This constructor starts from the
structure good plans have: every aircraft sweeps a fixed cycle through its cells, over and
over, flight after flight, at minimum downtime, so that every cell is revisited about once per
cycle time plus the time on the ground.

1. **Partitions.** Each AOI is given to a non-empty set of aircraft that reach its cells
   (every combination while there are at most ``MAX_PARTITIONS``; otherwise each AOI to one
   aircraft, every way while that stays within the cap, else to the nearest one; and the
   all-shared partition).
2. **Cycles.** Each aircraft's cells are ordered by a TSP tour (networkx's Christofides tour
   improved by threshold accepting).
3. **Flights** (:func:`patrol_plan`), simulated in take-off order over all aircraft: a flight
   takes off at landing + T^dmin ((2.17), zero wait), enters its cycle at the rotation and
   direction that maximise the smallest slack to the cells' deadlines (the end of the next
   sliding window (2.7)-(2.9) without a visit, and last visit + Tr (2.20)), follows the cycle
   while the return to base still fits (2.16), (2.19), and fills the rest of the flight with
   the nearest cells. A flight ends when no cell fits; an aircraft stops when no flight fits.
4. **Local search.** The best starts (by the weighted sum (2.36)) are improved by the memetic
   method's local search (:func:`~airsurv_opt.heuristics.moea.local_search.local_search`:
   take-offs off the T_h grid, drop/insert/swap/2-opt/relocate moves, added flights).
5. **Kicks** (iterated local search): a few random flights of the incumbent lose a random run of
   visits (:func:`kick`), the local search repairs the plan, and the result replaces the
   incumbent when its weighted sum is not smaller.

Every plan is scored by the one evaluator (:mod:`airsurv_opt.evaluation.coverage`). The
method is seeded (the TSP and the local search) and deterministic unless the time limit cuts
a local search short (``stats["deterministic"]``).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from airsurv_opt import params
from airsurv_opt.evaluation.coverage import TOL, MissionPlan, decode, evaluate_plan
from airsurv_opt.heuristics.moea.chromosome import Context, Plan
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result, Status

METHOD = "patrol"
MAX_PARTITIONS = 256  # all AOI -> aircraft-set assignments up to this many, else a few chosen ones
DEFAULT_STARTS = 4  # starts improved by local search (without a time limit)
DEFAULT_LS_EVALS = 20000  # evaluator calls of one local search
DEFAULT_KICKS = 8  # iterated-local-search kicks (without a time limit)
KICK_FLIGHTS, KICK_RUN = 3, (2, 6)  # flights a kick cuts, and the range of the run of visits cut from each


def deadlines(inst: CoverageInstance, last: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Latest next visit of cells last visited at ``last`` (``seen`` False: never) that keeps
    them in every sliding window ((2.7)-(2.9)) and within Tr of the last visit ((2.20), the
    first visit within Tr of the start); inf when no window or revisit requires one."""
    d, Tc, Tm, Tr = inst.window_step_h, inst.window_h, inst.horizon_h, inst.revisit_h
    tau = np.where(seen, (np.floor(last / d + 1e-9) + 1) * d, 0.0)  # first window starting after the visit
    window = np.where(tau <= Tm - Tc + 1e-9, tau + Tc, np.inf)
    return np.minimum(window, last + Tr)


def tsp_cycle(inst: CoverageInstance, cells: Sequence[int], seed: int = 0) -> list[int]:
    """A short closed tour through ``cells`` (networkx: Christofides, then threshold accepting)."""
    import networkx as nx

    cells = [int(c) for c in cells]
    if len(cells) <= 3:
        return cells
    D = inst.dist
    big = 10.0 * float(np.nanmax(np.where(np.isfinite(D), D, 0.0))) + 1.0  # blocked legs: avoided, not fatal
    G = nx.complete_graph(len(cells))
    for u, v in G.edges:
        d = float(D[cells[u], cells[v]])
        G[u][v]["weight"] = d if np.isfinite(d) else big
    tour = nx.approximation.threshold_accepting_tsp(G, nx.approximation.christofides(G), seed=seed)
    return [cells[k] for k in tour[:-1]]


def _entry(inst: CoverageInstance, a: int, cycle: list[int], t0: float, last: np.ndarray,
           seen: np.ndarray) -> list[int]:
    """The rotation and direction of ``cycle`` whose first round, flown from take-off ``t0``,
    has the largest smallest slack to the cells' deadlines (ties: the nearer entry)."""
    D, v, b = inst.dist, float(inst.ac_speed[a]), int(inst.ac_base_node[a])
    best_key, best = None, cycle
    for order in (cycle, cycle[::-1]):
        for r in range(len(order)):
            seq = order[r:] + order[:r]
            legs = np.concatenate([[D[b, seq[0]]], D[seq[:-1], seq[1:]]])
            slack = deadlines(inst, last[seq], seen[seq]) - (t0 + np.cumsum(legs) / v)
            key = (float(slack.min()), -float(D[b, seq[0]]))
            if best_key is None or key > best_key:
                best_key, best = key, seq
    return best


def _flight(inst: CoverageInstance, a: int, cycle: list[int], t0: float, last: np.ndarray,
            seen: np.ndarray) -> tuple[list[int], float]:
    """One flight taking off at ``t0`` (step 3 of the module docstring); updates ``last`` and
    ``seen``; returns (path, flight time), the path empty when no cell fits."""
    D, v, b = inst.dist, float(inst.ac_speed[a]), int(inst.ac_base_node[a])
    limit = min(float(inst.ac_max_flight[a]), float(inst.horizon_h) - t0) - TOL  # (2.16), (2.19)
    seq = _entry(inst, a, cycle, t0, last, seen)
    where = {c: k for k, c in enumerate(seq)}
    cells = np.asarray(seq)
    cur, elapsed, path, k = b, 0.0, [], 0
    while True:
        nxt = seq[k % len(seq)]
        if nxt != cur and elapsed + (D[cur, nxt] + D[nxt, b]) / v <= limit:
            step = nxt
        else:  # off the cycle: the nearest cell that fits (then the most urgent), and on from there
            fits = (cells != cur) & (elapsed + (D[cur, cells] + D[cells, b]) / v <= limit)
            if not fits.any():
                break
            cand = cells[fits]
            slack = deadlines(inst, last[cand], seen[cand]) - (t0 + elapsed + D[cur, cand] / v)
            step = int(cand[np.lexsort((slack, D[cur, cand]))[0]])
        elapsed += D[cur, step] / v
        cur = step
        k = where[step] + 1
        path.append(step)
        last[step], seen[step] = t0 + elapsed, True
    if not path:
        return [], 0.0
    return path, elapsed + D[cur, b] / v


def patrol_plan(inst: CoverageInstance, cycles: Sequence[Sequence[int]]) -> MissionPlan:
    """The plan of aircraft flying ``cycles`` (one list of cells per aircraft, possibly empty):
    flights at minimum downtime, simulated in take-off order so that every flight sees the
    visits of the flights before it (step 3 of the module docstring)."""
    A = inst.n_aircraft
    last, seen = np.zeros(inst.n_pois), np.zeros(inst.n_pois, dtype=bool)
    ready = [0.0] * A
    takeoff: list[list[float]] = [[] for _ in range(A)]
    paths: list[list[list[int]]] = [[] for _ in range(A)]
    live = [a for a in range(A) if len(cycles[a])]
    while live:
        a = min(live, key=lambda k: ready[k])
        path, dur = _flight(inst, a, list(cycles[a]), ready[a], last, seen)
        if not path:
            live.remove(a)
            continue
        takeoff[a].append(ready[a])
        paths[a].append(path)
        ready[a] += dur + float(inst.ac_dmin[a])
    return MissionPlan(takeoff, paths)


def partitions(inst: CoverageInstance, max_partitions: int = MAX_PARTITIONS) -> Iterator[list[list[int]]]:
    """Cell sets per aircraft (step 1 of the module docstring); each AOI's cells go to every aircraft
    of its set that reaches them; partitions that leave an aircraft without cells are skipped."""
    A, E = inst.n_aircraft, len(inst.aoi_sets)
    reach = inst.poi_reach
    sets = [s for r in range(1, A + 1) for s in itertools.combinations(range(A), r)]
    shared = tuple(tuple(range(A)) for _ in range(E))
    if len(sets) ** E <= max_partitions:
        choices: Iterator = itertools.product(sets, repeat=E)
    elif A ** E <= max_partitions:  # each AOI to one aircraft, and the all-shared partition
        choices = itertools.chain(itertools.product([(a,) for a in range(A)], repeat=E), [shared])
    else:
        b, D = inst.ac_base_node, inst.dist
        near = tuple((int(np.argmin([D[b[a], list(s)].min() for a in range(A)])),) for s in inst.aoi_sets)
        choices = iter([near, shared])
    seen: set = set()
    for choice in choices:
        cells = [sorted(int(c) for e in range(E) if a in choice[e] for c in inst.aoi_sets[e] if reach[a][c])
                 for a in range(A)]
        key = tuple(map(tuple, cells))
        if all(cells) and key not in seen:
            seen.add(key)
            yield cells


def kick(ctx: Context, plan: Plan, rng: np.random.Generator, flights: int = KICK_FLIGHTS,
         run: tuple[int, int] = KICK_RUN) -> Plan:
    """The chromosome ``plan`` with a random run of ``run`` visits cut out of
    each of ``flights`` random flights; the next wait absorbs the shorter flight where (2.18) allows."""
    from airsurv_opt.heuristics.moea.local_search import _with_path

    q = plan
    slots = [(a, w) for a, pa in enumerate(plan.paths) for w, p in enumerate(pa) if len(p) > run[1]]
    for k in rng.permutation(len(slots))[:flights]:
        a, w = slots[int(k)]
        p = q.paths[a][w]
        n = int(rng.integers(run[0], run[1] + 1))
        i = int(rng.integers(0, len(p) - n + 1))
        cut = p[:i] + p[i + n:]
        if all(x != y for x, y in zip(cut[:-1], cut[1:])):  # (2.1): no POI twice in a row
            q = _with_path(ctx, q, a, w, cut, ctx.dur(a, cut)) or q
    return q


def patrol_starts(inst: CoverageInstance, seed: int = 0) -> list[tuple[float, MissionPlan]]:
    """The feasible patrol plans of every partition (steps 1-3 of the module docstring) with their
    weighted sums (2.36), best first (ties: partition order)."""
    built = []
    for cells in partitions(inst):
        plan = patrol_plan(inst, [tsp_cycle(inst, c, seed) for c in cells])
        ev = evaluate_plan(inst, plan)
        if ev["feasible"]:
            built.append((float(ev["ws"]), len(built), plan))
    built.sort(key=lambda row: (-row[0], row[1]))
    return [(ws, plan) for ws, _, plan in built]


def check_patrol_parameters(*, seed: int = 0, starts: int = DEFAULT_STARTS, ls_evals: int = DEFAULT_LS_EVALS,
                            kicks: int = DEFAULT_KICKS, time_limit: float | None = None) -> None:
    """Refuse a bad parameter of :func:`plan_patrol` (one-line ParameterError naming it)."""
    params.seed(seed)
    params.integer(starts, "starts", minimum=1)
    params.integer(ls_evals, "ls_evals", minimum=0)
    params.integer(kicks, "kicks", minimum=0)
    if time_limit is not None:
        params.time_limit(time_limit)


def plan_patrol(inst: CoverageInstance, *, seed: int = 0, starts: int | None = None,
                ls_evals: int = DEFAULT_LS_EVALS, kicks: int | None = None, time_limit: float | None = None,
                t_start: float | None = None, on_progress: Callable[[str, float], None] | None = None,
                target: float | None = None) -> Result:
    """Cyclic patrol plan (module docstring); a :class:`Result` (method ``patrol``, objective ws (2.36)).

    ``starts``: partitions improved by local search, best first; ``kicks``: iterated-local-search
    rounds on the incumbent (defaults: 4, and 8 without a time limit, as many as the time allows with one).
    ``time_limit`` (s) is the wall time from ``t_start`` (default now). ``on_progress(phase, best_ws)``
    hears every finished local search. ``target``: stop as soon as a plan reaches this ws (an upper
    bound: nothing better exists)."""
    check_patrol_parameters(seed=seed, starts=starts or DEFAULT_STARTS, ls_evals=ls_evals,
                            kicks=DEFAULT_KICKS if kicks is None else kicks, time_limit=time_limit)
    from airsurv_opt.heuristics.moea.local_search import Scorer, local_search, plan_from_mission

    t0 = time.perf_counter() if t_start is None else t_start
    deadline = None if time_limit is None else t0 + float(time_limit)

    def passed() -> bool:
        return deadline is not None and time.perf_counter() >= deadline

    def reached(ws: float) -> bool:
        return target is not None and ws >= target - 1e-9 * max(1.0, abs(target))

    say = on_progress or (lambda phase, ws: None)
    built = patrol_starts(inst, seed)
    t_built = time.perf_counter() - t0
    stats: dict = {"partitions": len(built), "time_construct_s": t_built, "starts": [], "kicks": [],
                   "weights": list(inst.weights)}
    if not built:
        return Result(problem="coverage", instance=inst.name, method=METHOD, status=Status.INFEASIBLE, seed=seed,
                      sense="max", time_s=time.perf_counter() - t0, stats=stats, solver="patrol",
                      message="no partition of the AOIs gives a feasible patrol plan")
    ctx = Context(inst, [[] for _ in range(inst.n_aircraft)])
    scorer = Scorer(inst, tuple(inst.weights), "ws")
    n_starts = starts or DEFAULT_STARTS
    n_kicks = kicks if kicks is not None else (None if deadline is not None else DEFAULT_KICKS)
    best_ws, best = built[0][0], plan_from_mission(ctx, built[0][1])
    cut = False

    def improve(chrom, rng, budget):
        nonlocal cut
        out, _, done = local_search(ctx, scorer, chrom, rng, budget, deadline_passed=passed)
        cut |= not done and passed()
        return out, float(evaluate_plan(inst, decode(inst, out))["ws"])

    for k, (ws0, plan) in enumerate(built[:n_starts]):
        chrom = plan_from_mission(ctx, plan)
        if reached(best_ws):
            break
        if passed() or chrom is None:
            cut |= passed()
            break
        chrom, ws = improve(chrom, np.random.default_rng([seed, k]), ls_evals)
        stats["starts"].append({"start_ws": ws0, "ws": ws})
        if ws > best_ws + 1e-12:
            best_ws, best = ws, chrom
        say(f"start {k + 1}/{min(n_starts, len(built))}", best_ws)
    rng = np.random.default_rng([seed, 1 << 20])
    r = 0
    while (n_kicks is None or r < n_kicks) and not passed() and not reached(best_ws):
        cand, ws = improve(kick(ctx, best, rng), rng, max(ls_evals // 4, 1))
        stats["kicks"].append(ws)
        if ws >= best_ws - 1e-12:
            best_ws, best = max(ws, best_ws), cand
        r += 1
        say(f"kick {r}", best_ws)
    stats["target_reached"] = reached(best_ws)
    cut |= n_kicks is None and not stats["target_reached"]  # the number of kicks was the time's
    mp = decode(inst, best)
    ev = evaluate_plan(inst, mp)
    stats.update(ls_evals=scorer.n_evals, deterministic=not cut)
    return Result(problem="coverage", instance=inst.name, method=METHOD,
                  status=Status.FEASIBLE if ev["feasible"] else Status.INFEASIBLE, objective=float(ev["ws"]),
                  time_s=time.perf_counter() - t0, solver="patrol", seed=seed, sense="max",
                  solution=mp.to_dict(inst), evaluation=ev, stats=stats)
