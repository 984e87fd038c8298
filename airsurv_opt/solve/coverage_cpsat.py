"""An exact CP-SAT method for ws (2.36) of coverage instances whose aircraft serve disjoint POIs.

Beyond the thesis. Each aircraft a flies up to W_a flights ("slots", W_a: the most flights of its
shortest route that fit in Tm with T^dmin between them); slot w picks one of the aircraft's enumerated
routes (:func:`~airsurv_opt.solve.coverage_timeindexed.flight_routes`, (2.13)-(2.16)) by a table
constraint that also gives its duration d_r, visits n_r and, per POI, whether it is visited and the
offsets of its first and last visit (F, L, (2.3), (2.24)), and takes off at an integer time T_w. Then

* (2.17)-(2.19), (2.23): T_w >= T_(w-1) + d_(w-1) + T^dmin, T_w <= T_(w-1) + d_(w-1) + T^dmax,
  T_w + d_w <= Tm, T_w >= 0 for the slots flown (a slot is flown only after the one before);
* (2.6), (2.34): per POI, the last visit so far, p_i (0 before the first flight, so the first gap is
  rvt(i, 1)); a flight that visits i pays max(T_w + F_i - p_i - Tr, 0) (plus its own inner gaps) and
  sets p_i = T_w + L_i; a POI no flight visits pays Tm - Tr (the evaluator's rule);
* (2.7)-(2.9): (i, tau) is covered by a flight when T_w + F_i <= tau delta + Tc and T_w + L_i >= tau
  delta (exact because a flight's visits of i span <= T^f <= Tc, checked); f1 <= every window's count;
* (2.11): f2 = the flown routes' visits.

The revisit chain per aircraft is exact only when no two aircraft reach a common POI, so the method
refuses other instances (the per-aircraft gaps would overstate the violation). Then only f1, a
minimum over windows of a sum over aircraft, couples the aircraft, and CP-SAT's own bound on such a
model stays far off (small/twin-20: 0.26 after 60 s against the optimum 0.01125). So first, per
aircraft and alone (:func:`component_caps`), its best value v* (its f2 and f3 terms of ws) and, for
every window tau and level k above what a best plan covers, the best value with >= k POIs covered in
tau; these caps ("v_a <= cap when a covers >= k in tau", :func:`add_caps`) join both models. Each is
a bound of the aircraft's own relaxed model, which is the same in the model of all aircraft, so
they cut no plan. On small/twin-20 they let CP-SAT close the bound.

CP-SAT needs integers: time counts units u (``unit_h``, 1e-8 h) and the data are rounded to units.
Two models come from one builder and differ in the direction of a margin of 3 units on every
time comparison, which covers the rounding of take-offs and offsets (each < 1 unit):

* the **relaxed** model loosens every comparison (and rounds the f1, f2 weights up): every plan of
  (2.1)-(2.25) maps (take-offs rounded down) to one of its solutions with at least its ws, so its
  dual bound holds for the problem as stated (bound scope ``full``; looser by at most 3u per
  revisit gap and per window edge, and the weights' rounding, about 1e-9 in ws at u = 1e-8 h);
* the **restricted** model tightens them (but lets (2.17)-(2.19) use the evaluator's tolerance, which
  plans with take-offs forced to the limit need): each of its solutions, with take-offs T u, is a plan
  the evaluator accepts. It gets the relaxed model's solution as a hint.

The plan of the Result is the best plan either model's solutions decode to, scored by the one
evaluator; status ``optimal`` when it reaches the relaxed bound within
:data:`~airsurv_opt.solve.pyomo_backend.OPTIMALITY_TOLERANCE`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.instances.coverage import CoverageInstance
from airsurv_opt.result import Result, Status, relative_gap

if TYPE_CHECKING:
    from airsurv_opt.evaluation.coverage import MissionPlan

DEFAULT_UNIT_H = 1e-8  # the integer time unit u (h), chosen here: the bound's rounding stays near 1e-9 in ws
MARGIN = 3  # units added (relaxed) or taken (restricted) on every time comparison (module docstring)
CAPS_SHARE = 0.35  # of the time limit (at most) for the per-aircraft value bounds when f1 couples aircraft
CAP_SOLVE_S = 15.0  # at most per level of a cap (s): most take 1-3 s on small/twin-20, a rare one minutes
RELAXED_SHARE = 0.7  # of the time left for the relaxed model (the bound); the restricted one gets the rest
MIN_RESTRICTED_S = 0.5  # the restricted model is built and solved only with this much time left
RESERVE_S = 0.3  # of the time limit kept back for decoding, scoring and the Result


@dataclass
class SlotModel:
    """A built CP-SAT model with what decoding needs: per aircraft, per slot (flown, route, take-off)."""

    model: object
    slots: list[list[tuple]] = field(default_factory=list)
    routes: list = field(default_factory=list)
    value: dict = field(default_factory=dict)  # aircraft -> its f2 and f3 terms of ws (objective units)
    profile: dict = field(default_factory=dict)  # aircraft -> per window, the POIs it covers
    visits: dict = field(default_factory=dict)  # aircraft -> (flown, T, visited, F, L, POI) per slot and POI
    windows: list = field(default_factory=list)  # per window, its (start, end) in units with the margin
    unit: float = DEFAULT_UNIT_H
    scale: float = 1.0  # ws per objective unit


def check_cpsat_instance(inst: CoverageInstance) -> None:
    """One-line ParameterError when an instance is outside the method's scope (module docstring)."""
    from airsurv_opt.errors import ParameterError

    reach = inst.poi_reach
    shared = np.nonzero(reach.sum(axis=0) > 1)[0]
    if shared.size:
        a, b = np.nonzero(reach[:, shared[0]])[0][:2]
        raise ParameterError(f"method: 'cp' needs each POI within reach of one aircraft only; POI {shared[0]} is "
                             f"within reach of {inst.aircraft[a].name} and {inst.aircraft[b].name} "
                             "(use --method ti or milp)")
    if float(np.max(inst.ac_max_flight)) > inst.window_h + 1e-9:
        raise ParameterError(f"method: 'cp' needs flights no longer than a window (T^f {np.max(inst.ac_max_flight):g} h "
                             f"> Tc {inst.window_h:g} h); use --method ti or milp")


def cp_fits(inst: CoverageInstance) -> bool:
    """Whether the method fits: aircraft that reach disjoint POIs, two or more of them (coupled by f1
    only, which neither the MILP nor ``ti`` proves at 20 cells: small/twin-20). ``coverage solve
    --method auto`` then takes ``cp``, and the memetic method's exact step its ``cp-sat`` neighbourhood."""
    from airsurv_opt.errors import ParameterError

    try:
        check_cpsat_instance(inst)
    except ParameterError:
        return False
    return int(inst.poi_reach.any(axis=1).sum()) >= 2


def _route_table(inst: CoverageInstance, routes, pois: list[int], u: float, sign: int) -> list[list[int]]:
    """Rows (route, d, n, inner violation, then per POI: visited, F, L) in units; the inner violation
    (gaps within the flight) is rounded down (relaxed, ``sign`` +1) or up (restricted)."""
    rows = []
    rnd = math.floor if sign > 0 else math.ceil
    for r in range(routes.duration.size):
        keep = routes.cells[r] >= 0
        cells, offs = routes.cells[r][keep], routes.offsets[r][keep]
        inner = 0.0
        row = [r, round(routes.duration[r] / u), int(cells.size), 0]
        for i in pois:
            at = offs[cells == i]
            inner += float(np.maximum(np.diff(at) - inst.revisit_h, 0.0).sum())
            row += [1, round(at[0] / u), round(at[-1] / u)] if at.size else [0, 0, 0]
        row[3] = int(rnd(inner / u))
        rows.append(row)
    return rows


def build_slot_model(inst: CoverageInstance, *, relaxed: bool, unit_h: float = DEFAULT_UNIT_H,
                     aircraft: Sequence[int] | None = None) -> SlotModel:
    """The relaxed (``relaxed=True``) or restricted CP-SAT slot model (module docstring) of the given
    ``aircraft`` (default: all). With all aircraft the objective is ws (in units of ``scale``); with a
    subset it is their part of ws without f1 (a component's value, :func:`component_caps`)."""
    from ortools.sat.python import cp_model

    u, sign = float(unit_h), (1 if relaxed else -1)
    m = cp_model.CpModel()
    S, NT, Tm, Tr = inst.n_pois, inst.n_windows, inst.horizon_h, inst.revisit_h
    w1, w2, w3 = inst.weights
    per_unit = w3 * u / (S * Tr)  # ws of one unit of revisit violation (2.34), (2.36)
    scale = per_unit if per_unit > 0 else 1e-9 * min(x for x in (w1 / S, w2 / inst.f2_norm, 1.0) if x > 0)
    up = math.ceil if relaxed else math.floor
    coef = (up(w1 / S / scale), up(w2 / inst.f2_norm / scale), round(per_unit / scale))
    out = SlotModel(m, unit=u, scale=scale)
    out.windows = [(round(tau * inst.window_step_h / u) - sign * MARGIN,
                    round((tau * inst.window_step_h + inst.window_h) / u) + sign * MARGIN) for tau in range(NT)]
    chosen = range(inst.n_aircraft) if aircraft is None else aircraft
    reached: set[int] = set()
    for a in range(inst.n_aircraft):
        out.slots.append([])
        out.routes.append(None)
        if a in chosen:
            reached |= _add_aircraft(out, inst, a, u, sign, coef)
    miss = coef[2] * round(max(Tm - Tr, 0.0) / u)  # (2.34): an unvisited POI
    if aircraft is not None:
        m.Maximize(sum(out.value.values()))
        return out
    f1 = m.NewIntVar(0, S, "f1")
    for tau in range(NT):
        m.Add(f1 <= sum(p[tau] for p in out.profile.values()))  # (2.9)
    m.Maximize(coef[0] * f1 + sum(out.value.values()) - miss * (S - len(reached)))  # (2.36)
    return out


def _add_aircraft(out: SlotModel, inst: CoverageInstance, a: int, u: float, sign: int,
                  coef: tuple[int, int, int]) -> set[int]:
    """Aircraft ``a``'s slots, its value (f2 and f3 terms of ws) and window profile in ``out``; the
    POIs it reaches."""
    from airsurv_opt.evaluation.coverage import TOL as EVAL_TOL
    from airsurv_opt.solve.coverage_timeindexed import flight_routes

    m = out.model
    NT, Tm = inst.n_windows, inst.horizon_h
    tm_u, tr_u, slack = round(Tm / u), round(inst.revisit_h / u), sign * MARGIN
    # (2.17)-(2.19) in the restricted model: the evaluator accepts them within its tolerance, which plans
    # whose take-offs are forced to the limit need (small/twin-20-tr8); windows get no such tolerance
    sched = slack if sign > 0 else max(-MARGIN, math.floor(EVAL_TOL / u) - MARGIN)
    routes = flight_routes(inst, a)
    out.routes[a] = routes
    pois = sorted({int(c) for c in routes.cells.ravel() if c >= 0})
    if not pois:
        out.value[a], out.profile[a] = m.NewConstant(0), [m.NewConstant(0)] * NT
        return set()
    rows = _route_table(inst, routes, pois, u, sign)
    dmin, dmax = float(inst.ac_dmin[a]), float(inst.ac_dmax[a])
    n_slots = max(1, int(math.floor((Tm + dmin) / (float(routes.duration.min()) + dmin) + 1e-9)))
    visits, violations = [], []
    covers: dict[tuple[int, int], list] = {(i, t): [] for i in pois for t in range(NT)}
    last = {i: 0 for i in pois}  # p_i: the last visit so far (0: rvt(i, 1) is the first visit's time)
    seen: dict[int, list] = {i: [] for i in pois}
    prev = None
    for w in range(n_slots):
        flown = m.NewBoolVar(f"flown_{a}_{w}")
        route = m.NewIntVar(0, routes.duration.size - 1, f"route_{a}_{w}")
        dur, n, inner = (m.NewIntVar(0, tm_u, "") for _ in range(3))
        hit = {i: m.NewBoolVar("") for i in pois}
        first = {i: m.NewIntVar(0, tm_u, "") for i in pois}
        lastv = {i: m.NewIntVar(0, tm_u, "") for i in pois}
        m.AddAllowedAssignments([route, dur, n, inner] + [x for i in pois for x in (hit[i], first[i], lastv[i])], rows)
        T = m.NewIntVar(0, tm_u + MARGIN, f"takeoff_{a}_{w}")
        m.Add(T + dur <= tm_u + sched).OnlyEnforceIf(flown)  # (2.19)
        if prev is not None:
            p_flown, p_T, p_dur = prev
            m.AddImplication(flown, p_flown)
            m.Add(T >= p_T + p_dur + round(dmin / u) - sched).OnlyEnforceIf(flown)  # (2.17)
            m.Add(T <= p_T + p_dur + round(dmax / u) + sched).OnlyEnforceIf(flown)  # (2.18)
        out.slots[a].append((flown, route, T))
        for total, x in ((visits, n), (violations, inner)):  # (2.11); gaps within the flight (2.34)
            y = m.NewIntVar(0, tm_u, "")
            m.Add(y == x).OnlyEnforceIf(flown)
            m.Add(y == 0).OnlyEnforceIf(flown.Not())
            total.append(y)
        for i in pois:
            e = m.NewBoolVar("")  # this flight visits i
            m.AddBoolAnd([flown, hit[i]]).OnlyEnforceIf(e)
            m.AddBoolOr([flown.Not(), hit[i].Not()]).OnlyEnforceIf(e.Not())
            seen[i].append(e)
            gap = m.NewIntVar(0, tm_u + 2 * MARGIN, "")
            m.Add(gap >= T + first[i] - last[i] - tr_u - slack).OnlyEnforceIf(e)  # (2.6), (2.34)
            violations.append(gap)
            nxt = m.NewIntVar(0, 2 * tm_u + 2 * MARGIN, "")
            m.Add(nxt == T + lastv[i]).OnlyEnforceIf(e)
            m.Add(nxt == last[i]).OnlyEnforceIf(e.Not())
            last[i] = nxt
            out.visits.setdefault(a, []).append((flown, T, hit[i], first[i], lastv[i], i))
            for tau, (lo, hi) in enumerate(out.windows):
                c = m.NewBoolVar("")  # (2.7)-(2.8): this flight covers (i, tau)
                m.AddImplication(c, e)
                m.Add(T + first[i] <= hi).OnlyEnforceIf(c)
                m.Add(T + lastv[i] >= lo).OnlyEnforceIf(c)
                covers[(i, tau)].append(c)
        prev = (flown, T, dur)
    never = []
    for i in pois:
        x = m.NewBoolVar("")
        m.AddBoolOr(seen[i] + [x])
        never.append(x)
    profile = []
    for tau in range(NT):
        ys = []
        for i in pois:
            y = m.NewBoolVar("")  # (2.8) y(i, tau)
            m.AddBoolOr(covers[(i, tau)]).OnlyEnforceIf(y)
            ys.append(y)
        p = m.NewIntVar(0, len(pois), f"profile_{a}_{tau}")
        m.Add(p == sum(ys))
        profile.append(p)
    miss = round(max(Tm - inst.revisit_h, 0.0) / u)
    worst = coef[2] * (n_slots * (len(pois) + 1) * (tm_u + 2 * MARGIN) + miss * len(pois))
    value = m.NewIntVar(-worst, coef[1] * n_slots * max(r[2] for r in rows), f"value_{a}")
    m.Add(value == coef[1] * sum(visits) - coef[2] * (sum(violations) + miss * sum(never)))
    out.value[a], out.profile[a] = value, profile
    return set(pois)


def component_caps(inst: CoverageInstance, a: int, *, unit_h: float, deadline: float, run: Callable) -> dict:
    """Bounds on aircraft ``a``'s value (its f2 and f3 terms of ws) from its own relaxed model: ``best``
    (no window asked for) and ``caps[(tau, k)]``, the best with >= k POIs covered in window tau, for the
    k above the profile of the best solution (``None``: no plan covers k). CP-SAT's bounds, so they hold
    when a solve stops early; ``run(model, limit, name)`` solves; none after ``deadline``."""
    from ortools.sat.python import cp_model

    sm = build_slot_model(inst, relaxed=True, unit_h=unit_h, aircraft=[a])
    solver, status = run(sm, deadline - time.perf_counter(), f"aircraft {inst.aircraft[a].name} alone")
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return {"best": None, "caps": {}}
    out = {"best": math.floor(solver.BestObjectiveBound() + 1e-6), "caps": {}}
    top = len(np.unique(sm.routes[a].cells[sm.routes[a].cells >= 0]))  # the POIs it reaches
    free = covered_profile(sm, a, solver.Value)  # per window: levels a best solution covers (cap: best)
    for tau in range(len(sm.windows)):
        for k in range(free[tau] + 1, top + 1):
            if time.perf_counter() >= deadline:
                return out
            level = build_slot_model(inst, relaxed=True, unit_h=unit_h, aircraft=[a])
            level.model.Add(level.profile[a][tau] >= k)
            limit = min(deadline - time.perf_counter(), CAP_SOLVE_S)  # a slow level keeps a valid, looser cap
            solved, status = run(level, limit, f"aircraft {inst.aircraft[a].name}, window {tau}")
            if status == cp_model.INFEASIBLE:
                out["caps"][(tau, k)] = None  # and every level above
                break
            if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
                out["caps"][(tau, k)] = cap = math.floor(solved.BestObjectiveBound() + 1e-6)
                if cap >= out["best"]:  # a best solution covers this level: what else it covers is free too
                    free = np.maximum(free, covered_profile(level, a, solved.Value)).tolist()
                    del out["caps"][(tau, k)]
    return out


def covered_profile(sm: SlotModel, a: int, value: Callable) -> list[int]:
    """Per window, the POIs aircraft ``a``'s flights in a solution cover under the model's window
    rule (the model's own coverage literals may stay off where f1 does not ask for them)."""
    hits = [set() for _ in sm.windows]
    for flown, T, visited, F, L, i in sm.visits.get(a, []):
        if value(flown) and value(visited):
            first, last = value(T) + value(F), value(T) + value(L)
            for tau, (lo, hi) in enumerate(sm.windows):
                if first <= hi and last >= lo:
                    hits[tau].add(i)
    return [len(h) for h in hits]


def add_caps(sm: SlotModel, a: int, bounds: dict) -> None:
    """:func:`component_caps`'s bounds on aircraft ``a`` as constraints of a model of every aircraft."""
    m, value, profile = sm.model, sm.value[a], sm.profile[a]
    if bounds["best"] is not None:
        m.Add(value <= bounds["best"])
    for (tau, k), cap in bounds["caps"].items():
        if cap is None:
            m.Add(profile[tau] <= k - 1)
            continue
        b = m.NewBoolVar("")
        m.Add(profile[tau] >= k).OnlyEnforceIf(b)
        m.Add(profile[tau] <= k - 1).OnlyEnforceIf(b.Not())
        m.Add(value <= cap).OnlyEnforceIf(b)


def decode(inst: CoverageInstance, sm: SlotModel, value: Callable) -> dict:
    """The plan (``plan.json`` layout) of a solution (``value``: the solver's or callback's Value)."""
    aircraft = []
    for a, slots in enumerate(sm.slots):
        flights = []
        for flown, route, T in slots:
            if value(flown):
                r = int(value(route))
                cells = sm.routes[a].cells[r]
                flights.append({"takeoff_h": int(value(T)) * sm.unit, "path": [int(c) for c in cells[cells >= 0]]})
        aircraft.append({"name": inst.aircraft[a].name, "flights": flights})
    return {"instance": inst.name, "aircraft": aircraft}


def _cp_solver(seed: int, workers: int, seconds: float):
    """A CP-SAT solver with ``workers`` workers, seed ``seed`` and a wall-time limit (>= 0.01 s)."""
    from ortools.sat.python import cp_model

    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(float(seconds), 0.01)
    solver.parameters.num_workers = int(workers)
    solver.parameters.random_seed = int(seed)
    return solver


def solve_cpsat(inst: CoverageInstance, *, time_limit: float = 60.0, seed: int = 0, threads: int = 2,
                unit_h: float = DEFAULT_UNIT_H, t_start: float | None = None,
                on_phase: Callable[[str], None] | None = None, plans: Sequence[MissionPlan] = ()) -> Result:
    """``cp`` mode (module docstring): the relaxed model for ``RELAXED_SHARE`` of the time, the
    restricted one, hinted with its solution, for the rest; ``time_limit`` is the wall time from
    ``t_start`` (default: now); ``plans``: given plans, candidates too."""
    from ortools.sat.python import cp_model

    from airsurv_opt.evaluation.coverage import MissionPlan, evaluate_plan
    from airsurv_opt.solve.pyomo_backend import OPTIMALITY_TOLERANCE

    t0 = time.perf_counter() if t_start is None else t_start
    check_cpsat_instance(inst)
    tell = on_phase or (lambda text: None)
    phases: list[list] = []
    best: dict = {"plan": None, "ws": None}

    def left() -> float:
        return float(time_limit) - RESERVE_S - (time.perf_counter() - t0)

    def say(text: str) -> None:
        phases.append([round(time.perf_counter() - t0, 2), text])
        tell(text)

    def offer(plan: MissionPlan) -> None:
        ev = evaluate_plan(inst, plan)
        if ev["feasible"] and (best["ws"] is None or ev["ws"] > best["ws"]):
            best.update(plan=plan.to_dict(inst), ws=float(ev["ws"]))

    for given in plans:
        offer(given)

    def run(sm: SlotModel, limit: float, name: str) -> tuple[object, object]:
        solver = _cp_solver(seed, threads, limit)

        class Progress(cp_model.CpSolverSolutionCallback):
            def on_solution_callback(self) -> None:
                tell(f"{name}: model ws {self.ObjectiveValue() * sm.scale:.6g}, "
                     f"bound {self.BestObjectiveBound() * sm.scale:.6g}")

        status = solver.Solve(sm.model, Progress())
        if status == cp_model.MODEL_INVALID:  # a bug of this module, not of the input
            raise RuntimeError(f"CP-SAT {name} slot model invalid: {sm.model.Validate()}")
        return solver, status

    flying = [a for a in range(inst.n_aircraft) if inst.poi_reach[a].any()]
    caps = {}
    if len(flying) > 1:  # f1 couples the aircraft: bound each one's value first (module docstring)
        say("CP-SAT per aircraft: value bounds by window coverage")
        end = t0 + CAPS_SHARE * float(time_limit)
        for n, a in enumerate(flying):  # an equal share of what is left for each aircraft
            deadline = time.perf_counter() + (end - time.perf_counter()) / (len(flying) - n)
            caps[a] = component_caps(inst, a, unit_h=unit_h, deadline=deadline, run=run)
    say("CP-SAT relaxed slot model (the bound)")
    relaxed = build_slot_model(inst, relaxed=True, unit_h=unit_h)
    for a, bounds in caps.items():
        add_caps(relaxed, a, bounds)
    solver, status = run(relaxed, RELAXED_SHARE * left(), "relaxed")
    found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    bound = solver.BestObjectiveBound() * relaxed.scale if status != cp_model.INFEASIBLE else None
    bound = bound if bound is not None and math.isfinite(bound) else None
    stats = {"relaxed": {"status": solver.StatusName(status), "bound": bound, "time_s": solver.WallTime()},
             "aircraft_caps": {inst.aircraft[a].name: len(b["caps"]) for a, b in caps.items()}}
    if found:
        offer(MissionPlan.from_dict(inst, decode(inst, relaxed, solver.Value)))  # often feasible as it is
    if left() > MIN_RESTRICTED_S and (best["ws"] is None or bound is None
                                      or relative_gap(best["ws"], bound) > OPTIMALITY_TOLERANCE):
        say("CP-SAT restricted slot model (a plan)")
        restricted = build_slot_model(inst, relaxed=False, unit_h=unit_h)
        for a, bounds in caps.items():
            add_caps(restricted, a, bounds)  # they bound its plans too: each is a plan of the relaxed model
        if found:  # the relaxed solution as a hint
            for (_, route, T), (_, r_route, r_T) in zip((x for a in relaxed.slots for x in a),
                                                        (x for a in restricted.slots for x in a)):
                restricted.model.AddHint(r_route, solver.Value(route))
                restricted.model.AddHint(r_T, solver.Value(T))
        solver2, status2 = run(restricted, left(), "restricted")
        if status2 in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            offer(MissionPlan.from_dict(inst, decode(inst, restricted, solver2.Value)))
        stats["restricted"] = {"status": solver2.StatusName(status2), "time_s": solver2.WallTime()}
    ws, plan = best["ws"], best["plan"]
    gap = relative_gap(ws, bound)
    if gap is not None and gap <= OPTIMALITY_TOLERANCE:
        status_out = Status.OPTIMAL
    elif status == cp_model.INFEASIBLE:  # the relaxation has no solution: neither has the problem
        status_out = Status.INFEASIBLE
    elif status == cp_model.OPTIMAL:  # the relaxed optimum is proven, no plan found reaches it
        status_out = Status.FEASIBLE
    else:
        status_out = Status.TIME_LIMIT
    ev = evaluate_plan(inst, MissionPlan.from_dict(inst, plan)) if plan is not None else None
    stats.update({"bound_scope": "full", "bound_source": "cp-sat relaxed slot model", "unit_h": unit_h,
                  "time_limit_s": float(time_limit), "objective": "ws", "method": "cp", "phases": phases})
    return Result(problem="coverage", instance=inst.name, method="cp-ws", solver="cp-sat", status=status_out,
                  objective=ws, bound=bound, gap=gap, seed=seed, sense="max", time_s=time.perf_counter() - t0,
                  solution=plan, evaluation=ev, stats=stats,
                  message="plan: the CP-SAT slot models' solutions, scored by the evaluator; bound: the relaxed "
                          "slot model")


def hint_plan(sm: SlotModel, plan: MissionPlan) -> int:
    """Hints of ``plan`` (flown, route, take-off per slot) in a slot model; the flights hinted (a
    path that is not one of the enumerated routes, or a flight beyond the slots, is left out)."""
    n = 0
    for a, slots in enumerate(sm.slots):
        if not slots:
            continue
        index = {tuple(int(c) for c in row[row >= 0]): r for r, row in enumerate(sm.routes[a].cells)}
        flights = list(zip(plan.takeoff[a], plan.paths[a]))
        for w, (flown, route, T) in enumerate(slots):
            r = index.get(tuple(int(i) for i in flights[w][1])) if w < len(flights) else None
            sm.model.AddHint(flown, r is not None)
            if r is not None:
                sm.model.AddHint(route, r)
                sm.model.AddHint(T, math.floor(flights[w][0] / sm.unit))
                n += 1
    return n


def improve_plan(inst: CoverageInstance, plan: MissionPlan, *, seed: int, effort: float,
                 time_limit: float) -> tuple[MissionPlan | None, dict]:
    """The memetic method's CP-SAT step (:class:`~airsurv_opt.solve.coverage_memetic.MilpImprover`):
    the restricted slot model of every aircraft, hinted with ``plan``, solved by one CP-SAT worker
    with a fixed seed for ``effort`` units of its deterministic time (reproducible); ``time_limit``
    (s) is a safety net only (``info["deterministic"]`` False when it strikes). Returns its best
    solution as a plan (an evaluator-feasible one, module docstring), or None."""
    from ortools.sat.python import cp_model

    from airsurv_opt.evaluation.coverage import MissionPlan

    t0 = time.perf_counter()
    sm = build_slot_model(inst, relaxed=False)
    info = {"hinted_flights": hint_plan(sm, plan)}
    solver = _cp_solver(seed, 1, float(time_limit) - (time.perf_counter() - t0))
    solver.parameters.max_deterministic_time = float(effort)
    status = solver.Solve(sm.model)
    info.update({"termination": solver.StatusName(status), "deterministic_time": solver.deterministic_time,
                 "deterministic": solver.deterministic_time >= float(effort) - 1e-6 or status == cp_model.OPTIMAL,
                 "objective": solver.ObjectiveValue() * sm.scale if status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
                 else None})
    if info["objective"] is None:
        return None, info
    return MissionPlan.from_dict(inst, decode(inst, sm, solver.Value)), info
