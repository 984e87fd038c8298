"""Chapter 4 ECM tracking scenarios (§4.6.1, §4.6.2) as embedded, validated instances.

Everything the thesis gives is taken from §4.6 (V, Θ, Ψ, H = 3, L = 3, the distance and
altitude limits, α1…α6, ρ1, ρ2, ε, the initial UAV / target / jammer states).  Values the
thesis leaves open are **chosen here** and listed in each instance's ``chosen_here``:
penalty weights w1…w5, the receding-horizon decay factors a_{k+h}, the mission length,
the racetrack geometry and initial legs, the benchmark-like target trajectories of §4.6.2
(``estimation.trajectories``), initial track errors (Assumption 1), the passive-mode
jammer detection probability.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from airsurv_opt.errors import InstanceError
from airsurv_opt.estimation import kinematics as kin
from airsurv_opt.estimation import trajectories

COMMON = {
    # §4.6 (given)
    "dt": 1.0, "speed": kin.SPEED, "max_bank_deg": 30.0, "max_fpa_deg": 15.0, "H": 3, "L": 3,
    "h_min": 200.0, "h_max": 6000.0, "d_target": 500.0, "d_jammer": 600.0, "d_uav_min": 200.0,
    "d_uav_max": 10_000.0, "alpha": [0.8, 1.25, 1.25, 1.25, 1.25, 0.8], "rho1_deg": 6.0, "rho2_deg": 2.0,
    # chosen here
    "w": [50.0, 50.0, 50.0, 50.0, 50.0],  # w1..w5 of (4.23)-(4.27): per metre of violation
    "decay": [1.0, 1.0, 1.0],  # a_{k+1..k+H} of (4.21); < 1 would favour u_{k+1} = 0 (its terms sit later)
    "pd_jammer_passive": 0.99,  # detection of a jammer by a passive radar (emitter)
    "init_pos_sigma": 50.0, "init_vel_sigma": 10.0,  # Assumption 1: initial track errors (m, m/s)
    # the RHC's predicted P_d is the expectation over the jammer LOS uncertainty (three sigma points of θ,
    # ``estimation.predictive.los_sigma_points``); false: θ from the jammer estimate alone
    "expected_pd": True,
}

SCENARIOS: dict[str, dict] = {
    "4.6.1": {
        "description": "§4.6.1: two UAVs, one target, two racetrack jammers (thesis values; "
                       "w1..w5, decay, racetrack legs/initial headings, 150 s length chosen here)",
        "uav_pos": [[-6000.0, 4000.0, 500.0], [-6000.0, -4000.0, 500.0]], "uav_heading_deg": [0.0, 0.0],
        "targets": ["thesis-4.6.1"],
        "jammers": [{"start": [26000.0, -3000.0, 3050.0], "clockwise": True, "heading0_deg": -90.0},
                    {"start": [26000.0, 3000.0, 3050.0], "clockwise": False, "heading0_deg": 90.0}],
        "jammer_speed": 168.0, "racetrack_leg": 8000.0, "racetrack_radius": 3000.0,
        "epsilon": 4.5e-5, "steps": 150,
        "chosen_here": ["w", "decay", "racetrack_leg", "racetrack_radius", "jammers.heading0_deg", "steps",
                        "pd_jammer_passive", "init_pos_sigma", "init_vel_sigma", "expected_pd"],
    },
    "4.6.2": {
        "description": "§4.6.2: two UAVs, two maneuvering targets (benchmark-like trajectories chosen here), "
                       "two racetrack jammers",
        "uav_pos": [[40000.0, 50000.0, 500.0], [50000.0, 50000.0, 500.0]], "uav_heading_deg": [-90.0, -90.0],
        # The thesis's targets come from benchmark [4] and are shown in Fig. 4.4 only.  Chosen here: the
        # core's "benchmark-like" segment lists (turns, acceleration) at 200 / 220 m/s, started 7–9 km
        # south of the UAVs (from the core's 21 and 32 km, (4.33) gives P_d = 0.1 and every track is
        # deleted within ~10 s), at 1.8 / 1.7 km altitude and headings such that the jamming geometry is
        # close to the one §4.6.2 describes for Fig. 4.5: target 2 within 6° of a jammer's LOS from ~35 s
        # to ~45 s (thesis: 35–54 s; here for UAV 1 only), target 1 in shorter intervals, never for both
        # UAVs at once (UAV 1 ~41–47 s, UAV 2 ~56–69 s; measured on seeds 0–2 of JPPAPS-GA, PPA9P1 and
        # PPA1P1).  The earlier choice (3 / 4 km altitude, far above the jammers' elevation as seen from
        # the UAVs) left target 2 never corrupted.
        "targets": [{**trajectories.TARGET_TRAJECTORIES["benchmark-like-1"],
                     "start": {"pos": [51_700.0, 41_800.0, 1_800.0], "speed": 200.0, "heading_deg": -97.0,
                               "climb": 0.0}},
                    {**trajectories.TARGET_TRAJECTORIES["benchmark-like-2"],
                     "start": {"pos": [38_700.0, 42_700.0, 1_700.0], "speed": 220.0, "heading_deg": -56.0,
                               "climb": 0.0}}],
        "jammers": [{"start": [55000.0, -20000.0, 3000.0], "clockwise": True, "heading0_deg": 90.0},
                    {"start": [80000.0, -20000.0, 3000.0], "clockwise": True, "heading0_deg": 90.0}],
        "jammer_speed": 168.0, "racetrack_leg": 8000.0, "racetrack_radius": 3000.0,
        # §4.6.2 prints ε = 3.3e-3; per metre that makes 1 − εD < 0.1 beyond 273 m, so (4.33) would give
        # P_d = 0.1 at every tracking range (the core clips the middle branch to [0.1, 0.9]).  Chosen here:
        # ε = 3.3e-5 /m (exponent read as a typo; same form as §4.6.1's 4.5e-5).  The printed value is kept.
        "epsilon": 3.3e-5, "epsilon_printed": 3.3e-3, "steps": 160,
        "chosen_here": ["epsilon (printed 3.3e-3 read as 3.3e-5 /m)", "w", "decay", "targets (trajectories)", "racetrack_leg", "racetrack_radius",
                        "jammers.heading0_deg", "steps", "pd_jammer_passive", "init_pos_sigma", "init_vel_sigma",
                        "expected_pd"],
    },
}


@dataclass(frozen=True)
class EcmScenario:
    name: str
    description: str
    uav_pos: np.ndarray  # (S, 3)
    uav_heading: np.ndarray  # (S,) rad
    target_truth: np.ndarray  # (Q, steps+1, 9) per-axis states
    jammer_truth: np.ndarray  # (J, steps+1, 9)
    steps: int
    epsilon: float
    params: dict = field(default_factory=dict)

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
        if not 1 <= steps <= self.steps:
            raise InstanceError(f"steps: must be in [1, {self.steps}], got {steps}")
        return replace(self, steps=steps, target_truth=self.target_truth[:, :steps + 1],
                       jammer_truth=self.jammer_truth[:, :steps + 1])


def load(name: str, steps: int | None = None) -> EcmScenario:
    """Build scenario ``name`` ("4.6.1" or "4.6.2"; "thesis/" and "ecm/" prefixes accepted)."""
    key = name.split("/")[-1]
    if key not in SCENARIOS:
        raise InstanceError(f"unknown ECM scenario '{name}'; available: {', '.join(SCENARIOS)}")
    spec = {**COMMON, **SCENARIOS[key]}
    n = int(spec["steps"])
    t = np.arange(n + 1) * spec["dt"]
    tt = []
    for tr in spec["targets"]:
        x = trajectories.generate(tr, spec["dt"])
        if x.shape[0] < n + 1:  # extend with constant velocity
            last = x[-1].copy()
            ext = [last]
            for _ in range(n + 1 - x.shape[0]):
                last = last.copy()
                last[[0, 3, 6]] += last[[1, 4, 7]] * spec["dt"]
                last[[2, 5, 8]] = 0.0
                ext.append(last)
            x = np.vstack([x, np.array(ext[1:])])
        tt.append(x[:n + 1])
    from airsurv_opt.estimation.motion import racetrack
    jt = [racetrack(t, j["start"], speed=spec["jammer_speed"], heading0=np.deg2rad(j["heading0_deg"]),
                    clockwise=j["clockwise"], leg=spec["racetrack_leg"], radius=spec["racetrack_radius"])
          for j in spec["jammers"]]
    params = {k: v for k, v in spec.items() if k not in ("description", "uav_pos", "uav_heading_deg")}
    sc = EcmScenario(name=f"ecm/{key}", description=spec["description"],
                     uav_pos=np.array(spec["uav_pos"], dtype=float),
                     uav_heading=np.deg2rad(np.array(spec["uav_heading_deg"], dtype=float)),
                     target_truth=np.array(tt), jammer_truth=np.array(jt), steps=n, epsilon=float(spec["epsilon"]),
                     params=params)
    return sc if steps is None else sc.with_steps(steps)


def make_ecm_instance(source: str = "", **data) -> EcmScenario:
    """Library builder: a JSON file holding {"scenario": "4.6.1"} (and optionally "steps")."""
    return load(data["scenario"], data.get("steps"))
