"""The one objective 𝓕(k) (3.43) of the per-step JPPS decision, vectorized (numpy), and its CasADi twin.

Every decision maker (exact, GA, baselines) is scored by :func:`evaluate` /
:func:`evaluate_batch`.  Terms:

* UAV model (3.20)–(3.22) through ``estimation.kinematics.step`` (V, T, g of ``SatParams``);
* information traces tr Φ_{i,p}(k+1) of (3.25)–(3.27) at the predicted positions:
  Q · tr(Hᵀ Σ⁻¹ H) with the scalar IRM Q = r(P_d(d)) of ``instances.sat_sensors`` and the closed form
  tr(Hᵀ Σ⁻¹ H) = 1/(ρ² σ_θ²) + 1/(d² σ_φ²) [+ 1/σ_d² for the radar S1] (ρ horizontal, d 3-D
  distance; the trace of ``estimation.pcrlb.position_information``, checked in the tests);
  the expectation 𝔼 of (3.34)–(3.36) is evaluated at the predicted states (as [34]);
* G_o (3.34) with S1 on the predicted centroid, G_c (3.35) with S2 on the predicted cube
  centres and importance δ_τ, G_d (3.36) with S2 on the predicted detected targets and ρ_t;
  scan bits are per group (3.31), so Σ_i α_{i,τ} δ_τ tr Φ_{i,τ} = α_{g,τ} · δ_τ Σ_{i∈g} tr Φ_{i,τ};
* G(k) = wᵀ[G_o, G_c, G_d] (3.37) with w already divided by Ḡ (3.44)–(3.47);
* penalties P1..P4 (3.39)–(3.42) switched by b (3.43); P2 uses the UAV-to-predicted-centroid
  distance (§3.7: "distance from a UAV to the centroid > 1000 m"); P3/P4 sum over ordered
  pairs i ≠ j as printed (each unordered pair counts twice).

When ``problem.scanning`` is False only w_o G_o and the penalties count.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import kinematics
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.instances.sat import SatParams
from airsurv_opt.instances.sat_sensors import SensorModel

if TYPE_CHECKING:
    import casadi

_TOL = 1e-9  # rad, slack on (3.23)–(3.24) in check_decision
ScanSets = tuple[tuple[int, ...], ...]  # per group: indices of the scanned cubes (or targets)


# ----------------------------------------------------------------------------- basics

def max_angles(params: SatParams) -> tuple[float, float]:
    """(Θ, Ψ) in radians (3.23)–(3.24)."""
    return float(np.deg2rad(params.max_bank_deg)), float(np.deg2rad(params.max_fpa_deg))


def n_uavs(problem: SatStepProblem) -> int:
    return int(np.asarray(problem.uav_pos).shape[0])


def n_cubes(problem: SatStepProblem) -> int:
    return int(np.asarray(problem.cube_centers_pred).reshape(-1, 3).shape[0])


def n_targets(problem: SatStepProblem) -> int:
    return int(np.asarray(problem.target_pred).reshape(-1, 3).shape[0])


def scan_count(problem: SatStepProblem) -> int:
    """Items each group scans: M of (3.30), or Nc + Nd when fewer exist (0 when not scanning)."""
    if not problem.scanning:
        return 0
    return min(int(problem.params.scans_per_step), n_cubes(problem) + n_targets(problem))


def group_matrix(problem: SatStepProblem) -> np.ndarray:
    """(n_groups, Ns) 0/1 membership of UAVs in groups."""
    ns = n_uavs(problem)
    m = np.zeros((len(problem.groups), ns))
    for g, members in enumerate(problem.groups):
        m[g, list(members)] = 1.0
    return m


def check_problem(problem: SatStepProblem) -> None:
    """Raise ParameterError when shapes or groups are inconsistent."""
    ns = n_uavs(problem)
    if np.asarray(problem.uav_pos).shape != (ns, 3) or np.asarray(problem.uav_heading).shape != (ns,):
        raise ParameterError("uav_pos must be (Ns, 3) and uav_heading (Ns,)")
    nc, nd = n_cubes(problem), n_targets(problem)
    if np.asarray(problem.cube_importance).shape != (nc,):
        raise ParameterError(f"cube_importance: shape must be ({nc},)")
    if np.asarray(problem.target_importance).reshape(-1).shape != (nd,):
        raise ParameterError(f"target_importance: shape must be ({nd},)")
    if np.any(np.asarray(problem.cube_importance) < 0) or np.any(np.asarray(problem.target_importance) < 0):
        raise ParameterError("importance factors δ_τ, ρ_t must be >= 0")
    w = np.asarray(problem.weights, dtype=float)
    if w.shape != (3,) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ParameterError("weights: must be 3 finite nonnegative numbers (3.44)")
    seen = sorted(i for g in problem.groups for i in g)
    if seen != list(range(ns)):
        raise ParameterError(f"groups: must partition the UAVs 0..{ns - 1}, got {problem.groups}")


def next_states(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predicted UAV positions (..., Ns, 3) and headings (..., Ns) at k+1 for controls (..., Ns).  # (3.20)–(3.22)"""
    p = problem.params
    return kinematics.step(problem.uav_pos, problem.uav_heading, np.asarray(bank, dtype=float),
                           np.asarray(fpa, dtype=float), speed=p.speed_m_s, dt=p.dt_s, g=p.g_m_s2)


def next_positions(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """Predicted UAV positions s̃_i(k+1), (..., Ns, 3).  # (3.20)–(3.22)"""
    return next_states(problem, bank, fpa)[0]


def next_headings(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """Predicted headings χ_i(k+1), (..., Ns).  # (3.20)"""
    return next_states(problem, bank, fpa)[1]


def _sensor(sensor: str | SensorModel, params: SatParams) -> SensorModel:
    if isinstance(sensor, SensorModel):
        return sensor
    if sensor == "s1":
        return params.s1
    if sensor == "s2":
        return params.s2
    raise ParameterError(f"sensor must be 's1' or 's2', got {sensor!r}")


def trace_from_distances(rho2: np.ndarray, d2: np.ndarray, sm: SensorModel) -> np.ndarray:
    """Q(P_d(d)) · tr(Hᵀ Σ⁻¹ H) from squared horizontal / 3-D distances.  # (3.25)–(3.27)"""
    tr = 1.0 / (rho2 * sm.sigma_angle_rad**2) + 1.0 / (d2 * sm.sigma_angle_rad**2)
    if sm.kind == "radar":
        tr = tr + 1.0 / sm.sigma_range_m**2
    return sm.irm(sm.pd(np.sqrt(d2))) * tr


def information_traces(uav_pos: np.ndarray, points: np.ndarray, sensor: str | SensorModel,
                       params: SatParams) -> np.ndarray:
    """tr Φ_{i,p} (3.25)–(3.27) for UAVs ``uav_pos`` (..., Ns, 3) and ``points`` (P, 3) or (..., P, 3).

    Returns (..., Ns, P), the IRM / P_d factor included.
    """
    sm = _sensor(sensor, params)
    uav_pos = np.asarray(uav_pos, dtype=float)
    points = np.asarray(points, dtype=float)
    dv = points[..., None, :, :] - uav_pos[..., :, None, :]
    rho2 = dv[..., 0] ** 2 + dv[..., 1] ** 2
    d2 = rho2 + dv[..., 2] ** 2
    return trace_from_distances(rho2, d2, sm)


def _targets(problem: SatStepProblem) -> np.ndarray:
    return np.asarray(problem.target_pred, dtype=float).reshape(-1, 3)


# ----------------------------------------------------------------------------- terms

def centroid_term(problem: SatStepProblem, uav_next: np.ndarray) -> np.ndarray:
    """w_o G_o (3.34), (...,)."""
    c = np.asarray(problem.centroid_pred, dtype=float).reshape(1, 3)
    return problem.weights[0] * information_traces(uav_next, c, "s1", problem.params)[..., 0].sum(-1)


def scan_value(problem: SatStepProblem, uav_next: np.ndarray) -> np.ndarray:
    """Per-group weighted terms (..., n_groups, Nc + Nd): w_c δ_τ Σ_{i∈g} tr Φ_{iτ} (3.35), w_d ρ_t Σ_{i∈g} tr Φ_{it} (3.36)."""
    gm = group_matrix(problem)
    pts = np.concatenate([np.asarray(problem.cube_centers_pred, dtype=float).reshape(-1, 3), _targets(problem)])
    tr = information_traces(uav_next, pts, "s2", problem.params)  # (..., Ns, Nc + Nd)
    imp = np.concatenate([problem.weights[1] * np.asarray(problem.cube_importance, dtype=float),  # w_c δ_τ
                          problem.weights[2] * np.asarray(problem.target_importance, dtype=float).reshape(-1)])  # w_d ρ_t
    return imp * np.einsum("gi,...ip->...gp", gm, tr)


def penalty_terms(problem: SatStepProblem, uav_next: np.ndarray) -> np.ndarray:
    """[P1, P2, P3, P4] of (3.39)–(3.42), (..., 4) (before the switches b)."""
    p = problem.params
    u = p.penalty_u
    s = np.asarray(uav_next, dtype=float)
    z = s[..., 2]
    p1 = -u * (np.maximum(p.h_min_m - z, 0.0) + np.maximum(z - p.h_max_m, 0.0)).sum(-1)  # (3.39)
    dc = np.linalg.norm(s - np.asarray(problem.centroid_pred, dtype=float), axis=-1)
    p2 = -u * np.maximum(p.d_centroid_min_m - dc, 0.0).sum(-1)  # (3.40)
    ns = s.shape[-2]
    off = ~np.eye(ns, dtype=bool)
    dss = np.linalg.norm(s[..., :, None, :] - s[..., None, :, :], axis=-1)
    p3 = -u * np.where(off, np.maximum(p.d_ss_min_m - dss, 0.0), 0.0).sum((-1, -2))  # (3.41)
    if np.isfinite(p.d_ss_max_m):
        p4 = -u * np.where(off, np.maximum(dss - p.d_ss_max_m, 0.0), 0.0).sum((-1, -2))  # (3.42)
    else:
        p4 = np.zeros_like(p3)
    return np.stack([p1, p2, p3, p4], axis=-1)


def penalties(problem: SatStepProblem, uav_next: np.ndarray) -> np.ndarray:
    """bᵀ[P1, P2, P3, P4] of (3.43), (...,)."""
    return penalty_terms(problem, uav_next) @ np.asarray(problem.params.b, dtype=float)


def top_m_sum(values: np.ndarray, m: int) -> np.ndarray:
    """Sum of the m largest entries along the last axis."""
    values = np.asarray(values, dtype=float)
    if m <= 0:
        return np.zeros(values.shape[:-1])
    n = values.shape[-1]
    if m >= n:
        return values.sum(-1)
    return np.partition(values, n - m, axis=-1)[..., n - m:].sum(-1)


def best_objective(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """max over feasible scan sets of 𝓕 for controls (..., Ns): the top-M of each group's scan_value.

    Exact because the scan terms are nonnegative and (3.30)–(3.31) is one cardinality
    constraint per group (the groups do not interact through the scan bits).
    """
    s = next_positions(problem, bank, fpa)
    f = centroid_term(problem, s) + penalties(problem, s)
    if problem.scanning:
        f = f + top_m_sum(scan_value(problem, s), scan_count(problem)).sum(-1)
    return f


def best_scan_sets(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray) -> tuple[ScanSets, ScanSets]:
    """The top-M scan set per group for one control vector (Ns,): (scan_cubes, scan_targets)."""
    if not problem.scanning:
        return tuple(() for _ in problem.groups), tuple(() for _ in problem.groups)
    s = next_positions(problem, bank, fpa)
    v = scan_value(problem, s)
    m, nc = scan_count(problem), n_cubes(problem)
    cubes, targets = [], []
    for g in range(v.shape[0]):
        idx = np.argsort(-v[g], kind="stable")[:m]
        cubes.append(tuple(sorted(int(i) for i in idx if i < nc)))
        targets.append(tuple(sorted(int(i - nc) for i in idx if i >= nc)))
    return tuple(cubes), tuple(targets)


# ----------------------------------------------------------------------------- the evaluator

def check_decision(problem: SatStepProblem, decision: SatDecision) -> None:
    """Raise ParameterError naming the violated constraint: (3.23), (3.24), (3.30), (3.31), index range."""
    ns, nc, nd = n_uavs(problem), n_cubes(problem), n_targets(problem)
    th, ps = max_angles(problem.params)
    bank, fpa = np.asarray(decision.bank, dtype=float), np.asarray(decision.fpa, dtype=float)
    if bank.shape != (ns,) or fpa.shape != (ns,):
        raise ParameterError(f"bank/fpa: shape must be ({ns},), got {bank.shape}/{fpa.shape}")
    if not (np.all(np.isfinite(bank)) and np.all(np.isfinite(fpa))):
        raise ParameterError("bank/fpa: must be finite")
    if np.any(np.abs(bank) > th + _TOL):
        raise ParameterError(f"bank: |ϑ| must be <= Θ = {problem.params.max_bank_deg}° (3.23)")
    if np.any(np.abs(fpa) > ps + _TOL):
        raise ParameterError(f"fpa: |ψ| must be <= Ψ = {problem.params.max_fpa_deg}° (3.24)")
    ng = len(problem.groups)
    if len(decision.scan_cubes) != ng or len(decision.scan_targets) != ng:
        raise ParameterError(f"scan_cubes/scan_targets: one scan set per group ({ng}) is required (3.31)")
    m = scan_count(problem)
    for g in range(ng):
        c, t = tuple(decision.scan_cubes[g]), tuple(decision.scan_targets[g])
        if any(int(i) != i or not 0 <= i < nc for i in c):
            raise ParameterError(f"scan_cubes[{g}]: indices must be in 0..{nc - 1}, got {c}")
        if any(int(i) != i or not 0 <= i < nd for i in t):
            raise ParameterError(f"scan_targets[{g}]: indices must be in 0..{nd - 1}, got {t}")
        if len(set(c)) != len(c) or len(set(t)) != len(t):
            raise ParameterError(f"group {g}: a cube or target is scanned twice (3.28)–(3.29) are 0/1")
        if not problem.scanning and (c or t):
            raise ParameterError(f"group {g}: scanning has not started, scan sets must be empty")
        if len(c) + len(t) != m:
            raise ParameterError(f"group {g}: scans {len(c) + len(t)} items, (3.30) requires exactly {m}")


def scan_arrays(problem: SatStepProblem, decision: SatDecision) -> tuple[np.ndarray, np.ndarray]:
    """α (n_groups, Nc) and β (n_groups, Nd) 0/1 arrays of a decision."""
    ng, nc, nd = len(problem.groups), n_cubes(problem), n_targets(problem)
    a, b = np.zeros((ng, nc)), np.zeros((ng, nd))
    for g in range(ng):
        a[g, list(decision.scan_cubes[g])] = 1.0
        b[g, list(decision.scan_targets[g])] = 1.0
    return a, b


def evaluate_batch(problem: SatStepProblem, bank: np.ndarray, fpa: np.ndarray, alpha: np.ndarray | None = None,
                   beta: np.ndarray | None = None) -> np.ndarray:
    """𝓕 (3.43) for a batch: bank, fpa (B, Ns); alpha (B, n_groups, Nc); beta (B, n_groups, Nd) → (B,).

    alpha/beta may be fractional (the CasADi twin's relaxation); they are ignored when
    ``problem.scanning`` is False.  No feasibility check (see :func:`check_decision`).
    """
    s = next_positions(problem, bank, fpa)
    f = centroid_term(problem, s) + penalties(problem, s)  # w_o G_o (3.34) + bᵀP (3.43)
    if problem.scanning:
        v = scan_value(problem, s)
        nc = n_cubes(problem)
        f = f + (np.asarray(alpha, dtype=float) * v[..., :nc]).sum((-1, -2))  # w_c G_c (3.35)
        if v.shape[-1] > nc:
            f = f + (np.asarray(beta, dtype=float) * v[..., nc:]).sum((-1, -2))  # w_d G_d (3.36)
    return f


def evaluate(problem: SatStepProblem, decision: SatDecision) -> float:
    """THE evaluator: 𝓕(k) (3.43) of a checked decision."""
    check_decision(problem, decision)
    a, b = scan_arrays(problem, decision)
    return float(evaluate_batch(problem, np.asarray(decision.bank)[None], np.asarray(decision.fpa)[None],
                                a[None], b[None])[0])


# ----------------------------------------------------------------------------- CasADi twin

def casadi_expression(bank: casadi.SX | casadi.MX | casadi.DM, fpa: casadi.SX | casadi.MX | casadi.DM,
                      alpha: casadi.SX | casadi.MX | casadi.DM, beta: casadi.SX | casadi.MX | casadi.DM, data: dict,
                      params: SatParams, groups: Sequence[Sequence[int]],
                      scanning: bool) -> casadi.SX | casadi.MX | casadi.DM:
    """𝓕 (3.43) as a CasADi expression of controls, scan bits and step data (numeric or symbolic).

    ``data``: pos0 (Ns×3 rows), head0 (Ns), centroid (3), cubes (Nc×3), targets (Nd×3), delta (Nc),
    rho (Nd), weights (3) — each indexable as ``data[key][i]`` / ``data[key][i, j]``.
    """
    import casadi as ca

    from airsurv_opt.estimation import kinematics_casadi as kc

    p = params
    if p.s1.clutter_density or p.s2.clutter_density:
        raise ParameterError("casadi_objective: clutter_density must be 0 (IRM Q = P_d)")
    ns = bank.shape[0]
    nc = data["cubes"].shape[0]
    nd = data["targets"].shape[0]
    pos0, head0 = data["pos0"], data["head0"]
    s = [kc.step(ca.vertcat(pos0[i, 0], pos0[i, 1], pos0[i, 2]), head0[i], bank[i], fpa[i],
                 p.speed_m_s, p.dt_s, p.g_m_s2)[0] for i in range(ns)]  # (3.20)–(3.22)

    def trace(si, pt, sm: SensorModel):  # Q(P_d) tr(Hᵀ Σ⁻¹ H)  (3.25)–(3.27)
        dx, dy, dz = pt[0] - si[0], pt[1] - si[1], pt[2] - si[2]
        rho2 = dx**2 + dy**2
        d2 = rho2 + dz**2
        tr = 1.0 / (rho2 * sm.sigma_angle_rad**2) + 1.0 / (d2 * sm.sigma_angle_rad**2)
        if sm.kind == "radar":
            tr = tr + 1.0 / sm.sigma_range_m**2
        pd = sm.pd_max / (1.0 + ca.exp((ca.sqrt(d2) - sm.pd_r50_m) / sm.pd_width_m))
        return pd * tr

    w, cen = data["weights"], data["centroid"]
    cen3 = ca.vertcat(cen[0], cen[1], cen[2])
    f = w[0] * sum(trace(s[i], cen3, p.s1) for i in range(ns))  # w_o G_o (3.34)
    if scanning:
        cubes, tg, delta, rho = data["cubes"], data["targets"], data["delta"], data["rho"]
        for g, members in enumerate(groups):
            for tau in range(nc):
                pt = [cubes[tau, 0], cubes[tau, 1], cubes[tau, 2]]
                f = f + alpha[g * nc + tau] * w[1] * delta[tau] * sum(trace(s[i], pt, p.s2) for i in members)  # (3.35)
            for t in range(nd):
                pt = [tg[t, 0], tg[t, 1], tg[t, 2]]
                f = f + beta[g * nd + t] * w[2] * rho[t] * sum(trace(s[i], pt, p.s2) for i in members)  # (3.36)
    u, b = p.penalty_u, p.b
    pen = [0, 0, 0, 0]
    for i in range(ns):
        pen[0] += -u * (ca.fmax(p.h_min_m - s[i][2], 0) + ca.fmax(s[i][2] - p.h_max_m, 0))  # (3.39)
        pen[1] += -u * ca.fmax(p.d_centroid_min_m - ca.norm_2(s[i] - cen3), 0)  # (3.40)
        for j in range(ns):
            if i != j:
                dij = ca.norm_2(s[i] - s[j])
                pen[2] += -u * ca.fmax(p.d_ss_min_m - dij, 0)  # (3.41)
                if np.isfinite(p.d_ss_max_m):
                    pen[3] += -u * ca.fmax(dij - p.d_ss_max_m, 0)  # (3.42)
    return f + sum(b[q] * pen[q] for q in range(4) if b[q])  # (3.43)


def problem_data(problem: SatStepProblem) -> dict:
    """The numeric step data of :func:`casadi_expression`."""
    return {"pos0": np.asarray(problem.uav_pos, dtype=float), "head0": np.asarray(problem.uav_heading, dtype=float),
            "centroid": np.asarray(problem.centroid_pred, dtype=float).reshape(3),
            "cubes": np.asarray(problem.cube_centers_pred, dtype=float).reshape(-1, 3), "targets": _targets(problem),
            "delta": np.asarray(problem.cube_importance, dtype=float),
            "rho": np.asarray(problem.target_importance, dtype=float).reshape(-1),
            "weights": np.asarray(problem.weights, dtype=float)}


def casadi_objective(problem: SatStepProblem) -> casadi.Function:
    """casadi.Function F(bank (Ns), fpa (Ns), alpha (n_groups·Nc), beta (n_groups·Nd)) → 𝓕 (3.43).

    alpha/beta are continuous (row-major per group); the twin of :func:`evaluate_batch`
    (``tests/test_sat_objective.py`` checks agreement and gradients).  max(·, 0) of the
    penalties is ``fmax``.  Supports clutter-free IRM (Q = P_d) only.
    """
    import casadi as ca

    ns, nc, nd, ng = n_uavs(problem), n_cubes(problem), n_targets(problem), len(problem.groups)
    bank, fpa = ca.SX.sym("bank", ns), ca.SX.sym("fpa", ns)
    alpha, beta = ca.SX.sym("alpha", ng * nc), ca.SX.sym("beta", ng * nd)
    f = casadi_expression(bank, fpa, alpha, beta, problem_data(problem), problem.params, problem.groups,
                          problem.scanning)
    return ca.Function("sat_F", [bank, fpa, alpha, beta], [f], ["bank", "fpa", "alpha", "beta"], ["F"])


# ----------------------------------------------------------------------------- sample problems

def _cube_grid(centroid, n: int, edge: float = 150.0, shape=(7, 3, 2)) -> np.ndarray:
    ix, iy, iz = [(np.arange(k) - (k - 1) / 2) * edge for k in shape]
    g = np.stack(np.meshgrid(ix, iy, iz, indexing="ij"), -1).reshape(-1, 3)
    return np.asarray(centroid, dtype=float) + g[:n]


_STARTS = np.array([[-1500.0, 1200.0, 660.0], [-1500.0, -1200.0, 660.0],
                    [-2500.0, 0.0, 900.0], [-1500.0, 0.0, 1500.0]])


def sample_problem(rng: np.random.Generator, n_cubes: int = 42, n_targets: int = 1, *, n_uavs: int = 2,
                   groups: Sequence[Sequence[int]] | None = None, scanning: bool = True,
                   params: SatParams | None = None, p_near: float = 0.25) -> SatStepProblem:
    """A §3.7-like step: a 7×3×2 grid of 150 m cubes (first ``n_cubes``) around a random centroid,
    UAVs near [−1500, ±1200, 660] m heading roughly east (chosen for tests and measurements).

    Sometimes (probability ``p_near`` per UAV each) a UAV is placed just outside the 1000 m centroid
    distance or just above the 500 m floor, so that the penalties (3.39)–(3.40) can bind.
    Weights are w/Ḡ (3.44) with w ~ U(0.2, 1) and Ḡ of (3.45)–(3.47) at the current positions
    (a random previous scan set of M items for Ḡ_c).
    """
    params = params or SatParams()
    if not 1 <= n_uavs <= len(_STARTS):
        raise ParameterError(f"n_uavs must be in 1..{len(_STARTS)}")
    if not 1 <= n_cubes <= 42:
        raise ParameterError("n_cubes must be in 1..42")
    centroid = rng.uniform([-200.0, -100.0, -20.0], [200.0, 100.0, 20.0])
    vel = np.array([36.0 * params.dt_s, 0.0, 0.0])  # the space moves east at 36 m/s (§3.7)
    cen_pred = centroid + vel
    pos = _STARTS[:n_uavs] + rng.normal(0.0, [200.0, 200.0, 40.0], (n_uavs, 3))
    heading = rng.uniform(-0.6, 0.6, n_uavs)
    for i in range(n_uavs):
        if rng.random() < p_near:  # just above the altitude floor (3.15)
            pos[i, 2] = params.h_min_m + rng.uniform(1.0, 12.0)
        if rng.random() < p_near:  # just outside the predicted-centroid distance (3.17)
            hz = pos[i, :2] - cen_pred[:2]
            dz = pos[i, 2] - cen_pred[2]
            rad = np.sqrt(max((params.d_centroid_min_m + rng.uniform(5.0, 150.0)) ** 2 - dz**2, 1.0))
            pos[i, :2] = cen_pred[:2] + hz / np.linalg.norm(hz) * rad
            heading[i] = np.arctan2(-hz[1], -hz[0]) + rng.choice([-1, 1]) * rng.uniform(0.6, 1.6)  # roughly tangential
    cubes = _cube_grid(cen_pred, n_cubes)
    half = np.array([525.0, 225.0, 150.0])
    tg = cen_pred + rng.uniform(-half, half, (n_targets, 3))
    delta = rng.uniform(0.0, 1.0, n_cubes) * (rng.random(n_cubes) > 0.2)
    rho = rng.uniform(0.5, 1.0, n_targets)
    groups = tuple(tuple(g) for g in groups) if groups is not None else (tuple(range(n_uavs)),)
    # Ḡ of (3.45)–(3.47) at the current positions
    g_o = information_traces(pos, centroid[None], "s1", params).sum()
    tc = information_traces(pos, _cube_grid(centroid, n_cubes), "s2", params)
    prev = rng.choice(n_cubes, size=min(params.scans_per_step, n_cubes), replace=False)
    g_c = (delta[prev] * tc[:, prev]).sum()
    g_c = g_c if g_c > 0 else tc.sum()
    w = rng.uniform(0.2, 1.0, 3)
    if n_targets:
        g_d = (rho * information_traces(pos, tg - vel, "s2", params)).sum()
        w_d = w[2] / g_d
    else:
        w_d = 0.0  # no target detected: weight 0 (§3.4.3)
    weights = np.array([w[0] / g_o, w[1] / g_c, w_d])
    return SatStepProblem(uav_pos=pos, uav_heading=heading, centroid_pred=cen_pred,
                          centroid_info=np.eye(3) / 20.0**2, cube_centers_pred=cubes,
                          cube_importance=delta, target_pred=tg.reshape(-1, 3), target_importance=rho,
                          weights=weights, groups=groups, params=params, scanning=scanning)
