"""M-of-N track management (initiation, confirmation, deletion), P_d estimate, track-loss criterion.

Logic (values chosen here; the thesis cites logic-based track management [20] without
numbers):

* **Initiation** — a measurement not validated by any track starts a *tentative* track
  (``two_point_init`` builds position and velocity from two radar measurements).
* **Confirmation** — a tentative track with at least ``M_CONFIRM`` = 3 associations in its
  last ``N_CONFIRM`` = 4 *observable* scans becomes *confirmed*; a tentative track that can
  no longer reach M of N is deleted.
* **Deletion** — a confirmed track with fewer than ``M_KEEP`` = 1 association in its last
  ``N_KEEP`` = 5 observable scans (5 consecutive misses) is *deleted*.
* A scan is *observable* for a target track when the radar is in active mode and the
  predicted target is inside the FOV (§4.6); passive scans and out-of-FOV scans do not
  count for M-of-N (the radar could not have seen the target), but they do age the track.
* **P_d for the IRF** (§4.4.1): M_c/N_c, the fraction of associated scans among the last
  ``N_PD`` = 10 observable scans (the prior P_d until N_PD scans exist, blended linearly).

**Track-loss criteria.**  ``LossMonitor``: lost if (a) the logic above has deleted the track,
or (b) it has diverged — the squared Mahalanobis distance of the true position from the
track's position estimate, eᵀ P_pos⁻¹ e, exceeds ``LOSS_CHI2`` = χ²₃(0.9999) ≈ 21.1 on
``LOSS_STEPS`` = 3 consecutive steps.  (b) misses a coasting track whose covariance grows
without bound and flags confident tracks a few hundred metres off during a manoeuvre, so the
Chapter 4 tables use ``BeamLossMonitor`` instead (deletion, or the target off the beam pointed
at the estimate from every sensor — angle ≥ ρ1 or range error > 1.5 km — on 3 consecutive
steps).  A lost track is not revived; the tables' track-loss percentage is the share of Monte
Carlo runs in which the target's track is lost before the end of the run.

**P_d of the RHC's IRF** (§4.4.1): ``pd_frames`` = M_c/N_c over the last N_c = ``N_PD``
*frames* (every scan; passive or out-of-FOV frames are misses; observable frames the radar
estimated as jammed are left out).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from scipy.stats import chi2

from airsurv_opt.errors import ParameterError

M_CONFIRM, N_CONFIRM = 3, 4
M_KEEP, N_KEEP = 1, 5
N_PD = 10
LOSS_CHI2 = float(chi2.ppf(0.9999, 3))
LOSS_STEPS = 3


class TrackState(str, Enum):
    TENTATIVE = "tentative"
    CONFIRMED = "confirmed"
    DELETED = "deleted"


@dataclass
class TrackLogic:
    """M-of-N state machine of one track; call ``record`` once per scan."""

    m_confirm: int = M_CONFIRM
    n_confirm: int = N_CONFIRM
    m_keep: int = M_KEEP
    n_keep: int = N_KEEP
    n_pd: int = N_PD
    state: TrackState = TrackState.TENTATIVE
    history: deque = field(default_factory=lambda: deque(maxlen=64))  # observable scans only: True = associated
    age: int = 0
    frames: deque = field(default_factory=lambda: deque(maxlen=64))  # every scan: (associated, jammed)

    def __post_init__(self):
        if not (0 < self.m_confirm <= self.n_confirm and 0 < self.m_keep <= self.n_keep and self.n_pd > 0):
            raise ParameterError("m_confirm/n_confirm, m_keep/n_keep: need 0 < M <= N and n_pd > 0")

    def record(self, observable: bool, associated: bool, jammed: bool = False) -> TrackState:
        """Update with one scan's outcome; ``associated`` is ignored when not ``observable``.
        ``jammed``: the frame was (by the radar's own estimates) jammed — kept out of ``pd_frames``."""
        self.age += 1
        # a frame is left out of pd_frames only when the radar *looked* (observable) and was jammed; a passive
        # or out-of-FOV frame is a miss whatever the jamming (the radar did not illuminate the target)
        self.frames.append((bool(associated) and bool(observable) and self.state is not TrackState.DELETED,
                            bool(jammed) and bool(observable)))
        if self.state is TrackState.DELETED or not observable:
            return self.state
        self.history.append(bool(associated))
        h = list(self.history)
        if self.state is TrackState.TENTATIVE:
            last = h[-self.n_confirm:]
            hits = sum(last)
            if hits >= self.m_confirm:
                self.state = TrackState.CONFIRMED
            elif hits + (self.n_confirm - len(last)) < self.m_confirm:
                self.state = TrackState.DELETED  # M of N can no longer be reached
        elif self.state is TrackState.CONFIRMED:
            last = h[-self.n_keep:]
            if len(last) >= self.n_keep and sum(last) < self.m_keep:
                self.state = TrackState.DELETED
        return self.state

    def pd_estimate(self, prior: float) -> float:
        """M_c/N_c over the last ``n_pd`` observable scans (§4.4.1), blended with ``prior`` while fewer exist."""
        h = list(self.history)[-self.n_pd:]
        if not h:
            return float(prior)
        w = len(h) / self.n_pd
        return float(w * (sum(h) / len(h)) + (1 - w) * prior)


    def pd_frames(self, prior: float, n: int | None = None) -> float:
        """M_c/N_c of §4.4.1 over the last ``n`` (default ``n_pd``) un-jammed *frames* — every scan,
        active or passive, in or out of the FOV: "M_c measurements are associated with a track out
        of the last N_c measurement frames".  A frame in which the radar was passive (or the target
        out of the FOV) has no associated measurement, so it counts as a miss, jammed or not.
        Observable frames recorded as ``jammed`` are left out: this is the un-jammed P_d that
        (4.34)–(4.35) then reduce / restore (counting them would apply the jamming loss twice).  Blended with ``prior`` while
        fewer than ``n`` such frames exist; 0 once the track is deleted."""
        if self.state is TrackState.DELETED:
            return 0.0
        n = self.n_pd if n is None else int(n)
        h = [a for a, j in self.frames if not j][-n:]
        if not h:
            return float(prior)
        w = len(h) / n
        return float(w * (sum(h) / len(h)) + (1 - w) * prior)


@dataclass
class LossMonitor:
    """Track-loss criterion (b): divergence on ``LOSS_STEPS`` consecutive steps, plus deletion (a)."""

    threshold: float = LOSS_CHI2
    steps: int = LOSS_STEPS
    run: int = 0
    lost: bool = False

    def update(self, pos_true: np.ndarray, pos_est: np.ndarray, P_pos: np.ndarray, deleted: bool = False) -> bool:
        if self.lost:
            return True
        if deleted:
            self.lost = True
            return True
        e = np.asarray(pos_true, dtype=float) - np.asarray(pos_est, dtype=float)
        d2 = float(e @ np.linalg.solve(P_pos, e))
        self.run = self.run + 1 if d2 > self.threshold else 0
        self.lost = self.run >= self.steps
        return self.lost


BEAM_LOSS_ANGLE = np.deg2rad(6.0)  # ρ1 = half the radar beamwidth 2ρ1 (§4.3.2, §4.6.1)


@dataclass
class BeamLossMonitor:
    """Track-loss criterion of the Chapter 4 tables (chosen here; the thesis does not define track
    loss): the target's track is *lost* at step k when

    (a) every sensor's track of it has been deleted by the M-of-N logic, or
    (b) a beam pointed at the track's position estimate no longer illuminates the target: from
        *every* sensor the angle θ(x_q, s, x̂_q) between the LOS to the true target and the LOS to
        the estimate is ≥ ``angle`` (default ρ1, half the beamwidth 2ρ1 of §4.3.2), or the range
        error |D(s, x_q) − D(s, x̂_q)| exceeds ``range_gate`` (m), on ``steps`` consecutive steps.

    Unlike the Mahalanobis test of ``LossMonitor``, (b) does not depend on the track's covariance:
    a coasting track whose covariance grows without bound is lost as soon as its estimate is off
    the beam, and a confident track a few hundred metres off during a manoeuvre is not.
    A lost track is not revived.
    """

    angle: float = BEAM_LOSS_ANGLE
    range_gate: float = 1500.0  # m (chosen here)
    steps: int = LOSS_STEPS
    run: int = 0
    lost: bool = False

    def off_beam(self, pos_true: np.ndarray, pos_est: np.ndarray, sensors: np.ndarray) -> bool:
        t = np.asarray(pos_true, dtype=float)
        e = np.asarray(pos_est, dtype=float)
        S = np.atleast_2d(np.asarray(sensors, dtype=float))
        a, b = t[None] - S, e[None] - S
        na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cosang = np.einsum("ij,ij->i", a, b) / np.maximum(na * nb, 1e-12)
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        return bool(np.all((ang >= self.angle) | (np.abs(na - nb) > self.range_gate)))

    def update(self, pos_true: np.ndarray, pos_est: np.ndarray, sensors: np.ndarray, deleted: bool = False) -> bool:
        if self.lost:
            return True
        if deleted:
            self.lost = True
            return True
        self.run = self.run + 1 if self.off_beam(pos_true, pos_est, sensors) else 0
        self.lost = self.run >= self.steps
        return self.lost


def radar_to_cartesian(z: np.ndarray, sensor: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and its linearized covariance from a radar measurement (d, θ, φ)."""
    d, th, ph = z
    c, s, cp, sp = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    p = np.asarray(sensor, dtype=float) + d * np.array([cp * c, cp * s, sp])
    J = np.array([[cp * c, -d * cp * s, -d * sp * c],
                  [cp * s, d * cp * c, -d * sp * s],
                  [sp, 0.0, d * cp]])
    return p, J @ R @ J.T


def two_point_init(z1: np.ndarray, z2: np.ndarray, sensor1: np.ndarray, sensor2: np.ndarray, R: np.ndarray,
                   dt: float, n: int = 9, acc_var: float = 25.0) -> tuple[np.ndarray, np.ndarray]:
    """Tentative-track state (n,) and covariance from two radar measurements ``dt`` apart.

    Position from the second measurement, velocity from the difference; acceleration (9-D)
    zero with variance ``acc_var`` (m²/s⁴, chosen here).
    """
    if dt <= 0:
        raise ParameterError(f"dt must be > 0, got {dt}")
    p1, C1 = radar_to_cartesian(z1, sensor1, R)
    p2, C2 = radar_to_cartesian(z2, sensor2, R)
    v = (p2 - p1) / dt
    Cpp, Cpv, Cvv = C2, C2 / dt, (C1 + C2) / dt**2
    if n == 6:
        idx_p, idx_v = np.array([0, 2, 4]), np.array([1, 3, 5])
    elif n == 9:
        idx_p, idx_v = np.array([0, 3, 6]), np.array([1, 4, 7])
    else:
        raise ParameterError(f"n must be 6 or 9, got {n}")
    x = np.zeros(n)
    x[idx_p], x[idx_v] = p2, v
    P = np.zeros((n, n))
    P[np.ix_(idx_p, idx_p)] = Cpp
    P[np.ix_(idx_p, idx_v)] = Cpv
    P[np.ix_(idx_v, idx_p)] = Cpv.T
    P[np.ix_(idx_v, idx_v)] = Cvv
    if n == 9:
        P[[2, 5, 8], [2, 5, 8]] = acc_var
    return x, P
