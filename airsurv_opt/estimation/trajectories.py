"""Maneuvering target trajectories "in the spirit of" the radar benchmark [4] of Chapter 4.

The thesis uses "two target trajectories in the benchmark [4]" (§4.6.2, Fig. 4.4) but does
not give them, and the benchmark's own tables are not part of the spec.  The trajectories
below are **chosen here** to be plausible for that benchmark: airliner / fighter-like
speeds (200–300 m/s), constant-altitude legs joined by coordinated turns of 2–5 g and a
longitudinal acceleration, lasting 150–190 s at T = 1 s, placed in the §4.6.2 geometry
(UAVs start near y = 50 km heading south, jammers at y = −20 km).  They are data, not
results: change them here and say so.

Each trajectory is a start state and a list of segments:
``("cv", duration_s)``, ``("ct", duration_s, load_factor_g, +1 left / −1 right)``,
``("ca", duration_s, tangential_accel_m_s2)``; altitude rate is held from the start state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation.kinematics import G

TARGET_TRAJECTORIES: dict[str, dict] = {
    # §4.6.2 target 1: enters from the north-west, one 3 g left turn, one 4 g right turn.
    "benchmark-like-1": {
        "description": "chosen here: 250 m/s at 3 km altitude, 3 g left and 4 g right turns",
        "start": {"pos": [45_000.0, 30_000.0, 3_000.0], "speed": 250.0, "heading_deg": -60.0, "climb": 0.0},
        "segments": [("cv", 40.0), ("ct", 25.0, 3.0, +1), ("cv", 35.0), ("ct", 20.0, 4.0, -1), ("cv", 40.0)],
    },
    # §4.6.2 target 2: faster, accelerates, then a hard 5 g turn and a 2 g turn back.
    "benchmark-like-2": {
        "description": "chosen here: 280 m/s at 4 km altitude, 10 s of +5 m/s^2, 5 g right and 2 g left turns",
        "start": {"pos": [70_000.0, 25_000.0, 4_000.0], "speed": 280.0, "heading_deg": -120.0, "climb": 0.0},
        "segments": [("cv", 30.0), ("ca", 10.0, 5.0), ("ct", 15.0, 5.0, -1), ("cv", 40.0), ("ct", 30.0, 2.0, +1),
                     ("cv", 55.0)],
    },
    # §4.6.1 target: constant velocity, east, 150 m/s (this one is given by the thesis).
    "thesis-4.6.1": {
        "description": "given in §4.6.1: start [0, 0, 2000] m, east at 150 m/s",
        "start": {"pos": [0.0, 0.0, 2_000.0], "speed": 150.0, "heading_deg": 0.0, "climb": 0.0},
        "segments": [("cv", 200.0)],
    },
}


def generate(name_or_spec: str | dict[str, Any], dt: float = 1.0) -> np.ndarray:
    """Sampled truth (N, 9) per-axis state [x, vx, ax, y, vy, ay, z, vz, az] every ``dt`` s.

    Turns and accelerations are integrated exactly (closed form) within each step.
    """
    spec = TARGET_TRAJECTORIES[name_or_spec] if isinstance(name_or_spec, str) else name_or_spec
    if dt <= 0:
        raise ParameterError(f"dt must be > 0, got {dt}")
    st = spec["start"]
    p = np.array(st["pos"], dtype=float)
    speed = float(st["speed"])
    chi = np.deg2rad(st["heading_deg"])
    vz = float(st.get("climb", 0.0))
    rows = []

    def record(omega: float, along: float):
        v = np.array([speed * np.cos(chi), speed * np.sin(chi)])
        a = omega * np.array([-v[1], v[0]]) + along * np.array([np.cos(chi), np.sin(chi)])
        rows.append([p[0], v[0], a[0], p[1], v[1], a[1], p[2], vz, 0.0])

    for seg in spec["segments"]:
        kind, dur = seg[0], float(seg[1])
        n = round(dur / dt)
        for _ in range(n):
            if kind == "cv":
                omega, along = 0.0, 0.0
            elif kind == "ct":
                omega, along = seg[3] * seg[2] * G / speed, 0.0  # ω = n g / V
            elif kind == "ca":
                omega, along = 0.0, float(seg[2])
            else:
                raise ParameterError(f"segment kind must be cv, ct or ca, got {kind!r}")
            record(omega, along)
            if omega != 0.0:
                w = omega * dt
                p[0] += speed / omega * (np.sin(chi + w) - np.sin(chi))
                p[1] += speed / omega * (np.cos(chi) - np.cos(chi + w))
                chi += w
            else:
                dist = speed * dt + 0.5 * along * dt**2
                p[0] += dist * np.cos(chi)
                p[1] += dist * np.sin(chi)
                speed += along * dt
            p[2] += vz * dt
    record(0.0, 0.0)
    return np.array(rows)
