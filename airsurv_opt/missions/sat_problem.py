"""The per-step decision problem of joint path planning and scanning (thesis §3.4.3, (3.38)/(3.43)).

This module is the contract between the search-and-track mission simulation
(``missions/search_track.py``), which builds one ``SatStepProblem`` per step, and
the decision makers (``solve/sat_exact.py``, ``heuristics/ga_sat.py``, the
baselines), which return one ``SatDecision``. Fields may be added (with defaults);
existing ones keep their meaning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.missions.sat_sensors import S1, S2, SensorModel


@dataclass(frozen=True)
class SatParams:
    """Fixed parameters of the §3.7 scenario (values the thesis states, others chosen and said so)."""

    speed: float = 50.0  # m/s, V of §3.7
    dt: float = 1.0  # s, T (not stated in §3.7; chosen: 1 s like §4.6)
    max_bank_deg: float = 30.0  # Θ (3.23), §3.7
    max_fpa_deg: float = 12.0  # Ψ (3.24), §3.7
    h_min: float = 500.0  # m, (3.15), §3.7
    h_max: float = 5000.0  # m, (3.15), §3.7
    d_target_min: float = 1000.0  # m, d_{s-p} of (3.17): UAV-to-centroid, §3.7
    d_ss_min: float = 200.0  # m, (3.18), §3.7
    d_ss_max: float = float("inf")  # m, (3.19); §3.7 enforces b4 = 1 but states no value
    b: tuple[int, int, int, int] = (1, 1, 1, 1)  # constraint switches of (3.43), §3.7
    penalty_u: float = 1e6  # 𝒰 of (3.39)–(3.42) (not stated; chosen)
    scan_m: int = 6  # M of (3.30), §3.7
    s1: SensorModel = S1  # radar on the centroid (3.25); noise / P_d not stated; chosen (sat_sensors)
    s2: SensorModel = S2  # passive scanner (3.26)–(3.27); noise / P_d not stated; chosen (sat_sensors)
    g: float = 9.80665  # m/s², g of (3.20)


@dataclass(frozen=True)
class SatStepProblem:
    """Everything the decision at step k needs: states at k, predictions for k+1.

    Arrays are float; shapes use Ns UAVs, Nc cubes, Nd detected targets.
    """

    uav_pos: np.ndarray  # (Ns, 3) UAV positions s_i(k)
    uav_heading: np.ndarray  # (Ns,) headings χ_i(k), rad
    centroid_pred: np.ndarray  # (3,) predicted search-space centroid at k+1
    centroid_info: np.ndarray  # (3, 3) current position information (inverse covariance) of the centroid
    cube_centers_pred: np.ndarray  # (Nc, 3) predicted cube centres at k+1
    cube_importance: np.ndarray  # (Nc,) δ_τ(k) (3.33)
    target_pred: np.ndarray  # (Nd, 3) predicted detected-target positions at k+1 (Nd may be 0)
    target_importance: np.ndarray  # (Nd,) ρ_t(k)
    weights: np.ndarray  # (3,) w(k) of (3.44), already divided by Ḡ_o, Ḡ_c, Ḡ_d
    groups: tuple[tuple[int, ...], ...]  # UAV indices per group; (3.31) ties scans within a group
    params: SatParams = field(default_factory=SatParams)
    scanning: bool = True  # False before the start rule fires: only the centroid term counts


@dataclass(frozen=True)
class SatDecision:
    """Controls for step k → k+1 and the scan set per group (3.28)–(3.31)."""

    bank: np.ndarray  # (Ns,) ϑ_i(k), rad, |ϑ| ≤ Θ
    fpa: np.ndarray  # (Ns,) ψ_i(k), rad, |ψ| ≤ Ψ
    scan_cubes: tuple[tuple[int, ...], ...]  # per group: indices of scanned cubes (α = 1)
    scan_targets: tuple[tuple[int, ...], ...]  # per group: indices of scanned detected targets (β = 1)
    objective: float = float("nan")  # 𝓕(k) (3.43) as evaluated by the one objective function
    bound: float = float("nan")  # certified upper bound on max 𝓕(k) (exact solver only)
    status: str = ""  # decision maker's verdict, e.g. "optimal" (gap ≤ tol), "time_limit", "heuristic"
    solve_time: float = float("nan")  # s, wall-clock time of the decision
    nodes: int = 0  # boxes scored (exact solver) or fitness evaluations (GA)
