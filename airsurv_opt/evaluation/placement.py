"""The one evaluator of sensor configurations: every constraint (3.15)–(3.19) and the
objective (3.14), plus the geometry the thesis reports (pairwise azimuth and
elevation differences, altitudes, distances)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from airsurv_opt.estimation.fim import trace_inv_fim
from airsurv_opt.instances.placement import TOLERANCE, PlacementInstance

if TYPE_CHECKING:
    from airsurv_opt.result import Result, Status


@dataclass
class PlacementEvaluation:
    feasible: bool
    objective: float
    violations: list[str]
    altitudes: list[float]
    target_distances: list[float]
    sensor_distances: list[list[float]]
    azimuth_deg: list[float]  # azimuth of each sensor seen from the target (degrees, I/O)
    elevation_deg: list[float]  # elevation of each sensor seen from the target (degrees)
    azimuth_diff_deg: list[list[float]] = field(default_factory=list)  # |theta_i - theta_j| wrapped to [0, 180]
    elevation_diff_deg: list[list[float]] = field(default_factory=list)  # |phi_i - phi_j|

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_placement(inst: PlacementInstance, positions: np.ndarray, tol: float = TOLERANCE) -> PlacementEvaluation:
    """Check ``positions`` (N×3, metres) against the instance; objective is tr(FIM^-1) (3.14)."""
    s = np.asarray(positions, dtype=float)
    n = inst.n_sensors
    viol: list[str] = []
    if s.shape != (n, 3):
        raise ValueError(f"positions must be {n}x3, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        viol.append("non-finite coordinate")
        s = np.nan_to_num(s)
    p = np.asarray(inst.target)
    z = s[:, 2]
    d = np.linalg.norm(s - p, axis=1)
    for i in range(n):
        if z[i] < inst.h_min[i] - tol or z[i] > inst.h_max[i] + tol:  # (3.15)
            viol.append(f"(3.15) sensor {i + 1} altitude {z[i]:.6g} outside [{inst.h_min[i]}, {inst.h_max[i]}]")
        if inst.d_target is not None and abs(d[i] - inst.d_target) > tol:
            viol.append(f"sensor {i + 1} target distance {d[i]:.6g} != fixed {inst.d_target}")
        if inst.d_target_min is not None and d[i] < inst.d_target_min - tol:  # (3.17)
            viol.append(f"(3.17) sensor {i + 1} target distance {d[i]:.6g} < {inst.d_target_min}")
    if inst.equal_altitude and n > 1 and z.max() - z.min() > tol:  # (3.16)
        viol.append(f"(3.16) altitudes differ by {z.max() - z.min():.6g}")
    dss = np.linalg.norm(s[:, None, :] - s[None, :, :], axis=2)
    for i in range(n):
        for j in range(i + 1, n):
            if dss[i, j] < inst.d_ss_min - tol:  # (3.18)
                viol.append(f"(3.18) sensors {i + 1},{j + 1} distance {dss[i, j]:.6g} < {inst.d_ss_min}")
            if inst.d_ss_max is not None and dss[i, j] > inst.d_ss_max + tol:  # (3.19)
                viol.append(f"(3.19) sensors {i + 1},{j + 1} distance {dss[i, j]:.6g} > {inst.d_ss_max}")
    sigma, gamma, eta = inst.noise()
    obj = float(trace_inv_fim(s, sigma, gamma, eta, inst.target))  # (3.14)
    if not math.isfinite(obj):
        viol.append("FIM singular (tr(FIM^-1) infinite)")
    rel = s - p
    az = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    el = np.degrees(np.arcsin(np.clip(rel[:, 2] / np.maximum(d, 1e-300), -1, 1)))
    daz = np.abs((az[:, None] - az[None, :] + 180.0) % 360.0 - 180.0)
    del_ = np.abs(el[:, None] - el[None, :])
    return PlacementEvaluation(
        feasible=not viol,
        objective=obj if math.isfinite(obj) else float("inf"),
        violations=viol,
        altitudes=z.tolist(),
        target_distances=d.tolist(),
        sensor_distances=dss.tolist(),
        azimuth_deg=az.tolist(),
        elevation_deg=el.tolist(),
        azimuth_diff_deg=daz.tolist(),
        elevation_diff_deg=del_.tolist(),
    )


def elevation_deg(z: float, d: float) -> float:
    """Elevation (degrees) of a sensor at altitude ``z`` and target distance ``d``."""
    return math.degrees(math.asin(max(-1.0, min(1.0, z / d))))


def pair_geometry(alts: Sequence[float], az_deg: Sequence[float]) -> list[tuple[float, float, float]]:
    """Every sensor pair as (lower altitude, higher altitude, azimuth difference in
    degrees), in a canonical order, to compare configurations up to sensor relabelling."""
    out = []
    for i in range(len(alts)):
        for j in range(i + 1, len(alts)):
            daz = abs((az_deg[i] - az_deg[j] + 180.0) % 360.0 - 180.0)
            a, b = sorted((alts[i], alts[j]))
            out.append((a, b, daz))
    return sorted(out, key=lambda t: (round(t[0]), round(t[1]), round(t[2])))


def placement_solution(inst: PlacementInstance, positions: np.ndarray) -> dict:
    """JSON solution block: positions N×3 (m) plus azimuth/elevation (degrees)."""
    s = np.asarray(positions, dtype=float)
    rel = s - np.asarray(inst.target)
    d = np.linalg.norm(rel, axis=1)
    return {
        "positions": s.tolist(),
        "azimuth_deg": np.degrees(np.arctan2(rel[:, 1], rel[:, 0])).tolist(),
        "elevation_deg": np.degrees(np.arcsin(np.clip(rel[:, 2] / d, -1, 1))).tolist(),
    }


def placement_result(inst: PlacementInstance, *, positions: np.ndarray | None, status: Status | str,
                     **fields: Any) -> Result:
    """Wrap a solver's configuration into a :class:`Result` re-checked by :func:`evaluate_placement`.

    ``fields`` as for ``evaluation.orienteering.op_result``.  A configuration the evaluator rejects, or a
    ``claimed_objective`` disagreeing with the evaluator (relative 1e-6), turns the result into ``error``.
    ``optimal`` survives only with a bound within relative 1e-4 (the global solver's certified tolerance).
    """
    from airsurv_opt.result import verified_result

    ev = evaluate_placement(inst, positions) if positions is not None else None
    objective = None if ev is None or (not ev.feasible and not math.isfinite(ev.objective)) else ev.objective
    solution = None if ev is None else placement_solution(inst, positions)
    return verified_result("placement", inst.name, "min", status, evaluation=ev, solution=solution,
                           objective=objective, optimal_gap=1e-4 + 1e-12, **fields)
