"""The memetic method of ``coverage plan --method memetic`` (beyond the thesis, issue 17 item 4).

Two stages on one pymoo NSGA-II run (the thesis's EA of §2.5 and its operators, unchanged):

1. **EA stage**: the thesis's EA exactly as ``plan_coverage(inst, "nsga2", ...)`` runs it (same
   library, operators, §2.6.2 termination, seed; :func:`~airsurv_opt.heuristics.moea.methods.ea_components`),
   so without a time limit its chosen plan is the plain EA's. With ``time_limit`` it stops when
   ``ea_share`` of the time left after Algorithm 1 is spent.
2. **Memetic stage**: further NSGA-II generations through pymoo's ask/tell interface with the same
   operators; in each, the ``ls_top`` best plans (the §2.5.6 decision rule) are improved by the
   problem-specific local search (:mod:`~airsurv_opt.heuristics.moea.local_search`: take-offs off
   the T_h grid by exact line search, moves that shorten, re-route, extend or add flights), and every
   ``exact_every`` generations the incumbent is handed to ``exact``, an exact improver (the MILP
   (2.1)-(2.25) re-optimising one aircraft, a time slice or a local-branching ball with the rest
   fixed: :mod:`airsurv_opt.solve.coverage_memetic`, which the heuristics layer cannot import). The
   improved plans join the offspring, so NSGA-II's survival decides whether they stay (Lamarckian).
   At the end a **front sweep** (:func:`front_sweep`) runs local searches under epsilon-constraint
   keys, so that the front reaches beyond the plans of largest ws; with ``levels`` (a
   :class:`LevelProposer`, e.g. the time-indexed relaxation's optima at the level) each level also
   gets proposed plans, which the same local search repairs and which are kept only when the
   evaluator scores them better at the level.
   The first memetic generation also receives ``patrol`` immigrants: the best cyclic patrol plans
   (:func:`~airsurv_opt.heuristics.coverage_patrol.patrol_starts`, every aircraft sweeping a TSP cycle
   at minimum downtime), which the local search then improves like any other plan.
   The stage stops after ``mem_gen`` generations, after ``stall`` generations without a better
   incumbent, or at the time limit (with a time limit and no explicit budgets: only there).

The returned plan is the §2.5.6 choice (:func:`~airsurv_opt.heuristics.moea.methods.choose_plan`)
among the final population, the incumbent and the EA stage's choice, so it is never worse than the
EA stage under that rule. It is scored by the one evaluator, like every EA plan.

Determinism: every random choice comes from generators seeded by ``seed`` (pymoo's, and one for the
local search); budgets are counted in generations and evaluations, and the exact improver stops on a
node limit. Wall time enters in exactly two places: ``time_limit`` (where the EA stage and the
memetic stage end, where a local search or a sub-solve is cut short; the time of the last generation
and of the final choice is kept back so the call ends by the limit), and the time caps per sub-solve
of the exact improver and of the level proposer (safety nets, which the sub-solves of the small
suite do not reach: the proposer's masters solve to optimality in seconds there). They are
reported: ``stats["memetic"]["deterministic"]`` is False when any struck, and then the same seed may
give another plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from airsurv_opt import params
from airsurv_opt.evaluation.coverage import MissionPlan, decode, evaluate_plan, weighted_sum
from airsurv_opt.heuristics.moea.chromosome import Context, Plan
from airsurv_opt.heuristics.moea.local_search import (
    EpsilonScorer,
    Scorer,
    _Moves,
    lex_better,
    local_search,
    plan_from_mission,
)
from airsurv_opt.heuristics.moea.methods import check_plan_parameters, choose_plan, ea_components, selection_weights
from airsurv_opt.heuristics.single_period import SPParams
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result, Status

METHOD = "memetic"
TARGET_TOL = 1e-9  # relative: an incumbent this close to ``target`` has reached it
F3_ZERO = 1e-6  # h: an f3 this close to 0 (or to a level's bound) has reached it
DEFAULT_MEM_GEN, DEFAULT_STALL = 30, 8  # MemeticParams' budgets without a time limit


class ExactImprover(Protocol):
    """An exact improvement step: ``(incumbent, step, deadline) -> (candidate or None, info)``.

    ``step`` counts the calls (the improver rotates its neighbourhoods with it); ``deadline`` is a
    ``time.perf_counter()`` instant or None. ``info`` is reported in ``stats``; ``info["deterministic"]``
    False says a time cap struck. The candidate is only a proposal: the memetic method scores it."""

    def __call__(self, plan: MissionPlan, step: int, deadline: float | None) -> tuple[MissionPlan | None, dict]: ...


class LevelProposer(Protocol):
    """Plans proposed for an epsilon level of the front sweep: ``(objective, f1_min, f2_min, deadline)
    -> (plans, info)``, objective "f2" (the largest f2 with f1 >= f1_min; ``f2_min`` None) or "f3"
    (the largest f3 with f1 >= f1_min, f2 >= f2_min); ``fine``: a second, costlier try. The plans may
    be infeasible: the sweep repairs each by local search (which one it can repair is hard to foresee,
    hence several). ``info`` as :class:`ExactImprover`'s, and ``info["bound"]``, when known, bounds the
    level's objective over every plan (the sweep then stops proposing once a plan reaches it)."""

    def __call__(self, objective: str, f1_min: float, f2_min: float | None, deadline: float | None,
                 fine: bool = False) -> tuple[list[MissionPlan], dict]: ...


@dataclass(frozen=True)
class MemeticParams:
    """Budgets of the memetic stage (generations and evaluations, not seconds)."""

    # memetic generations at most, and the stop after this many without a better incumbent; None: 30
    # and 8 without a time limit, none with one (the run then uses the time it is given)
    mem_gen: int | None = None
    stall: int | None = None
    ls_top: int = 2  # plans improved by local search per memetic generation
    ls_evals: int = 4000  # evaluator calls of one local search
    exact_every: int = 1  # exact step every this many memetic generations (0: never)
    ea_share: float = 0.5  # with a time limit: share of the time left after Algorithm 1 the EA stage may use
    patrol: int = 2  # cyclic patrol plans (heuristics.coverage_patrol) that join the first memetic generation
    front_ls: int = 24  # local searches of the final front sweep (epsilon-constraint keys; 0: none)


def check_memetic_parameters(*, seed: int = 0, pop_size: int = 1024, max_gen: int = 200, n_last: int = 10,
                             tol: float = 1e-5, p_c: float = 0.7, select: str = "feasible-ws",
                             first_wait: str = "downtime", time_limit: float | None = None,
                             mp: MemeticParams | None = None) -> MemeticParams:
    """Refuse a bad parameter of :func:`run_memetic` before any work (one-line ParameterError)."""
    check_plan_parameters(method="nsga2", seed=seed, pop_size=pop_size, max_gen=max_gen, n_last=n_last, tol=tol,
                          p_c=p_c, select=select, first_wait=first_wait)
    if time_limit is not None:
        params.time_limit(time_limit)
    mp = mp or MemeticParams()
    if mp.mem_gen is not None:
        params.integer(mp.mem_gen, "mem_gen", minimum=0)
    if mp.stall is not None:
        params.integer(mp.stall, "stall", minimum=1)
    params.integer(mp.ls_top, "ls_top", minimum=0)
    params.integer(mp.patrol, "patrol", minimum=0)
    params.integer(mp.front_ls, "front_ls", minimum=0)
    params.integer(mp.ls_evals, "ls_evals", minimum=0)
    params.integer(mp.exact_every, "exact_every", minimum=0)
    params.number(mp.ea_share, "ea_share", minimum=0.0, maximum=1.0)
    return mp


def run_memetic(inst: CoverageInstance, *, seed: int = 0, pop_size: int = 1024, max_gen: int = 200,
                 n_last: int = 10, tol: float = 1e-5, p_c: float = 0.7, select: str = "feasible-ws",
                 first_wait: str = "downtime", time_limit: float | None = None,
                 memetic: MemeticParams | None = None, exact: ExactImprover | None = None,
                 levels: LevelProposer | None = None, sp_params: SPParams | None = None,
                 library: list[list[list[int]]] | None = None,
                 on_generation: Callable[[int, float], None] | None = None, solver: str = "pymoo",
                 t_start: float | None = None, target: float | None = None) -> Result:
    """Run the memetic method (module docstring); a :class:`Result` like :func:`plan_coverage`'s
    (method ``memetic``). ``time_limit`` (s): wall time of the whole call, counted from ``t_start``
    (a ``time.perf_counter()`` instant, default now). ``exact``: the exact improver (None: local
    search only); ``levels``: the front sweep's proposer (None: local search from the population).
    ``target``: stop the memetic generations (and skip the front sweep) once the incumbent's ws (2.36)
    reaches it (an upper bound: nothing better exists). Parameters as
    :func:`~airsurv_opt.heuristics.moea.methods.plan_coverage`."""
    mp = check_memetic_parameters(seed=seed, pop_size=pop_size, max_gen=max_gen, n_last=n_last, tol=tol, p_c=p_c,
                                  select=select, first_wait=first_wait, time_limit=time_limit, mp=memetic)
    if target is not None:
        params.number(target, "target")
    from pymoo.core.population import Population
    from pymoo.core.termination import NoTermination

    t0 = time.perf_counter() if t_start is None else t_start
    deadline = None if time_limit is None else t0 + float(time_limit)

    def passed(limit):
        return limit is not None and time.perf_counter() >= limit

    weights = selection_weights(inst, "nsga2")
    stats: dict = {"weights": weights}
    ctx, problem, algo, term = ea_components(inst, "nsga2", seed=seed, pop_size=pop_size, max_gen=max_gen,
                                             n_last=n_last, tol=tol, p_c=p_c, sp_params=sp_params, library=library,
                                             first_wait=first_wait, weights=weights, stats=stats)
    t_lib = time.perf_counter() - t0
    # the EA stage's share of the time left after Algorithm 1 (and whatever ran before t_start)
    ea_deadline = None if deadline is None else t0 + t_lib + mp.ea_share * (deadline - t0 - t_lib)
    algo.setup(problem, termination=term, seed=seed, verbose=False)  # as pymoo's minimize() does for the EA
    history: list[float] = []
    struck: list[str] = []

    def best_ws(pop) -> float:
        obj, G = pop.get("OBJ"), pop.get("G")
        feas = (G <= 0).all(axis=1)
        return float((obj[feas, 4] if feas.any() else obj[:, 4]).max())

    # ---- 1. the thesis's EA
    n_ea = 0
    while algo.has_next():
        if n_ea and passed(ea_deadline):
            struck.append("EA stage")
            break
        algo.next()
        n_ea += 1
        history.append(best_ws(algo.pop))
        if on_generation is not None:
            on_generation(n_ea, history[-1])
    t_ea = time.perf_counter() - t0
    scorer = Scorer(inst, weights, select)

    def pick(rows: np.ndarray, rule: str = select) -> int:
        """§2.5.6 decision among the feasible plans (all plans if none is), as plan_coverage decides."""
        idx = np.flatnonzero(np.isfinite(rows[:, 4]))
        idx = idx if len(idx) else np.arange(len(rows))
        return int(idx[choose_plan(inst, rows[idx], weights, rule, revisit=True)])

    ea_plans = [x[0] for x in algo.pop.get("X")]
    t_pick = time.perf_counter()
    ea_pick = ea_plans[pick(evaluate_rows(inst, ea_plans))].copy()
    t_pick = time.perf_counter() - t_pick  # the final choice costs about as much: kept back (twice, a margin)
    ea_ev = evaluate_plan(inst, decode(inst, ea_pick))
    inc = ea_pick
    inc_key = scorer.keys([inc])[0]

    # ---- 2. memetic generations
    rng = np.random.default_rng([seed, 17])  # the local search's own stream (pymoo's stays the EA's)
    moves = _Moves(ctx)
    algo.termination = NoTermination()
    polished: set[int] = set()  # keys of plans the local search has already left at a local optimum
    log = {"generations": 0, "ls_calls": 0, "ls_improved": 0, "exact_calls": 0, "exact_improved": 0,
           "exact_steps": [], "stop": "mem_gen", "incumbent_ws": []}
    exact_idle = 0  # exact steps since the incumbent last changed
    n_nbh = None
    stall = 0
    # seconds of a generation's NSGA-II part (mating, evaluation, survival), first the EA stage's mean:
    # kept back from the time limit for the generation's end and the final choice
    overhead = (t_ea - t_lib) / max(n_ea, 1)

    def kept_back() -> float:
        """Seconds kept back from the time limit for the generation's end and the final choice."""
        return 1.25 * overhead + 2 * t_pick

    def soon() -> bool:
        return deadline is not None and time.perf_counter() + kept_back() >= deadline

    def sub_deadline() -> float | None:
        """The deadline of a sub-solve (an exact step, a level proposal)."""
        return None if deadline is None else deadline - kept_back()

    limited = deadline is not None
    mem_gen = mp.mem_gen if mp.mem_gen is not None else (None if limited else DEFAULT_MEM_GEN)
    max_stall = mp.stall if mp.stall is not None else (None if limited else DEFAULT_STALL)
    g = -1
    while mem_gen is None or g + 1 < mem_gen:
        g += 1
        if soon():
            struck.append("memetic stage")
            log["stop"] = "time_limit"
            break
        t_gen = time.perf_counter()
        off = algo.ask()
        if off is None:
            log["stop"] = "no offspring"
            break
        algo.evaluator.eval(problem, off, algorithm=algo)
        t_nsga = time.perf_counter() - t_gen
        pool = [x[0] for x in algo.pop.get("X")] + [x[0] for x in off.get("X")]
        new: list = []
        before = inc_key
        if g == 0 and mp.patrol:  # immigrants: the best cyclic patrol plans (beyond the thesis's EA)
            immigrants = patrol_immigrants(ctx, inst, seed, mp.patrol)
            log["patrol_ws"] = [float(w) for w in evaluate_rows(inst, immigrants)[:, 4]]
            new += immigrants
            pool += immigrants
        K = scorer.keys(pool)
        order = _ranked(K)
        seen = {p.key() for p in pool}
        if g == 0 and mp.patrol and new and lex_better(K[order[0]], inc_key, scorer.tol):
            inc, inc_key = pool[order[0]], K[order[0]]
        # local search from the incumbent and the best plans not yet at a local optimum
        starts = [inc] + [pool[k] for k in order]
        n_ls = 0
        for p in starts:
            if n_ls >= mp.ls_top or soon():
                break
            if p.key() in polished:
                continue
            n_ls += 1
            log["ls_calls"] += 1
            q, kq, at_opt = local_search(ctx, scorer, p, rng, mp.ls_evals, moves, deadline_passed=soon)
            if at_opt:  # else it was cut short: the search goes on from q in a later generation
                polished.add(q.key())
            if q.key() != p.key():
                polished.add(p.key())
            if lex_better(kq, inc_key if p is inc else scorer.keys([p])[0], scorer.tol):
                log["ls_improved"] += 1
                if q.key() not in seen:
                    new.append(q)
                    seen.add(q.key())
                if lex_better(kq, inc_key, scorer.tol):
                    inc, inc_key = q, kq
        # the exact step on the incumbent; skipped once every neighbourhood has failed on it
        if exact is not None and mp.exact_every and g % mp.exact_every == 0 and not soon() \
                and (n_nbh is None or exact_idle < n_nbh):
            log["exact_calls"] += 1
            cand, info = exact(decode(inst, inc), log["exact_calls"] - 1, sub_deadline())
            n_nbh = info.get("n_neighbourhoods", n_nbh)
            exact_idle += 1
            info = dict(info)
            if info.get("disabled"):  # e.g. the model would be too large: no further exact steps
                n_nbh, exact_idle = 0, 1
            if cand is not None:
                q = plan_from_mission(ctx, cand)
                if q is not None:
                    q, kq, _ = local_search(ctx, scorer, q, rng, mp.ls_evals, moves, deadline_passed=soon)
                    info["ws_after_local_search"] = float(evaluate_rows(inst, [q])[0, 4])
                    if lex_better(kq, inc_key, scorer.tol):
                        info["accepted"] = True
                        log["exact_improved"] += 1
                        inc, inc_key = q, kq
                        if q.key() not in seen:
                            new.append(q)
                            seen.add(q.key())
            info.setdefault("accepted", False)
            log["exact_steps"].append(info)
        if lex_better(inc_key, before, scorer.tol):
            # a new incumbent: every neighbourhood is worth trying on it again (but the one that just
            # produced it)
            exact_idle, stall = (1 if log["exact_steps"] and log["exact_steps"][-1]["accepted"] else 0), 0
        else:
            stall += 1
        t_tell = time.perf_counter()
        infills = off
        if new:
            extra = Population.new(X=np.array([[p] for p in new], dtype=object))
            algo.evaluator.eval(problem, extra, algorithm=algo)
            extra.set("n_gen", algo.n_iter)
            infills = Population.merge(off, extra)
        algo.tell(infills=infills)
        overhead = t_nsga + time.perf_counter() - t_tell
        log["generations"] += 1
        inc_ws = float(evaluate_rows(inst, [inc])[0, 4])
        history.append(max(best_ws(algo.pop), inc_ws))
        log["incumbent_ws"].append(inc_ws)
        if on_generation is not None:
            on_generation(n_ea + log["generations"], history[-1])
        if max_stall is not None and stall >= max_stall:
            log["stop"] = "stall"
            break
        if target is not None and inc_ws >= target - TARGET_TOL * max(1.0, abs(target)):
            log["stop"] = "target"
            break

    # ---- 3. the front sweep: epsilon-constraint local searches fill the front beyond the largest ws
    if mp.front_ls and not soon() and log["stop"] != "target":
        log["front_proposals"] = []

        def propose(f1_min: float, f2_min: float | None, fine: bool) -> tuple[list[Plan], dict]:
            mps, info = levels("f2" if f2_min is None else "f3", f1_min, f2_min, sub_deadline(), fine)
            info = dict(info)
            log["front_proposals"].append(info)
            fitted = [fitting_plan(ctx, mp_) for mp_ in mps]
            info["dropped_flights"] = [d for _, d in fitted]
            return [q for q, _ in fitted if q is not None], info

        swept = front_sweep(ctx, inst, weights, [x[0] for x in algo.pop.get("X")] + [inc], rng, moves,
                            mp.front_ls, mp.ls_evals, soon, propose if levels is not None else None)
        log["front_sweep"] = len(swept)
        if swept:
            extra = Population.new(X=np.array([[p] for p in swept], dtype=object))
            algo.evaluator.eval(problem, extra, algorithm=algo)
            extra.set("n_gen", algo.n_iter)
            algo.tell(infills=extra)
    elif mp.front_ls and log["stop"] != "target":
        struck.append("front sweep")

    # ---- the §2.5.6 choice among the final population, the incumbent and the EA stage's choice
    t_final = time.perf_counter()
    final = [x[0] for x in algo.pop.get("X")] + [inc, ea_pick]
    rows = evaluate_rows(inst, final)
    k = pick(rows)
    other = "feasible-ws" if select == "min-violation" else "min-violation"
    alt = evaluate_plan(inst, decode(inst, final[pick(rows, other)]))
    opt = algo.opt
    front = opt.get("OBJ")[:, :4] if opt is not None and len(opt) else np.zeros((0, 4))
    det = not struck and all(s.get("deterministic", True)
                             for s in log["exact_steps"] + log.get("front_proposals", []))
    log.update({"deterministic": det, "time_limit_struck": struck, "ls_evaluations": scorer.n_evals,
                "params": asdict(mp), "time_s": t_final - t0 - t_ea,
                "time_kept_back_s": kept_back()})
    stats.update({
        "n_gen": n_ea + log["generations"], "pop_size": pop_size, "objectives": ["f1", "f2", "f3"],
        "time_setup_s": t_lib, "time_ea_stage_s": t_ea - t_lib, "best_ws_history": history, "select": select,
        "ea_stage": {"n_gen": n_ea, **{f: float(ea_ev[f]) for f in ("f1", "f2", "f3", "f4", "ws")}},
        "memetic": log,
        "alternative": {"select": other, **{f: float(alt[f]) for f in ("f1", "f2", "f3", "f4", "ws")}},
        "pareto_front": [[float(v) + 0.0 for v in row] for row in np.unique(front, axis=0)],
        "params": {"p_c": p_c, "p_cs": ctx.p_cs, "p_rm": ctx.p_rm, "p_in": ctx.p_in, "p_rs": ctx.p_rs, "m": ctx.m,
                   "Th_h": inst.slot_h, "first_wait": first_wait, "max_gen": max_gen, "n_last": n_last, "tol": tol,
                   "time_limit_s": time_limit},
    })
    plan = decode(inst, final[k])
    ev = evaluate_plan(inst, plan)
    ev["ws_selection"] = float(weighted_sum(inst, ev["f1"], ev["f2"], ev["f3"], weights))
    log["time_final_choice_s"] = time.perf_counter() - t_final
    return Result(problem="coverage", instance=inst.name, method=METHOD,
                  status=Status.FEASIBLE if ev["feasible"] else Status.INFEASIBLE, objective=ev["ws"],
                  time_s=time.perf_counter() - t0, solver=solver, solver_version=_versions(solver), seed=seed,
                  sense="max", solution=plan.to_dict(inst), evaluation=ev, stats=stats,
                  message="" if det else f"the time limit struck in the {', '.join(struck) or 'exact steps'}")


def front_sweep(ctx: Context, inst: CoverageInstance, weights: Sequence[float], plans: list[Plan], rng: np.random.Generator,
                moves: _Moves, n_ls: int, ls_evals: int, soon: Callable[[], bool],
                propose: Callable[[float, float | None, bool], tuple[list[Plan], dict]] | None = None
                ) -> list[Plan]:
    """Local searches under epsilon-constraint keys (:class:`EpsilonScorer`), at most ``n_ls`` of them,
    along the levels of the exact sweep (:func:`~airsurv_opt.solve.coverage_milp.pareto_front`): for
    f1 levels L from the front's largest f1 down (to 0, or until a level's largest f2 is no larger
    than the level above's), the largest f2 with f1 >= L (F), then for e2 = 0, ... <= F the largest
    f3 with f1 >= L, f2 >= e2 (next e2: the f2 found + 1). ``propose(f1_min, f2_min, fine)``: further
    starts per level (chromosomes, and an info dict with the level's ``bound`` if known and the flights
    each start had to drop to fit, ``dropped_flights``; it gets ``accepted``), each searched the same
    way, first coarse, then fine when a coarse start had dropped flights, until a plan reaches the
    bound; the best search stands for the level. A level whose start already has f3 = 0 is not
    searched. Then a second look: for each f3 level, the plan of best f3 found at a lower f1 that beats
    the level's f3 at its f2 level is searched at the level (no proposals). Returns the plans found
    (the caller lets NSGA-II's survival sort them into the front)."""
    rows = evaluate_rows(inst, plans)
    ok = np.flatnonzero(np.isfinite(rows[:, 4]))
    if not len(ok):
        return []
    out: list[Plan] = []
    pool = [(plans[k], rows[k, :3]) for k in ok]  # (plan, (f1, f2, f3)) of feasible plans

    def at_level(row: np.ndarray, f1_min: float, f2_min: float | None) -> bool:
        return bool(np.isfinite(row[4]) and row[0] >= f1_min - 0.5 and (f2_min is None or row[1] >= f2_min - 0.5))

    def search(start: Plan, f1_min: float, f2_min: float | None, proposals: bool = True) -> np.ndarray | None:
        """Local search at the level, then (``proposals``) from the proposals (coarse, then fine) while
        the level's bound (the proposer's) is not reached; the (f1, f2, f3) reached (None: infeasible)."""
        row = evaluate_rows(inst, [start])[0]
        if f2_min is not None and at_level(row, f1_min, f2_min) and row[2] >= -F3_ZERO:
            return row[:3]  # f3 <= 0 for every plan (2.34): nothing is better at the level
        scorer = EpsilonScorer(inst, weights, "ws", f1_min=f1_min, f2_min=f2_min)
        q, kq, _ = local_search(ctx, scorer, start, rng, ls_evals, moves, deadline_passed=soon)
        row = evaluate_rows(inst, [q])[0]
        col = 1 if f2_min is None else 2  # the level's objective: f2, else f3

        def reached(row: np.ndarray, bound: float | None) -> bool:
            return bound is not None and at_level(row, f1_min, f2_min) and row[col] >= bound - F3_ZERO

        for fine in ((False, True) if propose is not None and proposals else ()):
            if soon():
                break
            extras, info = propose(f1_min, f2_min, fine)
            bound = info.get("bound")
            if reached(row, bound):
                info["bound_reached"] = True
                break
            info["accepted"] = False
            for extra in extras:
                if soon() or reached(row, bound):
                    break
                q2, k2, _ = local_search(ctx, scorer, extra, rng, ls_evals, moves, deadline_passed=soon)
                if lex_better(k2, kq, scorer.tol):
                    q, kq, info["accepted"] = q2, k2, True
                    row = evaluate_rows(inst, [q])[0]
            if not extras or not any(info.get("dropped_flights", ())):
                break  # a fine try only when a coarse plan's flights overlapped too much to fit
        out.append(q)
        if not np.isfinite(row[4]):
            return None
        pool.append((q, row[:3]))
        return row[:3]

    def start_at(f1_min: float, f2_min: float = -1.0) -> Plan:
        """The pool's plan of highest (f2, f3) at the level, else of highest f2 at f1 >= f1_min."""
        at = [x for x in pool if x[1][0] >= f1_min - 0.5 and x[1][1] >= f2_min - 0.5] \
            or [x for x in pool if x[1][0] >= f1_min - 0.5] or pool
        return max(at, key=lambda x: (x[1][2], x[1][1]) if f2_min >= 0 else (x[1][1], x[1][2]))[0]

    level, last_top = int(round(max(f[0] for _, f in pool))), -np.inf
    f3_levels = []  # (f1_min, f2_min, f3 reached) of the f3 levels searched
    while level >= 0 and len(out) < n_ls and not soon():
        f = search(start_at(level), float(level), None)
        if f is None or f[0] < level - 0.5:
            break
        top, e2 = float(f[1]), 0.0
        while e2 <= top + 0.5 and len(out) < n_ls and not soon():
            g = search(start_at(level, e2), float(level), e2)
            if g is None or g[0] < level - 0.5 or g[1] < e2 - 0.5:
                break
            f3_levels.append((float(level), e2, float(g[2])))
            e2 = float(round(g[1])) + 1.0
        if top <= last_top + 0.5:
            break
        level, last_top = level - 1, top
    # a second look: a plan found at a lower f1 level, with a better f3 at the same f2 level, may be
    # lifted to the higher f1 (small/seed-4: (0, 11, -0.2503) found after the level f1 >= 1, f2 >= 0
    # had reached only -0.2572, while (1, 11, -0.2503) exists)
    for f1_min, f2_min, f3 in f3_levels:
        if len(out) >= n_ls or soon():
            break
        lower = [x for x in pool if x[1][0] < f1_min - 0.5 and x[1][1] >= f2_min - 0.5 and x[1][2] > f3 + F3_ZERO]
        if lower:
            search(max(lower, key=lambda x: (x[1][2], x[1][0], x[1][1]))[0], f1_min, f2_min, proposals=False)
    return out


def fitting_plan(ctx: Context, mp: MissionPlan) -> tuple[Plan | None, int]:
    """:func:`plan_from_mission`, and when the schedule does not fit (flights that overlap, pushed
    apart to T^dmin, land after Tm), the same without the last-starting flights, one at a time (the
    local search may add visits back); None when no flight is left. Also: the flights dropped."""
    takeoff, paths = [list(t) for t in mp.takeoff], [list(p) for p in mp.paths]
    dropped = 0
    while True:
        q = plan_from_mission(ctx, MissionPlan(takeoff, paths))
        if q is not None or not any(takeoff):
            return q, dropped
        dropped += 1
        a = max((a for a in range(len(takeoff)) if takeoff[a]), key=lambda a: max(takeoff[a]))
        w = int(np.argmax(takeoff[a]))
        del takeoff[a][w], paths[a][w]


def patrol_immigrants(ctx: Context, inst: CoverageInstance, seed: int, n: int) -> list[Plan]:
    """The ``n`` best cyclic patrol plans (:func:`~airsurv_opt.heuristics.coverage_patrol.patrol_starts`) as
    chromosomes with fractional waits (they take off at landing + T^dmin, on the T_h grid or not)."""
    from airsurv_opt.heuristics.coverage_patrol import patrol_starts

    out = []
    for _, mp in patrol_starts(inst, seed)[:n]:
        q = plan_from_mission(ctx, mp)
        if q is not None:
            out.append(q)
    return out


def evaluate_rows(inst: CoverageInstance, plans: list) -> np.ndarray:
    """Rows (f1, f2, f3, f4, ws) of plans from the one evaluator (infeasible plans: ws = -inf)."""
    from airsurv_opt.evaluation.coverage import evaluate_population

    r = evaluate_population(inst, plans)
    ws = np.where(r["feasible"], r["ws"], -np.inf)
    return np.column_stack([r["f1"], r["f2"], r["f3"], r["f4"], ws])


def _ranked(K: np.ndarray) -> list[int]:
    """Row indices of K from best to worst (lexicographic, larger first)."""
    return [int(i) for i in np.lexsort(tuple(-K[:, c] for c in range(K.shape[1] - 1, -1, -1)))]


def _versions(solver: str) -> str:
    try:
        import pymoo

        v = f"pymoo {pymoo.__version__}"
    except Exception:  # pragma: no cover
        v = ""
    if "highs" in solver:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v += f", highspy {version('highspy')}"
        except PackageNotFoundError:  # pragma: no cover
            pass
    return v


__all__ = ["METHOD", "ExactImprover", "LevelProposer", "MemeticParams", "check_memetic_parameters", "evaluate_rows",
           "fitting_plan", "run_memetic"]
