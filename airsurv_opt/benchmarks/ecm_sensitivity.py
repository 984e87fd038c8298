"""``bench ecm-sensitivity``: which of the values Chapter 4 leaves open move the gap to Tables 4.1–4.2.

Measured on main (``bench ecm``): JPPAPS scans passively 0.7 % of the time in §4.6.1 (thesis 15 %), the
RMSEs are 2–7× below the thesis's, PPA1P1 has the *highest* corrupted RMSE (thesis: lowest), and §4.6.2's
target 1 is lost in 15–25 % of the runs (thesis 0).  This benchmark varies, one at a time around the
project's defaults, every value the thesis leaves open that could explain it, each over a stated range
(``SETTINGS``; the overrides are instance fields, so every stored run holds the values it used):

* **angle noise** σ_θ of the active radar: 10–40 mrad (default 20 mrad: the monopulse accuracy of the 12°
  beam at 13 dB, ``estimation.measurement``); the monopulse law θ_3dB/(k_m √(2 SNR)) gives 9 mrad at 20 dB
  and 41 mrad at 7 dB;
* **range noise** σ_r: 25–100 m (default 25 m);
* **the P_d law's SNR**: off (default: fixed noise) or on — the noise variances of a return scale as
  SNR(0.5)/SNR(P_d), SNR of a Swerling I target at P_fa = 1e-6 (``detection.noise_variance_scale``): a
  jammed return (P_d = 0.02) is 2.7× noisier in σ, a near one (P_d = 0.9) 0.38×; in the truth, the trackers
  and the RHC's FIM alike;
* **jammer power**: the jammer's JNR at the passive receiver sets the AOA accuracy of a passive scan
  (same monopulse law): 13 dB (20 mrad, default: the active radar's accuracy) – 30 dB (2.9 mrad);
* **decay** a_{k+h} of (4.21): (1, γ, γ²) with γ = 1 (default, chosen here), 0.95, 0.925, 0.9, 0.8;
* **track-loss rule**: default (estimate off the beam — angle ≥ ρ1 or range error > 1.5 km — on 3
  consecutive steps; a confirmed track deleted after 5 observable misses) vs loose (3 km, 5 steps, 8 misses);
* **§4.6.2 target trajectories** (Fig. 4.4 only): the manoeuvres' load factors and acceleration × 1
  (default), × 0.5, × 0 (straight flight at the same start states);
* the RHC's **expected P_d** over the jammer LOS uncertainty (``expected_pd``, chosen here): on (default) / off;
* one **adopted** setting — only the changes the thesis's text supports (``ADOPTED``) — and one
  **combined** exploratory setting that leans every open value towards the thesis (not adopted).

Per setting: ``runs`` Monte Carlo runs per method with paired seeds 0…runs−1 (the same seeds in every
setting), JPPAPS-GA on every setting and the three baselines (PPA1P1/4P1/9P1, GA path planner) on the
settings whose method ordering is read.  Metrics (``summarize``): passive share, RMSE corrupted / not
corrupted, track loss per target (``montecarlo.ecm.aggregate``), the method ordering of the RMSEs next to
the thesis's.

**Objective study** (``objective_study``): on every ``every``-th step of GA-flown missions, the best plan of
each mode pattern of (4.30) — all-active-first (1, 1, 0) and passive-first (0, 1, 1) — is found by the GA
with the pattern fixed, and scored by the one evaluator with the jammers and without them (moved out of
every LOS).  J_P − J_A = (information lost by the passive scan: J_P − J_A without jammers) − (anti-jamming
gain: the jamming penalty J − J_nojam of the active pattern minus that of the passive one), exactly.  The
decay γ* at which the two plans tie says which decay flips the choice.

Results: ``ecm_sensitivity.md`` / ``.json`` and the runs in ``ecm-sensitivity.jsonl`` /
``ecm-sensitivity-objective.jsonl`` (resumable, ``runner.run_many``) under ``out_dir``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from airsurv_opt.benchmarks.machine import cell, machine_info

BEAM_DEG = 12.0  # 2ρ1, §4.6.1
K_MONO = 1.6  # monopulse slope (as estimation.measurement)
BASELINES = ("ppa1p1", "ppa4p1", "ppa9p1")
ALL = ("jppaps-ga",) + BASELINES
JPPAPS = ("jppaps-ga",)
STEPS_462 = 105  # bench ecm's 4.6.2 mission length
SNR_PFA = 1e-6

#: the thesis text that supports the adopted setting (decay < 1)
DECAY_TEXT = ("§4.4.1: \"A receding horizon decay factor a_{k+h} is defined for each future step\" and \"When the "
              "value of H is large, the predicted states of targets and jammers will be inaccurate and the "
              "predictive PCRLB will not contribute much to the objective value considering the RHC decay factor\"")
ADOPTED_GAMMA = 0.95  # the text supports a decreasing a_{k+h}; it gives no value: the mildest decay of the sweep

# Table 4.1 / 4.2 orderings (lowest first) the thesis states in §4.6.1 / §4.6.2 (``benchmarks.ecm.THESIS``)
THESIS_ORDER = {("4.6.1", 1, "c"): "ppa1p1 < jppaps-ga < ppa4p1 < ppa9p1",
                ("4.6.1", 1, "nc"): "jppaps-ga < ppa9p1 < ppa4p1 < ppa1p1",
                ("4.6.2", 1, "c"): "ppa9p1 < jppaps-ga < ppa4p1 < ppa1p1",
                ("4.6.2", 1, "nc"): "jppaps-ga < ppa9p1 < ppa4p1 < ppa1p1",
                ("4.6.2", 2, "c"): "jppaps-ga < ppa1p1 < ppa4p1 < ppa9p1"}
THESIS_JPPAPS = {"4.6.1": {"passive": 15, "targets": [(260, 101, 9.5)]},
                 "4.6.2": {"passive": 9, "targets": [(460, 345, 0.0), (1327, 317, 7.7)]}}


def monopulse_sigma_mrad(snr_db: float) -> float:
    """Monopulse angle accuracy θ_3dB / (k_m √(2 SNR)) of the 12° beam, in mrad."""
    return 1e3 * math.radians(BEAM_DEG) / (K_MONO * math.sqrt(2 * 10 ** (snr_db / 10)))


def decay(gamma: float) -> list[float]:
    """a_{k+1..k+3} = (1, γ, γ²)."""
    return [1.0, gamma, gamma * gamma]


def scaled_targets(scenario: str, factor: float) -> list[dict]:
    """The scenario's target trajectories with every turn's load factor and every acceleration × ``factor``
    (0: straight flight at the same start states and durations)."""
    from airsurv_opt.instances.library import open_ecm

    out = []
    for tr in open_ecm(scenario).instance.targets:
        d = tr.model_dump()
        segs = []
        for s in d["segments"]:
            if factor == 0:
                segs.append({"kind": "cv", "duration_s": s["duration_s"]})
            elif s["kind"] == "ct":
                segs.append(dict(s, load_factor_g=s["load_factor_g"] * factor))
            elif s["kind"] == "ca":
                segs.append(dict(s, accel_mps2=s["accel_mps2"] * factor))
            else:
                segs.append(dict(s))
        out.append({"start": d["start"], "segments": segs})
    return out


@dataclass(frozen=True)
class Setting:
    """One point of the study: instance-field ``overrides`` of ``scenario``, flown by ``methods``."""

    name: str
    scenario: str
    parameter: str
    value: str
    overrides: dict = field(default_factory=dict)
    methods: tuple[str, ...] = JPPAPS
    thesis: str = ""  # the thesis text that supports it (adopted settings only)

    @property
    def key(self) -> str:
        return f"{self.scenario}/{self.name}"


LOOSE_LOSS = {"loss_range_gate_m": 3000.0, "loss_steps": 5, "delete_misses": 8}
COMBINED_TEXT = f"γ {ADOPTED_GAMMA}, σ_r 100 m, σ_θ 40 mrad, JNR 30 dB, loose loss rule"


def settings() -> list[Setting]:
    """Every setting of the study, in the order they are run (the most telling first)."""
    jnr20, jnr30 = monopulse_sigma_mrad(20.0), monopulse_sigma_mrad(30.0)
    adopted = {"decay": decay(ADOPTED_GAMMA)}
    combined = dict(adopted, sigma_range_m=100.0, sigma_angle_mrad=40.0, sigma_aoa_mrad=jnr30, **LOOSE_LOSS)
    s = [Setting("default", "4.6.1", "defaults", "project defaults", {}, ALL),
         Setting("decay-0.95", "4.6.1", "decay γ", "0.95", {"decay": decay(0.95)}),
         Setting("decay-0.925", "4.6.1", "decay γ", "0.925", {"decay": decay(0.925)}),
         Setting("decay-0.9", "4.6.1", "decay γ", "0.9", {"decay": decay(0.9)}),
         Setting("decay-0.8", "4.6.1", "decay γ", "0.8", {"decay": decay(0.8)}),
         Setting("jnr-30", "4.6.1", "jammer JNR (σ_AOA)", f"30 dB ({jnr30:.1f} mrad)", {"sigma_aoa_mrad": jnr30}),
         Setting("snr-law", "4.6.1", "P_d-law SNR noise", f"on, P_fa {SNR_PFA:g}", {"snr_noise_pfa": SNR_PFA}, ALL),
         Setting("adopted", "4.6.1", "adopted (thesis text)", f"decay γ = {ADOPTED_GAMMA}", adopted, ALL, DECAY_TEXT),
         Setting("default", "4.6.2", "defaults", "project defaults", {}, ALL),
         Setting("adopted", "4.6.2", "adopted (thesis text)", f"decay γ = {ADOPTED_GAMMA}", adopted, ALL, DECAY_TEXT),
         Setting("loss-loose", "4.6.2", "track-loss rule", "3 km / 5 steps / 8 misses", LOOSE_LOSS),
         Setting("traj-0.5", "4.6.2", "target manoeuvres", "load factors × 0.5",
                 {"targets": scaled_targets("4.6.2", 0.5)}),
         Setting("traj-0", "4.6.2", "target manoeuvres", "straight (× 0)", {"targets": scaled_targets("4.6.2", 0.0)}),
         Setting("angle-40", "4.6.1", "angle noise σ_θ", "40 mrad", {"sigma_angle_mrad": 40.0}),
         Setting("range-100", "4.6.1", "range noise σ_r", "100 m", {"sigma_range_m": 100.0}),
         Setting("loss-loose", "4.6.1", "track-loss rule", "3 km / 5 steps / 8 misses", LOOSE_LOSS),
         Setting("combined", "4.6.1", "combined (exploratory)", COMBINED_TEXT, combined),
         Setting("combined", "4.6.2", "combined (exploratory)", COMBINED_TEXT, combined),
         Setting("angle-10", "4.6.1", "angle noise σ_θ", "10 mrad", {"sigma_angle_mrad": 10.0}),
         Setting("jnr-20", "4.6.1", "jammer JNR (σ_AOA)", f"20 dB ({jnr20:.1f} mrad)", {"sigma_aoa_mrad": jnr20}),
         Setting("expected-pd-off", "4.6.1", "RHC P_d over the jammer LOS spread", "off (θ from the estimate)",
                 {"expected_pd": False})]
    return s


#: objective-study points: (scenario, setting name) flown with every ``every``-th step sampled
OBJECTIVE_POINTS = (("4.6.1", "default"), ("4.6.1", "decay-0.95"), ("4.6.1", "jnr-30"), ("4.6.1", "snr-law"),
                    ("4.6.1", "angle-40"), ("4.6.2", "default"))
GAMMAS = (1.0, 0.95, 0.9, 0.8, 0.7)


def _steps_of(scenario: str) -> int | None:
    return STEPS_462 if scenario == "4.6.2" else None


def find_setting(key: str, table: Sequence[Setting] | None = None) -> Setting:
    """The setting ``scenario/name`` (ParameterError naming the known ones otherwise)."""
    from airsurv_opt.errors import ParameterError

    table = settings() if table is None else table
    for s in table:
        if s.key == key:
            return s
    raise ParameterError(f"settings: unknown setting {key!r}; one of {', '.join(s.key for s in table)}")


def extra_setting(scenario: str, **overrides: Any) -> Setting:
    """A setting outside ``SETTINGS`` (e.g. from the Python API), validated by building its scenario."""
    check_overrides(scenario, overrides)
    return Setting("custom", scenario, "custom", ", ".join(f"{k}={v}" for k, v in overrides.items()), overrides)


def check_overrides(scenario: str, overrides: dict) -> None:
    """Build the scenario with ``overrides``: a bad field or value is one ParameterError line naming it."""
    from airsurv_opt.errors import InstanceError, ParameterError
    from airsurv_opt.instances.library import open_ecm

    sc = open_ecm(scenario, _steps_of(scenario))
    unknown = sorted(set(overrides) - set(type(sc.instance).model_fields))
    if unknown:
        raise ParameterError(f"overrides: {unknown[0]!r} is not an ECM instance field")
    try:
        sc.with_(**overrides)
    except InstanceError as exc:
        raise ParameterError(f"overrides: {str(exc).splitlines()[0]}") from None


def tasks(chosen: Sequence[Setting], runs: int, baseline_runs: int | None = None,
          steps: int | None = None) -> list[dict]:
    """Runner tasks (``montecarlo.ecm.run_task`` with the overrides in ``params``): paired seeds 0…runs−1;
    ``steps``: every mission that long (default: the scenario's, 4.6.2 ``STEPS_462``)."""
    from airsurv_opt import __version__

    out = []
    for st in chosen:
        n_steps = _steps_of(st.scenario) if steps is None else steps
        for m in st.methods:
            n = runs if m == "jppaps-ga" or baseline_runs is None else baseline_runs
            for seed in range(n):
                out.append({"key": f"sens|{st.key}|{m}|{seed}|{n_steps}", "setting": st.key, "scenario": st.scenario,
                            "method": m, "seed": seed, "steps": n_steps, "params": st.overrides,
                            "version": __version__})
    return out


# ----------------------------------------------------------------------------------------------- summaries
def passive_share(rows: Sequence[dict]) -> dict:
    """Passive share of a method's runs: Σ passive / Σ steps (%), and the runs that never scan passively."""
    steps = sum(r["steps"] for r in rows)
    return {"passive_pct": 100.0 * sum(r["passive"] for r in rows) / steps if steps else None,
            "runs_never_passive": sum(1 for r in rows if r["passive"] == 0), "runs": len(rows)}


def ordering(values: dict[str, float | None]) -> str:
    """Methods ordered by value, lowest first (``a < b < c``); methods without a value left out."""
    known = sorted((v, m) for m, v in values.items() if v is not None)
    return " < ".join(m for _, m in known)


def summarize(rows: Sequence[dict]) -> dict:
    """Per setting and method: passive share and the Tables 4.1–4.2 metrics; per setting and target: the RMSE
    orderings.  ``rows``: ``run_task`` results, each with its ``setting`` key."""
    from airsurv_opt.montecarlo import ecm as mc

    by: dict[str, dict[str, list[dict]]] = {}
    for r in rows:
        by.setdefault(r["setting"], {}).setdefault(r["method"], []).append(r)
    out = {}
    for key, methods in by.items():
        ms = {}
        for m, rs in methods.items():
            agg = mc.aggregate(rs)
            ms[m] = dict(passive_share(rs), targets=[{k: t[k] for k in ("rmse_corrupted_m", "rmse_not_corrupted_m",
                                                                          "track_loss_pct", "corrupted_steps")}
                                                     for t in agg["targets"]],
                         error_steps=agg["error_steps"])
        Q = len(next(iter(ms.values()))["targets"])
        orders = []
        for q in range(Q):
            for kind, field_ in (("c", "rmse_corrupted_m"), ("nc", "rmse_not_corrupted_m")):
                orders.append({"target": q + 1, "kind": kind,
                               "order": ordering({m: v["targets"][q][field_] for m, v in ms.items()})})
        out[key] = {"methods": ms, "orders": orders}
    return out


# ------------------------------------------------------------------------------------------ objective study
def _far_jammers(prob: Any) -> Any:
    """``prob`` with the jammers 1000 km above the UAVs: out of every target LOS (no corruption), no penalty."""
    far = np.broadcast_to(prob.pos0.mean(0) + np.array([0.0, 0.0, 1e6]), prob.jammer_pred.shape).copy()
    return replace(prob, jammer_pred=far)


def _corrupted(targets: np.ndarray, uavs: np.ndarray, jammers: np.ndarray) -> bool:
    """Some UAV sees some jammer within ρ1 of some target's LOS (positions (Q, 3), (S, 3), (J, 3))."""
    from airsurv_opt.estimation import detection

    return bool(any((detection.los_angle(t, s, jammers) < math.radians(6.0)).any() for t in targets for s in uavs))


def _best_plans(prob: Any, rng: np.random.Generator) -> dict:
    """Best plan of each pattern (GA with the pattern fixed): {"A": (bank, fpa, modes), "P": ...}."""
    from airsurv_opt.evaluation.ecm import mode_patterns
    from airsurv_opt.heuristics import ga_ecm

    pats = mode_patterns(prob.H)
    out = {}
    for name, modes in (("A", pats[1]), ("P", pats[0])):
        genes, _, _ = ga_ecm.solve(prob, rng, fixed_modes=modes)
        out[name] = ga_ecm.decode(prob, genes[None], modes)
    return out


def pattern_row(prob: Any, rng: np.random.Generator, jammer_truth: np.ndarray | None = None) -> dict:
    """The (4.30) objective of the best active-first and passive-first plans of one step (GA, pattern fixed),
    with and without the jammers, and the per-step terms A·(U + P) (U (4.20), P (4.29)) of each.
    ``jammer_truth`` (J, H, 3): the jammers' true positions at k+1…k+H; then also the best plans of the
    *oracle* problem (jammer predictions = truth, no jammer angle error) and the jammer prediction error."""
    from airsurv_opt.evaluation.ecm import evaluate

    nojam = _far_jammers(prob)
    row: dict[str, Any] = {"k": prob.k, "passive_now": [bool(x) for x in np.atleast_1d(prob.passive_now)]}
    for name, (bank, fpa, m) in _best_plans(prob, rng).items():
        obj, parts = evaluate(prob, bank, fpa, m, return_parts=True)
        obj_nj, parts_nj = evaluate(nojam, bank, fpa, m, return_parts=True)
        row[name] = {"obj": float(obj[0]), "terms": (parts["U"][0] + parts["P"][0]).tolist(),
                     "obj_nojam": float(obj_nj[0]), "terms_nojam": (parts_nj["U"][0] + parts_nj["P"][0]).tolist()}
    tp = prob.target_pred[:, 0][:, [0, 3, 6]] if prob.target_pred.shape[-1] == 9 else prob.target_pred[:, 0, :3]
    row["corrupted_pred"] = _corrupted(tp, prob.pos0, prob.jammer_pred[:, 0])
    row["decay"] = np.asarray(prob.decay, float).tolist()
    if jammer_truth is not None:
        zero = np.zeros_like(prob.jammer_angle_error)
        oracle = replace(prob, jammer_pred=np.asarray(jammer_truth, float), jammer_angle_error=zero,
                         jammer_angle_error_passive=zero)
        row["jammer_err_m"] = np.linalg.norm(prob.jammer_pred[:, 0] - jammer_truth[:, 0], axis=-1).tolist()
        row["corrupted_oracle"] = _corrupted(tp, prob.pos0, jammer_truth[:, 0])
        for name, (bank, fpa, m) in _best_plans(oracle, rng).items():
            row[f"{name}_oracle"] = float(evaluate(oracle, bank, fpa, m)[0])
    return row


def tie_gamma(terms_a: Sequence[float], terms_p: Sequence[float]) -> float:
    """Largest γ in [0, 1] up to which the passive-first plan's (1, γ, γ²)-weighted objective is ≤ the
    active-first plan's (the plans' per-step terms fixed); 1.0 when passive wins at γ = 1 already."""
    d = np.asarray(terms_p, float) - np.asarray(terms_a, float)  # f(γ) = d0 + d1 γ + d2 γ²
    grid = np.linspace(0.0, 1.0, 1001)
    f = d[0] + d[1] * grid + d[2] * grid * grid
    bad = np.nonzero(f > 0)[0]
    return 1.0 if bad.size == 0 else float(grid[bad[0] - 1]) if bad[0] > 0 else 0.0


class _PatternRecorder:
    """JPPAPS-GA decision maker that also runs ``pattern_row`` on every ``every``-th step (own RNG), with the
    truth of ``sc`` for the oracle problem and the true corruption at step k."""

    def __init__(self, every: int, seed: int, sc: Any):
        from airsurv_opt.heuristics.ga_ecm import GADecisionMaker

        self.ga, self.every, self.rows, self.sc = GADecisionMaker(), every, [], sc
        self.rng = np.random.default_rng([seed, 7])

    def __call__(self, prob: Any, rng: np.random.Generator) -> Any:
        dec = self.ga(prob, rng)
        if prob.k % self.every == 0:
            jt = self.sc.jammer_truth[:, :, [0, 3, 6]]
            idx = np.minimum(np.arange(prob.k + 1, prob.k + prob.H + 1), jt.shape[1] - 1)
            row = pattern_row(prob, self.rng, jt[:, idx])
            row["corrupted_true"] = _corrupted(self.sc.target_truth[:, prob.k][:, [0, 3, 6]], prob.pos0,
                                               jt[:, prob.k])
            self.rows.append(dict(row, chosen_active=dec.decision.next_mode))
        return dec


def objective_task(task: dict) -> dict:
    """Runner task of the objective study: {"scenario", "seed", "every", "steps", "params"} → the sampled rows."""
    from airsurv_opt.instances.library import open_ecm
    from airsurv_opt.missions.ecm_tracking import run_mission

    sc = open_ecm(task["scenario"], task.get("steps"))
    if task.get("params"):
        sc = sc.with_(**task["params"])
    rec = _PatternRecorder(task["every"], task["seed"], sc)
    run_mission(sc, rec, task["seed"])
    return {"rows": rec.rows}


def objective_summary(rows: Sequence[dict]) -> dict:
    """Shares and medians of the objective study's rows (one setting)."""
    if not rows:
        return {"steps": 0}
    ja = np.array([r["A"]["obj"] for r in rows])
    jp = np.array([r["P"]["obj"] for r in rows])
    lost = np.array([r["P"]["obj_nojam"] - r["A"]["obj_nojam"] for r in rows]) / ja
    gain = np.array([(r["A"]["obj"] - r["A"]["obj_nojam"]) - (r["P"]["obj"] - r["P"]["obj_nojam"]) for r in rows]) / ja
    corr = np.array([r["corrupted_pred"] for r in rows])
    gam = np.array([tie_gamma(r["A"]["terms"], r["P"]["terms"]) for r in rows])

    def med(x):
        return float(np.median(x)) if x.size else None

    out = {}
    if "A_oracle" in rows[0]:
        true = np.array([r["corrupted_true"] for r in rows])
        po = np.array([r["P_oracle"] < r["A_oracle"] for r in rows])
        jerr = np.array([max(r["jammer_err_m"]) for r in rows])
        out = {"true_corrupted_steps": int(true.sum()), "pred_corrupted_of_true_pct":
               100.0 * float(np.mean(corr[true])) if true.any() else None,
               "oracle_passive_wins_pct": 100.0 * float(po.mean()),
               "oracle_passive_wins_true_corrupted_pct": 100.0 * float(po[true].mean()) if true.any() else None,
               "jammer_err_median_m": float(np.median(jerr)), "jammer_err_max_m": float(jerr.max())}
    return out | {"steps": len(rows), "corrupted_steps": int(corr.sum()),
            "passive_wins_pct": 100.0 * float(np.mean(jp < ja)),
            "chosen_passive_pct": 100.0 * float(np.mean([not r["chosen_active"] for r in rows])),
            "margin_median": med((jp - ja) / ja), "margin_median_corrupted": med(((jp - ja) / ja)[corr]),
            "info_lost_median": med(lost), "aj_gain_median": med(gain), "aj_gain_median_corrupted": med(gain[corr]),
            "aj_gain_max": float(gain.max()), "info_lost_min": float(lost.min()),
            "passive_wins_at_gamma_pct": {f"{g:g}": 100.0 * float(np.mean(gam >= g)) for g in GAMMAS},
            "gamma_star_median": med(gam), "gamma_star_median_corrupted": med(gam[corr])}


def objective_tasks(points: Sequence[tuple[str, str]], seeds: int, every: int, table: Sequence[Setting],
                    steps: int | None = None) -> list[dict]:
    """Runner tasks of the objective study (``objective_task``): missions of seeds 0…seeds−1 per point."""
    from airsurv_opt import __version__

    out = []
    for scen, name in points:
        st = find_setting(f"{scen}/{name}", table)
        n_steps = _steps_of(scen) if steps is None else steps
        for seed in range(seeds):
            out.append({"key": f"sens-obj|{st.key}|{seed}|{every}|{n_steps}", "setting": st.key, "scenario": scen,
                        "seed": seed, "every": every, "steps": n_steps, "params": st.overrides, "version": __version__})
    return out


# ------------------------------------------------------------------------------------------------ rendering
def _f(v: Any, spec: str = ".0f") -> str:
    return cell(None if v is None else float(v), spec)


def render(table: Sequence[Setting], summ: dict, obj: dict, meta: dict) -> tuple[str, dict]:
    """Markdown and JSON of the study."""
    L = [f"# bench ecm-sensitivity — {meta['machine']['date']} on {meta['machine']['cpu']} "
         f"({meta['machine']['cores']} cores, shared)", "",
         f"Command: `{meta['command']}`", "",
         "One-at-a-time variation of the values Chapter 4 leaves open, around the project's defaults "
         "(module doc of `airsurv_opt/benchmarks/ecm_sensitivity.py`: parameters and their ranges). Paired seeds "
         f"0…n−1 in every setting; 4.6.2 flown for {STEPS_462} steps as in `bench ecm`. RMSE / track loss as in "
         "`ecm.md` (RMSE only while tracked; loss by the setting's rule). Thesis JPPAPS: 4.6.1 passive 15 %, "
         "RMSE 260 / 101 m, loss 9.5 %; 4.6.2 passive 9 %, target 1 460 / 345 m, loss 0 %, target 2 1327 / 317 m, "
         "loss 7.7 %.", "",
         "## JPPAPS-GA per setting", "",
         "| scenario | setting | parameter | value | runs | passive % | runs never passive | RMSE corr / not corr (m), "
         "per target | track loss %, per target |", "|---|---|---|---|---|---|---|---|---|"]
    for st in table:
        s = summ.get(st.key, {}).get("methods", {}).get("jppaps-ga")
        if not s:
            continue
        rm = "; ".join(f"{_f(t['rmse_corrupted_m'])} / {_f(t['rmse_not_corrupted_m'])}" for t in s["targets"])
        lo = "; ".join(_f(t["track_loss_pct"], ".1f") for t in s["targets"])
        L.append(f"| {st.scenario} | {st.name} | {st.parameter} | {st.value} | {s['runs']} | "
                 f"{_f(s['passive_pct'], '.1f')} | {s['runs_never_passive']} | {rm} | {lo} |")
    L += ["", "## Method ordering (settings flown by all four methods)", "",
          "RMSE corrupted / not corrupted (m) and track loss (%) per method; orderings lowest first, next to the "
          "thesis's (Tables 4.1–4.2 as read in `benchmarks/ecm.py`).", "",
          "| scenario | setting | target | " + " | ".join(ALL) + " | corrupted RMSE order (thesis) | "
          "not-corrupted RMSE order (thesis) |", "|---|---|---|---|---|---|---|---|---|"]
    for st in table:
        s = summ.get(st.key)
        if not s or not all(m in s["methods"] for m in ALL):
            continue
        Q = len(s["methods"]["jppaps-ga"]["targets"])
        for q in range(Q):
            cells = []
            for m in ALL:
                t = s["methods"][m]["targets"][q]
                cells.append(f"{_f(t['rmse_corrupted_m'])} / {_f(t['rmse_not_corrupted_m'])} / "
                             f"{_f(t['track_loss_pct'], '.1f')} % (p {_f(s['methods'][m]['passive_pct'], '.1f')})")
            oc = next(o["order"] for o in s["orders"] if o["target"] == q + 1 and o["kind"] == "c")
            on = next(o["order"] for o in s["orders"] if o["target"] == q + 1 and o["kind"] == "nc")
            tc = THESIS_ORDER.get((st.scenario, q + 1, "c"), "–")
            tn = THESIS_ORDER.get((st.scenario, q + 1, "nc"), "–")
            L.append(f"| {st.scenario} | {st.name} | {q + 1} | " + " | ".join(cells) +
                     f" | {oc or '–'} ({tc}) | {on or '–'} ({tn}) |")
    L += ["", "## The objective (4.30) of the two mode patterns on sampled steps", "",
          "Best active-first (1,1,0) and passive-first (0,1,1) plans of the same step (GA with the pattern fixed), "
          "scored by `evaluation.ecm.evaluate`. Relative to J_A: margin (J_P − J_A)/J_A = information lost "
          "(J_P − J_A with the jammers out of every LOS) − anti-jamming gain ((J_A − J_A,nojam) − "
          "(J_P − J_P,nojam)). γ*: largest γ of a = (1, γ, γ²) up to which the passive-first plan wins (plans "
          "fixed). 'predicted corrupted': some UAV sees a predicted jammer within ρ1 of the predicted target LOS.",
          "Oracle: the same step with the jammers' true positions k+1…k+H and no jammer angle error (the RHC's "
          "jammer knowledge made perfect); jammer error: largest |predicted − true| jammer position at k+1.",
          "", "| scenario | setting | steps (pred. / truly corrupted) | passive-first wins % | JPPAPS chose passive % | "
          "margin median (corrupted) | info lost median (min) | AJ gain median, corrupted (max) | "
          "passive wins % at γ = " + " / ".join(f"{g:g}" for g in GAMMAS) + " | γ* median (corrupted) | "
          "oracle: passive wins % (truly corrupted) | jammer error median / max (m) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, o in obj.items():
        if not o.get("steps"):
            continue
        sc_, name = key.split("/")
        gw = " / ".join(_f(o["passive_wins_at_gamma_pct"][f"{g:g}"], ".0f") for g in GAMMAS)
        L.append(f"| {sc_} | {name} | {o['steps']} ({o['corrupted_steps']} / {o.get('true_corrupted_steps', '–')}) | {_f(o['passive_wins_pct'], '.1f')} | "
                 f"{_f(o['chosen_passive_pct'], '.1f')} | {_f(o['margin_median'], '.2e')} "
                 f"({_f(o['margin_median_corrupted'], '.2e')}) | {_f(o['info_lost_median'], '.2e')} "
                 f"({_f(o['info_lost_min'], '.2e')}) | {_f(o['aj_gain_median_corrupted'], '.2e')} "
                 f"({_f(o['aj_gain_max'], '.2e')}) | {gw} | {_f(o['gamma_star_median'], '.3f')} "
                 f"({_f(o['gamma_star_median_corrupted'], '.3f')}) | {_f(o.get('oracle_passive_wins_pct'), '.1f')} "
                 f"({_f(o.get('oracle_passive_wins_true_corrupted_pct'), '.1f')}) | "
                 f"{_f(o.get('jammer_err_median_m'))} / {_f(o.get('jammer_err_max_m'))} |")
    L += ["", f"Adopted setting: {DECAY_TEXT}; the text gives no value, γ = {ADOPTED_GAMMA} is the mildest decay "
          "of the sweep (chosen here). Not adopted: the noise, SNR-law, JNR and loss-rule values (the thesis gives "
          "none; Assumption 3 keeps radar equations out of the formulation) and the 4.6.2 trajectories (Fig. 4.4 "
          "only).", "", f"Runs: {meta['computed']} computed now, {meta['reused']} reused; wall {meta['wall_s']:.0f} s; "
          f"load average {meta['loadavg_start']:.1f} → {meta['loadavg_end']:.1f}.", ""]
    data = {"machine": meta["machine"], "command": meta["command"],
            "settings": [{"key": st.key, "scenario": st.scenario, "name": st.name, "parameter": st.parameter,
                          "value": st.value, "overrides": st.overrides, "methods": list(st.methods),
                          "thesis": st.thesis} for st in table],
            "summary": summ, "objective": obj, "computed": meta["computed"], "reused": meta["reused"]}
    return "\n".join(L), data


# --------------------------------------------------------------------------------------------------- entry
def run(out_dir: Path | str, runs: int = 8, baseline_runs: int | None = None, only: Sequence[str] | None = None,
        objective_seeds: int = 2, objective_every: int = 5, executor: str = "serial", workers: int | None = None,
        progress: bool = True, command: str | None = None, steps: int | None = None) -> dict:
    """The study (module doc).  ``only``: setting keys (``4.6.1/decay-0.9``) to run, default all; the objective
    study runs on the ``OBJECTIVE_POINTS`` among them.  Parameters are checked before any work.  Returns
    {"summary", "markdown", "note", "computed", "reused", "out"}."""
    from airsurv_opt import params
    from airsurv_opt.benchmarks.machine import write_reports
    from airsurv_opt.montecarlo import ecm as mc
    from airsurv_opt.montecarlo import runner_options
    from airsurv_opt.runner import run_many

    params.output_dir(out_dir, "out_dir")
    out_dir = Path(out_dir)
    runs = params.integer(runs, "runs", minimum=1)
    steps = None if steps is None else params.integer(steps, "steps", minimum=1)
    baseline_runs = None if baseline_runs is None else params.integer(baseline_runs, "baseline_runs", minimum=1)
    objective_seeds = params.integer(objective_seeds, "objective_seeds", minimum=0)
    objective_every = params.integer(objective_every, "objective_every", minimum=1)
    runner_options(executor, workers, None)
    table = settings()
    chosen = table if only is None else [find_setting(k, table) for k in only]
    for st in chosen:
        check_overrides(st.scenario, st.overrides)
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    keys = {st.key for st in chosen}
    points = [p for p in OBJECTIVE_POINTS if f"{p[0]}/{p[1]}" in keys]
    orecs = run_many(objective_tasks(points, objective_seeds, objective_every, table, steps), objective_task,
                     out=out_dir / "ecm-sensitivity-objective.jsonl", executor=executor, workers=workers,
                     progress=progress) if objective_seeds and points else []
    recs = run_many(tasks(chosen, runs, baseline_runs, steps), mc.run_task, out=out_dir / "ecm-sensitivity.jsonl",
                    executor=executor, workers=workers, progress=progress)
    errors = [r["error"] for r in list(recs) + list(orecs) if "error" in r]
    rows = [dict(r["result"], setting=r["task"]["setting"]) for r in recs if "result" in r]
    summ = summarize(rows) if rows else {}
    obj_rows: dict[str, list[dict]] = {}
    for r in orecs:
        if "result" in r:
            obj_rows.setdefault(r["task"]["setting"], []).extend(r["result"]["rows"])
    obj = {k: objective_summary(v) for k, v in obj_rows.items()}
    computed = recs.computed + (orecs.computed if orecs else 0)
    reused = recs.reused + (orecs.reused if orecs else 0)
    meta = {"machine": machine_info(), "computed": computed, "reused": reused, "wall_s": time.perf_counter() - t0,
            "loadavg_start": load0, "loadavg_end": os.getloadavg()[0],
            "command": command or "python -m airsurv_opt.benchmarks.ecm_sensitivity " + " ".join(sys.argv[1:])}
    md, data = render([st for st in table if st in chosen], summ, obj, meta)
    data["errors"] = errors
    note = write_reports(out_dir, {"ecm_sensitivity.md": md, "ecm_sensitivity.json": json.dumps(data, indent=1,
                                                                                               default=float)},
                         computed=computed, reused=reused)
    return {"summary": {"settings": len(chosen), "errors": len(errors), "computed": computed, "reused": reused,
                        "passive_pct": {k: v["methods"].get("jppaps-ga", {}).get("passive_pct")
                                        for k, v in summ.items()}},
            "markdown": md, "note": note, "computed": computed, "reused": reused, "out": str(out_dir)}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m airsurv_opt.benchmarks.ecm_sensitivity [--out DIR] [--runs N] [--only KEY,...]``."""
    import argparse

    from airsurv_opt.errors import ParameterError

    ap = argparse.ArgumentParser(prog="python -m airsurv_opt.benchmarks.ecm_sensitivity", description=__doc__.split(
        "\n")[0])
    ap.add_argument("--out", default="airsurv-runs/bench", help="output folder (tracked: benchmarks/results)")
    ap.add_argument("--runs", type=int, default=8, help="Monte Carlo runs per method and setting (paired seeds)")
    ap.add_argument("--baseline-runs", type=int, default=None, help="runs of the baselines (default: --runs)")
    ap.add_argument("--only", default=None, help="comma-separated setting keys (e.g. 4.6.1/default,4.6.1/decay-0.9)")
    ap.add_argument("--objective-seeds", type=int, default=2, help="missions of the objective study per point")
    ap.add_argument("--objective-every", type=int, default=5, help="sample every n-th step in the objective study")
    a = ap.parse_args(argv)
    try:
        res = run(a.out, a.runs, a.baseline_runs, None if a.only is None else [k for k in a.only.split(",") if k],
                  a.objective_seeds, a.objective_every, progress=sys.stderr.isatty(),
                  command="python -m airsurv_opt.benchmarks.ecm_sensitivity " + " ".join(
                      sys.argv[1:] if argv is None else argv))
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(res["markdown"])
    print(res["note"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
