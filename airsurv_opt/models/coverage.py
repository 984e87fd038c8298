"""The exact multi-visit routing MILP of multi-period coverage planning (thesis §2.4.2).

Visit-indexed formulation (2.1)-(2.25) as a Pyomo model, one ``add_*`` function per
constraint family, with the objectives in MILP form:

* f2 (2.11) is linear: the number of active visit nodes (= arcs into POI visits).
* f1 (2.9) is linearised with window-membership binaries ``q`` (visit in window tau,
  (2.7)), coverage indicators ``y(i, tau)`` (2.8) and a max-min variable ``f1``.
* f3 (2.34) is linearised with, per POI, a chronological chain over its potential
  visits (successor binaries ``s``, first-visit binaries ``fst``) and per visit a
  violation variable ``g >= rvt - Tr`` (2.6); a POI never visited costs Tm - Tr, as in
  the evaluator (:mod:`airsurv_opt.evaluation.coverage`). ``revisit="hard"`` imposes
  (2.20) instead (all violations zero, every POI visited).

Bounded index sets (recorded in ``m.meta["bounds"]``, :class:`Bounds`): per aircraft at most
``flights`` flights W_a; per flight and POI i at most ``kappa_i`` visit indices F_iaw.
:func:`sufficient_bounds` derives caps from the data that no feasible plan can exceed (so the
MILP with them is exactly the thesis's problem and its bound holds for it: ``Bounds.scope ==
"full"``); smaller caps (``kappa``, ``flights``, or ``kappa="auto"`` on a large instance) give a
restricted model, named by ``Bounds.scope``.

Modelling choices made here (the thesis leaves them open):

* A flight w is optional (binary ``z[a, w]``, flights used in order z_aw >= z_a(w+1)):
  N^W_a is "not known a priori" (§2.4.1). (2.13) reads sum = z_aw; an unused flight
  has no arcs.
* (2.14): arcs from/to a base other than b_a are not created (fixed at zero).
* (2.24) is imposed as an equality (two big-M inequalities): no loitering at a POI,
  which is what (2.3) and the evaluator's time table compute.
* (2.21): n_aw in the big-M of MTZ is replaced by its constant upper bound N_aw (the
  product n_aw * x would be bilinear); (2.5b) u <= n_aw + 1 is kept (linear).
* Symmetry breaking (``symmetry=True``): visit indices of a POI in a flight are used
  in order and chronologically (v_i(k+1) <= v_ik, u_ik < u_i(k+1)); identical aircraft
  (same type and base) take off for the first time in index order. Neither removes an
  optimum: every plan can be relabelled to satisfy them (tests check it).

Node encoding inside a flight: POI visit ``(i, k)`` (i a POI index, k = 1..kappa_i),
the base as ``(-1, 1)`` (take-off, u = 1 (2.5a)) and ``(-1, 2)`` (landing).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pyomo.environ as pyo

from airsurv_opt import params
from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.coverage import TOL as EVAL_TOL
from airsurv_opt.evaluation.coverage import MissionPlan
from airsurv_opt.instances.coverage import CoverageInstance, max_wait_slots

OBJECTIVES = ("ws", "f1", "f2", "f3")
BASE = -1
TAKEOFF, LANDING = (BASE, 1), (BASE, 2)
TIME_EPS = 1e-9


class DecodeError(ValueError):
    """MILP arcs do not form one base-to-base path per used flight (subtour or broken path)."""


#: slack (hours) on T^f and Tm in the derived caps, the reach of a POI and the arc filter: the evaluator's
#: tolerance, so that no plan the evaluator accepts is cut off (and none it rejects is let in)
CAP_TOL = EVAL_TOL
#: ``kappa="auto"``: the derived caps when the model has at most this many arcs (:func:`model_size`), else
#: visit indices capped at AUTO_KAPPA (then the bound holds for that restricted model only)
AUTO_MAX_ARCS = 30_000
AUTO_KAPPA = 2
KAPPA_RULES = ("auto", "full")


def check_kappa(kappa: int | str | None) -> int | str | None:
    """``kappa``: an integer >= 1 (cap), ``"full"`` or None (the derived caps) or ``"auto"``."""
    if isinstance(kappa, str) and kappa not in KAPPA_RULES:
        raise ParameterError(f"kappa: must be an integer >= 1, 'auto' or 'full', got {kappa!r}")
    if kappa is None or isinstance(kappa, str):
        return kappa
    return params.integer(kappa, "kappa", minimum=1)


@dataclass
class Bounds:
    """Index-set caps of the model: flights per aircraft |W_a|, visit indices |F_iaw| per (aircraft, POI)
    and visits per flight N_aw (the MTZ constant of (2.21)); ``sufficient_*`` the caps of
    :func:`sufficient_bounds` that hold every feasible plan (None: no finite cap does, degenerate data).
    ``rule`` says how the caps were chosen (``full`` | ``auto`` | ``kappa=K`` / ``flights=W``);
    ``held`` that they were widened to hold a given plan (a MIP start)."""

    flights: list[int]
    kappa: list[list[int]]
    visits_per_flight: list[int]
    sufficient_flights: list[int | None] = field(default_factory=list)
    sufficient_kappa: list[list[int | None]] = field(default_factory=list)
    rule: str = "full"
    held: bool = False

    @property
    def flights_exact(self) -> bool:
        return all(s is not None and f >= s for f, s in zip(self.flights, self.sufficient_flights))

    @property
    def kappa_exact(self) -> bool:
        return all(s is not None and k >= s
                   for ka, sa in zip(self.kappa, self.sufficient_kappa) for k, s in zip(ka, sa))

    @property
    def exact(self) -> bool:
        """True when no feasible plan is cut off by the caps (the model is (2.1)-(2.25) as stated)."""
        return self.flights_exact and self.kappa_exact

    @property
    def scope(self) -> str:
        """``"full"`` when :attr:`exact`, else the name of the restriction."""
        if self.exact:
            return "full"
        names = [n for n, ok in (("kappa", self.kappa_exact), ("flights", self.flights_exact)) if not ok]
        return "/".join(names) + "-restricted model"

    def to_dict(self) -> dict:
        finite = [s for row in self.sufficient_kappa for s in row if s is not None]
        return {"flights_per_aircraft": self.flights, "kappa_max": max((max(k) for k in self.kappa if k), default=0),
                "kappa": self.kappa, "visits_per_flight": self.visits_per_flight,
                "sufficient_flights": self.sufficient_flights,
                "sufficient_kappa_max": max(finite, default=0),
                "sufficient_kappa": self.sufficient_kappa,
                "finite_caps": all(s is not None for s in self.sufficient_flights)
                and all(s is not None for row in self.sufficient_kappa for s in row),
                "bounds_exact": self.exact, "scope": self.scope, "rule": self.rule, "held_plan": self.held}


def _reach(inst: CoverageInstance) -> np.ndarray:
    """(|A|, |S|): 2 C_bia <= T^f_a (+ CAP_TOL): POI i can be in a flight of aircraft a at all (2.16)."""
    d = inst.dist[inst.ac_base_node][:, : inst.n_pois]
    return 2 * d / inst.ac_speed[:, None] <= inst.ac_max_flight[:, None] + CAP_TOL


def _shortest_flight(inst: CoverageInstance, a: int) -> float:
    """r_a / v_a: the shortest leg between b_a and a POI aircraft a can reach (h); inf if none."""
    reach = _reach(inst)[a]
    if not reach.any():
        return math.inf
    return float(inst.dist[int(inst.ac_base_node[a]), : inst.n_pois][reach].min() / inst.ac_speed[a])


def _floor(x: float) -> int:
    """floor(x), generous by 1e-6 (the evaluator's tolerances add up over the legs and flights of a plan)."""
    return int(math.floor(x + 1e-6))


def sufficient_bounds(inst: CoverageInstance) -> Bounds:
    """Caps that no feasible plan exceeds, derived from the data (so the model with them is exactly
    (2.1)-(2.25) and its bound holds for the problem as stated). Facts used: d is a shortest-path
    metric (symmetric, triangle inequality); a visit takes no time (2.3), so only legs cost time; a
    flight visits >= 1 POI (2.13), never the same POI twice in a row (2.1: i != j), and lasts at most
    T^f_a (2.16), i.e. flies at most L_a = T^f_a v_a (+ CAP_TOL, the evaluator's tolerance).
    With r_a = min_i d(b_a, i) over the POIs within reach (2 d(b_a, i) <= L_a), d_min = min_{i != j} d_ij
    and d_i = min_{j != i} d_ij:

    * visits per flight N_a (the n_aw of (2.4)): the first and the last leg are >= r_a, each of the
      n - 1 legs between POIs >= d_min (2.1), so 2 r_a + (n - 1) d_min <= L_a (2.16):
      N_a = 1 + floor((L_a - 2 r_a) / d_min);
    * visit indices |F_iaw| of POI i per flight: between two visits of i the aircraft flies to another
      POI and back (2.1), >= 2 d_i; the first visit is >= d(b, i) after take-off, the last >= d(i, b)
      before landing (triangle inequality), so d(b, i) + 2 (k - 1) d_i + d(i, b) <= L_a (2.16):
      k <= 1 + floor((L_a - 2 d(b, i)) / (2 d_i)); k = 0 when i is out of reach; and k <= ceil(N_a / 2)
      (i never twice in a row among at most N_a visits); then also N_a <= sum_i k_ai;
    * flights per aircraft |W_a|: each flight lasts >= 2 r_a / v_a ((2.13), (2.16)), successive flights
      are >= T^dmin_a apart (2.17), the first takes off at >= 0 (2.23), the last lands by Tm (2.19):
      W (2 r_a / v_a) + (W - 1) T^dmin_a <= Tm, W <= (Tm + T^dmin_a) / (2 r_a / v_a + T^dmin_a).

    Degenerate data (two POIs at one point, d = 0; a POI at the base with T^dmin = 0) admit plans with
    any number of visits or flights (f2 (2.11) is unbounded): the entry is None (no finite cap holds every
    plan) and the model uses a fallback (chosen here): AUTO_KAPPA visit indices, the flights that fit at
    full length (ceil(Tm / (T^f + T^dmin))), and N_a = sum_i k_ai."""
    S, D = inst.n_pois, inst.dist
    DP = D[:S, :S] + np.diag(np.full(S, np.inf))
    d_near = DP.min(axis=1) if S > 1 else np.full(S, np.inf)
    reach = _reach(inst)
    flights, kappa, npf, s_flights, s_kappa = [], [], [], [], []
    for a in range(inst.n_aircraft):
        b, v = int(inst.ac_base_node[a]), float(inst.ac_speed[a])
        L = (float(inst.ac_max_flight[a]) + CAP_TOL) * v
        r = _shortest_flight(inst, a) * v
        d_min = float(d_near[reach[a]].min()) if reach[a].any() else math.inf
        if not reach[a].any():
            n_cap = 0
        elif math.isinf(d_min):  # one POI in reach: one visit per flight (2.1)
            n_cap = 1
        elif d_min > 0:
            n_cap = 1 + _floor((L - 2 * r) / d_min)
        else:
            n_cap = None
        ka, ska = [], []
        for i in range(S):
            if not reach[a, i]:
                k = 0
            elif math.isinf(d_near[i]):
                k = 1
            elif d_near[i] > 0:
                k = 1 + _floor((L - 2 * D[b, i]) / (2 * d_near[i]))
            else:
                k = None
            if k is not None and n_cap is not None:
                k = min(k, (n_cap + 1) // 2)
            ska.append(k)
            ka.append(AUTO_KAPPA if k is None else k)
        if n_cap is not None:
            n_cap = min(n_cap, sum(ka))
        npf.append(sum(ka) if n_cap is None else n_cap)
        kappa.append(ka)
        s_kappa.append(ska)
        fmin, dmin, Tm = 2 * r / v, float(inst.ac_dmin[a]), float(inst.horizon_h)
        if not reach[a].any():
            w = 0
        elif fmin + dmin > 0:
            w = _floor((Tm + CAP_TOL + dmin) / (fmin + dmin))
        else:
            w = None
        s_flights.append(w)
        flights.append(w if w is not None else
                       max(1, math.ceil(Tm / (float(inst.ac_max_flight[a]) + dmin))))
    return Bounds(flights, kappa, npf, s_flights, s_kappa, "full")


def plan_needs(inst: CoverageInstance, plan: MissionPlan) -> tuple[list[int], list[list[int]], list[int]]:
    """The index sets ``plan`` uses: per aircraft its non-empty flights, per (aircraft, POI) the most
    visits of the POI in one flight, per aircraft the most visits in one flight."""
    S = inst.n_pois
    flights, kappa, npf = [], [], []
    for a in range(inst.n_aircraft):
        paths = [p for p in plan.paths[a] if p]
        flights.append(len(paths))
        kappa.append([max((p.count(i) for p in paths), default=0) for i in range(S)])
        npf.append(max((len(p) for p in paths), default=0))
    return flights, kappa, npf


def model_size(bnd: Bounds) -> int:
    """An upper estimate of the arcs of the model with caps ``bnd``: per flight, with V visit nodes,
    V (V - 1) arcs between visits and 2 V to and from the base (2.1)."""
    return sum(f * (sum(k) ** 2 + sum(k)) for f, k in zip(bnd.flights, bnd.kappa))


def model_bounds(inst: CoverageInstance, kappa: int | str | None = "auto", flights: int | None = None,
                 hold: MissionPlan | None = None) -> Bounds:
    """The model's caps: the derived ones (:func:`sufficient_bounds`; ``kappa`` None or ``"full"``),
    capped at ``kappa`` visit indices per POI and flight (an integer) and ``flights`` flights per aircraft
    when given; ``kappa="auto"``: the derived caps when the model stays within AUTO_MAX_ARCS arcs
    (:func:`model_size`), else capped at AUTO_KAPPA. ``hold``: a plan the caps are widened to hold (for
    each group of interchangeable aircraft alike, so that symmetry breaking stays valid)."""
    kappa = check_kappa(kappa)
    if flights is not None:
        params.integer(flights, "flights", minimum=1)
    suff = sufficient_bounds(inst)
    fl = [min(f, flights) if flights is not None else f for f in suff.flights]
    rules = [] if flights is None else [f"flights={flights}"]
    cap = kappa if isinstance(kappa, int) else None
    if kappa == "auto":
        full = Bounds(fl, suff.kappa, suff.visits_per_flight)
        cap = None if model_size(full) <= AUTO_MAX_ARCS else AUTO_KAPPA
        rules.insert(0, "auto" if cap is None else f"auto: kappa={AUTO_KAPPA} (model > {AUTO_MAX_ARCS} arcs)")
    elif cap is not None:
        rules.insert(0, f"kappa={cap}")
    ka = [[min(k, cap) if cap is not None else k for k in row] for row in suff.kappa]
    npf = [min(n, sum(row)) for n, row in zip(suff.visits_per_flight, ka)]  # N_aw <= visit nodes of a flight
    held = False
    if hold is not None:
        need_f, need_k, need_n = plan_needs(inst, hold)
        for group in interchangeable_groups(inst):
            gf = max(need_f[a] for a in group)
            gk = [max(need_k[a][i] for a in group) for i in range(inst.n_pois)]
            gn = max(need_n[a] for a in group)
            for a in group:
                held |= gf > fl[a] or gn > npf[a] or any(g > k for g, k in zip(gk, ka[a]))
                fl[a] = max(fl[a], gf)
                ka[a] = [max(k, g) for k, g in zip(ka[a], gk)]
                npf[a] = max(npf[a], gn)
    return Bounds(fl, ka, npf, suff.sufficient_flights, suff.sufficient_kappa, ", ".join(rules) or "full", held)


def _C(inst, a, i, j):
    """Travel time C_ija (Table 2.1); i, j node indices (POI index or base node)."""
    return float(inst.dist[i, j] / inst.ac_speed[a])


def arc_time(inst: CoverageInstance, e: tuple[int, int, int, int, int, int]) -> float:
    """C_ija of arc e = (a, w, i, k, j, mu) (base written as -1)."""
    b = int(inst.ac_base_node[e[0]])
    return _C(inst, e[0], b if e[2] == BASE else e[2], b if e[4] == BASE else e[4])


def interchangeable_groups(inst: CoverageInstance) -> list[list[int]]:
    """Aircraft indices grouped by (type, base): within a group, plans can be swapped."""
    groups = defaultdict(list)
    for a, ac in enumerate(inst.aircraft):
        groups[(ac.type, ac.base)].append(a)
    return list(groups.values())


def identical_aircraft(inst: CoverageInstance) -> list[tuple[int, int]]:
    """Pairs (a, a') of consecutive interchangeable aircraft (same type and base)."""
    return [(g[k], g[k + 1]) for g in interchangeable_groups(inst) for k in range(len(g) - 1)]


# ------------------------------------------------------------------------------ build


def build_coverage_model(inst: CoverageInstance, *, kappa: int | str | None = "auto", flights: int | None = None,
                         objective: str = "ws", weights: Sequence[float] | None = None, revisit: str = "soft",
                         symmetry: bool = True, eps: dict | None = None, need: tuple[str, ...] = (),
                         f1_form: str = "bigm", ea_schedule_space: bool = False,
                         first_wait: str = "downtime", deadline: float | None = None,
                         on_phase: Callable[[str], None] | None = None,
                         hold: MissionPlan | None = None) -> pyo.ConcreteModel:
    """The visit-indexed MILP (2.1)-(2.25) with objective ``objective`` (ws (2.36) | f1 |
    f2 | f3, maximised) and optional epsilon constraints ``eps = {"f1": lo, "f2": lo,
    "f3": lo}`` (f_k >= lo). ``need`` forces building f1/f3 machinery (for reporting).
    ``ea_schedule_space=True`` restricts the schedule to the chromosome's (Fig. 2.4,
    §2.5.3): see :func:`add_ea_schedule_space` (a diagnostic model); ``first_wait`` the
    chromosome's bound of the first wait (``instances.coverage.max_wait_slots``).
    Metadata for decoding and reporting in ``m.meta``.

    Index-set caps (:func:`model_bounds`): ``kappa`` "auto" (the derived caps of :func:`sufficient_bounds`
    when the model stays small, else AUTO_KAPPA visit indices), "full"/None (always the derived caps) or
    an integer; ``flights`` a cap on flights per aircraft; ``hold`` a plan the caps are widened to hold
    (a MIP start in its :func:`~airsurv_opt.solve.coverage_milp.canonical_plan` labelling).

    ``deadline`` (a ``time.perf_counter()`` instant): checked between the constraint families and
    every few hundred rows inside each, :class:`BuildDeadline` when it has passed (the model of a
    thesis scenario takes tens of seconds to build); ``on_phase(text)`` is told each family as it starts."""
    max_wait_slots(inst, 0, True, first_wait)  # validates first_wait
    params.choice(objective, "objective", OBJECTIVES)
    params.choice(revisit, "revisit", ("soft", "hard"))
    eps = dict(eps or {})
    w = tuple(float(x) for x in (weights if weights is not None else inst.weights))
    bnd = model_bounds(inst, kappa, flights, hold)
    uses = set(need) | set(eps)
    if objective == "ws":
        uses |= {k for k, wk in zip(("f1", "f2", "f3"), w) if wk > 0}
    else:
        uses.add(objective)
    if revisit == "hard":
        uses.add("f3")

    with _quiet_deadline():
        return _build(inst, objective, w, revisit, symmetry, eps, bnd, uses, f1_form, ea_schedule_space, first_wait,
                      deadline, on_phase)


def _build(inst, objective, w, revisit, symmetry, eps, bnd, uses, f1_form, ea_schedule_space, first_wait,
           deadline, on_phase) -> pyo.ConcreteModel:
    S, Tm = inst.n_pois, float(inst.horizon_h)
    m = pyo.ConcreteModel(name=f"coverage_milp[{inst.name}]")
    m.meta = {"objective": objective, "weights": w, "revisit": revisit, "symmetry": symmetry, "eps": eps,
              "bounds": bnd, "uses": sorted(uses), "f1_form": f1_form, "ea_schedule_space": ea_schedule_space,
              "first_wait": first_wait if ea_schedule_space else None, "deadline": deadline, "on_phase": on_phase}
    _phase(m, "index sets and arcs")
    AW = [(a, wf) for a in range(inst.n_aircraft) for wf in range(bnd.flights[a])]
    VIS = [(a, wf, i, k) for (a, wf) in AW for i in range(S) for k in range(1, bnd.kappa[a][i] + 1)]
    m.AW = pyo.Set(initialize=AW, dimen=2, ordered=True)
    m.VIS = pyo.Set(initialize=VIS, dimen=4, ordered=True)
    vis_of = defaultdict(list)
    for (a, wf, i, k) in VIS:
        vis_of[a, wf].append((i, k))
    m.vis_of = vis_of
    # ---- arcs (2.1): take-off -> visit, visit -> visit (i != j), visit -> landing
    arcs = []
    for (a, wf) in AW:
        _check(m)
        b, tf = int(inst.ac_base_node[a]), float(inst.ac_max_flight[a])
        for (i, k) in vis_of[a, wf]:
            arcs.append((a, wf, BASE, 1, i, k))
            arcs.append((a, wf, i, k, BASE, 2))
            for (j, mu) in vis_of[a, wf]:
                # the legs b -> i -> j -> b are a lower bound on any flight using i -> j (triangle inequality)
                if i != j and _C(inst, a, b, i) + _C(inst, a, i, j) + _C(inst, a, j, b) <= tf + CAP_TOL:
                    arcs.append((a, wf, i, k, j, mu))
    m.ARC = pyo.Set(initialize=arcs, dimen=6, ordered=True)
    m.out_arcs, m.in_arcs = defaultdict(list), defaultdict(list)
    for arc in arcs:
        a, wf, i, k, j, mu = arc
        m.out_arcs[a, wf, i, k].append(arc)
        m.in_arcs[a, wf, j, mu].append(arc)

    _phase(m, "variables")
    m.x = pyo.Var(m.ARC, domain=pyo.Binary)  # (2.1), (2.23)
    m.z = pyo.Var(m.AW, domain=pyo.Binary)  # flight w of aircraft a is flown (chosen here)
    m.v = pyo.Var(m.VIS, domain=pyo.Binary)  # visit (i, k) is on sp_aw
    m.T0 = pyo.Var(m.AW, bounds=(0, Tm))  # take-off t_b1aw (2.23), < Tm
    m.t = pyo.Var(m.VIS, bounds=(0, Tm))  # visit time t_ikaw (2.3)
    m.u = pyo.Var(m.VIS, bounds=(2, max(bnd.visits_per_flight) + 1))  # MTZ positions (2.5b)
    # (2.4) n_aw: visits (with repeat) in sp_aw; flight time (left side of (2.16))
    m.n = pyo.Expression(m.AW, rule=_guarded(m, lambda m, a, wf: sum(m.v[a, wf, i, k] for (i, k) in vis_of[a, wf])))
    arcs_of = defaultdict(list)
    for e in arcs:
        arcs_of[e[0], e[1]].append(e)
    m.dur = pyo.Expression(m.AW, rule=_guarded(m, lambda m, a, wf: sum(arc_time(inst, e) * m.x[e] for e in arcs_of[a, wf])))

    families = [("(2.13)-(2.14) bases", add_base_constraints), ("(2.15) connectivity", add_connectivity_constraints),
                ("(2.16) flight time", add_flight_time_constraints), ("(2.17)-(2.18) downtimes", add_downtime_constraints),
                ("(2.19) mission time", add_horizon_constraints), ("(2.24) visit timing", add_visit_timing_constraints),
                ("(2.21) MTZ", add_mtz_constraints), ("time bounds", add_time_bounds)]
    if symmetry:
        families.append(("symmetry breaking", add_symmetry_breaking))
    if ea_schedule_space:
        families.append(("EA schedule space", functools.partial(add_ea_schedule_space, first_wait=first_wait)))
    if "f1" in uses:
        families.append(("f1 (2.7)-(2.9)", add_f1_linearisation))
    if "f3" in uses:
        families.append(("f3 (2.6), (2.34)", functools.partial(add_f3_linearisation, hard=revisit == "hard")))
    for label, add in families:
        _phase(m, label)
        add(m, inst)
    # ---- objectives
    _phase(m, "objective")
    m.f2 = pyo.Expression(expr=sum(m.v[p] for p in m.VIS))  # (2.11)
    fx = {"f1": getattr(m, "f1", None), "f2": m.f2, "f3": getattr(m, "f3", None)}
    if objective == "ws":  # (2.36) with the evaluator's normalisation (evaluation.coverage.weighted_sum)
        expr = 0
        if w[0] > 0:
            expr = expr + w[0] * m.f1 / S
        if w[1] > 0:
            expr = expr + w[1] * m.f2 / inst.f2_norm
        if w[2] > 0:
            expr = expr + w[2] * m.f3 / (S * inst.revisit_h)
        m.obj = pyo.Objective(expr=expr, sense=pyo.maximize)
    else:
        m.obj = pyo.Objective(expr=fx[objective], sense=pyo.maximize)
    m.eps_con = pyo.ConstraintList()  # epsilon-constraint method: f_k >= eps_k
    for key, lo in eps.items():
        m.eps_con.add(fx[key] >= float(lo))
    _check(m)
    m.meta.pop("deadline")
    m.meta.pop("on_phase")
    m.meta["phase"] = "built"
    return m


class _DropDeadlineRecords(logging.Filter):
    """Pyomo logs a rule's exception as an ERROR before re-raising it; the build deadline is no error."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "BuildDeadline" not in record.getMessage()


@contextlib.contextmanager
def _quiet_deadline():
    log, drop = logging.getLogger("pyomo.core"), _DropDeadlineRecords()
    log.addFilter(drop)
    try:
        yield
    finally:
        log.removeFilter(drop)


class BuildDeadline(Exception):  # noqa: N818  (not an error: the caller's time limit)
    """The deadline passed while the model was being built: ``phase`` names the part under way,
    ``bounds`` the model's index-set bounds (known before any constraint)."""

    def __init__(self, phase: str, bounds: Bounds) -> None:
        super().__init__(f"the time limit struck while building the model ({phase})")
        self.phase = phase
        self.bounds = bounds


def _check(m: pyo.ConcreteModel) -> None:
    meta = getattr(m, "meta", None) or {}
    deadline = meta.get("deadline")
    if deadline is not None and time.perf_counter() > deadline:
        raise BuildDeadline(meta.get("phase", "?"), meta["bounds"])


def _phase(m: pyo.ConcreteModel, label: str) -> None:
    """Start building ``label``: tell ``on_phase`` and stop if the deadline has passed."""
    m.meta["phase"] = label
    if m.meta.get("on_phase") is not None:
        m.meta["on_phase"](f"building the model: {label}")
    _check(m)


def _guarded(m: pyo.ConcreteModel, rule: Callable) -> Callable:
    """``rule`` checking the build deadline every 512 rows (as is, without a deadline)."""
    meta = getattr(m, "meta", None) or {}
    if meta.get("deadline") is None:
        return rule
    calls = 0

    def guarded(*args):
        nonlocal calls
        calls += 1
        if not calls & 511:
            _check(m)
        return rule(*args)

    return guarded


def _constraint(m: pyo.ConcreteModel, *index, rule: Callable, **kw) -> pyo.Constraint:
    """``pyo.Constraint(*index, rule=rule)`` whose construction stops at the build deadline."""
    return pyo.Constraint(*index, rule=_guarded(m, rule), **kw)


def add_ea_schedule_space(m: pyo.ConcreteModel, inst: CoverageInstance, first_wait: str = "downtime") -> None:
    """The chromosome's schedule (Fig. 2.4, §2.5.3): the first take-off is l_a1 T_h and each
    later one l_aw T_h after the minimum downtime (2.25), with integer wait slots
    0 <= l_aw <= l_max = (T^dmax - T^dmin)/T_h (l_a1 <= Tm/T_h with ``first_wait="horizon"``).
    The thesis's problem allows any 0 <= t_b1a1 < Tm and a continuous wait h_aw; the EA's space is this one."""
    Th, Tm = float(inst.slot_h), float(inst.horizon_h)
    m.l_slot = pyo.Var(m.AW, domain=pyo.NonNegativeIntegers,
                       bounds=lambda m, a, w: (0, max_wait_slots(inst, a, w == 0, first_wait)))

    def gap(m, a, w):  # the wait in excess of what (2.25) fixes: zero in the EA's space
        if w == 0:
            return m.T0[a, 0] - Th * m.l_slot[a, 0]
        return m.T0[a, w] - m.T0[a, w - 1] - m.dur[a, w - 1] - float(inst.ac_dmin[a]) - Th * m.l_slot[a, w]

    M = 2 * Tm + float(max(inst.ac_max_flight)) + float(max(inst.ac_dmin))
    m.c_ea_slots_lo = _constraint(m, m.AW, rule=lambda m, a, w: gap(m, a, w) >= -M * (1 - m.z[a, w]))
    m.c_ea_slots_hi = _constraint(m, m.AW, rule=lambda m, a, w: gap(m, a, w) <= M * (1 - m.z[a, w]))


def add_base_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.13): each flown flight leaves b_a once and returns to b_a once (= z_aw);
    (2.14): no arc leaves another base (such arcs are not in m.ARC)."""
    m.c_2_13_out = _constraint(m, m.AW, rule=lambda m, a, w: sum(m.x[e] for e in m.out_arcs[a, w, BASE, 1]) == m.z[a, w])
    m.c_2_13_in = _constraint(m, m.AW, rule=lambda m, a, w: sum(m.x[e] for e in m.in_arcs[a, w, BASE, 2]) == m.z[a, w])
    # flights are used in order: flight w+1 only after flight w (chosen here)
    pairs = [(a, w) for (a, w) in m.AW if (a, w + 1) in m.AW]
    m.c_flight_order = _constraint(m, pairs, rule=lambda m, a, w: m.z[a, w + 1] <= m.z[a, w])


def add_connectivity_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.15): flow conservation at every visit node (in = out = v_ikaw); a visit only in a flown flight."""
    m.c_2_15_in = _constraint(m, m.VIS, rule=lambda m, a, w, i, k: sum(m.x[e] for e in m.in_arcs[a, w, i, k]) == m.v[a, w, i, k])
    m.c_2_15_out = _constraint(m, m.VIS, rule=lambda m, a, w, i, k: sum(m.x[e] for e in m.out_arcs[a, w, i, k]) == m.v[a, w, i, k])
    m.c_visit_flown = _constraint(m, m.VIS, rule=lambda m, a, w, i, k: m.v[a, w, i, k] <= m.z[a, w])
    # valid bound on (2.4): n_aw <= N_aw (see sufficient_bounds)
    bnd = m.meta["bounds"]
    m.c_n_max = _constraint(m, m.AW, rule=lambda m, a, w: m.n[a, w] <= bnd.visits_per_flight[a] * m.z[a, w])


def add_flight_time_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.16): sum C_ija x_ikjmaw <= T^f_a."""
    m.c_2_16 = _constraint(m, m.AW, rule=lambda m, a, w: m.dur[a, w] <= float(inst.ac_max_flight[a]) * m.z[a, w])


def add_downtime_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.17)-(2.18): T^dmin <= t_b1a(w+1) - landing_aw <= T^dmax when flight w+1 is flown
    ((2.25): h_aw = that downtime - T^dmin in [0, T^dmax - T^dmin])."""
    Tm = float(inst.horizon_h)
    pairs = [(a, w) for (a, w) in m.AW if (a, w + 1) in m.AW]

    def lo(m, a, w):
        M = Tm + float(inst.ac_dmin[a]) + float(inst.ac_max_flight[a])
        return m.T0[a, w + 1] >= m.T0[a, w] + m.dur[a, w] + float(inst.ac_dmin[a]) - M * (1 - m.z[a, w + 1])

    def hi(m, a, w):
        return m.T0[a, w + 1] <= m.T0[a, w] + m.dur[a, w] + float(inst.ac_dmax[a]) + Tm * (1 - m.z[a, w + 1])

    m.c_2_17 = _constraint(m, pairs, rule=lo)
    m.c_2_18 = _constraint(m, pairs, rule=hi)


def add_horizon_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.19): landing t_b1aw + flight time <= Tm (for every flight; the last one binds)."""
    m.c_2_19 = _constraint(m, m.AW, rule=lambda m, a, w: m.T0[a, w] + m.dur[a, w] <= float(inst.horizon_h))


def add_visit_timing_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.24) as an equality, t_jmaw = t_ikaw + C_ija when x_ikjmaw = 1 (two big-M
    inequalities; M = Tm + C), from the take-off t_b1aw for the first visit (2.3)."""
    Tm = float(inst.horizon_h)
    rows = [e for e in m.ARC if e[4] != BASE]

    def start(m, e):
        return m.T0[e[0], e[1]] if e[2] == BASE else m.t[e[0], e[1], e[2], e[3]]

    C = functools.partial(arc_time, inst)

    m.c_2_24_lo = _constraint(m, rows, rule=lambda m, *e: m.t[e[0], e[1], e[4], e[5]] >= start(m, e) + C(e) - (Tm + C(e)) * (1 - m.x[e]))
    m.c_2_24_hi = _constraint(m, rows, rule=lambda m, *e: m.t[e[0], e[1], e[4], e[5]] <= start(m, e) + C(e) + Tm * (1 - m.x[e]))


def add_mtz_constraints(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.21): u_law - u_kaw + 1 <= N_aw (1 - x_lkaw) between POI visits; (2.5b) u <= n_aw + 1
    for an active visit ((2.5a) u_b1aw = 1 is the constant position of the take-off)."""
    bnd = m.meta["bounds"]
    rows = [e for e in m.ARC if e[2] != BASE and e[4] != BASE]
    m.c_2_21 = _constraint(m, rows, rule=lambda m, *e: m.u[e[0], e[1], e[2], e[3]] - m.u[e[0], e[1], e[4], e[5]] + 1
                              <= bnd.visits_per_flight[e[0]] * (1 - m.x[e]))
    m.c_2_5b = _constraint(m, m.VIS, rule=lambda m, a, w, i, k: m.u[a, w, i, k]
                              <= m.n[a, w] + 1 + bnd.visits_per_flight[a] * (1 - m.v[a, w, i, k]))


def add_time_bounds(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """Valid bounds implied by (2.3), (2.16)-(2.19): an active visit of POI i in flight w
    lies in [w (2 r/v + T^dmin) + C_bia, Tm - C_iba] (:func:`_time_window`); flight w takes
    off at >= w (2 r/v + T^dmin)."""
    Tm = float(inst.horizon_h)

    def lo(m, a, w, i, k):
        return m.t[a, w, i, k] >= _time_window(inst, a, w, i)[0] * m.v[a, w, i, k]

    def hi(m, a, w, i, k):
        h = _time_window(inst, a, w, i)[1]
        return m.t[a, w, i, k] <= h + (Tm - h) * (1 - m.v[a, w, i, k])

    def t0(m, a, w):
        r = _shortest_flight(inst, a)
        return m.T0[a, w] >= w * (2 * r + float(inst.ac_dmin[a])) * m.z[a, w]

    m.c_time_lo = _constraint(m, m.VIS, rule=lo)
    m.c_time_hi = _constraint(m, m.VIS, rule=hi)
    m.c_takeoff_lo = _constraint(m, m.AW, rule=t0)


def add_symmetry_breaking(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """Visit indices used in order and chronologically; identical aircraft ordered by first take-off."""
    bnd = m.meta["bounds"]
    rows = [(a, w, i, k) for (a, w, i, k) in m.VIS if (a, w, i, k + 1) in m.VIS]
    m.c_sym_kappa_use = _constraint(m, rows, rule=lambda m, a, w, i, k: m.v[a, w, i, k + 1] <= m.v[a, w, i, k])
    m.c_sym_kappa_order = _constraint(m, rows, rule=lambda m, a, w, i, k: m.u[a, w, i, k] + 1
                                         <= m.u[a, w, i, k + 1] + bnd.visits_per_flight[a] * (1 - m.v[a, w, i, k + 1]))
    pairs = [(a, b) for (a, b) in identical_aircraft(inst) if (a, 0) in m.AW and (b, 0) in m.AW]
    m.c_sym_aircraft = _constraint(m, pairs, rule=lambda m, a, b: m.T0[a, 0] <= m.T0[b, 0])


def _time_window(inst, a, w, i):
    """[earliest, latest] possible time of a visit of POI i in flight w of aircraft a."""
    b = int(inst.ac_base_node[a])
    r = _shortest_flight(inst, a)
    lo = w * (2 * r + float(inst.ac_dmin[a])) + _C(inst, a, b, i)
    hi = float(inst.horizon_h) - _C(inst, a, i, b)
    return lo, hi


def add_f1_linearisation(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.7)-(2.9), linearised by slots when Tc and Tm are multiples of delta
    (:func:`add_f1_slots`), else by window-membership big-M binaries (:func:`add_f1_bigm`)."""
    d, Tc, Tm = inst.window_step_h, inst.window_h, float(inst.horizon_h)
    r1, r2 = Tc / d, Tm / d
    if m.meta.get("f1_form", "bigm") == "slots" and abs(r1 - round(r1)) < 1e-9 and abs(r2 - round(r2)) < 1e-9:
        m.meta["f1_form"] = "slots"
        return add_f1_slots(m, inst)
    m.meta["f1_form"] = "bigm"
    return add_f1_bigm(m, inst)


def add_f1_slots(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.7)-(2.9) by time slots: an active visit lies either inside slot sigma =
    [sigma delta, (sigma+1) delta] (lam) or exactly at the point sigma delta (pi), one of
    them (sum = v). Slot sigma lies in window tau iff tau <= sigma <= tau + Tc/delta - 1,
    point sigma iff tau <= sigma <= tau + Tc/delta (closed windows, as the evaluator).
    y(i, tau) <= sum of those; f1 <= sum_i y(i, tau) (max-min). Choosing a slot for a
    boundary time only undercounts, so the maximum is exact; the LP is much tighter than
    window big-Ms (each visit feeds at most Tc/delta + 1 windows)."""
    d, Tc, NT, Tm = inst.window_step_h, inst.window_h, inst.n_windows, float(inst.horizon_h)
    L, NS = int(round(Tc / d)), int(round(Tm / d))
    lam_rows, pi_rows = [], []
    for (a, w, i, k) in m.VIS:
        _check(m)
        lo, hi = _time_window(inst, a, w, i)
        for sg in range(NS):
            if (sg + 1) * d >= lo - TIME_EPS and sg * d <= hi + TIME_EPS:
                lam_rows.append((a, w, i, k, sg))
        for sg in range(NS + 1):
            if lo - TIME_EPS <= sg * d <= hi + TIME_EPS:
                pi_rows.append((a, w, i, k, sg))
    m.LAM = pyo.Set(initialize=lam_rows, dimen=5, ordered=True)
    m.PI = pyo.Set(initialize=pi_rows, dimen=5, ordered=True)
    m.lam = pyo.Var(m.LAM, domain=pyo.Binary)
    m.pi = pyo.Var(m.PI, domain=pyo.Binary)
    m.y = pyo.Var(range(inst.n_pois), range(NT), bounds=(0, 1))  # (2.8)
    m.f1 = pyo.Var(bounds=(0, inst.n_pois))  # (2.9) max-min variable
    of_vis = defaultdict(lambda: ([], []))
    cover = defaultdict(list)
    for r in lam_rows:
        of_vis[r[:4]][0].append(r)
        for tau in range(max(0, r[4] - L + 1), min(NT - 1, r[4]) + 1):
            cover[r[2], tau].append(m.lam[r])
    for r in pi_rows:
        of_vis[r[:4]][1].append(r)
        for tau in range(max(0, r[4] - L), min(NT - 1, r[4]) + 1):
            cover[r[2], tau].append(m.pi[r])
    m.c_slot_one = _constraint(m, m.VIS, rule=lambda m, *p: sum(m.lam[r] for r in of_vis[p][0])
                                  + sum(m.pi[r] for r in of_vis[p][1]) == m.v[p])
    m.c_2_7_lo = _constraint(m, m.VIS, rule=lambda m, *p: m.t[p] >= sum(r[4] * d * m.lam[r] for r in of_vis[p][0])
                                + sum(r[4] * d * m.pi[r] for r in of_vis[p][1]))
    m.c_2_7_hi = _constraint(m, m.VIS, rule=lambda m, *p: m.t[p] <= sum((r[4] + 1) * d * m.lam[r] for r in of_vis[p][0])
                                + sum(r[4] * d * m.pi[r] for r in of_vis[p][1]))
    m.c_2_8 = _constraint(m, range(inst.n_pois), range(NT), rule=lambda m, i, tau: m.y[i, tau] <= sum(cover[i, tau]))
    m.c_2_9 = _constraint(m, range(NT), rule=lambda m, tau: m.f1 <= sum(m.y[i, tau] for i in range(inst.n_pois)))


def add_f1_bigm(m: pyo.ConcreteModel, inst: CoverageInstance) -> None:
    """(2.7)-(2.9): q_ikaw,tau = 1 only if visit (i,k) is active and its time lies in window
    tau = [tau delta, Tc + tau delta]; y(i, tau) <= sum q; f1 <= sum_i y(i, tau) for all tau."""
    d, Tc, NT, Tm = inst.window_step_h, inst.window_h, inst.n_windows, float(inst.horizon_h)
    rows = []
    for (a, w, i, k) in m.VIS:
        _check(m)
        lo, hi = _time_window(inst, a, w, i)
        for tau in range(NT):
            if tau * d <= hi + TIME_EPS and tau * d + Tc >= lo - TIME_EPS:
                rows.append((a, w, i, k, tau))
    m.Q = pyo.Set(initialize=rows, dimen=5, ordered=True)
    m.q = pyo.Var(m.Q, domain=pyo.Binary)
    m.y = pyo.Var(range(inst.n_pois), range(NT), bounds=(0, 1))  # (2.8)
    m.f1 = pyo.Var(bounds=(0, inst.n_pois))  # (2.9) max-min variable
    by_y = defaultdict(list)
    for r in rows:
        by_y[r[2], r[4]].append(r)
    m.c_q_active = _constraint(m, m.Q, rule=lambda m, a, w, i, k, tau: m.q[a, w, i, k, tau] <= m.v[a, w, i, k])
    m.c_2_7_lo = _constraint(m, m.Q, rule=lambda m, a, w, i, k, tau: m.t[a, w, i, k] >= tau * d * m.q[a, w, i, k, tau])
    m.c_2_7_hi = _constraint(m, m.Q, rule=lambda m, a, w, i, k, tau: m.t[a, w, i, k]
                                <= tau * d + Tc + max(Tm - tau * d - Tc, 0.0) * (1 - m.q[a, w, i, k, tau]))
    m.c_2_8 = _constraint(m, range(inst.n_pois), range(NT), rule=lambda m, i, tau: m.y[i, tau] <= sum(m.q[r] for r in by_y[i, tau]))
    m.c_2_9 = _constraint(m, range(NT), rule=lambda m, tau: m.f1 <= sum(m.y[i, tau] for i in range(inst.n_pois)))
    # valid cuts: windows tau0, tau0 + L + 1, tau0 + 2 (L + 1), ... (L = ceil(Tc / delta)) are
    # pairwise disjoint, so a visit lies in at most one of them
    L = int(math.ceil(Tc / d - 1e-9))
    q_of = defaultdict(dict)
    for r in rows:
        q_of[r[:4]][r[4]] = m.q[r]
    cuts = [(p, t0) for p in q_of for t0 in range(min(L + 1, NT))
            if sum(1 for tau in range(t0, NT, L + 1) if tau in q_of[p]) > 1]
    m.c_window_disjoint = _constraint(m, range(len(cuts)), rule=lambda m, c: sum(
        q_of[cuts[c][0]][tau] for tau in range(cuts[c][1], NT, L + 1) if tau in q_of[cuts[c][0]]) <= m.v[cuts[c][0]])


def _precedes(p, q, symmetry: bool) -> bool:
    """Can potential visit p = (a, w, k) of a POI come chronologically before q?"""
    if p == q:
        return False
    if p[0] != q[0]:
        return True
    if p[1] != q[1]:
        return p[1] < q[1]  # flights of one aircraft are sequential (2.17)
    return p[2] < q[2] if symmetry else True


def add_f3_linearisation(m: pyo.ConcreteModel, inst: CoverageInstance, hard: bool = False) -> None:
    """(2.6), (2.34): per POI a chronological chain over its potential visits: fst_p (first
    visit), s_pq (q is the next visit after p, t_p <= t_q); violation g_q >= t_q - Tr (first,
    rvt(i,1)) or g_q >= t_q - t_p - Tr (rvt(i, eps)); unvisited POI: Tm - Tr (evaluator's rule).
    ``hard``: (2.20) rvt <= Tr for all visits and every POI visited (g = 0, vis = 1)."""
    Tm, Tr, S = float(inst.horizon_h), float(inst.revisit_h), inst.n_pois
    sym = m.meta["symmetry"]
    P = defaultdict(list)
    for (a, w, i, k) in m.VIS:
        P[i].append((a, w, k))
    pairs = []
    for i in range(S):
        _check(m)
        pairs += [(i, *p, *q) for p in P[i] for q in P[i] if _precedes(p, q, sym)]
    firsts = [(i, *p) for i in range(S) for p in P[i]]
    m.SP = pyo.Set(initialize=pairs, dimen=7, ordered=True)
    m.FP = pyo.Set(initialize=firsts, dimen=4, ordered=True)
    m.s = pyo.Var(m.SP, domain=pyo.Binary)
    m.fst = pyo.Var(m.FP, domain=pyo.Binary)
    m.vis = pyo.Var(range(S), domain=pyo.Binary)
    m.g = pyo.Var(m.FP, bounds=(0, max(Tm - Tr, 0.0)))
    pred, succ = defaultdict(list), defaultdict(list)
    for r in pairs:
        pred[r[0], r[4], r[5], r[6]].append(r)
        succ[r[0], r[1], r[2], r[3]].append(r)

    def V(i, a, w, k):
        return m.v[a, w, i, k]

    def T(i, a, w, k):
        return m.t[a, w, i, k]

    m.c_first_active = _constraint(m, m.FP, rule=lambda m, i, a, w, k: m.fst[i, a, w, k] <= V(i, a, w, k))
    m.c_first_one = _constraint(m, range(S), rule=lambda m, i: sum(m.fst[(i, *p)] for p in P[i]) == m.vis[i])
    m.c_visited = _constraint(m, m.FP, rule=lambda m, i, a, w, k: m.vis[i] >= V(i, a, w, k))
    m.c_chain_in = _constraint(m, m.FP, rule=lambda m, i, a, w, k: sum(m.s[r] for r in pred[i, a, w, k])
                                  + m.fst[i, a, w, k] == V(i, a, w, k))
    m.c_chain_out = _constraint(m, m.FP, rule=lambda m, i, a, w, k: sum(m.s[r] for r in succ[i, a, w, k]) <= V(i, a, w, k))
    m.c_chain_time = _constraint(m, m.SP, rule=lambda m, i, a, w, k, b, x, l: T(i, a, w, k) - T(i, b, x, l) <= Tm * (1 - m.s[i, a, w, k, b, x, l]))
    m.c_2_6_first = _constraint(m, m.FP, rule=lambda m, i, a, w, k: m.g[i, a, w, k] >= T(i, a, w, k) - Tr - Tm * (1 - m.fst[i, a, w, k]))
    m.c_2_6_next = _constraint(m, m.SP, rule=lambda m, i, a, w, k, b, x, l: m.g[i, b, x, l]
                                  >= T(i, b, x, l) - T(i, a, w, k) - Tr - Tm * (1 - m.s[i, a, w, k, b, x, l]))
    unvisited = S - sum(m.vis[i] for i in range(S))
    m.f3 = pyo.Expression(expr=-(sum(m.g[r] for r in m.FP) + max(Tm - Tr, 0.0) * unvisited))  # (2.34)
    if hard:  # (2.20)
        for r in m.FP:
            m.g[r].fix(0.0)
        for i in range(S):
            m.vis[i].fix(1)


# ----------------------------------------------------------------------------- decode


def decode_plan(m: pyo.ConcreteModel, inst: CoverageInstance) -> MissionPlan:
    """The MILP's incumbent as the evaluator's :class:`MissionPlan` (flown flights only)."""
    bnd = m.meta["bounds"]
    takeoff = [[] for _ in range(inst.n_aircraft)]
    paths = [[] for _ in range(inst.n_aircraft)]
    for a in range(inst.n_aircraft):
        for w in range(bnd.flights[a]):
            if pyo.value(m.z[a, w]) < 0.5:
                continue
            nxt = {}
            for e in m.out_arcs[a, w, BASE, 1]:
                if pyo.value(m.x[e]) > 0.5:
                    nxt.setdefault(TAKEOFF, []).append((e[4], e[5]))
            for (i, k) in m.vis_of[a, w]:
                for e in m.out_arcs[a, w, i, k]:
                    if pyo.value(m.x[e]) > 0.5:
                        nxt.setdefault((i, k), []).append((e[4], e[5]))
            active = {(i, k) for (i, k) in m.vis_of[a, w] if pyo.value(m.v[a, w, i, k]) > 0.5}
            node, path, seen = TAKEOFF, [], set()
            while True:
                succ = nxt.get(node, [])
                if len(succ) != 1:
                    raise DecodeError(f"aircraft {a} flight {w}: node {node} has {len(succ)} successors")
                node = succ[0]
                if node == LANDING:
                    break
                if node in seen:
                    raise DecodeError(f"aircraft {a} flight {w}: cycle at {node}")
                seen.add(node)
                path.append(int(node[0]))
            if seen != active:
                raise DecodeError(f"aircraft {a} flight {w}: subtour, visits {sorted(active - seen)} not on the path")
            takeoff[a].append(float(pyo.value(m.T0[a, w])))
            paths[a].append(path)
    return MissionPlan(takeoff, paths)


def milp_values(m: pyo.ConcreteModel) -> dict:
    """f1, f2, f3 and the objective as the MILP sees them (None when not modelled)."""
    out = {"objective": float(pyo.value(m.obj)), "f2": float(pyo.value(m.f2))}
    out["f1"] = float(pyo.value(m.f1)) if hasattr(m, "f1") else None
    out["f3"] = float(pyo.value(m.f3)) if hasattr(m, "f3") else None
    return out


def fix_plan(m: pyo.ConcreteModel, inst: CoverageInstance, plan: MissionPlan) -> None:
    """Fix the routing variables (x, z, v) of ``m`` to a given plan (visit index k = the
    k-th visit of the POI in the flight) and the take-off times; used to check that the
    MILP accepts or rejects a crafted plan. Raises KeyError if the plan needs an index
    the model does not have."""
    bnd = m.meta["bounds"]
    for v in m.component_data_objects(pyo.Var):
        v.unfix()
    for e in m.ARC:
        m.x[e].fix(0)
    for p in m.VIS:
        m.v[p].fix(0)
    for (a, w) in m.AW:
        m.z[a, w].fix(0)
    for a in range(inst.n_aircraft):
        if len(plan.paths[a]) > bnd.flights[a]:
            raise KeyError(f"aircraft {a}: {len(plan.paths[a])} flights > bound {bnd.flights[a]}")
        for w, (t0, path) in enumerate(zip(plan.takeoff[a], plan.paths[a])):
            m.z[a, w].fix(1)
            m.T0[a, w].fix(t0)
            cnt = defaultdict(int)
            node = TAKEOFF
            for i in path:
                cnt[i] += 1
                nxt = (i, cnt[i])
                m.x[(a, w) + node + nxt].fix(1)
                m.v[(a, w) + nxt].fix(1)
                node = nxt
            m.x[(a, w) + node + LANDING].fix(1)
