"""The complete Pareto front of max (f1, f2, f3) with a certificate: the time-indexed relaxation bounds
every level, the MILP closes the levels it leaves open.

f1 (2.9) and f2 (2.11) take integer values, so the front is the best f3 (2.34) of each level
f1 >= e1, f2 >= e2 with dominance filtering (the epsilon-constraint sweep of
:func:`~airsurv_opt.solve.coverage_milp.pareto_front`). Here each level gets:

* an upper bound u on its best f3 from the time-indexed master
  (:class:`~airsurv_opt.solve.coverage_timeindexed.TimeIndexedMaster`, visit-sequence flow on): built once,
  solved per level; it holds for (2.1)-(2.25) as stated, and an infeasible master proves the level
  empty;
* a lower point: the best known plan at the level (the points given, the master's own flights when
  the evaluator accepts them, the MILP's plans), every one scored by the one evaluator;
* when the two differ, the MILP (2.1)-(2.25) with ``kappa="full"``, objective f3 and the level's
  epsilon rows, for at most ``level_time_limit`` s: its plan joins the lower points, its bound
  (scope ``full``) tightens u, its proof of infeasibility closes the level.

The sweep: for e1 = 0, 1, ... and e2 rising from 0, a level is *closed* when a lower point p reaches
u (then every plan q with q1 = e1, e2 <= q2 <= p2 has q3 <= u <= p3 (+ ``F3_TOL``): p weakly
dominates it and is the level's upper point, the next level is e2 = p2 + 1; a known p with f3 = 0
closes its level at once, since f3 <= 0 for every plan, and so does one that reaches the bound of a
lower level, f1 >= e1' <= e1 and f2 >= e2' <= e2, whose plans include this level's) or when it is
proven empty (the sweep goes to e1 + 1; e1 stops at an empty (e1, 0)); a level above the plain
master's largest f1, or above its largest f2 at f1 >= e1, is empty. An open level adds the upper
point (e1, m2, u) and goes on at m2 + 1, m2 the f2 of the master's solution (>= e2; the level's
bound holds for every higher e2). Every plan of the problem is
then weakly dominated by an upper point, so

    HV(lower points) <= HV(the exact front) <= HV(upper points)

for any reference point, and the front is exact (``exact``) when every level was closed. A
heuristic's hypervolume over HV(upper) is a certified lower bound of its ratio to the exact front.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from airsurv_opt import params
from airsurv_opt.instances.coverage import CoverageInstance

F3_TOL = 1e-6  # h: a lower point within this of the upper bound closes its level
DEFAULT_LEVEL_TIME_S = 60.0


def certified_front(inst: CoverageInstance, known: Sequence[Sequence[float]] = (), *, time_limit: float = 600.0,
                    level_time_limit: float = DEFAULT_LEVEL_TIME_S, milp: bool = True,
                    f3_grid_h: float | None = None, on_phase: Callable[[str], None] | None = None) -> dict:
    """The front sweep of the module docstring within ``time_limit`` s (wall time, the masters' builds
    included; each master or MILP solve at most ``level_time_limit`` s, its bound still valid when it
    stops). ``known``: (f1, f2, f3) of plans the evaluator accepted (e.g. a heuristic's front).
    ``milp``: close open levels with the MILP (else with the master's bounds only).

    Returns ``lower`` (non-dominated points of feasible plans), ``upper`` (upper points), ``exact``,
    ``levels`` (one record per level), ``time_s``; ``complete`` is False when the time limit stopped
    the sweep (then ``upper`` bounds only the levels swept, and ``exact`` is False).
    :class:`~airsurv_opt.solve.coverage_timeindexed.TooLarge` when the routes pass their cap."""
    params.time_limit(time_limit, "time_limit")
    params.time_limit(level_time_limit, "level_time_limit")
    if f3_grid_h is not None:
        params.number(f3_grid_h, "f3_grid_h", minimum=0.0, maximum=float(inst.revisit_h), strict_minimum=True)
    return _Sweep(inst, known, time_limit, level_time_limit, milp, f3_grid_h, on_phase).run()


class _Sweep:
    """State of one :func:`certified_front` run."""

    def __init__(self, inst, known, time_limit, level_time_limit, milp, f3_grid_h, on_phase) -> None:
        self.t0 = time.perf_counter()
        self.inst, self.time_limit, self.level_time_limit, self.milp = inst, float(time_limit), level_time_limit, milp
        self.f3_grid_h = f3_grid_h
        self.say = on_phase or (lambda text: None)
        self.lower = [[float(v) for v in p[:3]] for p in known]
        self.masters: dict[str, object] = {}
        self.levels: list[dict] = []
        self.f2_caps: dict[int, float] = {}
        self.f1_top: float | None = None

    def left(self) -> float:
        return self.time_limit - (time.perf_counter() - self.t0)

    def budget(self) -> float:
        return min(self.level_time_limit, self.left())

    def master(self, kind: str):
        """The time-indexed master, built on first use: "plain" (f3 <= 0 but for unvisited POIs; small,
        for the f2 caps) or "revisit" (the visit-sequence flow, for the f3 bounds)."""
        from airsurv_opt.solve.coverage_timeindexed import DEFAULT_F3_GRID_H, TimeIndexedMaster

        if kind not in self.masters:
            self.say(f"time-indexed master ({kind})")
            h3 = None if kind == "plain" else (self.f3_grid_h or DEFAULT_F3_GRID_H)
            self.masters[kind] = TimeIndexedMaster(self.inst, f3_grid_h=h3, deadline=self.t0 + self.time_limit)
        return self.masters[kind]

    def offer(self, plan) -> None:
        """A plan, scored by the evaluator, joins the lower points when feasible."""
        from airsurv_opt.evaluation.coverage import evaluate_plan

        if plan is not None:
            self.add(evaluate_plan(self.inst, plan))

    def add(self, ev: dict | None) -> None:
        """An evaluation (the evaluator's dict) joins the lower points when feasible."""
        if ev is not None and ev["feasible"]:
            self.lower.append([float(ev[k]) for k in ("f1", "f2", "f3")])

    def best_at(self, e1: int, e2: int) -> list[float] | None:
        """The known point of highest f3 (then f2) at the level."""
        at = [p for p in self.lower if p[0] >= e1 - 1e-9 and p[1] >= e2 - 1e-9]
        return max(at, key=lambda p: (p[2], p[1])) if at else None

    def f1_cap(self) -> float:
        """An upper bound on f1 over all plans (the plain master's; -1: no plan)."""
        if self.f1_top is None:
            self.f1_top = _integer_cap(self.master("plain").solve("f1", time_limit=self.budget()))
        return self.f1_top

    def f2_cap(self, e1: int) -> float:
        """An upper bound on f2 over the plans with f1 >= e1 (the plain master's, and no more than at a
        lower f1 level; -1: none exists)."""
        if e1 not in self.f2_caps:
            cap = _integer_cap(self.master("plain").solve("f2", {"f1": e1}, time_limit=self.budget()))
            self.f2_caps[e1] = min([cap] + [c for k, c in self.f2_caps.items() if k < e1])
        return self.f2_caps[e1]

    def level(self, e1: int, e2: int) -> dict:
        """One level's record: ``empty`` (proven), or ``upper`` (its upper point), ``next_e2`` and
        ``closed`` (a lower point reaches the bound). A solve the time limit stops still bounds the
        level (its dual bound, else f3 <= 0)."""
        from airsurv_opt.solve.coverage_milp import solve_coverage_milp

        rec: dict = {"e1": e1, "e2": e2}
        p = self.best_at(e1, e2)
        if p is not None and p[2] >= -F3_TOL:  # f3 <= 0 for every plan (2.34): p is the level's best
            return _closed(rec, p, "f3 = 0", 0.0)
        # a level's plans are plans of every lower level: their bounds hold here too
        inherited = min([r["bound"] for r in self.levels if "bound" in r and r["e1"] <= e1 and r["e2"] <= e2],
                        default=0.0)
        if p is not None and p[2] >= inherited - F3_TOL:
            return _closed(rec, p, "a lower level's bound", inherited)
        if e1 > self.f1_cap():
            return {**rec, "empty": f"f1 <= {self.f1_cap():g} (plain master)"}
        if e2 > self.f2_cap(e1):
            return {**rec, "empty": f"f2 <= {self.f2_cap(e1):g} (plain master)"}
        self.say(f"level f1 >= {e1}, f2 >= {e2}: master")
        m = self.master("revisit").solve("f3", {"f1": e1, "f2": e2}, time_limit=self.budget())
        rec.update({"master_status": m["status"], "master_bound": m["bound"], "master_s": m["solve_s"]})
        if m["status"] == "infeasible":
            return {**rec, "empty": "revisit master"}
        self.offer(m["plan"])
        cap = self.f2_cap(e1)
        u = min(inherited, m["bound"] if m["bound"] is not None else 0.0)  # f3 <= 0 for every plan (2.34)
        # the levels up to m2 share the master's optimum; without its bound, u = 0 holds up to the cap
        m2 = (int(round(m["master_f"][1])) if m["status"] == "optimal" else
              e2 if m["bound"] is not None or not math.isfinite(cap) else int(cap))
        p = self.best_at(e1, e2)
        if self.milp and (p is None or p[2] < u - F3_TOL) and self.left() > 1.0:
            self.say(f"level f1 >= {e1}, f2 >= {e2}: MILP (best known f3 {'-' if p is None else round(p[2], 4)}, "
                     f"bound {u:.4f})")
            r = solve_coverage_milp(self.inst, objective="f3", eps={"f1": e1 - 1e-6, "f2": e2 - 1e-6}, kappa="full",
                                    time_limit=self.budget())
            rec.update({"milp_status": r.status.value, "milp_bound": r.bound, "milp_s": r.time_s,
                        "milp_scope": r.stats.get("bound_scope")})
            self.add(r.evaluation)
            if r.stats.get("bound_scope") == "full":
                if r.status.value == "infeasible":
                    return {**rec, "empty": "MILP"}
                if r.bound is not None and math.isfinite(r.bound):
                    u = min(u, float(r.bound))
            p = self.best_at(e1, e2)
        if p is not None and p[2] >= u - F3_TOL:  # p weakly dominates every plan of f1 = e1, f2 <= p2
            return _closed(rec, p, "bound reached", u)
        top = max(m2, e2)  # open: u bounds every level from e2 on
        return {**rec, "bound": u, "closed": False, "upper": [float(e1), float(top), u], "next_e2": top + 1}

    def run(self) -> dict:
        from airsurv_opt.solve.coverage_milp import nondominated
        from airsurv_opt.solve.coverage_timeindexed import DeadlinePassed

        upper, levels, complete, e1 = [], self.levels, True, 0
        try:
            while complete:
                e2 = 0
                while True:
                    if self.left() <= 0.5:
                        complete = False
                        break
                    rec = self.level(e1, e2)
                    levels.append(rec)
                    if "empty" in rec:
                        break
                    upper.append(rec.pop("upper"))
                    e2 = rec["next_e2"]
                if e2 == 0:  # (e1, 0) is empty: so is every higher f1
                    break
                e1 += 1
        except DeadlinePassed:  # a master's build
            complete = False
        return {"lower": nondominated(self.lower) if self.lower else [], "upper": nondominated(upper) if upper else [],
                "exact": complete and all(r.get("closed") or "empty" in r for r in levels), "complete": complete,
                "levels": levels, "n_levels": len(levels), "time_s": time.perf_counter() - self.t0,
                "masters": {k: m.size for k, m in self.masters.items()}}


def _closed(rec: dict, p: list[float], by: str, bound: float) -> dict:
    """The record of a level closed by the lower point ``p`` (its upper point too) at ``bound``."""
    return {**rec, "closed": True, "by": by, "bound": bound, "point": p, "upper": list(p),
            "next_e2": int(round(p[1])) + 1}


def _integer_cap(solve: dict) -> float:
    """The largest integer value a master solve allows its (integer) objective: -1 when infeasible,
    inf without a bound."""
    if solve["status"] == "infeasible":
        return -1.0
    return math.inf if solve["bound"] is None else float(math.floor(solve["bound"] + 1e-6))


def front_hypervolumes(lower: Sequence[Sequence[float]], upper: Sequence[Sequence[float]],
                       fronts: dict[str, Sequence[Sequence[float]]]) -> dict:
    """Hypervolumes (reference point: the componentwise minimum over every set minus (1, 1, 1 h)) of
    the lower and upper points and of each named front, with each front's ratio to both: over
    ``upper`` a certified lower bound of its ratio to the exact front, over ``lower`` an upper one."""
    from airsurv_opt.solve.coverage_milp import hypervolume

    sets = [np.asarray(s, dtype=float).reshape(-1, 3) for s in (lower, upper, *fronts.values()) if len(s)]
    if not sets:
        return {}
    ref = np.vstack(sets).min(axis=0) - 1.0
    hv_lo, hv_up = hypervolume(lower, ref), hypervolume(upper, ref)
    out = {"hv_ref": ref.tolist(), "hv_lower": hv_lo, "hv_upper": hv_up}
    for name, pts in fronts.items():
        hv = hypervolume(pts, ref) if len(pts) else 0.0
        out[f"hv_{name}"] = hv
        out[f"hv_ratio_{name}_certified"] = hv / hv_up if hv_up > 0 else None
        out[f"hv_ratio_{name}_known"] = hv / hv_lo if hv_lo > 0 else None
    return out
