"""§3.7 mobile 3D search-and-track scenarios (thesis §3.4–3.5, §3.7) as validated instances.

Embedded as ``sat/fixed-target`` and ``sat/random-target`` (JSON under
``instances/library/data/sat/``).  Every value the thesis states is taken from §3.7;
every other value is in the JSON with a ``chosen`` entry saying "not stated; chosen"
(listed again in ``SatInstance.chosen``).  SI units inside (m, s, rad); degrees only in
the fields that end in ``_deg``.  Field names carry their unit (``_m``, ``_s``, ``_m_s``,
``_m2_s3``) where it is not obvious.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from airsurv_opt.instances.sat_sensors import S1, S2, SensorModel
from airsurv_opt.instances.validation import build_validated

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SatParams:
    """Fixed parameters of the §3.7 scenario (values the thesis states, others chosen and said so)."""

    speed_m_s: float = 50.0  # V of §3.7
    dt_s: float = 1.0  # T (not stated in §3.7; chosen: 1 s like §4.6)
    max_bank_deg: float = 30.0  # Θ (3.23), §3.7
    max_fpa_deg: float = 12.0  # Ψ (3.24), §3.7
    h_min_m: float = 500.0  # (3.15), §3.7
    h_max_m: float = 5000.0  # (3.15), §3.7
    d_centroid_min_m: float = 1000.0  # d_{s-p} of (3.17): UAV-to-centroid, §3.7
    d_ss_min_m: float = 200.0  # (3.18), §3.7
    d_ss_max_m: float = float("inf")  # (3.19); §3.7 enforces b4 = 1 but states no value
    b: tuple[int, int, int, int] = (1, 1, 1, 1)  # constraint switches of (3.43), §3.7
    penalty_u: float = 1e6  # 𝒰 of (3.39)–(3.42), per metre of violation (not stated; chosen)
    scans_per_step: int = 6  # M of (3.30), §3.7
    s1: SensorModel = S1  # radar on the centroid (3.25); noise / P_d not stated; chosen (sat_sensors)
    s2: SensorModel = S2  # passive scanner (3.26)–(3.27); noise / P_d not stated; chosen (sat_sensors)
    g_m_s2: float = 9.80665  # g of (3.20)


# field names before the unit suffixes; a file using one gets an error naming the new name
RENAMED = {"uav_start": "uav_start_m", "speed": "speed_m_s", "dt": "dt_s", "h_min": "h_min_m",
           "h_max": "h_max_m", "d_centroid_min": "d_centroid_min_m", "d_ss_min": "d_ss_min_m",
           "d_ss_max": "d_ss_max_m", "space_size": "space_size_m", "space_est_size": "space_est_size_m",
           "cube_size": "cube_size_m", "centroid0": "centroid0_m", "centroid_velocity": "centroid_velocity_m_s",
           "psd": "psd_m2_s3", "init_pos_sigma": "init_pos_sigma_m", "init_vel_sigma": "init_vel_sigma_m_s",
           "scan_m": "scans_per_step", "target_offset": "target_offset_m", "target_psd": "target_psd_m2_s3",
           "target_init_vel_sigma": "target_init_vel_sigma_m_s", "s1_sigma_range": "s1_sigma_range_m",
           "rho_ref": "rho_ref_m"}


class SatInstance(BaseModel):
    """One §3.7 scenario: UAV group, mobile search space, targets, sensors, rules."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1)
    description: str = ""
    chosen: dict[str, str] = Field(default_factory=dict, description="values not stated in the thesis; chosen")
    # --- UAVs (§3.7)
    uav_start_m: tuple[Vec3, ...] = Field(description="initial UAV positions")
    uav_heading_deg: tuple[float, ...] = Field(description="initial headings χ (from east, CCW)")
    groups: tuple[tuple[int, ...], ...] = Field(description="UAV indices per group (3.31)")
    speed_m_s: float = Field(gt=0, description="V")
    dt_s: float = Field(gt=0, description="T")
    max_bank_deg: float = Field(gt=0, lt=90, description="Θ (3.23)")
    max_fpa_deg: float = Field(gt=0, lt=90, description="Ψ (3.24)")
    h_min_m: float = Field(description="(3.15) minimum altitude")
    h_max_m: float = Field(description="(3.15) maximum altitude")
    d_centroid_min_m: float = Field(ge=0, description="d_s-p of (3.17): UAV-to-centroid")
    d_ss_min_m: float = Field(ge=0, description="(3.18) minimum UAV-to-UAV distance")
    d_ss_max_m: float = Field(gt=0, description="(3.19) maximum UAV-to-UAV distance")
    b: tuple[int, int, int, int] = Field(description="constraint switches of (3.43)")
    penalty_u: float = Field(gt=0, description="𝒰 of (3.39)–(3.42), per metre of violation")
    # --- search space (§3.7)
    space_size_m: Vec3 = Field(description="true cuboid length, width, height")
    space_est_size_m: Vec3 = Field(description="estimated cuboid used for the cube layout")
    cube_size_m: float = Field(gt=0, description="cube edge")
    centroid0_m: Vec3 = Field(description="initial centroid")
    centroid_velocity_m_s: Vec3 = Field(description="centroid velocity")
    psd_m2_s3: Vec3 = Field(description="process-noise PSD diag[S_x, S_y, S_z] of the centroid")
    init_pos_sigma_m: float = Field(gt=0, description="initial centroid track position error std")
    init_vel_sigma_m_s: float = Field(gt=0, description="initial centroid track velocity error std")
    centroid_fusion: Literal["information", "ci"] = Field(description="track-to-track fuser of the centroid tracks")
    # --- scanning and rules (§3.4, §3.7)
    scans_per_step: int = Field(ge=1, description="M of (3.30): items each group scans per step")
    n_end: int = Field(ge=1, description="N_end: scans per cube before the mission ends")
    start_threshold: float = Field(gt=0, description="start-rule threshold on the largest eigenvalue "
                                                     "(m² for start_rule 'eigenvalue', m for 'sqrt_eigenvalue')")
    start_rule: Literal["eigenvalue", "sqrt_eigenvalue"] = Field(
        description="compare the largest eigenvalue (m²) or its square root (m) with the threshold")
    max_steps: int = Field(ge=1, description="guard: a mission stops here if its end rule has not fired")
    # --- targets
    target_mode: Literal["fixed", "random"]
    target_offset_m: Vec3 | None = Field(None, description="fixed target position w.r.t. the centroid")
    track_steps_after_detection: int | None = Field(
        None, ge=1, description="random-target variant: steps tracked after the detection step")
    target_psd_m2_s3: Vec3 = Field(description="process-noise PSD of the target tracks' CV model")
    target_init_vel_sigma_m_s: float = Field(gt=0, description="velocity std of a new target track")
    clutter_density_s1: float = Field(gt=0, description="λ assumed by the centroid IPDA (per m·rad²)")
    clutter_density_s2: float = Field(gt=0, description="λ assumed by the target IPDA (per rad²)")
    # --- sensors (§3.7 says radar / passive; noise and P_d(range) of Fig. 3.23)
    s1_sigma_range_m: float = Field(gt=0, description="S1 range noise std")
    s1_sigma_angle_deg: float = Field(gt=0, description="S1 azimuth/elevation noise std")
    s1_pd: tuple[float, float, float] = Field(description="S1 P_d(r) law: p_max, r_50 (m), width (m)")
    s2_sigma_angle_deg: float = Field(gt=0, description="S2 azimuth/elevation noise std")
    s2_pd: tuple[float, float, float] = Field(description="S2 P_d(r) law: p_max, r_50 (m), width (m)")
    # --- importance factors (3.33) and weights (3.44)
    delta_recovery_steps: float = Field(gt=0, description="τ_δ of δ_τ = 1 − exp(−(k − k_τ)/τ_δ)")
    rho_ref_m: float = Field(gt=0, description="r_ref of ρ_t = min(1, √tr P_pos / r_ref)")
    w_search: tuple[float, float, float] = Field(description="w_o, w_c, w_d while no target is detected")
    w_track: tuple[float, float, float] = Field(description="w once a target is detected, some cube never scanned")
    w_track_all: tuple[float, float, float] = Field(description="w once a target is detected and all cubes scanned")
    w_o_uncertain: float = Field(ge=0, le=1, description="w_o when the centroid uncertainty exceeds the threshold")

    @model_validator(mode="before")
    @classmethod
    def _no_old_names(cls, data):
        if isinstance(data, dict):
            for old, new in RENAMED.items():
                if old in data:
                    raise ValueError(f"{old}: renamed to '{new}' (unit in the name)")
        return data

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.uav_start_m)
        if n < 1:
            raise ValueError("uav_start_m: at least one UAV")
        if len(self.uav_heading_deg) != n:
            raise ValueError(f"uav_heading_deg: has {len(self.uav_heading_deg)} entries for {n} UAVs")
        flat = sorted(i for g in self.groups for i in g)
        if flat != list(range(n)) or any(len(g) == 0 for g in self.groups):
            raise ValueError(f"groups: must partition the UAV indices 0..{n - 1}, got {list(self.groups)}")
        if self.h_min_m > self.h_max_m:
            raise ValueError(f"h_min_m: {self.h_min_m} > h_max_m {self.h_max_m}")
        for i, p in enumerate(self.uav_start_m):
            if not all(math.isfinite(v) for v in p):
                raise ValueError(f"uav_start_m: UAV {i} position not finite")
            if not self.h_min_m <= p[2] <= self.h_max_m:
                raise ValueError(f"uav_start_m: UAV {i} altitude {p[2]} outside [{self.h_min_m}, {self.h_max_m}]")
        if self.d_ss_max_m < self.d_ss_min_m:
            raise ValueError(f"d_ss_max_m: {self.d_ss_max_m} < d_ss_min_m {self.d_ss_min_m}")
        if any(v not in (0, 1) for v in self.b):
            raise ValueError(f"b: entries must be 0 or 1, got {list(self.b)}")
        for i, (s, e) in enumerate(zip(self.space_size_m, self.space_est_size_m)):
            if s <= 0 or e <= 0:
                raise ValueError("space_size_m: dimensions must be > 0")
            if e < s:
                raise ValueError(f"space_est_size_m: axis {i} ({e} m) smaller than the true space ({s} m)")
            q = e / self.cube_size_m
            if abs(q - round(q)) > 1e-9:
                raise ValueError(f"space_est_size_m: axis {i} ({e} m) is not a multiple of "
                                 f"cube_size_m {self.cube_size_m}")
        if any(v < 0 for v in self.psd_m2_s3) or any(v < 0 for v in self.target_psd_m2_s3):
            raise ValueError("psd_m2_s3: spectral densities must be >= 0")
        nc = self.n_cubes
        if self.scans_per_step > nc:
            raise ValueError(f"scans_per_step: M = {self.scans_per_step} exceeds the {nc} cubes")
        if self.target_mode == "fixed":
            if self.target_offset_m is None:
                raise ValueError("target_offset_m: a fixed-target scenario needs target_offset_m")
            for i, (o, s) in enumerate(zip(self.target_offset_m, self.space_size_m)):
                if abs(o) > s / 2:
                    raise ValueError(f"target_offset_m: axis {i} offset {o} outside the space (±{s / 2})")
        if self.target_mode == "random" and self.track_steps_after_detection is None:
            raise ValueError("track_steps_after_detection: the random-target variant needs it")
        for key in ("s1_pd", "s2_pd"):
            pmax, r50, w = getattr(self, key)
            if not 0 < pmax <= 1 or r50 <= 0 or w <= 0:
                raise ValueError(f"{key}: need 0 < p_max <= 1, r_50 > 0, width > 0")
        for key in ("w_search", "w_track", "w_track_all"):
            if any(v < 0 for v in getattr(self, key)):
                raise ValueError(f"{key}: weights must be >= 0")
        unknown = sorted(set(self.chosen) - set(type(self).model_fields))
        if unknown:
            raise ValueError(f"chosen: {', '.join(unknown)} not a field of the instance")
        return self

    # ----------------------------------------------------------------- derived
    @property
    def n_uavs(self) -> int:
        return len(self.uav_start_m)

    @property
    def grid(self) -> tuple[int, int, int]:
        return tuple(int(round(e / self.cube_size_m)) for e in self.space_est_size_m)  # type: ignore[return-value]

    @property
    def n_cubes(self) -> int:
        nx, ny, nz = self.grid
        return nx * ny * nz

    def cube_offsets(self) -> np.ndarray:
        """(Nc, 3) cube centres relative to the estimated centroid; index = (ix·ny + iy)·nz + iz."""
        nx, ny, nz = self.grid
        c = self.cube_size_m
        ax = [(np.arange(n) - (n - 1) / 2) * c for n in (nx, ny, nz)]
        X, Y, Z = np.meshgrid(*ax, indexing="ij")
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], -1)

    def cube_index(self) -> np.ndarray:
        """(Nc, 3) integer (ix, iy, iz) of every cube, in the order of :meth:`cube_offsets`."""
        nx, ny, nz = self.grid
        I, J, K = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
        return np.stack([I.ravel(), J.ravel(), K.ravel()], -1)

    def sat_params(self) -> SatParams:
        """The decision contract's :class:`SatParams` (sensors built from this instance)."""
        s1 = SensorModel(kind="radar", sigma_range_m=self.s1_sigma_range_m,
                         sigma_angle_rad=math.radians(self.s1_sigma_angle_deg), pd_max=self.s1_pd[0],
                         pd_r50_m=self.s1_pd[1], pd_width_m=self.s1_pd[2])
        s2 = SensorModel(kind="aoa", sigma_range_m=float("nan"), sigma_angle_rad=math.radians(self.s2_sigma_angle_deg),
                         pd_max=self.s2_pd[0], pd_r50_m=self.s2_pd[1], pd_width_m=self.s2_pd[2])
        return SatParams(speed_m_s=self.speed_m_s, dt_s=self.dt_s, max_bank_deg=self.max_bank_deg,
                         max_fpa_deg=self.max_fpa_deg, h_min_m=self.h_min_m, h_max_m=self.h_max_m,
                         d_centroid_min_m=self.d_centroid_min_m, d_ss_min_m=self.d_ss_min_m,
                         d_ss_max_m=self.d_ss_max_m, b=tuple(self.b), penalty_u=self.penalty_u,
                         scans_per_step=self.scans_per_step, s1=s1, s2=s2)

    def with_(self, **changes: Any) -> "SatInstance":
        """A validated copy with ``changes`` applied."""
        data = self.model_dump()
        data.update(changes)
        return make_sat_instance(source=f"{self.name} (modified)", **data)


def make_sat_instance(source: str = "<data>", **fields: Any) -> SatInstance:
    """Build a :class:`SatInstance`; validation errors become one-line InstanceErrors naming the field."""
    return build_validated(SatInstance, source, dict(fields))
