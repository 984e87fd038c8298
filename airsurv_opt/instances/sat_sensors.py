"""Sensors S1 and S2 of the §3.7 search-and-track scenario: noise, detection probability, IRM.

* S1 — radar (range, azimuth, elevation), tracks the search-space centroid (3.25).
* S2 — passive sensor (azimuth, elevation), scans cubes and detected targets (3.26)–(3.27).

Values the thesis does not state (all "not stated; chosen"):

* noise standard deviations: S1 σ_d = 10 m, σ_θ = σ_φ = 1°; S2 σ_θ = σ_φ = 0.5°;
* detection probability vs range (Fig. 3.23 not reproduced in the text; chosen): a smooth,
  strictly decreasing logistic law P_d(r) = p_max / (1 + exp((r − r_50)/w)) with
  S1: p_max = 0.99, r_50 = 5000 m, w = 800 m  (0.978 at 1.5 km, 0.86 at 3.5 km);
  S2: p_max = 0.95, r_50 = 3000 m, w = 500 m  (0.905 at 1.5 km, 0.69 at 2.5 km);
* clutter density of the information reduction matrix: 0 (no clutter) for both sensors,
  so the IRM of (3.25)–(3.27) is the scalar r = P_d exactly (Niu–Willett–Bar-Shalom; the
  λ' = 0 row of ``estimation.irf``).  A positive density is accepted and goes through
  ``estimation.irf.irf`` (r(P_d, λ') interpolated, nondecreasing in P_d).

The scalar IRM multiplies the position information Hᵀ Σ⁻¹ H (``estimation.pcrlb.
position_information``), whose trace has the closed form used by the objective:
tr = 1/(ρ² σ_θ²) + 1/(d² σ_φ²) [+ 1/σ_d²], ρ the horizontal and d the 3-D distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import irf as irf_mod


@dataclass(frozen=True)
class SensorModel:
    """One sensor type: measurement kind, noise, P_d(range) law, clutter density."""

    kind: str  # "radar" (d, θ, φ) or "aoa" (θ, φ)
    sigma_range_m: float  # range noise std (radar only; ignored for aoa)
    sigma_angle_rad: float  # azimuth and elevation noise std
    pd_max: float  # p_max of the logistic P_d law
    pd_r50_m: float  # range where P_d = p_max / 2
    pd_width_m: float  # logistic width
    clutter_density: float = 0.0  # per unit measurement volume (not stated; chosen: 0)

    def __post_init__(self):
        if self.kind not in ("radar", "aoa"):
            raise ParameterError(f"kind must be 'radar' or 'aoa', got {self.kind!r}")
        for name in ("sigma_angle_rad", "pd_width_m"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"{name} must be > 0")
        if self.kind == "radar" and not self.sigma_range_m > 0:
            raise ParameterError("sigma_range_m must be > 0 for a radar")
        if not 0 < self.pd_max <= 1:
            raise ParameterError("pd_max must be in (0, 1]")
        if self.clutter_density < 0:
            raise ParameterError("clutter_density must be >= 0")

    @property
    def nz(self) -> int:
        return 3 if self.kind == "radar" else 2

    def noise_cov(self) -> np.ndarray:
        """Σ_{k,1} (radar) or Σ_{k,2} (aoa) of (3.25)–(3.27)."""
        a2 = self.sigma_angle_rad**2
        if self.kind == "radar":
            return np.diag([self.sigma_range_m**2, a2, a2])
        return np.diag([a2, a2])

    def pd(self, range_m: float | np.ndarray) -> np.ndarray:
        """P_d(r): Fig. 3.23 not reproduced in the text; chosen logistic law (module doc)."""
        r = np.asarray(range_m, dtype=float)
        return self.pd_max / (1.0 + np.exp((r - self.pd_r50_m) / self.pd_width_m))

    def irm(self, pd: float | np.ndarray) -> np.ndarray:
        """Scalar information reduction factor Q of (3.25)–(3.27) for detection probability ``pd``."""
        pd = np.asarray(pd, dtype=float)
        if self.clutter_density == 0.0:
            return pd  # r(P_d, 0) = P_d exactly
        lam_w = irf_mod.whitened_density(self.clutter_density, self.noise_cov())
        return irf_mod.irf(pd, lam_w, self.nz)


# §3.7: S1 radar, S2 passive (noise and P_d not stated; chosen, see module doc)
S1 = SensorModel(kind="radar", sigma_range_m=10.0, sigma_angle_rad=float(np.deg2rad(1.0)),
                 pd_max=0.99, pd_r50_m=5000.0, pd_width_m=800.0)
S2 = SensorModel(kind="aoa", sigma_range_m=float("nan"), sigma_angle_rad=float(np.deg2rad(0.5)),
                 pd_max=0.95, pd_r50_m=3000.0, pd_width_m=500.0)


def pd_s1(range_m: float | np.ndarray, sensor: SensorModel = S1) -> np.ndarray:
    """Detection probability of S1 vs range (Fig. 3.23 not reproduced in the text; chosen)."""
    return sensor.pd(range_m)


def pd_s2(range_m: float | np.ndarray, sensor: SensorModel = S2) -> np.ndarray:
    """Detection probability of S2 vs range (Fig. 3.23 not reproduced in the text; chosen)."""
    return sensor.pd(range_m)


def noise_cov_s1(sensor: SensorModel = S1) -> np.ndarray:
    """Σ_{k,1} of (3.25): S1's (range, azimuth, elevation) noise covariance."""
    return sensor.noise_cov()


def noise_cov_s2(sensor: SensorModel = S2) -> np.ndarray:
    """Σ_{k,2} of (3.26)–(3.27): S2's (azimuth, elevation) noise covariance."""
    return sensor.noise_cov()
