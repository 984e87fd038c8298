"""UAV 3D discrete-time airplane model of §4.3.1 (identical to §3.4.2), vectorized.

The §3.4.2 model (3.20)–(3.24) is the same model as (4.2)–(4.6) with other index
names; the only difference is that Chapter 3 adds no flyable-region constraints,
so (4.7)–(4.12) below are the Chapter 4 additions.

Heading χ is measured from the x axis (east) counter-clockwise, as (4.4) implies
(for κ → 0 the step is V T cos ψ [cos χ, sin χ, tan ψ]).  All angles in radians.

§4.6 gives "maximum bank angle 30°/s, maximum flight path angle 15°/s": we read
these as the angle bounds Θ = 30° and Ψ = 15° of (4.5)–(4.6) (the model has no
rate state), and V = 150 m/s, T = 1 s.
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.errors import ParameterError

G = 9.80665  # m/s^2, standard gravity (g of (4.2))
SPEED = 150.0  # m/s, V of §4.6
DT = 1.0  # s, T of §4.6
MAX_BANK = np.deg2rad(30.0)  # Θ of (4.5), §4.6
MAX_FPA = np.deg2rad(15.0)  # Ψ of (4.6), §4.6
H_MIN = 200.0  # m, (4.7), §4.6
H_MAX = 6000.0  # m, (4.8), §4.6
D_UAV_TARGET_MIN = 500.0  # m, d_S^Q of (4.9), §4.6
D_UAV_JAMMER_MIN = 600.0  # m, d_S^J of (4.10), §4.6
D_UAV_UAV_MIN = 200.0  # m, d_SS^min of (4.11), §4.6
D_UAV_UAV_MAX = 10_000.0  # m, d_SS^max of (4.12), §4.6


def _check_positive(name: str, value: float) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")


def kappa(bank: float | np.ndarray, speed: float = SPEED, dt: float = DT, g: float = G) -> np.ndarray:
    """κ = g T tan(ϑ) / V.  # (4.3)"""
    return g * dt * np.tan(bank) / speed  # (4.3)


def _sin_over(k):
    """sin(κ)/κ, exact at κ = 0."""
    return np.sinc(k / np.pi)


def _one_minus_cos_over(k):
    """(1 − cos κ)/κ = (κ/2)·(sin(κ/2)/(κ/2))², exact at κ = 0."""
    return 0.5 * k * np.sinc(k / (2 * np.pi)) ** 2


def step(pos: np.ndarray, heading: float | np.ndarray, bank: float | np.ndarray, fpa: float | np.ndarray,
         speed: float = SPEED, dt: float = DT, g: float = G) -> tuple[np.ndarray, np.ndarray]:
    """One step of (4.2)–(4.4) for arrays broadcasting together.

    ``pos`` (..., 3) m, ``heading``, ``bank``, ``fpa`` (...) rad.
    Returns ``(pos_next (..., 3), heading_next (...))``.
    """
    pos = np.asarray(pos, dtype=float)
    k = kappa(bank, speed, dt, g)  # (4.3)
    chi = np.asarray(heading, dtype=float)
    vt_cos = speed * dt * np.cos(fpa)
    s1, c1 = _sin_over(k), _one_minus_cos_over(k)
    sc, cc = np.sin(chi), np.cos(chi)
    # (4.4): VT/κ [sin(κ+χ) − sin χ] = VT [cos χ sin κ/κ − sin χ (1−cos κ)/κ]
    dx = vt_cos * (cc * s1 - sc * c1)
    # (4.4): VT/κ [cos χ − cos(κ+χ)] = VT [sin χ sin κ/κ + cos χ (1−cos κ)/κ]
    dy = vt_cos * (sc * s1 + cc * c1)
    dz = speed * dt * np.sin(fpa) * np.ones_like(dx)  # (4.4)
    new_pos = pos + np.stack([dx, dy, dz], axis=-1)
    new_heading = k + chi  # (4.2)
    return new_pos, new_heading


def check_controls(bank: float | np.ndarray, fpa: float | np.ndarray, max_bank: float = MAX_BANK,
                   max_fpa: float = MAX_FPA) -> None:
    """Raise ParameterError when a control violates (4.5) or (4.6)."""
    if np.any(np.abs(bank) > max_bank + 1e-12):  # (4.5)
        raise ParameterError(f"bank: |ϑ| must be <= Θ = {max_bank:.6g} rad (4.5)")
    if np.any(np.abs(fpa) > max_fpa + 1e-12):  # (4.6)
        raise ParameterError(f"fpa: |ψ| must be <= Ψ = {max_fpa:.6g} rad (4.6)")


def propagate(pos0: np.ndarray, heading0: float | np.ndarray, bank: np.ndarray, fpa: np.ndarray,
              speed: float = SPEED, dt: float = DT, g: float = G, max_bank: float | None = MAX_BANK,
              max_fpa: float | None = MAX_FPA) -> tuple[np.ndarray, np.ndarray]:
    """Propagate a batch of control sequences through (4.2)–(4.4) in one vectorized call.

    ``pos0`` (U, 3) and ``heading0`` (U,) are the current UAV states; ``bank`` and ``fpa``
    are (C, U, H) (candidates × UAVs × horizon; any leading batch shape works).
    Returns ``pos`` (C, U, H, 3) — the waypoints after steps 1..H — and ``heading`` (C, U, H).
    Controls are checked against (4.5)–(4.6) unless the bound is None.
    """
    _check_positive("speed", speed)
    _check_positive("dt", dt)
    bank = np.asarray(bank, dtype=float)
    fpa = np.asarray(fpa, dtype=float)
    if bank.shape != fpa.shape:
        raise ParameterError(f"fpa: shape {fpa.shape} differs from bank shape {bank.shape}")
    if max_bank is not None and max_fpa is not None:
        check_controls(bank, fpa, max_bank, max_fpa)
    k = kappa(bank, speed, dt, g)  # (4.3)
    heading0 = np.asarray(heading0, dtype=float)
    # (4.2) telescoped: χ_{k+h} = χ_k + Σ κ; headings *before* each step
    chi_after = heading0[..., None] + np.cumsum(k, axis=-1)
    chi_before = chi_after - k
    vt_cos = speed * dt * np.cos(fpa)
    s1, c1 = _sin_over(k), _one_minus_cos_over(k)
    sc, cc = np.sin(chi_before), np.cos(chi_before)
    d = np.stack([vt_cos * (cc * s1 - sc * c1),  # (4.4)
                  vt_cos * (sc * s1 + cc * c1),  # (4.4)
                  speed * dt * np.sin(fpa)], axis=-1)  # (4.4)
    pos = np.asarray(pos0, dtype=float)[..., None, :] + np.cumsum(d, axis=-2)
    return pos, chi_after


def turn_radius(bank: float | np.ndarray, speed: float = SPEED, g: float = G) -> float | np.ndarray:
    """Horizontal radius of the coordinated turn flown at constant bank: V²/(g tan ϑ)."""
    return speed**2 / (g * np.tan(bank))


def pairwise_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """‖a_i − b_j‖ for a (..., A, 3), b (..., B, 3) → (..., A, B)."""
    return np.linalg.norm(np.asarray(a)[..., :, None, :] - np.asarray(b)[..., None, :, :], axis=-1)


def constraint_margins(uav_pos: np.ndarray, targets: np.ndarray | None = None, jammers: np.ndarray | None = None,
                       h_min: float = H_MIN, h_max: float = H_MAX, d_target: float = D_UAV_TARGET_MIN,
                       d_jammer: float = D_UAV_JAMMER_MIN, d_uav_min: float = D_UAV_UAV_MIN,
                       d_uav_max: float = D_UAV_UAV_MAX) -> dict[str, np.ndarray]:
    """Signed margins of the flyable-region constraints (≥ 0 means satisfied).

    ``uav_pos`` (..., U, 3); ``targets`` (..., Q, 3); ``jammers`` (..., J, 3), same leading shape.
    Returns a dict of arrays: ``alt_min`` (4.7), ``alt_max`` (4.8) (..., U); ``target`` (4.9)
    (..., U, Q); ``jammer`` (4.10) (..., U, J); ``uav_min`` (4.11) and ``uav_max`` (4.12)
    (..., U, U) with the diagonal set to +inf.
    """
    uav_pos = np.asarray(uav_pos, dtype=float)
    z = uav_pos[..., 2]
    out = {"alt_min": z - h_min,  # (4.7)
           "alt_max": h_max - z}  # (4.8)
    if targets is not None:
        out["target"] = pairwise_distances(uav_pos, targets) - d_target  # (4.9)
    if jammers is not None:
        out["jammer"] = pairwise_distances(uav_pos, jammers) - d_jammer  # (4.10)
    duu = pairwise_distances(uav_pos, uav_pos)
    n = uav_pos.shape[-2]
    eye = np.eye(n, dtype=bool)
    out["uav_min"] = np.where(eye, np.inf, duu - d_uav_min)  # (4.11)
    out["uav_max"] = np.where(eye, np.inf, d_uav_max - duu)  # (4.12)
    return out


def feasible(uav_pos: np.ndarray, targets: np.ndarray | None = None, jammers: np.ndarray | None = None,
             **kw: float) -> np.ndarray:
    """True where every constraint (4.7)–(4.12) holds; reduces over the last entity axes → (...)."""
    m = constraint_margins(uav_pos, targets, jammers, **kw)
    ok = (m["alt_min"] >= 0).all(-1) & (m["alt_max"] >= 0).all(-1)
    for key in ("target", "jammer", "uav_min", "uav_max"):
        if key in m:
            ok &= (m[key] >= 0).all(axis=(-1, -2))
    return ok
