"""Chromosome of Fig. 2.4 and the initial population (§2.5.1, §2.5.3).

Per aircraft a, the chromosome holds its single-period paths sp_aw (POI index lists;
the base b_a at both ends is implied) and, before each flight, the number of wait
slots l_aw of length Th: the first take-off is at l_a1 Th and flight w+1 takes off
l_a(w+1) Th after the minimum downtime D (2.25). Flight durations are cached per
flight (``durs``) because the operators check (2.16) and (2.19) after every move.

Wait-slot bounds (``first_wait``): (2.25) bounds the wait after a downtime by
h_aw <= T^dmax - T^dmin, i.e. l_aw <= l_max = (T^dmax - T^dmin)/Th; §2.5.3 draws every
l_a, the first one included, from a normal truncated to 0..l_max ("downtime", the thesis's
EA, default).  The problem itself bounds the first take-off only by the horizon (2.19);
``first_wait="horizon"`` (an extension, not the thesis's EA) allows l_a1 up to Tm/Th with the
same spread l_max/m, so later first take-offs are reachable but rare.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.instances.coverage import CoverageInstance, max_wait_slots

TOL = 1e-7


@dataclass
class Plan:
    paths: list[list[list[int]]]
    slots: list[list[int]]
    durs: list[list[float]]
    crossed: bool = False  # set by the crossover: "if crossover does not happen, mutation is conducted"
    _key: int | None = None  # cached hash; operators work on copies, repair() resets it

    def copy(self) -> Plan:
        return Plan([[list(p) for p in pa] for pa in self.paths], [list(s) for s in self.slots],
                    [list(d) for d in self.durs])

    def key(self) -> int:
        if self._key is None:
            self._key = hash((tuple(tuple(s) for s in self.slots),
                              tuple(tuple(tuple(p) for p in pa) for pa in self.paths)))
        return self._key


@dataclass
class Context:
    """Per-run data the operators share: instance, path library, probabilities."""

    inst: CoverageInstance
    library: list[list[list[int]]]
    m: float = 1.5  # truncated-normal spread factor (§2.6.2)
    p_cs: float = 0.5  # per-path crossover probability p_c^s
    p_c: float = 0.7  # crossover probability (else mutation)
    p_rm: float = 0.2
    p_in: float = 0.4
    p_rs: float = 0.4
    wait: bool = True  # False: no additional wait slots (Method-3)
    mutate: bool = True  # False: no custom mutation (Method-1)
    fill_tail: bool = True  # repair: add library flights while the remaining time allows
    first_wait: str = "downtime"  # bound of the wait before the first flight (module docstring)
    lib_durs: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self):
        self.D = np.asarray(self.inst.dist)
        self.Dl = self.D.tolist()
        self.base = [int(b) for b in self.inst.ac_base_node]
        self.speed = [float(v) for v in self.inst.ac_speed]
        self.tf = [float(x) for x in self.inst.ac_max_flight]
        self.dmin = [float(x) for x in self.inst.ac_dmin]
        self.max_slots = [int(x) for x in self.inst.ac_max_slots]
        self.max_first_slots = [max_wait_slots(self.inst, a, True, self.first_wait) for a in range(self.inst.n_aircraft)]
        self.Tm = float(self.inst.horizon_h)
        self.Th = float(self.inst.slot_h)
        self.poi_aoi = [int(e) for e in self.inst.poi_aoi]
        self.aoi_sets = [set(int(i) for i in s) for s in self.inst.aoi_sets]
        self.lib_durs = [np.array([self.dur(a, p) for p in lib]) for a, lib in enumerate(self.library)]

    def dur(self, a: int, path: list[int]) -> float:
        """Flight time of a path (left side of (2.16))."""
        D, b = self.Dl, self.base[a]
        if not path:
            return 0.0
        s = D[b][path[0]] + D[path[-1]][b]
        for i, j in zip(path[:-1], path[1:]):
            s += D[i][j]
        return s / self.speed[a]

    def slot(self, a: int, rng: np.random.Generator, first: bool = False) -> int:
        """Wait slots l_a: rounded zero-mean normal, sd (T^dmax - T^dmin)/(m Th), conditioned
        on 0 <= l_a <= (T^dmax - T^dmin)/Th (§2.5.3); ``first``: the wait before the first
        flight, bounded by ``max_first_slots`` (module docstring)."""
        L = self.max_first_slots[a] if first else self.max_slots[a]
        if not self.wait or L == 0:
            return 0
        sd = max(self.max_slots[a], 1) / self.m
        while True:
            v = int(round(abs(rng.normal(0.0, sd))))
            if v <= L:
                return v

    def end_time(self, plan: Plan, a: int) -> float:
        """Landing time of the last flight of aircraft a (left side of (2.19)); 0 if none."""
        sl, du = plan.slots[a], plan.durs[a]
        if not du:
            return 0.0
        t = sl[0] * self.Th
        for w, d in enumerate(du):
            if w:
                t += self.dmin[a] + sl[w] * self.Th
            t += d
        return t

    def add_flights(self, plan: Plan, a: int, rng: np.random.Generator) -> None:
        """Append randomly chosen library paths while one fits before Tm (§2.5.3)."""
        lib, ld = self.library[a], self.lib_durs[a]
        if not lib:
            return
        while True:
            if plan.durs[a]:
                l = self.slot(a, rng)
                t0 = self.end_time(plan, a) + self.dmin[a] + l * self.Th
            else:
                l = self.slot(a, rng, first=True)
                t0 = l * self.Th
            k = int(rng.integers(len(lib)))
            if t0 + ld[k] > self.Tm + TOL:  # last flight: choose among those satisfying (2.19)
                fits = np.flatnonzero(t0 + ld <= self.Tm + TOL)
                if fits.size == 0:
                    return
                k = int(fits[rng.integers(fits.size)])
            plan.paths[a].append(list(lib[k]))
            plan.slots[a].append(l)
            plan.durs[a].append(float(ld[k]))


def random_plan(ctx: Context, rng: np.random.Generator) -> Plan:
    """One individual of the initial population (§2.5.3)."""
    n = ctx.inst.n_aircraft
    plan = Plan([[] for _ in range(n)], [[] for _ in range(n)], [[] for _ in range(n)])
    for a in range(n):
        ctx.add_flights(plan, a, rng)
    return plan


def feasible_aircraft(ctx: Context, plan: Plan, a: int) -> bool:
    """(2.16) and (2.19) for aircraft a (the checks of the operators' undo rule)."""
    if any(d > ctx.tf[a] + TOL for d in plan.durs[a]):
        return False
    return ctx.end_time(plan, a) <= ctx.Tm + TOL
