"""Closed-loop Chapter 4 mission: S UAV radars, Q targets, J racetrack jammers, one decision per step.

Per step k (T = 1 s, §4.5 "cooperative control"):

1. truth moves (targets from the recorded trajectories, jammers on their racetracks); the
   UAVs fly the controls decided at k−1 through (4.2)–(4.4);
2. every radar scans in the common mode u_k (4.1):
   * active: each target inside the FOV (§4.6) is detected with the true P_d of
     (4.33)–(4.35) — spatial anti-jamming (4.35) is available when one of the last L
     scans was passive, with θ(x_j, s, x̂_j) computed from the fused jammer estimate —
     and measured by (4.14); Poisson false alarms over the FOV; each UAV runs an IMM-IPDA
     track per target (``estimation.association``) with the M-of-N logic
     (``estimation.track_logic``; the IPDA's P_d is the logic's M_c/N_c, §4.4.1);
   * passive: each jammer inside the FOV gives an AOA measurement (P_d chosen here, no
     false alarms); the jammers' tracks are IMMs updated centrally with both UAVs' AOA;
3. the UAVs' tracks of each target are fused (covariance intersection, ``estimation.fusion``);
   a UAV whose track was deleted restarts a tentative one from the fused estimate while
   another UAV still holds a confirmed track (cued re-initiation, chosen here) and fuses it
   again once confirmed; the target is *lost* when no UAV holds a confirmed track or the fused estimate is off the
   beam (angle ≥ ρ1 or range error > 1.5 km from every UAV) on 3 consecutive steps
   (``track_logic.BeamLossMonitor``, the documented criterion; the thesis gives none);
4. the decision maker gets a ``StepProblem`` (4.30) built from the fused estimates and the
   tracks' M_c/N_c (§4.4.1, P_d of the IRF) and returns the controls for k → k+1 and the mode u_{k+1}.

Every decision (a ``result.StepResult``) is re-scored by the evaluator ``evaluation.ecm.score``
(``StepResult.verified``): a claimed objective that disagrees with the evaluator, or a decision
without the plan over the horizon, makes the step ``error``; the mission still flies the decision's
first step and counts the error steps.

Tracks are initialized from the truth with the instance's initial errors (Assumption 1).
Metrics per run (``MissionMetrics``): squared position errors of the fused track while the target is
corrupted (some UAV sees a jammer within ρ1 of the target LOS, true positions) / not corrupted, up to
track loss; track loss; passive-mode share; decision times; error steps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from airsurv_opt.estimation import association as asc
from airsurv_opt.estimation import detection, fusion, kinematics, measurement, motion, pcrlb, track_logic
from airsurv_opt.estimation import filters as flt
from airsurv_opt.evaluation.ecm import DecisionMaker, StepProblem, score
from airsurv_opt.instances.ecm import EcmScenario
from airsurv_opt.result import Status, StepResult

POS = np.array([0, 3, 6])
JAM_Q = 0.5  # (m/s²)², process noise of the jammer tracks' models (chosen here)
JAM_CA_Q = 0.01  # (m/s³)² -ish DWPA increment variance of the jammer tracks' CA model (chosen here)


def _angle_error(P_pos, rel):
    """Angular error (rad) of an estimate with position covariance P_pos (..., 3, 3) seen along ``rel``
    (..., 3): the rms position error perpendicular to the LOS over the distance (chosen here)."""
    d = np.maximum(np.linalg.norm(rel, axis=-1), 1.0)
    u = rel / d[..., None]
    perp = np.trace(P_pos, axis1=-2, axis2=-1) - np.einsum("...i,...ij,...j->...", u, P_pos, u)
    return np.arctan(np.sqrt(np.maximum(perp, 0.0)) / d)


class EcmMission:
    """World truth, radars, target and jammer trackers of one run of ``sc`` (random draws from ``seed``)."""

    def __init__(self, sc: EcmScenario, seed: int):
        self.sc = sc
        self.rng = np.random.default_rng(seed)
        p = sc.instance
        # noise of (4.14): the instance's (defaults = the measurement module's constants)
        self.R = measurement.noise_cov("radar", p.sigma_range_m, p.sigma_angle_mrad / 1000)
        self.Ra = measurement.noise_cov("aoa", sigma_angle=p.sigma_aoa_mrad / 1000)
        self.snr_pfa = p.snr_noise_pfa  # None: fixed noise; else Σ ∝ 1/SNR(P_d) (detection.noise_variance_scale)
        self.F, self.Qm = flt.default_models(p.dt_s)
        self.Pi = flt.transition_matrix(self.F.shape[0])
        self.rho1, self.rho2 = np.deg2rad(p.rho1_deg), np.deg2rad(p.rho2_deg)
        self.pos = sc.uav_pos.copy()
        self.heading = sc.uav_heading.copy()
        self.modes = [True]  # u_0 = active
        sp, sv = p.init_pos_sigma_m, p.init_vel_sigma_mps
        P0 = np.diag(np.tile([sp**2, sv**2, 25.0], 3))

        def init(x_true):
            x = x_true.copy()
            x[POS] += self.rng.normal(0, sp, 3)
            x[POS + 1] += self.rng.normal(0, sv, 3)
            return x

        # per UAV, per target: IMM, logic, existence
        self.tracks = [[{"imm": flt.IMM.init(init(sc.target_truth[q, 0])[None], P0, self.F, self.Qm, self.Pi),
                         "logic": track_logic.TrackLogic(n_keep=p.delete_misses,
                                                         state=track_logic.TrackState.CONFIRMED), "ex": 0.99}
                        for q in range(sc.Q)] for _ in range(sc.S)]
        # jammer tracks (chosen here): IMM of CV (q = JAM_Q) and CA (q = JAM_CA_Q), initial acceleration
        # variance 1 (m/s²)².  An IMM with CT(±ω) models lags badly while the jammer is not observed
        # (the mixture of left and right arcs falls behind a straight leg: 2 km after 40 s).
        mods = [motion.cv(p.dt_s, JAM_Q, 9), motion.ca(p.dt_s, JAM_CA_Q)]
        self.Fj, self.Qj = np.stack([m_[0] for m_ in mods]), np.stack([m_[1] for m_ in mods])
        P0j = np.diag(np.tile([sp**2, sv**2, 1.0], 3))
        self.jam = flt.IMM.init(np.array([init(sc.jammer_truth[j, 0]) for j in range(sc.J)]), P0j, self.Fj, self.Qj,
                                flt.transition_matrix(2))
        self.loss = [track_logic.BeamLossMonitor(range_gate=p.loss_range_gate_m, steps=p.loss_steps)
                     for _ in range(sc.Q)]
        self.fused = [self.tracks[0][q]["imm"].estimate() for q in range(sc.Q)]
        self.fused = [(x[0], P[0]) for x, P in self.fused]
        # prediction model of the RHC's PCRLB (4.13): the IMM's CV model (chosen here)
        self.Fp, self.Gp = self.F[0], self.Qm[0]

    # ------------------------------------------------------------------ scan
    def _true_pd(self, k, s, q):
        sc = self.sc
        tq = sc.target_truth[q, k, POS]
        js = sc.jammer_truth[:, k, POS]
        th_qj = detection.los_angle(tq, self.pos[s], js)  # θ(x_q, s, x_j)
        xj, _ = self.jam.estimate()
        th_jj = detection.los_angle(js, self.pos[s], xj[:, POS])  # θ(x_j, s, x̂_j)
        L = sc.instance.anti_jamming_steps
        aj = not all(self.modes[-L - 1:-1]) if len(self.modes) > 1 else False  # passive in the last L scans
        D = np.linalg.norm(tq - self.pos[s])
        return float(detection.pd_model(D, th_qj, th_jj, anti_jamming=aj, epsilon=sc.epsilon,
                                        rho1=self.rho1, rho2=self.rho2)), th_qj  # (4.33)-(4.35)

    def _jammed_estimate(self):
        """(S, Q) bool: the radar's own view — estimated target LOS within ρ1 of an estimated jammer LOS."""
        xj, _ = self.jam.estimate()
        return np.array([[bool((detection.los_angle(self.fused[q][0][POS], self.pos[s], xj[:, POS]) < self.rho1).any())
                          for q in range(self.sc.Q)] for s in range(self.sc.S)])

    def _cue_ok(self, s: int, q: int) -> bool:
        """Another UAV holds a confirmed track of q and its fused estimate is in UAV s's FOV."""
        others = any(self.tracks[s2][q]["logic"].state is track_logic.TrackState.CONFIRMED
                     for s2 in range(self.sc.S) if s2 != s)
        return others and bool(measurement.in_fov(self.fused[q][0][POS], self.pos[s], self.heading[s]))

    def scan(self, k: int, active: bool) -> tuple[np.ndarray, np.ndarray]:
        """Truth at step k, the radars' scan in mode ``active``, tracking, fusion: (corrupted (Q,), lost (Q,))."""
        sc = self.sc
        # jammer tracks predicted to k first: θ(x_j,k, s_k, x̂_j,k) of (4.35) and the jammed flags compare the
        # truth at k with the estimate *at k* (the k−1 estimate lagged one 168 m step, ≈ 0.4° at 25 km)
        self.jam.predict()
        jammed = self._jammed_estimate()
        corrupted = np.zeros(sc.Q, dtype=bool)
        for s in range(sc.S):
            for q in range(sc.Q):
                th = detection.los_angle(sc.target_truth[q, k, POS], self.pos[s], sc.jammer_truth[:, k, POS])
                corrupted[q] |= bool(detection.corruption_state(th, self.rho1, self.rho2) > 0)
        if active:
            for s in range(sc.S):
                Z = [measurement.false_alarms(self.rng, self.heading[s], "radar")]
                Rq = [self.R] * sc.Q  # noise of each target's return (the radar knows a detection's SNR)
                for q in range(sc.Q):
                    tq = sc.target_truth[q, k]
                    if measurement.in_fov(tq[POS], self.pos[s], self.heading[s]):
                        pd, _ = self._true_pd(k, s, q)
                        if self.snr_pfa is not None:
                            Rq[q] = self.R * float(detection.noise_variance_scale(pd, self.snr_pfa))
                        if self.rng.random() < pd:
                            Z.append(measurement.measure("radar", tq, self.pos[s], self.rng, Rq[q])[None])
                Z = np.vstack(Z)
                for q in range(sc.Q):
                    tr = self.tracks[s][q]
                    if tr["logic"].state is track_logic.TrackState.DELETED and self._cue_ok(s, q):
                        # cued re-initiation (chosen here): another UAV still holds a confirmed track of q, so
                        # this UAV restarts a *tentative* track from the fused estimate; it must be confirmed by
                        # its own measurements (M_CONFIRM of N_CONFIRM) before it is fused again
                        x, P = self.fused[q]
                        tr.update(imm=flt.IMM.init(x[None], P, self.F, self.Qm, self.Pi),
                                  logic=track_logic.TrackLogic(n_keep=sc.instance.delete_misses,
                                                               state=track_logic.TrackState.TENTATIVE), ex=0.5,
                                  cues=tr.get("cues", 0) + 1)
                    if tr["logic"].state is track_logic.TrackState.DELETED:
                        continue
                    imm = tr["imm"]
                    imm.predict()
                    xp = imm.cbar[0] @ imm.x[0]
                    obs = bool(measurement.in_fov(xp[POS], self.pos[s], self.heading[s]))
                    pd_irf = tr["logic"].pd_estimate(0.8) if obs else 0.0  # M_c/N_c (§4.4.1)
                    res = asc.imm_ipda_step(imm, 0, Z if obs else np.zeros((0, 3)), "radar", self.pos[s], Rq[q],
                                            min(max(pd_irf, 0.05), 0.99) if obs else 0.0,
                                            measurement.CLUTTER_DENSITY, tr["ex"])
                    asc.imm_finish_scan(imm)
                    tr["ex"] = max(res.existence, 1e-3)
                    tr["logic"].record(obs, bool(res.validated.any()) if obs else False, jammed=jammed[s, q])
            self.jam.skip_update()
        else:
            for s in range(sc.S):
                for q in range(sc.Q):
                    tr = self.tracks[s][q]
                    if tr["logic"].state is not track_logic.TrackState.DELETED:
                        tr["imm"].predict()
                        tr["imm"].skip_update()
                        tr["logic"].record(False, False, jammed=jammed[s, q])
            first = True
            for s in range(sc.S):
                jt = sc.jammer_truth[:, k]
                seen = np.array([bool(measurement.in_fov(jt[j, POS], self.pos[s], self.heading[s]))
                                 and self.rng.random() < sc.instance.pd_jammer_passive for j in range(sc.J)])
                if not seen.any():
                    continue
                z = measurement.measure("aoa", jt, self.pos[s], self.rng, self.Ra)
                if not first:
                    self.jam.cbar = self.jam.mu.copy()  # second sensor of the same scan: no new mixing
                self.jam.update(z, "aoa", np.repeat(self.pos[s][None], sc.J, 0), self.Ra, mask=seen)
                first = False
            self.jam.skip_update()
        # fusion and loss
        lost = np.zeros(sc.Q, dtype=bool)
        for q in range(sc.Q):
            alive = [self.tracks[s][q] for s in range(sc.S)
                     if self.tracks[s][q]["logic"].state is track_logic.TrackState.CONFIRMED]
            if alive:
                ests = [t["imm"].estimate() for t in alive]
                xs = np.array([e[0][0] for e in ests])
                Ps = np.array([e[1][0] for e in ests])
                self.fused[q] = fusion.fuse(xs, Ps, "ci") if len(alive) > 1 else (xs[0], Ps[0])
            x, P = self.fused[q]
            lost[q] = self.loss[q].update(sc.target_truth[q, k, POS], x[POS], self.pos, deleted=not alive)
        return corrupted, lost

    # ------------------------------------------------------------------ RHC problem
    def problem(self, k: int) -> StepProblem:
        """The step problem (4.30) at step k from the fused estimates and the tracks' M_c/N_c (§4.4.1)."""
        sc, p = self.sc, self.sc.instance
        H = p.horizon_steps
        Fh = [np.linalg.matrix_power(self.Fp, h) for h in range(1, H + 1)]
        tp = np.array([[Fh[h] @ self.fused[q][0] for h in range(H)] for q in range(sc.Q)])
        xj, Pj = self.jam.estimate()
        Fj, Gj = self.Fj[0], self.Qj[0]  # jammer prediction: the jammer IMM's CV model
        Fjh = [np.linalg.matrix_power(Fj, h) for h in range(1, H + 1)]
        jp = np.array([[(Fjh[h] @ xj[j])[POS] for h in range(H)] for j in range(sc.J)])
        err = np.empty((sc.S, sc.J, H))
        err_p = np.empty((sc.S, sc.J, H))  # the same if the scan at k+1 is passive (pattern u_{k+1} = 0)
        Pc = Pj.copy()
        for h in range(H):
            Pc = Fj @ Pc @ Fj.T + Gj
            if h == 0:
                # AOA update of the passive scan at k+1 by every UAV that has the jammer in its FOV (current
                # UAV positions and headings: chosen approximation; the jammers are 10–30 km away)
                I = np.zeros((sc.J, 3, 3))
                for s in range(sc.S):
                    vis = measurement.in_fov(jp[:, 0], self.pos[s], self.heading[s]).astype(float)
                    I += pcrlb.position_information("aoa", jp[:, 0], self.pos[s], self.Ra,
                                                    weight=p.pd_jammer_passive * vis)
                B = Pc[:, :, POS]
                Pp = Pc - B @ np.linalg.solve(np.eye(3) + I @ B[:, POS, :], I) @ np.swapaxes(B, -1, -2)
                Pp = 0.5 * (Pp + np.swapaxes(Pp, -1, -2))
            else:
                Pp = Fj @ Pp @ Fj.T + Gj
            for s in range(sc.S):
                err[s, :, h] = _angle_error(Pc[:, POS][:, :, POS], jp[:, h] - self.pos[s])
                err_p[s, :, h] = _angle_error(Pp[:, POS][:, :, POS], jp[:, h] - self.pos[s])
        P0 = np.array([self.fused[q][1] for q in range(sc.Q)])
        # §4.4.1: P_d in the IRF = M_c/N_c of each UAV's track over its last N_c un-jammed frames (passive
        # frames count as misses, frames the radar estimated as jammed are left out so that (4.34)-(4.35)
        # do not apply the jamming loss twice); the prior while fewer frames exist is the range law (4.33)
        # at the current estimated range (chosen here)
        pdt = np.array([[self.tracks[s][q]["logic"].pd_frames(
            float(detection.pd_range(np.linalg.norm(self.fused[q][0][POS] - self.pos[s]), sc.epsilon)))
            for q in range(sc.Q)] for s in range(sc.S)])
        return StepProblem(pos0=self.pos.copy(), heading0=self.heading.copy(), P0=P0, F=self.Fp, Gamma=self.Gp,
                           target_pred=tp, jammer_pred=jp, jammer_angle_error=err,
                           passive_now=tuple(not m for m in self.modes[-p.anti_jamming_steps:]),  # k−L+1..k (§4.4.1)
                           epsilon=sc.epsilon, decay=np.array(p.decay[:H]), w=np.array(p.penalty_weights_per_m),
                           alpha=np.array(p.alpha), limits=p.limits(),
                           max_bank=np.deg2rad(p.max_bank_deg), max_fpa=np.deg2rad(p.max_fpa_deg),
                           L=p.anti_jamming_steps, pd_track=pdt, jammer_angle_error_passive=err_p,
                           expected_pd=p.expected_pd, k=k, R=self.R, snr_pfa=self.snr_pfa)


@dataclass
class MissionMetrics:
    """Metrics of one run (per target q: lists of length Q).  ``to_dict()`` is the JSON row of the Monte Carlo."""

    sse_c: list[float]  # Σ squared fused position errors (m²) over the tracked steps with the target corrupted
    n_c: list[int]  # number of those steps
    sse_nc: list[float]  # the same, target not corrupted
    n_nc: list[int]
    lost: list[bool]  # track lost (track_logic.BeamLossMonitor)
    lost_step: list[int]  # step of the loss, −1 if never lost
    passive: int  # passive scans
    steps: int  # scans of the mission
    decision_ms_mean: float
    decision_ms_max: float
    decision_ms_p95: float
    error_steps: int = 0  # decisions the evaluator rejected (StepResult.verified → error)
    record: dict | None = field(default=None, repr=False)  # trajectories, estimates, modes (record=True)

    def to_dict(self) -> dict:
        """The fields in order, ``record`` only when it was kept."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "record"}
        if self.record is not None:
            out["record"] = self.record
        return out


def verified_step(prob: StepProblem, res: StepResult) -> StepResult:
    """``res`` re-scored by the evaluator: ``error`` when its claim disagrees or its plan is missing."""
    if not res.decision.has_plan:
        return replace(res, status=Status.ERROR,
                       message="decision without the plan over the horizon: its objective cannot be re-scored")
    return res.verified(score(prob, res.decision))


def run_mission(sc: EcmScenario, decide: DecisionMaker, seed: int, record: bool = False) -> MissionMetrics:
    """One Monte Carlo run of ``sc``: truth and measurement draws from ``seed``, the decision maker's from
    ``np.random.default_rng([seed, 1])``; every decision is re-scored (``verified_step``)."""
    m = EcmMission(sc, seed)
    drng = np.random.default_rng([seed, 1])
    Q = sc.Q
    sse_c, n_c, sse_nc, n_nc = np.zeros(Q), np.zeros(Q, int), np.zeros(Q), np.zeros(Q, int)
    lost_any, lost_step = np.zeros(Q, bool), [-1] * Q
    passive, errors, decision_ms = 0, 0, []
    rec = {"uav": [m.pos.copy()], "est": [], "corrupt": [], "modes": [True], "objective": [],
           "status": []} if record else None
    dec = None
    for k in range(1, sc.steps + 1):
        if dec is not None:
            m.pos, m.heading = kinematics.step(m.pos, m.heading, dec.next_bank, dec.next_fpa)  # (4.2)-(4.4)
            m.modes.append(dec.next_mode)
        active = m.modes[-1]
        passive += int(not active)
        corrupted, lost = m.scan(k, active)
        for q in range(Q):
            if lost[q] and not lost_any[q]:
                lost_any[q], lost_step[q] = True, k
            if lost_any[q]:
                continue
            e2 = float(np.sum((m.fused[q][0][POS] - sc.target_truth[q, k, POS]) ** 2))
            if corrupted[q]:
                sse_c[q] += e2
                n_c[q] += 1
            else:
                sse_nc[q] += e2
                n_nc[q] += 1
        if record:
            rec["uav"].append(m.pos.copy())
            rec["est"].append([m.fused[q][0][POS].copy() for q in range(Q)])
            rec["corrupt"].append(corrupted.copy())
            rec["modes"].append(active)
        if k < sc.steps:
            prob = m.problem(k)
            t0 = time.perf_counter()
            res = decide(prob, drng)
            decision_ms.append(1e3 * (time.perf_counter() - t0))
            res = verified_step(prob, res)
            errors += int(res.status is Status.ERROR)
            dec = res.decision
            if record:
                rec["objective"].append(res.objective)
                rec["status"].append(res.status.value)
    dm = np.array(decision_ms) if decision_ms else np.zeros(1)
    out = MissionMetrics(sse_c=sse_c.tolist(), n_c=n_c.tolist(), sse_nc=sse_nc.tolist(), n_nc=n_nc.tolist(),
                         lost=lost_any.tolist(), lost_step=lost_step, passive=passive, steps=sc.steps,
                         decision_ms_mean=float(dm.mean()), decision_ms_max=float(dm.max()),
                         decision_ms_p95=float(np.percentile(dm, 95)), error_steps=errors)
    if record:
        out.record = {"uav": np.array(rec["uav"]).tolist(), "est": np.array(rec["est"]).tolist(),
                      "corrupt": np.array(rec["corrupt"]).tolist(), "modes": rec["modes"],
                      "objective": rec["objective"], "status": rec["status"],
                      "target": sc.target_truth[:, :, POS].tolist(), "jammer": sc.jammer_truth[:, :, POS].tolist()}
    return out
