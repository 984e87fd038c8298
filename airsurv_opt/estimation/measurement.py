"""Measurement models (4.14): active radar (range, azimuth, elevation) and passive AOA.

Azimuth θ = atan2(y − y_s, x − x_s) (3.3), elevation φ = asin((z − z_s)/d) (3.4), range
d = ‖p − s‖ (3.9); passive mode measures (θ, φ), active mode (d, θ, φ) (§4.3.3).
Angles are in a local level frame at the UAV (platform attitude is ignored, as in the
thesis's FIMs).  Everything broadcasts over leading batch axes.

Noise standard deviations are not given in Chapter 4; chosen here (module constants):
range 25 m, angles 20 mrad (≈ 1.15°) for both modes.  The angle value follows from the
12° beam of §4.6.1: monopulse accuracy ≈ θ_3dB / (k_m √(2 SNR)) with k_m ≈ 1.6 is 1.2°
at SNR = 13 dB, the SNR at which a radar detects with P_d ≈ 0.5–0.9 (P_fa ≈ 1e-6), i.e.
the operating range of the P_d law (4.33).  (A beamwidth/20 value, 10 mrad, is the accuracy
of a ≈ 20 dB return, for which (4.33)'s P_d of 0.1–0.9 is not consistent.)
The false-alarm density is likewise chosen here (see ``CLUTTER_DENSITY``).
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation.motion import pos_index

SIGMA_RANGE = 25.0  # m (chosen here)
SIGMA_ANGLE = 0.02  # rad (chosen here, see above), azimuth and elevation, active and passive

# §4.6 FOV
FOV_RANGE_MIN = 200.0  # m
FOV_RANGE_MAX = 120_000.0  # m
FOV_ELEVATION = np.deg2rad(80.0)  # |φ| ≤ 80°
FOV_BEARING = np.deg2rad(60.0)  # ±60° off the array face normal
# Array face normal: the thesis says only "one face of the phased array radar is used";
# we assume (chosen here) the face looks along the UAV heading χ, so bearing = θ − χ.

# False alarms: Poisson, uniform in measurement space over the FOV.  Chosen here:
# on average 10 false alarms per active scan in the whole FOV, i.e. density
# λ = 10 / V_FOV per (m · rad²) in (range, azimuth, elevation) space.
MEAN_FALSE_ALARMS = 10.0


def fov_volume(kind: str = "radar") -> float:
    """Measurement-space volume of the FOV: (m·rad²) for radar, (rad²) for AOA."""
    ang = (2 * FOV_BEARING) * (2 * FOV_ELEVATION)
    return ang * (FOV_RANGE_MAX - FOV_RANGE_MIN) if kind == "radar" else ang


CLUTTER_DENSITY = MEAN_FALSE_ALARMS / fov_volume("radar")  # per m·rad² (chosen here)


def wrap_angle(a: float | np.ndarray) -> np.ndarray:
    """Wrap to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


def _rel(pos, sensor):
    d = np.asarray(pos, dtype=float) - np.asarray(sensor, dtype=float)
    return d


def radar_h(pos: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """(d, θ, φ) of target positions ``pos`` (..., 3) from ``sensor`` (..., 3).  # (3.9) (3.3) (3.4)"""
    d = _rel(pos, sensor)
    rng = np.linalg.norm(d, axis=-1)  # (3.9)
    az = np.arctan2(d[..., 1], d[..., 0])  # (3.3)
    el = np.arcsin(np.clip(d[..., 2] / rng, -1.0, 1.0))  # (3.4)
    return np.stack([rng, az, el], axis=-1)


def aoa_h(pos: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """(θ, φ) passive AOA.  # (3.3) (3.4)"""
    return radar_h(pos, sensor)[..., 1:]


def radar_jacobian_pos(pos: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """∂(d, θ, φ)/∂p, shape (..., 3, 3)."""
    d = _rel(pos, sensor)
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    rho2 = dx**2 + dy**2
    rho = np.sqrt(rho2)
    r2 = rho2 + dz**2
    r = np.sqrt(r2)
    J = np.empty(d.shape[:-1] + (3, 3))
    J[..., 0, 0], J[..., 0, 1], J[..., 0, 2] = dx / r, dy / r, dz / r
    J[..., 1, 0], J[..., 1, 1], J[..., 1, 2] = -dy / rho2, dx / rho2, 0.0
    J[..., 2, 0] = -dx * dz / (r2 * rho)
    J[..., 2, 1] = -dy * dz / (r2 * rho)
    J[..., 2, 2] = rho / r2
    return J


def jacobian(kind: str, x: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """H = ∂h/∂x for a 6-D or 9-D state ``x`` (..., n): (..., m, n), m = 3 (radar) or 2 (aoa)."""
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    p = pos_index(n)
    Jp = radar_jacobian_pos(x[..., p], sensor)
    if kind == "aoa":
        Jp = Jp[..., 1:, :]
    elif kind != "radar":
        raise ParameterError(f"kind must be 'radar' or 'aoa', got {kind!r}")
    H = np.zeros(Jp.shape[:-1] + (n,))
    H[..., p] = Jp
    return H


def h(kind: str, x: np.ndarray, sensor: np.ndarray) -> np.ndarray:
    """Noise-free measurement of state(s) ``x`` (..., n)."""
    x = np.asarray(x, dtype=float)
    p = x[..., pos_index(x.shape[-1])]
    if kind == "radar":
        return radar_h(p, sensor)
    if kind == "aoa":
        return aoa_h(p, sensor)
    raise ParameterError(f"kind must be 'radar' or 'aoa', got {kind!r}")


def angle_mask(kind: str) -> np.ndarray:
    """Which measurement components are angles (azimuth needs wrapping)."""
    return np.array([False, True, False]) if kind == "radar" else np.array([True, False])


def noise_cov(kind: str, sigma_range: float = SIGMA_RANGE, sigma_angle: float = SIGMA_ANGLE) -> np.ndarray:
    """Σ_k of (4.14): diag(σ_d², σ_θ², σ_φ²) (radar) or diag(σ_θ², σ_φ²) (aoa)."""
    if sigma_range <= 0 or sigma_angle <= 0:
        raise ParameterError("sigma_range and sigma_angle must be > 0")
    if kind == "radar":
        return np.diag([sigma_range**2, sigma_angle**2, sigma_angle**2])
    if kind == "aoa":
        return np.diag([sigma_angle**2, sigma_angle**2])
    raise ParameterError(f"kind must be 'radar' or 'aoa', got {kind!r}")


def measure(kind: str, x: np.ndarray, sensor: np.ndarray, rng: np.random.Generator,
            R: np.ndarray | None = None) -> np.ndarray:
    """Noisy measurement z = h(x) + ω, ω ~ N(0, Σ).  # (4.14) (target-originated case)"""
    R = noise_cov(kind) if R is None else R
    z0 = h(kind, x, sensor)
    noise = rng.multivariate_normal(np.zeros(R.shape[0]), R, size=z0.shape[:-1], method="eigh")
    z = z0 + noise
    az = 1 if kind == "radar" else 0
    z[..., az] = wrap_angle(z[..., az])
    return z


def in_fov(pos: np.ndarray, sensor: np.ndarray, face_azimuth: float | np.ndarray) -> np.ndarray:
    """§4.6 FOV: 0.2–120 km range, |elevation| ≤ 80°, bearing within ±60° of the face normal.

    ``face_azimuth`` (...) is the array-face normal azimuth (the UAV heading, chosen here).
    """
    z = radar_h(pos, sensor)
    bearing = wrap_angle(z[..., 1] - np.asarray(face_azimuth))
    return ((z[..., 0] >= FOV_RANGE_MIN) & (z[..., 0] <= FOV_RANGE_MAX)
            & (np.abs(z[..., 2]) <= FOV_ELEVATION) & (np.abs(bearing) <= FOV_BEARING))


def false_alarms(rng: np.random.Generator, sensor_heading: float, kind: str = "radar",
                 density: float | None = None) -> np.ndarray:
    """False alarms of one scan (4.14), Poisson in number, uniform over the FOV in measurement space.

    ``density`` per unit measurement volume (m·rad² for radar, rad² for AOA); default gives
    ``MEAN_FALSE_ALARMS`` per scan.  Returns (m, 3) or (m, 2) measurements.
    """
    vol = fov_volume(kind)
    density = MEAN_FALSE_ALARMS / vol if density is None else density
    if density < 0:
        raise ParameterError(f"density must be >= 0, got {density}")
    m = rng.poisson(density * vol)
    az = wrap_angle(sensor_heading + rng.uniform(-FOV_BEARING, FOV_BEARING, m))
    el = rng.uniform(-FOV_ELEVATION, FOV_ELEVATION, m)
    if kind == "aoa":
        return np.stack([az, el], axis=-1)
    r = rng.uniform(FOV_RANGE_MIN, FOV_RANGE_MAX, m)
    return np.stack([r, az, el], axis=-1)
