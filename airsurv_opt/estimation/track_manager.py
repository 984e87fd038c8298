"""Single-radar multitarget track management: IMM-IPDA tracks with M-of-N logic.

Per scan (``TrackManager.step``):

1. every track is predicted (IMM mixing + model-matched prediction);
2. the scan is *observable* for a track when the radar is active and the predicted
   position is inside the FOV (§4.6); P_d is then ``pd`` (a number or a callable of the
   predicted position), else 0 (pure prediction);
3. IMM-IPDA update with all measurements of the scan (``association``); a *hit* for the
   M-of-N logic is at least one validated measurement;
4. measurements validated by a confirmed track are consumed; the others are paired with
   the previous scan's leftovers: a pair closer than ``v_max`` · dt (+ 3σ of the two
   position conversions) starts a tentative track by two-point initiation;
5. tracks the logic has deleted are dropped (their ids are listed in ``deleted``).

Assumption 2 of §4.3 (widely separated targets) lets every track associate independently
(no joint association).  ``V_MAX`` = 400 m/s is chosen here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.estimation import association as asc
from airsurv_opt.estimation import filters as flt
from airsurv_opt.estimation import measurement as meas
from airsurv_opt.estimation.track_logic import (
    TrackLogic,
    TrackState,
    radar_to_cartesian,
    two_point_init,
)

V_MAX = 400.0  # m/s, initiation velocity gate (chosen here)
EXISTENCE_INIT = 0.5  # initial existence probability of a tentative track (chosen here)


@dataclass
class Track:
    id: int
    imm: flt.IMM
    logic: TrackLogic
    existence: float

    @property
    def state(self) -> TrackState:
        return self.logic.state

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        x, P = self.imm.estimate()
        return x[0], P[0]


@dataclass
class TrackManager:
    R: np.ndarray = field(default_factory=lambda: meas.noise_cov("radar"))
    density: float = meas.CLUTTER_DENSITY
    pd: object = 0.9
    dt: float = 1.0
    v_max: float = V_MAX
    F: np.ndarray | None = None
    Q: np.ndarray | None = None
    Pi: np.ndarray | None = None
    tracks: list = field(default_factory=list)
    deleted: list = field(default_factory=list)
    _pending: list = field(default_factory=list)
    _next_id: int = 0

    def __post_init__(self):
        if self.F is None:
            self.F, self.Q = flt.default_models(self.dt)
        if self.Pi is None:
            self.Pi = flt.transition_matrix(self.F.shape[0])

    def confirmed(self) -> list:
        return [t for t in self.tracks if t.state is TrackState.CONFIRMED]

    def step(self, Z: np.ndarray, sensor: np.ndarray, heading: float, active: bool = True) -> None:
        Z = np.asarray(Z, dtype=float).reshape(-1, 3) if active else np.zeros((0, 3))
        sensor = np.asarray(sensor, dtype=float)
        used = np.zeros(Z.shape[0], dtype=bool)
        for t in self.tracks:
            t.imm.predict()
            xp = np.einsum("m,mn->n", t.imm.cbar[0], t.imm.x[0])
            pos = xp[[0, 3, 6]]
            observable = bool(active and meas.in_fov(pos, sensor, heading))
            pd = (self.pd(pos) if callable(self.pd) else float(self.pd)) if observable else 0.0
            res = asc.imm_ipda_step(t.imm, 0, Z if observable else np.zeros((0, 3)), "radar", sensor, self.R, pd,
                                    self.density, t.existence)
            asc.imm_finish_scan(t.imm)
            t.existence = res.existence
            hit = bool(res.validated.any()) if observable else False
            t.logic.record(observable, hit)
            if t.state is TrackState.CONFIRMED and res.validated.size:
                used |= res.validated.any(0)
        self.deleted += [t.id for t in self.tracks if t.state is TrackState.DELETED]
        self.tracks = [t for t in self.tracks if t.state is not TrackState.DELETED]
        if not active:
            self._pending = []
            return
        free = [z for z, u in zip(Z, used) if not u]
        new_pending, paired = [], set()
        for z2 in free:
            p2, C2 = radar_to_cartesian(z2, sensor, self.R)
            best, best_d = None, np.inf
            for i, (z1, s1) in enumerate(self._pending):
                if i in paired:
                    continue
                p1, C1 = radar_to_cartesian(z1, s1, self.R)
                d = np.linalg.norm(p2 - p1)
                slack = 3.0 * np.sqrt(np.trace(C1) + np.trace(C2))
                if d <= self.v_max * self.dt + slack and d < best_d:
                    best, best_d = i, d
            if best is None:
                new_pending.append((z2, sensor))
                continue
            paired.add(best)
            z1, s1 = self._pending[best]
            x0, P0 = two_point_init(z1, z2, s1, sensor, self.R, self.dt, n=self.F.shape[-1])
            imm = flt.IMM.init(x0[None], P0[None], self.F, self.Q, self.Pi)
            logic = TrackLogic()
            logic.record(True, True)  # the initiating pair counts as one hit
            self.tracks.append(Track(self._next_id, imm, logic, EXISTENCE_INIT))
            self._next_id += 1
        self._pending = new_pending
