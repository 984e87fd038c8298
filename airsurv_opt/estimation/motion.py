"""Target and jammer motion models: CV, CA, CT with process noise (4.13), jammer racetrack.

State ordering per axis (thesis §4.3 jammer state): 9-D ``[x, vx, ax, y, vy, ay, z, vz, az]``
for the IMM's common state, 6-D ``[x, vx, y, vy, z, vz]`` for CV-only use.
Process noise follows Bar-Shalom, Li & Kirubarajan (2001) §6.3: CV uses the discrete
white-noise acceleration (DWNA) model, CA the discrete Wiener-process acceleration
(DWPA) model; CT (known turn rate ω, horizontal plane) uses the CV noise.

In the 9-D embedding of CV and CT the acceleration components are reset to zero each
step; they keep a tiny variance ``ACC_FLOOR`` (chosen here) so that covariances stay
invertible for the PCRLB recursion (4.17).
"""

from __future__ import annotations

import numpy as np

from airsurv_opt.errors import ParameterError

ACC_FLOOR = 1e-6  # (m/s^2)^2, variance kept on acceleration states of CV/CT in 9-D (chosen here)

# Jammer racetrack (holding pattern) geometry: not given in the thesis or in the text of [4]
# as quoted; chosen here: 15 km straight legs, 3 km turn radius (≈ standard-rate turn at
# 168 m/s: ω = 168/3000 = 0.056 rad/s ≈ 3.2°/s).
RACETRACK_LEG = 15_000.0  # m (chosen here)
RACETRACK_RADIUS = 3_000.0  # m (chosen here)
JAMMER_SPEED = 168.0  # m/s, §4.6.1


def _block(axis_block: np.ndarray, nd: int = 3) -> np.ndarray:
    """Block-diagonal repetition of a per-axis matrix over x, y, z."""
    return np.kron(np.eye(nd), axis_block)


def pos_index(n: int) -> np.ndarray:
    """Indices of x, y, z in a 6-D or 9-D state."""
    if n == 9:
        return np.array([0, 3, 6])
    if n == 6:
        return np.array([0, 2, 4])
    raise ParameterError(f"state dimension n must be 6 or 9, got {n}")


def vel_index(n: int) -> np.ndarray:
    return pos_index(n) + 1


def cv(dt: float, q: float, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Constant velocity: (F, Q) with DWNA noise of acceleration variance ``q`` (m²/s⁴).  # (4.13)"""
    if dt <= 0:
        raise ParameterError(f"dt must be > 0, got {dt}")
    if q < 0:
        raise ParameterError(f"q must be >= 0, got {q}")
    f2 = np.array([[1.0, dt], [0.0, 1.0]])
    q2 = q * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
    if n == 6:
        return _block(f2), _block(q2)
    if n == 9:
        f3 = np.zeros((3, 3))
        f3[:2, :2] = f2
        q3 = np.zeros((3, 3))
        q3[:2, :2] = q2
        q3[2, 2] = ACC_FLOOR
        return _block(f3), _block(q3)
    raise ParameterError(f"n must be 6 or 9, got {n}")


def ca(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant acceleration (9-D): (F, Q) with DWPA noise of jerk-increment variance ``q``.  # (4.13)"""
    if dt <= 0:
        raise ParameterError(f"dt must be > 0, got {dt}")
    if q < 0:
        raise ParameterError(f"q must be >= 0, got {q}")
    f3 = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    g = np.array([dt**2 / 2, dt, 1.0])
    return _block(f3), _block(q * np.outer(g, g))


def ct(dt: float, q: float, omega: float, n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal coordinated turn with known turn rate ``omega`` (rad/s, >0 = counter-clockwise).

    x–y velocity rotates by ωT per step; z is CV.  Noise: CV (DWNA) noise on all axes.  # (4.13)
    """
    F, Q = cv(dt, q, n)
    p, v = pos_index(n), vel_index(n)
    w = omega * dt
    if abs(w) < 1e-9:
        return F, Q
    s, c = np.sin(w), np.cos(w)
    F = F.copy()
    F[p[0], v[0]], F[p[0], v[1]] = s / omega, -(1 - c) / omega
    F[p[1], v[0]], F[p[1], v[1]] = (1 - c) / omega, s / omega
    F[v[0], v[0]], F[v[0], v[1]] = c, -s
    F[v[1], v[0]], F[v[1], v[1]] = s, c
    return F, Q


def propagate_linear(x: np.ndarray, F: np.ndarray, Q: np.ndarray | None = None,
                     rng: np.random.Generator | None = None) -> np.ndarray:
    """x_{k+1} = F x_k + v_k  # (4.13); noise drawn from N(0, Q) when ``rng`` is given."""
    x = np.asarray(x, dtype=float)
    xn = x @ F.T
    if rng is not None and Q is not None:
        xn = xn + rng.multivariate_normal(np.zeros(F.shape[0]), Q, size=x.shape[:-1], method="eigh")
    return xn


def simulate(x0: np.ndarray, F: np.ndarray, Q: np.ndarray, steps: int, rng: np.random.Generator,
             n_runs: int | None = None) -> np.ndarray:
    """Truth trajectories of (4.13): returns (steps+1, n) or (n_runs, steps+1, n)."""
    x0 = np.asarray(x0, dtype=float)
    shape = () if n_runs is None else (n_runs,)
    x = np.broadcast_to(x0, shape + x0.shape[-1:]).copy()
    out = [x]
    for _ in range(steps):
        x = propagate_linear(x, F, Q, rng)
        out.append(x)
    return np.stack(out, axis=-2)


# ---------------------------------------------------------------- jammer racetrack
def racetrack(t: float | np.ndarray, start: np.ndarray, speed: float = JAMMER_SPEED, heading0: float = np.pi / 2,
              clockwise: bool = True, leg: float = RACETRACK_LEG, radius: float = RACETRACK_RADIUS) -> np.ndarray:
    """Jammer oval (race-course) holding pattern, constant altitude and speed.

    The pattern begins at ``start`` (3,) at the beginning of a straight leg flown with
    heading ``heading0`` (rad from +x counter-clockwise; default north, chosen here), then a
    half-circle turn of ``radius`` (clockwise or counter-clockwise), the return leg, the
    second half-circle.  ``t`` (N,) seconds.  Returns 9-D per-axis states (N, 9): position,
    velocity and (centripetal) acceleration, so that the IMM and the PCRLB can use them.
    """
    if speed <= 0 or leg < 0 or radius <= 0:
        raise ParameterError("racetrack: speed and radius must be > 0 and leg >= 0")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    start = np.asarray(start, dtype=float)
    sgn = -1.0 if clockwise else 1.0  # turn direction (+1 = left/counter-clockwise)
    per = 2 * leg + 2 * np.pi * radius
    s = np.mod(speed * t, per)
    u = np.array([np.cos(heading0), np.sin(heading0)])  # leg direction
    nrm = sgn * np.array([-u[1], u[0]])  # toward the turn centre
    p0 = start[:2]
    arc = np.pi * radius
    pos = np.empty((t.size, 2))
    vel = np.empty((t.size, 2))
    acc = np.zeros((t.size, 2))
    # segment 1: first leg
    m = s < leg
    pos[m] = p0 + np.outer(s[m], u)
    vel[m] = speed * u
    # segment 2: first turn, centre c1
    c1 = p0 + leg * u + radius * nrm
    m2 = (s >= leg) & (s < leg + arc)
    a = (s[m2] - leg) / radius  # angle turned
    r0 = -nrm  # from centre to the point where the turn starts
    rot = lambda vec, ang: np.stack([vec[0] * np.cos(sgn * ang) - vec[1] * np.sin(sgn * ang),
                                     vec[0] * np.sin(sgn * ang) + vec[1] * np.cos(sgn * ang)], axis=-1)
    rv = rot(r0, a)
    pos[m2] = c1 + radius * rv
    vel[m2] = speed * rot(u, a)
    acc[m2] = -(speed**2 / radius) * rv
    # segment 3: return leg
    m3 = (s >= leg + arc) & (s < 2 * leg + arc)
    p2 = p0 + leg * u + 2 * radius * nrm
    pos[m3] = p2 - np.outer(s[m3] - leg - arc, u)
    vel[m3] = -speed * u
    # segment 4: second turn, centre c2
    c2 = p0 + radius * nrm
    m4 = s >= 2 * leg + arc
    a = (s[m4] - 2 * leg - arc) / radius
    rv = rot(nrm, a)
    pos[m4] = c2 + radius * rv
    vel[m4] = speed * rot(-u, a)
    acc[m4] = -(speed**2 / radius) * rv
    out = np.zeros((t.size, 9))
    out[:, 0], out[:, 1], out[:, 2] = pos[:, 0], vel[:, 0], acc[:, 0]
    out[:, 3], out[:, 4], out[:, 5] = pos[:, 1], vel[:, 1], acc[:, 1]
    out[:, 6] = start[2]
    return out
