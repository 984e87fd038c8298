"""Certified upper bounds of the coverage objectives that hold for every feasible plan of
(2.1)-(2.25) as stated (bound scope "full"), computed from the data alone.

The MILP's bound needs the model, which for the thesis's scenarios (about 55 visits per flight,
17 possible flights per aircraft) is far beyond an LP solve. :func:`relaxation_bounds` keeps
only the length/time constraints (2.16)-(2.19) with every leg at its smallest possible length;
:func:`objective_bound` turns it into a bound of the objective ``coverage solve`` maximises.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from airsurv_opt.instances.coverage import CoverageInstance


def relaxation_bounds(inst: CoverageInstance) -> dict:
    """Certified upper bounds on f2, f1 and the weighted sum (2.36) (f3 <= 0).

    f2: aircraft a with N flights; a flight with n visits lasts >= (2 r_a + (n - 1) d_min) / v_a
    (r_a: nearest POI to the base, d_min: smallest POI-POI distance), <= T^f_a (2.16),
    flights separated by >= T^dmin (2.17) within Tm (2.19): sum_w n_w <= min(N n_max,
    N + ((Tm - (N - 1) T^dmin) v - 2 N r) / d_min); maximised over N.
    f1: a window of length Tc holds at most 1 + (Tc - r/v) v / d_min visits of one
    aircraft in the first window (nothing before the first leg) and 1 + Tc v / d_min in
    any window; f1 <= min(|S|, min over windows of the sum over aircraft). Two POIs at one point
    (d_min = 0) leave f2 unbounded: its bound is then inf, and f1's |S|."""
    S, D = inst.n_pois, inst.dist
    dmin = float((D[:S, :S] + np.diag(np.full(S, np.inf))).min()) if S > 1 else math.inf
    if dmin <= 0:
        w = inst.weights
        return {"f1_bound": S, "f2_bound": math.inf, "f3_bound": 0.0, "ws_bound": math.inf if w[1] > 0 else
                w[0] * 1.0, "per_aircraft": [], "d_min_km": dmin, "n_pois": S}
    f2b, f1_first, f1_any = 0, 0, 0
    per = []
    for a in range(inst.n_aircraft):
        b, v, tf = int(inst.ac_base_node[a]), float(inst.ac_speed[a]), float(inst.ac_max_flight[a])
        td, Tm = float(inst.ac_dmin[a]), float(inst.horizon_h)
        r = float(D[b, :S][inst.poi_reach[a]].min())
        nmax = 1 + math.floor((tf * v - 2 * r) / dmin + 1e-9)
        best, bestN = 0, 0
        for N in range(1, int((Tm + td) / (2 * r / v + td)) + 2):
            room = (Tm - (N - 1) * td) * v - 2 * N * r
            if room < 0:
                break
            tot = min(N * nmax, N + math.floor(room / dmin + 1e-9))
            if tot > best:
                best, bestN = tot, N
        per.append({"aircraft": inst.aircraft[a].name, "f2_bound": best, "flights_at_bound": bestN,
                    "visits_per_flight_max": nmax})
        f2b += best
        f1_first += 1 + math.floor(max(inst.window_h - r / v, 0.0) * v / dmin + 1e-9)
        f1_any += 1 + math.floor(inst.window_h * v / dmin + 1e-9)
    f1b = min(S, f1_first, f1_any)
    w = inst.weights
    ws = w[0] * f1b / S + w[1] * f2b / inst.f2_norm
    return {"f1_bound": f1b, "f2_bound": f2b, "f3_bound": 0.0, "ws_bound": ws, "per_aircraft": per,
            "d_min_km": dmin, "n_pois": S}


def objective_bound(inst: CoverageInstance, objective: str = "ws", weights: Sequence[float] | None = None,
                    rb: dict | None = None) -> float | None:
    """Upper bound of ``objective`` ("ws" (2.36) with ``weights``, "f1", "f2" or "f3") from
    :func:`relaxation_bounds`; None when the relaxation gives none (a negative weight, f2 unbounded)."""
    rb = rb or relaxation_bounds(inst)
    if objective != "ws":
        value = {"f1": float(rb["f1_bound"]), "f2": float(rb["f2_bound"]), "f3": 0.0}[objective]
        return value if math.isfinite(value) else None
    w = [float(x) for x in (weights if weights is not None else inst.weights)]
    if min(w) < 0 or (w[1] > 0 and not math.isfinite(rb["f2_bound"])):
        return None
    return w[0] * rb["f1_bound"] / inst.n_pois + w[1] * (rb["f2_bound"] / inst.f2_norm if w[1] > 0 else 0.0)  # f3 <= 0
