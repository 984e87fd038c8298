"""The one evaluator of multi-period coverage mission plans (thesis §2.4.2, §2.5.4, §2.5.6).

A mission plan P (§2.3.2) is, per aircraft a, a sequence of flights w, each a take-off
time t_b1aw and a single-period path sp_aw = (b_a, k, ..., l, b_a) of POIs (the base
is implied at both ends). The chromosome of Fig. 2.4 stores, instead of take-off times,
the number of wait slots Th before each flight: the first flight takes off at
l_a1 * Th, flight w+1 at landing_w + T^dmin + l_a(w+1) * Th ((2.25): h_aw = l * Th).
Both forms are scored here by the same vectorised code: every flight of every plan of
a population is laid out in flat numpy arrays, and the time tables, feasibility and
objectives are computed without Python loops over visits.

Objectives (all "larger is better", as in the thesis):

* f1 (2.9): min over the N_tau sliding windows [(tau-1) delta, Tc + (tau-1) delta] of
  the number of distinct POIs visited in the window ((2.7), (2.8)); Tc = ``window_h``,
  delta = ``window_step_h`` = 1 h (the step the thesis uses in §2.6.2, 21 windows for
  24 h).
* f2 (2.11): total number of POI visits, sum of n_aw (2.4).
* f3 (2.34): minus the summed revisit violation max(rvt(i, eps) - Tr, 0) with rvt from
  (2.6) and rvt(i, 1) the first visit time. A POI never visited has no rvt in the
  thesis; here it counts as a first visit at Tm (violation Tm - Tr), chosen here so
  that not visiting a POI can never look better than visiting it late.
* f4 (2.37): total travel distance (km) (reported; minimised only by NSGA-III mode).
* ws (2.36): omega . f_hat with f_hat = (f1 / |S|, f2 / f2_norm, f3 / (|S| Tr)); the
  normalisers are chosen here (the thesis does not state them), see
  :attr:`CoverageInstance.f2_norm`.

Feasibility: non-empty flights (2.13), no POI repeated in two successive loci (2.1:
i != j), flight time <= T^f (2.16), T^dmin <= downtime <= T^dmax between successive
flights (2.17)-(2.18), landing of the last flight <= Tm (2.19), take-off >= 0 (2.23),
finite legs (no-fly zones, Appendix A). The revisit constraint (2.20) is not a
feasibility condition in the EA: it is objective f3 (§2.5.4); ``revisit_ok`` reports it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from airsurv_opt.errors import InstanceError
from airsurv_opt.instances.coverage import CoverageInstance

TOL = 1e-7


@dataclass
class MissionPlan:
    """Decoded mission plan: ``takeoff[a][w]`` (h) and ``paths[a][w]`` (POI indices)."""

    takeoff: list[list[float]]
    paths: list[list[list[int]]]

    def to_dict(self, inst: CoverageInstance) -> dict:
        return {"instance": inst.name, "aircraft": [
            {"name": inst.aircraft[a].name, "flights": [
                {"takeoff_h": float(t), "path": [int(i) for i in p]} for t, p in zip(self.takeoff[a], self.paths[a])]}
            for a in range(inst.n_aircraft)]}

    @classmethod
    def from_dict(cls, inst: CoverageInstance, data: dict, source: str = "plan") -> MissionPlan:
        """The plan of :meth:`to_dict`'s layout; a malformed one is a one-line InstanceError that starts
        with ``source`` (e.g. the file name) and names the aircraft and flight at fault."""
        acs = data.get("aircraft") if isinstance(data, dict) else None
        if not isinstance(acs, list) or len(acs) != inst.n_aircraft:
            n = len(acs) if isinstance(acs, list) else 0
            raise InstanceError(f"{source}: has {n} aircraft, instance '{inst.name}' has {inst.n_aircraft}")
        takeoff, paths = [], []
        last = inst.n_pois - 1
        for a, ac in enumerate(acs):
            who = f"aircraft {a + 1} ({inst.aircraft[a].name})"
            flights = ac.get("flights") if isinstance(ac, dict) else None
            if not isinstance(flights, list):
                raise InstanceError(f"{source}: {who}: expected a list 'flights'")
            takeoff.append([])
            paths.append([])
            for w, f in enumerate(flights):
                where = f"{who} flight {w + 1}"
                try:
                    t = float(f["takeoff_h"])
                    path = [int(i) for i in f["path"]]
                    bad = [x for x in f["path"] if isinstance(x, bool) or int(x) != x]
                except (KeyError, TypeError, ValueError) as exc:
                    raise InstanceError(f"{source}: {where}: malformed ({type(exc).__name__}: {exc})") from None
                if bad:
                    raise InstanceError(f"{source}: {where}: POI index {bad[0]!r} is not an integer")
                if not np.isfinite(t):
                    raise InstanceError(f"{source}: {where}: takeoff_h must be a finite number of hours, got {t}")
                for i in path:
                    if not 0 <= i <= last:
                        raise InstanceError(f"{source}: {where}: POI index {i} out of range 0..{last} "
                                            f"(instance '{inst.name}' has {inst.n_pois} cells)")
                takeoff[a].append(t)
                paths[a].append(path)
        return cls(takeoff, paths)


def read_plan_data(path: Any) -> dict:
    """The plan layout of :meth:`MissionPlan.to_dict` stored in ``path``: a plan.json, or a Result JSON
    (``coverage plan`` / ``coverage solve --out``) whose solution it takes; a one-line InstanceError
    for a folder, unreadable JSON or a Result without a plan."""
    from pathlib import Path

    from airsurv_opt.instances.validation import read_json_file

    path = Path(path)
    if path.is_dir():
        raise InstanceError(f"{path}: is a folder, not a plan file")
    data = read_json_file(path)
    if isinstance(data, dict) and "solution" in data and "schema" in data:
        if not data["solution"]:
            raise InstanceError(f"{path}: the Result holds no plan (status {data.get('status')})")
        data = data["solution"]
    if not isinstance(data, dict):
        raise InstanceError(f"{path}: expected a JSON object (a plan with 'aircraft')")
    return data


@dataclass
class Flat:
    """All flights of a population in flat arrays, ordered by (plan, aircraft, flight)."""

    n_plans: int
    f_plan: np.ndarray
    f_ac: np.ndarray
    f_w: np.ndarray
    f_len: np.ndarray
    nodes: np.ndarray
    f_slots: np.ndarray | None = None
    f_takeoff: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def flatten(plans: Sequence[Any]) -> Flat:
    """Lay out plans (objects with ``paths`` and either ``slots`` or ``takeoff``)."""
    f_plan, f_ac, f_w, f_len, nodes, sched = [], [], [], [], [], []
    use_slots = hasattr(plans[0], "slots") if len(plans) else False
    for k, p in enumerate(plans):
        sch = p.slots if use_slots else p.takeoff
        for a, (paths_a, sch_a) in enumerate(zip(p.paths, sch)):
            n = len(paths_a)
            f_plan.extend([k] * n)
            f_ac.extend([a] * n)
            f_w.extend(range(n))
            f_len.extend(len(x) for x in paths_a)
            sched.extend(sch_a)
            for x in paths_a:
                nodes.extend(x)
    kw = {"f_slots" if use_slots else "f_takeoff": np.asarray(sched, dtype=float)}
    return Flat(len(plans), np.asarray(f_plan, dtype=np.int64), np.asarray(f_ac, dtype=np.int64),
                np.asarray(f_w, dtype=np.int64), np.asarray(f_len, dtype=np.int64),
                np.asarray(nodes, dtype=np.int64), **kw)


def _group_cumsum(values: np.ndarray, group_start: np.ndarray) -> np.ndarray:
    """Cumulative sum restarting at every True of ``group_start``."""
    cs = np.cumsum(values)
    base = np.where(group_start, cs - values, 0.0)
    idx = np.where(group_start, np.arange(len(values)), 0)
    np.maximum.accumulate(idx, out=idx)
    return cs - base[idx]


def timetable(inst: CoverageInstance, fl: Flat) -> dict:
    """Time tables (2.3): per visit its time, per flight take-off, duration, landing, distance."""
    D = inst.dist
    F = len(fl.f_len)
    ends = np.cumsum(fl.f_len)
    starts = ends - fl.f_len
    fid = np.repeat(np.arange(F), fl.f_len)
    base_f = inst.ac_base_node[fl.f_ac]
    speed_f = inst.ac_speed[fl.f_ac]
    if fl.nodes.size and (fl.nodes.min() < 0 or fl.nodes.max() >= inst.n_pois):
        raise InstanceError(f"plan: POI index out of range 0..{inst.n_pois - 1}")
    prev = np.empty_like(fl.nodes)
    if fl.nodes.size:
        prev[1:] = fl.nodes[:-1]
    nonempty = fl.f_len > 0
    prev[starts[nonempty]] = base_f[nonempty]
    leg_d = D[prev, fl.nodes]
    cs0 = np.concatenate([[0.0], np.cumsum(leg_d)])
    rel = (cs0[1:] - cs0[starts][fid]) / speed_f[fid]  # (2.3) arrival time after take-off
    last = np.where(nonempty, fl.nodes[np.maximum(ends - 1, 0)] if fl.nodes.size else base_f, base_f)
    dist_f = cs0[ends] - cs0[starts] + D[last, base_f]
    dur = dist_f / speed_f  # flight time, left side of (2.16)
    first = fl.f_w == 0
    if fl.f_takeoff is not None:
        takeoff = fl.f_takeoff
    else:  # Fig. 2.4 / (2.25): t_b1a1 = l Th; t_b1a(w+1) = landing_w + T^dmin + l Th
        dmin = inst.ac_dmin[fl.f_ac]
        prev_dur = np.concatenate([[0.0], dur[:-1]])
        inc = fl.f_slots * inst.slot_h + np.where(first, 0.0, prev_dur + dmin)
        takeoff = _group_cumsum(inc, first)
    landing = takeoff + dur
    return {"fid": fid, "prev": prev, "rel": rel, "dur": dur, "dist": dist_f, "takeoff": takeoff,
            "landing": landing, "visit_t": takeoff[fid] + rel, "first": first, "starts": starts}


def score(inst: CoverageInstance, fl: Flat) -> dict:
    """Feasibility and f1..f4, ws of every plan in ``fl`` (arrays of length n_plans)."""
    N, S = fl.n_plans, inst.n_pois
    tt = timetable(inst, fl)
    fid, dur, takeoff, landing, first = tt["fid"], tt["dur"], tt["takeoff"], tt["landing"], tt["first"]
    Tm, Tr = inst.horizon_h, inst.revisit_h
    # ---- feasibility per flight ------------------------------------------------
    down = takeoff - np.concatenate([[0.0], landing[:-1]])
    bad = np.zeros((len(dur), 7), dtype=bool)
    bad[:, 0] = fl.f_len == 0  # (2.13): a flight visits at least one POI
    bad[:, 1] = dur > inst.ac_max_flight[fl.f_ac] + TOL  # (2.16)
    bad[:, 2] = ~first & (down < inst.ac_dmin[fl.f_ac] - TOL)  # (2.17)
    bad[:, 3] = ~first & (down > inst.ac_dmax[fl.f_ac] + TOL)  # (2.18)
    bad[:, 4] = landing > Tm + TOL  # (2.19)
    bad[:, 5] = takeoff < -TOL  # (2.23)
    rep = np.zeros(len(dur), dtype=bool)
    same = (fl.nodes == tt["prev"]) | ~np.isfinite(inst.dist[tt["prev"], fl.nodes])
    np.logical_or.at(rep, fid[same], True)
    bad[:, 6] = rep | ~np.isfinite(dur)  # (2.1) i != j; finite legs (no-fly zones)
    n_bad = np.zeros(N, dtype=np.int64)
    np.add.at(n_bad, fl.f_plan, bad.sum(axis=1))
    # ---- visits ---------------------------------------------------------------
    t = tt["visit_t"]
    vp = fl.f_plan[fid]
    poi = fl.nodes
    f2 = np.bincount(vp, minlength=N).astype(float)  # (2.11)
    # (2.7)-(2.9): window tau (0-based) covers [tau delta, Tc + tau delta]
    d, Tc, NT = inst.window_step_h, inst.window_h, inst.n_windows
    Y = np.zeros((N, NT, S), dtype=bool)
    top = np.floor(t / d + 1e-9).astype(np.int64)
    for k in range(int(np.ceil(Tc / d)) + 1):
        tau = top - k
        ok = (tau >= 0) & (tau < NT) & (t >= tau * d - 1e-9) & (t <= tau * d + Tc + 1e-9)
        Y[vp[ok], tau[ok], poi[ok]] = True  # (2.8) y(i, tau)
    cover = Y.sum(axis=2)  # distinct POIs visited per window
    f1 = cover.min(axis=1).astype(float)  # (2.9)
    # windows at the minimum: a search guide (fewer is closer to a larger f1), not an objective
    n_f1_windows = (cover == cover.min(axis=1, keepdims=True)).sum(axis=1)
    # (2.6), (2.34)
    order = np.lexsort((t, poi, vp))
    ts, ps, vs = t[order], poi[order], vp[order]
    cont = np.zeros(len(ts), dtype=bool)
    cont[1:] = (ps[1:] == ps[:-1]) & (vs[1:] == vs[:-1])
    rvt = np.where(cont, ts - np.concatenate([[0.0], ts[:-1]]), ts)  # rvt(i,1) = first visit time
    viol = np.maximum(rvt - Tr, 0.0)
    v_sum = np.bincount(vs, weights=viol, minlength=N)
    visited = np.zeros((N, S), dtype=bool)
    visited[vp, poi] = True
    n_unvisited = S - visited.sum(axis=1)
    f3 = -(v_sum + n_unvisited * max(Tm - Tr, 0.0))  # (2.34), unvisited POI: rvt(i,1) := Tm
    f4 = np.bincount(fl.f_plan, weights=tt["dist"], minlength=N)  # (2.37)
    ws = weighted_sum(inst, f1, f2, f3)
    return {"f1": f1, "f2": f2, "f3": f3, "f4": f4, "ws": ws, "feasible": n_bad == 0, "n_bad": n_bad,
            "n_f1_windows": n_f1_windows,
            "n_unvisited": n_unvisited, "revisit_ok": (f3 >= -1e-9), "bad": bad, "tt": tt}


def weighted_sum(inst: CoverageInstance, f1: float | np.ndarray, f2: float | np.ndarray, f3: float | np.ndarray,
                 weights: Sequence[float] | None = None) -> np.ndarray:
    """(2.36): omega^T f_hat with f_hat = (f1/|S|, f2/f2_norm, f3/(|S| Tr))."""
    w = np.asarray(weights if weights is not None else inst.weights, dtype=float)
    S = inst.n_pois
    return w[0] * np.asarray(f1) / S + w[1] * np.asarray(f2) / inst.f2_norm + w[2] * np.asarray(f3) / (S * inst.revisit_h)


def evaluate_population(inst: CoverageInstance, plans: Sequence[Any]) -> dict:
    """Score a list of plans (chromosomes or :class:`MissionPlan`) in one vectorised pass."""
    if not plans:
        return {k: np.zeros(0) for k in ("f1", "f2", "f3", "f4", "ws", "feasible")}
    return score(inst, flatten(plans))


_BAD_NAMES = ["empty flight (2.13)", "flight time > max flight time (2.16)", "downtime < min downtime (2.17)",
              "downtime > max downtime (2.18)", "lands after mission time (2.19)", "take-off before 0 (2.23)",
              "POI repeated in successive loci or leg blocked (2.1)"]


def evaluate_plan(inst: CoverageInstance, plan: Any) -> dict:
    """The evaluator's verdict on one plan: feasibility with reasons, f1..f4, ws, time table."""
    if len(plan.paths) != inst.n_aircraft:
        raise InstanceError(f"plan: has {len(plan.paths)} aircraft, instance has {inst.n_aircraft}")
    fl = flatten([plan])
    r = score(inst, fl)
    reasons = []
    for j in np.flatnonzero(r["bad"].any(axis=1)):
        for c in np.flatnonzero(r["bad"][j]):
            reasons.append(f"aircraft {inst.aircraft[fl.f_ac[j]].name} flight {fl.f_w[j] + 1}: {_BAD_NAMES[c]}")
    tt = r["tt"]
    takeoff = [[] for _ in range(inst.n_aircraft)]
    for j in range(len(fl.f_ac)):
        takeoff[fl.f_ac[j]].append(float(tt["takeoff"][j]))
    return {
        "feasible": bool(r["feasible"][0]),
        "violations": reasons,
        # + 0.0: no negative zero (f3 = -0.0 when nothing is violated)
        "f1": float(r["f1"][0]) + 0.0, "f2": float(r["f2"][0]) + 0.0, "f3": float(r["f3"][0]) + 0.0,
        "f4": float(r["f4"][0]) + 0.0, "ws": float(r["ws"][0]) + 0.0,
        "revisit_ok": bool(r["revisit_ok"][0]),
        "unvisited_pois": int(r["n_unvisited"][0]),
        "n_flights": [len(p) for p in plan.paths],
        "takeoff_h": takeoff,
        "flight_time_h": [float(x) for x in tt["dur"]],
    }


def decode(inst: CoverageInstance, plan: Any) -> MissionPlan:
    """Take-off times of a chromosome (Fig. 2.4 time table) as a :class:`MissionPlan`."""
    if not hasattr(plan, "slots"):
        return plan
    fl = flatten([plan])
    tk = timetable(inst, fl)["takeoff"]
    takeoff = [[] for _ in range(inst.n_aircraft)]
    for j in range(len(fl.f_ac)):
        takeoff[fl.f_ac[j]].append(float(tk[j]))
    return MissionPlan(takeoff, [[list(map(int, p)) for p in pa] for pa in plan.paths])
