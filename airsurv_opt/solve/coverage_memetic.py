"""``coverage plan --method memetic``: the memetic method with its exact improver (beyond the thesis,
issue 17 item 4).

The search itself is :func:`airsurv_opt.heuristics.moea.memetic.run_memetic` (the thesis's EA, then
memetic generations with the problem-specific local search). The heuristics layer may not import the
MILP, so the exact step lives here and is handed to it: :class:`MilpImprover`, fix-and-optimize and
local branching on the visit-indexed MILP (2.1)-(2.25) of :mod:`airsurv_opt.models.coverage`
(imported and used as built; nothing there is changed):

* ``aircraft a``: every variable of the other aircraft's flights fixed at the incumbent, aircraft a's
  routing and schedule free (one aircraft re-optimised against the rest; with one aircraft this is
  the whole MILP, warm-started);
* ``slice s``: the horizon cut into ``slices`` overlapping time slices; the flights taking off in
  slice s are free (paths and take-offs), the others fixed; the last slice also frees the unused
  flight indices, so flights can be added;
* ``branch k``: everything free within Hamming distance k of the incumbent's visit and flight
  binaries (v, z): sum_{v=1} (1 - v) + sum_{v=0} v <= k (local branching, Fischetti & Lodi 2003);
* ``cp-sat``, first, on instances whose aircraft reach disjoint POIs (two or more of them, the
  instances ``coverage solve --method cp`` proves): the restricted CP-SAT slot model of every aircraft,
  hinted with the incumbent, one worker, a fixed seed and ``CP_EFFORT`` units of CP-SAT's
  deterministic time (:func:`~airsurv_opt.solve.coverage_cpsat.improve_plan`). Where f1 couples the
  aircraft, one aircraft re-optimised against the rest cannot raise f1 when both must move
  (small/twin-20-tr8: the MILP steps stay at ws 0.225, this step reaches the optimum 0.2375).

Each step completes the incumbent to a full MILP solution (:func:`~airsurv_opt.solve.coverage_milp.load_mip_start`),
gives it to HiGHS as a MIP start, and solves with a fixed seed, one thread and a node limit
(``mip_max_nodes``), so the step is reproducible; ``time_cap`` (and the caller's deadline) is a
safety net only, and a step it stops says so (``info["deterministic"] = False``). The incumbent is
polished (binaries fixed, the LP re-solved, as ``coverage_milp`` does) and decoded; the memetic
search scores it with the evaluator and takes it only if it is better. The objective is ws (2.36).

The model is built once per run (symmetry breaking off: fixing some aircraft must not constrain the
others' labels) with at most ``kappa`` visit indices per POI and flight (widened when an incumbent
needs more) and the derived number of flights. Instances whose model would exceed ``max_arcs`` arcs
(the thesis scenarios: ~10^5-10^6) get no exact step (``info["skipped"]``): building and passing such
a model to HiGHS takes minutes.

The front sweep's levels get proposals from :class:`MasterLevels`: the optimum of the time-indexed
relaxation (:class:`~airsurv_opt.solve.coverage_timeindexed.TimeIndexedMaster`) at the level, its
flights decoded into a plan. The relaxation lets flights overlap by up to its grid step, so the plan
is often a little infeasible; the sweep's local search repairs it, and the evaluator decides whether
it beats the population's best at the level. The master's bound at the level tells the sweep when a
plan has reached the level's best; while none has, a fine try (a master on a finer grid, whose
flights overlap less, and which also proposes the largest-ws plans at the level) follows when the
coarse plan had to drop flights to fit. Instances with more than ``LEVEL_MAX_ROUTES`` routes per
aircraft group (the scenarios) get none.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

from airsurv_opt import params
from airsurv_opt.evaluation.coverage import MissionPlan
from airsurv_opt.heuristics.moea.memetic import MemeticParams, check_memetic_parameters, run_memetic
from airsurv_opt.heuristics.single_period import SPParams
from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result

#: defaults of the exact step (chosen here): HiGHS nodes per sub-MILP, seconds per sub-MILP (safety
#: net), visit indices per POI and flight, largest model (arcs) worth building, time slices, k of
#: local branching
NODE_LIMIT = 300
TIME_CAP_S = 30.0
KAPPA = 2
MAX_ARCS = 40_000
SLICES = 3
BRANCH_K = 4
CP_EFFORT = 10.0  # CP-SAT deterministic time of the cp-sat step (about seconds; 5 reach small/twin-20-tr8's optimum)
#: the front sweep's proposals (chosen here): routes per aircraft group at most, seconds per master
#: solve, the masters' clique-grid steps D (h) of a first and of a fine try
LEVEL_MAX_ROUTES = 20_000
LEVEL_TIME_CAP_S = 10.0
LEVEL_GRID_H = (0.1, 0.05)


class MilpImprover:
    """The exact step of the memetic method (module docstring); an
    :class:`~airsurv_opt.heuristics.moea.memetic.ExactImprover`."""

    def __init__(self, inst: CoverageInstance, *, seed: int = 0, node_limit: int = NODE_LIMIT,
                 time_cap: float = TIME_CAP_S, kappa: int = KAPPA, max_arcs: int = MAX_ARCS, slices: int = SLICES,
                 branch_k: int = BRANCH_K, weights: Sequence[float] | None = None):
        self.inst, self.seed = inst, int(seed) % 2**31
        self.node_limit, self.time_cap, self.kappa, self.max_arcs = node_limit, time_cap, kappa, max_arcs
        self.weights = None if weights is None else tuple(weights)
        A = inst.n_aircraft
        from airsurv_opt.solve.coverage_cpsat import cp_fits

        cp = weights is None and cp_fits(inst)  # its slot model scores ws with the instance's weights
        self.neighbourhoods: list[tuple[str, int]] = [("cp-sat", 0)] if cp else []
        self.neighbourhoods += [("aircraft", a) for a in range(A)]
        self.neighbourhoods += [("slice", s) for s in range(slices)] + [("branch", branch_k)]
        self.slices = slices
        self.m = None
        self.built_kappa = 0
        self.time_build_s = 0.0
        # the size check (and Pyomo's import, about a second) happen here, before the search's clock
        # budgets are spent
        from airsurv_opt.models.coverage import model_bounds, model_size

        bnd = model_bounds(inst, kappa, None)
        self.arcs = model_size(bnd)
        # seconds a step has been seen to run past its HiGHS time limit (Pyomo's translation, the
        # polish), kept back from the deadline; first guess (chosen here): 1 s per 750 arcs, >= 1 s
        # (measured: 4.3 s at 3880 arcs, small/ladder-12x2)
        self.late_s = max(1.0, self.arcs / 750.0)
        self.disabled = (f"model too large ({self.arcs} arcs > max_arcs {self.max_arcs})"
                         if self.arcs > self.max_arcs else None)

    # ---- model
    def _model(self, need_kappa: int) -> tuple[object | None, dict]:
        from airsurv_opt.models.coverage import build_coverage_model, model_bounds, model_size

        kappa = max(self.kappa, need_kappa)
        if self.m is not None and self.built_kappa >= kappa:
            return self.m, {}
        bnd = model_bounds(self.inst, kappa, None)
        arcs = model_size(bnd)
        if arcs > self.max_arcs:
            return None, {"skipped": f"model too large ({arcs} arcs > max_arcs {self.max_arcs})"}
        t = time.perf_counter()
        self.m = build_coverage_model(self.inst, kappa=kappa, flights=None, objective="ws", weights=self.weights,
                                      revisit="soft", symmetry=False, need=("f1", "f3"))
        self.time_build_s += time.perf_counter() - t
        self.built_kappa = kappa
        return self.m, {"built": {"kappa": kappa, "arcs": len(self.m.ARC), "time_s": time.perf_counter() - t}}

    def _free(self, plan: MissionPlan, name: str, arg: int) -> set[tuple[int, int]]:
        """Flights (a, w) of the model left free by neighbourhood (name, arg); the rest is fixed."""
        m, inst = self.m, self.inst
        if name == "branch":
            return set(m.AW)
        if name == "aircraft":
            return {(a, w) for (a, w) in m.AW if a == arg}
        Tm, n = float(inst.horizon_h), self.slices
        lo, hi = arg * Tm / n, (arg + 1) * Tm / n
        pad = 0.25 * Tm / n  # neighbouring slices overlap
        free = set()
        for (a, w) in m.AW:
            if w < len(plan.takeoff[a]):
                if lo - pad <= plan.takeoff[a][w] <= hi + pad:
                    free.add((a, w))
            elif arg == n - 1:
                free.add((a, w))
        return free

    # ---- one step
    def __call__(self, plan: MissionPlan, step: int, deadline: float | None) -> tuple[MissionPlan | None, dict]:
        import pyomo.environ as pyo

        from airsurv_opt.models.coverage import DecodeError, decode_plan
        from airsurv_opt.solve.coverage_milp import canonical_plan, load_mip_start

        name, arg = self.neighbourhoods[step % len(self.neighbourhoods)]
        info: dict = {"neighbourhood": f"{name} {arg}", "n_neighbourhoods": len(self.neighbourhoods),
                      "deterministic": True}
        if name == "cp-sat":
            return self._cp_step(plan, deadline, info)
        if self.disabled:
            return None, {**info, "skipped": self.disabled, "disabled": True}
        t0 = time.perf_counter()
        plan = canonical_plan(self.inst, plan)
        need = max((p.count(i) for pa in plan.paths for p in pa for i in set(p)), default=1)
        m, built = self._model(need)
        info.update(built)
        if m is None:
            return None, info

        def cap() -> float:
            """Seconds HiGHS may take now: the time cap, or the time to the deadline less what a step
            has been seen to spend outside HiGHS's own clock (Pyomo's translation, the polish)."""
            if deadline is None:
                return self.time_cap
            return min(self.time_cap, deadline - time.perf_counter() - self.late_s)

        if cap() < 0.5:
            info["skipped"] = "no time left"
            return None, info
        start = load_mip_start(m, self.inst, plan, time_limit=cap())
        if not start.get("used"):
            info["skipped"] = f"incumbent not accepted as a MIP start: {start.get('why')}"
            return None, info
        free = self._free(plan, name, arg)
        info["free_flights"] = len(free)
        for (a, w) in m.AW:
            if (a, w) in free:
                continue
            m.z[a, w].fix(round(pyo.value(m.z[a, w])))
            m.T0[a, w].fix(pyo.value(m.T0[a, w]))
            for (i, k) in m.vis_of[a, w]:
                m.v[a, w, i, k].fix(round(pyo.value(m.v[a, w, i, k])))
        for e in m.ARC:
            if (e[0], e[1]) not in free:
                m.x[e].fix(round(pyo.value(m.x[e])))
        if name == "branch":  # local branching on v and z
            ones = [p for p in m.VIS if pyo.value(m.v[p]) > 0.5] + [("z",) + f for f in m.AW if pyo.value(m.z[f]) > 0.5]
            zeros = [p for p in m.VIS if pyo.value(m.v[p]) <= 0.5] + [("z",) + f for f in m.AW if pyo.value(m.z[f]) <= 0.5]

            def var(p):
                return m.z[p[1:]] if p[0] == "z" else m.v[p]

            m.memetic_branch = pyo.Constraint(expr=sum(1 - var(p) for p in ones) + sum(var(p) for p in zeros) <= arg)
        try:
            limit, t_solve = cap(), time.perf_counter()
            out = _highs(m, self.seed, self.node_limit, limit, warmstart=True)
            info.update({k: out[k] for k in ("termination", "objective", "bound", "nodes") if k in out})
            if out["termination"] == "maxTimeLimit":
                info["deterministic"] = False
            if out.get("objective") is None:
                return None, info
            # polish: binaries fixed at their rounded values, the LP re-solved (times at an exact vertex)
            ints = [v for v in m.component_data_objects(pyo.Var) if v.is_integer() and not v.fixed]
            for v in ints:
                v.fix(round(v.value or 0.0))
            lp = _highs(m, self.seed, None, max(cap(), 1.0), warmstart=False)
            info["polished"] = lp.get("objective") is not None
            if out["termination"] == "maxTimeLimit":  # the step's time beyond the limit HiGHS was given
                self.late_s = max(self.late_s, time.perf_counter() - t_solve - limit)
            try:
                cand = decode_plan(m, self.inst)
            except DecodeError as exc:
                info["decode_error"] = str(exc)
                return None, info
            return cand, info
        finally:
            for v in m.component_data_objects(pyo.Var):
                v.unfix()
            if hasattr(m, "memetic_branch"):
                m.del_component("memetic_branch")
            info["time_s"] = time.perf_counter() - t0

    def _cp_step(self, plan: MissionPlan, deadline: float | None, info: dict) -> tuple[MissionPlan | None, dict]:
        """The ``cp-sat`` neighbourhood (module docstring); ``time_cap`` and the deadline are its safety net."""
        from airsurv_opt.solve.coverage_cpsat import improve_plan

        t0 = time.perf_counter()
        limit = self.time_cap if deadline is None else min(self.time_cap, deadline - t0 - 0.5)
        if limit < 0.5:
            return None, {**info, "skipped": "no time left"}
        cand, out = improve_plan(self.inst, plan, seed=self.seed, effort=CP_EFFORT, time_limit=limit)
        return cand, {**info, **out, "time_s": time.perf_counter() - t0}


class MasterLevels:
    """Proposals for the memetic front sweep's levels (module docstring); a
    :class:`~airsurv_opt.heuristics.moea.memetic.LevelProposer`. The largest f2 comes from the master
    without the visit-sequence flow (small and fast), the largest f3 from the one with it; a fine f3 try
    also proposes both masters' largest-ws plans at the level. The masters are built on first use; a
    build that passes ``max_routes`` or the deadline disables the proposals."""

    def __init__(self, inst: CoverageInstance, *, max_routes: int = LEVEL_MAX_ROUTES,
                 time_cap: float = LEVEL_TIME_CAP_S):
        self.inst, self.max_routes, self.time_cap = inst, max_routes, time_cap
        self.masters: dict[tuple[str, float], object] = {}  # (kind, grid step) -> master
        self.disabled: str | None = None
        self.time_build_s = 0.0

    def __call__(self, objective: str, f1_min: float, f2_min: float | None, deadline: float | None,
                 fine: bool = False) -> tuple[list[MissionPlan], dict]:
        grid_h = LEVEL_GRID_H[1 if fine else 0]
        info: dict = {"objective": objective, "f1_min": f1_min, "f2_min": f2_min, "grid_h": grid_h,
                      "deterministic": True, "time_s": 0.0}
        end = math.inf if deadline is None else deadline
        eps = {"f1": f1_min} if f2_min is None else {"f1": f1_min, "f2": f2_min}
        # a fine f3 try also proposes the largest-ws plans at the level, first the plain master's: which
        # plan the local search can repair is hard to foresee (small/seed-6 at f1 >= 2, f2 >= 7: only the
        # plain master's, small/seed-7 at f1 >= 3, f2 >= 23: only the visit-flow master's)
        with_ws = fine and objective == "f3"
        plans = self._plans(("plain", grid_h), ("ws",), eps, end, info) if with_ws else []
        plans += self._plans(("plain" if objective == "f2" else "revisit", grid_h),
                             (objective, "ws") if with_ws else (objective,), eps, end, info)
        return plans, info

    def _plans(self, kind: tuple[str, float], objectives: tuple[str, ...], eps: dict, end: float,
               info: dict) -> list[MissionPlan]:
        """The plans of ``objectives`` solved in turn on the master ``kind`` (built on first use), within
        ``time_cap`` and ``end``; ``info`` gets the status and bound of the level's objective's solve
        and the times."""
        from airsurv_opt.solve.coverage_timeindexed import (
            DEFAULT_F3_GRID_H,
            DeadlinePassed,
            TimeIndexedMaster,
            TooLarge,
        )

        if self.disabled:
            info["skipped"] = self.disabled
            return []
        if kind not in self.masters:
            t = time.perf_counter()
            try:
                self.masters[kind] = TimeIndexedMaster(
                    self.inst, max_routes=self.max_routes, deadline=end, grid_h=kind[1],
                    f3_grid_h=None if kind[0] == "plain" else DEFAULT_F3_GRID_H)
            except (TooLarge, DeadlinePassed) as exc:
                self.disabled = info["skipped"] = str(exc)
                info["deterministic"] &= isinstance(exc, TooLarge)
                return []
            finally:
                self.time_build_s += time.perf_counter() - t
        plans, t0 = [], time.perf_counter()
        for objective in objectives:
            left = min(self.time_cap - (time.perf_counter() - t0), end - time.perf_counter())
            if left < 0.2:
                info.setdefault("skipped", "no time left")
                break
            r = self.masters[kind].solve(objective, eps, time_limit=left)
            info["time_s"] += r["solve_s"]
            info["deterministic"] &= r["status"] != "time_limit"
            if objective == info["objective"]:
                info.update({"status": r["status"], "bound": r["bound"], "master_f": r["master_f"]})
            if r["plan"] is not None:
                plans.append(r["plan"])
        return plans


def _highs(m, seed: int, node_limit: int | None, time_limit: float, warmstart: bool) -> dict:
    """One reproducible HiGHS run through Pyomo's in-process interface (as ``solve.pyomo_backend``,
    which takes no solver options): fixed random seed, one thread, a node limit; the incumbent (if
    any) is loaded into ``m``."""
    from pyomo.contrib.solver.common.factory import SolverFactory

    opts = {"random_seed": seed, "threads": 1, "mip_rel_gap": 0.0}
    if node_limit is not None:
        opts["mip_max_nodes"] = int(node_limit)
    res = SolverFactory("highs").solve(m, time_limit=max(float(time_limit), 0.1), threads=1,
                                       warmstart_discrete_vars=warmstart, load_solutions=False,
                                       raise_exception_on_nonoptimal_result=False, solver_options=opts)
    obj = res.incumbent_objective
    out = {"termination": res.termination_condition.name,
           "objective": None if obj is None else float(obj),
           "bound": None if res.objective_bound is None else float(res.objective_bound)}
    nodes = getattr(res.extra_info, "mip_node_count", None)
    if nodes is not None:
        out["nodes"] = int(nodes)
    if obj is not None:
        res.solution_loader.load_vars()
    return out


def check_memetic_cli_parameters(*, node_limit: int = NODE_LIMIT, time_cap: float = TIME_CAP_S, kappa: int = KAPPA,
                                 max_arcs: int = MAX_ARCS, slices: int = SLICES, branch_k: int = BRANCH_K) -> None:
    """Refuse a bad parameter of the exact step (one-line ParameterError naming it)."""
    params.integer(node_limit, "node_limit", minimum=1)
    params.time_limit(time_cap, "time_cap")
    params.integer(kappa, "kappa", minimum=1)
    params.integer(max_arcs, "max_arcs", minimum=0)
    params.integer(slices, "slices", minimum=1)
    params.integer(branch_k, "branch_k", minimum=1)


def plan_memetic(inst: CoverageInstance, *, seed: int = 0, pop_size: int = 1024, max_gen: int = 200,
                 n_last: int = 10, tol: float = 1e-5, p_c: float = 0.7, select: str = "feasible-ws",
                 first_wait: str = "downtime", time_limit: float | None = None,
                 memetic: MemeticParams | None = None, exact: bool = True, node_limit: int = NODE_LIMIT,
                 time_cap: float = TIME_CAP_S, kappa: int = KAPPA, max_arcs: int = MAX_ARCS,
                 slices: int = SLICES, branch_k: int = BRANCH_K, sp_params: SPParams | None = None,
                 library: list[list[list[int]]] | None = None,
                 on_generation: Callable[[int, float], None] | None = None, t_start: float | None = None,
                 target: float | None = None) -> Result:
    """``coverage plan --method memetic`` (module docstring): a :class:`Result` like the EA's, scored by
    the evaluator, method ``memetic``. ``time_limit`` (s, None: none) is the wall time of the whole call,
    counted from ``t_start`` (a ``time.perf_counter()`` instant; default: now; the CLI passes its own
    start, so reading the instance counts); ``exact=False`` runs the local search only (no MILP steps, no
    front-sweep proposals); ``target``: stop
    once a plan reaches this ws (an upper bound). Every parameter is checked before any work."""
    t0 = time.perf_counter() if t_start is None else t_start
    check_memetic_parameters(seed=seed, pop_size=pop_size, max_gen=max_gen, n_last=n_last, tol=tol, p_c=p_c,
                             select=select, first_wait=first_wait, time_limit=time_limit, mp=memetic)
    check_memetic_cli_parameters(node_limit=node_limit, time_cap=time_cap, kappa=kappa, max_arcs=max_arcs,
                                 slices=slices, branch_k=branch_k)
    improver = MilpImprover(inst, seed=seed, node_limit=node_limit, time_cap=time_cap, kappa=kappa,
                            max_arcs=max_arcs, slices=slices, branch_k=branch_k) if exact else None
    levels = MasterLevels(inst) if exact else None
    res = run_memetic(inst, seed=seed, pop_size=pop_size, max_gen=max_gen, n_last=n_last, tol=tol, p_c=p_c,
                      select=select, first_wait=first_wait, time_limit=time_limit, memetic=memetic, exact=improver,
                      levels=levels, sp_params=sp_params, library=library, on_generation=on_generation,
                      solver="pymoo+highs" if exact else "pymoo", t_start=t0, target=target)
    res.stats["memetic"]["exact"] = None if improver is None else {
        "node_limit": node_limit, "time_cap_s": time_cap, "kappa": kappa, "max_arcs": max_arcs, "slices": slices,
        "branch_k": branch_k, "model_kappa": improver.built_kappa or None, "time_build_s": improver.time_build_s,
        "levels": {"max_routes": levels.max_routes, "time_cap_s": levels.time_cap, "disabled": levels.disabled,
                   "time_build_s": levels.time_build_s}}
    return res
