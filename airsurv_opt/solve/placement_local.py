"""Local solver: the CasADi NLP of :mod:`airsurv_opt.models.placement` solved by the
IPOPT bundled in the casadi wheel, from a seeded multistart.

Starts: start 0 is a deterministic "spread" configuration (sensors evenly spaced in
azimuth, 360°/N apart, alternating between the lowest and highest allowed altitude);
the others are drawn from ``numpy.random.default_rng(seed)``: altitude uniform in
each sensor's band (clipped to the reachable part), azimuth uniform in [0°, 360°)
(sensor 1 at 0°), distance the fixed d or d_min·U(1, 1.3).  Every IPOPT answer is
re-checked by the evaluator; the best feasible one is returned.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.evaluation.placement import evaluate_placement, placement_result
from airsurv_opt.instances.placement import PlacementInstance
from airsurv_opt.models.placement import build_nlp

if TYPE_CHECKING:
    from airsurv_opt.result import Result


def _to_xyz(inst: PlacementInstance, z, az, d):
    p = np.asarray(inst.target)
    dz = np.asarray(z) - p[2]
    r = np.sqrt(np.maximum(np.asarray(d) ** 2 - dz**2, 1e-6))
    return np.stack([p[0] + r * np.cos(az), p[1] + r * np.sin(az), np.asarray(z)], axis=1)


def starts(inst: PlacementInstance, n_starts: int, seed: int = 0) -> list[np.ndarray]:
    """The multistart's initial points (see module docstring)."""
    n = inst.n_sensors
    dist = inst.d_target if inst.d_target is not None else inst.d_target_min
    tz = inst.target[2]
    lo = np.array([max(h, tz - 0.98 * dist) for h in inst.h_min])
    hi = np.array([min(h, tz + 0.98 * dist) for h in inst.h_max])
    hi = np.maximum(hi, lo)
    out = []
    az0 = 2 * math.pi * np.arange(n) / n
    z0 = np.where(np.arange(n) % 2 == 0, lo, hi)
    if inst.equal_altitude:
        z0 = np.full(n, max(lo.max(), min(hi.min(), lo.max())))
    out.append(_to_xyz(inst, z0, az0, np.full(n, dist)))
    rng = np.random.default_rng(seed)
    for _ in range(n_starts - 1):
        z = rng.uniform(lo, hi)
        if inst.equal_altitude:
            z = np.full(n, rng.uniform(lo.max(), hi.min()))
        az = rng.uniform(0, 2 * math.pi, n)
        az[0] = 0.0
        d = np.full(n, dist) if inst.d_target is not None else dist * rng.uniform(1.0, 1.3, n)
        out.append(_to_xyz(inst, z, az, d))
    return out


def default_starts(inst: PlacementInstance) -> int:
    return 8 if inst.n_sensors <= 2 else 24


def solve_local(inst: PlacementInstance, *, n_starts: int | None = None, seed: int = 0,
                time_limit: float | None = None) -> Result:
    """IPOPT multistart; returns a Result (status ``feasible``: a local optimum carries no proof)."""
    import casadi

    t0 = time.perf_counter()
    n_starts = n_starts or default_starts(inst)
    nlp = build_nlp(inst)
    best = None
    per_start = []
    for k, x0 in enumerate(starts(inst, n_starts, seed)):
        if time_limit is not None and k > 0 and time.perf_counter() - t0 > time_limit:
            break
        x, f, st = nlp.solve(x0)
        ev = evaluate_placement(inst, x)
        per_start.append({"start": k, "objective": ev.objective if ev.feasible else None, "ipopt": st.get("return_status")})
        if ev.feasible and (best is None or ev.objective < best[1] - 1e-12):
            best = (x, ev.objective, k)
    elapsed = time.perf_counter() - t0
    first_hit = None
    if best is not None:
        first_hit = next(
            s["start"] for s in per_start if s["objective"] is not None and s["objective"] <= best[1] * (1 + 1e-7)
        )
    stats = {"starts": len(per_start), "first_start_reaching_best": first_hit, "per_start": per_start}
    if best is None:
        return placement_result(
            inst, method="local", solver="ipopt", positions=None, status="error", time_s=elapsed, seed=seed,
            solver_version=casadi.__version__, stats=stats, message="no start reached a feasible point",
        )
    return placement_result(
        inst, method="local", solver="ipopt", positions=best[0], status="feasible", time_s=elapsed, seed=seed,
        solver_version=casadi.__version__, stats=stats, claimed_objective=best[1],
    )
