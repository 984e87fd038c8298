"""Chapter 4 ECM tracking scenarios (§4.6.1, §4.6.2) as validated instances.

Embedded as ``ecm/4.6.1`` and ``ecm/4.6.2`` (JSON under ``instances/library/data/ecm/``); a JSON file
of the same fields is read by ``instances.library.open_instance("ecm", path)``.  Every value is in the
JSON: UAV start states, target trajectory specs (start state and segments), jammer racetracks, and the
parameters of the mission and of the receding-horizon problem (4.30).  What the thesis gives is taken
from §4.6 (V, T, Θ, Ψ, H = 3, L = 3, the distance and altitude limits, α1…α6, ρ1, ρ2, ε, the initial
UAV / target / jammer states); every other value is **chosen here** and listed, with its reason, in the
instance's ``chosen_here``.

SI units inside (m, s, rad); field names carry the unit where it is not obvious, degrees only in the
fields that end in ``_deg``.  ``EcmInstance`` is the validated data; ``EcmScenario`` the scenario the
mission flies: the data plus the sampled truth of the targets (``estimation.trajectories.generate``)
and the jammers (``estimation.motion.racetrack``) at every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from airsurv_opt.errors import InstanceError
from airsurv_opt.estimation import detection, kinematics, measurement, track_logic, trajectories
from airsurv_opt.estimation.motion import racetrack
from airsurv_opt.instances.validation import build_validated

Vec3 = tuple[float, float, float]
_FROZEN = ConfigDict(frozen=True, extra="forbid")


class UavStart(BaseModel):
    """Initial state of one UAV (§4.6.1, §4.6.2)."""

    model_config = _FROZEN
    pos_m: Vec3
    heading_deg: float = Field(description="χ_0, from east (x), counter-clockwise")


class TargetStart(BaseModel):
    """Initial state of a target trajectory."""

    model_config = _FROZEN
    pos_m: Vec3
    speed_mps: float = Field(gt=0)
    heading_deg: float = Field(description="from east (x), counter-clockwise")
    climb_mps: float = Field(0.0, description="vertical speed, held over the whole trajectory")


class CvSegment(BaseModel):
    """Constant velocity for ``duration_s``."""

    model_config = _FROZEN
    kind: Literal["cv"]
    duration_s: float = Field(gt=0)


class CtSegment(BaseModel):
    """Coordinated turn of ``load_factor_g`` (ω = n g / V) for ``duration_s``, to the left (+1) or right (−1)."""

    model_config = _FROZEN
    kind: Literal["ct"]
    duration_s: float = Field(gt=0)
    load_factor_g: float = Field(gt=0)
    direction: Literal[1, -1] = Field(description="+1 left (counter-clockwise), -1 right")


class CaSegment(BaseModel):
    """Constant tangential acceleration for ``duration_s``."""

    model_config = _FROZEN
    kind: Literal["ca"]
    duration_s: float = Field(gt=0)
    accel_mps2: float


Segment = Annotated[Union[CvSegment, CtSegment, CaSegment], Field(discriminator="kind")]


class TargetTrajectory(BaseModel):
    """A target's truth: a start state and the segments flown one after the other; past the last segment
    the target keeps its velocity (constant velocity to the mission's end)."""

    model_config = _FROZEN
    start: TargetStart
    segments: tuple[Segment, ...] = Field(min_length=1)

    def spec(self) -> dict:
        """The trajectory in the form of ``estimation.trajectories.generate``."""
        segs = []
        for s in self.segments:
            if s.kind == "cv":
                segs.append(("cv", s.duration_s))
            elif s.kind == "ct":
                segs.append(("ct", s.duration_s, s.load_factor_g, s.direction))
            else:
                segs.append(("ca", s.duration_s, s.accel_mps2))
        st = self.start
        return {"start": {"pos": list(st.pos_m), "speed": st.speed_mps, "heading_deg": st.heading_deg,
                          "climb": st.climb_mps}, "segments": segs}


class Jammer(BaseModel):
    """A jammer on an oval (race-course) holding pattern, starting at the beginning of a straight leg."""

    model_config = _FROZEN
    start_m: Vec3
    clockwise: bool
    heading0_deg: float = Field(description="heading of the first straight leg, from east, counter-clockwise")


class EcmInstance(BaseModel):
    """One Chapter 4 scenario: UAVs, targets, jammers, radar and receding-horizon parameters."""

    model_config = _FROZEN

    name: str = Field(min_length=1)
    description: str = ""
    chosen_here: dict[str, str] = Field(default_factory=dict, description="field → why it was chosen here")
    # --- mission and UAVs (§4.6)
    steps: int = Field(ge=1, description="mission length (scans, one per dt_s)")
    dt_s: float = Field(gt=0, description="T, sampling time")
    uav_speed_mps: float = Field(gt=0, description="V")
    max_bank_deg: float = Field(gt=0, lt=90, description="Θ (4.5)")
    max_fpa_deg: float = Field(gt=0, lt=90, description="Ψ (4.6)")
    uavs: tuple[UavStart, ...] = Field(min_length=1)
    # --- receding horizon (4.21)-(4.30)
    horizon_steps: int = Field(ge=2, description="H of (4.30)")
    anti_jamming_steps: int = Field(ge=1, description="L of §4.4.1: anti-jamming within L steps of a passive scan")
    h_min_m: float = Field(description="minimum UAV altitude (4.23)")
    h_max_m: float = Field(description="maximum UAV altitude (4.23)")
    d_target_m: float = Field(ge=0, description="minimum UAV-to-target distance (4.24)")
    d_jammer_m: float = Field(ge=0, description="minimum UAV-to-jammer distance (4.25)")
    d_uav_min_m: float = Field(ge=0, description="minimum UAV-to-UAV distance (4.26)")
    d_uav_max_m: float = Field(gt=0, description="maximum UAV-to-UAV distance (4.27)")
    alpha: tuple[float, ...] = Field(description="α1…α6 of (4.23)-(4.27)")
    penalty_weights_per_m: tuple[float, ...] = Field(
        description="w1…w5 of (4.23)-(4.27): per metre of violation")
    decay: tuple[float, ...] = Field(description="a_{k+1..k+H} of (4.21)")
    # --- radar (§4.6.1)
    rho1_deg: float = Field(gt=0, description="ρ1 of (4.34)-(4.35)")
    rho2_deg: float = Field(gt=0, description="ρ2 of (4.34)-(4.35)")
    epsilon_per_m: float = Field(gt=0, description="ε of (4.33)")
    epsilon_printed_per_m: float | None = Field(None, gt=0, description="ε as printed, when read differently")
    pd_jammer_passive: float = Field(ge=0, le=1, description="detection of a jammer by a passive radar")
    expected_pd: bool = Field(description="the RHC's predicted P_d is the mean over the jammer LOS uncertainty")
    # --- tracks (Assumption 1)
    init_pos_sigma_m: float = Field(gt=0, description="initial track position error std")
    init_vel_sigma_mps: float = Field(gt=0, description="initial track velocity error std")
    # --- measurement noise, passive AOA, track deletion and track loss: not given by the thesis; the defaults are
    # the estimation modules' constants (chosen here, see their docs), varied by ``bench ecm-sensitivity``
    sigma_range_m: float = Field(measurement.SIGMA_RANGE, gt=0, description="active radar range noise std (4.14)")
    sigma_angle_mrad: float = Field(1e3 * measurement.SIGMA_ANGLE, gt=0,
                                    description="active radar azimuth / elevation noise std (4.14)")
    sigma_aoa_mrad: float = Field(1e3 * measurement.SIGMA_ANGLE, gt=0,
                                  description="passive AOA noise std of a jammer measurement (its JNR)")
    snr_noise_pfa: float | None = Field(None, gt=0, lt=1, description=(
        "None: fixed noise; else the noise variances of a return scale as SNR(0.5)/SNR(P_d), SNR of a Swerling I "
        "target at this P_fa (detection.noise_variance_scale), in the truth, the trackers and the RHC's FIM"))
    delete_misses: int = Field(track_logic.N_KEEP, ge=1,
                               description="a confirmed track is deleted after this many consecutive observable misses")
    loss_range_gate_m: float = Field(track_logic.BeamLossMonitor.range_gate, gt=0,
                                     description="track loss: range error gate of BeamLossMonitor")
    loss_steps: int = Field(track_logic.LOSS_STEPS, ge=1, description="track loss: consecutive off-beam steps")
    # --- targets and jammers
    targets: tuple[TargetTrajectory, ...] = Field(min_length=1)
    jammers: tuple[Jammer, ...] = Field(min_length=1)
    jammer_speed_mps: float = Field(gt=0)
    racetrack_leg_m: float = Field(ge=0, description="length of each straight leg")
    racetrack_radius_m: float = Field(gt=0, description="radius of the half-circle turns")

    @model_validator(mode="after")
    def _consistent(self):
        # the UAV kinematics (4.2)-(4.4) and the RHC's P_d law use the estimation modules' constants
        fixed = (("uav_speed_mps", kinematics.SPEED), ("dt_s", kinematics.DT),
                 ("rho1_deg", math.degrees(detection.RHO1)), ("rho2_deg", math.degrees(detection.RHO2)))
        for key, value in fixed:
            if not math.isclose(getattr(self, key), value, rel_tol=1e-12):
                raise ValueError(f"{key}: the models are built for {value:g}, got {getattr(self, key):g}")
        if self.rho2_deg >= self.rho1_deg:
            raise ValueError(f"rho2_deg: {self.rho2_deg} must be < rho1_deg {self.rho1_deg}")
        if self.h_min_m >= self.h_max_m:
            raise ValueError(f"h_min_m: {self.h_min_m} >= h_max_m {self.h_max_m}")
        if self.d_uav_min_m >= self.d_uav_max_m:
            raise ValueError(f"d_uav_min_m: {self.d_uav_min_m} >= d_uav_max_m {self.d_uav_max_m}")
        for key, size in (("alpha", 6), ("penalty_weights_per_m", 5)):
            if len(getattr(self, key)) != size:
                raise ValueError(f"{key}: has {len(getattr(self, key))} entries, needs {size}")
        if len(self.decay) != self.horizon_steps:
            raise ValueError(f"decay: has {len(self.decay)} entries for H = {self.horizon_steps}")
        for key in ("alpha", "penalty_weights_per_m", "decay"):
            if any(not math.isfinite(v) or v < 0 for v in getattr(self, key)):
                raise ValueError(f"{key}: entries must be finite and >= 0")
        for i, u in enumerate(self.uavs):
            if not all(math.isfinite(v) for v in u.pos_m):
                raise ValueError(f"uavs: UAV {i} position not finite")
            if not self.h_min_m <= u.pos_m[2] <= self.h_max_m:
                raise ValueError(f"uavs: UAV {i} altitude {u.pos_m[2]} outside [{self.h_min_m}, {self.h_max_m}]")
        for i, t in enumerate(self.targets):
            for j, s in enumerate(t.segments):
                if abs(round(s.duration_s / self.dt_s) * self.dt_s - s.duration_s) > 1e-9:
                    raise ValueError(f"targets: target {i} segment {j}: duration {s.duration_s} s is not a "
                                     f"multiple of dt_s {self.dt_s}")
        return self

    @property
    def S(self) -> int:
        return len(self.uavs)

    def limits(self) -> dict[str, float]:
        """The distance and altitude limits of (4.23)-(4.27), as ``evaluation.ecm.StepProblem.limits`` holds them."""
        return {"h_min": self.h_min_m, "h_max": self.h_max_m, "d_target": self.d_target_m,
                "d_jammer": self.d_jammer_m, "d_uav_min": self.d_uav_min_m, "d_uav_max": self.d_uav_max_m}


@dataclass(frozen=True)
class EcmScenario:
    """A scenario ready to fly: the validated data and the truth of targets and jammers at steps 0…steps."""

    instance: EcmInstance
    uav_pos: np.ndarray  # (S, 3) m
    uav_heading: np.ndarray  # (S,) rad
    target_truth: np.ndarray  # (Q, steps+1, 9) per-axis states [x, vx, ax, y, vy, ay, z, vz, az]
    jammer_truth: np.ndarray  # (J, steps+1, 9)

    @property
    def name(self) -> str:
        return self.instance.name

    @property
    def description(self) -> str:
        return self.instance.description

    @property
    def steps(self) -> int:
        return self.instance.steps

    @property
    def epsilon(self) -> float:
        return self.instance.epsilon_per_m

    @property
    def S(self) -> int:
        return self.uav_pos.shape[0]

    @property
    def Q(self) -> int:
        return self.target_truth.shape[0]

    @property
    def J(self) -> int:
        return self.jammer_truth.shape[0]

    def with_steps(self, steps: int) -> "EcmScenario":
        """The first ``steps`` steps of this scenario."""
        if not 1 <= steps <= self.steps:
            raise InstanceError(f"steps: must be in [1, {self.steps}], got {steps}")
        return replace(self, instance=self.instance.model_copy(update={"steps": steps}),
                       target_truth=self.target_truth[:, :steps + 1], jammer_truth=self.jammer_truth[:, :steps + 1])

    def with_(self, **changes: Any) -> "EcmScenario":
        """This scenario with instance fields changed (validated again, truth rebuilt)."""
        data = self.instance.model_dump()
        data.update(changes)
        return make_ecm_instance(source=f"{self.name} (modified)", **data)


def _target_truth(tr: TargetTrajectory, n: int, dt: float) -> np.ndarray:
    """(n+1, 9) truth of one target; past its last segment it flies on at constant velocity."""
    x = trajectories.generate(tr.spec(), dt)
    if x.shape[0] < n + 1:
        last = x[-1].copy()
        ext = [last]
        for _ in range(n + 1 - x.shape[0]):
            last = last.copy()
            last[[0, 3, 6]] += last[[1, 4, 7]] * dt
            last[[2, 5, 8]] = 0.0
            ext.append(last)
        x = np.vstack([x, np.array(ext[1:])])
    return x[:n + 1]


def build_scenario(inst: EcmInstance) -> EcmScenario:
    """Sample the truth of ``inst``'s targets and jammers at steps 0…steps."""
    n, dt = inst.steps, inst.dt_s
    t = np.arange(n + 1) * dt
    tt = [_target_truth(tr, n, dt) for tr in inst.targets]
    jt = [racetrack(t, list(j.start_m), speed=inst.jammer_speed_mps, heading0=np.deg2rad(j.heading0_deg),
                    clockwise=j.clockwise, leg=inst.racetrack_leg_m, radius=inst.racetrack_radius_m)
          for j in inst.jammers]
    return EcmScenario(instance=inst, uav_pos=np.array([u.pos_m for u in inst.uavs], dtype=float),
                       uav_heading=np.deg2rad(np.array([u.heading_deg for u in inst.uavs], dtype=float)),
                       target_truth=np.array(tt), jammer_truth=np.array(jt))


def make_ecm_instance(source: str = "<data>", **fields: Any) -> EcmScenario:
    """Library builder: validate ``fields`` (one-line InstanceErrors naming the field) and build the scenario."""
    return build_scenario(build_validated(EcmInstance, source, dict(fields)))
