"""The per-step decision problem of joint path planning and scanning (thesis §3.4.3, (3.38)/(3.43)).

The contract between the search-and-track mission simulation (``missions/search_track.py``),
which builds one ``SatStepProblem`` per step, and the decision makers (``solve/sat_exact.py``,
``heuristics/ga_sat.py``, the baselines): ``decide(problem, rng) -> StepResult``
(``airsurv_opt.result``) whose ``decision`` is a ``SatDecision``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.instances.sat import SatParams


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
