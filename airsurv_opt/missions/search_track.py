"""Closed-loop §3.4–3.5 / §3.7 search-and-track mission: one group of UAVs, a mobile search space.

One cycle per step k (T = dt_s, the cooperative control of §3.5 / Fig. 3.4):

1. **Truth.**  The search-space centroid follows a CV model driven by zero-mean white
   acceleration noise of PSD diag[S_x, S_y, S_z] (continuous white-noise acceleration,
   Bar-Shalom et al. 2001 §6.2.2: per axis Q = S [[T³/3, T²/2], [T²/2, T]]; F from
   ``estimation.motion.cv``).  Targets keep a fixed offset w.r.t. the centroid (§3.7).
   The UAVs fly the controls decided at k−1 through (3.20)–(3.22).
2. **S1 (radar) on the centroid.**  Every UAV detects the centroid with P_d(range) of the
   chosen Fig. 3.23 law and measures (d, θ, φ); every UAV runs its own EKF + IPDA track
   (``estimation.association.ipda_update``), and the UAVs' tracks are fused by the instance's
   ``centroid_fusion`` (information sum or covariance intersection, ``estimation.fusion``,
   track-to-track fusion [21]).  The centroid's position
   PCRLB is the information recursion J_k = [Q + F J_{k−1}⁻¹ Fᵀ]⁻¹ + Σ_i P_d,i Hᵢᵀ Σ⁻¹ Hᵢ
   (``estimation.pcrlb.pcrlb_step`` / ``measurement_information``, IRM Q = P_d) along the truth.
3. **Cube layout.**  The 7×3×2 cubes of the *estimated* space are laid out around the fused
   centroid estimate of step k (so they move with the estimate, not with the truth).
4. **S2 (passive) scanning** of the M cubes / detected targets chosen at k−1 (3.28)–(3.32),
   the same set for every UAV of a group (3.31).  A target whose true position lies in a
   scanned cube, or whose track is scanned, is detected by each UAV of the group with
   P_d(range) and measured (θ, φ).  The first detection opens a track on every UAV (prior:
   the scanned cube's centre, uniform-cube covariance c²/12 per axis, the fused centroid
   velocity); tracks are EKF + IPDA per UAV, fused by covariance intersection.  The
   detected target's position PCRLB runs from the same prior with the S2 information of the
   UAVs that looked at it.  Cube status (3.33): scan count and k_τ.
5. **Importance factors** δ_τ(k) (3.33) and ρ_t(k), updated after the scans (used for k+1):
   δ_τ = 1 for a never-scanned cube, 0 once scanned N_end times, else
   1 − exp(−(k − k_τ)/τ_δ); ρ_t = min(1, √tr P_pos,t / r_ref)  (functions chosen here).
6. **Start rule.**  Scanning starts when the largest eigenvalue of the fused centroid
   position covariance is ≤ the threshold (25).  The thesis calls the eigenvalues "the lengths
   of the semi-axes" and gives the threshold in metres; strictly the semi-axes are the square
   roots of the eigenvalues.  The instance's ``start_rule`` says which is compared:
   ``"eigenvalue"`` (default: the rule as literally written, λ_max ≤ 25 m², i.e. the largest
   1-σ semi-axis ≤ 5 m; with the chosen sensors this takes ~60 tracking steps, the same order as
   the thesis's 44) or ``"sqrt_eigenvalue"`` (√λ_max ≤ 25 m, which already holds at k = 0 with the
   chosen initial track errors — two independent 30 m tracks fused give √450 = 21 m — so the
   tracking-only phase the thesis describes would not exist).
7. **End rule.**  The mission ends when every cube has been scanned N_end times (fixed
   target), or — random-target variant — ``track_steps_after_detection`` steps after the
   target's detection (by the end rule if it is never detected); ``max_steps`` is a guard.
8. **Decision.**  A ``SatStepProblem`` (predicted centroid, cubes, targets for k+1, δ, ρ and the
   weights w(k) of (3.44) divided by Ḡ_o, Ḡ_c, Ḡ_d (3.45)–(3.47), computed with
   ``evaluation.sat.information_traces`` at the current UAV positions, the scan set of k−1 and
   δ(k−1), ρ(k−1)) is handed to ``decide(problem, rng) -> StepResult``; every decision is checked
   (``evaluation.sat.check_decision``: (3.23), (3.24), (3.30), (3.31)) and re-scored by
   ``evaluation.sat.evaluate`` (``StepResult.verified``: a wrong claimed objective is an ``error`` step).

Weight policy w = [w_o, w_c, w_d] (chosen here, following the thesis's examples after (3.47)):
[1, 0, 0] before the start rule; ``w_search`` while no target is detected (w_d = 0, as the
thesis requires); ``w_track`` once a target is detected; ``w_track_all`` once, in addition,
every cube has been scanned at least once; w_o is raised to ``w_o_uncertain`` while the
centroid uncertainty exceeds the start threshold again.  When Ḡ_c or Ḡ_d of (3.46)–(3.47) is 0
(nothing of that kind was scanned at k−1, e.g. the first scanning step or a just-detected
target), the normalizer is the value the best scan would gather now: per group, the top-M of
δ_τ Σ_{i∈g} tr Φ_{iτ}(k) (resp. ρ_t Σ_{i∈g} tr Φ_{it}(k)) — chosen here.

Random numbers: the centroid truth, the random target, the initial track error and every
step's detection draws / measurement noises come from separate streams of the run's seed,
drawn whether or not they are used, so that different decision methods see the same world
(common random numbers).  The decision maker gets its own stream, [seed, 4], created once per mission.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import association as asc
from airsurv_opt.estimation import fusion, kinematics, measurement, motion, pcrlb
from airsurv_opt.evaluation import sat as so
from airsurv_opt.evaluation.sat_step import SatDecision, SatStepProblem
from airsurv_opt.instances.sat import SatInstance

POS = motion.pos_index(6)  # [x, vx, y, vy, z, vz]
VEL = motion.vel_index(6)


def cwna_q(dt: float, psd: Sequence[float] | np.ndarray) -> np.ndarray:
    """Process noise of the CV model driven by continuous white acceleration of PSD diag[S_x, S_y, S_z]:
    per axis S [[T³/3, T²/2], [T²/2, T]] (state [x, vx, y, vy, z, vz])."""
    q2 = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    Q = np.zeros((6, 6))
    for a, s in enumerate(psd):
        Q[2 * a:2 * a + 2, 2 * a:2 * a + 2] = s * q2
    return Q


def importance_delta(k: int, n_scans: np.ndarray, k_last: np.ndarray, n_end: int, tau: float) -> np.ndarray:
    """δ_τ(k) as a function of k − k_τ (3.33) and the scan count (chosen here, module doc)."""
    n_scans = np.asarray(n_scans)
    age = k - np.asarray(k_last, dtype=float)
    d = 1.0 - np.exp(-np.maximum(age, 0.0) / tau)
    d = np.where(n_scans == 0, 1.0, d)
    return np.where(n_scans >= n_end, 0.0, d)


def importance_rho(P_pos: np.ndarray, r_ref: float) -> np.ndarray:
    """ρ_t(k) = min(1, √tr P_pos,t / r_ref): a target with a large uncertainty region is more valuable."""
    P_pos = np.asarray(P_pos, dtype=float).reshape(-1, 3, 3)
    return np.minimum(1.0, np.sqrt(np.trace(P_pos, axis1=-2, axis2=-1)) / r_ref)


def start_quantity(P_pos: np.ndarray, rule: str) -> float:
    """Largest eigenvalue of the centroid position covariance (m²), or its square root (m)."""
    lam = float(np.linalg.eigvalsh(0.5 * (P_pos + P_pos.T))[-1])
    if rule == "eigenvalue":
        return lam
    if rule == "sqrt_eigenvalue":
        return float(np.sqrt(max(lam, 0.0)))
    raise ParameterError(f"start_rule must be 'eigenvalue' or 'sqrt_eigenvalue', got {rule!r}")


def in_cube(points: np.ndarray, centres: np.ndarray, edge: float) -> np.ndarray:
    """(P, Nc) bool: point p lies in the cube of centre c (half-open on the upper faces)."""
    d = np.asarray(points, dtype=float)[:, None, :] - np.asarray(centres, dtype=float)[None, :, :]
    return np.all((d >= -edge / 2) & (d < edge / 2), axis=-1)


@dataclass
class _Tracks:
    """One object's per-UAV EKF/IPDA tracks (x (S, 6), P (S, 6, 6), existence (S,)) and their fusion."""

    x: np.ndarray
    P: np.ndarray
    ex: np.ndarray
    method: str = "ci"
    fx: np.ndarray = field(default=None)
    fP: np.ndarray = field(default=None)

    def fuse(self):
        self.fx, self.fP = fusion.fuse(self.x, self.P, self.method) if len(self.x) > 1 else (self.x[0], self.P[0])


@dataclass(frozen=True)
class _StepNoise:
    """One step's detection draws and measurement noises (stream [seed, 3, k], drawn in this order)."""

    u1: np.ndarray  # (S,) S1 detection draws
    n1: np.ndarray  # (S, 3) S1 measurement noise (whitened)
    u2: np.ndarray  # (S, Q) S2 detection draws
    n2: np.ndarray  # (S, Q, 2) S2 measurement noise (whitened)


@dataclass(frozen=True)
class _PreviousStep:
    """What the last step executed, for the normalizers Ḡ_c, Ḡ_d (3.46)–(3.47): its scan sets
    (None when it carried none) and δ, ρ before it."""

    scans: tuple | None  # (scan_cubes, scan_targets) per group
    delta: np.ndarray
    rho: np.ndarray


class SatMission:
    """World, sensors and trackers of one run; :func:`run_mission` drives it."""

    def __init__(self, inst: SatInstance, seed: int):
        self.inst = inst
        self.seed = int(seed)
        self.params = inst.sat_params()
        self.S = inst.n_uavs
        self.groups = tuple(tuple(g) for g in inst.groups)
        self.group_of = np.empty(self.S, dtype=int)
        for g, members in enumerate(self.groups):
            self.group_of[list(members)] = g
        dt = inst.dt_s
        self.F = motion.cv(dt, 0.0, 6)[0]  # (4.13) / §3.7 CV transition
        self.Qc = cwna_q(dt, inst.psd_m2_s3)
        self.Qt = cwna_q(dt, inst.target_psd_m2_s3)
        self.R1 = self.params.s1.noise_cov()
        self.R2 = self.params.s2.noise_cov()
        self.offsets = inst.cube_offsets()
        self.Nc = len(self.offsets)
        self._init_truth()
        self.pos = np.array(inst.uav_start_m, dtype=float)
        self.heading = np.deg2rad(np.array(inst.uav_heading_deg, dtype=float))
        self._init_centroid_tracks()
        # targets: index of the track (None until detected), tracks and PCRLB information
        self.tracks: list[_Tracks] = []
        self.track_of: list[int | None] = [None] * self.Qn
        self.target_of_track: list[int] = []
        self.J_t: list[np.ndarray] = []
        self.detect_step: list[int | None] = [None] * self.Qn
        self.looked = np.zeros((self.S, self.Qn), dtype=bool)  # (S, Q): UAV i looked at target q this step
        # cubes (3.33)
        self.n_scans = np.zeros(self.Nc, dtype=int)
        self.k_last = np.zeros(self.Nc)
        self.delta = np.ones(self.Nc)
        self.rho = np.zeros(0)
        self.scanning = False
        self.start_step: int | None = None
        self.start_q = start_quantity(self.cen.fP[np.ix_(POS, POS)], inst.start_rule)
        self.prev = _PreviousStep(scans=None, delta=self.delta.copy(), rho=self.rho.copy())
        self.k = 0

    def _init_truth(self) -> None:
        """Centroid trajectory (stream [seed, 0]) and target offsets (random variant: stream [seed, 1])."""
        inst = self.inst
        self.x0 = np.zeros(6)
        self.x0[POS], self.x0[VEL] = inst.centroid0_m, inst.centroid_velocity_m_s
        self.centroid_truth = motion.simulate(self.x0, self.F, self.Qc, inst.max_steps,
                                              np.random.default_rng([self.seed, 0]))
        if inst.target_mode == "fixed":
            off = np.array([inst.target_offset_m], dtype=float)
        else:
            half = np.asarray(inst.space_size_m) / 2
            off = np.random.default_rng([self.seed, 1]).uniform(-half, half, (1, 3))
        self.target_offsets = off  # (Q, 3) w.r.t. the true centroid, constant (§3.7)
        self.Qn = len(off)

    def _init_centroid_tracks(self) -> None:
        """Every UAV starts from its own hand-off estimate (independent errors, stream [seed, 2]),
        P0 = diag(σp², σv²) per axis; the PCRLB starts from the information of all these priors."""
        inst = self.inst
        r0 = np.random.default_rng([self.seed, 2])
        P0 = np.diag(np.tile([inst.init_pos_sigma_m**2, inst.init_vel_sigma_m_s**2], 3))
        xe = np.tile(self.x0, (self.S, 1))
        xe[:, POS] += r0.normal(0, inst.init_pos_sigma_m, (self.S, 3))
        xe[:, VEL] += r0.normal(0, inst.init_vel_sigma_m_s, (self.S, 3))
        self.cen = _Tracks(xe, np.tile(P0, (self.S, 1, 1)), np.ones(self.S), method=inst.centroid_fusion)
        self.cen.fuse()
        self.J_cen = self.S * np.linalg.inv(P0)

    # ------------------------------------------------------------------ truth
    def centroid_pos(self, k: int) -> np.ndarray:
        """True centroid position at step k."""
        return self.centroid_truth[k, POS]

    def target_truth(self, k: int) -> np.ndarray:
        """(Q, 6) true target states at k (centroid state shifted by the fixed offsets)."""
        x = np.tile(self.centroid_truth[k], (self.Qn, 1))
        x[:, POS] += self.target_offsets
        return x

    def cube_centres(self) -> np.ndarray:
        """Cube centres laid out around the fused centroid estimate (§3.5, Fig. 3.4)."""
        return self.cen.fx[POS] + self.offsets

    # ------------------------------------------------------------------ one step
    def step(self, k: int, decision: SatDecision | None) -> None:
        """Advance to step k executing ``decision`` (made at k−1 on :meth:`problem`; None: fly nothing)."""
        self.k = k
        scans = (decision.scan_cubes, decision.scan_targets) if (decision is not None and self.scanning) else None
        self.prev = _PreviousStep(scans=scans, delta=self.delta.copy(), rho=self.rho.copy())
        if decision is not None:
            self._fly(decision)
        noise = self._draw_noise(k)
        self._track_centroid(k, noise)
        xt, centres, cube_of_target = self._execute_scans(k, scans)
        self._track_targets(k, noise, xt, centres, cube_of_target, scans)
        self._update_importance(k)
        self._apply_start_rule(k)

    def _fly(self, decision: SatDecision) -> None:
        """UAV model (3.20)–(3.22) with the decided bank and flight-path angles."""
        p = self.params
        self.pos, self.heading = kinematics.step(self.pos, self.heading, np.asarray(decision.bank, float),
                                                 np.asarray(decision.fpa, float), speed=p.speed_m_s, dt=p.dt_s,
                                                 g=p.g_m_s2)

    def _draw_noise(self, k: int) -> _StepNoise:
        rng = np.random.default_rng([self.seed, 3, k])
        return _StepNoise(u1=rng.random(self.S), n1=rng.standard_normal((self.S, 3)),
                          u2=rng.random((self.S, self.Qn)), n2=rng.standard_normal((self.S, self.Qn, 2)))

    def _track_centroid(self, k: int, noise: _StepNoise) -> None:
        """S1 on the centroid: per-UAV EKF + IPDA, track-to-track fusion, position PCRLB."""
        p = self.params
        xc = self.centroid_truth[k]
        L1 = np.linalg.cholesky(self.R1)
        tr = self.cen
        tr.x, tr.P = (self.F @ tr.x.T).T, self.F @ tr.P @ self.F.T + self.Qc
        pd1 = p.s1.pd(np.linalg.norm(xc[POS] - self.pos, axis=-1))
        for i in range(self.S):
            Z = np.zeros((0, 3))
            if noise.u1[i] < pd1[i]:
                Z = (measurement.h("radar", xc, self.pos[i]) + L1 @ noise.n1[i])[None]
                Z[:, 1] = measurement.wrap_angle(Z[:, 1])
            pd_pred = float(p.s1.pd(np.linalg.norm(tr.x[i, POS] - self.pos[i])))
            res = asc.ipda_update(tr.x[i], tr.P[i], Z, "radar", self.pos[i], self.R1, pd_pred,
                                  self.inst.clutter_density_s1, existence=asc.predict_existence(tr.ex[i]))
            tr.x[i], tr.P[i], tr.ex[i] = res.x[0], res.P[0], max(res.existence, 1e-3)
        tr.fuse()
        Jz = pcrlb.measurement_information("radar", xc, self.pos, self.R1, pd=pd1)  # (4.18) with IRM = P_d
        self.J_cen = pcrlb.pcrlb_step(self.J_cen, self.F, self.Qc, Jz)  # (4.16)–(4.17)

    def _execute_scans(self, k: int, scans):
        """S2 scans decided at k−1 (3.28)–(3.31): which UAV looked at which target; cube status (3.33).

        Returns the true target states, the cube centres and the (Q, Nc) target-in-cube table.
        """
        xt = self.target_truth(k)
        centres = self.cube_centres()
        cube_of_target = in_cube(xt[:, POS], centres, self.inst.cube_size_m)  # (Q, Nc)
        self.looked = np.zeros((self.S, self.Qn), dtype=bool)
        if scans is not None:
            scan_cubes, scan_targets = scans
            for g, members in enumerate(self.groups):
                cubes = list(scan_cubes[g])
                for q in range(self.Qn):
                    hit = bool(cube_of_target[q, cubes].any()) if cubes else False
                    t = self.track_of[q]
                    if t is not None and t in scan_targets[g]:
                        hit = True
                    if hit:
                        self.looked[list(members), q] = True
                self.n_scans[cubes] += 1
                self.k_last[cubes] = k
        return xt, centres, cube_of_target

    def _track_targets(self, k: int, noise: _StepNoise, xt, centres, cube_of_target, scans) -> None:
        """Detections of the looked-at targets; new tracks at the first detection; EKF + IPDA; PCRLB."""
        p = self.params
        looked = self.looked
        pd2 = p.s2.pd(np.linalg.norm(xt[None, :, POS] - self.pos[:, None, :], axis=-1))  # (S, Q)
        det = looked & (noise.u2 < pd2)
        L2 = np.linalg.cholesky(self.R2)
        for q in range(self.Qn):
            t = self.track_of[q]
            if t is None:
                if not det[:, q].any():
                    continue
                t, J = self._open_track(k, q, det, scans[0], centres, cube_of_target)
            else:
                trk = self.tracks[t]
                trk.x, trk.P = (self.F @ trk.x.T).T, self.F @ trk.P @ self.F.T + self.Qt
                J = pcrlb.prior_information(self.J_t[t], self.F, self.Qt)  # (4.17)
            trk = self.tracks[t]
            for i in range(self.S):
                Z = np.zeros((0, 2))
                if det[i, q]:
                    Z = (measurement.h("aoa", xt[q], self.pos[i]) + L2 @ noise.n2[i, q])[None]
                    Z[:, 0] = measurement.wrap_angle(Z[:, 0])
                pd_pred = float(p.s2.pd(np.linalg.norm(trk.x[i, POS] - self.pos[i]))) if looked[i, q] else 0.0
                res = asc.ipda_update(trk.x[i], trk.P[i], Z, "aoa", self.pos[i], self.R2, pd_pred,
                                      self.inst.clutter_density_s2, existence=asc.predict_existence(trk.ex[i]))
                trk.x[i], trk.P[i], trk.ex[i] = res.x[0], res.P[0], max(res.existence, 1e-3)
            trk.fuse()
            Jz = pcrlb.measurement_information("aoa", xt[q], self.pos, self.R2, pd=pd2[:, q] * looked[:, q])
            J = J + Jz  # (4.16)
            if len(self.J_t) <= t:
                self.J_t.append(J)
            else:
                self.J_t[t] = J

    def _open_track(self, k: int, q: int, det, scan_cubes, centres, cube_of_target) -> tuple[int, np.ndarray]:
        """A new track of target q on every UAV: prior at the centre of the scanned cube that contains it
        (uniform-cube covariance c²/12 per axis), the fused centroid velocity; returns (track, prior J)."""
        inst = self.inst
        g0 = int(self.group_of[np.flatnonzero(det[:, q])[0]])
        cubes = [c for c in scan_cubes[g0] if cube_of_target[q, c]]
        c0 = centres[cubes[0]] if cubes else self.cen.fx[POS]
        x0 = np.zeros(6)
        x0[POS], x0[VEL] = c0, self.cen.fx[VEL]
        pv = np.diag(self.cen.fP)[VEL] + inst.target_init_vel_sigma_m_s**2
        P0 = np.diag(np.ravel(np.column_stack([np.full(3, inst.cube_size_m**2 / 12), pv])))
        t = len(self.tracks)
        self.tracks.append(_Tracks(np.tile(x0, (self.S, 1)), np.tile(P0, (self.S, 1, 1)), np.ones(self.S)))
        self.track_of[q] = t
        self.target_of_track.append(q)
        self.detect_step[q] = k
        return t, np.linalg.inv(P0)

    def _update_importance(self, k: int) -> None:
        """δ_τ (3.33) and ρ_t for the decision at k."""
        inst = self.inst
        self.delta = importance_delta(k, self.n_scans, self.k_last, inst.n_end, inst.delta_recovery_steps)
        self.rho = importance_rho(np.array([t.fP[np.ix_(POS, POS)] for t in self.tracks]).reshape(-1, 3, 3),
                                  inst.rho_ref_m)

    def _apply_start_rule(self, k: int) -> None:
        self.start_q = start_quantity(self.cen.fP[np.ix_(POS, POS)], self.inst.start_rule)
        if not self.scanning and self.start_q <= self.inst.start_threshold:
            self.scanning = True
            self.start_step = k

    # ------------------------------------------------------------------ decision problem
    def _weight_policy(self) -> np.ndarray:
        """w = [w_o, w_c, w_d] of (3.44) before normalization (module doc)."""
        inst = self.inst
        if not self.scanning:
            w = np.array([1.0, 0.0, 0.0])
        elif not self.tracks:
            w = np.array(inst.w_search, dtype=float)
        elif (self.n_scans == 0).any():
            w = np.array(inst.w_track, dtype=float)
        else:
            w = np.array(inst.w_track_all, dtype=float)
        if self.scanning and self.start_q > inst.start_threshold and w[0] < inst.w_o_uncertain:
            rest = w[1:].sum()
            w = np.concatenate([[inst.w_o_uncertain], w[1:] * (1 - inst.w_o_uncertain) / rest if rest > 0 else w[1:]])
        return w

    def _normalizer(self, traces: np.ndarray, importance_prev: np.ndarray, importance_now: np.ndarray,
                    prev_sets) -> float:
        """Ḡ_c (3.46) / Ḡ_d (3.47): the previous scan's value at the current positions, or when that is 0
        the best scan's value now (per group, the top-M of importance · Σ_{i∈g} tr Φ)."""
        g_bar = 0.0
        if prev_sets is not None:
            for g, members in enumerate(self.groups):
                idx = [i for i in prev_sets[g] if i < len(importance_prev)]
                g_bar += float((importance_prev[idx] * traces[list(members)][:, idx]).sum())
        if not g_bar > 0:
            g_bar = sum(so.top_m_sum(importance_now * traces[list(m)].sum(0), self.inst.scans_per_step)
                        for m in self.groups)
        return g_bar

    def _weights(self) -> np.ndarray:
        """w(k) of (3.44) divided by Ḡ_o, Ḡ_c, Ḡ_d (3.45)–(3.47) at the current UAV positions."""
        p, prev = self.params, self.prev
        w = self._weight_policy()
        g_o = so.information_traces(self.pos, self.cen.fx[POS][None], "s1", p).sum()  # (3.45)
        out = np.zeros(3)
        out[0] = w[0] / g_o
        if w[1] > 0:
            tc = so.information_traces(self.pos, self.cube_centres(), "s2", p)  # (Ns, Nc)
            g_c = self._normalizer(tc, prev.delta, self.delta, None if prev.scans is None else prev.scans[0])
            out[1] = w[1] / g_c if g_c > 0 else 0.0
        if w[2] > 0 and self.tracks:
            td = so.information_traces(self.pos, np.array([t.fx[POS] for t in self.tracks]), "s2", p)  # (Ns, Nd)
            g_d = self._normalizer(td, prev.rho, self.rho, None if prev.scans is None else prev.scans[1])
            out[2] = w[2] / g_d if g_d > 0 else 0.0
        return out

    def problem(self) -> SatStepProblem:
        """The decision problem of step k (predictions for k+1)."""
        F = self.F
        c_pred = (F @ self.cen.fx)[POS]
        Pc = self.cen.fP[np.ix_(POS, POS)]
        tp = np.array([(F @ t.fx)[POS] for t in self.tracks]).reshape(-1, 3)
        return SatStepProblem(uav_pos=self.pos.copy(), uav_heading=self.heading.copy(), centroid_pred=c_pred,
                              centroid_info=np.linalg.inv(Pc), cube_centers_pred=c_pred + self.offsets,
                              cube_importance=self.delta.copy(), target_pred=tp,
                              target_importance=self.rho.copy(), weights=self._weights(), groups=self.groups,
                              params=self.params, scanning=self.scanning)

    def finished(self) -> str | None:
        """"end" (every cube N_end times), "tracked" (random target: tracked long enough), "max_steps", or None."""
        inst = self.inst
        if inst.target_mode == "random":
            ks = [d for d in self.detect_step if d is not None]
            if ks and self.k - max(ks) >= inst.track_steps_after_detection:
                return "tracked"
            if not ks and self.scanning and (self.n_scans >= inst.n_end).all():
                return "end"
        elif self.scanning and (self.n_scans >= inst.n_end).all():
            return "end"
        if self.k >= inst.max_steps:
            return "max_steps"
        return None

    # ------------------------------------------------------------------ recording
    def step_record(self) -> dict:
        """The state at the current step k: UAVs, centroid truth / estimate / PCRLB trace (m²), start-rule
        quantity, the scans executed at k, per target truth and (once detected) estimate and PCRLB trace."""
        k, scans = self.k, self.prev.scans
        rec = {"k": k, "uav": self.pos.tolist(), "heading": self.heading.tolist(),
               "centroid_true": self.centroid_pos(k).tolist(), "centroid_est": self.cen.fx[POS].tolist(),
               "centroid_pcrlb": float(np.trace(np.linalg.inv(self.J_cen)[np.ix_(POS, POS)])),
               "centroid_err2": float(np.sum((self.cen.fx[POS] - self.centroid_pos(k)) ** 2)),
               "start_q": self.start_q, "scanning": self.scanning,
               "scan_cubes": [list(c) for c in scans[0]] if scans is not None else [],
               "scan_targets": [list(t) for t in scans[1]] if scans is not None else [],
               "targets": []}
        truth = self.target_truth(k)
        for q in range(self.Qn):
            t = self.track_of[q]
            entry = {"true": truth[q, POS].tolist(), "detected": t is not None}
            if t is not None:
                entry.update({"est": self.tracks[t].fx[POS].tolist(),
                              "pcrlb": float(np.trace(np.linalg.inv(self.J_t[t])[np.ix_(POS, POS)])),
                              "err2": float(np.sum((self.tracks[t].fx[POS] - truth[q, POS]) ** 2)),
                              "looked": bool(self.looked[:, q].any())})
            rec["targets"].append(entry)
        return rec
